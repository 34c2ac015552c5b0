//! A Pololu Maestro emulator on a real pseudo-terminal, for tests that drive the card through the
//! `serialport` crate exactly as on the rig.
//!
//! The emulator owns the pty's master side in a thread. It parses the compact and the Pololu protocol byte by
//! byte with its own parser (written from Pololu's documentation, independent of `rbrps`'s encoder, so the
//! two check each other), keeps per-channel targets and positions — a speed-limited position ramps toward its
//! target by `speed` quarter-µs every 10 ms, as on the card; acceleration is recorded but not emulated —,
//! answers Get Position, Get Errors and Get Moving State, and records every packet with a time stamp and the
//! channel targets after it. A garbled packet sets the protocol-error bit and sends the channels home, as the
//! card does. It can be told to stop answering, or to close the pty (an unplugged card), and to misbehave
//! on the line ([`LineFault`]): a hiccup (it stops reading and answering for a while, then serves the queued
//! bytes late — a busy USB hub, a loaded host), a reply that loses a byte, a doubled reply, a Get Position
//! answered with another channel's value, stray bytes before a reply.
//!
//! [`brake_outputs_over_time`] turns a recording into the brake outputs' levels over time;
//! `maestro_monitor` checks the safety rules on a recording.

use nix::fcntl::{FcntlArg, FdFlag, OFlag, fcntl};
use nix::pty::openpty;
use nix::sys::termios::{SetArg, cfmakeraw, tcgetattr, tcsetattr};
use std::collections::VecDeque;
use std::os::fd::OwnedFd;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Channels of the emulated card (a Mini Maestro 24).
pub const CHANNELS: usize = 24;
/// The card's ramp period.
pub const TICK: Duration = Duration::from_millis(10);
/// Protocol-error bit of the error register.
pub const PROTOCOL_ERROR: u16 = 1 << 4;

/// A command as the emulator understood it. Values are the card's raw units.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Decoded {
    SetTarget {
        channel: u8,
        target: u16,
    },
    SetMultipleTargets {
        first_channel: u8,
        targets: Vec<u16>,
    },
    SetSpeed {
        channel: u8,
        speed: u16,
    },
    SetAcceleration {
        channel: u8,
        acceleration: u16,
    },
    GetPosition {
        channel: u8,
    },
    GetMovingState,
    GetErrors,
    GoHome,
    /// Bytes that make no packet (unknown command, interrupted packet, stray data byte).
    Invalid {
        bytes: Vec<u8>,
    },
}

/// How a packet was framed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Framing {
    Compact,
    Pololu { device: u8 },
}

/// One packet off the wire.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Packet {
    pub framing: Framing,
    pub decoded: Decoded,
    pub bytes: Vec<u8>,
}

/// The number of data bytes a compact command byte takes, once `data` (the data so far) is known;
/// `None` for an unknown command.
fn data_len(command: u8, data: &[u8]) -> Option<usize> {
    match command {
        0x84 | 0x87 | 0x89 => Some(3),
        0x90 => Some(1),
        0x93 | 0xA1 | 0xA2 => Some(0),
        0x9F => Some(data.first().map_or(1, |&count| 2 + 2 * usize::from(count))),
        _ => None,
    }
}

fn u14(lo: u8, hi: u8) -> u16 {
    u16::from(lo) | (u16::from(hi) << 7)
}

fn decode(command: u8, d: &[u8]) -> Decoded {
    match command {
        0x84 => Decoded::SetTarget { channel: d[0], target: u14(d[1], d[2]) },
        0x87 => Decoded::SetSpeed { channel: d[0], speed: u14(d[1], d[2]) },
        0x89 => Decoded::SetAcceleration { channel: d[0], acceleration: u14(d[1], d[2]) },
        0x90 => Decoded::GetPosition { channel: d[0] },
        0x93 => Decoded::GetMovingState,
        0xA1 => Decoded::GetErrors,
        0xA2 => Decoded::GoHome,
        0x9F => Decoded::SetMultipleTargets {
            first_channel: d[1],
            targets: d[2..].chunks(2).map(|p| u14(p[0], p[1])).collect(),
        },
        _ => unreachable!("data_len refused it"),
    }
}

