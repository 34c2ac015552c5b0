//! Attempts to break each safety rule through the command interface, against the simulated rig, and a
//! property test that checks the invariants on every output of random command sequences.

use super::*;
use crate::rig::Rig;
use crate::rig::sim::{SimOptions, SimRig};
use proptest::prelude::*;

const CYCLE: Duration = Duration::from_millis(5);

/// The controller, the simulated rig and a clock, stepped together; every output is checked.
struct Bench {
    ctl: Controller,
    rig: SimRig,
    now: Duration,
    seq: u64,
    prev: RigOutput,
    reset_seen: bool,
}

impl Bench {
    fn new(track_pose: bool) -> Self {
        let model = RobotModel::builtin();
        let mut rig = SimRig::new(&model, SimOptions { track_pose, ..SimOptions::default() });
        let first = rig.read(Duration::ZERO).unwrap();
        let ctl = Controller::new(SafetyConfig::from_model(&model), &first);
        let prev = ctl.output();
        Self { ctl, rig, now: Duration::ZERO, seq: 0, prev, reset_seen: false }
    }

    fn send(&mut self, request: Request) {
        self.send_from(1, request);
    }

    /// A command from a sender that read the state just now (its Stop count is the current one).
    fn send_from(&mut self, sender: u64, request: Request) {
        let stops = self.ctl.status().stops;
        self.send_seen(sender, stops, request);
    }

    /// A command from a sender that saw `stops` Stops when it started.
    fn send_seen(&mut self, sender: u64, stops: u64, request: Request) {
        self.seq += 1;
        self.reset_seen |= request == Request::Reset;
        let cmd = Incoming { sender, sequence: self.seq, stamp_ns: self.seq, stops, request };
        self.ctl.command(self.now, &cmd);
    }

    /// One cycle: read, step, check the invariants, apply.
    fn cycle(&mut self) -> RigOutput {
        self.now += CYCLE;
        let mode_before = self.ctl.mode();
        let reading = self.rig.read(self.now).map_err(|e| e.fault_code());
        let out = self.ctl.step(self.now, reading.as_ref().map_err(|c| *c));
        check_invariants(&self.ctl, &self.prev, &out, reading.as_ref().ok(), mode_before, self.reset_seen);
        self.reset_seen = false;
        self.rig.apply(self.now, &out).unwrap();
        self.prev = out;
        out
    }

    fn cycles(&mut self, n: usize) {
        (0..n).for_each(|_| {
            self.cycle();
        });
    }

    /// Cycles while feeding the watchdog with `request` every cycle, until `done` or `max` cycles.
    fn run_until(&mut self, request: Request, max: usize, done: impl Fn(&Controller) -> bool) -> bool {
        for _ in 0..max {
            self.send(request);
            self.cycle();
            if done(&self.ctl) {
                return true;
            }
        }
        false
    }

    fn home(&self) -> [f64; LEGS] {
        self.ctl.status().output.targets
    }

    /// Locks `pair` from IDLE and waits for RUNNING.
    fn lock(&mut self, pair: LockedPair) {
        self.lock_from(1, pair);
    }

    /// `sender` locks `pair` and waits for RUNNING.
    fn lock_from(&mut self, sender: u64, pair: LockedPair) {
        let mut ok = false;
        for _ in 0..200 {
            self.send_from(sender, Request::SwitchPair(pair));
            self.cycle();
            if self.ctl.mode() == Mode::Running && self.ctl.status().pair == Some(pair) {
                ok = true;
                break;
            }
        }
        assert!(ok, "switch to {pair} did not finish: {:?}", self.ctl.status());
    }
}

fn pair(i: usize, j: usize) -> LockedPair {
    LockedPair::new(i - 1, j - 1).unwrap()
}

