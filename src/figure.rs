//! `rupture figure`: the paper's figures that need ensembles.
//!
//! `injection-rate` (paper Fig. 1): the avalanche-size distributions of the
//! quasi-static 16 × 16 lattice under injection fluxes raised by 10⁻⁵,
//! 10⁻⁴ and 10⁻³ mm³/s per tick. The paper's claim is that P(s) is a power
//! law at the two slow rates and not at the fast one. Each rate is an
//! ensemble (run, or resumed, in `OUT/<scenario>/`); its pooled sizes are
//! fitted by [`crate::analysis`] (discrete MLE, x_min by KS, bootstrap
//! p-value, Vuong tests). Following Clauset, Shalizi & Newman (2009, §4.1)
//! the power law is called *plausible* when the bootstrap p ≥ 0.1; the
//! transition is reproduced when it is plausible at both slow rates and
//! ruled out at the fast one.
//!
//! `finite-size` ([`finite_size`]): finite-size scaling of the slow and the
//! fast rate (Alava, Nukala & Zapperi 2006, §5): ensembles at several
//! lattice sizes L with the drive per unit area per tick held fixed, the
//! sizes of each realization's window of the rule ([`crate::stats::window`]),
//! τ and D from moment scaling with bootstrap intervals over realizations,
//! and the data collapse P(s) = s^{−τ} G(s/L^D).

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::analysis::{self, AvalancheSet, StatsOptions, Window};
use crate::ensemble::{EnsembleError, EnsembleOptions, FigureInputError, run_ensemble};
use crate::output::fs::write_atomic;
use crate::scenario::Scenario;
use crate::stats::window::WindowKind;
use crate::stats::{AlternativeComparison, BootstrapResult, PowerLawFit, SizeSummary};

/// The three scenarios of Fig. 1 with their flux increments (mm³/s per tick).
pub const INJECTION_RATES: [(&str, f64); 3] = [
    ("lattice_injection_qs_1e-5", 1e-5),
    ("lattice_injection_qs_1e-4", 1e-4),
    ("lattice_injection_qs_1e-3", 1e-3),
];

/// CSN's threshold: a power law with bootstrap p below it is ruled out.
pub const PLAUSIBLE_P: f64 = 0.1;

/// Settings of `rupture figure injection-rate`.
#[derive(Debug, Clone)]
pub struct InjectionRateOptions {
    /// Output directory (ensembles in subfolders, the figure and JSON at the top).
    pub out: PathBuf,
    /// Realizations per rate.
    pub realizations: u64,
    /// Worker threads.
    pub jobs: usize,
    /// Bootstrap replicates per fit.
    pub bootstrap: usize,
    /// Seed of the bootstrap.
    pub seed: u64,
    /// Window per rate, slow to fast (one window for all when given once).
    pub windows: Vec<Window>,
    /// The window rule of [`crate::stats::window`] instead (each realization its own window).
    pub rule: Option<WindowKind>,
    /// `key.path=value` overrides applied to all three scenarios (e.g. a shorter drive).
    pub sets: Vec<String>,
    /// Show progress bars.
    pub progress: bool,
}

/// One panel of the figure: one injection rate.
#[derive(Debug, Clone, Serialize)]
pub struct RatePanel {
    /// Scenario name.
    pub scenario: String,
    /// Flux increment per tick (mm³/s).
    pub increment: f64,
    /// The window applied to this rate.
    pub window: Window,
    /// The window rule applied per realization instead, if any.
    pub rule: Option<WindowKind>,
    /// Realizations pooled.
    pub realizations: u64,
    /// Realizations the kernel stopped with an error (not pooled; see their `summary.json`).
    pub failed: Vec<u64>,
    /// Avalanche sizes pooled.
    pub sizes: SizeSummary,
    /// Power-law fit.
    pub fit: Option<PowerLawFit>,
    /// Bootstrap goodness of fit.
    pub goodness_of_fit: Option<BootstrapResult>,
    /// Vuong tests against lognormal and exponential.
    pub alternatives: Vec<AlternativeComparison>,
    /// Bootstrap p ≥ PLAUSIBLE_P.
    pub power_law_plausible: bool,
}

