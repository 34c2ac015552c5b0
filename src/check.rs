//! The health of a robot model, for the edit-the-URDF loop (`rbrps check`): does the loop close at home, how
//! far is home from a singularity for each locked pair, how many assembly modes do the home lengths allow,
//! what payload each pair carries at home and over the box within the ratings, which share of the default
//! sampling box could be a roadmap node, and what is likely to go wrong.
//!
//! It knows the kinematics, the roadmap's sampling box and admissibility rule and the planner's
//! singularity threshold, and uses the same numbers as they do ([`CheckOptions::for_model`]); it knows
//! nothing of files, URDF text or the command line (a model that cannot be loaded never gets here). [`diff`]
//! says what changed between two models and their reports (the URDF values through the model's own
//! comparison of its texts, [`crate::model::urdf_changes`]).

pub mod diff;
pub mod map;
pub mod summary;

use crate::kinematics::{
    LegPeaks, Limit, Load, LockedPair, Pose, Violation, assembly_modes, closure_at, inverse_position,
    payload_range, singularity, statics,
};
use crate::model::{LEGS, RobotModel};
use crate::roadmap::{BuildOptions, SamplingBox, worst_margin};
use rand::{SeedableRng, rngs::StdRng};
use std::fmt;

/// A home length farther than this fraction of the stroke from mid-stroke draws a warning: home should sit
/// in the middle half of the stroke, so that the sampling box and the maneuvers have travel on both sides.
pub const MID_STROKE_TOLERANCE: f64 = 0.25;

/// The most samples a check draws (a million take about a minute on two cores).
pub const MAX_SAMPLES: usize = 1_000_000;

/// Why check options cannot be used.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum CheckError {
    /// No sample to draw.
    #[error("{samples} is too few (at least 1)")]
    TooFewSamples {
        /// The count given.
        samples: usize,
    },
    /// More samples than [`MAX_SAMPLES`].
    #[error("{samples} is outside the allowed range 1..={MAX_SAMPLES}")]
    TooManySamples {
        /// The count given.
        samples: usize,
    },
}

/// What to check against.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CheckOptions {
    /// Random poses drawn from `region`.
    pub samples: usize,
    /// Seed of the random generator that draws the samples (the default roadmap's).
    pub seed: u64,
    /// The box of poses the samples are drawn from (the default roadmap's).
    pub region: SamplingBox,
    /// A sample with a smaller worst margin over the six pairs is not a roadmap node (as in the roadmap).
    pub min_margin: f64,
    /// Below this margin a path is singular (the planner's threshold).
    pub singular_threshold: f64,
    /// The load the payload capacity is added to (the robot's own weight by default).
    pub load: Load,
    /// The share of every rating the capacity may use.
    pub max_use: f64,
}

impl CheckOptions {
    /// The samples a check draws unless told otherwise (`rbrps check --samples`).
    pub const DEFAULT_SAMPLES: usize = 2000;

    /// The numbers of the default roadmap (`rbrps roadmap build`, `rbrps plan`) for `model`.
    pub fn for_model(model: &RobotModel) -> Self {
        let build = BuildOptions::paper(model);
        Self {
            samples: Self::DEFAULT_SAMPLES,
            seed: build.seed,
            region: build.region,
            min_margin: build.min_margin,
            singular_threshold: build.maneuver.path.singular_threshold,
            load: Load::default(),
            max_use: 1.0,
        }
    }

    /// `Err` when the sample count is 0 or beyond [`MAX_SAMPLES`].
    pub fn check(&self) -> Result<(), CheckError> {
        match self.samples {
            0 => Err(CheckError::TooFewSamples { samples: 0 }),
            n if n > MAX_SAMPLES => Err(CheckError::TooManySamples { samples: n }),
            _ => Ok(()),
        }
    }
}

/// One leg at home and over the sampling box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegReport {
    /// Leg length at home (m).
    pub length: f64,
    /// The leg's length range `[min, max]` (m), as in the model.
    pub stroke: [f64; 2],
    /// Where the home length sits in the stroke: 0 fully retracted, 1 fully extended.
    pub stroke_fraction: f64,
    /// The shortest and longest length of the leg over the drawn samples (m).
    pub box_lengths: [f64; 2],
}

