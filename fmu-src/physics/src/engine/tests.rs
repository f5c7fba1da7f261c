//! Tests of the engine model: its physical facts (steady states, time constants, mass and
//! energy balances, the starter's torque curve) and the formulas of [`super::parameters`].

use super::*;

fn p() -> EngineParameters {
    EngineParameters::default()
}

fn on(s_ice: f64, omega: f64) -> EngineInputs {
    EngineInputs { s_ice, omega, on: true }
}

/// The engine's equations as they were written before [`EngineTerms`] (verbatim), to show
/// that computing the parameter terms once changes no result by a single bit.
mod former {
    use super::super::{EngineParameters, PI, PI_LI};
    fn pi_crit(p: &EngineParameters) -> f64 {
        let g = p.gamma_air;
        (2.0 / (g + 1.0)).powf(g / (g - 1.0))
    }
    fn psi_isentropic(p: &EngineParameters, pi: f64) -> f64 {
        let g = p.gamma_air;
        let v = pi.powf(2.0 / g) - pi.powf((g + 1.0) / g);
        (2.0 * g / (g - 1.0) * v.max(0.0)).sqrt()
    }
    pub fn psi(p: &EngineParameters, pi: f64) -> (f64, f64) {
        let pc = pi_crit(p);
        if pi <= pc {
            (psi_isentropic(p, pc), 0.0)
        } else if pi <= PI_LI {
            let g = p.gamma_air;
            let (a, b) = (2.0 / g, (g + 1.0) / g);
            let psi = psi_isentropic(p, pi);
            let dv = a * pi.powf(a - 1.0) - b * pi.powf(b - 1.0);
            let dpsi = if psi > 0.0 { g / (g - 1.0) * dv / psi } else { 0.0 };
            (psi, dpsi)
        } else {
            let slope = -psi_isentropic(p, PI_LI) / (1.0 - PI_LI);
            (slope * (pi - 1.0), slope)
        }
    }
    pub fn m_at(p: &EngineParameters, area: f64, p_im: f64) -> (f64, f64) {
        let c = p.p_amb / (p.r_air * p.t_amb).sqrt() * area;
        let (psi, dpsi) = psi(p, p_im / p.p_amb);
        (c * psi, c * dpsi / p.p_amb)
    }
    pub fn eta_ig(p: &EngineParameters) -> f64 {
        p.eta_ig_ch * (1.0 - p.r_c.powf(1.0 - p.gamma_cyl))
    }
    pub fn fmep_coefficients(p: &EngineParameters, omega: f64) -> (f64, f64) {
        let n = omega.max(0.0) / (2.0 * PI);
        let mps = 2.0 * p.stroke() * n;
        let k = p.xi_aux * (0.075 / p.bore()).sqrt();
        (k * (0.464 + 0.0072 * mps.powf(1.8)) * p.pi_bl * 1e5, k * 0.0215)
    }
    pub fn bmep(p: &EngineParameters, w_ig: f64, p_im: f64, omega: f64) -> f64 {
        let (f0, f1) = fmep_coefficients(p, omega);
        (w_ig / p.v_d - (p.p_em - p_im) - f0) / (1.0 + f1)
    }
}

/// Bit for bit: Ψ, dΨ/dΠ, m_at and its derivative, η_ig, the FMEP coefficients and the
/// BMEP through [`EngineTerms`] against the former formulas, over the whole range of
/// pressure ratios (choked, isentropic, linear, reverse), speeds and three parameter sets.
#[test]
fn terms_are_bit_identical_to_the_former_formulas() {
    let sets = [
        p(),
        EngineParameters::with_displacement(2.3e-3),
        EngineParameters { gamma_air: 1.33, gamma_cyl: 1.25, r_c: 9.5, xi_aux: 1.3, pi_bl: 0.8, ..p() },
    ];
    let same = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
    for q in &sets {
        let t = q.terms();
        assert!(same(t.eta_ig, former::eta_ig(q)) && same(q.eta_ig(), former::eta_ig(q)));
        for k in 0..=20_000 {
            let pi = -0.05 + 1.15 * f64::from(k) / 20_000.0;
            let (a, b) = (t.psi(pi), former::psi(q, pi));
            assert!(same(a.0, b.0) && same(a.1, b.1), "psi({pi}): {a:?} vs {b:?}");
            assert_eq!(q.psi(pi), t.psi(pi));
            let p_im = pi * q.p_amb;
            for area in [0.0, 1e-6, 3.3e-4] {
                let (a, b) = (t.m_at(area, p_im), former::m_at(q, area, p_im));
                assert!(same(a.0, b.0) && same(a.1, b.1), "m_at({area}, {p_im})");
            }
        }
        for k in 0..=5_000 {
            let omega = -10.0 + 800.0 * f64::from(k) / 5_000.0;
            let (a, b) = (t.fmep_coefficients(omega), former::fmep_coefficients(q, omega));
            assert!(same(a.0, b.0) && same(a.1, b.1), "fmep({omega})");
            for (w_ig, p_im) in [(0.0, 3e4), (150.0, 6e4), (900.0, 1e5)] {
                assert!(same(bmep_with(q, &t, w_ig, p_im, omega), former::bmep(q, w_ig, p_im, omega)));
                assert!(same(bmep(q, w_ig, p_im, omega), former::bmep(q, w_ig, p_im, omega)));
            }
        }
    }
}

