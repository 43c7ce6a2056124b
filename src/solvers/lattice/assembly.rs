//! Element matrices of the three-layer element and their assembly (PHYSICS.md §2, L4).
//!
//! * K = Σₑ kₑ bₑ bₑᵀ over the trusses, kₑ = EₑA/ℓₑ, bₑ = [−n; n] on the
//!   DOFs of the two end nodes: every damage is a rank-one change of K.
//! * Q = ∫ B*ᵀ m N_p dΩ on each cell: Q9 displacement interpolation on the
//!   cell's 3×3 nodes, Q4 pressure on its corners, m = [1, 1, 0]ᵀ, so
//!   Q[(a,d), k] = t ∫ ∂N⁹ₐ/∂x_d N⁴ₖ dA (3×3 Gauss points: exact, the
//!   integrand is a polynomial of degree ≤ 3 per direction on a square cell).
//! * H = t ∫ (∇N⁴)ᵀ (k/μ) ∇N⁴ dA on each cell (2×2 Gauss points: exact).
//! * M: lumped nodal masses ρ t × tributary area, or consistent bar masses.
//!
//! All matrices are kept in "raw" numbering (displacement DOF 2·node + d,
//! pressure node k) and mapped to the free unknowns when the system is built.

use crate::numerics::shape::{gauss_square, q4, q9};

use super::config::{LatticeConfig, MassMatrix};
use super::mesh::Mesh;

/// Sparse entries (row, column, value) in raw numbering, duplicates summed.
pub type Entries = Vec<(usize, usize, f64)>;

/// Sorted, duplicate-free entries built from a stream of pushes in bounded
/// memory: the pushes are buffered, and a full buffer is sorted (stably) and
/// merged into the entries so far.  A duplicate's sum is the left fold of its
/// values in push order, the same sum as one stable sort of all the pushes
/// followed by one merge (the fold of a concatenation continues the fold of
/// its first part), so the bounded buffer changes no bit of the result; it
/// only keeps the element-level triplets (648 per cell for Q) from being held
/// all at once, which at L = 256 was a gigabyte.
struct Accumulator {
    merged: Entries,
    buf: Entries,
}

/// Pushes buffered before a merge (24 B each: 48 MiB; about 20 merges for Q at L = 256).
const ACCUMULATOR_CHUNK: usize = 1 << 21;

impl Accumulator {
    fn new() -> Self {
        Accumulator {
            merged: Entries::new(),
            buf: Entries::with_capacity(ACCUMULATOR_CHUNK),
        }
    }

    fn push(&mut self, entry: (usize, usize, f64)) {
        self.buf.push(entry);
        if self.buf.len() == ACCUMULATOR_CHUNK {
            self.flush();
        }
    }

    /// Sort the buffer stably and merge it into `merged`, duplicates summed in push order.
    fn flush(&mut self) {
        if self.buf.is_empty() {
            return;
        }
        self.buf.sort_by_key(|x| (x.0, x.1));
        let old = std::mem::take(&mut self.merged);
        let mut out: Entries = Vec::with_capacity(old.len() + self.buf.len());
        let mut old = old.into_iter().peekable();
        for (i, j, v) in self.buf.drain(..) {
            while let Some(&o) = old.peek() {
                if (o.0, o.1) < (i, j) {
                    out.push(o);
                    old.next();
                } else {
                    break;
                }
            }
            match out.last_mut() {
                Some(l) if l.0 == i && l.1 == j => l.2 += v,
                _ => match old.peek() {
                    Some(&o) if (o.0, o.1) == (i, j) => {
                        old.next();
                        out.push((i, j, o.2 + v));
                    }
                    _ => out.push((i, j, v)),
                },
            }
        }
        out.extend(old);
        out.shrink_to_fit();
        self.merged = out;
    }

    fn finish(mut self) -> Entries {
        self.flush();
        self.merged
    }
}

