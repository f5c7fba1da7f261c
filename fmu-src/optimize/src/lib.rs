//! Predictive power-split optimization of the parallel HEV: thesis chapter 4 (the linear
//! problem of Table 4.1 and the horizon study of Table 4.2) and the extensions its chapter 5
//! asks for (dynamic programming, ECMS, a more accurate convex model, MPC).
//!
//! Equation numbers are the thesis's. Units: SI (W, J, s), fuel in litres, SOC as a fraction.

pub mod accurate;
pub mod dp;
pub mod exact;
pub mod linear;
pub mod lp;
pub mod lp_banded;
pub mod machine;
pub mod model;
pub mod plant;
pub mod convex;
pub mod ecms;
pub mod budget;
pub mod mpc;
pub mod online;
