//! A dry, quasi-static crack-path model as a kernel handler: the paper's
//! advance rule (§4) driven by the kernel's cascade (PHYSICS.md §1).
//!
//! * Rupturable element k is tip k of the initial crack (the polyline's
//!   start end first when it lies inside; an edge notch, whose start is its
//!   mouth on the boundary, has one tip, its end); its threshold is f_t,
//!   kept after every advance ([`Handler::redraw_threshold`] gives f_t and
//!   draws nothing).
//! * `equilibrate` rebuilds the mesh from the current polyline when it
//!   changed (a global remesh, `generate_subdivided`: each segment keeps
//!   the subdivision [`subdivide_segment`] gave it when it was made, so the
//!   crack edges of the existing crack are the same on every mesh), solves the elastic problem at
//!   unit load and evaluates the tip rule ([`tip::evaluate`]) at every tip.
//!   The problem is linear and the rule homogeneous of degree one in the
//!   stress, so σ₁ at load L is L times its unit-load value and the
//!   direction does not depend on L: [`Handler::load_to_next_threshold`]
//!   is exact (the quasi-static extremal drive).
//! * `exceedances`: the tips with σ₁(θ*) > f_t (Rankine).
//! * `rupture(k)`: tip k advances by Δs normal to σ₁ (the rule's advance
//!   direction); the new segment joins the polyline; the next `equilibrate`
//!   remeshes and re-solves at the same load, so the cascade goes on while
//!   the criterion holds (any number of advances per drive tick).
//! * The run ends ([`Handler::is_collapsed`]) when a tip would come closer
//!   than 2 r_c to the boundary, r_c to a symmetry side of the hydraulic
//!   mode (the ring would leave the domain; that advance is not made) or after `max_advances` advances in all; the
//!   other ruptures of the same cascade iteration still apply, then no tip
//!   exceeds any more.
//!
//! Saturated mode (`setup.saturated`, PHYSICS.md §2–§4): the skeleton is
//! the Biot u–p continuum of [`super::poro`] (P2/P1), far-field tractions
//! per unit load on the four sides times the drive's load, three point
//! supports as in the dry model, the drained sides at their pressure, the
//! others and the crack faces impervious and traction-free.
//! * Each drive tick is one backward-Euler step of Δt = tₙ₊₁ − tₙ from the
//!   state committed at the start of the step ([`Handler::apply_drive`]
//!   commits the last solve of the previous tick; the extremal drive is
//!   refused: the response depends on the history). Where that Δt differs
//!   from the last step's by no more than the rounding of the times
//!   (4 ε tₙ₊₁: a uniform schedule's times n·dt give 0.2, then
//!   0.20000000000000007), the step takes the last Δt, so that a uniform
//!   schedule has one Δt and the hydraulic crack's assembly, factor and
//!   condensation for it hold from tick to tick on one mesh.
//! * The tip rule reads the EFFECTIVE stress σ′ = σ + α p m = D ε(u) + α p₀ m
//!   ([`tip::evaluate_nodal`] on the recovered D ε(u), u measured from the
//!   initial state at rest under the pore pressure p₀; the fields solved
//!   are u and the excess p − p₀) against f_t; the advance is the same
//!   rupture event as in the dry model.
//! * After an advance the next `equilibrate` remeshes (the old crack's
//!   stations and the previous mesh's boundary vertices kept,
//!   `generate_subdivided`), transfers the START-of-step state to the new
//!   mesh ([`transfer_start`]) and re-solves the same step there, so any
//!   number of advances may happen inside one step (the cohesive solver's
//!   re-solve after an advance).
//! * Fluid balance ([`FluidBalance`]): per corner node the discrete step
//!   Qᵀ(u − uₙ) + S(p − pₙ) + Δt (H p − f_p) = 0 at a free pressure, the
//!   drained flux at a prescribed one, so the content Z = Σ (Qᵀ u + S p)
//!   (= α ∫ ∇·u + ∫ p/M) changes in a step by the boundary inflow exactly.
//!   A transfer keeps Z: α ∫ ∇·u = α ∮ u·n over the outer boundary and the
//!   crack faces, whose traces are carried over exactly (the crack's edges
//!   are the same, the new boundary subdivision refines the old one, the
//!   new segment's faces get one value per node), and the interpolated
//!   pressure is shifted by the constant that restores ∫ p/M. So the
//!   injected volume equals the content change through remeshings.
//!
//! Hydraulic mode (`setup.hydraulic`, on top of the saturated one; PHYSICS.md
//! §4): the crack is a hydraulic fracture ([`HydraulicCrack`]): cohesive
//! interface segments on every crack edge, cubic-law crack flow, leak-off
//! by pressure continuity, Q₀ injected at the mouth; the listed sides
//! clamped, the far field × load the in-situ state of the uncut medium
//! (no traction load on the sides: `hydraulic_boundary`); a symmetry
//! side (`HydraulicSetup::symmetry`, `hydraulic_boundary`) a mirror
//! plane: normal u = 0 (bottom, top: u_y; right, left: u_x), the tangential
//! component free and traction-free, impervious. An edge notch with its
//! mouth on a symmetry side is the half of a centre notch: the two face
//! copies of the mouth node both take u_n = 0 and open by the tangential
//! component, the injection (the half model's share of Q₀) enters the
//! mouth station's one pressure unknown, and L, CMOD and the mouth
//! pressure are the full model's (`crack_path_kgd_half_smoke` against
//! `crack_path_kgd_smoke`: the model tests).
//! * Each tick is one step of [`HydraulicCrack::step`] from the committed
//!   start state and its committed cohesive history w_max; the commit
//!   ([`Handler::apply_drive`]) also accepts the history
//!   (w_max ← max(w_max, w)).
//! * The notch is released (w_max = 2 w_c at its stations, its tips'
//!   stations intact), every new segment intact (w_max = 0): the cohesive
//!   law opens it.
//! * The tip rule at the GEOMETRIC tip, the polyline's end: Rankine on the
//!   larger of σ′₁ on the ring (as in saturated mode) and the normal
//!   traction k w of the tip edge's mid station on the law's intact branch
//!   (k = f_t / w_floor: the cohesive FEM's own trigger), against f_t; the
//!   advance normal to σ₁ of the TOTAL stress σ = σ′ − α (p − p₀) m AT the
//!   tip point, the paper's rule read literally ([`tip::advance_at_tip`],
//!   the stress there the non-local average of [`tip::weighted_stress`]:
//!   Gaussian weight of length r_c/3 over the disc of radius r_c, the
//!   direction rule of cohesive crack growth of Wells & Sluys 2001). The
//!   effective stress of an undrained, incompressible
//!   medium is deviatoric and opens nothing ahead of the tip; the stress at
//!   the end of a bonded cohesive crack is bounded, so the point value is
//!   defined, whereas the hoop maximum on a ring inside the process zone
//!   (r_c = 0.3 m against ≈ 0.5 m in the KGD) is flat and swung the
//!   direction by up to ±54° from one advance to the next (docs/
//!   validation-crack-path.md, "The hydraulic crack in the handler").
//! * First advance (dynamics): an advance of the hydraulic crack fractures
//!   nothing, it lays intact interface that the cohesive law opens once its
//!   traction reaches f_t. A tip whose edge is released (w_max ≥ w_c at the
//!   edge's mid station: the notch at the start) has no traction to check,
//!   only the notch's own opening. In a quasi-static step that opening is
//!   the equilibrium of the pressurized notch, and σ₁ at its tip is the
//!   notch-tip field's (verification 3 reads its turn there). In a dynamic
//!   step (ρ > 0) the loading wave can open the notch's edge while its tip
//!   is in compression across the notch (the paper's dynamic hydraulic case:
//!   σ′_xx ≈ +0.5 MPa > σ′_yy ≈ −0.5 MPa at 0.11 ms, where σ₁ would turn the
//!   crack by 90°). So in dynamics that advance lays the ligament straight
//!   on (the cohesive FEM's pre-meshed ligament ahead of the notch), and
//!   every later advance is triggered by the traction of an intact station,
//!   when the material at the tip reaches f_t, and goes normal to σ₁ there.
//! * An advance adds the intact segment; the next solve remeshes,
//!   transfers the start-of-step state ([`transfer_start`]), carries the
//!   committed history to the new stations (`carry_history`: exact for
//!   the old segments, whose stations are kept) and re-solves the step.
//! * The crack length L(t) is the COHESIVE FRONT per wing
//!   ([`HydraulicCrack::crack_lengths`]: the farthest station past the peak
//!   of the law, as the cohesive FEM measures it), not the geometric tip:
//!   the polyline's intact end is the interface the front may still open.
//!   The observables `crack_length_cohesive` (the mean of the wings), `cmod`
//!   and `mouth_pressure` are the cohesive FEM's three.
//! * Fluid balance ([`HydraulicBalance`], one row per solve): the step's
//!   volumes of [`HydraulicCrack::balance`] on the solve's mesh (from the
//!   transferred start state), and the run's: all fluid in since t = 0
//!   against the content crack volume + α ∫ ∇·u + ∫ (p − p₀)/M of the
//!   current state, through remeshings (the transfer keeps the crack's
//!   openings on its old edges, the new segment closed, and the content).
//!
//! Dynamic mode (`setup.dynamic`, hydraulic mode only; PHYSICS.md §3):
//! each tick is one GN22 step ([`HydraulicCrack::step_dynamic`]) over the
//! tick's Δt from the committed (u, u̇, ü, p) ([`DynState`]) and history; the
//! commit takes the last solve's state. After an advance the next solve
//! remeshes and carries the START-of-step state over ([`transfer_dyn_start`]:
//! u, u̇, ü by the P2 transfer, p by P1 with the storage shift, so u and p
//! are [`transfer_start`]'s), carries the history and re-solves the step,
//! exactly as the quasi-static mode does; the fluid balance is the same
//! (the GN22 step's fluid rows are the backward-Euler ones). The mixture
//! density ρ is the saturated material's; ρ = 0 gives the backward-Euler
//! step. The drives of the paper's dynamic cases ([`HydraulicSetup`]'s
//! `mouth_pressure`, `edge_velocity`; [`HydraulicCrack::with_driven`]) are
//! set at t_{n+1} on every solve, in either mode. The observables add
//! `notch_pressure`, the pore pressure at the initial notch's tip.
//! `direction = Straight` advances along the tip segment instead of normal
//! to σ₁ (the dynamic hydraulic case's σ₁ turns the crack at the notch).
//!
//! Output ([`crate::output::ModelOutput`], `output.rs` of this folder): the
//! path table `crack_path.csv` ([`PATH_COLUMNS`], one row per advance) and,
//! with `fields = "every-remesh"`, a field station after every remesh of a
//! tick (the model keeps the snapshots of the current tick only).

use super::dynamic::DynState;
use super::elastic::{Elastic, Loading, Material, recover_stress};
use super::hydraulic::{self, CrackStation, HydraulicCrack, LinearCache, SolveCounts};
use super::poro::{
    Boundary, PoroMaterial, PoroState, PoroSystem, PressureCondition, SideCondition,
};
use super::tip::{self, TipRule, TipStress};
use super::transfer::Transfer;
use crate::kernel::digest::Fnv64;
use crate::kernel::{
    ElementFault, ElementId, EquilibriumError, ErrorSource, Exceedance, Handler, HandlerError,
    RuptureOutcome, Trigger,
};
use crate::numerics::gn22::Gn22;
use crate::numerics::tri::local::{
    Fallback, PATCH_RADIUS_PER_DS, RemeshKind, RemeshMode, Remeshed, remesh,
};
use crate::numerics::tri::mesh::{
    CrackedDomain, MeshError, MeshSizing, TriMesh, subdivide_segment,
};
use crate::output::fields::FieldSnapshot;
use crate::solvers::cohesive::config::{EdgeVelocity, PressureRamp};
use crate::solvers::cohesive::continuum::elasticity;
use crate::solvers::cohesive::interface::CohesiveLaw;
use crate::solvers::cohesive::system::mul_t_add;
use rand_pcg::Pcg64;

/// What the model is built from.
#[derive(Debug, Clone, PartialEq)]
pub struct CrackPathSetup {
    /// The rectangle and the initial crack polyline (an end inside the
    /// domain is a tip, an end on its boundary a mouth).
    pub domain: CrackedDomain,
    /// The far-field stress (σ_xx, σ_yy, σ_xy) per unit drive load.
    pub far_field_per_load: [f64; 3],
    /// The skeleton's elastic constants.
    pub material: Material,
    /// Mesh sizes (rebuilt after every advance).
    pub sizing: MeshSizing,
    /// Local or global remesh after an advance.
    pub remesh: RemeshMode,
    /// The tip rule (ring radius, samples, f_t).
    pub rule: TipRule,
    /// The advance length Δs.
    pub delta_s: f64,
    /// The run ends after this many advances in all.
    pub max_advances: u32,
    /// The saturated medium; `None`: the dry model.
    pub saturated: Option<SaturatedSetup>,
    /// The hydraulic fracture (with `saturated`); `None`: traction-free, impervious crack faces.
    pub hydraulic: Option<HydraulicSetup>,
    /// GN22 dynamics of the hydraulic mode (the density is the saturated
    /// material's); `None`: quasi-static (backward Euler).
    pub dynamic: Option<DynamicSetup>,
}

/// The dynamic analysis of the hydraulic mode: GN22's parameters (Δt is the drive's tick).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DynamicSetup {
    /// GN22 β₁.
    pub beta1: f64,
    /// GN22 β₂.
    pub beta2: f64,
}

/// The hydraulic fracture of a crack-path run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HydraulicSetup {
    /// The cohesive law of every crack segment.
    pub law: CohesiveLaw,
    /// Fluid viscosity μ (Pa·s).
    pub viscosity: f64,
    /// Injection rate Q₀ at the mouth (m²/s, total).
    pub injection: f64,
    /// Clamped sides (u = 0), in the order bottom, right, top, left.
    pub clamped: [bool; 4],
    /// Symmetry sides (normal u = 0, tangential free, impervious), in the same order.
    pub symmetry: [bool; 4],
    /// The mouth's excess pressure min(rate·t, max) over p₀, prescribed.
    pub mouth_pressure: Option<PressureRamp>,
    /// ±velocity·t on u_y of the top (+) and bottom (−) edge nodes with x ≤ length.
    pub edge_velocity: Option<EdgeVelocity>,
    /// The advance direction: normal to σ₁ (the paper's rule) or straight on.
    pub direction: AdvanceDirection,
}

/// The direction of an advance in hydraulic mode (`crack_path.hydraulic.direction`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AdvanceDirection {
    /// Normal to σ₁ of the total stress at the tip point (the default; module docs).
    #[default]
    Sigma1,
    /// Along the tip segment's own direction (kink 0): a straight path, the
    /// known path of a symmetric specimen, for the dynamic cases, whose
    /// σ₁ at the notch tip turns the crack (docs/validation-crack-path.md).
    Straight,
}

impl AdvanceDirection {
    /// True for the default (not written back to a scenario).
    pub fn is_sigma1(&self) -> bool {
        *self == AdvanceDirection::Sigma1
    }
}

/// The fluid balance of one solve of the hydraulic model (volumes per unit
/// thickness, m²; module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HydraulicBalance {
    /// The drive tick.
    pub step: u64,
    /// Advances made in the tick before this solve.
    pub advance: u32,
    /// The step's volumes on the solve's mesh.
    pub step_balance: hydraulic::FluidBalance,
    /// Fluid in since t = 0: injected plus the boundary's inflow.
    pub inflow: f64,
    /// Of that, injected at the mouth.
    pub injected: f64,
    /// The crack volume ∫ w ds.
    pub crack_volume: f64,
    /// α ∫ ∇·u (the crack faces' −α ∫ w ds included).
    pub volumetric: f64,
    /// ∫ (p − p₀)/M.
    pub storage: f64,
    /// |inflow − crack − volumetric − storage| / the largest of them.
    pub imbalance: f64,
}

