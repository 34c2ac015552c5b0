//! `rbrps plan --from P --to P`: query a roadmap (built on the spot when none is given) and write the plan.

use super::files::{Chosen, Files};
use super::load::LoadArgs;
use super::maneuver::named;
use super::maneuver::{ManeuverArgs, reachable_pose};
use super::output::{emit, note};
use super::record::{Finished, RecordArgs};
use super::roadmap::{bad_option, build_with_progress};
use super::{Cli, CliResult, Failure};
use anyhow::anyhow;
use rbrps::kinematics::{Load, Pose};
use rbrps::maneuver::Named;
use rbrps::model::RobotModel;
use rbrps::plan::Plan;
use rbrps::plan::describe::default_goal;
use rbrps::rig::maestro::{RigFile, switch_timing};
use rbrps::roadmap::{
    BuildOptions, DEFAULT_MIN_MARGIN, Neighbours, Objective, QueryError, QueryOptions, Roadmap, Route,
    SimplifyOptions, SwitchTiming, check_size, query,
};
use rbrps::viz::{self, UrdfScene};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Duration;

#[derive(Debug, clap::Args)]
pub struct PlanArgs {
    /// Start pose x,y,z,roll,pitch,yaw [default: the model's home pose].
    #[arg(long, value_name = "P", allow_hyphen_values = true, conflicts_with = "from_rig")]
    pub from: Option<String>,
    /// Start where the rig stands: the pose a running controller reports (`rbrps rig status`), e.g. after
    /// a stop or a reset. Takes --rig-name, --ipc-prefix, --ipc-root.
    #[arg(long)]
    pub from_rig: bool,
    #[command(flatten)]
    pub link: super::link::LinkArgs,
    /// Goal pose x,y,z,roll,pitch,yaw [default: home + 0.03,0.025,0.002,-0.02,0.03,0.04].
    #[arg(long, value_name = "P", allow_hyphen_values = true)]
    pub to: Option<String>,
    /// A roadmap written by `rbrps roadmap build --out`; without it the paper-scale roadmap is built first.
    #[arg(long, value_name = "FILE")]
    pub roadmap: Option<PathBuf>,
    /// Samples of the roadmap built when none is given.
    #[arg(long, default_value_t = BuildOptions::PAPER_SAMPLES)]
    pub samples: usize,
    /// Seed of the roadmap built when none is given.
    #[arg(long, default_value_t = BuildOptions::DEFAULT_SEED)]
    pub seed: u64,
    /// Build the roadmap afresh and write nothing to the roadmap cache ($XDG_CACHE_HOME/rbrps, else
    /// ~/.cache/rbrps), where a roadmap built before for the same robot and options is otherwise read back.
    #[arg(long)]
    pub no_cache: bool,
    /// Where to write the plan.
    #[arg(long, value_name = "FILE", default_value = "plan.json")]
    pub out: PathBuf,
    /// Do not write the default recording (recordings/plan.rrd, written when no other recording option is
    /// given, --out is plan.json and a recordings/ directory is here).
    #[arg(long, conflicts_with_all = ["record", "spawn", "connect"])]
    pub no_record: bool,
    #[command(flatten)]
    pub objective: ObjectiveArgs,
    #[command(flatten)]
    pub maneuver: ManeuverArgs,
    #[command(flatten)]
    pub load: LoadArgs,
    #[command(flatten)]
    pub recording: RecordArgs,
}

/// What the plan is chosen by.
#[derive(Debug, Clone, clap::Args)]
pub struct ObjectiveArgs {
    /// `safe`: the fewest pair switches, then the shortest duration, with every maneuver's path margin at
    /// least --min-margin (the default); `time`: the shortest duration (driving + lock steps); `switches`: the
    /// fewest pair switches, then time; `margin`: the largest smallest margin, then time; `paper`: the paper's
    /// sum of 1/n (Dijkstra only); `force`: the smallest peak use of the actuators' and brakes' ratings, then
    /// as `safe`.
    #[arg(long, default_value_t = Objective::default(), value_parser = named::<Objective>())]
    pub objective: Objective,
    /// The margin floor of `--objective safe`: the smallest inverse condition number every maneuver must keep.
    #[arg(long, value_name = "X", default_value_t = DEFAULT_MIN_MARGIN)]
    pub min_margin: f64,
    /// Time budget of the path simplification (shortcuts through the route), milliseconds; 0 turns it off.
    #[arg(long, value_name = "MS", default_value_t = SimplifyOptions::default().budget.as_millis() as u64)]
    pub simplify_ms: u64,
    /// Price the pair switches with this rig file's brake and settle times (planning for the servo card)
    /// instead of the simulated rig's.
    #[arg(long, value_name = "FILE")]
    pub rig: Option<PathBuf>,
}

