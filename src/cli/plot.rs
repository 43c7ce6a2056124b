//! `rupture plot crack RUN_DIR...`: the debonding front x_i(t) of several beam runs in one figure (paper Fig. 19).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use rupture::output::plot::{Marker, Series, plot_series};

use super::{Context, Failure, Subcommand, Touched, bad_input};

/// Overlay plots `rupture plot` draws.
#[derive(Clone, Copy, clap::ValueEnum)]
enum What {
    /// Crack length vs time from each run's crack.csv (paper Fig. 19).
    Crack,
}

/// The arguments of `rupture plot`.
#[derive(clap::Args)]
pub struct Args {
    /// What to plot.
    #[arg(value_enum)]
    what: What,
    /// Run directories.
    #[arg(required = true)]
    runs: Vec<PathBuf>,
    /// Output PNG (default: `crack_overlay.png` beside the first run
    /// directory, i.e. in its parent, never the current directory).
    #[arg(long)]
    out: Option<PathBuf>,
}

impl Args {
    /// Where the figure goes: `--out`, else `crack_overlay.png` beside the first run.
    fn out(&self) -> PathBuf {
        self.out
            .clone()
            .unwrap_or_else(|| beside(&self.runs[0], "crack_overlay.png"))
    }
}

/// The file `name` in the directory that holds `run` (its parent; `..`
/// joined on when `run` has no parent component, such as `.`).
fn beside(run: &Path, name: &str) -> PathBuf {
    match run.parent() {
        Some(p) if !p.as_os_str().is_empty() && run.file_name().is_some() => p.join(name),
        Some(_) if run.file_name().is_some() => PathBuf::from(name),
        _ => run.join("..").join(name),
    }
}

impl Subcommand for Args {
    fn run(&self, _ctx: &Context) -> Result<ExitCode, Failure> {
        let What::Crack = self.what;
        let mut series = Vec::new();
        for (k, run) in self.runs.iter().enumerate() {
            let name = run.file_name().map_or_else(
                || run.display().to_string(),
                |n| n.to_string_lossy().into_owned(),
            );
            series.push(Series {
                name,
                points: crack_front(&run.join("crack.csv"))?,
                dashed: false,
                color: k,
                marker: Marker::None,
            });
        }
        let out = self.out();
        plot_series(
            &out,
            &series,
            "debonding front x_i(t)",
            "time (s)",
            "x_i (m)",
        )
        .map_err(|e| Failure(1, e.to_string()))?;
        say!("wrote {}", out.display());
        Ok(ExitCode::SUCCESS)
    }

    fn touched(&self) -> Touched {
        Touched {
            files: vec![self.out()],
            dirs: self.runs.clone(),
            replaces: false,
        }
    }
}

/// The (time, interface) columns of a beam run's `crack.csv` (`time,interface,velocity`); rows that do not parse are skipped.
fn crack_front(path: &Path) -> Result<Vec<(f64, f64)>, Failure> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        bad_input(format!(
            "{}: {e} (is it a beam run directory?)",
            path.display()
        ))
    })?;
    let points: Vec<(f64, f64)> = text
        .lines()
        .skip(1)
        .filter_map(|l| {
            let mut f = l.split(',').map(|x| x.parse::<f64>());
            Some((f.next()?.ok()?, f.next()?.ok()?))
        })
        .collect();
    if points.is_empty() {
        return Err(bad_input(format!(
            "{}: no rows of time,interface,velocity",
            path.display()
        )));
    }
    Ok(points)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_overlay_goes_beside_the_first_run() {
        let at = |run: &str| beside(Path::new(run), "o.png");
        assert_eq!(at("runs/beam_fig19_low"), Path::new("runs/o.png"));
        assert_eq!(at("/abs/runs/b/"), Path::new("/abs/runs/o.png"));
        assert_eq!(at("."), Path::new("./../o.png"));
        assert_eq!(at("/"), Path::new("/../o.png"));
    }
}
