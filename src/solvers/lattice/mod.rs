//! The continuous-damage fully saturated lattice (CDFSM, paper §3) as a kernel handler.
//!
//! Balance laws (PHYSICS.md §2): momentum (L1) with effective stress (L2)
//! and mass balance (L3) of an incompressible solid and fluid, discretized
//! as (L4)
//!
//! ```text
//! K u − Q p + M ü = f_u,      Qᵀ u̇ + H p = f_p
//! ```
//!
//! on the three-layer element ([`mesh`], [`assembly`]). Both time
//! integrators lead to one symmetric quasi-definite system per step,
//!
//! ```text
//! [ αM + K   −Q  ] [u]   [ f_u − M z + Q_fp p_p              ]
//! [  −Qᵀ    −γH  ] [p] = [ −γ f_p + γ Qᵀ w + γ H_fp p_p      ]
//! ```
//!
//! * quasi-static, backward Euler: α = 0, γ = Δt, w = −uₙ/Δt, z = 0
//!   (from Qᵀ(u_{n+1} − uₙ)/Δt + H p_{n+1} = f_p, second row times −Δt);
//! * dynamic, GN22 (G1–G3): α = 2/(β₂Δt²), γ = β₂Δt/(2β₁), w = ȧ̂_u, z = ä̂_u
//!   (A = [[αM + K, −Q], [Qᵀ/γ, H]], second row times −γ);
//!
//! where p_p are prescribed pressures (drained edges, pressure sources) and
//! the subscripts f, p split free and prescribed pressure nodes. Inside a
//! cascade the system is re-solved from the same start state with the
//! damaged stiffness; each damage is a rank-one change of K, handled by the
//! low-rank solver of [`crate::numerics::sparse`] without refactoring.
//!
//! Damage (annealed disorder): when a truss's stress measure (|σ| or σ)
//! exceeds its threshold, E ← (1 − D)E and a new threshold is drawn; after
//! `max_damages` events the truss is broken (E = 0).
//!
//! Floating fragments: in quasi-static runs a cluster of nodes that broken
//! trusses have cut off from every supported node has no stiffness against
//! rigid motion, and a node whose remaining trusses are all parallel can
//! slide across them; either makes K̃ singular. After every iteration that
//! breaks a truss, the intact-truss graph is searched (union–find) and each
//! node's stiffness Σ k n nᵀ is checked for rank 2; every node of an
//! unsupported cluster and every such mechanism node gets a grounding spring
//! `floating_stiffness`·E₀A/(h/2) on its free DOFs (a rank-one update like a
//! damage). A rigid motion strains no truss, so this changes no stress in a
//! fragment; it only fixes its position. A mechanism spanning several nodes
//! (two rigid clusters joined at one hinge node) escapes these checks; the
//! LDLᵀ pivot check then names a singular displacement unknown, whose node
//! is grounded the same way before the solve is repeated. In the
//! indefinite coupled factorization a mechanism's zero pivot can also
//! surface, amplified by rounding, as a wrong-sign pivot at another unknown
//! (one already grounded, or a pressure): then the displacement block
//! K̃ = K + grounding springs, which is positive semidefinite and factors
//! stably without pivoting, is factored alone, and the node of each zero
//! pivot it shows is grounded (one node per factorization of K̃) until it
//! factors. At most 64 retries of the coupled solve; after that, or when
//! neither check finds a node to ground, the run stops with an error, never
//! a NaN. In
//! dynamic runs the mass keeps the system definite and nothing is added.

pub mod assembly;
pub mod config;
pub mod figures;
pub mod mesh;

use rand_pcg::Pcg64;

use crate::kernel::digest::Fnv64;
use crate::kernel::scheduler::TIME_TOLERANCE;
use crate::kernel::{
    DriveError, ElementFault, ElementId, EquilibriumError, ErrorSource, Exceedance, Handler,
    HandlerError, HandlerState, RuptureOutcome, StateError, Trigger, exceedance_from,
};
use crate::numerics::gn22::Gn22;
use crate::numerics::sparse::{
    FactorError, LdltFactor, LowRankSolver, LowRankState, RefactorPolicy, SymMatrix,
    TripletBuilder, phase_end,
};
use crate::stats::window::BreakdownWatch;

use assembly::Entries;
pub use config::LatticeConfig;
use config::{Analysis, Criterion, LinearSolver, Source};
use mesh::{Mesh, Truss};

/// Grounding rounds after singular or wrong-sign pivots in one solve before giving up.
const MAX_GROUNDING_RETRIES: usize = 64;

/// A point source resolved to a pressure node.
#[derive(Debug, Clone, Copy)]
enum PointLoad {
    Pressure { node: usize, value: f64 },
    SkeletonPressure { node: usize, value: f64 },
    Flux { node: usize, value: f64 },
}

/// Version of [`LatticeState`], the lattice's checkpoint layout.
const STATE_VERSION: u32 = 1;

/// What a checkpoint of the lattice holds: every field a tick changes. The
/// mesh, the assembled Q, H, M, the loads and the probes follow from the
/// scenario; the linear solver is rebuilt from its last refactorization and
/// the updates since ([`LowRankState`]), so the run continues bit for bit.
#[derive(serde::Serialize, serde::Deserialize)]
struct LatticeState {
    stiffness: Vec<f64>,
    damage: Vec<u32>,
    thresholds: Vec<f64>,
    grounded: Vec<bool>,
    u: Vec<f64>,
    p: Vec<f64>,
    v: Vec<f64>,
    acc: Vec<f64>,
    trial_u: Vec<f64>,
    trial_p: Vec<f64>,
    has_trial: bool,
    step_rhs: Option<Vec<f64>>,
    time: f64,
    load: f64,
    broke_since_check: bool,
    solver: LowRankState,
}

/// Version 2 of the checkpoint state, written when `stop_at_breakdown` is
/// on: version 1 plus the breakdown watch (so the checkpoints of every other
/// run keep version 1's bytes).
#[derive(serde::Serialize, serde::Deserialize)]
struct WatchedLatticeState {
    state: LatticeState,
    watch: WatchState,
}

/// The checkpoint state version with the breakdown watch.
const WATCHED_STATE_VERSION: u32 = 2;

/// The lattice model and its state.
pub struct Lattice {
    cfg: LatticeConfig,
    mesh: Mesh,
    area: f64,
    dt: f64,
    stiffness: Vec<f64>,
    damage: Vec<u32>,
    thresholds: Vec<f64>,
    q: Entries,
    h: Entries,
    m: Entries,
    solver: LowRankSolver,
    gn22: Option<Gn22>,
    alpha: f64,
    gamma: f64,
    /// True when some edge prescribes a non-zero velocity.
    moving_edges: bool,
    loads: Vec<PointLoad>,
    /// Edge traction forces at load 1 (raw DOFs).
    traction: Vec<f64>,
    probes: Vec<(String, usize)>,
    grounded: Vec<bool>,
    // State: committed (start of the step) and trial (current equilibrium).
    u: Vec<f64>,
    p: Vec<f64>,
    v: Vec<f64>,
    acc: Vec<f64>,
    trial_u: Vec<f64>,
    trial_p: Vec<f64>,
    has_trial: bool,
    /// The trusses as the exceedance scan reads them (see [`ScanTruss`]).
    scan: Vec<ScanTruss>,
    /// Right-hand side of the current step (the same for every iteration of a cascade).
    step_rhs: Option<Vec<f64>>,
    time: f64,
    load: f64,
    broke_since_check: bool,
    /// `stop_at_breakdown`: the window rule's watch over the end state of
    /// each tick (`None` when off).
    watch: Option<Watch>,
}

/// A free node whose stiffness determinant is below this fraction of its
/// trace squared is a mechanism (it can move without straining a truss).
const MECHANISM_TOLERANCE: f64 = 1e-9;

fn factor_error(e: FactorError) -> HandlerError {
    HandlerError::Singular {
        model: "lattice",
        hint: "a part of the lattice may be unsupported",
        source: crate::kernel::ErrorSource::new(e),
    }
}

