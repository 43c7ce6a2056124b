//! `rupture view`: one self-contained HTML page that plays a run back tick by
//! tick in a browser.
//!
//! # Contract
//!
//! * [`write_view`] reads `RUN_DIR/events.rlog` (or a log file) and writes
//!   one HTML file: the page's JavaScript ([`viewer.js`](self)), its style and
//!   the data are embedded; it loads nothing (no network, no CDN) and opens
//!   from `file://`. The data is one JSON document ([`ViewData`]) in
//!   `<script type="application/json" id="rupture-data">`, with every `<`
//!   written as `\u003c` so no string in it can close the tag.
//! * **Everything comes from the log.** The avalanche list and every rupture
//!   event (element, iteration, stress, threshold, damage count and stiffness
//!   after; floats as f32) are embedded in full, so the page rebuilds the
//!   per-element stiffness at any point by applying the events in log order
//!   to the initial stiffness: the broken-element count it shows after
//!   avalanche K is exactly the log's. The per-tick observables (the
//!   lattice's probe pressures, the beam's tip, the FEM's mouth pressure and
//!   crack length) come from the tick records; more than
//!   [`MAX_SERIES_POINTS`] ticks are subsampled with a fixed stride for the
//!   plots (the avalanche list never is).
//! * **Field frames** (lattice: nodal p on the cell corners and |σ| per truss;
//!   beam: the deflection v(x); FEM: the opening w(x) along the path) are
//!   taken from the handler ([`ModelOutput::field_snapshot`](crate::output::ModelOutput::field_snapshot), [`ModelOutput::profile`](crate::output::ModelOutput::profile))
//!   while the model is rebuilt from the log in one pass
//!   ([`replay::simulation_of`], then `replay_tick` per logged tick): exact
//!   at any tick, not only at the run's stations, at the cost of one replay,
//!   which re-solves every tick and iteration (about the run's own time
//!   without its no-damage twin). At most `max_frames` ticks, evenly spaced
//!   with the last tick always included, get a frame; `max_frames = 0`
//!   embeds none and re-solves nothing. Lattice frames are quantized (p to
//!   16 bits on the frame's range, |σ| to 8 bits on [0, frame max]) and
//!   base64-encoded.
//! * The output is written atomically (`output::fs::write_atomic`); an
//!   existing file is refused ([`ViewError::Exists`]) unless `force`.
//! * Errors name the file; bad input (unreadable or foreign log, existing
//!   output, a scenario in the header that does not build) is exit status 2,
//!   a replay that fails on the logged events is 1. Nothing here panics on
//!   a bad log.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::kernel::TickRecord;
use crate::kernel::log::{LogContents, LogError, read_log};
use crate::replay::{self, ReplayError};
use crate::solvers::Model;

/// The page template; `/*RUPTURE_VIEWER_JS*/` and `RUPTURE_VIEWER_DATA` are replaced.
const TEMPLATE: &str = include_str!("viewer.html");
/// The page's script (plain JavaScript and canvas, no framework).
const SCRIPT: &str = include_str!("viewer.js");
/// Version of the embedded [`ViewData`] layout.
pub const DATA_FORMAT: u32 = 1;
/// Most ticks the embedded per-tick series keep; longer runs are strided.
pub const MAX_SERIES_POINTS: usize = 20_000;
/// Default of `--max-frames`.
pub const DEFAULT_MAX_FRAMES: usize = 120;
/// Stated size budget of the page for the default run (bytes).
pub const SIZE_BUDGET: u64 = 20 << 20;