/// The rules of the module doc, on one output.
fn check_invariants(
    ctl: &Controller,
    prev: &RigOutput,
    out: &RigOutput,
    reading: Option<&RigReading>,
    mode_before: Mode,
    reset_seen: bool,
) {
    let cfg = ctl.config();
    assert!(out.released_count() <= 2, "more than two brakes released: {out:?}");
    for k in 0..LEGS {
        let t = out.targets[k];
        assert!(t.is_finite() && cfg.in_stroke(k, t), "target {t} of leg {} outside the stroke", k + 1);
        let max = cfg.speed[k] * cfg.max_step.min(CYCLE).as_secs_f64() + 1e-12;
        assert!((t - prev.targets[k]).abs() <= max, "leg {} faster than its speed limit", k + 1);
    }
    let brakes_changed = out.release != prev.release;
    let targets_changed = out.targets != prev.targets;
    assert!(!(brakes_changed && targets_changed), "brakes and targets changed together");
    let newly_released = (0..LEGS).any(|k| out.release[k] && !prev.release[k]);
    let newly_locked = (0..LEGS).any(|k| !out.release[k] && prev.release[k]);
    assert!(!(newly_released && newly_locked), "a brake released in the same step as one locked");
    if newly_released {
        let r = reading.expect("a release needs a reading");
        let still = (0..LEGS).all(|k| (r.lengths[k] - out.targets[k]).abs() <= cfg.position_tolerance);
        assert!(still, "a brake released while the actuators moved");
        let engaged = (0..LEGS).all(|k| out.release[k] || r.engaged[k]);
        assert!(engaged, "a brake released before the others reported engaged");
    }
    if newly_locked && ctl.mode() != Mode::Fault {
        let r = reading.expect("a lock needs a reading");
        let still = (0..LEGS).all(|k| (r.lengths[k] - out.targets[k]).abs() <= cfg.position_tolerance);
        assert!(still, "a brake locked while the actuators moved (and no fault)");
    }
    if targets_changed {
        let r = reading.expect("motion needs a reading");
        assert_eq!(ctl.mode(), Mode::Running, "targets moved outside RUNNING");
        assert_eq!(out.released_count(), 2, "targets moved without exactly two legs free");
        assert!((0..LEGS).all(|k| r.engaged[k] != out.release[k]), "targets moved with brakes in transition");
    }
    if ctl.mode() == Mode::Fault {
        assert_eq!(out.released_count(), 0, "FAULT with a brake released");
    }
    if mode_before == Mode::Fault && !reset_seen {
        assert_eq!(ctl.mode(), Mode::Fault, "left FAULT without a reset");
    }
}

#[test]
fn starts_idle_all_locked_and_refuses_setpoints() {
    let mut b = Bench::new(true);
    let home = b.home();
    b.send(Request::Setpoint(home.map(|l| l + 0.001)));
    b.cycles(3);
    let s = b.ctl.status();
    assert_eq!((s.mode, s.refused, s.last_refusal), (Mode::Idle, 1, Some(Refusal::NotRunning)));
    assert_eq!(s.output.released_count(), 0);
    assert_eq!(s.output.targets, home);
}

#[test]
fn a_switch_locks_the_new_pair_before_releasing_the_old() {
    let mut b = Bench::new(true);
    b.lock(pair(1, 2));
    // From 1,2 (3,4 free) to 3,4: all four must be locked and engaged before 1,2 release.
    let mut saw_all_locked = false;
    let done = b.run_until(Request::SwitchPair(pair(3, 4)), 300, |c| c.mode() == Mode::Running);
    assert!(done);
    assert_eq!(b.ctl.status().pair, Some(pair(3, 4)));
    // Replay it, watching every output.
    let mut b = Bench::new(true);
    b.lock(pair(1, 2));
    for _ in 0..300 {
        b.send(Request::SwitchPair(pair(3, 4)));
        let out = b.cycle();
        saw_all_locked |= out.released_count() == 0;
        if out.release == [true, true, false, false] {
            assert!(saw_all_locked, "1,2 released before 3,4 were locked");
            return;
        }
        assert!(!(out.release[0] || out.release[1]) || !saw_all_locked || out.released_count() <= 2);
    }
    panic!("the switch never released 1,2");
}

