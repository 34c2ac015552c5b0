//! The safety state machine of the rig controller (SPEC §6), rig-agnostic and pure.
//!
//! It knows the stroke and speed of each actuator, the brake timings and the watchdog time
//! ([`SafetyConfig`]); it takes commands ([`Incoming`]) and what the rig measured ([`RigReading`]) and
//! returns what the rig must do ([`RigOutput`]). It knows nothing of iceoryx2, serial ports, threads or
//! clocks: time is a `Duration` the caller passes in, so every rule can be tested by stepping it.
//!
//! # Safety policy — enforced whatever the commands say
//!
//! 1. **Never more than two brakes released.** Brake outputs are only ever set from a locked pair (its
//!    two complement legs released) or all-locked.
//! 2. **A pair switch locks first.** `SwitchPair(k,l)` from pair `i,j`: freeze the actuators, wait until
//!    they stand still, lock the brakes of `k,l` that are released, wait until every commanded-locked brake
//!    reports engaged *and* `engage_time` has passed, only then release the legs of the old pair that are
//!    not in the new one, and wait `release_time` (and the released report) before the actuators move.
//! 3. **Brakes change only while the actuators stand still:** every target at its goal, every measured
//!    length within `position_tolerance` of its target and the rig not `settling` (a rig that cannot
//!    measure, such as the servo card without feedback, says so until its travel time has passed), for at
//!    least `settle_time`. While brakes are in
//!    transition the targets do not change. The one exception is a fault (below): locking all brakes at
//!    once is the safe reaction even if an actuator is still finishing its last step (≤ speed × one cycle).
//! 4. **Watchdog.** In every mode where brakes may be released (RUNNING, HOLD, SWITCHING), more than
//!    `watchdog` without any command → FAULT (`Faults::WATCHDOG`). Any well-formed or malformed command feeds
//!    it: it watches the liveness of the sender, not its good sense.
//! 5. **FAULT** (watchdog, rig error, bad reading, following error, brake time-out): all brakes locked at
//!    once, the actuator targets held where they are (the last target sent, so nothing jumps), faults
//!    latched; only `Reset` leaves it (to IDLE, still all locked).
//! 6. **Setpoints** with a NaN/infinite length or a length outside the stroke are refused whole and
//!    counted (`refused`, `last_refusal`); so is a setpoint when no pair is free to move (IDLE, SWITCHING,
//!    FAULT). Nothing of a refused setpoint is applied.
//! 7. **Speed: ramped, never rejected.** An accepted setpoint becomes the *goal*; the targets sent to the
//!    rig move towards it by at most `speed_k · dt` per cycle for every leg, the four legs scaled together
//!    (the step vector is shortened, not clipped per leg) so that the motion stays on the straight line in
//!    length space that the plan assumed. A setpoint that needed slowing is counted in `ramped`.
//! 8. The actuators only move in RUNNING, with exactly two brakes commanded released and the rig reporting
//!    exactly those two not engaged and the other two engaged; on a mismatch they hold, and a mismatch that
//!    lasts longer than `brake_timeout` is a fault.
//!
//! # One owner at a time, and a Stop from anyone
//!
//! Every command names its sender. The sender of the SwitchPair that takes the rig out of IDLE owns it;
//! while it does, only its commands feed the watchdog, and every other sender's Setpoint, SwitchPair, Hold
//! and Reset is refused (`Refusal::Owned`). The ownership ends with the owner's own Stop, or when the owner
//! has been silent for longer than the watchdog time while nothing is released (IDLE, FAULT, a Stop's
//! locking) — a FAULT therefore keeps its owner while it still talks, so nobody else can reset the rig under
//! a live executor.
//!
//! A **Stop** is taken from any sender, at any time, and wins over whatever follows it: it ends the
//! ownership, the actuators freeze and every brake locks through the safe sequence, a later SwitchPair
//! waits behind it (it never re-aims the Stop), and when the Stop came from another sender the owner it
//! ended is remembered (`stopped_owner`): every later command of that sender but Stop is refused
//! (`Refusal::Stopped`) until it has been silent for the watchdog time, so a stream that did not notice
//! cannot take the rig back. The locking of a Stop needs nobody to feed the watchdog: it only locks.
//!
//! **A stop is a stop.** The controller counts the Stops it takes (`stops`); every command carries the count
//! its sender saw when it started. A command (but Stop) with an older count comes from a sender that
//! started before the latest Stop, and is refused (`Refusal::StaleStop`): a run that was still connecting
//! when the operator stopped the rig can never take it afterwards; only a sender that started after the
//! Stop can.