/// Why no page could be written.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    /// The log cannot be read.
    #[error(transparent)]
    Log(#[from] LogError),
    /// The run directory has no log.
    #[error("{}: no events.rlog here: not a rupture run directory", .0.display())]
    NotARun(PathBuf),
    /// The path does not exist.
    #[error("{}: no such run directory or log", .0.display())]
    Missing(PathBuf),
    /// The output file exists and `force` was not given.
    #[error("{}: exists; rupture does not overwrite it (pass --force to replace it, or choose another --out)", .0.display())]
    Exists(PathBuf),
    /// Rebuilding the model from the log failed.
    #[error("{}: {source}", .path.display())]
    Replay {
        /// The log.
        path: PathBuf,
        /// What failed.
        source: ReplayError,
    },
    /// Writing the page failed.
    #[error("{0}")]
    Io(#[from] crate::output::fs::FsError),
}

impl ViewError {
    /// Exit status: 1 when replaying the logged events failed, 2 for bad input.
    pub fn exit_code(&self) -> u8 {
        match self {
            ViewError::Replay {
                source: ReplayError::Kernel(_),
                ..
            } => 1,
            ViewError::Io(_) => 1,
            _ => 2,
        }
    }
}

/// How to build the page.
#[derive(Debug, Clone)]
pub struct ViewOptions {
    /// Most field frames to embed (0: none, and no replay).
    pub max_frames: usize,
    /// What the log's scenario may exceed (`--allow-large`, `--allow-long`).
    pub allow: crate::resources::Allowances,
}

impl Default for ViewOptions {
    fn default() -> Self {
        Self {
            max_frames: DEFAULT_MAX_FRAMES,
            allow: crate::resources::Allowances::default(),
        }
    }
}

/// Everything the page shows, embedded as JSON.
#[derive(Debug, Clone, Serialize)]
pub struct ViewData {
    /// [`DATA_FORMAT`].
    pub format: u32,
    /// Scenario name.
    pub scenario: String,
    /// Model (solver) name.
    pub model: String,
    /// Seed of the run.
    pub seed: u64,
    /// Number of rupturable elements.
    pub element_count: u64,
    /// Ticks in the log.
    pub ticks: u64,
    /// True when the log has its end frame and no damage.
    pub complete: bool,
    /// The per-tick series.
    pub series: Series,
    /// Groups of observables drawn together, one panel each.
    pub panels: Vec<Panel>,
    /// Every avalanche, in order (number K = index + 1).
    pub avalanches: Vec<Avalanche>,
    /// Every rupture event, in log order (columns).
    pub events: Events,
    /// Lattice geometry and field frames.
    pub lattice: Option<LatticeView>,
    /// Line profiles (beam deflection, FEM opening) at the frame ticks.
    pub profile: Option<ProfileView>,
    /// How long the replay for the frames took (s); 0 without frames.
    pub replay_seconds: f64,
}

/// The per-tick series (possibly strided).
#[derive(Debug, Clone, Serialize)]
pub struct Series {
    /// Every `stride`-th tick (the last one always included).
    pub stride: usize,
    /// Tick numbers.
    pub tick: Vec<u64>,
    /// Times.
    pub time: Vec<f64>,
    /// Drive levels.
    pub load: Vec<f64>,
    /// Names of the observables, as in the log header.
    pub names: Vec<String>,
    /// One column per observable (NaN written as null).
    pub values: Vec<Vec<Option<f32>>>,
}

/// Observables drawn in one panel.
#[derive(Debug, Clone, Serialize)]
pub struct Panel {
    /// Title with the unit.
    pub title: String,
    /// Indices into [`Series::names`].
    pub columns: Vec<usize>,
}

/// One avalanche (a tick with ruptures).
#[derive(Debug, Clone, Serialize)]
pub struct Avalanche {
    /// Its tick.
    pub tick: u64,
    /// Its time.
    pub time: f64,
    /// Its drive level.
    pub load: f64,
    /// Number of rupture events.
    pub size: usize,
    /// Number of rupture iterations.
    pub iterations: u32,
    /// Index of its first event in [`Events`].
    pub first: usize,
}

/// The rupture events as columns.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Events {
    /// Element ids.
    pub element: Vec<u64>,
    /// Iterations inside the tick (from 1).
    pub iteration: Vec<u32>,
    /// Stress at the exceedance.
    pub stress: Vec<f32>,
    /// Threshold exceeded.
    pub threshold: Vec<f32>,
    /// Damage count after the event.
    pub damage: Vec<u32>,
    /// Stiffness after the event (0 when broken).
    pub stiffness: Vec<f32>,
}

