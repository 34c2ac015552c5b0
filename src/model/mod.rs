//! The robot model: the geometry and limits of the 4-RbRPS robot, in the frames of SPEC §1.
//!
//! `RobotModel` is rbrps's own type. It knows nothing of URDF beyond the names of the joints it came
//! from and the file's text (kept, unread, so that recordings can draw the URDF's `<visual>` elements and
//! animate its joints); [`urdf`] is the conversion layer that builds it from a URDF file, and
//! [`RobotModel::builtin`] gives the robot in `urdf/4rbrps.urdf`, embedded in the binary.
//! The model imports nothing from the kinematics: loading a model also checks that its loop closes at the home
//! pose, which takes the inverse kinematics, so the loaders (`builtin`, `from_urdf_file`, `from_urdf_str`) are
//! defined in `kinematics::load`, above both.
//! Kinematics, maneuvers and the planner only ever see a `RobotModel`.
//!
//! Besides the geometry the model holds what the statics need (`kinematics::statics`): the platform's mass
//! and centre of mass, the masses of the legs' moving links, and the ratings of each leg's actuator and brake
//! ([`Ratings`], `None` where the URDF gives none).

mod diff;
mod error;
mod report;
mod stroke;
pub mod urdf;
mod xml;

pub use diff::{UrdfChange, urdf_changes};
pub use error::{ModelError, ModelErrorKind};
pub use report::{LegReport, ModelReport, PlatformReport};
pub use stroke::Stroke;

use crate::geometry::{Pose, wrap_angle};
use nalgebra::Vector3;
use sha2::{Digest, Sha256};
use std::path::PathBuf;
use std::sync::Arc;

/// The URDF of the default robot, as shipped in `urdf/4rbrps.urdf`.
pub const BUILTIN_URDF: &str = include_str!("../../urdf/4rbrps.urdf");
/// The name under which the built-in URDF appears in messages.
pub const BUILTIN_URDF_NAME: &str = "built-in urdf/4rbrps.urdf";

/// Number of legs.
pub const LEGS: usize = 4;

/// How the URDF joint positions of one leg map to the absolute angles and length of SPEC §1.
///
/// `phi = phi_offset + phi_sign · q_lock`, `theta = theta_offset + theta_sign · q_swing`,
/// `d = length_offset + q_slide`.
#[derive(Debug, Clone, PartialEq)]
pub struct LegJoints {
    /// Name of the brake joint (`legN_lock`, revolute about the base normal): its position gives `phi`.
    pub lock: String,
    /// Name of the swing joint (`legN_swing`, revolute): its position gives `theta`.
    pub swing: String,
    /// Name of the actuator joint (`legN_slide`, prismatic): its position gives the length `d`.
    pub slide: String,
    /// Name of the link at the spherical-joint centre `P_i`, the end of the leg's chain.
    pub tip_link: String,
    /// Name of the platform link at `b_i`, where the tip closes on the platform.
    pub anchor_link: String,
    /// `phi` at `q_lock = 0`, radians (the brake joint's origin yaw).
    pub phi_offset: f64,
    /// `+1` or `-1`: the sign of the brake joint's axis along the base normal.
    pub phi_sign: f64,
    /// `theta` at `q_swing = 0`, radians (minus the swing joint's origin pitch).
    pub theta_offset: f64,
    /// `+1` or `-1`: minus the sign of the swing joint's axis along `y`.
    pub theta_sign: f64,
    /// The leg length at `q_slide = 0`, metres (the actuator joint's origin `x`).
    pub length_offset: f64,
}

impl LegJoints {
    /// The URDF joint positions `(q_lock, q_swing, q_slide)` for the absolute `phi`, `theta`, `d`.
    pub fn positions(&self, phi: f64, theta: f64, d: f64) -> [f64; 3] {
        [
            wrap_angle(phi - self.phi_offset) * self.phi_sign,
            (theta - self.theta_offset) * self.theta_sign,
            d - self.length_offset,
        ]
    }
}

/// A body's mass and centre of mass (a URDF `<inertial>`), in the frame of the link it belongs to. A link
/// without `<inertial>` has mass 0.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Inertial {
    /// kg, finite and not negative.
    pub mass: f64,
    /// The centre of mass in the link's frame, metres.
    pub com: Vector3<f64>,
}

/// What a leg's actuator and brake are rated to carry (the URDF's `<limit effort>`): `None` where the URDF
/// gives no effort (or 0), and then that rating is not checked.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Ratings {
    /// The actuator's force rating, N, push or pull (the slide joint's effort).
    pub max_force: Option<f64>,
    /// The brake's holding torque, N·m, about the lock axis (the lock joint's effort).
    pub brake_torque: Option<f64>,
}

/// The masses of a leg's moving links, each in its link's frame. The link between the brake and the swing
/// joint turns about the vertical lock axis only, so its weight never loads the platform or the brake and is
/// not kept.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LegMasses {
    /// The swing joint's child (the actuator's cylinder): frame at `A_i`, x along the leg, y = −`u_i`.
    pub cylinder: Inertial,
    /// The slide joint's child (the rod, up to the spherical joint): frame at `P_i`, axes as the cylinder's.
    pub rod: Inertial,
}

impl LegMasses {
    /// True when both links weigh nothing (the built-in robot's legs).
    pub fn is_massless(&self) -> bool {
        self.cylinder.mass == 0.0 && self.rod.mass == 0.0
    }
}