/// `injection_rate.json`.
#[derive(Debug, Clone, Serialize)]
pub struct InjectionRateFigure {
    /// The three panels, slow to fast.
    pub panels: Vec<RatePanel>,
    /// Plausible at 1e-5 and 1e-4, ruled out at 1e-3.
    pub transition_reproduced: bool,
    /// The rule used for "plausible".
    pub criterion: String,
}

impl std::fmt::Display for InjectionRateFigure {
    /// What `rupture figure injection-rate` prints: one line per rate (its
    /// fit and bootstrap verdict), then whether the transition is reproduced.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for p in &self.panels {
            match (&p.fit, &p.goodness_of_fit) {
                (Some(fit), Some(b)) => writeln!(
                    f,
                    "{}: {}, {} avalanches; alpha = {:.3} ± {:.3}, s_min = {}, bootstrap p = {:.3} ({})",
                    p.scenario,
                    realizations(p.realizations),
                    p.sizes.count,
                    fit.alpha,
                    fit.alpha_stderr,
                    fit.xmin,
                    b.p_value,
                    if p.power_law_plausible {
                        "plausible"
                    } else {
                        "ruled out"
                    }
                )?,
                _ => writeln!(
                    f,
                    "{}: {} avalanches; no power-law fit",
                    p.scenario, p.sizes.count
                )?,
            }
        }
        write!(
            f,
            "transition reproduced: {} ({})",
            self.transition_reproduced, self.criterion
        )
    }
}

/// Run (or reuse) the three ensembles and write `injection_rate.png` and `injection_rate.json`.
pub fn injection_rate(opts: &InjectionRateOptions) -> Result<InjectionRateFigure, EnsembleError> {
    if !(opts.windows.len() == 1 || opts.windows.len() == INJECTION_RATES.len()) {
        return Err(FigureInputError::WindowCount(opts.windows.len()).into());
    }
    let stats_opts = StatsOptions {
        bootstrap: opts.bootstrap,
        seed: opts.seed,
        progress: opts.progress,
        ..StatsOptions::default()
    };
    let mut panels = Vec::new();
    let mut bins = Vec::new();
    for (k, (name, increment)) in INJECTION_RATES.into_iter().enumerate() {
        let window = opts.windows[k.min(opts.windows.len() - 1)];
        let scenario = Scenario::load(name, &opts.sets)?;
        let dir = opts.out.join(name);
        let mut set =
            ensemble_avalanches(&scenario, &dir, opts.realizations, opts.jobs, opts.progress)?;
        if let Some(kind) = opts.rule {
            set = analysis::apply_window_rule(&set, &dir, kind)?.0;
        }
        let [sizes, _, _] = analysis::quantities(&set, &window);
        if sizes.is_empty() {
            return Err(FigureInputError::EmptyWindow {
                scenario: name.to_string(),
                window: analysis::describe_window(&window),
            }
            .into());
        }
        let q = analysis::analyse_quantity("size", &sizes, &stats_opts)?;
        let plausible = q
            .goodness_of_fit
            .as_ref()
            .is_some_and(|b| b.p_value >= PLAUSIBLE_P);
        bins.push(q.bins.clone());
        panels.push(RatePanel {
            scenario: name.into(),
            increment,
            window,
            rule: opts.rule,
            realizations: set.realizations,
            failed: set.failed.clone(),
            sizes: q.summary,
            fit: q.fit,
            goodness_of_fit: q.goodness_of_fit,
            alternatives: q.alternatives,
            power_law_plausible: plausible,
        });
    }
    let transition_reproduced = panels[0].power_law_plausible
        && panels[1].power_law_plausible
        && !panels[2].power_law_plausible;
    let figure = InjectionRateFigure {
        panels,
        transition_reproduced,
        criterion: format!(
            "power law plausible when the semi-parametric bootstrap p ≥ {PLAUSIBLE_P} (Clauset, Shalizi & Newman 2009, §4.1)"
        ),
    };
    write_figure(&opts.out, &figure, &bins)?;
    Ok(figure)
}

