//! Cartesian trajectories: position, velocity and acceleration as functions of time. A circle with a
//! smooth start, a point-to-point line (trapezoidal or quintic), and quintic segments through waypoints.

/// Position, velocity and acceleration, each a 3-vector.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Sample {
    /// Position in m.
    pub p: [f64; 3],
    /// Velocity in m/s.
    pub v: [f64; 3],
    /// Acceleration in m/s^2.
    pub a: [f64; 3],
}

/// Anything that gives position, velocity and acceleration as functions of time.
pub trait Trajectory: Send + Sync + std::fmt::Debug {
    /// The trajectory at time `t`.
    fn sample(&self, t: f64) -> Sample;
}

impl Trajectory for Circle {
    fn sample(&self, t: f64) -> Sample {
        Circle::sample(self, t)
    }
}

impl Trajectory for Line {
    fn sample(&self, t: f64) -> Sample {
        Line::sample(self, t)
    }
}

impl Trajectory for Waypoints {
    fn sample(&self, t: f64) -> Sample {
        Waypoints::sample(self, t)
    }
}

/// The smooth-step `10 τ^3 - 15 τ^4 + 6 τ^5` and its first two derivatives in τ: it rises from 0 to 1 with
/// zero slope and curvature at both ends.
#[inline]
pub fn smoothstep5(tau: f64) -> (f64, f64, f64) {
    let t = tau.clamp(0.0, 1.0);
    if tau <= 0.0 || tau >= 1.0 {
        return (t, 0.0, 0.0);
    }
    let (t2, t3) = (t * t, t * t * t);
    (
        10.0 * t3 - 15.0 * t3 * t + 6.0 * t3 * t2,
        30.0 * t2 - 60.0 * t3 + 30.0 * t2 * t2,
        60.0 * t - 180.0 * t2 + 120.0 * t3,
    )
}

/// A circle in a coordinate plane: `u = cu + R sin(φ)`, `v = cv + R cos(φ)` (the paper's sine to the first
/// axis and cosine to the second), the third coordinate held. The phase starts at `phase` and its rate
/// ramps smoothly from 0 to `2π/period` over `ramp` seconds (rate ∝ smooth-step), so velocity and
/// acceleration start at zero.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Circle {
    /// Centre.
    pub center: [f64; 3],
    /// Radius in m.
    pub radius: f64,
    /// Axes `(u, v)` of the plane: (0, 1) is x–y, (1, 2) y–z, (2, 0) z–x.
    pub axes: (usize, usize),
    /// Period of one revolution at full speed, in s.
    pub period: f64,
    /// Phase at t = 0, rad.
    pub phase: f64,
    /// Duration of the smooth start, s (0 for none).
    pub ramp: f64,
}

impl Circle {
    /// Phase and its first two time derivatives.
    pub fn phase(&self, t: f64) -> (f64, f64, f64) {
        let w = 2.0 * std::f64::consts::PI / self.period;
        // At rest before the start (and at t = 0 itself when the start is smooth).
        if t < 0.0 || (t == 0.0 && self.ramp > 0.0) {
            return (self.phase, 0.0, 0.0);
        }
        if self.ramp > 0.0 && t < self.ramp {
            // Rate w σ(t/T): the angle is w T Σ(t/T) with Σ(τ) = 2.5 τ^4 - 3 τ^5 + τ^6, the integral of σ.
            let tau = t / self.ramp;
            let big = 2.5 * tau.powi(4) - 3.0 * tau.powi(5) + tau.powi(6);
            let (s, ds, _) = smoothstep5(tau);
            (self.phase + w * self.ramp * big, w * s, w * ds / self.ramp)
        } else {
            let before = if self.ramp > 0.0 {
                0.5 * self.ramp
            } else {
                0.0
            };
            (self.phase + w * (before + t - self.ramp.max(0.0)), w, 0.0)
        }
    }

    /// The trajectory at time `t`.
    pub fn sample(&self, t: f64) -> Sample {
        let (ph, w, al) = self.phase(t);
        let (s, c) = ph.sin_cos();
        let r = self.radius;
        let mut out = Sample {
            p: self.center,
            ..Sample::default()
        };
        let (u, v) = self.axes;
        out.p[u] += r * s;
        out.p[v] += r * c;
        out.v[u] = r * c * w;
        out.v[v] = -r * s * w;
        out.a[u] = -r * s * w * w + r * c * al;
        out.a[v] = -r * c * w * w - r * s * al;
        out
    }
}

/// Velocity profile of a point-to-point motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Profile {
    /// Constant acceleration for `fraction` of the duration, cruise, constant deceleration (0 < f <= 0.5).
    Trapezoidal {
        /// Fraction of the duration spent accelerating (and decelerating).
        fraction: f64,
    },
    /// The quintic smooth-step: zero velocity and acceleration at both ends.
    Quintic,
}

/// A straight line from `from` to `to` starting at `start` and lasting `duration`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Line {
    /// Start point.
    pub from: [f64; 3],
    /// End point.
    pub to: [f64; 3],
    /// Start time, s.
    pub start: f64,
    /// Duration, s (> 0).
    pub duration: f64,
    /// Profile.
    pub profile: Profile,
}