#[test]
fn three_brakes_are_never_released_whatever_the_sequence() {
    let mut b = Bench::new(true);
    b.lock(pair(1, 2));
    for p in [pair(1, 3), pair(2, 4), pair(1, 4), pair(2, 3), pair(3, 4)] {
        // Ask for a new pair every cycle, in a rotating order: no output may free three legs.
        for _ in 0..40 {
            b.send(Request::SwitchPair(p));
            b.send(Request::SwitchPair(pair(1, 2)));
            b.send(Request::SwitchPair(p));
            assert!(b.cycle().released_count() <= 2);
        }
    }
    assert!(b.run_until(Request::SwitchPair(pair(3, 4)), 400, |c| c.mode() == Mode::Running));
    assert_ne!(b.ctl.mode(), Mode::Fault);
}

#[test]
fn a_switch_waits_until_the_actuators_stand_still() {
    let mut b = Bench::new(true);
    b.lock(pair(1, 2));
    let far = b.home().map(|l| l + 0.004);
    b.send(Request::Setpoint(far));
    b.cycles(2);
    // Switch while the legs are moving: the brakes must not change until the targets are reached...
    b.send(Request::SwitchPair(pair(3, 4)));
    let before = b.ctl.output();
    b.cycle();
    assert_eq!(b.ctl.output().release, before.release);
    // ...and the switch froze the motion where it was (the goal is now the current target).
    let frozen = b.ctl.output().targets;
    assert!(frozen[0] < far[0]);
    assert!(b.run_until(Request::SwitchPair(pair(3, 4)), 300, |c| c.mode() == Mode::Running));
    assert_eq!(b.ctl.output().targets, frozen);
}

#[test]
fn setpoints_during_a_switch_are_refused() {
    let mut b = Bench::new(true);
    b.lock(pair(1, 2));
    b.send(Request::SwitchPair(pair(3, 4)));
    b.cycle();
    let target = b.home().map(|l| l + 0.002);
    b.send(Request::Setpoint(target));
    b.cycle();
    let s = b.ctl.status();
    assert_eq!((s.refused, s.last_refusal), (1, Some(Refusal::NotRunning)));
    assert_ne!(s.goal, target);
}

#[test]
fn nan_infinite_and_out_of_stroke_setpoints_are_refused_and_counted() {
    let mut b = Bench::new(true);
    b.lock(pair(1, 2));
    let home = b.home();
    let stroke = b.ctl.config().stroke;
    let bad = [
        ([f64::NAN, home[1], home[2], home[3]], Some(Refusal::NotFinite)),
        ([home[0], f64::INFINITY, home[2], home[3]], Some(Refusal::NotFinite)),
        ([home[0], home[1], f64::NEG_INFINITY, home[3]], Some(Refusal::NotFinite)),
        ([home[0], home[1], home[2], stroke[3].max + 1e-6], Some(Refusal::OutOfStroke)),
        ([stroke[0].min - 1e-6, home[1], home[2], home[3]], Some(Refusal::OutOfStroke)),
    ];
    for (n, (lengths, code)) in bad.iter().enumerate() {
        b.send(Request::Setpoint(*lengths));
        b.cycle();
        let s = b.ctl.status();
        assert_eq!((s.refused, s.last_refusal, s.last_refused_sequence), (n as u64 + 1, *code, b.seq));
        assert_eq!(s.output.targets, home, "part of a refused setpoint was applied");
        assert_eq!(s.mode, Mode::Running);
    }
}

