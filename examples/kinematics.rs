//! Inverse and forward kinematics: the lengths for a pose near home, then every platform pose those lengths
//! allow with legs 1 and 2 locked (the assembly modes), and the singularity measures.
//!
//! `cargo run --example kinematics [-- FILE.urdf]` (default: the built-in robot)

use rbrps::kinematics::{
    AssemblyMode, LockedPair, Pose, assembly_modes, closure_at, inverse_position, singularity,
};
use rbrps::model::RobotModel;

/// A pose a little away from home: 1 cm in x, −2 cm in y, a few hundredths of a radian of tilt and yaw.
fn pose_near_home(model: &RobotModel) -> Pose {
    let h = model.home.to_array();
    let offset = [0.01, -0.02, 0.0, 0.02, -0.01, 0.03];
    Pose::from_array(std::array::from_fn(|k| h[k] + offset[k]))
}

/// Inverse kinematics at `pose`, then the assembly modes of its lengths with `pair` locked.
fn modes_of(model: &RobotModel, pose: &Pose, pair: LockedPair) -> Vec<AssemblyMode> {
    let ik = inverse_position(model, pose);
    println!("lengths {:.5?} m, within limits: {}", ik.lengths(), ik.within_limits());
    // The closure: the four lengths and the locked legs' phi, as the brakes and actuators hold them.
    assembly_modes(model, &closure_at(model, pose, pair))
}

fn main() -> Result<(), rbrps::model::ModelError> {
    let model = RobotModel::from_urdf_file_or_builtin(std::env::args().nth(1))?;
    let pose = pose_near_home(&model);
    let pair = LockedPair::ALL[0];
    let modes = modes_of(&model, &pose, pair);
    println!("{} assembly modes with legs {pair} locked:", modes.len());
    for m in &modes {
        let p = m.pose.to_array();
        let mark = if m.pose.distance(&pose, 0.1) < 1e-9 { "  <- the pose we started from" } else { "" };
        println!(
            "  {:>8.4} {:>8.4} {:>8.4} {:>8.4} {:>8.4} {:>8.4}{mark}",
            p[0], p[1], p[2], p[3], p[4], p[5]
        );
    }
    let s = singularity(&model, &pose, pair);
    let paper = s.paper.map(|p| (p.k1, p.k2, p.n));
    println!("(k1, k2, n) {paper:?}, inverse condition number {:.3}", s.inv_cond);
    Ok(())
}

#[test]
fn the_pose_is_one_of_the_assembly_modes_of_its_own_lengths() {
    let model = RobotModel::builtin();
    let pose = pose_near_home(&model);
    for pair in LockedPair::ALL {
        let modes = modes_of(&model, &pose, pair);
        assert!(modes.iter().any(|m| m.pose.distance(&pose, 0.1) < 1e-9), "pair {pair}");
    }
}
