//! Deterministic dynamic programming (Bellman) over a SOC grid, on any quasi-static
//! [`Plant`]: the global optimum of the discretised problem, convex or not (e.g. with the
//! engine allowed to stop).
//!
//! The grid holds SOC_start exactly, with spacing δ, inside the plant's SOC window (optionally
//! narrowed). A decision moves the SOC from one grid point to another, so the EM power of a
//! transition is the one whose battery power gives exactly that SOC change (eq. 4.3); every
//! DP solution is therefore a feasible split of the continuous problem and its fuel an upper
//! bound of the continuous optimum, which it approaches as δ → 0 (the grid error).

use crate::model::Split;
use crate::plant::Plant;

/// Grid points whose best moves are searched together (independent scans, for the CPU's
/// parallel lanes).
const LANES: usize = 8;

/// DP options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DpGrid {
    /// Grid spacing δ of the SOC.
    pub delta: f64,
    /// The SOC window of the grid (clipped to the plant's).
    pub soc_lo: f64,
    pub soc_hi: f64,
}

/// The result: the optimal split and its size.
#[derive(Debug, Clone)]
pub struct DpResult {
    pub split: Split,
    pub grid_points: usize,
    pub transitions_evaluated: u64,
}

/// The largest EM power a DP move can give on a grid of spacing `delta`: the discharge move
/// of the most whole grid steps within the EM's range (a demand above the ICE's maximum plus
/// this is infeasible on the grid even if the continuous problem could just meet it).
pub fn max_em_power_on_grid(plant: &dyn Plant, delta: f64) -> Option<f64> {
    max_em_power_on_grid_at(plant, 0, delta)
}

/// [`max_em_power_on_grid`] at sample `k` (plants whose EM range depends on the sample).
pub fn max_em_power_on_grid_at(plant: &dyn Plant, k: usize, delta: f64) -> Option<f64> {
    let (_, em_hi) = plant.p_em_range_at(k);
    let dsoc = plant.ts() * plant.battery_power_at(k, em_hi) / plant.energy_capacity();
    let steps = (dsoc / delta + 1e-9).floor();
    plant.em_for_battery_power_at(k, steps * delta * plant.energy_capacity() / plant.ts())
}

