//! Cohesive-zone finite elements for hydraulic fracture of a saturated porous
//! medium (paper §2 and §4, PHYSICS.md §4) as a kernel handler.
//!
//! # Model
//!
//! * Continuum: plane-strain Biot u–p with incompressible constituents
//!   (L1–L3, discrete form L4), Q9 displacement / Q4 pressure
//!   ([`continuum`]), on a graded rectangle ([`mesh`]); quasi-static backward
//!   Euler or dynamic GN22 (G1–G3), one symmetric quasi-definite system per
//!   step ([`system`]).
//! * Symmetric half model: the crack lies on the symmetry line y = 0 and only
//!   y ≥ 0 is modelled; the opening is w = 2 u_y on y = 0. On the intact
//!   ligament u_y = 0 (symmetry). Behind the tip the faces carry the
//!   cohesive traction t(w) ([`interface::CohesiveLaw`]; zero in the notch
//!   and once w ≥ w_c) and the crack-fluid pressure.
//! * Crack fluid: the crack pressure is the pore pressure of the face nodes
//!   (continuity, so leak-off is the Darcy flux into the medium); the
//!   half-crack volume rate and the cubic-law lubrication flow (w³/(12μ),
//!   half of it in the half model) enter the mass balance of those nodes
//!   ([`interface`]). No fluid lag (as in the paper's quasi-static runs).
//! * Loading: injection Q into the wing at the mouth (the half model
//!   receives Q/2), a prescribed mouth pressure ramp, or a prescribed
//!   velocity on part of the top edge.
//!
//! # Nonlinear solve (each `equilibrate`)
//!
//! The cohesive law and the lubrication conductivity (from the current w)
//! are linearized at the iterate and the linear system is re-solved until
//! max|Δu| ≤ tol·max|u| and max|Δp| ≤ tol·max(|p|, 1 Pa) (default
//! tol = 10⁻⁶, at most `max_iterations`, otherwise an error naming the step).
//! The cohesive law enters with its consistent tangent, the negative slope
//! on the softening branch included (Newton on the law,
//! [`interface::CohesiveLaw::traction_and_tangent`]), as long as the step
//! matrix passes the sign-checked quasi-definite LDLᵀ; when a softening node
//! makes it indefinite, the largest θ of `THETA_LADDER` (0.97 … 0) that passes, for the rest of the step
//! (θ = 0: the non-negative stiffness of a modified Newton step, which
//! contracts only by the ratio of the softening slope to the local stiffness
//! per iteration: 0.9–0.99 in toughness-dominated KGD, issue 22 item 2). The
//! cubic law stays a Picard update (its Newton tangent is unsymmetric).
//! Newton on a piecewise-linear law can fall into a limit cycle (the
//! toughness case with 0.1 m segments at t = 22.5 s: an exact 7-cycle in
//! which the softening tangent, extrapolated past w_c, throws the whole
//! cohesive zone open, the crack then closes everywhere and reopens); after
//! `KINK_AFTER` (30) full corrections each correction therefore stops just
//! past the first kink of the law (0, w_floor, w_max, w_c) that a crack-line
//! node reaches (`Cohesive::kink_fraction`), and a limited step never
//! counts as converged.
//!
//! The linear system of each iteration is solved either by refactoring
//! the whole step matrix or, when the flop model says it is cheaper (the
//! KGD meshes: 10⁸ flops per refactorization against 10⁶–10⁷ for the dense
//! crack-line system), on the matrix condensed onto the crack path,
//! factored once per run ([`system::CrackSystem`]; docs/performance.md).
//!
//! # Advancement (the kernel's cascade, PHYSICS.md §1 and §4)
//!
//! The interface ahead of the notch is cut into segments, one element edge
//! each: rupturable element e is segment e. After each solve the Rankine
//! criterion σ′_n > f_t is evaluated on the crack line at the front of the
//! cohesive zone:
//! * before the first release, at the notch tip: σ₁, the largest principal
//!   **effective** stress (the stress of the solid skeleton, the same measure
//!   as the cohesive traction; the fluid pressure acts separately), built
//!   from σ′_n = −R/ℓ (R: the reaction of the symmetry constraint at the tip
//!   node, ℓ its Simpson tributary length, which includes the pore pressure
//!   through Q̃ = Q + F) and σ′_xx, σ′_xy averaged from the adjacent elements;
//! * afterwards (`insertion = "intrinsic"`, the default), by the cohesive law itself: the traction of the last
//!   released node (the midside node of the tip segment) on the law's
//!   elastic branch, (f_t/w_floor) w, i.e. the advance happens when that
//!   node has passed the peak of the law and the intact node ahead would
//!   have to carry more than f_t. The reaction at the intact tip node is not
//!   used there: on the ligament of an undrained incompressible medium the
//!   effective stress has no singular part and its nodal value follows the
//!   pore-pressure oscillation between corner nodes (docs/validation-kgd.md).
//! * with `insertion = "extrinsic"` (Secchi & Schrefler, the paper's rule,
//!   [`Insertion::Extrinsic`]): at every tip as at the notch, σ₁ at the
//!   intact tip node; the segment is tied until then and enters the cohesive
//!   zone at the peak traction f_t (the penalty branch below w_floor, of
//!   stiffness f_t/w_floor = 10⁴ f_t²/G_F ≥ 2000 E′/Δs in the built-ins, is
//!   the regularization of that rigid start), so its faces only soften.
//!
//! When the criterion holds, the tip segment exceeds its threshold f_t; its
//! rupture releases it into the cohesive zone (Δs = one element edge) and the
//! kernel re-solves from the same start state (the same GN22 predictors), so
//! any number of advances may happen in one time step (one drive tick), none
//! in others; `tip.csv` has one row per solve ([`TIP_COLUMNS`]), so the state
//! after every advance inside a step is recorded (paper Fig. 5, `fig5.png`). At each advance the direction normal to σ₁ at the tip node and
//! its angle to the (fixed) path are recorded (observable
//! `advance_angle_deg`). Thresholds are f_t for every segment; a released
//! segment never heals, so `redraw_threshold` is `None`, and replays only
//! re-apply the logged releases.
//!
//! # Crack length
//!
//! `crack_length` is the fictitious crack tip (Hillerborg): the front of the
//! cohesive zone, where the largest opening reached passes the peak of the
//! law (w_max = w_floor, t = f_t), the point the LEFM/KGD length is compared with;
//! `released_length` is the end of the released segments (up to one Δs
//! ahead of it, closed).