/// "1 realization", "8 realizations".
fn realizations(n: u64) -> String {
    if n == 1 {
        "1 realization".into()
    } else {
        format!("{n} realizations")
    }
}

/// The panel notes: fit, p-value, verdicts, realizations.
fn notes(p: &RatePanel) -> Vec<String> {
    let mut n = vec![format!(
        "{}, {} avalanches",
        realizations(p.realizations),
        p.sizes.count
    )];
    if !p.failed.is_empty() {
        n.push(format!(
            "{} left out (failed)",
            realizations(p.failed.len() as u64)
        ));
    }
    if let Some(kind) = p.rule {
        n.push(format!(
            "window rule: {}",
            match kind {
                WindowKind::PrePeak => "pre-peak",
                WindowKind::Plateau => "plateau",
            }
        ));
    }
    if !p.window.is_everything() {
        n.push(format!("window: {}", analysis::describe_window(&p.window)));
    }
    if let Some(b) = &p.goodness_of_fit {
        n.push(format!(
            "bootstrap p = {:.2} ({} replicates): {}",
            b.p_value,
            b.replicates,
            if p.power_law_plausible {
                "plausible"
            } else {
                "ruled out"
            }
        ));
    }
    for a in &p.alternatives {
        n.push(format!(
            "vs {}: {}",
            a.name,
            a.verdict.as_str().replace('_', " ")
        ));
    }
    n
}

fn write_figure(
    out: &Path,
    figure: &InjectionRateFigure,
    bins: &[Vec<crate::stats::LogBin>],
) -> Result<(), EnsembleError> {
    let io = |path: &Path, message: String| EnsembleError::Io {
        path: path.display().to_string(),
        message,
    };
    let panels: Vec<crate::output::plot::SizePanel> = figure
        .panels
        .iter()
        .zip(bins)
        .map(|(p, b)| crate::output::plot::SizePanel {
            title: format!("injection +{:e} mm³/s per tick", p.increment),
            x_desc: "avalanche size s".into(),
            bins: b,
            fit: p.fit.as_ref(),
            reference: None,
            notes: notes(p),
        })
        .collect();
    let png = out.join("injection_rate.png");
    crate::output::plot::plot_size_panels(
        &png,
        &panels,
        "Avalanche sizes of the 16 × 16 quasi-static lattice vs injection rate (paper Fig. 1)",
    )
    .map_err(|e| io(&png, e.to_string()))?;
    let json_path = out.join("injection_rate.json");
    let json = serde_json::to_string_pretty(figure).unwrap_or_default() + "\n";
    write_atomic(&json_path, json.as_bytes()).map_err(|e| io(&json_path, e.to_string()))
}

/// The slow and the fast rate of Fig. 1, the two rates of `figure finite-size`.
pub const FINITE_SIZE_RATES: [(&str, f64); 2] = [
    ("lattice_injection_qs_1e-5", 1e-5),
    ("lattice_injection_qs_1e-3", 1e-3),
];

/// The lattice size of the Fig. 1 scenarios, the reference of the drive scaling.
pub const REFERENCE_SIZE: usize = 16;

/// The flux increment per tick of an L × L lattice whose drive per unit area
/// per tick equals that of the L = [`REFERENCE_SIZE`] scenario's `increment`:
/// increment · (L/16)².
pub fn scaled_increment(increment: f64, size: usize) -> f64 {
    let ratio = size as f64 / REFERENCE_SIZE as f64;
    increment * ratio * ratio
}

