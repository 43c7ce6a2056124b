//! This module's own kernels on faer's supernodal storage (faer's sparse
//! LDLᵀ exposes only the full solve): the supernodal view of L, the sparse
//! forward solves W = L⁻¹ Pᵀ B by elimination-tree reach (stored by
//! supernode), the rows of G = Wᵀ D⁻¹ W, the dense forward and backward
//! halves of a solve, and the norms of L the certificate needs.
//!
//! A simplicial factor is seen as supernodes of one column, so both of
//! faer's kernels run through the same code.  The derivation is in
//! docs/sparse-design.md, "Sparse forward solves".

use faer::linalg::matmul::matmul;
use faer::linalg::triangular_solve::{
    solve_unit_lower_triangular_in_place, solve_unit_upper_triangular_in_place,
};
use faer::reborrow::ReborrowMut;
use faer::sparse::linalg::cholesky::{SymbolicCholesky, SymbolicCholeskyRaw};
use faer::{Accum, MatMut, MatRef, Par};

use super::ldlt::LdltFactor;
use super::vector::{abs_sum4, dot4, dot4s};

/// No parent (a root of the supernodal elimination tree).
const NONE: usize = usize::MAX;

/// Supernodal view of the structure of L (a simplicial factor is seen as
/// supernodes of one column): supernode s holds pivot columns
/// `begin[s]..begin[s+1]`; its values are a column-major
/// (ncols + |pattern|) × ncols block whose top ncols×ncols part is the unit
/// lower triangle of L with D on its diagonal, the bottom part the rows
/// `pattern(s)` (pivot order, all in ancestors of s).
#[derive(Debug, Clone)]
pub(super) struct Blocks {
    begin: Vec<usize>,
    /// Parent supernode in the elimination tree ([`NONE`] for a root).
    parent: Vec<usize>,
    /// Supernode of each pivot column.
    of_col: Vec<usize>,
    pat_ptr: Vec<usize>,
    /// Row indices of the patterns, 32-bit (half the bytes the solves' gathers read).
    pat: Vec<u32>,
    /// Start of each supernode's block in the factor values.
    val_off: Vec<usize>,
}

impl Blocks {
    /// The view of `symbolic`'s structure (of a simplicial factor: one column per block).
    pub(super) fn new(symbolic: &SymbolicCholesky<u32>) -> Self {
        let (begin, pat_ptr, pat, val_off) = match symbolic.raw() {
            SymbolicCholeskyRaw::Simplicial(s) => {
                // Column k: values[cp[k]] = d_k, then L below the diagonal at row_idx[cp[k]+1..].
                let cp: Vec<usize> = s.col_ptr().iter().map(|&p| p as usize).collect();
                let ri = s.row_idx();
                let n = s.ncols();
                let mut pat_ptr = Vec::with_capacity(n + 1);
                let mut pat = Vec::with_capacity(cp[n].saturating_sub(n));
                pat_ptr.push(0);
                for k in 0..n {
                    pat.extend_from_slice(&ri[cp[k] + 1..cp[k + 1]]);
                    pat_ptr.push(pat.len());
                }
                ((0..=n).collect(), pat_ptr, pat, cp[..n].to_vec())
            }
            SymbolicCholeskyRaw::Supernodal(s) => {
                let ns = s.n_supernodes();
                let mut begin: Vec<usize> =
                    s.supernode_begin().iter().map(|&b| b as usize).collect();
                begin.push(s.ncols());
                let mut pat_ptr = Vec::with_capacity(ns + 1);
                let mut pat = Vec::new();
                pat_ptr.push(0);
                for si in 0..ns {
                    pat.extend_from_slice(s.supernode(si).pattern());
                    pat_ptr.push(pat.len());
                }
                pat.shrink_to_fit();
                let val_off = s.col_ptr_for_val()[..ns].iter().map(|&p| p as usize);
                (begin, pat_ptr, pat, val_off.collect())
            }
        };
        let ns = begin.len() - 1;
        let mut of_col = vec![0; *begin.last().unwrap_or(&0)];
        for s in 0..ns {
            of_col[begin[s]..begin[s + 1]].fill(s);
        }
        let parent = (0..ns)
            .map(|s| {
                pat[pat_ptr[s]..pat_ptr[s + 1]]
                    .iter()
                    .min()
                    .map_or(NONE, |&r| of_col[r as usize])
            })
            .collect();
        Self {
            begin,
            parent,
            of_col,
            pat_ptr,
            pat,
            val_off,
        }
    }

    /// Heap bytes of this view.
    pub(super) fn bytes(&self) -> usize {
        use super::memory::vec_bytes;
        vec_bytes(&self.begin)
            + vec_bytes(&self.parent)
            + vec_bytes(&self.of_col)
            + vec_bytes(&self.pat_ptr)
            + vec_bytes(&self.pat)
            + vec_bytes(&self.val_off)
    }

    pub(super) fn len(&self) -> usize {
        self.begin.len() - 1
    }

    pub(super) fn ncols(&self, s: usize) -> usize {
        self.begin[s + 1] - self.begin[s]
    }

    fn pattern(&self, s: usize) -> &[u32] {
        &self.pat[self.pat_ptr[s]..self.pat_ptr[s + 1]]
    }

