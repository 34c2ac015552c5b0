//! The resynchronisation of an unverified link (the driver's module doc has the policy): drain until the
//! line is quiet, then a probe whose reply is known to the byte. Each step is non-blocking, except
//! [`Maestro::resync_blocking`] for start-up.

use super::{Link, Maestro, MaestroError, Port, check_errors, link_error};
use crate::rig::maestro::protocol::{Command, MaestroErrors, Pulse};
use crate::rig::maestro::watch::Implausible;
use std::cmp::Ordering;
use std::io;
use std::time::{Duration, Instant};

/// Where a resynchronisation stands after one [`Maestro::resync`] step.
#[derive(Debug)]
pub enum Resync {
    /// Waiting for the line to be quiet.
    Draining,
    /// The probe is out; its reply is awaited.
    Probing,
    /// Back in step; the error register the probe read (reading cleared it on the card).
    InStep(MaestroErrors),
    /// The probe failed (why); the link drains again.
    ProbeFailed(MaestroError),
}

/// The name of the resynchronisation probe, for messages.
const PROBE: &str = "the probe (Get Errors and the brake positions)";
/// Longest drain at start-up: a line that is never quiet for a reply time-out is not a Maestro's.
const STARTUP_DRAIN: Duration = Duration::from_secs(2);

impl<P: Port> Maestro<P> {
    /// One step of the resynchronisation (module doc); never blocks. In step already: `InStep` with no errors.
    pub fn resync(&mut self) -> Result<Resync, MaestroError> {
        let now = Instant::now();
        self.gone(PROBE)?;
        let last_byte = match self.link {
            Link::InStep => return Ok(Resync::InStep(MaestroErrors(0))),
            Link::Gone { .. } => unreachable!("refused above"),
            Link::Probing { .. } => {
                let collected = self.collect_probe(now);
                return self.guard(collected);
            }
            Link::Draining { last_byte } => last_byte,
        };
        let drained = self.drain();
        if self.guard(drained)? > 0 {
            self.link = Link::Draining { last_byte: now };
            return Ok(Resync::Draining);
        }
        if now.saturating_duration_since(last_byte) < self.timeout {
            return Ok(Resync::Draining);
        }
        let sent = self.send_probe();
        match self.guard(sent) {
            Ok(()) => Ok(Resync::Probing),
            Err(e) if e.is_disconnection() => Err(e),
            // Could not send it (a full buffer, a stalled card): drain on, try again.
            Err(e) => {
                self.link = Link::Draining { last_byte: now };
                Ok(Resync::ProbeFailed(e))
            }
        }
    }

    /// Reads and discards what is waiting (at most a few kilobytes a call); returns how many bytes.
    fn drain(&mut self) -> Result<usize, MaestroError> {
        let err = |e| link_error("a drain", self.timeout, e);
        let mut buf = [0u8; 256];
        let mut total = 0;
        while total < 4096 {
            let waiting = self.port.bytes_waiting().map_err(err)?;
            if waiting == 0 {
                break;
            }
            let n = waiting.min(buf.len());
            match self.port.read(&mut buf[..n]) {
                Ok(0) => {
                    return Err(MaestroError::Disconnected {
                        command: "a drain",
                        message: "end of file".into(),
                    });
                }
                Ok(n) => total += n,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(err(e)),
            }
        }
        Ok(total)
    }

    /// The line was quiet: clear the input, lock the brakes (again), ask what the probe asks.
    fn send_probe(&mut self) -> Result<(), MaestroError> {
        self.port.discard_input().map_err(|e| link_error(PROBE, self.timeout, e))?;
        let (channels, lows): (Vec<u8>, Vec<Pulse>) = self.brakes.iter().copied().unzip();
        if !channels.is_empty() {
            self.set_channel_targets(&channels, &lows)?;
        }
        let mut bytes = Command::GetErrors.encode(self.protocol)?;
        for &channel in &channels {
            bytes.extend(Command::GetPosition { channel }.encode(self.protocol)?);
        }
        self.write_raw(PROBE, &bytes)?;
        self.link = Link::Probing { sent: Instant::now(), reply: Vec::new(), writes_before: self.writes - 1 };
        Ok(())
    }

    fn collect_probe(&mut self, now: Instant) -> Result<Resync, MaestroError> {
        let expected = 2 + 2 * self.brakes.len();
        let err = |e| link_error(PROBE, self.timeout, e);
        let waiting = self.port.bytes_waiting().map_err(err)?;
        let Link::Probing { sent, reply, writes_before } = &mut self.link else {
            unreachable!("collecting a probe that is not out")
        };
        if waiting > 0 {
            // One byte more than expected is enough to know there is too much.
            let mut buf = vec![0u8; waiting.min(expected + 1 - reply.len())];
            match self.port.read(&mut buf) {
                Ok(0) => {
                    return Err(MaestroError::Disconnected { command: PROBE, message: "end of file".into() });
                }
                Ok(n) => reply.extend_from_slice(&buf[..n]),
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(err(e)),
            }
        }
        let (sent, writes_before, reply) = (*sent, *writes_before, reply.clone());
        let done = now.saturating_duration_since(sent) >= self.timeout;
        if reply.len() <= expected && !done {
            return Ok(Resync::Probing);
        }
        let verdict = match reply.len().cmp(&expected) {
            Ordering::Greater => Err(MaestroError::Unsolicited { bytes: 1, when: "after the probe's reply" }),
            Ordering::Less => Err(MaestroError::Timeout {
                command: PROBE,
                timeout: self.timeout,
                received: reply.len(),
                expected,
            }),
            Ordering::Equal => self.check_probe(&reply, sent),
        };
        match verdict {
            Ok(errors) => {
                self.link = Link::InStep;
                self.cause.clear();
                self.confirmed = writes_before;
                Ok(Resync::InStep(errors))
            }
            Err(e) => {
                self.link = Link::Draining { last_byte: now };
                Ok(Resync::ProbeFailed(e))
            }
        }
    }

    /// The probe's reply, known to the byte: the error register (documented bits only), each brake low.
    fn check_probe(&mut self, reply: &[u8], sent: Instant) -> Result<MaestroErrors, MaestroError> {
        let implausible = |channel, reason| MaestroError::Implausible { command: PROBE, channel, reason };
        let errors = check_errors(&reply[..2]).map_err(|r| implausible(None, r))?;
        for (k, &(channel, low)) in self.brakes.iter().enumerate() {
            let value = u16::from_le_bytes([reply[2 + 2 * k], reply[3 + 2 * k]]);
            if value != low.quarter_micros() {
                let (lo, hi) = (low.quarter_micros(), low.quarter_micros());
                return Err(implausible(Some(channel), Implausible::OffTheRamp { value, lo, hi }));
            }
        }
        self.watch.on_query_sent();
        for &(channel, low) in &self.brakes {
            self.watch.channel_mut(channel).accept(low.quarter_micros(), sent);
        }
        Ok(errors)
    }

    /// Resynchronises, waiting: drains (giving up when the line is never quiet), then one probe.
    pub fn resync_blocking(&mut self) -> Result<MaestroErrors, MaestroError> {
        let give_up = Instant::now() + STARTUP_DRAIN;
        loop {
            match self.resync()? {
                Resync::InStep(errors) => return Ok(errors),
                Resync::ProbeFailed(e) => return Err(e),
                Resync::Draining if Instant::now() > give_up => {
                    return Err(MaestroError::Unsolicited { bytes: 0, when: "without a pause, unasked" });
                }
                Resync::Draining | Resync::Probing => std::thread::sleep(Duration::from_millis(1)),
            }
        }
    }
}
