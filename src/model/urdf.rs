//! URDF → [`RobotModel`], the conversion layer (as openrr's `k` does it): the model type is rbrps's own,
//! the URDF is only where it comes from.
//!
//! URDF cannot close loops, so each leg is an open chain `legN_lock → legN_swing → legN_slide → legN_tip`
//! from the base, and the `<rbrps>` element of the file says what URDF cannot: which joints the brakes
//! lock, which tip closes on which platform anchor, the spherical joint's cone limit, and which floating
//! joint holds the home pose. Other URDF tools ignore that element. The conventions checked here are
//! listed in the README ("URDF conventions"); every deviation is a [`ModelErrorKind`] naming the joint.

use super::{
    Inertial, LEGS, Leg, LegJoints, LegMasses, ModelErrorKind, Ratings, RobotModel, Stroke, UrdfSource,
};
use crate::geometry::Pose;
use nalgebra::{Rotation3, Vector3};
use urdf_rs::{Geometry, Joint, JointType, Robot};

/// Tolerance for "this must be zero" in the conventions (URDF files carry 6–9 digits).
const EPS: f64 = 1e-9;

/// What the `<rbrps>` element says about one leg.
#[derive(Debug, Clone, PartialEq)]
pub struct LegExtension {
    /// The leg's name in messages (`leg1` …).
    pub name: String,
    /// Name of its brake joint (revolute, child of the base link).
    pub lock: String,
    /// Name of its swing joint (revolute, child of the brake joint's link).
    pub swing: String,
    /// Name of its actuator joint (prismatic, along the leg).
    pub slide: String,
    /// Name of the link at its spherical-joint centre, the actuator's child.
    pub tip: String,
    /// Name of the platform link where the tip closes the loop.
    pub anchor: String,
    /// Largest angle between the leg and the platform normal at the spherical joint, radians, in (0, π).
    pub sphere_cone: f64,
}

/// The `<rbrps>` element: the closed-loop information URDF cannot hold.
#[derive(Debug, Clone, PartialEq)]
pub struct Extension {
    /// Name of the platform link.
    pub platform: String,
    /// Name of the floating joint from the base to the platform whose origin is the home pose.
    pub home: String,
    /// The four `<leg>` children, in file order.
    pub legs: Vec<LegExtension>,
}

