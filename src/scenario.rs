//! Scenarios: TOML files (or built-ins) describing one simulation.
//!
//! ```toml
//! [scenario]
//! name = "fbm_global"
//! solver = "fiber_bundle"
//! seed = 1
//!
//! [cascade]                 # optional
//! policy = "all"            # or "extremal"
//! max_iterations = 10000000
//!
//! [drive]
//! mode = "quasistatic-extremal"   # or "schedule" with increment, ticks / end_time
//!
//! [fiber_bundle]
//! fibers = 1000000
//! load_sharing = "global"
//! threshold = { distribution = "uniform", min = 0.0, max = 1.0 }
//! ```
//!
//! Unknown keys are rejected with the file and line. Every default is filled
//! in by [`Scenario::resolved_toml`], which is what a run writes next to its
//! log and into the log header.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::kernel::{CascadeConfig, ConfigError, DriveMode};
use crate::solvers::beam::{BeamConfig, OutputConfig, TimeConfig};
use crate::solvers::cohesive::CohesiveConfig;
use crate::solvers::crack_path::CrackPathConfig;
use crate::solvers::fiber_bundle::FiberBundleConfig;
use crate::solvers::lattice::LatticeConfig;
use crate::solvers::{SOLVER_NAMES, SolverConfig, SolverSections};

/// The built-in scenarios (the files of `scenarios/`, embedded in the binary).
pub const BUILTINS: &[(&str, &str)] = &[
    (
        "beam_debond_dynamic",
        include_str!("../scenarios/beam_debond_dynamic.toml"),
    ),
    (
        "beam_fig19_low",
        include_str!("../scenarios/beam_fig19_low.toml"),
    ),
    (
        "beam_fig19_mid",
        include_str!("../scenarios/beam_fig19_mid.toml"),
    ),
    (
        "beam_fig19_high",
        include_str!("../scenarios/beam_fig19_high.toml"),
    ),
    (
        "kgd_cohesive",
        include_str!("../scenarios/kgd_cohesive.toml"),
    ),
    (
        "kgd_cohesive_smoke",
        include_str!("../scenarios/kgd_cohesive_smoke.toml"),
    ),
    ("kgd_fig5", include_str!("../scenarios/kgd_fig5.toml")),
    (
        "fem_dynamic_mechanical",
        include_str!("../scenarios/fem_dynamic_mechanical.toml"),
    ),
    (
        "fem_dynamic_mechanical_smoke",
        include_str!("../scenarios/fem_dynamic_mechanical_smoke.toml"),
    ),
    (
        "fem_dynamic_hydraulic",
        include_str!("../scenarios/fem_dynamic_hydraulic.toml"),
    ),
    (
        "fem_dynamic_hydraulic_smoke",
        include_str!("../scenarios/fem_dynamic_hydraulic_smoke.toml"),
    ),
    (
        "crack_path_kink",
        include_str!("../scenarios/crack_path_kink.toml"),
    ),
    (
        "crack_path_saturated",
        include_str!("../scenarios/crack_path_saturated.toml"),
    ),
    (
        "crack_path_kgd",
        include_str!("../scenarios/crack_path_kgd.toml"),
    ),
    (
        "crack_path_kgd_smoke",
        include_str!("../scenarios/crack_path_kgd_smoke.toml"),
    ),
    (
        "crack_path_kgd_half_smoke",
        include_str!("../scenarios/crack_path_kgd_half_smoke.toml"),
    ),
    (
        "crack_path_dynamic_hydraulic_smoke",
        include_str!("../scenarios/crack_path_dynamic_hydraulic_smoke.toml"),
    ),
    (
        "crack_path_dynamic_mechanical_smoke",
        include_str!("../scenarios/crack_path_dynamic_mechanical_smoke.toml"),
    ),
    ("fbm_global", include_str!("../scenarios/fbm_global.toml")),
    ("fbm_local", include_str!("../scenarios/fbm_local.toml")),
    ("fbm_weibull", include_str!("../scenarios/fbm_weibull.toml")),
    (
        "fbm_schedule",
        include_str!("../scenarios/fbm_schedule.toml"),
    ),
    (
        "lattice_flux_smoke",
        include_str!("../scenarios/lattice_flux_smoke.toml"),
    ),
    (
        "lattice_extremal_smoke",
        include_str!("../scenarios/lattice_extremal_smoke.toml"),
    ),
    (
        "lattice_injection_qs_1e-5",
        include_str!("../scenarios/lattice_injection_qs_1e-5.toml"),
    ),
    (
        "lattice_injection_qs_1e-4",
        include_str!("../scenarios/lattice_injection_qs_1e-4.toml"),
    ),
    (
        "lattice_injection_qs_1e-3",
        include_str!("../scenarios/lattice_injection_qs_1e-3.toml"),
    ),
    (
        "lattice_flux_dynamic",
        include_str!("../scenarios/lattice_flux_dynamic.toml"),
    ),
    (
        "lattice_pressure_dynamic",
        include_str!("../scenarios/lattice_pressure_dynamic.toml"),
    ),
    (
        "lattice_pressure_dynamic_6mpa",
        include_str!("../scenarios/lattice_pressure_dynamic_6mpa.toml"),
    ),
];

/// The scenario `rupture run` runs when given none.
pub const DEFAULT_SCENARIO: &str = "lattice_flux_dynamic";

fn default_seed() -> u64 {
    1
}

