//! A fast arctangent after fdlibm's `s_atan.c`/`e_atan2.c` (Sun Microsystems, freely redistributable):
//! argument reduction to |x| < 7/16 around atan(1/2), atan(1), atan(3/2) and atan(∞), then an odd polynomial.
//! Accurate to about 1 ulp; the kinematics need six per pose, where the platform `atan2` dominated, and take
//! them in one batch ([`atan2_n`]: the same bits, without branches).
// The constants are written as published (more digits than an f64 holds; atan(1) is π/4 on purpose) so they
// can be checked against the reference text.
#![allow(clippy::excessive_precision, clippy::approx_constant)]

const ATAN_HI: [f64; 4] = [
    4.63647609000806093515e-01,
    7.85398163397448278999e-01,
    9.82793723247329054082e-01,
    1.57079632679489655800e+00,
];
const ATAN_LO: [f64; 4] = [
    2.26987774529616870924e-17,
    3.06161699786838301793e-17,
    1.39033110312309984516e-17,
    6.12323399573676603587e-17,
];
const AT: [f64; 11] = [
    3.33333333333329318027e-01,
    -1.99999999998764832476e-01,
    1.42857142725034663711e-01,
    -1.11111104054623557880e-01,
    9.09088713343650656196e-02,
    -7.69187620504482999495e-02,
    6.66107313738753120669e-02,
    -5.83357013379057348645e-02,
    4.97687799461593236017e-02,
    -3.65315727442169155270e-02,
    1.62858201153657823623e-02,
];
const PI: f64 = std::f64::consts::PI;
const PI_LO: f64 = 1.2246467991473531772e-16;

/// atan(ay / ax) for finite ax, ay > 0, with the reduction written in ax and ay so that one division
/// suffices (e.g. (t - 1)/(t + 1) = (ay - ax)/(ay + ax)).
#[inline]
fn atan_ratio(ay: f64, ax: f64) -> f64 {
    let (id, x) = if ay < 0.4375 * ax {
        (None, ay / ax)
    } else if ay < 0.6875 * ax {
        (Some(0), (2.0 * ay - ax) / (2.0 * ax + ay))
    } else if ay < 1.1875 * ax {
        (Some(1), (ay - ax) / (ay + ax))
    } else if ay < 2.4375 * ax {
        (Some(2), (ay - 1.5 * ax) / (ax + 1.5 * ay))
    } else {
        (Some(3), -ax / ay)
    };
    let s = odd_part(x);
    match id {
        None => x - x * s,
        Some(i) => ATAN_HI[i] - ((x * s - ATAN_LO[i]) - x),
    }
}

/// fdlibm's polynomial for atan on |x| < 7/16, without its leading term: atan x = x − x · `odd_part(x)`.
#[inline(always)]
fn odd_part(x: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let s1 = z * (AT[0] + w * (AT[2] + w * (AT[4] + w * (AT[6] + w * (AT[8] + w * AT[10])))));
    let s2 = w * (AT[1] + w * (AT[3] + w * (AT[5] + w * (AT[7] + w * AT[9]))));
    s1 + s2
}

/// atan2's quadrant from `a` = atan(|y| / |x|).
#[inline(always)]
fn quadrant(a: f64, y: f64, x: f64) -> f64 {
    let r = if x > 0.0 { a } else { PI - (a - PI_LO) };
    if y < 0.0 { -r } else { r }
}

/// The four-quadrant arctangent of `y / x`, as `f64::atan2`, within about 1 ulp of it. Non-finite, zero and
/// extreme-ratio arguments go to `f64::atan2`.
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    let (ax, ay) = (x.abs(), y.abs());
    if !(ax.is_finite() && ay.is_finite())
        || ax == 0.0
        || ay == 0.0
        || ay > ax * 1e60
        || ax > ay * 1e60
    {
        return y.atan2(x);
    }
    quadrant(atan_ratio(ay, ax), y, x)
}

/// Reduction of [`atan_ratio`] per interval (`idx` = how many of the thresholds 7/16, 11/16, 19/16, 39/16 the
/// ratio reaches): `x = (P·ay − Q·ax) / (P·ax + Q·ay)` and `atan = HI − ((x·S − LO) − x)`. Each row gives the
/// same operations, so the same bits, as the corresponding branch there: a factor 1 or 0 is exact, and
/// `0 − (x·S − x)` is `x − x·S` exactly.
const RED_P: [f64; 5] = [1.0, 2.0, 1.0, 1.0, 0.0];
const RED_Q: [f64; 5] = [0.0, 1.0, 1.0, 1.5, 1.0];
const RED_HI: [f64; 5] = [0.0, ATAN_HI[0], ATAN_HI[1], ATAN_HI[2], ATAN_HI[3]];
const RED_LO: [f64; 5] = [0.0, ATAN_LO[0], ATAN_LO[1], ATAN_LO[2], ATAN_LO[3]];

