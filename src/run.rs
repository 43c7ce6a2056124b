//! Running a scenario into an output directory (new, resumed, or an
//! ensemble's realization); the simulation itself is [`crate::simulation`],
//! the files of the directory [`crate::output::rundir`].
//!
//! A run directory holds `events.rlog` (the binary log, the source of truth),
//! `scenario.toml` (fully resolved), `avalanches.csv` (one row per tick with
//! ruptures) and `summary.json`. A directory that exists is never silently
//! overwritten.

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::kernel::log::{LogWriter, read_log};
use crate::kernel::{EndReason, RunEnd};
use crate::output::rundir::{
    DirLock, ResumeError, RunDirError, RunFiles, RunFilesSpec, RunTarget, SINK_STATE_FILE,
    SinkState, unexpected_entry, write_series,
};
use crate::scenario::Scenario;
use crate::simulation::{RunError, Simulation};

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |source| RunError::io(path, source)
}

/// How to run into a directory.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Output directory; `runs/<name>` when `None`.
    pub out: Option<PathBuf>,
    /// Replace an existing run directory.
    pub force: bool,
    /// Show progress (a bar on a terminal, periodic lines otherwise).
    pub progress: bool,
    /// Skip figures and field stations (PNG, VTU): the log, the CSV files and
    /// the summary are still written. Ensembles use it.
    pub lean: bool,
    /// What the scenario may exceed (`--allow-large`, `--allow-long`); a
    /// resumed run's logged scenario is checked like a new one.
    pub allow: crate::resources::Allowances,
}

/// `summary.json` of a run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Solver (model) name.
    pub solver: String,
    /// Seed.
    pub seed: u64,
    /// Ticks processed.
    pub ticks: u64,
    /// Ticks with at least one rupture.
    pub avalanches: u64,
    /// Rupture events.
    pub events: u64,
    /// Largest avalanche.
    pub max_avalanche: u64,
    /// Wall-clock seconds of the run (not part of the log).
    pub wall_seconds: f64,
    /// `completed` or `failed`.
    pub status: String,
    /// Why the run stopped (`collapse`, `schedule_end`, `no_threshold`, `error`).
    pub end_reason: String,
    /// The error message when `status` is `failed`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Final state digest (hex).
    pub final_digest: String,
    /// FNV-1a hash of the resolved scenario (hex).
    pub scenario_hash: String,
    /// Size of events.rlog in bytes.
    pub log_bytes: u64,
    /// FNV-1a hash (hex) of avalanches.csv as written (checked on ensemble resume).
    #[serde(default)]
    pub avalanches_fnv64: String,
    /// The output directory.
    pub out_dir: String,
    /// rupture version.
    pub crate_version: String,
}

impl std::fmt::Display for Summary {
    /// What `rupture run` prints: the totals, the end and the output directory.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{}: {} ticks, {} avalanches, {} events (largest {}), end: {}, {:.2} s",
            self.scenario,
            self.ticks,
            self.avalanches,
            self.events,
            self.max_avalanche,
            self.end_reason,
            self.wall_seconds
        )?;
        write!(f, "output: {}", self.out_dir)
    }
}

/// The output directory a run of `scenario` uses.
pub fn output_dir(scenario: &Scenario, opts: &RunOptions) -> PathBuf {
    opts.out
        .clone()
        .unwrap_or_else(|| Path::new("runs").join(&scenario.scenario.name))
}

/// Run `scenario` into its output directory. A run that the kernel stops on
/// an error still writes a complete log and a summary with `status = failed`.
///
/// This is the whole of `rupture run`: a [`RunDir`] around
/// [`Simulation::run_logged`].
pub fn run_to_dir(scenario: Scenario, opts: &RunOptions) -> Result<Summary, RunError> {
    let mut sim = Simulation::new(scenario)?;
    let mut dir = RunDir::create(&sim, opts)?;
    let end = sim.run_logged(&mut dir.log, &mut dir.files)?;
    dir.finish(&sim, end)
}

/// Continue the run that a killed `rupture run` left in `dir`: see
/// [`RunDir::resume`].
pub fn resume_dir(dir: &Path, opts: &RunOptions) -> Result<Summary, RunError> {
    let (mut sim, mut run) = RunDir::resume(dir, opts)?;
    let end = sim.run_logged(&mut run.log, &mut run.files)?;
    run.finish(&sim, end)
}

