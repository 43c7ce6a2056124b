//! The two-timescale run loop (see the contract in the [kernel](super) docs).

use super::config::ConfigError;
use serde::{Deserialize, Serialize};
use tracing::field::Empty;

use rand_pcg::Pcg64;

use super::checkpoint::SchedulerState;
use super::event::{EndReason, RunEnd, RuptureEvent, TickRecord};
use super::handler::{
    ErrorSource, Exceedance, ExceedanceRange, Handler, HandlerError, RuptureOutcome,
};
use super::queue::{CascadeQueue, DriveTick};

/// Which exceeding elements rupture in one rupture iteration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CascadePolicy {
    /// Every exceeding element ruptures in the same iteration, then the
    /// handler re-equilibrates (the paper's rule, its Fig. 7).
    #[default]
    All,
    /// Only the most exceeding element ruptures per iteration.
    Extremal,
}

/// Reports of at least this many exceedances that a handler gives as a range
/// of its ranking ([`Handler::exceedance_range`]) are read in chunks instead
/// of held whole.
const RANGE_MIN: usize = 1 << 12;
/// Exceedances read from a range at a time (more when a tie of the ratio
/// would be cut).
const RANGE_CHUNK: usize = 1 << 12;

/// Default safety bound on rupture iterations in one tick.
pub const DEFAULT_MAX_ITERATIONS: u32 = 10_000_000;

/// Relative slack on a schedule's `end_time`: the tick whose time n·dt
/// equals `end_time` up to round-off is run (and counted as planned).
pub const END_TIME_SLACK: f64 = 1e-12;

/// How far below its threshold (relative) the extremal drive's trigger may
/// land by round-off of the affine load and still rupture.
pub const TRIGGER_SLACK: f64 = 1e-9;

/// Relative tolerance of comparisons between simulation times (time
/// stations, a handler's time step), which accumulate round-off of n·dt.
pub const TIME_TOLERANCE: f64 = 1e-9;

fn default_max_iterations() -> u32 {
    DEFAULT_MAX_ITERATIONS
}

/// How cascades run (`[cascade]` in a scenario).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CascadeConfig {
    /// Rupture policy inside an iteration.
    #[serde(default)]
    pub policy: CascadePolicy,
    /// Safety bound on iterations per tick; reaching it stops the run with an error.
    #[serde(default = "default_max_iterations")]
    pub max_iterations: u32,
}

impl Default for CascadeConfig {
    fn default() -> Self {
        Self {
            policy: CascadePolicy::default(),
            max_iterations: DEFAULT_MAX_ITERATIONS,
        }
    }
}

fn one() -> f64 {
    1.0
}

/// How the load is driven on the slow timescale (`[drive]` in a scenario).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "mode", rename_all = "kebab-case", deny_unknown_fields)]
pub enum DriveMode {
    /// A fixed schedule: tick n applies `initial + n·increment` at time `n·dt`.
    Schedule {
        /// Drive level before the first tick.
        #[serde(default)]
        initial: f64,
        /// Drive increment per tick.
        increment: f64,
        /// Simulation time per tick.
        #[serde(default = "one")]
        dt: f64,
        /// Number of ticks (at least one of `ticks`, `end_time`).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        ticks: Option<u64>,
        /// Last simulation time (at least one of `ticks`, `end_time`).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        end_time: Option<f64>,
    },
    /// Each tick raises the load exactly to the threshold of the next element
    /// to rupture (the infinitely slow drive of requirement i).
    QuasistaticExtremal {
        /// Simulation time per tick.
        #[serde(default = "one")]
        dt: f64,
        /// Optional bound on the number of ticks.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        max_ticks: Option<u64>,
    },
}

