//! Ensembles: many realizations of one scenario that differ only in their
//! seed, run in parallel, resumable, and splittable into cluster shards.
//!
//! # Contract
//!
//! * **Seeds.** Realization `i` (0-based) runs the scenario with
//!   `scenario.seed = realization_seed(seed, i)` ([`SEED_RULE`]); nothing
//!   else differs. A realization's seed does not depend on the ensemble size,
//!   the shard layout, the thread count or the order of completion, so its
//!   event log is byte-identical however the ensemble is run.
//! * **Layout.** `DIR/ensemble-spec.json` names the scenario (resolved TOML
//!   and hash), the base seed and the number of realizations;
//!   `DIR/rNNNNN/` is realization `NNNNN`, a complete run directory
//!   (`events.rlog`, `avalanches.csv`, `summary.json`, …) that `rupture
//!   replay` and `rupture stats` accept. Realizations run lean: no figures
//!   and no field stations.
//! * **Completeness.** A realization is complete when its `summary.json`
//!   exists, parses, has the expected seed and scenario hash, and says
//!   `completed` or `failed` (a kernel failure is deterministic, so it is
//!   recorded, not retried). `summary.json` is written last and atomically,
//!   so a realization killed half-way is never complete and is redone from
//!   scratch when the same command runs again.
//! * **Merged outputs.** When all realizations `0..N` are complete,
//!   `DIR/ensemble.json` and `DIR/avalanches.csv` (the realizations' rows,
//!   in index order, behind a `realization` column) are written atomically.
//!   They are a function of the realization directories alone (no wall
//!   times, no paths), so shards merged with `rupture merge` give files
//!   byte-identical to one local run. Timing goes to `DIR/timing.json`
//!   (rewritten only by an invocation that ran at least one realization).
//! * **Shards.** `--shard I/N` (0 ≤ I < N) runs the contiguous slice
//!   `[I·R/N, (I+1)·R/N)` of the R realizations. Under Slurm without
//!   `--shard`, `I = SLURM_ARRAY_TASK_ID − SLURM_ARRAY_TASK_MIN` and
//!   `N = SLURM_ARRAY_TASK_COUNT`.

use std::io::IsTerminal;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::kernel::ConfigError;
use crate::kernel::digest::fnv64;
use crate::kernel::log::read_log;
use crate::output::fs::{FsError, write_atomic};
use crate::output::rundir::{DirLock, LOCK_FILE, RunDirError, unexpected_entry};
use crate::run::{RunOptions, Summary, run_in_locked_dir};
use crate::scenario::{Scenario, ScenarioError};
use crate::simulation::RunError;
use crate::stats::{self, PowerLawFit, SizeSummary};

/// How realization seeds follow from the scenario seed (documented in ensemble.json).
pub const SEED_RULE: &str =
    "seed_i = splitmix64_finalizer(seed + 0x9E3779B97F4A7C15 * (i + 1)), i = 0, 1, …";

/// Version of `ensemble-spec.json` and `ensemble.json`.
pub const ENSEMBLE_FORMAT: u32 = 1;

/// The seed of realization `index` of an ensemble with base seed `seed` (see [`SEED_RULE`]).
pub fn realization_seed(seed: u64, index: u64) -> u64 {
    // SplitMix64 (Steele, Lea & Flood 2014): a bijective finalizer applied to
    // a Weyl sequence, so distinct indices give distinct, well-mixed seeds.
    let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15u64.wrapping_mul(index.wrapping_add(1)));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The directory name of realization `index`.
pub fn realization_dir_name(index: u64) -> String {
    format!("r{index:05}")
}

