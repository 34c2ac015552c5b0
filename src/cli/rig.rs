//! `rbrps rig status | stop | reset`: the operator's console for a running controller, from any terminal.
//! Knows the command line and the terminal; the rules (who owns the rig, what a Stop does, when a Reset is
//! taken) are the controller's (`rbrps::controller`, docs/ipc.md), the link is `rbrps::ipc`.

use super::controller::LinkArgs;
use super::output::{emit, list, stdout};
use super::{Cli, CliResult, Failure};
use anyhow::anyhow;
use rbrps::controller::{Mode, fault, refusal};
use rbrps::ipc::payload::{Command, CommandKind, sender_id, sender_pid};
use rbrps::ipc::services::ClientPorts;
use rbrps::ipc::{IpcError, State};
use serde::Serialize;
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// How long a console command waits for a live controller: a missing one is reported within ~200 ms.
const CONNECT: Duration = Duration::from_millis(150);
/// How long a console command waits for the second heartbeat of a controller that answered (its `--rate`
/// may be as low as 1 Hz).
const SLOW_BEAT: Duration = Duration::from_millis(2100);
/// How long a Stop may take to lock every brake (the controller's brake time-out is 500 ms).
const STOP_WAIT: Duration = Duration::from_secs(3);
/// How long a Reset waits for an executor that just ended to let go of the rig (its silence must exceed
/// the controller's watchdog time, 100 ms by default).
const OWNER_LAPSE: Duration = Duration::from_millis(400);

#[derive(Debug, clap::Subcommand)]
pub enum RigCmd {
    /// The controller's state: mode, locked pair, owner, brakes, lengths, pose, faults, refusals, heartbeat.
    Status(StatusArgs),
    /// Stop now, even while an executor owns the rig: the actuators stop, every brake locks through the safe
    /// sequence, the running executor exits 1. Safe to send twice.
    Stop(OneShotArgs),
    /// Leave FAULT (every brake stays locked, mode IDLE); refused when not in FAULT or while an executor
    /// owns the rig.
    Reset(OneShotArgs),
}

#[derive(Debug, clap::Args)]
pub struct StatusArgs {
    /// Keep watching: a line whenever the mode, the pair, the owner or the faults change (and a live line on
    /// a terminal), until Ctrl-C (exit 0) or the controller goes away (exit 1). Not with --json.
    #[arg(long)]
    pub watch: bool,
    #[command(flatten)]
    pub link: LinkArgs,
}

#[derive(Debug, clap::Args)]
pub struct OneShotArgs {
    #[command(flatten)]
    pub link: LinkArgs,
}

pub fn run(cli: &Cli, cmd: &RigCmd) -> CliResult {
    match cmd {
        RigCmd::Status(args) if args.watch && cli.json => Err(Failure::input(anyhow!(
            "rig status: --json prints one object and --watch a line per change: leave one of them out"
        ))),
        RigCmd::Status(args) => {
            let console = Console::connect(&args.link)?;
            if args.watch { console.watch() } else { status(cli, &console) }
        }
        RigCmd::Stop(args) => stop(cli, Console::connect(&args.link)?),
        RigCmd::Reset(args) => reset(cli, Console::connect(&args.link)?),
    }
}

/// The ports of one console command and the controller's latest live state.
pub struct Console {
    ports: ClientPorts,
    rig: String,
    latest: State,
    /// When `latest` arrived, and the time between the last two heartbeats.
    received: Instant,
    cycle: Option<Duration>,
}

fn ipc_failure(e: IpcError) -> Failure {
    match e {
        IpcError::Interrupted => Failure::task(anyhow!("interrupted")),
        e => Failure::task(e),
    }
}

