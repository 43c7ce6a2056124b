//! What a scenario will need, estimated before anything is built: memory
//! and drive ticks, checked against the machine and a tick bound.
//!
//! Contract: [`plan`] reads only the validated scenario (it builds no
//! model, allocates nothing proportional to it, and never panics);
//! [`check`] refuses with a [`ResourceError`] (exit status 2) that names the
//! estimate, its basis, the limit and where the limit came from, unless the
//! caller passes `--allow-large` / `--allow-long`. Every command that builds
//! models (`run`, `ensemble`, `figure`, `bench`) calls it first; `validate`
//! prints the plan.
//!
//! **Memory estimate** (peak resident set size, conservative; measured with
//! `/usr/bin/time -v` on release builds, 2026-12-22):
//!
//! | model | estimate | measured |
//! |---|---|---|
//! | fiber bundle | [`FIBER_GLOBAL_BYTES`] / [`FIBER_LOCAL_BYTES`] per fiber | global 48 B/fiber (10⁶ → 10⁷ fibers: 60 MB → 489 MB, 2026-12-24, after the kernel's memory work of issue 26), local 213 B/fiber (10⁶ → 4·10⁶: 225 → 865 MB) |
//! | lattice | [`LATTICE_BYTES`] · log₂ n per unknown, × [`TWIN_FACTOR`] with the reference twin, plus `max_rank` · (n + `max_rank`) · 8 B for the Woodbury columns held between refactorizations (none without damage) | `lattice_flux_dynamic`, 10 ticks, n = 2(2L+1)² + (L+1)²: L = 32, 64, 128 → 65, 220, 851 MB alone (5.8–5.7 KB = 330–380 B·log₂ n per unknown), 89, 317, 1184 MB with the twin (× 1.37–1.44); issue 20 reports 6.6 KB/unknown at L = 256. Whole runs grow with the columns: `lattice_injection_qs_1e-5` (no twin) scaled to L = 16, 32, 64 peaks at 44.7, 103.7, 499 MB (estimates 73, 171, 577 MB with the columns, 45, 84, 261 MB without them), L = 128 at 1.45 GB after 600 ticks (estimate 2.25 GB) |
//! | cohesive FEM | [`COHESIVE_BYTES`] · log₂ n per unknown (u and p) | `fem_dynamic_hydraulic` meshes of 4 000, 20 000, 50 000 elements (37 k, 182 k, 453 k unknowns): 161 MB, 838 MB, 2.2 GB = 258–263 B·log₂ n |
//! | crack path | [`CRACK_PATH_BYTES`] · log₂ n per unknown (4 per estimated element), plus one field station per advance ([`STATION_BYTES_PER_ELEMENT`]) with `fields = "every-remesh"` | `crack_path_kink` (8 013 elements, 33 k unknowns; estimate 153 MiB) 105 MB, with `crack_path.mesh.grading=0.1` (15 149 elements; estimate 295 MiB) 198 MB (2026-12-24) |
//! | beam | [`BEAM_BYTES`] per element | `beam_fig19_mid`, 10⁴ and 10⁵ elements: 23 and 111 MB |
//!
//! plus [`BASE_BYTES`] for the binary, buffers and outputs. The log₂ n
//! factor is the growth of a nested-dissection factor's fill. To refit: run
//! the table's commands at two or three sizes under `/usr/bin/time -v`,
//! divide "Maximum resident set size" minus ~10 MB by the unit count (and
//! by log₂ n for the factored models), and take a round number above the
//! largest quotient.
//!
//! **The limit** is, in this order: `RUPTURE_MEMORY_LIMIT` ([`MEMORY_LIMIT_VAR`],
//! e.g. `4G`, `512M`, `1.5T` in binary units, or bytes); otherwise the
//! smaller of `MemAvailable` in `/proc/meminfo` and the cgroup's
//! `memory.max` − `memory.current` (`/sys/fs/cgroup`); when none can be read
//! the memory is not checked.
//!
//! **Ticks:** a schedule plans min(`ticks`, ⌊`end_time`/`dt`⌋) ticks, a beam
//! ⌊`end`/`dt`⌋ (1 if static); the extremal drive at most one tick per
//! element rupture (`max_ticks`, or fibers; 20 trusses per cell ×
//! `max_damages` for the lattice). Above [`MAX_TICKS`] a scenario is refused.

use std::fmt;

