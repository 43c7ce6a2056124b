//! The fiber bundle model: the kernel's exact-theory check.
//!
//! N parallel fibers with unit stiffness carry a load `σ` per fiber of the
//! intact bundle (the drive level is the force per *original* fiber, F/N).
//! Fiber i breaks when its stress exceeds its threshold x_i, drawn once from a
//! [`ThresholdDistribution`] (quenched disorder: fibers do not anneal, a
//! broken fiber stays broken). The load of broken fibers is shared
//!
//! * `global` (equal load sharing): every intact fiber carries
//!   σ = F / n_intact, so fibers break in order of threshold;
//! * `local` (on a ring): a run of m broken fibers hands its load m·F/N in
//!   equal halves to the two nearest intact fibers, so fiber i carries
//!   σ_i = (F/N)(1 + (m_left + m_right)/2).
//!
//! With the quasi-static extremal drive (each tick raises the load to break
//! the weakest intact fiber) the burst sizes of the global bundle follow the
//! exact Hemmer–Hansen distribution ([`theory`]). Both sharing rules run in
//! O(N log N): the global bundle keeps the fibers ranked by threshold, the
//! local one keeps the critical loads x_i/(1 + (m_l + m_r)/2) of the intact
//! fibers in an ordered set updated at the two neighbours of each rupture.
//!
//! The global bundle's cascade walks its ranking from the weakest intact
//! fiber on, so the ranking holds each fiber's threshold beside its id and
//! the intact flags are kept in rank order: the walk reads memory in order
//! (no lookup by id per visited fiber), and a rupture finds its fiber's rank
//! where the previous one left off (else by binary search).

pub mod records;
pub mod theory;

use std::collections::BTreeSet;

use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

use crate::disorder::ThresholdDistribution;
use crate::kernel::digest::Fnv64;
use crate::kernel::{
    ConfigError, DriveError, ElementFault, ElementId, Exceedance, ExceedanceRange, Handler,
    HandlerError, HandlerState, RuptureOutcome, StateError, Trigger, most_exceeding_of,
};

/// Relative margin over the load below which a critical load x_i / f_i,
/// exact up to one rounding, cannot hide an exceeding fiber.
const CRITICAL_LOAD_MARGIN: f64 = 1e-9;

/// How the load of broken fibers is redistributed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LoadSharing {
    /// Equal load sharing among all intact fibers (mean field).
    #[default]
    Global,
    /// Nearest intact neighbours on a ring take the load.
    Local,
}

/// Largest bundle accepted (fiber ids are stored as `u32`).
pub const MAX_FIBERS: u64 = 1 << 31;

/// `[fiber_bundle]` section of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FiberBundleConfig {
    /// Number of fibers N.
    pub fibers: u64,
    /// Load redistribution rule.
    #[serde(default)]
    pub load_sharing: LoadSharing,
    /// Distribution of the fiber thresholds.
    #[serde(default)]
    pub threshold: ThresholdDistribution,
}

impl FiberBundleConfig {
    /// Check the parameters; the message names the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.fibers == 0 || self.fibers > MAX_FIBERS {
            return Err(ConfigError::rule(
                "fiber_bundle.fibers",
                format!(
                    "fiber_bundle.fibers must be between 1 and {MAX_FIBERS} (got {})",
                    self.fibers
                ),
            ));
        }
        self.threshold.validate("fiber_bundle.threshold")
    }

    /// Draw the N thresholds from the disorder stream.
    pub fn draw_thresholds(&self, rng: &mut Pcg64) -> Vec<f64> {
        (0..self.fibers)
            .map(|_| self.threshold.sample(rng))
            .collect()
    }
}

/// One fiber of the global ranking: its threshold beside its id (12 bytes).
#[derive(Debug, Clone, Copy)]
#[repr(C, packed(4))]
struct Ranked {
    threshold: f64,
    id: u32,
}

impl Ranked {
    /// The ranking's order: by threshold (`total_cmp`), then by id.
    fn cmp_key(&self, threshold: f64, id: u32) -> std::cmp::Ordering {
        let (x, i) = (self.threshold, self.id);
        x.total_cmp(&threshold).then(i.cmp(&id))
    }
}

