//! The roadmap and the plans it gives (paper §IV, SPEC §3–§4): Table II identities, determinism across
//! thread counts, the file format and its errors, and every plan replayed by an independent simulation.

mod common;

use rand::{SeedableRng, rngs::StdRng};
use rbrps::model::RobotModel;
use rbrps::plan::Plan;
use rbrps::roadmap::{
    BuildOptions, QueryOptions, Roadmap, RoadmapFileError, build, from_bytes, options_of, query, to_bytes,
};
use std::sync::OnceLock;

fn model() -> &'static RobotModel {
    static M: OnceLock<RobotModel> = OnceLock::new();
    M.get_or_init(RobotModel::builtin)
}

fn small_options() -> BuildOptions {
    BuildOptions { samples: 24, seed: 3, ..BuildOptions::paper(model()) }
}

fn roadmap() -> &'static Roadmap {
    static R: OnceLock<Roadmap> = OnceLock::new();
    R.get_or_init(|| build(model(), &small_options(), &|_, _| {}).unwrap())
}

#[test]
fn table_ii_identities_hold() {
    let s = roadmap().stats;
    assert_eq!(s.random_configurations, 24);
    assert_eq!(s.possible_direct_connections, 24 * 23 / 2, "all pairs");
    assert_eq!(s.maneuvers_evaluated, 6 * s.evaluated_connections);
    assert!(s.failed_after_intermediate <= s.failed_direct_connections);
    assert!(s.failed_direct_connections <= s.possible_direct_connections);
    assert_eq!(
        s.discarded_joint_limits
            + s.discarded_no_convergence
            + s.discarded_collision
            + s.discarded_overload
            + s.discarded_other,
        s.maneuvers_discarded,
        "each discarded maneuver counts under exactly one reason"
    );
    assert!(s.maneuvers_discarded <= s.maneuvers_evaluated);
    // Every direct success is one edge, every rescued pair two.
    let direct_ok = s.possible_direct_connections - s.failed_direct_connections;
    let rescued = s.failed_direct_connections - s.failed_after_intermediate;
    assert_eq!(s.established_connections, direct_ok + 2 * rescued);
    assert_eq!(s.intermediate_configurations, rescued);
    assert_eq!(roadmap().node_count(), 24 + s.intermediate_configurations);
    // Every valid order of a connection is an edge: up to six per connection, at least one.
    let mut connections: Vec<(usize, usize)> = roadmap().edges().map(|(a, b, _)| (a, b)).collect();
    connections.dedup();
    assert_eq!(connections.len(), s.established_connections);
    assert!(roadmap().edge_count() <= 6 * s.established_connections);
    assert!(s.established_connections > 0);
}

#[test]
fn same_seed_same_roadmap_on_one_and_two_threads() {
    let opts = BuildOptions { samples: 10, seed: 9, ..BuildOptions::paper(model()) };
    let on = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| to_bytes(&build(model(), &opts, &|_, _| {}).unwrap()))
    };
    assert_eq!(on(1), on(2));
    let other = BuildOptions { seed: 10, ..opts };
    assert_ne!(on(2), to_bytes(&build(model(), &other, &|_, _| {}).unwrap()), "the seed matters");
}

#[test]
fn roadmap_file_round_trips() {
    let bytes = to_bytes(roadmap());
    assert!(bytes.starts_with(b"rbrps-roadmap/3\n"));
    let back = from_bytes(&bytes, &model().hash()).unwrap();
    assert_eq!(back.node_count(), roadmap().node_count());
    assert_eq!(back.edge_count(), roadmap().edge_count());
    assert_eq!(back.stats, roadmap().stats);
    assert_eq!(back.options, roadmap().options);
    assert_eq!(options_of(&bytes), Some(roadmap().options));
    // Node poses and every edge to the last bit (the via pose is single precision in memory too).
    assert!(back.nodes().eq(roadmap().nodes()));
    assert!(back.edges().eq(roadmap().edges()));
    assert_eq!(to_bytes(&back), bytes, "written again, the same bytes");
}

#[test]
fn plans_through_a_file_are_the_plans_of_the_roadmap_built() {
    let back = from_bytes(&to_bytes(roadmap()), &model().hash()).unwrap();
    let mut rng = StdRng::seed_from_u64(31);
    let mut compared = 0;
    for _ in 0..4 {
        let (a, b) = (sample(&mut rng), sample(&mut rng));
        for objective in rbrps::roadmap::Objective::ALL {
            let o = QueryOptions {
                objective,
                simplify: rbrps::roadmap::SimplifyOptions { budget: std::time::Duration::from_secs(30) },
                ..QueryOptions::default()
            };
            let plan =
                |r: &Roadmap| query(model(), r, &a, &b, &o).map(|r| Plan::from_route(model(), &a, &b, &r));
            let (Ok(built), Ok(read)) = (plan(roadmap()), plan(&back)) else { continue };
            assert_eq!(built.to_json(), read.to_json(), "{objective}");
            compared += 1;
        }
    }
    assert!(compared >= 12, "only {compared} plans compared");
}