#![allow(clippy::needless_range_loop)] // index loops mirror the element-matrix formulas

pub mod config;
pub mod continuum;
pub mod interface;
pub mod kgd;
pub mod mesh;
mod output;
pub mod system;

#[cfg(test)]
mod verification;

use rand_pcg::Pcg64;

use crate::kernel::digest::Fnv64;
use crate::kernel::{
    DriveError, ElementFault, ElementId, EquilibriumError, ErrorSource, Exceedance, Handler,
    HandlerError, RuptureOutcome, Trigger, exceedance_from, scan_exceedances,
};
use crate::numerics::gn22::Gn22;
use crate::numerics::sparse;
use crate::numerics::spectrum::{SpectrumOptions, amplitude_spectrum, write_spectrum_csv};

pub use config::{Analysis, CohesiveConfig, EdgeKind, Insertion, LeftEdge, Side};
use interface::CohesiveLaw;
use mesh::Mesh;
use system::{Biot, CrackSystem, Dofs, Entries, Material, StepInput, StepSolver};

/// The KGD solution (K1–K3) a scenario is compared with: ν = 0.5, because
/// an impermeable medium with incompressible constituents responds
/// undrained, i.e. incompressibly; no confining stress.
pub fn kgd_reference(cfg: &CohesiveConfig) -> Result<kgd::KgdAnalytical, kgd::KgdError> {
    kgd::KgdAnalytical::new(cfg.shear_modulus, 0.5, cfg.viscosity, cfg.injection, 0.0)
}

/// The cohesive-FEM model and its state.
pub struct Cohesive {
    cfg: CohesiveConfig,
    sys: Biot,
    law: CohesiveLaw,
    dt: f64,
    gn22: Option<Gn22>,
    alpha: f64,
    gamma: f64,
    /// Grid column of the notch tip, of the path end, of the current tip.
    i_notch: usize,
    i_end: usize,
    i_tip: usize,
    thresholds: Vec<f64>,
    /// Simpson tributary length of each crack-line column.
    weights: Vec<f64>,
    /// Largest opening reached (committed at the start of the step, trial).
    w_max: Vec<f64>,
    w_max_trial: Vec<f64>,
    /// Committed state (start of the step): u, u̇, ü, p.
    u: Vec<f64>,
    v: Vec<f64>,
    acc: Vec<f64>,
    p: Vec<f64>,
    trial_u: Vec<f64>,
    trial_p: Vec<f64>,
    has_trial: bool,
    solver: Option<StepSolver>,
    /// How the step matrix is solved, decided at the first solve
    /// ([`Cohesive::choose_linear_path`]).
    linear: LinearPath,
    /// Raw displacement DOFs with a prescribed edge velocity.
    moving: Vec<usize>,
    /// Effective stress (σ′_xx, σ′_n, σ′_xy) at the tip at the current equilibrium.
    tip_stress: Option<[f64; 3]>,
    time: f64,
    load: f64,
    advances: u32,
    last_angle: f64,
    /// Time steps (drive ticks) applied so far.
    step: u64,
    /// One row per converged solve ([`TIP_COLUMNS`]): the step's first
    /// solve (advance 0) and the re-solve after each advance inside it.
    history: Vec<Vec<f64>>,
}

/// Columns of `tip.csv`, one row per converged solve: the step (drive tick),
/// the advance index within the step (0: before any advance), the time and
/// the state after that solve.
pub const TIP_COLUMNS: [&str; 9] = [
    "step",
    "advance",
    "time",
    "crack_length",
    "cmod",
    "mouth_pressure",
    "notch_pressure",
    "released_length",
    "advance_angle_deg",
];

/// How the linear system of each crack iteration is solved.
enum LinearPath {
    /// Not decided yet (before the first solve).
    Undecided,
    /// Assemble and refactor the whole step matrix at every iteration.
    Direct,
    /// Through the step matrix condensed onto the crack path, factored once
    /// for the run ([`CrackSystem`]).
    Condensed(Box<CrackSystem>),
}

/// Crack iterations with full corrections before they are limited to the
/// first kink of the cohesive law ([`Cohesive::kink_fraction`]).
pub(crate) const KINK_AFTER: usize = 30;

/// Fractions θ of the softening tangent tried, in order, when the step
/// matrix with the full tangent is not quasi-definite.
pub(crate) const THETA_LADDER: [f64; 11] =
    [0.97, 0.94, 0.9, 0.85, 0.8, 0.7, 0.6, 0.5, 0.3, 0.1, 0.0];

/// The next rung of [`THETA_LADDER`] below `theta` (0 past the last).
pub(crate) fn theta_below(theta: f64) -> f64 {
    THETA_LADDER
        .iter()
        .copied()
        .find(|&t| t < theta)
        .unwrap_or(0.0)
}

/// The crack-line grid column of the nearest element corner to x.
fn corner(mesh: &Mesh, x: f64) -> usize {
    mesh.nearest_corner_column(x)
}

