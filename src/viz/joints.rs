//! The URDF's joints moved by rbrps's kinematics. URDF cannot close loops, so a viewer alone cannot animate
//! this robot: at every state the inverse kinematics gives each leg's `phi`, `theta` and length at its tip
//! `P_i = t + R·b_i`, [`crate::model::LegJoints::positions`] turns them into the URDF joint positions of
//! `legN_lock`, `legN_swing`, `legN_slide`, and the platform's floating joint takes the pose itself; the tips
//! then meet the platform anchors in every frame.
//!
//! Logged per joint on `transforms/<joint>` (as Rerun's `animated_urdf` example does, beside the importer's
//! static `/tf_static`): a `Transform3D` with `parent_frame` / `child_frame` (the joint's links; Rerun stores
//! it in f32) and `Scalars` with the joint position in f64 (the floating joint: x, y, z, roll, pitch, yaw), so
//! the closure can be checked from the recording to f64 precision.

use super::urdf::{UrdfScene, joint_transform, quaternion, v3};
use super::{STEP, TIME, VizError};
use crate::kinematics::leg_state;
use crate::model::{LEGS, RobotModel};
use crate::plan::playback::Sample;
use nalgebra::UnitQuaternion;
use rerun::{RecordingStream, Scalars, TimeColumn, Transform3D};

/// The entity of joint `name`'s animation.
pub fn joint_entity(name: &str) -> String {
    format!("transforms/{name}")
}

/// The timelines of a batch of rows: `time` always, `step` for the states at the end of plan steps.
pub(crate) struct Index {
    pub time: Vec<f64>,
    pub step: Option<Vec<i64>>,
}

impl Index {
    pub fn columns(&self) -> Vec<TimeColumn> {
        let mut c = vec![TimeColumn::new_duration_secs(TIME, self.time.iter().copied())];
        if let Some(steps) = &self.step {
            c.push(TimeColumn::new_sequence(STEP, steps.iter().copied()));
        }
        c
    }
}

/// The URDF positions `(q_lock, q_swing, q_slide)` of every leg at `s`: the inverse kinematics at the
/// sample's pose, each leg in its plane `phi` (a locked leg keeps the `phi` it was locked at).
pub fn leg_positions(model: &RobotModel, s: &Sample) -> [[f64; 3]; LEGS] {
    std::array::from_fn(|k| {
        let leg = &model.legs[k];
        let st = leg_state(leg, s.pose.transform(&leg.platform_anchor), Some(s.phi[k]));
        leg.joints.positions(st.phi, st.theta, st.length)
    })
}

/// One moving joint over a batch of samples.
struct Motion<'a> {
    entity: String,
    parent: &'a str,
    child: &'a str,
    translations: Vec<[f32; 3]>,
    rotations: Vec<rerun::Quaternion>,
    /// `width` positions per sample.
    values: Vec<f64>,
    width: usize,
}

impl<'a> Motion<'a> {
    fn new(
        joint: &'a urdf_rs::Joint,
        moved: impl Iterator<Item = (nalgebra::Vector3<f64>, UnitQuaternion<f64>)>,
        values: Vec<f64>,
        width: usize,
    ) -> Self {
        let (translations, rotations) = moved.map(|(t, q)| (v3(&t), quaternion(&q))).unzip();
        Self {
            entity: joint_entity(&joint.name),
            parent: &joint.parent.link,
            child: &joint.child.link,
            translations,
            rotations,
            values,
            width,
        }
    }

    fn transforms(&self) -> Transform3D {
        let rows = self.translations.len();
        Transform3D::update_fields()
            .with_many_translation(self.translations.iter().copied())
            .with_many_quaternion(self.rotations.iter().copied())
            .with_many_parent_frame(std::iter::repeat_n(self.parent, rows))
            .with_many_child_frame(std::iter::repeat_n(self.child, rows))
    }
}

/// Every moving joint of `scene` at every sample: the legs' from the inverse kinematics, the platform's
/// floating joint from the pose.
fn motions<'a>(
    model: &RobotModel,
    scene: &'a UrdfScene,
    samples: &[Sample],
) -> Result<Vec<Motion<'a>>, VizError> {
    let positions: Vec<[[f64; 3]; LEGS]> = samples.iter().map(|s| leg_positions(model, s)).collect();
    let mut out = Vec::with_capacity(3 * LEGS + 1);
    for (k, leg) in model.legs.iter().enumerate() {
        for (d, name) in [&leg.joints.lock, &leg.joints.swing, &leg.joints.slide].into_iter().enumerate() {
            let joint = scene.joint(name)?;
            let q: Vec<f64> = positions.iter().map(|p| p[k][d]).collect();
            let moved = q.iter().map(|q| joint_transform(joint, *q));
            out.push(Motion::new(joint, moved, q.clone(), 1));
        }
    }
    let joint = scene.joint(&model.platform_joint)?;
    let moved =
        samples.iter().map(|s| (s.pose.translation, UnitQuaternion::from_rotation_matrix(&s.pose.rotation)));
    let values = samples.iter().flat_map(|s| s.pose.to_array()).collect();
    out.push(Motion::new(joint, moved, values, 6));
    Ok(out)
}

/// Logs the moving joints at every sample in `samples` as columns on the timelines of `index` (a whole
/// trajectory: one chunk per joint).
pub(crate) fn log_joints(
    rec: &RecordingStream,
    model: &RobotModel,
    scene: &UrdfScene,
    samples: &[Sample],
    index: &Index,
) -> Result<(), VizError> {
    for m in motions(model, scene, samples)? {
        let rows = m.translations.len();
        let mut columns: Vec<_> = m.transforms().columns_of_unit_batches()?.collect();
        columns.extend(Scalars::new(m.values.iter().copied()).columns(std::iter::repeat_n(m.width, rows))?);
        rec.send_columns(m.entity.as_str(), index.columns(), columns)?;
    }
    Ok(())
}

/// Logs the moving joints at `s` as rows at the stream's current time (the live log: the SDK's batcher
/// gathers the rows of a few frames into one chunk per joint, where one `send_columns` per frame would
/// write a chunk, and its overhead, per joint and frame).
pub(crate) fn log_joints_now(
    rec: &RecordingStream,
    model: &RobotModel,
    scene: &UrdfScene,
    s: &Sample,
) -> Result<(), VizError> {
    for m in motions(model, scene, std::slice::from_ref(s))? {
        rec.log(m.entity.as_str(), &[&m.transforms() as &dyn rerun::AsComponents, &Scalars::new(m.values)])?;
    }
    Ok(())
}