/// The lattice's geometry and fields.
#[derive(Debug, Clone, Serialize)]
pub struct LatticeView {
    /// Node positions (mm), x0, y0, x1, y1, …
    pub points: Vec<f32>,
    /// Trusses as node index pairs, a0, b0, a1, b1, …
    pub lines: Vec<u32>,
    /// Initial modulus of every truss (MPa).
    pub modulus: Vec<f32>,
    /// The pressure grid of the cell corners, when the corners form one.
    pub grid: Option<Grid>,
    /// Field frames.
    pub frames: Vec<LatticeFrame>,
}

/// A regular grid of pressure nodes.
#[derive(Debug, Clone, Serialize)]
pub struct Grid {
    /// Nodes along x.
    pub nx: usize,
    /// Nodes along y.
    pub ny: usize,
    /// Coordinates of the first and last node along x.
    pub x: [f64; 2],
    /// Coordinates of the first and last node along y.
    pub y: [f64; 2],
}

/// The lattice fields after one tick.
#[derive(Debug, Clone, Serialize)]
pub struct LatticeFrame {
    /// Tick (0: the initial state).
    pub tick: u64,
    /// Time.
    pub time: f64,
    /// Range of p in this frame (MPa).
    pub p_range: [f64; 2],
    /// p on the grid, row by row from the lowest y, u16 little endian on
    /// `p_range` (65535: undefined), base64.
    pub p: String,
    /// Largest |σ| of an intact truss in this frame (MPa).
    pub stress_max: f64,
    /// |σ| per truss, u8 on [0, stress_max], base64.
    pub stress: String,
}

/// Line profiles over time.
#[derive(Debug, Clone, Serialize)]
pub struct ProfileView {
    /// What the profile is (`deflection v (m)`, `opening w (m)`).
    pub title: String,
    /// Length of the beam or path end (m), for the axis.
    pub length: f64,
    /// The frames.
    pub frames: Vec<ProfileFrame>,
}

/// One profile.
#[derive(Debug, Clone, Serialize)]
pub struct ProfileFrame {
    /// Tick (0: the initial state).
    pub tick: u64,
    /// Time.
    pub time: f64,
    /// Positions.
    pub x: Vec<f32>,
    /// Values.
    pub v: Vec<f32>,
}

/// What `rupture view` wrote.
#[derive(Debug, Clone)]
pub struct ViewReport {
    /// The page.
    pub path: PathBuf,
    /// Its size in bytes.
    pub bytes: u64,
    /// Field frames embedded.
    pub frames: usize,
    /// Avalanches and events embedded.
    pub avalanches: usize,
    /// Events embedded.
    pub events: usize,
    /// Seconds spent replaying for the frames.
    pub replay_seconds: f64,
    /// Why the log is incomplete, if it is (the page shows its readable ticks).
    pub warning: Option<String>,
}

impl std::fmt::Display for ViewReport {
    /// What `rupture view` prints: the page, its size and what it holds.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "wrote {} ({:.1} MB): {} avalanches, {} events, {} field frames (replay {:.1} s)",
            self.path.display(),
            self.bytes as f64 / 1e6,
            self.avalanches,
            self.events,
            self.frames,
            self.replay_seconds
        )
    }
}

/// The log of a run directory (or the log file itself) and the default page path.
pub fn locate(run: &Path) -> Result<(PathBuf, PathBuf), ViewError> {
    if !run.exists() {
        return Err(ViewError::Missing(run.to_path_buf()));
    }
    if run.is_dir() {
        let log = run.join("events.rlog");
        if !log.is_file() {
            return Err(ViewError::NotARun(run.to_path_buf()));
        }
        Ok((log, run.join("view.html")))
    } else {
        let dir = run.parent().unwrap_or(Path::new("."));
        Ok((run.to_path_buf(), dir.join("view.html")))
    }
}

