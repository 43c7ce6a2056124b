//! The debonding beam on an elastic foundation (paper §5, Williams' model
//! with inertia) as a kernel handler.
//!
//! (B1) EJ v'''' + f(v) = q(x, t) − ρA v̈ on the bonded part, f = 0 over
//! the open crack [0, xᵢ(t)]; (B2) v, v′, v″, v‴ continuous at xᵢ, which
//! C¹ Hermite elements with a consistent foundation matrix satisfy by
//! construction; (B3) free ends, v″ = v‴ = 0 (natural conditions).
//!
//! Every element's foundation segment is a rupturable bond following one of
//! Williams' cohesive laws, written as affine branches t = a + s·w (the first
//! is the elastic foundation, s = k). A bond's opening is the larger nodal
//! deflection of its element; when it passes the end of the current branch,
//! the bond enters the next one (its foundation matrix scaled by s/k, the
//! constant part a applied as a uniform load −a on the element) or, after
//! the last branch, is released. Each such entry is a rupture event in the
//! kernel's cascade (damage count = branch index, stiffness = slope); after each rupture iteration the beam is re-solved from
//! the same start state (dynamic: the same GN22 predictors), any number of
//! bonds may release in one time step, and the crack tip xᵢ — the left end of
//! the leftmost bonded element — moves with no velocity restriction.
//!
//! Time: `dynamic` integrates M v̈ + K v = f with GN22 (G1–G3: A = c_M M + K,
//! a_{n+1} = A⁻¹(f_{n+1} − M ä̂)); `quasistatic` solves K v = f(t) at each
//! tick; `static` solves once at q_max.

pub mod config;
pub mod element;
pub mod front;

use rand_pcg::Pcg64;

use crate::kernel::digest::Fnv64;
use crate::kernel::{
    DriveError, ElementFault, ElementId, EquilibriumError, ErrorSource, Exceedance, Handler,
    HandlerError, HandlerState, RuptureOutcome, StateError, Trigger, exceedance_from,
    scan_exceedances,
};
use crate::numerics::gn22::Gn22;
use crate::numerics::sparse::{LdltFactor, SymMatrix};

pub use config::{BeamConfig, CohesiveLaw, OutputConfig, TimeConfig, TimeMode};
use element::BeamMesh;

/// Version of [`BeamState`], the beam's checkpoint layout.
const STATE_VERSION: u32 = 1;

/// What a checkpoint of the beam holds: the bonds' branches and thresholds,
/// the GN22 state and the trial solution. The factor is not kept: it is a
/// fresh factorization of the matrix the branches give, redone at the next
/// equilibrium exactly as after a rupture.
#[derive(serde::Serialize, serde::Deserialize)]
struct BeamState {
    thresholds: Vec<f64>,
    branch: Vec<usize>,
    v: Vec<f64>,
    vd: Vec<f64>,
    va: Vec<f64>,
    trial: Vec<f64>,
    has_trial: bool,
    time: f64,
    load: f64,
    interface: f64,
}

/// The beam and its state.
pub struct Beam {
    cfg: BeamConfig,
    mode: TimeMode,
    dt: f64,
    mesh: BeamMesh,
    thresholds: Vec<f64>,
    /// The affine branches of the cohesive law (the same for every bond).
    branches: Vec<config::Branch>,
    /// Current branch of each bond; `branches.len()` means released.
    branch: Vec<usize>,
    mass: SymMatrix,
    factor: Option<LdltFactor>,
    gn22: Option<Gn22>,
    v: Vec<f64>,
    vd: Vec<f64>,
    va: Vec<f64>,
    trial: Vec<f64>,
    has_trial: bool,
    time: f64,
    load: f64,
    interface: f64,
}