impl DriveMode {
    /// Check the parameters; the error names the key and what would be valid.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let positive = |key: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(ConfigError::NotPositive {
                    key: format!("drive.{key}"),
                    value: v,
                })
            }
        };
        match *self {
            DriveMode::Schedule {
                initial,
                increment,
                dt,
                ticks,
                end_time,
            } => {
                if !initial.is_finite() {
                    return Err(ConfigError::NotFinite {
                        key: "drive.initial".into(),
                        value: initial,
                    });
                }
                if !increment.is_finite() {
                    return Err(ConfigError::rule(
                        "drive.increment",
                        format!(
                            "drive.increment must be finite (got {increment}); 0 holds the load constant while time advances"
                        ),
                    ));
                }
                positive("dt", dt)?;
                if let Some(t) = end_time {
                    positive("end_time", t)?;
                }
                match (ticks, end_time) {
                    (None, None) => Err(ConfigError::rule(
                        "drive.mode",
                        "drive.mode = \"schedule\" needs drive.ticks or drive.end_time",
                    )),
                    (Some(0), _) => Err(ConfigError::rule(
                        "drive.ticks",
                        "drive.ticks must be ≥ 1 (got 0)",
                    )),
                    _ if self.planned_ticks() == Some(0) => Err(ConfigError::rule(
                        "drive.end_time",
                        format!(
                            "drive.end_time = {} is shorter than one drive.dt = {dt}: no drive tick would run (tick n runs at time n·dt ≤ end_time)",
                            end_time.unwrap_or(0.0)
                        ),
                    )),
                    _ => Ok(()),
                }
            }
            DriveMode::QuasistaticExtremal { dt, max_ticks } => {
                positive("dt", dt)?;
                if max_ticks == Some(0) {
                    return Err(ConfigError::rule(
                        "drive.max_ticks",
                        "drive.max_ticks must be ≥ 1 (got 0)",
                    ));
                }
                Ok(())
            }
        }
    }

    /// Total number of ticks when known in advance (for progress bars).
    pub fn planned_ticks(&self) -> Option<u64> {
        match *self {
            DriveMode::Schedule {
                dt,
                ticks,
                end_time,
                ..
            } => {
                let by_time = end_time.map(|t| (t / dt * (1.0 + END_TIME_SLACK)).floor() as u64);
                match (ticks, by_time) {
                    (Some(a), Some(b)) => Some(a.min(b)),
                    (a, b) => a.or(b),
                }
            }
            DriveMode::QuasistaticExtremal { max_ticks, .. } => max_ticks,
        }
    }
}

/// Where the thresholds of ruptured elements come from.
pub enum ThresholdSource<'a> {
    /// Drawn live by the handler from the kernel's rupture stream.
    Live(&'a mut Pcg64),
    /// Taken from logged events (replay of an avalanche); the cascade must
    /// rupture exactly the logged elements, in the logged order.
    Logged {
        /// The logged events of the tick.
        events: &'a [RuptureEvent],
        /// How many of them have been used.
        cursor: usize,
    },
}

/// Receives every tick record, in order, once its cascade is over.
///
/// `H` is the type of the handler the kernel runs: a sink may look at it
/// after each tick through whatever traits `H` has besides [`Handler`] (the
/// output layer's field output), which the kernel itself never calls.
pub trait TickSink<H: ?Sized = dyn Handler> {
    /// Take one tick record; an error stops the run.
    fn record_tick(&mut self, record: &TickRecord) -> Result<(), SinkError>;

    /// At most this many rupture events of one tick need be held for the
    /// sink: a tick with more hands them to [`TickSink::record_events`], in
    /// order, in chunks of exactly this many as its cascade produces them,
    /// and [`TickSink::record_tick`] then gets the record with the rest.
    /// `None` (the default): every tick whole. A sink that takes chunks of
    /// any size (it only counts events) says `Some(usize::MAX)`; a sink made
    /// of several says the smallest of theirs, or `None` if one does.
    fn event_chunk(&self) -> Option<usize> {
        None
    }

    /// Take the next chunk of events of tick `tick`, whose cascade is still
    /// running (only called when [`TickSink::event_chunk`] is `Some`).
    fn record_events(&mut self, _tick: u64, _events: &[RuptureEvent]) -> Result<(), SinkError> {
        Ok(())
    }

