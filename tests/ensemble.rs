//! Ensembles: seeds, parallel determinism, resumption, shards and merge,
//! the Slurm script, bad input, and the global fiber bundle's 5/2 law.

use std::path::Path;
use std::process::Command;

#[path = "common/binary.rs"]
mod binary;
use binary::{Scratch, rupture, text};

use rupture::ensemble::{
    EnsembleOptions, EnsembleSpec, Shard, merge, realization_dir_name, realization_seed,
    run_ensemble,
};
use rupture::scenario::Scenario;

fn tmp(tag: &str) -> Scratch {
    Scratch::new("ens", tag)
}

/// A small local-load-sharing bundle: a few ms per realization.
fn bundle() -> Scenario {
    Scenario::load("fbm_local", &["fiber_bundle.fibers=500".into()]).unwrap()
}

fn options(out: &Path, realizations: u64, jobs: usize, shard: Option<Shard>) -> EnsembleOptions {
    EnsembleOptions {
        out: out.to_path_buf(),
        realizations,
        jobs,
        shard,
        progress: false,
    }
}

fn read(dir: &Path, file: &str) -> Vec<u8> {
    std::fs::read(dir.join(file)).unwrap_or_else(|e| panic!("{}: {e}", dir.join(file).display()))
}

#[test]
fn one_or_two_workers_give_identical_ensembles_with_the_documented_seeds() {
    let dir = tmp("jobs");
    let s = bundle();
    let a = run_ensemble(&s, &options(&dir.join("a"), 6, 1, None)).unwrap();
    let b = run_ensemble(&s, &options(&dir.join("b"), 6, 2, None)).unwrap();
    let (ra, rb) = (a.merged.unwrap(), b.merged.unwrap());
    assert_eq!(ra.realizations, 6);
    assert_eq!(rb.completed, 6);
    for f in ["ensemble.json", "avalanches.csv", "avalanches.columns.json"] {
        assert_eq!(read(&dir.join("a"), f), read(&dir.join("b"), f), "{f}");
    }
    // Each realization is the plain run of the scenario with its derived seed:
    // the same event log byte for byte as `rupture run --seed`.
    for (i, m) in ra.members.iter().enumerate() {
        assert_eq!(m.index, i as u64);
        assert_eq!(m.seed, realization_seed(s.scenario.seed, i as u64));
    }
    let single = dir.join("single");
    let seed3 = realization_seed(s.scenario.seed, 3).to_string();
    let o = rupture(&[
        "run",
        "fbm_local",
        "--set",
        "fiber_bundle.fibers=500",
        "--seed",
        &seed3,
        "--out",
        single.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        read(&single, "events.rlog"),
        read(&dir.join("a").join(realization_dir_name(3)), "events.rlog")
    );
    // The merged CSV holds every realization's rows behind its index.
    let csv = String::from_utf8(read(&dir.join("a"), "avalanches.csv")).unwrap();
    assert!(csv.starts_with("realization,avalanche,tick,"));
    // Its units: the sidecar names the header's columns, each with a unit.
    let sidecar = rupture::output::columns::read_sidecar(&dir.join("a").join("avalanches.csv"))
        .expect("avalanches.columns.json");
    let names: Vec<&str> = sidecar.iter().map(|c| c.0.as_str()).collect();
    assert_eq!(names.join(","), csv.lines().next().unwrap());
    assert!(sidecar.iter().all(|c| c.1.is_some()), "{sidecar:?}");
    assert_eq!(csv.lines().count() as u64, ra.avalanches + 1);
    let sizes: u64 = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(5).unwrap().parse::<u64>().unwrap())
        .sum();
    assert_eq!(sizes, ra.events);
    assert_eq!(ra.events, 6 * 500, "every fiber of every bundle breaks");
}

