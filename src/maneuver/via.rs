//! Candidate via poses (paper §III, Fig. 3): the pose `X_v` with `phi_i`, `phi_j` at their start values and
//! `phi_k`, `phi_l` at their goal values — four equations in six unknowns.
//!
//! Why this is hard: `phi` does not depend on `z` at all, and at a level platform roll and pitch move the tips
//! only vertically to first order, so the 4×6 Jacobian has rank 3 there (only `x`, `y`, yaw act) and is
//! ill-conditioned over the whole near-level sampling region. The solution set is a 2-dimensional family:
//! `z` (free) times a curve in `(x, y, yaw, roll, pitch)` that reaches the level platform only through the
//! second-order (quadratic) dependence of `phi` on the tilt.
//!
//! Two solvers:
//! - [`ViaMethod::Paper`]: Newton's method with minimum-norm steps from the start pose (the paper's method,
//!   kept as the reference). It stalls where the Jacobian loses rank.
//! - [`ViaMethod::Robust`]: Levenberg–Marquardt with minimum-norm damped steps, started from the start pose and,
//!   if that fails, from the start pose tilted by a ring of small tilts. The tilted seeds give the solver the
//!   first-order handle on the tilt that a level start lacks, so it can follow the quadratic dependence.
//!   Among the converged via poses the one closest to the start wins (the paper's local via pose).
//!   [`via_family`] returns every distinct one, for the family search of [`super::best`].
//!
//! These find one point of the family, blind to the joint limits; `super::search` moves from it to via poses
//! within them (the default), following the curve of `super::curve` at the exact heights of
//! `super::heights`.

use crate::kinematics::{Pose, wrap_angle};
use crate::model::{LEGS, RobotModel};
use nalgebra::{Matrix4, Matrix4x6, Rotation3, Vector3, Vector4, Vector6};

use super::Order;

/// How to find the via pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum ViaMethod {
    /// Newton, minimum-norm steps, from the start (the paper).
    Paper,
    /// Levenberg–Marquardt, minimum-norm damped steps, multi-seed.
    #[default]
    Robust,
}

/// The four target angles of the via pose, leg order 1..4.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViaTarget {
    /// `phi` the via pose must give each leg, radians.
    pub phi: [f64; LEGS],
}

impl ViaTarget {
    /// `phi` at the start for the first locked pair, at the goal for the second (Algorithm 1, lines 7–10).
    pub fn new(order: &Order, phi_start: &[f64; LEGS], phi_goal: &[f64; LEGS]) -> Self {
        let mut phi = *phi_goal;
        for k in order.first.locked() {
            phi[k] = phi_start[k];
        }
        Self { phi }
    }
}

/// Converged when every phi residual is below this (radians).
pub(super) const TOLERANCE: f64 = 1e-11;

/// Residuals `phi_n(X) − target_n` and their Jacobian w.r.t. the twist of [`Pose::perturbed`].
#[inline]
pub(super) fn evaluate(
    model: &RobotModel,
    pose: &Pose,
    target: &ViaTarget,
) -> (Vector4<f64>, Matrix4x6<f64>) {
    let mut r = Vector4::zeros();
    let mut j = Matrix4x6::zeros();
    for (n, leg) in model.legs.iter().enumerate() {
        let arm = pose.rotation * leg.platform_anchor;
        let g = pose.translation + arm - leg.base_anchor;
        let rho2 = g.x * g.x + g.y * g.y;
        r[n] = wrap_angle(g.y.atan2(g.x) - target.phi[n]);
        // dphi = (−g.y, g.x, 0)·δP / ρ², δP = δt + δω × arm.
        let dir = Vector3::new(-g.y / rho2, g.x / rho2, 0.0);
        let m = arm.cross(&dir);
        for c in 0..3 {
            j[(n, c)] = dir[c];
            j[(n, c + 3)] = m[c];
        }
    }
    (r, j)
}

/// `pose` moved by the twist `step` = (translation, rotation vector in world axes).
#[inline]
pub(super) fn apply(pose: &Pose, step: &Vector6<f64>) -> Pose {
    pose.perturbed(&step.fixed_rows::<3>(0).into_owned(), &step.fixed_rows::<3>(3).into_owned())
}

/// A twist in scaled units: rotations times `length` (so that they count like translations of one
/// platform radius).
#[inline]
pub(super) fn scaled(step: &Vector6<f64>, length: f64) -> Vector6<f64> {
    let mut s = *step;
    for c in 3..6 {
        s[c] *= length;
    }
    s
}

/// `pose` moved by a twist given in scaled units.
#[inline]
pub(super) fn apply_scaled(pose: &Pose, step: &Vector6<f64>, length: f64) -> Pose {
    apply(pose, &scaled(step, 1.0 / length))
}