#[test]
fn fast_setpoints_are_ramped_at_the_speed_limit_along_a_straight_line() {
    let mut b = Bench::new(true);
    b.lock(pair(1, 2));
    let home = b.home();
    let goal = [home[0] + 0.004, home[1] - 0.002, home[2], home[3] + 0.001];
    b.send(Request::Setpoint(goal));
    let speed = b.ctl.config().speed[0];
    b.cycle();
    let t = b.ctl.output().targets;
    // Leg 1 has the longest way: it moves at the limit; the others in proportion.
    assert!(((t[0] - home[0]) - speed * CYCLE.as_secs_f64()).abs() < 1e-12);
    assert!(((t[1] - home[1]) / (t[0] - home[0]) + 0.5).abs() < 1e-9);
    assert_eq!(b.ctl.status().ramped, 1);
    assert!(b.run_until(Request::Setpoint(goal), 100, |c| c.output().targets == goal));
}

#[test]
fn silence_trips_the_watchdog_locks_everything_and_only_reset_leaves_fault() {
    let mut b = Bench::new(true);
    b.lock(pair(1, 2));
    let last_command = b.now - CYCLE; // run_until sent, then cycled once
    let mut tripped_at = None;
    for _ in 0..40 {
        b.cycle();
        if b.ctl.mode() == Mode::Fault {
            tripped_at = Some(b.now);
            break;
        }
    }
    let tripped_at = tripped_at.expect("the watchdog never tripped");
    let cfg = b.ctl.config().clone();
    assert!(tripped_at - last_command > cfg.watchdog && tripped_at - last_command <= cfg.watchdog + CYCLE);
    let s = b.ctl.status();
    assert_eq!((s.faults.contains(Faults::WATCHDOG), s.output.released_count()), (true, 0));
    // Commands other than Reset do not leave FAULT.
    for r in [Request::SwitchPair(pair(3, 4)), Request::Setpoint(b.home()), Request::Hold, Request::Stop] {
        b.send(r);
        b.cycles(2);
        assert_eq!(b.ctl.mode(), Mode::Fault);
    }
    b.send(Request::Reset);
    b.cycle();
    assert_eq!((b.ctl.mode(), b.ctl.status().faults), (Mode::Idle, Faults::NONE));
    b.lock(pair(3, 4));
}

#[test]
fn the_watchdog_also_guards_hold_and_switching() {
    for start in [Request::Hold, Request::SwitchPair(pair(3, 4))] {
        let mut b = Bench::new(true);
        b.lock(pair(1, 2));
        b.send(start);
        b.cycles(25);
        assert_eq!(b.ctl.mode(), Mode::Fault, "silence after {start:?}");
        assert_eq!(b.ctl.output().released_count(), 0);
    }
}

#[test]
fn idle_is_not_guarded_by_the_watchdog() {
    let mut b = Bench::new(true);
    b.cycles(100);
    assert_eq!(b.ctl.mode(), Mode::Idle);
}

#[test]
fn stop_stands_still_then_locks_all_and_the_rig_ends_locked() {
    let mut b = Bench::new(true);
    b.lock(pair(2, 4));
    b.send(Request::Setpoint(b.home().map(|l| l - 0.002)));
    b.cycles(3);
    assert!(b.run_until(Request::Stop, 200, |c| c.mode() == Mode::Idle));
    let r = b.rig.read(b.now).unwrap();
    assert_eq!(r.engaged, [true; 4]);
    b.cycles(50);
    assert_eq!(b.ctl.mode(), Mode::Idle);
}

#[test]
fn a_rig_failure_is_a_fault() {
    let mut b = Bench::new(true);
    b.lock(pair(1, 2));
    b.now += CYCLE;
    let out = b.ctl.step(b.now, Err(Faults::RIG_READ));
    assert_eq!((out.released_count(), b.ctl.mode()), (0, Mode::Fault));
    assert_eq!(b.ctl.status().faults, Faults::RIG_READ);
}

#[test]
fn a_bad_reading_is_a_fault() {
    let mut b = Bench::new(true);
    b.lock(pair(1, 2));
    let mut r = b.rig.read(b.now).unwrap();
    r.lengths[2] = f64::NAN;
    b.send(Request::Hold);
    b.now += CYCLE;
    b.ctl.step(b.now, Ok(&r));
    assert_eq!((b.ctl.mode(), b.ctl.status().faults), (Mode::Fault, Faults::BAD_READING));
}

