//! The mechanism description as written in a RON mechanism file: bodies with mass properties, frames and
//! visual geometry, joints between frames, gravity, actuation.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// A mechanism as described: what a `.mech.ron` file holds. [`crate::Mechanism::new`] checks and compiles it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Mechanism")]
pub struct MechanismSpec {
    /// A name for reports.
    #[serde(default)]
    pub name: String,
    /// Gravitational acceleration in world coordinates, m/s² (default `(0, 0, -9.81)`).
    #[serde(default = "default_gravity")]
    pub gravity: [f64; 3],
    /// Named frames fixed to the ground (world). The frame `ground` (or `ground.origin`) is the world origin.
    #[serde(default)]
    pub ground: BTreeMap<String, FrameSpec>,
    /// The moving bodies.
    pub bodies: Vec<BodySpec>,
    /// Joints between frames of two bodies (or a body and the ground).
    pub joints: Vec<JointSpec>,
}

fn default_gravity() -> [f64; 3] {
    [0.0, 0.0, -9.81]
}

/// A rigid body.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Body")]
pub struct BodySpec {
    /// Unique name (no `.`; `ground` is reserved).
    pub name: String,
    /// Mass in kg (> 0).
    pub mass: f64,
    /// Centre of mass in body coordinates, m.
    #[serde(default)]
    pub com: [f64; 3],
    /// Inertia tensor about the centre of mass, in body axes, kg·m² (symmetric positive definite).
    pub inertia: InertiaSpec,
    /// Named frames in body coordinates; `origin` (the body frame itself) always exists.
    #[serde(default)]
    pub frames: BTreeMap<String, FrameSpec>,
    /// Visual geometry in body coordinates (for views; no contact).
    #[serde(default)]
    pub geometry: Vec<Geometry>,
}

/// An inertia tensor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum InertiaSpec {
    /// Principal moments `(Ixx, Iyy, Izz)` along the body axes.
    Diagonal(f64, f64, f64),
    /// The full symmetric matrix, rows.
    Matrix([[f64; 3]; 3]),
}

impl InertiaSpec {
    /// The 3×3 matrix, rows.
    pub fn matrix(&self) -> [[f64; 3]; 3] {
        match *self {
            InertiaSpec::Diagonal(a, b, c) => [[a, 0.0, 0.0], [0.0, b, 0.0], [0.0, 0.0, c]],
            InertiaSpec::Matrix(m) => m,
        }
    }
}

/// A frame: origin and orientation (roll-pitch-yaw, rad, applied as Rz(yaw)·Ry(pitch)·Rx(roll)) in the
/// coordinates of its body.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Frame")]
pub struct FrameSpec {
    /// Origin, m.
    #[serde(default)]
    pub origin: [f64; 3],
    /// Orientation, rad.
    #[serde(default)]
    pub rpy: [f64; 3],
}

/// Visual geometry, in body coordinates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Geometry {
    /// A box with edge lengths `size`, centred at `center`, aligned with the body axes.
    Box {
        /// Edge lengths, m.
        size: [f64; 3],
        /// Centre, m.
        #[serde(default)]
        center: [f64; 3],
    },
    /// A cylinder between two points.
    Cylinder {
        /// Radius, m.
        radius: f64,
        /// First end, m.
        from: [f64; 3],
        /// Second end, m.
        to: [f64; 3],
    },
    /// A sphere.
    Sphere {
        /// Radius, m.
        radius: f64,
        /// Centre, m.
        #[serde(default)]
        center: [f64; 3],
    },
    /// A point cloud (its convex hull is the body's hull view).
    Points(Vec<[f64; 3]>),
}