/// Settings of `rupture figure finite-size`.
#[derive(Debug, Clone)]
pub struct FiniteSizeOptions {
    /// Output directory (ensembles in `OUT/<scenario>/L<size>/`, the figure and tables at the top).
    pub out: PathBuf,
    /// Linear lattice sizes L (cells per side), at least two.
    pub sizes: Vec<usize>,
    /// Realizations per rate and size.
    pub realizations: u64,
    /// Worker threads.
    pub jobs: usize,
    /// Bootstrap replicates over realizations for the intervals of τ and D.
    pub bootstrap: usize,
    /// Seed of the bootstrap.
    pub seed: u64,
    /// The window of the rule each realization's sizes are taken from.
    pub rule: WindowKind,
    /// `key.path=value` overrides applied to every scenario before the size and the scaled increment.
    pub sets: Vec<String>,
    /// Show progress bars.
    pub progress: bool,
}

/// One rate at one size.
#[derive(Debug, Clone, Serialize)]
pub struct SizeRow {
    /// Linear size L.
    pub size: usize,
    /// Flux increment per tick used (mm³/s), scaled with L².
    pub increment: f64,
    /// Realizations analysed.
    pub realizations: u64,
    /// Realizations the kernel stopped with an error (left out).
    pub failed: Vec<u64>,
    /// Realizations without the window (no rupture, peak or plateau).
    pub without_window: usize,
    /// Avalanches in the windows, pooled.
    pub sizes: SizeSummary,
}

/// The finite-size analysis of one rate.
#[derive(Debug, Clone, Serialize)]
pub struct RateScaling {
    /// The L = 16 scenario.
    pub scenario: String,
    /// Its flux increment per tick (mm³/s).
    pub increment: f64,
    /// One row per size.
    pub rows: Vec<SizeRow>,
    /// τ and D from moment scaling with bootstrap intervals over realizations.
    pub moments: Option<crate::stats::MomentScaling>,
    /// The collapse s^τ P(s) against s/L^D at the fitted τ and D.
    pub collapse: Option<crate::stats::Collapse>,
    /// Why there is no moment analysis or collapse, if there is none.
    pub error: Option<String>,
}

/// `finite_size.json`.
#[derive(Debug, Clone, Serialize)]
pub struct FiniteSizeFigure {
    /// The window of the rule used.
    pub rule: WindowKind,
    /// The sizes L.
    pub sizes: Vec<usize>,
    /// How the drive is scaled with L.
    pub drive_scaling: String,
    /// The slow and the fast rate.
    pub rates: Vec<RateScaling>,
}

impl FiniteSizeFigure {
    /// The markdown table of `finite_size.md`: per rate and size the
    /// realizations and avalanches, then τ and D with their intervals.
    pub fn table(&self) -> String {
        let mut t = String::from(
            "| rate (mm³/s per tick at L = 16) | L | increment | realizations | avalanches in window | mean s | max s |\n|---|---|---|---|---|---|---|\n",
        );
        for r in &self.rates {
            for row in &r.rows {
                t += &format!(
                    "| {:e} | {} | {:e} | {} | {} | {:.1} | {} |\n",
                    r.increment,
                    row.size,
                    row.increment,
                    row.realizations,
                    row.sizes.count,
                    row.sizes.mean,
                    row.sizes.max
                );
            }
        }
        t += "\n| rate | τ | 95 % CI | D | 95 % CI | collapse spread (decades) | cut-off spread |\n|---|---|---|---|---|---|---|\n";
        for r in &self.rates {
            match (&r.moments, &r.collapse) {
                (Some(m), c) => {
                    t += &format!(
                        "| {:e} | {:.3} | [{:.3}, {:.3}] | {:.3} | [{:.3}, {:.3}] | {} | {} |\n",
                        r.increment,
                        m.tau,
                        m.tau_ci.lo,
                        m.tau_ci.hi,
                        m.d,
                        m.d_ci.lo,
                        m.d_ci.hi,
                        c.as_ref().map_or_else(
                            || format!("– ({})", r.error.as_deref().unwrap_or("")),
                            |c| format!("{:.3}", c.spread)
                        ),
                        c.as_ref()
                            .map_or("–".into(), |c| format!("{:.3}", c.cutoff_spread)),
                    );
                }
                (None, _) => {
                    t += &format!(
                        "| {:e} | – | – | – | – | – | {} |\n",
                        r.increment,
                        r.error.as_deref().unwrap_or("")
                    );
                }
            }
        }
        t
    }
}

