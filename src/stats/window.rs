//! The analysis windows of an injection run, fixed by a rule before any
//! avalanche statistic is looked at (issue 24, item 3; Alava, Nukala &
//! Zapperi, Adv. Phys. 55, 349 (2006), §5: the pre-peak "hardening" regime
//! and the post-peak regime up to macroscopic failure are analysed
//! separately, never the whole run with its breakdown).
//!
//! The rule uses only the run's own per-tick series — the centre pressure
//! `p_centre` and the broken fraction from `probes.csv`, the avalanche of
//! each tick from `avalanches.csv` — and is the same for every rate and
//! every lattice size:
//!
//! 1. **first rupture**: the first tick with an avalanche;
//! 2. **peak**: the running maximum M of the centre pressure at the first
//!    tick where the pressure falls below (1 − [`PEAK_DROP`]) M. 10 % is
//!    larger than the tick-to-tick dips of the rising branch (≤ 4.2 % in
//!    `lattice_injection_qs_1e-4`, seed 1, 16 × 16) and smaller than the drop
//!    that ends it. If the pressure never drops that far, the peak is the
//!    maximum of the whole run and there is no plateau;
//! 3. **breakdown**: the first tick after the peak whose centre pressure is
//!    below [`BREAKDOWN_PRESSURE`] = ½ of the peak pressure (the crack has
//!    drained the injection point while the flux still rises), or whose
//!    avalanche breaks at least [`BREAKDOWN_BROKEN`] = 5 % of all elements in
//!    that one tick (a macroscopic failure in one avalanche, as a fast drive
//!    can produce); the end of the run if neither happens.
//!
//! The windows, inclusive tick ranges like `rupture stats --ticks A..B`:
//! **pre-peak** = first rupture ..= peak; **plateau** = peak + 1 ..=
//! breakdown − 1 (the breakdown avalanche itself is excluded: it is the
//! failure, not part of the steady state). The thresholds are round numbers
//! chosen from the pressure curve alone, once, before the fits.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;
use thiserror::Error;

/// Relative drop of the centre pressure below its running maximum that confirms the peak.
pub const PEAK_DROP: f64 = 0.10;

/// Breakdown when the centre pressure falls below this fraction of the peak pressure.
pub const BREAKDOWN_PRESSURE: f64 = 0.5;

/// Breakdown when one tick's avalanche breaks at least this fraction of all elements.
pub const BREAKDOWN_BROKEN: f64 = 0.05;

/// One drive tick of a run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TickSample {
    /// Drive tick (1-based, as in probes.csv).
    pub tick: u64,
    /// Centre pressure after the tick.
    pub pressure: f64,
    /// Broken fraction of the elements after the tick (NaN if the run does not record it).
    pub broken_fraction: f64,
    /// Size of the tick's avalanche (0 when nothing ruptured).
    pub avalanche: u64,
}

/// An inclusive range of ticks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct TickRange {
    /// First tick.
    pub first: u64,
    /// Last tick (inclusive).
    pub last: u64,
}

impl TickRange {
    /// True when first ≤ tick ≤ last.
    pub fn contains(&self, tick: u64) -> bool {
        self.first <= tick && tick <= self.last
    }
}

impl From<TickRange> for crate::analysis::Window {
    /// The `--ticks first..last` window of `rupture stats`.
    fn from(r: TickRange) -> Self {
        crate::analysis::Window {
            tick_min: Some(r.first),
            tick_max: Some(r.last),
            ..Default::default()
        }
    }
}

/// Which window of the rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum WindowKind {
    /// First rupture to the centre-pressure peak.
    PrePeak,
    /// After the peak up to the breakdown.
    Plateau,
}

impl std::str::FromStr for WindowKind {
    type Err = WindowError;

    /// "pre-peak" or "plateau".
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "pre-peak" => Ok(Self::PrePeak),
            "plateau" => Ok(Self::Plateau),
            other => Err(WindowError::Kind(other.to_string())),
        }
    }
}

/// What ended the plateau.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Breakdown {
    /// The centre pressure fell below BREAKDOWN_PRESSURE × peak.
    Pressure,
    /// One avalanche broke at least BREAKDOWN_BROKEN of the elements.
    Broken,
    /// Neither: the plateau runs to the last tick.
    EndOfRun,
    /// The pressure never dropped PEAK_DROP below its maximum: no peak, no plateau.
    NoPeak,
}

