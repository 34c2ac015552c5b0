//! `rbrps roadmap build`: Algorithm 2 with Table II at the end.

use super::files::{Chosen, Files};
use super::maneuver::{ManeuverArgs, named};
use super::output::emit;
use super::record::{Finished, RecordArgs};
use super::{Cli, CliResult, Failure};
use anyhow::anyhow;
use indicatif::{ProgressBar, ProgressStyle};
use rbrps::fsutil::{FileKind, read_bytes};
use rbrps::model::RobotModel;
use rbrps::roadmap::{
    BuildOptions, ExportFormat, MAX_TRIED, Neighbours, OptionsError, Roadmap, RoadmapFileError, Stats, build,
    from_bytes, options_of, to_bytes,
};
use rbrps::viz::UrdfScene;
use serde::Serialize;
use std::fmt::Write;
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Subcommand)]
pub enum RoadmapCmd {
    /// Sample configurations and connect neighbours with the best maneuvers (Algorithm 2).
    Build(BuildArgs),
    /// Write a roadmap file in a format other tools read: Graphviz DOT, GraphML, networkx node-link JSON.
    Export(ExportArgs),
}

/// `rbrps roadmap export FILE --format dot|graphml|json [--out F]`.
#[derive(Debug, Clone, clap::Args)]
pub struct ExportArgs {
    /// A roadmap written by `rbrps roadmap build --out`.
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// `dot` (Graphviz: `neato -n2 -Tsvg` draws the nodes at their x, y), `graphml` (typed attributes), `json`
    /// (networkx's node-link JSON: `networkx.node_link_graph(data, edges="links")`).
    #[arg(long, value_parser = named::<ExportFormat>())]
    pub format: ExportFormat,
    /// Where to write it [default: standard output].
    #[arg(long, value_name = "F")]
    pub out: Option<PathBuf>,
}

/// How the roadmap is built (shared with `plan`, which builds one when none is given).
#[derive(Debug, Clone, clap::Args)]
pub struct BuildArgs {
    /// Number of random configurations.
    #[arg(long, default_value_t = BuildOptions::PAPER_SAMPLES)]
    pub samples: usize,
    /// Seed of the sampler: the same seed gives the same roadmap, whatever the thread count.
    #[arg(long, default_value_t = BuildOptions::DEFAULT_SEED)]
    pub seed: u64,
    /// Neighbours: `all` (every pair, the paper), `k=N` (N nearest per node), `r=D` (within distance D).
    #[arg(long, default_value_t = Neighbours::default().to_string(), value_name = "RULE")]
    pub neighbours: String,
    /// Do not add intermediate configurations where a direct connection fails.
    #[arg(long)]
    pub no_intermediates: bool,
    #[command(flatten)]
    pub maneuver: ManeuverArgs,
    /// Where to write the roadmap (`rbrps-roadmap/3`: binary with a digest; `roadmap export` converts it).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub recording: RecordArgs,
}

impl BuildArgs {
    pub fn options(&self, model: &RobotModel) -> Result<BuildOptions, Failure> {
        let neighbours = self
            .neighbours
            .parse::<Neighbours>()
            .map_err(|e| Failure::input(anyhow!("--neighbours: {e}")))?;
        let opts = BuildOptions {
            samples: self.samples,
            seed: self.seed,
            neighbours,
            intermediates: !self.no_intermediates,
            maneuver: self.maneuver.options()?,
            ..BuildOptions::paper(model)
        };
        opts.check(model).map_err(|e| bad_option(e, "give --neighbours k=10 for a larger roadmap"))?;
        Ok(opts)
    }
}

/// A build or query setting out of its range (exit 2), named by its option; `larger` says how to get a
/// larger roadmap than every pair allows.
pub fn bad_option(e: OptionsError, larger: &str) -> Failure {
    let more = match e {
        OptionsError::TooManyForAllPairs { .. } => {
            format!("; {larger} (up to {MAX_TRIED} connections tried, e.g. 20000 samples with k=10)")
        }
        _ => String::new(),
    };
    Failure::input(anyhow!("--{}: {e}{more}", e.option().replace('_', "-")))
}

/// Builds with a progress bar on standard error.
pub fn build_with_progress(model: &RobotModel, opts: &BuildOptions) -> Result<Roadmap, Failure> {
    let bar = ProgressBar::new(0).with_style(
        ProgressStyle::with_template("{prefix} [{bar:40}] {pos}/{len} connections ({eta})")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_prefix("roadmap");
    let r = build(model, opts, &|done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })
    .map_err(Failure::task)?;
    bar.finish_and_clear();
    Ok(r)
}

