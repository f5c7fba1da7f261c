//! The subsystem models of "Optimal control of hybrid electric vehicles" (the thesis, chapter 2)
//! in plain Rust, without FMI: the FMUs wrap them, and a monolithic reference run calls them
//! directly. Equation numbers in comments are the thesis's.

pub mod battery;
pub mod controller;
pub mod csvfile;
pub mod cycle;
pub mod electric_machine;
pub mod driveline;
pub mod engine;
pub mod table;

/// The most one `fmi2DoStep` of a sub-stepping FMU of this project (the Engine, the Driveline)
/// may cover \[s\]: a longer step is refused at once with `fmi2Discard`
/// (`fmi_glue::bounded_step`), so every call is bounded work (1e5 Engine sub-steps of 1 ms,
/// 2e5 Driveline sub-steps of 0.5 ms).
pub const MAX_COMMUNICATION_STEP: f64 = 100.0;