impl std::fmt::Display for FiniteSizeFigure {
    /// What `rupture figure finite-size` prints: the table.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.table().trim_end())
    }
}

/// The per-realization sizes inside the rule's window of the ensemble in `dir`, and how many realizations lack the window.
fn windowed_sizes(
    set: &AvalancheSet,
    dir: &Path,
    rule: WindowKind,
) -> Result<(Vec<Vec<u64>>, usize), EnsembleError> {
    let (kept, windows) = analysis::apply_window_rule(set, dir, rule)?;
    let total = set.realizations + set.failed.len() as u64;
    let mut by: std::collections::BTreeMap<u64, Vec<u64>> = (0..total)
        .filter(|r| !set.failed.contains(r))
        .map(|r| (r, Vec::new()))
        .collect();
    for a in &kept.avalanches {
        by.entry(a.realization).or_default().push(a.size);
    }
    Ok((by.into_values().collect(), windows.without.len()))
}

/// Run (or reuse) the ensembles of the slow and the fast rate at every size,
/// and write `finite_size.png` (the collapse), `finite_size.json` and
/// `finite_size.md` (the table) into `OUT`.
///
/// The drive per unit area per tick is held fixed: an L × L lattice gets the
/// increment · (L/16)² of the 16 × 16 scenario ([`scaled_increment`]), and
/// the same number of ticks. Each realization contributes the sizes of its
/// own window of the rule; τ and D come from the moments ⟨s^k⟩ ∝ L^{D(k+1−τ)}
/// ([`crate::stats::moment_scaling`], bootstrap over realizations).
pub fn finite_size(opts: &FiniteSizeOptions) -> Result<FiniteSizeFigure, EnsembleError> {
    if opts.sizes.len() < 2 {
        return Err(FigureInputError::TooFewSizes(opts.sizes.clone()).into());
    }
    let mut rates = Vec::new();
    for (name, increment) in FINITE_SIZE_RATES {
        let mut rows = Vec::new();
        let mut ensembles = Vec::new();
        for &size in &opts.sizes {
            let scenario = scaled_scenario(name, increment, size, &opts.sets)?;
            let dir = opts.out.join(name).join(format!("L{size}"));
            let set =
                ensemble_avalanches(&scenario, &dir, opts.realizations, opts.jobs, opts.progress)?;
            let (realizations, without_window) = windowed_sizes(&set, &dir, opts.rule)?;
            let pooled: Vec<u64> = realizations.iter().flatten().copied().collect();
            rows.push(SizeRow {
                size,
                increment: scaled_increment(increment, size),
                realizations: set.realizations,
                failed: set.failed.clone(),
                without_window,
                sizes: crate::stats::summarize(&pooled),
            });
            ensembles.push(crate::stats::SizeEnsemble {
                size: size as f64,
                realizations,
            });
        }
        let moment_opts = crate::stats::MomentOptions {
            bootstrap: opts.bootstrap,
            seed: opts.seed,
            ..Default::default()
        };
        let (moments, collapse, error) = match crate::stats::moment_scaling(
            &ensembles,
            &moment_opts,
        ) {
            Ok(m) if !(m.tau.is_finite() && m.d.is_finite() && m.d > 0.0) => (
                None,
                None,
                Some(format!(
                    "moment scaling gives no exponents (τ = {}, D = {}): the windows hold too few or only equal sizes",
                    m.tau, m.d
                )),
            ),
            Ok(m) => match crate::stats::data_collapse(&ensembles, m.tau, m.d, 5) {
                Ok(c) => (Some(m), Some(c), None),
                Err(e) => (Some(m), None, Some(e.to_string())),
            },
            Err(e) => (None, None, Some(e.to_string())),
        };
        rates.push(RateScaling {
            scenario: name.into(),
            increment,
            rows,
            moments,
            collapse,
            error,
        });
    }
    let figure = FiniteSizeFigure {
        rule: opts.rule,
        sizes: opts.sizes.clone(),
        drive_scaling: format!(
            "an L × L lattice gets the flux increment per tick of the {REFERENCE_SIZE} × {REFERENCE_SIZE} scenario times (L/{REFERENCE_SIZE})² (the same drive per unit area per tick) and the same ticks"
        ),
        rates,
    };
    write_finite_size(&opts.out, &figure)?;
    Ok(figure)
}

