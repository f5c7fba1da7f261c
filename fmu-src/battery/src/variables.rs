//! The variables of Battery.fmu, declared once: the glue checks every call against this
//! declaration and `modelDescription/Battery.xml` is generated from it (see
//! `fmi_glue::decl`). The equations are in `doc.html` and the crate's `lib.rs`.

use fmi_glue::decl::{Boolean, Integer, Real, Str};

fmi_glue::model! {
    /// NiMH traction battery of the thesis (section 2.3.4): SOC by coulomb counting (eq. 2.17),
    /// terminal voltage from an open-circuit-voltage curve f(SOC) (eq. 2.16) and an internal
    /// resistance, with BMS current and SOC limits
    Battery {
        events: "Events of the model: a BMS limit engaging or releasing",
        experiment: (0.0, 600.0, 1.0),
    }
    /// State of charge at the start (eq. 2.17). 0.6 = the thesis's optimization start (chapter 4)
    SOC_init: Real::parameter(0.6).range(0.0, 1.0);
    /// Capacity Q_max (eq. 2.17). 6.2 Ah: thesis 2.3.4 (Prius NHW11 pack)
    Q_max: Real::parameter(6.2).unit("A.h").range(0.01, 1000.0);
    /// Modules in series. 38 x 7.2 V = 273.6 V nominal: thesis 2.3.4 / Appendix A
    n_modules: Integer::parameter(38).range(1, 1000);
    /// Internal resistance per module while discharging. 0.030 Ohm: middle of the 0.027-0.038 Ohm
    /// of NREL ADVISOR ESS_NIMH6
    R_module_discharge: Real::parameter(0.03).unit("Ohm").range(0.0, 1.0);
    /// Internal resistance per module while charging. 0.020 Ohm: NREL ADVISOR ESS_NIMH6
    R_module_charge: Real::parameter(0.02).unit("Ohm").range(0.0, 1.0);
    /// BMS discharge current limit. 80 A: thesis 2.3.4
    I_discharge_max: Real::parameter(80.0).unit("A").range(0.0, 10000.0);
    /// BMS charge current limit (a positive number). 50 A: thesis chapter 4 (about 17 kW)
    I_charge_max: Real::parameter(50.0).unit("A").range(0.0, 10000.0);
    /// BMS lower SOC limit: at or below it the pack delivers no current (charging remains
    /// possible). 0.1: a protection limit below the strategies' windows (40-80 %, thesis 3.4)
    SOC_min: Real::parameter(0.1).range(0.0, 1.0);
    /// BMS upper SOC limit: at or above it the pack accepts no charge. 0.9: protection limit
    /// against overcharge (thesis 2.3.4)
    SOC_max: Real::parameter(0.9).range(0.0, 1.0);
    /// Coulombic efficiency while charging. 1 = eq. 2.17 as written; NREL ADVISOR ESS_NIMH6 gives
    /// about 0.9
    eta_coulomb: Real::parameter(1.0).range(0.01, 1.0);
    /// Open-circuit voltage per module over SOC (f(SOC) of eq. 2.16), a CSV file 'soc,ocv_module_V'
    /// with SOC from 0 to 1; relative to the FMU's resources folder, or absolute. Default: NREL
    /// ADVISOR ESS_NIMH6 (Prius modules)
    ocv_table: Str::parameter("ocv_nimh_module.csv");
    /// Demanded battery current, positive = discharge (the load's current, e.g. the electric
    /// machine's)
    i_batt = 20: Real::input(0.0).unit("A");
    /// A second demanded current, added to i_batt (positive = discharge): e.g. the series
    /// generator's, so that two machines can share the pack without a summing block
    i_aux: Real::input(0.0).unit("A");
    /// State of charge (eq. 2.17)
    SOC = 30: Real::output().depends(&[]);
    /// Terminal voltage of the pack: n_modules (f(SOC) - R i)
    u_terminal: Real::output().unit("V").depends(&[i_batt, i_aux]);
    /// Open-circuit voltage of the pack: n_modules f(SOC)
    u_ocv: Real::output().unit("V").depends(&[]);
    /// Current the pack lets flow after the BMS limits, positive = discharge
    i_actual: Real::output().unit("A").depends(&[i_batt, i_aux]);
    /// Electrical power at the terminals, u_terminal i_actual, positive = delivered
    p_terminal: Real::output().unit("W").depends(&[i_batt, i_aux]);
    /// Power dissipated in the internal resistance
    p_loss: Real::output().unit("W").depends(&[i_batt, i_aux]);
    /// Discharge current the BMS allows now (0 at SOC_min)
    i_discharge_available: Real::output().unit("A").depends(&[]);
    /// Charge current the BMS allows now, a positive number (0 at SOC_max)
    i_charge_available: Real::output().unit("A").depends(&[]);
    /// True when the current that flows differs from the demanded one (a current or SOC limit of
    /// the BMS)
    limit_active: Boolean::output().depends(&[i_batt, i_aux]);
    /// Energy delivered at the terminals since the start, negative when net charged
    E_terminal: Real::output().unit("J").depends(&[]);
    /// Energy dissipated in the internal resistance since the start
    E_loss: Real::output().unit("J").depends(&[]);
    /// Pack internal resistance for the present current (discharge or charge modules): the slope of
    /// u_terminal against the current, for a machine behind the pack to treat the pack as a
    /// Thevenin source over a step (ElectricMachine r_source)
    r_internal: Real::output().unit("Ohm").depends(&[i_batt, i_aux]);
}

#[cfg(test)]
mod tests {
    /// `modelDescription/Battery.xml` is what this declaration generates (`FMI_BLESS=1 cargo test`
    /// rewrites it).
    #[test]
    fn committed_model_description_is_current() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../modelDescription/Battery.xml"
        );
        assert_eq!(
            fmi_glue::describe::committed_is_current(&super::MODEL_INFO, path),
            Ok(())
        );
    }
}
