//! The dense LU of the capacitance matrix C = I + S Eᵀ G E, grown by
//! bordering as update terms arrive (docs/sparse-design.md, "Terms and the
//! bordered capacitance LU").

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting;
use faer::linalg::matmul::matmul;
use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_unit_lower_triangular_in_place,
    solve_upper_triangular_in_place,
};
use faer::reborrow::{Reborrow, ReborrowMut};
use faer::{Accum, Mat, MatMut, Par};

/// The row-equilibrated capacitance matrix is treated as singular when an LU pivot is ≤ `CAPACITANCE_RTOL`.
pub const CAPACITANCE_RTOL: f64 = 1e-8;

/// LU of the row-equilibrated capacitance matrix, grown by bordering.
///
/// With Ĉ = diag(scale)⁻¹ C (each row scaled by its largest entry when it is
/// added), P Ĉ = L U, where P permutes rows only inside the block of rows
/// added together.  Adding p rows and columns to an m × m factorization,
///
/// ```text
///     [ Ĉ11 Ĉ12 ]   U12 = L11⁻¹ P1 Ĉ12,   X21 = Ĉ21 U11⁻¹,
///     [ Ĉ21 Ĉ22 ]   P2 (Ĉ22 − X21 U12) = L22 U22,   L21 = P2 X21,
/// ```
///
/// costs O(m² p) (faer's blocked triangular solves and product, and its
/// partial-pivoting LU of the p × p Schur complement) instead of the O(m³)
/// of a new LU.  The old pivots are not revisited, so this is a block LU
/// with pivoting inside blocks.  C = I + S Eᵀ G E stays close to I for the
/// lattice's damage steps (each removes 10 % of a truss's stiffness), every
/// pivot is checked against [`CAPACITANCE_RTOL`], and the backward error of
/// every solution guards the rest (a failure refactors).
#[derive(Debug, Clone)]
pub(super) struct CapLu {
    /// L (unit lower, below the diagonal) and U (on and above it) of P Ĉ.
    lu: Mat<f64>,
    /// Row k of P Ĉ is row perm[k] of Ĉ.
    perm: Vec<usize>,
    /// Row scales of C.
    scale: Vec<f64>,
    /// Sign of det(C).
    pub(super) det_sign: f64,
    /// Rows and columns reserved in `lu`.
    capacity: usize,
}

impl CapLu {
    /// Heap bytes of this LU (the reserved rows and columns).
    pub(super) fn bytes(&self) -> usize {
        (self.capacity * self.capacity + 2 * self.capacity) * std::mem::size_of::<f64>()
    }
}

impl CapLu {
    /// The factorization of a 0 × 0 matrix.
    pub(super) fn empty() -> Self {
        Self {
            lu: Mat::zeros(0, 0),
            perm: Vec::new(),
            scale: Vec::new(),
            det_sign: 1.0,
            capacity: 0,
        }
    }

    /// Dimension m.
    pub(super) fn m(&self) -> usize {
        self.perm.len()
    }

    /// Factor the m×m row-major `c`; `None` when a pivot is below [`CAPACITANCE_RTOL`] or not finite.
    #[cfg(test)]
    fn factor(c: Vec<f64>, m: usize) -> Option<Self> {
        let mut lu = Self::empty();
        lu.extend(m, |i, j| c[i * m + j]).then_some(lu)
    }

    /// Border with `p` new rows and columns, `c(i, j)` giving the entries C_ij
    /// of the grown matrix for i or j ≥ m; false (and the factorization is
    /// invalid) when a new pivot is below [`CAPACITANCE_RTOL`] or not finite.
    pub(super) fn extend(&mut self, p: usize, c: impl Fn(usize, usize) -> f64) -> bool {
        let m0 = self.m();
        let m1 = m0 + p;
        if p == 0 {
            return true;
        }
        let mut new_scale = Vec::with_capacity(p);
        for a in m0..m1 {
            let s = (0..m1).fold(0.0f64, |acc, j| acc.max(c(a, j).abs()));
            if !(s > 0.0 && s.is_finite()) {
                return false;
            }
            new_scale.push(s);
        }
        // Grow the storage geometrically, then the matrix (new entries zero).
        if m1 > self.capacity {
            self.capacity = m1.max(2 * self.capacity);
            self.lu.reserve(self.capacity, self.capacity);
        }
        self.lu.resize_with(m1, m1, |_, _| 0.0);
        // U12 = L11⁻¹ P1 Ĉ12.
        for k in 0..m0 {
            let i = self.perm[k];
            for b in 0..p {
                self.lu[(k, m0 + b)] = c(i, m0 + b) / self.scale[i];
            }
        }
        let (left, mut right) = self.lu.as_mut().split_at_col_mut(m0);
        let l11 = left.rb().subrows(0, m0);
        solve_unit_lower_triangular_in_place(l11, right.rb_mut().subrows_mut(0, m0), Par::Seq);
        // X21ᵀ (m0 × p) from U11ᵀ X21ᵀ = Ĉ21ᵀ.
        let mut xt = Mat::<f64>::from_fn(m0, p, |j, a| c(m0 + a, j) / new_scale[a]);
        solve_lower_triangular_in_place(l11.transpose(), xt.as_mut(), Par::Seq);
        // Schur complement Ĉ22 − X21 U12, and its LU with partial pivoting.
        let mut schur = Mat::<f64>::from_fn(p, p, |a, b| c(m0 + a, m0 + b) / new_scale[a]);
        if m0 > 0 {
            matmul(
                schur.as_mut(),
                Accum::Add,
                xt.transpose(),
                right.rb().subrows(0, m0),
                -1.0,
                Par::Seq,
            );
        }
        let mut perm2 = vec![0usize; p];
        let mut perm2_inv = vec![0usize; p];
        let mut mem = MemBuffer::new(partial_pivoting::factor::lu_in_place_scratch::<usize, f64>(
            p,
            p,
            Par::Seq,
            Default::default(),
        ));
        let (info, _) = partial_pivoting::factor::lu_in_place(
            schur.as_mut(),
            &mut perm2,
            &mut perm2_inv,
            Par::Seq,
            MemStack::new(&mut mem),
            Default::default(),
        );
        if info.transposition_count % 2 == 1 {
            self.det_sign = -self.det_sign;
        }
        for k in 0..p {
            let piv = schur[(k, k)];
            if !(piv.abs() > CAPACITANCE_RTOL && piv.is_finite()) {
                return false;
            }
            if piv < 0.0 {
                self.det_sign = -self.det_sign;
            }
        }
        // New rows: L21 = P2 X21, then L22 \ U22.
        for k in 0..p {
            let a = perm2[k];
            for j in 0..m0 {
                self.lu[(m0 + k, j)] = xt[(j, a)];
            }
            for b in 0..p {
                self.lu[(m0 + k, m0 + b)] = schur[(k, b)];
            }
        }
        self.perm.extend(perm2.iter().map(|&a| m0 + a));
        self.scale.extend(new_scale);
        true
    }

