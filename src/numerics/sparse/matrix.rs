//! Storage of the symmetric matrices: [`SymMatrix`], the narrow-index
//! pattern of the residual mat-vec, and [`TripletBuilder`].
//!
//! [`SymMatrix`] stores the **upper triangle** (row ≤ column) in compressed
//! columns, row indices sorted, the diagonal always present (an explicit zero
//! if nothing was added there).  Its indices are 32-bit (faer analyses and
//! factors it with `u32` indices): n and the number of stored entries are at
//! most [`MAX_INDEX`], 2³¹ − 1 (faer's bound for a 32-bit index), which at
//! 12 bytes per entry is 26 GB of matrix.  [`TripletBuilder`] takes entries of the FULL
//! symmetric matrix: for i ≠ j the caller adds both (i, j, v) and (j, i, v)
//! (or once through [`TripletBuilder::add_sym`]); see [`TripletBuilder::add`].

use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};

use super::FactorError;

/// Relative tolerance of the symmetry check in [`TripletBuilder::try_build`].
pub const SYMMETRY_RTOL: f64 = 1e-12;

/// Largest dimension and number of stored entries of a [`SymMatrix`] (faer's bound for 32-bit indices).
pub const MAX_INDEX: usize = i32::MAX as usize;

/// `i` as a stored 32-bit index.
///
/// # Panics
/// If `i` exceeds [`MAX_INDEX`] (a matrix far beyond any memory it could be built in).
#[inline(always)]
pub(super) fn index(i: usize) -> u32 {
    assert!(i <= MAX_INDEX, "sparse index {i} exceeds {MAX_INDEX}");
    i as u32
}

/// Symmetric sparse matrix in compressed-column form, built from triplets.
///
/// Only the upper triangle (row ≤ column) is stored, row indices sorted in
/// each column, every diagonal entry present (possibly an explicit zero).
#[derive(Debug, Clone, PartialEq)]
pub struct SymMatrix {
    pub(super) n: usize,
    pub(super) col_ptr: Vec<u32>,
    pub(super) row_idx: Vec<u32>,
    pub(super) values: Vec<f64>,
}

impl SymMatrix {
    /// Dimension n of the n×n matrix.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Number of stored (upper-triangle) entries.
    pub fn nnz(&self) -> usize {
        self.values.len()
    }

    /// Column pointers of the upper-triangle storage (length n + 1).
    pub fn col_ptr(&self) -> &[u32] {
        &self.col_ptr
    }

    /// Row indices of the upper-triangle storage (sorted within each column).
    pub fn row_idx(&self) -> &[u32] {
        &self.row_idx
    }

    /// Stored values (upper triangle, same order as [`SymMatrix::row_idx`]).
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Mutable stored values; locate entry (i, j) with [`SymMatrix::index_of`].
    pub fn values_mut(&mut self) -> &mut [f64] {
        &mut self.values
    }

    /// Position in [`SymMatrix::values`] of entry (i, j) (or (j, i)); `None` if outside the pattern or out of range.
    pub fn index_of(&self, i: usize, j: usize) -> Option<usize> {
        if i >= self.n || j >= self.n {
            return None;
        }
        let (r, c) = if i <= j { (i, j) } else { (j, i) };
        let start = self.col_ptr[c] as usize;
        let end = self.col_ptr[c + 1] as usize;
        self.row_idx[start..end]
            .binary_search(&(r as u32))
            .ok()
            .map(|k| start + k)
    }

    /// Value of entry (i, j); 0.0 outside the pattern.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.index_of(i, j).map_or(0.0, |p| self.values[p])
    }

    /// y = A x with the full symmetric matrix.
    ///
    /// # Panics
    /// If `x.len()` or `y.len()` differs from n (a caller indexing bug).
    pub fn mul_vec(&self, x: &[f64], y: &mut [f64]) {
        assert_eq!(x.len(), self.n, "SymMatrix::mul_vec: x has wrong length");
        assert_eq!(y.len(), self.n, "SymMatrix::mul_vec: y has wrong length");
        y.fill(0.0);
        for j in 0..self.n {
            let xj = x[j];
            let mut acc = 0.0;
            for p in self.col_ptr[j] as usize..self.col_ptr[j + 1] as usize {
                let i = self.row_idx[p] as usize;
                let v = self.values[p];
                if i == j {
                    acc += v * xj;
                } else {
                    y[i] += v * xj;
                    acc += v * x[i];
                }
            }
            y[j] += acc;
        }
    }

    /// True when both matrices have the same dimension and stored pattern.
    pub fn same_pattern(&self, other: &SymMatrix) -> bool {
        self.n == other.n && self.col_ptr == other.col_ptr && self.row_idx == other.row_idx
    }

    /// One pass over the stored entries: max_j |A_kj| for every row k of the
    /// full symmetric matrix and ‖A‖∞; an error names the first non-finite entry.
    pub(super) fn row_scan(&self) -> Result<RowScan, FactorError> {
        let n = self.n;
        let (mut abs_max, mut abs_sum) = (vec![0.0f64; n], vec![0.0f64; n]);
        for j in 0..n {
            let (start, end) = (self.col_ptr[j] as usize, self.col_ptr[j + 1] as usize);
            let (rows, vals) = (&self.row_idx[start..end], &self.values[start..end]);
            if let Some(p) = vals.iter().position(|v| !v.is_finite()) {
                return Err(FactorError::NonFinite(format!(
                    "matrix entry ({}, {j}) is {}",
                    rows[p], vals[p]
                )));
            }
            // Column j above the diagonal is row j left of it: its part of
            // row j is summed here, its part of the rows i < j scattered.
            let (mut m, mut t) = (0.0f64, 0.0f64);
            for (&i, &v) in rows.iter().zip(vals) {
                let i = i as usize;
                let a = v.abs();
                (m, t) = (m.max(a), t + a);
                if i != j {
                    abs_max[i] = abs_max[i].max(a);
                    abs_sum[i] += a;
                }
            }
            abs_max[j] = abs_max[j].max(m);
            abs_sum[j] += t;
        }
        let norm_inf = abs_sum.into_iter().fold(0.0, f64::max);
        Ok(RowScan { abs_max, norm_inf })
    }

    /// Borrow as a faer sparse column matrix (upper triangle).
    pub(super) fn faer_ref(&self) -> SparseColMatRef<'_, u32, f64> {
        SparseColMatRef::new(
            SymbolicSparseColMatRef::new_checked(
                self.n,
                self.n,
                &self.col_ptr,
                None,
                &self.row_idx,
            ),
            &self.values,
        )
    }
}

