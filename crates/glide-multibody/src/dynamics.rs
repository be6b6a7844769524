//! Equations of motion: the composite-rigid-body mass matrix, Newton–Euler bias forces, applied joint forces,
//! forward dynamics reduced onto the independent coordinates, inverse dynamics, minimum-norm constraint
//! multipliers, joint reaction wrenches and energies.

use crate::data::Data;
use crate::error::MechError;
use crate::linalg;
use crate::model::{InertiaKind, M3, Mechanism, Row, V3};
use crate::spec::{Actuation, JointKind};

/// A wrench: moment about the world origin and force, world coordinates.
type Wrench = (V3, V3);

/// `R I Rᵀ` for a symmetric `I` of the given kind. An isotropic `I` is returned as is; an axial one is
/// `a 1 + c ê êᵀ` with `ê` a column of `R` (equal to the full product to rounding, since `R Rᵀ = 1` to
/// rounding); a diagonal one scales the columns of `R` (the same numbers as the full product, whose other
/// terms are exact zeros). Only the six distinct entries are computed.
#[inline]
fn rotated_inertia(r: &M3, i: &M3, kind: InertiaKind) -> M3 {
    let a = match kind {
        InertiaKind::Isotropic => return *i,
        InertiaKind::Axial { i, a, c } => {
            let e = r.column(i);
            let ce = e * c;
            let (xy, xz, yz) = (ce[0] * e[1], ce[0] * e[2], ce[1] * e[2]);
            return M3::new(
                a + ce[0] * e[0],
                xy,
                xz,
                xy,
                a + ce[1] * e[1],
                yz,
                xz,
                yz,
                a + ce[2] * e[2],
            );
        }
        InertiaKind::Diagonal => {
            let (x, y, z) = (i[(0, 0)], i[(1, 1)], i[(2, 2)]);
            M3::new(
                r[(0, 0)] * x,
                r[(0, 1)] * y,
                r[(0, 2)] * z,
                r[(1, 0)] * x,
                r[(1, 1)] * y,
                r[(1, 2)] * z,
                r[(2, 0)] * x,
                r[(2, 1)] * y,
                r[(2, 2)] * z,
            )
        }
        InertiaKind::General => r * i,
    };
    let e =
        |p: usize, q: usize| a[(p, 0)] * r[(q, 0)] + a[(p, 1)] * r[(q, 1)] + a[(p, 2)] * r[(q, 2)];
    let (xx, xy, xz, yy, yz, zz) = (e(0, 0), e(0, 1), e(0, 2), e(1, 1), e(1, 2), e(2, 2));
    M3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz)
}

impl Mechanism {
    /// World-axes inertias of the bodies into `d` (after [`Mechanism::fk`], which leaves the centres of
    /// mass).
    ///
    /// A body that cannot rotate (no revolute coordinate on its path), or whose inertia is isotropic, keeps
    /// the world inertia computed at the first call.
    pub fn world_inertias(&self, d: &mut Data) {
        self.inertias_turning(d, &self.turns_inertia);
    }

    /// The world inertias of the bodies marked in `turning` (all of them at the first call). The centres of
    /// mass are the poses' ([`Mechanism::fk`] and the pose update keep them with the poses).
    #[inline]
    fn inertias_turning(&self, d: &mut Data, turning: &[bool]) {
        for (b, body) in self.bodies.iter().enumerate().skip(1) {
            if turning[b] || !d.iw_ready {
                d.iw[b] = rotated_inertia(&d.rot[b], &body.inertia, self.inertia_kind[b]);
            }
        }
        d.iw_ready = true;
    }

    /// Mass matrix into `d.mass` (composite rigid bodies in world coordinates; after [`Mechanism::fk`]).
    pub fn mass_matrix(&self, d: &mut Data) {
        self.world_inertias(d);
        self.composite_mass_matrix(d);
    }

    /// [`Mechanism::mass_matrix`] with the world inertias already computed.
    fn composite_mass_matrix(&self, d: &mut Data) {
        let n = self.n_coords();
        d.cm[0] = 0.0;
        d.ch[0] = V3::zeros();
        d.cj[0] = crate::model::M3::zeros();
        for (b, body) in self.bodies.iter().enumerate().skip(1) {
            let c = d.cw[b];
            let m = body.mass;
            d.cm[b] = m;
            d.ch[b] = c * m;
            // Rotational inertia about the world origin: I_c + m (|c|² 1 − c cᵀ).
            d.cj[b] =
                d.iw[b] + (crate::model::M3::identity() * c.norm_squared() - c * c.transpose()) * m;
        }
        for &j in self.tree.iter().rev() {
            let (p, c) = (self.joints[j].parent, self.joints[j].child);
            let (cm, ch, cj) = (d.cm[c], d.ch[c], d.cj[c]);
            d.cm[p] += cm;
            d.ch[p] += ch;
            d.cj[p] += cj;
        }
        d.mass[..n * n].fill(0.0);
        for &j in &self.tree {
            let jt = &self.joints[j];
            let Some(k) = jt.coord else { continue };
            let b = jt.child;
            let (m, h, jj) = (d.cm[b], d.ch[b], d.cj[b]);
            // F = I_C s: top (moment) = J ω + h × v, bottom (force) = m v − h × ω.
            let (w, v) = self.motion_axis(d, k);
            let (top, bot) = (jj * w + h.cross(&v), v * m - h.cross(&w));
            for &l in &self.path[b] {
                let v = self.s_dot(d, l, &top, &bot);
                d.mass[l * n + k] = v;
                d.mass[k * n + l] = v;
            }
            d.mass[k * n + k] += jt.armature;
        }
    }

    /// `s_lᵀ (N, F)` for coordinate `l`.
    #[inline]
    fn s_dot(&self, d: &Data, l: usize, n: &V3, f: &V3) -> f64 {
        match self.joints[self.coord_joint[l]].kind {
            JointKind::Revolute => d.z[l].dot(&(n - d.o[l].cross(f))),
            _ => d.z[l].dot(f),
        }
    }

    /// Net wrench (about the origin) needed by body `b` for its current accelerations, minus gravity.
    #[inline]
    fn body_wrench(&self, d: &Data, b: usize) -> Wrench {
        let body = &self.bodies[b];
        let c = d.cw[b];
        let a = d.point_acceleration(b, &c);
        let f = (a - self.gravity) * body.mass;
        let iw = d.iw[b];
        let w = d.w[b];
        let n = iw * d.al[b] + w.cross(&(iw * w));
        (n + c.cross(&f), f)
    }

    /// Bias forces `c(q, q̇)` (Coriolis, centrifugal, gravity) into `d.bias`, by Newton–Euler with q̈ = 0
    /// (after positions and velocities, e.g. [`Mechanism::solve_state`]). The forward dynamics does not need
    /// them; this is for inspection and the tests' second method.
    pub fn bias_forces(&self, d: &mut Data) {
        self.world_inertias(d);
        self.accelerations(d, false);
        self.tree_forces(d);
        let n = self.n_coords();
        d.bias[..n].copy_from_slice(&d.t1[..n]);
    }

