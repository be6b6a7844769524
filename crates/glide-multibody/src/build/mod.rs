//! Compiles a [`MechanismSpec`] as a sequence of passes: checks of names, frames, axes and inertias (errors
//! name the body or joint and its position in the file; `checks`), the spanning tree, cut joints and their
//! rows (`topology`), then assembly and the rank-revealing choice of independent coordinates (`analysis`).

mod analysis;
mod checks;
mod topology;

use std::path::Path;

use glide_ron::{self as tree, Kind, Node};

use crate::error::{Location, MechError};
use crate::model::{Body, Joint, Mechanism, V3};
use crate::spec::{Actuation, JointKind, MechanismSpec};
use topology::{Cuts, Expanded};

/// Positions of the bodies and joints in the source text, when there is one.
pub(crate) struct Spans {
    path: String,
    src: String,
    root: Option<Node>,
}

impl Spans {
    pub(crate) fn none() -> Spans {
        Spans {
            path: String::new(),
            src: String::new(),
            root: None,
        }
    }

    fn at_pos(&self, pos: usize) -> Location {
        let (line, col) = tree::line_col(&self.src, pos);
        Location {
            path: self.path.clone(),
            line,
            col,
        }
    }

    fn item(&self, list: &str, i: usize) -> Option<&Node> {
        let l = self.root.as_ref()?.field(list)?;
        match &l.kind {
            Kind::List(items) => items.get(i),
            _ => None,
        }
    }

    /// The position of `list[i]`, or of its field `field` if present.
    pub(crate) fn of(&self, list: &str, i: usize, field: Option<&str>) -> Location {
        let Some(node) = self.item(list, i) else {
            return Location {
                path: self.path.clone(),
                line: 0,
                col: 0,
            };
        };
        let n = field.and_then(|f| node.field(f)).unwrap_or(node);
        self.at_pos(n.span.start)
    }
}

/// Reads and compiles a mechanism file.
pub fn load(path: &Path) -> Result<Mechanism, MechError> {
    let text = tree::read_text(path, tree::MAX_FILE_BYTES).map_err(|message| MechError::Io {
        path: path.display().to_string(),
        message,
    })?;
    parse(&text, &path.display().to_string())
}

/// Parses and compiles mechanism-file text; `name` is used in error messages.
pub fn parse(text: &str, name: &str) -> Result<Mechanism, MechError> {
    let spec = parse_spec(text, name)?;
    let spans = Spans {
        path: name.to_string(),
        src: text.to_string(),
        root: tree::parse(text).ok(),
    };
    // A key given twice (a frame, a field): RON keeps the last silently, so it is refused here.
    if let Some(d) = spans
        .root
        .as_ref()
        .and_then(|r| tree::duplicate_keys(r).into_iter().next())
    {
        let first = spans.at_pos(d.first.start);
        return Err(MechError::Invalid {
            at: spans.at_pos(d.again.start),
            what: format!("`{}`", d.key),
            message: format!("is given twice (first at {}:{})", first.line, first.col),
        });
    }
    compile(&spec, &spans)
}

/// Parses mechanism-file text into a description without compiling it.
pub fn parse_spec(text: &str, name: &str) -> Result<MechanismSpec, MechError> {
    let opts =
        ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME);
    opts.from_str(text)
        .map_err(|e: ron::error::SpannedError| MechError::Parse {
            at: Location {
                path: name.to_string(),
                line: e.span.start.line,
                col: e.span.start.col,
            },
            message: e.code.to_string(),
        })
}

fn v3(a: [f64; 3]) -> V3 {
    V3::new(a[0], a[1], a[2])
}

fn finite3(a: &[f64; 3]) -> bool {
    a.iter().all(|v| v.is_finite())
}

/// A compound joint's `initials` and `initial_velocities`, checked.
type PartInitials = (Option<Vec<f64>>, Option<Vec<f64>>);

/// Errors at a body's or joint's place in the file (and at one of its fields, if given).
pub(crate) struct Locate<'a> {
    spec: &'a MechanismSpec,
    sp: &'a Spans,
}

impl Locate<'_> {
    /// An error about body `i` of the file (0: the first after the ground).
    fn body(&self, i: usize, field: Option<&str>, message: String) -> MechError {
        MechError::Invalid {
            at: self.sp.of("bodies", i, field),
            what: format!("body `{}`", self.spec.bodies[i].name),
            message,
        }
    }

    /// An error about joint `i` of the file.
    fn joint(&self, i: usize, field: Option<&str>, message: String) -> MechError {
        MechError::Invalid {
            at: self.sp.of("joints", i, field),
            what: format!("joint `{}`", self.spec.joints[i].name),
            message,
        }
    }
}

