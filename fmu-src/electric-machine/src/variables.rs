//! The variables of ElectricMachine.fmu, declared once: the glue checks every call against this
//! declaration and `modelDescription/ElectricMachine.xml` is generated from it (see
//! `fmi_glue::decl`). The equations are in `doc.html` and the crate's `lib.rs`.

use fmi_glue::decl::{Boolean, Real};

fmi_glue::model! {
    /// Permanent-magnet DC electric machine of the thesis (section 2.3.3, eqs. 2.14-2.16) with
    /// field weakening above a base speed, fed by the battery through an ideal chopper that
    /// enforces the machine's current, torque, power and speed ratings; also the generator of the
    /// series topology (section 2.3.5) with other parameters. Defaults: a Prius NHW11 MG2 class
    /// traction machine (350 N.m, 33 kW, 6000 rpm) sized for the thesis's 273.6 V battery; the
    /// thesis's Appendix A machine is R_em 0.705, L_em 0.0091, k_em 0.44, I_motor_max 80,
    /// I_generator_max 50, omega_base T_max P_max omega_max 0. The shaft speed is an input: the
    /// driveline integrates it
    ElectricMachine {
        events: "Events of the model: the inverter's current limit engaging or releasing",
        experiment: (0.0, 1.0, 0.001),
    }
    /// Armature resistance R_em (eq. 2.15). 0.0766 Ohm: copper loss 3.67 kW = 10 % of 33 kW at the
    /// rated corner (350 N.m at 218.75 A, base speed), i.e. 90 % efficiency there, the low end of
    /// the 90-95 % ORNL measured on the Prius machines (ORNL/TM-2006/423). Thesis Appendix A
    /// machine: 0.7050 Ohm
    R_em: Real::parameter(0.0766).unit("Ohm").range(1e-06, 100.0);
    /// Armature inductance L_em (eq. 2.15). 0.00099 H: the Appendix A machine's time constant L/R =
    /// 0.0091/0.705 = 12.9 ms kept with R_em 0.0766 Ohm. Thesis Appendix A machine: 0.0091 H
    L_em: Real::parameter(0.00099).unit("H").range(1e-09, 10.0);
    /// Magnetization k_em (eqs. 2.14-2.15) below the base speed, torque per ampere = back-EMF per
    /// rad/s. Not given by the thesis. 1.6 N.m/A: full torque (350 N.m, 218.75 A) at base speed
    /// needs k omega_base + R I = 150.9 + 16.8 = 167.6 V, 85 % of the battery's lowest terminal
    /// voltage (38 modules at SOC 0.3, 288.3 V open circuit, less 80 A x 1.14 Ohm: 197.1 V; Battery
    /// FMU defaults, ADVISOR ESS_NIMH6). Thesis Appendix A machine: 0.44 N.m/A (no-load speed 622
    /// rad/s at 273.6 V)
    k_em: Real::parameter(1.6).unit("N.m/A").range(1e-06, 100.0);
    /// Inverter current rating while motoring (i_em at most this; the limit in force is
    /// i_limit_motor). 220 A: just above T_max/k_em = 218.75 A, so that the torque rating binds.
    /// The battery's own 80 A discharge limit (thesis 2.3.4) acts on i_batt, not here. Thesis
    /// Appendix A machine: 80 A
    I_motor_max = 4: Real::parameter(220.0).unit("A").range(0.0, 10000.0);
    /// Inverter current rating while generating, a positive number (i_em at least minus this; the
    /// limit in force is i_limit_generator). 220 A, as while motoring. The battery's own 50 A
    /// charge limit (thesis chapter 4) acts on i_batt, not here. Thesis Appendix A machine: 50 A
    I_generator_max: Real::parameter(220.0).unit("A").range(0.0, 10000.0);
    /// Machine current at the start (the state of eq. 2.15); must lie within the current limits. 0
    /// A: machine at rest
    i_em_init: Real::parameter(0.0).unit("A").range(-10000.0, 10000.0);
    /// Voltage command of the chopper, S_acc of eq. 2.16 (S_em in the thesis's nomenclature): the
    /// commanded machine voltage is S_em u_batt. Negative = reverse voltage
    S_em = 20: Real::input(0.0).range(-1.0, 1.0);
    /// Battery terminal voltage, U_max f(SOC) of eq. 2.16 as the battery delivers it (the Battery
    /// FMU's u_terminal). 273.6 V: thesis 2.3.4
    u_batt: Real::input(273.6).unit("V").range(0.0, 10000.0);
    /// Shaft speed omega_em (eq. 2.15), from the driveline (eq. 2.23/2.26) or, as a generator, from
    /// the engine
    omega_em: Real::input(0.0).unit("rad/s");
    /// Machine torque T_em = k_eff i_em (eq. 2.14, with field weakening k_eff = k_em min(1,
    /// omega_base/|omega_em|)), positive = driving in the positive direction
    T_em = 30: Real::output().unit("N.m").depends(&[omega_em]);
    /// Armature current i_em (eq. 2.15), positive = motoring torque
    i_em: Real::output().unit("A").depends(&[]);
    /// Current drawn from the battery, positive = discharge: i_batt = (u_em/u_batt) i_em (= S_em
    /// i_em when not limited), so that u_batt i_batt = u_em i_em (ideal chopper). The Battery FMU's
    /// input i_batt
    i_batt: Real::output().unit("A").depends(&[S_em, u_batt, omega_em]);
    /// Voltage applied to the machine, U_em of eqs. 2.15-2.16: S_em u_batt, or the voltage that
    /// holds the current at its limit
    u_em: Real::output().unit("V").depends(&[S_em, u_batt, omega_em]);
    /// Electrical power into the machine, u_batt i_batt = u_em i_em, positive = taken from the
    /// battery
    p_electric: Real::output().unit("W").depends(&[S_em, u_batt, omega_em]);
    /// Mechanical power at the shaft, T_em omega_em, positive = delivered to the driveline
    p_mechanical: Real::output().unit("W").depends(&[omega_em]);
    /// Copper losses R_em i_em^2
    p_loss: Real::output().unit("W").depends(&[]);
    /// Conversion efficiency at the operating point: motoring T w/(T w + R i^2), generating (|T w|
    /// - R i^2)/|T w|; 0 when there is no shaft power or it does not cover the losses. In [0, 1]
    efficiency: Real::output().depends(&[omega_em]);
    /// Back-EMF k_eff omega_em (eq. 2.15); constant k_em omega_base above the base speed
    back_emf: Real::output().unit("V").depends(&[omega_em]);
    /// True when the inverter applies another voltage than S_em u_batt to keep the current within
    /// [-i_limit_generator, i_limit_motor] (or cannot keep it there: overspeed)
    current_limited: Boolean::output().depends(&[S_em, u_batt, omega_em]);
    /// Electrical energy into the machine since the start, the integral of u_em i_em (= u_batt
    /// i_batt), exact over each step
    E_electric: Real::output().unit("J").depends(&[]);
    /// Mechanical energy delivered at the shaft since the start, the integral of T_em omega_em,
    /// exact over each step
    E_mechanical: Real::output().unit("J").depends(&[]);
    /// Copper losses since the start, the integral of R_em i_em^2, exact over each step
    E_loss: Real::output().unit("J").depends(&[]);
    /// Energy stored in the inductance now, L_em i_em^2 / 2. Balance: E_electric = E_mechanical +
    /// E_loss + E_magnetic - L_em i_em_init^2/2
    E_magnetic: Real::output().unit("J").depends(&[]);
    /// Base speed of field weakening (an extension of eqs. 2.14-2.15): above it k_eff = k_em
    /// omega_base/|omega_em|, so the back-EMF stays at k_em omega_base and the power at a given
    /// current is constant. 0 = no field weakening (the thesis). 94.29 rad/s (900 rpm) =
    /// P_max/T_max: the Prius NHW11 MG2's 350 N.m to about 400 rpm and 33 kW from about 1040 rpm
    /// (Toyota specifications). Thesis Appendix A machine: 0
    omega_base: Real::parameter(94.28571428571429).unit("rad/s").range(0.0, 100000.0);
    /// Torque rating, both directions: the current limit is at most T_max/k_eff. 0 = no torque
    /// rating. 350 N.m: Prius NHW11 MG2 (Toyota specifications). Thesis Appendix A machine: 0
    T_max: Real::parameter(350.0).unit("N.m").range(0.0, 100000.0);
    /// Mechanical power rating, both directions: the current limit is at most P_max/(k_eff
    /// |omega_em|). 0 = no power rating. 33 kW: Prius NHW11 MG2 (Toyota specifications). Thesis
    /// Appendix A machine: 0
    P_max: Real::parameter(33000.0).unit("W").range(0.0, 10000000.0);
    /// Speed rating: above it the machine does not motor (the current limit in the direction of
    /// rotation is 0; generating stays allowed) and over_speed is true. 0 = no speed rating. 628.3
    /// rad/s = 6000 rpm: Prius NHW11 MG2 (Toyota specifications); the EM turns at 525.8 rad/s at 70
    /// km/h through the Driveline's G_em 2.0 x G_f 4.056. Thesis Appendix A machine: 0
    omega_max: Real::parameter(628.3185307179587).unit("rad/s").range(0.0, 100000.0);
    /// Magnetization in force at the present speed, k_em min(1, omega_base/|omega_em|) (k_em
    /// without field weakening): T_em = k_eff i_em, back_emf = k_eff omega_em
    k_eff: Real::output().unit("N.m/A").depends(&[omega_em]);
    /// Upper current limit in force at the present speed (the motoring limit when omega_em >= 0):
    /// min(I_motor_max, T_max/k_eff, P_max/(k_eff |omega_em|)), 0 above omega_max when omega_em >
    /// 0. The most motoring torque is k_eff i_limit_motor, if the battery voltage allows k_eff
    /// omega_em + R_em i_limit_motor
    i_limit_motor: Real::output().unit("A").depends(&[omega_em]);
    /// Lower current limit in force at the present speed, as a positive number (the generating
    /// limit when omega_em >= 0; i_em at least minus this): min(I_generator_max, T_max/k_eff,
    /// P_max/(k_eff |omega_em|)), 0 above omega_max when omega_em < 0
    i_limit_generator: Real::output().unit("A").depends(&[omega_em]);
    /// True when |omega_em| exceeds the speed rating omega_max (never when omega_max = 0): the
    /// machine refuses to motor
    over_speed: Boolean::output().depends(&[omega_em]);
    /// Internal resistance of the source behind u_batt (Battery r_internal): over a step the DC
    /// voltage falls with the machine own battery current, u_b = u_batt - r_source (d i - d i0),
    /// solved with eq. 2.15 (resistance R_em + r_source S_em^2: exact, and stable for any
    /// communication step although the sized machines are electrically fast). 0: an ideal voltage
    /// source, u_batt held over the step
    r_source = 23: Real::input(0.0).unit("Ohm").range(0.0, 1000.0);
}

#[cfg(test)]
mod tests {
    /// `modelDescription/ElectricMachine.xml` is what this declaration generates (`FMI_BLESS=1 cargo test`
    /// rewrites it).
    #[test]
    fn committed_model_description_is_current() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../modelDescription/ElectricMachine.xml"
        );
        assert_eq!(
            fmi_glue::describe::committed_is_current(&super::MODEL_INFO, path),
            Ok(())
        );
    }
}
