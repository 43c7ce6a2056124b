//! Snapshots of the fields and their output for inspection.
//!
//! A [`FieldSnapshot`] holds, for one time station, the node positions, the
//! cells (the lattice's trusses as two-point lines and its flow cells as
//! quads; the cohesive FEM's Q9 elements as biquadratic quads and its crack
//! faces as quadratic edges; the crack-path solver's P2 elements as
//! quadratic triangles, in VTK's node order), and named point and cell
//! arrays (nodal pressure, displacement, truss modulus, stress, damage, ...,
//! each name ending in its unit). It does not
//! depend on the solver, so any stage of the simulation can fill one in.
//!
//! The outputs written from snapshots:
//!
//! * [`write_vtu`]: a VTK XML `UnstructuredGrid` file (`.vtu`) for ParaView,
//!   written through `vtkio`. Every array is stored as inline base64 binary
//!   (`format="binary"`, `header_type="UInt64"`, little endian, no
//!   compression), so values round-trip bit for bit and NaN (for instance
//!   the pressure of a node where it is not defined) is stored as the IEEE
//!   NaN that ParaView reads as such. ASCII is not used because VTK's ASCII
//!   XML parser is known to fail on `nan` tokens (ParaView issue 19042).
//!   Points get z = 0; vectors are written with
//!   three components, the third being 0. The snapshot time is not stored in
//!   the `.vtu`; it goes into the `.pvd` collection.
//! * [`write_pvd`]: a ParaView collection (`.pvd`) listing `.vtu` files with
//!   their times, so that ParaView shows the series as an animation.
//! * [`plot_truss_map`]: a PNG map of the trusses colored by one value per
//!   truss, with broken trusses left out so that the crack shows as a gap;
//!   [`plot_triangle_map`]: the same frame for a nodal field on quadratic
//!   triangles, with polylines (the crack) drawn over it.
//!
//! Every file is written atomically by [`crate::output::fs`]: the content goes
//! to a temporary file next to the target (`<path>.<pid>.tmp`, or
//! `<path>.<pid>.tmp.png` for PNG files because the image encoder picks the
//! format from the extension), which is then renamed over the target. On
//! failure the temporary file is removed and the target is left as it was. Invalid input is reported as
//! [`FieldsError::Invalid`]; nothing here panics on bad data.

use crate::output::fs::{FsError, write_atomic_via, write_atomic_with};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::fmt::Display;
use std::io::Write;
use std::ops::Range;
use std::path::{Path, PathBuf};
use vtkio::model::{
    Attribute, Attributes, ByteOrder, CellType, Cells, DataArray, DataSet, ElementType, IOBuffer,
    UnstructuredGridPiece, Version, VertexNumbers,
};

/// Width of the truss map PNG in pixels.
const MAP_WIDTH: u32 = 900;
/// Height of the title band at the top of the truss map.
const TITLE_HEIGHT: u32 = 50;
/// Width of the color bar column at the right of the truss map.
const BAR_COLUMN_WIDTH: u32 = 150;
/// Margin around the map chart and above and below the color bar.
const CHART_MARGIN: u32 = 15;
/// Height of the x-axis label area below the map.
const X_LABEL_AREA: u32 = 50;
/// Width of the y-axis label area left of the map.
const Y_LABEL_AREA: u32 = 70;
/// Gap between the map column and the color bar itself.
const BAR_LEFT_GAP: u32 = 10;
/// Width of the tick-label area right of the color bar.
const BAR_LABEL_AREA: u32 = 85;
/// Number of bands the color bar gradient is drawn with.
const BAR_STEPS: usize = 256;
/// Smallest and largest height of the map's plotting area in pixels.
const PLOT_HEIGHT_RANGE: (f64, f64) = (200.0, 1100.0);
/// Padding around the lattice, as a fraction of its larger extent.
const DOMAIN_PADDING: f64 = 0.04;
/// The trusses are drawn at this many times the resolution, then averaged down (anti-aliasing).
const SUPERSAMPLING: u32 = 3;
/// Color of trusses whose value is NaN.
const UNDEFINED_COLOR: RGBColor = RGBColor(160, 160, 160);

/// matplotlib's viridis color map sampled at 0, 0.1, ..., 1 (interpolated linearly in between).
const VIRIDIS: [(u8, u8, u8); 11] = [
    (68, 1, 84),
    (72, 36, 117),
    (65, 68, 135),
    (53, 95, 141),
    (42, 120, 142),
    (33, 145, 140),
    (34, 168, 132),
    (68, 191, 112),
    (122, 209, 81),
    (189, 223, 38),
    (253, 231, 37),
];

/// A snapshot of fields at one time station, independent of the solver.
#[derive(Debug, Clone, Default)]
pub struct FieldSnapshot {
    /// Simulation time of the snapshot (written to the `.pvd`, not the `.vtu`).
    pub time: f64,
    /// Node positions in mm; z = 0 in the VTK output.
    pub points: Vec<[f64; 2]>,
    /// Trusses as two-point line cells, each an index pair into `points`.
    pub lines: Vec<[usize; 2]>,
    /// Four-node quad cells (counter-clockwise index quadruples into
    /// `points`), written after the lines; the lattice's flow cells.
    pub quads: Vec<[usize; 4]>,
    /// Nine-node biquadratic quads (`VTK_BIQUADRATIC_QUAD`, in VTK's node
    /// order: four corners counter-clockwise, the mid-sides of edges 0–1,
    /// 1–2, 2–3, 3–0, the centre), written after the quads; the cohesive
    /// FEM's Q9 elements.
    pub biquads: Vec<[usize; 9]>,
    /// Six-node quadratic triangles (`VTK_QUADRATIC_TRIANGLE`: the three
    /// corners counter-clockwise, then the mid-sides of edges 0–1, 1–2,
    /// 2–0), written after the biquadratic quads; the crack-path solver's
    /// P2 elements.
    pub quadratic_triangles: Vec<[usize; 6]>,
    /// Three-node quadratic edges (`VTK_QUADRATIC_EDGE`: the two ends, then
    /// the mid-side node), written last; the cohesive FEM's crack faces.
    pub quadratic_edges: Vec<[usize; 3]>,
    /// Named nodal scalars, one value per point; NaN marks an undefined value.
    pub point_scalars: Vec<(String, Vec<f64>)>,
    /// Named nodal 2-D vectors, one per point; written with z = 0.
    pub point_vectors: Vec<(String, Vec<[f64; 2]>)>,
    /// Named cell scalars, one value per cell: the lines, the quads, the
    /// biquadratic quads, the quadratic triangles, then the quadratic edges.
    pub cell_scalars: Vec<(String, Vec<f64>)>,
}

/// Why a snapshot, collection or map could not be written.
#[derive(Debug, thiserror::Error)]
pub enum FieldsError {
    /// Creating, writing, syncing or renaming a file failed.
    #[error("I/O error on {}: {source}", .path.display())]
    Io {
        /// The file that was being written or renamed.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// vtkio could not serialize the snapshot.
    #[error("cannot write VTK file {}: {message}", .path.display())]
    Vtk {
        /// The `.vtu` file that was to be written.
        path: PathBuf,
        /// vtkio's description of the failure.
        message: String,
    },
    /// plotters failed while drawing or encoding the PNG.
    #[error("cannot draw or write the plot {}: {message}", .path.display())]
    Plot {
        /// The PNG file that was to be written.
        path: PathBuf,
        /// plotters' description of the failure.
        message: String,
    },
    /// The input is inconsistent; the message says what is wrong (and names the file when writing one).
    #[error("{0}")]
    Invalid(String),
}

impl FieldSnapshot {
    /// Cells of every kind.
    pub fn cell_count(&self) -> usize {
        self.lines.len()
            + self.quads.len()
            + self.biquads.len()
            + self.quadratic_triangles.len()
            + self.quadratic_edges.len()
    }

