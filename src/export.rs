//! `rupture export`: a run's rupture events and drive ticks as tables for
//! the Python ecosystem (pandas, polars, pyarrow), in Parquet or CSV.
//!
//! # Contract
//!
//! **Events table**: one row per rupture event, in log order (tick by
//! tick, and inside a tick in the order the events were applied):
//!
//! | column | type | nullable | content |
//! |---|---|---|---|
//! | `tick` | u64 | no | drive tick of the event (from 1) |
//! | `iteration` | u32 | no | rupture iteration inside the tick (from 1) |
//! | `element` | u64 | no | element id |
//! | `stress` | f64 | no | the element's stress measure when its exceedance was detected |
//! | `threshold` | f64 | no | the threshold it exceeded |
//! | `damage_after` | u32 | no | damage events of the element, this one included |
//! | `stiffness_after` | f64 | no | the element's stiffness after the event (0 when broken) |
//! | `new_threshold` | f64 | **yes** | the threshold drawn after the event; null when the element broke for good or the model does not anneal |
//! | `time` | f64 | no | simulation time of the tick |
//! | `load` | f64 | no | drive level of the tick |
//! | `x`, `y` | f64 | no | the element's position ([`ModelOutput::element_positions`](crate::output::ModelOutput::element_positions)) |
//!
//! **Ticks table**: one row per drive tick, quiet ticks included, in log
//! order: `tick` (u64), `time` (f64), `load` (f64), `trigger` (u64,
//! nullable: the element an extremal drive raised the load to break, null
//! for a schedule drive), `iterations` (u32: the avalanche's duration),
//! `size` (u64: its rupture events), then one f64 column per observable,
//! named as in the log header (the columns of `avalanches.csv`).
//!
//! Every value is the log's own: floats are copied bit for bit, nothing is
//! recomputed. Element positions come from the model built from the log
//! header ([`crate::replay::simulation_of`]: construction only, no
//! simulation), in the model's length unit:
//!
//! * lattice: the midpoint of the truss (mm);
//! * beam: the centre of the bond's element along the beam (m), y = 0;
//! * cohesive FEM: the midpoint of the interface segment on the crack line (m), y = 0;
//! * crack path: the tip's position at the start, a tip of the initial notch (m);
//! * fiber bundle: x = the fiber's index i, which is also its place on the
//!   ring under local sharing (fibers i and i ± 1 mod N are neighbours), y = 0.
//!
//! **Units** are the solver's ([`units_of`]): lattice mm, N, MPa, s; beam
//! and cohesive FEM SI; the fiber bundle is dimensionless (loads per fiber
//! in the units of its thresholds). A dimensionless column has unit `1`.
//!
//! **Parquet** (the format is chosen by the extension, `.parquet` or
//! `.csv`): written with arrow-rs, Snappy-compressed. Each field carries
//! the metadata `unit` and `description`; the schema and the file carry the
//! key-value metadata `rupture.version` (of the exporting binary),
//! `rupture.log_version` (of the binary that wrote the log),
//! `rupture.table` (`events` or `ticks`), `rupture.scenario`,
//! `rupture.scenario_hash` (16 hex digits), `rupture.seed` (decimal),
//! `rupture.model`, `rupture.unit_system` and `rupture.complete` (`true`
//! when the log has its end frame and no damage).
//!
//! **CSV**: a header line with the column names above, then one line per
//! row; floats are written in Rust's shortest round-trip form, so they read
//! back bit for bit; a null is an empty field. Units, types, descriptions
//! and the same metadata go to the sidecar `<stem>.columns.json` beside the
//! file (`events.csv` → `events.columns.json`), so both formats share the
//! column names.
//!
//! **Files**: an existing output (or CSV sidecar) is refused unless `force`;
//! the input log is never an output, not even with `force`; two outputs
//! must differ. Each file is written atomically (a synced temporary file
//! beside it, then a rename). A damaged or unfinished log exports its
//! readable part; the caller warns and exits 1.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::{ArrayRef, Float64Array, RecordBatch, UInt32Array, UInt64Array};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::ArrowWriter;
use parquet::basic::Compression;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;

use crate::kernel::log::LogContents;
use crate::replay::{ReplayError, simulation_of};