impl Lattice {
    /// Number of trusses of an nx × ny lattice.
    pub fn truss_count(nx: usize, ny: usize) -> usize {
        let (gx, gy) = (2 * nx + 1, 2 * ny + 1);
        (gx - 1) * gy + gx * (gy - 1) + 2 * (gx - 1) * (gy - 1)
    }

    /// Build the lattice with the given truss thresholds and time step `dt`.
    pub fn new(cfg: &LatticeConfig, thresholds: Vec<f64>, dt: f64) -> Result<Self, HandlerError> {
        let cfg = cfg.clone();
        let centre = [
            0.5 * cfg.nx as f64 * cfg.cell_size,
            0.5 * cfg.ny as f64 * cfg.cell_size,
        ];
        // A mesh only to place the sources (the model's mesh depends on
        // them); dropped here, before the matrices are assembled and factored.
        let probe_mesh = Mesh::new(&cfg, &[]);
        let loads: Vec<PointLoad> = cfg
            .sources
            .iter()
            .map(|s| match *s {
                Source::Pressure { value, at } => PointLoad::Pressure {
                    node: probe_mesh.nearest_p_node(at.unwrap_or(centre)),
                    value,
                },
                Source::SkeletonPressure { value, at } => PointLoad::SkeletonPressure {
                    node: probe_mesh.nearest_p_node(at.unwrap_or(centre)),
                    value,
                },
                Source::Flux { value, at } => PointLoad::Flux {
                    node: probe_mesh.nearest_p_node(at.unwrap_or(centre)),
                    value,
                },
            })
            .collect();
        drop(probe_mesh);
        let pressure_points: Vec<usize> = loads
            .iter()
            .filter_map(|l| match *l {
                PointLoad::Pressure { node, .. } => Some(node),
                PointLoad::SkeletonPressure { .. } | PointLoad::Flux { .. } => None,
            })
            .collect();
        let mesh = Mesh::new(&cfg, &pressure_points);
        if mesh.p_index.iter().all(Option::is_some) {
            return Err(crate::kernel::ConfigError::rule(
                "lattice.boundary",
                "the lattice needs a drained or prescribed pressure somewhere (an edge with p = \"drained\" or a value, or a pressure source): with impervious edges only the pressure level is undetermined",
            )
            .into());
        }
        let n_trusses = mesh.trusses.len();
        crate::disorder::check_thresholds(&thresholds, n_trusses, "trusses")?;
        let area = cfg.area();
        let (gn22, alpha, gamma) = match cfg.analysis {
            Analysis::Quasistatic => (None, 0.0, dt),
            Analysis::Dynamic => {
                let g = Gn22::new(cfg.beta1, cfg.beta2, dt)
                    .map_err(|e| HandlerError::Integrator(ErrorSource::new(e)))?;
                (Some(g), g.mass_coefficient(), 1.0 / g.damping_coefficient())
            }
        };
        let q = assembly::coupling(&mesh, cfg.thickness);
        let h = assembly::flow(&mesh, cfg.conductivity, cfg.thickness);
        let m = assembly::mass(&mesh, &cfg);
        phase_end("mesh and element matrices Q, H, M");
        let stiffness = vec![cfg.modulus; n_trusses];
        let a0 = system_matrix(&mesh, &stiffness, area, &m, alpha, &q, &h, gamma);
        phase_end("assembly of A₀");
        let mut signs = vec![1i8; mesh.unknowns()];
        signs[mesh.n_u..].iter_mut().for_each(|s| *s = -1);
        let policy = match cfg.solver {
            LinearSolver::Incremental => RefactorPolicy::LowRank {
                max_rank: cfg.max_rank,
            },
            LinearSolver::Refactor => RefactorPolicy::Always,
        };
        let solver = LowRankSolver::new(a0, Some(signs), policy).map_err(factor_error)?;

        let mut probes = vec![("p_centre".to_string(), mesh.nearest_p_node(centre))];
        let (w, hgt) = (cfg.nx as f64 * cfg.cell_size, cfg.ny as f64 * cfg.cell_size);
        let clamp = |x: f64, hi: f64| x.clamp(0.0, hi);
        let points = [
            (
                "p_A",
                [clamp(centre[0] + 2.0 * cfg.cell_size, w), centre[1]],
            ),
            (
                "p_B",
                [centre[0], clamp(centre[1] + 2.0 * cfg.cell_size, hgt)],
            ),
            ("p_C", [clamp(centre[0] + 0.375 * w, w), centre[1]]),
            ("p_D", [centre[0], clamp(centre[1] + 0.375 * hgt, hgt)]),
        ];
        for (name, at) in points {
            probes.push((name.to_string(), mesh.nearest_p_node(at)));
        }
        for (k, at) in cfg.probes.iter().enumerate() {
            probes.push((format!("p_probe{k}"), mesh.nearest_p_node(*at)));
        }
        let n_raw_u = 2 * mesh.nodes();
        let n_p = mesh.p_nodes();
        let traction = mesh.traction_forces(&cfg.boundary, cfg.thickness);
        Ok(Self {
            traction,
            area,
            dt,
            damage: vec![0; n_trusses],
            thresholds,
            stiffness,
            q,
            h,
            m,
            solver,
            gn22,
            alpha,
            gamma,
            moving_edges: mesh.u_rate.iter().any(|&v| v != 0.0),
            loads,
            probes,
            grounded: vec![false; mesh.nodes()],
            u: vec![0.0; n_raw_u],
            p: vec![0.0; n_p],
            v: vec![0.0; n_raw_u + n_p],
            acc: vec![0.0; n_raw_u + n_p],
            trial_u: vec![0.0; n_raw_u],
            trial_p: vec![0.0; n_p],
            has_trial: false,
            scan: ScanTruss::of(&mesh.trusses)?,
            step_rhs: None,
            time: 0.0,
            load: 0.0,
            broke_since_check: false,
            watch: cfg.stop_at_breakdown.then(Watch::default),
            mesh,
            cfg,
        })
    }

    /// The linear solver (its factor and counters, for benchmarks).
    pub fn solver(&self) -> &LowRankSolver {
        &self.solver
    }

    /// The mesh.
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    /// Current (trial) nodal displacements, raw numbering 2·node + d (mm).
    pub fn displacements(&self) -> &[f64] {
        &self.trial_u
    }

    /// Current (trial) pressures at the pressure nodes (MPa).
    pub fn pressures(&self) -> &[f64] {
        &self.trial_p
    }

    /// Truss moduli (MPa).
    pub fn moduli(&self) -> &[f64] {
        &self.stiffness
    }

    /// Axial stress of truss e (MPa, tension positive) at the current equilibrium.
    pub fn truss_stress(&self, e: usize) -> f64 {
        self.stress_of(e, &self.trial_u)
    }

    /// The stress measure compared with the threshold.
    fn measure(&self, e: usize) -> f64 {
        self.cfg.criterion.measure(self.truss_stress(e))
    }

    /// (stress measure, threshold) of an intact truss; `None` when broken.
    fn truss_state(&self, e: usize) -> Option<(f64, f64)> {
        (self.stiffness[e] > 0.0).then(|| (self.measure(e), self.thresholds[e]))
    }

