//! Trace-miss reporting: did the car drive the cycle it was given?
//!
//! As NREL FASTSim reports every run (its default tolerances: speed 1 m/s, distance 0.1 %,
//! energy audit 0.2 %) and as SAE J2951 rates a driver (RMSSE, the root mean square of the speed
//! error, and the time outside the EPA band of ±2 mph / ±1 s). Everything here works on the
//! recorded trace (the rows of `results.csv`), so a user can recompute each figure from it:
//!
//! - **speed error**: `v_vehicle − v_demand` at each recorded point, RMS (every point weighted
//!   alike) and maximum of its magnitude;
//! - **time outside the EPA band**: a recorded point at `t` is outside if the vehicle's speed lies
//!   outside `[min v_demand over [t − 1 s, t + 1 s] − 2 mph, max v_demand over the same window +
//!   2 mph]` (the window over the recorded demand); each point stands for half the interval to
//!   each neighbour (`(t_(i+1) − t_(i−1))/2`, half an interval at the ends), so the weights add
//!   up to the run's duration;
//! - **distance**: the distance driven (the Driveline's `distance` at the end) against the
//!   cycle's over the simulated interval `[0, t_end]` (exact for the piecewise-linear cycle);
//! - **energy audit**: the Driveline's mechanical balance from its energy outputs,
//!   `(work in − change of stored energy − energy absorbed) / work in`, each term classified once
//!   in [`ENERGY_TERMS`];
//! - **stranding**: the car stands still (below [`STANDSTILL_SPEED`]) while the cycle demands
//!   motion (above [`MOTION_DEMAND`]) for [`STRAND_SECONDS`] or more ([`StrandWatch`], checked at
//!   each recorded point as the run goes, O(1) per point).

/// FASTSim's speed tolerance: the maximum speed error [m/s].
pub const SPEED_TOLERANCE: f64 = 1.0;
/// FASTSim's distance tolerance: the distance driven against the cycle's, relative.
pub const DISTANCE_TOLERANCE: f64 = 1e-3;
/// FASTSim's energy-audit tolerance, relative to the work in.
pub const ENERGY_AUDIT_TOLERANCE: f64 = 2e-3;
/// The EPA band's speed half-width (SAE J2951): 2 mph [m/s].
pub const EPA_BAND_SPEED: f64 = 2.0 * 0.44704;
/// The EPA band's time half-width (SAE J2951) \[s\].
pub const EPA_BAND_TIME: f64 = 1.0;
/// Below this speed the car counts as standing still [m/s] (the speed of a car that has
/// stopped, well below any cycle's creeping speed).
pub const STANDSTILL_SPEED: f64 = 0.1;
/// Above this demanded speed the cycle asks for motion [m/s] (3.6 km/h: a launch is under way).
pub const MOTION_DEMAND: f64 = 1.0;
/// Standing still while the cycle demands motion this long \[s\] is stranding: longer than any
/// launch lag of a car that can still launch (a slow launch reaches 0.1 m/s within a second or
/// two of the demand passing 1 m/s).
pub const STRAND_SECONDS: f64 = 5.0;

/// `|x| ≤ tolerance`; a NaN is never within.
pub fn within(x: f64, tolerance: f64) -> bool {
    x.abs() <= tolerance
}

/// What an energy output of the Driveline is in its balance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EnergyRole {
    /// Work done on the driveline since the start (the engines' torques, the energy a ratio
    /// change adds to the engines' inertia, a starter's work).
    WorkIn,
    /// Energy stored now (kinetic, elastic): its change over the run counts.
    Stored,
    /// Energy taken out since the start: dissipated (brake, road load, shaft damping, clutch)
    /// or potential energy gained on the grade.
    Absorbed,
}