/// Errors of ensemble commands (exit code 2 for bad input, 1 for failures).
#[derive(Debug, thiserror::Error)]
pub enum EnsembleError {
    /// `--shard` is not `I/N` with 0 ≤ I < N.
    #[error("--shard {0:?}: expected I/N with integers 0 ≤ I < N, e.g. 0/4")]
    Shard(String),
    /// A Slurm array variable is not a non-negative integer.
    #[error("{name}={value:?} is not a non-negative integer")]
    SlurmVariable {
        /// The environment variable.
        name: &'static str,
        /// Its value.
        value: String,
    },
    /// The Slurm array task is not one of the array's tasks.
    #[error(
        "Slurm array task {id} (min {min}) is not one of {count} tasks: use a contiguous --array=0-{} or pass --shard I/N",
        .count.saturating_sub(1)
    )]
    SlurmTask {
        /// SLURM_ARRAY_TASK_ID.
        id: u64,
        /// SLURM_ARRAY_TASK_MIN.
        min: u64,
        /// SLURM_ARRAY_TASK_COUNT.
        count: u64,
    },
    /// SLURM_ARRAY_TASK_COUNT is 0.
    #[error("SLURM_ARRAY_TASK_COUNT=0: no tasks")]
    SlurmNoTasks,
    /// `--realizations 0` or `--jobs 0`.
    #[error("--{option} must be ≥ 1 (got 0)")]
    Zero {
        /// The option, without its dashes.
        option: &'static str,
    },
    /// The scenario (or a realization's, from the spec) cannot be loaded.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The scenario fails its checks.
    #[error("{name}: {source}")]
    Invalid {
        /// The scenario's name.
        name: String,
        /// The failed check.
        source: ConfigError,
    },
    /// The worker threads cannot be started.
    #[error("cannot start {jobs} threads: {source}")]
    Threads {
        /// `--jobs`.
        jobs: usize,
        /// rayon's error.
        source: rayon::ThreadPoolBuildError,
    },
    /// `DIR/ensemble-spec.json` cannot be read.
    #[error("{}: {source} (is {} an ensemble directory written by `rupture ensemble`?)", .path.display(), .dir.display())]
    SpecUnreadable {
        /// The spec file.
        path: PathBuf,
        /// The directory named.
        dir: PathBuf,
        /// The read error.
        source: std::io::Error,
    },
    /// `DIR/ensemble-spec.json` is not an ensemble spec.
    #[error("{}: not an ensemble spec: {source}", .path.display())]
    SpecInvalid {
        /// The spec file.
        path: PathBuf,
        /// The JSON error.
        source: serde_json::Error,
    },
    /// The spec is of another format version.
    #[error("{}: format {format} (this rupture reads format {ENSEMBLE_FORMAT})", .path.display())]
    SpecFormat {
        /// The spec file.
        path: PathBuf,
        /// Its format.
        format: u32,
    },
    /// The output path exists and is not a directory.
    #[error("{}: exists and is not a directory", .0.display())]
    NotADirectory(PathBuf),
    /// The output directory holds another ensemble.
    #[error(
        "{}: holds an ensemble of {scenario} (seed {seed}, scenario hash {hash}), not of this scenario (seed {new_seed}, hash {new_hash}); choose another --out",
        .dir.display()
    )]
    OtherEnsemble {
        /// The output directory.
        dir: PathBuf,
        /// Its ensemble's scenario.
        scenario: String,
        /// Its ensemble's seed.
        seed: u64,
        /// Its ensemble's scenario hash.
        hash: String,
        /// This ensemble's seed.
        new_seed: u64,
        /// This ensemble's scenario hash.
        new_hash: String,
    },
    /// Fewer realizations than the directory's ensemble already has.
    #[error(
        "{}: holds an ensemble of {old} realizations; --realizations {new} would merge fewer and rewrite its ensemble.json; pass --realizations {old} (or more), or choose another --out",
        .dir.display()
    )]
    FewerRealizations {
        /// The output directory.
        dir: PathBuf,
        /// Realizations it holds.
        old: u64,
        /// Realizations asked for.
        new: u64,
    },
    /// The output directory is not empty and holds no ensemble.
    #[error("{}: exists, is not empty and is not an ensemble directory; choose another --out", .0.display())]
    NotAnEnsembleDir(PathBuf),
    /// The output directory (or its parent) cannot be created.
    #[error("{}: cannot create the output directory: {source}", .dir.display())]
    CreateDir {
        /// The directory.
        dir: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// `--out` has no directory name (`/`, `..`).
    #[error("{}: --out needs a directory name", .0.display())]
    NoDirName(PathBuf),
    /// A directory's lock, or what an unfinished run left in it.
    #[error(transparent)]
    RunDir(#[from] RunDirError),
    /// A realization's leftovers cannot be cleared.
    #[error(transparent)]
    Clear(RunError),
    /// The merge found a realization incomplete.
    #[error("{}: realization {index} is not complete", .dir.display())]
    Incomplete {
        /// The realization's directory.
        dir: PathBuf,
        /// The realization.
        index: u64,
    },
    /// A realization's avalanches.csv has another header than realization 0's.
    #[error("{}: header {header:?} differs from realization 0's {first:?}", .path.display())]
    CsvHeader {
        /// The CSV file.
        path: PathBuf,
        /// Its header.
        header: String,
        /// Realization 0's header.
        first: String,
    },
    /// `merge` was given no directory.
    #[error("merge needs at least one directory")]
    NoInputs,
    /// Two merge inputs are not shards of one ensemble.
    #[error(
        "{} holds {} realizations of {} (hash {}, seed {}) but {} holds {} of {} (hash {}, seed {}): not shards of one ensemble",
        .dir.display(), .spec.realizations, .spec.scenario, .spec.scenario_hash, .spec.seed,
        .first.display(), .first_spec.realizations, .first_spec.scenario, .first_spec.scenario_hash, .first_spec.seed
    )]
    NotShards {
        /// The input that differs.
        dir: PathBuf,
        /// Its spec.
        spec: Box<EnsembleSpec>,
        /// The first input.
        first: PathBuf,
        /// Its spec.
        first_spec: Box<EnsembleSpec>,
    },
    /// One seed gave two different runs in two inputs.
    #[error(
        "realization {index}: final digest {digest} in {} but {other} elsewhere: the same seed gave different runs (different rupture versions?)",
        .dir.display()
    )]
    DigestMismatch {
        /// The realization.
        index: u64,
        /// Its final digest in `dir`.
        digest: String,
        /// The input.
        dir: PathBuf,
        /// The digest elsewhere.
        other: String,
    },
    /// Realizations complete in none of the merge inputs.
    #[error(
        "{} of {total} realizations are complete in none of the inputs: {}{} (run their shards, then merge again); nothing was written",
        .missing.len(),
        .missing.iter().take(20).map(u64::to_string).collect::<Vec<_>>().join(", "),
        if .missing.len() > 20 { ", …" } else { "" }
    )]
    Missing {
        /// The missing realizations.
        missing: Vec<u64>,
        /// Realizations of the ensemble.
        total: u64,
    },
    /// A figure was asked for with inconsistent options.
    #[error("{0}")]
    Figure(#[from] FigureInputError),
    /// The avalanches of an ensemble cannot be loaded or windowed.
    #[error(transparent)]
    Analysis(Box<crate::analysis::AnalysisError>),
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    Io {
        /// The file or directory.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// A realization could not be run at all.
    #[error("realization {index}: {source}")]
    Run {
        /// The realization.
        index: u64,
        /// The run error.
        source: RunError,
    },
}

impl EnsembleError {
    /// Process exit status: 2 for bad input, 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            EnsembleError::Run { source, .. } | EnsembleError::Clear(source) => source.exit_code(),
            EnsembleError::Io { .. } => 1,
            _ => 2,
        }
    }
}

impl From<crate::analysis::AnalysisError> for EnsembleError {
    fn from(e: crate::analysis::AnalysisError) -> Self {
        Self::Analysis(Box::new(e))
    }
}

