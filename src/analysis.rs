//! `rupture stats`: avalanche statistics of a logged run or of an ensemble.
//!
//! The input is a run's binary log (every tick with at least one rupture is
//! an avalanche) or an ensemble directory (its merged `avalanches.csv`, one
//! row per avalanche with a `realization` column). A window (tick range
//! and/or load range, inclusive) restricts the analysis, e.g. to the
//! plateau of an injection run, as the paper does.
//!
//! Three quantities are analysed, each a positive integer:
//! * **size** s: rupture events in the avalanche (PHYSICS.md §1);
//! * **duration** j: rupture iterations of its cascade (solve → damage →
//!   re-solve rounds);
//! * **waiting time** τ: drive ticks from the previous avalanche of the same
//!   realization inside the window to this one (the first avalanche of each
//!   realization has none).
//!
//! Instead of a tick or load range, the window can be the **rule** of
//! [`crate::stats::window`] (`--window pre-peak|plateau`): each realization
//! gets its own window from its own probes (first rupture to the
//! centre-pressure peak, or the post-peak plateau up to breakdown), by the
//! same rule for every run ([`apply_window_rule`]).
//!
//! For each, following Clauset, Shalizi & Newman (2009) ([`crate::stats`]):
//! the exact discrete power-law MLE with x_min by minimal KS distance, the
//! semi-parametric bootstrap goodness-of-fit p-value (seeded, parallel,
//! independent of the thread count), and Vuong likelihood-ratio tests against
//! the discrete lognormal and exponential. The sizes also get the two laws
//! that model a cut-off, at the power law's s_min ([`CutoffModels`]): the
//! power law truncated at the largest size (Deluca & Corral 2013, with its
//! Monte Carlo p) and the power law with an exponential cut-off, with its
//! likelihood-ratio test against the pure law (nested, boundary-corrected)
//! and Vuong's test against the truncated one. For a global fiber bundle under
//! the ideal slow drive, the exact Hemmer–Hansen P(s) is added as the
//! reference of the size distribution.

use std::path::Path;

use serde::Serialize;

use crate::ensemble::{EnsembleSpec, realization_dir_name};
use crate::kernel::log::LogContents;
use crate::scenario::Scenario;
use crate::solvers::fiber_bundle::{LoadSharing, theory};
use crate::stats::window::{RunWindows, WindowError, WindowKind, run_dir_windows};
use crate::stats::{
    self, AlternativeComparison, BootstrapOptions, BootstrapResult, CutoffComparison, LogBin,
    PowerLawFit, SizeSummary, TruncatedGof,
};

/// Why avalanches cannot be loaded or analysed.
#[derive(Debug, thiserror::Error)]
pub enum AnalysisError {
    /// The ensemble directory's spec cannot be read.
    #[error(transparent)]
    Ensemble(Box<crate::ensemble::EnsembleError>),
    /// The log cannot be read.
    #[error(transparent)]
    Log(#[from] crate::kernel::log::LogError),
    /// A merged file of an ensemble directory that cannot be read.
    #[error("{path}: {source} ({hint})")]
    Merged {
        /// The file.
        path: String,
        /// The read error.
        source: std::io::Error,
        /// When the file exists.
        hint: &'static str,
    },
    /// A file whose content is not what rupture writes.
    #[error("{path}: {what}")]
    Content {
        /// The file (with `:line` where known).
        path: String,
        /// What is wrong.
        what: String,
    },
    /// A `--ticks` or `--loads` range that cannot be read.
    #[error("{flag} {text:?}: {what}")]
    Range {
        /// The flag.
        flag: &'static str,
        /// Its value.
        text: String,
        /// What is wrong and what would be valid.
        what: &'static str,
    },
    /// `--bins-per-decade 0`.
    #[error("--bins-per-decade must be ≥ 1 (got 0)")]
    Bins,
    /// Nothing to fit: no avalanche at all, or none in the window.
    #[error("{0}")]
    Empty(String),
    /// `--window` without the run's probes.
    #[error("--window needs the run's probes.csv: {0}")]
    Window(#[from] crate::stats::window::WindowError),
    /// An output file could not be written.
    #[error("{path}: {what}")]
    Output {
        /// The file.
        path: String,
        /// What went wrong.
        what: String,
    },
}

impl From<crate::ensemble::EnsembleError> for AnalysisError {
    fn from(e: crate::ensemble::EnsembleError) -> Self {
        Self::Ensemble(Box::new(e))
    }
}

/// Largest size for which the exact reference is evaluated (the tail beyond
/// carries a relative probability mass below 10⁻⁴ for D ∝ s^(−5/2)).
const REFERENCE_MAX_SIZE: u64 = 2000;

/// One avalanche: a drive tick with at least one rupture.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Avalanche {
    /// Realization index (0 for a single run).
    pub realization: u64,
    /// Drive tick.
    pub tick: u64,
    /// Simulation time of the tick.
    pub time: f64,
    /// Drive level of the tick.
    pub load: f64,
    /// Rupture events.
    pub size: u64,
    /// Rupture iterations (duration).
    pub iterations: u64,
}

/// The avalanches of a run or an ensemble, with what they came from.
#[derive(Debug, Clone)]
pub struct AvalancheSet {
    /// Scenario name.
    pub scenario: String,
    /// Model name.
    pub model: String,
    /// The resolved scenario (for exact references), when known.
    pub scenario_toml: Option<String>,
    /// Number of realizations pooled (an ensemble's failed ones excluded).
    pub realizations: u64,
    /// Realizations of an ensemble that the kernel stopped with an error: their avalanches are not pooled.
    pub failed: Vec<u64>,
    /// Every avalanche, ordered by realization then tick.
    pub avalanches: Vec<Avalanche>,
    /// True when a log is damaged or unfinished (its readable part is used).
    pub partial: bool,
    /// `(realization, tick)` of the last tick of every run that ended in
    /// total collapse (end reason `collapse`: no intact element carries
    /// load), which `--exclude-final` drops ([`AvalancheSet::exclude_final`]).
    pub collapses: Vec<(u64, u64)>,
}

impl AvalancheSet {
    /// The avalanches of a log.
    pub fn from_log(contents: &LogContents) -> Self {
        let avalanches = contents
            .ticks
            .iter()
            .filter(|t| !t.events.is_empty())
            .map(|t| Avalanche {
                realization: 0,
                tick: t.tick,
                time: t.time,
                load: t.load,
                size: t.events.len() as u64,
                iterations: u64::from(t.iterations),
            })
            .collect();
        AvalancheSet {
            scenario: contents.header.scenario_name.clone(),
            model: contents.header.model.clone(),
            scenario_toml: Some(contents.header.scenario_toml.clone()),
            realizations: 1,
            failed: Vec::new(),
            avalanches,
            partial: !contents.is_complete(),
            collapses: contents
                .end
                .as_ref()
                .filter(|e| e.reason == crate::kernel::EndReason::Collapse)
                .map(|e| (0, e.ticks))
                .into_iter()
                .collect(),
        }
    }

