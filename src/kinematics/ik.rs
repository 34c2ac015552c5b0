//! Inverse position analysis (paper §II-A): pose → leg lengths `d_i`, leg-plane angles `phi_i`, swing
//! angles `theta_i`, tip points `P_i`, and the joint-limit and collision violations of that pose.

use super::collision::legs_collide;
use super::{Pose, wrap_angle};
use crate::model::{LEGS, Leg, RobotModel, Stroke};
use nalgebra::Vector3;
use std::fmt;

/// One leg at one pose (SPEC §1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegState {
    /// `P_i = t + R·b_i`, the spherical-joint centre, world frame.
    pub point: Vector3<f64>,
    /// `d_i = |P_i − A_i|`.
    pub length: f64,
    /// `phi_i`: angle from the world x axis to `e_i`.
    pub phi: f64,
    /// `theta_i = atan2(g.z, g·e)`.
    pub theta: f64,
    /// `h_i = (P_i − A_i)/d_i`.
    pub direction: Vector3<f64>,
    /// `u_i = e_i × z`, the swing axis.
    pub swing_axis: Vector3<f64>,
}

/// The state of leg `leg` with its tip at `point`. With `plane_phi = Some(phi)` the leg plane is taken as
/// given (a locked leg: theta may then pass π/2); otherwise `phi = atan2(g.y, g.x)`.
#[inline]
pub fn leg_state(leg: &Leg, point: Vector3<f64>, plane_phi: Option<f64>) -> LegState {
    let g = point - leg.base_anchor;
    let length = g.norm();
    let phi = plane_phi.unwrap_or_else(|| g.y.atan2(g.x));
    let e = Vector3::new(phi.cos(), phi.sin(), 0.0);
    let theta = g.z.atan2(g.dot(&e));
    LegState { point, length, phi, theta, direction: g / length, swing_axis: e.cross(&Vector3::z()) }
}

/// The four leg lengths `d_i = |P_i − A_i|` at `pose` (the actuator setpoints), and nothing else: the batch
/// kernel (no angles, no limit check; [`inverse_position`] has those).
#[inline]
pub fn leg_lengths(model: &RobotModel, pose: &Pose) -> [f64; LEGS] {
    std::array::from_fn(|k| {
        (pose.transform(&model.legs[k].platform_anchor) - model.legs[k].base_anchor).norm()
    })
}

/// The four legs at `pose`, phi from the geometry.
#[inline]
pub fn leg_states(model: &RobotModel, pose: &Pose) -> [LegState; LEGS] {
    std::array::from_fn(|k| leg_state(&model.legs[k], pose.transform(&model.legs[k].platform_anchor), None))
}

/// A joint limit or collision that a pose violates. Legs are 0-based inside, 1-based when displayed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Violation {
    /// A leg's length is outside its stroke.
    Stroke {
        /// The leg, 0-based.
        leg: usize,
        /// Its length, metres.
        length: f64,
        /// The stroke's shortest length, metres.
        min: f64,
        /// The stroke's longest length, metres.
        max: f64,
    },
    /// A leg's plane angle `phi` (its first revolute joint, the one the brake locks) is outside its range.
    Phi {
        /// The leg, 0-based.
        leg: usize,
        /// Its `phi`, radians.
        phi: f64,
        /// The joint range's lower end, radians.
        min: f64,
        /// The joint range's upper end, radians.
        max: f64,
    },
    /// A leg's elevation `theta` in its plane (the second revolute joint) is outside its range.
    Theta {
        /// The leg, 0-based.
        leg: usize,
        /// Its `theta`, radians.
        theta: f64,
        /// The joint range's lower end, radians.
        min: f64,
        /// The joint range's upper end, radians.
        max: f64,
    },
    /// A spherical joint is tilted beyond its cone (measured from the platform normal).
    SphereCone {
        /// The leg, 0-based.
        leg: usize,
        /// The leg axis's angle from the platform normal, radians.
        angle: f64,
        /// The cone's half-angle, radians.
        max: f64,
    },
    /// Two legs' collision cylinders overlap.
    Collision {
        /// The two legs, 0-based, the lower first.
        legs: (usize, usize),
        /// The distance between their axes, metres (less than the sum of their radii).
        distance: f64,
    },
    /// The tip sits on the anchor or straight above it: the leg plane is undefined.
    Degenerate {
        /// The leg, 0-based.
        leg: usize,
    },
}