/// A joint between a frame on a parent body and a frame on a child body.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Joint")]
pub struct JointSpec {
    /// Unique name.
    pub name: String,
    /// Kind.
    #[serde(rename = "type")]
    pub kind: JointKind,
    /// `body.frame` (or `body` for its origin frame; `ground...` for the world).
    pub parent: String,
    /// `body.frame` of the follower.
    pub child: String,
    /// Joint axis in the parent frame's coordinates (normalised). Default `(0, 0, 1)`. Revolute and prismatic:
    /// the axis of motion; universal: the first rotation's; cylindrical: the shared one; planar: the plane's
    /// normal; spherical: unused.
    #[serde(default = "default_axis")]
    pub axis: [f64; 3],
    /// Universal joints: the second rotation's axis, in the parent frame's coordinates at zero angles
    /// (perpendicular to `axis`; it turns with the first rotation, like a Cardan cross).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axis2: Option<[f64; 3]>,
    /// Position limits `(lower, upper)` (rad or m): hard stops modelled as stiff spring-dampers.
    #[serde(default)]
    pub limits: Option<(f64, f64)>,
    /// Stiffness (N/m or N·m/rad) and damping (N·s/m or N·m·s/rad) of the limit stops.
    #[serde(default = "default_stop")]
    pub stop: (f64, f64),
    /// Spring stiffness along the joint, N/m or N·m/rad.
    #[serde(default)]
    pub spring: f64,
    /// Spring rest position, m or rad.
    #[serde(default)]
    pub rest: f64,
    /// Viscous damping, N·s/m or N·m·s/rad.
    #[serde(default)]
    pub damping: f64,
    /// Inertia added to the joint's own coordinate (a motor rotor reflected through a gearbox or screw), kg or
    /// kg·m². Tree joints only.
    #[serde(default)]
    pub armature: f64,
    /// Initial position (m or rad). For actuated and driven joints it is held during assembly; for passive
    /// joints it is the starting guess (the branch hint).
    #[serde(default)]
    pub initial: Option<f64>,
    /// Initial velocity (m/s or rad/s); used for independent joints.
    #[serde(default)]
    pub initial_velocity: f64,
    /// Compound joints in the spanning tree: one initial value per part (`name.1`, `name.2`, ...), rad or m,
    /// as `initial` is for a passive joint (the assembly's starting point).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initials: Option<Vec<f64>>,
    /// Compound joints in the spanning tree: one initial rate per part, as `initial_velocity`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_velocities: Option<Vec<f64>>,
    /// What drives the joint.
    #[serde(default)]
    pub actuation: Actuation,
    /// Prefer this joint as a loop-closing (cut) joint.
    #[serde(default)]
    pub cut: bool,
}

fn default_axis() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}

fn default_stop() -> (f64, f64) {
    (1e6, 1e3)
}

/// Joint kinds. The compound kinds (spherical, universal, cylindrical, planar) close loops with their own
/// constraint rows; in the spanning tree they become a chain of revolute and prismatic joints through
/// massless bodies, one coordinate each (see docs/multibody.md, "Compound joints").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum JointKind {
    /// One rotation about the axis.
    Revolute,
    /// One translation along the axis.
    Prismatic,
    /// No relative motion.
    Fixed,
    /// Three rotations about one point: a ball joint. In the tree, rotations about the parent frame's x, then
    /// the turned y, then the turned z (`name.1`, `name.2`, `name.3`; a gimbal, singular where the second
    /// angle is ±90°); closing a loop, three point rows and no coordinates.
    Spherical,
    /// Two rotations about perpendicular axes through one point (`axis`, then `axis2`): a Cardan joint.
    Universal,
    /// A translation along the axis and a rotation about it (`name.1`, `name.2`).
    Cylindrical,
    /// Two translations in the plane normal to the axis and a rotation about the normal (`name.1`, `name.2`,
    /// `name.3`).
    Planar,
}

/// How a joint is driven.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Actuation {
    /// Only springs, dampers and limits act.
    #[default]
    Passive,
    /// A force or torque input of the Mechanism block.
    Force,
    /// Prescribed motion: position, velocity and acceleration inputs; the block outputs the drive force.
    Motion,
}