    /// Column-major values of supernode s ((ncols + |pattern|) × ncols).
    fn values<'a>(&self, s: usize, values: &'a [f64]) -> &'a [f64] {
        let nc = self.ncols(s);
        let len = nc * (nc + self.pattern(s).len());
        &values[self.val_off[s]..self.val_off[s] + len]
    }

    /// Supernode s as (first column, ncols, pattern, column-major values).
    fn supernode<'a>(
        &'a self,
        s: usize,
        values: &'a [f64],
    ) -> (usize, usize, &'a [u32], &'a [f64]) {
        (
            self.begin[s],
            self.ncols(s),
            self.pattern(s),
            self.values(s, values),
        )
    }

    /// Nonzeros of each row of L (pivot order, diagonal included).
    pub(super) fn row_counts(&self, n: usize) -> Vec<usize> {
        let mut rc = vec![1; n];
        for s in 0..self.len() {
            let (b0, nc) = (self.begin[s], self.ncols(s));
            for (q, c) in rc[b0..b0 + nc].iter_mut().enumerate() {
                *c += q;
            }
            for &i in self.pattern(s) {
                rc[i as usize] += nc;
            }
        }
        rc
    }

    /// Flops of the forward block operation of supernode s for one column (nc² + 2·nc·|pattern|).
    pub(super) fn forward_flops(&self, s: usize) -> f64 {
        let nc = self.ncols(s) as f64;
        nc * nc + 2.0 * nc * self.pattern(s).len() as f64
    }
}

/// Below this many flops a supernode block operation runs as plain loops
/// instead of a faer dense kernel call (whose fixed overhead dominates there).
///
/// A threshold tuned on the development machine (2026-12-14, commit
/// 1998983) by timing the partial solves.  To refit, run
/// `cargo test --release --lib numerics::sparse::supernodal::tests::partial_solve_timing
/// -- --ignored --nocapture` with other values: it times `forward_in_place`,
/// `backward_in_place`, `forward_sparse`, `gram_rows` and `solve_from_forward`
/// on a 36k-unknown lattice and counts the supernodes above the threshold.
/// The two paths round differently, so a new value changes event logs
/// (`benches/log-digests.txt` must be regenerated).
const SMALL_BLOCK_FLOPS: usize = 4096;

/// W = L⁻¹ Pᵀ B stored by supernodes: for supernode s, the columns j whose
/// elimination-tree path holds s (ascending) and their rows of s as a dense
/// column-major ncols(s) × |cols| block.  A truss column reaches only the
/// supernodes on the paths from its 4 rows to the root, so W holds about a
/// thousand values per column where a dense column holds n; and the blocks make
/// G = Wᵀ D⁻¹ W a sum of small dense products, one per supernode.
#[derive(Debug, Clone, Default)]
pub(super) struct WStore {
    pub(super) cols: Vec<Vec<usize>>,
    pub(super) val: Vec<Vec<f64>>,
    /// Supernodes holding at least one column, ascending.
    pub(super) touched: Vec<usize>,
    /// Number of columns held.
    pub(super) ncols: usize,
    /// Number of values held.
    pub(super) nnz: usize,
    /// ‖w_j‖∞ of each column held (for the certificate's bound).
    pub(super) col_max: Vec<f64>,
}

impl WStore {
    pub(super) fn clear(&mut self) {
        for &s in &self.touched {
            self.cols[s].clear();
            self.val[s].clear();
        }
        self.touched.clear();
        self.ncols = 0;
        self.nnz = 0;
        self.col_max.clear();
    }
}

impl LdltFactor {
    /// Supernodes reached by the columns of L⁻¹ Pᵀ b_j for each sparse b_j (the
    /// closure of their rows under the elimination-tree parent), as (supernode,
    /// column) pairs sorted by supernode then column.
    pub(super) fn reach(&self, cols: &[&[usize]]) -> Vec<(usize, usize)> {
        let bl = &self.blocks;
        let mut mark = vec![NONE; bl.len()];
        let mut pairs = Vec::new();
        for (j, idx) in cols.iter().enumerate() {
            for &i in *idx {
                let mut s = bl.of_col[self.inv[i]];
                while s != NONE && mark[s] != j {
                    mark[s] = j;
                    pairs.push((s, j));
                    s = bl.parent[s];
                }
            }
        }
        // Counting sort by supernode (stable: j ascends within each s), so the
        // result is the lexicographic order in O(pairs + supernodes).
        let mut start = vec![0usize; bl.len() + 1];
        for &(s, _) in &pairs {
            start[s + 1] += 1;
        }
        for s in 0..bl.len() {
            start[s + 1] += start[s];
        }
        let mut sorted = vec![(0, 0); pairs.len()];
        for &(s, j) in &pairs {
            sorted[start[s]] = (s, j);
            start[s] += 1;
        }
        sorted
    }

