//! The Maestro as the controller's [`Rig`]: leg lengths in metres and brake flags in, the card's targets
//! out, through the rig file's calibration.
//!
//! What it can know, and how it fills the gaps (see the [driver](super::driver) for why):
//! - **Lengths.** A leg with declared feedback reports its potentiometer. A leg without reports an
//!   *estimate*: the last length it was sent towards, approached at [`RigFile::effective_speed`] (the
//!   slower of the actuator's real speed and the card's ramp), which also caps the controller's speed. The card's Get Position (the pulse it sends) is polled and published, never taken
//!   for where the actuator is.
//! - **Standing still.** Every new target pushes a leg's *settling deadline* to the estimated arrival plus
//!   the rig file's settle margin ([`RigFile::travel_time`]); until every deadline has passed the reading says
//!   `settling` and the controller changes no brake. A leg the card was not driving at start-up (position 0,
//!   whereabouts unknown) gets a full-stroke travel time on its first target.
//! - **Brakes.** Engaged is estimated from time: locked for `engage_time` after the output went low,
//!   released `release_time` after it went high (no brake sensor on the prototype).
//! - **The card's health.** One query per cycle, in turn: the four actuator pulses, Get Errors, the feedback
//!   inputs. Any query also keeps the card's own serial timeout from firing. Once running, any bit in the
//!   error register is [`RigError::Card`] (a serial or protocol error can mean the card sent its outputs
//!   home); a silent card or a closed port is [`RigError::Lost`], after which the controller stops.
//!
//! It enforces no safety rule; it writes only what changed. Brake levels go out before targets (the
//! controller never changes both in one cycle; when it locks, the lock is what matters).

use super::driver::{ActuatorHold, Maestro, MaestroError, StartupReport};
use super::protocol::Pulse;
use super::rigfile::{BrakeState, CalibrationError, RigFile};
use crate::controller::{DeviceReport, RigOutput, RigReading, SafetyConfig};
use crate::model::LEGS;
use crate::rig::{Rig, RigError};
use std::io::{Read, Write};
use std::time::Duration;

/// What the card is asked, one per cycle, in turn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Poll {
    Pulse(usize),
    Errors,
    Feedback(usize),
}

/// One leg as the host believes it to be.
#[derive(Debug, Clone, Copy)]
struct Leg {
    /// Estimated (or, with feedback, measured) length, metres.
    length: f64,
    /// The length of the target last sent, metres; `None` before the first.
    target: Option<f64>,
    /// Until then the leg may still be moving.
    settling_until: Duration,
    /// The travel of a target written in the last cycle, not yet stamped (see [`MaestroRig::advance`]).
    pending_travel: Option<Duration>,
    /// The card was not driving it at start-up: where it is, nobody knows.
    unknown: bool,
}

/// One brake: the output level last written and when (`None`: written in the last cycle, not yet stamped).
#[derive(Debug, Clone, Copy)]
struct Brake {
    released: bool,
    since: Option<Duration>,
    engaged: bool,
}

/// The rig on a Pololu Maestro.
pub struct MaestroRig<P: Read + Write> {
    card: Maestro<P>,
    file: RigFile,
    legs: [Leg; LEGS],
    brakes: [Brake; LEGS],
    sent_pulses: Option<[Pulse; LEGS]>,
    polls: Vec<Poll>,
    next_poll: usize,
    pulses: [Pulse; LEGS],
    feedback: [Option<f64>; LEGS],
    /// The last non-empty error register the card reported while running (0: none).
    errors: u16,
    last: Duration,
    /// [`RigFile::effective_speed`] of each leg, m/s.
    speeds: [f64; LEGS],
}

impl<P: Read + Write> MaestroRig<P> {
    /// Runs the card's start-up (brakes locked, speeds set, actuators held) and takes the card over.
    pub fn start(mut card: Maestro<P>, file: RigFile) -> Result<(Self, StartupReport), MaestroError> {
        let report = card.startup(&file)?;
        let mut speeds = [0.0; LEGS];
        for (k, s) in speeds.iter_mut().enumerate() {
            *s = file.effective_speed(k)?;
        }
        let legs = std::array::from_fn(|k| initial_leg(&file, k, &report));
        let brake = Brake { released: false, since: Some(Duration::ZERO), engaged: true };
        let feedback_legs = (0..LEGS).filter(|&k| file.legs[k].feedback.is_some());
        let polls = (0..LEGS)
            .map(Poll::Pulse)
            .chain([Poll::Errors])
            .chain(feedback_legs.map(Poll::Feedback))
            .collect();
        let pulses = report.actuators.map(|a| match a {
            ActuatorHold::Held(p) => p,
            ActuatorHold::Off => Pulse::OFF,
        });
        let rig = Self {
            card,
            file,
            legs,
            brakes: [brake; LEGS],
            sent_pulses: None,
            polls,
            next_poll: 0,
            pulses,
            feedback: report.feedback,
            errors: 0,
            last: Duration::ZERO,
            speeds,
        };
        Ok((rig, report))
    }