    /// Check lengths and index ranges (every array matches points/cells; cell indices < points.len()).
    ///
    /// Also checked: the time and all point coordinates are finite, and array
    /// names are non-empty, free of control characters and of `<>&"'`, and
    /// unique among the point arrays and among the cell arrays. Array values
    /// may be anything, NaN included.
    pub fn validate(&self) -> Result<(), FieldsError> {
        let invalid = |m: String| Err(FieldsError::Invalid(m));
        let n_points = self.points.len();
        let n_cells = self.cell_count();
        if !self.time.is_finite() {
            return invalid(format!("the snapshot time {} is not finite", self.time));
        }
        if let Some(i) = self
            .points
            .iter()
            .position(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            let p = self.points[i];
            return invalid(format!(
                "point {i} has non-finite coordinates ({}, {})",
                p[0], p[1]
            ));
        }
        for (k, line) in self.lines.iter().enumerate() {
            if let Some(&bad) = line.iter().find(|&&i| i >= n_points) {
                return invalid(format!(
                    "line {k} = [{}, {}] refers to point {bad}, but there are only {n_points} points",
                    line[0], line[1]
                ));
            }
        }
        let cells = self
            .quads
            .iter()
            .map(|c| ("quad", c.as_slice()))
            .chain(
                self.biquads
                    .iter()
                    .map(|c| ("biquadratic quad", c.as_slice())),
            )
            .chain(
                self.quadratic_triangles
                    .iter()
                    .map(|c| ("quadratic triangle", c.as_slice())),
            )
            .chain(
                self.quadratic_edges
                    .iter()
                    .map(|c| ("quadratic edge", c.as_slice())),
            );
        let mut counts = std::collections::HashMap::new();
        for (kind, cell) in cells {
            let k = counts.entry(kind).or_insert(0usize);
            if let Some(&bad) = cell.iter().find(|&&i| i >= n_points) {
                return invalid(format!(
                    "{kind} {k} = {cell:?} refers to point {bad}, but there are only {n_points} points"
                ));
            }
            *k += 1;
        }
        // Each array's name, unique among the point (cell) arrays, and its
        // length: one value per point (cell).
        let point_arrays: Vec<(&str, &str, usize)> = self
            .point_scalars
            .iter()
            .map(|(name, v)| ("point scalar", name.as_str(), v.len()))
            .chain(
                self.point_vectors
                    .iter()
                    .map(|(name, v)| ("point vector", name.as_str(), v.len())),
            )
            .collect();
        let cell_arrays: Vec<(&str, &str, usize)> = self
            .cell_scalars
            .iter()
            .map(|(name, v)| ("cell scalar", name.as_str(), v.len()))
            .collect();
        for (arrays, per, expected) in [
            (point_arrays, "point", n_points),
            (cell_arrays, "cell", n_cells),
        ] {
            let mut names: Vec<&str> = Vec::new();
            for (kind, name, len) in arrays {
                check_name(kind, name, &names)?;
                names.push(name);
                if len != expected {
                    return invalid(format!(
                        "{kind} {name:?} has {len} values, expected {expected} (one per {per})"
                    ));
                }
            }
        }
        Ok(())
    }
}

/// Rejects an empty, duplicate or XML-unsafe array name.
fn check_name(kind: &str, name: &str, taken: &[&str]) -> Result<(), FieldsError> {
    if name.is_empty() {
        return Err(FieldsError::Invalid(format!("a {kind} has an empty name")));
    }
    if name
        .chars()
        .any(|c| c.is_control() || matches!(c, '<' | '>' | '&' | '"' | '\''))
    {
        return Err(FieldsError::Invalid(format!(
            "{kind} name {name:?} contains a control character or one of <>&\"'"
        )));
    }
    if taken.contains(&name) {
        return Err(FieldsError::Invalid(format!(
            "{kind} name {name:?} is used twice for the same kind of data (point or cell)"
        )));
    }
    Ok(())
}

/// Write one snapshot as a VTK XML UnstructuredGrid (.vtu, inline base64 binary Float64, which ParaView opens) with its point and cell data arrays (vectors as 3 components with z = 0).
///
/// The arrays are inline base64 binary Float64 (see the module
/// documentation), so NaN values are kept. The first point scalar, the first
/// point vector and the first cell scalar are marked as ParaView's active
/// `Scalars`/`Vectors`.
pub fn write_vtu(path: &Path, s: &FieldSnapshot) -> Result<(), FieldsError> {
    s.validate()
        .map_err(|e| FieldsError::Invalid(format!("cannot write {}: {e}", path.display())))?;
    let vtk = snapshot_to_vtk(s);
    write_atomic_with(path, |w, _| {
        vtk.write_xml(w).map_err(|e| FieldsError::Vtk {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
    })
}

/// Converts a validated snapshot into vtkio's model of an inline unstructured grid.
fn snapshot_to_vtk(s: &FieldSnapshot) -> vtkio::Vtk {
    let points: Vec<f64> = s.points.iter().flat_map(|p| [p[0], p[1], 0.0]).collect();
    // Cells in the order lines, quads, biquadratic quads, quadratic
    // triangles, quadratic edges.
    let cells: Vec<(&[usize], CellType)> = s
        .lines
        .iter()
        .map(|c| (c.as_slice(), CellType::Line))
        .chain(s.quads.iter().map(|c| (c.as_slice(), CellType::Quad)))
        .chain(
            s.biquads
                .iter()
                .map(|c| (c.as_slice(), CellType::BiquadraticQuad)),
        )
        .chain(
            s.quadratic_triangles
                .iter()
                .map(|c| (c.as_slice(), CellType::QuadraticTriangle)),
        )
        .chain(
            s.quadratic_edges
                .iter()
                .map(|c| (c.as_slice(), CellType::QuadraticEdge)),
        )
        .collect();
    let connectivity: Vec<u64> = cells
        .iter()
        .flat_map(|(c, _)| c.iter().map(|&i| i as u64))
        .collect();
    let offsets: Vec<u64> = cells
        .iter()
        .scan(0u64, |end, (c, _)| {
            *end += c.len() as u64;
            Some(*end)
        })
        .collect();
    let types: Vec<CellType> = cells.iter().map(|(_, t)| *t).collect();
    let scalars = || ElementType::Scalars {
        num_comp: 1,
        lookup_table: None,
    };
    let mut point = Vec::new();
    for (name, values) in &s.point_scalars {
        point.push(Attribute::DataArray(DataArray {
            name: name.clone(),
            elem: scalars(),
            data: IOBuffer::F64(values.clone()),
        }));
    }
    for (name, values) in &s.point_vectors {
        point.push(Attribute::DataArray(DataArray {
            name: name.clone(),
            elem: ElementType::Vectors,
            data: IOBuffer::F64(values.iter().flat_map(|v| [v[0], v[1], 0.0]).collect()),
        }));
    }
    let cell = s
        .cell_scalars
        .iter()
        .map(|(name, values)| {
            Attribute::DataArray(DataArray {
                name: name.clone(),
                elem: scalars(),
                data: IOBuffer::F64(values.clone()),
            })
        })
        .collect();
    vtkio::Vtk {
        version: Version::new((1, 0)),
        title: String::new(),
        byte_order: ByteOrder::LittleEndian,
        file_path: None,
        data: DataSet::inline(UnstructuredGridPiece {
            points: IOBuffer::F64(points),
            cells: Cells {
                cell_verts: VertexNumbers::XML {
                    connectivity,
                    offsets,
                },
                types,
            },
            data: Attributes { point, cell },
        }),
    }
}

/// Write a ParaView collection (.pvd) listing `entries` = (time, relative file name of a .vtu).
///
/// File names are taken relative to the directory of the `.pvd` (as ParaView
/// does) and are XML-escaped. Times must be finite and are written so that
/// they parse back to the same f64; file names must be non-empty and free of
/// control characters. An empty `entries` gives a valid, empty collection.
pub fn write_pvd(path: &Path, entries: &[(f64, String)]) -> Result<(), FieldsError> {
    let parts: Vec<(f64, Vec<String>)> =
        entries.iter().map(|(t, f)| (*t, vec![f.clone()])).collect();
    write_pvd_parts(path, &parts)
}

/// [`write_pvd`] with several files per time, as the parts 0, 1, … of one
/// dataset (ParaView reads them as the blocks of a multiblock: the cohesive
/// FEM's continuum and its crack faces).
pub fn write_pvd_parts(path: &Path, entries: &[(f64, Vec<String>)]) -> Result<(), FieldsError> {
    let invalid = |m: String| FieldsError::Invalid(format!("cannot write {}: {m}", path.display()));
    let mut xml = String::from(
        "<?xml version=\"1.0\"?>\n\
         <VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
    );
    for (i, (time, files)) in entries.iter().enumerate() {
        if !time.is_finite() {
            return Err(invalid(format!("entry {i} has a non-finite time {time}")));
        }
        for (part, file) in files.iter().enumerate() {
            if file.is_empty() || file.chars().any(char::is_control) {
                return Err(invalid(format!(
                    "entry {i} has an empty file name or one with control characters: {file:?}"
                )));
            }
            xml.push_str(&format!(
                "    <DataSet timestep=\"{}\" group=\"\" part=\"{part}\" file=\"{}\"/>\n",
                format_time(*time),
                xml_escape(file)
            ));
        }
    }
    xml.push_str("  </Collection>\n</VTKFile>\n");
    write_atomic_with(path, |w, tmp| {
        w.write_all(xml.as_bytes())
            .map_err(|e| FsError::new(tmp, e).into())
    })
}

/// A finite time as text that parses back to the same f64 (plain decimal for moderate magnitudes).
fn format_time(t: f64) -> String {
    if t == 0.0 || (1e-4..1e16).contains(&t.abs()) {
        format!("{t}")
    } else {
        format!("{t:e}")
    }
}

/// Escapes the five XML special characters for use inside an attribute value.
fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

/// The checks every map plot makes first: a `.png` name and a valid snapshot.
fn check_png_path(
    path: &Path,
    s: &FieldSnapshot,
    invalid: &dyn Fn(String) -> FieldsError,
) -> Result<(), FieldsError> {
    let is_png = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("png"));
    if !is_png {
        return Err(invalid("the file name must end in .png".into()));
    }
    s.validate().map_err(|e| invalid(e.to_string()))
}

/// A map's colour scale and drawn domain (`what`: the lattice or the mesh,
/// for the message), once the font is known to be there.
fn map_frame(
    path: &Path,
    s: &FieldSnapshot,
    lo: f64,
    hi: f64,
    what: &str,
    invalid: &dyn Fn(String) -> FieldsError,
) -> Result<(ColorScale, Domain), FieldsError> {
    let scale = ColorScale::new(lo, hi).map_err(|e| invalid(e.to_string()))?;
    let Some(domain) = Domain::around(&s.points) else {
        return Err(invalid(
            "the snapshot has no points, so there is no domain to draw".into(),
        ));
    };
    if !domain.is_drawable() {
        return Err(invalid(format!(
            "the {what} extent is too large to draw in f64"
        )));
    }
    if !crate::output::plot::font_registered() {
        return Err(FieldsError::Plot {
            path: path.to_path_buf(),
            message: "the embedded DejaVu Sans font could not be registered".into(),
        });
    }
    Ok((scale, domain))
}

/// Draw the trusses whose `mask` value is true (e.g. intact ones: E > 0) as line segments colored by `values` on the fixed viridis scale [lo, hi], with a labelled color bar, equal aspect ratio and a title, as a 900 px wide PNG; broken trusses (mask false) are not drawn, so the crack shows as a gap.
///
/// * `values` and `mask` must have one entry per line; `lo` and `hi` must be
///   finite with `lo <= hi`. Values outside [lo, hi] get the end colors
///   (viridis: dark purple at `lo`, yellow at `hi`); NaN values are drawn
///   gray and a "gray: NaN" note appears under the color bar.
/// * If `hi - lo` is zero (or below 1e-12 of their magnitude) the scale is
///   widened to ±5 % around the middle (±1 if that is 0), so a uniform field
///   is drawn in the middle color with a readable bar.
/// * The axes frame the whole lattice (all points, masked or not), so maps of
///   the same lattice at different times line up; an all-false mask draws
///   this empty frame and the color bar. A snapshot without points is an error.
/// * The image is 900 px wide, its height follows the lattice's aspect
///   ratio; the line width follows the typical truss length on screen.
/// * `path` must end in `.png`; `title` may be empty; `label` names the
///   quantity along the color bar.
#[allow(clippy::too_many_arguments)]
pub fn plot_truss_map(
    path: &Path,
    s: &FieldSnapshot,
    values: &[f64],
    mask: &[bool],
    lo: f64,
    hi: f64,
    title: &str,
    label: &str,
) -> Result<(), FieldsError> {
    let invalid = |m: String| FieldsError::Invalid(format!("cannot plot {}: {m}", path.display()));
    check_png_path(path, s, &invalid)?;
    let n_lines = s.lines.len();
    if values.len() != n_lines {
        return Err(invalid(format!(
            "{} values given for {n_lines} lines",
            values.len()
        )));
    }
    if mask.len() != n_lines {
        return Err(invalid(format!(
            "{} mask entries given for {n_lines} lines",
            mask.len()
        )));
    }
    let (scale, domain) = map_frame(path, s, lo, hi, "lattice", &invalid)?;

    let map = TrussMap {
        snapshot: s,
        values,
        mask,
        scale,
        domain,
        title,
        label,
        fill: &[],
        overlay: &[],
        length_unit: "mm",
    };
    map.write(path)
}

/// Write a PNG map of the nodal field `values` (one per point) on the
/// snapshot's quadratic triangles, with the polylines `overlay` (the crack
/// path) drawn over it in white.
///
/// Each six-node triangle is drawn as its four sub-triangles of corner and
/// mid-side nodes, each in the colour of the mean of its three nodes (a
/// piecewise-constant picture of the P2 field at half the element size).
/// The scale, the colour bar, the axes (in `length_unit`) and the file
/// handling are those of [`plot_truss_map`]; NaN values are drawn gray.
/// `window` = Some([lower-left, upper-right]) frames that rectangle (padded
/// as the whole mesh would be) instead of the whole snapshot; the elements
/// are clipped at the frame.
#[allow(clippy::too_many_arguments)]
pub fn plot_triangle_map(
    path: &Path,
    s: &FieldSnapshot,
    values: &[f64],
    overlay: &[Vec<[f64; 2]>],
    lo: f64,
    hi: f64,
    title: &str,
    label: &str,
    length_unit: &str,
    window: Option<[[f64; 2]; 2]>,
) -> Result<(), FieldsError> {
    let invalid = |m: String| FieldsError::Invalid(format!("cannot plot {}: {m}", path.display()));
    check_png_path(path, s, &invalid)?;
    if values.len() != s.points.len() {
        return Err(invalid(format!(
            "{} values given for {} points",
            values.len(),
            s.points.len()
        )));
    }
    if overlay
        .iter()
        .flatten()
        .any(|p| !(p[0].is_finite() && p[1].is_finite()))
    {
        return Err(invalid("an overlay point is not finite".into()));
    }
    if let Some([a, b]) = window
        && !(a.iter().chain(&b).all(|v| v.is_finite()) && a[0] < b[0] && a[1] < b[1])
    {
        return Err(invalid(format!(
            "the window {a:?} to {b:?} is not a finite rectangle (lower-left below and left of upper-right)"
        )));
    }
    let (scale, mut domain) = map_frame(path, s, lo, hi, "mesh", &invalid)?;
    if let Some(w) = window {
        domain = Domain::around(&w).expect("two corners");
    }
    let map = TrussMap {
        snapshot: s,
        values: &[],
        mask: &[],
        scale,
        domain,
        title,
        label,
        fill: values,
        overlay,
        length_unit,
    };
    map.write(path)
}

impl TrussMap<'_> {
    /// Draw the map into the PNG `path` (atomically).
    fn write(&self, path: &Path) -> Result<(), FieldsError> {
        let map = self;
        let height = map.image_height();
        let plot_error = |message: String| FieldsError::Plot {
            path: path.to_path_buf(),
            message,
        };
        write_atomic_via(path, |tmp| {
            let root = BitMapBackend::new(tmp, (MAP_WIDTH, height)).into_drawing_area();
            map.draw(&root).map_err(|e| plot_error(e.0))?;
            root.present().map_err(|e| plot_error(e.to_string()))
        })
    }
}

/// Why a color scale [lo, hi] cannot be drawn.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
enum ScaleError {
    /// An end is NaN or infinite.
    #[error("the color scale [{0}, {1}] is not finite")]
    NotFinite(f64, f64),
    /// lo > hi.
    #[error("the color scale [{0}, {1}] has lo > hi")]
    Reversed(f64, f64),
    /// hi − lo overflows.
    #[error("the color scale [{0}, {1}] is too wide for f64")]
    TooWide(f64, f64),
}

/// A failure inside plotters while drawing, kept as its message: plotters'
/// errors are generic over the drawing backend (and not `'static`), so they
/// cannot be carried as a source.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
struct DrawError(String);

impl DrawError {
    /// The error of a plotters call.
    fn of(e: &dyn Display) -> Self {
        Self(e.to_string())
    }
}

/// A validated color scale [lo, hi] over the viridis map.
#[derive(Debug, Clone, Copy)]
struct ColorScale {
    /// Value drawn in the first color.
    lo: f64,
    /// Value drawn in the last color.
    hi: f64,
}

impl ColorScale {
    /// Checks the range and widens a degenerate one (see [`plot_truss_map`]).
    fn new(lo: f64, hi: f64) -> Result<Self, ScaleError> {
        if !(lo.is_finite() && hi.is_finite()) {
            return Err(ScaleError::NotFinite(lo, hi));
        }
        if lo > hi {
            return Err(ScaleError::Reversed(lo, hi));
        }
        if !(hi - lo).is_finite() {
            return Err(ScaleError::TooWide(lo, hi));
        }
        let magnitude = lo.abs().max(hi.abs());
        if hi - lo <= 1e-12 * magnitude {
            let mid = lo + 0.5 * (hi - lo);
            let half = if mid == 0.0 { 1.0 } else { 0.05 * mid.abs() };
            return Ok(Self {
                lo: mid - half,
                hi: mid + half,
            });
        }
        Ok(Self { lo, hi })
    }