    /// Look at the handler's state at the end of the tick just recorded
    /// (field output at time stations); read-only, an error stops the run.
    fn observe(&mut self, _record: &TickRecord, _handler: &H) -> Result<(), SinkError> {
        Ok(())
    }

    /// True when the sink wants a checkpoint after the tick just observed.
    fn checkpoint_due(&self, _record: &TickRecord) -> bool {
        false
    }

    /// Take a checkpoint after the tick just observed: the scheduler's state
    /// and the handler's, which the sink saves through the handler (the
    /// kernel carries no handler state of its own).
    fn checkpoint(&mut self, _scheduler: &SchedulerState, _handler: &H) -> Result<(), SinkError> {
        Ok(())
    }
}

/// Why a [`TickSink`] stopped the run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SinkError {
    /// The sink could not keep the tick (the log or a run's files could
    /// not be written); the sink's own error is the source.
    #[error(transparent)]
    Failed(ErrorSource),
    /// The sink has seen all it needs (a verifier at its first difference).
    #[error("stop")]
    Stop,
}

impl SinkError {
    /// The sink's own error `e`.
    pub fn failed(e: impl std::error::Error + Send + Sync + 'static) -> Self {
        SinkError::Failed(ErrorSource::new(e))
    }
}

impl<H: ?Sized> TickSink<H> for Vec<TickRecord> {
    fn record_tick(&mut self, record: &TickRecord) -> Result<(), SinkError> {
        self.push(record.clone());
        Ok(())
    }
}

/// A sink that keeps nothing (runs measured only by their totals).
pub struct NullSink;

impl<H: ?Sized> TickSink<H> for NullSink {
    fn record_tick(&mut self, _: &TickRecord) -> Result<(), SinkError> {
        Ok(())
    }
}

/// Why the kernel stopped a run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KernelError {
    /// Contract 1: a drive tick was queued while the cascade queue was not empty.
    #[error(
        "tick {tick}: a drive tick may only be queued when the cascade is over ({queued} exceedances still queued)"
    )]
    TickWhileCascading {
        /// The tick that was refused.
        tick: u64,
        /// Exceedances still in the cascade queue.
        queued: usize,
    },
    /// Contract 3: the safety bound on iterations per tick was reached.
    #[error(
        "tick {tick}: the cascade did not end within cascade.max_iterations = {iterations} iterations ({queued} elements still exceed); raise the bound or check the model"
    )]
    CascadeBound {
        /// The tick whose cascade did not end.
        tick: u64,
        /// The bound that was reached.
        iterations: u32,
        /// Exceedances still queued.
        queued: usize,
    },
    /// The handler reported another number of observables than it named.
    #[error(
        "tick {tick}: the model reported {values} observables but names {names} (a bug in the model's observable_names/observables)"
    )]
    ObservableCount {
        /// The tick.
        tick: u64,
        /// Number of names.
        names: usize,
        /// Number of values.
        values: usize,
    },
    /// The handler failed.
    #[error("tick {tick}: {source}")]
    Handler {
        /// The tick.
        tick: u64,
        /// What the handler said.
        source: HandlerError,
    },
    /// The drive produced a non-finite load.
    #[error("tick {tick}: the drive produced a non-finite load {load}")]
    NonFiniteDrive {
        /// The tick.
        tick: u64,
        /// The load.
        load: f64,
    },
    /// The tick sink (log writer, verifier) refused a record.
    #[error("tick {tick}: {source}")]
    Sink {
        /// The tick.
        tick: u64,
        /// What the sink said.
        source: SinkError,
    },
    /// The handler's exceedance range is not in the order it promises.
    #[error(
        "tick {tick}: the model's exceedance range is not in non-increasing order of stress/threshold, or not as long as announced (a bug in the model's exceedance_range/ranked_exceedances)"
    )]
    RangeOrder {
        /// The tick.
        tick: u64,
    },
    /// A replayed cascade differs from the logged one.
    #[error("tick {tick}, iteration {iteration}: {what}")]
    Diverged {
        /// The tick.
        tick: u64,
        /// The rupture iteration.
        iteration: u32,
        /// What differs.
        what: String,
    },
}

