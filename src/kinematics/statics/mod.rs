//! Statics (SPEC §2 "Statics"): what the four actuators and the two locked brakes carry when the platform
//! stands still at a pose under a load, and how that compares with their ratings.
//!
//! **The equations.** Leg `k` exerts the force `f_k` on the platform at `P_k`. Its joints say which forces it
//! can carry: the spherical joint carries no moment, and the universal joint at `A_k` (the lock axis `z`, then
//! the swing axis `u_k = e_k × z`) carries no moment about `u_k`, nor about `z` unless the brake holds it.
//! Moments of the leg about `A_k`, with `g_k = P_k − A_k = d_k h_k`, `n_k = u_k × h_k` (the in-plane normal to
//! the leg) and `M_k` the moment about `A_k` of the weights of the leg's own links:
//!
//! - swing free:  `(g_k × f_k − M_k) · u_k = 0`, i.e. `f_k · n_k = ν_k := (M_k · u_k) / d_k`;
//! - lock free (released leg): `(g_k × f_k) · z = 0` (a weight has no moment about a vertical axis), i.e.
//!   `f_k · u_k = 0`; the brake of a locked leg instead carries the torque
//!   `τ_k = (g_k × f_k) · z = (z × g_k) · f_k`.
//!
//! So `f_k = λ_k h_k + ν_k n_k + μ_k u_k` with `μ_k = 0` for the released legs: the six unknowns
//! `x = (λ_1..λ_4, μ_i, μ_j)` are the coefficients of the line matrix's rows (`kinematics/lines.rs`:
//! `[h_k; (P_k − t) × h_k]`, then `[u_k; (P_k − t) × u_k]` for the locked legs), and the platform's
//! equilibrium under the applied wrench `w` (about the platform centre `t`) is
//!
//! `Mᵀ x = −w − Σ_k ν_k [n_k; (P_k − t) × n_k]`.
//!
//! `w` is the load's wrench plus the weights (gravity `g = 9.80665` m/s² along −z) of the platform at its
//! centre of mass `c` and of the payload `m` at its point `p`: `[m g_z; (R p) × m g_z]` with `g_z = (0, 0, −g)`.
//! The actuator force is the axial force in the slide, positive when the leg pushes the platform away from
//! `A_k`: `a_k = λ_k + m_rod g (h_k · z)` (the rod's own weight rides on the actuator too); the brake torque is
//! `τ_k = μ_k (z × g_k) · u_k`. With massless legs (the built-in robot) `ν_k = 0` and `a_k = λ_k`: the legs are
//! two-force members but for the locked legs' out-of-plane force.
//!
//! The system is solved by LU with the moment rows divided by the platform radius (so that its entries are
//! dimensionless); where a pivot vanishes relative to the largest one (below [`SINGULAR_PIVOT`]) the platform
//! is at a parallel singularity, no finite forces hold it, and the result is [`Statics::Singular`] — never a
//! NaN. Near a singularity the forces grow like `1/inv_cond`. Fixed-size and allocation-free: 1.1 µs a
//! pose and pair with the inverse position analysis and the line matrix (the kinematics benchmark's
//! `statics`), 0.62 µs for the solve alone with the legs at hand (`statics_given_legs`, what ValidPath adds
//! per substep); both on 2 loaded vCPUs (load 4.5–5.0, README "Benchmarks").
//!
//! Knows the model and the kinematics; nothing of paths, plans or files.

mod capacity;
mod load;
mod report;
mod uses;

pub use capacity::{PayloadRange, payload_range, payload_range_with};
pub use load::{GRAVITY, Load, LoadError, MAX_OFFSET, MAX_PAYLOAD, MAX_WRENCH};
pub use report::{ForcesReport, PairForces};
pub use uses::{LegPeaks, Limit, Rated, Uses};

use super::{LegState, LineMatrix, LockedPair, Lu6, Pose, leg_states, line_matrix};
use crate::model::{LEGS, Leg, RobotModel};
use nalgebra::{Matrix6, Vector3, Vector6};