/// Why an export failed.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The output's extension names no format this command writes.
    #[error("{}: unknown output format; the file name must end in .parquet or .csv", .0.display())]
    Format(PathBuf),
    /// The output exists and `--force` was not given.
    #[error("{}: exists; rupture does not overwrite it (remove it, choose another file, or pass --force)", .0.display())]
    Exists(PathBuf),
    /// The output is a directory.
    #[error("{}: is a directory; give a file name ending in .parquet or .csv", .0.display())]
    Directory(PathBuf),
    /// The output's directory does not exist.
    #[error("{}: its directory does not exist", .0.display())]
    NoDirectory(PathBuf),
    /// The output is the input log.
    #[error("{}: is the input log; rupture never writes onto it", .0.display())]
    OntoInput(PathBuf),
    /// Two outputs are the same file.
    #[error("{}: is given for two outputs; choose distinct files", .0.display())]
    SameOutput(PathBuf),
    /// The model cannot be built from the log header.
    #[error("cannot build the model from the log header: {0}")]
    Model(#[from] ReplayError),
    /// The log's model is one this build has no units for.
    #[error("model {0}: this build of rupture knows no units for it")]
    UnknownModel(String),
    /// The model gives no element positions, or not one per element.
    #[error("model {model}: {what}")]
    Positions {
        /// The model.
        model: String,
        /// What is wrong.
        what: String,
    },
    /// An event names an element the model does not have.
    #[error("tick {tick}: an event names element {element}, but the model has {count} elements")]
    Element {
        /// The tick of the event.
        tick: u64,
        /// The element id.
        element: u64,
        /// The model's element count.
        count: usize,
    },
    /// An observable this module has no unit for, or a name that clashes with a column.
    #[error("model {model}, observable {name:?}: {what}")]
    Observable {
        /// The model.
        model: String,
        /// The observable's name.
        name: String,
        /// What is wrong.
        what: String,
    },
    /// Arrow or Parquet refused the table.
    #[error("{}: cannot encode the table as Parquet: {message}", .path.display())]
    Parquet {
        /// The output.
        path: PathBuf,
        /// The encoder's message.
        message: String,
    },
    /// Writing a file failed.
    #[error(transparent)]
    Io(#[from] crate::output::fs::FsError),
}

impl ExportError {
    /// Exit status: 2 for bad input (flags, files, an unusable log), 1 for a failure while writing.
    pub fn exit_code(&self) -> u8 {
        match self {
            ExportError::Parquet { .. } | ExportError::Io(_) => 1,
            _ => 2,
        }
    }
}

/// The file formats `rupture export` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Apache Parquet (arrow-rs, Snappy).
    Parquet,
    /// CSV with a `<stem>.columns.json` sidecar.
    Csv,
}

impl Format {
    /// The format a file name asks for, by its extension (case-insensitive).
    pub fn of(path: &Path) -> Result<Format, ExportError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("parquet") => Ok(Format::Parquet),
            Some("csv") => Ok(Format::Csv),
            _ => Err(ExportError::Format(path.to_path_buf())),
        }
    }
}

/// What to export where.
#[derive(Debug, Clone)]
pub struct ExportOptions {
    /// The events table.
    pub events: PathBuf,
    /// The ticks table, if wanted.
    pub ticks: Option<PathBuf>,
    /// Replace existing output files.
    pub force: bool,
    /// What the log's scenario may exceed (`--allow-large`, `--allow-long`).
    pub allow: crate::resources::Allowances,
}

/// What an export wrote.
#[derive(Debug, Clone)]
pub struct Exported {
    /// Rows of the events table.
    pub events: u64,
    /// Rows of the ticks table (0 when not written).
    pub ticks: u64,
    /// Every file written, tables and sidecars.
    pub files: Vec<PathBuf>,
    /// True when the log was complete (end frame, no damage).
    pub complete: bool,
}

/// Units of one model's columns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Units {
    /// The solver's unit system, as written to the metadata.
    pub system: &'static str,
    /// `stress`, `threshold`, `new_threshold`.
    pub stress: &'static str,
    /// What the stress column measures.
    pub stress_meaning: &'static str,
    /// What the threshold columns are.
    pub threshold_meaning: &'static str,
    /// `stiffness_after`.
    pub stiffness: &'static str,
    /// What the stiffness column measures.
    pub stiffness_meaning: &'static str,
    /// `time`.
    pub time: &'static str,
    /// `load`.
    pub load: &'static str,
    /// What the drive level is.
    pub load_meaning: &'static str,
    /// `x`, `y`.
    pub length: &'static str,
    /// Where the position is.
    pub position_meaning: &'static str,
}

