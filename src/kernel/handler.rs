//! The handler trait: what every solver answers to the kernel.
//!
//! A handler owns its physical state (stiffnesses, thresholds, fields); the
//! kernel owns the clock, the queues, the random streams and the log. The
//! kernel calls, for each drive tick:
//!
//! ```text
//! apply_drive(time, load) → equilibrate() → exceedances()
//! while the cascade queue is not empty:
//!     rupture(element, new_threshold) for the elements the policy selects
//!     equilibrate() → exceedances()
//! observables()
//! ```
//!
//! A handler must be deterministic: the same calls give the same answers, and
//! [`Handler::exceedances`] must report *every* intact element whose stress
//! exceeds its threshold at the current equilibrium (the kernel replaces its
//! cascade queue by the report, so an element missing from it is no longer
//! considered exceeding).

use rand_pcg::Pcg64;

use super::checkpoint::{HandlerState, StateError};
use super::config::ConfigError;

/// Index of a rupturable element (a fiber, a truss, a cohesive bond).
pub type ElementId = u64;

/// An element whose stress exceeds its threshold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exceedance {
    /// The element.
    pub element: ElementId,
    /// Its current stress (in the model's stress measure).
    pub stress: f64,
    /// Its current threshold.
    pub threshold: f64,
}

impl Exceedance {
    /// Exceedance ratio stress / threshold: the cascade-queue priority.
    pub fn ratio(&self) -> f64 {
        self.stress / self.threshold
    }
}

/// A plain scan for [`Handler::exceedances`]: every element of `0..n` for
/// which `state(e)` gives (stress, threshold) — i.e. it is intact — and whose
/// stress exceeds its threshold.
pub fn scan_exceedances(
    n: usize,
    out: &mut Vec<Exceedance>,
    state: impl Fn(usize) -> Option<(f64, f64)>,
) {
    for e in 0..n {
        if let Some((stress, threshold)) = state(e)
            && stress > threshold
        {
            out.push(Exceedance {
                element: e as ElementId,
                stress,
                threshold,
            });
        }
    }
}

/// [`Handler::exceedance_of`] from the same `state` as [`scan_exceedances`].
pub fn exceedance_from(
    element: ElementId,
    n: usize,
    state: impl Fn(usize) -> Option<(f64, f64)>,
) -> Option<Exceedance> {
    let e = usize::try_from(element).ok().filter(|&e| e < n)?;
    state(e).map(|(stress, threshold)| Exceedance {
        element,
        stress,
        threshold,
    })
}

/// The maximum of `exceedances` in the cascade queue's order (largest ratio,
/// then lowest element id).
pub fn most_exceeding_of(exceedances: &[Exceedance]) -> Option<Exceedance> {
    exceedances.iter().copied().max_by(|a, b| {
        a.ratio()
            .total_cmp(&b.ratio())
            .then(b.element.cmp(&a.element))
    })
}

/// A report of exceeding elements as positions of a handler's ranking
/// ([`Handler::exceedance_range`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExceedanceRange {
    /// First position.
    pub start: usize,
    /// One past the last position.
    pub end: usize,
    /// The stress of every element of the range.
    pub stress: f64,
}

impl ExceedanceRange {
    /// Number of exceeding elements.
    pub fn len(&self) -> usize {
        self.end.saturating_sub(self.start)
    }

    /// True when no element exceeds.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The exact drive level at which the next intact element reaches its threshold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trigger {
    /// Drive level (load) that brings `element` exactly to its threshold.
    pub load: f64,
    /// The element brought to its threshold.
    pub element: ElementId,
}

/// What a rupture did to an element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RuptureOutcome {
    /// Number of damage events the element has suffered, this one included.
    pub damage_after: u32,
    /// Stiffness (modulus) after the event; 0 when broken.
    pub stiffness_after: f64,
}

