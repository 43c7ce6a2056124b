//! [`LowRankSolver`]: exact solves of (A₀ + Σ δ_j b_j b_jᵀ) x = r on the
//! factor of A₀ by Sherman–Morrison–Woodbury, the refactor rule
//! ([`RefactorPolicy`]), backward errors with iterative refinement, and the
//! certified acceptance of a low-rank solution without its residual.
//!
//! The derivation (the scaled capacitance, the terms, the certificate's
//! bound and its proof, the ski-rental refactor rule) is in
//! docs/sparse-design.md.

use std::collections::{BTreeMap, HashMap};
use std::fmt;
use std::time::Instant;

use super::FactorError;
use super::capacitance::CapLu;
use super::cost::{low_rank_costs, refactor_cost};
use super::ldlt::LdltFactor;
use super::matrix::{NarrowPattern, SymMatrix, index};
use super::memory::{MemoryParts, vec_bytes};
use super::profile::{SolveProfile, lap};
use super::supernodal::{FactorScales, WStore};
use super::vector::{MaxAbs4, max_abs, same_bits};

/// Folded entries below this times the sum of absolute values of their terms become exact zeros.
const FLUSH_RTOL: f64 = 64.0 * f64::EPSILON;

/// Backward error above which a solution is iteratively refined.
const REFINE_ETA: f64 = 1e-14;

/// Backward error above which a solution (after refinement) is not accepted.
pub const ACCEPT_ETA: f64 = 1e-10;

/// Maximum number of iterative refinement steps per solve.
const MAX_REFINE: usize = 2;

/// When [`LowRankSolver`] folds its updates into the matrix and refactors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RefactorPolicy {
    /// Refactor after every change (the naive baseline, `solver = "refactor"`).
    Always,
    /// Woodbury updates; refactor when the estimated cost of the low-rank path exceeds a numeric refactorization (flop model, deterministic — NEVER wall-clock based, results must be reproducible bit for bit for the same inputs), or when rank > max_rank.
    LowRank {
        /// Largest number of update columns held before a refactorization is forced.
        max_rank: usize,
    },
}

/// One distinct update column b (sorted, merged indices) with its accumulated weight δ.
#[derive(Debug, Clone)]
pub(super) struct Update {
    pub(super) idx: Vec<usize>,
    pub(super) val: Vec<f64>,
    pub(super) delta: f64,
}

impl Update {
    fn dot(&self, x: &[f64]) -> f64 {
        self.idx
            .iter()
            .zip(&self.val)
            .map(|(&i, &v)| v * x[i])
            .sum()
    }
}

/// One call that changed the solver since its last refactorization, as
/// [`LowRankSolver::checkpoint`] records it for an exact rebuild.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum LowRankOp {
    /// [`LowRankSolver::add_rank_one`] with these arguments.
    Add {
        /// The key of b.
        key: u64,
        /// b as given.
        b: Vec<(usize, f64)>,
        /// δ.
        delta: f64,
    },
    /// A low-rank solve brought the new columns of W, the rows of G and the
    /// LU of C up to date (in one batch: their rounding depends on it).
    Prepare,
}

/// What a checkpoint needs to rebuild a [`LowRankSolver`] bit for bit: the
/// base matrix of its last refactorization, the calls since, in order (so
/// that the factor, W, G and the bordered LU of C are recomputed by the same
/// operations on the same numbers), the refactor rule's counters and the
/// last right-hand side (whose cached forward solve the rule looks at).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LowRankState {
    /// Values of the base matrix.
    pub base_values: Vec<f64>,
    /// Its pattern (column pointers, row indices), when a refactorization
    /// extended the pattern the solver was built with.
    pub base_pattern: Option<(Vec<usize>, Vec<usize>)>,
    /// The calls since the last refactorization.
    pub ops: Vec<LowRankOp>,
    /// The refactor rule's accumulated excess.
    pub excess: f64,
    /// Low-rank solves since the last refactorization.
    pub low_rank_solves: u64,
    /// The last right-hand side, when its forward solve is cached.
    pub cached_rhs: Option<Vec<f64>>,
    /// Entries of Bᵀ A₀⁻¹ r cached for it.
    pub cached_dots: usize,
    /// Numeric factorizations so far (a counter of the profile).
    pub refactorizations: u64,
}

/// Stored 32-bit indices as `usize` (a checkpoint's base pattern).
fn widen(v: &[u32]) -> Vec<usize> {
    v.iter().map(|&i| i as usize).collect()
}

/// Updated entries outside the base pattern, keyed (column, row): their sums and sums of absolute values.
type ExtraEntries = BTreeMap<(usize, usize), (f64, f64)>;

/// Exact solves of (A₀ + Σ δ_j b_j b_jᵀ) x = r on the factor of A₀ (Woodbury), refactoring when the accumulated rank makes that cheaper.
pub struct LowRankSolver {
    base: SymMatrix,
    /// `base`'s 16-bit row indices (n ≤ 2¹⁶), for the residual mat-vec.
    base_narrow: NarrowPattern,
    base_norm: f64,
    factor: LdltFactor,
    policy: RefactorPolicy,
    /// Distinct update columns b_j with their accumulated weights.
    updates: Vec<Update>,
    /// The terms δ b_j b_jᵀ in the order they were added, as (j, δ): the
    /// columns of the capacitance matrix (a truss damaged again adds a term,
    /// not a column of W).
    terms: Vec<(usize, f64)>,
    by_key: HashMap<u64, usize>,
    /// w_j = L⁻¹ Pᵀ b_j for j < `ready`, stored by supernodes.
    w: WStore,
    /// Residual buffers of the backward-error checks, kept across solves
    /// (fresh n-vectors each solve cost page faults once freed memory is trimmed).
    res_bufs: [Vec<f64>; 2],
    /// Number of updates whose W column and G row/column are computed.
    ready: usize,
    /// g[i][j] = w_iᵀ D⁻¹ w_j = b_iᵀ A₀⁻¹ b_j for i, j < ready.
    g: Vec<Vec<f64>>,
    /// LU of C = I + S G, valid when `Some` (ready == updates.len() and δ unchanged).
    cap: Option<CapLu>,
    pending_error: Option<FactorError>,
    /// Accumulated cost-model excess of the low-rank solves over direct solves since the last refactorization.
    excess: f64,
    /// Low-rank solves since the last refactorization.
    low_rank_solves: u64,
    /// (r, L⁻¹ Pᵀ r) of the last low-rank solve: inside a cascade the
    /// right-hand side repeats, so only the new update columns need a
    /// forward solve.
    f_cache: Option<(Vec<f64>, Vec<f64>)>,
    /// Bᵀ A₀⁻¹ r for the cached r, for the first `by_cache.len()` columns:
    /// a column's entry does not change while r and the factor do not.
    by_cache: Vec<f64>,
    /// ‖L‖∞ and ‖|L||D||Lᵀ|‖∞ of the current factor, computed at its first certificate.
    scales: Option<FactorScales>,
    /// Whether a low-rank solution may be accepted on its certificate (off:
    /// every solution gets the full residual; tests compare the two).
    certify: bool,
    /// Wall time per phase and counts (written, never read by the solver).
    profile: SolveProfile,
    /// The calls since the last refactorization (for checkpoints).
    history: Vec<LowRankOp>,
    /// True once a refactorization extended the base pattern.
    pattern_extended: bool,
}

impl fmt::Debug for LowRankSolver {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("LowRankSolver")
            .field("n", &self.base.n)
            .field("policy", &self.policy)
            .field("rank", &self.updates.len())
            .field("ready", &self.ready)
            .field("refactorizations", &self.profile.refactorizations)
            .field("factor", &self.factor)
            .finish()
    }
}

/// Outcome of the low-rank path.
enum LowRankOutcome {
    Solved(Vec<f64>),
    Fallback,
}