impl Beam {
    /// Build the beam with the bond thresholds (one per element) and time settings.
    pub fn new(
        cfg: &BeamConfig,
        time: &TimeConfig,
        thresholds: Vec<f64>,
    ) -> Result<Self, HandlerError> {
        let mesh = BeamMesh {
            length: cfg.length,
            elements: cfg.elements,
        };
        crate::disorder::check_thresholds(&thresholds, cfg.elements, "beam elements")?;
        let le = mesh.element_length();
        let branches = cfg.cohesive.branches(cfg.foundation_stiffness);
        // Elements whose midpoint lies in the initial crack are open from the start.
        let branch: Vec<usize> = (0..cfg.elements)
            .map(|e| {
                if (e as f64 + 0.5) * le > cfg.crack_length {
                    0
                } else {
                    branches.len()
                }
            })
            .collect();
        let gn22 = match time.mode {
            TimeMode::Dynamic => Some(
                Gn22::new(cfg.beta1, cfg.beta2, time.dt)
                    .map_err(|e| HandlerError::Integrator(ErrorSource::new(e)))?,
            ),
            _ => None,
        };
        let n = mesh.dofs();
        let mut beam = Self {
            mass: element::mass_matrix(&mesh, cfg.rho_a),
            cfg: cfg.clone(),
            mode: time.mode,
            dt: time.dt,
            thresholds,
            branch,
            branches,
            factor: None,
            gn22,
            v: vec![0.0; n],
            vd: vec![0.0; n],
            va: vec![0.0; n],
            trial: vec![0.0; n],
            has_trial: false,
            time: 0.0,
            load: 0.0,
            interface: 0.0,
            mesh,
        };
        beam.interface = beam.tip();
        Ok(beam)
    }

    /// True while bond e carries traction (not released).
    fn bonded(&self, e: usize) -> bool {
        self.branch[e] < self.branches.len()
    }

    /// The crack tip xᵢ: left end of the leftmost bond still carrying traction (L when none is left).
    pub fn tip(&self) -> f64 {
        let le = self.mesh.element_length();
        (0..self.mesh.elements)
            .find(|&e| self.bonded(e))
            .map_or(self.cfg.length, |e| e as f64 * le)
    }

    /// Deflection at the nodes (x, v) at the current equilibrium.
    pub fn deflection(&self) -> Vec<(f64, f64)> {
        (0..=self.mesh.elements)
            .map(|k| (self.mesh.node_x(k), self.trial[2 * k]))
            .collect()
    }

    /// (opening, end of the current branch) of a bond carrying traction; `None` when released.
    fn bond_state(&self, e: usize) -> Option<(f64, f64)> {
        self.bonded(e)
            .then(|| (self.opening(e), self.thresholds[e]))
    }

    /// Opening of bond e: the larger nodal deflection of the element (tension only).
    fn opening(&self, e: usize) -> f64 {
        self.trial[2 * e].max(self.trial[2 * e + 2])
    }

    fn assemble_and_factor(&mut self) -> Result<(), HandlerError> {
        // Each bond contributes its branch slope as foundation stiffness.
        let k = self.cfg.foundation_stiffness;
        let scale: Vec<f64> = self
            .branch
            .iter()
            .map(|&b| self.branches.get(b).map_or(0.0, |br| br.slope / k))
            .collect();
        let c_m = self.gn22.map_or(0.0, |g| g.mass_coefficient());
        let a = element::assemble(
            &self.mesh,
            self.cfg.ej,
            self.cfg.rho_a,
            self.cfg.foundation_stiffness,
            &scale,
            c_m,
        );
        // Beam stiffness is fourth order: condition ~ (L/l)⁴, so pivot ratios of
        // 1e-13 are genuine; 1e-15 still separates them from round-off zeros.
        // Softening branches have negative slopes: without inertia the matrix
        // may be indefinite, so the sign pattern is only enforced while every
        // bond is on a non-negative branch.
        let definite = self
            .branch
            .iter()
            .all(|&b| self.branches.get(b).is_none_or(|br| br.slope >= 0.0));
        let signs = definite.then(|| vec![1; self.mesh.dofs()]);
        let f =
            LdltFactor::with_pivot_rtol(&a, signs, 1e-15).map_err(|e| HandlerError::Singular {
                model: "beam",
                hint: "without inertia a beam with no bonded element left has no support",
                source: crate::kernel::ErrorSource::new(e),
            })?;
        self.factor = Some(f);
        Ok(())
    }
}