    /// Append the columns L⁻¹ Pᵀ b_j of sparse b_j = (`idx`, `val`) to `w`: only
    /// the supernodes on the elimination-tree paths of each column are visited,
    /// and a supernode shared by several columns is processed once for all of
    /// them as a dense block (triangular solve, then the product with its
    /// off-diagonal rows scattered to its ancestors).
    ///
    /// The columns are computed in place in W's own storage: the slots of
    /// every (supernode, column) pair of the reach are appended to `w` (zero)
    /// before any arithmetic, the right-hand sides and the updates are
    /// scattered into them, and a supernode's slot is final when it is
    /// reached (its descendants come first: a parent's index is larger than
    /// its children's).  So the work space is W's new entries themselves, not
    /// an n-vector per column, and the arithmetic is the same operation for
    /// operation as with a dense work vector (a slot starts at 0.0 and takes
    /// the same sums in the same order).
    pub(super) fn forward_sparse(&self, cols: &[(&[usize], &[f64])], w: &mut WStore) {
        let k = cols.len();
        let bl = &self.blocks;
        if w.cols.len() != bl.len() {
            w.clear();
            w.cols = vec![Vec::new(); bl.len()];
            w.val = vec![Vec::new(); bl.len()];
        }
        let idx: Vec<&[usize]> = cols.iter().map(|c| c.0).collect();
        let pairs = self.reach(&idx);
        let base = w.ncols;
        // For each reached supernode: its first pair and the offset in
        // w.val[s] where this call's columns begin.
        let mut first = vec![NONE; bl.len()];
        let mut end = vec![0usize; bl.len()];
        let mut new_at = vec![0usize; bl.len()];
        let mut g = 0;
        while g < pairs.len() {
            let s = pairs[g].0;
            first[s] = g;
            new_at[s] = w.val[s].len();
            if w.cols[s].is_empty() {
                w.touched.push(s);
            }
            let g0 = g;
            while g < pairs.len() && pairs[g].0 == s {
                w.cols[s].push(base + pairs[g].1);
                g += 1;
            }
            end[s] = g;
            let len = w.val[s].len() + bl.ncols(s) * (g - g0);
            w.val[s].resize(len, 0.0);
        }
        // Offset in w.val[s] of row `begin[s]` of column j's slot (j reaches s).
        let slot = |s: usize, j: usize| -> usize {
            let c = pairs[first[s]..end[s]]
                .binary_search_by(|&(_, jj)| jj.cmp(&j))
                .expect("a column's path holds every supernode it updates");
            new_at[s] + c * bl.ncols(s)
        };
        for (j, (ix, val)) in cols.iter().enumerate() {
            for (&i, &v) in ix.iter().zip(*val) {
                let r = self.inv[i];
                let s = bl.of_col[r];
                let at = slot(s, j) + r - bl.begin[s];
                w.val[s][at] += v;
            }
        }
        let mut js: Vec<usize> = Vec::with_capacity(k);
        let mut tmp: Vec<f64> = Vec::new();
        // Runs of a pattern's rows by supernode: (first row in the pattern, end, supernode).
        let mut runs: Vec<(usize, usize, usize)> = Vec::new();
        // at[c · runs + r]: offset in the ancestor's storage of its first row for column js[c] and run r.
        let mut at: Vec<usize> = Vec::new();
        let mut g = 0;
        while g < pairs.len() {
            let s = pairs[g].0;
            js.clear();
            while g < pairs.len() && pairs[g].0 == s {
                js.push(pairs[g].1);
                g += 1;
            }
            let (_, nc, pat, vals) = bl.supernode(s, &self.values);
            let plen = pat.len();
            let ks = js.len();
            runs.clear();
            let mut q = 0;
            while q < plen {
                let t = bl.of_col[pat[q] as usize];
                let q0 = q;
                while q < plen && bl.of_col[pat[q] as usize] == t {
                    q += 1;
                }
                runs.push((q0, q, t));
            }
            at.clear();
            for &j in &js {
                at.extend(runs.iter().map(|&(_, _, t)| slot(t, j)));
            }
            let nruns = runs.len();
            // This supernode's slots, and its ancestors' storage to scatter into.
            let (lo, hi) = w.val.split_at_mut(s + 1);
            let x = &mut lo[s][new_at[s]..];
            // Scatter −(L_pat · x_c) into column js[c]'s slots in the ancestors.
            let mut scatter = |c: usize, row_value: &dyn Fn(usize) -> f64| {
                for (&(q0, q1, t), &a) in runs.iter().zip(&at[c * nruns..(c + 1) * nruns]) {
                    let (dst, b0) = (&mut hi[t - s - 1], bl.begin[t]);
                    for q in q0..q1 {
                        dst[a + (pat[q] as usize - b0)] -= row_value(q);
                    }
                }
            };
            if nc * nc * ks + 2 * nc * plen * ks <= SMALL_BLOCK_FLOPS {
                for c in 0..ks {
                    let xc = &mut x[c * nc..(c + 1) * nc];
                    for q in 0..nc {
                        let xq = xc[q];
                        if xq == 0.0 {
                            continue;
                        }
                        let lq = &vals[q * (nc + plen)..(q + 1) * (nc + plen)];
                        for r in q + 1..nc {
                            xc[r] -= lq[r] * xq;
                        }
                        scatter(c, &|p| lq[nc + p] * xq);
                    }
                }
                continue;
            }
            let blk = MatRef::from_column_major_slice(vals, nc + plen, nc);
            solve_unit_lower_triangular_in_place(
                blk.subrows(0, nc),
                MatMut::from_column_major_slice_mut(&mut x[..nc * ks], nc, ks),
                Par::Seq,
            );
            if plen > 0 {
                tmp.clear();
                tmp.resize(plen * ks, 0.0);
                matmul(
                    MatMut::from_column_major_slice_mut(&mut tmp, plen, ks),
                    Accum::Replace,
                    blk.subrows(nc, plen),
                    MatRef::from_column_major_slice(&x[..nc * ks], nc, ks),
                    1.0,
                    Par::Seq,
                );
                for c in 0..ks {
                    let tc = &tmp[c * plen..(c + 1) * plen];
                    scatter(c, &|p| tc[p]);
                }
            }
        }
        w.touched.sort_unstable();
        w.ncols += k;
        w.nnz = w.touched.iter().map(|&s| w.val[s].len()).sum();
        w.col_max.resize(w.ncols, 0.0);
        for &s in &w.touched {
            let nc = bl.ncols(s);
            for (c, &j) in w.cols[s].iter().enumerate().filter(|(_, j)| **j >= base) {
                let m = w.val[s][c * nc..(c + 1) * nc]
                    .iter()
                    .fold(w.col_max[j], |m, v| m.max(v.abs()));
                w.col_max[j] = m;
            }
        }
    }

