//! Run directories: what counts as one, the files rupture writes into it, the
//! lock that keeps a second process out, and the replacement of an old run.
//!
//! Contract (docs/outputs.md):
//!
//! 1. A directory is a **run directory** when its `summary.json` parses as a
//!    rupture summary *and* its `events.rlog` starts with the log magic.
//! 2. An existing output directory is never written into without `--force`.
//!    With `--force` it is replaced only when it is a run directory whose
//!    every entry is a file rupture writes ([`is_rupture_file`]); otherwise
//!    nothing is touched and the error names the first unexpected entry.
//! 3. A replacement run is written into the sibling `.NAME.rupture-new` and
//!    swapped in by two renames once it is complete, so a failed or killed
//!    `--force` run leaves the old run whole.
//! 4. Every process writing a run directory (or an ensemble's realization, or
//!    its merge) holds an exclusive advisory lock (`flock`) on the file
//!    [`LOCK_FILE`] inside it, which holds its PID. A second process gets
//!    [`RunDirError::InUse`] naming that PID. The lock is released when the
//!    process ends, however it ends; the file stays.
//!
//! While a run runs, [`RunFiles`] writes its avalanche table, keeps its
//! per-tick series, writes its field stations and shows progress;
//! [`write_series`] writes the series once the run is over.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{IsTerminal, Read, Seek, Write};
use std::path::{Component, Path, PathBuf};
use std::time::Instant;

use serde::Deserialize;

use crate::kernel::digest::Fnv64;
use crate::kernel::log::MAGIC;
use crate::kernel::scheduler::TIME_TOLERANCE;
use crate::kernel::{SinkError, TickRecord, TickSink};
use crate::output::ModelOutput;
use crate::output::columns::{self, Column};
use crate::output::drops::{DropPair, DropTracker};
use crate::output::float::{push_f64, push_u64};
use crate::output::fs::{FsError, write_atomic};

/// The lock file inside a locked directory.
pub const LOCK_FILE: &str = ".rupture.lock";

/// The output state of a run at its last checkpoint (field stations, drop
/// maps), for `run --resume`; removed when the run finishes.
pub const SINK_STATE_FILE: &str = "resume-outputs.bin";

/// Files rupture writes at the top of a run directory (by `run`, `stats`
/// and `view`). A test runs every solver and checks that it writes nothing else.
pub const RUN_FILES: &[&str] = &[
    LOCK_FILE,
    SINK_STATE_FILE,
    "events.rlog",
    "scenario.toml",
    "avalanches.csv",
    "avalanches.columns.json",
    "summary.json",
    // series and figures of the solvers
    "probes.csv",
    "probes.columns.json",
    "probes.png",
    "avalanche_sizes.png",
    "crack.csv",
    "crack.columns.json",
    "profiles.csv",
    "profiles.columns.json",
    "crack_length.png",
    "profiles.png",
    "front_speed.csv",
    "front_speed.columns.json",
    "front_speed.png",
    "tip.csv",
    "tip.columns.json",
    "crack_path.csv",
    "crack_path.columns.json",
    "crack_path.png",
    "cmod.png",
    "mouth_pressure.png",
    "fig5.png",
    "spectrum.csv",
    "spectrum.columns.json",
    "spectrum.png",
    "drops.csv",
    "drops.columns.json",
    // `rupture stats`
    "stats.json",
    "size_distribution.png",
    "size_ccdf.png",
    "duration_ccdf.png",
    "waiting_ccdf.png",
    // `rupture view`
    "view.html",
    // `rupture export` at the names the README gives
    "events.parquet",
    "ticks.parquet",
    "events.csv",
    "ticks.csv",
    "events.columns.json",
    "ticks.columns.json",
];

/// Subdirectories of a run directory and the files rupture writes in them.
const RUN_SUBDIRS: &[&str] = &["fields", "maps"];

/// True when `name` is a file rupture writes in the run subdirectory `sub`:
/// `fields/station_NNN.vtu`, `fields/stations.pvd`, `maps/NAME_NNN.png`.
fn is_subdir_file(sub: &str, name: &str) -> bool {
    let numbered = |stem: &str, prefix: &str| {
        stem.strip_prefix(prefix)
            .is_some_and(|n| !n.is_empty() && n.bytes().all(|c| c.is_ascii_digit()))
    };
    match sub {
        "fields" => {
            name == "stations.pvd"
                || name == "flow.pvd"
                || name.strip_suffix(".vtu").is_some_and(|stem| {
                    numbered(stem, "station_")
                        || numbered(stem, "flow_")
                        || numbered(stem, "crack_")
                })
        }
        "maps" => name.strip_suffix(".png").is_some_and(|stem| {
            stem.rsplit_once('_').is_some_and(|(what, n)| {
                !what.is_empty()
                    && what.bytes().all(|c| c.is_ascii_alphanumeric() || c == b'_')
                    && numbered(n, "")
            })
        }),
        _ => false,
    }
}