/// `v` summed into stored entry `p` of the upper (`lower` false) or the
/// lower triangle's sums, and the triangle marked given (bit 0, bit 1).
fn add_to_triangle(sums: [&mut [f64]; 2], given: &mut [u8], p: usize, lower: bool, v: f64) {
    let t = usize::from(lower);
    let [up, lo] = sums;
    if lower {
        lo[p] += v
    } else {
        up[p] += v
    }
    given[p] |= 1 << t;
}

/// Pass 1 of a build from repeatable triplets (entry (i, j) stored in
/// column max(i, j)): the entries per column, each column's diagonal
/// included (`next`, for the caller's filling pass), the column starts, and
/// the number of triplets `emit` gives (in range or not).
fn column_starts(
    n: usize,
    emit: &impl Fn(&mut dyn FnMut(usize, usize, f64)),
) -> (Vec<usize>, Vec<usize>, usize) {
    let mut next = vec![1usize; n];
    let mut count = 0usize;
    emit(&mut |i, j, _| {
        if i < n && j < n {
            next[i.max(j)] += 1;
        }
        count += 1;
    });
    let mut col_ptr = Vec::with_capacity(n + 1);
    col_ptr.push(0);
    for (c, &k) in next.iter().enumerate() {
        col_ptr.push(col_ptr[c] + k);
    }
    (next, col_ptr, count)
}

impl SymMatrix {
    /// The matrix [`TripletBuilder::build`] makes of the triplets `emit`
    /// gives (full-matrix convention, duplicates summed in the order given,
    /// the two triangles averaged, out-of-range triplets dropped), bit for
    /// bit, without storing the triplets: `emit` is called three times (to
    /// count each column's entries, to place their rows, to sum their
    /// values) and must give the same triplets in the same order each time.
    /// What it holds at the most is one row index per triplet, or the
    /// pattern and the two triangles' sums (at L = 256 the lattice's
    /// 24 million triplets took 1.3 GB through a builder).
    ///
    /// # Panics
    /// If a later pass gives an entry the earlier ones did not (`emit` is not
    /// repeatable), or beyond [`MAX_INDEX`].
    pub fn from_repeatable_triplets(
        n: usize,
        emit: impl Fn(&mut dyn FnMut(usize, usize, f64)),
    ) -> SymMatrix {
        Self::from_repeatable_triplets_given(n, emit).0
    }

    /// [`SymMatrix::from_repeatable_triplets`] with, per stored entry, the
    /// triangles its triplets were given in (bit 0 upper i ≤ j, bit 1 lower).
    fn from_repeatable_triplets_given(
        n: usize,
        emit: impl Fn(&mut dyn FnMut(usize, usize, f64)),
    ) -> (SymMatrix, Vec<u8>) {
        // Entry (i, j) is stored at row r = min(i, j) of column c = max(i, j).
        let (mut next, mut col_ptr, _) = column_starts(n, &emit);
        // Pass 2: every entry's row, by column (duplicates included).
        let mut rows = vec![0usize; col_ptr[n]];
        for (c, slot) in next.iter_mut().enumerate() {
            rows[col_ptr[c]] = c;
            *slot = col_ptr[c] + 1;
        }
        emit(&mut |i, j, _| {
            if i < n && j < n {
                let c = i.max(j);
                rows[next[c]] = i.min(j);
                next[c] += 1;
            }
        });
        drop(next);
        // Each column's rows sorted and made distinct, compacted in place
        // (the write position never passes the read position).
        let (mut w, mut start) = (0, 0);
        for c in 0..n {
            let end = col_ptr[c + 1];
            rows[start..end].sort_unstable();
            col_ptr[c] = w;
            for p in start..end {
                if p == start || rows[p] != rows[p - 1] {
                    rows[w] = rows[p];
                    w += 1;
                }
            }
            start = end;
        }
        col_ptr[n] = w;
        rows.truncate(w);
        let row_idx: Vec<u32> = rows.into_iter().map(index).collect();
        // Pass 3: the sums of the upper (i ≤ j) and the lower triangle's
        // triplets of each entry, in the order given.
        let (mut up, mut lo) = (vec![0.0f64; w], vec![0.0f64; w]);
        let mut given = vec![0u8; w];
        emit(&mut |i, j, v| {
            if i < n && j < n {
                let (r, c) = (i.min(j), i.max(j));
                let (s, e) = (col_ptr[c], col_ptr[c + 1]);
                let p = s + row_idx[s..e]
                    .binary_search(&(r as u32))
                    .unwrap_or_else(|_| {
                        panic!("from_repeatable_triplets: ({i}, {j}) was not given before")
                    });
                add_to_triangle([&mut up, &mut lo], &mut given, p, i > j, v);
            }
        });
        index(n);
        let mut matrix = SymMatrix {
            n,
            col_ptr: col_ptr.into_iter().map(index).collect(),
            row_idx,
            values: up,
        };
        matrix.average_triangles(&lo);
        (matrix, given)
    }