    /// Rows `old..w.ncols` of G = Wᵀ D⁻¹ W (= Bᵀ A₀⁻¹ B), each of length
    /// `w.ncols`: one small product per supernode, D_s⁻¹ W_s[:, new]ᵀ · W_s.
    pub(super) fn gram_rows(&self, w: &WStore, old: usize) -> Vec<Vec<f64>> {
        let m = w.ncols;
        let mut rows = vec![vec![0.0; m]; m - old];
        let mut x: Vec<f64> = Vec::new();
        let mut gs: Vec<f64> = Vec::new();
        for &s in &w.touched {
            let cols = &w.cols[s];
            let q = cols.partition_point(|&j| j < old);
            let (ks, ps) = (cols.len(), cols.len() - q);
            if ps == 0 {
                continue;
            }
            let b0 = self.blocks.begin[s];
            let nc = self.blocks.ncols(s);
            let d = &self.dinv[b0..b0 + nc];
            let val = &w.val[s];
            x.clear();
            for c in q..ks {
                x.extend(
                    val[c * nc..(c + 1) * nc]
                        .iter()
                        .zip(d)
                        .map(|(v, di)| v * di),
                );
            }
            gs.clear();
            gs.resize(ps * ks, 0.0);
            if 2 * nc * ps * ks <= SMALL_BLOCK_FLOPS {
                for b in 0..ks {
                    let wb = &val[b * nc..(b + 1) * nc];
                    for a in 0..ps {
                        let xa = &x[a * nc..(a + 1) * nc];
                        gs[a + b * ps] = xa.iter().zip(wb).map(|(p, q)| p * q).sum();
                    }
                }
            } else {
                matmul(
                    MatMut::from_column_major_slice_mut(&mut gs, ps, ks),
                    Accum::Replace,
                    MatRef::from_column_major_slice(&x, nc, ps).transpose(),
                    MatRef::from_column_major_slice(val, nc, ks),
                    1.0,
                    Par::Seq,
                );
            }
            for a in 0..ps {
                let row = &mut rows[cols[q + a] - old];
                for (b, &j) in cols.iter().enumerate() {
                    row[j] += gs[a + b * ps];
                }
            }
        }
        rows
    }

    /// v ← L⁻ᵀ D⁻¹ v in place (v dense, in pivot order): the backward half of
    /// a solve.  Supernode s's entries are scaled by D⁻¹ just before s is
    /// processed (nothing reads them earlier), which saves a separate pass.
    fn backward_in_place(&self, v: &mut [f64]) {
        let bl = &self.blocks;
        let mut tmp: Vec<f64> = Vec::new();
        for s in (0..bl.len()).rev() {
            let (b0, nc, pat, vals) = bl.supernode(s, &self.values);
            let plen = pat.len();
            for (vk, &di) in v[b0..b0 + nc].iter_mut().zip(&self.dinv[b0..b0 + nc]) {
                *vk *= di;
            }
            if nc == 1 {
                // A single column (simplicial part): one indexed dot product.
                let d = dot4(&vals[1..], |k| v[pat[k] as usize]);
                v[b0] -= d;
                continue;
            }
            if nc * nc + 2 * nc * plen <= SMALL_BLOCK_FLOPS {
                // Gather the pattern's values once; each column is then a
                // contiguous dot product.
                tmp.clear();
                tmp.extend(pat.iter().map(|&i| v[i as usize]));
                for q in (0..nc).rev() {
                    let lq = &vals[q * (nc + plen)..(q + 1) * (nc + plen)];
                    let mut acc = dot4s(&lq[nc..], &tmp);
                    for (l, x) in lq[q + 1..nc].iter().zip(&v[b0 + q + 1..b0 + nc]) {
                        acc += l * x;
                    }
                    v[b0 + q] -= acc;
                }
                continue;
            }
            let blk = MatRef::from_column_major_slice(vals, nc + plen, nc);
            if plen > 0 {
                tmp.clear();
                tmp.extend(pat.iter().map(|&i| v[i as usize]));
            }
            let mut top = MatMut::from_column_major_slice_mut(&mut v[b0..b0 + nc], nc, 1);
            if plen > 0 {
                matmul(
                    top.rb_mut(),
                    Accum::Add,
                    blk.subrows(nc, plen).transpose(),
                    MatRef::from_column_major_slice(&tmp, plen, 1),
                    -1.0,
                    Par::Seq,
                );
            }
            solve_unit_upper_triangular_in_place(blk.subrows(0, nc).transpose(), top, Par::Seq);
        }
    }