impl ObjectiveArgs {
    /// The query's objective, margin floor, timing and simplification budget.
    pub fn apply(&self, model: &RobotModel, q: QueryOptions) -> Result<QueryOptions, Failure> {
        let timing = match &self.rig {
            // The simulated rig's controller (`rbrps controller --sim`) prices a lock step so.
            None => SwitchTiming::default(),
            Some(path) => rig_timing(model, path)?,
        };
        let q = QueryOptions {
            objective: self.objective,
            min_margin: self.min_margin,
            timing,
            simplify: SimplifyOptions { budget: Duration::from_millis(self.simplify_ms) },
            ..q
        };
        q.check().map_err(|e| bad_option(e, ""))?;
        Ok(q)
    }
}

/// A lock step priced with the rig file's timings (`--rig`).
fn rig_timing(model: &RobotModel, path: &Path) -> Result<SwitchTiming, Failure> {
    let rig = RigFile::load(path).map_err(|e| Failure::input(anyhow!("--rig: {e}")))?;
    switch_timing(&rig, model).map_err(|e| Failure::input(anyhow!("--rig {}: {e}", path.display())))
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
/// in the repository) also writes `recordings/plan.rrd` unless recording options (or `--no-record`) were
/// given; the path, when it is that default.
fn default_recording(args: &PlanArgs) -> Option<PathBuf> {
    let r = &args.recording;
    let default = !r.wanted() && !args.no_record && args.out == Path::new("plan.json");
    (default && Path::new("recordings").is_dir()).then(|| PathBuf::from("recordings/plan.rrd"))
}

/// How to do without the default recording.
const SKIP_RECORDING: &str = "it is written because a recordings/ directory is here: --no-record skips it, \
                              --record FILE writes it elsewhere";

/// The paper-scale roadmap `plan` builds when no --roadmap is given: from the roadmap cache unless
/// `no_cache` (a cache problem is one warning, never a failure).
pub fn built_roadmap(model: &RobotModel, opts: &BuildOptions, no_cache: bool) -> Result<Roadmap, Failure> {
    let cache = if no_cache { None } else { rbrps::cache::RoadmapCache::user() };
    let Some(cache) = cache else { return build_with_progress(model, opts) };
    let cached = cache.get_or_build(&model.hash(), opts, || build_with_progress(model, opts))?;
    if let Some(w) = &cached.warning {
        note(format_args!("warning: {w}"));
    }
    Ok(cached.roadmap)
}

/// A query error as the command's failure: bad input where the query's options or poses are at fault.
fn query_failure(e: QueryError) -> Failure {
    match e {
        QueryError::OutOfReach { .. } => Failure::input(e),
        QueryError::OptionMismatch { option, ref roadmap, .. } => Failure::input(anyhow!(
            "--{option}: {e}; give --{option} {roadmap}, or build a roadmap with the --{option} wanted"
        )),
        QueryError::NoPath { .. } => Failure::task(e),
        QueryError::Overload { .. } => {
            let hint = "a lighter --payload, a higher --max-use, or poses nearer each other";
            Failure::task(anyhow!("{e}; try {hint}"))
        }
    }
}

/// `--from` and `--to`, or their defaults around the model's home.
fn poses(model: &RobotModel, args: &PlanArgs) -> Result<(Pose, Pose), Failure> {
    let text = |p: [f64; 6]| p.map(|v| v.to_string()).join(",");
    let from = match (args.from_rig, &args.from) {
        (true, _) => super::link::rig_start_pose(model, &args.link, false)?,
        (false, from) => {
            reachable_pose(model, "--from", from.as_deref().unwrap_or(&text(model.home.to_array())))?
        }
    };
    let to = reachable_pose(model, "--to", args.to.as_deref().unwrap_or(&text(default_goal(model))))?;
    Ok((from, to))
}

pub fn run(cli: &Cli, model: &RobotModel, args: &PlanArgs) -> CliResult {
    let (from, to) = poses(model, args)?;
    let maneuver = args.maneuver.options()?;
    let by_default = default_recording(args);
    let mut recording = args.recording.clone();
    recording.record = recording.record.or_else(|| by_default.clone());
    recording.check()?;
    let mut outputs = Files::new()
        .input("--urdf", cli.urdf.as_deref())
        .input("--roadmap", args.roadmap.as_deref())
        .input("--rig", args.objective.rig.as_deref())
        .output("--out", Some(&args.out))
        .output("--record", args.recording.record.as_deref())
        .default_recording(by_default.as_deref(), SKIP_RECORDING)
        .check(cli.json)?;
    let scene = recording.scene(model)?;
    let query_opts = args.objective.apply(model, QueryOptions { maneuver, ..Default::default() })?;
    let query_opts = query_opts.with_load(args.load.load()?, args.load.max_use()?);
    if args.roadmap.is_none() {
        let larger = "for a larger roadmap build one with `rbrps roadmap build --neighbours k=10 --samples N \
                      --out FILE` and give it with --roadmap FILE";
        check_size(args.samples, Neighbours::All).map_err(|e| bad_option(e, larger))?;
    }
    let roadmap = match &args.roadmap {
        Some(path) => super::roadmap::load(model, "--roadmap", path)?,
        None => {
            let opts = BuildOptions {
                samples: args.samples,
                seed: args.seed,
                maneuver,
                ..BuildOptions::paper(model)
            };
            built_roadmap(model, &opts, args.no_cache)?
        }
    };
    let route = match query(model, &roadmap, &from, &to, &query_opts).map_err(query_failure) {
        Ok(r) => r,
        Err(f) if f.code == 1 && cli.json => {
            let json = PlanJson { found: false, plan: None, cost: None, out: None, recording: None };
            emit(true, &json, String::new)?;
            return Err(f);
        }
        Err(f) => return Err(f),
    };
    let plan = checked_plan(model, &from, &to, &route)?;
    if !route.floor_met {
        note(format_args!(
            "warning: no plan keeps every maneuver's margin at {} (--min-margin); this one keeps {:.4}, the \
             largest any plan through the roadmap keeps",
            query_opts.min_margin,
            route.margin_achieved.unwrap_or(0.0)
        ));
    }
    // Recorded after planning (the planner never waits on the viewer or the file), to a temporary file that
    // is moved into place only once the plan is written: a failing command leaves neither.
    let recording = match &scene {
        Some(scene) => {
            let file = outputs.take("--record");
            record(model, (&recording, file), scene, (&roadmap, &route), &plan)?
        }
        None => None,
    };
    let out = outputs.take("--out").expect("--out is always checked");
    out.write("plan", plan.to_json().as_bytes())?;
    let recording = recording.map(Finished::commit).transpose()?.flatten();
    let json = PlanJson {
        found: true,
        cost: Some(plan.cost),
        out: Some(args.out.display().to_string()),
        plan: Some(plan),
        recording: recording.map(|p| p.display().to_string()),
    };
    emit(cli.json, &json, || text(model, &json))
}

/// A plan from `from` to `to` with every planning option at its default but the objective and the load (the
/// roadmap built on the spot, as `rbrps plan` does without --roadmap): `execute --replan`'s.
pub fn plan_between(
    model: &RobotModel,
    from: &Pose,
    to: &Pose,
    (objective, load): (&str, Load),
) -> Result<Plan, Failure> {
    let objective = Objective::from_name(objective).ok_or_else(|| {
        Failure::input(anyhow!("the plan's objective '{objective}' is not one of {}", Objective::names()))
    })?;
    let query_opts = QueryOptions { objective, ..Default::default() }.with_load(load, 1.0);
    let roadmap = built_roadmap(model, &BuildOptions::paper(model), false)?;
    let route = query(model, &roadmap, from, to, &query_opts).map_err(query_failure)?;
    checked_plan(model, from, to, &route)
}

/// The plan of a route, checked as `execute` checks it before the first command: a plan the planner writes
/// is one the executor runs.
fn checked_plan(model: &RobotModel, from: &Pose, to: &Pose, route: &Route) -> Result<Plan, Failure> {
    Plan::checked_from_route(model, from, to, route).map_err(|e| {
        Failure::task(anyhow!("the plan found fails the check `rbrps execute` makes ({e}); plan again"))
    })
}

/// Logs the robot, the roadmap with the route, the plan played back, and the singularity maps.
fn record(
    model: &RobotModel,
    (args, file): (&RecordArgs, Option<Chosen>),
    scene: &UrdfScene,
    planned: (&Roadmap, &Route),
    plan: &Plan,
) -> Result<Option<Finished>, Failure> {
    let Some(recorder) = args.open("rbrps plan", viz::plan_blueprint(model), file)? else { return Ok(None) };
    viz::log_planning(&recorder.rec, model, scene, planned, plan).map_err(Failure::task)?;
    recorder.finish().map(Some)
}

fn text(model: &RobotModel, j: &PlanJson) -> String {
    let Some(plan) = &j.plan else { return String::new() };
    let mut s = plan.describe(model);
    s += &format!("written to {}\n", j.out.as_deref().unwrap_or("-"));
    if let Some(r) = &j.recording {
        s += &format!("recording written to {r} (open it with `rerun {r}`)\n");
    }
    s
}