#[test]
fn a_brake_that_never_engages_times_out_into_fault() {
    let mut b = Bench::new(true);
    b.lock(pair(1, 2));
    b.send(Request::SwitchPair(pair(3, 4)));
    // Feed readings in which legs 3,4 never report engaged.
    for _ in 0..200 {
        b.send(Request::SwitchPair(pair(3, 4)));
        b.now += CYCLE;
        let mut r = b.rig.read(b.now).unwrap();
        r.engaged[2] = false;
        r.engaged[3] = false;
        let out = b.ctl.step(b.now, Ok(&r));
        assert!(!(out.release[0] || out.release[1]), "1,2 released although 3,4 never engaged");
        b.rig.apply(b.now, &out).unwrap();
        if b.ctl.mode() == Mode::Fault {
            assert_eq!(b.ctl.status().faults, Faults::BRAKE_TIMEOUT);
            return;
        }
    }
    panic!("no brake time-out");
}

#[test]
fn a_malformed_command_is_refused_but_feeds_the_watchdog() {
    let mut b = Bench::new(true);
    b.lock(pair(1, 2));
    for _ in 0..60 {
        b.send(Request::Malformed(Refusal::UnknownKind));
        b.cycle();
    }
    let s = b.ctl.status();
    assert_eq!((s.mode, s.refused, s.last_refusal), (Mode::Running, 60, Some(Refusal::UnknownKind)));
}

#[test]
fn a_trajectory_moves_the_simulated_platform_and_brings_it_back() {
    let mut b = Bench::new(true);
    let home_pose = b.rig.pose();
    b.lock(pair(1, 2));
    let home = b.home();
    let out = [home[0] + 0.003, home[1] - 0.002, home[2] + 0.004, home[3] - 0.001];
    assert!(b.run_until(Request::Setpoint(out), 200, |c| c.output().targets == out));
    b.cycles(1);
    let moved = b.rig.pose().distance(&home_pose, 0.1);
    assert!(moved > 1e-3, "the platform did not move ({moved})");
    assert!(b.run_until(Request::Setpoint(home), 200, |c| c.output().targets == home));
    b.send(Request::Hold);
    b.cycles(1);
    assert!(b.rig.pose().distance(&home_pose, 0.1) < 1e-9);
    assert!(b.run_until(Request::SwitchPair(pair(3, 4)), 300, |c| c.mode() == Mode::Running));
    assert!(b.ctl.status().faults.is_empty());
}

/// A random command: which one, and how many cycles of silence follow it.
fn arb_request() -> impl Strategy<Value = Request> {
    let length = prop_oneof![
        8 => 0.29f64..0.37,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => 0.2f64..0.45,
    ];
    prop_oneof![
        6 => proptest::array::uniform4(length).prop_map(Request::Setpoint),
        3 => (0usize..6).prop_map(|i| Request::SwitchPair(LockedPair::ALL[i])),
        1 => Just(Request::Hold),
        1 => Just(Request::Reset),
        1 => Just(Request::Stop),
        1 => (0usize..Refusal::ALL.len()).prop_map(|k| Request::Malformed(Refusal::ALL[k])),
    ]
}

