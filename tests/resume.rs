//! Checkpoints: a simulation rebuilt from a log and restored from any of its
//! checkpoint frames continues bit for bit as the run that wrote it (every
//! later tick record and the final digest), for every solver that writes
//! checkpoints; `run --resume` restarts from the last complete checkpoint.

mod common;

use rupture::kernel::TickRecord;
use rupture::kernel::log::LogContents;
use rupture::simulation::Simulation;

/// The bytes of tick records (bit for bit, floats included).
fn bits(ticks: &[TickRecord]) -> Vec<u8> {
    bincode::serde::encode_to_vec(ticks, bincode::config::standard()).unwrap()
}

/// Restore the log's simulation from each of its checkpoints in turn, run it
/// to the end and compare with the log.
fn continue_from_every_checkpoint(log: &LogContents, what: &str) {
    assert!(!log.checkpoints.is_empty(), "{what}: no checkpoint");
    let end = log.end.clone().unwrap();
    for cp in &log.checkpoints {
        let mut sim = Simulation::from_log(log, Default::default()).unwrap();
        sim.restore(cp).unwrap();
        let mut ticks = Vec::new();
        let resumed_end = sim.run(&mut ticks).unwrap();
        let from = cp.tick() as usize;
        assert_eq!(
            ticks.len(),
            log.ticks.len() - from,
            "{what} from tick {from}"
        );
        assert!(
            bits(&ticks) == bits(&log.ticks[from..]),
            "{what}: the run restored from the checkpoint of tick {from} differs"
        );
        assert_eq!(resumed_end, end, "{what} from tick {from}");
    }
}

fn check(name: &str, sets: &[&str], every: u64) {
    let every_set = format!("output.checkpoint_every={every}");
    let mut sets = sets.to_vec();
    sets.push(&every_set);
    let s = common::builtin_with(name, &sets);
    let (summary, log, dir) = common::run_logged(s, &format!("ckpt-{name}-{every}"));
    assert_eq!(summary.status, "completed", "{name}");
    assert_eq!(
        log.checkpoints.len() as u64,
        log.ticks.len() as u64 / every,
        "{name}: one checkpoint every {every} ticks"
    );
    continue_from_every_checkpoint(&log, name);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn the_fiber_bundle_continues_from_its_checkpoints() {
    check("fbm_global", &["fiber_bundle.fibers=2000"], 97);
    check("fbm_local", &["fiber_bundle.fibers=1500"], 53);
    check("fbm_weibull", &["fiber_bundle.fibers=1000"], 40);
}

/// A solver without checkpoints refuses a checkpoint interval by its key.
#[test]
fn a_solver_without_checkpoints_refuses_an_interval() {
    let text = rupture::scenario::builtin("kgd_cohesive_smoke").unwrap();
    let e = rupture::scenario::Scenario::from_toml_with(
        text,
        "kgd",
        &["output.checkpoint_every=5".to_string()],
    )
    .unwrap_err();
    assert!(e.message.contains("output.checkpoint_every"), "{e}");
}

#[test]
fn the_quasi_static_lattice_continues_from_its_checkpoints() {
    check("lattice_flux_smoke", &[], 7);
    check("lattice_extremal_smoke", &[], 6);
}

#[test]
fn the_dynamic_lattice_continues_from_its_checkpoints() {
    check(
        "lattice_flux_smoke",
        &["lattice.analysis=\"dynamic\"", "drive.ticks=30"],
        4,
    );
}

#[test]
fn the_beam_continues_from_its_checkpoints() {
    check("beam_debond_dynamic", &["time.end=0.02"], 90);
}