impl LowRankSolver {
    /// Heap bytes held by this solver, by part: the factorization's parts
    /// ([`LdltFactor::memory`]), the base matrix and its narrow pattern, the Woodbury
    /// columns W (stored by supernodes; their sparse forward solves work in
    /// place there), G and the LU of C, and the cached vectors.
    pub fn memory(&self) -> MemoryParts {
        let mut m = self.factor.memory();
        m.push(
            "base matrix A₀ (+ narrow pattern)",
            self.base.bytes() + self.base_narrow.bytes(),
        );
        let w_vals: usize = self.w.val.iter().map(vec_bytes).sum();
        let w_cols: usize = self.w.cols.iter().map(vec_bytes).sum();
        m.push(
            "Woodbury columns W",
            w_vals + w_cols + 24 * (self.w.val.len() + self.w.cols.len()),
        );
        let g: usize = self.g.iter().map(vec_bytes).sum();
        m.push(
            "G and the LU of C",
            g + self.cap.as_ref().map_or(0, |c| c.bytes()),
        );
        let updates: usize = self
            .updates
            .iter()
            .map(|u| vec_bytes(&u.idx) + vec_bytes(&u.val))
            .sum();
        m.push(
            "cached vectors (r, f, residuals), update columns",
            self.f_cache
                .as_ref()
                .map_or(0, |(r, f)| vec_bytes(r) + vec_bytes(f))
                + self.res_bufs.iter().map(vec_bytes).sum::<usize>()
                + updates,
        );
        m
    }

    /// Factor `a0` (see [`LdltFactor::new`] for `signs`) and start with no updates.
    pub fn new(
        a0: SymMatrix,
        signs: Option<Vec<i8>>,
        policy: RefactorPolicy,
    ) -> Result<Self, FactorError> {
        let factor = LdltFactor::new(&a0, signs)?;
        Ok(Self::from_factor(a0, factor, policy))
    }

    /// Start from an existing factorization of `a0`.
    fn from_factor(a0: SymMatrix, factor: LdltFactor, policy: RefactorPolicy) -> Self {
        Self {
            base_norm: factor.matrix_norm_inf(),
            base_narrow: NarrowPattern::new(&a0),
            base: a0,
            factor,
            policy,
            updates: Vec::new(),
            terms: Vec::new(),
            by_key: HashMap::new(),
            w: WStore::default(),
            res_bufs: [Vec::new(), Vec::new()],
            ready: 0,
            g: Vec::new(),
            cap: None,
            pending_error: None,
            excess: 0.0,
            low_rank_solves: 0,
            f_cache: None,
            by_cache: Vec::new(),
            scales: None,
            certify: true,
            profile: SolveProfile::default(),
            history: Vec::new(),
            pattern_extended: false,
        }
    }

    /// The state a checkpoint keeps ([`LowRankState`]).
    pub fn checkpoint(&self) -> LowRankState {
        LowRankState {
            base_values: self.base.values.clone(),
            base_pattern: self
                .pattern_extended
                .then(|| (widen(&self.base.col_ptr), widen(&self.base.row_idx))),
            ops: self.history.clone(),
            excess: self.excess,
            low_rank_solves: self.low_rank_solves,
            cached_rhs: self.f_cache.as_ref().map(|(r, _)| r.clone()),
            cached_dots: self.by_cache.len(),
            refactorizations: self.profile.refactorizations,
        }
    }

    /// Continue from `state`: this solver must be freshly built on the
    /// matrix the checkpointed one was built on (same pattern, same signs).
    /// The base is refactored as the run's last refactorization did, and
    /// the calls since are replayed in order.
    pub fn restore(&mut self, state: &LowRankState) -> Result<(), FactorError> {
        if !self.updates.is_empty() || !self.history.is_empty() {
            return Err(FactorError::Pattern(
                "restore: the solver is not freshly built".into(),
            ));
        }
        if let Some((col_ptr, row_idx)) = &state.base_pattern {
            let a = SymMatrix {
                n: self.base.n,
                col_ptr: col_ptr.iter().map(|&p| index(p)).collect(),
                row_idx: row_idx.iter().map(|&i| index(i)).collect(),
                values: state.base_values.clone(),
            };
            self.factor = LdltFactor::new(&a, self.factor.signs.clone())?;
            self.base_narrow = NarrowPattern::new(&a);
            self.base = a;
            self.pattern_extended = true;
        } else if !same_bits(&self.base.values, &state.base_values) {
            if state.base_values.len() != self.base.values.len() {
                return Err(FactorError::Pattern(format!(
                    "restore: {} base values for a pattern of {}",
                    state.base_values.len(),
                    self.base.values.len()
                )));
            }
            self.base.values.clone_from(&state.base_values);
            self.factor.refactor_in_place(&self.base)?;
        }
        self.base_norm = self.factor.matrix_norm_inf();
        for op in &state.ops {
            match op {
                LowRankOp::Add { key, b, delta } => self.add_rank_one(*key, b, *delta),
                LowRankOp::Prepare => self.prepare_columns(),
            }
        }
        self.excess = state.excess;
        self.low_rank_solves = state.low_rank_solves;
        self.f_cache = state
            .cached_rhs
            .as_ref()
            .map(|r| (r.clone(), self.factor.forward(r)));
        self.by_cache = match &self.f_cache {
            Some((_, f)) => {
                let mut dots = self.factor.w_dots(&self.w, f, 0);
                dots.truncate(state.cached_dots);
                dots
            }
            None => Vec::new(),
        };
        self.profile.refactorizations = state.refactorizations;
        Ok(())
    }

    /// Dimension n.
    pub fn n(&self) -> usize {
        self.base.n
    }

    /// The refactor policy in use.
    pub fn policy(&self) -> RefactorPolicy {
        self.policy
    }

    /// The factorization of the current base matrix (cost model numbers).
    pub fn factor(&self) -> &LdltFactor {
        &self.factor
    }

    /// Add δ·b bᵀ; `key` identifies b (same key ⇒ same b: no new column of W, one new term of C).
    ///
    /// `b` may list an index more than once (values are summed).  Invalid input
    /// (index ≥ n, non-finite value or δ, a known key with a different b) is
    /// discarded and reported as an error by the next [`LowRankSolver::solve`].
    pub fn add_rank_one(&mut self, key: u64, b: &[(usize, f64)], delta: f64) {
        self.history.push(LowRankOp::Add {
            key,
            b: b.to_vec(),
            delta,
        });
        let n = self.base.n;
        if !delta.is_finite() {
            self.record_error(FactorError::NonFinite(format!(
                "update key {key}: delta is {delta}"
            )));
            return;
        }
        let mut entries: Vec<(usize, f64)> = Vec::with_capacity(b.len());
        for &(i, v) in b {
            if i >= n {
                self.record_error(FactorError::Pattern(format!(
                    "update key {key}: index {i} out of range for n = {n}"
                )));
                return;
            }
            if !v.is_finite() {
                self.record_error(FactorError::NonFinite(format!(
                    "update key {key}: b[{i}] is {v}"
                )));
                return;
            }
            entries.push((i, v));
        }
        entries.sort_by_key(|&(i, _)| i);
        let mut idx: Vec<usize> = Vec::with_capacity(entries.len());
        let mut val: Vec<f64> = Vec::with_capacity(entries.len());
        for (i, v) in entries {
            if idx.last() == Some(&i) {
                if let Some(last) = val.last_mut() {
                    *last += v;
                }
            } else {
                idx.push(i);
                val.push(v);
            }
        }
        let (idx, val): (Vec<usize>, Vec<f64>) =
            idx.into_iter().zip(val).filter(|&(_, v)| v != 0.0).unzip();
        if let Some(&j) = self.by_key.get(&key) {
            let u = &self.updates[j];
            let scale = u.val.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let same = u.idx == idx
                && u.val
                    .iter()
                    .zip(&val)
                    .all(|(a, b)| (a - b).abs() <= 1e-12 * scale);
            if !same {
                self.record_error(FactorError::Pattern(format!(
                    "update key {key} was given a different vector b"
                )));
                return;
            }
            if delta != 0.0 {
                // Same column b, a new term of C: C grows by bordering, its old rows stay.
                self.updates[j].delta += delta;
                self.terms.push((j, delta));
            }
            return;
        }
        if idx.is_empty() || delta == 0.0 {
            return;
        }
        self.by_key.insert(key, self.updates.len());
        self.terms.push((self.updates.len(), delta));
        self.updates.push(Update { idx, val, delta });
    }