/// `[scenario]` but its `solver` (which is [`Scenario::solver`]): name,
/// description and seed.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioMeta {
    /// Name; also the default output directory `runs/<name>`.
    pub name: String,
    /// One-line description shown by `rupture scenarios`.
    pub description: String,
    /// Seed of every random stream: any u64 (see [`FileMeta::seed`]).
    pub seed: u64,
}

/// `[scenario]` as the file holds it: name, description, solver and seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FileMeta {
    /// Name; also the default output directory `runs/<name>`.
    pub name: String,
    /// One-line description shown by `rupture scenarios`.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub description: String,
    /// The solver, one of [`SOLVER_NAMES`].
    pub solver: SolverName,
    /// Seed of every random stream: any u64. TOML integers are signed 64-bit,
    /// so seeds ≥ 2⁶³ are read from and written as decimal strings
    /// (`seed = "10451216379200822465"`); smaller ones stay plain integers.
    #[serde(default = "default_seed", with = "seed_value")]
    pub seed: u64,
}

/// `[drive]` as the file holds it: the mode and the keys of every mode,
/// flat, so that a wrong value is reported at its key (`drive.dt`), and the
/// times (`dt`, `end_time`) in seconds or with a unit (`"250 ms"`). The
/// keys a mode does not take are refused by name.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveFile {
    /// `schedule` or `quasistatic-extremal`.
    pub mode: DriveModeName,
    /// Schedule: drive level before the first tick (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial: Option<f64>,
    /// Schedule: drive increment per tick.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub increment: Option<f64>,
    /// Simulation time per tick (s; default 1).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::units::option::<_, crate::units::si::Time>"
    )]
    pub dt: Option<f64>,
    /// Schedule: number of ticks.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ticks: Option<u64>,
    /// Schedule: last simulation time (s).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::units::option::<_, crate::units::si::Time>"
    )]
    pub end_time: Option<f64>,
    /// Quasi-static extremal drive: bound on the number of ticks.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_ticks: Option<u64>,
}

/// `drive.mode`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DriveModeName {
    /// [`DriveMode::Schedule`].
    Schedule,
    /// [`DriveMode::QuasistaticExtremal`].
    QuasistaticExtremal,
}

impl TryFrom<DriveFile> for DriveMode {
    type Error = ConfigError;

    fn try_from(f: DriveFile) -> Result<Self, ConfigError> {
        let refuse = |key: &str, present: bool, mode: &str| {
            if present {
                Err(ConfigError::rule(
                    format!("drive.{key}"),
                    format!("drive.{key} is not a key of drive.mode = \"{mode}\" (remove it)"),
                ))
            } else {
                Ok(())
            }
        };
        let dt = f.dt.unwrap_or(1.0);
        match f.mode {
            DriveModeName::Schedule => {
                refuse("max_ticks", f.max_ticks.is_some(), "schedule")?;
                let increment = f.increment.ok_or_else(|| {
                    ConfigError::rule(
                        "drive.increment",
                        "drive.mode = \"schedule\" needs drive.increment (the drive increment per tick; 0 holds the load constant while time advances)",
                    )
                })?;
                Ok(DriveMode::Schedule {
                    initial: f.initial.unwrap_or(0.0),
                    increment,
                    dt,
                    ticks: f.ticks,
                    end_time: f.end_time,
                })
            }
            DriveModeName::QuasistaticExtremal => {
                let mode = "quasistatic-extremal";
                refuse("initial", f.initial.is_some(), mode)?;
                refuse("increment", f.increment.is_some(), mode)?;
                refuse("ticks", f.ticks.is_some(), mode)?;
                refuse("end_time", f.end_time.is_some(), mode)?;
                Ok(DriveMode::QuasistaticExtremal {
                    dt,
                    max_ticks: f.max_ticks,
                })
            }
        }
    }
}

impl From<DriveMode> for DriveFile {
    fn from(d: DriveMode) -> Self {
        match d {
            DriveMode::Schedule {
                initial,
                increment,
                dt,
                ticks,
                end_time,
            } => DriveFile {
                mode: DriveModeName::Schedule,
                initial: Some(initial),
                increment: Some(increment),
                dt: Some(dt),
                ticks,
                end_time,
                max_ticks: None,
            },
            DriveMode::QuasistaticExtremal { dt, max_ticks } => DriveFile {
                mode: DriveModeName::QuasistaticExtremal,
                initial: None,
                increment: None,
                dt: Some(dt),
                ticks: None,
                end_time: None,
                max_ticks,
            },
        }
    }
}

/// `scenario.solver`: one of [`SOLVER_NAMES`] (anything else is refused
/// as serde refuses an unknown enum variant).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(transparent)]
pub struct SolverName(pub &'static str);

impl<'de> Deserialize<'de> for SolverName {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = SolverName;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                write!(f, "one of {}", SOLVER_NAMES.join(", "))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<SolverName, E> {
                SOLVER_NAMES
                    .iter()
                    .find(|n| **n == v)
                    .map(|n| SolverName(n))
                    .ok_or_else(|| E::unknown_variant(v, SOLVER_NAMES))
            }
        }
        d.deserialize_str(V)
    }
}

/// `scenario.seed` as TOML can hold it: an integer below 2⁶³, a decimal
/// string for any u64 (all that `realization_seed` can give).
mod seed_value {
    use serde::Serializer;
    use serde::de::{self, Deserializer, Visitor};

    /// What a seed may be, for messages.
    const VALID: &str = "an integer from 0 to 18446744073709551615 (from 2^63 = 9223372036854775808 on, a decimal string such as \"10451216379200822465\")";

