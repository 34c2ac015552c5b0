//! The command line of SPEC §3 for `model` and `ik`: JSON keys, the stdout/stderr split, exit codes.

mod common;

use common::cli::{json_of, rbrps};
use serde_json::Value;

#[test]
fn model_json_has_the_spec_keys() {
    let v = json_of(&rbrps(&["model", "--json"]));
    let legs = v["legs"].as_array().unwrap();
    assert_eq!(legs.len(), 4);
    for leg in legs {
        for key in ["name", "base_anchor", "platform_anchor", "lock_axis"] {
            assert!(leg.get(key).is_some(), "legs[].{key}");
        }
        for (key, n) in [
            ("base_anchor", 3),
            ("platform_anchor", 3),
            ("lock_axis", 3),
            ("stroke", 2),
            ("phi_range", 2),
            ("theta_range", 2),
        ] {
            assert_eq!(leg[key].as_array().map(|a| a.len()), Some(n), "legs[].{key}");
        }
        assert!(leg["sphere_cone"].is_f64() && leg["radius"].is_f64());
        assert!(leg["stroke"][0].as_f64() < leg["stroke"][1].as_f64());
    }
    assert_eq!(v["home"].as_array().unwrap().len(), 6);
    assert_eq!(v["base_radius"].as_f64(), Some(0.2));
    assert_eq!(v["platform_radius"].as_f64(), Some(0.1));
}

#[test]
fn ik_json_has_the_spec_keys_and_agrees_with_the_library() {
    let v = json_of(&rbrps(&["ik", "--pose", "0.01,-0.02,0.3,0.01,-0.02,0.03", "--json"]));
    for (key, n) in [("lengths", 4), ("phi", 4), ("theta", 4), ("points", 4)] {
        assert_eq!(v[key].as_array().map(|a| a.len()), Some(n), "{key}");
    }
    assert_eq!(v["points"][0].as_array().unwrap().len(), 3);
    assert_eq!(v["within_limits"], Value::Bool(true));
    assert_eq!(v["violations"].as_array().unwrap().len(), 0);
    let m = rbrps::model::RobotModel::builtin();
    let pose = rbrps::kinematics::Pose::from_array([0.01, -0.02, 0.3, 0.01, -0.02, 0.03]);
    let ik = rbrps::kinematics::inverse_position(&m, &pose);
    for k in 0..4 {
        assert!((v["lengths"][k].as_f64().unwrap() - ik.legs[k].length).abs() < 1e-12);
    }
}

#[test]
fn ik_reports_violations_of_a_pose_out_of_range() {
    let v = json_of(&rbrps(&["ik", "--pose", "0,0,0.5,0,0,0", "--json"]));
    assert_eq!(v["within_limits"], Value::Bool(false));
    let violations = v["violations"].as_array().unwrap();
    assert!(violations.iter().any(|s| s.as_str().unwrap().contains("outside the stroke")));
}

#[test]
fn ik_text_is_readable() {
    let out = rbrps(&["ik"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("within limits") && text.contains("leg4"), "{text}");
}

#[test]
fn urdf_option_is_honoured() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("longer.urdf");
    // A longer actuator on leg 1.
    let text = rbrps::model::BUILTIN_URDF.replacen(
        r#"lower="0.2807" upper="0.3807""#,
        r#"lower="0.2807" upper="0.4307""#,
        1,
    );
    std::fs::write(&path, text).unwrap();
    let v = json_of(&rbrps(&["model", "--json", "--urdf", path.to_str().unwrap()]));
    assert_eq!(v["legs"][0]["stroke"][1].as_f64(), Some(0.4307));
    assert_eq!(v["legs"][1]["stroke"][1].as_f64(), Some(0.3807));
}