/// One locked pair at home (an entry of `pairs` in `rbrps check --json`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PairReport {
    /// The two legs whose brakes hold (in JSON: `locked`, legs 1–4).
    #[serde(rename = "locked", serialize_with = "one_based")]
    pub pair: LockedPair,
    /// The planner's singularity margin (inverse condition number of the line matrix).
    pub inv_cond: f64,
    /// Determinant of the line matrix at home (m³); zero at a singularity.
    pub line_det: f64,
    /// Real assembly modes for the home lengths with this pair locked (home is one of them).
    pub assembly_modes: usize,
    /// Those of them within every joint range and collision-free.
    pub modes_in_range: usize,
    /// The largest mass at the platform centre (kg, on top of the load) that the pair holds at home within
    /// every rating; `None` without ratings, or when even the load alone is too much (a warning says which).
    pub payload_capacity: Option<f64>,
    /// The median of that capacity over the sampling box's usable samples (a sample whose load alone is too
    /// much counts 0); `None` without ratings or usable samples.
    pub median_capacity: Option<f64>,
}

/// A pair as its legs numbered from 1, `[i, j]`.
fn one_based<S: serde::Serializer>(pair: &LockedPair, s: S) -> Result<S::Ok, S::Error> {
    serde::Serialize::serialize(&pair.one_based(), s)
}

/// The random samples of the sampling box, by the first reason that keeps each from being a roadmap node.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SampleReport {
    /// How many samples were drawn ([`CheckOptions::samples`]); the four counts below add up to it.
    pub drawn: usize,
    /// In range, collision-free and at least `min_margin` from every pair's singularities.
    pub admissible: usize,
    /// Outside a stroke, a joint range or a spherical joint's cone.
    pub out_of_range: usize,
    /// In range, but two legs collide.
    pub collision: usize,
    /// In range and collision-free, but too close to a singularity for some locked pair.
    pub singular: usize,
}

impl SampleReport {
    /// `admissible / drawn`.
    pub fn share(&self) -> f64 {
        if self.drawn == 0 { 0.0 } else { self.admissible as f64 / self.drawn as f64 }
    }
}

/// Something that makes the model hard to plan with (it still loads).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Warning {
    /// Home is closer to a singularity of `pair` than the planner accepts.
    NearSingularHome {
        /// The locked pair.
        pair: LockedPair,
        /// Its singularity margin at home ([`PairReport::inv_cond`]).
        inv_cond: f64,
        /// The planner's threshold it falls below ([`CheckOptions::singular_threshold`]).
        threshold: f64,
    },
    /// Home is outside the middle half of leg `leg`'s stroke (0-based).
    HomeOffMidStroke {
        /// The leg, 0-based (the message names it 1-based).
        leg: usize,
        /// Its length at home (m).
        length: f64,
        /// Its length range `[min, max]` (m).
        stroke: [f64; 2],
    },
    /// No sample of the box could be a roadmap node.
    NoAdmissibleSample {
        /// How many samples were drawn.
        drawn: usize,
    },
    /// With `pair` locked at home the load alone (the robot's own weight by default) exceeds a rating.
    OverloadedHome {
        /// The locked pair.
        pair: LockedPair,
        /// The rating exceeded most.
        limit: Limit,
    },
}

impl Warning {
    /// A stable name for scripts: `near_singular_home`, `home_off_mid_stroke`, `no_admissible_sample`,
    /// `overloaded_home`.
    pub fn kind(&self) -> &'static str {
        match self {
            Warning::NearSingularHome { .. } => "near_singular_home",
            Warning::HomeOffMidStroke { .. } => "home_off_mid_stroke",
            Warning::NoAdmissibleSample { .. } => "no_admissible_sample",
            Warning::OverloadedHome { .. } => "overloaded_home",
        }
    }
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Warning::NearSingularHome { pair, inv_cond, threshold } => write!(
                f,
                "home is near-singular with legs {pair} locked (margin {inv_cond:.4}, the planner needs \
                 {threshold}): no maneuver can lock that pair at home; move an anchor (legN_lock or \
                 platform_anchorN origin) to make the layout less symmetric"
            ),
            Warning::HomeOffMidStroke { leg, length, stroke: [lo, hi] } => write!(
                f,
                "leg{n}: the home length {length:.4} m is at {pct:.0}% of the stroke {lo:.4}..{hi:.4} m, far \
                 from mid-stroke ({mid:.4} m), so the leg has little travel on one side; change the \
                 <limit lower/upper> of leg{n}'s slide joint, or move its anchors",
                n = leg + 1,
                pct = 100.0 * (length - lo) / (hi - lo),
                mid = 0.5 * (lo + hi),
            ),
            Warning::NoAdmissibleSample { drawn } => write!(
                f,
                "none of the {drawn} samples of the sampling box can be a roadmap node: `rbrps roadmap build` \
                 and `rbrps plan` will fail (the sample counts say why)"
            ),
            Warning::OverloadedHome { pair, limit } => write!(
                f,
                "with legs {pair} locked at home the load alone asks {limit}: that pair cannot hold the \
                 platform there; raise the <limit effort> of that joint (a stronger part), or lighten the load"
            ),
        }
    }
}