/// Reads a roadmap file for `model` (`option`: the option that named it, for messages). Every refusal is
/// bad input, with the command that rebuilds the file where it can be rebuilt.
pub fn load(model: &RobotModel, option: &str, path: &Path) -> Result<Roadmap, Failure> {
    let shown = path.display();
    let bytes = read_bytes(path, FileKind::Roadmap).map_err(|e| {
        Failure::input(anyhow!(
            "{option} {shown}: cannot read the roadmap: {e}; give a file written by `rbrps roadmap build --out FILE`"
        ))
    })?;
    from_bytes(&bytes, &model.hash()).map_err(|e| {
        let rebuild = || rebuild_command(options_of(&bytes).as_ref(), path);
        let hint = match e {
            RoadmapFileError::Outdated { .. } | RoadmapFileError::Damaged(_) => rebuild(),
            RoadmapFileError::OtherModel { .. } => {
                "`rbrps roadmap build --urdf FILE --out ROADMAP` builds one for \
                 the robot in FILE, or give the --urdf it was built with"
                    .into()
            }
            _ => "give a file written by `rbrps roadmap build --out FILE`".into(),
        };
        Failure::input(anyhow!("{option} {shown}: {e}; {hint}"))
    })
}

/// How to rebuild a roadmap built with `opts` (or, where they cannot be read, a roadmap), to `path`.
fn rebuild_command(opts: Option<&BuildOptions>, path: &Path) -> String {
    match opts {
        Some(o) => format!("`{} --out {}` rebuilds it", o.command_line(), path.display()),
        None => format!(
            "`rbrps roadmap build --out {}` rebuilds it (with the --samples, --seed and --neighbours it was \
             built with)",
            path.display()
        ),
    }
}

/// `rbrps roadmap export`.
fn export(cli: &Cli, model: &RobotModel, args: &ExportArgs) -> CliResult {
    let mut outputs = Files::new()
        .input("--urdf", cli.urdf.as_deref())
        .input("FILE", Some(&args.file))
        .output("--out", args.out.as_deref())
        .check(cli.json)?;
    let roadmap = load(model, "FILE", &args.file)?;
    let text = rbrps::roadmap::export(model, &roadmap, args.format);
    match outputs.take("--out") {
        Some(out) => out.write("export", text.as_bytes()),
        None => super::output::stdout(&text),
    }
}

#[derive(Serialize)]
struct BuildJson {
    stats: Stats,
    nodes: usize,
    edges: usize,
    out: Option<String>,
    /// Where the recording was written (with `--record`).
    #[serde(skip_serializing_if = "Option::is_none")]
    recording: Option<String>,
}

/// Logs the roadmap and its samples (after the build: it never waits on the viewer).
fn record(
    model: &RobotModel,
    args: &RecordArgs,
    file: Option<Chosen>,
    scene: &UrdfScene,
    roadmap: &Roadmap,
) -> Result<Option<Finished>, Failure> {
    let Some(recorder) = args.open("rbrps roadmap", rbrps::viz::roadmap_blueprint(model), file)? else {
        return Ok(None);
    };
    rbrps::viz::log_built_roadmap(&recorder.rec, model, scene, roadmap).map_err(Failure::task)?;
    recorder.finish().map(Some)
}

pub fn run(cli: &Cli, model: &RobotModel, cmd: &RoadmapCmd) -> CliResult {
    let args = match cmd {
        RoadmapCmd::Build(args) => args,
        RoadmapCmd::Export(args) => return export(cli, model, args),
    };
    let opts = args.options(model)?;
    args.recording.check()?;
    let mut outputs = Files::new()
        .input("--urdf", cli.urdf.as_deref())
        .output("--out", args.out.as_deref())
        .output("--record", args.recording.record.as_deref())
        .check(cli.json)?;
    let scene = args.recording.scene(model)?;
    let started = std::time::Instant::now();
    let roadmap = build_with_progress(model, &opts)?;
    let elapsed = started.elapsed().as_secs_f64();
    // The recording first (to its temporary file): a failure there leaves no roadmap file either.
    let recording = match &scene {
        Some(scene) => record(model, &args.recording, outputs.take("--record"), scene, &roadmap)?,
        None => None,
    };
    if let Some(out) = outputs.take("--out") {
        out.write("roadmap", &to_bytes(&roadmap))?;
    }
    let recording = recording.map(Finished::commit).transpose()?.flatten();
    let json = BuildJson {
        stats: roadmap.stats,
        nodes: roadmap.node_count(),
        edges: roadmap.edge_count(),
        out: args.out.as_ref().map(|p| p.display().to_string()),
        recording: recording.map(|p| p.display().to_string()),
    };
    emit(cli.json, &json, || {
        let mut s = roadmap.stats.to_string();
        let _ = writeln!(s, "built in {elapsed:.2} s: {} nodes, {} connections", json.nodes, json.edges);
        if let Some(o) = &json.out {
            let _ = writeln!(s, "written to {o}");
        }
        if let Some(r) = &json.recording {
            let _ = writeln!(s, "recording written to {r}");
        }
        s
    })
}
