//! `sin` and `cos` of the sweep's loop parameters together, for the hot loop of the all-modes solver: the
//! argument reduced by `π/2` (Cody–Waite, two constants) and fdlibm's minimax kernels on `[−π/4, π/4]`.
//! Within about one ulp of `f64::sin_cos` for the parameters the sweep uses (`|x|` up to a few `2π`; the
//! reduction stays exact to `|x| ≈ 1e5`); several times cheaper than the general libm routine, which must
//! reduce any `f64`. Anything else (a non-finite or huge argument) goes to the library.

/// `π/2` split so that `k·PIO2_HI` is exact for the `k` used here.
const PIO2_HI: f64 = 1.570_796_326_734_125_6;
const PIO2_LO: f64 = 6.077_100_506_506_192e-11;
/// `2/π`.
const TWO_OVER_PI: f64 = std::f64::consts::FRAC_2_PI;

/// `1.5·2⁵²`: added to a number of magnitude below `2⁵¹`, it leaves no fraction bits.
const ROUNDER: f64 = 6_755_399_441_055_744.0;
/// fdlibm `__kernel_sin` coefficients.
const S: [f64; 6] = [
    -1.666_666_666_666_663_2e-1,
    8.333_333_333_322_49e-3,
    -1.984_126_982_985_795e-4,
    2.755_731_370_707_007e-6,
    -2.505_076_025_340_686_3e-8,
    1.589_690_995_211_55e-10,
];
/// fdlibm `__kernel_cos` coefficients.
const C: [f64; 6] = [
    4.166_666_666_666_66e-2,
    -1.388_888_888_887_411e-3,
    2.480_158_728_947_673e-5,
    -2.755_731_435_139_066_3e-7,
    2.087_572_321_298_175e-9,
    -1.135_964_755_778_819_5e-11,
];

/// `(sin x, cos x)`.
#[inline]
pub(super) fn sin_cos(x: f64) -> (f64, f64) {
    if !x.is_finite() || x.abs() >= 1e5 {
        return x.sin_cos();
    }
    // Round to the nearest integer by adding and removing 1.5·2⁵²: one addition each way instead of a call
    // to the library's `round` (ties go to even; either quadrant is exact there).
    let k = (x * TWO_OVER_PI + ROUNDER) - ROUNDER;
    let r = (x - k * PIO2_HI) - k * PIO2_LO;
    let z = r * r;
    let sp = S[0] + z * (S[1] + z * (S[2] + z * (S[3] + z * (S[4] + z * S[5]))));
    let sin = r + r * z * sp;
    let cp = C[0] + z * (C[1] + z * (C[2] + z * (C[3] + z * (C[4] + z * C[5]))));
    let cos = 1.0 - 0.5 * z + z * z * cp;
    match (k as i64).rem_euclid(4) {
        0 => (sin, cos),
        1 => (cos, -sin),
        2 => (-sin, -cos),
        _ => (-cos, sin),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]

        #[test]
        fn agrees_with_the_library(x in -40.0..40.0f64) {
            let (s, c) = sin_cos(x);
            let (ls, lc) = x.sin_cos();
            prop_assert!((s - ls).abs() <= 2.5e-16 && (c - lc).abs() <= 2.5e-16, "{x}: {s} {ls} / {c} {lc}");
        }
    }

    #[test]
    fn agrees_at_the_quadrant_edges_and_beyond_the_range() {
        for k in -40..40 {
            for x in [k as f64 * std::f64::consts::FRAC_PI_4, k as f64 * std::f64::consts::FRAC_PI_2] {
                let ((s, c), (ls, lc)) = (sin_cos(x), x.sin_cos());
                assert!((s - ls).abs() <= 2.5e-16 && (c - lc).abs() <= 2.5e-16, "{x}");
            }
        }
        assert_eq!(sin_cos(3e5), 3e5f64.sin_cos());
        assert!(sin_cos(f64::NAN).0.is_nan());
    }
}
