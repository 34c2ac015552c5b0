//! The controller process: a fixed-rate loop that reads the rig, steps the safety state machine, drives
//! the rig and publishes the state, with commands taken in as they arrive.
//!
//! Waking: one iceoryx2 `WaitSet` with the command listener attached as a notification. The cycle is
//! timed in one of two ways ([`Ticks`]):
//! - [`Ticks::Precise`] (default): the loop keeps its own schedule `start + n·period`; it waits in the
//!   WaitSet with a time-out that ends up to 1 ms before the tick (epoll rounds time-outs *up* to whole
//!   milliseconds), then sleeps (`nanosleep`) the rest. No busy spinning.
//! - [`Ticks::Spin`] (`--spin`): the precise schedule with the command subscriber busy-polled between ticks;
//!   commands are taken within a microsecond, one CPU stays busy (for a rig computer with a core to spare).
//! - [`Ticks::Interval`]: a WaitSet interval attachment; simple, but the millisecond rounding shows up
//!   as up to 1 ms of period jitter (see the figures in `docs/ipc.md`).
//!
//! Shutdown: SIGINT/SIGTERM end the WaitSet wait; the loop then locks every brake (`Rig::safe_stop`),
//! publishes a last state and drops its ports, which removes its iceoryx2 resources.

use super::payload::{Command, CommandKind, State};
use super::services::ControllerPorts;
use super::{IoxResult, IpcError, IpcSettings};
use crate::controller::{
    Controller, Faults, Incoming, Mode, Refusal, Request, RigReading, SafetyConfig, Status,
};
use crate::kinematics::LockedPair;
use crate::rig::Rig;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use std::time::{Duration, Instant};

/// How the cycle is timed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ticks {
    /// Sleep to each tick's absolute deadline (the default): no drift, jitter of the wake-up only.
    Precise,
    /// Sleep one period after each cycle's work (drifts by the work's time).
    Interval,
    /// The precise schedule, but busy-polling the command subscriber between ticks instead of sleeping:
    /// a command is taken within a microsecond of its arrival, and one CPU is kept busy. Not the default.
    Spin,
}

/// Options of the loop.
#[derive(Debug, Clone)]
pub struct LoopOptions {
    /// Which rig and iceoryx2 universe to serve.
    pub ipc: IpcSettings,
    /// Cycles per second.
    pub rate_hz: f64,
    /// How each cycle is timed.
    pub ticks: Ticks,
    /// Stop after this many cycles (benchmarks, tests); `None` = until a signal.
    pub max_cycles: Option<u64>,
    /// Record every cycle's start time (for the jitter benchmark).
    pub record_periods: bool,
}

/// How the loop ended.
#[derive(Debug, Clone, Default)]
pub struct LoopReport {
    /// Cycles run.
    pub cycles: u64,
    /// Start of every cycle, relative to the loop start (only with `record_periods`).
    pub cycle_starts: Vec<Duration>,
    /// Stale nodes removed at start-up.
    pub dead_nodes_cleaned: u64,
    /// The controller's mode at the end.
    pub final_mode: Option<Mode>,
}

/// Decodes a wire command.
pub fn decode(cmd: &Command) -> Incoming {
    let request = match CommandKind::from_code(cmd.kind) {
        None => Request::Malformed(Refusal::UnknownKind),
        Some(CommandKind::Setpoint) => Request::Setpoint(cmd.lengths),
        Some(CommandKind::SwitchPair) => {
            let [i, j] = cmd.pair.map(usize::from);
            match (1..=4).contains(&i) && (1..=4).contains(&j) {
                true => LockedPair::new(i - 1, j - 1)
                    .map_or(Request::Malformed(Refusal::BadPair), Request::SwitchPair),
                false => Request::Malformed(Refusal::BadPair),
            }
        }
        Some(CommandKind::Hold) => Request::Hold,
        Some(CommandKind::Reset) => Request::Reset,
        Some(CommandKind::Stop) => Request::Stop,
    };
    Incoming { sender: cmd.sender, sequence: cmd.sequence, stamp_ns: cmd.stamp_ns, request }
}