    /// The set without its final total-collapse avalanches, and those
    /// dropped. A run's final avalanche is dropped when the run ended in
    /// total collapse (its log's end frame, or its `end_reason` in an
    /// ensemble's `ensemble.json`, is `collapse`) and the avalanche is at
    /// the run's last tick: the burst that broke the last intact elements
    /// (a fiber bundle's final avalanche, which holds a finite fraction of
    /// the system and is no sample of the avalanche law). Nothing else is
    /// dropped, whatever its size; a run that ended otherwise keeps all.
    pub fn exclude_final(mut self) -> (Self, Vec<Avalanche>) {
        let finals = std::mem::take(&mut self.collapses);
        let (dropped, kept) = self
            .avalanches
            .into_iter()
            .partition(|a| finals.contains(&(a.realization, a.tick)));
        self.avalanches = kept;
        (self, dropped)
    }

    /// The avalanches of an ensemble directory (its merged `avalanches.csv`).
    pub fn from_ensemble(dir: &Path) -> Result<Self, AnalysisError> {
        let spec = EnsembleSpec::read(dir)?;
        let path = dir.join("avalanches.csv");
        let text = read_merged(
            &path,
            "the merged file exists once every realization is complete: rerun `rupture ensemble` or `rupture merge`",
        )?;
        let mut lines = text.lines();
        let head: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
        let column = |name: &str| {
            head.iter().position(|c| *c == name).ok_or_else(|| AnalysisError::Content {
                path: path.display().to_string(),
                what: format!(
                    "no column {name:?} in the header (expected realization,avalanche,tick,time,load,size,iterations,…)"
                ),
            })
        };
        let cols = [
            column("realization")?,
            column("tick")?,
            column("time")?,
            column("load")?,
            column("size")?,
            column("iterations")?,
        ];
        let mut avalanches = Vec::new();
        for (k, line) in lines.enumerate().filter(|(_, l)| !l.is_empty()) {
            let fields: Vec<&str> = line.split(',').collect();
            let bad = |c: usize| AnalysisError::Content {
                path: format!("{}:{}", path.display(), k + 2),
                what: format!(
                    "column {} is {:?}, not a number",
                    head[c],
                    fields.get(c).copied().unwrap_or("")
                ),
            };
            let int = |c: usize| {
                fields
                    .get(c)
                    .and_then(|v| v.parse::<u64>().ok())
                    .ok_or_else(|| bad(c))
            };
            let real = |c: usize| {
                fields
                    .get(c)
                    .and_then(|v| v.parse::<f64>().ok())
                    .ok_or_else(|| bad(c))
            };
            avalanches.push(Avalanche {
                realization: int(cols[0])?,
                tick: int(cols[1])?,
                time: real(cols[2])?,
                load: real(cols[3])?,
                size: int(cols[4])?,
                iterations: int(cols[5])?,
            });
        }
        let model = std::fs::read_to_string(dir.join(realization_dir_name(0)).join("summary.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|v| v["solver"].as_str().map(String::from))
            .unwrap_or_default();
        let failed = failed_realizations(dir)?;
        let mut seen = std::collections::BTreeSet::new();
        if let Some(&bad) = failed
            .iter()
            .find(|&&i| i >= spec.realizations || !seen.insert(i))
        {
            return Err(AnalysisError::Content {
                path: dir.join("ensemble.json").display().to_string(),
                what: format!(
                    "'failed' lists realization {bad}, which is out of range (0..{}) or repeated",
                    spec.realizations
                ),
            });
        }
        let collapses = collapsed_realizations(dir)?;
        Ok(AvalancheSet {
            scenario: spec.scenario.clone(),
            model,
            scenario_toml: Some(spec.scenario_toml.clone()),
            realizations: spec.realizations - failed.len() as u64,
            failed,
            avalanches,
            partial: false,
            collapses,
        })
    }

    /// The avalanches of a run directory, a log file or an ensemble directory.
    pub fn load(path: &Path) -> Result<Self, AnalysisError> {
        if path.is_dir() && path.join("ensemble-spec.json").exists() {
            return Self::from_ensemble(path);
        }
        let log = if path.is_dir() {
            path.join("events.rlog")
        } else {
            path.to_path_buf()
        };
        let contents = crate::kernel::log::read_log(&log)?;
        Ok(Self::from_log(&contents))
    }
}

/// A merged file of an ensemble directory, or an error naming it and `hint`.
fn read_merged(path: &Path, hint: &'static str) -> Result<String, AnalysisError> {
    std::fs::read_to_string(path).map_err(|source| AnalysisError::Merged {
        path: path.display().to_string(),
        source,
        hint,
    })
}

/// The `failed` list of an ensemble's merged `ensemble.json` (written with
/// avalanches.csv): the realizations whose rows avalanches.csv does not hold.
fn failed_realizations(dir: &Path) -> Result<Vec<u64>, AnalysisError> {
    let path = dir.join("ensemble.json");
    let text = read_merged(
        &path,
        "an ensemble directory is read after its merge, which writes it",
    )?;
    let content = |what: String| AnalysisError::Content {
        path: path.display().to_string(),
        what,
    };
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| content(e.to_string()))?;
    v["failed"]
        .as_array()
        .and_then(|a| a.iter().map(|x| x.as_u64()).collect::<Option<Vec<u64>>>())
        .ok_or_else(|| content("no 'failed' list of realization indices".into()))
}

/// `(realization, last tick)` of the members of an ensemble's
/// `ensemble.json` whose `end_reason` is `collapse`.
fn collapsed_realizations(dir: &Path) -> Result<Vec<(u64, u64)>, AnalysisError> {
    let path = dir.join("ensemble.json");
    let text = read_merged(
        &path,
        "an ensemble directory is read after its merge, which writes it",
    )?;
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| AnalysisError::Content {
        path: path.display().to_string(),
        what: e.to_string(),
    })?;
    Ok(v["members"]
        .as_array()
        .map(|ms| {
            ms.iter()
                .filter(|m| m["end_reason"] == "collapse")
                .filter_map(|m| Some((m["index"].as_u64()?, m["ticks"].as_u64()?)))
                .collect()
        })
        .unwrap_or_default())
}

/// An inclusive tick range and/or load range; open ends are unbounded.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Window {
    /// First tick kept.
    pub tick_min: Option<u64>,
    /// Last tick kept.
    pub tick_max: Option<u64>,
    /// Smallest drive level kept.
    pub load_min: Option<f64>,
    /// Largest drive level kept.
    pub load_max: Option<f64>,
}