    /// Below 2⁶³ a plain integer (as every seed was written before), from it on a decimal string.
    pub fn serialize<S: Serializer>(seed: &u64, s: S) -> Result<S::Ok, S::Error> {
        if i64::try_from(*seed).is_ok() {
            s.serialize_u64(*seed)
        } else {
            s.serialize_str(&seed.to_string())
        }
    }

    /// An unsigned integer or a string of decimal digits.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<u64, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = u64;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(VALID)
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<u64, E> {
                Ok(v)
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<u64, E> {
                u64::try_from(v)
                    .map_err(|_| E::custom(format!("the seed must be {VALID} (got {v})")))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<u64, E> {
                let t = v.trim();
                if !t.is_empty()
                    && t.bytes().all(|b| b.is_ascii_digit())
                    && let Ok(n) = t.parse::<u64>()
                {
                    return Ok(n);
                }
                Err(E::custom(format!(
                    "the seed must be {VALID} (got the string {})",
                    crate::units::excerpt(v)
                )))
            }
        }
        d.deserialize_any(V)
    }
}

/// A complete scenario.
///
/// In a file (and in the log header) it is a [`ScenarioFile`]: the solver
/// is named in `[scenario]` and configured by its own table; serde reads and
/// writes that layout.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ScenarioFile", into = "ScenarioFile")]
pub struct Scenario {
    /// Name, description, seed.
    pub scenario: ScenarioMeta,
    /// Cascade policy and safety bound.
    pub cascade: CascadeConfig,
    /// The slow drive (fiber bundle, lattice, cohesive; the beam uses `[time]`).
    pub drive: Option<DriveMode>,
    /// The solver and its configuration.
    pub solver: SolverConfig,
    /// `output.checkpoint_every` as given; `None`: the solver's default
    /// ([`Scenario::checkpoint_every`]).
    pub checkpoint_every: Option<u64>,
}

/// `[output]` as the file holds it: the beam's station times and, for every
/// solver, the checkpoint interval. Keys left out are left out of the
/// resolved scenario too, so that a scenario without them keeps the hash
/// (and the log header) it had before checkpoints existed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputFile {
    /// Beam: the times at which v(x) profiles are written (s).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "station_list"
    )]
    pub stations: Option<Vec<f64>>,
    /// A checkpoint frame in the log after every this many ticks (0: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub checkpoint_every: Option<u64>,
}

fn station_list<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<Vec<f64>>, D::Error> {
    crate::units::list::<_, crate::units::si::Time>(d).map(Some)
}

/// A scenario file's tables, as TOML holds them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Name, solver, seed.
    pub scenario: FileMeta,
    /// Cascade policy and safety bound.
    #[serde(default)]
    pub cascade: CascadeConfig,
    /// The slow drive (fiber bundle, lattice; the beam uses `[time]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drive: Option<DriveFile>,
    /// The fiber bundle (when `solver = "fiber_bundle"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fiber_bundle: Option<FiberBundleConfig>,
    /// The lattice (when `solver = "lattice"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lattice: Option<LatticeConfig>,
    /// The beam (when `solver = "beam"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub beam: Option<BeamConfig>,
    /// The cohesive FEM (when `solver = "cohesive"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cohesive: Option<CohesiveConfig>,
    /// The crack-path model (when `solver = "crack_path"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub crack_path: Option<CrackPathConfig>,
    /// Time stepping of a beam scenario.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<TimeConfig>,
    /// Output stations of a beam scenario; the checkpoint interval.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub output: Option<OutputFile>,
}

impl TryFrom<ScenarioFile> for Scenario {
    type Error = ConfigError;

    /// The scenario of a file whose tables configure exactly its solver.
    fn try_from(f: ScenarioFile) -> Result<Self, ConfigError> {
        let (output, checkpoint_every) = match f.output {
            Some(o) => (
                o.stations.map(|stations| OutputConfig { stations }),
                o.checkpoint_every,
            ),
            None => (None, None),
        };
        let solver = SolverConfig::from_sections(
            f.scenario.solver.0,
            SolverSections {
                fiber_bundle: f.fiber_bundle,
                lattice: f.lattice,
                beam: f.beam,
                cohesive: f.cohesive,
                crack_path: f.crack_path,
                time: f.time,
                output,
            },
        )?;
        Ok(Scenario {
            scenario: ScenarioMeta {
                name: f.scenario.name,
                description: f.scenario.description,
                seed: f.scenario.seed,
            },
            cascade: f.cascade,
            drive: f.drive.map(DriveMode::try_from).transpose()?,
            solver,
            checkpoint_every,
        })
    }
}

impl From<Scenario> for ScenarioFile {
    fn from(s: Scenario) -> Self {
        let SolverSections {
            fiber_bundle,
            lattice,
            beam,
            cohesive,
            crack_path,
            time,
            output,
        } = s.solver.sections();
        ScenarioFile {
            scenario: FileMeta {
                name: s.scenario.name,
                description: s.scenario.description,
                solver: SolverName(s.solver.name()),
                seed: s.scenario.seed,
            },
            cascade: s.cascade,
            drive: s.drive.map(DriveFile::from),
            fiber_bundle,
            lattice,
            beam,
            cohesive,
            crack_path,
            time,
            output: match (output, s.checkpoint_every) {
                (None, None) => None,
                (o, checkpoint_every) => Some(OutputFile {
                    stations: o.map(|o| o.stations),
                    checkpoint_every,
                }),
            },
        }
    }
}

/// A scenario that cannot be used, with where it came from.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{origin}: {message}")]
pub struct ScenarioError {
    /// File path, `built-in <name>` or `--set`.
    pub origin: String,
    /// What is wrong and what would be valid.
    pub message: String,
}

