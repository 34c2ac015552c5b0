//! The heights at which a point of the via family is within the joint limits, exactly.
//!
//! The via equations (the four phi equations) do not involve `z`, so every via pose can be raised or lowered
//! freely. Moving `z` moves every tip vertically and keeps its horizontal distance `h` to its anchor, so a leg's
//! swing angle `θ = atan2(g_z, h)` grows monotonically with `z`, and each limit of the leg is a set of `θ`:
//! - stroke `d = h / cos θ ∈ [d_min, d_max]`: `|θ| ∈ [acos(h/d_min), acos(h/d_max)]`;
//! - theta range `[θ_min, θ_max]`;
//! - spherical cone `c`: the leg direction `cos θ·e + sin θ·z` against the platform normal `n` is
//!   `ρ cos(θ − θ_n) ≥ cos c`, with `ρ cos θ_n = n·e`, `ρ sin θ_n = n_z`.
//!
//! Mapped through `z = h tan θ − c_n` and intersected over the four legs they give every height at which the
//! via pose is within stroke, theta and cone — a few intervals. Phi is no limit here: the equations fix every
//! leg's phi at its start or goal value, both in range. Collisions are not interval-shaped; the caller checks
//! them at the heights it picks.

use crate::kinematics::Pose;
use crate::model::{LEGS, Leg, RobotModel, Stroke};
use std::f64::consts::{FRAC_PI_2, TAU};

/// At most this many disjoint pieces are kept (more would need a pathological set of limits; dropping the
/// shortest ones only ever loses feasible heights, never adds infeasible ones).
const PIECES: usize = 6;

/// A set of disjoint closed intervals, sorted, without allocation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intervals {
    pieces: [(f64, f64); PIECES],
    len: usize,
}

impl Intervals {
    pub const EMPTY: Self = Self { pieces: [(0.0, 0.0); PIECES], len: 0 };

    pub fn single(lo: f64, hi: f64) -> Self {
        let mut s = Self::EMPTY;
        s.push(lo, hi);
        s
    }

    /// Appends `[lo, hi]`, which must lie above every piece so far; empty intervals are skipped.
    fn push(&mut self, lo: f64, hi: f64) {
        // Also skips NaN ends.
        if lo.partial_cmp(&hi).is_none_or(|o| o.is_gt()) {
            return;
        }
        if self.len == PIECES {
            // Replace the shortest piece if the new one is longer (conservative, see PIECES).
            let (k, w) = self
                .iter()
                .enumerate()
                .map(|(k, (a, b))| (k, b - a))
                .fold((0, f64::INFINITY), |m, x| if x.1 < m.1 { x } else { m });
            if hi - lo <= w {
                return;
            }
            self.pieces.copy_within(k + 1..PIECES, k);
            self.len -= 1;
        }
        self.pieces[self.len] = (lo, hi);
        self.len += 1;
    }

    #[cfg(test)]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn iter(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.pieces[..self.len].iter().copied()
    }

    /// The intersection with `other`.
    pub fn intersect(&self, other: &Self) -> Self {
        let mut out = Self::EMPTY;
        let (mut a, mut b) = (0, 0);
        while a < self.len && b < other.len {
            let (p, q) = (self.pieces[a], other.pieces[b]);
            out.push(p.0.max(q.0), p.1.min(q.1));
            if p.1 < q.1 { a += 1 } else { b += 1 }
        }
        out
    }

    /// The set mapped by an increasing function `f`.
    fn mapped(&self, f: impl Fn(f64) -> f64) -> Self {
        let mut out = Self::EMPTY;
        for (lo, hi) in self.iter() {
            out.push(f(lo), f(hi));
        }
        out
    }

    /// The point of the set closest to `x`, kept `margin` inside its piece where the piece is wide enough
    /// (else the piece's middle), with the piece's half-width left on the tighter side.
    pub fn nearest(&self, x: f64, margin: f64) -> Option<(f64, f64)> {
        self.iter()
            .map(|(lo, hi)| {
                let m = margin.min(0.5 * (hi - lo));
                let p = x.clamp(lo + m, hi - m);
                (p, (p - lo).min(hi - p))
            })
            .min_by(|a, b| (a.0 - x).abs().total_cmp(&(b.0 - x).abs()))
    }

    /// The widest piece's middle and half-width.
    pub fn widest(&self) -> Option<(f64, f64)> {
        self.iter().map(|(lo, hi)| (0.5 * (lo + hi), 0.5 * (hi - lo))).max_by(|a, b| a.1.total_cmp(&b.1))
    }
}

