//! Per-evaluation buffers ([`Data`], like MuJoCo's mjData) and the tree kinematics: body poses, velocities
//! and accelerations in world coordinates, constraint values, Jacobians and velocity-product terms, and the
//! Newton solve of the loop-closure equations for the dependent coordinates.

use crate::error::MechError;
use crate::linalg;
use crate::model::{M3, Mechanism, Row, RowKind, V3};
use crate::spec::JointKind;

/// Everything that changes during an evaluation, sized for one mechanism. Reused across evaluations: the
/// dynamics allocates nothing.
#[derive(Clone, Debug)]
pub struct Data {
    /// Tree coordinates.
    pub q: Vec<f64>,
    /// Their rates.
    pub qd: Vec<f64>,
    /// Their accelerations (after [`Mechanism::forward_dynamics`]).
    pub qdd: Vec<f64>,
    /// Body orientations (world).
    pub rot: Vec<M3>,
    /// Body frame origins (world).
    pub pos: Vec<V3>,
    /// Body angular velocities (world).
    pub w: Vec<V3>,
    /// Body spatial linear velocities at the world origin.
    pub v0: Vec<V3>,
    /// Body angular accelerations.
    pub al: Vec<V3>,
    /// Body spatial linear accelerations at the world origin.
    pub a0: Vec<V3>,
    /// World axis of each coordinate's joint.
    pub(crate) z: Vec<V3>,
    /// World origin of each coordinate's joint (on the parent).
    pub(crate) o: Vec<V3>,
    /// Constraint values (all rows).
    pub phi: Vec<f64>,
    /// Constraint Jacobian, all rows × coordinates (row-major), when computed.
    pub jac: Vec<f64>,
    /// Selected rows' Jacobian (rank × coordinates), its columns in `Mechanism::jcol` order: `J_V`, then
    /// `J_U`.
    pub(crate) jsel: Vec<f64>,
    /// LU factors of the selected rows' dependent columns.
    pub(crate) lu: Vec<f64>,
    pub(crate) piv: Vec<usize>,
    /// Velocity map `q̇ = N u̇` (coordinates × independent), row-major.
    pub(crate) nmat: Vec<f64>,
    /// Acceleration offset `q̈ = N ü + g`.
    pub(crate) gv: Vec<f64>,
    /// Mass matrix (coordinates², after [`Mechanism::mass_matrix`]).
    pub mass: Vec<f64>,
    /// Bias forces: Coriolis, centrifugal and gravity (`M q̈ + c = Q + Jᵀ λ`; after
    /// [`Mechanism::bias_forces`]).
    pub bias: Vec<f64>,
    /// Applied generalized forces: actuation, springs, dampers, limit stops.
    pub applied: Vec<f64>,
    /// `M N` (coordinates × independent).
    pub(crate) mn: Vec<f64>,
    /// Reduced mass matrix (free × free) and right-hand side.
    pub(crate) red: Vec<f64>,
    pub(crate) rhs: Vec<f64>,
    /// Constraint multipliers (all rows; minimum norm after [`Mechanism::multipliers`]).
    pub lambda: Vec<f64>,
    /// Scratch.
    pub(crate) t1: Vec<f64>,
    pub(crate) t2: Vec<f64>,
    /// Composite or subtree quantities per body.
    pub(crate) cm: Vec<f64>,
    pub(crate) ch: Vec<V3>,
    pub(crate) cj: Vec<M3>,
    pub(crate) fs: Vec<V3>,
    pub(crate) ns: Vec<V3>,
    /// Body inertias about their centres of mass in world axes (after [`Mechanism::world_inertias`]), and
    /// the centres (with the poses).
    pub(crate) iw: Vec<M3>,
    pub(crate) cw: Vec<V3>,
    /// Whether `iw` holds every body's world inertia once (the non-rotating bodies' never change).
    pub(crate) iw_ready: bool,
    /// Velocity columns of a cut joint's two paths (capacity: the longest path).
    pub(crate) colc: Vec<(usize, V3, V3)>,
    pub(crate) colp: Vec<(usize, V3, V3)>,
    /// Sine, cosine and angle of each revolute coordinate at the last forward kinematics, and whether the
    /// next one may start from them (only inside one position solve, so results never depend on history).
    pub(crate) sc: Vec<(f64, f64, f64)>,
    pub(crate) sc_valid: bool,
    /// Multiplier scratch (rank) and the orthonormal null-space basis of `Jᵀ` (rows × rows).
    pub(crate) kap: Vec<f64>,
    pub(crate) nullb: Vec<f64>,
    /// Correction of the dependent coordinates made by the last [`Mechanism::set_state`].
    pub(crate) delta: Vec<f64>,
    /// Per body, the angular and linear (at the world origin) velocity columns of the free independent
    /// coordinates, `nf` per body (the body Jacobians `J_b N` of the projected dynamics).
    /// (Bodies that turn about a fixed axis `e` keep their angular columns as the scalars `o` of
    /// `e o` in `jo` instead; bodies that do not rotate have none.)
    pub(crate) jw: Vec<V3>,
    pub(crate) jv: Vec<V3>,
    pub(crate) jo: Vec<f64>,
    /// Per body, the spatial acceleration the known part of q̈ adds to the velocity-product one.
    pub(crate) dal: Vec<V3>,
    pub(crate) da0: Vec<V3>,
    /// The selected rows' frame points per cut joint (run of `sel_runs`), parent's and child's, and whether
    /// they are those of the current poses ([`Mechanism::fk`] and the pose update clear it; the constraint
    /// values set it, and the Jacobian and the velocity-product terms read them).
    pub(crate) run_pts: Vec<(V3, V3)>,
    pub(crate) pts_ok: bool,
    /// Whether `al`, `a0` hold the velocity-product (q̈ = 0) accelerations of the current velocities
    /// ([`Mechanism::velocities`] computes them; accelerations with q̈ replace them).
    pub(crate) acc0: bool,
    /// Newton iterations of the last position solve.
    pub iterations: usize,
    /// Whether the last position solve met the tight tolerance (a new solve started at its result would
    /// return it unchanged).
    pub tight: bool,
}

impl Data {
    /// Buffers for `m`.
    pub fn new(m: &Mechanism) -> Data {
        let n = m.n_coords();
        let nb = m.bodies.len();
        let nr = m.rows.len();
        let r = m.sel_rows.len().max(1);
        let nd = m.ind.len().max(1);
        let r_sel = m.sel_rows.len();
        let big =
            n.max(nr).max(m.joints.len()).max(1) * 6 + 6 + r_sel * m.ind.len() + r_sel * r_sel;
        Data {
            q: m.q0.clone(),
            qd: vec![0.0; n],
            qdd: vec![0.0; n],
            rot: vec![M3::identity(); nb],
            pos: vec![V3::zeros(); nb],
            w: vec![V3::zeros(); nb],
            v0: vec![V3::zeros(); nb],
            al: vec![V3::zeros(); nb],
            a0: vec![V3::zeros(); nb],
            z: vec![V3::zeros(); n],
            o: vec![V3::zeros(); n],
            phi: vec![0.0; nr],
            jac: vec![0.0; nr * n],
            jsel: vec![0.0; r * n],
            lu: vec![0.0; r * r],
            piv: vec![0; r],
            nmat: {
                // N's rows of the independent coordinates are unit rows; the dependent ones are solved.
                let mut nm = vec![0.0; n * nd];
                for (c, &k) in m.ind.iter().enumerate() {
                    nm[k * nd + c] = 1.0;
                }
                nm
            },
            gv: vec![0.0; n],
            mass: vec![0.0; n * n],
            bias: vec![0.0; n],
            applied: vec![0.0; n],
            mn: vec![0.0; n * nd],
            red: vec![0.0; nd * nd],
            rhs: vec![0.0; nd],
            lambda: vec![0.0; nr],
            t1: vec![0.0; big],
            t2: vec![0.0; big],
            cm: vec![0.0; nb],
            ch: vec![V3::zeros(); nb],
            cj: vec![M3::zeros(); nb],
            fs: vec![V3::zeros(); nb],
            ns: vec![V3::zeros(); nb],
            iw: vec![M3::zeros(); nb],
            cw: vec![V3::zeros(); nb],
            iw_ready: false,
            colc: Vec::with_capacity(m.path.iter().map(Vec::len).max().unwrap_or(0)),
            colp: Vec::with_capacity(m.path.iter().map(Vec::len).max().unwrap_or(0)),
            sc: vec![(0.0, 1.0, 0.0); n],
            sc_valid: false,
            kap: vec![0.0; r],
            nullb: vec![0.0; nr * nr],
            delta: vec![0.0; m.dep.len()],
            run_pts: vec![(V3::zeros(), V3::zeros()); m.sel_runs.len()],
            pts_ok: false,
            jw: vec![V3::zeros(); nb * nd],
            jv: vec![V3::zeros(); nb * nd],
            jo: vec![0.0; nb * nd],
            dal: vec![V3::zeros(); nb],
            da0: vec![V3::zeros(); nb],
            acc0: false,
            iterations: 0,
            tight: false,
        }
    }

    /// The correction of the dependent coordinates the last [`Mechanism::set_state`] made (in
    /// [`Mechanism::dependent`] order), or the shift [`Mechanism::set_state_shifted`] used: the shift of the
    /// stages up to the next major time.
    pub fn correction(&self) -> &[f64] {
        &self.delta
    }

    /// Velocity of the body point at world position `r`.
    #[inline(always)]
    pub fn point_velocity(&self, b: usize, r: &V3) -> V3 {
        self.v0[b] + self.w[b].cross(r)
    }

