//! The via-pose solvers on 1,000 seeded random pose pairs from the paper's sampling box (a plain benchmark
//! binary, timed whole on one thread): the share of pairs with a valid maneuver, the candidate rate per core,
//! the statuses, and how often the default misses a pair where `--family` finds a valid order.
//! Run: `cargo bench --bench via_search` (`RBRPS_BENCH_PAIRS=N` for another count).

use rand::{SeedableRng, rngs::StdRng};
use rbrps::maneuver::{
    Configuration, Maneuver, ManeuverOptions, Status, ViaMethod, ViaSearch, best_via_pose,
};
use rbrps::model::RobotModel;
use rbrps::roadmap::SamplingBox;
use std::time::Instant;

/// CPU seconds of this thread: the candidate rate per core even while other work shares the CPUs.
fn thread_cpu_seconds() -> f64 {
    let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime only writes the struct it is given.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}

fn pairs(m: &RobotModel, n: usize) -> Vec<(Configuration, Configuration)> {
    let mut rng = StdRng::seed_from_u64(14);
    let region = SamplingBox::paper(m);
    let mut pose = || region.draw(&mut rng);
    (0..n).map(|_| (Configuration::at(m, &pose()), Configuration::at(m, &pose()))).collect()
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        println!("via_search: benchmark");
        return;
    }
    if std::env::args().any(|a| a == "--test") {
        return; // `cargo test --benches`: nothing to check here
    }
    let model = RobotModel::builtin();
    let n: usize = std::env::var("RBRPS_BENCH_PAIRS").ok().and_then(|v| v.parse().ok()).unwrap_or(1000);
    let ps = pairs(&model, n);
    let solvers = [
        ("default (within limits)", ViaMethod::Robust, ViaSearch::WithinLimits),
        ("first via pose only (before)", ViaMethod::Robust, ViaSearch::Local),
        ("--family", ViaMethod::Robust, ViaSearch::Family),
        ("--via paper", ViaMethod::Paper, ViaSearch::Local),
    ];
    let mut results: Vec<Vec<Maneuver>> = Vec::new();
    println!("{n} pose pairs, one thread");
    for (name, via, search) in solvers {
        let opts = ManeuverOptions { via, search, ..Default::default() };
        let (t, cpu) = (Instant::now(), thread_cpu_seconds());
        let ms: Vec<Maneuver> = ps.iter().map(|(a, b)| best_via_pose(&model, a, b, &opts)).collect();
        let (wall, cpu) = (t.elapsed().as_secs_f64(), thread_cpu_seconds() - cpu);
        let valid_pairs = ms.iter().filter(|m| m.best.is_some()).count();
        let valid_orders: usize =
            ms.iter().map(|m| m.candidates.iter().filter(|c| c.status() == Status::Valid).count()).sum();
        let counts = Status::ALL.map(|s| {
            let k: usize = ms.iter().map(|m| m.candidates.iter().filter(|c| c.status() == s).count()).sum();
            format!("{s} {k}")
        });
        let (points, paths): (usize, usize) = ms
            .iter()
            .flat_map(|m| m.candidates.iter())
            .fold((0, 0), |(a, b), c| (a + c.search.points, b + c.search.paths));
        let candidates = 6 * n;
        println!(
            "{name:<30} valid pairs {valid_pairs:>4}/{n} ({:.1}%), valid orders {valid_orders:>5}; {wall:.2} s \
             ({cpu:.2} CPU s): {:.0} candidates per wall s, {:.0} per CPU s; {:.2} family points and {:.2} \
             paths per candidate; {}",
            100.0 * valid_pairs as f64 / n as f64,
            candidates as f64 / wall,
            candidates as f64 / cpu,
            points as f64 / candidates as f64,
            paths as f64 / candidates as f64,
            counts.join(", ")
        );
        results.push(ms);
    }
    let family_pairs: Vec<usize> = (0..n).filter(|&k| results[2][k].best.is_some()).collect();
    let missed = family_pairs.iter().filter(|&&k| results[0][k].best.is_none()).count();
    let extra = (0..n).filter(|&k| results[0][k].best.is_some() && results[2][k].best.is_none()).count();
    println!(
        "default vs --family: misses {missed} of the {} pairs --family connects ({:.1}%); connects {extra} that \
         --family does not",
        family_pairs.len(),
        100.0 * missed as f64 / family_pairs.len().max(1) as f64
    );
}