    /// Newton–Euler backward pass at the body accelerations in `d`: each coordinate's generalized force
    /// `s_kᵀ W_subtree` (without armature) into `d.t1` (after the world inertias).
    fn tree_forces(&self, d: &mut Data) {
        for b in 1..self.bodies.len() {
            let (n, f) = self.body_wrench(d, b);
            d.ns[b] = n;
            d.fs[b] = f;
        }
        d.ns[0] = V3::zeros();
        d.fs[0] = V3::zeros();
        for &j in self.tree.iter().rev() {
            let jt = &self.joints[j];
            let (p, c) = (jt.parent, jt.child);
            let (n, f) = (d.ns[c], d.fs[c]);
            if let Some(k) = jt.coord {
                d.t1[k] = self.s_dot(d, k, &n, &f);
            }
            d.ns[p] += n;
            d.fs[p] += f;
        }
    }

    /// Generalized force of a joint's spring, damper and limit stops at position `q` and rate `qd`.
    #[inline]
    fn passive_force(jt: &crate::model::Joint, q: f64, qd: f64) -> f64 {
        let mut f = -jt.spring * (q - jt.rest) - jt.damping * qd;
        if let Some((lo, hi)) = jt.limits {
            let (ks, cs) = jt.stop;
            if q < lo {
                f += (ks * (lo - q) - cs * qd).max(0.0);
            } else if q > hi {
                f += (ks * (hi - q) - cs * qd).min(0.0);
            }
        }
        f
    }

    /// Position and rate of a cut joint's coordinate (after positions and velocities).
    fn cut_coord_state(&self, d: &mut Data, row: &Row) -> (f64, f64) {
        (self.row_phi(d, row), self.row_rate(d, row))
    }

    /// Applied generalized forces into `d.applied`: actuation `force` (one per actuated joint, file order),
    /// springs, dampers and limit stops, on tree and cut joints (after positions and velocities).
    pub fn applied_forces(&self, d: &mut Data, force: &[f64]) {
        let n = self.n_coords();
        linalg::zero_short(&mut d.applied[..n]);
        for &k in &self.passive {
            let jt = &self.joints[self.coord_joint[k]];
            d.applied[k] = Self::passive_force(jt, d.q[k], d.qd[k]);
        }
        for (a, &j) in self.actuated.iter().enumerate() {
            if let Some(k) = self.joints[j].coord {
                d.applied[k] += force.get(a).copied().unwrap_or(0.0);
            }
        }
        for (ci, &j) in self.cuts.iter().enumerate() {
            let Some(row) = &self.cut_coord[ci] else {
                continue;
            };
            let jt = &self.joints[j];
            let mut tau = 0.0;
            let passive = jt.spring != 0.0 || jt.damping != 0.0 || jt.limits.is_some();
            if passive {
                let (q, qd) = self.cut_coord_state(d, row);
                tau += Self::passive_force(jt, q, qd);
            }
            if jt.actuation == Actuation::Force
                && let Some(a) = self.actuated.iter().position(|&x| x == j)
            {
                tau += force.get(a).copied().unwrap_or(0.0);
            }
            if tau != 0.0 {
                let mut jr = std::mem::take(&mut d.t2);
                self.row_jac(d, row, &mut jr[..n]);
                for k in 0..n {
                    d.applied[k] += tau * jr[k];
                }
                d.t2 = jr;
            }
        }
    }

    /// `M`, `c`, `Q` and the q̈ = 0 offset at the state left by [`Mechanism::solve_state`].
    #[cfg(test)]
    fn prepare(&self, d: &mut Data, force: &[f64]) {
        self.world_inertias(d);
        self.accel_offset(d);
        self.composite_mass_matrix(d);
        self.bias_forces(d);
        self.applied_forces(d, force);
    }

    /// `M N` into `d.mn`.
    fn mass_times_n(&self, d: &mut Data) {
        let n = self.n_coords();
        let ni = self.ind.len();
        d.mn[..n * ni].fill(0.0);
        for i in 0..n {
            for &k in &self.related[i] {
                let m = d.mass[i * n + k];
                for c in 0..ni {
                    d.mn[i * ni + c] += m * d.nmat[k * ni + c];
                }
            }
        }
    }

    /// Forward dynamics at the state left by [`Mechanism::solve_state`]: accelerations of every coordinate
    /// into `d.qdd` and of the free independent ones returned in `udd`. `force`: one per actuated joint;
    /// `driven_acc`: accelerations of the motion-driven joints.
    ///
    /// Projected Newton–Euler (Kane's equations in the free coordinates): with `q̈ = N ü + q̈₀`, each body's
    /// velocity columns `J_b N` and its Newton–Euler wrench at `q̈₀` give the reduced mass matrix
    /// `Σ_b (J_b N)ᵀ M_b (J_b N)` and right-hand side `Nᵀ Q − Σ_b (J_b N)ᵀ W_b(q̈₀)` directly, without the
    /// coordinate mass matrix (the composite-rigid-body `Nᵀ M N` of [`Mechanism::reduced_mass`] is the
    /// second method the tests compare with).
    pub fn forward_dynamics(
        &self,
        d: &mut Data,
        force: &[f64],
        driven_acc: &[f64],
        udd: &mut [f64],
    ) -> Result<(), MechError> {
        self.free_accelerations(d, force, driven_acc, udd)?;
        self.complete_accelerations(d);
        Ok(())
    }

    /// [`Mechanism::forward_dynamics`]'s free accelerations `ü` alone, without every coordinate's `q̈`
    /// (what a solver's derivative needs): `d.qdd` is left at `q̈₀`, the part the free accelerations do not
    /// move.
    pub fn free_accelerations(
        &self,
        d: &mut Data,
        force: &[f64],
        driven_acc: &[f64],
        udd: &mut [f64],
    ) -> Result<(), MechError> {
        self.projection_inputs(d, force, driven_acc);
        let nf = self.n_free;
        match nf {
            0 => {}
            1 => self.project::<1>(d, nf),
            2 => self.project::<2>(d, nf),
            3 => self.project::<3>(d, nf),
            4 => self.project::<4>(d, nf),
            5..=8 => self.project::<8>(d, nf),
            9..=64 => self.project::<64>(d, nf),
            _ => {
                return Err(MechError::Solve(format!(
                    "forward dynamics supports up to 64 free coordinates; this mechanism has {nf}"
                )));
            }
        }
        self.solve_reduced(d, udd)
    }

    /// Solves the reduced system in `d.red`, `d.rhs` (`nf × nf`, symmetric) for the free accelerations `udd`
    /// by `L D Lᵀ` (`ü` left in `d.rhs` too).
    fn solve_reduced(&self, d: &mut Data, udd: &mut [f64]) -> Result<(), MechError> {
        let nf = self.n_free;
        let red = &mut d.red[..nf * nf];
        if !linalg::ldl(red, nf) {
            return Err(MechError::Solve(
                "the reduced mass matrix is not positive definite (a body without inertia in some direction, \
                 or a singular configuration)"
                    .into(),
            ));
        }
        linalg::ldl_solve(red, nf, &mut d.rhs[..nf]);
        linalg::copy_short(&mut udd[..nf], &d.rhs[..nf]);
        Ok(())
    }

    /// Adds `N ü` (the free accelerations [`Mechanism::free_accelerations`] left in `d.rhs`) to `d.qdd`.
    fn complete_accelerations(&self, d: &mut Data) {
        let n = self.n_coords();
        let ni = self.ind.len();
        let nf = self.n_free;
        for k in 0..n {
            let mut s = 0.0;
            for a in 0..nf {
                s += d.nmat[k * ni + a] * d.rhs[a];
            }
            d.qdd[k] += s;
        }
    }

