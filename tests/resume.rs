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
fn a_lattice_stopping_at_breakdown_continues_from_its_checkpoints() {
    // The breakdown watch is part of the checkpoint: every restored run
    // stops at the same tick with the same end.
    check(
        "lattice_injection_qs_1e-3",
        &[
            "lattice.nx=8",
            "lattice.ny=8",
            "drive.increment=2.5e-4",
            "lattice.stop_at_breakdown=true",
        ],
        10,
    );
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

#[path = "common/binary.rs"]
mod binary;
use binary::{Scratch, rupture, text};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// Files of a run directory as bytes (but the lock file), with the wall
/// time of `summary.json` removed.
fn outputs(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    fn walk(root: &Path, d: &Path, out: &mut Vec<(PathBuf, Vec<u8>)>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            let rel = p.strip_prefix(root).unwrap().to_path_buf();
            if p.is_dir() {
                walk(root, &p, out);
            } else if rel == Path::new("summary.json") {
                let mut v: serde_json::Value =
                    serde_json::from_slice(&std::fs::read(&p).unwrap()).unwrap();
                v.as_object_mut().unwrap().remove("wall_seconds");
                out.push((rel, v.to_string().into_bytes()));
            } else if rel != Path::new(rupture::output::rundir::LOCK_FILE) {
                out.push((rel, std::fs::read(&p).unwrap()));
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

fn assert_same(a: &[(PathBuf, Vec<u8>)], b: &[(PathBuf, Vec<u8>)], what: &str) {
    let names = |v: &[(PathBuf, Vec<u8>)]| v.iter().map(|x| x.0.clone()).collect::<Vec<_>>();
    assert_eq!(names(a), names(b), "{what}");
    for (x, y) in a.iter().zip(b) {
        assert!(x.1 == y.1, "{what}: {} differs", x.0.display());
    }
}

/// (start, end, is a checkpoint) of every frame of a log.
fn frames(log: &[u8]) -> Vec<(usize, usize, bool)> {
    let mut out = Vec::new();
    let mut at = 12;
    while at + 8 <= log.len() {
        let len = u32::from_le_bytes(log[at..at + 4].try_into().unwrap()) as usize;
        let end = at + 8 + len;
        let (frame, _): (rupture::kernel::log::Frame, usize) =
            bincode::serde::decode_from_slice(&log[at + 8..end], bincode::config::standard())
                .unwrap();
        out.push((
            at,
            end,
            matches!(frame, rupture::kernel::log::Frame::Checkpoint(_)),
        ));
        at = end;
    }
    out
}

/// The ticks a resume re-simulated, from its INFO line.
fn resimulated(o: &std::process::Output) -> u64 {
    let t = text(o);
    let at = t
        .find("resimulated=")
        .unwrap_or_else(|| panic!("no resume line: {t}"));
    t[at + 12..]
        .chars()
        .take_while(char::is_ascii_digit)
        .collect::<String>()
        .parse()
        .unwrap()
}

/// A kill -9 of a finished run: the log cut at `cut`, no summary, the CSV
/// cut mid-row, the files written at the end gone.
fn cut_run(dir: &Path, cut: usize) {
    let log = dir.join("events.rlog");
    let bytes = std::fs::read(&log).unwrap();
    std::fs::write(&log, &bytes[..cut]).unwrap();
    std::fs::remove_file(dir.join("summary.json")).unwrap();
    let csv = dir.join("avalanches.csv");
    let c = std::fs::read(&csv).unwrap();
    std::fs::write(&csv, &c[..c.len() / 3]).unwrap();
    for f in ["probes.csv", "probes.png", "crack.csv", "profiles.png"] {
        let _ = std::fs::remove_file(dir.join(f));
    }
}

/// Cut the log of a finished run inside and right after checkpoint frames,
/// resume, and compare every output with the uninterrupted run; the resume
/// re-simulates only the ticks after the last complete checkpoint.
fn resume_after_cuts(name: &str, sets: &[&str]) {
    let scratch = Scratch::new("resume", name);
    let out = scratch.join("run");
    let mut args = vec!["run", name, "--out", out.to_str().unwrap(), "--quiet"];
    for s in sets {
        args.extend(["--set", s]);
    }
    let o = rupture(&args);
    assert!(o.status.success(), "{name}: {}", text(&o));
    let whole = outputs(&out);
    let log = std::fs::read(out.join("events.rlog")).unwrap();
    let contents = rupture::kernel::log::read_log_bytes(&log, "log").unwrap();
    let fr = frames(&log);
    let checkpoints: Vec<(usize, usize)> = fr.iter().filter(|f| f.2).map(|f| (f.0, f.1)).collect();
    assert!(
        checkpoints.len() >= 2,
        "{name}: {} checkpoints",
        checkpoints.len()
    );
    let tick_of = |k: usize| contents.checkpoints[k].tick();
    let ticks = contents.ticks.len() as u64;
    // Inside the second checkpoint's head and payload (the first is the
    // last complete one), right after it, and in the frame after it.
    let (s2, e2) = checkpoints[1];
    for (cut, from) in [
        (s2 + 3, tick_of(0)),
        (s2 + 8 + (e2 - s2 - 8) / 2, tick_of(0)),
        (e2 - 1, tick_of(0)),
        (e2, tick_of(1)),
        (e2 + 5, tick_of(1)),
    ] {
        cut_run(&out, cut);
        let o = rupture(&[
            "--log",
            "info",
            "run",
            "--resume",
            out.to_str().unwrap(),
            "--quiet",
        ]);
        assert!(o.status.success(), "{name}, cut at {cut}: {}", text(&o));
        let logged = rupture::kernel::log::read_log_bytes(&log[..cut], "cut")
            .unwrap()
            .ticks
            .len() as u64;
        assert_eq!(
            resimulated(&o),
            logged - from,
            "{name}, cut at {cut}: restarts from the checkpoint of tick {from}"
        );
        assert!(from > 0 && from < ticks);
        assert_same(&outputs(&out), &whole, &format!("{name}, cut at {cut}"));
    }
}

#[test]
fn a_cut_log_resumes_from_its_last_complete_checkpoint() {
    resume_after_cuts(
        "fbm_local",
        &["fiber_bundle.fibers=3000", "output.checkpoint_every=100"],
    );
    resume_after_cuts(
        "lattice_flux_smoke",
        &["output.checkpoint_every=9", "lattice.drop_maps=0"],
    );
    resume_after_cuts(
        "lattice_flux_smoke",
        &[
            "lattice.analysis=\"dynamic\"",
            "drive.ticks=30",
            "output.checkpoint_every=7",
            "lattice.drop_maps=0",
        ],
    );
    resume_after_cuts(
        "beam_debond_dynamic",
        &[
            "time.end=0.02",
            "output.checkpoint_every=60",
            "output.stations=[]",
        ],
    );
}

/// A real kill -9 at several moments of runs that write field stations and
/// drop maps (whose state is saved beside the log at each checkpoint):
/// the resumed directory equals the uninterrupted one.
#[test]
fn a_killed_run_with_stations_resumes_to_the_uninterrupted_outputs() {
    for (name, sets, tag) in [
        (
            "lattice_flux_smoke",
            vec![
                "output.checkpoint_every=5",
                "lattice.stations=[10.0, 25.0, 40.0]",
            ],
            "qs",
        ),
        (
            "beam_debond_dynamic",
            vec![
                "time.end=0.03",
                "output.checkpoint_every=40",
                "output.stations=[0.005, 0.02]",
            ],
            "beam",
        ),
    ] {
        let scratch = Scratch::new("resume-kill", tag);
        let out = scratch.join("run");
        let mut args = vec!["run", name, "--out", out.to_str().unwrap(), "--quiet"];
        for s in &sets {
            args.extend(["--set", s]);
        }
        let o = rupture(&args);
        assert!(o.status.success(), "{name}: {}", text(&o));
        let whole = outputs(&out);
        let n = std::fs::metadata(out.join("events.rlog")).unwrap().len();
        let mut resumed_from_checkpoint = false;
        for fraction in [0.25, 0.5, 0.8] {
            std::fs::remove_dir_all(&out).unwrap();
            let mut child = Command::new(env!("CARGO_BIN_EXE_rupture"))
                .args(&args)
                .env_remove("RUST_LOG")
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap();
            let start = std::time::Instant::now();
            while !std::fs::metadata(out.join("events.rlog"))
                .is_ok_and(|m| m.len() as f64 > fraction * n as f64)
            {
                assert!(start.elapsed().as_secs() < 300, "the run never got there");
                std::thread::sleep(std::time::Duration::from_millis(2));
            }
            child.kill().unwrap();
            child.wait().unwrap();
            if out.join("summary.json").exists() {
                continue; // it finished first
            }
            let o = rupture(&[
                "--log",
                "info",
                "run",
                "--resume",
                out.to_str().unwrap(),
                "--quiet",
            ]);
            assert!(o.status.success(), "{name} at {fraction}: {}", text(&o));
            resumed_from_checkpoint |= !text(&o).contains("after tick 0,");
            assert_same(
                &outputs(&out),
                &whole,
                &format!("{name} killed at {fraction}"),
            );
        }
        assert!(
            resumed_from_checkpoint,
            "{name}: no resume started from a checkpoint"
        );
    }
}

/// `replay --avalanche K` rebuilds the state from the last checkpoint
/// before K's tick: it re-applies fewer than `checkpoint_every` ticks, and
/// the live re-run still equals the log.
#[test]
fn an_avalanche_is_rebuilt_from_the_nearest_checkpoint() {
    for (name, sets, every) in [
        ("lattice_flux_smoke", vec!["output.checkpoint_every=7"], 7),
        (
            "lattice_extremal_smoke",
            vec!["output.checkpoint_every=6"],
            6,
        ),
        (
            "fbm_local",
            vec!["fiber_bundle.fibers=2000", "output.checkpoint_every=50"],
            50,
        ),
    ] {
        let s = common::builtin_with(name, &sets);
        let (_, log, dir) = common::run_logged(s, &format!("ckpt-replay-{name}"));
        let avalanches = log.ticks.iter().filter(|t| !t.events.is_empty()).count() as u64;
        assert!(avalanches > 3, "{name}");
        for k in [1, avalanches / 2, avalanches] {
            let trace = rupture::replay::trace_avalanche(&log, k, Default::default()).unwrap();
            assert!(trace.difference.is_none(), "{name} avalanche {k}");
            let tick = trace.logged.tick;
            let nearest = log
                .checkpoints
                .iter()
                .map(|c| c.tick())
                .filter(|&t| t < tick)
                .max()
                .unwrap_or(0);
            assert_eq!(trace.from_tick, nearest, "{name} avalanche {k}");
            assert_eq!(trace.reapplied, tick - 1 - nearest, "{name} avalanche {k}");
            assert!(trace.reapplied < every, "{name} avalanche {k}");
        }
        let _ = std::fs::remove_dir_all(dir);
    }
}

/// `replay --verify` compares the live state with every logged checkpoint:
/// identical for a clean log, a difference named at the checkpoint's tick
/// for an edited one.
#[test]
fn verify_checks_the_checkpoints() {
    let s = common::builtin_with("lattice_flux_smoke", &["output.checkpoint_every=10"]);
    let (_, mut log, dir) = common::run_logged(s, "ckpt-verify");
    let clean = rupture::replay::verify(&log, Default::default()).unwrap();
    assert_eq!(clean.verdict, rupture::replay::Verdict::Identical);
    let cp = &mut log.checkpoints[2];
    let last = cp.handler.bytes.len() - 1;
    cp.handler.bytes[last] ^= 1;
    let edited = rupture::replay::verify(&log, Default::default()).unwrap();
    match edited.verdict {
        rupture::replay::Verdict::Differs(d) => {
            assert_eq!(d.tick, 30);
            assert!(d.field.contains("checkpoint"), "{}", d.field);
        }
        v => panic!("an edited checkpoint verified as {v:?}"),
    }
    let _ = std::fs::remove_dir_all(dir);
}

/// A checkpoint of another state version, or of another model, is refused
/// with a message that says so; it is never guessed at.
#[test]
fn an_unusable_checkpoint_is_refused_clearly() {
    let s = common::builtin_with(
        "fbm_local",
        &["fiber_bundle.fibers=800", "output.checkpoint_every=40"],
    );
    let (_, log, dir) = common::run_logged(s, "ckpt-unusable");
    let mut cp = log.checkpoints[0].clone();
    cp.handler.version += 1;
    let mut sim = Simulation::from_log(&log, Default::default()).unwrap();
    let e = sim.restore(&cp).unwrap_err().to_string();
    assert!(
        e.contains("state version 2") && e.contains("reads version 1"),
        "{e}"
    );
    let mut cp = log.checkpoints[0].clone();
    cp.handler.model = "lattice".into();
    let e = sim.restore(&cp).unwrap_err().to_string();
    assert!(e.contains("lattice"), "{e}");
    let mut cp = log.checkpoints[0].clone();
    cp.handler.bytes.truncate(3);
    assert!(sim.restore(&cp).is_err());
    let _ = std::fs::remove_dir_all(dir);
}

/// Plain `replay` of a lattice log with checkpoints checks every event up to
/// the last checkpoint against the damage law without solving, compares the
/// element state with that checkpoint's, and re-solves only the ticks after
/// it; the result equals the full re-solve of the same log without its
/// checkpoints. An edited event is named at its tick; an event missing from
/// the log shows as a checkpoint that the events do not build.
#[test]
fn plain_replay_solves_only_after_the_last_checkpoint() {
    use rupture::replay::{ReplayError, replay};
    let s = common::builtin_with("lattice_flux_smoke", &["output.checkpoint_every=9"]);
    let (_, log, dir) = common::run_logged(s, "ckpt-plain-replay");
    let last = log.checkpoints.last().unwrap().tick();
    let ticks = log.ticks.len() as u64;
    assert!(last > 0 && last < ticks, "a checkpoint before the end");
    let fast = replay(&log, Default::default()).unwrap();
    assert_eq!(fast.digest_matches(), Some(true));
    assert_eq!(fast.solved_from, Some(last));
    assert_eq!(fast.solved_ticks, ticks - last);
    let mut bare = log.clone();
    bare.checkpoints.clear();
    let full = replay(&bare, Default::default()).unwrap();
    assert_eq!(full.solved_from, None);
    assert_eq!(full.solved_ticks, ticks);
    assert_eq!(
        (full.digest, full.ticks, full.avalanches, full.events),
        (fast.digest, fast.ticks, fast.avalanches, fast.events)
    );

    // An event's stiffness edited by one bit, before the checkpoint.
    let mut edited = log.clone();
    let at = edited
        .ticks
        .iter()
        .position(|r| r.tick <= last && !r.events.is_empty())
        .unwrap();
    let tick = edited.ticks[at].tick;
    let e = &mut edited.ticks[at].events[0];
    e.stiffness_after = f64::from_bits(e.stiffness_after.to_bits() ^ 1);
    match replay(&edited, Default::default()) {
        Err(ReplayError::Kernel(k)) => {
            assert!(k.to_string().contains(&format!("tick {tick}")), "{k}")
        }
        r => panic!("an edited event replayed as {r:?}"),
    }

    // An event dropped whose element is not ruptured again before the checkpoint.
    let mut dropped = log.clone();
    let upto: Vec<usize> = (0..dropped.ticks.len())
        .filter(|&i| dropped.ticks[i].tick <= last)
        .collect();
    let (i, j) = upto
        .iter()
        .rev()
        .flat_map(|&i| {
            (0..dropped.ticks[i].events.len())
                .rev()
                .map(move |j| (i, j))
        })
        .find(|&(i, j)| {
            let el = dropped.ticks[i].events[j].element;
            let later_in_tick = dropped.ticks[i].events[j + 1..]
                .iter()
                .any(|e| e.element == el);
            let later = upto
                .iter()
                .filter(|&&k| k > i)
                .any(|&k| dropped.ticks[k].events.iter().any(|e| e.element == el));
            !later_in_tick && !later
        })
        .unwrap();
    dropped.ticks[i].events.remove(j);
    match replay(&dropped, Default::default()) {
        Err(ReplayError::CheckpointMismatch { tick, .. }) => assert_eq!(tick, last),
        r => panic!("a dropped event replayed as {r:?}"),
    }
    let _ = std::fs::remove_dir_all(dir);
}
