//! The series car's SOC correction (thesis 3.4: the start and end SOC made equal before the fuel
//! is counted) as the genset's cost of the SOC difference: the pack's energy between the end and
//! the start SOC (its open-circuit voltage integrated over the charge, eq. 2.16's source
//! voltage) times the genset's fuel per joule of electrical output at the one operating point it
//! ran at, measured in the same run. A deficit adds that fuel, a surplus takes it off.
//!
//! Where it is used: alone, on one run, in `hev simulate`'s summary (the one-run correction: a
//! single run cannot be preconditioned), where it leaves the start's effect described below
//! (NEDC 1.06 %); and in `hev reproduce chapter3` on the run that SAE J1711's preconditioning
//! ends with, whose SOC difference is then within `reproduce::BALANCED_SOC` (0.002) of zero, so
//! that the price of it hardly matters: the figure that table gives (the last paragraph).
//!
//! Why not the thesis's own wording, the surplus "driven electrically" at the cycle's electric
//! consumption: that values a unit of SOC at the run's average fuel per metre, which moves with
//! the SOC the run ended at (the run that charged has spent fuel on the battery too), and it has
//! no meaning for a deficit. Measured on NEDC from SOC_init 0.45 / 0.6 / 0.75 it gave 0.477 /
//! 0.505 / 0.587 l/10 km, a 20.9 % spread.
//!
//! Why not the literal rule, the run continued (the cycle repeated) until the SOC is back at its
//! start: it costs up to three more cycles per run and spreads as much (NEDC 0.485 / 0.492 /
//! 0.503, WLTC3b 0.625 / 0.609 / 0.589 l/10 km at the first return), its stop falling anywhere in
//! the cycle. This correction, over NEDC repeated four times, gives 0.493 / 0.495 / 0.500: the
//! start's own difference fades with the length of the run. A preconditioning cycle (SAE
//! J1711's) or the periodic regime's last cycle did not help before the demand start (below):
//! the thermostat's period spanned about three NEDCs (the SOC at the ends of four cycles from 0.6:
//! 0.584 / 0.525 / 0.741 / 0.449, from 0.45 a cycle out of phase), one cycle's raw figure moving
//! from 0.29 to 0.61 l/10 km with the phase it fell in; the four cycles' correction above (1.4 %)
//! took four times the run time.
//!
//! What it gives (2026-12-24, 1 ms, the sized machines, from 0.45 / 0.6 / 0.75), since the
//! series Controller starts its genset at its one point when the traction motor would leave the
//! battery less than the start's current, and runs it on to SOC_off (the demand start,
//! `hev_physics::controller`'s series strategy): NEDC 0.461 / 0.459 / 0.456 l/10 km, spread
//! 1.06 % (SAE J1711's regression over the three 0.456); WLTC3b 0.576 / 0.576 / 0.575, 0.08 %
//! (J1711 0.576); US06 0.833 / 0.837 / 0.835, 0.53 % (J1711 0.834). Before it: NEDC 0.486 /
//! 0.459 / 0.478, 5.7 % (J1711 0.475); WLTC3b 0.32 %; US06 4.2 %.
//!
//! Before the demand start, NEDC's spread was its runs', not the correction's: they followed
//! different genset trajectories (the hysteresis SOC_on 0.4 / SOC_off 0.8). From 0.6 the genset
//! ran at its operating point through the whole EUDC; from 0.45 and 0.75 it was off there, the
//! traction EM reached the battery's discharge limit on the EUDC's accelerations, the car fell
//! behind and the genset started at its boost point (79 s and 59 s, 0.115 to 0.118 l/MJ of
//! electrical output against the point's 0.108): 20 / 10 / 20 ml of fuel beyond the point's
//! price, and battery losses of 0.88 / 0.71 / 0.80 MJ. No price of the SOC difference alone
//! removed that (with the battery's losses in it NEDC spread 6.6 %; the literal recharge
//! through the charge losses 7.3 %). With the demand start every run starts its genset at the
//! first ECE acceleration to 32 km/h and the SOC stays near SOC_off after (all three end at
//! 0.765).
//!
//! Where NEDC's remaining 1.06 % comes from (the energy account of each run, recorded every
//! 0.1 s; a balanced run added, started at the 0.7654 the others end at). On the electrical bus
//! the genset's output is the traction machine's input plus the pack's OCV energy gained plus
//! the battery's I²R losses (eq. 2.16; closing within 0.002 MJ on NEDC, 0.02 on WLTC3b), so a
//! corrected figure is the point's price c times (the traction energy + the battery losses)
//! plus the fuel the genset burns off its point beyond c (starts, the boost point). Between the
//! runs from 0.45 and 0.75, in ml over the cycle (corrected 507.5 against 502.2, balanced
//! 501.1; c 108.3 ml/MJ in all): traction 0.0 (3.863 MJ in each); losses while charging from
//! the genset +16.0 (the 0.3 more SOC stored through the charge resistance, at the genset's
//! 33 A); losses while charging from regeneration alone -1.5 and while discharging -5.2 (the
//! run from 0.45 has its genset on 236 s longer, so its traction draws 0.37 MJ less from the
//! pack); the genset off its point -3.8 (0.24 MJ less generated there); the bus's residual
//! -0.1: +5.3 ml, 0.0048 l/10 km. What is left is thus the charge losses of the SOC
//! difference, two thirds of them offset by the run's trajectory: the higher the start, the
//! more often the genset starts and stops (11 / 13 / 14 starts from 0.45 / 0.6 / 0.75, 14 in
//! the balanced run), the longer it boosts (73 / 82 / 89 s) and the more the pack carries the
//! traction. The offset is the cycle's: on WLTC3b the same terms are +18.2 against -18.1
//! (0.08 %), on US06 +6.3 against -9.9 (its run from 0.6, +0.64 % from the balanced run, spends
//! 17.8 ml more in discharge losses than the one from 0.45). The fuel's slope over the pack
//! energy of the three runs (the price the runs themselves put on it) is 111.0 ml/MJ on NEDC,
//! 108.4 on WLTC3b, 105.1 on US06, against c's 108.3 to 108.6: above and below it, so no one
//! price of the SOC difference removes all three. Against the balanced runs (started at the
//! SOC the others end at: NEDC 0.455, WLTC3b 0.575, US06 0.832 l/10 km) the corrected figures
//! lie within +0.20 to +1.26 %, +0.06 to +0.13 %, +0.06 to +0.64 %.
//!
//! Prices measured against it (spread NEDC / WLTC3b / US06 from 0.45 / 0.6 / 0.75): the
//! surplus through the average charge loss (8.0 % of the terminal energy in) 2.7 / 0.72 /
//! 0.67 %; through the marginal loss, the pack energy plus the I²R loss of carrying the SOC
//! difference at the run's own charge-weighted charging current from the genset (R_charge
//! 0.76 Ω, 33 to 37 A) 2.61 / 1.43 / 1.63 %, both the other sign on NEDC: they price the
//! charge losses and not the trajectory's offset; the genset's mean fuel per joule over the
//! whole run (off-point running included) 0.05 / 1.10 / 1.32 %, NEDC's by coincidence; the
//! sensitivity method (chapter 4's: the fuel's slope over the SOC change by runs from SOC_init
//! ± 0.01, two more runs per figure) 1.22 / 0.74 / 21.3 %. Within ± 0.01 a run keeps its
//! genset's starts, so the local slope (NEDC 749 / 769 / 773 ml per unit SOC against the three
//! runs' 728) is the marginal loss's price again; and from 0.75 on US06 the end SOC follows
//! the start (0.545 / 0.565 from 0.74 / 0.76), leaving no SOC change to divide by. A demand
//! start that ran the genset only while the demand lasted kept the trajectories apart (WLTC3b
//! 3.95 %).
//!
//! What removes the start is SAE J1711's preconditioning (J1711's charge-sustaining test runs a
//! preconditioning cycle and measures the next; thesis 3.4's "run the electric machine until
//! the SOC values are equal"), which `hev reproduce chapter3` gives as its genset-corrected
//! figure: from each start the cycle run again from the SOC the previous run ended at until a
//! run ends within `reproduce::BALANCED_SOC` of its own start (at most `reproduce::BALANCE_RUNS`
//! repeats), that run corrected by this correction. With the demand start the series car's end
//! SOC hardly depends on its start, so one repeat balances NEDC and WLTC3b (within 1e-4) and
//! US06 from 0.45 and 0.6, two US06 from 0.75. Measured (2026-12-24, 1 ms, the sized machines,
//! from 0.45 / 0.6 / 0.75): NEDC 0.45491 / 0.45492 / 0.45491 l/10 km, spread 0.0016 %; WLTC3b
//! 0.5752 from each, 0.003 %; US06 0.8323 / 0.8313 / 0.8323, 0.11 % (not the correction's: the
//! three balanced repeats start within 2e-5 of SOC of each other, at 0.4647, end within 2e-5 of
//! their starts, and their raw figures differ as much, the cycle's own sensitivity to where its
//! genset events fall). With the thesis's
//! machines on US06 the SOC climbs run after run (0.709, 0.804, 0.871, 0.900 from 0.6) and no
//! repeat balances in three; the table then gives the last repeat's figure (none where, as
//! there, its genset never ran at its point) and says how far it ended from its start. It costs
//! the repeats: one to three more runs per start, three to nine per series row (19 in chapter
//! 3, against 6 for the balanced run from 0.6 alone). The energy account: [`crate::account`].