/// Compiles a description: checks, topology (tree, compound joints, orientation, coordinates, cut rows),
/// the mechanism's tables, then assembly, partition, initial rates, fixed axes and the pivot order.
pub(crate) fn compile(spec: &MechanismSpec, sp: &Spans) -> Result<Mechanism, MechError> {
    let at = Locate { spec, sp };
    checks::check_gravity(spec, &at)?;
    let mut bodies = checks::check_bodies(spec, &at)?;
    let checks::CheckedJoints {
        joints,
        axis2s,
        part_initials,
    } = checks::check_joints(spec, &at, &bodies)?;
    let in_tree = topology::spanning_tree(spec, &joints, bodies.len());
    refuse_cut_part_values(&part_initials, &in_tree, &at)?;
    let Expanded {
        mut joints,
        in_tree,
        spec_of,
        gimbal_parts,
    } = topology::expand_compound(joints, in_tree, &axis2s, &part_initials, &mut bodies);
    let axis2s: Vec<V3> = spec_of.iter().map(|&i| axis2s[i]).collect();
    // Errors about a compiled joint name the file's joint it came from.
    let joint_err = |i: usize, field: Option<&str>, msg: String| at.joint(spec_of[i], field, msg);
    refuse_duplicate_parts(&joints, &joint_err)?;
    let nb = bodies.len();
    let tree_order = topology::orient_tree(&mut joints, &in_tree, nb).map_err(|b| {
        at.body(
            b - 1,
            Some("name"),
            "is not connected to the ground by any chain of joints".into(),
        )
    })?;
    topology::constant_transforms(&mut joints);
    let (coord_joint, path) = topology::coordinates(&mut joints, &tree_order, nb);
    let cuts = topology::cut_rows(&mut joints, &in_tree, &axis2s, &joint_err)?;
    let topo = Topology {
        bodies,
        joints,
        tree_order,
        coord_joint,
        path,
        cuts,
        gimbal_parts,
    };
    let mut mech = tables(spec, topo, &joint_err)?;
    analysis::assemble(&mut mech)?;
    analysis::partition(&mut mech, &joint_err)?;
    analysis::initial_rates(&mut mech)?;
    analysis::fixed_axes(&mut mech);
    analysis::pivot_order(&mut mech);
    Ok(mech)
}

/// Refuses per-part values on a compound joint that closes a loop (its parts have no coordinates).
fn refuse_cut_part_values(
    part_initials: &[PartInitials],
    in_tree: &[bool],
    at: &Locate<'_>,
) -> Result<(), MechError> {
    let joint_err = |i: usize, field: Option<&str>, msg: String| at.joint(i, field, msg);
    for (i, (init, vel)) in part_initials.iter().enumerate() {
        if !in_tree[i] && (init.is_some() || vel.is_some()) {
            let field = if init.is_some() {
                "initials"
            } else {
                "initial_velocities"
            };
            return Err(joint_err(
                i,
                Some(field),
                format!(
                    "closes a loop (cut joint), so its parts have no coordinates for `{field}`; mark another \
                     joint of the loop `cut: true`"
                ),
            ));
        }
    }
    Ok(())
}

/// Refuses a joint name used twice once compound joints are expanded into parts `joint.1`, `joint.2`, ...
fn refuse_duplicate_parts(
    joints: &[Joint],
    joint_err: &dyn Fn(usize, Option<&str>, String) -> MechError,
) -> Result<(), MechError> {
    for (i, j) in joints.iter().enumerate() {
        if joints[..i].iter().any(|o| o.name == j.name) {
            return Err(joint_err(
                i,
                Some("name"),
                format!(
                    "duplicate joint name `{}` (a compound joint's parts are named `joint.1`, `joint.2`, ...)",
                    j.name
                ),
            ));
        }
    }
    Ok(())
}

/// The topology found: bodies (with the massless links of compound joints), joints in their tree
/// orientation, the tree order, coordinates and paths, cut rows, and the ball joints' middle parts.
struct Topology {
    bodies: Vec<Body>,
    joints: Vec<Joint>,
    tree_order: Vec<usize>,
    coord_joint: Vec<usize>,
    path: Vec<Vec<usize>>,
    cuts: Cuts,
    gimbal_parts: Vec<usize>,
}

