//! Leg–leg collision: each leg is a capsule (parry's capsule geometry: a segment and a radius) from its base
//! anchor `A_i` to its tip `P_i` with the URDF leg radius. Two capsules touch when the distance between their
//! axes is at most the sum of their radii; the axis distance comes from parry's segment–segment query
//! directly (the capsule–capsule dispatch costs ~20× more, and this check runs at every tracking step).

use super::LegState;
use crate::model::{LEGS, RobotModel};
use parry3d_f64::math::{Pose as PPose, Vector as PVector};
use parry3d_f64::query::details::distance_segment_segment;
use parry3d_f64::shape::Segment;

#[inline]
fn axis(model: &RobotModel, legs: &[LegState; LEGS], k: usize) -> Segment {
    let (a, p) = (model.legs[k].base_anchor, legs[k].point);
    Segment::new(PVector::new(a.x, a.y, a.z), PVector::new(p.x, p.y, p.z))
}

/// Distance between the axes of legs `a` and `b`.
#[inline]
pub fn axis_distance(model: &RobotModel, legs: &[LegState; LEGS], a: usize, b: usize) -> f64 {
    distance_segment_segment(&PPose::IDENTITY, &axis(model, legs, a), &axis(model, legs, b))
}

/// Distance between the surfaces of the capsules of legs `a` and `b` (negative when they overlap).
#[inline]
pub fn leg_clearance(model: &RobotModel, legs: &[LegState; LEGS], a: usize, b: usize) -> f64 {
    axis_distance(model, legs, a, b) - model.legs[a].radius - model.legs[b].radius
}

/// A lower bound of the distance between the axes of legs `a` and `b`: the distance between the lines
/// through them (two segments are never closer than their lines). `None` where the lines are too close to
/// parallel for it to be computed to within 1e-12 m.
#[inline]
fn line_distance(model: &RobotModel, legs: &[LegState; LEGS], a: usize, b: usize) -> Option<f64> {
    let (ua, ub) = (legs[a].point - model.legs[a].base_anchor, legs[b].point - model.legs[b].base_anchor);
    let n = ua.cross(&ub);
    let sin_norm = n.norm();
    (sin_norm > 1e-3 * ua.norm() * ub.norm())
        .then(|| (model.legs[b].base_anchor - model.legs[a].base_anchor).dot(&n).abs() / sin_norm)
}

/// A lower bound of the distance between the axes of legs `a` and `b`: the largest gap between their
/// bounding boxes along a world axis.
#[inline]
fn box_gap(model: &RobotModel, legs: &[LegState; LEGS], a: usize, b: usize) -> f64 {
    let (a0, a1, b0, b1) =
        (model.legs[a].base_anchor, legs[a].point, model.legs[b].base_anchor, legs[b].point);
    (0..3)
        .map(|c| (a0[c].min(a1[c]) - b0[c].max(b1[c])).max(b0[c].min(b1[c]) - a0[c].max(a1[c])))
        .fold(f64::NEG_INFINITY, f64::max)
}

/// `Some(distance between the leg axes)` when the capsules of legs `a` and `b` touch.
#[inline]
pub fn legs_collide(model: &RobotModel, legs: &[LegState; LEGS], a: usize, b: usize) -> Option<f64> {
    let reach = model.legs[a].radius + model.legs[b].radius;
    // Boxes or lines further apart than the radii (with room for rounding): the segments are too, so the
    // exact query below would say the same. It runs at every tracking step, for six pairs.
    if box_gap(model, legs, a, b) > reach + 1e-9
        || line_distance(model, legs, a, b).is_some_and(|l| l > reach + 1e-9)
    {
        return None;
    }
    let d = axis_distance(model, legs, a, b);
    (d <= model.legs[a].radius + model.legs[b].radius).then_some(d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{Pose, leg_states};
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]

        /// The box gap and the line distance never exceed the axis distance, so the filtered check is the
        /// exact one: on wild poses and fat legs, where the capsules do touch.
        #[test]
        fn the_filters_change_nothing(offset in prop::array::uniform6(-1.0f64..1.0), radius in 0.005f64..0.12) {
            let mut model = RobotModel::builtin();
            model.legs.iter_mut().for_each(|l| l.radius = radius);
            let h = model.home.to_array();
            let scale = [0.15, 0.15, 0.1, 0.9, 0.9, 1.5];
            let pose = Pose::from_array(std::array::from_fn(|i| h[i] + scale[i] * offset[i]));
            let legs = leg_states(&model, &pose);
            for a in 0..LEGS {
                for b in a + 1..LEGS {
                    let d = axis_distance(&model, &legs, a, b);
                    prop_assert!(box_gap(&model, &legs, a, b) <= d + 1e-12);
                    prop_assert!(line_distance(&model, &legs, a, b).is_none_or(|l| l <= d + 1e-12));
                    prop_assert_eq!(legs_collide(&model, &legs, a, b), (d <= 2.0 * radius).then_some(d));
                }
            }
        }
    }
}
