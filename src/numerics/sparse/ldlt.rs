//! [`LdltFactor`]: faer's low-level sparse LDLᵀ with every pivot checked.
//!
//! A quasi-definite matrix has PAPᵀ = LDLᵀ for any symmetric permutation P,
//! each pivot with the sign of its block (docs/sparse-design.md, "The
//! systems"), so an AMD ordering and a pivot-free LDLᵀ suffice.  The symbolic
//! analysis is done once per pattern (`Par::Seq`), numeric refactorizations
//! reuse it.  A pivot that is zero, tiny relative to its row ([`PIVOT_RTOL`]),
//! non-finite or of the wrong sign (when expected signs are given: the
//! inertia check) is a [`FactorError`], never turned into inf/NaN.

use std::fmt;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::ldlt::factor::{LdltError, LdltRegularization};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LdltRef, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::{Conj, Mat, MatMut, Par, Side};

use super::FactorError;
use super::matrix::SymMatrix;
use super::memory::{MemoryParts, vec_bytes};
use super::supernodal::Blocks;

/// A pivot d_k is treated as zero when |d_k| ≤ `PIVOT_RTOL` · max_j |A_kj| (row k of the factored matrix).
pub const PIVOT_RTOL: f64 = 1e-12;

/// A matrix pattern's number of stored entries and a hash of its column
/// pointers and row indices (in-process comparisons only).
fn pattern_key(a: &SymMatrix) -> (usize, u64) {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    a.col_ptr.hash(&mut h);
    a.row_idx.hash(&mut h);
    (a.row_idx.len(), h.finish())
}

/// LDLᵀ factorization: symbolic analysis once per pattern, numeric refactorizations after.
pub struct LdltFactor {
    pub(super) n: usize,
    /// The analysed pattern, as its number of stored entries and a hash of
    /// its column pointers and row indices (a refactorization must match it;
    /// the pattern itself is not copied: it is as large as a third of A).
    pattern: (usize, u64),
    pub(super) symbolic: SymbolicCholesky<u32>,
    pub(super) values: Vec<f64>,
    spare: Vec<f64>,
    pub(super) signs: Option<Vec<i8>>,
    /// fwd[k] = original index of the k-th pivot.
    pub(super) fwd: Vec<usize>,
    /// inv[i] = pivot position of original index i (inverse of `fwd`).
    pub(super) inv: Vec<usize>,
    /// Supernodal view of the factor's structure (for the partial solves).
    pub(super) blocks: Blocks,
    /// 1/d_k for every pivot, in pivot order.
    pub(super) dinv: Vec<f64>,
    nnz_l: usize,
    flops: f64,
    /// Largest number of nonzeros in a row of L (diagonal included): the most
    /// terms any forward-solve component or factor entry sums.
    pub(super) max_row_count: usize,
    /// Largest number of nonzeros in a column of L (diagonal included): the
    /// most terms any backward-solve component sums.
    pub(super) max_col_count: usize,
    /// Relative pivot tolerance ([`PIVOT_RTOL`] unless set by [`LdltFactor::with_pivot_rtol`]).
    pivot_rtol: f64,
    /// ‖A‖∞ of the matrix last factored.
    norm_inf: f64,
    /// faer's workspace for the numeric factorization, kept across
    /// refactorizations (several MB, page-faulted afresh if reallocated).
    scratch: MemBuffer,
    /// Bytes of `scratch`.
    scratch_bytes: usize,
}

impl fmt::Debug for LdltFactor {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("LdltFactor")
            .field("n", &self.n)
            .field("nnz_a_upper", &self.pattern.0)
            .field("nnz_l", &self.nnz_l)
            .field("factor_flops", &self.flops)
            .field(
                "supernodal",
                &matches!(self.symbolic.raw(), SymbolicCholeskyRaw::Supernodal(_)),
            )
            .field("signs", &self.signs.is_some())
            .finish()
    }
}

impl LdltFactor {
    /// `signs`: optional expected sign of each pivot (+1 for displacement DOFs, −1 for pressure DOFs); a pivot that is zero, non-finite, or (if signs given) of the wrong sign is an error, never a silent inf/NaN.
    pub fn new(a: &SymMatrix, signs: Option<Vec<i8>>) -> Result<Self, FactorError> {
        Self::new_with(a, signs, SupernodalThreshold::AUTO)
    }

