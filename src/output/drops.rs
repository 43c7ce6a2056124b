//! The largest drops of one observable during a run (the lattice's centre
//! pressure) and the maps of the state just before and just after each:
//! the paper's Fig. 13, pressure maps before and after a pressure drop.
//!
//! A **drop** is a maximal run of consecutive ticks over which the watched
//! value decreases strictly. It starts at the last tick before the decrease
//! (`before`) and ends at the last tick of the decrease (`after`); its size
//! is value(before) − value(after). Drops are ranked by size, larger first,
//! ties by the earlier `before` tick, so the ranking is total. [`drops_of`]
//! finds the drops of a finished series (the `p_centre` column of
//! `probes.csv`), [`largest`] keeps the k largest; [`DropTracker`] finds
//! the same k while the run goes and keeps their maps.
//!
//! **Why in memory and not by replay.** A map needs the state at its tick.
//! The tracker keeps the map values (one f64 and one flag per truss) of the
//! last tick and of the tick where the current decrease started, plus those
//! of the k largest drops so far: O(trusses) copies per tick, small against
//! a tick's solve. A replay after the run would re-simulate the run up to
//! the latest chosen drop (the lattice fields are re-solved, not logged),
//! about as much again as the run itself. A drop is settled when the tick
//! after it does not decrease, from the very values `probes.csv` receives,
//! so the tracker's pairs are exactly the ones [`largest`] chooses from
//! `probes.csv` after the run (tested below).
//!
//! [`write_drop_maps`] draws each pair on one colour scale (the range of both
//! maps), as `maps/dropK_before_TICK.png` and `maps/dropK_after_TICK.png`
//! (K = rank from 1, TICK = the drive tick), and lists the pairs in
//! `drops.csv`.

use std::path::Path;

use super::StationMap;
use super::fields::{FieldSnapshot, FieldsError, plot_truss_map};

/// One drop of the watched value: from `before` to `after`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DropSpan {
    /// Last tick before the decrease.
    pub before_tick: u64,
    /// Last tick of the decrease.
    pub after_tick: u64,
    /// Value at `before_tick`.
    pub before: f64,
    /// Value at `after_tick`.
    pub after: f64,
}

impl DropSpan {
    /// value(before) − value(after), > 0.
    pub fn size(&self) -> f64 {
        self.before - self.after
    }

    /// The ranking: larger drops first, then the earlier one.
    fn ranks_before(&self, other: &DropSpan) -> std::cmp::Ordering {
        other
            .size()
            .total_cmp(&self.size())
            .then(self.before_tick.cmp(&other.before_tick))
    }
}

/// Every drop of a series of (tick, value), in tick order.
pub fn drops_of(series: &[(u64, f64)]) -> Vec<DropSpan> {
    let mut out = Vec::new();
    let mut start: Option<usize> = None;
    for i in 1..series.len() {
        if series[i].1 < series[i - 1].1 {
            start.get_or_insert(i - 1);
        } else if let Some(s) = start.take() {
            out.push(drop_between(series[s], series[i - 1]));
        }
    }
    if let Some(s) = start {
        out.push(drop_between(series[s], series[series.len() - 1]));
    }
    out
}

fn drop_between(before: (u64, f64), after: (u64, f64)) -> DropSpan {
    DropSpan {
        before_tick: before.0,
        after_tick: after.0,
        before: before.1,
        after: after.1,
    }
}

/// The `k` largest of `drops`, ranked (module docs).
pub fn largest(mut drops: Vec<DropSpan>, k: usize) -> Vec<DropSpan> {
    drops.sort_by(DropSpan::ranks_before);
    drops.truncate(k);
    drops
}

/// The state of one tick as the tracker keeps it.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct Frame {
    tick: u64,
    time: f64,
    value: f64,
    map: StationMap,
}