/// The saturated medium of a crack-path run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SaturatedSetup {
    /// The Biot medium (its shear modulus and ν are the skeleton's).
    pub material: PoroMaterial,
    /// Pore pressure p₀ at t = 0 (the state at rest).
    pub initial_pressure: f64,
    /// Drained sides, in the order bottom, right, top, left.
    pub drained: [bool; 4],
    /// Pore pressure on the drained sides.
    pub drained_pressure: f64,
}

/// The fluid balance after one solve of the saturated model (volumes per
/// unit thickness, m²): the inflow through the boundary since t = 0 and the
/// change of the fluid content Z = Σ (Qᵀ u + S p) since t = 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FluidBalance {
    /// The drive tick.
    pub step: u64,
    /// Advances made in the tick before this solve.
    pub advance: u32,
    /// The time at the end of the step.
    pub time: f64,
    /// Fluid that entered through the boundary since t = 0.
    pub inflow: f64,
    /// α ∫ ∇·u: the skeleton's part of the content.
    pub volumetric: f64,
    /// ∫ (p − p₀)/M: the storage part.
    pub storage: f64,
    /// |inflow − volumetric − storage| / the largest of the three.
    pub imbalance: f64,
}

/// One advance of the path: which tip, where it went, at what load.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Advance {
    /// The tip (element id).
    pub tip: usize,
    /// The new tip position.
    pub point: [f64; 2],
    /// The drive load at the advance.
    pub load: f64,
    /// The kink of the new segment from the previous one (radians).
    pub kink: f64,
    /// The drive tick (step) of the advance, from 1.
    pub step: u64,
    /// The simulation time of that tick.
    pub time: f64,
}

/// Columns of `crack_path.csv`, one row per advance: its number (from 1),
/// the drive tick and time, the load, the tip, the new tip position and
/// the kink from the previous segment in degrees.
pub const PATH_COLUMNS: [&str; 8] = [
    "advance", "step", "time", "load", "tip", "x", "y", "kink_deg",
];

/// Columns of `tip.csv` (saturated model), one row per advance: the drive
/// tick, the advance number over the run (from 1), the time, the tip, its
/// new position, the kink from the previous segment in degrees, and the
/// pore pressure at the notch's mouth (centre notch: its centre; the mean
/// of the two faces) and at the advancing tip's node, both at the solve
/// that triggered the advance.
pub const TIP_COLUMNS: [&str; 9] = [
    "step",
    "advance",
    "time",
    "tip",
    "x",
    "y",
    "angle_deg",
    "mouth_pressure",
    "tip_pressure",
];

/// Columns the hydraulic model adds to `tip.csv`: the crack mouth opening
/// and the cohesive crack length (the mean of the wings) at the solve that
/// triggered the advance.
pub const TIP_HYDRAULIC_COLUMNS: [&str; 2] = ["cmod", "crack_length_cohesive"];

/// The mesh and the solution on it.
#[derive(Debug, Clone)]
pub(super) struct Solved {
    /// The mesh of the current polyline.
    pub(super) mesh: TriMesh,
    /// Nodal displacement (dry: at unit load).
    pub(super) u: Vec<[f64; 2]>,
    /// Recovered nodal stress (σ_xx, σ_yy, σ_xy) (dry: at unit load;
    /// saturated: the effective stress σ′).
    pub(super) stress: Vec<[f64; 3]>,
    /// Pore pressure on the corner nodes (saturated only).
    pub(super) p: Option<Vec<f64>>,
}

/// The saturated model's time-stepping state.
#[derive(Debug, Clone)]
struct Saturated {
    setup: SaturatedSetup,
    /// The mesh and the state at the start of the current step (u from the
    /// initial state, excess pressure p − p₀); `None` before the first mesh.
    start: Option<(TriMesh, PoroState)>,
    /// The last solve of the current step (on `Solved::mesh`).
    trial: Option<PoroState>,
    /// The current step's Δt.
    dt: f64,
    /// Boundary inflow of the committed steps.
    inflow_committed: f64,
    /// Boundary inflow of the trial step.
    inflow_trial: f64,
    /// The tick whose step `trial` solves (0: none yet).
    solved_step: u64,
    /// Advances made in the current tick.
    advances_in_step: u32,
    /// One row per solve.
    balance: Vec<FluidBalance>,
    /// One row per advance ([`TIP_COLUMNS`]).
    tip_rows: Vec<Vec<f64>>,
    /// The hydraulic fracture's state (`None`: traction-free crack faces).
    hydraulic: Option<Hydraulic>,
}

/// The hydraulic model's state.
#[derive(Debug, Clone)]
struct Hydraulic {
    setup: HydraulicSetup,
    /// w_max on the start mesh's stations (the committed history).
    start_history: Vec<f64>,
    /// w_max with the trial state accepted.
    trial_history: Vec<f64>,
    /// Fluid injected in the committed steps.
    injected_committed: f64,
    /// Fluid injected in the trial step.
    injected_trial: f64,
    /// CMOD, mouth pressure (absolute) and the cohesive length of the trial state.
    observed: [f64; 3],
    /// One row per solve.
    balance: Vec<HydraulicBalance>,
    /// Dynamic: the start-of-step (u, u̇, ü, p) on the start mesh.
    dyn_start: Option<DynState>,
    /// Dynamic: the last solve of the current step.
    dyn_trial: Option<DynState>,
}

/// The crack-path handler.
#[derive(Debug, Clone)]
pub struct CrackPath {
    pub(super) setup: CrackPathSetup,
    pub(super) crack: Vec<[f64; 2]>,
    /// The fixed subdivision of each crack segment (its interior stations,
    /// from the segment's start), made when the segment is made.
    pub(super) stations: Vec<Vec<[f64; 2]>>,
    /// For each tip (element id), true when it is the polyline's start.
    at_start: Vec<bool>,
    pub(super) load: f64,
    time: f64,
    step: u64,
    /// The tip rule at unit load, for each tip; empty until solved.
    unit: Vec<TipStress>,
    /// The polyline `solved` was computed for.
    solved_for: Option<Vec<[f64; 2]>>,
    pub(super) solved: Option<Solved>,
    /// The hydraulic crack's linear algebra on `solved`'s mesh (emptied
    /// with every new mesh).
    linear: LinearCache,
    /// The last hydraulic solve condensed its crack iteration: the next
    /// one, on a new mesh, condenses at once ([`HydraulicCrack::with_condensed_start`]).
    condensed_before: bool,
    advances: Vec<u32>,
    path: Vec<Advance>,
    collapsed: bool,
    /// Keep a field snapshot after every remesh of the current tick.
    pub(super) keep_tick_snapshots: bool,
    /// The snapshots (fields, crack) of the current tick, oldest first.
    pub(super) tick_snapshots: Vec<(FieldSnapshot, FieldSnapshot)>,
    /// A remesh whose state no snapshot holds yet (the extremal drive's
    /// first solve comes before the tick's drive is applied).
    unseen_remesh: bool,
    /// The saturated model's state (`None`: dry).
    saturated: Option<Saturated>,
    /// The notch's mouth (its centre for a centre notch).
    mouth: [f64; 2],
    /// What each remesh did.
    remesh_kinds: Vec<RemeshKind>,
    /// What the hydraulic solves cost (not part of the state).
    counts: SolveCounts,
}

const MODEL: &str = "crack_path";

impl CrackPath {
    /// The model before its first solve.
    pub fn new(setup: CrackPathSetup) -> Self {
        let crack = setup.domain.crack.clone();
        let setup_saturated = setup.saturated;
        let hydraulic_setup = setup.hydraulic.filter(|_| setup.saturated.is_some());
        // The notch's mouth: its first vertex for an edge notch, its centre vertex otherwise.
        let mouth = if setup.domain.tip_vertices().len() == 1 {
            crack[0]
        } else {
            crack[crack.len() / 2]
        };
        let stations = crack
            .windows(2)
            .map(|s| subdivide_segment(s[0], s[1], &setup.sizing))
            .collect();
        let at_start = setup
            .domain
            .tip_vertices()
            .into_iter()
            .map(|i| i == 0)
            .collect::<Vec<_>>();
        CrackPath {
            advances: vec![0; at_start.len()],
            at_start,
            setup,
            crack,
            stations,
            load: 0.0,
            time: 0.0,
            step: 0,
            unit: Vec::new(),
            solved_for: None,
            solved: None,
            linear: LinearCache::default(),
            condensed_before: false,
            path: Vec::new(),
            collapsed: false,
            keep_tick_snapshots: false,
            tick_snapshots: Vec::new(),
            unseen_remesh: false,
            saturated: setup_saturated.map(|setup| Saturated {
                setup,
                start: None,
                trial: None,
                dt: 0.0,
                inflow_committed: 0.0,
                inflow_trial: 0.0,
                solved_step: 0,
                advances_in_step: 0,
                balance: Vec::new(),
                tip_rows: Vec::new(),
                hydraulic: hydraulic_setup.map(|setup| Hydraulic {
                    setup,
                    start_history: Vec::new(),
                    trial_history: Vec::new(),
                    injected_committed: 0.0,
                    injected_trial: 0.0,
                    observed: [f64::NAN; 3],
                    balance: Vec::new(),
                    dyn_start: None,
                    dyn_trial: None,
                }),
            }),
            mouth,
            remesh_kinds: Vec::new(),
            counts: SolveCounts::default(),
        }
    }

    /// The simulation time of the current tick.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// True for the saturated model.
    pub fn is_saturated(&self) -> bool {
        self.saturated.is_some()
    }

    /// `tip.csv`'s rows ([`TIP_COLUMNS`]; saturated model, empty when dry).
    pub fn tip_rows(&self) -> &[Vec<f64>] {
        self.saturated.as_ref().map_or(&[], |s| &s.tip_rows)
    }

    /// The mean pore pressure of the corner nodes at `x` (the faces' copies
    /// of a crack vertex), NaN when no corner node is there.
    fn pressure_at(&self, x: [f64; 2]) -> f64 {
        let Some(sol) = &self.solved else {
            return f64::NAN;
        };
        let Some(p) = &sol.p else {
            return f64::NAN;
        };
        let (sum, n) = (0..sol.mesh.corner_count)
            .filter(|&k| sol.mesh.nodes[k] == x)
            .fold((0.0, 0u32), |(s, n), k| (s + p[k], n + 1));
        if n == 0 { f64::NAN } else { sum / f64::from(n) }
    }

    /// True for the hydraulic model.
    pub fn is_hydraulic(&self) -> bool {
        self.hydraulic().is_some()
    }

    fn hydraulic(&self) -> Option<&Hydraulic> {
        self.saturated.as_ref()?.hydraulic.as_ref()
    }

    /// The hydraulic fluid balance after every solve so far (empty unless hydraulic).
    pub fn hydraulic_balance(&self) -> &[HydraulicBalance] {
        self.hydraulic().map_or(&[], |h| &h.balance)
    }

    /// The committed cohesive history w_max on the start mesh's stations (hydraulic model).
    pub fn history(&self) -> &[f64] {
        self.hydraulic().map_or(&[], |h| &h.start_history)
    }

    /// The fluid balance after every solve so far (saturated model; empty when dry).
    pub fn fluid_balance(&self) -> &[FluidBalance] {
        self.saturated.as_ref().map_or(&[], |s| &s.balance)
    }

    /// The current poro-elastic state (u, excess pressure) on the current mesh (saturated model).
    pub fn poro_state(&self) -> Option<(&TriMesh, &PoroState)> {
        let sat = self.saturated.as_ref()?;
        Some((&self.solved.as_ref()?.mesh, sat.trial.as_ref()?))
    }

    /// Keep a field snapshot after every remesh of a tick (`fields = "every-remesh"`).
    pub fn with_tick_snapshots(mut self, keep: bool) -> Self {
        self.keep_tick_snapshots = keep;
        self
    }

    /// The current crack polyline.
    pub fn crack(&self) -> &[[f64; 2]] {
        &self.crack
    }

    /// Every advance so far, in order.
    pub fn path(&self) -> &[Advance] {
        &self.path
    }

    /// The number of tips (rupturable elements).
    pub fn tip_count(&self) -> usize {
        self.at_start.len()
    }

    /// The path as the rows of `crack_path.csv` ([`PATH_COLUMNS`]).
    pub fn path_rows(&self) -> Vec<Vec<f64>> {
        self.path
            .iter()
            .enumerate()
            .map(|(i, a)| {
                vec![
                    (i + 1) as f64,
                    a.step as f64,
                    a.time,
                    a.load,
                    a.tip as f64,
                    a.point[0],
                    a.point[1],
                    a.kink.to_degrees(),
                ]
            })
            .collect()
    }

    /// The initial notch's tip (its polyline's end; a crack vertex on every
    /// mesh), where the dynamic mode reads `notch_pressure`.
    fn notch_tip(&self) -> [f64; 2] {
        let c = &self.setup.domain.crack;
        c[c.len() - 1]
    }

    /// The position of tip `k`.
    pub(super) fn tip_point(&self, k: usize) -> [f64; 2] {
        if self.at_start[k] {
            self.crack[0]
        } else {
            self.crack[self.crack.len() - 1]
        }
    }

    /// Remesh and solve at unit load when the polyline changed; true when it did.
    fn solve_unit(&mut self) -> Result<bool, HandlerError> {
        if self.solved_for.as_deref() == Some(&self.crack[..]) {
            return Ok(false);
        }
        let domain = CrackedDomain {
            crack: self.crack.clone(),
            ..self.setup.domain.clone()
        };
        let mesh = self.remesh(&domain, &[]).map_err(|e| {
            self.solve_error("the crack path could not be meshed", ErrorSource::new(e))
        })?;
        let loading = Loading {
            far_field: self.setup.far_field_per_load,
            crack_pressure: 0.0,
        };
        let sol = Elastic::solve(&mesh, self.setup.material, &loading).map_err(|e| {
            self.solve_error("the elastic problem is singular", ErrorSource::new(e))
        })?;
        self.unit = mesh
            .tips
            .iter()
            .map(|t| tip::evaluate(&sol, t, &self.setup.rule))
            .collect::<Result<_, _>>()
            .map_err(|e| {
                self.solve_error("refine h_tip against the ring radius", ErrorSource::new(e))
            })?;
        let (u, stress) = (sol.u.clone(), sol.recovered_stress());
        drop(sol);
        self.linear = LinearCache::default();
        self.solved = Some(Solved {
            mesh,
            u,
            stress,
            p: None,
        });
        self.solved_for = Some(self.crack.clone());
        Ok(true)
    }

