//! Plausibility of the card's replies: what the host knows of each channel's pulse from what it sent, and
//! whether a Get Position fits it. Pure bookkeeping on host times (`Instant`s passed in); no I/O.
//!
//! A channel's pulse can only be where the host's own commands allow:
//! - **Range.** An actuator (servo) channel sends a pulse within its calibrated range, or 0 while it may be
//!   off (not driven since power-up, or sent target 0); a brake (output) channel is at one of its two levels;
//!   an analog input reads 0–1023.
//! - **Ramp.** From its last accepted reading the pulse moves only towards the targets sent since, at most
//!   `speed` quarter-µs per 10 ms ramp tick (the Set Speed the host sent; no speed = it jumps). So it stays
//!   inside the hull of that reading and those targets, and within `speed × (ticks + TOLERANCE_TICKS)` of
//!   the reading. It may also not have moved at all: a card that was late applies its targets late, so the
//!   check never demands progress, only that the pulse did not go where nothing sent it.
//! - **Times, erring wide.** A reading was sampled between its query's write (`sent`) and the reply's arrival
//!   (`observed`): it anchors at `sent` (its motion after the sample is counted from the earliest instant), it
//!   is checked at `observed` (the most ticks it can have moved). The card applies bytes in order, so the
//!   target in force at the sample is the last one written before the query; later ones are still ahead.
//!
//! [`TOLERANCE_TICKS`] (two ramp periods, 20 ms) covers the card's ramp timer running unsynchronised to the
//! host clock and the USB frame in which a reply waits; [`VALUE_TOLERANCE`] the card's rounding.

use super::protocol::{MAX_CHANNELS, MAX_U14, Pulse};
use std::time::{Duration, Instant};

/// The card's ramp period: speed is in quarter-µs per this.
pub const RAMP_PERIOD: Duration = Duration::from_millis(10);
/// Ramp ticks allowed beyond the ticks that fit between the anchor and the reply.
pub const TOLERANCE_TICKS: u32 = 2;
/// Quarter-µs allowed beyond the ramp.
pub const VALUE_TOLERANCE: u16 = 1;
/// Largest reading of an analog input.
pub const MAX_INPUT: u16 = 1023;

/// What a channel is, as the rig file says.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Role {
    /// Not in the rig file: any 14-bit value.
    #[default]
    Unknown,
    /// An actuator: a pulse in `[min, max]`, or 0 while the channel may be off.
    Servo {
        /// The calibrated shortest pulse (`LegCalibration::pulse_min`).
        min: Pulse,
        /// The calibrated longest pulse (`LegCalibration::pulse_max`).
        max: Pulse,
    },
    /// A brake: exactly one of the two levels.
    Output {
        /// The level that locks the brake (`BrakeSettings::lock_target`).
        low: Pulse,
        /// The level that releases it (`BrakeSettings::release_target`).
        high: Pulse,
    },
    /// A feedback potentiometer: 0–1023.
    Input,
}

/// Why a reading cannot be the card's.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Implausible {
    /// An actuator's pulse outside its calibrated range (and not 0 while the channel may be off).
    #[error("{value} is outside the calibrated range {min}..={max} (or 0, off)")]
    OutOfRange {
        /// The pulse read, quarter-µs.
        value: u16,
        /// The calibrated shortest pulse, quarter-µs.
        min: u16,
        /// The calibrated longest pulse, quarter-µs.
        max: u16,
    },
    /// A brake output at neither of its two levels.
    #[error("{value} is neither output level ({low} low, {high} high)")]
    NotALevel {
        /// The level read, quarter-µs.
        value: u16,
        /// The locking level, quarter-µs.
        low: u16,
        /// The releasing level, quarter-µs.
        high: u16,
    },
    /// A pulse where neither the last accepted reading nor the targets sent since, at the speed sent, can
    /// have taken it by now (in the resynchronisation probe: a brake not at its low level).
    #[error("{value} is off the ramp: the targets sent allow {lo}..={hi} now")]
    OffTheRamp {
        /// The pulse read, quarter-µs.
        value: u16,
        /// The smallest pulse allowed now, quarter-µs.
        lo: u16,
        /// The largest pulse allowed now, quarter-µs.
        hi: u16,
    },
    /// An analog input reading above [`MAX_INPUT`].
    #[error("{value} is beyond an analog input's {MAX_INPUT}")]
    NotAnInput {
        /// The reading.
        value: u16,
    },
    /// A Get Errors reply with bits the card does not document (any above bit 8).
    #[error("error register {value:#06x} has bits the card never sets")]
    ErrorBits {
        /// The register as read.
        value: u16,
    },
}

/// Where a channel's pulse was: an accepted reading and the targets it may have headed for since.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Anchor {
    value: u16,
    /// The earliest instant the reading can have been sampled.
    at: Instant,
    /// Hull of the targets in force at the sample and sent since.
    toward: (u16, u16),
}