/// Parses the URDF text and its `<rbrps>` element, then converts; `dir` is where the file lies (relative
/// mesh paths are resolved against it by the recordings). Does not check that the loop closes at home: the
/// loaders do ([`RobotModel::from_urdf_str`], `kinematics::check_home_closes`).
pub fn model_from_urdf(text: &str, dir: Option<std::path::PathBuf>) -> Result<RobotModel, ModelErrorKind> {
    super::xml::check_shape(text).map_err(ModelErrorKind::Urdf)?;
    let robot =
        urdf_rs::read_from_string(text).map_err(|e| ModelErrorKind::Urdf(one_line(&e.to_string())))?;
    let ext = Extension::parse(text)?;
    let source = UrdfSource { text: text.into(), dir };
    RobotModel::try_from((&robot, &ext, source))
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

impl Extension {
    /// Reads the `<rbrps version="1" platform=… home=…>` element and its four `<leg …/>` children.
    pub fn parse(text: &str) -> Result<Self, ModelErrorKind> {
        let ext_err = |m: String| ModelErrorKind::Extension(m);
        let options = roxmltree::ParsingOptions {
            nodes_limit: 4 * super::xml::MAX_ELEMENTS as u32,
            ..Default::default()
        };
        let doc = roxmltree::Document::parse_with_options(text, options)
            .map_err(|e| ModelErrorKind::Urdf(e.to_string()))?;
        let root = doc.root_element();
        if !root.has_tag_name("robot") {
            let found = root.tag_name().name();
            return Err(ModelErrorKind::Urdf(format!("the root element is <{found}>, not <robot>")));
        }
        let mut found = root.children().filter(|n| n.has_tag_name("rbrps"));
        let node = found.next().ok_or_else(|| {
            ext_err(
                "no <rbrps> element: rbrps needs it to know the lockable joints, the loop closures and the \
                     cone limits (see the README, 'URDF conventions')"
                    .into(),
            )
        })?;
        if found.next().is_some() {
            return Err(ext_err("there are two <rbrps> elements; keep one".into()));
        }
        match node.attribute("version") {
            Some("1") => {}
            Some(v) => {
                return Err(ext_err(format!(
                    "version '{v}' is not supported (this program reads version 1)"
                )));
            }
            None => return Err(ext_err("the version attribute is missing (version=\"1\")".into())),
        }
        let attr = |n: roxmltree::Node, a: &str| -> Result<String, ModelErrorKind> {
            n.attribute(a)
                .map(str::to_string)
                .ok_or_else(|| ext_err(format!("<{}> lacks the attribute '{a}'", n.tag_name().name())))
        };
        let mut legs = Vec::new();
        for leg in node.children().filter(|n| n.has_tag_name("leg")) {
            let name = attr(leg, "name")?;
            let cone_text = attr(leg, "sphere_cone")?;
            let sphere_cone: f64 = cone_text
                .trim()
                .parse()
                .map_err(|_| ext_err(format!("leg '{name}': sphere_cone '{cone_text}' is not a number")))?;
            if !(sphere_cone.is_finite() && sphere_cone > 0.0 && sphere_cone < std::f64::consts::PI) {
                return Err(ext_err(format!(
                    "leg '{name}': sphere_cone {sphere_cone} must be an angle in (0, π) radians"
                )));
            }
            legs.push(LegExtension {
                lock: attr(leg, "lock")?,
                swing: attr(leg, "swing")?,
                slide: attr(leg, "slide")?,
                tip: attr(leg, "tip")?,
                anchor: attr(leg, "anchor")?,
                sphere_cone,
                name,
            });
        }
        if legs.len() != LEGS {
            return Err(ext_err(format!("it lists {} <leg> elements; a 4-RbRPS robot has 4", legs.len())));
        }
        Ok(Self { platform: attr(node, "platform")?, home: attr(node, "home")?, legs })
    }
}

impl TryFrom<(&Robot, &Extension, UrdfSource)> for RobotModel {
    type Error = ModelErrorKind;

    fn try_from((robot, ext, urdf): (&Robot, &Extension, UrdfSource)) -> Result<Self, Self::Error> {
        let base = root_link(robot)?;
        check_inertials(robot)?;
        let home_joint = find_joint(robot, &ext.home, "the home pose of the platform")?;
        find_link(robot, &ext.platform, "the platform")?;
        expect_parent_child(home_joint, &base, &ext.platform)?;
        let home = pose_of(home_joint)?;
        let mut legs = Vec::with_capacity(LEGS);
        for leg_ext in &ext.legs {
            legs.push(leg_from_urdf(robot, &base, &ext.platform, leg_ext)?);
        }
        let legs: [Leg; LEGS] = legs.try_into().expect("four legs were checked by the extension parser");
        let base_radius = disc_radius(robot, &base)
            .unwrap_or_else(|| legs.iter().map(|l| l.base_anchor.xy().norm()).fold(0.0, f64::max));
        let platform_radius = disc_radius(robot, &ext.platform)
            .unwrap_or_else(|| legs.iter().map(|l| l.platform_anchor.xy().norm()).fold(0.0, f64::max));
        Ok(RobotModel {
            name: robot.name.clone(),
            legs,
            home,
            base_radius,
            platform_radius,
            platform_mass: fixed_mass(robot, &ext.platform),
            platform_link: ext.platform.clone(),
            base_link: base,
            platform_joint: ext.home.clone(),
            urdf,
        })
    }
}

/// The one link that is no joint's child.
fn root_link(robot: &Robot) -> Result<String, ModelErrorKind> {
    let roots: Vec<_> = robot
        .links
        .iter()
        .filter(|l| robot.joints.iter().all(|j| j.child.link != l.name))
        .map(|l| l.name.clone())
        .collect();
    match roots.as_slice() {
        [one] => Ok(one.clone()),
        [] => Err(ModelErrorKind::Urdf("no root link (every link is some joint's child)".into())),
        many => Err(ModelErrorKind::Urdf(format!("more than one root link: {}", many.join(", ")))),
    }
}

fn find_joint<'a>(robot: &'a Robot, name: &str, needed_for: &str) -> Result<&'a Joint, ModelErrorKind> {
    robot.joints.iter().find(|j| j.name == name).ok_or_else(|| ModelErrorKind::MissingJoint {
        joint: name.to_string(),
        needed_for: needed_for.to_string(),
    })
}