impl Handler for Beam {
    fn model(&self) -> &'static str {
        "beam"
    }

    fn element_count(&self) -> usize {
        self.mesh.elements
    }

    fn apply_drive(&mut self, time: f64, load: f64) -> Result<(), HandlerError> {
        if !load.is_finite() {
            return Err(DriveError::NonFiniteLoad(load).into());
        }
        if self.has_trial {
            if let Some(g) = &self.gn22 {
                let mut vh = vec![0.0; self.v.len()];
                let mut ah = vec![0.0; self.v.len()];
                g.predict(&self.v, &self.vd, &self.va, &mut vh, &mut ah);
                g.correct(&self.trial, &vh, &ah, &mut self.vd, &mut self.va);
            }
            self.v.clone_from(&self.trial);
            self.interface = self.tip();
        }
        self.time = time;
        self.load = load;
        Ok(())
    }

    fn load_to_next_threshold(&mut self) -> Result<Option<Trigger>, HandlerError> {
        Err(DriveError::Unsupported {
            model: "beam",
            why: "the beam is driven by its [time] section, not by the quasi-static extremal drive",
        }
        .into())
    }

    fn equilibrate(&mut self) -> Result<(), HandlerError> {
        if self.gn22.is_none() && self.is_collapsed() {
            // Fully debonded without inertia: no static equilibrium exists; the
            // state stays the last one and the kernel ends the run (collapse).
            return Ok(());
        }
        if self.factor.is_none() {
            self.assemble_and_factor()?;
        }
        let q = match self.mode {
            TimeMode::Static => self.cfg.load.q_max,
            _ => self.cfg.q(self.time),
        } * self.load;
        let mut r = element::load_vector(&self.mesh, q, 0.0);
        // The constant part of each bond's traction, t = a + s w, acts as a
        // uniform load −a on its element (it resists opening).
        let le = self.mesh.element_length();
        for e in 0..self.mesh.elements {
            if let Some(br) = self.branches.get(self.branch[e])
                && br.intercept != 0.0
            {
                let fe = element::uniform_load(-br.intercept, le);
                for (i, f) in fe.iter().enumerate() {
                    r[2 * e + i] += f;
                }
            }
        }
        if let Some(g) = &self.gn22 {
            // (G3): f − M ä̂ (no damping matrix in the dry beam).
            let mut vh = vec![0.0; self.v.len()];
            let mut ah = vec![0.0; self.v.len()];
            g.predict(&self.v, &self.vd, &self.va, &mut vh, &mut ah);
            let mut mah = vec![0.0; self.v.len()];
            self.mass.mul_vec(&ah, &mut mah);
            for (ri, m) in r.iter_mut().zip(&mah) {
                *ri -= m;
            }
        }
        if let Some(f) = &self.factor {
            f.solve_in_place(&mut r);
        }
        if let Some(i) = r.iter().position(|x| !x.is_finite()) {
            return Err(EquilibriumError::NonFinite {
                model: "beam",
                what: "DOF",
                index: i,
                value: r[i],
                hint: "",
            }
            .into());
        }
        self.trial = r;
        self.has_trial = true;
        Ok(())
    }

    fn exceedances(&self, out: &mut Vec<Exceedance>) {
        scan_exceedances(self.mesh.elements, out, |e| self.bond_state(e));
    }

    fn exceedance_of(&self, element: ElementId) -> Option<Exceedance> {
        exceedance_from(element, self.mesh.elements, |e| self.bond_state(e))
    }

    fn redraw_threshold(&self, element: ElementId, _rng: &mut Pcg64) -> Option<f64> {
        // Deterministic: the end of the next branch of the law (None: released).
        let next = self.branch.get(element as usize)? + 1;
        self.branches.get(next).map(|b| b.end)
    }

    fn rupture(
        &mut self,
        element: ElementId,
        new_threshold: Option<f64>,
    ) -> Result<RuptureOutcome, HandlerError> {
        let e = element as usize;
        let err = |what: ElementFault| HandlerError::Element { element, what };
        if e >= self.branch.len() {
            return Err(err(ElementFault::NoSuch {
                element: "element",
                model: "beam",
                count: self.branch.len(),
            }));
        }
        if !self.bonded(e) {
            return Err(err(ElementFault::Gone {
                element: "bond",
                state: "released",
            }));
        }
        let next = self.branch[e] + 1;
        match (self.branches.get(next), new_threshold) {
            (Some(b), Some(t)) if t == b.end => self.thresholds[e] = t,
            (None, None) => {}
            (b, t) => {
                return Err(err(ElementFault::NewThreshold {
                    law: format!(
                        "branch {next} of the cohesive law ends at {:?}",
                        b.map(|b| b.end)
                    ),
                    given: t,
                }));
            }
        }
        self.branch[e] = next;
        self.factor = None; // the bond's stiffness changed: refactor (the system is small)
        Ok(RuptureOutcome {
            damage_after: next as u32,
            stiffness_after: self.branches.get(next).map_or(0.0, |b| b.slope),
        })
    }

    fn is_collapsed(&self) -> bool {
        !(0..self.mesh.elements).any(|e| self.bonded(e))
    }

    fn observable_names(&self) -> Vec<String> {
        vec!["interface".into(), "velocity".into()]
    }

    fn observables(&self) -> Vec<f64> {
        // The tip after this tick's cascade and its speed over the tick.
        let tip = self.tip();
        let step = if self.time > 0.0 { self.dt } else { 1.0 };
        vec![tip, (tip - self.interface) / step]
    }

    fn save_state(&self) -> Result<HandlerState, StateError> {
        let state = BeamState {
            thresholds: self.thresholds.clone(),
            branch: self.branch.clone(),
            v: self.v.clone(),
            vd: self.vd.clone(),
            va: self.va.clone(),
            trial: self.trial.clone(),
            has_trial: self.has_trial,
            time: self.time,
            load: self.load,
            interface: self.interface,
        };
        HandlerState::encode(self.model(), STATE_VERSION, &state)
    }

    fn restore_state(&mut self, state: &HandlerState) -> Result<(), StateError> {
        let s: BeamState = state.decode(self.model(), STATE_VERSION)?;
        let n = self.mesh.dofs();
        let bonds = self.mesh.elements;
        let fits = [s.thresholds.len(), s.branch.len()] == [bonds; 2]
            && [s.v.len(), s.vd.len(), s.va.len(), s.trial.len()] == [n; 4]
            && s.branch.iter().all(|&b| b <= self.branches.len());
        if !fits {
            return Err(StateError::mismatch(
                "beam",
                format!(
                    "the checkpoint's sizes or branches do not fit {bonds} elements with {n} DOFs"
                ),
            ));
        }
        self.thresholds = s.thresholds;
        self.branch = s.branch;
        self.v = s.v;
        self.vd = s.vd;
        self.va = s.va;
        self.trial = s.trial;
        self.has_trial = s.has_trial;
        self.time = s.time;
        self.load = s.load;
        self.interface = s.interface;
        self.factor = None;
        Ok(())
    }

    fn state_digest(&self) -> u64 {
        let mut d = Fnv64::new();
        for &b in &self.branch {
            d.u64(b as u64);
        }
        for &x in &self.trial {
            d.f64(x);
        }
        d.f64(self.time).f64(self.load);
        d.finish()
    }
}

