//! Figures of a lattice run: probe pressures with the no-damage reference
//! dashed (paper Figs. 9, 11), each probe with its own marker, and
//! avalanche size against tick.

use std::path::Path;

use crate::output::plot::{Marker, Series, plot_series};

/// One row of the per-tick series: time, load, observables.
pub type Row = (f64, f64, Vec<f64>);

/// Write `probes.png` and `avalanche_sizes.png` into `dir`.
pub fn write_figures(
    dir: &Path,
    name: &str,
    observables: &[String],
    rows: &[Row],
    reference: Option<&[Row]>,
    sizes: &[(u64, u64)],
) -> Result<(), crate::output::FigureError> {
    let mut series = Vec::new();
    for (k, obs) in observables.iter().enumerate() {
        if !obs.starts_with("p_") {
            continue;
        }
        let color = series.len();
        let label = obs.trim_start_matches("p_");
        // Each probe has its own marker shape and its markers are staggered
        // along the curve, so probes whose curves coincide (C and D lie
        // symmetrically about the injection point) stay distinguishable.
        let marker = Marker::nth(color);
        series.push(Series {
            name: label.to_string(),
            points: rows.iter().map(|r| (r.0, r.2[k])).collect(),
            dashed: false,
            color,
            marker,
        });
        if let Some(rf) = reference {
            series.push(Series {
                name: format!("{label}, no damage"),
                points: rf
                    .iter()
                    .filter(|r| r.2.len() > k)
                    .map(|r| (r.0, r.2[k]))
                    .collect(),
                dashed: true,
                color,
                marker: Marker::None,
            });
        }
    }
    plot_series(
        &dir.join("probes.png"),
        &series,
        &format!("{name}: pore pressure at the probes"),
        "time (s)",
        "p (MPa)",
    )?;
    if !sizes.is_empty() {
        let points = sizes.iter().map(|&(t, s)| (t as f64, s as f64)).collect();
        plot_series(
            &dir.join("avalanche_sizes.png"),
            &[Series {
                name: "avalanche size".into(),
                points,
                dashed: false,
                color: 3,
                marker: Marker::None,
            }],
            &format!("{name}: avalanche size per tick"),
            "tick",
            "ruptures in the tick",
        )?;
    }
    Ok(())
}