/// Read the run, build the page and write it to `out` (default `RUN_DIR/view.html`).
pub fn write_view(
    run: &Path,
    out: Option<&Path>,
    force: bool,
    opts: &ViewOptions,
) -> Result<ViewReport, ViewError> {
    let (log, default_out) = locate(run)?;
    let out = out.map_or(default_out, Path::to_path_buf);
    if out.exists() && !force {
        return Err(ViewError::Exists(out));
    }
    let contents = read_log(&log)?;
    let warning = if let Some(d) = &contents.damage {
        Some(format!(
            "{}: damaged {d}; the page shows the {} ticks before it",
            log.display(),
            contents.ticks.len()
        ))
    } else if contents.end.is_none() {
        Some(format!(
            "{}: no end frame (the run did not finish); the page shows its {} ticks",
            log.display(),
            contents.ticks.len()
        ))
    } else {
        None
    };
    let data = view_data(&contents, opts).map_err(|source| ViewError::Replay {
        path: log.clone(),
        source,
    })?;
    let html = render_html(&data);
    crate::output::fs::write_atomic(&out, html.as_bytes())?;
    Ok(ViewReport {
        path: out,
        bytes: html.len() as u64,
        frames: data
            .lattice
            .as_ref()
            .map(|l| l.frames.len())
            .or(data.profile.as_ref().map(|p| p.frames.len()))
            .unwrap_or(0),
        avalanches: data.avalanches.len(),
        events: data.events.element.len(),
        replay_seconds: data.replay_seconds,
        warning,
    })
}

/// The page for `data`.
pub fn render_html(data: &ViewData) -> String {
    // `<` only occurs inside JSON strings, where `\u003c` means the same.
    let json = serde_json::to_string(data)
        .expect("ViewData serializes: plain numbers, strings and options")
        .replace('<', "\\u003c");
    TEMPLATE
        .replacen("/*RUPTURE_VIEWER_JS*/", SCRIPT, 1)
        .replacen("RUPTURE_VIEWER_DATA", &json, 1)
}

/// The ticks (0-based indices into `ticks`) that get a field frame.
pub fn frame_indices(ticks: usize, max_frames: usize) -> Vec<usize> {
    if ticks == 0 || max_frames == 0 {
        return Vec::new();
    }
    if ticks <= max_frames {
        return (0..ticks).collect();
    }
    if max_frames == 1 {
        return vec![ticks - 1];
    }
    let mut v: Vec<usize> = (0..max_frames)
        .map(|k| ((k as f64) * (ticks - 1) as f64 / (max_frames - 1) as f64).round() as usize)
        .collect();
    v.dedup();
    v
}

/// Build the embedded data from a log (replaying it for the field frames).
pub fn view_data(contents: &LogContents, opts: &ViewOptions) -> Result<ViewData, ReplayError> {
    let h = &contents.header;
    let mut sim = replay::simulation_of(contents, opts.allow)?;
    let model = h.model.clone();
    let mut lattice = sim
        .handler
        .field_snapshot()
        .filter(|_| model == "lattice")
        .map(|s| lattice_geometry(&s));
    let mut profile = sim.handler.profile().map(|p| ProfileView {
        title: if model == "beam" {
            "deflection v (m)".into()
        } else {
            "crack opening w (m)".into()
        },
        length: p.last().map_or(1.0, |&(x, _)| x),
        frames: vec![profile_frame(0, 0.0, &p)],
    });
    if let Some(l) = &mut lattice
        && let Some(s) = sim.handler.field_snapshot()
    {
        l.frames.push(lattice_frame(l, 0, 0.0, &s));
    }
    let frames = frame_indices(contents.ticks.len(), opts.max_frames);
    let started = std::time::Instant::now();
    if let Some(&last) = frames.last() {
        let mut next = frames.iter().peekable();
        for (i, record) in contents.ticks.iter().enumerate().take(last + 1) {
            sim.kernel.replay_tick(sim.handler.as_mut(), record)?;
            if next.peek() == Some(&&i) {
                next.next();
                add_frame(sim.handler.as_ref(), record, &mut lattice, &mut profile);
            }
        }
    } else {
        // No frames: only the initial state (geometry) is shown.
        if let Some(l) = &mut lattice {
            l.frames.clear();
        }
        if let Some(p) = &mut profile {
            p.frames.clear();
        }
    }
    let replay_seconds = if frames.is_empty() {
        0.0
    } else {
        started.elapsed().as_secs_f64()
    };
    if let Some(p) = &mut profile {
        let lmax = p
            .frames
            .iter()
            .filter_map(|f| f.x.last().copied())
            .fold(0.0f32, f32::max);
        if lmax > 0.0 {
            p.length = f64::from(lmax);
        }
    }
    let (avalanches, events) = avalanches_of(&contents.ticks);
    let series = series_of(&contents.ticks, &h.observable_names);
    Ok(ViewData {
        format: DATA_FORMAT,
        scenario: h.scenario_name.clone(),
        model: model.clone(),
        seed: h.seed,
        element_count: h.element_count,
        ticks: contents.ticks.len() as u64,
        complete: contents.is_complete(),
        panels: panels_of(&model, &h.observable_names),
        series,
        avalanches,
        events,
        lattice,
        profile,
        replay_seconds,
    })
}

