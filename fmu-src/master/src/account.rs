//! The energy account of a run, from its recorded rows (`results.csv`): where the fuel's energy
//! went. A figure is the change of a component's own cumulative output between the first and the
//! last row (exact: integrated by the FMU at every step) where one exists, else a trapezoidal
//! integral over the recorded points (as exact as the recording interval resolves the power):
//!
//! - **fuel energy**: the Engine's `fuel_volume` times the fuel's density and heating value
//!   (`rho_fuel`, `q_HV`, eq. 2.10's q_HV: the Engine's defaults or the run's settings);
//! - **ICE work**: the Driveline's `E_ice`, the engine's torque's work on it (net: the drag of a
//!   motored engine counts against it), and the **mean ICE efficiency** ICE work / fuel energy;
//! - **EM work**, motoring and generating apart (integrated over the rows): the traction
//!   machine's `p_mechanical`, its positive and negative parts; the series generator's likewise,
//!   its mechanical power `T_em · omega_gen` (positive when it drives the genset shaft, as the
//!   Driveline counts it);
//! - **regenerated braking energy**: the traction machine's generating work at the points where
//!   the wheels drive the drive shaft (shaft torque times wheel speed below zero): the car's
//!   motion is then the only source of what it generates (the series traction machine's
//!   generating is all of that kind; the parallel one's also charges from the ICE while driving);
//! - **friction-braked energy**: the Driveline's `E_brake`;
//! - **battery losses**: the Battery's `E_loss`, its Joule losses in R_i (eq. 2.16);
//! - **engine-on time**: the time the Engine reports `running`.
//!
//! The account closes on the Driveline's balance ([`crate::trace::energy_audit`], the one
//! definition): the Driveline's own works of the machines (`E_em`, `E_gen`) replaced by the
//! integrals above, its other terms as it reports them. Its residual is what the recorded rows
//! miss of the Driveline's exact balance: about 1e-5 of the work in when every step is recorded,
//! and more where the recording interval is coarse against the machines' power changes (up to
//! 7 % of a 40 s US06 run recorded every 0.1 s): the account says so rather than hiding it.

use crate::study::Results;
use crate::trace::{self, EnergyAudit};
use crate::vehicle::VehicleConfig;
use std::fmt::Write as _;

/// The energy account of one run (energies in J). `None`: the car has no such part.
#[derive(Debug, Clone, PartialEq)]
pub struct Account {
    pub fuel_energy_j: f64,
    pub ice_work_j: f64,
    pub em_motoring_j: Option<f64>,
    pub em_generating_j: Option<f64>,
    pub generator_motoring_j: Option<f64>,
    pub generator_generating_j: Option<f64>,
    pub regenerated_braking_j: Option<f64>,
    pub friction_braked_j: f64,
    pub battery_loss_j: Option<f64>,
    pub engine_on_s: f64,
    /// The Driveline's balance with the integrated works in place of its own.
    pub closure: EnergyAudit,
}

/// The recorded columns the account reads.
const FUEL_VOLUME: &str = "engine.fuel_volume";
const E_ICE: &str = "driveline.E_ice";
const RUNNING: &str = "engine.running";
const P_EM: &str = "em.p_mechanical";
const T_GEN: &str = "generator.T_em";
const OMEGA_GEN: &str = "driveline.omega_gen";
const SHAFT_TORQUE: &str = "driveline.shaft_torque";
const OMEGA_WHEEL: &str = "driveline.omega_wheel";
const E_BRAKE: &str = "driveline.E_brake";
/// The Battery's Joule losses, the one column the account adds to a hybrid's recording.
pub const BATTERY_LOSS: &str = "battery.E_loss";

/// The CSV header of [`Account::csv_cells`] (energies in MJ).
pub const CSV_HEADER: &str = "fuel_energy_mj,ice_work_mj,ice_efficiency,em_motoring_mj,em_generating_mj,generator_motoring_mj,\
                              generator_generating_mj,regenerated_braking_mj,friction_braked_mj,battery_loss_mj,engine_on_s,account_residual";

