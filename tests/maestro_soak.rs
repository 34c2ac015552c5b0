//! Soak run (issue 15, item 6; not in CI, it takes minutes):
//!
//!     cargo test --release --locked --test maestro_soak -- --ignored --nocapture
//!
//! 20 runs of a long plan (`rbrps plan --objective paper`, 8 maneuvers and 31 s, like the default plan before the
//! plan objectives) on the emulated card, each with 2–5 events at seeded random moments of its
//! first 42 s: half of them hiccups of 20–60 ms (within the 100-ms reply time-out: late but whole replies,
//! which must not fault), the other half line faults of seeded random kinds — hiccups of 150–450 ms, lost
//! bytes, doubled replies, another leg's pulse, 1–4 stray bytes. After each FAULT
//! the run waits for the link to come back in step and sends Reset; faults after the first come at rest (the
//! executor has ended). It prints, and checks: every run's byte stream without a wire-rule violation, every
//! FAULT recovered by a Reset, the heartbeat never stopped for longer than about one reply time-out.

mod common;

use common::maestro_emulator::LineFault;
use common::maestro_rig::{RigRun, default_plan, fault_names, idle_and_clean, plan_polyline, send};
use common::procs::Watcher;
use rand::{RngExt, SeedableRng, rngs::StdRng};
use rbrps::ipc::State;
use rbrps::ipc::payload::CommandKind;
use std::collections::BTreeMap;
use std::time::{Duration, Instant};

const RUNS: u64 = 20;
const SEED: u64 = 15;
/// Runs at a time (each is a controller, an executor and an emulator thread).
const PARALLEL: u64 = 2;
const RIG: &str = "[brakes]\nengage_time_ms = 60\nrelease_time_ms = 40\n[motion]\nsettle_margin_ms = 150\n";
const REPLY_TIMEOUT: Duration = Duration::from_millis(100);

/// What one run saw.
#[derive(Debug, Default)]
struct Tally {
    completed: u64,
    injected: BTreeMap<&'static str, u64>,
    faults: u64,
    /// Injected faults that raised no FAULT (a hiccup within the time-out, a misdirected reply that was right).
    harmless: u64,
    /// Hiccups within the reply time-out that raised a FAULT anyway (none expected; safe, but a false alarm).
    short_faulted: u64,
    recovered: u64,
    violations: u64,
    longest_pause: Duration,
    fault_bits: u32,
}

/// Receives states until `until` or until `stop` holds; `true` if it held.
fn collect(w: &Watcher, seen: &mut Vec<State>, until: Instant, mut stop: impl FnMut(&State) -> bool) -> bool {
    while Instant::now() < until {
        w.ports.wait_state_event(Duration::from_millis(5)).unwrap();
        while let Some(s) = w.ports.state.receive().unwrap() {
            seen.push(*s);
            if stop(&s) {
                return true;
            }
        }
    }
    false
}

/// Half of the events are hiccups within the reply time-out (a late card, no fault); the rest are faults.
fn random_fault(rng: &mut StdRng) -> (&'static str, LineFault) {
    if rng.random_bool(0.5) {
        return ("short hiccup", LineFault::Hiccup(Duration::from_millis(rng.random_range(20..=60))));
    }
    match rng.random_range(0..5) {
        0 => ("long hiccup", LineFault::Hiccup(Duration::from_millis(rng.random_range(150..=450)))),
        1 => ("lost byte", LineFault::DropByte),
        2 => ("doubled reply", LineFault::Duplicate),
        3 => {
            let asked = rng.random_range(0..4u8);
            let answered = (asked + rng.random_range(1..4u8)) % 4;
            ("another leg's pulse", LineFault::WrongChannel { asked, answered })
        }
        _ => {
            let n = rng.random_range(1..=4);
            ("stray bytes", LineFault::Garbage((0..n).map(|_| rng.random_range(0..=255u8)).collect()))
        }
    }
}

