//! The hydraulic crack on a polyline (issue 23; PHYSICS.md §4): cohesive
//! interface segments ([`super::interface`]) on the crack edges of a fixed
//! P2 triangle mesh, cubic-law crack flow with leak-off, and injection at the
//! mouth, on the Taylor–Hood P2/P1 Biot system of [`super::poro`]; one
//! backward-Euler step with the nonlinear iteration of the straight-path
//! cohesive FEM (`cohesive::mod::solve_step`), in the full domain (both
//! crack faces).
//!
//! Contract:
//!
//! * **Pressure continuity** (PHYSICS.md §4: "leak-off follows from pressure
//!   continuity and Darcy flow"). The crack fluid pressure is the matrix
//!   pressure at the crack's corner stations: the plus- and minus-face
//!   corner nodes of a station share ONE free pressure unknown (a DOF map
//!   like poro's rigid-plate ties; the tip is one node already). The Darcy
//!   flow of the matrix on both sides (H) then carries the leak-off.
//! * **Interface** ([`super::interface`]): per crack edge, its three node
//!   pairs Simpson-lumped, \[u\] = u⁺ − u⁻ in the edge frame, n the left normal
//!   of the polyline (plus face: left; opening w = \[u\]·n > 0), the
//!   [`CohesiveLaw`] with w_max per station, the secant shear rule.
//! * **Face coupling** F = ∫ N_u⁺ n N_p ds − ∫ N_u⁻ n N_p ds enters Q̃ = Q + F;
//!   the crack volume rate ∫ N_p ẇ ds enters the mass balance through Fᵀ.
//! * **Crack flow**: q = −(w³/(12μ)) ∂p/∂s, H_c on each crack edge, w the
//!   quadratic through its three stations, p linear between its corners.
//! * **Injection**: a point source Q₀ (m²/s per unit thickness, total, both
//!   wings) into the crack pressure unknown at the mouth: the crack end on
//!   the boundary of an edge notch (its first station when the polyline
//!   starts on the boundary, else its last), or, for a centre notch (both
//!   ends tips), the corner station nearest the polyline's arc-length
//!   midpoint (the lower index on a tie). Its volume Δt Q₀ enters f_p.
//! * **One step** tₙ → tₙ₊₁ over Δt > 0 (backward Euler, the SQD form of
//!   [`super::poro`] with p = σ p̂):
//!
//!   ```text
//!   [ K + K_c     −σ Q̃                   ] [u ]   [ f_u + f_c                          ]
//!   [ −σ Q̃ᵀ      −σ² (S + Δt (H + H_c))  ] [p̂] = [ σ (−Δt (f_p + Q₀ δ_m) − Q̃ᵀ uₙ − S pₙ) ]
//!   ```
//!
//!   (prescribed values moved to the right-hand side), K_c, f_c the
//!   linearized cohesive stations and H_c(w) evaluated at the current
//!   iterate x_k: one linear solve is the fixed-point map x_k → G(x_k)
//!   (Newton on the cohesive law, Picard on the cubic law). The softening
//!   tangent enters scaled by θ, starting at 1 and stepping down
//!   `THETA_LADDER` for the rest of the step when the matrix loses its
//!   quasi-definite inertia. The next iterate is G(x_k), or the secant step
//!   (Anderson acceleration of depth one, `Secant`) of (x_{k−1}, G(x_{k−1}))
//!   and (x_k, G(x_k)) when no station changed the branch of its law
//!   (separated by the kinks w = 0, w_floor, w_max, w_c) in this correction
//!   nor in the last, or when a station reverses its last change of branch.
//!   The Picard iteration on H_c alone can fail to contract: on the
//!   inclined Griffith crack under in-situ shear at h_tip = 0.02 a (faces
//!   closed, w ≈ 0) its correction grows by about 0.5 % per iteration with
//!   every branch fixed and one closed station flips between contact and
//!   open; the secant step converges it (22 iterations). While stations
//!   open or close progressively a plain step is kept (the secant there
//!   mixes branches and cycled in the ρ = 0 dynamic check). Converged when,
//!   after at least two solves, the full correction of G is small:
//!   max |G(x_k) − x_k| ≤ tol · max |u| for u and ≤ tol · max(max |p|, 1 Pa)
//!   for p ([`Iteration`]: tol = 10⁻⁶ and 200 iterations, the cohesive
//!   FEM's defaults); the result is G(x_k). Else
//!   [`HydraulicError::NotConverged`]. (The cohesive FEM's cut of each
//!   correction at the first kink after `KINK_AFTER` = 30 iterations is not
//!   used: it opened or closed one station per iteration and needed 188
//!   iterations for the in-situ compression case at h_tip = 0.02 a, 51
//!   without it.)
//! * **Linear algebra.** The crack terms (K_c on the crack faces' u, H_c on
//!   the crack pressures) are the only entries that change between the
//!   iterations of a step, so the step matrix is condensed onto them as the
//!   straight-path cohesive FEM does ([`InterfaceSchur`]): the interface I
//!   is the free crack pressures and the crack faces' u DOFs (the crack
//!   terms' pattern), the rest's A_RR is factored once,
//!   S = A_II − A_IR A_RR⁻¹ A_RI is formed from |I| sparse forward solves
//!   along the elimination-tree paths of the crack's unknowns and their Gram
//!   products ([`InterfaceSchur`]), and every later
//!   iteration is a dense LDLᵀ of S + Δ (its pivots checked, so a softening
//!   tangent that breaks the inertia is found as the sparse LDLᵀ finds it:
//!   the θ ladder above), for the interface part x_I of G(x) alone: the
//!   crack terms and the branches of the law read only x_I, and the right-
//!   hand side's rest b_R is the same at every iterate of a step, so the
//!   rest x_R = A_RR⁻¹ (b_R − A_RI x_I) is an affine function of x_I. Such
//!   an iterate's corrections and scales (the convergence test above) and
//!   its secant step are taken over the interface's u and p and the
//!   prescribed values; where they meet the tolerance, the rest of G(x_k)
//!   and of x_k is formed (two sparse solves) and the test is made again
//!   over all u and p, so a converged solve meets exactly the criterion
//!   above. The first iterations of each
//!   (mesh, Δt, c_M) are sparse factorizations of the whole matrix; it is
//!   condensed when a dense iteration, |I|³/3 + 2|I|² flops and two sparse
//!   solves, is cheaper than a sparse factorization and the factorizations
//!   so far have cost as much (in flops, [`LdltFactor::factor_flops`]) as
//!   the condensation would (one factorization and the forward solves and
//!   Gram products of S, [`interface_schur_flops`] on the current factor's
//!   elimination tree): a solve
//!   that converges in a few iterations never pays for S. A crack whose
//!   predecessor on an earlier mesh condensed (the crack-path model's
//!   solve after a remesh, [`HydraulicCrack::with_condensed_start`])
//!   condenses at its first iteration instead: the last solve's iterations
//!   predict this one's. The assembly,
//!   factor and condensation go on to the next crack on the same mesh
//!   ([`LinearCache`]: the crack-path model's next solve before a remesh).
//!   (I holds the
//!   released stations too: with only the stations of nonzero K_c it was
//!   smaller, but released notch stations by the mouth of the half KGD
//!   closed onto the contact penalty in 8 of its 9 solves, each time
//!   leaving I and costing a new condensation.) Both paths solve the same
//!   system; their results differ by round-off (then within the
//!   iteration's tolerance).
//! * **Dynamics** ([`HydraulicCrack::step_dynamic`], PHYSICS.md §3): GN22
//!   for u as [`super::dynamic`] ((G1)–(G3), predictors ȧ̂, ä̂ from
//!   (uₙ, u̇ₙ, üₙ), correctors u̇ = ȧ̂ + c_C u, ü = ä̂ + c_M u, c_M =
//!   2/(β₂Δt²)), the same iteration with the inertia in the u block and on
//!   the right-hand side, the fluid balance in content form (exactly the
//!   backward-Euler rows above, so the [`FluidBalance`] holds for any β₁):
//!
//!   ```text
//!   [ c_M M + K + K_c   −σ Q̃ ] [u ]   [ f_u + f_c − M ä̂  ]   (p̂ rows as above)
//!   ```
//!
//!   (M ä̂ and c_M M ū with the prescribed u moved to the right-hand side).
//!   With ρ = 0 it is the backward-Euler step to round-off (tested).
//! * **Drive** ([`HydraulicCrack::with_driven`], [`HydraulicCrack::set_drive`]):
//!   chosen free displacement DOFs u_i = c_i d(t) and the mouth pressure
//!   p_m(t) prescribed at t_{n+1} (the paper's dynamic cases: opposite edge
//!   velocities, a mouth-pressure ramp); a prescribed mouth lets the fluid in
//!   as the crack's drained inflow of the balance.
//! * **In-situ stress** ([`HydraulicCrack::with_in_situ`]): u = 0 is the
//!   uncut medium at rest under a uniform total stress σ₀ and pore pressure
//!   p₀ (the solved p is the excess over p₀), in equilibrium with the same
//!   tractions on the outer boundary, which therefore carry no load in the
//!   step. Its crack plane carried the effective traction t₀ = (σ₀ + p₀ m) n
//!   (the faces' pressure coupling F has coefficient 1); the cut crack's
//!   stations transmit T(w) instead, so t₀ stays on them as a load, the
//!   superposition of fracture mechanics: the station's force is
//!   ℓ Bᵀ (T(w) − t₀). A released station in compression closes on the
//!   law's contact penalty and carries no shear (the in-situ shear drives
//!   mode II); an intact one carries t₀ with a jump of t₀/k. σ₀ = 0, p₀ = 0
//!   by default.
//! * **History**: w_max per station (3 per crack edge, in
//!   [`TriMesh::crack_edges`] order, start, mid, end), given at
//!   construction and updated only by [`HydraulicCrack::accept`].
//! * **Fluid balance** ([`FluidBalance`], from the discrete mass balance
//!   summed over pressure nodes): injected + side inflow + drained inflow =
//!   crack volume change + matrix pore-volume change (Σ QᵀΔu = α ∫ div Δu)
//!   plus storage change (Σ S Δp); on the crack's stations alone: injected =
//!   crack volume change + leak-off (the fluid the crack's stations pass to
//!   the matrix) when no crack station is prescribed.

#![allow(clippy::needless_range_loop)] // index loops mirror the element-matrix formulas

use super::dynamic::DynState;
use super::interface::{EdgeFrame, Jump, station_force, station_law, station_stiffness};
use super::poro::{Boundary, PoroError, PoroMaterial, PoroParts, PoroState, PoroSystem};
use crate::numerics::gn22::{Gn22, Gn22Error};
use crate::numerics::sparse::{
    FactorError, InterfaceSchur, LdltFactor, RepeatedAssembly, interface_schur_flops,
};
use crate::numerics::tri::mesh::TriMesh;
use crate::solvers::cohesive::interface::CohesiveLaw;
use crate::solvers::cohesive::system::{Entries, mul_add, mul_t_add};
use crate::solvers::cohesive::theta_below;

/// Settings of the nonlinear crack iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Iteration {
    /// Relative tolerance on the corrections of u and p.
    pub tolerance: f64,
    /// Iteration bound.
    pub max_iterations: usize,
    /// Condense the step matrix onto the crack terms when it pays (module
    /// docs, "Linear algebra"); `false`: a sparse factorization at every
    /// iteration (the reference the condensation is tested against).
    pub condense: bool,
}

impl Default for Iteration {
    /// The cohesive FEM's defaults: 10⁻⁶ and 200; condensed.
    fn default() -> Self {
        Iteration {
            tolerance: 1e-6,
            max_iterations: 200,
            condense: true,
        }
    }
}

/// Why a hydraulic crack could not be built or stepped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HydraulicError {
    /// The Biot system.
    #[error(transparent)]
    Poro(#[from] PoroError),
    /// The step matrix could not be factored.
    #[error("hydraulic crack step matrix: {0}")]
    Factor(#[from] FactorError),
    /// The mesh has no crack edge.
    #[error("the mesh has no crack")]
    NoCrack,
    /// A history whose length is not 3 per crack edge.
    #[error("history has {got} stations, the crack {want}")]
    History {
        /// Stations given.
        got: usize,
        /// 3 × crack edges.
        want: usize,
    },
    /// A parameter out of range.
    #[error("{what} = {value} is out of range")]
    Parameter {
        /// The parameter.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// The two face nodes of a crack station differ in being prescribed.
    #[error("crack station at node {node}: one face's pressure is prescribed, the other's not")]
    Tie {
        /// The plus-face node.
        node: usize,
    },
    /// A driven displacement DOF that is not a free DOF of the mesh.
    #[error(
        "driven displacement DOF {dof} is not a free displacement DOF of the mesh (2·node + d, not prescribed by a side)"
    )]
    Driven {
        /// The raw DOF given.
        dof: usize,
    },
    /// β₁, β₂ or Δt outside GN22's bounds.
    #[error(transparent)]
    Gn22(#[from] Gn22Error),
    /// The crack iteration did not converge.
    #[error(
        "crack iteration: no convergence in {iterations} iterations (Δt = {dt}; last corrections du {du:e}, dp {dp:e} relative); raise max_iterations or lower Δt"
    )]
    NotConverged {
        /// The bound reached.
        iterations: usize,
        /// The time step.
        dt: f64,
        /// Last relative displacement correction.
        du: f64,
        /// Last relative pressure correction.
        dp: f64,
    },
}

/// One crack station of a state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CrackStation {
    /// Index of its crack edge.
    pub edge: usize,
    /// 0 start, 1 mid, 2 end of the edge.
    pub local: usize,
    /// Position.
    pub point: [f64; 2],
    /// Arc length along the polyline from its first vertex.
    pub arc_length: f64,
    /// Opening w.
    pub opening: f64,
    /// Slip δ.
    pub slip: f64,
    /// Crack pressure (linear along the edge).
    pub pressure: f64,
    /// Largest opening of the accepted history.
    pub w_max: f64,
}

/// The fluid volumes of one step (m² per unit thickness; module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FluidBalance {
    /// Δt Q₀ at the mouth.
    pub injected: f64,
    /// Δt × the sides' prescribed inflows.
    pub boundary_inflow: f64,
    /// What the prescribed pressures let in (negative: drained outflow).
    pub drained_inflow: f64,
    /// Of that, at crack stations.
    pub crack_drained_inflow: f64,
    /// Δ∫ w ds over the crack (Simpson on the stations: exact for the quadratic w).
    pub crack_volume_change: f64,
    /// Σ Qᵀ Δu = α ∫ div Δu dA: the matrix's pore-volume change.
    pub matrix_volume_change: f64,
    /// Σ S Δp = ∫ Δp/M dA.
    pub storage_change: f64,
    /// The fluid the crack's stations pass to the matrix: their rows' Qᵀ Δu + S Δp + Δt (H p − f_p).
    pub leak_off: f64,
}

impl FluidBalance {
    fn scale(&self) -> f64 {
        [
            self.injected,
            self.boundary_inflow,
            self.drained_inflow,
            self.crack_volume_change,
            self.matrix_volume_change,
            self.storage_change,
            self.leak_off,
        ]
        .iter()
        .fold(0.0f64, |m, t| m.max(t.abs()))
        .max(1e-300)
    }

    /// |in − (crack + matrix + storage)| relative to the largest term.
    pub fn imbalance(&self) -> f64 {
        let input = self.injected + self.boundary_inflow + self.drained_inflow;
        let stored = self.crack_volume_change + self.matrix_volume_change + self.storage_change;
        (input - stored).abs() / self.scale()
    }

    /// |injected + crack drained − (crack volume + leak-off)| relative to the largest term.
    pub fn crack_imbalance(&self) -> f64 {
        (self.injected + self.crack_drained_inflow - self.crack_volume_change - self.leak_off).abs()
            / self.scale()
    }
}

/// The positions of the crack stations of `mesh`, in history order (3 per
/// crack edge: start, mid, end; the plus face's nodes).
pub fn station_points(mesh: &TriMesh) -> Vec<[f64; 2]> {
    mesh.crack_edges
        .iter()
        .flat_map(|e| e.plus.map(|n| mesh.nodes[n]))
        .collect()
}

/// The cohesive history carried from the stations `old` of a previous mesh
/// to the stations of `mesh` (a remesh keeps the crack's old segments): at
/// each new station, the old edge (lowest index first) whose segment holds
/// it within 10⁻⁹ of the edge's length, w_max interpolated linearly between
/// that edge's stations (exact where the stations coincide); 0 (intact) on
/// the new segments.
pub fn carry_history(old: &[CrackStation], mesh: &TriMesh) -> Vec<f64> {
    station_points(mesh)
        .into_iter()
        .map(|p| {
            for e in old.chunks_exact(3) {
                let (a, b) = (e[0].point, e[2].point);
                let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                let len2 = dx * dx + dy * dy;
                let t = ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2;
                let off = ((p[0] - a[0]) * dy - (p[1] - a[1]) * dx).abs() / len2.sqrt();
                let tol = 1e-9;
                if off <= tol * len2.sqrt() && (-tol..=1.0 + tol).contains(&t) {
                    let t = t.clamp(0.0, 1.0);
                    return if t <= 0.5 {
                        e[0].w_max + 2.0 * t * (e[1].w_max - e[0].w_max)
                    } else {
                        e[1].w_max + (2.0 * t - 1.0) * (e[2].w_max - e[1].w_max)
                    };
                }
            }
            0.0
        })
        .collect()
}