    /// Solve the current matrix exactly; brings new columns up to date (sparse forward solves, bordering C); may refactor per policy (folding all updates into the matrix and clearing them). Errors when the updated matrix is singular (capacitance matrix singular, or refactor fails), never returns NaN/inf.
    pub fn solve(&mut self, r: &[f64]) -> Result<Vec<f64>, FactorError> {
        if let Some(e) = self.pending_error.take() {
            return Err(e);
        }
        let n = self.base.n;
        if r.len() != n {
            return Err(FactorError::Pattern(format!(
                "rhs has length {}, matrix has n = {n}",
                r.len()
            )));
        }
        if let Some(i) = r.iter().position(|v| !v.is_finite()) {
            return Err(FactorError::NonFinite(format!("rhs[{i}] is {}", r[i])));
        }
        let mut t = Instant::now();
        if !self.updates.is_empty() {
            let refactor = match self.policy {
                RefactorPolicy::Always => true,
                RefactorPolicy::LowRank { max_rank } => {
                    let cached = self.cached_f(r).is_some();
                    let (low, rent) = self.low_rank_estimate(cached);
                    let rent = rent.max(0.0);
                    let refactor_then_solve = refactor_cost(&self.factor);
                    let buy = refactor_then_solve - self.factor.solve_flops();
                    let k = self.low_rank_solves as f64;
                    let refactor = self.terms.len() > max_rank
                        || low > refactor_then_solve
                        || self.excess + rent > buy
                        || (k >= 1.0 && rent * k > buy + self.excess);
                    if !refactor {
                        self.excess += rent;
                        self.low_rank_solves += 1;
                    }
                    refactor
                }
            };
            self.profile.decide_s += lap(&mut t);
            if !refactor {
                match self.solve_low_rank(r) {
                    LowRankOutcome::Solved(x) => {
                        self.profile.solves += 1;
                        self.profile.low_rank_solves += 1;
                        return Ok(x);
                    }
                    LowRankOutcome::Fallback => self.profile.fallbacks += 1,
                }
                t = Instant::now();
            }
            let folded = self.refactor_now();
            self.profile.refactor_s += lap(&mut t);
            folded?;
        }
        let x = self.solve_direct(r)?;
        self.profile.solves += 1;
        Ok(x)
    }

    /// Where the time of the solves so far went (see [`SolveProfile`]).
    pub fn profile(&self) -> SolveProfile {
        self.profile.clone()
    }

    /// The current matrix A₀ + Σ δ b bᵀ assembled explicitly (for tests, and for refactoring).
    pub fn matrix(&self) -> SymMatrix {
        self.assemble()
    }

    /// Number of distinct update columns held.
    pub fn rank(&self) -> usize {
        self.updates.len()
    }

    /// Number of numeric factorizations done since construction (attempts, including failed ones).
    pub fn refactorizations(&self) -> u64 {
        self.profile.refactorizations
    }

    /// Fold all updates into the matrix and refactor now; on error the previous state is kept.
    pub fn force_refactor(&mut self) -> Result<(), FactorError> {
        self.refactor_now()
    }

    fn record_error(&mut self, e: FactorError) {
        if self.pending_error.is_none() {
            self.pending_error = Some(e);
        }
    }

    /// Flop model: the estimated cost of this low-rank solve, and its rent (what the held
    /// columns add to it: the cost minus the same solve with only its new columns; see docs/sparse-design.md, "When to refactor").
    fn low_rank_estimate(&self, f_cached: bool) -> (f64, f64) {
        let new = &self.updates[self.ready..];
        let bordered = self.cap.as_ref().map_or(0, CapLu::m);
        let m = self.terms.len();
        let (low, fresh) = low_rank_costs(&self.factor, new, &self.w, m, bordered, f_cached);
        (low, low - fresh)
    }

    /// L⁻¹ Pᵀ r from the cache when r is bit-for-bit the last right-hand side.
    fn cached_f(&self, r: &[f64]) -> Option<&Vec<f64>> {
        self.f_cache
            .as_ref()
            .and_then(|(cr, cf)| same_bits(cr, r).then_some(cf))
    }