fn find_link<'a>(
    robot: &'a Robot,
    name: &str,
    needed_for: &str,
) -> Result<&'a urdf_rs::Link, ModelErrorKind> {
    robot.links.iter().find(|l| l.name == name).ok_or_else(|| ModelErrorKind::MissingLink {
        link: name.to_string(),
        needed_for: needed_for.to_string(),
    })
}

fn expect_parent_child(j: &Joint, parent: &str, child: &str) -> Result<(), ModelErrorKind> {
    if j.parent.link != parent || j.child.link != child {
        return Err(ModelErrorKind::Convention {
            joint: j.name.clone(),
            problem: format!(
                "connects '{}' → '{}', expected '{parent}' → '{child}'",
                j.parent.link, j.child.link
            ),
        });
    }
    Ok(())
}

fn expect_type(j: &Joint, expected: JointType) -> Result<(), ModelErrorKind> {
    if j.joint_type != expected {
        return Err(ModelErrorKind::JointType {
            joint: j.name.clone(),
            expected: format!("{expected:?}").to_lowercase(),
            found: format!("{:?}", j.joint_type).to_lowercase(),
        });
    }
    Ok(())
}

fn finite(joint: &Joint, what: &str, values: &[f64]) -> Result<(), ModelErrorKind> {
    match values.iter().find(|v| !v.is_finite()) {
        Some(v) => {
            Err(ModelErrorKind::NotANumber { joint: joint.name.clone(), what: what.into(), value: *v })
        }
        None => Ok(()),
    }
}

/// The joint's origin, checked finite.
fn origin(j: &Joint) -> Result<([f64; 3], [f64; 3]), ModelErrorKind> {
    finite(j, "origin xyz", &j.origin.xyz.0)?;
    finite(j, "origin rpy", &j.origin.rpy.0)?;
    Ok((j.origin.xyz.0, j.origin.rpy.0))
}

fn pose_of(j: &Joint) -> Result<Pose, ModelErrorKind> {
    let (xyz, rpy) = origin(j)?;
    Ok(Pose::from_array([xyz[0], xyz[1], xyz[2], rpy[0], rpy[1], rpy[2]]))
}

/// The joint's axis, normalised; it must point along `±expected` (a unit coordinate axis).
fn axis_along(j: &Joint, expected: Vector3<f64>, problem: &str) -> Result<f64, ModelErrorKind> {
    let a = j.axis.xyz.0;
    finite(j, "axis", &a)?;
    let v = Vector3::from(a);
    let bad = |p: &str| ModelErrorKind::BadAxis {
        joint: j.name.clone(),
        x: a[0],
        y: a[1],
        z: a[2],
        problem: p.into(),
    };
    let n = v.norm();
    if n < 1e-12 {
        return Err(bad("has zero length"));
    }
    let c = v.dot(&expected) / n;
    if (c.abs() - 1.0).abs() > EPS {
        return Err(bad(problem));
    }
    Ok(c.signum())
}

fn limits(j: &Joint) -> Result<[f64; 2], ModelErrorKind> {
    let l = &j.limit;
    finite(j, "limit lower/upper", &[l.lower, l.upper])?;
    if l.lower >= l.upper {
        return Err(ModelErrorKind::BadLimits { joint: j.name.clone(), lower: l.lower, upper: l.upper });
    }
    Ok([l.lower, l.upper])
}