/// What to do after a cascade: queue this tick, or stop for this reason.
enum Plan {
    Tick(DriveTick),
    End(EndReason),
}

/// The event-driven scheduler: owns the drive tick and the cascade queue
/// and runs ticks against a handler.
pub struct Kernel {
    cascade_config: CascadeConfig,
    drive: DriveMode,
    /// The drive tick queued to run next: at most one, since the next
    /// drive level is planned only once the cascade of the last is over.
    next_tick: Option<DriveTick>,
    cascade: CascadeQueue,
    /// The handler's report, then the exceedances a rupture iteration takes
    /// from the queue (one buffer, swapped with the queue's: no copy).
    report: Vec<Exceedance>,
    /// The handler's last report when given as a range of its ranking
    /// (then `cascade` is empty): the queue is the range, read in chunks.
    range: Option<ExceedanceRange>,
    ticks: u64,
    avalanches: u64,
    events: u64,
    last_load: f64,
    /// Number of observable names the handler declared (read at the first tick).
    observable_count: Option<usize>,
}

impl Kernel {
    /// A kernel with empty queues, before tick 1.
    pub fn new(cascade_config: CascadeConfig, drive: DriveMode) -> Self {
        let last_load = match drive {
            DriveMode::Schedule { initial, .. } => initial,
            DriveMode::QuasistaticExtremal { .. } => 0.0,
        };
        Self {
            cascade_config,
            drive,
            next_tick: None,
            cascade: CascadeQueue::new(),
            report: Vec::new(),
            range: None,
            ticks: 0,
            avalanches: 0,
            events: 0,
            last_load,
            observable_count: None,
        }
    }

    /// Ticks processed, avalanches and rupture events so far.
    pub fn totals(&self) -> (u64, u64, u64) {
        (self.ticks, self.avalanches, self.events)
    }

    /// The scheduler's state between two ticks, with the rupture stream.
    pub fn state(&self, rupture_rng: &Pcg64) -> SchedulerState {
        SchedulerState {
            ticks: self.ticks,
            avalanches: self.avalanches,
            events: self.events,
            last_load: self.last_load,
            observable_count: self.observable_count.map(|n| n as u64),
            rupture_rng: rupture_rng.clone(),
        }
    }

    /// Continue after the tick of `state` (a checkpoint); the rupture stream
    /// to continue with is `state.rupture_rng`.
    pub fn restore(&mut self, state: &SchedulerState) {
        self.next_tick = None;
        self.cascade = CascadeQueue::new();
        self.range = None;
        self.report.clear();
        self.ticks = state.ticks;
        self.avalanches = state.avalanches;
        self.events = state.events;
        self.last_load = state.last_load;
        self.observable_count = state.observable_count.map(|n| n as usize);
    }

    /// Number of exceedances waiting in the cascade queue.
    pub fn cascade_len(&self) -> usize {
        self.cascade.len() + self.range.map_or(0, |r| r.len())
    }

    /// Queue a drive tick to run next (replacing one queued and not yet
    /// run). Refused while the cascade queue is not empty (contract 1).
    pub fn queue_drive_tick(&mut self, tick: DriveTick) -> Result<(), KernelError> {
        if self.cascade_len() > 0 {
            return Err(KernelError::TickWhileCascading {
                tick: tick.tick,
                queued: self.cascade_len(),
            });
        }
        self.next_tick = Some(tick);
        Ok(())
    }

    /// Queue an exceedance directly (for tests of the contract).
    pub fn queue_exceedance(&mut self, exceedance: Exceedance) {
        self.cascade.push(exceedance);
    }