    /// What [`Mechanism::project`] needs: the world inertias (but those of bodies turning about a fixed
    /// axis, which stay as they were), the q̈ = 0 accelerations and offset, the
    /// applied forces, and the known part of q̈, `q̈₀ = N_P ü_P + g`, in `d.qdd`.
    fn projection_inputs(&self, d: &mut Data, force: &[f64], driven_acc: &[f64]) {
        // The bodies turning about a fixed axis need no world inertia (their moment about it is constant),
        // and the ones that do not turn keep theirs: often none is left to update.
        if !d.iw_ready || self.any_turns_inertia_freely {
            self.inertias_turning(d, &self.turns_inertia_freely);
        }
        self.accel_offset(d);
        self.applied_forces(d, force);
        let ni = self.ind.len();
        let nf = self.n_free;
        for k in 0..self.n_coords() {
            let mut s = d.gv[k];
            for (p, &a) in driven_acc.iter().enumerate() {
                s += d.nmat[k * ni + nf + p] * a;
            }
            d.qdd[k] = s;
        }
    }

    /// The reduced mass matrix and right-hand side of the projected equations into `d.red` (row-major
    /// `nf × nf`) and `d.rhs`, in one pass down the tree (after the q̈ = 0 accelerations, the world inertias,
    /// the applied forces and `d.qdd = q̈₀`).
    ///
    /// Per tree joint, the child body's velocity columns of the free coordinates `J_b N` (kept in `d.jw`,
    /// `d.jv` for the descendants; the angular ones of a body turning about a fixed axis as scalars in
    /// `d.jo`, and none for a body that does not rotate) and the spatial acceleration `q̈₀` adds to the velocity-product one (in
    /// `d.dal`, `d.da0`); then the body's share: `(J_b N)ᵀ M_b (J_b N)` and `−(J_b N)ᵀ W_b(q̈₀)`.
    ///
    /// `F` is the number of free coordinates for `F ≤ 4` (loops of known length, unrolled); above, `F` is
    /// a capacity and `nf_dyn` the count.
    // Not inlined: the large-capacity variants' stack arrays (37 KB for 64) would otherwise size, and
    // probe, the caller's frame on every call.
    #[inline(never)]
    pub(crate) fn project<const F: usize>(&self, d: &mut Data, nf_dyn: usize) {
        let nf = if F <= 4 { F } else { nf_dyn };
        debug_assert!(nf == nf_dyn && nf <= F);
        let n = self.n_coords();
        let ni = self.ind.len();
        let mut red = [[0.0f64; F]; F];
        let mut rhs = [0.0f64; F];
        // Coordinate forces: Nᵀ (Q − armature q̈₀), and the armature's mass.
        for k in 0..n {
            let nk = &d.nmat[k * ni..k * ni + nf];
            let arm = self.joints[self.coord_joint[k]].armature;
            let qk = d.applied[k] - arm * d.qdd[k];
            for a in 0..nf {
                rhs[a] += nk[a] * qk;
            }
            if arm != 0.0 {
                for a in 0..nf {
                    for b in 0..=a {
                        red[a][b] += arm * nk[a] * nk[b];
                    }
                }
            }
        }
        // The ground's columns (only its linear ones are read: it does not rotate).
        for a in 0..nf {
            d.jv[a] = V3::zeros();
        }
        d.dal[0] = V3::zeros();
        d.da0[0] = V3::zeros();
        let mut cv = [V3::zeros(); F];
        for &j in &self.tree {
            let jt = &self.joints[j];
            let (p, b) = (jt.parent, jt.child);
            cv[..nf].copy_from_slice(&d.jv[p * ni..p * ni + nf]);
            let (mut dal, mut da0) = (d.dal[p], d.da0[p]);
            let axis = jt.coord.map(|k| (k, self.motion_axis(d, k)));
            if let Some((k, (_, sv))) = axis {
                let nk = &d.nmat[k * ni..k * ni + nf];
                for a in 0..nf {
                    cv[a] += sv * nk[a];
                }
                da0 += sv * d.qdd[k];
            }
            d.jv[b * ni..b * ni + nf].copy_from_slice(&cv[..nf]);
            // The body's share, about its centre of mass c: the column's velocity of c is v_a + ω_a × c,
            // and (J_b N)ᵀ W = ω_a · n_c + v_c,a · f.
            let c = d.cw[b];
            let m = self.bodies[b].mass;
            if !self.rotates[b] {
                // No angular velocity, acceleration or columns (its joint, if any, is prismatic): a
                // particle's share.
                d.dal[b] = dal;
                d.da0[b] = da0;
                let f = (d.a0[b] + da0 - self.gravity) * m;
                if let Some(a) = self.unit_col[b] {
                    // Moved by free coordinate `a` alone: only its column is nonzero. (Each array entry
                    // by a constant index: one by the run-time `a` would keep the arrays in memory.)
                    for aa in 0..nf {
                        if aa == a {
                            let v = cv[aa];
                            rhs[aa] -= v.dot(&f);
                            red[aa][aa] += m * v.dot(&v);
                        }
                    }
                    continue;
                }
                for a in 0..nf {
                    rhs[a] -= cv[a].dot(&f);
                    for bb in 0..=a {
                        red[a][bb] += m * cv[a].dot(&cv[bb]);
                    }
                }
                continue;
            }
            if let Some((k, (sw, _))) = axis {
                dal += sw * d.qdd[k];
            }
            d.dal[b] = dal;
            d.da0[b] = da0;
            let w = d.w[b];
            let al = d.al[b] + dal;
            let ac = d.a0[b] + da0 + al.cross(&c) + w.cross(&(d.v0[b] + w.cross(&c)));
            let f = (ac - self.gravity) * m;
            if let Some((e, je)) = self.fixed_axis[b] {
                // Turning about the fixed direction e only: the angular columns are e o_a (their scalars
                // kept in `d.jo`; the parent turns about e too, or not at all), ω and α are along e, so
                // ω_a · (I α + ω × I ω) = o_a J α and ω_a · I ω_b = o_a o_b J, with J = eᵀ I e.
                let mut om = [0.0f64; F];
                if self.fixed_axis[p].is_some() {
                    om[..nf].copy_from_slice(&d.jo[p * ni..p * ni + nf]);
                }
                if let Some((k, (sw, _))) = axis {
                    let s = sw.dot(&e);
                    let nk = &d.nmat[k * ni..k * ni + nf];
                    for a in 0..nf {
                        om[a] += s * nk[a];
                    }
                }
                d.jo[b * ni..b * ni + nf].copy_from_slice(&om[..nf]);
                let ja = je * al.dot(&e);
                let ec = e.cross(&c);
                for a in 0..nf {
                    let o = om[a];
                    cv[a] += ec * o;
                    rhs[a] -= o * ja + cv[a].dot(&f);
                    for bb in 0..=a {
                        red[a][bb] += m * cv[a].dot(&cv[bb]) + je * o * om[bb];
                    }
                }
                continue;
            }
            // Turning freely: the angular columns are the parent's (none if it does not rotate, e o_a if
            // it turns about e) plus this joint's.
            let mut cw = [V3::zeros(); F];
            if let Some((e, _)) = self.fixed_axis[p] {
                for a in 0..nf {
                    cw[a] = e * d.jo[p * ni + a];
                }
            } else if self.rotates[p] {
                cw[..nf].copy_from_slice(&d.jw[p * ni..p * ni + nf]);
            }
            if let Some((k, (sw, _))) = axis {
                let nk = &d.nmat[k * ni..k * ni + nf];
                for a in 0..nf {
                    cw[a] += sw * nk[a];
                }
            }
            d.jw[b * ni..b * ni + nf].copy_from_slice(&cw[..nf]);
            let iw = &d.iw[b];
            let nc = iw * al + w.cross(&(iw * w));
            let mut ia = [V3::zeros(); F];
            for a in 0..nf {
                let wa = cw[a];
                cv[a] += wa.cross(&c);
                ia[a] = iw * wa;
                rhs[a] -= wa.dot(&nc) + cv[a].dot(&f);
                for bb in 0..=a {
                    red[a][bb] += m * cv[a].dot(&cv[bb]) + wa.dot(&ia[bb]);
                }
            }
        }
        for a in 0..nf {
            for bb in 0..=a {
                d.red[a * nf + bb] = red[a][bb];
                d.red[bb * nf + a] = red[a][bb];
            }
            d.rhs[a] = rhs[a];
        }
    }

