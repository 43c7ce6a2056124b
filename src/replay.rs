//! Replaying logs: rebuild a model from its events, re-run one avalanche
//! live, or re-simulate a whole run and compare it event by event.

use crate::kernel::log::{LogContents, LogDamage, LogHeader};
use crate::kernel::scheduler::{check_outcome, drive_tick};
use crate::kernel::{
    KernelError, RunEnd, RuptureEvent, SinkError, ThresholdSource, TickRecord, TickSink,
};
use crate::resources::Allowances;
use crate::simulation::{FromLogError, RunError, Simulation};

/// A log that cannot be replayed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The scenario in the header is unusable or does not match its hash.
    #[error("the scenario in the log header: {0}")]
    Scenario(#[from] FromLogError),
    /// The model could not be rebuilt.
    #[error(transparent)]
    Run(#[from] RunError),
    /// Applying the logged events failed.
    #[error("replaying the logged events: {0}")]
    Kernel(#[from] KernelError),
    /// A checkpoint of the log cannot restore the model.
    #[error("the checkpoint after tick {tick}: {source}")]
    Checkpoint {
        /// The checkpoint's tick.
        tick: u64,
        /// Why.
        source: crate::kernel::StateError,
    },
    /// The element state the logged events build differs from the checkpoint's.
    #[error(
        "the events up to tick {tick} give the element state {booked:016x}, but the checkpoint of tick {tick} holds {}",
        restored.map_or("no element state".to_string(), |d| format!("{d:016x}"))
    )]
    CheckpointMismatch {
        /// The checkpoint's tick.
        tick: u64,
        /// Digest of the element state built from the events.
        booked: u64,
        /// Digest of the checkpoint's element state.
        restored: Option<u64>,
    },
    /// There is no avalanche with that number.
    #[error("avalanche {asked} does not exist: the log holds avalanches 1 to {available}")]
    NoSuchAvalanche {
        /// The avalanche asked for.
        asked: u64,
        /// How many there are.
        available: u64,
    },
}

/// Build the simulation of a log's header with the logged disorder (no RNG),
/// its resources checked ([`Simulation::from_log`]; `allow` lifts the check).
pub fn simulation_of(contents: &LogContents, allow: Allowances) -> Result<Simulation, ReplayError> {
    Simulation::from_log(contents, allow).map_err(ReplayError::Scenario)
}

/// Rebuild the model by applying the logged ticks with `tick < before`
/// (all ticks when `None`, from tick 0, so that every logged event is
/// applied and checked).
pub fn rebuild(
    contents: &LogContents,
    before: Option<u64>,
    allow: Allowances,
) -> Result<Simulation, ReplayError> {
    Ok(rebuild_counted(contents, before, allow)?.0)
}

/// [`rebuild`] that, for a `before` tick, starts from the log's last
/// checkpoint before it (the cost is the distance to it, not the tick
/// count); also returns the ticks re-applied.
pub fn rebuild_counted(
    contents: &LogContents,
    before: Option<u64>,
    allow: Allowances,
) -> Result<(Simulation, u64), ReplayError> {
    let mut sim = simulation_of(contents, allow)?;
    let checkpoint = before
        .and_then(|b| b.checked_sub(1))
        .and_then(|t| contents.checkpoint_at_or_before(t));
    let from = match checkpoint {
        Some(cp) => {
            sim.restore(cp).map_err(|source| ReplayError::Checkpoint {
                tick: cp.tick(),
                source,
            })?;
            cp.tick()
        }
        None => 0,
    };
    let mut applied = 0;
    for record in contents.ticks.iter().filter(|r| r.tick > from) {
        if before.is_some_and(|b| record.tick >= b) {
            break;
        }
        sim.kernel.replay_tick(sim.handler.as_mut(), record)?;
        applied += 1;
    }
    Ok((sim, applied))
}

/// What `rupture replay LOG` reports.
#[derive(Debug, Clone)]
pub struct ReplaySummary {
    /// Ticks replayed.
    pub ticks: u64,
    /// Avalanches replayed.
    pub avalanches: u64,
    /// Events replayed.
    pub events: u64,
    /// Digest of the rebuilt state.
    pub digest: u64,
    /// The logged end of the run, if the log is complete.
    pub logged_end: Option<RunEnd>,
    /// Damage of the log, if any.
    pub damage: Option<LogDamage>,
    /// The checkpoint tick the re-solve started from (`None`: from tick 0);
    /// the events up to it were checked against the damage law without
    /// solving ([`replay`]).
    pub solved_from: Option<u64>,
    /// Ticks re-solved.
    pub solved_ticks: u64,
}