/// Below this ratio of the smallest to the largest LU pivot of the scaled system the pose counts as singular:
/// the forces would be some 10¹² times the load, and double precision would leave them about four digits.
pub const SINGULAR_PIVOT: f64 = 1e-12;

/// What the legs and brakes carry at one pose with one pair locked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Forces {
    /// The locked pair.
    pub pair: LockedPair,
    /// Per leg, the actuator force, N, positive when it pushes the platform away from its base anchor.
    pub actuator: [f64; LEGS],
    /// The brake torques of the locked legs, N·m about the lock axis (+z), in the order of `pair.locked()`:
    /// the torque each brake exerts on its leg to hold it.
    pub brake: [f64; 2],
}

/// The statics at one pose: held by finite forces, or singular.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Statics {
    /// The pair holds the platform with these forces and torques.
    Held(Forces),
    /// The platform is at a parallel singularity: no finite forces hold it.
    Singular,
}

impl Statics {
    /// The forces, where the platform is held.
    pub fn forces(&self) -> Option<&Forces> {
        match self {
            Statics::Held(f) => Some(f),
            Statics::Singular => None,
        }
    }
}

/// The statics at `pose` with `pair` locked under `load` (the legs' planes from the pose, as
/// [`leg_states`] gives them).
///
/// ```
/// use rbrps::kinematics::{Load, LockedPair, statics};
/// use rbrps::model::RobotModel;
/// let model = RobotModel::builtin();
/// let s = statics(&model, &model.home, LockedPair::ALL[0], &Load::default());
/// let f = s.forces().expect("home is not singular");
/// // The four actuators push up what the platform weighs.
/// let weight = model.platform_mass.mass * rbrps::kinematics::GRAVITY;
/// assert!(f.actuator.iter().all(|a| *a > 0.0 && *a < weight));
/// ```
pub fn statics(model: &RobotModel, pose: &Pose, pair: LockedPair, load: &Load) -> Statics {
    let (legs, lm) = legs_and_lines(model, pose, pair);
    statics_with(model, pose, &legs, &lm, pair, load)
}

/// The legs at `pose` and the line matrix of `pair` there: what the `_with` forms take from a caller that
/// already has them.
fn legs_and_lines(model: &RobotModel, pose: &Pose, pair: LockedPair) -> ([LegState; LEGS], LineMatrix) {
    let legs = leg_states(model, pose);
    let lm = line_matrix(&legs, &pose.translation, pair, model.characteristic_length());
    (legs, lm)
}

/// [`statics`] with the legs and the line matrix the caller already has (ValidPath's, whose locked legs
/// keep their planes).
#[inline]
pub fn statics_with(
    model: &RobotModel,
    pose: &Pose,
    legs: &[LegState; LEGS],
    lm: &LineMatrix,
    pair: LockedPair,
    load: &Load,
) -> Statics {
    statics_signed(model, pose, legs, lm, pair, load).0
}

/// [`statics_with`], and the sign of the line matrix's determinant from the same factorisation (0 at a
/// singularity): ValidPath needs both at every step, and this saves it a second 6×6 LU. Away from a
/// singularity (the path check's margin floor keeps the condition number below 10²) the sign is that of
/// [`LineMatrix::determinant`]: the two factorisations differ by rounding only.
#[inline]
pub fn statics_signed(
    model: &RobotModel,
    pose: &Pose,
    legs: &[LegState; LEGS],
    lm: &LineMatrix,
    pair: LockedPair,
    load: &Load,
) -> (Statics, f64) {
    let Some(system) = System::new(lm) else { return (Statics::Singular, 0.0) };
    let (rhs, axial) = right_hand_side(model, pose, legs, load);
    let x = system.solve(rhs);
    // det(Mᵀ with its moment rows over the length) = det(M) / length³: the same sign.
    (Statics::Held(forces(model, legs, pair, &x, &axial)), system.lu.determinant().signum())
}

/// The scaled, factored system `Mᵀ x = b`.
struct System {
    lu: Lu6,
    length: f64,
}