    /// Color of a value: viridis over [lo, hi], clamped at the ends; gray for NaN.
    fn color(&self, v: f64) -> RGBColor {
        if v.is_nan() {
            return UNDEFINED_COLOR;
        }
        viridis((v - self.lo) / (self.hi - self.lo))
    }
}

/// The viridis color at t in [0, 1] (t is clamped; NaN gives the first color).
pub(crate) fn viridis(t: f64) -> RGBColor {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let x = t * (VIRIDIS.len() - 1) as f64;
    let i = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let mix = |p: u8, q: u8| (f64::from(p) + f * (f64::from(q) - f64::from(p))).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The padded bounding box of the lattice, in mm.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Domain {
    /// Lowest and highest x.
    x: (f64, f64),
    /// Lowest and highest y.
    y: (f64, f64),
}

impl Domain {
    /// Bounding box of the points padded by 4 % of its larger side (1 mm if it is a single point); None without points.
    fn around(points: &[[f64; 2]]) -> Option<Self> {
        let first = points.first()?;
        let (mut x0, mut x1, mut y0, mut y1) = (first[0], first[0], first[1], first[1]);
        for p in points {
            x0 = x0.min(p[0]);
            x1 = x1.max(p[0]);
            y0 = y0.min(p[1]);
            y1 = y1.max(p[1]);
        }
        let side = (x1 - x0).max(y1 - y0);
        let pad = if side > 0.0 {
            DOMAIN_PADDING * side
        } else {
            1.0
        };
        Some(Self {
            x: (x0 - pad, x1 + pad),
            y: (y0 - pad, y1 + pad),
        })
    }

    /// True if both sides are finite (they are positive by construction), so the axes can be mapped.
    fn is_drawable(&self) -> bool {
        let (w, h) = (self.x.1 - self.x.0, self.y.1 - self.y.0);
        w.is_finite() && h.is_finite() && (w / h).is_finite() && (h / w).is_finite()
    }

    /// Height in pixels that shows the domain at equal aspect in a plotting area `width` pixels wide (clamped).
    fn plot_height(&self, width: u32) -> u32 {
        let ratio = (self.y.1 - self.y.0) / (self.x.1 - self.x.0);
        let h = (f64::from(width) * ratio).clamp(PLOT_HEIGHT_RANGE.0, PLOT_HEIGHT_RANGE.1);
        h.round() as u32
    }

    /// Axis ranges that contain the domain, centered, with the same mm per pixel on both axes.
    fn equal_aspect_ranges(&self, width_px: u32, height_px: u32) -> (Range<f64>, Range<f64>) {
        let (w, h) = (f64::from(width_px.max(1)), f64::from(height_px.max(1)));
        let mm_per_px = ((self.x.1 - self.x.0) / w).max((self.y.1 - self.y.0) / h);
        let centered = |(a, b): (f64, f64), px: f64| {
            let mid = 0.5 * (a + b);
            let half = 0.5 * mm_per_px * px;
            (mid - half)..(mid + half)
        };
        (centered(self.x, w), centered(self.y, h))
    }
}

/// Everything needed to draw one truss map.
struct TrussMap<'a> {
    /// The lattice.
    snapshot: &'a FieldSnapshot,
    /// One value per line.
    values: &'a [f64],
    /// Which lines are drawn.
    mask: &'a [bool],
    /// Value-to-color mapping.
    scale: ColorScale,
    /// The region shown.
    domain: Domain,
    /// Text above the map.
    title: &'a str,
    /// Text along the color bar.
    label: &'a str,
    /// Nodal values filling the snapshot's quadratic triangles (empty: none drawn).
    fill: &'a [f64],
    /// Polylines drawn over everything in white (the crack path).
    overlay: &'a [Vec<[f64; 2]>],
    /// Unit of the axes.
    length_unit: &'a str,
}

/// Where the map ended up on the image (used by the tests to probe pixels).
#[cfg_attr(not(test), allow(dead_code))]
#[derive(Debug, Clone)]
struct MapGeometry {
    /// Pixel columns and rows of the map's plotting area.
    plot_px: (Range<i32>, Range<i32>),
    /// Axis ranges in mm.
    ranges: (Range<f64>, Range<f64>),
    /// Pixel position of the midpoint of every line, drawn or not.
    midpoints_px: Vec<(i32, i32)>,
    /// Line width in pixels.
    line_width: f64,
}

impl TrussMap<'_> {
    /// Width of the map's plotting area in pixels.
    fn plot_width() -> u32 {
        MAP_WIDTH - BAR_COLUMN_WIDTH - 2 * CHART_MARGIN - Y_LABEL_AREA
    }