/// A drop with the maps before and after it.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct DropPair {
    /// The drop.
    pub drop: DropSpan,
    /// Simulation time at `before_tick`.
    pub before_time: f64,
    /// Simulation time at `after_tick`.
    pub after_time: f64,
    /// The map at `before_tick`.
    pub before_map: StationMap,
    /// The map at `after_tick`.
    pub after_map: StationMap,
}

/// Finds the `count` largest drops of a value while a run goes, keeping
/// their maps (module docs).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct DropTracker {
    count: usize,
    prev: Option<Frame>,
    start: Option<Frame>,
    kept: Vec<DropPair>,
}

impl DropTracker {
    /// A tracker of the `count` largest drops.
    pub fn new(count: usize) -> Self {
        Self {
            count,
            prev: None,
            start: None,
            kept: Vec::new(),
        }
    }

    /// Take one tick: its number, time, watched value and map (in tick order).
    pub fn observe(&mut self, tick: u64, time: f64, value: f64, map: StationMap) {
        if let Some(prev) = self.prev.take() {
            if value < prev.value {
                // Keeps the frame where the decrease started; a frame inside it is dropped.
                self.start.get_or_insert(prev);
            } else if let Some(start) = self.start.take() {
                self.offer(start, prev);
            }
        }
        self.prev = Some(Frame {
            tick,
            time,
            value,
            map,
        });
    }

    /// The kept drops, ranked, once the run is over (a decrease still going
    /// at the last tick ends there).
    pub fn finish(mut self) -> Vec<DropPair> {
        if let (Some(start), Some(prev)) = (self.start.take(), self.prev.take()) {
            self.offer(start, prev);
        }
        self.kept
    }

    /// Keep the drop from `before` to `after` if it is among the largest so far.
    fn offer(&mut self, before: Frame, after: Frame) {
        let drop = drop_between((before.tick, before.value), (after.tick, after.value));
        let at = self
            .kept
            .partition_point(|k| k.drop.ranks_before(&drop).is_lt());
        if at >= self.count {
            return;
        }
        self.kept.insert(
            at,
            DropPair {
                drop,
                before_time: before.time,
                after_time: after.time,
                before_map: before.map,
                after_map: after.map,
            },
        );
        self.kept.truncate(self.count);
    }
}

/// The columns of `drops.csv` for the watched observable `observable` of `model`.
pub fn drop_columns(model: &str, observable: &str) -> Vec<super::columns::Column> {
    use super::columns::{self, Column};
    let time = columns::time_unit(model);
    let value = |suffix: &str, description: &str| {
        columns::observable(model, observable, description)
            .renamed(&format!("{observable}{suffix}"))
    };
    vec![
        Column::new("rank", "1", "rank of the drop, largest first"),
        Column::new("before_tick", "1", "the tick before the drop"),
        Column::new("after_tick", "1", "the tick after the drop"),
        Column::new("before_time", time, "time of before_tick"),
        Column::new("after_time", time, "time of after_tick"),
        value("_before", "the watched value at before_tick"),
        value("_after", "the watched value at after_tick"),
        columns::observable(model, observable, "the drop, before minus after").renamed("drop"),
    ]
}