    /// Decide the next tick from the drive mode and the handler's state.
    fn plan_next<H: Handler + ?Sized>(&self, handler: &mut H) -> Result<Plan, KernelError> {
        if handler.is_collapsed() {
            return Ok(Plan::End(EndReason::Collapse));
        }
        if handler.broke_down() {
            return Ok(Plan::End(EndReason::Breakdown));
        }
        let n = self.ticks + 1;
        match self.drive {
            DriveMode::Schedule {
                initial,
                increment,
                dt,
                ticks,
                end_time,
            } => {
                let time = n as f64 * dt;
                let past_end = end_time.is_some_and(|t| time > t * (1.0 + END_TIME_SLACK));
                if ticks.is_some_and(|m| n > m) || past_end {
                    return Ok(Plan::End(EndReason::ScheduleEnd));
                }
                Ok(Plan::Tick(DriveTick {
                    tick: n,
                    time,
                    load: initial + n as f64 * increment,
                    trigger: None,
                }))
            }
            DriveMode::QuasistaticExtremal { dt, max_ticks } => {
                if max_ticks.is_some_and(|m| n > m) {
                    return Ok(Plan::End(EndReason::ScheduleEnd));
                }
                let next = handler
                    .load_to_next_threshold()
                    .map_err(|source| KernelError::Handler { tick: n, source })?;
                Ok(match next {
                    None => Plan::End(EndReason::NoThreshold),
                    Some(trigger) => Plan::Tick(DriveTick {
                        tick: n,
                        time: n as f64 * dt,
                        // The drive never unloads: a trigger below the current
                        // load can only come from round-off.
                        load: trigger.load.max(self.last_load),
                        trigger: Some(trigger.element),
                    }),
                })
            }
        }
    }

    /// Run ticks until the drive ends or the system collapses; every tick
    /// record goes to `sink`. Thresholds are redrawn from `rupture_rng`.
    pub fn run<H: Handler + ?Sized>(
        &mut self,
        handler: &mut H,
        rupture_rng: &mut Pcg64,
        sink: &mut dyn TickSink<H>,
    ) -> Result<RunEnd, KernelError> {
        // One record, its buffers reused by every tick (no allocation per tick).
        let mut record = TickRecord {
            tick: 0,
            time: 0.0,
            load: 0.0,
            trigger: None,
            iterations: 0,
            events: Vec::new(),
            observables: Vec::new(),
        };
        let reason = loop {
            // Contract 1: we are between cascades here.
            match self.plan_next(handler)? {
                Plan::End(reason) => break reason,
                Plan::Tick(tick) => self.queue_drive_tick(tick)?,
            }
            let Some(tick) = self.next_tick.take() else {
                break EndReason::ScheduleEnd;
            };
            self.run_tick_streamed(
                handler,
                tick,
                &mut ThresholdSource::Live(rupture_rng),
                &mut record,
                Some(&mut *sink),
            )?;
            sink.record_tick(&record)
                .and_then(|()| sink.observe(&record, handler))
                .and_then(|()| {
                    if sink.checkpoint_due(&record) {
                        sink.checkpoint(&self.state(rupture_rng), handler)
                    } else {
                        Ok(())
                    }
                })
                .map_err(|source| KernelError::Sink {
                    tick: record.tick,
                    source,
                })?;
        };
        Ok(self.end(handler, reason))
    }

    /// The totals of the run so far, with `reason` and the handler's digest.
    pub fn end<H: Handler + ?Sized>(&self, handler: &H, reason: EndReason) -> RunEnd {
        RunEnd {
            ticks: self.ticks,
            avalanches: self.avalanches,
            events: self.events,
            reason,
            final_digest: handler.state_digest(),
        }
    }

    /// Replace the cascade queue by the handler's current report: every
    /// exceeding element under `all`, the most exceeding one under
    /// `extremal` (the only one that policy can rupture next).
    fn refill<H: Handler + ?Sized>(&mut self, handler: &H) {
        self.report.clear();
        self.range = None;
        match self.cascade_config.policy {
            CascadePolicy::All => match handler.exceedance_range() {
                Some(r) if r.len() >= RANGE_MIN => self.range = Some(r),
                _ => handler.exceedances(&mut self.report),
            },
            CascadePolicy::Extremal => self.report.extend(handler.most_exceeding()),
        }
        self.cascade.replace_with(&mut self.report);
    }

