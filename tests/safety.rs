//! Nothing lost: `--force` only ever replaces a real run directory, locks
//! keep a second process out, ensemble resume and merge trust only intact
//! data, the JSON log never overwrites anything, and a damaged or edited log
//! is never called whole.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

#[path = "common/binary.rs"]
mod binary;
use binary::{Scratch, rupture, text};

use rupture::kernel::log::{Frame, LogWriter, read_log};
use rupture::output::rundir::{LOCK_FILE, unexpected_entry};

fn tmp(tag: &str) -> Scratch {
    Scratch::new("safety", tag)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A small local bundle into `out`.
fn small_run(out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "run",
        "fbm_local",
        "--out",
        s(out),
        "--set",
        "fiber_bundle.fibers=3000",
        "--quiet",
    ];
    args.extend_from_slice(extra);
    rupture(&args)
}

/// Every file under `dir` with its bytes (but the lock file's), sorted by path.
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    fn walk(root: &Path, d: &Path, out: &mut Vec<(PathBuf, Vec<u8>)>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                out.push((p.strip_prefix(root).unwrap().to_path_buf(), vec![]));
                walk(root, &p, out);
            } else if p.file_name().unwrap() != LOCK_FILE {
                // The lock file holds the PID of the last process that locked it.
                let rel = p.strip_prefix(root).unwrap().to_path_buf();
                out.push((rel, std::fs::read(&p).unwrap()));
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

/// A long run (the default lattice, many ticks) started in the background.
fn long_run(out: &Path, force: bool) -> Child {
    let mut args = vec![
        "run",
        "--out",
        s(out),
        "--quiet",
        "--set",
        "drive.ticks=100000",
        "--set",
        "lattice.reference_twin=false",
    ];
    if force {
        args.push("--force");
    }
    Command::new(env!("CARGO_BIN_EXE_rupture"))
        .args(&args)
        .env_remove("RUST_LOG")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

/// Wait until `cond` holds (at most 60 s).
fn wait_for(what: &str, cond: impl Fn() -> bool) {
    let start = Instant::now();
    while !cond() {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "timed out: {what}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The PID written into a held lock file.
fn lock_pid(dir: &Path) -> Option<u32> {
    std::fs::read_to_string(dir.join(LOCK_FILE))
        .ok()?
        .trim()
        .parse()
        .ok()
}

#[test]
fn force_never_deletes_what_rupture_did_not_write() {
    let dir = tmp("foreign");
    // The issue's case: a file merely named summary.json.
    let d = dir.join("d");
    std::fs::create_dir_all(d.join("keep")).unwrap();
    std::fs::write(d.join("summary.json"), "{}").unwrap();
    std::fs::write(d.join("notes.txt"), "mine").unwrap();
    std::fs::write(d.join("events.rlog"), "not a log").unwrap();
    let before = snapshot(&d);
    let o = rupture(&["run", "fbm_global", "--out", s(&d), "--force", "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("not a rupture run directory"),
        "{}",
        text(&o)
    );
    assert_eq!(snapshot(&d), before, "nothing was touched");

    // `--out . --force` inside it.
    let o = Command::new(env!("CARGO_BIN_EXE_rupture"))
        .args(["run", "fbm_local", "--out", ".", "--force", "--quiet"])
        .current_dir(&d)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert_eq!(snapshot(&d), before, "the current directory survives");

    // A real run directory with one file of the user's in it.
    let r = dir.join("r");
    assert!(small_run(&r, &[]).status.success());
    std::fs::write(r.join("notes.txt"), "mine").unwrap();
    let before = snapshot(&r);
    let o = small_run(&r, &["--force", "--seed", "7"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("not a rupture run directory: it contains notes.txt"),
        "{}",
        text(&o)
    );
    assert_eq!(snapshot(&r), before);

    // A subdirectory of the user's, even inside fields/.
    std::fs::remove_file(r.join("notes.txt")).unwrap();
    std::fs::create_dir_all(r.join("fields").join("mine")).unwrap();
    let o = small_run(&r, &["--force", "--seed", "7"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("fields/mine"), "{}", text(&o));
    std::fs::remove_dir(r.join("fields").join("mine")).unwrap();
    std::fs::remove_dir(r.join("fields")).unwrap();

    // A clean run directory is replaced, and nothing is left beside it.
    let old_log = std::fs::read(r.join("events.rlog")).unwrap();
    let o = small_run(&r, &["--force", "--seed", "7"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_ne!(std::fs::read(r.join("events.rlog")).unwrap(), old_log);
    let names: Vec<String> = std::fs::read_dir(&*dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    let mut names = names;
    names.sort();
    assert_eq!(names, ["d", "r"], "no temporary siblings left");

    // A killed run (no summary.json) is not replaced: it is resumed or removed by hand.
    std::fs::remove_file(r.join("summary.json")).unwrap();
    let o = small_run(&r, &["--force"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--resume"), "{}", text(&o));
}

#[test]
fn a_killed_force_run_leaves_the_old_run_whole() {
    let dir = tmp("killed-force");
    let r = dir.join("r");
    assert!(small_run(&r, &[]).status.success());
    let before = snapshot(&r);
    let mut child = long_run(&r, true);
    let new = dir.join(".r.rupture-new");
    wait_for("the replacement run writes its log", || {
        std::fs::metadata(new.join("events.rlog")).is_ok_and(|m| m.len() > 1000)
    });
    child.kill().unwrap();
    child.wait().unwrap();
    assert_eq!(snapshot(&r), before, "the old run is untouched");
    // The next --force run clears the leftover and replaces the old run.
    let o = small_run(&r, &["--force", "--seed", "3"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(!new.exists());
    assert_ne!(snapshot(&r), before);
}

#[test]
fn a_second_process_is_refused_while_a_run_writes() {
    let dir = tmp("lock");
    let out = dir.join("busy");
    let mut child = long_run(&out, false);
    wait_for("the first run holds its lock", || {
        lock_pid(&out) == Some(child.id()) && out.join("events.rlog").exists()
    });
    let o = small_run(&out, &["--force"]);
    let t = text(&o);
    let _ = child.kill();
    let _ = child.wait();
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(
        t.contains(&format!("in use by process {}", child.id())),
        "{t}"
    );
    // The first run's files are its own: its log is still a log of its scenario.
    let log = read_log(&out.join("events.rlog")).unwrap();
    assert_eq!(log.header.scenario_name, "lattice_flux_dynamic");
    // Once it is gone, the lock is free; the killed run is not a run
    // directory --force may replace.
    let o = small_run(&out, &["--force"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("summary.json"), "{}", text(&o));
}

/// `rupture ensemble` of `n` small bundles into `out`.
fn ensemble(out: &Path, n: u32, extra: &[&str]) -> Output {
    let n = n.to_string();
    let mut args = vec![
        "ensemble",
        "fbm_global",
        "--set",
        "fiber_bundle.fibers=100000",
        "--realizations",
        &n,
        "--jobs",
        "1",
        "--out",
        s(out),
        "--quiet",
    ];
    args.extend_from_slice(extra);
    rupture(&args)
}

fn ensemble_child(out: &Path, n: u32) -> Child {
    Command::new(env!("CARGO_BIN_EXE_rupture"))
        .args([
            "ensemble",
            "fbm_global",
            "--set",
            "fiber_bundle.fibers=100000",
            "--realizations",
            &n.to_string(),
            "--jobs",
            "1",
            "--out",
            s(out),
            "--quiet",
        ])
        .env_remove("RUST_LOG")
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("SLURM_ARRAY_TASK_COUNT")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

#[test]
fn two_ensemble_processes_on_one_directory_share_the_work() {
    let dir = tmp("two-ensembles");
    let reference = dir.join("one");
    let o = ensemble(&reference, 8, &[]);
    assert!(o.status.success(), "{}", text(&o));
    let shared = dir.join("two");
    let a = ensemble_child(&shared, 8);
    let b = ensemble_child(&shared, 8);
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    assert!(a.status.success(), "{}", text(&a));
    assert!(b.status.success(), "{}", text(&b));
    for f in ["ensemble.json", "avalanches.csv"] {
        assert_eq!(
            std::fs::read(shared.join(f)).unwrap(),
            std::fs::read(reference.join(f)).unwrap(),
            "{f}:\n{}\n{}",
            text(&a),
            text(&b)
        );
    }
    // Between them, each realization ran once.
    let ran = |o: &Output| -> u64 {
        let t = String::from_utf8_lossy(&o.stdout).into_owned();
        let k = t.find("ran ").expect("a ran count");
        t[k + 4..]
            .split(|c: char| !c.is_ascii_digit())
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    assert_eq!(ran(&a) + ran(&b), 8, "{}\n{}", text(&a), text(&b));
}

#[test]
fn ensemble_resume_redoes_damaged_realizations() {
    let dir = tmp("resume");
    let out = dir.join("e");
    let o = ensemble(&out, 6, &[]);
    assert!(o.status.success(), "{}", text(&o));
    let json = std::fs::read(out.join("ensemble.json")).unwrap();
    let csv = std::fs::read(out.join("avalanches.csv")).unwrap();

    // A truncated log, a CSV cut mid-row, a CSV cut in its last field.
    let log1 = out.join("r00001").join("events.rlog");
    let bytes = std::fs::read(&log1).unwrap();
    std::fs::write(&log1, &bytes[..bytes.len() - 100]).unwrap();
    let csv2 = out.join("r00002").join("avalanches.csv");
    let c = std::fs::read(&csv2).unwrap();
    std::fs::write(&csv2, &c[..c.len() / 2]).unwrap();
    let csv3 = out.join("r00003").join("avalanches.csv");
    let c = std::fs::read(&csv3).unwrap();
    std::fs::write(&csv3, &c[..c.len() - 2]).unwrap();

    let o = ensemble(&out, 6, &[]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    for i in 1..=3 {
        assert!(
            t.contains(&format!("realization {i}:")) && t.contains("running it again"),
            "{t}"
        );
    }
    assert!(t.contains("ran 3, 3 already complete"), "{t}");
    assert_eq!(std::fs::read(out.join("ensemble.json")).unwrap(), json);
    assert_eq!(std::fs::read(out.join("avalanches.csv")).unwrap(), csv);

    // A file of the user's in a realization that must be redone is kept, and named.
    std::fs::write(&csv2, b"cut").unwrap();
    std::fs::write(out.join("r00002").join("notes.txt"), b"mine").unwrap();
    let o = ensemble(&out, 6, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("notes.txt"), "{}", text(&o));
    assert!(out.join("r00002").join("notes.txt").exists());

    // Fewer realizations than the directory holds: refused.
    std::fs::remove_file(out.join("r00002").join("notes.txt")).unwrap();
    let o = ensemble(&out, 4, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("holds an ensemble of 6"), "{}", text(&o));
}

#[test]
fn a_failed_merge_writes_nothing() {
    let dir = tmp("merge");
    let shard0 = dir.join("s0");
    let o = ensemble(&shard0, 4, &["--shard", "0/2"]);
    assert!(o.status.success(), "{}", text(&o));
    let merged = dir.join("merged");
    let o = rupture(&["merge", s(&shard0), "--out", s(&merged)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("nothing was written"), "{}", text(&o));
    assert!(!merged.exists());
    let left: Vec<_> = std::fs::read_dir(&*dir).unwrap().collect();
    assert_eq!(left.len(), 1, "only the shard: {left:?}");
    // With the other shard it merges.
    let shard1 = dir.join("s1");
    assert!(ensemble(&shard1, 4, &["--shard", "1/2"]).status.success());
    let o = rupture(&["merge", s(&shard0), s(&shard1), "--out", s(&merged)]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(merged.join("ensemble.json").is_file());
}

#[test]
fn the_json_log_never_overwrites() {
    let dir = tmp("log-json");
    let run = dir.join("run");
    assert!(small_run(&run, &[]).status.success());
    let log = run.join("events.rlog");
    let bytes = std::fs::read(&log).unwrap();
    // Onto the log the command reads.
    let o = rupture(&["--log-json", s(&log), "replay", s(&run)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert_eq!(std::fs::read(&log).unwrap(), bytes);
    // Into the directory a --force run replaces.
    let o = rupture(&[
        "--log-json",
        s(&run.join("trace.json")),
        "run",
        "fbm_local",
        "--out",
        s(&run),
        "--force",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    // An existing file.
    let mine = dir.join("mine.json");
    std::fs::write(&mine, "keep").unwrap();
    let o = rupture(&["--log-json", s(&mine), "replay", s(&run)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("exists"), "{}", text(&o));
    assert_eq!(std::fs::read(&mine).unwrap(), b"keep");
    // A new file is written.
    let fresh = dir.join("fresh.json");
    let o = rupture(&[
        "--log-json",
        s(&fresh),
        "--log",
        "info",
        "run",
        "fbm_local",
        "--out",
        s(&dir.join("run2")),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(std::fs::metadata(&fresh).unwrap().len() > 0);
}

#[test]
fn bad_output_directories_are_bad_input() {
    let dir = tmp("bad-out");
    let file = dir.join("file");
    std::fs::write(&file, "x").unwrap();
    for out in [
        file.join("sub"),
        file.clone(),
        PathBuf::from("/proc/rupture-no"),
    ] {
        let o = small_run(&out, &[]);
        assert_eq!(o.status.code(), Some(2), "{}: {}", out.display(), text(&o));
    }
}

/// Rewrite the log at `from` into `to`, with `edit` applied to its frames
/// (checksums recomputed: a deliberate edit, not damage).
fn rewrite(from: &Path, to: &Path, edit: impl Fn(&mut Frame)) {
    let c = read_log(from).unwrap();
    let mut w = LogWriter::create(to).unwrap();
    let mut frames = vec![Frame::Header(c.header.clone()), Frame::Disorder(c.disorder)];
    frames.extend(c.ticks.into_iter().map(Frame::Tick));
    frames.push(Frame::End(c.end.unwrap()));
    for mut f in frames {
        edit(&mut f);
        w.write_frame(&f).unwrap();
    }
    w.finish().unwrap();
}

#[test]
fn verify_sees_edited_ticks_and_headers() {
    let dir = tmp("edited");
    let run = dir.join("run");
    assert!(small_run(&run, &[]).status.success());
    let log = run.join("events.rlog");
    let o = rupture(&["replay", s(&log), "--verify"]);
    assert!(o.status.success(), "{}", text(&o));

    let tick = dir.join("tick.rlog");
    rewrite(&log, &tick, |f| {
        if let Frame::Tick(t) = f
            && t.tick == 5
        {
            t.events[0].tick = 6;
        }
    });
    for args in [
        vec!["replay", s(&tick), "--verify"],
        vec!["replay", s(&tick)],
    ] {
        let o = rupture(&args);
        assert_eq!(o.status.code(), Some(1), "{}", text(&o));
        assert!(!text(&o).contains("identical:"), "{}", text(&o));
        assert!(text(&o).contains("records tick 6"), "{}", text(&o));
    }

    let model = dir.join("model.rlog");
    rewrite(&log, &model, |f| {
        if let Frame::Header(h) = f {
            h.model = "lattice".into();
        }
    });
    let o = rupture(&["replay", s(&model), "--verify"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("header.model"), "{}", text(&o));
}

/// `rupture ARGS` with `RUPTURE_MEMORY_LIMIT` set.
fn rupture_limited(args: &[&str], limit: &str) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rupture"))
        .args(args)
        .env("RUPTURE_MEMORY_LIMIT", limit)
        .output()
        .unwrap()
}

/// A log carries a whole scenario: every command that rebuilds its model
/// checks that scenario's memory plan first, as `run` does (exit 2, naming
/// the estimate and the limit), and `--allow-large` lifts the check. A
/// hostile header (2³¹ fibers, hash recomputed) is refused before anything
/// is allocated.
#[test]
fn commands_that_rebuild_a_logged_model_check_its_memory_first() {
    let dir = tmp("log-resources");
    let run = dir.join("run");
    assert!(small_run(&run, &[]).status.success());
    let log = run.join("events.rlog");
    let html = dir.join("view.html");
    let events = dir.join("events.csv");
    let commands: Vec<Vec<&str>> = vec![
        vec!["replay", s(&log)],
        vec!["replay", s(&log), "--verify"],
        vec!["replay", s(&log), "--avalanche", "1"],
        vec!["view", s(&run), "--out", s(&html)],
        vec!["export", s(&log), "--events", s(&events)],
    ];
    for args in &commands {
        let o = rupture_limited(args, "1k");
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(
            text(&o).contains("limit is 1.0 KiB (RUPTURE_MEMORY_LIMIT=1k)"),
            "{args:?}: {}",
            text(&o)
        );
        let mut allowed = vec!["--allow-large"];
        allowed.extend_from_slice(args);
        let o = rupture_limited(&allowed, "1k");
        assert!(o.status.success(), "{allowed:?}: {}", text(&o));
    }
    assert!(!html.exists() || std::fs::metadata(&html).unwrap().len() > 0);

    let hostile = dir.join("hostile.rlog");
    rewrite(&log, &hostile, |f| {
        if let Frame::Header(h) = f {
            h.scenario_toml = h
                .scenario_toml
                .replace("fibers = 3000", "fibers = 2147483648");
            h.scenario_hash = rupture::kernel::digest::fnv64(h.scenario_toml.as_bytes());
        }
    });
    for args in [
        vec!["replay", s(&hostile)],
        vec!["replay", s(&hostile), "--verify"],
    ] {
        let o = rupture_limited(&args, "4G");
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(text(&o).contains("needs an estimated"), "{}", text(&o));
    }
}

/// `run NAME --out OUT --quiet --set KV...`.
fn run_args<'a>(name: &'a str, out: &'a Path, sets: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec!["run", name, "--out", s(out), "--quiet"];
    for kv in sets {
        args.push("--set");
        args.push(kv);
    }
    args
}

#[test]
fn every_file_a_run_writes_is_a_rupture_file() {
    let dir = tmp("files");
    for (name, sets) in [
        ("lattice_flux_smoke", vec![]),
        ("beam_debond_dynamic", vec!["time.end=0.02"]),
        ("kgd_cohesive_smoke", vec!["drive.end_time=1.0"]),
        ("fbm_local", vec!["fiber_bundle.fibers=500"]),
    ] {
        let out = dir.join(name);
        let args = run_args(name, &out, &sets);
        let o = rupture(&args);
        assert!(o.status.success(), "{name}: {}", text(&o));
        let o = rupture(&["stats", s(&out), "--bootstrap", "10"]);
        assert!(o.status.success(), "{name}: {}", text(&o));
        let o = rupture(&["view", s(&out), "--max-frames", "2"]);
        assert!(o.status.success(), "{name}: {}", text(&o));
        assert!(out.join("view.html").is_file(), "{name}");
        for (events, ticks) in [
            ("events.parquet", "ticks.parquet"),
            ("events.csv", "ticks.csv"),
        ] {
            let (e, t) = (out.join(events), out.join(ticks));
            let o = rupture(&["export", s(&out), "--events", s(&e), "--ticks", s(&t)]);
            assert!(o.status.success(), "{name}: {}", text(&o));
        }
        assert_eq!(unexpected_entry(&out).unwrap(), None, "{name}");
        assert_every_csv_has_units(&out);
        // And so --force replaces it.
        let mut args = args.clone();
        args.push("--force");
        let o = rupture(&args);
        assert!(o.status.success(), "{name}: {}", text(&o));
    }
}

/// Every CSV in `dir` has its `<stem>.columns.json` sidecar, naming the
/// header's columns in order, each with a unit (docs/outputs.md).
fn assert_every_csv_has_units(dir: &Path) {
    let mut csvs = 0;
    for e in std::fs::read_dir(dir).unwrap() {
        let path = e.unwrap().path();
        if path.extension().is_none_or(|x| x != "csv") {
            continue;
        }
        csvs += 1;
        let header = std::fs::read_to_string(&path).unwrap();
        let header = header.lines().next().unwrap_or_default();
        let cols = rupture::output::columns::read_sidecar(&path)
            .unwrap_or_else(|| panic!("{}: no readable sidecar", path.display()));
        let names: Vec<&str> = cols.iter().map(|c| c.0.as_str()).collect();
        assert_eq!(names.join(","), header, "{}", path.display());
        let unknown: Vec<&str> = cols
            .iter()
            .filter(|c| c.1.is_none())
            .map(|c| c.0.as_str())
            .collect();
        assert!(
            unknown.is_empty(),
            "{}: no unit for {unknown:?}",
            path.display()
        );
    }
    assert!(csvs >= 3, "{}: only {csvs} CSV files", dir.display());
}

/// Files of a run directory as bytes, with `summary.json`'s wall time removed.
fn run_outputs(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    snapshot(dir)
        .into_iter()
        .map(|(p, b)| {
            if p == Path::new("summary.json") {
                let mut v: serde_json::Value = serde_json::from_slice(&b).unwrap();
                v.as_object_mut().unwrap().remove("wall_seconds");
                (p, v.to_string().into_bytes())
            } else {
                (p, b)
            }
        })
        .collect()
}

/// What a kill -9 leaves: the log cut at `cut` bytes, no summary, a CSV cut
/// mid-row, and the files written at the end missing.
fn simulate_kill(dir: &Path, cut: usize) {
    let log = dir.join("events.rlog");
    let bytes = std::fs::read(&log).unwrap();
    std::fs::write(&log, &bytes[..cut.min(bytes.len())]).unwrap();
    std::fs::remove_file(dir.join("summary.json")).unwrap();
    let csv = dir.join("avalanches.csv");
    let c = std::fs::read(&csv).unwrap();
    std::fs::write(&csv, &c[..c.len() / 3]).unwrap();
    for f in ["probes.csv", "probes.png", "crack.csv", "profiles.png"] {
        let _ = std::fs::remove_file(dir.join(f));
    }
}

#[test]
fn a_resumed_run_ends_byte_identical_to_an_uninterrupted_one() {
    let dir = tmp("resume-run");
    for (name, sets) in [
        ("fbm_local", vec!["fiber_bundle.fibers=3000"]),
        ("lattice_flux_smoke", vec![]),
        (
            "lattice_flux_dynamic",
            vec!["drive.ticks=4", "lattice.stations=[1.5]"],
        ),
        ("beam_debond_dynamic", vec!["time.end=0.02"]),
    ] {
        let out = dir.join(name);
        let args = run_args(name, &out, &sets);
        let o = rupture(&args);
        assert!(o.status.success(), "{name}: {}", text(&o));
        let whole = run_outputs(&out);
        let n = std::fs::metadata(out.join("events.rlog")).unwrap().len() as usize;
        // Within the header, after it, in the middle, in the last frame, after the end frame.
        for cut in [200, n / 10, n / 2, n - 5, n] {
            simulate_kill(&out, cut);
            let o = rupture(&["run", "--resume", s(&out), "--quiet"]);
            assert!(o.status.success(), "{name}, cut at {cut}: {}", text(&o));
            let resumed = run_outputs(&out);
            let names =
                |v: &[(PathBuf, Vec<u8>)]| v.iter().map(|x| x.0.clone()).collect::<Vec<_>>();
            assert_eq!(names(&resumed), names(&whole), "{name}, cut at {cut}");
            for (a, b) in resumed.iter().zip(&whole) {
                assert!(
                    a.1 == b.1,
                    "{name}, cut at {cut}: {} differs",
                    a.0.display()
                );
            }
        }
        // A finished run is not resumed.
        let o = rupture(&["run", "--resume", s(&out)]);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(text(&o).contains("nothing to resume"), "{}", text(&o));
    }
}

#[test]
fn a_killed_run_resumes_to_the_uninterrupted_outputs() {
    let dir = tmp("kill-resume");
    let out = dir.join("run");
    let args = [
        "run",
        "--out",
        s(&out),
        "--quiet",
        "--set",
        "drive.ticks=12",
        "--set",
        "lattice.reference_twin=false",
    ];
    let o = rupture(&args);
    assert!(o.status.success(), "{}", text(&o));
    let whole = run_outputs(&out);
    let n = std::fs::metadata(out.join("events.rlog")).unwrap().len();
    std::fs::remove_dir_all(&out).unwrap();
    for fraction in [0.3, 0.7] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_rupture"))
            .args(args)
            .env_remove("RUST_LOG")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        wait_for("the run reaches the kill point", || {
            std::fs::metadata(out.join("events.rlog"))
                .is_ok_and(|m| m.len() as f64 > fraction * n as f64)
        });
        child.kill().unwrap();
        child.wait().unwrap();
        assert!(!out.join("summary.json").exists(), "killed before the end");
        let o = rupture(&["run", "--resume", s(&out), "--quiet"]);
        assert!(o.status.success(), "{}", text(&o));
        assert!(
            run_outputs(&out) == whole,
            "killed at {fraction} of the log"
        );
        std::fs::remove_dir_all(&out).unwrap();
    }
    // Nothing there: bad input.
    let o = rupture(&["run", "--resume", s(&out)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
}

/// Group commit (docs/event-log.md): a run killed at any moment leaves a
/// log of whole frames up to its last commit (at most a cut last frame after
/// it), which `run --resume` completes to the uninterrupted outputs. The kill
/// points are log sizes drawn at random (a fixed LCG), on a bundle whose
/// ticks are far shorter than the commit bound, so frames are buffered.
#[test]
fn a_run_killed_at_random_moments_leaves_a_readable_log() {
    let dir = tmp("kill-group-commit");
    let out = dir.join("run");
    let args = [
        "run",
        "fbm_global",
        "--out",
        s(&out),
        "--quiet",
        "--set",
        "fiber_bundle.fibers=300000",
    ];
    let o = rupture(&args);
    assert!(o.status.success(), "{}", text(&o));
    let whole = run_outputs(&out);
    let n = std::fs::metadata(out.join("events.rlog")).unwrap().len();
    std::fs::remove_dir_all(&out).unwrap();
    let mut lcg = 0x2545_f491_4f6c_dd1du64;
    for _ in 0..3 {
        lcg = lcg
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let fraction = 0.05 + 0.9 * (lcg >> 11) as f64 / (1u64 << 53) as f64;
        let mut child = Command::new(env!("CARGO_BIN_EXE_rupture"))
            .args(args)
            .env_remove("RUST_LOG")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        wait_for("the run reaches the kill point", || {
            std::fs::metadata(out.join("events.rlog"))
                .is_ok_and(|m| m.len() as f64 > fraction * n as f64)
        });
        child.kill().unwrap();
        child.wait().unwrap();
        let killed = out.join("summary.json").exists();
        let c = read_log(&out.join("events.rlog")).unwrap();
        if let Some(d) = &c.damage {
            assert!(
                d.what.starts_with("truncated"),
                "killed at {fraction:.3}: only the last frame may be cut ({d})"
            );
        }
        assert!(!c.ticks.is_empty(), "killed at {fraction:.3}: no tick");
        if !killed {
            let o = rupture(&["run", "--resume", s(&out), "--quiet"]);
            assert!(o.status.success(), "{}", text(&o));
        }
        assert!(
            run_outputs(&out) == whole,
            "killed at {fraction:.3} of the log"
        );
        std::fs::remove_dir_all(&out).unwrap();
    }
}