    pub fn rig_file(&self) -> &RigFile {
        &self.file
    }

    /// Moves the estimates of legs without feedback towards their targets, and the brake estimates on.
    ///
    /// What was written in the last cycle is stamped with this cycle's `now`, not the last one's: the bytes
    /// left after that cycle's start (after its query), so timing from the next cycle can only err late.
    fn advance(&mut self, now: Duration) {
        let dt = now.saturating_sub(self.last).as_secs_f64();
        self.last = now;
        for (k, leg) in self.legs.iter_mut().enumerate() {
            if let Some(travel) = leg.pending_travel.take() {
                leg.settling_until = leg.settling_until.max(now + travel);
            }
            if let Some(target) = leg.target {
                let step = self.speeds[k] * dt;
                leg.length += (target - leg.length).clamp(-step, step);
            }
        }
        for b in &mut self.brakes {
            let held = now.saturating_sub(*b.since.get_or_insert(now));
            if b.released && held >= self.file.brakes.release_time {
                b.engaged = false;
            } else if !b.released && held >= self.file.brakes.engage_time {
                b.engaged = true;
            }
        }
    }

    /// The query of this cycle.
    fn poll(&mut self) -> Result<(), MaestroError> {
        let poll = self.polls[self.next_poll];
        self.next_poll = (self.next_poll + 1) % self.polls.len();
        match poll {
            Poll::Pulse(k) => self.pulses[k] = self.card.get_position(self.file.legs[k].actuator_channel)?,
            Poll::Errors => {
                let errors = self.card.get_errors()?;
                if !errors.is_empty() {
                    self.errors = errors.0;
                    return Err(MaestroError::CardErrors { errors });
                }
            }
            Poll::Feedback(k) => {
                let channel = self.file.legs[k].feedback.as_ref().map_or(0, |f| f.channel);
                let raw = self.card.read_input(channel)?;
                self.feedback[k] = self.file.feedback_to_length(k, raw)?;
            }
        }
        Ok(())
    }

    fn lengths(&self) -> [f64; LEGS] {
        std::array::from_fn(|k| self.feedback[k].unwrap_or(self.legs[k].length))
    }

    /// Sends the targets that changed, and pushes the settling deadlines.
    fn send_targets(&mut self, targets: &[f64; LEGS]) -> Result<(), MaestroError> {
        let mut pulses = [Pulse::OFF; LEGS];
        for k in 0..LEGS {
            pulses[k] = self.file.length_to_pulse(k, targets[k])?;
        }
        if self.sent_pulses == Some(pulses) {
            return Ok(());
        }
        self.card.set_actuator_pulses(&self.file, pulses)?;
        self.sent_pulses = Some(pulses);
        for (k, leg) in self.legs.iter_mut().enumerate() {
            if leg.target == Some(targets[k]) {
                continue;
            }
            let travel = match leg.unknown {
                true => self.file.full_stroke_time(k)?,
                false => self.file.travel_time(k, leg.length, targets[k])?,
            };
            leg.pending_travel = Some(leg.pending_travel.map_or(travel, |t| t.max(travel)));
            leg.target = Some(targets[k]);
            leg.unknown = false;
        }
        Ok(())
    }

    /// Sends the brake levels if any changed.
    fn send_brakes(&mut self, release: &[bool; LEGS]) -> Result<(), MaestroError> {
        if (0..LEGS).all(|k| self.brakes[k].released == release[k]) {
            return Ok(());
        }
        let states = release.map(|r| if r { BrakeState::Released } else { BrakeState::Locked });
        self.card.set_brakes(&self.file, states)?;
        for (b, &r) in self.brakes.iter_mut().zip(release) {
            if b.released != r {
                *b = Brake { released: r, since: None, engaged: b.engaged };
            }
        }
        Ok(())
    }
}

