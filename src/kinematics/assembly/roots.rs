//! The two root finders of the all-modes sweep: the real roots of a polynomial of degree ≤ 4, isolated
//! between the roots of its derivative (exact up to rounding: no sampling), and every root of a smooth
//! 2π-periodic function from samples of its value and slope.
//!
//! The periodic finder samples uniformly, plus [`FOCUS_SAMPLES`] around each focus the caller names (where
//! it knows the function turns sharply). It brackets sign changes between samples and refines them by
//! Newton's method safeguarded by bisection. A cell is left alone only when its end values and slopes
//! exclude a root — or, for a sign change, a second and third one — under a curvature bound
//! (`CURVATURE_MARGIN` times the largest of the cubic Hermite interpolant's end curvatures and the mean
//! one); otherwise it is halved, up to `MAX_DEPTH` times, and where the slopes show a minimum of `|g|`
//! inside, the minimum is located from the slope's sign change (both roots are bracketed if `g` changes
//! sign there). On request it also reports the positive minima of `g` it locates (the caller's next foci).
//!
//! What it does not see: a pair of roots in a cell whose end samples, under that bound, say there is none —
//! a turn of `g` much sharper than anything the values and slopes at the cell's ends show.

/// Up to four real roots, ascending.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Roots {
    pub xs: [f64; 4],
    pub n: usize,
}

impl Roots {
    fn push(&mut self, x: f64) {
        if self.n < 4 {
            self.xs[self.n] = x;
            self.n += 1;
        }
    }

    pub fn as_slice(&self) -> &[f64] {
        &self.xs[..self.n]
    }
}

/// `Σ c[k] x^k`.
#[inline]
pub(super) fn horner(c: &[f64], x: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &k| acc * x + k)
}

/// Real roots of `Σ c[k] x^k`, degree ≤ 4. Leading coefficients below `1e-13` of the largest are dropped (a
/// root beyond `1e13` is not one the callers can use).
pub(super) fn poly_roots(c: &[f64]) -> Roots {
    let scale = c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut deg = c.len().saturating_sub(1).min(4);
    while deg > 0 && c[deg].abs() <= 1e-13 * scale {
        deg -= 1;
    }
    let mut out = Roots::default();
    if deg == 0 || !scale.is_finite() {
        return out;
    }
    let c = &c[..=deg];
    if deg == 1 {
        out.push(-c[0] / c[1]);
        return out;
    }
    if deg == 2 {
        // The cancellation-free pair: q = −(b + sign(b)·√disc)/2, roots q/a and c/q.
        let disc = c[1] * c[1] - 4.0 * c[2] * c[0];
        if disc >= 0.0 {
            let q = -0.5 * (c[1] + c[1].signum() * disc.sqrt());
            let (x1, x2) = (q / c[2], if q != 0.0 { c[0] / q } else { 0.0 });
            out.push(x1.min(x2));
            if disc > 0.0 {
                out.push(x1.max(x2));
            }
        }
        return out;
    }
    let mut dc = [0.0; 4];
    for k in 1..=deg {
        dc[k - 1] = k as f64 * c[k];
    }
    let critical = poly_roots(&dc[..deg]);
    let bound = 1.0 + c[..deg].iter().fold(0.0f64, |m, v| m.max((v / c[deg]).abs()));
    let mut breaks = [0.0; 5];
    let mut nb = 0;
    breaks[nb] = -bound;
    nb += 1;
    for &x in critical.as_slice() {
        if x > -bound && x < bound {
            breaks[nb] = x;
            nb += 1;
        }
    }
    breaks[nb] = bound;
    nb += 1;
    for k in 0..nb - 1 {
        let (lo, hi) = (breaks[k], breaks[k + 1]);
        let (vlo, vhi) = (horner(c, lo), horner(c, hi));
        if vlo == 0.0 && k > 0 {
            out.push(lo); // a double root at a critical point
        } else if vhi != 0.0 && (vlo < 0.0) != (vhi < 0.0) {
            out.push(bracketed_root(c, &dc[..deg], lo, hi, vlo));
        }
    }
    out
}