impl Violation {
    /// The class of the check, for statistics: `stroke`, `phi`, `theta`, `sphere_cone`, `collision`.
    pub fn kind(&self) -> &'static str {
        match self {
            Violation::Stroke { .. } => "stroke",
            Violation::Phi { .. } => "phi",
            Violation::Theta { .. } => "theta",
            Violation::SphereCone { .. } => "sphere_cone",
            Violation::Collision { .. } => "collision",
            Violation::Degenerate { .. } => "degenerate",
        }
    }

    /// Whether this is a collision between legs (not a joint limit).
    pub fn is_collision(&self) -> bool {
        matches!(self, Violation::Collision { .. })
    }
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Violation::Stroke { leg, length, min, max } => {
                write!(f, "leg{}: length {length:.4} m outside the stroke [{min:.4}, {max:.4}] m", leg + 1)
            }
            Violation::Phi { leg, phi, min, max } => {
                write!(f, "leg{}: phi {phi:.4} rad outside [{min:.4}, {max:.4}] rad", leg + 1)
            }
            Violation::Theta { leg, theta, min, max } => {
                write!(f, "leg{}: theta {theta:.4} rad outside [{min:.4}, {max:.4}] rad", leg + 1)
            }
            Violation::SphereCone { leg, angle, max } => write!(
                f,
                "leg{}: spherical joint at {angle:.4} rad from the platform normal, beyond its cone {max:.4} rad",
                leg + 1
            ),
            Violation::Collision { legs: (a, b), distance } => write!(
                f,
                "leg{} and leg{} collide (axes {distance:.4} m apart, closer than their radii)",
                a + 1,
                b + 1
            ),
            Violation::Degenerate { leg } => {
                write!(
                    f,
                    "leg{}: the tip is on the vertical through its anchor (leg plane undefined)",
                    leg + 1
                )
            }
        }
    }
}

/// Result of the inverse position analysis.
#[derive(Debug, Clone, PartialEq)]
pub struct InversePosition {
    /// Every leg's state at the pose (length, `phi`, `theta`, tip), in leg order.
    pub legs: [LegState; LEGS],
    /// Every violation, in leg order, then collisions.
    pub violations: Vec<Violation>,
}

impl InversePosition {
    /// Whether the pose violates nothing: every joint within its range, no collision.
    pub fn within_limits(&self) -> bool {
        self.violations.is_empty()
    }
    /// The four leg lengths, metres: the actuator setpoints for the pose.
    pub fn lengths(&self) -> [f64; LEGS] {
        self.legs.map(|l| l.length)
    }
    /// The four legs' plane angles `phi`, radians.
    pub fn phi(&self) -> [f64; LEGS] {
        self.legs.map(|l| l.phi)
    }
}

/// Inverse position analysis with every violation listed.
///
/// ```
/// use rbrps::kinematics::{Pose, inverse_position};
/// use rbrps::model::RobotModel;
/// let model = RobotModel::builtin();
/// let ik = inverse_position(&model, &Pose::from_array([0.01, 0.0, 0.30, 0.0, 0.02, 0.0]));
/// assert!(ik.violations.is_empty());
/// assert!(ik.lengths().iter().all(|d| model.legs[0].stroke.contains(*d)));
/// // Far above the workspace: out of stroke, and said so.
/// let far = inverse_position(&model, &Pose::from_array([0.0, 0.0, 0.45, 0.0, 0.0, 0.0]));
/// assert!(!far.violations.is_empty());
/// ```
pub fn inverse_position(model: &RobotModel, pose: &Pose) -> InversePosition {
    let legs = leg_states(model, pose);
    let mut violations = Vec::new();
    for_each_violation(model, pose, &legs, |v| {
        violations.push(v);
        false
    });
    InversePosition { legs, violations }
}

/// The first violation of `legs` at `pose`, without allocating (the checks along maneuvers use it).
pub fn first_violation(model: &RobotModel, pose: &Pose, legs: &[LegState; LEGS]) -> Option<Violation> {
    let mut first = None;
    for_each_violation(model, pose, legs, |v| {
        first = Some(v);
        true
    });
    first
}

/// Calls `f` on every violation until it returns true.
fn for_each_violation(
    model: &RobotModel,
    pose: &Pose,
    legs: &[LegState; LEGS],
    mut f: impl FnMut(Violation) -> bool,
) {
    let normal = pose.normal();
    for (k, (leg, s)) in model.legs.iter().zip(legs).enumerate() {
        if let Some(v) = leg_violation(k, leg, s, &normal)
            && f(v)
        {
            return;
        }
    }
    for a in 0..LEGS {
        for b in a + 1..LEGS {
            if let Some(distance) = legs_collide(model, legs, a, b)
                && f(Violation::Collision { legs: (a, b), distance })
            {
                return;
            }
        }
    }
}

fn leg_violation(k: usize, leg: &Leg, s: &LegState, normal: &Vector3<f64>) -> Option<Violation> {
    let g = s.point - leg.base_anchor;
    if !(s.length.is_finite()) || g.xy().norm() < 1e-12 {
        return Some(Violation::Degenerate { leg: k });
    }
    if !leg.stroke.contains(s.length) {
        let Stroke { min, max } = leg.stroke;
        return Some(Violation::Stroke { leg: k, length: s.length, min, max });
    }
    if !leg.phi_in_range(s.phi) {
        let [min, max] = leg.phi_range;
        let centre = 0.5 * (min + max);
        let phi = centre + wrap_angle(s.phi - centre);
        return Some(Violation::Phi { leg: k, phi, min, max });
    }
    let [min, max] = leg.theta_range;
    if !(min..=max).contains(&s.theta) {
        return Some(Violation::Theta { leg: k, theta: s.theta, min, max });
    }
    let angle = s.direction.dot(normal).clamp(-1.0, 1.0).acos();
    if angle > leg.sphere_cone {
        return Some(Violation::SphereCone { leg: k, angle, max: leg.sphere_cone });
    }
    None
}