use crate::kernel::DriveMode;
use crate::kernel::scheduler::END_TIME_SLACK;
use crate::scenario::Scenario;
pub use crate::solvers::beam::BEAM_BYTES;
pub use crate::solvers::cohesive::COHESIVE_BYTES;
pub use crate::solvers::crack_path::{CRACK_PATH_BYTES, STATION_BYTES_PER_ELEMENT};
pub use crate::solvers::fiber_bundle::{FIBER_GLOBAL_BYTES, FIBER_LOCAL_BYTES};
pub use crate::solvers::lattice::{LATTICE_BYTES, TWIN_FACTOR};

/// Most drive ticks a scenario may plan without `--allow-long`.
pub const MAX_TICKS: u64 = 100_000_000;
/// Most worker threads `--jobs` may ask for.
pub const MAX_JOBS: usize = 256;
/// The environment variable that forces the memory limit.
pub const MEMORY_LIMIT_VAR: &str = "RUPTURE_MEMORY_LIMIT";

/// Fixed part of every run: binary, buffers, outputs (bytes).
pub const BASE_BYTES: f64 = 32.0 * 1024.0 * 1024.0;

/// The estimated needs of one run of a scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct ResourcePlan {
    /// Estimated peak memory of one run (bytes).
    pub memory_bytes: f64,
    /// How the memory estimate was made (units and constants).
    pub memory_basis: String,
    /// Planned drive ticks (saturating at u64::MAX).
    pub ticks: u64,
    /// Where the tick count comes from.
    pub ticks_basis: String,
}

/// A memory limit and where it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct MemoryLimit {
    /// Bytes.
    pub bytes: f64,
    /// E.g. `MemAvailable in /proc/meminfo`.
    pub source: String,
}

/// What the caller lets through.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Allowances {
    /// `--allow-large`: skip the memory check.
    pub large: bool,
    /// `--allow-long`: skip the tick bound.
    pub long: bool,
}

/// A scenario (or bootstrap) that would not fit or not end.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ResourceError {
    /// The memory estimate exceeds the limit.
    #[error(
        "{origin}: needs an estimated {} of memory ({basis}) but the limit is {} ({limit_from}); pass --allow-large to try anyway, or make it smaller",
        bytes(*estimate),
        bytes(*limit)
    )]
    Memory {
        /// Scenario or command.
        origin: String,
        /// Estimated bytes.
        estimate: f64,
        /// How it was estimated.
        basis: String,
        /// The limit (bytes).
        limit: f64,
        /// Where the limit came from.
        limit_from: String,
    },
    /// More planned ticks than [`MAX_TICKS`].
    #[error(
        "{origin}: plans {ticks} drive ticks ({basis}), more than the bound of {MAX_TICKS}; pass --allow-long to run it anyway, or plan fewer ticks"
    )]
    Ticks {
        /// Scenario.
        origin: String,
        /// Planned ticks.
        ticks: u64,
        /// Where the count comes from.
        basis: String,
    },
    /// `RUPTURE_MEMORY_LIMIT` is not a size.
    #[error(
        "{MEMORY_LIMIT_VAR}={value:?} is not a size; use e.g. 4G, 512M, 1.5T (binary units) or a number of bytes"
    )]
    BadLimit {
        /// The variable's value (cut).
        value: String,
    },
}

/// `n` bytes for messages: `1.6 TiB`, `512.0 MiB`.
pub fn bytes(n: f64) -> String {
    let units = ["B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut v = n;
    let mut k = 0;
    while v >= 1024.0 && k + 1 < units.len() {
        v /= 1024.0;
        k += 1;
    }
    if k == 0 {
        format!("{v:.0} B")
    } else {
        format!("{v:.1} {}", units[k])
    }
}

impl fmt::Display for ResourcePlan {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "planned ticks: {} ({}); estimated memory: {} ({})",
            self.ticks,
            self.ticks_basis,
            bytes(self.memory_bytes),
            self.memory_basis
        )
    }
}

/// The estimate for one run of a validated scenario.
pub fn plan(s: &Scenario) -> ResourcePlan {
    let crate::solvers::MemoryEstimate {
        bytes: model,
        basis,
        elements,
    } = s.solver.as_solver().memory_estimate();
    let (ticks, ticks_basis) = planned_ticks(s, elements);
    ResourcePlan {
        memory_bytes: BASE_BYTES + model,
        memory_basis: format!("{basis}, + {} base", bytes(BASE_BYTES)),
        ticks,
        ticks_basis,
    }
}