/// The byte-by-byte parser.
#[derive(Debug, Default)]
pub struct Parser {
    buf: Vec<u8>,
}

impl Parser {
    /// Feeds one byte; returns the packets it completes (an interrupted packet and the one interrupting it
    /// can complete together).
    pub fn push(&mut self, byte: u8) -> Vec<Packet> {
        let mut out = Vec::new();
        if byte & 0x80 != 0 {
            if !self.buf.is_empty() {
                out.push(self.invalid());
            }
            self.buf.push(byte);
        } else if self.buf.is_empty() {
            out.push(Packet {
                framing: Framing::Compact,
                decoded: Decoded::Invalid { bytes: vec![byte] },
                bytes: vec![byte],
            });
            return out;
        } else {
            self.buf.push(byte);
        }
        out.extend(self.complete());
        out
    }

    fn invalid(&mut self) -> Packet {
        let bytes = std::mem::take(&mut self.buf);
        Packet { framing: Framing::Compact, decoded: Decoded::Invalid { bytes: bytes.clone() }, bytes }
    }

    /// The packet in the buffer, if it is complete (or certainly invalid).
    fn complete(&mut self) -> Option<Packet> {
        let (framing, command, data) = if self.buf[0] == 0xAA {
            if self.buf.len() < 3 {
                return None;
            }
            (Framing::Pololu { device: self.buf[1] }, self.buf[2] | 0x80, &self.buf[3..])
        } else {
            (Framing::Compact, self.buf[0], &self.buf[1..])
        };
        let Some(needed) = data_len(command, data) else {
            return Some(self.invalid());
        };
        if data.len() < needed {
            return None;
        }
        let decoded = decode(command, data);
        let bytes = std::mem::take(&mut self.buf);
        Some(Packet { framing, decoded, bytes })
    }
}

/// One recorded packet.
#[derive(Debug, Clone)]
pub struct Record {
    /// Since the emulator started.
    pub at: Duration,
    pub packet: Packet,
    /// Whether the card acted on it (a Pololu packet for another device number is ignored).
    pub applied: bool,
    /// Channels whose position had not reached the target just before the packet.
    pub ramping: Vec<u8>,
    /// Every channel's target just before the packet.
    pub before: [u16; CHANNELS],
    /// Every channel's position (the pulse it sends) just before the packet.
    pub positions: [u16; CHANNELS],
    /// Every channel's target after the packet.
    pub targets: [u16; CHANNELS],
}

/// A misbehaving line, injected with [`Emulator::inject`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LineFault {
    /// Stop reading and answering for this long (the ramps go on), then serve the queued bytes late.
    Hiccup(Duration),
    /// The same, starting just before the next packet that changes `channel`'s target, which is held back
    /// with everything after it (the card stalls as a brake command arrives).
    HiccupBefore { channel: u8, stall: Duration },
    /// The next reply loses its last byte.
    DropByte,
    /// The next reply is sent twice.
    Duplicate,
    /// The next Get Position of channel `asked` is answered with channel `answered`'s value.
    WrongChannel { asked: u8, answered: u8 },
    /// These bytes go out just before the next reply.
    Garbage(Vec<u8>),
}

/// The emulated card.
#[derive(Debug, Clone)]
struct Card {
    targets: [u16; CHANNELS],
    positions: [u16; CHANNELS],
    speeds: [u16; CHANNELS],
    accelerations: [u16; CHANNELS],
    /// Analog input readings (channels configured as inputs), answered by Get Position.
    inputs: [Option<u16>; CHANNELS],
    /// Home target per channel; `None` = "Ignore".
    home: [Option<u16>; CHANNELS],
    errors: u16,
}

impl Card {
    fn new(home: [Option<u16>; CHANNELS]) -> Self {
        Card {
            targets: [0; CHANNELS],
            positions: [0; CHANNELS],
            speeds: [0; CHANNELS],
            accelerations: [0; CHANNELS],
            inputs: [None; CHANNELS],
            home,
            errors: 0,
        }
    }