#[test]
fn geometry_of_the_default_engine() {
    let p = p();
    let (b, s) = (p.bore(), p.stroke());
    let v = f64::from(p.n_cyl) * PI * b * b / 4.0 * s;
    assert!((v - 1.15e-3).abs() < 1e-12);
    assert!((b / s - 0.885).abs() < 1e-12);
    assert!(b > 0.065 && b < 0.075, "bore {b}");
}

#[test]
fn bmep_solves_the_linear_relation_of_eqs_2_8_to_2_13() {
    let p = p();
    for &(w_ig, p_im, omega) in &[(300.0, 0.9e5, rpm(3000.0)), (50.0, 0.3e5, rpm(1500.0)), (0.0, 0.2e5, rpm(5000.0))] {
        let b = bmep(&p, w_ig, p_im, omega);
        let torque = p.torque_from_bmep(b);
        // eq. 2.12 with this BMEP, then eq. 2.8 must give the same torque
        let n = omega / (2.0 * PI);
        let mps = 2.0 * p.stroke() * n;
        let fmep = p.xi_aux * (0.075 / p.bore()).sqrt() * ((0.464 + 0.0072 * mps.powf(1.8)) * p.pi_bl * 1e5 + 0.0215 * b);
        let t28 = (w_ig - p.v_d * (p.p_em - p_im) - p.v_d * fmep) / (4.0 * PI);
        assert!((torque - t28).abs() < 1e-9 * (1.0 + torque.abs()), "{torque} vs {t28}");
    }
}

#[test]
fn throttle_flow_function_is_continuous_and_decreasing() {
    let p = p();
    let mut last = f64::INFINITY;
    for k in 0..=2000 {
        let pi = k as f64 / 2000.0;
        let (psi, d) = p.psi(pi);
        assert!(psi <= last + 1e-12, "Ψ increases at {pi}");
        assert!(d <= 0.0);
        last = psi;
    }
    assert_eq!(p.psi(1.0).0, 0.0);
    // choked value for γ = 1.4: sqrt(γ (2/(γ+1))^((γ+1)/(γ−1))) = 0.6847
    assert!((p.psi(0.3).0 - 0.684_731).abs() < 1e-5);
    // linearisation is continuous at Π_li
    let below = p.psi(PI_LI - 1e-9).0;
    let above = p.psi(PI_LI + 1e-9).0;
    assert!((below - above).abs() < 1e-6);
}

#[test]
fn full_load_torque_is_plausible_for_a_1_15_litre_si_engine() {
    let p = p();
    let curve = full_load_curve(&p, &linspace(1000.0, 6000.0, 51).into_iter().map(rpm).collect::<Vec<_>>());
    let (peak_i, peak) = curve.iter().enumerate().max_by(|a, b| a.1.torque.total_cmp(&b.1.torque)).unwrap();
    let pmax = curve.iter().map(|o| o.power).fold(0.0, f64::max);
    eprintln!(
        "full load: peak {:.1} N.m at {:.0} rpm, {:.1} N.m at 1000 rpm, {:.1} N.m at 6000 rpm, peak power {:.1} kW",
        peak.torque,
        to_rpm(curve[peak_i].omega),
        curve[0].torque,
        curve[50].torque,
        pmax / 1e3
    );
    // 80–100 N.m per litre is the range of naturally aspirated SI engines
    assert!(peak.torque / 1.15 > 80.0 && peak.torque / 1.15 < 105.0, "{}", peak.torque);
    let n_peak = to_rpm(peak.omega);
    assert!((2500.0..=4500.0).contains(&n_peak), "{n_peak}");
    assert!(pmax > 40e3 && pmax < 60e3, "{pmax}");
    // the torque curve is flat-ish: within 20 % of the peak from 1000 to 6000 rpm
    assert!(curve.iter().all(|o| o.torque > 0.8 * peak.torque));
}

/// BSFC and brake efficiency are one fact: bsfc [g/kWh] = 3.6e9 / (η_b q_HV [J/kg]); no
/// BSFC where the engine gives no power.
#[test]
fn bsfc_is_the_inverse_of_the_brake_efficiency() {
    let p = p();
    for (n, s) in [(1500.0, 0.3), (2500.0, 1.0), (4000.0, 0.6)] {
        let o = steady_state(&p, rpm(n), s);
        assert!(o.power > 0.0 && o.eta_brake > 0.0);
        let bsfc = o.bsfc_g_per_kwh();
        assert!((bsfc * o.eta_brake * p.q_hv / 3.6e9 - 1.0).abs() < 1e-12, "{n} rpm, S {s}: {bsfc} g/kWh");
    }
    assert_eq!(steady_state(&p, rpm(3000.0), 0.0).bsfc_g_per_kwh(), f64::INFINITY);
}