#[test]
fn a_sender_that_started_before_a_stop_never_takes_the_rig_after_it() {
    // The race of issue 25: an executor connects (and reads the Stop count), the operator stops the idle
    // rig, then the executor's first SwitchPair arrives, at every delay after the Stop.
    for delay in 0..30 {
        let mut b = Bench::new(false);
        let seen = b.ctl.status().stops;
        b.send_from(7, Request::Stop);
        assert_eq!((b.ctl.status().stops, b.ctl.status().last_stop_by), (seen + 1, 7));
        b.cycles(delay);
        for _ in 0..50 {
            b.send_seen(1, seen, Request::SwitchPair(pair(1, 2)));
            b.send_seen(1, seen, Request::Setpoint(b.home()));
            let out = b.cycle();
            let s = b.ctl.status();
            assert_eq!((s.mode, s.owner, out.released_count()), (Mode::Idle, 0, 0), "after {delay} cycles");
            assert_eq!((s.last_refusal, s.last_refused_sender), (Some(Refusal::StaleStop), 1));
        }
        // A sender that started after the Stop (it saw the new count) may take the rig.
        b.lock_from(2, pair(1, 2));
        assert_eq!(b.ctl.status().owner, 2);
    }
}

#[test]
fn every_stop_counts_from_any_sender_in_any_mode() {
    let mut b = Bench::new(false);
    b.send_from(3, Request::Stop);
    b.send_from(3, Request::Stop);
    b.lock(pair(1, 2));
    b.send_from(0, Request::Stop);
    let s = b.ctl.status();
    assert_eq!((s.stops, s.last_stop_by, s.stopped_owner), (3, 0, 1));
    b.ctl.fault(Faults::RIG_READ);
    b.send_from(4, Request::Stop);
    assert_eq!((b.ctl.status().stops, b.ctl.status().last_stop_by), (4, 4));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    /// Random Stops from a second sender while a first one starts its run with the count it read at the
    /// start: once a Stop came after that, none of its commands is ever taken again.
    #[test]
    fn no_run_slips_past_a_stop(stop_at in proptest::collection::vec(0usize..60, 0..4), start in 0usize..30) {
        let mut b = Bench::new(false);
        b.cycles(start);
        let seen = b.ctl.status().stops;
        for n in 0..60 {
            if stop_at.contains(&n) {
                b.send_from(9, Request::Stop);
            }
            b.send_seen(1, seen, Request::SwitchPair(pair(1, 2)));
            let s = b.ctl.status();
            if s.stops > seen {
                prop_assert!(s.owner != 1 && s.last_sender != 1, "taken after a Stop: {:?}", s);
            }
            b.cycle();
        }
    }

    /// Random commands with random gaps (sometimes longer than the watchdog): every output keeps the
    /// invariants (checked in `cycle`), the rig never jams, and a silent stream always ends in FAULT.
    #[test]
    fn random_command_streams_keep_every_invariant(
        script in proptest::collection::vec((arb_request(), 0usize..30), 1..60)
    ) {
        let mut b = Bench::new(false);
        // A Stop's locking needs nobody to feed the watchdog (it only locks) until a pair is asked for again.
        let mut stopping = false;
        for (request, gap) in script {
            b.send(request);
            stopping = match request {
                Request::Stop => true,
                Request::SwitchPair(_) => false,
                _ => stopping,
            };
            let sent_at = b.now;
            for _ in 0..=gap {
                b.cycle();
            }
            let status = b.ctl.status();
            prop_assert!(!status.faults.contains(Faults::JAMMED));
            let silent = b.now - sent_at > b.ctl.config().watchdog;
            if silent && status.mode != Mode::Idle && !stopping {
                prop_assert_eq!(status.mode, Mode::Fault);
            }
            if stopping {
                prop_assert!(matches!(status.mode, Mode::Switching | Mode::Idle | Mode::Fault), "{:?}", status);
            }
            stopping &= status.mode == Mode::Switching;
        }
    }
}