impl ScenarioError {
    fn new(origin: &str, message: impl Into<String>) -> Self {
        Self {
            origin: origin.to_string(),
            message: message.into(),
        }
    }
}

/// Names of the built-in scenarios.
pub fn builtin_names() -> Vec<&'static str> {
    BUILTINS.iter().map(|(n, _)| *n).collect()
}

/// Source text of a built-in scenario.
pub fn builtin(name: &str) -> Option<&'static str> {
    BUILTINS.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

impl Scenario {
    /// Parse and validate scenario text; `origin` names it in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, ScenarioError> {
        Self::from_toml_with(text, origin, &[])
    }

    /// Parse, apply `key.path=value` overrides, and validate.
    pub fn from_toml_with(
        text: &str,
        origin: &str,
        sets: &[String],
    ) -> Result<Self, ScenarioError> {
        // The tables first: one of another solver, or the other kind of time
        // stepping, is named as such before its keys are parsed (they would
        // otherwise fail as that table's missing or unknown keys).
        let mut table: toml::Table =
            toml::from_str(text).map_err(|e| ScenarioError::new(origin, toml_error(&e, text)))?;
        let solver = table
            .get("scenario")
            .and_then(|m| m.get("solver"))
            .and_then(toml::Value::as_str)
            .unwrap_or("")
            .to_string();
        if let Some(message) = table.keys().find_map(|t| foreign_table(&solver, t)) {
            return Err(ScenarioError::new(origin, message));
        }
        // The typed pass on the text itself, so errors carry the file's line numbers.
        let mut file: ScenarioFile =
            toml::from_str(text).map_err(|e| ScenarioError::new(origin, toml_error(&e, text)))?;
        if !sets.is_empty() {
            let solver = file.scenario.solver.0;
            // The file's scenario with every default filled in, for a table a
            // `--set` creates (below); `None` if the file alone is not one.
            let resolved: Option<toml::Table> = Scenario::try_from(file.clone())
                .ok()
                .and_then(|s| toml::from_str(&s.resolved_toml()).ok());
            let mut seeded = table.clone();
            for set in sets {
                let top = set
                    .split_once('=')
                    .map(|(k, _)| k.split('.').next().unwrap_or("").trim());
                let created = top.filter(|t| !table.contains_key(*t));
                apply_set(&mut table, set)?;
                if let Some(message) = created.and_then(|t| foreign_table(solver, t)) {
                    return Err(ScenarioError::new(
                        origin,
                        format!("--set {}: {message}", cut_to(set, SET_CHARS)),
                    ));
                }
                if let Some(r) = &resolved {
                    seed_created_table(&mut seeded, r, set);
                }
                apply_set(&mut seeded, set)?;
            }
            // A `--set` inside a table the file leaves at its defaults (e.g.
            // `lattice.threshold.max` with no `[lattice.threshold]`) creates
            // the table with that one key, which may not be a whole table
            // (`distribution` missing). Where the plain table does not parse,
            // the one whose created tables start from the resolved defaults
            // is taken if it does; a table that parses as given is kept so.
            let plain: Result<ScenarioFile, _> = toml::Value::Table(table).try_into();
            file = match plain {
                Ok(f) => Ok(f),
                Err(e) => toml::Value::Table(seeded).try_into().map_err(|_| e),
            }
            .map_err(|e| {
                let sets: Vec<String> = sets.iter().map(|s| cut_to(s, SET_CHARS)).collect();
                ScenarioError::new(
                    origin,
                    format!(
                        "after --set {}: {}",
                        sets.join(" --set "),
                        cut_message(&e.to_string())
                    ),
                )
            })?;
        }
        let scenario =
            Scenario::try_from(file).map_err(|m| ScenarioError::new(origin, m.to_string()))?;
        scenario
            .validate()
            .map_err(|m| ScenarioError::new(origin, m.to_string()))?;
        Ok(scenario)
    }

    /// Load a scenario from a file path or a built-in name.
    pub fn load(source: &str, sets: &[String]) -> Result<Self, ScenarioError> {
        let path = Path::new(source);
        let looks_like_path =
            source.ends_with(".toml") || source.contains('/') || source.contains('\\');
        if looks_like_path || path.exists() {
            let text = std::fs::read_to_string(path)
                .map_err(|e| ScenarioError::new(source, format!("cannot read the file: {e}")))?;
            return Self::from_toml_with(&text, source, sets);
        }
        match builtin(source) {
            Some(text) => Self::from_toml_with(text, &format!("built-in {source}"), sets),
            None => Err(ScenarioError::new(
                source,
                format!(
                    "no such file and no such built-in scenario; built-ins are: {}",
                    builtin_names().join(", ")
                ),
            )),
        }
    }

    /// Ticks between two checkpoint frames of the log (0: none):
    /// `output.checkpoint_every`, or the solver's default.
    pub fn checkpoint_every(&self) -> u64 {
        self.checkpoint_every
            .unwrap_or_else(|| self.solver.as_solver().default_checkpoint_every())
    }

    /// Check every value; the message names the key and what would be valid.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let name = &self.scenario.name;
        if name.is_empty()
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
            || name.starts_with('.')
        {
            return Err(ConfigError::rule(
                "scenario.name",
                format!(
                    "scenario.name must be a non-empty name of letters, digits, '_', '-' or '.' not starting with '.' (got {})",
                    crate::units::excerpt(name)
                ),
            ));
        }
        if name.len() > 200 {
            return Err(ConfigError::rule(
                "scenario.name",
                format!(
                    "scenario.name is {} bytes long; it names the output directory, at most 200 bytes (got {})",
                    name.len(),
                    crate::units::excerpt(name)
                ),
            ));
        }
        if self.cascade.max_iterations == 0 {
            return Err(ConfigError::rule(
                "cascade.max_iterations",
                "cascade.max_iterations must be ≥ 1 (got 0)",
            ));
        }
        let solver = self.solver.as_solver();
        if self.checkpoint_every.is_some_and(|n| n > 0) && !solver.has_checkpoints() {
            return Err(ConfigError::rule(
                "output.checkpoint_every",
                format!(
                    "the {} solver writes no checkpoints: output.checkpoint_every must be 0 (a resume re-simulates from tick 0)",
                    solver.name()
                ),
            ));
        }
        match (&self.drive, solver.implied_drive()) {
            (Some(d), None) => d.validate()?,
            (None, None) => {
                return Err(ConfigError::MissingSection {
                    section: "drive",
                    needed_by: "the scenario".into(),
                    what: "",
                });
            }
            (Some(_), Some((_, section))) => {
                return Err(ConfigError::rule(
                    "drive",
                    foreign_table(solver.name(), "drive").unwrap_or_else(|| {
                        format!(
                            "a {} scenario is driven by {section}, not [drive]",
                            solver.name()
                        )
                    }),
                ));
            }
            (None, Some(_)) => {}
        }
        solver.check(&self.drive())
    }

    /// The drive the kernel runs: `[drive]`, or the one the solver implies
    /// (a beam's `[time]`); one tick of drive level 1 for a scenario with
    /// neither (which validation refuses).
    pub fn drive(&self) -> DriveMode {
        if let Some(d) = &self.drive {
            return d.clone();
        }
        match self.solver.as_solver().implied_drive() {
            Some((drive, _)) => drive,
            None => DriveMode::Schedule {
                initial: 1.0,
                increment: 0.0,
                dt: 1.0,
                ticks: Some(1),
                end_time: None,
            },
        }
    }

    /// Times at which fields or profiles are written.
    pub fn stations(&self) -> Vec<f64> {
        self.solver.as_solver().stations()
    }

    /// The no-damage twin whose probe series a run writes beside its own
    /// (the paper's "fast consolidation" reference), when the scenario asks for one.
    pub fn reference_twin(&self) -> Option<Scenario> {
        let solver = self.solver.as_solver().reference_twin()?;
        let mut twin = self.clone();
        twin.scenario.name = format!("{}_reference", self.scenario.name);
        twin.solver = solver;
        Some(twin)
    }

    /// The memory and drive ticks one run needs ([`crate::resources::plan`]).
    pub fn resource_plan(&self) -> crate::resources::ResourcePlan {
        crate::resources::plan(self)
    }

    /// Refuse the scenario when `concurrent` runs of it at once would not fit
    /// in this machine's memory, or when it plans more than
    /// [`crate::resources::MAX_TICKS`] ticks (see [`crate::resources`]); `allow`
    /// lifts either check. Every command calls this before building a model.
    pub fn check_resources(
        &self,
        concurrent: u64,
        allow: crate::resources::Allowances,
    ) -> Result<crate::resources::ResourcePlan, crate::resources::ResourceError> {
        let plan = self.resource_plan();
        let limit = if allow.large {
            None
        } else {
            crate::resources::memory_limit()?
        };
        let origin = format!("scenario {}", self.scenario.name);
        crate::resources::check(&origin, &plan, concurrent, limit.as_ref(), allow)?;
        Ok(plan)
    }

    /// The fully resolved scenario (all defaults filled in) as TOML.
    pub fn resolved_toml(&self) -> String {
        // Serializing plain data structs to TOML cannot fail; fall back to the
        // Debug form rather than panic if a future field ever makes it.
        toml::to_string(self).unwrap_or_else(|e| format!("# cannot serialize: {e}\n# {self:?}\n"))
    }
}