/// `v` for messages: plain between 10⁻⁴ and 10¹⁵, otherwise in e-notation.
fn number(v: f64) -> String {
    if v == 0.0 || (1e-4..1e15).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// The planned ticks and where they come from; `elements` bounds an extremal drive.
fn planned_ticks(s: &Scenario, elements: f64) -> (u64, String) {
    let drive = s.drive();
    let key = if s.drive.is_some() { "drive" } else { "time" };
    match drive {
        DriveMode::Schedule {
            dt,
            ticks,
            end_time,
            ..
        } => {
            // In f64: end_time / dt may be 1e600 (→ ∞ → saturates at u64::MAX).
            let by_time = end_time.map(|t| (t / dt * (1.0 + END_TIME_SLACK)).floor());
            let time_basis = || {
                let (e, d) = if s.drive.is_some() {
                    ("drive.end_time", "drive.dt")
                } else {
                    ("time.end", "time.dt")
                };
                format!(
                    "{e} / {d} = {} / {}",
                    number(end_time.unwrap_or(0.0)),
                    number(dt)
                )
            };
            let (n, basis) = match (ticks, by_time) {
                (Some(a), Some(b)) if b < a as f64 => (b as u64, time_basis()),
                (Some(a), _) => (a, format!("{key}.ticks")),
                (None, Some(b)) => (b as u64, time_basis()),
                (None, None) => (0, "no tick bound".into()),
            };
            let basis = if ticks == Some(1) && s.drive.is_none() {
                "time.mode = \"static\": one solve".into()
            } else {
                basis
            };
            (n, basis)
        }
        DriveMode::QuasistaticExtremal { max_ticks, .. } => match max_ticks {
            Some(m) if (m as f64) < elements => (m, "drive.max_ticks".into()),
            _ => (
                elements as u64,
                "quasi-static extremal drive: at most one tick per element rupture".into(),
            ),
        },
    }
}

/// Parse a size: bytes, or a number with K, M, G, T (binary; an optional
/// `i`, `B` or `iB` after the letter), e.g. `4G`, `512MiB`, `1.5T`.
pub fn parse_size(text: &str) -> Option<f64> {
    let t = text.trim();
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (number, unit) = (t[..split].trim(), t[split..].trim());
    let v: f64 = number.parse().ok()?;
    let scale = match unit.trim_end_matches("iB").trim_end_matches(['B', 'i']) {
        "" => 1.0,
        "K" | "k" => 1024.0,
        "M" | "m" => 1024f64.powi(2),
        "G" | "g" => 1024f64.powi(3),
        "T" | "t" => 1024f64.powi(4),
        _ => return None,
    };
    (v.is_finite() && v > 0.0).then_some(v * scale)
}

/// A `key value kB` line of /proc/meminfo, in bytes.
fn meminfo(text: &str, key: &str) -> Option<f64> {
    let line = text.lines().find(|l| l.starts_with(key))?;
    let kb: f64 = line[key.len()..]
        .trim_start_matches(':')
        .split_whitespace()
        .next()?
        .parse()
        .ok()?;
    Some(kb * 1024.0)
}

/// The memory limit of this process (see the module docs), or None when nothing can be read.
pub fn memory_limit() -> Result<Option<MemoryLimit>, ResourceError> {
    if let Ok(v) = std::env::var(MEMORY_LIMIT_VAR) {
        return match parse_size(&v) {
            Some(bytes) => Ok(Some(MemoryLimit {
                bytes,
                source: format!("{MEMORY_LIMIT_VAR}={v}"),
            })),
            None => Err(ResourceError::BadLimit {
                value: crate::units::cut(&v),
            }),
        };
    }
    let mut best: Option<MemoryLimit> = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|t| meminfo(&t, "MemAvailable"))
        .map(|bytes| MemoryLimit {
            bytes,
            source: "MemAvailable in /proc/meminfo".into(),
        });
    let read = |f: &str| std::fs::read_to_string(format!("/sys/fs/cgroup/{f}")).ok();
    if let Some(max) = read("memory.max").and_then(|t| t.trim().parse::<f64>().ok()) {
        let current = read("memory.current")
            .and_then(|t| t.trim().parse::<f64>().ok())
            .unwrap_or(0.0);
        let left = (max - current).max(0.0);
        if best.as_ref().is_none_or(|b| left < b.bytes) {
            best = Some(MemoryLimit {
                bytes: left,
                source: format!(
                    "the cgroup's memory.max {} minus memory.current {}",
                    bytes(max),
                    bytes(current)
                ),
            });
        }
    }
    Ok(best)
}

