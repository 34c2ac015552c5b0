//! `rbrps execute PLAN.json`: reads and checks a plan, turns it into a trajectory at the actuator speed
//! limits, streams it to a running controller through the executor with a progress bar on standard error,
//! and reports the final pose error. Knows the command line and the terminal; the conversion is
//! [`rbrps::executor::trajectory_from_plan`], the link and the safe switching are the executor's and the
//! controller's.

use super::args::bounded;
use super::files::{Chosen, Files};
use super::link::{LinkArgs, check_rig_model, connect, no_pose};
use super::output::{emit, list, note};
use super::record::{RecordArgs, Recorder};
use super::{Cli, CliResult, Failure};
use anyhow::anyhow;
use indicatif::{ProgressBar, ProgressStyle};
use rbrps::executor::start::{self, StartError};
use rbrps::executor::{
    ExecutionReport, Executor, ExecutorError, ExecutorOptions, FinalPose, Progress, trajectory_from_plan,
};
use rbrps::fsutil::{FileKind, read_text};
use rbrps::ipc::State;
use rbrps::ipc::client::{ClientError, MAX_HEARTBEAT, MIN_HEARTBEAT};
use rbrps::ipc::payload::fault;
use rbrps::ipc::report::who;
use rbrps::model::RobotModel;
use rbrps::plan::{Plan, PlanError, Step};
use rbrps::viz::{LiveLog, Observation, UrdfScene, execution_blueprint};
use serde::Serialize;
use std::path::Path;
use std::path::PathBuf;
use std::time::{Duration, Instant};

#[derive(Debug, clap::Args)]
pub struct ExecuteArgs {
    /// The plan file (`rbrps plan --out`).
    #[arg(value_name = "PLAN.json")]
    pub plan: PathBuf,
    /// The controller counts as gone after this long without a new heartbeat, ms (20..=10000, and at least
    /// two of the controller's cycles) [default: four cycles, at least 100].
    #[arg(long)]
    pub heartbeat_ms: Option<u64>,
    /// How long to wait for a controller to answer, ms (0..=60000).
    #[arg(long, default_value_t = 1000)]
    pub connect_ms: u64,
    /// When the rig is not at the plan's start (after a stop or a reset), plan again from the pose the rig
    /// reports to the plan's goal (same objective, default planning options) and execute that.
    #[arg(long)]
    pub replan: bool,
    /// Execute a plan made for another robot, or one that names none (no model_hash, as other programs
    /// write them): it is still checked completely against this robot before anything moves.
    #[arg(long)]
    pub any_robot: bool,
    #[command(flatten)]
    pub link: LinkArgs,
    /// Log the run live to Rerun: planned and measured lengths, brakes, mode, faults, the robot.
    #[command(flatten)]
    pub recording: RecordArgs,
}

#[derive(Serialize, Default)]
struct ExecuteJson {
    completed: bool,
    /// Steps in the plan.
    steps: usize,
    /// Steps finished.
    steps_done: usize,
    /// Wall time of the execution, seconds.
    duration_s: f64,
    /// Where the run ended (its four keys, null when unknown).
    #[serde(flatten, serialize_with = "FinalPose::or_nulls")]
    pose: Option<FinalPose>,
    max_length_error_m: Option<f64>,
    /// Setpoints the controller had to slow to the speed limit.
    ramped: Option<u64>,
    faults: Vec<&'static str>,
    error: Option<String>,
    /// Where the recording was written (with `--record`).
    recording: Option<String>,
    /// The pose the plan was made again from (`--replan`, the rig not at the plan's start).
    replanned_from: Option<[f64; 6]>,
}

