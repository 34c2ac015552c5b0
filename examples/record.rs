//! Logging to Rerun through the library: the robot drawn from its URDF (as Rerun's URDF importer lays it out)
//! with its joints moved by the kinematics, a small roadmap with the route through it, and the plan played
//! back on the `time` and `step` timelines, with the default blueprint.
//!
//! `cargo run --release --example record [-- OUT.rrd [FILE.urdf]]` (default `example.rrd`, the built-in
//! robot), then `rerun OUT.rrd`. To stream to a running viewer instead, open the stream with
//! `rerun::RecordingStreamBuilder::connect_grpc()`; `rbrps plan --spawn` does the same from the command line.

use rbrps::kinematics::Pose;
use rbrps::model::RobotModel;
use rbrps::plan::Plan;
use rbrps::roadmap::{BuildOptions, QueryOptions, build, query};
use rbrps::viz;
use std::error::Error;
use std::path::{Path, PathBuf};

/// Plans from home to a pose nearby through a roadmap of `samples`, and records all of it to `out`.
fn record(model: &RobotModel, samples: usize, out: &Path) -> Result<Plan, Box<dyn Error>> {
    let h = model.home.to_array();
    let offset = [0.02, -0.015, 0.001, 0.01, -0.02, 0.03];
    let goal = Pose::from_array(std::array::from_fn(|k| h[k] + offset[k]));
    let roadmap = build(model, &BuildOptions { samples, ..BuildOptions::paper(model) }, &|_, _| {})?;
    let route = query(model, &roadmap, &model.home, &goal, &QueryOptions::default())?;
    let plan = Plan::from_route(model, &model.home, &goal, &route);

    // Planning is done: only now open the stream, so that the planner never waits on the file or a viewer.
    let scene = viz::UrdfScene::new(model)?;
    let rec = rerun::RecordingStreamBuilder::new(viz::APP_ID).save(out)?;
    viz::plan_blueprint(model).send(&rec)?;
    viz::log_robot(&rec, model, &scene)?;
    viz::log_roadmap(&rec, model, &roadmap, Some(&route))?;
    viz::log_plan(&rec, model, &scene, &rbrps::plan::playback::play_back(model, &plan)?)?;
    rec.flush_blocking()?;
    Ok(plan)
}

fn main() -> Result<(), Box<dyn Error>> {
    let mut args = std::env::args().skip(1);
    let out = PathBuf::from(args.next().unwrap_or_else(|| "example.rrd".into()));
    let model = RobotModel::from_urdf_file_or_builtin(args.next())?;
    let plan = record(&model, 30, &out)?;
    println!(
        "{} plan steps recorded to {} (open it with `rerun {}`)",
        plan.steps().len(),
        out.display(),
        out.display()
    );
    Ok(())
}

#[test]
fn the_recording_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("example.rrd");
    let plan = record(&RobotModel::builtin(), 8, &out).expect("a recorded plan");
    assert!(!plan.steps().is_empty());
    assert!(std::fs::metadata(&out).unwrap().len() > 1000, "the file holds the recording");
}