impl ReplaySummary {
    /// True when the log has an end frame whose digest equals the rebuilt one.
    pub fn digest_matches(&self) -> Option<bool> {
        self.logged_end
            .as_ref()
            .map(|e| e.final_digest == self.digest)
    }
}

impl std::fmt::Display for ReplaySummary {
    /// What `rupture replay LOG` prints: the totals, how they were rebuilt,
    /// and the final digest, compared with the logged one.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "replayed: {} ticks, {} avalanches, {} events",
            self.ticks, self.avalanches, self.events
        )?;
        match self.solved_from {
            Some(t) => writeln!(
                f,
                "rebuilt: the events of ticks 1–{t} checked against the damage law without solving, and against the checkpoint of tick {t}; {} ticks re-solved from it",
                self.solved_ticks
            )?,
            None => writeln!(f, "rebuilt: all {} ticks re-solved", self.solved_ticks)?,
        }
        let digest = self.digest;
        match (self.digest_matches(), &self.logged_end) {
            (Some(true), _) => write!(
                f,
                "final state digest: {digest:016x} (equals the digest logged at the end of the run)"
            ),
            (Some(false), Some(end)) => write!(
                f,
                "final state digest: {digest:016x}, but the log's end frame says {:016x}",
                end.final_digest
            ),
            _ => write!(
                f,
                "final state digest: {digest:016x} (the log has no end frame to compare with)"
            ),
        }
    }
}

/// Rebuild the final state from the logged events.
///
/// Where the log holds a checkpoint and the model books events without
/// solving ([`crate::kernel::Handler::book_rupture`]), the events up to
/// the last checkpoint are applied to the element state alone and checked
/// against the damage law, that element state is compared with the
/// checkpoint's, and only the ticks after the checkpoint are re-solved:
/// the cost is the distance to the last checkpoint. Otherwise every tick is
/// re-solved from tick 0. (`replay --verify` re-simulates the whole run.)
pub fn replay(contents: &LogContents, allow: Allowances) -> Result<ReplaySummary, ReplayError> {
    let booked = match contents.checkpoints.last() {
        Some(last) => book_events(contents, last.tick(), allow)?.map(|d| (last, d)),
        None => None,
    };
    let (sim, solved_from, solved_ticks) = match booked {
        Some((cp, digest)) => {
            let tick = cp.tick();
            let mut sim = simulation_of(contents, allow)?;
            sim.restore(cp)
                .map_err(|source| ReplayError::Checkpoint { tick, source })?;
            let restored = sim.handler.element_digest();
            if restored != Some(digest) {
                return Err(ReplayError::CheckpointMismatch {
                    tick,
                    booked: digest,
                    restored,
                });
            }
            let mut solved = 0;
            for record in contents.ticks.iter().filter(|r| r.tick > tick) {
                sim.kernel.replay_tick(sim.handler.as_mut(), record)?;
                solved += 1;
            }
            (sim, Some(tick), solved)
        }
        None => {
            let (sim, ticks) = rebuild_counted(contents, None, allow)?;
            (sim, None, ticks)
        }
    };
    let (ticks, avalanches, events) = sim.kernel.totals();
    Ok(ReplaySummary {
        ticks,
        avalanches,
        events,
        digest: sim.handler.state_digest(),
        logged_end: contents.end.clone(),
        damage: contents.damage.clone(),
        solved_from,
        solved_ticks,
    })
}

/// Apply the logged events of ticks ≤ `until` to a fresh model's element
/// state without solving, checking each outcome; the element digest at
/// `until`, or `None` when the model cannot book events.
fn book_events(
    contents: &LogContents,
    until: u64,
    allow: Allowances,
) -> Result<Option<u64>, ReplayError> {
    let mut sim = simulation_of(contents, allow)?;
    let handler = sim.handler.as_mut();
    if handler.element_digest().is_none() {
        return Ok(None);
    }
    for record in contents.ticks.iter().take_while(|r| r.tick <= until) {
        for e in &record.events {
            let Some(outcome) = handler.book_rupture(e.element, e.new_threshold) else {
                return Ok(None);
            };
            let outcome = outcome.map_err(|source| KernelError::Handler {
                tick: record.tick,
                source,
            })?;
            check_outcome(record.tick, e, &outcome)?;
        }
    }
    Ok(handler.element_digest())
}

