//! Sparse symmetric (quasi-definite) solves with cheap low-rank updates.
//!
//! The lattice solves A = [K̃ −Q; −Qᵀ −cH] (K̃ and cH SPD) again and again
//! while a rupture cascade damages trusses, each damage adding δ·b bᵀ with b
//! of 4 nonzeros.  [`LdltFactor`] factors A once per pattern (faer's sparse
//! LDLᵀ, every pivot and its sign checked); [`LowRankSolver`] then solves
//! A₀ + B S Bᵀ by Woodbury on that factor, accepts a solution on a certified
//! bound of its backward error or checks and refines it, and refactors when
//! a deterministic flop model says that is cheaper.
//!
//! The layers, bottom up: `matrix` (storage, patterns, triplets), `ldlt`
//! (the faer wrapper, pivot and inertia checks), `supernodal` (this crate's
//! forward and backward kernels on faer's supernodal storage), `capacitance`
//! (the bordered LU of C = I + S Eᵀ G E), `cost` (the flop model and its
//! fitted weights), `lowrank` (the Woodbury solver, the refactor rule, the
//! certificate), `profile` (phase timings), `schur` (static condensation onto a small
//! interface whose entries change: the cohesive FEM's crack line) and
//! `vector` (four-lane sums).
//!
//! The derivation (the systems, Woodbury with the scaled capacitance, the
//! sparse forward solves, the bordered LU, the certified-acceptance proof and
//! the refactor rule) is in `docs/sparse-design.md`.

mod capacitance;
mod cost;
mod error;
mod ldlt;
mod lowrank;
mod matrix;
mod memory;
mod profile;
mod schur;
mod supernodal;
#[cfg(test)]
mod testing;
mod vector;

pub use capacitance::CAPACITANCE_RTOL;
pub use cost::{
    BLOCK_COLUMN_WEIGHT, DENSE_FLOP_WEIGHT, FACTOR_FLOP_WEIGHT, FACTOR_SOLVE_EQUIV,
    interface_schur_flops,
};
pub use error::FactorError;
pub use ldlt::{LdltFactor, PIVOT_RTOL};
pub use lowrank::{ACCEPT_ETA, LowRankOp, LowRankSolver, LowRankState, RefactorPolicy};
pub use matrix::{MAX_INDEX, RepeatedAssembly, SYMMETRY_RTOL, SymMatrix, TripletBuilder};
pub use memory::{MemoryParts, PhaseObserver, observe_phases, phase_end};
pub use profile::SolveProfile;
pub use schur::InterfaceSchur;