    /// Total image height for this domain.
    fn image_height(&self) -> u32 {
        TITLE_HEIGHT + 2 * CHART_MARGIN + X_LABEL_AREA + self.domain.plot_height(Self::plot_width())
    }

    /// Draws title, map and color bar onto `root`.
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<MapGeometry, DrawError> {
        root.fill(&WHITE).map_err(|e| DrawError::of(&e))?;
        let (top, body) = root.split_vertically(TITLE_HEIGHT);
        if !self.title.trim().is_empty() {
            let style = ("sans-serif", 24)
                .into_font()
                .color(&BLACK)
                .pos(Pos::new(HPos::Center, VPos::Center));
            let (w, h) = top.dim_in_pixel();
            top.draw_text(self.title, &style, ((w / 2) as i32, (h / 2) as i32))
                .map_err(|e| DrawError::of(&e))?;
        }
        let (map_area, bar_area) = body.split_horizontally(MAP_WIDTH - BAR_COLUMN_WIDTH);
        let geometry = self.draw_map(&map_area)?;
        self.draw_color_bar(&bar_area)?;
        Ok(geometry)
    }

    /// Draws the axes and the masked trusses.
    fn draw_map<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
    ) -> Result<MapGeometry, DrawError> {
        let builder = || {
            let mut b = ChartBuilder::on(area);
            b.margin(CHART_MARGIN)
                .x_label_area_size(X_LABEL_AREA)
                .y_label_area_size(Y_LABEL_AREA);
            b
        };
        // Measure the plotting area first (building a chart without caption
        // draws nothing), then fit the axis ranges to it at equal aspect.
        let plot_px = builder()
            .build_cartesian_2d(0.0..1.0, 0.0..1.0)
            .map_err(|e| DrawError::of(&e))?
            .plotting_area()
            .get_pixel_range();
        let width = plot_px.0.len() as u32;
        let height = plot_px.1.len() as u32;
        let (xr, yr) = self.domain.equal_aspect_ranges(width, height);
        let mut chart = builder()
            .build_cartesian_2d(xr.clone(), yr.clone())
            .map_err(|e| DrawError::of(&e))?;
        let (x_span, y_span) = (xr.end - xr.start, yr.end - yr.start);
        chart
            .configure_mesh()
            .disable_mesh()
            .set_all_tick_mark_size(5)
            .x_desc(format!("x ({})", self.length_unit))
            .y_desc(format!("y ({})", self.length_unit))
            .x_labels(8)
            .y_labels(8)
            .x_label_formatter(&|v| format_tick(*v, x_span))
            .y_label_formatter(&|v| format_tick(*v, y_span))
            .axis_desc_style(("sans-serif", 18))
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(|e| DrawError::of(&e))?;

        let s = self.snapshot;
        let plot_px = chart.plotting_area().get_pixel_range();
        let (width, height) = (plot_px.0.len() as u32, plot_px.1.len() as u32);
        let px_per_mm = f64::from(width.max(1)) / x_span;
        let line_width_sub = line_width_subpixels(s, px_per_mm);
        let image = self.render_lines(width, height, (xr.clone(), yr.clone()), line_width_sub)?;
        let element = BitMapElement::with_owned_buffer((0, 0), (width, height), image)
            .ok_or_else(|| DrawError("the truss image buffer has the wrong size".into()))?;
        chart
            .plotting_area()
            .strip_coord_spec()
            .draw(&element)
            .map_err(|e| DrawError::of(&e))?;

        let point = |i: usize| (s.points[i][0], s.points[i][1]);
        let midpoints_px = s
            .lines
            .iter()
            .map(|&[a, b]| {
                let (pa, pb) = (point(a), point(b));
                chart.backend_coord(&(0.5 * (pa.0 + pb.0), 0.5 * (pa.1 + pb.1)))
            })
            .collect();
        Ok(MapGeometry {
            plot_px,
            ranges: (xr, yr),
            midpoints_px,
            line_width: f64::from(line_width_sub) / f64::from(SUPERSAMPLING),
        })
    }

    /// Draws the masked trusses on white at `SUPERSAMPLING` times the resolution and averages down to `width` × `height` RGB pixels.
    ///
    /// The averaging anti-aliases the lines, which keeps dense lattices free
    /// of moiré patterns that could be mistaken for cracks.
    fn render_lines(
        &self,
        width: u32,
        height: u32,
        (xr, yr): (Range<f64>, Range<f64>),
        line_width_sub: u32,
    ) -> Result<Vec<u8>, DrawError> {
        let k = SUPERSAMPLING as usize;
        let (w, h) = (width as usize, height as usize);
        let (sw, sh) = (w * k, h * k);
        let mut fine = vec![255u8; sw * sh * 3];
        {
            let area =
                BitMapBackend::with_buffer(&mut fine, (sw as u32, sh as u32)).into_drawing_area();
            let mut chart = ChartBuilder::on(&area)
                .build_cartesian_2d(xr, yr)
                .map_err(|e| DrawError::of(&e))?;
            let s = self.snapshot;
            if !self.fill.is_empty() {
                // Corner and mid-side nodes of the four sub-triangles of a P2 triangle.
                const SUB: [[usize; 3]; 4] = [[0, 3, 5], [3, 1, 4], [5, 4, 2], [3, 4, 5]];
                let fill = self.fill;
                chart
                    .draw_series(s.quadratic_triangles.iter().flat_map(|t| {
                        SUB.iter().map(move |sub| {
                            let v = sub.iter().map(|&k| fill[t[k]]).sum::<f64>() / 3.0;
                            let pts: Vec<(f64, f64)> = sub
                                .iter()
                                .map(|&k| (s.points[t[k]][0], s.points[t[k]][1]))
                                .collect();
                            Polygon::new(pts, self.scale.color(v).filled())
                        })
                    }))
                    .map_err(|e| DrawError::of(&e))?;
            }
            // Undefined values first, then by increasing value, so that the
            // largest values stay visible where lines cross.
            let mut drawn: Vec<usize> = (0..s.lines.len()).filter(|&i| self.mask[i]).collect();
            drawn.sort_by(|&a, &b| {
                let (va, vb) = (self.values[a], self.values[b]);
                (!va.is_nan()).cmp(&!vb.is_nan()).then(va.total_cmp(&vb))
            });
            let point = |i: usize| (s.points[i][0], s.points[i][1]);
            chart
                .draw_series(drawn.iter().map(|&i| {
                    let [a, b] = s.lines[i];
                    let style = self
                        .scale
                        .color(self.values[i])
                        .stroke_width(line_width_sub);
                    PathElement::new(vec![point(a), point(b)], style)
                }))
                .map_err(|e| DrawError::of(&e))?;
            chart
                .draw_series(self.overlay.iter().map(|line| {
                    let pts: Vec<(f64, f64)> = line.iter().map(|p| (p[0], p[1])).collect();
                    PathElement::new(pts, WHITE.stroke_width(2 * SUPERSAMPLING))
                }))
                .map_err(|e| DrawError::of(&e))?;
            area.present().map_err(|e| DrawError::of(&e))?;
        }
        let mut coarse = vec![0u8; w * h * 3];
        let samples = (k * k) as u32;
        for y in 0..h {
            for x in 0..w {
                let mut sum = [0u32; 3];
                for fy in y * k..(y + 1) * k {
                    let row = fy * sw;
                    for fx in x * k..(x + 1) * k {
                        let i = 3 * (row + fx);
                        for (c, total) in sum.iter_mut().enumerate() {
                            *total += u32::from(fine[i + c]);
                        }
                    }
                }
                let o = 3 * (y * w + x);
                for (c, total) in sum.iter().enumerate() {
                    coarse[o + c] = ((total + samples / 2) / samples) as u8;
                }
            }
        }
        Ok(coarse)
    }

    /// Draws the vertical color bar with tick labels, the quantity label and the NaN note.
    fn draw_color_bar<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawError> {
        let ColorScale { lo, hi } = self.scale;
        let span = hi - lo;
        let mut bar = ChartBuilder::on(area)
            .margin_top(CHART_MARGIN)
            .margin_bottom(CHART_MARGIN + X_LABEL_AREA)
            .margin_left(BAR_LEFT_GAP)
            .margin_right(5)
            .set_label_area_size(LabelAreaPosition::Right, BAR_LABEL_AREA)
            .build_cartesian_2d(0.0..1.0, lo..hi)
            .map_err(|e| DrawError::of(&e))?;
        bar.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .set_tick_mark_size(LabelAreaPosition::Right, 6)
            .y_labels(7)
            .y_label_formatter(&|v| format_tick(*v, span))
            .y_desc(self.label)
            .axis_desc_style(("sans-serif", 18))
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(|e| DrawError::of(&e))?;
        let step = span / BAR_STEPS as f64;
        bar.draw_series((0..BAR_STEPS).map(|i| {
            let y0 = lo + step * i as f64;
            let y1 = if i + 1 == BAR_STEPS { hi } else { y0 + step };
            let color = viridis((i as f64 + 0.5) / BAR_STEPS as f64);
            Rectangle::new([(0.0, y0), (1.0, y1)], color.filled())
        }))
        .map_err(|e| DrawError::of(&e))?;
        bar.draw_series(std::iter::once(Rectangle::new(
            [(0.0, lo), (1.0, hi)],
            BLACK.stroke_width(1),
        )))
        .map_err(|e| DrawError::of(&e))?;

        let any_nan = self
            .mask
            .iter()
            .zip(self.values)
            .any(|(&m, v)| m && v.is_nan());
        if any_nan {
            let (_, h) = area.dim_in_pixel();
            let y = (h - CHART_MARGIN - X_LABEL_AREA / 2) as i32;
            let x = BAR_LEFT_GAP as i32;
            area.draw(&Rectangle::new(
                [(x, y - 7), (x + 14, y + 7)],
                UNDEFINED_COLOR.filled(),
            ))
            .map_err(|e| DrawError::of(&e))?;
            let style = ("sans-serif", 15)
                .into_font()
                .color(&BLACK)
                .pos(Pos::new(HPos::Left, VPos::Center));
            area.draw_text("gray: NaN", &style, (x + 20, y))
                .map_err(|e| DrawError::of(&e))?;
        }
        Ok(())
    }
}