/// Coupling Q: rows raw displacement DOFs, columns pressure nodes.
pub fn coupling(mesh: &Mesh, thickness: f64) -> Entries {
    let h = mesh.h;
    // x = x₀ + (h/2)(ξ + 1): ∂/∂x = (2/h) ∂/∂ξ, dA = (h/2)² dξ dη.
    let (jac, det) = (2.0 / h, 0.25 * h * h);
    let rule = gauss_square(3);
    let mut e = Accumulator::new();
    for cj in 0..mesh.ny {
        for ci in 0..mesh.nx {
            let nodes = mesh.cell_nodes(ci, cj);
            let pn = mesh.cell_p_nodes(ci, cj);
            for &([xi, eta], w) in &rule {
                let (_, dn9) = q9(xi, eta);
                let (n4, _) = q4(xi, eta);
                let wt = w * det * thickness;
                for (a, dn) in dn9.iter().enumerate() {
                    for (d, &dn_d) in dn.iter().enumerate() {
                        let dndx = dn_d * jac;
                        for k in 0..4 {
                            e.push((2 * nodes[a] + d, pn[k], wt * dndx * n4[k]));
                        }
                    }
                }
            }
        }
    }
    e.finish()
}

/// Flow matrix H on the pressure nodes.
pub fn flow(mesh: &Mesh, conductivity: f64, thickness: f64) -> Entries {
    let h = mesh.h;
    let (jac, det) = (2.0 / h, 0.25 * h * h);
    let rule = gauss_square(2);
    let mut e = Accumulator::new();
    for cj in 0..mesh.ny {
        for ci in 0..mesh.nx {
            let pn = mesh.cell_p_nodes(ci, cj);
            for &([xi, eta], w) in &rule {
                let (_, dn) = q4(xi, eta);
                let wt = w * det * thickness * conductivity * jac * jac;
                for a in 0..4 {
                    for b in 0..4 {
                        let g = dn[a][0] * dn[b][0] + dn[a][1] * dn[b][1];
                        e.push((pn[a], pn[b], wt * g));
                    }
                }
            }
        }
    }
    e.finish()
}

/// Mass matrix on raw displacement DOFs.
pub fn mass(mesh: &Mesh, cfg: &LatticeConfig) -> Entries {
    let rho_t = cfg.mixture_density() * cfg.thickness;
    let a = 0.5 * mesh.h;
    match cfg.mass {
        MassMatrix::Lumped => {
            let mut e = Entries::new();
            for node in 0..mesh.nodes() {
                let (i, j) = (node % mesh.gx, node / mesh.gx);
                let wx = if i == 0 || i + 1 == mesh.gx { 0.5 } else { 1.0 };
                let wy = if j == 0 || j + 1 == mesh.gy { 0.5 } else { 1.0 };
                let m = rho_t * a * a * wx * wy;
                e.push((2 * node, 2 * node, m));
                e.push((2 * node + 1, 2 * node + 1, m));
            }
            e
        }
        MassMatrix::Consistent => {
            let total_length: f64 = mesh.trusses.iter().map(|t| t.length).sum();
            let area = (mesh.nx as f64 * mesh.h) * (mesh.ny as f64 * mesh.h);
            let lambda = rho_t * area / total_length;
            let mut e = Accumulator::new();
            for t in &mesh.trusses {
                let m = lambda * t.length / 6.0;
                for d in 0..2 {
                    let (p, q) = (2 * t.a + d, 2 * t.b + d);
                    e.push((p, p, 2.0 * m));
                    e.push((q, q, 2.0 * m));
                    e.push((p, q, m));
                    e.push((q, p, m));
                }
            }
            e.finish()
        }
    }
}

#[cfg(test)]
mod accumulator_tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// The one-shot reference: a stable sort of all pushes, then one merge.
    fn merge_all(mut e: Entries) -> Entries {
        e.sort_by_key(|x| (x.0, x.1));
        let mut out: Entries = Vec::new();
        for (i, j, v) in e {
            match out.last_mut() {
                Some(l) if l.0 == i && l.1 == j => l.2 += v,
                _ => out.push((i, j, v)),
            }
        }
        out
    }

    /// Chunked merging gives the one-shot merge bit for bit (sums in push
    /// order), over several chunks with keys repeated across them.
    #[test]
    fn chunked_merge_is_the_one_shot_merge_bit_for_bit() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let pushes: Entries = (0..3 * ACCUMULATOR_CHUNK + 12_345)
            .map(|_| {
                let v: f64 = rng.random_range(-1.0..1.0) * 10f64.powi(rng.random_range(-8..8));
                (rng.random_range(0..3000), rng.random_range(0..40), v)
            })
            .collect();
        let mut acc = Accumulator::new();
        for &p in &pushes {
            acc.push(p);
        }
        let got = acc.finish();
        let want = merge_all(pushes);
        assert_eq!(got.len(), want.len());
        for (g, w) in got.iter().zip(&want) {
            assert_eq!((g.0, g.1, g.2.to_bits()), (w.0, w.1, w.2.to_bits()));
        }
    }
}