pub mod codes;
#[cfg(test)]
mod tests;

pub use codes::{Faults, Mode, Refusal, fault, refusal};

use crate::kinematics::LockedPair;
use crate::model::{LEGS, RobotModel, Stroke};
use crate::roadmap::SwitchTiming;
use std::time::Duration;

/// Limits and timings the controller enforces.
#[derive(Debug, Clone, PartialEq)]
pub struct SafetyConfig {
    /// The lengths each actuator may be driven to, metres.
    pub stroke: [Stroke; LEGS],
    /// Speed limit of each actuator, m/s.
    pub speed: [f64; LEGS],
    /// Longest silence of the command stream while brakes may be released.
    pub watchdog: Duration,
    /// Time a brake needs to engage after its coil is switched off.
    pub engage_time: Duration,
    /// Time a brake needs to release after its coil is energised.
    pub release_time: Duration,
    /// How long the actuators must have stood still before a brake may change.
    pub settle_time: Duration,
    /// A measured length within this of its target counts as arrived, metres.
    pub position_tolerance: f64,
    /// A measured length further than this from its target is a fault, metres.
    pub following_tolerance: f64,
    /// Longest wait for a brake to report the commanded state.
    pub brake_timeout: Duration,
    /// Longest cycle the ramp trusts; a longer gap between steps is ramped as if it were this long.
    pub max_step: Duration,
}

impl SafetyConfig {
    /// Stroke and speed from the model, the timings of SPEC §6 defaults (100 ms watchdog). The stillness and
    /// brake times are the ones the planner prices a pair switch with by default ([`SwitchTiming::default`]),
    /// written there once: a plan's times are the simulated rig's.
    pub fn from_model(model: &RobotModel) -> Self {
        let t = SwitchTiming::default();
        Self {
            stroke: std::array::from_fn(|k| model.legs[k].stroke),
            speed: std::array::from_fn(|k| model.legs[k].speed),
            watchdog: Duration::from_millis(100),
            engage_time: Duration::from_secs_f64(t.engage),
            release_time: Duration::from_secs_f64(t.release),
            settle_time: Duration::from_secs_f64(t.settle),
            position_tolerance: 2e-4,
            following_tolerance: 5e-3,
            brake_timeout: Duration::from_millis(500),
            max_step: Duration::from_millis(20),
        }
    }

    /// What a pair switch costs on this controller: standing still, then its brakes' engage and release
    /// times (the planner's [`SwitchTiming`]).
    pub fn switch_timing(&self) -> SwitchTiming {
        SwitchTiming {
            settle: self.settle_time.as_secs_f64(),
            engage: self.engage_time.as_secs_f64(),
            release: self.release_time.as_secs_f64(),
        }
    }

    fn in_stroke(&self, k: usize, length: f64) -> bool {
        self.stroke[k].contains(length)
    }
}

/// What a command asks for, decoded from the wire.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Request {
    /// Drive the actuators toward these lengths, metres (RUNNING only).
    Setpoint([f64; LEGS]),
    /// Make this the locked pair, through the safe switch.
    SwitchPair(LockedPair),
    /// Stop the actuators where they are, brakes as they are (HOLD).
    Hold,
    /// Leave FAULT (brakes stay locked; mode IDLE).
    Reset,
    /// Stop the actuators, then lock every brake (from any sender; it ends the owner's run).
    Stop,
    /// A command that could not be decoded, and why.
    Malformed(Refusal),
}

/// A command as it arrived.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Incoming {
    /// Who sent it (never 0 for a valid command).
    pub sender: u64,
    /// The sender's number for this command (increasing per sender).
    pub sequence: u64,
    /// When the sender sent it, nanoseconds on the sender's clock.
    pub stamp_ns: u64,
    /// The controller's Stop count as the sender saw it when it started ([`Status::stops`]).
    pub stops: u64,
    /// What it asks for.
    pub request: Request,
}

