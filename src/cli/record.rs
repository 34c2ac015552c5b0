//! Where a recording goes: `--record FILE.rrd` (resolved with the command's other outputs,
//! [`super::files::Files`]; a file is written atomically: a temporary file next to it, renamed once the
//! stream is flushed and its footer written, and only when the command's other outputs are written too; a
//! pipe or a terminal is streamed into), `--spawn` (a new Rerun viewer; needs `rerun` on PATH),
//! `--connect [URL]` (a running viewer). Any combination; with none, nothing is recorded.
//!
//! The stream is opened only after the planning is done, so the planner never waits on a viewer. A viewer
//! is a convenience: one that cannot be started or does not answer within `--viewer-wait-ms` gets one
//! warning and the command goes on without it, and one that stops reading never holds the command up
//! ([`rbrps::viz::viewer`]).

use super::Failure;
use super::args::bounded;
use super::files::Chosen;
use super::output::note;
use anyhow::{Context, anyhow};
use rbrps::model::RobotModel;
use rbrps::viz::{Layout, RecordingError, RecordingFile, UrdfScene, viewer};
use rerun::RecordingStream;
use rerun::external::re_uri::ProxyUri;
use rerun::sink::LogSink;
use std::path::PathBuf;
use std::time::Duration;

#[derive(Debug, Clone, clap::Args)]
pub struct RecordArgs {
    /// Write a Rerun recording to FILE.rrd (open it with `rerun FILE.rrd`, Rerun 0.36.3).
    #[arg(long, value_name = "FILE.rrd")]
    pub record: Option<PathBuf>,
    /// Also stream the recording to a new Rerun viewer (needs the `rerun` binary on PATH).
    #[arg(long)]
    pub spawn: bool,
    /// Also stream the recording to a running Rerun viewer [default URL: rerun+http://127.0.0.1:9876/proxy].
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = rerun::DEFAULT_CONNECT_URL)]
    pub connect: Option<String>,
    /// How long to wait for the viewer of --spawn or --connect to answer before going on without it, ms
    /// (100..=10000).
    #[arg(long, value_name = "MS", default_value_t = 2000)]
    pub viewer_wait_ms: u64,
}

/// An open recording: the stream, and the file it is written to (under a temporary name until it is
/// finished).
pub struct Recorder {
    pub rec: RecordingStream,
    file: Option<RecordFile>,
}

/// The recording's file as it is written, and what chose it (for messages).
struct RecordFile {
    label: String,
    file: RecordingFile,
}

/// A finished recording whose file is still under its temporary name: [`Finished::commit`] moves it into
/// place; dropped without that, the temporary file is removed.
pub struct Finished {
    file: Option<RecordFile>,
}

impl RecordArgs {
    pub fn wanted(&self) -> bool {
        self.record.is_some() || self.spawn || self.connect.is_some()
    }

    /// Checks the options before any work is done: the URL parses, the wait is within bounds. (The file is
    /// checked with the command's other files, [`super::files::Files`].)
    pub fn check(&self) -> Result<(), Failure> {
        bounded("--viewer-wait-ms", self.viewer_wait_ms, 100..=10_000, " ms").map_err(Failure::input)?;
        if let Some(url) = &self.connect {
            proxy_uri(url)?;
        }
        Ok(())
    }

    /// The robot's URDF ready to draw (its meshes read), when a recording is wanted: checked before any work,
    /// so that a mesh that cannot be read is refused like a bad option.
    pub fn scene(&self, model: &RobotModel) -> Result<Option<UrdfScene>, Failure> {
        if !self.wanted() {
            return Ok(None);
        }
        let scene = UrdfScene::new(model)
            .map_err(|e| Failure::input(anyhow!("cannot draw the robot for the recording: {e}")))?;
        Ok(Some(scene))
    }

    /// Opens the stream with `layout` as its active blueprint, into `file` (the `--record` output as the
    /// command's [`super::files::Files`] resolved it) and the viewers asked for; `None` when no recording
    /// was asked for, or when only viewers were and none answered.
    pub fn open(
        &self,
        app: &'static str,
        layout: Layout,
        file: Option<Chosen>,
    ) -> Result<Option<Recorder>, Failure> {
        if !self.wanted() {
            return Ok(None);
        }
        self.check()?;
        let wait = Duration::from_millis(self.viewer_wait_ms);
        let mut sinks: Vec<Box<dyn LogSink>> = Vec::new();
        let file = file.map(RecordFile::open).transpose()?;
        if let Some(f) = &file {
            sinks.push(Box::new(f.file.sink().map_err(|e| f.fail(e))?));
        }
        if self.spawn {
            sinks.extend(viewer::spawn(wait, note));
        }
        if let Some(url) = &self.connect {
            sinks.extend(viewer::connect("--connect", &proxy_uri(url)?, wait, note));
        }
        if sinks.is_empty() {
            return Ok(None);
        }
        let rec = rerun::RecordingStreamBuilder::new(app)
            .set_sinks(sinks)
            .context("cannot open the recording")
            .map_err(Failure::task)?;
        let recorder = Recorder { rec, file };
        layout.send(&recorder.rec).context("cannot send the blueprint").map_err(Failure::task)?;
        Ok(Some(recorder))
    }
}

fn proxy_uri(url: &str) -> Result<ProxyUri, Failure> {
    url.parse::<ProxyUri>().map_err(|e| Failure::input(anyhow!("--connect {url}: {e}")))
}

impl RecordFile {
    /// The temporary file (or the stream) the recording is written into.
    fn open(chosen: Chosen) -> Result<Self, Failure> {
        match RecordingFile::stage(&chosen.output) {
            Ok(file) => Ok(Self { label: chosen.label, file }),
            Err(e) => Err(Failure::task(anyhow!("{}: {e}", chosen.label))),
        }
    }

    /// The library's error, as the command's failure naming the file.
    fn fail(&self, e: RecordingError) -> Failure {
        Failure::task(anyhow!("{}: {e}", self.label))
    }
}

impl Recorder {
    /// Flushes every sink and writes the file's footer; the file keeps its temporary name until
    /// [`Finished::commit`].
    pub fn finish(mut self) -> Result<Finished, Failure> {
        let file = self.file.take();
        let flushed = self.rec.flush_with_timeout(Duration::from_secs(60));
        // The last handle of the stream: its file sink writes the footer and closes the file here.
        drop(self);
        let finished = Finished { file };
        if let Some(f) = &finished.file {
            flushed.map_err(|e| f.fail(RecordingError::Write(e.to_string())))?;
            f.file.check_footer().map_err(|e| f.fail(e))?;
        }
        Ok(finished)
    }
}

impl Finished {
    /// Moves the file into place; its path as given, or `None` when no file was recorded. A recording that
    /// cannot be moved into place is removed.
    pub fn commit(mut self) -> Result<Option<PathBuf>, Failure> {
        let Some(RecordFile { label, file }) = self.file.take() else { return Ok(None) };
        file.commit().map(Some).map_err(|e| Failure::task(anyhow!("{label}: {e}")))
    }
}
