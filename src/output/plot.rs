//! Log-log plots of avalanche-size distributions, written as PNG files.
//!
//! [`plot_size_distribution`] draws one chart of the log-binned estimate of
//! P(s) (see [`crate::stats::log_binned_pdf`]) as points, the fitted discrete
//! power law of [`crate::stats::fit_power_law`] as a line, and optionally an
//! exact theoretical curve for comparison. [`plot_size_panels`] draws several
//! such charts side by side in one figure, and [`plot_ccdf`] draws the
//! complementary cumulative distribution P(X ≥ x) with the fitted power law's
//! CCDF. All of them share one panel-drawing routine and one style.
//!
//! plotters is built without its system-font support, so the DejaVu Sans font
//! (Bitstream Vera licence, see `assets/DejaVuSans-LICENSE.txt`) is embedded
//! in the binary and registered as the "sans-serif" family on first use.
//!
//! Every PNG is written atomically ([`crate::output::fs::write_atomic_via`]).

use crate::output::fs::{FsError, write_atomic_via};
use crate::stats::{LogBin, PowerLawFit, hurwitz_zeta};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::fmt::Display;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Width of the PNG in pixels.
const WIDTH: u32 = 900;
/// Height of the PNG in pixels.
const HEIGHT: u32 = 650;
/// Width of one panel of a [`plot_size_panels`] figure, in pixels.
const PANEL_WIDTH: u32 = 650;
/// Height of a [`plot_size_panels`] figure, in pixels.
const PANEL_HEIGHT: u32 = 600;
/// Height of the strip that holds the title of a multi-panel figure.
const FIGURE_TITLE_HEIGHT: u32 = 50;
/// Font size of a single chart's title.
const CAPTION_SIZE: u32 = 26;
/// Font size of the per-panel titles of a multi-panel figure.
const PANEL_CAPTION_SIZE: u32 = 22;
/// Font size of the title of a multi-panel figure.
const FIGURE_TITLE_SIZE: u32 = 28;
/// Font size of the legend and of the notes box.
const LEGEND_FONT_SIZE: u32 = 17;
/// Number of points used to draw the fitted power law.
const FIT_LINE_POINTS: usize = 200;
/// The CCDF is thinned to at most this many points, spaced evenly in log x.
const CCDF_MAX_POINTS: usize = 400;
/// Axis ranges narrower than this many decades are snapped outwards to powers of ten.
const SNAP_BELOW_DECADES: f64 = 2.0;

/// Axis ends must lie in [1/AXIS_LIMIT, AXIS_LIMIT] so that tick placement stays finite.
const AXIS_LIMIT: f64 = 1e300;

/// Colour of the data points.
const DATA_COLOR: RGBColor = RGBColor(31, 119, 180);
/// Colour of the fitted power law.
const FIT_COLOR: RGBColor = RGBColor(214, 39, 40);
/// Colour of the reference curve.
const REFERENCE_COLOR: RGBColor = RGBColor(44, 160, 44);

/// DejaVu Sans, embedded at compile time.
static FONT_BYTES: &[u8] = include_bytes!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/assets/DejaVuSans.ttf"
));

/// Why a plot could not be written; every variant names the target path.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// There was nothing to draw: no bin or point with positive coordinates (in any panel).
    #[error("cannot plot {}: no log bins or points with positive size and value to draw", .path.display())]
    EmptyInput {
        /// The PNG file that was to be written.
        path: PathBuf,
    },
    /// The output path does not end in `.png`, the only format written here.
    #[error("cannot plot {}: the file name must end in .png", .path.display())]
    NotPng {
        /// The rejected output path.
        path: PathBuf,
    },
    /// The data extend beyond what log axes in f64 can show (below 1e-300 or above 1e300).
    #[error("cannot plot {}: the data range does not fit on log axes", .path.display())]
    Range {
        /// The PNG file that was to be written.
        path: PathBuf,
    },
    /// The embedded font could not be registered with plotters.
    #[error("cannot plot {}: the embedded DejaVu Sans font could not be registered", .path.display())]
    Font {
        /// The PNG file that was to be written.
        path: PathBuf,
    },
    /// The PNG could not be put in place (its temporary file written or renamed).
    #[error(transparent)]
    Io(#[from] FsError),
    /// plotters failed while drawing or while encoding and writing the file.
    #[error("failed to draw or write the plot {}: {message}", .path.display())]
    Drawing {
        /// The PNG file that was to be written.
        path: PathBuf,
        /// plotters' description of the failure.
        message: String,
    },
}

/// Registers the embedded font as "sans-serif" exactly once; true if that succeeded.
pub(crate) fn font_registered() -> bool {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    *REGISTERED.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT_BYTES).is_ok()
    })
}

/// One log-log P(s) chart of a [`plot_size_panels`] figure.
#[derive(Debug, Clone)]
pub struct SizePanel<'a> {
    /// Panel title drawn above its axes; empty for none.
    pub title: String,
    /// Label of the x axis, e.g. "avalanche size s".
    pub x_desc: String,
    /// Log-binned density; bins with non-positive or non-finite center or density are skipped.
    pub bins: &'a [LogBin],
    /// Fitted power law, drawn as in [`plot_size_distribution`].
    pub fit: Option<&'a PowerLawFit>,
    /// A name and (s, P(s)) points of an exact theory, drawn as a line.
    pub reference: Option<(&'a str, &'a [(f64, f64)])>,
    /// Extra lines shown in a text box in the lower left corner, e.g. "12 realizations".
    pub notes: Vec<String>,
}

/// Writes a log-log PNG of the binned P(s), the fitted power law and an optional named reference curve.
///
/// * `bins` — log-binned density; bins with non-positive or non-finite
///   center or density are skipped, and if none remain the result is
///   [`PlotError::EmptyInput`].
/// * `fit` — drawn as density(s) = (n_tail/n_total) · s^{−α} / ζ(α, s_min)
///   for s ≥ s_min, the power law normalised to the fraction of points in the
///   tail, labelled "α = 2.50 ± 0.02, s_min = 3" (more decimals when the
///   error is below 0.01). A fit with no finite positive values is not drawn.
/// * `reference` — a name and (s, P(s)) points of an exact theory, drawn as a
///   line; points with non-positive or non-finite coordinates are skipped.
///
/// The axes are fitted to the data (narrow ranges are widened to whole decades);
/// the lines are clipped to the plotting area.
pub fn plot_size_distribution(
    path: &Path,
    bins: &[LogBin],
    fit: Option<&PowerLawFit>,
    reference: Option<(&str, &[(f64, f64)])>,
    title: &str,
) -> Result<(), PlotError> {
    check_png(path)?;
    let panel = SizePanel {
        title: title.to_string(),
        x_desc: "avalanche size s".to_string(),
        bins,
        fit,
        reference,
        notes: Vec::new(),
    };
    let prepared = prepare_size_panel(&panel).map_err(|OutOfRange| range_error(path))?;
    if prepared.is_empty() {
        return Err(empty_error(path));
    }
    write_figure(path, (WIDTH, HEIGHT), "", &[prepared], CAPTION_SIZE)
}

/// Writes the `panels` side by side into one PNG (650 px wide each, 600 px high) under the figure `title`.
///
/// Every panel is drawn like [`plot_size_distribution`], with its own axes
/// fitted to its data, its own title and axis label, and its `notes` in a
/// box in the lower left corner. A panel without positive bins shows "no
/// avalanches" instead; if every panel is empty (or there are none) the
/// result is [`PlotError::EmptyInput`]. A panel whose data do not fit on log
/// axes makes the whole figure fail with [`PlotError::Range`].
pub fn plot_size_panels(path: &Path, panels: &[SizePanel], title: &str) -> Result<(), PlotError> {
    check_png(path)?;
    let prepared = panels
        .iter()
        .map(prepare_size_panel)
        .collect::<Result<Vec<_>, _>>()
        .map_err(|OutOfRange| range_error(path))?;
    if prepared.iter().all(Panel::is_empty) {
        return Err(empty_error(path));
    }
    let width = u32::try_from(prepared.len())
        .ok()
        .and_then(|n| n.checked_mul(PANEL_WIDTH))
        .ok_or_else(|| range_error(path))?;
    write_figure(
        path,
        (width, PANEL_HEIGHT),
        title,
        &prepared,
        PANEL_CAPTION_SIZE,
    )
}