#[test]
fn peak_brake_efficiency_is_plausible_and_at_mid_speed_high_load() {
    let p = p();
    let map = engine_map(&p, &default_map_speeds(), &linspace(0.0, 1.0, 101));
    let best = map.iter().max_by(|a, b| a.eta_brake.total_cmp(&b.eta_brake)).unwrap();
    let full = steady_state(&p, best.omega, 1.0);
    eprintln!(
        "peak brake efficiency {:.4} ({:.0} g/kWh) at {:.0} rpm, {:.1} N.m (full load {:.1} N.m), S_ice {:.2}",
        best.eta_brake,
        best.bsfc_g_per_kwh(),
        to_rpm(best.omega),
        best.torque,
        full.torque,
        best.s_ice
    );
    assert!(best.eta_brake > 0.30 && best.eta_brake < 0.37, "{}", best.eta_brake);
    // At high load. Eq. 2.10 has no speed dependence of the indicated efficiency (no heat
    // transfer), so the friction (eq. 2.12, growing with the piston speed) alone decides
    // along the full-load curve: the best point is at its low-speed end, with a flat
    // island up to mid speed, and the efficiency falls towards the top speed.
    assert!(best.torque > 0.95 * full.torque);
    for n in [1000.0, 2000.0, 3000.0] {
        let e = steady_state(&p, rpm(n), 1.0).eta_brake;
        assert!(e > 0.97 * best.eta_brake, "{n} rpm: {e}");
    }
    assert!(steady_state(&p, rpm(6000.0), 1.0).eta_brake < 0.93 * best.eta_brake);
    // efficiency falls at part load: at a quarter of the full-load torque well below the peak
    let part = steady_state_for_torque(&p, best.omega, 0.25 * full.torque, 1.0).unwrap();
    assert!(part.eta_brake < 0.8 * best.eta_brake, "{}", part.eta_brake);
    // and at fixed speed the efficiency grows with the load (Fig. 4.1: most efficient at high torque)
    let at_speed: Vec<_> = map.iter().filter(|o| o.omega == best.omega && o.power > 0.0).collect();
    assert!(at_speed.windows(2).all(|w| w[1].eta_brake >= w[0].eta_brake - 1e-9));
}

#[test]
fn the_steady_state_for_a_torque_inverts_the_map() {
    let p = p();
    for &(n, s) in &[(1500.0, 0.05), (3000.0, 0.2), (4500.0, 0.7)] {
        let op = steady_state(&p, rpm(n), s);
        let back = steady_state_for_torque(&p, rpm(n), op.torque, 1.0).unwrap();
        assert!((back.s_ice - s).abs() < 1e-6, "{} vs {s}", back.s_ice);
        assert!((back.p_im - op.p_im).abs() < 1e-3);
    }
    assert!(steady_state_for_torque(&p, rpm(2000.0), 500.0, 1.0).is_none());
}

#[test]
fn optimal_line_is_monotone_and_beats_every_other_speed() {
    let p = p();
    let powers = linspace(2e3, 45e3, 44);
    let line = optimal_operating_line(&p, &powers, &default_line_speeds(), 1.0);
    assert!(line.len() >= 40, "{}", line.len());
    for w in line.windows(2) {
        assert!(w[1].point.omega >= w[0].point.omega, "speed falls from {} to {} W", w[0].power, w[1].power);
        assert!(w[1].point.fuel > w[0].point.fuel);
    }
    for o in &line {
        assert!((o.point.power - o.power).abs() < 1e-6 * o.power);
        for &n in &[1000.0, 2000.0, 3000.0, 4000.0, 5000.0] {
            if let Some(other) = steady_state_for_torque(&p, rpm(n), o.power / rpm(n), 1.0) {
                assert!(other.fuel >= o.point.fuel - 1e-12);
            }
        }
    }
    let at20 = line.iter().find(|o| (o.power - 20e3).abs() < 1.0).unwrap();
    eprintln!(
        "optimal line at 20 kW: {:.0} rpm, {:.1} N.m, eta {:.3}, {:.3e} l/s (eq. 4.7: {:.3e} l/s)",
        to_rpm(at20.point.omega),
        at20.point.torque,
        at20.point.eta_brake,
        at20.point.fuel_volume * 1e3,
        thesis_linear_fuel_l_per_s(20e3)
    );
}

#[test]
fn conventional_2_3_litre_engine_scales() {
    let small = p();
    let big = EngineParameters::with_displacement(2.3e-3);
    let ts = steady_state(&small, rpm(3500.0), 1.0).torque;
    let tb = steady_state(&big, rpm(3500.0), 1.0).torque;
    eprintln!("full load at 3500 rpm: 1.15 L {ts:.1} N.m, 2.3 L {tb:.1} N.m");
    assert!(tb / ts > 1.9 && tb / ts < 2.2, "{}", tb / ts);
}

#[test]
fn steady_state_is_an_equilibrium_of_the_dynamics() {
    let p = p();
    let inp = on(0.15, rpm(2500.0));
    let mut e = Engine::new(p.clone(), inp).unwrap();
    let o0 = e.outputs(&inp);
    e.step(&inp, 2.0);
    let o1 = e.outputs(&inp);
    assert!((o1.torque - o0.torque).abs() < 1e-6 * o0.torque.abs());
    assert!((o0.lambda - 1.0).abs() < 1e-12);
    let ss = steady_state(&p, rpm(2500.0), 0.15);
    assert!((o1.torque - ss.torque).abs() < 1e-6 * ss.torque.abs());
    assert!((o0.m_at - o0.m_ac).abs() < 1e-9 * o0.m_ac);
}

