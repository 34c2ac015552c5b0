//! What a plan is chosen by: the query's optimisation objective, and what a route costs under it.
//!
//! A route is a chain of maneuvers; each maneuver locks its first pair, drives to the via pose, switches
//! to its second pair and drives on. Its price under an objective depends on more than its edges: where
//! one maneuver ends locked with the pair the next one starts with, no switch is needed between them. So
//! the cost of a route is accumulated along it from the locked pair it arrives with ([`Tally`]), and the
//! graph search runs over (node, locked pair) states.
//!
//! Knows maneuver orders and the timing of a pair switch; knows nothing of the rig that switches.

use crate::kinematics::LockedPair;
use crate::maneuver::Order;
use std::cmp::Ordering;
use std::fmt;

/// The default smallest path margin (`inv_cond`) of the default objective; see the README's plan-quality
/// benchmark for how it was chosen.
pub const DEFAULT_MIN_MARGIN: f64 = 0.05;

/// What the query optimises.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Objective {
    /// The paper (§IV-B): the sum of the maneuvers' costs (`1/n` with the default cost), Dijkstra only.
    Paper,
    /// The shortest duration: drive time plus the time of every pair switch.
    Time,
    /// The fewest pair switches, ties broken by duration.
    Switches,
    /// The largest smallest margin along the whole plan (a bottleneck), ties broken by duration.
    Margin,
    /// What a rig operator wants: among plans whose every maneuver keeps a path margin of at least
    /// `min_margin`, the fewest pair switches, then the shortest duration; where no plan keeps the margin,
    /// the largest smallest margin first. Never more switches or time than a valid direct maneuver above the
    /// margin.
    #[default]
    Safe,
    /// The paper's conclusion (ii): the smallest peak use of the ratings along the plan (the larger of the
    /// actuators' and the brakes'), ties broken by the default's order. Never a higher peak than `safe`'s
    /// plan on the same roadmap.
    Force,
}

impl Objective {
    /// Every objective, in the order of the docs.
    pub const ALL: [Objective; 6] = [
        Objective::Paper,
        Objective::Time,
        Objective::Switches,
        Objective::Margin,
        Objective::Safe,
        Objective::Force,
    ];

    /// The name used on the command line and in `summary.objective`.
    pub fn name(&self) -> &'static str {
        match self {
            Objective::Paper => "paper",
            Objective::Time => "time",
            Objective::Switches => "switches",
            Objective::Margin => "margin",
            Objective::Safe => "safe",
            Objective::Force => "force",
        }
    }

    /// The objective of a command-line name (`paper`, `time`, `switches`, `margin`, `safe`, `force`).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|o| o.name() == name)
    }
}

impl fmt::Display for Objective {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// How long the rig takes for a `lock` step, seconds: the controller waits until the actuators have stood
/// still for `settle`, locks the new pair and waits `engage`, then releases the old pair and waits
/// `release` before anything moves (SPEC §6). The first lock of a plan starts with every brake locked: it
/// only releases.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwitchTiming {
    /// Standing still before a lock (the actuators at rest), seconds.
    pub settle: f64,
    /// Waiting for a brake to engage, seconds.
    pub engage: f64,
    /// Waiting for a brake to release, seconds.
    pub release: f64,
}

impl Default for SwitchTiming {
    /// The simulated rig's controller (`rbrps controller --sim`, `ControllerConfig::default()`).
    fn default() -> Self {
        Self { settle: 0.020, engage: 0.040, release: 0.030 }
    }
}

impl SwitchTiming {
    /// A pair switch: stand still, lock the new pair, release the old one.
    pub fn switch(&self) -> f64 {
        self.settle + self.engage + self.release
    }

    /// The first lock step of a plan, from every brake locked: release the two others.
    pub fn first_lock(&self) -> f64 {
        self.settle + self.release
    }
}

/// What one maneuver adds to a route.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegCost {
    /// The two pairs, in the direction driven.
    pub order: Order,
    /// The maneuver's cost as the roadmap was built (`1/n` by default).
    pub cost: f64,
    /// Smallest `inv_cond` along both motions.
    pub margin: f64,
    /// Both motions at the actuator speed limits, seconds.
    pub drive_time: f64,
    /// The larger of its force and brake uses (0 with no ratings) under the query's load.
    pub peak_use: f64,
}

