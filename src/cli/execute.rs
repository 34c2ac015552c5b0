//! `rbrps execute PLAN.json`: reads and checks a plan, turns it into a trajectory at the actuator speed
//! limits, streams it to a running controller through the executor with a progress bar on standard error,
//! and reports the final pose error. Knows the command line and the terminal; the conversion is
//! [`rbrps::executor::trajectory_from_plan`], the link and the safe switching are the executor's and the
//! controller's.

use super::controller::LinkArgs;
use super::output::{emit, list};
use super::record::{RecordArgs, Recorder};
use super::{Cli, CliResult, Failure};
use anyhow::{Context, anyhow};
use indicatif::{ProgressBar, ProgressStyle};
use rbrps::executor::{
    ExecutionReport, Executor, ExecutorError, ExecutorOptions, Progress, pose_by_fk, trajectory_from_plan,
};
use rbrps::ipc::State;
use rbrps::ipc::payload::Mode;
use rbrps::ipc::payload::fault;
use rbrps::kinematics::{LockedPair, Pose};
use rbrps::model::RobotModel;
use rbrps::plan::{Plan, Step};
use rbrps::viz::{LiveLog, Observation, UrdfScene, execution_blueprint};
use serde::Serialize;
use std::path::Path;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Largest difference, metres, between the measured lengths and the plan's start lengths.
const START_MISMATCH: f64 = 1e-3;

#[derive(Debug, clap::Args)]
pub struct ExecuteArgs {
    /// The plan file (`rbrps plan --out`).
    #[arg(value_name = "PLAN.json")]
    pub plan: PathBuf,
    /// The controller counts as gone after this long without a new heartbeat, ms.
    #[arg(long, default_value_t = 100)]
    pub heartbeat_ms: u64,
    /// How long to wait for a controller to answer, ms.
    #[arg(long, default_value_t = 1000)]
    pub connect_ms: u64,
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
    final_pose: Option<[f64; 6]>,
    /// "controller" (the pose the controller reports) or "forward kinematics" (from the measured lengths).
    pose_source: Option<&'static str>,
    pose_error_m: Option<f64>,
    pose_error_rad: Option<f64>,
    max_length_error_m: Option<f64>,
    /// Setpoints the controller had to slow to the speed limit.
    ramped: Option<u64>,
    faults: Vec<&'static str>,
    error: Option<String>,
    /// Where the recording was written (with `--record`).
    recording: Option<String>,
}

pub fn run(cli: &Cli, model: &RobotModel, args: &ExecuteArgs) -> CliResult {
    let plan = load_plan(&args.plan)?;
    check_robot(&plan, model, &args.plan)?;
    let trajectory = trajectory_from_plan(model, &plan)
        .map_err(|e| Failure::input(anyhow!("{}: {e}", args.plan.display())))?;
    let settings = args.link.settings();
    settings.config().map_err(Failure::input)?;
    let mut options = ExecutorOptions::new(settings);
    options.heartbeat_timeout = Duration::from_millis(args.heartbeat_ms.max(1));
    options.connect_timeout = Duration::from_millis(args.connect_ms);
    args.recording.check()?;
    let scene = args.recording.scene(model)?;
    let mut exec = connect(options)?;
    check_at_start(exec.state(), &plan)?;
    let mut live = match scene {
        Some(scene) => Live::open(&args.recording, model, scene, &plan)?,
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
    let mut json = ExecuteJson {
        steps: plan.steps.len(),
        duration_s: since.elapsed().as_secs_f64(),
        ..Default::default()
    };
    if let Some(mut l) = live {
        // The state that ended the run (a FAULT, say) never reached the observer: log it too.
        let state = *exec.state();
        l.observe(since, &Progress { item: done, t_s: 0.0, planned: state.targets, state });
        let (text, ok) = match &outcome {
            Ok(_) => ("plan completed".to_string(), true),
            Err(e) => (format!("stopped after {done} of {} steps: {e}", plan.steps.len()), false),
        };
        json.recording = l.finish(since, &text, ok)?;
    }
    match outcome {
        Ok(report) => {
            finished(model, &plan, &report, &mut json);
            emit(cli.json, &json, || text(&json));
            Ok(())
        }
        Err(e) => {
            let bits = match e {
                ExecutorError::ControllerFault { faults } => faults,
                _ => exec.state().faults,
            };
            json.steps_done = done;
            json.faults = fault::names(bits);
            json.error = Some(e.to_string());
            if cli.json {
                emit(true, &json, String::new);
            }
            Err(Failure::task(anyhow!("after {done} of {} steps: {e}", plan.steps.len())))
        }
    }
}

/// Reads and parses a plan file; every error names the file.
fn load_plan(path: &Path) -> Result<Plan, Failure> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read the plan", path.display()))
        .map_err(Failure::input)?;
    Plan::from_json(&text).map_err(|e| Failure::input(anyhow!("{}: {e}", path.display())))
}

/// A plan made for another robot would drive this one along paths nobody checked.
fn check_robot(plan: &Plan, model: &RobotModel, path: &Path) -> Result<(), Failure> {
    let current = model.hash();
    match &plan.model_hash {
        Some(h) if *h != current => Err(Failure::input(anyhow!(
            "{}: made for another robot (model hash {}…, this one {}…): plan again for this robot, or give \
             execute the --urdf the plan was made with",
            path.display(),
            &h[..12.min(h.len())],
            &current[..12]
        ))),
        _ => Ok(()),
    }
}