fn add_frame(
    handler: &dyn Model,
    record: &TickRecord,
    lattice: &mut Option<LatticeView>,
    profile: &mut Option<ProfileView>,
) {
    if let Some(l) = lattice
        && let Some(s) = handler.field_snapshot()
    {
        let f = lattice_frame(l, record.tick, record.time, &s);
        l.frames.push(f);
    }
    if let Some(p) = profile
        && let Some(v) = handler.profile()
    {
        p.frames.push(profile_frame(record.tick, record.time, &v));
    }
}

fn profile_frame(tick: u64, time: f64, p: &[(f64, f64)]) -> ProfileFrame {
    ProfileFrame {
        tick,
        time,
        x: p.iter().map(|&(x, _)| x as f32).collect(),
        v: p.iter().map(|&(_, v)| v as f32).collect(),
    }
}

/// Column `name` of a snapshot's per-truss or nodal scalars.
fn scalars<'a>(arrays: &'a [(String, Vec<f64>)], name: &str) -> Option<&'a [f64]> {
    arrays
        .iter()
        .find(|(n, _)| n == name)
        .map(|(_, v)| v.as_slice())
}

/// The corner nodes of a lattice snapshot as a grid: the flow cells' corners,
/// every other line of the h/2 node grid (the snapshot gives p at every node,
/// the Q4 field evaluated at the midside and centre nodes too; the page shows
/// the corner values, which determine that field).
struct CornerGrid {
    grid: Grid,
    /// Node index of grid entry j·nx + i.
    nodes: Vec<usize>,
}

fn corner_grid(s: &crate::output::fields::FieldSnapshot) -> Option<CornerGrid> {
    let p = scalars(&s.point_scalars, "p_MPa")?;
    let axis = |c: usize| {
        let mut v: Vec<f64> = (0..p.len()).map(|k| s.points[k][c]).collect();
        v.sort_by(f64::total_cmp);
        v.dedup_by(|a, b| (*a - *b).abs() <= 1e-9 * (1.0 + b.abs()));
        v.into_iter().step_by(2).collect::<Vec<f64>>()
    };
    let (xs, ys) = (axis(0), axis(1));
    let on = |v: &[f64], x: f64| v.iter().any(|a| (a - x).abs() <= 1e-9 * (1.0 + x.abs()));
    let corners: Vec<usize> = (0..p.len())
        .filter(|&k| on(&xs, s.points[k][0]) && on(&ys, s.points[k][1]))
        .collect();
    if xs.len() < 2 || ys.len() < 2 || xs.len() * ys.len() != corners.len() {
        return None;
    }
    let index = |v: &[f64], x: f64| {
        v.binary_search_by(|a| {
            if (a - x).abs() <= 1e-9 * (1.0 + x.abs()) {
                std::cmp::Ordering::Equal
            } else {
                a.total_cmp(&x)
            }
        })
        .ok()
    };
    let mut nodes = vec![usize::MAX; corners.len()];
    for &k in &corners {
        let i = index(&xs, s.points[k][0])?;
        let j = index(&ys, s.points[k][1])?;
        nodes[j * xs.len() + i] = k;
    }
    if nodes.contains(&usize::MAX) {
        return None;
    }
    Some(CornerGrid {
        grid: Grid {
            nx: xs.len(),
            ny: ys.len(),
            x: [xs[0], xs[xs.len() - 1]],
            y: [ys[0], ys[ys.len() - 1]],
        },
        nodes,
    })
}