/// Options of a figure command that do not fit together.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FigureInputError {
    /// `--window` given neither once nor once per rate.
    #[error("give one window for all three rates or one per rate (got {0})")]
    WindowCount(usize),
    /// `--sizes` with fewer than two sizes.
    #[error("--sizes needs at least two lattice sizes (got {0:?})")]
    TooFewSizes(Vec<usize>),
    /// No avalanche of a rate falls in its window.
    #[error("{scenario}: no avalanche in the window {window}")]
    EmptyWindow {
        /// The rate's scenario.
        scenario: String,
        /// The window, described.
        window: String,
    },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> EnsembleError + '_ {
    move |e| EnsembleError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

fn run_io(path: &Path) -> impl FnOnce(FsError) -> EnsembleError + '_ {
    move |e| EnsembleError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// The I-th of N slices of an ensemble.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// Slice index, 0 ≤ index < count.
    pub index: u64,
    /// Number of slices.
    pub count: u64,
}

impl Shard {
    /// Parse `I/N` with 0 ≤ I < N.
    pub fn parse(text: &str) -> Result<Self, EnsembleError> {
        let bad = || EnsembleError::Shard(text.to_string());
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let index: u64 = i.trim().parse().map_err(|_| bad())?;
        let count: u64 = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// The shard of a Slurm array task, when the environment describes one.
    pub fn from_slurm(env: impl Fn(&str) -> Option<String>) -> Result<Option<Self>, EnsembleError> {
        let (Some(id), Some(count)) = (env("SLURM_ARRAY_TASK_ID"), env("SLURM_ARRAY_TASK_COUNT"))
        else {
            return Ok(None);
        };
        let num = |name: &'static str, v: &str| {
            v.trim()
                .parse::<u64>()
                .map_err(|_| EnsembleError::SlurmVariable {
                    name,
                    value: v.to_string(),
                })
        };
        let id = num("SLURM_ARRAY_TASK_ID", &id)?;
        let count = num("SLURM_ARRAY_TASK_COUNT", &count)?;
        let min = match env("SLURM_ARRAY_TASK_MIN") {
            Some(v) => num("SLURM_ARRAY_TASK_MIN", &v)?,
            None => 0,
        };
        let index = id
            .checked_sub(min)
            .filter(|&i| i < count)
            .ok_or(EnsembleError::SlurmTask { id, min, count })?;
        if count == 0 {
            return Err(EnsembleError::SlurmNoTasks);
        }
        Ok(Some(Shard { index, count }))
    }

    /// The realization indices of this shard among `total`.
    pub fn range(&self, total: u64) -> Range<u64> {
        let cut = |k: u64| (u128::from(k) * u128::from(total) / u128::from(self.count)) as u64;
        cut(self.index)..cut(self.index + 1)
    }
}

/// What an ensemble directory holds: `ensemble-spec.json`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct EnsembleSpec {
    /// File format version.
    pub format: u32,
    /// Scenario name.
    pub scenario: String,
    /// Base seed of the ensemble.
    pub seed: u64,
    /// Number of realizations.
    pub realizations: u64,
    /// FNV-1a hash (hex) of the resolved scenario with the base seed.
    pub scenario_hash: String,
    /// The resolved scenario (base seed).
    pub scenario_toml: String,
}

impl EnsembleSpec {
    /// The spec of `realizations` realizations of `scenario`.
    pub fn new(scenario: &Scenario, realizations: u64) -> Self {
        let toml = scenario.resolved_toml();
        EnsembleSpec {
            format: ENSEMBLE_FORMAT,
            scenario: scenario.scenario.name.clone(),
            seed: scenario.scenario.seed,
            realizations,
            scenario_hash: format!("{:016x}", fnv64(toml.as_bytes())),
            scenario_toml: toml,
        }
    }

    /// The scenario of realization `index`.
    pub fn realization(&self, index: u64) -> Result<Scenario, EnsembleError> {
        let mut s = Scenario::from_toml(&self.scenario_toml, "ensemble-spec.json")?;
        s.scenario.seed = realization_seed(self.seed, index);
        Ok(s)
    }

    /// Read `DIR/ensemble-spec.json`.
    pub fn read(dir: &Path) -> Result<Self, EnsembleError> {
        let path = dir.join("ensemble-spec.json");
        let text =
            std::fs::read_to_string(&path).map_err(|source| EnsembleError::SpecUnreadable {
                path: path.clone(),
                dir: dir.to_path_buf(),
                source,
            })?;
        let spec: EnsembleSpec =
            serde_json::from_str(&text).map_err(|source| EnsembleError::SpecInvalid {
                path: path.clone(),
                source,
            })?;
        if spec.format != ENSEMBLE_FORMAT {
            return Err(EnsembleError::SpecFormat {
                path,
                format: spec.format,
            });
        }
        Ok(spec)
    }

    fn write(&self, dir: &Path) -> Result<(), EnsembleError> {
        let path = dir.join("ensemble-spec.json");
        let json = serde_json::to_string_pretty(self).unwrap_or_default() + "\n";
        write_atomic(&path, json.as_bytes()).map_err(run_io(&path))
    }

    /// Same scenario and seed (the number of realizations may differ).
    fn same_ensemble(&self, other: &EnsembleSpec) -> bool {
        self.scenario_hash == other.scenario_hash && self.seed == other.seed
    }
}

/// How to run an ensemble.
#[derive(Debug, Clone)]
pub struct EnsembleOptions {
    /// Output directory.
    pub out: PathBuf,
    /// Number of realizations.
    pub realizations: u64,
    /// Worker threads (each realization runs sequentially on one).
    pub jobs: usize,
    /// Run only this slice.
    pub shard: Option<Shard>,
    /// Show a progress bar over realizations.
    pub progress: bool,
}

/// The default output directory of an ensemble of `scenario`.
pub fn default_out(scenario: &Scenario) -> PathBuf {
    Path::new("runs").join(format!("{}-ensemble", scenario.scenario.name))
}

