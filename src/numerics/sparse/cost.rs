//! The deterministic flop model behind the refactor rule of
//! [`RefactorPolicy::LowRank`](super::RefactorPolicy::LowRank): what a
//! low-rank solve and a refactorization cost, in units of solve flops
//! (`solve_flops` = 4·nnz(L) + n), estimated from the structure alone before
//! any arithmetic, never from a clock, so the decisions are reproducible bit
//! for bit.  The formulas and the rule are in docs/sparse-design.md, "When
//! to refactor".
//!
//! # The fitted weights
//!
//! The four weights below were fitted once (2026-12-14, commits 5ef4d68, 1998983
//! and 3d3fc67), on the release build of the machine this solver was developed
//! on, for lattices of 300 to 40k unknowns: there a numeric refactorization took
//! 10–14 solves while factor_flops/solve_flops ranged from 7 to 67.  Solves
//! are memory-bound, the supernodal factorization and the dense LU run
//! blocked kernels, and all have per-entry overheads; the weights are those
//! speeds relative to a solve's.  No script of that fit was kept; the
//! measurements that refit them are named at each constant.
//!
//! The weights decide only *when* to refactor: any values give correct
//! solutions, but other values move refactorizations, hence the rounding of
//! the cascade and the event logs.  A refit must regenerate
//! `benches/log-digests.txt` (and say so in its commit).  Judge it with
//! `rupture bench lattice --size 64 --ticks 10 --repeat 3` (time per
//! iteration, refactorization count) and, independent of the machine's load,
//! `bash benches/lattice-counts.sh` (instructions and memory traffic per
//! iteration).

use super::ldlt::LdltFactor;
use super::lowrank::Update;
use super::supernodal::WStore;

/// Cost-model price of one factorization flop (Σ colcount²), in solve flops (dense supernodal kernels run faster per flop).
///
/// Fitted as the slope of (numeric refactorization time / solve time) against
/// factor_flops/solve_flops over lattices of 300 to 40k unknowns, with
/// [`FACTOR_SOLVE_EQUIV`] the intercept.  To refit, run
/// `cargo test --release --lib numerics::sparse::lowrank::tests::timing --
/// --ignored --nocapture` (it prints `factor_flops`, `solve_flops`, the
/// measured refactor/solve time ratio and the model's) on test lattices of
/// several sizes (the test's `lattice(115, 115, …)`; 10 × 10 gives ≈ 300
/// unknowns) and fit the line through the measured ratios.
pub const FACTOR_FLOP_WEIGHT: f64 = 1.0 / 16.0;

/// Cost-model fixed part of a numeric refactorization, in units of one solve (4·nnz(L) + n flops).
///
/// The intercept of the line whose slope is [`FACTOR_FLOP_WEIGHT`]: the
/// per-entry work of a refactorization (the pass over A, the pivot checks,
/// scattering A into L) that the flop count Σ colcount² does not see.
/// Refit together with [`FACTOR_FLOP_WEIGHT`], by the same test.
pub const FACTOR_SOLVE_EQUIV: f64 = 10.0;

/// Cost-model price of one flop of the dense LU of the capacitance matrix, in solve flops (blocked dense kernel vs memory-bound sparse solve).
///
/// Fitted as the time per flop of bordering C's LU relative to a solve's
/// time per flop (`solve_flops`).  The bordering's time is the phase
/// `capacitance_s` of `profile_incremental` in the JSON line of `rupture
/// bench lattice --size 64 --ticks 10 --repeat 3 --no-baseline`, printed
/// beside the solve's time (`own_solve_ms`); neither the bench nor a test
/// prints the bordering's flop count, so a refit has to count it
/// (2m₀²q + 2m₀q² + 2q³/3 for q new terms on m₀ held ones, per solve).
pub const DENSE_FLOP_WEIGHT: f64 = 0.25;

/// Cost-model price, in solve flops, of a flop on each column after the first of a supernode block (sparse forward solves, rows of G): the block is read from memory once.
///
/// Fitted as the time a supernode block takes for each further column of a
/// batch relative to its first.  To refit, run
/// `cargo test --release --lib numerics::sparse::supernodal::tests::partial_solve_timing
/// -- --ignored --nocapture`: it times `forward_sparse` and `gram_rows` for
/// batches of 1, 17 and 150 truss columns on a 36k-unknown lattice and
/// prints, per batch, the forward flops in solves both unweighted (`flat`)
/// and weighted per further column (`blocked`, computed there with a weight
/// of its own, 0.25); the weight is the one for which the weighted estimate
/// tracks the measured times over a solve's.
pub const BLOCK_COLUMN_WEIGHT: f64 = 1.0 / 16.0;