    /// Put a range report into the cascade queue whole (to queue the drive
    /// trigger beside it).
    fn hold_range<H: Handler + ?Sized>(&mut self, handler: &H) {
        if let Some(r) = self.range.take() {
            self.report.clear();
            handler.ranked_exceedances(&r, r.start..r.end, &mut self.report);
            self.cascade.replace_with(&mut self.report);
        }
    }

    /// The next chunk of the range `r` from position `from` into `out`, in
    /// the cascade queue's order (largest ratio first, a tie by the lower
    /// id; a tie is never cut between chunks); where the next chunk starts.
    /// `last` is the smallest ratio read so far from the range.
    fn range_chunk<H: Handler + ?Sized>(
        handler: &H,
        r: &ExceedanceRange,
        from: usize,
        out: &mut Vec<Exceedance>,
        last: &mut f64,
        tick: u64,
    ) -> Result<usize, KernelError> {
        let mut stop = (from + RANGE_CHUNK).min(r.end);
        handler.ranked_exceedances(r, from..stop, out);
        while stop < r.end && out.len() == stop - from {
            handler.ranked_exceedances(r, stop..stop + 1, out);
            match out.len() {
                k if k >= 2 && out[k - 1].ratio().total_cmp(&out[k - 2].ratio()).is_eq() => {
                    stop += 1
                }
                _ => {
                    out.pop();
                    break;
                }
            }
        }
        let key = |e: &Exceedance| super::queue::CascadeKey {
            ratio: e.ratio(),
            element: std::cmp::Reverse(e.element),
        };
        let ordered = out.len() == stop - from
            && out.first().is_none_or(|e| e.ratio() <= *last)
            && out.windows(2).all(|w| w[1].ratio() <= w[0].ratio());
        if !ordered {
            return Err(KernelError::RangeOrder { tick });
        }
        if !out.windows(2).all(|w| key(&w[0]) >= key(&w[1])) {
            out.sort_unstable_by_key(|e| std::cmp::Reverse(key(e)));
        }
        *last = out.last().map_or(*last, Exceedance::ratio);
        Ok(stop)
    }

    /// Run one drive tick and its whole cascade (contract 2–4).
    pub fn run_tick<H: Handler + ?Sized>(
        &mut self,
        handler: &mut H,
        tick: DriveTick,
        source: &mut ThresholdSource<'_>,
    ) -> Result<TickRecord, KernelError> {
        let mut record = TickRecord {
            tick: tick.tick,
            time: tick.time,
            load: tick.load,
            trigger: tick.trigger,
            iterations: 0,
            events: Vec::new(),
            observables: Vec::new(),
        };
        self.run_tick_into(handler, tick, source, &mut record)?;
        Ok(record)
    }

    /// [`Kernel::run_tick`] into `record`, whose buffers are reused: the
    /// per-tick path allocates nothing once they have grown.
    pub fn run_tick_into<H: Handler + ?Sized>(
        &mut self,
        handler: &mut H,
        tick: DriveTick,
        source: &mut ThresholdSource<'_>,
        record: &mut TickRecord,
    ) -> Result<(), KernelError> {
        self.run_tick_streamed(handler, tick, source, record, None)
    }