pub fn run(cli: &Cli, model: &RobotModel, args: &ExecuteArgs) -> CliResult {
    // The client's bounds at any rate (the controller's rate narrows them, once connected).
    let any_rate = MIN_HEARTBEAT.as_millis() as u64..=MAX_HEARTBEAT.as_millis() as u64;
    let heartbeat = args.heartbeat_ms.map(|ms| bounded("--heartbeat-ms", ms, any_rate, " ms")).transpose();
    let connect_ms = bounded("--connect-ms", args.connect_ms, 0..=60_000, " ms");
    let (heartbeat, connect_ms) = (heartbeat.map_err(Failure::input)?, connect_ms.map_err(Failure::input)?);
    args.recording.check()?;
    let mut outputs = Files::new()
        .input("PLAN.json", Some(&args.plan))
        .input("--urdf", cli.urdf.as_deref())
        .output("--record", args.recording.record.as_deref())
        .check(cli.json)?;
    let scene = args.recording.scene(model)?;
    let mut plan = load_plan(&args.plan, model, args.any_robot)?;
    let mut trajectory = trajectory_from_plan(model, &plan);
    let mut options = ExecutorOptions::new(args.link.settings()?);
    options.heartbeat_timeout = heartbeat.map(Duration::from_millis);
    options.connect_timeout = Duration::from_millis(connect_ms);
    let mut json = ExecuteJson { steps: plan.steps().len(), ..Default::default() };
    // A heartbeat time-out too short for the controller's rate is bad input, found once connected.
    let mut exec = match connect_executor(cli, options) {
        Err(f) if f.code == 2 => return Err(f),
        other => other.or_else(|f| failed(cli, &mut json, f))?,
    };
    // From here on every exit is a failed task or success, and with --json prints exactly one object.
    check_rig(exec.state(), model, &args.link.rig_name, &mut json).or_else(|f| failed(cli, &mut json, f))?;
    if args.replan && start::check_at_start(exec.state(), &plan).is_err() {
        plan = replan(model, exec.state(), &plan).or_else(|f| failed(cli, &mut json, f))?;
        trajectory = trajectory_from_plan(model, &plan);
        json.steps = plan.steps().len();
        json.replanned_from = Some(plan.start.pose.to_array());
    }
    let at_start = start::check_at_start(exec.state(), &plan).map_err(|e| start_failure(e, exec.state()));
    at_start.or_else(|f| failed(cli, &mut json, f))?;
    if trajectory.is_empty() {
        return nothing_to_do(cli, model, &plan, exec.state(), &mut json);
    }
    let mut live = match scene {
        Some(scene) => Live::open(&args.recording, outputs.take("--record"), model, scene, &plan)
            .or_else(|f| failed(cli, &mut json, f))?,
        None => None,
    };
    let bar = progress_bar(&plan);
    let mut done = 0;
    let since = Instant::now();
    let outcome = exec.run(&trajectory, &mut |p| {
        observe(&bar, &plan, p, &mut done);
        if let Some(l) = live.as_mut() {
            l.observe(since, p);
        }
    });
    bar.finish_and_clear();
    json.duration_s = since.elapsed().as_secs_f64();
    if let Some(mut l) = live {
        // The state that ended the run (a FAULT, say) never reached the observer: log it too.
        let state = *exec.state();
        l.observe(since, &Progress { item: done, t_s: 0.0, planned: state.targets, state });
        let (text, ok) = match &outcome {
            Ok(_) => ("plan completed".to_string(), true),
            Err(e) => (format!("stopped after {done} of {} steps: {e}", plan.steps().len()), false),
        };
        match l.finish(since, &text, ok) {
            Ok(path) => json.recording = path,
            Err(f) => return failed(cli, &mut json, f),
        }
    }
    match outcome {
        Ok(report) => {
            finished(model, &plan, &report, &mut json);
            emit(cli.json, &json, || text(&json))
        }
        Err(e) => {
            json.steps_done = done;
            json.faults = fault::names(e.faults().unwrap_or(exec.state().faults));
            let what = format!("after {done} of {} steps: {e}{}", plan.steps().len(), what_to_do(&e));
            failed(cli, &mut json, Failure::task(anyhow!(what)))
        }
    }
}

/// A plan without steps (its start is its goal, `Plan::validate` made sure) on a rig at its start: nothing is
/// sent, and the report says where the rig is.
fn nothing_to_do(
    cli: &Cli,
    model: &RobotModel,
    plan: &Plan,
    state: &State,
    json: &mut ExecuteJson,
) -> CliResult {
    note(format_args!(
        "execute: the plan has no steps (its start is its goal) and the rig is there: nothing to send"
    ));
    finished(model, plan, &ExecutionReport::at_rest(state, &plan.goal.lengths), json);
    emit(cli.json, json, || text(json))
}

/// A failed run: with `--json` its one JSON object (with the error) on standard output, then the failure.
fn failed<T>(cli: &Cli, json: &mut ExecuteJson, f: Failure) -> Result<T, Failure> {
    if cli.json {
        json.error.get_or_insert_with(|| format!("{:#}", f.error));
        emit(true, json, String::new)?;
    }
    Err(f)
}

/// What to do about a controller in FAULT: it keeps every brake locked until it is reset.
const AFTER_FAULT: &str = "the controller holds every brake locked until it is reset: clear the cause, then \
                           `rbrps rig reset` and go on from where the rig stands: `rbrps execute --replan \
                           PLAN.json` (or `rbrps plan --from-rig`)";