/// The rule's landmarks and windows for one run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RunWindows {
    /// First tick with an avalanche.
    pub first_rupture: u64,
    /// Tick of the centre-pressure peak.
    pub peak_tick: u64,
    /// Centre pressure at the peak.
    pub peak_pressure: f64,
    /// First tick of breakdown (None for EndOfRun and NoPeak).
    pub breakdown_tick: Option<u64>,
    /// What ended the plateau.
    pub breakdown: Breakdown,
    /// First rupture ..= peak.
    pub pre_peak: TickRange,
    /// Peak + 1 ..= breakdown − 1 (None when empty or without a peak).
    pub plateau: Option<TickRange>,
}

impl RunWindows {
    /// The window of the given kind (the plateau may be absent).
    pub fn range(&self, kind: WindowKind) -> Option<TickRange> {
        match kind {
            WindowKind::PrePeak => Some(self.pre_peak),
            WindowKind::Plateau => self.plateau,
        }
    }
}

/// Errors of the window rule.
#[derive(Debug, Error)]
pub enum WindowError {
    /// A file could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A needed column is missing.
    #[error("{}: no column {column:?} in the header", path.display())]
    Column {
        /// The file.
        path: PathBuf,
        /// The column.
        column: String,
    },
    /// A value is not a number.
    #[error("{}:{line}: column {column:?} is {value:?}, not a number", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// The column.
        column: String,
        /// The text found.
        value: String,
    },
    /// The series is empty or no tick has an avalanche.
    #[error("the run has no avalanche: no window can start at a first rupture")]
    NoRupture,
    /// Ticks are not strictly increasing.
    #[error("ticks are not strictly increasing at tick {0}")]
    Order(u64),
    /// An unknown window name.
    #[error("unknown window {0:?}: expected pre-peak or plateau")]
    Kind(String),
}

/// Steps 2 and 3 of the rule (module docs) fed one tick at a time: what a
/// run that stops at breakdown (`lattice.stop_at_breakdown`) evaluates
/// after each tick, and what [`run_windows`] applies to a finished run's
/// series — one rule, so the windows of a stopped run are those of the
/// same run continued. Every decision uses only the ticks seen so far.
#[derive(Debug, Clone, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct BreakdownWatch {
    /// Ticks observed.
    seen: usize,
    /// Index (0-based, in observation order) of the running maximum.
    max_at: usize,
    /// The running maximum of the centre pressure.
    max: f64,
    /// Index of the confirmed peak, once the pressure fell PEAK_DROP below it.
    peak: Option<usize>,
    /// Before the peak is confirmed: the first tick after the running
    /// maximum that would be a breakdown if that maximum is the peak.
    candidate: Option<(usize, Breakdown)>,
    /// Broken fraction of the previous tick.
    last_broken: f64,
    /// The breakdown (its index and cause), once known.
    ended: Option<(usize, Breakdown)>,
}

impl BreakdownWatch {
    /// Observe the next tick's centre pressure and broken fraction. Returns
    /// the breakdown (its index in observation order and its cause) once it
    /// is known, `None` before. The breakdown can be known a few ticks after
    /// it happened: a tick after the running maximum that breaks ≥ 5 % of
    /// the elements is a breakdown only once that maximum is confirmed as
    /// the peak.
    pub fn observe(&mut self, pressure: f64, broken_fraction: f64) -> Option<(usize, Breakdown)> {
        if self.ended.is_some() {
            return self.ended;
        }
        let i = self.seen;
        self.seen += 1;
        let jump = broken_fraction - self.last_broken;
        self.last_broken = broken_fraction;
        if self.peak.is_some() {
            self.ended = self.cause(pressure, jump).map(|c| (i, c));
            return self.ended;
        }
        if i == 0 {
            (self.max_at, self.max) = (0, pressure);
        }
        if pressure > self.max {
            (self.max_at, self.max, self.candidate) = (i, pressure, None);
        } else {
            if i > self.max_at && self.candidate.is_none() {
                self.candidate = self.cause(pressure, jump).map(|c| (i, c));
            }
            // Peak: the running maximum at the first drop of PEAK_DROP below it.
            if pressure < (1.0 - PEAK_DROP) * self.max {
                self.peak = Some(self.max_at);
                self.ended = self.candidate;
            }
        }
        self.ended
    }

