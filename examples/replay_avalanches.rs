//! Reading an event log back: its avalanche sizes (the ten largest
//! printed), and a replay that checks the final state against the digest
//! the run logged.
//!
//! With a run directory (or its `events.rlog`) as argument it reads that
//! log; without one it first runs a 2 000-fiber local-load-sharing bundle
//! (`fbm_local`) into a temporary directory through the same runner as
//! `rupture run`.
//!
//! `cargo run --release --example replay_avalanches [RUN_DIR]`

use std::error::Error;
use std::path::PathBuf;

use rupture::kernel::log::read_log;
use rupture::run::{RunOptions, run_to_dir};
use rupture::scenario::Scenario;

fn main() -> Result<(), Box<dyn Error>> {
    let given = std::env::args_os().nth(1).map(PathBuf::from);
    // Without an argument: a small run of our own, removed at the end.
    let temporary = match given {
        Some(_) => None,
        None => {
            let out = std::env::temp_dir().join(format!("rupture-example-{}", std::process::id()));
            let scenario = Scenario::load("fbm_local", &["fiber_bundle.fibers=2000".into()])?;
            let opts = RunOptions {
                out: Some(out),
                force: false,
                progress: false,
                lean: true,
                ..Default::default()
            };
            Some(PathBuf::from(run_to_dir(scenario, &opts)?.out_dir))
        }
    };
    let path = given.or(temporary.clone()).unwrap_or_default();
    let log = if path.is_dir() {
        path.join("events.rlog")
    } else {
        path
    };
    let contents = read_log(&log)?;
    let sizes: Vec<usize> = contents
        .ticks
        .iter()
        .map(|t| t.size())
        .filter(|&s| s > 0)
        .collect();
    let mut largest = sizes.clone();
    largest.sort_unstable_by(|a, b| b.cmp(a));
    largest.truncate(10);
    println!(
        "{}: {} ticks, {} avalanches; the largest: {largest:?}",
        log.display(),
        contents.ticks.len(),
        sizes.len(),
    );
    let replayed = rupture::replay::replay(&contents, Default::default())?;
    match replayed.digest_matches() {
        Some(true) => println!(
            "replayed state digest {:016x} equals the logged one",
            replayed.digest
        ),
        Some(false) => return Err("the replayed state differs from the logged digest".into()),
        None => println!(
            "the log has no end frame: replayed its {} readable ticks",
            replayed.ticks
        ),
    }
    if let Some(dir) = temporary {
        std::fs::remove_dir_all(dir)?;
    }
    Ok(())
}
