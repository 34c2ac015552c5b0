//! The card's commands by name, and the start-up and shutdown sequences of SPEC §6.

use super::{Answer, Maestro, MaestroError, Port, Query, contiguous};
use crate::model::LEGS;
use crate::rig::maestro::protocol::{Command, MaestroErrors, Pulse};
use crate::rig::maestro::rigfile::{BrakeState, RigFile};

/// How an actuator was left by [`Maestro::startup`] or [`Maestro::hold_actuators`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActuatorHold {
    /// The card was sending this pulse; its target is now that pulse, so any ramp stops there.
    Held(Pulse),
    /// The card was sending no pulses (position 0): nothing was sent, the actuator stays where it was and
    /// nobody knows where that is (unless feedback says). Its first target makes it travel at full speed
    /// from an unknown place: wait [`RigFile::full_stroke_time`] before trusting it stands still.
    Off,
}

/// What start-up found.
#[derive(Debug, Clone, PartialEq)]
pub struct StartupReport {
    /// The card's error register as start-up read it (reading clears it on the card).
    pub errors: MaestroErrors,
    /// How start-up left each actuator, leg 1 first.
    pub actuators: [ActuatorHold; LEGS],
    /// Measured lengths of the legs with declared feedback, metres.
    pub feedback: [Option<f64>; LEGS],
}

/// What shutdown did: every brake output low; the actuators keep the last target this host sent (`None`:
/// it sent none), which the card ramps to — nothing was read to decide it.
#[derive(Debug, Clone, PartialEq)]
pub struct ShutdownReport {
    /// The last target this host sent to each actuator, leg 1 first.
    pub targets: [Option<Pulse>; LEGS],
}

impl<P: Port> Maestro<P> {
    /// One channel's target (Set Target): a pulse, an output level, or [`Pulse::OFF`].
    pub fn set_target(&mut self, channel: u8, target: Pulse) -> Result<(), MaestroError> {
        self.send(&Command::SetTarget { channel, target })
    }

    /// Targets for the contiguous channels `first_channel, first_channel + 1, …` in one write.
    pub fn set_targets(&mut self, first_channel: u8, targets: &[Pulse]) -> Result<(), MaestroError> {
        self.send(&Command::SetMultipleTargets { first_channel, targets: targets.to_vec() })
    }

    /// Speed limit in (0.25 µs)/(10 ms); 0 = unlimited.
    pub fn set_speed(&mut self, channel: u8, speed: u16) -> Result<(), MaestroError> {
        self.send(&Command::SetSpeed { channel, speed })
    }

    /// Acceleration limit in (0.25 µs)/(10 ms)/(80 ms); 0 = unlimited.
    pub fn set_acceleration(&mut self, channel: u8, acceleration: u16) -> Result<(), MaestroError> {
        self.send(&Command::SetAcceleration { channel, acceleration })
    }

    /// The pulse the card is sending on a servo or output channel (not the actuator's physical position).
    pub fn get_position(&mut self, channel: u8) -> Result<Pulse, MaestroError> {
        match self.query(Query::Position(channel))? {
            Answer::Pulse(p) => Ok(p),
            other => unreachable!("Get Position answered {other:?}"),
        }
    }

    /// The reading of a channel configured as an input: 0–1023 for 0–5 V on an analog channel.
    pub fn read_input(&mut self, channel: u8) -> Result<u16, MaestroError> {
        match self.query(Query::Input(channel))? {
            Answer::Input(raw) => Ok(raw),
            other => unreachable!("Get Position answered {other:?}"),
        }
    }

    /// Whether a speed- or acceleration-limited ramp is still running (Mini Maestro only).
    pub fn get_moving_state(&mut self) -> Result<bool, MaestroError> {
        match self.query(Query::MovingState)? {
            Answer::Moving(m) => Ok(m),
            other => unreachable!("Get Moving State answered {other:?}"),
        }
    }

    /// The error register; the card clears it on this read.
    pub fn get_errors(&mut self) -> Result<MaestroErrors, MaestroError> {
        match self.query(Query::Errors)? {
            Answer::Errors(e) => Ok(e),
            other => unreachable!("Get Errors answered {other:?}"),
        }
    }

    /// Sends every channel to its home setting (as configured in the Control Center).
    pub fn go_home(&mut self) -> Result<(), MaestroError> {
        self.send(&Command::GoHome)
    }

    /// Targets for the given channels: one Set Multiple Targets when they are a contiguous block (the 4
    /// actuators, the 4 brakes by default), else one Set Target each.
    pub fn set_channel_targets(&mut self, channels: &[u8], targets: &[Pulse]) -> Result<(), MaestroError> {
        debug_assert_eq!(channels.len(), targets.len());
        match contiguous(channels) {
            Some(first) if channels.len() > 1 => self.set_targets(first, targets),
            _ => channels.iter().zip(targets).try_for_each(|(&c, &t)| self.set_target(c, t)),
        }
    }

    /// The four actuator targets (leg 1 first), in one write when the channels allow.
    pub fn set_actuator_pulses(&mut self, rig: &RigFile, pulses: [Pulse; LEGS]) -> Result<(), MaestroError> {
        self.set_channel_targets(&rig.actuator_channels(), &pulses)
    }