/// Writes a log-log PNG of the CCDF P(X ≥ x) as points and the fitted power law's CCDF as a line.
///
/// * `ccdf` — (x, P(X ≥ x)) pairs in any order; pairs with x = 0 or a
///   non-positive or non-finite probability are skipped, and if none remain
///   the result is [`PlotError::EmptyInput`]. More than 400 points are thinned
///   to at most 400, spaced evenly in log x (the first and last are kept).
/// * `fit` — drawn for x ≥ x_min as (n_tail/n_total) · ζ(α, x)/ζ(α, x_min),
///   labelled like the fit of [`plot_size_distribution`].
/// * `x_desc` — the label of the x axis; the y axis is labelled "P(X ≥ x)".
pub fn plot_ccdf(
    path: &Path,
    ccdf: &[(u64, f64)],
    fit: Option<&PowerLawFit>,
    title: &str,
    x_desc: &str,
) -> Result<(), PlotError> {
    check_png(path)?;
    let mut points: Vec<(f64, f64)> = ccdf
        .iter()
        .map(|&(x, p)| (x as f64, p))
        .filter(|&p| is_positive_point(p))
        .collect();
    if points.is_empty() {
        return Err(empty_error(path));
    }
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    let points = thin_log_spaced(points, CCDF_MAX_POINTS);
    let make_lines = |x_lo: f64, x_hi: f64| {
        let fit_line = fit.map(|f| Line {
            label: fit_label(f),
            points: fit_ccdf_curve(f, x_lo, x_hi),
            color: FIT_COLOR,
        });
        fit_line.into_iter().collect()
    };
    let (x_range, y_range, lines) =
        fit_axes(&points, make_lines).map_err(|OutOfRange| range_error(path))?;
    let panel = Panel::Data(LogPanel {
        title,
        x_desc,
        y_desc: "P(X ≥ x)",
        points,
        point_label: "empirical CCDF",
        point_radius: 3,
        lines,
        notes: &[],
        x_range,
        y_range,
    });
    write_figure(path, (WIDTH, HEIGHT), "", &[panel], CAPTION_SIZE)
}

/// [`PlotError::NotPng`] unless `path` ends in `.png` (any case).
fn check_png(path: &Path) -> Result<(), PlotError> {
    let is_png = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("png"));
    if is_png {
        Ok(())
    } else {
        Err(PlotError::NotPng {
            path: path.to_path_buf(),
        })
    }
}

/// [`PlotError::EmptyInput`] for `path`.
fn empty_error(path: &Path) -> PlotError {
    PlotError::EmptyInput {
        path: path.to_path_buf(),
    }
}

/// [`PlotError::Range`] for `path`.
fn range_error(path: &Path) -> PlotError {
    PlotError::Range {
        path: path.to_path_buf(),
    }
}

/// The (low, high) ends of one log axis.
type AxisRange = (f64, f64);

/// The axis ranges of a panel would leave what log axes in f64 can show.
struct OutOfRange;

/// A named polyline of a log-log panel.
struct Line {
    /// Legend text.
    label: String,
    /// Points with positive finite coordinates.
    points: Vec<(f64, f64)>,
    /// Stroke colour.
    color: RGBColor,
}

/// A log-log panel with data, ready to draw: axis ranges are fixed and checked.
struct LogPanel<'a> {
    /// Caption above the axes; empty for none.
    title: &'a str,
    /// x axis label.
    x_desc: &'a str,
    /// y axis label.
    y_desc: &'a str,
    /// The data, all with positive finite coordinates, at least one.
    points: Vec<(f64, f64)>,
    /// Legend text of the data points.
    point_label: &'a str,
    /// Radius of the data markers in pixels.
    point_radius: u32,
    /// Lines drawn under the points, clipped to the axes, in legend order.
    lines: Vec<Line>,
    /// Lines of the notes box; empty for no box.
    notes: &'a [String],
    /// x axis range.
    x_range: AxisRange,
    /// y axis range.
    y_range: AxisRange,
}

/// One panel of a figure: data to draw, or an empty frame for a window without avalanches.
enum Panel<'a> {
    /// A panel with data.
    Data(LogPanel<'a>),
    /// A panel without data, drawn as a frame with a "no avalanches" message.
    Empty {
        /// Caption above the frame.
        title: &'a str,
        /// x axis label.
        x_desc: &'a str,
        /// Lines of the notes box; empty for no box.
        notes: &'a [String],
    },
}

impl Panel<'_> {
    /// True for a panel without data (drawn as an empty frame with a message).
    fn is_empty(&self) -> bool {
        matches!(self, Panel::Empty { .. })
    }
}

/// The P(s) points, fit and reference lines and axis ranges of `panel`.
fn prepare_size_panel<'a>(panel: &'a SizePanel<'_>) -> Result<Panel<'a>, OutOfRange> {
    let points: Vec<(f64, f64)> = panel
        .bins
        .iter()
        .map(|b| (b.center, b.density))
        .filter(|&p| is_positive_point(p))
        .collect();
    if points.is_empty() {
        return Ok(Panel::Empty {
            title: &panel.title,
            x_desc: &panel.x_desc,
            notes: &panel.notes,
        });
    }
    let make_lines = |x_lo: f64, x_hi: f64| {
        let fit_line = panel.fit.map(|f| Line {
            label: fit_label(f),
            points: fit_curve(f, x_lo, x_hi),
            color: FIT_COLOR,
        });
        let reference_line = panel.reference.map(|(name, curve)| Line {
            label: name.to_string(),
            points: curve
                .iter()
                .copied()
                .filter(|&p| is_positive_point(p))
                .collect(),
            color: REFERENCE_COLOR,
        });
        fit_line.into_iter().chain(reference_line).collect()
    };
    let (x_range, y_range, lines) = fit_axes(&points, make_lines)?;
    Ok(Panel::Data(LogPanel {
        title: &panel.title,
        x_desc: &panel.x_desc,
        y_desc: "P(s)",
        points,
        point_label: "log-binned data",
        point_radius: 4,
        lines,
        notes: &panel.notes,
        x_range,
        y_range,
    }))
}

/// Axis ranges for non-empty `points` and the lines that `make_lines` builds for the x range.
///
/// x is the data range padded by a factor 1.5, y the data padded by a factor
/// 3 and extended to where the lines lie above the x range, but never more
/// than three decades beyond the data; ranges under two decades are widened
/// to whole decades.
fn fit_axes(
    points: &[(f64, f64)],
    make_lines: impl FnOnce(f64, f64) -> Vec<Line>,
) -> Result<(AxisRange, AxisRange, Vec<Line>), OutOfRange> {
    let (x_min, x_max) = log_extent(points.iter().map(|p| p.0));
    let (x_lo, x_hi) = widen(x_min / 1.5, x_max * 1.5);
    let lines = make_lines(x_lo, x_hi);

    let (y_data_min, y_data_max) = log_extent(points.iter().map(|p| p.1));
    let line_ys = lines
        .iter()
        .flat_map(|l| l.points.iter())
        .filter(|p| p.0 >= x_lo && p.0 <= x_hi)
        .map(|p| p.1);
    let (y_all_min, y_all_max) = log_extent(std::iter::once(y_data_min).chain(line_ys));
    let y_min = y_all_min.max(y_data_min * 1e-3);
    let y_max = y_all_max.min(y_data_max * 1e3).max(y_data_max);
    let (y_lo, y_hi) = widen(y_min / 3.0, y_max * 3.0);

    let plottable = |v: f64| (AXIS_LIMIT.recip()..=AXIS_LIMIT).contains(&v);
    if [x_lo, x_hi, y_lo, y_hi].into_iter().all(plottable) {
        Ok(((x_lo, x_hi), (y_lo, y_hi), lines))
    } else {
        Err(OutOfRange)
    }
}