/// The controller's limits inside both the model's (`safety`) and the calibration's: stroke intersected, the
/// slowest of the model's, the actuator's and the card's ramp speed, the rig file's brake timings.
pub fn safety_within(file: &RigFile, mut safety: SafetyConfig) -> Result<SafetyConfig, CalibrationError> {
    for (k, cal) in file.legs.iter().enumerate() {
        let model = safety.stroke[k];
        let (lo, hi) = (model[0].max(cal.length_min), model[1].min(cal.length_max));
        if lo >= hi {
            return Err(CalibrationError::StrokeDisjoint {
                leg: k,
                calibrated: [cal.length_min, cal.length_max],
                model,
            });
        }
        safety.stroke[k] = [lo, hi];
        safety.speed[k] = safety.speed[k].min(file.effective_speed(k)?);
    }
    safety.engage_time = file.brakes.engage_time;
    safety.release_time = file.brakes.release_time;
    // A switch waits for engagement and release; the brake time-out must leave room for both.
    safety.brake_timeout =
        safety.brake_timeout.max(3 * file.brakes.engage_time.max(file.brakes.release_time));
    Ok(safety)
}

/// A leg as start-up found it: measured if it has feedback, at the held pulse if the card was driving it,
/// else unknown (reported at mid-calibration until its first target, which waits a full stroke).
fn initial_leg(file: &RigFile, k: usize, report: &StartupReport) -> Leg {
    let cal = &file.legs[k];
    let held = match report.actuators[k] {
        ActuatorHold::Held(p) => file.pulse_to_length(k, p).ok(),
        ActuatorHold::Off => None,
    };
    let length = report.feedback[k].or(held).unwrap_or(0.5 * (cal.length_min + cal.length_max));
    Leg {
        length,
        target: None,
        settling_until: Duration::ZERO,
        pending_travel: None,
        unknown: held.is_none(),
    }
}

fn rig_error(e: MaestroError) -> RigError {
    match &e {
        MaestroError::CardErrors { errors } => RigError::Card { errors: errors.to_string() },
        _ if e.is_link_failure() => RigError::Lost { message: e.to_string() },
        _ => RigError::Device { message: e.to_string() },
    }
}

impl<P: Read + Write> Rig for MaestroRig<P> {
    fn read(&mut self, now: Duration) -> Result<RigReading, RigError> {
        self.advance(now);
        self.poll().map_err(rig_error)?;
        let device = DeviceReport { pulses: self.pulses.map(Pulse::quarter_micros), errors: self.errors };
        Ok(RigReading {
            lengths: self.lengths(),
            engaged: self.brakes.map(|b| b.engaged),
            pose: None,
            settling: self.legs.iter().any(|l| now < l.settling_until),
            device: Some(device),
        })
    }

    fn apply(&mut self, _now: Duration, out: &RigOutput) -> Result<(), RigError> {
        self.send_brakes(&out.release).map_err(rig_error)?;
        self.send_targets(&out.targets).map_err(rig_error)
    }

    fn safe_stop(&mut self) {
        let _ = self.card.shutdown(&self.file);
        for b in self.brakes.iter_mut().filter(|b| b.released) {
            *b = Brake { released: false, since: None, engaged: false };
        }
    }
}

impl<P: Read + Write> std::fmt::Debug for MaestroRig<P> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MaestroRig").field("card", &self.card).field("legs", &self.legs).finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::RobotModel;

    #[test]
    fn the_limits_are_inside_both_the_model_and_the_calibration() {
        let model = RobotModel::builtin();
        let mut file = RigFile::default();
        file.legs[2].length_min = 0.29;
        file.legs[1].speed = 0.01;
        let safety = safety_within(&file, SafetyConfig::from_model(&model)).unwrap();
        assert_eq!(safety.stroke[2], [0.29, model.legs[2].stroke[1]]);
        assert_eq!(safety.stroke[0], model.legs[0].stroke);
        assert!(safety.speed[1] <= 0.01 && safety.speed[0] <= model.legs[0].speed);
        assert_eq!(safety.engage_time, file.brakes.engage_time);
        file.legs[3].length_min = 0.40;
        file.legs[3].length_max = 0.45;
        let e = safety_within(&file, SafetyConfig::from_model(&model)).unwrap_err();
        assert!(matches!(e, CalibrationError::StrokeDisjoint { leg: 3, .. }), "{e}");
    }
}