/// The controller drives this robot, nobody else owns the rig, and it is not in FAULT (it would refuse the
/// first command): said, with what to do, before anything is sent.
fn check_rig(state: &State, model: &RobotModel, rig: &str, json: &mut ExecuteJson) -> CliResult {
    check_rig_model(state, model, rig, "this plan's robot")?;
    start::check_not_owned(state).and_then(|()| start::check_not_in_fault(state)).map_err(|e| {
        if let StartError::InFault { faults } = &e {
            json.faults = faults.names();
        }
        start_failure(e, state)
    })
}

/// Why a run must not start, in the operator's words, with what to do.
fn start_failure(e: StartError, state: &State) -> Failure {
    let what = match e {
        StartError::Owned { owner } => format!(
            "the rig is owned by {}: one executor at a time; wait for it to finish, or stop it (`rbrps rig stop`)",
            who(owner)
        ),
        StartError::InFault { faults } => {
            format!("the controller is in FAULT ({}); {AFTER_FAULT}", faults.names().join(", "))
        }
        StartError::LengthsElsewhere { off_m } => {
            let hint = state.pose().map_or(String::new(), |p| {
                format!(
                    "; plan from the rig's pose: rbrps plan --from {}",
                    list(&p.to_array(), 5).replace(' ', "")
                )
            });
            format!(
                "the rig is not at the plan's start: the leg lengths differ by up to {:.2} mm (measured {} m){hint}",
                off_m * 1e3,
                list(&state.lengths, 4)
            )
        }
        StartError::PoseElsewhere { moved_m, turned_rad } => format!(
            "the rig is not at the plan's start: its leg lengths are, but its pose is {:.2} mm and {:.3}° away \
             (the same lengths, other plane angles of the locked legs); plan from the rig's pose: rbrps plan \
             --from-rig, or rbrps execute --replan",
            moved_m * 1e3,
            turned_rad.to_degrees()
        ),
        e => return Failure::task(e),
    };
    Failure::task(anyhow!(what))
}

/// What the operator does after a failed run: a controller in FAULT keeps every brake locked until it is
/// reset (a new `rbrps execute` finds it in FAULT and fails at once).
fn what_to_do(e: &ExecutorError) -> String {
    match e {
        ExecutorError::ControllerFault { faults } => {
            format!(" ({}); {AFTER_FAULT}", fault::names(*faults).join(", "))
        }
        ExecutorError::Refused { .. } => {
            "; docs/ipc.md lists the refusal codes: check that the plan was made \
                                          for this robot and rig, and plan again from the rig's pose"
                .into()
        }
        ExecutorError::Owned { owner } => {
            format!(" ({}); wait for it to finish, or stop it (`rbrps rig stop`)", who(*owner))
        }
        ExecutorError::Stopped { by } => format!(
            " ({}); `rbrps rig status` shows the rig, `rbrps execute --replan PLAN.json` goes on from where it \
             stands",
            who(*by)
        ),
        ExecutorError::Link(ClientError::ControllerLost { .. }) => {
            "; the controller is gone or stalled: restart `rbrps \
                                                 controller` (its brakes lock on their own), then plan from \
                                                 the rig's pose"
                .into()
        }
        _ => String::new(),
    }
}

/// Reads, parses and checks a plan file completely (its robot, every step by the kinematics, its goal)
/// before anything is sent to the rig; every error names the file.
fn load_plan(path: &Path, model: &RobotModel, any_robot: bool) -> Result<Plan, Failure> {
    let shown = path.display();
    let text = read_text(path, FileKind::Plan).map_err(|e| {
        Failure::input(anyhow!(
            "{shown}: cannot read the plan: {e}; give a file written by `rbrps plan --out FILE`"
        ))
    })?;
    let plan = Plan::from_json(&text).map_err(|e| {
        let hint = match e {
            PlanError::Empty | PlanError::Corrupt { .. } => {
                "; give a file written by `rbrps plan --out FILE`"
            }
            _ => "",
        };
        Failure::input(anyhow!("{shown}: {e}{hint}"))
    })?;
    plan.check_robot(model, any_robot).map_err(|e| {
        let hint = match e {
            PlanError::NoRobot => "plan again with `rbrps plan`, or give --any-robot to execute it on this robot",
            _ => "plan again for this robot, or give execute the --urdf the plan was made with (or --any-robot)",
        };
        Failure::input(anyhow!("{shown}: {e}: {hint}"))
    })?;
    plan.validate(model).map_err(|e| Failure::input(anyhow!("{shown}: {e}")))?;
    Ok(plan)
}

/// The executor on the command line's bounded connection (a hung iceoryx2 ends the process).
fn connect_executor(cli: &Cli, options: ExecutorOptions) -> Result<Executor, Failure> {
    let client = connect(&options.ipc, "executor", &options.client_options(), cli.json)?;
    Ok(Executor::with_client(client, options))
}

