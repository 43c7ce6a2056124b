//! Output on disk: how rupture writes files and run directories.
//!
//! * [`fs`]: atomic file writes (temporary file, sync, rename).
//! * [`rundir`]: what a run directory is, the files rupture writes into it
//!   (avalanche table, series, field stations, figures, progress), the lock
//!   that keeps a second process out, and the replacement of an old run by a
//!   new one that never loses either.
//! * [`fields`]: solver-independent field snapshots and their VTU/PVD files
//!   and truss maps.
//! * [`plot`]: PNG figures (size distributions, CCDFs, time series).
//! * [`drops`]: the largest drops of a watched observable during a run and
//!   the maps before and after each (paper Fig. 13).
//! * [`columns`]: the units of every CSV, in its `<stem>.columns.json` sidecar.
//! * [`contours`]: PNG maps of a scalar on a grid with logarithmic contours.
//! * [`float`]: `f64` in CSV text as `{}` prints it, fast.

pub mod columns;
pub mod contours;
pub mod drops;
pub mod fields;
pub mod float;
pub mod fs;
pub mod plot;
pub mod rundir;

use fields::FieldSnapshot;

/// Why a solver's figures of a run could not be written.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// A figure could not be drawn or written.
    #[error(transparent)]
    Plot(#[from] plot::PlotError),
    /// A data file beside the figures could not be written.
    #[error(transparent)]
    Io(#[from] fs::FsError),
    /// A data file's text could not be formatted.
    #[error("formatting {what}: {source}")]
    Format {
        /// The file.
        what: &'static str,
        /// The error.
        source: std::io::Error,
    },
}

/// What a model writes besides the event log: its per-tick series, its line
/// profile and fields at the time stations (with the maps drawn from them),
/// and where its elements are. Every solver implements it; run directories
/// ([`rundir`]), `rupture view` and `rupture export` read it. The kernel
/// never calls it.
pub trait ModelOutput {
    /// Name of the per-tick time series a run writes (`probes` gives
    /// `probes.csv` with every tick's observables); `None` when the
    /// avalanche table says enough.
    fn series_name(&self) -> Option<&'static str> {
        None
    }

    /// Whether the series starts with `tick,time,load` (true) or only `time`.
    fn series_with_tick_and_load(&self) -> bool {
        true
    }

    /// The model's own series table, written as `<series_name>.csv` instead
    /// of the per-tick observables (the cohesive FEM: one row per solve,
    /// i.e. per advance inside a step); `None`: the per-tick series.
    fn series_table(&self) -> Option<SeriesTable> {
        None
    }

    /// Further tables of the model, each written as `<name>.csv` with its
    /// sidecar like [`Self::series_table`] (the saturated crack-path model's
    /// `tip.csv`); none by default.
    fn extra_tables(&self) -> Vec<(&'static str, SeriesTable)> {
        Vec::new()
    }

    /// A line profile (x, value) at the current equilibrium, written at the
    /// time stations (the beam's deflection v(x)); `None` when the model has none.
    fn profile(&self) -> Option<Vec<(f64, f64)>> {
        None
    }

    /// The fields at the current equilibrium in a solver-independent form
    /// (points, line cells, named arrays) for VTU output and maps; `None`
    /// when the model has no spatial fields.
    fn field_snapshot(&self) -> Option<FieldSnapshot> {
        None
    }

    /// The maps a station draws from `snapshot` (one PNG each in `maps/`);
    /// none by default.
    fn station_maps(&self, _snapshot: &FieldSnapshot) -> Vec<StationMap> {
        Vec::new()
    }

    /// A second grid of the fields at the current equilibrium, written beside
    /// the first as `fields/flow_NNN.vtu` (the lattice's Q4 flow cells as
    /// quads, so the pressure is contourable); `None` when the model has none.
    fn flow_snapshot(&self) -> Option<FieldSnapshot> {
        None
    }

    /// A second block of the station's fields, written as
    /// `fields/crack_NNN.vtu` and listed beside the station in
    /// `fields/stations.pvd` as its part 1 (the cohesive FEM's crack faces);
    /// `None` when the model has none.
    fn crack_snapshot(&self) -> Option<FieldSnapshot> {
        None
    }

    /// The stations of the tick just ended, when the model takes them itself
    /// (the crack-path solver: the state after every remesh inside a tick),
    /// each a field snapshot and its crack block, oldest first. `Some`
    /// replaces the time stations and the final station (the last tick's
    /// list ends with the end state); `None` (the default): the time stations.
    fn tick_stations(&self) -> Option<&[(FieldSnapshot, FieldSnapshot)]> {
        None
    }

    /// The maps of a triangle mesh's nodal fields a station draws from its
    /// `snapshot` and `crack` block (one PNG each in `maps/`,
    /// [`fields::plot_triangle_map`]); none by default.
    fn field_maps(
        &self,
        _snapshot: &FieldSnapshot,
        _crack: Option<&FieldSnapshot>,
    ) -> Vec<FieldMap> {
        Vec::new()
    }

    /// The pore pressure on a grid, drawn at each station as the
    /// logarithmic contour map `maps/p_NNN.png` ([`contours`]); `None` when
    /// the model has none.
    fn pressure_grid(&self) -> Option<contours::GridField> {
        None
    }

    /// The observable whose largest drops a run maps before and after
    /// ([`drops`]); `None` when the model watches none.
    fn drop_watch(&self) -> Option<DropWatch> {
        None
    }

    /// The map drawn before and after each watched drop, at the current
    /// equilibrium, on the line cells of [`Self::field_snapshot`].
    fn drop_map(&self) -> Option<StationMap> {
        None
    }

    /// The position `[x, y]` of every element, indexed by element id, in the
    /// model's length unit (what `rupture export` writes beside each event);
    /// `None` when the model gives its elements no position.
    fn element_positions(&self) -> Option<Vec<[f64; 2]>> {
        None
    }
}

