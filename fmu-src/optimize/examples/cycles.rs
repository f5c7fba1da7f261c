//! The horizon study on every shipped cycle (thesis §5.1: "should also be tested for other
//! cycles"): `cargo run --release -p hev-optimize --example cycles [OUT_DIR]`. Prints the
//! improvement [%] over PH = 0 for the thesis's linear model and the accurate SOCP model.

use hev_optimize::convex::{self, AccurateModel, BatteryForm};
use hev_optimize::linear::{self, THESIS_TABLE_4_2};
use hev_optimize::model::{LinearProblem, PowerDemand, Vehicle};
use hev_physics::cycle::DriveCycle;
use std::io::Write;
use std::path::{Path, PathBuf};

fn main() -> Result<(), String> {
    let out = std::env::args().nth(1).map(PathBuf::from);
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../cycles");
    let mut csv = String::from("cycle,model,PH_s,FC_l_per_10km,I_pct\n");
    let phs: Vec<u32> = THESIS_TABLE_4_2.iter().map(|r| r.0).collect();
    print!("{:<8} {:<9} {:>7} |", "cycle", "model", "PH0 FC");
    for ph in &phs[1..] {
        print!(" {:>6}", format!("{ph} s"));
    }
    println!("   (improvement [%] over PH = 0; the last column is the whole cycle)");
    for name in ["NEDC", "UDDS", "FTP75", "HWFET", "US06", "WLTC3b"] {
        let path = dir.join(format!("{name}.csv"));
        let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let d = PowerDemand::from_cycle(&DriveCycle::from_csv(&text, &path.display().to_string())?, &Vehicle::default(), 1.0)?;
        let per10 = 10_000.0 / d.distance;
        let pb = LinearProblem::thesis(&d);
        let mut acc = AccurateModel::default_for(1.0)?;
        // The ICE alone must be able to propel the car (§4.4.1), as in the linear problem.
        acc.p_ice_max = acc.p_ice_max.max(pb.p_ice_max);
        for model in ["thesis", "accurate"] {
            let mut fcs = Vec::new();
            for &ph in &phs {
                let h = (ph as usize).min(d.len());
                let fuel = if model == "thesis" {
                    linear::split_with_horizon(&pb, &d, h)?.fuel
                } else {
                    convex::split_with_horizon(&acc, &d, h, BatteryForm::Cone)?.fuel
                };
                fcs.push(fuel * per10);
            }
            print!("{name:<8} {model:<9} {:>7.4} |", fcs[0]);
            for (ph, fc) in phs.iter().zip(&fcs) {
                let i = 100.0 * (1.0 - fc / fcs[0]);
                if *ph > 0 {
                    print!(" {i:>6.2}");
                }
                csv.push_str(&format!("{name},{model},{ph},{fc:.5},{i:.3}\n"));
            }
            println!();
        }
    }
    if let Some(out) = out {
        std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
        let p = out.join("horizon_study_cycles.csv");
        std::fs::File::create(&p).and_then(|mut f| f.write_all(csv.as_bytes())).map_err(|e| format!("{}: {e}", p.display()))?;
        println!("wrote {}", p.display());
    }
    Ok(())
}