impl Cohesive {
    /// Build the model with one threshold per segment and the time step `dt`.
    pub fn new(cfg: &CohesiveConfig, thresholds: Vec<f64>, dt: f64) -> Result<Self, HandlerError> {
        cfg.validate()?;
        let mesh = Mesh::new(&cfg.mesh.x, &cfg.mesh.y);
        let i_notch = corner(&mesh, cfg.notch);
        let i_end = corner(&mesh, cfg.path_end());
        let segments = cfg.segments();
        if segments == 0 {
            return Err(crate::kernel::ConfigError::rule(
                "cohesive.path_end",
                "cohesive: no interface segment between the notch and the path end (refine cohesive.mesh.x or move cohesive.path_end)",
            )
            .into());
        }
        crate::disorder::check_thresholds(&thresholds, segments, "interface segments")?;
        let mat = Material {
            shear: cfg.shear_modulus,
            nu: cfg.poisson,
            mobility: cfg.mobility,
            density: cfg.density,
        };
        let (gn22, alpha, gamma) = match cfg.analysis {
            Analysis::Quasistatic => (None, 0.0, dt),
            Analysis::Dynamic => {
                let g = Gn22::new(cfg.beta1, cfg.beta2, dt)
                    .map_err(|e| HandlerError::Integrator(ErrorSource::new(e)))?;
                (Some(g), g.mass_coefficient(), 1.0 / g.damping_coefficient())
            }
        };
        let mut weights = vec![0.0; mesh.gx];
        for ex in 0..mesh.nex {
            let lw = interface::lumped_weights(mesh.xs[ex + 1] - mesh.xs[ex]);
            for (k, w) in lw.iter().enumerate() {
                weights[2 * ex + k] += w;
            }
        }
        let mut moving = Vec::new();
        if let Some(ev) = &cfg.edge_velocity {
            for i in 0..mesh.gx {
                if mesh.grid_x(i) <= ev.length + 1e-12 {
                    moving.push(2 * mesh.node(i, mesh.gy - 1) + 1);
                }
            }
        }
        let (nu_raw, np_raw, gx) = (mesh.u_dofs(), mesh.p_nodes(), mesh.gx);
        let sys = Biot::new(mesh, mat, true);
        let mut model = Self {
            law: cfg.law,
            cfg: cfg.clone(),
            sys,
            dt,
            gn22,
            alpha,
            gamma,
            i_notch,
            i_end,
            i_tip: i_notch,
            thresholds,
            weights,
            w_max: vec![0.0; gx],
            w_max_trial: vec![0.0; gx],
            u: vec![0.0; nu_raw],
            v: vec![0.0; nu_raw],
            acc: vec![0.0; nu_raw],
            p: vec![0.0; np_raw],
            trial_u: vec![0.0; nu_raw],
            trial_p: vec![0.0; np_raw],
            has_trial: false,
            solver: None,
            linear: LinearPath::Undecided,
            moving,
            tip_stress: None,
            time: 0.0,
            load: 0.0,
            advances: 0,
            last_angle: 0.0,
            step: 0,
            history: Vec::new(),
        };
        // Check the constraints once: an unsupported model fails here, not mid-run.
        model.step_solver();
        Ok(model)
    }

    /// The mesh.
    pub fn mesh(&self) -> &Mesh {
        &self.sys.mesh
    }

    /// Crack length: x of the fictitious crack tip, the front of the cohesive
    /// zone where the largest opening reached passes the peak of the law,
    /// w_max = w_floor (the traction is f_t there: Hillerborg's fictitious
    /// crack tip; w_max, not w, so that faces closed again by a stress wave
    /// stay part of the damaged zone), linear in w_max between the two
    /// crack-line nodes that bracket w_floor. Behind it the faces soften,
    /// ahead of it the released part of the path is still on the elastic
    /// branch (t < f_t) and the ligament is intact. It is the tip compared with
    /// LEFM/KGD: [`Self::released_length`] instead counts the released but
    /// still closed segment ahead of it.
    pub fn crack_length(&self) -> f64 {
        let m = &self.sys.mesh;
        let wf = self.law.w_floor();
        let last = self.i_tip.min(m.gx - 1);
        // The last crack-line node (from the tip back to the mouth) past the peak.
        let w = &self.w_max_trial;
        match (0..last).rev().find(|&i| w[i] >= wf) {
            Some(j) if j >= self.i_notch => {
                let (w0, w1) = (w[j], w[j + 1].max(0.0));
                let (x0, x1) = (m.grid_x(j), m.grid_x(j + 1));
                x0 + (x1 - x0) * (w0 - wf) / (w0 - w1)
            }
            // No released node past the peak: the tip is the notch tip.
            _ => m.grid_x(self.i_notch.min(last)),
        }
    }

    /// Released length: x of the first intact crack-line node (the end of
    /// the released segments, one segment quantum Δs ahead of or at the
    /// fictitious tip [`Self::crack_length`]).
    pub fn released_length(&self) -> f64 {
        self.sys.mesh.grid_x(self.i_tip)
    }

    /// Opening w = 2 u_y at crack-line column i (current equilibrium).
    pub fn opening(&self, i: usize) -> f64 {
        2.0 * self.trial_u[2 * self.sys.mesh.node(i, 0) + 1]
    }

    /// Crack-mouth opening (x = 0).
    pub fn cmod(&self) -> f64 {
        self.opening(0)
    }

    /// Pore/crack pressure at the mouth.
    pub fn mouth_pressure(&self) -> f64 {
        self.trial_p[0]
    }

    /// Opening profile (x, w) along the crack line up to the tip.
    pub fn opening_profile(&self) -> Vec<(f64, f64)> {
        (0..=self.i_tip.min(self.sys.mesh.gx - 1))
            .map(|i| (self.sys.mesh.grid_x(i), self.opening(i)))
            .collect()
    }

    fn u_fixed(&self) -> Vec<bool> {
        let m = &self.sys.mesh;
        let mut f = vec![false; m.u_dofs()];
        for j in 0..m.gy {
            for i in 0..m.gx {
                let n = m.node(i, j);
                if i == 0 && self.cfg.left_edge == config::LeftEdge::Symmetry {
                    f[2 * n] = true; // symmetry of the two wings (KGD)
                }
                if (i + 1 == m.gx && self.cfg.right_edge == EdgeKind::Clamped)
                    || (j + 1 == m.gy && self.cfg.top_edge == EdgeKind::Clamped)
                {
                    f[2 * n] = true;
                    f[2 * n + 1] = true;
                }
                if j == 0 && i >= self.i_tip {
                    f[2 * n + 1] = true; // intact ligament: symmetry
                }
            }
        }
        for &d in &self.moving {
            f[d] = true;
        }
        f
    }

    fn p_fixed(&self) -> Vec<bool> {
        let m = &self.sys.mesh;
        let mut f = vec![false; m.p_nodes()];
        for k in 0..m.p_nodes() {
            let (ci, cj) = (k % (m.nex + 1), k / (m.nex + 1));
            for s in &self.cfg.drained_edges {
                match s {
                    Side::Right if ci == m.nex => f[k] = true,
                    Side::Top if cj == m.ney => f[k] = true,
                    _ => {}
                }
            }
        }
        if self.cfg.mouth_pressure.is_some() {
            f[0] = true;
        }
        f
    }