/// The first difference between a live and a logged tick record.
#[derive(Debug, Clone, PartialEq)]
pub struct Difference {
    /// Tick.
    pub tick: u64,
    /// Rupture iteration, when the difference is inside an event.
    pub iteration: Option<u32>,
    /// Index of the event in its tick, when inside an event.
    pub event: Option<usize>,
    /// Name of the field.
    pub field: String,
    /// The live value.
    pub live: String,
    /// The logged value.
    pub logged: String,
}

impl std::fmt::Display for Difference {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "tick {}", self.tick)?;
        if let Some(i) = self.iteration {
            write!(f, ", iteration {i}")?;
        }
        if let Some(e) = self.event {
            write!(f, ", event {e}")?;
        }
        write!(
            f,
            ": {} is {} live but {} in the log",
            self.field, self.live, self.logged
        )
    }
}

fn bits_eq(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits()
}

/// Compare two tick records field by field (floats bit for bit).
pub fn first_difference(live: &TickRecord, logged: &TickRecord) -> Option<Difference> {
    let d = |field: &str, iteration, event, l: String, g: String| {
        Some(Difference {
            tick: logged.tick,
            iteration,
            event,
            field: field.into(),
            live: l,
            logged: g,
        })
    };
    if live.tick != logged.tick {
        return d(
            "tick",
            None,
            None,
            live.tick.to_string(),
            logged.tick.to_string(),
        );
    }
    if !bits_eq(live.time, logged.time) {
        return d(
            "time",
            None,
            None,
            live.time.to_string(),
            logged.time.to_string(),
        );
    }
    if !bits_eq(live.load, logged.load) {
        return d(
            "load",
            None,
            None,
            live.load.to_string(),
            logged.load.to_string(),
        );
    }
    if live.trigger != logged.trigger {
        return d(
            "trigger",
            None,
            None,
            format!("{:?}", live.trigger),
            format!("{:?}", logged.trigger),
        );
    }
    for (k, (a, b)) in live.events.iter().zip(&logged.events).enumerate() {
        if let Some(diff) = event_difference(a, b) {
            return d(diff.0, Some(b.iteration), Some(k), diff.1, diff.2);
        }
    }
    if live.events.len() != logged.events.len() {
        return d(
            "size",
            None,
            None,
            live.events.len().to_string(),
            logged.events.len().to_string(),
        );
    }
    if live.iterations != logged.iterations {
        return d(
            "iterations",
            None,
            None,
            live.iterations.to_string(),
            logged.iterations.to_string(),
        );
    }
    let same_obs = live.observables.len() == logged.observables.len()
        && live
            .observables
            .iter()
            .zip(&logged.observables)
            .all(|(a, b)| bits_eq(*a, *b));
    if !same_obs {
        return d(
            "observables",
            None,
            None,
            format!("{:?}", live.observables),
            format!("{:?}", logged.observables),
        );
    }
    None
}

/// The first differing field of two events: (name, live, logged).
fn event_difference(a: &RuptureEvent, b: &RuptureEvent) -> Option<(&'static str, String, String)> {
    let opt = |x: Option<f64>| x.map_or("none".to_string(), |v| v.to_string());
    if a.tick != b.tick {
        return Some(("tick", a.tick.to_string(), b.tick.to_string()));
    }
    if a.iteration != b.iteration {
        return Some((
            "iteration",
            a.iteration.to_string(),
            b.iteration.to_string(),
        ));
    }
    if a.element != b.element {
        return Some(("element", a.element.to_string(), b.element.to_string()));
    }
    if !bits_eq(a.stress, b.stress) {
        return Some(("stress", a.stress.to_string(), b.stress.to_string()));
    }
    if !bits_eq(a.threshold, b.threshold) {
        return Some((
            "threshold",
            a.threshold.to_string(),
            b.threshold.to_string(),
        ));
    }
    if a.damage_after != b.damage_after {
        return Some((
            "damage_after",
            a.damage_after.to_string(),
            b.damage_after.to_string(),
        ));
    }
    if !bits_eq(a.stiffness_after, b.stiffness_after) {
        return Some((
            "stiffness_after",
            a.stiffness_after.to_string(),
            b.stiffness_after.to_string(),
        ));
    }
    let same_new = match (a.new_threshold, b.new_threshold) {
        (Some(x), Some(y)) => bits_eq(x, y),
        (None, None) => true,
        _ => false,
    };
    if !same_new {
        return Some(("new_threshold", opt(a.new_threshold), opt(b.new_threshold)));
    }
    None
}

