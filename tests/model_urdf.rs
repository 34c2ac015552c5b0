//! The URDF conversion layer: the built-in robot, and one fixture per documented error.

mod common;

use common::urdf::{edited, with_joint_element};
use rbrps::kinematics::{LockedPair, inverse_position, leg_states, line_matrix};
use rbrps::model::{BUILTIN_URDF, ModelErrorKind, RobotModel};

fn load_error(text: &str) -> (ModelErrorKind, String) {
    let e = RobotModel::from_urdf_str(text, "fixture.urdf").expect_err("the fixture must be refused");
    let msg = e.to_string();
    assert!(msg.starts_with("fixture.urdf: "), "the message names the file: {msg}");
    assert!(!msg.contains('\n'), "one line: {msg}");
    (e.kind, msg)
}

#[test]
fn builtin_model_has_the_papers_dimensions() {
    let m = RobotModel::builtin();
    assert!((m.base_radius - 0.2).abs() < 1e-12);
    assert!((m.platform_radius - 0.1).abs() < 1e-12);
    assert!((m.home.translation.z - 0.3).abs() < 1e-12);
    for leg in &m.legs {
        assert!((leg.base_anchor.xy().norm() - 0.2).abs() < 1e-6, "{}: anchors on the base rim", leg.name);
        assert!((leg.platform_anchor.norm() - 0.1).abs() < 1e-6, "{}: anchors on the platform rim", leg.name);
        assert_eq!(leg.lock_axis, nalgebra::Vector3::z());
        assert!(leg.stroke.min < leg.stroke.max && leg.radius > 0.0 && leg.speed > 0.0);
    }
}

/// The leg layout is chosen so that home is far from parallel singularities for all six locked pairs.
#[test]
fn home_is_far_from_singular_for_every_locked_pair() {
    let m = RobotModel::builtin();
    let legs = leg_states(&m, &m.home);
    for pair in LockedPair::ALL {
        let lm = line_matrix(&legs, &m.home.translation, pair, m.characteristic_length());
        assert!(lm.inverse_condition() > 0.1, "pair {pair}: inverse condition {}", lm.inverse_condition());
        assert!(lm.determinant().abs() > 1e-4, "pair {pair}: det {}", lm.determinant());
    }
}

/// A symmetric layout (anchors at 90° steps, platform similar to the base) is singular at home: the
/// measure must see it.
#[test]
fn a_symmetric_layout_is_singular_at_home() {
    let mut m = RobotModel::builtin();
    for (k, leg) in m.legs.iter_mut().enumerate() {
        let a = k as f64 * std::f64::consts::FRAC_PI_2;
        leg.base_anchor = nalgebra::Vector3::new(0.2 * a.cos(), 0.2 * a.sin(), 0.0);
        leg.platform_anchor = nalgebra::Vector3::new(0.1 * a.cos(), 0.1 * a.sin(), 0.0);
    }
    let legs = leg_states(&m, &m.home);
    for pair in LockedPair::ALL {
        let lm = line_matrix(&legs, &m.home.translation, pair, 0.1);
        assert!(lm.inverse_condition() < 1e-9, "pair {pair}: {}", lm.inverse_condition());
    }
}

#[test]
fn the_urdf_positions_map_back_to_the_home_angles() {
    let m = RobotModel::builtin();
    let ik = inverse_position(&m, &m.home);
    for (leg, s) in m.legs.iter().zip(&ik.legs) {
        let [q_lock, q_swing, _] = leg.joints.positions(s.phi, s.theta, s.length);
        // The shipped file puts the home angles in the joint origins: zero joint angles are home.
        assert!(q_lock.abs() < 1e-5 && q_swing.abs() < 1e-5, "{}: {q_lock} {q_swing}", leg.name);
    }
}