    /// The damage law of one rupture (PHYSICS.md §2): the truss's damage
    /// count rises by one, its modulus falls by the factor (1 − D) or to zero
    /// at `max_damages`, and a surviving truss takes the new threshold. Only
    /// the element state changes; the solver's update is the caller's.
    fn damage_truss(
        &mut self,
        element: ElementId,
        new_threshold: Option<f64>,
    ) -> Result<RuptureOutcome, HandlerError> {
        let e = element as usize;
        let err = |what: ElementFault| HandlerError::Element { element, what };
        if e >= self.stiffness.len() {
            return Err(err(ElementFault::NoSuch {
                element: "truss",
                model: "lattice",
                count: self.stiffness.len(),
            }));
        }
        if self.stiffness[e] <= 0.0 {
            return Err(err(ElementFault::Gone {
                element: "truss",
                state: "broken",
            }));
        }
        let damage = self.damage[e] + 1;
        let breaks = damage >= self.cfg.max_damages;
        let new_e = if breaks {
            0.0
        } else {
            (1.0 - self.cfg.damage) * self.stiffness[e]
        };
        match (breaks, new_threshold) {
            (false, Some(t)) if t.is_finite() && t >= 0.0 => self.thresholds[e] = t,
            (true, None) => {}
            (false, t) => {
                return Err(err(ElementFault::NewThreshold {
                    law: format!("damage {damage} needs a new finite threshold ≥ 0"),
                    given: t,
                }));
            }
            (true, Some(t)) => {
                return Err(err(ElementFault::NewThreshold {
                    law: format!("the truss breaks at damage {damage}"),
                    given: Some(t),
                }));
            }
        }
        self.stiffness[e] = new_e;
        self.damage[e] = damage;
        self.broke_since_check |= breaks;
        Ok(RuptureOutcome {
            damage_after: damage,
            stiffness_after: new_e,
        })
    }

    /// The vector b of truss e on the free displacement unknowns.
    fn truss_vector(&self, e: usize) -> Vec<(usize, f64)> {
        let t = &self.mesh.trusses[e];
        let raw = [
            (2 * t.a, -t.n[0]),
            (2 * t.a + 1, -t.n[1]),
            (2 * t.b, t.n[0]),
            (2 * t.b + 1, t.n[1]),
        ];
        raw.iter()
            .filter_map(|&(r, v)| self.mesh.u_index[r].map(|i| (i, v)))
            .collect()
    }

    /// Solve the step system from the start displacements `start` at drive
    /// level `load` and time `time` (the GN22 predictors come from the
    /// committed state).
    fn solve_step(
        &mut self,
        start: &[f64],
        load: f64,
        time: f64,
    ) -> Result<Vec<f64>, HandlerError> {
        let pp = self.prescribed_pressures(load);
        let r = self.rhs(start, load, time, &pp);
        self.solve_rhs(&r)
    }

