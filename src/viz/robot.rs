//! The robot drawn from its model (base disc, platform disc and outline, anchors) and animated along a
//! played-back plan: the platform pose as a `Transform3D`, the legs as capsules coloured by brake state, the
//! start, goal and via poses, the platform's path, the time series and the maneuver log.

use super::series::log_series;
use super::trajectory::{Sample, Trajectory};
use super::{STEP, TIME, VizError, colors};
use crate::kinematics::{Pose, leg_states};
use crate::model::{LEGS, RobotModel};
use nalgebra::{UnitQuaternion, Vector3};
use rerun::{
    Capsules3D, Cylinders3D, FillMode, LineStrips3D, Points3D, Quaternion, RecordingStream, TextDocument,
    TextLog, TimeColumn, Transform3D, ViewCoordinates,
};

/// Thickness of the drawn base and platform discs (m).
const DISC: f32 = 0.006;

fn v3(v: &Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

fn quaternion(q: &UnitQuaternion<f64>) -> Quaternion {
    Quaternion::from_xyzw([q.i as f32, q.j as f32, q.k as f32, q.w as f32])
}

/// The robot's static parts, from `model` (so an edited URDF shows as edited).
pub fn log_robot(rec: &RecordingStream, model: &RobotModel) -> Result<(), VizError> {
    rec.log_static("/", &ViewCoordinates::RIGHT_HAND_Z_UP())?;
    let base_z = model.legs.iter().map(|l| l.base_anchor.z).fold(f64::INFINITY, f64::min) as f32;
    rec.log_static(
        "robot/base",
        &Cylinders3D::from_lengths_and_radii([DISC], [model.base_radius as f32])
            .with_centers([[0.0, 0.0, base_z - DISC / 2.0]])
            .with_colors([colors::BASE])
            .with_fill_mode(FillMode::Solid),
    )?;
    let labels = |p: &'static str| (1..=LEGS).map(move |k| format!("{p}{k}"));
    rec.log_static(
        "robot/base/anchors",
        &Points3D::new(model.legs.iter().map(|l| v3(&l.base_anchor)))
            .with_radii([0.006])
            .with_colors([colors::ANCHOR])
            .with_labels(labels("A")),
    )?;
    rec.log_static(
        "robot/platform/disc",
        &Cylinders3D::from_lengths_and_radii([DISC], [model.platform_radius as f32])
            .with_centers([[0.0, 0.0, -DISC / 2.0 - 0.002]])
            .with_colors([colors::PLATFORM])
            .with_fill_mode(FillMode::Solid),
    )?;
    let b: Vec<[f32; 3]> = model.legs.iter().map(|l| v3(&l.platform_anchor)).collect();
    rec.log_static(
        "robot/platform/anchors",
        &Points3D::new(b.clone()).with_radii([0.006]).with_colors([colors::ANCHOR]).with_labels(labels("b")),
    )?;
    let mut outline = b;
    outline.push(outline[0]);
    rec.log_static(
        "robot/platform/outline",
        &LineStrips3D::new([outline]).with_radii([0.002]).with_colors([colors::PLATFORM]),
    )?;
    rec.log_static("robot/legs", &Capsules3D::update_fields().with_fill_mode(FillMode::Solid))?;
    Ok(())
}

/// The robot standing at `pose` with every brake released, at step 0 (for recordings without a plan; a
/// static pose would shadow the animation).
pub fn log_pose(rec: &RecordingStream, model: &RobotModel, pose: &Pose) -> Result<(), VizError> {
    let sample = super::trajectory::at_rest(model, pose);
    log_states(rec, model, &[sample], [TimeColumn::new_sequence(STEP, [0])])
}

/// The robot at one sample, at the stream's current time (the live log of an execution).
pub(crate) fn log_sample(rec: &RecordingStream, model: &RobotModel, s: &Sample) -> Result<(), VizError> {
    log_states(rec, model, std::slice::from_ref(s), [TimeColumn::new_duration_secs(TIME, [s.time])])
}

/// Logs the played-back plan: animation, markers, series, text log.
pub fn log_plan(rec: &RecordingStream, model: &RobotModel, traj: &Trajectory) -> Result<(), VizError> {
    let times: Vec<f64> = traj.samples.iter().map(|s| s.time).collect();
    log_states(rec, model, &traj.samples, [TimeColumn::new_duration_secs(TIME, times.clone())])?;
    // The state at the end of every step, on both timelines (step 0 = the start).
    let mut at_steps = vec![traj.samples[0]];
    at_steps.extend(traj.events.iter().map(|e| e.state));
    let steps = TimeColumn::new_sequence(STEP, at_steps.iter().map(|s| s.step as i64));
    let step_times = TimeColumn::new_duration_secs(TIME, at_steps.iter().map(|s| s.time));
    log_states(rec, model, &at_steps, [steps, step_times])?;
    log_markers(rec, traj)?;
    if let Some(summary) = &traj.summary {
        rec.log_static("plan/summary", &TextDocument::from_markdown(summary_markdown(summary)))?;
    }
    log_text(rec, traj)?;
    log_series(rec, traj)?;
    Ok(())
}

/// The platform transform and the leg capsules at every sample, as columns.
fn log_states<const N: usize>(
    rec: &RecordingStream,
    model: &RobotModel,
    samples: &[Sample],
    indexes: [TimeColumn; N],
) -> Result<(), VizError> {
    let (translations, quaternions): (Vec<[f32; 3]>, Vec<Quaternion>) = samples
        .iter()
        .map(|s| {
            (v3(&s.pose.translation), quaternion(&UnitQuaternion::from_rotation_matrix(&s.pose.rotation)))
        })
        .unzip();
    rec.send_columns(
        "robot/platform",
        indexes.clone(),
        Transform3D::update_fields()
            .with_many_translation(translations)
            .with_many_quaternion(quaternions)
            .columns_of_unit_batches()?,
    )?;
    let mut capsules = CapsuleRows::default();
    for s in samples {
        capsules.push(model, s);
    }
    let rows = samples.len();
    rec.send_columns(
        "robot/legs",
        indexes,
        Capsules3D::from_lengths_and_radii(capsules.lengths, capsules.radii)
            .with_translations(capsules.translations)
            .with_quaternions(capsules.quaternions)
            .with_colors(capsules.colors)
            .with_labels(capsules.labels)
            .columns(std::iter::repeat_n(LEGS, rows))?,
    )?;
    Ok(())
}

/// The four capsules of every sample, flattened.
#[derive(Default)]
struct CapsuleRows {
    lengths: Vec<f32>,
    radii: Vec<f32>,
    translations: Vec<[f32; 3]>,
    quaternions: Vec<Quaternion>,
    colors: Vec<rerun::Color>,
    labels: Vec<String>,
}

impl CapsuleRows {
    fn push(&mut self, model: &RobotModel, s: &Sample) {
        let legs = leg_states(model, &s.pose);
        for (k, leg) in legs.iter().enumerate() {
            let rot = UnitQuaternion::rotation_between(&Vector3::z(), &leg.direction)
                .unwrap_or_else(UnitQuaternion::identity);
            let locked = s.locked.is_some_and(|p| p.is_locked(k));
            self.lengths.push(leg.length as f32);
            self.radii.push(model.legs[k].radius as f32);
            self.translations.push(v3(&model.legs[k].base_anchor));
            self.quaternions.push(quaternion(&rot));
            self.colors.push(if locked { colors::LOCKED } else { colors::RELEASED });
            self.labels.push(if locked { format!("leg{} locked", k + 1) } else { format!("leg{}", k + 1) });
        }
    }
}

/// Start, goal, via poses and the path of the platform centre (static).
fn log_markers(rec: &RecordingStream, traj: &Trajectory) -> Result<(), VizError> {
    let first = traj.samples.first().expect("a trajectory starts somewhere");
    let last = traj.samples.last().expect("a trajectory ends somewhere");
    rec.log_static(
        "plan/start",
        &Points3D::new([v3(&first.pose.translation)])
            .with_radii([0.004])
            .with_colors([colors::START])
            .with_labels(["start"]),
    )?;
    rec.log_static(
        "plan/goal",
        &Points3D::new([v3(&last.pose.translation)])
            .with_radii([0.004])
            .with_colors([colors::GOAL])
            .with_labels(["goal"]),
    )?;
    rec.log_static(
        "plan/via",
        &Points3D::new(traj.via.iter().map(|(_, p)| v3(&p.translation)))
            .with_radii([0.003])
            .with_colors([colors::VIA])
            .with_labels(
                traj.via.iter().enumerate().map(|(k, (step, _))| format!("via {} (step {step})", k + 1)),
            )
            .with_show_labels(false),
    )?;
    rec.log_static(
        "plan/path",
        &LineStrips3D::new([traj.samples.iter().map(|s| v3(&s.pose.translation)).collect::<Vec<_>>()])
            .with_radii([0.0008])
            .with_colors([colors::PATH]),
    )?;
    Ok(())
}

/// The maneuver sequence as a text log, one entry per step (and the start), on both timelines.
fn log_text(rec: &RecordingStream, traj: &Trajectory) -> Result<(), VizError> {
    let p = traj.samples[0].pose.to_array();
    let mut texts = vec![format!(
        "start at x,y,z = {:.4}, {:.4}, {:.4} m, roll,pitch,yaw = {:.4}, {:.4}, {:.4} rad; plan of {} steps, {:.1} s",
        p[0],
        p[1],
        p[2],
        p[3],
        p[4],
        p[5],
        traj.events.len(),
        traj.duration
    )];
    if let Some(m) = &traj.summary {
        texts[0].push_str(&format!(
            "; objective {}: {} maneuvers, {} pair switches, {:.2} s ({:.2} s switching), smallest margin {:.3}",
            m.objective, m.maneuvers, m.pair_switches, m.duration, m.switch_time, m.min_margin
        ));
    }
    let mut steps = vec![0i64];
    let mut times = vec![0.0];
    for e in &traj.events {
        texts.push(format!("step {}: {}", e.step, e.text));
        steps.push(e.step as i64);
        times.push(e.start);
    }
    rec.send_columns(
        "plan/log",
        [TimeColumn::new_sequence(STEP, steps), TimeColumn::new_duration_secs(TIME, times)],
        TextLog::update_fields().with_many_text(texts).columns_of_unit_batches()?,
    )?;
    Ok(())
}

/// The plan's summary (SPEC §4) as a small markdown table.
fn summary_markdown(m: &crate::plan::Summary) -> String {
    let floor = match (m.margin_floor, m.floor_met) {
        (Some(f), true) => format!("{f:.3} (kept)"),
        (Some(f), false) => {
            format!("{f:.3} (no plan kept the asked floor; this is the largest any plan keeps)")
        }
        (None, _) => "none".into(),
    };
    format!(
        "# Plan summary\n\n| | |\n| --- | --- |\n| objective | {} |\n| maneuvers | {} |\n| pair switches | {} |\n\
         | duration | {:.2} s |\n| — driving | {:.2} s |\n| — switching | {:.2} s |\n| smallest margin (inv_cond) | {:.3} |\n\
         | margin floor | {floor} |\n| paper cost (Σ 1/n) | {:.4} |\n",
        m.objective,
        m.maneuvers,
        m.pair_switches,
        m.duration,
        m.drive_time,
        m.switch_time,
        m.min_margin,
        m.paper_cost
    )
}