/// The units of `model`'s columns; `None` for a model this module does not know.
pub fn units_of(model: &str) -> Option<Units> {
    match model {
        "lattice" => Some(Units {
            system: "mm, N, MPa, s (mass in t)",
            stress: "MPa",
            stress_meaning: "truss axial stress, |σ| or σ by lattice.criterion",
            threshold_meaning: "the truss's strength",
            stiffness: "MPa",
            stiffness_meaning: "truss modulus E",
            time: "s",
            load: "1",
            load_meaning: "drive level, multiplying the sources and tractions",
            length: "mm",
            position_meaning: "truss midpoint",
        }),
        "beam" => Some(Units {
            system: "SI (m, kg, s, N, Pa)",
            stress: "m",
            stress_meaning: "bond opening, the larger nodal deflection of its element",
            threshold_meaning: "the opening at the end of the bond's cohesive-law branch",
            stiffness: "N/m^2",
            stiffness_meaning: "slope of the bond's cohesive-law branch (0 when released)",
            time: "s",
            load: "1",
            load_meaning: "drive level (constant 1 for a beam)",
            length: "m",
            position_meaning: "centre of the bond's element along the beam (y = 0)",
        }),
        "cohesive" => Some(Units {
            system: "SI (m, kg, s, N, Pa)",
            stress: "Pa",
            stress_meaning: "largest principal effective stress σ′₁ at the tip",
            threshold_meaning: "the tensile strength f_t",
            stiffness: "Pa/m",
            stiffness_meaning: "segment stiffness after its release into the cohesive zone (0)",
            time: "s",
            load: "1",
            load_meaning: "drive level, multiplying the loading",
            length: "m",
            position_meaning: "midpoint of the interface segment on the crack line (y = 0)",
        }),
        "crack_path" => Some(Units {
            system: "SI (m, kg, s, N, Pa)",
            stress: "Pa",
            stress_meaning: "largest principal stress σ₁ on the tip ring at the hoop-stress maximum",
            threshold_meaning: "the tensile strength f_t",
            stiffness: "1",
            stiffness_meaning: "1 while the run goes on, 0 at the advance that ends it",
            time: "s",
            load: "1",
            load_meaning: "drive level, multiplying the far-field stress",
            length: "m",
            position_meaning: "the tip's current position",
        }),
        "fiber_bundle" => Some(Units {
            system: "dimensionless (loads per fiber, in the units of the thresholds)",
            stress: "1",
            stress_meaning: "load carried by the fiber",
            threshold_meaning: "the fiber's strength",
            stiffness: "1",
            stiffness_meaning: "fiber stiffness (1 intact, 0 broken)",
            time: "1",
            load: "1",
            load_meaning: "force per original fiber, F/N",
            length: "1",
            position_meaning: "fiber index, its place on the ring (y = 0)",
        }),
        _ => None,
    }
}

/// Unit of observable `name` of `model`; `None` when this module does not know it.
pub fn observable_unit(model: &str, name: &str) -> Option<&'static str> {
    match (model, name) {
        ("lattice", "broken_fraction") => Some("1"),
        ("lattice", n) if n.starts_with("p_") => Some("MPa"),
        ("lattice", n) if n.starts_with("u_") => Some("mm"),
        ("beam", "interface") => Some("m"),
        ("beam", "velocity") => Some("m/s"),
        ("cohesive", "crack_length" | "cmod" | "released_length") => Some("m"),
        ("cohesive", "mouth_pressure" | "notch_pressure") => Some("Pa"),
        ("cohesive", "advances") => Some("1"),
        ("cohesive", "advance_angle_deg") => Some("deg"),
        ("fiber_bundle", "intact_fraction") => Some("1"),
        ("crack_path", "crack_length" | "crack_length_cohesive" | "cmod" | "x" | "y") => Some("m"),
        ("crack_path", n) if n.starts_with("tip") && (n.ends_with("_x") || n.ends_with("_y")) => {
            Some("m")
        }
        ("crack_path", "advances" | "tip" | "load") => Some("1"),
        ("crack_path", "kink_deg" | "angle_deg") => Some("deg"),
        ("crack_path", "mouth_pressure" | "tip_pressure" | "notch_pressure") => Some("Pa"),
        _ => None,
    }
}