#[test]
fn manifold_time_constant_matches_the_linearisation() {
    let p = p();
    let omega = rpm(2000.0);
    let mut e = Engine::new(p.clone(), on(0.05, omega)).unwrap();
    let inp = on(0.052, omega);
    let p0 = e.x.p_im;
    let p_end = steady_pressure(&p, p.throttle_area(0.052), omega);
    // τ = (V_i / (R T_i)) / (∂m_ac/∂p − ∂m_at/∂p) at the new steady state
    let (_, dm_at) = p.m_at(p.throttle_area(0.052), p_end);
    let tau = p.v_i() / (p.r_air * p.t_im) / (p.c_ac(omega) - dm_at);
    let target = p0 + (1.0 - (-1.0f64).exp()) * (p_end - p0);
    let mut t = 0.0;
    let dt = 1e-4;
    while e.x.p_im < target {
        e.step(&inp, dt);
        t += dt;
    }
    eprintln!("manifold time constant at 2000 rpm: {t:.4} s (linearisation {tau:.4} s)");
    assert!((t - tau).abs() < 0.02 * tau + dt, "{t} vs {tau}");
}

#[test]
fn one_second_step_is_as_accurate_as_fine_steps() {
    // A full throttle opening (the stiffest case: the manifold time constant falls below
    // 1 ms near full load) in one communication step of 1 s (1 ms sub-steps) against
    // 10 000 steps of 0.1 ms.
    let p = p();
    let inp = on(1.0, rpm(3000.0));
    let start = Engine::new(p, on(0.05, rpm(3000.0))).unwrap();
    let mut a = start.clone();
    let mut b = start.clone();
    a.step(&inp, 1.0);
    for _ in 0..10_000 {
        b.step(&inp, 1e-4);
    }
    let rel = |x: f64, y: f64| (x - y).abs() / y.abs();
    eprintln!(
        "1 s step vs 0.1 ms steps: p_im {:.1e}, m_fp {:.1e}, fuel {:.1e}, work {:.1e}, lambda_reg {:.1e}",
        rel(a.x.p_im, b.x.p_im),
        rel(a.x.m_fp, b.x.m_fp),
        rel(a.x.fuel_mass, b.x.fuel_mass),
        rel(a.x.work, b.x.work),
        rel(a.x.lambda_reg, b.x.lambda_reg)
    );
    assert!(rel(a.x.p_im, b.x.p_im) < 1e-6);
    assert!(rel(a.x.fuel_mass, b.x.fuel_mass) < 1e-4);
    assert!(rel(a.x.work, b.x.work) < 1e-4);
    assert!(rel(a.x.m_fp, b.x.m_fp) < 1e-4);
}

#[test]
fn operating_line_tables_follow_the_line() {
    let p = p();
    let line = OperatingLine::default_for(&p).unwrap();
    assert!(line.max_power() > 50e3 && line.max_power() < 54e3, "{}", line.max_power());
    let direct = optimal_operating_line(&p, &[20e3], &default_line_speeds(), 1.0);
    assert!((line.omega.eval(20e3) - direct[0].point.omega).abs() < 1e-9);
    assert!((line.fuel.eval(20e3) - direct[0].point.fuel).abs() < 1e-15);
    // zero power: part load at the lowest speed, idle-like fuel flow
    assert!((to_rpm(line.omega.eval(0.0)) - 1000.0).abs() < 1e-6);
    assert!(line.fuel.eval(0.0) > 0.0 && line.torque.eval(0.0).abs() < 1e-9);
}

#[test]
fn fuel_mass_balance_and_no_negative_fuel() {
    let p = p();
    let mut e = Engine::new(p.clone(), on(0.1, rpm(2000.0))).unwrap();
    let m_fp0 = e.x.m_fp;
    let mut burnt = 0.0;
    let seq = [(0.9, 2000.0, true), (0.0, 4000.0, true), (0.5, 400.0, true), (1.0, 3000.0, false), (0.3, 2500.0, true)];
    for &(s, n, on_) in &seq {
        let inp = EngineInputs { s_ice: s, omega: rpm(n), on: on_ };
        for _ in 0..2000 {
            let x0 = e.x;
            let o0 = e.outputs(&inp);
            e.step(&inp, 1e-3);
            let o1 = e.outputs(&inp);
            // trapezoidal ∫ m_fc: exact for Heun's stages up to the sub-step's O(dt³)
            burnt += 0.5e-3 * (o0.m_fc + o1.m_fc);
            assert!(o0.m_fi >= 0.0 && o0.m_fc >= 0.0 && e.x.m_fp >= 0.0);
            assert!(e.x.fuel_mass >= x0.fuel_mass);
            if !on_ {
                assert_eq!(e.x.fuel_mass, x0.fuel_mass);
            }
        }
    }
    let balance = e.x.fuel_mass - (burnt + e.x.m_fp - m_fp0);
    assert!(balance.abs() < 1e-5 * e.x.fuel_mass, "{balance} of {}", e.x.fuel_mass);
}