/// Everything `rbrps check` reports.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckReport {
    /// The model's home pose, where the loop, the legs and the pairs are checked.
    pub home: Pose,
    /// The joint-range and collision violations at home (empty: the loop closes).
    pub home_violations: Vec<Violation>,
    /// Each leg, in leg order.
    pub legs: [LegReport; LEGS],
    /// Each locked pair, in the order of [`LockedPair::ALL`].
    pub pairs: [PairReport; 6],
    /// The samples of the sampling box, by reason.
    pub samples: SampleReport,
    /// What is likely to go wrong when planning with this model (empty: nothing found).
    pub warnings: Vec<Warning>,
    /// Whether the model has ratings: without them the payload capacities are `None` and nothing is checked
    /// against the forces.
    pub rated: bool,
    /// What was checked against.
    pub options: CheckOptions,
}

impl CheckReport {
    /// True when home is within every joint range and collision-free (no [`CheckReport::home_violations`]).
    pub fn loop_closes(&self) -> bool {
        self.home_violations.is_empty()
    }
}

/// Checks `model` (see the module doc).
pub fn check(model: &RobotModel, opts: &CheckOptions) -> CheckReport {
    let home = model.home;
    let ik = inverse_position(model, &home);
    let (samples, box_lengths, capacities) = sample_box(model, opts);
    let legs: [LegReport; LEGS] = std::array::from_fn(|k| {
        let stroke = model.legs[k].stroke;
        let length = ik.legs[k].length;
        LegReport {
            length,
            stroke: stroke.to_array(),
            stroke_fraction: stroke.fraction(length),
            box_lengths: box_lengths[k],
        }
    });
    let mut capacities = capacities.into_iter();
    let pairs = LockedPair::ALL.map(|pair| {
        let s = singularity(model, &home, pair);
        let modes = assembly_modes(model, &closure_at(model, &home, pair));
        PairReport {
            pair,
            inv_cond: s.inv_cond,
            line_det: s.line_det,
            assembly_modes: modes.len(),
            modes_in_range: modes.iter().filter(|m| inverse_position(model, &m.pose).within_limits()).count(),
            payload_capacity: payload_range(model, &home, pair, &opts.load, opts.max_use).capacity(),
            median_capacity: median(capacities.next().unwrap_or_default()),
        }
    });
    let mut warnings = Vec::new();
    for pair in LockedPair::ALL {
        if let Some(f) = statics(model, &home, pair, &opts.load).forces()
            && !f.uses(model).within(opts.max_use)
        {
            let mut peaks = LegPeaks::default();
            peaks.add(f);
            if let Some(limit) = peaks.limit(model) {
                warnings.push(Warning::OverloadedHome { pair, limit });
            }
        }
    }
    for p in pairs.iter().filter(|p| p.inv_cond < opts.singular_threshold) {
        warnings.push(Warning::NearSingularHome {
            pair: p.pair,
            inv_cond: p.inv_cond,
            threshold: opts.singular_threshold,
        });
    }
    for (leg, l) in legs.iter().enumerate() {
        if (l.stroke_fraction - 0.5).abs() > MID_STROKE_TOLERANCE {
            warnings.push(Warning::HomeOffMidStroke { leg, length: l.length, stroke: l.stroke });
        }
    }
    if samples.drawn > 0 && samples.admissible == 0 {
        warnings.push(Warning::NoAdmissibleSample { drawn: samples.drawn });
    }
    let rated = model.is_rated();
    CheckReport {
        home,
        home_violations: ik.violations,
        legs,
        pairs,
        samples,
        warnings,
        rated,
        options: *opts,
    }
}

/// The median of `values` (`None` when empty).
fn median(mut values: Vec<f64>) -> Option<f64> {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(values[n / 2]),
        _ => Some(0.5 * (values[n / 2 - 1] + values[n / 2])),
    }
}

/// Per pair, the payload capacity of each admissible sample (0 where the load alone is too much; none
/// without ratings).
type Capacities = Vec<Vec<f64>>;

