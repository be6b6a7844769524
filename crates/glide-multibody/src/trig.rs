//! Sine and cosine of a joint angle in one call, without libm: a three-part Cody–Waite reduction by π/2
//! and the fdlibm minimax kernels on [−π/4, π/4]. The forward kinematics calls it once per revolute joint
//! and evaluation; libm's `sincos` costs about four times as much.

use std::f64::consts::FRAC_2_PI;

/// π/2 in three parts: the first two have 33 significant bits, so `k · part` is exact for `|k| < 2²⁰`.
const PIO2_1: f64 = 1.570_796_326_734_125_6;
const PIO2_2: f64 = 6.077_100_506_303_966e-11;
const PIO2_2T: f64 = 2.022_266_248_795_950_6e-21;

/// Adding and subtracting 1.5 · 2⁵² rounds a double below 2⁵¹ in magnitude to the nearest integer (ties
/// to even) with plain arithmetic (`f64::round` is a libm call on baseline x86-64).
const ROUND: f64 = 6_755_399_441_055_744.0;

/// fdlibm's `__kernel_sin` coefficients: sin r ≈ r + r³ (S1 + r² (S2 + … + r² S6)) on |r| ≤ π/4.
const S: [f64; 6] = [
    -1.666_666_666_666_663_2e-1,
    8.333_333_333_322_49e-3,
    -1.984_126_982_985_795e-4,
    2.755_731_370_707_006_8e-6,
    -2.505_076_025_340_686_3e-8,
    1.589_690_995_211_55e-10,
];

/// fdlibm's `__kernel_cos` coefficients: cos r ≈ 1 − r²/2 + r⁴ (C1 + r² (C2 + … + r² C6)) on |r| ≤ π/4.
const C: [f64; 6] = [
    4.166_666_666_666_66e-2,
    -1.388_888_888_887_411e-3,
    2.480_158_728_947_673e-5,
    -2.755_731_435_139_066_3e-7,
    2.087_572_321_298_175e-9,
    -1.135_964_755_778_819_5e-11,
];

/// `(sin x, cos x)`, each within about one unit in the last place of the correctly rounded value (the test
/// below compares with libm). Arguments beyond ±10⁵ rad, and NaN or infinities, go to libm.
#[inline]
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    if x.is_nan() || x.abs() > 1.0e5 {
        return x.sin_cos();
    }
    let k = (x * FRAC_2_PI + ROUND) - ROUND;
    let r = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_2T;
    let z = r * r;
    // Estrin's scheme: pairs evaluated side by side, for a shorter dependency chain than Horner's.
    let (z2, z4) = (z * z, (z * z) * (z * z));
    let ps = (S[0] + z * S[1]) + z2 * (S[2] + z * S[3]) + z4 * (S[4] + z * S[5]);
    let s = r + (z * r) * ps;
    let pc = (C[0] + z * C[1]) + z2 * (C[2] + z * C[3]) + z4 * (C[4] + z * C[5]);
    let c = 1.0 - (0.5 * z - z2 * pc);
    // The quadrant: x = k π/2 + r.
    match (k as i64) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units of 2⁻⁵³ (half an ulp of 1): the absolute error scale of a rotation entry.
    fn err(a: f64, b: f64) -> f64 {
        (a - b).abs() / f64::EPSILON * 2.0
    }

    /// The reference is libm's `sin_cos` (glibc's is correctly rounded in practice). Over a million angles
    /// spread over ±100 rad, plus the octant boundaries and ±10⁵ rad, the results differ from it by at most
    /// 2⁻⁵³ absolute (half an ulp of 1; measured: exactly that) and 1.5 ulp relative where the value is
    /// above 10⁻³ (measured: 1.0001 ulp).
    #[test]
    fn sine_and_cosine_match_libm_to_about_one_ulp() {
        let mut worst_abs: f64 = 0.0;
        let mut worst_rel: f64 = 0.0;
        let mut check = |x: f64| {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            worst_abs = worst_abs.max(err(s, s0)).max(err(c, c0));
            for (v, v0) in [(s, s0), (c, c0)] {
                if v0.abs() > 1e-3 {
                    let ulp = f64::EPSILON * v0.abs();
                    worst_rel = worst_rel.max((v - v0).abs() / ulp);
                }
            }
        };
        // A deterministic spread (a Weyl sequence) over ±100 rad.
        let mut u = 0.5f64;
        for _ in 0..1_000_000 {
            u = (u + 0.618_033_988_749_894_8).fract();
            check(200.0 * u - 100.0);
        }
        for k in -400..=400 {
            let b = f64::from(k) * std::f64::consts::FRAC_PI_4;
            for x in [b, b.next_up(), b.next_down(), b + 1e-9, b - 1e-9] {
                check(x);
            }
        }
        for x in [0.0, -0.0, 1e-300, 1e-8, 99_999.5, -99_999.5, 1.0e5] {
            check(x);
        }
        assert!(worst_abs <= 1.0, "absolute error {worst_abs} × 2⁻⁵³");
        assert!(worst_rel <= 1.5, "relative error {worst_rel} ulp");
    }

    #[test]
    fn non_finite_and_huge_arguments_are_libms() {
        assert!(sin_cos(f64::NAN).0.is_nan());
        assert!(sin_cos(f64::INFINITY).1.is_nan());
        assert_eq!(sin_cos(1e7), 1e7f64.sin_cos());
    }
}