/// What can go wrong preparing or locking an output directory.
#[derive(Debug, thiserror::Error)]
pub enum RunDirError {
    /// The output directory exists and `--force` was not given.
    #[error("{path}: the output directory exists; pass --force to replace it, or --out DIR")]
    Exists {
        /// The directory.
        path: PathBuf,
    },
    /// `--force` on a directory that is not a rupture run directory.
    #[error("{path}: not a rupture run directory: {why}; nothing was removed")]
    NotARunDir {
        /// The directory.
        path: PathBuf,
        /// What makes it not one (the unexpected entry, the missing file).
        why: String,
    },
    /// The path exists and is not a directory.
    #[error("{path}: exists and is not a directory")]
    NotADirectory {
        /// The path.
        path: PathBuf,
    },
    /// Another process holds the directory's lock.
    #[error(
        "{path}: in use by {holder} (its lock {LOCK_FILE} is held); wait for it or choose another --out"
    )]
    InUse {
        /// The directory.
        path: PathBuf,
        /// "process N", or "another process" when its PID is unreadable.
        holder: String,
    },
    /// The output directory cannot be created (bad --out).
    #[error("{path}: cannot create the output directory: {source}")]
    Create {
        /// The directory.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Any other I/O error.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

impl RunDirError {
    /// Exit status: 2 (bad input) except for I/O errors while writing (1).
    pub fn exit_code(&self) -> u8 {
        match self {
            RunDirError::Io { .. } => 1,
            _ => 2,
        }
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> RunDirError + '_ {
    move |source| RunDirError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// True when `rel` (relative to a run directory) names a file rupture writes
/// there, or a temporary file of an atomic write of one.
pub fn is_rupture_file(rel: &Path) -> bool {
    let parts: Vec<&str> = rel
        .components()
        .map(|c| match c {
            Component::Normal(s) => s.to_str().unwrap_or("\u{0}"),
            _ => "\u{0}",
        })
        .collect();
    // `<name>.<pid>.tmp`, `<name>.<pid>.tmp.png` (output::fs), `<name>.tmp`
    // or `<stem>.tmp` (older writers).
    let strip_tmp = |name: &str| -> String {
        if let Some(base) = name
            .strip_suffix(".tmp")
            .or_else(|| name.strip_suffix(".tmp.png"))
        {
            if let Some((b, pid)) = base.rsplit_once('.')
                && !pid.is_empty()
                && pid.bytes().all(|c| c.is_ascii_digit())
            {
                return b.to_string();
            }
            return base.to_string();
        }
        name.to_string()
    };
    match parts.as_slice() {
        [name] => {
            let base = strip_tmp(name);
            let tmp = base != *name;
            RUN_FILES
                .iter()
                .any(|f| *f == base || tmp && Path::new(f).with_extension("") == Path::new(&base))
        }
        [sub, name] => is_subdir_file(sub, &strip_tmp(name)),
        _ => false,
    }
}

/// The first entry of `dir` (recursively) that rupture does not write, if any.
pub fn unexpected_entry(dir: &Path) -> Result<Option<PathBuf>, RunDirError> {
    fn walk(root: &Path, rel: &Path, out: &mut Option<PathBuf>) -> Result<(), RunDirError> {
        let here = root.join(rel);
        let mut entries: Vec<_> = std::fs::read_dir(&here)
            .map_err(io(&here))?
            .collect::<Result<_, _>>()
            .map_err(io(&here))?;
        entries.sort_by_key(|e| e.file_name());
        for e in entries {
            let r = rel.join(e.file_name());
            let ty = e.file_type().map_err(io(&e.path()))?;
            let is_sub = rel.as_os_str().is_empty()
                && RUN_SUBDIRS
                    .iter()
                    .any(|d| e.file_name().to_str() == Some(*d));
            if ty.is_dir() && is_sub {
                walk(root, &r, out)?;
            } else if ty.is_dir() || ty.is_symlink() || !is_rupture_file(&r) {
                *out = Some(r);
            }
            if out.is_some() {
                return Ok(());
            }
        }
        Ok(())
    }
    let mut out = None;
    walk(dir, Path::new(""), &mut out)?;
    Ok(out)
}

/// The fields of `summary.json` every rupture summary has.
#[derive(Deserialize)]
#[allow(dead_code)]
struct SummaryFields {
    scenario: String,
    solver: String,
    seed: u64,
    status: String,
    final_digest: String,
    crate_version: String,
}

/// Why `dir` is not a run directory that `--force` may replace, or None when it is one.
pub fn not_a_run_dir(dir: &Path) -> Result<Option<String>, RunDirError> {
    let summary = dir.join("summary.json");
    match std::fs::read_to_string(&summary) {
        Err(_) => {
            return Ok(Some(
                "it has no readable summary.json (an unfinished run is continued with `rupture run --resume DIR`, not replaced)".into(),
            ));
        }
        Ok(text) => {
            if serde_json::from_str::<SummaryFields>(&text).is_err() {
                return Ok(Some("its summary.json is not a rupture summary".into()));
            }
        }
    }
    let mut magic = [0u8; 8];
    let log = dir.join("events.rlog");
    let ok = File::open(&log).and_then(|mut f| f.read_exact(&mut magic));
    if ok.is_err() || &magic != MAGIC {
        return Ok(Some(
            "its events.rlog is missing or is not a rupture event log".into(),
        ));
    }
    Ok(unexpected_entry(dir)?.map(|e| format!("it contains {}", e.display())))
}

/// An exclusive advisory lock on a directory, held until dropped or the process ends.
#[derive(Debug)]
pub struct DirLock {
    _file: File,
    dir: PathBuf,
}

impl DirLock {
    /// Lock `dir` (which must exist) through `dir/.rupture.lock`, writing our
    /// PID into it; [`RunDirError::InUse`] when another process holds it.
    pub fn acquire(dir: &Path) -> Result<Self, RunDirError> {
        Self::take(dir, false)
    }

    /// Lock `dir` through `dir/.rupture.lock`, waiting while another process
    /// holds it (for short critical sections such as an ensemble's merge).
    pub fn wait(dir: &Path) -> Result<Self, RunDirError> {
        Self::take(dir, true)
    }

    fn take(dir: &Path, wait: bool) -> Result<Self, RunDirError> {
        let path = dir.join(LOCK_FILE);
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(io(&path))?;
        let locked = if wait {
            file.lock().map_err(TryLockError::Error)
        } else {
            file.try_lock()
        };
        match locked {
            Ok(()) => {
                file.set_len(0).map_err(io(&path))?;
                file.rewind().map_err(io(&path))?;
                writeln!(file, "{}", std::process::id()).map_err(io(&path))?;
                Ok(Self {
                    _file: file,
                    dir: dir.to_path_buf(),
                })
            }
            Err(TryLockError::WouldBlock) => {
                let mut text = String::new();
                let _ = file.read_to_string(&mut text);
                let holder = match text.trim().parse::<u32>() {
                    Ok(pid) => format!("process {pid}"),
                    Err(_) => "another process".into(),
                };
                Err(RunDirError::InUse {
                    path: dir.to_path_buf(),
                    holder,
                })
            }
            Err(TryLockError::Error(e)) => Err(io(&path)(e)),
        }
    }

    /// The locked directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }
}

/// Create `dir` (and its parents) as a new output directory.
fn create_output_dir(dir: &Path) -> Result<(), RunDirError> {
    std::fs::create_dir_all(dir).map_err(|source| RunDirError::Create {
        path: dir.to_path_buf(),
        source,
    })
}

/// Remove a directory that [`not_a_run_dir`] or [`unexpected_entry`] cleared.
fn remove_cleared(dir: &Path) -> Result<(), RunDirError> {
    std::fs::remove_dir_all(dir).map_err(io(dir))
}

/// Where a run writes, locked, and how it becomes the output directory.
#[derive(Debug)]
pub struct RunTarget {
    /// The output directory the user named.
    pub dir: PathBuf,
    /// Where the files are written: `dir`, or its sibling `.NAME.rupture-new`.
    pub work: PathBuf,
    swap: bool,
    _locks: Vec<DirLock>,
}

impl RunTarget {
    /// Claim `dir` for a new run: create and lock it, or with `force` check
    /// and lock the old run there and prepare its replacement beside it.
    pub fn prepare(dir: &Path, force: bool) -> Result<Self, RunDirError> {
        if !dir.exists() && !dir.is_symlink() {
            create_output_dir(dir)?;
            let lock = DirLock::acquire(dir)?;
            // A second process may have created it at the same moment and
            // written into it before we locked: then it is not ours.
            if let Some(e) = unexpected_entry(dir)?
                && e != Path::new(LOCK_FILE)
            {
                return Err(RunDirError::Exists {
                    path: dir.to_path_buf(),
                });
            }
            return Ok(Self {
                dir: dir.to_path_buf(),
                work: dir.to_path_buf(),
                swap: false,
                _locks: vec![lock],
            });
        }
        if !dir.is_dir() {
            return Err(RunDirError::NotADirectory {
                path: dir.to_path_buf(),
            });
        }
        if !force {
            return Err(RunDirError::Exists {
                path: dir.to_path_buf(),
            });
        }
        // A directory that another process is writing says so first (its
        // lock file exists; opening it creates nothing).
        let held = if dir.join(LOCK_FILE).is_file() {
            Some(DirLock::acquire(dir)?)
        } else {
            None
        };
        let empty = std::fs::read_dir(dir).map_err(io(dir))?.next().is_none();
        if !empty && let Some(why) = not_a_run_dir(dir)? {
            return Err(RunDirError::NotARunDir {
                path: dir.to_path_buf(),
                why,
            });
        }
        let lock = match held {
            Some(l) => l,
            None => DirLock::acquire(dir)?,
        };
        if empty {
            return Ok(Self {
                dir: dir.to_path_buf(),
                work: dir.to_path_buf(),
                swap: false,
                _locks: vec![lock],
            });
        }
        // Under the lock: nothing has changed since the check.
        if let Some(why) = not_a_run_dir(dir)? {
            return Err(RunDirError::NotARunDir {
                path: dir.to_path_buf(),
                why,
            });
        }
        let real = std::fs::canonicalize(dir).map_err(io(dir))?;
        let work = sibling(&real, "rupture-new")?;
        if work.exists() {
            // Left by a killed `--force` run: remove it if it holds only our files.
            if let Some(e) = unexpected_entry(&work)? {
                return Err(RunDirError::NotARunDir {
                    path: work.clone(),
                    why: format!(
                        "it contains {} (left by an interrupted --force run? remove it by hand)",
                        e.display()
                    ),
                });
            }
            remove_cleared(&work)?;
        }
        create_output_dir(&work)?;
        let new_lock = DirLock::acquire(&work)?;
        Ok(Self {
            dir: real,
            work,
            swap: true,
            _locks: vec![lock, new_lock],
        })
    }

    /// Write into `lock`'s directory as it is (an ensemble's realization,
    /// which its caller has locked and cleared).
    pub fn locked(lock: DirLock) -> Self {
        Self {
            dir: lock.dir.clone(),
            work: lock.dir.clone(),
            swap: false,
            _locks: vec![lock],
        }
    }

    /// Make the finished run the output directory (a replacement swaps the
    /// new directory in and removes the old run).
    pub fn commit(self) -> Result<(), RunDirError> {
        if !self.swap {
            return Ok(());
        }
        let old = sibling(&self.dir, "rupture-old")?;
        if old.exists() {
            if let Some(e) = unexpected_entry(&old)? {
                return Err(RunDirError::NotARunDir {
                    path: old.clone(),
                    why: format!("it contains {}", e.display()),
                });
            }
            remove_cleared(&old)?;
        }
        std::fs::rename(&self.dir, &old).map_err(io(&self.dir))?;
        if let Err(e) = std::fs::rename(&self.work, &self.dir) {
            // Put the old run back: nothing is lost.
            let _ = std::fs::rename(&old, &self.dir);
            return Err(io(&self.work)(e));
        }
        remove_cleared(&old)
    }
}

/// The hidden sibling `.NAME.<tag>` of `dir`.
fn sibling(dir: &Path, tag: &str) -> Result<PathBuf, RunDirError> {
    let name = dir.file_name().ok_or_else(|| RunDirError::NotADirectory {
        path: dir.to_path_buf(),
    })?;
    let mut n = std::ffi::OsString::from(".");
    n.push(name);
    n.push(".");
    n.push(tag);
    Ok(dir.with_file_name(n))
}

/// What `run --resume` may refuse.
#[derive(Debug, thiserror::Error)]
pub enum ResumeError {
    /// The directory holds a finished run.
    #[error("{0}: the run is complete (its summary.json is there); nothing to resume")]
    Complete(String),
    /// The log cannot be read at all.
    #[error(transparent)]
    Log(#[from] crate::kernel::log::LogError),
    /// The log's scenario cannot be rebuilt by this rupture.
    #[error("{path}: cannot rebuild the run from its log header: {message}")]
    Header {
        /// The log.
        path: String,
        /// Why.
        message: String,
    },
    /// The log's last checkpoint cannot restore the model.
    #[error("{path}: cannot resume from the checkpoint after tick {tick}: {source}")]
    Checkpoint {
        /// The log.
        path: String,
        /// The checkpoint's tick.
        tick: u64,
        /// Why.
        source: crate::kernel::StateError,
    },
}

/// One row of a per-tick series: time, load, observables.
pub type SeriesRow = (f64, f64, Vec<f64>);

/// The files a run writes while it runs, as a [`TickSink`]: `avalanches.csv`
/// (whole lines only, so a killed run leaves no half-written row), the rows
/// of the per-tick series, the field stations, and the progress display.
pub struct RunFiles {
    csv: File,
    /// Whole CSV lines not yet appended to the file.
    pending: Vec<u8>,
    /// FNV-1a of the CSV bytes so far (pending lines included: each line is
    /// hashed as it is made, where its serial multiplications overlap with
    /// the rest of the tick instead of running alone at the flush).
    csv_hash: Fnv64,
    csv_path: PathBuf,
    avalanche: u64,
    max_avalanche: u64,
    progress: Progress,
    /// Per-tick rows when the model has a series.
    series: Option<Vec<SeriesRow>>,
    /// (tick, size) of every avalanche, for the figures of series runs.
    sizes: Vec<(u64, u64)>,
    /// Field output at time stations.
    stations: Stations,
    /// Simulation time of the last tick.
    last_time: f64,
    /// The largest drops of the model's watched observable and their maps.
    drops: DropState,
    /// Names of the observables.
    observable_names: Vec<String>,
    /// Events of the tick in progress handed over before its record.
    streamed_events: u64,
}

/// What a checkpoint of the run's outputs holds beyond what the logged tick
/// records give: the field stations written and the drop tracker, which
/// look at the model's fields (`SINK_STATE_FILE`, bincode).
#[derive(serde::Serialize, serde::Deserialize)]
pub struct SinkState {
    /// The checkpoint's tick.
    pub tick: u64,
    next_station: usize,
    written: Vec<(f64, Vec<String>)>,
    flow_written: Vec<(f64, String)>,
    profile_times: Vec<f64>,
    /// Bytes of `profiles.csv` at the checkpoint.
    profiles_bytes: u64,
    drops: DropState,
}

impl SinkState {
    /// Read the state file of `dir`, if there is a whole one.
    pub fn read(dir: &Path) -> Option<SinkState> {
        let bytes = std::fs::read(dir.join(SINK_STATE_FILE)).ok()?;
        bincode::serde::decode_from_slice(&bytes, bincode::config::standard())
            .ok()
            .map(|(s, _)| s)
    }

    /// Index of the first station not written at the checkpoint.
    pub fn next_station_file(&self) -> usize {
        self.written.len().max(self.profile_times.len())
    }

    /// Bytes of `profiles.csv` at the checkpoint.
    pub fn profiles_bytes(&self) -> u64 {
        self.profiles_bytes
    }
}

/// Whether a run maps its largest drops.
#[derive(serde::Serialize, serde::Deserialize)]
enum DropState {
    /// No drop maps (a lean run, or a model that watches nothing).
    Off,
    /// Not yet asked the model (at the first tick).
    Pending,
    /// Watching observable `.0`.
    On(usize, Box<DropTracker>),
}

/// How [`RunFiles`] writes a run.
#[derive(Debug, Clone)]
pub struct RunFilesSpec {
    /// The model (`lattice`, `beam`, …), whose unit system the CSV sidecars name.
    pub model: String,
    /// Names of the observables (the CSV columns after the avalanche columns).
    pub observable_names: Vec<String>,
    /// Show progress (a bar on a terminal, periodic lines otherwise).
    pub progress: bool,
    /// Ticks the drive plans, for the progress bar.
    pub planned_ticks: Option<u64>,
    /// Keep the per-tick series rows.
    pub series: bool,
    /// Times of the field stations (none for a lean run).
    pub stations: Vec<f64>,
    /// Map the model's largest drops ([`ModelOutput::drop_watch`]; off for a lean run).
    pub drop_maps: bool,
}

/// What [`RunFiles::finish`] leaves for the summary.
#[derive(Debug, Clone)]
pub struct RunTotals {
    /// Largest avalanche.
    pub max_avalanche: u64,
    /// FNV-1a hash (hex) of avalanches.csv as written.
    pub avalanches_fnv64: String,
    /// The per-tick series rows, when kept.
    pub series: Option<Vec<SeriesRow>>,
    /// (tick, size) of every avalanche of a series run.
    pub sizes: Vec<(u64, u64)>,
}

impl RunFiles {
    /// Create `avalanches.csv` with its header and its sidecar
    /// `avalanches.columns.json` (the units) in `work`.
    pub fn create(work: &Path, spec: RunFilesSpec) -> Result<Self, FsError> {
        let csv_path = work.join("avalanches.csv");
        columns::write_sidecar(
            &csv_path,
            &spec.model,
            &columns::avalanche_columns(&spec.model, &spec.observable_names),
        )?;
        let mut csv = File::create(&csv_path).map_err(|e| FsError::new(&csv_path, e))?;
        let mut head = String::from("avalanche,tick,time,load,size,iterations");
        for name in &spec.observable_names {
            head.push(',');
            head.push_str(name);
        }
        head.push('\n');
        csv.write_all(head.as_bytes())
            .map_err(|e| FsError::new(&csv_path, e))?;
        Ok(Self {
            csv,
            pending: Vec::new(),
            csv_hash: {
                let mut h = Fnv64::new();
                h.bytes(head.as_bytes());
                h
            },
            csv_path,
            avalanche: 0,
            max_avalanche: 0,
            progress: Progress::new(spec.progress, spec.planned_ticks),
            series: spec.series.then(Vec::new),
            sizes: Vec::new(),
            stations: Stations {
                times: spec.stations,
                next: 0,
                dir: work.to_path_buf(),
                written: Vec::new(),
                flow_written: Vec::new(),
                profile_times: Vec::new(),
                model: spec.model,
            },
            last_time: 0.0,
            drops: if spec.drop_maps {
                DropState::Pending
            } else {
                DropState::Off
            },
            observable_names: spec.observable_names,
            streamed_events: 0,
        })
    }

    /// True when the outputs look at the model's fields during the run
    /// (stations, drop maps): a resume from a checkpoint needs their state.
    pub fn observes_fields(&self) -> bool {
        !self.stations.times.is_empty() || !matches!(self.drops, DropState::Off)
    }

    /// Continue after the checkpoint of tick `ticks.last()`: take the logged
    /// tick records up to it (the CSV rows, series and totals they give) and
    /// the stations and drops of `state` (needed when [`RunFiles::observes_fields`]).
    pub fn resume_from(
        &mut self,
        ticks: &[TickRecord],
        state: Option<SinkState>,
    ) -> Result<(), SinkError> {
        for t in ticks {
            TickSink::<dyn ModelOutput>::record_tick(self, t)?;
        }
        if let Some(s) = state {
            self.stations.next = s.next_station;
            self.stations.written = s.written;
            self.stations.flow_written = s.flow_written;
            self.stations.profile_times = s.profile_times;
            if !matches!(self.drops, DropState::Off) {
                self.drops = s.drops;
            }
        }
        Ok(())
    }

    /// End the run's files: clear the progress display, write the final
    /// state as a station (unless `final_station` is false or the last
    /// station was written at it), and append the pending CSV lines.
    pub fn finish<H: ModelOutput + ?Sized>(
        mut self,
        handler: &H,
        final_station: bool,
    ) -> Result<RunTotals, FsError> {
        self.progress.finish();
        let final_time = self.last_time;
        let last_written = self.stations.written.last().map(|w| w.0).or(self
            .stations
            .profile_times
            .last()
            .copied());
        let has_output = handler.field_snapshot().is_some() || handler.profile().is_some();
        // A model that takes its own stations wrote its end state with its last tick.
        if has_output
            && handler.tick_stations().is_none()
            && final_station
            && last_written != Some(final_time)
            && let Err(e) = self.stations.write(handler, final_time)
        {
            tracing::warn!("final fields not written: {e}");
        }
        if let DropState::On(k, tracker) = std::mem::replace(&mut self.drops, DropState::Off) {
            let name = self.observable_names.get(k).cloned().unwrap_or_default();
            if let Err(e) = write_drops(
                &self.stations.dir,
                &self.stations.model,
                handler,
                &name,
                tracker.finish(),
            ) {
                tracing::warn!("drop maps not written: {e}");
            }
        }
        self.flush_csv()?;
        let state = self.stations.dir.join(SINK_STATE_FILE);
        if state.exists() {
            std::fs::remove_file(&state).map_err(|e| FsError::new(&state, e))?;
        }
        Ok(RunTotals {
            max_avalanche: self.max_avalanche,
            avalanches_fnv64: format!("{:016x}", self.csv_hash.finish()),
            series: self.series,
            sizes: self.sizes,
        })
    }

    /// Hand the tick's watched value and map to the drop tracker.
    fn observe_drops<H: ModelOutput + ?Sized>(&mut self, r: &TickRecord, handler: &H) {
        if let DropState::Pending = self.drops {
            self.drops = match handler.drop_watch() {
                Some(w) if w.count > 0 && w.observable < r.observables.len() => {
                    DropState::On(w.observable, Box::new(DropTracker::new(w.count)))
                }
                _ => DropState::Off,
            };
        }
        if let DropState::On(k, tracker) = &mut self.drops {
            match handler.drop_map() {
                Some(map) => tracker.observe(r.tick, r.time, r.observables[*k], map),
                None => self.drops = DropState::Off,
            }
        }
    }

    /// Write the fields of every station whose time has been reached.
    fn observe_stations<H: ModelOutput + ?Sized>(
        &mut self,
        r: &TickRecord,
        handler: &H,
    ) -> Result<(), StationError> {
        let st = &mut self.stations;
        if let Some(list) = handler.tick_stations() {
            for (snap, crack) in list {
                st.write_snapshot(handler, snap.clone(), Some(crack.clone()))?;
            }
            return Ok(());
        }
        let mut due = false;
        while st.next < st.times.len()
            && r.time >= st.times[st.next] - TIME_TOLERANCE * r.time.abs().max(1.0)
        {
            st.next += 1;
            due = true;
        }
        if due {
            st.write(handler, r.time)
        } else {
            Ok(())
        }
    }

    /// Append the pending whole lines to the CSV file.
    fn flush_csv(&mut self) -> Result<(), FsError> {
        self.csv
            .write_all(&self.pending)
            .map_err(|e| FsError::new(&self.csv_path, e))?;
        self.pending.clear();
        Ok(())
    }
}

impl<H: ModelOutput + ?Sized> TickSink<H> for RunFiles {
    fn observe(&mut self, r: &TickRecord, handler: &H) -> Result<(), SinkError> {
        self.observe_drops(r, handler);
        self.observe_stations(r, handler).map_err(SinkError::failed)
    }

    /// Write the stations' and drops' state (atomically) when the outputs
    /// observe the fields; the CSV lines so far are appended first.
    fn checkpoint(
        &mut self,
        scheduler: &crate::kernel::SchedulerState,
        _handler: &H,
    ) -> Result<(), SinkError> {
        self.flush_csv().map_err(SinkError::failed)?;
        if !self.observes_fields() {
            return Ok(());
        }
        let profiles = self.stations.dir.join("profiles.csv");
        let state = SinkState {
            tick: scheduler.ticks,
            next_station: self.stations.next,
            written: self.stations.written.clone(),
            flow_written: self.stations.flow_written.clone(),
            profile_times: self.stations.profile_times.clone(),
            profiles_bytes: std::fs::metadata(&profiles).map_or(0, |m| m.len()),
            drops: match &self.drops {
                DropState::Off => DropState::Off,
                DropState::Pending => DropState::Pending,
                DropState::On(k, t) => DropState::On(*k, t.clone()),
            },
        };
        let bytes = bincode::serde::encode_to_vec(&state, bincode::config::standard())
            .map_err(|e| SinkError::failed(std::io::Error::other(e.to_string())))?;
        write_atomic(&self.stations.dir.join(SINK_STATE_FILE), &bytes).map_err(SinkError::failed)
    }

    /// Any chunk size: the CSV needs only the events' count.
    fn event_chunk(&self) -> Option<usize> {
        Some(usize::MAX)
    }

    fn record_events(
        &mut self,
        _tick: u64,
        events: &[crate::kernel::RuptureEvent],
    ) -> Result<(), SinkError> {
        self.streamed_events += events.len() as u64;
        Ok(())
    }

    fn record_tick(&mut self, r: &TickRecord) -> Result<(), SinkError> {
        // The avalanche's size: the events streamed during its cascade and the rest.
        let size = std::mem::take(&mut self.streamed_events) + r.events.len() as u64;
        self.progress.tick(r, size);
        self.last_time = r.time;
        if let Some(rows) = &mut self.series {
            rows.push((r.time, r.load, r.observables.clone()));
        }
        if size == 0 {
            return Ok(());
        }
        self.avalanche += 1;
        if self.series.is_some() {
            self.sizes.push((r.tick, size));
        }
        self.max_avalanche = self.max_avalanche.max(size);
        // No allocation per row; the bytes of `{}` for every number.
        let line = &mut self.pending;
        let start = line.len();
        push_u64(line, self.avalanche);
        line.push(b',');
        push_u64(line, r.tick);
        line.push(b',');
        push_f64(line, r.time);
        line.push(b',');
        push_f64(line, r.load);
        line.push(b',');
        push_u64(line, size);
        line.push(b',');
        push_u64(line, u64::from(r.iterations));
        for &o in &r.observables {
            line.push(b',');
            push_f64(line, o);
        }
        line.push(b'\n');
        self.csv_hash.bytes(&line[start..]);
        if self.pending.len() >= 1 << 16 {
            self.flush_csv().map_err(SinkError::failed)?;
        }
        Ok(())
    }
}

/// Why a field station could not be written.
#[derive(Debug, thiserror::Error)]
pub enum StationError {
    /// A file or directory could not be written.
    #[error(transparent)]
    Io(#[from] FsError),
    /// A snapshot, collection or map could not be written.
    #[error(transparent)]
    Fields(#[from] crate::output::fields::FieldsError),
    /// A contour map could not be written.
    #[error(transparent)]
    Contours(#[from] crate::output::contours::ContourError),
}

/// Field snapshots at time stations: `fields/station_NNN.vtu` listed in
/// `fields/stations.pvd`, and the model's station maps in `maps/`.
struct Stations {
    times: Vec<f64>,
    next: usize,
    dir: PathBuf,
    /// The stations written (time, file names: the fields, then the crack faces when the model has them).
    written: Vec<(f64, Vec<String>)>,
    /// The flow grids written (time, file name), when the model has them.
    flow_written: Vec<(f64, String)>,
    /// Times of the profiles written.
    profile_times: Vec<f64>,
    /// The model, for the units of `profiles.csv`.
    model: String,
}

impl Stations {
    /// Write the station output of `handler`: its line profile (appended to
    /// `profiles.csv`, columns time,x,v) and its fields.
    fn write<H: ModelOutput + ?Sized>(
        &mut self,
        handler: &H,
        time: f64,
    ) -> Result<(), StationError> {
        if let Some(profile) = handler.profile() {
            let path = self.dir.join("profiles.csv");
            let mut text = if path.exists() {
                String::new()
            } else {
                let length = crate::export::units_of(&self.model).map_or("m", |u| u.length);
                columns::write_sidecar(
                    &path,
                    &self.model,
                    &[
                        Column::new(
                            "time",
                            columns::time_unit(&self.model),
                            "time of the station",
                        ),
                        Column::new("x", length, "position along the line"),
                        Column::new(
                            "v",
                            length,
                            "the profile at x: beam deflection, cohesive FEM crack opening",
                        ),
                    ],
                )?;
                "time,x,v\n".to_string()
            };
            for (x, v) in profile {
                text += &format!("{time},{x},{v}\n");
            }
            let mut f = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&path)
                .map_err(|e| FsError::new(&path, e))?;
            f.write_all(text.as_bytes())
                .map_err(|e| FsError::new(&path, e))?;
            self.profile_times.push(time);
        }
        let Some(snap) = handler.field_snapshot() else {
            return Ok(());
        };
        let crack = handler.crack_snapshot();
        self.write_snapshot(handler, snap, crack)
    }

    /// Write one station's fields `snap` and crack block `crack`, and the maps of `handler` drawn from them.
    fn write_snapshot<H: ModelOutput + ?Sized>(
        &mut self,
        handler: &H,
        snap: crate::output::fields::FieldSnapshot,
        crack: Option<crate::output::fields::FieldSnapshot>,
    ) -> Result<(), StationError> {
        let k = self.written.len();
        let fields = self.dir.join("fields");
        let maps = self.dir.join("maps");
        for d in [&fields, &maps] {
            std::fs::create_dir_all(d).map_err(|e| FsError::new(d, e))?;
        }
        let name = format!("station_{k:03}.vtu");
        crate::output::fields::write_vtu(&fields.join(&name), &snap)?;
        let mut parts = vec![name];
        if let Some(crack) = &crack {
            let name = format!("crack_{k:03}.vtu");
            crate::output::fields::write_vtu(&fields.join(&name), crack)?;
            parts.push(name);
        }
        for map in handler.field_maps(&snap, crack.as_ref()) {
            crate::output::fields::plot_triangle_map(
                &maps.join(format!("{}_{k:03}.png", map.stem)),
                &snap,
                &map.values,
                &map.overlay,
                map.lo,
                map.hi,
                &map.title,
                &map.label,
                &map.length_unit,
                map.window,
            )?;
        }
        self.written.push((snap.time, parts));
        crate::output::fields::write_pvd_parts(&fields.join("stations.pvd"), &self.written)?;
        if let Some(grid) = handler.pressure_grid() {
            let path = maps.join(format!("p_{k:03}.png"));
            // The time to 6 significant digits (no 0.0006150000000000001).
            let t: f64 = format!("{:.5e}", snap.time).parse().unwrap_or(snap.time);
            let title = format!("pore pressure, t = {t} s");
            match crate::output::contours::plot_log_contours(&path, &grid, &title) {
                Ok(()) => {}
                Err(e @ crate::output::contours::ContourError::NothingPositive { .. }) => {
                    tracing::warn!("{e}")
                }
                Err(e) => return Err(e.into()),
            }
        }
        if let Some(flow) = handler.flow_snapshot() {
            let name = format!("flow_{k:03}.vtu");
            crate::output::fields::write_vtu(&fields.join(&name), &flow)?;
            self.flow_written.push((flow.time, name));
            crate::output::fields::write_pvd(&fields.join("flow.pvd"), &self.flow_written)?;
        }
        for map in handler.station_maps(&snap) {
            crate::output::fields::plot_truss_map(
                &maps.join(format!("{}_{k:03}.png", map.stem)),
                &snap,
                &map.values,
                &map.mask,
                map.lo,
                map.hi,
                &map.title,
                &map.label,
            )?;
        }
        Ok(())
    }
}

/// Write the maps of the kept drops into `dir/maps` and their list into
/// `dir/drops.csv` (nothing when there is no drop).
fn write_drops<H: ModelOutput + ?Sized>(
    dir: &Path,
    model: &str,
    handler: &H,
    observable: &str,
    pairs: Vec<DropPair>,
) -> Result<(), StationError> {
    let Some(geometry) = handler.field_snapshot() else {
        return Ok(());
    };
    if pairs.is_empty() {
        return Ok(());
    }
    let maps = dir.join("maps");
    std::fs::create_dir_all(&maps).map_err(|e| FsError::new(&maps, e))?;
    let csv = crate::output::drops::write_drop_maps(&maps, &geometry, observable, &pairs)?;
    let path = dir.join("drops.csv");
    columns::write_sidecar(
        &path,
        model,
        &crate::output::drops::drop_columns(model, observable),
    )?;
    write_atomic(&path, csv.as_bytes())?;
    Ok(())
}

/// Progress display: an indicatif bar on a terminal, a line every 10 s otherwise.
enum Progress {
    Off,
    Bar(indicatif::ProgressBar),
    Lines { last: Instant, start: Instant },
}

impl Progress {
    fn new(enabled: bool, planned: Option<u64>) -> Self {
        if !enabled {
            return Progress::Off;
        }
        if std::io::stderr().is_terminal() {
            let bar = match planned {
                Some(n) => indicatif::ProgressBar::new(n),
                None => indicatif::ProgressBar::new_spinner(),
            };
            let style = match planned {
                Some(_) => "{elapsed_precise} [{bar:40}] tick {pos}/{len} {msg}",
                None => "{elapsed_precise} {spinner} tick {pos} {msg}",
            };
            if let Ok(s) = indicatif::ProgressStyle::with_template(style) {
                bar.set_style(s);
            }
            Progress::Bar(bar)
        } else {
            let now = Instant::now();
            Progress::Lines {
                last: now,
                start: now,
            }
        }
    }

    fn tick(&mut self, r: &TickRecord, size: u64) {
        match self {
            Progress::Off => {}
            Progress::Bar(bar) => {
                if r.tick.is_multiple_of(256) || size > 1000 {
                    bar.set_position(r.tick);
                    bar.set_message(format!("load {:.6}", r.load));
                }
            }
            Progress::Lines { last, start } => {
                if last.elapsed().as_secs() >= 10 {
                    *last = Instant::now();
                    eprintln!(
                        "rupture: tick {} (time {}, load {}) after {:.0} s",
                        r.tick,
                        r.time,
                        r.load,
                        start.elapsed().as_secs_f64()
                    );
                }
            }
        }
    }

    fn finish(&self) {
        if let Progress::Bar(bar) = self {
            bar.finish_and_clear();
        }
    }
}

/// Write the per-tick series `<name>.csv` into `dir`: tick, time, load (or
/// only time when `with_tick_and_load` is false), the observables, and those
/// of the no-damage twin (prefixed `ref_`) when there is one; the units of
/// `model`'s columns go to its sidecar `<name>.columns.json`.
pub fn write_series(
    dir: &Path,
    model: &str,
    name: &str,
    names: &[String],
    with_tick_and_load: bool,
    rows: &[SeriesRow],
    twin: Option<&[SeriesRow]>,
) -> Result<(), FsError> {
    let full = with_tick_and_load;
    let mut out = String::from(if full { "tick,time,load" } else { "time" });
    for n in names {
        out += &format!(",{n}");
    }
    if twin.is_some() {
        for n in names {
            out += &format!(",ref_{n}");
        }
    }
    out.push('\n');
    for (k, (time, load, obs)) in rows.iter().enumerate() {
        if full {
            out += &format!("{},{time},{load}", k + 1);
        } else {
            out += &format!("{time}");
        }
        for o in obs {
            out += &format!(",{o}");
        }
        if let Some(t) = twin {
            for o in t.get(k).map(|r| r.2.as_slice()).unwrap_or(&[]) {
                out += &format!(",{o}");
            }
        }
        out.push('\n');
    }
    let path = dir.join(format!("{name}.csv"));
    let mut cols = Vec::new();
    if full {
        cols.push(Column::new("tick", "1", "drive tick (from 1)"));
    }
    cols.push(Column::new(
        "time",
        columns::time_unit(model),
        "simulation time of the tick",
    ));
    if full {
        let load = crate::export::units_of(model).map_or("1", |u| u.load);
        cols.push(Column::new("load", load, "drive level of the tick"));
    }
    cols.extend(columns::observables(model, names));
    if twin.is_some() {
        for n in names {
            let mut c = columns::observable(model, n, "the same observable in the no-damage twin");
            c.name = format!("ref_{n}");
            cols.push(c);
        }
    }
    columns::write_sidecar(&path, model, &cols)?;
    write_atomic(&path, out.as_bytes())
}

/// Write a model's own series table as `<name>.csv` into `dir` (the column
/// names, then one line per row; floats in shortest round-trip form) with
/// its `<name>.columns.json` sidecar: `step` and `advance` are counts,
/// `time` the model's time, the other columns its observables.
pub fn write_series_table(
    dir: &Path,
    model: &str,
    name: &str,
    table: &super::SeriesTable,
) -> Result<(), FsError> {
    let mut out = table.columns.join(",");
    out.push('\n');
    for row in &table.rows {
        let cells: Vec<String> = row.iter().map(|v| format!("{v}")).collect();
        out += &cells.join(",");
        out.push('\n');
    }
    let path = dir.join(format!("{name}.csv"));
    let cols: Vec<Column> = table
        .columns
        .iter()
        .map(|c| match c.as_str() {
            "step" => Column::new("step", "1", "time step (drive tick, from 1) of the solve"),
            "advance" if model == "crack_path" => {
                Column::new("advance", "1", "advance number over the run (from 1)")
            }
            "advance" => Column::new(
                "advance",
                "1",
                "advance index within the step: 0 its first solve, k the re-solve after its k-th advance",
            ),
            "time" => Column::new("time", columns::time_unit(model), "simulation time of the step"),
            n if model == "crack_path" => {
                let what = match n {
                    "load" => "drive level of the advance",
                    "tip" => "the tip that advanced (its element id)",
                    "x" | "y" => "the tip's new position",
                    "kink_deg" | "angle_deg" => "angle of the new segment from the previous one, counter-clockwise",
                    "mouth_pressure" => "pore pressure at the notch's mouth (centre notch: its centre), the mean of the faces, at the solve that triggered the advance",
                    "tip_pressure" => "pore pressure at the advancing tip's node, at the solve that triggered the advance",
                    "cmod" => "crack mouth opening (hydraulic crack), at the solve that triggered the advance",
                    "crack_length_cohesive" => "cohesive crack length, the mean of the wings (hydraulic crack), at the solve that triggered the advance",
                    _ => "at this advance (docs/solvers.md)",
                };
                columns::observable(model, n, what)
            }
            n => columns::observable(model, n, "after this solve (docs/solvers.md)"),
        })
        .collect();
    columns::write_sidecar(&path, model, &cols)?;
    write_atomic(&path, out.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rupture_files_are_recognised_and_others_are_not() {
        for f in [
            "events.rlog",
            "summary.json",
            "summary.json.123.tmp",
            "summary.tmp",
            ".rupture.lock",
            "fields/station_000.vtu",
            "fields/stations.pvd",
            "maps/E_003.png",
            "maps/stress_000.png",
            "maps/E_003.png.123.tmp.png",
            "maps/p_000.png",
            "maps/drop1_before_0210.png",
            "fields/flow_000.vtu",
            "fields/flow.pvd",
            "fields/crack_000.vtu",
            "drops.csv",
            "drops.columns.json",
            "avalanches.columns.json",
            "probes.csv",
        ] {
            assert!(is_rupture_file(Path::new(f)), "{f}");
        }
        for f in [
            "notes.txt",
            "keep",
            "summary.json.x.tmp.old",
            "summary",
            "fields/notes.txt",
            "maps/a/b.png",
            "other/E_000.png",
            "../events.rlog",
            "fields/station_.vtu",
            "fields/flow_.vtu",
            "fields/crack_.vtu",
            "notes.columns.json",
        ] {
            assert!(!is_rupture_file(Path::new(f)), "{f}");
        }
    }
}