/// Solves min Σ fuel over `p_prop` \[W\] from `soc0` back to `soc_end` (both put on the grid
/// as the nearest point to `soc0` + m δ).
pub fn solve(plant: &dyn Plant, p_prop: &[f64], soc0: f64, soc_end: f64, grid: DpGrid) -> Result<DpResult, String> {
    let n = p_prop.len();
    if !(grid.delta.is_finite() && grid.delta > 0.0) {
        return Err(format!("grid spacing {} must be positive", grid.delta));
    }
    let (pl_lo, pl_hi) = plant.soc_range();
    let (lo, hi) = (grid.soc_lo.max(pl_lo), grid.soc_hi.min(pl_hi));
    if !(lo <= soc0 && soc0 <= hi && lo <= soc_end && soc_end <= hi) {
        return Err(format!("SOC {soc0} → {soc_end} is outside the grid window [{lo}, {hi}]"));
    }
    let below = ((soc0 - lo) / grid.delta + 1e-9).floor() as i64;
    let above = ((hi - soc0) / grid.delta + 1e-9).floor() as i64;
    let g = (below + above + 1) as usize;
    let soc_of = |i: usize| soc0 + (i as i64 - below) as f64 * grid.delta;
    let i_start = below as usize;
    let i_end = ((soc_end - soc0) / grid.delta).round() as i64 + below;
    if i_end < 0 || i_end as usize >= g {
        return Err("the end SOC is off the grid".into());
    }
    let i_end = i_end as usize;
    // Reachable SOC steps per sample from the EM range.
    let (em_lo, em_hi) = plant.p_em_range();
    // (over every sample's own range, for plants whose EM range depends on the sample)
    let dsoc_at = |k: usize, p: f64| -plant.ts() * plant.battery_power_at(k, p) / plant.energy_capacity();
    let (mut d_min, mut d_max) = (plant.dsoc(em_lo).min(plant.dsoc(em_hi)), plant.dsoc(em_lo).max(plant.dsoc(em_hi)));
    if !(d_min.is_finite() && d_max.is_finite()) {
        (d_min, d_max) = (0.0, 0.0);
    }
    for k in 0..n {
        let (lo, hi) = plant.p_em_range_at(k);
        for d in [dsoc_at(k, lo), dsoc_at(k, hi)].into_iter().filter(|d| d.is_finite()) {
            d_min = d_min.min(d);
            d_max = d_max.max(d);
        }
    }
    let j_up = (d_max / grid.delta + 1e-9).floor() as i64;
    let j_dn = (d_min / grid.delta - 1e-9).ceil() as i64;
    if j_up > i64::from(i16::MAX) || j_dn < i64::from(i16::MIN) {
        return Err(format!("grid spacing {} is too fine: one sample spans more than {} grid steps", grid.delta, i16::MAX));
    }
    // The EM power of each step offset at sample k (the same for every grid point).
    let cap = plant.energy_capacity();
    let moves_at = |k: usize| -> Vec<(i64, f64)> {
        (j_dn..=j_up)
            .filter_map(|j| {
                let p_batt = -(j as f64) * grid.delta * cap / plant.ts();
                plant.em_for_battery_power_at(k, p_batt).map(|p| (j, p))
            })
            .collect()
    };
    let inf = f64::INFINITY;
    let mut value = vec![inf; g];
    value[i_end] = 0.0;
    let mut policy: Vec<i16> = vec![0; n * g];
    let mut evaluated = 0u64;
    for k in (0..n).rev() {
        let mut next = vec![inf; g];
        // Fuel of each move at this sample (the same for every grid point).
        let moves = moves_at(k);
        // The feasible moves (j ascending) with their fuel; from grid point i the moves that stay
        // on the grid (0 ≤ i + j < g) are a contiguous run of them, taken in the same ascending
        // order (the first of equal values wins, as in a scan of every move).
        let feasible: Vec<(i64, f64)> = moves.iter().filter_map(|&(j, p)| plant.step_at(k, p_prop[k], p).map(|s| (j, s.2))).collect();
        let on_grid = |i: usize| (feasible.partition_point(|m| m.0 < -(i as i64)), feasible.partition_point(|m| m.0 < (g - i) as i64));
        let mut i = 0;
        while i < g {
            let (a, b) = on_grid(i);
            if i + LANES <= g && on_grid(i + LANES - 1) == (a, b) {
                // LANES neighbouring points with the same moves: each its own scan, side by side
                // (their values are contiguous at every move)
                let mut best = [inf; LANES];
                let mut arg = [0i16; LANES];
                for &(j, c) in feasible.get(a..b).unwrap_or_default() {
                    let t = (i as i64 + j) as usize;
                    let w = &value[t..t + LANES];
                    for l in 0..LANES {
                        let v = c + w[l];
                        if v < best[l] {
                            best[l] = v;
                            arg[l] = j as i16;
                        }
                    }
                }
                next[i..i + LANES].copy_from_slice(&best);
                policy[k * g + i..k * g + i + LANES].copy_from_slice(&arg);
                evaluated += (LANES * (b - a)) as u64;
                i += LANES;
                continue;
            }
            let mut best = inf;
            let mut arg = 0i16;
            for &(j, c) in feasible.get(a..b).unwrap_or_default() {
                let v = c + value[(i as i64 + j) as usize];
                if v < best {
                    best = v;
                    arg = j as i16;
                }
            }
            evaluated += b.saturating_sub(a) as u64;
            next[i] = best;
            policy[k * g + i] = arg;
            i += 1;
        }
        value = next;
    }
    if !value[i_start].is_finite() {
        return Err("no feasible path on the SOC grid".into());
    }
    // Forward pass.
    let mut split = Split { ts: plant.ts(), p_prop: p_prop.to_vec(), ..Default::default() };
    let mut i = i_start;
    split.soc.push(soc_of(i));
    for (k, &pp) in p_prop.iter().enumerate() {
        let j = policy[k * g + i];
        let p_em = moves_at(k).iter().find(|m| m.0 == i64::from(j)).map(|m| m.1).unwrap_or(0.0);
        let (p_ice, p_brake, fuel) = plant.step_at(k, pp, p_em).ok_or("DP path is infeasible")?;
        split.p_ice.push(p_ice);
        split.p_em.push(p_em);
        split.p_brake.push(p_brake);
        split.fuel += fuel;
        i = (i as i64 + i64::from(j)) as usize;
        split.soc.push(soc_of(i));
    }
    Ok(DpResult { split, grid_points: g, transitions_evaluated: evaluated })
}
