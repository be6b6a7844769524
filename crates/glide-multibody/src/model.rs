//! The compiled mechanism: bodies, a spanning tree of joints with one coordinate each, cut joints closing the
//! loops as constraint rows, the assembled configuration and the partition into independent and dependent
//! coordinates found by a rank-revealing analysis. Immutable and `Send + Sync`; per-evaluation buffers live
//! in [`crate::Data`].

use nalgebra::{Matrix3, Vector3};

use crate::error::{Location, MechError};
use crate::spec::{Actuation, Geometry, JointKind, MechanismSpec};

pub(crate) type V3 = Vector3<f64>;
pub(crate) type M3 = Matrix3<f64>;

/// A frame fixed to a body: rotation and origin in body coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// Orientation (columns: the frame's axes in body coordinates).
    pub r: M3,
    /// Origin in body coordinates.
    pub p: V3,
}

/// A compiled body (index 0 is the ground).
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    /// Name.
    pub name: String,
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass, body coordinates.
    pub com: V3,
    /// Inertia about the centre of mass, body axes.
    pub inertia: M3,
    /// Named frames.
    pub frames: Vec<(String, Frame)>,
    /// Visual geometry.
    pub geometry: Vec<Geometry>,
}

/// A compiled joint, oriented as in the spanning tree (`parent` nearer the ground).
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// Name.
    pub name: String,
    /// Kind.
    pub kind: JointKind,
    /// Parent body (tree orientation).
    pub parent: usize,
    /// Joint frame on the parent.
    pub pf: Frame,
    /// Child body.
    pub child: usize,
    /// Joint frame on the child.
    pub cf: Frame,
    /// Unit axis in the parent joint frame (negated when the tree reverses the file's direction).
    pub axis: V3,
    /// Whether the tree runs this joint from the file's child to its parent.
    pub reversed: bool,
    /// Position limits.
    pub limits: Option<(f64, f64)>,
    /// Limit-stop stiffness and damping.
    pub stop: (f64, f64),
    /// Spring stiffness.
    pub spring: f64,
    /// Spring rest position.
    pub rest: f64,
    /// Viscous damping.
    pub damping: f64,
    /// Armature inertia on the coordinate.
    pub armature: f64,
    /// Initial position, if given.
    pub initial: Option<f64>,
    /// Initial velocity.
    pub initial_velocity: f64,
    /// Actuation.
    pub actuation: Actuation,
    /// Tree coordinate, if a tree joint with a degree of freedom.
    pub coord: Option<usize>,
    /// Index among the cut (loop-closing) joints, if one.
    pub cut: Option<usize>,
    /// Where the joint is written.
    pub at: Location,
    /// The axis in parent-body coordinates (`pf.r · axis`).
    pub(crate) ab: V3,
    /// `pf.r · cf.rᵀ`: the child's orientation relative to the parent at zero joint value.
    pub(crate) e: M3,
    /// Whether `e` is the identity (the common case; saves a matrix product per joint).
    pub(crate) e_id: bool,
    /// `(i, ±1)` when `ab` is exactly `±` the parent body's axis `i` (the common case of mechanism files
    /// written in aligned frames): the forward kinematics then takes the axis and the rotation from the
    /// parent's columns instead of matrix products.
    pub(crate) ab_axis: Option<(usize, f64)>,
}

/// Where a body's centre of mass lies in its own axes: most bodies have it at their origin or on one of
/// their axes (a uniform link), whose world position then takes no matrix product.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum ComAxis {
    /// At the body's origin.
    Origin,
    /// At `c` along body axis `i`.
    Axis { i: usize, c: f64 },
    /// Anywhere else.
    General,
}

impl ComAxis {
    pub(crate) fn of(com: &V3) -> ComAxis {
        let nonzero: Vec<usize> = (0..3).filter(|&i| com[i] != 0.0).collect();
        match nonzero[..] {
            [] => ComAxis::Origin,
            [i] => ComAxis::Axis { i, c: com[i] },
            _ => ComAxis::General,
        }
    }

    /// The world position of the centre of mass `com` (this form's) of a body at `pos`, `rot`: the
    /// matrix product's value (its other terms are products by zero).
    #[inline(always)]
    pub(crate) fn world(self, pos: &V3, rot: &M3, com: &V3) -> V3 {
        match self {
            ComAxis::Origin => *pos,
            ComAxis::Axis { i, c } => pos + rot.column(i) * c,
            ComAxis::General => pos + rot * com,
        }
    }
}