/// The values of one column.
#[derive(Debug, Clone, PartialEq)]
pub enum Values {
    /// Unsigned 32-bit integers.
    U32(Vec<u32>),
    /// Unsigned 64-bit integers.
    U64(Vec<u64>),
    /// Unsigned 64-bit integers with nulls.
    OptU64(Vec<Option<u64>>),
    /// Doubles.
    F64(Vec<f64>),
    /// Doubles with nulls.
    OptF64(Vec<Option<f64>>),
}

impl Values {
    fn len(&self) -> usize {
        match self {
            Values::U32(v) => v.len(),
            Values::U64(v) => v.len(),
            Values::OptU64(v) => v.len(),
            Values::F64(v) => v.len(),
            Values::OptF64(v) => v.len(),
        }
    }

    fn data_type(&self) -> (DataType, bool, &'static str) {
        match self {
            Values::U32(_) => (DataType::UInt32, false, "uint32"),
            Values::U64(_) => (DataType::UInt64, false, "uint64"),
            Values::OptU64(_) => (DataType::UInt64, true, "uint64"),
            Values::F64(_) => (DataType::Float64, false, "float64"),
            Values::OptF64(_) => (DataType::Float64, true, "float64"),
        }
    }

    fn array(&self) -> ArrayRef {
        match self {
            Values::U32(v) => Arc::new(UInt32Array::from(v.clone())),
            Values::U64(v) => Arc::new(UInt64Array::from(v.clone())),
            Values::OptU64(v) => Arc::new(UInt64Array::from(v.clone())),
            Values::F64(v) => Arc::new(Float64Array::from(v.clone())),
            Values::OptF64(v) => Arc::new(Float64Array::from(v.clone())),
        }
    }

    /// Row `i` as a CSV field (empty for a null; floats in shortest round-trip form).
    fn csv_field(&self, i: usize) -> String {
        let opt = |x: Option<String>| x.unwrap_or_default();
        match self {
            Values::U32(v) => v[i].to_string(),
            Values::U64(v) => v[i].to_string(),
            Values::OptU64(v) => opt(v[i].map(|x| x.to_string())),
            Values::F64(v) => v[i].to_string(),
            Values::OptF64(v) => opt(v[i].map(|x| x.to_string())),
        }
    }
}

/// One column of a table.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    /// Column name.
    pub name: String,
    /// Unit (`1` when dimensionless).
    pub unit: String,
    /// What the column holds.
    pub description: String,
    /// The values.
    pub values: Values,
}

/// A table to write: named columns of equal length plus file-level metadata.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// The columns, in order.
    pub columns: Vec<Column>,
    /// File-level key-value metadata.
    pub metadata: Vec<(String, String)>,
}

impl Table {
    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, |c| c.values.len())
    }
}

fn column(name: &str, unit: &str, description: &str, values: Values) -> Column {
    Column {
        name: name.to_string(),
        unit: unit.to_string(),
        description: description.to_string(),
        values,
    }
}

