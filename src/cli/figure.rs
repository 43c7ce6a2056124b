//! `rupture figure injection-rate`: paper Fig. 1, P(s) at three injection
//! rates from three ensembles; `rupture figure finite-size`: the slow and the
//! fast rate at several lattice sizes, moment scaling and the data collapse.

use std::path::PathBuf;
use std::process::ExitCode;

use rupture::analysis::Window;
use rupture::figure::{
    FINITE_SIZE_RATES, FiniteSizeOptions, INJECTION_RATES, InjectionRateOptions, finite_size,
    injection_rate, scaled_scenario,
};
use rupture::scenario::Scenario;
use rupture::stats::window::WindowKind;

use super::{Context, Failure, Subcommand, Touched, bad_input, ensemble, in_pool, jobs_or_cores};

/// Figures `rupture figure` makes.
#[derive(Clone, Copy, clap::ValueEnum)]
enum What {
    /// Paper Fig. 1: P(s) at three injection rates, from three ensembles.
    InjectionRate,
    /// Finite-size scaling of the slow and the fast rate: τ, D and the data collapse.
    FiniteSize,
}

/// The arguments of `rupture figure`.
#[derive(clap::Args)]
pub struct Args {
    /// Which figure.
    #[arg(value_enum)]
    what: What,
    /// Realizations per injection rate (and, for finite-size, per lattice size).
    #[arg(long, default_value_t = 80)]
    realizations: u64,
    /// finite-size: the lattice sizes L (cells per side), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "16,32,64")]
    sizes: Vec<usize>,
    /// Worker threads (default: the number of cores).
    #[arg(long, value_name = "J")]
    jobs: Option<usize>,
    /// Output directory (ensembles are reused from it; default runs/figure-injection-rate or runs/figure-finite-size).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Bootstrap replicates per fit.
    #[arg(long, default_value_t = 500)]
    bootstrap: usize,
    /// Seed of the bootstrap.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Keep only avalanches at ticks A..B: one range for all rates, or three, comma-separated, slow to fast.
    #[arg(long, value_name = "A..B[,C..D,E..F]")]
    ticks: Option<String>,
    /// Keep only avalanches at injection fluxes A..B (mm³/s): one range or three, comma-separated.
    #[arg(long, value_name = "A..B[,C..D,E..F]")]
    loads: Option<String>,
    /// Keep only avalanches in each realization's window of the rule (rupture::stats::window): pre-peak or plateau (finite-size: default plateau).
    #[arg(long, value_name = "pre-peak|plateau", conflicts_with_all = ["ticks", "loads"])]
    window: Option<WindowKind>,
    /// Override a value of all three scenarios, e.g. --set drive.ticks=300.
    #[arg(long = "set", value_name = "KEY.PATH=VALUE")]
    sets: Vec<String>,
    /// Do not show progress.
    #[arg(long)]
    quiet: bool,
}

impl Subcommand for Args {
    fn run(&self, ctx: &Context) -> Result<ExitCode, Failure> {
        if let What::FiniteSize = self.what {
            return self.finite_size(ctx);
        }
        let windows = self.windows()?;
        let jobs = jobs_or_cores(self.jobs)?;
        for (name, _) in INJECTION_RATES {
            let s = Scenario::load(name, &self.sets).map_err(bad_input)?;
            ctx.check_resources(&s, self.realizations.clamp(1, jobs as u64))?;
        }
        rupture::resources::check_bootstrap(self.bootstrap, 0, jobs, ctx.allow)
            .map_err(bad_input)?;
        let opts = InjectionRateOptions {
            out: self.out(),
            realizations: self.realizations,
            jobs,
            bootstrap: self.bootstrap,
            seed: self.seed,
            windows,
            rule: self.window,
            sets: self.sets.clone(),
            progress: !self.quiet,
        };
        let f = in_pool(Some(jobs), || injection_rate(&opts))?.map_err(ensemble::failure)?;
        say!("{f}");
        say!(
            "wrote {} and {}",
            self.out().join("injection_rate.png").display(),
            self.out().join("injection_rate.json").display()
        );
        let failed: Vec<String> = f
            .panels
            .iter()
            .filter(|p| !p.failed.is_empty())
            .map(|p| format!("{} {:?}", p.scenario, p.failed))
            .collect();
        left_out(&failed, "they are left out of the fits")
    }

