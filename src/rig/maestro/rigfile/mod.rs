//! The rig file (TOML): how the robot hangs on the Maestro's channels, and the calibration between leg lengths
//! (metres) and pulses (quarter-µs) — the one place where the two units meet.
//!
//! It knows channels, levels, times and the linear length↔pulse map; it does not know the robot's kinematics
//! (the stroke here is the actuator's calibrated range, not the planner's limits) nor the safety policy. Every
//! key is optional: a missing key takes the SPEC §6 default ([`RigFile::default`]), and every value is checked
//! with an error that names the key. `rig.example.toml` at the repository root documents every key.
//!
//! Legs are indexed from 0 here (`legs[0]` is leg 1), as in the TOML array. `raw` is the file as written (the
//! TOML schema); this module is the validated calibration and its conversions.

mod raw;
#[cfg(test)]
mod tests;

use raw::{RawFile, line_of};

use super::protocol::{MAX_CHANNELS, MAX_DEVICE_NUMBER, MAX_U14, OUTPUT_HIGH_THRESHOLD, Protocol, Pulse};
use crate::model::LEGS;
use std::time::Duration;
use thiserror::Error;

/// The stroke of the built-in robot's actuators (URDF `legN_slide` limits), metres.
pub const DEFAULT_STROKE: [f64; 2] = [0.2807, 0.3807];
/// The built-in robot's actuator speed (URDF `legN_slide` velocity), m/s.
pub const DEFAULT_ACTUATOR_SPEED: f64 = 0.020;
/// Analog inputs (channels 0–11 of a Mini Maestro) read 0–1023 for 0–5 V.
pub const MAX_ANALOG_INPUT: u16 = 1023;
/// Only channels 0–11 are analog inputs on the Mini Maestros.
pub const ANALOG_CHANNELS: u8 = 12;
/// Lengths this close outside the calibrated range count as the range's end (floating-point noise).
pub const LENGTH_TOLERANCE: f64 = 1e-9;
/// Largest time value accepted (catches seconds typed into a millisecond key).
const MAX_TIME_MS: u64 = 60_000;

/// A rig file that cannot be used, with the file it came from.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{source_name}: {kind}")]
pub struct RigFileError {
    /// The file's path as given (or the name passed to [`RigFile::from_toml_str`]).
    pub source_name: String,
    /// What is wrong with it.
    pub kind: RigFileErrorKind,
}

/// What is wrong with a rig file. Keys are TOML paths (`legs[2].pulse_max_us`; `legs[0]` is leg 1).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RigFileErrorKind {
    /// The file could not be read ([`crate::fsutil::read_text`]'s refusal or the OS error, as a message).
    #[error("cannot read the file: {0}")]
    Io(String),
    /// The text is not TOML, or has a key the schema does not know or a value of the wrong type.
    #[error("line {line}: {message}")]
    Syntax {
        /// The line of the error, 1-based.
        line: usize,
        /// The TOML parser's message (its first line).
        message: String,
    },
    /// `[[legs]]` has neither four entries nor none.
    #[error("legs has {found} entries, expected {LEGS} (leg 1 first) or none for the defaults")]
    LegCount {
        /// How many it has.
        found: usize,
    },
    /// A value outside what its key allows (a channel beyond the card, a zero time, a brake level on the
    /// wrong side of 6000, a speed the card cannot express, ...).
    #[error("{key} = {value} must be {requirement}")]
    OutOfRange {
        /// The key's TOML path.
        key: String,
        /// The value as read, in the key's unit.
        value: String,
        /// What the value must be.
        requirement: String,
    },
    /// A maximum not above its minimum (`pulse_max_us` over `pulse_min_us`, `length_max_m` over
    /// `length_min_m`).
    #[error("{key} = {value} must be above {other_key} = {other_value}")]
    NotAbove {
        /// The maximum's TOML path.
        key: String,
        /// Its value.
        value: String,
        /// The minimum's key within the same leg.
        other_key: String,
        /// Its value.
        other_value: String,
    },
    /// Two keys (actuator, brake or feedback channels) name the same channel.
    #[error("{key} = {channel} is also used by {other_key}")]
    ChannelClash {
        /// The later key's TOML path.
        key: String,
        /// The shared channel, 0-based as on the card.
        channel: u8,
        /// The earlier key that took it.
        other_key: String,
    },
    /// `serial.protocol` is neither `"compact"` nor `"pololu"`.
    #[error("serial.protocol = \"{found}\" must be \"compact\" or \"pololu\"")]
    UnknownProtocol {
        /// The value written.
        found: String,
    },
}

