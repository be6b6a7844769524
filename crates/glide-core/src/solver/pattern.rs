//! The structure of a compiled model's Jacobian ∂ẋ/∂x, from its connections and its blocks' declared
//! state sparsity: which entries may be nonzero, the groups of columns a finite-difference Jacobian can
//! perturb together (no two share a row: a greedy colouring), and the band the matrix lies in.
//!
//! A block's derivatives depend on its own states (all of them, or as [`crate::Block::state_sparsity`]
//! declares) and on its inputs at the same time; an input depends on the states of every block whose
//! outputs reach it through direct-feedthrough paths. Dependence is taken block by block beyond a block's
//! own states: conservative, never missing an entry.

use crate::model::Model;

/// The Jacobian's structure.
#[derive(Debug, Clone, Default)]
pub(crate) struct Pattern {
    /// Per column, the rows that may be nonzero, increasing.
    pub rows: Vec<Vec<u32>>,
    /// Groups of columns that share no row, each perturbed in one evaluation.
    pub groups: Vec<Vec<u32>>,
    /// `(lower, upper)` bandwidths: every entry has `j − lower ≤ i ≤ j + upper`, in the reordered
    /// positions when `pos` is set.
    pub band: (usize, usize),
    /// A reordering of the states (each state's position, reverse Cuthill–McKee) under which the matrix
    /// is banded though it is not in the states' own order; `None` when the own order is used.
    pub pos: Option<Vec<u32>>,
}

impl Pattern {
    /// Whether the band is narrow enough that band storage beats dense (LAPACK's band LU needs
    /// `2 lower + upper + 1` rows per column).
    pub fn banded(&self) -> bool {
        banded(self.rows.len(), self.band)
    }
}

/// Whether an `n`×`n` matrix of bandwidths `(l, u)` is better stored as a band.
fn banded(n: usize, (l, u): (usize, usize)) -> bool {
    n >= 16 && 2 * l + u < n / 4
}

/// The `(lower, upper)` bandwidths of the pattern `rows` with state `i` at position `pos(i)`.
fn bandwidths(rows: &[Vec<u32>], pos: &dyn Fn(usize) -> usize) -> (usize, usize) {
    let mut band = (0, 0);
    for (j, r) in rows.iter().enumerate() {
        let pj = pos(j);
        for &i in r {
            let pi = pos(i as usize);
            if pi > pj {
                band.0 = band.0.max(pi - pj);
            } else {
                band.1 = band.1.max(pj - pi);
            }
        }
    }
    band
}

/// The reverse Cuthill–McKee order of the symmetrised pattern `rows` (Cuthill & McKee 1969, reversed as
/// George 1971): breadth first from a lowest-degree state of each connected part, neighbours by
/// increasing degree, the whole order reversed. Gives each state's position.
fn reverse_cuthill_mckee(rows: &[Vec<u32>]) -> Vec<u32> {
    let n = rows.len();
    let mut adj: Vec<Vec<u32>> = vec![Vec::new(); n];
    for (j, r) in rows.iter().enumerate() {
        for &i in r {
            if i as usize != j {
                adj[j].push(i);
                adj[i as usize].push(j as u32);
            }
        }
    }
    for a in &mut adj {
        a.sort_unstable();
        a.dedup();
    }
    let mut by_degree: Vec<u32> = (0..n as u32).collect();
    by_degree.sort_by_key(|&v| (adj[v as usize].len(), v));
    let mut seen = vec![false; n];
    let mut order: Vec<u32> = Vec::with_capacity(n);
    let mut next = Vec::new();
    for &start in &by_degree {
        if seen[start as usize] {
            continue;
        }
        seen[start as usize] = true;
        let mut head = order.len();
        order.push(start);
        while head < order.len() {
            let v = order[head] as usize;
            head += 1;
            next.clear();
            next.extend(adj[v].iter().copied().filter(|&w| !seen[w as usize]));
            next.sort_by_key(|&w| (adj[w as usize].len(), w));
            for &w in &next {
                seen[w as usize] = true;
                order.push(w);
            }
        }
    }
    let mut pos = vec![0u32; n];
    for (k, &v) in order.iter().rev().enumerate() {
        pos[v as usize] = k as u32;
    }
    pos
}

