//! The quasi-static vehicle of thesis eq. 4.2 and the parameters of the optimization problem of
//! Table 4.1, with every number taken from the physics crate's defaults (one source).

use hev_physics::battery::BatteryParameters;
use hev_physics::cycle::DriveCycle;
use hev_physics::driveline::DrivelineParameters;

/// Nominal voltage of one NiMH module \[V\] (Prius NHW11: 38 × 7.2 V = 273.6 V, the thesis's
/// U_max and its constant U_em of chapter 4).
pub const MODULE_NOMINAL_V: f64 = 7.2;

/// The thesis's linearised fuel model, eq. 4.7: ψ = 10⁻³ (0.1026 + 0.0001 P_ice\[W\]) l/s.
pub const PSI0_L_PER_S: f64 = 0.1026e-3;
/// Slope of eq. 4.7 [l/J].
pub const PSI1_L_PER_J: f64 = 1e-7;

/// The quasi-static road-load vehicle of eq. 4.2, with the Driveline FMU's default
/// coefficients.
#[derive(Debug, Clone, PartialEq)]
pub struct Vehicle {
    pub mass: f64,
    pub c_d: f64,
    pub area: f64,
    pub c_rr: f64,
    /// Linear road-load term F1 [N/(m/s)] (0 by default).
    pub f1: f64,
    pub rho_air: f64,
    pub g: f64,
}

impl Default for Vehicle {
    fn default() -> Self {
        let d = DrivelineParameters::default();
        Vehicle { mass: d.mass, c_d: d.c_d, area: d.area, c_rr: d.c_rr, f1: d.f1, rho_air: d.rho_air, g: d.g }
    }
}

/// The cycle sampled for the optimization: P_prop per sample interval and the distance.
#[derive(Debug, Clone, PartialEq)]
pub struct PowerDemand {
    /// Sample time T_s \[s\].
    pub ts: f64,
    /// P_prop\[k\] \[W\] over the interval [k T_s, (k+1) T_s].
    pub p_prop: Vec<f64>,
    /// Mean speed over each interval [m/s].
    pub v_mean: Vec<f64>,
    /// Distance \[m\].
    pub distance: f64,
}

impl PowerDemand {
    /// Eq. 4.2, P_prop = v (m dv/dt + F_a + F_r), sampled as the QSS toolbox does: over each
    /// interval the mean speed v̄ = (v_k + v_{k+1})/2 and the acceleration (v_{k+1} − v_k)/T_s;
    /// F_a = ½ ρ C_d A v̄², F_r = m g C_rr (+ F1 v̄) while moving (v̄ > 0).
    pub fn from_cycle(cycle: &DriveCycle, vehicle: &Vehicle, ts: f64) -> Result<Self, String> {
        if !(ts.is_finite() && ts > 0.0) {
            return Err(format!("sample time {ts} s must be positive"));
        }
        let t0 = cycle.start_time();
        let n = ((cycle.end_time() - t0) / ts + 1e-9).floor() as usize;
        let v: Vec<f64> = (0..=n).map(|k| cycle.speed(t0 + k as f64 * ts)).collect();
        Ok(Self::from_speeds(&v, vehicle, ts))
    }

    /// The same from speed samples [m/s] at 0, T_s, 2 T_s, ...
    pub fn from_speeds(v: &[f64], vehicle: &Vehicle, ts: f64) -> Self {
        let mut p_prop = Vec::new();
        let mut v_mean = Vec::new();
        for w in v.windows(2) {
            let vm = 0.5 * (w[0] + w[1]);
            let acc = (w[1] - w[0]) / ts;
            let moving = if vm > 0.0 { vehicle.mass * vehicle.g * vehicle.c_rr + vehicle.f1 * vm } else { 0.0 };
            let f_air = 0.5 * vehicle.rho_air * vehicle.c_d * vehicle.area * vm * vm;
            p_prop.push(vm * (vehicle.mass * acc + f_air + moving));
            v_mean.push(vm);
        }
        let distance = v_mean.iter().sum::<f64>() * ts;
        PowerDemand { ts, p_prop, v_mean, distance }
    }

    /// A slice of samples `[a, b)` as its own demand (distance of that slice).
    pub fn slice(&self, a: usize, b: usize) -> PowerDemand {
        let v_mean = self.v_mean[a..b].to_vec();
        PowerDemand { ts: self.ts, p_prop: self.p_prop[a..b].to_vec(), distance: v_mean.iter().sum::<f64>() * self.ts, v_mean }
    }

    /// The demand limited to `p_max` \[W\], the most the powertrain can deliver (US06 asks more
    /// of the 1.15 L parallel car than its ICE and EM together give): the clipped demand, the
    /// number of samples clipped and the propulsion energy not delivered \[J\].
    pub fn clipped(&self, p_max: f64) -> (PowerDemand, usize, f64) {
        self.clipped_by(|_| p_max)
    }