/// Line width in sub-pixels: about 20 % of the median truss length on screen, between 2/3 px and 6 px.
///
/// Lines thinner than the lattice spacing keep a one-truss-wide crack visible.
fn line_width_subpixels(s: &FieldSnapshot, px_per_mm: f64) -> u32 {
    let mut lengths: Vec<f64> = s
        .lines
        .iter()
        .map(|&[a, b]| {
            let (pa, pb) = (s.points[a], s.points[b]);
            (pa[0] - pb[0]).hypot(pa[1] - pb[1]) * px_per_mm
        })
        .collect();
    if lengths.is_empty() {
        return SUPERSAMPLING;
    }
    lengths.sort_by(f64::total_cmp);
    let median = lengths[lengths.len() / 2];
    let sub = f64::from(SUPERSAMPLING);
    (0.2 * median * sub).round().clamp(2.0, 6.0 * sub) as u32
}

/// Tick label for `v` on an axis spanning `span`: enough digits to resolve a hundredth of the span, trailing zeros trimmed.
fn format_tick(v: f64, span: f64) -> String {
    let magnitude = v.abs();
    if !span.is_finite() || span <= 0.0 {
        return format!("{v}");
    }
    if magnitude <= 1e-9 * span {
        return "0".to_string();
    }
    let span_exp = span.log10().floor();
    if !(1e-3..1e5).contains(&magnitude) {
        // Scientific: as many mantissa digits as the span needs.
        let digits = (magnitude.log10().floor() - span_exp + 2.0).clamp(1.0, 8.0) as usize;
        let text = format!("{v:.digits$e}");
        let (mantissa, exponent) = text.split_once('e').unwrap_or((&text, "0"));
        return format!("{}e{exponent}", trim_zeros(mantissa));
    }
    let decimals = (2.0 - span_exp).clamp(0.0, 8.0) as usize;
    let text = trim_zeros(&format!("{v:.decimals$}"));
    // A tick at a rounded zero reads "0", not "-0".
    if text == "-0" { "0".to_string() } else { text }
}

/// Removes trailing zeros after a decimal point, and the point if nothing follows it.
fn trim_zeros(text: &str) -> String {
    if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        text.to_string()
    }
}