    /// [`Kernel::run_tick_into`], handing the events to `sink` in chunks
    /// while the cascade runs when it asks for them ([`TickSink::event_chunk`]):
    /// `record.events` then ends with only the events not handed over.
    fn run_tick_streamed<H: Handler + ?Sized>(
        &mut self,
        handler: &mut H,
        tick: DriveTick,
        source: &mut ThresholdSource<'_>,
        record: &mut TickRecord,
        mut sink: Option<&mut dyn TickSink<H>>,
    ) -> Result<(), KernelError> {
        let n = tick.tick;
        let chunk = sink
            .as_ref()
            .and_then(|s| s.event_chunk())
            .unwrap_or(usize::MAX);
        // Events of this tick handed to the sink already.
        let mut streamed = 0usize;
        let mut events = std::mem::take(&mut record.events);
        events.clear();
        if !tick.load.is_finite() {
            return Err(KernelError::NonFiniteDrive {
                tick: n,
                load: tick.load,
            });
        }
        let h = |source| KernelError::Handler { tick: n, source };
        let span = tracing::debug_span!(
            "avalanche",
            tick = n,
            time = tick.time,
            load = tick.load,
            size = Empty,
            iterations = Empty
        );
        let _entered = span.enter();

        handler.apply_drive(tick.time, tick.load).map_err(h)?;
        handler.equilibrate().map_err(h)?;
        self.refill(handler);
        if let Some(element) = tick.trigger {
            self.hold_range(handler);
            // The load was computed to bring `element` exactly to its
            // threshold; it ruptures even if round-off leaves it a hair
            // below (relative TRIGGER_SLACK), never further below.
            if !self.cascade.contains(element)
                && let Some(e) = handler.exceedance_of(element)
            {
                if e.ratio() >= 1.0 - TRIGGER_SLACK {
                    self.cascade.push_with_ratio(e, e.ratio().max(1.0));
                } else {
                    tracing::warn!(
                        element,
                        ratio = e.ratio(),
                        "the drive trigger is below its threshold; not ruptured"
                    );
                }
            }
        }

        let mut iteration: u32 = 0;
        while self.cascade_len() > 0 {
            if iteration >= self.cascade_config.max_iterations {
                return Err(KernelError::CascadeBound {
                    tick: n,
                    iterations: self.cascade_config.max_iterations,
                    queued: self.cascade_len(),
                });
            }
            iteration += 1;
            let mut selected = std::mem::take(&mut self.report);
            selected.clear();
            // A range report is read chunk by chunk, in the queue's order.
            let range = self.range.take();
            let mut next = range.map_or(0, |r| r.start);
            let mut last = f64::INFINITY;
            if range.is_none() {
                match self.cascade_config.policy {
                    CascadePolicy::All => self.cascade.drain_into(&mut selected),
                    CascadePolicy::Extremal => selected.extend(self.cascade.pop()),
                }
            }
            loop {
                if let Some(r) = &range {
                    if next >= r.end {
                        break;
                    }
                    selected.clear();
                    next = Self::range_chunk(&*handler, r, next, &mut selected, &mut last, n)?;
                }
                for e in &selected {
                    let new_threshold = match source {
                        ThresholdSource::Live(rng) => handler.redraw_threshold(e.element, rng),
                        ThresholdSource::Logged {
                            events: logged,
                            cursor,
                        } => {
                            let Some(l) = logged.get(*cursor) else {
                                return Err(KernelError::Diverged {
                                    tick: n,
                                    iteration,
                                    what: format!(
                                        "element {} ruptures live, but the log has only {} events in this tick",
                                        e.element,
                                        logged.len()
                                    ),
                                });
                            };
                            if l.element != e.element || l.iteration != iteration {
                                return Err(KernelError::Diverged {
                                    tick: n,
                                    iteration,
                                    what: format!(
                                        "live rupture of element {} in iteration {iteration}, logged element {} in iteration {}",
                                        e.element, l.element, l.iteration
                                    ),
                                });
                            }
                            *cursor += 1;
                            l.new_threshold
                        }
                    };
                    let outcome = handler.rupture(e.element, new_threshold).map_err(h)?;
                    tracing::trace!(
                        iteration,
                        element = e.element,
                        stress = e.stress,
                        threshold = e.threshold,
                        damage = outcome.damage_after,
                        stiffness = outcome.stiffness_after,
                        "rupture"
                    );
                    events.push(RuptureEvent {
                        tick: n,
                        iteration,
                        element: e.element,
                        stress: e.stress,
                        threshold: e.threshold,
                        damage_after: outcome.damage_after,
                        stiffness_after: outcome.stiffness_after,
                        new_threshold,
                    });
                    if events.len() >= chunk
                        && let Some(sink) = sink.as_deref_mut()
                    {
                        sink.record_events(n, &events)
                            .map_err(|source| KernelError::Sink { tick: n, source })?;
                        streamed += events.len();
                        events.clear();
                    }
                }
                if range.is_none() {
                    break;
                }
            }
            selected.clear();
            self.report = selected;
            handler.equilibrate().map_err(h)?;
            self.refill(handler);
        }
        if let ThresholdSource::Logged {
            events: logged,
            cursor,
        } = source
            && *cursor != logged.len()
        {
            return Err(KernelError::Diverged {
                tick: n,
                iteration,
                what: format!(
                    "the live cascade ended after {} events, the log has {}",
                    cursor,
                    logged.len()
                ),
            });
        }
        let size = streamed + events.len();
        span.record("size", size);
        span.record("iterations", iteration);

        self.ticks = n;
        self.last_load = tick.load;
        if size > 0 {
            self.avalanches += 1;
            self.events += size as u64;
        }
        // Every tick's observables match the names in the log header, so
        // that CSV columns and replays line up (a handler bug otherwise).
        record.observables.clear();
        handler.observables_into(&mut record.observables);
        let names = *self
            .observable_count
            .get_or_insert_with(|| handler.observable_names().len());
        if record.observables.len() != names {
            return Err(KernelError::ObservableCount {
                tick: n,
                names,
                values: record.observables.len(),
            });
        }
        record.tick = n;
        record.time = tick.time;
        record.load = tick.load;
        record.trigger = tick.trigger;
        record.iterations = iteration;
        record.events = events;
        Ok(())
    }

