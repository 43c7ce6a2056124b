//! Slurm: the job-array script of an ensemble, its merge job, and their
//! submission with `sbatch`.
//!
//! # Contract
//!
//! * **Array script.** Task `I` of `--array=0-(K-1)` runs
//!   `rupture ensemble … --shard I/K --out OUT/shard-I`. The shard is passed
//!   explicitly, so `sbatch --array=I FILE` reruns task `I` alone (it does
//!   not take the whole ensemble from `SLURM_ARRAY_TASK_COUNT = 1`).
//! * **Logs.** Slurm opens a task's `--output` file before the script runs,
//!   so its folder `OUT/logs` is created when the scripts are written.
//! * **Merge job.** A second script runs
//!   `rupture merge OUT/shard-0 … OUT/shard-(K-1) --out OUT/merged`;
//!   [`submit`] queues it with `--dependency=afterok:<array job>`.
//! * **Paths.** Every path in the scripts is absolute, so jobs may start in
//!   any working directory. `RUPTURE` (environment) overrides the binary the
//!   scripts run, `SBATCH` the `sbatch` that [`submit`] calls.

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Errors of writing and submitting Slurm jobs (exit 2 for bad input, 1 when `sbatch` fails).
#[derive(Debug, thiserror::Error)]
pub enum SlurmError {
    /// `--time` is not a Slurm time limit.
    #[error(
        "--time {0:?}: expected a Slurm time limit: MM, MM:SS, HH:MM:SS, D-HH, D-HH:MM or D-HH:MM:SS (digits only), or UNLIMITED"
    )]
    Time(String),
    /// `--mem` is not a Slurm memory size.
    #[error(
        "--mem {0:?}: expected a whole number of megabytes or one with a unit K, M, G or T, e.g. 500M or 4G"
    )]
    Mem(String),
    /// `--partition` or `--account` is not a Slurm name.
    #[error(
        "{flag} {value:?}: expected a name of letters, digits, '_', '.' and '-'{}",
        if *.commas { " (several separated by commas)" } else { "" }
    )]
    Name {
        /// The flag.
        flag: &'static str,
        /// Its value.
        value: String,
        /// Whether several names separated by commas are allowed.
        commas: bool,
    },
    /// A count is 0.
    #[error("--shards, --realizations and --jobs must be ≥ 1")]
    ZeroCount,
    /// `--out` is not valid UTF-8.
    #[error("--out {}: not valid UTF-8, which a Slurm script cannot name", .0.display())]
    OutNotUtf8(PathBuf),
    /// `--out` is relative.
    #[error("--out {0}: the scripts need an absolute path")]
    OutRelative(String),
    /// `--out` holds characters `#SBATCH --output` cannot.
    #[error(
        "--out {0:?}: Slurm's #SBATCH --output cannot hold a path with whitespace, quotes, backslashes or '%'; choose another folder"
    )]
    OutUnquotable(String),
    /// The script path is a directory.
    #[error("{}: is a directory, not a script file", .0.display())]
    ScriptIsDir(PathBuf),
    /// The script exists and `--force` was not given.
    #[error("{} exists: not overwriting it (pass --force to replace the script)", .0.display())]
    ScriptExists(PathBuf),
    /// A script or folder could not be written.
    #[error("{path}: {message}")]
    Io {
        /// The file or folder.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// `sbatch` could not be started.
    #[error(
        "cannot run {program:?}: {message} (put Slurm's sbatch on PATH or set SBATCH to its path; the scripts are written, so `sbatch` them by hand where Slurm is)"
    )]
    Spawn {
        /// The program run as sbatch.
        program: String,
        /// The operating system's error.
        message: String,
    },
    /// `sbatch` ran and refused the job.
    #[error("{command} failed ({status}){}", stderr_tail(.stderr))]
    Sbatch {
        /// The command line that failed.
        command: String,
        /// Its exit status.
        status: String,
        /// What it wrote to standard error.
        stderr: String,
    },
    /// `sbatch --parsable` printed no job id.
    #[error("{command} printed no job id: {stdout:?}")]
    JobId {
        /// The command line.
        command: String,
        /// What it printed.
        stdout: String,
    },
}

fn stderr_tail(stderr: &str) -> String {
    let t = stderr.trim();
    if t.is_empty() {
        String::new()
    } else {
        format!(": {t}")
    }
}