/// [`atan2`] of `N` pairs at once, bit for bit the same results, without branches in the common case (all
/// arguments finite and nonzero, ratios within 1e60): the interval is chosen by table and the polynomials of
/// all pairs run side by side. Otherwise each pair goes through [`atan2`].
#[inline]
pub fn atan2_n<const N: usize>(y: [f64; N], x: [f64; N]) -> [f64; N] {
    let mut out = [0.0; N];
    // Without short-circuits: both finite (a NaN or an overflowing sum fails `<`), both nonzero, and the
    // larger within 1e60 of the smaller (the scalar function's `ay > ax·1e60 || ax > ay·1e60`).
    let mut ordinary = true;
    for k in 0..N {
        let (ax, ay) = (x[k].abs(), y[k].abs());
        let (mn, mx) = if ax < ay { (ax, ay) } else { (ay, ax) };
        ordinary &= (ax + ay < f64::INFINITY) & (mn > 0.0) & (mx <= mn * 1e60);
    }
    if !ordinary {
        for k in 0..N {
            out[k] = atan2(y[k], x[k]);
        }
        return out;
    }
    let mut red = [0.0; N];
    let mut idx = [0usize; N];
    for k in 0..N {
        let (ax, ay) = (x[k].abs(), y[k].abs());
        let i = usize::from(ay >= 0.4375 * ax)
            + usize::from(ay >= 0.6875 * ax)
            + usize::from(ay >= 1.1875 * ax)
            + usize::from(ay >= 2.4375 * ax);
        idx[k] = i;
        let (p, q) = (RED_P[i], RED_Q[i]);
        red[k] = (p * ay - q * ax) / (p * ax + q * ay);
    }
    for k in 0..N {
        let xr = red[k];
        let i = idx[k];
        let a = RED_HI[i] - ((xr * odd_part(xr) - RED_LO[i]) - xr);
        out[k] = quadrant(a, y[k], x[k]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::{atan2, atan2_n};

    /// Uniform numbers in [0, 1) from Knuth's MMIX LCG, deterministic from `seed`.
    fn uniform(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed;
        move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn the_batched_arctangent_gives_the_same_bits() {
        // The batch must be the scalar function run N times: same operations per interval, so equal bits.
        let mut next = uniform(11);
        for _ in 0..200_000 {
            let mut y = [0.0; 6];
            let mut x = [0.0; 6];
            for k in 0..6 {
                y[k] = (next() - 0.5) * 10f64.powf(next() * 8.0 - 4.0);
                x[k] = (next() - 0.5) * 10f64.powf(next() * 8.0 - 4.0);
            }
            let b = atan2_n(y, x);
            for k in 0..6 {
                assert_eq!(
                    b[k].to_bits(),
                    atan2(y[k], x[k]).to_bits(),
                    "atan2({}, {})",
                    y[k],
                    x[k]
                );
            }
        }
        // Ratios at the interval boundaries, exact zeros and non-finite lanes (the scalar fallback).
        for (y, x) in [
            (0.4375, 1.0),
            (0.6875, 1.0),
            (1.1875, 1.0),
            (2.4375, 1.0),
            (-2.4375, -1.0),
            (0.0, -1.0),
            (f64::INFINITY, 2.0),
        ] {
            let b = atan2_n([y, 0.3], [x, -0.7]);
            assert_eq!(b[0].to_bits(), atan2(y, x).to_bits(), "atan2({y}, {x})");
            assert_eq!(b[1].to_bits(), atan2(0.3, -0.7).to_bits());
        }
        assert!(atan2_n([f64::NAN], [1.0])[0].is_nan());
    }

    fn ulps(a: f64, b: f64) -> u64 {
        if a == b {
            return 0;
        }
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    #[test]
    fn agrees_with_the_platform_atan2_to_two_ulp() {
        // The reference is the platform's correctly rounded or near-correctly rounded atan2.
        let mut next = uniform(7);
        let mut worst = 0;
        for _ in 0..1_000_000 {
            let scale = 10f64.powf(next() * 12.0 - 6.0);
            let (y, x) = (
                (next() - 0.5) * scale,
                (next() - 0.5) * 10f64.powf(next() * 12.0 - 6.0),
            );
            worst = worst.max(ulps(atan2(y, x), y.atan2(x)));
        }
        assert!(worst <= 2, "worst error {worst} ulp");
        for (y, x) in [
            (0.0, 1.0),
            (0.0, -1.0),
            (1.0, 0.0),
            (-1.0, 0.0),
            (1.0, 1.0),
            (-1.0, -1.0),
            (1e-300, 1.0),
            (1.0, 1e-300),
            (f64::INFINITY, 1.0),
        ] {
            assert!(ulps(atan2(y, x), y.atan2(x)) <= 1, "atan2({y}, {x})");
        }
        assert!(atan2(f64::NAN, 1.0).is_nan());
    }
}
