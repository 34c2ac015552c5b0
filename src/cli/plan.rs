//! `rbrps plan --from P --to P`: query a roadmap (built on the spot when none is given) and write the plan.

use super::args::check_output;
use super::maneuver::{ManeuverArgs, reachable_pose};
use super::output::{emit, list};
use super::record::RecordArgs;
use super::roadmap::{build_with_progress, check_samples};
use super::{Cli, CliResult, Failure};
use anyhow::{Context, anyhow};
use rbrps::kinematics::{LockedPair, Pose};
use rbrps::model::RobotModel;
use rbrps::plan::{Plan, Step};
use rbrps::roadmap::{
    BuildOptions, QueryError, QueryOptions, Roadmap, RoadmapFileError, Route, from_json, query,
};
use rbrps::viz::{self, GridSpec, UrdfScene};
use serde::Serialize;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// The default goal of `rbrps plan`, as an offset from the model's home pose (the default start, where a
/// fresh controller starts): `0.03,0.025,0.302,-0.02,0.03,0.04` for the built-in robot.
pub const DEFAULT_TO_OFFSET: [f64; 6] = [0.03, 0.025, 0.002, -0.02, 0.03, 0.04];

#[derive(Debug, clap::Args)]
pub struct PlanArgs {
    /// Start pose x,y,z,roll,pitch,yaw [default: the model's home pose].
    #[arg(long, value_name = "P", allow_hyphen_values = true)]
    pub from: Option<String>,
    /// Goal pose x,y,z,roll,pitch,yaw [default: home + 0.03,0.025,0.002,-0.02,0.03,0.04].
    #[arg(long, value_name = "P", allow_hyphen_values = true)]
    pub to: Option<String>,
    /// A roadmap written by `rbrps roadmap build --out`; without it the paper-scale roadmap is built first.
    #[arg(long, value_name = "FILE")]
    pub roadmap: Option<PathBuf>,
    /// Samples of the roadmap built when none is given.
    #[arg(long, default_value_t = 100)]
    pub samples: usize,
    /// Seed of the roadmap built when none is given.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Where to write the plan.
    #[arg(long, value_name = "FILE", default_value = "plan.json")]
    pub out: PathBuf,
    #[command(flatten)]
    pub maneuver: ManeuverArgs,
    #[command(flatten)]
    pub recording: RecordArgs,
}

#[derive(Serialize)]
struct PlanJson {
    found: bool,
    plan: Option<Plan>,
    cost: Option<f64>,
    out: Option<String>,
    /// Where the recording was written (with `--record`).
    #[serde(skip_serializing_if = "Option::is_none")]
    recording: Option<String>,
}

/// The main job (`rbrps plan` with the default `--out plan.json`, run where a `recordings/` folder exists, as
/// in the repository) also writes `recordings/plan.rrd` unless recording options were given.
fn default_recording(args: &PlanArgs) -> RecordArgs {
    let mut r = args.recording.clone();
    if !r.wanted() && args.out == Path::new("plan.json") && Path::new("recordings").is_dir() {
        r.record = Some(PathBuf::from("recordings/plan.rrd"));
    }
    r
}

/// Reads a roadmap file for `model`.
pub fn load_roadmap(model: &RobotModel, path: &Path) -> Result<Roadmap, Failure> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read the roadmap", path.display()))
        .map_err(Failure::input)?;
    from_json(&text, &model.hash()).map_err(|e| {
        let hint = match e {
            RoadmapFileError::OtherModel { .. } => {
                "`rbrps roadmap build --urdf FILE --out ROADMAP` builds one for the robot in FILE, or give \
                 the --urdf it was built with"
            }
            _ => {
                "give a file written by `rbrps roadmap build --out FILE`, or leave --roadmap out to build one"
            }
        };
        Failure::input(anyhow!("{}: {e}; {hint}", path.display()))
    })
}

/// `--from` and `--to`, or their defaults around the model's home.
fn poses(model: &RobotModel, args: &PlanArgs) -> Result<(Pose, Pose), Failure> {
    let home = model.home.to_array();
    let default_to = std::array::from_fn::<f64, 6, _>(|k| home[k] + DEFAULT_TO_OFFSET[k]);
    let text = |p: [f64; 6]| p.map(|v| v.to_string()).join(",");
    let from = reachable_pose(model, "--from", args.from.as_deref().unwrap_or(&text(home)))?;
    let to = reachable_pose(model, "--to", args.to.as_deref().unwrap_or(&text(default_to)))?;
    Ok((from, to))
}