    /// The mean of the two triangles' sums in every off-diagonal entry: the
    /// upper's are the values, `lo` the lower's.
    fn average_triangles(&mut self, lo: &[f64]) {
        for c in 0..self.n {
            let (s, e) = (self.col_ptr[c] as usize, self.col_ptr[c + 1] as usize);
            let entries = self.row_idx[s..e].iter().zip(&mut self.values[s..e]);
            for ((&r, v), &l) in entries.zip(&lo[s..e]) {
                if r as usize != c {
                    *v = 0.5 * *v + 0.5 * l;
                }
            }
        }
    }

    /// The pattern of the triplets `emit` gives (as
    /// [`SymMatrix::from_repeatable_triplets`]: sorted distinct rows per
    /// column, the diagonal always present; the values zero) and the stored
    /// entry of every triplet in the order given (`u32::MAX` for one out of
    /// range), so that a later pass sums each triplet straight into its
    /// entry. `emit` is called twice. It holds one row and one triplet
    /// index per triplet while it sorts, and then the slots, 12 bytes per
    /// triplet: for the crack path's meshes, not the lattice at L = 256.
    ///
    /// # Panics
    /// If a later pass gives an entry the earlier ones did not, beyond
    /// [`MAX_INDEX`], or with 2³² − 1 triplets or more.
    fn pattern_and_slots(
        n: usize,
        emit: &impl Fn(&mut dyn FnMut(usize, usize, f64)),
    ) -> (SymMatrix, Vec<u32>) {
        let (mut next, col_ptr, count) = column_starts(n, emit);
        assert!(
            count < u32::MAX as usize,
            "pattern_and_slots: {count} triplets, at most 2³² − 2"
        );
        // Pass 2: (row, triplet) of every entry, by column; the diagonal's
        // seed has no triplet (u32::MAX).
        let mut placed = vec![0u64; col_ptr[n]];
        for (c, slot) in next.iter_mut().enumerate() {
            placed[col_ptr[c]] = ((c as u64) << 32) | u64::from(u32::MAX);
            *slot = col_ptr[c] + 1;
        }
        let mut k = 0u64;
        emit(&mut |i, j, _| {
            if i < n && j < n {
                let c = i.max(j);
                placed[next[c]] = ((i.min(j) as u64) << 32) | k;
                next[c] += 1;
            }
            k += 1;
        });
        drop(next);
        // Each column sorted by row (then triplet) and made distinct.
        let mut slots = vec![u32::MAX; count];
        let mut row_idx: Vec<u32> = Vec::with_capacity(placed.len());
        let mut ptr = Vec::with_capacity(n + 1);
        ptr.push(0u32);
        for c in 0..n {
            let column = &mut placed[col_ptr[c]..col_ptr[c + 1]];
            column.sort_unstable();
            for &e in column.iter() {
                let row = (e >> 32) as usize;
                if row_idx.len() == ptr[c] as usize
                    || *row_idx.last().expect("non-empty") as usize != row
                {
                    row_idx.push(index(row));
                }
                let t = (e & u64::from(u32::MAX)) as u32;
                if t != u32::MAX {
                    slots[t as usize] = index(row_idx.len() - 1);
                }
            }
            ptr.push(index(row_idx.len()));
        }
        let nnz = row_idx.len();
        let matrix = SymMatrix {
            n,
            col_ptr: ptr,
            row_idx,
            values: vec![0.0; nnz],
        };
        (matrix, slots)
    }

    /// [`SymMatrix::from_repeatable_triplets_given`] through
    /// [`SymMatrix::pattern_and_slots`] (three calls of `emit`, no search
    /// per triplet): the same matrix and marks, bit for bit.
    fn from_repeatable_triplets_slotted(
        n: usize,
        emit: impl Fn(&mut dyn FnMut(usize, usize, f64)),
    ) -> (SymMatrix, Vec<u8>) {
        let (mut matrix, slots) = Self::pattern_and_slots(n, &emit);
        let w = matrix.values.len();
        // Pass 3: the sums of the upper (i ≤ j) and the lower triangle's
        // triplets of each entry, in the order given.
        let (mut up, mut lo) = (vec![0.0f64; w], vec![0.0f64; w]);
        let mut given = vec![0u8; w];
        let mut k = 0;
        emit(&mut |i, j, v| {
            let p = slots[k];
            k += 1;
            if p == u32::MAX {
                return;
            }
            add_to_triangle([&mut up, &mut lo], &mut given, p as usize, i > j, v);
        });
        assert_eq!(
            k,
            slots.len(),
            "from_repeatable_triplets: emit is not repeatable"
        );
        matrix.values = up;
        matrix.average_triangles(&lo);
        (matrix, given)
    }