/// The swing angles a leg may take at the via pose: the sets of the module doc, intersected, within
/// `(−π/2, π/2)` (where `θ = atan2(g_z, h)` lives for `h > 0`).
fn leg_angles(leg: &Leg, h: f64, n_e: f64, n_z: f64) -> Intervals {
    let inside = FRAC_PI_2 - 1e-9;
    let range = Intervals::single(leg.theta_range[0].max(-inside), leg.theta_range[1].min(inside));
    let Stroke { min: d_min, max: d_max } = leg.stroke;
    if h > d_max {
        return Intervals::EMPTY;
    }
    let (a_lo, a_hi) = ((h / d_min).min(1.0).acos(), (h / d_max).acos());
    let mut stroke = Intervals::single(-a_hi, -a_lo);
    stroke.push(a_lo, a_hi);
    let rho = n_e.hypot(n_z);
    let k = leg.sphere_cone.cos() / rho;
    if k > 1.0 {
        return Intervals::EMPTY;
    }
    let delta = k.max(-1.0).acos();
    let centre = n_z.atan2(n_e);
    let mut cone = Intervals::EMPTY;
    for turn in [-TAU, 0.0, TAU] {
        cone.push((centre + turn - delta).max(-inside), (centre + turn + delta).min(inside));
    }
    range.intersect(&stroke).intersect(&cone)
}

/// The heights of one family point within the limits, and how far it is from having any.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeightSet {
    /// Every height `z` at which the point is within stroke, theta and cone of every leg.
    pub within: Intervals,
    /// 0 when some leg's heights overlap every other's hull; else by how much the legs' ranges of heights
    /// miss each other (metres), infinite when some leg has none at all. The search stops following the
    /// family where this keeps growing.
    pub gap: f64,
}

/// The heights of `pose` (its x, y and rotation kept) within the limits (module doc).
pub fn feasible_heights(model: &RobotModel, pose: &Pose) -> HeightSet {
    let normal = pose.normal();
    let mut within = Intervals::single(f64::NEG_INFINITY, f64::INFINITY);
    let (mut highest_low, mut lowest_high) = (f64::NEG_INFINITY, f64::INFINITY);
    for leg in &model.legs[..LEGS] {
        let arm = pose.rotation * leg.platform_anchor;
        let g = pose.translation + arm - leg.base_anchor;
        let h = g.xy().norm();
        if h.is_nan() || h <= 1e-12 {
            return HeightSet { within: Intervals::EMPTY, gap: f64::INFINITY };
        }
        let e = g.xy() / h;
        let angles = leg_angles(leg, h, normal.x * e.x + normal.y * e.y, normal.z);
        // g_z = z + offset, with offset independent of z.
        let offset = g.z - pose.translation.z;
        let leg_heights = angles.mapped(|t| h * t.tan() - offset);
        match (leg_heights.iter().next(), leg_heights.iter().last()) {
            (Some((lo, _)), Some((_, hi))) => {
                highest_low = highest_low.max(lo);
                lowest_high = lowest_high.min(hi);
            }
            _ => return HeightSet { within: Intervals::EMPTY, gap: f64::INFINITY },
        }
        within = within.intersect(&leg_heights);
    }
    HeightSet { within, gap: (highest_low - lowest_high).max(0.0) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::inverse_position;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]

        /// Inside the computed heights the inverse position analysis finds no stroke, theta or cone
        /// violation; outside them it finds one (sampled at random heights around home).
        #[test]
        fn heights_agree_with_the_inverse_position_analysis(
            x in -0.04f64..0.04, y in -0.04f64..0.04, roll in -0.7f64..0.7, pitch in -0.7f64..0.7,
            yaw in -0.1f64..0.1, z in 0.15f64..0.45,
        ) {
            let m = RobotModel::builtin();
            let pose = Pose::from_array([x, y, 0.3, roll, pitch, yaw]);
            let set = feasible_heights(&m, &pose).within;
            let mut at = pose;
            at.translation.z = z;
            let inside = set.iter().any(|(lo, hi)| (lo..=hi).contains(&z));
            let near_edge = set.iter().any(|(lo, hi)| (lo - z).abs() < 1e-9 || (hi - z).abs() < 1e-9);
            let limit = inverse_position(&m, &at)
                .violations
                .iter()
                .any(|v| matches!(v.kind(), "stroke" | "theta" | "sphere_cone" | "degenerate"));
            prop_assume!(!near_edge);
            prop_assert_eq!(inside, !limit, "z {} set {:?}", z, set);
        }
    }

    #[test]
    fn intersection_and_nearest() {
        let mut a = Intervals::single(0.0, 1.0);
        a.push(2.0, 3.0);
        let b = Intervals::single(0.5, 2.4);
        let c = a.intersect(&b);
        assert_eq!(c.iter().collect::<Vec<_>>(), vec![(0.5, 1.0), (2.0, 2.4)]);
        let close = |x: Option<(f64, f64)>, y: (f64, f64)| {
            let x = x.unwrap();
            assert!((x.0 - y.0).abs() < 1e-12 && (x.1 - y.1).abs() < 1e-12, "{x:?} vs {y:?}");
        };
        // 1.8 is nearest to the second piece's start, kept 0.1 inside it.
        close(c.nearest(1.8, 0.1), (2.1, 0.1));
        // A margin wider than the piece: its middle.
        close(c.nearest(0.0, 1.0), (0.75, 0.25));
        close(c.widest(), (0.75, 0.25));
        assert!(a.intersect(&Intervals::single(1.2, 1.8)).is_empty());
    }
}