use crate::study::Results;
use crate::vehicle::{SERIES_P, VehicleConfig};
use hev_physics::battery::{BatteryParameters, NIMH_MODULE_OCV_CSV, read_ocv_csv};

/// The band around the series operating power `P_series` within which the engine counts as at
/// its operating point (relative): the genset's speed loop holds it within 0.1 % in steady
/// running (12.00 ± 0.01 kW recorded on NEDC); starts, the boost point and the overspeed cut lie
/// well outside.
pub const POINT_BAND: f64 = 0.03;

/// The recorded columns the correction reads.
pub const FUEL: &str = "engine.fuel_volume";
pub const P_ICE: &str = "engine.P_ice";
pub const P_GENERATOR: &str = "generator.p_electric";

/// The genset's fuel per electrical energy at its operating point, measured in a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GensetCost {
    /// Fuel per joule of the generator's electrical output [l/J].
    pub litres_per_joule: f64,
    /// The time the genset ran at its operating point \[s\].
    pub seconds: f64,
}

/// The genset's cost over the recorded intervals whose both ends have the engine's power within
/// [`POINT_BAND`] of `p_set` \[W\]: their fuel [l, cumulative `fuel`] over the generator's
/// electrical output (trapezoidal, `p_generator` < 0 when generating \[W\]). None when the genset
/// never ran at its point or delivered nothing there.
pub fn genset_cost(time: &[f64], fuel: &[f64], p_ice: &[f64], p_generator: &[f64], p_set: f64) -> Option<GensetCost> {
    let at_point = |p: f64| (p - p_set).abs() <= POINT_BAND * p_set;
    let (mut litres, mut joules, mut seconds) = (0.0, 0.0, 0.0);
    let n = time.len().min(fuel.len()).min(p_ice.len()).min(p_generator.len());
    for i in 1..n {
        if at_point(p_ice[i - 1]) && at_point(p_ice[i]) {
            let dt = time[i] - time[i - 1];
            litres += fuel[i] - fuel[i - 1];
            joules += -0.5 * (p_generator[i - 1] + p_generator[i]) * dt;
            seconds += dt;
        }
    }
    (joules > 0.0 && litres.is_finite()).then_some(GensetCost { litres_per_joule: litres / joules, seconds })
}