    /// The first off-diagonal entry whose triplets were given in one
    /// triangle only (`given` per stored entry as
    /// [`SymMatrix::from_repeatable_triplets_given`] reports it), as the
    /// builder's asymmetry error.
    fn one_triangle_only(&self, given: &[u8]) -> Result<(), FactorError> {
        for c in 0..self.n {
            let (s, e) = (self.col_ptr[c] as usize, self.col_ptr[c + 1] as usize);
            for (&r, &g) in self.row_idx[s..e].iter().zip(&given[s..e]) {
                let r = r as usize;
                if r != c && g != 3 {
                    return Err(FactorError::Pattern(format!(
                        "asymmetric input at ({r}, {c}): one triangle given only \
                         (add both (i, j) and (j, i))"
                    )));
                }
            }
        }
        Ok(())
    }
}

/// A matrix assembled again and again from a fixed stream of triplets: a
/// constant part summed once, then the varying triplets added at every
/// [`RepeatedAssembly::assemble`] into precomputed slots, in the order
/// given. Bit for bit the matrix [`TripletBuilder::build`] makes of the
/// constant triplets followed by the varying ones (each entry's two
/// triangles summed in the order given, then averaged), without storing or
/// sorting the triplets at each assembly; the pattern, the same at every
/// assembly, is the builder's (the diagonal always present).
#[derive(Debug, Clone)]
pub struct RepeatedAssembly {
    /// The pattern, with the values of the last assembly.
    matrix: SymMatrix,
    /// The constant triplets' sums of the upper and the lower triangle per stored entry.
    base: [Vec<f64>; 2],
    /// Per varying triplet, in order: its stored entry and triangle (1: lower).
    slots: Vec<(u32, u8)>,
    /// Scratch: the two triangles' sums of an assembly.
    sums: [Vec<f64>; 2],
}

impl RepeatedAssembly {
    /// The assembly of the `constant` triplets and the pattern of the
    /// `varying` ones (their values ignored here), both in the full-matrix
    /// convention of [`TripletBuilder::add`]; each stream is called more
    /// than once and must give the same triplets each time. Out-of-range or
    /// non-finite constant triplets, or a triangle given only once, are an
    /// error (as for [`TripletBuilder::try_build`]).
    pub fn new(
        n: usize,
        constant: impl Fn(&mut dyn FnMut(usize, usize, f64)),
        varying: impl Fn(&mut dyn FnMut(usize, usize, f64)),
    ) -> Result<Self, FactorError> {
        let mut bad: Option<FactorError> = None;
        let mut check = |i: usize, j: usize, v: f64| {
            if bad.is_none() {
                if i >= n || j >= n {
                    bad = Some(FactorError::Pattern(format!(
                        "triplet ({i}, {j}) out of range for n = {n}"
                    )));
                } else if !v.is_finite() {
                    bad = Some(FactorError::NonFinite(format!("triplet ({i}, {j}) is {v}")));
                }
            }
        };
        constant(&mut check);
        varying(&mut |i, j, _| check(i, j, 0.0));
        if let Some(e) = bad {
            return Err(e);
        }
        let (matrix, slot_of) = SymMatrix::pattern_and_slots(n, &|add| {
            constant(&mut *add);
            varying(&mut |i, j, _| add(i, j, 0.0));
        });
        let nnz = matrix.values.len();
        let mut base = [vec![0.0; nnz], vec![0.0; nnz]];
        // Entries given in one triangle only (the builder's asymmetry check).
        let mut given = vec![0u8; nnz];
        let mut k = 0;
        constant(&mut |i, j, v| {
            let (p, t) = (slot_of[k] as usize, usize::from(i > j));
            k += 1;
            base[t][p] += v;
            given[p] |= 1 << t;
        });
        let mut slots = Vec::with_capacity(slot_of.len() - k);
        varying(&mut |i, j, _| {
            let (p, t) = (slot_of[k], u8::from(i > j));
            k += 1;
            given[p as usize] |= 1 << t;
            slots.push((p, t));
        });
        matrix.one_triangle_only(&given)?;
        Ok(RepeatedAssembly {
            matrix,
            base,
            slots,
            sums: [Vec::new(), Vec::new()],
        })
    }

    /// The matrix of the last [`RepeatedAssembly::assemble`] (zero values before the first).
    pub fn matrix(&self) -> &SymMatrix {
        &self.matrix
    }

    /// Number of varying triplets.
    pub fn varying_len(&self) -> usize {
        self.slots.len()
    }