impl Console {
    /// Opens the services and waits (≤ [`CONNECT`]) for a state with a fresh heartbeat (the history
    /// sample alone could be a dead controller's).
    pub fn connect(link: &LinkArgs) -> Result<Self, Failure> {
        let settings = link.settings();
        let config = settings.config().map_err(Failure::input)?;
        let role = format!("console-{}", std::process::id());
        let ports = ClientPorts::open(&config, &settings.rig, &role).map_err(ipc_failure)?;
        let since = Instant::now();
        let mut first: Option<(State, Instant)> = None;
        // A controller at a low --rate beats seldom: once a state has come, wait for its next beat longer.
        while since.elapsed() < if first.is_some() { SLOW_BEAT } else { CONNECT } {
            if let Some(s) = ports.latest_state().map_err(ipc_failure)? {
                match first {
                    Some((f, at)) if s.heartbeat != f.heartbeat => {
                        let cycle =
                            Some(at.elapsed() / (s.heartbeat.saturating_sub(f.heartbeat).max(1) as u32));
                        let rig = settings.rig.clone();
                        return Ok(Self { ports, rig, latest: s, received: Instant::now(), cycle });
                    }
                    Some(_) => {}
                    None => first = Some((s, Instant::now())),
                }
            }
            ports.wait_state_event(Duration::from_millis(10)).map_err(ipc_failure)?;
        }
        if let Some((f, _)) = first {
            return Err(Failure::task(anyhow!(
                "the controller of rig '{}' is not beating: heartbeat {} did not change within {} ms (hung, or \
                 gone); restart `rbrps controller` (its brakes lock on their own)",
                settings.rig,
                f.heartbeat,
                SLOW_BEAT.as_millis()
            )));
        }
        Err(Failure::task(anyhow!(
            "no controller answering on rbrps/{}/state within {} ms; start one with `rbrps controller --sim` \
             (or --port DEVICE), with the same --rig-name/--ipc-prefix/--ipc-root",
            settings.rig,
            CONNECT.as_millis()
        )))
    }

    /// The controller's latest live state.
    pub fn state(&self) -> State {
        self.latest
    }

    /// The next state with a new heartbeat; `None` when none came within `timeout` (the controller is gone).
    fn next(&mut self, timeout: Duration) -> Result<Option<State>, Failure> {
        self.next_or_signal(timeout).map_err(ipc_failure)
    }

    /// [`Console::next`], with a SIGINT/SIGTERM as [`IpcError::Interrupted`].
    fn next_or_signal(&mut self, timeout: Duration) -> Result<Option<State>, IpcError> {
        let since = Instant::now();
        loop {
            if let Some(s) = self.ports.latest_state()?
                && s.heartbeat != self.latest.heartbeat
            {
                let beats = s.heartbeat.saturating_sub(self.latest.heartbeat).max(1) as u32;
                self.cycle = Some(self.received.elapsed() / beats);
                self.latest = s;
                self.received = Instant::now();
                return Ok(Some(s));
            }
            let left = timeout.saturating_sub(since.elapsed());
            if left.is_zero() {
                return Ok(None);
            }
            self.ports.wait_state_event(left.min(Duration::from_millis(20)))?;
        }
    }

    /// Sends `kind` as a new sender and waits for the controller's answer (taken or refused).
    fn send(&mut self, kind: CommandKind) -> Result<(u64, State), Failure> {
        let sender = sender_id();
        let command = Command::new(kind, sender, 1, 0);
        // A Stop is idempotent: sent again when the answer is slow (a full command buffer, a stalled loop).
        for _ in 0..3 {
            if let Some(s) =
                self.ports.send_confirmed(command, Duration::from_millis(300)).map_err(ipc_failure)?
            {
                self.latest = s;
                self.received = Instant::now();
                return Ok((sender, s));
            }
            if kind != CommandKind::Stop {
                break;
            }
        }
        Err(Failure::task(anyhow!("the controller of rig '{}' did not answer the {kind:?}", self.rig)))
    }

    fn watch(mut self) -> CliResult {
        let live = std::io::stdout().is_terminal();
        let mut last_key = None;
        let mut last_live = Instant::now() - Duration::from_secs(1);
        let mut state = self.latest;
        loop {
            // Ctrl-C ends the watch: that is how it is meant to end (iceoryx2 takes SIGINT/SIGTERM as a
            // termination request, which its node reports).
            if self.ports.node.wait(Duration::ZERO).is_err() {
                if live {
                    stdout("\n")?;
                }
                return Ok(());
            }
            let key = (state.mode, state.pair, state.faults, state.owner);
            if last_key != Some(key) {
                let clear = if live { "\r\x1b[K" } else { "" };
                stdout(&format!("{clear}{} {}\n", clock(), change_line(&state)))?;
                last_key = Some(key);
            }
            if live && last_live.elapsed() >= Duration::from_millis(100) {
                stdout(&format!("\r\x1b[K{}", live_line(&state, self.cycle)))?;
                last_live = Instant::now();
            }
            match self.next_or_signal(Duration::from_millis(500)) {
                Ok(Some(s)) => state = s,
                Ok(None) => {
                    if live {
                        stdout("\n")?;
                    }
                    return Err(Failure::task(anyhow!(
                        "the controller of rig '{}' went away (no heartbeat for 500 ms; last: {})",
                        self.rig,
                        change_line(&state)
                    )));
                }
                // Ctrl-C while waiting (the listener takes the signal).
                Err(IpcError::Interrupted) => {
                    if live {
                        stdout("\n")?;
                    }
                    return Ok(());
                }
                Err(e) => return Err(ipc_failure(e)),
            }
        }
    }
}