    /// [`LdltFactor::new`] with another relative pivot tolerance: fourth-order
    /// operators (beams) legitimately reach pivot ratios near 1e-13 on fine
    /// meshes, far above round-off but below [`PIVOT_RTOL`].
    pub fn with_pivot_rtol(
        a: &SymMatrix,
        signs: Option<Vec<i8>>,
        pivot_rtol: f64,
    ) -> Result<Self, FactorError> {
        Self::new_with_rtol(a, signs, SupernodalThreshold::AUTO, pivot_rtol)
    }

    /// [`LdltFactor::new`] with faer's simplicial/supernodal selection threshold.
    pub(super) fn new_with(
        a: &SymMatrix,
        signs: Option<Vec<i8>>,
        threshold: SupernodalThreshold,
    ) -> Result<Self, FactorError> {
        Self::new_with_rtol(a, signs, threshold, PIVOT_RTOL)
    }

    /// The constructor behind the others.
    fn new_with_rtol(
        a: &SymMatrix,
        signs: Option<Vec<i8>>,
        threshold: SupernodalThreshold,
        pivot_rtol: f64,
    ) -> Result<Self, FactorError> {
        let n = a.n;
        if let Some(s) = &signs {
            if s.len() != n {
                return Err(FactorError::Pattern(format!(
                    "signs has length {}, matrix has n = {n}",
                    s.len()
                )));
            }
            if let Some(k) = s.iter().position(|&v| v != 1 && v != -1) {
                return Err(FactorError::Pattern(format!(
                    "signs[{k}] = {} (must be +1 or -1)",
                    s[k]
                )));
            }
        }
        let symbolic = factorize_symbolic_cholesky(
            a.faer_ref().symbolic(),
            Side::Upper,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams {
                supernodal_flop_ratio_threshold: threshold,
                ..Default::default()
            },
        )
        .map_err(|e| FactorError::Pattern(format!("symbolic analysis failed: {e:?}")))?;
        let fwd: Vec<usize> = match symbolic.perm() {
            Some(p) => p.arrays().0.iter().map(|&i| i as usize).collect(),
            None => (0..n).collect(),
        };
        let mut inv = vec![0; n];
        for (k, &i) in fwd.iter().enumerate() {
            inv[i] = k;
        }
        let blocks = Blocks::new(&symbolic);
        let col_counts = column_counts(&symbolic);
        let nnz_l = col_counts.iter().sum();
        let max_col_count = col_counts.iter().copied().max().unwrap_or(0);
        let max_row_count = blocks.row_counts(n).into_iter().max().unwrap_or(0);
        let flops = col_counts.iter().map(|&c| (c as f64) * (c as f64)).sum();
        let scratch_req =
            symbolic.factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Default::default());
        let scratch = MemBuffer::new(scratch_req);
        super::phase_end("symbolic analysis (ordering, elimination tree, supernodes)");
        let mut f = Self {
            n,
            pattern: pattern_key(a),
            values: Vec::new(),
            spare: Vec::new(),
            symbolic,
            signs,
            fwd,
            inv,
            blocks,
            dinv: Vec::new(),
            nnz_l,
            flops,
            max_row_count,
            max_col_count,
            pivot_rtol,
            norm_inf: 0.0,
            scratch,
            scratch_bytes: scratch_req.size_bytes(),
        };
        let mut values = vec![0.0; f.symbolic.len_val()];
        (f.dinv, f.norm_inf) = f.numeric_into(&mut values, a)?;
        f.values = values;
        super::phase_end("numeric factorization");
        Ok(f)
    }

    /// Numeric refactorization of a matrix with the same pattern; on error the previous factorization is kept.
    ///
    /// It factors into a spare buffer of the factor's size and swaps it in
    /// on success, so it holds two factors' values; where the previous
    /// matrix is at hand, [`LdltFactor::refactor_in_place`] holds one.
    pub fn refactor(&mut self, a: &SymMatrix) -> Result<(), FactorError> {
        self.check_pattern(a)?;
        let mut spare = std::mem::take(&mut self.spare);
        spare.resize(self.symbolic.len_val(), 0.0);
        let res = self.numeric_into(&mut spare, a);
        self.spare = spare;
        (self.dinv, self.norm_inf) = res?;
        std::mem::swap(&mut self.values, &mut self.spare);
        Ok(())
    }

    /// Numeric refactorization of `a` (same pattern) into the factor's own
    /// values, holding no second copy of them.  On error the factor is left
    /// invalid: refactor it (e.g. from the previous matrix, which gives the
    /// previous factor bit for bit) before its next solve.
    pub fn refactor_in_place(&mut self, a: &SymMatrix) -> Result<(), FactorError> {
        self.check_pattern(a)?;
        self.spare = Vec::new();
        let mut values = std::mem::take(&mut self.values);
        values.resize(self.symbolic.len_val(), 0.0);
        let res = self.numeric_into(&mut values, a);
        self.values = values;
        (self.dinv, self.norm_inf) = res?;
        Ok(())
    }

    fn check_pattern(&self, a: &SymMatrix) -> Result<(), FactorError> {
        if a.n != self.n || pattern_key(a) != self.pattern {
            return Err(FactorError::Pattern(
                "refactor: matrix pattern differs from the analysed one".into(),
            ));
        }
        Ok(())
    }

    /// Dimension n.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Expected pivot signs given at construction, if any.
    pub fn signs(&self) -> Option<&[i8]> {
        self.signs.as_deref()
    }

    /// Solve A x = b in place (x holds b on entry).
    ///
    /// # Panics
    /// If `x.len()` differs from n (a caller indexing bug).
    pub fn solve_in_place(&self, x: &mut [f64]) {
        assert_eq!(x.len(), self.n, "LdltFactor::solve_in_place: wrong length");
        if self.n == 0 {
            return;
        }
        let n = self.n;
        self.solve_mat_in_place(MatMut::from_column_major_slice_mut(x, n, 1));
    }

    /// Solve A X = B for several right-hand sides with one faer call (each `cols[k]` holds b_k on entry, x_k on exit).
    ///
    /// # Panics
    /// If some column's length differs from n (a caller indexing bug).
    pub fn solve_many_in_place(&self, cols: &mut [Vec<f64>]) {
        let n = self.n;
        for c in cols.iter() {
            assert_eq!(c.len(), n, "LdltFactor::solve_many_in_place: wrong length");
        }
        if cols.is_empty() || n == 0 {
            return;
        }
        let mut m = Mat::<f64>::from_fn(n, cols.len(), |i, j| cols[j][i]);
        self.solve_mat_in_place(m.as_mut());
        for (j, c) in cols.iter_mut().enumerate() {
            c.copy_from_slice(m.col_as_slice(j));
        }
    }

    /// Heap bytes held by this factorization, by part: the factor's values,
    /// the spare buffer a refactorization writes into (so that a failed one
    /// keeps the previous factor), the symbolic analysis, the permutation, the supernodal view, D⁻¹ and faer's
    /// factorization workspace.
    pub fn memory(&self) -> MemoryParts {
        let mut m = MemoryParts::default();
        m.push("factor values (L, D)", vec_bytes(&self.values));
        m.push(
            "factor spare values (refactorization buffer)",
            vec_bytes(&self.spare),
        );
        let idx = std::mem::size_of::<u32>();
        let symbolic = match self.symbolic.raw() {
            SymbolicCholeskyRaw::Simplicial(s) => (s.col_ptr().len() + s.row_idx().len()) * idx,
            SymbolicCholeskyRaw::Supernodal(s) => {
                (s.supernode_begin().len()
                    + s.col_ptr_for_row_idx().len()
                    + s.col_ptr_for_val().len()
                    + s.row_idx().len())
                    * idx
            }
        } + self.symbolic.perm().map_or(0, |p| 2 * p.len() * idx);
        m.push("symbolic analysis (faer)", symbolic);
        m.push("permutation", vec_bytes(&self.fwd) + vec_bytes(&self.inv));
        m.push("supernodal view (patterns, offsets)", self.blocks.bytes());
        m.push("D⁻¹", vec_bytes(&self.dinv));
        m.push("factorization workspace (faer)", self.scratch_bytes);
        m
    }

    /// Bytes of the factor proper: the values of L and D (what a
    /// factorization must hold at the least).
    pub fn factor_bytes(&self) -> usize {
        self.symbolic.len_val() * std::mem::size_of::<f64>()
    }

    /// Number of nonzeros of L, diagonal included (cost model).
    pub fn factor_nnz(&self) -> usize {
        self.nnz_l
    }

    /// Estimated flops of one numeric factorization (Σ colcount²).
    pub fn factor_flops(&self) -> f64 {
        self.flops
    }

    /// Estimated flops of one solve, 4·nnz(L) + n.
    pub fn solve_flops(&self) -> f64 {
        4.0 * self.nnz_l as f64 + self.n as f64
    }

    fn solve_mat_in_place(&self, rhs: MatMut<'_, f64>) {
        let k = rhs.ncols();
        let mut mem = MemBuffer::new(self.symbolic.solve_in_place_scratch::<f64>(k, Par::Seq));
        let stack = MemStack::new(&mut mem);
        LdltRef::new(&self.symbolic, &self.values).solve_in_place_with_conj(
            Conj::No,
            rhs,
            Par::Seq,
            stack,
        );
    }

    /// ‖A‖∞ of the matrix last factored (the scale of backward errors).
    pub fn matrix_norm_inf(&self) -> f64 {
        self.norm_inf
    }

    /// Numeric factorization of `a` into `values` (the factor's size),
    /// followed by the pivot checks; returns 1/D in pivot order and ‖A‖∞.
    fn numeric_into(
        &mut self,
        values: &mut [f64],
        a: &SymMatrix,
    ) -> Result<(Vec<f64>, f64), FactorError> {
        let n = self.n;
        if n == 0 {
            return Ok((Vec::new(), 0.0));
        }
        let scan = a.row_scan()?;
        let stack = MemStack::new(&mut self.scratch);
        let res = self
            .symbolic
            .factorize_numeric_ldlt(
                values,
                a.faer_ref(),
                Side::Upper,
                LdltRegularization::default(),
                Par::Seq,
                stack,
                Default::default(),
            )
            .map(|_| ());
        if let Err(LdltError::ZeroPivot { index }) = res {
            // faer's simplicial kernel reports a 1-based index, the supernodal one a 0-based index.
            let k = match self.symbolic.raw() {
                SymbolicCholeskyRaw::Simplicial(_) => index.saturating_sub(1),
                SymbolicCholeskyRaw::Supernodal(_) => index,
            }
            .min(n - 1);
            return Err(FactorError::Singular {
                pivot: self.fwd[k],
                value: 0.0,
            });
        }
        let d = pivots(&self.symbolic, values);
        let scale = &scan.abs_max;
        for (k, &dk) in d.iter().enumerate() {
            let orig = self.fwd[k];
            if !dk.is_finite() {
                return Err(FactorError::NonFinite(format!(
                    "pivot of row {orig} is {dk}"
                )));
            }
            if dk == 0.0 || dk.abs() <= self.pivot_rtol * scale[orig] {
                return Err(FactorError::Singular {
                    pivot: orig,
                    value: dk,
                });
            }
            if let Some(s) = &self.signs {
                let expected = s[orig];
                if (expected > 0) != (dk > 0.0) {
                    return Err(FactorError::WrongInertia {
                        pivot: orig,
                        value: dk,
                        expected_sign: expected,
                    });
                }
            }
        }
        Ok((d.iter().map(|&dk| 1.0 / dk).collect(), scan.norm_inf))
    }
}