/// A conversion the calibration refuses. Legs are 0-based in the fields, 1-based in the messages.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CalibrationError {
    /// A leg index of 4 or more.
    #[error("there is no leg index {leg} (legs are 0..{LEGS})")]
    NoLeg {
        /// The index asked for.
        leg: usize,
    },
    /// A length outside the leg's calibrated `[length_min, length_max]` (beyond [`LENGTH_TOLERANCE`]).
    #[error("leg {}: length {length} m is outside the calibrated stroke [{min}, {max}] m", leg + 1)]
    OutOfStroke {
        /// The leg, 0-based.
        leg: usize,
        /// The length asked for, metres.
        length: f64,
        /// The calibrated shortest length, metres.
        min: f64,
        /// The calibrated longest length, metres.
        max: f64,
    },
    /// A pulse outside the leg's calibrated `[pulse_min, pulse_max]` (such as [`Pulse::OFF`]).
    #[error("leg {}: pulse {pulse} is outside the calibrated range [{min}, {max}]", leg + 1)]
    PulseOutOfRange {
        /// The leg, 0-based.
        leg: usize,
        /// The pulse to convert.
        pulse: Pulse,
        /// The calibrated shortest pulse.
        min: Pulse,
        /// The calibrated longest pulse.
        max: Pulse,
    },
    /// A speed that rounds down to 0 Set Speed units (which the card reads as unlimited) or exceeds
    /// [`MAX_U14`] with this leg's calibration.
    #[error("leg {}: speed {m_per_s} m/s is {units:.3} Maestro speed units, outside 1..={MAX_U14}", leg + 1)]
    SpeedNotRepresentable {
        /// The leg, 0-based.
        leg: usize,
        /// The speed asked for, m/s.
        m_per_s: f64,
        /// The speed in the card's (0.25 µs)/(10 ms), before rounding down.
        units: f64,
    },
    /// The leg's calibrated length range and the model's stroke do not overlap: no length is both
    /// reachable and calibrated ([`safety_within`](super::safety_within)).
    #[error(
        "leg {}: the rig file's calibration {:.4}..{:.4} m does not overlap the model's stroke {:.4}..{:.4} m",
        leg + 1, calibrated[0], calibrated[1], model[0], model[1]
    )]
    StrokeDisjoint {
        /// The leg, 0-based.
        leg: usize,
        /// The rig file's `[length_min, length_max]`, metres.
        calibrated: [f64; 2],
        /// The stroke the controller was given for the leg (the model's), metres.
        model: [f64; 2],
    },
}

/// A brake's commanded state. Brakes are fail-safe: de-energised (output low) = locked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BrakeState {
    /// Output low ([`BrakeSettings::lock_target`]): the coil is off and the brake holds the joint.
    Locked,
    /// Output high ([`BrakeSettings::release_target`]): the coil is energised and the joint is free.
    Released,
}

/// Serial link settings.
#[derive(Debug, Clone, PartialEq)]
pub struct SerialSettings {
    /// Baud rate. The USB command port ignores it; it matters on the TTL port.
    pub baud: u32,
    /// How long the host waits for a whole reply, from its query's sending, before calling the card silent
    /// (also the quiet interval of a resynchronisation's drain).
    pub reply_timeout: Duration,
    /// The serial timeout configured on the card (Control Center), or `None` if disabled. The card goes home
    /// (brakes locked) when it hears nothing for this long, so the host must talk more often than that.
    pub card_timeout: Option<Duration>,
    /// How the commands are framed (with the device number for [`Protocol::Pololu`]).
    pub protocol: Protocol,
}