/// Most characters of a source line, or of a `--set`, an error message shows.
const LINE_CHARS: usize = 120;
/// Most components of a `--set` key path.
const MAX_SET_DEPTH: usize = 16;
/// Most characters of one `--set` quoted in a message.
const SET_CHARS: usize = 120;

/// `text` cut to `max` characters, with an ellipsis and its byte length when longer.
fn cut_to(text: &str, max: usize) -> String {
    if text.chars().count() <= max {
        text.to_string()
    } else {
        let head: String = text.chars().take(max).collect();
        format!("{head}… ({} bytes)", text.len())
    }
}

/// A serde/TOML message with every quoted value (`"…"` or `` `…` ``) longer
/// than [`crate::units::QUOTE_CHARS`] cut, and every line to 1000 characters:
/// serde echoes a whole offending value, which may be 100 KB.
fn cut_message(message: &str) -> String {
    let mut out = String::with_capacity(message.len().min(4096));
    for (k, line) in message.split('\n').enumerate() {
        if k > 0 {
            out.push('\n');
        }
        let chars: Vec<char> = line.chars().collect();
        let mut cut_line = String::new();
        let mut i = 0;
        while i < chars.len() {
            let c = chars[i];
            if c == '"' || c == '`' {
                // The closing delimiter (a `\"` inside a string does not close it).
                let mut j = i + 1;
                while j < chars.len() && !(chars[j] == c && (c == '`' || chars[j - 1] != '\\')) {
                    j += 1;
                }
                let inner: String = chars[i + 1..j.min(chars.len())].iter().collect();
                cut_line.push(c);
                cut_line.push_str(&crate::units::cut(&inner));
                if j < chars.len() {
                    cut_line.push(c);
                }
                i = j + 1;
            } else {
                cut_line.push(c);
                i += 1;
            }
        }
        out.push_str(&cut_to(&cut_line, 1000));
    }
    out
}

