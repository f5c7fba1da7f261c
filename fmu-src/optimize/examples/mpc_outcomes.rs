//! The online MPC (DC machine, as the Controller runs it) in a quasi-static closed loop over
//! the NEDC: how each step of the structured solver (`budget`) ends, and its time against
//! Clarabel's. `cargo run --release -p hev-optimize --example mpc_outcomes [-- N]`.

use hev_optimize::budget::{self, Outcome};
use hev_optimize::convex::{self, AccurateModel};
use hev_optimize::machine::MachinePlant;
use hev_optimize::model::{PowerDemand, Vehicle};
use hev_optimize::plant::Plant;
use hev_physics::controller::ControllerParameters;
use hev_physics::cycle::DriveCycle;
use std::time::Instant;

fn main() -> Result<(), String> {
    let n: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(60);
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../cycles/NEDC.csv");
    let text = std::fs::read_to_string(&path).map_err(|e| e.to_string())?;
    let cycle = DriveCycle::from_csv(&text, "NEDC.csv")?;
    let m = AccurateModel::default_for(1.0)?;
    let (d, _, _) = PowerDemand::from_cycle(&cycle, &Vehicle::default(), 1.0)?.clipped(m.max_propulsion_power() * (1.0 - 1e-3));
    let p = ControllerParameters::default();
    let mp = MachinePlant::for_controller(m, &d.v_mean, &p);
    let d = d.clipped_by(|k| { let max = mp.max_propulsion_at(k); (max - (1e-3 * max).max(50.0)).max(0.0) }).0;
    let (mut first, mut max_first) = (0, 0.0f64);
    let mut delegated_at = Vec::new();
    let (mut solved, mut infeasible, mut delegated) = (0, 0, std::collections::BTreeMap::<&str, usize>::new());
    let (mut t_ours, mut t_clarabel, mut max_diff) = (Vec::new(), Vec::new(), 0.0f64);
    let mut soc = 0.6;
    let mut fuel = 0.0;
    for k in 0..d.len() {
        let end = (k + n).min(d.len());
        let w = mp.window(k, end);
        let ahead = &d.p_prop[k..end];
        let t = Instant::now();
        let ours = budget::solve_machine(&w, ahead, soc, 0.6);
        t_ours.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        let c = convex::solve_interval_socp_machine(&w, ahead, soc, 0.6);
        t_clarabel.push(t.elapsed().as_secs_f64());
        let u = match (&ours, &c) {
            (Outcome::Solved(s), Ok(c)) => {
                solved += 1;
                max_diff = max_diff.max((s.split.p_em[0] - c.split.p_em[0]).abs());
                c.split.p_em[0]
            }
            (Outcome::Solved(s), Err(_)) => { solved += 1; s.split.p_em[0] }
            (Outcome::Infeasible, _) => { infeasible += 1; 0.0 }
            (Outcome::First { p_em, .. }, r) => {
                first += 1;
                if let Ok(c) = r { max_first = max_first.max((p_em - c.split.p_em[0]).abs()); }
                r.as_ref().map_or(*p_em, |c| c.split.p_em[0])
            }
            (Outcome::Delegate(why), r) => { *delegated.entry(why).or_default() += 1; delegated_at.push((k, soc)); r.as_ref().map_or(0.0, |c| c.split.p_em[0]) }
        };
        let (_, _, f) = mp.step_at(k, d.p_prop[k], u).unwrap_or((0.0, 0.0, 0.0));
        fuel += f;
        soc -= mp.battery_power_at(k, u) / mp.energy_capacity();
    }
    let med = |v: &mut Vec<f64>| { v.sort_by(f64::total_cmp); 1e3 * v[v.len() / 2] };
    println!("N {n}: solved {solved}, first element only {first} (max |ΔP_em[0]| vs Clarabel {max_first:.3} W), infeasible {infeasible}, delegated {delegated:?}; solved: max |ΔP_em[0]| vs Clarabel {max_diff:.3} W");
    println!("delegated at (k, SOC): {:?}", &delegated_at[..delegated_at.len().min(6)]);
    let mean = |v: &[f64]| 1e3 * v.iter().sum::<f64>() / v.len() as f64;
    println!("per step: structured median {:.4} ms, mean {:.4} ms; Clarabel median {:.3} ms, mean {:.3} ms", med(&mut t_ours.clone()), mean(&t_ours), med(&mut t_clarabel.clone()), mean(&t_clarabel));
    println!("fuel {fuel:.5} l ({:.4} l/10 km), end SOC {soc:.4}", fuel * 1e4 / d.distance);
    Ok(())
}
