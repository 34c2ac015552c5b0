//! Helpers shared by the integration tests (`mod common;`). Each test file uses only part of them.
#![allow(dead_code)]

pub mod cli;
pub mod maestro_emulator;
pub mod replay;

use rand::{RngExt, rngs::StdRng};
use rbrps::kinematics::Pose;

/// A pose drawn uniformly from the paper's sampling box around the built-in robot's home.
pub fn region_pose(rng: &mut StdRng) -> Pose {
    Pose::from_array([
        rng.random_range(-0.04..0.04),
        rng.random_range(-0.04..0.04),
        rng.random_range(0.295..0.305),
        rng.random_range(-0.05..0.05),
        rng.random_range(-0.05..0.05),
        rng.random_range(-0.05..0.05),
    ])
}
pub mod procs;
pub mod urdf;
