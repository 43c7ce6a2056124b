//! The solvers, each registered with the kernel as a
//! [`Handler`], and the registry of them.
//!
//! The registry is [`SolverConfig`]: one variant per solver, holding its
//! configuration (the scenario's `[fiber_bundle]`, `[lattice]`, `[beam]` with
//! `[time]` and `[output]`, `[cohesive]` or `[crack_path]` section). Each configuration
//! implements [`Solver`]: its checks, its initial disorder, its model, its
//! figures, its memory estimate. [`SolverConfig::as_solver`] is the crate's
//! only `match` on the kind of solver; the kernel never sees which one it
//! drives. A new solver is one folder here plus one variant (and its entry
//! in [`SOLVER_NAMES`] and [`SolverSections`], the scenario file's tables).

pub mod beam;
pub mod cohesive;
pub mod crack_path;
pub mod fiber_bundle;
pub mod lattice;

use std::path::Path;

use rand_pcg::Pcg64;

use crate::kernel::{ConfigError, DriveMode, Handler, HandlerError};
use crate::numerics::sparse::SolveProfile;
use crate::output::ModelOutput;
use crate::output::rundir::SeriesRow;

/// A solver as a run holds it: the kernel's [`Handler`] and the output
/// layer's [`ModelOutput`], plus the counters a benchmark reads.
pub trait Model: Handler + ModelOutput {
    /// The phase profile of the model's sparse solver (factorizations,
    /// low-rank updates, solves), for `rupture bench`; `None` when the model
    /// has no such solver.
    fn solve_profile(&self) -> Option<SolveProfile> {
        None
    }

    /// Heap bytes held by the model's sparse solver, by part, for `rupture
    /// bench`; `None` when the model has no such solver.
    fn solver_memory(&self) -> Option<crate::numerics::sparse::MemoryParts> {
        None
    }

    /// The hydraulic crack-path model's solve counts (solves, iterations,
    /// assemblies, symbolic and numeric factorizations), for `rupture
    /// bench`; `None` for the other models.
    fn solve_counts(&self) -> Option<crack_path::hydraulic::SolveCounts> {
        None
    }
}

/// The names `scenario.solver` may take, in the order messages list them.
pub const SOLVER_NAMES: &[&str] = &["fiber_bundle", "lattice", "beam", "cohesive", "crack_path"];

/// The solver of a scenario with its configuration.
#[derive(Debug, Clone, PartialEq)]
pub enum SolverConfig {
    /// The fiber bundle model ([`fiber_bundle`]).
    FiberBundle(fiber_bundle::FiberBundleConfig),
    /// The CDFSM damage lattice with Biot coupling ([`lattice`]); boxed,
    /// being the largest configuration by far.
    Lattice(Box<lattice::LatticeConfig>),
    /// The debonding beam on an elastic foundation ([`beam`]).
    Beam(beam::BeamSetup),
    /// Cohesive-zone FEM of a saturated porous medium ([`cohesive`]).
    Cohesive(cohesive::CohesiveConfig),
    /// The dry quasi-static crack-path model on remeshed P2 triangles ([`crack_path`]).
    CrackPath(crack_path::CrackPathConfig),
}

impl SolverConfig {
    /// The configuration as the solver it configures: the one dispatch on
    /// the kind of solver.
    pub fn as_solver(&self) -> &dyn Solver {
        match self {
            SolverConfig::FiberBundle(c) => c,
            SolverConfig::Lattice(c) => &**c,
            SolverConfig::Beam(c) => c,
            SolverConfig::Cohesive(c) => c,
            SolverConfig::CrackPath(c) => c,
        }
    }

    /// The scenario-file name of the solver (`scenario.solver`).
    pub fn name(&self) -> &'static str {
        self.as_solver().name()
    }

    /// The fiber bundle's configuration, when this is one.
    pub fn fiber_bundle(&self) -> Option<&fiber_bundle::FiberBundleConfig> {
        if let SolverConfig::FiberBundle(c) = self {
            Some(c)
        } else {
            None
        }
    }

    /// The lattice's configuration, when this is one.
    pub fn lattice(&self) -> Option<&lattice::LatticeConfig> {
        if let SolverConfig::Lattice(c) = self {
            Some(&**c)
        } else {
            None
        }
    }

    /// The beam's configuration, when this is one.
    pub fn beam(&self) -> Option<&beam::BeamSetup> {
        if let SolverConfig::Beam(c) = self {
            Some(c)
        } else {
            None
        }
    }

    /// The cohesive FEM's configuration, when this is one.
    pub fn cohesive(&self) -> Option<&cohesive::CohesiveConfig> {
        if let SolverConfig::Cohesive(c) = self {
            Some(c)
        } else {
            None
        }
    }

    /// The crack-path model's configuration, when this is one.
    pub fn crack_path(&self) -> Option<&crack_path::CrackPathConfig> {
        if let SolverConfig::CrackPath(c) = self {
            Some(c)
        } else {
            None
        }
    }

    /// The solver configured by the tables of a scenario file, for
    /// `scenario.solver = name`: exactly that solver's table must be there.
    pub fn from_sections(name: &str, sections: SolverSections) -> Result<Self, ConfigError> {
        let SolverSections {
            fiber_bundle,
            lattice,
            beam,
            cohesive,
            crack_path,
            time,
            output,
        } = sections;
        let stray_time = beam.is_none() && (time.is_some() || output.is_some());
        let stray_key = if time.is_some() { "time" } else { "output" };
        let present: Vec<SolverConfig> = [
            fiber_bundle.map(SolverConfig::FiberBundle),
            lattice.map(|c| SolverConfig::Lattice(Box::new(c))),
            beam.map(|beam| SolverConfig::Beam(beam::BeamSetup { beam, time, output })),
            cohesive.map(SolverConfig::Cohesive),
            crack_path.map(|c| SolverConfig::CrackPath(c.with_defaults())),
        ]
        .into_iter()
        .flatten()
        .collect();
        if stray_time {
            return Err(ConfigError::rule(
                stray_key,
                "[time] and [output] belong to beam scenarios; use [drive] (and lattice.stations)",
            ));
        }
        if let Some(other) = present.iter().find(|c| c.name() != name) {
            return Err(ConfigError::rule(
                other.name(),
                crate::scenario::foreign_table(name, other.name()).unwrap_or_else(|| {
                    format!(
                        "a [{}] section, but scenario.solver = \"{name}\" (remove it or change the solver)",
                        other.name()
                    )
                }),
            ));
        }
        present.into_iter().next().ok_or_else(|| {
            ConfigError::rule(
                "scenario.solver",
                format!("scenario.solver = \"{name}\" needs a [{name}] section"),
            )
        })
    }

    /// The tables of a scenario file that hold this configuration.
    pub fn sections(&self) -> SolverSections {
        let mut sections = SolverSections::default();
        self.as_solver().fill_sections(&mut sections);
        sections
    }
}

