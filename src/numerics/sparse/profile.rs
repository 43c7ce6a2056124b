//! [`SolveProfile`]: where the wall time of the low-rank solves went, phase
//! by phase.  Written by the solver, never read by it.

use std::time::Instant;

/// Where the wall time of [`LowRankSolver::solve`](super::LowRankSolver::solve) went, phase by phase, with
/// the counts that explain it; accumulated since construction.
///
/// The solver only ever writes these numbers (a clock read costs tens of
/// nanoseconds against milliseconds per solve), never reads them: a decision
/// that depended on a clock would make results machine-dependent.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct SolveProfile {
    /// Calls of [`LowRankSolver::solve`](super::LowRankSolver::solve) that returned a solution.
    pub solves: u64,
    /// Of them, solved on the held updates by Woodbury (the rest after a refactorization or with none held).
    pub low_rank_solves: u64,
    /// Numeric refactorizations since construction (attempts: by the cost model, `max_rank`, a fallback or [`LowRankSolver::force_refactor`](super::LowRankSolver::force_refactor)).
    pub refactorizations: u64,
    /// Low-rank solves that fell back to a refactorization (C singular or inertia lost, or η above 10⁻¹⁰).
    pub fallbacks: u64,
    /// Steps of iterative refinement (each one more solve with the current operator).
    pub refinement_steps: u64,
    /// Low-rank solves accepted on their certificate, without the full residual (docs/sparse-design.md, "Certified acceptance").
    pub certified: u64,
    /// The largest backward-error bound accepted by a certificate (0 if none): its margin below 10⁻¹⁰.
    pub certified_bound_max: f64,
    /// Update columns brought up to date (sparse forward solves).
    pub new_columns: u64,
    /// Seconds in the cost model's decision (supernodes reached by the new columns).
    pub decide_s: f64,
    /// Seconds folding updates and refactoring inside [`LowRankSolver::solve`](super::LowRankSolver::solve).
    pub refactor_s: f64,
    /// Seconds in the new columns' sparse forward solves (W).
    pub columns_s: f64,
    /// Seconds computing the new rows of G = Wᵀ D⁻¹ W.
    pub gram_s: f64,
    /// Seconds in forward solves of new right-hand sides and Wᵀ D⁻¹ f.
    pub forward_s: f64,
    /// Seconds bordering the LU of the capacitance matrix C.
    pub capacitance_s: f64,
    /// Seconds in the solve with C, W t and the backward half.
    pub backward_s: f64,
    /// Seconds in certificates (with the factor scales they need), backward errors and iterative refinement.
    pub check_s: f64,
}

impl SolveProfile {
    /// Total seconds of all phases.
    pub fn total_s(&self) -> f64 {
        self.phases().iter().map(|(_, s)| s).sum()
    }

    /// The phases as (name, seconds), in the order a solve runs them.
    pub fn phases(&self) -> [(&'static str, f64); 8] {
        [
            ("cost model", self.decide_s),
            ("refactorizations", self.refactor_s),
            ("new columns of W (sparse forward solves)", self.columns_s),
            ("new rows of G", self.gram_s),
            ("forward half of a new r, Wᵀ D⁻¹ f", self.forward_s),
            ("bordering C's LU", self.capacitance_s),
            ("C t, W t and the backward half", self.backward_s),
            ("certificates, backward errors, refinement", self.check_s),
        ]
    }
}

/// Seconds since `*t`, resetting `*t` to now (consecutive phases of a solve).
pub(super) fn lap(t: &mut Instant) -> f64 {
    let now = Instant::now();
    let s = now.duration_since(*t).as_secs_f64();
    *t = now;
    s
}