/// Split `A..B`, `A..` or `..B` into its two optional ends.
fn parse_range<T: std::str::FromStr + PartialOrd + Copy>(
    text: &str,
    flag: &'static str,
) -> Result<(Option<T>, Option<T>), AnalysisError> {
    let range = |what| AnalysisError::Range {
        flag,
        text: text.to_string(),
        what,
    };
    let bad = || range("expected A..B, A.. or ..B (inclusive)");
    let (a, b) = text.split_once("..").ok_or_else(bad)?;
    let end = |s: &str| -> Result<Option<T>, AnalysisError> {
        let s = s.trim();
        if s.is_empty() {
            Ok(None)
        } else {
            s.parse::<T>().map(Some).map_err(|_| bad())
        }
    };
    let (lo, hi) = (end(a)?, end(b)?);
    if let (Some(l), Some(h)) = (lo, hi)
        && l > h
    {
        return Err(range("the lower end exceeds the upper end"));
    }
    Ok((lo, hi))
}

impl Window {
    /// A window from `--ticks A..B` and `--loads A..B` (either may be absent).
    pub fn parse(ticks: Option<&str>, loads: Option<&str>) -> Result<Self, AnalysisError> {
        let mut w = Window::default();
        if let Some(t) = ticks {
            (w.tick_min, w.tick_max) = parse_range::<u64>(t, "--ticks")?;
        }
        if let Some(l) = loads {
            let (lo, hi) = parse_range::<f64>(l, "--loads")?;
            if lo.is_some_and(|v| !v.is_finite()) || hi.is_some_and(|v| !v.is_finite()) {
                return Err(AnalysisError::Range {
                    flag: "--loads",
                    text: l.to_string(),
                    what: "the ends must be finite numbers",
                });
            }
            (w.load_min, w.load_max) = (lo, hi);
        }
        Ok(w)
    }