/// A TOML error as `toml` shows it (line, column, the line, a caret, the
/// message), plus the byte offset, with the shown line cut to a window of
/// [`LINE_CHARS`] characters around the error and long quoted values cut.
fn toml_error(e: &toml::de::Error, text: &str) -> String {
    let message = cut_message(e.message().trim_end());
    let Some(span) = e.span() else {
        return cut_message(e.to_string().trim_end());
    };
    let start = span.start.min(text.len());
    let (Some(before), true) = (text.get(..start), text.is_char_boundary(start)) else {
        return cut_message(e.to_string().trim_end());
    };
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let line_no = before.matches('\n').count() + 1;
    let line_end = text[line_start..]
        .find('\n')
        .map_or(text.len(), |i| line_start + i);
    let line: Vec<char> = text[line_start..line_end]
        .trim_end_matches('\r')
        .chars()
        .collect();
    let column = before[line_start..].chars().count();
    // Window of LINE_CHARS characters starting a third of it before the error.
    let from = if line.len() <= LINE_CHARS {
        0
    } else {
        column
            .saturating_sub(LINE_CHARS / 3)
            .min(line.len() - LINE_CHARS)
    };
    let to = (from + LINE_CHARS).min(line.len());
    let mut shown: String = line[from..to].iter().collect();
    let mut caret_at = column - from.min(column);
    if from > 0 {
        shown.insert(0, '…');
        caret_at += 1;
    }
    if to < line.len() {
        shown.push('…');
    }
    let width = text
        .get(start..span.end.min(text.len()))
        .map_or(1, |s| s.chars().count())
        .clamp(1, (to.saturating_sub(column)).max(1));
    let gutter = " ".repeat(line_no.to_string().len() + 1);
    format!(
        "TOML parse error at line {line_no}, column {} (byte offset {start})\n{gutter}|\n{line_no} | {shown}\n{gutter}| {}{}\n{message}",
        column + 1,
        " ".repeat(caret_at),
        "^".repeat(width)
    )
}

/// Why a `--set` that creates the top-level table `table` cannot apply to a
/// scenario of `solver` (a table of another solver, or the other kind of
/// time stepping); `None` when the table may be created.
/// (also behind [`SolverConfig::from_sections`]' and [`Scenario::validate`]'s
/// checks of the same mismatches, so every path says it in these words; a
/// `solver` that is not a solver's name is left to the typed parse).
pub(crate) fn foreign_table(solver: &str, table: &str) -> Option<String> {
    if !SOLVER_NAMES.contains(&solver) {
        return None;
    }
    if SOLVER_NAMES.contains(&table) && table != solver {
        return Some(format!(
            "this is a {solver} scenario, it has no [{table}] table ([{table}] configures scenarios with scenario.solver = \"{table}\"; set keys under [{solver}])"
        ));
    }
    match (table, solver == "beam") {
        ("time", false) => Some(format!(
            "[time] is the time stepping of beam scenarios; a {solver} scenario is driven by [drive] (e.g. drive.dt)"
        )),
        ("drive", true) => Some(
            "a beam scenario is driven by [time] (keys mode, dt, end), not [drive] (remove [drive])"
                .to_string(),
        ),
        _ => None,
    }
}

/// Before `set` is applied to `table`: the first table of its key path
/// that `table` lacks and `resolved` has is copied from `resolved` (the
/// scenario's defaults), so that the set changes one key of it.
fn seed_created_table(table: &mut toml::Table, resolved: &toml::Table, set: &str) {
    let Some((path, _)) = set.split_once('=') else {
        return;
    };
    let keys: Vec<&str> = path.trim().split('.').map(str::trim).collect();
    let Some((_, parents)) = keys.split_last() else {
        return;
    };
    let (mut cursor, mut source) = (table, resolved);
    for k in parents {
        let Some(toml::Value::Table(default)) = source.get(*k) else {
            return;
        };
        match cursor.get(*k) {
            None => {
                cursor.insert(k.to_string(), toml::Value::Table(default.clone()));
                return;
            }
            Some(toml::Value::Table(_)) => {}
            Some(_) => return,
        }
        let Some(toml::Value::Table(next)) = cursor.get_mut(*k) else {
            return;
        };
        (cursor, source) = (next, default);
    }
}