    /// Acceleration of the body point at world position `r` (after the accelerations are computed).
    #[inline(always)]
    pub fn point_acceleration(&self, b: usize, r: &V3) -> V3 {
        self.a0[b] + self.al[b].cross(r) + self.w[b].cross(&self.point_velocity(b, r))
    }
}

/// A row's rate in body terms (see [`Mechanism::row_map`]): its frame points and the coefficients of the
/// child's and the parent's point velocity and angular velocity.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RowMap {
    pub rp: V3,
    pub rc: V3,
    pub lc: V3,
    pub ac: V3,
    pub lp: V3,
    pub ap: V3,
}

/// A row's frame points with their velocities and q̈ = 0 accelerations.
#[derive(Clone, Copy, Debug)]
struct PointKin {
    rp: V3,
    rc: V3,
    vp: V3,
    vc: V3,
    ap: V3,
    ac: V3,
}

/// The threshold of the kept pivot order ([`linalg::lu_ordered`]): each pivot at least a quarter of the
/// largest magnitude in its column (multipliers within 4; partial pivoting's are within 1). Sparse direct
/// solvers use 0.1 (UMFPACK's default) to 0.01; on the circle diagram the Isoglide3 keeps its assembled
/// order all the way round at 0.25, and falls back to partial pivoting at a fifth of its evaluations at 0.5.
const PIVOT_THRESHOLD: f64 = 0.25;