fn must_be_zero(j: &Joint, values: &[f64], problem: &str) -> Result<(), ModelErrorKind> {
    if values.iter().any(|v| v.abs() > EPS) {
        return Err(ModelErrorKind::Convention { joint: j.name.clone(), problem: problem.into() });
    }
    Ok(())
}

fn sorted(a: f64, b: f64) -> [f64; 2] {
    [a.min(b), a.max(b)]
}

/// One leg, joint by joint: the brake joint gives `A_i` and phi, the swing joint theta, the actuator the
/// stroke and speed, the fixed anchor joint `b_i`, the links' collision cylinders the leg's radius.
fn leg_from_urdf(
    robot: &Robot,
    base: &str,
    platform: &str,
    ext: &LegExtension,
) -> Result<Leg, ModelErrorKind> {
    let lock = find_joint(robot, &ext.lock, &format!("the brake joint of {}", ext.name))?;
    let swing = find_joint(robot, &ext.swing, &format!("the swing joint of {}", ext.name))?;
    let slide = find_joint(robot, &ext.slide, &format!("the actuator of {}", ext.name))?;
    find_link(robot, &ext.tip, &format!("the spherical-joint centre of {}", ext.name))?;
    find_link(robot, &ext.anchor, &format!("the platform anchor of {}", ext.name))?;
    let l = lock_joint(lock, base)?;
    let w = swing_joint(swing, lock)?;
    let a = slide_joint(slide, swing, &ext.tip)?;
    let chain = [lock.child.link.as_str(), swing.child.link.as_str(), ext.tip.as_str()];
    Ok(Leg {
        name: ext.name.clone(),
        base_anchor: l.centre,
        platform_anchor: platform_anchor(robot, platform, ext)?,
        lock_axis: Vector3::z(),
        stroke: a.stroke,
        phi_range: l.phi.range,
        theta_range: w.range,
        sphere_cone: ext.sphere_cone,
        radius: leg_radius(robot, &chain, &ext.name)?,
        speed: a.speed,
        ratings: Ratings {
            max_force: rating(slide, "N, the actuator's force")?,
            brake_torque: rating(lock, "N·m, the brake's holding torque")?,
        },
        masses: LegMasses {
            cylinder: link_inertial(robot, &swing.child.link),
            rod: link_inertial(robot, &slide.child.link),
        },
        joints: LegJoints {
            lock: lock.name.clone(),
            swing: swing.name.clone(),
            slide: slide.name.clone(),
            tip_link: ext.tip.clone(),
            anchor_link: ext.anchor.clone(),
            phi_offset: l.phi.offset,
            phi_sign: l.phi.sign,
            theta_offset: w.offset,
            theta_sign: w.sign,
            length_offset: a.offset,
        },
    })
}

/// A revolute joint's map to an absolute angle: `angle = offset + sign · q`, and the angle's range.
struct AngleMap {
    offset: f64,
    sign: f64,
    range: [f64; 2],
}

/// `legN_lock`: the brake joint, about the base normal through `A_i`; phi = yaw + s·q.
struct LockJoint {
    centre: Vector3<f64>,
    phi: AngleMap,
}

fn lock_joint(lock: &Joint, base: &str) -> Result<LockJoint, ModelErrorKind> {
    expect_type(lock, JointType::Revolute)?;
    if lock.parent.link != base {
        return Err(ModelErrorKind::Convention {
            joint: lock.name.clone(),
            problem: format!("its parent is '{}', expected the base link '{base}'", lock.parent.link),
        });
    }
    let (xyz, rpy) = origin(lock)?;
    must_be_zero(lock, &rpy[..2], "origin roll and pitch must be 0: the lock axis is the base normal")?;
    let sign = axis_along(
        lock,
        Vector3::z(),
        "is not the base normal (0 0 ±1): rbrps supports lock axes along the base normal only",
    )?;
    let [lo, hi] = limits(lock)?;
    let offset = rpy[2];
    let phi = AngleMap { offset, sign, range: sorted(offset + sign * lo, offset + sign * hi) };
    Ok(LockJoint { centre: Vector3::from(xyz), phi })
}