/// One realization in `ensemble.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Member {
    /// Realization index.
    pub index: u64,
    /// Its seed.
    pub seed: u64,
    /// `completed` or `failed`.
    pub status: String,
    /// Why it stopped.
    pub end_reason: String,
    /// The error of a failed realization.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Ticks processed.
    pub ticks: u64,
    /// Ticks with ruptures.
    pub avalanches: u64,
    /// Rupture events.
    pub events: u64,
    /// Largest avalanche.
    pub max_avalanche: u64,
    /// Final state digest (hex).
    pub final_digest: String,
    /// Size of its events.rlog.
    pub log_bytes: u64,
}

/// `ensemble.json`: the merged ensemble.
#[derive(Debug, Clone, Serialize)]
pub struct EnsembleReport {
    /// File format version.
    pub format: u32,
    /// Scenario name.
    pub scenario: String,
    /// Solver (model) name.
    pub solver: String,
    /// Base seed.
    pub seed: u64,
    /// How realization seeds are derived.
    pub seed_rule: String,
    /// FNV-1a hash of the resolved base scenario.
    pub scenario_hash: String,
    /// Number of realizations.
    pub realizations: u64,
    /// Realizations that completed.
    pub completed: u64,
    /// Indices of realizations the kernel stopped with an error (their rows are not in avalanches.csv).
    pub failed: Vec<u64>,
    /// Avalanches in avalanches.csv.
    pub avalanches: u64,
    /// Rupture events in avalanches.csv.
    pub events: u64,
    /// Avalanche sizes pooled over the completed realizations.
    pub sizes: SizeSummary,
    /// Discrete power-law fit of the pooled sizes (whole runs; `rupture stats` has windows and tests).
    pub power_law: Option<PowerLawFit>,
    /// Every realization.
    pub members: Vec<Member>,
}

/// `timing.json`: wall-clock figures of the last invocation (not part of the merge identity).
#[derive(Debug, Clone, Serialize)]
pub struct Timing {
    /// Worker threads.
    pub jobs: usize,
    /// Realizations run by this invocation.
    pub ran: u64,
    /// Realizations found complete and skipped.
    pub skipped: u64,
    /// Wall seconds of this invocation.
    pub wall_seconds: f64,
    /// Sum of the realizations' own wall seconds.
    pub realization_seconds: f64,
    /// Realizations per minute of wall time.
    pub realizations_per_minute: f64,
    /// realization_seconds / (jobs · wall_seconds): 1 when no worker idles (not the speedup: realizations slow down when they share memory bandwidth; `rupture bench ensemble` measures that).
    pub worker_utilization: f64,
}

/// What `rupture ensemble` did.
#[derive(Debug, Clone)]
pub struct EnsembleOutcome {
    /// The spec in the directory.
    pub spec: EnsembleSpec,
    /// The slice that was run.
    pub range: Range<u64>,
    /// Timing of this invocation.
    pub timing: Timing,
    /// Realizations (of the slice) the kernel stopped with an error.
    pub failed: Vec<u64>,
    /// The merged report, when every realization is complete.
    pub merged: Option<EnsembleReport>,
    /// Realizations not yet complete (other shards, or running elsewhere).
    pub missing: Vec<u64>,
    /// Realizations of the slice another process was running: (index, holder).
    pub elsewhere: Vec<(u64, String)>,
}

impl std::fmt::Display for EnsembleOutcome {
    /// What `rupture ensemble` prints: this invocation's slice and timing,
    /// then the merged totals, or which realizations are still missing.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let t = &self.timing;
        writeln!(
            f,
            "{}: realizations {}..{} of {}: ran {}, {} already complete; {:.1} s on {} threads ({:.1} realizations/min, worker utilization {:.2})",
            self.spec.scenario,
            self.range.start,
            self.range.end,
            self.spec.realizations,
            t.ran,
            t.skipped,
            t.wall_seconds,
            t.jobs,
            t.realizations_per_minute,
            t.worker_utilization
        )?;
        match &self.merged {
            Some(r) => write!(
                f,
                "ensemble: {} realizations, {} avalanches, {} events, largest {}",
                r.realizations, r.avalanches, r.events, r.sizes.max
            ),
            None if self.elsewhere.is_empty() => write!(
                f,
                "{} realizations belong to other shards and are not complete here; merge with `rupture merge DIR... --out DIR`",
                self.missing.len()
            ),
            None => {
                let list: Vec<String> = self
                    .elsewhere
                    .iter()
                    .take(10)
                    .map(|(i, who)| format!("{i} ({who})"))
                    .collect();
                write!(
                    f,
                    "{} realizations are not complete: {} of them are running in other processes ({}{}); the last process to finish writes ensemble.json",
                    self.missing.len(),
                    self.elsewhere.len(),
                    list.join(", "),
                    if self.elsewhere.len() > 10 {
                        ", …"
                    } else {
                        ""
                    }
                )
            }
        }
    }
}

/// What one worker did with one realization.
enum Worked {
    /// Ran it: its summary.
    Ran(Box<Summary>),
    /// Found it complete under its lock (another process finished it).
    Complete,
    /// Another process holds its lock ("process N").
    Elsewhere(String),
}

/// Remove what an unfinished realization left in `rdir`, except its lock;
/// an entry rupture does not write is an error, and nothing is removed.
fn clear_realization(rdir: &Path) -> Result<(), RunError> {
    if let Some(e) = unexpected_entry(rdir)? {
        return Err(RunDirError::NotARunDir {
            path: rdir.to_path_buf(),
            why: format!("it contains {}, which rupture does not write", e.display()),
        }
        .into());
    }
    let err = |p: &Path| {
        let p = p.display().to_string();
        move |source| RunError::Io { path: p, source }
    };
    for entry in std::fs::read_dir(rdir).map_err(err(rdir))? {
        let entry = entry.map_err(err(rdir))?;
        if entry.file_name() == LOCK_FILE {
            continue;
        }
        let path = entry.path();
        if entry.file_type().map_err(err(&path))?.is_dir() {
            std::fs::remove_dir_all(&path).map_err(err(&path))?;
        } else {
            std::fs::remove_file(&path).map_err(err(&path))?;
        }
    }
    Ok(())
}