    /// True when the window has no bound.
    pub fn is_everything(&self) -> bool {
        *self == Window::default()
    }

    /// True when `a` lies in the window.
    pub fn contains(&self, a: &Avalanche) -> bool {
        self.tick_min.is_none_or(|m| a.tick >= m)
            && self.tick_max.is_none_or(|m| a.tick <= m)
            && self.load_min.is_none_or(|m| a.load >= m)
            && self.load_max.is_none_or(|m| a.load <= m)
    }
}

/// How `rupture stats` analyses.
#[derive(Debug, Clone, Copy)]
pub struct StatsOptions {
    /// Logarithmic bins per decade for the P(x) estimate.
    pub bins_per_decade: usize,
    /// Which avalanches to keep.
    pub window: Window,
    /// Bootstrap replicates for the goodness-of-fit p-value (0: skip).
    pub bootstrap: usize,
    /// Seed of the bootstrap streams.
    pub seed: u64,
    /// Print a progress line of the bootstrap at most every 10 s.
    pub progress: bool,
}

impl Default for StatsOptions {
    fn default() -> Self {
        StatsOptions {
            bins_per_decade: 5,
            window: Window::default(),
            bootstrap: 1000,
            seed: 1,
            progress: false,
        }
    }
}

/// An exact theory's P(s), averaged over the integers of each bin.
#[derive(Debug, Clone, Serialize)]
pub struct Reference {
    /// Name of the theory.
    pub name: String,
    /// (bin center, P(s) averaged over the bin).
    pub points: Vec<(f64, f64)>,
}

/// The statistics of one quantity (sizes, durations or waiting times).
#[derive(Debug, Clone, Serialize)]
pub struct QuantityReport {
    /// `size`, `duration` or `waiting_time`.
    pub quantity: String,
    /// Count, mean, extremes.
    pub summary: SizeSummary,
    /// Log-binned P(x).
    pub bins: Vec<LogBin>,
    /// Discrete power-law fit (None when the tail is too short).
    pub fit: Option<PowerLawFit>,
    /// Semi-parametric bootstrap goodness of fit (CSN §4.1).
    pub goodness_of_fit: Option<BootstrapResult>,
    /// Vuong likelihood-ratio tests against lognormal and exponential (CSN §5.1).
    pub alternatives: Vec<AlternativeComparison>,
    /// Complementary CDF P(X ≥ x) at each distinct value.
    #[serde(skip)]
    pub ccdf: Vec<(u64, f64)>,
}

/// Everything `rupture stats` reports (`stats.json`).
#[derive(Debug, Clone, Serialize)]
pub struct StatsReport {
    /// Scenario name.
    pub scenario: String,
    /// Model name.
    pub model: String,
    /// Realizations analysed (1 for a single run; an ensemble's failed ones excluded).
    pub realizations: u64,
    /// Realizations of an ensemble the kernel stopped with an error (not analysed).
    pub failed: Vec<u64>,
    /// The window applied.
    pub window: Window,
    /// Avalanches in the input.
    pub avalanches_total: usize,
    /// Avalanches inside the window.
    pub avalanches_in_window: usize,
    /// Avalanche sizes.
    pub sizes: QuantityReport,
    /// Avalanche durations (rupture iterations).
    pub durations: QuantityReport,
    /// Waiting times between avalanches (drive ticks).
    pub waiting_times: QuantityReport,
    /// Exact reference P(s), when the model has one.
    pub reference: Option<Reference>,
    /// The truncated and cut-off laws of the sizes at the power law's s_min.
    pub size_cutoff: Option<CutoffModels>,
    /// The window rule applied per realization, when `--window` was given.
    pub rule: Option<RuleWindows>,
    /// True when the log is damaged or unfinished (statistics of its readable part).
    pub partial_log: bool,
    /// The final total-collapse avalanches left out by `--exclude-final`
    /// (`None` without it; empty when no run ended in collapse).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub excluded_final: Option<Vec<Avalanche>>,
}

/// Sizes, durations and waiting times of the avalanches in `window`.
pub fn quantities(set: &AvalancheSet, window: &Window) -> [Vec<u64>; 3] {
    let kept: Vec<&Avalanche> = set
        .avalanches
        .iter()
        .filter(|a| window.contains(a))
        .collect();
    let sizes = kept.iter().map(|a| a.size).collect();
    let durations = kept.iter().map(|a| a.iterations).collect();
    let waiting = kept
        .windows(2)
        .filter(|w| w[0].realization == w[1].realization)
        .map(|w| w[1].tick.saturating_sub(w[0].tick))
        .collect();
    [sizes, durations, waiting]
}

