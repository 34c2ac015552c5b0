//! A live Rerun viewer as a sink that never holds the program up. Rerun's gRPC client queues messages for a
//! viewer that is not (or no longer) reading and then blocks the logging thread, and its drop waits without
//! limit for a flush; a plan, a roadmap or a run on the rig must not wait on a viewer. So:
//! - [`connect`] waits at most `wait` for the viewer to answer (a closed local port is seen at once), else
//!   one warning and no sink; [`spawn`] starts a viewer first (the `rerun` binary on PATH);
//! - [`ViewerSink`] hands messages to a thread of its own through a bounded queue: when the viewer stops
//!   reading and the queue is full, messages are dropped (one warning) instead of blocking, and a flush
//!   (also the one when the stream is dropped) waits at most `wait` and only warns — the viewer is a
//!   convenience, the file is the record.
//!
//! Warnings go to the caller's [`Warn`] (a command line prints them on standard error): this module prints
//! nothing itself.

use rerun::external::re_uri::ProxyUri;
use rerun::log::{ChunkBatcherConfig, LogMsg};
use rerun::sink::{GrpcSink, GrpcSinkConnectionState, LogSink, SinkFlushError};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::time::{Duration, Instant};

/// Messages held for a slow viewer before they are dropped.
const QUEUE: usize = 4096;

/// Where the warnings go: each is one line.
pub type Warn = fn(std::fmt::Arguments);

/// A new Rerun viewer, and a sink to it once it has answered within `wait`; otherwise one warning and `None`.
pub fn spawn(wait: Duration, warn: Warn) -> Option<Box<dyn LogSink>> {
    match rerun::spawn(&rerun::SpawnOptions::default()) {
        Ok(spawned) => {
            let url = format!("rerun+http://127.0.0.1:{}/proxy", spawned.port);
            match url.parse::<ProxyUri>() {
                Ok(uri) => connect("--spawn", &uri, wait, warn),
                Err(e) => {
                    warn(format_args!(
                        "warning: --spawn: the viewer's address {url}: {e}; going on without it"
                    ));
                    None
                }
            }
        }
        Err(e) => {
            // Rerun's message is a page of install hints; its first sentence says what is wrong.
            let text = e.to_string();
            let first = text.split_once('.').map_or(text.as_str(), |(a, _)| a).trim();
            warn(format_args!(
                "warning: --spawn: cannot start a Rerun viewer ({first}); going on without it (pip install \
                 rerun-sdk==0.36.3 puts `rerun` on PATH)"
            ));
            None
        }
    }
}

/// A sink to the viewer at `uri` once it has answered within `wait`; otherwise one warning and `None`.
/// `option` (`--connect`, `--spawn`) names it in messages.
pub fn connect(option: &'static str, uri: &ProxyUri, wait: Duration, warn: Warn) -> Option<Box<dyn LogSink>> {
    let warn_no_viewer = |problem: &str| {
        warn(format_args!(
            "warning: {option}: no Rerun viewer at {uri} ({problem}); going on without it (start one with \
             `rerun`, or raise --viewer-wait-ms)"
        ));
    };
    if let Err(problem) = refused_at_once(uri, wait) {
        warn_no_viewer(&problem);
        return None;
    }
    let sink = GrpcSink::new(uri.clone());
    let since = Instant::now();
    let problem = loop {
        match sink.status() {
            GrpcSinkConnectionState::Connected => {
                return Some(Box::new(ViewerSink::new(sink, (option, warn), wait)));
            }
            GrpcSinkConnectionState::Disconnected(e) => {
                break e.err().map_or("it closed the connection".into(), |e| e.to_string());
            }
            GrpcSinkConnectionState::Connecting { .. } if since.elapsed() >= wait => {
                break format!("no answer within {} ms", wait.as_millis());
            }
            GrpcSinkConnectionState::Connecting { .. } => std::thread::sleep(Duration::from_millis(10)),
        }
    };
    warn_no_viewer(&problem);
    // Dropping the sink would flush it, which waits seconds for a connection that is not there; its
    // thread retries in the background until the program ends.
    std::mem::forget(sink);
    None
}