/// What the solves of a hydraulic crack cost, in machine-independent counts.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct SolveCounts {
    /// Steps solved (converged or not).
    pub solves: u64,
    /// Iterations of the nonlinear crack iteration (one linear solve each).
    pub iterations: u64,
    /// Assemblies of the step matrix's constant part (once per mesh and Δt).
    pub assemblies: u64,
    /// Symbolic analyses (ordering, elimination tree) of the step matrix.
    pub symbolic: u64,
    /// Numeric sparse LDLᵀ factorizations (with the symbolic ones; those of
    /// the condensed systems' A_RR included).
    pub numeric: u64,
    /// Condensations of the step matrix onto the crack's varying unknowns
    /// (one A_RR factorization and the Schur complement S each).
    pub condensations: u64,
    /// Iterations solved on a condensation (a dense LDLᵀ of S + Δ each, no
    /// sparse factorization).
    pub condensed: u64,
}

impl std::ops::AddAssign for SolveCounts {
    fn add_assign(&mut self, o: Self) {
        self.solves += o.solves;
        self.iterations += o.iterations;
        self.assemblies += o.assemblies;
        self.symbolic += o.symbolic;
        self.numeric += o.numeric;
        self.condensations += o.condensations;
        self.condensed += o.condensed;
    }
}

/// The hydraulic crack on a fixed mesh: the Biot system, the interface and
/// the crack flow, with the cohesive history.
pub struct HydraulicCrack<'m> {
    poro: PoroSystem<'m>,
    law: CohesiveLaw,
    viscosity: f64,
    injection: f64,
    iteration: Iteration,
    frames: Vec<EdgeFrame>,
    /// Arc length at each crack edge's start.
    arc: Vec<f64>,
    /// (edge, local station) of the mouth.
    mouth: (usize, usize),
    w_max: Vec<f64>,
    /// Free index of each raw u DOF (poro's, plates tied).
    u_free: Vec<Option<usize>>,
    /// Free index of each corner node's pressure, the crack faces tied.
    p_free: Vec<Option<usize>>,
    n_u: usize,
    n: usize,
    /// Corner nodes on the crack (both faces, the tips), sorted.
    crack_nodes: Vec<usize>,
    /// F (raw u DOF, corner node, value).
    face: Entries,
    /// The step matrix's assembly for (Δt, c_M).
    assembly: Option<([f64; 2], RepeatedAssembly)>,
    factor: Option<LdltFactor>,
    /// The step matrix condensed onto the crack's varying unknowns (module
    /// docs, "Linear algebra").
    condensed: Option<Condensed>,
    /// Flops of the sparse numeric factorizations since the assembly or the
    /// condensation last changed (the condensation rule's account).
    refactor_flops: f64,
    /// Condense at the first iteration ([`Self::with_condensed_start`]).
    condense_at_once: bool,
    iterations: usize,
    /// The crack flow H_c of the last converged solve's matrix (what its
    /// fluid rows hold exactly; [`Self::balance`]).
    solved_flow: Option<Entries>,
    /// What the solves cost so far.
    counts: SolveCounts,
    /// Raw u DOFs prescribed by the drive, each with its factor on the drive's displacement.
    driven: Vec<(usize, f64)>,
    /// The mouth pressure prescribed by the drive.
    driven_mouth: bool,
    /// The drive's (displacement, mouth pressure) at the end of the next step.
    drive: [f64; 2],
    /// The crack plane's in-situ effective stress σ₀ + p₀ m (xx, yy, xy)
    /// of the uncut state u = 0 ([`Self::with_in_situ`]).
    in_situ: [f64; 3],
}

/// The linearized crack terms at an iterate.
struct CrackTerms {
    /// K_c: raw u × u, both triangles.
    stiffness: Entries,
    /// f_c: raw u.
    forces: Vec<(usize, f64)>,
    /// H_c: corner × corner, both triangles.
    flow: Entries,
}

/// The step matrix condensed onto the crack's varying unknowns
/// ([`InterfaceSchur`]): its constant part's A_RR factored once, every
/// iteration a dense LDLᵀ of S + Δ (Δ the crack terms).
struct Condensed {
    /// Interface position of each free unknown (`usize::MAX`: in the rest).
    pos: Vec<usize>,
    /// Every interface unknown free.
    active: Vec<bool>,
    schur: InterfaceSchur,
}

impl Condensed {
    /// The crack terms `t` as Δ in interface positions (the interface is
    /// their pattern: a term off it is an indexing error).
    fn delta(
        &self,
        crack: &HydraulicCrack,
        t: &CrackTerms,
        dt: f64,
    ) -> Result<Vec<(usize, usize, f64)>, FactorError> {
        let mut delta = Vec::with_capacity(t.stiffness.len() + t.flow.len());
        let mut off = None;
        crack.varying(t, dt, &mut |r, c, v| {
            let (p, q) = (self.pos[r], self.pos[c]);
            if p != usize::MAX && q != usize::MAX {
                delta.push((p, q, v));
            } else if off.is_none() {
                off = Some((r, c));
            }
        });
        match off {
            None => Ok(delta),
            Some((r, c)) => Err(FactorError::Pattern(format!(
                "crack term ({r}, {c}) off the condensed interface"
            ))),
        }
    }
}

/// A hydraulic crack's free numbering: (u_free, p_free, n_u, n).
type Numbering = (Vec<Option<usize>>, Vec<Option<usize>>, usize, usize);

/// The linear algebra of a hydraulic crack that holds across its solves on
/// one mesh (module docs, "Linear algebra"): the step matrix's assembly, its
/// last sparse factor and its condensation, with the free numbering they
/// were made in ([`HydraulicCrack::take_linear`],
/// [`HydraulicCrack::with_linear`]). A clone is empty: it is a cache, and a
/// model that held one would have to drop it wherever a checkpoint of it
/// restarts, to continue bit for bit.
#[derive(Default)]
pub struct LinearCache {
    /// The free numbering of the crack that made it.
    numbering: Option<Numbering>,
    assembly: Option<([f64; 2], RepeatedAssembly)>,
    factor: Option<LdltFactor>,
    condensed: Option<Condensed>,
    refactor_flops: f64,
    /// The Biot system's assembly ([`LinearCache::take_poro`]).
    poro: Option<PoroParts>,
}

impl LinearCache {
    /// The Biot system this cache kept ([`HydraulicCrack::into_linear`]),
    /// on `mesh` again, which the caller guarantees is the mesh it was
    /// assembled on, with the same material and boundary (for
    /// [`HydraulicCrack::on_system`]); `None` when none was kept or the mesh's
    /// sizes differ.
    pub fn take_poro<'m>(&mut self, mesh: &'m TriMesh) -> Option<PoroSystem<'m>> {
        self.poro
            .take()
            .and_then(|p| PoroSystem::from_parts(mesh, p))
    }
}

impl Clone for LinearCache {
    /// Empty (a cache).
    fn clone(&self) -> Self {
        LinearCache::default()
    }
}

impl std::fmt::Debug for LinearCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LinearCache")
            .field("assembled", &self.assembly.as_ref().map(|a| a.0))
            .field("factored", &self.factor.is_some())
            .field("condensed", &self.condensed.is_some())
            .finish()
    }
}

fn pairs(x: &[f64]) -> Vec<[f64; 2]> {
    x.chunks_exact(2).map(|c| [c[0], c[1]]).collect()
}

/// Anderson acceleration of depth one (a secant step) of the crack
/// iteration's fixed-point map x → G(x), G the linear solve with the crack
/// terms at x (module docs, "One step"): with f = G(x) − x and the previous
/// pair, x_{k+1} = G(x_k) − γ (G(x_k) − G(x_{k−1})), γ minimizing
/// ‖f_k − γ (f_k − f_{k−1})‖₂, u scaled by max |u| and p by max(max |p|, 1 Pa).
#[derive(Default)]
struct Secant {
    /// (x, G(x)) of the last iterate, u then p (raw).
    last: Option<(Vec<f64>, Vec<f64>)>,
}

impl Secant {
    /// The next iterate from x_k = (`u`, `p`) and G(x_k) = (`gu`, `gp`): the
    /// secant step when `accelerate` (and a previous pair exists), else G(x_k).
    /// `mask` (raw u, corner p): γ from those components only (the
    /// interface part of an iterate solved on the condensation).
    #[allow(clippy::too_many_arguments)]
    fn next(
        &mut self,
        u: &[f64],
        p: &[f64],
        gu: Vec<f64>,
        gp: Vec<f64>,
        scale: [f64; 2],
        accelerate: bool,
        mask: Option<&(Vec<bool>, Vec<bool>)>,
    ) -> (Vec<f64>, Vec<f64>) {
        let nu = u.len();
        let x: Vec<f64> = u.iter().chain(p).copied().collect();
        let g: Vec<f64> = gu.iter().chain(&gp).copied().collect();
        let mut out = g.clone();
        if let (true, Some((x0, g0))) = (accelerate, &self.last) {
            let w = |i: usize| {
                if i < nu {
                    1.0 / scale[0]
                } else {
                    1.0 / scale[1]
                }
            };
            let counted =
                |i: usize| mask.is_none_or(|(mu, mp)| if i < nu { mu[i] } else { mp[i - nu] });
            let (mut num, mut den) = (0.0, 0.0);
            for i in (0..x.len()).filter(|&i| counted(i)) {
                let f1 = (g[i] - x[i]) * w(i);
                let df = f1 - (g0[i] - x0[i]) * w(i);
                num += df * f1;
                den += df * df;
            }
            let gamma = num / den;
            if den > 0.0 && gamma.is_finite() {
                for i in 0..out.len() {
                    out[i] -= gamma * (g[i] - g0[i]);
                }
            }
        }
        self.last = Some((x, g));
        let p_out = out.split_off(nu);
        (out, p_out)
    }
}

/// The largest corrections |G(x) − x| of an iterate and the scales they
/// are measured against (module docs, "One step"), over all components or
/// over a mask's (raw u, corner p).
#[derive(Debug, Clone, Copy)]
struct Corrections {
    du: f64,
    dp: f64,
    /// max |u|.
    umax: f64,
    /// max(max |p|, 1 Pa).
    pmax: f64,
}

impl Corrections {
    /// Of G(x) = (`u`, `p`) against x = (`xu`, `xp`).
    fn of(
        u: &[f64],
        p: &[f64],
        xu: &[f64],
        xp: &[f64],
        mask: Option<&(Vec<bool>, Vec<bool>)>,
    ) -> Self {
        let on = |m: Option<&Vec<bool>>, i: usize| m.is_none_or(|m| m[i]);
        let (mut du, mut dp, mut umax, mut pmax) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for i in (0..u.len()).filter(|&i| on(mask.map(|m| &m.0), i)) {
            du = du.max((u[i] - xu[i]).abs());
            umax = umax.max(u[i].abs());
        }
        for k in (0..p.len()).filter(|&k| on(mask.map(|m| &m.1), k)) {
            dp = dp.max((p[k] - xp[k]).abs());
            pmax = pmax.max(p[k].abs());
        }
        Corrections {
            du,
            dp,
            umax: umax.max(1e-300),
            pmax: pmax.max(1.0),
        }
    }

    /// Converged at the relative tolerance `tol`.
    fn within(&self, tol: f64) -> bool {
        self.du <= tol * self.umax && self.dp <= tol * self.pmax
    }
}

/// The inputs of [`HydraulicCrack::new`] in range: a crack, μ > 0, a finite
/// Q₀, 3 history stations per crack edge.
fn check_inputs(
    mesh: &TriMesh,
    viscosity: f64,
    injection: f64,
    w_max: &[f64],
) -> Result<(), HydraulicError> {
    if mesh.crack_edges.is_empty() {
        return Err(HydraulicError::NoCrack);
    }
    if !(viscosity.is_finite() && viscosity > 0.0) {
        return Err(HydraulicError::Parameter {
            what: "viscosity",
            value: viscosity,
        });
    }
    if !injection.is_finite() {
        return Err(HydraulicError::Parameter {
            what: "injection",
            value: injection,
        });
    }
    let want = 3 * mesh.crack_edges.len();
    if w_max.len() != want {
        return Err(HydraulicError::History {
            got: w_max.len(),
            want,
        });
    }
    Ok(())
}

impl<'m> HydraulicCrack<'m> {
    /// Build on `mesh` (its crack edges the interface) with the cohesive
    /// history `w_max` (3 per crack edge; module docs), the fluid viscosity μ
    /// and the injection rate Q₀ (total, m²/s).
    pub fn new(
        mesh: &'m TriMesh,
        material: PoroMaterial,
        boundary: &Boundary,
        law: CohesiveLaw,
        viscosity: f64,
        injection: f64,
        w_max: Vec<f64>,
    ) -> Result<Self, HydraulicError> {
        check_inputs(mesh, viscosity, injection, &w_max)?;
        let poro = PoroSystem::new(mesh, material, boundary)?;
        Self::on_system(poro, law, viscosity, injection, w_max)
    }

    /// [`Self::new`] on an assembled Biot system, its mesh's crack edges the
    /// interface: the one a [`LinearCache`] of the last crack on the same
    /// mesh kept ([`LinearCache::take_poro`]).
    pub fn on_system(
        poro: PoroSystem<'m>,
        law: CohesiveLaw,
        viscosity: f64,
        injection: f64,
        w_max: Vec<f64>,
    ) -> Result<Self, HydraulicError> {
        let mesh = poro.mesh();
        check_inputs(mesh, viscosity, injection, &w_max)?;
        let frames: Vec<EdgeFrame> = mesh
            .crack_edges
            .iter()
            .map(|e| EdgeFrame::new(mesh.nodes[e.plus[0]], mesh.nodes[e.plus[2]]))
            .collect();
        let mut arc = Vec::with_capacity(frames.len());
        let mut total = 0.0;
        for f in &frames {
            arc.push(total);
            total += f.length;
        }
        let (first, last) = (mesh.crack_edges[0], mesh.crack_edges[frames.len() - 1]);
        let mouth = if first.plus[0] != first.minus[0] {
            (0, 0)
        } else if last.plus[2] != last.minus[2] {
            (frames.len() - 1, 2)
        } else {
            // Centre notch: the corner station nearest the arc-length midpoint.
            let mut best = (0, 0);
            let mut dist = f64::INFINITY;
            for (e, &s) in arc.iter().enumerate() {
                for (local, s) in [(0, s), (2, s + frames[e].length)] {
                    let d = (s - 0.5 * total).abs();
                    if d < dist {
                        dist = d;
                        best = (e, local);
                    }
                }
            }
            best
        };
        // Pressure ties: each minus-face corner node to its plus partner.
        let nc = mesh.corner_count;
        let mut partner: Vec<Option<usize>> = vec![None; nc];
        let mut crack_nodes = Vec::new();
        for e in &mesh.crack_edges {
            for i in [0, 2] {
                crack_nodes.extend([e.plus[i], e.minus[i]]);
                if e.minus[i] != e.plus[i] {
                    partner[e.minus[i]] = Some(e.plus[i]);
                }
            }
        }
        crack_nodes.sort_unstable();
        crack_nodes.dedup();
        let d = poro.dofs();
        let n_u = d.n_u;
        let mut p_free = vec![None; nc];
        let mut next = n_u;
        for k in 0..nc {
            if partner[k].is_none() && d.p[k].is_some() {
                p_free[k] = Some(next);
                next += 1;
            }
        }
        for k in 0..nc {
            if let Some(q) = partner[k] {
                if d.p[k].is_some() != d.p[q].is_some() {
                    return Err(HydraulicError::Tie { node: q });
                }
                p_free[k] = p_free[q];
            }
        }
        let mut face = Entries::with_capacity(24 * frames.len());
        for (e, f) in mesh.crack_edges.iter().zip(&frames) {
            let fc = f.face_coupling();
            for a in 0..3 {
                for dd in 0..2 {
                    for k in 0..2 {
                        // Each face's u against its own corner pressures (tied: the crack pressure).
                        face.push((2 * e.plus[a] + dd, e.plus[2 * k], fc[2 * a + dd][k]));
                        face.push((2 * e.minus[a] + dd, e.minus[2 * k], fc[6 + 2 * a + dd][k]));
                    }
                }
            }
        }
        Ok(HydraulicCrack {
            u_free: d.u.clone(),
            poro,
            law,
            viscosity,
            injection,
            iteration: Iteration::default(),
            frames,
            arc,
            mouth,
            w_max,
            p_free,
            n_u,
            n: next,
            crack_nodes,
            face,
            assembly: None,
            factor: None,
            condensed: None,
            refactor_flops: 0.0,
            condense_at_once: false,
            iterations: 0,
            solved_flow: None,
            counts: SolveCounts::default(),
            driven: Vec::new(),
            driven_mouth: false,
            drive: [0.0; 2],
            in_situ: [0.0; 3],
        })
    }