/// Run realization `i` into `dir` unless another process holds it or has completed it.
fn work_on(dir: &Path, spec: &EnsembleSpec, i: u64) -> Result<Worked, RunError> {
    let rdir = dir.join(realization_dir_name(i));
    std::fs::create_dir_all(&rdir).map_err(|source| RunError::Io {
        path: rdir.display().to_string(),
        source,
    })?;
    let lock = match DirLock::acquire(&rdir) {
        Ok(l) => l,
        Err(RunDirError::InUse { holder, .. }) => return Ok(Worked::Elsewhere(holder)),
        Err(e) => return Err(e.into()),
    };
    if let RealizationState::Complete(_) = realization_state(dir, spec, i) {
        return Ok(Worked::Complete);
    }
    clear_realization(&rdir)?;
    let scenario = spec.realization(i).map_err(|e| RunError::Io {
        path: dir.join("ensemble-spec.json").display().to_string(),
        source: std::io::Error::other(e.to_string()),
    })?;
    let opts = RunOptions {
        out: Some(rdir),
        force: false,
        progress: false,
        lean: true,
        ..Default::default()
    };
    run_in_locked_dir(scenario, lock, &opts).map(|s| Worked::Ran(Box::new(s)))
}

/// What is on disk for one realization.
#[derive(Debug)]
pub enum RealizationState {
    /// Complete and intact: its summary.
    Complete(Box<Summary>),
    /// Nothing usable yet (no directory, or no summary: killed or never run).
    Missing,
    /// Written, but not intact: why (it is redone).
    Damaged(String),
}

/// Check realization `index` of `dir`: complete only when its summary
/// matches the spec, its log reads cleanly to an end frame whose digest and
/// totals equal the summary's, and its avalanches.csv hashes to the
/// summary's `avalanches_fnv64`.
pub fn realization_state(dir: &Path, spec: &EnsembleSpec, index: u64) -> RealizationState {
    let rdir = dir.join(realization_dir_name(index));
    let Ok(text) = std::fs::read_to_string(rdir.join("summary.json")) else {
        return RealizationState::Missing;
    };
    let damaged = |why: String| RealizationState::Damaged(why);
    let summary: Summary = match serde_json::from_str(&text) {
        Ok(s) => s,
        Err(e) => return damaged(format!("summary.json does not parse ({e})")),
    };
    let Ok(scenario) = spec.realization(index) else {
        return damaged("its scenario cannot be rebuilt from ensemble-spec.json".into());
    };
    let hash = format!("{:016x}", fnv64(scenario.resolved_toml().as_bytes()));
    if summary.seed != scenario.scenario.seed || summary.scenario_hash != hash {
        return damaged(format!(
            "summary.json is of seed {} and scenario hash {}, not {} and {hash}",
            summary.seed, summary.scenario_hash, scenario.scenario.seed
        ));
    }
    if !matches!(summary.status.as_str(), "completed" | "failed") {
        return damaged(format!("summary.json has status {:?}", summary.status));
    }
    let log_path = rdir.join("events.rlog");
    let log = match read_log(&log_path) {
        Ok(l) => l,
        Err(e) => return damaged(e.to_string()),
    };
    if let Some(d) = &log.damage {
        return damaged(format!("events.rlog is damaged {d}"));
    }
    let Some(end) = &log.end else {
        return damaged("events.rlog has no end frame".into());
    };
    let logged_digest = format!("{:016x}", end.final_digest);
    if logged_digest != summary.final_digest
        || end.ticks != summary.ticks
        || end.avalanches != summary.avalanches
        || end.events != summary.events
        || log.bytes != summary.log_bytes
        || log.header.scenario_hash != u64::from_str_radix(&hash, 16).unwrap_or(0)
    {
        return damaged(format!(
            "events.rlog ({} bytes, {} ticks, {} avalanches, {} events, digest {logged_digest}) does not match summary.json ({} bytes, {} ticks, {} avalanches, {} events, digest {})",
            log.bytes,
            end.ticks,
            end.avalanches,
            end.events,
            summary.log_bytes,
            summary.ticks,
            summary.avalanches,
            summary.events,
            summary.final_digest
        ));
    }
    let csv_path = rdir.join("avalanches.csv");
    match std::fs::read(&csv_path) {
        Err(e) => return damaged(format!("avalanches.csv: {e}")),
        Ok(bytes) => {
            let h = format!("{:016x}", fnv64(&bytes));
            if h != summary.avalanches_fnv64 {
                return damaged(format!(
                    "avalanches.csv hashes to {h}, summary.json recorded {:?}",
                    summary.avalanches_fnv64
                ));
            }
        }
    }
    RealizationState::Complete(Box::new(summary))
}

/// The summary of a complete, intact realization, or None.
fn complete_summary(dir: &Path, spec: &EnsembleSpec, index: u64) -> Option<Summary> {
    match realization_state(dir, spec, index) {
        RealizationState::Complete(s) => Some(*s),
        _ => None,
    }
}