    /// f = L⁻¹ Pᵀ r for this r: the cached one, or one forward solve when r
    /// is new (which is then cached, and Wᵀ D⁻¹ f of the held columns is
    /// recomputed too).  An associated function over the fields it needs, so
    /// the caller can keep f while it reads the factor.
    fn cached_forward<'c>(
        cache: &'c mut Option<(Vec<f64>, Vec<f64>)>,
        by_cache: &mut Vec<f64>,
        factor: &LdltFactor,
        r: &[f64],
    ) -> &'c [f64] {
        if !matches!(cache, Some((cr, _)) if same_bits(cr, r)) {
            *cache = None;
            by_cache.clear();
        }
        &cache
            .get_or_insert_with(|| (r.to_vec(), factor.forward(r)))
            .1
    }

    /// Fold the updates into the matrix and refactor; state unchanged on error.
    fn refactor_now(&mut self) -> Result<(), FactorError> {
        self.profile.refactorizations += 1;
        // Same pattern: the updates are folded into the base's values in
        // place (the same sums as into a copy) and the factorization is done
        // in place too, so neither a second matrix nor a second factor is
        // held.  If it fails, the folded entries get their old values back
        // and the previous base is factored again, which restores the
        // previous factor bit for bit.
        let mut vals = std::mem::take(&mut self.base.values);
        let (undo, extra) = Self::fold_into(&self.base, &self.updates, &mut vals);
        if extra.is_empty() {
            self.base.values = vals;
            if let Err(e) = self.factor.refactor_in_place(&self.base) {
                for &(p, v) in &undo {
                    self.base.values[p] = v;
                }
                self.factor.refactor_in_place(&self.base)?;
                return Err(e);
            }
        } else {
            let a = self.merge_extra(vals.clone(), extra);
            for &(p, v) in &undo {
                vals[p] = v;
            }
            self.base.values = vals;
            self.factor = LdltFactor::new(&a, self.factor.signs.clone())?;
            self.base_narrow = NarrowPattern::new(&a);
            self.base = a;
            self.pattern_extended = true;
        }
        self.history.clear();
        self.base_norm = self.factor.matrix_norm_inf();
        self.updates.clear();
        self.terms.clear();
        self.by_key.clear();
        self.w.clear();
        self.excess = 0.0;
        self.low_rank_solves = 0;
        self.ready = 0;
        self.g.clear();
        self.cap = None;
        self.f_cache = None;
        self.by_cache.clear();
        self.scales = None;
        Ok(())
    }

    /// Current A₀ + Σ δ b bᵀ, flushing cancelled entries to exact zeros (pattern extended if needed).
    fn assemble(&self) -> SymMatrix {
        let mut vals = Vec::new();
        let extra = self.fold_values(&mut vals);
        self.merge_extra(vals, extra)
    }

    /// The base values with the updates folded in, into `vals`; returns the
    /// updated entries outside the base pattern, keyed (column, row), with
    /// their sums and sums of absolute values (flushed when merged).
    fn fold_values(&self, vals: &mut Vec<f64>) -> ExtraEntries {
        vals.clear();
        vals.extend_from_slice(&self.base.values);
        Self::fold_into(&self.base, &self.updates, vals).1
    }

    /// Fold the updates into `vals`, which holds the values of `base`'s
    /// pattern (`base.values` itself may be taken out): returns the entries
    /// changed, with their values before (to undo the fold), and the updated
    /// entries outside the base pattern as [`LowRankSolver::fold_values`].
    fn fold_into(
        base: &SymMatrix,
        updates: &[Update],
        vals: &mut [f64],
    ) -> (Vec<(usize, f64)>, ExtraEntries) {
        let mut touched: BTreeMap<usize, (f64, f64)> = BTreeMap::new();
        let mut extra: ExtraEntries = BTreeMap::new();
        for u in updates {
            if u.delta == 0.0 {
                continue;
            }
            for a in 0..u.idx.len() {
                for c in a..u.idx.len() {
                    let (i, j) = (u.idx[a], u.idx[c]);
                    let t = u.delta * u.val[a] * u.val[c];
                    match base.index_of(i, j) {
                        Some(p) => {
                            let e = touched.entry(p).or_insert((vals[p], vals[p].abs()));
                            vals[p] += t;
                            e.1 += t.abs();
                        }
                        None => {
                            let e = extra.entry((j, i)).or_insert((0.0, 0.0));
                            e.0 += t;
                            e.1 += t.abs();
                        }
                    }
                }
            }
        }
        let mut undo = Vec::with_capacity(touched.len());
        for (&p, &(old, abs)) in &touched {
            if vals[p].abs() <= FLUSH_RTOL * abs {
                vals[p] = 0.0;
            }
            undo.push((p, old));
        }
        (undo, extra)
    }

    /// The matrix with folded values `vals` on the base pattern plus the
    /// out-of-pattern entries `extra` (from [`LowRankSolver::fold_values`]).
    fn merge_extra(&self, vals: Vec<f64>, extra: ExtraEntries) -> SymMatrix {
        let base = &self.base;
        if extra.is_empty() {
            return SymMatrix {
                n: base.n,
                col_ptr: base.col_ptr.clone(),
                row_idx: base.row_idx.clone(),
                values: vals,
            };
        }
        // Merge the out-of-pattern entries column by column (both lists sorted by row).
        let n = base.n;
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::with_capacity(base.row_idx.len() + extra.len());
        let mut values = Vec::with_capacity(base.row_idx.len() + extra.len());
        col_ptr.push(0);
        let mut ex = extra.into_iter().peekable();
        for c in 0..n {
            let mut p = base.col_ptr[c] as usize;
            let end = base.col_ptr[c + 1] as usize;
            loop {
                let next_extra = match ex.peek() {
                    Some(&((ec, er), _)) if ec == c => Some(er),
                    _ => None,
                };
                match (p < end, next_extra) {
                    (true, Some(er)) if er < base.row_idx[p] as usize => {
                        if let Some((_, (v, abs))) = ex.next() {
                            row_idx.push(index(er));
                            values.push(if v.abs() <= FLUSH_RTOL * abs { 0.0 } else { v });
                        }
                    }
                    (true, _) => {
                        row_idx.push(base.row_idx[p]);
                        values.push(vals[p]);
                        p += 1;
                    }
                    (false, Some(er)) => {
                        if let Some((_, (v, abs))) = ex.next() {
                            row_idx.push(index(er));
                            values.push(if v.abs() <= FLUSH_RTOL * abs { 0.0 } else { v });
                        }
                    }
                    (false, None) => break,
                }
            }
            col_ptr.push(index(row_idx.len()));
        }
        SymMatrix {
            n,
            col_ptr,
            row_idx,
            values,
        }
    }

    /// y = A x for the current matrix, A₀x + Σ δ_j b_j (b_jᵀ x).
    fn apply_current(&self, x: &[f64], y: &mut [f64]) {
        self.base_narrow.mul_vec(&self.base, x, y);
        for u in &self.updates {
            if u.delta == 0.0 {
                continue;
            }
            let s = u.delta * u.dot(x);
            for (&i, &v) in u.idx.iter().zip(&u.val) {
                y[i] += s * v;
            }
        }
    }

    /// Upper bound of ‖A‖∞ for the current matrix.
    fn current_norm_bound(&self) -> f64 {
        let mut a = self.base_norm;
        for u in &self.updates {
            let inf = u.val.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let one: f64 = u.val.iter().map(|v| v.abs()).sum();
            a += u.delta.abs() * inf * one;
        }
        a
    }

    /// Normwise backward error of x (NaN when x or its residual is not
    /// finite); `res` receives the residual r − A x.
    fn backward_error(&self, r: &[f64], x: &[f64], anorm: f64, res: &mut Vec<f64>) -> f64 {
        res.resize(r.len(), 0.0);
        self.apply_current(x, res);
        // ‖r − A x‖∞, ‖x‖∞ and ‖r‖∞ in one pass.
        let mut norms = MaxAbs4::default();
        let mut finite = true;
        for ((ri, &bi), &xi) in res.iter_mut().zip(r).zip(x) {
            *ri = bi - *ri;
            finite &= ri.is_finite() && xi.is_finite();
            norms.add([*ri, xi, bi]);
        }
        if !finite {
            return f64::NAN;
        }
        let [rn, xn, bn] = norms.finish();
        let denom = anorm * xn + bn;
        if denom > 0.0 { rn / denom } else { rn }
    }

    /// Iterative refinement with the approximate inverse `inv`; returns the
    /// final backward error, with the residual of the final x in `res[0]`.
    fn refine(
        &mut self,
        r: &[f64],
        x: &mut [f64],
        inv: impl Fn(&Self, &[f64]) -> Vec<f64>,
        res: &mut [Vec<f64>; 2],
    ) -> f64 {
        let anorm = self.current_norm_bound();
        let mut eta = self.backward_error(r, x, anorm, &mut res[0]);
        for _ in 0..MAX_REFINE {
            if eta <= REFINE_ETA || !eta.is_finite() {
                break;
            }
            self.profile.refinement_steps += 1;
            let dx = inv(self, &res[0]);
            let trial: Vec<f64> = x.iter().zip(&dx).map(|(a, d)| a + d).collect();
            let e2 = self.backward_error(r, &trial, anorm, &mut res[1]);
            if e2.partial_cmp(&eta) != Some(std::cmp::Ordering::Less) {
                break;
            }
            x.copy_from_slice(&trial);
            eta = e2;
            res.swap(0, 1);
        }
        eta
    }

    /// Solve with the factor only (no updates held), by the crate's own two
    /// halves: the forward half f stays cached, so the cascade's next
    /// iteration (same r, new columns) needs only its backward half.
    fn solve_direct(&mut self, r: &[f64]) -> Result<Vec<f64>, FactorError> {
        let mut t = Instant::now();
        let f = Self::cached_forward(&mut self.f_cache, &mut self.by_cache, &self.factor, r);
        self.profile.forward_s += lap(&mut t);
        let mut x = self.factor.solve_from_forward(&WStore::default(), &[], f);
        self.profile.backward_s += lap(&mut t);
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Err(FactorError::NonFinite(format!(
                "solution entry {i} is {}",
                x[i]
            )));
        }
        let mut res = std::mem::take(&mut self.res_bufs);
        let eta = self.refine(r, &mut x, |s, b| s.factor.solve_by_halves(b), &mut res);
        self.res_bufs = res;
        self.profile.check_s += lap(&mut t);
        if !accepted(eta) {
            // The residual of this x, left by `refine`.
            let worst = self.res_bufs[0]
                .iter()
                .enumerate()
                .fold((0, 0.0f64), |(bi, bv), (i, v)| {
                    if v.abs() > bv { (i, v.abs()) } else { (bi, bv) }
                })
                .0;
            return Err(FactorError::Singular {
                pivot: worst,
                value: eta,
            });
        }
        Ok(x)
    }

    /// Bring W, G, the LU of C and the cached f = L⁻¹ Pᵀ r (kept across a
    /// cascade) up to date; false when C is (numerically) singular.
    fn prepare_low_rank(&mut self, r: &[f64]) -> bool {
        self.history.push(LowRankOp::Prepare);
        let mut t = Instant::now();
        self.prepare_columns();
        let f = Self::cached_forward(&mut self.f_cache, &mut self.by_cache, &self.factor, r);
        let more = self.factor.w_dots(&self.w, f, self.by_cache.len());
        self.by_cache.extend(more);
        self.profile.forward_s += lap(&mut t);
        // det(A₀ + B S Bᵀ) = det(A₀)·det(C) (matrix determinant lemma): with a
        // verified sign pattern, det(C) < 0 means an odd number of eigenvalues
        // crossed zero, i.e. the inertia is wrong; the refactorization reports it.
        let inertia_lost =
            self.factor.signs.is_some() && self.cap.as_ref().is_some_and(|c| c.det_sign < 0.0);
        if inertia_lost {
            return false;
        }
        self.cap.is_some()
    }

    /// The right-hand-side-free part of [`LowRankSolver::prepare_low_rank`]:
    /// the new columns of W and rows of G, and the bordered LU of C.
    fn prepare_columns(&mut self) {
        let m = self.updates.len();
        let old = self.ready;
        let mut t = Instant::now();
        if m > old {
            let cols: Vec<(&[usize], &[f64])> = self.updates[old..]
                .iter()
                .map(|u| (&u.idx[..], &u.val[..]))
                .collect();
            self.factor.forward_sparse(&cols, &mut self.w);
            self.profile.new_columns += (m - old) as u64;
            self.profile.columns_s += lap(&mut t);
            let rows = self.factor.gram_rows(&self.w, old);
            for (j, g) in self.g.iter_mut().enumerate() {
                g.extend(rows.iter().map(|row| row[j]));
            }
            self.g.extend(rows);
            self.ready = m;
            self.profile.gram_s += lap(&mut t);
        }
        let mut cap = self.cap.take().unwrap_or_else(CapLu::empty);
        let (terms, g) = (&self.terms, &self.g);
        // C = I + S Eᵀ G E, E selecting the distinct column of each term.
        let c = |i: usize, k: usize| {
            let ((a, d), (b, _)) = (terms[i], terms[k]);
            d * g[a][b] + if i == k { 1.0 } else { 0.0 }
        };
        if cap.extend(terms.len() - cap.m(), c) {
            self.cap = Some(cap);
        }
        self.profile.capacitance_s += lap(&mut t);
    }

    /// x = A₀⁻¹ (r − B t) with C t = S Bᵀ A₀⁻¹ r, for f = L⁻¹ Pᵀ r and
    /// `by` = Bᵀ A₀⁻¹ r = Wᵀ D⁻¹ f: x = P L⁻ᵀ D⁻¹ (f − W t) is one backward
    /// solve (requires `prepare_low_rank` to have succeeded).
    fn woodbury_finish(&self, f: &[f64], by: &[f64]) -> Vec<f64> {
        self.factor
            .solve_from_forward(&self.w, &self.woodbury_weights(by), f)
    }

    /// The weights t of the distinct columns in x = A₀⁻¹ (r − B t), from the
    /// solve with C for `by` = Bᵀ A₀⁻¹ r (each column's terms summed).
    fn woodbury_weights(&self, by: &[f64]) -> Vec<f64> {
        let mut t = vec![0.0; self.updates.len()];
        if let Some(cap) = &self.cap {
            let rhs: Vec<f64> = self.terms.iter().map(|&(j, d)| d * by[j]).collect();
            for (&(j, _), tk) in self.terms.iter().zip(cap.solve(&rhs)) {
                t[j] += tk;
            }
        }
        t
    }

    /// The certificate of a Woodbury solution x = P L⁻ᵀ D⁻¹ (f − W t) (see
    /// docs/sparse-design.md, "Certified acceptance"): (the low-rank part of its
    /// backward error, computed; an upper bound of its whole backward error).
    /// Both are relative to ‖A‖∞‖x‖∞ + ‖r‖∞ as η is; a bound that cannot be
    /// formed (non-finite x, zero scale) is +∞.
    #[inline(never)] // a phase of its own in `benches/lattice-counts.sh`
    fn certificate(
        &self,
        r: &[f64],
        x: &[f64],
        t: &[f64],
        f: &[f64],
        sc: FactorScales,
    ) -> (f64, f64) {
        let u = f64::EPSILON / 2.0;
        // γ_m = m u / (1 − m u), the relative error of a sum of m terms in any order.
        let gamma = |m: usize| {
            let mu = m as f64 * u;
            if mu < 0.5 {
                mu / (1.0 - mu)
            } else {
                f64::INFINITY
            }
        };
        let fac = &self.factor;
        let k = self.updates.len();
        // Every held column needs its weight and its ‖w_j‖∞ (a zip would drop the rest silently).
        if t.len() != k || self.w.col_max.len() != k {
            return (f64::INFINITY, f64::INFINITY);
        }
        let (Some(xn), Some(rn), Some(fnorm)) = (max_abs(x), max_abs(r), max_abs(f)) else {
            return (f64::INFINITY, f64::INFINITY);
        };
        // Low-rank part Σ_j b_j c_j, c_j = t_j − δ_j b_jᵀ x (eq. LR1), each c_j
        // with the rounding of its own evaluation added (p_j + 2 terms).
        let mut low_rank = 0.0;
        let mut s = fnorm;
        for ((upd, &tj), &wj) in self.updates.iter().zip(t).zip(&self.w.col_max) {
            let (mut dot, mut abs_dot) = (0.0, 0.0);
            for (&i, &v) in upd.idx.iter().zip(&upd.val) {
                dot += v * x[i];
                abs_dot += (v * x[i]).abs();
            }
            let c = tj - upd.delta * dot;
            let c_err = gamma(upd.idx.len() + 2) * (tj.abs() + (upd.delta * abs_dot).abs());
            let b_inf = upd.val.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            low_rank += b_inf * (c.abs() + c_err);
            s += wj * tj.abs();
        }
        // Triangular part (eq. LR2): the forward solves of f and W (rows of at
        // most max_row_count terms), f − W t (k + 1 terms), D⁻¹ (two roundings),
        // the backward solve (columns of max_col_count terms) and the
        // factorization itself (entries of at most max_row_count + 3 roundings).
        let triangular = sc.l_inf * (gamma(fac.max_row_count) + gamma(k + 1) + gamma(3)) * s
            + (gamma(fac.max_col_count) + gamma(fac.max_row_count + 3)) * sc.ldl_inf * xn;
        let denom = self.current_norm_bound() * xn + rn;
        if !(denom > 0.0 && denom.is_finite()) {
            return (f64::INFINITY, f64::INFINITY);
        }
        // Twice the sum: the bound's own evaluation rounds too (relatively by ≪ 1).
        let bound = 2.0 * (low_rank + triangular) / denom;
        if bound.is_finite() {
            (low_rank / denom, bound)
        } else {
            (f64::INFINITY, f64::INFINITY)
        }
    }

    /// x = A⁻¹ b by Woodbury (requires `prepare_low_rank` to have succeeded).
    fn woodbury_apply(&self, b: &[f64]) -> Vec<f64> {
        let f = self.factor.forward(b);
        self.woodbury_finish(&f, &self.factor.w_dots(&self.w, &f, 0))
    }

    fn solve_low_rank(&mut self, r: &[f64]) -> LowRankOutcome {
        if !self.prepare_low_rank(r) {
            return LowRankOutcome::Fallback;
        }
        let mut t = Instant::now();
        let Some((_, f)) = &self.f_cache else {
            return LowRankOutcome::Fallback;
        };
        let tw = self.woodbury_weights(&self.by_cache);
        let mut x = self.factor.solve_from_forward(&self.w, &tw, f);
        self.profile.backward_s += lap(&mut t);
        if self.certify {
            let sc = *self
                .scales
                .get_or_insert_with(|| self.factor.error_scales());
            let (low_rank, bound) = self.certificate(r, &x, &tw, f, sc);
            self.profile.check_s += lap(&mut t);
            if low_rank <= REFINE_ETA && bound <= ACCEPT_ETA {
                self.profile.certified += 1;
                self.profile.certified_bound_max = self.profile.certified_bound_max.max(bound);
                return LowRankOutcome::Solved(x);
            }
        }
        // A non-finite x has a NaN backward error, which is never accepted.
        let mut res = std::mem::take(&mut self.res_bufs);
        let eta = self.refine(r, &mut x, |s, b| s.woodbury_apply(b), &mut res);
        self.res_bufs = res;
        self.profile.check_s += lap(&mut t);
        if !accepted(eta) {
            return LowRankOutcome::Fallback;
        }
        LowRankOutcome::Solved(x)
    }
}