/// One avalanche re-run live from the state just before it.
#[derive(Debug, Clone)]
pub struct AvalancheTrace {
    /// Avalanche number (1-based, as in avalanches.csv).
    pub avalanche: u64,
    /// The logged tick.
    pub logged: TickRecord,
    /// The live re-run (up to the divergence, if any).
    pub live: Option<TickRecord>,
    /// The first difference, `None` when the live avalanche equals the log.
    pub difference: Option<Difference>,
    /// The checkpoint the state was rebuilt from (its tick; 0: the start).
    pub from_tick: u64,
    /// Logged ticks re-applied between it and the avalanche.
    pub reapplied: u64,
}

impl std::fmt::Display for AvalancheTrace {
    /// What `rupture replay --avalanche K` prints: the logged avalanche, one
    /// row per event checked against the live re-run, and the verdict.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let l = &self.logged;
        writeln!(
            f,
            "avalanche {}: tick {}, time {}, load {}, size {}, iterations {}",
            self.avalanche,
            l.tick,
            l.time,
            l.load,
            l.events.len(),
            l.iterations
        )?;
        writeln!(
            f,
            "{:>9} {:>10} {:>22} {:>22} {:>6} {:>12} {:>22}  check",
            "iteration", "element", "stress", "threshold", "damage", "stiffness", "new_threshold"
        )?;
        let live = self.live.as_ref().map_or(&[][..], |r| r.events.as_slice());
        for (i, e) in l.events.iter().enumerate() {
            let check = match live.get(i) {
                Some(v) if v == e => "= log",
                Some(_) => "DIFFERS",
                None => "not reached live",
            };
            writeln!(
                f,
                "{:>9} {:>10} {:>22} {:>22} {:>6} {:>12} {:>22}  {check}",
                e.iteration,
                e.element,
                e.stress,
                e.threshold,
                e.damage_after,
                e.stiffness_after,
                e.new_threshold.map_or("none".into(), |x| x.to_string()),
            )?;
        }
        match &self.difference {
            None => write!(
                f,
                "live re-run identical to the log: {} events",
                l.events.len()
            ),
            Some(d) => write!(f, "live re-run differs from the log: {d}"),
        }
    }
}

/// Rebuild the state just before avalanche `k` (1-based) and re-run that
/// avalanche live: thresholds are searched live, redrawn thresholds come from
/// the log, and the result is compared with the logged avalanche.
pub fn trace_avalanche(
    contents: &LogContents,
    k: u64,
    allow: Allowances,
) -> Result<AvalancheTrace, ReplayError> {
    let avalanches: Vec<&TickRecord> = contents
        .ticks
        .iter()
        .filter(|t| !t.events.is_empty())
        .collect();
    let Some(&logged) = k.checked_sub(1).and_then(|i| avalanches.get(i as usize)) else {
        return Err(ReplayError::NoSuchAvalanche {
            asked: k,
            available: avalanches.len() as u64,
        });
    };
    let (mut sim, reapplied) = rebuild_counted(contents, Some(logged.tick), allow)?;
    let from_tick = logged.tick - 1 - reapplied;
    tracing::info!(
        from_tick,
        reapplied,
        "avalanche {k}: rebuilt from {} with {reapplied} logged ticks",
        if from_tick == 0 {
            "the start".to_string()
        } else {
            format!("the checkpoint after tick {from_tick}")
        }
    );
    if let crate::kernel::DriveMode::QuasistaticExtremal { .. } = sim.scenario.drive() {
        // The live run asked for the trigger before this tick: so do we.
        sim.handler
            .load_to_next_threshold()
            .map_err(|source| KernelError::Handler {
                tick: logged.tick,
                source,
            })?;
    }
    let span = tracing::info_span!("replay", avalanche = k);
    let _entered = span.enter();
    let mut source = ThresholdSource::Logged {
        events: &logged.events,
        cursor: 0,
    };
    let result = sim
        .kernel
        .run_tick(sim.handler.as_mut(), drive_tick(logged), &mut source);
    let (live, difference) = match result {
        Ok(live) => {
            let diff = first_difference(&live, logged);
            (Some(live), diff)
        }
        Err(KernelError::Diverged {
            tick,
            iteration,
            what,
        }) => (
            None,
            Some(Difference {
                tick,
                iteration: Some(iteration),
                event: None,
                field: "cascade".into(),
                live: what,
                logged: "see the events above".into(),
            }),
        ),
        Err(e) => return Err(e.into()),
    };
    Ok(AvalancheTrace {
        avalanche: k,
        logged: logged.clone(),
        live,
        difference,
        from_tick,
        reapplied,
    })
}

