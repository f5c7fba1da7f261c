//! A structure-exploiting exact solution of the thesis's linear problem (Table 4.1) for an
//! interval on which the SOC bounds do not bind: a second method that the LP is checked
//! against.
//!
//! With ψ affine (4.7) and SOC start = end (4.4), eq. 4.3 makes Σ P_em = 0, and the fuel is
//! T_s Σ (ψ0 + ψ1 max(0, P_prop − P_em)). Every joule the EM delivers at a sample with
//! P_prop > 0 saves ψ1 (up to min(P_em,max, P_prop) there), every joule it absorbs at a sample
//! with P_prop < 0 is free (up to min(−P_em,min, −P_prop)), and any other charging costs ψ1 per
//! joule, as much as its later use saves. So the optimum saves ψ1 T_s min(R, D), with
//! R = Σ min(−P_em,min, P_prop⁻) the recoverable braking power and D = Σ min(P_em,max, P_prop⁺)
//! the usable motoring power. (η_em does not enter: it only scales the SOC swing.)

use crate::model::{LinearProblem, Split};

/// The optimal fuel \[l\] of one interval and an optimal split, assuming the SOC bounds do not
/// bind; `None` if they do on the split constructed here (then the formula is only a bound).
pub fn optimal_interval(pb: &LinearProblem, p_prop: &[f64], soc0: f64) -> Option<Split> {
    let recoverable: f64 = p_prop.iter().map(|&p| (-p).max(0.0).min(-pb.p_em_min)).sum();
    let usable: f64 = p_prop.iter().map(|&p| p.max(0.0).min(pb.p_em_max)).sum();
    let e = recoverable.min(usable);
    // Charge e at braking samples and deliver e at driving samples, each proportionally.
    let (fr, fu) = (if recoverable > 0.0 { e / recoverable } else { 0.0 }, if usable > 0.0 { e / usable } else { 0.0 });
    let p_em: Vec<f64> = p_prop
        .iter()
        .map(|&p| if p < 0.0 { -fr * (-p).min(-pb.p_em_min) } else { fu * p.min(pb.p_em_max) })
        .collect();
    let p_ice: Vec<f64> = p_prop.iter().zip(&p_em).map(|(&p, &m)| (p - m).max(0.0)).collect();
    let p_brake: Vec<f64> = p_prop.iter().zip(&p_em).map(|(&p, &m)| (p - m).min(0.0)).collect();
    let mut soc = vec![soc0];
    for &m in &p_em {
        let next = soc[soc.len() - 1] + pb.dsoc(m);
        soc.push(next);
    }
    if soc.iter().any(|&s| s < pb.soc_min || s > pb.soc_max) {
        return None;
    }
    let fuel = p_ice.iter().map(|&p| pb.fuel(p)).sum();
    Some(Split { ts: pb.ts, p_prop: p_prop.to_vec(), p_ice, p_em, p_brake, soc, fuel })
}
