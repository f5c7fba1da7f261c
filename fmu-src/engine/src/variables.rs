//! The variables of Engine.fmu, declared once: the glue checks every call against this
//! declaration and `modelDescription/Engine.xml` is generated from it (see
//! `fmi_glue::decl`). The equations are in `doc.html` and the crate's `lib.rs`.

use fmi_glue::decl::{Boolean, Integer, Real};

fmi_glue::model! {
    /// Spark-ignition engine of the thesis (section 2.3.2): mean value engine model with isothermal
    /// intake manifold (eqs. 2.4-2.5), isentropic throttle flow, fuel film and closed lambda loop
    /// (eqs. 2.6-2.7), and torque from indicated gross, pumping and friction work with the FMEP
    /// model (eqs. 2.8-2.13); a 12 V pinion starter for engine starts (an extension: the thesis has
    /// no engine start)
    Engine {
        events: "Events of the model: the engine starting or stopping to run (switched on/off, speed crossing N_min), the starter engaging and disengaging, a negative speed input",
        experiment: (0.0, 10.0, 0.01),
    }
    /// Displacement V_d (eqs. 2.4, 2.9, 2.11, 2.13). 1.15 L: the thesis's hybrids (2.3.2, 3.3); 2.3
    /// L for the conventional reference car (3.2). Bore, stroke, manifold volume and throttle area
    /// scale with it
    V_d: Real::parameter(1.15).unit("L").range(0.05, 10.0);
    /// Number of cylinders (for the bore and stroke, eq. 2.12). 4: as the Prius 1NZ-FXE
    n_cyl: Integer::parameter(4).range(1, 16);
    /// Bore / stroke; with V_d and n_cyl it gives the bore B (eq. 2.12) and the stroke (mean piston
    /// speed). 0.885 = 75 mm / 84.7 mm of the Prius 1NZ-FXE (engine data sheet)
    bore_stroke_ratio: Real::parameter(0.885).range(0.5, 2.0);
    /// Compression ratio r_c (eq. 2.10). 13.0: Prius 1NZ-FXE data sheet (engine data sheets give
    /// 10-13); the model has no Atkinson cycle, so it is an Otto engine with this ratio
    r_c: Real::parameter(13.0).range(6.0, 20.0);
    /// Indicated-efficiency factor eta_ig,ch (eq. 2.10). 0.677: a Linkoping mean value engine model
    /// (Eriksson and Nielsen, range 0.65-0.70)
    eta_ig_ch: Real::parameter(0.677).range(0.3, 0.9);
    /// In-cylinder specific heat ratio gamma (eq. 2.10). 1.3: textbook value
    gamma_cyl: Real::parameter(1.3).range(1.1, 1.5);
    /// Fuel heating value q_HV (eq. 2.10). 44 MJ/kg: gasoline, textbook value
    q_HV: Real::parameter(44000000.0).unit("J/kg").range(10000000.0, 150000000.0);
    /// Stoichiometric air/fuel ratio AF_s (eq. 2.7). 14.7: gasoline, textbook value
    AF_s: Real::parameter(14.7).range(5.0, 40.0);
    /// Fuel density, for fuel_volume. 0.74 kg/L: gasoline, textbook range 0.72-0.75
    rho_fuel: Real::parameter(0.74).unit("kg/L").range(0.5, 1.2);
    /// Intake manifold volume relative to the displacement, V_i / V_d (eq. 2.5). 1.2: mean value
    /// engine models use 1.0-1.5 V_d
    V_i_rel: Real::parameter(1.2).range(0.1, 10.0);
    /// Intake manifold temperature T_i (eqs. 2.4, 2.5; isothermal manifold). 300 K: close to
    /// ambient, as in the isothermal model of Eriksson and Nielsen
    T_im: Real::parameter(300.0).unit("K").range(200.0, 500.0);
    /// Ambient pressure upstream of the throttle. 101325 Pa: standard atmosphere
    p_amb: Real::parameter(101325.0).unit("Pa").range(50000.0, 120000.0);
    /// Ambient temperature upstream of the throttle. 298.15 K: standard conditions (25 C)
    T_amb: Real::parameter(298.15).unit("K").range(200.0, 350.0);
    /// Exhaust manifold pressure p_em (eq. 2.9). Ambient: the thesis gives no exhaust model; a
    /// naturally aspirated engine's exhaust back pressure is close to ambient
    p_em: Real::parameter(101325.0).unit("Pa").range(50000.0, 300000.0);
    /// Gas constant of air R (eqs. 2.4, 2.5, throttle). 287 J/(kg K): textbook value
    R_air: Real::parameter(287.0).unit("J/(kg.K)").range(250.0, 320.0);
    /// Specific heat ratio of the air through the throttle (isentropic restriction flow). 1.4:
    /// textbook value for air
    gamma_air: Real::parameter(1.4).range(1.2, 1.5);
    /// Effective throttle area at full opening (discharge coefficient times geometric area) per
    /// litre of displacement. 8 cm2/L: 9.2 cm2 at 1.15 L (a 38 mm plate at a discharge coefficient
    /// of 0.8), enough that p_im stays above 0.98 p_amb at full load; chosen, no source
    A_th_per_litre: Real::parameter(8.0).unit("cm2/L").range(0.5, 50.0);
    /// Leakage (idle air) area at S_ice = 0, relative to the full opening. 0.0045: sized so that at
    /// S_ice = 0 the engine's own torque is zero at 800 rpm (it would idle there unloaded); chosen
    /// by that rule
    A_leak_rel: Real::parameter(0.0045).range(0.0, 0.5);
    /// Peak volumetric efficiency (eq. 2.4): eta_vol = eta_vol_max - eta_vol_drop x^2, x = (N -
    /// N_vol_peak)/N_vol_peak limited to at most 1.5; 2.25 eta_vol_drop must stay below
    /// eta_vol_max. 0.92: mean value engine models give 0.8-0.93
    eta_vol_max: Real::parameter(0.92).range(0.5, 1.1);
    /// Speed of the peak volumetric efficiency (eq. 2.4). 4000 rpm: chosen, a naturally aspirated
    /// engine's tuned intake
    N_vol_peak: Real::parameter(4000.0).unit("rpm").range(500.0, 10000.0);
    /// Fall of eta_vol from its peak at N = 0 and 2 N_vol_peak (eq. 2.4). 0.16: eta_vol 0.83 at
    /// 1000 rpm, 0.88 at 6000 rpm, inside the 0.8-0.93 of mean value engine models
    eta_vol_drop: Real::parameter(0.16).range(0.0, 0.5);
    /// Fraction of the injected fuel deposited on the wall chi (eq. 2.6). 0.3: Aquino's
    /// wall-wetting model gives 0.2-0.4
    chi: Real::parameter(0.3).range(0.0, 0.95);
    /// Fuel puddle evaporation time constant tau_fp (eq. 2.6). 0.25 s: Aquino's wall-wetting model
    /// gives 0.1-0.5 s
    tau_fp: Real::parameter(0.25).unit("s").range(0.01, 5.0);
    /// Integral gain of the lambda controller: d lambda_reg/dt = k_lambda (lambda_measured - 1)
    /// (eq. 2.7's lambda_reg). 2 /s: chosen, about 70 degrees phase margin with the sensor lag; 0 =
    /// open loop
    k_lambda: Real::parameter(2.0).unit("1/s").range(0.0, 50.0);
    /// Time constant of the lambda sensor (first order). 0.1 s: chosen, a heated wide-band sensor
    /// with transport delay
    tau_lambda_sensor: Real::parameter(0.1).unit("s").range(0.01, 2.0);
    /// Auxiliary load factor xi_aux of the FMEP model (eq. 2.12). 1: no auxiliaries
    xi_aux: Real::parameter(1.0).range(0.5, 3.0);
    /// Boost layout factor Pi_bl of the FMEP model (eq. 2.12). 1: naturally aspirated
    Pi_bl: Real::parameter(1.0).range(0.5, 3.0);
    /// Below this speed the engine cannot run: no injection, no combustion, running = false. 500
    /// rpm: chosen, below the lowest stable idle of a car engine (idle at about 800 rpm is the
    /// controller's matter)
    N_min: Real::parameter(500.0).unit("rpm").range(100.0, 2000.0);
    /// Below this speed the drag (friction and pumping) torque of the non-running engine fades
    /// linearly to 0 at standstill, so that a stopped engine exerts no torque. 100 rpm: chosen
    /// (numerical, keeps the drag Lipschitz). Must not exceed N_min
    N_drag_ramp: Real::parameter(100.0).unit("rpm").range(1.0, 1000.0);
    /// Bore B (eq. 2.12): (4 bore_stroke_ratio V_d / (pi n_cyl))^(1/3)
    bore = 40: Real::calculated_parameter().unit("m");
    /// Stroke: bore / bore_stroke_ratio (mean piston speed mps = 2 stroke N, eq. 2.12)
    stroke: Real::calculated_parameter().unit("m");
    /// Intake manifold volume V_i = V_i_rel V_d (eq. 2.5)
    V_i: Real::calculated_parameter().unit("L");
    /// Effective throttle area at full opening, A_th_per_litre V_d
    A_th_max: Real::calculated_parameter().unit("cm2");
    /// Accelerator signal to the engine S_ice (eq. 2.1), 0 = throttle at its leakage area, 1 =
    /// fully open (effective throttle area linear in S_ice). Start: 0, as the Controller gives it
    /// at the start of the hybrids (the conventional car's SSP gives its idling value in its
    /// parameter set)
    S_ice = 50: Real::input(0.0).range(0.0, 1.0);
    /// Engine (crankshaft) speed from the driveline; a negative speed is treated as 0 (a warning is
    /// logged). Start: 0, the engine at rest as the hybrids start (the conventional car's SSP gives
    /// its idle speed in its parameter set)
    omega_ice: Real::input(0.0).unit("rad/s");
    /// Engine switched on (injection and ignition enabled). Off: no fuel, throttle at its leakage
    /// area, only the drag torque
    engine_on: Boolean::input(true);
    /// Torque the engine delivers to the driveline: the brake torque (eqs. 2.8-2.13; negative =
    /// drag: closed throttle, engine off) plus the starter's torque T_starter while it cranks
    T_ice = 60: Real::output().unit("N.m").depends(&[omega_ice, engine_on, starter]);
    /// Brake power of the engine, (T_ice - T_starter) omega_ice: without the starter's power
    /// P_starter
    P_ice: Real::output().unit("W").depends(&[omega_ice, engine_on]);
    /// Injected fuel flow m_fi (eq. 2.7): the flow out of the fuel tank; 0 unless running; never
    /// negative
    m_dot_fuel: Real::output().unit("kg/s").depends(&[omega_ice, engine_on]);
    /// Fuel flow into the cylinders m_fc (eq. 2.6): direct part plus evaporation from the puddle
    m_dot_fc: Real::output().unit("kg/s").depends(&[omega_ice, engine_on]);
    /// Injected fuel volume flow, m_dot_fuel / rho_fuel (the psi of eq. 4.7, litres per second)
    fuel_volume_flow: Real::output().unit("L/s").depends(&[omega_ice, engine_on]);
    /// Fuel consumed (injected) since the start, the integral of m_dot_fuel
    fuel_mass: Real::output().unit("kg").depends(&[]);
    /// Fuel consumed since the start, fuel_mass / rho_fuel (the Psi of eq. 4.5)
    fuel_volume: Real::output().unit("L").depends(&[]);
    /// In-cylinder air/fuel equivalence ratio lambda = m_ac / (AF_s m_fc); reported as at most 10
    /// (also when no fuel reaches the cylinders)
    lambda: Real::output().depends(&[omega_ice, engine_on]);
    /// Correction factor lambda_reg of the injection (eq. 2.7), the state of the integral lambda
    /// controller; held while not running
    lambda_reg: Real::output().depends(&[]);
    /// Lambda sensor reading (first-order lag of lambda); held while not running
    lambda_measured: Real::output().depends(&[]);
    /// Intake manifold pressure p_im (eq. 2.5)
    p_im: Real::output().unit("Pa").depends(&[]);
    /// Air flow past the throttle m_at (isentropic restriction flow)
    m_dot_at: Real::output().unit("kg/s").depends(&[S_ice, engine_on]);
    /// Air flow into the cylinders m_ac (eq. 2.4)
    m_dot_ac: Real::output().unit("kg/s").depends(&[omega_ice]);
    /// Fuel puddle mass m_fp (eq. 2.6)
    m_fp: Real::output().unit("kg").depends(&[]);
    /// Brake mean effective pressure (eqs. 2.12, 2.13), solved in closed form
    BMEP: Real::output().unit("Pa").depends(&[omega_ice, engine_on]);
    /// Brake efficiency P_ice / (m_dot_fc q_HV) while running and delivering power, else 0 (the
    /// starter's power is not counted)
    eta_brake: Real::output().depends(&[omega_ice, engine_on]);
    /// Brake work delivered since the start, the integral of P_ice (without the starter's work
    /// E_starter)
    E_ice: Real::output().unit("J").depends(&[]);
    /// True when the engine burns fuel: engine_on and omega_ice at least N_min
    running: Boolean::output().depends(&[omega_ice, engine_on]);
    /// Stall torque of the starter at the crankshaft per litre of displacement: T_starter_stall =
    /// T_starter_per_litre V_d (the drag it must overcome scales with V_d). 20 N.m/L: 23 N.m at
    /// 1.15 L, 46 N.m at 2.3 L; with omega_starter_free a peak power T_stall omega_free / 4 of 0.84
    /// kW and 1.69 kW, the class of 12 V starters for these engines (0.8-1.4 kW at 1.0-1.6 L, up to
    /// about 2 kW at 2-2.5 L); at N_min it exceeds the drag against a full manifold vacuum (see the
    /// documentation). 0 = no starter
    T_starter_per_litre = 29: Real::parameter(20.0).unit("N.m/L").range(0.0, 200.0);
    /// Free (no-load) speed of the starter referred to the crankshaft: its torque falls linearly
    /// from the stall torque to 0 there (DC starter through its pinion ratio), and above it the
    /// overrunning clutch disengages. 146.6 rad/s = 1400 rpm: chosen above N_min (the model fires
    /// only at N_min = 500 rpm, a real engine at a cranking speed of 150-300 rpm)
    omega_starter_free: Real::parameter(146.60765716752366).unit("rad/s").range(1.0, 1000.0);
    /// Stall torque of the starter at the crankshaft, T_starter_per_litre V_d
    T_starter_stall = 44: Real::calculated_parameter().unit("N.m");
    /// Starter switched on (its solenoid engaged). It cranks while omega_ice is below
    /// omega_starter_free; fuel and combustion still need engine_on and omega_ice at least N_min
    starter = 53: Boolean::input(false);
    /// Starter torque at the crankshaft: T_starter_stall (1 - omega_ice / omega_starter_free) while
    /// cranking, else 0 (never negative); included in T_ice
    T_starter = 78: Real::output().unit("N.m").depends(&[omega_ice, starter]);
    /// Starter mechanical power at the crankshaft, T_starter omega_ice (its 12 V battery is outside
    /// the model)
    P_starter: Real::output().unit("W").depends(&[omega_ice, starter]);
    /// Starter mechanical work at the crankshaft since the start, the integral of P_starter (not
    /// engine work: not in E_ice)
    E_starter: Real::output().unit("J").depends(&[]);
    /// True while the starter is engaged and drives: starter on and omega_ice below
    /// omega_starter_free
    cranking: Boolean::output().depends(&[omega_ice, starter]);
}

#[cfg(test)]
mod tests {
    /// `modelDescription/Engine.xml` is what this declaration generates (`FMI_BLESS=1 cargo test`
    /// rewrites it).
    #[test]
    fn committed_model_description_is_current() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../modelDescription/Engine.xml"
        );
        assert_eq!(
            fmi_glue::describe::committed_is_current(&super::MODEL_INFO, path),
            Ok(())
        );
    }
}