/// Check `plan` for `concurrent` runs at once against `limit` and [`MAX_TICKS`].
pub fn check(
    origin: &str,
    plan: &ResourcePlan,
    concurrent: u64,
    limit: Option<&MemoryLimit>,
    allow: Allowances,
) -> Result<(), ResourceError> {
    if let (false, Some(limit)) = (allow.large, limit) {
        let k = concurrent.max(1) as f64;
        let estimate = plan.memory_bytes * k;
        if estimate > limit.bytes {
            let basis = if k > 1.0 {
                format!("{}, × {k} runs at once", plan.memory_basis)
            } else {
                plan.memory_basis.clone()
            };
            return Err(ResourceError::Memory {
                origin: origin.to_string(),
                estimate,
                basis,
                limit: limit.bytes,
                limit_from: limit.source.clone(),
            });
        }
    }
    if !allow.long && plan.ticks > MAX_TICKS {
        return Err(ResourceError::Ticks {
            origin: origin.to_string(),
            ticks: plan.ticks,
            basis: plan.ticks_basis.clone(),
        });
    }
    Ok(())
}

/// Check a bootstrap of `replicates` replicates of a sample of `n` values on
/// `jobs` threads: its result vector and per-thread buffers against the
/// memory limit, and its work (`replicates` · `n` values drawn and re-fitted)
/// against 10¹² (days of CPU time).
pub fn check_bootstrap(
    replicates: usize,
    n: usize,
    jobs: usize,
    allow: Allowances,
) -> Result<(), ResourceError> {
    let work = replicates as f64 * n.max(1) as f64;
    if !allow.long && work > 1e12 {
        return Err(ResourceError::Ticks {
            origin: format!("--bootstrap {replicates}"),
            ticks: replicates as u64,
            basis: format!(
                "replicates of {n} values each: {work:e} values drawn and re-fitted, more than 1e12 (days of CPU time); the bound on ticks applies to replicates of a sample that size"
            ),
        });
    }
    let estimate = BASE_BYTES + 16.0 * replicates as f64 + 64.0 * (n as f64) * jobs.max(1) as f64;
    if let (false, Some(limit)) = (allow.large, memory_limit()?)
        && estimate > limit.bytes
    {
        return Err(ResourceError::Memory {
            origin: format!("--bootstrap {replicates}"),
            estimate,
            basis: format!(
                "16 B per replicate + 64 B per value and thread ({n} values, {jobs} threads)"
            ),
            limit: limit.bytes,
            limit_from: limit.source,
        });
    }
    Ok(())
}

/// `--jobs J` is between 1 and [`MAX_JOBS`].
pub fn check_jobs(jobs: usize) -> Result<usize, JobsError> {
    if jobs == 0 {
        return Err(JobsError::Zero);
    }
    if jobs > MAX_JOBS {
        let cores = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
        return Err(JobsError::TooMany { jobs, cores });
    }
    Ok(jobs)
}