#[test]
fn a_second_sender_is_refused_while_the_first_owns_the_rig() {
    let mut b = Bench::new(true);
    b.lock(pair(1, 2));
    assert_eq!(b.ctl.status().owner, 1);
    let goal = b.home().map(|l| l + 0.001);
    for request in [Request::SwitchPair(pair(3, 4)), Request::Setpoint(goal), Request::Hold, Request::Reset] {
        b.send(Request::Setpoint(b.home()));
        b.send_from(2, request);
        b.cycle();
        let s = b.ctl.status();
        assert_eq!(
            (s.last_refusal, s.last_refused_sender, s.last_refused_sequence),
            (Some(Refusal::Owned), 2, b.seq)
        );
        assert_eq!((s.mode, s.pair, s.owner), (Mode::Running, Some(pair(1, 2)), 1), "{request:?}");
        assert_eq!(s.last_sender, 1, "the refused command is not the latest applied");
    }
    // Only the owner feeds the watchdog: another sender's stream does not keep a silent owner's rig armed.
    let mut faulted = false;
    for _ in 0..40 {
        b.send_from(2, Request::Setpoint(b.home()));
        faulted |= b.cycle().released_count() == 0 && b.ctl.mode() == Mode::Fault;
    }
    assert!(faulted && b.ctl.status().faults.contains(Faults::WATCHDOG), "{:?}", b.ctl.status());
}

#[test]
fn a_stop_from_another_sender_wins_over_the_owners_stream_that_follows_it() {
    let mut b = Bench::new(true);
    b.lock(pair(1, 2));
    let far = b.home().map(|l| l + 0.004);
    b.send(Request::Setpoint(far));
    b.cycles(3);
    b.send_from(7, Request::Stop);
    // The owner did not notice: it keeps streaming setpoints and asking for pairs, every cycle.
    for n in 0..100 {
        b.send(Request::Setpoint(far));
        b.send(Request::SwitchPair(pair(3, 4)));
        let out = b.cycle();
        let s = b.ctl.status();
        assert_eq!((s.stopped_owner, s.stopped_by, s.owner), (1, 7, 0));
        assert_eq!((s.last_refusal, s.last_refused_sender), (Some(Refusal::Stopped), 1));
        assert!(out.targets[0] < far[0], "a setpoint after the Stop moved the actuators");
        if n > 60 {
            assert_eq!((s.mode, out.released_count()), (Mode::Idle, 0));
        }
    }
    assert!(b.ctl.status().faults.is_empty());
    // A new sender may take the rig.
    b.lock_from(8, pair(3, 4));
    assert_eq!(b.ctl.status().owner, 8);
}

#[test]
fn a_stop_takes_over_a_switch_and_a_second_stop_changes_nothing() {
    for engage_cycles in [0, 2, 5, 9, 12, 14, 16, 18, 22] {
        let mut b = Bench::new(true);
        b.lock(pair(1, 2));
        b.send(Request::SwitchPair(pair(1, 3)));
        b.cycles(1);
        for _ in 0..engage_cycles {
            b.send(Request::SwitchPair(pair(1, 3)));
            b.cycle();
        }
        b.send_from(2, Request::Stop);
        b.send_from(2, Request::Stop);
        assert_eq!((b.ctl.status().stopped_owner, b.ctl.status().stopped_by), (1, 2));
        // Nobody feeds the watchdog from here on: the Stop's locking does not need it (and the stopped
        // owner, silent, is forgotten after the watchdog time).
        let done = (0..200).any(|_| {
            b.cycle();
            b.ctl.mode() == Mode::Idle
        });
        let s = b.ctl.status();
        assert!(done, "after {engage_cycles} cycles of the switch: {s:?}");
        assert_eq!((s.output.released_count(), s.faults), (0, Faults::NONE));
        b.cycles(40);
        assert_eq!((b.ctl.mode(), b.ctl.status().faults), (Mode::Idle, Faults::NONE));
    }
}

#[test]
fn the_owners_own_stop_ends_its_ownership_without_a_latch() {
    let mut b = Bench::new(true);
    b.lock(pair(1, 2));
    assert!(b.run_until(Request::Stop, 200, |c| c.mode() == Mode::Idle));
    assert_eq!((b.ctl.status().owner, b.ctl.status().stopped_owner), (0, 0));
    b.lock(pair(3, 4));
    b.lock_from(1, pair(3, 4));
}