/// The mechanism's tables before assembly: scale, actuated and driven joints, gimbals, initial
/// coordinates, mass-matrix sparsity, which bodies rotate, inertia and centre-of-mass kinds, passive
/// forces. A motion-driven joint that closes a loop is refused.
fn tables(
    spec: &MechanismSpec,
    topo: Topology,
    joint_err: &dyn Fn(usize, Option<&str>, String) -> MechError,
) -> Result<Mechanism, MechError> {
    let Topology {
        bodies,
        joints,
        tree_order,
        coord_joint,
        path,
        cuts:
            Cuts {
                cuts,
                rows,
                cut_rows,
                cut_coord,
            },
        gimbal_parts,
    } = topo;
    let mut char_len: f64 = 0.0;
    for j in &joints {
        char_len = char_len.max(j.pf.p.norm()).max(j.cf.p.norm());
    }
    let char_len = if char_len > 1e-9 { char_len } else { 1.0 };
    let file_order: Vec<usize> = (0..joints.len()).collect();
    let actuated: Vec<usize> = (0..joints.len())
        .filter(|&i| joints[i].actuation == Actuation::Force)
        .collect();
    let driven: Vec<usize> = (0..joints.len())
        .filter(|&i| joints[i].actuation == Actuation::Motion)
        .collect();
    for &i in actuated.iter().chain(&driven) {
        if joints[i].cut.is_some() && joints[i].actuation == Actuation::Motion {
            return Err(joint_err(
                i,
                Some("actuation"),
                "a motion-driven joint must be a tree joint, but this one closes a loop".into(),
            ));
        }
    }
    // A ball joint in the tree turns about x, y, z in turn: its middle part's angle measures its gimbal.
    let gimbals: Vec<usize> = gimbal_parts
        .iter()
        .filter_map(|&i| joints[i].coord)
        .collect();
    let n = coord_joint.len();
    let mut q0 = vec![0.0; n];
    for (k, &j) in coord_joint.iter().enumerate() {
        q0[k] = joints[j].initial.unwrap_or(0.0);
    }
    // Mass-matrix sparsity: coordinate k couples with l when one lies on the other's path from the ground.
    let related: Vec<Vec<usize>> = (0..coord_joint.len())
        .map(|k| {
            let bk = joints[coord_joint[k]].child;
            (0..coord_joint.len())
                .filter(|&l| {
                    let bl = joints[coord_joint[l]].child;
                    path[bk].contains(&l) || path[bl].contains(&k)
                })
                .collect()
        })
        .collect();
    let revolute: Vec<bool> = coord_joint
        .iter()
        .map(|&j| joints[j].kind == JointKind::Revolute)
        .collect();
    let rotates: Vec<bool> = path
        .iter()
        .map(|p: &Vec<usize>| p.iter().any(|&k| revolute[k]))
        .collect();
    let inertia_kind: Vec<_> = bodies
        .iter()
        .map(|b: &crate::model::Body| crate::model::InertiaKind::of(&b.inertia))
        .collect();
    let com_axis: Vec<_> = bodies
        .iter()
        .map(|b: &crate::model::Body| crate::model::ComAxis::of(&b.com))
        .collect();
    let turns_inertia = inertia_kind
        .iter()
        .zip(&rotates)
        .map(|(&k, &r)| r && k != crate::model::InertiaKind::Isotropic)
        .collect();
    // Coordinates with a spring, a damper or limit stops: the others have no passive force.
    let passive = coord_joint
        .iter()
        .enumerate()
        .filter(|&(_, &j)| {
            let jt = &joints[j];
            jt.spring != 0.0 || jt.damping != 0.0 || jt.limits.is_some()
        })
        .map(|(k, _)| k)
        .collect();
    let mech = Mechanism {
        name: spec.name.clone(),
        gravity: v3(spec.gravity),
        bodies,
        joints,
        tree: tree_order,
        revolute,
        related,
        coord_joint,
        path,
        cuts,
        rows,
        cut_rows,
        cut_coord,
        char_len,
        sel_rows: Vec::new(),
        sel_runs: Vec::new(),
        dep: Vec::new(),
        dep_slot: vec![usize::MAX; n],
        jcol: (0..n).collect(),
        rotates,
        unit_col: Vec::new(),
        inertia_kind,
        com_axis,
        turns_inertia,
        passive,
        ind: (0..n).collect(),
        n_free: n,
        actuated,
        driven,
        q0,
        qd0: vec![0.0; n],
        singular_values: Vec::new(),
        file_order,
        gimbals,
        fixed_axis: Vec::new(),
        turns_inertia_freely: Vec::new(),
        any_turns_inertia_freely: false,
        pivots: None,
    };
    Ok(mech)
}
