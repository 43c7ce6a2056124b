//! `rupture bench lattice|ensemble|fbm|crack-path|crack-path-kgd`: performance measurements, printed, the last line as JSON.

use std::process::ExitCode;

use rupture::scenario::{self, Scenario};

use super::{Context, Failure, Subcommand, bad_input};

/// The scenario of `bench ensemble` when none is given.
const DEFAULT_ENSEMBLE_SCENARIO: &str = "lattice_injection_qs_1e-4";

/// Benchmarks `rupture bench` knows.
#[derive(Clone, Copy, clap::ValueEnum)]
enum Target {
    /// The lattice cascade: incremental vs refactor-every-iteration.
    Lattice,
    /// Ensemble throughput: one worker vs --jobs workers.
    Ensemble,
    /// The global fiber bundle: the full run vs its floor without the kernel (and vs the numpy program when a python with numpy is found).
    Fbm,
    /// The crack-path solver: one remesh against one elastic solve.
    CrackPath,
    /// The hydraulic crack-path KGD run against the cohesive FEM's (CPU time, solve counts).
    CrackPathKgd,
}

/// The arguments of `rupture bench`.
#[derive(clap::Args)]
pub struct Args {
    /// What to benchmark.
    #[arg(value_enum)]
    target: Target,
    /// Cells per side.
    #[arg(long, default_value_t = 32)]
    size: usize,
    /// Drive ticks per run.
    #[arg(long, default_value_t = 10)]
    ticks: u64,
    /// Override a value of the benchmark scenario, e.g. --set cascade.policy="extremal".
    #[arg(long = "set", value_name = "KEY.PATH=VALUE")]
    sets: Vec<String>,
    /// `bench lattice`: repetitions; every timing is the best of them.
    #[arg(long, default_value_t = 1)]
    repeat: u32,
    /// `bench lattice`: skip the refactor-every-iteration baseline runs (no speedup; e.g. to count instructions under callgrind).
    #[arg(long)]
    no_baseline: bool,
    /// `bench ensemble`: the scenario (`bench crack-path`: default crack_path_kink; `bench crack-path-kgd`: default crack_path_kgd_smoke, with its half model crack_path_kgd_half_smoke beside it).
    #[arg(long, default_value = DEFAULT_ENSEMBLE_SCENARIO)]
    scenario: String,
    /// `bench ensemble`: realizations per run.
    #[arg(long, default_value_t = 8)]
    realizations: u64,
    /// `bench ensemble`: workers of the parallel run (the baseline has one).
    #[arg(long, default_value_t = 2)]
    jobs: usize,
    /// `bench fbm`: fibers of the global bundle.
    #[arg(long, default_value_t = 1_000_000)]
    fibers: u64,
}

impl Subcommand for Args {
    fn run(&self, ctx: &Context) -> Result<ExitCode, Failure> {
        match self.target {
            Target::Lattice => self.lattice(ctx),
            Target::Ensemble => self.ensemble(ctx),
            Target::Fbm => self.fbm(ctx),
            Target::CrackPath => self.crack_path(ctx),
            Target::CrackPathKgd => self.crack_path_kgd(ctx),
        }
    }
}

impl Args {
    /// `bench lattice`: the lattice cascade, incremental vs refactor.
    fn lattice(&self, ctx: &Context) -> Result<ExitCode, Failure> {
        let mut bench_sets = vec![
            format!("lattice.nx={}", self.size),
            format!("lattice.ny={}", self.size),
            format!("drive.ticks={}", self.ticks),
        ];
        bench_sets.extend(self.sets.iter().cloned());
        if let Some(text) = scenario::builtin("lattice_flux_smoke") {
            // The bench's own scenario (bench.rs builds it the same way); a bad one is reported there.
            if let Ok(s) = Scenario::from_toml_with(text, "bench", &bench_sets) {
                ctx.check_resources(&s, 1)?;
            }
        }
        let b = rupture::bench::bench_lattice(
            self.size,
            self.ticks,
            self.repeat,
            &self.sets,
            !self.no_baseline,
        )
        .map_err(|e| Failure(e.exit_code(), e.to_string()))?;
        say!("{b}");
        say!("{}", serde_json::to_string(&b).unwrap_or_default());
        Ok(ExitCode::SUCCESS)
    }

    /// `bench ensemble`: one worker vs `--jobs` workers.
    fn ensemble(&self, ctx: &Context) -> Result<ExitCode, Failure> {
        let (realizations, jobs) = (self.realizations, self.jobs);
        if realizations == 0 || jobs == 0 {
            return Err(bad_input("--realizations and --jobs must be ≥ 1"));
        }
        rupture::resources::check_jobs(jobs).map_err(bad_input)?;
        let s = Scenario::load(&self.scenario, &self.sets).map_err(bad_input)?;
        ctx.check_resources(&s, jobs.min(realizations as usize) as u64)?;
        let b = rupture::bench::bench_ensemble(&self.scenario, &self.sets, realizations, jobs)
            .map_err(|e| Failure(e.exit_code(), e.to_string()))?;
        say!("{b}");
        say!("{}", serde_json::to_string(&b).unwrap_or_default());
        Ok(ExitCode::SUCCESS)
    }

    /// `bench crack-path`: one remesh, one elastic solve and the tip rule.
    fn crack_path(&self, ctx: &Context) -> Result<ExitCode, Failure> {
        let name = if self.scenario == DEFAULT_ENSEMBLE_SCENARIO {
            "crack_path_kink"
        } else {
            self.scenario.as_str()
        };
        let s = Scenario::load(name, &self.sets).map_err(bad_input)?;
        ctx.check_resources(&s, 1)?;
        let b = rupture::bench::bench_crack_path(name, &self.sets, self.repeat)
            .map_err(|e| Failure(e.exit_code(), e.to_string()))?;
        say!("{b}");
        say!("{}", serde_json::to_string(&b).unwrap_or_default());
        Ok(ExitCode::SUCCESS)
    }

    /// `bench crack-path-kgd`: the hydraulic crack path against the cohesive FEM's KGD.
    fn crack_path_kgd(&self, ctx: &Context) -> Result<ExitCode, Failure> {
        let name = if self.scenario == DEFAULT_ENSEMBLE_SCENARIO {
            "crack_path_kgd_smoke"
        } else {
            self.scenario.as_str()
        };
        let s = Scenario::load(name, &self.sets).map_err(bad_input)?;
        ctx.check_resources(&s, 1)?;
        // The half model beside the default scenario only (another scenario has none).
        let half = (name == "crack_path_kgd_smoke").then_some("crack_path_kgd_half_smoke");
        let b = rupture::bench::bench_crack_path_kgd(name, half, "kgd_cohesive_smoke", &self.sets)
            .map_err(|e| Failure(e.exit_code(), e.to_string()))?;
        say!("{b}");
        say!("{}", serde_json::to_string(&b).unwrap_or_default());
        Ok(ExitCode::SUCCESS)
    }

    /// `bench fbm`: the global bundle's run against its floor.
    fn fbm(&self, ctx: &Context) -> Result<ExitCode, Failure> {
        let mut sets = vec![format!("fiber_bundle.fibers={}", self.fibers)];
        sets.extend(self.sets.iter().cloned());
        let s = Scenario::load("fbm_global", &sets).map_err(bad_input)?;
        ctx.check_resources(&s, 1)?;
        let b = rupture::bench::bench_fbm(self.fibers, &self.sets)
            .map_err(|e| Failure(e.exit_code(), e.to_string()))?;
        say!("{b}");
        say!("{}", serde_json::to_string(&b).unwrap_or_default());
        Ok(ExitCode::SUCCESS)
    }
}