    fn step_solver(&mut self) -> &mut StepSolver {
        if self.solver.is_none() {
            let dofs = Dofs::new(&self.u_fixed(), &self.p_fixed());
            self.solver = Some(match self.linear {
                LinearPath::Condensed(_) => {
                    StepSolver::without_matrix(&self.sys, dofs, self.alpha, self.gamma)
                }
                _ => StepSolver::new(&self.sys, dofs, self.alpha, self.gamma),
            });
        }
        self.solver.as_mut().expect("just built")
    }

    /// Decide, once, how the crack iterations solve their linear systems.
    /// The cohesive springs and the crack flow touch only the crack path's
    /// u_y DOFs and the crack-line pressure nodes, and a release only frees
    /// one more u_y on the path, so the rest of the step matrix is the same
    /// for the whole run (fixed Δt). Condensed onto the path
    /// ([`CrackSystem`], the continuum factored once), an iteration costs a
    /// dense LDLᵀ of the m path unknowns (m³/3 flops) and one sparse solve;
    /// a direct iteration refactors the whole matrix (Σ colcount² flops,
    /// the factor's cost model). The cheaper one is taken, by that flop
    /// count (deterministic: never by a clock).
    fn choose_linear_path(&mut self) -> Result<(), sparse::FactorError> {
        if !matches!(self.linear, LinearPath::Undecided) {
            return Ok(());
        }
        let m = &self.sys.mesh;
        let tip = self.i_tip;
        self.i_tip = self.i_end;
        let pattern = Dofs::new(&self.u_fixed(), &self.p_fixed());
        self.i_tip = tip;
        let u_line: Vec<usize> = (self.i_notch..self.i_end)
            .map(|i| 2 * m.node(i, 0) + 1)
            .filter(|&d| pattern.u[d].is_some())
            .collect();
        let p_line: Vec<usize> = (0..=self.i_end / 2)
            .filter(|&k| pattern.p[k].is_some())
            .collect();
        let c = CrackSystem::new(&self.sys, pattern, &u_line, &p_line, self.alpha, self.gamma)?;
        let dense = (c.interface_len() as f64).powi(3) / 3.0;
        self.linear = if dense < c.schur().rest_factor().factor_flops() {
            tracing::debug!(
                interface = c.interface_len(),
                dense_flops = dense,
                sparse_flops = c.schur().rest_factor().factor_flops(),
                "cohesive: crack iterations on the condensed crack-line system"
            );
            self.solver = None;
            LinearPath::Condensed(Box::new(c))
        } else {
            tracing::debug!(
                interface = c.interface_len(),
                dense_flops = dense,
                sparse_flops = c.schur().rest_factor().factor_flops(),
                "cohesive: crack iterations refactor the whole step matrix"
            );
            LinearPath::Direct
        };
        Ok(())
    }

    /// Predictors (w, z) of the step from the committed state.
    fn predictors(&self) -> (Vec<f64>, Vec<f64>) {
        match &self.gn22 {
            Some(g) => {
                let n = self.u.len();
                let (mut vh, mut ah) = (vec![0.0; n], vec![0.0; n]);
                g.predict(&self.u, &self.v, &self.acc, &mut vh, &mut ah);
                (vh, ah)
            }
            None => (
                self.u.iter().map(|x| -x / self.dt).collect(),
                vec![0.0; self.u.len()],
            ),
        }
    }

    /// Linearized cohesive springs and forces (at the iterate u: traction
    /// t(w) − k_t w moved to the load side) and the crack lubrication.
    #[allow(clippy::type_complexity)]
    fn crack_terms(
        &self,
        u: &[f64],
        theta: f64,
    ) -> (Vec<(usize, f64)>, Vec<(usize, f64)>, Entries) {
        let m = &self.sys.mesh;
        let uy = |i: usize| u[2 * m.node(i, 0) + 1];
        let mut springs = Vec::new();
        let mut forces = Vec::new();
        for i in self.i_notch..self.i_tip {
            let dof = 2 * m.node(i, 0) + 1;
            let w = 2.0 * uy(i);
            let (t, kt) = self.law.traction_and_tangent(w, self.w_max[i], theta);
            // Force on u_y: −ℓ t(w) ≈ −ℓ [t + k_t (w' − w)], w' = 2 u_y'.
            springs.push((dof, 2.0 * self.weights[i] * kt));
            forces.push((dof, -self.weights[i] * (t - kt * w)));
        }
        let mut flow = Entries::new();
        for ex in 0..m.nex {
            if 2 * ex + 2 > self.i_tip {
                break;
            }
            let w = [0, 1, 2].map(|a| 2.0 * uy(2 * ex + a));
            let h = interface::lubrication(m.xs[ex + 1] - m.xs[ex], w, self.cfg.viscosity);
            for a in 0..2 {
                for b in 0..2 {
                    flow.push((ex + a, ex + b, h[a][b]));
                }
            }
        }
        (springs, forces, flow)
    }

