//! Property tests of the inverse position analysis (paper §II-A, SPEC §1).

use nalgebra::{Rotation3, Vector3};
use proptest::prelude::*;
use rbrps::kinematics::{Pose, inverse_position, wrap_angle};
use rbrps::model::RobotModel;

fn model() -> &'static RobotModel {
    use std::sync::OnceLock;
    static M: OnceLock<RobotModel> = OnceLock::new();
    M.get_or_init(RobotModel::builtin)
}

/// Poses in the paper's sampling box around home (x, y ±0.04 m, z ±0.005 m, angles ±0.05 rad).
fn sampling_region() -> impl Strategy<Value = [f64; 6]> {
    (-0.04..0.04f64, -0.04..0.04f64, 0.295..0.305f64, -0.05..0.05f64, -0.05..0.05f64, -0.05..0.05f64)
        .prop_map(|(x, y, z, r, p, w)| [x, y, z, r, p, w])
}

/// Poses far beyond the workspace, including below the base and upside down.
fn anywhere() -> impl Strategy<Value = [f64; 6]> {
    (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64, -3.2..3.2f64, -1.6..1.6f64, -3.2..3.2f64)
        .prop_map(|(x, y, z, r, p, w)| [x, y, z, r, p, w])
}

fn check_leg_geometry(pose: [f64; 6]) -> Result<(), TestCaseError> {
    let m = model();
    let ik = inverse_position(m, &Pose::from_array(pose));
    for (leg, s) in m.legs.iter().zip(&ik.legs) {
        let g = s.point - leg.base_anchor;
        prop_assert!((g.norm() - s.length).abs() < 1e-12, "|P - A| = d");
        // P_i lies in its leg plane: the vertical plane through A_i with normal u_i.
        prop_assert!(g.dot(&s.swing_axis).abs() < 1e-12 * (1.0 + s.length), "P in the leg plane");
        let e = Vector3::new(s.phi.cos(), s.phi.sin(), 0.0);
        let rebuilt = leg.base_anchor + s.length * (s.theta.cos() * e + s.theta.sin() * Vector3::z());
        prop_assert!((rebuilt - s.point).norm() < 1e-12 * (1.0 + s.length), "P = A + d(cosθ e + sinθ z)");
        // The tip is where the pose puts the platform anchor.
        let p = Pose::from_array(pose).transform(&leg.platform_anchor);
        prop_assert!((p - s.point).norm() < 1e-15 + 1e-12 * p.norm());
    }
    Ok(())
}

/// A reported "within limits" must really be within every range; a reported violation must be real.
fn check_limits_reported(pose: [f64; 6]) -> Result<(), TestCaseError> {
    let m = model();
    let ik = inverse_position(m, &Pose::from_array(pose));
    let normal = Pose::from_array(pose).normal();
    let mut any_out = false;
    for (leg, s) in m.legs.iter().zip(&ik.legs) {
        let out_stroke = s.length < leg.stroke.min || s.length > leg.stroke.max;
        let out_theta = s.theta < leg.theta_range[0] || s.theta > leg.theta_range[1];
        let cone = s.direction.dot(&normal).clamp(-1.0, 1.0).acos();
        let out_phi = !leg.phi_in_range(s.phi);
        any_out |= out_stroke || out_theta || out_phi || cone > leg.sphere_cone;
    }
    if any_out {
        prop_assert!(!ik.within_limits(), "a joint outside its range was not reported");
    }
    if ik.within_limits() {
        prop_assert!(!any_out);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn legs_close_in_the_sampling_region(pose in sampling_region()) {
        check_leg_geometry(pose)?;
        check_limits_reported(pose)?;
        // The sampling region is inside the workspace of the default robot.
        prop_assert!(inverse_position(model(), &Pose::from_array(pose)).within_limits());
    }

    #[test]
    fn poses_far_away_are_reported_not_crashed_on(pose in anywhere()) {
        check_leg_geometry(pose)?;
        check_limits_reported(pose)?;
    }

    #[test]
    fn rigid_rotation_about_z_shifts_only_phi(pose in sampling_region(), gamma in -3.1..3.1f64) {
        let m = model();
        let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), gamma);
        let mut rotated = m.clone();
        for leg in &mut rotated.legs {
            leg.base_anchor = rz * leg.base_anchor;
            leg.phi_range = [leg.phi_range[0] + gamma, leg.phi_range[1] + gamma];
        }
        let p = Pose::from_array(pose);
        let q = Pose { translation: rz * p.translation, rotation: rz * p.rotation };
        let a = inverse_position(m, &p);
        let b = inverse_position(&rotated, &q);
        for k in 0..4 {
            prop_assert!((a.legs[k].length - b.legs[k].length).abs() < 1e-12);
            prop_assert!((a.legs[k].theta - b.legs[k].theta).abs() < 1e-10);
            prop_assert!(wrap_angle(b.legs[k].phi - a.legs[k].phi - gamma).abs() < 1e-10);
        }
        prop_assert_eq!(a.within_limits(), b.within_limits());
    }
}

#[test]
fn home_is_at_mid_stroke_and_within_limits() {
    let m = model();
    let ik = inverse_position(m, &m.home);
    assert!(ik.within_limits(), "{:?}", ik.violations);
    for (leg, s) in m.legs.iter().zip(&ik.legs) {
        let mid = 0.5 * (leg.stroke.min + leg.stroke.max);
        assert!((s.length - mid).abs() < 1e-4, "{}: home length {} vs mid-stroke {mid}", leg.name, s.length);
    }
}

#[test]
fn a_pose_far_out_lists_its_violations() {
    let m = model();
    let ik = inverse_position(m, &Pose::from_array([0.0, 0.0, 0.6, 0.0, 0.0, 0.0]));
    assert!(!ik.within_limits());
    assert_eq!(ik.violations.iter().filter(|v| v.kind() == "stroke").count(), 4);
    let text = ik.violations[0].to_string();
    assert!(text.starts_with("leg1: length 0.6"), "{text}");
}
