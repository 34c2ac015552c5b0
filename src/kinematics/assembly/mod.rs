//! Every assembly mode: all real poses of the 2RS-2US structure (paper §II-A) for given lengths, locked
//! pair and locked `phi`.
//!
//! DOC PLACEHOLDER

mod chain;
mod roots;

use super::LockedPair;
use super::Pose;
use super::fk::{Closure, NewtonOptions};
use crate::model::RobotModel;
use chain::{Rssr, Spin, Sweep};
use roots::Periodic;

/// Samples per loop of the sweep.
pub const DEFAULT_SAMPLES: usize = 96;
/// Innocenti's bound on the number of assembly modes of the 6-4 mechanism.
pub const MAX_MODES: usize = 32;

/// One assembly mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AssemblyMode {
    pub pose: Pose,
    /// Largest closure residual after polishing (metres).
    pub residual: f64,
}

/// Every real assembly mode for `closure`, each once, sorted by height of the platform (highest first).
pub fn assembly_modes(model: &RobotModel, closure: &Closure) -> Vec<AssemblyMode> {
    assembly_modes_with(model, closure, DEFAULT_SAMPLES)
}

/// [`assembly_modes`] with an explicit number of samples per loop.
pub fn assembly_modes_with(model: &RobotModel, closure: &Closure, samples: usize) -> Vec<AssemblyMode> {
    let mut sweep = Sweep::new(model, closure);
    let mut rssr = Vec::with_capacity(2);
    sweep.rssr_loops(&mut rssr);
    let mut candidates: Vec<Pose> = Vec::new();
    let mut xs = Vec::new();
    for lp in &rssr {
        for sp in spins(&sweep, lp, samples, &mut xs) {
            xs.clear();
            let mut f = |chi: f64| sweep.residual(lp, &sp, chi).map(|(f, d, _)| (f, d));
            Periodic { eval: &mut f, double_tol: 1e-10 }.roots(0.0, samples, &mut xs);
            candidates.extend(
                xs.iter().filter_map(|&chi| sweep.residual(lp, &sp, chi)).map(|(_, _, p)| sweep.pose(&p)),
            );
        }
    }
    polish_and_merge(model, closure, &candidates)
}

/// The level-2 loops on `lp`: the intervals of `ψ` where the `P3` discriminant is positive, between the
/// roots found by the periodic finder, or the whole circle twice.
fn spins(sweep: &Sweep, lp: &Rssr, samples: usize, xs: &mut Vec<f64>) -> Vec<Spin> {
    xs.clear();
    let mut disc = |psi: f64| sweep.frame(lp, psi).map(|fr| (fr.disc, fr.disc_d));
    Periodic { eval: &mut disc, double_tol: 0.0 }.roots(0.0, samples, xs);
    let positive = |psi: f64| sweep.frame(lp, psi).is_some_and(|fr| fr.disc > 0.0);
    if xs.is_empty() {
        return if positive(0.0) {
            vec![Spin::Full { sigma: 1.0 }, Spin::Full { sigma: -1.0 }]
        } else {
            Vec::new()
        };
    }
    let n = xs.len();
    (0..n)
        .filter_map(|k| {
            let lo = xs[k];
            let hi = if k + 1 < n { xs[k + 1] } else { xs[0] + std::f64::consts::TAU };
            positive(0.5 * (lo + hi)).then_some(Spin::Interval { m: 0.5 * (lo + hi), h: 0.5 * (hi - lo) })
        })
        .collect()
}

/// Newton-polishes every candidate, drops those that do not converge, merges duplicates.
fn polish_and_merge(model: &RobotModel, closure: &Closure, candidates: &[Pose]) -> Vec<AssemblyMode> {
    let options = NewtonOptions { tolerance: 1e-13, max_iterations: 12, max_step: 0.02 };
    let length = model.characteristic_length();
    let mut modes: Vec<AssemblyMode> = Vec::new();
    for seed in candidates {
        let pose = match closure.solve_near(model, seed, &options) {
            Ok(s) => s.pose,
            Err(_) => *seed,
        };
        let residual = closure.residual(model, &pose).amax();
        if residual.is_nan() || residual >= 1e-10 {
            continue;
        }
        if modes.iter().all(|m| m.pose.distance(&pose, length) > 1e-7) {
            modes.push(AssemblyMode { pose, residual });
        }
    }
    modes.sort_by(|a, b| b.pose.translation.z.total_cmp(&a.pose.translation.z));
    modes
}

/// The closure that holds `pose` when `pair` is locked: its lengths and locked phi.
pub fn closure_at(model: &RobotModel, pose: &Pose, pair: LockedPair) -> Closure {
    let legs = super::leg_states(model, pose);
    let [i, j] = pair.locked();
    Closure { pair, phi: [legs[i].phi, legs[j].phi], lengths: legs.map(|l| l.length) }
}