    /// The former forward dynamics through the coordinate mass matrix (composite rigid bodies, `Nᵀ M N`):
    /// the second method the projected one is tested against.
    #[cfg(test)]
    pub(crate) fn forward_dynamics_crba(
        &self,
        d: &mut Data,
        force: &[f64],
        driven_acc: &[f64],
        udd: &mut [f64],
    ) -> Result<(), MechError> {
        self.prepare(d, force);
        let n = self.n_coords();
        let ni = self.ind.len();
        let nf = self.n_free;
        // Known part of q̈: N_P ü_P + g.
        for k in 0..n {
            let mut s = d.gv[k];
            for (p, &a) in driven_acc.iter().enumerate() {
                s += d.nmat[k * ni + nf + p] * a;
            }
            d.qdd[k] = s;
        }
        // r = Q − c − M q̈_known.
        for i in 0..n {
            let mut s = d.applied[i] - d.bias[i];
            for &k in &self.related[i] {
                s -= d.mass[i * n + k] * d.qdd[k];
            }
            d.t1[i] = s;
        }
        self.mass_times_n(d);
        for a in 0..nf {
            let mut s = 0.0;
            for k in 0..n {
                s += d.nmat[k * ni + a] * d.t1[k];
            }
            d.rhs[a] = s;
            for b in 0..nf {
                let mut s = 0.0;
                for k in 0..n {
                    s += d.nmat[k * ni + a] * d.mn[k * ni + b];
                }
                d.red[a * nf + b] = s;
            }
        }
        self.solve_reduced(d, udd)?;
        self.complete_accelerations(d);
        Ok(())
    }

    /// The right-hand side of the free independent coordinates: positions and velocities from (`u`, `ud`)
    /// (independent order: free, then driven), then forward dynamics; `guess` starts the position solve.
    #[allow(clippy::too_many_arguments)]
    pub fn rhs(
        &self,
        d: &mut Data,
        u: &[f64],
        ud: &[f64],
        force: &[f64],
        driven_acc: &[f64],
        guess: &[f64],
        udd: &mut [f64],
    ) -> Result<(), MechError> {
        self.solve_state(d, u, ud, guess)?;
        self.forward_dynamics(d, force, driven_acc, udd)
    }

    /// The reduced mass matrix `Nᵀ M N` of the free independent coordinates, row-major (after
    /// [`Mechanism::forward_dynamics`] or [`Mechanism::inverse_dynamics`]).
    pub fn reduced_mass(&self, d: &mut Data) -> Vec<f64> {
        self.mass_matrix(d);
        self.mass_times_n(d);
        let n = self.n_coords();
        let ni = self.ind.len();
        let nf = self.n_free;
        let mut out = vec![0.0; nf * nf];
        for a in 0..nf {
            for b in 0..nf {
                out[a * nf + b] = (0..n).map(|k| d.nmat[k * ni + a] * d.mn[k * ni + b]).sum();
            }
        }
        out
    }

    /// Inverse dynamics at the state left by [`Mechanism::solve_state`]: the actuated joints' forces (file
    /// order, into `force`) that give the independent coordinates the accelerations `udd`; `d.qdd` holds
    /// every coordinate's acceleration. Needs as many actuated joints as free coordinates (and no driven
    /// joints).
    pub fn inverse_dynamics(
        &self,
        d: &mut Data,
        udd: &[f64],
        force: &mut [f64],
    ) -> Result<(), MechError> {
        let na = self.actuated.len();
        let nf = self.n_free;
        if na != nf || self.ind.len() != nf {
            return Err(MechError::Solve(format!(
                "inverse dynamics needs as many force-actuated joints as degrees of freedom ({nf}) and no \
                 motion-driven joints; this mechanism has {na} actuated and {} driven",
                self.ind.len() - nf
            )));
        }
        let zero = [0.0; 64];
        if na > 64 {
            return Err(MechError::Solve("more than 64 actuated joints".into()));
        }
        self.world_inertias(d);
        self.accel_offset(d);
        self.applied_forces(d, &zero[..na]);
        let n = self.n_coords();
        let ni = self.ind.len();
        for k in 0..n {
            let mut s = d.gv[k];
            for a in 0..ni {
                s += d.nmat[k * ni + a] * udd[a];
            }
            d.qdd[k] = s;
        }
        // R = M q̈ + c − Q_passive; Nᵀ R = Nᵀ E_A τ.
        self.residual_forces(d);
        for a in 0..ni {
            d.rhs[a] = (0..n).map(|k| d.nmat[k * ni + a] * d.t1[k]).sum();
        }
        // Columns of E_A: unit coordinate vectors, or a cut joint's coordinate row.
        for (c, &j) in self.actuated.iter().enumerate() {
            let jt = &self.joints[j];
            if let Some(k) = jt.coord {
                for a in 0..ni {
                    d.red[a * na + c] = d.nmat[k * ni + a];
                }
            } else {
                let ci = jt.cut.unwrap_or(0);
                let row = self.cut_coord[ci].expect("actuated cut joints have a coordinate");
                let mut jr = std::mem::take(&mut d.t2);
                self.row_jac(d, &row, &mut jr[..n]);
                for a in 0..ni {
                    d.red[a * na + c] = (0..n).map(|k| d.nmat[k * ni + a] * jr[k]).sum();
                }
                d.t2 = jr;
            }
        }
        let mut piv = [0usize; 64];
        if !linalg::lu(&mut d.red[..na * na], na, &mut piv[..na]) {
            return Err(MechError::Solve(
                "the actuated joints do not control every degree of freedom here (actuation singularity)".into(),
            ));
        }
        linalg::lu_solve(&d.red[..na * na], na, &piv[..na], &mut d.rhs[..na]);
        force[..na].copy_from_slice(&d.rhs[..na]);
        Ok(())
    }