/// A route's running totals, from the start (every brake locked) along its maneuvers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tally {
    /// The pair locked now (`None`: every brake, before the first lock step).
    pub locked: Option<LockedPair>,
    /// Lock steps so far (the first included).
    pub lock_steps: usize,
    /// Maneuvers so far.
    pub maneuvers: usize,
    /// Seconds of driving at the actuator speed limits.
    pub drive_time: f64,
    /// Seconds of lock steps at the switch timing.
    pub switch_time: f64,
    /// Sum of the maneuvers' roadmap costs (the paper's `1/n` by default).
    pub cost: f64,
    /// Smallest `inv_cond` along every motion so far (infinite before the first).
    pub min_margin: f64,
    /// The largest use of any rating along every motion so far (0 before the first).
    pub peak_use: f64,
}

impl Default for Tally {
    fn default() -> Self {
        Self {
            locked: None,
            lock_steps: 0,
            maneuvers: 0,
            drive_time: 0.0,
            switch_time: 0.0,
            cost: 0.0,
            min_margin: f64::INFINITY,
            peak_use: 0.0,
        }
    }
}

impl Tally {
    /// After driving `leg` (in the direction of its order).
    pub fn then(&self, leg: &LegCost, timing: &SwitchTiming) -> Self {
        let mut t = *self;
        for pair in [leg.order.first, leg.order.second] {
            if t.locked != Some(pair) {
                t.switch_time += if t.locked.is_none() { timing.first_lock() } else { timing.switch() };
                t.lock_steps += 1;
                t.locked = Some(pair);
            }
        }
        t.maneuvers += 1;
        t.drive_time += leg.drive_time;
        t.cost += leg.cost;
        t.min_margin = t.min_margin.min(leg.margin);
        t.peak_use = t.peak_use.max(leg.peak_use);
        t
    }

    /// Lock steps after the first: the switches of the locked pair.
    pub fn pair_switches(&self) -> usize {
        self.lock_steps.saturating_sub(1)
    }

    /// Seconds in all: driving plus lock steps.
    pub fn duration(&self) -> f64 {
        self.drive_time + self.switch_time
    }

    /// The totals of a whole route.
    pub fn of<'a>(legs: impl IntoIterator<Item = &'a LegCost>, timing: &SwitchTiming) -> Self {
        legs.into_iter().fold(Self::default(), |t, l| t.then(l, timing))
    }
}

/// The additive part of a route's tally, as the graph search sums it along a route (a petgraph `Measure`),
/// ordered by the objective's [`Rank`]. The sums are made in the order [`Tally::then`] makes them, lock step
/// by lock step, so that the search compares the very numbers the tally of a route holds.
#[derive(Debug, Clone, Copy)]
pub struct Price<R> {
    /// Lock steps.
    pub lock_steps: u32,
    /// Seconds of driving.
    pub drive_time: f64,
    /// Seconds of lock steps.
    pub switch_time: f64,
    /// Sum of the roadmap costs.
    pub cost: f64,
    /// The lock steps' times of one leg, added to a sum one after the other (zero in a sum).
    steps: [f64; 2],
    rank: std::marker::PhantomData<R>,
}

impl<R> Default for Price<R> {
    fn default() -> Self {
        Self {
            lock_steps: 0,
            drive_time: 0.0,
            switch_time: 0.0,
            cost: 0.0,
            steps: [0.0; 2],
            rank: std::marker::PhantomData,
        }
    }
}

impl<R> Price<R> {
    /// What driving `leg` (in the direction of its order) adds, arriving with `locked`.
    pub fn of(locked: Option<LockedPair>, leg: &LegCost, timing: &SwitchTiming) -> Self {
        let mut p = Self { drive_time: leg.drive_time, cost: leg.cost, ..Self::default() };
        let mut locked = locked;
        for pair in [leg.order.first, leg.order.second] {
            if locked != Some(pair) {
                let t = if locked.is_none() { timing.first_lock() } else { timing.switch() };
                p.steps[p.lock_steps as usize] = t;
                p.switch_time += t;
                p.lock_steps += 1;
                locked = Some(pair);
            }
        }
        p
    }