    /// Solve the current step with the nonlinear crack terms.
    fn solve_step(&mut self) -> Result<(), HandlerError> {
        let (w, z) = self.predictors();
        let m = &self.sys.mesh;
        let mut f_p = vec![0.0; m.p_nodes()];
        f_p[0] = 0.5 * self.cfg.injection * self.load;
        let f_u = vec![0.0; m.u_dofs()];
        let mut u_presc = vec![0.0; m.u_dofs()];
        if let Some(ev) = &self.cfg.edge_velocity {
            for &d in &self.moving {
                u_presc[d] = ev.velocity * self.time * self.load;
            }
        }
        let mut p_presc = vec![0.0; m.p_nodes()];
        if let Some(r) = &self.cfg.mouth_pressure {
            p_presc[0] = (r.rate * self.time).min(r.max) * self.load;
        }
        let mut guess = if self.has_trial {
            self.trial_u.clone()
        } else {
            self.u.clone()
        };
        let (tol, max_it) = (self.cfg.tolerance, self.cfg.max_iterations);
        let step_time = self.time;
        // Newton on the cohesive law (its negative softening slope in the
        // matrix) while the step matrix keeps its quasi-definite inertia; when
        // it does not (softening nodes stiffer than the medium around them),
        // the largest fraction θ of the slope on THETA_LADDER that keeps it
        // (θ = 0: the non-negative iteration stiffness), for the rest of the
        // step; a mode of softening s and stiffness k contracts by
        // (1 − θ) s/(k − θ s) per iteration, so θ close to the limit matters.
        let mut theta = 1.0;
        let mut it = 0;
        while it < max_it {
            let (springs, forces, flow) = self.crack_terms(&guess, theta);
            let mut f_it = f_u.clone();
            for &(d, f) in &forces {
                f_it[d] += f;
            }
            let inp = StepInput {
                f_u: &f_it,
                f_p: &f_p,
                z: &z,
                w: &w,
                u_presc: &u_presc,
                p_presc: &p_presc,
                springs: &springs,
                crack_flow: &flow,
            };
            let solved = self.choose_linear_path().and_then(|()| {
                self.step_solver();
                let solver = self.solver.as_mut().expect("built above");
                match &mut self.linear {
                    LinearPath::Condensed(c) => solver.solve_condensed(&self.sys, &inp, c),
                    _ => solver.solve(&self.sys, &inp),
                }
            });
            let (mut un, mut pn) = match solved {
                Ok(x) => x,
                Err(
                    e @ (sparse::FactorError::WrongInertia { .. }
                    | sparse::FactorError::Singular { .. }),
                ) if springs.iter().any(|s| s.1 < 0.0) => {
                    theta = theta_below(theta);
                    tracing::debug!(
                        time = step_time,
                        iteration = it,
                        theta,
                        "cohesive: {e} with the softening tangent; scaled"
                    );
                    continue;
                }
                Err(e) => {
                    return Err(EquilibriumError::Solve {
                        model: "cohesive FEM",
                        time: step_time,
                        source: ErrorSource::new(e),
                        hint: "is the model supported? check the edge conditions",
                    }
                    .into());
                }
            };
            // After KINK_AFTER full steps without convergence (a limit cycle
            // of Newton on the piecewise-linear law, docs/validation-kgd.md),
            // each correction stops just past the first kink of the law that
            // a crack-line node reaches, so the next iteration linearizes on
            // the branch the node has entered.
            let mut lambda = 1.0;
            if it >= KINK_AFTER {
                lambda = self.kink_fraction(&guess, &un);
                if lambda < 1.0 {
                    for (a, b) in un.iter_mut().zip(&guess) {
                        *a = b + lambda * (*a - b);
                    }
                    for (a, b) in pn.iter_mut().zip(&self.trial_p) {
                        *a = b + lambda * (*a - b);
                    }
                }
            }
            let du = un
                .iter()
                .zip(&guess)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            let dp = pn
                .iter()
                .zip(&self.trial_p)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            let umax = un.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            let pmax = pn.iter().fold(1.0f64, |a, x| a.max(x.abs()));
            let converged =
                it > 0 && lambda == 1.0 && du <= tol * umax.max(1e-300) && dp <= tol * pmax;
            tracing::trace!(
                time = step_time,
                tip = self.i_tip,
                iteration = it,
                du = du / umax.max(1e-300),
                dp = dp / pmax,
                "cohesive crack iteration"
            );
            self.trial_p = pn;
            guess = un;
            if converged {
                let (sparse_solves, dense_factorizations) = match &self.linear {
                    LinearPath::Condensed(c) => {
                        (c.schur().sparse_solves(), c.schur().dense_factorizations())
                    }
                    _ => (0, 0),
                };
                tracing::debug!(
                    time = step_time,
                    tip = self.i_tip,
                    iterations = it,
                    sparse_solves,
                    dense_factorizations,
                    "cohesive crack iteration converged"
                );
                self.trial_u = guess;
                self.has_trial = true;
                self.finish_equilibrium(&inp);
                self.record_solve();
                return Ok(());
            }
            it += 1;
        }
        Err(EquilibriumError::NotConverged {
            model: "cohesive FEM",
            time: step_time,
            iteration: "crack iteration",
            iterations: max_it,
            hint: "raise cohesive.max_iterations or lower drive.dt",
        }
        .into())
    }

    /// Update the opening history and the tip stress at the converged state.
    fn finish_equilibrium(&mut self, inp: &StepInput) {
        let m = &self.sys.mesh;
        for i in 0..m.gx {
            let w = 2.0 * self.trial_u[2 * m.node(i, 0) + 1];
            self.w_max_trial[i] = self.w_max[i].max(w);
        }
        self.tip_stress = if self.i_tip < self.i_end {
            let dof = 2 * m.node(self.i_tip, 0) + 1;
            let r = self.solver.as_ref().map_or(0.0, |s| {
                s.reactions(&self.sys, inp, &self.trial_u, &self.trial_p)[dof]
            });
            let sn = -r / self.weights[self.i_tip];
            let s = self.sys.crack_line_stress(&self.trial_u, self.i_tip);
            Some([s[0], sn, s[2]])
        } else {
            None
        };
    }

    /// The fraction λ ∈ (0, 1] of the correction from `from` to `to` at which
    /// the first crack-line node (notch to tip) reaches a kink of the law on
    /// its way, w = 0, w_floor, its w_max or w_c, pushed 10⁻⁶ past it (1: no
    /// kink on the way). λ has a floor of 10⁻³ so that a node sitting on a
    /// kink cannot stall the iteration.
    fn kink_fraction(&self, from: &[f64], to: &[f64]) -> f64 {
        let m = &self.sys.mesh;
        let (wf, wc) = (self.law.w_floor(), self.law.critical_opening());
        let mut lambda: f64 = 1.0;
        for i in self.i_notch..self.i_tip {
            let d = 2 * m.node(i, 0) + 1;
            let (w0, w1) = (2.0 * from[d], 2.0 * to[d]);
            for k in [0.0, wf, self.w_max[i], wc] {
                if (w0 - k) * (w1 - k) < 0.0 {
                    lambda = lambda.min((k - w0) / (w1 - w0) * (1.0 + 1e-6));
                }
            }
        }
        lambda.clamp(1e-3, 1.0)
    }

    /// Append the converged state to the per-solve history (`tip.csv`).
    fn record_solve(&mut self) {
        self.history.push(vec![
            self.step as f64,
            f64::from(self.advances),
            self.time,
            self.crack_length(),
            self.cmod(),
            self.mouth_pressure(),
            self.notch_pressure(),
            self.released_length(),
            self.last_angle,
        ]);
    }

    /// Crack pressure at the notch tip (current equilibrium).
    pub fn notch_pressure(&self) -> f64 {
        self.trial_p[self.i_notch / 2]
    }