    fn touched(&self) -> Touched {
        Touched {
            dirs: vec![self.out()],
            ..Touched::default()
        }
    }
}

impl Args {
    /// `--out`, or the figure's default directory.
    fn out(&self) -> PathBuf {
        self.out.clone().unwrap_or_else(|| {
            PathBuf::from(match self.what {
                What::InjectionRate => "runs/figure-injection-rate",
                What::FiniteSize => "runs/figure-finite-size",
            })
        })
    }

    /// `rupture figure finite-size`.
    fn finite_size(&self, ctx: &Context) -> Result<ExitCode, Failure> {
        if self.ticks.is_some() || self.loads.is_some() {
            return Err(bad_input(
                "figure finite-size takes --window pre-peak|plateau, not --ticks or --loads",
            ));
        }
        if self.sizes.len() < 2 || self.sizes.contains(&0) {
            return Err(bad_input(format!(
                "--sizes needs at least two lattice sizes ≥ 1 (got {:?})",
                self.sizes
            )));
        }
        let jobs = jobs_or_cores(self.jobs)?;
        for (name, increment) in FINITE_SIZE_RATES {
            for &size in &self.sizes {
                let s = scaled_scenario(name, increment, size, &self.sets).map_err(bad_input)?;
                ctx.check_resources(&s, self.realizations.clamp(1, jobs as u64))?;
            }
        }
        let opts = FiniteSizeOptions {
            out: self.out(),
            sizes: self.sizes.clone(),
            realizations: self.realizations,
            jobs,
            bootstrap: self.bootstrap,
            seed: self.seed,
            rule: self.window.unwrap_or(WindowKind::Plateau),
            sets: self.sets.clone(),
            progress: !self.quiet,
        };
        let f = in_pool(Some(jobs), || finite_size(&opts))?.map_err(ensemble::failure)?;
        say!("{f}");
        say!(
            "wrote {}, {} and {}",
            self.out().join("finite_size.png").display(),
            self.out().join("finite_size.json").display(),
            self.out().join("finite_size.md").display()
        );
        let failed: Vec<String> = f
            .rates
            .iter()
            .flat_map(|r| {
                r.rows
                    .iter()
                    .filter(|row| !row.failed.is_empty())
                    .map(move |row| format!("{} L = {} {:?}", r.scenario, row.size, row.failed))
            })
            .collect();
        left_out(&failed, "they are left out")
    }

    /// `--ticks` and `--loads`: one window for all three rates, or three, slow to fast.
    fn windows(&self) -> Result<Vec<Window>, Failure> {
        let split = |v: &Option<String>| -> Vec<Option<String>> {
            v.as_deref().map_or(vec![None], |t| {
                t.split(',').map(|x| Some(x.to_string())).collect()
            })
        };
        let (t, l) = (split(&self.ticks), split(&self.loads));
        let count = t.len().max(l.len());
        if ![1, count].contains(&t.len())
            || ![1, count].contains(&l.len())
            || ![1, 3].contains(&count)
        {
            return Err(bad_input(
                "--ticks and --loads take one range for all three rates or three, comma-separated",
            ));
        }
        (0..count)
            .map(|k| {
                Window::parse(
                    t[k.min(t.len() - 1)].as_deref(),
                    l[k.min(l.len() - 1)].as_deref(),
                )
            })
            .collect::<Result<Vec<_>, _>>()
            .map_err(bad_input)
    }
}

/// Success, or exit 1 naming the realizations the kernel stopped with an
/// error (`failed`, one entry per figure panel or row), which `what` says
/// the figure did without.
fn left_out(failed: &[String], what: &str) -> Result<ExitCode, Failure> {
    if failed.is_empty() {
        Ok(ExitCode::SUCCESS)
    } else {
        Err(Failure(
            1,
            format!(
                "the kernel stopped realizations {} with an error (see their summary.json); {what}",
                failed.join(", ")
            ),
        ))
    }
}