/// What the controller tells the rig, every cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigOutput {
    /// Actuator targets, metres.
    pub targets: [f64; LEGS],
    /// `true` = energise the brake coil = release the joint. Fail-safe: `false` locks.
    pub release: [bool; LEGS],
}

impl RigOutput {
    /// How many brakes are commanded released (never more than two).
    pub fn released_count(&self) -> usize {
        self.release.iter().filter(|&&r| r).count()
    }
}

/// What the rig measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigReading {
    /// Leg lengths, metres.
    pub lengths: [f64; LEGS],
    /// `true` = the brake holds (measured, or estimated from time where the rig has no sensor).
    pub engaged: [bool; LEGS],
    /// Platform pose `[x, y, z, roll, pitch, yaw]` where the rig knows it (the simulator).
    pub pose: Option<[f64; 6]>,
    /// The rig knows an actuator may still be moving although `lengths` say it arrived (a servo card
    /// without feedback waits out the travel time plus a margin): no brake may change yet.
    pub settling: bool,
    /// What a servo-card rig adds, for the state message only; the controller ignores it.
    pub device: Option<DeviceReport>,
}

/// A servo card's own figures, passed through to the state message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DeviceReport {
    /// The pulse the card reports sending to each actuator, quarter-µs (0: not driving).
    pub pulses: [u16; LEGS],
    /// The last non-empty error register the card reported while running (0: none).
    pub errors: u16,
}

/// A snapshot for the state message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Status {
    /// The mode (IDLE, RUNNING, SWITCHING, HOLD, FAULT).
    pub mode: Mode,
    /// The faults latched since the last Reset.
    pub faults: Faults,
    /// The locked pair when exactly two brakes are commanded released.
    pub pair: Option<LockedPair>,
    /// What the rig is told this cycle.
    pub output: RigOutput,
    /// The newest accepted setpoint, metres (the targets ramp toward it).
    pub goal: [f64; LEGS],
    /// Sequence of the latest command applied.
    pub last_sequence: u64,
    /// The sender's stamp of that command, nanoseconds.
    pub command_stamp_ns: u64,
    /// Commands refused so far.
    pub refused: u64,
    /// Sequence of the latest refused command.
    pub last_refused_sequence: u64,
    /// Why it was refused.
    pub last_refusal: Option<Refusal>,
    /// Setpoints that asked for more than the actuator speed and were slowed.
    pub ramped: u64,
    /// The owner's sender id; 0 = nobody owns the rig.
    pub owner: u64,
    /// Sender of the latest command applied.
    pub last_sender: u64,
    /// Sender of the latest refused command.
    pub last_refused_sender: u64,
    /// The owner the latest Stop from another sender ended, and who sent that Stop (0 = none).
    pub stopped_owner: u64,
    /// See `stopped_owner`.
    pub stopped_by: u64,
    /// Stops taken since start, from any sender.
    pub stops: u64,
    /// The sender of the latest Stop (0 before the first).
    pub last_stop_by: u64,
}

/// A sender the controller remembers, and when it last heard from it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Peer {
    id: u64,
    heard: Duration,
}

/// Who may command the rig (module docs: "One owner at a time").
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Ownership {
    owner: Option<Peer>,
    /// The owner a Stop from someone else ended, refused until it falls silent.
    stopped: Option<Peer>,
    stopped_by: u64,
    /// Stops taken, and the sender of the latest.
    stops: u64,
    last_stop_by: u64,
}

/// Where a switch is going: a pair, or all brakes locked (`None`, a Stop).
type Target = Option<LockedPair>;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Stage {
    /// Waiting for the actuators to stand still.
    Settle,
    /// The new brakes are locking.
    Engage { since: Duration },
    /// The old brakes are releasing.
    Release { since: Duration },
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Idle,
    Running(LockedPair),
    Hold(LockedPair),
    Switching { to: Target, stage: Stage, next: Option<Target> },
    Fault,
}

