//! The topology of a mechanism: the spanning tree and its cut joints, compound joints expanded into
//! chains of primitives, the tree oriented from the ground, each joint's constant transform, the
//! coordinates and their paths, and the constraint rows of the cut joints.

use super::PartInitials;
use crate::error::MechError;
use crate::model::{
    Body, Frame, Joint, M3, Row, RowKind, V3, has_coord, is_compound, perp_basis, primitives,
};
use crate::spec::{Actuation, JointKind, MechanismSpec};

/// Which joints form the spanning tree: actuated and driven joints first, then the other one-coordinate
/// joints, then the compound ones (a loop closed at a ball joint takes three rows and no coordinates),
/// joints marked `cut` last, else file order (union–find over the bodies).
pub(super) fn spanning_tree(spec: &MechanismSpec, joints: &[Joint], nb: usize) -> Vec<bool> {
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
    in_tree
}

/// Orients the tree from the ground, breadth first: a joint met from its child runs the other way
/// (frames swapped, axis negated). Gives the tree joints in that order, or the first body (index among
/// all bodies) that no chain of joints connects to the ground.
pub(super) fn orient_tree(
    joints: &mut [Joint],
    in_tree: &[bool],
    nb: usize,
) -> Result<Vec<usize>, usize> {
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
    match (1..nb).find(|&b| !seen[b]) {
        Some(b) => Err(b),
        None => Ok(tree_order),
    }
}

/// Each joint's constant transform parts in its tree orientation: the axis in the parent body, the
/// rotation from child to parent frame, and whether they are the identity or a unit axis.
pub(super) fn constant_transforms(joints: &mut [Joint]) {
    for j in joints.iter_mut() {
        j.ab = j.pf.r * j.axis;
        j.e = j.pf.r * j.cf.r.transpose();
        j.e_id = (j.e - M3::identity()).abs().max() == 0.0;
        j.ab_axis = (0..3).find_map(|i| {
            let sgn = j.ab[i];
            let others_zero = (0..3).all(|c| c == i || j.ab[c] == 0.0);
            (others_zero && sgn.abs() == 1.0).then_some((i, sgn))
        });
    }
}

/// The coordinates (one per tree joint that has one, in tree order, each joint's `coord` set) and each
/// body's path: the coordinates between it and the ground.
pub(super) fn coordinates(
    joints: &mut [Joint],
    tree_order: &[usize],
    nb: usize,
) -> (Vec<usize>, Vec<Vec<usize>>) {
    let mut coord_joint = Vec::new();
    let mut path = vec![Vec::new(); nb];
    for &i in tree_order {
        let (p, c) = (joints[i].parent, joints[i].child);
        let mut pth = path[p].clone();
        if has_coord(joints[i].kind) {
            joints[i].coord = Some(coord_joint.len());
            pth.push(coord_joint.len());
            coord_joint.push(i);
        }
        path[c] = pth;
    }
    (coord_joint, path)
}

/// The cut joints and their constraint rows: each cut's rows (a range of `rows`), and the row that
/// measures its coordinate if it has one (for its position output).
pub(super) struct Cuts {
    pub cuts: Vec<usize>,
    pub rows: Vec<Row>,
    pub cut_rows: Vec<(usize, usize)>,
    pub cut_coord: Vec<Option<Row>>,
}

/// The rows of every joint not in the tree, by its kind; a cut joint with armature is refused.
pub(super) fn cut_rows(
    joints: &mut [Joint],
    in_tree: &[bool],
    axis2s: &[V3],
    joint_err: &dyn Fn(usize, Option<&str>, String) -> MechError,
) -> Result<Cuts, MechError> {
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
                    w: j.cf.r * axis2s[i],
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
    Ok(Cuts {
        cuts,
        rows,
        cut_rows,
        cut_coord,
    })
}

/// Replaces each compound joint of the spanning tree by its chain of primitives (see
/// [`crate::model::primitives`]): `name.1`, `name.2`, ... through massless bodies `name.link1`, ... (a body
/// name with a `.` cannot collide with a file's). Every frame of the chain coincides with the joint's parent
/// frame at zero coordinates, so each primitive's axis keeps the coordinates it has there. The parts take the
/// joint's `initials` and `initial_velocities`.
pub(super) fn expand_compound(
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

/// The joints after [`expand_compound`].
pub(super) struct Expanded {
    pub joints: Vec<Joint>,
    /// Whether each joint is in the spanning tree.
    pub in_tree: Vec<bool>,
    /// Each joint's index in the file.
    pub spec_of: Vec<usize>,
    /// The middle rotations of ball joints (their gimbals' singularity is where these reach ±90°).
    pub gimbal_parts: Vec<usize>,
}