/// Outcome of `rupture replay --verify`.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// Every event and the end of the run are identical.
    Identical,
    /// The readable part of a damaged or unfinished log is identical; the rest
    /// could not be compared.
    PrefixIdentical(String),
    /// The first difference.
    Differs(Difference),
}

/// Result of a re-simulation against a log.
#[derive(Debug, Clone)]
pub struct VerifyReport {
    /// Ticks compared.
    pub ticks: u64,
    /// Events compared.
    pub events: u64,
    /// The verdict.
    pub verdict: Verdict,
}

impl std::fmt::Display for VerifyReport {
    /// What `rupture replay --verify` prints: the verdict and how much was compared.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.verdict {
            Verdict::Identical => write!(f, "identical: {} events", self.events),
            Verdict::PrefixIdentical(why) => write!(
                f,
                "identical up to the end of the readable log: {} events in {} ticks; {why}",
                self.events, self.ticks
            ),
            Verdict::Differs(d) => {
                write!(f, "differs after {} identical events: {d}", self.events)
            }
        }
    }
}

/// Compares live ticks (and the state at the logged checkpoints) with the
/// logged ones, stopping at the first difference.
struct Comparator<'a> {
    logged: &'a [TickRecord],
    checkpoints: &'a [crate::kernel::Checkpoint],
    next_checkpoint: usize,
    complete: bool,
    next: usize,
    events: u64,
    difference: Option<Difference>,
    exhausted: bool,
}

impl TickSink<dyn crate::solvers::Model> for Comparator<'_> {
    fn checkpoint_due(&self, record: &TickRecord) -> bool {
        self.checkpoints
            .get(self.next_checkpoint)
            .is_some_and(|c| c.tick() == record.tick)
    }

    /// The live state must be the logged checkpoint's, byte for byte.
    fn checkpoint(
        &mut self,
        scheduler: &crate::kernel::SchedulerState,
        handler: &(dyn crate::solvers::Model + 'static),
    ) -> Result<(), SinkError> {
        let logged = &self.checkpoints[self.next_checkpoint];
        self.next_checkpoint += 1;
        let live = handler.save_state();
        let what = if scheduler != &logged.scheduler {
            Some((
                "scheduler",
                format!("{scheduler:?}"),
                format!("{:?}", logged.scheduler),
            ))
        } else {
            match live {
                Ok(h) if h == logged.handler => None,
                Ok(h) => Some((
                    "model state",
                    format!("{} bytes, version {}", h.bytes.len(), h.version),
                    format!(
                        "{} other bytes, version {}",
                        logged.handler.bytes.len(),
                        logged.handler.version
                    ),
                )),
                Err(e) => Some(("model state", e.to_string(), "a checkpoint".into())),
            }
        };
        match what {
            None => Ok(()),
            Some((field, live, logged_text)) => {
                self.difference = Some(Difference {
                    tick: logged.tick(),
                    iteration: None,
                    event: None,
                    field: format!("checkpoint ({field})"),
                    live,
                    logged: logged_text,
                });
                Err(SinkError::Stop)
            }
        }
    }

    fn record_tick(&mut self, live: &TickRecord) -> Result<(), SinkError> {
        let Some(logged) = self.logged.get(self.next) else {
            if self.complete {
                self.difference = Some(Difference {
                    tick: live.tick,
                    iteration: None,
                    event: None,
                    field: "tick".into(),
                    live: format!("tick {}", live.tick),
                    logged: "the end of the run".into(),
                });
            } else {
                self.exhausted = true;
            }
            return Err(SinkError::Stop);
        };
        if let Some(d) = first_difference(live, logged) {
            self.difference = Some(d);
            return Err(SinkError::Stop);
        }
        self.next += 1;
        self.events += live.events.len() as u64;
        Ok(())
    }
}