/// The state of the load sharing rule.
#[derive(Debug, Clone)]
enum Sharing {
    /// Fibers ranked by (threshold, id), the intact flags in rank order;
    /// `cursor` is the first possibly intact rank, `next` the rank after
    /// the last rupture (where the next one is looked for first).
    Global {
        ranked: Vec<Ranked>,
        cursor: usize,
        next: usize,
    },
    /// Ring of intact fibers as a doubly linked list, with the critical load
    /// of each intact fiber (bit pattern of a non-negative f64 sorts like the
    /// number) in an ordered set.
    Local {
        prev: Vec<u32>,
        next: Vec<u32>,
        critical: BTreeSet<(u64, u32)>,
        critical_of: Vec<u64>,
    },
}

/// Version of [`BundleState`], the fiber bundle's checkpoint layout.
const STATE_VERSION: u32 = 1;

/// What a checkpoint of the bundle holds: the broken set and the load. The
/// rest is a function of them and of the thresholds (which never change:
/// fibers do not anneal), rebuilt on restore exactly as the run left it.
#[derive(Debug, Serialize, Deserialize)]
struct BundleState {
    /// Number of fibers (checked against the model).
    fibers: u64,
    /// Bit i of word i/64 is set when fiber i is intact.
    intact: Vec<u64>,
    /// The drive level of the last tick.
    load: f64,
}

/// A fiber bundle as a kernel handler.
#[derive(Debug, Clone)]
pub struct FiberBundle {
    thresholds: Vec<f64>,
    /// The intact flags: in rank order under global sharing, by fiber id under local.
    intact: Vec<bool>,
    n_intact: usize,
    /// Drive level: force per original fiber, F/N.
    load: f64,
    sharing: Sharing,
}

impl FiberBundle {
    /// A bundle with the given thresholds (one per fiber, finite and ≥ 0).
    pub fn new(config: &FiberBundleConfig, thresholds: Vec<f64>) -> Result<Self, HandlerError> {
        crate::disorder::check_thresholds(&thresholds, config.fibers as usize, "fibers")?;
        let n = thresholds.len();
        let sharing = match config.load_sharing {
            LoadSharing::Global => {
                let mut ranked: Vec<Ranked> = thresholds
                    .iter()
                    .enumerate()
                    .map(|(i, &threshold)| Ranked {
                        threshold,
                        id: i as u32,
                    })
                    .collect();
                ranked.sort_unstable_by(|a, b| a.cmp_key(b.threshold, b.id));
                Sharing::Global {
                    ranked,
                    cursor: 0,
                    next: 0,
                }
            }
            LoadSharing::Local => {
                let prev = (0..n).map(|i| ((i + n - 1) % n) as u32).collect();
                let next = (0..n).map(|i| ((i + 1) % n) as u32).collect();
                // Intact bundle: every fiber carries exactly the load, f_i = 1.
                let critical_of: Vec<u64> = thresholds.iter().map(|x| x.to_bits()).collect();
                let critical = critical_of
                    .iter()
                    .enumerate()
                    .map(|(i, &c)| (c, i as u32))
                    .collect();
                Sharing::Local {
                    prev,
                    next,
                    critical,
                    critical_of,
                }
            }
        };
        Ok(Self {
            thresholds,
            intact: vec![true; n],
            n_intact: n,
            load: 0.0,
            sharing,
        })
    }

    /// Number of fibers N.
    pub fn fibers(&self) -> usize {
        self.thresholds.len()
    }

    /// Number of intact fibers.
    pub fn intact(&self) -> usize {
        self.n_intact
    }