    /// [`PowerDemand::clipped`] with a limit per sample, `p_max(k)` \[W\].
    pub fn clipped_by(&self, p_max: impl Fn(usize) -> f64) -> (PowerDemand, usize, f64) {
        let mut d = self.clone();
        let (mut n, mut e) = (0, 0.0);
        for (k, p) in d.p_prop.iter_mut().enumerate() {
            let max = p_max(k);
            if *p > max {
                n += 1;
                e += (*p - max) * self.ts;
                *p = max;
            }
        }
        (d, n, e)
    }

    pub fn len(&self) -> usize {
        self.p_prop.len()
    }

    pub fn is_empty(&self) -> bool {
        self.p_prop.is_empty()
    }
}

/// The parameters of Table 4.1 (the thesis's linear problem).
///
/// - U_em = 273.6 V constant (38 modules × 7.2 V), Q_max = 6.2 Ah (battery defaults).
/// - η_em = 0.8: the thesis's "50 A ≈ 17 kW at the wheels" (§4.4.3) means
///   17 kW ≈ 50 A · 273.6 V / η_em, i.e. η_em = 0.805; we take 0.8.
/// - P_em,max = η_em U I_discharge,max = 0.8 · 273.6 · 80 = 17.51 kW (motoring: wheel power is
///   η_em times the battery power); P_em,min = −U I_charge,max / η_em = −17.10 kW (generating).
/// - The SOC dynamics are eq. 4.3 as written, dSOC/dt = −P_em/(η_em Q_max U_em). In the linear
///   problem η_em only scales the SOC swing: with SOC start = end (4.4) the fuel does not
///   depend on it unless a SOC bound binds.
/// - P_ice ∈ [0, P_ice,max] (P_ice,max: set so that the ICE alone can propel the car, §4.4.1,
///   i.e. the cycle's largest P_prop); P_brake ≤ 0 without lower bound; SOC in the battery's
///   BMS window [soc_min, soc_max] (defaults 0.1 … 0.9).
#[derive(Debug, Clone, PartialEq)]
pub struct LinearProblem {
    pub ts: f64,
    /// Q_max U_em \[J\].
    pub energy_capacity: f64,
    pub eta_em: f64,
    pub p_ice_max: f64,
    pub p_em_max: f64,
    pub p_em_min: f64,
    pub soc_min: f64,
    pub soc_max: f64,
    /// SOC at the start and end of each optimization interval (4.4).
    pub soc_start: f64,
    /// Eq. 4.7: ψ = psi0 + psi1 P_ice [l/s], applied at every sample (the engine idles at
    /// P_ice = 0).
    pub psi0: f64,
    pub psi1: f64,
}

impl LinearProblem {
    /// The thesis's problem for a demand (P_ice,max = max P_prop, at least 1 kW).
    pub fn thesis(demand: &PowerDemand) -> Self {
        let b = BatteryParameters::default();
        let u = MODULE_NOMINAL_V * f64::from(b.n_modules);
        let eta_em = 0.8;
        LinearProblem {
            ts: demand.ts,
            energy_capacity: b.capacity_ah * 3600.0 * u,
            eta_em,
            p_ice_max: demand.p_prop.iter().copied().fold(1000.0, f64::max),
            p_em_max: eta_em * u * b.i_discharge_max,
            p_em_min: -u * b.i_charge_max / eta_em,
            soc_min: b.soc_min,
            soc_max: b.soc_max,
            soc_start: 0.6,
            psi0: PSI0_L_PER_S,
            psi1: PSI1_L_PER_J,
        }
    }

    /// SOC change over one sample for an EM power \[W\] (eq. 4.3 discretised with 4.9).
    pub fn dsoc(&self, p_em: f64) -> f64 {
        -self.ts * p_em / (self.eta_em * self.energy_capacity)
    }

    /// Fuel of one sample \[l\] (eqs. 4.7, 4.10).
    pub fn fuel(&self, p_ice: f64) -> f64 {
        self.ts * (self.psi0 + self.psi1 * p_ice)
    }
}

/// The powers a split schedule may hold, from the ratings of the car that replays it \[W\]. A
/// plan may ask more than the machines give (the replay saturates as the car would: on US06
/// the thesis's demand reaches 90 kW of an 86.5 kW powertrain), but not more than
/// [`SplitBounds::MARGIN`] times their ratings: such a schedule was not made for this car, or
/// its numbers are not kW (W for kW is 1000 times).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SplitBounds {
    /// The engine's maximum power on its optimal operating line.
    pub p_ice_max: f64,
    /// The traction EM's power rating, both directions.
    pub p_em_max: f64,
}