/// The Driveline's energy outputs and their role, the one list the audit reads
/// (modelDescription/Driveline.xml). The audit uses those the Driveline provides; a Driveline
/// output named `E_*` that is not listed here makes the audit refuse (it would be incomplete).
pub const ENERGY_TERMS: &[(&str, EnergyRole)] = &[
    ("E_ice", EnergyRole::WorkIn),
    ("E_em", EnergyRole::WorkIn),
    ("E_gen", EnergyRole::WorkIn),
    ("E_ratio", EnergyRole::WorkIn),
    ("E_starter", EnergyRole::WorkIn),
    ("E_kinetic", EnergyRole::Stored),
    ("E_shaft_potential", EnergyRole::Stored),
    ("E_brake", EnergyRole::Absorbed),
    ("E_road", EnergyRole::Absorbed),
    ("E_grade", EnergyRole::Absorbed),
    ("E_shaft_damping", EnergyRole::Absorbed),
    ("E_clutch", EnergyRole::Absorbed),
];

/// The role of the Driveline output `name` in the audit, if it is one of [`ENERGY_TERMS`].
pub fn energy_role(name: &str) -> Option<EnergyRole> {
    ENERGY_TERMS.iter().find(|(n, _)| *n == name).map(|(_, r)| *r)
}

/// The speed error [m/s] of a trace: (RMS, maximum magnitude).
pub fn speed_error(v: &[f64], v_demand: &[f64]) -> (f64, f64) {
    let n = v.len().min(v_demand.len());
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let (sq, max) = v.iter().zip(v_demand).fold((0.0, 0.0f64), |(s, m), (a, b)| (s + (a - b) * (a - b), m.max((a - b).abs())));
    ((sq / n as f64).sqrt(), max)
}

/// For each point `i`: the minimum and maximum of `x` over the points `j` with
/// `|t_j − t_i| ≤ w` (`t` increasing). Sliding window with monotonic queues, O(n).
fn window_min_max(t: &[f64], x: &[f64], w: f64) -> Vec<(f64, f64)> {
    use std::collections::VecDeque;
    let n = t.len().min(x.len());
    let eps = 1e-9 * w.max(1.0);
    let (mut lo, mut hi): (VecDeque<usize>, VecDeque<usize>) = (VecDeque::new(), VecDeque::new());
    let mut next = 0;
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        while next < n && t[next] <= t[i] + w + eps {
            while lo.back().is_some_and(|&j| x[j] >= x[next]) {
                lo.pop_back();
            }
            lo.push_back(next);
            while hi.back().is_some_and(|&j| x[j] <= x[next]) {
                hi.pop_back();
            }
            hi.push_back(next);
            next += 1;
        }
        while lo.front().is_some_and(|&j| t[j] < t[i] - w - eps) {
            lo.pop_front();
        }
        while hi.front().is_some_and(|&j| t[j] < t[i] - w - eps) {
            hi.pop_front();
        }
        // the window holds at least point i itself
        let a = lo.front().map_or(x[i], |&j| x[j]);
        let b = hi.front().map_or(x[i], |&j| x[j]);
        out.push((a, b));
    }
    out
}

/// Time \[s\] the speed `v` spends outside the EPA band around `v_demand` (see the module's
/// documentation), on a trace recorded at the increasing times `t`.
pub fn time_outside_band(t: &[f64], v: &[f64], v_demand: &[f64]) -> f64 {
    let n = t.len().min(v.len()).min(v_demand.len());
    if n < 2 {
        return 0.0;
    }
    let band = window_min_max(&t[..n], &v_demand[..n], EPA_BAND_TIME);
    (0..n)
        .filter(|&i| v[i] < band[i].0 - EPA_BAND_SPEED || v[i] > band[i].1 + EPA_BAND_SPEED)
        .fold(0.0, |sum, i| sum + 0.5 * (t[(i + 1).min(n - 1)] - t[i.saturating_sub(1)]))
}

/// The distance \[m\] of a piecewise-linear trace of `(time, speed)` points from its first point
/// to `until` (speed held after the last point).
pub fn distance_until(points: impl IntoIterator<Item = (f64, f64)>, until: f64) -> f64 {
    let mut d = 0.0;
    let mut prev: Option<(f64, f64)> = None;
    for (t, v) in points {
        if let Some((t0, v0)) = prev {
            if until <= t0 {
                return d;
            }
            if until < t {
                let v_end = v0 + (v - v0) * (until - t0) / (t - t0);
                return d + 0.5 * (v0 + v_end) * (until - t0);
            }
            d += 0.5 * (v0 + v) * (t - t0);
        }
        prev = Some((t, v));
    }
    match prev {
        Some((t, v)) if until > t => d + v * (until - t),
        _ => d,
    }
}

