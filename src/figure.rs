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

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::analysis::{self, AvalancheSet, StatsOptions, Window};
use crate::ensemble::{EnsembleError, EnsembleOptions, run_ensemble};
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
                    "{}: {} realizations, {} avalanches; alpha = {:.3} ± {:.3}, s_min = {}, bootstrap p = {:.3} ({})",
                    p.scenario,
                    p.realizations,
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
        return Err(EnsembleError::Input(format!(
            "give one window for all three rates or one per rate (got {})",
            opts.windows.len()
        )));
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
        let scenario =
            Scenario::load(name, &opts.sets).map_err(|e| EnsembleError::Input(e.to_string()))?;
        let dir = opts.out.join(name);
        let ens = EnsembleOptions {
            out: dir.clone(),
            realizations: opts.realizations,
            jobs: opts.jobs,
            shard: None,
            progress: opts.progress,
        };
        run_ensemble(&scenario, &ens)?;
        let mut set = AvalancheSet::from_ensemble(&dir).map_err(EnsembleError::Input)?;
        if let Some(kind) = opts.rule {
            set = analysis::apply_window_rule(&set, &dir, kind)
                .map_err(EnsembleError::Input)?
                .0;
        }
        let [sizes, _, _] = analysis::quantities(&set, &window);
        if sizes.is_empty() {
            return Err(EnsembleError::Input(format!(
                "{name}: no avalanche in the window {}",
                analysis::describe_window(&window)
            )));
        }
        let q = analysis::analyse_quantity("size", &sizes, &stats_opts)
            .map_err(EnsembleError::Input)?;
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

/// The panel notes: fit, p-value, verdicts, realizations.
fn notes(p: &RatePanel) -> Vec<String> {
    let mut n = vec![format!(
        "{} realizations, {} avalanches",
        p.realizations, p.sizes.count
    )];
    if !p.failed.is_empty() {
        n.push(format!("{} failed realizations left out", p.failed.len()));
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