/// Statistics of one quantity.
pub fn analyse_quantity(
    name: &str,
    values: &[u64],
    options: &StatsOptions,
) -> Result<QuantityReport, AnalysisError> {
    let fit = stats::fit_power_law(values);
    let goodness_of_fit = match (&fit, options.bootstrap) {
        (Some(f), n) if n > 0 => {
            let done = std::sync::atomic::AtomicUsize::new(0);
            let start = std::time::Instant::now();
            let last = std::sync::Mutex::new(start);
            let report = || {
                let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                if !options.progress {
                    return;
                }
                if let Ok(mut last) = last.lock()
                    && last.elapsed().as_secs() >= 10
                {
                    *last = std::time::Instant::now();
                    eprintln!(
                        "rupture: {name}: bootstrap replicate {k} of {n} after {:.0} s",
                        start.elapsed().as_secs_f64()
                    );
                }
            };
            stats::bootstrap_p_value_with(
                values,
                f,
                &BootstrapOptions::new(n, options.seed),
                &report,
            )
        }
        _ => None,
    };
    let alternatives = fit
        .as_ref()
        .map(|f| stats::compare_alternatives(values, f))
        .unwrap_or_default();
    Ok(QuantityReport {
        quantity: name.into(),
        summary: stats::summarize(values),
        bins: stats::log_binned_pdf(values, options.bins_per_decade),
        fit,
        goodness_of_fit,
        alternatives,
        ccdf: stats::ccdf(values),
    })
}

/// Compute the statistics of a set of avalanches.
pub fn statistics(
    set: &AvalancheSet,
    options: &StatsOptions,
) -> Result<StatsReport, AnalysisError> {
    if options.bins_per_decade == 0 {
        return Err(AnalysisError::Bins);
    }
    if set.avalanches.is_empty() {
        return Err(AnalysisError::Empty(format!(
            "{} holds no avalanche (no tick with a rupture)",
            set.scenario
        )));
    }
    let [sizes, durations, waiting] = quantities(set, &options.window);
    if sizes.is_empty() {
        return Err(AnalysisError::Empty(format!(
            "no avalanche of {} lies in the window {} (the input spans ticks {}..{} and loads {}..{})",
            set.scenario,
            describe_window(&options.window),
            set.avalanches.iter().map(|a| a.tick).min().unwrap_or(0),
            set.avalanches.iter().map(|a| a.tick).max().unwrap_or(0),
            set.avalanches
                .iter()
                .map(|a| a.load)
                .fold(f64::INFINITY, f64::min),
            set.avalanches
                .iter()
                .map(|a| a.load)
                .fold(f64::NEG_INFINITY, f64::max),
        )));
    }
    let sizes_report = analyse_quantity("size", &sizes, options)?;
    let scenario = set
        .scenario_toml
        .as_deref()
        .and_then(|t| Scenario::from_toml(t, "stats input").ok());
    let reference = scenario
        .as_ref()
        .filter(|_| options.window.is_everything())
        .and_then(|s| hemmer_hansen(s, &sizes_report.bins));
    Ok(StatsReport {
        scenario: set.scenario.clone(),
        model: set.model.clone(),
        realizations: set.realizations,
        failed: set.failed.clone(),
        window: options.window,
        avalanches_total: set.avalanches.len(),
        avalanches_in_window: sizes.len(),
        durations: analyse_quantity("duration", &durations, options)?,
        waiting_times: analyse_quantity("waiting_time", &waiting, options)?,
        size_cutoff: sizes_report
            .fit
            .as_ref()
            .and_then(|f| cutoff_models(&sizes, f, options)),
        sizes: sizes_report,
        reference,
        rule: None,
        partial_log: set.partial,
        excluded_final: None,
    })
}

/// The laws that model the cut-off of the size distribution, on the tail
/// s ≥ s_min of the pure power law's fit.
#[derive(Debug, Clone, Serialize)]
pub struct CutoffModels {
    /// The exponential cut-off fit, its likelihood-ratio test against the
    /// pure power law (nested, λ = 0 on the boundary: p = ½ erfc(√R)), and
    /// Vuong's test against the power law truncated at the largest size.
    pub comparison: CutoffComparison,
    /// Deluca & Corral's Monte Carlo goodness of fit of the truncated law on
    /// [s_min, largest size] (`--bootstrap` replicates; None when 0).
    pub truncated_goodness_of_fit: Option<TruncatedGof>,
}

/// The cut-off models of `sizes` at `fit.xmin`; None when a fit fails (too few sizes).
fn cutoff_models(sizes: &[u64], fit: &PowerLawFit, options: &StatsOptions) -> Option<CutoffModels> {
    let comparison = stats::compare_cutoff(sizes, fit.xmin).ok()?;
    let truncated_goodness_of_fit = (options.bootstrap > 0)
        .then(|| stats::truncated_p_value(&comparison.truncated, options.bootstrap, options.seed));
    Some(CutoffModels {
        comparison,
        truncated_goodness_of_fit,
    })
}

/// The window rule of [`crate::stats::window`], applied to every realization.
#[derive(Debug, Clone, Serialize)]
pub struct RuleWindows {
    /// Which window of the rule.
    pub kind: WindowKind,
    /// Each realization's landmarks and windows.
    pub runs: Vec<RealizationWindows>,
    /// Realizations without that window (no rupture, no peak or an empty
    /// plateau): they contribute nothing.
    pub without: Vec<u64>,
}

/// The rule's landmarks and windows of one realization.
#[derive(Debug, Clone, Serialize)]
pub struct RealizationWindows {
    /// Realization index (0 for a single run).
    pub realization: u64,
    /// First rupture, peak, breakdown and the two windows.
    pub windows: RunWindows,
}