/// The first field in which the re-simulated header differs from the logged
/// one. The crate version may differ (a log verified by a newer rupture);
/// everything the simulation determines must not.
pub fn header_difference(live: &LogHeader, logged: &LogHeader) -> Option<Difference> {
    let d = |field: &str, l: String, g: String| {
        Some(Difference {
            tick: 0,
            iteration: None,
            event: None,
            field: format!("header.{field}"),
            live: l,
            logged: g,
        })
    };
    if live.model != logged.model {
        return d("model", live.model.clone(), logged.model.clone());
    }
    if live.scenario_name != logged.scenario_name {
        return d(
            "scenario_name",
            live.scenario_name.clone(),
            logged.scenario_name.clone(),
        );
    }
    if live.scenario_hash != logged.scenario_hash {
        return d(
            "scenario_hash",
            format!("{:016x}", live.scenario_hash),
            format!("{:016x}", logged.scenario_hash),
        );
    }
    if live.scenario_toml != logged.scenario_toml {
        return d(
            "scenario_toml",
            "the scenario as resolved by this rupture".into(),
            "a different text".into(),
        );
    }
    if live.seed != logged.seed {
        return d("seed", live.seed.to_string(), logged.seed.to_string());
    }
    if live.element_count != logged.element_count {
        return d(
            "element_count",
            live.element_count.to_string(),
            logged.element_count.to_string(),
        );
    }
    if live.observable_names != logged.observable_names {
        return d(
            "observable_names",
            format!("{:?}", live.observable_names),
            format!("{:?}", logged.observable_names),
        );
    }
    None
}

/// Re-simulate the scenario of the log (with its seed and the RNG) and
/// compare every event and the end of the run with the log.
pub fn verify(contents: &LogContents, allow: Allowances) -> Result<VerifyReport, ReplayError> {
    let mut sim = simulation_of(contents, allow)?;
    if let Some(d) = header_difference(&sim.header(), &contents.header) {
        return Ok(VerifyReport {
            ticks: 0,
            events: 0,
            verdict: Verdict::Differs(d),
        });
    }
    let mut cmp = Comparator {
        logged: &contents.ticks,
        checkpoints: &contents.checkpoints,
        next_checkpoint: 0,
        complete: contents.is_complete(),
        next: 0,
        events: 0,
        difference: None,
        exhausted: false,
    };
    let result = sim.run(&mut cmp);
    let report = |verdict| VerifyReport {
        ticks: cmp.next as u64,
        events: cmp.events,
        verdict,
    };
    if let Some(d) = cmp.difference.clone() {
        return Ok(report(Verdict::Differs(d)));
    }
    let unfinished = || match &contents.damage {
        Some(d) => format!("the log is damaged {d}"),
        None => "the log has no end frame (the run did not finish)".to_string(),
    };
    if cmp.exhausted {
        return Ok(report(Verdict::PrefixIdentical(unfinished())));
    }
    let live_end = match result {
        Ok(end) => end,
        Err(e) => {
            let logged = contents.end.as_ref().map(|e| e.reason.clone());
            let live = crate::kernel::EndReason::Error(e.to_string());
            if logged.as_ref() == Some(&live) {
                sim.kernel.end(sim.handler.as_ref(), live)
            } else {
                return Ok(report(Verdict::Differs(Difference {
                    tick: sim.kernel.totals().0 + 1,
                    iteration: None,
                    event: None,
                    field: "run".into(),
                    live: e.to_string(),
                    logged: logged.map_or("no error".into(), |r| format!("{r:?}")),
                })));
            }
        }
    };
    if cmp.next < contents.ticks.len() {
        return Ok(report(Verdict::Differs(Difference {
            tick: live_end.ticks + 1,
            iteration: None,
            event: None,
            field: "tick".into(),
            live: "the end of the run".into(),
            logged: format!("tick {}", contents.ticks[cmp.next].tick),
        })));
    }
    let Some(logged_end) = &contents.end else {
        return Ok(report(Verdict::PrefixIdentical(unfinished())));
    };
    if &live_end != logged_end {
        return Ok(report(Verdict::Differs(Difference {
            tick: live_end.ticks,
            iteration: None,
            event: None,
            field: "end of run".into(),
            live: format!("{live_end:?}"),
            logged: format!("{logged_end:?}"),
        })));
    }
    if let Some(d) = &contents.damage {
        return Ok(report(Verdict::PrefixIdentical(format!(
            "the log is damaged {d}"
        ))));
    }
    Ok(report(Verdict::Identical))
}