    /// The mesh of `domain` after an advance (`setup.remesh`; local from
    /// `old` where possible), what was done counted in `remesh_kinds`.
    fn remesh(
        &mut self,
        domain: &CrackedDomain,
        boundary: &[[f64; 2]],
    ) -> Result<TriMesh, MeshError> {
        let old = self.solved.as_ref().map(|s| &s.mesh);
        let radius = PATCH_RADIUS_PER_DS * self.setup.delta_s;
        let r = remesh(
            old,
            domain,
            &self.stations,
            boundary,
            &self.setup.sizing,
            self.setup.remesh,
            radius,
        )?;
        // A local patch that leaves a new tip's ring coarser than the tip
        // rule reads (h > r_c/2, `TipError::CoarseRing`: kept or loop-bound
        // elements graded for the old tip; measured h = 0.024 m on the
        // 0.045 m ring of the dynamic smoke at Δs = 0.0125 m) is refused for
        // the global remesh, which grades the ring from the new tip.
        let rule = &self.setup.rule;
        let coarse = matches!(r.kind, RemeshKind::Local { .. })
            && r.mesh.tips.iter().any(|t| {
                tip::ring_resolution(&r.mesh, t, rule).is_ok_and(|h| h > 0.5 * rule.ring_radius)
            });
        let r = if coarse {
            let g = remesh(
                old,
                domain,
                &self.stations,
                boundary,
                &self.setup.sizing,
                RemeshMode::Global,
                radius,
            )?;
            Remeshed {
                kind: RemeshKind::Fallback(Fallback::Refused),
                ..g
            }
        } else {
            r
        };
        tracing::debug!(kind = %r.kind.label(), elements = r.mesh.elements.len(), "crack_path remesh");
        self.remesh_kinds.push(r.kind);
        Ok(r.mesh)
    }

    /// What the hydraulic model's solves cost so far (solves, iterations,
    /// assemblies, factorizations; zero for the other modes).
    pub fn solve_counts(&self) -> SolveCounts {
        self.counts
    }

    /// What each remesh of the run did (local, global, or a fallback and why).
    pub fn remesh_kinds(&self) -> &[RemeshKind] {
        &self.remesh_kinds
    }

    /// The solve's error at the current time.
    fn solve_error(&self, hint: &'static str, e: ErrorSource) -> HandlerError {
        HandlerError::Equilibrium(EquilibriumError::Solve {
            model: MODEL,
            time: self.time,
            source: e,
            hint,
        })
    }

    /// Saturated: solve the current step on the mesh of the current
    /// polyline (remeshing and transferring the start-of-step state when
    /// the polyline changed), unless it is solved already; then the tip
    /// rule on σ′ and the fluid balance. True when it remeshed.
    fn solve_saturated(&mut self) -> Result<bool, HandlerError> {
        let fresh = self.solved_for.as_deref() == Some(&self.crack[..]);
        let sat = self.saturated.as_ref().expect("saturated model");
        if fresh && sat.solved_step == self.step {
            return Ok(false);
        }
        let setup = sat.setup;
        let remeshed = !fresh;
        if remeshed {
            let boundary = self
                .solved
                .as_ref()
                .map(|s| s.mesh.boundary_vertices())
                .unwrap_or_default();
            let domain = CrackedDomain {
                crack: self.crack.clone(),
                ..self.setup.domain.clone()
            };
            let mesh = self.remesh(&domain, &boundary).map_err(|e| {
                self.solve_error("the crack path could not be meshed", ErrorSource::new(e))
            })?;
            let sat = self.saturated.as_mut().expect("saturated model");
            if sat.start.is_none() {
                sat.start = Some((mesh.clone(), PoroState::zeros(&mesh)));
                if let Some(h) = &mut sat.hydraulic {
                    h.start_history = notch_history(&mesh, &self.setup.domain, &h.setup.law);
                    if self.setup.dynamic.is_some() {
                        h.dyn_start = Some(DynState::at_rest(&mesh));
                    }
                }
            }
            self.linear = LinearCache::default();
            self.solved = Some(Solved {
                mesh,
                u: Vec::new(),
                stress: Vec::new(),
                p: None,
            });
            self.solved_for = Some(self.crack.clone());
        }
        let mesh = &self.solved.as_ref().expect("meshed above").mesh;
        let sat = self.saturated.as_ref().expect("saturated model");
        let (start_mesh, start) = sat.start.as_ref().expect("set at the first mesh");
        let start_here = if start_mesh == mesh {
            start.clone()
        } else {
            transfer_start(start_mesh, start, mesh, &setup.material).map_err(|e| {
                self.solve_error(
                    "the start-of-step state could not be transferred to the new mesh",
                    ErrorSource::new(e),
                )
            })?
        };
        if let Some(h) = &sat.hydraulic {
            let old = stations_of(start_mesh, &h.start_history);
            let history = if start_mesh == mesh {
                h.start_history.clone()
            } else {
                hydraulic::carry_history(&old, mesh)
            };
            let hs = h.setup;
            // Dynamic: the start-of-step (u, u̇, ü, p) carried over as
            // (u, p) are (transfer_start), u̇ and ü by the same P2 transfer.
            let start_dyn = match &h.dyn_start {
                Some(d) if start_mesh == mesh => Some(d.clone()),
                Some(d) => Some(
                    transfer_dyn_start(start_mesh, d, mesh, &setup.material).map_err(|e| {
                        self.solve_error(
                            "the start-of-step state could not be transferred to the new mesh",
                            ErrorSource::new(e),
                        )
                    })?,
                ),
                None => None,
            };
            let start_here = start_dyn.as_ref().map_or(start_here, DynState::poro);
            return self.solve_hydraulic(hs, setup, start_here, start_dyn, history, remeshed);
        }
        let boundary = poro_boundary(&setup, self.setup.far_field_per_load);
        let supports = point_supports(mesh, self.setup.domain.width);
        let mut sys = PoroSystem::with_supports(mesh, setup.material, &boundary, &supports)
            .map_err(|e| {
                self.solve_error("the Biot system could not be built", ErrorSource::new(e))
            })?;
        sys.set_traction_scale(self.load);
        let dt = sat.dt;
        let next = sys.step(&start_here, dt).map_err(|e| {
            self.solve_error("the Biot step could not be solved", ErrorSource::new(e))
        })?;
        // The step's boundary inflow: the prescribed inflow plus the drained
        // nodes' fluid residual (PoroSystem::fluid_residual).
        let residual = sys.fluid_residual(&start_here, &next, dt);
        let inflow_trial: f64 = dt * sys.inflow().iter().sum::<f64>()
            + (0..mesh.corner_count)
                .filter(|&k| sys.pressure_prescribed(k))
                .map(|k| residual[k])
                .sum::<f64>();
        let (volumetric, storage) = fluid_content(&sys, &next);
        // σ′ = D ε(u) + α p₀ m (module docs).
        let d = elasticity(setup.material.shear, setup.material.nu);
        let offset = setup.material.biot_coefficient * setup.initial_pressure;
        let stress: Vec<[f64; 3]> = recover_stress(mesh, &d, &next.u)
            .into_iter()
            .map(|s| [s[0] + offset, s[1] + offset, s[2]])
            .collect();
        let unit = self.tips_on_nodal_stress(mesh, &stress)?;
        let sat = self.saturated.as_mut().expect("saturated model");
        let inflow = sat.inflow_committed + inflow_trial;
        let scale = inflow.abs().max(volumetric.abs()).max(storage.abs());
        let imbalance = if scale > 0.0 {
            (inflow - volumetric - storage).abs() / scale
        } else {
            0.0
        };
        sat.balance.push(FluidBalance {
            step: self.step,
            advance: sat.advances_in_step,
            time: self.time,
            inflow,
            volumetric,
            storage,
            imbalance,
        });
        sat.inflow_trial = inflow_trial;
        self.keep_trial(next, unit, stress, setup.initial_pressure);
        Ok(remeshed)
    }

    /// Hydraulic: one step of the hydraulic crack on the current mesh from
    /// `start` (the start-of-step state on this mesh) with the cohesive
    /// history `history` (on this mesh's stations); then the tip rule on σ′,
    /// the observables and the fluid balance (module docs).
    fn solve_hydraulic(
        &mut self,
        hs: HydraulicSetup,
        setup: SaturatedSetup,
        start: PoroState,
        start_dyn: Option<DynState>,
        history: Vec<f64>,
        remeshed: bool,
    ) -> Result<bool, HandlerError> {
        let mesh = &self.solved.as_ref().expect("meshed before").mesh;
        let boundary = hydraulic_boundary(&setup, &hs);
        let in_situ = self.setup.far_field_per_load.map(|s| s * self.load);
        let sat = self.saturated.as_ref().expect("saturated model");
        let dt = sat.dt;
        // The Biot system of the last solve on this mesh (emptied by a
        // remesh), else assembled here.
        let built = match self.linear.take_poro(mesh) {
            Some(poro) => {
                HydraulicCrack::on_system(poro, hs.law, hs.viscosity, hs.injection, history)
            }
            None => HydraulicCrack::new(
                mesh,
                setup.material,
                &boundary,
                hs.law,
                hs.viscosity,
                hs.injection,
                history,
            ),
        };
        let mut crack = built
            .map_err(|e| {
                self.solve_error(
                    "the hydraulic crack could not be built",
                    ErrorSource::new(e),
                )
            })?
            .with_in_situ(in_situ, setup.initial_pressure);
        if hs.mouth_pressure.is_some() || hs.edge_velocity.is_some() {
            let dofs = hs.edge_velocity.map_or_else(Vec::new, |v| {
                edge_velocity_dofs(mesh, &self.setup.domain, &v)
            });
            crack = crack
                .with_driven(dofs, hs.mouth_pressure.is_some())
                .map_err(|e| {
                    self.solve_error(
                        "the driven edge nodes or the mouth could not be prescribed",
                        ErrorSource::new(e),
                    )
                })?;
            let t = self.time;
            crack.set_drive(
                hs.edge_velocity.map_or(0.0, |v| v.velocity * t),
                hs.mouth_pressure.map_or(0.0, |r| (r.rate * t).min(r.max)),
            );
        }
        // The assembly, factor and condensation of the last solve on this
        // mesh (the next tick's solve after a re-solve; emptied by a remesh).
        crack = crack
            .with_linear(std::mem::take(&mut self.linear))
            .with_condensed_start(self.condensed_before);
        let (next, next_dyn) = match (&start_dyn, self.setup.dynamic) {
            (Some(d), Some(dynamic)) => {
                let stepped = Gn22::new(dynamic.beta1, dynamic.beta2, dt)
                    .map_err(hydraulic::HydraulicError::from)
                    .and_then(|g| crack.step_dynamic(d, g))
                    .map_err(|e| {
                        self.solve_error(
                            "the hydraulic crack's GN22 step could not be solved",
                            ErrorSource::new(e),
                        )
                    })?;
                (stepped.poro(), Some(stepped))
            }
            _ => (
                crack.step(&start, dt).map_err(|e| {
                    self.solve_error(
                        "the hydraulic crack step could not be solved",
                        ErrorSource::new(e),
                    )
                })?,
                None,
            ),
        };
        let step_balance = crack.balance(&start, &next, dt);
        let (volumetric, storage) = fluid_content(crack.poro(), &next);
        let crack_volume = crack.crack_volume(&next);
        let cmod = crack.cmod(&next);
        let stations = crack.stations(&next);
        // The mid station of each tip's edge (the tip node itself is one node: w = 0).
        let tip_openings = (
            stations.get(1).map_or(0.0, |s| s.opening),
            stations
                .len()
                .checked_sub(2)
                .and_then(|i| stations.get(i))
                .map_or(0.0, |s| s.opening),
        );
        // In dynamics, a tip edge whose mid station is released (w_max ≥
        // w_c: the notch at the start) carries no traction (module docs,
        // "First advance").
        let w_c = hs.law.critical_opening();
        let inertia = self.setup.dynamic.is_some() && setup.material.density > 0.0;
        let released = |s: Option<&CrackStation>| inertia && s.is_some_and(|s| s.w_max >= w_c);
        let tip_released = (
            released(stations.get(1)),
            released(stations.len().checked_sub(2).and_then(|i| stations.get(i))),
        );
        let p_mouth = crack.mouth_pressure(&next) + setup.initial_pressure;
        crack.accept(&next);
        let lengths = crack.crack_lengths();
        let length = lengths.iter().sum::<f64>() / lengths.len().max(1) as f64;
        let trial_history = crack.history().to_vec();
        self.counts += crack.counts();
        self.condensed_before = crack.counts().condensed > 0;
        self.linear = crack.into_linear();
        // σ′ = σ₀ + D ε(u) + α p₀ m (module docs).
        let d = elasticity(setup.material.shear, setup.material.nu);
        let offset = setup.material.biot_coefficient * setup.initial_pressure;
        let stress: Vec<[f64; 3]> = recover_stress(mesh, &d, &next.u)
            .into_iter()
            .map(|s| {
                [
                    s[0] + in_situ[0] + offset,
                    s[1] + in_situ[1] + offset,
                    s[2] + in_situ[2],
                ]
            })
            .collect();
        let mut unit = self.tips_on_nodal_stress(mesh, &stress)?;
        // The advance direction normal to σ₁ of the TOTAL stress
        // σ = D ε(u) − α (p − p₀) m AT the tip, its Gaussian average over
        // the disc of radius r_c (module docs: the effective stress of
        // an undrained, incompressible medium is deviatoric and points
        // nowhere; the ring's hoop maximum is flat inside the process zone).
        let alpha = setup.material.biot_coefficient;
        let nodal_p = mesh.corner_field_at_nodes(&next.p);
        let total: Vec<[f64; 3]> = stress
            .iter()
            .zip(&nodal_p)
            .map(|(s, p)| {
                let q = alpha * (p + setup.initial_pressure);
                [s[0] - q, s[1] - q, s[2]]
            })
            .collect();
        for (k, (u, t)) in unit.iter_mut().zip(&mesh.tips).enumerate() {
            let released = if self.at_start[k] {
                tip_released.0
            } else {
                tip_released.1
            };
            (u.advance, u.kink) = match hs.direction {
                AdvanceDirection::Sigma1 => {
                    let s =
                        tip::weighted_stress(mesh, &total, t.point, self.setup.rule.ring_radius)
                            .unwrap_or(total[t.node]);
                    let (advance, kink) = tip::advance_at_tip(s, t);
                    tracing::debug!(
                        tip = k,
                        released,
                        sigma_xx = s[0],
                        sigma_yy = s[1],
                        sigma_xy = s[2],
                        sigma1_kink_deg = kink.to_degrees(),
                        "crack_path tip: total stress averaged at the tip"
                    );
                    // In dynamics the first advance from a released edge
                    // lays the ligament straight on (module docs, "First
                    // advance").
                    if released {
                        (t.direction, 0.0)
                    } else {
                        (advance, kink)
                    }
                }
                AdvanceDirection::Straight => (t.direction, 0.0),
            };
        }
        // Rankine read on the interface at the geometric tip (module docs):
        // the normal traction k w of the tip edge's mid station on the law's
        // intact branch, k = f_t / w_floor, against f_t.
        let penalty = hs.law.strength() / hs.law.w_floor();
        for (k, u) in unit.iter_mut().enumerate() {
            let w = if self.at_start[k] {
                tip_openings.0
            } else {
                tip_openings.1
            };
            u.sigma1 = u.sigma1.max(penalty * w);
            u.exceeds = u.sigma1 > self.setup.rule.tensile_strength;
        }
        let (step, advance) = (self.step, sat.advances_in_step);
        let sat = self.saturated.as_mut().expect("saturated model");
        let boundary_trial = step_balance.boundary_inflow + step_balance.drained_inflow;
        let h = sat.hydraulic.as_mut().expect("hydraulic model");
        let injected = h.injected_committed + step_balance.injected;
        let inflow = injected + sat.inflow_committed + boundary_trial;
        let scale = [inflow, crack_volume, volumetric, storage]
            .iter()
            .fold(0.0f64, |m, v| m.max(v.abs()));
        let imbalance = if scale > 0.0 {
            (inflow - crack_volume - volumetric - storage).abs() / scale
        } else {
            0.0
        };
        h.balance.push(HydraulicBalance {
            step,
            advance,
            step_balance,
            inflow,
            injected,
            crack_volume,
            volumetric,
            storage,
            imbalance,
        });
        h.injected_trial = step_balance.injected;
        h.trial_history = trial_history;
        h.dyn_trial = next_dyn;
        h.observed = [cmod, p_mouth, length];
        sat.inflow_trial = boundary_trial;
        self.keep_trial(next, unit, stress, setup.initial_pressure);
        Ok(remeshed)
    }