impl Mechanism {
    /// Body poses and joint axes from `d.q`.
    pub fn fk(&self, d: &mut Data) {
        d.acc0 = false;
        d.pts_ok = false;
        for &j in &self.tree {
            let jt = &self.joints[j];
            let (p, c) = (jt.parent, jt.child);
            // By reference: a by-value copy of the matrix went through the stack, and reloading it with
            // loads straddling its stores stalled store-to-load forwarding on every joint.
            let rp = &d.rot[p];
            // Joint frame origin on the parent, world.
            let mut op = d.pos[p] + rp * jt.pf.p;
            // The joint's world axis: a column of the parent's rotation when the axis is a body axis.
            let axis = |rp: &M3| match jt.ab_axis {
                Some((i, sg)) => rp.column(i) * sg,
                None => rp * jt.ab,
            };
            // The child's orientation at zero joint value.
            let fixed = |rp: &M3| if jt.e_id { *rp } else { rp * jt.e };
            let rc = match (jt.kind, jt.coord) {
                (JointKind::Revolute, Some(k)) => {
                    d.z[k] = axis(rp);
                    d.o[k] = op;
                    let q = d.q[k];
                    let (sq, cq) = if d.sc_valid {
                        // Within one solve the angles move by a Newton update (≪ 1e-2 rad): the
                        // angle-addition formula with Taylor series to δ⁵ is exact to rounding.
                        let (s0, c0, q0) = d.sc[k];
                        let dq = q - q0;
                        if dq.abs() < 1e-2 {
                            let d2 = dq * dq;
                            let sd = dq * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0));
                            let cd = 1.0 - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0));
                            (s0 * cd + c0 * sd, c0 * cd - s0 * sd)
                        } else {
                            glide_math::sin_cos(q)
                        }
                    } else {
                        glide_math::sin_cos(q)
                    };
                    d.sc[k] = (sq, cq, q);
                    match jt.ab_axis {
                        Some((i, sg)) if jt.e_id => rotated_about_column(rp, i, sg * sq, cq),
                        _ => {
                            let r = rotation_sc(&jt.ab, sq, cq);
                            rp * if jt.e_id { r } else { r * jt.e }
                        }
                    }
                }
                (JointKind::Prismatic, Some(k)) => {
                    let z = axis(rp);
                    d.z[k] = z;
                    d.o[k] = op;
                    op += z * d.q[k];
                    fixed(rp)
                }
                _ => fixed(rp),
            };
            let pc = if jt.cf.p == V3::zeros() {
                op
            } else {
                op - rc * jt.cf.p
            };
            d.pos[c] = pc;
            // Column by column: a whole-matrix move went through a stack copy, whose wide reloads
            // straddled the narrower stores that built it (no store-to-load forwarding).
            let dst = &mut d.rot[c];
            for i in 0..3 {
                dst.set_column(i, &rc.column(i));
            }
            // The centre of mass, from the pose in registers.
            d.cw[c] = self.com_axis[c].world(&pc, &rc, &self.bodies[c].com);
        }
    }

    /// Coordinate `k`'s motion axis, the body twist per unit rate: angular part and linear part at the
    /// world origin, `(z, o × z)` for a revolute joint and `(0, z)` for a prismatic one (after
    /// [`Mechanism::fk`]).
    #[inline(always)]
    pub(crate) fn motion_axis(&self, d: &Data, k: usize) -> (V3, V3) {
        self.motion_axis_of(k, d.z[k], d.o[k])
    }

    /// [`Mechanism::motion_axis`] of coordinate `k` with world axis `z` through the point `o`.
    #[inline(always)]
    fn motion_axis_of(&self, k: usize, z: V3, o: V3) -> (V3, V3) {
        if self.revolute[k] {
            (z, o.cross(&z))
        } else {
            (V3::zeros(), z)
        }
    }

    /// Body velocities from `d.qd` (after [`Mechanism::fk`]), and in the same pass the velocity-product
    /// accelerations (those of [`Mechanism::accelerations`] with `q̈ = 0`, the same numbers).
    pub fn velocities(&self, d: &mut Data) {
        for &j in &self.tree {
            let jt = &self.joints[j];
            let (p, c) = (jt.parent, jt.child);
            let (mut w, mut v) = (d.w[p], d.v0[p]);
            let (mut al, mut a) = (d.al[p], d.a0[p]);
            if let Some(k) = jt.coord {
                let (sw, sv) = self.motion_axis(d, k);
                let qd = d.qd[k];
                w += sw * qd;
                v += sv * qd;
                al += w.cross(&sw) * qd;
                a += (w.cross(&sv) + v.cross(&sw)) * qd;
            }
            d.w[c] = w;
            d.v0[c] = v;
            d.al[c] = al;
            d.a0[c] = a;
        }
        d.acc0 = true;
    }

    /// Body spatial accelerations: with `qdd = false` the velocity-product part only (q̈ = 0), else with
    /// `d.qdd` (after [`Mechanism::velocities`]).
    pub fn accelerations(&self, d: &mut Data, with_qdd: bool) {
        for &j in &self.tree {
            let jt = &self.joints[j];
            let (p, c) = (jt.parent, jt.child);
            let (mut al, mut a) = (d.al[p], d.a0[p]);
            if let Some(k) = jt.coord {
                // ṡ q̇ = (V_c ×ₘ s) q̇ with V_c the child's spatial velocity, plus s q̈.
                let (wc, vc) = (d.w[c], d.v0[c]);
                let (sw, sv) = self.motion_axis(d, k);
                let qd = d.qd[k];
                al += wc.cross(&sw) * qd;
                a += (wc.cross(&sv) + vc.cross(&sw)) * qd;
                if with_qdd {
                    al += sw * d.qdd[k];
                    a += sv * d.qdd[k];
                }
            }
            d.al[c] = al;
            d.a0[c] = a;
        }
        d.acc0 = !with_qdd;
    }

    /// World positions of a row's parent and child frame origins.
    #[inline(always)]
    fn row_points(&self, d: &Data, r: &Row) -> (V3, V3) {
        (
            d.pos[r.parent] + d.rot[r.parent] * r.pp,
            d.pos[r.child] + d.rot[r.child] * r.cp,
        )
    }

    /// The value of a row.
    #[inline(always)]
    pub(crate) fn row_phi(&self, d: &Data, r: &Row) -> f64 {
        match r.kind {
            // Angular rows do not use the frame points.
            RowKind::Dot { .. } | RowKind::Angle { .. } => {
                self.row_phi_at(d, r, V3::zeros(), V3::zeros())
            }
            _ => {
                let (rp, rc) = self.row_points(d, r);
                self.row_phi_at(d, r, rp, rc)
            }
        }
    }

    /// [`Mechanism::row_phi`] with the row's frame points already known.
    #[inline(always)]
    fn row_phi_at(&self, d: &Data, r: &Row, rp: V3, rc: V3) -> f64 {
        match r.kind {
            RowKind::Point(i) => comp(&rc, i) - comp(&rp, i),
            RowKind::Dot { u, w } => (d.rot[r.parent] * u).dot(&(d.rot[r.child] * w)),
            RowKind::Perp { u } => (d.rot[r.parent] * u).dot(&(rc - rp)),
            RowKind::Angle { e, x, xc } => {
                let (e, x, xc) = (
                    d.rot[r.parent] * e,
                    d.rot[r.parent] * x,
                    d.rot[r.child] * xc,
                );
                x.cross(&xc).dot(&e).atan2(x.dot(&xc))
            }
        }
    }

    /// A row's rate in body terms, `Φ̇ = lc·v_c(r_c) + ac·ω_c + lp·v_p(r_p) + ap·ω_p`: the four vectors give its
    /// Jacobian (through each path coordinate's columns), its rate, and the wrenches a unit multiplier applies.
    #[inline]
    pub(crate) fn row_map(&self, d: &Data, r: &Row) -> RowMap {
        let (rp, rc) = self.row_points(d, r);
        self.row_map_at(d, r, rp, rc)
    }

    /// [`Mechanism::row_map`] with the row's frame points already known.
    #[inline(always)]
    fn row_map_at(&self, d: &Data, r: &Row, rp: V3, rc: V3) -> RowMap {
        let zero = V3::zeros();
        let (lc, ac, lp, ap) = match r.kind {
            RowKind::Point(k) => {
                let e = V3::ith(k, 1.0);
                (e, zero, -e, zero)
            }
            RowKind::Dot { u, w } => {
                let nrm = (d.rot[r.child] * w).cross(&(d.rot[r.parent] * u));
                (zero, nrm, zero, -nrm)
            }
            RowKind::Perp { u } => {
                // Φ̇ = u·(v_c − v_p) + (ω_p × u)·(r_c − r_p).
                let uw = d.rot[r.parent] * u;
                (uw, zero, -uw, uw.cross(&(rc - rp)))
            }
            RowKind::Angle { e, .. } => {
                let ew = d.rot[r.parent] * e;
                (zero, ew, zero, -ew)
            }
        };
        RowMap {
            rp,
            rc,
            lc,
            ac,
            lp,
            ap,
        }
    }

    /// Adds `lin · v_k(pt) + ang · ω_k` for every coordinate `k` on body `b`'s path to `out`.
    #[inline]
    fn add_path(&self, d: &Data, b: usize, pt: &V3, lin: &V3, ang: &V3, out: &mut [f64]) {
        for &k in &self.path[b] {
            let z = d.z[k];
            out[k] += if self.revolute[k] {
                // lin · (z × (pt − o)) = (pt − o) · (lin × z).
                (pt - d.o[k]).dot(&lin.cross(&z)) + ang.dot(&z)
            } else {
                lin.dot(&z)
            };
        }
    }

    /// A row's Jacobian (over all coordinates) into `out`.
    pub(crate) fn row_jac(&self, d: &Data, r: &Row, out: &mut [f64]) {
        out.fill(0.0);
        let m = self.row_map(d, r);
        self.add_path(d, r.child, &m.rc, &m.lc, &m.ac, out);
        self.add_path(d, r.parent, &m.rp, &m.lp, &m.ap, out);
    }

    /// The selected rows' Jacobian (rank × coordinates) into `out`, computing each cut joint's velocity
    /// columns once for all of its rows (the same numbers as [`Mechanism::row_jac`] row by row).
    fn selected_jacobian(&self, d: &mut Data, out: &mut [f64]) {
        let n = self.n_coords();
        let sel = |i: usize| &self.rows[self.sel_rows[i]];
        for (ri, run) in self.sel_runs.iter().cloned().enumerate() {
            let r0 = sel(run.start);
            let (rp, rc) = self.run_points(d, ri, r0);
            // Linear velocity (at the frame point) and angular velocity columns of each path coordinate.
            // Each with its column in `jsel` (a prismatic coordinate's angular part is zero, so the rows that
            // take only angular parts add an exact zero for it).
            let cols = |d: &Data, b: usize, pt: &V3, buf: &mut Vec<(usize, V3, V3)>| {
                buf.clear();
                for &k in &self.path[b] {
                    let z = d.z[k];
                    buf.push(if self.revolute[k] {
                        (self.jcol[k], z.cross(&(pt - d.o[k])), z)
                    } else {
                        (self.jcol[k], z, V3::zeros())
                    });
                }
            };
            // The buffers are sized for the longest path when `Data` is made: no allocation here.
            let (mut cc, mut pc) = (std::mem::take(&mut d.colc), std::mem::take(&mut d.colp));
            cols(d, r0.child, &rc, &mut cc);
            cols(d, r0.parent, &rp, &mut pc);
            for i in run {
                let row = sel(i);
                let o = &mut out[i * n..(i + 1) * n];
                // The runs cover every selected row: each is cleared here, inline.
                linalg::zero_short(o);
                // The row kinds whose rate vectors are a unit vector or purely angular take only the
                // columns' nonzero part: the same numbers as the general dot products below (their other
                // terms are exact zeros).
                match row.kind {
                    // The component as a constant: indexing a column by a run-time one copied it to the
                    // stack first, and read it back through a store-to-load forward, per entry.
                    RowKind::Point(0) => point_row::<0>(o, &cc, &pc),
                    RowKind::Point(1) => point_row::<1>(o, &cc, &pc),
                    RowKind::Point(_) => point_row::<2>(o, &cc, &pc),
                    RowKind::Dot { .. } | RowKind::Angle { .. } => {
                        let m = self.row_map_at(d, row, rp, rc);
                        for &(k, _, a) in &cc {
                            o[k] += m.ac.dot(&a);
                        }
                        for &(k, _, a) in &pc {
                            o[k] -= m.ac.dot(&a);
                        }
                    }
                    RowKind::Perp { .. } => {
                        let m = self.row_map_at(d, row, rp, rc);
                        for &(k, l, a) in &cc {
                            o[k] += m.lc.dot(&l) + m.ac.dot(&a);
                        }
                        for &(k, l, a) in &pc {
                            o[k] += m.lp.dot(&l) + m.ap.dot(&a);
                        }
                    }
                }
            }
            d.colc = cc;
            d.colp = pc;
        }
    }

    /// A row's rate `J q̇`, from the body velocities (after [`Mechanism::velocities`]); the same number as the
    /// Jacobian row times `q̇`, without forming the row.
    pub(crate) fn row_rate(&self, d: &Data, r: &Row) -> f64 {
        let (p, c) = (r.parent, r.child);
        // Rows with purely angular rate vectors need no frame points (the same numbers as the general
        // sum below, whose linear terms are exact zeros).
        match r.kind {
            RowKind::Angle { e, .. } => {
                let ew = d.rot[p] * e;
                return ew.dot(&d.w[c]) + (-ew).dot(&d.w[p]);
            }
            RowKind::Dot { u, w } => {
                let nrm = (d.rot[c] * w).cross(&(d.rot[p] * u));
                return nrm.dot(&d.w[c]) + (-nrm).dot(&d.w[p]);
            }
            _ => {}
        }
        let m = self.row_map(d, r);
        m.lc.dot(&d.point_velocity(c, &m.rc))
            + m.ac.dot(&d.w[c])
            + m.lp.dot(&d.point_velocity(p, &m.rp))
            + m.ap.dot(&d.w[p])
    }

    /// The frame points of selected run `ri` (its first row `r0`), from the cache when it is current.
    #[inline(always)]
    fn run_points(&self, d: &Data, ri: usize, r0: &Row) -> (V3, V3) {
        if d.pts_ok {
            d.run_pts[ri]
        } else {
            self.row_points(d, r0)
        }
    }

    /// Velocities and accelerations (q̈ = 0) of a row's two frame points.
    #[inline(always)]
    fn point_kinematics(&self, d: &Data, r: &Row) -> PointKin {
        self.point_kinematics_at(d, r, self.row_points(d, r))
    }

    /// [`Mechanism::point_kinematics`] with the frame points known.
    #[inline(always)]
    fn point_kinematics_at(&self, d: &Data, r: &Row, (rp, rc): (V3, V3)) -> PointKin {
        let (p, c) = (r.parent, r.child);
        PointKin {
            rp,
            rc,
            vp: d.point_velocity(p, &rp),
            vc: d.point_velocity(c, &rc),
            ap: d.point_acceleration(p, &rp),
            ac: d.point_acceleration(c, &rc),
        }
    }

    /// A row's velocity-product term `J̇ q̇` (after the q̈ = 0 accelerations).
    pub(crate) fn row_gamma(&self, d: &Data, r: &Row) -> f64 {
        self.gamma_at(d, r, &self.point_kinematics(d, r))
    }

    /// [`Mechanism::row_gamma`] with the frame points' kinematics already known.
    #[inline(always)]
    fn gamma_at(&self, d: &Data, r: &Row, k: &PointKin) -> f64 {
        let (p, c) = (r.parent, r.child);
        let (wp, wc) = (d.w[p], d.w[c]);
        match r.kind {
            RowKind::Point(i) => comp(&k.ac, i) - comp(&k.ap, i),
            RowKind::Dot { u, w } => {
                let (uw, ww) = (d.rot[p] * u, d.rot[c] * w);
                (d.al[c] - d.al[p]).dot(&ww.cross(&uw))
                    + (wc - wp).dot(&(wc.cross(&ww).cross(&uw) + ww.cross(&wp.cross(&uw))))
            }
            RowKind::Perp { u } => {
                let uw = d.rot[p] * u;
                let wu = wp.cross(&uw);
                (d.al[p].cross(&uw) + wp.cross(&wu)).dot(&(k.rc - k.rp))
                    + 2.0 * wu.dot(&(k.vc - k.vp))
                    + uw.dot(&(k.ac - k.ap))
            }
            RowKind::Angle { e, .. } => {
                let ew = d.rot[p] * e;
                (d.al[c] - d.al[p]).dot(&ew) + (wc - wp).dot(&wp.cross(&ew))
            }
        }
    }

    /// All constraint values into `d.phi` (after [`Mechanism::fk`]).
    pub fn phi_all(&self, d: &mut Data) {
        for (i, r) in self.rows.iter().enumerate() {
            d.phi[i] = self.row_phi(d, r);
        }
    }

    /// The full constraint Jacobian into `d.jac` (after [`Mechanism::fk`]).
    pub fn jacobian_all(&self, d: &mut Data) {
        let n = self.n_coords();
        let mut jac = std::mem::take(&mut d.jac);
        for (i, r) in self.rows.iter().enumerate() {
            self.row_jac(d, r, &mut jac[i * n..(i + 1) * n]);
        }
        d.jac = jac;
    }

    /// Largest constraint residual over all rows (after [`Mechanism::fk`]).
    pub fn residual(&self, d: &Data) -> f64 {
        // The rows of one cut joint share their frame points.
        let mut res: f64 = 0.0;
        for &(a, b) in self.cut_rows.iter().filter(|(a, b)| a < b) {
            let (rp, rc) = self.row_points(d, &self.rows[a]);
            for r in &self.rows[a..b] {
                res = max_abs(res, self.row_phi_at(d, r, rp, rc));
            }
        }
        res
    }

    /// Selected rows' Jacobian into `d.jsel` and the LU factors of its dependent columns into `d.lu`.
    fn factor_dependent(&self, d: &mut Data) -> Result<(), MechError> {
        let n = self.n_coords();
        let r = self.sel_rows.len();
        let mut js = std::mem::take(&mut d.jsel);
        self.selected_jacobian(d, &mut js);
        // The dependent columns lead each row. (No rows, no chunks: a chunk size of 1 over the empty slice
        // keeps `chunks_exact` from panicking.) First in the pivot order of the assembled configuration,
        // kept while its pivots pass the threshold test; else by partial pivoting.
        if let Some((perm, piv)) = &self.pivots {
            let rows = d.lu[..r * r].chunks_exact_mut(r.max(1));
            for (lu_row, &src) in rows.zip(perm) {
                linalg::copy_short(lu_row, &js[src * n..src * n + r]);
            }
            if linalg::lu_ordered(&mut d.lu[..r * r], r, PIVOT_THRESHOLD) {
                linalg::copy_short(&mut d.piv[..r], piv);
                d.jsel = js;
                return Ok(());
            }
        }
        let rows = d.lu[..r * r].chunks_exact_mut(r.max(1));
        for (lu_row, js_row) in rows.zip(js.chunks_exact(n.max(1))) {
            linalg::copy_short(lu_row, &js_row[..r]);
        }
        d.jsel = js;
        if linalg::lu(&mut d.lu[..r * r], r, &mut d.piv[..r]) {
            Ok(())
        } else {
            Err(MechError::Solve(
                "the loop-closure Jacobian is singular: the independent coordinates no longer determine the \
                 mechanism (a singular configuration)"
                    .into(),
            ))
        }
    }

    /// Solves the loop-closure equations for the dependent coordinates by Newton's method, given the
    /// independent ones `u` (in [`Mechanism::independent`] order) and a starting guess for the dependent ones.
    /// Leaves `d.q`, the poses and the factored Jacobian at the solution.
    pub fn solve_positions(&self, d: &mut Data, u: &[f64], guess: &[f64]) -> Result<(), MechError> {
        let out = self.newton(d, u, guess);
        d.sc_valid = false;
        out
    }

    fn newton(&self, d: &mut Data, u: &[f64], guess: &[f64]) -> Result<(), MechError> {
        for (i, &k) in self.ind.iter().enumerate() {
            d.q[k] = u[i];
        }
        for (i, &k) in self.dep.iter().enumerate() {
            d.q[k] = guess[i];
        }
        let r = self.sel_rows.len();
        d.sc_valid = false;
        self.fk(d);
        d.sc_valid = true;
        d.iterations = 0;
        d.tight = true;
        if r == 0 {
            return Ok(());
        }
        let tol = 1e-13 * self.char_len.max(1.0);
        let mut last = f64::INFINITY;
        for it in 0..30 {
            let mut err: f64 = 0.0;
            for (i, &row) in self.sel_rows.iter().enumerate() {
                let v = self.row_phi(d, &self.rows[row]);
                d.t1[i] = -v;
                err = max_abs(err, v);
            }
            if !err.is_finite() {
                break;
            }
            self.factor_dependent(d)?;
            if err <= tol || (it > 3 && err >= last) {
                d.iterations = it;
                d.tight = err <= tol;
                return if err <= 1e3 * tol {
                    Ok(())
                } else {
                    Err(self.not_converged(err))
                };
            }
            last = err;
            linalg::lu_solve(&d.lu[..r * r], r, &d.piv[..r], &mut d.t1[..r]);
            for (i, &k) in self.dep.iter().enumerate() {
                d.q[k] += d.t1[i];
            }
            self.fk(d);
        }
        Err(self.not_converged(f64::NAN))
    }

    fn not_converged(&self, err: f64) -> MechError {
        MechError::Solve(format!(
            "the loop-closure equations did not converge (residual {err:.3e}): the mechanism is at or past a \
             singular configuration, or the independent coordinates left the assembly's reach"
        ))
    }

    /// Positions and velocities of every coordinate from the independent ones (`u`, `ud`), with the velocity
    /// map `N` and the acceleration offset left for the dynamics. `guess`: dependent coordinates to start from.
    pub fn solve_state(
        &self,
        d: &mut Data,
        u: &[f64],
        ud: &[f64],
        guess: &[f64],
    ) -> Result<(), MechError> {
        self.solve_positions(d, u, guess)?;
        self.velocity_map(d, ud);
        Ok(())
    }

    /// Positions and velocities from a state that carries the dependent coordinates too (`u` independent, `v`
    /// dependent, near the constraints): one Newton correction `Δ = −J_V⁻¹ Φ(v)` puts the positions on the
    /// constraints (to `|Φ|²`), with the Jacobian, its factors and the velocity map taken at `v`. A correction
    /// above 1e-6 (a state far from the constraints, e.g. a driven joint that jumped) falls back to the full
    /// Newton solve from `v`. The correction made is kept for [`Mechanism::stabilized_dependent_rates`].
    pub fn set_state(
        &self,
        d: &mut Data,
        u: &[f64],
        ud: &[f64],
        v: &[f64],
    ) -> Result<(), MechError> {
        for (i, &k) in self.ind.iter().enumerate() {
            d.q[k] = u[i];
        }
        for (i, &k) in self.dep.iter().enumerate() {
            d.q[k] = v[i];
        }
        let r = self.sel_rows.len();
        d.sc_valid = false;
        self.fk(d);
        d.sc_valid = true;
        let ni = self.ind.len();
        let m = ni + 1;
        // One solve for the correction and the velocity map: J_V [Δ | N_V] = [−Φ | −J_U], row-major in t1.
        if let Err(e) = self.selected_phi(d, m) {
            d.sc_valid = false;
            return Err(e);
        }
        let n = self.n_coords();
        let mut map_ready = false;
        let out = self.factor_dependent(d).and_then(|()| {
            for i in 0..r {
                for c in 0..ni {
                    d.t1[i * m + 1 + c] = -d.jsel[i * n + r + c];
                }
            }
            linalg::lu_solve_multi(&d.lu[..r * r], r, &d.piv[..r], &mut d.t1[..r * m], m);
            let mut step: f64 = 0.0;
            for i in 0..r {
                let x = d.t1[i * m];
                d.t2[i] = x;
                step = step.max(x.abs());
            }
            if step <= 1e-6 {
                for (i, &k) in self.dep.iter().enumerate() {
                    d.q[k] += d.t2[i];
                }
                // Move the poses with the correction to first order: its square (≤ 1e-12) is below rounding.
                self.nudge_poses(d);
                map_ready = true;
                Ok(())
            } else {
                d.sc_valid = false;
                self.newton(d, u, v)
            }
        });
        d.sc_valid = false;
        out?;
        // The correction the state needs (for the decay term of its rates).
        for (i, &k) in self.dep.iter().enumerate() {
            d.delta[i] = d.q[k] - v[i];
        }
        if map_ready {
            self.finish_velocity_map(d, ud, 1, m);
        } else {
            self.velocity_map(d, ud);
        }
        Ok(())
    }

    /// Positions and velocities at the dependent coordinates `v + shift`, with no correction of their own
    /// (`u`, `ud` as in [`Mechanism::set_state`]). `shift` is the correction [`Mechanism::set_state`] made at
    /// the last major time, so a solver's stages between two major times evaluate one function of the
    /// state: `shift` is kept for [`Mechanism::stabilized_dependent_rates`], as a correction would be.
    ///
    /// Returns `Ok(false)`, with the poses but not the velocities evaluated, when the shifted point is off
    /// the constraints by more than 1e-3 (times the characteristic length): the caller then corrects with
    /// [`Mechanism::set_state`]. Stage points lie off them by the constraint manifold's curvature, about
    /// `h² |u̇|² / L`, far below that.
    pub fn set_state_shifted(
        &self,
        d: &mut Data,
        u: &[f64],
        ud: &[f64],
        v: &[f64],
        shift: &[f64],
    ) -> Result<bool, MechError> {
        for (i, &k) in self.ind.iter().enumerate() {
            d.q[k] = u[i];
        }
        for (i, &k) in self.dep.iter().enumerate() {
            d.q[k] = v[i] + shift[i];
        }
        d.sc_valid = false;
        self.fk(d);
        if self.selected_phi(d, 1)? > 1e-3 * self.char_len.max(1.0) {
            return Ok(false);
        }
        self.factor_dependent(d)?;
        linalg::copy_short(&mut d.delta[..shift.len()], shift);
        self.velocity_map(d, ud);
        Ok(true)
    }

    /// The selected rows' values negated into `d.t1` (row `i` at `i * stride`), returning the largest
    /// magnitude; an error if a value is not finite (after [`Mechanism::fk`]).
    fn selected_phi(&self, d: &mut Data, stride: usize) -> Result<f64, MechError> {
        let mut err: f64 = 0.0;
        let sel = |i: usize| &self.rows[self.sel_rows[i]];
        for (ri, run) in self.sel_runs.iter().cloned().enumerate() {
            let (rp, rc) = self.row_points(d, sel(run.start));
            d.run_pts[ri] = (rp, rc);
            for i in run {
                let p = self.row_phi_at(d, sel(i), rp, rc);
                d.t1[i * stride] = -p;
                err = max_abs(err, p);
            }
        }
        d.pts_ok = true;
        if err.is_finite() {
            Ok(err)
        } else {
            Err(MechError::Solve(
                "the joint coordinates are not finite".into(),
            ))
        }
    }

    /// Moves the body poses and joint axes by the small dependent-coordinate increments in `d.t2` (a twist
    /// pass down the tree, applied to first order), in place of a second forward kinematics.
    fn nudge_poses(&self, d: &mut Data) {
        d.pts_ok = false;
        // Twists (rotation, translation at the world origin) accumulate down the tree in d.ch / d.fs.
        d.ch[0] = V3::zeros();
        d.fs[0] = V3::zeros();
        for &j in &self.tree {
            let jt = &self.joints[j];
            let (p, c) = (jt.parent, jt.child);
            let (mut w, mut v) = (d.ch[p], d.fs[p]);
            if let Some(k) = jt.coord {
                // The joint's axis moves with its parent.
                let (zk, ok) = (d.z[k], d.o[k]);
                let (zn, on) = (zk + w.cross(&zk), ok + v + w.cross(&ok));
                d.z[k] = zn;
                d.o[k] = on;
                let i = self.dep_slot[k];
                if i != usize::MAX {
                    // From the new axis in registers, not reloaded from `d` (a load straddling the two
                    // stores just made stalls store-to-load forwarding).
                    let (sw, sv) = self.motion_axis_of(k, zn, on);
                    w += sw * d.t2[i];
                    v += sv * d.t2[i];
                }
            }
            d.ch[c] = w;
            d.fs[c] = v;
        }
        for b in 1..self.bodies.len() {
            let (w, v) = (d.ch[b], d.fs[b]);
            let pb = d.pos[b];
            if self.rotates[b] {
                // R + [w]× R, column by column (the same numbers as the matrix product, without its
                // products by the zero diagonal).
                let r = &d.rot[b];
                let (c0, c1, c2) = (r.column(0), r.column(1), r.column(2));
                d.rot[b] =
                    M3::from_columns(&[c0 + w.cross(&c0), c1 + w.cross(&c1), c2 + w.cross(&c2)]);
            }
            let pn = pb + v + w.cross(&pb);
            d.pos[b] = pn;
            d.cw[b] = self.com_axis[b].world(&pn, &d.rot[b], &self.bodies[b].com);
        }
    }

    /// Rates of the dependent coordinate states that keep them on the constraints: `v̇ = N_V u̇ + α Δ` with
    /// `Δ` the correction [`Mechanism::set_state`] applied, so a state's residual decays as
    /// `e^(−α t)` instead of accumulating.
    pub fn stabilized_dependent_rates(&self, d: &Data, alpha: f64, out: &mut [f64]) {
        for (i, &k) in self.dep.iter().enumerate() {
            out[i] = d.qd[k] + alpha * d.delta[i];
        }
    }

    /// `N` and every coordinate's rate from the independent rates (after the dependent block is factored).
    fn velocity_map(&self, d: &mut Data, ud: &[f64]) {
        let n = self.n_coords();
        let r = self.sel_rows.len();
        let ni = self.ind.len();
        // N = [I; -J_V⁻¹ J_U], all independent columns in one solve.
        if r > 0 {
            for i in 0..r {
                for c in 0..ni {
                    d.t1[i * ni + c] = -d.jsel[i * n + r + c];
                }
            }
            linalg::lu_solve_multi(&d.lu[..r * r], r, &d.piv[..r], &mut d.t1[..r * ni], ni);
        }
        self.finish_velocity_map(d, ud, 0, ni);
    }

    /// `N` from the solved dependent rows `N_V` in `d.t1` (row `i` at `i * stride + offset`), then every
    /// coordinate's rate and the body velocities.
    fn finish_velocity_map(&self, d: &mut Data, ud: &[f64], offset: usize, stride: usize) {
        let ni = self.ind.len();
        // The independent coordinates' rows of N are unit rows, set when `Data` is made.
        for (c, &k) in self.ind.iter().enumerate() {
            d.qd[k] = ud[c];
        }
        for (i, &kd) in self.dep.iter().enumerate() {
            let src = i * stride + offset;
            let row = &d.t1[src..src + ni];
            linalg::copy_short(&mut d.nmat[kd * ni..(kd + 1) * ni], row);
            d.qd[kd] = row.iter().zip(ud).map(|(a, b)| a * b).sum();
        }
        self.velocities(d);
    }

    /// Dependent coordinates of the last solve, in [`Mechanism::dependent`] order (a warm start for the next).
    pub fn dependent_values(&self, d: &Data, out: &mut [f64]) {
        for (i, &k) in self.dep.iter().enumerate() {
            out[i] = d.q[k];
        }
    }

    /// Rates of the dependent coordinates of the last solve.
    pub fn dependent_rates(&self, d: &Data, out: &mut [f64]) {
        for (i, &k) in self.dep.iter().enumerate() {
            out[i] = d.qd[k];
        }
    }

    /// The acceleration offset `g` of `q̈ = N ü + g` (after [`Mechanism::solve_state`]); computes the q̈ = 0
    /// accelerations.
    pub(crate) fn accel_offset(&self, d: &mut Data) {
        let r = self.sel_rows.len();
        if !d.acc0 {
            self.accelerations(d, false);
        }
        // Only the dependent coordinates' entries are ever set: the others stay the zeros `Data` starts
        // with.
        if r == 0 {
            return;
        }
        // The frame points' velocities and accelerations once per cut joint.
        let sel = |i: usize| &self.rows[self.sel_rows[i]];
        for (ri, run) in self.sel_runs.iter().cloned().enumerate() {
            let r0 = sel(run.start);
            let pts = self.run_points(d, ri, r0);
            let kin = self.point_kinematics_at(d, r0, pts);
            for i in run {
                d.t1[i] = -self.gamma_at(d, sel(i), &kin);
            }
        }
        linalg::lu_solve(&d.lu[..r * r], r, &d.piv[..r], &mut d.t1[..r]);
        for (i, &k) in self.dep.iter().enumerate() {
            d.gv[k] = d.t1[i];
        }
    }

    /// The conditioning indicator, 1 well determined and 0 singular (after a position solve): the reciprocal
    /// 1-norm condition number of the dependent-coordinate Jacobian (scaled rows), near 0 when the
    /// independent coordinates stop determining the motion, or `|cos β|` of a tree ball joint's middle angle
    /// β where that is smaller (near 0 at its gimbal singularity).
    pub fn conditioning(&self, d: &mut Data) -> f64 {
        self.gimbal_conditioning(d).min(self.loop_conditioning(d))
    }

    /// The gimbal part of [`Mechanism::conditioning`]. A ball joint in the tree is a gimbal: the map from
    /// its angle rates to the angular velocity has determinant cos β (β its middle angle), which vanishes
    /// where the first and third axes line up.
    fn gimbal_conditioning(&self, d: &Data) -> f64 {
        self.gimbals
            .iter()
            .map(|&k| d.q[k].cos().abs())
            .fold(1.0, f64::min)
    }

    /// A lower bound on [`Mechanism::conditioning`] (after a position solve), for far less than the value:
    /// the gimbal part exactly, and for the loop-closure part the exact norm of the scaled block `D J_V`
    /// with a bound on that of its inverse from the factors `P J_V = L U` in two triangular solves. For
    /// triangular `T`, `|T⁻¹| ≤ M(T)⁻¹` entry by entry, with `M(T)` the comparison matrix (`|tᵢᵢ|` on the
    /// diagonal, `−|tᵢⱼ|` off it; Higham, *Accuracy and Stability of Numerical Algorithms*, 2nd ed.,
    /// §8.3), so `‖(D J_V)⁻¹‖₁ = ‖U⁻¹ L⁻¹ P D⁻¹‖₁ ≤ maxⱼ (Pᵀ M(L)⁻ᵀ M(U)⁻ᵀ e)ⱼ / |dⱼ|`.
    pub fn conditioning_lower_bound(&self, d: &mut Data) -> f64 {
        let gimbal = self.gimbal_conditioning(d);
        let r = self.sel_rows.len();
        if r == 0 {
            return gimbal;
        }
        let (scale, y) = d.t2.split_at_mut(r);
        let anorm = self.scaled_norm(&d.jsel, scale);
        let y = &mut y[..r];
        match r {
            1 => comparison_solves::<1>(&d.lu, y),
            2 => comparison_solves::<2>(&d.lu, y),
            3 => comparison_solves::<3>(&d.lu, y),
            4 => comparison_solves::<4>(&d.lu, y),
            5 => comparison_solves::<5>(&d.lu, y),
            6 => comparison_solves::<6>(&d.lu, y),
            7 => comparison_solves::<7>(&d.lu, y),
            8 => comparison_solves::<8>(&d.lu, y),
            _ => comparison_solves_general(&d.lu[..r * r], y),
        }
        for k in (0..r).rev() {
            y.swap(k, d.piv[k]);
        }
        let inv_bound = y
            .iter()
            .zip(scale.iter())
            .map(|(w, sc)| w / sc.abs())
            .fold(0.0, f64::max);
        let lb = if anorm == 0.0 || !inv_bound.is_finite() {
            0.0
        } else {
            1.0 / (anorm * inv_bound)
        };
        gimbal.min(lb)
    }

    /// The 1-norm of the scaled dependent block `D J_V` of the selected rows' Jacobian `jsel`, with the row
    /// scales `D` left in `scale` (one per selected row).
    fn scaled_norm(&self, jsel: &[f64], scale: &mut [f64]) -> f64 {
        let n = self.n_coords();
        for (x, &row) in scale.iter_mut().zip(&self.sel_rows) {
            *x = self.row_scale(row);
        }
        match self.sel_rows.len() {
            1 => scaled_norm_fixed::<1>(jsel, n, scale),
            2 => scaled_norm_fixed::<2>(jsel, n, scale),
            3 => scaled_norm_fixed::<3>(jsel, n, scale),
            4 => scaled_norm_fixed::<4>(jsel, n, scale),
            5 => scaled_norm_fixed::<5>(jsel, n, scale),
            6 => scaled_norm_fixed::<6>(jsel, n, scale),
            7 => scaled_norm_fixed::<7>(jsel, n, scale),
            8 => scaled_norm_fixed::<8>(jsel, n, scale),
            r => {
                // Column by column, each sum in a register (accumulating all columns row by row went
                // through memory).
                let mut anorm: f64 = 0.0;
                for c in 0..r {
                    let col: f64 = scale
                        .iter()
                        .zip(jsel.chunks_exact(n))
                        .map(|(sc, js)| (js[c] * sc).abs())
                        .sum();
                    anorm = anorm.max(col);
                }
                anorm
            }
        }
    }

    /// The loop-closure part of [`Mechanism::conditioning`].
    fn loop_conditioning(&self, d: &mut Data) -> f64 {
        let r = self.sel_rows.len();
        if r == 0 {
            return 1.0;
        }
        // The scaled block is D J_V (D: 1/L on position rows). Its norm from the Jacobian; its inverse
        // (D J_V)⁻¹ = J_V⁻¹ D⁻¹ from the factors the solve left.
        let (scale, b) = d.t2.split_at_mut(r);
        let anorm = self.scaled_norm(&d.jsel, scale);
        let mut inv_norm: f64 = 0.0;
        // All the inverse's columns in one solve when they fit eight lanes (padded with zero columns),
        // else four per solve (the unrolled multi-right-hand-side paths).
        let lanes = if r <= 8 { 8 } else { 4 };
        for g in (0..r).step_by(lanes) {
            let w = (r - g).min(lanes);
            let stride = if lanes == 8 { 8 } else { w };
            let b = &mut b[..r * stride];
            b.fill(0.0);
            for c in 0..w {
                b[(g + c) * stride + c] = 1.0 / scale[g + c];
            }
            linalg::lu_solve_multi(&d.lu[..r * r], r, &d.piv[..r], b, stride);
            for c in 0..w {
                let col: f64 = b.chunks_exact(stride).map(|row| row[c].abs()).sum();
                inv_norm = inv_norm.max(col);
            }
        }
        if anorm == 0.0 || !inv_norm.is_finite() {
            0.0
        } else {
            1.0 / (anorm * inv_norm)
        }
    }

    /// Scale of a row in the rank and conditioning analysis: 1/L for position rows, 1 for angle rows.
    fn row_scale(&self, row: usize) -> f64 {
        match self.rows[row].kind {
            RowKind::Point(_) | RowKind::Perp { .. } => 1.0 / self.char_len,
            _ => 1.0,
        }
    }
}

