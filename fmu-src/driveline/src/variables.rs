//! The variables of Driveline.fmu, declared once: the glue checks every call against this
//! declaration and `modelDescription/Driveline.xml` is generated from it (see
//! `fmi_glue::decl`). The equations are in `doc.html` and the crate's `lib.rs`.

use fmi_glue::decl::{Boolean, Integer, Real};

fmi_glue::model! {
    /// Driveline and vehicle of the thesis (sections 2.3.6-2.3.8, eqs. 2.18-2.27): parallel, series
    /// or conventional topology, a slipping friction clutch for the ICE and a dog clutch for the
    /// EM, CVT ratio or step gearbox, road load T_vehicle with brake, and an optional flexible
    /// drive shaft (eq. 3.1, section 3.5.1)
    Driveline {
        events: "Events of the model: a clutch engaging or disengaging, the ICE clutch locking up or breaking away, the vehicle stopping or starting",
        experiment: (0.0, 100.0, 0.01),
    }
    /// Driveline topology: 1 = parallel (ICE - clutch - CVT ratio G_ice - final drive G_f, and EM -
    /// clutch - fixed gear G_em - G_f; eqs. 2.18-2.23), 2 = series (EM - G_em - G_f to the wheels,
    /// eqs. 2.24-2.27; ICE and generator on their own genset shaft), 3 = conventional (ICE - clutch
    /// - 5-speed step gearbox - G_f, no EM: the thesis's 2.3 L reference car)
    topology: Integer::parameter(1).range(1, 3);
    /// false = stiff drive shaft (chapter 2); true = flexible drive shaft with stiffness k_shaft
    /// and damping c_shaft between the final node (where the engines connect) and the wheels (eq.
    /// 3.1, section 3.5.1)
    flexible_shaft: Boolean::parameter(false);
    /// Vehicle mass. 1700 kg: thesis Appendix A
    m_vehicle: Real::parameter(1700.0).unit("kg").range(1.0, 100000.0);
    /// Wheel radius. 0.3 m (wheel diameter 6 dm): thesis Appendix A
    r_wheel: Real::parameter(0.3).unit("m").range(0.05, 2.0);
    /// ICE inertia (eq. 2.18). 0.1 kg.m2: thesis Appendix A
    I_ice: Real::parameter(0.1).unit("kg.m2").range(1e-06, 100.0);
    /// EM inertia (eqs. 2.21, 2.24). 0.01 kg.m2: thesis Appendix A
    I_em: Real::parameter(0.01).unit("kg.m2").range(1e-06, 100.0);
    /// Generator inertia on the series genset shaft (added to I_ice). 0.01 kg.m2: the thesis
    /// (2.3.5) models the generator with the EM's equations, so the EM's inertia (Appendix A) is
    /// used
    I_gen: Real::parameter(0.01).unit("kg.m2").range(0.0, 100.0);
    /// Final drive ratio G_f (eqs. 2.20-2.27). 4.056: a compact-car 5-speed transaxle (Hyundai
    /// M5BF2, 2004 shop manual); compact-car final drives are 3.6-4.4
    G_f: Real::parameter(4.056).range(0.5, 20.0);
    /// Fixed EM gear ratio G_em (eqs. 2.21-2.27). 2.0: puts the EM at about 4800 rpm at the 70 km/h
    /// where the thesis's strategy disengages it (thesis 3.4), within the 6000 rpm of a Prius Gen 1
    /// class 30-33 kW machine
    G_em: Real::parameter(2.0).range(0.1, 20.0);
    /// Step gearbox ratio of gear 1 (conventional topology). 3.462: Hyundai M5BF2 5-speed manual
    /// transaxle (2.0 L, 2004 shop manual), a plausible box for the thesis's 2.3 L reference car
    G_gear_1: Real::parameter(3.462).range(0.1, 20.0);
    /// Step gearbox ratio of gear 2 (conventional topology). 2.053: Hyundai M5BF2 5-speed manual
    /// transaxle (2.0 L, 2004 shop manual), a plausible box for the thesis's 2.3 L reference car
    G_gear_2: Real::parameter(2.053).range(0.1, 20.0);
    /// Step gearbox ratio of gear 3 (conventional topology). 1.393: Hyundai M5BF2 5-speed manual
    /// transaxle (2.0 L, 2004 shop manual), a plausible box for the thesis's 2.3 L reference car
    G_gear_3: Real::parameter(1.393).range(0.1, 20.0);
    /// Step gearbox ratio of gear 4 (conventional topology). 1.061: Hyundai M5BF2 5-speed manual
    /// transaxle (2.0 L, 2004 shop manual), a plausible box for the thesis's 2.3 L reference car
    G_gear_4: Real::parameter(1.061).range(0.1, 20.0);
    /// Step gearbox ratio of gear 5 (conventional topology). 0.837: Hyundai M5BF2 5-speed manual
    /// transaxle (2.0 L, 2004 shop manual), a plausible box for the thesis's 2.3 L reference car
    G_gear_5: Real::parameter(0.837).range(0.1, 20.0);
    /// Aerodynamic drag coefficient (a2 of 2.3.8). 0.30: PARAMETERS (NREL FASTSim, 1700 kg sedan
    /// C_d about 0.30; 2016 Prius 0.306)
    C_d: Real::parameter(0.3).range(0.0, 2.0);
    /// Frontal area (a2 of 2.3.8). 2.25 m2: PARAMETERS (NREL FASTSim, 2.2-2.3 m2)
    A_front: Real::parameter(2.25).unit("m2").range(0.0, 20.0);
    /// Rolling resistance coefficient (a0 of 2.3.8). 0.010: PARAMETERS (NREL FASTSim, 0.009-0.012
    /// for a 1700 kg sedan)
    C_rr: Real::parameter(0.01).range(0.0, 0.1);
    /// Linear road-load force coefficient F1 (a1 = r F1 of 2.3.8). 0: the usual quadratic fit with
    /// no linear term (the thesis's a1 is estimated; no public value for this car)
    F1_linear: Real::parameter(0.0).unit("N.s/m").range(0.0, 1000.0);
    /// Air density (a2 of 2.3.8). 1.2 kg/m3: dry air at 20 C, 1 atm (textbook)
    rho_air: Real::parameter(1.2).unit("kg/m3").range(0.0, 2.0);
    /// Gravitational acceleration (a0 and the grade torque). 9.81 m/s2: standard
    g_gravity: Real::parameter(9.81).unit("m/s2").range(1.0, 20.0);
    /// Brake pedal gain K_brake of 2.3.8: brake torque at the wheels at S_brake = 1. 5000 N.m:
    /// about 1 g of deceleration for 1700 kg on 0.3 m wheels (m g r = 5003 N.m), the order of a
    /// passenger car's service brakes
    K_brake: Real::parameter(5000.0).unit("N.m").range(0.0, 100000.0);
    /// Drive shaft torsional stiffness k (eq. 3.1), wheel side. 15 kN.m/rad: PARAMETERS (driveline
    /// literature 10-20 kN.m/rad)
    k_shaft: Real::parameter(15000.0).unit("N.m/rad").range(0.0, 10000000.0);
    /// Drive shaft damping c (eq. 3.1), wheel side. 50 N.m.s/rad: PARAMETERS (driveline literature
    /// 30-100 N.m.s/rad). Must be > 0 with a flexible shaft
    c_shaft: Real::parameter(50.0).unit("N.m.s/rad").range(0.0, 100000.0);
    /// Vehicle speed at the start (e.g. 27.78 m/s = 100 km/h for a coast-down); coupled engines
    /// start at the speeds their ratios give
    v_init: Real::parameter(0.0).unit("m/s").range(-100.0, 100.0);
    /// ICE speed at the start when the ICE is not coupled to the wheels (clutch open, neutral, or
    /// the series genset shaft). A non-zero value that differs from the speed a locked clutch would
    /// give (a car at rest with its engine idling) opens the clutch at the start whatever the
    /// inputs: the initial engine speed follows from the parameters alone, so a master that sets no
    /// input during initialization gets the same start
    omega_ice_init: Real::parameter(0.0).unit("rad/s").range(0.0, 2000.0);
    /// EM speed at the start when the EM clutch is open (parallel topology)
    omega_em_init: Real::parameter(0.0).unit("rad/s").range(-2000.0, 2000.0);
    /// Drive shaft twist phi = theta_final - theta_wheel at the start (eq. 3.1); only with a
    /// flexible shaft (e.g. for a free-oscillation test)
    shaft_twist_init: Real::parameter(0.0).unit("rad").range(-1.0, 1.0);
    /// ICE torque at its shaft (eq. 2.18), positive driving
    T_ice = 100: Real::input(0.0).unit("N.m");
    /// EM torque at its shaft (eqs. 2.21, 2.24), positive driving, negative regenerating; not used
    /// in the conventional topology
    T_em: Real::input(0.0).unit("N.m");
    /// Generator torque on the genset shaft (series topology), negative when generating; not used
    /// in the other topologies
    T_gen: Real::input(0.0).unit("N.m");
    /// Brake signal S_brake of 2.3.8, 0 = released, 1 = full (brake torque S_brake K_brake at the
    /// wheels, opposing the motion)
    S_brake: Real::input(0.0).range(0.0, 1.0);
    /// ICE clutch actuated (parallel and conventional): true = the actuator clamps the friction
    /// clutch with the capacity clutch_ice_engagement T_clutch_max; it then slips (eq. 2.18 with
    /// T_clutch = +-capacity, the slip power to E_clutch) until the speeds meet and locks; false =
    /// open, the ICE spins on its own inertia (eq. 2.18 with T_clutch = 0). Start: false, as the
    /// Controller gives it at the start of every vehicle (a hybrid starts on its EM with the engine
    /// off, the conventional car with the engine idling and the clutch open)
    clutch_ice: Boolean::input(false);
    /// EM clutch closed (parallel topology; the thesis disengages the EM above 70 km/h). An ideal
    /// dog clutch: closing it couples the EM instantly (angular momentum conserved, the lost
    /// kinetic energy goes to E_clutch); open, the EM spins on its own inertia
    clutch_em: Boolean::input(true);
    /// CVT ratio G_ice (2.3.7), ICE speed over propeller-shaft speed (parallel topology). A change
    /// while the ICE clutch is locked changes the ICE speed kinematically (the energy this takes is
    /// E_ratio); while it slips, only the slip
    G_ice: Real::input(1.0).range(0.25, 4.0);
    /// Selected gear of the step gearbox (conventional topology): 1-5, 0 = neutral (the ICE clutch
    /// then carries no torque). A change while the clutch is locked changes the ICE speed
    /// kinematically (E_ratio): open the clutch to shift
    gear: Integer::input(1).range(0, 5);
    /// Road grade angle, positive uphill: adds m g r sin(grade) to T_vehicle and scales the rolling
    /// resistance by cos(grade). The thesis (2.3.8) does not consider the slope: 0 by default
    road_grade: Real::input(0.0).unit("rad").range(-0.5, 0.5);
    /// ICE speed: G_ice G_f omega_final (or the gear's ratio G_f omega_final) when its clutch is
    /// locked (eqs. 2.19-2.20), its own speed when the clutch slips or is open (eq. 2.18), the
    /// genset speed in the series topology
    omega_ice = 200: Real::output().unit("rad/s").depends(&[clutch_ice, clutch_em, G_ice, gear, clutch_ice_engagement]);
    /// EM speed: G_em G_f omega_final when coupled (eqs. 2.23, 2.26), its own speed when its clutch
    /// is open; 0 in the conventional topology
    omega_em: Real::output().unit("rad/s").depends(&[clutch_ice, clutch_em, G_ice, gear, clutch_ice_engagement]);
    /// Genset shaft speed (ICE and generator, series topology); 0 in the other topologies
    omega_gen: Real::output().unit("rad/s").depends(&[]);
    /// Wheel speed
    omega_wheel: Real::output().unit("rad/s").depends(&[clutch_ice, clutch_em, G_ice, gear, clutch_ice_engagement]);
    /// Speed of the final node, where the engines connect to the drive shaft, referred to the wheel
    /// side (d theta_final/dt of eq. 3.1); equals omega_wheel with a stiff shaft
    omega_final: Real::output().unit("rad/s").depends(&[clutch_ice, clutch_em, G_ice, gear, clutch_ice_engagement]);
    /// Vehicle speed r_wheel omega_wheel
    v_vehicle: Real::output().unit("m/s").depends(&[clutch_ice, clutch_em, G_ice, gear, clutch_ice_engagement]);
    /// Distance travelled since the start
    distance: Real::output().unit("m").depends(&[]);
    /// Drive shaft torque at the wheels: k phi + c dphi/dt (eq. 3.1) when flexible; when stiff, the
    /// torque the shaft passes to the wheels, sum(n T) - J_final domega/dt (the analogue of eq.
    /// 2.22; a slipping ICE clutch contributes n T_clutch_ice to sum(n T))
    shaft_torque: Real::output().unit("N.m").depends(&[T_ice, T_em, S_brake, clutch_ice, clutch_em, G_ice, gear, road_grade, clutch_ice_engagement]);
    /// Drive shaft twist phi = theta_final - theta_wheel (eq. 3.1); 0 with a stiff shaft
    shaft_twist: Real::output().unit("rad").depends(&[]);
    /// Tractive power delivered by the drive shaft to the wheels, shaft_torque omega_wheel
    P_tractive: Real::output().unit("W").depends(&[T_ice, T_em, S_brake, clutch_ice, clutch_em, G_ice, gear, road_grade, clutch_ice_engagement]);
    /// True while the vehicle stands still (wheel speed exactly 0: the brake and rolling resistance
    /// hold it)
    standstill: Boolean::output().depends(&[clutch_ice, clutch_em, G_ice, gear, clutch_ice_engagement]);
    /// Work done by the ICE torque since the start, integral of T_ice omega_ice
    E_ice: Real::output().unit("J").depends(&[]);
    /// Work done by the EM torque since the start, integral of T_em omega_em (negative when
    /// regenerating)
    E_em: Real::output().unit("J").depends(&[]);
    /// Work done by the generator torque since the start (series), negative when generating
    E_gen: Real::output().unit("J").depends(&[]);
    /// Energy dissipated by the brake since the start
    E_brake: Real::output().unit("J").depends(&[]);
    /// Energy dissipated by the road load (rolling resistance a0, a1 v and aerodynamic drag a2 v^2)
    /// since the start
    E_road: Real::output().unit("J").depends(&[]);
    /// Potential energy gained on the grade since the start (m g times the height climbed)
    E_grade: Real::output().unit("J").depends(&[]);
    /// Energy dissipated in the drive shaft damping c since the start (eq. 3.1)
    E_shaft_damping: Real::output().unit("J").depends(&[]);
    /// Energy dissipated in the clutches since the start: the ICE clutch's slip work, integral of
    /// T_clutch_ice clutch_ice_slip, plus the kinetic energy lost when the EM's dog clutch couples
    /// instantly (angular momentum conserved)
    E_clutch: Real::output().unit("J").depends(&[clutch_ice, clutch_em, G_ice, gear, clutch_ice_engagement]);
    /// Energy added to the engines' kinetic energy by ratio or gear changes with the ICE clutch
    /// locked (kinematic model, see the documentation)
    E_ratio: Real::output().unit("J").depends(&[clutch_ice, clutch_em, G_ice, gear, clutch_ice_engagement]);
    /// Kinetic energy of the vehicle and of every rotating inertia now
    E_kinetic: Real::output().unit("J").depends(&[clutch_ice, clutch_em, G_ice, gear, clutch_ice_engagement]);
    /// Elastic energy in the drive shaft now, k phi^2 / 2
    E_shaft_potential: Real::output().unit("J").depends(&[]);
    /// Vehicle inertia at the wheels, I_vehicle = r_wheel^2 m_vehicle (2.3.8)
    I_vehicle = 300: Real::calculated_parameter().unit("kg.m2");
    /// Road-load coefficient a0 of 2.3.8 on level road (a wheel torque): r_wheel m_vehicle
    /// g_gravity C_rr
    a0: Real::calculated_parameter().unit("N.m");
    /// Road-load coefficient a1 of 2.3.8 (a wheel torque per speed): r_wheel F1_linear
    a1: Real::calculated_parameter().unit("N.s");
    /// Road-load coefficient a2 of 2.3.8 (a wheel torque per speed squared): r_wheel rho_air C_d
    /// A_front / 2
    a2: Real::calculated_parameter().unit("N.s2/m");
    /// Engagement of the ICE clutch, its normalized clamp force 0-1: the torque capacity is
    /// clutch_ice_engagement T_clutch_max while clutch_ice is true (0 = no capacity: open). 1 =
    /// fully engaged: with the start value, a closing clutch_ice gives a strong clutch that slips
    /// briefly and locks
    clutch_ice_engagement = 109: Real::input(1.0).range(0.0, 1.0);
    /// Torque capacity of the fully engaged ICE clutch, engine side. 300 N.m: a passenger-car
    /// clutch is sized to about 1.25-1.5 times the engine's maximum torque (150 percent is the
    /// textbook design value), here for the thesis's 2.3 L reference engine (about 200 N.m); the
    /// 1.15 L hybrid engine (about 100 N.m) gets the same clutch, 3 times its torque (drive
    /// clutch_ice_engagement at 0.5 for 1.5 times)
    T_clutch_max = 27: Real::parameter(300.0).unit("N.m").range(0.0, 100000.0);
    /// Slip speed of the ICE clutch, engine side: omega_ice - n omega_final with n = G_ice G_f
    /// (parallel) or the gear's ratio G_f (conventional); 0 while locked, in neutral and in the
    /// series topology (defined also while the clutch is open)
    clutch_ice_slip = 222: Real::output().unit("rad/s").depends(&[clutch_ice, clutch_em, G_ice, gear, clutch_ice_engagement]);
    /// Torque the ICE clutch transmits, engine side (T_clutch of eq. 2.18): locked, T_ice - I_ice n
    /// domega_final/dt (eq. 2.22 for the stiff parallel car); slipping, the capacity
    /// clutch_ice_engagement T_clutch_max with the sign of the slip; open, 0
    T_clutch_ice: Real::output().unit("N.m").depends(&[T_ice, T_em, S_brake, clutch_ice, clutch_em, G_ice, gear, road_grade, clutch_ice_engagement]);
    /// State of the ICE clutch: 0 = open (no capacity, or neutral, or the series topology), 1 =
    /// slipping, 2 = locked (lock-up when the slip reaches zero; break-away when the torque it must
    /// transmit exceeds the capacity)
    clutch_ice_state: Integer::output().depends(&[T_ice, T_em, S_brake, clutch_ice, clutch_em, G_ice, gear, road_grade, clutch_ice_engagement]);
}

#[cfg(test)]
mod tests {
    /// `modelDescription/Driveline.xml` is what this declaration generates (`FMI_BLESS=1 cargo test`
    /// rewrites it).
    #[test]
    fn committed_model_description_is_current() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../modelDescription/Driveline.xml"
        );
        assert_eq!(
            fmi_glue::describe::committed_is_current(&super::MODEL_INFO, path),
            Ok(())
        );
    }
}
