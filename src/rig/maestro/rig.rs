//! The Maestro as the controller's [`Rig`]: leg lengths in metres and brake flags in, the card's targets
//! out, through the rig file's calibration.
//!
//! What it can know, and how it fills the gaps (see the [driver](super::driver) for why):
//! - **Lengths.** A leg with declared feedback reports its potentiometer. A leg without reports an
//!   *estimate*: the last length it was sent towards, approached at [`RigFile::effective_speed`] (the
//!   slower of the actuator's real speed and the card's ramp), which also caps the controller's speed. The
//!   card's Get Position (the pulse it sends) is polled and published, never taken for where the actuator is.
//! - **When the card acted.** A write counts as applied only once the card has answered a query sent after
//!   it (it works in order): a card that is late — a busy USB hub — takes the estimates' clocks with it
//!   instead of leaving them early. Timing starts at the first cycle after that answer.
//! - **Standing still.** Every new target pushes a leg's *settling deadline* to the estimated arrival plus
//!   the rig file's settle margin ([`RigFile::travel_time`]), counted from when the card had the target;
//!   until every deadline has passed (and while a target is not yet known to be applied) the reading says
//!   `settling` and the controller changes no brake. A leg the card was not driving at start-up (position
//!   0, whereabouts unknown) gets a full-stroke travel time on its first target.
//! - **Brakes.** Engaged is estimated from time: locked for `engage_time` after the card had the low output,
//!   released `release_time` after it had the high one (no brake sensor on the prototype).
//! - **The card's health.** One query per cycle, in turn: the four actuator pulses, Get Errors, one brake
//!   output, the feedback inputs. The query goes out in one cycle and its reply is collected at the start of
//!   the next (so the loop does not wait a round trip every cycle; a late card is waited for, at most one
//!   reply time-out in all); any query also keeps the card's own serial timeout from firing.
//!   Once running, any bit in the error register is [`RigError::Card`] (a serial or protocol error can mean
//!   the card sent its outputs home).
//! - **The link.** A late, short, garbled or implausible reply makes the link out of step
//!   ([`RigError::OutOfStep`]): the *fault stop* goes out at once — every brake output low, nothing to the
//!   actuators, which keep their last target (or, where the rig file says pulses off stop them, pulses off
//!   for those that may still move; the rig is then done) — and every later reading is refused until the
//!   driver has resynchronised. A port that closed is [`RigError::Lost`], after which the controller stops.
//!
//! It enforces no safety rule; it writes only what changed. Brake levels go out before targets (the
//! controller never changes both in one cycle; when it locks, the lock is what matters).

use super::driver::{ActuatorHold, Answer, Maestro, MaestroError, Port, Query, Resync, StartupReport};
use super::protocol::Pulse;
use super::rigfile::{BrakeState, CalibrationError, RigFile};
use crate::controller::{DeviceReport, RigOutput, RigReading, SafetyConfig};
use crate::model::{LEGS, RobotModel, Stroke};
use crate::rig::{Rig, RigError};
use crate::roadmap::SwitchTiming;
use std::time::Duration;

/// What the card is asked, one per cycle, in turn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Poll {
    Pulse(usize),
    Errors,
    /// One brake output per round, in turn.
    Brake,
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
    /// The travel of a target sent, and the driver's write count once it was written: the deadline is set
    /// when the card has certainly applied it (see [`MaestroRig::advance`]).
    pending_travel: Option<(Duration, u64)>,
    /// The card was not driving it at start-up: where it is, nobody knows.
    unknown: bool,
}

/// One brake: the output level last written and when the card had it (`None`: not yet known applied).
#[derive(Debug, Clone, Copy)]
struct Brake {
    released: bool,
    since: Option<Duration>,
    /// The driver's write count once the level was written.
    write: u64,
    engaged: bool,
}

/// The rig on a Pololu Maestro.
pub struct MaestroRig<P: Port> {
    card: Maestro<P>,
    file: RigFile,
    legs: [Leg; LEGS],
    brakes: [Brake; LEGS],
    sent_pulses: [Pulse; LEGS],
    polls: Vec<Poll>,
    next_poll: usize,
    next_brake: usize,
    /// The poll whose reply is awaited.
    awaiting: Option<Poll>,
    pulses: [Pulse; LEGS],
    feedback: [Option<f64>; LEGS],
    /// The last non-empty error register the card reported while running (0: none).
    errors: u16,
    last: Duration,
    /// [`RigFile::effective_speed`] of each leg, m/s.
    speeds: [f64; LEGS],
    /// A fault stop switched actuator pulses off (why): the rig cannot be driven again.
    switched_off: Option<String>,
}

