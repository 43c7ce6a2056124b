//! `rupture view RUN_DIR`: one self-contained HTML page that plays the run back in a browser.

use std::path::PathBuf;
use std::process::ExitCode;

use rupture::view::{DEFAULT_MAX_FRAMES, ViewOptions, write_view};

use super::{Context, Failure, Subcommand, Touched, log_path};

/// The arguments of `rupture view`.
#[derive(clap::Args)]
pub struct Args {
    /// A run directory (or its events.rlog).
    #[arg(value_name = "RUN_DIR")]
    run: PathBuf,
    /// Output HTML file.
    #[arg(long, value_name = "FILE.html")]
    out: Option<PathBuf>,
    /// Most ticks with embedded field frames (0: none, and no replay).
    #[arg(long, value_name = "N", default_value_t = DEFAULT_MAX_FRAMES)]
    max_frames: usize,
    /// Replace an existing output file.
    #[arg(long)]
    force: bool,
}

impl Subcommand for Args {
    fn run(&self, ctx: &Context) -> Result<ExitCode, Failure> {
        let opts = ViewOptions {
            max_frames: self.max_frames,
            allow: ctx.allow,
        };
        let r = write_view(&self.run, self.out.as_deref(), self.force, &opts)
            .map_err(|e| Failure(e.exit_code(), e.to_string()))?;
        if let Some(w) = &r.warning {
            eprintln!("warning: {w}");
        }
        say!("{r}");
        Ok(ExitCode::SUCCESS)
    }

    fn touched(&self) -> Touched {
        Touched {
            files: std::iter::once(log_path(&self.run))
                .chain(self.out.clone())
                .collect(),
            ..Touched::default()
        }
    }
}
