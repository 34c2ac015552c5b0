//! An independent step-by-step simulation of the robot for the tests: its own closure equations, a
//! finite-difference Jacobian, fixed small steps and its own limit checks. Nothing here calls the library's
//! tracker or checks, so a plan or maneuver it accepts was not only accepted by the code under test.

// Leg loops index several parallel arrays (tips, legs, lengths): indices read better than zips here.
#![allow(clippy::needless_range_loop)]

use nalgebra::{Matrix6, Rotation3, Vector3, Vector6};
use rbrps::kinematics::{LockedPair, Pose};
use rbrps::maneuver::{Candidate, Configuration};
use rbrps::model::RobotModel;

pub struct Limits<'a>(pub &'a RobotModel);

fn tips(m: &RobotModel, p: &Pose) -> [Vector3<f64>; 4] {
    std::array::from_fn(|k| p.translation + p.rotation * m.legs[k].platform_anchor)
}

fn residual(m: &RobotModel, p: &Pose, pair: LockedPair, phi: [f64; 2], lengths: &[f64; 4]) -> Vector6<f64> {
    let t = tips(m, p);
    let mut r = Vector6::zeros();
    for k in 0..4 {
        r[k] = (t[k] - m.legs[k].base_anchor).norm() - lengths[k];
    }
    for (s, k) in pair.locked().into_iter().enumerate() {
        let normal = Vector3::new(phi[s].sin(), -phi[s].cos(), 0.0);
        r[4 + s] = (t[k] - m.legs[k].base_anchor).dot(&normal);
    }
    r
}

fn moved(p: &Pose, x: &Vector6<f64>) -> Pose {
    Pose {
        translation: p.translation + Vector3::new(x[0], x[1], x[2]),
        rotation: Rotation3::new(Vector3::new(x[3], x[4], x[5])) * p.rotation,
    }
}

fn newton(m: &RobotModel, seed: &Pose, pair: LockedPair, phi: [f64; 2], lengths: &[f64; 4]) -> Option<Pose> {
    let mut p = *seed;
    for _ in 0..30 {
        let r = residual(m, &p, pair, phi, lengths);
        if r.amax() < 1e-12 {
            return Some(p);
        }
        let h = 1e-7;
        let mut j = Matrix6::zeros();
        for c in 0..6 {
            let mut e = Vector6::zeros();
            e[c] = h;
            let col = (residual(m, &moved(&p, &e), pair, phi, lengths)
                - residual(m, &moved(&p, &(-e)), pair, phi, lengths))
                / (2.0 * h);
            j.set_column(c, &col);
        }
        p = moved(&p, &j.lu().solve(&-r)?);
    }
    None
}

fn wrapped_in(x: f64, range: [f64; 2]) -> bool {
    (x - range[0]).rem_euclid(std::f64::consts::TAU) <= range[1] - range[0] + 1e-12
}

fn segment_distance(a0: Vector3<f64>, a1: Vector3<f64>, b0: Vector3<f64>, b1: Vector3<f64>) -> f64 {
    // Dense sampling is enough for a check of a few millimetres of clearance.
    let n = 40;
    let mut best = f64::INFINITY;
    for i in 0..=n {
        let p = a0 + (a1 - a0) * (i as f64 / n as f64);
        for j in 0..=n {
            let q = b0 + (b1 - b0) * (j as f64 / n as f64);
            best = best.min((p - q).norm());
        }
    }
    best
}

