//! The thesis's vehicles on the general co-simulation master ([`cosim`]): the vehicles as SSP
//! systems of our FMUs ([`vehicle`]), the monolithic reference ([`monolithic`]), the studies
//! and their summaries ([`study`], [`trace`]), the experiments of chapters 3 and 4
//! ([`reproduce`], [`chapter4`]) and their plots ([`plot`]). The `hev` command line is
//! `src/main.rs`.

pub mod capability;
pub mod chapter4;
pub mod check;
pub mod monolithic;
pub mod outdir;
pub mod parallel;
pub mod plot;
pub mod reproduce;
pub mod study;
pub mod sweep;
pub mod trace;
pub mod vehicle;