/// The blocks (by index) whose outputs reach each input port of each block, from the gather table.
fn input_sources(m: &Model) -> Vec<Vec<Vec<usize>>> {
    let mut owner = vec![usize::MAX; m.n_y];
    for s in &m.slots {
        for e in s.y.clone() {
            owner[e] = s.index;
        }
    }
    m.slots
        .iter()
        .map(|s| {
            s.pins
                .iter()
                .map(|p| {
                    let mut src: Vec<usize> = if p.direct {
                        (p.a..p.b).map(|e| owner[e]).collect()
                    } else {
                        m.gathers[s.gather.clone()]
                            .iter()
                            .filter(|g| g.dst < p.b && g.dst + g.len > p.a)
                            .flat_map(|g| (g.src..g.src + g.len).map(|e| owner[e]))
                            .collect()
                    };
                    src.retain(|&b| b != usize::MAX);
                    src.sort_unstable();
                    src.dedup();
                    src
                })
                .collect()
        })
        .collect()
}

/// The union of two sorted lists of block indices, into `a`.
fn union(a: &mut Vec<usize>, b: &[usize]) {
    a.extend_from_slice(b);
    a.sort_unstable();
    a.dedup();
}

/// The Jacobian's structure for `m`.
pub(crate) fn state_pattern(m: &Model) -> Pattern {
    let nb = m.slots.len();
    let sources = input_sources(m);
    // The stateful blocks whose states reach each block's outputs, in execution order (a block after the
    // sources of its direct-feedthrough inputs).
    let mut out_deps: Vec<Vec<usize>> = vec![Vec::new(); nb];
    for &b in &m.order {
        let s = &m.slots[b];
        let mut deps = if s.x.is_empty() { Vec::new() } else { vec![b] };
        for (k, port) in s.iface.inputs.iter().enumerate() {
            if port.feedthrough {
                for &src in &sources[b][k] {
                    let d = out_deps[src].clone();
                    union(&mut deps, &d);
                }
            }
        }
        out_deps[b] = deps;
    }
    let n = m.n_x;
    let mut rows: Vec<Vec<u32>> = vec![Vec::new(); n];
    for s in m.slots.iter().filter(|s| !s.x.is_empty()) {
        // Blocks whose states reach this block's inputs (and so its derivatives).
        let mut via_inputs = Vec::new();
        for srcs in &sources[s.index] {
            for &src in srcs {
                union(&mut via_inputs, &out_deps[src]);
            }
        }
        for &c in &via_inputs {
            let cs = &m.slots[c];
            for j in cs.x.clone() {
                rows[j].extend(s.x.clone().map(|i| i as u32));
            }
        }
        if !via_inputs.contains(&s.index) {
            let base = s.x.start;
            match s.block.state_sparsity() {
                Some(pairs) => {
                    for (i, j) in pairs {
                        if i < s.x.len() && j < s.x.len() {
                            rows[base + j].push((base + i) as u32);
                        }
                    }
                }
                None => {
                    for j in s.x.clone() {
                        rows[j].extend(s.x.clone().map(|i| i as u32));
                    }
                }
            }
        }
    }
    for r in &mut rows {
        r.sort_unstable();
        r.dedup();
    }
    let mut band = bandwidths(&rows, &|i| i);
    let mut pos = None;
    // Sparse but not banded in the states' own order (a grid numbered across, states of many blocks):
    // banded after reordering, it is stored and factored as a band in the new order.
    if n >= 16 && !banded(n, band) {
        let nnz: usize = rows.iter().map(Vec::len).sum();
        if nnz * 8 < n * n {
            let p = reverse_cuthill_mckee(&rows);
            let b = bandwidths(&rows, &|i| p[i] as usize);
            if banded(n, b) {
                band = b;
                pos = Some(p);
            }
        }
    }
    let groups = colour(&rows, n);
    Pattern {
        rows,
        groups,
        band,
        pos,
    }
}

