//! `rupture stats`: avalanche statistics of a run, a log or an ensemble
//! (power-law fits, bootstrap p-values, likelihood-ratio tests), printed and
//! written beside the input.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use rupture::analysis::{self, AvalancheSet, StatsOptions, Window};
use rupture::stats::window::WindowKind;

use super::{
    Context, Failure, Subcommand, Touched, bad_input, in_pool, load_log, log_path, whole_or_part,
};

/// The arguments of `rupture stats`.
#[derive(clap::Args)]
pub struct Args {
    /// A run directory, an events.rlog, or an ensemble directory.
    path: PathBuf,
    /// Logarithmic bins per decade for P(s).
    #[arg(long, default_value_t = 5)]
    bins_per_decade: usize,
    /// Keep only avalanches at ticks A..B (inclusive; A.. and ..B too).
    #[arg(long, value_name = "A..B")]
    ticks: Option<String>,
    /// Keep only avalanches at drive levels A..B (inclusive; A.. and ..B too).
    #[arg(long, value_name = "A..B")]
    loads: Option<String>,
    /// Keep only avalanches in each run's window of the rule (rupture::stats::window): pre-peak (first rupture to the centre-pressure peak) or plateau (after the peak, before breakdown).
    #[arg(long, value_name = "pre-peak|plateau", conflicts_with_all = ["ticks", "loads"])]
    window: Option<WindowKind>,
    /// Leave out each run's final avalanche when the run ended in total collapse (end reason `collapse`; the burst at its last tick that broke the last intact elements, as a fiber bundle's last avalanche does).
    #[arg(long)]
    exclude_final: bool,
    /// Bootstrap replicates for the goodness-of-fit p-value (0 skips it).
    #[arg(long, default_value_t = 1000)]
    bootstrap: usize,
    /// Seed of the bootstrap.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Worker threads for the bootstrap (default: the number of cores; the result does not depend on it).
    #[arg(long, value_name = "J")]
    jobs: Option<usize>,
    /// Do not show progress.
    #[arg(long)]
    quiet: bool,
}

impl Subcommand for Args {
    fn run(&self, ctx: &Context) -> Result<ExitCode, Failure> {
        let window =
            Window::parse(self.ticks.as_deref(), self.loads.as_deref()).map_err(bad_input)?;
        let opts = StatsOptions {
            bins_per_decade: self.bins_per_decade,
            window,
            bootstrap: self.bootstrap,
            seed: self.seed,
            progress: !self.quiet,
        };
        in_pool(self.jobs, || {
            stats(&self.path, &opts, self.window, self.exclude_final, ctx)
        })?
    }

    fn touched(&self) -> Touched {
        Touched {
            files: vec![log_path(&self.path)],
            dirs: vec![self.path.clone()],
            replaces: false,
        }
    }
}

/// The statistics of `path` (an ensemble directory, a run directory or a log), on the current rayon pool.
fn stats(
    path: &Path,
    opts: &StatsOptions,
    rule: Option<WindowKind>,
    exclude_final: bool,
    ctx: &Context,
) -> Result<ExitCode, Failure> {
    let ensemble = path.is_dir() && path.join("ensemble-spec.json").exists();
    let (dir, set, whole) = if ensemble {
        let set = AvalancheSet::from_ensemble(path).map_err(bad_input)?;
        (path.to_path_buf(), set, true)
    } else {
        let (log, contents) = load_log(path)?;
        let dir = log
            .parent()
            .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
        (
            dir,
            AvalancheSet::from_log(&contents),
            contents.is_complete(),
        )
    };
    let total = set.avalanches.len();
    let (set, excluded) = if exclude_final {
        let (set, dropped) = set.exclude_final();
        (set, Some(dropped))
    } else {
        (set, None)
    };
    let (set, rule) = match rule {
        Some(kind) => {
            let (kept, windows) =
                analysis::apply_window_rule(&set, path, kind).map_err(bad_input)?;
            (kept, Some(windows))
        }
        None => (set, None),
    };
    rupture::resources::check_bootstrap(
        opts.bootstrap,
        set.avalanches.len(),
        rayon::current_num_threads(),
        ctx.allow,
    )
    .map_err(bad_input)?;
    let mut report = analysis::statistics(&set, opts).map_err(bad_input)?;
    report.avalanches_total = total;
    if rule.is_some() {
        report.rule = rule;
    }
    report.excluded_final = excluded;
    let written = analysis::write_outputs(&report, &dir).map_err(|e| Failure(1, e.to_string()))?;
    say!("{}", report.text().trim_end());
    say!("wrote {} in {}", written.join(", "), dir.display());
    // The statistics of a readable part are written; the status says they
    // are not those of a whole run.
    Ok(whole_or_part(whole))
}