/// The series operating power of `cfg` \[W\]: its `controller.P_series` setting, or the vehicle's.
pub fn series_power(cfg: &VehicleConfig) -> f64 {
    cfg.real_setting("controller", "P_series").unwrap_or(SERIES_P)
}

/// The pack's energy between SOC `from` and `to` \[J\] (positive when `to` > `from`): its charge
/// capacity times the module count times the module OCV integrated over SOC (the built-in NiMH
/// curve; eq. 2.16's source voltage), from the Battery's defaults with the run's settings of
/// `battery.Q_max` and `battery.n_modules`.
pub fn pack_energy(cfg: &VehicleConfig, from: f64, to: f64) -> Result<f64, String> {
    use cosim::ssp::Value;
    let mut p = BatteryParameters::default();
    p.capacity_ah = cfg.real_setting("battery", "Q_max").unwrap_or(p.capacity_ah);
    for (c, name, v) in &cfg.overrides {
        if let ("battery", "n_modules", Value::Integer(n)) = (c.as_str(), name.as_str(), v) {
            p.n_modules = u32::try_from(*n).map_err(|_| format!("battery.n_modules = {n} is negative"))?;
        }
    }
    let ocv = read_ocv_csv(NIMH_MODULE_OCV_CSV, "built-in NiMH curve")?;
    // Midpoint rule on the piecewise-linear curve (knots every 0.1 of SOC): exact but for the
    // pieces that hold a knot, far below the recorded SOC's own resolution.
    const PIECES: usize = 200;
    let h = (to - from) / PIECES as f64;
    let integral: f64 = (0..PIECES).map(|k| ocv.eval(from + (k as f64 + 0.5) * h)).sum::<f64>() * h;
    Ok(p.capacity_ah * 3600.0 * f64::from(p.n_modules) * integral)
}

