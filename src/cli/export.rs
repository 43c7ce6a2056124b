//! `rupture export`: a run's rupture events (and drive ticks) as Parquet or CSV tables.

use std::path::PathBuf;
use std::process::ExitCode;

use rupture::export::{self, ExportError, ExportOptions};

use super::{Context, Failure, Subcommand, Touched, load_log, log_path, whole_or_part};

/// The arguments of `rupture export`.
#[derive(clap::Args)]
pub struct Args {
    /// The log (events.rlog) or a run directory.
    #[arg(value_name = "LOG|RUN_DIR")]
    log_file: PathBuf,
    /// The events table: FILE.parquet, or FILE.csv (with FILE.columns.json beside it).
    #[arg(long, value_name = "FILE")]
    events: PathBuf,
    /// The ticks table: FILE.parquet or FILE.csv.
    #[arg(long, value_name = "FILE")]
    ticks: Option<PathBuf>,
    /// Replace existing output files (never the input log).
    #[arg(long)]
    force: bool,
}

impl Subcommand for Args {
    /// Check the outputs, read the log (warning about damage), write the tables.
    fn run(&self, ctx: &Context) -> Result<ExitCode, Failure> {
        let opts = ExportOptions {
            events: self.events.clone(),
            ticks: self.ticks.clone(),
            force: self.force,
            allow: ctx.allow,
        };
        let fail = |e: ExportError| Failure(e.exit_code(), e.to_string());
        export::check_outputs(&log_path(&self.log_file), &opts).map_err(fail)?;
        let (log, contents) = load_log(&self.log_file)?;
        let done = export::export(&log, &contents, &opts).map_err(fail)?;
        say!(
            "exported {} events{} from {}",
            done.events,
            opts.ticks
                .as_ref()
                .map_or(String::new(), |_| format!(" and {} ticks", done.ticks)),
            log.display()
        );
        for f in &done.files {
            say!("wrote {}", f.display());
        }
        // The readable part is exported; the status says it is not a whole run.
        Ok(whole_or_part(done.complete))
    }

    fn touched(&self) -> Touched {
        Touched {
            files: [log_path(&self.log_file), self.events.clone()]
                .into_iter()
                .chain(self.ticks.clone())
                .collect(),
            dirs: vec![self.log_file.clone()],
            replaces: false,
        }
    }
}