/// The file with its digest made again: what an editor who knows the format writes.
fn resealed(mut bytes: Vec<u8>) -> Vec<u8> {
    use sha2::Digest;
    let n = bytes.len() - 32;
    let digest = sha2::Sha256::digest(&bytes[..n]);
    bytes[n..].copy_from_slice(&digest);
    bytes
}

#[test]
fn bad_roadmap_files_are_refused_each_with_its_reason() {
    let bytes = to_bytes(roadmap());
    let hash = model().hash();
    assert!(matches!(from_bytes(b"garbage", &hash), Err(RoadmapFileError::Corrupt(_))));
    assert!(matches!(from_bytes(&bytes[..bytes.len() / 2], &hash), Err(RoadmapFileError::Damaged(_))));
    assert!(matches!(
        from_bytes(br#"{"format": "rbrps-plan/1", "steps": []}"#, &hash),
        Err(RoadmapFileError::Foreign { .. })
    ));
    let mut other = RobotModel::builtin();
    other.legs[0].stroke.max += 0.01;
    let e = from_bytes(&bytes, &other.hash()).unwrap_err();
    assert!(matches!(e, RoadmapFileError::OtherModel { .. }), "{e}");
    assert!(e.to_string().contains("built for another robot"));
    for old in ["rbrps-roadmap/1", "rbrps-roadmap/2"] {
        let json = format!(r#"{{"format": "{old}", "nodes": []}}"#);
        let e = from_bytes(json.as_bytes(), &hash).unwrap_err();
        assert!(matches!(e, RoadmapFileError::Outdated { .. }), "{e}");
        assert!(e.to_string().contains("rebuild"), "{e}");
    }
    // One byte changed anywhere: the digest says so.
    for at in [20, bytes.len() / 2, bytes.len() - 40, bytes.len() - 1] {
        let mut edited = bytes.clone();
        edited[at] ^= 0x10;
        let e = from_bytes(&edited, &hash).unwrap_err();
        assert!(matches!(e, RoadmapFileError::Damaged(_)), "byte {at}: {e}");
    }
    // Re-sealed after an edit, what does not hold together is refused by the checks behind the digest.
    let mut past = bytes.clone();
    let header_len = u32::from_le_bytes(past[16..20].try_into().unwrap()) as usize;
    let nodes = roadmap().node_count();
    let connections = 20 + header_len + nodes * 97;
    past[connections..connections + 4].copy_from_slice(&99_999u32.to_le_bytes());
    let e = from_bytes(&resealed(past), &hash).unwrap_err();
    assert!(matches!(e, RoadmapFileError::Inconsistent(_)), "edge out of range: {e}");
    let mut unknown = bytes.clone();
    let at = unknown.windows(8).position(|w| w == b"\"robust\"").expect("the via method in the header");
    unknown[at + 4] = b'o';
    let e = from_bytes(&resealed(unknown), &hash).unwrap_err();
    assert!(e.to_string().contains("unknown via method 'robost'"), "{e}");
}

use common::region_pose as sample;

#[test]
fn every_plan_replays_to_the_goal_within_limits() {
    let mut rng = StdRng::seed_from_u64(21);
    let mut planned = 0;
    for _ in 0..6 {
        let (a, b) = (sample(&mut rng), sample(&mut rng));
        let Ok(route) = query(model(), roadmap(), &a, &b, &QueryOptions::default()) else { continue };
        let plan = Plan::from_route(model(), &a, &b, &route);
        let text = plan.to_json();
        common::replay::replay_plan_json(model(), &text);
        // The file reads back as written: the same keys and numbers (angles to the last bits, since a plan
        // holds its poses as rotations).
        let back: serde_json::Value =
            serde_json::from_str(&Plan::from_json(&text).unwrap().to_json()).unwrap();
        assert_same_numbers(&back, &serde_json::from_str(&text).unwrap(), "plan");
        assert_eq!(Plan::from_json(&text).unwrap().steps().len(), plan.steps().len());
        planned += 1;
    }
    assert!(planned >= 4, "only {planned} of 6 queries found a plan");
}

/// The two JSON values have the same shape and every number within 1e-12.
fn assert_same_numbers(a: &serde_json::Value, b: &serde_json::Value, at: &str) {
    use serde_json::Value::{Array, Number, Object};
    match (a, b) {
        (Number(x), Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!((x - y).abs() <= 1e-12 * (1.0 + y.abs()), "{at}: {x} != {y}");
        }
        (Array(x), Array(y)) => {
            assert_eq!(x.len(), y.len(), "{at}");
            for (k, (x, y)) in x.iter().zip(y).enumerate() {
                assert_same_numbers(x, y, &format!("{at}[{k}]"));
            }
        }
        (Object(x), Object(y)) => {
            assert_eq!(x.keys().collect::<Vec<_>>(), y.keys().collect::<Vec<_>>(), "{at}");
            for (k, x) in x {
                assert_same_numbers(x, &y[k], &format!("{at}.{k}"));
            }
        }
        (x, y) => assert_eq!(x, y, "{at}"),
    }
}