impl crate::solvers::Model for Beam {}

impl crate::output::ModelOutput for Beam {
    fn series_name(&self) -> Option<&'static str> {
        Some("crack")
    }

    fn series_with_tick_and_load(&self) -> bool {
        false // crack.csv: time,interface,velocity
    }

    fn profile(&self) -> Option<Vec<(f64, f64)>> {
        Some(self.deflection())
    }

    /// The centre of each bond's element along the beam (m); y = 0.
    fn element_positions(&self) -> Option<Vec<[f64; 2]>> {
        let m = &self.mesh;
        Some(
            (0..m.elements)
                .map(|e| [0.5 * (m.node_x(e) + m.node_x(e + 1)), 0.0])
                .collect(),
        )
    }
}

/// Write `crack_length.png` (interface vs time), the front speed over
/// windows of `window` s (`front_speed.csv`, `front_speed.png`; see
/// [`front`]) and `profiles.png` (v(x) at the stations, read back from
/// `profiles.csv`) into a beam run directory.
pub fn write_figures(
    dir: &std::path::Path,
    name: &str,
    rows: &[(f64, f64, Vec<f64>)],
    window: f64,
) -> Result<(), crate::output::FigureError> {
    use crate::output::plot::{Band, Series, plot_series, plot_series_with_bands};
    let crack = Series {
        name: "crack tip x_i".into(),
        points: rows.iter().map(|r| (r.0, r.2[0])).collect(),
        dashed: false,
        color: 0,
        marker: crate::output::plot::Marker::None,
    };
    plot_series(
        &dir.join("crack_length.png"),
        &[crack],
        &format!("{name}: debonding front"),
        "time (s)",
        "x_i (m)",
    )?;
    write_front_speed(dir, name, rows, window)?;
    let text = std::fs::read_to_string(dir.join("profiles.csv")).unwrap_or_default();
    let mut series: Vec<Series> = Vec::new();
    let mut times: Vec<f64> = Vec::new();
    for line in text.lines().skip(1) {
        let f: Vec<f64> = line.split(',').filter_map(|x| x.parse().ok()).collect();
        if f.len() != 3 {
            continue;
        }
        if times.last() != Some(&f[0]) {
            times.push(f[0]);
            series.push(Series {
                name: format!("t = {:.4} s", f[0]),
                points: Vec::new(),
                dashed: false,
                color: series.len(),
                marker: crate::output::plot::Marker::None,
            });
        }
        if let Some(s) = series.last_mut() {
            s.points.push((f[1], f[2]));
        }
    }
    if series.is_empty() {
        return Ok(());
    }
    // Shade, in each station's color, the part still carrying cohesive
    // traction at that time: from the crack tip x_i(t) to the right end.
    let length = series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.0))
        .fold(0.0, f64::max);
    let bands: Vec<Band> = times
        .iter()
        .zip(&series)
        .map(|(&t, s)| Band {
            from: rows.iter().rev().find(|r| r.0 <= t).map_or(0.0, |r| r.2[0]),
            to: length,
            color: s.color,
        })
        .collect();
    plot_series_with_bands(
        &dir.join("profiles.png"),
        &series,
        &bands,
        &format!("{name}: v(x), bonded part shaded"),
        "x (m)",
        "v (m)",
    )
    .map_err(crate::output::FigureError::from)
}

