//! Candidate-maneuver evaluations (via pose + ValidPath + cost for one order) on pose pairs drawn from the
//! paper's sampling region, with the paper's solver, the robust one with the limit search (default), its
//! first via pose alone (the default before the limit search) and the family search.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::{SeedableRng, rngs::StdRng};
use rbrps::maneuver::{Configuration, ManeuverOptions, Order, ViaMethod, ViaSearch, candidate};
use rbrps::model::RobotModel;
use rbrps::roadmap::SamplingBox;
use std::hint::black_box;

fn pairs(m: &RobotModel, n: usize) -> Vec<(Configuration, Configuration)> {
    let mut rng = StdRng::seed_from_u64(5);
    let region = SamplingBox::paper(m);
    let mut pose = || region.draw(&mut rng);
    (0..n).map(|_| (Configuration::at(m, &pose()), Configuration::at(m, &pose()))).collect()
}

fn bench(c: &mut Criterion) {
    let m = RobotModel::builtin();
    let ps = pairs(&m, 50);
    let mut g = c.benchmark_group("maneuver_candidate");
    g.throughput(Throughput::Elements(1));
    for (name, via, search) in [
        ("paper", ViaMethod::Paper, ViaSearch::Local),
        ("robust", ViaMethod::Robust, ViaSearch::WithinLimits),
        ("robust_first_point_only", ViaMethod::Robust, ViaSearch::Local),
        ("family", ViaMethod::Robust, ViaSearch::Family),
    ] {
        let opts = ManeuverOptions { via, search, ..Default::default() };
        if search == ViaSearch::Family {
            g.sample_size(10);
        }
        g.bench_function(name, |b| {
            let mut k = 0;
            b.iter(|| {
                k = (k + 1) % (ps.len() * 6);
                let (a, z) = &ps[k / 6];
                black_box(candidate(&m, Order::ALL[k % 6], a, z, &opts).status())
            })
        });
    }
    // The via-pose search alone, to see what a candidate spends on it.
    g.sample_size(100);
    g.bench_function("via_pose_robust_only", |b| {
        let mut k = 0;
        b.iter(|| {
            k = (k + 1) % (ps.len() * 6);
            let (a, z) = &ps[k / 6];
            let order = Order::ALL[k % 6];
            let t = rbrps::maneuver::ViaTarget::new(&order, &a.phi, &z.phi);
            black_box(rbrps::maneuver::via_pose(&m, &a.pose, &t, ViaMethod::Robust).is_some())
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