    /// Step 3's criterion at a tick after the (candidate) peak: the pressure
    /// below BREAKDOWN_PRESSURE × peak, or one tick's jump of the broken
    /// fraction of at least BREAKDOWN_BROKEN.
    fn cause(&self, pressure: f64, jump: f64) -> Option<Breakdown> {
        if pressure < BREAKDOWN_PRESSURE * self.max {
            Some(Breakdown::Pressure)
        } else if jump >= BREAKDOWN_BROKEN {
            Some(Breakdown::Broken)
        } else {
            None
        }
    }

    /// True once the breakdown is known.
    pub fn broke_down(&self) -> bool {
        self.ended.is_some()
    }
}

/// Applies the rule (module docs) to a run's per-tick series, ordered by tick.
pub fn run_windows(series: &[TickSample]) -> Result<RunWindows, WindowError> {
    for w in series.windows(2) {
        if w[1].tick <= w[0].tick {
            return Err(WindowError::Order(w[1].tick));
        }
    }
    let first_rupture = series
        .iter()
        .find(|t| t.avalanche > 0)
        .ok_or(WindowError::NoRupture)?
        .tick;
    // Steps 2 and 3, tick by tick, as a run that stops at breakdown sees them.
    let mut watch = BreakdownWatch::default();
    let found = series
        .iter()
        .find_map(|t| watch.observe(t.pressure, t.broken_fraction));
    let Some(peak) = watch.peak else {
        let max_at = watch.max_at;
        let t = &series[max_at];
        return Ok(RunWindows {
            first_rupture,
            peak_tick: t.tick,
            peak_pressure: t.pressure,
            breakdown_tick: None,
            breakdown: Breakdown::NoPeak,
            pre_peak: TickRange {
                first: first_rupture,
                last: t.tick.max(first_rupture),
            },
            plateau: None,
        });
    };
    let (peak_tick, peak_pressure) = (series[peak].tick, series[peak].pressure);
    let breakdown = match found {
        Some((i, cause)) => (cause, Some(i)),
        None => (Breakdown::EndOfRun, None),
    };
    let last = breakdown
        .1
        .map_or(series[series.len() - 1].tick, |i| series[i - 1].tick);
    let plateau = series
        .get(peak + 1)
        .map(|t| t.tick)
        .filter(|&first| first <= last)
        .map(|first| TickRange { first, last });
    Ok(RunWindows {
        first_rupture,
        peak_tick,
        peak_pressure,
        breakdown_tick: breakdown.1.map(|i| series[i].tick),
        breakdown: breakdown.0,
        pre_peak: TickRange {
            first: first_rupture.min(peak_tick),
            last: peak_tick,
        },
        plateau,
    })
}