/// A table of named columns, one row of values each ([`ModelOutput::series_table`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SeriesTable {
    /// Column names.
    pub columns: Vec<String>,
    /// Rows, each with one value per column.
    pub rows: Vec<Vec<f64>>,
}

/// One map of a field station: the snapshot's line cells colored by one
/// value each, written as `maps/<stem>_NNN.png` ([`fields::plot_truss_map`]).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct StationMap {
    /// File stem (`E` gives `maps/E_000.png`, …).
    pub stem: String,
    /// One value per line cell of the snapshot.
    pub values: Vec<f64>,
    /// The line cells drawn (false: left out, e.g. broken trusses).
    pub mask: Vec<bool>,
    /// Bottom of the color scale.
    pub lo: f64,
    /// Top of the color scale.
    pub hi: f64,
    /// Title of the map.
    pub title: String,
    /// Label of the color bar.
    pub label: String,
}

/// One map of a field station on a triangle mesh: a nodal field with
/// polylines over it, written as `maps/<stem>_NNN.png` ([`fields::plot_triangle_map`]).
#[derive(Debug, Clone, PartialEq)]
pub struct FieldMap {
    /// File stem (`sigma1` gives `maps/sigma1_000.png`, …).
    pub stem: String,
    /// One value per point of the snapshot.
    pub values: Vec<f64>,
    /// Polylines drawn over the field (the crack).
    pub overlay: Vec<Vec<[f64; 2]>>,
    /// Bottom of the color scale.
    pub lo: f64,
    /// Top of the color scale.
    pub hi: f64,
    /// Title of the map.
    pub title: String,
    /// Label of the color bar.
    pub label: String,
    /// Unit of the axes.
    pub length_unit: String,
    /// The drawn rectangle [lower-left, upper-right]; `None`: the whole mesh.
    pub window: Option<[[f64; 2]; 2]>,
}

/// Which observable's drops a run maps, and how many of the largest.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DropWatch {
    /// Index of the observable in the model's observables.
    pub observable: usize,
    /// How many of the largest drops get a before/after pair of maps.
    pub count: usize,
}