#[test]
fn reset_is_refused_outside_fault_and_from_another_sender_while_the_owner_talks() {
    let mut b = Bench::new(true);
    b.send_from(2, Request::Reset);
    b.cycle();
    let s = b.ctl.status();
    assert_eq!((s.refused, s.last_refusal, s.mode), (1, Some(Refusal::NotInFault), Mode::Idle));
    b.lock(pair(1, 2));
    b.ctl.fault(Faults::RIG_READ);
    b.cycle();
    assert_eq!(b.ctl.mode(), Mode::Fault);
    // The owner still talks (an executor that has not yet noticed): nobody else may reset the rig.
    b.send(Request::Setpoint(b.home()));
    b.send_from(2, Request::Reset);
    b.cycle();
    assert_eq!((b.ctl.mode(), b.ctl.status().last_refusal), (Mode::Fault, Some(Refusal::Owned)));
    // Silent for longer than the watchdog: the owner is gone, and the reset works.
    b.cycles(25);
    assert_eq!(b.ctl.status().owner, 0);
    b.send_from(2, Request::Reset);
    b.cycle();
    let s = b.ctl.status();
    assert_eq!(
        (s.mode, s.faults, s.output.released_count(), s.last_sender),
        (Mode::Idle, Faults::NONE, 0, 2)
    );
}

#[test]
fn a_command_without_a_sender_is_refused_but_a_stop_is_taken_from_anyone() {
    let mut b = Bench::new(true);
    b.send_from(0, Request::SwitchPair(pair(1, 2)));
    b.cycle();
    assert_eq!((b.ctl.mode(), b.ctl.status().last_refusal), (Mode::Idle, Some(Refusal::NoSender)));
    b.lock(pair(1, 2));
    b.send_from(0, Request::Stop);
    assert_eq!((b.ctl.status().stopped_owner, b.ctl.status().stopped_by), (1, 0));
    assert!((0..200).any(|_| {
        b.cycle();
        b.ctl.mode() == Mode::Idle
    }));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    /// Random commands from three senders: every output keeps the invariants (checked in `cycle`), only the
    /// owner's Setpoint, SwitchPair and Hold are ever taken, and a run a Stop ended never takes one again.
    #[test]
    fn only_the_owner_commands_the_rig_and_a_stopped_run_stays_stopped(
        script in proptest::collection::vec((1u64..4, arb_request(), 0usize..8), 1..120)
    ) {
        let mut b = Bench::new(false);
        for (sender, request, gap) in script {
            let before = b.ctl.status();
            b.send_from(sender, request);
            let s = b.ctl.status();
            let applied = s.last_sender == sender && s.last_sequence == b.seq;
            // (A Hold with nothing running is taken and does nothing.)
            let acts = matches!(request, Request::Setpoint(_) | Request::SwitchPair(_))
                || (request == Request::Hold && s.mode == Mode::Hold && before.mode != Mode::Hold);
            if applied && acts {
                prop_assert_eq!(s.owner, sender, "taken from a non-owner: {:?} {:?}", request, s);
            }
            if before.stopped_owner == sender && request != Request::Stop {
                prop_assert!(!applied, "a stopped run's {:?} was taken: {:?}", request, s);
            }
            // (In IDLE or FAULT a silent owner may be gone by the time the Stop comes.)
            let armed = matches!(before.mode, Mode::Running | Mode::Hold | Mode::Switching);
            if armed && before.owner != 0 && before.owner != sender && request == Request::Stop {
                prop_assert_eq!((s.stopped_owner, s.stopped_by, s.owner), (before.owner, sender, 0));
            }
            for _ in 0..=gap {
                b.cycle();
            }
        }
    }
}

#[test]
fn the_simulated_rig_switches_as_the_planner_prices_a_switch() {
    let safety = SafetyConfig::from_model(&RobotModel::builtin());
    assert_eq!(safety.switch_timing(), SwitchTiming::default());
    assert_eq!(safety.engage_time, Duration::from_millis(40));
}