    /// v ← L⁻¹ v in place (v dense, in pivot order): the forward half of a solve.
    fn forward_in_place(&self, v: &mut [f64]) {
        let bl = &self.blocks;
        let mut tmp: Vec<f64> = Vec::new();
        for s in 0..bl.len() {
            let (b0, nc, pat, vals) = bl.supernode(s, &self.values);
            let plen = pat.len();
            if nc == 1 {
                // A single column (simplicial part): one indexed axpy.
                let x = v[b0];
                if x != 0.0 {
                    for (&i, &l) in pat.iter().zip(&vals[1..]) {
                        v[i as usize] -= l * x;
                    }
                }
                continue;
            }
            tmp.clear();
            tmp.resize(plen, 0.0);
            if nc * nc + 2 * nc * plen <= SMALL_BLOCK_FLOPS {
                // Column by column; the off-diagonal products gathered in tmp
                // are scattered to the ancestors once.
                for q in 0..nc {
                    let xq = v[b0 + q];
                    if xq == 0.0 {
                        continue;
                    }
                    let lq = &vals[q * (nc + plen)..(q + 1) * (nc + plen)];
                    for r in q + 1..nc {
                        v[b0 + r] -= lq[r] * xq;
                    }
                    for (t, &l) in tmp.iter_mut().zip(&lq[nc..]) {
                        *t += l * xq;
                    }
                }
            } else {
                let blk = MatRef::from_column_major_slice(vals, nc + plen, nc);
                let top = MatMut::from_column_major_slice_mut(&mut v[b0..b0 + nc], nc, 1);
                solve_unit_lower_triangular_in_place(blk.subrows(0, nc), top, Par::Seq);
                if plen > 0 {
                    matmul(
                        MatMut::from_column_major_slice_mut(&mut tmp, plen, 1),
                        Accum::Replace,
                        blk.subrows(nc, plen),
                        MatRef::from_column_major_slice(&v[b0..b0 + nc], nc, 1),
                        1.0,
                        Par::Seq,
                    );
                }
            }
            for (&i, &t) in pat.iter().zip(&tmp) {
                v[i as usize] -= t;
            }
        }
    }

    /// f = L⁻¹ Pᵀ r (pivot order): the forward half of a solve of A₀ x = r.
    pub(super) fn forward(&self, r: &[f64]) -> Vec<f64> {
        let mut f: Vec<f64> = self.fwd.iter().map(|&i| r[i]).collect();
        self.forward_in_place(&mut f);
        f
    }

    /// A₀⁻¹ r by the crate's own forward and backward kernels (original order):
    /// the full solve of [`LdltFactor::solve_in_place`] as the low-rank path
    /// computes its halves (rounded differently from faer's solve; the bench
    /// times both).
    pub(crate) fn solve_by_halves(&self, r: &[f64]) -> Vec<f64> {
        self.solve_from_forward(&WStore::default(), &[], &self.forward(r))
    }

    /// b_jᵀ A₀⁻¹ r = w_jᵀ D⁻¹ f for f = L⁻¹ Pᵀ r and the columns j ≥ `first`
    /// held in `w`: one short dot product per column and supernode it reaches
    /// (summed over the supernodes in ascending order, whatever `first` is).
    pub(super) fn w_dots(&self, w: &WStore, f: &[f64], first: usize) -> Vec<f64> {
        let mut out = vec![0.0; w.ncols.saturating_sub(first)];
        let mut g: Vec<f64> = Vec::new();
        for &s in &w.touched {
            let cols = &w.cols[s];
            // Columns ascend: most supernodes hold no column ≥ first.
            if cols.last().is_none_or(|&j| j < first) {
                continue;
            }
            let q = cols.partition_point(|&j| j < first);
            let b0 = self.blocks.begin[s];
            let nc = self.blocks.ncols(s);
            g.clear();
            g.extend(
                f[b0..b0 + nc]
                    .iter()
                    .zip(&self.dinv[b0..b0 + nc])
                    .map(|(a, d)| a * d),
            );
            for (c, &j) in cols.iter().enumerate().skip(q) {
                out[j - first] += dot4s(&w.val[s][c * nc..(c + 1) * nc], &g);
            }
        }
        out
    }

    /// A₀⁻¹ (r − B t) = P L⁻ᵀ D⁻¹ (f − W t) for f = L⁻¹ Pᵀ r, the columns held
    /// in `w` and weights t: one backward solve with a dense vector (no forward
    /// solve); original order.
    pub(super) fn solve_from_forward(&self, w: &WStore, t: &[f64], f: &[f64]) -> Vec<f64> {
        let mut v = f.to_vec();
        for &s in &w.touched {
            let b0 = self.blocks.begin[s];
            let nc = self.blocks.ncols(s);
            let dst = &mut v[b0..b0 + nc];
            for (c, &j) in w.cols[s].iter().enumerate() {
                let tj = t[j];
                if tj != 0.0 {
                    for (d, &x) in dst.iter_mut().zip(&w.val[s][c * nc..(c + 1) * nc]) {
                        *d -= tj * x;
                    }
                }
            }
        }
        self.backward_in_place(&mut v);
        // Back to the original order, gathered (no zero-filled output).
        self.inv.iter().map(|&k| v[k]).collect()
    }
}

