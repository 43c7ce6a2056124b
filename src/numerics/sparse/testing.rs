//! Fixtures of the sparse solvers' unit tests: a quasi-definite test
//! lattice, random sparse symmetric matrices, dense copies and error norms.

use faer::Mat;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

use super::{SymMatrix, TripletBuilder};

/// One lattice truss: key, 4-nonzero b and current stiffness.
#[derive(Clone)]
pub(super) struct Truss {
    pub(super) b: Vec<(usize, f64)>,
    pub(super) k: f64,
}

/// A 2D quasi-definite test system [[K, −Q], [−Qᵀ, −cH]].
pub(super) struct Lattice {
    pub(super) n_u: usize,
    pub(super) a: SymMatrix,
    pub(super) signs: Vec<i8>,
    pub(super) trusses: Vec<Truss>,
    pub(super) nodes: usize,
}

/// nx×ny nodes, 2 u-DOFs and 1 p-DOF per node; trusses to right, up and both
/// diagonals; K = Σ k b bᵀ + s I (s = 0.05); cH = 0.2·graph Laplacian + 0.1 I;
/// Q couples every p DOF to the u DOFs of its node and its right neighbour.
/// `bare_node`: a node without the diagonal shift and without Q coupling
/// (so removing its trusses makes the matrix exactly singular).
pub(super) fn lattice(nx: usize, ny: usize, seed: u64, bare_node: Option<usize>) -> Lattice {
    let mut rng = Pcg64::seed_from_u64(seed);
    let nodes = nx * ny;
    let n_u = 2 * nodes;
    let n = n_u + nodes;
    let mut t = TripletBuilder::new(n);
    let mut trusses = Vec::new();
    let id = |x: usize, y: usize| y * nx + x;
    for y in 0..ny {
        for x in 0..nx {
            let a = id(x, y);
            let mut nb = Vec::new();
            if x + 1 < nx {
                nb.push(id(x + 1, y));
            }
            if y + 1 < ny {
                nb.push(id(x, y + 1));
                if x + 1 < nx {
                    nb.push(id(x + 1, y + 1));
                }
                if x > 0 {
                    nb.push(id(x - 1, y + 1));
                }
            }
            for b in nb {
                let (ax, ay) = ((a % nx) as f64, (a / nx) as f64);
                let (bx, by) = ((b % nx) as f64, (b / nx) as f64);
                let len = ((bx - ax).powi(2) + (by - ay).powi(2)).sqrt();
                let (cx, cy) = ((bx - ax) / len, (by - ay) / len);
                let bv = vec![(2 * a, -cx), (2 * a + 1, -cy), (2 * b, cx), (2 * b + 1, cy)];
                let k = rng.random_range(0.5..1.5);
                for &(i, vi) in &bv {
                    for &(j, vj) in &bv {
                        t.add(i, j, k * vi * vj);
                    }
                }
                trusses.push(Truss { b: bv, k });
            }
        }
    }
    for a in 0..nodes {
        if Some(a) != bare_node {
            t.add(2 * a, 2 * a, 0.05);
            t.add(2 * a + 1, 2 * a + 1, 0.05);
        }
    }
    for a in 0..nodes {
        let p = n_u + a;
        // cH: 0.2 * Laplacian (4-neighbour) + 0.1 I, entered negated.
        t.add(p, p, -0.1);
        let (x, y) = (a % nx, a / nx);
        let mut nb = Vec::new();
        if x + 1 < nx {
            nb.push(id(x + 1, y));
        }
        if y + 1 < ny {
            nb.push(id(x, y + 1));
        }
        for b in nb {
            let q = n_u + b;
            t.add(p, p, -0.2);
            t.add(q, q, -0.2);
            t.add_sym(p, q, 0.2);
        }
        let mut coupled = vec![a];
        if x + 1 < nx {
            coupled.push(id(x + 1, y));
        }
        for c in coupled {
            if Some(c) == bare_node {
                continue;
            }
            for dof in [2 * c, 2 * c + 1] {
                let qv = rng.random_range(-0.3..0.3);
                t.add_sym(dof, p, -qv);
            }
        }
    }
    let a = t.try_build().expect("test lattice assembles");
    let mut signs = vec![1i8; n];
    for s in &mut signs[n_u..] {
        *s = -1;
    }
    Lattice {
        n_u,
        a,
        signs,
        trusses,
        nodes,
    }
}

pub(super) fn dense(a: &SymMatrix) -> Mat<f64> {
    let n = a.n();
    let mut d = Mat::<f64>::zeros(n, n);
    for j in 0..n {
        for p in a.col_ptr()[j] as usize..a.col_ptr()[j + 1] as usize {
            let i = a.row_idx()[p] as usize;
            d[(i, j)] = a.values()[p];
            d[(j, i)] = a.values()[p];
        }
    }
    d
}

pub(super) fn rel_residual(a: &SymMatrix, x: &[f64], r: &[f64]) -> f64 {
    let mut y = vec![0.0; a.n()];
    a.mul_vec(x, &mut y);
    let num = y
        .iter()
        .zip(r)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    num / r.iter().map(|v| v * v).sum::<f64>().sqrt()
}

pub(super) fn rel_diff(x: &[f64], y: &[f64]) -> f64 {
    let num = x
        .iter()
        .zip(y)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    num / y.iter().fold(0.0f64, |m, v| m.max(v.abs()))
}

pub(super) fn random_vec(rng: &mut Pcg64, n: usize) -> Vec<f64> {
    (0..n).map(|_| rng.random_range(-1.0..1.0)).collect()
}

/// Random sparse symmetric matrix: `per_row` random couplings per row in
/// [−1, 1]; diagonal = Σ|row| + 0.5, negated for rows with sign −1 (so
/// `signs` all +1 gives SPD, mixed signs with no coupling between −1 rows
/// … are not needed: quasi-definiteness comes from diagonal dominance).
pub(super) fn random_sym(n: usize, per_row: usize, signs: &[i8], seed: u64) -> SymMatrix {
    let mut rng = Pcg64::seed_from_u64(seed);
    let mut off = vec![0.0f64; n];
    let mut t = TripletBuilder::new(n);
    for i in 0..n {
        for _ in 0..per_row {
            let j = rng.random_range(0..n);
            if j == i {
                continue;
            }
            let v = rng.random_range(-1.0..1.0);
            t.add_sym(i, j, v);
            off[i] += v.abs();
            off[j] += v.abs();
        }
    }
    for i in 0..n {
        t.add(i, i, f64::from(signs[i]) * (off[i] + 0.5));
    }
    t.try_build().unwrap()
}
