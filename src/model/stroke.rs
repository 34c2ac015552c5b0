//! A leg's stroke: the closed range of lengths its prismatic joint reaches. One type, so that "within the
//! stroke", "clamped into it", "where in it" and "both limits at once" are each written once instead of
//! indexing `[min, max]` by hand.

/// The lengths `[min, max]` a leg reaches, metres (`min < max`, as the URDF loader checks).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stroke {
    /// The fully retracted length, metres.
    pub min: f64,
    /// The fully extended length, metres.
    pub max: f64,
}

impl Stroke {
    /// The stroke from `min` to `max`.
    pub const fn new(min: f64, max: f64) -> Self {
        Self { min, max }
    }

    /// Whether `length` is within the stroke, ends included (false for NaN).
    pub fn contains(&self, length: f64) -> bool {
        length >= self.min && length <= self.max
    }

    /// Whether `length` is within the stroke widened by `slack` on both sides (false for NaN).
    pub fn contains_within(&self, length: f64, slack: f64) -> bool {
        length >= self.min - slack && length <= self.max + slack
    }

    /// `length` moved into the stroke.
    pub fn clamp(&self, length: f64) -> f64 {
        length.clamp(self.min, self.max)
    }

    /// The travel from one end to the other, metres.
    pub fn travel(&self) -> f64 {
        self.max - self.min
    }

    /// Where `length` sits: 0 fully retracted, 1 fully extended.
    pub fn fraction(&self, length: f64) -> f64 {
        (length - self.min) / self.travel()
    }

    /// The lengths both strokes allow; `None` when they do not overlap (or only touch).
    pub fn intersect(&self, other: &Stroke) -> Option<Stroke> {
        let s = Stroke::new(self.min.max(other.min), self.max.min(other.max));
        (s.min < s.max).then_some(s)
    }

    /// `[min, max]`, as files and reports write it.
    pub const fn to_array(self) -> [f64; 2] {
        [self.min, self.max]
    }
}

impl From<[f64; 2]> for Stroke {
    fn from([min, max]: [f64; 2]) -> Self {
        Self { min, max }
    }
}

impl From<Stroke> for [f64; 2] {
    fn from(s: Stroke) -> Self {
        s.to_array()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn a_clamped_length_is_in_the_stroke_and_a_length_in_it_is_unchanged(
            min in 0.1f64..0.5, travel in 1e-3f64..0.2, l in -1.0f64..2.0
        ) {
            let s = Stroke::new(min, min + travel);
            prop_assert!(s.contains(s.clamp(l)));
            prop_assert_eq!(s.contains(l), s.clamp(l) == l);
            prop_assert!((s.fraction(s.min)).abs() < 1e-12 && (s.fraction(s.max) - 1.0).abs() < 1e-12);
            prop_assert!(s.contains(s.min + 0.5 * s.travel()) && !s.contains(f64::NAN));
        }

        #[test]
        fn an_intersection_is_in_both(a in 0.1f64..0.5, b in 0.1f64..0.5, ta in 0.0f64..0.2, tb in 0.0f64..0.2) {
            let (s, t) = (Stroke::new(a, a + ta), Stroke::new(b, b + tb));
            match s.intersect(&t) {
                Some(i) => prop_assert!(s.contains(i.min) && s.contains(i.max) && t.contains(i.min) && t.contains(i.max)),
                None => prop_assert!(s.max <= t.min || t.max <= s.min),
            }
        }
    }
}
