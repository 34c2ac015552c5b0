//! Local forward kinematics: the tracker used while the legs are driven. With legs `i,j` locked at
//! `phi_i`, `phi_j` and the four lengths fixed, the closure equations (paper eqs. 1–9, written here as
//! six scalar constraints on the pose) are solved by Newton's method from a nearby pose.
//!
//! The constraints: `|P_k − A_k| = d_k` for the four legs, and `(P_k − A_k)·u_k = 0` for the two locked
//! legs (the tip stays in its leg plane). Their Jacobian with respect to a platform twist is the line matrix
//! of SPEC §2, so the solver fails exactly where the structure is singular. Allocation-free; failures are
//! values.

use super::{LockedPair, Lu6, Pose};
use crate::model::{LEGS, RobotModel};
use nalgebra::{Matrix6, Vector3, Vector6};

/// What fixes the platform: the locked pair, the locked legs' plane angles, and the four lengths.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Closure {
    /// The locked pair, whose legs keep their plane angles `phi`.
    pub pair: LockedPair,
    /// `phi` of the locked legs, in the order of `pair.locked()`.
    pub phi: [f64; 2],
    /// The four leg lengths, metres.
    pub lengths: [f64; LEGS],
}

/// Why the tracker gave up.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum FkFailure {
    /// The residual did not fall below the tolerance.
    #[error("Newton did not converge in {iterations} iterations (residual {residual:.3e})")]
    NoConvergence {
        /// Iterations done.
        iterations: usize,
        /// The largest closure residual at the end, metres.
        residual: f64,
    },
    /// The closure Jacobian could not be inverted: the pose is at a parallel singularity.
    #[error("the closure Jacobian is singular (a parallel singularity)")]
    Singular,
}

/// Newton settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonOptions {
    /// Converged when every residual is below this (metres).
    pub tolerance: f64,
    /// Iterations before giving up with [`FkFailure::NoConvergence`].
    pub max_iterations: usize,
    /// Largest step per iteration (metres, and radians times the characteristic length), so that Newton
    /// does not leap to another assembly mode.
    pub max_step: f64,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        Self { tolerance: 1e-12, max_iterations: 30, max_step: 0.05 }
    }
}

/// The six residuals at a pose and their Jacobian w.r.t. a platform twist (zero where not asked for).
type Linearised = (Vector6<f64>, Matrix6<f64>);

/// A converged pose and how many iterations it took.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FkSolution {
    /// The converged platform pose.
    pub pose: Pose,
    /// Newton iterations it took.
    pub iterations: usize,
}

impl Closure {
    /// The unit swing axes `u = e × z` of the two locked legs.
    #[inline]
    pub fn plane_normals(&self) -> [Vector3<f64>; 2] {
        self.phi.map(|p| Vector3::new(p.sin(), -p.cos(), 0.0))
    }

    /// The six residuals at `pose` (metres): lengths minus targets, then the locked tips' distances from
    /// their leg planes.
    #[inline]
    pub fn residual(&self, model: &RobotModel, pose: &Pose) -> Vector6<f64> {
        self.evaluate(model, pose, false).0
    }

    /// Residuals and (optionally) the Jacobian w.r.t. the twist `(δt, δω)` applied by [`Pose::perturbed`].
    #[inline]
    fn evaluate(&self, model: &RobotModel, pose: &Pose, jacobian: bool) -> Linearised {
        self.evaluate_with(model, pose, jacobian, &self.plane_normals())
    }

    /// [`Closure::evaluate`] with the plane normals given (two sines and cosines fewer per evaluation).
    #[inline]
    fn evaluate_with(
        &self,
        model: &RobotModel,
        pose: &Pose,
        jacobian: bool,
        normals: &[Vector3<f64>; 2],
    ) -> Linearised {
        let mut r = Vector6::zeros();
        let mut j = Matrix6::zeros();
        let mut row = |k: usize, dir: Vector3<f64>, arm: Vector3<f64>| {
            if jacobian {
                let m = arm.cross(&dir);
                for c in 0..3 {
                    j[(k, c)] = dir[c];
                    j[(k, c + 3)] = m[c];
                }
            }
        };
        let mut points = [Vector3::zeros(); LEGS];
        for (k, leg) in model.legs.iter().enumerate() {
            let arm = pose.rotation * leg.platform_anchor;
            let p = pose.translation + arm;
            points[k] = p;
            let g = p - leg.base_anchor;
            let d = g.norm();
            r[k] = d - self.lengths[k];
            row(k, g / d, arm);
        }
        for (s, leg_index) in self.pair.locked().into_iter().enumerate() {
            let leg = &model.legs[leg_index];
            let arm = points[leg_index] - pose.translation;
            r[4 + s] = (points[leg_index] - leg.base_anchor).dot(&normals[s]);
            row(4 + s, normals[s], arm);
        }
        (r, j)
    }

    /// Newton's method from `seed`.
    pub fn solve_near(
        &self,
        model: &RobotModel,
        seed: &Pose,
        options: &NewtonOptions,
    ) -> Result<FkSolution, FkFailure> {
        let normals = self.plane_normals();
        let first = self.evaluate_with(model, seed, true, &normals);
        self.newton(model, *seed, first, &normals, options).map(|(s, _)| s)
    }

    /// Newton to `coarse`, then on to `fine` where it can (else the `coarse` pose), each pose evaluated
    /// once: the pose and its largest residual (metres). Where `coarse` fails, `seed` and its residual.
    pub(crate) fn polish(
        &self,
        model: &RobotModel,
        seed: &Pose,
        coarse: &NewtonOptions,
        fine: &NewtonOptions,
    ) -> (Pose, f64) {
        let normals = self.plane_normals();
        let first = self.evaluate_with(model, seed, true, &normals);
        let at_seed = first.0.amax();
        match self.newton(model, *seed, first, &normals, coarse) {
            Ok((s, rj)) => {
                let at_s = rj.0.amax();
                self.newton(model, s.pose, rj, &normals, fine)
                    .map_or((s.pose, at_s), |(f, rj)| (f.pose, rj.0.amax()))
            }
            Err(_) => (*seed, at_seed),
        }
    }

    /// Newton's method from `pose`, whose residuals and Jacobian are `rj`: the solution with its residuals
    /// and Jacobian.
    fn newton(
        &self,
        model: &RobotModel,
        mut pose: Pose,
        mut rj: Linearised,
        normals: &[Vector3<f64>; 2],
        options: &NewtonOptions,
    ) -> Result<(FkSolution, Linearised), FkFailure> {
        let length = model.characteristic_length();
        let mut residual = f64::INFINITY;
        for it in 0..=options.max_iterations {
            let (r, j) = rj;
            residual = r.amax();
            if residual < options.tolerance {
                return Ok((FkSolution { pose, iterations: it }, rj));
            }
            if it == options.max_iterations || !residual.is_finite() {
                break;
            }
            let Some(step) = Lu6::new(j).solve(&-r) else { return Err(FkFailure::Singular) };
            let (dt, dw) = (step.fixed_rows::<3>(0).into_owned(), step.fixed_rows::<3>(3).into_owned());
            let size = dt.norm() + length * dw.norm();
            if !size.is_finite() {
                return Err(FkFailure::Singular);
            }
            let scale = if size > options.max_step { options.max_step / size } else { 1.0 };
            pose = pose.perturbed(&(dt * scale), &(dw * scale));
            rj = self.evaluate_with(model, &pose, true, normals);
        }
        Err(FkFailure::NoConvergence { iterations: options.max_iterations, residual })
    }
}