/// Draws `panels` side by side into a `size` PNG at `path`, under `title` if it is not blank.
fn write_figure(
    path: &Path,
    size: (u32, u32),
    title: &str,
    panels: &[Panel],
    caption_size: u32,
) -> Result<(), PlotError> {
    if !font_registered() {
        return Err(PlotError::Font {
            path: path.to_path_buf(),
        });
    }
    let err = |e: &dyn Display| PlotError::Drawing {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    write_atomic_via(path, |file| {
        let root = BitMapBackend::new(file, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let body = if title.trim().is_empty() {
            root.clone()
        } else {
            let (strip, body) = root.split_vertically(FIGURE_TITLE_HEIGHT);
            let style = TextStyle::from(("sans-serif", FIGURE_TITLE_SIZE).into_font())
                .pos(Pos::new(HPos::Center, VPos::Center));
            let (w, h) = strip.dim_in_pixel();
            strip
                .draw_text(title, &style, (w as i32 / 2, h as i32 / 2 + 4))
                .map_err(|e| err(&e))?;
            body
        };
        let areas = body.split_evenly((1, panels.len().max(1)));
        for (area, panel) in areas.iter().zip(panels) {
            draw_panel(area, panel, caption_size).map_err(|e| err(&e))?;
        }
        root.present().map_err(|e| err(&e))?;
        Ok(())
    })
}

/// Chart builder for one panel on `area`: margins, label areas and the caption `title`.
fn panel_builder<'a, 'b, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    title: &str,
    caption_size: u32,
) -> ChartBuilder<'a, 'b, DB> {
    let mut builder = ChartBuilder::on(area);
    builder
        .margin(20)
        .x_label_area_size(60)
        .y_label_area_size(85);
    if !title.trim().is_empty() {
        builder.caption(title, ("sans-serif", caption_size));
    }
    builder
}

/// Draws one panel into `area`: axes, clipped lines, points, legend and notes, or an empty frame with the "no avalanches" message.
fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel<'_>,
    caption_size: u32,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let panel = match panel {
        Panel::Data(p) => p,
        Panel::Empty {
            title,
            x_desc,
            notes,
        } => return draw_empty_panel(area, title, x_desc, notes, caption_size),
    };
    let ((x_lo, x_hi), (y_lo, y_hi)) = (panel.x_range, panel.y_range);
    let mut chart = panel_builder(area, panel.title, caption_size)
        .build_cartesian_2d((x_lo..x_hi).log_scale(), (y_lo..y_hi).log_scale())?;
    chart
        .configure_mesh()
        .x_desc(panel.x_desc)
        .y_desc(panel.y_desc)
        .x_labels(12)
        .y_labels(12)
        .x_label_formatter(&|v| format_tick(*v, (x_lo, x_hi)))
        .y_label_formatter(&|v| format_tick(*v, (y_lo, y_hi)))
        .axis_desc_style(("sans-serif", 20))
        .label_style(("sans-serif", 16))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(200, 200, 200))
        .draw()?;

    let clip = ClipBox {
        x_lo: x_lo.log10(),
        x_hi: x_hi.log10(),
        y_lo: y_lo.log10(),
        y_hi: y_hi.log10(),
    };
    for line in &panel.lines {
        draw_clipped_line(&mut chart, &clip, &line.points, line.color, &line.label)?;
    }
    let radius = panel.point_radius;
    chart
        .draw_series(
            panel
                .points
                .iter()
                .map(|&p| Circle::new(p, radius, DATA_COLOR.filled())),
        )?
        .label(panel.point_label)
        .legend(move |(x, y)| Circle::new((x + 10, y), radius, DATA_COLOR.filled()));

    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font(("sans-serif", LEGEND_FONT_SIZE))
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .draw()?;
    draw_notes(&chart.plotting_area().strip_coord_spec(), panel.notes)
}

/// Draws a panel without data: its caption, an empty frame with the x label, "no avalanches" in the middle and the notes.
fn draw_empty_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    x_desc: &str,
    notes: &[String],
    caption_size: u32,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let mut chart =
        panel_builder(area, title, caption_size).build_cartesian_2d(0f64..1f64, 0f64..1f64)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(0)
        .y_labels(0)
        .x_desc(x_desc)
        .axis_desc_style(("sans-serif", 20))
        .draw()?;
    let plot = chart.plotting_area().strip_coord_spec();
    let (w, h) = plot.dim_in_pixel();
    plot.draw(&Rectangle::new(
        [(0, 0), (w as i32 - 1, h as i32 - 1)],
        RGBColor(200, 200, 200),
    ))?;
    let style = TextStyle::from(("sans-serif", 22).into_font())
        .color(&RGBColor(110, 110, 110))
        .pos(Pos::new(HPos::Center, VPos::Center));
    plot.draw_text("no avalanches", &style, (w as i32 / 2, h as i32 / 2))?;
    draw_notes(&plot, notes)
}

/// Draws `notes` as a boxed block of text in the lower left corner of the plotting area `plot`.
fn draw_notes<DB: DrawingBackend>(
    plot: &DrawingArea<DB, Shift>,
    notes: &[String],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    if notes.is_empty() {
        return Ok(());
    }
    let style = TextStyle::from(("sans-serif", LEGEND_FONT_SIZE).into_font());
    let line_height = (LEGEND_FONT_SIZE as i32 * 5) / 4;
    let mut text_width = 0;
    for note in notes {
        text_width = text_width.max(plot.estimate_text_size(note, &style)?.0 as i32);
    }
    let (inset, padding) = (10, 8);
    let (_, h) = plot.dim_in_pixel();
    let box_height = 2 * padding + line_height * notes.len() as i32;
    let top = h as i32 - inset - box_height;
    let (left, right) = (inset, inset + text_width + 2 * padding);
    plot.draw(&Rectangle::new(
        [(left, top), (right, top + box_height)],
        WHITE.mix(0.9).filled(),
    ))?;
    plot.draw(&Rectangle::new(
        [(left, top), (right, top + box_height)],
        BLACK,
    ))?;
    for (i, note) in notes.iter().enumerate() {
        let y =
            top + padding + line_height * i as i32 + (line_height - LEGEND_FONT_SIZE as i32) / 2;
        plot.draw_text(note, &style, (left + padding, y))?;
    }
    Ok(())
}

/// True for a point that can be placed on log-log axes.
fn is_positive_point((x, y): (f64, f64)) -> bool {
    x.is_finite() && y.is_finite() && x > 0.0 && y > 0.0
}

/// Smallest and largest of a non-empty sequence of positive values.
fn log_extent(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    })
}

/// Axis range for [lo, hi]: spans of less than two decades are widened outwards to whole decades.
fn widen(lo: f64, hi: f64) -> (f64, f64) {
    if (hi / lo).log10() >= SNAP_BELOW_DECADES {
        return (lo, hi);
    }
    // lo < hi, so the snapped range spans at least one full decade and its
    // two ends are labelled powers of ten. The ends are nudged outwards by a
    // relative 1e-9 so that rounding in plotters' tick placement keeps them.
    (
        10f64.powf(lo.log10().floor()) * (1.0 - 1e-9),
        10f64.powf(hi.log10().ceil()) * (1.0 + 1e-9),
    )
}

/// At most `max_points` of the x-sorted `points`: the first at or after each of `max_points` log-evenly spaced x.
///
/// The first and last points are always kept; inputs of at most `max_points`
/// points are returned unchanged.
fn thin_log_spaced(points: Vec<(f64, f64)>, max_points: usize) -> Vec<(f64, f64)> {
    if points.len() <= max_points || max_points < 2 {
        return points;
    }
    let last = points.len() - 1;
    let (l0, l1) = (points[0].0.ln(), points[last].0.ln());
    let steps = max_points - 1;
    let mut kept = Vec::with_capacity(max_points);
    let mut next = 0;
    for k in 0..=steps {
        let target = if k == steps {
            points[last].0
        } else {
            (l0 + (l1 - l0) * k as f64 / steps as f64).exp()
        };
        let i = next + points[next..].partition_point(|p| p.0 < target);
        if i > last {
            break;
        }
        kept.push(points[i]);
        next = i + 1;
    }
    kept
}

