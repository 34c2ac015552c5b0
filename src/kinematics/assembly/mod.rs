//! Every assembly mode: all real poses of the 2RS-2US structure (paper §II-A) for given lengths, locked
//! pair and locked `phi`.
//!
//! Method. Held by legs 1 and 2 (the locked pair) the `P1P2` axis has one degree of freedom, the RSSR loop
//! of eq. (1), and the platform turns about that axis; eqs. (2) and (3) (legs 3 and 4) fix the turn. The
//! paper's first elimination (after eq. 9) removes the turn, `c3` and `s3`: what is left is one equation
//! `F = 0` in `P1` and the axis alone (module `resultant`), a polynomial in their coordinates that is smooth
//! everywhere, also where eq. (2) has no real solution. So the assembly modes are the roots of one smooth
//! function along the RSSR curve, where the paper goes on to a second elimination and a univariate
//! polynomial of high degree (ill-conditioned, with spurious roots):
//!  1. the RSSR curve is a set of closed loops (at most two). Their ends (where the discriminant of eq. (1)
//!     vanishes) are the real roots of a quartic, found exactly (no sampling), and each loop is run by a
//!     parameter `ψ` that passes smoothly through them (module `chain`);
//!  2. `F` along each loop, with its slope, by the periodic root finder (module `roots`): first a quarter of
//!     `samples`, at least `BASE_SAMPLES` (48, half the default; all of them when fewer are asked for), then,
//!     wherever `|F|` at a cell end is below `ZOOM` of the largest `|F|` sampled on the loop (next to every
//!     root, and where `F` hugs zero), cells halved down to `2π/samples`. Where the loop nearly pinches (the
//!     discriminant comes close to zero without vanishing: `P2` swings fast) the place and width are known in
//!     closed form and 16 samples more go there;
//!  3. at each root, the platform that solves both eq. (2) and eq. (3) (module `resultant`; both if two
//!     modes share the axis), polished by the 6×6 Newton of [`super::fk`]; duplicates are merged.
//!
//! One level of loops and a cheap chain per sample (one sine–cosine pair, one square root, no frame about
//! the axis), where the previous sweep ([`assembly_modes_reference`], kept as the tests' reference) followed
//! eq. (2) as a second level of loops with 96 samples of a dearer chain on each: 0.26–0.29× its time on the
//! built-in robot (criterion, paired in one run; README "Benchmarks"). Most of a solve is those samples and
//! the finder's tests between them; the finder allocates nothing per loop, and the polish evaluates each pose
//! once.
//!
//! The finder leaves a cell alone only when its end values and slopes exclude a root (or a second and third
//! one, for a sign change) under a curvature bound — twice the curvature of the cubic Hermite interpolant;
//! otherwise it halves it, up to six times, and where the slopes show a minimum of `|F|` inside, it locates
//! the minimum. So a close pair of roots inside one cell is found.
//!
//! Limits. The curvature bound is estimated from the samples, not proven: a feature of `F` much narrower than
//! a cell that neither comes from a near-pinch nor leaves a trace at the cell's ends could still hide a pair
//! of roots. Because `F` is the product of eq. (3)'s residuals at the two solutions of eq. (2), two modes
//! whose axes nearly coincide (same `P1` and `P2`, another turn) are a close pair of roots of `F` with a
//! shallow dip between them; and where eq. (3) nearly repeats eq. (2) along a stretch of the loop `F` hugs
//! zero with small wiggles — that is what the cells halved where `|F|` is small are for. Without them, 16
//! samples per loop missed 16 of 158,556 modes in 24,000 far poses. With them but only 24 first samples, one
//! far pose of 12,000 lost four modes (two close pairs of roots, the dip between them inside one first cell
//! and invisible at its ends; kept as a test); with 48, none of 60,000 far poses (48,000 of them without the
//! singularity filter) and 12,000 workspace poses lost one against the reference at 8× its samples
//! (`examples/fk_stress.rs`, README). That is a margin of two in the first samples, not a proof. Next to a
//! singularity two modes nearly coincide (a double root is a singular configuration): a pair whose `|F|` dips
//! through zero by less than `DOUBLE` of its scale may be reported once. Where the chain itself is degenerate
//! (the `P1P2` axis through `A3` and `A4` at once, a discriminant of eq. (1) vanishing twice in one place)
//! samples are dropped.

mod chain;
mod point;
mod reference;
mod resultant;
mod roots;
mod trig;

use super::LockedPair;
use super::Pose;
use super::fk::{Closure, NewtonOptions};
use crate::model::RobotModel;
use chain::{Rssr, Sweep};
pub use reference::assembly_modes_reference;
use roots::{Periodic, Zoom};