    /// The matrix with the varying triplets' `values` (in the order of the
    /// stream given to [`RepeatedAssembly::new`], one per triplet); a
    /// non-finite value or a wrong count is an error.
    pub fn assemble(&mut self, values: &[f64]) -> Result<&SymMatrix, FactorError> {
        if values.len() != self.slots.len() {
            return Err(FactorError::Pattern(format!(
                "{} varying values for {} triplets",
                values.len(),
                self.slots.len()
            )));
        }
        if let Some(k) = values.iter().position(|v| !v.is_finite()) {
            return Err(FactorError::NonFinite(format!(
                "varying triplet {k} is {}",
                values[k]
            )));
        }
        for (sum, base) in self.sums.iter_mut().zip(&self.base) {
            sum.clear();
            sum.extend_from_slice(base);
        }
        for (&(p, t), &v) in self.slots.iter().zip(values) {
            self.sums[t as usize][p as usize] += v;
        }
        let m = &mut self.matrix;
        let [up, lo] = &self.sums;
        for c in 0..m.n {
            for p in m.col_ptr[c] as usize..m.col_ptr[c + 1] as usize {
                m.values[p] = if m.row_idx[p] as usize == c {
                    up[p]
                } else {
                    0.5 * up[p] + 0.5 * lo[p]
                };
            }
        }
        Ok(&self.matrix)
    }
}

/// What one pass over a matrix's entries gives a factorization: the pivot
/// scale of every row and the norm the backward errors are measured with.
pub(super) struct RowScan {
    /// max_j |A_kj| for every row k.
    pub(super) abs_max: Vec<f64>,
    /// ‖A‖∞.
    pub(super) norm_inf: f64,
}

/// The row indices of a [`SymMatrix`] with n ≤ 2¹⁶ as 16-bit copies: the
/// residual mat-vec of every low-rank solve then reads 10 bytes per entry
/// instead of 12 (a larger matrix is read through its own 32-bit rows).
#[derive(Debug, Clone)]
pub(super) struct NarrowPattern {
    rows16: Option<Vec<u16>>,
}

impl NarrowPattern {
    /// Heap bytes of this pattern.
    pub(super) fn bytes(&self) -> usize {
        self.rows16.as_ref().map_or(0, super::memory::vec_bytes)
    }
}

impl SymMatrix {
    /// Heap bytes of this matrix (pattern and values).
    pub(super) fn bytes(&self) -> usize {
        use super::memory::vec_bytes;
        vec_bytes(&self.col_ptr) + vec_bytes(&self.row_idx) + vec_bytes(&self.values)
    }
}

/// A row index stored narrow.
trait NarrowIndex: Copy {
    /// The index as `usize`.
    fn at(self) -> usize;
}

impl NarrowIndex for u16 {
    #[inline(always)]
    fn at(self) -> usize {
        usize::from(self)
    }
}

impl NarrowIndex for u32 {
    #[inline(always)]
    fn at(self) -> usize {
        self as usize
    }
}

impl NarrowPattern {
    /// The 16-bit rows of `a` when n ≤ 2¹⁶, else none.
    pub(super) fn new(a: &SymMatrix) -> Self {
        let rows16 = u16::try_from(a.n.saturating_sub(1))
            .is_ok()
            .then(|| a.row_idx.iter().map(|&i| i as u16).collect());
        Self { rows16 }
    }

    /// y = A x with the full symmetric matrix `a` (whose pattern this is;
    /// each column's diagonal is its last stored entry).  Column j adds
    /// A_ij x_j to every y_i above the diagonal and takes Σ_i A_ij x_i into
    /// y_j; that sum runs in four independent partial sums, since a single
    /// chain of dependent additions would bound the loop by their latency.
    pub(super) fn mul_vec(&self, a: &SymMatrix, x: &[f64], y: &mut [f64]) {
        match &self.rows16 {
            Some(r) => mul_vec_with(&a.col_ptr, r, &a.values, x, y),
            None => mul_vec_with(&a.col_ptr, &a.row_idx, &a.values, x, y),
        }
    }
}