#[test]
fn an_interrupted_ensemble_resumes_to_the_same_result() {
    let dir = tmp("resume");
    let s = bundle();
    let full = dir.join("full");
    run_ensemble(&s, &options(&full, 5, 2, None)).unwrap();
    let reference = read(&full, "ensemble.json");

    // Simulate a kill: realization 2 lost its summary and half its log,
    // realization 4 left only a partial CSV behind.
    let r2 = full.join(realization_dir_name(2));
    std::fs::remove_file(r2.join("summary.json")).unwrap();
    let log = read(&r2, "events.rlog");
    std::fs::write(r2.join("events.rlog"), &log[..log.len() / 2]).unwrap();
    let r4 = full.join(realization_dir_name(4));
    std::fs::remove_dir_all(&r4).unwrap();
    std::fs::create_dir_all(&r4).unwrap();
    std::fs::write(r4.join("avalanches.csv"), "avalanche,tick\n1,").unwrap();
    std::fs::remove_file(full.join("ensemble.json")).unwrap();

    let again = run_ensemble(&s, &options(&full, 5, 2, None)).unwrap();
    assert_eq!(
        again.timing.ran, 2,
        "only the two broken realizations rerun"
    );
    assert_eq!(again.timing.skipped, 3);
    assert_eq!(read(&full, "ensemble.json"), reference);
    assert_eq!(read(&r2, "events.rlog"), log);

    // A third call has nothing to do and rewrites the same result.
    let idle = run_ensemble(&s, &options(&full, 5, 1, None)).unwrap();
    assert_eq!((idle.timing.ran, idle.timing.skipped), (0, 5));
    assert_eq!(read(&full, "ensemble.json"), reference);
}

#[test]
fn merged_shards_equal_one_local_run() {
    let dir = tmp("shards");
    let s = bundle();
    let local = dir.join("local");
    run_ensemble(&s, &options(&local, 7, 2, None)).unwrap();
    let mut shard_dirs = Vec::new();
    for index in 0..3 {
        let d = dir.join(format!("shard-{index}"));
        let o = run_ensemble(&s, &options(&d, 7, 1, Some(Shard { index, count: 3 }))).unwrap();
        assert!(o.merged.is_none(), "a shard alone is not the ensemble");
        assert_eq!(o.missing.len() as u64, 7 - (o.range.end - o.range.start));
        shard_dirs.push(d);
    }
    // Merging only two of the three shards names what is missing and writes no merged file.
    let partial = dir.join("partial");
    let err = merge(&shard_dirs[..2], &partial).unwrap_err().to_string();
    assert!(
        err.contains("complete in none of the inputs: 4, 5, 6"),
        "{err}"
    );
    assert!(!partial.join("ensemble.json").exists());

    let merged = dir.join("merged");
    let report = merge(&shard_dirs, &merged).unwrap();
    assert_eq!(report.realizations, 7);
    for f in ["ensemble.json", "avalanches.csv", "avalanches.columns.json"] {
        assert_eq!(read(&local, f), read(&merged, f), "{f}");
    }
    for i in 0..7 {
        let name = realization_dir_name(i);
        assert_eq!(
            read(&local.join(&name), "events.rlog"),
            read(&merged.join(&name), "events.rlog")
        );
    }

    // Shards of another ensemble are refused.
    let other = dir.join("other");
    let s2 = Scenario::load("fbm_local", &["fiber_bundle.fibers=400".into()]).unwrap();
    run_ensemble(
        &s2,
        &options(&other, 7, 1, Some(Shard { index: 0, count: 3 })),
    )
    .unwrap();
    let err = merge(&[shard_dirs[0].clone(), other], &dir.join("m2"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("not shards of one ensemble"), "{err}");
}

#[test]
fn the_directory_keeps_its_ensemble() {
    let dir = tmp("spec");
    let out = dir.join("e");
    run_ensemble(&bundle(), &options(&out, 2, 1, None)).unwrap();
    let spec = EnsembleSpec::read(&out).unwrap();
    assert_eq!(spec.realizations, 2);
    // Another scenario into the same directory is refused, naming both.
    let s2 = Scenario::load("fbm_local", &["fiber_bundle.fibers=400".into()]).unwrap();
    let err = run_ensemble(&s2, &options(&out, 2, 1, None))
        .unwrap_err()
        .to_string();
    assert!(err.contains("holds an ensemble of fbm_local"), "{err}");
    // Growing the same ensemble keeps the first realizations and adds the new ones.
    let before = read(&out.join(realization_dir_name(1)), "events.rlog");
    let grown = run_ensemble(&bundle(), &options(&out, 4, 2, None)).unwrap();
    assert_eq!((grown.timing.ran, grown.timing.skipped), (2, 2));
    assert_eq!(
        read(&out.join(realization_dir_name(1)), "events.rlog"),
        before
    );
    // A non-empty foreign directory is refused.
    let foreign = dir.join("foreign");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("notes.txt"), "mine").unwrap();
    let err = run_ensemble(&bundle(), &options(&foreign, 2, 1, None))
        .unwrap_err()
        .to_string();
    assert!(err.contains("is not an ensemble directory"), "{err}");
    assert_eq!(
        std::fs::read_to_string(foreign.join("notes.txt")).unwrap(),
        "mine"
    );
}