/// [`Mechanism::scaled_norm`] for `N` selected rows: the column sums of `|D J_V|` accumulated row by row in
/// an array of `N` (in registers, the order a constant).
#[inline(always)]
fn scaled_norm_fixed<const N: usize>(jsel: &[f64], n: usize, scale: &[f64]) -> f64 {
    let mut col = [0.0f64; N];
    for (row, &sc) in jsel.chunks_exact(n).zip(&scale[..N]) {
        let row: &[f64; N] = row[..N].try_into().expect("N columns");
        for c in 0..N {
            col[c] += (row[c] * sc).abs();
        }
    }
    col.iter().copied().fold(0.0, f64::max)
}

/// The two triangular solves of [`Mechanism::conditioning_lower_bound`] for order `N`, on `y = e` (ones):
/// `M(U)ᵀ z = e`, then `M(L)ᵀ y = z`, with `a` the factors from [`linalg::lu`] (`1/uᵢᵢ` on the diagonal,
/// `L` unit). By rows of the factors: each `zⱼ` is final once the rows above added to it.
fn comparison_solves<const N: usize>(a: &[f64], y: &mut [f64]) {
    let a = &a[..N * N].as_chunks::<N>().0[..N];
    let mut z = [1.0f64; N];
    for j in 0..N {
        z[j] *= a[j][j].abs();
        for i in j + 1..N {
            z[i] += a[j][i].abs() * z[j];
        }
    }
    for j in (0..N).rev() {
        for i in 0..j {
            z[i] += a[j][i].abs() * z[j];
        }
    }
    y[..N].copy_from_slice(&z);
}