    /// Load factor of fiber i: its stress divided by the drive level.
    fn factor(&self, i: usize) -> f64 {
        let n = self.thresholds.len();
        match &self.sharing {
            Sharing::Global { .. } => n as f64 / self.n_intact as f64,
            Sharing::Local { prev, next, .. } => {
                // Broken fibers between a and b going round the ring; the
                // single intact fiber sees all others on both sides.
                let gap = |a: usize, b: usize| {
                    if a == b { n - 1 } else { (b + n - a - 1) % n }
                };
                let left = gap(prev[i] as usize, i);
                let right = gap(i, next[i] as usize);
                1.0 + (left + right) as f64 / 2.0
            }
        }
    }

    fn stress(&self, i: usize) -> f64 {
        self.load * self.factor(i)
    }

    /// Where fiber i's intact flag is: its rank under global sharing (found
    /// at the rank after the last rupture, else by binary search), i under local.
    fn slot(&self, i: usize) -> usize {
        match &self.sharing {
            Sharing::Global { ranked, next, .. } => {
                if ranked.get(*next).is_some_and(|r| r.id as usize == i) {
                    *next
                } else {
                    let (x, id) = (self.thresholds[i], i as u32);
                    ranked
                        .binary_search_by(|r| r.cmp_key(x, id))
                        .unwrap_or_else(|k| k)
                }
            }
            Sharing::Local { .. } => i,
        }
    }

    /// The intact flags by fiber id.
    fn intact_by_id(&self) -> Vec<bool> {
        match &self.sharing {
            Sharing::Global { ranked, .. } => {
                let mut by_id = vec![false; ranked.len()];
                for (r, &ok) in ranked.iter().zip(&self.intact) {
                    by_id[r.id as usize] = ok;
                }
                by_id
            }
            Sharing::Local { .. } => self.intact.clone(),
        }
    }

    /// Fiber `element`, if it exists and is intact: its index and its slot.
    fn check_intact(&self, element: ElementId) -> Result<(usize, usize), HandlerError> {
        let i = element as usize;
        if element >= self.thresholds.len() as u64 {
            return Err(HandlerError::Element {
                element,
                what: ElementFault::NoSuch {
                    element: "fiber",
                    model: "bundle",
                    count: self.thresholds.len(),
                },
            });
        }
        let slot = self.slot(i);
        if !self.intact[slot] {
            return Err(HandlerError::Element {
                element,
                what: ElementFault::Gone {
                    element: "fiber",
                    state: "broken",
                },
            });
        }
        Ok((i, slot))
    }

    /// Rebuild the sharing state of the current broken set, as the run's
    /// updates left it at the end of a tick: the global cursor at the first
    /// intact fiber in threshold order; the ring linking each intact fiber
    /// to its nearest intact neighbours, each with the critical load x_i/f_i
    /// its last re-keying gave (x_i/f_i of the current gaps, and x_i itself,
    /// = x_i/1, for a fiber whose neighbours never broke).
    fn rebuild_sharing(&mut self) {
        let n = self.thresholds.len();
        match &mut self.sharing {
            Sharing::Global { cursor, next, .. } => {
                *cursor = self.intact.iter().position(|&ok| ok).unwrap_or(n);
                *next = *cursor;
            }
            Sharing::Local {
                prev,
                next,
                critical,
                ..
            } => {
                let alive: Vec<usize> = (0..n).filter(|&i| self.intact[i]).collect();
                for (k, &i) in alive.iter().enumerate() {
                    prev[i] = alive[(k + alive.len() - 1) % alive.len()] as u32;
                    next[i] = alive[(k + 1) % alive.len()] as u32;
                }
                critical.clear();
            }
        }
        if let Sharing::Local { .. } = self.sharing {
            for i in (0..n).filter(|&i| self.intact[i]) {
                let c = (self.thresholds[i] / self.factor(i)).to_bits();
                if let Sharing::Local {
                    critical,
                    critical_of,
                    ..
                } = &mut self.sharing
                {
                    critical_of[i] = c;
                    critical.insert((c, i as u32));
                }
            }
        }
    }

    /// Re-key fiber i in the local critical-load set after its factor changed.
    fn rekey_local(&mut self, i: usize) {
        let c = (self.thresholds[i] / self.factor(i)).to_bits();
        if let Sharing::Local {
            critical,
            critical_of,
            ..
        } = &mut self.sharing
        {
            critical.remove(&(critical_of[i], i as u32));
            critical_of[i] = c;
            critical.insert((c, i as u32));
        }
    }
}