impl From<FsError> for FieldsError {
    fn from(e: FsError) -> Self {
        FieldsError::Io {
            path: e.path,
            source: e.source,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs;
    use std::sync::atomic::{AtomicUsize, Ordering};
    use vtkio::model::Piece;

    /// A fresh, empty directory under the system temp dir, removed on drop.
    struct TempDir(PathBuf);

    impl TempDir {
        fn new(tag: &str) -> Self {
            static COUNTER: AtomicUsize = AtomicUsize::new(0);
            let n = COUNTER.fetch_add(1, Ordering::Relaxed);
            let nanos = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_nanos())
                .unwrap_or(0);
            let dir = std::env::temp_dir().join(format!(
                "rupture-fields-{tag}-{}-{n}-{nanos}",
                std::process::id()
            ));
            fs::create_dir_all(&dir).expect("create temp dir");
            TempDir(dir)
        }

        fn path(&self, name: &str) -> PathBuf {
            self.0.join(name)
        }

        /// Names of the files in the directory, sorted.
        fn listing(&self) -> Vec<String> {
            let mut names: Vec<String> = fs::read_dir(&self.0)
                .expect("read temp dir")
                .map(|e| {
                    e.expect("dir entry")
                        .file_name()
                        .to_string_lossy()
                        .into_owned()
                })
                .collect();
            names.sort();
            names
        }
    }

    impl Drop for TempDir {
        fn drop(&mut self) {
            let _ = fs::remove_dir_all(&self.0);
        }
    }

    /// 3×3 nodes 10 mm apart: 6 horizontal, 6 vertical and 4 diagonal trusses.
    fn toy() -> FieldSnapshot {
        let points: Vec<[f64; 2]> = (0..9)
            .map(|i| [10.0 * (i % 3) as f64, 10.0 * (i / 3) as f64])
            .collect();
        let mut lines = Vec::new();
        for r in 0..3 {
            for c in 0..2 {
                lines.push([3 * r + c, 3 * r + c + 1]);
            }
        }
        for r in 0..2 {
            for c in 0..3 {
                lines.push([3 * r + c, 3 * r + c + 3]);
            }
        }
        lines.extend([[0, 4], [2, 4], [4, 6], [4, 8]]);
        let n = lines.len();
        let p: Vec<f64> = (0..9)
            .map(|i| {
                if i == 4 {
                    f64::NAN
                } else {
                    0.1 * i as f64 + 1.0 / 3.0
                }
            })
            .collect();
        let u: Vec<[f64; 2]> = (0..9)
            .map(|i| [1e-3 * i as f64, -2.5e-4 * i as f64])
            .collect();
        let e: Vec<f64> = (0..n)
            .map(|k| if k == 3 { 0.0 } else { 3.0e4 + k as f64 })
            .collect();
        let stress: Vec<f64> = (0..n).map(|k| 0.7 * k as f64).collect();
        let damage: Vec<f64> = (0..n).map(|k| (k % 3) as f64).collect();
        FieldSnapshot {
            time: 0.25,
            points,
            lines,
            quads: Vec::new(),
            biquads: Vec::new(),
            quadratic_triangles: Vec::new(),
            quadratic_edges: Vec::new(),
            point_scalars: vec![("p".into(), p)],
            point_vectors: vec![("u".into(), u)],
            cell_scalars: vec![
                ("E".into(), e),
                ("abs_stress".into(), stress),
                ("damage".into(), damage),
            ],
        }
    }

    /// The single inline piece of an imported unstructured grid.
    fn only_piece(vtk: vtkio::Vtk) -> UnstructuredGridPiece {
        match vtk.data {
            DataSet::UnstructuredGrid { mut pieces, .. } => {
                assert_eq!(pieces.len(), 1, "expected one piece");
                match pieces.remove(0) {
                    Piece::Inline(p) => *p,
                    other => panic!("expected an inline piece, got {other:?}"),
                }
            }
            other => panic!("expected an unstructured grid, got {other:?}"),
        }
    }

    /// Name, number of components and f64 values of every data array attribute.
    fn arrays(attrs: &[Attribute]) -> Vec<(String, u32, Vec<f64>)> {
        attrs
            .iter()
            .map(|a| match a {
                Attribute::DataArray(DataArray { name, elem, data }) => {
                    let values = data.clone().into_vec::<f64>().expect("Float64 data");
                    (name.clone(), elem.num_comp(), values)
                }
                other => panic!("unexpected attribute {other:?}"),
            })
            .collect()
    }

    /// Bitwise equality, so that NaN == NaN and -0 != 0.
    fn assert_bits_eq(got: &[f64], want: &[f64], what: &str) {
        assert_eq!(got.len(), want.len(), "{what}: length");
        for (i, (g, w)) in got.iter().zip(want).enumerate() {
            assert_eq!(g.to_bits(), w.to_bits(), "{what}[{i}]: got {g}, want {w}");
        }
    }

    #[test]
    fn vtu_round_trips_exactly_through_vtkio() {
        let dir = TempDir::new("vtu");
        let path = dir.path("snap.vtu");
        let s = toy();
        write_vtu(&path, &s).expect("write_vtu");
        assert_eq!(dir.listing(), ["snap.vtu"], "no temporary file left");

        let text = fs::read_to_string(&path).expect("read back");
        assert!(text.contains("type=\"UnstructuredGrid\""));
        assert!(text.contains("header_type=\"UInt64\""));
        assert!(text.contains("byte_order=\"LittleEndian\""));
        assert!(text.contains("format=\"binary\""));
        assert!(
            text.contains("<PointData Scalars=\"p\" Vectors=\"u\">"),
            "active point arrays"
        );
        assert!(
            text.contains("<CellData Scalars=\"E\">"),
            "active cell array"
        );

        let piece = only_piece(vtkio::Vtk::import(&path).expect("vtkio import"));
        assert_eq!(piece.num_points(), 9);
        let points = piece
            .points
            .clone()
            .into_vec::<f64>()
            .expect("Float64 points");
        let want_points: Vec<f64> = s.points.iter().flat_map(|p| [p[0], p[1], 0.0]).collect();
        assert_bits_eq(&points, &want_points, "points");

        assert_eq!(piece.cells.num_cells(), 16);
        assert!(piece.cells.types.iter().all(|&t| t == CellType::Line));
        match &piece.cells.cell_verts {
            VertexNumbers::XML {
                connectivity,
                offsets,
            } => {
                let want: Vec<u64> = s
                    .lines
                    .iter()
                    .flat_map(|l| [l[0] as u64, l[1] as u64])
                    .collect();
                assert_eq!(connectivity, &want);
                assert_eq!(offsets.len(), 16);
                assert_eq!(offsets[0], 2);
                assert_eq!(offsets[15], 32);
            }
            other => panic!("unexpected vertex numbers {other:?}"),
        }

        let point = arrays(&piece.data.point);
        let names: Vec<&str> = point.iter().map(|a| a.0.as_str()).collect();
        assert_eq!(names, ["p", "u"]);
        assert_eq!(point[0].1, 1);
        assert_bits_eq(&point[0].2, &s.point_scalars[0].1, "p");
        assert!(point[0].2[4].is_nan(), "NaN pressure survives");
        assert_eq!(point[1].1, 3);
        let want_u: Vec<f64> = s.point_vectors[0]
            .1
            .iter()
            .flat_map(|v| [v[0], v[1], 0.0])
            .collect();
        assert_bits_eq(&point[1].2, &want_u, "u");

        let cell = arrays(&piece.data.cell);
        let names: Vec<&str> = cell.iter().map(|a| a.0.as_str()).collect();
        assert_eq!(names, ["E", "abs_stress", "damage"]);
        for ((_, comps, got), (name, want)) in cell.iter().zip(&s.cell_scalars) {
            assert_eq!(*comps, 1);
            assert_bits_eq(got, want, name);
        }
        assert_eq!(cell[0].2[3], 0.0);
        assert_eq!(cell[2].2[5], 2.0);
    }

    #[test]
    fn quads_follow_the_lines_with_their_cell_data() {
        let dir = TempDir::new("vtu-quads");
        let path = dir.path("mixed.vtu");
        let mut s = toy();
        let n_lines = s.lines.len();
        s.quads = vec![[0, 1, 4, 3], [1, 2, 5, 4]];
        s.cell_scalars = vec![("c".into(), (0..n_lines + 2).map(|k| k as f64).collect())];
        write_vtu(&path, &s).expect("write");
        let piece = only_piece(vtkio::Vtk::import(&path).expect("import"));
        let VertexNumbers::XML {
            connectivity,
            offsets,
        } = &piece.cells.cell_verts
        else {
            panic!("XML cells expected");
        };
        assert_eq!(piece.cells.types.len(), n_lines + 2);
        assert!(
            piece.cells.types[n_lines..]
                .iter()
                .all(|t| *t == CellType::Quad)
        );
        assert_eq!(
            offsets[n_lines..],
            [2 * n_lines as u64 + 4, 2 * n_lines as u64 + 8]
        );
        assert_eq!(connectivity[2 * n_lines..], [0, 1, 4, 3, 1, 2, 5, 4]);
        assert_eq!(arrays(&piece.data.cell)[0].2.len(), n_lines + 2);
        s.quads[1] = [1, 2, 5, 99];
        assert!(matches!(s.validate(), Err(FieldsError::Invalid(m)) if m.contains("quad 1")));
        s.quads.pop();
        assert!(matches!(s.validate(), Err(FieldsError::Invalid(m)) if m.contains("one per cell")));
    }

    #[test]
    fn biquadratic_quads_and_quadratic_edges_are_written_as_vtk_types_28_and_21() {
        let dir = TempDir::new("vtu-q9");
        let path = dir.path("q9.vtu");
        // One Q9 element on a 3 × 3 node grid (row-major), in VTK's order.
        let points = (0..9).map(|k| [(k % 3) as f64, (k / 3) as f64]).collect();
        let s = FieldSnapshot {
            points,
            biquads: vec![[0, 2, 8, 6, 1, 5, 7, 3, 4]],
            quadratic_edges: vec![[0, 2, 1]],
            point_scalars: vec![("p_Pa".into(), (0..9).map(f64::from).collect())],
            cell_scalars: vec![("c".into(), vec![1.0, 2.0])],
            ..FieldSnapshot::default()
        };
        write_vtu(&path, &s).expect("write");
        let piece = only_piece(vtkio::Vtk::import(&path).expect("import"));
        let VertexNumbers::XML {
            connectivity,
            offsets,
        } = &piece.cells.cell_verts
        else {
            panic!("XML cells expected");
        };
        assert_eq!(
            piece.cells.types,
            [CellType::BiquadraticQuad, CellType::QuadraticEdge]
        );
        assert_eq!(
            piece
                .cells
                .types
                .iter()
                .map(|t| *t as u8)
                .collect::<Vec<_>>(),
            [28, 21]
        );
        assert_eq!(offsets, &[9, 12]);
        assert_eq!(connectivity, &[0, 2, 8, 6, 1, 5, 7, 3, 4, 0, 2, 1]);
        let mut bad = s.clone();
        bad.biquads[0][4] = 9;
        assert!(
            matches!(bad.validate(), Err(FieldsError::Invalid(m)) if m.contains("biquadratic quad 0"))
        );
    }

    #[test]
    fn pvd_parts_list_every_file_of_a_time() {
        let dir = TempDir::new("pvd-parts");
        let path = dir.path("stations.pvd");
        let entries = vec![(0.5, vec!["station_000.vtu".into(), "crack_000.vtu".into()])];
        write_pvd_parts(&path, &entries).expect("write");
        let text = fs::read_to_string(&path).expect("read");
        parse_xml(&text).unwrap_or_else(|e| panic!("malformed pvd ({e}):\n{text}"));
        assert!(text.contains("timestep=\"0.5\" group=\"\" part=\"0\" file=\"station_000.vtu\""));
        assert!(text.contains("timestep=\"0.5\" group=\"\" part=\"1\" file=\"crack_000.vtu\""));
    }

    #[test]
    fn vtu_overwrites_and_handles_an_empty_snapshot() {
        let dir = TempDir::new("vtu-empty");
        let path = dir.path("empty.vtu");
        fs::write(&path, "old content").expect("seed file");
        let empty = FieldSnapshot {
            time: 0.0,
            points: Vec::new(),
            lines: Vec::new(),
            quads: Vec::new(),
            biquads: Vec::new(),
            quadratic_triangles: Vec::new(),
            quadratic_edges: Vec::new(),
            point_scalars: vec![("p".into(), Vec::new())],
            point_vectors: Vec::new(),
            cell_scalars: vec![("E".into(), Vec::new())],
        };
        write_vtu(&path, &empty).expect("write empty snapshot");
        assert_eq!(dir.listing(), ["empty.vtu"]);
        let piece = only_piece(vtkio::Vtk::import(&path).expect("import empty"));
        assert_eq!(piece.num_points(), 0);
        assert_eq!(piece.cells.num_cells(), 0);
    }

    #[test]
    fn write_vtu_rejects_invalid_snapshots_and_leaves_no_file() {
        let dir = TempDir::new("vtu-bad");
        let path = dir.path("bad.vtu");
        let mut s = toy();
        s.lines[2] = [1, 9];
        let err = write_vtu(&path, &s).expect_err("out-of-range line");
        let msg = err.to_string();
        assert!(matches!(err, FieldsError::Invalid(_)), "{err:?}");
        assert!(msg.contains("bad.vtu") && msg.contains("line 2"), "{msg}");
        assert!(
            dir.listing().is_empty(),
            "nothing written: {:?}",
            dir.listing()
        );

        let missing = dir.path("no-such-dir").join("x.vtu");
        let err = write_vtu(&missing, &toy()).expect_err("missing directory");
        assert!(matches!(err, FieldsError::Io { .. }), "{err:?}");
        assert!(err.to_string().contains("x.vtu."), "{err}");
    }

    #[test]
    fn validate_accepts_the_toy_lattice() {
        toy().validate().expect("toy lattice is valid");
    }

    #[test]
    fn validate_rejects_a_line_index_out_of_range() {
        let mut s = toy();
        s.lines[7] = [9, 0];
        let msg = s.validate().expect_err("index 9 of 9 points").to_string();
        assert!(
            msg.contains("line 7") && msg.contains("point 9") && msg.contains("9 points"),
            "{msg}"
        );
    }

    #[test]
    fn validate_rejects_wrong_length_arrays() {
        let mut s = toy();
        s.point_scalars[0].1.pop();
        let msg = s.validate().expect_err("short p").to_string();
        assert!(
            msg.contains("\"p\"") && msg.contains("8 values") && msg.contains("expected 9"),
            "{msg}"
        );

        let mut s = toy();
        s.point_vectors[0].1.push([0.0, 0.0]);
        let msg = s.validate().expect_err("long u").to_string();
        assert!(msg.contains("\"u\"") && msg.contains("10 values"), "{msg}");

        let mut s = toy();
        s.cell_scalars[1].1.truncate(3);
        let msg = s.validate().expect_err("short abs_stress").to_string();
        assert!(
            msg.contains("\"abs_stress\"") && msg.contains("expected 16 (one per cell)"),
            "{msg}"
        );
    }

    #[test]
    fn validate_rejects_bad_names_and_coordinates() {
        let mut s = toy();
        s.cell_scalars[2].0 = "E".into();
        assert!(
            s.validate()
                .expect_err("duplicate")
                .to_string()
                .contains("used twice")
        );

        let mut s = toy();
        s.point_vectors[0].0 = "p".into();
        assert!(
            s.validate().is_err(),
            "point scalar and vector share a name"
        );

        let mut s = toy();
        s.point_scalars[0].0 = "a<b".into();
        assert!(s.validate().is_err());

        let mut s = toy();
        s.cell_scalars[0].0.clear();
        assert!(
            s.validate()
                .expect_err("empty")
                .to_string()
                .contains("empty name")
        );

        let mut s = toy();
        s.points[5][1] = f64::NAN;
        assert!(
            s.validate()
                .expect_err("NaN point")
                .to_string()
                .contains("point 5")
        );

        let mut s = toy();
        s.time = f64::INFINITY;
        assert!(s.validate().is_err());
    }

    /// A start tag's name and unescaped attributes.
    type Element = (String, Vec<(String, String)>);

    /// A minimal XML well-formedness check for the small documents written here:
    /// an optional declaration, one root, nested elements, quoted attributes,
    /// only whitespace between tags and only the five predefined entities.
    fn parse_xml(text: &str) -> Result<Vec<Element>, String> {
        let mut rest = text.trim_start();
        if let Some(after) = rest.strip_prefix("<?xml") {
            let end = after.find("?>").ok_or("unterminated declaration")?;
            rest = &after[end + 2..];
        }
        let mut stack: Vec<String> = Vec::new();
        let mut elements = Vec::new();
        let mut roots = 0;
        loop {
            let trimmed = rest.trim_start();
            if trimmed.is_empty() {
                break;
            }
            let Some(tag) = trimmed.strip_prefix('<') else {
                return Err(format!(
                    "text outside tags: {:?}",
                    &trimmed[..trimmed.len().min(20)]
                ));
            };
            let end = tag.find('>').ok_or("unterminated tag")?;
            let (inner, after) = (&tag[..end], &tag[end + 1..]);
            rest = after;
            if let Some(name) = inner.strip_prefix('/') {
                match stack.pop() {
                    Some(open) if open == name.trim() => continue,
                    other => return Err(format!("</{name}> closes {other:?}")),
                }
            }
            let (inner, self_closing) = match inner.strip_suffix('/') {
                Some(i) => (i, true),
                None => (inner, false),
            };
            let name_end = inner.find(char::is_whitespace).unwrap_or(inner.len());
            let name = &inner[..name_end];
            if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                return Err(format!("bad element name {name:?}"));
            }
            let mut attrs = Vec::new();
            let mut a = inner[name_end..].trim_start();
            while !a.is_empty() {
                let eq = a
                    .find('=')
                    .ok_or(format!("attribute without value in <{name}>"))?;
                let key = a[..eq].trim().to_string();
                let value_start = a[eq + 1..].strip_prefix('"').ok_or("unquoted attribute")?;
                let close = value_start.find('"').ok_or("unterminated attribute")?;
                let raw = &value_start[..close];
                if raw.contains('<') {
                    return Err(format!("raw < in attribute {key}"));
                }
                let mut value = raw.to_string();
                for (entity, c) in [
                    ("&lt;", "<"),
                    ("&gt;", ">"),
                    ("&quot;", "\""),
                    ("&apos;", "'"),
                ] {
                    value = value.replace(entity, c);
                }
                if value.replace("&amp;", "").contains('&') {
                    return Err(format!("bare & in attribute {key}"));
                }
                attrs.push((key, value.replace("&amp;", "&")));
                a = value_start[close + 1..].trim_start();
            }
            if stack.is_empty() {
                roots += 1;
            }
            elements.push((name.to_string(), attrs));
            if !self_closing {
                stack.push(name.to_string());
            }
        }
        if !stack.is_empty() {
            return Err(format!("unclosed elements {stack:?}"));
        }
        if roots != 1 {
            return Err(format!("{roots} root elements"));
        }
        Ok(elements)
    }

