//! Command line (SPEC §3). Parses arguments, loads the model, calls the library, prints text or exactly one
//! JSON object on standard output. Exit status: 0 success (also when standard output was closed by its
//! reader), 1 the task failed, 2 bad input — always with a one-line message on standard error.

mod args;
mod check;
mod controller;
mod execute;
mod files;
mod fk;
mod forces;
mod ik;
mod link;
mod load;
mod maestro;
mod maneuver;
mod model;
mod output;
mod plan;
mod record;
mod rig;
mod roadmap;
mod singularity;
mod singularity_map;
mod watch;

use clap::{Parser, Subcommand};
use rbrps::model::{ModelErrorKind, RobotModel};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

pub use args::{parse_pose, parse_values};

/// Motion planning and control for the 4-RbRPS reconfigurable parallel robot.
#[derive(Debug, Parser)]
#[command(name = "rbrps", version, about, propagate_version = true)]
pub struct Cli {
    /// Robot description (URDF with the <rbrps> element); default: the built-in urdf/4rbrps.urdf.
    #[arg(long, global = true, value_name = "FILE")]
    pub urdf: Option<PathBuf>,
    /// Print exactly one JSON object on standard output (logs go to standard error).
    #[arg(long, global = true)]
    pub json: bool,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Show the robot model: anchors, axes, stroke, joint ranges, home pose.
    Model,
    /// Check an edited URDF: loop closure, singularity margins and assembly modes at home, share of usable
    /// samples, warnings; with --watch, again at every save, live in Rerun.
    Check(check::CheckArgs),
    /// Inverse kinematics: leg lengths, phi, theta and tip points for a platform pose.
    Ik(ik::IkArgs),
    /// Forward kinematics: the platform poses for four lengths with a locked pair (every assembly mode).
    Fk(fk::FkArgs),
    /// Singularity measures at a pose: the paper's k1, k2, n and the line matrix.
    Singularity(singularity::SingularityArgs),
    /// What the actuators and the locked brakes carry at a pose under a load, against their ratings.
    Forces(forces::ForcesArgs),
    /// The six candidate maneuvers between two poses (Algorithm 1) and the best one.
    Maneuver(maneuver::ManeuverCmd),
    /// Roadmaps (paper §IV): build one and print Table II.
    #[command(subcommand)]
    Roadmap(roadmap::RoadmapCmd),
    /// Plan a motion between two poses through a roadmap and write plan.json.
    Plan(plan::PlanArgs),
    /// Heatmaps of the singularity margin over an x-y grid, per locked pair, as a Rerun recording.
    SingularityMap(singularity_map::SingularityMapArgs),
    /// The rig controller process: safety state machine, simulated rig or Maestro servo card, iceoryx2 link.
    Controller(controller::ControllerArgs),
    /// Execute a plan file on a running controller, with a progress bar and an optional live Rerun log.
    Execute(execute::ExecuteArgs),
    /// The operator's console for a running controller: status, stop, reset (from any terminal).
    #[command(subcommand)]
    Rig(rig::RigCmd),
}

/// A command that did not succeed: exit status 1 (the task failed) or 2 (bad input).
#[derive(Debug)]
pub struct Failure {
    pub code: u8,
    pub error: anyhow::Error,
}

impl Failure {
    pub fn input(error: impl Into<anyhow::Error>) -> Self {
        Self { code: 2, error: error.into() }
    }
    pub fn task(error: impl Into<anyhow::Error>) -> Self {
        Self { code: 1, error: error.into() }
    }
    /// Standard output was closed by its reader (`rbrps model | head -c 10`): stop quietly with exit 0, as
    /// Unix tools do.
    pub fn quiet() -> Self {
        Self { code: 0, error: anyhow::anyhow!("standard output was closed") }
    }
}

pub type CliResult = Result<(), Failure>;

/// Parses the command line and runs it.
pub fn main() -> ExitCode {
    let argv: Vec<std::ffi::OsString> = std::env::args_os().collect();
    let result = match Cli::try_parse_from(&argv) {
        Ok(cli) => run(&cli).or_else(|f| json_for_failure(&cli, f)),
        // `--help` and `--version` are answers: printed like any other (a closed pipe is quiet).
        Err(e) if !e.use_stderr() => output::stdout(&e.render().to_string()),
        Err(e) => {
            let command = <Cli as clap::CommandFactory>::command();
            Err(Failure::input(anyhow::anyhow!("{}", args::clap_one_line(&e, command, &argv))))
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) if f.code == 0 => ExitCode::SUCCESS,
        Err(f) => {
            let msg = format!("{:#}", f.error).replace('\n', " ");
            output::note(format_args!("error: {msg}"));
            ExitCode::from(f.code)
        }
    }
}

/// A failed task prints exactly one JSON object with `--json` (SPEC §3): the command's own where it has one
/// (a plan that was not found, a run that stopped), else `{"error": MESSAGE}`.
fn json_for_failure(cli: &Cli, f: Failure) -> CliResult {
    if f.code == 1 && cli.json && !output::printed() {
        let error = format!("{:#}", f.error).replace('\n', " ");
        output::stdout(&format!("{}\n", serde_json::json!({ "error": error })))?;
    }
    Err(f)
}

fn run(cli: &Cli) -> CliResult {
    // `check` names its own file; every other command uses `--urdf` or the built-in robot.
    let model = || load_model(cli.urdf.as_deref());
    match &cli.command {
        Command::Check(args) if args.watch || args.recording.wanted() => watch::run(cli, args),
        Command::Check(args) => check::run(cli, args),
        Command::Model => model::run(cli, &model()?),
        Command::Ik(args) => ik::run(cli, &model()?, args),
        Command::Fk(args) => fk::run(cli, &model()?, args),
        Command::Singularity(args) => singularity::run(cli, &model()?, args),
        Command::Forces(args) => forces::run(cli, &model()?, args),
        Command::Maneuver(args) => maneuver::run(cli, &model()?, args),
        Command::Roadmap(cmd) => roadmap::run(cli, &model()?, cmd),
        Command::Plan(args) => plan::run(cli, &model()?, args),
        Command::SingularityMap(args) => singularity_map::run(cli, &model()?, args),
        Command::Controller(args) => controller::run(cli, &model()?, args),
        Command::Execute(args) => execute::run(cli, &model()?, args),
        Command::Rig(cmd) => rig::run(cli, cmd),
    }
}

/// The model in the URDF file `path` (`--urdf`), or the built-in one. A model that cannot be used is bad
/// input; the message says what is wrong (the library's) and what to do (here).
pub fn load_model(path: Option<&Path>) -> Result<RobotModel, Failure> {
    RobotModel::from_urdf_file_or_builtin(path).map_err(|e| {
        let hint = match e.kind {
            ModelErrorKind::Io(_) => {
                "give the path of a URDF file (start from a copy of urdf/4rbrps.urdf), or leave --urdf out \
                 for the built-in robot"
            }
            ModelErrorKind::LoopNotClosed(_) => {
                "change the stroke or joint limits of the legs named, their anchors, or the home pose (the \
                 origin of the platform's floating joint) until `rbrps check FILE` accepts the file"
            }
            _ => "the README's 'URDF conventions' lists what rbrps reads from the file",
        };
        Failure::input(anyhow::anyhow!("{e}; {hint}"))
    })
}
