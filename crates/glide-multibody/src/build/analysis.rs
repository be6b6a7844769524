//! The analysis of an assembled topology: assembly onto the loop equations (Levenberg–Marquardt), the
//! rank-revealing choice of independent rows and dependent coordinates, initial rates, the bodies that turn
//! about a fixed axis, and the kept pivot order of the dependent block.

use nalgebra::DMatrix;

use crate::data::Data;
use crate::error::MechError;
use crate::model::{Mechanism, RowKind, has_coord};
use crate::spec::{Actuation, JointKind};

/// The pivot order of the dependent block at the assembled configuration ([`Mechanism`]'s `pivots`): that
/// of partial pivoting there, found with the order unset.
pub(super) fn pivot_order(m: &mut Mechanism) {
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
pub(super) fn fixed_axes(m: &mut Mechanism) {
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

/// Damped least squares (Levenberg–Marquardt) on all constraint rows, holding the actuated and driven
/// coordinates at their initial values; passive coordinates start at theirs (the branch hint).
pub(super) fn assemble(m: &mut Mechanism) -> Result<(), MechError> {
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
pub(super) fn partition(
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
pub(super) fn initial_rates(m: &mut Mechanism) -> Result<(), MechError> {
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