#[test]
fn lambda_excursion_decays_with_the_film_time_constant_in_open_loop() {
    // K_λ = 0: after the manifold has settled, 1/λ − 1 = (m_fc − m_fi)/m_fi decays as
    // exp(−t/τ_fp) (eq. 2.6 with a constant m_fi).
    let p = EngineParameters { k_lambda: 0.0, ..p() };
    let omega = rpm(2000.0);
    let mut e = Engine::new(p.clone(), on(0.05, omega)).unwrap();
    let inp = on(0.3, omega);
    let mut series = Vec::new();
    for k in 0..2000 {
        e.step(&inp, 1e-3);
        series.push(((k + 1) as f64 * 1e-3, e.outputs(&inp).lambda));
    }
    let peak = series.iter().map(|s| s.1).fold(0.0, f64::max);
    assert!(peak > 1.05 && peak < 1.0 / (1.0 - p.chi), "{peak}");
    let y = |t: f64| 1.0 - 1.0 / series[(t * 1e3) as usize - 1].1;
    let tau = (1.0 - 0.5) / (y(0.5) / y(1.0)).ln();
    assert!((tau - p.tau_fp).abs() < 0.01 * p.tau_fp, "{tau}");
}

#[test]
fn closed_lambda_loop_returns_to_one() {
    let p = p();
    let omega = rpm(2000.0);
    let mut e = Engine::new(p, on(0.05, omega)).unwrap();
    let inp = on(0.3, omega);
    e.step(&inp, 5.0);
    let o = e.outputs(&inp);
    assert!((o.lambda - 1.0).abs() < 1e-3, "{}", o.lambda);
    assert!((e.x.lambda_reg - 1.0).abs() < 1e-2);
}

/// The fuel path and the λ loop (eqs. 2.6, 2.7) are integrated to second order (Heun's method,
/// both stages at the predicted state): after a throttle step, the error of λ_reg and of the
/// sensor's λ at 0.2 s against a 1/64 ms integration falls about fourfold each time the sub-step
/// is halved (a first-order scheme, e.g. a predictor that leaves λ_reg or λ_meas at the
/// sub-step's start, only halves it).
#[test]
fn the_lambda_loop_is_integrated_to_second_order() {
    let p = p();
    let omega = rpm(2000.0);
    let inp = on(0.12, omega);
    let at = |dt: f64| {
        let mut e = Engine::new(p.clone(), on(0.05, omega)).unwrap();
        let n = (0.2 / dt).round() as usize;
        for _ in 0..n {
            e.step(&inp, dt);
        }
        e.x
    };
    let fine = at(MAX_SUBSTEP / 64.0);
    let err = |dt: f64| {
        let x = at(dt);
        ((x.lambda_reg - fine.lambda_reg).abs(), (x.lambda_meas - fine.lambda_meas).abs())
    };
    let (e1, e2, e3) = (err(MAX_SUBSTEP), err(MAX_SUBSTEP / 2.0), err(MAX_SUBSTEP / 4.0));
    // the loop moved: the errors are not round-off
    assert!((fine.lambda_reg - 1.0).abs() > 1e-3 && e1.0 > 1e-12 && e1.1 > 1e-12, "{fine:?} {e1:?}");
    for (a, b) in [(e1, e2), (e2, e3)] {
        assert!(a.0 / b.0 > 3.0 && a.1 / b.1 > 3.0, "error ratios {} (lambda_reg), {} (lambda_meas): {e1:?} {e2:?} {e3:?}", a.0 / b.0, a.1 / b.1);
    }
}

/// The volumetric efficiency's parameters must keep eta_vol in (0, 1.2] over the whole speed
/// range (eta_vol_max − 2.25 eta_vol_drop at its lowest): each violation alone is refused, the
/// limits themselves (2.25 eta_vol_drop just below eta_vol_max, eta_vol_max = 1.2) accepted.
#[test]
fn volumetric_efficiency_parameters_are_checked_one_by_one() {
    let d = p();
    let refused = |q: EngineParameters| q.check().unwrap_err().contains("eta_vol_max");
    assert!(refused(EngineParameters { eta_vol_drop: -0.01, ..d.clone() }));
    assert!(refused(EngineParameters { eta_vol_drop: d.eta_vol_max / 2.25, ..d.clone() }));
    assert!(refused(EngineParameters { eta_vol_max: 1.21, ..d.clone() }));
    assert!(EngineParameters { eta_vol_max: 1.2, ..d.clone() }.check().is_ok());
    assert!(EngineParameters { eta_vol_drop: 0.99 * d.eta_vol_max / 2.25, ..d.clone() }.check().is_ok());
    assert!(EngineParameters { eta_vol_drop: 0.0, ..d }.check().is_ok());
}