    /// The tip rule at each tip of `mesh` on the nodal stress `stress`
    /// (the saturated and hydraulic solves' σ′, [`tip::evaluate_nodal`]).
    fn tips_on_nodal_stress(
        &self,
        mesh: &TriMesh,
        stress: &[[f64; 3]],
    ) -> Result<Vec<TipStress>, HandlerError> {
        mesh.tips
            .iter()
            .map(|t| tip::evaluate_nodal(mesh, stress, t, &self.setup.rule))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| {
                self.solve_error("refine h_tip against the ring radius", ErrorSource::new(e))
            })
    }

    /// Keeps a saturated or hydraulic solve of the current step as its
    /// trial: the step's end state `next`, the tip rule's `unit`, and on the
    /// mesh u, σ′ (`stress`) and the pore pressure p₀ + p
    /// (`initial_pressure` p₀).
    fn keep_trial(
        &mut self,
        next: PoroState,
        unit: Vec<TipStress>,
        stress: Vec<[f64; 3]>,
        initial_pressure: f64,
    ) {
        let p_abs: Vec<f64> = next.p.iter().map(|p| p + initial_pressure).collect();
        let u = next.u.clone();
        let sat = self.saturated.as_mut().expect("saturated model");
        sat.trial = Some(next);
        sat.solved_step = self.step;
        self.unit = unit;
        let solved = self.solved.as_mut().expect("meshed before the solve");
        solved.u = u;
        solved.stress = stress;
        solved.p = Some(p_abs);
    }

    /// σ₁(θ*) of tip k at the current load (saturated: at the current state).
    fn sigma1(&self, k: usize) -> f64 {
        if self.saturated.is_some() {
            self.unit[k].sigma1
        } else {
            self.load * self.unit[k].sigma1
        }
    }

    /// The factor from the stored fields to the current ones (dry: the load).
    pub(super) fn field_scale(&self) -> f64 {
        if self.saturated.is_some() {
            1.0
        } else {
            self.load
        }
    }

    fn tip_state(&self, k: usize) -> Option<(f64, f64)> {
        (!self.collapsed && k < self.unit.len())
            .then(|| (self.sigma1(k), self.setup.rule.tensile_strength))
    }
}

impl Handler for CrackPath {
    fn model(&self) -> &'static str {
        MODEL
    }

    fn element_count(&self) -> usize {
        self.at_start.len()
    }

    fn apply_drive(&mut self, time: f64, load: f64) -> Result<(), HandlerError> {
        if !load.is_finite() {
            return Err(crate::kernel::DriveError::NonFiniteLoad(load).into());
        }
        if let Some(sat) = &mut self.saturated {
            // Commit the last solve of the previous step.
            if let (Some(trial), Some(solved)) = (sat.trial.take(), &self.solved) {
                sat.start = Some((solved.mesh.clone(), trial));
                sat.inflow_committed += sat.inflow_trial;
                sat.inflow_trial = 0.0;
                if let Some(h) = &mut sat.hydraulic {
                    if let Some(d) = h.dyn_trial.take() {
                        h.dyn_start = Some(d);
                    }
                    h.start_history = std::mem::take(&mut h.trial_history);
                    h.injected_committed += h.injected_trial;
                    h.injected_trial = 0.0;
                }
            }
            let mut dt = time - self.time;
            // A uniform schedule's times n·dt round differently from step
            // to step: where this Δt differs from the last by no more than
            // that rounding, it is the last (module docs).
            if sat.dt > 0.0 && (dt - sat.dt).abs() <= 4.0 * f64::EPSILON * time.abs() {
                dt = sat.dt;
            }
            if !(dt.is_finite() && dt > 0.0) {
                return Err(HandlerError::Config(crate::kernel::ConfigError::rule(
                    "drive.dt",
                    format!(
                        "the saturated crack-path model steps in time: each drive tick must advance the time (from {} to {time})",
                        self.time
                    ),
                )));
            }
            sat.dt = dt;
            sat.advances_in_step = 0;
        }
        self.time = time;
        self.load = load;
        self.step += 1;
        self.tick_snapshots.clear();
        Ok(())
    }

    fn load_to_next_threshold(&mut self) -> Result<Option<Trigger>, HandlerError> {
        if self.saturated.is_some() {
            return Err(crate::kernel::DriveError::Unsupported {
                model: "saturated crack-path model",
                why: "its response depends on the time history (consolidation): use drive.mode = \"schedule\"",
            }
            .into());
        }
        if self.solve_unit()? {
            self.unseen_remesh = true;
        }
        if self.collapsed {
            return Ok(None);
        }
        let f_t = self.setup.rule.tensile_strength;
        Ok((0..self.unit.len())
            .filter(|&k| self.unit[k].sigma1 > 0.0)
            .map(|k| (k, f_t / self.unit[k].sigma1))
            .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
            .map(|(k, load)| Trigger {
                load,
                element: k as ElementId,
            }))
    }

    fn equilibrate(&mut self) -> Result<(), HandlerError> {
        let remeshed = if self.saturated.is_some() {
            self.solve_saturated()?
        } else {
            self.solve_unit()?
        };
        if remeshed {
            self.unseen_remesh = true;
        }
        if self.keep_tick_snapshots && std::mem::take(&mut self.unseen_remesh) {
            let snapshots = (self.snapshot(), self.crack_snapshot());
            self.tick_snapshots.push(snapshots);
        }
        Ok(())
    }

    fn exceedances(&self, out: &mut Vec<Exceedance>) {
        crate::kernel::scan_exceedances(self.unit.len(), out, |k| self.tip_state(k));
    }

    fn exceedance_of(&self, element: ElementId) -> Option<Exceedance> {
        crate::kernel::exceedance_from(element, self.unit.len(), |k| self.tip_state(k))
    }

    fn redraw_threshold(&self, _element: ElementId, _rng: &mut Pcg64) -> Option<f64> {
        Some(self.setup.rule.tensile_strength)
    }

    fn rupture(
        &mut self,
        element: ElementId,
        new_threshold: Option<f64>,
    ) -> Result<RuptureOutcome, HandlerError> {
        let fault = |what| HandlerError::Element { element, what };
        let k = usize::try_from(element)
            .ok()
            .filter(|&k| k < self.unit.len())
            .ok_or(fault(ElementFault::NoSuch {
                element: "tip",
                model: MODEL,
                count: self.unit.len(),
            }))?;
        let f_t = self.setup.rule.tensile_strength;
        if new_threshold != Some(f_t) {
            return Err(fault(ElementFault::NewThreshold {
                law: format!("a tip keeps its threshold f_t = {f_t}"),
                given: new_threshold,
            }));
        }
        let p = self.tip_point(k);
        let d = self.unit[k].advance;
        let q = [
            p[0] + self.setup.delta_s * d[0],
            p[1] + self.setup.delta_s * d[1],
        ];
        let symmetry = self.setup.hydraulic.map_or([false; 4], |h| h.symmetry);
        let [bottom, right, top, left] = tip_margins(self.setup.rule.ring_radius, symmetry);
        let dom = &self.setup.domain;
        let inside =
            q[0] > left && q[1] > bottom && q[0] < dom.width - right && q[1] < dom.height - top;
        self.advances[k] += 1;
        if let Some(sat) = &mut self.saturated {
            sat.advances_in_step += 1;
        }
        if !inside {
            if !self.collapsed {
                tracing::info!(
                    tip = k,
                    x = q[0],
                    y = q[1],
                    "crack_path ends: the advance would bring the tip within its margin of the boundary (2 ring_radius, ring_radius from a symmetry side); it is not made"
                );
            }
            self.collapsed = true;
        } else {
            let sizing = &self.setup.sizing;
            if self.at_start[k] {
                self.stations.insert(0, subdivide_segment(q, p, sizing));
                self.crack.insert(0, q);
            } else {
                self.stations.push(subdivide_segment(p, q, sizing));
                self.crack.push(q);
            }
            if self.saturated.is_some() {
                let row = vec![
                    self.step as f64,
                    (self.path.len() + 1) as f64,
                    self.time,
                    k as f64,
                    q[0],
                    q[1],
                    self.unit[k].kink.to_degrees(),
                    self.pressure_at(self.mouth),
                    self.pressure_at(p),
                ];
                let mut row = row;
                if let Some(h) = self.hydraulic() {
                    row.extend([h.observed[0], h.observed[2]]);
                }
                if let Some(sat) = &mut self.saturated {
                    sat.tip_rows.push(row);
                }
            }
            self.path.push(Advance {
                tip: k,
                point: q,
                load: self.load,
                kink: self.unit[k].kink,
                step: self.step,
                time: self.time,
            });
            if self.path.len() >= self.setup.max_advances as usize && !self.collapsed {
                tracing::info!(
                    advances = self.path.len(),
                    "crack_path ends: crack_path.max_advances reached"
                );
                self.collapsed = true;
            }
        }
        Ok(RuptureOutcome {
            damage_after: self.advances[k],
            stiffness_after: if self.collapsed { 0.0 } else { 1.0 },
        })
    }

    fn is_collapsed(&self) -> bool {
        self.collapsed
    }

    fn observable_names(&self) -> Vec<String> {
        let mut names = vec!["crack_length".to_string(), "advances".to_string()];
        for k in 0..self.tip_count() {
            names.push(format!("tip{k}_x"));
            names.push(format!("tip{k}_y"));
        }
        if self.is_hydraulic() {
            names.extend(["crack_length_cohesive", "cmod", "mouth_pressure"].map(String::from));
            if self.setup.dynamic.is_some() {
                names.push("notch_pressure".to_string());
            }
        }
        names
    }

    fn observables(&self) -> Vec<f64> {
        let length: f64 = self
            .crack
            .windows(2)
            .map(|s| ((s[1][0] - s[0][0]).powi(2) + (s[1][1] - s[0][1]).powi(2)).sqrt())
            .sum();
        let mut out = vec![length, self.path.len() as f64];
        for k in 0..self.tip_count() {
            let p = self.tip_point(k);
            out.extend([p[0], p[1]]);
        }
        if let Some(h) = self.hydraulic() {
            let [cmod, p, l] = h.observed;
            out.extend([l, cmod, p]);
            if self.setup.dynamic.is_some() {
                out.push(self.pressure_at(self.notch_tip()));
            }
        }
        out
    }

    fn state_digest(&self) -> u64 {
        let mut d = Fnv64::new();
        d.u64(self.crack.len() as u64).f64(self.load);
        for p in &self.crack {
            d.f64(p[0]).f64(p[1]);
        }
        d.bytes(&[u8::from(self.collapsed)]);
        if let Some(trial) = self.saturated.as_ref().and_then(|s| s.trial.as_ref()) {
            d.f64(self.time);
            for x in trial.u.iter().flatten().chain(&trial.p) {
                d.f64(*x);
            }
        }
        if let Some(h) = self.hydraulic() {
            for x in h.start_history.iter().chain(&h.trial_history) {
                d.f64(*x);
            }
            if let Some(t) = &h.dyn_trial {
                for x in t.v.iter().chain(&t.a).flatten() {
                    d.f64(*x);
                }
            }
        }
        d.finish()
    }
}

/// The side conditions of the saturated model: the far field per unit
/// load as tractions σ·n on every side, the drained sides at their excess
/// pressure p̄ − p₀, the others impervious.
fn poro_boundary(setup: &SaturatedSetup, far_field: [f64; 3]) -> Boundary {
    let [sxx, syy, sxy] = far_field;
    let side = |k: usize, n: [f64; 2]| SideCondition {
        traction: [sxx * n[0] + sxy * n[1], sxy * n[0] + syy * n[1]],
        pressure: if setup.drained[k] {
            PressureCondition::Prescribed(setup.drained_pressure - setup.initial_pressure)
        } else {
            PressureCondition::Inflow(0.0)
        },
        ..SideCondition::FREE
    };
    Boundary {
        bottom: side(0, [0.0, -1.0]),
        right: side(1, [1.0, 0.0]),
        top: side(2, [0.0, 1.0]),
        left: side(3, [-1.0, 0.0]),
    }
}

/// The distance a tip must keep from each side (bottom, right, top, left):
/// 2 r_c (the tip ring inside the domain with a margin), r_c from a
/// symmetry side (the mirror plane is no free surface, the mirrored crack
/// beyond it is the model's own; the ring of radius r_c stays inside).
pub(super) fn tip_margins(ring_radius: f64, symmetry: [bool; 4]) -> [f64; 4] {
    symmetry.map(|s| if s { ring_radius } else { 2.0 * ring_radius })
}

/// The side conditions of the hydraulic model: those of [`poro_boundary`]
/// without tractions (the far field is the in-situ state, in equilibrium
/// with the outer boundary: module docs), the clamped sides at u = 0, the
/// symmetry sides at normal u = 0 (bottom, top: u_y; right, left: u_x),
/// impervious.
fn hydraulic_boundary(setup: &SaturatedSetup, hydraulic: &HydraulicSetup) -> Boundary {
    let mut b = poro_boundary(setup, [0.0; 3]);
    let sides = [&mut b.bottom, &mut b.right, &mut b.top, &mut b.left];
    for (k, side) in sides.into_iter().enumerate() {
        if hydraulic.clamped[k] {
            side.displacement = [Some(0.0), Some(0.0)];
        }
        if hydraulic.symmetry[k] {
            let normal = if k % 2 == 0 { 1 } else { 0 };
            side.displacement[normal] = Some(0.0);
            side.pressure = PressureCondition::Inflow(0.0);
        }
    }
    b
}

/// The initial cohesive history on `mesh`'s stations: the notch released
/// (w_max = 2 w_c: traction-free), intact (0) at the stations on the
/// notch's tips.
fn notch_history(mesh: &TriMesh, domain: &CrackedDomain, law: &CohesiveLaw) -> Vec<f64> {
    let tips: Vec<[f64; 2]> = domain
        .tip_vertices()
        .into_iter()
        .map(|i| domain.crack[i])
        .collect();
    let tol = 1e-9 * domain.width.max(domain.height);
    hydraulic::station_points(mesh)
        .into_iter()
        .map(|p| {
            let at_tip = tips.iter().any(|t| (p[0] - t[0]).hypot(p[1] - t[1]) <= tol);
            if at_tip {
                0.0
            } else {
                2.0 * law.critical_opening()
            }
        })
        .collect()
}

/// The stations of `mesh` with the history `w_max` (what [`hydraulic::carry_history`] reads).
fn stations_of(mesh: &TriMesh, w_max: &[f64]) -> Vec<CrackStation> {
    hydraulic::station_points(mesh)
        .into_iter()
        .zip(w_max)
        .enumerate()
        .map(|(i, (point, &w_max))| CrackStation {
            edge: i / 3,
            local: i % 3,
            point,
            arc_length: 0.0,
            opening: 0.0,
            slip: 0.0,
            pressure: 0.0,
            w_max,
        })
        .collect()
}

/// The dry model's supports as raw DOFs: u at the corner (0, 0), u_y at (W, 0).
fn point_supports(mesh: &TriMesh, width: f64) -> Vec<usize> {
    let at = |x: [f64; 2]| {
        (0..mesh.corner_count)
            .min_by(|&a, &b| {
                let d = |n: usize| {
                    (mesh.nodes[n][0] - x[0]).powi(2) + (mesh.nodes[n][1] - x[1]).powi(2)
                };
                d(a).total_cmp(&d(b))
            })
            .expect("a mesh has nodes")
    };
    let (o, r) = (at([0.0, 0.0]), at([width, 0.0]));
    vec![2 * o, 2 * o + 1, 2 * r + 1]
}