impl LdltFactor {
    /// ‖L‖∞ and ‖|L| |D| |Lᵀ|‖∞ of the current factor, the scales of the
    /// rounding-error bound of [`LowRankSolver`]'s certificate: one pass over
    /// L.  Column c's sum gives v_c = |d_c| (1 + Σ_{i>c} |l_ic|) (v = |D| |Lᵀ| 1)
    /// as soon as the column is read, so g = |L| v and the row sums of |L|
    /// accumulate in the same pass, contiguously per supernode (the pattern's
    /// rows are scattered once per supernode, not once per entry).
    #[inline(never)] // a phase of its own in `benches/lattice-counts.sh`
    pub(super) fn error_scales(&self) -> FactorScales {
        let n = self.n;
        let bl = &self.blocks;
        // Row sums of |L| (unit diagonal included) and g = |L| v.
        let (mut rows, mut g) = (vec![1.0f64; n], vec![0.0f64; n]);
        let (mut pat_rows, mut pat_g) = (Vec::new(), Vec::new());
        for s in 0..bl.len() {
            let (b0, nc, pat, vals) = bl.supernode(s, &self.values);
            let (plen, nr) = (pat.len(), nc + pat.len());
            if nc == 1 {
                // A single column (simplicial part): scatter it directly.
                let vc = (1.0 + abs_sum4(&vals[1..])) / self.dinv[b0].abs();
                g[b0] += vc;
                for (&i, l) in pat.iter().zip(&vals[1..]) {
                    rows[i as usize] += l.abs();
                    g[i as usize] += l.abs() * vc;
                }
                continue;
            }
            pat_rows.clear();
            pat_rows.resize(plen, 0.0);
            pat_g.clear();
            pat_g.resize(plen, 0.0);
            for c in 0..nc {
                let col = &vals[c * nr..(c + 1) * nr];
                let vc = (1.0 + abs_sum4(&col[c + 1..])) / self.dinv[b0 + c].abs();
                g[b0 + c] += vc;
                for (q, l) in col[c + 1..nc].iter().enumerate() {
                    rows[b0 + c + 1 + q] += l.abs();
                    g[b0 + c + 1 + q] += l.abs() * vc;
                }
                for ((pr, pg), l) in pat_rows.iter_mut().zip(pat_g.iter_mut()).zip(&col[nc..]) {
                    *pr += l.abs();
                    *pg += l.abs() * vc;
                }
            }
            for ((&i, pr), pg) in pat.iter().zip(&pat_rows).zip(&pat_g) {
                rows[i as usize] += pr;
                g[i as usize] += pg;
            }
        }
        FactorScales {
            l_inf: rows.iter().fold(0.0, |m: f64, &r| m.max(r)),
            ldl_inf: g.iter().fold(0.0, |m: f64, &x| m.max(x)),
        }
    }
}

/// Norms of a factor that scale the rounding errors of solves with it.
#[derive(Debug, Clone, Copy)]
pub(super) struct FactorScales {
    /// ‖L‖∞ (unit diagonal included).
    pub(super) l_inf: f64,
    /// ‖|L| |D| |Lᵀ|‖∞ (≥ ‖A₀‖∞ up to rounding; their ratio is the growth of the factorization).
    pub(super) ldl_inf: f64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::sparse::testing::*;
    use faer::Mat;
    use faer::linalg::solvers::Solve;
    use faer::sparse::linalg::SupernodalThreshold;
    use rand::{RngExt, SeedableRng};
    use rand_pcg::Pcg64;

    /// y = L x (pivot order) from the supernodal view: checks the forward solve directly.
    fn apply_l(f: &LdltFactor, x: &[f64]) -> Vec<f64> {
        let bl = &f.blocks;
        let mut y = x.to_vec();
        for s in 0..bl.len() {
            let (b0, nc) = (bl.begin[s], bl.ncols(s));
            let pat = bl.pattern(s);
            let nr = nc + pat.len();
            let v = bl.values(s, &f.values);
            for c in 0..nc {
                let xc = x[b0 + c];
                for r in c + 1..nc {
                    y[b0 + r] += v[c * nr + r] * xc;
                }
                for (p, &i) in pat.iter().enumerate() {
                    y[i as usize] += v[c * nr + nc + p] * xc;
                }
            }
        }
        y
    }

    /// The columns held in `w` as dense vectors (pivot order) and the supernodes holding each.
    fn dense_of(f: &LdltFactor, w: &WStore) -> (Vec<Vec<f64>>, Vec<Vec<usize>>) {
        let mut d = vec![vec![0.0; f.n()]; w.ncols];
        let mut held = vec![Vec::new(); w.ncols];
        for &s in &w.touched {
            let (b0, nc) = (f.blocks.begin[s], f.blocks.ncols(s));
            for (c, &j) in w.cols[s].iter().enumerate() {
                d[j][b0..b0 + nc].copy_from_slice(&w.val[s][c * nc..(c + 1) * nc]);
                held[j].push(s);
            }
        }
        (d, held)
    }