/// The state machine. Commands go in through [`Controller::command`]; the output changes only in
/// [`Controller::step`].
#[derive(Debug, Clone)]
pub struct Controller {
    cfg: SafetyConfig,
    phase: Phase,
    output: RigOutput,
    goal: [f64; LEGS],
    goal_ramped: bool,
    faults: Faults,
    last_command_at: Option<Duration>,
    last_step: Option<Duration>,
    still_since: Option<Duration>,
    mismatch_since: Option<Duration>,
    counters: Counters,
    owners: Ownership,
}

#[derive(Debug, Clone, Copy, Default)]
struct Counters {
    last_sender: u64,
    last_sequence: u64,
    command_stamp_ns: u64,
    refused: u64,
    last_refused_sender: u64,
    last_refused_sequence: u64,
    last_refusal: Option<Refusal>,
    ramped: u64,
}

impl Controller {
    /// A controller in IDLE, every brake locked, targets at the measured lengths (clamped into the stroke).
    pub fn new(cfg: SafetyConfig, initial: &RigReading) -> Self {
        let targets = std::array::from_fn(|k| {
            let l = initial.lengths[k];
            if l.is_finite() { cfg.stroke[k].clamp(l) } else { cfg.stroke[k].min }
        });
        Self {
            cfg,
            phase: Phase::Idle,
            output: RigOutput { targets, release: [false; LEGS] },
            goal: targets,
            goal_ramped: false,
            faults: Faults::NONE,
            last_command_at: None,
            last_step: None,
            still_since: None,
            mismatch_since: None,
            counters: Counters::default(),
            owners: Ownership::default(),
        }
    }

    /// The safety settings it runs with.
    pub fn config(&self) -> &SafetyConfig {
        &self.cfg
    }

    /// The output of the latest step (the initial all-locked output before the first).
    pub fn output(&self) -> RigOutput {
        self.output
    }

    /// The mode now.
    pub fn mode(&self) -> Mode {
        match self.phase {
            Phase::Idle => Mode::Idle,
            Phase::Running(_) => Mode::Running,
            Phase::Hold(_) => Mode::Hold,
            Phase::Switching { .. } => Mode::Switching,
            Phase::Fault => Mode::Fault,
        }
    }

    /// Everything the state message reports, now.
    pub fn status(&self) -> Status {
        let c = self.counters;
        let pair = LockedPair::of_free(self.output.release);
        Status {
            mode: self.mode(),
            faults: self.faults,
            pair,
            output: self.output,
            goal: self.goal,
            last_sequence: c.last_sequence,
            command_stamp_ns: c.command_stamp_ns,
            refused: c.refused,
            last_refused_sequence: c.last_refused_sequence,
            last_refusal: c.last_refusal,
            ramped: c.ramped,
            owner: self.owners.owner.map_or(0, |p| p.id),
            last_sender: c.last_sender,
            last_refused_sender: c.last_refused_sender,
            stopped_owner: self.owners.stopped.map_or(0, |p| p.id),
            stopped_by: self.owners.stopped_by,
            stops: self.owners.stops,
            last_stop_by: self.owners.last_stop_by,
        }
    }

    /// Takes one command that arrived at `now`. The owner's commands feed the watchdog; never changes the
    /// output itself.
    pub fn command(&mut self, now: Duration, cmd: &Incoming) {
        self.forget_silent(now);
        let refused_before = self.counters.refused;
        if let Some(code) = self.admit(now, cmd) {
            self.refuse(cmd, code);
            return;
        }
        match cmd.request {
            Request::Setpoint(lengths) => self.setpoint(cmd, lengths),
            Request::SwitchPair(pair) => self.request_switch(cmd, Some(pair)),
            Request::Stop => self.request_switch(cmd, None),
            Request::Hold => self.hold(),
            Request::Reset => self.reset(cmd),
            Request::Malformed(code) => self.refuse(cmd, code),
        }
        if self.counters.refused == refused_before {
            self.counters.last_sender = cmd.sender;
            self.counters.last_sequence = cmd.sequence;
            self.counters.command_stamp_ns = cmd.stamp_ns;
        }
    }