/// The form of a body's inertia about its centre of mass in body axes: what its world inertia `R I Rᵀ`
/// costs. Uniform bodies are mostly of the first two kinds (cubes and spheres; rods, cylinders and discs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum InertiaKind {
    /// `a 1`: every rotation leaves it unchanged.
    Isotropic,
    /// Diagonal, with the two entries off body axis `i` equal to `a` and the one on it `a + c`:
    /// `I = a 1 + c eᵢ eᵢᵀ`, so `R I Rᵀ = a 1 + c (R eᵢ)(R eᵢ)ᵀ`, from column `i` of `R` alone.
    Axial { i: usize, a: f64, c: f64 },
    /// Diagonal: `R I` scales the columns of `R`.
    Diagonal,
    /// Any other symmetric matrix.
    General,
}

impl InertiaKind {
    /// The kind of `i` (exact comparisons: a kind is only taken when it gives the same matrix).
    pub(crate) fn of(i: &M3) -> InertiaKind {
        let off = [(0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1)];
        if off.iter().any(|&(r, c)| i[(r, c)] != 0.0) {
            return InertiaKind::General;
        }
        let (x, y, z) = (i[(0, 0)], i[(1, 1)], i[(2, 2)]);
        if x == y && y == z {
            InertiaKind::Isotropic
        } else if y == z {
            InertiaKind::Axial {
                i: 0,
                a: y,
                c: x - y,
            }
        } else if x == z {
            InertiaKind::Axial {
                i: 1,
                a: x,
                c: y - x,
            }
        } else if x == y {
            InertiaKind::Axial {
                i: 2,
                a: x,
                c: z - x,
            }
        } else {
            InertiaKind::Diagonal
        }
    }
}

/// Kinds of constraint (and cut-joint coordinate) rows between a parent and a child frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum RowKind {
    /// Component `i` (world) of `r_child - r_parent`.
    Point(usize),
    /// `(R_p u) · (R_c w)` with `u` in parent-body and `w` in child-body coordinates.
    Dot { u: V3, w: V3 },
    /// `(R_p u) · (r_child - r_parent)`, `u` in parent-body coordinates.
    Perp { u: V3 },
    /// The relative rotation about `R_p e` (a revolute cut joint's angle; `e` in parent-body coordinates,
    /// `x` the zero-angle reference in parent-body and `xc` in child-body coordinates).
    Angle { e: V3, x: V3, xc: V3 },
}

/// One scalar constraint or coordinate row between frames of two bodies.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Row {
    pub kind: RowKind,
    /// Cut joint it belongs to.
    pub cut: usize,
    pub parent: usize,
    pub child: usize,
    /// Parent frame origin in parent-body coordinates.
    pub pp: V3,
    /// Child frame origin in child-body coordinates.
    pub cp: V3,
}

