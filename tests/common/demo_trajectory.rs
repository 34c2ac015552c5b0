//! The demonstration trajectory the multi-process tests and the jitter benchmark stream (test code, not
//! part of the shipped binary; `benches/ipc_latency.rs` includes this file by path).

use rbrps::executor::{Trajectory, TrajectoryItem};
use rbrps::kinematics::LockedPair;
use rbrps::model::{LEGS, RobotModel};

/// A small trajectory around the home pose: lock 1,2; drive a few mm out and back; switch to 3,4; drive out
/// and back — `repeat` times over.
pub fn demo_trajectory(model: &RobotModel, repeat: usize) -> Trajectory {
    let home = rbrps::kinematics::leg_states(model, &model.home).map(|l| l.length);
    let offset = |d: [f64; LEGS]| std::array::from_fn(|k| home[k] + d[k]);
    let p12 = LockedPair::new(0, 1).expect("legs 1,2");
    let p34 = LockedPair::new(2, 3).expect("legs 3,4");
    let mut items = Vec::new();
    let mut t = 0.0;
    for _ in 0..repeat.max(1) {
        items.push(TrajectoryItem::SwitchPair { pair: p12 });
        for target in [offset([0.003, -0.002, 0.004, -0.001]), home] {
            t += 0.4;
            items.push(TrajectoryItem::Setpoint { t_s: t, lengths: target });
        }
        items.push(TrajectoryItem::SwitchPair { pair: p34 });
        for target in [offset([-0.002, 0.003, -0.001, 0.002]), home] {
            t += 0.4;
            items.push(TrajectoryItem::Setpoint { t_s: t, lengths: target });
        }
    }
    items
}