impl Line {
    /// Path parameter s in [0, 1] and its time derivatives.
    pub fn s(&self, t: f64) -> (f64, f64, f64) {
        let tt = self.duration;
        let tau = (t - self.start) / tt;
        if tau <= 0.0 {
            return (0.0, 0.0, 0.0);
        }
        if tau >= 1.0 {
            return (1.0, 0.0, 0.0);
        }
        match self.profile {
            Profile::Quintic => {
                let (s, ds, dds) = smoothstep5(tau);
                (s, ds / tt, dds / (tt * tt))
            }
            Profile::Trapezoidal { fraction } => {
                let f = fraction;
                let vmax = 1.0 / (1.0 - f); // in units of 1/duration
                let acc = vmax / f;
                let (s, ds, dds) = if tau < f {
                    (0.5 * acc * tau * tau, acc * tau, acc)
                } else if tau <= 1.0 - f {
                    (0.5 * acc * f * f + vmax * (tau - f), vmax, 0.0)
                } else {
                    let r = 1.0 - tau;
                    (1.0 - 0.5 * acc * r * r, acc * r, -acc)
                };
                (s, ds / tt, dds / (tt * tt))
            }
        }
    }

    /// The trajectory at time `t`.
    pub fn sample(&self, t: f64) -> Sample {
        let (s, ds, dds) = self.s(t);
        let mut out = Sample::default();
        for i in 0..3 {
            let d = self.to[i] - self.from[i];
            out.p[i] = self.from[i] + d * s;
            out.v[i] = d * ds;
            out.a[i] = d * dds;
        }
        out
    }
}

/// Quintic segments through waypoints, continuous in position, velocity and acceleration: each waypoint
/// gets a velocity (zero at the ends, or everywhere with `stop_at_points`; otherwise the mean of the
/// adjacent segments' average velocities) and zero acceleration.
#[derive(Clone, Debug, PartialEq)]
pub struct Waypoints {
    /// The points.
    pub points: Vec<[f64; 3]>,
    /// The time of each point (increasing).
    pub times: Vec<f64>,
    /// Velocity at each point.
    pub velocities: Vec<[f64; 3]>,
}

impl Waypoints {
    /// Builds the segments; at least two points with increasing times.
    pub fn new(
        points: Vec<[f64; 3]>,
        times: Vec<f64>,
        stop_at_points: bool,
    ) -> Result<Waypoints, String> {
        if points.len() < 2 || points.len() != times.len() {
            return Err(format!(
                "need at least two points and one time per point ({} points, {} times)",
                points.len(),
                times.len()
            ));
        }
        if let Some(i) = (1..times.len()).find(|&i| times[i] <= times[i - 1]) {
            return Err(format!(
                "times must increase: {} then {}",
                times[i - 1],
                times[i]
            ));
        }
        let n = points.len();
        let mut velocities = vec![[0.0; 3]; n];
        if !stop_at_points {
            for k in 1..n - 1 {
                for i in 0..3 {
                    let a = (points[k][i] - points[k - 1][i]) / (times[k] - times[k - 1]);
                    let b = (points[k + 1][i] - points[k][i]) / (times[k + 1] - times[k]);
                    velocities[k][i] = 0.5 * (a + b);
                }
            }
        }
        Ok(Waypoints {
            points,
            times,
            velocities,
        })
    }

    /// The trajectory at time `t` (held at the first and last points outside the time range).
    pub fn sample(&self, t: f64) -> Sample {
        let n = self.points.len();
        if t <= self.times[0] {
            return Sample {
                p: self.points[0],
                ..Sample::default()
            };
        }
        if t >= self.times[n - 1] {
            return Sample {
                p: self.points[n - 1],
                ..Sample::default()
            };
        }
        let k = self.times.partition_point(|&x| x <= t) - 1;
        let tt = self.times[k + 1] - self.times[k];
        let tau = (t - self.times[k]) / tt;
        let mut out = Sample::default();
        for i in 0..3 {
            // Quintic with p, v given and a = 0 at both ends: p(τ) = Σ c_j τ^j.
            let (p0, p1) = (self.points[k][i], self.points[k + 1][i]);
            let (v0, v1) = (self.velocities[k][i] * tt, self.velocities[k + 1][i] * tt);
            let dp = p1 - p0;
            let c = [
                p0,
                v0,
                0.0,
                10.0 * dp - 6.0 * v0 - 4.0 * v1,
                -15.0 * dp + 8.0 * v0 + 7.0 * v1,
                6.0 * dp - 3.0 * v0 - 3.0 * v1,
            ];
            let mut pos = 0.0;
            let mut vel = 0.0;
            let mut acc = 0.0;
            for j in (0..6).rev() {
                pos = pos * tau + c[j];
            }
            for j in (1..6).rev() {
                vel = vel * tau + j as f64 * c[j];
            }
            for j in (2..6).rev() {
                acc = acc * tau + (j * (j - 1)) as f64 * c[j];
            }
            out.p[i] = pos;
            out.v[i] = vel / tt;
            out.a[i] = acc / (tt * tt);
        }
        out
    }
}