    /// Constraint multipliers of every row into `d.lambda` (minimum norm: with redundant constraints the split
    /// is statically indeterminate and this is the least-squares one), and the motion-driven joints' forces
    /// into `drive` (after [`Mechanism::forward_dynamics`] with the same inputs). Solves `Jᵀ λ = M q̈ + c − Q`.
    pub fn multipliers(&self, d: &mut Data, drive: &mut [f64]) {
        let n = self.n_coords();
        let nr = self.rows.len();
        let r = self.sel_rows.len();
        // The forward dynamics leaves the world inertias of bodies turning about a fixed axis unset.
        self.world_inertias(d);
        self.residual_forces(d);
        d.lambda[..nr].fill(0.0);
        if r > 0 {
            // λ_S = J_Vᵀ⁻¹ R_V.
            for (i, &k) in self.dep.iter().enumerate() {
                d.kap[i] = d.t1[k];
            }
            linalg::lu_solve_t(&d.lu[..r * r], r, &d.piv[..r], &mut d.kap[..r]);
            for (i, &row) in self.sel_rows.iter().enumerate() {
                d.lambda[row] = d.kap[i];
            }
        }
        // Driven joints: τ_P = R_P − J_Pᵀ λ_S.
        for (p, &k) in self.ind[self.n_free..].iter().enumerate() {
            let mut s = d.t1[k];
            for (i, &row) in self.sel_rows.iter().enumerate() {
                s -= d.jsel[i * n + self.jcol[k]] * d.lambda[row];
            }
            drive[p] = s;
        }
        // Minimum norm: remove the components along the null space of Jᵀ, spanned by one vector per
        // redundant row η_d = e_d − Σ κ_i e_{S_i} with J_Vᵀ κ = (J_d)_V, orthonormalised (Gram–Schmidt) in
        // `d.nullb`, one row of `nr` per vector.
        if nr == r || r == 0 {
            return;
        }
        let mut nb = 0;
        let mut jr = std::mem::take(&mut d.t2);
        let mut basis = std::mem::take(&mut d.nullb);
        for row in (0..nr).filter(|x| !self.sel_rows.contains(x)) {
            self.row_jac(d, &self.rows[row], &mut jr[..n]);
            for (i, &kd) in self.dep.iter().enumerate() {
                d.kap[i] = jr[kd];
            }
            linalg::lu_solve_t(&d.lu[..r * r], r, &d.piv[..r], &mut d.kap[..r]);
            let (done, rest) = basis.split_at_mut(nb * nr);
            let v = &mut rest[..nr];
            v.fill(0.0);
            v[row] = 1.0;
            for (i, &s) in self.sel_rows.iter().enumerate() {
                v[s] = -d.kap[i];
            }
            for b in done.chunks_exact(nr) {
                let p: f64 = b.iter().zip(v.iter()).map(|(x, y)| x * y).sum();
                for (x, y) in v.iter_mut().zip(b) {
                    *x -= p * y;
                }
            }
            let norm: f64 = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            if norm > 1e-12 {
                for x in v.iter_mut() {
                    *x /= norm;
                }
                nb += 1;
            }
        }
        for v in basis[..nb * nr].chunks_exact(nr) {
            let p: f64 = v.iter().zip(&d.lambda[..nr]).map(|(x, y)| x * y).sum();
            for (l, x) in d.lambda[..nr].iter_mut().zip(v) {
                *l -= p * x;
            }
        }
        d.t2 = jr;
        d.nullb = basis;
    }

    /// `R = M q̈ + c − Q` into `d.t1`, by recursive Newton–Euler at `d.qdd` (after the world inertias and
    /// the applied forces; leaves the body accelerations at `d.qdd`).
    fn residual_forces(&self, d: &mut Data) {
        self.accelerations(d, true);
        self.tree_forces(d);
        for (k, &j) in self.coord_joint.iter().enumerate() {
            d.t1[k] += self.joints[j].armature * d.qdd[k] - d.applied[k];
        }
    }

    /// The wrench a unit multiplier of `row` applies to its child body, and the one on its parent: the duals
    /// of its rate, forces `lc`, `lp` at the frame points plus moments `ac`, `ap`.
    fn row_wrenches(&self, d: &Data, r: &Row) -> (Wrench, Wrench) {
        let m = self.row_map(d, r);
        (
            (m.rc.cross(&m.lc) + m.ac, m.lc),
            (m.rp.cross(&m.lp) + m.ap, m.lp),
        )
    }

    /// Reaction wrench of every joint, in file order: six numbers each, the force the parent applies to the
    /// child (world axes, N) and the moment about the child joint frame's origin (N·m). For a tree joint this
    /// is everything transmitted, so its component along the joint axis is the actuation and spring force.
    /// Call after [`Mechanism::forward_dynamics`] and [`Mechanism::multipliers`] with the same `force`.
    pub fn reactions(&self, d: &mut Data, force: &[f64], out: &mut [f64]) {
        self.world_inertias(d);
        self.accelerations(d, true);
        for b in 1..self.bodies.len() {
            let (nn, f) = self.body_wrench(d, b);
            d.ns[b] = nn;
            d.fs[b] = f;
        }
        // External wrenches from the cut joints: constraint rows and the cut joints' own coordinate forces.
        for (ci, &j) in self.cuts.iter().enumerate() {
            let jt = &self.joints[j];
            let (a, b) = self.cut_rows[ci];
            let (mut wc_n, mut wc_f) = (V3::zeros(), V3::zeros());
            let (mut wp_n, mut wp_f) = (V3::zeros(), V3::zeros());
            for row in a..b {
                let l = d.lambda[row];
                let ((cn, cf), (pn, pf)) = self.row_wrenches(d, &self.rows[row]);
                wc_n += cn * l;
                wc_f += cf * l;
                wp_n += pn * l;
                wp_f += pf * l;
            }
            if let Some(row) = self.cut_coord[ci] {
                let mut tau = 0.0;
                if jt.spring != 0.0 || jt.damping != 0.0 || jt.limits.is_some() {
                    let (q, qd) = self.cut_coord_state(d, &row);
                    tau += Self::passive_force(jt, q, qd);
                }
                if let Some(ai) = self.actuated.iter().position(|&x| x == j) {
                    tau += force.get(ai).copied().unwrap_or(0.0);
                }
                let ((cn, cf), (pn, pf)) = self.row_wrenches(d, &row);
                wc_n += cn * tau;
                wc_f += cf * tau;
                wp_n += pn * tau;
                wp_f += pf * tau;
            }
            // The body equations: inertial − gravity − external = transmitted through the tree.
            d.ns[jt.child] -= wc_n;
            d.fs[jt.child] -= wc_f;
            d.ns[jt.parent] -= wp_n;
            d.fs[jt.parent] -= wp_f;
            let rc = d.pos[jt.child] + d.rot[jt.child] * jt.cf.p;
            let slot = self.file_order.iter().position(|&x| x == j).unwrap_or(j);
            out[slot * 6..slot * 6 + 3].copy_from_slice(wc_f.as_slice());
            out[slot * 6 + 3..slot * 6 + 6].copy_from_slice((wc_n - rc.cross(&wc_f)).as_slice());
        }
        d.ns[0] = V3::zeros();
        d.fs[0] = V3::zeros();
        for &j in self.tree.iter().rev() {
            let jt = &self.joints[j];
            let (p, c) = (jt.parent, jt.child);
            let (nn, f) = (d.ns[c], d.fs[c]);
            let rc = d.pos[c] + d.rot[c] * jt.cf.p;
            let (mut fo, mut mo) = (f, nn - rc.cross(&f));
            if jt.reversed {
                // Report what the file's parent applies to the file's child.
                let rp = d.pos[p] + d.rot[p] * jt.pf.p;
                fo = -f;
                mo = -(nn - rp.cross(&f));
            }
            let slot = self.file_order.iter().position(|&x| x == j).unwrap_or(j);
            out[slot * 6..slot * 6 + 3].copy_from_slice(fo.as_slice());
            out[slot * 6 + 3..slot * 6 + 6].copy_from_slice(mo.as_slice());
            d.ns[p] += nn;
            d.fs[p] += f;
        }
    }

