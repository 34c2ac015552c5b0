//! `rbrps fk --locked i,j --lengths d1,d2,d3,d4 --phi a,b [--near P]`: forward kinematics.

use super::output::{emit, list};
use super::{Cli, CliResult, Failure, parse_pose, parse_values};
use anyhow::anyhow;
use rbrps::kinematics::{Closure, LockedPair, NewtonOptions, Pose, assembly_modes, leg_states};
use rbrps::model::RobotModel;
use serde::Serialize;
use std::fmt::Write;

#[derive(Debug, clap::Args)]
pub struct FkArgs {
    /// The locked pair i,j (legs 1–4).
    #[arg(long, value_name = "I,J")]
    pub locked: String,
    /// The four leg lengths d1,d2,d3,d4 (metres).
    #[arg(long, value_name = "D1,D2,D3,D4")]
    pub lengths: String,
    /// phi of the two locked legs, in the order --locked names them: phi_i,phi_j (radians).
    #[arg(long, value_name = "A,B", allow_hyphen_values = true)]
    pub phi: String,
    /// Only the solution reached by Newton's method from this pose (the tracker), instead of every mode.
    #[arg(long, value_name = "P", allow_hyphen_values = true)]
    pub near: Option<String>,
}

#[derive(Serialize)]
struct SolutionJson {
    pose: [f64; 6],
    phi: [f64; 4],
}

#[derive(Serialize)]
struct FkJson {
    locked: [usize; 2],
    solutions: Vec<SolutionJson>,
    count: usize,
}

/// Parses `--locked`.
pub fn parse_pair(text: &str) -> Result<LockedPair, Failure> {
    text.parse::<LockedPair>().map_err(|e| Failure::input(anyhow!("--locked: {e}")))
}

pub fn run(cli: &Cli, model: &RobotModel, args: &FkArgs) -> CliResult {
    let pair = parse_pair(&args.locked)?;
    let lengths =
        parse_values::<4>("--lengths", &args.lengths, "d1,d2,d3,d4 in metres").map_err(Failure::input)?;
    if let Some(k) = lengths.iter().position(|d| *d <= 0.0) {
        return Err(Failure::input(anyhow!("--lengths: value {} must be a positive length", k + 1)));
    }
    let written = parse_values::<2>("--phi", &args.phi, "phi of the two locked legs in radians")
        .map_err(Failure::input)?;
    // The pair is stored with its lower leg first; the angles follow the legs as they were written.
    let reversed = args.locked.split(',').next().and_then(|a| a.trim().parse::<usize>().ok())
        != Some(pair.one_based()[0]);
    let phi = if reversed { [written[1], written[0]] } else { written };
    let closure = Closure { pair, phi, lengths };
    let poses: Vec<Pose> = match &args.near {
        Some(text) => {
            let seed = Pose::from_array(parse_pose("--near", text).map_err(Failure::input)?);
            closure.solve_near(model, &seed, &NewtonOptions::default()).map(|s| s.pose).into_iter().collect()
        }
        None => assembly_modes(model, &closure).into_iter().map(|m| m.pose).collect(),
    };
    let solutions: Vec<SolutionJson> = poses
        .iter()
        .map(|p| {
            let mut phi = leg_states(model, p).map(|l| l.phi);
            for (s, k) in pair.locked().into_iter().enumerate() {
                phi[k] = closure.phi[s];
            }
            SolutionJson { pose: p.to_array(), phi }
        })
        .collect();
    let json = FkJson { locked: pair.one_based(), count: solutions.len(), solutions };
    emit(cli.json, &json, || text(&json))
}

fn text(j: &FkJson) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "locked pair {},{}: {} solution(s)", j.locked[0], j.locked[1], j.count);
    for (n, sol) in j.solutions.iter().enumerate() {
        let _ = writeln!(s, "{:>3}: pose {}", n + 1, list(&sol.pose, 6));
    }
    s
}