fn connect(options: ExecutorOptions) -> Result<Executor, Failure> {
    let rig = options.ipc.rig.clone();
    Executor::connect(options).map_err(|e| match e {
        ExecutorError::NoController { .. } => Failure::task(anyhow!(
            "no controller answering on rbrps/{rig}/state; start `rbrps controller --sim` first"
        )),
        e => Failure::task(e),
    })
}

/// The plan starts where the rig is, or it would drive along other paths than planned.
fn check_at_start(state: &State, plan: &Plan) -> Result<(), Failure> {
    let off = (0..4).map(|k| (state.lengths[k] - plan.start.lengths[k]).abs()).fold(0.0, f64::max);
    if off <= START_MISMATCH {
        return Ok(());
    }
    let hint = if state.pose.iter().all(|v| v.is_finite()) {
        format!("; plan from the rig's pose: rbrps plan --from {}", list(&state.pose, 5).replace(' ', ""))
    } else {
        String::new()
    };
    Err(Failure::task(anyhow!(
        "the rig is not at the plan's start: the leg lengths differ by up to {:.2} mm (measured {} m){hint}",
        off * 1e3,
        list(&state.lengths, 4)
    )))
}

fn progress_bar(plan: &Plan) -> ProgressBar {
    let bar = ProgressBar::new(plan.steps.len() as u64);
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
    bar.set_message(plan.steps.get(p.item).map_or("arriving".into(), step_text));
}

fn step_text(step: &Step) -> String {
    match step {
        Step::Lock { lock } => format!("lock legs {},{}", lock[0], lock[1]),
        Step::Drive { drive } => format!("drive to {} m", list(&drive.lengths, 4)),
    }
}

/// Fills in the final pose and its errors.
fn finished(model: &RobotModel, plan: &Plan, report: &ExecutionReport, json: &mut ExecuteJson) {
    let state = &report.final_state;
    json.completed = true;
    json.steps_done = plan.steps.len();
    json.max_length_error_m = Some(report.max_length_error);
    json.ramped = Some(report.ramped);
    json.faults = fault::names(state.faults);
    let measured = if state.pose.iter().all(|v| v.is_finite()) {
        Some((Pose::from_array(state.pose), "controller"))
    } else {
        pose_by_fk(model, plan, &state.lengths).map(|p| (p, "forward kinematics"))
    };
    if let Some((pose, source)) = measured {
        let goal = Pose::from_array(plan.goal.pose);
        json.final_pose = Some(pose.to_array());
        json.pose_source = Some(source);
        json.pose_error_m = Some((pose.translation - goal.translation).norm());
        json.pose_error_rad = Some(pose.angle_to(&goal));
    }
}

fn text(j: &ExecuteJson) -> String {
    let pose = match (j.pose_error_m, j.pose_error_rad, j.pose_source) {
        (Some(m), Some(r), Some(src)) => {
            format!("final pose error {:.2e} mm, {:.2e} mrad ({src})", m * 1e3, r * 1e3)
        }
        _ => "final pose unknown (forward kinematics did not converge)".into(),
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
        model: &RobotModel,
        scene: UrdfScene,
        plan: &Plan,
    ) -> Result<Option<Self>, Failure> {
        let Some(recorder) = args.open("rbrps execute", execution_blueprint(model))? else { return Ok(None) };
        let log = LiveLog::start(&recorder.rec, model, scene, Pose::from_array(plan.start.pose))
            .map_err(|e| Failure::task(anyhow!("cannot start the recording: {e}")))?;
        Ok(Some(Self { recorder, log, failed: false }))
    }

    fn observe(&mut self, since: Instant, p: &Progress) {
        if self.failed {
            return;
        }
        let obs = observation(since.elapsed().as_secs_f64(), p);
        if let Err(e) = self.log.observe(&self.recorder.rec, &obs) {
            eprintln!("execute: the recording stopped ({e}); the plan goes on");
            self.failed = true;
        }
    }

    fn finish(self, since: Instant, text: &str, ok: bool) -> Result<Option<String>, Failure> {
        let _ = self.log.finish(&self.recorder.rec, since.elapsed().as_secs_f64(), text, ok);
        Ok(self.recorder.finish()?.map(|p| p.display().to_string()))
    }
}

/// The controller's state as the live log sees it.
fn observation(t_s: f64, p: &Progress) -> Observation {
    let s = &p.state;
    let [i, j] = s.pair.map(usize::from);
    Observation {
        t_s,
        planned: p.planned,
        measured: s.lengths,
        released: s.brakes_released.map(|b| b != 0),
        pair: LockedPair::new(i.wrapping_sub(1), j.wrapping_sub(1)),
        mode: (s.mode, Mode::from_code(s.mode).map_or("?", Mode::name)),
        faults: (s.faults, fault::names(s.faults)),
        pose: s.pose.iter().all(|v| v.is_finite()).then(|| Pose::from_array(s.pose)),
    }
}
