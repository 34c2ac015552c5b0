//! Rerun recordings (SPEC §3 `--record`): the robot drawn from its model and animated along a plan, the
//! leg lengths, `phi` and singularity measures over time, the roadmap in 3-D and as a graph, the maneuver
//! sequence as a text log, heatmaps of the singularity measure, and a default blueprint for each.
//!
//! A thin adapter: it knows the model, the kinematics, plans and roadmaps, and logs to a
//! [`rerun::RecordingStream`] that the caller opened (file, viewer or both); it never opens sinks, files or
//! the command line, and the core modules know nothing of it. Everything is logged after planning, static
//! data once, whole trajectories with `send_columns`.
//!
//! Entity paths: `robot/base`, `robot/platform` (a `Transform3D` animated on the timelines; its children are
//! drawn in the platform frame), `robot/legs` (capsules from `A_i` to `P_i`), `plan/*` (start, goal, via
//! poses, the path of the platform centre, the text log), `series/{length,phi,singularity}/*`,
//! `roadmap/*` (3-D), `graph/*` (the graph view), `singularity/pair_ij/*` (heatmaps), `execution/*` (a plan
//! running on a rig, logged live by the executor: [`LiveLog`]).
//! Timelines: `time` (seconds, from the drives' durations) and `step` (0 = start, then one per plan step);
//! `slice` for a sweep of heatmaps.

mod blueprint;
mod colors;
mod heatmap;
mod live;
mod roadmap;
mod robot;
mod series;
mod trajectory;

pub use blueprint::{Layout, execution_blueprint, plan_blueprint, roadmap_blueprint, singularity_blueprint};
pub use heatmap::{GridSpec, MapLog, SLICE, SingularityMap, log_singularity_maps, singularity_maps};
pub use live::{LiveLog, Observation, ROBOT_RATE_HZ};
pub use roadmap::{GRAPH_SCALE, log_roadmap};
pub use robot::{log_plan, log_pose, log_robot};
pub use trajectory::{SAMPLES_PER_DRIVE, Sample, StepEvent, Trajectory, simulate};

/// The application id of every rbrps recording.
pub const APP_ID: &str = "rbrps";
/// The timeline in seconds.
pub const TIME: &str = "time";
/// The timeline of plan steps.
pub const STEP: &str = "step";

/// Why a recording could not be made.
#[derive(Debug, thiserror::Error)]
pub enum VizError {
    #[error("plan step {step}: {problem}")]
    BadStep { step: usize, problem: String },
    #[error("plan step {step}: the platform could not be tracked at {:.0}% of the drive: {reason}", fraction * 100.0)]
    Tracking { step: usize, fraction: f64, reason: String },
    #[error("rerun: {0}")]
    Rerun(#[from] rerun::RecordingStreamError),
    #[error("rerun serialisation: {0}")]
    Serialization(#[from] rerun::SerializationError),
}