/// Draw each pair of `pairs` (ranked) into `maps` on one colour scale per
/// pair, over the line cells of `geometry`, and return the text of
/// `drops.csv` (`rank,before_tick,after_tick,before_time,after_time,`
/// then the value before and after under `observable`'s name, and the drop).
pub fn write_drop_maps(
    maps: &Path,
    geometry: &FieldSnapshot,
    observable: &str,
    pairs: &[DropPair],
) -> Result<String, FieldsError> {
    let mut csv = format!(
        "rank,before_tick,after_tick,before_time,after_time,{observable}_before,{observable}_after,drop\n"
    );
    for (k, pair) in pairs.iter().enumerate() {
        let rank = k + 1;
        let d = &pair.drop;
        let (lo, hi) = [&pair.before_map, &pair.after_map]
            .iter()
            .flat_map(|m| m.values.iter().zip(&m.mask).filter(|&(_, &on)| on))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (&v, _)| {
                (lo.min(v), hi.max(v))
            });
        let (lo, hi) = if lo <= hi { (lo, hi) } else { (0.0, 0.0) };
        for (when, tick, time, map) in [
            ("before", d.before_tick, pair.before_time, &pair.before_map),
            ("after", d.after_tick, pair.after_time, &pair.after_map),
        ] {
            let title = format!(
                "drop {rank} ({observable} {:.4} → {:.4}), {when}: tick {tick}, t = {time} s",
                d.before, d.after
            );
            plot_truss_map(
                &maps.join(format!("drop{rank}_{when}_{tick:04}.png")),
                geometry,
                &map.values,
                &map.mask,
                lo,
                hi,
                &title,
                &map.label,
            )?;
        }
        csv += &format!(
            "{rank},{},{},{},{},{},{},{}\n",
            d.before_tick,
            d.after_tick,
            pair.before_time,
            pair.after_time,
            d.before,
            d.after,
            d.size()
        );
    }
    Ok(csv)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map_of(tick: u64) -> StationMap {
        StationMap {
            stem: "p".into(),
            values: vec![tick as f64],
            mask: vec![true],
            lo: 0.0,
            hi: 1.0,
            title: String::new(),
            label: "p".into(),
        }
    }

    #[test]
    fn drops_are_maximal_decreasing_runs() {
        let s: Vec<(u64, f64)> = [1.0, 3.0, 2.0, 1.5, 1.5, 4.0, 3.0, 5.0, 2.0]
            .iter()
            .enumerate()
            .map(|(k, &v)| (k as u64 + 1, v))
            .collect();
        let d = drops_of(&s);
        let spans: Vec<(u64, u64, f64)> = d
            .iter()
            .map(|d| (d.before_tick, d.after_tick, d.size()))
            .collect();
        assert_eq!(spans, vec![(2, 4, 1.5), (6, 7, 1.0), (8, 9, 3.0)]);
        let top: Vec<u64> = largest(d, 2).iter().map(|d| d.before_tick).collect();
        assert_eq!(top, vec![8, 2]);
    }

    #[test]
    fn the_tracker_keeps_the_drops_the_finished_series_gives() {
        // A rising, jagged series with drops of every size, ties included.
        let mut x = 0.3_f64;
        let series: Vec<(u64, f64)> = (1..=400u64)
            .map(|t| {
                x = (x * 3.7 * (1.0 - x)).clamp(1e-6, 1.0 - 1e-6);
                let v = 0.01 * t as f64
                    + if t % 17 == 0 {
                        0.0
                    } else {
                        (x * 8.0).round() * 0.05
                    };
                (t, v)
            })
            .collect();
        for k in [0, 1, 2, 5, 1000] {
            let mut tr = DropTracker::new(k);
            for &(t, v) in &series {
                tr.observe(t, 0.5 * t as f64, v, map_of(t));
            }
            let kept = tr.finish();
            let want = largest(drops_of(&series), k);
            assert_eq!(kept.len(), want.len().min(k));
            assert!(
                k < 5 || want.len() >= 5,
                "the series has too few drops to test"
            );
            for (p, w) in kept.iter().zip(&want) {
                assert_eq!(p.drop, *w);
                assert_eq!(p.before_map.values, vec![w.before_tick as f64]);
                assert_eq!(p.after_map.values, vec![w.after_tick as f64]);
                assert_eq!(p.after_time, 0.5 * w.after_tick as f64);
            }
        }
    }

    #[test]
    fn a_decrease_at_the_end_is_a_drop() {
        let mut tr = DropTracker::new(3);
        for (t, v) in [(1, 1.0), (2, 2.0), (3, 1.0), (4, 0.5)] {
            tr.observe(t, t as f64, v, map_of(t));
        }
        let kept = tr.finish();
        assert_eq!(kept.len(), 1);
        assert_eq!((kept[0].drop.before_tick, kept[0].drop.after_tick), (2, 4));
    }
}