/// ∫ f(x) dt over the recorded points, trapezoidal.
fn integral(time: &[f64], x: &[f64], f: impl Fn(usize, f64) -> f64) -> f64 {
    (1..time.len().min(x.len())).map(|i| 0.5 * (f(i - 1, x[i - 1]) + f(i, x[i])) * (time[i] - time[i - 1])).sum()
}

/// The change of a cumulative column between the first and the last row.
fn change(r: &Results, name: &str) -> Option<f64> {
    let c = r.column(name)?;
    Some(c.last()? - c.first()?)
}

impl Account {
    /// The account of the run of `cfg` recorded in `r`; an error names a column it needs that
    /// the results lack.
    pub fn of_run(cfg: &VehicleConfig, r: &Results) -> Result<Account, String> {
        let need = |name: &str| r.column(name).ok_or_else(|| format!("the energy account needs the recorded column {name}"));
        let t = &r.time;
        let engine = hev_physics::engine::EngineParameters::default();
        // The Engine's rho_fuel is in kg/l (EngineParameters' in kg/m³).
        let rho = cfg.real_setting("engine", "rho_fuel").unwrap_or(engine.rho_fuel * 1e-3);
        let q_hv = cfg.real_setting("engine", "q_HV").unwrap_or(engine.q_hv);
        let fuel_energy_j = change(r, FUEL_VOLUME).ok_or_else(|| format!("the energy account needs the recorded column {FUEL_VOLUME}"))? * rho * q_hv;
        let ice_work_j = change(r, E_ICE).ok_or_else(|| format!("the energy account needs the recorded column {E_ICE}"))?;
        let engine_on_s = integral(t, &need(RUNNING)?, |_, on| if on > 0.5 { 1.0 } else { 0.0 });
        let friction_braked_j = change(r, E_BRAKE).ok_or_else(|| format!("the energy account needs the recorded column {E_BRAKE}"))?;
        let (mut em_motoring_j, mut em_generating_j, mut regenerated_braking_j) = (None, None, None);
        if let Some(p) = r.column(P_EM) {
            let wheel: Vec<f64> = need(SHAFT_TORQUE)?.iter().zip(&need(OMEGA_WHEEL)?).map(|(a, b)| a * b).collect();
            em_motoring_j = Some(integral(t, &p, |_, x| x.max(0.0)));
            em_generating_j = Some(integral(t, &p, |_, x| (-x).max(0.0)));
            regenerated_braking_j = Some(integral(t, &p, |i, x| if wheel[i] < 0.0 { (-x).max(0.0) } else { 0.0 }));
        }
        let (mut generator_motoring_j, mut generator_generating_j) = (None, None);
        if let Some(torque) = r.column(T_GEN) {
            let p: Vec<f64> = torque.iter().zip(&need(OMEGA_GEN)?).map(|(a, b)| a * b).collect();
            generator_motoring_j = Some(integral(t, &p, |_, x| x.max(0.0)));
            generator_generating_j = Some(integral(t, &p, |_, x| (-x).max(0.0)));
        }
        let battery_loss_j = change(r, BATTERY_LOSS);
        let net = |m: Option<f64>, g: Option<f64>| m.zip(g).map(|(m, g)| m - g);
        let integrated = [("E_em", net(em_motoring_j, em_generating_j)), ("E_gen", net(generator_motoring_j, generator_generating_j))];
        let mut terms = Vec::new();
        for (name, _) in trace::ENERGY_TERMS {
            let Some(c) = r.column(&format!("driveline.{name}")) else { continue };
            let (Some(&a), Some(&b)) = (c.first(), c.last()) else { continue };
            // a machine the car has not got: the Driveline's own (zero) term
            let own = integrated.iter().find(|(n, _)| n == name).and_then(|(_, w)| *w);
            terms.push(((*name).to_owned(), 0.0, own.unwrap_or(b - a)));
        }
        Ok(Account {
            fuel_energy_j,
            ice_work_j,
            em_motoring_j,
            em_generating_j,
            generator_motoring_j,
            generator_generating_j,
            regenerated_braking_j,
            friction_braked_j,
            battery_loss_j,
            engine_on_s,
            closure: trace::energy_audit(&terms),
        })
    }

