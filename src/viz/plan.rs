//! A played-back plan in a recording: the robot animated along it, the start, goal and via poses, the
//! platform's path, the maneuver log and the time series.
//!
//! Entity paths: `plan/{start,goal,via,path}` (static), `plan/log` (`TextLog`, one entry per step and the
//! start, on both timelines), and those of [`super::robot`], [`super::series`] and [`super::forces`].

use super::forces::log_plan_forces;
use super::robot::{log_states, step_index, time_index};
use super::series::log_series;
use super::urdf::{UrdfScene, v3};
use super::{STEP, TIME, VizError, colors};
use crate::check::map::{GridSpec, singularity_maps};
use crate::kinematics::LockedPair;
use crate::model::RobotModel;
use crate::plan::Plan;
use crate::plan::playback::{Playback, play_back};
use crate::roadmap::{Roadmap, Route};
use rerun::{LineStrips3D, Points3D, RecordingStream, TextDocument, TextLog, TimeColumn};

// Sizes in UI points (negative radii), not metres: the markers read the same in the robot's view (half a
// metre across) and in the roadmap's close-up (a few centimetres).
/// Start and goal markers.
const MARKER: f32 = -6.0;
/// Via poses.
const VIA: f32 = -4.0;
/// The platform's path.
const PATH: f32 = -1.0;

/// A plan's whole recording, as `rbrps plan --record` writes it: the robot, the roadmap with the route, the
/// plan played back, and the singularity landscape of every pair at the start's height and orientation.
pub fn log_planning(
    rec: &RecordingStream,
    model: &RobotModel,
    scene: &UrdfScene,
    (roadmap, route): (&Roadmap, &Route),
    plan: &Plan,
) -> Result<(), VizError> {
    let trajectory = play_back(model, plan)?;
    super::log_robot(rec, model, scene)?;
    super::log_roadmap(rec, model, roadmap, Some(route))?;
    log_plan(rec, model, scene, &trajectory)?;
    let s = plan.start.pose.to_array();
    let spec = GridSpec::around_home(model, 0.1, s[2], [s[3], s[4], s[5]], 61);
    let maps = singularity_maps(model, &spec, &LockedPair::ALL);
    super::log_singularity_maps(rec, model, &[(spec, maps)])
}

/// A roadmap's recording, as `rbrps roadmap build --record` writes it: the robot at home and the roadmap.
pub fn log_built_roadmap(
    rec: &RecordingStream,
    model: &RobotModel,
    scene: &UrdfScene,
    roadmap: &Roadmap,
) -> Result<(), VizError> {
    super::log_robot(rec, model, scene)?;
    super::log_pose(rec, model, scene, &model.home)?;
    super::log_roadmap(rec, model, roadmap, None)
}

/// Logs the played-back plan: animation, markers, series, text log.
pub fn log_plan(
    rec: &RecordingStream,
    model: &RobotModel,
    scene: &UrdfScene,
    traj: &Playback,
) -> Result<(), VizError> {
    log_states(rec, model, scene, &traj.samples, &time_index(&traj.samples))?;
    // The state at the end of every step, on both timelines (step 0 = the start).
    let mut at_steps = vec![traj.samples[0]];
    at_steps.extend(traj.events.iter().map(|e| e.state));
    log_states(rec, model, scene, &at_steps, &step_index(&at_steps))?;
    log_markers(rec, traj)?;
    if let Some(summary) = &traj.summary {
        let markdown = summary_markdown(summary, traj.duration);
        rec.log_static("plan/summary", &TextDocument::from_markdown(markdown))?;
    }
    log_text(rec, traj)?;
    log_series(rec, traj)?;
    log_plan_forces(rec, model, traj)?;
    Ok(())
}

/// Start, goal, via poses and the path of the platform centre (static).
fn log_markers(rec: &RecordingStream, traj: &Playback) -> Result<(), VizError> {
    let first = traj.samples.first().expect("a trajectory starts somewhere");
    let last = traj.samples.last().expect("a trajectory ends somewhere");
    rec.log_static(
        "plan/start",
        &Points3D::new([v3(&first.pose.translation)])
            .with_radii([MARKER])
            .with_colors([colors::START])
            .with_labels(["start"]),
    )?;
    rec.log_static(
        "plan/goal",
        &Points3D::new([v3(&last.pose.translation)])
            .with_radii([MARKER])
            .with_colors([colors::GOAL])
            .with_labels(["goal"]),
    )?;
    rec.log_static(
        "plan/via",
        &Points3D::new(traj.via.iter().map(|(_, p)| v3(&p.translation)))
            .with_radii([VIA])
            .with_colors([colors::VIA])
            .with_labels(
                traj.via.iter().enumerate().map(|(k, (step, _))| format!("via {} (step {step})", k + 1)),
            )
            .with_show_labels(false),
    )?;
    rec.log_static(
        "plan/path",
        &LineStrips3D::new([traj.samples.iter().map(|s| v3(&s.pose.translation)).collect::<Vec<_>>()])
            .with_radii([PATH])
            .with_colors([colors::PATH]),
    )?;
    Ok(())
}

/// The maneuver sequence as a text log, one entry per step (and the start), on both timelines.
fn log_text(rec: &RecordingStream, traj: &Playback) -> Result<(), VizError> {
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
            m.objective,
            m.maneuvers,
            m.pair_switches,
            traj.duration + m.switch_time,
            m.switch_time,
            m.min_margin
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

/// The plan's summary (SPEC §4) as a small markdown table; `drive_time` is the plan's (s).
fn summary_markdown(m: &crate::plan::Summary, drive_time: f64) -> String {
    let floor = match (m.margin_floor, m.floor_met, m.margin_achieved) {
        (Some(f), true, _) => format!("{f:.3} (kept)"),
        (Some(f), false, held) => format!(
            "{f:.3} asked; no plan kept it, this one keeps {:.3}, the largest any plan keeps",
            held.unwrap_or(m.min_margin)
        ),
        (None, _, Some(held)) => format!("none; the largest any plan keeps: {held:.3}"),
        (None, _, None) => "none".into(),
    };
    format!(
        "# Plan summary\n\n| | |\n| --- | --- |\n| objective | {} |\n| maneuvers | {} |\n| pair switches | {} |\n\
         | duration | {:.2} s |\n| — driving | {:.2} s |\n| — switching | {:.2} s |\n| smallest margin (inv_cond) | {:.3} |\n\
         | margin floor | {floor} |\n| paper cost (Σ 1/n) | {:.4} |\n",
        m.objective,
        m.maneuvers,
        m.pair_switches,
        drive_time + m.switch_time,
        drive_time,
        m.switch_time,
        m.min_margin,
        m.paper_cost
    )
}
