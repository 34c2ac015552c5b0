//! The emulator's monitor: the rig's wire rules, checked on the byte stream the emulated card received
//! (SPEC §6, issue 15). It returns the violations it finds (the soak run counts them; the tests demand none).
//!
//! 1. At most two brake outputs high.
//! 2. Lock before release: no change both locks one brake and releases another; a release comes at least
//!    the engage time after the brake change before it.
//! 3. No brake output change while an actuator channel ramps, nor within the settle margin of an actuator
//!    target change — except the lock of every brake by a fault or a shutdown (at or after [`Monitor::stop_at`]),
//!    which must come at once; it must then find every actuator within [`FAULT_LOCK_TRAVEL`] of its target
//!    (finishing its last steps, never a longer move).
//! 4. With every brake output low, no actuator target that differs from where the channel's pulse stands
//!    (re-sending the last target sends it nowhere new; a channel sending no pulse has no place to keep —
//!    its first target is start-up's business, docs/maestro.md).
//! 5. No actuator target other than the plan's (the four targets on the plan's polyline in pulse space, in
//!    order), a hold where the channel's pulse stands, or its last target.
//!
//! Pulses off (target 0) count as allowed in 4 and 5 only where the rig file says they stop the actuator.

use super::maestro_emulator::{BrakeSample, CHANNELS, Decoded, Record, brake_outputs_over_time};
use std::time::Duration;

/// How far (quarter-µs) an actuator's target may be from its pulse when a fault locks every brake: a few
/// cycles of motion at 0.02 m/s (4 quarter-µs per 5-ms cycle) and a ramp tick.
pub const FAULT_LOCK_TRAVEL: u16 = 40;
/// How far (quarter-µs, in the four-dimensional pulse space) a target may be from the plan's polyline:
/// rounding and the controller's ramp.
pub const PLAN_TOLERANCE: f64 = 3.0;

/// One rule broken.
#[derive(Debug, Clone)]
pub struct Violation {
    pub at: Duration,
    pub rule: u8,
    pub detail: String,
}

/// The rules and what they need to know.
#[derive(Debug, Clone)]
pub struct Monitor {
    pub brakes: [u8; 4],
    pub actuators: [u8; 4],
    pub engage: Duration,
    pub settle_margin: Duration,
    /// From then on (emulator time) a lock of every brake may come while an actuator ramps.
    pub stop_at: Option<Duration>,
    /// The plan's polyline in pulse space (quarter-µs per actuator), from the rig's start.
    pub plan: Option<Vec<[f64; 4]>>,
    /// Whether target 0 stops an actuator (the rig file's `motion.pulses_off_stops_actuator`).
    pub pulses_off: bool,
}

fn high(s: &BrakeSample) -> Vec<usize> {
    (0..s.high.len()).filter(|&k| s.high[k]).collect()
}

/// The channels and targets a packet sets.
fn targets_of(d: &Decoded) -> Vec<(usize, u16)> {
    match d {
        Decoded::SetTarget { channel, target } => vec![(usize::from(*channel), *target)],
        Decoded::SetMultipleTargets { first_channel, targets } => {
            targets.iter().enumerate().map(|(i, &t)| (usize::from(*first_channel) + i, t)).collect()
        }
        _ => Vec::new(),
    }
}

/// Distance from `p` to the segment `a`–`b`.
fn distance(p: [f64; 4], a: [f64; 4], b: [f64; 4]) -> f64 {
    let d: [f64; 4] = std::array::from_fn(|k| b[k] - a[k]);
    let len2: f64 = d.iter().map(|x| x * x).sum();
    let t = if len2 == 0.0 {
        0.0
    } else {
        ((0..4).map(|k| (p[k] - a[k]) * d[k]).sum::<f64>() / len2).clamp(0.0, 1.0)
    };
    (0..4).map(|k| (p[k] - a[k] - t * d[k]).powi(2)).sum::<f64>().sqrt()
}

impl Monitor {
    /// The rules for brakes on `brakes` and actuators on `actuators`, with no stop and no plan known.
    pub fn new(brakes: [u8; 4], actuators: [u8; 4], engage: Duration, settle_margin: Duration) -> Self {
        Monitor { brakes, actuators, engage, settle_margin, stop_at: None, plan: None, pulses_off: false }
    }

    /// Every violation in the recording.
    pub fn check(&self, log: &[Record]) -> Vec<Violation> {
        let mut out = Vec::new();
        self.check_brakes(log, &mut out);
        self.check_actuators(log, &mut out);
        out
    }

    /// Panics with the violations, if any.
    pub fn assert_clean(&self, log: &[Record]) {
        let v = self.check(log);
        assert!(v.is_empty(), "{} wire-rule violations, the first: {:#?}", v.len(), &v[..v.len().min(5)]);
    }

    fn is_actuator(&self, c: usize) -> bool {
        self.actuators.iter().any(|&a| usize::from(a) == c)
    }