    /// ICE work / fuel energy; `None` when the run burnt no fuel.
    pub fn ice_efficiency(&self) -> Option<f64> {
        (self.fuel_energy_j > 0.0).then(|| self.ice_work_j / self.fuel_energy_j)
    }

    /// The cells of [`CSV_HEADER`] (empty: the car has no such part, or no fuel burnt).
    pub fn csv_cells(&self) -> Vec<String> {
        let mj = |x: f64| (x / 1e6).to_string();
        let o = |x: Option<f64>| x.map(mj).unwrap_or_default();
        vec![
            mj(self.fuel_energy_j),
            mj(self.ice_work_j),
            self.ice_efficiency().map(|e| e.to_string()).unwrap_or_default(),
            o(self.em_motoring_j),
            o(self.em_generating_j),
            o(self.generator_motoring_j),
            o(self.generator_generating_j),
            o(self.regenerated_braking_j),
            mj(self.friction_braked_j),
            o(self.battery_loss_j),
            self.engine_on_s.to_string(),
            self.closure.residual().map(|r| format!("{r:e}")).unwrap_or_default(),
        ]
    }
}

/// The account table's header (markdown), energies in MJ.
pub const TABLE_HEADER: &str = "| fuel energy MJ | ICE work MJ | mean ICE efficiency | EM motoring / generating MJ | generator motoring / generating MJ | regenerated braking MJ | friction-braked MJ | battery losses MJ | engine on s | account residual |\n\
                                |---|---|---|---|---|---|---|---|---|---|";