/// The fluid content of `state` on `sys`'s mesh: (Σ Qᵀu = α ∫ ∇·u, Σ S p = ∫ p/M).
pub fn fluid_content(sys: &PoroSystem, state: &PoroState) -> (f64, f64) {
    let u: Vec<f64> = state.u.iter().flatten().copied().collect();
    let mut qu = vec![0.0; state.p.len()];
    mul_t_add(sys.coupling(), &u, &mut qu);
    let mut sp = vec![0.0; state.p.len()];
    sys.storage().mul_vec(&state.p, &mut sp);
    (qu.iter().sum(), sp.iter().sum())
}

/// The u_y DOFs the edge velocity drives ([`HydraulicSetup::edge_velocity`]):
/// the top edge's nodes with x ≤ length at +1, the bottom edge's at −1.
fn edge_velocity_dofs(
    mesh: &TriMesh,
    domain: &CrackedDomain,
    v: &EdgeVelocity,
) -> Vec<(usize, f64)> {
    let eps = 1e-12 * domain.height.max(domain.width);
    mesh.nodes
        .iter()
        .enumerate()
        .filter(|(_, x)| x[0] <= v.length + eps)
        .filter_map(|(n, x)| {
            if (x[1] - domain.height).abs() <= eps {
                Some((2 * n + 1, 1.0))
            } else if x[1].abs() <= eps {
                Some((2 * n + 1, -1.0))
            } else {
                None
            }
        })
        .collect()
}

/// Why a state could not be carried to a new mesh.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StartTransferError {
    /// The interpolation failed.
    #[error(transparent)]
    Transfer(#[from] super::transfer::TransferError),
}

/// The start-of-step state of `old` on `new` (module docs): u by P2 and p by
/// P1 interpolation ([`Transfer`]), then p shifted by the constant
/// δ = (∫ p_old − ∫ p_new)/A that restores the storage content ∫ p/M
/// (1/M is uniform; nothing to restore for incompressible constituents).
pub fn transfer_start(
    old: &TriMesh,
    state: &PoroState,
    new: &TriMesh,
    material: &PoroMaterial,
) -> Result<PoroState, StartTransferError> {
    let mut moved = Transfer::new(old, new)?.state(state)?;
    restore_storage(old, &state.p, new, &mut moved.p, material);
    Ok(moved)
}

/// The dynamic start-of-step state of `old` on `new`: u, u̇, ü by P2 and p
/// by P1 ([`DynState::transfer`]), p shifted as in [`transfer_start`] (so u
/// and p are [`transfer_start`]'s).
pub fn transfer_dyn_start(
    old: &TriMesh,
    state: &DynState,
    new: &TriMesh,
    material: &PoroMaterial,
) -> Result<DynState, StartTransferError> {
    let mut moved = state.transfer(&Transfer::new(old, new)?)?;
    restore_storage(old, &state.p, new, &mut moved.p, material);
    Ok(moved)
}