/// The compiled mechanism.
#[derive(Clone, Debug)]
pub struct Mechanism {
    pub(crate) name: String,
    pub(crate) gravity: V3,
    pub(crate) bodies: Vec<Body>,
    pub(crate) joints: Vec<Joint>,
    /// Tree joints in topological order.
    pub(crate) tree: Vec<usize>,
    /// Joint of each tree coordinate.
    pub(crate) coord_joint: Vec<usize>,
    /// Whether each coordinate is a revolute joint's (else prismatic).
    pub(crate) revolute: Vec<bool>,
    /// For each coordinate, the coordinates it shares a branch with (its ancestors, itself, its descendants):
    /// the mass matrix is zero elsewhere.
    pub(crate) related: Vec<Vec<usize>>,
    /// Coordinates on the path from the ground to each body.
    pub(crate) path: Vec<Vec<usize>>,
    /// Cut joints (joint indices).
    pub(crate) cuts: Vec<usize>,
    /// Constraint rows, grouped by cut joint.
    pub(crate) rows: Vec<Row>,
    /// Range of rows of each cut joint.
    pub(crate) cut_rows: Vec<(usize, usize)>,
    /// Coordinate row of each cut joint (revolute and prismatic; `None` for fixed).
    pub(crate) cut_coord: Vec<Option<Row>>,
    /// Characteristic length (scales position rows in the rank analysis).
    pub(crate) char_len: f64,
    /// Independent constraint rows (the rank-revealing selection).
    pub(crate) sel_rows: Vec<usize>,
    /// Runs of consecutive selected rows of one cut joint, as index ranges into `sel_rows`: the rows of a
    /// run share their two frame points, computed once per run.
    pub(crate) sel_runs: Vec<std::ops::Range<usize>>,
    /// Dependent coordinates (one per selected row).
    pub(crate) dep: Vec<usize>,
    /// Each coordinate's index in `dep`, or `usize::MAX` if independent.
    pub(crate) dep_slot: Vec<usize>,
    /// Each coordinate's column in the selected rows' Jacobian (`Data::jsel`), whose columns are the
    /// dependent coordinates in `dep` order, then the independent ones in `ind` order: the dependent block
    /// `J_V` and `J_U` are then contiguous in each row.
    pub(crate) jcol: Vec<usize>,
    /// Whether each body's path from the ground has a revolute coordinate (else its orientation, and its
    /// world inertia, never change, and its angular velocity and acceleration are zero).
    pub(crate) rotates: Vec<bool>,
    /// For each body moved by a single free independent coordinate from the ground (an actuated slider on
    /// the frame), that coordinate's index among the free ones: its velocity columns are that coordinate's
    /// unit column only, so its share in the projected dynamics is one entry. Set with the coordinates.
    pub(crate) unit_col: Vec<Option<usize>>,
    /// Where each body's centre of mass lies in its own axes, which sets how its world position is computed.
    pub(crate) com_axis: Vec<ComAxis>,
    /// The form of each body's inertia in its own axes, which sets how its world inertia is computed.
    pub(crate) inertia_kind: Vec<InertiaKind>,
    /// Whether each body's world inertia changes with the configuration: it rotates, and its inertia is not
    /// isotropic (a list made at build: comparing the kinds in the per-evaluation loop cost more).
    pub(crate) turns_inertia: Vec<bool>,
    /// For each body that turns about one fixed world direction only, that direction `e` and the moment of
    /// inertia about the parallel axis through its centre of mass, `eᵀ R I Rᵀ e`, which is constant: every
    /// revolute coordinate on the body's path has its axis along `e` (planar motion, plus any translation,
    /// as in a four-bar or the Isoglide3's legs). Its angular velocity and acceleration stay along `e`, so
    /// its rotational share in the projected dynamics is scalar. `None` for bodies that do not rotate, or
    /// rotate about more than one direction.
    pub(crate) fixed_axis: Vec<Option<(V3, f64)>>,
    /// `turns_inertia` without the bodies that turn about a fixed axis (the projected dynamics needs no
    /// world inertia of theirs).
    pub(crate) turns_inertia_freely: Vec<bool>,
    /// Whether any body is marked in `turns_inertia_freely`.
    pub(crate) any_turns_inertia_freely: bool,
    /// The coordinates whose joint has a spring, a damper or limit stops (the only ones with a passive
    /// force).
    pub(crate) passive: Vec<usize>,
    /// The row order partial pivoting picks for the dependent block `J_V` at the assembled configuration
    /// (`perm`, and as [`crate::linalg::lu`]'s interchanges): the factorisation keeps it while its pivots
    /// pass a threshold test, and needs no row search then. `None` without loops.
    pub(crate) pivots: Option<(Vec<usize>, Vec<usize>)>,
    /// Independent coordinates: free ones first, then prescribed.
    pub(crate) ind: Vec<usize>,
    /// Number of free independent coordinates (the state of the block is `ind[..n_free]` and their rates).
    pub(crate) n_free: usize,
    /// Force-actuated joints, in file order.
    pub(crate) actuated: Vec<usize>,
    /// Motion-driven joints, in file order (all independent coordinates).
    pub(crate) driven: Vec<usize>,
    /// Assembled configuration (all tree coordinates) and the initial rates.
    pub(crate) q0: Vec<f64>,
    pub(crate) qd0: Vec<f64>,
    /// Singular values of the scaled constraint Jacobian at assembly.
    pub(crate) singular_values: Vec<f64>,
    /// Joint order as written in the file (tree order may differ).
    pub(crate) file_order: Vec<usize>,
    /// The coordinates of the middle rotations of ball joints in the tree (their gimbals are singular where
    /// these reach ±90°).
    pub(crate) gimbals: Vec<usize>,
}

/// Rank and redundancy diagnostics at the assembled configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostics {
    /// Tree coordinates.
    pub coordinates: usize,
    /// Constraint rows of the cut joints.
    pub constraints: usize,
    /// Rank of the constraint Jacobian.
    pub rank: usize,
    /// Redundant constraints (`constraints - rank`).
    pub redundant: usize,
    /// Degrees of freedom (`coordinates - rank`).
    pub dof: usize,
    /// Singular values of the constraint Jacobian (position rows scaled by the characteristic length).
    pub singular_values: Vec<f64>,
}

