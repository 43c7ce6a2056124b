//! The rupture kernel: an event-driven, two-timescale scheduler that knows
//! nothing about physics.
//!
//! # The self-organization rule
//!
//! Peruzzo et al. show that fracture in saturated media self-organizes
//! (stepwise advance, power-law avalanches) only when (i) the external drive is
//! much slower than rupture propagation and (ii) the next load increment is
//! applied only after the internal rupture cascade is over, with no limit on
//! crack velocity (PHYSICS.md §1). The kernel makes that rule its architecture.
//!
//! # Two timescales
//!
//! * The **drive** is planned one tick ([`queue::DriveTick`]) at a time on
//!   the slow timescale, once the cascade of the previous tick is over: the
//!   next drive level may depend on the state the cascade left (the extremal
//!   drive), so the kernel never holds more than one tick and needs no drive
//!   priority queue.
//! * The **cascade queue** ([`queue::CascadeQueue`]) holds threshold-exceedance
//!   events on the fast timescale, keyed by element id, with priority
//!   `exceedance = stress / threshold`; ties are broken by the lower element
//!   id. The order is total, so the cascade does not depend on the order in
//!   which a handler reports its exceedances.
//!
//! # Contract (tested in `tests/kernel.rs` and the unit tests of [`scheduler`])
//!
//! 1. **A drive tick is queued only when the cascade queue is empty.**
//!    [`scheduler::Kernel`] refuses to queue a tick otherwise
//!    ([`KernelError::TickWhileCascading`]); the run loop never tries.
//! 2. **Inside a tick** the handler applies the drive and equilibrates, then
//!    reports every element that exceeds its threshold. While the cascade
//!    queue is non-empty the kernel runs a *rupture iteration*: it ruptures
//!    elements according to the [`CascadePolicy`], asks the handler to
//!    re-equilibrate at the *same* drive level, and replaces the queue by the
//!    handler's new report (under `extremal`, only its most exceeding
//!    element, [`Handler::most_exceeding`], which is all that policy needs).
//! 3. **No velocity restriction**: any number of elements may rupture in one
//!    tick and any number of iterations may run, up to the safety bound
//!    `max_iterations`; reaching it stops the run with
//!    [`KernelError::CascadeBound`] naming the tick. A cascade is never
//!    silently truncated.
//! 4. **Continuity**: the next tick starts from the equilibrium reached at the
//!    end of the previous one. The kernel never resets handler state.
//! 5. **Randomness** comes only from the kernel's named streams
//!    ([`rng::Stream`]): the initial disorder from `Disorder`, thresholds
//!    redrawn at a rupture from `Rupture`. Every redrawn threshold is recorded
//!    in the event, so a replay needs no random numbers.
//! 6. **Logging**: every tick, quiet or not, is handed to the [`TickSink`]
//!    exactly once, after its cascade is over and before the next tick is
//!    queued; a sink that asks for it ([`TickSink::event_chunk`]) takes a
//!    large tick's events in chunks while its cascade runs, and the record
//!    then holds the rest (the log's part frames). The binary log ([`log`]) appends one checksummed frame per tick
//!    and group-commits whole frames ([`log::CommitBound`]), so a run killed
//!    at any moment leaves a log that is valid up to its last complete frame
//!    and lacks at most one bound's worth of the last ticks.
//!
//! An *avalanche* is the set of ruptures of one tick; its size is the number
//! of rupture events and its duration the number of rupture iterations. Each
//! tick runs inside a `tracing` span named `avalanche` (fields `tick`, `time`,
//! `load`, `size`, `iterations`; the CLI stamps log lines with its `time`);
//! each rupture is a TRACE event inside it.

pub mod checkpoint;
pub mod config;
pub mod digest;
pub mod event;
pub mod handler;
pub mod log;
pub mod queue;
pub mod rng;
pub mod scheduler;

pub use checkpoint::{Checkpoint, HandlerState, SchedulerState, StateError};
pub use config::ConfigError;
pub use event::{EndReason, RunEnd, RuptureEvent, TickRecord};
pub use handler::{
    DriveError, ElementFault, ElementId, EquilibriumError, ErrorSource, Exceedance,
    ExceedanceRange, Handler, HandlerError, RuptureOutcome, Trigger, exceedance_from,
    most_exceeding_of, scan_exceedances,
};
pub use scheduler::{
    CascadeConfig, CascadePolicy, DriveMode, Kernel, KernelError, SinkError, ThresholdSource,
    TickSink,
};
