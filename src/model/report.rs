//! The robot as reported: plain data that serialises to the JSON of `rbrps model --json` and to the dict of
//! the Python package's `Robot.model()`, one shape for every front end.

use super::RobotModel;
use crate::text::list;
use serde::Serialize;
use std::fmt;

/// One leg as reported.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LegReport {
    /// `leg1` … `leg4`.
    pub name: String,
    /// `A_i`, world frame, metres.
    pub base_anchor: [f64; 3],
    /// `b_i`, platform frame, metres.
    pub platform_anchor: [f64; 3],
    /// The lockable joint's unit axis, world frame.
    pub lock_axis: [f64; 3],
    /// Length range `[min, max]`, metres.
    pub stroke: [f64; 2],
    /// Absolute range of `phi`, radians.
    pub phi_range: [f64; 2],
    /// Range of `theta`, radians.
    pub theta_range: [f64; 2],
    /// The spherical joint's largest angle to the platform normal, radians.
    pub sphere_cone: f64,
    /// Collision capsule radius, metres.
    pub radius: f64,
    /// Actuator speed limit, m/s.
    pub speed: f64,
    /// N, the actuator's force rating (`null`: unrated).
    pub max_force: Option<f64>,
    /// N·m, the brake's holding torque (`null`: unrated).
    pub brake_torque: Option<f64>,
}

/// The platform's mass as reported.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlatformReport {
    /// kg.
    pub mass: f64,
    /// The centre of mass, platform frame, metres.
    pub com: [f64; 3],
}

/// `rbrps model --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelReport {
    /// The URDF robot name.
    pub name: String,
    /// The four legs, in order.
    pub legs: Vec<LegReport>,
    /// The home pose.
    pub home: [f64; 6],
    /// Radius of the base disc, metres.
    pub base_radius: f64,
    /// Radius of the platform disc, metres.
    pub platform_radius: f64,
    /// The platform's mass and centre of mass.
    pub platform: PlatformReport,
    /// [`RobotModel::hash`].
    pub hash: String,
}

impl RobotModel {
    /// The model as `rbrps model --json` reports it.
    pub fn report(&self) -> ModelReport {
        ModelReport {
            name: self.name.clone(),
            legs: self
                .legs
                .iter()
                .map(|l| LegReport {
                    name: l.name.clone(),
                    base_anchor: l.base_anchor.into(),
                    platform_anchor: l.platform_anchor.into(),
                    lock_axis: l.lock_axis.into(),
                    stroke: l.stroke.to_array(),
                    phi_range: l.phi_range,
                    theta_range: l.theta_range,
                    sphere_cone: l.sphere_cone,
                    radius: l.radius,
                    speed: l.speed,
                    max_force: l.ratings.max_force,
                    brake_torque: l.ratings.brake_torque,
                })
                .collect(),
            home: self.home.to_array(),
            base_radius: self.base_radius,
            platform_radius: self.platform_radius,
            platform: PlatformReport { mass: self.platform_mass.mass, com: self.platform_mass.com.into() },
            hash: self.hash(),
        }
    }
}

impl fmt::Display for ModelReport {
    /// The text of `rbrps model`: the radii, home, the platform's mass, then one row per leg.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let m = self;
        writeln!(
            f,
            "robot {}: base radius {:.3} m, platform radius {:.3} m",
            m.name, m.base_radius, m.platform_radius
        )?;
        writeln!(f, "home pose: {}", list(&m.home, 4))?;
        writeln!(
            f,
            "platform mass {:.4} kg, centre of mass {} m (platform frame)",
            m.platform.mass,
            list(&m.platform.com, 4)
        )?;
        writeln!(
            f,
            "{:<6} {:>26} {:>26} {:>17} {:>17} {:>17} {:>6} {:>6} {:>6} {:>7} {:>7}",
            "leg",
            "base anchor A (m)",
            "platform anchor b (m)",
            "stroke (m)",
            "phi (rad)",
            "theta (rad)",
            "cone",
            "radius",
            "speed",
            "force N",
            "brake Nm"
        )?;
        let rating = |r: Option<f64>| r.map_or("-".to_string(), |r| format!("{r}"));
        for l in &m.legs {
            writeln!(
                f,
                "{:<6} {:>26} {:>26} {:>17} {:>17} {:>17} {:>6.3} {:>6.3} {:>6.3} {:>7} {:>7}",
                l.name,
                list(&l.base_anchor, 4),
                list(&l.platform_anchor, 4),
                list(&l.stroke, 4),
                list(&l.phi_range, 3),
                list(&l.theta_range, 3),
                l.sphere_cone,
                l.radius,
                l.speed,
                rating(l.max_force),
                rating(l.brake_torque)
            )?;
        }
        Ok(())
    }
}