    /// Solve the current system for the right-hand side `r`. In quasi-static
    /// runs a singular pivot on a displacement unknown means a mechanism the
    /// local checks missed (e.g. a cluster hinged at one node): the node of
    /// that unknown is grounded like a floating one and the solve repeated.
    fn solve_rhs(&mut self, r: &[f64]) -> Result<Vec<f64>, HandlerError> {
        let mut attempts = 0;
        let x = loop {
            match self.solver.solve(r) {
                Ok(x) => break x,
                Err(FactorError::Singular { pivot, .. })
                | Err(FactorError::WrongInertia { pivot, .. })
                    if self.gn22.is_none()
                        && pivot < self.mesh.n_u
                        && attempts < MAX_GROUNDING_RETRIES =>
                {
                    attempts += 1;
                    let node = self.mesh.u_raw[pivot] / 2;
                    if self.ground_node(node) {
                        tracing::debug!(node, "grounded a mechanism node found by the pivot check");
                    } else if self.ground_mechanisms()? == 0 {
                        return Err(factor_error(FactorError::Singular { pivot, value: 0.0 }));
                    }
                }
                // A wrong-sign or zero pivot elsewhere: K itself may hide a
                // mechanism whose zero pivot rounding moved to another unknown.
                Err(e @ (FactorError::Singular { .. } | FactorError::WrongInertia { .. }))
                    if self.gn22.is_none() && attempts < MAX_GROUNDING_RETRIES =>
                {
                    attempts += 1;
                    if self.ground_mechanisms()? == 0 {
                        return Err(factor_error(e));
                    }
                }
                Err(e) => return Err(factor_error(e)),
            }
        };
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Err(EquilibriumError::NonFinite {
                model: "lattice",
                what: "unknown",
                index: i,
                value: x[i],
                hint: " (singular system)",
            }
            .into());
        }
        Ok(x)
    }

    /// Raw displacements and pressures from a solution at drive level
    /// `load` and time `time` (prescribed displacements u = v·t).
    fn scatter(&self, x: &[f64], load: f64, time: f64) -> (Vec<f64>, Vec<f64>) {
        let pp = self.prescribed_pressures(load);
        let u = self
            .mesh
            .u_index
            .iter()
            .zip(&self.mesh.u_rate)
            .map(|(idx, v)| idx.map_or(v * time, |i| x[i]))
            .collect();
        let p = self
            .mesh
            .p_index
            .iter()
            .enumerate()
            .map(|(k, idx)| match idx {
                Some(i) => x[*i],
                None => pp[k].unwrap_or(0.0),
            })
            .collect();
        (u, p)
    }

    /// Axial stress of truss e for raw displacements `u`.
    fn stress_of(&self, e: usize, u: &[f64]) -> f64 {
        self.scan[e].axial_stress(self.stiffness[e], u)
    }

    /// Move the prescribed displacements u_p = v·t to the right-hand side:
    /// −(αM + K)_fp u_p in the momentum rows and + Qᵀ_{·p} u_p in the mass
    /// rows (the mass row carries −Qᵀ u in the symmetric form).
    fn add_prescribed_motion(&self, r: &mut [f64], time: f64) {
        let up = |raw: usize| {
            if self.mesh.u_index[raw].is_none() {
                self.mesh.u_rate[raw] * time
            } else {
                0.0
            }
        };
        for (e, t) in self.mesh.trusses.iter().enumerate() {
            let k = self.stiffness[e] * self.area / t.length;
            let raw = [
                (2 * t.a, -t.n[0]),
                (2 * t.a + 1, -t.n[1]),
                (2 * t.b, t.n[0]),
                (2 * t.b + 1, t.n[1]),
            ];
            // b·u_p over the prescribed DOFs of this truss.
            let bu: f64 = raw.iter().map(|&(ri, vi)| vi * up(ri)).sum();
            if bu == 0.0 {
                continue;
            }
            for &(ri, vi) in &raw {
                if let Some(fi) = self.mesh.u_index[ri] {
                    r[fi] -= k * vi * bu;
                }
            }
        }
        for &(i, j, m) in &self.m {
            if let (Some(fi), u) = (self.mesh.u_index[i], up(j)) {
                r[fi] -= self.alpha * m * u;
            }
        }
        for &(i, k, qv) in &self.q {
            if let Some(fk) = self.mesh.p_index[k] {
                r[fk] += qv * up(i);
            }
        }
    }

    /// Current value of each prescribed pressure node (`None` when free).
    fn prescribed_pressures(&self, load: f64) -> Vec<Option<f64>> {
        let mut pp: Vec<Option<f64>> = self.mesh.p_edge_value.clone();
        for l in &self.loads {
            if let PointLoad::Pressure { node, value } = *l {
                pp[node] = Some(load * value);
            }
        }
        for (k, idx) in self.mesh.p_index.iter().enumerate() {
            if idx.is_some() {
                pp[k] = None;
            }
        }
        pp
    }

    /// Right-hand side of the step system (module docs) from the start
    /// displacements `start` (quasi-static) at drive level `load`.
    fn rhs(&self, start: &[f64], load: f64, time: f64, pp: &[Option<f64>]) -> Vec<f64> {
        let n_raw_u = self.u.len();
        let (w, z): (Vec<f64>, Vec<f64>) = match &self.gn22 {
            None => (
                start.iter().map(|x| -x / self.dt).collect(),
                vec![0.0; n_raw_u],
            ),
            Some(g) => {
                let a: Vec<f64> = self.u.iter().chain(&self.p).copied().collect();
                let mut vh = vec![0.0; a.len()];
                let mut ah = vec![0.0; a.len()];
                g.predict(&a, &self.v, &self.acc, &mut vh, &mut ah);
                vh.truncate(n_raw_u);
                ah.truncate(n_raw_u);
                (vh, ah)
            }
        };
        let mut r = vec![0.0; self.mesh.unknowns()];
        let g = self.gamma;
        // Momentum rows: f_u − M z + Q_fp p_p.
        for (raw, f) in self.traction.iter().enumerate() {
            if let Some(fi) = self.mesh.u_index[raw] {
                r[fi] += load * f;
            }
        }
        for &(i, j, m) in &self.m {
            if let Some(fi) = self.mesh.u_index[i] {
                r[fi] -= m * z[j];
            }
        }
        for &(i, k, qv) in &self.q {
            if let (Some(fi), Some(pk)) = (self.mesh.u_index[i], pp[k]) {
                r[fi] += qv * pk;
            }
            // Mass rows: γ (Qᵀ w)_k.
            if let Some(fk) = self.mesh.p_index[k] {
                r[fk] += g * qv * w[i];
            }
        }
        if self.moving_edges {
            self.add_prescribed_motion(&mut r, time);
        }
        for &(k, l, hv) in &self.h {
            if let (Some(fk), Some(pl)) = (self.mesh.p_index[k], pp[l]) {
                r[fk] += g * hv * pl;
            }
        }
        for l in &self.loads {
            match *l {
                PointLoad::Flux { node, value } => {
                    if let Some(fk) = self.mesh.p_index[node] {
                        r[fk] -= g * load * value;
                    }
                }
                // f_u = Q e_node p₀: the force of a pressure p₀ at the node
                // on the skeleton, the pore pressure left free.
                PointLoad::SkeletonPressure { node, value } => {
                    for &(i, k, qv) in &self.q {
                        if k == node
                            && let Some(fi) = self.mesh.u_index[i]
                        {
                            r[fi] += qv * load * value;
                        }
                    }
                }
                PointLoad::Pressure { .. } => {}
            }
        }
        r
    }

    /// Ground the nodes that broken trusses have left without stiffness
    /// (quasi-static): every node of a cluster cut off from all supports
    /// (union–find on the intact trusses), and every node whose intact
    /// trusses are all parallel (or absent), which could move freely across
    /// them (a local mechanism: the nodal stiffness Σ k n nᵀ is singular).
    fn ground_floating_nodes(&mut self) {
        let n = self.mesh.nodes();
        let mut parent: Vec<usize> = (0..n).collect();
        fn find(p: &mut [usize], mut x: usize) -> usize {
            while p[x] != x {
                p[x] = p[p[x]];
                x = p[x];
            }
            x
        }
        // Nodal stiffness tensors [kxx, kxy, kyy] of the intact trusses.
        let mut nodal = vec![[0.0f64; 3]; n];
        for (e, t) in self.mesh.trusses.iter().enumerate() {
            if self.stiffness[e] > 0.0 {
                let (ra, rb) = (find(&mut parent, t.a), find(&mut parent, t.b));
                if ra != rb {
                    parent[ra.max(rb)] = ra.min(rb);
                }
                let k = self.stiffness[e] / t.length;
                let outer = [
                    k * t.n[0] * t.n[0],
                    k * t.n[0] * t.n[1],
                    k * t.n[1] * t.n[1],
                ];
                for node in [t.a, t.b] {
                    for (s, o) in nodal[node].iter_mut().zip(outer) {
                        *s += o;
                    }
                }
            }
        }
        let u_index = self.mesh.u_index.clone();
        let fixed = |node: usize| u_index[2 * node].is_none() || u_index[2 * node + 1].is_none();
        let mut supported = vec![false; n];
        for node in 0..n {
            if fixed(node) || self.grounded[node] {
                let r = find(&mut parent, node);
                supported[r] = true;
            }
        }
        for (node, &[kxx, kxy, kyy]) in nodal.iter().enumerate() {
            if self.grounded[node] || fixed(node) {
                continue;
            }
            let trace = kxx + kyy;
            let mechanism = kxx * kyy - kxy * kxy <= MECHANISM_TOLERANCE * trace * trace;
            let r = find(&mut parent, node);
            if supported[r] && !mechanism {
                continue;
            }
            self.ground_node(node);
            tracing::debug!(node, mechanism, "grounded a floating node");
        }
    }

    /// Find the mechanisms of the displacement block alone and ground them
    /// (quasi-static); returns the number of nodes grounded.
    ///
    /// K̃ = K + grounding springs is positive semidefinite, so its LDLᵀ needs
    /// no pivoting and is stable: a zero (or, by rounding, slightly negative)
    /// pivot on unknown i means a zero-energy mode with a component at i, and
    /// grounding i's node removes it.  Used when the coupled system's pivot
    /// check names a node that is already grounded, or a pressure unknown:
    /// in the indefinite coupled factorization a mechanism's zero pivot can
    /// surface, amplified, at another unknown.  Each round grounds one new
    /// node, so the search ends.
    fn ground_mechanisms(&mut self) -> Result<usize, HandlerError> {
        let n_u = self.mesh.n_u;
        let k_g = self.grounding_stiffness();
        let mut grounded = 0;
        loop {
            let mut b = TripletBuilder::new(n_u);
            add_truss_stiffness(
                &mut |i, j, v| b.add(i, j, v),
                &self.mesh,
                &self.stiffness,
                self.area,
            );
            for (node, _) in self.grounded.iter().enumerate().filter(|(_, g)| **g) {
                for d in 0..2 {
                    if let Some(i) = self.mesh.u_index[2 * node + d] {
                        b.add(i, i, k_g);
                    }
                }
            }
            let k = b.try_build().map_err(factor_error)?;
            match LdltFactor::new(&k, Some(vec![1; n_u])) {
                Ok(_) => return Ok(grounded),
                Err(
                    FactorError::Singular { pivot, .. } | FactorError::WrongInertia { pivot, .. },
                ) => {
                    let node = self.mesh.u_raw[pivot] / 2;
                    if !self.ground_node(node) {
                        // Already grounded: K̃ is not semidefinite-singular there; give up.
                        return Ok(grounded);
                    }
                    grounded += 1;
                    tracing::debug!(node, "grounded a mechanism node of the stiffness matrix");
                }
                Err(e) => return Err(factor_error(e)),
            }
        }
    }

    /// Stiffness of one grounding spring: `floating_stiffness`·E₀A/(h/2).
    fn grounding_stiffness(&self) -> f64 {
        self.cfg.floating_stiffness * self.cfg.modulus * self.area / (0.5 * self.mesh.h)
    }

    /// Tie a node to its rest position with grounding springs on its free
    /// DOFs; false when it is already grounded.
    fn ground_node(&mut self, node: usize) -> bool {
        if self.grounded[node] {
            return false;
        }
        self.grounded[node] = true;
        let k_g = self.grounding_stiffness();
        let base = self.mesh.trusses.len() as u64;
        for d in 0..2 {
            if let Some(i) = self.mesh.u_index[2 * node + d] {
                self.solver
                    .add_rank_one(base + (2 * node + d) as u64, &[(i, 1.0)], k_g);
            }
        }
        true
    }

    /// Number of nodes held by grounding springs.
    pub fn grounded_nodes(&self) -> usize {
        self.grounded.iter().filter(|&&g| g).count()
    }
}

/// A truss as the stress evaluations read it (the exceedance scan reads every
/// truss once per cascade iteration): 32 bytes (raw x-DOF of each node as
/// `u32`, n, l) instead of [`Truss`]'s 48, the scan being bound by memory
/// traffic.
#[derive(Debug, Clone, Copy)]
struct ScanTruss {
    /// Raw x-DOF 2a of the first node, 2b of the second (y is the next one).
    dof: [u32; 2],
    n: [f64; 2],
    length: f64,
}

impl ScanTruss {
    /// The compact copies of `trusses`; an error when a raw DOF does not fit
    /// in `u32` (a lattice far beyond `lattice.nx, ny ≤ 2048`).
    fn of(trusses: &[Truss]) -> Result<Vec<Self>, HandlerError> {
        let dof = |node: usize| {
            u32::try_from(2 * node + 1)
                .map(|_| (2 * node) as u32)
                .map_err(|_| {
                    HandlerError::Config(crate::kernel::ConfigError::rule(
                        "lattice.nx",
                        format!(
                            "the lattice has more than 2^32 displacement unknowns (node {node})"
                        ),
                    ))
                })
        };
        trusses
            .iter()
            .map(|t| {
                Ok(Self {
                    dof: [dof(t.a)?, dof(t.b)?],
                    n: t.n,
                    length: t.length,
                })
            })
            .collect()
    }