/// Run `scenario` into a directory the caller has locked (and emptied but
/// for the lock file): an ensemble's realization.
pub fn run_in_locked_dir(
    scenario: Scenario,
    lock: DirLock,
    opts: &RunOptions,
) -> Result<Summary, RunError> {
    let mut sim = Simulation::new(scenario)?;
    let target = RunTarget::locked(lock);
    let log_path = target.work.join("events.rlog");
    let log = LogWriter::create(&log_path).map_err(io_err(&log_path))?;
    let dir = target.dir.clone();
    let mut dir = RunDir::open(&sim, target, dir, log, opts)?;
    let end = sim.run_logged(&mut dir.log, &mut dir.files)?;
    dir.finish(&sim, end)
}

/// A run directory while a run writes it: the lock (and under `--force` the
/// replacement being written beside the old run), the open event log and the
/// other outputs. A run is [`RunDir::create`] (or [`RunDir::resume`]), then
/// [`Simulation::run_logged`] into [`RunDir::log`] and [`RunDir::files`],
/// then [`RunDir::finish`]. Dropped without `finish`, a `--force` run leaves
/// the old run in place.
pub struct RunDir {
    target: RunTarget,
    dir: PathBuf,
    /// The event log being written.
    pub log: LogWriter,
    /// The CSV, station and progress outputs, fed tick by tick.
    pub files: RunFiles,
    started: Instant,
    lean: bool,
}

impl RunDir {
    /// Claim the output directory of `sim`'s scenario for a new run (see
    /// [`RunTarget::prepare`]), write its resolved `scenario.toml` and open
    /// its outputs.
    pub fn create(sim: &Simulation, opts: &RunOptions) -> Result<Self, RunError> {
        let dir = output_dir(&sim.scenario, opts);
        let target = RunTarget::prepare(&dir, opts.force)?;
        let log_path = target.work.join("events.rlog");
        let log = LogWriter::create(&log_path).map_err(io_err(&log_path))?;
        Self::open(sim, target, dir, log, opts)
    }

    /// Reopen the run that a killed `rupture run` left in `dir` (no
    /// summary.json; events.rlog readable up to its last complete frame),
    /// with its simulation rebuilt from the log's header and disorder. The
    /// run then re-simulates: every frame the log holds must be reproduced
    /// byte for byte, the rest is appended, and every other output is
    /// written anew, so the directory ends as an uninterrupted run of the
    /// same scenario and seed would leave it.
    pub fn resume(dir: &Path, opts: &RunOptions) -> Result<(Simulation, Self), RunError> {
        if !dir.is_dir() {
            return Err(RunDirError::NotADirectory {
                path: dir.to_path_buf(),
            }
            .into());
        }
        let lock = DirLock::acquire(dir)?;
        if dir.join("summary.json").exists() {
            return Err(RunError::Resume(ResumeError::Complete(
                dir.display().to_string(),
            )));
        }
        let log_path = dir.join("events.rlog");
        let contents = match read_log(&log_path) {
            Ok(c) => Some(c),
            // Killed while writing its first frames: nothing was simulated yet,
            // and the resolved scenario.toml (written first) starts it afresh.
            Err(e) if header_cut_short(&log_path, &e) => None,
            Err(e) => return Err(ResumeError::from(e).into()),
        };
        if let Some(e) = unexpected_entry(dir)? {
            return Err(RunDirError::NotARunDir {
                path: dir.to_path_buf(),
                why: format!("it contains {}, which rupture does not write", e.display()),
            }
            .into());
        }
        let mut sim = match &contents {
            Some(c) => Simulation::from_log(c, opts.allow).map_err(|e| ResumeError::Header {
                path: log_path.display().to_string(),
                message: e.to_string(),
            })?,
            None => {
                let path = dir.join("scenario.toml");
                let text = std::fs::read_to_string(&path).map_err(io_err(&path))?;
                Simulation::new(Scenario::from_toml(&text, &path.display().to_string())?)?
            }
        };
        // The checkpoint to restart from: the last one in the log whose
        // outputs' state was saved too (when the outputs observe fields).
        let observes = !sim.scenario.stations().is_empty()
            || sim.handler.drop_watch().is_some_and(|w| w.count > 0);
        let sinks = SinkState::read(dir);
        let checkpoint = contents.as_ref().and_then(|c| {
            c.checkpoints
                .iter()
                .rev()
                .find(|cp| !observes || sinks.as_ref().is_some_and(|s| s.tick == cp.tick()))
        });
        if let Some(cp) = checkpoint {
            sim.restore(cp).map_err(|source| ResumeError::Checkpoint {
                path: log_path.display().to_string(),
                tick: cp.tick(),
                source,
            })?;
        }
        let from = checkpoint.map_or(0, |cp| cp.tick());
        let sinks = sinks.filter(|s| checkpoint.is_some() && s.tick == from);
        clear_for_resume(dir, sinks.as_ref())?;
        let log = match &contents {
            Some(c) => {
                tracing::info!(
                    from_tick = from,
                    resimulated = c.ticks.len() as u64 - from,
                    "resuming {}: re-simulating the {} logged ticks after tick {from}, then appending",
                    dir.display(),
                    c.ticks.len() as u64 - from
                );
                LogWriter::resume_after(&log_path, c, from).map_err(io_err(&log_path))?
            }
            None => {
                std::fs::remove_file(&log_path).map_err(io_err(&log_path))?;
                LogWriter::create(&log_path).map_err(io_err(&log_path))?
            }
        };
        let mut run = Self::open(&sim, RunTarget::locked(lock), dir.to_path_buf(), log, opts)?;
        if let Some(c) = &contents {
            run.files
                .resume_from(&c.ticks[..from as usize], sinks)
                .map_err(|e| RunError::io(dir, std::io::Error::other(e.to_string())))?;
        }
        Ok((sim, run))
    }

