//! What the kernel records: rupture events, tick records and the end of a run.

use serde::{Deserialize, Serialize};

use super::handler::ElementId;

/// One rupture (damage) event: an element whose stress exceeded its threshold.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RuptureEvent {
    /// Drive tick the event belongs to.
    pub tick: u64,
    /// Rupture iteration inside the tick, from 1.
    pub iteration: u32,
    /// Element that ruptured.
    pub element: ElementId,
    /// Stress of the element when the exceedance was detected.
    pub stress: f64,
    /// Threshold it exceeded.
    pub threshold: f64,
    /// Number of damage events the element has suffered, this one included.
    pub damage_after: u32,
    /// Stiffness (modulus) of the element after this event; 0 when broken.
    pub stiffness_after: f64,
    /// Threshold drawn for the element after this event; `None` when the
    /// element is broken (or the model does not anneal).
    pub new_threshold: Option<f64>,
}

impl RuptureEvent {
    /// Exceedance ratio stress / threshold that ordered the cascade queue.
    pub fn exceedance(&self) -> f64 {
        self.stress / self.threshold
    }
}

/// Everything that happened in one drive tick: the drive level and its avalanche.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TickRecord {
    /// Tick number, from 1.
    pub tick: u64,
    /// Simulation (drive) time of the tick.
    pub time: f64,
    /// Drive level (load) applied at the tick.
    pub load: f64,
    /// Quasi-static extremal drive: the element the load was raised to break.
    pub trigger: Option<ElementId>,
    /// Number of rupture iterations (avalanche duration); 0 for a quiet tick.
    pub iterations: u32,
    /// The avalanche: every rupture of the tick, in the order applied.
    pub events: Vec<RuptureEvent>,
    /// The handler's observables after the cascade, named in the log header.
    pub observables: Vec<f64>,
}

impl TickRecord {
    /// Avalanche size: the number of rupture events in the tick.
    pub fn size(&self) -> usize {
        self.events.len()
    }
}

/// Why a run stopped.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum EndReason {
    /// The drive schedule is exhausted (tick count or end time reached).
    ScheduleEnd,
    /// The system failed completely (no intact element carries load).
    Collapse,
    /// Quasi-static extremal drive: no intact element can be brought to its threshold.
    NoThreshold,
    /// The handler's breakdown criterion was met ([`super::Handler::broke_down`];
    /// e.g. `lattice.stop_at_breakdown`).
    Breakdown,
    /// The run stopped on an error; the message says which tick and why.
    Error(String),
}

impl EndReason {
    /// Short machine-readable name (used in summary.json).
    pub fn name(&self) -> &'static str {
        match self {
            EndReason::ScheduleEnd => "schedule_end",
            EndReason::Collapse => "collapse",
            EndReason::NoThreshold => "no_threshold",
            EndReason::Breakdown => "breakdown",
            EndReason::Error(_) => "error",
        }
    }
}

/// Totals of a finished (or stopped) run, the last frame of a complete log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunEnd {
    /// Ticks processed.
    pub ticks: u64,
    /// Ticks with at least one rupture.
    pub avalanches: u64,
    /// Rupture events in total.
    pub events: u64,
    /// Why the run stopped.
    pub reason: EndReason,
    /// The handler's state digest at the end of the run.
    pub final_digest: u64,
}