/// Brake output levels and timing.
#[derive(Debug, Clone, PartialEq)]
pub struct BrakeSettings {
    /// Target that energises the coil (releases the joint): at least 6000 drives the output high.
    pub release_target: Pulse,
    /// Target that de-energises the coil (locks the joint): below 6000 drives the output low.
    pub lock_target: Pulse,
    /// Time from "output low" until the brake holds (assumption until measured on the rig).
    pub engage_time: Duration,
    /// Time from "output high" until the joint is free (assumption until measured on the rig).
    pub release_time: Duration,
}

/// Motion settings shared by the actuators.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionSettings {
    /// Added to every computed travel time before the actuators are taken to stand still.
    pub settle_margin: Duration,
    /// Set Acceleration value for the actuator channels, (0.25 µs)/(10 ms)/(80 ms), 0 = unlimited, max 255.
    pub acceleration: u16,
    /// The actuators stop where they are, and stay there, when their pulses stop (measured on the rig).
    /// Only then does a fault stop switch off the pulses of an actuator that may still be moving; default
    /// `false`: a fault stop leaves every actuator its last target (docs/maestro.md, "Fault stop").
    pub pulses_off_stops_actuator: bool,
}

/// Position feedback of one actuator: the potentiometer of a feedback linear servo on an analog input.
#[derive(Debug, Clone, PartialEq)]
pub struct Feedback {
    /// An analog input channel (0–11).
    pub channel: u8,
    /// Reading (0–1023) at the stroke minimum (`length_min`); linear between it and `raw_at_max`.
    pub raw_at_min: u16,
    /// Reading (0–1023) at the stroke maximum (`length_max`); differs from `raw_at_min`, may be below it.
    pub raw_at_max: u16,
}

/// One leg: its channels and its length↔pulse calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct LegCalibration {
    /// The servo channel of the leg's linear actuator (0-based, as on the card).
    pub actuator_channel: u8,
    /// The digital-output channel of the leg's brake (0-based, as on the card).
    pub brake_channel: u8,
    /// Pulse at the stroke minimum (fully retracted).
    pub pulse_min: Pulse,
    /// Pulse at the stroke maximum (fully extended); above `pulse_min`.
    pub pulse_max: Pulse,
    /// Leg length at `pulse_min`, metres (base joint centre to spherical joint centre).
    pub length_min: f64,
    /// Leg length at `pulse_max`, metres; above `length_min`, linear between.
    pub length_max: f64,
    /// The actuator's real speed, m/s: sets the card's Set Speed and the travel times.
    pub speed: f64,
    /// The actuator's position potentiometer, if it has one wired (`None`: lengths are estimated).
    pub feedback: Option<Feedback>,
}

/// The rig file, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct RigFile {
    /// `[serial]`: the link to the card.
    pub serial: SerialSettings,
    /// `[brakes]`: output levels and timings.
    pub brakes: BrakeSettings,
    /// `[motion]`: what the actuators share.
    pub motion: MotionSettings,
    /// `[[legs]]`: channels and calibration, leg 1 at index 0.
    pub legs: [LegCalibration; LEGS],
}

impl Default for RigFile {
    /// SPEC §6: actuators on 0–3, brakes on 4–7, 1000–2000 µs over the built-in stroke, release 8000 / lock
    /// 4000, compact protocol.
    fn default() -> Self {
        RigFile {
            serial: SerialSettings {
                baud: 115_200,
                reply_timeout: Duration::from_millis(100),
                card_timeout: Some(Duration::from_millis(500)),
                protocol: Protocol::Compact,
            },
            brakes: BrakeSettings {
                release_target: qus(8000),
                lock_target: qus(4000),
                engage_time: Duration::from_millis(50),
                release_time: Duration::from_millis(50),
            },
            motion: MotionSettings {
                settle_margin: Duration::from_millis(200),
                acceleration: 0,
                pulses_off_stops_actuator: false,
            },
            legs: std::array::from_fn(default_leg),
        }
    }
}