/// Create `dir` if needed and reconcile its spec with `spec`.
fn prepare(dir: &Path, spec: &EnsembleSpec) -> Result<(), EnsembleError> {
    if dir.exists() && !dir.is_dir() {
        return Err(EnsembleError::NotADirectory(dir.to_path_buf()));
    }
    if dir.join("ensemble-spec.json").exists() {
        let old = EnsembleSpec::read(dir)?;
        if !old.same_ensemble(spec) {
            return Err(EnsembleError::OtherEnsemble {
                dir: dir.to_path_buf(),
                scenario: old.scenario,
                seed: old.seed,
                hash: old.scenario_hash,
                new_seed: spec.seed,
                new_hash: spec.scenario_hash.clone(),
            });
        }
        if old == *spec {
            return Ok(());
        }
        if spec.realizations < old.realizations {
            return Err(EnsembleError::FewerRealizations {
                dir: dir.to_path_buf(),
                old: old.realizations,
                new: spec.realizations,
            });
        }
        tracing::warn!(
            "{}: extending the ensemble from {} to {} realizations",
            dir.display(),
            old.realizations,
            spec.realizations
        );
        eprintln!(
            "rupture: {}: extending the ensemble from {} to {} realizations",
            dir.display(),
            old.realizations,
            spec.realizations
        );
    } else if dir.is_dir() && std::fs::read_dir(dir).map_err(io(dir))?.next().is_some() {
        return Err(EnsembleError::NotAnEnsembleDir(dir.to_path_buf()));
    }
    std::fs::create_dir_all(dir).map_err(|source| EnsembleError::CreateDir {
        dir: dir.to_path_buf(),
        source,
    })?;
    spec.write(dir)
}

/// Progress over realizations: a bar on a terminal, otherwise a plain line
/// on stderr at most every 10 s (a batch job's log shows the run is alive).
enum Progress {
    Off,
    Bar(indicatif::ProgressBar),
    Lines {
        total: u64,
        done: std::sync::atomic::AtomicU64,
        start: Instant,
        last: std::sync::Mutex<Instant>,
    },
}

impl Progress {
    fn new(enabled: bool, n: u64) -> Self {
        if !enabled {
            return Progress::Off;
        }
        if !std::io::stderr().is_terminal() {
            return Progress::Lines {
                total: n,
                done: Default::default(),
                start: Instant::now(),
                last: std::sync::Mutex::new(Instant::now()),
            };
        }
        let bar = indicatif::ProgressBar::new(n);
        if let Ok(s) = indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] realization {pos}/{len} (eta {eta})",
        ) {
            bar.set_style(s);
        }
        Progress::Bar(bar)
    }

    /// One more realization finished.
    fn inc(&self) {
        match self {
            Progress::Off => {}
            Progress::Bar(bar) => bar.inc(1),
            Progress::Lines {
                total,
                done,
                start,
                last,
            } => {
                let k = done.fetch_add(1, Ordering::Relaxed) + 1;
                let Ok(mut last) = last.lock() else { return };
                if last.elapsed().as_secs() >= 10 {
                    *last = Instant::now();
                    eprintln!(
                        "rupture: {k} of {total} realizations done after {:.0} s",
                        start.elapsed().as_secs_f64()
                    );
                }
            }
        }
    }

    fn finish(&self) {
        if let Progress::Bar(bar) = self {
            bar.finish();
        }
    }
}

/// Run (or resume) an ensemble of `scenario`.
pub fn run_ensemble(
    scenario: &Scenario,
    opts: &EnsembleOptions,
) -> Result<EnsembleOutcome, EnsembleError> {
    if opts.realizations == 0 {
        return Err(EnsembleError::Zero {
            option: "realizations",
        });
    }
    if opts.jobs == 0 {
        return Err(EnsembleError::Zero { option: "jobs" });
    }
    scenario
        .validate()
        .map_err(|source| EnsembleError::Invalid {
            name: scenario.scenario.name.clone(),
            source,
        })?;
    let spec = EnsembleSpec::new(scenario, opts.realizations);
    let dir = &opts.out;
    prepare(dir, &spec)?;
    let range = opts
        .shard
        .map_or(0..opts.realizations, |s| s.range(opts.realizations));
    let mut todo = Vec::new();
    for i in range.clone() {
        match realization_state(dir, &spec, i) {
            RealizationState::Complete(_) => {}
            RealizationState::Missing => todo.push(i),
            RealizationState::Damaged(why) => {
                tracing::warn!("realization {i}: {why}; running it again");
                eprintln!("rupture: realization {i}: {why}; running it again");
                todo.push(i);
            }
        }
    }
    let mut skipped = range.end - range.start - todo.len() as u64;

    let started = Instant::now();
    let bar = Progress::new(opts.progress, todo.len() as u64);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.jobs)
        .build()
        .map_err(|source| EnsembleError::Threads {
            jobs: opts.jobs,
            source,
        })?;
    // Stop handing out new realizations once one cannot run at all (a bad
    // directory, a full disk): the others would fail the same way.
    let abort = AtomicBool::new(false);
    let results: Vec<(u64, Result<Worked, RunError>)> = pool.install(|| {
        todo.par_iter()
            .filter(|_| !abort.load(Ordering::Relaxed))
            .map(|&i| {
                let result = work_on(dir, &spec, i);
                if result.is_err() {
                    abort.store(true, Ordering::Relaxed);
                }
                bar.inc();
                (i, result)
            })
            .collect()
    });
    bar.finish();
    let wall = started.elapsed().as_secs_f64();

    let mut failed = Vec::new();
    let mut elsewhere = Vec::new();
    let mut realization_seconds = 0.0;
    let mut ran = 0u64;
    for (i, r) in results {
        match r {
            Ok(Worked::Ran(s)) => {
                ran += 1;
                realization_seconds += s.wall_seconds;
                if s.status != "completed" {
                    failed.push(i);
                }
            }
            Ok(Worked::Complete) => skipped += 1,
            Ok(Worked::Elsewhere(holder)) => elsewhere.push((i, holder)),
            Err(source) => return Err(EnsembleError::Run { index: i, source }),
        }
    }
    let timing = Timing {
        jobs: opts.jobs,
        ran,
        skipped,
        wall_seconds: wall,
        realization_seconds,
        realizations_per_minute: if wall > 0.0 {
            ran as f64 * 60.0 / wall
        } else {
            0.0
        },
        worker_utilization: if wall > 0.0 {
            realization_seconds / (opts.jobs as f64 * wall)
        } else {
            0.0
        },
    };
    // timing.json describes the last invocation that ran something: a call
    // that only found complete realizations leaves it alone.
    if ran > 0 {
        let timing_path = dir.join("timing.json");
        let json = serde_json::to_string_pretty(&timing).unwrap_or_default() + "\n";
        write_atomic(&timing_path, json.as_bytes()).map_err(run_io(&timing_path))?;
    }

    // The merge: under the ensemble directory's lock, by whichever process
    // finds every realization complete (the last one to finish).
    let _merge_lock = DirLock::wait(dir)?;
    let missing: Vec<u64> = (0..spec.realizations)
        .filter(|&i| complete_summary(dir, &spec, i).is_none())
        .collect();
    let merged = if missing.is_empty() {
        Some(write_merged(dir, &spec)?)
    } else {
        None
    };
    Ok(EnsembleOutcome {
        spec,
        range,
        timing,
        failed,
        merged,
        missing,
        elsewhere,
    })
}