/// [`comparison_solves`] for any order.
fn comparison_solves_general(a: &[f64], y: &mut [f64]) {
    let r = y.len();
    y.fill(1.0);
    for (j, row) in a.chunks_exact(r).enumerate() {
        let zj = y[j] * row[j].abs();
        y[j] = zj;
        for (acc, u) in y[j + 1..].iter_mut().zip(&row[j + 1..]) {
            *acc += u.abs() * zj;
        }
    }
    for (j, row) in a.chunks_exact(r).enumerate().rev() {
        let yj = y[j];
        for (acc, l) in y[..j].iter_mut().zip(&row[..j]) {
            *acc += l.abs() * yj;
        }
    }
}

/// Component `i` of `v` by a branch, not by indexing: an index known only at run time made the vector go
/// through the stack. (Left to the compiler to inline: forcing it measured 1.5 % slower.)
fn comp(v: &V3, i: usize) -> f64 {
    match i {
        0 => v.x,
        1 => v.y,
        _ => v.z,
    }
}

/// A `Point` row (component `C` of the child's frame point velocity less the parent's) from the cut
/// joint's two paths' velocity columns.
#[inline(always)]
fn point_row<const C: usize>(o: &mut [f64], cc: &[(usize, V3, V3)], pc: &[(usize, V3, V3)]) {
    for col in cc {
        o[col.0] += col.1[C];
    }
    for col in pc {
        o[col.0] -= col.1[C];
    }
}