/// The resolution of the sweep: cells of `2π/DEFAULT_SAMPLES` of each RSSR loop wherever the resultant is
/// small (and half that many first samples elsewhere), as [`assembly_modes_with`] explains.
pub const DEFAULT_SAMPLES: usize = 96;
/// The fewest first samples per loop (all of them when fewer are asked for).
const BASE_SAMPLES: usize = 48;
/// Cells with an end where `|F|` is below this fraction of the loop's largest sample are refined to full
/// resolution.
const ZOOM: f64 = 0.01;
/// `|F|` below this, times the resultant's scale (the fourth power of the largest of `d3`, `d4`, `r3`,
/// `r4`), at a minimum of `|F|` counts as a double root.
const DOUBLE: f64 = 1e-13;
/// A root of the resultant gives a candidate platform where the other closure equation holds to this, times
/// the characteristic length: loose, since the Newton polish decides.
const GATE: f64 = 1e-5;
/// Innocenti's bound on the number of assembly modes of the 6-4 mechanism.
pub const MAX_MODES: usize = 32;

/// One assembly mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AssemblyMode {
    /// The platform pose of this mode.
    pub pose: Pose,
    /// Largest closure residual after polishing (metres).
    pub residual: f64,
}

/// Every real assembly mode for `closure`, each once, sorted by height of the platform (highest first).
///
/// ```
/// use rbrps::kinematics::{LockedPair, Pose, assembly_modes, closure_at};
/// use rbrps::model::RobotModel;
/// let model = RobotModel::builtin();
/// let pose = Pose::from_array([0.01, -0.005, 0.30, 0.01, 0.0, 0.02]);
/// // The lengths and the locked legs' phi of that pose, with legs 1 and 2 locked.
/// let closure = closure_at(&model, &pose, LockedPair::ALL[0]);
/// let modes = assembly_modes(&model, &closure);
/// assert!(modes.iter().any(|m| m.pose.distance(&pose, 0.1) < 1e-9), "the pose is one of them");
/// assert!(modes.len() <= 32);
/// ```
pub fn assembly_modes(model: &RobotModel, closure: &Closure) -> Vec<AssemblyMode> {
    assembly_modes_with(model, closure, DEFAULT_SAMPLES)
}

/// [`assembly_modes`] at another resolution: `samples` per RSSR loop where the resultant is small,
/// `max(samples/4, min(samples, 48))` first samples. More samples make it slower and finer everywhere; with
/// 48 or fewer it is a plain sweep of that many samples per loop.
pub fn assembly_modes_with(model: &RobotModel, closure: &Closure, samples: usize) -> Vec<AssemblyMode> {
    let mut sweep = Sweep::new(model, closure);
    let resultant = sweep.resultant();
    let mut rssr = Vec::with_capacity(2);
    sweep.rssr_loops(&mut rssr);
    let cell = std::f64::consts::TAU / samples as f64;
    let base = (samples / 4).max(samples.min(BASE_SAMPLES));
    let zoom = Zoom { cell, tau: ZOOM, small: 0.0 };
    let tol = GATE * model.characteristic_length();
    // Room for the usual counts (every mode twice, a root per mode and loop, two foci per loop) up front.
    let mut candidates: Vec<Pose> = Vec::with_capacity(2 * MAX_MODES);
    let (mut xs, mut foci) = (Vec::with_capacity(2 * MAX_MODES), Vec::with_capacity(4));
    for (k, lp) in rssr.iter().enumerate() {
        // The two signs of a full loop pinch at the same places: their foci (two quartics) once.
        if k == 0 || !matches!(lp, Rssr::Full { .. }) {
            foci.clear();
            sweep.rssr_foci(lp, &mut foci);
            foci.retain(|f| f.w < 2.0 * cell);
        }
        xs.clear();
        let mut f = |psi: f64| sweep.axis(lp, psi).map(|ax| resultant.at(&ax));
        Periodic { eval: &mut f, double_tol: DOUBLE * resultant.scale(), minima: None, zoom: Some(zoom) }
            .roots(0.0, base, &foci, &mut xs);
        for ax in xs.iter().filter_map(|&psi| sweep.axis(lp, psi)) {
            resultant.platforms(&ax, tol, |p| candidates.push(sweep.pose(&p)));
        }
    }
    polish_and_merge(model, closure, &candidates)
}

/// Newton-polishes every candidate (to 1e-13 m, then to rounding where it can), drops those that do not
/// converge, merges duplicates.
pub(super) fn polish_and_merge(
    model: &RobotModel,
    closure: &Closure,
    candidates: &[Pose],
) -> Vec<AssemblyMode> {
    let options = NewtonOptions { tolerance: 1e-13, max_iterations: 12, max_step: 0.02 };
    // Then to rounding: next to a singularity a residual of 1e-13 still leaves the pose 1e-13/inv_cond off.
    let finish = NewtonOptions { tolerance: 1e-15, max_iterations: 3, max_step: 1e-6 };
    let length = model.characteristic_length();
    let mut modes: Vec<AssemblyMode> = Vec::with_capacity(candidates.len().min(MAX_MODES));
    for seed in candidates {
        let (pose, residual) = closure.polish(model, seed, &options, &finish);
        if residual.is_nan() || residual >= 1e-10 {
            continue;
        }
        // The translation alone tells most modes apart, without the rotation angle's arcsine.
        let apart = |m: &AssemblyMode| {
            (m.pose.translation - pose.translation).norm() > 1e-7 || m.pose.distance(&pose, length) > 1e-7
        };
        if modes.iter().all(apart) {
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