    /// Write `scenario.toml` into the target and open the other outputs;
    /// `dir` is the output directory as the user named it.
    fn open(
        sim: &Simulation,
        target: RunTarget,
        dir: PathBuf,
        log: LogWriter,
        opts: &RunOptions,
    ) -> Result<Self, RunError> {
        let started = Instant::now();
        let work = &target.work;
        crate::output::fs::write_atomic(&work.join("scenario.toml"), sim.scenario_toml.as_bytes())?;
        let files = RunFiles::create(
            work,
            RunFilesSpec {
                model: sim.handler.model().to_string(),
                observable_names: sim.handler.observable_names(),
                progress: opts.progress,
                planned_ticks: sim.scenario.drive().planned_ticks(),
                series: sim.handler.series_name().is_some(),
                stations: if opts.lean {
                    Vec::new()
                } else {
                    sim.scenario.stations()
                },
                drop_maps: !opts.lean,
            },
        )?;
        Ok(Self {
            target,
            dir,
            log,
            files,
            started,
            lean: opts.lean,
        })
    }

    /// Close the outputs after the run ended with `end`: the series and
    /// figures, `summary.json`, and under `--force` the swap of the new run
    /// into place.
    pub fn finish(self, sim: &Simulation, end: RunEnd) -> Result<Summary, RunError> {
        let Self {
            target,
            dir,
            log,
            files,
            started,
            lean,
        } = self;
        let work = &target.work;
        let log_path = log.path().to_path_buf();
        let totals = files.finish(sim.handler.as_ref(), !lean)?;
        let log_bytes = log.finish().map_err(io_err(&log_path))?;
        if let (Some(name), Some(rows)) = (sim.handler.series_name(), &totals.series) {
            write_series_and_figures(work, name, sim, rows, &totals.sizes, !lean)?;
        }

        let (status, error) = match &end.reason {
            EndReason::Error(m) => ("failed", Some(m.clone())),
            _ => ("completed", None),
        };
        let header = sim.header();
        let summary = Summary {
            scenario: sim.scenario.scenario.name.clone(),
            solver: header.model.clone(),
            seed: header.seed,
            ticks: end.ticks,
            avalanches: end.avalanches,
            events: end.events,
            max_avalanche: totals.max_avalanche,
            wall_seconds: started.elapsed().as_secs_f64(),
            status: status.into(),
            end_reason: end.reason.name().into(),
            error,
            final_digest: format!("{:016x}", end.final_digest),
            scenario_hash: format!("{:016x}", header.scenario_hash),
            log_bytes,
            avalanches_fnv64: totals.avalanches_fnv64,
            out_dir: dir.display().to_string(),
            crate_version: header.crate_version,
        };
        let json = serde_json::to_string_pretty(&summary).unwrap_or_default() + "\n";
        crate::output::fs::write_atomic(&work.join("summary.json"), json.as_bytes())?;
        target.commit()?;
        Ok(summary)
    }
}