    #[test]
    fn xml_checker_rejects_malformed_documents() {
        assert!(parse_xml("<a><b/></a>").is_ok());
        assert!(parse_xml("<a><b></a>").is_err());
        assert!(parse_xml("<a x=\"1 & 2\"/>").is_err());
        assert!(parse_xml("<a/><b/>").is_err());
        assert!(parse_xml("<a x=1/>").is_err());
    }

    #[test]
    fn pvd_is_well_formed_and_lists_every_entry() {
        let dir = TempDir::new("pvd");
        let path = dir.path("series.pvd");
        let entries = vec![
            (0.0, "snap_0000.vtu".to_string()),
            (0.5, "snap_0001.vtu".to_string()),
            (1.0 / 3.0, "sub dir/snap_0002.vtu".to_string()),
            (1.5e-7, "a&b<\"c\">.vtu".to_string()),
            (2.5e20, "snap_0004.vtu".to_string()),
        ];
        write_pvd(&path, &entries).expect("write_pvd");
        assert_eq!(dir.listing(), ["series.pvd"]);
        let text = fs::read_to_string(&path).expect("read pvd");
        let elements = parse_xml(&text).unwrap_or_else(|e| panic!("malformed pvd ({e}):\n{text}"));
        let names: Vec<&str> = elements.iter().map(|e| e.0.as_str()).take(2).collect();
        assert_eq!(names, ["VTKFile", "Collection"]);
        let root = &elements[0].1;
        assert!(
            root.contains(&("type".into(), "Collection".into())),
            "{root:?}"
        );
        let datasets: Vec<&Element> = elements.iter().filter(|e| e.0 == "DataSet").collect();
        assert_eq!(datasets.len(), entries.len());
        for ((_, attrs), (time, file)) in datasets.iter().zip(&entries) {
            let get = |k: &str| {
                attrs
                    .iter()
                    .find(|(key, _)| key == k)
                    .map(|(_, v)| v.clone())
                    .unwrap_or_else(|| panic!("missing {k} in {attrs:?}"))
            };
            let t: f64 = get("timestep").parse().expect("numeric timestep");
            assert_eq!(t.to_bits(), time.to_bits(), "time {time} round-trips");
            assert_eq!(&get("file"), file);
        }
        assert!(text.contains("timestep=\"0.5\"") && text.contains("file=\"snap_0001.vtu\""));

        write_pvd(&path, &[]).expect("empty collection");
        let text = fs::read_to_string(&path).expect("read empty pvd");
        let elements = parse_xml(&text).expect("well-formed empty pvd");
        assert_eq!(elements.len(), 2);
    }

    #[test]
    fn pvd_rejects_bad_entries() {
        let dir = TempDir::new("pvd-bad");
        let path = dir.path("bad.pvd");
        let err = write_pvd(&path, &[(f64::NAN, "a.vtu".into())]).expect_err("NaN time");
        assert!(err.to_string().contains("bad.pvd") && err.to_string().contains("entry 0"));
        assert!(write_pvd(&path, &[(0.0, String::new())]).is_err());
        assert!(write_pvd(&path, &[(0.0, "a\nb.vtu".into())]).is_err());
        assert!(dir.listing().is_empty());
    }

    #[test]
    fn times_are_written_so_that_they_parse_back_exactly() {
        for t in [
            0.0,
            -0.0,
            1.0,
            0.1,
            1.0 / 3.0,
            1e-4,
            9.99e-5,
            1e-300,
            123456.789,
            1e16,
            -7.5e22,
        ] {
            let text = format_time(t);
            let back: f64 = text.parse().expect("parses");
            assert_eq!(back.to_bits(), t.to_bits(), "{t} -> {text}");
            assert!(text.len() < 30, "{text}");
        }
    }

    /// The toy lattice with its middle column of vertical trusses and the diagonals through node 4 broken.
    fn cracked_toy() -> (FieldSnapshot, Vec<f64>, Vec<bool>) {
        let s = toy();
        let values = s.cell_scalars[1].1.clone();
        let mask: Vec<bool> = (0..s.lines.len())
            .map(|k| ![7, 10, 12, 13].contains(&k))
            .collect();
        (s, values, mask)
    }

    /// True if the first bytes are the PNG signature.
    fn is_png(path: &Path) -> bool {
        fs::read(path).is_ok_and(|b| b.starts_with(b"\x89PNG\r\n\x1a\n"))
    }

    #[test]
    fn truss_map_writes_a_png() {
        let dir = TempDir::new("map");
        let path = dir.path("map.png");
        let (s, values, mask) = cracked_toy();
        plot_truss_map(
            &path,
            &s,
            &values,
            &mask,
            0.0,
            10.5,
            "toy lattice, t = 0.25 s",
            "|σ| (MPa)",
        )
        .expect("plot");
        assert!(is_png(&path));
        assert_eq!(dir.listing(), ["map.png"], "no temporary file left");
    }