impl Handler for FiberBundle {
    fn model(&self) -> &'static str {
        "fiber_bundle"
    }

    fn element_count(&self) -> usize {
        self.thresholds.len()
    }

    fn apply_drive(&mut self, _time: f64, load: f64) -> Result<(), HandlerError> {
        if !(load.is_finite() && load >= 0.0) {
            return Err(DriveError::LoadRange {
                model: "fiber bundle",
                valid: "a tensile load ≥ 0 per fiber",
                load,
            }
            .into());
        }
        self.load = load;
        Ok(())
    }

    fn load_to_next_threshold(&mut self) -> Result<Option<Trigger>, HandlerError> {
        Ok(match &self.sharing {
            Sharing::Global { ranked, cursor, .. } => {
                let n = self.thresholds.len() as f64;
                ranked[*cursor..]
                    .iter()
                    .zip(&self.intact[*cursor..])
                    .find(|(_, ok)| **ok)
                    .map(|(r, _)| Trigger {
                        // σ = F/n_intact reaches x_i when F/N = x_i n_intact / N.
                        load: r.threshold * self.n_intact as f64 / n,
                        element: ElementId::from(r.id),
                    })
            }
            Sharing::Local { critical, .. } => critical.first().map(|&(c, i)| Trigger {
                load: f64::from_bits(c),
                element: ElementId::from(i),
            }),
        })
    }

    fn equilibrate(&mut self) -> Result<(), HandlerError> {
        // Stresses follow from the load and the broken set in closed form;
        // only the global cursor is advanced past broken fibers.
        if let Sharing::Global { cursor, .. } = &mut self.sharing {
            while *cursor < self.intact.len() && !self.intact[*cursor] {
                *cursor += 1;
            }
        }
        Ok(())
    }

    fn exceedances(&self, out: &mut Vec<Exceedance>) {
        if self.n_intact == 0 {
            return;
        }
        match &self.sharing {
            Sharing::Global { ranked, cursor, .. } => {
                let stress = self.stress(0);
                for (r, _) in ranked[*cursor..]
                    .iter()
                    .zip(&self.intact[*cursor..])
                    .filter(|(_, ok)| **ok)
                {
                    let threshold = r.threshold;
                    if threshold >= stress {
                        break; // ranked: no stronger fiber exceeds either
                    }
                    out.push(Exceedance {
                        element: ElementId::from(r.id),
                        stress,
                        threshold,
                    });
                }
            }
            Sharing::Local { critical, .. } => {
                // Critical loads are x_i / f_i up to one rounding; the margin
                // catches every fiber whose exact test stress > x_i can pass.
                let bound = self.load * (1.0 + CRITICAL_LOAD_MARGIN);
                for &(c, i) in critical {
                    if f64::from_bits(c) > bound {
                        break;
                    }
                    let i = i as usize;
                    let stress = self.stress(i);
                    if stress > self.thresholds[i] {
                        out.push(Exceedance {
                            element: i as ElementId,
                            stress,
                            threshold: self.thresholds[i],
                        });
                    }
                }
            }
        }
    }

    /// Global sharing: the exceeding fibers are the ranks from the cursor
    /// to the first threshold at or above the common stress, when every one
    /// of them is intact (ruptures in rank order, as the kernel's); in
    /// non-increasing ratio σ/x since the thresholds do not decrease.
    fn exceedance_range(&self) -> Option<ExceedanceRange> {
        let Sharing::Global { ranked, cursor, .. } = &self.sharing else {
            return None;
        };
        if self.n_intact == 0 {
            return None;
        }
        let stress = self.stress(0);
        let mut end = *cursor;
        while end < ranked.len() && ranked[end].threshold < stress {
            if !self.intact[end] {
                return None; // a fiber broken out of rank order: the plain report
            }
            end += 1;
        }
        Some(ExceedanceRange {
            start: *cursor,
            end,
            stress,
        })
    }

    fn ranked_exceedances(
        &self,
        range: &ExceedanceRange,
        positions: std::ops::Range<usize>,
        out: &mut Vec<Exceedance>,
    ) {
        if let Sharing::Global { ranked, .. } = &self.sharing {
            out.extend(ranked[positions].iter().map(|r| Exceedance {
                element: ElementId::from(r.id),
                stress: range.stress,
                threshold: r.threshold,
            }));
        }
    }

    fn most_exceeding(&self) -> Option<Exceedance> {
        let Sharing::Global { ranked, cursor, .. } = &self.sharing else {
            let mut all = Vec::new();
            self.exceedances(&mut all);
            return most_exceeding_of(&all);
        };
        if self.n_intact == 0 {
            return None;
        }
        // All intact fibers carry the same stress, so the ratio σ/x falls
        // along the threshold order; only fibers whose ratio rounds to the
        // same value as the weakest one can win the tie on a lower id.
        let stress = self.stress(0);
        let mut best: Option<Exceedance> = None;
        for (r, _) in ranked[*cursor..]
            .iter()
            .zip(&self.intact[*cursor..])
            .filter(|(_, ok)| **ok)
        {
            let threshold = r.threshold;
            if threshold >= stress {
                break;
            }
            let e = Exceedance {
                element: ElementId::from(r.id),
                stress,
                threshold,
            };
            match best {
                None => best = Some(e),
                Some(b) if e.ratio() == b.ratio() => {
                    if e.element < b.element {
                        best = Some(e);
                    }
                }
                Some(_) => break,
            }
        }
        best
    }

    fn exceedance_of(&self, element: ElementId) -> Option<Exceedance> {
        let (i, slot) = self.check_intact(element).ok()?;
        let threshold = match &self.sharing {
            // Beside the intact flag just read, not in the array by id.
            Sharing::Global { ranked, .. } => ranked[slot].threshold,
            Sharing::Local { .. } => self.thresholds[i],
        };
        Some(Exceedance {
            element,
            stress: self.stress(i),
            threshold,
        })
    }

    fn redraw_threshold(&self, _element: ElementId, _rng: &mut Pcg64) -> Option<f64> {
        None // quenched disorder: a broken fiber stays broken
    }

    fn rupture(
        &mut self,
        element: ElementId,
        new_threshold: Option<f64>,
    ) -> Result<RuptureOutcome, HandlerError> {
        let (i, slot) = self.check_intact(element)?;
        if let Some(t) = new_threshold {
            return Err(HandlerError::Element {
                element,
                what: ElementFault::NewThreshold {
                    law: "fibers do not anneal".into(),
                    given: Some(t),
                },
            });
        }
        self.intact[slot] = false;
        self.n_intact -= 1;
        if let Sharing::Global { next, .. } = &mut self.sharing {
            *next = slot + 1;
        }
        if let Sharing::Local {
            prev,
            next,
            critical,
            critical_of,
        } = &mut self.sharing
        {
            critical.remove(&(critical_of[i], i as u32));
            let (p, q) = (prev[i] as usize, next[i] as usize);
            if self.n_intact > 0 {
                next[p] = q as u32;
                prev[q] = p as u32;
                self.rekey_local(p);
                if q != p {
                    self.rekey_local(q);
                }
            }
        }
        Ok(RuptureOutcome {
            damage_after: 1,
            stiffness_after: 0.0,
        })
    }

    fn is_collapsed(&self) -> bool {
        self.n_intact == 0
    }

    fn observable_names(&self) -> Vec<String> {
        vec!["intact_fraction".into()]
    }

    fn observables(&self) -> Vec<f64> {
        let mut out = Vec::with_capacity(1);
        self.observables_into(&mut out);
        out
    }

    fn observables_into(&self, out: &mut Vec<f64>) {
        out.push(self.n_intact as f64 / self.thresholds.len() as f64);
    }

    fn state_digest(&self) -> u64 {
        let mut d = Fnv64::new();
        d.u64(self.thresholds.len() as u64).f64(self.load);
        for (x, &ok) in self.thresholds.iter().zip(&self.intact_by_id()) {
            d.f64(*x).bytes(&[u8::from(ok)]);
        }
        d.finish()
    }

    fn save_state(&self) -> Result<HandlerState, StateError> {
        let mut intact = vec![0u64; self.intact.len().div_ceil(64)];
        for (i, _) in self
            .intact_by_id()
            .iter()
            .enumerate()
            .filter(|(_, ok)| **ok)
        {
            intact[i / 64] |= 1 << (i % 64);
        }
        let state = BundleState {
            fibers: self.thresholds.len() as u64,
            intact,
            load: self.load,
        };
        HandlerState::encode(self.model(), STATE_VERSION, &state)
    }

    fn restore_state(&mut self, state: &HandlerState) -> Result<(), StateError> {
        let s: BundleState = state.decode(self.model(), STATE_VERSION)?;
        let n = self.thresholds.len();
        if s.fibers != n as u64 || s.intact.len() != n.div_ceil(64) {
            return Err(StateError::mismatch(
                self.model(),
                format!("{} fibers in the checkpoint, {n} in the model", s.fibers),
            ));
        }
        if !s.load.is_finite() {
            return Err(StateError::mismatch(self.model(), "a non-finite load"));
        }
        let bit = |i: usize| s.intact[i / 64] >> (i % 64) & 1 == 1;
        match &self.sharing {
            Sharing::Global { ranked, .. } => {
                for (ok, r) in self.intact.iter_mut().zip(ranked) {
                    *ok = bit(r.id as usize);
                }
            }
            Sharing::Local { .. } => {
                for (i, ok) in self.intact.iter_mut().enumerate() {
                    *ok = bit(i);
                }
            }
        }
        self.n_intact = self.intact.iter().filter(|&&ok| ok).count();
        self.load = s.load;
        self.rebuild_sharing();
        Ok(())
    }
}