    #[test]
    fn sparse_forward_solve_matches_full_solve() {
        // SPD, quasi-definite lattice and random quasi-definite matrices, both faer
        // kernels, AMD permutation: W = L⁻¹ Pᵀ B from the sparse forward solve must
        // satisfy L W = Pᵀ B, give G = Wᵀ D⁻¹ W = Bᵀ A⁻¹ B and P L⁻ᵀ D⁻¹ W t = A⁻¹ B t
        // (checked against faer's full solve and a dense LU).
        let n_spd = 500;
        let spd = random_sym(n_spd, 3, &vec![1; n_spd], 21);
        let lat = lattice(14, 14, 22, None);
        let qd_signs: Vec<i8> = (0..600).map(|i| if i % 3 == 2 { -1 } else { 1 }).collect();
        let qd = random_sym(600, 3, &qd_signs, 23);
        let cases = [
            ("spd", &spd, vec![1i8; n_spd]),
            ("lattice", &lat.a, lat.signs.clone()),
            ("random quasi-definite", &qd, qd_signs.clone()),
        ];
        for (name, a, signs) in cases {
            let n = a.n();
            let dense_lu = dense(a).partial_piv_lu();
            for (kernel, th) in [
                ("simplicial", SupernodalThreshold::FORCE_SIMPLICIAL),
                ("supernodal", SupernodalThreshold::FORCE_SUPERNODAL),
            ] {
                let f = LdltFactor::new_with(a, Some(signs.clone()), th).unwrap();
                assert_eq!(
                    matches!(f.symbolic.raw(), SymbolicCholeskyRaw::Supernodal(_)),
                    kernel == "supernodal"
                );
                assert!(
                    f.fwd.iter().enumerate().any(|(k, &i)| k != i),
                    "{name}: the fill-reducing permutation is not the identity"
                );
                let mut rng = Pcg64::seed_from_u64(31);
                // Truss-like columns (4 random nonzeros), a repeated index, a unit vector.
                let mut cols: Vec<(Vec<usize>, Vec<f64>)> = (0..9)
                    .map(|_| {
                        let idx: Vec<usize> = (0..4).map(|_| rng.random_range(0..n)).collect();
                        let val = (0..4).map(|_| rng.random_range(-1.0..1.0)).collect();
                        (idx, val)
                    })
                    .collect();
                cols.push((vec![5, 5, n - 1], vec![0.5, 0.25, -1.0]));
                cols.push((vec![n / 2], vec![1.0]));
                let refs: Vec<(&[usize], &[f64])> =
                    cols.iter().map(|(i, v)| (&i[..], &v[..])).collect();
                // Two batches (the second appended to the first), as in a cascade.
                let mut w = WStore::default();
                f.forward_sparse(&refs[..4], &mut w);
                let g_first = f.gram_rows(&w, 0);
                f.forward_sparse(&refs[4..], &mut w);
                assert_eq!(w.ncols, cols.len());
                let (wd, held) = dense_of(&f, &w);
                // Full right-hand sides B (original order) and their solves.
                let b_full: Vec<Vec<f64>> = cols
                    .iter()
                    .map(|(idx, val)| {
                        let mut b = vec![0.0; n];
                        for (&i, &v) in idx.iter().zip(val) {
                            b[i] += v;
                        }
                        b
                    })
                    .collect();
                let mut z = b_full.clone();
                f.solve_many_in_place(&mut z);
                let mut worst_l = 0.0f64;
                for (j, dw) in wd.iter().enumerate() {
                    // The supernodes holding column j are closed under the parent and end at a root.
                    let hj = &held[j];
                    for &s in hj {
                        let p = f.blocks.parent[s];
                        assert!(
                            p == NONE || hj.binary_search(&p).is_ok(),
                            "{name}: path broken"
                        );
                    }
                    assert_eq!(f.blocks.parent[*hj.last().unwrap()], NONE);
                    let lw = apply_l(&f, dw);
                    let pb: Vec<f64> = f.fwd.iter().map(|&i| b_full[j][i]).collect();
                    worst_l = worst_l.max(rel_diff(&lw, &pb));
                }
                // A well-conditioned (diagonally dominant / lattice) system: 1e-12.
                assert!(
                    worst_l <= 1e-12,
                    "{name} {kernel}: |L W − Pᵀ B| = {worst_l:e}"
                );
                // G = Wᵀ D⁻¹ W = Bᵀ A⁻¹ B.
                let mut worst_g = 0.0f64;
                let g_all = f.gram_rows(&w, 0);
                let g_new = f.gram_rows(&w, 4);
                for i in 0..w.ncols {
                    for j in 0..w.ncols {
                        let g = g_all[i][j];
                        // Same products, possibly blocked differently by faer's gemm.
                        let tol = 1e-14 * (1.0 + g.abs());
                        if i >= 4 {
                            assert!((g_new[i - 4][j] - g).abs() <= tol);
                        }
                        if i < 4 && j < 4 {
                            assert!((g_first[i][j] - g).abs() <= tol);
                        }
                        let gref: f64 = b_full[i].iter().zip(&z[j]).map(|(a, b)| a * b).sum();
                        let scale = z[j].iter().fold(0.0f64, |m, v| m.max(v.abs()));
                        worst_g = worst_g.max((g - gref).abs() / scale);
                    }
                }
                assert!(worst_g <= 1e-12, "{name} {kernel}: G error {worst_g:e}");
                // The forward half: L f = Pᵀ r.
                let r = random_vec(&mut rng, n);
                let fr = f.forward(&r);
                let pr: Vec<f64> = f.fwd.iter().map(|&i| r[i]).collect();
                let worst_f = rel_diff(&apply_l(&f, &fr), &pr);
                assert!(
                    worst_f <= 1e-12,
                    "{name} {kernel}: |L f − Pᵀ r| = {worst_f:e}"
                );
                // Bᵀ A⁻¹ r = Wᵀ D⁻¹ f, relative to Σ|b_j|·‖A⁻¹ r‖∞.
                let mut y = r.clone();
                f.solve_in_place(&mut y);
                let ymax = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let by = f.w_dots(&w, &fr, 0);
                // Column by column from any first column: the same sums, bit for bit.
                for first in [1, 4, w.ncols] {
                    assert_eq!(f.w_dots(&w, &fr, first), by[first..], "{name} {kernel}");
                }
                let mut worst_by = 0.0f64;
                for (bj, &byj) in b_full.iter().zip(&by) {
                    let reference: f64 = bj.iter().zip(&y).map(|(a, b)| a * b).sum();
                    let scale = bj.iter().map(|v| v.abs()).sum::<f64>() * ymax;
                    worst_by = worst_by.max((byj - reference).abs() / scale);
                }
                assert!(
                    worst_by <= 1e-12,
                    "{name} {kernel}: Wᵀ D⁻¹ f error {worst_by:e}"
                );
                // A⁻¹ (r − B t) from f and one backward solve, against faer and a dense LU.
                let t: Vec<f64> = (0..w.ncols).map(|_| rng.random_range(-1.0..1.0)).collect();
                let x = f.solve_from_forward(&w, &t, &fr);
                let rbt: Vec<f64> = (0..n)
                    .map(|i| r[i] - b_full.iter().zip(&t).map(|(b, &tj)| tj * b[i]).sum::<f64>())
                    .collect();
                let mut xf = rbt.clone();
                f.solve_in_place(&mut xf);
                let xd = dense_lu.solve(Mat::<f64>::from_fn(n, 1, |i, _| rbt[i]));
                let xd: Vec<f64> = (0..n).map(|i| xd[(i, 0)]).collect();
                let (d1, d2) = (rel_diff(&x, &xf), rel_diff(&x, &xd));
                eprintln!(
                    "{name} {kernel}: n={n} nnz(W)={} (dense {}) L-check {worst_l:e} \
                     G {worst_g:e} f {worst_f:e} Wᵀ D⁻¹ f {worst_by:e} vs faer {d1:e} vs dense {d2:e}",
                    w.nnz,
                    n * w.ncols
                );
                assert!(d1 <= 1e-12, "{name} {kernel}: vs faer solve {d1:e}");
                assert!(d2 <= 1e-10, "{name} {kernel}: vs dense LU {d2:e}");
                // The direct solve by the two halves (no columns), against faer and a dense LU.
                let x = f.solve_by_halves(&r);
                let mut xf = r.clone();
                f.solve_in_place(&mut xf);
                let xd = dense_lu.solve(Mat::<f64>::from_fn(n, 1, |i, _| r[i]));
                let xd: Vec<f64> = (0..n).map(|i| xd[(i, 0)]).collect();
                let (d1, d2) = (rel_diff(&x, &xf), rel_diff(&x, &xd));
                eprintln!("{name} {kernel}: by halves vs faer {d1:e} vs dense {d2:e}");
                assert!(d1 <= 1e-12, "{name} {kernel}: halves vs faer solve {d1:e}");
                assert!(d2 <= 1e-10, "{name} {kernel}: halves vs dense LU {d2:e}");
            }
        }
    }