    /// A lower bound of what is still to come: `lock_steps` lock steps and `drive_time` seconds of driving.
    pub fn bound(lock_steps: u32, drive_time: f64) -> Self {
        Self { lock_steps, drive_time, ..Self::default() }
    }

    /// Seconds in all.
    pub fn duration(&self) -> f64 {
        self.drive_time + self.switch_time
    }
}

impl<R> std::ops::Add for Price<R> {
    type Output = Self;
    /// A sum followed by one leg's price.
    fn add(self, leg: Self) -> Self {
        Self {
            lock_steps: self.lock_steps + leg.lock_steps,
            drive_time: self.drive_time + leg.drive_time,
            switch_time: self.switch_time + leg.steps[0] + leg.steps[1],
            cost: self.cost + leg.cost,
            steps: [0.0; 2],
            rank: std::marker::PhantomData,
        }
    }
}

impl<R: Rank> PartialEq for Price<R> {
    fn eq(&self, other: &Self) -> bool {
        self.partial_cmp(other) == Some(Ordering::Equal)
    }
}

impl<R: Rank> PartialOrd for Price<R> {
    /// Lexicographic on the rank's key (`total_cmp`: never `None`).
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        let (a, b) = (R::key(self), R::key(other));
        Some(a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])))
    }
}

/// How an objective orders the sums of the search (the margin parts are the search's floor).
pub trait Rank: Copy + std::fmt::Debug + 'static {
    /// Whether [`Rank::key`] reads the lock steps (else the search need not bound them).
    const COUNTS_LOCK_STEPS: bool;
    /// The key compared lexicographically.
    fn key<R>(p: &Price<R>) -> [f64; 2];
}

/// [`Objective::Paper`]: the sum of costs, then the duration.
#[derive(Debug, Clone, Copy)]
pub struct ByCost;
/// [`Objective::Switches`] and [`Objective::Safe`]: lock steps, then the duration.
#[derive(Debug, Clone, Copy)]
pub struct BySwitches;
/// [`Objective::Time`] and [`Objective::Margin`]: the duration.
#[derive(Debug, Clone, Copy)]
pub struct ByTime;

impl Rank for ByCost {
    const COUNTS_LOCK_STEPS: bool = false;
    fn key<R>(p: &Price<R>) -> [f64; 2] {
        [p.cost, p.duration()]
    }
}
impl Rank for BySwitches {
    const COUNTS_LOCK_STEPS: bool = true;
    fn key<R>(p: &Price<R>) -> [f64; 2] {
        [f64::from(p.lock_steps), p.duration()]
    }
}
impl Rank for ByTime {
    const COUNTS_LOCK_STEPS: bool = false;
    fn key<R>(p: &Price<R>) -> [f64; 2] {
        [p.duration(), 0.0]
    }
}

/// A route's price under an objective, compared lexicographically (smaller is better).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Key(pub [f64; 4]);

impl Key {
    /// Lexicographic comparison, first element first (`total_cmp`, so NaN sorts last).
    pub fn compare(&self, other: &Self) -> Ordering {
        (0..4).map(|k| self.0[k].total_cmp(&other.0[k])).find(|o| o.is_ne()).unwrap_or(Ordering::Equal)
    }

    /// Better than `other` by more than rounding.
    pub fn improves_on(&self, other: &Self) -> bool {
        for k in 0..4 {
            let tol = 1e-9 * (1.0 + other.0[k].abs());
            if self.0[k] < other.0[k] - tol {
                return true;
            }
            if self.0[k] > other.0[k] + tol {
                return false;
            }
        }
        false
    }
}

/// The price of a route's totals under `objective`; `floor` is the margin floor of [`Objective::Safe`].
pub fn key(objective: Objective, t: &Tally, floor: f64) -> Key {
    let margin = if t.maneuvers == 0 { f64::INFINITY } else { t.min_margin };
    let safe = [(floor - margin).max(0.0), t.pair_switches() as f64, t.duration()];
    Key(match objective {
        Objective::Paper => [t.cost, t.duration(), 0.0, 0.0],
        Objective::Time => [t.duration(), 0.0, 0.0, 0.0],
        Objective::Switches => [t.pair_switches() as f64, t.duration(), 0.0, 0.0],
        Objective::Margin => [-margin, t.duration(), 0.0, 0.0],
        Objective::Safe => [safe[0], safe[1], safe[2], 0.0],
        Objective::Force => [t.peak_use, safe[0], safe[1], safe[2]],
    })
}