/// One R_b-R-P-S leg.
#[derive(Debug, Clone, PartialEq)]
pub struct Leg {
    /// `leg1` … `leg4`.
    pub name: String,
    /// `A_i`: the centre of the lockable joint (and of the universal joint), world frame.
    pub base_anchor: Vector3<f64>,
    /// `b_i`: the spherical-joint centre in the platform frame.
    pub platform_anchor: Vector3<f64>,
    /// Unit axis of the lockable joint, world frame (the base normal).
    pub lock_axis: Vector3<f64>,
    /// The lengths the leg reaches, metres.
    pub stroke: Stroke,
    /// Absolute range of `phi_i`, radians, `phi_range[0] <= phi_range[1]` (the range may extend past ±π).
    pub phi_range: [f64; 2],
    /// Range of the swing angle `theta_i`, radians.
    pub theta_range: [f64; 2],
    /// Largest angle between the leg and the platform normal that the spherical joint allows, radians.
    pub sphere_cone: f64,
    /// Radius of the leg's collision capsule, metres.
    pub radius: f64,
    /// Actuator speed limit, m/s.
    pub speed: f64,
    /// What its actuator and brake are rated to carry.
    pub ratings: Ratings,
    /// The masses of its moving links.
    pub masses: LegMasses,
    /// Where the leg came from in the URDF.
    pub joints: LegJoints,
}

impl Leg {
    /// True when `phi` (any branch) lies in `phi_range`.
    pub fn phi_in_range(&self, phi: f64) -> bool {
        let span = self.phi_range[1] - self.phi_range[0];
        (phi - self.phi_range[0]).rem_euclid(std::f64::consts::TAU) <= span
    }
}

/// The URDF a model was read from: its text and the directory that relative mesh paths in its `<visual>`
/// elements are resolved against (`None` for text that came from no file, such as the built-in robot).
/// Only the recordings read it; cloning a model shares the text. Two sources are equal when their text is:
/// the directory only says where to find the mesh files, so the built-in robot equals its file's.
#[derive(Clone)]
pub struct UrdfSource {
    /// The URDF's full text.
    pub text: Arc<str>,
    /// The directory of the URDF file, if it came from one.
    pub dir: Option<PathBuf>,
}

impl PartialEq for UrdfSource {
    fn eq(&self, other: &Self) -> bool {
        self.text == other.text
    }
}

impl std::fmt::Debug for UrdfSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("UrdfSource").field("bytes", &self.text.len()).field("dir", &self.dir).finish()
    }
}

/// The robot: four legs, the home pose and the discs.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotModel {
    /// The URDF robot name.
    pub name: String,
    /// The legs in the order the `<rbrps>` element lists them; index `k` is leg `k + 1` wherever legs are
    /// numbered from 1.
    pub legs: [Leg; LEGS],
    /// Home pose: every leg near mid-stroke.
    pub home: Pose,
    /// Radius of the base disc, metres.
    pub base_radius: f64,
    /// Radius of the platform disc, metres.
    pub platform_radius: f64,
    /// The platform's mass and centre of mass in the platform frame (its link's `<inertial>` and those of
    /// the links fixed to it).
    pub platform_mass: Inertial,
    /// Name of the platform link and of the joint that places it at home (for recordings).
    pub platform_link: String,
    /// Name of the base link, the URDF's root (for recordings).
    pub base_link: String,
    /// The floating joint that places the platform on the base (its origin is `home`).
    pub platform_joint: String,
    /// The URDF this model came from (for recordings).
    pub urdf: UrdfSource,
}

impl RobotModel {
    /// A length scale of the robot (the platform radius), used to weigh rotations against translations.
    pub fn characteristic_length(&self) -> f64 {
        self.platform_radius
    }

    /// The shortest time, seconds, for the four legs to move linearly and together from `from` to `to`
    /// without any leg exceeding its actuator speed (the slowest leg sets it). Plans, the executor and the
    /// recordings all time a drive with this.
    pub fn drive_duration(&self, from: &[f64; LEGS], to: &[f64; LEGS]) -> f64 {
        (0..LEGS).map(|k| (to[k] - from[k]).abs() / self.legs[k].speed).fold(0.0, f64::max)
    }

    /// True when some leg has a rating: the statics are then checked against the ratings.
    pub fn is_rated(&self) -> bool {
        self.legs.iter().any(|l| l.ratings.max_force.is_some() || l.ratings.brake_torque.is_some())
    }

    /// A fingerprint of everything the kinematics and the statics depend on (not of the file's text):
    /// roadmaps record it so that one built for another robot is refused. It covers the masses and the
    /// ratings, since a roadmap stores what its maneuvers ask of the actuators and brakes.
    pub fn hash(&self) -> String {
        let mut h = Sha256::new();
        let mut put = |v: f64| h.update(v.to_le_bytes());
        // An absent rating hashes as NaN, which no rating can be.
        let rated = |r: Option<f64>| r.unwrap_or(f64::NAN);
        let inertial = |m: &Inertial| [m.mass, m.com.x, m.com.y, m.com.z];
        for leg in &self.legs {
            let r = [rated(leg.ratings.max_force), rated(leg.ratings.brake_torque)];
            let masses = [inertial(&leg.masses.cylinder), inertial(&leg.masses.rod)];
            r.iter().chain(masses.iter().flatten()).for_each(|v| put(*v));
        }
        inertial(&self.platform_mass).iter().for_each(|v| put(*v));
        for leg in &self.legs {
            leg.base_anchor.iter().chain(leg.platform_anchor.iter()).for_each(|v| put(*v));
            leg.lock_axis.iter().for_each(|v| put(*v));
            for v in leg.stroke.to_array().iter().chain(&leg.phi_range).chain(&leg.theta_range) {
                put(*v);
            }
            put(leg.sphere_cone);
            put(leg.radius);
            put(leg.speed);
        }
        self.home.to_array().iter().for_each(|v| put(*v));
        let digest = h.finalize();
        digest.iter().map(|b| format!("{b:02x}")).collect()
    }
}