#[test]
fn cli_ensemble_merge_sbatch_and_bad_input() {
    let dir = tmp("cli");
    let out = dir.join("e");
    let o = rupture(&[
        "ensemble",
        "fbm_local",
        "--realizations",
        "3",
        "--jobs",
        "2",
        "--set",
        "fiber_bundle.fibers=300",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("ensemble: 3 realizations"),
        "{}",
        text(&o)
    );
    let json: serde_json::Value = serde_json::from_slice(&read(&out, "ensemble.json")).unwrap();
    assert_eq!(json["realizations"], 3);
    assert_eq!(json["members"].as_array().unwrap().len(), 3);

    // Under Slurm without --shard the array task picks the slice.
    let slurm = dir.join("slurm");
    let o = Command::new(env!("CARGO_BIN_EXE_rupture"))
        .args([
            "ensemble",
            "fbm_local",
            "--realizations",
            "4",
            "--set",
            "fiber_bundle.fibers=300",
            "--out",
            slurm.to_str().unwrap(),
            "--quiet",
        ])
        .env("SLURM_ARRAY_TASK_ID", "1")
        .env("SLURM_ARRAY_TASK_COUNT", "2")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("realizations 2..4 of 4"), "{}", text(&o));
    assert!(
        slurm
            .join(realization_dir_name(3))
            .join("summary.json")
            .exists()
    );
    assert!(!slurm.join(realization_dir_name(0)).exists());

    let script = dir.join("job.sbatch");
    let o = rupture(&[
        "ensemble",
        "fbm_local",
        "--realizations",
        "40",
        "--jobs",
        "2",
        "--out",
        dir.join("cluster").to_str().unwrap(),
        "--emit-sbatch",
        script.to_str().unwrap(),
        "--shards",
        "8",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let body = std::fs::read_to_string(&script).unwrap();
    assert!(body.starts_with("#!/bin/bash\n"));
    assert!(body.contains("#SBATCH --array=0-7"));
    assert!(body.contains("#SBATCH --cpus-per-task=2"));
    assert!(body.contains("--realizations 40"));
    assert!(body.contains("rupture merge"));
    assert!(body.contains("--shard \"$TASK/8\""));
    // --emit-sbatch runs nothing: it only makes the folder of Slurm's output files.
    let made: Vec<_> = std::fs::read_dir(dir.join("cluster"))
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(made, ["logs"]);
    assert!(dir.join("job-merge.sbatch").exists());

    for (args, needle) in [
        (vec!["--realizations", "0"], "--realizations must be ≥ 1"),
        (
            vec!["--realizations", "2", "--jobs", "0"],
            "--jobs must be ≥ 1",
        ),
        (
            vec!["--realizations", "2", "--shard", "4/4"],
            "expected I/N",
        ),
        (
            vec!["--realizations", "2", "--set", "fiber_bundle.fibers=-3"],
            "fibers",
        ),
    ] {
        let mut all = vec!["ensemble", "fbm_local", "--out", "/nonexistent/never"];
        all.extend(args);
        let o = rupture(&all);
        assert_eq!(o.status.code(), Some(2), "{all:?}: {}", text(&o));
        assert!(text(&o).contains(needle), "{all:?}: {}", text(&o));
    }
    let o = rupture(&[
        "merge",
        dir.join("nothing").to_str().unwrap(),
        "--out",
        "/tmp/x",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("ensemble-spec.json"), "{}", text(&o));
}

/// Exponent that the discrete power-law MLE from `xmin` converges to on the
/// exact N → ∞ Hemmer–Hansen burst distribution of a uniform bundle: the α
/// maximising E_w[ln p_α] = −α E_w[ln Δ] − ln ζ(α, xmin) for w = D(Δ)/N on
/// Δ ≥ xmin (exact up to Δ = 2000, its Δ^(−5/2) asymptote matched there beyond).
fn hemmer_hansen_mle_exponent(xmin: u64) -> f64 {
    use rupture::disorder::ThresholdDistribution;
    use rupture::solvers::fiber_bundle::theory::burst_density;
    let d = ThresholdDistribution::Uniform { min: 0.0, max: 1.0 };
    let (mut mass, mut moment) = (0.0, 0.0);
    let cut = 2000u64;
    for x in xmin..=cut {
        let w = burst_density(&d, x);
        mass += w;
        moment += w * (x as f64).ln();
    }
    let c = burst_density(&d, cut) * (cut as f64).powf(2.5);
    for x in cut + 1..=1_000_000u64 {
        let w = c * (x as f64).powf(-2.5);
        mass += w;
        moment += w * (x as f64).ln();
    }
    let mean_ln = moment / mass;
    let g = |a: f64| rupture::stats::hurwitz_zeta(a, xmin as f64).ln() + a * mean_ln;
    // g is convex in α: golden-section search on [2, 3.5].
    let (mut lo, mut hi) = (2.0f64, 3.5f64);
    let r = (5f64.sqrt() - 1.0) / 2.0;
    while hi - lo > 1e-7 {
        let (m1, m2) = (hi - r * (hi - lo), lo + r * (hi - lo));
        if g(m1) < g(m2) { hi = m2 } else { lo = m1 }
    }
    0.5 * (lo + hi)
}

/// Hemmer–Hansen (PHYSICS.md §6): in the global bundle under the ideal slow
/// drive, bursts follow Δ^(−5/2) asymptotically; each realization's last
/// avalanche (the macroscopic collapse) is dropped. The exact D(Δ) carries a
/// 1 + O(Δ^(−1/2)) correction, so a pure power law fitted from s_min is biased
/// upwards even for N → ∞: on the exact distribution the MLE tends to
/// 2.611 from s_min = 10, 2.579 from 20, 2.565 from 30 and 2.550 from 50
/// (computed by `hemmer_hansen_mle_exponent`). The fit therefore starts at
/// s_min = 50, where that bias (0.05) is below the standard error of
/// 16 bundles of 10⁵ fibers (≈ 0.08), and two things are checked:
/// 5/2 within one standard error (the criterion), and the exact
/// theory's own limit within two. Measured: α = 2.567 ± 0.077 from 418 bursts
/// (0.87 σ from 5/2, 0.22 σ from the theory's 2.550). From s_min = 10 the same
/// data give 2.538 ± 0.021, closer to 5/2 than the N → ∞ theory (2.611): the
/// finite bundles have more mid-sized bursts than the infinite one.
#[test]
fn global_bundle_ensemble_gives_five_halves() {
    let dir = tmp("hh");
    let s = Scenario::load("fbm_global", &["fiber_bundle.fibers=100000".into()]).unwrap();
    let out = dir.join("e");
    let o = run_ensemble(&s, &options(&out, 16, 2, None)).unwrap();
    assert_eq!(o.merged.unwrap().completed, 16);
    let csv = String::from_utf8(read(&out, "avalanches.csv")).unwrap();
    let mut by: std::collections::BTreeMap<u64, Vec<u64>> = Default::default();
    for l in csv.lines().skip(1) {
        let f: Vec<&str> = l.split(',').collect();
        by.entry(f[0].parse().unwrap())
            .or_default()
            .push(f[5].parse().unwrap());
    }
    let sizes: Vec<u64> = by
        .into_values()
        .flat_map(|mut v| {
            v.sort_unstable();
            v.pop();
            v
        })
        .collect();
    let fit = rupture::stats::fit_alpha(&sizes, 50).unwrap();
    let theory = hemmer_hansen_mle_exponent(50);
    eprintln!(
        "from s_min 50: alpha = {} ± {} ({} bursts); exact-theory limit {theory}",
        fit.alpha, fit.alpha_stderr, fit.n_tail
    );
    assert!((theory - 2.550).abs() < 2e-3, "theory limit {theory}");
    assert!(fit.n_tail > 300, "{}", fit.n_tail);
    assert!(
        (fit.alpha - 2.5).abs() < fit.alpha_stderr,
        "alpha = {} ± {}",
        fit.alpha,
        fit.alpha_stderr
    );
    assert!(
        (fit.alpha - theory).abs() < 2.0 * fit.alpha_stderr,
        "alpha = {} ± {}, theory {theory}",
        fit.alpha,
        fit.alpha_stderr
    );
}

/// The Fig. 1 pipeline end to end on shortened drives: three ensembles, the
/// fits, the three-panel PNG and the JSON; a second call reuses the ensembles.
#[test]
fn figure_injection_rate_smoke() {
    let dir = tmp("figure");
    let out = dir.join("fig");
    let args = [
        "figure",
        "injection-rate",
        "--realizations",
        "2",
        "--bootstrap",
        "20",
        "--set",
        "drive.ticks=120",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ];
    let o = rupture(&args);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("transition reproduced: "), "{}", text(&o));
    let json: serde_json::Value =
        serde_json::from_slice(&read(&out, "injection_rate.json")).unwrap();
    let panels = json["panels"].as_array().unwrap();
    assert_eq!(panels.len(), 3);
    for (p, inc) in panels.iter().zip([1e-5, 1e-4, 1e-3]) {
        assert_eq!(p["increment"].as_f64(), Some(inc));
        assert_eq!(p["realizations"], 2);
        assert!(p["sizes"]["count"].as_u64().unwrap() > 0);
    }
    let png = read(&out, "injection_rate.png");
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let width = u32::from_be_bytes(png[16..20].try_into().unwrap());
    assert_eq!(width, 3 * 650, "three panels");
    let first = read(&out, "injection_rate.json");
    // A rerun realization would have a new summary.json (its wall time changes).
    let r0 = out
        .join("lattice_injection_qs_1e-4")
        .join(realization_dir_name(0));
    let summary = read(&r0, "summary.json");
    let again = rupture(&args);
    assert!(again.status.success(), "{}", text(&again));
    assert_eq!(
        read(&r0, "summary.json"),
        summary,
        "the ensembles are reused"
    );
    assert_eq!(
        read(&out, "injection_rate.json"),
        first,
        "reused ensembles give the same figure"
    );
}

#[test]
fn failed_realizations_are_left_out_of_the_pooled_statistics() {
    // A kernel failure leaves a realization's summary.json with status
    // "failed" and an error (its avalanches are not merged).  No cheap
    // scenario fails deterministically mid-run, so this test writes that
    // state into a completed realization and checks the bookkeeping after it:
    // the merge, `AvalancheSet::from_ensemble` and `rupture stats`.
    let dir = tmp("failed");
    let s = bundle();
    let out = dir.join("e");
    run_ensemble(&s, &options(&out, 4, 2, None)).unwrap();
    let summary = out.join(realization_dir_name(1)).join("summary.json");
    let mut v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&summary).unwrap()).unwrap();
    v["status"] = "failed".into();
    v["end_reason"] = "error".into();
    v["error"] = "matrix is singular (written by the test)".into();
    std::fs::write(&summary, serde_json::to_vec_pretty(&v).unwrap()).unwrap();
    std::fs::remove_file(out.join("ensemble.json")).unwrap();

    let again = run_ensemble(&s, &options(&out, 4, 1, None)).unwrap();
    assert_eq!(
        again.timing.ran, 0,
        "a failed realization is complete, not rerun"
    );
    let report = again.merged.unwrap();
    assert_eq!((report.completed, report.failed.clone()), (3, vec![1]));
    assert_eq!(report.events, 3 * 500);

    let set = rupture::analysis::AvalancheSet::from_ensemble(&out).unwrap();
    assert_eq!((set.realizations, set.failed.clone()), (3, vec![1]));
    assert!(set.avalanches.iter().all(|a| a.realization != 1));
    assert_eq!(set.avalanches.iter().map(|a| a.size).sum::<u64>(), 3 * 500);

    let o = rupture(&["stats", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("3 realization(s)") && t.contains("1 failed realization(s) left out: [1]"),
        "{t}"
    );

    // A damaged ensemble.json naming a realization that does not exist is a
    // clear error, not an underflow.
    let json = out.join("ensemble.json");
    let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    v["failed"] = serde_json::json!([1, 7]);
    std::fs::write(&json, serde_json::to_vec_pretty(&v).unwrap()).unwrap();
    let o = rupture(&["stats", out.to_str().unwrap()]);
    assert!(!o.status.success());
    let t = text(&o);
    assert!(
        t.contains("ensemble.json") && t.contains("realization 7") && !t.contains("panicked"),
        "{t}"
    );
}

/// Distinct colours of a PNG (a blank image has one or two).
fn png_colours(bytes: &[u8]) -> usize {
    let mut reader = png::Decoder::new(std::io::Cursor::new(bytes))
        .read_info()
        .expect("a PNG");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("a frame");
    let mut colours: Vec<&[u8]> = buf[..info.buffer_size()]
        .chunks(info.color_type.samples())
        .collect();
    colours.sort_unstable();
    colours.dedup();
    colours.len()
}

/// `figure finite-size` on tiny lattices (L = 4, 6, 8, four realizations
/// each, the pre-peak window): every size and rate in the table with the
/// increment scaled by (L/16)², τ and D inside their bootstrap intervals,
/// and a collapse PNG that is not blank.
#[test]
fn figure_finite_size_on_tiny_lattices() {
    let dir = tmp("finite-size");
    let out = dir.join("fs");
    let o = rupture(&[
        "figure",
        "finite-size",
        "--sizes",
        "4,6,8",
        "--realizations",
        "4",
        "--bootstrap",
        "50",
        "--window",
        "pre-peak",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let json: serde_json::Value = serde_json::from_slice(&read(&out, "finite_size.json")).unwrap();
    assert_eq!(json["rule"], "pre-peak");
    let rates = json["rates"].as_array().unwrap();
    assert_eq!(rates.len(), 2);
    let table = String::from_utf8(read(&out, "finite_size.md")).unwrap();
    let mut with_exponents = 0;
    for (rate, base) in rates.iter().zip([1e-5, 1e-3]) {
        let rows = rate["rows"].as_array().unwrap();
        let sizes: Vec<u64> = rows.iter().map(|r| r["size"].as_u64().unwrap()).collect();
        assert_eq!(sizes, [4, 6, 8]);
        for r in rows {
            let l = r["size"].as_f64().unwrap();
            let inc = r["increment"].as_f64().unwrap();
            assert!((inc - base * (l / 16.0).powi(2)).abs() <= 1e-15 * base);
            assert_eq!(r["realizations"], 4);
            assert!(
                table.contains(&format!("| {base:e} | {l} | {inc:e} | 4 |")),
                "{table}"
            );
        }
        if let Some(m) = rate["moments"].as_object() {
            with_exponents += 1;
            for (x, ci) in [("tau", "tau_ci"), ("d", "d_ci")] {
                let v = m[x].as_f64().unwrap();
                let (lo, hi) = (m[ci]["lo"].as_f64().unwrap(), m[ci]["hi"].as_f64().unwrap());
                assert!(lo <= v && v <= hi, "{x} = {v} outside [{lo}, {hi}]");
                assert!(lo < hi, "{x}: a bootstrap interval of positive width");
            }
            assert_eq!(m["bootstrap"], 50);
        }
    }
    assert!(with_exponents >= 1, "{table}");
    let png = read(&out, "finite_size.png");
    assert!(png_colours(&png) > 20, "the collapse PNG looks blank");
}