/// The larger of `acc` and `|x|`, and NaN if either is one (`f64::max` returns the other argument, so a NaN
/// residual would read as a small one).
#[inline(always)]
fn max_abs(acc: f64, x: f64) -> f64 {
    if acc.is_nan() || x.is_nan() {
        f64::NAN
    } else {
        acc.max(x.abs())
    }
}

/// `r · R_i(θ)`, `R_i` the rotation about body axis `i` by the angle with sine `s` and cosine `c`: axis
/// column `i` stays, the other two turn in their plane (12 products in place of Rodrigues and a matrix
/// product).
#[inline(always)]
fn rotated_about_column(r: &M3, i: usize, s: f64, c: f64) -> M3 {
    let (c0, c1, c2) = (
        r.column(0).into_owned(),
        r.column(1).into_owned(),
        r.column(2).into_owned(),
    );
    match i {
        0 => M3::from_columns(&[c0, c1 * c + c2 * s, c2 * c - c1 * s]),
        1 => M3::from_columns(&[c0 * c - c2 * s, c1, c2 * c + c0 * s]),
        _ => M3::from_columns(&[c0 * c + c1 * s, c1 * c - c0 * s, c2]),
    }
}

/// Rotation about the unit axis `a` by the angle with sine `s` and cosine `c` (Rodrigues).
#[inline]
pub(crate) fn rotation_sc(a: &V3, s: f64, c: f64) -> M3 {
    let t = 1.0 - c;
    let (x, y, z) = (a.x, a.y, a.z);
    M3::new(
        t * x * x + c,
        t * x * y - s * z,
        t * x * z + s * y,
        t * x * y + s * z,
        t * y * y + c,
        t * y * z - s * x,
        t * x * z - s * y,
        t * y * z + s * x,
        t * z * z + c,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The text of a shipped mechanism file in `diagrams/mechanisms`.
    fn mech_text(file: &str) -> String {
        let dir =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../diagrams/mechanisms");
        std::fs::read_to_string(dir.join(file)).unwrap()
    }

    /// A shipped mechanism file, built.
    fn mech(file: &str) -> Mechanism {
        crate::parse(&mech_text(file), file).unwrap()
    }

    #[test]
    fn conditioning_is_the_reciprocal_one_norm_condition_number_of_the_scaled_dependent_block() {
        // Independent: build D J_V from the full Jacobian and invert it with nalgebra.
        let m = mech("isoglide3.mech.ron");
        let mut d = Data::new(&m);
        let g: Vec<f64> = m.dependent().iter().map(|&k| m.q0()[k]).collect();
        m.solve_state(&mut d, &[0.6, 0.3, 0.4], &[0.0; 3], &g)
            .unwrap();
        let got = m.conditioning(&mut d);
        m.jacobian_all(&mut d);
        let (r, n) = (m.sel_rows.len(), m.n_coords());
        let a = nalgebra::DMatrix::from_fn(r, r, |i, c| {
            let row = m.sel_rows[i];
            d.jac[row * n + m.dep[c]] * m.row_scale(row)
        });
        let inv = a.clone().try_inverse().unwrap();
        let norm1 = |x: &nalgebra::DMatrix<f64>| {
            (0..x.ncols())
                .map(|c| x.column(c).iter().map(|v| v.abs()).sum::<f64>())
                .fold(0.0, f64::max)
        };
        let expected = 1.0 / (norm1(&a) * norm1(&inv));
        assert!(
            (got - expected).abs() < 1e-12 * expected,
            "{got} vs {expected}"
        );
    }

    #[test]
    fn the_kept_pivot_order_gives_the_partial_pivoting_solution_and_falls_back_when_it_fails() {
        // Second method: the same mechanism without a kept order (partial pivoting at every evaluation).
        // The Isoglide3's assembled order holds at another pose: the dependent rates agree to rounding. An
        // order that fails the threshold there falls back: partial pivoting's interchanges and bits.
        let plain = {
            let mut m = mech("isoglide3.mech.ron");
            m.pivots = None;
            m
        };
        let kept = mech("isoglide3.mech.ron");
        assert!(kept.pivots.is_some());
        let mut bad = mech("isoglide3.mech.ron");
        let r = bad.sel_rows.len();
        // Each step takes the last row.
        let bad_piv = vec![r - 1; r];
        bad.pivots = Some((linalg::pivot_order(&bad_piv), bad_piv.clone()));
        let (u, ud) = ([0.62, 0.31, 0.43], [0.2, -0.1, 0.3]);
        let g: Vec<f64> = plain.dependent().iter().map(|&k| plain.q0()[k]).collect();
        let run = |m: &Mechanism| {
            let mut d = Data::new(m);
            m.solve_state(&mut d, &u, &ud, &g).unwrap();
            let mut rates = vec![0.0; r];
            m.dependent_rates(&d, &mut rates);
            (rates, d.piv[..r].to_vec())
        };
        let (want, want_piv) = run(&plain);
        let (got, _) = run(&kept);
        for (a, b) in got.iter().zip(&want) {
            assert!(
                (a - b).abs() <= 1e-13 * (1.0 + b.abs()),
                "{got:?} vs {want:?}"
            );
        }
        let (fell, fell_piv) = run(&bad);
        assert_ne!(bad_piv, want_piv);
        assert_eq!(fell_piv, want_piv);
        for (a, b) in fell.iter().zip(&want) {
            assert_eq!(a.to_bits(), b.to_bits());
        }
    }

    #[test]
    fn the_centres_of_mass_kept_with_the_poses_are_the_full_transform_of_each_body() {
        // Second method: `pos + rot · com` as a full matrix product, after forward kinematics and after a
        // major time's corrected pose update (`set_state` off the constraints), for bodies with their
        // centre at the origin and on one axis; and each form of `ComAxis` for a turned body.
        for file in [
            "isoglide3.mech.ron",
            "rssr.mech.ron",
            "slider_crank.mech.ron",
            "four_bar.mech.ron",
        ] {
            let m = mech(file);
            let mut d = Data::new(&m);
            let u: Vec<f64> = m.independent().iter().map(|&k| m.q0()[k]).collect();
            let ud = vec![0.3; u.len()];
            let v: Vec<f64> = m.dependent().iter().map(|&k| m.q0()[k] + 1e-7).collect();
            m.set_state(&mut d, &u, &ud, &v).unwrap();
            for b in 1..m.bodies.len() {
                let full = d.pos[b] + d.rot[b] * m.bodies[b].com;
                assert!(
                    (d.cw[b] - full).norm() <= 1e-15 * (1.0 + full.norm()),
                    "{file} body {b}"
                );
            }
        }
        let (pos, rot) = (V3::new(0.4, -1.2, 0.7), crate::model::rpy([0.3, -0.7, 1.1]));
        for (com, kind) in [
            ([0.0, 0.0, 0.0], "Origin"),
            ([0.3, 0.0, 0.0], "Axis"),
            ([0.0, -0.2, 0.0], "Axis"),
            ([0.0, 0.0, 0.7], "Axis"),
            ([0.1, -0.2, 0.3], "General"),
        ] {
            let com = V3::from(com);
            let form = crate::model::ComAxis::of(&com);
            assert!(format!("{form:?}").starts_with(kind), "{form:?}");
            let full = pos + rot * com;
            assert!((form.world(&pos, &rot, &com) - full).norm() <= 1e-15 * full.norm());
        }
    }

    #[test]
    fn the_comparison_matrix_solves_bound_every_column_of_the_inverse() {
        // Independent: nalgebra's inverse. For P A = L U, |A⁻¹| ≤ M(U)⁻¹ M(L)⁻¹ P entry by entry (Higham,
        // §8.3, for each triangular factor), so each column sum of |A⁻¹| is at most the matching entry
        // of Pᵀ M(L)⁻ᵀ M(U)⁻ᵀ e; the unrolled solves are the loop ones bit for bit.
        for n in 1..=10 {
            let a0: Vec<f64> = (0..n * n)
                .map(|i| {
                    let (r, c) = (i / n, i % n);
                    (((r * 7 + c * 3 + r * c) % 13) as f64 - 6.0) * 0.3
                        + if r == c { 0.5 } else { 0.0 }
                })
                .collect();
            let inv = nalgebra::DMatrix::from_row_slice(n, n, &a0)
                .try_inverse()
                .expect("invertible");
            let mut a = a0.clone();
            let mut piv = vec![0; n];
            assert!(linalg::lu(&mut a, n, &mut piv), "order {n}");
            let mut y = vec![0.0; n];
            comparison_solves_general(&a, &mut y);
            if n <= 8 {
                let mut z = vec![0.0; n];
                match n {
                    1 => comparison_solves::<1>(&a, &mut z),
                    2 => comparison_solves::<2>(&a, &mut z),
                    3 => comparison_solves::<3>(&a, &mut z),
                    4 => comparison_solves::<4>(&a, &mut z),
                    5 => comparison_solves::<5>(&a, &mut z),
                    6 => comparison_solves::<6>(&a, &mut z),
                    7 => comparison_solves::<7>(&a, &mut z),
                    _ => comparison_solves::<8>(&a, &mut z),
                }
                for (p, q) in y.iter().zip(&z) {
                    assert_eq!(p.to_bits(), q.to_bits(), "order {n}");
                }
            }
            for k in (0..n).rev() {
                y.swap(k, piv[k]);
            }
            for c in 0..n {
                let col: f64 = inv.column(c).iter().map(|v| v.abs()).sum();
                assert!(
                    col <= y[c] * (1.0 + 1e-12),
                    "order {n}, column {c}: {col} > {}",
                    y[c]
                );
            }
        }
    }

    #[test]
    fn the_conditioning_lower_bound_stays_below_the_indicator_and_near_it_on_the_isoglide3() {
        // Second method: the exact indicator (itself checked against nalgebra above). Over the Isoglide3's
        // workspace the bound is within a factor 10 of it (the block relies on that to skip the exact
        // indicator at most major steps); on the other mechanisms it is a bound too.
        let m = mech("isoglide3.mech.ron");
        let mut d = Data::new(&m);
        let g: Vec<f64> = m.dependent().iter().map(|&k| m.q0()[k]).collect();
        let mut checked = 0;
        for i in 0..5 {
            for j in 0..5 {
                for k in 0..5 {
                    let u = [
                        0.3 + 0.1 * i as f64,
                        0.1 + 0.075 * j as f64,
                        0.2 + 0.1 * k as f64,
                    ];
                    if m.solve_state(&mut d, &u, &[0.0; 3], &g).is_err() {
                        continue;
                    }
                    let (lb, c) = (m.conditioning_lower_bound(&mut d), m.conditioning(&mut d));
                    assert!(
                        lb <= c * (1.0 + 1e-12) && lb >= c / 10.0,
                        "{u:?}: {lb} vs {c}"
                    );
                    checked += 1;
                }
            }
        }
        assert!(checked > 100, "{checked} poses");
        for file in [
            "four_bar.mech.ron",
            "slider_crank.mech.ron",
            "rssr.mech.ron",
        ] {
            let m = mech(file);
            let mut d = Data::new(&m);
            let u: Vec<f64> = m.independent().iter().map(|&k| m.q0()[k]).collect();
            let v: Vec<f64> = m.dependent().iter().map(|&k| m.q0()[k]).collect();
            m.solve_state(&mut d, &u, &vec![0.0; u.len()], &v).unwrap();
            let (lb, c) = (m.conditioning_lower_bound(&mut d), m.conditioning(&mut d));
            assert!(lb > 0.0 && lb <= c * (1.0 + 1e-12), "{file}: {lb} vs {c}");
        }
    }

    #[test]
    fn a_shifted_evaluation_is_the_full_evaluation_at_the_shifted_point() {
        // Second method: the shifted evaluation at (u, v, Δ) must be the plain kinematics at v + Δ, i.e. the
        // poses of forward kinematics there and the velocity map of the full Jacobian there (solved with
        // nalgebra), whatever the shift's size; and the correction a major time makes, used as the shift,
        // lands on the constraints to its square.
        let m = mech("isoglide3.mech.ron");
        let mut d = Data::new(&m);
        let u = [0.6, 0.3, 0.4];
        let ud = [0.2, -0.1, 0.3];
        let g: Vec<f64> = m.dependent().iter().map(|&k| m.q0()[k]).collect();
        m.solve_state(&mut d, &u, &ud, &g).unwrap();
        let on: Vec<f64> = m.dependent().iter().map(|&k| d.q[k]).collect();
        // A state 1e-5 rad off the constraints, corrected at a "major time".
        let v: Vec<f64> = on
            .iter()
            .enumerate()
            .map(|(i, x)| x + 1e-5 * (i as f64 - 3.0))
            .collect();
        m.set_state(&mut d, &u, &ud, &v).unwrap();
        let delta = d.delta.clone();
        assert!(m.residual(&d) < 1e-9, "{}", m.residual(&d));
        assert!(m.set_state_shifted(&mut d, &u, &ud, &v, &delta).unwrap());
        assert!(m.residual(&d) < 1e-9, "{}", m.residual(&d));
        // An arbitrary shift of 1e-4 rad: compare with FK and the Jacobian at v + shift.
        let shift: Vec<f64> = (0..v.len())
            .map(|i| 1e-4 * ((i * 7 % 5) as f64 - 2.0))
            .collect();
        assert!(m.set_state_shifted(&mut d, &u, &ud, &v, &shift).unwrap());
        assert_eq!(d.delta, shift);
        let mut e = Data::new(&m);
        for (i, &k) in m.independent().iter().enumerate() {
            e.q[k] = u[i];
        }
        for (i, &k) in m.dependent().iter().enumerate() {
            e.q[k] = v[i] + shift[i];
        }
        m.fk(&mut e);
        for b in 1..m.bodies.len() {
            assert!((d.pos[b] - e.pos[b]).norm() < 1e-15, "body {b}");
            assert!((d.rot[b] - e.rot[b]).norm() < 1e-15, "body {b}");
        }
        m.jacobian_all(&mut e);
        let (r, n) = (m.sel_rows.len(), m.n_coords());
        let jv = nalgebra::DMatrix::from_fn(r, r, |i, c| e.jac[m.sel_rows[i] * n + m.dep[c]]);
        let ju = nalgebra::DMatrix::from_fn(r, u.len(), |i, c| e.jac[m.sel_rows[i] * n + m.ind[c]]);
        let nv = -jv.try_inverse().unwrap() * ju;
        for (i, &k) in m.dependent().iter().enumerate() {
            let rate: f64 = (0..u.len()).map(|c| nv[(i, c)] * ud[c]).sum();
            assert!(
                (d.qd[k] - rate).abs() < 1e-12,
                "coordinate {k}: {} vs {rate}",
                d.qd[k]
            );
        }
        // A point far off the constraints is left to the caller's correction.
        let far: Vec<f64> = vec![0.1; v.len()];
        assert!(!m.set_state_shifted(&mut d, &u, &ud, &v, &far).unwrap());
    }

    #[test]
    fn a_non_finite_coordinate_is_reported_as_such_not_as_a_singular_configuration() {
        // A NaN dependent coordinate: the residual is NaN (not the other rows' largest), and the state
        // update says the coordinates are not finite instead of blaming the Jacobian.
        let m = mech("isoglide3.mech.ron");
        let mut d = Data::new(&m);
        let u: Vec<f64> = m.independent().iter().map(|&k| m.q0()[k]).collect();
        let mut v: Vec<f64> = m.dependent().iter().map(|&k| m.q0()[k]).collect();
        let ud = vec![0.0; u.len()];
        m.set_state(&mut d, &u, &ud, &v).unwrap();
        assert!(m.residual(&d) < 1e-9);
        v[2] = f64::NAN;
        let e = m.set_state(&mut d, &u, &ud, &v).unwrap_err().to_string();
        assert!(e.contains("not finite"), "{e}");
        d.q[m.dependent()[2]] = f64::NAN;
        m.fk(&mut d);
        assert!(m.residual(&d).is_nan());
    }

    #[test]
    fn the_aligned_axis_kinematics_equals_rodrigues_and_the_matrix_product() {
        // Every Isoglide3 and four-bar joint turns or slides about a body axis. With that shortcut switched
        // off, the forward kinematics takes the general path (Rodrigues' formula and a matrix product);
        // both give the same poses and axes to rounding, at states off the assembly with angles in every
        // quadrant.
        for file in [
            "isoglide3.mech.ron",
            "four_bar.mech.ron",
            "double_pendulum.mech.ron",
        ] {
            let fast = mech(file);
            assert!(
                fast.joints.iter().any(|j| j.ab_axis.is_some()),
                "{file}: some joint is aligned"
            );
            let mut general = fast.clone();
            for j in &mut general.joints {
                j.ab_axis = None;
            }
            let (mut a, mut b) = (Data::new(&fast), Data::new(&general));
            for s in [0.3, 1.9, -2.8, 4.4] {
                for (k, q) in a.q.iter_mut().enumerate() {
                    *q += s * (k as f64 + 1.0).sin();
                }
                b.q.copy_from_slice(&a.q);
                fast.fk(&mut a);
                general.fk(&mut b);
                let close = |x: &V3, y: &V3| (x - y).amax() <= 4.0 * f64::EPSILON;
                for i in 0..fast.bodies.len() {
                    assert!(
                        (a.rot[i] - b.rot[i]).amax() <= 4.0 * f64::EPSILON,
                        "{file}: body {i}"
                    );
                    assert!(close(&a.pos[i], &b.pos[i]), "{file}: body {i}");
                }
                for k in 0..fast.n_coords() {
                    assert!(
                        close(&a.z[k], &b.z[k]) && close(&a.o[k], &b.o[k]),
                        "{file}: {k}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_batched_selected_jacobian_equals_the_row_by_row_one() {
        // Point, dot and point-on-plane rows (the slider-crank closed at its prismatic joint), on open
        // states off the assembly: every entry equal to the row-by-row Jacobian's (`==`, so the sign of a
        // zero may differ).
        let crank = mech_text("slider_crank.mech.ron").replace(
            "axis: (1, 0, 0), initial: 0.39)",
            "axis: (1, 0, 0), initial: 0.39, cut: true)",
        );
        let mut kinds = [false; 3];
        for (text, name) in [
            (mech_text("isoglide3.mech.ron"), "isoglide3.mech.ron"),
            (mech_text("four_bar.mech.ron"), "four_bar.mech.ron"),
            (crank, "slider_crank_cut.mech.ron"),
        ] {
            let m = crate::parse(&text, name).unwrap();
            let mut d = Data::new(&m);
            for (k, q) in d.q.iter_mut().enumerate() {
                *q += 0.05 * (k as f64 + 1.0).sin();
            }
            m.fk(&mut d);
            let n = m.n_coords();
            let mut js = vec![0.0; m.sel_rows.len() * n];
            m.selected_jacobian(&mut d, &mut js);
            let mut row = vec![0.0; n];
            for (i, &r) in m.sel_rows.iter().enumerate() {
                let kind = &m.rows[r].kind;
                kinds[match kind {
                    RowKind::Point(_) => 0,
                    RowKind::Dot { .. } => 1,
                    _ => 2,
                }] = true;
                m.row_jac(&d, &m.rows[r], &mut row);
                assert!(row.iter().any(|&x| x != 0.0), "{name}: row {r}");
                for k in 0..n {
                    assert!(
                        js[i * n + m.jcol[k]] == row[k],
                        "{name}: row {r} ({kind:?}), coordinate {k}"
                    );
                }
            }
        }
        assert_eq!(kinds, [true; 3], "every row kind is covered");
    }

    #[test]
    fn batched_velocity_product_terms_equal_the_row_by_row_ones() {
        // The slider-crank with its prismatic joint as the loop-closing one (point-on-plane and dot rows).
        let text = mech_text("slider_crank.mech.ron").replace(
            "axis: (1, 0, 0), initial: 0.39)",
            "axis: (1, 0, 0), initial: 0.39, cut: true)",
        );
        let m = crate::parse(&text, "slider_crank_cut.mech.ron").unwrap();
        assert!(
            m.rows
                .iter()
                .any(|r| matches!(r.kind, RowKind::Perp { .. }))
        );
        let mut d = Data::new(&m);
        let g: Vec<f64> = m.dependent().iter().map(|&k| m.q0()[k]).collect();
        m.solve_state(&mut d, &[0.7], &[3.0], &g).unwrap();
        m.accel_offset(&mut d);
        let r = m.sel_rows.len();
        let mut gam: Vec<f64> = m
            .sel_rows
            .iter()
            .map(|&row| -m.row_gamma(&d, &m.rows[row]))
            .collect();
        linalg::lu_solve(&d.lu[..r * r], r, &d.piv[..r], &mut gam);
        for (i, &k) in m.dep.iter().enumerate() {
            assert!(
                (d.gv[k] - gam[i]).abs() < 1e-12,
                "{} vs {}",
                d.gv[k],
                gam[i]
            );
        }
        assert!(
            gam.iter().any(|x| x.abs() > 1e-3),
            "a nonzero velocity-product term"
        );
    }

    #[test]
    fn row_rates_from_body_velocities_equal_jacobian_rows_times_rates() {
        // Two independent computations of J q̇: the Jacobian row (path columns) and the body velocities.
        let m = mech("slider_crank.mech.ron");
        let mut d = Data::new(&m);
        let g: Vec<f64> = m.dependent().iter().map(|&k| m.q0()[k]).collect();
        m.solve_state(&mut d, &[0.7], &[3.0], &g).unwrap();
        // Perturb the rates off the constraint manifold so every row has a nonzero rate.
        for (k, v) in d.qd.iter_mut().enumerate() {
            *v += 0.1 * (k as f64 + 1.0);
        }
        m.velocities(&mut d);
        m.jacobian_all(&mut d);
        let n = m.n_coords();
        let rows: Vec<Row> = m
            .rows
            .iter()
            .copied()
            .chain(m.cut_coord.iter().flatten().copied())
            .collect();
        for r in &rows {
            let mut jr = vec![0.0; n];
            m.row_jac(&d, r, &mut jr);
            let a: f64 = jr.iter().zip(&d.qd).map(|(x, y)| x * y).sum();
            let b = m.row_rate(&d, r);
            assert!((a - b).abs() < 1e-13, "{r:?}: {a} vs {b}");
        }
    }
}
