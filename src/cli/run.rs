//! `rupture run`: one scenario into a run directory, or `--resume` a killed run.
//!
//! The scenario is loaded and checked (memory, ticks) before anything is
//! touched. Then the whole run is three calls: [`RunDir::create`] claims
//! the output directory, [`Simulation::run_logged`] runs the kernel's
//! scheduler (`kernel/scheduler.rs`) into the event log and the other
//! outputs, and [`RunDir::finish`] writes the summary.

use std::path::PathBuf;
use std::process::ExitCode;

use rupture::run::{RunDir, RunOptions, Summary};
use rupture::scenario::DEFAULT_SCENARIO;
use rupture::simulation::{RunError, Simulation};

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
        let (mut sim, mut dir) = self.start(ctx, &opts)?;
        let end = sim
            .run_logged(&mut dir.log, &mut dir.files)
            .map_err(failure)?;
        let summary = dir.finish(&sim, end).map_err(failure)?;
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

impl Args {
    /// The simulation and its claimed output directory: a new run of the
    /// scenario (loaded and resource-checked first), or the killed run to resume.
    fn start(&self, ctx: &Context, opts: &RunOptions) -> Result<(Simulation, RunDir), Failure> {
        if let Some(dir) = &self.resume {
            return RunDir::resume(dir, opts).map_err(failure);
        }
        let source = self.scenario.as_deref().unwrap_or(DEFAULT_SCENARIO);
        let s = load_scenario(source, &self.sets, self.seed)?;
        ctx.check_resources(&s, 1)?;
        let sim = Simulation::new(s).map_err(failure)?;
        let dir = RunDir::create(&sim, opts).map_err(failure)?;
        Ok((sim, dir))
    }
}

/// A run's error with its exit status.
fn failure(e: RunError) -> Failure {
    Failure(e.exit_code(), e.to_string())
}

/// Print what a run did; exit 1 when the kernel stopped it.
fn report(summary: &Summary) -> Result<ExitCode, Failure> {
    say!("{summary}");
    match &summary.error {
        None => Ok(ExitCode::SUCCESS),
        Some(e) => Err(Failure(1, format!("the run stopped: {e}"))),
    }
}