/// The state message of one cycle.
pub fn encode(status: &Status, reading: Option<&RigReading>, heartbeat: u64, now: Duration) -> State {
    let flag = |b: bool| u8::from(b);
    let device = reading.and_then(|r| r.device);
    State {
        heartbeat,
        stamp_ns: now.as_nanos() as u64,
        last_sequence: status.last_sequence,
        command_stamp_ns: status.command_stamp_ns,
        refused: status.refused,
        last_refused_sequence: status.last_refused_sequence,
        ramped: status.ramped,
        lengths: reading.map_or([f64::NAN; 4], |r| r.lengths),
        targets: status.output.targets,
        goal: status.goal,
        pose: reading.and_then(|r| r.pose).unwrap_or([f64::NAN; 6]),
        mode: status.mode as u32,
        faults: status.faults.bits(),
        last_refusal: status.last_refusal.map_or(0, Refusal::code),
        brakes_released: status.output.release.map(flag),
        brakes_engaged: reading.map_or([0; 4], |r| r.engaged.map(flag)),
        pair: status.pair.map_or([0, 0], |p| p.one_based().map(|k| k as u8)),
        reserved: [0; 2],
        card_pulses: device.map_or([0; 4], |d| d.pulses),
        card_errors: device.map_or(0, |d| d.errors),
        reserved2: [0; 6],
        owner: status.owner,
        last_sender: status.last_sender,
        last_refused_sender: status.last_refused_sender,
        stopped_owner: status.stopped_owner,
        stopped_by: status.stopped_by,
    }
}

/// Everything one cycle touches.
struct Cycle<'a, R: Rig> {
    rig: &'a mut R,
    controller: Controller,
    ports: &'a ControllerPorts,
    start: Instant,
    heartbeat: u64,
    last_reading: Option<RigReading>,
}

impl<R: Rig> Cycle<'_, R> {
    fn now(&self) -> Duration {
        self.start.elapsed()
    }

    /// Drains the command listener and hands every waiting command to the controller.
    fn take_commands(&mut self) -> Result<(), IpcError> {
        self.ports.command_events.try_wait(|_| {}).iox("drain the command events")?;
        while let Some(sample) = self.ports.commands.receive().iox("receive a command")? {
            let now = self.now();
            self.controller.command(now, &decode(&sample));
        }
        Ok(())
    }

    fn run(&mut self) -> Result<(), IpcError> {
        self.take_commands()?;
        let now = self.now();
        let reading = self.rig.read(now);
        let out = self.controller.step(now, reading.as_ref().map_err(|e| e.fault_code()));
        let lost = match &reading {
            Err(e) if e.is_fatal() => Some(e.clone()),
            _ => self.rig.apply(now, &out).err().and_then(|e| {
                self.controller.fault(e.fault_code() | Faults::RIG_APPLY);
                self.rig.safe_stop();
                e.is_fatal().then_some(e)
            }),
        };
        self.last_reading = reading.ok();
        self.publish(now)?;
        // A rig that is gone cannot be driven again: publish the FAULT, then stop (the caller locks up).
        lost.map_or(Ok(()), |e| Err(IpcError::Rig { message: e.to_string() }))
    }

    fn publish(&mut self, now: Duration) -> Result<(), IpcError> {
        self.heartbeat += 1;
        let state = encode(&self.controller.status(), self.last_reading.as_ref(), self.heartbeat, now);
        self.ports.state.send_copy(state).iox("publish the state")?;
        self.ports.state_events.notify().iox("notify the state")?;
        Ok(())
    }
}

/// Runs the controller on `rig` until SIGINT/SIGTERM (or `max_cycles`).
pub fn run<R: Rig>(rig: &mut R, safety: SafetyConfig, options: &LoopOptions) -> Result<LoopReport, IpcError> {
    let config = options.ipc.config()?;
    let ports = ControllerPorts::open(&config, &options.ipc.rig)?;
    let dead_nodes_cleaned = ports.node.try_cleanup_dead_nodes().cleanups;
    let start = Instant::now();
    let first = rig.read(Duration::ZERO).map_err(|e| IpcError::Rig { message: e.to_string() })?;
    let controller = Controller::new(safety, &first);
    let mut cycle = Cycle { rig, controller, ports: &ports, start, heartbeat: 0, last_reading: Some(first) };
    let mut report = LoopReport { dead_nodes_cleaned, ..LoopReport::default() };
    let period = Duration::from_secs_f64(1.0 / options.rate_hz);
    let result = ticking(&mut cycle, period, options, &mut report);
    shut_down(&mut cycle);
    report.final_mode = Some(cycle.controller.mode());
    result.map(|()| report)
}

