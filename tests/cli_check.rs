//! `rbrps check` and the edit-the-URDF loop: an edited copy of the URDF changes the kinematics as the edit
//! says (lengths at home, stroke limits) in every command, `check` reports it, and a copy whose loop cannot
//! close is refused by every command with the same message.

mod common;

use common::cli::{assert_bad_input, bad_input, json_of, rbrps, stderr};
use common::procs::Proc;
use common::urdf::{with_joint_element, with_stroke, write};
use rbrps::kinematics::{LockedPair, Pose, inverse_position, singularity};
use rbrps::model::{BUILTIN_URDF, RobotModel};
use serde_json::Value;
use std::time::Duration;

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("{v} is not a number"))
}

fn check_json(path: &std::path::Path) -> Value {
    json_of(&rbrps(&["check", path.to_str().unwrap(), "--json", "--samples", "300"]))
}

fn warnings_of(v: &Value) -> Vec<(String, String)> {
    v["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| (w["kind"].as_str().unwrap().to_string(), w["message"].as_str().unwrap().to_string()))
        .collect()
}

#[test]
fn check_reports_the_builtin_robot_as_the_library_sees_it() {
    let v = json_of(&rbrps(&["check", "--json", "--samples", "400", "--seed", "3"]));
    let model = RobotModel::builtin();
    assert_eq!(v["loop_closes"], true);
    assert_eq!(v["hash"], model.hash());
    assert_eq!(v["singular_threshold"], rbrps::maneuver::PathOptions::default().singular_threshold);
    let ik = inverse_position(&model, &model.home);
    for k in 0..4 {
        assert!((f(&v["legs"][k]["length"]) - ik.legs[k].length).abs() < 1e-12);
        let [lo, hi] = [f(&v["legs"][k]["box_lengths"][0]), f(&v["legs"][k]["box_lengths"][1])];
        assert!(lo < ik.legs[k].length && ik.legs[k].length < hi, "home lies inside the box's lengths");
    }
    let pairs = v["pairs"].as_array().unwrap();
    assert_eq!(pairs.len(), 6);
    for (p, pair) in pairs.iter().zip(LockedPair::ALL) {
        assert_eq!(p["locked"], serde_json::json!(pair.one_based()));
        assert!((f(&p["inv_cond"]) - singularity(&model, &model.home, pair).inv_cond).abs() < 1e-12);
        let (modes, in_range) =
            (p["assembly_modes"].as_u64().unwrap(), p["modes_in_range"].as_u64().unwrap());
        assert!(in_range >= 1 && in_range <= modes, "home is one in-range mode of its own lengths");
    }
    let s = &v["samples"];
    let count = |k: &str| s[k].as_u64().unwrap();
    assert_eq!(count("drawn"), 400);
    assert_eq!(count("admissible") + count("out_of_range") + count("collision") + count("singular"), 400);
    assert!((f(&s["share"]) - count("admissible") as f64 / 400.0).abs() < 1e-12);
    assert!(warnings_of(&v).is_empty(), "{:?}", warnings_of(&v));

    let text = String::from_utf8(rbrps(&["check"]).stdout).unwrap();
    for needle in ["the loop closes", "margin at home", "assembly modes", "roadmap nodes", "no warnings"] {
        assert!(text.contains(needle), "{needle}: {text}");
    }
}

#[test]
fn a_moved_anchor_changes_the_lengths_at_home_everywhere() {
    let dir = tempfile::tempdir().unwrap();
    // Leg 1's base anchor moved 15 mm outwards along x, as a user edits the lock joint's origin.
    let text = with_joint_element(
        BUILTIN_URDF,
        "leg1_lock",
        "origin",
        r#"<origin xyz="0.215000 0.000000 0" rpy="0 0 -2.661352"/>"#,
    );
    let path = write(dir.path(), "moved.urdf", &text);
    let builtin = RobotModel::builtin();
    let p1 = builtin.home.transform(&builtin.legs[0].platform_anchor);
    let expected = (p1 - nalgebra::Vector3::new(0.215, 0.0, 0.0)).norm();
    let before = inverse_position(&builtin, &builtin.home).lengths();
    assert!((expected - before[0]).abs() > 5e-3, "the edit must matter");

    let url = path.to_str().unwrap();
    let model = json_of(&rbrps(&["model", "--urdf", url, "--json"]));
    assert_eq!(model["legs"][0]["base_anchor"], serde_json::json!([0.215, 0.0, 0.0]));
    let ik = json_of(&rbrps(&["ik", "--urdf", url, "--json"]));
    let check = check_json(&path);
    for k in 0..4 {
        let want = if k == 0 { expected } else { before[k] };
        assert!((f(&ik["lengths"][k]) - want).abs() < 1e-9, "ik leg{}: {}", k + 1, ik["lengths"][k]);
        assert!((f(&check["legs"][k]["length"]) - want).abs() < 1e-9, "check leg{}", k + 1);
    }
    assert_ne!(check["hash"], RobotModel::builtin().hash(), "another robot");
    // The margins at home are the edited robot's.
    let edited_model = RobotModel::from_urdf_file(&path).unwrap();
    let s = singularity(&edited_model, &edited_model.home, LockedPair::ALL[0]);
    assert!((f(&check["pairs"][0]["inv_cond"]) - s.inv_cond).abs() < 1e-12);
    let single = json_of(&rbrps(&["singularity", "--urdf", url, "--locked", "1,2", "--json"]));
    assert!((f(&single["inv_cond"]) - s.inv_cond).abs() < 1e-12);
}

#[test]
fn a_changed_stroke_moves_the_limits_and_check_warns() {
    let dir = tempfile::tempdir().unwrap();
    // Leg 3's actuator swapped for one that starts 4 cm longer: home is now near its short end.
    let path = write(dir.path(), "stroke.urdf", &with_stroke(BUILTIN_URDF, 3, 0.3207, 0.4207));
    let url = path.to_str().unwrap();
    let model = json_of(&rbrps(&["model", "--urdf", url, "--json"]));
    assert_eq!(model["legs"][2]["stroke"], serde_json::json!([0.3207, 0.4207]));
    assert_eq!(model["legs"][1]["stroke"], serde_json::json!([0.2807, 0.3807]));

    // A pose 15 mm below home: every leg shorter than 0.3207 m, which the built-in strokes allow.
    let low = "0,0,0.285,0,0,0";
    let builtin = RobotModel::builtin();
    let ik = inverse_position(&builtin, &Pose::from_array([0.0, 0.0, 0.285, 0.0, 0.0, 0.0]));
    assert!(ik.within_limits() && ik.legs[2].length < 0.3207, "{:?}", ik.violations);
    let edited_ik = json_of(&rbrps(&["ik", "--urdf", url, "--pose", low, "--json"]));
    assert_eq!(edited_ik["within_limits"], false);
    let violations: Vec<&str> =
        edited_ik["violations"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
    assert_eq!(violations.len(), 1, "{violations:?}");
    assert!(violations[0].starts_with("leg3: length") && violations[0].contains("[0.3207, 0.4207]"));
    bad_input(
        &["maneuver", "--urdf", url, "--from", "0,0,0.3,0,0,0", "--to", low],
        &["--to: the pose is out of reach (leg3: length", "choose one within the joint ranges"],
    );

    let check = check_json(&path);
    assert_eq!(check["legs"][2]["stroke"], serde_json::json!([0.3207, 0.4207]));
    let home_length = inverse_position(&builtin, &builtin.home).legs[2].length;
    assert!((f(&check["legs"][2]["stroke_fraction"]) - (home_length - 0.3207) / 0.1).abs() < 1e-9);
    let warnings = warnings_of(&check);
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert_eq!(warnings[0].0, "home_off_mid_stroke");
    assert!(warnings[0].1.starts_with("leg3: the home length"), "{}", warnings[0].1);
    // The box now pushes leg 3 out of its stroke for some samples.
    assert!(check["samples"]["out_of_range"].as_u64().unwrap() > 0);
}

#[test]
fn plan_starts_at_an_edited_home() {
    let dir = tempfile::tempdir().unwrap();
    // The platform's home 5 mm higher: `plan`'s default start and goal move with it.
    let raised = write(
        dir.path(),
        "raised.urdf",
        &with_joint_element(
            BUILTIN_URDF,
            "platform_home",
            "origin",
            r#"<origin xyz="0 0 0.305" rpy="0 0 0"/>"#,
        ),
    );
    let out_plan = dir.path().join("plan.json");
    let v = json_of(&rbrps(&[
        "plan",
        "--urdf",
        raised.to_str().unwrap(),
        "--samples",
        "4",
        "--out",
        out_plan.to_str().unwrap(),
        "--json",
    ]));
    assert_eq!(v["plan"]["start"]["pose"], serde_json::json!([0.0, 0.0, 0.305, 0.0, 0.0, 0.0]));
    let goal: Vec<f64> = v["plan"]["goal"]["pose"].as_array().unwrap().iter().map(f).collect();
    let want = [0.03, 0.025, 0.307, -0.02, 0.03, 0.04];
    assert!(goal.iter().zip(want).all(|(g, w)| (g - w).abs() < 1e-12), "{goal:?}");
    let model = RobotModel::from_urdf_file(&raised).unwrap();
    let start_lengths: Vec<f64> = v["plan"]["start"]["lengths"].as_array().unwrap().iter().map(f).collect();
    for (got, leg) in start_lengths.iter().zip(inverse_position(&model, &model.home).legs) {
        assert!((got - leg.length).abs() < 1e-9, "the plan starts at the edited home's lengths");
    }
}

/// A symmetric layout: anchors at 90° steps on both discs, the platform similar to the base.
fn symmetric_layout() -> String {
    let mut text = BUILTIN_URDF.to_string();
    for k in 0..4 {
        let a = k as f64 * std::f64::consts::FRAC_PI_2;
        let (c, s) = (a.cos(), a.sin());
        // The lock joint's yaw is phi at home: the leg leans inwards, towards the centre.
        let yaw = rbrps::kinematics::wrap_angle(a + std::f64::consts::PI);
        let lock = format!(r#"<origin xyz="{:.6} {:.6} 0" rpy="0 0 {yaw:.6}"/>"#, 0.2 * c, 0.2 * s);
        text = with_joint_element(&text, &format!("leg{}_lock", k + 1), "origin", &lock);
        let anchor = format!(r#"<origin xyz="{:.6} {:.6} 0" rpy="0 0 0"/>"#, 0.1 * c, 0.1 * s);
        text = with_joint_element(&text, &format!("platform_anchor{}", k + 1), "origin", &anchor);
    }
    text
}

#[test]
fn a_symmetric_layout_is_flagged_near_singular() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "symmetric.urdf", &symmetric_layout());
    let out = rbrps(&["check", path.to_str().unwrap(), "--json", "--samples", "200"]);
    let v = json_of(&out);
    assert_eq!(v["loop_closes"], true, "it loads: the warning is the point");
    let near: Vec<String> = warnings_of(&v)
        .into_iter()
        .filter(|(kind, _)| kind == "near_singular_home")
        .map(|(_, message)| message)
        .collect();
    assert_eq!(near.len(), 6, "every pair: {near:?}");
    assert!(near[0].contains("home is near-singular with legs 1,2 locked"), "{}", near[0]);
    assert!(v["samples"]["singular"].as_u64().unwrap() > 0);
    let text =
        String::from_utf8(rbrps(&["check", path.to_str().unwrap(), "--samples", "50"]).stdout).unwrap();
    assert!(text.contains("warning: home is near-singular"), "{text}");
}

#[test]
fn a_loop_that_cannot_close_is_refused_by_every_command_with_the_same_message() {
    let dir = tempfile::tempdir().unwrap();
    // Leg 2's actuator too short to reach its platform anchor at home.
    let path = write(dir.path(), "broken.urdf", &with_stroke(BUILTIN_URDF, 2, 0.20, 0.30));
    let url = path.to_str().unwrap();
    let out_plan = dir.path().join("plan.json");
    let home = "0,0,0.3,0,0,0";
    let commands: Vec<Vec<&str>> = vec![
        vec!["model"],
        vec!["check"],
        vec!["ik", "--pose", home],
        vec!["fk", "--locked", "1,2", "--lengths", "0.33,0.33,0.33,0.33", "--phi", "0,1"],
        vec!["singularity", "--locked", "1,2"],
        vec!["maneuver", "--from", home, "--to", home],
        vec!["roadmap", "build", "--samples", "2"],
        vec!["plan", "--samples", "2", "--out", out_plan.to_str().unwrap()],
        vec!["singularity-map", "--resolution", "3"],
        vec!["execute", "plan.json"],
    ];
    let needles =
        ["broken.urdf: the loop cannot be closed at the home pose: leg2: length", "[0.2000, 0.3000]"];
    let mut messages = Vec::new();
    for args in &commands {
        let with_urdf = [&args[..], &["--urdf", url, "--json"]].concat();
        messages.push(bad_input(&with_urdf, &needles));
    }
    messages.push(bad_input(&["check", url], &needles));
    // The controller is refused before it starts its loop.
    let (status, stdout, err) =
        Proc::spawn(&["controller", "--sim", "--urdf", url].map(String::from)).wait(Duration::from_secs(20));
    assert_eq!(status.code(), Some(2), "{err}");
    assert!(stdout.is_empty());
    messages.push(err.trim_end().to_string());
    for m in &messages {
        assert_eq!(m, &messages[0], "the same message from every command");
    }
    assert!(messages[0].contains("until `rbrps check FILE` accepts the file"), "what to do: {}", messages[0]);
    assert!(!out_plan.exists());
}

#[test]
fn check_names_one_file() {
    let dir = tempfile::tempdir().unwrap();
    let a = write(dir.path(), "a.urdf", BUILTIN_URDF);
    let out = rbrps(&["check", a.to_str().unwrap(), "--urdf", "elsewhere.urdf"]);
    assert_bad_input("two files", &out, &["two URDF files given", "name the one to check once"]);
    // The same file both ways is fine.
    let out = rbrps(&["check", a.to_str().unwrap(), "--urdf", a.to_str().unwrap(), "--samples", "10"]);
    assert!(out.status.success(), "{}", stderr(&out));
}