/// `HH:MM:SS.mmm` (UTC) for the change lines.
fn clock() -> String {
    let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
    let ms = now.as_millis() % 86_400_000;
    format!("{:02}:{:02}:{:02}.{:03}", ms / 3_600_000, ms / 60_000 % 60, ms / 1000 % 60, ms % 1000)
}

fn mode_name(state: &State) -> &'static str {
    Mode::from_code(state.mode).map_or("UNKNOWN", Mode::name)
}

fn pair_text(pair: [u8; 2]) -> Option<String> {
    (pair != [0, 0]).then(|| format!("{},{}", pair[0], pair[1]))
}

/// A sender as an operator can find it: its process and that process's command line, where this machine
/// knows them (ids made by rbrps carry the process id).
pub fn who(sender: u64) -> String {
    if sender == 0 {
        return "nobody".into();
    }
    let pid = sender_pid(sender);
    let cmdline = std::fs::read(format!("/proc/{pid}/cmdline")).ok().map(|raw| {
        let words: Vec<String> = raw
            .split(|&b| b == 0)
            .filter(|w| !w.is_empty())
            .map(|w| String::from_utf8_lossy(w).into())
            .collect();
        let mut text = words.join(" ");
        if text.chars().count() > 80 {
            text = text.chars().take(77).collect::<String>() + "...";
        }
        text
    });
    match cmdline {
        Some(c) if !c.is_empty() => format!("process {pid} ({c})"),
        _ => format!("process {pid} (not running here; sender {sender:#x})"),
    }
}

fn change_line(s: &State) -> String {
    let pair = pair_text(s.pair).map_or(String::new(), |p| format!(" pair {p}"));
    let owner = if s.owner == 0 { String::new() } else { format!(" owner {}", who(s.owner)) };
    let faults =
        if s.faults == 0 { String::new() } else { format!(" faults {}", fault::names(s.faults).join(", ")) };
    format!("{}{pair}{owner}{faults}", mode_name(s))
}

fn live_line(s: &State, cycle: Option<Duration>) -> String {
    let brakes: String = s.brakes_released.iter().map(|&b| if b != 0 { 'R' } else { 'L' }).collect();
    let cycle = cycle.map_or(String::new(), |c| format!(" cycle {:.1} ms", c.as_secs_f64() * 1e3));
    format!("{} brakes {brakes} lengths {} m hb {}{cycle}", mode_name(s), list(&s.lengths, 4), s.heartbeat)
}

#[derive(Serialize)]
struct SenderJson {
    id: u64,
    pid: u64,
    who: String,
}

fn sender_json(id: u64) -> Option<SenderJson> {
    (id != 0).then(|| SenderJson { id, pid: sender_pid(id), who: who(id) })
}

#[derive(Serialize)]
struct RefusalJson {
    code: u32,
    name: &'static str,
    sequence: u64,
    sender: Option<SenderJson>,
}

#[derive(Serialize)]
struct StatusJson {
    rig: String,
    mode: &'static str,
    /// The locked pair, 1-based, when exactly two brakes are released.
    pair: Option<[u8; 2]>,
    owner: Option<SenderJson>,
    brakes_released: [bool; 4],
    brakes_engaged: [bool; 4],
    lengths: [f64; 4],
    targets: [f64; 4],
    goal: [f64; 4],
    /// Where the rig knows it (the simulated rig); null otherwise.
    pose: Option<[f64; 6]>,
    faults: Vec<&'static str>,
    fault_bits: u32,
    refused: u64,
    last_refusal: Option<RefusalJson>,
    ramped: u64,
    last_command: Option<SenderJson>,
    last_sequence: u64,
    stopped_owner: Option<SenderJson>,
    stopped_by: Option<SenderJson>,
    heartbeat: u64,
    heartbeat_age_ms: f64,
    cycle_ms: Option<f64>,
    card_pulses: [u16; 4],
    card_errors: u16,
}

