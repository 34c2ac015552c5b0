//! A plan played back: the robot's state at a few dozen instants of every drive, simulated the way the rig
//! moves — the four lengths linear in time, each drive taking [`super::Drive::effective_duration`] (as the
//! executor streams it), the locked legs keeping their `phi`, the platform followed by [`PoseTracker`] (the
//! simulated rig's tracker) from the previous pose — what the recordings draw and the simulated rig
//! repeats — with what the actuators and the locked brakes carry at each instant under the plan's load.
//! Knows plans and kinematics; knows nothing of Rerun, the rig or files.

use super::{Plan, Step};
use crate::kinematics::{Forces, Load, LockedPair, Pose, PoseTracker, leg_states, singularity, statics};
use crate::model::{LEGS, RobotModel};

/// A drive the platform could not be tracked along (the structure cannot follow the lengths there).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("plan step {step}: the platform could not be tracked at {:.0}% of the drive: {reason}", fraction * 100.0)]
pub struct PlaybackError {
    /// The drive, numbered from 1 as in the plan file.
    pub step: usize,
    /// How far along the drive (0–1).
    pub fraction: f64,
    /// Why the tracker gave up.
    pub reason: String,
}

/// Samples recorded per drive (both ends included).
pub const SAMPLES_PER_DRIVE: usize = 40;
/// Largest length change of one leg between two tracker solves (metres).
const MAX_SUBSTEP: f64 = 0.001;

/// The robot at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Seconds since the start of the plan.
    pub time: f64,
    /// The plan step being executed (1-based; 0 = the start, before any step).
    pub step: usize,
    /// The platform pose.
    pub pose: Pose,
    /// The four leg lengths, metres.
    pub lengths: [f64; LEGS],
    /// Absolute `phi` of every leg (the locked legs' stay fixed).
    pub phi: [f64; LEGS],
    /// Which brakes hold (after a lock step: the new pair; during it both pairs hold for an instant).
    pub locked: Option<LockedPair>,
    /// `inv_cond` of the line matrix for the locked pair (the planner's singularity margin).
    pub inv_cond: f64,
    /// The paper's `n` (eq. 25), where it is defined.
    pub n: Option<f64>,
    /// The actuator forces and the locked pair's brake torques under the load (`None` at a singularity, and
    /// while every brake holds: four locked legs share the load in a way the statics cannot tell).
    pub forces: Option<Forces>,
}

/// One plan step as it was played back.
#[derive(Debug, Clone, PartialEq)]
pub struct StepEvent {
    /// 1-based, as in the plan's text output.
    pub step: usize,
    /// When the step starts and ends (s); equal for a lock step.
    pub start: f64,
    /// See `start`.
    pub end: f64,
    /// What happened, as one line: `lock 3,4 then release 1,2`, `drive to the via pose …`.
    pub text: String,
    /// The state at the end of the step.
    pub state: Sample,
}

/// A whole plan played back.
#[derive(Debug, Clone, PartialEq)]
pub struct Playback {
    /// The start state (time 0, step 0), then every drive's samples.
    pub samples: Vec<Sample>,
    /// Every step as it was played back, in order.
    pub events: Vec<StepEvent>,
    /// The via poses (where the locked pair is switched mid-maneuver), with the step that reached them.
    pub via: Vec<(usize, Pose)>,
    /// The plan's driving time (s): [`Plan::drive_time`] (lock steps take no time here).
    pub duration: f64,
    /// What the plan costs, when the plan file says (plans written by rbrps do).
    pub summary: Option<crate::plan::Summary>,
    /// The load the forces are for (the plan's).
    pub load: Load,
}

fn state(
    model: &RobotModel,
    time: f64,
    step: usize,
    pose: &Pose,
    locked: Option<LockedPair>,
    load: &Load,
) -> Sample {
    let legs = leg_states(model, pose);
    let pair = locked.unwrap_or(LockedPair::ALL[0]);
    let s = singularity(model, pose, pair);
    Sample {
        time,
        step,
        pose: *pose,
        lengths: legs.map(|l| l.length),
        phi: legs.map(|l| l.phi),
        locked,
        inv_cond: s.inv_cond,
        n: s.finite_n(),
        forces: locked.and_then(|p| statics(model, pose, p, load).forces().copied()),
    }
}

/// The robot at `pose` at `time`, with `locked` holding, carrying `load` (the live log of an execution).
pub fn sample_at(
    model: &RobotModel,
    time: f64,
    pose: &Pose,
    locked: Option<LockedPair>,
    load: &Load,
) -> Sample {
    state(model, time, 0, pose, locked, load)
}

/// The robot at `pose`, brakes released, at time 0.
pub fn at_rest(model: &RobotModel, pose: &Pose) -> Sample {
    state(model, 0.0, 0, pose, None, &Load::default())
}

