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