impl SplitBounds {
    pub const MARGIN: f64 = 2.0;
    /// No ratings known: only the signs of P_ice and P_brake and the SOC in [0, 1] are checked.
    pub const UNRATED: SplitBounds = SplitBounds { p_ice_max: f64::INFINITY, p_em_max: f64::INFINITY };

    /// The allowed range of column `j` of a schedule (1: P_prop, 2: P_ice, 3: P_em, 4: P_brake)
    /// [W], and where it comes from, for messages. The engine gives no negative power and the
    /// brakes take power only (1 W of slack: a solver's round-off).
    fn range(&self, j: usize) -> (f64, f64, String) {
        let m = Self::MARGIN;
        let (ice, em) = (self.p_ice_max / 1e3, self.p_em_max / 1e3);
        let both = m * (self.p_ice_max + self.p_em_max);
        let total = format!("{m} × (the engine's line maximum {ice:.1} kW + the traction EM's rating {em:.1} kW)");
        match j {
            1 => (-both, both, total),
            2 => (-1.0, m * self.p_ice_max, format!("the engine gives no negative power; {m} × its line maximum {ice:.1} kW")),
            3 => (-m * self.p_em_max, m * self.p_em_max, format!("{m} × the traction EM's rating {em:.1} kW")),
            _ => (-both, 1.0, format!("the brakes take power only; {total}")),
        }
    }
}

/// A power split over a run of samples (the quantities of Figs. 4.4–4.8).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Split {
    pub ts: f64,
    pub p_prop: Vec<f64>,
    pub p_ice: Vec<f64>,
    pub p_em: Vec<f64>,
    pub p_brake: Vec<f64>,
    /// SOC at the sample instants, one more than the powers.
    pub soc: Vec<f64>,
    /// Fuel \[l\].
    pub fuel: f64,
}

impl Split {
    /// Appends another split that starts where this one ends.
    pub fn extend(&mut self, other: Split) {
        if self.soc.is_empty() {
            *self = other;
            return;
        }
        self.p_prop.extend(other.p_prop);
        self.p_ice.extend(other.p_ice);
        self.p_em.extend(other.p_em);
        self.p_brake.extend(other.p_brake);
        self.soc.extend(other.soc.into_iter().skip(1));
        self.fuel += other.fuel;
    }

    /// Writes `time_s,P_prop_kW,P_ice_kW,P_em_kW,P_brake_kW,SOC` (powers over the interval
    /// starting at time_s; the last row has the final SOC only).
    pub fn write_csv(&self, w: &mut dyn std::io::Write) -> std::io::Result<()> {
        writeln!(w, "time_s,P_prop_kW,P_ice_kW,P_em_kW,P_brake_kW,SOC")?;
        for k in 0..self.p_prop.len() {
            writeln!(
                w,
                "{},{:.4},{:.4},{:.4},{:.4},{:.6}",
                k as f64 * self.ts,
                self.p_prop[k] / 1e3,
                self.p_ice[k] / 1e3,
                self.p_em[k] / 1e3,
                self.p_brake[k] / 1e3,
                self.soc[k]
            )?;
        }
        if let Some(s) = self.soc.last() {
            writeln!(w, "{},,,,,{:.6}", self.p_prop.len() as f64 * self.ts, s)?;
        }
        Ok(())
    }

