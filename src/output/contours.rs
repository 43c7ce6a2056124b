//! PNG maps of a scalar on a structured grid with logarithmic contours (the
//! cohesive FEM's pore pressure at its stations, paper Figs. 16–17).
//!
//! # Contract
//!
//! * A [`GridField`] holds a scalar at the nodes of a rectilinear grid
//!   (`xs` × `ys`, strictly increasing), interpolated bilinearly inside each
//!   cell: for the cohesive FEM the grid is the Q4 pressure nodes (the
//!   element corners) and the interpolant is the Q4 field itself.
//! * [`plot_log_contours`] draws the window `window` of the field at equal
//!   aspect, filled in bands of `1/BANDS_PER_DECADE` decade of the value
//!   over [`DECADES`] decades below its maximum in the window, on the viridis
//!   scale, with a black contour line at every band edge and the colour bar in
//!   decades. Values at or below the floor (the maximum × 10^−DECADES) are
//!   drawn in the floor colour, values ≤ 0 in grey (the log is undefined
//!   there; the note says so when any pixel has one).
//! * Nothing is drawn when the window holds no positive value
//!   ([`ContourError::NothingPositive`]); the caller skips the map with a log
//!   line. The file is written atomically.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::output::fields::viridis;
use crate::output::fs::write_atomic_via;

/// Decades of the value shown below its maximum.
pub const DECADES: f64 = 4.0;
/// Colour bands per decade (contour lines at each band edge).
pub const BANDS_PER_DECADE: f64 = 4.0;
/// Width of the image in pixels.
const WIDTH: u32 = 900;
/// Width of the colour-bar column.
const BAR_COLUMN: u32 = 150;
/// Height of the title band.
const TITLE_HEIGHT: u32 = 50;
/// Margins and label areas of the map.
const MARGIN: u32 = 15;
const X_LABEL_AREA: u32 = 50;
const Y_LABEL_AREA: u32 = 80;
/// Grey of values ≤ 0.
const NON_POSITIVE: RGBColor = RGBColor(190, 190, 190);

/// A scalar at the nodes of a rectilinear grid.
#[derive(Debug, Clone)]
pub struct GridField {
    /// Node x coordinates, strictly increasing.
    pub xs: Vec<f64>,
    /// Node y coordinates, strictly increasing.
    pub ys: Vec<f64>,
    /// Values, row by row: `values[j * xs.len() + i]` at (xs\[i\], ys\[j\]).
    pub values: Vec<f64>,
    /// Name and unit of the value, for the colour bar (`p (Pa)`).
    pub label: String,
    /// The part of the domain drawn: `[x0, x1] × [y0, y1]`.
    pub window: [f64; 4],
}

/// Why a contour map was not drawn.
#[derive(Debug, thiserror::Error)]
pub enum ContourError {
    /// The grid is malformed.
    #[error("cannot plot {path}: {why}")]
    Invalid {
        /// The file.
        path: String,
        /// What is wrong.
        why: String,
    },
    /// No positive value in the window: no logarithm to contour.
    #[error("{path} not drawn: no positive value in the window, nothing to contour on a log scale")]
    NothingPositive {
        /// The file.
        path: String,
    },
    /// The file could not be written.
    #[error(transparent)]
    Io(#[from] crate::output::fs::FsError),
    /// Drawing failed.
    #[error("cannot plot {path}: {message}")]
    Plot {
        /// The file.
        path: String,
        /// The plotting or I/O error.
        message: String,
    },
}

impl GridField {
    /// The bilinear interpolant at (x, y); `None` outside the grid.
    pub fn at(&self, x: f64, y: f64) -> Option<f64> {
        let cell = |c: &[f64], v: f64| -> Option<(usize, f64)> {
            if v.is_nan() || v < c[0] || v > c[c.len() - 1] {
                return None;
            }
            let i = c.partition_point(|&a| a <= v).clamp(1, c.len() - 1) - 1;
            Some((i, (v - c[i]) / (c[i + 1] - c[i])))
        };
        let (i, s) = cell(&self.xs, x)?;
        let (j, t) = cell(&self.ys, y)?;
        let n = self.xs.len();
        let v = |i: usize, j: usize| self.values[j * n + i];
        Some(
            (1.0 - s) * (1.0 - t) * v(i, j)
                + s * (1.0 - t) * v(i + 1, j)
                + s * t * v(i + 1, j + 1)
                + (1.0 - s) * t * v(i, j + 1),
        )
    }