/// What a model's Jacobian ∂ẋ/∂x looks like to the implicit solvers: its size, the column groups a
/// finite-difference Jacobian takes (one derivative evaluation each), and how it is stored and factored.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct JacobianInfo {
    /// Continuous states.
    pub states: usize,
    /// Structurally nonzero entries.
    pub nonzeros: usize,
    /// Column groups: derivative evaluations per Jacobian.
    pub column_groups: usize,
    /// Stored and factored as a band matrix (else dense).
    pub banded: bool,
    /// The band's `(lower, upper)` widths, in the factored order.
    pub band: (usize, usize),
    /// Whether the states are reordered (reverse Cuthill–McKee) to make the band.
    pub reordered: bool,
}

/// The Jacobian structure the implicit solvers find for `m`.
pub fn jacobian_info(m: &Model) -> JacobianInfo {
    let p = state_pattern(m);
    JacobianInfo {
        states: p.rows.len(),
        nonzeros: p.rows.iter().map(Vec::len).sum(),
        column_groups: p.groups.len(),
        banded: p.banded(),
        band: p.band,
        reordered: p.pos.is_some(),
    }
}

/// Greedy colouring of the columns: each column joins the first group none of whose columns shares a
/// row with it. A dense pattern (more than half the entries) gets one column per group without the
/// search.
fn colour(rows: &[Vec<u32>], n: usize) -> Vec<Vec<u32>> {
    let nnz: usize = rows.iter().map(Vec::len).sum();
    if nnz * 2 > n * n {
        return (0..n as u32).map(|j| vec![j]).collect();
    }
    let words = n.div_ceil(64);
    let mut used: Vec<Vec<u64>> = Vec::new();
    let mut groups: Vec<Vec<u32>> = Vec::new();
    for (j, r) in rows.iter().enumerate() {
        let free = used
            .iter()
            .position(|u| r.iter().all(|&i| u[i as usize / 64] & (1 << (i % 64)) == 0));
        let g = free.unwrap_or_else(|| {
            used.push(vec![0; words]);
            groups.push(Vec::new());
            used.len() - 1
        });
        for &i in r {
            used[g][i as usize / 64] |= 1 << (i % 64);
        }
        groups[g].push(j as u32);
    }
    groups
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tridiagonal pattern needs three groups (columns j, j + 3, ... share no row) and has band (1, 1).
    #[test]
    fn a_tridiagonal_pattern_takes_three_groups() {
        let n = 10;
        let rows: Vec<Vec<u32>> = (0..n)
            .map(|j: usize| {
                (j.saturating_sub(1)..(j + 2).min(n))
                    .map(|i| i as u32)
                    .collect()
            })
            .collect();
        let groups = colour(&rows, n);
        assert_eq!(groups.len(), 3, "{groups:?}");
        assert_eq!(groups[0], vec![0, 3, 6, 9]);
    }

    /// A path graph numbered out of order (0, 50, 1, 51, ...: neighbours 50 apart) has band 50 as given;
    /// reverse Cuthill–McKee walks it end to end, band 1.
    #[test]
    fn reverse_cuthill_mckee_recovers_a_scrambled_path() {
        let n = 100;
        // Path order: state s(k) is the k-th along the path.
        let s = |k: usize| {
            if k.is_multiple_of(2) {
                k / 2
            } else {
                50 + k / 2
            }
        };
        let mut rows: Vec<Vec<u32>> = vec![Vec::new(); n];
        for k in 0..n {
            rows[s(k)].push(s(k) as u32);
            if k > 0 {
                rows[s(k)].push(s(k - 1) as u32);
                rows[s(k - 1)].push(s(k) as u32);
            }
        }
        assert!(bandwidths(&rows, &|i| i).0 >= 49);
        let p = reverse_cuthill_mckee(&rows);
        assert_eq!(bandwidths(&rows, &|i| p[i] as usize), (1, 1));
    }
}
