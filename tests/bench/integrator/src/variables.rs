//! The variables of Integrator.fmu, declared once: the glue checks every call against this
//! declaration and `tests/bench/integrator/modelDescription.xml` is generated from it (see
//! `fmi_glue::decl`). The equations are in `doc.html` and the crate's `lib.rs`.

use fmi_glue::decl::Real;

fmi_glue::model! {
    /// Benchmark only (not packaged by build-fmu): a one-state integrator dx/dt = u on the
    /// project's FMI glue, to measure the glue's cost per FMU per step
    Integrator {
        events: "Events of the model (none)",
        experiment: (0.0, 10.0, 0.001),
    }
    /// The state at the start
    x0: Real::parameter(0.0);
    /// The rate of change of x, held over a step
    u: Real::input(0.0);
    /// The state, x(t) = x0 + integral of u (exact for u held over each step)
    x: Real::output().depends(&[]);
}

#[cfg(test)]
mod tests {
    /// `tests/bench/integrator/modelDescription.xml` is what this declaration generates (`FMI_BLESS=1 cargo test`
    /// rewrites it).
    #[test]
    fn committed_model_description_is_current() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/modelDescription.xml");
        assert_eq!(
            fmi_glue::describe::committed_is_current(&super::MODEL_INFO, path),
            Ok(())
        );
    }
}