/// `legN_swing`: the same centre (a universal joint), axis u = e × z = −y of the yoke; theta = −(p + s·q).
fn swing_joint(swing: &Joint, lock: &Joint) -> Result<AngleMap, ModelErrorKind> {
    expect_type(swing, JointType::Revolute)?;
    expect_parent_child(swing, &lock.child.link, &swing.child.link)?;
    let (xyz, rpy) = origin(swing)?;
    must_be_zero(
        swing,
        &xyz,
        "origin xyz must be 0 0 0: the swing axis passes through the lock joint's centre",
    )?;
    must_be_zero(swing, &[rpy[0], rpy[2]], "origin roll and yaw must be 0 (only a pitch offset is allowed)")?;
    let s = axis_along(swing, Vector3::y(), "must be 0 ±1 0: perpendicular to the leg plane")?;
    let [lo, hi] = limits(swing)?;
    let (offset, sign) = (-rpy[1], -s);
    Ok(AngleMap { offset, sign, range: sorted(offset + sign * lo, offset + sign * hi) })
}

/// `legN_slide`: the actuator along the leg; d = offset + q.
struct Actuator {
    offset: f64,
    stroke: Stroke,
    /// m/s, from `<limit velocity>`.
    speed: f64,
}

fn slide_joint(slide: &Joint, swing: &Joint, tip: &str) -> Result<Actuator, ModelErrorKind> {
    expect_type(slide, JointType::Prismatic)?;
    expect_parent_child(slide, &swing.child.link, tip)?;
    let (xyz, rpy) = origin(slide)?;
    must_be_zero(slide, &[xyz[1], xyz[2]], "origin y and z must be 0: the actuator lies on the leg axis")?;
    must_be_zero(slide, &rpy, "origin rpy must be 0 0 0")?;
    if axis_along(slide, Vector3::x(), "must be 1 0 0: along the leg")? < 0.0 {
        return Err(ModelErrorKind::BadAxis {
            joint: slide.name.clone(),
            x: -1.0,
            y: 0.0,
            z: 0.0,
            problem: "must be 1 0 0 (positive positions extend the leg)".into(),
        });
    }
    let [lo, hi] = limits(slide)?;
    let stroke = Stroke::new(xyz[0] + lo, xyz[0] + hi);
    if stroke.min <= 0.0 {
        return Err(ModelErrorKind::Convention {
            joint: slide.name.clone(),
            problem: format!("the shortest leg length {} m must be positive", stroke.min),
        });
    }
    let speed = slide.limit.velocity;
    if !(speed.is_finite() && speed > 0.0) {
        return Err(ModelErrorKind::Convention {
            joint: slide.name.clone(),
            problem: format!("<limit velocity> (the actuator speed, m/s) must be positive, got {speed}"),
        });
    }
    Ok(Actuator { offset: xyz[0], stroke, speed })
}

/// `platform_anchorN`: the spherical-joint centre `b_i` in the platform frame, from its fixed joint.
fn platform_anchor(
    robot: &Robot,
    platform: &str,
    ext: &LegExtension,
) -> Result<Vector3<f64>, ModelErrorKind> {
    let joint = robot.joints.iter().find(|j| j.child.link == ext.anchor).ok_or_else(|| {
        ModelErrorKind::MissingJoint {
            joint: format!("(parent of '{}')", ext.anchor),
            needed_for: format!("placing the platform anchor of {} on the platform", ext.name),
        }
    })?;
    expect_parent_child(joint, platform, &ext.anchor)?;
    expect_type(joint, JointType::Fixed)?;
    Ok(Vector3::from(origin(joint)?.0))
}

