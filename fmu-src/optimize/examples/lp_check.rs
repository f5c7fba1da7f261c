//! The thesis LP over the whole NEDC: the banded interior-point solver against Clarabel
//! (fuel, split, certificate, time). `cargo run --release -p hev-optimize --example lp_check
//! [-- --json FILE]`: with --json, the whole-cycle LP is also written to FILE (`q`, the constant,
//! and the rows `[[index, coefficient], ...], rhs` of `eq` and `le`) for another solver to solve
//! the same problem (tests/bench/glue.py --lp gives it to scipy's HiGHS).

use hev_optimize::linear::{self, LpSolver};
use hev_optimize::model::{LinearProblem, PowerDemand, Vehicle};
use hev_physics::cycle::DriveCycle;

fn main() -> Result<(), String> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../cycles/NEDC.csv");
    let text = std::fs::read_to_string(&path).map_err(|e| e.to_string())?;
    let d = PowerDemand::from_cycle(&DriveCycle::from_csv(&text, "NEDC.csv")?, &Vehicle::default(), 1.0)?;
    let pb = LinearProblem::thesis(&d);
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--json") {
        let file = args.get(i + 1).ok_or("--json takes a file")?;
        let it = linear::build(&pb, &d.p_prop, 0.6, 0.6);
        std::fs::write(file, lp_json(&it.lp, it.constant_ml)).map_err(|e| format!("{file}: {e}"))?;
    }
    for h in [10, 60, 300, 1180] {
        let p = &d.p_prop[..h];
        let mut best = [f64::INFINITY; 2];
        let mut sols = Vec::new();
        for (i, s) in [LpSolver::Banded, LpSolver::Clarabel].into_iter().enumerate() {
            for _ in 0..5 {
                let t = std::time::Instant::now();
                let r = linear::solve_interval_with(&pb, p, 0.6, 0.6, s)?;
                best[i] = best[i].min(t.elapsed().as_secs_f64());
                if sols.len() == i {
                    sols.push(r);
                }
            }
        }
        let (a, b) = (&sols[0], &sols[1]);
        let dp = a.split.p_ice.iter().zip(&b.split.p_ice).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
        let de = a.split.p_em.iter().zip(&b.split.p_em).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
        println!(
            "h {h}: banded {:.3} ms ({} it), Clarabel {:.3} ms ({} it); fuel {:.9} vs {:.9} l; max |ΔP_ice| {dp:.3} W, |ΔP_em| {de:.3} W; certificate {:?}",
            1e3 * best[0], a.solution.iterations, 1e3 * best[1], b.solution.iterations, a.split.fuel, b.split.fuel, a.certificate()
        );
    }
    Ok(())
}

/// The LP as JSON: numbers in Rust's shortest round-trip form, which JSON parsers read back exactly.
fn lp_json(lp: &hev_optimize::lp::Lp, constant: f64) -> String {
    let num = |x: f64| format!("{x:?}");
    let rows = |rows: &[hev_optimize::lp::Row]| {
        let r: Vec<String> = rows
            .iter()
            .map(|(a, b)| {
                let terms: Vec<String> = a.iter().map(|&(j, v)| format!("[{j},{}]", num(v))).collect();
                format!("[[{}],{}]", terms.join(","), num(*b))
            })
            .collect();
        format!("[{}]", r.join(","))
    };
    let q: Vec<String> = lp.q.iter().map(|&x| num(x)).collect();
    format!("{{\"q\":[{}],\"constant\":{},\"eq\":{},\"le\":{}}}\n", q.join(","), num(constant), rows(lp.equalities()), rows(lp.inequalities()))
}
