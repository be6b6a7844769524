//! The checks of a mechanism description, each error naming the body or joint and its place in the file:
//! gravity, bodies (names, masses, inertias, frames) and joints (names, bodies and frames, axes, limits,
//! springs, compound joints' per-part values).

use nalgebra::SymmetricEigen;

use super::{Locate, PartInitials, finite3, v3};
use crate::error::{Location, MechError};
use crate::model::{Body, Frame, Joint, M3, V3, has_axis, has_coord, is_compound, primitives, rpy};
use crate::spec::{Actuation, Geometry, JointKind, MechanismSpec};

/// Refuses a gravity vector that is not finite.
pub(super) fn check_gravity(spec: &MechanismSpec, at: &Locate<'_>) -> Result<(), MechError> {
    if !finite3(&spec.gravity) {
        return Err(MechError::Invalid {
            at: Location {
                path: at.sp.path.clone(),
                line: 0,
                col: 0,
            },
            what: "gravity".into(),
            message: format!("must be finite, got {:?}", spec.gravity),
        });
    }
    Ok(())
}

/// The bodies, ground first with its frames, each checked: name, mass, centre of mass, inertia, frames.
pub(super) fn check_bodies(spec: &MechanismSpec, at: &Locate<'_>) -> Result<Vec<Body>, MechError> {
    let body_err = |i: usize, field: Option<&str>, msg: String| at.body(i, field, msg);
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
                    path: at.sp.path.clone(),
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
        for (k, g) in b.geometry.iter().enumerate() {
            check_geometry(g)
                .map_err(|m| body_err(i, Some("geometry"), format!("shape {k}: {m}")))?;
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
    Ok(bodies)
}

/// The joints as written, before the spanning tree: each one's bodies and frames resolved, its axis
/// normalised and its values checked; with each one's second axis (Universal joints) and per-part
/// initial values (compound joints).
pub(super) struct CheckedJoints {
    pub joints: Vec<Joint>,
    pub axis2s: Vec<V3>,
    pub part_initials: Vec<PartInitials>,
}

/// Checks every joint of the file against the bodies.
pub(super) fn check_joints(
    spec: &MechanismSpec,
    at: &Locate<'_>,
    bodies: &[Body],
) -> Result<CheckedJoints, MechError> {
    let joint_err = |i: usize, field: Option<&str>, msg: String| at.joint(i, field, msg);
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
            at: at.sp.of("joints", i, None),
            ab: V3::zeros(),
            e: M3::identity(),
            e_id: true,
            ab_axis: None,
        });
    }
    Ok(CheckedJoints {
        joints,
        axis2s,
        part_initials,
    })
}

/// Refuses a shape that cannot be drawn: a size or radius that is not finite and positive, a point or
/// centre that is not finite, a cylinder of zero length, an empty point cloud (checked when the mechanism
/// is loaded, not when its animation is written).
fn check_geometry(g: &Geometry) -> Result<(), String> {
    let finite = |p: &[f64; 3]| p.iter().all(|x| x.is_finite());
    let positive = |x: f64| x.is_finite() && x > 0.0;
    match g {
        Geometry::Box { size, center } => {
            if !size.iter().all(|&x| positive(x)) {
                return Err(format!(
                    "a box needs finite, positive edge lengths, got {size:?}"
                ));
            }
            if !finite(center) {
                return Err(format!("the box's centre must be finite, got {center:?}"));
            }
        }
        Geometry::Cylinder { radius, from, to } => {
            if !positive(*radius) {
                return Err(format!(
                    "a cylinder needs a finite, positive radius, got {radius}"
                ));
            }
            if !finite(from) || !finite(to) || from == to {
                return Err(format!(
                    "a cylinder needs two different finite end points, got {from:?} and {to:?}"
                ));
            }
        }
        Geometry::Sphere { radius, center } => {
            if !positive(*radius) {
                return Err(format!(
                    "a sphere needs a finite, positive radius, got {radius}"
                ));
            }
            if !finite(center) {
                return Err(format!(
                    "the sphere's centre must be finite, got {center:?}"
                ));
            }
        }
        Geometry::Points(points) => {
            if points.is_empty() {
                return Err("a point cloud needs at least one point".into());
            }
            if let Some(p) = points.iter().find(|p| !finite(p)) {
                return Err(format!("every point must be finite, got {p:?}"));
            }
        }
    }
    Ok(())
}

/// Refuses an inertia matrix that is not finite, symmetric and positive definite, or whose principal
/// moments break the triangle inequality.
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