/// Legend text "α = 2.50 ± 0.02, s_min = 3", with enough decimals to show one significant digit of the error.
fn fit_label(fit: &PowerLawFit) -> String {
    let decimals = if fit.alpha_stderr.is_finite() && fit.alpha_stderr > 0.0 {
        // ceil(−log10 σ) decimals show σ's first significant digit; at least 2.
        (-fit.alpha_stderr.log10()).ceil().clamp(2.0, 6.0) as usize
    } else {
        2
    };
    format!(
        "α = {:.*} ± {:.*}, s_min = {}",
        decimals, fit.alpha, decimals, fit.alpha_stderr, fit.xmin
    )
}

/// `FIT_LINE_POINTS` values log-spaced over [lo, hi], with both ends exact.
fn log_spaced(lo: f64, hi: f64) -> impl Iterator<Item = f64> {
    let (l0, l1) = (lo.ln(), hi.ln());
    let steps = FIT_LINE_POINTS - 1;
    (0..=steps).map(move |i| match i {
        0 => lo,
        i if i == steps => hi,
        i => (l0 + (l1 - l0) * i as f64 / steps as f64).exp(),
    })
}

/// Points (s, (n_tail/n_total) s^{−α}/ζ(α, xmin)) log-spaced over [max(xmin, s_lo), s_hi]; empty if degenerate.
fn fit_curve(fit: &PowerLawFit, s_lo: f64, s_hi: f64) -> Vec<(f64, f64)> {
    let start = s_lo.max(fit.xmin as f64);
    let zeta = hurwitz_zeta(fit.alpha, fit.xmin as f64);
    let tail_fraction = fit.n_tail as f64 / fit.n_total as f64;
    let amplitude = tail_fraction / zeta;
    if !(start < s_hi && amplitude.is_finite() && amplitude > 0.0) {
        return Vec::new();
    }
    log_spaced(start, s_hi)
        .map(|s| (s, amplitude * s.powf(-fit.alpha)))
        .filter(|&p| is_positive_point(p))
        .collect()
}

/// Points (x, (n_tail/n_total) ζ(α, x)/ζ(α, xmin)) of the fitted CCDF, log-spaced over [max(xmin, x_lo), x_hi]; empty if degenerate.
fn fit_ccdf_curve(fit: &PowerLawFit, x_lo: f64, x_hi: f64) -> Vec<(f64, f64)> {
    let start = x_lo.max(fit.xmin as f64);
    let zeta = hurwitz_zeta(fit.alpha, fit.xmin as f64);
    let tail_fraction = fit.n_tail as f64 / fit.n_total as f64;
    let amplitude = tail_fraction / zeta;
    if !(start < x_hi && amplitude.is_finite() && amplitude > 0.0) {
        return Vec::new();
    }
    log_spaced(start, x_hi)
        .map(|x| (x, amplitude * hurwitz_zeta(fit.alpha, x)))
        .filter(|&p| is_positive_point(p))
        .collect()
}

/// The plotting rectangle in log10 coordinates.
struct ClipBox {
    x_lo: f64,
    x_hi: f64,
    y_lo: f64,
    y_hi: f64,
}

impl ClipBox {
    /// Liang–Barsky clipping of the segment a→b (log10 coordinates); None if it misses the box.
    fn clip(&self, a: (f64, f64), b: (f64, f64)) -> Option<((f64, f64), (f64, f64))> {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
        // Each boundary as p·t ≤ q: left, right, bottom, top.
        for (p, q) in [
            (-dx, a.0 - self.x_lo),
            (dx, self.x_hi - a.0),
            (-dy, a.1 - self.y_lo),
            (dy, self.y_hi - a.1),
        ] {
            if p == 0.0 {
                if q < 0.0 {
                    return None; // parallel to and outside this boundary
                }
            } else {
                let t = q / p;
                if p < 0.0 {
                    t0 = t0.max(t);
                } else {
                    t1 = t1.min(t);
                }
            }
        }
        if t0 > t1 {
            return None;
        }
        let at = |t: f64| (a.0 + t * dx, a.1 + t * dy);
        Some((at(t0), at(t1)))
    }

    /// Splits a polyline in data coordinates into the pieces inside the box.
    fn clip_polyline(&self, curve: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
        let to_log = |p: (f64, f64)| (p.0.log10(), p.1.log10());
        let from_log = |p: (f64, f64)| (10f64.powf(p.0), 10f64.powf(p.1));
        let mut pieces: Vec<Vec<(f64, f64)>> = Vec::new();
        let mut current: Vec<(f64, f64)> = Vec::new();
        let flush = |current: &mut Vec<(f64, f64)>, pieces: &mut Vec<Vec<(f64, f64)>>| {
            if current.len() >= 2 {
                pieces.push(std::mem::take(current));
            }
            current.clear();
        };
        for pair in curve.windows(2) {
            let (a, b) = (to_log(pair[0]), to_log(pair[1]));
            match self.clip(a, b) {
                None => flush(&mut current, &mut pieces),
                Some((start, end)) => {
                    // A segment that enters the box (start clipped) begins a new piece.
                    if start != a || current.is_empty() {
                        flush(&mut current, &mut pieces);
                        current.push(from_log(start));
                    }
                    current.push(from_log(end));
                    // A segment that leaves the box (end clipped) ends the piece.
                    if end != b {
                        flush(&mut current, &mut pieces);
                    }
                }
            }
        }
        flush(&mut current, &mut pieces);
        pieces
    }
}

/// Draws `curve` clipped to the plotting area, with one legend entry `label`.
fn draw_clipped_line<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<LogCoord<f64>, LogCoord<f64>>>,
    clip: &ClipBox,
    curve: &[(f64, f64)],
    color: RGBColor,
    label: &str,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    for (i, piece) in clip.clip_polyline(curve).into_iter().enumerate() {
        let series = chart.draw_series(LineSeries::new(piece, color.stroke_width(2)))?;
        if i == 0 {
            series.label(label).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 22, y)], color.stroke_width(2))
            });
        }
    }
    Ok(())
}

/// Tick label on a linear axis spanning `range`: plain decimals when the
/// axis stays between 10⁻³ and 10⁴ in magnitude, otherwise a short
/// scientific form (1.5e6) for every label but 0, so labels stay narrow and
/// one axis never mixes "5000" with "1e4".
fn format_linear_tick(v: f64, range: (f64, f64)) -> String {
    if !v.is_finite() {
        return String::new();
    }
    let a = v.abs();
    let extent = range.0.abs().max(range.1.abs());
    let plain = (1e-3..1e4).contains(&extent) || !extent.is_finite();
    // Tick values within rounding of 0 are 0.
    if a <= 1e-12 * extent || plain {
        let text = format!("{v:.4}");
        let text = text.trim_end_matches('0').trim_end_matches('.');
        return if text == "-0" {
            "0".into()
        } else {
            text.into()
        };
    }
    let text = format!("{v:.2e}");
    let (mantissa, exponent) = text.split_once('e').unwrap_or((&text, "0"));
    let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
    format!("{mantissa}e{exponent}")
}

/// Tick label on a logarithmic axis spanning `range`: plain decimals when
/// the whole axis lies in [10⁻³, 10⁵), otherwise 10ⁿ or m×10ⁿ with
/// superscripts for every label, so one axis never mixes "10000" with "10⁵".
fn format_tick(v: f64, range: (f64, f64)) -> String {
    if !(v.is_finite() && v > 0.0) {
        return String::new();
    }
    let plain_axis = range.0 >= 1e-3 * (1.0 - 1e-9) && range.1 < 1e5;
    let exponent = v.log10().floor();
    let mantissa = v / 10f64.powf(exponent);
    // Snap mantissas like 9.9999999 up to 10.
    let (mantissa, exponent) = if (mantissa - 10.0).abs() < 1e-6 {
        (1.0, exponent + 1.0)
    } else {
        (mantissa, exponent)
    };
    let mantissa_text = format!("{mantissa:.1}");
    let mantissa_text = mantissa_text.trim_end_matches(".0");
    if plain_axis && (-3.0..5.0).contains(&exponent) {
        let decimals = if exponent < 0.0 {
            -exponent as usize
        } else {
            0
        };
        return format!("{:.*}", decimals, v);
    }
    let power = format!("10{}", superscript(exponent as i64));
    if mantissa_text == "1" {
        power
    } else {
        format!("{mantissa_text}×{power}")
    }
}

