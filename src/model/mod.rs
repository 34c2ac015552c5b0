//! The robot model: the geometry and limits of the 4-RbRPS robot, in the frames of SPEC §1.
//!
//! `RobotModel` is rbrps's own type. It knows nothing of URDF beyond the names of the joints it came
//! from (kept so that recordings can animate the URDF); [`urdf`] is the conversion layer that builds it from a
//! URDF file, and [`RobotModel::builtin`] gives the robot in `urdf/4rbrps.urdf`, embedded in the binary.
//! Kinematics, maneuvers and the planner only ever see a `RobotModel`.

mod error;
pub mod urdf;
mod xml;

pub use error::{ModelError, ModelErrorKind};

use crate::kinematics::Pose;
use nalgebra::Vector3;
use sha2::{Digest, Sha256};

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
    pub lock: String,
    pub swing: String,
    pub slide: String,
    pub tip_link: String,
    pub anchor_link: String,
    pub phi_offset: f64,
    pub phi_sign: f64,
    pub theta_offset: f64,
    pub theta_sign: f64,
    pub length_offset: f64,
}

impl LegJoints {
    /// The URDF joint positions `(q_lock, q_swing, q_slide)` for the absolute `phi`, `theta`, `d`.
    pub fn positions(&self, phi: f64, theta: f64, d: f64) -> [f64; 3] {
        [
            crate::kinematics::wrap_angle(phi - self.phi_offset) * self.phi_sign,
            (theta - self.theta_offset) * self.theta_sign,
            d - self.length_offset,
        ]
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
    /// Leg length range `[min, max]`, metres.
    pub stroke: [f64; 2],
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

/// The robot: four legs, the home pose and the discs.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotModel {
    /// The URDF robot name.
    pub name: String,
    pub legs: [Leg; LEGS],
    /// Home pose: every leg near mid-stroke.
    pub home: Pose,
    /// Radius of the base disc, metres.
    pub base_radius: f64,
    /// Radius of the platform disc, metres.
    pub platform_radius: f64,
    /// Name of the platform link and of the joint that places it at home (for recordings).
    pub platform_link: String,
    pub base_link: String,
}

impl RobotModel {
    /// The default robot, `urdf/4rbrps.urdf` as embedded in the binary.
    pub fn builtin() -> Self {
        Self::from_urdf_str(BUILTIN_URDF, BUILTIN_URDF_NAME)
            .expect("the built-in URDF is checked by the test suite")
    }

    /// Loads a model from a URDF file.
    pub fn from_urdf_file(path: impl AsRef<std::path::Path>) -> Result<Self, ModelError> {
        let path = path.as_ref();
        let name = path.display().to_string();
        let text = crate::fsutil::read_text(path, crate::fsutil::FileKind::Urdf)
            .map_err(|e| ModelError { source_name: name.clone(), kind: ModelErrorKind::Io(e.to_string()) })?;
        Self::from_urdf_str(&text, &name)
    }

    /// The model in the URDF file `path`, or the built-in one when there is none (what `--urdf` does).
    pub fn from_urdf_file_or_builtin(path: Option<impl AsRef<std::path::Path>>) -> Result<Self, ModelError> {
        path.map_or_else(|| Ok(Self::builtin()), Self::from_urdf_file)
    }

    /// Loads a model from URDF text; `source_name` names it in errors.
    pub fn from_urdf_str(text: &str, source_name: &str) -> Result<Self, ModelError> {
        urdf::model_from_urdf(text).map_err(|kind| ModelError { source_name: source_name.to_string(), kind })
    }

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

    /// A fingerprint of everything the kinematics depends on (not of the file's text): roadmaps record it
    /// so that one built for another robot is refused.
    pub fn hash(&self) -> String {
        let mut h = Sha256::new();
        let mut put = |v: f64| h.update(v.to_le_bytes());
        for leg in &self.legs {
            leg.base_anchor.iter().chain(leg.platform_anchor.iter()).for_each(|v| put(*v));
            leg.lock_axis.iter().for_each(|v| put(*v));
            for v in leg.stroke.iter().chain(&leg.phi_range).chain(&leg.theta_range) {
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