/// File-level metadata of a table of `contents`.
fn metadata(contents: &LogContents, table: &str, units: &Units) -> Vec<(String, String)> {
    let h = &contents.header;
    [
        ("rupture.version", env!("CARGO_PKG_VERSION").to_string()),
        ("rupture.log_version", h.crate_version.clone()),
        ("rupture.table", table.to_string()),
        ("rupture.scenario", h.scenario_name.clone()),
        ("rupture.scenario_hash", format!("{:016x}", h.scenario_hash)),
        ("rupture.seed", h.seed.to_string()),
        ("rupture.model", h.model.clone()),
        ("rupture.unit_system", units.system.to_string()),
        ("rupture.complete", contents.is_complete().to_string()),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect()
}

fn units_for(model: &str) -> Result<Units, ExportError> {
    units_of(model).ok_or_else(|| ExportError::UnknownModel(model.to_string()))
}

/// The events table of `contents`, with the element positions `positions` (one per element).
pub fn events_table(contents: &LogContents, positions: &[[f64; 2]]) -> Result<Table, ExportError> {
    let model = contents.header.model.as_str();
    let u = units_for(model)?;
    let n: usize = contents.ticks.iter().map(|t| t.events.len()).sum();
    let mut tick = Vec::with_capacity(n);
    let mut iteration = Vec::with_capacity(n);
    let mut element = Vec::with_capacity(n);
    let mut stress = Vec::with_capacity(n);
    let mut threshold = Vec::with_capacity(n);
    let mut damage = Vec::with_capacity(n);
    let mut stiffness = Vec::with_capacity(n);
    let mut new_threshold = Vec::with_capacity(n);
    let mut time = Vec::with_capacity(n);
    let mut load = Vec::with_capacity(n);
    let mut x = Vec::with_capacity(n);
    let mut y = Vec::with_capacity(n);
    for t in &contents.ticks {
        for e in &t.events {
            let p = usize::try_from(e.element)
                .ok()
                .and_then(|k| positions.get(k))
                .ok_or(ExportError::Element {
                    tick: t.tick,
                    element: e.element,
                    count: positions.len(),
                })?;
            tick.push(e.tick);
            iteration.push(e.iteration);
            element.push(e.element);
            stress.push(e.stress);
            threshold.push(e.threshold);
            damage.push(e.damage_after);
            stiffness.push(e.stiffness_after);
            new_threshold.push(e.new_threshold);
            time.push(t.time);
            load.push(t.load);
            x.push(p[0]);
            y.push(p[1]);
        }
    }
    let stress_doc = format!(
        "the element's stress measure when its exceedance was detected: {}",
        u.stress_meaning
    );
    let columns = vec![
        column("tick", "1", "drive tick (from 1)", Values::U64(tick)),
        column(
            "iteration",
            "1",
            "rupture iteration inside the tick (from 1)",
            Values::U32(iteration),
        ),
        column("element", "1", "element id", Values::U64(element)),
        column("stress", u.stress, &stress_doc, Values::F64(stress)),
        column(
            "threshold",
            u.stress,
            &format!("the threshold the stress exceeded: {}", u.threshold_meaning),
            Values::F64(threshold),
        ),
        column(
            "damage_after",
            "1",
            "damage events of the element, this one included",
            Values::U32(damage),
        ),
        column(
            "stiffness_after",
            u.stiffness,
            &format!("{} after the event", u.stiffness_meaning),
            Values::F64(stiffness),
        ),
        column(
            "new_threshold",
            u.stress,
            &format!(
                "the threshold drawn after the event ({}); null when the element broke for good or the model does not anneal",
                u.threshold_meaning
            ),
            Values::OptF64(new_threshold),
        ),
        column(
            "time",
            u.time,
            "simulation time of the tick",
            Values::F64(time),
        ),
        column("load", u.load, u.load_meaning, Values::F64(load)),
        column(
            "x",
            u.length,
            &format!("x of the element: {}", u.position_meaning),
            Values::F64(x),
        ),
        column(
            "y",
            u.length,
            &format!("y of the element: {}", u.position_meaning),
            Values::F64(y),
        ),
    ];
    Ok(Table {
        columns,
        metadata: metadata(contents, "events", &u),
    })
}

/// The ticks table of `contents`: one row per tick, the observables last.
pub fn ticks_table(contents: &LogContents) -> Result<Table, ExportError> {
    let h = &contents.header;
    let u = units_for(&h.model)?;
    let ticks = &contents.ticks;
    let mut columns = vec![
        column(
            "tick",
            "1",
            "drive tick (from 1)",
            Values::U64(ticks.iter().map(|t| t.tick).collect()),
        ),
        column(
            "time",
            u.time,
            "simulation time of the tick",
            Values::F64(ticks.iter().map(|t| t.time).collect()),
        ),
        column(
            "load",
            u.load,
            u.load_meaning,
            Values::F64(ticks.iter().map(|t| t.load).collect()),
        ),
        column(
            "trigger",
            "1",
            "the element an extremal drive raised the load to break; null for a schedule drive",
            Values::OptU64(ticks.iter().map(|t| t.trigger).collect()),
        ),
        column(
            "iterations",
            "1",
            "rupture iterations of the tick's avalanche (its duration; 0 for a quiet tick)",
            Values::U32(ticks.iter().map(|t| t.iterations).collect()),
        ),
        column(
            "size",
            "1",
            "rupture events of the tick (the avalanche size)",
            Values::U64(ticks.iter().map(|t| t.size() as u64).collect()),
        ),
    ];
    for (k, name) in h.observable_names.iter().enumerate() {
        let bad = |what: &str| ExportError::Observable {
            model: h.model.clone(),
            name: name.clone(),
            what: what.to_string(),
        };
        if columns.iter().any(|c| &c.name == name) {
            return Err(bad("has the name of another column"));
        }
        if name.is_empty() || name.chars().any(|c| matches!(c, ',' | '"' | '\n' | '\r')) {
            return Err(bad(
                "is not a valid column name (empty, or a comma, quote or line break in it)",
            ));
        }
        let unit = observable_unit(&h.model, name)
            .ok_or_else(|| bad("this build of rupture knows no unit for it"))?;
        let mut values = Vec::with_capacity(ticks.len());
        for t in ticks {
            let v = t.observables.get(k).copied().ok_or_else(|| {
                bad(&format!(
                    "tick {} records {} observables, the header names {}",
                    t.tick,
                    t.observables.len(),
                    h.observable_names.len()
                ))
            })?;
            values.push(v);
        }
        columns.push(column(
            name,
            unit,
            "observable after the tick's cascade (as in avalanches.csv)",
            Values::F64(values),
        ));
    }
    Ok(Table {
        columns,
        metadata: metadata(contents, "ticks", &u),
    })
}

/// The table as a Parquet file (arrow-rs, Snappy), with field and file metadata.
pub fn to_parquet(table: &Table, path: &Path) -> Result<Vec<u8>, ExportError> {
    let fail = |e: &dyn std::fmt::Display| ExportError::Parquet {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let fields: Vec<Field> = table
        .columns
        .iter()
        .map(|c| {
            let (ty, nullable, _) = c.values.data_type();
            Field::new(&c.name, ty, nullable).with_metadata(HashMap::from([
                ("unit".to_string(), c.unit.clone()),
                ("description".to_string(), c.description.clone()),
            ]))
        })
        .collect();
    let schema = Arc::new(Schema::new_with_metadata(
        fields,
        table
            .metadata
            .iter()
            .cloned()
            .collect::<HashMap<String, String>>(),
    ));
    let arrays = table.columns.iter().map(|c| c.values.array()).collect();
    let batch = RecordBatch::try_new(schema.clone(), arrays).map_err(|e| fail(&e))?;
    let props = WriterProperties::builder()
        .set_compression(Compression::SNAPPY)
        .build();
    let mut writer = ArrowWriter::try_new(Vec::new(), schema, Some(props)).map_err(|e| fail(&e))?;
    for (k, v) in &table.metadata {
        writer.append_key_value_metadata(KeyValue::new(k.clone(), v.clone()));
    }
    writer.write(&batch).map_err(|e| fail(&e))?;
    writer.into_inner().map_err(|e| fail(&e))
}

/// The table as CSV: a header of the column names, one line per row.
pub fn to_csv(table: &Table) -> Vec<u8> {
    let mut out = String::new();
    let names: Vec<&str> = table.columns.iter().map(|c| c.name.as_str()).collect();
    out.push_str(&names.join(","));
    out.push('\n');
    for i in 0..table.rows() {
        for (k, c) in table.columns.iter().enumerate() {
            if k > 0 {
                out.push(',');
            }
            out.push_str(&c.values.csv_field(i));
        }
        out.push('\n');
    }
    out.into_bytes()
}

/// The CSV sidecar: the metadata and each column's type, nullability, unit and description.
pub fn columns_json(table: &Table) -> Vec<u8> {
    let columns: Vec<serde_json::Value> = table
        .columns
        .iter()
        .map(|c| {
            let (_, nullable, ty) = c.values.data_type();
            serde_json::json!({
                "name": c.name,
                "type": ty,
                "nullable": nullable,
                "unit": c.unit,
                "description": c.description,
            })
        })
        .collect();
    let metadata: serde_json::Map<String, serde_json::Value> = table
        .metadata
        .iter()
        .map(|(k, v)| (k.clone(), serde_json::Value::String(v.clone())))
        .collect();
    let doc = serde_json::json!({ "metadata": metadata, "columns": columns });
    let mut text = serde_json::to_string_pretty(&doc).unwrap_or_default();
    text.push('\n');
    text.into_bytes()
}

pub use crate::output::columns::sidecar_of;

/// Check the outputs before anything is read or written: not the input log
/// `log`, not a directory, known formats, existing directories, distinct
/// files (CSV sidecars included), and no existing file unless `force`.
pub fn check_outputs(log: &Path, opts: &ExportOptions) -> Result<(), ExportError> {
    let input = crate::output::fs::resolved(log);
    let mut seen: Vec<PathBuf> = Vec::new();
    for table in std::iter::once(&opts.events).chain(&opts.ticks) {
        let r = crate::output::fs::resolved(table);
        if r == input {
            return Err(ExportError::OntoInput(table.clone()));
        }
        if r.is_dir() {
            return Err(ExportError::Directory(table.clone()));
        }
        let mut files = vec![table.clone()];
        if Format::of(table)? == Format::Csv {
            files.push(sidecar_of(table));
        }
        for path in files {
            let r = crate::output::fs::resolved(&path);
            if r == input {
                return Err(ExportError::OntoInput(path));
            }
            if seen.contains(&r) {
                return Err(ExportError::SameOutput(path));
            }
            if r.is_dir() {
                return Err(ExportError::Directory(path));
            }
            if !r.parent().is_some_and(Path::is_dir) {
                return Err(ExportError::NoDirectory(path));
            }
            if path.exists() && !opts.force {
                return Err(ExportError::Exists(path));
            }
            seen.push(r);
        }
    }
    Ok(())
}

/// Write `table` to `path` in the format its extension names (atomically;
/// for CSV the sidecar first); returns the files written.
fn write_table(table: &Table, path: &Path) -> Result<Vec<PathBuf>, ExportError> {
    use crate::output::fs::write_atomic;
    match Format::of(path)? {
        Format::Parquet => {
            write_atomic(path, &to_parquet(table, path)?)?;
            Ok(vec![path.to_path_buf()])
        }
        Format::Csv => {
            let sidecar = sidecar_of(path);
            write_atomic(&sidecar, &columns_json(table))?;
            write_atomic(path, &to_csv(table))?;
            Ok(vec![path.to_path_buf(), sidecar])
        }
    }
}

/// Export the readable part of the log at `log` (read into `contents`) as `opts` asks.
pub fn export(
    log: &Path,
    contents: &LogContents,
    opts: &ExportOptions,
) -> Result<Exported, ExportError> {
    check_outputs(log, opts)?;
    let sim = simulation_of(contents, opts.allow)?;
    let model = sim.handler.model().to_string();
    let positions = sim
        .handler
        .element_positions()
        .ok_or_else(|| ExportError::Positions {
            model: model.clone(),
            what: "the model gives its elements no position".into(),
        })?;
    if positions.len() != sim.handler.element_count() {
        return Err(ExportError::Positions {
            model,
            what: format!(
                "{} positions for {} elements",
                positions.len(),
                sim.handler.element_count()
            ),
        });
    }
    drop(sim);
    let events = events_table(contents, &positions)?;
    let ticks = opts
        .ticks
        .as_ref()
        .map(|_| ticks_table(contents))
        .transpose()?;
    let mut files = write_table(&events, &opts.events)?;
    if let (Some(table), Some(path)) = (&ticks, &opts.ticks) {
        files.extend(write_table(table, path)?);
    }
    Ok(Exported {
        events: events.rows() as u64,
        ticks: ticks.as_ref().map_or(0, |t| t.rows() as u64),
        files,
        complete: contents.is_complete(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every built-in scenario's model has units, a unit for each of its
    /// observables and one finite position per element: a new observable or
    /// solver fails this test, not an export.
    #[test]
    fn every_builtin_has_units_and_positions() {
        for (name, text) in crate::scenario::BUILTINS {
            let s = crate::scenario::Scenario::from_toml(text, name).unwrap();
            let sim = crate::simulation::Simulation::new(s).unwrap();
            let h = sim.handler.as_ref();
            let model = h.model();
            assert!(units_of(model).is_some(), "{name}: model {model}");
            for o in h.observable_names() {
                assert!(
                    observable_unit(model, &o).is_some(),
                    "{name}: {model} observable {o} has no unit"
                );
            }
            let p = h.element_positions().expect("positions");
            assert_eq!(p.len(), h.element_count(), "{name}");
            assert!(p.iter().flatten().all(|v| v.is_finite()), "{name}");
        }
    }

    #[test]
    fn formats_come_from_the_extension() {
        assert_eq!(
            Format::of(Path::new("a/events.parquet")).unwrap(),
            Format::Parquet
        );
        assert_eq!(Format::of(Path::new("t.CSV")).unwrap(), Format::Csv);
        for bad in ["x.json", "x", "x.parquet.tmp"] {
            assert!(matches!(
                Format::of(Path::new(bad)),
                Err(ExportError::Format(_))
            ));
        }
        assert_eq!(
            sidecar_of(Path::new("d/events.csv")),
            Path::new("d/events.columns.json")
        );
    }
}