    /// Ownership (module docs): `Some(code)` refuses the command before it does anything. Feeds the watchdog
    /// for the owner (and for anyone while nobody owns the rig), takes the ownership for a SwitchPair, ends
    /// it for a Stop.
    fn admit(&mut self, now: Duration, cmd: &Incoming) -> Option<Refusal> {
        let id = cmd.sender;
        let o = &mut self.owners;
        if cmd.request == Request::Stop {
            o.stops += 1;
            o.last_stop_by = id;
            if let Some(owner) = o.owner.take()
                && owner.id != id
            {
                o.stopped = Some(Peer { id: owner.id, heard: now });
                o.stopped_by = id;
            }
            self.last_command_at = Some(now);
            return None;
        }
        if id == 0 {
            return Some(Refusal::NoSender);
        }
        if let Some(stopped) = o.stopped.as_mut().filter(|p| p.id == id) {
            stopped.heard = now;
            return Some(Refusal::Stopped);
        }
        if cmd.stops != o.stops {
            return Some(Refusal::StaleStop);
        }
        match o.owner.as_mut() {
            Some(owner) if owner.id != id => return Some(Refusal::Owned),
            Some(owner) => owner.heard = now,
            None if matches!(cmd.request, Request::SwitchPair(_)) && self.phase != Phase::Fault => {
                o.owner = Some(Peer { id, heard: now });
            }
            None => {}
        }
        self.last_command_at = Some(now);
        None
    }

    /// An owner (or a stopped sender) silent for longer than the watchdog time is gone — but only while
    /// nothing is released: there a silent owner is the watchdog's FAULT, and the FAULT keeps it until then.
    fn forget_silent(&mut self, now: Duration) {
        let gone = |p: &Peer| now.saturating_sub(p.heard) > self.cfg.watchdog;
        if !self.armed() && self.owners.owner.as_ref().is_some_and(gone) {
            self.owners.owner = None;
        }
        if self.owners.stopped.as_ref().is_some_and(gone) {
            self.owners.stopped = None;
        }
    }

    /// Latches a fault found outside the step (e.g. the rig refused the output).
    pub fn fault(&mut self, code: Faults) {
        self.faults |= code;
        self.phase = Phase::Fault;
        self.output.release = [false; LEGS];
        self.goal = self.output.targets;
    }

    /// The process is ending: lock every brake now and hold the targets (mode IDLE, faults kept).
    pub fn shutdown(&mut self) {
        self.output.release = [false; LEGS];
        self.goal = self.output.targets;
        if self.phase != Phase::Fault {
            self.phase = Phase::Idle;
        }
    }

    fn refuse(&mut self, cmd: &Incoming, code: Refusal) {
        self.counters.refused += 1;
        self.counters.last_refused_sender = cmd.sender;
        self.counters.last_refused_sequence = cmd.sequence;
        self.counters.last_refusal = Some(code);
    }

    fn setpoint(&mut self, cmd: &Incoming, lengths: [f64; LEGS]) {
        if lengths.iter().any(|l| !l.is_finite()) {
            return self.refuse(cmd, Refusal::NotFinite);
        }
        if (0..LEGS).any(|k| !self.cfg.in_stroke(k, lengths[k])) {
            return self.refuse(cmd, Refusal::OutOfStroke);
        }
        match self.phase {
            Phase::Running(p) | Phase::Hold(p) => {
                self.phase = Phase::Running(p);
                if self.goal != lengths {
                    self.goal = lengths;
                    self.goal_ramped = false;
                }
            }
            _ => self.refuse(cmd, Refusal::NotRunning),
        }
    }