impl Limits<'_> {
    /// Panics with a description at the first joint out of range.
    pub fn check(&self, p: &Pose, pair: LockedPair, phi: [f64; 2]) {
        let m = self.0;
        let t = tips(m, p);
        let n = p.rotation * Vector3::z();
        for k in 0..4 {
            let leg = &m.legs[k];
            let g = t[k] - leg.base_anchor;
            let d = g.norm();
            let s = leg.stroke;
            assert!((s.min - 1e-9..=s.max + 1e-9).contains(&d), "leg{} stroke {d}", k + 1);
            let plane_phi = match pair.locked().iter().position(|&x| x == k) {
                Some(s) => phi[s],
                None => g.y.atan2(g.x),
            };
            assert!(wrapped_in(plane_phi, leg.phi_range), "leg{} phi {plane_phi}", k + 1);
            let e = Vector3::new(plane_phi.cos(), plane_phi.sin(), 0.0);
            let theta = g.z.atan2(g.dot(&e));
            assert!(
                theta >= leg.theta_range[0] - 1e-9 && theta <= leg.theta_range[1] + 1e-9,
                "leg{} theta",
                k + 1
            );
            let cone = (g / d).dot(&n).clamp(-1.0, 1.0).acos();
            assert!(cone <= leg.sphere_cone + 1e-9, "leg{} cone {cone}", k + 1);
        }
        for a in 0..4 {
            for b in a + 1..4 {
                let dist = segment_distance(m.legs[a].base_anchor, t[a], m.legs[b].base_anchor, t[b]);
                assert!(
                    dist > m.legs[a].radius + m.legs[b].radius - 1e-4,
                    "legs {} {} collide",
                    a + 1,
                    b + 1
                );
            }
        }
    }

    /// Drives linearly from `from` to `to` in `steps` equal steps with `pair` locked; returns the end.
    pub fn drive(
        &self,
        start: &Pose,
        pair: LockedPair,
        from: &[f64; 4],
        to: &[f64; 4],
        steps: usize,
    ) -> Pose {
        self.drive_visiting(start, pair, from, to, steps, |_| {})
    }

    /// [`Limits::drive`], calling `visit` on every pose of the motion (the start included).
    pub fn drive_visiting(
        &self,
        start: &Pose,
        pair: LockedPair,
        from: &[f64; 4],
        to: &[f64; 4],
        steps: usize,
        mut visit: impl FnMut(&Pose),
    ) -> Pose {
        let m = self.0;
        let legs_phi = |p: &Pose| {
            let t = tips(m, p);
            pair.locked().map(|k| {
                let g = t[k] - m.legs[k].base_anchor;
                g.y.atan2(g.x)
            })
        };
        let phi = legs_phi(start);
        let mut p = *start;
        self.check(&p, pair, phi);
        visit(&p);
        for s in 1..=steps {
            let f = s as f64 / steps as f64;
            let l: [f64; 4] = std::array::from_fn(|k| from[k] + f * (to[k] - from[k]));
            let next = newton(m, &p, pair, phi, &l).expect("the replay's Newton converges");
            assert!(next.distance(&p, 0.1) < 0.01, "a jump of {} in one replay step", next.distance(&p, 0.1));
            p = next;
            self.check(&p, pair, phi);
            visit(&p);
        }
        p
    }
}

/// Replays a plan file's JSON (read as plain JSON, not through the library's types) step by step.
pub fn replay_plan_json(m: &RobotModel, text: &str) {
    let v: serde_json::Value = serde_json::from_str(text).unwrap();
    assert_eq!(v["format"], "rbrps-plan/1");
    let arr = |x: &serde_json::Value| -> Vec<f64> {
        x.as_array().unwrap().iter().map(|y| y.as_f64().unwrap()).collect()
    };
    let start = arr(&v["start"]["pose"]);
    let goal = arr(&v["goal"]["pose"]);
    let mut pose = Pose::from_array(start.clone().try_into().unwrap());
    let mut lengths: [f64; 4] = arr(&v["start"]["lengths"]).try_into().unwrap();
    // Brakes are all locked when a plan starts: nothing may drive before a pair is chosen.
    let mut locked: Option<LockedPair> = None;
    let lim = Limits(m);
    for (k, step) in v["steps"].as_array().unwrap().iter().enumerate() {
        if let Some(lock) = step.get("lock") {
            let l = arr(lock);
            assert_eq!(l.len(), 2, "step {k}: a lock names two legs");
            let pair =
                LockedPair::new(l[0] as usize - 1, l[1] as usize - 1).expect("two different legs 1..4");
            locked = Some(pair);
        } else {
            let d = &step["drive"];
            let pair = locked.expect("a drive before any lock: fewer than two brakes would be locked");
            let to: [f64; 4] = arr(&d["lengths"]).try_into().unwrap();
            pose = lim.drive(&pose, pair, &lengths, &to, 250);
            let expected = Pose::from_array(arr(&d["pose"]).try_into().unwrap());
            assert!(
                pose.distance(&expected, 0.1) < 1e-6,
                "step {k}: ends {:e} from its pose",
                pose.distance(&expected, 0.1)
            );
            lengths = to;
        }
    }
    let g = Pose::from_array(goal.try_into().unwrap());
    assert!(pose.distance(&g, 0.1) < 1e-6, "the replay ends at goal.pose");
}

/// Replays a valid candidate maneuver: both motions, 300 steps each, end where they should (the via pose,
/// then the goal) with every step within the limits of `m`.
pub fn candidate(m: &RobotModel, c: &Candidate, start: &Configuration, goal: &Configuration) {
    let lim = Limits(m);
    let via = c.valid().expect("a valid candidate").via;
    let at_via = lim.drive(&start.pose, c.order.first, &start.lengths, &via.lengths, 300);
    assert!(at_via.distance(&via.pose, 0.1) < 1e-7, "{}: replay reaches the via pose", c.order);
    let at_goal = lim.drive(&at_via, c.order.second, &via.lengths, &goal.lengths, 300);
    assert!(at_goal.distance(&goal.pose, 0.1) < 1e-7, "{}: replay reaches the goal", c.order);
}