    /// Axial stress σ = E n·(u_b − u_a) / l with modulus E = `modulus` for raw
    /// displacements `u` (2 per node).
    #[inline(always)]
    fn axial_stress(&self, modulus: f64, u: &[f64]) -> f64 {
        let (a, b) = (self.dof[0] as usize, self.dof[1] as usize);
        let du = [u[b] - u[a], u[b + 1] - u[a + 1]];
        modulus * (self.n[0] * du[0] + self.n[1] * du[1]) / self.length
    }
}

/// Add K = Σ_e (E_e A / l_e) b_e b_eᵀ (the trusses' axial stiffness) on the free displacement unknowns.
fn add_truss_stiffness(
    add: &mut dyn FnMut(usize, usize, f64),
    mesh: &Mesh,
    stiffness: &[f64],
    area: f64,
) {
    for (e, t) in mesh.trusses.iter().enumerate() {
        let k = stiffness[e] * area / t.length;
        let raw = [
            (2 * t.a, -t.n[0]),
            (2 * t.a + 1, -t.n[1]),
            (2 * t.b, t.n[0]),
            (2 * t.b + 1, t.n[1]),
        ];
        for &(ri, vi) in &raw {
            for &(rj, vj) in &raw {
                if let (Some(i), Some(j)) = (mesh.u_index[ri], mesh.u_index[rj]) {
                    add(i, j, k * vi * vj);
                }
            }
        }
    }
}

/// Assemble [[αM + K, −Q], [−Qᵀ, −γH]] on the free unknowns (the element
/// triplets are given three times, never stored: [`SymMatrix::from_repeatable_triplets`]).
#[allow(clippy::too_many_arguments)]
fn system_matrix(
    mesh: &Mesh,
    stiffness: &[f64],
    area: f64,
    m: &Entries,
    alpha: f64,
    q: &Entries,
    h: &Entries,
    gamma: f64,
) -> SymMatrix {
    SymMatrix::from_repeatable_triplets(mesh.unknowns(), |add| {
        add_truss_stiffness(add, mesh, stiffness, area);
        for &(ri, rj, v) in m {
            if let (Some(i), Some(j)) = (mesh.u_index[ri], mesh.u_index[rj]) {
                add(i, j, alpha * v);
            }
        }
        for &(ri, k, v) in q {
            if let (Some(i), Some(j)) = (mesh.u_index[ri], mesh.p_index[k]) {
                add(i, j, -v);
                add(j, i, -v);
            }
        }
        for &(k, l, v) in h {
            if let (Some(i), Some(j)) = (mesh.p_index[k], mesh.p_index[l]) {
                add(i, j, -gamma * v);
            }
        }
    })
}