/// An integer written with Unicode superscript digits and minus sign.
fn superscript(n: i64) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut out = String::new();
    if n < 0 {
        out.push('⁻');
    }
    for c in n.unsigned_abs().to_string().chars() {
        if let Some(d) = c.to_digit(10) {
            out.push(DIGITS[d as usize]);
        }
    }
    out
}

#[cfg(test)]
mod tests {

    #[test]
    fn linear_ticks_stay_short() {
        let small = (-1.0, 10.0);
        assert_eq!(format_linear_tick(0.0, small), "0");
        assert_eq!(format_linear_tick(2.5, small), "2.5");
        assert_eq!(format_linear_tick(-0.125, small), "-0.125");
        assert_eq!(format_linear_tick(1600000.0, (0.0, 2e6)), "1.6e6");
        assert_eq!(format_linear_tick(0.000125, (0.0, 5e-4)), "1.25e-4");
        // One axis, one form: no "5000" beside "1e4".
        let wide = (0.0, 2e4);
        assert_eq!(format_linear_tick(1e4, wide), "1e4");
        assert_eq!(format_linear_tick(5000.0, wide), "5e3");
        assert_eq!(format_linear_tick(0.0, wide), "0");
        assert_eq!(format_linear_tick(1e-13, wide), "0");
    }

    use super::*;
    use crate::stats::{fit_alpha, log_binned_pdf};
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::time::{SystemTime, UNIX_EPOCH};

    const PNG_MAGIC: [u8; 8] = [0x89, b'P', b'N', b'G', 0x0D, 0x0A, 0x1A, 0x0A];

