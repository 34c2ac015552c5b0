//! Stress run of the all-modes sweep, too slow for CI: random poses far from the workspace (platform below or
//! at the base, tilted by up to 0.8 rad) or in the sampling region, every locked pair. For each pose it checks
//! that the true pose is among the modes, that no mode is reported twice, and compares the modes with a
//! sweep on a grid `refine` times finer (a mode only one of the two finds is printed, with the pose to
//! reproduce it).
//!
//! `cargo run --release --example fk_stress -- [poses per pair] [seed] [far|region|far-singular] [refine]
//! [samples] [multistart]` (`samples`: per loop of the sweep under test, default [`DEFAULT_SAMPLES`];
//! `multistart`: that many random Newton starts per pose as an independent check, default none;
//! `far-singular`: far poses without the singularity filter).

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use rand::{RngExt, SeedableRng, rngs::StdRng};
use rayon::prelude::*;
use rbrps::kinematics::{
    Closure, DEFAULT_SAMPLES, LockedPair, NewtonOptions, Pose, assembly_modes_with, closure_at,
    inverse_position, singularity,
};
use rbrps::model::RobotModel;
use rbrps::roadmap::SamplingBox;

/// Far from the workspace: the box of the far-beyond property test (platform below or at the base, tilted by up
/// to 0.8 rad).
const FAR: SamplingBox = SamplingBox { centre: [0.0; 6], half_width: [0.15, 0.15, 0.4, 0.8, 0.8, 1.5] };

/// The filters of the far-beyond property test: a leg plane exists, not next to a singularity.
fn admissible(m: &RobotModel, p: &Pose, pair: LockedPair, filter_singular: bool) -> bool {
    inverse_position(m, p).legs.iter().zip(&m.legs).all(|(s, l)| (s.point - l.base_anchor).xy().norm() > 1e-3)
        && (!filter_singular || singularity(m, p, pair).inv_cond > 1e-3)
}

/// Newton from `starts` random poses: the distinct converged poses.
fn multistart(m: &RobotModel, closure: &Closure, starts: usize, seed: u64) -> Vec<Pose> {
    let mut rng = StdRng::seed_from_u64(seed);
    let opts = NewtonOptions { tolerance: 1e-12, max_iterations: 60, max_step: 0.05 };
    let mut found: Vec<Pose> = Vec::new();
    for _ in 0..starts {
        let q = UnitQuaternion::from_quaternion(Quaternion::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        ));
        let t = Vector3::new(
            rng.random_range(-0.4..0.4),
            rng.random_range(-0.4..0.4),
            rng.random_range(-0.5..0.5),
        );
        let seed = Pose { translation: t, rotation: q.to_rotation_matrix() };
        if let Ok(s) = closure.solve_near(m, &seed, &opts)
            && found.iter().all(|f| f.distance(&s.pose, m.characteristic_length()) > 1e-7)
        {
            found.push(s.pose);
        }
    }
    found
}

#[derive(Default)]
struct Tally {
    cases: usize,
    modes: usize,
    true_missed: usize,
    twice: usize,
    missed_vs_fine: usize,
    extra_vs_fine: usize,
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(8000);
    let seed: u64 = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(1);
    let far = args.get(3).is_none_or(|a| a != "region");
    let filter_singular = args.get(3).is_none_or(|a| a != "far-singular");
    let refine: usize = args.get(4).and_then(|a| a.parse().ok()).unwrap_or(8);
    let samples: usize = args.get(5).and_then(|a| a.parse().ok()).unwrap_or(DEFAULT_SAMPLES);
    let starts: usize = args.get(6).and_then(|a| a.parse().ok()).unwrap_or(0);
    let m = RobotModel::builtin();
    let region = SamplingBox::paper(&m);
    let length = m.characteristic_length();
    let mut total = Tally::default();
    for (k, pair) in LockedPair::ALL.into_iter().enumerate() {
        let mut rng = StdRng::seed_from_u64(seed * 1000 + k as u64);
        let mut poses = Vec::with_capacity(n);
        while poses.len() < n {
            let p = if far { FAR.draw(&mut rng) } else { region.draw(&mut rng) };
            if admissible(&m, &p, pair, filter_singular) {
                poses.push(p);
            }
        }
        let results: Vec<(usize, bool, bool, usize, usize)> = poses
            .par_iter()
            .map(|p| {
                let closure = closure_at(&m, p, pair);
                let modes = assembly_modes_with(&m, &closure, samples);
                let close = |a: &Pose, b: &Pose| a.distance(b, length) < 1e-7;
                let found = modes.iter().any(|x| close(&x.pose, p));
                let twice = modes.iter().enumerate().any(|(a, x)| modes[..a].iter().any(|y| close(&x.pose, &y.pose)));
                let (mut missed, mut extra) = (0, 0);
                if refine > 1 {
                    let fine = assembly_modes_with(&m, &closure, samples * refine);
                    for f in fine.iter().filter(|f| !modes.iter().any(|x| close(&x.pose, &f.pose))) {
                        missed += 1;
                        let nearest = fine
                            .iter()
                            .map(|g| g.pose.distance(&f.pose, length))
                            .filter(|&d| d > 1e-7)
                            .fold(f64::INFINITY, f64::min);
                        println!(
                            "  missed mode {:?}: inv_cond {:.2e}, nearest other mode {nearest:.2e}",
                            f.pose.to_array(),
                            singularity(&m, &f.pose, pair).inv_cond
                        );
                    }
                    extra = modes.iter().filter(|x| !fine.iter().any(|f| close(&x.pose, &f.pose))).count();
                }
                if starts > 0 {
                    for b in multistart(&m, &closure, starts, p.translation.x.to_bits()) {
                        if !modes.iter().any(|x| close(&x.pose, &b)) {
                            missed += 1;
                            println!("  multistart found {:?}", b.to_array());
                        }
                    }
                }
                if !found || twice || missed > 0 || extra > 0 {
                    println!(
                        "pair {pair}: true pose found {found}, twice {twice}, missed vs fine {missed}, extra vs fine \
                         {extra}, {} modes: {:?}",
                        modes.len(),
                        p.to_array()
                    );
                }
                (modes.len(), found, twice, missed, extra)
            })
            .collect();
        let mut t = Tally::default();
        for (count, found, twice, missed, extra) in results {
            t.cases += 1;
            t.modes += count;
            t.true_missed += usize::from(!found);
            t.twice += usize::from(twice);
            t.missed_vs_fine += missed;
            t.extra_vs_fine += extra;
        }
        println!(
            "pair {pair}: {} poses, {} modes, true pose missed {}, reported twice {}, modes missed vs {}x grid or \
             multistart {}, extra {}",
            t.cases, t.modes, t.true_missed, t.twice, refine, t.missed_vs_fine, t.extra_vs_fine
        );
        total.cases += t.cases;
        total.modes += t.modes;
        total.true_missed += t.true_missed;
        total.twice += t.twice;
        total.missed_vs_fine += t.missed_vs_fine;
        total.extra_vs_fine += t.extra_vs_fine;
    }
    println!(
        "all: {} poses, {} modes, true pose missed {}, reported twice {}, modes missed vs fine grid {}, extra {}",
        total.cases, total.modes, total.true_missed, total.twice, total.missed_vs_fine, total.extra_vs_fine
    );
}