/// Apply one `key.path=value` override to a TOML table.
fn apply_set(table: &mut toml::Table, set: &str) -> Result<(), ScenarioError> {
    let origin = format!("--set {}", cut_to(set, SET_CHARS));
    let Some((path, raw)) = set.split_once('=') else {
        return Err(ScenarioError::new(
            &origin,
            "expected key.path=value, e.g. --set fiber_bundle.fibers=1000",
        ));
    };
    let keys: Vec<&str> = path.trim().split('.').map(str::trim).collect();
    if keys.iter().any(|k| k.is_empty()) {
        return Err(ScenarioError::new(&origin, "empty key in the key path"));
    }
    if keys.len() > MAX_SET_DEPTH {
        return Err(ScenarioError::new(
            &origin,
            format!(
                "the key path has {} components; scenario keys are at most {MAX_SET_DEPTH} deep",
                keys.len()
            ),
        ));
    }
    // A TOML value if it parses as one (number, bool, string, inline table),
    // otherwise the raw text as a string.
    let value = toml::from_str::<toml::Table>(&format!("v = {}", raw.trim()))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(raw.trim().to_string()));
    let (last, parents) = keys.split_last().expect("split of a non-empty path");
    let mut cursor = table;
    for k in parents {
        let entry = cursor
            .entry(k.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cursor = match entry {
            toml::Value::Table(t) => t,
            _ => {
                return Err(ScenarioError::new(
                    &origin,
                    format!("{} is a value, not a table", cut_to(k, SET_CHARS)),
                ));
            }
        };
    }
    cursor.insert(last.to_string(), value);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solvers::lattice::config as lattice;

    #[test]
    fn builtins_parse_validate_and_round_trip() {
        for (name, text) in BUILTINS {
            let s = Scenario::from_toml(text, name).unwrap();
            assert_eq!(&s.scenario.name, name, "file name and scenario name agree");
            assert!(
                !s.scenario.description.is_empty(),
                "{name} has a description"
            );
            let again = Scenario::from_toml(&s.resolved_toml(), "resolved").unwrap();
            assert_eq!(s, again, "{name}: resolved TOML reads back identically");
        }
    }

    /// Every key of every built-in's resolved scenario can be `--set` to
    /// its own value, and the scenario stays the same: also a key of a
    /// table the file leaves at its defaults (`lattice.threshold.max` on a
    /// lattice file without `[lattice.threshold]`, which created a table
    /// without its `distribution`).
    #[test]
    fn every_resolved_key_can_be_set_to_its_own_value() {
        fn leaves(t: &toml::Table, prefix: &str, out: &mut Vec<(String, toml::Value)>) {
            for (k, v) in t {
                let path = format!("{prefix}{k}");
                match v {
                    toml::Value::Table(sub) => leaves(sub, &format!("{path}."), out),
                    _ => out.push((path, v.clone())),
                }
            }
        }
        let mut checked = 0;
        for (name, text) in BUILTINS {
            let s = Scenario::from_toml(text, name).unwrap();
            let resolved: toml::Table = toml::from_str(&s.resolved_toml()).unwrap();
            let mut keys = Vec::new();
            leaves(&resolved, "", &mut keys);
            for (path, value) in keys {
                let set = format!("{path}={value}");
                let again = Scenario::from_toml_with(text, name, std::slice::from_ref(&set))
                    .unwrap_or_else(|e| panic!("{name}: --set {set}: {e}"));
                assert_eq!(again, s, "{name}: --set {set} changed the scenario");
                checked += 1;
            }
        }
        assert!(checked > 500, "{checked} keys checked");
        // One key of a defaulted table, and a switch of its kind.
        let lattice = builtin("lattice_flux_smoke").unwrap();
        assert!(!lattice.contains("[lattice.threshold]"));
        let max =
            Scenario::from_toml_with(lattice, "l", &["lattice.threshold.max=2".into()]).unwrap();
        assert!(
            max.resolved_toml()
                .contains("distribution = \"uniform\"\nmin = 0.0\nmax = 2.0")
        );
        let weibull = [
            "lattice.threshold.distribution=weibull".to_string(),
            "lattice.threshold.shape=2".into(),
            "lattice.threshold.scale=1".into(),
        ];
        let w = Scenario::from_toml_with(lattice, "l", &weibull).unwrap();
        assert!(
            w.resolved_toml()
                .contains("distribution = \"weibull\"\nshape = 2.0\nscale = 1.0")
        );
        let half = Scenario::from_toml_with(lattice, "l", &weibull[..1]).unwrap_err();
        assert!(half.to_string().contains("shape"), "{half}");
    }

    /// A `--set` that creates another solver's table, or the other kind of
    /// time stepping, names what the scenario uses instead of failing on the
    /// new table's missing keys; a table the scenario may have is created.
    #[test]
    fn set_creating_a_foreign_table_says_what_the_scenario_uses() {
        let err = |name: &str, set: &str| {
            Scenario::from_toml_with(builtin(name).unwrap(), name, &[set.into()])
                .unwrap_err()
                .to_string()
        };
        let e = err("beam_debond_dynamic", "drive.dt=1e-5");
        assert!(
            e.contains("--set drive.dt=1e-5") && e.contains("driven by [time]"),
            "{e}"
        );
        // The same in a file: its [drive] is named before its keys are read.
        let text = format!(
            "{}\n[drive]\ndt = 1.0\n",
            builtin("beam_debond_dynamic").unwrap()
        );
        let e = Scenario::from_toml(&text, "b.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("b.toml: a beam scenario is driven by [time]"),
            "{e}"
        );
        let e = err("fbm_global", "time.dt=1");
        assert!(e.contains("driven by [drive]"), "{e}");
        let e = err("fbm_global", "lattice.nx=3");
        assert!(
            e.contains("fiber_bundle scenario") && e.contains("no [lattice] table"),
            "{e}"
        );
        let s = Scenario::from_toml_with(
            builtin("fbm_global").unwrap(),
            "t",
            &["output.checkpoint_every=5".into()],
        )
        .unwrap();
        assert_eq!(s.checkpoint_every(), 5);
        let s = Scenario::from_toml_with(
            builtin("beam_debond_dynamic").unwrap(),
            "t",
            &["time.dt=2e-5".into()],
        )
        .unwrap();
        match s.drive() {
            DriveMode::Schedule { dt, .. } => assert_eq!(dt, 2e-5),
            d => panic!("{d:?}"),
        }
    }

    /// A schedule that would run no tick is refused, naming both keys.
    #[test]
    fn an_end_time_shorter_than_one_tick_is_refused() {
        let e = Scenario::from_toml_with(
            builtin("kgd_cohesive_smoke").unwrap(),
            "t",
            &["drive.end_time=0.05".into()],
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("drive.end_time = 0.05") && e.contains("drive.dt = 0.2"),
            "{e}"
        );
    }

    #[test]
    fn set_overrides_values() {
        let s = Scenario::from_toml_with(
            builtin("fbm_global").unwrap(),
            "t",
            &["fiber_bundle.fibers=123".into(), "scenario.seed=9".into()],
        )
        .unwrap();
        assert_eq!(s.solver.fiber_bundle().unwrap().fibers, 123);
        assert_eq!(s.scenario.seed, 9);
    }

    /// `text` with each `(key line, replacement)` substituted once.
    fn edited(text: &str, edits: &[(&str, &str)]) -> String {
        let mut t = text.to_string();
        for (old, new) in edits {
            assert_eq!(t.matches(old).count(), 1, "`{old}` occurs once");
            t = t.replacen(old, new, 1);
        }
        t
    }

    #[test]
    fn values_with_units_give_the_same_scenario_as_plain_numbers() {
        // Every key of each built-in rewritten in other units of its
        // dimension: the parsed scenarios are equal, bit for bit.
        let cases: [(&str, &[(&str, &str)]); 3] = [
            (
                "lattice_flux_dynamic",
                &[
                    (
                        "nx = 64",
                        "nx = 64\ncell_size = \"1e-3 m\"\nmodulus = \"0.1 GPa\"\nconductivity = \"1e-15 m^2/(Pa*s)\"\nsolid_density = \"2650 kg/m^3\"\nfluid_density = \"1 g/cm^3\"\nprobes = [[\"1 cm\", \"20000 um\"]]\nboundary.top = { p = \"0.2 MPa\", traction = [\"0 Pa\", \"-1e5 Pa\"] }",
                    ),
                    (
                        "stations = [30.0, 60.0, 90.0]",
                        "stations = [\"0.5 min\", \"60000 ms\", \"90 s\"]",
                    ),
                    (
                        "value = 3e-2 }",
                        "value = \"3e-11 m^3/s\", at = [\"3.2 cm\", \"32 mm\"] }",
                    ),
                ],
            ),
            (
                "beam_fig19_mid",
                &[
                    ("length = 1.0", "length = \"100 cm\""),
                    ("crack_length = 0.2", "crack_length = \"200 mm\""),
                    ("EJ = 10.0", "EJ = \"1e7 N*mm^2\""),
                    ("rho_A = 1.0", "rho_A = \"1 g/mm\""),
                    (
                        "foundation_stiffness = 1.0e6",
                        "foundation_stiffness = \"1 MPa\"",
                    ),
                    ("q_max = 30.0", "q_max = \"0.03 kN/m\""),
                    ("ramp_time = 0.01 ", "ramp_time = \"10 ms\" "),
                    ("threshold = 1.0e-4", "threshold = \"0.1 mm\""),
                    ("dt = 1.0e-5", "dt = \"10 us\""),
                    ("end = 0.05", "end = \"50 ms\""),
                    (
                        "stations = [0.005, 0.02, 0.04]",
                        "stations = [\"5 ms\", \"20 ms\", \"40 ms\"]",
                    ),
                ],
            ),
            (
                "kgd_cohesive_smoke",
                &[
                    ("shear_modulus = 6.0e9 ", "shear_modulus = \"6 GPa\" "),
                    ("mobility = 1.0e-18 ", "mobility = \"1e-6 mm^4/(N*s)\" "),
                    ("density = 2400.0", "density = \"2.4 t/m^3\""),
                    ("viscosity = 1.0e-3 ", "viscosity = \"1 Pa*ms\" "),
                    ("notch = 0.4 ", "notch = \"40 cm\" "),
                    ("injection = 1.0e-4 ", "injection = \"100 mm^2/s\" "),
                    ("stations = [4.0]", "stations = [\"4000 ms\"]"),
                    (
                        "tensile_strength = 1.0e6, fracture_energy = 20.0",
                        "tensile_strength = \"1 MPa\", fracture_energy = \"0.02 N/mm\"",
                    ),
                    ("fine_size = 0.2", "fine_size = \"20 cm\""),
                    ("fine_length = 0.4", "fine_length = \"400 mm\""),
                ],
            ),
        ];
        for (name, edits) in cases {
            let text = builtin(name).unwrap();
            let plain = Scenario::from_toml(text, name).unwrap();
            let with_units = Scenario::from_toml(&edited(text, edits), name).unwrap();
            if name == "lattice_flux_dynamic" {
                // The lattice twin adds keys the built-in leaves at their defaults; compare those.
                let (p, u) = (
                    plain.solver.lattice().cloned().unwrap(),
                    with_units.solver.lattice().cloned().unwrap(),
                );
                assert_eq!(
                    (u.cell_size, u.modulus, u.conductivity),
                    (p.cell_size, p.modulus, p.conductivity)
                );
                assert_eq!(
                    (u.solid_density, u.fluid_density),
                    (p.solid_density, p.fluid_density)
                );
                assert_eq!(u.stations, p.stations);
                assert_eq!(u.probes, vec![[10.0, 20.0]]);
                assert_eq!(u.boundary.top.p, lattice::PressureBc::Value(0.2));
                assert_eq!(u.boundary.top.traction, Some([0.0, -0.1]));
                assert_eq!(
                    u.sources,
                    vec![lattice::Source::Flux {
                        value: 3e-2,
                        at: Some([32.0, 32.0])
                    }]
                );
            } else {
                assert_eq!(plain, with_units, "{name}");
            }
        }
    }
}