/// [`NarrowPattern::mul_vec`] for one width of the row indices.
fn mul_vec_with<I: NarrowIndex>(
    col_ptr: &[u32],
    row_idx: &[I],
    values: &[f64],
    x: &[f64],
    y: &mut [f64],
) {
    y.fill(0.0);
    for (j, w) in col_ptr.windows(2).enumerate() {
        let (start, diag) = (w[0] as usize, w[1] as usize - 1);
        let xj = x[j];
        let (idx, val) = (&row_idx[start..diag], &values[start..diag]);
        let mut acc = [0.0f64; 4];
        let (idx4, val4) = (idx.chunks_exact(4), val.chunks_exact(4));
        let mut tail = values[diag] * xj;
        for (&i, &v) in idx4.remainder().iter().zip(val4.remainder()) {
            let i = i.at();
            y[i] += v * xj;
            tail += v * x[i];
        }
        for (i4, v4) in idx4.zip(val4) {
            for l in 0..4 {
                let i = i4[l].at();
                y[i] += v4[l] * xj;
                acc[l] += v4[l] * x[i];
            }
        }
        y[j] += (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail;
    }
}

/// Accumulates triplets of a symmetric matrix and builds a [`SymMatrix`].
///
/// Convention: the caller gives entries of the FULL symmetric matrix.  For
/// i ≠ j both (i, j, v) and (j, i, v) must be added ([`TripletBuilder::add_sym`]
/// does both at once); duplicates are summed.  [`TripletBuilder::build`] stores
/// the average of the two triangles, (Σupper + Σlower)/2, which is exact for
/// symmetric input; [`TripletBuilder::try_build`] additionally rejects
/// asymmetric input (e.g. a triangle given only once), out-of-range indices
/// and non-finite values.
#[derive(Debug, Clone)]
pub struct TripletBuilder {
    n: usize,
    entries: Vec<(usize, usize, f64)>,
    out_of_range: Option<(usize, usize)>,
}

impl TripletBuilder {
    /// Empty builder for an n×n matrix.
    pub fn new(n: usize) -> Self {
        Self {
            n,
            entries: Vec::new(),
            out_of_range: None,
        }
    }

    /// Empty builder with room for `cap` triplets.
    pub fn with_capacity(n: usize, cap: usize) -> Self {
        Self {
            n,
            entries: Vec::with_capacity(cap),
            out_of_range: None,
        }
    }

    /// Dimension of the matrix being built.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Add v to entry (i, j) of the full matrix (duplicates summed; for i ≠ j also add (j, i, v)). Out-of-range indices are recorded, not stored.
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        if i >= self.n || j >= self.n {
            if self.out_of_range.is_none() {
                self.out_of_range = Some((i, j));
            }
            return;
        }
        self.entries.push((i, j, v));
    }

    /// Add v to both (i, j) and (j, i) (once if i == j).
    pub fn add_sym(&mut self, i: usize, j: usize, v: f64) {
        self.add(i, j, v);
        if i != j {
            self.add(j, i, v);
        }
    }

    /// Build the matrix (averaging the two triangles, dropping out-of-range entries); fails only by a panic beyond [`MAX_INDEX`].
    pub fn build(self) -> SymMatrix {
        self.assemble().0
    }

    /// Build the matrix, or report out-of-range indices, non-finite values or asymmetric input.
    pub fn try_build(self) -> Result<SymMatrix, FactorError> {
        let (m, err) = self.assemble();
        match err {
            Some(e) => Err(e),
            None => Ok(m),
        }
    }

    /// [`TripletBuilder::try_build`] for many triplets: the same matrix,
    /// bit for bit, placed by column counts instead of a sort of the
    /// triplets ([`SymMatrix::from_repeatable_triplets`]); out-of-range and non-finite
    /// triplets are errors as there, but the two triangles are checked for
    /// presence only, not for equal sums.
    pub fn try_build_counted(self) -> Result<SymMatrix, FactorError> {
        if let Some((i, j)) = self.out_of_range {
            return Err(FactorError::Pattern(format!(
                "triplet ({i}, {j}) out of range for n = {}",
                self.n
            )));
        }
        if let Some(&(i, j, v)) = self.entries.iter().find(|t| !t.2.is_finite()) {
            return Err(FactorError::NonFinite(format!("triplet ({i}, {j}) is {v}")));
        }
        let e = self.entries;
        // The pass that sums the values also marks the triangles given (the
        // sums and their average are RepeatedAssembly's with no varying
        // triplets, bit for bit).
        let (matrix, given) = SymMatrix::from_repeatable_triplets_slotted(self.n, |add| {
            e.iter().for_each(|&(i, j, v)| add(i, j, v))
        });
        matrix.one_triangle_only(&given)?;
        Ok(matrix)
    }

    fn assemble(self) -> (SymMatrix, Option<FactorError>) {
        let n = self.n;
        let mut err = self.out_of_range.map(|(i, j)| {
            FactorError::Pattern(format!("triplet ({i}, {j}) out of range for n = {n}"))
        });
        // key: (column = max, row = min); stable sort keeps insertion order of duplicates.
        let mut e: Vec<(usize, usize, bool, f64)> = self
            .entries
            .into_iter()
            .map(|(i, j, v)| {
                let lower = i > j;
                let (r, c) = if lower { (j, i) } else { (i, j) };
                (c, r, lower, v)
            })
            .collect();
        e.sort_by_key(|&(c, r, _, _)| (c, r));

        index(n);
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::with_capacity(e.len() / 2 + n);
        let mut values = Vec::with_capacity(e.len() / 2 + n);
        col_ptr.push(0);
        let mut k = 0;
        for c in 0..n {
            let mut has_diag = false;
            while k < e.len() && e[k].0 == c {
                let r = e[k].1;
                let (mut up, mut lo, mut aup, mut alo) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
                let (mut n_up, mut n_lo) = (0usize, 0usize);
                while k < e.len() && e[k].0 == c && e[k].1 == r {
                    let (_, _, lower, v) = e[k];
                    if !v.is_finite() && err.is_none() {
                        err = Some(FactorError::NonFinite(format!("triplet ({r}, {c}) is {v}")));
                    }
                    if lower {
                        lo += v;
                        alo += v.abs();
                        n_lo += 1;
                    } else {
                        up += v;
                        aup += v.abs();
                        n_up += 1;
                    }
                    k += 1;
                }
                let v = if r == c {
                    has_diag = true;
                    up
                } else {
                    let asym =
                        (up - lo).abs() > SYMMETRY_RTOL * (aup + alo) || (n_up == 0) != (n_lo == 0);
                    if asym && err.is_none() {
                        err = Some(FactorError::Pattern(format!(
                            "asymmetric input at ({r}, {c}): upper sum {up:e}, lower sum {lo:e} \
                             (add both (i, j) and (j, i), or use add_sym)"
                        )));
                    }
                    0.5 * up + 0.5 * lo
                };
                row_idx.push(index(r));
                values.push(v);
            }
            if !has_diag {
                row_idx.push(index(c));
                values.push(0.0);
            }
            col_ptr.push(index(row_idx.len()));
        }
        (
            SymMatrix {
                n,
                col_ptr,
                row_idx,
                values,
            },
            err,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::sparse::testing::*;
    use crate::numerics::sparse::vector::same_bits;
    use rand::SeedableRng;
    use rand_pcg::Pcg64;

    #[test]
    fn mul_vec_with_narrow_patterns() {
        let signs: Vec<i8> = (0..300).map(|i| if i % 5 == 0 { -1 } else { 1 }).collect();
        let a = random_sym(300, 6, &signs, 7);
        let mut rng = Pcg64::seed_from_u64(8);
        let x = random_vec(&mut rng, 300);
        let (mut y, mut y16, mut y32) = (vec![0.0; 300], vec![1.0; 300], vec![2.0; 300]);
        a.mul_vec(&x, &mut y);
        let p16 = NarrowPattern::new(&a);
        assert!(p16.rows16.is_some());
        p16.mul_vec(&a, &x, &mut y16);
        assert!(rel_diff(&y16, &y) <= 1e-14, "{:e}", rel_diff(&y16, &y));
        // The 32-bit rows give the same sums, bit for bit.
        let p32 = NarrowPattern { rows16: None };
        p32.mul_vec(&a, &x, &mut y32);
        assert!(same_bits(&y16, &y32));
        // The width at the boundary: rows up to 2¹⁶ − 1 fit 16 bits, 2¹⁶ does not.
        for (n, narrow) in [(1usize << 16, true), ((1 << 16) + 1, false)] {
            let mut t = TripletBuilder::new(n);
            for i in 0..n {
                t.add(i, i, 1.0 + i as f64);
            }
            t.add_sym(0, n - 1, 0.5);
            let a = t.build();
            let p = NarrowPattern::new(&a);
            assert_eq!(p.rows16.is_some(), narrow, "n = {n}");
            let x: Vec<f64> = (0..n).map(|i| (i % 7) as f64 - 3.0).collect();
            let (mut y, mut yp) = (vec![0.0; n], vec![0.0; n]);
            a.mul_vec(&x, &mut y);
            p.mul_vec(&a, &x, &mut yp);
            assert!(
                rel_diff(&yp, &y) <= 1e-14,
                "n = {n}: {:e}",
                rel_diff(&yp, &y)
            );
        }
    }

    /// The repeated assembly gives the builder's matrix of the constant
    /// triplets followed by the varying ones bit for bit, at every assembly
    /// (duplicates in both triangles and across the two streams, missing
    /// diagonals), and rejects a one-sided entry and non-finite values.
    #[test]
    fn repeated_assembly_gives_the_builders_matrix_bit_for_bit() {
        use rand::RngExt;
        let n = 40;
        let mut rng = Pcg64::seed_from_u64(12);
        let mut sym = |count: usize| -> Vec<(usize, usize, f64)> {
            let mut t = Vec::new();
            for _ in 0..count {
                let v: f64 = rng.random_range(-1.0..1.0) * 10f64.powi(rng.random_range(-6..6));
                let (i, j) = (rng.random_range(0..n), rng.random_range(0..n - 5));
                t.push((i, j, v));
                if i != j {
                    t.push((j, i, v));
                }
            }
            t
        };
        let constant = sym(1500);
        let varying = sym(300);
        let mut a = RepeatedAssembly::new(
            n,
            |add| constant.iter().for_each(|&(i, j, v)| add(i, j, v)),
            |add| varying.iter().for_each(|&(i, j, v)| add(i, j, v)),
        )
        .expect("symmetric, finite input");
        assert_eq!(a.varying_len(), varying.len());
        for round in 0..3 {
            let values: Vec<f64> = varying
                .iter()
                .map(|t| t.2 * (1.0 + round as f64 / 3.0))
                .collect();
            let mut b = TripletBuilder::new(n);
            constant.iter().for_each(|&(i, j, v)| b.add(i, j, v));
            varying
                .iter()
                .zip(&values)
                .for_each(|(&(i, j, _), &v)| b.add(i, j, v));
            let want = b.try_build().expect("symmetric");
            let got = a.assemble(&values).expect("finite");
            assert_eq!(
                (got.col_ptr(), got.row_idx()),
                (want.col_ptr(), want.row_idx())
            );
            assert!(same_bits(got.values(), want.values()), "round {round}");
        }
        let mut nan = vec![1.0; varying.len()];
        nan[3] = f64::NAN;
        assert!(matches!(a.assemble(&nan), Err(FactorError::NonFinite(_))));
        assert!(matches!(a.assemble(&[1.0]), Err(FactorError::Pattern(_))));
        let one_sided = RepeatedAssembly::new(n, |add| add(0, 1, 1.0), |_| {});
        assert!(matches!(one_sided, Err(FactorError::Pattern(_))));
        // The builder's counted build: the same matrix as its sorted one.
        let mut b = TripletBuilder::new(n);
        constant.iter().for_each(|&(i, j, v)| b.add(i, j, v));
        let (want, got) = (b.clone().try_build(), b.try_build_counted());
        let (want, got) = (want.expect("symmetric"), got.expect("symmetric"));
        assert_eq!(
            (got.col_ptr(), got.row_idx()),
            (want.col_ptr(), want.row_idx())
        );
        assert!(same_bits(got.values(), want.values()));
        let mut b = TripletBuilder::new(n);
        b.add(n, 0, 1.0);
        assert!(matches!(
            b.try_build_counted(),
            Err(FactorError::Pattern(_))
        ));
        let mut b = TripletBuilder::new(n);
        b.add_sym(0, 1, 1.0);
        b.add(2, 2, f64::INFINITY);
        assert!(matches!(
            b.try_build_counted(),
            Err(FactorError::NonFinite(_))
        ));
        let mut b = TripletBuilder::new(n);
        b.add(0, 1, 1.0);
        let one_sided = b.try_build_counted();
        assert!(
            matches!(&one_sided, Err(FactorError::Pattern(m)) if m.contains("one triangle given only")),
            "{one_sided:?}"
        );
    }

    /// The three-pass assembly gives the builder's matrix bit for bit:
    /// duplicates in both triangles, one-sided entries, missing diagonals
    /// and out-of-range triplets.
    #[test]
    fn repeatable_triplets_give_the_builders_matrix_bit_for_bit() {
        use rand::RngExt;
        let n = 60;
        let mut rng = Pcg64::seed_from_u64(11);
        let triplets: Vec<(usize, usize, f64)> = (0..4000)
            .map(|_| {
                let v: f64 = rng.random_range(-1.0..1.0) * 10f64.powi(rng.random_range(-6..6));
                (rng.random_range(0..n + 2), rng.random_range(0..n), v)
            })
            .collect();
        let mut t = TripletBuilder::new(n);
        for &(i, j, v) in &triplets {
            t.add(i, j, v);
        }
        let want = t.build();
        let got = SymMatrix::from_repeatable_triplets(n, |add| {
            for &(i, j, v) in &triplets {
                add(i, j, v);
            }
        });
        assert_eq!((&got.col_ptr, &got.row_idx), (&want.col_ptr, &want.row_idx));
        assert!(same_bits(&got.values, &want.values));
        assert!(got.row_idx.len() < triplets.len(), "duplicates were merged");
    }

    #[test]
    fn builder_conventions() {
        // Full symmetric input, duplicates summed, missing diagonal stored as explicit zero.
        let mut t = TripletBuilder::new(3);
        t.add(0, 0, 2.0);
        t.add(0, 0, 1.0);
        t.add(0, 2, -1.5);
        t.add(2, 0, -1.5);
        t.add_sym(1, 2, 0.25);
        let a = t.try_build().unwrap();
        assert_eq!(a.get(0, 0), 3.0);
        assert_eq!(a.get(0, 2), -1.5);
        assert_eq!(a.get(2, 0), -1.5);
        assert_eq!(a.get(1, 2), 0.25);
        assert!(a.index_of(1, 1).is_some(), "diagonal always in the pattern");
        assert_eq!(a.get(1, 1), 0.0);
        assert_eq!(a.index_of(0, 1), None);
        assert_eq!(a.index_of(0, 7), None);
        assert_eq!(a.nnz(), 5); // (0,0) (1,1) (0,2) (1,2) (2,2)
        let x = [1.0, 2.0, 3.0];
        let mut y = [0.0; 3];
        a.mul_vec(&x, &mut y);
        // exact small integers / binary fractions: exact equality is fine.
        assert_eq!(y, [3.0 - 4.5, 0.75, -1.5 + 0.5]);

        // Only one triangle given: try_build rejects it, build averages (documented).
        let mut t = TripletBuilder::new(2);
        t.add(0, 0, 1.0);
        t.add(1, 1, 1.0);
        t.add(0, 1, 4.0);
        assert!(matches!(
            t.clone().try_build(),
            Err(FactorError::Pattern(_))
        ));
        assert_eq!(t.build().get(0, 1), 2.0);

        // Out of range and non-finite inputs.
        let mut t = TripletBuilder::new(2);
        t.add(0, 5, 1.0);
        assert!(matches!(
            t.clone().try_build(),
            Err(FactorError::Pattern(_))
        ));
        assert_eq!(t.build().nnz(), 2);
        let mut t = TripletBuilder::new(2);
        t.add(1, 1, f64::NAN);
        assert!(matches!(t.try_build(), Err(FactorError::NonFinite(_))));

        // values_mut / index_of / same_pattern.
        let mut b = a.clone();
        let p = b.index_of(2, 1).unwrap();
        b.values_mut()[p] = 9.0;
        assert_eq!(b.get(1, 2), 9.0);
        assert!(a.same_pattern(&b));
        assert_ne!(a, b);
    }
}