    /// One 10-ms step of the speed ramps.
    fn tick(&mut self) {
        for ch in 0..CHANNELS {
            let (p, t, s) = (self.positions[ch], self.targets[ch], self.speeds[ch]);
            if p != t {
                let step = if s == 0 { u16::MAX } else { s };
                self.positions[ch] =
                    if p < t { t.min(p.saturating_add(step)) } else { t.max(p.saturating_sub(step)) };
            }
        }
    }

    fn ramping(&self) -> Vec<u8> {
        (0..CHANNELS).filter(|&ch| self.positions[ch] != self.targets[ch]).map(|ch| ch as u8).collect()
    }

    fn set_target(&mut self, channel: u8, target: u16) {
        let ch = usize::from(channel);
        if ch >= CHANNELS {
            self.errors |= PROTOCOL_ERROR;
            return;
        }
        self.targets[ch] = target;
        // Without a speed limit, or from "off", or to "off", the pulse jumps (the card does not ramp from 0).
        if self.speeds[ch] == 0 || self.positions[ch] == 0 || target == 0 {
            self.positions[ch] = target;
        }
    }

    fn go_home(&mut self) {
        for ch in 0..CHANNELS {
            if let Some(h) = self.home[ch] {
                self.targets[ch] = h;
                self.positions[ch] = h;
            }
        }
    }

    /// Acts on a packet; returns the reply bytes.
    fn apply(&mut self, decoded: &Decoded) -> Vec<u8> {
        match decoded {
            Decoded::SetTarget { channel, target } => self.set_target(*channel, *target),
            Decoded::SetMultipleTargets { first_channel, targets } => {
                for (i, t) in targets.iter().enumerate() {
                    self.set_target(first_channel + i as u8, *t);
                }
            }
            Decoded::SetSpeed { channel, speed } => match self.speeds.get_mut(usize::from(*channel)) {
                Some(s) => *s = *speed,
                None => self.errors |= PROTOCOL_ERROR,
            },
            Decoded::SetAcceleration { channel, acceleration } => {
                match self.accelerations.get_mut(usize::from(*channel)) {
                    Some(a) => *a = *acceleration,
                    None => self.errors |= PROTOCOL_ERROR,
                }
            }
            Decoded::GetPosition { channel } => {
                let ch = usize::from(*channel).min(CHANNELS - 1);
                let value = self.inputs[ch].unwrap_or(self.positions[ch]);
                return value.to_le_bytes().to_vec();
            }
            Decoded::GetMovingState => return vec![u8::from(!self.ramping().is_empty())],
            Decoded::GetErrors => return std::mem::take(&mut self.errors).to_le_bytes().to_vec(),
            Decoded::GoHome => self.go_home(),
            Decoded::Invalid { .. } => {
                // "When an error occurs … the Maestro sends all of its servos and digital outputs to their
                // home positions."
                self.errors |= PROTOCOL_ERROR;
                self.go_home();
            }
        }
        Vec::new()
    }
}

/// How the emulated card is set up.
#[derive(Debug, Clone)]
pub struct EmulatorConfig {
    pub device_number: u8,
    /// Home target per channel (`None` = "Ignore"). Default: brakes on 4–7 go to 4000 (low = locked).
    pub home: [Option<u16>; CHANNELS],
}

impl Default for EmulatorConfig {
    fn default() -> Self {
        let mut home = [None; CHANNELS];
        for h in &mut home[4..8] {
            *h = Some(4000);
        }
        EmulatorConfig { device_number: 12, home }
    }
}

#[derive(Debug)]
struct Shared {
    card: Card,
    log: Vec<Record>,
    silent: bool,
    /// Close the pty after this many more packets (before answering the last).
    close_after: Option<usize>,
    close_now: bool,
    device_number: u8,
    /// Neither read nor answer before this.
    stall_until: Option<Instant>,
    /// Faults waiting for the next reply.
    reply_faults: VecDeque<LineFault>,
    /// A hiccup waiting for a packet that changes this channel's target.
    stall_before: Option<(u8, Duration)>,
    /// Packets a hiccup held back, in order.
    deferred: VecDeque<Packet>,
    /// Every fault injected, with when (emulator time).
    injected: Vec<(Duration, LineFault)>,
    started: Instant,
}

