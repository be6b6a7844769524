//! Compiles a [`MechanismSpec`]: checks names, frames, axes and inertias (errors name the body or joint and
//! its position in the file), chooses the spanning tree and the cut joints, assembles the mechanism and
//! finds the independent coordinates with a rank-revealing analysis.

use std::path::Path;

use glide_diagram::tree::{self, Kind, Node};
use nalgebra::{DMatrix, SymmetricEigen};

use crate::data::Data;
use crate::error::{Location, MechError};
use crate::model::{
    Body, Frame, Joint, M3, Mechanism, Row, RowKind, V3, has_axis, has_coord, is_compound,
    perp_basis, primitives, rpy,
};
use crate::spec::{Actuation, JointKind, MechanismSpec};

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
    let text = std::fs::read_to_string(path).map_err(|e| MechError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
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

pub(crate) fn compile(spec: &MechanismSpec, sp: &Spans) -> Result<Mechanism, MechError> {
    let body_err = |i: usize, field: Option<&str>, msg: String| MechError::Invalid {
        at: sp.of("bodies", i, field),
        what: format!("body `{}`", spec.bodies[i].name),
        message: msg,
    };
    let joint_err = |i: usize, field: Option<&str>, msg: String| MechError::Invalid {
        at: sp.of("joints", i, field),
        what: format!("joint `{}`", spec.joints[i].name),
        message: msg,
    };
    if !finite3(&spec.gravity) {
        return Err(MechError::Invalid {
            at: Location {
                path: sp.path.clone(),
                line: 0,
                col: 0,
            },
            what: "gravity".into(),
            message: format!("must be finite, got {:?}", spec.gravity),
        });
    }
    // Bodies.
    let mut ground_frames = vec![(
        "origin".to_string(),
        Frame {
            r: M3::identity(),
            p: V3::zeros(),
        },
    )];
    for (n, f) in &spec.ground {
        if !finite3(&f.origin) || !finite3(&f.rpy) {
            return Err(MechError::Invalid {
                at: Location {
                    path: sp.path.clone(),
                    line: 0,
                    col: 0,
                },
                what: format!("ground frame `{n}`"),
                message: "origin and rpy must be finite".into(),
            });
        }
        ground_frames.push((
            n.clone(),
            Frame {
                r: rpy(f.rpy),
                p: v3(f.origin),
            },
        ));
    }
    let mut bodies = vec![Body {
        name: "ground".into(),
        mass: 0.0,
        com: V3::zeros(),
        inertia: M3::zeros(),
        frames: ground_frames,
        geometry: Vec::new(),
    }];
    for (i, b) in spec.bodies.iter().enumerate() {
        if b.name.is_empty() || b.name.contains('.') || b.name == "ground" {
            return Err(body_err(
                i,
                Some("name"),
                "a body name must be non-empty, without `.`, and not `ground`".into(),
            ));
        }
        if spec.bodies[..i].iter().any(|o| o.name == b.name) {
            return Err(body_err(i, Some("name"), "duplicate body name".into()));
        }
        if !(b.mass.is_finite() && b.mass > 0.0) {
            return Err(body_err(
                i,
                Some("mass"),
                format!("mass must be positive and finite, got {}", b.mass),
            ));
        }
        if !finite3(&b.com) {
            return Err(body_err(
                i,
                Some("com"),
                "centre of mass must be finite".into(),
            ));
        }
        let im = b.inertia.matrix();
        let inertia = M3::from_fn(|r, c| im[r][c]);
        check_inertia(&inertia).map_err(|m| body_err(i, Some("inertia"), m))?;
        let mut frames = vec![(
            "origin".to_string(),
            Frame {
                r: M3::identity(),
                p: V3::zeros(),
            },
        )];
        for (n, f) in &b.frames {
            if !finite3(&f.origin) || !finite3(&f.rpy) {
                return Err(body_err(
                    i,
                    Some("frames"),
                    format!("frame `{n}`: origin and rpy must be finite"),
                ));
            }
            if n == "origin" {
                return Err(body_err(
                    i,
                    Some("frames"),
                    "`origin` is the body frame itself and cannot be redefined".into(),
                ));
            }
            frames.push((
                n.clone(),
                Frame {
                    r: rpy(f.rpy),
                    p: v3(f.origin),
                },
            ));
        }
        bodies.push(Body {
            name: b.name.clone(),
            mass: b.mass,
            com: v3(b.com),
            inertia,
            frames,
            geometry: b.geometry.clone(),
        });
    }
    // Joints.
    let resolve = |i: usize, field: &str, r: &str| -> Result<(usize, Frame), MechError> {
        let (bn, fname) = r.split_once('.').unwrap_or((r, "origin"));
        let Some(b) = bodies.iter().position(|b| b.name == bn) else {
            let names: Vec<&str> = bodies.iter().map(|b| b.name.as_str()).collect();
            return Err(joint_err(
                i,
                Some(field),
                format!("unknown body `{bn}` (bodies: {})", names.join(", ")),
            ));
        };
        let Some((_, f)) = bodies[b].frames.iter().find(|(n, _)| n == fname) else {
            let names: Vec<&str> = bodies[b].frames.iter().map(|(n, _)| n.as_str()).collect();
            return Err(joint_err(
                i,
                Some(field),
                format!(
                    "unknown frame `{fname}` on body `{bn}` (frames: {})",
                    names.join(", ")
                ),
            ));
        };
        Ok((b, *f))
    };
    let mut joints = Vec::with_capacity(spec.joints.len());
    let mut axis2s = Vec::with_capacity(spec.joints.len());
    let mut part_initials = Vec::with_capacity(spec.joints.len());
    for (i, j) in spec.joints.iter().enumerate() {
        if j.name.is_empty() {
            return Err(joint_err(i, Some("name"), "a joint needs a name".into()));
        }
        if spec.joints[..i].iter().any(|o| o.name == j.name) {
            return Err(joint_err(i, Some("name"), "duplicate joint name".into()));
        }
        if is_compound(j.kind) {
            // One value of a spring, a limit or a drive does not fit several coordinates: those belong on
            // revolute and prismatic joints.
            let kind = j.kind;
            let refuse = |field: &str| {
                joint_err(
                    i,
                    Some(field),
                    format!(
                        "a {kind:?} joint takes no `{field}` (it has several coordinates); model the motion \
                         that needs it with revolute and prismatic joints"
                    ),
                )
            };
            if j.actuation != Actuation::Passive {
                return Err(refuse("actuation"));
            }
            if j.limits.is_some() {
                return Err(refuse("limits"));
            }
            for (v, f) in [
                (j.spring, "spring"),
                (j.rest, "rest"),
                (j.damping, "damping"),
                (j.armature, "armature"),
            ] {
                if v != 0.0 {
                    return Err(refuse(f));
                }
            }
            for (given, f, instead) in [
                (j.initial.is_some(), "initial", "initials"),
                (
                    j.initial_velocity != 0.0,
                    "initial_velocity",
                    "initial_velocities",
                ),
            ] {
                if given {
                    return Err(joint_err(
                        i,
                        Some(f),
                        format!(
                            "a {kind:?} joint takes no `{f}` (it has several coordinates); give `{instead}`, \
                             one value per part"
                        ),
                    ));
                }
            }
        }
        // Per-part initial values and rates of a compound joint: one per part, finite.
        let parts = if is_compound(j.kind) {
            primitives(j.kind, V3::z(), V3::x()).len()
        } else {
            0
        };
        let per_part = |list: &Option<Vec<f64>>,
                        field: &str|
         -> Result<Option<Vec<f64>>, MechError> {
            let Some(v) = list else {
                return Ok(None);
            };
            if parts == 0 {
                return Err(joint_err(
                    i,
                    Some(field),
                    format!(
                        "only compound joints take `{field}` (one value per part); this one is {:?}",
                        j.kind
                    ),
                ));
            }
            if v.len() != parts || v.iter().any(|x| !x.is_finite()) {
                return Err(joint_err(
                    i,
                    Some(field),
                    format!(
                        "a {:?} joint has {parts} parts: `{field}` needs {parts} finite values, got {v:?}",
                        j.kind
                    ),
                ));
            }
            Ok(Some(v.clone()))
        };
        part_initials.push((
            per_part(&j.initials, "initials")?,
            per_part(&j.initial_velocities, "initial_velocities")?,
        ));
        let a2 = match (j.kind, j.axis2) {
            (JointKind::Universal, None) => {
                return Err(joint_err(
                    i,
                    Some("axis2"),
                    "a Universal joint needs `axis2`, its second axis, perpendicular to `axis`"
                        .into(),
                ));
            }
            (JointKind::Universal, Some(a2)) => {
                let (a, b) = (v3(j.axis), v3(a2));
                let (la, lb) = (a.norm(), b.norm());
                if !(lb.is_finite() && lb > 1e-12) {
                    return Err(joint_err(
                        i,
                        Some("axis2"),
                        format!("the second axis has zero length: {a2:?}"),
                    ));
                }
                if la > 1e-12 && (a.dot(&b) / (la * lb)).abs() > 1e-9 {
                    return Err(joint_err(
                        i,
                        Some("axis2"),
                        format!(
                            "`axis2` {a2:?} must be perpendicular to `axis` {:?}",
                            j.axis
                        ),
                    ));
                }
                b / lb
            }
            (_, Some(_)) => {
                return Err(joint_err(
                    i,
                    Some("axis2"),
                    format!(
                        "only Universal joints take `axis2`; this one is {:?}",
                        j.kind
                    ),
                ));
            }
            (_, None) => V3::zeros(),
        };
        axis2s.push(a2);
        let (pb, pf) = resolve(i, "parent", &j.parent)?;
        let (cb, cf) = resolve(i, "child", &j.child)?;
        if pb == cb {
            return Err(joint_err(
                i,
                Some("child"),
                format!("connects body `{}` to itself", bodies[pb].name),
            ));
        }
        let axis = v3(j.axis);
        let len = axis.norm();
        if has_axis(j.kind) && !(len.is_finite() && len > 1e-12) {
            return Err(joint_err(
                i,
                Some("axis"),
                format!("the joint axis has zero length: {:?}", j.axis),
            ));
        }
        if let Some((lo, hi)) = j.limits
            && !(lo.is_finite() && hi.is_finite() && lo < hi)
        {
            return Err(joint_err(
                i,
                Some("limits"),
                format!("limits must be finite with lower < upper, got ({lo}, {hi})"),
            ));
        }
        for (v, f) in [
            (j.spring, "spring"),
            (j.damping, "damping"),
            (j.armature, "armature"),
            (j.stop.0, "stop"),
            (j.stop.1, "stop"),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(joint_err(
                    i,
                    Some(f),
                    format!("`{f}` must be finite and non-negative, got {v}"),
                ));
            }
        }
        if !j.rest.is_finite()
            || !j.initial_velocity.is_finite()
            || j.initial.is_some_and(|v| !v.is_finite())
        {
            return Err(joint_err(
                i,
                None,
                "rest, initial and initial_velocity must be finite".into(),
            ));
        }
        if !has_coord(j.kind) && j.actuation != Actuation::Passive {
            return Err(joint_err(
                i,
                Some("actuation"),
                "a fixed joint cannot be actuated".into(),
            ));
        }
        joints.push(Joint {
            name: j.name.clone(),
            kind: j.kind,
            parent: pb,
            pf,
            child: cb,
            cf,
            axis: if len > 0.0 { axis / len } else { V3::z() },
            reversed: false,
            limits: j.limits,
            stop: j.stop,
            spring: j.spring,
            rest: j.rest,
            damping: j.damping,
            armature: j.armature,
            initial: j.initial,
            initial_velocity: j.initial_velocity,
            actuation: j.actuation,
            coord: None,
            cut: None,
            at: sp.of("joints", i, None),
            ab: V3::zeros(),
            e: M3::identity(),
            e_id: true,
            ab_axis: None,
        });
    }
    // Spanning tree: actuated and driven joints first, then the other one-coordinate joints, then the
    // compound ones (a loop closed at a ball joint takes three rows and no coordinates), joints marked `cut`
    // last, else file order.
    let nb = bodies.len();
    let mut order: Vec<usize> = (0..joints.len()).collect();
    order.sort_by_key(|&i| {
        let j = &spec.joints[i];
        let pri = if j.cut {
            3
        } else if j.actuation != Actuation::Passive {
            0
        } else if is_compound(j.kind) {
            2
        } else {
            1
        };
        (pri, i)
    });
    let mut uf: Vec<usize> = (0..nb).collect();
    fn find(uf: &mut [usize], mut a: usize) -> usize {
        while uf[a] != a {
            uf[a] = uf[uf[a]];
            a = uf[a];
        }
        a
    }
    let mut in_tree = vec![false; joints.len()];
    for &i in &order {
        let (a, b) = (
            find(&mut uf, joints[i].parent),
            find(&mut uf, joints[i].child),
        );
        if a != b {
            uf[a] = b;
            in_tree[i] = true;
        }
    }
    // Compound joints in the tree become chains of primitives through massless bodies, in place (so joint
    // outputs keep file order); `spec_of` maps each compiled joint back to its entry in the file.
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
    let Expanded {
        joints,
        in_tree,
        spec_of,
        gimbal_parts,
    } = expand_compound(joints, in_tree, &axis2s, &part_initials, &mut bodies);
    let axis2s_c: Vec<V3> = spec_of.iter().map(|&i| axis2s[i]).collect();
    let joint_err = |i: usize, field: Option<&str>, msg: String| joint_err(spec_of[i], field, msg);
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
    let nb = bodies.len();
    let mut joints = joints;
    // Orient the tree from the ground (breadth first).
    let mut body_joint = vec![usize::MAX; nb];
    let mut seen = vec![false; nb];
    seen[0] = true;
    let mut tree_order = Vec::new();
    let mut frontier = vec![0usize];
    while !frontier.is_empty() {
        let mut next = Vec::new();
        for &b in &frontier {
            for i in 0..joints.len() {
                if !in_tree[i] || body_joint.contains(&i) {
                    continue;
                }
                let j = &mut joints[i];
                let other = if j.parent == b {
                    j.child
                } else if j.child == b {
                    // Run the joint the other way: swap frames, negate the axis (same coordinate).
                    std::mem::swap(&mut j.parent, &mut j.child);
                    std::mem::swap(&mut j.pf, &mut j.cf);
                    j.axis = -j.axis;
                    j.reversed = true;
                    j.parent = b;
                    j.child
                } else {
                    continue;
                };
                if seen[other] {
                    continue;
                }
                seen[other] = true;
                body_joint[other] = i;
                tree_order.push(i);
                next.push(other);
            }
        }
        frontier = next;
    }
    if let Some(b) = (1..nb).find(|&b| !seen[b]) {
        return Err(body_err(
            b - 1,
            Some("name"),
            "is not connected to the ground by any chain of joints".into(),
        ));
    }
    // Constant parts of each joint's transform, in its tree orientation.
    for j in &mut joints {
        j.ab = j.pf.r * j.axis;
        j.e = j.pf.r * j.cf.r.transpose();
        j.e_id = (j.e - M3::identity()).abs().max() == 0.0;
        j.ab_axis = (0..3).find_map(|i| {
            let sgn = j.ab[i];
            let others_zero = (0..3).all(|c| c == i || j.ab[c] == 0.0);
            (others_zero && sgn.abs() == 1.0).then_some((i, sgn))
        });
    }
    // Coordinates and paths.
    let mut coord_joint = Vec::new();
    let mut path = vec![Vec::new(); nb];
    for &i in &tree_order {
        let (p, c) = (joints[i].parent, joints[i].child);
        let mut pth = path[p].clone();
        if has_coord(joints[i].kind) {
            joints[i].coord = Some(coord_joint.len());
            pth.push(coord_joint.len());
            coord_joint.push(i);
        }
        path[c] = pth;
    }
    // Cut joints and their rows.
    let mut cuts = Vec::new();
    let mut rows = Vec::new();
    let mut cut_rows = Vec::new();
    let mut cut_coord = Vec::new();
    for i in 0..joints.len() {
        if in_tree[i] {
            continue;
        }
        let ci = cuts.len();
        joints[i].cut = Some(ci);
        if joints[i].armature > 0.0 {
            return Err(joint_err(
                i,
                Some("armature"),
                "closes a loop (cut joint): armature needs a tree joint; mark another joint `cut: true`".into(),
            ));
        }
        cuts.push(i);
        let j = &joints[i];
        let (pp, cp) = (j.pf.p, j.cf.p);
        let a_p = j.pf.r * j.axis; // axis in parent-body coordinates
        let a_c = j.cf.r * j.axis; // the same axis carried by the child frame
        let (u1, u2) = perp_basis(&j.axis);
        let (u1p, u2p) = (j.pf.r * u1, j.pf.r * u2);
        let u1c = j.cf.r * u1;
        let row = |kind| Row {
            kind,
            cut: ci,
            parent: j.parent,
            child: j.child,
            pp,
            cp,
        };
        let start = rows.len();
        match j.kind {
            JointKind::Revolute => {
                for k in 0..3 {
                    rows.push(row(RowKind::Point(k)));
                }
                rows.push(row(RowKind::Dot { u: u1p, w: a_c }));
                rows.push(row(RowKind::Dot { u: u2p, w: a_c }));
                cut_coord.push(Some(row(RowKind::Angle {
                    e: a_p,
                    x: u1p,
                    xc: u1c,
                })));
            }
            JointKind::Prismatic => {
                rows.push(row(RowKind::Perp { u: u1p }));
                rows.push(row(RowKind::Perp { u: u2p }));
                rows.push(row(RowKind::Dot { u: u1p, w: a_c }));
                rows.push(row(RowKind::Dot { u: u2p, w: a_c }));
                rows.push(row(RowKind::Dot { u: u2p, w: u1c }));
                cut_coord.push(Some(row(RowKind::Perp { u: a_p })));
            }
            JointKind::Spherical => {
                // The two frame origins coincide; nothing else is held.
                for k in 0..3 {
                    rows.push(row(RowKind::Point(k)));
                }
                cut_coord.push(None);
            }
            JointKind::Universal => {
                // A common point, and the child's second axis stays perpendicular to the first.
                for k in 0..3 {
                    rows.push(row(RowKind::Point(k)));
                }
                rows.push(row(RowKind::Dot {
                    u: a_p,
                    w: j.cf.r * axis2s_c[i],
                }));
                cut_coord.push(None);
            }
            JointKind::Cylindrical => {
                // The child's origin stays on the axis line, and the axes stay parallel.
                rows.push(row(RowKind::Perp { u: u1p }));
                rows.push(row(RowKind::Perp { u: u2p }));
                rows.push(row(RowKind::Dot { u: u1p, w: a_c }));
                rows.push(row(RowKind::Dot { u: u2p, w: a_c }));
                cut_coord.push(None);
            }
            JointKind::Planar => {
                // The child's origin stays in the plane, and the normals stay parallel.
                rows.push(row(RowKind::Perp { u: a_p }));
                rows.push(row(RowKind::Dot { u: u1p, w: a_c }));
                rows.push(row(RowKind::Dot { u: u2p, w: a_c }));
                cut_coord.push(None);
            }
            JointKind::Fixed => {
                for k in 0..3 {
                    rows.push(row(RowKind::Point(k)));
                }
                let (x, y, z) = (j.pf.r * V3::x(), j.pf.r * V3::y(), j.pf.r * V3::z());
                let (xc, yc, zc) = (j.cf.r * V3::x(), j.cf.r * V3::y(), j.cf.r * V3::z());
                rows.push(row(RowKind::Dot { u: y, w: zc }));
                rows.push(row(RowKind::Dot { u: z, w: xc }));
                rows.push(row(RowKind::Dot { u: x, w: yc }));
                cut_coord.push(None);
            }
        }
        cut_rows.push((start, rows.len()));
    }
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
    let mut mech = Mechanism {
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
    assemble(&mut mech)?;
    partition(&mut mech, &|i, f, m| joint_err(i, f, m))?;
    initial_rates(&mut mech)?;
    fixed_axes(&mut mech);
    pivot_order(&mut mech);
    Ok(mech)
}

/// The pivot order of the dependent block at the assembled configuration ([`Mechanism`]'s `pivots`): that
/// of partial pivoting there, found with the order unset.
fn pivot_order(m: &mut Mechanism) {
    let r = m.sel_rows.len();
    if r == 0 {
        return;
    }
    let mut d = Data::new(m);
    let (u, v): (Vec<f64>, Vec<f64>) = (
        m.ind.iter().map(|&k| m.q0[k]).collect(),
        m.dep.iter().map(|&k| m.q0[k]).collect(),
    );
    if m.solve_positions(&mut d, &u, &v).is_ok() {
        let piv = d.piv[..r].to_vec();
        m.pivots = Some((crate::linalg::pivot_order(&piv), piv));
    }
}

/// Finds the bodies that turn about one fixed world direction ([`Mechanism`]'s `fixed_axis`), at the
/// assembled configuration. The first revolute coordinate on a body's path has a constant world axis `e`
/// (only translations and constant transforms come before it). If every later one has its axis along `e`
/// there, it has it everywhere: the rotations before it are about `e`, and they leave `e` where it is.
fn fixed_axes(m: &mut Mechanism) {
    let mut d = Data::new(m);
    d.q[..m.n_coords()].copy_from_slice(&m.q0);
    m.fk(&mut d);
    let axes = (0..m.bodies.len())
        .map(|b| {
            let mut turns = m.path[b].iter().filter(|&&k| m.revolute[k]);
            let e = d.z[*turns.next()?].normalize();
            if !turns.all(|&k| d.z[k].cross(&e).norm() <= 1e-12 * d.z[k].norm()) {
                return None;
            }
            let eb = d.rot[b].tr_mul(&e);
            Some((e, eb.dot(&(m.bodies[b].inertia * eb))))
        })
        .collect::<Vec<_>>();
    m.turns_inertia_freely = (0..m.bodies.len())
        .map(|b| m.turns_inertia[b] && axes[b].is_none())
        .collect();
    m.any_turns_inertia_freely = m.turns_inertia_freely.iter().any(|&t| t);
    m.fixed_axis = axes;
}

/// Replaces each compound joint of the spanning tree by its chain of primitives (see
/// [`crate::model::primitives`]): `name.1`, `name.2`, ... through massless bodies `name.link1`, ... (a body
/// name with a `.` cannot collide with a file's). Every frame of the chain coincides with the joint's parent
/// frame at zero coordinates, so each primitive's axis keeps the coordinates it has there. The parts take the
/// joint's `initials` and `initial_velocities`.
fn expand_compound(
    joints: Vec<Joint>,
    in_tree: Vec<bool>,
    axis2s: &[V3],
    part_initials: &[PartInitials],
    bodies: &mut Vec<Body>,
) -> Expanded {
    let origin = Frame {
        r: M3::identity(),
        p: V3::zeros(),
    };
    let mut out = Vec::with_capacity(joints.len());
    let mut tree = Vec::with_capacity(joints.len());
    let mut spec_of = Vec::with_capacity(joints.len());
    let mut gimbal_parts = Vec::new();
    for (i, j) in joints.into_iter().enumerate() {
        if !(in_tree[i] && is_compound(j.kind)) {
            out.push(j);
            tree.push(in_tree[i]);
            spec_of.push(i);
            continue;
        }
        let parts = primitives(j.kind, j.axis, axis2s[i]);
        let last = parts.len() - 1;
        let (mut pb, mut pf) = (j.parent, j.pf);
        for (k, (kind, axis)) in parts.into_iter().enumerate() {
            let (cb, cf) = if k == last {
                (j.child, j.cf)
            } else {
                bodies.push(Body {
                    name: format!("{}.link{}", j.name, k + 1),
                    mass: 0.0,
                    com: V3::zeros(),
                    inertia: M3::zeros(),
                    frames: vec![("origin".to_string(), origin)],
                    geometry: Vec::new(),
                });
                (bodies.len() - 1, origin)
            };
            if j.kind == JointKind::Spherical && k == 1 {
                gimbal_parts.push(out.len());
            }
            // Every link's frame has the parent frame's orientation at zero, so the axis, given in the parent
            // frame, has the same coordinates in each link's frame.
            out.push(Joint {
                name: format!("{}.{}", j.name, k + 1),
                kind,
                parent: pb,
                pf,
                child: cb,
                cf,
                axis,
                initial: part_initials[i].0.as_ref().map(|v| v[k]),
                initial_velocity: part_initials[i].1.as_ref().map_or(0.0, |v| v[k]),
                ..j.clone()
            });
            tree.push(true);
            spec_of.push(i);
            (pb, pf) = (cb, origin);
        }
    }
    Expanded {
        joints: out,
        in_tree: tree,
        spec_of,
        gimbal_parts,
    }
}

/// A compound joint's `initials` and `initial_velocities`, checked.
type PartInitials = (Option<Vec<f64>>, Option<Vec<f64>>);

/// The joints after [`expand_compound`].
struct Expanded {
    joints: Vec<Joint>,
    /// Whether each joint is in the spanning tree.
    in_tree: Vec<bool>,
    /// Each joint's index in the file.
    spec_of: Vec<usize>,
    /// The middle rotations of ball joints (their gimbals' singularity is where these reach ±90°).
    gimbal_parts: Vec<usize>,
}

fn check_inertia(i: &M3) -> Result<(), String> {
    if i.iter().any(|v| !v.is_finite()) {
        return Err("inertia must be finite".into());
    }
    let scale = i.abs().max().max(1e-300);
    if (i - i.transpose()).abs().max() > 1e-9 * scale {
        return Err(format!("inertia tensor is not symmetric: {i}"));
    }
    let e = SymmetricEigen::new(*i).eigenvalues;
    let (a, b, c) = (e[0], e[1], e[2]);
    if a <= 0.0 || b <= 0.0 || c <= 0.0 {
        return Err(format!(
            "inertia tensor is not positive definite (principal moments {a:e}, {b:e}, {c:e})"
        ));
    }
    let tol = 1e-9 * (a + b + c);
    if a + b < c - tol || a + c < b - tol || b + c < a - tol {
        return Err(format!(
            "principal moments {a:e}, {b:e}, {c:e} violate the triangle inequality (no rigid body has them)"
        ));
    }
    Ok(())
}

/// Damped least squares (Levenberg–Marquardt) on all constraint rows, holding the actuated and driven
/// coordinates at their initial values; passive coordinates start at theirs (the branch hint).
fn assemble(m: &mut Mechanism) -> Result<(), MechError> {
    let n = m.n_coords();
    let nr = m.rows.len();
    if nr == 0 {
        return Ok(());
    }
    let held: Vec<bool> = m
        .coord_joint
        .iter()
        .map(|&j| m.joints[j].actuation != Actuation::Passive && m.joints[j].initial.is_some())
        .collect();
    let free: Vec<usize> = (0..n).filter(|&k| !held[k]).collect();
    let mut d = Data::new(m);
    let mut q = m.q0.clone();
    let scale = |m: &Mechanism, r: usize| match m.rows[r].kind {
        RowKind::Point(_) | RowKind::Perp { .. } => 1.0 / m.char_len,
        _ => 1.0,
    };
    let cost = |m: &Mechanism, d: &mut Data, q: &[f64]| {
        d.q.copy_from_slice(q);
        m.fk(d);
        m.phi_all(d);
        (0..nr)
            .map(|r| (d.phi[r] * scale(m, r)).powi(2))
            .sum::<f64>()
    };
    let mut f = cost(m, &mut d, &q);
    let mut mu = 1e-3;
    let nf = free.len();
    for _ in 0..500 {
        if f.sqrt() < 1e-14 {
            break;
        }
        d.q.copy_from_slice(&q);
        m.fk(&mut d);
        m.jacobian_all(&mut d);
        m.phi_all(&mut d);
        // Normal equations on the free columns.
        let mut a = DMatrix::<f64>::zeros(nf, nf);
        let mut g = nalgebra::DVector::<f64>::zeros(nf);
        for r in 0..nr {
            let s = scale(m, r);
            for (ai, &ci) in free.iter().enumerate() {
                let ji = d.jac[r * n + ci] * s;
                g[ai] += ji * d.phi[r] * s;
                for (bi, &cj) in free.iter().enumerate() {
                    a[(ai, bi)] += ji * d.jac[r * n + cj] * s;
                }
            }
        }
        let mut improved = false;
        for _ in 0..30 {
            let mut am = a.clone();
            for i in 0..nf {
                am[(i, i)] += mu * (1.0 + a[(i, i)]);
            }
            let Some(step) = am.lu().solve(&(-&g)) else {
                mu *= 10.0;
                continue;
            };
            let mut qn = q.clone();
            for (ai, &ci) in free.iter().enumerate() {
                qn[ci] += step[ai];
            }
            let fnew = cost(m, &mut d, &qn);
            if fnew < f {
                q = qn;
                f = fnew;
                mu = (mu * 0.2).max(1e-15);
                improved = true;
                break;
            }
            mu *= 10.0;
        }
        if !improved {
            break;
        }
    }
    // Report the loop with the largest residual if not closed.
    d.q.copy_from_slice(&q);
    m.fk(&mut d);
    m.phi_all(&mut d);
    let mut worst = (0.0, 0usize);
    for (ci, &(a, b)) in m.cut_rows.iter().enumerate() {
        let r: f64 = (a..b).map(|r| d.phi[r].abs()).fold(0.0, f64::max);
        if r > worst.0 {
            worst = (r, ci);
        }
    }
    if worst.0 > 1e-9 {
        let j = &m.joints[m.cuts[worst.1]];
        return Err(MechError::Assembly {
            at: j.at.clone(),
            joint: j.name.clone(),
            message: format!(
                "the loop stays open by {:.3e} (m or rad) after damped least squares from the initial values; \
                 check the link lengths, the initial values of the driven joints and the branch hints",
                worst.0
            ),
        });
    }
    // An axis that closed the wrong way round (anti-parallel) is an assembly on the wrong branch.
    for (ci, &jc) in m.cuts.iter().enumerate() {
        let j = &m.joints[jc];
        if has_coord(j.kind) || matches!(j.kind, JointKind::Cylindrical | JointKind::Planar) {
            let ap = d.rot[j.parent] * (j.pf.r * j.axis);
            let ac = d.rot[j.child] * (j.cf.r * j.axis);
            if ap.dot(&ac) < 0.0 {
                return Err(MechError::Assembly {
                    at: j.at.clone(),
                    joint: j.name.clone(),
                    message: format!(
                        "the loop closed with the joint axes anti-parallel (cut {ci}); change the initial values"
                    ),
                });
            }
        }
    }
    m.q0 = q;
    Ok(())
}

/// Rank-revealing selection of independent constraint rows and of the dependent coordinates.
fn partition(
    m: &mut Mechanism,
    joint_err: &dyn Fn(usize, Option<&str>, String) -> MechError,
) -> Result<(), MechError> {
    let n = m.n_coords();
    let nr = m.rows.len();
    let mut d = Data::new(m);
    d.q.copy_from_slice(&m.q0);
    m.fk(&mut d);
    m.jacobian_all(&mut d);
    let mut js = DMatrix::<f64>::zeros(nr, n);
    for r in 0..nr {
        let s = match m.rows[r].kind {
            RowKind::Point(_) | RowKind::Perp { .. } => 1.0 / m.char_len,
            _ => 1.0,
        };
        for c in 0..n {
            js[(r, c)] = d.jac[r * n + c] * s;
        }
    }
    let sv = if nr > 0 && n > 0 {
        let mut s: Vec<f64> = js
            .clone()
            .svd(false, false)
            .singular_values
            .iter()
            .copied()
            .collect();
        s.sort_by(|a, b| b.total_cmp(a));
        s
    } else {
        Vec::new()
    };
    let smax = sv.first().copied().unwrap_or(0.0);
    // Relative to the largest singular value, but never below 1e-9 of the unit scale of the scaled rows:
    // rows that all hold identically (a joint closing a loop in parallel with the same joint in the tree)
    // leave only rounding, which is no rank.
    let tol = 1e-9 * smax.max(1.0) * (nr.max(n) as f64);
    let rank = sv.iter().filter(|&&s| s > tol).count();
    // Rows: greedy Gram–Schmidt with pivoting on the largest remaining norm.
    let mut basis: Vec<nalgebra::DVector<f64>> = Vec::new();
    let mut sel = Vec::new();
    let mut left: Vec<usize> = (0..nr).collect();
    while sel.len() < rank {
        let mut best = (0.0, usize::MAX, None);
        for (li, &r) in left.iter().enumerate() {
            let mut v = js.row(r).transpose();
            for b in &basis {
                let p = b.dot(&v);
                v -= b * p;
            }
            let nv = v.norm();
            if nv > best.0 {
                best = (nv, li, Some(v));
            }
        }
        let (nv, li, Some(v)) = best else { break };
        if nv <= tol {
            break;
        }
        sel.push(left.remove(li));
        basis.push(v / nv);
    }
    sel.sort_unstable();
    let rank = sel.len();
    // Dependent coordinates: full pivoting on the selected rows, passive coordinates first, then actuated;
    // a motion-driven coordinate is never dependent.
    let class = |k: usize| match m.joints[m.coord_joint[k]].actuation {
        Actuation::Passive => 0,
        Actuation::Force => 1,
        Actuation::Motion => 2,
    };
    let mut a = DMatrix::<f64>::zeros(rank, n);
    for (i, &r) in sel.iter().enumerate() {
        a.set_row(i, &js.row(r));
    }
    let mut used_row = vec![false; rank];
    let mut dep = Vec::new();
    for _ in 0..rank {
        let mut chosen = None;
        for cls in 0..2 {
            let mut best = (tol, None);
            for c in (0..n).filter(|&c| class(c) == cls && !dep.contains(&c)) {
                for r in (0..rank).filter(|&r| !used_row[r]) {
                    if a[(r, c)].abs() > best.0 {
                        best = (a[(r, c)].abs(), Some((r, c)));
                    }
                }
            }
            if best.1.is_some() {
                chosen = best.1;
                break;
            }
        }
        let Some((pr, pc)) = chosen else {
            let j = m.driven.first().copied().unwrap_or(0);
            return Err(joint_err(
                j,
                Some("actuation"),
                "the motion-driven joints over-determine the mechanism: the loops leave them no freedom".into(),
            ));
        };
        used_row[pr] = true;
        dep.push(pc);
        let piv = a[(pr, pc)];
        for r in 0..rank {
            if r != pr {
                let f = a[(r, pc)] / piv;
                if f != 0.0 {
                    for c in 0..n {
                        a[(r, c)] -= f * a[(pr, c)];
                    }
                }
            }
        }
    }
    // Columns that one cut joint's rows reach come first, cut by cut (the rows' order), then the ones several
    // reach: an arrowhead. Partial pivoting then keeps the zeros of each cut's rows in the other cuts'
    // columns, and the LU skips the rows they leave untouched.
    let reached = |k: usize| {
        let mut cuts = sel
            .iter()
            .map(|&r| &m.rows[r])
            .filter(|row| m.path[row.parent].contains(&k) || m.path[row.child].contains(&k))
            .map(|row| row.cut);
        let first = cuts.next();
        (cuts.any(|c| Some(c) != first), first)
    };
    dep.sort_unstable_by_key(|&k| (reached(k), k));
    let mut ind: Vec<usize> = (0..n)
        .filter(|k| !dep.contains(k) && class(*k) != 2)
        .collect();
    let n_free = ind.len();
    ind.extend((0..n).filter(|&k| !dep.contains(&k) && class(k) == 2));
    m.sel_runs = Vec::new();
    let mut start = 0;
    for i in 1..=sel.len() {
        if i == sel.len() || m.rows[sel[i]].cut != m.rows[sel[start]].cut {
            m.sel_runs.push(start..i);
            start = i;
        }
    }
    m.sel_rows = sel;
    m.dep_slot = vec![usize::MAX; n];
    for (i, &k) in dep.iter().enumerate() {
        m.dep_slot[k] = i;
    }
    m.jcol = vec![0; n];
    for (c, &k) in dep.iter().chain(&ind).enumerate() {
        m.jcol[k] = c;
    }
    m.unit_col = (0..m.bodies.len())
        .map(|b| match m.path[b][..] {
            [k] if !m.revolute[k] => ind[..n_free].iter().position(|&i| i == k),
            _ => None,
        })
        .collect();
    m.dep = dep;
    m.ind = ind;
    m.n_free = n_free;
    m.singular_values = sv;
    Ok(())
}

/// Initial rates: the independent coordinates' `initial_velocity`, the dependent ones from the constraints.
fn initial_rates(m: &mut Mechanism) -> Result<(), MechError> {
    let n = m.n_coords();
    let mut d = Data::new(m);
    let mut u = vec![0.0; m.ind.len()];
    let mut ud = vec![0.0; m.ind.len()];
    for (i, &k) in m.ind.iter().enumerate() {
        u[i] = m.q0[k];
        ud[i] = m.joints[m.coord_joint[k]].initial_velocity;
    }
    let guess: Vec<f64> = m.dep.iter().map(|&k| m.q0[k]).collect();
    m.solve_state(&mut d, &u, &ud, &guess)?;
    m.qd0 = d.qd[..n].to_vec();
    Ok(())
}