/// The Driveline's energy balance over a run.
#[derive(Debug, Clone, PartialEq)]
pub enum EnergyAudit {
    /// (work in − change of stored energy − energy absorbed) / work in, with the work in \[J\].
    Residual { relative: f64, work_in_j: f64 },
    /// Why there is no residual.
    NotAvailable(String),
}

impl EnergyAudit {
    pub fn residual(&self) -> Option<f64> {
        match self {
            EnergyAudit::Residual { relative, .. } => Some(*relative),
            EnergyAudit::NotAvailable(_) => None,
        }
    }
}

/// The audit from the Driveline's energy outputs: `terms` are `(name, value at the start, value
/// at the end)` of every `E_*` output the Driveline provides.
pub fn energy_audit(terms: &[(String, f64, f64)]) -> EnergyAudit {
    let unknown: Vec<&str> = terms.iter().filter(|(n, _, _)| energy_role(n).is_none()).map(|(n, _, _)| n.as_str()).collect();
    if !unknown.is_empty() {
        return EnergyAudit::NotAvailable(format!(
            "the Driveline's energy output(s) {} are not classified in the audit's list (trace.rs ENERGY_TERMS)",
            unknown.join(", ")
        ));
    }
    let has = |role: EnergyRole| terms.iter().any(|(n, _, _)| energy_role(n) == Some(role));
    if !(has(EnergyRole::WorkIn) && has(EnergyRole::Stored)) {
        return EnergyAudit::NotAvailable("the Driveline provides no work or no stored-energy output".into());
    }
    let (mut work_in, mut stored, mut absorbed) = (0.0, 0.0, 0.0);
    for (name, start, end) in terms {
        match energy_role(name) {
            Some(EnergyRole::WorkIn) => work_in += end - start,
            Some(EnergyRole::Stored) => stored += end - start,
            Some(EnergyRole::Absorbed) => absorbed += end - start,
            None => {}
        }
    }
    if work_in == 0.0 || !work_in.is_finite() {
        return EnergyAudit::NotAvailable(format!("no work done on the driveline ({work_in} J)"));
    }
    EnergyAudit::Residual { relative: (work_in - stored - absorbed) / work_in, work_in_j: work_in }
}

/// A stranding: the car stood still from `since` while the cycle demanded motion, and still did
/// at `at` = `since` + [`STRAND_SECONDS`] or later.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stranding {
    pub since_s: f64,
    pub at_s: f64,
    /// The demanded speed at `at` [km/h].
    pub demand_kmh: f64,
}

/// Watches the recorded points for stranding as the run goes (O(1) per point).
#[derive(Debug, Clone, Default)]
pub struct StrandWatch {
    /// Start of the current spell of standing still while motion is demanded.
    spell: Option<f64>,
    last_t: f64,
    /// The first stranding.
    pub first: Option<Stranding>,
    /// Total time of the spells that became strandings [s].
    closed_s: f64,
}

impl StrandWatch {
    /// One recorded point: time \[s\], vehicle speed and demanded speed [m/s].
    pub fn observe(&mut self, t: f64, v: f64, v_demand: f64) {
        if v < STANDSTILL_SPEED && v_demand > MOTION_DEMAND {
            let since = *self.spell.get_or_insert(t);
            if self.first.is_none() && t - since >= STRAND_SECONDS - 1e-9 {
                self.first = Some(Stranding { since_s: since, at_s: t, demand_kmh: v_demand * 3.6 });
            }
        } else if let Some(since) = self.spell.take() {
            self.close(since, self.last_t);
        }
        self.last_t = t;
    }

    fn close(&mut self, since: f64, until: f64) {
        if until - since >= STRAND_SECONDS - 1e-9 {
            self.closed_s += until - since;
        }
    }