impl Handler for Lattice {
    fn model(&self) -> &'static str {
        "lattice"
    }

    fn element_count(&self) -> usize {
        self.mesh.trusses.len()
    }

    fn apply_drive(&mut self, time: f64, load: f64) -> Result<(), HandlerError> {
        self.watch_tick_end();
        if let Some(w) = &mut self.watch {
            w.drives += 1;
        }
        if !load.is_finite() {
            return Err(DriveError::NonFiniteLoad(load).into());
        }
        let step = time - self.time;
        if (step - self.dt).abs() > TIME_TOLERANCE * self.dt.max(step.abs()) {
            return Err(DriveError::TimeStep {
                model: "lattice",
                built: self.dt,
                advanced: step,
            }
            .into());
        }
        if self.has_trial {
            // Commit the equilibrium the previous cascade ended in (contract 4).
            if let Some(g) = &self.gn22 {
                let a_new: Vec<f64> = self.trial_u.iter().chain(&self.trial_p).copied().collect();
                let a_old: Vec<f64> = self.u.iter().chain(&self.p).copied().collect();
                let mut vh = vec![0.0; a_new.len()];
                let mut ah = vec![0.0; a_new.len()];
                g.predict(&a_old, &self.v, &self.acc, &mut vh, &mut ah);
                g.correct(&a_new, &vh, &ah, &mut self.v, &mut self.acc);
            }
            self.u.clone_from(&self.trial_u);
            self.p.clone_from(&self.trial_p);
        }
        self.time = time;
        self.load = load;
        self.step_rhs = None;
        Ok(())
    }

    fn load_to_next_threshold(&mut self) -> Result<Option<Trigger>, HandlerError> {
        if self.gn22.is_some() {
            return Err(DriveError::Unsupported {
                model: "lattice",
                why: "the quasi-static extremal drive needs lattice.analysis = \"quasistatic\"",
            }
            .into());
        }
        if !self.cfg.damage_enabled {
            return Ok(None);
        }
        // The next step starts from the equilibrium the last cascade ended in.
        let start = if self.has_trial {
            self.trial_u.clone()
        } else {
            self.u.clone()
        };
        // Backward Euler is linear: x(λ) = x₀ + λ x₁, so each truss stress is
        // σₑ(λ) = s₀ + λ s₁ and the load that brings it to its threshold is a root.
        let next = self.time + self.dt;
        let x0 = self.solve_step(&start, 0.0, next)?;
        let x_one = self.solve_step(&start, 1.0, next)?;
        let (u0, _) = self.scatter(&x0, 0.0, next);
        let (u_one, _) = self.scatter(&x_one, 1.0, next);
        // The drive never unloads: look for the first λ ≥ the current load.
        let floor = self.load;
        let mut best: Option<Trigger> = None;
        for e in 0..self.mesh.trusses.len() {
            if self.stiffness[e] <= 0.0 {
                continue;
            }
            let s0 = self.stress_of(e, &u0);
            let s1 = self.stress_of(e, &u_one) - s0;
            let th = self.thresholds[e];
            let exceeds = |l: f64| {
                let s = s0 + l * s1;
                match self.cfg.criterion {
                    Criterion::Tension => s >= th,
                    Criterion::Absolute => s.abs() >= th,
                }
            };
            let first = if exceeds(floor) {
                Some(floor)
            } else {
                // Roots of σ(λ) = ±th above the floor, where the measure rises through th.
                let targets: &[f64] = match self.cfg.criterion {
                    Criterion::Tension => &[th],
                    Criterion::Absolute => &[th, -th],
                };
                targets
                    .iter()
                    .map(|t| (t - s0) / s1)
                    .filter(|l| l.is_finite() && *l > floor)
                    .min_by(f64::total_cmp)
            };
            if let Some(l) = first
                && best.is_none_or(|b| l < b.load)
            {
                best = Some(Trigger {
                    load: l,
                    element: e as ElementId,
                });
            }
        }
        Ok(best)
    }

    fn equilibrate(&mut self) -> Result<(), HandlerError> {
        if self.broke_since_check && self.gn22.is_none() {
            self.ground_floating_nodes();
            self.broke_since_check = false;
        }
        let r = match self.step_rhs.take() {
            Some(r) => r,
            None => {
                let pp = self.prescribed_pressures(self.load);
                self.rhs(&self.u, self.load, self.time, &pp)
            }
        };
        let x = self.solve_rhs(&r)?;
        self.step_rhs = Some(r);
        let (u, p) = self.scatter(&x, self.load, self.time);
        self.trial_u = u;
        self.trial_p = p;
        self.has_trial = true;
        Ok(())
    }

    fn exceedances(&self, out: &mut Vec<Exceedance>) {
        if self.cfg.damage_enabled {
            // The scan of `truss_state` over all trusses, written as one pass
            // over the truss, stiffness and threshold arrays (no per-truss
            // indexing of them): it runs once per cascade iteration.
            let trusses = self.scan.iter().zip(&self.stiffness);
            for (e, ((t, &k), &threshold)) in trusses.zip(&self.thresholds).enumerate() {
                if k > 0.0 {
                    let stress = self.cfg.criterion.measure(t.axial_stress(k, &self.trial_u));
                    if stress > threshold {
                        out.push(Exceedance {
                            element: e as ElementId,
                            stress,
                            threshold,
                        });
                    }
                }
            }
        }
    }

    fn exceedance_of(&self, element: ElementId) -> Option<Exceedance> {
        exceedance_from(element, self.stiffness.len(), |e| self.truss_state(e))
    }

    fn redraw_threshold(&self, element: ElementId, rng: &mut Pcg64) -> Option<f64> {
        let e = element as usize;
        (self
            .damage
            .get(e)
            .is_some_and(|&d| d + 1 < self.cfg.max_damages))
        .then(|| self.cfg.threshold.sample(rng))
    }

    fn rupture(
        &mut self,
        element: ElementId,
        new_threshold: Option<f64>,
    ) -> Result<RuptureOutcome, HandlerError> {
        let e = element as usize;
        let before = self.stiffness.get(e).copied();
        let outcome = self.damage_truss(element, new_threshold)?;
        let before = before.unwrap_or_default();
        let t = &self.mesh.trusses[e];
        let delta = (outcome.stiffness_after - before) * self.area / t.length;
        let b = self.truss_vector(e);
        if !b.is_empty() {
            self.solver.add_rank_one(e as u64, &b, delta);
        }
        if self.moving_edges {
            self.step_rhs = None; // −K_fp u_p changed with the stiffness
        }
        Ok(outcome)
    }

    fn book_rupture(
        &mut self,
        element: ElementId,
        new_threshold: Option<f64>,
    ) -> Option<Result<RuptureOutcome, HandlerError>> {
        Some(self.damage_truss(element, new_threshold))
    }

    fn element_digest(&self) -> Option<u64> {
        let mut d = Fnv64::new();
        for (e, (&k, &t)) in self.stiffness.iter().zip(&self.thresholds).enumerate() {
            d.f64(k).f64(t).u64(u64::from(self.damage[e]));
        }
        Some(d.finish())
    }

    fn is_collapsed(&self) -> bool {
        self.stiffness.iter().all(|&e| e == 0.0)
    }

    fn broke_down(&mut self) -> bool {
        self.watch_tick_end();
        self.watch.as_ref().is_some_and(|w| w.rule.broke_down())
    }

    fn observable_names(&self) -> Vec<String> {
        let mut names: Vec<String> = self.probes.iter().map(|(n, _)| n.clone()).collect();
        names.extend(self.probes.iter().map(|(n, _)| format!("u_{}", &n[2..])));
        names.push("broken_fraction".into());
        names
    }

    fn observables(&self) -> Vec<f64> {
        let mut v: Vec<f64> = self.probes.iter().map(|&(_, k)| self.trial_p[k]).collect();
        v.extend(self.probes.iter().map(|&(_, k)| {
            let node = self.mesh.p_node_to_node(k);
            self.trial_u[2 * node].hypot(self.trial_u[2 * node + 1])
        }));
        let broken = self.stiffness.iter().filter(|&&e| e == 0.0).count();
        v.push(broken as f64 / self.stiffness.len() as f64);
        v
    }

    fn state_digest(&self) -> u64 {
        let mut d = Fnv64::new();
        for (e, (&k, &t)) in self.stiffness.iter().zip(&self.thresholds).enumerate() {
            d.f64(k).f64(t).u64(u64::from(self.damage[e]));
        }
        for &x in self.trial_u.iter().chain(&self.trial_p) {
            d.f64(x);
        }
        d.f64(self.time).f64(self.load);
        d.finish()
    }

    fn save_state(&self) -> Result<HandlerState, StateError> {
        let state = LatticeState {
            stiffness: self.stiffness.clone(),
            damage: self.damage.clone(),
            thresholds: self.thresholds.clone(),
            grounded: self.grounded.clone(),
            u: self.u.clone(),
            p: self.p.clone(),
            v: self.v.clone(),
            acc: self.acc.clone(),
            trial_u: self.trial_u.clone(),
            trial_p: self.trial_p.clone(),
            has_trial: self.has_trial,
            step_rhs: self.step_rhs.clone(),
            time: self.time,
            load: self.load,
            broke_since_check: self.broke_since_check,
            solver: self.solver.checkpoint(),
        };
        match &self.watch {
            None => HandlerState::encode(self.model(), STATE_VERSION, &state),
            Some(w) => HandlerState::encode(
                self.model(),
                WATCHED_STATE_VERSION,
                &WatchedLatticeState {
                    state,
                    watch: w.checkpoint(),
                },
            ),
        }
    }

    fn restore_state(&mut self, state: &HandlerState) -> Result<(), StateError> {
        let (s, watch) = match self.watch {
            None => (state.decode(self.model(), STATE_VERSION)?, None),
            Some(_) => {
                let w: WatchedLatticeState = state.decode(self.model(), WATCHED_STATE_VERSION)?;
                (w.state, Some(w.watch))
            }
        };
        let s: LatticeState = s;
        let fits = |what: &str, got: usize, want: usize| {
            if got == want {
                Ok(())
            } else {
                Err(StateError::mismatch(
                    "lattice",
                    format!("{got} {what} in the checkpoint, {want} in the model"),
                ))
            }
        };
        let n_t = self.stiffness.len();
        fits("stiffnesses", s.stiffness.len(), n_t)?;
        fits("damage counts", s.damage.len(), n_t)?;
        fits("thresholds", s.thresholds.len(), n_t)?;
        fits("grounding flags", s.grounded.len(), self.grounded.len())?;
        for (what, got, want) in [
            ("displacements", s.u.len(), self.u.len()),
            ("pressures", s.p.len(), self.p.len()),
            ("velocities", s.v.len(), self.v.len()),
            ("accelerations", s.acc.len(), self.acc.len()),
            ("trial displacements", s.trial_u.len(), self.trial_u.len()),
            ("trial pressures", s.trial_p.len(), self.trial_p.len()),
        ] {
            fits(what, got, want)?;
        }
        self.solver
            .restore(&s.solver)
            .map_err(|e| StateError::mismatch("lattice", format!("the linear solver: {e}")))?;
        self.stiffness = s.stiffness;
        self.damage = s.damage;
        self.thresholds = s.thresholds;
        self.grounded = s.grounded;
        self.u = s.u;
        self.p = s.p;
        self.v = s.v;
        self.acc = s.acc;
        self.trial_u = s.trial_u;
        self.trial_p = s.trial_p;
        self.has_trial = s.has_trial;
        self.step_rhs = s.step_rhs;
        self.time = s.time;
        self.load = s.load;
        self.broke_since_check = s.broke_since_check;
        if let (Some(w), Some(saved)) = (&mut self.watch, watch) {
            w.restore(saved);
        }
        Ok(())
    }
}

impl crate::solvers::Model for Lattice {
    fn solve_profile(&self) -> Option<crate::numerics::sparse::SolveProfile> {
        Some(self.solver().profile())
    }

    fn solver_memory(&self) -> Option<crate::numerics::sparse::MemoryParts> {
        Some(self.solver().memory())
    }
}

/// The breakdown watch of `stop_at_breakdown` and its tick counts: the end
/// state of each tick is observed exactly once, before the next drive is
/// applied or when the kernel asks [`Handler::broke_down`], whichever comes
/// first, so live runs, replays and continued checkpoints see the same ticks.
#[derive(Debug, Clone, Default)]
struct Watch {
    rule: BreakdownWatch,
    /// Drives applied (ticks begun).
    drives: u64,
    /// Tick ends observed.
    observed: u64,
}

/// The watch in a checkpoint: the rule's state, and whether the end of the
/// checkpoint's tick is still to be observed.
#[derive(serde::Serialize, serde::Deserialize)]
struct WatchState {
    rule: BreakdownWatch,
    pending: bool,
}

impl Watch {
    /// The checkpoint form.
    fn checkpoint(&self) -> WatchState {
        WatchState {
            rule: self.rule.clone(),
            pending: self.drives > self.observed,
        }
    }

