//! Kinematics of the 4-RbRPS robot: poses, the inverse position analysis (paper §II-A), joint-limit and
//! collision checks, forward kinematics (the local tracker, pose tracking through a motion, and every assembly mode) and the singularity
//! measures (paper §II-B, SPEC §2), and the statics: what the actuators and brakes carry (SPEC §2 "Statics").
//!
//! Pure geometry on a [`RobotModel`](crate::model::RobotModel): no I/O, no command line, no viewer.

mod assembly;
mod collision;
mod fk;
mod ik;
mod lines;
mod load;
mod lu;
mod pair;
mod report;
mod singularity;
mod statics;
mod track;

pub use assembly::{
    AssemblyMode, DEFAULT_SAMPLES, MAX_MODES, assembly_modes, assembly_modes_reference, assembly_modes_with,
    closure_at,
};
pub use collision::{leg_clearance, legs_collide};
pub use fk::{Closure, FkFailure, FkSolution, NewtonOptions};
pub use ik::{
    InversePosition, LegState, Violation, first_violation, inverse_position, leg_lengths, leg_state,
    leg_states,
};
pub use lines::{LineMatrix, inverse_condition_of_gram, line_matrix};
pub use lu::Lu6;
pub use pair::{LockedPair, ParsePairError};
// The pose lives below the model and the kinematics (the model's home is one); re-exported where it is used.
pub use crate::geometry::{POSE_LIMITS, Pose, PoseError, wrap_angle};
pub use load::check_home_closes;
pub use report::{FkPose, FkReport, IkReport, InputError, SingularityReport, reachable};
pub use singularity::{PaperMeasures, Singularity, k_parameters, objective_n, paper_n, singularity};
pub use statics::{
    Forces, ForcesReport, GRAVITY, LegPeaks, Limit, Load, LoadError, MAX_OFFSET, MAX_PAYLOAD, MAX_WRENCH,
    PairForces, PayloadRange, Rated, SINGULAR_PIVOT, Statics, Uses, payload_range, payload_range_with,
    statics, statics_signed, statics_with,
};
pub use track::PoseTracker;