    /// Kinetic and potential energy (gravity, springs, limit stops), J (after positions and velocities).
    pub fn energy(&self, d: &mut Data) -> (f64, f64) {
        let mut t = 0.0;
        let mut v = 0.0;
        for (b, body) in self.bodies.iter().enumerate().skip(1) {
            let r = &d.rot[b];
            let c = d.pos[b] + r * body.com;
            let vc = d.point_velocity(b, &c);
            // ωᵀ (R I Rᵀ) ω: zero for a body that does not rotate, ω_e² J for one turning about a fixed
            // direction e (ω = ω_e e, J = eᵀ R I Rᵀ e), else with the angular velocity in body axes.
            let rot = if !self.rotates[b] {
                0.0
            } else if let Some((e, je)) = self.fixed_axis[b] {
                let we = d.w[b].dot(&e);
                je * we * we
            } else {
                let wb = r.tr_mul(&d.w[b]);
                wb.dot(&(body.inertia * wb))
            };
            t += 0.5 * (body.mass * vc.norm_squared() + rot);
            v -= body.mass * self.gravity.dot(&c);
        }
        let pe = |jt: &crate::model::Joint, q: f64| {
            let mut e = 0.5 * jt.spring * (q - jt.rest).powi(2);
            if let Some((lo, hi)) = jt.limits {
                let pen = if q < lo {
                    lo - q
                } else if q > hi {
                    q - hi
                } else {
                    0.0
                };
                e += 0.5 * jt.stop.0 * pen * pen;
            }
            e
        };
        for (k, &j) in self.coord_joint.iter().enumerate() {
            let jt = &self.joints[j];
            t += 0.5 * jt.armature * d.qd[k] * d.qd[k];
        }
        // Springs and stops store energy only in the joints that have them.
        for &k in &self.passive {
            v += pe(&self.joints[self.coord_joint[k]], d.q[k]);
        }
        for (ci, &j) in self.cuts.iter().enumerate() {
            let jt = &self.joints[j];
            // A cut joint without spring or stops stores no energy: its angle (an atan2) is not needed.
            if let Some(row) = self.cut_coord[ci]
                && (jt.spring != 0.0 || jt.limits.is_some())
            {
                v += pe(jt, self.row_phi(d, &row));
            }
        }
        (t, v)
    }

    /// Slot of joint `j` (storage index) in file order.
    pub fn file_slot(&self, j: usize) -> usize {
        self.file_order.iter().position(|&x| x == j).unwrap_or(j)
    }

    /// Acceleration of every joint in file order (after [`Mechanism::forward_dynamics`]); cut joints from
    /// their coordinate row, `J q̈ + J̇ q̇`.
    pub fn joint_accelerations(&self, d: &mut Data, out: &mut [f64]) {
        let n = self.n_coords();
        self.accelerations(d, false);
        for (slot, &j) in self.file_order.iter().enumerate() {
            let jt = &self.joints[j];
            out[slot] = if let Some(k) = jt.coord {
                d.qdd[k]
            } else if let Some(row) = jt.cut.and_then(|c| self.cut_coord[c]) {
                let mut jr = std::mem::take(&mut d.t2);
                self.row_jac(d, &row, &mut jr[..n]);
                let v: f64 = jr[..n].iter().zip(&d.qdd).map(|(a, b)| a * b).sum();
                d.t2 = jr;
                v + self.row_gamma(d, &row)
            } else {
                0.0
            };
        }
    }

    /// The rates of [`Mechanism::joint_states`] alone (a cut joint's angle costs an `atan2`; its rate
    /// does not need it).
    pub fn joint_rates(&self, d: &Data, qd: &mut [f64]) {
        for (slot, &j) in self.file_order.iter().enumerate() {
            qd[slot] = self.joint_rate(d, j);
        }
    }

    /// Position and rate of every joint in file order (tree joints: their coordinate; cut joints: the angle
    /// or displacement across them; fixed joints: 0), after positions and velocities.
    pub fn joint_states(&self, d: &mut Data, q: &mut [f64], qd: &mut [f64]) {
        for (slot, &j) in self.file_order.iter().enumerate() {
            (q[slot], qd[slot]) = self.joint_state(d, j);
        }
    }

    /// [`Mechanism::joint_states`] of the force-actuated joints only, in [`Mechanism::actuated`] order
    /// (the order of the forces).
    pub fn actuated_states(&self, d: &mut Data, q: &mut [f64], qd: &mut [f64]) {
        for (i, &j) in self.actuated.iter().enumerate() {
            (q[i], qd[i]) = self.joint_state(d, j);
        }
    }

    /// [`Mechanism::joint_rates`] of the force-actuated joints only.
    pub fn actuated_rates(&self, d: &Data, qd: &mut [f64]) {
        for (i, &j) in self.actuated.iter().enumerate() {
            qd[i] = self.joint_rate(d, j);
        }
    }

    /// Position and rate of joint `j` (storage index).
    #[inline]
    fn joint_state(&self, d: &mut Data, j: usize) -> (f64, f64) {
        let jt = &self.joints[j];
        if let Some(k) = jt.coord {
            (d.q[k], d.qd[k])
        } else if let Some(row) = jt.cut.and_then(|c| self.cut_coord[c]) {
            self.cut_coord_state(d, &row)
        } else {
            (0.0, 0.0)
        }
    }