impl RuleWindows {
    /// One line: the rule, and the window's ticks (one run) or the range of its lengths (an ensemble).
    pub fn text(&self) -> String {
        let kind = match self.kind {
            WindowKind::PrePeak => "pre-peak (first rupture ..= centre-pressure peak)",
            WindowKind::Plateau => "plateau (after the peak, before breakdown)",
        };
        let ranges: Vec<_> = self
            .runs
            .iter()
            .filter_map(|r| r.windows.range(self.kind))
            .collect();
        let what = match ranges.as_slice() {
            [r] if self.runs.len() == 1 => format!("ticks {}..{}", r.first, r.last),
            _ => {
                let lens: Vec<u64> = ranges.iter().map(|r| r.last - r.first + 1).collect();
                format!(
                    "{} realization(s) with the window, {} to {} ticks long",
                    ranges.len(),
                    lens.iter().min().unwrap_or(&0),
                    lens.iter().max().unwrap_or(&0)
                )
            }
        };
        let without = if self.without.is_empty() {
            String::new()
        } else {
            format!("; without it: {:?}", self.without)
        };
        format!("window rule {kind}: {what}{without}")
    }
}

/// Keep, of each realization of `set`, the avalanches inside its window of
/// the rule, read from `path` (a run directory or its log: the run's
/// `probes.csv` and `avalanches.csv`; an ensemble directory: every
/// realization's). Realizations without the window are left out.
pub fn apply_window_rule(
    set: &AvalancheSet,
    path: &Path,
    kind: WindowKind,
) -> Result<(AvalancheSet, RuleWindows), AnalysisError> {
    let ensemble = path.is_dir() && path.join("ensemble-spec.json").exists();
    let run_dir = |r: u64| {
        if ensemble {
            path.join(realization_dir_name(r))
        } else if path.is_dir() {
            path.to_path_buf()
        } else {
            path.parent()
                .map_or_else(|| Path::new(".").to_path_buf(), Path::to_path_buf)
        }
    };
    let realizations: std::collections::BTreeSet<u64> =
        set.avalanches.iter().map(|a| a.realization).collect();
    let (mut runs, mut without) = (Vec::new(), Vec::new());
    let mut ranges = std::collections::BTreeMap::new();
    for &r in &realizations {
        match run_dir_windows(&run_dir(r)) {
            Ok(w) => {
                match w.range(kind) {
                    Some(range) => {
                        ranges.insert(r, range);
                    }
                    None => without.push(r),
                }
                runs.push(RealizationWindows {
                    realization: r,
                    windows: w,
                });
            }
            Err(WindowError::NoRupture) => without.push(r),
            Err(e) => return Err(e.into()),
        }
    }
    let mut kept = set.clone();
    kept.avalanches.retain(|a| {
        ranges
            .get(&a.realization)
            .is_some_and(|w| w.contains(a.tick))
    });
    Ok((
        kept,
        RuleWindows {
            kind,
            runs,
            without,
        },
    ))
}

/// `ticks A..B, loads C..D`, or `everything`.
pub fn describe_window(w: &Window) -> String {
    let end = |v: Option<String>| v.unwrap_or_default();
    let mut parts = Vec::new();
    if w.tick_min.is_some() || w.tick_max.is_some() {
        parts.push(format!(
            "ticks {}..{}",
            end(w.tick_min.map(|v| v.to_string())),
            end(w.tick_max.map(|v| v.to_string()))
        ));
    }
    if w.load_min.is_some() || w.load_max.is_some() {
        parts.push(format!(
            "loads {}..{}",
            end(w.load_min.map(|v| v.to_string())),
            end(w.load_max.map(|v| v.to_string()))
        ));
    }
    if parts.is_empty() {
        "everything".into()
    } else {
        parts.join(", ")
    }
}

/// The Hemmer–Hansen P(s) = D(s)/Σ D for a global fiber bundle.
fn hemmer_hansen(s: &Scenario, bins: &[LogBin]) -> Option<Reference> {
    let fb = s.solver.fiber_bundle()?;
    if fb.load_sharing != LoadSharing::Global
        || !matches!(
            s.drive(),
            crate::kernel::DriveMode::QuasistaticExtremal { .. }
        )
    {
        return None;
    }
    let d: Vec<f64> = (1..=REFERENCE_MAX_SIZE)
        .map(|k| theory::burst_density(&fb.threshold, k))
        .collect();
    let total: f64 = d.iter().sum();
    let points = bins
        .iter()
        .filter(|b| b.hi <= REFERENCE_MAX_SIZE)
        .map(|b| {
            let sum: f64 = (b.lo..=b.hi).map(|k| d[(k - 1) as usize]).sum();
            (b.center, sum / total / (b.hi - b.lo + 1) as f64)
        })
        .collect();
    Some(Reference {
        name: "Hemmer–Hansen (exact, N → ∞)".into(),
        points,
    })
}