/// A running emulator. Dropping it stops the thread and closes the pty.
pub struct Emulator {
    path: PathBuf,
    shared: Arc<Mutex<Shared>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    /// The slave side stays open here so that the master never sees "no slave" (EIO) between openers.
    _slave: OwnedFd,
}

fn make_raw(fd: &OwnedFd) {
    let mut t = tcgetattr(fd).expect("tcgetattr on the pty");
    cfmakeraw(&mut t);
    tcsetattr(fd, SetArg::TCSANOW, &t).expect("tcsetattr on the pty");
}

impl Emulator {
    pub fn start() -> Emulator {
        Self::start_with(EmulatorConfig::default())
    }

    pub fn start_with(config: EmulatorConfig) -> Emulator {
        let pty = openpty(None, None).expect("openpty");
        make_raw(&pty.slave);
        make_raw(&pty.master);
        fcntl(&pty.master, FcntlArg::F_SETFL(OFlag::O_NONBLOCK)).expect("non-blocking master");
        // Not inherited by the processes the test spawns: a copy of the master in a child would keep the
        // pty alive after `close` (no hang-up, only silence).
        for fd in [&pty.master, &pty.slave] {
            fcntl(fd, FcntlArg::F_SETFD(FdFlag::FD_CLOEXEC)).expect("close-on-exec pty");
        }
        let path = nix::unistd::ttyname(&pty.slave).expect("the slave's device path");
        let shared = Arc::new(Mutex::new(Shared {
            card: Card::new(config.home),
            log: Vec::new(),
            silent: false,
            close_after: None,
            close_now: false,
            device_number: config.device_number,
            stall_until: None,
            reply_faults: VecDeque::new(),
            stall_before: None,
            deferred: VecDeque::new(),
            injected: Vec::new(),
            started: Instant::now(),
        }));
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let (shared, stop) = (shared.clone(), stop.clone());
            std::thread::spawn(move || run(pty.master, &shared, &stop))
        };
        Emulator { path, shared, stop, thread: Some(thread), _slave: pty.slave }
    }

    fn lock(&self) -> MutexGuard<'_, Shared> {
        self.shared.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The slave device (`/dev/pts/N`), to open as the card's serial port.
    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn path_str(&self) -> &str {
        self.path.to_str().expect("a UTF-8 pts path")
    }

    pub fn log(&self) -> Vec<Record> {
        self.lock().log.clone()
    }

    /// The commands the card acted on, in order.
    pub fn commands(&self) -> Vec<Decoded> {
        self.lock().log.iter().filter(|r| r.applied).map(|r| r.packet.decoded.clone()).collect()
    }

    /// The commands the card acted on, once there are at least `n` (waits at most 5 s). Write-only commands
    /// reach the emulator a moment after the driver's write returns; this waits for them.
    pub fn wait_for_commands(&self, n: usize) -> Vec<Decoded> {
        let deadline = Instant::now() + Duration::from_secs(5);
        loop {
            let commands = self.commands();
            if commands.len() >= n || Instant::now() >= deadline {
                return commands;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    /// Time since the emulator started (the clock of [`Record::at`]).
    pub fn now(&self) -> Duration {
        self.lock().started.elapsed()
    }

    /// Makes the line misbehave (see [`LineFault`]); returns when it was injected (emulator time).
    pub fn inject(&self, fault: LineFault) -> Duration {
        let mut s = self.lock();
        let at = s.started.elapsed();
        match &fault {
            LineFault::Hiccup(d) => s.stall_until = Some(Instant::now() + *d),
            LineFault::HiccupBefore { channel, stall } => s.stall_before = Some((*channel, *stall)),
            other => s.reply_faults.push_back(other.clone()),
        }
        s.injected.push((at, fault));
        at
    }

    /// Every fault injected so far, with when.
    pub fn injected(&self) -> Vec<(Duration, LineFault)> {
        self.lock().injected.clone()
    }

    /// Whether a hiccup is still going on or a reply fault still waits for its reply.
    pub fn fault_pending(&self) -> bool {
        let s = self.lock();
        s.stall_until.is_some_and(|t| Instant::now() < t)
            || !s.reply_faults.is_empty()
            || s.stall_before.is_some()
    }

    pub fn clear_log(&self) {
        self.lock().log.clear();
    }

    /// Stop (or resume) answering queries; commands are still parsed and recorded.
    pub fn set_silent(&self, silent: bool) {
        self.lock().silent = silent;
    }

    /// Close the pty when the `n`-th packet from now arrives, without answering it.
    pub fn close_after(&self, n: usize) {
        self.lock().close_after = Some(n);
    }

    /// Close the pty now, as an unplugged card.
    pub fn close(&self) {
        self.lock().close_now = true;
        self.wait_closed();
    }

    /// Whether the emulator thread has closed the pty.
    pub fn is_closed(&self) -> bool {
        self.thread.as_ref().is_none_or(|t| t.is_finished())
    }

    /// As if the card were already driving `channel` at `quarter_us` (target = position).
    pub fn set_position(&self, channel: u8, quarter_us: u16) {
        let mut s = self.lock();
        s.card.targets[usize::from(channel)] = quarter_us;
        s.card.positions[usize::from(channel)] = quarter_us;
    }

    /// The reading of an input channel (0–1023).
    pub fn set_input(&self, channel: u8, raw: u16) {
        self.lock().card.inputs[usize::from(channel)] = Some(raw);
    }

    pub fn set_errors(&self, bits: u16) {
        self.lock().card.errors = bits;
    }

    pub fn errors(&self) -> u16 {
        self.lock().card.errors
    }

    pub fn target(&self, channel: u8) -> u16 {
        self.lock().card.targets[usize::from(channel)]
    }

    pub fn position(&self, channel: u8) -> u16 {
        self.lock().card.positions[usize::from(channel)]
    }

    pub fn speed(&self, channel: u8) -> u16 {
        self.lock().card.speeds[usize::from(channel)]
    }

    /// Waits (at most 5 s) until the thread has closed the pty.
    pub fn wait_closed(&self) {
        let deadline = Instant::now() + Duration::from_secs(5);
        while !self.is_closed() && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(1));
        }
        assert!(self.is_closed(), "the emulator thread did not close the pty");
    }
}