/// The root of `c` in `[lo, hi]`, where it is monotone and changes sign (`vlo` its value at `lo`): Newton
/// kept inside the bracket, bisection when a step leaves it or did not halve the value.
fn bracketed_root(c: &[f64], dc: &[f64], mut lo: f64, mut hi: f64, vlo: f64) -> f64 {
    let mut x = 0.5 * (lo + hi);
    let mut last = f64::INFINITY;
    for _ in 0..200 {
        let v = horner(c, x);
        if v == 0.0 {
            return x;
        }
        if (v < 0.0) == (vlo < 0.0) {
            lo = x;
        } else {
            hi = x;
        }
        let newton = x - v / horner(dc, x);
        let next = if newton > lo && newton < hi && v.abs() <= 0.5 * last { newton } else { 0.5 * (lo + hi) };
        if next <= lo || next >= hi || (next - x).abs() <= 2.0 * f64::EPSILON * x.abs() {
            return next.clamp(lo, hi);
        }
        (x, last) = (next, v.abs());
    }
    x
}

/// A sample of a function: where, its value, its slope.
#[derive(Debug, Clone, Copy)]
struct Sample {
    x: f64,
    g: f64,
    d: f64,
}

/// Samples added around a focus, spread over `±FOCUS_REACH` focus widths.
pub(super) const FOCUS_SAMPLES: usize = 16;
const FOCUS_REACH: f64 = 4.0;

/// A place where the function may turn sharply (a parameter where the loop nearly pinches) and the width
/// of the turn.
#[derive(Debug, Clone, Copy)]
pub(super) struct Focus {
    pub x: f64,
    pub w: f64,
}

/// A positive local minimum of a function: where, its value, its curvature.
#[derive(Debug, Clone, Copy)]
pub(super) struct Minimum {
    pub x: f64,
    pub g: f64,
    pub curvature: f64,
}

/// How many sample places [`Periodic::roots`] keeps on the stack (more go to the heap): the default
/// sweep's 48 and two foci need 80.
const ON_STACK: usize = 128;

/// A Newton step below this fraction of its cell ends the refinement of a root.
const CONVERGED: f64 = 1e-6;

/// How many times a suspicious cell is halved at most.
const MAX_DEPTH: usize = 6;

/// How much larger than the curvature the samples show `|g''|` is assumed to get within a cell.
const CURVATURE_MARGIN: f64 = 2.0;

/// `h²` times a bound on `|g''|` over a cell of width `h` from its end samples: the cubic Hermite
/// interpolant's curvature at both ends and the mean curvature, times [`CURVATURE_MARGIN`]. Scaled by `h²`
/// so that the tests of a cell need no division.
#[inline]
fn curvature_h2(ga: f64, da: f64, gb: f64, db: f64, h: f64) -> f64 {
    let chord = 6.0 * (gb - ga);
    let at_a = chord - (4.0 * da + 2.0 * db) * h;
    let at_b = (2.0 * da + 4.0 * db) * h - chord;
    CURVATURE_MARGIN * at_a.abs().max(at_b.abs()).max((db - da).abs() * h)
}

/// `g > 0` at both ends of a cell of width `h` with slopes `da`, `db`: true when no root fits in the cell
/// under the curvature bound — the Taylor lower bounds from the two ends, `g(a) + g'(a)·x − M·x²/2` and the
/// same from `b`, stay positive until they meet.
#[inline]
fn root_free(ga: f64, da: f64, gb: f64, db: f64, h: f64) -> bool {
    let mh2 = curvature_h2(ga, da, gb, db, h);
    // Both bounds still positive at the middle (`M·(h/2)²/2` below the line): each reaches past it (they
    // are concave), no square root.
    let (half, drop) = (0.5 * h, 0.125 * mh2);
    if ga + da * half > drop && gb - db * half > drop {
        return true;
    }
    let m = mh2 / (h * h);
    // How far each bound stays positive: the positive root of −M/2·x² + g'·x + g, cancellation-free.
    let reach = |g: f64, d: f64| {
        let den = (d * d + 2.0 * m * g).sqrt() - d;
        if den > 0.0 { 2.0 * g / den } else { f64::INFINITY }
    };
    reach(ga, da) + reach(gb, -db) > h
}