/// The built-in `name` at size L × L with the scaled increment, stopping at
/// breakdown (`lattice.stop_at_breakdown`: both windows of the rule end
/// there, so the ticks after it would be solved for nothing), after the
/// user's `sets` (which may turn the stop off).
pub fn scaled_scenario(
    name: &str,
    increment: f64,
    size: usize,
    sets: &[String],
) -> Result<Scenario, EnsembleError> {
    let mut all = vec!["lattice.stop_at_breakdown=true".to_string()];
    all.extend(sets.iter().cloned());
    all.extend([
        format!("lattice.nx={size}"),
        format!("lattice.ny={size}"),
        format!("drive.increment={:e}", scaled_increment(increment, size)),
    ]);
    Ok(Scenario::load(name, &all)?)
}

/// `finite_size.png`: log10(s^τ P(s)) against log10(s/L^D), one curve per
/// rate and size (slow solid, fast dashed; the colour is the size).
fn write_finite_size(out: &Path, figure: &FiniteSizeFigure) -> Result<(), EnsembleError> {
    let io = |path: &Path, message: String| EnsembleError::Io {
        path: path.display().to_string(),
        message,
    };
    let mut series = Vec::new();
    for (r, rate) in figure.rates.iter().enumerate() {
        let Some(c) = &rate.collapse else { continue };
        for (k, curve) in c.curves.iter().enumerate() {
            series.push(crate::output::plot::Series {
                name: format!(
                    "+{:e}/tick, L = {} (τ = {:.2}, D = {:.2})",
                    rate.increment, curve.size, c.tau, c.d
                ),
                points: curve
                    .points
                    .iter()
                    .filter(|(x, y)| *x > 0.0 && *y > 0.0)
                    .map(|(x, y)| (x.log10(), y.log10()))
                    .collect(),
                dashed: r == 1,
                color: k,
                marker: crate::output::plot::Marker::None,
            });
        }
    }
    let png = out.join("finite_size.png");
    if !series.is_empty() {
        crate::output::plot::plot_series(
            &png,
            &series,
            "Data collapse P(s) = s^-τ G(s/L^D), slow (solid) and fast (dashed) injection",
            "log10(s / L^D)",
            "log10(s^τ P(s))",
        )
        .map_err(|e| io(&png, e.to_string()))?;
    }
    let json_path = out.join("finite_size.json");
    let json = serde_json::to_string_pretty(figure).unwrap_or_default() + "\n";
    write_atomic(&json_path, json.as_bytes()).map_err(|e| io(&json_path, e.to_string()))?;
    let md = out.join("finite_size.md");
    write_atomic(&md, figure.table().as_bytes()).map_err(|e| io(&md, e.to_string()))
}

/// Run (or resume) the ensemble of `scenario` in `dir` and read its merged avalanches.
fn ensemble_avalanches(
    scenario: &Scenario,
    dir: &std::path::Path,
    realizations: u64,
    jobs: usize,
    progress: bool,
) -> Result<AvalancheSet, EnsembleError> {
    let ens = EnsembleOptions {
        out: dir.to_path_buf(),
        realizations,
        jobs,
        shard: None,
        progress,
    };
    run_ensemble(scenario, &ens)?;
    Ok(AvalancheSet::from_ensemble(dir)?)
}