fn lattice_geometry(s: &crate::output::fields::FieldSnapshot) -> LatticeView {
    LatticeView {
        points: s
            .points
            .iter()
            .flat_map(|p| [p[0] as f32, p[1] as f32])
            .collect(),
        lines: s
            .lines
            .iter()
            .flat_map(|l| [l[0] as u32, l[1] as u32])
            .collect(),
        modulus: scalars(&s.cell_scalars, "E_MPa")
            .map(|e| e.iter().map(|&x| x as f32).collect())
            .unwrap_or_default(),
        grid: corner_grid(s).map(|g| g.grid),
        frames: Vec::new(),
    }
}

fn lattice_frame(
    l: &LatticeView,
    tick: u64,
    time: f64,
    s: &crate::output::fields::FieldSnapshot,
) -> LatticeFrame {
    let mut p_range = [0.0, 0.0];
    let mut p_bytes = Vec::new();
    if l.grid.is_some()
        && let (Some(g), Some(p)) = (corner_grid(s), scalars(&s.point_scalars, "p_MPa"))
    {
        let vals: Vec<f64> = g.nodes.iter().map(|&k| p[k]).collect();
        let (lo, hi) = finite_range(&vals);
        p_range = [lo, hi];
        let span = hi - lo;
        for v in vals {
            let q: u16 = if !v.is_finite() {
                u16::MAX
            } else if span > 0.0 {
                (((v - lo) / span) * 65534.0).round().clamp(0.0, 65534.0) as u16
            } else {
                0
            };
            p_bytes.extend_from_slice(&q.to_le_bytes());
        }
    }
    let e = scalars(&s.cell_scalars, "E_MPa").unwrap_or(&[]);
    let stress = scalars(&s.cell_scalars, "abs_stress_MPa").unwrap_or(&[]);
    let stress_max = stress
        .iter()
        .zip(e)
        .filter(|&(x, &e)| x.is_finite() && e > 0.0)
        .fold(0.0f64, |m, (&x, _)| m.max(x));
    let s_bytes: Vec<u8> = stress
        .iter()
        .map(|&x| {
            if stress_max > 0.0 && x.is_finite() {
                ((x / stress_max) * 255.0).round().clamp(0.0, 255.0) as u8
            } else {
                0
            }
        })
        .collect();
    LatticeFrame {
        tick,
        time,
        p_range,
        p: base64(&p_bytes),
        stress_max,
        stress: base64(&s_bytes),
    }
}

fn finite_range(v: &[f64]) -> (f64, f64) {
    let mut r = (f64::INFINITY, f64::NEG_INFINITY);
    for &x in v.iter().filter(|x| x.is_finite()) {
        r = (r.0.min(x), r.1.max(x));
    }
    if r.0 > r.1 { (0.0, 0.0) } else { r }
}