fn status_json(console: &Console) -> StatusJson {
    let s = &console.latest;
    let pose = s.pose.iter().all(|v| v.is_finite()).then_some(s.pose);
    let last_refusal = (s.refused > 0).then(|| RefusalJson {
        code: s.last_refusal,
        name: refusal::name(s.last_refusal),
        sequence: s.last_refused_sequence,
        sender: sender_json(s.last_refused_sender),
    });
    StatusJson {
        rig: console.rig.clone(),
        mode: mode_name(s),
        pair: (s.pair != [0, 0]).then_some(s.pair),
        owner: sender_json(s.owner),
        brakes_released: s.brakes_released.map(|b| b != 0),
        brakes_engaged: s.brakes_engaged.map(|b| b != 0),
        lengths: s.lengths,
        targets: s.targets,
        goal: s.goal,
        pose,
        faults: fault::names(s.faults),
        fault_bits: s.faults,
        refused: s.refused,
        last_refusal,
        ramped: s.ramped,
        last_command: sender_json(s.last_sender),
        last_sequence: s.last_sequence,
        stopped_owner: sender_json(s.stopped_owner),
        stopped_by: sender_json(s.stopped_by),
        heartbeat: s.heartbeat,
        heartbeat_age_ms: console.received.elapsed().as_secs_f64() * 1e3,
        cycle_ms: console.cycle.map(|c| c.as_secs_f64() * 1e3),
        card_pulses: s.card_pulses,
        card_errors: s.card_errors,
    }
}

fn status(cli: &Cli, console: &Console) -> CliResult {
    let j = status_json(console);
    emit(cli.json, &j, || status_text(&j))
}

fn status_text(j: &StatusJson) -> String {
    let flags = |f: &[bool; 4]| f.iter().map(|&b| if b { "1" } else { "0" }).collect::<Vec<_>>().join(" ");
    let pair = j.pair.map_or("no pair locked".into(), |p| format!("locked pair {},{}", p[0], p[1]));
    let owner = j.owner.as_ref().map_or("no owner".into(), |o| format!("owned by {}", o.who));
    let pose = j.pose.map_or(
        "unknown (a servo card's controller knows it only when started with --pose, until a rig fault)"
            .into(),
        |p| list(&p, 5).replace(' ', ""),
    );
    let faults = if j.faults.is_empty() {
        "none".into()
    } else {
        format!("{}: every brake locked until `rbrps rig reset` (clear the cause first)", j.faults.join(", "))
    };
    let refusals = j.last_refusal.as_ref().map_or("none".into(), |r| {
        let from = r.sender.as_ref().map_or("no sender".into(), |s| s.who.clone());
        format!("{} (latest: command {} of {from}: {})", j.refused, r.sequence, r.name)
    });
    let stopped = match (&j.stopped_owner, &j.stopped_by) {
        (Some(o), Some(b)) => format!("\n  stopped  the run of {} by {}", o.who, b.who),
        (Some(o), None) => format!("\n  stopped  the run of {}", o.who),
        _ => String::new(),
    };
    let cycle = j.cycle_ms.map_or(String::new(), |c| format!(", cycle {c:.1} ms"));
    format!(
        "rig '{}': {}, {pair}, {owner}\n  brakes   released {}   engaged {}\n  lengths  {} m\n  targets  {} m\n  \
         pose     {pose}\n  faults   {faults}\n  refused  {refusals}{stopped}\n  heartbeat {}, {:.1} ms ago{cycle}\n",
        j.rig,
        j.mode,
        flags(&j.brakes_released),
        flags(&j.brakes_engaged),
        list(&j.lengths, 5),
        list(&j.targets, 5),
        j.heartbeat,
        j.heartbeat_age_ms,
    )
}

#[derive(Serialize)]
struct OneShotJson {
    rig: String,
    done: bool,
    mode: &'static str,
    all_locked: bool,
    /// The run this Stop ended, if one was running.
    stopped_owner: Option<SenderJson>,
    faults: Vec<&'static str>,
    error: Option<String>,
    /// Time from sending to the state that showed the result, ms.
    took_ms: f64,
}