impl System {
    /// `None` at a singularity (see [`SINGULAR_PIVOT`]).
    #[inline]
    fn new(lm: &LineMatrix) -> Option<Self> {
        let mut a: Matrix6<f64> = lm.matrix.transpose();
        for r in 3..6 {
            for c in 0..6 {
                a[(r, c)] /= lm.length;
            }
        }
        let lu = Lu6::new(a);
        let (lo, hi) = (0..6)
            .map(|k| lu.pivot(k).abs())
            .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
        (hi > 0.0 && lo / hi >= SINGULAR_PIVOT && lo.is_finite()).then_some(Self { lu, length: lm.length })
    }

    /// `x` for the unscaled right-hand side `b = [force; moment]`.
    #[inline]
    fn solve(&self, mut b: Vector6<f64>) -> Vector6<f64> {
        for r in 3..6 {
            b[r] /= self.length;
        }
        self.lu.solve(&b).unwrap_or_else(Vector6::zeros)
    }
}

/// Adds the line of a force `f` through `point` to a wrench about `centre`.
#[inline]
fn add_force(w: &mut Vector6<f64>, f: &Vector3<f64>, arm: &Vector3<f64>) {
    let m = arm.cross(f);
    for c in 0..3 {
        w[c] += f[c];
        w[c + 3] += m[c];
    }
}

/// The right-hand side `−w − Σ ν_k [n_k; …]`, and each leg's axial part of its rod's weight, N.
#[inline]
fn right_hand_side(
    model: &RobotModel,
    pose: &Pose,
    legs: &[LegState; LEGS],
    load: &Load,
) -> (Vector6<f64>, [f64; LEGS]) {
    let down = Vector3::new(0.0, 0.0, -GRAVITY);
    let t = pose.translation;
    let mut w = Vector6::new(
        load.wrench[0],
        load.wrench[1],
        load.wrench[2],
        load.wrench[3],
        load.wrench[4],
        load.wrench[5],
    );
    if load.mass != 0.0 {
        add_force(&mut w, &(load.mass * down), &(pose.rotation * Vector3::from(load.at)));
    }
    let mut axial = [0.0; LEGS];
    if load.gravity {
        let p = &model.platform_mass;
        if p.mass != 0.0 {
            add_force(&mut w, &(p.mass * down), &(pose.rotation * p.com));
        }
        for (k, (leg, s)) in model.legs.iter().zip(legs).enumerate() {
            if leg.masses.is_massless() {
                continue;
            }
            let (nu, n) = leg_weight(leg, s);
            add_force(&mut w, &(nu * n), &(s.point - t));
            axial[k] = leg.masses.rod.mass * GRAVITY * s.direction.z;
        }
    }
    (-w, axial)
}

/// `ν_k` and `n_k` of a leg with mass: the part of its force across the leg, in its plane, that holds the
/// leg's own weight about the swing axis.
#[inline]
fn leg_weight(leg: &Leg, s: &LegState) -> (f64, Vector3<f64>) {
    let (h, u) = (s.direction, s.swing_axis);
    let n = u.cross(&h);
    // The leg links' frame: x along the leg, y = −u, z = n.
    let world = |c: &Vector3<f64>| c.x * h - c.y * u + c.z * n;
    let down = Vector3::new(0.0, 0.0, -GRAVITY);
    let m = &leg.masses;
    let arm_cylinder = world(&m.cylinder.com);
    let arm_rod = (s.point - leg.base_anchor) + world(&m.rod.com);
    let moment = arm_cylinder.cross(&(m.cylinder.mass * down)) + arm_rod.cross(&(m.rod.mass * down));
    (moment.dot(&u) / s.length, n)
}

/// The actuator forces and brake torques from the solution `x`.
#[inline]
fn forces(
    model: &RobotModel,
    legs: &[LegState; LEGS],
    pair: LockedPair,
    x: &Vector6<f64>,
    axial: &[f64; LEGS],
) -> Forces {
    let actuator = std::array::from_fn(|k| x[k] + axial[k]);
    let brake = std::array::from_fn(|r| {
        let k = pair.locked()[r];
        let g = legs[k].point - model.legs[k].base_anchor;
        x[4 + r] * Vector3::z().cross(&g).dot(&legs[k].swing_axis)
    });
    Forces { pair, actuator, brake }
}