    /// Re-apply a logged tick to `handler` without any threshold search or
    /// random draw: the drive, then each logged iteration's ruptures followed
    /// by an equilibration. Checks every outcome against the log.
    pub fn replay_tick<H: Handler + ?Sized>(
        &mut self,
        handler: &mut H,
        record: &TickRecord,
    ) -> Result<(), KernelError> {
        let n = record.tick;
        let h = |source| KernelError::Handler { tick: n, source };
        if let DriveMode::QuasistaticExtremal { .. } = self.drive {
            // The live run asked for the trigger before this tick; ask again
            // (the same call sequence gives the same handler state) and check it.
            let trigger = handler
                .load_to_next_threshold()
                .map_err(h)?
                .map(|t| t.element);
            if trigger != record.trigger {
                return Err(KernelError::Diverged {
                    tick: n,
                    iteration: 0,
                    what: format!(
                        "the drive trigger is {trigger:?} in replay, {:?} in the log",
                        record.trigger
                    ),
                });
            }
        }
        handler.apply_drive(record.time, record.load).map_err(h)?;
        handler.equilibrate().map_err(h)?;
        let mut i = 0;
        while i < record.events.len() {
            let iteration = record.events[i].iteration;
            while i < record.events.len() && record.events[i].iteration == iteration {
                let e = &record.events[i];
                let outcome = handler.rupture(e.element, e.new_threshold).map_err(h)?;
                check_outcome(n, e, &outcome)?;
                i += 1;
            }
            handler.equilibrate().map_err(h)?;
        }
        self.ticks = n;
        self.last_load = record.load;
        if !record.events.is_empty() {
            self.avalanches += 1;
            self.events += record.events.len() as u64;
        }
        Ok(())
    }
}

/// Check a replayed rupture of the logged event `e` at tick `tick`: the
/// damage and the stiffness after it must equal the logged ones (bit for bit).
pub fn check_outcome(
    tick: u64,
    e: &RuptureEvent,
    outcome: &RuptureOutcome,
) -> Result<(), KernelError> {
    if outcome.damage_after != e.damage_after
        || outcome.stiffness_after.to_bits() != e.stiffness_after.to_bits()
    {
        return Err(KernelError::Diverged {
            tick,
            iteration: e.iteration,
            what: format!(
                "element {}: replay gives damage {} stiffness {}, the log says damage {} stiffness {}",
                e.element,
                outcome.damage_after,
                outcome.stiffness_after,
                e.damage_after,
                e.stiffness_after
            ),
        });
    }
    Ok(())
}

/// The drive tick a logged tick record was run at.
pub fn drive_tick(record: &TickRecord) -> DriveTick {
    DriveTick {
        tick: record.tick,
        time: record.time,
        load: record.load,
        trigger: record.trigger,
    }
}