impl Drop for Emulator {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Writes all of `bytes` to the non-blocking master.
fn write_all(master: &OwnedFd, mut bytes: &[u8]) {
    while !bytes.is_empty() {
        match nix::unistd::write(master, bytes) {
            Ok(n) => bytes = &bytes[n..],
            Err(nix::errno::Errno::EAGAIN) => std::thread::sleep(Duration::from_millis(1)),
            Err(_) => return,
        }
    }
}

/// The emulator thread: read, parse, act, answer; the ramps advance every 10 ms.
fn run(master: OwnedFd, shared: &Mutex<Shared>, stop: &AtomicBool) {
    let start = shared.lock().unwrap_or_else(|e| e.into_inner()).started;
    let mut next_tick = start + TICK;
    let mut parser = Parser::default();
    let mut buf = [0u8; 256];
    while !stop.load(Ordering::SeqCst) {
        let mut s = shared.lock().unwrap_or_else(|e| e.into_inner());
        while Instant::now() >= next_tick {
            s.card.tick();
            next_tick += TICK;
        }
        if s.close_now {
            return; // drops the master: the slave side hangs up
        }
        if s.stall_until.is_some_and(|t| Instant::now() < t) {
            drop(s);
            std::thread::sleep(Duration::from_millis(1));
            continue;
        }
        // After a hiccup, the packets it held back come first.
        while let Some(packet) = s.deferred.pop_front() {
            if !handle(&mut s, &master, packet, start.elapsed()) {
                return;
            }
        }
        // An error is EAGAIN (nothing to read) or EIO (no slave open right now): nothing read either way.
        let n: usize = nix::unistd::read(&master, &mut buf).unwrap_or_default();
        for &byte in &buf[..n] {
            for packet in parser.push(byte) {
                if holds_back(&mut s, &packet) {
                    s.deferred.push_back(packet);
                } else if !handle(&mut s, &master, packet, start.elapsed()) {
                    return;
                }
            }
        }
        drop(s);
        if n == 0 {
            std::thread::sleep(Duration::from_millis(1));
        }
    }
}

/// Whether a hiccup holds the packet back: one is going on, or starts at this packet.
fn holds_back(s: &mut Shared, packet: &Packet) -> bool {
    if !s.deferred.is_empty() || s.stall_until.is_some_and(|t| Instant::now() < t) {
        return true;
    }
    let Some((channel, stall)) = s.stall_before else { return false };
    let changes = match &packet.decoded {
        Decoded::SetTarget { channel: c, target } => {
            *c == channel && *target != s.card.targets[usize::from(*c)]
        }
        Decoded::SetMultipleTargets { first_channel, targets } => targets.iter().enumerate().any(|(i, t)| {
            usize::from(*first_channel) + i == usize::from(channel)
                && *t != s.card.targets[usize::from(channel)]
        }),
        _ => false,
    };
    if changes {
        s.stall_before = None;
        s.stall_until = Some(Instant::now() + stall);
    }
    changes
}

/// Records and acts on one packet; `false` when the pty must close now.
fn handle(s: &mut Shared, master: &OwnedFd, packet: Packet, at: Duration) -> bool {
    let applied = match packet.framing {
        Framing::Compact => true,
        Framing::Pololu { device } => device == s.device_number,
    };
    let (ramping, before, positions) = (s.card.ramping(), s.card.targets, s.card.positions);
    let mut reply = if applied { s.card.apply(&packet.decoded) } else { Vec::new() };
    if !reply.is_empty() {
        reply = misbehave(s, &packet.decoded, reply);
    }
    let targets = s.card.targets;
    s.log.push(Record { at, packet, applied, ramping, before, positions, targets });
    if let Some(n) = s.close_after.as_mut() {
        *n = n.saturating_sub(1);
        if *n == 0 {
            return false;
        }
    }
    if !s.silent {
        write_all(master, &reply);
    }
    true
}

/// The reply as the faulty line delivers it.
fn misbehave(s: &mut Shared, decoded: &Decoded, reply: Vec<u8>) -> Vec<u8> {
    let Some(fault) = s.reply_faults.front().cloned() else { return reply };
    let out = match (fault, decoded) {
        (LineFault::DropByte, _) => reply[..reply.len() - 1].to_vec(),
        (LineFault::Duplicate, _) => [reply.clone(), reply].concat(),
        (LineFault::WrongChannel { asked, answered }, Decoded::GetPosition { channel })
            if asked == *channel =>
        {
            let other = usize::from(answered).min(CHANNELS - 1);
            s.card.inputs[other].unwrap_or(s.card.positions[other]).to_le_bytes().to_vec()
        }
        (LineFault::Garbage(bytes), _) => [bytes, reply].concat(),
        _ => return reply,
    };
    s.reply_faults.pop_front();
    out
}

/// The brake outputs at one moment: `high[i]` for `brake_channels[i]` (high = coil energised = released).
#[derive(Debug, Clone, PartialEq)]
pub struct BrakeSample {
    pub at: Duration,
    pub high: Vec<bool>,
    /// Channels still ramping (speed-limited pulse not at its target) when the outputs changed.
    pub ramping: Vec<u8>,
}

/// The brake outputs over a recording: one sample at the first packet, then one at every change.
pub fn brake_outputs_over_time(log: &[Record], brake_channels: &[u8]) -> Vec<BrakeSample> {
    let mut samples: Vec<BrakeSample> = Vec::new();
    for r in log.iter().filter(|r| r.applied) {
        let high: Vec<bool> = brake_channels.iter().map(|&c| r.targets[usize::from(c)] >= 6000).collect();
        if samples.last().is_none_or(|last| last.high != high) {
            samples.push(BrakeSample { at: r.at, high, ramping: r.ramping.clone() });
        }
    }
    samples
}