    /// Reads what [`Split::write_csv`] writes (a split schedule, e.g. for the Controller's
    /// `replay` strategy). The rows must start at time 0 and be equally spaced; the last row may
    /// hold the final SOC only. The fuel is not in the file: it is 0. Every SOC lies in [0, 1] and
    /// every power within `bounds`. Errors name `origin:line, column` and what was expected,
    /// never the file's text.
    pub fn from_csv(text: &str, origin: &str, bounds: &SplitBounds) -> Result<Split, String> {
        const HEADER: [&str; 6] = ["time_s", "P_prop_kW", "P_ice_kW", "P_em_kW", "P_brake_kW", "SOC"];
        let at = |line: u64| format!("{origin}:{line}");
        let rows = hev_physics::csvfile::read_rows(text, &HEADER, &at)?;
        let mut split = Split::default();
        let mut times = Vec::new();
        let mut ended = false;
        for row in &rows {
            if ended {
                return Err(format!("{}: a row after the final SOC-only row", at(row.line)));
            }
            let cells = &row.cells;
            let num = |j: usize| hev_physics::csvfile::number(row, j, HEADER[j], &at);
            times.push(num(0)?);
            let soc = num(5)?;
            if !(0.0..=1.0).contains(&soc) {
                return Err(format!("{}, column 6: SOC {soc} is outside [0, 1]", at(row.line)));
            }
            split.soc.push(soc);
            if cells[1..5].iter().all(|c| c.is_empty()) {
                ended = true;
                continue;
            }
            let power = |j: usize| -> Result<f64, String> {
                let p = num(j)? * 1e3;
                let (lo, hi, expected) = bounds.range(j);
                if (lo..=hi).contains(&p) {
                    Ok(p)
                } else {
                    let kw = |x: f64| format!("{:.1}", x / 1e3);
                    // (a huge number in exponent form: 1e305, not its 306 digits)
                    let shown = if (p / 1e3).abs() >= 1e6 { format!("{:e}", p / 1e3) } else { (p / 1e3).to_string() };
                    Err(format!("{}, column {}: {} = {shown} is outside [{}, {}] kW ({expected})", at(row.line), j + 1, HEADER[j], kw(lo), kw(hi)))
                }
            };
            split.p_prop.push(power(1)?);
            split.p_ice.push(power(2)?);
            split.p_em.push(power(3)?);
            split.p_brake.push(power(4)?);
        }
        if split.p_prop.is_empty() {
            return Err(format!("{origin}: no split rows"));
        }
        if times[0] != 0.0 {
            return Err(format!("{origin}: the first row is at {} s, expected 0", times[0]));
        }
        let ts = if times.len() > 1 { times[1] - times[0] } else { 1.0 };
        if ts.is_nan() || ts <= 0.0 {
            return Err(format!("{origin}: the rows are not in increasing time"));
        }
        if let Some(k) = times.iter().enumerate().position(|(k, t)| (t - k as f64 * ts).abs() > 1e-6 * ts.max(1.0) + 1e-9 * t.abs()) {
            return Err(format!("{origin}: row {} is at {} s, expected {} s (equally spaced by {ts} s)", k + 1, times[k], k as f64 * ts));
        }
        if !ended {
            // no final SOC row: the SOC after the last sample is unknown; repeat the last one
            if let Some(&last) = split.soc.last() {
                split.soc.push(last);
            }
        }
        split.ts = ts;
        Ok(split)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Split {
        Split {
            ts: 1.0,
            p_prop: vec![10e3, -4e3, 20e3],
            p_ice: vec![12e3, 0.0, 15e3],
            p_em: vec![-2e3, -3e3, 5e3],
            p_brake: vec![0.0, -1e3, 0.0],
            soc: vec![0.6, 0.601, 0.602, 0.599],
            fuel: 0.0,
        }
    }

    #[test]
    fn clipping_limits_the_demand_and_counts_what_is_lost() {
        let d = PowerDemand { ts: 2.0, p_prop: vec![10e3, 60e3, -20e3, 75e3], v_mean: vec![1.0; 4], distance: 8.0 };
        let (c, n, e) = d.clipped(50e3);
        assert_eq!(c.p_prop, vec![10e3, 50e3, -20e3, 50e3]);
        assert_eq!((n, e), (2, 2.0 * 10e3 + 2.0 * 25e3));
        assert_eq!((c.distance, c.ts), (d.distance, d.ts));
    }

    #[test]
    fn a_split_survives_its_csv() {
        let s = sample();
        let mut buf = Vec::new();
        s.write_csv(&mut buf).unwrap();
        let r = Split::from_csv(std::str::from_utf8(&buf).unwrap(), "s.csv", &SplitBounds::UNRATED).unwrap();
        assert_eq!(r, s);
    }

    #[test]
    fn a_malformed_schedule_is_refused_naming_the_line() {
        let mut buf = Vec::new();
        sample().write_csv(&mut buf).unwrap();
        let good = String::from_utf8(buf).unwrap();
        let bad_number = good.replacen("-4.0000", "-4.0x00", 1);
        let e = Split::from_csv(&bad_number, "s.csv", &SplitBounds::UNRATED).unwrap_err();
        assert!(e.contains("s.csv:3") && e.contains("P_prop_kW"), "{e}");
        let e = Split::from_csv(&good.replacen("P_em_kW", "P_x", 1), "s.csv", &SplitBounds::UNRATED).unwrap_err();
        assert!(e.contains("s.csv:1"), "{e}");
        let gap = good.replacen("\n2,", "\n2.5,", 1);
        let e = Split::from_csv(&gap, "s.csv", &SplitBounds::UNRATED).unwrap_err();
        assert!(e.contains("row 3"), "{e}");
        let e = Split::from_csv(&good.replacen("\n1,", "\n1,1,", 1), "s.csv", &SplitBounds::UNRATED).unwrap_err();
        assert!(e.contains("s.csv:3") && e.contains("fields"), "{e}");
        assert!(Split::from_csv("", "s.csv", &SplitBounds::UNRATED).is_err());
        assert!(Split::from_csv("time_s,P_prop_kW,P_ice_kW,P_em_kW,P_brake_kW,SOC\n", "s.csv", &SplitBounds::UNRATED).is_err());
        let nan = good.replacen("12.0000", "NaN", 1);
        assert!(Split::from_csv(&nan, "s.csv", &SplitBounds::UNRATED).unwrap_err().contains("not finite"));
    }
}