fn default_leg(index: usize) -> LegCalibration {
    LegCalibration {
        actuator_channel: index as u8,
        brake_channel: (LEGS + index) as u8,
        pulse_min: qus(4000),
        pulse_max: qus(8000),
        length_min: DEFAULT_STROKE[0],
        length_max: DEFAULT_STROKE[1],
        speed: DEFAULT_ACTUATOR_SPEED,
        feedback: None,
    }
}

/// A default pulse (known to fit 14 bits).
fn qus(quarter_us: u16) -> Pulse {
    Pulse::from_quarter_micros(quarter_us).expect("a 14-bit default")
}

impl RigFile {
    /// Parses and validates a rig file; `source_name` (usually the path) prefixes every error message.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<RigFile, RigFileError> {
        let wrap = |kind| RigFileError { source_name: source_name.to_string(), kind };
        let raw: RawFile = toml::from_str(text).map_err(|e| {
            let line = e.span().map_or(1, |s| line_of(text, s.start));
            // toml's message can span lines (it quotes the source); keep the first, we give the line number.
            let message = e.message().lines().next().unwrap_or("invalid TOML").trim().to_string();
            wrap(RigFileErrorKind::Syntax { line, message })
        })?;
        raw.validate().map_err(wrap)
    }

    /// Reads and validates a rig file from disk.
    pub fn load(path: &std::path::Path) -> Result<RigFile, RigFileError> {
        let name = path.display().to_string();
        let text = crate::fsutil::read_text(path, crate::fsutil::FileKind::Rig).map_err(|e| {
            RigFileError { source_name: name.clone(), kind: RigFileErrorKind::Io(e.to_string()) }
        })?;
        Self::from_toml_str(&text, &name)
    }

    fn leg(&self, leg: usize) -> Result<&LegCalibration, CalibrationError> {
        self.legs.get(leg).ok_or(CalibrationError::NoLeg { leg })
    }

    /// The pulse that puts leg `leg` (0-based) at `metres`. Lengths outside the calibrated stroke are refused.
    pub fn length_to_pulse(&self, leg: usize, metres: f64) -> Result<Pulse, CalibrationError> {
        let c = self.leg(leg)?;
        let (min, max) = (c.length_min, c.length_max);
        if !(metres >= min - LENGTH_TOLERANCE && metres <= max + LENGTH_TOLERANCE) {
            return Err(CalibrationError::OutOfStroke { leg, length: metres, min, max });
        }
        let fraction = ((metres - min) / (max - min)).clamp(0.0, 1.0);
        let micros = c.pulse_min.micros() + fraction * (c.pulse_max.micros() - c.pulse_min.micros());
        Ok(Pulse::from_micros(micros).expect("between two valid pulses"))
    }

    /// The length of leg `leg` that `pulse` stands for. Pulses outside the calibrated range (including
    /// [`Pulse::OFF`], a channel sending nothing) are refused.
    pub fn pulse_to_length(&self, leg: usize, pulse: Pulse) -> Result<f64, CalibrationError> {
        let c = self.leg(leg)?;
        if pulse < c.pulse_min || pulse > c.pulse_max {
            return Err(CalibrationError::PulseOutOfRange { leg, pulse, min: c.pulse_min, max: c.pulse_max });
        }
        let fraction =
            (pulse.micros() - c.pulse_min.micros()) / (c.pulse_max.micros() - c.pulse_min.micros());
        Ok(c.length_min + fraction * (c.length_max - c.length_min))
    }

    /// The Set Speed value for leg `leg` moving at `m_per_s`: (0.25 µs)/(10 ms), rounded down so that the card's
    /// ramp is never faster than asked (the actuator then follows the ramp). A speed that rounds to 0 (which
    /// the card reads as "unlimited") or beyond 14 bits is refused.
    pub fn speed_to_maestro(&self, m_per_s: f64, leg: usize) -> Result<u16, CalibrationError> {
        self.leg(leg)?.speed_units(m_per_s, leg)
    }

    /// How long leg `leg` needs to travel from `from_m` to `to_m` and settle: the slower of the actuator's real
    /// speed and the card's ramp (Set Speed rounds down), plus the settle margin.
    pub fn travel_time(&self, leg: usize, from_m: f64, to_m: f64) -> Result<Duration, CalibrationError> {
        let secs = (to_m - from_m).abs() / self.effective_speed(leg)?;
        Ok(Duration::from_secs_f64(secs) + self.motion.settle_margin)
    }

    /// The speed leg `leg` really moves at, m/s: the slower of the actuator's real speed and the card's ramp
    /// (Set Speed rounds down). Anything that drives the leg faster leaves the actuator behind.
    pub fn effective_speed(&self, leg: usize) -> Result<f64, CalibrationError> {
        let c = self.leg(leg)?;
        Ok(c.speed.min(c.ramp_speed(c.speed_units(c.speed, leg)?)))
    }

    /// The travel time over the whole stroke: the wait when where the actuator stands is not known.
    pub fn full_stroke_time(&self, leg: usize) -> Result<Duration, CalibrationError> {
        let c = self.leg(leg)?;
        self.travel_time(leg, c.length_min, c.length_max)
    }

    /// The length a feedback reading stands for (`None` if the leg has no feedback). Not clamped: a reading a
    /// little beyond the calibration is what the sensor says.
    pub fn feedback_to_length(&self, leg: usize, raw: u16) -> Result<Option<f64>, CalibrationError> {
        let c = self.leg(leg)?;
        Ok(c.feedback.as_ref().map(|f| {
            let fraction = (f64::from(raw) - f64::from(f.raw_at_min))
                / (f64::from(f.raw_at_max) - f64::from(f.raw_at_min));
            c.length_min + fraction * (c.length_max - c.length_min)
        }))
    }

    /// The target for a brake state.
    pub fn brake_target(&self, state: BrakeState) -> Pulse {
        match state {
            BrakeState::Locked => self.brakes.lock_target,
            BrakeState::Released => self.brakes.release_target,
        }
    }

    /// The actuator channels, leg 1 first.
    pub fn actuator_channels(&self) -> [u8; LEGS] {
        std::array::from_fn(|i| self.legs[i].actuator_channel)
    }

    /// The brake channels, leg 1 first.
    pub fn brake_channels(&self) -> [u8; LEGS] {
        std::array::from_fn(|i| self.legs[i].brake_channel)
    }
}

impl LegCalibration {
    /// Quarter-microseconds per metre of leg length.
    fn quarter_us_per_metre(&self) -> f64 {
        f64::from(self.pulse_max.quarter_micros() - self.pulse_min.quarter_micros())
            / (self.length_max - self.length_min)
    }

    fn speed_units(&self, m_per_s: f64, leg: usize) -> Result<u16, CalibrationError> {
        // One unit is a quarter-µs per 10 ms.
        let units = m_per_s * self.quarter_us_per_metre() * 0.01;
        // The small allowance keeps an exact value (0.02 m/s → 8.0) from flooring to 7.999… → 7.
        let floored = (units + 1e-9).floor();
        if !(1.0..=f64::from(MAX_U14)).contains(&floored) {
            return Err(CalibrationError::SpeedNotRepresentable { leg, m_per_s, units });
        }
        Ok(floored as u16)
    }

    /// The leg speed (m/s) of the card's ramp at `units` of Set Speed.
    fn ramp_speed(&self, units: u16) -> f64 {
        f64::from(units) * 100.0 / self.quarter_us_per_metre()
    }
}
