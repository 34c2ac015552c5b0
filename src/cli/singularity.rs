//! `rbrps singularity --pose P --locked i,j`: the singularity measures of SPEC §2.

use super::fk::parse_pair;
use super::output::emit;
use super::{Cli, CliResult, Failure, parse_pose};
use rbrps::kinematics::{Pose, inverse_position, singularity};
use rbrps::model::RobotModel;
use serde::Serialize;
use std::fmt::Write;

#[derive(Debug, clap::Args)]
pub struct SingularityArgs {
    /// Platform pose x,y,z,roll,pitch,yaw; default: home.
    #[arg(long, value_name = "P", allow_hyphen_values = true)]
    pub pose: Option<String>,
    /// The locked pair i,j.
    #[arg(long, value_name = "I,J")]
    pub locked: String,
}

#[derive(Serialize)]
struct SingularityJson {
    pose: [f64; 6],
    locked: [usize; 2],
    /// Paper eq. (24); null where eq. (21) is undefined.
    k1: Option<f64>,
    k2: Option<f64>,
    /// Paper eq. (25); null where undefined or infinite.
    n: Option<f64>,
    rssr_singular: bool,
    line_det: f64,
    /// σ_min/σ_max of the normalised line matrix: the measure the planner uses.
    inv_cond: f64,
    /// Whether the pose is within every joint range (the measures are geometry either way).
    within_limits: bool,
    violations: Vec<String>,
}

pub fn run(cli: &Cli, model: &RobotModel, args: &SingularityArgs) -> CliResult {
    let pair = parse_pair(&args.locked)?;
    let pose = match &args.pose {
        Some(t) => Pose::from_array(parse_pose("--pose", t).map_err(Failure::input)?),
        None => model.home,
    };
    let s = singularity(model, &pose, pair);
    let violations: Vec<String> =
        inverse_position(model, &pose).violations.iter().map(|v| v.to_string()).collect();
    let json = SingularityJson {
        pose: pose.to_array(),
        locked: pair.one_based(),
        k1: s.k1,
        k2: s.k2,
        n: s.n.filter(|n| n.is_finite()),
        rssr_singular: s.rssr_singular,
        line_det: s.line_det,
        inv_cond: s.inv_cond,
        within_limits: violations.is_empty(),
        violations,
    };
    emit(cli.json, &json, || {
        let mut t = String::new();
        let opt = |v: Option<f64>| v.map_or("undefined".to_string(), |v| format!("{v:.6}"));
        let _ = writeln!(t, "locked pair {pair}");
        let _ = writeln!(t, "k1 {}  k2 {}  n {}", opt(json.k1), opt(json.k2), opt(s.n));
        if json.rssr_singular {
            let _ = writeln!(t, "u3, u2, h2 are coplanar: eq. (21) is undefined (RSSR-loop singularity)");
        }
        let _ = writeln!(
            t,
            "line-matrix determinant {:.6e} m^3, inverse condition number {:.6}",
            json.line_det, json.inv_cond
        );
        if let Some(v) = json.violations.first() {
            let _ = writeln!(
                t,
                "note: the robot cannot reach this pose ({v}); the measures describe its geometry"
            );
        }
        t
    })
}