/// A sign change over a cell: true when the slope keeps its sign under the curvature bound, so that the
/// cell holds one root.
#[inline]
fn monotone(a: Sample, b: Sample) -> bool {
    let h = b.x - a.x;
    a.d * b.d > 0.0 && (a.d.abs() + b.d.abs()) * h > curvature_h2(a.g, a.d, b.g, b.d, h)
}

/// The periodic root finder over one function `eval` (value and slope, `None` where undefined).
pub(super) struct Periodic<'a, F: FnMut(f64) -> Option<(f64, f64)>> {
    pub eval: &'a mut F,
    /// `|g|` below this at a minimum of `|g|` counts as a double root (0: never).
    pub double_tol: f64,
    /// Where given, every positive local minimum of `g` that the search meets (between two samples, or two
    /// halves of a cell) is located and pushed here.
    pub minima: Option<&'a mut Vec<Minimum>>,
    /// Where given, finer cells where the function is small.
    pub zoom: Option<Zoom>,
}

/// Cells where `|g|` at an end is below `tau` times the largest `|g|` of the first samples are halved
/// until they are no wider than `cell`, before the tests that skip a cell.
#[derive(Debug, Clone, Copy)]
pub(super) struct Zoom {
    pub cell: f64,
    pub tau: f64,
    /// `tau` times the largest `|g|`, once the first samples are in.
    pub small: f64,
}