    /// Timings of the partial solves (~36k unknowns); run with
    /// `cargo test --release -- --ignored partial_solve_timing --nocapture`.
    #[test]
    #[ignore]
    fn partial_solve_timing() {
        use std::time::Instant;
        let lat = lattice(110, 110, 14, None);
        let n = lat.a.n();
        let f = LdltFactor::new(&lat.a, Some(lat.signs.clone())).unwrap();
        let mut rng = Pcg64::seed_from_u64(1);
        let r = random_vec(&mut rng, n);
        let reps = 20;
        let time = |name: &str, run: &mut dyn FnMut()| {
            run();
            let t0 = Instant::now();
            for _ in 0..reps {
                run();
            }
            eprintln!(
                "{name}: {:.3} ms",
                t0.elapsed().as_secs_f64() * 1e3 / reps as f64
            );
        };
        time("faer full solve", &mut || {
            let mut x = r.clone();
            f.solve_in_place(&mut x);
        });
        time("backward_in_place", &mut || {
            let mut x = r.clone();
            f.backward_in_place(&mut x);
        });
        time("forward_in_place", &mut || {
            let mut x = r.clone();
            f.forward_in_place(&mut x);
        });
        eprintln!(
            "supernodes {} n {n} nnz(L) {}",
            f.blocks.len(),
            f.factor_nnz()
        );
        let mut big = 0;
        for s in 0..f.blocks.len() {
            let nc = f.blocks.ncols(s);
            let pl = f.blocks.pattern(s).len();
            if nc * nc + 2 * nc * pl > SMALL_BLOCK_FLOPS {
                big += 1;
            }
        }
        eprintln!("supernodes above SMALL_BLOCK_FLOPS: {big}");
        for k in [1usize, 17, 150] {
            let cols: Vec<(Vec<usize>, Vec<f64>)> = (0..k)
                .map(|j| {
                    let t = &lat.trusses[(j * 7919) % lat.trusses.len()];
                    (
                        t.b.iter().map(|e| e.0).collect(),
                        t.b.iter().map(|e| e.1).collect(),
                    )
                })
                .collect();
            let refs: Vec<(&[usize], &[f64])> =
                cols.iter().map(|(i, v)| (&i[..], &v[..])).collect();
            let mut w = WStore::default();
            time(&format!("forward_sparse {k}"), &mut || {
                w.clear();
                f.forward_sparse(&refs, &mut w);
            });
            time(&format!("gram_rows {k}"), &mut || {
                let _ = f.gram_rows(&w, 0);
            });
            let idx: Vec<&[usize]> = cols.iter().map(|c| &c.0[..]).collect();
            let pairs = f.reach(&idx);
            let mut per_sn = std::collections::BTreeMap::new();
            for &(s, _) in &pairs {
                *per_sn.entry(s).or_insert(0usize) += 1;
            }
            let flat: f64 = pairs.iter().map(|&(s, _)| f.blocks.forward_flops(s)).sum();
            let blocked: f64 = per_sn
                .iter()
                .map(|(&s, &ks)| f.blocks.forward_flops(s) * (1.0 + 0.25 * (ks as f64 - 1.0)))
                .sum();
            eprintln!(
                "forward model {k}: flat {:.3} solves, blocked {:.3} solves, path supernodes {}",
                flat / f.solve_flops(),
                blocked / f.solve_flops(),
                per_sn.len()
            );
            let t = vec![0.5; k];
            time(
                &format!("solve_from_forward {k} (nnz(W) {})", w.nnz),
                &mut || {
                    let _ = f.solve_from_forward(&w, &t, &r);
                },
            );
        }
        let mut y = vec![0.0; n];
        time("mul_vec", &mut || lat.a.mul_vec(&r, &mut y));
    }
}