/// The solver tables of a scenario file, as read (at most one of the solver
/// sections is used; `[time]` and `[output]` belong to the beam).
#[derive(Debug, Clone, Default)]
pub struct SolverSections {
    /// `[fiber_bundle]`.
    pub fiber_bundle: Option<fiber_bundle::FiberBundleConfig>,
    /// `[lattice]`.
    pub lattice: Option<lattice::LatticeConfig>,
    /// `[beam]`.
    pub beam: Option<beam::BeamConfig>,
    /// `[cohesive]`.
    pub cohesive: Option<cohesive::CohesiveConfig>,
    /// `[crack_path]`.
    pub crack_path: Option<crack_path::CrackPathConfig>,
    /// `[time]` (beam).
    pub time: Option<beam::TimeConfig>,
    /// `[output]` (beam).
    pub output: Option<beam::OutputConfig>,
}

/// The per-tick series of a finished run, for the figures a solver draws.
#[derive(Debug, Clone, Copy)]
pub struct SeriesFigures<'a> {
    /// Names of the observables (the columns of each row's values).
    pub names: &'a [String],
    /// Every tick's time, load and observables.
    pub rows: &'a [SeriesRow],
    /// The same rows of the no-damage twin, when the scenario runs one.
    pub reference: Option<&'a [SeriesRow]>,
    /// (tick, size) of every avalanche.
    pub sizes: &'a [(u64, u64)],
    /// The model's own series table, when it writes one
    /// ([`crate::output::ModelOutput::series_table`]).
    pub table: Option<&'a crate::output::SeriesTable>,
}

/// The memory a model needs, estimated from its configuration alone
/// (see [`crate::resources`]).
#[derive(Debug, Clone, PartialEq)]
pub struct MemoryEstimate {
    /// Estimated bytes of the model (the run's base is added by the caller).
    pub bytes: f64,
    /// How the estimate was made (units and constants).
    pub basis: String,
    /// Rupturable elements times their damage steps: the bound on the ticks
    /// of an extremal drive.
    pub elements: f64,
}

/// What a solver's configuration answers for its scenario.
pub trait Solver {
    /// The scenario-file name of the solver (`scenario.solver`).
    fn name(&self) -> &'static str;

    /// The drive the solver implies when the scenario has no `[drive]`,
    /// with the section it comes from (the beam's `[time]`); `None` when the
    /// scenario needs a `[drive]`.
    fn implied_drive(&self) -> Option<(DriveMode, &'static str)> {
        None
    }

    /// Check every value, and that the solver can run under `drive`; the
    /// message names the key and what would be valid.
    fn check(&self, drive: &DriveMode) -> Result<(), ConfigError>;

    /// The initial thresholds, drawn from the disorder stream `rng`.
    fn draw_disorder(&self, rng: &mut Pcg64) -> Vec<f64>;

    /// Build the model with the initial thresholds `disorder`, run under `drive`.
    fn build(&self, disorder: Vec<f64>, drive: &DriveMode) -> Result<Box<dyn Model>, HandlerError>;

    /// Times at which fields or profiles are written.
    fn stations(&self) -> Vec<f64> {
        Vec::new()
    }

    /// The configuration of the no-damage twin whose series a run writes
    /// beside its own, when the scenario asks for one.
    fn reference_twin(&self) -> Option<SolverConfig> {
        None
    }

    /// Write the solver's figures of a run's per-tick series into `dir`
    /// (nothing by default).
    fn write_figures(
        &self,
        _dir: &Path,
        _scenario_name: &str,
        _series: SeriesFigures<'_>,
    ) -> Result<(), crate::output::FigureError> {
        Ok(())
    }

    /// The memory one model needs.
    fn memory_estimate(&self) -> MemoryEstimate;

    /// True when the solver's model saves and restores its state for
    /// checkpoint frames ([`crate::kernel::Handler::save_state`]).
    fn has_checkpoints(&self) -> bool {
        false
    }

    /// Ticks between checkpoints when `output.checkpoint_every` is not given.
    fn default_checkpoint_every(&self) -> u64 {
        0
    }

    /// Put the configuration into its tables of a scenario file.
    fn fill_sections(&self, sections: &mut SolverSections);
}

/// Simulation time per tick of `drive`.
pub fn tick_dt(drive: &DriveMode) -> f64 {
    match *drive {
        DriveMode::Schedule { dt, .. } | DriveMode::QuasistaticExtremal { dt, .. } => dt,
    }
}