/// A handler could not do what the kernel asked.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HandlerError {
    /// An element id that does not exist or cannot rupture (already broken).
    #[error("element {element}: {what}")]
    Element {
        /// The element.
        element: ElementId,
        /// What is wrong with it.
        what: ElementFault,
    },
    /// The model cannot be built from its configuration.
    #[error("{0}")]
    Config(#[from] ConfigError),
    /// The initial thresholds do not fit the model.
    #[error("{got} thresholds for {expected} {elements}")]
    Disorder {
        /// Thresholds the model needs.
        expected: usize,
        /// Thresholds given.
        got: usize,
        /// What the elements are (`trusses`, `fibers`, …).
        elements: &'static str,
    },
    /// The time integrator cannot be set up (its parameters with the drive's Δt).
    #[error("time integration: {0}")]
    Integrator(ErrorSource),
    /// A drive level the model cannot take.
    #[error("drive: {0}")]
    Drive(#[from] DriveError),
    /// The equilibrium could not be computed (non-finite result, no convergence).
    #[error("equilibrium: {0}")]
    Equilibrium(#[from] EquilibriumError),
    /// The model's equilibrium system cannot be factored: it is singular or
    /// has the wrong inertia (the factorization's error is the source).
    #[error("equilibrium: the {model} system is singular or indefinite ({source}); {hint}")]
    Singular {
        /// The model.
        model: &'static str,
        /// What it means for the model (which part lost its support).
        hint: &'static str,
        /// The factorization's error.
        source: ErrorSource,
    },
}

/// Why an element cannot take a rupture event (a log that does not fit the
/// model, or a handler asked for something its law does not allow).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ElementFault {
    /// An id beyond the model's elements.
    #[error("no such {element} (the {model} has {count})")]
    NoSuch {
        /// What the elements are (`truss`, `fiber`, …).
        element: &'static str,
        /// The model (`lattice`, `bundle`, …).
        model: &'static str,
        /// How many elements it has.
        count: usize,
    },
    /// An element that is already out (broken, released).
    #[error("the {element} is already {state}")]
    Gone {
        /// What the element is.
        element: &'static str,
        /// Its state (`broken`, `released`).
        state: &'static str,
    },
    /// An initial threshold that is not a finite number ≥ 0.
    #[error("threshold {0} is not a finite number ≥ 0")]
    BadThreshold(f64),
    /// A new threshold where the law gives none, none where it needs one, or
    /// another value than the law's.
    #[error("{law}, but the event gives {given:?}")]
    NewThreshold {
        /// What the element's law prescribes after this event.
        law: String,
        /// The new threshold the event carries.
        given: Option<f64>,
    },
    /// An element the model's rule does not let rupture now.
    #[error("only {allowed} can rupture")]
    NotAllowed {
        /// Which element can.
        allowed: String,
    },
}

/// A drive the model cannot take.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DriveError {
    /// A load that is NaN or infinite.
    #[error("non-finite load {0}")]
    NonFiniteLoad(f64),
    /// A load outside the model's range.
    #[error("the {model} takes {valid} (got {load})")]
    LoadRange {
        /// The model.
        model: &'static str,
        /// The loads it takes.
        valid: &'static str,
        /// The load asked for.
        load: f64,
    },
    /// A time step other than the one the model was built for.
    #[error("the {model} was built for time steps of {built} s, the drive advanced {advanced} s")]
    TimeStep {
        /// The model.
        model: &'static str,
        /// The step it was built for.
        built: f64,
        /// The step the drive took.
        advanced: f64,
    },
    /// A drive mode the model does not support.
    #[error("{why}")]
    Unsupported {
        /// The model.
        model: &'static str,
        /// Why, and what to use instead.
        why: &'static str,
    },
}

/// An equilibrium that could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EquilibriumError {
    /// A solution component that is NaN or infinite.
    #[error("{what} {index} of the {model} solution is {value}{hint}")]
    NonFinite {
        /// The model.
        model: &'static str,
        /// What the components are (`unknown`, `DOF`).
        what: &'static str,
        /// The component.
        index: usize,
        /// Its value.
        value: f64,
        /// What it usually means (may be empty).
        hint: &'static str,
    },
    /// A nonlinear iteration that did not converge.
    #[error(
        "{model} at t = {time}: the {iteration} did not converge in {iterations} iterations ({hint})"
    )]
    NotConverged {
        /// The model.
        model: &'static str,
        /// Simulation time of the step.
        time: f64,
        /// Which iteration.
        iteration: &'static str,
        /// Iterations done.
        iterations: usize,
        /// What to change.
        hint: &'static str,
    },
    /// A linear solve that failed.
    #[error("{model} at t = {time}: {source} ({hint})")]
    Solve {
        /// The model.
        model: &'static str,
        /// Simulation time of the step.
        time: f64,
        /// The solver's error.
        source: ErrorSource,
        /// What it usually means.
        hint: &'static str,
    },
}

/// A lower layer's error kept whole as the source of a kernel error
/// (cloneable, and compared by its message).
#[derive(Debug, Clone, thiserror::Error)]
#[error(transparent)]
pub struct ErrorSource(pub std::sync::Arc<dyn std::error::Error + Send + Sync>);

impl ErrorSource {
    /// Keep `e` as a source.
    pub fn new(e: impl std::error::Error + Send + Sync + 'static) -> Self {
        Self(std::sync::Arc::new(e))
    }
}

impl PartialEq for ErrorSource {
    fn eq(&self, other: &Self) -> bool {
        self.0.to_string() == other.0.to_string()
    }
}

/// A solver registered with the kernel as the handler of drive and cascade events.
///
/// It holds only what the scheduler calls (and the observables it logs);
/// what a model writes besides the log (series, profiles, fields) is the
/// output layer's own trait (`output::ModelOutput`); the kernel never sees it.
pub trait Handler {
    /// Name of the model (`fiber_bundle`, `lattice`, …).
    fn model(&self) -> &'static str;

    /// Number of rupturable elements; element ids are `0..element_count()`.
    fn element_count(&self) -> usize;

    /// Set the external drive (load) for a new tick at simulation time `time`.
    fn apply_drive(&mut self, time: f64, load: f64) -> Result<(), HandlerError>;