impl SlurmError {
    /// Process exit status: 2 for bad input, 1 when sbatch is missing or fails.
    pub fn exit_code(&self) -> u8 {
        match self {
            SlurmError::Spawn { .. } | SlurmError::Sbatch { .. } | SlurmError::JobId { .. } => 1,
            _ => 2,
        }
    }
}

/// Slurm resource requests written as `#SBATCH` lines (each task and the merge job).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Resources {
    /// `--time`: wall-clock limit, e.g. `30`, `02:00:00`, `1-12:00`.
    pub time: Option<String>,
    /// `--mem`: memory per node, e.g. `4G`, `500M`.
    pub mem: Option<String>,
    /// `--partition`: partition name(s), comma-separated.
    pub partition: Option<String>,
    /// `--account`: the account charged.
    pub account: Option<String>,
}

impl Resources {
    /// Check each value against the forms Slurm takes, naming the flag when one is not.
    pub fn validate(&self) -> Result<(), SlurmError> {
        if let Some(t) = &self.time
            && !valid_time(t)
        {
            return Err(SlurmError::Time(t.clone()));
        }
        if let Some(m) = &self.mem
            && !valid_mem(m)
        {
            return Err(SlurmError::Mem(m.clone()));
        }
        for (flag, value, commas) in [
            ("--partition", &self.partition, true),
            ("--account", &self.account, false),
        ] {
            if let Some(v) = value
                && !valid_name(v, commas)
            {
                return Err(SlurmError::Name {
                    flag,
                    value: v.clone(),
                    commas,
                });
            }
        }
        Ok(())
    }

    fn lines(&self) -> String {
        let mut s = String::new();
        for (flag, value) in [
            ("time", &self.time),
            ("mem", &self.mem),
            ("partition", &self.partition),
            ("account", &self.account),
        ] {
            if let Some(v) = value {
                s += &format!("#SBATCH --{flag}={v}\n");
            }
        }
        s
    }
}

fn digits(s: &str) -> bool {
    !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit())
}

fn valid_time(t: &str) -> bool {
    if ["UNLIMITED", "INFINITE"].contains(&t.to_ascii_uppercase().as_str()) {
        return true;
    }
    let (days, rest) = match t.split_once('-') {
        Some((d, r)) => (Some(d), r),
        None => (None, t),
    };
    let parts: Vec<&str> = rest.split(':').collect();
    days.is_none_or(digits) && parts.iter().all(|p| digits(p)) && (1..=3).contains(&parts.len())
}

fn valid_mem(m: &str) -> bool {
    let num = m
        .strip_suffix(['K', 'M', 'G', 'T', 'k', 'm', 'g', 't'])
        .unwrap_or(m);
    digits(num)
}

fn valid_name(v: &str, commas: bool) -> bool {
    let word = |w: &str| {
        !w.is_empty()
            && w.bytes()
                .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'.' | b'-'))
    };
    if commas {
        v.split(',').all(word)
    } else {
        word(v)
    }
}

/// An ensemble as a Slurm job array: what the two scripts run.
#[derive(Debug, Clone)]
pub struct ArrayJob {
    /// Scenario argument (a built-in name or an absolute path).
    pub scenario: String,
    /// `--set` overrides.
    pub sets: Vec<String>,
    /// The base seed, when it overrides the scenario's (`--seed`).
    pub seed: Option<u64>,
    /// Number of realizations.
    pub realizations: u64,
    /// Number of array tasks (shards).
    pub shards: u64,
    /// Worker threads (and `--cpus-per-task`) of each task.
    pub jobs: usize,
    /// The ensemble's output folder (absolute): `shard-I`, `merged` and `logs` go in it.
    pub out: PathBuf,
    /// The rupture binary the scripts run unless `RUPTURE` is set.
    pub exe: PathBuf,
    /// Slurm resource requests.
    pub resources: Resources,
}

/// Quote `s` for a POSIX shell.
fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

impl ArrayJob {
    /// Check the job: counts ≥ 1, resource values, and an output folder
    /// (absolute) that an `#SBATCH --output` line can hold.
    pub fn validate(&self) -> Result<(), SlurmError> {
        if self.shards == 0 || self.realizations == 0 || self.jobs == 0 {
            return Err(SlurmError::ZeroCount);
        }
        self.resources.validate()?;
        let out = self
            .out
            .to_str()
            .ok_or_else(|| SlurmError::OutNotUtf8(self.out.clone()))?;
        if !self.out.is_absolute() {
            return Err(SlurmError::OutRelative(out.to_string()));
        }
        if out
            .chars()
            .any(|c| c.is_whitespace() || matches!(c, '%' | '\'' | '"' | '\\'))
        {
            return Err(SlurmError::OutUnquotable(out.to_string()));
        }
        Ok(())
    }

