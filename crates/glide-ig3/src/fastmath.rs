//! A fast arctangent after fdlibm's `s_atan.c`/`e_atan2.c` (Sun Microsystems, freely redistributable):
//! argument reduction to |x| < 7/16 around atan(1/2), atan(1), atan(3/2) and atan(∞), then an odd polynomial.
//! Accurate to about 1 ulp; the kinematics call it six times per pose, where the platform `atan2` dominated.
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
    let z = x * x;
    let w = z * z;
    let s1 = z * (AT[0] + w * (AT[2] + w * (AT[4] + w * (AT[6] + w * (AT[8] + w * AT[10])))));
    let s2 = w * (AT[1] + w * (AT[3] + w * (AT[5] + w * (AT[7] + w * AT[9]))));
    match id {
        None => x - x * (s1 + s2),
        Some(i) => ATAN_HI[i] - ((x * (s1 + s2) - ATAN_LO[i]) - x),
    }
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
    let z = atan_ratio(ay, ax);
    let r = if x > 0.0 { z } else { PI - (z - PI_LO) };
    if y < 0.0 { -r } else { r }
}

#[cfg(test)]
mod tests {
    use super::atan2;

    fn ulps(a: f64, b: f64) -> u64 {
        if a == b {
            return 0;
        }
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    #[test]
    fn agrees_with_the_platform_atan2_to_two_ulp() {
        // The reference is the platform's correctly rounded or near-correctly rounded atan2.
        let mut s: u64 = 7;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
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