/// Draws the samples and sorts them by reason; also the range of each leg's length over them, and the
/// capacities at the admissible ones.
fn sample_box(model: &RobotModel, opts: &CheckOptions) -> (SampleReport, [[f64; 2]; LEGS], Capacities) {
    let mut rng = StdRng::seed_from_u64(opts.seed);
    let mut report = SampleReport { drawn: opts.samples, ..Default::default() };
    let mut range = [[f64::INFINITY, f64::NEG_INFINITY]; LEGS];
    let mut capacities: Capacities = vec![Vec::new(); 6];
    for _ in 0..opts.samples {
        let pose = opts.region.draw(&mut rng);
        let ik = inverse_position(model, &pose);
        for (r, s) in range.iter_mut().zip(&ik.legs) {
            *r = [r[0].min(s.length), r[1].max(s.length)];
        }
        if ik.violations.iter().any(|v| !v.is_collision()) {
            report.out_of_range += 1;
        } else if !ik.violations.is_empty() {
            report.collision += 1;
        } else if worst_margin(model, &pose) < opts.min_margin {
            report.singular += 1;
        } else {
            report.admissible += 1;
            if model.is_rated() {
                for (c, pair) in capacities.iter_mut().zip(LockedPair::ALL) {
                    let r = payload_range(model, &pose, pair, &opts.load, opts.max_use);
                    if r.hi.is_finite() {
                        c.push(r.capacity().unwrap_or(0.0));
                    }
                }
            }
        }
    }
    if opts.samples == 0 {
        range = model.legs.each_ref().map(|_| [f64::NAN; 2]);
    }
    (report, range, capacities)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Stroke;
    use crate::roadmap::admissible;

    #[test]
    fn the_reasons_add_up_and_agree_with_the_roadmaps_rule() {
        let model = RobotModel::builtin();
        let opts = CheckOptions { samples: 300, seed: 7, ..CheckOptions::for_model(&model) };
        let r = check(&model, &opts);
        let s = r.samples;
        assert_eq!(s.admissible + s.out_of_range + s.collision + s.singular, s.drawn);
        let mut rng = StdRng::seed_from_u64(opts.seed);
        let by_rule = (0..opts.samples)
            .filter(|_| admissible(&model, &opts.region.draw(&mut rng), opts.min_margin))
            .count();
        assert_eq!(s.admissible, by_rule);
    }

    #[test]
    fn the_default_robot_has_no_warning() {
        let model = RobotModel::builtin();
        let r = check(&model, &CheckOptions { samples: 200, ..CheckOptions::for_model(&model) });
        assert!(r.loop_closes());
        assert!(r.warnings.is_empty(), "{:?}", r.warnings);
        for p in &r.pairs {
            assert!(p.assembly_modes >= 1 && p.modes_in_range >= 1 && p.modes_in_range <= p.assembly_modes);
        }
    }

    #[test]
    fn the_capacity_is_where_a_rating_is_reached() {
        let model = RobotModel::builtin();
        let r = check(&model, &CheckOptions { samples: 100, ..CheckOptions::for_model(&model) });
        assert!(r.rated);
        for p in &r.pairs {
            let kg = p.payload_capacity.expect("the built-in robot holds itself at home");
            let use_at = |m: f64| {
                let f = statics(&model, &model.home, p.pair, &Load::payload(m, [0.0; 3]));
                f.forces().unwrap().uses(&model).peak()
            };
            assert!((use_at(kg) - 1.0).abs() < 1e-9, "{}: {kg} kg uses {}", p.pair, use_at(kg));
            assert!(use_at(0.0) < 1.0 && use_at(kg * 1.01) > 1.0);
            assert!(p.median_capacity.is_some_and(|m| m > 0.0));
        }
    }

    #[test]
    fn a_weak_brake_is_seen_and_no_rating_means_no_capacity() {
        let mut model = RobotModel::builtin();
        model.legs.iter_mut().for_each(|l| l.ratings.brake_torque = Some(0.5));
        let r = check(&model, &CheckOptions { samples: 20, ..CheckOptions::for_model(&model) });
        // Legs 1,2 locked at home hold 0.77 N·m each (README, "What the legs and brakes carry").
        let weak: Vec<_> = r.warnings.iter().filter(|w| w.kind() == "overloaded_home").collect();
        assert!(
            weak.iter()
                .any(|w| matches!(w, Warning::OverloadedHome { pair, .. } if pair.one_based() == [1, 2]))
        );
        assert!(r.pairs[0].payload_capacity.is_none(), "{:?}", r.pairs[0]);
        model.legs.iter_mut().for_each(|l| l.ratings = crate::model::Ratings::default());
        let r = check(&model, &CheckOptions { samples: 20, ..CheckOptions::for_model(&model) });
        assert!(
            !r.rated && r.pairs.iter().all(|p| p.payload_capacity.is_none() && p.median_capacity.is_none())
        );
    }

    #[test]
    fn a_short_stroke_is_seen() {
        let mut model = RobotModel::builtin();
        let home = inverse_position(&model, &model.home).legs[1].length;
        model.legs[1].stroke = Stroke::new(home - 0.01, home + 0.09);
        let r = check(&model, &CheckOptions { samples: 50, ..CheckOptions::for_model(&model) });
        assert!(
            r.warnings.iter().any(|w| matches!(w, Warning::HomeOffMidStroke { leg: 1, .. })),
            "{:?}",
            r.warnings
        );
        assert!((r.legs[1].stroke_fraction - 0.1).abs() < 1e-9);
    }
}
