//! A simulation: one scenario's model, kernel and random streams, built
//! through the solver registry ([`crate::solvers::SolverConfig`]), ready to
//! run, to run into a log, or to replay.
//!
//! This is the one place that turns a [`Scenario`] into a running model: it
//! draws the initial disorder from the `Disorder` stream, has the scenario's
//! solver build its model, and hands the kernel the `Rupture` stream. It knows
//! nothing about run directories ([`crate::run`] and [`crate::output`] write
//! those); [`crate::replay`] rebuilds a simulation from a log alone.

use rand_pcg::Pcg64;

use crate::kernel::digest::fnv64;
use crate::kernel::log::{Frame, FrameRef, LogContents, LogHeader, LogWriter};
use crate::kernel::rng::{self, Stream};
use crate::kernel::{
    Checkpoint, EndReason, HandlerError, Kernel, KernelError, RunEnd, RuptureEvent, SchedulerState,
    SinkError, StateError, TickRecord, TickSink,
};
use crate::output::fs::FsError;
use crate::output::rundir::{ResumeError, RunDirError};
use crate::scenario::{Scenario, ScenarioError};
use crate::solvers::Model;

/// Anything that stops a run before or while it runs.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The scenario is invalid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The model could not be built.
    #[error("cannot build the model: {0}")]
    Build(#[from] HandlerError),
    /// The kernel stopped the run.
    #[error(transparent)]
    Kernel(#[from] KernelError),
    /// A file could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// `run --resume` cannot continue this directory.
    #[error(transparent)]
    Resume(#[from] ResumeError),
    /// The output directory cannot be claimed (exists, not a run directory, in use).
    #[error(transparent)]
    RunDir(#[from] RunDirError),
}

impl RunError {
    /// Process exit status: 2 for bad input, 1 for failures during a run.
    pub fn exit_code(&self) -> u8 {
        match self {
            RunError::Scenario(_) | RunError::Resume(_) => 2,
            RunError::RunDir(e) => e.exit_code(),
            _ => 1,
        }
    }

    /// The I/O error `source` on `path`.
    pub fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        RunError::Io {
            path: path.display().to_string(),
            source,
        }
    }
}

impl From<FsError> for RunError {
    fn from(e: FsError) -> Self {
        RunError::io(&e.path, e.source)
    }
}

/// Why the simulation a log was written by cannot be rebuilt.
#[derive(Debug, thiserror::Error)]
pub enum FromLogError {
    /// The header's scenario does not match the hash it records.
    #[error("the scenario's hash is {computed:016x} but the header records {recorded:016x}")]
    Hash {
        /// The hash of the header's scenario text.
        computed: u64,
        /// The hash the header records.
        recorded: u64,
    },
    /// The header's scenario is not one this build accepts.
    #[error("{}", .0.message)]
    Scenario(ScenarioError),
    /// The header's scenario would not fit in memory or plans too many ticks
    /// (a log can carry any scenario; it is checked like a scenario file).
    #[error(transparent)]
    Resources(#[from] crate::resources::ResourceError),
    /// The model cannot be built from it.
    #[error(transparent)]
    Build(Box<RunError>),
}

/// A scenario's model, kernel and random streams, ready to run or replay.
pub struct Simulation {
    /// The scenario (validated).
    pub scenario: Scenario,
    /// Its resolved TOML, as logged.
    pub scenario_toml: String,
    /// The initial thresholds; [`Simulation::run_logged`] releases them once
    /// the log's disorder frame holds them (the model keeps its own copy).
    pub disorder: Vec<f64>,
    /// The model: the kernel's handler and the output layer's field output.
    pub handler: Box<dyn Model>,
    /// The scheduler.
    pub kernel: Kernel,
    rupture_rng: Pcg64,
}

impl Simulation {
    /// Build the model with disorder drawn from the scenario's seed.
    pub fn new(scenario: Scenario) -> Result<Self, RunError> {
        let mut disorder_rng = rng::stream(scenario.scenario.seed, Stream::Disorder);
        let disorder = scenario.solver.as_solver().draw_disorder(&mut disorder_rng);
        Self::with_disorder(scenario, disorder)
    }

    /// Build the model with given initial thresholds (replay of a log).
    pub fn with_disorder(scenario: Scenario, disorder: Vec<f64>) -> Result<Self, RunError> {
        scenario.validate().map_err(|message| ScenarioError {
            origin: scenario.scenario.name.clone(),
            message: message.to_string(),
        })?;
        let drive = scenario.drive();
        let handler = scenario
            .solver
            .as_solver()
            .build(disorder.clone(), &drive)?;
        let kernel = Kernel::new(scenario.cascade.clone(), drive);
        let rupture_rng = rng::stream(scenario.scenario.seed, Stream::Rupture);
        Ok(Self {
            scenario_toml: scenario.resolved_toml(),
            scenario,
            disorder,
            handler,
            kernel,
            rupture_rng,
        })
    }

    /// Rebuild the simulation a log was written by: its header's scenario
    /// (checked against the header's hash, and against this machine's memory
    /// and the tick bound like any scenario; `allow` lifts those) and its
    /// logged disorder.
    pub fn from_log(
        contents: &LogContents,
        allow: crate::resources::Allowances,
    ) -> Result<Self, FromLogError> {
        let h = &contents.header;
        let computed = fnv64(h.scenario_toml.as_bytes());
        if computed != h.scenario_hash {
            return Err(FromLogError::Hash {
                computed,
                recorded: h.scenario_hash,
            });
        }
        let scenario =
            Scenario::from_toml(&h.scenario_toml, "log header").map_err(FromLogError::Scenario)?;
        scenario.check_resources(1, allow)?;
        Self::with_disorder(scenario, contents.disorder.clone())
            .map_err(|e| FromLogError::Build(Box::new(e)))
    }

    /// The log header of this simulation.
    pub fn header(&self) -> LogHeader {
        LogHeader {
            crate_version: env!("CARGO_PKG_VERSION").to_string(),
            model: self.handler.model().to_string(),
            scenario_name: self.scenario.scenario.name.clone(),
            scenario_hash: fnv64(self.scenario_toml.as_bytes()),
            scenario_toml: self.scenario_toml.clone(),
            seed: self.scenario.scenario.seed,
            element_count: self.handler.element_count() as u64,
            observable_names: self.handler.observable_names(),
        }
    }

    /// Continue from `checkpoint` instead of from tick 0: the kernel's totals,
    /// the rupture stream and the handler's state after its tick. The
    /// simulation must be the one the checkpoint's log was written by
    /// ([`Simulation::from_log`]).
    pub fn restore(&mut self, checkpoint: &Checkpoint) -> Result<(), StateError> {
        self.handler.restore_state(&checkpoint.handler)?;
        self.kernel.restore(&checkpoint.scheduler);
        self.rupture_rng = checkpoint.scheduler.rupture_rng.clone();
        Ok(())
    }

    /// Run to the end, handing every tick to `sink`.
    pub fn run(&mut self, sink: &mut dyn TickSink<dyn Model>) -> Result<RunEnd, KernelError> {
        let _span = tracing::info_span!(
            "run",
            scenario = %self.scenario.scenario.name,
            seed = self.scenario.scenario.seed
        )
        .entered();
        self.kernel
            .run(self.handler.as_mut(), &mut self.rupture_rng, sink)
    }

    /// Run into a log: header, disorder, one frame per tick (also handed to
    /// `extra`), a checkpoint frame every `output.checkpoint_every` ticks,
    /// and the end frame — also when the kernel stops on an error, whose
    /// message is then the end reason.
    pub fn run_logged(
        &mut self,
        log: &mut LogWriter,
        extra: &mut dyn TickSink<dyn Model>,
    ) -> Result<RunEnd, RunError> {
        let path = log.path().to_path_buf();
        let io = |source| RunError::io(&path, source);
        log.set_checkpoints(self.scenario.checkpoint_every());
        log.write_frame(&Frame::Header(self.header())).map_err(io)?;
        log.write_frame(FrameRef::Disorder(&self.disorder))
            .map_err(io)?;
        self.disorder = Vec::new();
        let mut tee = Tee(log, extra);
        let end = match self.run(&mut tee) {
            Ok(end) => end,
            Err(e) => {
                tracing::error!("{e}");
                self.kernel
                    .end(self.handler.as_ref(), EndReason::Error(e.to_string()))
            }
        };
        log.write_frame(FrameRef::End(&end)).map_err(io)?;
        Ok(end)
    }
}

/// Hands each tick to the log, then to a second sink; writes the log's
/// checkpoint frames.
struct Tee<'a>(&'a mut LogWriter, &'a mut dyn TickSink<dyn Model>);

impl TickSink<dyn Model> for Tee<'_> {
    fn record_tick(&mut self, record: &TickRecord) -> Result<(), SinkError> {
        self.0.append_tick(record).map_err(SinkError::failed)?;
        self.1.record_tick(record)
    }

    /// The log's part size when the second sink takes chunks too.
    fn event_chunk(&self) -> Option<usize> {
        let log = TickSink::<dyn Model>::event_chunk(&*self.0)?;
        Some(log.min(self.1.event_chunk()?))
    }

    fn record_events(&mut self, tick: u64, events: &[RuptureEvent]) -> Result<(), SinkError> {
        self.0
            .append_part(tick, events)
            .map_err(SinkError::failed)?;
        self.1.record_events(tick, events)
    }

    fn observe(
        &mut self,
        record: &TickRecord,
        handler: &(dyn Model + 'static),
    ) -> Result<(), SinkError> {
        self.1.observe(record, handler)
    }

    fn checkpoint_due(&self, record: &TickRecord) -> bool {
        self.0.checkpoint_due(record.tick)
    }

    fn checkpoint(
        &mut self,
        scheduler: &SchedulerState,
        handler: &(dyn Model + 'static),
    ) -> Result<(), SinkError> {
        let state = handler.save_state().map_err(SinkError::failed)?;
        let checkpoint = Checkpoint {
            scheduler: scheduler.clone(),
            handler: state,
        };
        let path = self.0.path().to_path_buf();
        self.0
            .write_frame(FrameRef::Checkpoint(&checkpoint))
            .map_err(|source| {
                SinkError::failed(crate::kernel::log::AppendError { path, source })
            })?;
        // After the log frame: a kill in between leaves the outputs' state
        // of an earlier checkpoint, which the resume then starts from.
        self.1.checkpoint(scheduler, handler)
    }
}