/// The start: no brake known yet; the measures refer to the pair that the plan locks first.
fn start_state(model: &RobotModel, plan: &Plan, load: &Load) -> Sample {
    let start = plan.start.pose;
    let first_pair = plan.steps().iter().find_map(|s| match s {
        Step::Lock { lock } => Some(*lock),
        Step::Drive { .. } => None,
    });
    let mut current = state(model, 0.0, 0, &start, None, load);
    let s0 = singularity(model, &start, first_pair.unwrap_or(LockedPair::ALL[0]));
    current.inv_cond = s0.inv_cond;
    current.n = s0.finite_n();
    current
}

/// Plays `plan` back on `model`, carrying the plan's load.
pub fn play_back(model: &RobotModel, plan: &Plan) -> Result<Playback, PlaybackError> {
    let load = plan.load();
    let mut current = start_state(model, plan, &load);
    let mut tracker = PoseTracker::new(model, &current.pose);
    let mut samples = vec![current];
    let mut events = Vec::new();
    let mut via = Vec::new();
    let mut drives = 0usize;
    for (k, step) in plan.steps().iter().enumerate() {
        let number = k + 1;
        match step {
            Step::Lock { lock: pair } => {
                let pair = *pair;
                let text = match current.locked {
                    Some(old) if old != pair => format!("lock legs {pair}, then release legs {old}"),
                    Some(_) => format!("legs {pair} stay locked"),
                    None => format!("lock legs {pair} (the others released)"),
                };
                current = state(model, current.time, number, &current.pose, Some(pair), &load);
                events.push(StepEvent {
                    step: number,
                    start: current.time,
                    end: current.time,
                    text,
                    state: current,
                });
            }
            Step::Drive { drive } => {
                // A Plan locks before its first drive.
                let pair = current.locked.expect("a plan locks a pair before it drives");
                let duration = drive.effective_duration(model, &current.lengths);
                let t0 = current.time;
                let motion = Motion { pair, to: &drive.lengths, duration, step: number };
                let drive_samples = track(model, &mut tracker, &current, &motion, &load)?;
                current = *drive_samples.last().expect("a drive has samples");
                samples.extend(drive_samples);
                let end = drive.pose;
                let is_via = drives.is_multiple_of(2);
                drives += 1;
                if is_via {
                    via.push((number, current.pose));
                }
                let what = if is_via { "the via pose" } else { "the next configuration" };
                let miss = current.pose.distance(&end, model.characteristic_length());
                let mut text = format!(
                    "drive to {what} in {duration:.2} s, legs {pair} locked (lengths {} m)",
                    lengths_text(&drive.lengths)
                );
                if miss > 1e-4 {
                    text.push_str(&format!(
                        "; the tracked pose ends {:.1} mm from the planned one",
                        miss * 1e3
                    ));
                }
                events.push(StepEvent { step: number, start: t0, end: current.time, text, state: current });
            }
        }
    }
    Ok(Playback { duration: current.time, samples, events, via, summary: plan.summary.clone(), load })
}

fn lengths_text(l: &[f64; LEGS]) -> String {
    l.iter().map(|v| format!("{v:.4}")).collect::<Vec<_>>().join(", ")
}

/// One drive as it is played back.
struct Motion<'a> {
    pair: LockedPair,
    to: &'a [f64; LEGS],
    duration: f64,
    step: usize,
}

/// The samples of one drive after `from` (which is not repeated), the platform followed by `tracker` in
/// sub-steps of at most [`MAX_SUBSTEP`] per leg, carrying `load`.
fn track(
    model: &RobotModel,
    tracker: &mut PoseTracker,
    from: &Sample,
    m: &Motion,
    load: &Load,
) -> Result<Vec<Sample>, PlaybackError> {
    let (to, step) = (m.to, m.step);
    let span = (0..LEGS).map(|k| (to[k] - from.lengths[k]).abs()).fold(0.0, f64::max);
    let substeps = ((span / MAX_SUBSTEP / (SAMPLES_PER_DRIVE - 1) as f64).ceil() as usize).max(1);
    let total = (SAMPLES_PER_DRIVE - 1) * substeps;
    let locked_phi = m.pair.locked().map(|k| from.phi[k]);
    let mut out = Vec::with_capacity(SAMPLES_PER_DRIVE - 1);
    for n in 1..=total {
        let s = n as f64 / total as f64;
        let lengths = std::array::from_fn(|k| from.lengths[k] + s * (to[k] - from.lengths[k]));
        let pose = tracker.follow(model, m.pair, lengths).map_err(|e| PlaybackError {
            step,
            fraction: s,
            reason: e.to_string(),
        })?;
        if n.is_multiple_of(substeps) {
            let mut sample = state(model, from.time + s * m.duration, step, &pose, Some(m.pair), load);
            // The locked legs keep the phi the brakes took (the geometry's would drift by the FK tolerance).
            for (k, phi) in m.pair.locked().into_iter().zip(locked_phi) {
                sample.phi[k] = phi;
            }
            out.push(sample);
        }
    }
    Ok(out)
}