fn one_run(index: u64) -> Tally {
    let mut rng = StdRng::seed_from_u64(SEED * 1000 + index);
    let mut schedule: Vec<Duration> =
        (0..rng.random_range(2..=5)).map(|_| Duration::from_millis(rng.random_range(500..42_000))).collect();
    schedule.sort();
    let mut tally = Tally::default();
    let run = RigRun::new(&format!("soak{index}"), RIG);
    let plan = default_plan();
    let controller = run.controller();
    let watcher = run.u.watcher();
    watcher.wait_alive();
    let executor = run.execute(plan);
    let start = Instant::now();
    let mut seen = Vec::new();
    let mut first = None;
    for (k, at) in schedule.iter().enumerate() {
        collect(&watcher, &mut seen, start + *at, |_| false);
        let (kind, fault) = random_fault(&mut rng);
        *tally.injected.entry(kind).or_default() += 1;
        let t = run.emu.inject(fault.clone());
        first.get_or_insert(t);
        let give_up = Instant::now() + Duration::from_millis(1500);
        if !collect(&watcher, &mut seen, give_up, |s| s.mode == 4) {
            tally.harmless += 1;
            continue;
        }
        if kind == "short hiccup" {
            tally.short_faulted += 1;
            eprintln!("run {index}: {fault:?} within the reply time-out raised a FAULT");
        }
        tally.faults += 1;
        tally.fault_bits |= seen.last().unwrap().faults;
        // Back in step (readings again), then Reset, then a clean IDLE.
        let back = collect(&watcher, &mut seen, Instant::now() + Duration::from_secs(5), |s| {
            s.lengths.iter().all(|l| l.is_finite())
        });
        send(&run.u, CommandKind::Reset, (index << 32) + k as u64);
        let idle = collect(&watcher, &mut seen, Instant::now() + Duration::from_secs(3), idle_and_clean);
        if back && idle {
            tally.recovered += 1;
        } else {
            eprintln!("run {index}: no recovery after {fault:?}: {:?}", seen.last());
        }
    }
    let pause = seen.windows(2).map(|w| w[1].stamp_ns.saturating_sub(w[0].stamp_ns)).max().unwrap_or(0);
    tally.longest_pause = Duration::from_nanos(pause);
    let (status, _, _) = executor.wait(Duration::from_secs(90));
    tally.completed = u64::from(status.success());
    let mut monitor = run.monitor(Duration::from_millis(60), Duration::from_millis(150));
    monitor.plan = Some(plan_polyline(plan));
    monitor.stop_at = first;
    let violations = monitor.check(&run.emu.log());
    for v in &violations {
        eprintln!("run {index}: VIOLATION {v:?}");
    }
    tally.violations = violations.len() as u64;
    drop(watcher);
    run.stop(controller);
    tally
}

#[test]
#[ignore = "a soak run of several minutes; see the module doc"]
fn twenty_runs_of_the_default_plan_with_random_line_faults() {
    let started = Instant::now();
    let mut all = Tally::default();
    for batch in (0..RUNS).collect::<Vec<_>>().chunks(PARALLEL as usize) {
        let tallies: Vec<Tally> = std::thread::scope(|scope| {
            let handles: Vec<_> = batch.iter().map(|&i| scope.spawn(move || one_run(i))).collect();
            handles.into_iter().map(|h| h.join().unwrap()).collect()
        });
        for t in tallies {
            all.completed += t.completed;
            all.faults += t.faults;
            all.harmless += t.harmless;
            all.short_faulted += t.short_faulted;
            all.recovered += t.recovered;
            all.violations += t.violations;
            all.longest_pause = all.longest_pause.max(t.longest_pause);
            all.fault_bits |= t.fault_bits;
            for (k, n) in t.injected {
                *all.injected.entry(k).or_default() += n;
            }
        }
    }
    let injected: u64 = all.injected.values().sum();
    println!(
        "soak: {RUNS} runs in {:.0?} ({} completed the plan); {injected} line faults injected {:?}; {} FAULTs \
         ({}), {} recovered by Reset, {} harmless ({} short hiccups raised a FAULT); {} wire-rule violations; \
         longest heartbeat pause {:?}",
        started.elapsed(),
        all.completed,
        all.injected,
        all.faults,
        fault_names(all.fault_bits),
        all.recovered,
        all.harmless,
        all.short_faulted,
        all.violations,
        all.longest_pause
    );
    assert_eq!(all.violations, 0);
    assert_eq!(all.recovered, all.faults, "every FAULT recovered");
    assert!(all.longest_pause <= REPLY_TIMEOUT + Duration::from_millis(80), "{:?}", all.longest_pause);
}
