//! `rupture replay`: rebuild the final state from a log, re-run one avalanche
//! live (`--avalanche K`), or re-simulate the whole run and compare (`--verify`).

use std::path::PathBuf;
use std::process::ExitCode;

use rupture::replay::{self, ReplayError, Verdict};
use rupture::simulation::FromLogError;

use super::{Context, Failure, Subcommand, Touched, bad_input, load_log, log_path, whole_or_part};

/// The arguments of `rupture replay`.
#[derive(clap::Args)]
pub struct Args {
    /// The log (events.rlog) or a run directory.
    #[arg(value_name = "LOG")]
    log_file: PathBuf,
    /// Re-run avalanche K (1-based, as in avalanches.csv) live and compare it with the log.
    #[arg(long, value_name = "K")]
    avalanche: Option<u64>,
    /// With --avalanche: print every event at TRACE level.
    #[arg(long, requires = "avalanche")]
    trace: bool,
    /// Re-simulate the whole run from the scenario in the log and compare every event.
    #[arg(long, conflicts_with = "avalanche")]
    verify: bool,
}

impl Subcommand for Args {
    fn run(&self, ctx: &Context) -> Result<ExitCode, Failure> {
        let (path, contents) = load_log(&self.log_file)?;
        let h = &contents.header;
        say!(
            "log: {} ({} bytes), scenario {} (hash {:016x}), seed {}, {} elements, written by rupture {}",
            path.display(),
            contents.bytes,
            h.scenario_name,
            h.scenario_hash,
            h.seed,
            h.element_count,
            h.crate_version
        );
        // A logged scenario too large for this machine is refused like a
        // scenario file (exit 2); anything else that stops a replay is 1.
        let fail = |e: ReplayError| match e {
            ReplayError::Scenario(FromLogError::Resources(_)) => bad_input(e),
            e => Failure(1, e.to_string()),
        };
        if self.verify {
            let report = replay::verify(&contents, ctx.allow).map_err(fail)?;
            say!("{report}");
            return Ok(whole_or_part(report.verdict == Verdict::Identical));
        }
        if let Some(k) = self.avalanche {
            let trace = replay::trace_avalanche(&contents, k, ctx.allow).map_err(|e| match e {
                ReplayError::NoSuchAvalanche { .. } => bad_input(e),
                e => fail(e),
            })?;
            say!("{trace}");
            return Ok(whole_or_part(trace.difference.is_none()));
        }
        // A damaged or unfinished log replays as far as it reads, and exits 1.
        let whole = contents.is_complete();
        let summary = replay::replay(&contents, ctx.allow).map_err(fail)?;
        say!("{summary}");
        Ok(whole_or_part(
            whole && summary.digest_matches() == Some(true),
        ))
    }

    fn touched(&self) -> Touched {
        Touched {
            files: vec![log_path(&self.log_file)],
            dirs: vec![self.log_file.clone()],
            replaces: false,
        }
    }

    fn traces(&self) -> bool {
        self.trace
    }
}