/// `front_speed.csv` (time, speed) and `front_speed.png`, with the turns
/// of the speed (fast growth, slow-down) listed in the CSV's last column;
/// nothing when fewer than two bonds released.
fn write_front_speed(
    dir: &std::path::Path,
    name: &str,
    rows: &[(f64, f64, Vec<f64>)],
    window: f64,
) -> Result<(), crate::output::FigureError> {
    use crate::output::plot::{Marker, Series, plot_series};
    let releases = front::release_points(rows.iter().map(|r| (r.0, r.2[0])));
    let speed = front::front_speed(&releases, window);
    if speed.len() < 2 {
        tracing::info!("front_speed.png not written: fewer than two speed samples");
        return Ok(());
    }
    let turns = front::run_turns(&speed);
    let mut csv = String::from("time,front_speed,turn\n");
    for &(t, v) in &speed {
        let turn = match turns.iter().find(|x| x.time == t).map(|x| x.kind) {
            Some(front::TurnKind::Fast) => "fast",
            Some(front::TurnKind::Slow) => "slow",
            None => "",
        };
        csv += &format!("{t},{v},{turn}\n");
    }
    let path = dir.join("front_speed.csv");
    crate::output::fs::write_atomic(&path, csv.as_bytes())?;
    {
        use crate::output::columns::{Column, write_sidecar};
        write_sidecar(
            &path,
            "beam",
            &[
                Column::new("time", "s", "centre of the window"),
                Column::new(
                    "front_speed",
                    "m/s",
                    "dx_i/dt averaged over the window (src/solvers/beam/front.rs, F1)",
                ),
                Column::new(
                    "turn",
                    "1",
                    "fast (a maximum of the speed), slow (a minimum) or empty",
                ),
            ],
        )?;
    }
    let line = Series {
        name: format!("dx_i/dt over {:.3} ms", window * 1e3),
        points: speed,
        dashed: false,
        color: 0,
        marker: Marker::None,
    };
    let marks = Series {
        name: "turns (fast / slow)".into(),
        points: turns.iter().map(|t| (t.time, t.speed)).collect(),
        dashed: true,
        color: 1,
        marker: Marker::Circle,
    };
    plot_series(
        &dir.join("front_speed.png"),
        &[line, marks],
        &format!("{name}: front speed"),
        "time (s)",
        "front speed (m/s)",
    )?;
    Ok(())
}