/// The plan again, from the pose the rig reports to the old plan's goal, by the old plan's objective.
fn replan(model: &RobotModel, state: &State, old: &Plan) -> Result<Plan, Failure> {
    let Some(from) = state.pose() else {
        let to = list(&old.goal.pose.to_array(), 5).replace(' ', "");
        let then = format!("plan with `rbrps plan --from POSE --to {to}`");
        return Err(Failure::task(anyhow!("--replan: the rig {}", no_pose(state, &then))));
    };
    note(format_args!(
        "execute: the rig is not at the plan's start: planning again from {}",
        list(&state.pose, 4)
    ));
    let objective = old.summary.as_ref().map_or("safe", |s| s.objective.as_str());
    let plan = super::plan::plan_between(model, &from, &old.goal.pose, (objective, old.load()))?;
    plan.validate(model).map_err(|e| Failure::task(anyhow!("--replan: the new plan: {e}")))?;
    Ok(plan)
}

fn progress_bar(plan: &Plan) -> ProgressBar {
    let bar = ProgressBar::new(plan.steps().len() as u64);
    let style = ProgressStyle::with_template("{bar:30} {pos}/{len} steps  {elapsed}  {msg}")
        .expect("a valid template");
    bar.set_style(style);
    bar
}

/// Moves the bar when the executor moves to the next step.
fn observe(bar: &ProgressBar, plan: &Plan, p: &Progress, done: &mut usize) {
    if p.item == *done && bar.position() > 0 {
        return;
    }
    *done = p.item;
    bar.set_position(p.item as u64);
    bar.set_message(plan.steps().get(p.item).map_or("arriving".into(), Step::to_string));
}

/// Fills in the final pose and its errors.
fn finished(model: &RobotModel, plan: &Plan, report: &ExecutionReport, json: &mut ExecuteJson) {
    json.completed = true;
    json.steps_done = plan.steps().len();
    json.max_length_error_m = Some(report.max_length_error);
    json.ramped = Some(report.ramped);
    json.faults = fault::names(report.final_state.faults);
    json.pose = FinalPose::of(model, plan, &report.final_state);
}

fn text(j: &ExecuteJson) -> String {
    let pose = match &j.pose {
        Some(p) => format!(
            "final pose error {:.2e} mm, {:.2e} mrad ({})",
            p.error_m * 1e3,
            p.error_rad * 1e3,
            p.source
        ),
        None => "final pose unknown (forward kinematics did not converge)".into(),
    };
    format!(
        "plan done: {} steps in {:.1} s; {pose}; largest length error {:.2e} mm\n",
        j.steps,
        j.duration_s,
        j.max_length_error_m.unwrap_or(f64::NAN) * 1e3
    )
}

/// The live Rerun log of the run (`--record`, `--spawn`, `--connect`). A logging failure is reported once
/// and never stops the run: the rig matters more than the recording.
struct Live {
    recorder: Recorder,
    log: LiveLog,
    failed: bool,
}

impl Live {
    fn open(
        args: &RecordArgs,
        file: Option<Chosen>,
        model: &RobotModel,
        scene: UrdfScene,
        plan: &Plan,
    ) -> Result<Option<Self>, Failure> {
        let layout = execution_blueprint(model);
        let Some(recorder) = args.open("rbrps execute", layout, file)? else { return Ok(None) };
        let log = LiveLog::start(&recorder.rec, model, scene, (plan.start.pose, plan.load()))
            .map_err(|e| Failure::task(anyhow!("cannot start the recording: {e}")))?;
        Ok(Some(Self { recorder, log, failed: false }))
    }

    fn observe(&mut self, since: Instant, p: &Progress) {
        if self.failed {
            return;
        }
        let obs = observation(since.elapsed().as_secs_f64(), p);
        if let Err(e) = self.log.observe(&self.recorder.rec, &obs) {
            note(format_args!("execute: the recording stopped ({e}); the plan goes on"));
            self.failed = true;
        }
    }

    fn finish(self, since: Instant, text: &str, ok: bool) -> Result<Option<String>, Failure> {
        let _ = self.log.finish(&self.recorder.rec, since.elapsed().as_secs_f64(), text, ok);
        Ok(self.recorder.finish()?.commit()?.map(|p| p.display().to_string()))
    }
}

/// The controller's state as the live log sees it.
fn observation(t_s: f64, p: &Progress) -> Observation {
    let s = &p.state;
    Observation {
        t_s,
        planned: p.planned,
        measured: s.lengths,
        released: s.brakes_released.map(|b| b != 0),
        pair: s.pair(),
        mode: (s.mode, s.mode().map_or("?", |m| m.name())),
        faults: (s.faults, fault::names(s.faults)),
        pose: s.pose(),
    }
}
