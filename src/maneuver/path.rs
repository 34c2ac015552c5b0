//! ValidPath (Algorithm 1): drive the four lengths linearly from one configuration to the next with a pair
//! locked, track the platform with the local forward kinematics under adaptive step control, and check every
//! step: joint ranges, leg–leg collision, singularity margin, what the actuators and the locked pair's brakes
//! carry under the path's load against their ratings (`kinematics::statics`), and that the tracked solution
//! stays in its assembly mode and ends at the expected pose. A maneuver's switch pose ends one drive and
//! starts the next, so both pairs are checked there: the old one holds until its brakes release.

use super::Status;
use super::lowest::Lowest;
use crate::kinematics::{
    Closure, LegPeaks, LegState, LineMatrix, Load, LockedPair, NewtonOptions, Pose, Statics, first_violation,
    leg_state, leg_states, line_matrix, statics_signed,
};
use crate::model::{LEGS, RobotModel};

/// Settings of the path check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathOptions {
    /// Below this inverse condition number of the line matrix a path is `singular`.
    pub singular_threshold: f64,
    /// Largest length change of any leg in one step (metres).
    pub max_length_step: f64,
    /// Smallest step, as a fraction of the motion, before tracking gives up.
    pub min_fraction: f64,
    /// Largest platform displacement per metre of length change in one step; beyond it the tracker is
    /// taken to have jumped to another assembly mode (it is also halved and retried first).
    pub max_gain: f64,
    /// End pose tolerance (metres, radians × platform radius).
    pub end_tolerance: f64,
    /// What the platform carries along the path (the robot's own weight by default).
    pub load: Load,
    /// The largest use of any rating, in (0, 1]: beyond it a path is `overload` (a model without ratings
    /// has nothing to exceed).
    pub max_use: f64,
    /// Whether the statics are computed at every step (the peaks, and the rating check); off only to
    /// measure what they cost.
    pub forces: bool,
}

impl Default for PathOptions {
    fn default() -> Self {
        Self {
            singular_threshold: 0.02,
            max_length_step: 0.006,
            min_fraction: 1.0 / 4096.0,
            max_gain: 25.0,
            end_tolerance: 1e-6,
            load: Load::default(),
            max_use: 1.0,
            forces: true,
        }
    }
}

/// What one driven motion did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// The pose tracked at the end.
    pub end: Pose,
    /// Smallest inverse condition number along the motion (both ends included).
    pub min_margin: f64,
    /// Accepted tracking steps.
    pub steps: usize,
    /// The largest actuator forces and locked-brake torques along the motion (zeros when the statics are
    /// off).
    pub peaks: LegPeaks,
}

/// The smallest of the margins of the pair at a pose (inverse condition number of the line matrix).
#[inline]
pub fn margin(model: &RobotModel, pose: &Pose, pair: LockedPair) -> f64 {
    let legs = leg_states(model, pose);
    line_matrix(&legs, &pose.translation, pair, model.characteristic_length()).inverse_condition()
}

/// What ValidPath sees at a pose that passed its checks: the legs (the locked ones in their planes) and
/// the line matrix of the locked pair.
#[derive(Debug, Clone, Copy)]
pub struct Visit<'a> {
    /// The platform pose.
    pub pose: &'a Pose,
    /// The four legs there.
    pub legs: &'a [LegState; LEGS],
    /// The line matrix of `pair` there.
    pub lines: &'a LineMatrix,
    /// The locked pair.
    pub pair: LockedPair,
}

/// Checks one pose of a motion; `Err(status)` on the first problem, else the sign of the line determinant
/// (one line matrix serves all three), with the margin taken into `lowest` and the forces into `peaks`.
#[inline]
fn check_pose(
    model: &RobotModel,
    pose: &Pose,
    closure: &Closure,
    opts: &PathOptions,
    (lowest, peaks): (&mut Lowest, &mut LegPeaks),
    visit: &mut dyn FnMut(&Visit),
) -> Result<f64, Status> {
    // Locked legs keep their plane: their theta is measured in it (it may pass π/2 there).
    let locked = closure.pair.locked();
    let legs: [LegState; LEGS] = std::array::from_fn(|k| {
        let plane = locked.iter().position(|&l| l == k).map(|s| closure.phi[s]);
        leg_state(&model.legs[k], pose.transform(&model.legs[k].platform_anchor), plane)
    });
    if let Some(v) = first_violation(model, pose, &legs) {
        return Err(if v.is_collision() { Status::Collision } else { Status::JointLimits });
    }
    let lm = line_matrix(&legs, &pose.translation, closure.pair, model.characteristic_length());
    if lowest.below_floor(&lm) {
        return Err(Status::Singular);
    }
    let sign = if opts.forces {
        match statics_signed(model, pose, &legs, &lm, closure.pair, &opts.load) {
            (Statics::Held(f), sign) => {
                peaks.add(&f);
                if !f.uses(model).within(opts.max_use) {
                    return Err(Status::Overload);
                }
                sign
            }
            (Statics::Singular, _) => return Err(Status::Singular),
        }
    } else {
        lm.determinant().signum()
    };
    visit(&Visit { pose, legs: &legs, lines: &lm, pair: closure.pair });
    Ok(sign)
}