    /// A fresh path in the system temp dir, unique per process, call and time.
    fn temp_png(name: &str) -> PathBuf {
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        let nanos = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0);
        let k = COUNTER.fetch_add(1, Ordering::Relaxed);
        std::env::temp_dir().join(format!(
            "rupture-plot-{}-{nanos}-{k}-{name}.png",
            std::process::id()
        ))
    }

    /// Asserts that `path` holds a PNG, removes it and returns its (width, height) from the IHDR chunk.
    fn png_size_and_remove(path: &Path) -> (u32, u32) {
        let bytes = std::fs::read(path).expect("plot file exists");
        std::fs::remove_file(path).expect("remove temp plot");
        assert!(bytes.len() > 24, "{} bytes", bytes.len());
        assert_eq!(bytes[..8], PNG_MAGIC, "not a PNG");
        assert_eq!(&bytes[12..16], b"IHDR", "first chunk is not IHDR");
        let be =
            |r: std::ops::Range<usize>| u32::from_be_bytes(bytes[r].try_into().expect("4 bytes"));
        (be(16..20), be(20..24))
    }

    /// Asserts that `path` holds a PNG of the single-chart size and removes it.
    fn assert_png_and_remove(path: &Path) {
        assert_eq!(png_size_and_remove(path), (WIDTH, HEIGHT));
    }

    /// Sizes 1..=400 with multiplicity ⌊4·10⁵ s^{-2.5}⌋: a deterministic power-law-like sample.
    fn sample_sizes() -> Vec<u64> {
        (1..=400u64)
            .flat_map(|s| {
                let copies = (4e5 * (s as f64).powf(-2.5)) as usize;
                std::iter::repeat_n(s, copies)
            })
            .collect()
    }

    #[test]
    fn writes_png_with_fit_and_reference() {
        let sizes = sample_sizes();
        let bins = log_binned_pdf(&sizes, 10);
        let fit = fit_alpha(&sizes, 3).expect("fit");
        let zeta = hurwitz_zeta(2.5, 1.0);
        let theory: Vec<(f64, f64)> = (1..=1000)
            .map(|s| (s as f64, (s as f64).powf(-2.5) / zeta))
            .collect();
        let path = temp_png("full");
        plot_size_distribution(
            &path,
            &bins,
            Some(&fit),
            Some(("ζ(2.5) power law", &theory)),
            "test distribution",
        )
        .expect("plot written");
        assert_png_and_remove(&path);
    }

    #[test]
    fn single_bin_and_no_title_still_draw() {
        let bins = log_binned_pdf(&[7, 7, 7], 10);
        assert_eq!(bins.len(), 1);
        let path = temp_png("single");
        plot_size_distribution(&path, &bins, None, None, "").expect("one bin plots");
        assert_png_and_remove(&path);
    }

    #[test]
    fn empty_and_invalid_input_are_errors() {
        let path = temp_png("empty");
        let err = plot_size_distribution(&path, &[], None, None, "empty").unwrap_err();
        assert!(matches!(err, PlotError::EmptyInput { .. }), "{err:?}");
        let message = err.to_string();
        assert!(message.contains(&path.display().to_string()), "{message}");
        assert!(!path.exists(), "no file for empty input");

        // Bins that cannot be placed on log axes count as empty too.
        let bad = LogBin {
            lo: 1,
            hi: 1,
            center: 1.0,
            count: 0,
            density: 0.0,
        };
        let err = plot_size_distribution(&path, &[bad], None, None, "zero").unwrap_err();
        assert!(matches!(err, PlotError::EmptyInput { .. }), "{err:?}");

        // Values whose padded axis range would overflow f64.
        let huge = LogBin {
            lo: 1,
            hi: 1,
            center: 1e308,
            count: 1,
            density: 1e-310,
        };
        let err = plot_size_distribution(&path, &[huge], None, None, "huge").unwrap_err();
        assert!(matches!(err, PlotError::Range { .. }), "{err:?}");

        let bins = log_binned_pdf(&[1, 2, 3], 10);
        let svg = std::env::temp_dir().join("rupture-plot-not-a-png.svg");
        let err = plot_size_distribution(&svg, &bins, None, None, "x").unwrap_err();
        assert!(matches!(err, PlotError::NotPng { .. }), "{err:?}");

        // A directory that does not exist: plotters fails on writing.
        let missing = temp_png("dir").with_extension("").join("plot.png");
        let err = plot_size_distribution(&missing, &bins, None, None, "x").unwrap_err();
        assert!(matches!(err, PlotError::Drawing { .. }), "{err:?}");
        assert!(err.to_string().contains("plot.png"), "{err}");
    }

    #[test]
    fn degenerate_fit_is_skipped_not_fatal() {
        let bins = log_binned_pdf(&[1, 1, 2, 3, 5, 8], 10);
        let fit = PowerLawFit {
            alpha: f64::NAN,
            alpha_stderr: f64::NAN,
            xmin: 1,
            n_tail: 0,
            n_total: 0,
            ks_distance: f64::NAN,
            log_likelihood: f64::NAN,
        };
        let reference: [(f64, f64); 2] = [(0.0, 1.0), (f64::INFINITY, -1.0)];
        let path = temp_png("degenerate");
        plot_size_distribution(&path, &bins, Some(&fit), Some(("bad", &reference)), "d")
            .expect("degenerate lines are skipped");
        assert_png_and_remove(&path);
    }

    /// A panel of the log-binned `sample_sizes` with a fit and notes.
    fn sample_panel<'a>(bins: &'a [LogBin], fit: &'a PowerLawFit, title: &str) -> SizePanel<'a> {
        SizePanel {
            title: title.to_string(),
            x_desc: "avalanche size s".to_string(),
            bins,
            fit: Some(fit),
            reference: None,
            notes: vec![
                "p = 0.42 (1000 bootstrap)".to_string(),
                "12 realizations".to_string(),
            ],
        }
    }

    #[test]
    fn panels_scale_width_with_count() {
        let sizes = sample_sizes();
        let bins = log_binned_pdf(&sizes, 10);
        let fit = fit_alpha(&sizes, 3).expect("fit");
        let small = log_binned_pdf(&[1, 1, 1, 2, 2, 3, 5, 9], 5);
        let zeta = hurwitz_zeta(2.5, 1.0);
        let theory: Vec<(f64, f64)> = (1..=1000)
            .map(|s| (s as f64, (s as f64).powf(-2.5) / zeta))
            .collect();
        let mut with_reference = sample_panel(&bins, &fit, "sizes");
        with_reference.reference = Some(("theory", &theory));
        let mut no_fit = sample_panel(&small, &fit, "");
        no_fit.fit = None;
        no_fit.notes.clear();
        let panels = [with_reference, no_fit, sample_panel(&bins, &fit, "again")];
        for n in 1..=panels.len() {
            let path = temp_png(&format!("panels{n}"));
            let title = if n == 2 { "" } else { "figure title" };
            plot_size_panels(&path, &panels[..n], title).expect("panels written");
            assert_eq!(
                png_size_and_remove(&path),
                (n as u32 * PANEL_WIDTH, PANEL_HEIGHT)
            );
        }
    }

    #[test]
    fn an_empty_panel_is_drawn_as_a_frame_with_a_message() {
        let sizes = sample_sizes();
        let bins = log_binned_pdf(&sizes, 10);
        let fit = fit_alpha(&sizes, 3).expect("fit");
        let mut empty = sample_panel(&[], &fit, "nothing here");
        empty.fit = None;
        let panels = [sample_panel(&bins, &fit, "data"), empty];
        let path = temp_png("one-empty");
        plot_size_panels(&path, &panels, "mixed").expect("one empty panel is fine");
        assert_eq!(png_size_and_remove(&path), (2 * PANEL_WIDTH, PANEL_HEIGHT));
    }

    #[test]
    fn panel_errors() {
        let path = temp_png("all-empty");
        let fit = fit_alpha(&sample_sizes(), 3).expect("fit");
        let zero = LogBin {
            lo: 1,
            hi: 1,
            center: 1.0,
            count: 0,
            density: 0.0,
        };
        let zero = [zero];
        let panels = [sample_panel(&[], &fit, "a"), sample_panel(&zero, &fit, "b")];
        let err = plot_size_panels(&path, &panels, "all empty").unwrap_err();
        assert!(matches!(err, PlotError::EmptyInput { .. }), "{err:?}");
        let err = plot_size_panels(&path, &[], "no panels").unwrap_err();
        assert!(matches!(err, PlotError::EmptyInput { .. }), "{err:?}");
        assert!(!path.exists(), "no file for empty input");

        let huge = [LogBin {
            lo: 1,
            hi: 1,
            center: 1e308,
            count: 1,
            density: 1e-310,
        }];
        let bins = log_binned_pdf(&[1, 2, 3], 10);
        let panels = [
            sample_panel(&bins, &fit, "ok"),
            sample_panel(&huge, &fit, "huge"),
        ];
        let err = plot_size_panels(&path, &panels, "range").unwrap_err();
        assert!(matches!(err, PlotError::Range { .. }), "{err:?}");

        let svg = path.with_extension("svg");
        let err = plot_size_panels(&svg, &panels[..1], "svg").unwrap_err();
        assert!(matches!(err, PlotError::NotPng { .. }), "{err:?}");
        let missing = temp_png("dir").with_extension("").join("panels.png");
        let err = plot_size_panels(&missing, &panels[..1], "x").unwrap_err();
        assert!(matches!(err, PlotError::Drawing { .. }), "{err:?}");
    }

    #[test]
    fn writes_ccdf_png() {
        let sizes = sample_sizes();
        let fit = fit_alpha(&sizes, 3).expect("fit");
        let ccdf = crate::stats::ccdf(&sizes);
        let path = temp_png("ccdf");
        plot_ccdf(&path, &ccdf, Some(&fit), "CCDF", "avalanche size s").expect("ccdf written");
        assert_png_and_remove(&path);

        // Many points, unsorted, with a zero x and a zero probability mixed in.
        let mut big: Vec<(u64, f64)> = (1..=100_000u64)
            .rev()
            .map(|x| (x, (x as f64).powf(-1.5)))
            .collect();
        big.push((0, 1.0));
        big.push((7, 0.0));
        let path = temp_png("ccdf-big");
        plot_ccdf(&path, &big, None, "", "x").expect("big ccdf written");
        assert_png_and_remove(&path);
    }

    #[test]
    fn ccdf_errors() {
        let path = temp_png("ccdf-err");
        let err = plot_ccdf(&path, &[], None, "t", "x").unwrap_err();
        assert!(matches!(err, PlotError::EmptyInput { .. }), "{err:?}");
        let err =
            plot_ccdf(&path, &[(0, 1.0), (3, 0.0), (4, f64::NAN)], None, "t", "x").unwrap_err();
        assert!(matches!(err, PlotError::EmptyInput { .. }), "{err:?}");
        let err = plot_ccdf(&path, &[(1, 1.0), (2, 1e-310)], None, "t", "x").unwrap_err();
        assert!(matches!(err, PlotError::Range { .. }), "{err:?}");
        assert!(!path.exists(), "no file on error");
        let ok = [(1, 1.0), (2, 0.5)];
        let err = plot_ccdf(&path.with_extension("jpg"), &ok, None, "t", "x").unwrap_err();
        assert!(matches!(err, PlotError::NotPng { .. }), "{err:?}");
        let missing = temp_png("dir").with_extension("").join("ccdf.png");
        let err = plot_ccdf(&missing, &ok, None, "t", "x").unwrap_err();
        assert!(matches!(err, PlotError::Drawing { .. }), "{err:?}");
    }

    #[test]
    fn ccdf_curve_starts_at_tail_fraction_and_decreases() {
        let fit = PowerLawFit {
            alpha: 2.3,
            alpha_stderr: 0.01,
            xmin: 3,
            n_tail: 250,
            n_total: 1000,
            ks_distance: 0.01,
            log_likelihood: -1.0,
        };
        let curve = fit_ccdf_curve(&fit, 0.5, 1e4);
        assert_eq!(curve.len(), FIT_LINE_POINTS);
        assert_eq!(curve[0].0, 3.0, "starts at xmin");
        assert!((curve[0].1 - 0.25).abs() < 1e-14, "{:?}", curve[0]);
        assert_eq!(curve.last().map(|p| p.0), Some(1e4));
        assert!(curve.windows(2).all(|w| w[1].0 > w[0].0 && w[1].1 < w[0].1));
        // At an integer x it is the exact tail sum (n_tail/n_total) Σ_{k≥x} k^{-α} / ζ(α, xmin).
        let x = 10.0;
        let expected = 0.25 * hurwitz_zeta(2.3, x) / hurwitz_zeta(2.3, 3.0);
        let direct = 0.25 * (10..2_000_000).map(|k| (k as f64).powf(-2.3)).sum::<f64>()
            / hurwitz_zeta(2.3, 3.0);
        assert!(
            (expected - direct).abs() < 1e-6 * expected,
            "{expected} vs {direct}"
        );
        // A range that starts above xmin begins there; a degenerate fit gives nothing.
        assert_eq!(fit_ccdf_curve(&fit, 20.0, 1e4)[0].0, 20.0);
        let degenerate = PowerLawFit {
            n_total: 0,
            ..fit.clone()
        };
        assert!(fit_ccdf_curve(&degenerate, 1.0, 1e4).is_empty());
        assert!(
            fit_ccdf_curve(&fit, 1.0, 2.0).is_empty(),
            "xmin beyond the range"
        );
    }

    #[test]
    fn thinning_keeps_ends_and_spacing() {
        let points: Vec<(f64, f64)> = (1..=100_000).map(|x| (x as f64, 1.0 / x as f64)).collect();
        let thin = thin_log_spaced(points.clone(), CCDF_MAX_POINTS);
        assert!(
            thin.len() <= CCDF_MAX_POINTS && thin.len() > CCDF_MAX_POINTS / 2,
            "{}",
            thin.len()
        );
        assert_eq!(thin.first(), points.first());
        assert_eq!(thin.last(), points.last());
        assert!(thin.windows(2).all(|w| w[1].0 > w[0].0));
        // Small inputs are untouched.
        assert_eq!(
            thin_log_spaced(points[..10].to_vec(), CCDF_MAX_POINTS),
            points[..10]
        );
    }

    #[test]
    fn labels_and_ticks() {
        let mut fit = PowerLawFit {
            alpha: 2.5012,
            alpha_stderr: 0.0213,
            xmin: 3,
            n_tail: 10,
            n_total: 20,
            ks_distance: 0.1,
            log_likelihood: -1.0,
        };
        assert_eq!(fit_label(&fit), "α = 2.50 ± 0.02, s_min = 3");
        fit.alpha_stderr = 0.0017;
        assert_eq!(fit_label(&fit), "α = 2.501 ± 0.002, s_min = 3");
        let plain = (0.5, 5e4);
        assert_eq!(format_tick(1.0, plain), "1");
        assert_eq!(format_tick(1000.0, plain), "1000");
        assert_eq!(format_tick(0.01, (0.005, 1.0)), "0.01");
        assert_eq!(format_tick(1e-6, (1e-7, 1.0)), "10⁻⁶");
        assert_eq!(format_tick(2e7, (1.0, 1e8)), "2×10⁷");
        // One axis, one form: no "10000" beside "10⁵".
        let wide = (1.0, 3e5);
        assert_eq!(format_tick(1e4, wide), "10⁴");
        assert_eq!(format_tick(1e5, wide), "10⁵");
        assert_eq!(format_tick(1.0, wide), "10⁰");
        assert_eq!(format_tick(0.01, (1e-4, 0.5)), "10⁻²");
    }

    #[test]
    fn clipping_keeps_inside_and_cuts_at_the_border() {
        let clip = ClipBox {
            x_lo: 0.0,
            x_hi: 2.0,
            y_lo: -2.0,
            y_hi: 0.0,
        };
        // Line from (0.1, 10) to (1000, 1e-4), i.e. log10 y = 1 − 1.25 (log10 s + 1):
        // it enters at the left edge s = 1 with P = 10^{-0.25} and leaves
        // through the bottom edge P = 0.01 at s = 10^{1.4}.
        let pieces = clip.clip_polyline(&[(0.1, 10.0), (1000.0, 1e-4)]);
        assert_eq!(pieces.len(), 1, "{pieces:?}");
        let (a, b) = (pieces[0][0], pieces[0][1]);
        let close = |u: f64, v: f64| ((u - v) / v).abs() < 1e-12;
        assert!(
            close(a.0, 1.0) && close(a.1, 10f64.powf(-0.25)),
            "{pieces:?}"
        );
        assert!(
            close(b.0, 10f64.powf(1.4)) && close(b.1, 0.01),
            "{pieces:?}"
        );
        // Leaving and re-entering gives two pieces.
        let pieces = clip.clip_polyline(&[(2.0, 0.5), (5.0, 10.0), (50.0, 0.5)]);
        assert_eq!(pieces.len(), 2, "{pieces:?}");
        // Entirely outside: nothing.
        assert!(clip.clip_polyline(&[(1e3, 1.0), (1e4, 1.0)]).is_empty());
    }
}