/// Column counts of L (diagonal included), in pivot order.
fn column_counts(symbolic: &SymbolicCholesky<u32>) -> Vec<usize> {
    match symbolic.raw() {
        SymbolicCholeskyRaw::Simplicial(s) => {
            let cp = s.col_ptr();
            (0..s.ncols())
                .map(|k| (cp[k + 1] - cp[k]) as usize)
                .collect()
        }
        SymbolicCholeskyRaw::Supernodal(s) => {
            let mut cc = Vec::with_capacity(s.ncols());
            for si in 0..s.n_supernodes() {
                let ncols = (s.supernode_end()[si] - s.supernode_begin()[si]) as usize;
                let plen = s.supernode(si).pattern().len();
                cc.extend((0..ncols).map(|c| ncols - c + plen));
            }
            cc
        }
    }
}

/// Diagonal D of the LDLᵀ factor, in pivot order.
fn pivots(symbolic: &SymbolicCholesky<u32>, values: &[f64]) -> Vec<f64> {
    match symbolic.raw() {
        SymbolicCholeskyRaw::Simplicial(s) => {
            let cp = s.col_ptr();
            (0..s.ncols()).map(|k| values[cp[k] as usize]).collect()
        }
        SymbolicCholeskyRaw::Supernodal(s) => {
            let mut d = vec![0.0; s.ncols()];
            for si in 0..s.n_supernodes() {
                let begin = s.supernode_begin()[si] as usize;
                let ncols = s.supernode_end()[si] as usize - begin;
                let nrows = ncols + s.supernode(si).pattern().len();
                let off = s.col_ptr_for_val()[si] as usize;
                for c in 0..ncols {
                    d[begin + c] = values[off + c * nrows + c];
                }
            }
            d
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::sparse::TripletBuilder;
    use crate::numerics::sparse::testing::*;
    use faer::linalg::solvers::Solve;
    use rand::SeedableRng;
    use rand_pcg::Pcg64;

    #[test]
    fn ldlt_matches_dense_solve() {
        let lat = lattice(30, 30, 1, None);
        let a = &lat.a;
        let n = a.n();
        assert_eq!(n, 2700);
        let f = LdltFactor::new(a, Some(lat.signs.clone())).unwrap();
        let mut rng = Pcg64::seed_from_u64(7);
        let r = random_vec(&mut rng, n);
        let mut x = r.clone();
        f.solve_in_place(&mut x);
        let res = rel_residual(a, &x, &r);
        // Reference: dense LU with partial pivoting.
        let d = dense(a);
        let rhs = Mat::<f64>::from_fn(n, 1, |i, _| r[i]);
        let xd = d.partial_piv_lu().solve(&rhs);
        let xd: Vec<f64> = (0..n).map(|i| xd[(i, 0)]).collect();
        let diff = rel_diff(&x, &xd);
        eprintln!(
            "ldlt n={n} nnz(A_upper)={} nnz(L)={} residual={res:e} diff_vs_dense={diff:e}",
            a.nnz(),
            f.factor_nnz()
        );
        // The system is well conditioned (K ≥ 0.05 I, cH ≥ 0.1 I): a backward-stable
        // solve gives ~1e-15; 1e-10 leaves room for both methods' rounding.
        assert!(res <= 1e-10, "relative residual {res:e}");
        assert!(diff <= 1e-10, "difference to dense solve {diff:e}");

        // Multi-RHS agrees with single solves.
        let mut cols = vec![r.clone(), random_vec(&mut rng, n)];
        let mut x1 = cols[1].clone();
        f.solve_in_place(&mut x1);
        f.solve_many_in_place(&mut cols);
        assert!(rel_diff(&cols[0], &x) <= 1e-13);
        assert!(rel_diff(&cols[1], &x1) <= 1e-13);

        // Inertia (Sylvester): exactly n_u positive and n_p negative pivots.
        let dpiv = pivots(&f.symbolic, &f.values);
        let pos = dpiv.iter().filter(|&&d| d > 0.0).count();
        assert_eq!(pos, lat.n_u);
        assert_eq!(dpiv.len() - pos, lat.nodes);

        // Cost model numbers are consistent.
        assert!(f.factor_nnz() >= a.nnz());
        assert!(f.factor_flops() >= f.factor_nnz() as f64);
        assert_eq!(f.solve_flops(), 4.0 * f.factor_nnz() as f64 + n as f64);

        // Refactor with new values, same pattern.
        let mut a2 = a.clone();
        for v in a2.values_mut() {
            *v *= 2.0;
        }
        let mut f2 = f;
        f2.refactor(&a2).unwrap();
        let mut x2 = r.clone();
        f2.solve_in_place(&mut x2);
        assert!(rel_residual(&a2, &x2, &r) <= 1e-10);
    }

    #[test]
    fn small_and_simplicial_factorizations() {
        // A small matrix (faer picks the simplicial kernel) checked against a dense solve.
        let lat = lattice(4, 3, 3, None);
        let f = LdltFactor::new(&lat.a, Some(lat.signs.clone())).unwrap();
        let n = lat.a.n();
        let mut rng = Pcg64::seed_from_u64(1);
        let r = random_vec(&mut rng, n);
        let mut x = r.clone();
        f.solve_in_place(&mut x);
        assert!(rel_residual(&lat.a, &x, &r) <= 1e-12);
        let dpiv = pivots(&f.symbolic, &f.values);
        assert_eq!(dpiv.iter().filter(|&&d| d > 0.0).count(), lat.n_u);
        // Empty matrix is fine.
        let e = TripletBuilder::new(0).build();
        let fe = LdltFactor::new(&e, None).unwrap();
        let mut v: Vec<f64> = vec![];
        fe.solve_in_place(&mut v);
    }

    #[test]
    fn both_faer_kernels() {
        // Force faer's simplicial and supernodal kernels: the pivot extraction
        // (inertia) and the zero-pivot index mapping must work for both.
        let lat = lattice(16, 16, 15, None);
        let n = lat.a.n();
        let mut rng = Pcg64::seed_from_u64(4);
        let r = random_vec(&mut rng, n);
        let mut zero_row = TripletBuilder::new(n);
        for j in 0..n {
            for p in lat.a.col_ptr()[j] as usize..lat.a.col_ptr()[j + 1] as usize {
                let i = lat.a.row_idx()[p] as usize;
                if i != 77 && j != 77 {
                    zero_row.add_sym(i, j, lat.a.values()[p]);
                }
            }
        }
        let zero_row = zero_row.try_build().unwrap();
        for (name, th) in [
            ("simplicial", SupernodalThreshold::FORCE_SIMPLICIAL),
            ("supernodal", SupernodalThreshold::FORCE_SUPERNODAL),
        ] {
            let f = LdltFactor::new_with(&lat.a, Some(lat.signs.clone()), th).unwrap();
            let supernodal = matches!(f.symbolic.raw(), SymbolicCholeskyRaw::Supernodal(_));
            assert_eq!(supernodal, name == "supernodal");
            let mut x = r.clone();
            f.solve_in_place(&mut x);
            let res = rel_residual(&lat.a, &x, &r);
            // Well-conditioned system: backward-stable solve, ~1e-16.
            assert!(res <= 1e-12, "{name}: residual {res:e}");
            let d = pivots(&f.symbolic, &f.values);
            assert_eq!(d.iter().filter(|&&v| v > 0.0).count(), lat.n_u, "{name}");
            // Quasi-definite: every pivot has the sign of its DOF, in any ordering.
            for (k, &dk) in d.iter().enumerate() {
                assert_eq!(dk > 0.0, lat.signs[f.fwd[k]] > 0, "{name}: pivot {k}");
            }
            let e = LdltFactor::new_with(&zero_row, Some(lat.signs.clone()), th).unwrap_err();
            assert_eq!(
                e,
                FactorError::Singular {
                    pivot: 77,
                    value: 0.0
                },
                "{name}"
            );
        }
    }

    #[test]
    fn inertia_check() {
        let lat = lattice(12, 12, 2, None);
        // Correct signs accepted (also without signs).
        assert!(LdltFactor::new(&lat.a, Some(lat.signs.clone())).is_ok());
        assert!(LdltFactor::new(&lat.a, None).is_ok());
        // The same matrix claimed SPD: some (pressure) pivot must be rejected.
        let err = LdltFactor::new(&lat.a, Some(vec![1; lat.a.n()])).unwrap_err();
        match err {
            FactorError::WrongInertia {
                pivot,
                value,
                expected_sign,
            } => {
                assert!(pivot >= lat.n_u, "first wrong pivot is a pressure DOF");
                assert!(value < 0.0);
                assert_eq!(expected_sign, 1);
            }
            e => panic!("expected WrongInertia, got {e:?}"),
        }
        // An indefinite matrix claimed SPD: diag(1, -1, 1) with couplings.
        let mut t = TripletBuilder::new(3);
        t.add(0, 0, 2.0);
        t.add(1, 1, 1.0);
        t.add(2, 2, 1.0);
        t.add_sym(0, 1, 3.0);
        let a = t.try_build().unwrap();
        assert!(matches!(
            LdltFactor::new(&a, Some(vec![1, 1, 1])),
            Err(FactorError::WrongInertia { .. })
        ));
        // Bad sign vectors.
        assert!(matches!(
            LdltFactor::new(&a, Some(vec![1, 1])),
            Err(FactorError::Pattern(_))
        ));
        assert!(matches!(
            LdltFactor::new(&a, Some(vec![1, 0, 1])),
            Err(FactorError::Pattern(_))
        ));
    }

    #[test]
    fn singular_and_bad_matrices() {
        // Zero row/column 5 in the lattice matrix: Singular at pivot 5, no NaN.
        let lat = lattice(8, 8, 4, None);
        let n = lat.a.n();
        let mut t = TripletBuilder::new(n);
        for j in 0..n {
            for p in lat.a.col_ptr()[j] as usize..lat.a.col_ptr()[j + 1] as usize {
                let i = lat.a.row_idx()[p] as usize;
                if i != 5 && j != 5 {
                    t.add_sym(i, j, lat.a.values()[p]);
                }
            }
        }
        let s = t.try_build().unwrap();
        match LdltFactor::new(&s, Some(lat.signs.clone())) {
            Err(FactorError::Singular { pivot, value }) => {
                assert_eq!(pivot, 5);
                assert_eq!(value, 0.0);
            }
            r => panic!("expected Singular, got {r:?}"),
        }
        // Same pattern as the lattice, zeroed values: refactor fails, old factor kept.
        let mut f = LdltFactor::new(&lat.a, Some(lat.signs.clone())).unwrap();
        let mut z = lat.a.clone();
        for c in 0..n {
            for p in z.col_ptr[c] as usize..z.col_ptr[c + 1] as usize {
                if z.row_idx[p] == 9 || c == 9 {
                    z.values[p] = 0.0;
                }
            }
        }
        assert!(matches!(
            f.refactor(&z),
            Err(FactorError::Singular { pivot: 9, .. })
        ));
        let mut rng = Pcg64::seed_from_u64(3);
        let r = random_vec(&mut rng, n);
        let mut x = r.clone();
        f.solve_in_place(&mut x);
        assert!(
            rel_residual(&lat.a, &x, &r) <= 1e-12,
            "old factor still valid"
        );
        // In place: the failed factorization leaves no spare copy, and
        // factoring the previous matrix again gives the old factor bit for bit.
        let before = (f.values.clone(), f.dinv.clone());
        assert!(matches!(
            f.refactor_in_place(&z),
            Err(FactorError::Singular { pivot: 9, .. })
        ));
        assert!(f.spare.is_empty());
        f.refactor_in_place(&lat.a).unwrap();
        let same = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
        assert!(same(&f.values, &before.0) && same(&f.dinv, &before.1));
        assert_eq!(
            f.memory()
                .get("factor spare values (refactorization buffer)"),
            0
        );
        // Numerically singular (not exactly zero): [[1, 1], [1, 1 + 1e-15]].
        let mut t = TripletBuilder::new(2);
        t.add(0, 0, 1.0);
        t.add(1, 1, 1.0 + 1e-15);
        t.add_sym(0, 1, 1.0);
        assert!(matches!(
            LdltFactor::new(&t.build(), None),
            Err(FactorError::Singular { .. })
        ));
        // Non-finite entries and pattern mismatch.
        let mut nan = lat.a.clone();
        nan.values_mut()[3] = f64::INFINITY;
        assert!(matches!(f.refactor(&nan), Err(FactorError::NonFinite(_))));
        assert!(matches!(
            LdltFactor::new(&nan, None),
            Err(FactorError::NonFinite(_))
        ));
        assert!(matches!(f.refactor(&s), Err(FactorError::Pattern(_))));
    }
}