/// Write `ensemble.json` and the merged `avalanches.csv` of a directory in
/// which every realization is complete.
pub fn write_merged(dir: &Path, spec: &EnsembleSpec) -> Result<EnsembleReport, EnsembleError> {
    let mut members = Vec::with_capacity(spec.realizations as usize);
    let mut csv = String::new();
    let mut header: Option<String> = None;
    let mut sizes: Vec<u64> = Vec::new();
    let mut failed = Vec::new();
    let mut solver = String::new();
    let (mut avalanches, mut events) = (0u64, 0u64);
    for i in 0..spec.realizations {
        let s = complete_summary(dir, spec, i).ok_or_else(|| EnsembleError::Incomplete {
            dir: dir.join(realization_dir_name(i)),
            index: i,
        })?;
        solver.clone_from(&s.solver);
        if s.status == "completed" {
            let path = dir.join(realization_dir_name(i)).join("avalanches.csv");
            let text = std::fs::read_to_string(&path).map_err(io(&path))?;
            let mut lines = text.lines();
            let head = lines.next().unwrap_or_default();
            match &header {
                None => {
                    csv += &format!("realization,{head}\n");
                    header = Some(head.to_string());
                }
                Some(h) if h != head => {
                    return Err(EnsembleError::CsvHeader {
                        path,
                        header: head.to_string(),
                        first: h.clone(),
                    });
                }
                Some(_) => {}
            }
            let size_col = head.split(',').position(|c| c == "size");
            for line in lines.filter(|l| !l.is_empty()) {
                csv += &format!("{i},{line}\n");
                avalanches += 1;
                if let Some(size) = size_col
                    .and_then(|k| line.split(',').nth(k))
                    .and_then(|v| v.parse::<u64>().ok())
                {
                    sizes.push(size);
                    events += size;
                }
            }
        } else {
            failed.push(i);
        }
        members.push(Member {
            index: i,
            seed: s.seed,
            status: s.status,
            end_reason: s.end_reason,
            error: s.error,
            ticks: s.ticks,
            avalanches: s.avalanches,
            events: s.events,
            max_avalanche: s.max_avalanche,
            final_digest: s.final_digest,
            log_bytes: s.log_bytes,
        });
    }
    let report = EnsembleReport {
        format: ENSEMBLE_FORMAT,
        scenario: spec.scenario.clone(),
        solver,
        seed: spec.seed,
        seed_rule: SEED_RULE.into(),
        scenario_hash: spec.scenario_hash.clone(),
        realizations: spec.realizations,
        completed: spec.realizations - failed.len() as u64,
        failed,
        avalanches,
        events,
        sizes: stats::summarize(&sizes),
        power_law: stats::fit_power_law(&sizes),
        members,
    };
    if header.is_none() {
        csv = "realization\n".into();
    }
    let csv_path = dir.join("avalanches.csv");
    let mut columns = vec![crate::output::columns::Column::new(
        "realization",
        "1",
        "index of the realization (its directory rNNNNN)",
    )];
    if let Some(head) = &header {
        let observables: Vec<String> = head.split(',').skip(6).map(str::to_string).collect();
        columns.extend(crate::output::columns::avalanche_columns(
            &report.solver,
            &observables,
        ));
    }
    crate::output::columns::write_sidecar(&csv_path, &report.solver, &columns)
        .map_err(run_io(&csv_path))?;
    write_atomic(&csv_path, csv.as_bytes()).map_err(run_io(&csv_path))?;
    let json_path = dir.join("ensemble.json");
    let json = serde_json::to_string_pretty(&report).unwrap_or_default() + "\n";
    write_atomic(&json_path, json.as_bytes()).map_err(run_io(&json_path))?;
    Ok(report)
}

/// Copy a directory tree (files and subdirectories).
fn copy_tree(from: &Path, to: &Path) -> Result<(), EnsembleError> {
    std::fs::create_dir_all(to).map_err(io(to))?;
    for entry in std::fs::read_dir(from).map_err(io(from))? {
        let entry = entry.map_err(io(from))?;
        let target = to.join(entry.file_name());
        if entry.file_type().map_err(io(&entry.path()))?.is_dir() {
            copy_tree(&entry.path(), &target)?;
        } else {
            std::fs::copy(entry.path(), &target).map_err(io(&target))?;
        }
    }
    Ok(())
}

