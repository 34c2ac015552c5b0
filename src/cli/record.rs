//! Where a recording goes: `--record FILE.rrd` (written atomically: a temporary file beside it, renamed once
//! the stream is flushed and its footer written), `--spawn` (a new Rerun viewer; needs `rerun` on PATH),
//! `--connect [URL]` (a running viewer). Any combination; with none, nothing is recorded.
//! The stream is opened only after the planning is done, so the planner never waits on a viewer.

use super::Failure;
use super::args::{check_output, parent};
use anyhow::{Context, anyhow};
use rbrps::model::RobotModel;
use rbrps::viz::{Layout, UrdfScene};
use rerun::RecordingStream;
use rerun::sink::{FileSink, GrpcSink, LogSink};
use std::path::{Path, PathBuf};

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
}

/// An open recording: the stream, and the temporary file to rename when it is finished.
pub struct Recorder {
    pub rec: RecordingStream,
    file: Option<(PathBuf, PathBuf)>,
}

impl RecordArgs {
    pub fn wanted(&self) -> bool {
        self.record.is_some() || self.spawn || self.connect.is_some()
    }

    /// Checks the options before any work is done: the file's directory exists, the URL parses.
    pub fn check(&self) -> Result<(), Failure> {
        if let Some(path) = &self.record {
            check_output("--record", path)?;
        }
        if let Some(url) = &self.connect {
            url.parse::<rerun::external::re_uri::ProxyUri>()
                .map_err(|e| Failure::input(anyhow!("--connect {url}: {e}")))?;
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

    /// Opens the stream with `layout` as its active blueprint; `None` when no recording was asked for.
    pub fn open(&self, app: &'static str, layout: Layout) -> Result<Option<Recorder>, Failure> {
        if !self.wanted() {
            return Ok(None);
        }
        self.check()?;
        let mut sinks: Vec<Box<dyn LogSink>> = Vec::new();
        let mut file = None;
        if let Some(path) = &self.record {
            let tmp = temp_path(path);
            let sink = FileSink::new(&tmp)
                .with_context(|| format!("--record {}: cannot create the file", path.display()))
                .map_err(Failure::input)?;
            sinks.push(Box::new(sink));
            file = Some((tmp, path.clone()));
        }
        if self.spawn {
            let spawned = rerun::spawn(&rerun::SpawnOptions::default()).map_err(|e| {
                // Rerun's message is a page of install hints; its first sentence says what is wrong.
                let text = e.to_string();
                let first = text.split_once('.').map_or(text.as_str(), |(a, _)| a).trim().to_string();
                Failure::task(anyhow!(
                    "--spawn: cannot start a Rerun viewer: {first} (pip install rerun-sdk==0.36.3)"
                ))
            })?;
            sinks.push(grpc(&format!("rerun+http://127.0.0.1:{}/proxy", spawned.port))?);
        }
        if let Some(url) = &self.connect {
            sinks.push(grpc(url)?);
        }
        let rec = rerun::RecordingStreamBuilder::new(app)
            .set_sinks(sinks)
            .context("cannot open the recording")
            .map_err(Failure::task)?;
        layout.send(&rec).context("cannot send the blueprint").map_err(Failure::task)?;
        Ok(Some(Recorder { rec, file }))
    }
}

fn grpc(url: &str) -> Result<Box<dyn LogSink>, Failure> {
    let uri = url.parse().map_err(|e| Failure::input(anyhow!("--connect {url}: {e}")))?;
    Ok(Box::new(GrpcSink::new(uri)))
}

fn temp_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    parent(path).join(format!(".{name}.tmp-{}", std::process::id()))
}

impl Recorder {
    /// Flushes every sink, writes the file's footer and moves the file into place.
    pub fn finish(self) -> Result<Option<PathBuf>, Failure> {
        let Recorder { rec, file } = self;
        let flushed = rec.flush_with_timeout(std::time::Duration::from_secs(60));
        drop(rec);
        let Some((tmp, target)) = file else { return Ok(None) };
        if let Err(e) = flushed {
            let _ = std::fs::remove_file(&tmp);
            return Err(Failure::task(anyhow!(
                "--record {}: cannot flush the recording: {e}",
                target.display()
            )));
        }
        std::fs::rename(&tmp, &target)
            .with_context(|| format!("--record {}: cannot move the recording into place", target.display()))
            .map_err(Failure::task)?;
        Ok(Some(target))
    }
}