fn one_shot_json(console: &Console, done: bool, since: Instant) -> OneShotJson {
    let s = &console.latest;
    OneShotJson {
        rig: console.rig.clone(),
        done,
        mode: mode_name(s),
        all_locked: s.all_locked(),
        stopped_owner: None,
        faults: fault::names(s.faults),
        error: None,
        took_ms: since.elapsed().as_secs_f64() * 1e3,
    }
}

/// A failed one-shot command: with `--json` its object (with the error), then exit 1.
fn refused(cli: &Cli, mut json: OneShotJson, message: String) -> CliResult {
    if cli.json {
        json.error = Some(message.clone());
        emit(true, &json, String::new)?;
    }
    Err(Failure::task(anyhow!(message)))
}

fn stop(cli: &Cli, mut console: Console) -> CliResult {
    let since = Instant::now();
    let (sender, answer) = console.send(CommandKind::Stop)?;
    // The run this Stop ended, as its answer names it (the controller forgets a silent stopped sender).
    let ended = (answer.stopped_by == sender).then_some(answer.stopped_owner).filter(|&o| o != 0);
    // Done when every brake is commanded locked and reported engaged (IDLE, or FAULT which locks them too).
    let mut state = console.latest;
    while !(state.all_locked() && matches!(Mode::from_code(state.mode), Some(Mode::Idle | Mode::Fault))) {
        if since.elapsed() > STOP_WAIT {
            let msg = format!(
                "the rig did not report every brake locked within {} s ({}): check the brakes",
                STOP_WAIT.as_secs(),
                change_line(&state)
            );
            return refused(cli, one_shot_json(&console, false, since), msg);
        }
        match console.next(Duration::from_millis(500))? {
            Some(s) => state = s,
            None => return Err(Failure::task(anyhow!("the controller went away during the Stop"))),
        }
    }
    let mut json = one_shot_json(&console, true, since);
    json.stopped_owner = ended.and_then(sender_json);
    emit(cli.json, &json, || {
        let run =
            json.stopped_owner.as_ref().map_or(String::new(), |o| format!("; ended the run of {}", o.who));
        let fault = if json.faults.is_empty() {
            String::new()
        } else {
            format!("; in FAULT ({}): `rbrps rig reset` once the cause is cleared", json.faults.join(", "))
        };
        format!(
            "rig '{}': stopped, every brake locked ({}) in {:.0} ms{run}{fault}\n",
            json.rig, json.mode, json.took_ms
        )
    })
}

fn reset(cli: &Cli, mut console: Console) -> CliResult {
    let since = Instant::now();
    let state = console.latest;
    if Mode::from_code(state.mode) != Some(Mode::Fault) {
        let msg = format!(
            "rig '{}' is not in FAULT ({}): nothing to reset{}",
            console.rig,
            change_line(&state),
            if state.owner != 0 { "; `rbrps rig stop` stops the run" } else { "" }
        );
        return refused(cli, one_shot_json(&console, false, since), msg);
    }
    // An executor that just saw the FAULT and ended still owns the rig until its silence passes the
    // watchdog time: give it that long before sending.
    let mut state = state;
    while state.owner != 0 && since.elapsed() < OWNER_LAPSE {
        match console.next(Duration::from_millis(500))? {
            Some(s) => state = s,
            None => return Err(Failure::task(anyhow!("the controller went away"))),
        }
    }
    let faults = fault::names(state.faults);
    let (sender, answer) = console.send(CommandKind::Reset)?;
    if answer.last_refused_sender == sender {
        let why = match answer.last_refusal {
            refusal::OWNED => format!(
                "{} owns the rig and is still sending: stop it first (`rbrps rig stop`, or Ctrl-C in its terminal)",
                who(answer.owner)
            ),
            refusal::NOT_IN_FAULT => {
                format!("it is not in FAULT ({}): nothing to reset", change_line(&answer))
            }
            code => format!("refusal code {code}: {}", refusal::name(code)),
        };
        let msg = format!("rig '{}' refused the Reset: {why}", console.rig);
        return refused(cli, one_shot_json(&console, false, since), msg);
    }
    let json = one_shot_json(&console, true, since);
    emit(cli.json, &json, || {
        format!(
            "rig '{}': FAULT cleared (was: {}); every brake locked, mode {}; go on from here with \
             `rbrps plan --from-rig` and `rbrps execute`\n",
            json.rig,
            faults.join(", "),
            json.mode
        )
    })
}