impl Mechanism {
    /// The name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Bodies, index 0 the ground.
    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }

    /// Joints, in file order.
    pub fn joints(&self) -> impl Iterator<Item = &Joint> {
        self.file_order.iter().map(|&j| &self.joints[j])
    }

    /// Index of a body by name.
    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name == name)
    }

    /// Gravity, m/s².
    pub fn gravity(&self) -> [f64; 3] {
        self.gravity.into()
    }

    /// Number of tree coordinates.
    pub fn n_coords(&self) -> usize {
        self.coord_joint.len()
    }

    /// Number of joints.
    pub fn n_joints(&self) -> usize {
        self.joints.len()
    }

    /// Names of the tree coordinates (their joints' names).
    pub fn coord_names(&self) -> Vec<&str> {
        self.coord_joint
            .iter()
            .map(|&j| self.joints[j].name.as_str())
            .collect()
    }

    /// Independent coordinates (free first, then motion-driven).
    pub fn independent(&self) -> &[usize] {
        &self.ind
    }

    /// Dependent coordinates.
    pub fn dependent(&self) -> &[usize] {
        &self.dep
    }

    /// Number of free (integrated) independent coordinates.
    pub fn n_free(&self) -> usize {
        self.n_free
    }

    /// Force-actuated joints in file order (indices into the joint list in tree storage).
    pub fn actuated(&self) -> &[usize] {
        &self.actuated
    }

    /// Motion-driven joints in file order.
    pub fn driven(&self) -> &[usize] {
        &self.driven
    }

    /// A joint by storage index.
    pub fn joint(&self, j: usize) -> &Joint {
        &self.joints[j]
    }

    /// Storage index of a joint by name.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// The assembled configuration.
    pub fn q0(&self) -> &[f64] {
        &self.q0
    }

    /// The initial coordinate rates.
    pub fn qd0(&self) -> &[f64] {
        &self.qd0
    }

    /// Rank and redundancy at the assembled configuration.
    pub fn diagnostics(&self) -> Diagnostics {
        let n = self.n_coords();
        let m = self.rows.len();
        let r = self.sel_rows.len();
        Diagnostics {
            coordinates: n,
            constraints: m,
            rank: r,
            redundant: m - r,
            dof: n - r,
            singular_values: self.singular_values.clone(),
        }
    }

    /// Compiles a description (built in code; errors carry no file position).
    pub fn new(spec: &MechanismSpec) -> Result<Mechanism, MechError> {
        crate::build::compile(spec, &crate::build::Spans::none())
    }
}

/// Rotation from roll-pitch-yaw: `Rz(yaw) Ry(pitch) Rx(roll)`.
pub fn rpy(r: [f64; 3]) -> M3 {
    *nalgebra::Rotation3::from_euler_angles(r[0], r[1], r[2]).matrix()
}

/// Two unit vectors completing `a` to a right-handed orthonormal basis `(a, u1, u2)`.
pub(crate) fn perp_basis(a: &V3) -> (V3, V3) {
    let t = if a.x.abs() < 0.9 { V3::x() } else { V3::y() };
    let u1 = a.cross(&t).normalize();
    let u2 = a.cross(&u1);
    (u1, u2)
}

/// `true` for the joint kinds with several coordinates (expanded into primitives in the tree).
pub(crate) fn is_compound(k: JointKind) -> bool {
    matches!(
        k,
        JointKind::Spherical | JointKind::Universal | JointKind::Cylindrical | JointKind::Planar
    )
}

/// `true` for the joint kinds whose `axis` means something.
pub(crate) fn has_axis(k: JointKind) -> bool {
    !matches!(k, JointKind::Fixed | JointKind::Spherical)
}

/// The primitives a compound joint becomes in the spanning tree: kind and axis (in the joint's parent frame
/// at zero coordinates, which every intermediate frame shares), from the parent side to the child side.
pub(crate) fn primitives(k: JointKind, axis: V3, axis2: V3) -> Vec<(JointKind, V3)> {
    match k {
        JointKind::Spherical => vec![
            (JointKind::Revolute, V3::x()),
            (JointKind::Revolute, V3::y()),
            (JointKind::Revolute, V3::z()),
        ],
        JointKind::Universal => vec![(JointKind::Revolute, axis), (JointKind::Revolute, axis2)],
        JointKind::Cylindrical => vec![(JointKind::Prismatic, axis), (JointKind::Revolute, axis)],
        JointKind::Planar => {
            let (u1, u2) = perp_basis(&axis);
            vec![
                (JointKind::Prismatic, u1),
                (JointKind::Prismatic, u2),
                (JointKind::Revolute, axis),
            ]
        }
        other => vec![(other, axis)],
    }
}

/// `true` for joint kinds with one coordinate.
pub(crate) fn has_coord(k: JointKind) -> bool {
    matches!(k, JointKind::Revolute | JointKind::Prismatic)
}