    /// Continue from a checkpoint's watch (the model's counts restart there).
    fn restore(&mut self, saved: WatchState) {
        self.rule = saved.rule;
        self.drives = u64::from(saved.pending);
        self.observed = 0;
    }
}

impl Lattice {
    /// Feed the window rule's watch with the end state of the last tick if
    /// it has not seen it: the centre pressure and the broken fraction, the
    /// values of probes.csv's `p_centre` and `broken_fraction`.
    fn watch_tick_end(&mut self) {
        let Some(w) = &self.watch else { return };
        if w.observed >= w.drives {
            return;
        }
        let centre = self.probes[0].1;
        let pressure = self.trial_p[centre];
        let broken = self.stiffness.iter().filter(|&&e| e == 0.0).count();
        let fraction = broken as f64 / self.stiffness.len() as f64;
        if let Some(w) = &mut self.watch {
            w.rule.observe(pressure, fraction);
            w.observed = w.drives;
        }
    }

    /// The pore pressure at a point of the domain: the bilinear Q4 field of
    /// the flow element (the H layer of the three-layer element, PHYSICS.md
    /// §3) of the cell that holds the point, from its four corner pressures.
    fn pressure_at(&self, at: [f64; 2]) -> f64 {
        let h = self.mesh.h;
        let cell = |x: f64, n: usize| ((x / h).floor().max(0.0) as usize).min(n - 1);
        let (ci, cj) = (cell(at[0], self.mesh.nx), cell(at[1], self.mesh.ny));
        let xi = (at[0] / h - ci as f64).clamp(0.0, 1.0);
        let eta = (at[1] / h - cj as f64).clamp(0.0, 1.0);
        let [a, b, c, d] = self.mesh.cell_p_nodes(ci, cj).map(|k| self.trial_p[k]);
        // Corners counter-clockwise from the lower left: N = (1−ξ)(1−η), ξ(1−η), ξη, (1−ξ)η.
        (1.0 - xi) * (1.0 - eta) * a + xi * (1.0 - eta) * b + xi * eta * c + (1.0 - xi) * eta * d
    }

    /// The map of the pore pressure: p at each truss midpoint (the Q4 field),
    /// intact trusses only, on the range of p over them.
    fn pressure_map(&self) -> crate::output::StationMap {
        let values: Vec<f64> = self
            .mesh
            .trusses
            .iter()
            .map(|t| {
                let (a, b) = (self.mesh.position(t.a), self.mesh.position(t.b));
                self.pressure_at([0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])])
            })
            .collect();
        let mask: Vec<bool> = self.stiffness.iter().map(|&x| x > 0.0).collect();
        let (lo, hi) = values
            .iter()
            .zip(&mask)
            .filter(|&(_, &m)| m)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (&v, _)| {
                (lo.min(v), hi.max(v))
            });
        let (lo, hi) = if lo <= hi { (lo, hi) } else { (0.0, 0.0) };
        crate::output::StationMap {
            stem: "p".into(),
            values,
            mask,
            lo,
            hi,
            title: format!(
                "pore pressure p at t = {} s (broken trusses removed)",
                self.time
            ),
            label: "p (MPa)".into(),
        }
    }
}

impl crate::output::ModelOutput for Lattice {
    /// The truss modulus E on the fixed scale [0, E₀], |σ| and the pore
    /// pressure p (paper Fig. 13), on the intact trusses (broken ones left
    /// out, so the crack shows as a gap).
    fn station_maps(
        &self,
        snapshot: &crate::output::fields::FieldSnapshot,
    ) -> Vec<crate::output::StationMap> {
        let modulus = self.stiffness.clone();
        let stress: Vec<f64> = (0..self.stiffness.len())
            .map(|e| self.truss_stress(e).abs())
            .collect();
        let mask: Vec<bool> = modulus.iter().map(|&x| x > 0.0).collect();
        let smax = stress.iter().cloned().fold(0.0, f64::max);
        let t = snapshot.time;
        vec![
            crate::output::StationMap {
                stem: "E".into(),
                values: modulus,
                mask: mask.clone(),
                lo: 0.0,
                hi: self.cfg.modulus,
                title: format!("truss modulus E at t = {t} s (broken trusses removed)"),
                label: "E (MPa)".into(),
            },
            crate::output::StationMap {
                stem: "stress".into(),
                values: stress,
                mask,
                lo: 0.0,
                hi: smax,
                title: format!("|σ| at t = {t} s (broken trusses removed)"),
                label: "|σ| (MPa)".into(),
            },
            self.pressure_map(),
        ]
    }

    /// The centre pressure `p_centre` (observable 0), watched for the
    /// `drop_maps` largest drops.
    fn drop_watch(&self) -> Option<crate::output::DropWatch> {
        (self.cfg.drop_maps > 0).then_some(crate::output::DropWatch {
            observable: 0,
            count: self.cfg.drop_maps,
        })
    }

    /// The pore-pressure map.
    fn drop_map(&self) -> Option<crate::output::StationMap> {
        Some(self.pressure_map())
    }

    fn series_name(&self) -> Option<&'static str> {
        Some("probes")
    }

    /// Nodal p at every node of the truss grid (the Q4 field evaluated at the
    /// corner, midside and centre nodes, so no node carries NaN), nodal u,
    /// and per truss E, |σ| and the damage count.
    fn field_snapshot(&self) -> Option<crate::output::fields::FieldSnapshot> {
        let n = self.mesh.nodes();
        let points: Vec<[f64; 2]> = (0..n).map(|k| self.mesh.position(k)).collect();
        let lines = self.mesh.trusses.iter().map(|t| [t.a, t.b]).collect();
        let p = points.iter().map(|&x| self.pressure_at(x)).collect();
        let u = (0..n)
            .map(|k| [self.trial_u[2 * k], self.trial_u[2 * k + 1]])
            .collect();
        let stress = (0..self.mesh.trusses.len())
            .map(|e| self.truss_stress(e).abs())
            .collect();
        Some(crate::output::fields::FieldSnapshot {
            time: self.time,
            points,
            lines,
            quads: Vec::new(),
            biquads: Vec::new(),
            quadratic_triangles: Vec::new(),
            quadratic_edges: Vec::new(),
            point_scalars: vec![("p_MPa".into(), p)],
            point_vectors: vec![("u_mm".into(), u)],
            cell_scalars: vec![
                ("E_MPa".into(), self.stiffness.clone()),
                ("abs_stress_MPa".into(), stress),
                (
                    "damage".into(),
                    self.damage.iter().map(|&d| f64::from(d)).collect(),
                ),
            ],
        })
    }

    /// The Q4 flow cells as quads on the cell corners, with the nodal p and
    /// u there (point data) and the cell-mean p (cell data).
    fn flow_snapshot(&self) -> Option<crate::output::fields::FieldSnapshot> {
        let (nx, ny) = (self.mesh.nx, self.mesh.ny);
        let points = (0..self.mesh.p_nodes())
            .map(|k| self.mesh.position(self.mesh.p_node_to_node(k)))
            .collect();
        let quads: Vec<[usize; 4]> = (0..ny)
            .flat_map(|cj| (0..nx).map(move |ci| (ci, cj)))
            .map(|(ci, cj)| self.mesh.cell_p_nodes(ci, cj))
            .collect();
        let cell_mean = quads
            .iter()
            .map(|q| 0.25 * q.iter().map(|&k| self.trial_p[k]).sum::<f64>())
            .collect();
        let u = (0..self.mesh.p_nodes())
            .map(|k| {
                let node = self.mesh.p_node_to_node(k);
                [self.trial_u[2 * node], self.trial_u[2 * node + 1]]
            })
            .collect();
        Some(crate::output::fields::FieldSnapshot {
            time: self.time,
            points,
            lines: Vec::new(),
            quads,
            biquads: Vec::new(),
            quadratic_triangles: Vec::new(),
            quadratic_edges: Vec::new(),
            point_scalars: vec![("p_MPa".into(), self.trial_p.clone())],
            point_vectors: vec![("u_mm".into(), u)],
            cell_scalars: vec![("p_cell_MPa".into(), cell_mean)],
        })
    }

    /// The midpoint of each truss (mm).
    fn element_positions(&self) -> Option<Vec<[f64; 2]>> {
        let midpoint = |t: &Truss| {
            let (a, b) = (self.mesh.position(t.a), self.mesh.position(t.b));
            [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])]
        };
        Some(self.mesh.trusses.iter().map(midpoint).collect())
    }
}