    /// The four actuator targets for leg lengths in metres; nothing is sent if any length is outside its
    /// calibrated stroke.
    pub fn set_lengths(&mut self, rig: &RigFile, lengths: [f64; LEGS]) -> Result<(), MaestroError> {
        let mut pulses = [Pulse::OFF; LEGS];
        for (leg, &length) in lengths.iter().enumerate() {
            pulses[leg] = rig.length_to_pulse(leg, length)?;
        }
        self.set_actuator_pulses(rig, pulses)
    }

    /// The four brake outputs (leg 1 first), in one write when the channels allow. No rule is checked here;
    /// while the link is unverified only locking goes out.
    pub fn set_brakes(&mut self, rig: &RigFile, states: [BrakeState; LEGS]) -> Result<(), MaestroError> {
        let targets = states.map(|s| rig.brake_target(s));
        self.set_channel_targets(&rig.brake_channels(), &targets)
    }

    /// Every brake output low: the safe state, sent whatever the link's state.
    pub fn lock_brakes(&mut self, rig: &RigFile) -> Result<(), MaestroError> {
        self.set_brakes(rig, [BrakeState::Locked; LEGS])
    }

    /// The pulses the card is sending to the four actuators (leg 1 first).
    pub fn actuator_pulses(&mut self, rig: &RigFile) -> Result<[Pulse; LEGS], MaestroError> {
        let mut pulses = [Pulse::OFF; LEGS];
        for (leg, channel) in rig.actuator_channels().into_iter().enumerate() {
            pulses[leg] = self.get_position(channel)?;
        }
        Ok(pulses)
    }

    /// The brake outputs as the card drives them (leg 1 first): an output channel's position at or above 6000
    /// is high (released). This is the card's output level, not a measurement of the brake itself.
    pub fn brake_states(&mut self, rig: &RigFile) -> Result<[BrakeState; LEGS], MaestroError> {
        let mut states = [BrakeState::Locked; LEGS];
        for (leg, channel) in rig.brake_channels().into_iter().enumerate() {
            if self.get_position(channel)?.is_output_high() {
                states[leg] = BrakeState::Released;
            }
        }
        Ok(states)
    }

    /// Measured leg lengths from the feedback inputs the rig file declares (`None` for legs without).
    pub fn read_feedback_lengths(&mut self, rig: &RigFile) -> Result<[Option<f64>; LEGS], MaestroError> {
        let mut lengths = [None; LEGS];
        for (leg, cal) in rig.legs.iter().enumerate() {
            if let Some(f) = &cal.feedback {
                let raw = self.read_input(f.channel)?;
                lengths[leg] = rig.feedback_to_length(leg, raw)?;
            }
        }
        Ok(lengths)
    }

    /// Stops every actuator where the card's ramp is now: each driven channel's target becomes its current
    /// pulse, read in step; channels the card is not driving are left alone. (Start-up only: a hold sent
    /// while a ramp runs lands a little behind it.)
    pub fn hold_actuators(&mut self, rig: &RigFile) -> Result<[ActuatorHold; LEGS], MaestroError> {
        let pulses = self.actuator_pulses(rig)?;
        let channels = rig.actuator_channels();
        let driven: Vec<usize> = (0..LEGS).filter(|&i| pulses[i] != Pulse::OFF).collect();
        let held_channels: Vec<u8> = driven.iter().map(|&i| channels[i]).collect();
        let held_pulses: Vec<Pulse> = driven.iter().map(|&i| pulses[i]).collect();
        self.set_channel_targets(&held_channels, &held_pulses)?;
        Ok(pulses.map(|p| if p == Pulse::OFF { ActuatorHold::Off } else { ActuatorHold::Held(p) }))
    }

    /// Start-up (SPEC §6): nothing from before is trusted, so it begins with a resynchronisation — every
    /// brake output low (first, because it is the safe state and needs no knowledge of the actuators), the
    /// line drained, then the probe, whose Get Errors is the card's answer (its bits are reported, not
    /// judged); then speed and acceleration per actuator channel; then every actuator held where the card has
    /// it (readings in step, checked against the calibrated range); then the feedback inputs, if any.
    pub fn startup(&mut self, rig: &RigFile) -> Result<StartupReport, MaestroError> {
        self.configure(rig);
        self.mark_out_of_step("start-up");
        let (channels, lows): (Vec<u8>, Vec<Pulse>) = self.brakes.iter().copied().unzip();
        self.set_channel_targets(&channels, &lows)?;
        let errors = self.resync_blocking()?;
        for (leg, cal) in rig.legs.iter().enumerate() {
            let speed = rig.speed_to_maestro(cal.speed, leg)?;
            self.set_speed(cal.actuator_channel, speed)?;
            self.set_acceleration(cal.actuator_channel, rig.motion.acceleration)?;
        }
        let actuators = self.hold_actuators(rig)?;
        let feedback = self.read_feedback_lengths(rig)?;
        Ok(StartupReport { errors, actuators, feedback })
    }

    /// Shutdown (SPEC §6): every brake output low, whatever the link's state. The actuators keep the last
    /// target this host sent (the card ramps there anyway): nothing is read to decide otherwise, so an
    /// out-of-step link cannot send them anywhere (docs/maestro.md, "Fault stop").
    pub fn shutdown(&mut self, rig: &RigFile) -> Result<ShutdownReport, MaestroError> {
        self.lock_brakes(rig)?;
        Ok(ShutdownReport { targets: rig.actuator_channels().map(|c| self.last_target(c)) })
    }
}