/// One channel as the host knows it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ChannelWatch {
    /// What the channel is, which sets the values it can read.
    pub role: Role,
    /// Set Speed as sent by this host (`None`: never sent; 0 and `None` mean the pulse jumps).
    speed: Option<u16>,
    /// The last target this host sent.
    target: Option<u16>,
    anchor: Option<Anchor>,
    /// Hull of the target in force when the outstanding query went out and the targets sent since.
    since_query: Option<(u16, u16)>,
}

fn hull(h: Option<(u16, u16)>, v: u16) -> (u16, u16) {
    h.map_or((v, v), |(lo, hi)| (lo.min(v), hi.max(v)))
}

fn ticks(d: Duration) -> u32 {
    (d.as_nanos() / RAMP_PERIOD.as_nanos()) as u32 + 1
}

impl ChannelWatch {
    /// The last target this host sent, quarter-µs (`None`: none yet).
    pub fn target(&self) -> Option<u16> {
        self.target
    }

    /// A Set Speed went out to the channel (quarter-µs per 10 ms; 0: unlimited).
    pub fn on_speed(&mut self, speed: u16) {
        self.speed = Some(speed);
    }

    /// A target went out to the channel: the pulse may head for it from now on.
    pub fn on_target(&mut self, target: Pulse) {
        let t = target.quarter_micros();
        self.target = Some(t);
        if let Some(a) = &mut self.anchor {
            a.toward = (a.toward.0.min(t), a.toward.1.max(t));
        }
        if let Some(h) = &mut self.since_query {
            *h = hull(Some(*h), t);
        }
    }

    /// A query went out: the target now in force is the one a reading to it was sampled under.
    pub fn on_query_sent(&mut self) {
        self.since_query = self.target.map(|t| (t, t));
    }

    /// Whether the pulse may be 0 (off): nothing known yet, or a 0 among the anchor and targets.
    fn may_be_off(&self) -> bool {
        self.anchor.is_none_or(|a| a.value == 0 || a.toward.0 == 0)
    }

    /// The values the pulse can have at `now`, if anything is known.
    pub fn allowed(&self, now: Instant) -> Option<(u16, u16)> {
        let a = self.anchor?;
        let (tlo, thi) = a.toward;
        let (lo, hi) = (a.value.min(tlo), a.value.max(thi));
        let jumps = self.speed.unwrap_or(0) == 0 || lo == 0;
        if jumps {
            return Some((lo, hi));
        }
        let steps = ticks(now.saturating_duration_since(a.at)) + TOLERANCE_TICKS;
        let reach = u16::try_from(u32::from(self.speed.unwrap_or(0)) * steps).unwrap_or(MAX_U14);
        Some((lo.max(a.value.saturating_sub(reach)), hi.min(a.value.saturating_add(reach))))
    }

    /// Whether `value`, read by a query written at `sent` and answered by `observed`, can be the card's.
    pub fn check(&self, value: u16, observed: Instant) -> Result<(), Implausible> {
        match self.role {
            Role::Unknown => {}
            Role::Input => {
                return if value > MAX_INPUT { Err(Implausible::NotAnInput { value }) } else { Ok(()) };
            }
            Role::Servo { min, max } => {
                let (min, max) = (min.quarter_micros(), max.quarter_micros());
                let in_range = (min..=max).contains(&value) || (value == 0 && self.may_be_off());
                if !in_range {
                    return Err(Implausible::OutOfRange { value, min, max });
                }
            }
            Role::Output { low, high } => {
                let (low, high) = (low.quarter_micros(), high.quarter_micros());
                if value != low && value != high {
                    return Err(Implausible::NotALevel { value, low, high });
                }
            }
        }
        match self.allowed(observed) {
            Some((lo, hi)) if value < lo.saturating_sub(VALUE_TOLERANCE) || value > hi + VALUE_TOLERANCE => {
                Err(Implausible::OffTheRamp { value, lo, hi })
            }
            _ => Ok(()),
        }
    }

    /// A reading to a query written at `sent` was accepted: it is the new anchor.
    pub fn accept(&mut self, value: u16, sent: Instant) {
        if self.role == Role::Input {
            return;
        }
        let toward = self.since_query.or(self.target.map(|t| (t, t))).unwrap_or((value, value));
        self.anchor = Some(Anchor { value, at: sent, toward });
    }
}

/// Every channel of the card.
#[derive(Debug, Clone, PartialEq)]
pub struct Watch {
    channels: [ChannelWatch; MAX_CHANNELS as usize],
}

impl Default for Watch {
    fn default() -> Self {
        Watch { channels: [ChannelWatch::default(); MAX_CHANNELS as usize] }
    }
}

