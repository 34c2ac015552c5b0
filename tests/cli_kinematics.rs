//! `rbrps fk` and `rbrps singularity` (SPEC §3).

use serde_json::Value;
use std::process::{Command, Output};

fn rbrps(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rbrps")).args(args).output().expect("run rbrps")
}

fn json_of(out: &Output) -> Value {
    assert!(out.status.success(), "exit {:?}: {}", out.status.code(), String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("stdout is exactly one JSON object")
}

/// Lengths and locked phi of a pose, from `rbrps ik`.
fn lengths_and_phi(pose: &str) -> (String, Vec<f64>) {
    let ik = json_of(&rbrps(&["ik", "--pose", pose, "--json"]));
    let l: Vec<String> =
        ik["lengths"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap().to_string()).collect();
    let phi: Vec<f64> = ik["phi"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    (l.join(","), phi)
}

#[test]
fn fk_lists_every_mode_and_the_true_pose_is_one_of_them() {
    let pose = [0.01, -0.02, 0.3, 0.02, -0.01, 0.03];
    let text = pose.map(|v| v.to_string()).join(",");
    let (lengths, phi) = lengths_and_phi(&text);
    let phis = format!("{},{}", phi[1], phi[3]);
    let v = json_of(&rbrps(&["fk", "--locked", "2,4", "--lengths", &lengths, "--phi", &phis, "--json"]));
    let sols = v["solutions"].as_array().unwrap();
    assert_eq!(v["count"].as_u64().unwrap() as usize, sols.len());
    assert!(sols.len() >= 2 && sols.len() <= 32);
    let hit = sols.iter().any(|s| {
        let p = s["pose"].as_array().unwrap();
        (0..6).all(|k| (p[k].as_f64().unwrap() - pose[k]).abs() < 1e-9)
    });
    assert!(hit, "the true pose is among {sols:?}");
    for s in sols {
        assert_eq!(s["phi"].as_array().unwrap().len(), 4);
        assert_eq!(s["phi"][1].as_f64(), Some(phi[1]), "locked legs keep the given phi");
    }
    // --near: the one solution the tracker reaches from a nearby pose.
    let near = json_of(&rbrps(&[
        "fk",
        "--locked",
        "2,4",
        "--lengths",
        &lengths,
        "--phi",
        &phis,
        "--near",
        "0,0,0.3,0,0,0",
        "--json",
    ]));
    assert_eq!(near["count"], 1);
    let p = near["solutions"][0]["pose"].as_array().unwrap();
    assert!((p[0].as_f64().unwrap() - pose[0]).abs() < 1e-9);
}

#[test]
fn fk_with_impossible_lengths_finds_nothing() {
    let v = json_of(&rbrps(&[
        "fk",
        "--locked",
        "1,2",
        "--lengths",
        "0.05,0.9,0.05,0.9",
        "--phi",
        "0,1",
        "--json",
    ]));
    assert_eq!(v["count"], 0);
    assert_eq!(v["solutions"].as_array().unwrap().len(), 0);
}

#[test]
fn singularity_json_has_the_spec_keys() {
    let v = json_of(&rbrps(&["singularity", "--pose", "0.01,0,0.3,0,0,0", "--locked", "1,3", "--json"]));
    for key in ["k1", "k2", "n", "line_det", "inv_cond"] {
        assert!(v[key].is_f64(), "{key}: {v}");
    }
    let c = v["inv_cond"].as_f64().unwrap();
    assert!(c > 0.0 && c <= 1.0);
    assert_eq!(v["within_limits"], true);
    // A pose the robot cannot reach is described, and said to be out of reach.
    let far = json_of(&rbrps(&["singularity", "--pose", "0,0,0.45,0,0,0", "--locked", "1,3", "--json"]));
    assert_eq!(far["within_limits"], false);
    assert!(far["violations"][0].as_str().unwrap().contains("outside the stroke"), "{far}");
}

#[test]
fn bad_locked_pairs_and_lengths_are_refused() {
    for (args, needle) in [
        (vec!["singularity", "--locked", "1,1"], "--locked: '1,1' is not a locked pair"),
        (vec!["singularity", "--locked", "0,5"], "--locked: '0,5' is not a locked pair"),
        (vec!["fk", "--locked", "1,2", "--lengths", "0.3,0.3,0.3", "--phi", "0,1"], "--lengths: expected 4"),
        (
            vec!["fk", "--locked", "1,2", "--lengths", "0.3,0.3,0.3,-1", "--phi", "0,1"],
            "--lengths: value 4 must be a positive length",
        ),
        (
            vec!["fk", "--locked", "1,2", "--lengths", "0.3,0.3,0.3,0.3", "--phi", "nan,1"],
            "--phi: value 1 ('nan') is not a finite number",
        ),
    ] {
        let out = rbrps(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1);
    }
}