impl<P: Port> MaestroRig<P> {
    /// Runs the card's start-up (brakes locked, link verified, speeds set, actuators held) and takes the
    /// card over.
    pub fn start(mut card: Maestro<P>, file: RigFile) -> Result<(Self, StartupReport), MaestroError> {
        let report = card.startup(&file)?;
        let mut speeds = [0.0; LEGS];
        for (k, s) in speeds.iter_mut().enumerate() {
            *s = file.effective_speed(k)?;
        }
        let legs = std::array::from_fn(|k| initial_leg(&file, k, &report));
        let brake = Brake { released: false, since: Some(Duration::ZERO), write: 0, engaged: true };
        let feedback_legs = (0..LEGS).filter(|&k| file.legs[k].feedback.is_some());
        let polls = (0..LEGS)
            .map(Poll::Pulse)
            .chain([Poll::Errors, Poll::Brake])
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
            sent_pulses: pulses,
            polls,
            next_poll: 0,
            next_brake: 0,
            awaiting: None,
            pulses,
            feedback: report.feedback,
            errors: 0,
            last: Duration::ZERO,
            speeds,
            switched_off: None,
        };
        Ok((rig, report))
    }

    /// The rig file the rig was started with.
    pub fn rig_file(&self) -> &RigFile {
        &self.file
    }

    /// Each leg's length as the rig knows it now: measured (feedback), at the pulse the card holds, or `None`
    /// where nothing says (a channel that was off at start-up and has had no target since).
    pub fn known_lengths(&self) -> [Option<f64>; LEGS] {
        let lengths = self.lengths();
        std::array::from_fn(|k| (self.feedback[k].is_some() || !self.legs[k].unknown).then_some(lengths[k]))
    }

    /// Whether the card's replies are trusted (the driver's link state).
    pub fn in_step(&self) -> bool {
        self.card.in_step()
    }

    /// Moves the estimates of legs without feedback towards their targets, and the brake estimates on.
    ///
    /// A write the card has certainly applied (it answered a query sent after it, in an earlier cycle) is
    /// stamped with this cycle's `now`: the answer came before it, so timing from here can only err late.
    fn advance(&mut self, now: Duration) {
        let dt = now.saturating_sub(self.last).as_secs_f64();
        self.last = now;
        let confirmed = self.card.confirmed_writes();
        for (k, leg) in self.legs.iter_mut().enumerate() {
            if let Some((travel, _)) = leg.pending_travel.take_if(|(_, write)| *write <= confirmed) {
                leg.settling_until = leg.settling_until.max(now + travel);
            }
            if let Some(target) = leg.target {
                let step = self.speeds[k] * dt;
                leg.length += (target - leg.length).clamp(-step, step);
            }
        }
        for b in &mut self.brakes {
            if b.since.is_none() && b.write <= confirmed {
                b.since = Some(now);
            }
            let Some(since) = b.since else { continue };
            let held = now.saturating_sub(since);
            if b.released && held >= self.file.brakes.release_time {
                b.engaged = false;
            } else if !b.released && held >= self.file.brakes.engage_time {
                b.engaged = true;
            }
        }
    }

    /// Whether some leg may still be moving (as of the last cycle).
    fn moving(&self, k: usize) -> bool {
        let leg = &self.legs[k];
        leg.pending_travel.is_some() || self.last < leg.settling_until
    }

    /// Collects the reply to the query sent last cycle — normally there already; a late card is waited
    /// for, up to one reply time-out from the query's sending, so that nothing more is sent to a card that
    /// is not taking bytes — then sends this cycle's query.
    fn poll(&mut self) -> Result<(), MaestroError> {
        if let Some(poll) = self.awaiting.take() {
            let answer = self.card.wait()?;
            self.take(poll, answer)?;
        }
        let poll = self.polls[self.next_poll];
        self.next_poll = (self.next_poll + 1) % self.polls.len();
        let query = match poll {
            Poll::Pulse(k) => Query::Position(self.file.legs[k].actuator_channel),
            Poll::Errors => Query::Errors,
            Poll::Brake => {
                self.next_brake = (self.next_brake + 1) % LEGS;
                Query::Position(self.file.legs[self.next_brake].brake_channel)
            }
            Poll::Feedback(k) => Query::Input(self.file.legs[k].feedback.as_ref().map_or(0, |f| f.channel)),
        };
        self.card.begin(query)?;
        self.awaiting = Some(poll);
        Ok(())
    }

    /// Uses an answer (the driver has checked it is plausible).
    fn take(&mut self, poll: Poll, answer: Answer) -> Result<(), MaestroError> {
        match (poll, answer) {
            (Poll::Pulse(k), Answer::Pulse(p)) => self.pulses[k] = p,
            (Poll::Errors, Answer::Errors(errors)) if !errors.is_empty() => {
                self.errors = errors.0;
                return Err(MaestroError::CardErrors { errors });
            }
            (Poll::Feedback(k), Answer::Input(raw)) => {
                self.feedback[k] = self.file.feedback_to_length(k, raw)?
            }
            _ => {}
        }
        Ok(())
    }

    /// While out of step: one step of the driver's resynchronisation; `Ok` once back in step.
    fn resync(&mut self) -> Result<(), RigError> {
        match self.card.resync() {
            Ok(Resync::InStep(errors)) => {
                self.awaiting = None;
                // The probe locked every brake again and the card has applied it.
                let confirmed = self.card.confirmed_writes();
                self.brakes.iter_mut().filter(|b| !b.released).for_each(|b| b.write = b.write.min(confirmed));
                if errors.is_empty() {
                    return Ok(());
                }
                self.errors = errors.0;
                Err(rig_error(MaestroError::CardErrors { errors }))
            }
            Ok(_) => Err(RigError::OutOfStep { message: self.card.cause().to_string() }),
            Err(e) => Err(self.fail(e)),
        }
    }

    /// The fault stop: every brake output low at once, whatever the link's state; the actuators keep their
    /// last target — unless the rig file says pulses off stop them, then those that may still move are
    /// switched off (and the rig is done: their positions are unknown from here on).
    fn fault_stop(&mut self) -> Result<(), MaestroError> {
        let locked = self.card.lock_brakes(&self.file);
        self.note_brakes(&[false; LEGS]);
        if locked.is_err() {
            // Not sent (a card that takes no bytes): the lock that counts is the resynchronisation's.
            self.brakes.iter_mut().filter(|b| b.since.is_none()).for_each(|b| b.write = u64::MAX);
        }
        let moving: Vec<usize> = (0..LEGS).filter(|&k| self.moving(k)).collect();
        if self.file.motion.pulses_off_stops_actuator && !moving.is_empty() && locked.is_ok() {
            let channels: Vec<u8> = moving.iter().map(|&k| self.file.legs[k].actuator_channel).collect();
            self.card.set_channel_targets(&channels, &vec![Pulse::OFF; channels.len()])?;
            let legs: Vec<String> = moving.iter().map(|k| (k + 1).to_string()).collect();
            self.switched_off = Some(format!(
                "a fault stop switched off the pulses of leg {} (motion.pulses_off_stops_actuator): restart \
                 the controller",
                legs.join(", ")
            ));
        }
        locked
    }

    /// A failure of the card: a link failure gets the fault stop first.
    fn fail(&mut self, e: MaestroError) -> RigError {
        if e.is_link_failure() {
            self.awaiting = None;
            if let Err(stop) = self.fault_stop()
                && stop.is_disconnection()
                && !e.is_disconnection()
            {
                return rig_error(stop);
            }
        }
        rig_error(e)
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
        if self.sent_pulses == pulses {
            return Ok(());
        }
        self.card.set_actuator_pulses(&self.file, pulses)?;
        self.sent_pulses = pulses;
        let write = self.card.writes();
        for (k, leg) in self.legs.iter_mut().enumerate() {
            if leg.target == Some(targets[k]) {
                continue;
            }
            let travel = match leg.unknown {
                true => self.file.full_stroke_time(k)?,
                false => self.file.travel_time(k, leg.length, targets[k])?,
            };
            let longest = leg.pending_travel.map_or(travel, |(t, _)| t.max(travel));
            leg.pending_travel = Some((longest, write));
            leg.target = Some(targets[k]);
            leg.unknown = false;
        }
        Ok(())
    }

    /// Sends the brake levels if any changed. A lock while a leg may still move is a fault's lock: the
    /// fault stop's rule for the actuators applies.
    fn send_brakes(&mut self, release: &[bool; LEGS]) -> Result<(), MaestroError> {
        if (0..LEGS).all(|k| self.brakes[k].released == release[k]) {
            return Ok(());
        }
        let locks_all = release.iter().all(|r| !r);
        if locks_all && (0..LEGS).any(|k| self.moving(k)) {
            return self.fault_stop();
        }
        let states = release.map(|r| if r { BrakeState::Released } else { BrakeState::Locked });
        self.card.set_brakes(&self.file, states)?;
        self.note_brakes(release);
        Ok(())
    }

    /// The brake levels just written: their timing starts once the card has them.
    fn note_brakes(&mut self, release: &[bool; LEGS]) {
        let write = self.card.writes();
        for (b, &r) in self.brakes.iter_mut().zip(release) {
            if b.released != r {
                *b = Brake { released: r, since: None, write, engaged: b.engaged };
            }
        }
    }

    fn reading(&self, now: Duration) -> RigReading {
        let device = DeviceReport { pulses: self.pulses.map(Pulse::quarter_micros), errors: self.errors };
        RigReading {
            lengths: self.lengths(),
            engaged: self.brakes.map(|b| b.engaged),
            pose: None,
            settling: self.legs.iter().any(|l| now < l.settling_until || l.pending_travel.is_some()),
            device: Some(device),
        }
    }
}