impl Watch {
    /// The channel's entry (channels beyond the card's are refused before they reach the wire).
    pub fn channel(&self, channel: u8) -> &ChannelWatch {
        &self.channels[usize::from(channel.min(MAX_CHANNELS - 1))]
    }

    /// The channel's entry, to update (as [`Watch::channel`]).
    pub fn channel_mut(&mut self, channel: u8) -> &mut ChannelWatch {
        &mut self.channels[usize::from(channel.min(MAX_CHANNELS - 1))]
    }

    /// A query went out: [`ChannelWatch::on_query_sent`] for every channel.
    pub fn on_query_sent(&mut self) {
        self.channels.iter_mut().for_each(ChannelWatch::on_query_sent);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(v: u16) -> Pulse {
        Pulse::from_quarter_micros(v).unwrap()
    }

    fn servo(speed: u16) -> ChannelWatch {
        let mut w = ChannelWatch { role: Role::Servo { min: q(4000), max: q(8000) }, ..Default::default() };
        w.on_speed(speed);
        w
    }

    fn ms(t: Instant, ms: u64) -> Instant {
        t + Duration::from_millis(ms)
    }

    #[test]
    fn a_reading_beyond_the_ramp_is_implausible_and_one_on_it_is_not() {
        let t0 = Instant::now();
        let mut w = servo(8);
        w.on_target(q(6000));
        w.on_query_sent();
        w.accept(6000, t0);
        w.on_target(q(6100));
        // 25 ms later: at most 3 ticks + 2 of tolerance, 8 each: 6000..=6040 (and 1 of rounding).
        assert_eq!(w.allowed(ms(t0, 25)), Some((6000, 6040)));
        assert!(w.check(6041, ms(t0, 25)).is_ok());
        assert!(w.check(6000, ms(t0, 25)).is_ok(), "a late card may not have moved yet");
        assert!(matches!(w.check(6060, ms(t0, 25)), Err(Implausible::OffTheRamp { .. })));
        assert!(w.check(5990, ms(t0, 25)).is_err(), "nothing sent it down");
        // Much later it can be anywhere up to the target, never beyond.
        assert!(w.check(6100, ms(t0, 1000)).is_ok());
        assert!(w.check(6102, ms(t0, 1000)).is_err());
    }

    #[test]
    fn the_issues_swapped_hold_is_caught() {
        // Leg 1 at 5484 reported with leg 2's 6962 ("leg 1 at 5484 -> 6962").
        let t0 = Instant::now();
        let mut w = servo(8);
        w.on_target(q(5484));
        w.on_query_sent();
        w.accept(5484, t0);
        assert!(matches!(w.check(6962, ms(t0, 25)), Err(Implausible::OffTheRamp { .. })));
    }

    #[test]
    fn range_levels_and_inputs() {
        let w = servo(8);
        assert!(w.check(0, Instant::now()).is_ok(), "unknown channel: may be off");
        assert!(matches!(w.check(3999, Instant::now()), Err(Implausible::OutOfRange { .. })));
        let mut driven = servo(8);
        driven.on_target(q(5000));
        driven.on_query_sent();
        driven.accept(5000, Instant::now());
        assert!(driven.check(0, Instant::now()).is_err(), "a driven channel is not off");
        let brake = ChannelWatch { role: Role::Output { low: q(4000), high: q(8000) }, ..Default::default() };
        assert!(brake.check(4000, Instant::now()).is_ok() && brake.check(8000, Instant::now()).is_ok());
        assert!(matches!(brake.check(6000, Instant::now()), Err(Implausible::NotALevel { .. })));
        let input = ChannelWatch { role: Role::Input, ..Default::default() };
        assert!(input.check(1023, Instant::now()).is_ok());
        assert!(matches!(input.check(1024, Instant::now()), Err(Implausible::NotAnInput { .. })));
    }

    #[test]
    fn a_brake_is_where_it_was_sent() {
        let t0 = Instant::now();
        let mut b = ChannelWatch { role: Role::Output { low: q(4000), high: q(8000) }, ..Default::default() };
        b.on_target(q(4000));
        b.on_query_sent();
        b.accept(4000, t0);
        assert!(b.check(8000, ms(t0, 5)).is_err(), "nothing released it");
        b.on_target(q(8000));
        assert!(b.check(4000, ms(t0, 5)).is_ok() && b.check(8000, ms(t0, 5)).is_ok());
    }

    #[test]
    fn targets_after_the_query_are_still_ahead_at_the_sample() {
        let t0 = Instant::now();
        let mut w = servo(8);
        w.on_target(q(6000));
        w.on_query_sent();
        w.on_target(q(5000)); // written after the query: the card samples before applying it
        w.accept(6000, t0);
        assert!(w.check(5960, ms(t0, 25)).is_ok(), "heading down to 5000 now");
    }
}