/// Write `stats.json`, `size_distribution.png` and `size_ccdf.png` (plus
/// the P(x) figures of durations and waiting times) into `dir`.
pub fn write_outputs(report: &StatsReport, dir: &Path) -> Result<Vec<String>, AnalysisError> {
    let failed = |file: &str| {
        let path = dir.join(file).display().to_string();
        move |e: &dyn std::fmt::Display| AnalysisError::Output {
            path,
            what: e.to_string(),
        }
    };
    let json = serde_json::to_string_pretty(report).map_err(|e| failed("stats.json")(&e))? + "\n";
    crate::output::fs::write_atomic(&dir.join("stats.json"), json.as_bytes())
        .map_err(|e| failed("stats.json")(&e))?;
    let mut written = vec!["stats.json".to_string()];
    let reference = report
        .reference
        .as_ref()
        .map(|r| (r.name.as_str(), r.points.as_slice()));
    let title = format!("{} ({})", report.scenario, report.model);
    if let Some(why) = degenerate(report.sizes.bins.len(), "log bin") {
        skip_figure(dir, "size_distribution.png", &why);
    } else {
        crate::output::plot::plot_size_distribution(
            &dir.join("size_distribution.png"),
            &report.sizes.bins,
            report.sizes.fit.as_ref(),
            reference,
            &title,
        )
        .map_err(|e| failed("size_distribution.png")(&e))?;
        written.push("size_distribution.png".into());
    }
    for (q, file, x_desc) in [
        (&report.sizes, "size_ccdf.png", "avalanche size s"),
        (
            &report.durations,
            "duration_ccdf.png",
            "duration j (iterations)",
        ),
        (
            &report.waiting_times,
            "waiting_ccdf.png",
            "waiting time τ (ticks)",
        ),
    ] {
        if let Some(why) = degenerate(q.ccdf.len(), "distinct value") {
            skip_figure(dir, file, &why);
            continue;
        }
        crate::output::plot::plot_ccdf(&dir.join(file), &q.ccdf, q.fit.as_ref(), &title, x_desc)
            .map_err(|e| failed(file)(&e))?;
        written.push(file.into());
    }
    Ok(written)
}

/// Why a figure of `points` points (bins, distinct values) would say
/// nothing: fewer than two of them. `None` when it is worth drawing.
fn degenerate(points: usize, what: &str) -> Option<String> {
    match points {
        0 => Some(format!("no {what}s")),
        1 => Some(format!("a single {what}")),
        _ => None,
    }
}

/// Leave the degenerate figure `file` out, with a log line saying why, and
/// remove the one an earlier `stats` wrote there (it described other data).
fn skip_figure(dir: &Path, file: &str, why: &str) {
    tracing::warn!("{file} not drawn: {why}, nothing to plot");
    let path = dir.join(file);
    if path.is_file()
        && let Err(e) = std::fs::remove_file(&path)
    {
        tracing::warn!("{}: stale figure not removed: {e}", path.display());
    }
}

/// One line per fitted quantity.
fn quantity_text(q: &QuantityReport) -> String {
    let mut t = format!(
        "{}: {} values, mean {:.4}, max {}",
        q.quantity, q.summary.count, q.summary.mean, q.summary.max
    );
    match &q.fit {
        Some(f) => {
            t += &format!(
                "; power law alpha = {:.4} ± {:.4}, x_min = {}, tail {} of {}, KS D = {:.4}",
                f.alpha, f.alpha_stderr, f.xmin, f.n_tail, f.n_total, f.ks_distance
            );
            if let Some(b) = &q.goodness_of_fit {
                t += &format!(
                    ", bootstrap p = {:.3} ± {:.3} ({} replicates)",
                    b.p_value, b.p_value_stderr, b.replicates
                );
            }
            for a in &q.alternatives {
                t += &format!(
                    "; vs {}: R = {:.2}, p = {:.3} ({})",
                    a.name,
                    a.ratio,
                    a.p_value,
                    a.verdict.as_str()
                );
            }
        }
        None => t += "; too few distinct values to fit a power law",
    }
    t
}

/// The line of the cut-off models.
fn cutoff_text(c: &CutoffModels) -> String {
    let (cut, tr) = (&c.comparison.cutoff, &c.comparison.truncated);
    let mut t = format!(
        "size, s ≥ {}: truncated power law on [{}, {}] alpha = {:.4} ± {:.4}",
        cut.smin, tr.smin, tr.smax, tr.alpha, tr.alpha_stderr
    );
    if let Some(g) = &c.truncated_goodness_of_fit {
        t += &format!(
            ", Monte Carlo p = {:.3} ({} replicates)",
            g.p_value, g.replicates
        );
    }
    t += &format!(
        "; exponential cut-off alpha = {:.4}, lambda = {:.3e}; vs pure power law: R = {:.2}, p = {:.3}; vs truncated: R = {:.2}, p = {:.3} ({})",
        cut.alpha,
        cut.lambda,
        c.comparison.vs_power_law.ratio,
        c.comparison.vs_power_law.p_value,
        c.comparison.vs_truncated.ratio,
        c.comparison.vs_truncated.p_value,
        match c.comparison.vs_truncated_verdict {
            stats::Verdict::PowerLaw => "cut-off favoured",
            stats::Verdict::Alternative => "truncated favoured",
            stats::Verdict::Inconclusive => "inconclusive",
        }
    );
    t
}