    /// (σ₁, angle of the advance direction to the path in degrees) at the tip.
    fn tip_rankine(&self) -> Option<(f64, f64)> {
        let s = self.tip_stress?;
        let (s1, _, theta) = continuum::principal(s);
        // The crack advances normal to σ₁: direction θ + 90°; the path is the x axis.
        let mut d = (theta + std::f64::consts::FRAC_PI_2).rem_euclid(std::f64::consts::PI);
        if d > std::f64::consts::FRAC_PI_2 {
            d = std::f64::consts::PI - d;
        }
        Some((s1, d.to_degrees()))
    }

    /// The normal traction σ′_n that decides the advance, compared with the
    /// tip segment's threshold f_t (the Rankine criterion on the crack line).
    ///
    /// * At the notch (nothing released yet): σ₁ of the effective stress at
    ///   the notch-tip node ([`Self::tip_rankine`]), the initiation rule.
    /// * Once segments are released: the traction of the cohesive law itself
    ///   at the last released node (the midside node of the tip segment) on
    ///   its elastic branch, σ′_n = (f_t/w_floor) w. It exceeds f_t exactly
    ///   when that node has passed the peak of the law (w > w_floor), i.e.
    ///   when the cohesive zone has crossed the whole released segment and
    ///   the intact node ahead would have to carry more than f_t. The intact
    ///   ligament is the rigid limit of the elastic branch, so the front of the
    ///   cohesive zone moves as on a path cohesive everywhere, independently of
    ///   the segment length. The traction at the intact node itself (the
    ///   constraint's reaction) is not used: on the ligament of an undrained
    ///   incompressible medium the effective stress has no singular part
    ///   (σ′_yy = σ_yy + p, p = −σ_mean) and its nodal value is dominated by
    ///   the oscillation of the pore pressure between corner nodes
    ///   (docs/validation-kgd.md).
    ///
    /// With `insertion = "extrinsic"` (Secchi & Schrefler) the initiation
    /// rule holds at every tip: σ₁ of the effective stress at the intact tip
    /// node, so that a segment is inserted only once its tie carries more
    /// than f_t, and its faces start on the softening branch.
    fn advance_stress(&self) -> Option<f64> {
        if self.i_tip >= self.i_end {
            return None;
        }
        if self.i_tip == self.i_notch || self.cfg.insertion == Insertion::Extrinsic {
            return self.tip_rankine().map(|(s1, _)| s1);
        }
        let (ft, wf) = (self.law.strength(), self.law.w_floor());
        Some(ft / wf * self.opening(self.i_tip - 1))
    }

    /// The tip segment and its (σ′_n, f_t) when the tip can still advance.
    fn segment_state(&self, e: usize) -> Option<(f64, f64)> {
        let tip_segment = (self.i_tip - self.i_notch) / 2;
        if e != tip_segment {
            return None;
        }
        Some((self.advance_stress()?, *self.thresholds.get(e)?))
    }
}

impl Handler for Cohesive {
    fn model(&self) -> &'static str {
        "cohesive"
    }

    fn element_count(&self) -> usize {
        self.thresholds.len()
    }

    fn apply_drive(&mut self, time: f64, load: f64) -> Result<(), HandlerError> {
        if !load.is_finite() {
            return Err(DriveError::NonFiniteLoad(load).into());
        }
        if self.has_trial {
            if let Some(g) = &self.gn22 {
                let n = self.u.len();
                let (mut vh, mut ah) = (vec![0.0; n], vec![0.0; n]);
                g.predict(&self.u, &self.v, &self.acc, &mut vh, &mut ah);
                g.correct(&self.trial_u, &vh, &ah, &mut self.v, &mut self.acc);
            }
            self.u.clone_from(&self.trial_u);
            self.p.clone_from(&self.trial_p);
            self.w_max.clone_from(&self.w_max_trial);
        }
        self.time = time;
        self.load = load;
        self.advances = 0;
        self.step += 1;
        Ok(())
    }

    fn load_to_next_threshold(&mut self) -> Result<Option<Trigger>, HandlerError> {
        Err(DriveError::Unsupported {
            model: "cohesive FEM",
            why: "the cohesive FEM is nonlinear in the load (cohesive law, cubic law): use drive.mode = \"schedule\"",
        }
        .into())
    }

    fn equilibrate(&mut self) -> Result<(), HandlerError> {
        self.solve_step()
    }

    fn exceedances(&self, out: &mut Vec<Exceedance>) {
        scan_exceedances(self.thresholds.len(), out, |e| self.segment_state(e));
    }

    fn exceedance_of(&self, element: ElementId) -> Option<Exceedance> {
        exceedance_from(element, self.thresholds.len(), |e| self.segment_state(e))
    }

    fn redraw_threshold(&self, _element: ElementId, _rng: &mut Pcg64) -> Option<f64> {
        None // a released segment stays released
    }

    fn rupture(
        &mut self,
        element: ElementId,
        new_threshold: Option<f64>,
    ) -> Result<RuptureOutcome, HandlerError> {
        let err = |what: ElementFault| HandlerError::Element { element, what };
        let tip_segment = (self.i_tip - self.i_notch) / 2;
        if element as usize != tip_segment || self.i_tip >= self.i_end {
            return Err(err(ElementFault::NotAllowed {
                allowed: format!(
                    "the tip segment ({tip_segment} of {})",
                    self.thresholds.len()
                ),
            }));
        }
        if new_threshold.is_some() {
            return Err(err(ElementFault::NewThreshold {
                law: "a released segment gets no new threshold".into(),
                given: new_threshold,
            }));
        }
        if let Some((_, angle)) = self.tip_rankine() {
            self.last_angle = angle;
        }
        self.i_tip += 2;
        self.solver = None;
        self.advances += 1;
        Ok(RuptureOutcome {
            damage_after: 1,
            stiffness_after: 0.0,
        })
    }

    fn is_collapsed(&self) -> bool {
        self.i_tip >= self.i_end
    }

    fn observable_names(&self) -> Vec<String> {
        [
            "crack_length",
            "cmod",
            "mouth_pressure",
            "advances",
            "advance_angle_deg",
            "notch_pressure",
            "released_length",
        ]
        .map(String::from)
        .to_vec()
    }

    fn observables(&self) -> Vec<f64> {
        vec![
            self.crack_length(),
            self.cmod(),
            self.mouth_pressure(),
            f64::from(self.advances),
            self.last_angle,
            self.notch_pressure(),
            self.released_length(),
        ]
    }

    fn state_digest(&self) -> u64 {
        let mut d = Fnv64::new();
        d.u64(self.i_tip as u64);
        for &x in self
            .trial_u
            .iter()
            .chain(&self.trial_p)
            .chain(&self.w_max_trial)
        {
            d.f64(x);
        }
        d.f64(self.time).f64(self.load);
        d.finish()
    }
}