/// True when `err` says the log ends inside its preamble, header or
/// disorder frame (a kill right after the start), not that it is corrupt.
/// Remove what a resume writes anew: everything but the log, the lock and,
/// when the run restarts from a checkpoint with the outputs' state `sinks`,
/// the field stations written before it (and `profiles.csv` cut to its
/// length then), which the re-simulation does not write again.
fn clear_for_resume(dir: &Path, sinks: Option<&SinkState>) -> Result<(), RunError> {
    let kept_station = |name: &str| -> bool {
        let Some(s) = sinks else { return false };
        // `<stem>_NNN.<ext>` of a station before the checkpoint, and the collections.
        if name == "stations.pvd" || name == "flow.pvd" {
            return true;
        }
        let stem = name.split('.').next().unwrap_or("");
        stem.rsplit_once('_')
            .filter(|(base, _)| !base.starts_with("drop"))
            .and_then(|(_, k)| k.parse::<usize>().ok())
            .is_some_and(|k| k < s.next_station_file())
    };
    for entry in std::fs::read_dir(dir).map_err(io_err(dir))? {
        let entry = entry.map_err(io_err(dir))?;
        let name = entry.file_name();
        let name = name.to_string_lossy();
        // The column sidecar of a kept profiles.csv is written with its first line.
        let kept_profiles = sinks.is_some_and(|s| s.profiles_bytes() > 0);
        if name == "events.rlog"
            || name == crate::output::rundir::LOCK_FILE
            || name == SINK_STATE_FILE
            || (kept_profiles && name == "profiles.columns.json")
        {
            continue;
        }
        let path = entry.path();
        if entry.file_type().map_err(io_err(&path))?.is_dir() {
            if sinks.is_some() && (name == "fields" || name == "maps") {
                for e in std::fs::read_dir(&path).map_err(io_err(&path))? {
                    let e = e.map_err(io_err(&path))?;
                    if !kept_station(&e.file_name().to_string_lossy()) {
                        let p = e.path();
                        std::fs::remove_file(&p).map_err(io_err(&p))?;
                    }
                }
                continue;
            }
            std::fs::remove_dir_all(&path).map_err(io_err(&path))?;
        } else if let (Some(s), "profiles.csv") = (sinks, &*name) {
            let f = std::fs::OpenOptions::new()
                .write(true)
                .open(&path)
                .map_err(io_err(&path))?;
            f.set_len(s.profiles_bytes()).map_err(io_err(&path))?;
            if s.profiles_bytes() == 0 {
                std::fs::remove_file(&path).map_err(io_err(&path))?;
            }
        } else {
            std::fs::remove_file(&path).map_err(io_err(&path))?;
        }
    }
    Ok(())
}

fn header_cut_short(path: &Path, err: &crate::kernel::log::LogError) -> bool {
    use crate::kernel::log::{LogError, MAGIC};
    match err {
        LogError::NotALog { .. } => std::fs::read(path).is_ok_and(|b| MAGIC.starts_with(&b)),
        LogError::Header { damage, .. } => {
            damage.what.starts_with("truncated") || damage.what.contains("ends before")
        }
        _ => false,
    }
}

/// Write the per-tick series (`<name>.csv`) with the observables of the
/// no-damage twin (run here) when the scenario has one, and the model's
/// figures of it when `figures` is true.
fn write_series_and_figures(
    dir: &Path,
    name: &str,
    sim: &Simulation,
    rows: &[crate::output::rundir::SeriesRow],
    sizes: &[(u64, u64)],
    figures: bool,
) -> Result<(), RunError> {
    let names = sim.handler.observable_names();
    let twin = match sim.scenario.reference_twin() {
        None => None,
        Some(t) => {
            let mut twin = Simulation::new(t)?;
            let mut ticks: Vec<crate::kernel::TickRecord> = Vec::new();
            twin.run(&mut ticks)?;
            Some(
                ticks
                    .into_iter()
                    .map(|r| (r.time, r.load, r.observables))
                    .collect::<Vec<_>>(),
            )
        }
    };
    let table = sim.handler.series_table();
    match &table {
        Some(t) => crate::output::rundir::write_series_table(dir, sim.handler.model(), name, t)?,
        None => {
            let full = sim.handler.series_with_tick_and_load();
            write_series(
                dir,
                sim.handler.model(),
                name,
                &names,
                full,
                rows,
                twin.as_deref(),
            )?;
        }
    }
    for (extra, t) in sim.handler.extra_tables() {
        crate::output::rundir::write_series_table(dir, sim.handler.model(), extra, &t)?;
    }
    if !figures {
        return Ok(());
    }
    let series = crate::solvers::SeriesFigures {
        names: &names,
        rows,
        reference: twin.as_deref(),
        sizes,
        table: table.as_ref(),
    };
    if let Err(e) =
        sim.scenario
            .solver
            .as_solver()
            .write_figures(dir, &sim.scenario.scenario.name, series)
    {
        tracing::warn!("figures not written: {e}");
    }
    Ok(())
}