    /// For the quasi-static extremal drive: the drive level that brings the
    /// most critical intact element exactly to its threshold in the next
    /// tick, using that the response is affine in the load. `None` when no
    /// intact element can be brought to its threshold. The kernel calls it
    /// before every tick of that drive, live and in replay alike, so a
    /// handler may use its solver here.
    fn load_to_next_threshold(&mut self) -> Result<Option<Trigger>, HandlerError>;

    /// Re-equilibrate at the current drive level after a drive change or a
    /// rupture iteration.
    fn equilibrate(&mut self) -> Result<(), HandlerError>;

    /// Append every intact element whose stress exceeds its threshold.
    fn exceedances(&self, out: &mut Vec<Exceedance>);

    /// The most exceeding element, in the cascade queue's order (largest
    /// ratio, then lowest id): what the `extremal` policy ruptures next. The
    /// default scans [`Handler::exceedances`]; a handler may answer faster,
    /// but must give exactly the same element.
    fn most_exceeding(&self) -> Option<Exceedance> {
        let mut all = Vec::new();
        self.exceedances(&mut all);
        most_exceeding_of(&all)
    }

    /// The report of [`Handler::exceedances`] as a range of a ranking the
    /// handler keeps, when it can give one: the exceeding elements are
    /// exactly those at positions `start..end` of the ranking, all at stress
    /// `stress`, in non-increasing order of their ratio stress/threshold.
    /// The kernel then reads them in chunks ([`Handler::ranked_exceedances`])
    /// instead of holding one entry per exceeding element. Default: `None`.
    fn exceedance_range(&self) -> Option<ExceedanceRange> {
        None
    }

    /// Append the exceedances at `positions` (within `range.start..range.end`)
    /// of the ranking of `range`, a report of [`Handler::exceedance_range`];
    /// called until the next equilibration, also after some of them ruptured
    /// (the ranking must not change in between). Required with it.
    fn ranked_exceedances(
        &self,
        _range: &ExceedanceRange,
        _positions: std::ops::Range<usize>,
        _out: &mut Vec<Exceedance>,
    ) {
    }

    /// Stress and threshold of one intact element (`None` if broken or unknown).
    fn exceedance_of(&self, element: ElementId) -> Option<Exceedance>;

    /// The threshold the element will get after its next rupture, drawn from
    /// `rng`; `None` (and no draw) when that rupture breaks it for good.
    fn redraw_threshold(&self, element: ElementId, rng: &mut Pcg64) -> Option<f64>;

    /// Damage the element and give it `new_threshold` (as drawn by
    /// [`Handler::redraw_threshold`] or read from a log).
    fn rupture(
        &mut self,
        element: ElementId,
        new_threshold: Option<f64>,
    ) -> Result<RuptureOutcome, HandlerError>;

    /// Apply a logged rupture to the element state alone (stiffness, damage,
    /// threshold), leaving fields and solver untouched, so that a replay can
    /// check the events without solving; the outcome must be the one
    /// [`Handler::rupture`] gives. After it the handler serves only
    /// [`Handler::element_digest`]. `None` (the default): the model has no
    /// such split, and a replay re-solves.
    fn book_rupture(
        &mut self,
        element: ElementId,
        new_threshold: Option<f64>,
    ) -> Option<Result<RuptureOutcome, HandlerError>> {
        let _ = (element, new_threshold);
        None
    }

    /// Digest of the element state the logged events determine (stiffness,
    /// threshold, damage of every element); `None` where
    /// [`Handler::book_rupture`] is `None`.
    fn element_digest(&self) -> Option<u64> {
        None
    }

    /// True when the system has failed completely and the run should stop.
    fn is_collapsed(&self) -> bool;

    /// True when the handler's own breakdown criterion has been met after
    /// the ticks so far and the run should stop (ends with
    /// `EndReason::Breakdown`). The kernel asks between ticks; a handler
    /// must answer the same whether the ticks were run live, replayed or
    /// continued from a checkpoint. Default: never.
    fn broke_down(&mut self) -> bool {
        false
    }

    /// Names of the per-tick observables, in the order of [`Handler::observables`].
    fn observable_names(&self) -> Vec<String>;

    /// Observables at the current equilibrium (probe pressures, energies, …).
    fn observables(&self) -> Vec<f64>;

    /// [`Handler::observables`] appended to `out` (the kernel's per-tick
    /// call; a handler may override it to avoid the allocation).
    fn observables_into(&self, out: &mut Vec<f64>) {
        out.extend(self.observables());
    }

    /// Digest of the complete physical state, for replay checks.
    fn state_digest(&self) -> u64;

    /// The handler's full state between two ticks, for a checkpoint frame:
    /// everything that a handler rebuilt from the scenario and the initial
    /// disorder needs to continue bit for bit. The default: no checkpoints.
    fn save_state(&self) -> Result<HandlerState, StateError> {
        Err(StateError::Unsupported {
            model: self.model().to_string(),
        })
    }

    /// Continue from `state` (saved by [`Handler::save_state`] of the same
    /// model, built from the same scenario and disorder).
    fn restore_state(&mut self, state: &HandlerState) -> Result<(), StateError> {
        let _ = state;
        Err(StateError::Unsupported {
            model: self.model().to_string(),
        })
    }
}