impl crate::solvers::Model for Cohesive {}

impl crate::output::ModelOutput for Cohesive {
    fn series_name(&self) -> Option<&'static str> {
        Some("tip")
    }

    fn series_with_tick_and_load(&self) -> bool {
        false
    }

    /// `tip.csv`: one row per converged solve ([`TIP_COLUMNS`]), so that the
    /// pressure after every advance inside a step is there (paper Fig. 5).
    fn series_table(&self) -> Option<crate::output::SeriesTable> {
        Some(crate::output::SeriesTable {
            columns: TIP_COLUMNS.map(String::from).to_vec(),
            rows: self.history.clone(),
        })
    }

    fn profile(&self) -> Option<Vec<(f64, f64)>> {
        Some(self.opening_profile())
    }

    fn field_snapshot(&self) -> Option<crate::output::fields::FieldSnapshot> {
        Some(self.snapshot())
    }

    fn crack_snapshot(&self) -> Option<crate::output::fields::FieldSnapshot> {
        Some(self.crack_snapshot())
    }

    fn pressure_grid(&self) -> Option<crate::output::contours::GridField> {
        Some(self.pressure_grid())
    }

    /// The midpoint of each interface segment on the crack line (m): the
    /// midside node of its element edge; y = 0.
    fn element_positions(&self) -> Option<Vec<[f64; 2]>> {
        let m = &self.sys.mesh;
        Some(
            (0..self.thresholds.len())
                .map(|e| [m.grid_x(self.i_notch + 2 * e + 1), 0.0])
                .collect(),
        )
    }
}

/// Write `crack_length.png`, `cmod.png` and `mouth_pressure.png` (with the
/// KGD curves K1–K3 when the scenario injects into an impermeable medium,
/// evaluated with ν = 0.5, the undrained incompressible limit) into a run directory.
pub fn write_figures(
    dir: &std::path::Path,
    name: &str,
    cfg: &CohesiveConfig,
    rows: &[(f64, f64, Vec<f64>)],
) -> Result<(), crate::output::FigureError> {
    use crate::output::plot::{Series, plot_series};
    let col = |k: usize, label: &str| Series {
        name: label.into(),
        points: rows.iter().map(|r| (r.0, r.2[k])).collect(),
        dashed: false,
        color: 0,
        marker: crate::output::plot::Marker::None,
    };
    let kgd = if cfg.injection > 0.0 {
        kgd_reference(cfg).ok()
    } else {
        None
    };
    let reference = |k: usize, kgd: &kgd::KgdAnalytical| {
        let pts: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.0 > 0.0)
            .map(|r| {
                let t = r.0;
                (t, [kgd.length(t), kgd.cmod(t), kgd.mouth_pressure(t)][k])
            })
            .collect();
        Series {
            name: ["KGD (K1)", "KGD (K2)", "KGD (K3)"][k].into(),
            points: pts,
            dashed: true,
            color: 1,
            marker: crate::output::plot::Marker::None,
        }
    };
    for (k, file, label, unit) in [
        (0, "crack_length.png", "crack length L", "L (m)"),
        (1, "cmod.png", "CMOD", "CMOD (m)"),
        (2, "mouth_pressure.png", "crack-mouth pressure", "p (Pa)"),
    ] {
        let mut s = vec![col(k, label)];
        if let Some(kgd) = &kgd {
            s.push(reference(k, kgd));
        }
        plot_series(
            &dir.join(file),
            &s,
            &format!("{name}: {label}"),
            "time (s)",
            unit,
        )?;
    }
    if cfg.analysis == Analysis::Dynamic {
        // The crack-mouth pressure; when it is prescribed (hydraulic loading),
        // the crack pressure at the notch tip, after the ramp has ended.
        let (k, onset, what) = match &cfg.mouth_pressure {
            Some(r) => (5, r.max / r.rate, "notch-tip crack pressure"),
            None => (2, 0.0, "crack-mouth pressure"),
        };
        // FFT after the loading onset (numerics::spectrum: Hann window, the
        // least-squares line removed because the pressure still drifts).
        let (times, values): (Vec<f64>, Vec<f64>) = rows
            .iter()
            .filter(|r| r.0 > onset)
            .map(|r| (r.0, r.2[k]))
            .unzip();
        let opts = SpectrumOptions {
            detrend: true,
            ..SpectrumOptions::default()
        };
        match amplitude_spectrum(&times, &values, onset, &opts) {
            Ok(spec) => {
                let mut text = Vec::new();
                write_spectrum_csv(&spec, &mut text).map_err(|source| {
                    crate::output::FigureError::Format {
                        what: "spectrum.csv",
                        source,
                    }
                })?;
                let path = dir.join("spectrum.csv");
                use crate::output::columns::{Column, write_sidecar};
                write_sidecar(
                    &path,
                    "cohesive",
                    &[
                        Column::new("frequency", "Hz", "frequency of the bin"),
                        Column::new("amplitude", "Pa", &format!("amplitude of the {what}")),
                    ],
                )?;
                crate::output::fs::write_atomic(&path, &text)?;
                let s = Series {
                    name: what.into(),
                    points: spec
                        .frequencies
                        .iter()
                        .zip(&spec.amplitudes)
                        .skip(1)
                        .map(|(&f, &a)| (f, a))
                        .collect(),
                    dashed: false,
                    color: 0,
                    marker: crate::output::plot::Marker::None,
                };
                // Log axes, so that peaks a decade apart in frequency and
                // amplitude are both visible; the resolution Δf = 1/T is that
                // of the record (no zero-padding: it interpolates, it does not
                // resolve), with the Hann window.
                crate::output::plot::plot_series_loglog(
                    &dir.join("spectrum.png"),
                    &[s],
                    &format!(
                        "{name}: spectrum of the {what} (Hann, Δf = {:.0} Hz)",
                        spec.bin_width()
                    ),
                    "frequency (Hz)",
                    "amplitude (Pa)",
                )?;
            }
            Err(e) => tracing::warn!("no spectrum of the {what}: {e}"),
        }
    }
    Ok(())
}