    /// The in-situ state of u = 0 (module docs, "In-situ stress"): the
    /// uniform total stress σ₀ (xx, yy, xy; tension positive) and pore
    /// pressure p₀ of the uncut medium, whose crack plane carried the
    /// effective traction (σ₀ + p₀ m) n. Cutting the crack leaves that
    /// traction on its stations as a load (the superposition of fracture
    /// mechanics): the interface transmits T(w) in place of it.
    pub fn with_in_situ(mut self, stress: [f64; 3], pore_pressure: f64) -> Self {
        self.in_situ = [
            stress[0] + pore_pressure,
            stress[1] + pore_pressure,
            stress[2],
        ];
        self
    }

    /// Prescribe, by the drive ([`Self::set_drive`]), the raw displacement
    /// DOFs `dofs` (2·node + d, each with its factor on the drive's
    /// displacement: u_i = factor · d(t)) and, if `mouth_pressure`, the crack
    /// pressure at the mouth (both face nodes): the paper's dynamic cases
    /// (edge velocities, a mouth-pressure ramp). The DOFs must be free.
    pub fn with_driven(
        mut self,
        dofs: Vec<(usize, f64)>,
        mouth_pressure: bool,
    ) -> Result<Self, HydraulicError> {
        for &(i, _) in &dofs {
            if self.u_free.get(i).copied().flatten().is_none() {
                return Err(HydraulicError::Driven { dof: i });
            }
        }
        for &(i, _) in &dofs {
            self.u_free[i] = None;
        }
        if mouth_pressure {
            let m = self.mouth_node();
            let tied = self.p_free[m];
            for f in self.p_free.iter_mut() {
                if tied.is_some() && *f == tied {
                    *f = None;
                }
            }
        }
        // Renumber the free unknowns compactly, u before p, in their old order.
        let mut old: Vec<usize> = self
            .u_free
            .iter()
            .chain(&self.p_free)
            .flatten()
            .copied()
            .collect();
        old.sort_unstable();
        old.dedup();
        let new_index = |i: usize| old.binary_search(&i).expect("an unknown in use");
        let n_u = old.partition_point(|&i| i < self.n_u);
        for f in self.u_free.iter_mut().chain(self.p_free.iter_mut()) {
            *f = f.map(new_index);
        }
        self.n_u = n_u;
        self.n = old.len();
        self.assembly = None;
        self.factor = None;
        self.condensed = None;
        self.refactor_flops = 0.0;
        self.driven = dofs;
        self.driven_mouth = mouth_pressure;
        Ok(self)
    }

    /// The linear algebra of this crack, for the next crack on the same
    /// mesh ([`Self::with_linear`]); this crack keeps none.
    pub fn take_linear(&mut self) -> LinearCache {
        LinearCache {
            numbering: Some((self.u_free.clone(), self.p_free.clone(), self.n_u, self.n)),
            assembly: self.assembly.take(),
            factor: self.factor.take(),
            condensed: self.condensed.take(),
            refactor_flops: std::mem::take(&mut self.refactor_flops),
            poro: None,
        }
    }

    /// [`Self::take_linear`] with the Biot system's assembly too, for the
    /// next crack on the same mesh ([`LinearCache::take_poro`]).
    pub fn into_linear(mut self) -> LinearCache {
        let mut cache = self.take_linear();
        cache.poro = Some(self.poro.into_parts());
        cache
    }

    /// Start from the linear algebra of an earlier crack ([`Self::take_linear`]),
    /// which the caller guarantees was built on the same mesh with the same
    /// material, boundary and drive (after [`Self::with_driven`]): the
    /// assembly, factor and condensation for a (Δt, c_M) hold for any
    /// history and load. Ignored when its free numbering is not this one.
    pub fn with_linear(mut self, cache: LinearCache) -> Self {
        let same = cache.numbering.as_ref().is_some_and(|(u, p, n_u, n)| {
            *u == self.u_free && *p == self.p_free && *n_u == self.n_u && *n == self.n
        });
        if same {
            self.assembly = cache.assembly;
            self.factor = cache.factor;
            self.condensed = cache.condensed;
            self.refactor_flops = cache.refactor_flops;
        }
        self
    }

    /// The drive's displacement d and mouth pressure at the end of the next
    /// step (for [`Self::with_driven`]; ignored where nothing is driven).
    pub fn set_drive(&mut self, displacement: f64, mouth_pressure: f64) {
        self.drive = [displacement, mouth_pressure];
    }

    /// Condense at the first iteration of each (Δt, c_M) instead of after
    /// the sparse factorizations have paid for it (module docs, "Linear
    /// algebra"): for a crack whose predecessor on an earlier mesh of the
    /// same problem condensed (its solves needed more iterations than the
    /// condensation's break-even, and so, by prediction, will this one's).
    pub fn with_condensed_start(mut self, at_once: bool) -> Self {
        self.condense_at_once = at_once;
        self
    }

    /// Replace the iteration settings.
    pub fn with_iteration(mut self, iteration: Iteration) -> Self {
        self.iteration = iteration;
        self
    }