    /// Rate of joint `j` (storage index).
    #[inline]
    fn joint_rate(&self, d: &Data, j: usize) -> f64 {
        let jt = &self.joints[j];
        if let Some(k) = jt.coord {
            d.qd[k]
        } else if let Some(row) = jt.cut.and_then(|c| self.cut_coord[c]) {
            self.row_rate(d, &row)
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::model::{InertiaKind, M3, V3};
    use crate::{Data, Mechanism};

    fn mechanism(file: &str, edit: &[(&str, &str)]) -> Mechanism {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../diagrams/mechanisms")
            .join(file);
        let mut text = std::fs::read_to_string(path).unwrap();
        for (a, b) in edit {
            assert!(text.contains(a), "{file}: {a}");
            text = text.replacen(a, b, 1);
        }
        crate::parse(&text, file).unwrap()
    }

    #[test]
    fn every_inertia_kind_rotates_as_the_full_product() {
        // A rotation about a skew axis, and one inertia of each kind: each kind's path against the full
        // matrix product R I Rᵀ (the second method). The diagonal path gives the same numbers (`==`, the
        // sign of a zero aside); the axial one uses R Rᵀ = 1, so it agrees to rounding.
        let r = crate::data::rotation_sc(&V3::new(0.48, -0.6, 0.64), 0.3f64.sin(), 0.3f64.cos());
        let full = |i: &M3| r * i * r.transpose();
        let cases = [
            (V3::new(0.021, 0.0025, 0.0193), InertiaKind::Diagonal),
            (
                V3::new(5e-5, 0.0208, 0.0208),
                InertiaKind::Axial {
                    i: 0,
                    a: 0.0208,
                    c: 5e-5 - 0.0208,
                },
            ),
            (
                V3::new(0.0208, 5e-5, 0.0208),
                InertiaKind::Axial {
                    i: 1,
                    a: 0.0208,
                    c: 5e-5 - 0.0208,
                },
            ),
            (
                V3::new(0.0208, 0.0208, 5e-5),
                InertiaKind::Axial {
                    i: 2,
                    a: 0.0208,
                    c: 5e-5 - 0.0208,
                },
            ),
            (V3::new(0.0025, 0.0025, 0.0025), InertiaKind::Isotropic),
        ];
        for (diag, kind) in cases {
            let i = M3::from_diagonal(&diag);
            assert_eq!(InertiaKind::of(&i), kind, "{diag}");
            let (a, b) = (super::rotated_inertia(&r, &i, kind), full(&i));
            for (x, y) in a.iter().zip(b.iter()) {
                assert!((x - y).abs() <= 1e-17, "{kind:?}: {a} vs {b}");
            }
            if kind == InertiaKind::Diagonal {
                let g = super::rotated_inertia(&r, &i, InertiaKind::General);
                assert!(a.iter().zip(g.iter()).all(|(x, y)| x == y), "{a} vs {g}");
            }
        }
        let mut g = M3::from_diagonal(&V3::new(0.02, 0.02, 0.01));
        g[(0, 1)] = 1e-3;
        g[(1, 0)] = 1e-3;
        assert_eq!(InertiaKind::of(&g), InertiaKind::General);
        // The Isoglide3's bodies: cubes (sliders), rods (links) and a platform with equal moments.
        let m = mechanism("isoglide3.mech.ron", &[]);
        let kinds = &m.inertia_kind[1..];
        let count = |f: fn(&InertiaKind) -> bool| kinds.iter().filter(|k| f(k)).count();
        assert_eq!(count(|k| *k == InertiaKind::Isotropic), 4, "{kinds:?}");
        assert_eq!(
            count(|k| matches!(k, InertiaKind::Axial { .. })),
            6,
            "{kinds:?}"
        );
    }

    /// The mechanisms of `diagrams/mechanisms`, some with armature, springs, dampers and limit stops added
    /// (on tree and cut joints), so every term of the equations is exercised.
    fn cases() -> Vec<Mechanism> {
        vec![
            mechanism("pendulum.mech.ron", &[]),
            mechanism("double_pendulum.mech.ron", &[]),
            mechanism(
                "slider_crank.mech.ron",
                &[
                    (
                        "initial: -0.4)",
                        "initial: -0.4, armature: 0.02, spring: 3, rest: 0.1, damping: 0.4)",
                    ),
                    (
                        "axis: (1, 0, 0), initial: 0.39)",
                        "axis: (1, 0, 0), initial: 0.39, armature: 0.5, damping: 2)",
                    ),
                    (
                        "axis: (0, -1, 0))",
                        "axis: (0, -1, 0), spring: 1.5, damping: 0.3)",
                    ),
                ],
            ),
            mechanism("four_bar.mech.ron", &[]),
            mechanism("isoglide3.mech.ron", &[]),
            // Spatial: ball joints, bodies turning about more than one direction.
            mechanism("rssr.mech.ron", &[]),
        ]
    }

    #[test]
    fn the_bodies_turning_about_one_fixed_direction_are_found() {
        // Expected from the files: the Isoglide3's links turn about their leg's slider axis, its sliders
        // only translate; the RSSR's crank and rocker turn about their own axes, its coupler
        // (behind ball joints) about any; a double pendulum's second link turns about the parallel axes of
        // two joints. J: the rod's m l²/12 = 1.0 × 0.5² / 12 (the robot's documented link) and the RSSR's
        // diagonal moments about the joint axes.
        let named = |m: &Mechanism, name: &str| {
            let b = m.bodies.iter().position(|b| b.name == name).unwrap();
            m.fixed_axis[b]
        };
        let ig3 = mechanism("isoglide3.mech.ron", &[]);
        for (leg, axis) in [(1, V3::x()), (2, V3::y()), (3, V3::z())] {
            assert_eq!(named(&ig3, &format!("slider{leg}")), None);
            for link in ["1", "2"] {
                let (e, j) = named(&ig3, &format!("link{leg}{link}")).unwrap();
                assert!((e.dot(&axis).abs() - 1.0).abs() < 1e-15, "{e}");
                assert!((j - 1.0 * 0.25 / 12.0).abs() < 1e-15, "{j}");
            }
        }
        // The platform hangs on leg 1 in the tree: it turns about x there (the loops then hold it still).
        assert_eq!(named(&ig3, "platform"), Some((V3::x(), 0.0025)));
        let rssr = mechanism("rssr.mech.ron", &[]);
        let (e, j) = named(&rssr, "crank").unwrap();
        assert_eq!((e, j), (V3::z(), 0.0007));
        let (e, j) = named(&rssr, "rocker").unwrap();
        assert_eq!((e, j), (V3::x(), 0.0031));
        assert_eq!(named(&rssr, "coupler"), None);
        let dp = mechanism("double_pendulum.mech.ron", &[]);
        assert!(dp.fixed_axis[1..].iter().all(|a| a.is_some()));
    }

    #[test]
    fn the_joint_rates_alone_are_the_joint_states_rates() {
        // At moving states of every case: the same numbers as `joint_states`, bit for bit; and, by a second
        // method, a tree joint's rate is its coordinate's, and a cut joint's is its coordinate row's
        // Jacobian (from the joint axes, `row_jac`) times q̇, where `row_rate` works from body velocities.
        let mut cut_rates = 0;
        for m in cases() {
            let mut d = Data::new(&m);
            let (n, nj) = (m.n_coords(), m.n_joints());
            for s in [-1.0, 0.5, 2.0] {
                state(&m, &mut d, s);
                let (mut q, mut qd, mut rates) = (vec![0.0; nj], vec![0.0; nj], vec![9.0; nj]);
                m.joint_states(&mut d, &mut q, &mut qd);
                m.joint_rates(&d, &mut rates);
                assert_eq!(rates, qd, "{}", m.name);
                assert!(qd.iter().any(|&v| v != 0.0));
                let mut jr = vec![0.0; n];
                for (slot, &j) in m.file_order.iter().enumerate() {
                    let jt = &m.joints[j];
                    let expected = if let Some(k) = jt.coord {
                        d.qd[k]
                    } else if let Some(row) = jt.cut.and_then(|c| m.cut_coord[c]) {
                        m.row_jac(&d, &row, &mut jr);
                        cut_rates += 1;
                        jr.iter().zip(&d.qd[..n]).map(|(a, b)| a * b).sum()
                    } else {
                        0.0
                    };
                    assert!(
                        (rates[slot] - expected).abs() <= 1e-12 * (1.0 + expected.abs()),
                        "{}: joint {}: {} against {expected}",
                        m.name,
                        jt.name,
                        rates[slot]
                    );
                }
            }
        }
        assert!(cut_rates > 0, "some case has a cut joint with a coordinate");
    }

    #[test]
    fn the_actuated_joints_outputs_are_their_entries_of_the_joint_outputs() {
        // Second method: the full joint outputs at the actuated joints' file slots, bit for bit, in the
        // order of the force input (the Isoglide3's three sliders: file slots 0, 4 and 8).
        for m in cases() {
            let na = m.actuated().len();
            if na == 0 {
                continue;
            }
            let mut d = Data::new(&m);
            let nj = m.n_joints();
            for s in [-1.0, 0.5, 2.0] {
                state(&m, &mut d, s);
                let (mut q, mut qd) = (vec![0.0; nj], vec![0.0; nj]);
                m.joint_states(&mut d, &mut q, &mut qd);
                let (mut qa, mut qda, mut ra) = (vec![9.0; na], vec![9.0; na], vec![9.0; na]);
                m.actuated_states(&mut d, &mut qa, &mut qda);
                m.actuated_rates(&d, &mut ra);
                let slots: Vec<usize> = m.actuated().iter().map(|&j| m.file_slot(j)).collect();
                for (i, &slot) in slots.iter().enumerate() {
                    assert_eq!(qa[i].to_bits(), q[slot].to_bits(), "{}", m.name);
                    assert_eq!(qda[i].to_bits(), qd[slot].to_bits(), "{}", m.name);
                    assert_eq!(ra[i].to_bits(), qd[slot].to_bits(), "{}", m.name);
                }
                if m.name.starts_with("Isoglide3") {
                    assert_eq!(slots, [0, 4, 8]);
                }
            }
        }
    }

    /// A state near the assembly: independent coordinates moved a little, with rates.
    fn state(m: &Mechanism, d: &mut Data, s: f64) -> Vec<f64> {
        let ni = m.independent().len();
        let u: Vec<f64> = m
            .independent()
            .iter()
            .enumerate()
            .map(|(i, &k)| m.q0()[k] + 0.01 * s * (i as f64 + 1.0))
            .collect();
        let ud: Vec<f64> = (0..ni).map(|i| 0.3 * s - 0.2 * i as f64).collect();
        let g: Vec<f64> = m.dependent().iter().map(|&k| m.q0()[k]).collect();
        m.solve_state(d, &u, &ud, &g).unwrap();
        (0..m.actuated().len())
            .map(|a| 0.7 - 0.4 * a as f64 * s)
            .collect()
    }

    fn close(a: f64, b: f64, scale: f64) -> bool {
        (a - b).abs() <= 1e-11 * scale.max(1.0)
    }

    #[test]
    fn projected_forward_dynamics_equals_the_composite_rigid_body_reduction() {
        // Second method: the coordinate mass matrix M (composite rigid bodies), the bias forces c (Newton–Euler
        // at q̈ = 0) and the dense reduction (Nᵀ M N) ü = Nᵀ (Q − c − M q̈₀).
        for m in cases() {
            for s in [-1.0, 0.5, 2.0] {
                let mut d = Data::new(&m);
                let force = state(&m, &mut d, s);
                let acc: Vec<f64> = (0..m.driven().len()).map(|p| 1.5 - p as f64).collect();
                let nf = m.n_free();
                let (mut u1, mut u2) = (vec![0.0; nf], vec![0.0; nf]);
                m.forward_dynamics_crba(&mut d, &force, &acc, &mut u2)
                    .unwrap();
                let q2 = d.qdd.clone();
                m.forward_dynamics(&mut d, &force, &acc, &mut u1).unwrap();
                let scale = u2.iter().chain(&q2).fold(0.0f64, |x, y| x.max(y.abs()));
                for (a, b) in u1.iter().zip(&u2).chain(d.qdd.iter().zip(&q2)) {
                    assert!(close(*a, *b, scale), "{}: {a} vs {b}", m.name());
                }
                assert!(scale > 1e-3, "{}: a nontrivial acceleration", m.name());
            }
        }
    }

    #[test]
    fn the_kinetic_energy_is_half_the_mass_matrix_quadratic_form() {
        // Second method: T = ½ q̇ᵀ M q̇ with M the composite-rigid-body mass matrix (armature on its diagonal),
        // against `energy`'s sum over bodies (particles, bodies turning about a fixed axis with the scalar
        // moment, and freely turning ones: the RSSR's coupler).
        for m in cases() {
            for s in [-1.0, 0.5, 2.0] {
                let mut d = Data::new(&m);
                state(&m, &mut d, s);
                let (t, _) = m.energy(&mut d);
                m.mass_matrix(&mut d);
                let n = m.n_coords();
                let expected: f64 = 0.5
                    * (0..n)
                        .map(|i| {
                            (0..n)
                                .map(|k| d.qd[i] * d.mass[i * n + k] * d.qd[k])
                                .sum::<f64>()
                        })
                        .sum::<f64>();
                assert!(expected > 0.0, "{}: a moving state", m.name());
                assert!(
                    (t - expected).abs() <= 1e-12 * expected,
                    "{}: {t} vs {expected}",
                    m.name()
                );
            }
        }
    }

    #[test]
    fn projection_with_a_run_time_count_equals_the_unrolled_one() {
        // The capacity variants (5–8 and 9–64 free coordinates) run the same arithmetic with a run-time loop
        // count: on the 1-, 2- and 3-coordinate mechanisms they must give the unrolled variant's numbers.
        for m in cases() {
            let mut d = Data::new(&m);
            let force = state(&m, &mut d, 0.7);
            let acc: Vec<f64> = (0..m.driven().len()).map(|p| 0.5 + p as f64).collect();
            let nf = m.n_free();
            let mut got = Vec::new();
            for f in [0, 8, 64] {
                m.projection_inputs(&mut d, &force, &acc);
                match (f, nf) {
                    (0, 1) => m.project::<1>(&mut d, nf),
                    (0, 2) => m.project::<2>(&mut d, nf),
                    (0, 3) => m.project::<3>(&mut d, nf),
                    (8, _) => m.project::<8>(&mut d, nf),
                    _ => m.project::<64>(&mut d, nf),
                }
                got.push((d.red[..nf * nf].to_vec(), d.rhs[..nf].to_vec()));
            }
            assert!(got.iter().all(|g| *g == got[0]), "{}: {got:?}", m.name());
            assert!(nf == 0 || got[0].0.iter().any(|&x| x != 0.0));
        }
    }

    #[test]
    fn newton_euler_residual_equals_the_mass_matrix_one() {
        // R = M q̈ + c − Q by recursive Newton–Euler against the composite-rigid-body M and the bias c, at an
        // arbitrary q̈ (not the dynamics' own, so R is not in the constraint forces' range only).
        for m in cases() {
            let mut d = Data::new(&m);
            let force = state(&m, &mut d, 1.0);
            m.prepare(&mut d, &force);
            let n = m.n_coords();
            for k in 0..n {
                d.qdd[k] = 0.9 - 0.35 * k as f64;
            }
            let expected: Vec<f64> = (0..n)
                .map(|i| {
                    // d.mass carries the armature on its diagonal.
                    (0..n).map(|k| d.mass[i * n + k] * d.qdd[k]).sum::<f64>() + d.bias[i]
                        - d.applied[i]
                })
                .collect();
            m.residual_forces(&mut d);
            let scale = expected.iter().fold(0.0f64, |x, y| x.max(y.abs()));
            for (a, b) in d.t1[..n].iter().zip(&expected) {
                assert!(close(*a, *b, scale), "{}: {a} vs {b}", m.name());
            }
        }
    }
}
