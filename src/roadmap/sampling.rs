//! Random configurations (Algorithm 2's RandomPose): poses in a box around home, seeded; a sample outside
//! the joint ranges, in collision, or near a singularity for some locked pair is redrawn and counted.

use crate::kinematics::{LockedPair, Pose, inverse_position, leg_states, line_matrix};
use crate::model::RobotModel;
use rand::{RngExt, rngs::StdRng};

/// The sampling region: `home ± half_width` in `[x, y, z, roll, pitch, yaw]`.
///
/// The paper's defaults are x, y ∈ ±0.04 m, roll, pitch, yaw ∈ ±0.05 rad and "z ∈ [0.115, 0.125]"; the paper's
/// home is 0.30 m above the base, so that z range cannot be in the same frame. rbrps reads it as its width,
/// a ±0.005 m band around the home height.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SamplingBox {
    /// The box's centre: x, y, z (metres), roll, pitch, yaw (radians).
    pub centre: [f64; 6],
    /// Half its width along each of the six coordinates, same units.
    pub half_width: [f64; 6],
}

impl SamplingBox {
    /// The paper's half-widths (see above): ±0.04 m in x, y, ±0.005 m in z, ±0.05 rad in each angle.
    pub const PAPER_HALF_WIDTH: [f64; 6] = [0.04, 0.04, 0.005, 0.05, 0.05, 0.05];

    /// The paper's box around the model's home pose.
    pub fn paper(model: &RobotModel) -> Self {
        Self { centre: model.home.to_array(), half_width: Self::PAPER_HALF_WIDTH }
    }

    /// A uniform sample of the box.
    pub fn draw(&self, rng: &mut StdRng) -> Pose {
        Pose::from_array(std::array::from_fn(|k| {
            let h = self.half_width[k];
            self.centre[k] + if h > 0.0 { rng.random_range(-h..=h) } else { 0.0 }
        }))
    }
}

/// The smallest inverse condition number of the line matrix over the six locked pairs at `pose`.
pub fn worst_margin(model: &RobotModel, pose: &Pose) -> f64 {
    let legs = leg_states(model, pose);
    LockedPair::ALL
        .iter()
        .map(|p| line_matrix(&legs, &pose.translation, *p, model.characteristic_length()).inverse_condition())
        .fold(f64::INFINITY, f64::min)
}

/// Whether a sample may be a roadmap node: in range, collision-free and at least `min_margin` from every
/// pair's singularities.
pub fn admissible(model: &RobotModel, pose: &Pose, min_margin: f64) -> bool {
    inverse_position(model, pose).within_limits() && worst_margin(model, pose) >= min_margin
}

/// Draws until a sample is admissible; returns it and how many were redrawn (`None` after `max_tries`).
pub fn draw_admissible(
    model: &RobotModel,
    region: &SamplingBox,
    min_margin: f64,
    rng: &mut StdRng,
    max_tries: usize,
) -> Option<(Pose, usize)> {
    (0..max_tries).find_map(|k| {
        let p = region.draw(rng);
        admissible(model, &p, min_margin).then_some((p, k))
    })
}