/// One motion of a maneuver: `pair` locked at `phi`, lengths `from` → `to`, from `start` to `end`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drive {
    /// The locked pair.
    pub pair: LockedPair,
    /// The locked legs' plane angles, radians, in the order of `pair.locked()`.
    pub phi: [f64; 2],
    /// The lengths at the start, metres.
    pub from: [f64; LEGS],
    /// The lengths at the end, metres.
    pub to: [f64; LEGS],
    /// Where the platform starts.
    pub start: Pose,
    /// Where the platform must be at the end.
    pub end: Pose,
}

/// Drives the lengths linearly and tracks the platform; `Err` with the first problem found.
pub fn drive(model: &RobotModel, d: &Drive, opts: &PathOptions) -> Result<Motion, Status> {
    drive_visiting(model, d, opts, &mut |_| {})
}

/// [`drive`], calling `visit` at every pose it accepts (both ends included), in order.
pub fn drive_visiting(
    model: &RobotModel,
    d: &Drive,
    opts: &PathOptions,
    visit: &mut dyn FnMut(&Visit),
) -> Result<Motion, Status> {
    let Drive { pair, phi, from, to, start, end: expected_end } = d;
    let (pair, phi) = (*pair, *phi);
    let newton = NewtonOptions { tolerance: 1e-11, max_iterations: 8, max_step: 0.02 };
    let length = model.characteristic_length();
    let mut closure = Closure { pair, phi, lengths: *from };
    let (mut lowest, mut peaks) = (Lowest::new(opts.singular_threshold), LegPeaks::default());
    let sign0 = check_pose(model, start, &closure, opts, (&mut lowest, &mut peaks), visit)?;
    let span = (0..LEGS).map(|k| (to[k] - from[k]).abs()).fold(0.0, f64::max);
    let mut ds = if span > 0.0 { (opts.max_length_step / span).min(1.0) } else { 1.0 };
    let (mut s, mut pose, mut steps) = (0.0f64, *start, 0usize);
    // The previous accepted step's displacement, for a linear predictor.
    let mut last: Option<(Pose, f64)> = None;
    while s < 1.0 {
        let next = (s + ds).min(1.0);
        closure.lengths = std::array::from_fn(|k| from[k] + next * (to[k] - from[k]));
        let seed = predict(&pose, last.as_ref(), next - s);
        let dl = (next - s) * span;
        let ok = closure.solve_near(model, &seed, &newton).ok().filter(|sol| {
            let moved = sol.pose.distance(&pose, length);
            moved <= opts.max_gain * dl.max(1e-9) + 1e-9
        });
        match ok {
            Some(sol) => {
                let sign = check_pose(model, &sol.pose, &closure, opts, (&mut lowest, &mut peaks), visit)?;
                if sign != sign0 {
                    // The determinant changed sign without the margin dropping below the threshold:
                    // the tracker stepped over to another assembly mode.
                    return Err(Status::BranchJump);
                }
                last = Some((pose, next - s));
                pose = sol.pose;
                s = next;
                steps += 1;
                ds = (ds * 1.5).min(if span > 0.0 { opts.max_length_step / span } else { 1.0 });
            }
            None => {
                ds *= 0.5;
                if ds < opts.min_fraction {
                    return Err(Status::NoConvergence);
                }
            }
        }
    }
    if pose.distance(expected_end, length) > opts.end_tolerance {
        return Err(Status::BranchJump);
    }
    Ok(Motion { end: pose, min_margin: lowest.minimum(), steps, peaks })
}

/// Linear extrapolation of the platform motion: the last step's twist, scaled to the new step.
#[inline]
fn predict(pose: &Pose, last: Option<&(Pose, f64)>, ds: f64) -> Pose {
    let Some((prev, prev_ds)) = last else { return *pose };
    let scale = ds / prev_ds;
    let dt = (pose.translation - prev.translation) * scale;
    let dw = (pose.rotation * prev.rotation.inverse()).scaled_axis() * scale;
    pose.perturbed(&dt, &dw)
}