/// The account's cells of a markdown row (no leading or trailing `|`).
pub fn table_cells(a: &Account) -> String {
    let mj = |x: Option<f64>| x.map_or("–".to_owned(), |v| format!("{:.3}", v / 1e6));
    let pair = |m: Option<f64>, g: Option<f64>| if m.is_none() && g.is_none() { "–".to_owned() } else { format!("{} / {}", mj(m), mj(g)) };
    let mut s = String::new();
    let _ = write!(
        s,
        "{} | {} | {} | {} | {} | {} | {} | {} | {:.1} | {}",
        mj(Some(a.fuel_energy_j)),
        mj(Some(a.ice_work_j)),
        a.ice_efficiency().map_or("–".to_owned(), |e| format!("{e:.3}")),
        pair(a.em_motoring_j, a.em_generating_j),
        pair(a.generator_motoring_j, a.generator_generating_j),
        mj(a.regenerated_braking_j),
        mj(Some(a.friction_braked_j)),
        mj(a.battery_loss_j),
        a.engine_on_s,
        a.closure.residual().map_or("–".to_owned(), |r| format!("{:.2} %", 100.0 * r)),
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::Topology;

    fn results(columns: &[(&str, &[f64])], time: &[f64]) -> Results {
        Results::from_rows(
            columns.iter().map(|(n, _)| (*n).to_owned()).collect(),
            time.to_vec(),
            &(0..time.len()).map(|i| columns.iter().map(|(_, c)| c[i]).collect()).collect::<Vec<_>>(),
        )
    }

    /// A parallel car over 3 s by hand: 1 s of the ICE at 10 kW with the EM charging at 2 kW,
    /// 1 s of the EM alone at 5 kW, 1 s braking with the EM generating 3 kW.
    #[test]
    fn the_account_by_hand_closes_on_the_drivelines_balance() {
        let time = [0.0, 1.0, 1.0, 2.0, 2.0, 3.0];
        let p_em = [-2e3, -2e3, 5e3, 5e3, -3e3, -3e3];
        let wheel = [1.0, 1.0, 1.0, 1.0, -1.0, -1.0];
        // 1e-3 l of fuel: 0.74 g, 32.56 kJ
        let fuel = [0.0, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3];
        let on = [1.0, 1.0, 0.0, 0.0, 0.0, 0.0];
        // the Driveline's own: work in 10 − 2 + 5 − 3 = 10 kJ, the brake 1 kJ, the road 8 kJ,
        // the car 1 kJ faster
        let ramp = |a: f64, b: f64, c: f64| [0.0, a, a, b, b, c];
        let r = results(
            &[
                (FUEL_VOLUME, &fuel),
                (RUNNING, &on),
                (P_EM, &p_em),
                (SHAFT_TORQUE, &wheel),
                (OMEGA_WHEEL, &[1.0; 6]),
                (E_BRAKE, &ramp(0.0, 0.0, 1e3)),
                (E_ICE, &ramp(10e3, 10e3, 10e3)),
                ("driveline.E_em", &ramp(-2e3, 3e3, 0.0)),
                ("driveline.E_road", &ramp(3e3, 6e3, 8e3)),
                ("driveline.E_kinetic", &[5e3, 10e3, 10e3, 8e3, 8e3, 6e3]),
                (BATTERY_LOSS, &ramp(40.0, 140.0, 150.0)),
            ],
            &time,
        );
        let a = Account::of_run(&VehicleConfig::new(Topology::Parallel), &r).unwrap();
        assert!((a.fuel_energy_j - 1e-3 * 0.74 * 44e6).abs() < 1e-6, "{a:?}");
        assert!((a.ice_work_j - 10e3).abs() < 1e-9);
        assert!((a.ice_efficiency().unwrap() - 10e3 / 32_560.0).abs() < 1e-12);
        assert_eq!((a.em_motoring_j, a.em_generating_j, a.regenerated_braking_j), (Some(5e3), Some(5e3), Some(3e3)));
        assert_eq!((a.generator_motoring_j, a.generator_generating_j), (None, None));
        assert_eq!((a.friction_braked_j, a.battery_loss_j, a.engine_on_s), (1e3, Some(150.0), 1.0));
        // 10 kJ in, 1 kJ kinetic energy gained, 9 kJ absorbed: closed
        assert_eq!(a.closure, EnergyAudit::Residual { relative: 0.0, work_in_j: 10e3 });
        // an integral off the Driveline's shows in the residual: the EM's motoring 1 kJ short
        let mut short = r.clone();
        let k = short.names.iter().position(|n| n == P_EM).unwrap();
        short.set(2, k, 4e3);
        short.set(3, k, 4e3);
        let b = Account::of_run(&VehicleConfig::new(Topology::Parallel), &short).unwrap();
        assert!((b.closure.residual().unwrap() + 1e3 / 9e3).abs() < 1e-12, "{:?}", b.closure);
    }

    #[test]
    fn the_fuel_energy_takes_the_runs_fuel_settings() {
        let mut cfg = VehicleConfig::new(Topology::Conventional);
        cfg.overrides.push(("engine".into(), "rho_fuel".into(), cosim::ssp::Value::Real(0.8)));
        cfg.overrides.push(("engine".into(), "q_HV".into(), cosim::ssp::Value::Real(40e6)));
        let r = results(&[(FUEL_VOLUME, &[0.0, 2e-3]), (E_ICE, &[0.0, 0.0]), (RUNNING, &[1.0, 1.0]), (E_BRAKE, &[0.0, 0.0])], &[0.0, 1.0]);
        let a = Account::of_run(&cfg, &r).unwrap();
        assert!((a.fuel_energy_j - 2e-3 * 0.8 * 40e6).abs() < 1e-6, "{a:?}");
        assert_eq!((a.em_motoring_j, a.battery_loss_j, a.ice_efficiency()), (None, None, Some(0.0)));
        let missing = results(&[(FUEL_VOLUME, &[0.0, 2e-3])], &[0.0, 1.0]);
        assert_eq!(Account::of_run(&cfg, &missing).unwrap_err(), "the energy account needs the recorded column driveline.E_ice");
    }
}