/// Lattice bytes per unknown and per log₂ of the unknown count (see [`crate::resources`]).
pub const LATTICE_BYTES: f64 = 400.0;
/// Memory factor for the lattice's no-damage reference twin (see [`crate::resources`]).
pub const TWIN_FACTOR: f64 = 1.45;

impl crate::solvers::Solver for LatticeConfig {
    fn name(&self) -> &'static str {
        "lattice"
    }

    fn check(&self, drive: &crate::kernel::DriveMode) -> Result<(), crate::kernel::ConfigError> {
        self.validate()?;
        match drive {
            crate::kernel::DriveMode::QuasistaticExtremal { .. }
                if self.analysis == Analysis::Dynamic =>
            {
                Err(crate::kernel::ConfigError::rule(
                    "drive.mode",
                    "drive.mode = \"quasistatic-extremal\" needs lattice.analysis = \"quasistatic\" (a dynamic step is not affine in the load alone)",
                ))
            }
            _ => Ok(()),
        }
    }

    fn draw_disorder(&self, rng: &mut Pcg64) -> Vec<f64> {
        let n = Lattice::truss_count(self.nx, self.ny);
        (0..n).map(|_| self.threshold.sample(rng)).collect()
    }

    fn build(
        &self,
        disorder: Vec<f64>,
        drive: &crate::kernel::DriveMode,
    ) -> Result<Box<dyn crate::solvers::Model>, HandlerError> {
        Ok(Box::new(Lattice::new(
            self,
            disorder,
            crate::solvers::tick_dt(drive),
        )?))
    }

    fn stations(&self) -> Vec<f64> {
        self.stations.clone()
    }

    /// The lattice saves its fields and its solver's updates since the last
    /// refactorization.
    fn has_checkpoints(&self) -> bool {
        true
    }

    /// Every 250 dynamic or 1000 quasi-static ticks: at L = 64 a resume
    /// then re-simulates at most about a minute (0.25 s per dynamic tick,
    /// ≤ 50 ms per quasi-static one); a checkpoint is about 7 MB at L = 64
    /// (0.4 MB at L = 16) and written in about 0.05 s, so the built-ins of
    /// up to 120 dynamic ticks (the default run's log is 1.5 MB) have none.
    fn default_checkpoint_every(&self) -> u64 {
        match self.analysis {
            Analysis::Dynamic => 250,
            Analysis::Quasistatic => 1000,
        }
    }

    /// The same lattice without damage (the paper's "fast consolidation"
    /// reference), when `reference_twin` is set on a damaging lattice.
    fn reference_twin(&self) -> Option<crate::solvers::SolverConfig> {
        if !(self.reference_twin && self.damage_enabled) {
            return None;
        }
        let mut twin = self.clone();
        twin.damage_enabled = false;
        twin.reference_twin = false;
        Some(crate::solvers::SolverConfig::Lattice(Box::new(twin)))
    }

    fn write_figures(
        &self,
        dir: &std::path::Path,
        scenario_name: &str,
        series: crate::solvers::SeriesFigures<'_>,
    ) -> Result<(), crate::output::FigureError> {
        figures::write_figures(
            dir,
            scenario_name,
            series.names,
            series.rows,
            series.reference,
            series.sizes,
        )
    }

    fn memory_estimate(&self) -> crate::solvers::MemoryEstimate {
        let (nx, ny) = (self.nx as f64, self.ny as f64);
        let n = 2.0 * (2.0 * nx + 1.0) * (2.0 * ny + 1.0) + (nx + 1.0) * (ny + 1.0);
        let twin = self.reference_twin && self.damage_enabled;
        let factor = if twin { TWIN_FACTOR } else { 1.0 };
        let twin_text = if twin {
            format!(" × {TWIN_FACTOR} for the reference twin")
        } else {
            String::new()
        };
        // The Woodbury columns held between refactorizations: at most
        // `max_rank` of them, each at most n values (stored by supernodes,
        // no per-entry index), plus the max_rank² capacitance matrix; the
        // twin never damages, so it holds none.
        let rank = if self.damage_enabled {
            self.max_rank as f64
        } else {
            0.0
        };
        let columns = rank * (n + rank) * 8.0;
        crate::solvers::MemoryEstimate {
            bytes: n * LATTICE_BYTES * n.max(2.0).log2() * factor + columns,
            basis: format!(
                "{nx}×{ny} cells, {n} unknowns × {LATTICE_BYTES} B × log₂ n{twin_text}, + {rank} Woodbury columns × (n + {rank}) × 8 B"
            ),
            elements: 20.0 * nx * ny * f64::from(self.max_damages),
        }
    }

    fn fill_sections(&self, sections: &mut crate::solvers::SolverSections) {
        sections.lattice = Some(self.clone());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{Scenario, builtin};

    fn smoke_lattice() -> Lattice {
        let s = Scenario::from_toml_with(builtin("lattice_flux_smoke").unwrap(), "t", &[]).unwrap();
        let cfg = s.solver.lattice().cloned().unwrap();
        let n = Lattice::truss_count(cfg.nx, cfg.ny);
        Lattice::new(&cfg, vec![0.5; n], 1.0).unwrap()
    }

    /// The one-pass scan of `exceedances` finds exactly what the kernel's
    /// generic scan over `truss_state` finds, bit for bit, for both criteria
    /// and with broken trusses skipped.
    #[test]
    fn exceedance_scan_matches_truss_state() {
        let mut lat = smoke_lattice();
        let n = lat.stiffness.len();
        for (k, u) in lat.trial_u.iter_mut().enumerate() {
            *u = 1e-3 * (((k * 7919) % 211) as f64 / 211.0 - 0.5);
        }
        for e in 0..n {
            lat.thresholds[e] = 0.1 * ((e * 104_729) % 97) as f64 / 97.0;
            if e % 13 == 0 {
                lat.stiffness[e] = 0.0;
            }
        }
        for criterion in [Criterion::Absolute, Criterion::Tension] {
            lat.cfg.criterion = criterion;
            let (mut fast, mut generic) = (Vec::new(), Vec::new());
            lat.exceedances(&mut fast);
            crate::kernel::scan_exceedances(n, &mut generic, |e| lat.truss_state(e));
            assert!(
                !fast.is_empty() && fast.len() < n - n / 13,
                "{criterion:?}: a real mix"
            );
            assert_eq!(fast, generic, "{criterion:?}");
        }
    }

    /// A free node left with only its two horizontal trusses slides
    /// vertically at zero energy: the search on K̃ finds and grounds exactly
    /// that node, after which K̃ factors (a second search grounds nothing).
    #[test]
    fn stiffness_search_grounds_a_mechanism_node() {
        let mut lat = smoke_lattice();
        let n = lat.mesh.nodes();
        let node = (0..n)
            .filter(|&k| lat.mesh.u_index[2 * k].is_some() && lat.mesh.u_index[2 * k + 1].is_some())
            .nth(n / 3)
            .unwrap();
        let mut kept = 0;
        for (e, t) in lat.mesh.trusses.iter().enumerate() {
            if t.a == node || t.b == node {
                if t.n[1].abs() < 1e-12 {
                    kept += 1;
                } else {
                    lat.stiffness[e] = 0.0;
                }
            }
        }
        assert_eq!(kept, 2, "an interior node has two horizontal trusses");
        assert_eq!(lat.grounded_nodes(), 0);
        assert_eq!(lat.ground_mechanisms().unwrap(), 1);
        assert!(lat.grounded[node], "the sliding node itself is grounded");
        assert_eq!(lat.ground_mechanisms().unwrap(), 0);
    }
}