    fn last_actuator_change(&self, log: &[Record], at: Duration) -> Option<Duration> {
        log.iter()
            .rev()
            .filter(|r| r.applied && r.at < at)
            .find(|r| self.actuators.iter().any(|&c| r.before[usize::from(c)] != r.targets[usize::from(c)]))
            .map(|r| r.at)
    }

    fn check_brakes(&self, log: &[Record], out: &mut Vec<Violation>) {
        let samples = brake_outputs_over_time(log, &self.brakes);
        let mut v = |at, rule, detail: String| out.push(Violation { at, rule, detail });
        for pair in samples.windows(2) {
            let (before, after, at) = (high(&pair[0]), high(&pair[1]), pair[1].at);
            if after.len() > 2 {
                v(at, 1, format!("brake outputs {after:?} high"));
            }
            let locks_only = after.iter().all(|k| before.contains(k));
            let releases_only = before.iter().all(|k| after.contains(k));
            if !(locks_only || releases_only) {
                v(at, 2, format!("a brake locked and another released at once: {before:?} -> {after:?}"));
            }
            if !locks_only && at - pair[0].at < self.engage {
                v(at, 2, format!("released {:?} after the previous brake change", at - pair[0].at));
            }
            let stop_lock = after.is_empty() && self.stop_at.is_some_and(|s| at >= s);
            if stop_lock {
                self.check_fault_lock(log, at, &mut v);
                continue;
            }
            let ramping: Vec<&u8> =
                pair[1].ramping.iter().filter(|c| self.is_actuator(usize::from(**c))).collect();
            if !ramping.is_empty() {
                v(at, 3, format!("brakes changed while channels {ramping:?} ramped"));
            }
            if let Some(moved) = self.last_actuator_change(log, at)
                && at - moved < self.settle_margin
            {
                v(at, 3, format!("brakes changed {:?} after an actuator target changed", at - moved));
            }
        }
    }

    /// A fault's lock of every brake: the actuators only finish their last steps.
    fn check_fault_lock(&self, log: &[Record], at: Duration, v: &mut impl FnMut(Duration, u8, String)) {
        let Some(r) = log.iter().find(|r| r.applied && r.at == at) else { return };
        for &c in &self.actuators {
            let (t, p) = (r.targets[usize::from(c)], r.positions[usize::from(c)]);
            if p != 0 && t != 0 && t.abs_diff(p) > FAULT_LOCK_TRAVEL {
                v(
                    at,
                    3,
                    format!("every brake locked with channel {c} still {} from its target", t.abs_diff(p)),
                );
            }
        }
    }

    fn check_actuators(&self, log: &[Record], out: &mut Vec<Violation>) {
        let mut segment = 0;
        for r in log.iter().filter(|r| r.applied) {
            let set: Vec<(usize, u16)> = targets_of(&r.packet.decoded)
                .into_iter()
                .filter(|&(c, _)| c < CHANNELS && self.is_actuator(c))
                .collect();
            if set.is_empty() {
                continue;
            }
            let all_low = self.brakes.iter().all(|&b| r.before[usize::from(b)] < 6000);
            let mut needs_plan = false;
            for &(c, t) in &set {
                let (before, pos) = (r.before[c], r.positions[c]);
                let kept = t == before || t == pos || (t == 0 && self.pulses_off);
                if all_low && !(kept || pos == 0) {
                    out.push(Violation {
                        at: r.at,
                        rule: 4,
                        detail: format!(
                            "every brake locked, channel {c} sent from {pos} (target {before}) to {t}"
                        ),
                    });
                }
                needs_plan |= !kept;
            }
            if let (true, Some(plan)) = (needs_plan, &self.plan) {
                let p: [f64; 4] =
                    std::array::from_fn(|k| f64::from(r.targets[usize::from(self.actuators[k])]));
                let found = (segment..plan.len().saturating_sub(1))
                    .find(|&i| distance(p, plan[i], plan[i + 1]) <= PLAN_TOLERANCE);
                match found {
                    Some(i) => segment = i,
                    None => out.push(Violation {
                        at: r.at,
                        rule: 5,
                        detail: format!("targets {p:?} are not the plan's (from its segment {segment} on)"),
                    }),
                }
            }
        }
    }
}

/// A plan's leg lengths (metres, in order, from the start) as a polyline in pulse space, through the default
/// calibration (1000–2000 µs over the built-in stroke).
pub fn pulse_polyline(lengths: &[[f64; 4]]) -> Vec<[f64; 4]> {
    let rig = rbrps::rig::maestro::RigFile::default();
    lengths
        .iter()
        .map(|l| {
            std::array::from_fn(|k| {
                let c = &rig.legs[k];
                let fraction = (l[k] - c.length_min) / (c.length_max - c.length_min);
                let (lo, hi) =
                    (f64::from(c.pulse_min.quarter_micros()), f64::from(c.pulse_max.quarter_micros()));
                lo + fraction * (hi - lo)
            })
        })
        .collect()
}