/// A `--jobs` value outside 1 to [`MAX_JOBS`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum JobsError {
    /// `--jobs 0`.
    #[error("--jobs must be ≥ 1 (got 0)")]
    Zero,
    /// More than [`MAX_JOBS`].
    #[error(
        "--jobs {jobs} is more than the {MAX_JOBS} worker threads allowed (this machine has {cores} cores; more threads than cores only add overhead)"
    )]
    TooMany {
        /// Threads asked.
        jobs: usize,
        /// Cores of this machine.
        cores: usize,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load(name: &str, sets: &[&str]) -> Scenario {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        Scenario::load(name, &sets).unwrap()
    }

    fn limit(g: f64) -> MemoryLimit {
        MemoryLimit {
            bytes: g * 1024f64.powi(3),
            source: "test".into(),
        }
    }

    #[test]
    fn sizes_parse() {
        assert_eq!(parse_size("4G"), Some(4.0 * 1024f64.powi(3)));
        assert_eq!(parse_size("512MiB"), Some(512.0 * 1024f64.powi(2)));
        assert_eq!(parse_size("1.5T"), Some(1.5 * 1024f64.powi(4)));
        assert_eq!(parse_size("1000"), Some(1000.0));
        for bad in ["", "4X", "-1G", "G", "0"] {
            assert_eq!(parse_size(bad), None, "{bad}");
        }
        assert_eq!(
            meminfo("MemTotal: 10 kB\nMemAvailable:   2048 kB\n", "MemAvailable"),
            Some(2048.0 * 1024.0)
        );
    }

    #[test]
    fn built_ins_fit_in_4_gib_and_giants_do_not() {
        let four = limit(4.0);
        for (name, _) in crate::scenario::BUILTINS {
            let s = load(name, &[]);
            let p = plan(&s);
            check(name, &p, 1, Some(&four), Allowances::default())
                .unwrap_or_else(|e| panic!("{name}: {e}"));
        }
        let giants: [(&str, &[&str]); 5] = [
            ("fbm_global", &["fiber_bundle.fibers=2147483648"]),
            ("lattice_flux_smoke", &["lattice.nx=512", "lattice.ny=512"]),
            (
                "lattice_flux_smoke",
                &["lattice.nx=2048", "lattice.ny=2048"],
            ),
            (
                // Uniform 0.2 m elements on the 240 m × 160 m domain (the notch,
                // 0.4 m, on a corner): 1200 × 800, a million elements.
                "kgd_cohesive",
                &[
                    "cohesive.mesh.x.growth=1.0",
                    "cohesive.mesh.y.growth=1.0",
                    "cohesive.mesh.x.fine_size=0.2",
                    "cohesive.mesh.y.fine_size=0.2",
                ],
            ),
            (
                "fem_dynamic_hydraulic",
                &[
                    "cohesive.mesh.x.fine_size=0.001",
                    "cohesive.mesh.y.fine_size=0.00005",
                ],
            ),
        ];
        for (name, sets) in giants {
            let s = load(name, sets);
            let e = check(name, &plan(&s), 1, Some(&four), Allowances::default()).unwrap_err();
            let m = e.to_string();
            assert!(
                m.contains("--allow-large") && m.contains("4.0 GiB (test)"),
                "{m}"
            );
            // (2³¹ fibers also plan 2³¹ ticks.)
            let large = Allowances {
                large: true,
                long: true,
            };
            assert!(check(name, &plan(&s), 1, Some(&four), large).is_ok());
        }
        // The default scenario, 8 realizations at once, does not fit in 1 GiB.
        let s = load("lattice_flux_dynamic", &[]);
        let e = check("x", &plan(&s), 8, Some(&limit(1.0)), Allowances::default()).unwrap_err();
        assert!(e.to_string().contains("× 8 runs at once"), "{e}");
    }

    #[test]
    fn tick_plans_are_bounded() {
        let cases: [(&str, &[&str], u64); 6] = [
            ("kgd_cohesive_smoke", &["drive.dt=1e-300"], u64::MAX),
            ("kgd_cohesive_smoke", &["drive.end_time=1e300"], u64::MAX),
            ("lattice_flux_smoke", &["drive.end_time=1e300"], 60),
            (
                "lattice_flux_smoke",
                &["drive.ticks=9223372036854775807"],
                9223372036854775807,
            ),
            ("beam_fig19_mid", &["time.dt=1e-12"], 50_000_000_000),
            ("fbm_global", &[], 1_000_000),
        ];
        for (name, sets, ticks) in cases {
            let p = plan(&load(name, sets));
            // ⌊end/dt⌋ is taken with a 1e-12 slack: a few ticks either way.
            assert!(p.ticks.abs_diff(ticks) <= 1, "{name} {sets:?}: {p}");
            let r = check(name, &p, 1, None, Allowances::default());
            assert_eq!(r.is_err(), ticks > MAX_TICKS, "{name}: {p}");
            if let Err(e) = r {
                assert!(e.to_string().contains("--allow-long"), "{e}");
                let long = Allowances {
                    large: false,
                    long: true,
                };
                assert!(check(name, &p, 1, None, long).is_ok());
            }
        }
    }

    #[test]
    fn jobs_and_bootstraps_are_capped() {
        assert!(check_jobs(0).is_err());
        assert_eq!(check_jobs(4), Ok(4));
        let e = check_jobs(100_000).unwrap_err().to_string();
        assert!(e.contains("--jobs 100000") && e.contains("256"), "{e}");
        let e = check_bootstrap(100_000_000_000, 100_000, 2, Allowances::default()).unwrap_err();
        assert!(e.to_string().contains("--bootstrap 100000000000"), "{e}");
        assert!(check_bootstrap(1000, 100_000, 2, Allowances::default()).is_ok());
    }
}