impl crate::solvers::Model for FiberBundle {}

impl crate::output::ModelOutput for FiberBundle {
    /// Fiber i at x = i (its place on the ring under local sharing, where
    /// fibers i and i ± 1 mod N are neighbours); y = 0. Dimensionless.
    fn element_positions(&self) -> Option<Vec<[f64; 2]>> {
        Some(
            (0..self.thresholds.len())
                .map(|i| [i as f64, 0.0])
                .collect(),
        )
    }
}

/// Bytes per fiber, global load sharing (see [`crate::resources`]).
pub const FIBER_GLOBAL_BYTES: f64 = 60.0;
/// Bytes per fiber, local load sharing (see [`crate::resources`]).
pub const FIBER_LOCAL_BYTES: f64 = 230.0;

impl crate::solvers::Solver for FiberBundleConfig {
    fn name(&self) -> &'static str {
        "fiber_bundle"
    }

    fn check(&self, drive: &crate::kernel::DriveMode) -> Result<(), crate::kernel::ConfigError> {
        self.validate()?;
        // A schedule's load is linear in the tick: ≥ 0 at its first and
        // last tick is ≥ 0 at every tick (the bundle takes tension only).
        if let crate::kernel::DriveMode::Schedule {
            initial, increment, ..
        } = *drive
        {
            let last = drive.planned_ticks().unwrap_or(1).max(1) as f64;
            for (n, load) in [
                (1.0, initial + increment),
                (last, initial + last * increment),
            ] {
                if load < 0.0 {
                    return Err(crate::kernel::ConfigError::rule(
                        "drive.increment",
                        format!(
                            "the fiber bundle takes a tensile load ≥ 0 per fiber, but the schedule's tick {n} applies drive.initial + {n}·drive.increment = {initial} + {n}·{increment} = {load}: give drive.initial and drive.increment with initial + n·increment ≥ 0 over the run"
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    fn draw_disorder(&self, rng: &mut Pcg64) -> Vec<f64> {
        self.draw_thresholds(rng)
    }

    fn build(
        &self,
        disorder: Vec<f64>,
        _drive: &crate::kernel::DriveMode,
    ) -> Result<Box<dyn crate::solvers::Model>, HandlerError> {
        Ok(Box::new(FiberBundle::new(self, disorder)?))
    }

    fn memory_estimate(&self) -> crate::solvers::MemoryEstimate {
        let n = self.fibers as f64;
        let per = match self.load_sharing {
            LoadSharing::Local => FIBER_LOCAL_BYTES,
            _ => FIBER_GLOBAL_BYTES,
        };
        crate::solvers::MemoryEstimate {
            bytes: n * per,
            basis: format!("{n} fibers × {per} B"),
            elements: n,
        }
    }

    fn fill_sections(&self, sections: &mut crate::solvers::SolverSections) {
        sections.fiber_bundle = Some(self.clone());
    }

    /// The bundle saves its broken set (N/8 bytes).
    fn has_checkpoints(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bundle(sharing: LoadSharing, th: &[f64]) -> FiberBundle {
        let cfg = FiberBundleConfig {
            fibers: th.len() as u64,
            load_sharing: sharing,
            threshold: ThresholdDistribution::default(),
        };
        FiberBundle::new(&cfg, th.to_vec()).unwrap()
    }

    #[test]
    fn global_sharing_conserves_load() {
        let mut b = bundle(LoadSharing::Global, &[0.1, 0.5, 0.3, 0.9]);
        b.apply_drive(0.0, 0.2).unwrap();
        b.rupture(0, None).unwrap();
        b.equilibrate().unwrap();
        // Total force N·F/N = 0.8 over 3 intact fibers.
        let s = b.exceedance_of(1).unwrap().stress;
        assert!((s - 0.8 / 3.0).abs() < 1e-15);
        assert!(
            b.rupture(0, None).is_err(),
            "a broken fiber cannot break twice"
        );
    }

    #[test]
    fn local_sharing_hands_load_to_nearest_intact_neighbours() {
        let mut b = bundle(LoadSharing::Local, &[0.5; 6]);
        b.apply_drive(0.0, 1.0).unwrap();
        b.rupture(2, None).unwrap();
        b.rupture(3, None).unwrap();
        // Fibers 1 and 4 each take half of the two broken fibers' load.
        assert_eq!(b.exceedance_of(1).unwrap().stress, 2.0);
        assert_eq!(b.exceedance_of(4).unwrap().stress, 2.0);
        assert_eq!(b.exceedance_of(0).unwrap().stress, 1.0);
        let total: f64 = [0, 1, 4, 5]
            .iter()
            .map(|&i| b.exceedance_of(i).unwrap().stress)
            .sum();
        assert_eq!(total, 6.0, "load is conserved on the ring");
        for i in [0, 1, 4] {
            b.rupture(i, None).unwrap();
        }
        assert_eq!(
            b.exceedance_of(5).unwrap().stress,
            6.0,
            "last fiber carries all"
        );
        // The critical load of the last fiber is its threshold over its factor.
        assert_eq!(b.load_to_next_threshold().unwrap().unwrap().load, 0.5 / 6.0);
    }

    #[test]
    fn local_exceedances_match_a_brute_force_scan() {
        let th: Vec<f64> = (0..50)
            .map(|i| ((i * 37) % 50) as f64 / 50.0 + 0.01)
            .collect();
        let mut b = bundle(LoadSharing::Local, &th);
        b.apply_drive(0.0, 0.3).unwrap();
        for k in [3, 4, 10, 11, 12, 30] {
            b.rupture(k, None).unwrap();
        }
        let mut fast = Vec::new();
        b.exceedances(&mut fast);
        let mut slow: Vec<ElementId> = (0..50)
            .filter(|&i| b.exceedance_of(i).is_some_and(|e| e.stress > e.threshold))
            .collect();
        let mut fast_ids: Vec<ElementId> = fast.iter().map(|e| e.element).collect();
        fast_ids.sort_unstable();
        slow.sort_unstable();
        assert_eq!(fast_ids, slow);
        assert!(!slow.is_empty());
    }
}
