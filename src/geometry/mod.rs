//! Math types shared by the robot model and the kinematics, below both: the platform pose and angle
//! wrapping (SPEC §1). Knows nalgebra and nothing of the robot.

mod pose;

pub use pose::{Pose, wrap_angle};