    fn check(&self) -> Result<(), String> {
        let increasing = |c: &[f64]| c.len() >= 2 && c.windows(2).all(|w| w[1] > w[0]);
        if !increasing(&self.xs) || !increasing(&self.ys) {
            return Err("grid coordinates must be at least two, strictly increasing".into());
        }
        if self.values.len() != self.xs.len() * self.ys.len() {
            return Err(format!(
                "{} values for a {} × {} grid",
                self.values.len(),
                self.xs.len(),
                self.ys.len()
            ));
        }
        let [x0, x1, y0, y1] = self.window;
        if !(x1 > x0 && y1 > y0 && [x0, x1, y0, y1].iter().all(|v| v.is_finite())) {
            return Err(format!("empty window {:?}", self.window));
        }
        Ok(())
    }
}

/// The band of a value: 0 at the floor, `DECADES·BANDS_PER_DECADE − 1` at
/// the top; `None` for values ≤ 0 (or NaN).
fn band(v: f64, log_top: f64) -> Option<i32> {
    if v.is_nan() || v <= 0.0 {
        return None;
    }
    let n = (DECADES * BANDS_PER_DECADE) as i32;
    let b = ((v.log10() - (log_top - DECADES)) * BANDS_PER_DECADE).floor() as i32;
    Some(b.clamp(0, n - 1))
}

/// Draw `field` into the PNG `path` with the title `title` (see the module contract).
pub fn plot_log_contours(path: &Path, field: &GridField, title: &str) -> Result<(), ContourError> {
    let name = path.display().to_string();
    field.check().map_err(|why| ContourError::Invalid {
        path: name.clone(),
        why,
    })?;
    if !crate::output::plot::font_registered() {
        return Err(ContourError::Plot {
            path: name,
            message: "the embedded DejaVu Sans font could not be registered".into(),
        });
    }
    let [x0, x1, y0, y1] = field.window;
    let plot_w = WIDTH - BAR_COLUMN - 2 * MARGIN - Y_LABEL_AREA;
    let plot_h = ((plot_w as f64) * (y1 - y0) / (x1 - x0))
        .round()
        .clamp(150.0, 900.0) as u32;
    // Sample the field once per pixel (pixel centres).
    let sample = |px: u32, py: u32| {
        let x = x0 + (px as f64 + 0.5) / plot_w as f64 * (x1 - x0);
        let y = y1 - (py as f64 + 0.5) / plot_h as f64 * (y1 - y0);
        field.at(x, y).unwrap_or(f64::NAN)
    };
    let values: Vec<f64> = (0..plot_h)
        .flat_map(|py| (0..plot_w).map(move |px| (px, py)))
        .map(|(px, py)| sample(px, py))
        .collect();
    let top = values
        .iter()
        .copied()
        .filter(|v| *v > 0.0)
        .fold(f64::NAN, f64::max);
    if !top.is_finite() {
        return Err(ContourError::NothingPositive { path: name });
    }
    // The top of the scale: the maximum rounded up to a band edge, so the
    // band edges (the contour levels) sit at round fractions of a decade.
    let log_top = (top.log10() * BANDS_PER_DECADE).ceil() / BANDS_PER_DECADE;
    let bands: Vec<Option<i32>> = values.iter().map(|&v| band(v, log_top)).collect();
    let n_bands = (DECADES * BANDS_PER_DECADE) as i32;
    let colour = |b: Option<i32>| match b {
        None => NON_POSITIVE,
        Some(b) => viridis((b as f64 + 0.5) / n_bands as f64),
    };
    let any_non_positive = bands.iter().any(Option::is_none);
    let height = TITLE_HEIGHT + 2 * MARGIN + X_LABEL_AREA + plot_h;
    let fail = |e: &dyn std::fmt::Display| ContourError::Plot {
        path: name.clone(),
        message: e.to_string(),
    };
    write_atomic_via(path, |tmp| {
        let root = BitMapBackend::new(tmp, (WIDTH, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(&e))?;
        let (head, body) = root.split_vertically(TITLE_HEIGHT);
        let centred = ("sans-serif", 22)
            .into_font()
            .color(&BLACK)
            .pos(Pos::new(HPos::Center, VPos::Center));
        head.draw_text(
            title,
            &centred,
            ((WIDTH / 2) as i32, (TITLE_HEIGHT / 2) as i32),
        )
        .map_err(|e| fail(&e))?;
        let (map_area, bar_area) = body.split_horizontally(WIDTH - BAR_COLUMN);
        let mut chart = ChartBuilder::on(&map_area)
            .margin(MARGIN)
            .x_label_area_size(X_LABEL_AREA)
            .y_label_area_size(Y_LABEL_AREA)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| fail(&e))?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| fail(&e))?;
        let area = chart.plotting_area().strip_coord_spec();
        let (w, h) = area.dim_in_pixel();
        let (w, h) = (w.min(plot_w), h.min(plot_h));
        for py in 0..h {
            for px in 0..w {
                let k = (py * plot_w + px) as usize;
                let b = bands[k];
                // A contour line where the band changes to the right or below.
                let edge = (px + 1 < w && bands[k + 1] != b)
                    || (py + 1 < h && bands[k + plot_w as usize] != b);
                let c = if edge && b.is_some() {
                    BLACK
                } else {
                    colour(b)
                };
                area.draw_pixel((px as i32, py as i32), &c)
                    .map_err(|e| fail(&e))?;
            }
        }
        // The colour bar, in decades of the value.
        let mut bar = ChartBuilder::on(&bar_area)
            .margin_top(MARGIN)
            .margin_bottom(MARGIN + X_LABEL_AREA)
            .margin_left(10)
            .margin_right(5)
            .set_label_area_size(LabelAreaPosition::Right, 85)
            .build_cartesian_2d(0.0..1.0, (log_top - DECADES)..log_top)
            .map_err(|e| fail(&e))?;
        bar.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_labels(DECADES as usize + 1)
            .y_label_formatter(&|v| {
                // Decades only: 1e5, 1e6, …
                if (v - v.round()).abs() < 1e-6 {
                    format!("1e{}", v.round() as i64)
                } else {
                    String::new()
                }
            })
            .y_desc(field.label.as_str())
            .axis_desc_style(("sans-serif", 18))
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(|e| fail(&e))?;
        bar.draw_series((0..n_bands).map(|b| {
            let lo = log_top - DECADES + b as f64 / BANDS_PER_DECADE;
            Rectangle::new(
                [(0.0, lo), (1.0, lo + 1.0 / BANDS_PER_DECADE)],
                colour(Some(b)).filled(),
            )
        }))
        .map_err(|e| fail(&e))?;
        if any_non_positive {
            let style = ("sans-serif", 14)
                .into_font()
                .color(&BLACK)
                .pos(Pos::new(HPos::Left, VPos::Center));
            let y = (height - TITLE_HEIGHT - MARGIN - X_LABEL_AREA / 2) as i32;
            bar_area
                .draw(&Rectangle::new(
                    [(10, y - 7), (24, y + 7)],
                    NON_POSITIVE.filled(),
                ))
                .map_err(|e| fail(&e))?;
            bar_area
                .draw_text("grey: ≤ 0", &style, (30, y))
                .map_err(|e| fail(&e))?;
        }
        root.present().map_err(|e| fail(&e))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field() -> GridField {
        let xs: Vec<f64> = (0..=20).map(|i| i as f64 * 0.1).collect();
        let ys: Vec<f64> = (0..=10).map(|j| j as f64 * 0.1).collect();
        // A positive field falling by decades away from the origin.
        let values = ys
            .iter()
            .flat_map(|&y| {
                xs.iter()
                    .map(move |&x| 1e6 * 10f64.powf(-1.5 * (x * x + y * y).sqrt()))
            })
            .collect();
        GridField {
            xs,
            ys,
            values,
            label: "p (Pa)".into(),
            window: [0.0, 2.0, 0.0, 1.0],
        }
    }

    #[test]
    fn the_interpolant_is_bilinear_and_exact_at_the_nodes() {
        let f = field();
        assert_eq!(f.at(f.xs[3], f.ys[2]), Some(f.values[2 * 21 + 3]));
        let mid = f.at(0.5 * (f.xs[3] + f.xs[4]), f.ys[2]).unwrap();
        assert!((mid - 0.5 * (f.values[2 * 21 + 3] + f.values[2 * 21 + 4])).abs() < 1e-9 * mid);
        assert_eq!(f.at(2.5, 0.0), None);
    }

    #[test]
    fn bands_count_quarter_decades_below_the_top() {
        assert_eq!(band(1e6, 6.0), Some(15));
        assert_eq!(band(10f64.powf(5.3), 6.0), Some(13));
        assert_eq!(band(10f64.powf(5.3), 5.5), Some(15));
        assert_eq!(band(1.0, 6.0), Some(0));
        assert_eq!(band(0.0, 6.0), None);
        assert_eq!(band(-3.0, 6.0), None);
    }

    #[test]
    fn draws_a_map_and_refuses_a_field_without_positive_values() {
        let dir = std::env::temp_dir().join(format!("rupture-contours-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("p_000.png");
        plot_log_contours(&path, &field(), "t = 1 s").unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        let mut f = field();
        f.values.iter_mut().for_each(|v| *v = -*v);
        assert!(matches!(
            plot_log_contours(&dir.join("q.png"), &f, ""),
            Err(ContourError::NothingPositive { .. })
        ));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