/// `rupture merge`: gather the complete realizations of shard directories
/// into `out` and write the merged outputs. Fails, naming the missing
/// realizations, unless every realization is complete in some input.
pub fn merge(inputs: &[PathBuf], out: &Path) -> Result<EnsembleReport, EnsembleError> {
    let first = inputs.first().ok_or(EnsembleError::NoInputs)?;
    let spec = EnsembleSpec::read(first)?;
    let mut specs = vec![spec.clone()];
    for d in &inputs[1..] {
        let s = EnsembleSpec::read(d)?;
        if s != spec {
            return Err(EnsembleError::NotShards {
                dir: d.clone(),
                spec: Box::new(s),
                first: first.clone(),
                first_spec: Box::new(spec),
            });
        }
        specs.push(s);
    }
    // Plan every copy before writing anything: a merge that cannot complete
    // leaves no trace.
    let out_exists = out.exists();
    let mut plan: Vec<(u64, PathBuf)> = Vec::new();
    let mut missing = Vec::new();
    for i in 0..spec.realizations {
        let existing = if out_exists {
            complete_summary(out, &spec, i)
        } else {
            None
        };
        let mut source: Option<(&Path, Summary)> = None;
        for d in inputs {
            if d.as_path() == out {
                continue;
            }
            let Some(s) = complete_summary(d, &spec, i) else {
                continue;
            };
            let reference = existing.as_ref().or(source.as_ref().map(|x| &x.1));
            if let Some(e) = reference {
                if e.final_digest != s.final_digest {
                    return Err(EnsembleError::DigestMismatch {
                        index: i,
                        digest: s.final_digest,
                        dir: d.clone(),
                        other: e.final_digest.clone(),
                    });
                }
                continue;
            }
            source = Some((d.as_path(), s));
        }
        match (existing, source) {
            (Some(_), _) => {}
            (None, Some((d, _))) => plan.push((i, d.join(realization_dir_name(i)))),
            (None, None) => missing.push(i),
        }
    }
    if !missing.is_empty() {
        return Err(EnsembleError::Missing {
            missing,
            total: spec.realizations,
        });
    }
    // A new output directory is built beside it and renamed into place at
    // the end; an existing one (of the same ensemble) gains whole
    // realizations, each renamed into place.
    let (work, _lock) = if out_exists {
        prepare(out, &spec)?;
        let lock = DirLock::acquire(out)?;
        (out.to_path_buf(), lock)
    } else {
        let work = merge_work_dir(out)?;
        prepare(&work, &spec)?;
        let lock = DirLock::acquire(&work)?;
        (work, lock)
    };
    let result = (|| {
        for (i, from) in &plan {
            let name = realization_dir_name(*i);
            let tmp = work.join(format!("{name}.partial"));
            if tmp.exists() {
                std::fs::remove_dir_all(&tmp).map_err(io(&tmp))?;
            }
            copy_tree(from, &tmp)?;
            let target = work.join(&name);
            if target.exists() {
                // Not complete (checked above): what an unfinished run left.
                clear_realization(&target).map_err(EnsembleError::Clear)?;
                std::fs::remove_dir_all(&target).map_err(io(&target))?;
            }
            std::fs::rename(&tmp, &target).map_err(io(&target))?;
        }
        write_merged(&work, &spec)
    })();
    match result {
        Ok(report) if !out_exists => {
            std::fs::rename(&work, out).map_err(io(out))?;
            Ok(report)
        }
        Ok(report) => Ok(report),
        Err(e) => {
            if !out_exists {
                // Only what this merge wrote is there.
                let _ = std::fs::remove_dir_all(&work);
            }
            Err(e)
        }
    }
}

/// The sibling `.NAME.rupture-merge-PID` in which a new merge output is built.
fn merge_work_dir(out: &Path) -> Result<PathBuf, EnsembleError> {
    let abs = std::path::absolute(out).map_err(io(out))?;
    let name = abs
        .file_name()
        .ok_or_else(|| EnsembleError::NoDirName(out.to_path_buf()))?;
    let parent = abs.parent().unwrap_or(Path::new("/"));
    std::fs::create_dir_all(parent).map_err(|source| EnsembleError::CreateDir {
        dir: parent.to_path_buf(),
        source,
    })?;
    let mut n = std::ffi::OsString::from(".");
    n.push(name);
    n.push(format!(".rupture-merge-{}", std::process::id()));
    Ok(parent.join(n))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_are_distinct_and_stable() {
        // Golden values pin the rule: changing it would silently change every ensemble.
        assert_eq!(realization_seed(0, 0), 0xE220_A839_7B1D_CDAF);
        let seeds: std::collections::BTreeSet<u64> =
            (0..10_000).map(|i| realization_seed(1, i)).collect();
        assert_eq!(seeds.len(), 10_000);
        assert_ne!(realization_seed(1, 0), realization_seed(2, 0));
    }

    #[test]
    fn shards_partition_the_realizations() {
        for total in [0u64, 1, 7, 10, 101] {
            for count in 1..=12u64 {
                let mut all = Vec::new();
                for index in 0..count {
                    all.extend(Shard { index, count }.range(total));
                }
                assert_eq!(all, (0..total).collect::<Vec<_>>(), "{total} in {count}");
            }
        }
    }

    #[test]
    fn shard_parsing_and_slurm() {
        assert_eq!(Shard::parse("1/4").unwrap(), Shard { index: 1, count: 4 });
        for bad in ["4/4", "1", "a/3", "0/0", "-1/3"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
        let env = |vars: &'static [(&'static str, &'static str)]| {
            move |k: &str| {
                vars.iter()
                    .find(|(n, _)| *n == k)
                    .map(|(_, v)| v.to_string())
            }
        };
        assert_eq!(Shard::from_slurm(env(&[])).unwrap(), None);
        assert_eq!(
            Shard::from_slurm(env(&[
                ("SLURM_ARRAY_TASK_ID", "3"),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
                ("SLURM_ARRAY_TASK_MIN", "1")
            ]))
            .unwrap(),
            Some(Shard { index: 2, count: 4 })
        );
        assert!(
            Shard::from_slurm(env(&[
                ("SLURM_ARRAY_TASK_ID", "9"),
                ("SLURM_ARRAY_TASK_COUNT", "4")
            ]))
            .is_err()
        );
    }
}
