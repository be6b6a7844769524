//! The Isoglide3 design: link lengths, platform offset, guide offset, home pose, strokes and assembly
//! branches, read from a RON robot file with every number overridable.

use std::path::Path;

use serde::{Deserialize, Serialize};

/// An Isoglide3 design, in the notation of Stan et al. (the seed paper): `L1`, `L2` the link lengths, `L`
/// half the platform side (`B1 = P - (0, L, 0)`, `B2 = P - (L, 0, 0)`, `B3 = P + (0, L, 0)`), `D` the offset of
/// the third guide, which runs parallel to Z through `(x, y) = (0, D)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Robot {
    /// A name for reports.
    pub name: String,
    /// First link length `L1` in m.
    pub l1: f64,
    /// Second link length `L2` in m.
    pub l2: f64,
    /// Platform half side `L` in m.
    pub l: f64,
    /// Third guide offset `D` in m.
    pub d: f64,
    /// Home pose `P0` in m (the centre of the paper's circle).
    pub home: [f64; 3],
    /// Half stroke of each slider about its home value, in m.
    pub stroke: [f64; 3],
    /// Assembly branch of each leg: `1` for `theta_i2 - theta_i1` in (0, pi), `-1` for (-pi, 0).
    pub branch: [i8; 3],
    /// Mass properties and gravity for the dynamics (the documented default assumptions).
    pub masses: Masses,
}

/// Mass properties of the Isoglide3 (our assumptions, docs/isoglide3.md): each slider 2.0 kg; each link a
/// uniform slender rod of 1.0 kg (inertia m·l²/12 about axes perpendicular to it through its centre); the
/// platform 1.5 kg with 0.0025 kg·m² about each axis; gravity 9.81 m/s² along −z; no friction.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Masses {
    /// Slider mass, kg.
    pub slider: f64,
    /// Mass of each link, kg.
    pub link: f64,
    /// Platform mass, kg.
    pub platform: f64,
    /// Platform inertia about each axis through its centre, kg·m².
    pub platform_inertia: f64,
    /// Gravitational acceleration along −z, m/s².
    pub gravity: f64,
    /// Radius of the links, m: only for their inertia about their own axis, which the motion never excites
    /// (the links turn about axes perpendicular to them), and for views.
    pub link_radius: f64,
    /// Edge of the cubic sliders, m (their inertia and views; sliders only translate).
    pub slider_size: f64,
}

impl Default for Masses {
    fn default() -> Self {
        Masses {
            slider: 2.0,
            link: 1.0,
            platform: 1.5,
            platform_inertia: 0.0025,
            gravity: 9.81,
            link_radius: 0.01,
            slider_size: 0.1,
        }
    }
}

impl Default for Robot {
    /// The documented default design (docs/isoglide3.md): L1 = L2 = 0.5 m, L = 0.05 m, D = 0.7 m,
    /// P0 = (0.5, 0.25, 0.35) m, strokes of ±0.5 m, every leg on branch +1.
    fn default() -> Self {
        Robot {
            name: "Isoglide3 default design".into(),
            l1: 0.5,
            l2: 0.5,
            l: 0.05,
            d: 0.7,
            home: [0.5, 0.25, 0.35],
            stroke: [0.5, 0.5, 0.5],
            branch: [1, 1, 1],
            masses: Masses::default(),
        }
    }
}

/// A problem with a robot description.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RobotError {
    /// The file could not be read.
    #[error("{path}: {message}")]
    Io {
        /// File.
        path: String,
        /// Why.
        message: String,
    },
    /// The file is not a valid robot description.
    #[error("{path}:{line}:{col}: {message}")]
    Parse {
        /// File.
        path: String,
        /// Line (1-based).
        line: usize,
        /// Column (1-based).
        col: usize,
        /// What is wrong.
        message: String,
    },
    /// A number is out of range.
    #[error("robot parameter `{name}`: {message}")]
    Invalid {
        /// Parameter.
        name: String,
        /// What is wrong.
        message: String,
    },
}