    /// The folder of the Slurm output files: `OUT/logs`.
    pub fn logs(&self) -> PathBuf {
        self.out.join("logs")
    }

    fn ensemble_args(&self) -> String {
        let mut args = format!(
            "ensemble {} --realizations {} --jobs {} --quiet",
            quote(&self.scenario),
            self.realizations,
            self.jobs
        );
        for s in &self.sets {
            args += &format!(" --set {}", quote(s));
        }
        if let Some(seed) = self.seed {
            args += &format!(" --seed {seed}");
        }
        args
    }

    fn merge_command(&self) -> String {
        let out = quote(&self.out.display().to_string());
        format!(
            "merge {out}/shard-{{0..{}}} --out {out}/merged",
            self.shards - 1
        )
    }

    /// The job-array script: task I runs shard I/K into `OUT/shard-I`.
    pub fn array_script(&self, merge_file: &Path) -> String {
        let k = self.shards;
        let last = k - 1;
        let out = self.out.display();
        format!(
            "#!/bin/bash
# Written by rupture (`ensemble --emit-sbatch` or `--submit`): {realizations}
# realizations of {scenario} in {k} Slurm array tasks.
# Array task I runs shard I/{k} (passed as --shard, so `sbatch --array=I <this
# file>` reruns task I alone) into OUT/shard-I; rerunning a task resumes it.
# Slurm opens each task's output file in OUT/logs before this script runs:
# rupture created that folder when it wrote this file.
# When every task has succeeded, the merge job {merge} runs
# (`--submit` queues it with --dependency=afterok:<this job>):
#   rupture {merge_cmd}
#SBATCH --job-name=rupture-ensemble
#SBATCH --array=0-{last}
#SBATCH --cpus-per-task={jobs}
#SBATCH --output={out}/logs/array-%A_%a.out
{resources}set -euo pipefail
RUPTURE=${{RUPTURE:-{exe}}}
OUT={out_q}
TASK=${{SLURM_ARRAY_TASK_ID:?is not set: submit this file with sbatch}}
if [ \"$TASK\" -ge {k} ]; then
    echo \"array task $TASK is not one of the {k} shards 0-{last} of this ensemble\" >&2
    exit 2
fi
export SRUN_CPUS_PER_TASK=${{SLURM_CPUS_PER_TASK:-{jobs}}}
mkdir -p \"$OUT\"
srun \"$RUPTURE\" {args} --shard \"$TASK/{k}\" --out \"$OUT/shard-$TASK\"
",
            realizations = self.realizations,
            scenario = self.scenario,
            merge = merge_file.display(),
            merge_cmd = self.merge_command(),
            jobs = self.jobs,
            resources = self.resources.lines(),
            exe = quote(&self.exe.display().to_string()),
            out_q = quote(&out.to_string()),
            args = self.ensemble_args(),
        )
    }

    /// The merge job: `rupture merge OUT/shard-0 … --out OUT/merged`.
    pub fn merge_script(&self, array_file: &Path) -> String {
        let out = self.out.display();
        format!(
            "#!/bin/bash
# Written by rupture (`ensemble --emit-sbatch` or `--submit`): merges the {k}
# shards of the job array {array} into OUT/merged.
# Submit it after the array: sbatch --dependency=afterok:<array job id> <this file>
# (`rupture ensemble … --submit` does both).
#SBATCH --job-name=rupture-merge
#SBATCH --output={out}/logs/merge-%j.out
{resources}set -euo pipefail
RUPTURE=${{RUPTURE:-{exe}}}
\"$RUPTURE\" {merge_cmd}
",
            k = self.shards,
            array = array_file.display(),
            resources = self.resources.lines(),
            exe = quote(&self.exe.display().to_string()),
            merge_cmd = self.merge_command(),
        )
    }
}

/// Where the merge script of the array script `file` goes: `job.sbatch` → `job-merge.sbatch`.
pub fn merge_script_path(file: &Path) -> PathBuf {
    let stem = file
        .file_stem()
        .map_or_else(|| "job".into(), |s| s.to_string_lossy().into_owned());
    let name = match file.extension() {
        Some(ext) => format!("{stem}-merge.{}", ext.to_string_lossy()),
        None => format!("{stem}-merge"),
    };
    file.with_file_name(name)
}

/// The two scripts written by [`write_scripts`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Scripts {
    /// The job-array script.
    pub array: PathBuf,
    /// The merge job script.
    pub merge: PathBuf,
}