/// Each bound of the check at its limit: just past it refused with the parameter's name, the
/// limit itself accepted where the bound is closed.
#[test]
fn every_engine_parameter_bound_is_checked_at_its_limit() {
    let d = p();
    type Case = (&'static str, fn(&mut EngineParameters, f64), f64, Option<f64>);
    let cases: [Case; 10] = [
        // (the name in the message, the setter, a value just outside, the limit if accepted)
        ("T_starter_per_litre", |q, x| q.t_starter_per_vd = x, -1e-6, Some(0.0)),
        ("k_lambda", |q, x| q.k_lambda = x, -1e-9, Some(0.0)),
        ("chi", |q, x| q.chi = x, 1.0, Some(0.0)),
        ("chi", |q, x| q.chi = x, -1e-9, None),
        ("A_leak_rel", |q, x| q.a_leak_rel = x, 1.0, Some(0.0)),
        ("A_leak_rel", |q, x| q.a_leak_rel = x, -1e-9, None),
        ("eta_ig_ch", |q, x| q.eta_ig_ch = x, 1.0 + 1e-9, Some(1.0)),
        ("r_c", |q, x| q.r_c = x, 1.0, None),
        ("gamma_cyl", |q, x| q.gamma_cyl = x, 2.0, None),
        ("gamma_air", |q, x| q.gamma_air = x, 1.0, None),
    ];
    for (name, set, outside, limit) in cases {
        let mut q = d.clone();
        set(&mut q, outside);
        let e = q.check().expect_err(name);
        assert!(e.contains(name), "{name} = {outside}: {e}");
        if let Some(x) = limit {
            let mut q = d.clone();
            set(&mut q, x);
            assert!(q.check().is_ok(), "{name} = {x} must be accepted: {:?}", q.check());
        }
    }
    // the drag ramp ends at the latest at the lowest running speed
    let q = EngineParameters { omega_drag_ramp: d.omega_min, ..d.clone() };
    assert!(q.check().is_ok());
    let q = EngineParameters { omega_drag_ramp: d.omega_min * (1.0 + 1e-9), ..d };
    assert!(q.check().unwrap_err().contains("N_drag_ramp"));
}

/// The steady manifold pressure is the root of m_at(p) = c_ac p (eq. 2.5 at rest), checked by
/// its residual against the flow through the throttle, over the whole throttle and speed range.
#[test]
fn the_steady_manifold_pressure_balances_the_flows_everywhere() {
    let p = p();
    let t = p.terms();
    for s in [0.0, 1e-3, 0.01, 0.05, 0.2, 0.5, 0.9, 1.0] {
        for n in [600.0, 1000.0, 2000.0, 4000.0, 6000.0] {
            let (area, omega) = (p.throttle_area(s), rpm(n));
            let y = steady_pressure(&p, area, omega);
            let (m_at, _) = t.m_at(area, y);
            let m_ac = p.c_ac(omega) * y;
            assert!(y > 0.0 && y <= p.p_amb, "s {s}, {n} rpm: p_im {y}");
            assert!((m_at - m_ac).abs() <= 1e-6 * m_ac.max(1e-9), "s {s}, {n} rpm: m_at {m_at} against m_ac {m_ac}");
        }
    }
}

/// A standing engine is no candidate of the optimal line: a zero (or negative) speed among the
/// candidates changes no point, for no power and for some.
#[test]
fn a_standing_engine_is_no_candidate_of_the_optimal_line() {
    let p = p();
    let powers = [0.0, 5e3, 20e3];
    let speeds = [rpm(1500.0), rpm(3000.0)];
    let with = optimal_operating_line(&p, &powers, &[0.0, -1.0, speeds[0], speeds[1]], 1.0);
    assert_eq!(with, optimal_operating_line(&p, &powers, &speeds, 1.0));
    assert_eq!(with.len(), 3);
}

#[test]
fn engine_off_burns_no_fuel_and_drags_only_while_spinning() {
    let p = p();
    let mut e = Engine::new(p, on(0.3, rpm(2000.0))).unwrap();
    let off = EngineInputs { s_ice: 0.8, omega: rpm(2000.0), on: false };
    e.step(&off, 3.0);
    let o = e.outputs(&off);
    assert!(!o.running && o.m_fi == 0.0 && o.torque < 0.0 && o.eta_brake == 0.0);
    let fuel = e.x.fuel_mass;
    e.step(&off, 3.0);
    assert_eq!(e.x.fuel_mass, fuel);
    let stopped = EngineInputs { omega: 0.0, ..off };
    assert_eq!(e.outputs(&stopped).torque, 0.0);
    let backwards = EngineInputs { omega: -10.0, ..off };
    assert_eq!(e.outputs(&backwards).torque, 0.0);
    // on, but below the minimum speed: no combustion
    let slow = on(1.0, rpm(450.0));
    let o = e.outputs(&slow);
    assert!(!o.running && o.m_fi == 0.0 && o.torque <= 0.0);
}

/// The ICE inertia of the thesis (Appendix A) [kg·m²]: the Driveline integrates the ICE
/// speed with it.
const I_ICE: f64 = 0.1;
/// The documented starter: stall torque per litre [N·m/L] and free speed [rpm].
const STALL_PER_LITRE: f64 = 20.0;
const FREE_RPM: f64 = 1400.0;

/// A start from standstill as the Driveline integrates it: `I_ice dω/dt = T_shaft`
/// (explicit Euler over steps `h`, the engine stepped with the speed held), starter on.
/// Rows: (t, ω, starter torque, shaft torque, injected fuel flow, running).
fn start(p: &EngineParameters, s_ice: f64, h: f64, t_end: f64) -> Vec<(f64, f64, f64, f64, f64, bool)> {
    let mut inp = on(s_ice, 0.0);
    let mut e = Engine::new(p.clone(), inp).unwrap();
    let mut rows = Vec::new();
    let mut t = 0.0;
    while t < t_end {
        let o = e.outputs(&inp);
        let ts = e.starter_torque(&inp, true);
        let shaft = e.shaft_torque(&inp, true);
        assert_eq!(shaft, o.torque + ts);
        rows.push((t, inp.omega, ts, shaft, o.m_fi, o.running));
        e.step_with_starter(&inp, true, h);
        inp.omega += h * shaft / I_ICE;
        t += h;
    }
    rows
}

/// Drag bounds of the engine not running [N·m] from eqs. 2.9, 2.12, 2.13 written here:
/// friction only (p_im = p_em, the least drag) and friction plus pumping against a full
/// vacuum (p_im = 0, the most), faded below N_drag_ramp.
fn drag_bounds(p: &EngineParameters, omega: f64) -> (f64, f64) {
    let bore = (4.0 * p.bore_stroke_ratio * p.v_d / (PI * f64::from(p.n_cyl))).cbrt();
    let mps = 2.0 * bore / p.bore_stroke_ratio * omega / (2.0 * PI);
    let k = p.xi_aux * (0.075 / bore).sqrt();
    let f0 = k * (0.464 + 0.0072 * mps.powf(1.8)) * p.pi_bl * 1e5;
    // BMEP (1 + 0.0215 k) = −(pumping + f0), T = V_d BMEP / (4π)
    let t = |pump: f64| p.v_d * (pump + f0) / (1.0 + 0.0215 * k) / (4.0 * PI);
    let fade = (omega / p.omega_drag_ramp).min(1.0);
    (t(0.0) * fade, t(p.p_em) * fade)
}

/// Time to reach `omega_end` from standstill with the linear starter characteristic
/// written here minus a drag `d(ω)`: t = ∫ I dω / (T_stall (1 − ω/ω_free) − d(ω)),
/// midpoint rule; infinite if the net torque is not positive on the way.
fn start_time_bound(p: &EngineParameters, omega_end: f64, d: impl Fn(f64) -> f64) -> f64 {
    let n = 20_000;
    let dw = omega_end / f64::from(n);
    let stall = STALL_PER_LITRE * 1e3 * p.v_d;
    (0..n)
        .map(|k| {
            let w = (f64::from(k) + 0.5) * dw;
            let net = stall * (1.0 - w / rpm(FREE_RPM)) - d(w);
            if net > 0.0 { I_ICE * dw / net } else { f64::INFINITY }
        })
        .sum()
}

#[test]
fn starter_torque_falls_linearly_from_stall_to_zero_at_the_free_speed() {
    for litres in [1.15, 2.3] {
        let p = EngineParameters::with_displacement(litres * 1e-3);
        // the documented rule: 20 N.m per litre, free speed 1400 rpm
        let stall = STALL_PER_LITRE * litres;
        assert!((p.starter_stall_torque() - stall).abs() < 1e-9);
        for n in [0.0, 100.0, 300.0, 500.0, 900.0, 1399.0] {
            let t = p.starter_torque(rpm(n), true);
            assert!((t - stall * (1.0 - n / FREE_RPM)).abs() < 1e-9, "{n} rpm: {t}");
            assert!(p.starter_cranking(rpm(n), true) && !p.starter_cranking(rpm(n), false));
            assert_eq!(p.starter_torque(rpm(n), false), 0.0);
        }
        // overrunning clutch: never a negative torque, disengaged at and above the free speed
        for n in [1400.0, 1401.0, 2000.0, 6000.0] {
            assert_eq!(p.starter_torque(rpm(n), true), 0.0);
            assert!(!p.starter_cranking(rpm(n), true));
        }
        // a negative speed counts as standstill: the stall torque
        assert!((p.starter_torque(-5.0, true) - stall).abs() < 1e-9);
        // the peak mechanical power T_stall ω_free / 4 at half the free speed: the power
        // class of 12 V starters for these displacements (0.84 and 1.69 kW)
        let p_max = p.starter_torque(rpm(FREE_RPM / 2.0), true) * rpm(FREE_RPM / 2.0);
        assert!((p_max - stall * rpm(FREE_RPM) / 4.0).abs() < 1e-9);
        eprintln!("starter for {litres} L: stall {stall:.1} N.m, peak power {:.2} kW", p_max / 1e3);
        assert!(p_max > 0.7e3 * litres && p_max < 0.75e3 * litres);
    }
}

#[test]
fn drag_torque_of_the_cranked_engine_at_low_speed() {
    // The drag the starter must overcome, throttle closed (S_ice = 0, the leakage area)
    // and open (S_ice = 1), in the manifold's steady state at each speed, between the
    // bounds of friction alone and friction plus pumping against a vacuum.
    for litres in [1.15, 2.3] {
        let p = EngineParameters::with_displacement(litres * 1e-3);
        for n in [300.0, 400.0, 490.0] {
            let (lo, hi) = drag_bounds(&p, rpm(n));
            let mut row = Vec::new();
            for s in [0.0, 1.0] {
                let inp = EngineInputs { s_ice: s, omega: rpm(n), on: true };
                let mut e = Engine::new(p.clone(), inp).unwrap();
                // not running below N_min: the state of a cranked engine (no fuel)
                let crank = inp;
                e.step(&crank, 5.0);
                let drag = -e.outputs(&crank).torque;
                assert!(drag >= lo - 1e-9 && drag <= hi + 1e-9, "{litres} L {n} rpm S {s}: {drag} not in [{lo}, {hi}]");
                row.push(drag);
            }
            eprintln!(
                "{litres} L at {n} rpm: drag {:.2} N.m closed, {:.2} N.m open (bounds {lo:.2} .. {hi:.2}); starter {:.2} N.m",
                row[0],
                row[1],
                p.starter_torque(rpm(n), true)
            );
            assert!(row[0] > row[1]);
        }
    }
}

#[test]
fn the_starter_brings_the_engine_to_n_min_within_the_time_its_torque_curve_predicts() {
    for litres in [1.15, 2.3] {
        let p = EngineParameters::with_displacement(litres * 1e-3);
        let (lo_bound, hi_bound) = (
            start_time_bound(&p, p.omega_min, |w| drag_bounds(&p, w).0),
            start_time_bound(&p, p.omega_min, |w| drag_bounds(&p, w).1),
        );
        for s_ice in [0.0, 0.1, 1.0] {
            let h = 1e-3;
            let rows = start(&p, s_ice, h, 2.0);
            let i = rows.iter().position(|r| r.5).unwrap();
            let t_run = rows[i].0;
            eprintln!(
                "{litres} L, S_ice {s_ice}: N_min reached after {t_run:.3} s (bounds {lo_bound:.3} .. {hi_bound:.3} s), \
                 speed after 2 s {:.0} rpm",
                to_rpm(rows.last().unwrap().1)
            );
            // within the bounds of the starter curve minus the least and the most drag
            // (the explicit speed integration may lag by a step)
            assert!(t_run >= lo_bound - h && t_run <= hi_bound + 2.0 * h, "{t_run}");
            // a realistic start time (the 2.3 L engine is faster: the thesis's one I_ice
            // for both displacements)
            assert!(t_run > 0.15 && t_run < 1.0, "{t_run}");
            // no fuel until N_min, then the engine runs
            assert!(rows[..i].iter().all(|r| r.4 == 0.0 && !r.5 && r.1 < p.omega_min));
            assert!(rows[i].4 > 0.0);
            // the starter torque follows its curve while cranking, and is 0 above the free speed
            for r in &rows {
                let expected =
                    if r.1 < rpm(FREE_RPM) { STALL_PER_LITRE * litres * (1.0 - r.1 / rpm(FREE_RPM)) } else { 0.0 };
                assert!((r.2 - expected).abs() < 1e-9 && r.2 >= 0.0);
            }
        }
    }
}

#[test]
fn starter_work_is_the_integral_of_its_power_and_not_engine_work() {
    let p = p();
    let mut inp = on(0.1, 0.0);
    let mut e = Engine::new(p, inp).unwrap();
    let mut reference = 0.0;
    let h = 1e-3;
    for k in 0..1500 {
        let starter = k < 1200;
        let ts = e.starter_torque(&inp, starter);
        let shaft = e.shaft_torque(&inp, starter);
        let work0 = e.x.work;
        let o = e.outputs(&inp);
        e.step_with_starter(&inp, starter, h);
        reference += ts * inp.omega * h; // ∫ T ω dt with the speed held over the step
        // the brake work integrates the engine's own power only
        assert!((e.x.work - work0 - h * o.power).abs() < 0.05 * h * o.power.abs() + 1e-9);
        inp.omega += h * shaft / I_ICE;
    }
    assert!(reference > 100.0, "{reference}");
    assert!((e.x.starter_work - reference).abs() < 1e-9 * reference);
    // off: no more starter work
    let w = e.x.starter_work;
    e.step_with_starter(&inp, false, 0.5);
    assert_eq!(e.x.starter_work, w);
}

#[test]
fn csv_writers_write_a_header_and_a_line_per_point() {
    let p = p();
    let map = engine_map(&p, &[rpm(2000.0), rpm(3000.0)], &[0.0, 0.5, 1.0]);
    let mut buf = Vec::new();
    write_map_csv(&mut buf, &map).unwrap();
    let text = String::from_utf8(buf).unwrap();
    assert_eq!(text.lines().count(), 7);
    assert!(text.starts_with("speed_rpm,"));
    assert_eq!(text.lines().nth(1).unwrap().split(',').count(), 12);
    let line = optimal_operating_line(&p, &[10e3, 20e3], &default_line_speeds(), 1.0);
    let mut buf = Vec::new();
    write_optimal_line_csv(&mut buf, &line).unwrap();
    let text = String::from_utf8(buf).unwrap();
    assert_eq!(text.lines().count(), 3);
    assert_eq!(text.lines().nth(2).unwrap().split(',').count(), 14);
}