/// A viewer on this machine (an IP address or `localhost`) whose port is closed is refused by the kernel at
/// once: no need to wait. Other hosts are left to the gRPC client (a name lookup could itself block).
fn refused_at_once(uri: &ProxyUri, wait: Duration) -> Result<(), String> {
    use rerun::external::re_uri::external::url::Host;
    let port = uri.origin.port;
    let ip: std::net::IpAddr = match &uri.origin.host {
        Host::Ipv4(a) => (*a).into(),
        Host::Ipv6(a) => (*a).into(),
        Host::Domain(d) if d == "localhost" => std::net::Ipv4Addr::LOCALHOST.into(),
        Host::Domain(_) => return Ok(()),
    };
    match std::net::TcpStream::connect_timeout(&(ip, port).into(), wait) {
        Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => Err("connection refused".into()),
        _ => Ok(()),
    }
}

enum Cmd {
    Msg(LogMsg),
    Flush(Duration, SyncSender<Result<(), SinkFlushError>>),
}

/// Rerun's gRPC sink behind a bounded queue and a thread of its own (see the module docs).
pub struct ViewerSink {
    queue: SyncSender<Cmd>,
    option: &'static str,
    warn: Warn,
    /// The longest a flush waits for the viewer (`--viewer-wait-ms`).
    wait: Duration,
    dropping: AtomicBool,
}

impl ViewerSink {
    fn new(inner: GrpcSink, (option, warn): (&'static str, Warn), wait: Duration) -> Self {
        let (queue, rx) = sync_channel(QUEUE);
        let spawned = std::thread::Builder::new().name("rbrps-viewer".into()).spawn(move || feed(inner, rx));
        if let Err(e) = spawned {
            warn(format_args!(
                "warning: {option}: cannot start the viewer's thread ({e}); going on without it"
            ));
        }
        Self { queue, option, warn, wait, dropping: AtomicBool::new(false) }
    }

    fn warn_once(&self, what: &str) {
        if !self.dropping.swap(true, Ordering::Relaxed) {
            (self.warn)(format_args!(
                "warning: {}: {what}; the viewer misses the rest of the recording",
                self.option
            ));
        }
    }
}

/// The thread: everything queued goes to the gRPC sink, in order.
fn feed(inner: GrpcSink, rx: Receiver<Cmd>) {
    for cmd in rx {
        match cmd {
            Cmd::Msg(msg) => inner.send(msg),
            Cmd::Flush(timeout, done) => {
                let _ = done.send(inner.flush_blocking(timeout));
            }
        }
    }
    // The stream is over: let the sink go without the unbounded flush of its drop.
    std::mem::forget(inner);
}

impl LogSink for ViewerSink {
    fn send(&self, msg: LogMsg) {
        match self.queue.try_send(Cmd::Msg(msg)) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) => self.warn_once("the viewer stopped reading"),
            Err(TrySendError::Disconnected(_)) => self.warn_once("the viewer's connection is gone"),
        }
    }

    fn flush_blocking(&self, timeout: Duration) -> Result<(), SinkFlushError> {
        let timeout = timeout.min(self.wait);
        let (done, answer) = sync_channel(1);
        let flushed = match self.queue.try_send(Cmd::Flush(timeout, done)) {
            Ok(()) => answer.recv_timeout(timeout).unwrap_or(Err(SinkFlushError::Timeout)),
            Err(_) => Err(SinkFlushError::failed("the viewer is not reading")),
        };
        if let Err(e) = flushed {
            self.warn_once(&format!("the stream to the viewer did not finish ({e})"));
        }
        Ok(())
    }

    fn default_batcher_config(&self) -> ChunkBatcherConfig {
        ChunkBatcherConfig::LOW_LATENCY
    }
}