/// The fuel \[l\] of a series run corrected to its start SOC: `fuel_l` plus the genset's cost of
/// the pack energy from `soc_end` back to `soc_start`. None when the results lack a column it
/// reads or the genset never ran at its operating point (no measured cost).
pub fn corrected_fuel(cfg: &VehicleConfig, r: &Results, fuel_l: f64, soc_start: f64, soc_end: f64) -> Result<Option<f64>, String> {
    let (Some(fuel), Some(p_ice), Some(p_gen)) = (r.column(FUEL), r.column(P_ICE), r.column(P_GENERATOR)) else {
        return Ok(None);
    };
    let Some(cost) = genset_cost(&r.time, &fuel, &p_ice, &p_gen, series_power(cfg)) else {
        return Ok(None);
    };
    Ok(Some(fuel_l + cost.litres_per_joule * pack_energy(cfg, soc_end, soc_start)?))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::Topology;

    #[test]
    fn the_cost_counts_only_the_intervals_at_the_operating_point() {
        // 0–1 s at 12 kW (generator −10 kW, 1e-3 l), 1–2 s starting (5 kW, 1e-3 l), 2–3 s at the
        // point again (generator −11 kW, 1.1e-3 l): 2.1e-3 l over 21 kJ.
        let time = [0.0, 1.0, 2.0, 2.0, 3.0];
        let fuel = [0.0, 1e-3, 2e-3, 2e-3, 3.1e-3];
        let p_ice = [12e3, 12e3, 5e3, 12e3, 12e3];
        let p_gen = [-10e3, -10e3, -4e3, -11e3, -11e3];
        let c = genset_cost(&time, &fuel, &p_ice, &p_gen, 12e3).unwrap();
        assert!((c.litres_per_joule - 2.1e-3 / 21e3).abs() < 1e-15, "{c:?}");
        assert!((c.seconds - 2.0).abs() < 1e-12);
        assert_eq!(genset_cost(&time, &fuel, &[0.0; 5], &p_gen, 12e3), None);
    }

    #[test]
    fn the_pack_energy_is_the_ocv_integrated_over_the_charge() {
        let cfg = VehicleConfig::new(Topology::Series);
        // 6.2 A·h × 38 modules; between 0.5 and 0.6 the module OCV runs linearly from 7.691 to
        // 7.729 V: mean 7.710 V.
        let want = 6.2 * 3600.0 * 38.0 * 0.1 * 7.710;
        let e = pack_energy(&cfg, 0.5, 0.6).unwrap();
        assert!((e - want).abs() < 1e-6 * want, "{e} {want}");
        assert!((pack_energy(&cfg, 0.6, 0.5).unwrap() + e).abs() < 1e-6 * want);
    }
}