    fn request_switch(&mut self, cmd: &Incoming, to: Target) {
        match self.phase {
            Phase::Fault if to.is_some() => self.refuse(cmd, Refusal::InFault),
            Phase::Fault => {}
            Phase::Idle if to.is_none() => {}
            Phase::Running(p) | Phase::Hold(p) if Some(p) == to => {}
            Phase::Idle | Phase::Running(_) | Phase::Hold(_) => self.start_switch(to),
            Phase::Switching { to: current, stage, .. } => {
                let (to, stage, next) = match (current, to, stage) {
                    // A Stop is never re-aimed: a pair waits behind it, a second Stop drops that pair.
                    (None, None, _) => (None, stage, None),
                    (None, Some(_), _) => (None, stage, Some(to)),
                    // A Stop takes over any switch at once: one still locking locks the rest too (the
                    // Engage step), one already releasing starts again from the stillness check and locks
                    // what it released (the actuators are frozen throughout).
                    (Some(_), None, Stage::Release { .. }) => (None, Stage::Settle, None),
                    (Some(_), None, _) => (None, stage, None),
                    // Before any brake has moved a switch can simply aim elsewhere; later the request waits
                    // for the switch.
                    (Some(_), _, Stage::Settle) => (to, stage, None),
                    (Some(_), _, _) if current != to => (current, stage, Some(to)),
                    (Some(_), _, _) => (current, stage, None),
                };
                self.phase = Phase::Switching { to, stage, next };
            }
        }
    }

    fn start_switch(&mut self, to: Target) {
        self.goal = self.output.targets;
        self.phase = Phase::Switching { to, stage: Stage::Settle, next: None };
    }

    fn hold(&mut self) {
        if let Phase::Running(p) | Phase::Hold(p) = self.phase {
            self.goal = self.output.targets;
            self.phase = Phase::Hold(p);
        }
    }

    fn reset(&mut self, cmd: &Incoming) {
        if self.phase != Phase::Fault {
            return self.refuse(cmd, Refusal::NotInFault);
        }
        self.faults = Faults::NONE;
        self.phase = Phase::Idle;
        self.goal = self.output.targets;
        self.mismatch_since = None;
    }

    /// Whether brakes may be released (or are about to be): the watchdog watches the owner. The locking
    /// of a Stop is not armed: it only locks, and nobody need be there to feed it.
    fn armed(&self) -> bool {
        match self.phase {
            Phase::Running(_) | Phase::Hold(_) => true,
            // Armed when the switch ends at a pair.
            Phase::Switching { to, next, .. } => next.unwrap_or(to).is_some(),
            Phase::Idle | Phase::Fault => false,
        }
    }

    /// One control cycle at `now`: `reading` is what the rig measured, or the fault code of its failure.
    pub fn step(&mut self, now: Duration, reading: Result<&RigReading, Faults>) -> RigOutput {
        let dt = self.last_step.map_or(Duration::ZERO, |t| now.saturating_sub(t)).min(self.cfg.max_step);
        self.last_step = Some(now);
        self.forget_silent(now);
        let reading = match reading {
            Ok(r) => r,
            Err(code) => {
                self.fault(code);
                return self.output;
            }
        };
        if let Some(code) = self.check(now, reading) {
            self.fault(code);
        }
        if self.phase == Phase::Fault {
            self.output.release = [false; LEGS];
            return self.output;
        }
        self.track_stillness(now, reading);
        match self.phase {
            Phase::Running(p) => self.drive(now, p, reading, dt),
            Phase::Switching { to, stage, next } => self.advance_switch(now, to, stage, next, reading),
            Phase::Idle | Phase::Hold(_) | Phase::Fault => {}
        }
        self.output
    }

    /// The fault this cycle's reading or timing shows, if any.
    fn check(&self, now: Duration, reading: &RigReading) -> Option<Faults> {
        let slack = self.cfg.following_tolerance;
        let bad = (0..LEGS).any(|k| {
            let l = reading.lengths[k];
            !self.cfg.stroke[k].contains_within(l, slack)
        });
        if bad {
            return Some(Faults::BAD_READING);
        }
        if !self.armed() {
            return None;
        }
        if self.last_command_at.is_none_or(|t| now.saturating_sub(t) > self.cfg.watchdog) {
            return Some(Faults::WATCHDOG);
        }
        let following = (0..LEGS).any(|k| (reading.lengths[k] - self.output.targets[k]).abs() > slack);
        following.then_some(Faults::FOLLOWING)
    }

    fn at_rest(&self, reading: &RigReading) -> bool {
        !reading.settling
            && self.goal == self.output.targets
            && (0..LEGS)
                .all(|k| (reading.lengths[k] - self.output.targets[k]).abs() <= self.cfg.position_tolerance)
    }