/// Write the array script to `file` and the merge script beside it, and
/// create `OUT/logs`. An existing script file is refused unless `force`.
pub fn write_scripts(job: &ArrayJob, file: &Path, force: bool) -> Result<Scripts, SlurmError> {
    job.validate()?;
    let scripts = Scripts {
        array: file.to_path_buf(),
        merge: merge_script_path(file),
    };
    for f in [&scripts.array, &scripts.merge] {
        if f.is_dir() {
            return Err(SlurmError::ScriptIsDir(f.to_path_buf()));
        }
        if f.exists() && !force {
            return Err(SlurmError::ScriptExists(f.to_path_buf()));
        }
    }
    let io = |path: &Path| {
        let path = path.display().to_string();
        move |e: std::io::Error| SlurmError::Io {
            path,
            message: e.to_string(),
        }
    };
    let logs = job.logs();
    std::fs::create_dir_all(&logs).map_err(io(&logs))?;
    let array_abs = std::path::absolute(&scripts.array).map_err(io(&scripts.array))?;
    let merge_abs = std::path::absolute(&scripts.merge).map_err(io(&scripts.merge))?;
    for (path, text) in [
        (&scripts.array, job.array_script(&merge_abs)),
        (&scripts.merge, job.merge_script(&array_abs)),
    ] {
        crate::output::fs::write_atomic(path, text.as_bytes()).map_err(|e| SlurmError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
    }
    Ok(scripts)
}

/// The job ids of a submitted ensemble.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Submitted {
    /// The job array.
    pub array: u64,
    /// The merge job (after the array succeeds).
    pub merge: u64,
}

/// The `sbatch` to call: `$SBATCH`, or `sbatch` on PATH.
pub fn sbatch_program() -> OsString {
    std::env::var_os("SBATCH")
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "sbatch".into())
}

/// The job id in `sbatch --parsable` output (`ID` or `ID;CLUSTER`).
pub fn parse_job_id(stdout: &str) -> Option<u64> {
    let line = stdout.lines().map(str::trim).rfind(|l| !l.is_empty())?;
    line.split(';').next()?.trim().parse().ok()
}