/// True when a backward error is acceptable (false for NaN).
fn accepted(eta: f64) -> bool {
    eta.is_finite() && eta <= ACCEPT_ETA
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::sparse::TripletBuilder;
    use crate::numerics::sparse::testing::*;
    use faer::sparse::linalg::SupernodalThreshold;
    use rand::{RngExt, SeedableRng};
    use rand_pcg::Pcg64;

    /// Run a cascade of `iters` iterations on `lat`; returns all solutions.
    /// Each iteration damages 1–5 trusses (δ = −0.1 k, or removal δ = −k with
    /// probability 0.1; 40% of picks come from a small "hot" set so keys repeat),
    /// then solves with a fresh random rhs.  If `check`, every solution is
    /// compared with a fresh factorization of `matrix()`.
    fn cascade(
        lat: &Lattice,
        policy: RefactorPolicy,
        iters: usize,
        seed: u64,
        check: bool,
    ) -> (Vec<Vec<f64>>, u64, f64, u64) {
        let mut rng = Pcg64::seed_from_u64(seed);
        let mut trusses = lat.trusses.clone();
        let mut s = LowRankSolver::new(lat.a.clone(), Some(lat.signs.clone()), policy).unwrap();
        let hot: Vec<usize> = (0..8).map(|_| rng.random_range(0..trusses.len())).collect();
        let n = lat.a.n();
        let mut out = Vec::new();
        let mut worst = 0.0f64;
        let mut changed = 0u64;
        let (mut removals, mut repeats, mut max_rank_seen) = (0usize, 0usize, 0usize);
        let mut seen = std::collections::HashSet::new();
        let mut certified_bounds = Vec::new();
        for it in 0..iters {
            let k_new = rng.random_range(1..=5usize);
            let mut any = false;
            for _ in 0..k_new {
                let t = if rng.random::<f64>() < 0.4 {
                    hot[rng.random_range(0..hot.len())]
                } else {
                    rng.random_range(0..trusses.len())
                };
                let k = trusses[t].k;
                if k == 0.0 {
                    continue;
                }
                let delta = if rng.random::<f64>() < 0.1 {
                    -k
                } else {
                    -0.1 * k
                };
                trusses[t].k = if delta == -k { 0.0 } else { k + delta };
                removals += usize::from(delta == -k);
                repeats += usize::from(!seen.insert(t));
                s.add_rank_one(t as u64, &trusses[t].b, delta);
                any = true;
            }
            changed += u64::from(any);
            let r = random_vec(&mut rng, n);
            max_rank_seen = max_rank_seen.max(s.rank());
            let low_rank_before = s.profile.low_rank_solves;
            let x = s.solve(&r).unwrap();
            assert!(x.iter().all(|v| v.is_finite()));
            if check && s.profile.low_rank_solves > low_rank_before {
                // The certificate bounds the backward error it stands for.
                let (lr, bound) = certificate_of(&s, &r, &x);
                let mut res = Vec::new();
                let eta = s.backward_error(&r, &x, s.current_norm_bound(), &mut res);
                assert!(
                    eta <= bound && lr <= bound,
                    "iteration {it}: η {eta:e}, bound {bound:e}"
                );
                certified_bounds.push(bound);
            }
            if check {
                let m = s.matrix();
                let f = LdltFactor::new(&m, Some(lat.signs.clone())).unwrap();
                let mut xf = r.clone();
                f.solve_in_place(&mut xf);
                let d = rel_diff(&x, &xf);
                let res = rel_residual(&m, &x, &r);
                worst = worst.max(d);
                // K̃ stays ≥ 0.05 I and cH ≥ 0.1 I, so cond(A) is modest (~1e3):
                // two correct solves agree to ~1e-13; 1e-9 is the required bound.
                assert!(d <= 1e-9, "iteration {it}: relative difference {d:e}");
                assert!(res <= 1e-10, "iteration {it}: relative residual {res:e}");
            }
            out.push(x);
        }
        // The profile counts what happened (its clock readings only add up).
        let p = s.profile();
        assert_eq!(p.solves, iters as u64);
        assert_eq!(p.refactorizations, s.refactorizations());
        assert!(p.low_rank_solves + p.refactorizations >= changed);
        assert!(p.phases().iter().all(|&(_, t)| t.is_finite() && t >= 0.0));
        if policy == RefactorPolicy::Always {
            assert_eq!((p.low_rank_solves, p.new_columns), (0, 0));
            assert_eq!(p.refactorizations, changed);
        } else {
            assert!(p.low_rank_solves > 0 && p.new_columns > 0);
        }
        if check {
            let worst_bound = certified_bounds.iter().fold(0.0f64, |m, &b| m.max(b));
            eprintln!(
                "cascade {policy:?}: {removals} removals, {repeats} repeated keys, \
                 max rank {max_rank_seen}, {} refactorizations, worst diff {worst:e}, \
                 {} certified of {} low-rank solves, worst bound {worst_bound:e}",
                s.refactorizations(),
                p.certified,
                p.low_rank_solves,
            );
            // The bound is not vacuous here: every low-rank solve was accepted on it.
            assert_eq!(p.certified, p.low_rank_solves);
            assert_eq!(certified_bounds.len() as u64, p.low_rank_solves);
            assert!(p.certified == 0 || p.certified_bound_max == worst_bound);
        }
        (out, s.refactorizations(), worst, changed)
    }

    #[test]
    fn sparse_woodbury_path_matches_fresh_factorization() {
        // The low-rank path (sparse forward solves, G = Wᵀ D⁻¹ W, one backward
        // solve) against a fresh factorization of the updated matrix, on every
        // iteration of a cascade with several new columns per iteration, repeated
        // keys, removals and groundings, for both faer kernels, with the right-hand
        // side repeated within a "tick" (the cached L⁻¹ Pᵀ r) and changed between.
        let lat = lattice(16, 16, 24, None);
        let n = lat.a.n();
        for th in [
            SupernodalThreshold::FORCE_SIMPLICIAL,
            SupernodalThreshold::FORCE_SUPERNODAL,
        ] {
            let f = LdltFactor::new_with(&lat.a, Some(lat.signs.clone()), th).unwrap();
            let mut s = LowRankSolver::from_factor(
                lat.a.clone(),
                f,
                RefactorPolicy::LowRank { max_rank: 1000 },
            );
            let mut rng = Pcg64::seed_from_u64(25);
            let mut trusses = lat.trusses.clone();
            let mut r = random_vec(&mut rng, n);
            let mut worst = 0.0f64;
            let mut low_rank_solves = 0;
            for it in 0..24 {
                if it % 6 == 0 {
                    r = random_vec(&mut rng, n);
                }
                for _ in 0..rng.random_range(1..=12usize) {
                    let t = rng.random_range(0..trusses.len() / 4);
                    let k = trusses[t].k;
                    if k == 0.0 {
                        continue;
                    }
                    let delta = if rng.random::<f64>() < 0.1 {
                        -k
                    } else {
                        -0.1 * k
                    };
                    trusses[t].k = if delta == -k { 0.0 } else { k + delta };
                    s.add_rank_one(t as u64, &trusses[t].b, delta);
                }
                if it % 5 == 3 {
                    let i = rng.random_range(0..lat.n_u);
                    s.add_rank_one(1_000_000 + i as u64, &[(i, 1.0)], 0.3);
                }
                let x = s.solve(&r).unwrap();
                low_rank_solves += usize::from(s.rank() > 0);
                let m = s.matrix();
                let fresh = LdltFactor::new(&m, Some(lat.signs.clone())).unwrap();
                let mut xf = r.clone();
                fresh.solve_in_place(&mut xf);
                let d = rel_diff(&x, &xf);
                worst = worst.max(d);
                assert!(d <= 1e-9, "iteration {it}: relative difference {d:e}");
            }
            eprintln!(
                "{th:?}: {low_rank_solves} low-rank solves, {} refactorizations, worst diff {worst:e}",
                s.refactorizations()
            );
            assert!(low_rank_solves >= 16, "the low-rank path was used");
        }
    }

    /// The certificate of the low-rank solution `x` just returned by `s` for `r`
    /// (f, C and the scales are still those of that solve).
    fn certificate_of(s: &LowRankSolver, r: &[f64], x: &[f64]) -> (f64, f64) {
        let (_, f) = s.f_cache.as_ref().expect("a low-rank solve caches f");
        let t = s.woodbury_weights(&s.by_cache);
        s.certificate(r, x, &t, f, s.scales.expect("scales of the factor"))
    }

    #[test]
    fn certified_acceptance_changes_no_bit() {
        // Accepting on the certificate skips only the residual: where the full
        // check would not refine, x is the same to the bit.
        let lat = lattice(24, 24, 9, None);
        let mut rng = Pcg64::seed_from_u64(4);
        let mut trusses = lat.trusses.clone();
        let policy = RefactorPolicy::LowRank { max_rank: 64 };
        let new = || LowRankSolver::new(lat.a.clone(), Some(lat.signs.clone()), policy).unwrap();
        let (mut on, mut off) = (new(), new());
        off.certify = false;
        let r = random_vec(&mut rng, lat.a.n());
        for it in 0..25 {
            for _ in 0..rng.random_range(1..=4usize) {
                let t = rng.random_range(0..trusses.len());
                let delta = -0.1 * trusses[t].k;
                trusses[t].k += delta;
                on.add_rank_one(t as u64, &trusses[t].b, delta);
                off.add_rank_one(t as u64, &trusses[t].b, delta);
            }
            let (a, b) = (on.solve(&r).unwrap(), off.solve(&r).unwrap());
            assert!(
                same_bits(&a, &b),
                "iteration {it}: certified and checked solutions differ"
            );
        }
        let (p, q) = (on.profile(), off.profile());
        assert!(p.certified > 0 && p.certified == p.low_rank_solves);
        assert_eq!((q.certified, q.refinement_steps), (0, 0));
        assert_eq!(p.refactorizations, q.refactorizations);
    }

    #[test]
    fn certificate_catches_a_wrong_capacitance_solution() {
        // x built from weights t perturbed by 10⁻⁸ (as a bad solve with C would
        // give) has a backward error far above 10⁻¹⁴; the certificate's
        // computed low-rank part sees it, and its bound still bounds η.
        let lat = lattice(16, 16, 2, None);
        let mut s = LowRankSolver::new(
            lat.a.clone(),
            Some(lat.signs.clone()),
            RefactorPolicy::LowRank { max_rank: 64 },
        )
        .unwrap();
        let mut rng = Pcg64::seed_from_u64(8);
        for t in [3usize, 40, 41, 97] {
            s.add_rank_one(t as u64, &lat.trusses[t].b, -0.5 * lat.trusses[t].k);
        }
        let r = random_vec(&mut rng, lat.a.n());
        let x = s.solve(&r).unwrap();
        assert_eq!(s.profile().certified, 1);
        let (lr, bound) = certificate_of(&s, &r, &x);
        assert!(lr <= REFINE_ETA && bound <= ACCEPT_ETA);
        let (_, f) = s.f_cache.as_ref().unwrap();
        let mut t = s.woodbury_weights(&s.by_cache);
        for v in &mut t {
            *v *= 1.0 + 1e-8;
        }
        let bad = s.factor.solve_from_forward(&s.w, &t, f);
        let sc = s.scales.unwrap();
        let (lr_bad, bound_bad) = s.certificate(&r, &bad, &t, f, sc);
        let eta_bad = s.backward_error(&r, &bad, s.current_norm_bound(), &mut Vec::new());
        assert!(
            eta_bad > 1e3 * REFINE_ETA,
            "the perturbation matters: η {eta_bad:e}"
        );
        assert!(
            lr_bad > REFINE_ETA && eta_bad <= bound_bad,
            "lr {lr_bad:e}, η {eta_bad:e}, bound {bound_bad:e}"
        );
        // The computed part carries the residual (it bounds ‖Σ b_j c_j‖∞ by Σ ‖b_j‖∞|c_j|).
        assert!(
            lr_bad >= 0.5 * eta_bad,
            "lr {lr_bad:e} against η {eta_bad:e}"
        );
        // A non-finite entry anywhere (here one no update column touches) is never certified.
        let t = s.woodbury_weights(&s.by_cache);
        let untouched = (0..x.len())
            .find(|i| s.updates.iter().all(|u| !u.idx.contains(i)))
            .unwrap();
        let mut nan = x.clone();
        nan[untouched] = f64::NAN;
        assert_eq!(s.certificate(&r, &nan, &t, f, sc).1, f64::INFINITY);
    }

    #[test]
    fn low_rank_matches_fresh_factorization() {
        let lat = lattice(30, 30, 5, None);
        let (_, refac_lr, worst_lr, changed) =
            cascade(&lat, RefactorPolicy::LowRank { max_rank: 64 }, 30, 11, true);
        let (_, refac_al, worst_al, _) = cascade(&lat, RefactorPolicy::Always, 30, 11, true);
        eprintln!(
            "cascade: LowRank refactorizations={refac_lr} worst diff={worst_lr:e}; \
             Always refactorizations={refac_al} worst diff={worst_al:e}"
        );
        // Always refactors once per iteration that changed the matrix.
        assert_eq!(refac_al, changed);
        assert!(refac_lr < refac_al);
        // Small max_rank forces refactorizations but stays exact.
        let (_, refac_small, worst_small, _) =
            cascade(&lat, RefactorPolicy::LowRank { max_rank: 6 }, 30, 11, true);
        eprintln!("cascade max_rank=6: refactorizations={refac_small} worst diff={worst_small:e}");
        assert!(refac_small > refac_lr);
    }

    #[test]
    fn repeated_key_and_grounding() {
        let lat = lattice(30, 30, 6, None);
        let n = lat.a.n();
        let mut s = LowRankSolver::new(
            lat.a.clone(),
            Some(lat.signs.clone()),
            RefactorPolicy::LowRank { max_rank: 64 },
        )
        .unwrap();
        let t = &lat.trusses[17];
        s.add_rank_one(17, &t.b, -0.1 * t.k);
        s.add_rank_one(17, &t.b, -0.2 * t.k);
        assert_eq!(s.rank(), 1, "same key: no new column");
        // Grounding: δ > 0 on a single DOF, b = e_i (duplicate index entries summed).
        s.add_rank_one(1000, &[(3, 0.5), (3, 0.5)], 10.0);
        assert_eq!(s.rank(), 2);
        let mut rng = Pcg64::seed_from_u64(2);
        let r = random_vec(&mut rng, n);
        let x = s.solve(&r).unwrap();
        let m = s.matrix();
        let expect_diag = lat.a.get(3, 3) + 10.0;
        assert!((m.get(3, 3) - expect_diag).abs() <= 1e-14 * expect_diag);
        let (i, j) = (t.b[0].0, t.b[2].0);
        let expect = lat.a.get(i, j) - 0.3 * t.k * t.b[0].1 * t.b[2].1;
        assert!((m.get(i, j) - expect).abs() <= 1e-14);
        assert!(rel_residual(&m, &x, &r) <= 1e-12);
        // Weight back to exactly zero: the column stays, acting as nothing.
        s.add_rank_one(1000, &[(3, 1.0)], -10.0);
        let x2 = s.solve(&r).unwrap();
        assert!(rel_residual(&s.matrix(), &x2, &r) <= 1e-12);
        assert_eq!(s.refactorizations(), 0);
        // force_refactor folds everything.
        s.force_refactor().unwrap();
        assert_eq!(s.rank(), 0);
        assert_eq!(s.refactorizations(), 1);
        let x3 = s.solve(&r).unwrap();
        assert!(rel_diff(&x3, &x2) <= 1e-12);
    }

    #[test]
    fn update_outside_pattern_extends_it() {
        let lat = lattice(6, 6, 8, None);
        let n = lat.a.n();
        for policy in [
            RefactorPolicy::Always,
            RefactorPolicy::LowRank { max_rank: 8 },
        ] {
            let mut s = LowRankSolver::new(lat.a.clone(), Some(lat.signs.clone()), policy).unwrap();
            // A "truss" between node 0 and node 35 (not coupled in the pattern).
            let b = [(0, -0.6), (1, -0.8), (70, 0.6), (71, 0.8)];
            s.add_rank_one(99, &b, 0.7);
            let mut rng = Pcg64::seed_from_u64(9);
            let r = random_vec(&mut rng, n);
            let x = s.solve(&r).unwrap();
            let m = s.matrix();
            assert!(!m.same_pattern(&lat.a));
            assert!((m.get(0, 70) - (-0.7 * 0.36)).abs() <= 1e-15);
            assert!(rel_residual(&m, &x, &r) <= 1e-12);
            s.force_refactor().unwrap();
            let x2 = s.solve(&r).unwrap();
            assert!(rel_diff(&x2, &x) <= 1e-12);
        }
    }

    #[test]
    fn removal_making_matrix_singular_is_an_error() {
        // Node 465 (interior) has no diagonal shift and no Q coupling: removing its trusses
        // isolates its two DOFs, the matrix becomes exactly singular.
        let bare = 465;
        let lat = lattice(30, 30, 10, Some(bare));
        let n = lat.a.n();
        let incident: Vec<usize> = (0..lat.trusses.len())
            .filter(|&t| lat.trusses[t].b.iter().any(|&(i, _)| i / 2 == bare))
            .collect();
        assert_eq!(incident.len(), 8);
        for policy in [
            RefactorPolicy::Always,
            RefactorPolicy::LowRank { max_rank: 64 },
        ] {
            let mut s = LowRankSolver::new(lat.a.clone(), Some(lat.signs.clone()), policy).unwrap();
            let mut rng = Pcg64::seed_from_u64(5);
            let r = random_vec(&mut rng, n);
            // First damage (no removal) is fine.
            for &t in &incident {
                s.add_rank_one(t as u64, &lat.trusses[t].b, -0.5 * lat.trusses[t].k);
            }
            assert!(s.solve(&r).is_ok());
            let low_rank = matches!(policy, RefactorPolicy::LowRank { .. });
            // LowRank: the cost model keeps the Woodbury path for this size.
            assert_eq!(s.refactorizations(), if low_rank { 0 } else { 1 });
            // Remove the remaining half of every incident truss.
            for &t in &incident {
                s.add_rank_one(t as u64, &lat.trusses[t].b, -0.5 * lat.trusses[t].k);
            }
            let e = s.solve(&r);
            eprintln!("{policy:?}: singular removal -> {e:?}");
            match e {
                Err(FactorError::Singular { pivot, .. }) => assert!(pivot / 2 == bare),
                other => panic!("expected Singular, got {other:?}"),
            }
            // LowRank: the singular capacitance sent it to one (failing) refactorization.
            assert_eq!(s.refactorizations(), if low_rank { 1 } else { 2 });
            // Still singular when only one truss comes back (the node keeps a
            // zero-stiffness direction).
            let t = incident[0];
            s.add_rank_one(t as u64, &lat.trusses[t].b, 0.5 * lat.trusses[t].k);
            assert!(matches!(s.solve(&r), Err(FactorError::Singular { .. })));
            // The state is kept: restoring all trusses partially makes it regular again.
            for &t in &incident[1..] {
                s.add_rank_one(t as u64, &lat.trusses[t].b, 0.25 * lat.trusses[t].k);
            }
            let x = s.solve(&r).unwrap();
            assert!(rel_residual(&s.matrix(), &x, &r) <= 1e-10);
        }
    }

    #[test]
    fn lost_inertia_is_reported_by_both_policies() {
        // A strongly negative "grounding" on u-DOF 100 makes K̃ indefinite while
        // the matrix stays nonsingular: with signs, both policies must refuse
        // (WrongInertia, or Singular if a pivot lands on zero); without signs both
        // return the (valid) solution.
        let lat = lattice(30, 30, 16, None);
        let n = lat.a.n();
        let mut rng = Pcg64::seed_from_u64(8);
        let r = random_vec(&mut rng, n);
        let delta = -3.0 * lat.a.get(100, 100);
        for signs in [Some(lat.signs.clone()), None] {
            for policy in [
                RefactorPolicy::Always,
                RefactorPolicy::LowRank { max_rank: 64 },
            ] {
                let mut s = LowRankSolver::new(lat.a.clone(), signs.clone(), policy).unwrap();
                s.add_rank_one(1, &[(100, 1.0)], delta);
                let res = s.solve(&r);
                eprintln!(
                    "signs={} {policy:?}: {res:?}",
                    signs.is_some(),
                    res = res.as_ref().err()
                );
                if signs.is_some() {
                    assert!(matches!(
                        res,
                        Err(FactorError::WrongInertia { .. } | FactorError::Singular { .. })
                    ));
                } else {
                    let x = res.unwrap();
                    assert!(rel_residual(&s.matrix(), &x, &r) <= 1e-10);
                }
            }
        }
    }

    #[test]
    fn invalid_updates_are_reported() {
        let lat = lattice(5, 5, 12, None);
        let n = lat.a.n();
        let mut s = LowRankSolver::new(
            lat.a.clone(),
            Some(lat.signs.clone()),
            RefactorPolicy::LowRank { max_rank: 16 },
        )
        .unwrap();
        let r = vec![1.0; n];
        s.add_rank_one(1, &[(n + 3, 1.0)], -1.0);
        assert!(matches!(s.solve(&r), Err(FactorError::Pattern(_))));
        assert!(s.solve(&r).is_ok(), "error reported once, update discarded");
        s.add_rank_one(2, &lat.trusses[0].b, f64::NAN);
        assert!(matches!(s.solve(&r), Err(FactorError::NonFinite(_))));
        s.add_rank_one(3, &lat.trusses[1].b, -0.1);
        s.add_rank_one(3, &lat.trusses[2].b, -0.1);
        assert!(matches!(s.solve(&r), Err(FactorError::Pattern(_))));
        assert_eq!(s.rank(), 1);
        assert!(matches!(s.solve(&r[1..]), Err(FactorError::Pattern(_))));
        let mut bad = r.clone();
        bad[0] = f64::NAN;
        assert!(matches!(s.solve(&bad), Err(FactorError::NonFinite(_))));
        assert!(s.solve(&r).is_ok());
        // Bad initial matrices.
        let mut t = TripletBuilder::new(2);
        t.add(0, 0, 1.0);
        assert!(matches!(
            LowRankSolver::new(t.build(), None, RefactorPolicy::Always),
            Err(FactorError::Singular { pivot: 1, .. })
        ));
    }

    #[test]
    fn deterministic() {
        let lat = lattice(20, 20, 13, None);
        for policy in [
            RefactorPolicy::LowRank { max_rank: 64 },
            RefactorPolicy::Always,
        ] {
            let (a, ra, _, _) = cascade(&lat, policy, 30, 21, false);
            let (b, rb, _, _) = cascade(&lat, policy, 30, 21, false);
            assert_eq!(ra, rb);
            for (xa, xb) in a.iter().zip(&b) {
                assert!(same_bits(xa, xb));
            }
        }
    }

    #[test]
    fn types_are_send_and_sync() {
        fn check<T: Send + Sync>() {}
        check::<SymMatrix>();
        check::<LdltFactor>();
        check::<LowRankSolver>();
    }

    /// Timings on the largest system (~40k unknowns); run with
    /// `cargo test --release -- --ignored timing --nocapture`.
    #[test]
    #[ignore]
    fn timing() {
        use std::time::Instant;
        let lat = lattice(115, 115, 14, None);
        let n = lat.a.n();
        let t0 = Instant::now();
        let mut f = LdltFactor::new(&lat.a, Some(lat.signs.clone())).unwrap();
        let t_new = t0.elapsed();
        let reps = 5;
        let t0 = Instant::now();
        for _ in 0..reps {
            f.refactor(&lat.a).unwrap();
        }
        let t_refac = t0.elapsed() / reps;
        let mut rng = Pcg64::seed_from_u64(1);
        let r = random_vec(&mut rng, n);
        let t0 = Instant::now();
        for _ in 0..20 {
            let mut x = r.clone();
            f.solve_in_place(&mut x);
        }
        let t_solve = t0.elapsed() / 20;
        for k in [1usize, 2, 6] {
            let mut cols: Vec<Vec<f64>> = (0..k).map(|_| r.clone()).collect();
            let t0 = Instant::now();
            for _ in 0..10 {
                f.solve_many_in_place(&mut cols);
            }
            eprintln!("solve_many with {k} columns: {:?}", t0.elapsed() / 10);
        }
        {
            let mut y = vec![0.0; n];
            let t0 = Instant::now();
            for _ in 0..10 {
                lat.a.mul_vec(&r, &mut y);
            }
            eprintln!("mul_vec: {:?}", t0.elapsed() / 10);
        }
        eprintln!(
            "n={n} nnz(A_upper)={} nnz(L)={} factor_flops={:.3e} solve_flops={:.3e}",
            lat.a.nnz(),
            f.factor_nnz(),
            f.factor_flops(),
            f.solve_flops()
        );
        eprintln!(
            "symbolic+numeric {:?}, numeric refactor {:?}, solve {:?}",
            t_new, t_refac, t_solve
        );
        eprintln!(
            "refactor/solve time ratio: measured {:.1}, cost model {:.1}",
            t_refac.as_secs_f64() / t_solve.as_secs_f64(),
            refactor_cost(&f) / f.solve_flops() - 1.0
        );
        for cols in [1usize, 5] {
            let mut s = LowRankSolver::new(
                lat.a.clone(),
                Some(lat.signs.clone()),
                RefactorPolicy::LowRank { max_rank: 64 },
            )
            .unwrap();
            let iters = 10;
            let mut total = std::time::Duration::ZERO;
            let mut next = 0usize;
            for _ in 0..iters {
                for _ in 0..cols {
                    let t = &lat.trusses[next * 37 % lat.trusses.len()];
                    s.add_rank_one(next as u64, &t.b, -0.1 * t.k);
                    next += 1;
                }
                let t0 = Instant::now();
                let x = s.solve(&r).unwrap();
                total += t0.elapsed();
                assert!(x[0].is_finite());
            }
            eprintln!(
                "LowRank iteration with {cols} new column(s): {:?} per solve (rank reached {}, refactorizations {})",
                total / iters as u32,
                s.rank(),
                s.refactorizations()
            );
        }
        let (_, refac_lr, _, _) = {
            let t0 = Instant::now();
            let out = cascade(&lat, RefactorPolicy::LowRank { max_rank: 64 }, 30, 3, false);
            eprintln!("30-iteration cascade LowRank: {:?}", t0.elapsed());
            out
        };
        let t0 = Instant::now();
        let (_, refac_al, _, _) = cascade(&lat, RefactorPolicy::Always, 30, 3, false);
        eprintln!(
            "30-iteration cascade Always: {:?} (refactorizations LowRank {refac_lr}, Always {refac_al})",
            t0.elapsed()
        );
    }
}