    /// Solve C w = b.
    pub(super) fn solve(&self, b: &[f64]) -> Vec<f64> {
        let m = self.m();
        let mut y: Vec<f64> = (0..m)
            .map(|k| b[self.perm[k]] / self.scale[self.perm[k]])
            .collect();
        if m == 0 {
            return y;
        }
        let lu = self.lu.as_ref();
        let mut v = MatMut::from_column_major_slice_mut(&mut y, m, 1);
        solve_unit_lower_triangular_in_place(lu, v.rb_mut(), Par::Seq);
        solve_upper_triangular_in_place(lu, v, Par::Seq);
        y
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::sparse::testing::*;
    use faer::linalg::solvers::Solve;
    use rand::{RngExt, SeedableRng};
    use rand_pcg::Pcg64;

    #[test]
    fn capacitance_lu() {
        // faer's blocked LU behind CapLu: solution, determinant sign, singular detection.
        let mut rng = Pcg64::seed_from_u64(40);
        for m in [1usize, 3, 40, 130] {
            let c: Vec<f64> = (0..m * m)
                .map(|k| rng.random_range(-1.0..1.0) + if k % (m + 1) == 0 { 0.5 } else { 0.0 })
                .collect();
            let lu = CapLu::factor(c.clone(), m).unwrap();
            let b = random_vec(&mut rng, m);
            let x = lu.solve(&b);
            let cm = Mat::<f64>::from_fn(m, m, |i, j| c[i * m + j]);
            let xd = cm
                .partial_piv_lu()
                .solve(&Mat::<f64>::from_fn(m, 1, |i, _| b[i]));
            let xd: Vec<f64> = (0..m).map(|i| xd[(i, 0)]).collect();
            assert!(rel_diff(&x, &xd) <= 1e-10, "m={m}");
            let det = cm.as_ref().determinant();
            assert_eq!(lu.det_sign > 0.0, det > 0.0, "m={m}: det {det}");
        }
        // Two equal rows: singular.
        let mut c: Vec<f64> = (0..25).map(|k| (k as f64).sin()).collect();
        for j in 0..5 {
            c[15 + j] = c[5 + j];
        }
        assert!(CapLu::factor(c, 5).is_none());
        // Grown by bordering, block by block (the old rows never change): after
        // each extension the solution and det(C)'s sign match a dense LU of the
        // leading block, for a near-identity C (the lattice's) and a general one.
        for spread in [0.1, 1.0] {
            let m = 1 + 3 + 40 + 1 + 130;
            let c: Vec<f64> = (0..m * m)
                .map(|k| {
                    spread * rng.random_range(-1.0..1.0) + if k % (m + 1) == 0 { 1.0 } else { 0.0 }
                })
                .collect();
            let mut lu = CapLu::empty();
            let mut size = 0;
            for p in [1usize, 3, 40, 1, 130] {
                assert!(lu.extend(p, |i, j| c[i * m + j]));
                size += p;
                assert_eq!(lu.m(), size);
                let b = random_vec(&mut rng, size);
                let x = lu.solve(&b);
                let cm = Mat::<f64>::from_fn(size, size, |i, j| c[i * m + j]);
                let xd = cm
                    .partial_piv_lu()
                    .solve(&Mat::<f64>::from_fn(size, 1, |i, _| b[i]));
                let xd: Vec<f64> = (0..size).map(|i| xd[(i, 0)]).collect();
                assert!(rel_diff(&x, &xd) <= 1e-10, "spread {spread}, m={size}");
                let det = cm.as_ref().determinant();
                assert_eq!(
                    lu.det_sign > 0.0,
                    det > 0.0,
                    "spread {spread}, m={size}: det {det}"
                );
            }
        }
        // A new row equal to an old one: the bordering reports the singular pivot.
        // Rows 0 and 3 are (cos j)_j, the others 2·e_i.
        let c = |i: usize, j: usize| match i {
            0 | 3 => (j as f64).cos(),
            _ if i == j => 2.0,
            _ => 0.0,
        };
        let mut lu = CapLu::empty();
        assert!(lu.extend(3, c));
        assert!(!lu.extend(2, c));
    }
}