    /// Total time \[s\] spent in strandings (spells of at least [`STRAND_SECONDS`]), up to the
    /// last point observed.
    pub fn stranded_s(&self) -> f64 {
        let open = self.spell.map_or(0.0, |since| if self.last_t - since >= STRAND_SECONDS - 1e-9 { self.last_t - since } else { 0.0 });
        self.closed_s + open
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    #[test]
    fn speed_error_rms_and_max_by_hand() {
        // errors 0, 1, -1, 2 m/s: RMS sqrt(6/4), max 2
        let (rms, max) = speed_error(&[5.0, 6.0, 4.0, 7.0], &[5.0, 5.0, 5.0, 5.0]);
        assert!(close(rms, 1.5f64.sqrt()), "{rms}");
        assert!(close(max, 2.0), "{max}");
    }

    #[test]
    fn band_is_widened_by_one_second_each_way() {
        // demand a ramp d(t) = t m/s sampled at 1 s; a car 1.5 m/s behind (0 until it starts) is
        // outside ±2 mph of the demand at the same instant, but inside the band of t ± 1 s:
        // the window's minimum is t − 1, the lower edge t − 1.894.
        let t: Vec<f64> = (0..=10).map(f64::from).collect();
        let d = t.clone();
        let lag = |s: f64| t.iter().map(|x| (x - s).max(0.0)).collect::<Vec<_>>();
        assert!(close(time_outside_band(&t, &lag(1.5), &d), 0.0));
        // 2.5 m/s behind: outside from t = 2 (v 0 < 1 − 0.894) to the end: eight whole seconds
        // and the last point's half second.
        assert!(close(time_outside_band(&t, &lag(2.5), &d), 8.5));
    }

    #[test]
    fn a_two_point_trace_outside_the_band_is_outside_all_along() {
        // each point takes half of its neighbouring intervals: 0.5 + 0.5 s over [0, 1] s
        let d = [10.0, 10.0];
        assert!(close(time_outside_band(&[0.0, 1.0], &[0.0, 0.0], &d), 1.0));
        assert!(close(time_outside_band(&[0.0], &[0.0], &d[..1]), 0.0), "one point spans no time");
    }

    #[test]
    fn band_catches_a_single_point_above_or_below() {
        let t: Vec<f64> = (0..=10).map(|k| f64::from(k) * 0.5).collect();
        let d = vec![10.0; t.len()];
        let mut v = d.clone();
        v[4] = 10.0 + EPA_BAND_SPEED + 0.01; // above: 0.5 s
        v[7] = 10.0 - EPA_BAND_SPEED + 0.01; // inside
        v[10] = 10.0 - EPA_BAND_SPEED - 0.01; // below, last point: 0.25 s
        assert!(close(time_outside_band(&t, &v, &d), 0.75));
    }

    #[test]
    fn window_extremes_over_a_step() {
        // demand steps from 0 to 10 at t = 3 (0.5 s samples): the window of t = 2 reaches 3
        let t: Vec<f64> = (0..=12).map(|k| f64::from(k) * 0.5).collect();
        let x: Vec<f64> = t.iter().map(|&s| if s >= 3.0 { 10.0 } else { 0.0 }).collect();
        let w = window_min_max(&t, &x, 1.0);
        assert_eq!(w[3], (0.0, 0.0)); // t = 1.5: window 0.5..2.5
        assert_eq!(w[4], (0.0, 10.0)); // t = 2: window 1..3
        assert_eq!(w[7], (0.0, 10.0)); // t = 3.5: window 2.5..4.5
        assert_eq!(w[8], (10.0, 10.0)); // t = 4: window 3..5
        assert_eq!(w[12], (10.0, 10.0)); // t = 6, the last: window 5..6
    }

    #[test]
    fn distance_of_a_piecewise_linear_cycle() {
        // 0 -> 10 m/s over 10 s, then 10 m/s for 10 s: 50 m + 100 m
        let p = [(0.0, 0.0), (10.0, 10.0), (20.0, 10.0)];
        assert!(close(distance_until(p, 20.0), 150.0));
        assert!(close(distance_until(p, 5.0), 12.5));
        assert!(close(distance_until(p, 15.0), 100.0));
        assert!(close(distance_until(p, 0.0), 0.0));
        assert!(close(distance_until(p, 22.0), 170.0));
    }

    fn terms(list: &[(&str, f64, f64)]) -> Vec<(String, f64, f64)> {
        list.iter().map(|(n, a, b)| (n.to_string(), *a, *b)).collect()
    }

    #[test]
    fn energy_audit_by_hand() {
        // in: 1000 (ICE) − 100 (EM regenerating) + 10 (ratio) = 910 J; stored: kinetic 50 -> 150
        // (+100); absorbed: road 500, brake 200, clutch 6, grade 100: residual 910 − 100 − 806 = 4
        let t = terms(&[
            ("E_ice", 0.0, 1000.0),
            ("E_em", 0.0, -100.0),
            ("E_ratio", 0.0, 10.0),
            ("E_kinetic", 50.0, 150.0),
            ("E_road", 0.0, 500.0),
            ("E_brake", 0.0, 200.0),
            ("E_clutch", 0.0, 6.0),
            ("E_grade", 0.0, 100.0),
        ]);
        match energy_audit(&t) {
            EnergyAudit::Residual { relative, work_in_j } => {
                assert!(close(work_in_j, 910.0));
                assert!(close(relative, 4.0 / 910.0), "{relative}");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn energy_audit_refuses_an_unknown_term() {
        let t = terms(&[("E_ice", 0.0, 1000.0), ("E_kinetic", 0.0, 1000.0), ("E_mystery", 0.0, 5.0)]);
        match energy_audit(&t) {
            EnergyAudit::NotAvailable(why) => assert!(why.contains("E_mystery"), "{why}"),
            other => panic!("{other:?}"),
        }
        assert!(energy_audit(&terms(&[("E_road", 0.0, 5.0)])).residual().is_none());
    }

    #[test]
    fn every_energy_output_of_the_driveline_is_classified() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../modelDescription/Driveline.xml");
        let md = fmi_model_description::ModelDescription::read(&path).unwrap();
        let outputs: Vec<&str> = md
            .variables()
            .iter()
            .filter(|v| v.causality == fmi_model_description::Causality::Output && v.name.starts_with("E_"))
            .map(|v| v.name.as_str())
            .collect();
        assert!(outputs.len() >= 11, "{outputs:?}");
        for n in outputs {
            assert!(energy_role(n).is_some(), "{n} is not in ENERGY_TERMS");
        }
    }

    /// Points every 0.1 s (as integers, no drift) through `f(t) -> (v, v_demand)`.
    fn watch(until_s: u32, f: impl Fn(f64) -> (f64, f64)) -> StrandWatch {
        let mut w = StrandWatch::default();
        for k in 0..=until_s * 10 {
            let t = f64::from(k) / 10.0;
            let (v, d) = f(t);
            w.observe(t, v, d);
        }
        w
    }

    #[test]
    fn stranded_after_five_seconds_standing_still() {
        // demand 2 m/s from t = 1 s, the car never moves: stranded at t = 6 s
        let w = watch(20, |t| (0.0, if t >= 1.0 { 2.0 } else { 0.0 }));
        let s = w.first.unwrap();
        assert!(close(s.since_s, 1.0) && close(s.at_s, 6.0), "{s:?}");
        assert!(close(s.demand_kmh, 7.2));
        assert!(close(w.stranded_s(), 19.0), "{}", w.stranded_s());
    }

    #[test]
    fn a_slow_launch_or_a_stop_is_not_stranding() {
        // the car launches 4.9 s after the demand passes 1 m/s
        let w = watch(20, |t| (if t >= 5.9 { 0.5 } else { 0.0 }, if t >= 1.0 { 2.0 } else { 0.0 }));
        assert!(w.first.is_none());
        assert!(close(w.stranded_s(), 0.0));
        // standing still while the cycle stands still, or creeps below 1 m/s
        let w = watch(30, |t| (0.0, if t < 10.0 { 0.0 } else { 0.9 }));
        assert!(w.first.is_none());
    }

    #[test]
    fn two_strandings_add_up() {
        // stands still 2..9 s (7 s) and 12..20 s (8 s), moves in between
        let w = watch(20, |t| (if (9.0..12.0).contains(&t) { 3.0 } else { 0.0 }, if t >= 2.0 { 3.0 } else { 0.0 }));
        assert!(close(w.first.unwrap().at_s, 7.0));
        assert!(close(w.stranded_s(), 6.9 + 8.0), "{}", w.stranded_s());
    }
}