/// How one query prices a route: its objective, the margin floor of [`Objective::Safe`] and the lock-step
/// timing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pricing {
    /// What is minimised.
    pub objective: Objective,
    /// The margin floor of [`Objective::Safe`].
    pub floor: f64,
    /// How long a lock step takes.
    pub timing: SwitchTiming,
}

impl Pricing {
    /// The price of a route's totals ([`key`]).
    pub fn key(&self, t: &Tally) -> Key {
        key(self.objective, t, self.floor)
    }
}

/// The single number `Route::cost` reports: what the objective minimises first (for `margin`, the
/// duration among the plans of the best margin; for `force`, the peak use).
pub fn headline(objective: Objective, t: &Tally) -> f64 {
    match objective {
        Objective::Paper => t.cost,
        Objective::Force => t.peak_use,
        Objective::Switches => t.pair_switches() as f64,
        Objective::Time | Objective::Margin | Objective::Safe => t.duration(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn leg(order: usize, drive_time: f64, margin: f64) -> LegCost {
        LegCost { order: Order::ALL[order], cost: 1.0, margin, drive_time, peak_use: drive_time / 10.0 }
    }

    #[test]
    fn one_maneuver_is_one_switch() {
        let timing = SwitchTiming::default();
        let t = Tally::of(&[leg(0, 2.0, 0.1)], &timing);
        assert_eq!((t.lock_steps, t.pair_switches(), t.maneuvers), (2, 1, 1));
        assert!((t.switch_time - timing.first_lock() - timing.switch()).abs() < 1e-15);
        assert!((t.duration() - 2.0 - t.switch_time).abs() < 1e-15);
    }

    #[test]
    fn a_maneuver_that_starts_with_the_locked_pair_needs_no_switch_before_it() {
        let timing = SwitchTiming::default();
        // [1,2,3,4] ends with 3,4 locked; [3,4,1,2] starts with it, [1,3,2,4] does not.
        let chained = Tally::of(&[leg(0, 1.0, 0.1), leg(5, 1.0, 0.2)], &timing);
        let broken = Tally::of(&[leg(0, 1.0, 0.1), leg(1, 1.0, 0.2)], &timing);
        assert_eq!(chained.pair_switches(), 2);
        assert_eq!(broken.pair_switches(), 3);
        assert!(broken.duration() > chained.duration());
        assert_eq!(chained.min_margin, 0.1);
    }

    #[test]
    fn keys_order_lexicographically() {
        let timing = SwitchTiming::default();
        let slow_safe = Tally::of(&[leg(0, 9.0, 0.2)], &timing);
        let fast_risky = Tally::of(&[leg(0, 1.0, 0.03)], &timing);
        let k = |o, t: &Tally| key(o, t, 0.05);
        assert!(k(Objective::Time, &fast_risky).improves_on(&k(Objective::Time, &slow_safe)));
        assert!(k(Objective::Safe, &slow_safe).improves_on(&k(Objective::Safe, &fast_risky)));
        assert!(k(Objective::Margin, &slow_safe).improves_on(&k(Objective::Margin, &fast_risky)));
        assert!(!k(Objective::Time, &slow_safe).improves_on(&k(Objective::Time, &slow_safe)));
        // The slow maneuver asks more of the ratings here (peak use 0.9 against 0.1).
        assert!(k(Objective::Force, &fast_risky).improves_on(&k(Objective::Force, &slow_safe)));
        assert_eq!(
            k(Objective::Switches, &slow_safe).compare(&k(Objective::Switches, &fast_risky)),
            Ordering::Greater
        );
    }

    #[test]
    fn names_round_trip() {
        for o in Objective::ALL {
            assert_eq!(Objective::from_name(o.name()), Some(o));
        }
        assert_eq!(Objective::default(), Objective::Safe);
    }
}