#[test]
fn missing_joint() {
    let (kind, msg) = load_error(&edited(r#"<joint name="leg2_swing""#, r#"<joint name="leg2_swivel""#));
    assert!(matches!(kind, ModelErrorKind::MissingJoint { ref joint, .. } if joint == "leg2_swing"), "{msg}");
    assert!(msg.contains("missing joint 'leg2_swing' (the swing joint of leg2)"), "{msg}");
}

#[test]
fn missing_link() {
    let text = edited(r#"<link name="platform_anchor3"/>"#, r#"<link name="platform_anchor3x"/>"#).replacen(
        r#"<child link="platform_anchor3"/>"#,
        r#"<child link="platform_anchor3x"/>"#,
        1,
    );
    let (kind, msg) = load_error(&text);
    assert!(
        matches!(kind, ModelErrorKind::MissingLink { ref link, .. } if link == "platform_anchor3"),
        "{msg}"
    );
}

fn with_lock_axis(leg: usize, axis: &str) -> String {
    with_joint_element(BUILTIN_URDF, &format!("leg{leg}_lock"), "axis", &format!("<axis xyz=\"{axis}\"/>"))
}

#[test]
fn zero_axis() {
    let (kind, msg) = load_error(&with_lock_axis(1, "0 0 0"));
    assert!(matches!(kind, ModelErrorKind::BadAxis { ref joint, .. } if joint == "leg1_lock"), "{msg}");
    assert!(msg.contains("has zero length"), "{msg}");
}

#[test]
fn non_finite_axis() {
    let (kind, msg) = load_error(&with_lock_axis(2, "0 0 nan"));
    assert!(matches!(kind, ModelErrorKind::NotANumber { ref joint, .. } if joint == "leg2_lock"), "{msg}");
    assert!(msg.contains("axis is not a finite number"), "{msg}");
}

#[test]
fn tilted_lock_axis_is_refused() {
    let (kind, msg) = load_error(&with_lock_axis(4, "0.2 0 1"));
    assert!(matches!(kind, ModelErrorKind::BadAxis { .. }), "{msg}");
    assert!(msg.contains("base normal"), "{msg}");
}

/// The built-in URDF with the slide `<limit>` of leg `leg` replaced.
fn with_slide_limit(leg: usize, limit: &str) -> String {
    with_joint_element(BUILTIN_URDF, &format!("leg{leg}_slide"), "limit", limit)
}

#[test]
fn stroke_min_not_below_max() {
    let (kind, msg) =
        load_error(&with_slide_limit(3, r#"<limit lower="0.33" upper="0.33" effort="40" velocity="0.02"/>"#));
    assert!(matches!(kind, ModelErrorKind::BadLimits { ref joint, .. } if joint == "leg3_slide"), "{msg}");
    assert!(msg.contains("lower 0.33 must be below upper 0.33"), "{msg}");
}

#[test]
fn loop_that_cannot_close_at_home() {
    // A stroke that cannot reach the platform anchor at home.
    let (kind, msg) =
        load_error(&with_slide_limit(2, r#"<limit lower="0.20" upper="0.30" effort="40" velocity="0.02"/>"#));
    assert!(matches!(kind, ModelErrorKind::LoopNotClosed(_)), "{msg}");
    assert!(
        msg.contains("the loop cannot be closed at the home pose: leg2: length 0.3307 m outside the stroke"),
        "{msg}"
    );
}

#[test]
fn value_that_is_not_a_number() {
    let (kind, msg) = load_error(&edited(
        r#"<origin xyz="0 0 0.3000" rpy="0 0 0"/>"#,
        r#"<origin xyz="0 zero 0.3" rpy="0 0 0"/>"#,
    ));
    assert!(matches!(kind, ModelErrorKind::Urdf(_)), "{msg}");
    assert!(msg.contains("not a valid URDF"), "{msg}");
}

#[test]
fn nan_in_an_origin() {
    let (kind, msg) = load_error(&edited(
        r#"<origin xyz="0 0 0.3000" rpy="0 0 0"/>"#,
        r#"<origin xyz="0 0 NaN" rpy="0 0 0"/>"#,
    ));
    assert!(
        matches!(kind, ModelErrorKind::NotANumber { ref joint, .. } if joint == "platform_home"),
        "{msg}"
    );
}

#[test]
fn missing_extension() {
    let start = BUILTIN_URDF.find("<rbrps version").unwrap();
    let end = BUILTIN_URDF.find("</rbrps>").unwrap() + "</rbrps>".len();
    let text = format!("{}{}", &BUILTIN_URDF[..start], &BUILTIN_URDF[end..]);
    let (kind, msg) = load_error(&text);
    assert!(matches!(kind, ModelErrorKind::Extension(_)), "{msg}");
    assert!(msg.contains("no <rbrps> element"), "{msg}");
}

#[test]
fn bad_cone_in_extension() {
    let text = BUILTIN_URDF.replacen(
        r#"anchor="platform_anchor2" sphere_cone="1.00""#,
        r#"anchor="platform_anchor2" sphere_cone="wide""#,
        1,
    );
    let (_, msg) = load_error(&text);
    assert!(msg.contains("leg 'leg2': sphere_cone 'wide' is not a number"), "{msg}");
}

#[test]
fn leg_without_collision_geometry() {
    let at = BUILTIN_URDF.find(r#"<link name="leg4_cylinder">"#).unwrap();
    let c0 = BUILTIN_URDF[at..].find("<collision>").unwrap() + at;
    let c1 = BUILTIN_URDF[c0..].find("</collision>").unwrap() + c0 + "</collision>".len();
    let text = format!("{}{}", &BUILTIN_URDF[..c0], &BUILTIN_URDF[c1..]);
    let (kind, msg) = load_error(&text);
    assert!(matches!(kind, ModelErrorKind::Leg { ref leg, .. } if leg == "leg4"), "{msg}");
}

#[test]
fn not_xml_at_all() {
    let (kind, _) = load_error("this is not a robot");
    assert!(matches!(kind, ModelErrorKind::Urdf(_)));
}

#[test]
fn unreadable_file() {
    let e = RobotModel::from_urdf_file("/nonexistent/robot.urdf").unwrap_err();
    assert!(e.to_string().starts_with("/nonexistent/robot.urdf: cannot read the file"), "{e}");
}

#[test]
fn builtin_urdf_loads_from_its_file_too() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/urdf/4rbrps.urdf");
    assert_eq!(RobotModel::from_urdf_file(path).unwrap(), RobotModel::builtin());
}

/// The URDF is checked by a real URDF tool: urdfdom's `check_urdf` (Debian package liburdfdom-tools,
/// installed by .ci/run).
#[test]
fn check_urdf_accepts_the_robot() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/urdf/4rbrps.urdf");
    let out = std::process::Command::new("check_urdf")
        .arg(path)
        .output()
        .expect("check_urdf must be installed (apt-get install liburdfdom-tools)");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "check_urdf failed: {stdout} {}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("robot name is: 4rbrps"), "{stdout}");
    assert!(stdout.contains("root Link: base_link has 5 child(ren)"), "{stdout}");
}
