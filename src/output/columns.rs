//! Units of the CSV files rupture writes: every `<stem>.csv` gets the
//! sidecar `<stem>.columns.json` beside it (`avalanches.csv` →
//! `avalanches.columns.json`), in the format of `rupture export`'s CSV
//! sidecar.
//!
//! # Contract
//!
//! * The CSV itself is unchanged: plain column names, so every reader of a
//!   run directory written before the sidecars existed reads it as before,
//!   and the avalanche table's bytes (its FNV-1a hash in `summary.json`, the
//!   ensemble's checksums and merge) do not depend on this module.
//! * The sidecar is a JSON object `{"metadata": {...}, "columns": [...]}`:
//!   `metadata` holds `rupture.table` (the CSV's stem), `rupture.model` and
//!   `rupture.unit_system` (the solver's: lattice mm, N, MPa, s; beam and
//!   cohesive FEM SI; the fiber bundle dimensionless); `columns` lists, in the
//!   CSV's order, one `{"name", "unit", "description"}` per column. A
//!   dimensionless column has unit `"1"`; a column whose unit rupture does
//!   not know (an observable of a model this module has no entry for) has
//!   unit `null`.
//! * The sidecar is written atomically beside its CSV, from the same names.

use std::path::{Path, PathBuf};

use crate::export::{observable_unit, units_of};
use crate::output::fs::{FsError, write_atomic};

/// One column of a CSV: its name, unit and meaning.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    /// The name in the CSV header.
    pub name: String,
    /// Its unit (`"1"` when dimensionless, `None` when unknown).
    pub unit: Option<String>,
    /// What it holds.
    pub description: String,
}

impl Column {
    /// A column named `name` with unit `unit` and description `description`.
    pub fn new(name: &str, unit: &str, description: &str) -> Self {
        Column {
            name: name.to_string(),
            unit: Some(unit.to_string()),
            description: description.to_string(),
        }
    }

    /// The same column under the name `name`.
    pub fn renamed(mut self, name: &str) -> Self {
        self.name = name.to_string();
        self
    }
}

/// The sidecar of a CSV file: `<stem>.columns.json` beside it.
pub fn sidecar_of(csv: &Path) -> PathBuf {
    let stem = csv.file_stem().unwrap_or_default().to_string_lossy();
    csv.with_file_name(format!("{stem}.columns.json"))
}

/// The solver's unit system as the sidecars name it.
pub fn unit_system(model: &str) -> &'static str {
    units_of(model).map_or("unknown", |u| u.system)
}

/// The unit of simulation time in `model`'s unit system.
pub fn time_unit(model: &str) -> &'static str {
    units_of(model).map_or("s", |u| u.time)
}

/// The column of observable `name` of `model` (its unit from [`observable_unit`]).
pub fn observable(model: &str, name: &str, description: &str) -> Column {
    Column {
        name: name.to_string(),
        unit: observable_unit(model, name).map(str::to_string),
        description: description.to_string(),
    }
}

/// The columns of `model`'s observables `names`.
pub fn observables(model: &str, names: &[String]) -> Vec<Column> {
    names
        .iter()
        .map(|n| observable(model, n, "observable of the model (docs/solvers.md)"))
        .collect()
}

/// The columns of `avalanches.csv`: `avalanche,tick,time,load,size,iterations`
/// then the observables `names` of `model`.
pub fn avalanche_columns(model: &str, names: &[String]) -> Vec<Column> {
    let load = units_of(model).map_or("1", |u| u.load);
    let mut cols = vec![
        Column::new("avalanche", "1", "avalanche number (from 1)"),
        Column::new("tick", "1", "drive tick of the avalanche (from 1)"),
        Column::new("time", time_unit(model), "simulation time of the tick"),
        Column::new("load", load, "drive level of the tick"),
        Column::new("size", "1", "rupture events of the avalanche"),
        Column::new(
            "iterations",
            "1",
            "rupture iterations of the avalanche (its duration)",
        ),
    ];
    cols.extend(observables(model, names));
    cols
}

/// Write the sidecar of `csv` (of table `table`, a model `model`) with `columns`.
pub fn write_sidecar(csv: &Path, model: &str, columns: &[Column]) -> Result<(), FsError> {
    let table = csv.file_stem().unwrap_or_default().to_string_lossy();
    let doc = serde_json::json!({
        "metadata": {
            "rupture.table": table,
            "rupture.model": model,
            "rupture.unit_system": unit_system(model),
        },
        "columns": columns
            .iter()
            .map(|c| serde_json::json!({
                "name": c.name,
                "unit": c.unit,
                "description": c.description,
            }))
            .collect::<Vec<_>>(),
    });
    let mut text = serde_json::to_string_pretty(&doc).unwrap_or_default();
    text.push('\n');
    write_atomic(&sidecar_of(csv), text.as_bytes())
}

/// The `(name, unit)` pairs of a sidecar, `None` when it is missing or unreadable
/// (a run directory written before sidecars existed).
pub fn read_sidecar(csv: &Path) -> Option<Vec<(String, Option<String>)>> {
    let text = std::fs::read_to_string(sidecar_of(csv)).ok()?;
    let doc: serde_json::Value = serde_json::from_str(&text).ok()?;
    doc.get("columns")?
        .as_array()?
        .iter()
        .map(|c| {
            Some((
                c.get("name")?.as_str()?.to_string(),
                c.get("unit")?.as_str().map(str::to_string),
            ))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sidecar_round_trips_names_and_units() {
        let dir = std::env::temp_dir().join(format!("rupture-columns-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let csv = dir.join("avalanches.csv");
        let names = vec![
            "p_centre".to_string(),
            "broken_fraction".into(),
            "zz".into(),
        ];
        write_sidecar(&csv, "lattice", &avalanche_columns("lattice", &names)).unwrap();
        let got = read_sidecar(&csv).unwrap();
        let units: Vec<(&str, Option<&str>)> = got
            .iter()
            .map(|(n, u)| (n.as_str(), u.as_deref()))
            .collect();
        assert_eq!(
            units,
            [
                ("avalanche", Some("1")),
                ("tick", Some("1")),
                ("time", Some("s")),
                ("load", Some("1")),
                ("size", Some("1")),
                ("iterations", Some("1")),
                ("p_centre", Some("MPa")),
                ("broken_fraction", Some("1")),
                ("zz", None),
            ]
        );
        assert_eq!(sidecar_of(&csv), dir.join("avalanches.columns.json"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