/// Cost-model estimates of a low-rank solve, in flops: [f not cached]·(forward solve + Wᵀ D⁻¹ f of the held columns),
/// the sparse forward solves of the new columns and their rows of G (from the
/// supernodes they reach), the backward solve with D⁻¹, W t, Wᵀ D⁻¹ f of the new columns, the bordering
/// of C's LU from `bordered` to `m` terms (flops weighted by
/// [`DENSE_FLOP_WEIGHT`]) and the solve with C.  Returns the estimate with
/// the held columns `w`, and the same solve *fresh*: W empty and C bordered
/// from nothing with only the `m − bordered` new terms (one pass over the
/// supernodes serves both).
pub(super) fn low_rank_costs(
    f: &LdltFactor,
    new: &[Update],
    w: &WStore,
    m: usize,
    bordered: usize,
    f_cached: bool,
) -> (f64, f64) {
    let n = f.n() as f64;
    let idx: Vec<&[usize]> = new.iter().map(|u| &u.idx[..]).collect();
    let (mut fwd, mut gram, mut gram_fresh, mut nnz_new) = (0.0, 0.0, 0.0, 0usize);
    for (s, count) in reached(f, &idx) {
        let ps = count as f64;
        let nc = f.blocks.ncols(s);
        let held = w.cols.get(s).map_or(0, Vec::len) as f64;
        fwd += f.blocks.forward_flops(s) * (1.0 + BLOCK_COLUMN_WEIGHT * (ps - 1.0));
        gram += BLOCK_COLUMN_WEIGHT * 2.0 * nc as f64 * ps * (held + ps);
        gram_fresh += BLOCK_COLUMN_WEIGHT * 2.0 * nc as f64 * ps * ps;
        nnz_new += nc * count;
    }
    let mut common = fwd + 2.0 * f.factor_nnz() as f64 + 4.0 * n;
    // W t over all columns, Wᵀ D⁻¹ f over the new ones (the held ones too for a new r).
    let (mut w_flops, w_fresh) = (2.0 * (w.nnz + 2 * nnz_new) as f64, 4.0 * nnz_new as f64);
    if !f_cached {
        common += 2.0 * f.factor_nnz() as f64 + n;
        w_flops += 2.0 * w.nnz as f64;
    }
    let low = common + gram + w_flops + capacitance_cost(m, bordered);
    let fresh = common + gram_fresh + w_fresh + capacitance_cost(m - bordered, 0);
    (low, fresh)
}

/// Cost-model estimate of growing C's LU by bordering from `bordered` to `m`
/// terms (blocked-kernel flops weighted by [`DENSE_FLOP_WEIGHT`], plus reading
/// the old LU once) and of the solve with C.
fn capacitance_cost(m: usize, bordered: usize) -> f64 {
    let (mf, m0) = (m as f64, bordered as f64);
    let p = mf - m0;
    let mut c = 2.0 * mf * mf + 8.0 * mf;
    if p > 0.0 {
        c += DENSE_FLOP_WEIGHT * (2.0 * m0 * m0 * p + 2.0 * m0 * p * p + 2.0 * p * p * p / 3.0)
            + 4.0 * m0 * m0
            + 4.0 * mf * p;
    }
    c
}

/// Cost-model estimate of a refactorization followed by one solve, in solve flops.
pub(super) fn refactor_cost(f: &LdltFactor) -> f64 {
    FACTOR_FLOP_WEIGHT * f.factor_flops() + (FACTOR_SOLVE_EQUIV + 1.0) * f.solve_flops()
}

/// Flops of forming the Schur complement S = A_II − Wᵀ D⁻¹ W onto the
/// unknowns `interface` of the matrix that `f` factors (what
/// [`InterfaceSchur::new`](super::InterfaceSchur::new) does after
/// factoring the rest): the sparse forward solves of W, one column per
/// interface unknown along the elimination-tree path of its own row in `f`
/// (the paths of its neighbours in the rest, which the columns of A_RI hold,
/// join it there), and the Gram products, one per supernode reached.
/// Unweighted flops, comparable with [`LdltFactor::factor_flops`]; an
/// estimate from the structure of `f`, the factor of the whole matrix, not
/// of A_RR's own.
pub fn interface_schur_flops(f: &LdltFactor, interface: &[usize]) -> f64 {
    let rows: Vec<[usize; 1]> = interface.iter().map(|&i| [i]).collect();
    let idx: Vec<&[usize]> = rows.iter().map(|r| &r[..]).collect();
    reached(f, &idx)
        .into_iter()
        .map(|(s, count)| {
            let ps = count as f64;
            f.blocks.forward_flops(s) * ps + 2.0 * f.blocks.ncols(s) as f64 * ps * ps
        })
        .sum()
}

/// The supernodes the sparse columns `cols` reach in `f`'s elimination tree,
/// ascending, each with the number of columns that reach it.
fn reached(f: &LdltFactor, cols: &[&[usize]]) -> Vec<(usize, usize)> {
    let pairs = f.reach(cols);
    let mut out: Vec<(usize, usize)> = Vec::new();
    for &(s, _) in &pairs {
        match out.last_mut() {
            Some((last, count)) if *last == s => *count += 1,
            _ => out.push((s, 1)),
        }
    }
    out
}