/// One curve of a time-series figure.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend label.
    pub name: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
    /// Drawn dashed (reference curves) instead of solid.
    pub dashed: bool,
    /// Index into the palette, so a curve and its reference share a color.
    pub color: usize,
    /// Markers along the curve (and on its legend swatch), so that curves
    /// that lie on top of each other stay distinguishable.
    pub marker: Marker,
}

/// The marker shape of a [`Series`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Marker {
    /// A plain line.
    #[default]
    None,
    /// Filled circles.
    Circle,
    /// Hollow squares.
    Square,
    /// Filled triangles.
    Triangle,
    /// Crosses.
    Cross,
    /// Hollow circles.
    Ring,
}

/// Markers drawn per curve, evenly spaced in point index.
const MARKERS_PER_CURVE: usize = 14;

impl Marker {
    /// The marker `k` of a sequence (none, then each shape in turn).
    pub fn nth(k: usize) -> Marker {
        const SHAPES: [Marker; 5] = [
            Marker::Circle,
            Marker::Square,
            Marker::Triangle,
            Marker::Cross,
            Marker::Ring,
        ];
        SHAPES[k % SHAPES.len()]
    }

    /// The marker at point `at` (data or backend coordinates), in `color`.
    fn at<C>(self, at: C, color: RGBColor) -> MarkerAt<C> {
        MarkerAt {
            at,
            marker: self,
            color,
        }
    }
}

/// A [`Marker`] at one point: a plotters element drawn in pixels around it.
struct MarkerAt<C> {
    at: C,
    marker: Marker,
    color: RGBColor,
}

impl<'a, C: 'a> plotters::element::PointCollection<'a, C> for &'a MarkerAt<C> {
    type Point = &'a C;
    type IntoIter = std::iter::Once<&'a C>;
    fn point_iter(self) -> Self::IntoIter {
        std::iter::once(&self.at)
    }
}

impl<C, DB: DrawingBackend> plotters::element::Drawable<DB> for MarkerAt<C> {
    fn draw<I: Iterator<Item = plotters_backend::BackendCoord>>(
        &self,
        mut points: I,
        backend: &mut DB,
        _parent_dim: (u32, u32),
    ) -> Result<(), plotters_backend::DrawingErrorKind<DB::ErrorType>> {
        const R: i32 = 5;
        let Some((x, y)) = points.next() else {
            return Ok(());
        };
        let (fill, line) = (self.color.filled(), self.color.stroke_width(2));
        match self.marker {
            Marker::None => Ok(()),
            Marker::Circle => backend.draw_circle((x, y), R as u32, &fill, true),
            Marker::Ring => backend.draw_circle((x, y), R as u32, &line, false),
            Marker::Square => {
                backend.draw_rect((x - R + 1, y - R + 1), (x + R - 1, y + R - 1), &line, false)
            }
            Marker::Triangle => backend.fill_polygon(
                vec![(x, y - R - 1), (x + R, y + R - 1), (x - R, y + R - 1)],
                &fill,
            ),
            Marker::Cross => {
                backend.draw_line((x - R, y - R), (x + R, y + R), &line)?;
                backend.draw_line((x - R, y + R), (x + R, y - R), &line)
            }
        }
    }
}

/// A qualitative palette (Tableau 10).
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Writes a linear-axes PNG of several curves (solid or dashed) with a legend.
pub fn plot_series(
    path: &Path,
    series: &[Series],
    title: &str,
    x_label: &str,
    y_label: &str,
) -> Result<(), PlotError> {
    plot_series_with_bands(path, series, &[], title, x_label, y_label)
}

/// An x-interval shaded behind the curves, in a palette color.
#[derive(Debug, Clone, Copy)]
pub struct Band {
    /// Left end.
    pub from: f64,
    /// Right end.
    pub to: f64,
    /// Index into the palette.
    pub color: usize,
}

/// Points drawn as markers only (no line through them), with a legend entry.
#[derive(Debug, Clone)]
pub struct Marks {
    /// Legend label.
    pub name: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
    /// Index into the palette.
    pub color: usize,
    /// The marker shape (every point gets one).
    pub marker: Marker,
}

/// [`plot_series`] with shaded x-intervals behind the curves.
pub fn plot_series_with_bands(
    path: &Path,
    series: &[Series],
    bands: &[Band],
    title: &str,
    x_label: &str,
    y_label: &str,
) -> Result<(), PlotError> {
    plot_linear(path, series, bands, &[], title, x_label, y_label)
}

/// [`plot_series`] with point sets drawn as markers only on top of the curves.
pub fn plot_series_with_marks(
    path: &Path,
    series: &[Series],
    marks: &[Marks],
    title: &str,
    x_label: &str,
    y_label: &str,
) -> Result<(), PlotError> {
    plot_linear(path, series, &[], marks, title, x_label, y_label)
}

/// The checks every figure writer makes before drawing: some points to
/// draw (`empty` false), a `.png` path, and the registered font.
fn check_input(path: &Path, empty: bool) -> Result<(), PlotError> {
    if empty {
        return Err(empty_error(path));
    }
    check_png(path)?;
    if !font_registered() {
        return Err(PlotError::Font {
            path: path.to_path_buf(),
        });
    }
    Ok(())
}