/// Beam bytes per element (see [`crate::resources`]).
pub const BEAM_BYTES: f64 = 1500.0;

/// A beam scenario's solver tables: `[beam]`, its time stepping `[time]`
/// and its output stations `[output]`.
#[derive(Debug, Clone, PartialEq)]
pub struct BeamSetup {
    /// `[beam]`.
    pub beam: BeamConfig,
    /// `[time]` (required; checked by validation).
    pub time: Option<TimeConfig>,
    /// `[output]`.
    pub output: Option<OutputConfig>,
}

impl crate::solvers::Solver for BeamSetup {
    fn name(&self) -> &'static str {
        "beam"
    }

    /// A constant drive level 1 at ticks of `dt` up to `end`; one tick for a
    /// static solve (also without a `[time]`, which validation refuses).
    fn implied_drive(&self) -> Option<(crate::kernel::DriveMode, &'static str)> {
        let t = self.time.unwrap_or(TimeConfig {
            mode: TimeMode::Static,
            dt: 1.0,
            end: 1.0,
        });
        let (ticks, end_time) = match t.mode {
            TimeMode::Static => (Some(1), None),
            _ => (None, Some(t.end)),
        };
        Some((
            crate::kernel::DriveMode::Schedule {
                initial: 1.0,
                increment: 0.0,
                dt: t.dt,
                ticks,
                end_time,
            },
            "[time]",
        ))
    }

    fn check(&self, _drive: &crate::kernel::DriveMode) -> Result<(), crate::kernel::ConfigError> {
        self.beam.validate()?;
        let Some(t) = &self.time else {
            return Err(crate::kernel::ConfigError::MissingSection {
                section: "time",
                needed_by: "scenario.solver = \"beam\"".into(),
                what: " (mode, dt, end)",
            });
        };
        t.validate()?;
        for (k, s) in self.stations().iter().enumerate() {
            if !(s.is_finite() && *s >= 0.0) {
                return Err(crate::kernel::ConfigError::rule(
                    format!("output.stations[{k}]"),
                    format!("output.stations[{k}] must be a time ≥ 0 (got {s})"),
                ));
            }
        }
        Ok(())
    }

    /// Every element starts at the end of the law's first (elastic) branch.
    fn draw_disorder(&self, _rng: &mut Pcg64) -> Vec<f64> {
        let cfg = &self.beam;
        let first = cfg.cohesive.branches(cfg.foundation_stiffness)[0].end;
        vec![first; cfg.elements]
    }

    fn build(
        &self,
        disorder: Vec<f64>,
        _drive: &crate::kernel::DriveMode,
    ) -> Result<Box<dyn crate::solvers::Model>, HandlerError> {
        let time = self.time.ok_or_else(|| {
            HandlerError::Config(crate::kernel::ConfigError::MissingSection {
                section: "time",
                needed_by: "scenario.solver = \"beam\"".into(),
                what: "",
            })
        })?;
        Ok(Box::new(Beam::new(&self.beam, &time, disorder)?))
    }

    fn stations(&self) -> Vec<f64> {
        self.output
            .as_ref()
            .map_or_else(Vec::new, |o| o.stations.clone())
    }

    /// The beam saves its branches, thresholds and GN22 state.
    fn has_checkpoints(&self) -> bool {
        true
    }

    fn write_figures(
        &self,
        dir: &std::path::Path,
        scenario_name: &str,
        series: crate::solvers::SeriesFigures<'_>,
    ) -> Result<(), crate::output::FigureError> {
        let window = front::window_for(self.beam.rho_a, self.beam.foundation_stiffness);
        write_figures(dir, scenario_name, series.rows, window)
    }

    fn memory_estimate(&self) -> crate::solvers::MemoryEstimate {
        let e = self.beam.elements as f64;
        crate::solvers::MemoryEstimate {
            bytes: e * BEAM_BYTES,
            basis: format!("{e} elements × {BEAM_BYTES} B"),
            elements: e,
        }
    }

    fn fill_sections(&self, sections: &mut crate::solvers::SolverSections) {
        sections.beam = Some(self.beam.clone());
        sections.time = self.time;
        sections.output.clone_from(&self.output);
    }
}