/// Standard base64 with padding.
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= c.len() {
                out.push(A[((n >> (18 - 6 * k)) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// The avalanche list and every event, in log order.
pub fn avalanches_of(ticks: &[TickRecord]) -> (Vec<Avalanche>, Events) {
    let mut avalanches = Vec::new();
    let mut ev = Events::default();
    for t in ticks.iter().filter(|t| !t.events.is_empty()) {
        avalanches.push(Avalanche {
            tick: t.tick,
            time: t.time,
            load: t.load,
            size: t.events.len(),
            iterations: t.iterations,
            first: ev.element.len(),
        });
        for e in &t.events {
            ev.element.push(e.element);
            ev.iteration.push(e.iteration);
            ev.stress.push(e.stress as f32);
            ev.threshold.push(e.threshold as f32);
            ev.damage.push(e.damage_after);
            ev.stiffness.push(e.stiffness_after as f32);
        }
    }
    (avalanches, ev)
}

fn series_of(ticks: &[TickRecord], names: &[String]) -> Series {
    let stride = ticks.len().div_ceil(MAX_SERIES_POINTS).max(1);
    let mut keep: Vec<&TickRecord> = ticks.iter().step_by(stride).collect();
    if let Some(last) = ticks.last()
        && keep.last().is_none_or(|k| k.tick != last.tick)
    {
        keep.push(last);
    }
    let finite = |x: f64| x.is_finite().then_some(x as f32);
    Series {
        stride,
        tick: keep.iter().map(|t| t.tick).collect(),
        time: keep.iter().map(|t| t.time).collect(),
        load: keep.iter().map(|t| t.load).collect(),
        names: names.to_vec(),
        values: (0..names.len())
            .map(|c| {
                keep.iter()
                    .map(|t| t.observables.get(c).copied().and_then(finite))
                    .collect()
            })
            .collect(),
    }
}

fn panels_of(model: &str, names: &[String]) -> Vec<Panel> {
    let cols = |pred: &dyn Fn(&str) -> bool| -> Vec<usize> {
        (0..names.len()).filter(|&i| pred(&names[i])).collect()
    };
    let panel = |title: &str, columns: Vec<usize>| Panel {
        title: title.into(),
        columns,
    };
    let panels = match model {
        "lattice" => vec![panel(
            "p at the probes (MPa)",
            cols(&|n| n.starts_with("p_")),
        )],
        "beam" => vec![panel("crack tip x_i (m)", cols(&|n| n == "interface"))],
        "cohesive" => vec![
            panel("mouth pressure (Pa)", cols(&|n| n == "mouth_pressure")),
            panel("crack length (m)", cols(&|n| n == "crack_length")),
        ],
        _ => names
            .iter()
            .enumerate()
            .take(3)
            .map(|(i, n)| panel(n, vec![i]))
            .collect(),
    };
    panels
        .into_iter()
        .filter(|p| !p.columns.is_empty())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (raw, enc) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(raw.as_bytes()), enc);
        }
    }

    #[test]
    fn frames_are_spread_evenly_and_end_at_the_last_tick() {
        assert_eq!(frame_indices(5, 10), vec![0, 1, 2, 3, 4]);
        assert_eq!(frame_indices(5, 0), Vec::<usize>::new());
        assert_eq!(frame_indices(101, 3), vec![0, 50, 100]);
        assert_eq!(frame_indices(7, 1), vec![6]);
        let f = frame_indices(5000, 120);
        assert_eq!(f.len(), 120);
        assert_eq!(*f.last().unwrap(), 4999);
        assert!(f.windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn the_page_embeds_script_and_data_and_nothing_can_close_the_data_tag() {
        let data = ViewData {
            format: DATA_FORMAT,
            scenario: "x</script><b>".into(),
            model: "fiber_bundle".into(),
            seed: 1,
            element_count: 0,
            ticks: 0,
            complete: true,
            series: series_of(&[], &[]),
            panels: vec![],
            avalanches: vec![],
            events: Events::default(),
            lattice: None,
            profile: None,
            replay_seconds: 0.0,
        };
        let html = render_html(&data);
        assert!(!html.contains("RUPTURE_VIEWER_DATA"));
        assert!(!html.contains("/*RUPTURE_VIEWER_JS*/"));
        assert!(html.contains("x\\u003c/script>\\u003cb>"));
        assert_eq!(html.matches("</script>").count(), 2);
        // No external resource: no URL scheme that would fetch anything.
        for bad in ["http://", "https://", "src=\"", "@import", "fetch("] {
            assert!(!html.contains(bad), "{bad}");
        }
    }
}