/// Whatever ended the loop: lock every brake, keep publishing until the rig reports them engaged (at most
/// 300 ms), then let the ports go.
fn shut_down<R: Rig>(cycle: &mut Cycle<'_, R>) {
    cycle.rig.safe_stop();
    cycle.controller.shutdown();
    let deadline = cycle.now() + Duration::from_millis(300);
    loop {
        let now = cycle.now();
        let reading = cycle.rig.read(now).ok();
        let engaged = reading.is_some_and(|r| r.engaged.iter().all(|&e| e));
        cycle.last_reading = reading.or(cycle.last_reading);
        let _ = cycle.publish(now);
        if engaged || now > deadline {
            return;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn record(report: &mut LoopReport, options: &LoopOptions, at: Duration) -> bool {
    report.cycles += 1;
    if options.record_periods {
        report.cycle_starts.push(at);
    }
    options.max_cycles.is_some_and(|m| report.cycles >= m)
}

/// Runs the cycle that is due at `next` and schedules the following one; `true` when the loop must stop.
/// The schedule keeps its phase; after a stall the missed ticks are skipped, not run back to back.
fn tick<R: Rig>(
    cycle: &mut Cycle<'_, R>,
    report: &mut LoopReport,
    options: &LoopOptions,
    next: &mut Duration,
    period: Duration,
) -> Result<bool, IpcError> {
    let at = cycle.now();
    cycle.run()?;
    if record(report, options, at) {
        return Ok(true);
    }
    *next += period;
    let now = cycle.now();
    if now > *next {
        *next = period * (now.as_nanos() / period.as_nanos() + 1) as u32;
    }
    Ok(false)
}

/// What one wait ended with.
enum Wake {
    /// The next cycle is due.
    Tick,
    /// Commands were taken (or nothing happened); not yet time for the cycle.
    Early,
    /// SIGINT/SIGTERM: end the loop.
    Signal,
}

/// The loop of every tick mode: wait as the mode waits (commands are taken while waiting), run the cycle
/// when it is due. The modes differ only in [`Waiter::wait`].
fn ticking<R: Rig>(
    cycle: &mut Cycle<'_, R>,
    period: Duration,
    options: &LoopOptions,
    report: &mut LoopReport,
) -> Result<(), IpcError> {
    let waitset = WaitSetBuilder::new().create::<ipc::Service>().iox("create the WaitSet")?;
    let commands = waitset.attach_notification(&cycle.ports.command_events).iox("attach the listener")?;
    let interval = match options.ticks {
        Ticks::Interval => Some(waitset.attach_interval(period).iox("attach the interval")?),
        Ticks::Precise | Ticks::Spin => None,
    };
    let waiter =
        Waiter { ticks: options.ticks, waitset: &waitset, commands: &commands, interval: interval.as_ref() };
    let mut next = period;
    loop {
        match waiter.wait(cycle, next)? {
            Wake::Signal => return Ok(()),
            Wake::Early => {}
            Wake::Tick => {
                if tick(cycle, report, options, &mut next, period)? {
                    return Ok(());
                }
            }
        }
    }
}

/// How a tick mode waits for the next cycle.
struct Waiter<'r, 's, 'a> {
    ticks: Ticks,
    waitset: &'s WaitSet<ipc::Service>,
    commands: &'r WaitSetGuard<'s, 'a, ipc::Service>,
    interval: Option<&'r WaitSetGuard<'s, 'static, ipc::Service>>,
}

impl Waiter<'_, '_, '_> {
    fn wait<R: Rig>(&self, cycle: &mut Cycle<'_, R>, next: Duration) -> Result<Wake, IpcError> {
        match self.ticks {
            Ticks::Spin => {
                while cycle.now() < next {
                    cycle.take_commands()?;
                    std::hint::spin_loop();
                }
                // A zero wait only looks at the signals: SIGINT/SIGTERM end the loop as in the other modes.
                Ok(if cycle.ports.node.wait(Duration::ZERO).is_err() { Wake::Signal } else { Wake::Tick })
            }
            // The WaitSet until 1 ms before the tick (epoll rounds time-outs up to whole ms), then sleep.
            Ticks::Precise => {
                let until = next.saturating_sub(cycle.now());
                if until <= Duration::from_millis(1) {
                    std::thread::sleep(until);
                    return Ok(Wake::Tick);
                }
                self.wait_in_set(cycle, Some(until - Duration::from_millis(1))).map(|(wake, _)| wake)
            }
            Ticks::Interval => {
                let (wake, ticked) = self.wait_in_set(cycle, None)?;
                Ok(if ticked { Wake::Tick } else { wake })
            }
        }
    }

    /// One WaitSet wait (with a time-out, or until an attachment fires); takes the commands that woke it.
    /// Returns how it ended and whether the interval attachment fired.
    fn wait_in_set<R: Rig>(
        &self,
        cycle: &mut Cycle<'_, R>,
        timeout: Option<Duration>,
    ) -> Result<(Wake, bool), IpcError> {
        let mut failed = None;
        let mut ticked = false;
        let mut on_event = |id: WaitSetAttachmentId<ipc::Service>| {
            if id.has_event_from(self.commands) {
                failed = cycle.take_commands().err();
            }
            ticked |= self.interval.is_some_and(|i| id.has_event_from(i));
            CallbackProgression::Continue
        };
        let result = match timeout {
            Some(t) => self.waitset.wait_and_process_once_with_timeout(&mut on_event, t),
            None => self.waitset.wait_and_process_once(&mut on_event),
        }
        .iox("wait in the WaitSet")?;
        if let Some(e) = failed {
            return Err(e);
        }
        let signal = matches!(result, WaitSetRunResult::Interrupt | WaitSetRunResult::TerminationRequest);
        Ok((if signal { Wake::Signal } else { Wake::Early }, ticked))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wire(kind: u32, pair: [u8; 2]) -> Command {
        let mut c = Command::new(CommandKind::Setpoint, 5, 7, 9);
        c.kind = kind;
        c.pair = pair;
        c
    }

    #[test]
    fn malformed_wire_commands_decode_to_refusals() {
        assert_eq!(decode(&wire(0, [0, 0])).request, Request::Malformed(Refusal::UnknownKind));
        assert_eq!(decode(&wire(99, [1, 2])).request, Request::Malformed(Refusal::UnknownKind));
        for bad in [[0, 0], [1, 1], [2, 5], [0, 3], [255, 1]] {
            assert_eq!(decode(&wire(2, bad)).request, Request::Malformed(Refusal::BadPair), "{bad:?}");
        }
        let ok = decode(&wire(2, [4, 2]));
        assert_eq!((ok.sequence, ok.stamp_ns), (7, 9));
        assert_eq!(ok.request, Request::SwitchPair(LockedPair::new(1, 3).unwrap()));
    }

    #[test]
    fn a_state_reports_the_pair_one_based_and_the_brakes_as_flags() {
        use crate::rig::sim::{SimOptions, SimRig};
        let model = crate::model::RobotModel::builtin();
        let mut rig = SimRig::new(&model, SimOptions::default());
        let mut reading = rig.read(Duration::ZERO).unwrap();
        let mut ctl = Controller::new(SafetyConfig::from_model(&model), &reading);
        let mut now = Duration::ZERO;
        while ctl.mode() != Mode::Running {
            now += Duration::from_millis(5);
            ctl.command(now, &decode(&wire(2, [1, 2])));
            reading = rig.read(now).unwrap();
            let out = ctl.step(now, Ok(&reading));
            rig.apply(now, &out).unwrap();
            assert!(now < Duration::from_secs(1), "no RUNNING: {:?}", ctl.status());
        }
        let s = encode(&ctl.status(), Some(&reading), 3, now);
        assert_eq!((s.pair, s.brakes_released, s.brakes_engaged), ([1, 2], [0, 0, 1, 1], [1, 1, 0, 0]));
        assert_eq!((s.heartbeat, s.mode, s.last_sequence), (3, Mode::Running as u32, 7));
        assert_eq!(s.pose, reading.pose.unwrap());
    }
}