impl StatsReport {
    /// Human-readable report.
    pub fn text(&self) -> String {
        let mut t = format!(
            "{}: {} realization(s), {} avalanches, {} in the window ({}){}{}\n",
            self.scenario,
            self.realizations,
            self.avalanches_total,
            self.avalanches_in_window,
            match &self.rule {
                Some(r) => format!(
                    "the {} rule",
                    serde_json::to_value(r.kind)
                        .ok()
                        .and_then(|v| v.as_str().map(String::from))
                        .unwrap_or_default()
                ),
                None => describe_window(&self.window),
            },
            if self.partial_log {
                " (readable part of an incomplete log)"
            } else {
                ""
            },
            if self.failed.is_empty() {
                String::new()
            } else {
                format!(
                    "; {} failed realization(s) left out: {:?}",
                    self.failed.len(),
                    self.failed
                )
            }
        );
        if let Some(r) = &self.rule {
            t += &r.text();
            t.push('\n');
        }
        if let Some(ex) = &self.excluded_final {
            let sizes: Vec<u64> = ex.iter().map(|a| a.size).collect();
            t += &match sizes.as_slice() {
                [] => "--exclude-final: no run ended in total collapse; nothing left out\n".into(),
                _ => format!(
                    "--exclude-final: left out {} final collapse avalanche(s), sizes {sizes:?}\n",
                    sizes.len()
                ),
            };
        }
        for q in [&self.sizes, &self.durations, &self.waiting_times] {
            t += &quantity_text(q);
            t.push('\n');
        }
        if let Some(c) = &self.size_cutoff {
            t += &cutoff_text(c);
            t.push('\n');
        }
        t += &format!(
            "{:>10} {:>10} {:>10} {:>14}",
            "s_lo", "s_hi", "count", "P(s)"
        );
        if let Some(r) = &self.reference {
            t += &format!(" {:>14}  ({})", "exact", r.name);
        }
        t += "\n";
        for b in &self.sizes.bins {
            t += &format!(
                "{:>10} {:>10} {:>10} {:>14.6e}",
                b.lo, b.hi, b.count, b.density
            );
            if let Some(r) = &self.reference
                && let Some((_, p)) = r.points.iter().find(|(c, _)| *c == b.center)
            {
                t += &format!(" {p:>14.6e}");
            }
            t += "\n";
        }
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn avalanche(realization: u64, tick: u64, load: f64, size: u64) -> Avalanche {
        Avalanche {
            realization,
            tick,
            time: tick as f64,
            load,
            size,
            iterations: 1,
        }
    }

    #[test]
    fn windows_parse_and_filter() {
        let w = Window::parse(Some("10..20"), Some("0.5..")).unwrap();
        assert_eq!((w.tick_min, w.tick_max), (Some(10), Some(20)));
        assert_eq!((w.load_min, w.load_max), (Some(0.5), None));
        assert!(w.contains(&avalanche(0, 10, 0.5, 1)));
        assert!(!w.contains(&avalanche(0, 21, 0.6, 1)));
        assert!(!w.contains(&avalanche(0, 15, 0.4, 1)));
        assert_eq!(describe_window(&w), "ticks 10..20, loads 0.5..");
        for bad in ["10", "a..3", "5..2"] {
            assert!(Window::parse(Some(bad), None).is_err(), "{bad}");
        }
        assert!(Window::parse(None, Some("..inf")).is_err());
        assert!(Window::parse(None, None).unwrap().is_everything());
    }

    #[test]
    fn waiting_times_stay_inside_each_realization() {
        let set = AvalancheSet {
            scenario: "t".into(),
            model: "m".into(),
            scenario_toml: None,
            realizations: 2,
            failed: Vec::new(),
            avalanches: vec![
                avalanche(0, 2, 0.1, 3),
                avalanche(0, 5, 0.2, 1),
                avalanche(0, 9, 0.3, 2),
                avalanche(1, 1, 0.1, 4),
                avalanche(1, 4, 0.2, 1),
            ],
            partial: false,
            collapses: vec![(0, 9)],
        };
        let [s, d, w] = quantities(&set, &Window::default());
        assert_eq!(s, vec![3, 1, 2, 4, 1]);
        assert_eq!(d, vec![1; 5]);
        assert_eq!(w, vec![3, 4, 3]);
        let window = Window::parse(Some("3..9"), None).unwrap();
        let [s, _, w] = quantities(&set, &window);
        assert_eq!(s, vec![1, 2, 1]);
        assert_eq!(w, vec![4]);
        // --exclude-final drops realization 0's last-tick avalanche (its run
        // ended in collapse at tick 9) and nothing of realization 1.
        let (kept, dropped) = set.exclude_final();
        assert_eq!(dropped, vec![avalanche(0, 9, 0.3, 2)]);
        let [s, _, w] = quantities(&kept, &Window::default());
        assert_eq!(s, vec![3, 1, 4, 1]);
        assert_eq!(w, vec![3, 3]);
        assert!(kept.collapses.is_empty());
    }
}