/// The controller's limits inside both the model's (`safety`) and the calibration's: stroke intersected, the
/// slowest of the model's, the actuator's and the card's ramp speed, the rig file's brake timings.
pub fn safety_within(file: &RigFile, mut safety: SafetyConfig) -> Result<SafetyConfig, CalibrationError> {
    for (k, cal) in file.legs.iter().enumerate() {
        let (model, calibrated) = (safety.stroke[k], Stroke::new(cal.length_min, cal.length_max));
        safety.stroke[k] = model.intersect(&calibrated).ok_or(CalibrationError::StrokeDisjoint {
            leg: k,
            calibrated: calibrated.to_array(),
            model: model.to_array(),
        })?;
        safety.speed[k] = safety.speed[k].min(file.effective_speed(k)?);
    }
    safety.engage_time = file.brakes.engage_time;
    safety.release_time = file.brakes.release_time;
    // A switch waits for engagement and release; the brake time-out must leave room for both.
    safety.brake_timeout =
        safety.brake_timeout.max(3 * file.brakes.engage_time.max(file.brakes.release_time));
    Ok(safety)
}

/// What a pair switch costs on the servo card: the card's settling margin after the last target plus the
/// controller's own stillness time, then the rig file's engage and release times.
pub fn switch_timing(file: &RigFile, model: &RobotModel) -> Result<SwitchTiming, CalibrationError> {
    let t = safety_within(file, SafetyConfig::from_model(model))?.switch_timing();
    Ok(SwitchTiming { settle: file.motion.settle_margin.as_secs_f64() + t.settle, ..t })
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
        _ if e.is_disconnection() => RigError::Lost { message: e.to_string() },
        _ if e.is_link_failure() => RigError::OutOfStep { message: e.to_string() },
        _ => RigError::Device { message: e.to_string() },
    }
}