    #[test]
    fn truss_map_handles_degenerate_scales_and_masks() {
        let dir = TempDir::new("map-edge");
        let (s, values, mask) = cracked_toy();
        let p = dir.path("flat.png");
        plot_truss_map(&p, &s, &values, &mask, 2.0, 2.0, "lo == hi", "v").expect("lo == hi draws");
        assert!(is_png(&p));
        let p = dir.path("zero.png");
        plot_truss_map(&p, &s, &values, &mask, 0.0, 0.0, "", "v").expect("lo == hi == 0 draws");
        assert!(is_png(&p));
        let p = dir.path("none.png");
        let none = vec![false; s.lines.len()];
        plot_truss_map(&p, &s, &values, &none, 0.0, 1.0, "all broken", "v")
            .expect("empty mask draws");
        assert!(is_png(&p));
        let p = dir.path("nan.png");
        let nan = vec![f64::NAN; s.lines.len()];
        plot_truss_map(&p, &s, &nan, &mask, 0.0, 1.0, "undefined", "v").expect("NaN values draw");
        assert!(is_png(&p));

        let mut bare = s.clone();
        bare.lines.clear();
        bare.cell_scalars.clear();
        let p = dir.path("nolines.png");
        plot_truss_map(&p, &bare, &[], &[], 0.0, 1.0, "points only", "v").expect("no lines draws");
        assert!(is_png(&p));

        for (tag, factor) in [("tiny", 1e-200), ("far", 1e200)] {
            let mut scaled = s.clone();
            scaled
                .points
                .iter_mut()
                .for_each(|p| *p = [p[0] * factor, p[1] * factor]);
            let p = dir.path(&format!("{tag}.png"));
            plot_truss_map(&p, &scaled, &values, &mask, 0.0, 1.0, tag, "v")
                .expect("scaled lattice");
            assert!(is_png(&p));
        }
        let mut wide = s.clone();
        wide.points.iter_mut().for_each(|p| p[0] *= 1e4);
        let p = dir.path("wide.png");
        plot_truss_map(&p, &wide, &values, &mask, -1e-9, 1e-9, "wide", "v").expect("wide lattice");
        assert!(is_png(&p));

        let mut line = s.clone();
        line.points.iter_mut().for_each(|p| p[1] = 0.0);
        let p = dir.path("collinear.png");
        plot_truss_map(&p, &line, &values, &mask, 0.0, 1.0, "flat", "v").expect("zero height");
        assert!(is_png(&p));
    }

    #[test]
    fn truss_map_rejects_bad_input_with_clear_errors() {
        let dir = TempDir::new("map-bad");
        let p = dir.path("bad.png");
        let (s, values, mask) = cracked_toy();
        let check = |r: Result<(), FieldsError>, needle: &str| {
            let err = r.expect_err(needle);
            let msg = err.to_string();
            assert!(matches!(err, FieldsError::Invalid(_)), "{err:?}");
            assert!(msg.contains("bad.png") && msg.contains(needle), "{msg}");
        };
        check(
            plot_truss_map(&p, &s, &values, &mask, 1.0, 0.0, "", ""),
            "lo > hi",
        );
        check(
            plot_truss_map(&p, &s, &values, &mask, f64::NAN, 1.0, "", ""),
            "not finite",
        );
        check(
            plot_truss_map(&p, &s, &values, &mask, -f64::MAX, f64::MAX, "", ""),
            "too wide",
        );
        check(
            plot_truss_map(&p, &s, &values[1..], &mask, 0.0, 1.0, "", ""),
            "15 values given for 16 lines",
        );
        check(
            plot_truss_map(&p, &s, &values, &mask[1..], 0.0, 1.0, "", ""),
            "15 mask entries",
        );
        let mut broken = s.clone();
        broken.lines[0] = [0, 99];
        check(
            plot_truss_map(&p, &broken, &values, &mask, 0.0, 1.0, "", ""),
            "point 99",
        );
        let empty = FieldSnapshot {
            time: 0.0,
            points: Vec::new(),
            lines: Vec::new(),
            quads: Vec::new(),
            biquads: Vec::new(),
            quadratic_triangles: Vec::new(),
            quadratic_edges: Vec::new(),
            point_scalars: Vec::new(),
            point_vectors: Vec::new(),
            cell_scalars: Vec::new(),
        };
        check(
            plot_truss_map(&p, &empty, &[], &[], 0.0, 1.0, "", ""),
            "no points",
        );
        let svg = dir.path("bad.svg");
        let err = plot_truss_map(&svg, &s, &values, &mask, 0.0, 1.0, "", "").expect_err("svg");
        assert!(err.to_string().contains(".png"), "{err}");
        assert!(dir.listing().is_empty(), "{:?}", dir.listing());
    }

    /// Renders the map into memory and returns the pixels (RGB, row-major) with the geometry.
    fn render(map: &TrussMap) -> (Vec<u8>, MapGeometry, u32) {
        let height = map.image_height();
        let mut buf = vec![0u8; (MAP_WIDTH * height * 3) as usize];
        let geometry = {
            let root =
                BitMapBackend::with_buffer(&mut buf, (MAP_WIDTH, height)).into_drawing_area();
            let g = map.draw(&root).expect("draw into buffer");
            root.present().expect("present");
            g
        };
        (buf, geometry, height)
    }

    #[test]
    fn broken_trusses_leave_a_gap_and_intact_ones_carry_their_color() {
        assert!(crate::output::plot::font_registered());
        let (s, values, mask) = cracked_toy();
        let map = TrussMap {
            snapshot: &s,
            values: &values,
            mask: &mask,
            scale: ColorScale::new(0.0, 10.5).expect("scale"),
            domain: Domain::around(&s.points).expect("domain"),
            title: "probe",
            label: "v",
            fill: &[],
            overlay: &[],
            length_unit: "mm",
        };
        let (buf, g, height) = render(&map);
        let pixel = |(x, y): (i32, i32)| {
            assert!(x >= 0 && y >= 0 && (x as u32) < MAP_WIDTH && (y as u32) < height);
            let i = 3 * (y as usize * MAP_WIDTH as usize + x as usize);
            RGBColor(buf[i], buf[i + 1], buf[i + 2])
        };
        for (k, &mid) in g.midpoints_px.iter().enumerate() {
            let got = pixel(mid);
            if mask[k] {
                let want = map.scale.color(values[k]);
                assert_eq!(got, want, "intact truss {k} at {mid:?}");
            } else {
                assert_eq!(got, WHITE, "broken truss {k} at {mid:?} must not be drawn");
            }
        }
        assert_eq!(g.line_width, 6.0, "a 3×3 lattice gets the thickest lines");

        // Equal aspect: the same number of mm per pixel on both axes.
        let (xr, yr) = &g.ranges;
        let (px, py) = &g.plot_px;
        let mm_x = (xr.end - xr.start) / px.len() as f64;
        let mm_y = (yr.end - yr.start) / py.len() as f64;
        assert!((mm_x / mm_y - 1.0).abs() < 1e-12, "{mm_x} vs {mm_y} mm/px");
        // The square toy lattice gets a square plotting area.
        assert_eq!(px.len(), py.len());
    }

    #[test]
    fn equal_aspect_ranges_contain_the_domain() {
        let d = Domain {
            x: (0.0, 100.0),
            y: (-5.0, 5.0),
        };
        let h = d.plot_height(600);
        assert_eq!(
            h, PLOT_HEIGHT_RANGE.0 as u32,
            "a flat domain is clamped to the minimum height"
        );
        let (xr, yr) = d.equal_aspect_ranges(600, h);
        assert!(xr.start <= 0.0 && xr.end >= 100.0 && yr.start <= -5.0 && yr.end >= 5.0);
        let ratio = ((xr.end - xr.start) / 600.0) / ((yr.end - yr.start) / f64::from(h));
        assert!((ratio - 1.0).abs() < 1e-12, "{ratio}");
        assert_eq!(xr, 0.0..100.0, "the binding axis is not widened");

        let tall = Domain {
            x: (0.0, 10.0),
            y: (0.0, 1000.0),
        };
        let h = tall.plot_height(600);
        assert_eq!(
            h, PLOT_HEIGHT_RANGE.1 as u32,
            "a tall domain is clamped to the maximum height"
        );
        let (xr, yr) = tall.equal_aspect_ranges(600, h);
        assert_eq!(yr, 0.0..1000.0, "y binds and is not widened");
        assert!(xr.start < 0.0 && xr.end > 10.0, "{xr:?}");
        let ratio = ((xr.end - xr.start) / 600.0) / ((yr.end - yr.start) / f64::from(h));
        assert!((ratio - 1.0).abs() < 1e-12, "{ratio}");
    }

    #[test]
    fn viridis_and_color_scale() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(0.5), RGBColor(33, 145, 140));
        assert_eq!(viridis(-3.0), viridis(0.0));
        assert_eq!(viridis(7.0), viridis(1.0));
        assert_eq!(viridis(0.05), RGBColor(70, 19, 101));
        let sc = ColorScale::new(10.0, 20.0).expect("scale");
        assert_eq!(sc.color(10.0), viridis(0.0));
        assert_eq!(sc.color(25.0), viridis(1.0));
        assert_eq!(sc.color(f64::NEG_INFINITY), viridis(0.0));
        assert_eq!(sc.color(f64::NAN), UNDEFINED_COLOR);
        let flat = ColorScale::new(2.0, 2.0).expect("flat");
        assert_eq!((flat.lo, flat.hi), (1.9, 2.1));
        assert_eq!(flat.color(2.0), viridis(0.5));
        let zero = ColorScale::new(0.0, 0.0).expect("zero");
        assert_eq!((zero.lo, zero.hi), (-1.0, 1.0));
    }

    #[test]
    fn tick_labels_are_short_and_distinct() {
        assert_eq!(format_tick(2.5, 10.0), "2.5");
        assert_eq!(format_tick(20.0, 100.0), "20");
        assert_eq!(format_tick(0.25, 1.0), "0.25");
        assert_eq!(format_tick(-1e-17, 1.0), "0");
        assert_eq!(format_tick(-0.001, 1.0), "0");
        assert_eq!(format_tick(0.126, 1.0), "0.13");
        assert_eq!(format_tick(3.0e4, 1.0e4), "30000");
        assert_eq!(format_tick(2.5e6, 1e6), "2.5e6");
        assert_eq!(format_tick(1.2345e-4, 1e-5), "1.234e-4");
        assert_eq!(format_tick(0.0, 1.0), "0");
    }
}
