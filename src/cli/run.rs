//! `rupture run`: one scenario into a run directory, or `--resume` a killed run.
//!
//! The scenario is loaded and checked (memory, ticks) before anything is
//! touched; [`rupture::run::run_to_dir`] then builds the simulation, runs the
//! kernel's scheduler into the event log and writes the other outputs.

use std::path::PathBuf;
use std::process::ExitCode;

use rupture::run::{RunOptions, Summary, resume_dir, run_to_dir};
use rupture::scenario::DEFAULT_SCENARIO;

use super::{Context, Failure, Subcommand, Touched, load_scenario};

/// The arguments of `rupture run`.
#[derive(clap::Args)]
pub struct Args {
    /// Scenario file or built-in name.
    scenario: Option<String>,
    /// Output directory (default runs/<name>).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Override the scenario's seed.
    #[arg(long, value_name = "N")]
    seed: Option<u64>,
    /// Override a scenario value, e.g. --set fiber_bundle.fibers=1000.
    #[arg(long = "set", value_name = "KEY.PATH=VALUE")]
    sets: Vec<String>,
    /// Replace an existing run directory.
    #[arg(long)]
    force: bool,
    /// Continue the killed run in DIR (re-simulated from its log, then appended to).
    #[arg(long, value_name = "DIR", conflicts_with_all = ["scenario", "out", "seed", "sets", "force"])]
    resume: Option<PathBuf>,
    /// Do not show progress.
    #[arg(long)]
    quiet: bool,
}

impl Subcommand for Args {
    fn run(&self, ctx: &Context) -> Result<ExitCode, Failure> {
        let opts = RunOptions {
            out: self.resume.clone().or_else(|| self.out.clone()),
            force: self.force,
            progress: !self.quiet,
            lean: false,
            allow: ctx.allow,
        };
        let summary = match &self.resume {
            Some(dir) => resume_dir(dir, &opts),
            None => {
                let source = self.scenario.as_deref().unwrap_or(DEFAULT_SCENARIO);
                let s = load_scenario(source, &self.sets, self.seed)?;
                ctx.check_resources(&s, 1)?;
                run_to_dir(s, &opts)
            }
        }
        .map_err(|e| Failure(e.exit_code(), e.to_string()))?;
        report(&summary)
    }

    fn touched(&self) -> Touched {
        Touched {
            files: self.scenario.iter().map(PathBuf::from).collect(),
            dirs: self.out.iter().chain(self.resume.iter()).cloned().collect(),
            replaces: self.force,
        }
    }
}

/// Print what a run did; exit 1 when the kernel stopped it.
fn report(summary: &Summary) -> Result<ExitCode, Failure> {
    say!("{summary}");
    match &summary.error {
        None => Ok(ExitCode::SUCCESS),
        Some(e) => Err(Failure(1, format!("the run stopped: {e}"))),
    }
}
