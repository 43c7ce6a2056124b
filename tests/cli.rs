//! The `rupture` binary: the default run, replay, stats and every bad input.

use std::path::{Path, PathBuf};

#[path = "common/binary.rs"]
mod binary;
use binary::{Scratch, rupture, text};

fn tmp(tag: &str) -> Scratch {
    Scratch::new("cli", tag)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Run a small local bundle into `dir/run` and return the run directory.
fn small_run(dir: &Path) -> PathBuf {
    let out = dir.join("run");
    let o = rupture(&[
        "run",
        "fbm_local",
        "--out",
        s(&out),
        "--set",
        "fiber_bundle.fibers=3000",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    out
}

#[test]
fn default_run_writes_every_output_and_refuses_to_overwrite() {
    let dir = tmp("default");
    let out = dir.join("run");
    // The default scenario (the paper's 64 × 64 flux case), shortened to 3 ticks.
    let o = rupture(&["run", "--out", s(&out), "--quiet", "--set", "drive.ticks=3"]);
    assert!(o.status.success(), "{}", text(&o));
    for f in [
        "events.rlog",
        "scenario.toml",
        "avalanches.csv",
        "summary.json",
        "probes.csv",
        "probes.png",
        "fields/stations.pvd",
        "fields/station_000.vtu",
        "maps/E_000.png",
        "maps/stress_000.png",
    ] {
        assert!(out.join(f).is_file(), "missing {f}");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for key in [
        "scenario",
        "solver",
        "seed",
        "ticks",
        "avalanches",
        "events",
        "wall_seconds",
        "status",
    ] {
        assert!(summary.get(key).is_some(), "summary.json lacks {key}");
    }
    assert_eq!(summary["scenario"], "lattice_flux_dynamic");
    assert_eq!(summary["solver"], "lattice");
    assert_eq!(summary["status"], "completed");
    assert_eq!(summary["ticks"], 3);
    let csv = std::fs::read_to_string(out.join("avalanches.csv")).unwrap();
    assert!(csv.starts_with("avalanche,tick,time,load,size,iterations"));
    assert_eq!(
        csv.lines().count() as u64 - 1,
        summary["avalanches"].as_u64().unwrap()
    );
    let probes = std::fs::read_to_string(out.join("probes.csv")).unwrap();
    assert!(probes.starts_with("tick,time,load,p_centre") && probes.contains("ref_p_centre"));
    assert_eq!(probes.lines().count(), 4, "a header and one row per tick");
    let resolved = std::fs::read_to_string(out.join("scenario.toml")).unwrap();
    assert!(
        resolved.contains("max_iterations"),
        "defaults are filled in:\n{resolved}"
    );

    // The directory exists now: refused without --force, nothing touched.
    let before = std::fs::read(out.join("events.rlog")).unwrap();
    let o = rupture(&["run", "--out", s(&out), "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("exists") && text(&o).contains("--force"),
        "{}",
        text(&o)
    );
    assert_eq!(std::fs::read(out.join("events.rlog")).unwrap(), before);

    // --force replaces it.
    let o = rupture(&[
        "run",
        "fbm_global",
        "--out",
        s(&out),
        "--quiet",
        "--force",
        "--set",
        "fiber_bundle.fibers=100",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(std::fs::read(out.join("events.rlog")).unwrap().len() < before.len());

    // --force on a directory that is not a run directory is refused.
    let other = dir.join("precious");
    std::fs::create_dir_all(&other).unwrap();
    std::fs::write(other.join("notes.txt"), "keep me").unwrap();
    let o = rupture(&["run", "fbm_local", "--out", s(&other), "--force", "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(other.join("notes.txt").exists());
}

fn bad_scenario(tag: &str, body: &str) -> (String, PathBuf) {
    let dir = tmp(tag);
    let file = dir.join(format!("{tag}.toml"));
    std::fs::write(&file, body).unwrap();
    let o = rupture(&["validate", s(&file)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let o2 = rupture(&["run", s(&file), "--out", s(&dir.join("out")), "--quiet"]);
    assert_eq!(o2.status.code(), Some(2), "{}", text(&o2));
    assert!(
        !dir.join("out").exists(),
        "nothing is written for a bad scenario"
    );
    (text(&o), file)
}

const GOOD: &str = r#"
[scenario]
name = "t"
solver = "fiber_bundle"
seed = 1

[fiber_bundle]
fibers = 100
threshold = { distribution = "uniform", min = 0.0, max = 1.0 }

[drive]
mode = "quasistatic-extremal"
"#;

#[test]
fn bad_scenarios_get_clear_messages_and_status_2() {
    let (m, f) = bad_scenario(
        "unknown",
        &GOOD.replace("fibers = 100", "fibers = 100\nfibres = 3"),
    );
    assert!(
        m.contains(s(&f)) && m.contains("line 9") && m.contains("unknown field `fibres`"),
        "{m}"
    );
    assert!(m.contains("`load_sharing`"), "lists the valid keys: {m}");

    let (m, _) = bad_scenario("type", &GOOD.replace("fibers = 100", "fibers = \"many\""));
    assert!(m.contains("invalid type") && m.contains("line 8"), "{m}");

    let (m, _) = bad_scenario("negative", &GOOD.replace("fibers = 100", "fibers = -5"));
    assert!(m.contains("line 8") && m.contains("-5"), "{m}");

    let (m, _) = bad_scenario("zero", &GOOD.replace("fibers = 100", "fibers = 0"));
    assert!(m.contains("fiber_bundle.fibers must be between 1"), "{m}");

    let (m, _) = bad_scenario("nan", &GOOD.replace("max = 1.0", "max = nan"));
    assert!(
        m.contains("fiber_bundle.threshold.max must be finite"),
        "{m}"
    );

    let (m, _) = bad_scenario(
        "order",
        &GOOD.replace("min = 0.0, max = 1.0", "min = 2.0, max = 1.0"),
    );
    assert!(m.contains("must be greater than"), "{m}");

    let (m, _) = bad_scenario(
        "shape",
        &GOOD.replace(
            "{ distribution = \"uniform\", min = 0.0, max = 1.0 }",
            "{ distribution = \"weibull\", shape = -2.0, scale = 1.0 }",
        ),
    );
    assert!(
        m.contains("fiber_bundle.threshold.shape must be > 0"),
        "{m}"
    );

    let (m, _) = bad_scenario("mode", &GOOD.replace("quasistatic-extremal", "fast"));
    assert!(
        m.contains("unknown variant `fast`") && m.contains("schedule"),
        "{m}"
    );

    let (m, _) = bad_scenario(
        "sched",
        &GOOD.replace(
            "mode = \"quasistatic-extremal\"",
            "mode = \"schedule\"\nincrement = 0.001",
        ),
    );
    assert!(m.contains("drive.ticks or drive.end_time"), "{m}");

    let (m, _) = bad_scenario(
        "solver",
        &GOOD.replace("solver = \"fiber_bundle\"", "solver = \"lattice2\""),
    );
    assert!(m.contains("unknown variant `lattice2`"), "{m}");

    let (m, _) = bad_scenario(
        "section",
        &GOOD.replace("[fiber_bundle]\nfibers = 100\n", "[other]\n"),
    );
    assert!(m.contains("unknown field `other`"), "{m}");
}

/// A small quasi-static lattice flux case; `{modulus}`, `{conductivity}`, `{flux}` and `{p}` are filled in.
const LATTICE: &str = r#"
[scenario]
name = "u"
solver = "lattice"
seed = 3

[lattice]
nx = 8
ny = 8
modulus = {modulus}
conductivity = {conductivity}
sources = [{ kind = "flux", value = {flux} }]
boundary.top = { p = {p} }

[drive]
mode = "schedule"
initial = 1.0
increment = 0.0
dt = 1.0
ticks = 40
"#;

fn lattice(modulus: &str, conductivity: &str, flux: &str, p: &str) -> String {
    LATTICE
        .replace("{modulus}", modulus)
        .replace("{conductivity}", conductivity)
        .replace("{flux}", flux)
        .replace("{p}", p)
}

#[test]
fn wrong_units_get_clear_messages_and_status_2() {
    let good = ("100", "1e-3", "3e-2", "\"drained\"");
    let (m, f) = bad_scenario("unit_dim", &lattice("\"100 kg\"", good.1, good.2, good.3));
    assert!(
        m.contains(s(&f))
            && m.contains("line 10")
            && m.contains("`kg` is a mass, not a stress")
            && m.contains("a number in MPa (mm, N, MPa, s) or a string such as \"1 MPa\""),
        "{m}"
    );
    let (m, _) = bad_scenario("unit_name", &lattice("\"0.1 GPA\"", good.1, good.2, good.3));
    assert!(
        m.contains("line 10") && m.contains("unknown unit `GPA`") && m.contains("GPa"),
        "{m}"
    );
    let (m, _) = bad_scenario(
        "unit_flux",
        &lattice(good.0, good.1, "\"3e-2 mm^2/s\"", good.3),
    );
    assert!(
        m.contains("is a flux per unit thickness, not a volume flux") && m.contains("mm^3/s"),
        "{m}"
    );
    let (m, _) = bad_scenario("unit_none", &lattice(good.0, "\"1e-3\"", good.2, good.3));
    assert!(
        m.contains("line 11") && m.contains("has no unit") && m.contains("mm^4/(N*s)"),
        "{m}"
    );
    let (m, _) = bad_scenario("unit_p", &lattice(good.0, good.1, good.2, "\"drainned\""));
    assert!(
        m.contains("unknown pressure condition \"drainned\"") && m.contains("\"impervious\""),
        "{m}"
    );
    let (m, _) = bad_scenario("unit_p2", &lattice(good.0, good.1, good.2, "\"1 m\""));
    assert!(m.contains("`m` is a length, not a stress"), "{m}");
    // A unit on the command line, and a negative value given with a unit.
    let o = rupture(&[
        "validate",
        "lattice_flux_smoke",
        "--set",
        "lattice.modulus=100 kg",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("`kg` is a mass"), "{}", text(&o));
    let o = rupture(&[
        "validate",
        "lattice_flux_smoke",
        "--set",
        "lattice.modulus=-0.1 GPa",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("lattice.modulus must be a finite number > 0 (got -100)"),
        "{}",
        text(&o)
    );
}

#[test]
fn a_scenario_written_with_units_runs_bit_for_bit_like_plain_numbers() {
    let dir = tmp("units_run");
    let mut logs = Vec::new();
    for (tag, body) in [
        ("plain", lattice("100", "1e-3", "3e-2", "0.001")),
        (
            "units",
            lattice(
                "\"1e8 Pa\"",
                "\"1e-15 m^2/(Pa*s)\"",
                "\"3e-11 m^3/s\"",
                "\"1 kPa\"",
            ),
        ),
    ] {
        let file = dir.join(format!("{tag}.toml"));
        std::fs::write(&file, body).unwrap();
        let out = dir.join(tag);
        let o = rupture(&["run", s(&file), "--out", s(&out), "--quiet"]);
        assert!(o.status.success(), "{}", text(&o));
        logs.push((
            std::fs::read(out.join("events.rlog")).unwrap(),
            std::fs::read_to_string(out.join("scenario.toml")).unwrap(),
        ));
    }
    assert!(logs[0].1.contains("modulus = 100.0"), "{}", logs[0].1);
    assert_eq!(logs[0].1, logs[1].1, "the resolved scenarios are the same");
    assert!(logs[0].0.len() > 1000, "the run logged its cascade");
    assert!(logs[0].0 == logs[1].0, "the event logs are byte-identical");
}

#[test]
fn unknown_builtins_unreadable_files_and_bad_flags() {
    let o = rupture(&["run", "no_such_scenario", "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("built-ins are: ") && text(&o).contains("fbm_global, "),
        "{}",
        text(&o)
    );

    let o = rupture(&["validate", "/nonexistent/x.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("/nonexistent/x.toml: cannot read the file"),
        "{}",
        text(&o)
    );

    let o = rupture(&["validate", "fbm_global", "--set", "fiber_bundle.fibers"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("expected key.path=value"), "{}", text(&o));

    let o = rupture(&["validate", "fbm_global", "--set", "fiber_bundle.fibers=-3"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("--set"), "{}", text(&o));

    let o = rupture(&["--log", "loud[", "scenarios"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("--log"), "{}", text(&o));

    let o = rupture(&["replay", "/nonexistent/events.rlog"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("cannot read the log"), "{}", text(&o));
}

#[test]
fn scenarios_and_validate() {
    let o = rupture(&["scenarios"]);
    assert!(o.status.success());
    let t = text(&o);
    for name in ["fbm_global", "fbm_local", "fbm_weibull", "fbm_schedule"] {
        assert!(t.contains(name), "{t}");
    }
    assert!(t.contains("(default)"));
    let o = rupture(&["validate", "fbm_schedule"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("increment = 1e-5") || text(&o).contains("increment = 0.00001"),
        "{}",
        text(&o)
    );
}

#[test]
fn replay_verify_and_trace_one_avalanche() {
    let dir = tmp("replay");
    let run = small_run(&dir);
    let log = run.join("events.rlog");

    let o = rupture(&["replay", s(&log)]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("equals the digest logged at the end of the run"),
        "{}",
        text(&o)
    );

    let o = rupture(&["replay", s(&run), "--verify"]);
    assert!(o.status.success(), "{}", text(&o));
    let events = {
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap())
                .unwrap();
        v["events"].as_u64().unwrap()
    };
    assert!(
        text(&o).contains(&format!("identical: {events} events")),
        "{}",
        text(&o)
    );

    // Avalanche 5 at TRACE level: every event printed and checked.
    let o = rupture(&["replay", s(&log), "--avalanche", "5", "--trace"]);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("avalanche 5: tick") && t.contains("live re-run identical"),
        "{t}"
    );
    assert!(
        t.contains("= log") && t.contains("rupture"),
        "TRACE events are printed: {t}"
    );

    let o = rupture(&["replay", s(&log), "--avalanche", "999999"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("does not exist"), "{}", text(&o));

    // A truncated log: read up to the last good frame, with the byte offset.
    let bytes = std::fs::read(&log).unwrap();
    let cut = dir.join("cut.rlog");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let o = rupture(&["replay", s(&cut)]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "a damaged log replays its readable part and exits 1: {}",
        text(&o)
    );
    assert!(
        text(&o).contains("byte offset") && text(&o).contains("truncated"),
        "{}",
        text(&o)
    );
    let o = rupture(&["replay", s(&cut), "--verify"]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "a prefix is not a full verification"
    );
    assert!(
        text(&o).contains("identical up to the end of the readable log"),
        "{}",
        text(&o)
    );

    // A flipped byte in a tick frame.
    let mut flipped = bytes.clone();
    let at = bytes.len() / 2;
    flipped[at] ^= 0x40;
    let bad = dir.join("flipped.rlog");
    std::fs::write(&bad, &flipped).unwrap();
    let o = rupture(&["replay", s(&bad)]);
    assert!(text(&o).contains("byte offset"), "{}", text(&o));

    // Not a log at all.
    let o = rupture(&["replay", s(&run.join("scenario.toml"))]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("not a rupture event log"), "{}", text(&o));
}

#[test]
fn stats_writes_json_and_figure() {
    let dir = tmp("stats");
    let o = rupture(&[
        "run",
        "fbm_global",
        "--out",
        s(&dir.join("run")),
        "--set",
        "fiber_bundle.fibers=100000",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let o = rupture(&["stats", s(&dir.join("run")), "--bootstrap", "100"]);
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("run/stats.json")).unwrap())
            .unwrap();
    let alpha = v["sizes"]["fit"]["alpha"].as_f64().unwrap();
    // The bootstrap and the likelihood-ratio tests come with the fit.
    assert!(v["sizes"]["goodness_of_fit"]["p_value"].as_f64().is_some());
    assert_eq!(v["sizes"]["alternatives"].as_array().map(Vec::len), Some(2));
    assert!(v["durations"]["summary"]["count"].as_u64().unwrap() > 0);
    // Hemmer–Hansen: D(s) ∝ s^(−5/2) (1 + O(s^(−1/2))), so a fit that starts
    // at small s measures an effective exponent a little above 5/2 (2.72
    // for 10⁶ fibers from s_min = 1); it must lie between 5/2 and 3.
    assert!((2.45..3.0).contains(&alpha), "alpha = {alpha}");
    assert!(
        v["reference"]["points"]
            .as_array()
            .is_some_and(|p| p.len() > 5)
    );
    let png = std::fs::read(dir.join("run/size_distribution.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
}

#[test]
fn json_logs_carry_avalanche_spans_with_simulation_time() {
    let dir = tmp("json");
    let json = dir.join("log.jsonl");
    let o = rupture(&[
        "--log",
        "debug",
        "--log-json",
        s(&json),
        "run",
        "fbm_local",
        "--out",
        s(&dir.join("run")),
        "--set",
        "fiber_bundle.fibers=50",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let lines = std::fs::read_to_string(&json).unwrap();
    let first = lines
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .find(|v| v["span"]["name"] == "avalanche")
        .expect("an avalanche span is logged");
    assert!(
        first["span"]["time"].is_number() && first["span"]["tick"].is_number(),
        "{first}"
    );
}

#[test]
fn plot_crack_overlays_beam_runs() {
    let dir = tmp("plot");
    for n in ["low", "high"] {
        let o = rupture(&[
            "run",
            &format!("beam_fig19_{n}"),
            "--out",
            s(&dir.join(n)),
            "--set",
            "time.end=0.012",
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", text(&o));
        assert!(dir.join(n).join("crack_length.png").is_file());
    }
    let out = dir.join("overlay.png");
    let o = rupture(&[
        "plot",
        "crack",
        s(&dir.join("low")),
        s(&dir.join("high")),
        "--out",
        s(&out),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(&std::fs::read(&out).unwrap()[..4], b"\x89PNG");
    // A directory without crack.csv is bad input.
    let o = rupture(&["plot", "crack", s(&dir)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
}

#[test]
fn bench_lattice_reports_its_json_and_checks_its_arguments() {
    // A tiny lattice: this checks what the benchmark reports, not how fast
    // anything is (timings are never asserted).
    let o = rupture(&[
        "bench", "lattice", "--size", "4", "--ticks", "3", "--repeat", "2",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    let last = out.lines().last().unwrap_or_default();
    let v: serde_json::Value = serde_json::from_str(last).unwrap_or_else(|e| panic!("{e}: {out}"));
    assert_eq!(v["size"], 4);
    assert_eq!(v["repeat"], 2);
    assert_eq!(
        v["same_events"], true,
        "incremental and refactor ruptured the same trusses"
    );
    assert!(
        v["iterations"].as_u64().unwrap() >= 3,
        "one solve per tick at least"
    );
    // Runs of a few ms are too short for the CPU counters: null, not a zero.
    assert!(v["cpu_speedup"].is_null(), "{last}");
    for k in [
        "iteration_ms_incremental",
        "iteration_ms_refactor",
        "solve_ms",
        "own_solve_ms",
        "iteration_over_own_solve",
        "speedup",
    ] {
        let x = v[k].as_f64().unwrap_or(f64::NAN);
        assert!(x.is_finite() && x > 0.0, "{k} = {x}");
    }
    // One paired ratio per repetition, each positive and finite.
    let paired = v["iteration_over_solve_paired"].as_array().expect(last);
    assert_eq!(paired.len(), 2, "{last}");
    assert!(
        paired
            .iter()
            .all(|r| r.as_f64().is_some_and(|x| x.is_finite() && x > 0.0)),
        "{last}"
    );
    // The solver's own profile: one solve per iteration, and counts that add up.
    let p = &v["profile_incremental"];
    assert_eq!(p["solves"], v["iterations"], "{last}");
    let count = |k: &str| p[k].as_u64().unwrap_or_else(|| panic!("{k}: {last}"));
    assert!(count("low_rank_solves") <= count("solves"), "{last}");
    assert!(count("certified") <= count("low_rank_solves"), "{last}");
    let bound = p["certified_bound_max"].as_f64().unwrap_or(f64::NAN);
    assert!((0.0..=1e-10).contains(&bound), "{last}");
    assert_eq!(count("fallbacks"), 0, "{last}");
    let seconds: f64 = ["refactor_s", "columns_s", "backward_s", "check_s"]
        .iter()
        .map(|k| p[*k].as_f64().unwrap_or(f64::NAN))
        .sum();
    assert!(seconds.is_finite() && seconds > 0.0, "{last}");
    assert!(
        out.contains("outside the linear solver"),
        "the phase table is printed: {out}"
    );
    // Without the baseline: no refactor timings, and nothing to compare events with.
    let o = rupture(&[
        "bench",
        "lattice",
        "--size",
        "4",
        "--ticks",
        "2",
        "--no-baseline",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    let last = out.lines().last().unwrap_or_default();
    let v: serde_json::Value = serde_json::from_str(last).unwrap_or_else(|e| panic!("{e}: {out}"));
    for k in ["iteration_ms_refactor", "speedup", "same_events"] {
        assert!(v[k].is_null(), "{k}: {last}");
    }
    assert!(
        v["iteration_ms_incremental"]
            .as_f64()
            .is_some_and(|x| x > 0.0),
        "{last}"
    );
    assert_eq!(
        v["profile_incremental"]["solves"], v["iterations"],
        "{last}"
    );
    let o = rupture(&["bench", "lattice", "--size", "4", "--repeat", "0"]);
    assert!(!o.status.success());
    assert!(text(&o).contains("--repeat"), "{}", text(&o));
}

/// Issue 20 item 6: every realization seed an ensemble writes (most are ≥ 2⁶³,
/// beyond a TOML integer) reproduces its realization through `run --seed`,
/// `--set scenario.seed=` and the realization's own `scenario.toml`.
#[test]
fn every_realization_seed_round_trips_through_run() {
    let dir = tmp("seeds");
    let ens = dir.join("ens");
    let o = rupture(&[
        "ensemble",
        "fbm_local",
        "--realizations",
        "6",
        "--set",
        "fiber_bundle.fibers=2000",
        "--out",
        s(&ens),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let spec: serde_json::Value =
        serde_json::from_slice(&std::fs::read(ens.join("ensemble.json")).unwrap()).unwrap();
    let members = spec["members"]
        .as_array()
        .expect("members in ensemble.json");
    assert_eq!(members.len(), 6);
    let mut large = 0;
    for (i, m) in members.iter().enumerate() {
        let seed = m["seed"].as_u64().expect("a u64 seed").to_string();
        large += usize::from(seed.parse::<u64>().unwrap() > i64::MAX as u64);
        let rdir = ens.join(format!("r{i:05}"));
        let logged = std::fs::read(rdir.join("events.rlog")).unwrap();
        let by_seed = dir.join(format!("seed{i}"));
        let by_set = dir.join(format!("set{i}"));
        let by_file = dir.join(format!("file{i}"));
        let resolved = rdir.join("scenario.toml");
        let set_seed = format!("scenario.seed={seed}");
        let runs: [Vec<&str>; 3] = [
            vec![
                "run",
                "fbm_local",
                "--set",
                "fiber_bundle.fibers=2000",
                "--seed",
                &seed,
                "--out",
                s(&by_seed),
            ],
            vec![
                "run",
                "fbm_local",
                "--set",
                "fiber_bundle.fibers=2000",
                "--set",
                &set_seed,
                "--out",
                s(&by_set),
            ],
            vec!["run", s(&resolved), "--out", s(&by_file)],
        ];
        for (args, out) in runs.iter().zip([&by_seed, &by_set, &by_file]) {
            let mut args = args.clone();
            args.push("--quiet");
            let o = rupture(&args);
            assert!(o.status.success(), "seed {seed}, {args:?}: {}", text(&o));
            assert!(
                std::fs::read(out.join("events.rlog")).unwrap() == logged,
                "realization {i} (seed {seed}): {args:?} gives another events.rlog"
            );
        }
    }
    assert!(large > 0, "the test covers seeds ≥ 2^63");
}

/// `rupture ARGS` with `RUPTURE_MEMORY_LIMIT` set.
fn rupture_limited(limit: &str, args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_rupture"))
        .args(args)
        .env_remove("RUST_LOG")
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("SLURM_ARRAY_TASK_COUNT")
        .env("RUPTURE_MEMORY_LIMIT", limit)
        .output()
        .expect("the rupture binary runs")
}

/// Issue 20 item 7: a unit nested 30 000 parentheses deep used to overflow the stack (abort, 134).
#[test]
fn deeply_nested_units_are_refused_not_a_stack_overflow() {
    let dir = tmp("deepunit");
    let file = dir.join("deep.toml");
    let unit = format!("1 {}mm{}", "(".repeat(30_000), ")".repeat(30_000));
    let body = builtin_text("lattice_flux_smoke")
        .replace("nx = 8\n", &format!("nx = 8\ncell_size = \"{unit}\"\n"));
    std::fs::write(&file, body).unwrap();
    let o = rupture(&["validate", s(&file)]);
    let m = text(&o);
    assert_eq!(o.status.code(), Some(2), "{m}");
    assert!(
        m.contains(s(&file)) && m.contains("cell_size"),
        "names the file and key: {m}"
    );
    assert!(m.contains("at most 200 bytes"), "names the limit: {m}");
    assert!(m.len() < 2000, "the message is cut: {} bytes", m.len());
    let nested = format!("lattice.cell_size=1 {}mm{}", "(".repeat(9), ")".repeat(9));
    let o = rupture(&["validate", "lattice_flux_smoke", "--set", &nested]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("nested more than 8 deep"), "{}", text(&o));
}

/// The text of a built-in scenario file.
fn builtin_text(name: &str) -> String {
    std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenarios")
            .join(format!("{name}.toml")),
    )
    .unwrap()
}

/// Issue 20 item 8: sizes that cannot fit, and tick counts that never end, are refused before anything is built.
#[test]
fn scenarios_too_large_or_too_long_are_refused_up_front() {
    let dir = tmp("large");
    let out = dir.join("out");
    let large: [(&str, &[&str]); 4] = [
        ("fbm_global", &["fiber_bundle.fibers=2147483648"]),
        ("lattice_flux_smoke", &["lattice.nx=512", "lattice.ny=512"]),
        (
            "lattice_flux_smoke",
            &["lattice.nx=2048", "lattice.ny=2048"],
        ),
        (
            "fem_dynamic_hydraulic",
            &[
                "cohesive.mesh.x.fine_size=0.001",
                "cohesive.mesh.y.fine_size=0.00005",
            ],
        ),
    ];
    for (name, sets) in large {
        let mut args = vec!["run", name, "--out", s(&out), "--quiet"];
        for set in sets {
            args.extend(["--set", set]);
        }
        let o = rupture_limited("4G", &args);
        let m = text(&o);
        assert_eq!(o.status.code(), Some(2), "{name} {sets:?}: {m}");
        assert!(
            m.contains("needs an estimated")
                && m.contains("limit is 4.0 GiB (RUPTURE_MEMORY_LIMIT=4G)")
                && m.contains("--allow-large"),
            "{m}"
        );
        assert!(!out.exists(), "nothing is written");
        // validate reports the same; --allow-large lets it through.
        args[0] = "validate";
        args.retain(|a| !["--out", s(&out), "--quiet"].contains(a));
        assert_eq!(rupture_limited("4G", &args).status.code(), Some(2));
        args.extend(["--allow-large", "--allow-long"]); // 2³¹ fibers also plan 2³¹ ticks
        let o = rupture_limited("4G", &args);
        assert!(o.status.success(), "{}", text(&o));
    }
    // The same check guards ensembles (realizations at once) and figures.
    let o = rupture_limited(
        "4G",
        &[
            "ensemble",
            "lattice_flux_smoke",
            "--realizations",
            "2",
            "--set",
            "lattice.nx=512",
            "--set",
            "lattice.ny=512",
            "--out",
            s(&out),
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("needs an estimated"), "{}", text(&o));
    let o = rupture_limited(
        "100M",
        &[
            "ensemble",
            "lattice_flux_dynamic",
            "--realizations",
            "4",
            "--jobs",
            "2",
            "--out",
            s(&out),
        ],
    );
    assert!(text(&o).contains("× 2 runs at once"), "{}", text(&o));
    let o = rupture_limited(
        "4G",
        &[
            "figure",
            "injection-rate",
            "--realizations",
            "1",
            "--set",
            "lattice.nx=512",
            "--set",
            "lattice.ny=512",
            "--out",
            s(&out),
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(!out.exists(), "nothing is written");
    let o = rupture_limited("lots", &["validate", "fbm_local"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("RUPTURE_MEMORY_LIMIT=\"lots\" is not a size"),
        "{}",
        text(&o)
    );

    let long: [(&str, &str, &str); 4] = [
        (
            "kgd_cohesive_smoke",
            "drive.dt=1e-300",
            "drive.end_time / drive.dt",
        ),
        (
            "kgd_cohesive_smoke",
            "drive.end_time=1e300",
            "drive.end_time / drive.dt",
        ),
        (
            "lattice_flux_smoke",
            "drive.ticks=9223372036854775807",
            "plans 9223372036854775807 drive ticks",
        ),
        ("beam_fig19_mid", "time.dt=1e-13", "time.end / time.dt"),
    ];
    for (name, set, why) in long {
        let o = rupture(&["run", name, "--set", set, "--out", s(&out), "--quiet"]);
        let m = text(&o);
        assert_eq!(o.status.code(), Some(2), "{name} {set}: {m}");
        assert!(
            m.contains(why) && m.contains("100000000") && m.contains("--allow-long"),
            "{m}"
        );
        let o = rupture(&["validate", name, "--set", set, "--allow-long"]);
        assert!(o.status.success(), "{}", text(&o));
    }
    // Uniform 0.2 m elements turn the 240 m × 160 m KGD mesh into a million
    // elements (1200×800; the notch, 0.4 m, on a corner): refused under 4 GB.
    let o = rupture_limited(
        "4G",
        &[
            "validate",
            "kgd_cohesive",
            "--set",
            "cohesive.mesh.x.growth=1.0",
            "--set",
            "cohesive.mesh.y.growth=1.0",
            "--set",
            "cohesive.mesh.x.fine_size=0.2",
            "--set",
            "cohesive.mesh.y.fine_size=0.2",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("1200×800 elements"), "{}", text(&o));
    // validate prints the plan.
    let o = rupture(&["validate", "lattice_flux_smoke"]);
    assert!(
        text(&o).contains("planned ticks: 60 (drive.ticks)"),
        "{}",
        text(&o)
    );

    // stats --bootstrap 1e11 would need 1.6 TB.
    let run = small_run(&dir);
    let o = rupture(&["stats", s(&run), "--bootstrap", "100000000000"]);
    let m = text(&o);
    assert_eq!(o.status.code(), Some(2), "{m}");
    assert!(m.contains("--bootstrap 100000000000"), "{m}");
}

/// Issue 20 item 9: `--jobs 100000` used to hang starting threads.
#[test]
fn absurd_job_counts_are_refused() {
    let dir = tmp("jobs");
    let run = small_run(&dir);
    let (e, f) = (dir.join("e"), dir.join("f"));
    let cases: [Vec<&str>; 4] = [
        vec!["stats", s(&run), "--jobs", "100000", "--bootstrap", "10"],
        vec![
            "ensemble",
            "fbm_local",
            "--realizations",
            "2",
            "--jobs",
            "100000",
            "--out",
            s(&e),
        ],
        vec![
            "figure",
            "injection-rate",
            "--jobs",
            "100000",
            "--out",
            s(&f),
        ],
        vec![
            "bench",
            "ensemble",
            "--scenario",
            "fbm_local",
            "--jobs",
            "100000",
        ],
    ];
    for args in cases {
        let o = rupture(&args);
        let m = text(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {m}");
        assert!(m.contains("--jobs 100000") && m.contains("256"), "{m}");
    }
    assert!(!dir.join("e").exists() && !dir.join("f").exists());
    let o = rupture(&["stats", s(&run), "--jobs", "3", "--bootstrap", "10"]);
    assert!(o.status.success(), "{}", text(&o));
}

/// Issue 20 item 10: nonsense values are refused with the key and the valid
/// range, and messages quote at most an excerpt of a 100 KB line.
#[test]
fn nonsense_values_are_refused_and_messages_are_cut() {
    let cases: [(&str, &str, &str); 9] = [
        (
            "lattice_flux_smoke",
            "lattice.beta1=inf",
            "lattice.beta1 must lie in [0.5, 1]",
        ),
        (
            "lattice_flux_smoke",
            "lattice.beta1=-1",
            "lattice.beta1 must lie in [0.5, 1]",
        ),
        (
            "lattice_flux_dynamic",
            "lattice.beta2=0.55",
            "lattice.beta2 must lie in [beta1 = 0.6, 2]",
        ),
        (
            "beam_fig19_mid",
            "beam.beta2=1e300",
            "beam.beta2 must lie in [beta1 = 0.6, 2]",
        ),
        (
            "fem_dynamic_hydraulic_smoke",
            "cohesive.beta1=nan",
            "cohesive.beta1 must lie in",
        ),
        (
            "lattice_flux_smoke",
            "lattice.cell_size=1e-300",
            "lattice.cell_size",
        ),
        (
            "beam_fig19_mid",
            "beam.load.q_max=-0.0",
            "beam.load.q_max must be a finite number > 0 (got -0)",
        ),
        (
            "lattice_flux_smoke",
            "lattice.modulus=1e300",
            "lattice.modulus = 1e300 is outside",
        ),
        (
            "lattice_flux_smoke",
            "lattice.sources=[{ kind = \"flux\", value = inf }]",
            "lattice.sources[0].value must be finite",
        ),
    ];
    for (name, set, want) in cases {
        let o = rupture(&["validate", name, "--set", set]);
        let m = text(&o);
        assert_eq!(o.status.code(), Some(2), "{name} --set {set}: {m}");
        assert!(m.contains(want), "{name} --set {set}: {m}");
    }
    // A 100 KB offending line is shown as an excerpt with its column and byte offset.
    let dir = tmp("longline");
    let file = dir.join("long.toml");
    let huge = "a".repeat(100_000);
    std::fs::write(
        &file,
        GOOD.replace("fibers = 100", &format!("fibers = \"{huge}\"")),
    )
    .unwrap();
    let o = rupture(&["validate", s(&file)]);
    let m = text(&o);
    assert_eq!(o.status.code(), Some(2), "{}", &m[..m.len().min(2000)]);
    assert!(
        m.len() < 1500,
        "cut: {} bytes: {}",
        m.len(),
        &m[..m.len().min(3000)]
    );
    assert!(
        m.contains("line 8, column 10 (byte offset") && m.contains("…"),
        "{}",
        &m[..m.len().min(3000)]
    );
    assert!(m.contains("(100000 bytes)"), "{}", &m[..m.len().min(3000)]);
    let set = format!("fiber_bundle.fibers=\"{huge}\"");
    let o = rupture(&["validate", "fbm_global", "--set", &set]);
    let m = text(&o);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        m.len() < 1500 && m.contains("fiber_bundle.fibers"),
        "{}",
        &m[..m.len().min(3000)]
    );
}

/// `drive.dt` and `drive.end_time` take units like every other time key; a
/// run with `dt = "1000 ms"` logs exactly what `dt = 1.0` logs (the
/// conversion between powers of ten is exact), a wrong unit or a key of the
/// other drive mode is refused naming `drive.<key>`.
#[test]
fn drive_times_take_units_and_errors_name_the_drive_key() {
    let dir = tmp("drive-units");
    let runs: Vec<PathBuf> = ["drive.dt=1.0", "drive.dt=\"1000 ms\""]
        .iter()
        .enumerate()
        .map(|(k, set)| {
            let out = dir.join(format!("r{k}"));
            let o = rupture(&[
                "run",
                "fbm_schedule",
                "--out",
                s(&out),
                "--quiet",
                "--set",
                "drive.ticks=50",
                "--set",
                set,
            ]);
            assert!(o.status.success(), "{set}: {}", text(&o));
            out
        })
        .collect();
    let logs: Vec<Vec<u8>> = runs
        .iter()
        .map(|r| std::fs::read(r.join("events.rlog")).unwrap())
        .collect();
    assert_eq!(
        logs[0], logs[1],
        "dt = \"1000 ms\" must log exactly what dt = 1.0 logs"
    );

    let o = rupture(&[
        "validate",
        "fbm_schedule",
        "--set",
        "drive.end_time=\"2 min\"",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("end_time = 120.0"), "{}", text(&o));

    for (set, key) in [
        ("drive.dt=\"1 kg\"", "in `drive.dt`"),
        ("drive.end_time=\"soon\"", "in `drive.end_time`"),
        (
            "drive.max_ticks=3",
            "drive.max_ticks is not a key of drive.mode = \"schedule\"",
        ),
        // A compressive load on the bundle, refused before anything is written
        // (it stopped the run at its first tick).
        (
            "drive.increment=-1",
            "the schedule's tick 1 applies drive.initial + 1·drive.increment = 0 + 1·-1 = -1",
        ),
    ] {
        let o = rupture(&["validate", "fbm_schedule", "--set", set]);
        assert_eq!(o.status.code(), Some(2), "{set}: {}", text(&o));
        assert!(text(&o).contains(key), "{set}: {}", text(&o));
    }
    let o = rupture(&["validate", "fbm_global", "--set", "drive.increment=0.1"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("drive.increment is not a key of drive.mode = \"quasistatic-extremal\""),
        "{}",
        text(&o)
    );
}

/// `stats --window`: each window is the rule's, computed from the run's own
/// probes (the peak is the running maximum of p_centre, the plateau starts
/// right after it), the report holds exactly the avalanches inside it with
/// the truncated and cut-off laws, and the flag refuses a tick window and
/// a run without probes.
#[test]
fn stats_window_applies_the_rule_from_the_run_probes() {
    let dir = tmp("window");
    let out = dir.join("qs");
    let o = rupture(&[
        "run",
        "lattice_injection_qs_1e-3",
        "--out",
        s(&out),
        "--set",
        "drive.ticks=150",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let probes = std::fs::read_to_string(out.join("probes.csv")).unwrap();
    let mut rows = probes.lines();
    let head: Vec<&str> = rows.next().unwrap().split(',').collect();
    let cp = head.iter().position(|h| *h == "p_centre").unwrap();
    let p: Vec<f64> = rows
        .map(|l| l.split(',').nth(cp).unwrap().parse().unwrap())
        .collect();
    let avalanche_ticks: Vec<u64> = std::fs::read_to_string(out.join("avalanches.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
        .collect();
    let mut ranges = Vec::new();
    for kind in ["pre-peak", "plateau"] {
        let o = rupture(&[
            "stats",
            s(&out),
            "--window",
            kind,
            "--bootstrap",
            "20",
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", text(&o));
        assert!(
            text(&o).contains(&format!("the {kind} rule")),
            "{}",
            text(&o)
        );
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("stats.json")).unwrap())
                .unwrap();
        let rule = &json["rule"];
        assert_eq!(rule["kind"], kind);
        let w = &rule["runs"][0]["windows"];
        let key = if kind == "pre-peak" {
            "pre_peak"
        } else {
            "plateau"
        };
        let (first, last) = (
            w[key]["first"].as_u64().unwrap(),
            w[key]["last"].as_u64().unwrap(),
        );
        let peak = w["peak_tick"].as_u64().unwrap() as usize;
        // The peak is the largest p_centre up to it, and a drop of more than 10 % follows.
        assert!(p[..peak].iter().all(|&x| x <= p[peak - 1]));
        assert!(p[peak..].iter().any(|&x| x < 0.9 * p[peak - 1]));
        let inside = avalanche_ticks
            .iter()
            .filter(|&&t| (first..=last).contains(&t))
            .count();
        assert!(inside > 0);
        assert_eq!(
            json["avalanches_in_window"].as_u64().unwrap() as usize,
            inside
        );
        assert_eq!(
            json["avalanches_total"].as_u64().unwrap() as usize,
            avalanche_ticks.len()
        );
        if let Some(c) = json["size_cutoff"].as_object() {
            let lr = c["comparison"]["vs_power_law"]["p_value"].as_f64().unwrap();
            let mc = c["truncated_goodness_of_fit"]["p_value"].as_f64().unwrap();
            assert!((0.0..=0.5).contains(&lr) && (0.0..=1.0).contains(&mc));
        }
        ranges.push((first, last, peak as u64));
    }
    assert_eq!(ranges[0].1, ranges[0].2, "pre-peak ends at the peak");
    assert_eq!(ranges[1].0, ranges[0].2 + 1, "the plateau starts after it");

    let o = rupture(&["stats", s(&out), "--window", "plateau", "--ticks", "1..9"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let o = rupture(&["stats", s(&out), "--window", "middle"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let fbm = small_run(&dir);
    let o = rupture(&["stats", s(&fbm), "--window", "plateau", "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("probes.csv"), "{}", text(&o));
}

/// `stats --exclude-final` leaves out exactly the avalanche at the last tick
/// of a run that ended in total collapse, and a figure of a single distinct
/// value (every fiber-bundle tick ruptures, so every waiting time is 1) is
/// not drawn but named in a log line.
#[test]
fn stats_exclude_final_drops_the_collapse_and_skips_degenerate_figures() {
    let dir = tmp("exclude-final");
    let run = dir.join("run");
    let o = rupture(&[
        "run",
        "fbm_local",
        "--out",
        s(&run),
        "--set",
        "fiber_bundle.fibers=2000",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["end_reason"], "collapse");
    let csv = std::fs::read_to_string(run.join("avalanches.csv")).unwrap();
    let last: Vec<&str> = csv.lines().last().unwrap().split(',').collect();
    let (last_tick, last_size) = (
        last[1].parse::<u64>().unwrap(),
        last[4].parse::<u64>().unwrap(),
    );
    assert_eq!(last_tick, summary["ticks"].as_u64().unwrap());
    let stats = |extra: &[&str]| {
        let mut args = vec!["stats", s(&run), "--bootstrap", "0", "--quiet"];
        args.extend_from_slice(extra);
        let o = rupture(&args);
        assert!(o.status.success(), "{}", text(&o));
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(run.join("stats.json")).unwrap())
                .unwrap();
        (o, v)
    };
    let (o, all) = stats(&[]);
    assert!(all.get("excluded_final").is_none());
    assert!(
        String::from_utf8_lossy(&o.stderr)
            .contains("waiting_ccdf.png not drawn: a single distinct value"),
        "{}",
        text(&o)
    );
    assert!(!run.join("waiting_ccdf.png").exists());
    assert!(run.join("size_ccdf.png").is_file());
    let (o, ex) = stats(&["--exclude-final"]);
    let dropped = ex["excluded_final"].as_array().unwrap();
    assert_eq!(dropped.len(), 1, "{}", text(&o));
    assert_eq!(dropped[0]["tick"].as_u64(), Some(last_tick));
    assert_eq!(dropped[0]["size"].as_u64(), Some(last_size));
    let n = |v: &serde_json::Value| v["sizes"]["summary"]["count"].as_u64().unwrap();
    assert_eq!(n(&ex), n(&all) - 1);
    assert!(ex["sizes"]["summary"]["max"].as_u64().unwrap() < last_size);
}

/// `--quiet` is accepted wherever progress is shown: run (also with
/// --resume), stats, ensemble and both figures.
#[test]
fn quiet_is_accepted_by_every_command_with_progress() {
    let dir = tmp("quiet");
    let run = dir.join("run");
    let o = rupture(&[
        "run",
        "fbm_local",
        "--set",
        "fiber_bundle.fibers=300",
        "--out",
        s(&run),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let o = rupture(&["run", "--resume", s(&run), "--quiet"]);
    assert!(text(&o).contains("the run is complete"), "{}", text(&o));
    let o = rupture(&["stats", s(&run), "--bootstrap", "0", "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let ens = dir.join("ens");
    let o = rupture(&[
        "ensemble",
        "fbm_local",
        "--realizations",
        "2",
        "--set",
        "fiber_bundle.fibers=300",
        "--out",
        s(&ens),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let o = rupture(&[
        "stats",
        s(&ens),
        "--bootstrap",
        "0",
        "--quiet",
        "--exclude-final",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("left out 2 final collapse avalanche(s)"),
        "{}",
        text(&o)
    );
    // The figures: parsed with --quiet, stopped by a bad --jobs before any run.
    for fig in ["injection-rate", "finite-size"] {
        let o = rupture(&[
            "figure",
            fig,
            "--quiet",
            "--jobs",
            "0",
            "--out",
            s(&dir.join(fig)),
        ]);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(!text(&o).contains("--quiet"), "{fig}: {}", text(&o));
        assert!(text(&o).contains("jobs"), "{fig}: {}", text(&o));
    }
}