    /// The Biot system underneath (its matrices, boundary data, residuals).
    pub fn poro(&self) -> &PoroSystem<'m> {
        &self.poro
    }

    /// The mesh.
    pub fn mesh(&self) -> &'m TriMesh {
        self.poro.mesh()
    }

    /// The cohesive history w_max (3 per crack edge).
    pub fn history(&self) -> &[f64] {
        &self.w_max
    }

    /// Iterations of the last converged step.
    pub fn iterations(&self) -> usize {
        self.iterations
    }

    /// What the solves cost since construction ([`SolveCounts`]).
    pub fn counts(&self) -> SolveCounts {
        self.counts
    }

    /// The corner node (plus face) that receives the injection.
    pub fn mouth_node(&self) -> usize {
        let e = &self.mesh().crack_edges[self.mouth.0];
        e.plus[self.mouth.1]
    }

    /// The station jumps of edge `e` in state `u` (raw flat displacements).
    fn edge_jumps(&self, e: usize, u: &[f64]) -> [Jump; 3] {
        let ce = &self.mesh().crack_edges[e];
        let get = |n: usize| [u[2 * n], u[2 * n + 1]];
        self.frames[e].jumps(ce.plus.map(get), ce.minus.map(get))
    }

    /// K_c, f_c and H_c at the iterate `u` (module docs).
    fn crack_terms(&self, u: &[f64], theta: f64) -> CrackTerms {
        let mesh = self.mesh();
        let mut t = CrackTerms {
            stiffness: Entries::with_capacity(48 * self.frames.len()),
            forces: Vec::with_capacity(12 * self.frames.len()),
            flow: Entries::with_capacity(4 * self.frames.len()),
        };
        for (e, ce) in mesh.crack_edges.iter().enumerate() {
            let f = &self.frames[e];
            let l = f.weights();
            let jumps = self.edge_jumps(e, u);
            for a in 0..3 {
                let s = station_law(&self.law, jumps[a], self.w_max[3 * e + a], theta);
                let dofs = [
                    2 * ce.plus[a],
                    2 * ce.plus[a] + 1,
                    2 * ce.minus[a],
                    2 * ce.minus[a] + 1,
                ];
                let k = station_stiffness(f, l[a], s.normal_stiffness, s.shear_stiffness);
                for i in 0..4 {
                    for j in 0..4 {
                        t.stiffness.push((dofs[i], dofs[j], k[i][j]));
                    }
                }
                // −ℓ Bᵀ (t − k w − t₀, t_s − k_s δ − t₀ₛ), t₀ = (σ₀ + p₀ m) n the
                // in-situ traction (t_s = k_s δ: the shear part is −t₀ₛ).
                let [sxx, syy, sxy] = self.in_situ;
                let (n, tan) = (f.normal, f.tangent);
                let t0 = [sxx * n[0] + sxy * n[1], sxy * n[0] + syy * n[1]];
                let t0n = t0[0] * n[0] + t0[1] * n[1];
                let t0s = t0[0] * tan[0] + t0[1] * tan[1];
                let r = s.normal_traction - s.normal_stiffness * jumps[a].opening - t0n;
                let g = station_force(f, l[a], r, -t0s);
                for i in 0..4 {
                    t.forces.push((dofs[i], -g[i]));
                }
            }
            let hc = f.lubrication(jumps.map(|j| j.opening), self.viscosity);
            let c = [ce.plus[0], ce.plus[2]];
            for i in 0..2 {
                for j in 0..2 {
                    t.flow.push((c[i], c[j], hc[i][j]));
                }
            }
        }
        t
    }

    /// The stations whose branch of the law differs between the iterates
    /// `from` and `to`: (station, branch at `from`, branch at `to`), the
    /// branches separated by the law's kinks (0 penalty: w ≤ 0 or intact
    /// below w_floor; 1 secant unloading; 2 softening envelope; 3 past w_c).
    fn branch_changes(&self, from: &[f64], to: &[f64]) -> Vec<(usize, u8, u8)> {
        let (wf, wc) = (self.law.w_floor(), self.law.critical_opening());
        let branch = |w: f64, m: f64| -> u8 {
            if w <= 0.0 || w.max(m) <= wf {
                0
            } else if w < m {
                1
            } else if w < wc {
                2
            } else {
                3
            }
        };
        let mut out = Vec::new();
        for e in 0..self.frames.len() {
            let (j0, j1) = (self.edge_jumps(e, from), self.edge_jumps(e, to));
            for a in 0..3 {
                let m = self.w_max[3 * e + a];
                let (b0, b1) = (branch(j0[a].opening, m), branch(j1[a].opening, m));
                if b0 != b1 {
                    out.push((3 * e + a, b0, b1));
                }
            }
        }
        out
    }

    /// The crack terms `t` in the free numbering, both triangles listed:
    /// K_c on free u × u and −σ² Δt H_c on free p × p, in the order of `t`.
    fn varying(&self, t: &CrackTerms, dt: f64, add: &mut dyn FnMut(usize, usize, f64)) {
        let sigma = self.poro.material().shear;
        let (uf, pf) = (&self.u_free, &self.p_free);
        for &(i, j, v) in &t.stiffness {
            if let (Some(r), Some(c)) = (uf[i], uf[j]) {
                add(r, c, v);
            }
        }
        for &(k, l, v) in &t.flow {
            if let (Some(r), Some(c)) = (pf[k], pf[l]) {
                add(r, c, -sigma * sigma * dt * v);
            }
        }
    }

    /// Assemble the step matrix with the crack terms `t` (module docs), with
    /// the inertia c_M M in the u block when `mass_coef` > 0, or its
    /// constant part alone (`zero`: the crack terms' slots at zero): poro's
    /// step matrix in this crack's numbering with the face coupling
    /// ([`PoroSystem::step_triplets`]), assembled once per (Δt, c_M), the
    /// crack terms added at every call ([`RepeatedAssembly`]). The matrix
    /// is the assembly's ([`Self::assembled`]).
    fn assemble(
        &mut self,
        t: &CrackTerms,
        zero: bool,
        dt: f64,
        mass_coef: f64,
    ) -> Result<(), FactorError> {
        let key = [dt, mass_coef];
        if self.assembly.as_ref().is_none_or(|a| a.0 != key) {
            let (uf, pf) = (&self.u_free, &self.p_free);
            let (sys, face) = (&self.poro, &self.face);
            let assembly = RepeatedAssembly::new(
                self.n,
                |add| sys.step_triplets(uf, pf, face, mass_coef, dt, add),
                |add| self.varying(t, dt, add),
            )?;
            self.assembly = Some((key, assembly));
            self.counts.assemblies += 1;
            self.condensed = None;
            self.refactor_flops = 0.0;
        }
        let mut values = Vec::with_capacity(t.stiffness.len() + t.flow.len());
        self.varying(t, dt, &mut |_, _, v| {
            values.push(if zero { 0.0 } else { v })
        });
        self.assembly
            .as_mut()
            .expect("assembled above")
            .1
            .assemble(&values)?;
        Ok(())
    }

    /// The matrix of the last [`Self::assemble`].
    fn assembled(&self) -> &crate::numerics::sparse::SymMatrix {
        self.assembly.as_ref().expect("assembled").1.matrix()
    }

    /// Factor the step matrix with the crack terms `t` (sparse LDLᵀ; the
    /// symbolic analysis is kept while the pattern holds, and a failed
    /// refactorization keeps the previous factor).
    fn factor(&mut self, t: &CrackTerms, dt: f64, mass_coef: f64) -> Result<(), FactorError> {
        self.assemble(t, false, dt, mass_coef)?;
        self.counts.numeric += 1;
        let a = self.assembly.as_ref().expect("assembled above").1.matrix();
        if let Some(f) = &mut self.factor {
            match f.refactor(a) {
                Err(FactorError::Pattern(_)) => {}
                other => {
                    self.refactor_flops += f.factor_flops();
                    return other;
                }
            }
        }
        let signs = self.pivot_signs();
        self.factor = None;
        self.counts.symbolic += 1;
        let f = LdltFactor::new(a, Some(signs))?;
        self.refactor_flops += f.factor_flops();
        self.factor = Some(f);
        Ok(())
    }

    /// Solve the step system with the crack terms `t` for the right-hand
    /// side `x` in place (module docs, "Linear algebra"): on the
    /// condensation when one holds for this (Δt, c_M), else by a sparse
    /// factorization, after which the step matrix is condensed once the
    /// factorizations of this (Δt, c_M) have cost as much as a condensation.
    ///
    /// On the condensation only the interface part x_I is solved for
    /// (`Ok(true)`: the rest of `x` keeps the right-hand side b_R, which
    /// [`Self::complete`] turns into x_R); a sparse factorization solves for
    /// all of x (`Ok(false)`).
    fn linear_solve(
        &mut self,
        t: &CrackTerms,
        dt: f64,
        mass_coef: f64,
        x: &mut [f64],
    ) -> Result<bool, FactorError> {
        let key = [dt, mass_coef];
        if self.assembly.as_ref().is_some_and(|a| a.0 != key) {
            self.condensed = None;
        }
        // A crack whose predecessor on an earlier mesh condensed condenses
        // before its first factorization here ([`Self::with_condensed_start`]).
        if self.condensed.is_none()
            && self.condense_at_once
            && self.iteration.condense
            && self.refactor_flops == 0.0
        {
            self.condense(t, dt, mass_coef)?;
        }
        if let Some(mut c) = self.condensed.take() {
            let delta = c.delta(self, t, dt)?;
            let r = c.schur.solve_interface_in_place(&c.active, &delta, x);
            self.condensed = Some(c);
            self.counts.condensed += 1;
            return r.map(|()| true);
        }
        self.factor(t, dt, mass_coef)?;
        let f = self.factor.as_ref().expect("factored above");
        f.solve_in_place(x);
        let (factor_flops, solve_flops) = (f.factor_flops(), f.solve_flops());
        // The condensation costs at least one factorization: until the
        // account holds that, the interface need not be gathered.
        if !(self.iteration.condense && self.refactor_flops >= factor_flops) {
            return Ok(false);
        }
        let interface = self.interface(t);
        let m = interface.len() as f64;
        let dense = m * m * m / 3.0 + 2.0 * m * m + 2.0 * solve_flops;
        let f = self.factor.as_ref().expect("factored above");
        let build = factor_flops + interface_schur_flops(f, &interface);
        if dense < factor_flops && self.refactor_flops >= build {
            self.condense(t, dt, mass_coef)?;
        }
        Ok(false)
    }

    /// The rest x_R of a solution of which [`Self::linear_solve`] solved the
    /// interface part only (`x`: x_I on the interface, b_R elsewhere).
    fn complete(&mut self, x: &mut [f64]) -> Result<(), FactorError> {
        self.condensed
            .as_mut()
            .expect("an interface-only solve is a condensed one")
            .schur
            .rest_from_interface(x)
    }

    /// Raw u DOFs and corner pressures known from the interface part of a
    /// solution alone: the condensation's interface unknowns and the
    /// prescribed values (all `true` without a condensation).
    fn interface_mask(&self) -> (Vec<bool>, Vec<bool>) {
        let on = |f: &Option<usize>| match (f, &self.condensed) {
            (Some(f), Some(c)) => c.pos[*f] != usize::MAX,
            _ => true,
        };
        (
            self.u_free.iter().map(on).collect(),
            self.p_free.iter().map(on).collect(),
        )
    }

    /// Condense the step matrix's constant part onto the interface of the
    /// crack terms `t` ([`InterfaceSchur`]); where that part alone is not
    /// quasi-definite, stay direct for this (Δt, c_M).
    fn condense(&mut self, t: &CrackTerms, dt: f64, mass_coef: f64) -> Result<(), FactorError> {
        let interface = self.interface(t);
        let n = self.n;
        let signs = self.pivot_signs();
        self.assemble(t, true, dt, mass_coef)?;
        match InterfaceSchur::new(self.assembled(), &signs, &interface) {
            Ok(schur) => {
                let mut pos = vec![usize::MAX; n];
                for (k, &i) in interface.iter().enumerate() {
                    pos[i] = k;
                }
                self.counts.condensations += 1;
                self.counts.symbolic += 1;
                self.counts.numeric += 1;
                self.condensed = Some(Condensed {
                    pos,
                    active: vec![true; interface.len()],
                    schur,
                });
            }
            // The constant part alone need not be quasi-definite (a
            // released path's openings are held by the springs only):
            // stay direct for this (Δt, c_M).
            Err(e) => {
                tracing::debug!(error = %e, "hydraulic crack: not condensed");
                self.refactor_flops = f64::NEG_INFINITY;
            }
        }
        Ok(())
    }

    /// The expected pivot sign of every free unknown: +1 for u, −1 for p
    /// (the quasi-definite step matrix).
    fn pivot_signs(&self) -> Vec<i8> {
        let mut signs = vec![1i8; self.n];
        signs[self.n_u..].iter_mut().for_each(|x| *x = -1);
        signs
    }

    /// The interface of a condensation: every free unknown the crack terms
    /// `t` touch (their pattern, the same at every iterate), the crack
    /// pressures (H_c) first so that the dense pivots check the whole
    /// matrix's inertia ([`InterfaceSchur`]), then the crack faces' u DOFs
    /// (K_c), each once in order of first appearance.
    fn interface(&self, t: &CrackTerms) -> Vec<usize> {
        let mut seen = vec![false; self.n];
        let mut out = Vec::new();
        let mut take = |f: Option<usize>, out: &mut Vec<usize>| {
            if let Some(f) = f
                && !seen[f]
            {
                seen[f] = true;
                out.push(f);
            }
        };
        for &(k, l, _) in &t.flow {
            take(self.p_free[k], &mut out);
            take(self.p_free[l], &mut out);
        }
        for &(i, j, _) in &t.stiffness {
            take(self.u_free[i], &mut out);
            take(self.u_free[j], &mut out);
        }
        out
    }

    /// The prescribed values ū, p̄ (zero at free DOFs), the driven ones
    /// from the drive.
    fn prescribed(&self) -> (Vec<f64>, Vec<f64>) {
        let (up, pp) = (
            self.poro.prescribed_displacements(),
            self.poro.prescribed_pressures(),
        );
        let d = self.poro.dofs();
        let mut ubar: Vec<f64> = (0..up.len())
            .map(|i| if d.u[i].is_none() { up[i] } else { 0.0 })
            .collect();
        let mut pbar: Vec<f64> = (0..pp.len())
            .map(|k| if d.p[k].is_none() { pp[k] } else { 0.0 })
            .collect();
        for &(i, factor) in &self.driven {
            ubar[i] = factor * self.drive[0];
        }
        if self.driven_mouth {
            for (k, p) in pbar.iter_mut().enumerate() {
                if self.p_free[k].is_none() && d.p[k].is_some() {
                    *p = self.drive[1];
                }
            }
        }
        (ubar, pbar)
    }

    /// f_p with the injection at the mouth.
    fn fluid_sources(&self) -> Vec<f64> {
        let mut f = self.poro.inflow().to_vec();
        f[self.mouth_node()] += self.injection;
        f
    }

    /// One backward-Euler step of length `dt` > 0 from `prev` (module docs);
    /// the history is not changed ([`Self::accept`]).
    pub fn step(&mut self, prev: &PoroState, dt: f64) -> Result<PoroState, HydraulicError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(PoroError::TimeStep(dt).into());
        }
        let mesh = self.mesh();
        if prev.u.len() != mesh.nodes.len() || prev.p.len() != mesh.corner_count {
            return Err(PoroError::StateSize {
                nodes: prev.u.len(),
                pressures: prev.p.len(),
                mesh_nodes: mesh.nodes.len(),
                mesh_corners: mesh.corner_count,
            }
            .into());
        }
        let (u, p) = self.solve(&prev.u_flat(), &prev.p, dt, None)?;
        Ok(PoroState { u: pairs(&u), p })
    }

    /// One GN22 step from `prev` over the integrator's Δt (module docs,
    /// "Dynamics"): the iteration of [`Self::step`] with the inertia c_M M in
    /// the matrix, the fluid balance in content form; the history is not
    /// changed ([`Self::accept`] with [`DynState::poro`]).
    pub fn step_dynamic(
        &mut self,
        prev: &DynState,
        gn22: Gn22,
    ) -> Result<DynState, HydraulicError> {
        gn22.validate()?;
        let mesh = self.mesh();
        prev.check_size(mesh)?;
        let flat = |x: &[[f64; 2]]| -> Vec<f64> { x.iter().flatten().copied().collect() };
        let (un, vn, an) = (flat(&prev.u), flat(&prev.v), flat(&prev.a));
        // Predictors (G2).
        let (mut v_hat, mut a_hat) = (vec![0.0; un.len()], vec![0.0; un.len()]);
        gn22.predict(&un, &vn, &an, &mut v_hat, &mut a_hat);
        let (u, p) = self.solve(
            &un,
            &prev.p,
            gn22.dt,
            Some((gn22.mass_coefficient(), &a_hat)),
        )?;
        // Correctors (G2).
        let (mut v, mut a) = (vec![0.0; u.len()], vec![0.0; u.len()]);
        gn22.correct(&u, &v_hat, &a_hat, &mut v, &mut a);
        Ok(DynState {
            u: pairs(&u),
            v: pairs(&v),
            a: pairs(&a),
            p,
        })
    }

    /// The crack iteration of one step from the flat (uₙ, pₙ) over `dt`;
    /// `inertia` = (c_M, ä̂) for GN22, `None` for backward Euler. Returns
    /// the flat u and p at tₙ₊₁.
    fn solve(
        &mut self,
        un: &[f64],
        pn: &[f64],
        dt: f64,
        inertia: Option<(f64, &[f64])>,
    ) -> Result<(Vec<f64>, Vec<f64>), HydraulicError> {
        self.counts.solves += 1;
        self.solved_flow = None;
        let sigma = self.poro.material().shear;
        let (ubar, pbar) = self.prescribed();
        let (nu_raw, np_raw) = (ubar.len(), pbar.len());
        let sys = &self.poro;
        // Q̃ = Q + F as one entry list.
        let coupling: Entries = sys.coupling().iter().chain(&self.face).copied().collect();
        // r_u⁰ = f_u − K ū + Q̃ p̄.
        let mut ru0 = sys.forces().to_vec();
        let mut ku = vec![0.0; nu_raw];
        sys.stiffness().mul_vec(&ubar, &mut ku);
        mul_add(&coupling, &pbar, &mut ru0);
        for (r, k) in ru0.iter_mut().zip(&ku) {
            *r -= k;
        }
        // GN22: − M (ä̂ + c_M ū) (the inertia of the prescribed motion too).
        let mass_coef = match inertia {
            Some((c_m, a_hat)) => {
                let z: Vec<f64> = a_hat.iter().zip(&ubar).map(|(a, b)| a + c_m * b).collect();
                let mut mz = vec![0.0; nu_raw];
                sys.mass().mul_vec(&z, &mut mz);
                for (r, m) in ru0.iter_mut().zip(&mz) {
                    *r -= m;
                }
                c_m
            }
            None => 0.0,
        };
        // r_p⁰ = −Δt f_p − Q̃ᵀ uₙ − S pₙ + Q̃ᵀ ū + (S + Δt H) p̄.
        let un = un.to_vec();
        let w: Vec<f64> = ubar.iter().zip(&un).map(|(b, n)| b - n).collect();
        let mut rp0: Vec<f64> = self.fluid_sources().iter().map(|f| -dt * f).collect();
        mul_t_add(&coupling, &w, &mut rp0);
        let dp: Vec<f64> = pbar.iter().zip(pn).map(|(b, n)| b - n).collect();
        let mut sp = vec![0.0; np_raw];
        sys.storage().mul_vec(&dp, &mut sp);
        let mut hp = vec![0.0; np_raw];
        sys.flow().mul_vec(&pbar, &mut hp);
        for k in 0..np_raw {
            rp0[k] += sp[k] + dt * hp[k];
        }
        let (tol, max_it) = (self.iteration.tolerance, self.iteration.max_iterations);
        let (u_free, p_free) = (self.u_free.clone(), self.p_free.clone());
        let mut guess = un;
        let mut p_guess = pn.to_vec();
        let mut theta = 1.0;
        let mut it = 0;
        let (mut du_rel, mut dp_rel) = (f64::NAN, f64::NAN);
        let mut secant = Secant::default();
        let mut last_change: Vec<(usize, u8, u8)> = Vec::new();
        while it < max_it {
            let terms = self.crack_terms(&guess, theta);
            // Right-hand side: r_u = r_u⁰ + f_c − K_c ū, r_p = r_p⁰ + Δt H_c p̄.
            let mut ru = ru0.clone();
            for &(i, f) in &terms.forces {
                ru[i] += f;
            }
            let mut kcu = vec![0.0; nu_raw];
            mul_add(&terms.stiffness, &ubar, &mut kcu);
            for (r, k) in ru.iter_mut().zip(&kcu) {
                *r -= k;
            }
            let mut rp = rp0.clone();
            let mut hcp = vec![0.0; np_raw];
            mul_add(&terms.flow, &pbar, &mut hcp);
            for k in 0..np_raw {
                rp[k] += dt * hcp[k];
            }
            let mut x = vec![0.0; self.n];
            for (i, f) in self.u_free.iter().enumerate() {
                if let Some(f) = f {
                    x[*f] += ru[i];
                }
            }
            for (k, f) in self.p_free.iter().enumerate() {
                if let Some(f) = f {
                    x[*f] += sigma * rp[k];
                }
            }
            let interface_only = match self.linear_solve(&terms, dt, mass_coef, &mut x) {
                Ok(only) => only,
                Err(FactorError::WrongInertia { .. } | FactorError::Singular { .. })
                    if theta > 0.0 && terms.stiffness.iter().any(|s| s.2 != 0.0) =>
                {
                    // A failed refactorization keeps the previous factor and its symbolic analysis.
                    secant = Secant::default();
                    last_change.clear();
                    theta = theta_below(theta);
                    tracing::debug!(
                        iteration = it,
                        theta,
                        "hydraulic crack: softening tangent scaled"
                    );
                    continue;
                }
                Err(e) => {
                    self.factor = None;
                    self.condensed = None;
                    return Err(e.into());
                }
            };
            self.counts.iterations += 1;
            if let Some(i) = x.iter().position(|v| !v.is_finite()) {
                return Err(FactorError::NonFinite(format!("unknown {i} of the solution")).into());
            }
            let unpack = |x: &[f64]| -> (Vec<f64>, Vec<f64>) {
                (
                    (0..nu_raw)
                        .map(|i| u_free[i].map_or(ubar[i], |f| x[f]))
                        .collect(),
                    (0..np_raw)
                        .map(|k| p_free[k].map_or(pbar[k], |f| sigma * x[f]))
                        .collect(),
                )
            };
            // On the condensation only the interface part of G(x_k) is
            // solved (module docs, "Linear algebra"): the corrections are
            // measured there, and the whole of G(x_k) and of x_k is formed
            // (two sparse solves) where that part has converged.
            let mask = interface_only.then(|| self.interface_mask());
            let (mut u, mut p) = unpack(&x);
            let mut m = Corrections::of(&u, &p, &guess, &p_guess, mask.as_ref());
            let mut converged = it > 0 && m.within(tol);
            if converged && interface_only {
                // x_k's interface part beside the same b_R.
                let (mu, mp) = mask.as_ref().expect("an interface-only solve");
                let mut xk = x.clone();
                for (i, f) in u_free.iter().enumerate() {
                    if let (Some(f), true) = (f, mu[i]) {
                        xk[*f] = guess[i];
                    }
                }
                for (k, f) in p_free.iter().enumerate() {
                    if let (Some(f), true) = (f, mp[k]) {
                        xk[*f] = p_guess[k] / sigma;
                    }
                }
                self.complete(&mut x)?;
                self.complete(&mut xk)?;
                (u, p) = unpack(&x);
                let (gu, gp) = unpack(&xk);
                m = Corrections::of(&u, &p, &gu, &gp, None);
                converged = m.within(tol);
            }
            let Corrections {
                du,
                dp: dpm,
                umax,
                pmax,
            } = m;
            (du_rel, dp_rel) = (du / umax, dpm / pmax);
            // Accelerate on the smooth tail (no station changed branch in
            // this correction nor the last) and where a station reverses
            // its last change of branch; a plain step while stations open
            // or close progressively (module docs).
            let change = self.branch_changes(&guess, &u);
            let reversed = change
                .iter()
                .any(|&(i, a, b)| last_change.contains(&(i, b, a)));
            let accelerate = reversed || (it > 1 && change.is_empty() && last_change.is_empty());
            tracing::trace!(
                iteration = it,
                theta,
                accelerate,
                du = du / umax,
                dp = dpm / pmax,
                "hydraulic crack iteration"
            );
            if converged {
                self.iterations = it;
                self.solved_flow = Some(terms.flow);
                return Ok((u, p));
            }
            (guess, p_guess) = secant.next(
                &guess,
                &p_guess,
                u,
                p,
                [umax, pmax],
                accelerate,
                mask.as_ref(),
            );
            last_change = change;
            it += 1;
        }
        Err(HydraulicError::NotConverged {
            iterations: max_it,
            dt,
            du: du_rel,
            dp: dp_rel,
        })
    }

    /// Accept `state` as the end of a step: w_max ← max(w_max, w) at every station.
    pub fn accept(&mut self, state: &PoroState) {
        let u = state.u_flat();
        for e in 0..self.frames.len() {
            let j = self.edge_jumps(e, &u);
            for a in 0..3 {
                let m = &mut self.w_max[3 * e + a];
                *m = m.max(j[a].opening);
            }
        }
    }

    /// The crack's stations in `state`, in polyline order (3 per edge).
    pub fn stations(&self, state: &PoroState) -> Vec<CrackStation> {
        let mesh = self.mesh();
        let u = state.u_flat();
        let mut out = Vec::with_capacity(3 * self.frames.len());
        for (e, ce) in mesh.crack_edges.iter().enumerate() {
            let j = self.edge_jumps(e, &u);
            let (p0, p1) = (state.p[ce.plus[0]], state.p[ce.plus[2]]);
            for a in 0..3 {
                out.push(CrackStation {
                    edge: e,
                    local: a,
                    point: mesh.nodes[ce.plus[a]],
                    arc_length: self.arc[e] + 0.5 * a as f64 * self.frames[e].length,
                    opening: j[a].opening,
                    slip: j[a].slip,
                    pressure: p0 + 0.5 * a as f64 * (p1 - p0),
                    w_max: self.w_max[3 * e + a],
                });
            }
        }
        out
    }

    /// The opening at the mouth station (the CMOD of an edge notch; at the
    /// injection point of a centre notch).
    pub fn cmod(&self, state: &PoroState) -> f64 {
        let (e, a) = self.mouth;
        self.edge_jumps(e, &state.u_flat())[a].opening
    }

    /// The crack pressure at the mouth.
    pub fn mouth_pressure(&self, state: &PoroState) -> f64 {
        state.p[self.mouth_node()]
    }

    /// The length of each wing of the crack from the mouth, by the accepted
    /// history: the arc-length distance to the cohesive front, the farthest
    /// station past the peak of the law (w_max ≥ w_floor) interpolated
    /// towards the next one, as the cohesive FEM's `crack_length`; 0 for a
    /// wing with no such station. One wing for an edge notch, two for a
    /// centre notch (towards the polyline's start, then towards its end).
    pub fn crack_lengths(&self) -> Vec<f64> {
        let (e, a) = self.mouth;
        let total: f64 = self.frames.iter().map(|f| f.length).sum();
        let s_mouth = self.arc[e] + 0.5 * a as f64 * self.frames[e].length;
        let at_mouth = |s: f64| (s - s_mouth).abs() <= 1e-12 * total;
        let mut wings = [Vec::new(), Vec::new()];
        for (i, f) in self.frames.iter().enumerate() {
            for k in 0..3 {
                let s = self.arc[i] + 0.5 * k as f64 * f.length;
                let w = self.w_max[3 * i + k];
                if s < s_mouth || at_mouth(s) {
                    wings[0].push(((s_mouth - s).max(0.0), w));
                }
                if s > s_mouth || at_mouth(s) {
                    wings[1].push(((s - s_mouth).max(0.0), w));
                }
            }
        }
        let wf = self.law.w_floor();
        wings
            .into_iter()
            .filter(|w| w.len() > 1)
            .map(|mut w| {
                w.sort_by(|x, y| x.0.total_cmp(&y.0));
                match (0..w.len() - 1).rev().find(|&j| w[j].1 >= wf) {
                    Some(j) => {
                        let ((x0, w0), (x1, w1)) = (w[j], w[j + 1]);
                        let w1 = w1.max(0.0);
                        if w0 > w1 {
                            x0 + (x1 - x0) * (w0 - wf) / (w0 - w1)
                        } else {
                            x1
                        }
                    }
                    None => 0.0,
                }
            })
            .collect()
    }

    /// ∫ w ds over the crack.
    pub fn crack_volume(&self, state: &PoroState) -> f64 {
        let u = state.u_flat();
        (0..self.frames.len())
            .map(|e| self.frames[e].volume(self.edge_jumps(e, &u).map(|j| j.opening)))
            .sum()
    }

    /// The fluid volumes of the step `prev` → `next` over `dt` (module docs),
    /// `next` the last solve's result (its crack flow H_c is the solve's).
    pub fn balance(&self, prev: &PoroState, next: &PoroState, dt: f64) -> FluidBalance {
        let sys = &self.poro;
        let np = self.mesh().corner_count;
        let du: Vec<f64> = next
            .u_flat()
            .iter()
            .zip(prev.u_flat())
            .map(|(a, b)| a - b)
            .collect();
        let dp: Vec<f64> = next.p.iter().zip(&prev.p).map(|(a, b)| a - b).collect();
        let mut qdu = vec![0.0; np];
        mul_t_add(sys.coupling(), &du, &mut qdu);
        let mut fdu = vec![0.0; np];
        mul_t_add(&self.face, &du, &mut fdu);
        let mut sdp = vec![0.0; np];
        sys.storage().mul_vec(&dp, &mut sdp);
        let mut hp = vec![0.0; np];
        sys.flow().mul_vec(&next.p, &mut hp);
        // H_c as the last solve's matrix held it (from the iterate before
        // the converged one): the fluid rows at the free pressures hold
        // with it exactly, so the residual at a prescribed crack pressure
        // (the mouth of the dynamic hydraulic case) is the volume let in
        // there to round-off. H_c(w) of `next` itself differs by the
        // iteration's tolerance, and Σ_k (H_c p)_k = 0 over all nodes moves
        // that difference onto the prescribed ones (an imbalance ≈ 10⁻⁷).
        let computed;
        let flow = match &self.solved_flow {
            Some(f) => f,
            None => {
                computed = self.crack_terms(&next.u_flat(), 0.0).flow;
                &computed
            }
        };
        let mut hcp = vec![0.0; np];
        mul_add(flow, &next.p, &mut hcp);
        let f = self.fluid_sources();
        let side = sys.inflow();
        // The full residual per node; at prescribed nodes, the volume let in.
        let r = |k: usize| qdu[k] + fdu[k] + sdp[k] + dt * (hp[k] + hcp[k] - f[k]);
        let prescribed = |k: usize| self.p_free[k].is_none();
        let on_crack = |k: usize| self.crack_nodes.binary_search(&k).is_ok();
        FluidBalance {
            injected: dt * self.injection,
            boundary_inflow: dt * side.iter().sum::<f64>(),
            drained_inflow: (0..np).filter(|&k| prescribed(k)).map(r).sum(),
            crack_drained_inflow: (0..np)
                .filter(|&k| prescribed(k) && on_crack(k))
                .map(r)
                .sum(),
            crack_volume_change: self.crack_volume(next) - self.crack_volume(prev),
            matrix_volume_change: qdu.iter().sum(),
            storage_change: sdp.iter().sum(),
            leak_off: self
                .crack_nodes
                .iter()
                .map(|&k| qdu[k] + sdp[k] + dt * (hp[k] - side[k]))
                .sum(),
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::numerics::tri::mesh::{CrackedDomain, MeshSizing, generate};
    use crate::solvers::cohesive::interface::lumped_weights;
    use crate::solvers::crack_path::poro::{PressureCondition, SideCondition};

    const LAW: CohesiveLaw = CohesiveLaw::Linear {
        tensile_strength: 1e6,
        fracture_energy: 20.0,
    };

    /// A centre crack of length 1 through the centre of a 4 × 4 square at
    /// `angle_deg` to x, a vertex at the centre.
    fn centre_crack(angle_deg: f64, h: f64) -> TriMesh {
        let (s, c) = angle_deg.to_radians().sin_cos();
        let domain = CrackedDomain {
            width: 4.0,
            height: 4.0,
            crack: vec![
                [2.0 - 0.5 * c, 2.0 - 0.5 * s],
                [2.0, 2.0],
                [2.0 + 0.5 * c, 2.0 + 0.5 * s],
            ],
        };
        let sizing = MeshSizing {
            h_tip: h,
            h_crack: h,
            h_far: 0.8,
            grading: 0.3,
            min_angle_deg: 25.0,
        };
        generate(&domain, &sizing).unwrap()
    }

    /// An edge notch of two segments from the mouth (0, 2) on the left side
    /// of a 4 × 4 square, h = 0.1 on the crack.
    fn edge_notch_mesh() -> TriMesh {
        let domain = CrackedDomain {
            width: 4.0,
            height: 4.0,
            crack: vec![[0.0, 2.0], [0.6, 2.2], [1.0, 2.3]],
        };
        let sizing = MeshSizing {
            h_tip: 0.1,
            h_crack: 0.1,
            h_far: 0.8,
            grading: 0.3,
            min_angle_deg: 25.0,
        };
        generate(&domain, &sizing).unwrap()
    }

    /// Bottom clamped, the other sides traction-free; the top drained (p = 0) when `drained`.
    fn boundary(drained: bool) -> Boundary {
        let top = if drained {
            SideCondition {
                pressure: PressureCondition::Prescribed(0.0),
                ..SideCondition::FREE
            }
        } else {
            SideCondition::FREE
        };
        Boundary {
            bottom: SideCondition {
                displacement: [Some(0.0), Some(0.0)],
                ..SideCondition::FREE
            },
            right: SideCondition::FREE,
            top,
            left: SideCondition::FREE,
        }
    }

    /// The middle 60 % of the crack released (w_max = 2 w_c), the rest intact.
    fn notch_history(mesh: &TriMesh) -> Vec<f64> {
        let total: f64 = mesh
            .crack_edges
            .iter()
            .map(|e| EdgeFrame::new(mesh.nodes[e.plus[0]], mesh.nodes[e.plus[2]]).length)
            .sum();
        let mut s = 0.0;
        let mut out = Vec::new();
        for e in &mesh.crack_edges {
            let h = EdgeFrame::new(mesh.nodes[e.plus[0]], mesh.nodes[e.plus[2]]).length;
            for a in 0..3 {
                let x = s + 0.5 * a as f64 * h;
                let released = (x - 0.5 * total).abs() < 0.3 * total;
                out.push(if released {
                    2.0 * LAW.critical_opening()
                } else {
                    0.0
                });
            }
            s += h;
        }
        out
    }

    /// α ∮ Δu·n ds over the outer boundary (Simpson on each P2 edge: exact).
    fn outer_volume_change(mesh: &TriMesh, du: &[[f64; 2]], alpha: f64) -> f64 {
        let mut v = 0.0;
        for b in &mesh.boundary_edges {
            let (pa, pz) = (mesh.nodes[b.nodes[0]], mesh.nodes[b.nodes[2]]);
            let (dx, dy) = (pz[0] - pa[0], pz[1] - pa[1]);
            let len = dx.hypot(dy);
            // Counter-clockwise traversal: the outward normal is (dy, −dx)/len.
            let n = [dy / len, -dx / len];
            for (k, w) in lumped_weights(len).iter().enumerate() {
                let d = du[b.nodes[k]];
                v += w * (d[0] * n[0] + d[1] * n[1]);
            }
        }
        alpha * v
    }

    /// Issue 23 verification 4 on a fixed mesh: at every step injected +
    /// side inflow + drained inflow = crack volume change + matrix pore-volume
    /// change + storage change, and, on the crack's stations, injected =
    /// crack volume change + leak-off, within 10⁻⁶ of the largest term; the
    /// matrix pore-volume change Σ QᵀΔu equals the geometric
    /// α (∮_outer Δu·n ds − Δ∫ w ds) (10⁻⁹: both exact for P2). Three
    /// media (impermeable incompressible; permeable with leak-off, drained
    /// top; compressible fluid 1/M > 0), straight and inclined (30°) cracks,
    /// the middle 60 % of the crack released and the rest intact (so the
    /// cohesive law works at the ends). Measured: every imbalance ≤ 5·10⁻¹⁵.
    /// The permeable media must leak off: over the four steps the leak-off
    /// is 0.028 (k/μ = 10⁻¹²) and 0.010 (10⁻¹³) of the injected volume, bound
    /// 0.005; the impermeable medium's −0.007/−0.005 is the P1 test
    /// functions of the crack stations seeing the adjacent elements' volume
    /// change (the discrete leak-off of an incompressible matrix).
    #[test]
    fn fluid_volume_is_conserved_at_every_step() {
        let base = PoroMaterial {
            shear: 6e9,
            nu: 0.2,
            biot_coefficient: 1.0,
            biot_modulus: f64::INFINITY,
            mobility: 0.0,
            density: 2400.0,
        };
        let sets = [
            ("impermeable incompressible", base, false),
            (
                "permeable, drained top",
                PoroMaterial {
                    mobility: 1e-12,
                    ..base
                },
                true,
            ),
            (
                "compressible fluid",
                PoroMaterial {
                    biot_coefficient: 0.8,
                    biot_modulus: 2e10,
                    mobility: 1e-13,
                    ..base
                },
                true,
            ),
        ];
        for angle in [0.0, 30.0] {
            let mesh = centre_crack(angle, 0.1);
            for (name, material, drained) in sets {
                let mut crack = HydraulicCrack::new(
                    &mesh,
                    material,
                    &boundary(drained),
                    LAW,
                    1e-3,
                    1e-5,
                    notch_history(&mesh),
                )
                .unwrap();
                let mut prev = PoroState::zeros(&mesh);
                let (mut leaked, mut injected) = (0.0, 0.0);
                for (i, dt) in [0.05, 0.1, 0.2, 0.4].into_iter().enumerate() {
                    let next = crack.step(&prev, dt).unwrap();
                    let b = crack.balance(&prev, &next, dt);
                    let du: Vec<[f64; 2]> = next
                        .u
                        .iter()
                        .zip(&prev.u)
                        .map(|(a, b)| [a[0] - b[0], a[1] - b[1]])
                        .collect();
                    let geometric = outer_volume_change(&mesh, &du, material.biot_coefficient)
                        - material.biot_coefficient * b.crack_volume_change;
                    let scale = b.injected;
                    eprintln!(
                        "{angle}° {name} step {i}: {b:?}, imbalance {:.1e}, crack {:.1e}, geometric {:.1e}, {} iterations, mouth p {:.4e}",
                        b.imbalance(),
                        b.crack_imbalance(),
                        (b.matrix_volume_change - geometric).abs() / scale,
                        crack.iterations(),
                        crack.mouth_pressure(&next)
                    );
                    assert!(b.imbalance() < 1e-6, "{angle}° {name} step {i}: {b:?}");
                    assert!(
                        b.crack_imbalance() < 1e-6,
                        "{angle}° {name} step {i}: {b:?}"
                    );
                    assert!(
                        (b.matrix_volume_change - geometric).abs() < 1e-9 * scale,
                        "{angle}° {name} step {i}: {} vs {geometric}",
                        b.matrix_volume_change
                    );
                    assert!(b.crack_volume_change > 0.1 * b.injected, "{b:?}");
                    leaked += b.leak_off;
                    injected += b.injected;
                    if material.storage() > 0.0 {
                        assert!(b.storage_change.abs() > 1e-4 * b.injected, "{b:?}");
                    }
                    let before = crack.history().to_vec();
                    assert_eq!(crack.history(), &before[..], "history changed by step");
                    crack.accept(&next);
                    prev = next;
                }
                eprintln!(
                    "{angle}° {name}: leak-off {:.3} of the injected volume",
                    leaked / injected
                );
                if material.mobility > 0.0 {
                    assert!(
                        leaked > 0.005 * injected,
                        "{angle}° {name}: leak-off {leaked:e}"
                    );
                }
            }
        }
    }

    /// A centre crack of half-length a = 1 at `angle_deg` through the
    /// centre of a W × W square, a vertex at its centre; sizes as the dry
    /// Griffith test (h_crack = 2.5 h_tip, grading 0.2).
    fn griffith_mesh(width: f64, h_tip: f64, angle_deg: f64) -> TriMesh {
        let (s, c) = angle_deg.to_radians().sin_cos();
        let m = 0.5 * width;
        let domain = CrackedDomain {
            width,
            height: width,
            crack: vec![[m - c, m - s], [m, m], [m + c, m + s]],
        };
        let sizing = MeshSizing {
            h_tip,
            h_crack: 2.5 * h_tip,
            h_far: 0.1 * width,
            grading: 0.2,
            min_angle_deg: 25.0,
        };
        generate(&domain, &sizing).unwrap()
    }

    /// Rollers on the bottom (u_y) and the left (u_x), the other sides free:
    /// no rigid motion, compatible with the uniform state that the
    /// superposition removes.
    fn griffith_boundary() -> Boundary {
        let roller = |d: usize| {
            let mut disp = [None, None];
            disp[d] = Some(0.0);
            SideCondition {
                displacement: disp,
                ..SideCondition::FREE
            }
        };
        Boundary {
            bottom: roller(1),
            left: roller(0),
            right: SideCondition::FREE,
            top: SideCondition::FREE,
        }
    }

    /// Sneddon's errors of the pressurised crack in the undrained medium:
    /// (CMOD / (4 p a/E′) − 1, max |w − w_S|/w(0) beyond 0.05 a of the tips,
    /// max |p − p_mouth|/p_mouth along the crack).
    fn undrained_sneddon(width: f64, h_tip: f64, angle_deg: f64) -> (f64, f64, f64) {
        let (g, p0) = (1e9, 1e6);
        let material = PoroMaterial {
            shear: g,
            nu: 0.2,
            biot_coefficient: 1.0,
            biot_modulus: f64::INFINITY,
            // Nearly impermeable (the cohesive FEM's undrained Sneddon): k/μ = 0
            // leaves the pressure block empty off the crack, and at h_tip = 0.02
            // a Schur pivot falls below the factor's relative tolerance.
            mobility: 1e-18,
            density: 2000.0,
        };
        let e_u = 4.0 * g; // E′ = 2G/(1 − ν_u), ν_u = ½
        let mesh = griffith_mesh(width, h_tip, angle_deg);
        let boundary = griffith_boundary();
        // Released everywhere (w_max = 2 w_c): no cohesion, only the closing penalty.
        let released = vec![2.0 * LAW.critical_opening(); 3 * mesh.crack_edges.len()];
        // The volume of Sneddon's crack at p₀, 2π p₀ a²/E′, injected in one step;
        // a viscosity low enough that the crack pressure is uniform (to 10⁻⁴;
        // much lower makes the crack rows' cubic-law entries, σ²Δt w³/(12μh),
        // swamp their pivots: at μ = 10⁻⁹ the factor calls the matrix singular).
        let volume = 2.0 * std::f64::consts::PI * p0 / e_u;
        let mut crack =
            HydraulicCrack::new(&mesh, material, &boundary, LAW, 1e-6, volume, released).unwrap();
        let s = crack.step(&PoroState::zeros(&mesh), 1.0).unwrap();
        let p = crack.mouth_pressure(&s);
        let w0 = 4.0 * p / e_u;
        let stations = crack.stations(&s);
        let total = stations.last().map_or(0.0, |st| st.arc_length);
        let (mut profile, mut spread) = (0.0f64, 0.0f64);
        for st in &stations {
            let x = st.arc_length - 0.5 * total;
            let exact = w0 * (1.0 - x * x).max(0.0).sqrt();
            if 1.0 - x.abs() > 0.05 {
                profile = profile.max((st.opening - exact).abs() / w0);
            }
            spread = spread.max((st.pressure - p).abs() / p);
        }
        let cmod = crack.cmod(&s) / w0 - 1.0;
        eprintln!(
            "undrained Sneddon W {width} h_tip {h_tip} angle {angle_deg}°: {} elements, {} iterations, p/p₀ {:.4}, CMOD error {cmod:+.2e}, profile {profile:.2e}, pressure spread {spread:.1e}",
            mesh.elements.len(),
            crack.iterations(),
            p / p0
        );
        (cmod, profile, spread)
    }

    /// Issue 23 step 3: a released (traction-free) centre crack pressurised
    /// by injection in a nearly impermeable (k/μ = 10⁻¹⁸ m²/(Pa·s), one step
    /// of 1 s: a diffusion length of 10⁻⁴ a), incompressible (undrained) medium
    /// opens as Sneddon's crack with E′ = 4G (ν_u = ½), w = (4p/E′)√(a² − x²),
    /// p the computed (uniform) crack pressure, mirroring the cohesive FEM's
    /// undrained Sneddon; horizontal and inclined (30°), two refinements.
    /// Tolerances from the dry Griffith test on the same meshes (the
    /// superposition makes this problem the remote-tension one): the profile
    /// error beyond 0.05 a converges at first order in h_tip (measured ratio
    /// per halving 0.47 at 0°, 0.60 at 30°: bound 0.7) and is below 1 % at
    /// h_tip = 0.02 a (measured 0.52 %, 0.46 %); the CMOD error stays within
    /// the finite plate's (πa/W)² = 6.2·10⁻³ plus the profile error
    /// (measured +5.0·10⁻³, +3.3·10⁻³ at 0°, +3.6·10⁻³, +2.7·10⁻³ at 30°); the
    /// crack pressure is uniform to 10⁻⁴ (measured 6·10⁻⁶).
    #[test]
    fn pressurised_crack_opens_as_undrained_sneddon() {
        let width = 40.0;
        let bound = (std::f64::consts::PI / width).powi(2);
        for angle in [0.0, 30.0] {
            let coarse = undrained_sneddon(width, 0.04, angle);
            let fine = undrained_sneddon(width, 0.02, angle);
            for (cmod, profile, spread) in [coarse, fine] {
                assert!(spread < 1e-4, "{angle}°: pressure not uniform: {spread:e}");
                assert!(cmod.abs() < bound + profile, "{angle}°: CMOD {cmod:e}");
            }
            assert!(fine.1 < 0.7 * coarse.1, "{angle}°: {coarse:?} → {fine:?}");
            assert!(fine.1 < 1e-2, "{angle}°: {fine:?}");
        }
    }

    /// The released Griffith crack of [`undrained_sneddon`] (W = 40 a,
    /// h_tip = 0.04 a, at 30°) with the injected volume `volume` and the
    /// in-situ stress given in the crack's frame (normal σ_nn, shear σ_ns;
    /// tension positive): the mouth pressure and the stations.
    fn griffith_in_situ(h_tip: f64, volume: f64, snn: f64, sns: f64) -> (f64, Vec<CrackStation>) {
        let material = PoroMaterial {
            shear: 1e9,
            nu: 0.2,
            biot_coefficient: 1.0,
            biot_modulus: f64::INFINITY,
            mobility: 1e-18,
            density: 2000.0,
        };
        let mesh = griffith_mesh(40.0, h_tip, 30.0);
        let boundary = griffith_boundary();
        let released = vec![2.0 * LAW.critical_opening(); 3 * mesh.crack_edges.len()];
        let (sn, cs) = 30f64.to_radians().sin_cos();
        let (n, t) = ([-sn, cs], [cs, sn]);
        // σ₀ = σ_nn n nᵀ + σ_ns (n tᵀ + t nᵀ).
        let at = |i: usize, j: usize| snn * n[i] * n[j] + sns * (n[i] * t[j] + t[i] * n[j]);
        let stress = [at(0, 0), at(1, 1), at(0, 1)];
        let mut crack =
            HydraulicCrack::new(&mesh, material, &boundary, LAW, 1e-6, volume, released)
                .unwrap()
                .with_in_situ(stress, 0.0);
        let s = crack.step(&PoroState::zeros(&mesh), 1.0).unwrap();
        (crack.mouth_pressure(&s), crack.stations(&s))
    }

    /// The in-situ stress is the superposition of fracture mechanics
    /// ([`HydraulicCrack::with_in_situ`]), two closed forms on the inclined
    /// (30°) Griffith crack of [`undrained_sneddon`] at h_tip = 0.04 a
    /// (E′ = 4G undrained):
    /// * a normal compression S = 0.5 MPa on the crack plane and the
    ///   injected volume of Sneddon's crack at 1 MPa: the crack pressure is S
    ///   plus that of the same crack without the in-situ stress, and the
    ///   openings are the same, to the mesh's error (measured: the shift off
    ///   S by −1.0·10⁻³ S, the openings by 8.7·10⁻³ w(0); bounds 2·10⁻³ and
    ///   1.5·10⁻², about the Sneddon profile error of this mesh, 0.9 %: the
    ///   undrained matrix pressure next to the crack, one element wide,
    ///   differs between the two);
    /// * an in-situ shear τ = 0.5 MPa on the crack plane, the faces released
    ///   (frictionless) and nothing injected: the slip is Sneddon's mode II
    ///   profile δ = (4τ/E′)√(a² − x²) beyond 0.05 a of the tips within 2 %
    ///   (measured 1.47 %), and the faces stay closed (|w| below 10⁻² of the
    ///   slip; measured 2.3·10⁻³).
    ///
    /// With the in-situ load left off (or applied with the wrong sign) the
    /// shift is 0 (or −S) and the slip 0 (or −δ): both checks fail.
    #[test]
    fn in_situ_stress_is_the_superposition_of_fracture_mechanics() {
        let (shift, dw) = in_situ_compression(0.04);
        assert!(shift.abs() < 2e-3, "shift {shift:e}");
        assert!(dw < 1.5e-2, "max |Δw|/w0 {dw}");
        let (profile, open) = in_situ_shear(0.04);
        assert!(profile < 0.02, "{profile}");
        assert!(open < 1e-2, "{open}");
    }

    /// The compression case of
    /// [`in_situ_stress_is_the_superposition_of_fracture_mechanics`] at
    /// `h_tip`: (shift/S − 1, max |Δw|/w(0)).
    fn in_situ_compression(h: f64) -> (f64, f64) {
        let e_u = 4.0e9;
        let volume = 2.0 * std::f64::consts::PI * 1e6 / e_u;
        let big_s = 0.5e6;
        let (pa, a) = griffith_in_situ(h, volume, 0.0, 0.0);
        let (pb, b) = griffith_in_situ(h, volume, -big_s, 0.0);
        let w0 = a.iter().map(|st| st.opening).fold(0.0, f64::max);
        let dw = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x.opening - y.opening).abs())
            .fold(0.0, f64::max);
        let shift = (pb - pa) / big_s - 1.0;
        eprintln!(
            "in-situ compression h_tip {h}: p {pa:.6e} → {pb:.6e} (shift/S − 1 {shift:+.2e}), max |Δw|/w0 {:.2e}",
            dw / w0
        );
        (shift, dw / w0)
    }

    /// The shear case of
    /// [`in_situ_stress_is_the_superposition_of_fracture_mechanics`] at
    /// `h_tip`: (the slip's error against Sneddon's mode II beyond 0.05 a
    /// of the tips, max |w|, both relative to 4τa/E′).
    fn in_situ_shear(h: f64) -> (f64, f64) {
        let (e_u, tau) = (4.0e9, 0.5e6);
        let (_, c) = griffith_in_situ(h, 0.0, 0.0, tau);
        let d0 = 4.0 * tau / e_u;
        let total = c.last().map_or(0.0, |st| st.arc_length);
        let (mut profile, mut open) = (0.0f64, 0.0f64);
        for st in &c {
            let x = st.arc_length - 0.5 * total;
            if 1.0 - x.abs() > 0.05 {
                let exact = d0 * (1.0 - x * x).max(0.0).sqrt();
                profile = profile.max((st.slip.abs() - exact).abs() / d0);
            }
            open = open.max(st.opening.abs());
        }
        eprintln!(
            "in-situ shear h_tip {h}: slip profile error {profile:.2e}, max |w| {:.2e} of 4τa/E′",
            open / d0
        );
        (profile, open / d0)
    }

    /// The in-situ shear case on the finer mesh (h_tip = 0.02 a), where
    /// the plain Picard iteration did not converge (200 iterations: with
    /// every branch fixed its correction grew by about 0.5 % per
    /// iteration, one closed station flipping between contact and open;
    /// module docs, "One step"): it converges with the secant step, and
    /// the slip is Sneddon's mode II profile within the coarse mesh's 2 %
    /// (measured 1.17 %) with the faces closed (|w| below 10⁻² of
    /// the slip; measured 2.3·10⁻³).
    #[test]
    fn in_situ_shear_converges_on_the_finer_mesh() {
        let (profile, open) = in_situ_shear(0.02);
        assert!(profile < 0.02, "{profile}");
        assert!(open < 1e-2, "{open}");
    }

    /// The in-situ compression case at h_tip = 0.02 a (188 iterations with
    /// the kink cut, 54 now; module docs): the shift and the openings within
    /// the coarse mesh's bounds (measured −4.7·10⁻⁴ S and 5.4·10⁻³ w(0)).
    /// *Ignored* (about 9 s in release):
    /// `cargo test --release --lib in_situ_compression_on_the_finer_mesh -- --ignored`.
    #[test]
    #[ignore]
    fn in_situ_compression_on_the_finer_mesh() {
        let (shift, dw) = in_situ_compression(0.02);
        assert!(shift.abs() < 2e-3, "shift {shift:e}");
        assert!(dw < 1.5e-2, "max |Δw|/w0 {dw}");
    }

    /// The KGD conditions of `kgd_cohesive_smoke` in the full domain: a
    /// 300 m × 300 m square (the quarter model's 150 m × 150 m mirrored),
    /// clamped and drained on all sides, a straight crack polyline
    /// pre-meshed along y = 150 m over |x − 150| ≤ 4 m (edges of 0.2 m, the
    /// smoke's segments), its notch |x − 150| < 0.4 m released and the rest
    /// intact (intrinsic: the cohesive law opens it), Q₀ = 2Q = 2·10⁻⁴ m²/s
    /// at the centre, Δt = 0.2 s. Returns per step (t, L, CMOD, p_mouth), L
    /// the mean of the two wings.
    fn kgd_fixed_path(steps: usize) -> Vec<[f64; 4]> {
        kgd_fixed_path_with(steps, Iteration::default()).0
    }

    /// [`kgd_fixed_path`] with the crack iteration's settings `iteration`:
    /// also the iterations of every step and the solve counts.
    fn kgd_fixed_path_with(
        steps: usize,
        iteration: Iteration,
    ) -> (Vec<[f64; 4]>, Vec<usize>, SolveCounts) {
        let law = CohesiveLaw::Linear {
            tensile_strength: 1e6,
            fracture_energy: 20.0,
        };
        let material = PoroMaterial {
            shear: 6e9,
            nu: 0.2,
            biot_coefficient: 1.0,
            biot_modulus: f64::INFINITY,
            mobility: 1e-18,
            density: 2400.0,
        };
        let (width, c, half) = (300.0, 150.0, 4.0);
        let domain = CrackedDomain {
            width,
            height: width,
            crack: vec![[c - half, c], [c, c], [c + half, c]],
        };
        let sizing = MeshSizing {
            h_tip: 0.2,
            h_crack: 0.2,
            h_far: 20.0,
            grading: 0.3,
            min_angle_deg: 25.0,
        };
        let mesh = generate(&domain, &sizing).unwrap();
        let longest = mesh
            .crack_edges
            .iter()
            .map(|e| EdgeFrame::new(mesh.nodes[e.plus[0]], mesh.nodes[e.plus[2]]).length)
            .fold(0.0, f64::max);
        eprintln!(
            "KGD fixed path: {} elements, {} crack edges, mean {:.4} m, longest {longest:.4} m",
            mesh.elements.len(),
            mesh.crack_edges.len(),
            2.0 * half / mesh.crack_edges.len() as f64
        );
        // The lengths compared are quantized by the cohesive FEM's 0.1 m node
        // spacing and our station spacing (half an edge): the tolerance below.
        assert!(longest <= 0.125 + 1e-9, "crack edges up to {longest} m");
        let side = SideCondition {
            displacement: [Some(0.0), Some(0.0)],
            pressure: PressureCondition::Prescribed(0.0),
            ..SideCondition::FREE
        };
        let boundary = Boundary {
            bottom: side,
            right: side,
            top: side,
            left: side,
        };
        let wc = law.critical_opening();
        let history: Vec<f64> = mesh
            .crack_edges
            .iter()
            .flat_map(|e| {
                let (a, b) = (mesh.nodes[e.plus[0]], mesh.nodes[e.plus[2]]);
                [a, [0.5 * (a[0] + b[0]), a[1]], b]
            })
            .map(|p| {
                if (p[0] - c).abs() < 0.4 - 1e-9 {
                    2.0 * wc
                } else {
                    0.0
                }
            })
            .collect();
        let mut crack = HydraulicCrack::new(&mesh, material, &boundary, law, 1e-3, 2e-4, history)
            .unwrap()
            .with_iteration(iteration);
        let mouth = mesh.nodes[crack.mouth_node()];
        assert_eq!(mouth, [c, c]);
        let dt = 0.2;
        let mut state = PoroState::zeros(&mesh);
        let mut out = Vec::new();
        let mut iterations = Vec::new();
        for k in 1..=steps {
            let next = crack.step(&state, dt).unwrap();
            crack.accept(&next);
            let b = crack.balance(&state, &next, dt);
            assert!(b.imbalance() < 1e-6 && b.crack_imbalance() < 1e-6, "{b:?}");
            let wings = crack.crack_lengths();
            assert_eq!(wings.len(), 2, "a centre notch has two wings");
            let l = 0.5 * (wings[0] + wings[1]);
            let t = dt * k as f64;
            let row = [t, l, crack.cmod(&next), crack.mouth_pressure(&next)];
            eprintln!(
                "KGD fixed path: t {t:.1} L {l:.4} CMOD {:.4e} p {:.4e} ({} iterations)",
                row[2],
                row[3],
                crack.iterations()
            );
            out.push(row);
            iterations.push(crack.iterations());
            state = next;
        }
        (out, iterations, crack.counts())
    }

    /// The condensed crack iteration (module docs, "Linear algebra") against
    /// a sparse factorization at every iteration, on the fixed-path KGD
    /// (3 steps of 0.2 s): the iterations step by step within two (the
    /// condensed ones take their secant step over the interface's
    /// components: measured 15, 17, 13 against 15, 16, 13), L, CMOD and
    /// mouth pressure within 10⁻⁷ relative (measured ≤ 2.7·10⁻⁹; the
    /// iteration's 10⁻⁶ tolerance bounds how far two converged iterates may
    /// differ), and most iterations are dense (measured: 42 of 48, 7 sparse
    /// factorizations, A_RR's included, against 47).
    #[test]
    fn condensed_iteration_matches_the_sparse_factorizations() {
        let (dense, it_dense, c_dense) = kgd_fixed_path_with(3, Iteration::default());
        let direct = Iteration {
            condense: false,
            ..Iteration::default()
        };
        let (sparse, it_sparse, c_sparse) = kgd_fixed_path_with(3, direct);
        eprintln!("condensed: {it_dense:?} {c_dense:?}\nsparse: {it_sparse:?} {c_sparse:?}");
        for (a, b) in it_dense.iter().zip(&it_sparse) {
            assert!(a.abs_diff(*b) <= 2, "{it_dense:?} against {it_sparse:?}");
        }
        for (a, b) in dense.iter().zip(&sparse) {
            for k in 1..4 {
                let rel = (a[k] - b[k]).abs() / b[k].abs();
                eprintln!("t {}: column {k} relative difference {rel:e}", a[0]);
                assert!(rel < 1e-7, "column {k}: {} against {}", a[k], b[k]);
            }
        }
        assert_eq!(c_sparse.condensations, 0);
        assert_eq!(c_sparse.numeric, c_sparse.iterations);
        assert!(c_dense.condensations >= 1, "{c_dense:?}");
        // Every iteration one sparse factorization or one dense one, and one
        // of A_RR per condensation; most of them dense.
        assert_eq!(
            c_dense.numeric,
            c_dense.iterations - c_dense.condensed + c_dense.condensations,
            "{c_dense:?}"
        );
        assert!(2 * c_dense.condensed > c_dense.iterations, "{c_dense:?}");
    }

    /// The straight-path cohesive FEM's `kgd_cohesive_smoke` to `end_time`,
    /// with the overrides `sets` (`key=value` under `cohesive.`): per step
    /// (t, L, CMOD, p_mouth) after its last solve.
    pub(crate) fn kgd_cohesive_reference(end_time: f64, sets: &[String]) -> Vec<[f64; 4]> {
        use crate::scenario::{Scenario, builtin};
        let name = "kgd_cohesive_smoke";
        let mut sets: Vec<String> = sets.iter().map(|s| format!("cohesive.{s}")).collect();
        sets.push(format!("drive.end_time={end_time}"));
        let s = Scenario::from_toml_with(builtin(name).unwrap(), name, &sets).unwrap();
        let mut sim = crate::simulation::Simulation::new(s).unwrap();
        let mut ticks = Vec::new();
        sim.run(&mut ticks).unwrap();
        ticks
            .iter()
            .map(|t| [t.time, t.observables[0], t.observables[1], t.observables[2]])
            .collect()
    }

    /// Differences of the fixed-path run against the cohesive FEM at each
    /// common time, printed; returns the largest (|ΔL| in m, |CMOD ratio − 1|,
    /// |p ratio − 1|) over the times from `from`.
    fn kgd_compare(steps: usize, from: f64) -> [f64; 3] {
        let ours = kgd_fixed_path(steps);
        let theirs = kgd_cohesive_reference(0.2 * steps as f64, &[]);
        let mut worst = [0.0f64; 3];
        for (a, b) in ours.iter().zip(&theirs) {
            assert!((a[0] - b[0]).abs() < 1e-9, "{a:?} vs {b:?}");
            let d = [a[1] - b[1], a[2] / b[2] - 1.0, a[3] / b[3] - 1.0];
            eprintln!(
                "KGD t {:.1}: L {:.3} vs {:.3} ({:+.3} m), CMOD {:.4e} vs {:.4e} ({:+.4}), p {:.4e} vs {:.4e} ({:+.4})",
                a[0], a[1], b[1], d[0], a[2], b[2], d[1], a[3], b[3], d[2]
            );
            if a[0] >= from - 1e-9 {
                for i in 0..3 {
                    worst[i] = worst[i].max(d[i].abs());
                }
            }
        }
        worst
    }

    /// Both L's are quantized: the cohesive FEM's by its 0.1 m node spacing,
    /// ours by the station spacing, half a crack edge (the refinement makes
    /// the 0.2 m target 78 edges of 0.103 m on average; checked ≤ 0.125 m),
    /// so |ΔL| ≤ 0.1 + 0.0625 m.
    const KGD_LENGTH_TOLERANCE: f64 = 0.1 + 0.0625;

    /// Issue 23 step 4, the fast version: the first second of KGD on a fixed
    /// straight path (segments released as the cohesive law opens them)
    /// against the cohesive FEM's `kgd_cohesive_smoke` (its quarter model,
    /// Q = 10⁻⁴ m²/s per wing; here Q₀ = 2Q in the full domain). Measured
    /// over t ≤ 1 s: |ΔL| ≤ 0.088 m, CMOD within 2.7 %, p_mouth within 2.6 %
    /// (both largest at t = 0.4 s, the start-up from the notch; 0.96 % and
    /// 1.08 % at t = 1 s). Tolerances: L as [`KGD_LENGTH_TOLERANCE`], CMOD and
    /// p 4 % over the start-up.
    #[test]
    fn kgd_fixed_path_smoke() {
        let [l, w, p] = kgd_compare(5, 0.2);
        assert!(l < KGD_LENGTH_TOLERANCE, "L: {l}");
        assert!(w < 0.04 && p < 0.04, "CMOD {w}, p {p}");
    }

    /// Issue 23 step 4 (verification 1 on a fixed path): 6 s of KGD against
    /// the cohesive FEM's `kgd_cohesive_smoke`, every Δt = 0.2 s. Measured
    /// for 1 s ≤ t ≤ 6 s: |ΔL| ≤ 0.100 m, CMOD within 0.97 %, p_mouth within
    /// 1.53 % (ours the higher throughout). Tolerances: the issue's 2 % for
    /// CMOD and p, L as [`KGD_LENGTH_TOLERANCE`].
    #[test]
    #[ignore = "about a minute in the test profile"]
    fn kgd_fixed_path_matches_the_cohesive_fem() {
        let [l, w, p] = kgd_compare(30, 1.0);
        assert!(l < KGD_LENGTH_TOLERANCE, "L: {l}");
        assert!(w < 0.02 && p < 0.02, "CMOD {w}, p {p}");
    }

    /// An edge notch: the mouth is the polyline's station on the boundary
    /// (its two face nodes one pressure unknown), the injection opens it
    /// (CMOD > 0, one wing), the balance holds; a bad history, viscosity
    /// and a too-small iteration bound are typed errors.
    #[test]
    fn edge_notch_injects_at_the_boundary_mouth() {
        let mesh = edge_notch_mesh();
        let material = PoroMaterial {
            shear: 6e9,
            nu: 0.2,
            biot_coefficient: 1.0,
            biot_modulus: 1e10,
            mobility: 1e-13,
            density: 2400.0,
        };
        let n = 3 * mesh.crack_edges.len();
        let build = |history: Vec<f64>, viscosity: f64| {
            HydraulicCrack::new(
                &mesh,
                material,
                &boundary(true),
                LAW,
                viscosity,
                1e-5,
                history,
            )
        };
        assert!(matches!(
            build(vec![0.0; n - 1], 1e-3),
            Err(HydraulicError::History { .. })
        ));
        assert!(matches!(
            build(vec![0.0; n], 0.0),
            Err(HydraulicError::Parameter {
                what: "viscosity",
                ..
            })
        ));
        let history = vec![2.0 * LAW.critical_opening(); n];
        let mut crack = build(history.clone(), 1e-3).unwrap();
        let mouth = crack.mouth_node();
        assert_eq!(mesh.nodes[mouth], [0.0, 2.0]);
        let first = mesh.crack_edges[0];
        assert_ne!(first.plus[0], first.minus[0], "two face nodes at the mouth");
        let prev = PoroState::zeros(&mesh);
        let next = crack.step(&prev, 0.1).unwrap();
        assert_eq!(
            next.p[first.plus[0]], next.p[first.minus[0]],
            "one pressure at the mouth"
        );
        assert!(crack.cmod(&next) > 0.0);
        let b = crack.balance(&prev, &next, 0.1);
        assert!(b.imbalance() < 1e-6 && b.crack_imbalance() < 1e-6, "{b:?}");
        crack.accept(&next);
        let lengths = crack.crack_lengths();
        let total: f64 = crack.stations(&next).last().unwrap().arc_length;
        assert_eq!(lengths.len(), 1, "one wing");
        assert!(
            (lengths[0] - total).abs() < 1e-12,
            "released to the tip: {lengths:?}"
        );
        let mut once = build(history, 1e-3).unwrap().with_iteration(Iteration {
            max_iterations: 1,
            ..Iteration::default()
        });
        assert!(matches!(
            once.step(&prev, 0.1),
            Err(HydraulicError::NotConverged { iterations: 1, .. })
        ));
    }

    /// The history carried to another mesh of the same crack is exact on
    /// the same mesh, keeps the released notch released and the intact part
    /// intact on a finer mesh, and gives a longer crack's new segment 0.
    #[test]
    fn history_is_carried_to_a_new_mesh() {
        let mesh = centre_crack(0.0, 0.1);
        let history = notch_history(&mesh);
        let material = PoroMaterial {
            shear: 6e9,
            nu: 0.2,
            biot_coefficient: 1.0,
            biot_modulus: f64::INFINITY,
            mobility: 1e-13,
            density: 2400.0,
        };
        let crack = HydraulicCrack::new(
            &mesh,
            material,
            &boundary(true),
            LAW,
            1e-3,
            0.0,
            history.clone(),
        )
        .unwrap();
        let old = crack.stations(&PoroState::zeros(&mesh));
        assert_eq!(carry_history(&old, &mesh), history);
        let released = 2.0 * LAW.critical_opening();
        // A finer mesh of a longer crack (the old one plus 0.3 at the end).
        let domain = CrackedDomain {
            width: 4.0,
            height: 4.0,
            crack: vec![[1.5, 2.0], [2.0, 2.0], [2.5, 2.0], [2.8, 2.0]],
        };
        let sizing = MeshSizing {
            h_tip: 0.07,
            h_crack: 0.07,
            h_far: 0.8,
            grading: 0.3,
            min_angle_deg: 25.0,
        };
        let fine = generate(&domain, &sizing).unwrap();
        let carried = carry_history(&old, &fine);
        for (p, w) in station_points(&fine).iter().zip(&carried) {
            let x = (p[0] - 2.0).abs();
            if p[0] > 2.5 + 1e-9 {
                assert_eq!(*w, 0.0, "new segment at {p:?}");
            } else if x < 0.3 - 0.1 {
                assert_eq!(*w, released, "notch at {p:?}");
            } else if x > 0.3 + 0.1 {
                assert_eq!(*w, 0.0, "intact at {p:?}");
            }
        }
    }

    /// The paper's dynamic cases (§4, ref. [25]) on a fixed straight path:
    /// which loading.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub(crate) enum DynCase {
        /// Opposite vertical velocities 2.35·10⁻² m/s on the top and bottom
        /// edges over x ≤ 0.02 m.
        Mechanical,
        /// The mouth pressure min(5·10¹¹ Pa/s · t, 100 MPa).
        Hydraulic,
    }

    /// One step of a dynamic run: (t, L, p_mouth, p_notch).
    pub(crate) type DynRow = [f64; 4];

    /// The cohesive FEM's dynamic smoke scenarios on the crack-path mesh:
    /// the saturated 2 m × 0.2 m specimen in the full domain (the cohesive
    /// FEM's half model 2 m × 0.1 m mirrored), right edge clamped, all
    /// sides impervious, a straight crack polyline pre-meshed along
    /// y = 0.1 m from the left edge to x = 1.9 m (`path_end`), the notch
    /// x < 0.1 m released and the rest intact (the cohesive law opens it),
    /// G = 6 GPa, ν = 0.2, α = 1, 1/M = 0, k/μ = 10⁻¹² m²/(Pa·s),
    /// ρ = 2400 kg/m³, μ = 10⁻³ Pa·s, linear softening f_t = 2 MPa,
    /// G_F = 100 J/m², GN22 with the cohesive FEM's defaults (β₁ = 0.6,
    /// β₂ = 0.605), Δt = 5 µs, element size `h`. Asserts the fluid balance
    /// (10⁻⁶) at every step; returns the rows and the crack.
    pub(crate) fn dynamic_case(case: DynCase, h: f64, dt: f64, steps: usize) -> Vec<DynRow> {
        let law = CohesiveLaw::Linear {
            tensile_strength: 2e6,
            fracture_energy: 100.0,
        };
        let material = PoroMaterial {
            shear: 6e9,
            nu: 0.2,
            biot_coefficient: 1.0,
            biot_modulus: f64::INFINITY,
            mobility: 1e-12,
            density: 2400.0,
        };
        let (width, height, notch) = (2.0, 0.2, 0.1);
        let domain = CrackedDomain {
            width,
            height,
            crack: vec![[0.0, 0.1], [notch, 0.1], [1.9, 0.1]],
        };
        let sizing = MeshSizing {
            h_tip: h,
            h_crack: h,
            h_far: h,
            grading: 0.3,
            min_angle_deg: 25.0,
        };
        let mesh = generate(&domain, &sizing).unwrap();
        let boundary = Boundary {
            right: SideCondition {
                displacement: [Some(0.0), Some(0.0)],
                ..SideCondition::FREE
            },
            ..Boundary {
                bottom: SideCondition::FREE,
                right: SideCondition::FREE,
                top: SideCondition::FREE,
                left: SideCondition::FREE,
            }
        };
        let wc = law.critical_opening();
        let history: Vec<f64> = station_points(&mesh)
            .iter()
            .map(|p| if p[0] < notch - 1e-9 { 2.0 * wc } else { 0.0 })
            .collect();
        let (velocity, length) = (2.35e-2, 0.02);
        let driven: Vec<(usize, f64)> = match case {
            DynCase::Mechanical => mesh
                .nodes
                .iter()
                .enumerate()
                .filter(|(_, x)| x[0] <= length + 1e-12)
                .filter_map(|(n, x)| {
                    if (x[1] - height).abs() < 1e-12 {
                        Some((2 * n + 1, 1.0))
                    } else if x[1].abs() < 1e-12 {
                        Some((2 * n + 1, -1.0))
                    } else {
                        None
                    }
                })
                .collect(),
            DynCase::Hydraulic => Vec::new(),
        };
        assert!(case == DynCase::Hydraulic || driven.len() >= 2);
        let mut crack = HydraulicCrack::new(&mesh, material, &boundary, law, 1e-3, 0.0, history)
            .unwrap()
            .with_driven(driven, case == DynCase::Hydraulic)
            .unwrap();
        // The corner station nearest the notch tip.
        let notch_node = (0..mesh.corner_count)
            .filter(|&k| crack.crack_nodes.binary_search(&k).is_ok())
            .min_by(|&a, &b| {
                let d =
                    |k: usize| (mesh.nodes[k][0] - notch).abs() + (mesh.nodes[k][1] - 0.1).abs();
                d(a).total_cmp(&d(b))
            })
            .unwrap();
        let g = Gn22::new(0.6, 0.605, dt).unwrap();
        let mut state = DynState::at_rest(&mesh);
        let mut rows = Vec::with_capacity(steps);
        for k in 1..=steps {
            let t = dt * k as f64;
            crack.set_drive(velocity * t, (5e11 * t).min(1e8));
            let next = crack.step_dynamic(&state, g).unwrap();
            let (a, b) = (state.poro(), next.poro());
            let bal = crack.balance(&a, &b, dt);
            assert!(
                bal.imbalance() < 1e-6 && bal.crack_imbalance() < 1e-6,
                "{case:?} step {k}: {bal:?}"
            );
            crack.accept(&b);
            let l = crack.crack_lengths()[0];
            rows.push([t, l, crack.mouth_pressure(&b), next.p[notch_node]]);
            state = next;
        }
        eprintln!(
            "{case:?} h {h}: {} elements, {} crack edges, notch station at {:?}",
            mesh.elements.len(),
            mesh.crack_edges.len(),
            mesh.nodes[notch_node]
        );
        rows
    }

    /// The cohesive FEM's own run of `name` with `sets`: per step (t, L,
    /// p_mouth, p_notch) after its last solve.
    fn cohesive_dynamic_reference(name: &str, sets: &[String]) -> Vec<DynRow> {
        use crate::scenario::{Scenario, builtin};
        let s = Scenario::from_toml_with(builtin(name).unwrap(), name, sets).unwrap();
        let mut sim = crate::simulation::Simulation::new(s).unwrap();
        let mut ticks = Vec::new();
        sim.run(&mut ticks).unwrap();
        ticks
            .iter()
            .map(|t| [t.time, t.observables[0], t.observables[2], t.observables[5]])
            .collect()
    }

    /// The dominant frequency of a record sampled every `dt` (the least-
    /// squares line removed, Hann window, as benches/fem-dynamic-spectra.sh):
    /// the largest DFT bin above 0, refined by a parabola through ln A at
    /// the three bins. Returns (f, Δf = 1/T).
    pub(crate) fn dominant_frequency(x: &[f64], dt: f64) -> (f64, f64) {
        let n = x.len();
        let nf = n as f64;
        let mt = 0.5 * (nf - 1.0);
        let mx = x.iter().sum::<f64>() / nf;
        let sxy: f64 = x
            .iter()
            .enumerate()
            .map(|(i, v)| (i as f64 - mt) * (v - mx))
            .sum();
        let sxx: f64 = (0..n).map(|i| (i as f64 - mt).powi(2)).sum();
        let slope = sxy / sxx;
        let y: Vec<f64> = x
            .iter()
            .enumerate()
            .map(|(i, v)| {
                let hann = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / (nf - 1.0)).cos();
                hann * (v - mx - slope * (i as f64 - mt))
            })
            .collect();
        let amp: Vec<f64> = (0..=n / 2)
            .map(|k| {
                let (mut re, mut im) = (0.0, 0.0);
                for (i, v) in y.iter().enumerate() {
                    let ph = 2.0 * std::f64::consts::PI * (k * i) as f64 / nf;
                    re += v * ph.cos();
                    im -= v * ph.sin();
                }
                re.hypot(im)
            })
            .collect();
        let top = (1..amp.len())
            .max_by(|&a, &b| amp[a].total_cmp(&amp[b]))
            .unwrap();
        let df = 1.0 / (nf * dt);
        let mut delta = 0.0;
        if top + 1 < amp.len() && amp[top - 1] > 0.0 && amp[top + 1] > 0.0 {
            let (la, lb, lc) = (amp[top - 1].ln(), amp[top].ln(), amp[top + 1].ln());
            let den = la - 2.0 * lb + lc;
            if den != 0.0 {
                delta = (0.5 * (la - lc) / den).clamp(-0.5, 0.5);
            }
        }
        ((top as f64 + delta) * df, df)
    }

    /// Steps in which L grew by more than 10⁻⁶ m (the advance jumps) and the
    /// first time L left the notch.
    pub(crate) fn advance_jumps(rows: &[DynRow], notch: f64) -> (usize, Option<f64>) {
        let jumps = rows.windows(2).filter(|w| w[1][1] > w[0][1] + 1e-6).count();
        let onset = rows.iter().find(|r| r[1] > notch + 1e-6).map(|r| r[0]);
        (jumps, onset)
    }

    /// Both runs of `case` to `steps` × Δt at element size `h` (the cohesive
    /// FEM's smoke scenario with its mesh and Δt overridden), printed side
    /// by side; returns (ours, theirs) per step.
    fn dynamic_compare(case: DynCase, h: f64, dt: f64, steps: usize) -> (Vec<DynRow>, Vec<DynRow>) {
        let name = match case {
            DynCase::Mechanical => "fem_dynamic_mechanical_smoke",
            DynCase::Hydraulic => "fem_dynamic_hydraulic_smoke",
        };
        let sets = [
            format!("cohesive.mesh.x.fine_size={h}"),
            format!("cohesive.mesh.y.fine_size={h}"),
            format!("drive.dt={dt}"),
            format!("drive.end_time={}", dt * steps as f64),
        ];
        let ours = dynamic_case(case, h, dt, steps);
        let theirs = cohesive_dynamic_reference(name, &sets);
        assert_eq!(ours.len(), theirs.len());
        for (a, b) in ours.iter().zip(&theirs) {
            assert!((a[0] - b[0]).abs() < 1e-3 * dt, "{a:?} vs {b:?}");
            eprintln!(
                "{case:?} t {:.3e}: L {:.4} vs {:.4}, p_mouth {:.4e} vs {:.4e}, p_notch {:.4e} vs {:.4e}",
                a[0], a[1], b[1], a[2], b[2], a[3], b[3]
            );
        }
        (ours, theirs)
    }

    /// The Rayleigh speed of the specimen, c_s (0.862 + 1.14ν)/(1 + ν)
    /// (PHYSICS.md §4, Viktorov's fit): 1 436 m/s.
    fn rayleigh_speed() -> f64 {
        let (g, rho, nu) = (6e9f64, 2400.0, 0.2);
        (g / rho).sqrt() * (0.862 + 1.14 * nu) / (1.0 + nu)
    }

    /// GN22 without inertia (ρ = 0: M = 0, and ρ = 10⁻⁶ kg/m³) is the
    /// backward-Euler step: the same matrix and right-hand side, so the same
    /// state to round-off (10⁻¹⁰ of the largest |u|, |p|) over five steps of
    /// the injected inclined (30°) centre crack in a compressible, permeable,
    /// drained-top medium (leak-off), the middle 60 % released and the
    /// cohesive law working at the ends; both conserve the fluid (10⁻⁶) and
    /// give the same crack lengths.
    #[test]
    fn without_inertia_the_dynamic_step_is_backward_euler() {
        let mesh = centre_crack(30.0, 0.1);
        let history = notch_history(&mesh);
        for density in [0.0, 1e-6] {
            let material = PoroMaterial {
                shear: 6e9,
                nu: 0.2,
                biot_coefficient: 0.8,
                biot_modulus: 2e10,
                mobility: 1e-13,
                density,
            };
            let build = || {
                HydraulicCrack::new(
                    &mesh,
                    material,
                    &boundary(true),
                    LAW,
                    1e-3,
                    1e-5,
                    history.clone(),
                )
                .unwrap()
            };
            let (mut quasi, mut dynamic) = (build(), build());
            let (mut q, mut d) = (PoroState::zeros(&mesh), DynState::at_rest(&mesh));
            let dt = 0.1;
            let g = Gn22::new(0.6, 0.605, dt).unwrap();
            for k in 0..5 {
                let qn = quasi.step(&q, dt).unwrap();
                let dn = dynamic.step_dynamic(&d, g).unwrap();
                let (bq, bd) = (
                    quasi.balance(&q, &qn, dt),
                    dynamic.balance(&d.poro(), &dn.poro(), dt),
                );
                assert!(
                    bq.imbalance() < 1e-6 && bd.imbalance() < 1e-6,
                    "{bq:?} {bd:?}"
                );
                assert!(bd.crack_imbalance() < 1e-6, "{bd:?}");
                let max_abs = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                let umax = max_abs(&qn.u_flat());
                let pmax = max_abs(&qn.p);
                let du = qn
                    .u_flat()
                    .iter()
                    .zip(dn.poro().u_flat())
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                let dp =
                    qn.p.iter()
                        .zip(&dn.p)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f64::max);
                eprintln!(
                    "ρ = {density}: step {k}: |Δu|/|u| {:.1e}, |Δp|/|p| {:.1e}, CMOD {:.4e}, p {:.4e}, {} / {} iterations",
                    du / umax,
                    dp / pmax,
                    quasi.cmod(&qn),
                    quasi.mouth_pressure(&qn),
                    quasi.iterations(),
                    dynamic.iterations()
                );
                assert!(umax > 0.0 && pmax > 1e3, "the notch opens: {umax}, {pmax}");
                assert!(
                    du <= 1e-10 * umax && dp <= 1e-10 * pmax,
                    "ρ = {density} step {k}: {du:e}, {dp:e}"
                );
                quasi.accept(&qn);
                dynamic.accept(&dn.poro());
                assert_eq!(quasi.crack_lengths(), dynamic.crack_lengths());
                (q, d) = (qn, dn);
            }
        }
    }

    /// Driving a prescribed DOF is a typed error; GN22 bounds are checked.
    #[test]
    fn driven_dofs_must_be_free() {
        let mesh = centre_crack(0.0, 0.2);
        let material = PoroMaterial {
            shear: 6e9,
            nu: 0.2,
            biot_coefficient: 1.0,
            biot_modulus: f64::INFINITY,
            mobility: 1e-13,
            density: 2400.0,
        };
        let build = || {
            HydraulicCrack::new(
                &mesh,
                material,
                &boundary(true),
                LAW,
                1e-3,
                0.0,
                notch_history(&mesh),
            )
            .unwrap()
        };
        // A bottom node: clamped by its side.
        let bottom = mesh.nodes.iter().position(|x| x[1] == 0.0).unwrap();
        assert!(matches!(
            build().with_driven(vec![(2 * bottom, 1.0)], false),
            Err(HydraulicError::Driven { .. })
        ));
        assert!(matches!(
            build().with_driven(vec![(2 * mesh.nodes.len(), 1.0)], false),
            Err(HydraulicError::Driven { .. })
        ));
        let mut bad = Gn22::new(0.6, 0.605, 1e-3).unwrap();
        bad.dt = -1.0;
        assert!(matches!(
            build().step_dynamic(&DynState::at_rest(&mesh), bad),
            Err(HydraulicError::Gn22(_))
        ));
    }

    /// Mean tip speed between the first times L reaches `from` and `to`.
    fn tip_speed(rows: &[DynRow], from: f64, to: f64) -> f64 {
        let at = |x: f64| rows.iter().find(|r| r[1] >= x).map(|r| r[0]);
        match (at(from), at(to)) {
            (Some(a), Some(b)) if b > a => (to - from) / (b - a),
            _ => f64::NAN,
        }
    }

    /// What the comparison of a dynamic case measures.
    #[derive(Debug)]
    struct DynMetrics {
        /// Steps with an advance (ours, theirs).
        jumps: (usize, usize),
        /// First time L leaves the notch (ours, theirs), s.
        onset: (Option<f64>, Option<f64>),
        /// max |ΔL| over the run, m.
        length: f64,
        /// max |Δp/p| of the signal compared, from `settled` on.
        pressure: f64,
        /// Dominant frequency of the signal (ours, theirs) and Δf, Hz.
        frequency: (f64, f64, f64),
        /// Mean tip speed over 0.15 m ≤ L ≤ 0.5 m (ours, theirs), m/s.
        speed: (f64, f64),
    }

    /// The metrics of `ours` against `theirs` with the pressure column
    /// `col` (2 mouth, 3 notch), relative differences from time `settled`.
    fn dynamic_metrics(ours: &[DynRow], theirs: &[DynRow], col: usize, settled: f64) -> DynMetrics {
        let dt = ours[1][0] - ours[0][0];
        let (ja, oa) = advance_jumps(ours, 0.1);
        let (jb, ob) = advance_jumps(theirs, 0.1);
        let mut length = 0.0f64;
        let mut pressure = 0.0f64;
        for (a, b) in ours.iter().zip(theirs) {
            length = length.max((a[1] - b[1]).abs());
            if a[0] >= settled - 1e-3 * dt {
                pressure = pressure.max((a[col] / b[col] - 1.0).abs());
            }
        }
        let series = |r: &[DynRow]| r.iter().map(|x| x[col]).collect::<Vec<_>>();
        let (fa, df) = dominant_frequency(&series(ours), dt);
        let (fb, _) = dominant_frequency(&series(theirs), dt);
        let m = DynMetrics {
            jumps: (ja, jb),
            onset: (oa, ob),
            length,
            pressure,
            frequency: (fa, fb, df),
            speed: (tip_speed(ours, 0.15, 0.5), tip_speed(theirs, 0.15, 0.5)),
        };
        eprintln!("{m:?}, c_R {:.0} m/s", rayleigh_speed());
        m
    }

    /// Issue 23 verification 6, the paper's hydraulic loading (§4, Fig. 15)
    /// on a fixed straight path against the cohesive FEM's own run of
    /// `fem_dynamic_hydraulic_smoke` (h = 0.05 m, Δt = 5 µs, 0.25 ms), the
    /// fluid balance at every step (10⁻⁶). Measured: the advance starts at
    /// 0.135 ms (theirs 0.120 ms) and goes stepwise, 23 steps with an
    /// advance of the 24 from the onset on (theirs 24 of 27); |ΔL| ≤ 0.087 m; the
    /// notch-tip crack pressure within 3.3 % once the pressure front has
    /// passed (t ≥ 0.16 ms); its dominant frequency 5.8 kHz (theirs 6.6 kHz,
    /// Δf = 1/T = 4 kHz). Tolerances and why: the two elements (P2 triangles,
    /// Q9) resolve the notch tip differently, and the onset is where L is
    /// most sensitive (before it the notch-tip pressure is a precursor of
    /// less than 1 % of the mouth pressure whose sign the element decides:
    /// −1.1 MPa here, +7.5 MPa there, against 30 MPa at the mouth), onset
    /// within 4 steps; L is quantized by the node spacing (h/2 = 0.025 m in
    /// both) and an onset shift of 3 steps at the h/Δt-bound speed of the
    /// advance is 2–3 such quanta, |ΔL| ≤ 0.1 m (4 quanta); jumps within
    /// 25 %; pressure 5 %; the frequency within one bin Δf (the record is
    /// 0.25 ms: this is all a smoke can resolve; the refinement test
    /// [`dynamic_hydraulic_case_under_refinement`] halves h).
    ///
    /// Tip speed (PHYSICS.md §4: a mode-I crack cannot outrun c_R =
    /// 1 436 m/s): over 0.15 m ≤ L ≤ 0.5 m ours is 5 000 m/s = 3.5 c_R,
    /// the cohesive FEM's 5 385 m/s = 3.7 c_R. Both exceed c_R, and ours
    /// is exactly one station (h/2 = 0.025 m) per Δt: the h/Δt artefact of a
    /// step too long for the mesh (the cohesive FEM reaches 0.97–0.99 c_R
    /// only at h = 0.01 m, Δt ≤ 2.5 µs, docs/results.md), not physics.
    /// Asserted: the two speeds within 25 % of each other (the same
    /// artefact), ours at most one station per step.
    #[test]
    fn dynamic_hydraulic_case_matches_the_cohesive_fem_smoke() {
        let (ours, theirs) = dynamic_compare(DynCase::Hydraulic, 0.05, 5e-6, 50);
        let m = dynamic_metrics(&ours, &theirs, 3, 1.6e-4);
        let (Some(a), Some(b)) = m.onset else {
            panic!("no advance: {m:?}")
        };
        assert!((a - b).abs() <= 4.0 * 5e-6 + 1e-12, "{m:?}");
        assert!(
            m.jumps.0 >= 10 && m.jumps.1 >= 10,
            "stepwise advance: {m:?}"
        );
        assert!(
            (m.jumps.0 as f64 / m.jumps.1 as f64 - 1.0).abs() <= 0.25,
            "{m:?}"
        );
        assert!(m.length <= 0.1, "{m:?}");
        assert!(m.pressure <= 0.05, "{m:?}");
        assert!(
            (m.frequency.0 - m.frequency.1).abs() <= m.frequency.2,
            "{m:?}"
        );
        assert!((m.speed.0 / m.speed.1 - 1.0).abs() <= 0.25, "{m:?}");
        assert!(m.speed.0 <= 1.001 * 0.025 / 5e-6, "{m:?}");
    }

    /// The hydraulic case at h = 0.025 m (the cohesive FEM at the same h):
    /// both solvers' L come together (measured |ΔL| ≤ 0.044 m, against
    /// 0.087 m at h = 0.05 m; L(0.25 ms) 0.600 m against 0.587 m, at
    /// h = 0.05 m 0.616 against 0.675), onset 0.130 ms (theirs 0.115 ms),
    /// 25 advancing steps (theirs 28), the notch pressure after the front
    /// within 1.8 %, dominant notch-pressure frequency 6.05 kHz (theirs
    /// 5.75 kHz), tip speed 5 000 m/s (theirs 4 118 m/s: still the h/Δt
    /// artefact, two stations per step). Tolerances: |ΔL| ≤ 0.05 m (two
    /// quanta of 0.0125 m plus the onset shift), the rest as the smoke.
    #[test]
    #[ignore = "about 20 s in release"]
    fn dynamic_hydraulic_case_under_refinement() {
        let (ours, theirs) = dynamic_compare(DynCase::Hydraulic, 0.025, 5e-6, 50);
        let m = dynamic_metrics(&ours, &theirs, 3, 1.6e-4);
        let (Some(a), Some(b)) = m.onset else {
            panic!("no advance: {m:?}")
        };
        assert!((a - b).abs() <= 4.0 * 5e-6 + 1e-12, "{m:?}");
        assert!(
            (m.jumps.0 as f64 / m.jumps.1 as f64 - 1.0).abs() <= 0.25,
            "{m:?}"
        );
        assert!(m.length <= 0.05, "{m:?}");
        assert!(m.pressure <= 0.05, "{m:?}");
        assert!(
            (m.frequency.0 - m.frequency.1).abs() <= m.frequency.2,
            "{m:?}"
        );
    }

    /// Issue 23 verification 6, the paper's mechanical loading (§4, Fig. 15)
    /// against the cohesive FEM's `fem_dynamic_mechanical_smoke` (h = 0.05 m,
    /// Δt = 5 µs, 0.3 ms), the fluid balance at every step (10⁻⁶; no
    /// injection: the crack draws its fluid from the matrix). Measured: no
    /// advance in either within 0.3 ms; the mouth pressure falls (suction
    /// as the notch opens, −1.03 MPa at 0.3 ms, theirs −0.61 MPa) with an
    /// oscillation of dominant frequency 7.2 kHz (theirs 6.4 kHz, Δf =
    /// 3.3 kHz). Tolerances: L at the notch in both (10⁻⁶ m); the frequency
    /// within one bin; the mouth pressure negative in both and within a
    /// factor 2 at the end: the velocity is prescribed on the one node with
    /// x ≤ 0.02 m of each edge (the cohesive FEM's too at h = 0.05 m), a
    /// point load whose local response, and the suction at the mouth 0.1 m
    /// below it, the two elements resolve differently.
    #[test]
    fn dynamic_mechanical_case_matches_the_cohesive_fem_smoke() {
        let (ours, theirs) = dynamic_compare(DynCase::Mechanical, 0.05, 5e-6, 60);
        let m = dynamic_metrics(&ours, &theirs, 2, 0.0);
        assert_eq!(m.onset, (None, None), "{m:?}");
        assert!(m.length <= 1e-6, "{m:?}");
        assert!(
            (m.frequency.0 - m.frequency.1).abs() <= m.frequency.2,
            "{m:?}"
        );
        let (a, b) = (ours[ours.len() - 1][2], theirs[theirs.len() - 1][2]);
        assert!(
            a < 0.0 && b < 0.0 && (0.5..=2.0).contains(&(a / b)),
            "{a} vs {b}"
        );
    }

    /// An edge notch whose mouth part is intact (the middle 60 % released)
    /// in a compressible, permeable medium steps and keeps its fluid
    /// balance: the intact stations' penalties (k_n = k_s) once left the
    /// crack stiffness asymmetric by round-off beyond the assembly's
    /// symmetry check (`interface::station_stiffness`), so the first step
    /// failed with `Factor(Pattern(..))`.
    #[test]
    fn intact_mouth_of_an_edge_notch_steps() {
        let mesh = edge_notch_mesh();
        let material = PoroMaterial {
            shear: 6e9,
            nu: 0.2,
            biot_coefficient: 0.8,
            biot_modulus: 2e10,
            mobility: 1e-13,
            density: 2400.0,
        };
        let history = notch_history(&mesh);
        let mut crack =
            HydraulicCrack::new(&mesh, material, &boundary(true), LAW, 1e-3, 1e-5, history)
                .unwrap();
        let mut prev = PoroState::zeros(&mesh);
        for _ in 0..3 {
            let next = crack.step(&prev, 0.05).unwrap();
            let b = crack.balance(&prev, &next, 0.05);
            assert!(b.imbalance() < 1e-6, "{b:?}");
            crack.accept(&next);
            prev = next;
        }
        assert!(crack.mouth_pressure(&prev) > 0.0);
    }
}