    fn track_stillness(&mut self, now: Duration, reading: &RigReading) {
        self.still_since = if self.at_rest(reading) { self.still_since.or(Some(now)) } else { None };
    }

    fn settled(&self, now: Duration) -> bool {
        self.still_since.is_some_and(|t| now.saturating_sub(t) >= self.cfg.settle_time)
    }

    /// RUNNING: ramp the targets towards the goal, if the brakes are as they must be.
    fn drive(&mut self, now: Duration, pair: LockedPair, reading: &RigReading, dt: Duration) {
        let brakes_ok = (0..LEGS)
            .all(|k| reading.engaged[k] == pair.is_locked(k) && self.output.release[k] != pair.is_locked(k));
        if !brakes_ok {
            let since = *self.mismatch_since.get_or_insert(now);
            if now.saturating_sub(since) > self.cfg.brake_timeout {
                self.fault(Faults::BRAKE_TIMEOUT);
            }
            return;
        }
        self.mismatch_since = None;
        self.ramp(dt);
    }

    /// Moves the targets towards the goal by at most `speed · dt`, all legs scaled by one factor.
    fn ramp(&mut self, dt: Duration) {
        let dt = dt.as_secs_f64();
        let step: [f64; LEGS] = std::array::from_fn(|k| self.goal[k] - self.output.targets[k]);
        let ratio = (0..LEGS).map(|k| step[k].abs() / (self.cfg.speed[k] * dt)).fold(0.0, f64::max);
        if ratio <= 1.0 {
            self.output.targets = self.goal;
            return;
        }
        if !self.goal_ramped {
            self.goal_ramped = true;
            self.counters.ramped += 1;
        }
        let stroke = self.cfg.stroke;
        for (k, target) in self.output.targets.iter_mut().enumerate() {
            *target = stroke[k].clamp(*target + step[k] / ratio);
        }
    }

    fn advance_switch(
        &mut self,
        now: Duration,
        to: Target,
        stage: Stage,
        next: Option<Target>,
        r: &RigReading,
    ) {
        let locked_in_to = |k: usize| to.is_none_or(|p| p.is_locked(k));
        let new_stage = match stage {
            Stage::Settle => {
                if !self.settled(now) {
                    return;
                }
                // Lock what the new pair needs locked; nothing is released in this step.
                for k in 0..LEGS {
                    self.output.release[k] &= !locked_in_to(k);
                }
                Stage::Engage { since: now }
            }
            Stage::Engage { .. } if (0..LEGS).any(|k| self.output.release[k] && locked_in_to(k)) => {
                // A Stop took over this switch: lock the rest too, and wait for them from now.
                for k in 0..LEGS {
                    self.output.release[k] &= !locked_in_to(k);
                }
                Stage::Engage { since: now }
            }
            Stage::Engage { since } => {
                let engaged = (0..LEGS).all(|k| self.output.release[k] || r.engaged[k]);
                if !(engaged && now.saturating_sub(since) >= self.cfg.engage_time && self.at_rest(r)) {
                    return self.check_brake_timeout(now, since);
                }
                for k in 0..LEGS {
                    self.output.release[k] = !locked_in_to(k);
                }
                Stage::Release { since: now }
            }
            Stage::Release { since } => {
                let released = (0..LEGS).all(|k| r.engaged[k] != self.output.release[k]);
                if !(released && now.saturating_sub(since) >= self.cfg.release_time) {
                    return self.check_brake_timeout(now, since);
                }
                self.finish_switch(to, next);
                return;
            }
        };
        self.phase = Phase::Switching { to, stage: new_stage, next };
    }

    fn check_brake_timeout(&mut self, now: Duration, since: Duration) {
        if now.saturating_sub(since) > self.cfg.brake_timeout {
            self.fault(Faults::BRAKE_TIMEOUT);
        }
    }

    fn finish_switch(&mut self, to: Target, next: Option<Target>) {
        self.phase = match to {
            Some(p) => Phase::Running(p),
            None => Phase::Idle,
        };
        self.goal = self.output.targets;
        self.still_since = None;
        if let Some(n) = next.filter(|n| *n != to) {
            self.start_switch(n);
        }
    }
}