/// Minimum-norm step `−Jᵀ (J Jᵀ + λ I)⁻¹ r` in the scaled variables (moments over the platform radius).
#[inline]
pub(super) fn min_norm_step(
    j: &Matrix4x6<f64>,
    r: &Vector4<f64>,
    lambda: f64,
    length: f64,
) -> Option<Vector6<f64>> {
    let mut js = *j;
    for row in 0..4 {
        for c in 3..6 {
            js[(row, c)] /= length;
        }
    }
    let a = js * js.transpose() + Matrix4::identity() * lambda;
    let y = a.cholesky()?.solve(r);
    let mut step = -(js.transpose() * y);
    for c in 3..6 {
        step[c] /= length;
    }
    step.iter().all(|v| v.is_finite()).then_some(step)
}

/// Newton with minimum-norm steps from `start` (the paper's Candidate).
pub fn via_pose_newton(model: &RobotModel, start: &Pose, target: &ViaTarget) -> Option<Pose> {
    let length = model.characteristic_length();
    let mut pose = *start;
    for _ in 0..40 {
        let (r, j) = evaluate(model, &pose, target);
        if r.amax() < TOLERANCE {
            return Some(pose);
        }
        let step = min_norm_step(&j, &r, 0.0, length)?;
        if step.norm() > 1.0 {
            return None;
        }
        pose = apply(&pose, &step);
    }
    None
}

/// Levenberg–Marquardt with minimum-norm damped steps from `seed`.
pub fn via_pose_lm(model: &RobotModel, seed: &Pose, target: &ViaTarget) -> Option<Pose> {
    let length = model.characteristic_length();
    let mut pose = *seed;
    let (mut r, mut j) = evaluate(model, &pose, target);
    let mut cost = r.norm_squared();
    let mut lambda = 1e-6;
    let mut stalled = 0;
    for _ in 0..60 {
        if r.amax() < TOLERANCE {
            return Some(pose);
        }
        // A least-squares minimum that is not a solution: give up early (no via pose near this seed).
        if stalled >= 6 {
            return None;
        }
        let step = min_norm_step(&j, &r, lambda, length)?;
        let trial = apply(&pose, &step);
        let (rt, jt) = evaluate(model, &trial, target);
        let ct = rt.norm_squared();
        if ct < cost {
            stalled = if ct > 0.999 * cost { stalled + 1 } else { 0 };
            (pose, r, j, cost) = (trial, rt, jt, ct);
            lambda = (lambda * 0.2).max(1e-14);
        } else {
            lambda *= 8.0;
            if lambda > 1e6 {
                return None;
            }
        }
    }
    (r.amax() < TOLERANCE).then_some(pose)
}

/// Tilts (radians) of the extra seeds: a ring around the start orientation.
const SEED_TILT: f64 = 0.12;
const SEED_DIRECTIONS: usize = 6;
/// Seeds of the robust solver: the start and the tilted ones.
pub(super) const SEEDS: usize = 1 + SEED_DIRECTIONS;

fn tilted_seeds(start: &Pose) -> impl Iterator<Item = Pose> + '_ {
    (0..SEED_DIRECTIONS).map(move |m| {
        let a = std::f64::consts::TAU * m as f64 / SEED_DIRECTIONS as f64;
        let tilt = Rotation3::new(Vector3::new(a.cos(), a.sin(), 0.0) * SEED_TILT);
        Pose { translation: start.translation, rotation: tilt * start.rotation }
    })
}

/// Every distinct via pose the robust solver finds from the start and the tilted seeds.
pub fn via_family(model: &RobotModel, start: &Pose, target: &ViaTarget) -> Vec<Pose> {
    let length = model.characteristic_length();
    let mut found: Vec<Pose> = Vec::new();
    for seed in std::iter::once(*start).chain(tilted_seeds(start)) {
        if let Some(p) = via_pose_lm(model, &seed, target)
            && found.iter().all(|q| q.distance(&p, length) > 1e-6)
        {
            found.push(p);
        }
    }
    found
}

/// The robust solver's via pose (the start seed first, then the closest of the tilted seeds') and how many
/// seeds it tried.
pub fn via_pose_robust(model: &RobotModel, start: &Pose, target: &ViaTarget) -> (Option<Pose>, usize) {
    if let Some(p) = via_pose_lm(model, start, target) {
        return (Some(p), 1);
    }
    let length = model.characteristic_length();
    let best = tilted_seeds(start)
        .filter_map(|s| via_pose_lm(model, &s, target))
        .min_by(|a, b| a.distance(start, length).total_cmp(&b.distance(start, length)));
    (best, SEEDS)
}

/// The via pose by `method`: for `Robust`, the start seed first, then the closest of the tilted seeds'.
pub fn via_pose(model: &RobotModel, start: &Pose, target: &ViaTarget, method: ViaMethod) -> Option<Pose> {
    match method {
        ViaMethod::Paper => via_pose_newton(model, start, target),
        ViaMethod::Robust => via_pose_robust(model, start, target).0,
    }
}