impl<P: Port> Rig for MaestroRig<P> {
    fn read(&mut self, now: Duration) -> Result<RigReading, RigError> {
        self.advance(now);
        if let Some(why) = &self.switched_off {
            return Err(RigError::Lost { message: why.clone() });
        }
        if !self.card.in_step() {
            self.resync()?;
        }
        self.poll().map_err(|e| self.fail(e))?;
        Ok(self.reading(now))
    }

    fn apply(&mut self, _now: Duration, out: &RigOutput) -> Result<(), RigError> {
        if let Some(why) = &self.switched_off {
            return Err(RigError::Lost { message: why.clone() });
        }
        self.send_brakes(&out.release).map_err(|e| self.fail(e))?;
        self.send_targets(&out.targets).map_err(|e| self.fail(e))
    }

    fn safe_stop(&mut self) {
        let _ = self.fault_stop();
    }
}

impl<P: Port> std::fmt::Debug for MaestroRig<P> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MaestroRig").field("card", &self.card).field("legs", &self.legs).finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_switch_on_the_card_waits_for_its_settling_and_its_brakes() {
        let model = RobotModel::builtin();
        let mut file = RigFile::default();
        file.brakes.engage_time = Duration::from_millis(120);
        file.motion.settle_margin = Duration::from_millis(300);
        let t = switch_timing(&file, &model).unwrap();
        let own = SafetyConfig::from_model(&model).settle_time.as_secs_f64();
        assert!((t.settle - (0.300 + own)).abs() < 1e-12, "{t:?}");
        assert_eq!((t.engage, t.release), (0.120, file.brakes.release_time.as_secs_f64()));
    }

    #[test]
    fn the_limits_are_inside_both_the_model_and_the_calibration() {
        let model = RobotModel::builtin();
        let mut file = RigFile::default();
        file.legs[2].length_min = 0.29;
        file.legs[1].speed = 0.01;
        let safety = safety_within(&file, SafetyConfig::from_model(&model)).unwrap();
        assert_eq!(safety.stroke[2], Stroke::new(0.29, model.legs[2].stroke.max));
        assert_eq!(safety.stroke[0], model.legs[0].stroke);
        assert!(safety.speed[1] <= 0.01 && safety.speed[0] <= model.legs[0].speed);
        assert_eq!(safety.engage_time, file.brakes.engage_time);
        file.legs[3].length_min = 0.40;
        file.legs[3].length_max = 0.45;
        let e = safety_within(&file, SafetyConfig::from_model(&model)).unwrap_err();
        assert!(matches!(e, CalibrationError::StrokeDisjoint { leg: 3, .. }), "{e}");
    }
}