/// A comma-separated table's header and rows.
fn read_table(path: &Path) -> Result<(Vec<String>, Vec<Vec<String>>), WindowError> {
    let text = std::fs::read_to_string(path).map_err(|source| WindowError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut lines = text.lines();
    let head = lines
        .next()
        .unwrap_or_default()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .filter(|l| !l.is_empty())
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    Ok((head, rows))
}

/// The value of `column` in each row, parsed.
fn column<T: std::str::FromStr>(
    path: &Path,
    head: &[String],
    rows: &[Vec<String>],
    name: &str,
) -> Result<Vec<T>, WindowError> {
    let c = head
        .iter()
        .position(|h| h == name)
        .ok_or_else(|| WindowError::Column {
            path: path.to_path_buf(),
            column: name.to_string(),
        })?;
    rows.iter()
        .enumerate()
        .map(|(k, r)| {
            let v = r.get(c).map(String::as_str).unwrap_or("");
            v.parse::<T>().map_err(|_| WindowError::Parse {
                path: path.to_path_buf(),
                line: k + 2,
                column: name.to_string(),
                value: v.to_string(),
            })
        })
        .collect()
}

/// The per-tick series of a run directory: tick, p_centre and broken_fraction (if present) from probes.csv, sizes from avalanches.csv.
pub fn read_run_series(dir: &Path) -> Result<Vec<TickSample>, WindowError> {
    let probes = dir.join("probes.csv");
    let (head, rows) = read_table(&probes)?;
    let ticks: Vec<u64> = column(&probes, &head, &rows, "tick")?;
    let pressure: Vec<f64> = column(&probes, &head, &rows, "p_centre")?;
    let broken: Vec<f64> = match column(&probes, &head, &rows, "broken_fraction") {
        Ok(b) => b,
        Err(WindowError::Column { .. }) => vec![f64::NAN; ticks.len()],
        Err(e) => return Err(e),
    };
    let av_path = dir.join("avalanches.csv");
    let (ahead, arows) = read_table(&av_path)?;
    let av_ticks: Vec<u64> = column(&av_path, &ahead, &arows, "tick")?;
    let sizes: Vec<u64> = column(&av_path, &ahead, &arows, "size")?;
    let by_tick: BTreeMap<u64, u64> = av_ticks.into_iter().zip(sizes).collect();
    Ok(ticks
        .iter()
        .zip(pressure.iter().zip(&broken))
        .map(|(&tick, (&pressure, &broken_fraction))| TickSample {
            tick,
            pressure,
            broken_fraction,
            avalanche: by_tick.get(&tick).copied().unwrap_or(0),
        })
        .collect())
}

/// The rule applied to a run directory (probes.csv and avalanches.csv).
pub fn run_dir_windows(dir: &Path) -> Result<RunWindows, WindowError> {
    run_windows(&read_run_series(dir)?)
}

/// The sizes of the avalanches inside their realization's window (realizations without a window contribute nothing).
pub fn sizes_in_windows(
    avalanches: &[crate::analysis::Avalanche],
    windows: &BTreeMap<u64, TickRange>,
) -> Vec<u64> {
    avalanches
        .iter()
        .filter(|a| {
            windows
                .get(&a.realization)
                .is_some_and(|w| w.contains(a.tick))
        })
        .map(|a| a.size)
        .collect()
}

/// The window of kind `kind` of every realization of an ensemble directory (`r00000/`, … with their probes.csv), keyed by realization; those without that window are left out.
pub fn ensemble_windows(
    dir: &Path,
    realizations: &[u64],
    kind: WindowKind,
) -> Result<BTreeMap<u64, TickRange>, WindowError> {
    let mut out = BTreeMap::new();
    for &r in realizations {
        let w = run_dir_windows(&dir.join(crate::ensemble::realization_dir_name(r)))?;
        if let Some(range) = w.range(kind) {
            out.insert(r, range);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A series from (pressure, broken fraction, avalanche) per tick, ticks 1, 2, ….
    fn series(rows: &[(f64, f64, u64)]) -> Vec<TickSample> {
        rows.iter()
            .enumerate()
            .map(|(k, &(pressure, broken_fraction, avalanche))| TickSample {
                tick: k as u64 + 1,
                pressure,
                broken_fraction,
                avalanche,
            })
            .collect()
    }

    #[test]
    fn peak_plateau_and_pressure_breakdown() {
        // Rising with a 5 % dip (not a peak), peak 10 at tick 6, plateau near 8,
        // breakdown when p < 5 at tick 11.
        let s = series(&[
            (1.0, 0.0, 0),
            (2.0, 0.0, 3),
            (4.0, 0.0, 1),
            (3.8, 0.0, 2),
            (6.0, 0.0, 5),
            (10.0, 0.0, 4),
            (8.5, 0.01, 20),
            (8.0, 0.01, 6),
            (8.2, 0.01, 2),
            (6.0, 0.02, 9),
            (4.9, 0.03, 40),
            (7.0, 0.03, 1),
        ]);
        let w = run_windows(&s).expect("windows");
        assert_eq!((w.first_rupture, w.peak_tick), (2, 6));
        assert_eq!(w.peak_pressure, 10.0);
        assert_eq!(w.pre_peak, TickRange { first: 2, last: 6 });
        assert_eq!(w.breakdown, Breakdown::Pressure);
        assert_eq!(w.breakdown_tick, Some(11));
        assert_eq!(w.plateau, Some(TickRange { first: 7, last: 10 }));
        let win: crate::analysis::Window = w.pre_peak.into();
        assert_eq!((win.tick_min, win.tick_max), (Some(2), Some(6)));
    }

    #[test]
    fn broken_fraction_jump_ends_the_plateau() {
        let s = series(&[
            (1.0, 0.0, 1),
            (5.0, 0.0, 2),
            (4.0, 0.01, 3),
            (4.5, 0.02, 3),
            (4.4, 0.08, 500),
            (4.6, 0.08, 1),
        ]);
        let w = run_windows(&s).expect("windows");
        assert_eq!(w.peak_tick, 2);
        assert_eq!(w.breakdown, Breakdown::Broken);
        assert_eq!(w.plateau, Some(TickRange { first: 3, last: 4 }));
    }

    #[test]
    fn no_drop_means_no_plateau_and_no_rupture_is_an_error() {
        let s = series(&[(1.0, 0.0, 0), (2.0, 0.0, 1), (1.9, 0.0, 2), (3.0, 0.0, 1)]);
        let w = run_windows(&s).expect("windows");
        assert_eq!(w.breakdown, Breakdown::NoPeak);
        assert_eq!(w.pre_peak, TickRange { first: 2, last: 4 });
        assert_eq!(w.plateau, None);
        let quiet = series(&[(1.0, 0.0, 0), (2.0, 0.0, 0)]);
        assert!(matches!(run_windows(&quiet), Err(WindowError::NoRupture)));
        assert!("plateau".parse::<WindowKind>().is_ok());
        assert!("whole".parse::<WindowKind>().is_err());
    }

    /// The rule's steps 2 and 3 as two passes over the whole series (peak,
    /// then breakdown from the tick after it): the direct reading of the
    /// module docs, against which the tick-by-tick watch is checked.
    fn two_pass(series: &[TickSample]) -> (Option<usize>, Option<(usize, Breakdown)>) {
        let (mut max_at, mut confirmed) = (0usize, None);
        for (i, t) in series.iter().enumerate() {
            if t.pressure > series[max_at].pressure {
                max_at = i;
            } else if t.pressure < (1.0 - PEAK_DROP) * series[max_at].pressure {
                confirmed = Some(max_at);
                break;
            }
        }
        let Some(peak) = confirmed else {
            return (None, None);
        };
        let p = series[peak].pressure;
        for i in peak + 1..series.len() {
            let jump = series[i].broken_fraction - series[i - 1].broken_fraction;
            if series[i].pressure < BREAKDOWN_PRESSURE * p {
                return (Some(peak), Some((i, Breakdown::Pressure)));
            }
            if jump >= BREAKDOWN_BROKEN {
                return (Some(peak), Some((i, Breakdown::Broken)));
            }
        }
        (Some(peak), None)
    }

    /// On random pressure walks with random broken-fraction jumps (some
    /// ≥ 5 % before the peak is confirmed), the watch finds the two-pass
    /// peak and breakdown, and a series cut right after the watch knew the
    /// breakdown (a run stopped there) has the windows of the whole series.
    #[test]
    fn the_tick_by_tick_watch_is_the_two_pass_rule_and_a_stopped_run_keeps_its_windows() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let mut with_breakdown = 0;
        for _ in 0..3000 {
            let n = rng.random_range(2..60);
            let (mut p, mut b) = (rng.random_range(-0.5..1.0), 0.0);
            let rows: Vec<(f64, f64, u64)> = (0..n)
                .map(|_| {
                    p += rng.random_range(-0.4..0.5);
                    if rng.random_range(0.0..1.0) < 0.1 {
                        b += rng.random_range(0.0..0.08);
                    }
                    (p, b, rng.random_range(0..3))
                })
                .collect();
            let s = series(&rows);
            let mut watch = BreakdownWatch::default();
            let mut known = None;
            for (i, t) in s.iter().enumerate() {
                if let Some(bd) = watch.observe(t.pressure, t.broken_fraction) {
                    known = Some((i, bd));
                    break;
                }
            }
            let (peak, breakdown) = two_pass(&s);
            assert_eq!(watch.peak, peak, "{rows:?}");
            assert_eq!(known.map(|k| k.1), breakdown, "{rows:?}");
            if let (Ok(full), Some((at, _))) = (run_windows(&s), known) {
                with_breakdown += 1;
                match run_windows(&s[..=at]) {
                    Ok(cut) => assert_eq!(cut, full, "{rows:?}"),
                    // Only a run whose first rupture comes after its
                    // breakdown (not a lattice under injection) loses it.
                    Err(WindowError::NoRupture) => {
                        assert!(full.first_rupture > s[at].tick, "{rows:?}")
                    }
                    Err(e) => panic!("{e} for {rows:?}"),
                }
            }
        }
        assert!(
            with_breakdown > 300,
            "{with_breakdown} series with a breakdown"
        );
    }
}