/// The linear-axes chart behind [`plot_series`], [`plot_series_with_bands`]
/// and [`plot_series_with_marks`].
fn plot_linear(
    path: &Path,
    series: &[Series],
    bands: &[Band],
    marks: &[Marks],
    title: &str,
    x_label: &str,
    y_label: &str,
) -> Result<(), PlotError> {
    let fail = |e: &dyn Display| PlotError::Drawing {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let finite: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .chain(marks.iter().flat_map(|m| m.points.iter().copied()))
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    check_input(path, finite.is_empty())?;
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in &finite {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    let pad = |lo: f64, hi: f64| {
        let d = if hi > lo {
            0.05 * (hi - lo)
        } else {
            0.5 * lo.abs().max(1.0)
        };
        (lo - d, hi + d)
    };
    let ((x0, x1), (y0, y1)) = (pad(x0, x1), pad(y0, y1));
    write_atomic_via(path, |file| {
        let root = BitMapBackend::new(file, (WIDTH, HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| fail(&e))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .x_label_formatter(&|v| format_linear_tick(*v, (x0, x1)))
            .y_label_formatter(&|v| format_linear_tick(*v, (y0, y1)))
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| fail(&e))?;
        for b in bands {
            if b.to > b.from && b.from.is_finite() && b.to.is_finite() {
                let color = PALETTE[b.color % PALETTE.len()];
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(b.from.max(x0), y0), (b.to.min(x1), y1)],
                        color.mix(0.10).filled(),
                    )))
                    .map_err(|e| fail(&e))?;
            }
        }
        for s in series {
            let color = PALETTE[s.color % PALETTE.len()];
            let pts: Vec<(f64, f64)> = s
                .points
                .iter()
                .copied()
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .collect();
            let marks: Vec<(f64, f64)> = if s.marker == Marker::None || pts.is_empty() {
                Vec::new()
            } else {
                // Evenly spaced in index, each curve's set shifted by a
                // fraction of the spacing (by its colour), so that the
                // markers of curves on top of each other alternate.
                let step = (pts.len() / MARKERS_PER_CURVE).max(1);
                let phase = (s.color * step / 3) % step;
                pts.iter().skip(phase).step_by(step).copied().collect()
            };
            let drawn = if s.dashed {
                chart.draw_series(DashedLineSeries::new(pts, 6, 4, color.stroke_width(2)))
            } else {
                chart.draw_series(LineSeries::new(pts, color.stroke_width(2)))
            };
            let (dashed, marker) = (s.dashed, s.marker);
            drawn
                .map_err(|e| fail(&e))?
                .label(s.name.clone())
                .legend(move |(x, y)| {
                    // The swatch is drawn as the curve is: dashed or solid,
                    // with its marker.
                    // (a solid swatch is two touching segments).
                    let style = color.stroke_width(2);
                    let [a, b] = if dashed { [7, 12] } else { [10, 10] };
                    EmptyElement::at((x, y))
                        + PathElement::new(vec![(0, 0), (a, 0)], style)
                        + PathElement::new(vec![(b, 0), (20, 0)], style)
                        + marker.at((10, 0), color)
                });
            chart
                .draw_series(marks.into_iter().map(|p| marker.at(p, color)))
                .map_err(|e| fail(&e))?;
        }
        for m in marks {
            let color = PALETTE[m.color % PALETTE.len()];
            let marker = m.marker;
            chart
                .draw_series(
                    m.points
                        .iter()
                        .filter(|(x, y)| x.is_finite() && y.is_finite())
                        .map(|&p| marker.at(p, color)),
                )
                .map_err(|e| fail(&e))?
                .label(m.name.clone())
                .legend(move |(x, y)| marker.at((x + 10, y), color));
        }
        chart
            .configure_series_labels()
            .position(emptiest_corner(series, marks, (x0, x1), (y0, y1)))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(|e| fail(&e))?;
        root.present().map_err(|e| fail(&e))
    })
}

/// The legend's place in a linear plot: the corner whose quarter of the
/// axes (45 % of each range) holds the fewest points of the curves, sampled
/// along their segments, and of the marks; the upper right on a tie.
fn emptiest_corner(
    series: &[Series],
    marks: &[Marks],
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> SeriesLabelPosition {
    use SeriesLabelPosition::{LowerLeft, LowerRight, UpperLeft, UpperRight};
    let corners = [UpperRight, UpperLeft, LowerRight, LowerLeft];
    let mut counts = [0usize; 4];
    let mut add = |(x, y): (f64, f64)| {
        let (u, v) = ((x - x0) / (x1 - x0), (y - y0) / (y1 - y0));
        if !(u.is_finite() && v.is_finite()) {
            return;
        }
        let (right, left, top, bottom) = (u > 0.55, u < 0.45, v > 0.55, v < 0.45);
        for (c, hit) in [top && right, top && left, bottom && right, bottom && left]
            .into_iter()
            .enumerate()
        {
            counts[c] += usize::from(hit);
        }
    };
    for s in series {
        for w in s.points.windows(2) {
            let ((ax, ay), (bx, by)) = (w[0], w[1]);
            for k in 0..8 {
                let t = f64::from(k) / 8.0;
                add((ax + t * (bx - ax), ay + t * (by - ay)));
            }
        }
        s.points.last().copied().into_iter().for_each(&mut add);
    }
    marks
        .iter()
        .flat_map(|m| m.points.iter().copied())
        .for_each(&mut add);
    let best = (0..4).min_by_key(|&c| counts[c]).unwrap_or(0);
    corners.into_iter().nth(best).unwrap_or(UpperRight)
}

/// Writes a log-log PNG of several curves (e.g. amplitude spectra): points
/// with non-positive or non-finite coordinates are left out, the axes span
/// the remaining points (widened to whole decades when they span less than two).
pub fn plot_series_loglog(
    path: &Path,
    series: &[Series],
    title: &str,
    x_label: &str,
    y_label: &str,
) -> Result<(), PlotError> {
    let fail = |e: &dyn Display| PlotError::Drawing {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let positive: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .filter(|&p| is_positive_point(p))
        .collect();
    check_input(path, positive.is_empty())?;
    let (x_min, x_max) = log_extent(positive.iter().map(|p| p.0));
    let (y_min, y_max) = log_extent(positive.iter().map(|p| p.1));
    let (x_lo, x_hi) = widen(x_min / 1.2, x_max * 1.2);
    let (y_lo, y_hi) = widen(y_min / 2.0, y_max * 2.0);
    let plottable = |v: f64| (AXIS_LIMIT.recip()..=AXIS_LIMIT).contains(&v);
    if ![x_lo, x_hi, y_lo, y_hi].into_iter().all(plottable) {
        return Err(PlotError::Range {
            path: path.to_path_buf(),
        });
    }
    write_atomic_via(path, |file| {
        let root = BitMapBackend::new(file, (WIDTH, HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d((x_lo..x_hi).log_scale(), (y_lo..y_hi).log_scale())
            .map_err(|e| fail(&e))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .x_label_formatter(&|v| format_tick(*v, (x_lo, x_hi)))
            .y_label_formatter(&|v| format_tick(*v, (y_lo, y_hi)))
            .label_style(("sans-serif", 14))
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(200, 200, 200))
            .draw()
            .map_err(|e| fail(&e))?;
        for s in series {
            let color = PALETTE[s.color % PALETTE.len()];
            let pts: Vec<(f64, f64)> = s
                .points
                .iter()
                .copied()
                .filter(|&p| is_positive_point(p))
                .collect();
            let drawn = if s.dashed {
                chart.draw_series(DashedLineSeries::new(pts, 6, 4, color.stroke_width(2)))
            } else {
                chart.draw_series(LineSeries::new(pts, color.stroke_width(2)))
            };
            drawn
                .map_err(|e| fail(&e))?
                .label(s.name.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(|e| fail(&e))?;
        root.present().map_err(|e| fail(&e))
    })
}