/// Write `fig5.png` (paper Fig. 5): the net crack-mouth pressure after every
/// solve of `table` (`tip.csv`: several rows at one time when a step
/// advances, so the jumps at the advances are vertical), a marker at the
/// re-solve after each advance, the notch-tip pressure, the paper's (K3)
/// and the M-vertex and K-vertex net pressures (PHYSICS.md K3 with ν = ½,
/// K4, K5 with E′ = 4G, the undrained incompressible medium; μ′ = 12μ,
/// Q₀ = 2·injection, K_IC = (E′G_F)^{1/2}).
pub fn write_fig5(
    dir: &std::path::Path,
    name: &str,
    cfg: &CohesiveConfig,
    table: &crate::output::SeriesTable,
) -> Result<(), crate::output::FigureError> {
    use crate::output::plot::{Marker, Marks, Series, plot_series_with_marks};
    let col = |c: &str| TIP_COLUMNS.iter().position(|n| *n == c).unwrap_or(0);
    let (kt, km, kn) = (col("time"), col("mouth_pressure"), col("notch_pressure"));
    let ka = col("advance");
    let curve = |k: usize, label: &str, color: usize| Series {
        name: label.into(),
        points: table.rows.iter().map(|r| (r[kt], r[k])).collect(),
        dashed: false,
        color,
        marker: crate::output::plot::Marker::None,
    };
    let e_prime = 4.0 * cfg.shear_modulus;
    let q0 = 2.0 * cfg.injection;
    let times: Vec<f64> = table
        .rows
        .iter()
        .map(|r| r[kt])
        .filter(|&t| t > 0.0)
        .collect();
    let mut series = vec![
        curve(km, "mouth pressure (every solve)", 0),
        curve(kn, "notch-tip pressure", 2),
    ];
    if let Ok(k3) = kgd_reference(cfg) {
        series.push(Series {
            name: "paper's (K3)".into(),
            points: times
                .iter()
                .map(|&t| (t, k3.net_mouth_pressure(t)))
                .collect(),
            dashed: true,
            color: 4,
            marker: crate::output::plot::Marker::None,
        });
    }
    if let Ok(m) = kgd::AdachiDetournayKgd::new(e_prime, cfg.viscosity, q0) {
        series.push(Series {
            name: "M-vertex (K4)".into(),
            points: times.iter().map(|&t| (t, m.net_pressure(t))).collect(),
            dashed: true,
            color: 1,
            marker: crate::output::plot::Marker::None,
        });
    }
    let k_ic = (e_prime * cfg.law.fracture_energy()).sqrt();
    if let Ok(k) = kgd::ToughnessKgd::new(e_prime, k_ic, q0) {
        series.push(Series {
            name: "K-vertex (K5)".into(),
            points: times.iter().map(|&t| (t, k.net_pressure(t))).collect(),
            dashed: true,
            color: 3,
            marker: crate::output::plot::Marker::None,
        });
    }
    let advances = Marks {
        name: "mouth pressure after an advance".into(),
        points: table
            .rows
            .iter()
            .filter(|r| r[ka] > 0.0)
            .map(|r| (r[kt], r[km]))
            .collect(),
        color: 0,
        marker: Marker::Ring,
    };
    plot_series_with_marks(
        &dir.join("fig5.png"),
        &series,
        &[advances],
        &format!("{name}: crack-mouth pressure at every advance (Fig. 5)"),
        "time (s)",
        "net pressure (Pa)",
    )?;
    Ok(())
}

/// Cohesive-FEM bytes per unknown and per log₂ of the unknown count (see [`crate::resources`]).
pub const COHESIVE_BYTES: f64 = 300.0;

impl crate::solvers::Solver for CohesiveConfig {
    fn name(&self) -> &'static str {
        "cohesive"
    }

    fn check(&self, drive: &crate::kernel::DriveMode) -> Result<(), crate::kernel::ConfigError> {
        self.validate()?;
        match drive {
            crate::kernel::DriveMode::QuasistaticExtremal { .. } => {
                Err(crate::kernel::ConfigError::rule(
                    "drive.mode",
                    "drive.mode = \"quasistatic-extremal\" is not available for the cohesive FEM (nonlinear in the load); use drive.mode = \"schedule\" (a tick is a time step)",
                ))
            }
            crate::kernel::DriveMode::Schedule { .. } => Ok(()),
        }
    }

    fn draw_disorder(&self, _rng: &mut Pcg64) -> Vec<f64> {
        vec![self.law.strength(); self.segments()]
    }

    fn build(
        &self,
        disorder: Vec<f64>,
        drive: &crate::kernel::DriveMode,
    ) -> Result<Box<dyn crate::solvers::Model>, HandlerError> {
        Ok(Box::new(Cohesive::new(
            self,
            disorder,
            crate::solvers::tick_dt(drive),
        )?))
    }

    fn stations(&self) -> Vec<f64> {
        self.stations.clone()
    }

    fn write_figures(
        &self,
        dir: &std::path::Path,
        scenario_name: &str,
        series: crate::solvers::SeriesFigures<'_>,
    ) -> Result<(), crate::output::FigureError> {
        write_figures(dir, scenario_name, self, series.rows)?;
        match series.table {
            Some(table) if self.injection > 0.0 => write_fig5(dir, scenario_name, self, table),
            _ => Ok(()),
        }
    }

    fn memory_estimate(&self) -> crate::solvers::MemoryEstimate {
        let mesh = Mesh::new(&self.mesh.x, &self.mesh.y);
        let n = (mesh.u_dofs() + mesh.p_nodes()) as f64;
        crate::solvers::MemoryEstimate {
            bytes: n * COHESIVE_BYTES * n.max(2.0).log2(),
            basis: format!(
                "{}×{} elements, {n} unknowns × {COHESIVE_BYTES} B × log₂ n",
                mesh.nex, mesh.ney
            ),
            elements: mesh.nex as f64,
        }
    }

    fn fill_sections(&self, sections: &mut crate::solvers::SolverSections) {
        sections.cohesive = Some(self.clone());
    }
}
