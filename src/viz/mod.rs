//! Rerun recordings (SPEC §3 `--record`): the robot drawn from its URDF as Rerun's own URDF importer lays it
//! out and animated along a plan by rbrps's kinematics, the leg lengths, `phi` and singularity measures over
//! time, the roadmap in 3-D and as a graph, the maneuver sequence as a text log, heatmaps of the singularity
//! measure, and a default blueprint for each.
//!
//! A thin adapter: it knows the model, the kinematics, plans and roadmaps, and logs to a
//! [`rerun::RecordingStream`] that the caller opened (file, viewer or both); drawing never opens sinks, files or
//! the command line, and the core modules know nothing of it. Two small modules make the sinks a caller
//! opens: [`RecordingFile`] (a file written atomically) and [`viewer`] (a live viewer that never holds the
//! program up). Everything is logged after planning, static
//! data once, whole trajectories with `send_columns`.
//!
//! Entity paths: `<robot>/{visual,collision}_geometries/*` and `tf_static` (the URDF, as the importer logs
//! it: [`UrdfScene`]), `transforms/<joint>` (every moving joint, animated on the timelines), `robot/*` (rbrps's
//! overlays: anchors, platform outline, brake markers), `plan/*` (start, goal, via poses, the path of the
//! platform centre, the text log), `series/{length,phi,singularity,paper_n,force,brake}/*`, `roadmap/*` (3-D), `graph/*` (the
//! graph view), `singularity/pair_ij/*` (heatmaps), `execution/*` (a plan running on a rig, logged live by
//! the executor: [`LiveLog`]), `edit/*` (the live edit loop of `rbrps check FILE --watch`: [`EditLog`]).
//! Timelines: `time` (seconds, from the drives' durations) and `step` (0 = start, then one per plan step);
//! `slice` for a sweep of heatmaps; `edit` for the saves of a watched URDF.
//!
//! Writing a plan's recording:
//!
//! ```
//! use rbrps::kinematics::Pose;
//! use rbrps::model::RobotModel;
//! use rbrps::plan::Plan;
//! use rbrps::roadmap::{BuildOptions, QueryOptions, build, query};
//! use rbrps::viz;
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let model = RobotModel::builtin();
//! let roadmap = build(&model, &BuildOptions { samples: 8, ..BuildOptions::paper(&model) }, &|_, _| {})?;
//! let goal = Pose::from_array([0.03, 0.025, 0.302, -0.02, 0.03, 0.04]);
//! let route = query(&model, &roadmap, &model.home, &goal, &QueryOptions::default())?;
//! let plan = Plan::from_route(&model, &model.home, &goal, &route);
//!
//! let path = std::env::temp_dir().join(format!("rbrps-doctest-{}.rrd", std::process::id()));
//! let rec = rerun::RecordingStreamBuilder::new(viz::APP_ID).save(&path)?;
//! let scene = viz::UrdfScene::new(&model)?; // the robot as its URDF draws it
//! viz::log_robot(&rec, &model, &scene)?;
//! viz::log_roadmap(&rec, &model, &roadmap, Some(&route))?;
//! viz::log_plan(&rec, &model, &scene, &rbrps::plan::playback::play_back(&model, &plan)?)?;
//! rec.flush_blocking()?; // the file is complete (footer written) once flushed or dropped
//! drop(rec);
//! assert!(std::fs::metadata(&path)?.len() > 0);
//! # std::fs::remove_file(&path)?;
//! # Ok(())
//! # }
//! ```

mod blueprint;
mod colors;
mod edit;
mod forces;
mod heatmap;
mod joints;
mod live;
mod plan;
mod recording;
mod roadmap;
mod robot;
mod series;
mod urdf;
pub mod viewer;

pub use blueprint::{
    Layout, edit_blueprint, execution_blueprint, plan_blueprint, roadmap_blueprint, singularity_blueprint,
};
pub use edit::{
    EDIT_MAP_EXTENT, EDIT_MAP_RESOLUTION, EDIT_MAP_RESOLUTIONS, EditLog, EditOptions, EditOptionsError,
    EditSummary, Good, MAX_LISTED, Saved,
};
pub use forces::ForceLog;
pub use heatmap::{MapLog, SLICE, log_singularity_maps};
pub use joints::{joint_entity, leg_positions};
pub use live::{LiveLog, Observation, ROBOT_RATE_HZ};
pub use plan::{log_built_roadmap, log_plan, log_planning};
pub use recording::{RecordingError, RecordingFile};
pub use roadmap::{GRAPH_SCALE, log_roadmap};
pub use robot::{log_pose, log_robot};
pub use urdf::{TF_STATIC, UrdfScene};

/// The application id of every rbrps recording.
pub const APP_ID: &str = "rbrps";
/// The timeline in seconds.
pub const TIME: &str = "time";
/// The timeline of plan steps.
pub const STEP: &str = "step";
/// The timeline of the edit loop: 0 for the first load of the file, +1 for every save.
pub const EDIT: &str = "edit";

/// Why a recording could not be made.
#[derive(Debug, thiserror::Error)]
pub enum VizError {
    /// The plan could not be played back (the platform could not be tracked along a drive).
    #[error(transparent)]
    Playback(#[from] crate::plan::playback::PlaybackError),
    /// The model's URDF text could not be parsed for drawing, or lacks a joint the model names.
    #[error("the URDF: {0}")]
    Urdf(String),
    /// A `<mesh>` file of the URDF's visuals could not be read (not found, a URL other than `file://`, a
    /// relative path with no URDF file to resolve it against).
    #[error("the mesh '{file}' of link '{link}': {reason}")]
    Mesh {
        /// The link whose `<visual>` names the mesh.
        link: String,
        /// The mesh's `filename` as written in the URDF.
        file: String,
        /// Why it could not be read.
        reason: String,
    },
    /// A Rerun recording stream failed (opening it, logging to it).
    #[error("rerun: {0}")]
    Rerun(#[from] rerun::RecordingStreamError),
    /// Rerun could not serialise data to be logged.
    #[error("rerun serialisation: {0}")]
    Serialization(#[from] rerun::SerializationError),
}