/// Shift the transferred `new_p` by the constant δ = (∫ p_old − ∫ p_new)/A
/// that restores the storage content ∫ p/M (1/M uniform; nothing to do for
/// incompressible constituents).
fn restore_storage(
    old: &TriMesh,
    old_p: &[f64],
    new: &TriMesh,
    new_p: &mut [f64],
    material: &PoroMaterial,
) {
    if material.storage() > 0.0 {
        let integral = |mesh: &TriMesh, p: &[f64]| -> (f64, f64) {
            mesh.elements
                .iter()
                .enumerate()
                .map(|(e, el)| {
                    let a = mesh.triangle(e).area;
                    (a / 3.0 * (p[el[0]] + p[el[1]] + p[el[2]]), a)
                })
                .fold((0.0, 0.0), |(s, t), (x, a)| (s + x, t + a))
        };
        let (before, _) = integral(old, old_p);
        let (after, area) = integral(new, new_p);
        let delta = (before - after) / area;
        new_p.iter_mut().for_each(|p| *p += delta);
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::kernel::rng::{Stream, stream};
    use crate::kernel::{CascadeConfig, DriveMode, Kernel, TickRecord};

    /// A crack of half-length 1 at 45° to σ_yy in an 8 × 8 plate, Δs = 0.2.
    pub(in crate::solvers::crack_path) fn setup() -> CrackPathSetup {
        let d = [std::f64::consts::FRAC_1_SQRT_2; 2];
        let ring_radius = 0.05;
        CrackPathSetup {
            domain: CrackedDomain {
                width: 8.0,
                height: 8.0,
                crack: vec![
                    [4.0 - d[0], 4.0 - d[1]],
                    [4.0, 4.0],
                    [4.0 + d[0], 4.0 + d[1]],
                ],
            },
            far_field_per_load: [0.0, 1.0, 0.0],
            material: Material {
                shear: 0.4,
                nu: 0.25,
            },
            sizing: MeshSizing {
                h_tip: ring_radius / 8.0,
                h_crack: 0.05,
                h_far: 0.8,
                grading: 0.15,
                min_angle_deg: 25.0,
            },
            remesh: RemeshMode::Global,
            rule: TipRule {
                ring_radius,
                samples: 360,
                tensile_strength: 1.0,
            },
            delta_s: 0.2,
            max_advances: 6,
            saturated: None,
            hydraulic: None,
            dynamic: None,
        }
    }

    fn run() -> (Vec<TickRecord>, CrackPath) {
        let mut model = CrackPath::new(setup());
        let mut kernel = Kernel::new(
            CascadeConfig::default(),
            DriveMode::QuasistaticExtremal {
                dt: 1.0,
                max_ticks: Some(3),
            },
        );
        let mut rng = stream(1, Stream::Rupture);
        let mut ticks = Vec::new();
        kernel.run(&mut model, &mut rng, &mut ticks).unwrap();
        (ticks, model)
    }

    /// The cascade: the extremal drive brings the tips to f_t, the crack
    /// then runs at that load (load control: K grows with the length), both
    /// tips advancing in each iteration, the first segment kinked near
    /// Erdogan & Sih's −53.1° and the next ones turning towards the
    /// direction normal to the load; the path is point-symmetric about the
    /// centre, and two runs give identical ticks.
    #[test]
    fn inclined_crack_kinks_and_turns_normal_to_the_load() {
        let (ticks, model) = run();
        let (again, _) = run();
        assert_eq!(ticks, again, "deterministic");
        assert_eq!(ticks.len(), 1, "one drive tick, then the run ends");
        let t = &ticks[0];
        assert!(t.events.len() >= 6, "{} advances", t.events.len());
        assert_eq!(t.events.len(), model.path().len());
        assert!(t.iterations >= 3, "both tips advance in most iterations");
        assert!(model.is_collapsed());
        let path = model.path();
        let first = path.iter().find(|a| a.tip == 1).unwrap();
        let es = tip::erdogan_sih(1.0).to_degrees();
        assert!(
            (first.kink.to_degrees() - es).abs() < 3.0,
            "{} vs {es}",
            first.kink.to_degrees()
        );
        // Absolute direction of each end segment from the x axis: the first
        // at 45° − 53° ≈ −8°, the later ones closer to 0° (normal to σ_yy).
        let c = model.crack();
        let n = c.len();
        let angle = |p: [f64; 2], q: [f64; 2]| (q[1] - p[1]).atan2(q[0] - p[0]).to_degrees();
        let first_abs = angle(c[n - 4], c[n - 3]);
        let last_abs = angle(c[n - 2], c[n - 1]);
        assert!(
            last_abs.abs() < first_abs.abs(),
            "turns: {first_abs} then {last_abs}"
        );
        // Point symmetry: the k-th advance of tip 0 mirrors that of tip 1 through (4, 4).
        let of = |tip: usize| path.iter().filter(move |a| a.tip == tip).map(|a| a.point);
        for (a, b) in of(0).zip(of(1)) {
            assert!(
                (a[0] + b[0] - 8.0).abs() < 0.02 && (a[1] + b[1] - 8.0).abs() < 0.02,
                "{a:?} {b:?}"
            );
        }
        assert!(of(0).count() >= 2 && of(1).count() >= 2);
    }
    /// The crack's subdivision is fixed when a segment is made: after an
    /// advance of each tip (one at the polyline's start, one at its end) and
    /// the remesh, every crack edge of the old mesh is a crack edge of the
    /// new one with bit-identical end positions, on both faces (the plus and
    /// minus copies are distinct nodes there, apart from the old tips), and
    /// the old segment's edge keeps its segment (shifted by one when a
    /// segment was prepended).
    #[test]
    fn old_crack_stations_survive_a_remesh() {
        let mut model = CrackPath::new(setup());
        model.apply_drive(1.0, 1.0).unwrap();
        model.equilibrate().unwrap();
        let edges = |m: &CrackPath| -> Vec<(usize, [u64; 4], bool)> {
            let mesh = &m.solved.as_ref().unwrap().mesh;
            mesh.crack_edges
                .iter()
                .map(|e| {
                    let (a, b) = (mesh.nodes[e.plus[0]], mesh.nodes[e.plus[2]]);
                    assert_eq!(mesh.nodes[e.minus[0]], a);
                    assert_eq!(mesh.nodes[e.minus[2]], b);
                    let split = e.plus[1] != e.minus[1];
                    (e.segment, [a[0], a[1], b[0], b[1]].map(f64::to_bits), split)
                })
                .collect()
        };
        let before = edges(&model);
        let f_t = model.setup.rule.tensile_strength;
        model.rupture(0, Some(f_t)).unwrap();
        model.rupture(1, Some(f_t)).unwrap();
        model.equilibrate().unwrap();
        let after = edges(&model);
        assert_eq!(model.crack().len(), 5);
        assert!(after.len() > before.len());
        for (seg, ends, split) in &before {
            assert!(split);
            assert!(
                after.contains(&(seg + 1, *ends, true)),
                "old crack edge {ends:?} of segment {seg} is gone"
            );
        }
        // Old tips are now interior crack vertices: two copies each.
        let mesh = &model.solved.as_ref().unwrap().mesh;
        for old_tip in [model.setup.domain.crack[0], model.setup.domain.crack[2]] {
            let copies = (0..mesh.corner_count)
                .filter(|&n| mesh.nodes[n] == old_tip)
                .count();
            assert_eq!(copies, 2, "old tip {old_tip:?}");
        }
    }
}

/// The saturated model (module docs): its fluid balance through remeshings
/// and the energy of a remesh without advance.
#[cfg(test)]
mod saturated_tests {
    use super::*;
    use crate::kernel::rng::{Stream, stream};
    use crate::kernel::{CascadeConfig, DriveMode, Kernel, TickRecord};
    use crate::numerics::tri::mesh::generate_subdivided;
    use crate::solvers::SolverConfig;

    /// An edit of the built-in's configuration.
    type Edit = fn(&mut super::super::CrackPathConfig);

    /// The built-in `crack_path_saturated`'s configuration with `edit` applied.
    pub(super) fn config(
        edit: impl Fn(&mut super::super::CrackPathConfig),
    ) -> (super::super::CrackPathConfig, DriveMode) {
        let text = crate::scenario::builtin("crack_path_saturated").unwrap();
        let sc = crate::scenario::Scenario::from_toml(text, "built-in").unwrap();
        let SolverConfig::CrackPath(mut cfg) = sc.solver.clone() else {
            panic!("a crack-path scenario")
        };
        edit(&mut cfg);
        cfg.validate().unwrap();
        (cfg, sc.drive())
    }

    pub(super) fn run(
        cfg: &super::super::CrackPathConfig,
        drive: DriveMode,
    ) -> (Vec<TickRecord>, CrackPath) {
        let mut model = CrackPath::new(cfg.setup());
        let mut kernel = Kernel::new(CascadeConfig::default(), drive);
        let mut ticks = Vec::new();
        kernel
            .run(&mut model, &mut stream(1, Stream::Rupture), &mut ticks)
            .unwrap();
        (ticks, model)
    }

    /// Issue 23, verification 4 without the crack's flow (its faces are
    /// impervious here): the boundary inflow since t = 0 equals the change of
    /// the fluid content α ∫ ∇·u + ∫ p/M within 10⁻⁶ relative after every
    /// solve of a run with several remeshes inside one step, for
    /// incompressible constituents (1/M = 0, α = 1: the content is α ∫ ∇·u
    /// alone) and compressible ones (M = 10 GPa, α = 0.8: the storage shift
    /// of the transfer matters). Both sets drain through the boundary (the
    /// inflow is not zero) and re-solve after at least two remeshes inside a
    /// step (`max_advances` raised to 8).
    #[test]
    fn fluid_balance_holds_through_remeshings() {
        let sets: [(&str, Edit); 2] = [
            ("incompressible", |_| {}),
            ("compressible", |c| {
                let s = c.saturated.as_mut().unwrap();
                s.biot_modulus = Some(1e10);
                s.biot_coefficient = 0.8;
            }),
        ];
        for (name, edit) in sets {
            let (cfg, drive) = config(|c| {
                edit(c);
                c.max_advances = 8;
            });
            let (ticks, model) = run(&cfg, drive);
            let balance = model.fluid_balance();
            let advances: usize = ticks.iter().map(|t| t.events.len()).sum();
            assert!(advances >= 2, "{name}: {advances} advances");
            assert!(
                ticks.iter().any(|t| t.events.len() >= 2),
                "{name}: several advances inside one step"
            );
            // One solve per tick and one after each cascade iteration that
            // advanced, except the last (the run ends there).
            let resolves = balance.iter().filter(|b| b.advance > 0).count();
            assert_eq!(balance.len(), ticks.len() + resolves, "{name}");
            assert!(resolves >= 2, "{name}: {resolves} remeshes with a transfer");
            let worst = balance.iter().map(|b| b.imbalance).fold(0.0, f64::max);
            let last = balance.last().unwrap();
            eprintln!(
                "{name}: {} solves, worst imbalance {worst:.2e}, last {last:?}",
                balance.len()
            );
            assert!(
                last.inflow.abs() > 0.0 && last.volumetric.abs() > 0.0,
                "{name}"
            );
            if name == "compressible" {
                assert!(last.storage.abs() > 1e-3 * last.volumetric.abs(), "{name}");
            } else {
                assert_eq!(last.storage, 0.0);
            }
            for b in balance {
                assert!(b.imbalance < 1e-6, "{name}: {b:?}");
            }
        }
    }

    /// The built-in `name`'s crack-path configuration and drive, `sets` applied.
    pub(super) fn builtin_config(
        name: &str,
        sets: &[String],
    ) -> (super::super::CrackPathConfig, DriveMode) {
        let text = crate::scenario::builtin(name).unwrap();
        let sc = crate::scenario::Scenario::from_toml_with(text, name, sets).unwrap();
        let SolverConfig::CrackPath(cfg) = sc.solver.clone() else {
            panic!("a crack-path scenario")
        };
        cfg.validate().unwrap();
        (cfg, sc.drive())
    }

    /// The crack-path KGD (`crack_path_kgd`, `end_time`) against the cohesive
    /// FEM over the same window, both with the overrides `sets` (`key=value`
    /// of a key both have: under `crack_path.hydraulic.` and `cohesive.`):
    /// prints both per tick; returns the largest (|ΔL| in m, |CMOD ratio − 1|,
    /// |p ratio − 1|) over the ticks from `from`, the largest deviation of
    /// the path from the line y = 150 m, and the model.
    fn kgd_compare(end_time: f64, from: f64, sets: &[String]) -> ([f64; 3], f64, CrackPath) {
        let mut ours: Vec<String> = sets
            .iter()
            .map(|s| format!("crack_path.hydraulic.{s}"))
            .collect();
        ours.push(format!("drive.end_time={end_time}"));
        let (cfg, drive) = builtin_config("crack_path_kgd", &ours);
        let mut model = CrackPath::new(cfg.setup());
        let mut kernel = Kernel::new(CascadeConfig::default(), drive);
        let mut ticks = Vec::new();
        let ran = kernel.run(&mut model, &mut stream(1, Stream::Rupture), &mut ticks);
        for a in model.path() {
            eprintln!(
                "advance: step {} tip {} at ({:.4}, {:.4}), kink {:+.2}°",
                a.step,
                a.tip,
                a.point[0],
                a.point[1],
                a.kink.to_degrees()
            );
        }
        ran.unwrap();
        let names = model.observable_names();
        let at = |n: &str| names.iter().position(|x| x == n).unwrap();
        let (il, iw, ip) = (
            at("crack_length_cohesive"),
            at("cmod"),
            at("mouth_pressure"),
        );
        let theirs = super::super::hydraulic::tests::kgd_cohesive_reference(end_time, sets);
        assert_eq!(ticks.len(), theirs.len());
        let mut worst = [0.0f64; 3];
        for (t, b) in ticks.iter().zip(&theirs) {
            assert!((t.time - b[0]).abs() < 1e-9, "{} vs {b:?}", t.time);
            let o = &t.observables;
            let a = [o[il], o[iw], o[ip]];
            let d = [a[0] - b[1], a[1] / b[2] - 1.0, a[2] / b[3] - 1.0];
            eprintln!(
                "crack-path KGD t {:.1}: L {:.3} vs {:.3} ({:+.3} m), CMOD {:.4e} vs {:.4e} ({:+.4}), p {:.4e} vs {:.4e} ({:+.4}), {} advances",
                t.time,
                a[0],
                b[1],
                d[0],
                a[1],
                b[2],
                d[1],
                a[2],
                b[3],
                d[2],
                t.events.len()
            );
            if t.time >= from - 1e-9 {
                for i in 0..3 {
                    worst[i] = worst[i].max(d[i].abs());
                }
            }
        }
        let deviation = model
            .crack()
            .iter()
            .map(|p| (p[1] - 150.0).abs())
            .fold(0.0, f64::max);
        (worst, deviation, model)
    }

    /// Issue 23 verification 4 in the hydraulic handler: at every solve of
    /// a short `crack_path_kgd` (several remeshes with a transfer and the
    /// history carried), the step's volumes on the solve's mesh balance
    /// (injected plus drained inflow = crack volume change, α ∫ ∇·Δu and the
    /// storage change) and, on the crack's stations, injected = crack
    /// volume change + leak-off; and all fluid in since t = 0 equals the
    /// current content crack volume + α ∫ ∇·u + ∫ p/M, each within 10⁻⁶ of
    /// the largest term (the issue's bound; the identities are exact in the
    /// discrete system and the transfer, so only round-off remains).
    /// Measured on a 16 m square, 3 ticks, 6 advances, 3 re-solves after a
    /// remesh: worst 2.1·10⁻¹⁴ (step), 2.1·10⁻¹⁴ (crack stations),
    /// 1.4·10⁻¹⁴ (run).
    #[test]
    #[ignore = "about 15 s in release"]
    fn hydraulic_fluid_balance_holds_through_remeshings() {
        hydraulic_balance_in_a_small_square(0.6, 2);
    }

    /// The same as [`hydraulic_fluid_balance_holds_through_remeshings`] for
    /// the first tick only (two advances, one re-solve after a remesh; a
    /// few seconds in debug), in the default suite.
    #[test]
    fn hydraulic_fluid_balance_smoke() {
        hydraulic_balance_in_a_small_square(0.2, 1);
    }

    /// Runs `crack_path_kgd_smoke` in a 16 m square (the KGD's loading, a
    /// smaller domain) to `end_time` and checks the three balances of
    /// [`hydraulic_fluid_balance_holds_through_remeshings`] after every
    /// solve, with at least `min_resolves` re-solves after a remesh.
    fn hydraulic_balance_in_a_small_square(end_time: f64, min_resolves: usize) {
        let sets: Vec<String> = [
            "crack_path.width=16.0".to_string(),
            "crack_path.height=16.0".to_string(),
            "crack_path.notch.x=8.0".to_string(),
            "crack_path.notch.y=8.0".to_string(),
            "crack_path.mesh.h_far=2.0".to_string(),
            format!("drive.end_time={end_time}"),
        ]
        .to_vec();
        let (cfg, drive) = builtin_config("crack_path_kgd_smoke", &sets);
        let (ticks, model) = run(&cfg, drive);
        let balance = model.hydraulic_balance();
        let advances: usize = ticks.iter().map(|t| t.events.len()).sum();
        let resolves = balance.iter().filter(|b| b.advance > 0).count();
        eprintln!(
            "{} ticks, {advances} advances, {} solves, {resolves} after a remesh",
            ticks.len(),
            balance.len()
        );
        assert!(
            resolves >= min_resolves,
            "{resolves} remeshes with a transfer"
        );
        let (mut worst_step, mut worst_crack, mut worst_run) = (0.0f64, 0.0f64, 0.0f64);
        for b in balance {
            worst_step = worst_step.max(b.step_balance.imbalance());
            worst_crack = worst_crack.max(b.step_balance.crack_imbalance());
            worst_run = worst_run.max(b.imbalance);
            assert!(b.step_balance.imbalance() < 1e-6, "{b:?}");
            assert!(b.step_balance.crack_imbalance() < 1e-6, "{b:?}");
            assert!(b.imbalance < 1e-6, "{b:?}");
        }
        let last = balance.last().unwrap();
        eprintln!(
            "worst imbalance: step {worst_step:.2e}, crack stations {worst_crack:.2e}, run {worst_run:.2e}; last {last:?}"
        );
        assert!(last.crack_volume > 0.5 * last.injected, "{last:?}");
    }

    /// Issue 23 verification 1, the first second: `crack_path_kgd` against
    /// the cohesive FEM's `kgd_cohesive_smoke` over the same window (as
    /// `hydraulic::kgd_fixed_path_smoke` does for the fixed path). Measured
    /// (t = 0.2 … 1 s, the advance normal to σ₁ at the tip): |ΔL| ≤ 0.100 m,
    /// CMOD within 2.16 %, p_mouth within 1.57 % (the largest at t = 0.4 s,
    /// the start-up the 6 s case leaves out), the path within 1.43·10⁻³ m
    /// of y = 150 m. Bounds: L within
    /// [`KGD_LENGTH_TOLERANCE`], CMOD and p within 3 % (the issue's 2 % holds
    /// from t = 0.6 s), the deviation within Δs/10.
    #[test]
    #[ignore = "about a minute in release"]
    fn kgd_smoke_matches_the_cohesive_fem() {
        let ([l, w, p], dev, _) = kgd_compare(1.0, 0.2, &[]);
        eprintln!("worst: L {l:.3} m, CMOD {w:.4}, p {p:.4}, deviation {dev:.2e} m");
        assert!(l < KGD_LENGTH_TOLERANCE, "L: {l}");
        assert!(w < 0.03 && p < 0.03, "CMOD {w}, p {p}");
        assert!(dev < 0.2 / 10.0, "deviation {dev}");
    }

    /// Verification 1 off the built-in parameter set: twice the fracture
    /// energy (G_f = 40 J/m²: a longer process zone) and ten times the
    /// viscosity (μ = 10⁻² Pa s: more of the injection pressure lost in the
    /// crack flow), the first second in both solvers: L within
    /// [`KGD_LENGTH_TOLERANCE`], CMOD and p within the issue's 2 %, the path
    /// straight (deviation below Δs/10). Measured: |ΔL| ≤ 0.027 m, CMOD
    /// within 1.82 %, p within 1.44 %, deviation 6.9·10⁻⁴ m.
    #[test]
    #[ignore = "about a minute in release"]
    fn kgd_smoke_matches_the_cohesive_fem_off_the_builtin_set() {
        let sets = [
            "law.fracture_energy=40.0".to_string(),
            "viscosity=1.0e-2".to_string(),
        ];
        let ([l, w, p], dev, _) = kgd_compare(1.0, 0.2, &sets);
        eprintln!("worst: L {l:.3} m, CMOD {w:.4}, p {p:.4}, deviation {dev:.2e} m");
        assert!(l < KGD_LENGTH_TOLERANCE, "L: {l}");
        assert!(w < 0.02 && p < 0.02, "CMOD {w}, p {p}");
        assert!(dev < 0.2 / 10.0, "deviation {dev}");
    }

    /// The half model `crack_path_kgd_half_smoke` against the full
    /// `crack_path_kgd_smoke`, both with the overrides of `sets` (the half's
    /// keys; the full's `width` twice the half's, its notch at the half's
    /// left side, a centre notch twice as long): per tick the largest
    /// |CMOD ratio − 1|, |p_mouth ratio − 1| and |ΔL| (m), the L of the half
    /// the one wing's cohesive front, the full's the mean of its two
    /// (`crack_length_cohesive`, the same quantity by symmetry); the
    /// largest deviation of the half's path from y = y_notch; and checks
    /// that the half's tip advances at the ticks of the full's right tip
    /// (tip 1, from the notch's end at larger x) to the same points, and
    /// the half's fluid balance (issue 23 verification 4) at every solve.
    fn half_against_full(half_sets: &[String], full_sets: &[String]) -> [f64; 4] {
        let (hcfg, hdrive) = builtin_config("crack_path_kgd_half_smoke", half_sets);
        let (fcfg, fdrive) = builtin_config("crack_path_kgd_smoke", full_sets);
        assert_eq!(
            fcfg.width,
            2.0 * hcfg.width,
            "the full domain mirrors the half"
        );
        let (x0, y0) = (fcfg.notch.x, hcfg.notch.y);
        let (hticks, half) = run(&hcfg, hdrive);
        let (fticks, full) = run(&fcfg, fdrive);
        assert_eq!(hticks.len(), fticks.len());
        let at = |m: &CrackPath, n: &str| m.observable_names().iter().position(|x| x == n).unwrap();
        let ids = |m: &CrackPath| {
            [
                at(m, "cmod"),
                at(m, "mouth_pressure"),
                at(m, "crack_length_cohesive"),
            ]
        };
        let (hi, fi) = (ids(&half), ids(&full));
        let mut worst = [0.0f64; 4];
        for (h, f) in hticks.iter().zip(&fticks) {
            assert!((h.time - f.time).abs() < 1e-9);
            let a = hi.map(|i| h.observables[i]);
            let b = fi.map(|i| f.observables[i]);
            let d = [a[0] / b[0] - 1.0, a[1] / b[1] - 1.0, a[2] - b[2]];
            eprintln!(
                "half vs full t {:.1}: CMOD {:.6e} vs {:.6e} ({:+.3e}), p {:.6e} vs {:.6e} ({:+.3e}), L {:.5} vs {:.5} ({:+.2e} m), advances {} vs {}",
                h.time,
                a[0],
                b[0],
                d[0],
                a[1],
                b[1],
                d[1],
                a[2],
                b[2],
                d[2],
                h.events.len(),
                f.events.len()
            );
            for k in 0..3 {
                worst[k] = worst[k].max(d[k].abs());
            }
        }
        let right: Vec<&Advance> = full.path().iter().filter(|a| a.tip == 1).collect();
        assert_eq!(
            half.path().len(),
            right.len(),
            "one advance per right-tip advance"
        );
        for (a, b) in half.path().iter().zip(&right) {
            assert_eq!(a.step, b.step, "the same tick: {a:?} vs {b:?}");
            let gap = (a.point[0] + x0 - b.point[0]).hypot(a.point[1] - b.point[1]);
            eprintln!(
                "advance at tick {}: half ({:.6}, {:.6}) + {x0} vs full ({:.6}, {:.6}): {gap:.2e} m",
                a.step, a.point[0], a.point[1], b.point[0], b.point[1]
            );
            assert!(gap < hcfg.delta_s / 10.0, "{a:?} vs {b:?}");
        }
        // The mouth on the symmetry side: its two face copies both at u_x = 0,
        // opened by u_y (the mouth notch's edge is the mesh's first crack edge).
        let solved = half.solved.as_ref().unwrap();
        let first = solved.mesh.crack_edges[0];
        let (plus, minus) = (first.plus[0], first.minus[0]);
        assert_ne!(plus, minus, "two face copies of the mouth node");
        assert_eq!(solved.mesh.nodes[plus], [0.0, y0]);
        assert_eq!([solved.u[plus][0], solved.u[minus][0]], [0.0, 0.0]);
        assert!(
            solved.u[plus][1] - solved.u[minus][1] > 0.0,
            "the mouth opens"
        );
        worst[3] = half
            .crack()
            .iter()
            .map(|p| (p[1] - y0).abs())
            .fold(0.0, f64::max);
        for b in half.hydraulic_balance() {
            assert!(b.step_balance.imbalance() < 1e-6, "{b:?}");
            assert!(b.step_balance.crack_imbalance() < 1e-6, "{b:?}");
            assert!(b.imbalance < 1e-6, "{b:?}");
        }
        let balance = half.hydraulic_balance();
        eprintln!(
            "half: {} solves, {} after a remesh, worst run imbalance {:.2e}",
            balance.len(),
            balance.iter().filter(|b| b.advance > 0).count(),
            balance.iter().map(|b| b.imbalance).fold(0.0, f64::max)
        );
        eprintln!(
            "worst: CMOD {:.3e}, p {:.3e}, L {:.2e} m, half's path deviation {:.2e} m",
            worst[0], worst[1], worst[2], worst[3]
        );
        worst
    }

    /// Issue 23, the symmetry side: `crack_path_kgd_half_smoke` against
    /// `crack_path_kgd_smoke` over their second, tick by tick
    /// ([`half_against_full`]). Measured (t = 0.2 … 1 s): CMOD within
    /// 0.072 %, p_mouth within 0.048 %, |ΔL| ≤ 1.2·10⁻⁴ m, the four
    /// advances at the right tip's ticks within 7.3·10⁻⁴ m of its points,
    /// the half's path within 4.8·10⁻⁴ m of y = 150 m, the fluid balance
    /// within 1.3·10⁻¹⁴. Bounds ([`assert_half_matches_full`]).
    #[test]
    #[ignore = "about 25 s in release"]
    fn kgd_half_model_matches_the_full_smoke() {
        assert_half_matches_full(half_against_full(&[], &[]));
    }

    /// The bounds of the half model against the full one. Both are mesh
    /// solutions of the same problem on different unstructured meshes of
    /// the same size field, and the full smoke agrees with the cohesive FEM
    /// (another discretization) to about 2 % (verification 1): CMOD and
    /// p_mouth within half of that, 1 %. The cohesive front lies on the
    /// stations of the same subdivision of the same Δs segments in both,
    /// interpolated between them, so L agrees to a fraction of their spacing
    /// h_crack/2: within h_crack/10 = 0.01 m. The path straight as in
    /// verification 1 (deviation below Δs/10; the advance points are
    /// checked to that in [`half_against_full`]).
    fn assert_half_matches_full([w, p, l, dev]: [f64; 4]) {
        assert!(w < 0.01 && p < 0.01, "CMOD {w}, p {p}");
        assert!(l < 0.1 / 10.0, "L {l}");
        assert!(dev < 0.2 / 10.0, "deviation {dev}");
    }

    /// The same as [`kgd_half_model_matches_the_full_smoke`] in a 16 m
    /// square (the half 8 m × 16 m, `h_far` = 2 m) for the first
    /// and second ticks (one advance per tip each), in the default suite.
    /// Measured: CMOD within 0.056 %, p_mouth within 0.54 % (t = 0.4 s),
    /// |ΔL| ≤ 5.5·10⁻⁵ m, the advances within 1.7·10⁻³ m of the right
    /// tip's, the path within 9.1·10⁻⁴ m of y = 8 m; bounds
    /// [`assert_half_matches_full`].
    #[test]
    fn kgd_half_model_matches_the_full_model_small() {
        let common = [
            "crack_path.height=16.0",
            "crack_path.mesh.h_far=2.0",
            "drive.end_time=0.4",
        ];
        let mut half: Vec<String> = common.map(String::from).to_vec();
        half.extend(["crack_path.width=8.0", "crack_path.notch.y=8.0"].map(String::from));
        let mut full: Vec<String> = common.map(String::from).to_vec();
        full.extend(
            [
                "crack_path.width=16.0",
                "crack_path.notch.x=8.0",
                "crack_path.notch.y=8.0",
            ]
            .map(String::from),
        );
        assert_half_matches_full(half_against_full(&half, &full));
    }

    /// One run of the reorientation case of
    /// [`hydraulic_fracture_turns_towards_sigma_h`]: the wings' polylines
    /// (from the notch's tips) and the first advance's kink per wing.
    fn reorientation_run(contrast: f64, refine: bool) -> ([Vec<[f64; 2]>; 2], [f64; 2]) {
        let mut sets: Vec<String> = [
            "crack_path.width=16.0",
            "crack_path.height=16.0",
            "crack_path.notch.x=8.0",
            "crack_path.notch.y=8.0",
            "crack_path.notch.angle_deg=45.0",
            "crack_path.mesh.h_far=2.0",
            "crack_path.sigma_h=-1.0e6",
            "drive.end_time=2.0",
        ]
        .map(String::from)
        .to_vec();
        sets.push(format!("crack_path.sigma_H={}", -1.0e6 - contrast));
        if refine {
            for s in [
                "crack_path.delta_s=0.1",
                "crack_path.mesh.h_tip=0.025",
                "crack_path.mesh.h_crack=0.05",
            ] {
                sets.push(s.to_string());
            }
        }
        let (cfg, drive) = builtin_config("crack_path_kgd_smoke", &sets);
        let (_, model) = run(&cfg, drive);
        let c = 0.4 * std::f64::consts::FRAC_1_SQRT_2;
        let mut wings = [vec![[8.0 - c, 8.0 - c]], vec![[8.0 + c, 8.0 + c]]];
        let mut first = [f64::NAN; 2];
        for a in model.path() {
            if wings[a.tip].len() == 1 {
                first[a.tip] = a.kink;
            }
            wings[a.tip].push(a.point);
        }
        (wings, first)
    }

    /// The distance from `q` to the polyline `p`.
    fn distance_to_polyline(q: [f64; 2], p: &[[f64; 2]]) -> f64 {
        p.windows(2)
            .map(|w| {
                let (a, b) = (w[0], w[1]);
                let ab = [b[0] - a[0], b[1] - a[1]];
                let t = (((q[0] - a[0]) * ab[0] + (q[1] - a[1]) * ab[1])
                    / (ab[0] * ab[0] + ab[1] * ab[1]))
                    .clamp(0.0, 1.0);
                (q[0] - a[0] - t * ab[0]).hypot(q[1] - a[1] - t * ab[1])
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// Issue 23 verification 3, reorientation: a hydraulic fracture from a
    /// centre notch of 0.8 m at 45° to σ_H (along x) in a 16 m square
    /// (`crack_path_kgd_smoke`'s medium and injection, 2 s), σ_h = −1 MPa
    /// and σ_H = σ_h − Δσ for the contrasts Δσ = 0.5, 1, 2 MPa:
    /// * it turns towards σ_H: every wing's first advance kinks towards the x
    ///   axis (negative for the notch at +45°) and its last segment runs
    ///   within 5° of x;
    /// * faster for a larger contrast: the first kinks grow and the wings'
    ///   offsets from the notch's centre line y = 8 m shrink with Δσ;
    /// * the path converges: Δs and h (h_tip, h_crack) halved at Δσ = 1 MPa,
    ///   every point of either path within 2 % of the crack length of the
    ///   other path.
    ///
    /// Measured: first kinks −29.3°, −36.3°, −40.3° (mean of the wings), last
    /// segments within 2.8°, 1.9°, 3.6° of x, final offsets 0.48, 0.32,
    /// 0.24 m (upper wing), the refined path within 0.011 m = 0.31 % of the
    /// 3.6 m crack.
    #[test]
    #[ignore = "2–4 minutes in release"]
    fn hydraulic_fracture_turns_towards_sigma_h() {
        let mut kinks = Vec::new();
        let mut offsets = Vec::new();
        let mut base = None;
        for contrast in [0.5e6, 1.0e6, 2.0e6] {
            let (wings, first) = reorientation_run(contrast, false);
            for (w, k) in wings.iter().zip(first) {
                let n = w.len();
                assert!(n >= 4, "Δσ {contrast}: {w:?}");
                let (a, b) = (w[n - 2], w[n - 1]);
                let heading = (b[1] - a[1]).atan2(b[0] - a[0]).to_degrees();
                let from_x = heading.abs().min(180.0 - heading.abs());
                eprintln!(
                    "Δσ {contrast:e}: first kink {:+.2}°, last heading {from_x:.2}° from x, tip ({:.3}, {:.3})",
                    k.to_degrees(),
                    b[0],
                    b[1]
                );
                assert!(k < 0.0, "Δσ {contrast}: first kink {k}");
                assert!(from_x < 5.0, "Δσ {contrast}: heading {heading}");
            }
            kinks.push(-0.5 * (first[0] + first[1]));
            offsets.push(wings[1].last().unwrap()[1] - 8.0);
            if contrast == 1.0e6 {
                base = Some(wings);
            }
        }
        eprintln!("first kinks (mean, rad) {kinks:?}, upper wing offsets (m) {offsets:?}");
        assert!(kinks[0] < kinks[1] && kinks[1] < kinks[2], "{kinks:?}");
        assert!(
            offsets[0] > offsets[1] && offsets[1] > offsets[2],
            "{offsets:?}"
        );
        let base = base.unwrap();
        let (fine, _) = reorientation_run(1.0e6, true);
        let length = |p: &[[f64; 2]]| {
            p.windows(2)
                .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
                .sum::<f64>()
        };
        let crack = 0.8 + length(&base[0]) + length(&base[1]);
        let mut worst = 0.0f64;
        for (a, b) in base.iter().zip(&fine) {
            for q in &a[1..] {
                worst = worst.max(distance_to_polyline(*q, b));
            }
            for q in &b[1..] {
                worst = worst.max(distance_to_polyline(*q, a));
            }
        }
        eprintln!(
            "refined path: max distance {worst:.4} m = {:.2} % of the crack length {crack:.3} m",
            100.0 * worst / crack
        );
        assert!(worst < 0.02 * crack, "{worst} of {crack}");
    }

    /// Issue 23 verification 1: 6 s of `crack_path_kgd` against the
    /// cohesive FEM's `kgd_cohesive_smoke`; from t = 1 s: the issue's 2 % for
    /// CMOD and p_mouth, L within [`KGD_LENGTH_TOLERANCE`], the path
    /// straight (deviation below Δs/10). Measured (97 s in release): CMOD
    /// +0.54 … +0.98 %, p +0.87 … +1.37 %, |ΔL| ≤ 0.100 m, the deviation
    /// 1.94·10⁻³ m (15 advances per tip, kinks within 0.25°;
    /// docs/validation-crack-path.md).
    #[test]
    #[ignore = "minutes in the test profile"]
    fn kgd_matches_the_cohesive_fem() {
        let ([l, w, p], dev, _) = kgd_compare(6.0, 1.0, &[]);
        eprintln!("worst: L {l:.3} m, CMOD {w:.4}, p {p:.4}, deviation {dev:.2e} m");
        assert!(l < KGD_LENGTH_TOLERANCE, "L: {l}");
        assert!(w < 0.02 && p < 0.02, "CMOD {w}, p {p}");
        assert!(dev < 0.2 / 10.0, "deviation {dev}");
    }

    /// L is quantized on both sides: the cohesive FEM's by its 0.1 m node
    /// spacing, ours by the station spacing (half a crack edge, h_crack =
    /// 0.1 m: 0.05 m), so |ΔL| ≤ 0.1 + 0.05 m (the fixed-path test's bound
    /// with our spacing).
    const KGD_LENGTH_TOLERANCE: f64 = 0.1 + 0.05;

    /// Issue 23, verification 5 inside the handler: the state of a run after
    /// its advances, moved to a second mesh of the same crack (other sizes,
    /// the crack's stations and the boundary vertices kept, as the handler
    /// remeshes) by [`transfer_start`] and re-solved at the same step, has
    /// Biot's free energy ½uᵀKu + ½pᵀSp within 10⁻³ of the first mesh's
    /// solve, for both constituent sets. The transfer keeps the fluid
    /// content to 10⁻¹², where the controls do not (by at least 10³ times
    /// more): a plain P1 interpolation of p (compressible set) and a new
    /// mesh whose boundary does not refine the old one.
    #[test]
    fn remeshing_without_advance_keeps_the_energy_in_the_handler() {
        let sets: [Edit; 2] = [
            |_| {},
            |c| {
                let s = c.saturated.as_mut().unwrap();
                s.biot_modulus = Some(1e10);
                s.biot_coefficient = 0.8;
            },
        ];
        for edit in sets {
            let (cfg, drive) = config(edit);
            let (_, model) = run(&cfg, drive);
            let sat = model.saturated.as_ref().unwrap();
            let (mesh_a, start) = sat.start.as_ref().unwrap();
            let setup = sat.setup;
            // Re-solve the last step on A = the step's start mesh, then on B.
            let boundary = poro_boundary(&setup, model.setup.far_field_per_load);
            let solve = |mesh: &TriMesh, state: &PoroState| {
                let supports = point_supports(mesh, model.setup.domain.width);
                let mut sys =
                    PoroSystem::with_supports(mesh, setup.material, &boundary, &supports).unwrap();
                sys.set_traction_scale(model.load);
                let next = sys.step(state, sat.dt).unwrap();
                sys.energy(&next)
            };
            let domain = CrackedDomain {
                crack: model.crack.clone(),
                ..model.setup.domain.clone()
            };
            let mut sizing = model.setup.sizing;
            sizing.h_far *= 0.8;
            sizing.grading *= 0.9;
            let mesh_a_now = generate_subdivided(
                &domain,
                &model.stations,
                &mesh_a.boundary_vertices(),
                &model.setup.sizing,
            )
            .unwrap();
            let mesh_b = generate_subdivided(
                &domain,
                &model.stations,
                &mesh_a_now.boundary_vertices(),
                &sizing,
            )
            .unwrap();
            assert_ne!(mesh_a_now.nodes.len(), mesh_b.nodes.len());
            let on_a = transfer_start(mesh_a, start, &mesh_a_now, &setup.material).unwrap();
            let on_b = transfer_start(&mesh_a_now, &on_a, &mesh_b, &setup.material).unwrap();
            // The content Z = α ∫ ∇·u + ∫ p/M is kept by the transfer (module
            // docs); the controls: a plain interpolation of p changes ∫ p/M,
            // and a new boundary that does not refine the old one changes α ∫ ∇·u.
            let content = |mesh: &TriMesh, state: &PoroState| {
                let supports = point_supports(mesh, model.setup.domain.width);
                let sys =
                    PoroSystem::with_supports(mesh, setup.material, &boundary, &supports).unwrap();
                fluid_content(&sys, state)
            };
            let (za, sa) = content(&mesh_a_now, &on_a);
            let (zb, sb) = content(&mesh_b, &on_b);
            let scale = za.abs().max(sa.abs());
            let kept = ((za + sa) - (zb + sb)).abs() / scale;
            let plain = Transfer::new(&mesh_a_now, &mesh_b)
                .unwrap()
                .state(&on_a)
                .unwrap();
            let (_, s_plain) = content(&mesh_b, &plain);
            let unnested = generate_subdivided(&domain, &model.stations, &[], &sizing).unwrap();
            let moved = transfer_start(&mesh_a_now, &on_a, &unnested, &setup.material).unwrap();
            let (z_unnested, _) = content(&unnested, &moved);
            let (d_storage, d_boundary) = (
                (s_plain - sa).abs() / scale,
                (z_unnested - za).abs() / scale,
            );
            eprintln!(
                "content kept to {kept:.1e}; controls: plain p {d_storage:.1e}, boundary not nested {d_boundary:.1e}"
            );
            assert!(kept < 1e-12, "{kept}");
            assert!(d_boundary > 1e3 * kept.max(1e-16), "{d_boundary}");
            if setup.material.storage() > 0.0 {
                assert!(d_storage > 1e3 * kept.max(1e-16), "{d_storage}");
            }
            let (e_a, e_b) = (solve(&mesh_a_now, &on_a), solve(&mesh_b, &on_b));
            let change = (e_b - e_a).abs() / e_a.abs();
            eprintln!(
                "energy {e_a:.6e} -> {e_b:.6e}: {change:.2e} ({} -> {} elements)",
                mesh_a_now.elements.len(),
                mesh_b.elements.len()
            );
            assert!(change < 1e-3, "{change}");
        }
    }
}

/// The path table of docs/validation-crack-path.md: the 45° crack of
/// `tests::setup` run until a tip nears the boundary (`--ignored --nocapture`).
#[cfg(test)]
#[test]
#[ignore = "prints the path table of docs/validation-crack-path.md (about 40 remeshes)"]
fn path_table() {
    use crate::kernel::rng::{Stream, stream};
    use crate::kernel::{CascadeConfig, DriveMode, Kernel};
    let mut setup = tests::setup();
    setup.max_advances = 200;
    let mut model = CrackPath::new(setup);
    let mut kernel = Kernel::new(
        CascadeConfig::default(),
        DriveMode::QuasistaticExtremal {
            dt: 1.0,
            max_ticks: Some(3),
        },
    );
    let mut ticks = Vec::new();
    kernel
        .run(&mut model, &mut stream(1, Stream::Rupture), &mut ticks)
        .unwrap();
    println!("| advance | tip | x | y | kink from the previous segment | load |");
    println!("|---|---|---|---|---|---|");
    for (i, a) in model.path().iter().enumerate() {
        println!(
            "| {} | {} | {:.3} | {:.3} | {:+.1}° | {:.4} |",
            i + 1,
            a.tip,
            a.point[0],
            a.point[1],
            a.kink.to_degrees(),
            a.load
        );
    }
}

/// Issue 23, verification 6 in the handler: the paper's two dynamic cases
/// (§4, Fig. 15) with advance and remeshing (`analysis = "dynamic"`),
/// against the fixed-path runs of `hydraulic::tests::dynamic_case`.
#[cfg(test)]
mod dynamic_tests {
    use super::*;
    use crate::kernel::TickRecord;
    use crate::solvers::cohesive::config::Analysis;
    use crate::solvers::crack_path::hydraulic::tests::{
        DynCase, DynRow, advance_jumps, dominant_frequency, dynamic_case,
    };

    /// The built-in `name` with `edit` applied, run through the kernel.
    fn run(
        name: &str,
        edit: impl Fn(&mut super::super::CrackPathConfig),
    ) -> (Vec<TickRecord>, CrackPath) {
        run_with(name, &[], edit)
    }

    /// [`run`] with `key=value` overrides `sets` applied first.
    fn run_with(
        name: &str,
        sets: &[String],
        edit: impl Fn(&mut super::super::CrackPathConfig),
    ) -> (Vec<TickRecord>, CrackPath) {
        let (mut cfg, drive) = super::saturated_tests::builtin_config(name, sets);
        edit(&mut cfg);
        cfg.validate().unwrap();
        super::saturated_tests::run(&cfg, drive)
    }

    /// Per tick (t, L, p_mouth, p_notch) as the fixed-path rows, the
    /// pressures in excess of p₀ = 0.
    fn rows(ticks: &[TickRecord], model: &CrackPath) -> Vec<DynRow> {
        let names = model.observable_names();
        let at = |n: &str| names.iter().position(|m| m == n).unwrap();
        let (l, pm, pn) = (
            at("crack_length_cohesive"),
            at("mouth_pressure"),
            at("notch_pressure"),
        );
        ticks
            .iter()
            .map(|t| {
                [
                    t.time,
                    t.observables[l],
                    t.observables[pm],
                    t.observables[pn],
                ]
            })
            .collect()
    }

    /// The fluid balance of every solve (10⁻⁶; module docs): the step's on
    /// its mesh and the run's through the remeshings. Returns the worst
    /// (step, run) and the number of re-solves after a remesh.
    fn balance_holds(model: &CrackPath) -> (f64, f64, usize) {
        let (mut step, mut run) = (0.0f64, 0.0f64);
        for b in model.hydraulic_balance() {
            assert!(b.step_balance.imbalance() < 1e-6, "{b:?}");
            assert!(b.imbalance < 1e-6, "{b:?}");
            step = step.max(b.step_balance.imbalance());
            run = run.max(b.imbalance);
        }
        let resolves = model
            .hydraulic_balance()
            .iter()
            .filter(|b| b.advance > 0)
            .count();
        (step, run, resolves)
    }

    /// (a) + (c): `crack_path_dynamic_hydraulic_smoke` advances stepwise
    /// (advances in some ticks, none in others; L jumps), its notch pressure
    /// oscillates at the fixed path's dominant frequency (within one bin,
    /// 4 kHz for the 0.25 ms record), L(t) and the notch pressure follow the
    /// fixed-path run, and the fluid balance holds at every solve through
    /// the remeshings (10⁻⁶). Measured: 10 advances in 10 of the 28 ticks
    /// from the onset (one each), 20 L jumps (fixed 23), onset 0.155 ms
    /// (fixed 0.135 ms), |ΔL| ≤ 0.130 m (the 4-step onset shift at the
    /// front's ≈ 4 000 m/s is 0.08 m, plus the 0.025 m station quantum of
    /// each: bound 0.15 m), the notch pressure from 0.165 ms (both fronts
    /// past it) within 3.3 % (bound 5 %), 4.7 kHz (fixed 5.8 kHz),
    /// imbalance ≤ 7.7·10⁻¹²; the path normal to σ₁ after the ligament
    /// within 1.8·10⁻³ m of the line (bound Δs/10), kinks within 3°
    /// (local remesh, the default; 2.0·10⁻³ m and 0.41° under the global one).
    #[test]
    fn dynamic_hydraulic_case_in_the_handler() {
        let (ticks, model) = run("crack_path_dynamic_hydraulic_smoke", |_| {});
        let ours = rows(&ticks, &model);
        let fixed = dynamic_case(DynCase::Hydraulic, 0.05, 5e-6, ours.len());
        let (step, run_imbalance, resolves) = balance_holds(&model);
        let per_tick: Vec<usize> = ticks.iter().map(|t| t.events.len()).collect();
        let onset_tick = per_tick.iter().position(|&n| n > 0);
        let clustered = per_tick.iter().filter(|&&n| n >= 2).count();
        let advancing = per_tick.iter().filter(|&&n| n >= 1).count();
        let idle_after =
            onset_tick.map_or(0, |k| per_tick[k..].iter().filter(|&&n| n == 0).count());
        let (jumps, onset) = advance_jumps(&ours, 0.1);
        let (jumps_fixed, onset_fixed) = advance_jumps(&fixed, 0.1);
        let dl = ours
            .iter()
            .zip(&fixed)
            .map(|(a, b)| (a[1] - b[1]).abs())
            .fold(0.0, f64::max);
        let settled = 1.65e-4;
        let dp = ours
            .iter()
            .zip(&fixed)
            .filter(|(a, _)| a[0] >= settled - 1e-12)
            .map(|(a, b)| (a[3] - b[3]).abs() / b[3].abs())
            .fold(0.0, f64::max);
        let notch = |r: &[DynRow]| r.iter().map(|r| r[3]).collect::<Vec<_>>();
        let (f, df) = dominant_frequency(&notch(&ours), 5e-6);
        let (f_fixed, _) = dominant_frequency(&notch(&fixed), 5e-6);
        let deviation = model
            .crack()
            .iter()
            .map(|p| (p[1] - 0.1).abs())
            .fold(0.0, f64::max);
        for (a, b) in ours.iter().zip(&fixed) {
            eprintln!(
                "t {:.3e}: L {:.4} (fixed {:.4}), p_notch {:.4e} (fixed {:.4e}), p_mouth {:.4e}",
                a[0], a[1], b[1], a[3], b[3], a[2]
            );
        }
        eprintln!(
            "advances per tick {per_tick:?}; {} advances, {resolves} re-solves; clustered ticks {clustered}, idle ticks after the onset {idle_after}; jumps {jumps} (fixed {jumps_fixed}), onset {onset:?} (fixed {onset_fixed:?}); |ΔL| ≤ {dl:.4} m, notch pressure after {settled} s within {dp:.4}; frequency {f:.0} Hz (fixed {f_fixed:.0}, bin {df:.0}); deviation {deviation:.2e} m; imbalance step {step:.2e} run {run_imbalance:.2e}; remeshes {}",
            model.path().len(),
            model.remesh_kinds().len()
        );
        assert!(resolves >= 5, "{resolves} re-solves after a remesh");
        assert!(advancing >= 5 && idle_after >= 5, "{per_tick:?}");
        assert!(jumps >= 10, "stepwise advance: {jumps}");
        assert!(
            (f - f_fixed).abs() <= df,
            "{f} against {f_fixed} (bin {df})"
        );
        assert!(dl <= 0.15, "|ΔL| {dl}");
        assert!(dp <= 0.05, "notch pressure {dp}");
        let (ligament, kink) = kinks(&model);
        assert_eq!(ligament, 0.0, "the ligament from the released notch");
        assert!(kink <= 3f64.to_radians(), "kink {}°", kink.to_degrees());
        assert!(deviation <= 0.05 / 10.0, "deviation {deviation} (Δs/10)");
    }

    /// The first advance's kink (the ligament from the released notch) and
    /// the largest |kink| of the later advances, normal to σ₁.
    fn kinks(model: &CrackPath) -> (f64, f64) {
        let path = model.path();
        let first = path.first().expect("an advance").kink;
        let later = path[1..].iter().map(|a| a.kink.abs()).fold(0.0, f64::max);
        (first, later)
    }

    /// The σ₁ rule off the built-in: the same case in a 0.6 m tall specimen
    /// (notch at mid-height), whose notch tip is in compression across the
    /// notch when the notch's edge first opens (σ′_xx ≈ +0.5 MPa, σ′_yy ≈
    /// −0.5 MPa at 0.11 ms; σ₁ read then turned the crack by −89.8°): the
    /// ligament goes straight on, and the advances normal to σ₁ from the
    /// intact tips keep the symmetric specimen's straight path. Measured: 11
    /// advances in 0.25 ms, kinks within 3.9° (the largest where the cohesive
    /// zone forms, the second and third advance), deviation 6.9 mm over
    /// 0.55 m of growth (1.3 %; bound 2 % of the growth, verification 3's
    /// refinement bound: the unstructured mesh is not symmetric) and kinks
    /// within 5°.
    #[test]
    fn the_sigma1_rule_keeps_a_taller_dynamic_crack_straight() {
        let (_, model) = run("crack_path_dynamic_hydraulic_smoke", |c| {
            c.height = 0.6;
            c.notch.y = 0.3;
        });
        let (ligament, kink) = kinks(&model);
        let growth = model.path().last().expect("advances").point[0] - 0.1;
        let deviation = model
            .crack()
            .iter()
            .map(|p| (p[1] - 0.3).abs())
            .fold(0.0, f64::max);
        eprintln!(
            "{} advances, growth {growth:.3} m, later kinks within {:.2}°, deviation {deviation:.2e} m",
            model.path().len(),
            kink.to_degrees()
        );
        assert!(model.path().len() >= 5, "{:?}", model.path());
        assert_eq!(ligament, 0.0);
        assert!(kink <= 5f64.to_radians(), "kink {}°", kink.to_degrees());
        assert!(
            deviation <= 0.02 * growth,
            "deviation {deviation} over {growth}"
        );
    }

    /// Several advances inside one dynamic step (issue 23: "any number of
    /// successive advances inside one time step ... in dynamics"): with
    /// Δs = h/4 = 0.0125 m the front outruns one segment per re-solve, so
    /// some ticks advance twice (each advance remeshed and re-solved from
    /// the start of the step), the path stays straight within Δs/10 and
    /// L(t) follows the fixed path as at Δs = h (|ΔL| ≤ 0.15 m). Measured:
    /// 37 advances, 11 ticks with two, kinks within 0.26°, deviation
    /// 0.74 mm.
    #[test]
    fn several_advances_inside_one_dynamic_step() {
        let sets = ["crack_path.delta_s=0.0125", "crack_path.max_advances=200"].map(String::from);
        let (ticks, model) = run_with("crack_path_dynamic_hydraulic_smoke", &sets, |_| {});
        let ours = rows(&ticks, &model);
        let fixed = dynamic_case(DynCase::Hydraulic, 0.05, 5e-6, ours.len());
        balance_holds(&model);
        let doubled = ticks.iter().filter(|t| t.events.len() >= 2).count();
        let (ligament, kink) = kinks(&model);
        let deviation = model
            .crack()
            .iter()
            .map(|p| (p[1] - 0.1).abs())
            .fold(0.0, f64::max);
        let dl = ours
            .iter()
            .zip(&fixed)
            .map(|(a, b)| (a[1] - b[1]).abs())
            .fold(0.0, f64::max);
        let kinds: Vec<String> = model.remesh_kinds().iter().map(|k| k.label()).collect();
        eprintln!(
            "{} advances, {doubled} ticks with two or more; kinks within {:.2}°, deviation {deviation:.2e} m; |ΔL| ≤ {dl:.4} m (L {:.4}, fixed {:.4}); remeshes {kinds:?}",
            model.path().len(),
            kink.to_degrees(),
            ours.last().unwrap()[1],
            fixed.last().unwrap()[1]
        );
        assert!(doubled >= 3, "ticks with several advances: {doubled}");
        assert_eq!(ligament, 0.0);
        assert!(kink <= 3f64.to_radians(), "kink {}°", kink.to_degrees());
        assert!(deviation <= 0.0125 / 10.0, "deviation {deviation}");
        assert!(dl <= 0.15, "|ΔL| {dl}");
    }

    /// (b) + (c): `crack_path_dynamic_mechanical_smoke`: no advance within
    /// 0.3 ms, as on the fixed path, and the mouth pressure turns to suction
    /// as the notch opens; the fluid balance holds at every solve.
    #[test]
    fn dynamic_mechanical_case_in_the_handler() {
        let (ticks, model) = run("crack_path_dynamic_mechanical_smoke", |_| {});
        let ours = rows(&ticks, &model);
        let fixed = dynamic_case(DynCase::Mechanical, 0.05, 5e-6, ours.len());
        let (step, run_imbalance, _) = balance_holds(&model);
        let last = ours.last().unwrap();
        let (f, df) = dominant_frequency(&ours.iter().map(|r| r[2]).collect::<Vec<_>>(), 5e-6);
        let (f_fixed, _) =
            dominant_frequency(&fixed.iter().map(|r| r[2]).collect::<Vec<_>>(), 5e-6);
        eprintln!(
            "{} advances; L {:.4} (fixed {:.4}); p_mouth at {:.2e} s {:.4e} (fixed {:.4e}); frequency {f:.0} Hz (fixed {f_fixed:.0}, bin {df:.0}); imbalance step {step:.2e} run {run_imbalance:.2e}",
            model.path().len(),
            last[1],
            fixed.last().unwrap()[1],
            last[0],
            last[2],
            fixed.last().unwrap()[2]
        );
        assert!(model.path().is_empty(), "{:?}", model.path());
        assert!((last[1] - 0.1).abs() < 1e-6, "L {}", last[1]);
        assert!(last[2] < 0.0, "suction: {}", last[2]);
        assert!(
            (f - f_fixed).abs() <= df,
            "{f} against {f_fixed} (bin {df})"
        );
    }

    /// (e): ρ = 0 in the dynamic mode is the quasi-static handler's run (the
    /// GN22 step without inertia is the backward-Euler step): the same
    /// advances at the same ticks and points, the observables within 10⁻⁹.
    /// The smoke's set-up with a slower ramp (5·10⁷ Pa/s, Δt = 10 ms: 6
    /// advances, all in the fifth tick, each re-solved on a new mesh): at
    /// Δt = 5 µs (5·10¹¹ Pa/s) and at Δt = 1 ms (5·10⁸ Pa/s) without inertia
    /// the crack iteration of the quasi-static step does not converge (200
    /// iterations at ticks 17 and 11).
    #[test]
    fn without_inertia_the_dynamic_handler_is_the_quasi_static_one() {
        let name = "crack_path_dynamic_hydraulic_smoke";
        let sets = [
            "drive.dt=1.0e-2",
            "drive.end_time=0.1",
            "crack_path.max_advances=6",
            "crack_path.hydraulic.mouth_pressure.rate=5.0e7",
        ]
        .map(String::from);
        // Straight on: after the ligament, σ₁ at this slow ramp turns the
        // crack by −89.8° out of the 0.2 m specimen (the arms' bending,
        // docs/validation-crack-path.md, verification 6) and ends the run.
        let straight = |c: &mut super::super::CrackPathConfig| {
            c.hydraulic.as_mut().unwrap().direction = AdvanceDirection::Straight;
        };
        let (dt, dm) = run_with(name, &sets, |c| {
            straight(c);
            c.density = Some(0.0);
        });
        let (qt, qm) = run_with(name, &sets, |c| {
            straight(c);
            c.analysis = Analysis::Quasistatic;
            c.density = None;
            // The resolved dynamic scenario holds GN22's β₁, β₂.
            (c.beta1, c.beta2) = (None, None);
        });
        assert_eq!(dt.len(), qt.len());
        assert!(!qm.path().is_empty(), "the quasi-static run advances");
        assert_eq!(dm.path().len(), qm.path().len());
        let mut worst = 0.0f64;
        for (a, b) in dm.path().iter().zip(qm.path()) {
            assert_eq!((a.step, a.tip), (b.step, b.tip));
            for k in 0..2 {
                worst = worst.max((a.point[k] - b.point[k]).abs());
            }
        }
        for (a, b) in dt.iter().zip(&qt) {
            assert_eq!(a.events.len(), b.events.len(), "tick {}", a.tick);
            // The quasi-static run has no notch_pressure: compare its columns.
            for (x, y) in a.observables.iter().zip(&b.observables) {
                let d = (x - y).abs() / y.abs().max(1e-300);
                if *y != 0.0 {
                    worst = worst.max(d);
                }
            }
        }
        eprintln!(
            "ρ = 0: {} advances, worst relative difference {worst:.2e}",
            dm.path().len()
        );
        assert!(worst < 1e-9, "{worst}");
    }
}