impl Robot {
    /// Reads a robot file (`Robot(l1: 0.5, ...)`; omitted fields take the default design's values).
    pub fn load(path: &Path) -> Result<Robot, RobotError> {
        let io = |message: String| RobotError::Io {
            path: path.display().to_string(),
            message,
        };
        // A regular file of at most 1 MiB (as glide_ron::read_text checks the other loaders' files; the
        // kinematics build without the engine's crates): not `/dev/zero`, not a FIFO.
        let meta = std::fs::metadata(path).map_err(|e| io(e.to_string()))?;
        if !meta.is_file() || meta.len() > 1 << 20 {
            return Err(io(if meta.is_file() {
                format!(
                    "{} bytes, over the limit of 1 MiB for a robot file",
                    meta.len()
                )
            } else {
                "not a regular file".into()
            }));
        }
        let text = std::fs::read_to_string(path).map_err(|e| io(e.to_string()))?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses robot-file text; `name` is used in error messages.
    pub fn parse(text: &str, name: &str) -> Result<Robot, RobotError> {
        let r: Robot = ron::from_str(text).map_err(|e| RobotError::Parse {
            path: name.to_string(),
            line: e.span.start.line,
            col: e.span.start.col,
            message: e.code.to_string(),
        })?;
        r.validate()?;
        Ok(r)
    }

    /// Sets one number by name (`l1`, `l2`, `l`, `d`, `home`, `stroke`, `branch`), then validates.
    pub fn set(&mut self, name: &str, value: &[f64]) -> Result<(), RobotError> {
        let bad = |m: String| RobotError::Invalid {
            name: name.to_string(),
            message: m,
        };
        let one = || {
            if value.len() == 1 {
                Ok(value[0])
            } else {
                Err(bad(format!("expected one number, got {}", value.len())))
            }
        };
        let three = || -> Result<[f64; 3], RobotError> {
            match value {
                [a, b, c] => Ok([*a, *b, *c]),
                [a] => Ok([*a, *a, *a]),
                _ => Err(bad(format!(
                    "expected 3 numbers (or one for all), got {}",
                    value.len()
                ))),
            }
        };
        match name {
            "l1" => self.l1 = one()?,
            "l2" => self.l2 = one()?,
            "l" => self.l = one()?,
            "d" => self.d = one()?,
            "home" => self.home = three()?,
            "stroke" => self.stroke = three()?,
            "branch" => {
                let b = three()?;
                for (i, x) in b.iter().enumerate() {
                    if *x != 1.0 && *x != -1.0 {
                        return Err(bad(format!(
                            "leg {} branch must be 1 or -1, got {x}",
                            i + 1
                        )));
                    }
                    self.branch[i] = *x as i8;
                }
            }
            _ => {
                return Err(bad(
                    "unknown robot parameter; known: l1, l2, l, d, home, stroke, branch".into(),
                ));
            }
        }
        self.validate()
    }

    /// Checks that the numbers describe a buildable robot.
    pub fn validate(&self) -> Result<(), RobotError> {
        let bad = |n: &str, m: String| {
            Err(RobotError::Invalid {
                name: n.to_string(),
                message: m,
            })
        };
        for (n, v) in [("l1", self.l1), ("l2", self.l2)] {
            if !(v.is_finite() && v > 0.0) {
                return bad(n, format!("link length must be finite and > 0, got {v}"));
            }
        }
        if !(self.l.is_finite() && self.l >= 0.0) {
            return bad("l", format!("must be finite and >= 0, got {}", self.l));
        }
        if !self.d.is_finite() {
            return bad("d", format!("must be finite, got {}", self.d));
        }
        if self.home.iter().any(|v| !v.is_finite()) {
            return bad("home", format!("must be finite, got {:?}", self.home));
        }
        if self.stroke.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
            return bad(
                "stroke",
                format!("must be finite and >= 0, got {:?}", self.stroke),
            );
        }
        let m = &self.masses;
        for (n, v) in [
            ("masses.slider", m.slider),
            ("masses.link", m.link),
            ("masses.platform", m.platform),
            ("masses.platform_inertia", m.platform_inertia),
            ("masses.link_radius", m.link_radius),
            ("masses.slider_size", m.slider_size),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(n, format!("must be finite and > 0, got {v}"));
            }
        }
        if !m.gravity.is_finite() {
            return bad(
                "masses.gravity",
                format!("must be finite, got {}", m.gravity),
            );
        }
        if let Some(i) = self.branch.iter().position(|b| *b != 1 && *b != -1) {
            return bad(
                "branch",
                format!(
                    "leg {} branch must be 1 or -1, got {}",
                    i + 1,
                    self.branch[i]
                ),
            );
        }
        Ok(())
    }

    /// Stroke limits `(lo, hi)` of slider `i` (0-based).
    pub fn stroke_limits(&self, i: usize) -> (f64, f64) {
        (self.home[i] - self.stroke[i], self.home[i] + self.stroke[i])
    }

    /// The range of squared reach `r^2` over which a leg's margin `|sin(theta_i2 - theta_i1)|` is at least
    /// `m` (0 <= m <= 1): `cos(phi) = (r^2 - L1^2 - L2^2) / (2 L1 L2)` and `|sin(phi)| >= m` iff
    /// `|cos(phi)| <= sqrt(1 - m^2)`.
    pub fn reach_sq_range(&self, m: f64) -> (f64, f64) {
        let c = (1.0 - m.clamp(0.0, 1.0).powi(2)).sqrt();
        let s = self.l1 * self.l1 + self.l2 * self.l2;
        let k = 2.0 * self.l1 * self.l2;
        (s - k * c, s + k * c)
    }
}