pub fn run(cli: &Cli, model: &RobotModel, args: &PlanArgs) -> CliResult {
    let (from, to) = poses(model, args)?;
    let maneuver = args.maneuver.options()?;
    args.recording.check()?;
    let record_args = default_recording(args);
    let scene = record_args.scene(model)?;
    check_output("--out", &args.out)?;
    if args.roadmap.is_none() {
        check_samples(args.samples)?;
    }
    let roadmap = match &args.roadmap {
        Some(path) => load_roadmap(model, path)?,
        None => {
            let opts = BuildOptions {
                samples: args.samples,
                seed: args.seed,
                maneuver,
                ..BuildOptions::paper(model)
            };
            build_with_progress(model, &opts)?
        }
    };
    let route = match query(model, &roadmap, &from, &to, &QueryOptions { maneuver, ..Default::default() }) {
        Ok(r) => r,
        Err(e @ QueryError::OutOfReach { .. }) => return Err(Failure::input(e)),
        Err(e) => {
            if cli.json {
                let json = PlanJson { found: false, plan: None, cost: None, out: None, recording: None };
                emit(true, &json, String::new);
            }
            return Err(Failure::task(e));
        }
    };
    let plan = Plan::from_route(model, &from, &to, &route);
    rbrps::fsutil::write_atomic(&args.out, plan.to_json().as_bytes())
        .with_context(|| format!("cannot write the plan to {}", args.out.display()))
        .map_err(Failure::input)?;
    // Recorded after planning: the planner never waits on the viewer or the file.
    let recording = match scene {
        Some(scene) => record(model, &record_args, &scene, &roadmap, &route, &plan)?,
        None => None,
    };
    let json = PlanJson {
        found: true,
        cost: Some(plan.cost),
        out: Some(args.out.display().to_string()),
        plan: Some(plan),
        recording: recording.map(|p| p.display().to_string()),
    };
    emit(cli.json, &json, || text(&json));
    Ok(())
}

/// Logs the robot, the roadmap with the route, and the plan played back.
fn record(
    model: &RobotModel,
    args: &RecordArgs,
    scene: &UrdfScene,
    roadmap: &Roadmap,
    route: &Route,
    plan: &Plan,
) -> Result<Option<PathBuf>, Failure> {
    let Some(recorder) = args.open("rbrps plan", viz::plan_blueprint(model))? else { return Ok(None) };
    let rec = &recorder.rec;
    let trajectory = viz::simulate(model, plan).map_err(Failure::task)?;
    viz::log_robot(rec, model, scene).map_err(Failure::task)?;
    viz::log_roadmap(rec, model, roadmap, Some(route)).map_err(Failure::task)?;
    viz::log_plan(rec, model, scene, &trajectory).map_err(Failure::task)?;
    // The singularity landscape at the start's height and orientation, for every pair.
    let s = plan.start.pose;
    let h = model.home.translation;
    let spec =
        GridSpec { centre: [h.x, h.y], half_width: 0.1, z: s[2], rpy: [s[3], s[4], s[5]], resolution: 61 };
    let maps = viz::singularity_maps(model, &spec, &LockedPair::ALL);
    viz::log_singularity_maps(rec, model, &[(spec, maps)]).map_err(Failure::task)?;
    recorder.finish()
}

fn text(j: &PlanJson) -> String {
    let mut s = String::new();
    let Some(plan) = &j.plan else { return s };
    let _ = writeln!(s, "plan from {} to {}", list(&plan.start.pose, 3), list(&plan.goal.pose, 3));
    for (k, step) in plan.steps.iter().enumerate() {
        let _ = match step {
            Step::Lock { lock } => {
                writeln!(s, "{:>3}. lock legs {},{} (release the others)", k + 1, lock[0], lock[1])
            }
            Step::Drive { drive } => writeln!(
                s,
                "{:>3}. drive lengths to {} m{} → pose {}",
                k + 1,
                list(&drive.lengths, 4),
                drive.duration.map_or(String::new(), |d| format!(" ({d:.2} s)")),
                list(&drive.pose, 4)
            ),
        };
    }
    let _ = writeln!(
        s,
        "cost {:.4}, {} maneuvers, {:.1} s of driving; written to {}",
        plan.cost,
        plan.steps.iter().filter(|s| matches!(s, Step::Lock { .. })).count(),
        plan.duration.unwrap_or(0.0),
        j.out.as_deref().unwrap_or("-")
    );
    if let Some(r) = &j.recording {
        let _ = writeln!(s, "recording written to {r} (open it with `rerun {r}`)");
    }
    s
}