fn sbatch(program: &OsString, args: &[OsString]) -> Result<u64, SlurmError> {
    let command = std::iter::once(program)
        .chain(args)
        .map(|a| a.to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join(" ");
    let o = Command::new(program)
        .args(args)
        .output()
        .map_err(|e| SlurmError::Spawn {
            program: program.to_string_lossy().into_owned(),
            message: e.to_string(),
        })?;
    if !o.status.success() {
        return Err(SlurmError::Sbatch {
            command,
            status: o.status.to_string(),
            stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
        });
    }
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    parse_job_id(&stdout).ok_or(SlurmError::JobId { command, stdout })
}

/// Submit the array script, then the merge script with
/// `--dependency=afterok:<array id>`, through `program` (see [`sbatch_program`]).
pub fn submit(program: &OsString, scripts: &Scripts) -> Result<Submitted, SlurmError> {
    let array = sbatch(
        program,
        &["--parsable".into(), scripts.array.clone().into_os_string()],
    )?;
    let merge = sbatch(
        program,
        &[
            "--parsable".into(),
            format!("--dependency=afterok:{array}").into(),
            scripts.merge.clone().into_os_string(),
        ],
    )
    .map_err(|e| match e {
        SlurmError::Sbatch {
            command,
            status,
            stderr,
        } => SlurmError::Sbatch {
            command: format!("job array {array} is queued, but its merge job was not: {command}"),
            status,
            stderr,
        },
        other => other,
    })?;
    Ok(Submitted { array, merge })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn job() -> ArrayJob {
        ArrayJob {
            scenario: "fbm_local".into(),
            sets: vec!["fiber_bundle.fibers=10".into(), "x='y'".into()],
            seed: Some(7),
            realizations: 20,
            shards: 4,
            jobs: 2,
            out: "/scratch/ens".into(),
            exe: "/opt/rupture".into(),
            resources: Resources {
                time: Some("02:00:00".into()),
                mem: Some("4G".into()),
                partition: Some("short,long".into()),
                account: Some("proj-1".into()),
            },
        }
    }

    #[test]
    fn array_script_passes_the_shard_and_quotes_its_arguments() {
        let j = job();
        j.validate().unwrap();
        let s = j.array_script(Path::new("/scratch/job-merge.sbatch"));
        assert!(s.starts_with("#!/bin/bash\n"));
        assert!(s.contains("#SBATCH --array=0-3\n"));
        assert!(s.contains("#SBATCH --cpus-per-task=2\n"));
        assert!(s.contains("#SBATCH --output=/scratch/ens/logs/array-%A_%a.out\n"));
        for line in [
            "--time=02:00:00",
            "--mem=4G",
            "--partition=short,long",
            "--account=proj-1",
        ] {
            assert!(s.contains(&format!("\n#SBATCH {line}\n")), "{line}");
        }
        assert!(s.contains("--set 'fiber_bundle.fibers=10'"));
        assert!(s.contains(r"--set 'x='\''y'\'''"));
        assert!(
            s.contains(" --seed 7 "),
            "the base seed is passed as a value"
        );
        assert!(s.contains("--shard \"$TASK/4\" --out \"$OUT/shard-$TASK\""));
        assert!(s.contains("RUPTURE=${RUPTURE:-'/opt/rupture'}"));
        // Every #SBATCH line comes before the first command (sbatch stops reading there).
        let first_command = s.find("set -euo").unwrap();
        assert!(s.rfind("#SBATCH").unwrap() < first_command);
        let m = j.merge_script(Path::new("/scratch/job.sbatch"));
        assert!(m.contains(
            "\"$RUPTURE\" merge '/scratch/ens'/shard-{0..3} --out '/scratch/ens'/merged\n"
        ));
        assert!(m.contains("#SBATCH --output=/scratch/ens/logs/merge-%j.out\n"));
        assert!(m.contains("#SBATCH --account=proj-1\n"));
        let no_resources = ArrayJob {
            resources: Resources::default(),
            ..j
        };
        assert!(!no_resources.array_script(Path::new("m")).contains("--time"));
    }

    #[test]
    fn bad_values_are_refused_with_the_flag() {
        for (r, flag) in [
            (
                Resources {
                    time: Some("2h".into()),
                    ..Default::default()
                },
                "--time",
            ),
            (
                Resources {
                    time: Some("1-2:3:4:5".into()),
                    ..Default::default()
                },
                "--time",
            ),
            (
                Resources {
                    mem: Some("4GB".into()),
                    ..Default::default()
                },
                "--mem",
            ),
            (
                Resources {
                    partition: Some("a b".into()),
                    ..Default::default()
                },
                "--partition",
            ),
            (
                Resources {
                    account: Some("x\n#SBATCH --x".into()),
                    ..Default::default()
                },
                "--account",
            ),
        ] {
            let e = r.validate().unwrap_err();
            assert!(e.to_string().starts_with(flag), "{e}");
            assert_eq!(e.exit_code(), 2);
        }
        for t in [
            "30",
            "30:00",
            "02:00:00",
            "1-12",
            "1-12:30",
            "1-12:30:00",
            "unlimited",
        ] {
            assert!(valid_time(t), "{t}");
        }
        for m in ["500", "500M", "4G", "1t"] {
            assert!(valid_mem(m), "{m}");
        }
        let spaced = ArrayJob {
            out: "/scratch/my ens".into(),
            ..job()
        };
        assert!(spaced.validate().unwrap_err().to_string().contains("--out"));
        let relative = ArrayJob {
            out: "ens".into(),
            ..job()
        };
        assert!(relative.validate().is_err());
    }

    #[test]
    fn job_ids_and_merge_paths() {
        assert_eq!(parse_job_id("123\n"), Some(123));
        assert_eq!(parse_job_id("123;cluster\n"), Some(123));
        assert_eq!(parse_job_id("Submitted batch job 5\n"), None);
        assert_eq!(parse_job_id(""), None);
        assert_eq!(
            merge_script_path(Path::new("/a/job.sbatch")),
            Path::new("/a/job-merge.sbatch")
        );
        assert_eq!(merge_script_path(Path::new("run")), Path::new("run-merge"));
    }
}
