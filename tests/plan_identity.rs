//! The graph search gives the plans it gave before petgraph (issue 30): on the plan-quality benchmark's
//! start/goal pairs (seed 2026, the paper-scale roadmap), under every objective, the plan file's bytes (their
//! SHA-256) are those recorded from the hand-written search of before (`tests/data/plan_digests.txt`).
//! Simplification is off, so that what is compared is the search's route and nothing depends on the time
//! budget. The summary is compared in the form it had then: issue 26 moved the margin a fallback achieved
//! from `margin_floor` (now the floor asked for) to `margin_achieved`, and issue 23 added the plan's load and
//! peaks (left out here), the `force` objective (checked by `tests/plan_objectives.rs`, not here) and the
//! masses and ratings to the model hash (the plan's hash is compared as it was then: the geometry's). The
//! roadmap and the queries check no forces, as then: with issue 23's overload check (the robot's own weight
//! within the ratings) the paper-scale build discards 1,719 maneuvers for overload (16,949 edges instead of
//! 17,021) and the links of the start and the goal are checked too, so 79 of the first 200 plans differ on
//! purpose; what this test holds fixed is the search. `RBRPS_PLAN_PAIRS=200` checks all 200
//! benchmark pairs (CI checks the first 40);
//! `RBRPS_RECORD_PLAN_DIGESTS=1` writes the file anew (only ever from a search known to be right). The file
//! was last recorded from main at 4b970a2 (the hand-written search, in the plan format of issue 26's derived
//! times), with this test less the `margin_achieved` line that commit has no field for.

use rand::{SeedableRng, rngs::StdRng};
use rbrps::model::RobotModel;
use rbrps::plan::Plan;
use rbrps::roadmap::{BuildOptions, Objective, QueryOptions, SamplingBox, SimplifyOptions, build, query};
use sha2::{Digest, Sha256};
use std::time::Duration;

/// The objectives the digests were recorded for, in their order.
const RECORDED: [Objective; 5] =
    [Objective::Paper, Objective::Time, Objective::Switches, Objective::Margin, Objective::Safe];

const DIGESTS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/plan_digests.txt");

/// The model hash as it was before issue 23 added the masses and ratings to it: the geometry, the speeds
/// and home.
fn geometry_hash(model: &RobotModel) -> String {
    let mut h = Sha256::new();
    let mut put = |v: f64| h.update(v.to_le_bytes());
    for leg in &model.legs {
        leg.base_anchor.iter().chain(leg.platform_anchor.iter()).for_each(|v| put(*v));
        leg.lock_axis.iter().for_each(|v| put(*v));
        for v in leg.stroke.to_array().iter().chain(&leg.phi_range).chain(&leg.theta_range) {
            put(*v);
        }
        put(leg.sphere_cone);
        put(leg.radius);
        put(leg.speed);
    }
    model.home.to_array().iter().for_each(|v| put(*v));
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// `pair objective sha256` per line, or `pair objective none` where no route was found.
fn digests(pairs: usize) -> Vec<String> {
    let model = RobotModel::builtin();
    let region = SamplingBox::paper(&model);
    let mut rng = StdRng::seed_from_u64(2026);
    let all: Vec<_> = (0..200).map(|_| (region.draw(&mut rng), region.draw(&mut rng))).collect();
    let mut built = BuildOptions::paper(&model);
    built.maneuver.path.forces = false;
    let roadmap = build(&model, &built, &|_, _| {}).unwrap();
    let mut lines = Vec::new();
    for (k, (a, b)) in all.iter().take(pairs).enumerate() {
        for objective in RECORDED {
            let opts = QueryOptions {
                objective,
                maneuver: built.maneuver,
                simplify: SimplifyOptions { budget: Duration::ZERO },
                ..QueryOptions::default()
            };
            let digest = match query(&model, &roadmap, a, b, &opts) {
                Ok(route) => {
                    let mut plan = Plan::from_route(&model, a, b, &route);
                    plan.model_hash = Some(geometry_hash(&model));
                    if let Some(s) = plan.summary.as_mut() {
                        s.forces = None;
                        if let Some(achieved) = s.margin_achieved.take() {
                            s.margin_floor = Some(achieved);
                        }
                    }
                    let json = plan.to_json();
                    format!("{:x}", Sha256::digest(json.as_bytes()))
                }
                Err(_) => "none".into(),
            };
            lines.push(format!("{k} {objective} {digest}"));
        }
    }
    lines
}

#[test]
fn plans_are_those_of_the_search_before_petgraph() {
    if std::env::var("RBRPS_RECORD_PLAN_DIGESTS").is_ok() {
        std::fs::write(DIGESTS, digests(200).join("\n") + "\n").unwrap();
        return;
    }
    let pairs = std::env::var("RBRPS_PLAN_PAIRS").ok().and_then(|v| v.parse().ok()).unwrap_or(40);
    let recorded = std::fs::read_to_string(DIGESTS).unwrap();
    let recorded: Vec<&str> = recorded.lines().take(pairs * RECORDED.len()).collect();
    let now = digests(pairs);
    assert_eq!(now.len(), recorded.len());
    let differ: Vec<_> = now.iter().zip(&recorded).filter(|(a, b)| a != *b).map(|(a, _)| a).collect();
    assert!(differ.is_empty(), "{} of {} plans differ, first {:?}", differ.len(), now.len(), differ.first());
    assert!(recorded.iter().filter(|l| !l.ends_with("none")).count() > recorded.len() * 9 / 10);
}