/// The leg's collision radius: the largest cylinder or capsule on the links of its chain.
fn leg_radius(robot: &Robot, chain: &[&str], leg: &str) -> Result<f64, ModelErrorKind> {
    chain
        .iter()
        .filter_map(|l| robot.links.iter().find(|k| k.name == *l))
        .flat_map(|l| l.collision.iter())
        .filter_map(|c| match c.geometry {
            Geometry::Cylinder { radius, .. } | Geometry::Capsule { radius, .. } => Some(radius),
            _ => None,
        })
        .fold(None, |m: Option<f64>, r| Some(m.map_or(r, |m| m.max(r))))
        .filter(|r| r.is_finite() && *r > 0.0)
        .ok_or_else(|| ModelErrorKind::Leg {
            leg: leg.to_string(),
            problem: "no <collision> cylinder with a positive radius on its links: the leg collision radius \
                      comes from it"
                .into(),
        })
}

/// The radius of the first cylinder on a link (its disc), if any.
fn disc_radius(robot: &Robot, link: &str) -> Option<f64> {
    let l = robot.links.iter().find(|l| l.name == link)?;
    l.collision.iter().map(|c| &c.geometry).chain(l.visual.iter().map(|v| &v.geometry)).find_map(
        |g| match g {
            Geometry::Cylinder { radius, .. } if radius.is_finite() && *radius > 0.0 => Some(*radius),
            _ => None,
        },
    )
}

/// Every link's `<inertial>` must have a finite, non-negative mass at a finite point (the ones rbrps reads
/// are the platform's, the links fixed to it, and each leg's cylinder and rod).
fn check_inertials(robot: &Robot) -> Result<(), ModelErrorKind> {
    for l in &robot.links {
        let bad = |problem: String| ModelErrorKind::Inertial { link: l.name.clone(), problem };
        let m = l.inertial.mass.value;
        if !(m.is_finite() && m >= 0.0) {
            return Err(bad(format!("mass {m} must be a finite number of kg, not negative")));
        }
        if let Some(v) = l.inertial.origin.xyz.0.iter().find(|v| !v.is_finite()) {
            return Err(bad(format!("origin xyz (the centre of mass) has {v}, not a finite number")));
        }
    }
    Ok(())
}

/// A link's mass and centre of mass in its own frame (mass 0 without `<inertial>`).
fn link_inertial(robot: &Robot, link: &str) -> Inertial {
    robot.links.iter().find(|l| l.name == link).map_or_else(Inertial::default, |l| Inertial {
        mass: l.inertial.mass.value,
        com: Vector3::from(l.inertial.origin.xyz.0),
    })
}

/// The mass of `link` and of every link fixed to it (through fixed joints, at any depth), with their
/// common centre of mass in `link`'s frame.
fn fixed_mass(robot: &Robot, link: &str) -> Inertial {
    let (mut mass, mut moment) = (0.0, Vector3::zeros());
    // (link, its frame in `link`'s): a fixed joint's origin places its child.
    let mut todo = vec![(link.to_string(), Rotation3::identity(), Vector3::zeros())];
    while let Some((name, rot, at)) = todo.pop() {
        let own = link_inertial(robot, &name);
        mass += own.mass;
        moment += own.mass * (at + rot * own.com);
        for j in robot.joints.iter().filter(|j| j.parent.link == name && j.joint_type == JointType::Fixed) {
            let [r, p, y] = j.origin.rpy.0;
            let (jr, jt) = (Rotation3::from_euler_angles(r, p, y), Vector3::from(j.origin.xyz.0));
            todo.push((j.child.link.clone(), rot * jr, at + rot * jt));
        }
    }
    let com = if mass > 0.0 { moment / mass } else { Vector3::zeros() };
    Inertial { mass, com }
}

/// A joint's `<limit effort>` as a rating: `None` for 0 (urdf-rs reads a missing effort as 0).
fn rating(j: &Joint, unit: &'static str) -> Result<Option<f64>, ModelErrorKind> {
    let e = j.limit.effort;
    if !(e.is_finite() && e >= 0.0) {
        return Err(ModelErrorKind::BadEffort { joint: j.name.clone(), value: e, unit });
    }
    Ok((e > 0.0).then_some(e))
}