impl<F: FnMut(f64) -> Option<(f64, f64)>> Periodic<'_, F> {
    fn sample(&mut self, x: f64) -> Option<Sample> {
        (self.eval)(x).filter(|(g, d)| g.is_finite() && d.is_finite()).map(|(g, d)| Sample { x, g, d })
    }

    /// Every root on `[x0, x0 + 2π)` from `n` samples, and [`FOCUS_SAMPLES`] more around each focus, each
    /// root pushed once to `out`, ascending. The samples live on the stack when they fit in [`ON_STACK`]
    /// (the default sweep's always do): no allocation per call.
    pub fn roots(&mut self, x0: f64, n: usize, foci: &[Focus], out: &mut Vec<f64>) {
        let total = n + FOCUS_SAMPLES * foci.len();
        if total <= ON_STACK {
            let (mut xs, mut samples) = ([0.0; ON_STACK], [None; ON_STACK + 1]);
            self.roots_in(x0, n, foci, (&mut xs[..total], &mut samples[..=total]), out);
        } else {
            let (mut xs, mut samples) = (vec![0.0; total], vec![None; total + 1]);
            self.roots_in(x0, n, foci, (&mut xs, &mut samples), out);
        }
    }

    /// [`Periodic::roots`] in the buffers given: room for the sample places, and for their samples and
    /// one more.
    fn roots_in(
        &mut self,
        x0: f64,
        n: usize,
        foci: &[Focus],
        (xs, samples): (&mut [f64], &mut [Option<Sample>]),
        out: &mut Vec<f64>,
    ) {
        let tau = std::f64::consts::TAU;
        let step = tau / n as f64;
        for (k, x) in xs[..n].iter_mut().enumerate() {
            *x = x0 + step * k as f64;
        }
        let mut len = n;
        for f in foci {
            for k in 0..FOCUS_SAMPLES {
                let u = (k as f64 + 0.5) / FOCUS_SAMPLES as f64 * 2.0 - 1.0;
                xs[len] = x0 + (f.x + FOCUS_REACH * f.w * u - x0).rem_euclid(tau);
                len += 1;
            }
        }
        if !foci.is_empty() {
            // Unstable is enough: equal keys are equal numbers.
            xs.sort_unstable_by(f64::total_cmp);
            len = 1;
            for k in 1..xs.len() {
                if xs[k] - xs[len - 1] > 1e-12 {
                    xs[len] = xs[k];
                    len += 1;
                }
            }
        }
        for (s, &x) in samples.iter_mut().zip(&xs[..len]) {
            *s = self.sample(x);
        }
        if let Some(zoom) = self.zoom.as_mut() {
            let top = samples[..len].iter().flatten().fold(0.0f64, |m, s| m.max(s.g.abs()));
            zoom.small = zoom.tau * top;
        }
        samples[len] = samples[0].map(|s| Sample { x: s.x + tau, ..s });
        for w in samples[..=len].windows(2) {
            if let [Some(a), Some(b)] = *w {
                self.cell(a, b, 0, out);
            }
        }
    }

    /// The minimum of a positive `g` between `a` (falling) and `b` (rising), from the slope's sign change,
    /// and the curvature there.
    fn locate_minimum(&mut self, a: Sample, b: Sample) -> Minimum {
        let (mut lo, mut hi) = (a, b);
        for it in 0..40 {
            let mut x = lo.x - lo.d * (hi.x - lo.x) / (hi.d - lo.d);
            if !(x > lo.x && x < hi.x) || it % 3 == 2 {
                x = 0.5 * (lo.x + hi.x);
            }
            let Some(m) = self.sample(x) else { break };
            if m.d < 0.0 {
                lo = m;
            } else {
                hi = m;
            }
            if hi.x - lo.x <= 1e-9 * (1.0 + lo.x.abs()) {
                break;
            }
        }
        let best = if lo.g < hi.g { lo } else { hi };
        Minimum { x: best.x, g: best.g, curvature: (hi.d - lo.d) / (hi.x - lo.x) }
    }

    fn cell(&mut self, a: Sample, b: Sample, depth: usize, out: &mut Vec<f64>) {
        if a.g == 0.0 {
            out.push(a.x); // a root on a sample belongs to the cell it starts
            return;
        }
        if b.g == 0.0 {
            return;
        }
        if self.zoom.is_some_and(|z| b.x - a.x > z.cell && a.g.abs().min(b.g.abs()) < z.small) {
            // Small next to a root or where the function hugs zero: cells as fine as `zoom.cell` first.
            let Some(m) = self.sample(0.5 * (a.x + b.x)) else { return };
            self.cell(a, m, depth, out);
            self.cell(m, b, depth, out);
            return;
        }
        let deeper = depth < MAX_DEPTH;
        if (a.g < 0.0) != (b.g < 0.0) {
            if !deeper || monotone(a, b) {
                out.push(self.refine(a, b));
            } else {
                self.halve(a, b, depth, out);
            }
            return;
        }
        // Same sign: make g positive at both ends.
        let s = a.g.signum();
        let (ga, da, gb, db) = (s * a.g, s * a.d, s * b.g, s * b.d);
        if s > 0.0 && da < 0.0 && db > 0.0 && self.minima.is_some() {
            let m = self.locate_minimum(a, b);
            if m.g > 0.0 {
                // Positive at the minimum: no root in the cell either.
                self.minima.as_deref_mut().into_iter().for_each(|list| list.push(m));
                return;
            }
        }
        if root_free(ga, da, gb, db, b.x - a.x) {
            return;
        }
        if da < 0.0 && db > 0.0 {
            self.minimum(a, b, s, depth, out);
        } else if deeper {
            self.halve(a, b, depth, out);
        }
    }

    fn halve(&mut self, a: Sample, b: Sample, depth: usize, out: &mut Vec<f64>) {
        let Some(m) = self.sample(0.5 * (a.x + b.x)) else { return };
        self.cell(a, m, depth + 1, out);
        self.cell(m, b, depth + 1, out);
    }

    /// `s·g` positive at both ends, falling at `a`, rising at `b`: locate its minimum from the sign change of
    /// the slope; if `g` changes sign on the way, search both sides.
    fn minimum(&mut self, a: Sample, b: Sample, s: f64, depth: usize, out: &mut Vec<f64>) {
        let (mut lo, mut hi) = (a, b);
        let mut best = if s * a.g < s * b.g { a } else { b };
        // Regula falsi on the slope (Illinois), bisection every fourth step.
        let (mut wlo, mut whi) = (1.0, 1.0);
        for it in 0..60 {
            let (dl, dh) = (s * lo.d * wlo, s * hi.d * whi);
            let mut x = lo.x - dl * (hi.x - lo.x) / (dh - dl);
            if !(x > lo.x && x < hi.x) || it % 4 == 3 {
                x = 0.5 * (lo.x + hi.x);
            }
            if x <= lo.x || x >= hi.x {
                break;
            }
            let Some(m) = self.sample(x) else { break };
            if s * m.g <= 0.0 {
                if m.g == 0.0 {
                    out.push(m.x); // a double root
                } else {
                    self.cell(a, m, depth + 1, out);
                    self.cell(m, b, depth + 1, out);
                }
                return;
            }
            if s * m.g < s * best.g {
                best = m;
            }
            if s * m.d < 0.0 {
                lo = m;
                whi *= 0.5;
                wlo = 1.0;
            } else {
                hi = m;
                wlo *= 0.5;
                whi = 1.0;
            }
            // Stop once the quadratic model of the remaining bracket cannot reach zero.
            if root_free(s * lo.g, s * lo.d, s * hi.g, s * hi.d, hi.x - lo.x)
                || hi.x - lo.x <= 1e-13 * (1.0 + lo.x.abs())
            {
                break;
            }
        }
        if best.g.abs() < self.double_tol {
            out.push(best.x);
        }
    }

    /// A root in `[a, b]` (a sign change): Newton from the better end, kept inside the bracket; bisection
    /// when a step leaves it or did not halve `|g|`. Newton converges quadratically, so a step of
    /// [`CONVERGED`] of the cell leaves the point it reaches as close to the root as rounding allows: it is
    /// returned without one more sample.
    fn refine(&mut self, a: Sample, b: Sample) -> f64 {
        let (mut lo, mut hi) = if a.g < 0.0 { (a, b) } else { (b, a) }; // g(lo.x) < 0 < g(hi.x)
        let mut x = if a.g.abs() < b.g.abs() { a } else { b };
        let converged = CONVERGED * (b.x - a.x).abs();
        let mut bisect = false;
        for _ in 0..100 {
            let (l, r) = (lo.x.min(hi.x), lo.x.max(hi.x));
            if r - l <= 4.0 * f64::EPSILON * (1.0 + l.abs()) {
                break;
            }
            let newton = x.x - x.g / x.d;
            let inside = newton > l && newton < r;
            if inside && !bisect && (newton - x.x).abs() <= converged {
                return newton;
            }
            let t = if inside && !bisect { newton } else { 0.5 * (l + r) };
            if t <= l || t >= r {
                break;
            }
            let Some(m) = self.sample(t) else { break };
            if m.g == 0.0 {
                return m.x;
            }
            bisect = t == newton && m.g.abs() > 0.5 * x.g.abs();
            if m.g < 0.0 {
                lo = m;
            } else {
                hi = m;
            }
            x = m;
        }
        if lo.g.abs() < hi.g.abs() { lo.x } else { hi.x }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quartic_roots_of_a_product() {
        // (x + 2)(x − 0.5)(x − 0.5001)(x − 3) expanded.
        let rs = [-2.0, 0.5, 0.5001, 3.0];
        let mut c = [1.0, 0.0, 0.0, 0.0, 0.0];
        for (k, r) in rs.iter().enumerate() {
            for j in (0..=k + 1).rev() {
                c[j] = if j > 0 { c[j - 1] } else { 0.0 } - r * c[j];
            }
        }
        let got = poly_roots(&c);
        assert_eq!(got.n, 4, "{got:?}");
        for (g, r) in got.as_slice().iter().zip(rs) {
            assert!((g - r).abs() < 1e-9, "{g} vs {r}");
        }
        // No real roots: x⁴ + 1.
        assert_eq!(poly_roots(&[1.0, 0.0, 0.0, 0.0, 1.0]).n, 0);
    }

    #[test]
    fn periodic_finds_a_close_pair_inside_one_cell() {
        // cos(x) − 0.999999 has two roots 2.8e-3 apart around 0; 16 samples, cell 0.39.
        let mut eval = |x: f64| Some((x.cos() - 0.999_999, -x.sin()));
        let mut out = Vec::new();
        Periodic { eval: &mut eval, double_tol: 0.0, minima: None, zoom: None }.roots(
            -1.0,
            16,
            &[],
            &mut out,
        );
        assert_eq!(out.len(), 2, "{out:?}");
        for x in out {
            assert!((x.cos() - 0.999_999).abs() < 1e-15);
        }
    }
}
