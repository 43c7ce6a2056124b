//! The cohesive-zone FEM through the kernel: KGD against K1–K3, stepwise
//! advance, determinism, replay (PHYSICS.md §1, §4).

mod common;

use rupture::kernel::TickRecord;
use rupture::replay;
use rupture::run::{RunOptions, run_to_dir};
use rupture::scenario::{Scenario, builtin};
use rupture::solvers::cohesive::kgd_reference;

fn smoke(sets: &[&str]) -> Scenario {
    common::builtin_with("kgd_cohesive_smoke", sets)
}

fn run(s: Scenario) -> Vec<TickRecord> {
    common::run_in_memory(s).0
}

/// KGD smoke (0.2 m segments, Δt = 0.4 s, t ≤ 6 s): the tip advances in
/// steps — several segments in some time steps, none in others — and over
/// the propagation window 2 s ≤ t ≤ 6 s L(t) and CMOD(t) follow (K1), (K2)
/// evaluated with ν = 0.5 (an impermeable medium with incompressible
/// constituents responds undrained, ν_u = ½), and the mouth pressure (K3).
/// Measured: L/L_K1 − 1 ∈ [+4.7 %, +8.9 %] (L, the front of the cohesive
/// zone, is quantized by Δs = 0.2 m, 4–10 % of L in the window; K_m = 0.92
/// is the M–K transition; the viscous excess of docs/validation-kgd.md), CMOD/CMOD_K2 − 1 ∈
/// [−4.6 %, −2.0 %], p_cm/p_K3(L_K1) ∈ [0.756, 0.786] on the 150 m domain
/// (0.77–0.86 on the former 30 m one, which stiffened the crack; rising towards 1 as the
/// start-up from the notch fades; PHYSICS.md §4 warns that the 1.97 prefactor
/// is itself doubtful). Tolerances: L 20 %, CMOD 8 %, p_cm 30 %.
#[test]
fn kgd_smoke_follows_k1_k2_with_stepwise_advance() {
    let s = smoke(&["drive.dt=0.4", "drive.end_time=6.0"]);
    let c = s.solver.cohesive().cloned().unwrap();
    let ticks = run(s);
    let adv: Vec<f64> = ticks.iter().map(|t| t.observables[3]).collect();
    assert!(
        adv.iter().any(|&a| a >= 2.0),
        "several advances in a step: {adv:?}"
    );
    assert!(adv.contains(&0.0), "steps without advance: {adv:?}");
    for t in &ticks {
        assert_eq!(t.events.len() as f64, t.observables[3], "advances = events");
        for e in &t.events {
            assert!(e.stress > e.threshold, "Rankine: σ′_n > f_t at the advance");
        }
    }
    let mut ratios = Vec::new();
    for t in ticks.iter().filter(|t| t.time >= 2.0 - 1e-9) {
        let kgd = kgd_reference(&c).unwrap();
        let (l, w, pk) = (
            kgd.length(t.time),
            kgd.cmod(t.time),
            kgd.mouth_pressure(t.time),
        );
        let (el, ew) = (t.observables[0] / l - 1.0, t.observables[1] / w - 1.0);
        let rp = t.observables[2] / pk;
        eprintln!(
            "t = {:.2}: L {:+.3}, CMOD {:+.3}, p/p_K3 {rp:.3}",
            t.time, el, ew
        );
        assert!(el.abs() < 0.20, "t = {}: L error {el}", t.time);
        assert!(ew.abs() < 0.08, "t = {}: CMOD error {ew}", t.time);
        ratios.push(rp);
    }
    for r in &ratios {
        assert!((r - 1.0).abs() < 0.30, "p/p_K3 = {r}");
    }
    assert!(
        ratios.windows(2).filter(|w| w[1] >= w[0]).count() >= ratios.len() * 3 / 4,
        "p/p_K3 approaches K3 as the start-up fades: {ratios:?}"
    );
}

/// `tip.csv` (issue 22 item 5, the paper's Fig. 5): one row per converged
/// solve, i.e. the step's first solve (advance 0) and the re-solve after
/// each of its advances, so a step with k advances has k + 1 rows at its
/// time, numbered 0..=k; the last row of every step is the tick's
/// equilibrium (the logged observables, bit for bit). In the start-up of
/// the smoke some re-solves after an advance open the crack further and
/// drop the mouth pressure (measured 16.7 and 10.8 kPa at t = 0.2 and
/// 0.4 s): the downward jumps of Fig. 5; later advances release a segment
/// that stays closed in the re-solve (docs/validation-kgd.md).
fn tip_has_one_row_per_advance(tip: &str, ticks: &[rupture::kernel::TickRecord]) {
    let mut lines = tip.lines();
    assert_eq!(
        lines.next(),
        Some(
            "step,advance,time,crack_length,cmod,mouth_pressure,notch_pressure,released_length,advance_angle_deg"
        )
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let total: usize = ticks.iter().map(|t| t.events.len() + 1).sum();
    assert_eq!(rows.len(), total, "one row per solve");
    let mut k = 0;
    let mut jumps = 0;
    for t in ticks {
        let step = &rows[k..k + t.events.len() + 1];
        for (a, r) in step.iter().enumerate() {
            assert_eq!((r[0], r[1], r[2]), (t.tick as f64, a as f64, t.time));
        }
        let last = step.last().unwrap();
        // crack_length, cmod, mouth_pressure, notch_pressure, released_length
        for (col, obs) in [(3, 0), (4, 1), (5, 2), (6, 5), (7, 6)] {
            assert_eq!(
                last[col], t.observables[obs],
                "tick {} column {col}",
                t.tick
            );
        }
        for w in step.windows(2) {
            if w[1][3] > w[0][3] + 1e-3 && w[1][5] < w[0][5] {
                jumps += 1;
            }
        }
        k += step.len();
    }
    assert!(
        jumps > 0,
        "no advance inside a step opened the crack and dropped p"
    );
}

/// Two runs give byte-identical logs; the log replays to the same digest and
/// `verify` re-runs it identically; one avalanche traces live; the first
/// events are pinned by a snapshot; tip.csv has the documented columns.
#[test]
fn cohesive_logs_are_deterministic_and_verify() {
    let dir = std::env::temp_dir().join(format!("rupture-cohesive-{}", std::process::id()));
    let out = |k: &str| {
        let o = RunOptions {
            out: Some(dir.join(k)),
            force: true,
            progress: false,
            ..Default::default()
        };
        let s = run_to_dir(
            smoke(&["drive.end_time=2.0", "cohesive.stations=[1.0]"]),
            &o,
        )
        .unwrap();
        assert_eq!(s.status, "completed");
        std::fs::read(dir.join(k).join("events.rlog")).unwrap()
    };
    let (a, b) = (out("a"), out("b"));
    assert!(a == b, "byte-identical logs");
    let tip = std::fs::read_to_string(dir.join("a/tip.csv")).unwrap();
    let log = rupture::kernel::log::read_log(&dir.join("a/events.rlog")).unwrap();
    tip_has_one_row_per_advance(&tip, &log.ticks);
    assert!(dir.join("a/fig5.png").is_file(), "missing fig5.png");
    for f in [
        "fields/stations.pvd",
        "fields/station_000.vtu",
        "crack_length.png",
        "cmod.png",
    ] {
        assert!(dir.join("a").join(f).is_file(), "missing {f}");
    }
    assert!(log.ticks.iter().any(|t| !t.events.is_empty()));
    // The built-in's step rule, Δt ≤ Δs/(2V): steps without advance (the
    // paper's stepwise regime; at the former Δt = 0.5 s every step advanced).
    assert!(
        log.ticks.iter().any(|t| t.events.is_empty()),
        "no step without advance"
    );
    common::assert_replays(&log);
    assert_eq!(
        replay::trace_avalanche(&log, 1, Default::default())
            .unwrap()
            .difference,
        None
    );
    let lines: Vec<String> = log
        .ticks
        .iter()
        .flat_map(|t| {
            t.events.iter().map(move |e| {
                format!(
                    "t {:.2} s it {} segment {:2} sigma_n/f_t {:.3}",
                    t.time,
                    e.iteration,
                    e.element,
                    e.stress / e.threshold
                )
            })
        })
        .collect();
    common::assert_snapshot("cohesive_kgd_smoke_events", &lines);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Conservation of mass: with an impermeable medium (k/μ = 10⁻¹⁸, Darcy
/// leak-off ≈ 10⁻⁸ of the injection) the fluid volume in one wing,
/// ∫₀^L w dx (Simpson on each quadratic element edge, exact for the
/// discrete opening), is the injected Q·t less what the first element row
/// takes up through the face nodes it shares with the crack (their mass
/// balance holds the crack volume and the row's volume change together: a
/// discrete leak-off of the first row, hy = 0.1 m here). Measured on the
/// smoke case: V/(Q t) − 1 = −6.2·10⁻³, −3.3·10⁻³, −1.7·10⁻³ at t = 1, 2,
/// 3 s (−8·10⁻⁵ at 20 s on the 0.05 m rows of the issue-22 viscous case).
/// Tolerance 10⁻² and a shrinking deficit: a wrong convention (Q per wing
/// vs total, the half model's Q/2) would be off by a factor of 2.
#[test]
fn kgd_smoke_conserves_the_injected_volume() {
    let stations = [1.0, 2.0, 3.0];
    // Δt = 0.5 s, the smoke's former step, at which the numbers above were
    // measured (with the built-in's 0.2 s: −3.9, −1.6, −1.8·10⁻³, the deficit
    // depending also on where in a segment crossing a station falls).
    let s = smoke(&[
        "drive.dt=0.5",
        "drive.end_time=3.0",
        "cohesive.stations=[1.0, 2.0, 3.0]",
    ]);
    let q = s.solver.cohesive().unwrap().injection;
    let (summary, _log, dir) = common::run_logged(s, "cohesive-mass");
    assert_eq!(summary.status, "completed");
    let mut rels = Vec::new();
    let text = std::fs::read_to_string(dir.join("profiles.csv")).unwrap();
    for &t in &stations {
        let pts: Vec<(f64, f64)> = text
            .lines()
            .skip(1)
            .map(|l| {
                let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
                (v[0], v[1], v[2])
            })
            .filter(|r| (r.0 - t).abs() < 1e-9)
            .map(|r| (r.1, r.2))
            .collect();
        assert!(
            pts.len() >= 5 && pts.len() % 2 == 1,
            "{} profile points",
            pts.len()
        );
        let volume: f64 = pts
            .windows(3)
            .step_by(2)
            .map(|e| (e[2].0 - e[0].0) / 6.0 * (e[0].1 + 4.0 * e[1].1 + e[2].1))
            .sum();
        let rel = volume / (q * t) - 1.0;
        eprintln!("t = {t}: V/(Q t) − 1 = {rel:e}");
        rels.push(rel);
    }
    let _ = std::fs::remove_dir_all(&dir);
    for (t, rel) in stations.iter().zip(&rels) {
        assert!(rel.abs() < 1e-2, "t = {t}: V/(Q t) − 1 = {rel}");
    }
    assert!(
        rels.windows(2).all(|w| w[1].abs() < w[0].abs()),
        "the deficit shrinks as the crack grows: {rels:?}"
    );
}

/// The one-wing fluid volume ∫₀^L w dx at each station of `profiles.csv`
/// (Simpson on each quadratic element edge), as (t, V).
fn station_volumes(dir: &std::path::Path) -> Vec<(f64, f64)> {
    let text = std::fs::read_to_string(dir.join("profiles.csv")).unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let mut times: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    times.dedup();
    times
        .iter()
        .map(|&t| {
            let pts: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r[0] == t)
                .map(|r| (r[1], r[2]))
                .collect();
            let v = pts
                .windows(3)
                .step_by(2)
                .map(|e| (e[2].0 - e[0].0) / 6.0 * (e[0].1 + 4.0 * e[1].1 + e[2].1))
                .sum();
            (t, v)
        })
        .collect()
}

/// For every advance of `tip.csv` at t ≥ `from`: (t, Δp/p of the mouth
/// pressure in the re-solve after the advance, Δp/p of the notch-tip
/// pressure, the fixed-volume Griffith estimate −2Δℓ/ℓ).
fn advance_jumps(dir: &std::path::Path, from: f64) -> Vec<(f64, f64, f64, f64)> {
    let text = std::fs::read_to_string(dir.join("tip.csv")).unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    // step, advance, time, crack_length, cmod, mouth_pressure, notch_pressure, …
    rows.windows(2)
        .filter(|w| w[1][1] > 0.0 && w[1][2] >= from)
        .map(|w| {
            let (a, b) = (&w[0], &w[1]);
            let griffith = -2.0 * (b[3] - a[3]) / (0.5 * (a[3] + b[3]));
            (b[2], b[5] / a[5] - 1.0, b[6] / a[6] - 1.0, griffith)
        })
        .collect()
}

/// Fig. 5 with the paper's insertion rule (`kgd_fig5`: `insertion =
/// "extrinsic"`, Rankine at the tip node, Δs = 0.2 m, f_t = 3 MPa, l_ch =
/// E′G_F/f_t² = Δs/4), after the start-up (1.5 s ≤ t ≤ 3 s): every
/// advance drops the mouth and the notch-tip pressure in its re-solve at the
/// same time, and by a size tied to the undrained response: the injected
/// volume Q t is fixed in the re-solve (incompressible fluid, impermeable
/// medium, incompressible constituents), and a uniformly loaded crack of
/// length ℓ holding a fixed volume loses Δp/p = −2Δℓ/ℓ when it lengthens by
/// Δℓ (V ∝ p ℓ²/E′). Measured: 0.25–0.31 of that estimate (docs/validation-kgd.md);
/// asserted: between 0.1 and 1. With f_t = 1 MPa (l_ch = 2.4 Δs, a cohesive
/// zone resolved over several segments, kgd_cohesive's law) the same
/// advances move the front as far but leave the pressure almost unchanged
/// (measured ≤ 0.03 of the estimate; asserted < 0.1): the jumps come from
/// the segment being long against the cohesive zone. In both, steps without
/// advance exist and the one-wing volume ∫w dx at t = 2 and 3 s is Q t less
/// the first element row's discrete leak-off of
/// `kgd_smoke_conserves_the_injected_volume`, which grows with the pressure
/// and shrinks with the crack (f_t = 3 MPa: −1.1 % at 2 s, −0.5 % at 4 s,
/// −0.07 % at 16 s; f_t = 1 MPa: −0.16 %, −0.17 % at 2, 3 s; asserted:
/// under 2 %; a wrong convention for Q would be off by a factor of 2).
#[test]
fn kgd_fig5_advances_drop_the_pressure_and_conserve_mass() {
    let run = |ft: &str, tag: &str| {
        let s = common::builtin_with(
            "kgd_fig5",
            &[
                "drive.end_time=3.0",
                "cohesive.stations=[2.0, 3.0]",
                &format!(
                    "cohesive.law={{law=\"linear\",tensile_strength={ft},fracture_energy=20.0}}"
                ),
            ],
        );
        let q = s.solver.cohesive().unwrap().injection;
        let (summary, log, dir) = common::run_logged(s, tag);
        assert_eq!(summary.status, "completed");
        assert!(
            log.ticks.iter().any(|t| t.events.is_empty()),
            "{tag}: no step without advance"
        );
        let volumes = station_volumes(&dir);
        assert_eq!(volumes.len(), 2, "{tag}: two stations");
        for (t, v) in volumes {
            let rel = v / (q * t) - 1.0;
            eprintln!("{tag}: t = {t}: V/(Q t) − 1 = {rel:e}");
            assert!(rel.abs() < 2e-2, "{tag}: t = {t}: V/(Q t) − 1 = {rel}");
        }
        let jumps = advance_jumps(&dir, 1.5);
        let _ = std::fs::remove_dir_all(&dir);
        for j in &jumps {
            eprintln!(
                "{tag}: t = {:.2}: Δp/p mouth {:+.4}, notch {:+.4}, Griffith {:+.4}",
                j.0, j.1, j.2, j.3
            );
            assert!(j.3 < -0.05, "{tag}: t = {}: the front did not advance", j.0);
        }
        assert!(jumps.len() >= 3, "{tag}: advances {jumps:?}");
        jumps
    };
    for (t, mouth, notch, griffith) in run("3.0e6", "fig5-extrinsic") {
        assert!(
            mouth < 0.0 && notch < 0.0,
            "t = {t}: no drop ({mouth}, {notch})"
        );
        let r = mouth / griffith;
        assert!(
            (0.1..=1.0).contains(&r),
            "t = {t}: drop {mouth} is {r} of the Griffith estimate {griffith}"
        );
    }
    for (t, mouth, _, griffith) in run("1.0e6", "fig5-resolved-zone") {
        assert!(
            (mouth / griffith).abs() < 0.1,
            "t = {t}: Δp/p = {mouth} against the estimate {griffith}"
        );
    }
}

/// Bad input is an error naming the key, not a panic.
#[test]
fn bad_input_names_the_key() {
    let text = builtin("kgd_cohesive_smoke").unwrap();
    for (set, key) in [
        ("cohesive.mobility=0.0", "cohesive.mobility"),
        ("cohesive.poisson=0.5", "cohesive.poisson"),
        ("cohesive.notch=100.0", "cohesive.notch"),
        // The path runs from element corner to corner (0.2 m here): a notch
        // between two, or a mesh coarser than the notch, is refused rather
        // than moved to the nearer corner.
        (
            "cohesive.notch=0.5",
            "cohesive.notch = 0.5 m lies between the element corners 0.4 and 0.6 m",
        ),
        (
            "cohesive.mesh.x.fine_size=1.0",
            "cohesive.notch = 0.4 m lies between the element corners 0 and 1 m",
        ),
        (
            "cohesive.path_end=5.9",
            "cohesive.path_end = 5.9 m lies between the element corners 5.8 and 6 m",
        ),
        ("cohesive.mesh.x.growth=5.0", "cohesive.mesh.x.growth"),
        (
            "cohesive.law.tensile_strength=-1.0",
            "cohesive.law.tensile_strength",
        ),
    ] {
        let e = Scenario::from_toml_with(text, "bad", &[set.to_string()]).unwrap_err();
        assert!(e.message.contains(key), "{set}: {}", e.message);
    }
    for set in [
        "cohesive.notch=0.6",
        "cohesive.notch=0.0",
        "cohesive.path_end=5.8",
    ] {
        Scenario::from_toml_with(text, "corner", &[set.to_string()])
            .unwrap_or_else(|e| panic!("{set}: {e}"));
    }
    let e = Scenario::from_toml_with(text, "bad", &["cohesive.law.law=\"bilinear\"".to_string()])
        .unwrap_err();
    assert!(
        e.message.contains("linear") && e.message.contains("exponential"),
        "{}",
        e.message
    );
    let e = Scenario::from_toml_with(
        text,
        "bad",
        &["cohesive.insertion=\"sideways\"".to_string()],
    )
    .unwrap_err();
    assert!(
        e.message.contains("intrinsic") && e.message.contains("extrinsic"),
        "{}",
        e.message
    );
}

/// Dynamic hydraulic smoke (GN22, crack-mouth pressure ramp 5·10¹¹ Pa/s):
/// the mouth pressure follows the prescribed ramp exactly, the crack only
/// grows, in steps (quiet time steps between advances, measured 11 advancing
/// steps of 50, one with 2 advances), the log verifies, and the run writes
/// spectrum.csv.
#[test]
fn dynamic_hydraulic_smoke_advances_and_verifies() {
    let s = Scenario::from_toml(builtin("fem_dynamic_hydraulic_smoke").unwrap(), "dyn").unwrap();
    let (summary, log, dir) = common::run_logged(s, "cohesive-dyn");
    assert_eq!(summary.status, "completed");
    let quiet = log.ticks.iter().filter(|t| t.events.is_empty()).count();
    let advancing = log.ticks.len() - quiet;
    assert!(
        advancing >= 5 && quiet >= 5,
        "{advancing} advancing, {quiet} quiet steps"
    );
    for w in log.ticks.windows(2) {
        assert!(
            w[1].observables[0] >= w[0].observables[0],
            "the crack only grows"
        );
    }
    for t in &log.ticks {
        let want = (5e11 * t.time).min(1e8);
        assert!(
            (t.observables[2] - want).abs() <= 1e-9 * want,
            "ramp at t = {}",
            t.time
        );
    }
    assert_eq!(
        replay::verify(&log, Default::default()).unwrap().verdict,
        replay::Verdict::Identical
    );
    let spec = std::fs::read_to_string(dir.join("spectrum.csv")).unwrap();
    assert!(spec.starts_with("frequency,amplitude\n") && spec.lines().count() > 3);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The mechanical smoke (prescribed top-edge velocity, GN22) runs; the
/// opening at the mouth grows with the imposed displacement.
#[test]
fn dynamic_mechanical_smoke_opens_the_mouth() {
    let s = Scenario::from_toml(builtin("fem_dynamic_mechanical_smoke").unwrap(), "m").unwrap();
    let ticks = run(s);
    let last = ticks.last().unwrap();
    assert!(last.observables[1] > 1e-7, "CMOD {}", last.observables[1]);
}

/// The real `kgd_cohesive` (0.1 m segments, Δt = 0.1 s, t ≤ 16 s): L and
/// CMOD against K1–K2, p_cm against K3, over 4 s ≤ t ≤ 16 s. Measured
/// (release, 15 s CPU, 45 s wall on a busy 2-core machine, 240 m domain):
/// L/L_K1 − 1 in −1.2…+2.9 %, CMOD/CMOD_K2 − 1 in −0.3…+0.8 %, p_cm/p_K3 in
/// 0.804–0.821; advances per step: 0 in 101 steps, 1 in 59 (with the former
/// Δt = 0.2 s: −0.4…+4.1 %, −1.2…+0.3 %, 0.794–0.815; 0 in 24, 1 in 53, 2 in 3). Tolerances: L 8 %
/// (Δs = 0.1 m is 4 % of L at t = 4 s), CMOD 3 %, p_cm 25 %.
/// Long: run with `cargo test --release --test cohesive -- --ignored`.
#[test]
#[ignore]
fn kgd_cohesive_full_against_k1_k2() {
    let s = Scenario::from_toml(builtin("kgd_cohesive").unwrap(), "kgd").unwrap();
    let c = s.solver.cohesive().cloned().unwrap();
    let ticks = run(s);
    let mut multi = 0;
    for t in &ticks {
        if t.observables[3] >= 2.0 {
            multi += 1;
        }
        if t.time < 4.0 - 1e-9 {
            continue;
        }
        let kgd = kgd_reference(&c).unwrap();
        let (l, w, pk) = (
            kgd.length(t.time),
            kgd.cmod(t.time),
            kgd.mouth_pressure(t.time),
        );
        let (el, ew) = (t.observables[0] / l - 1.0, t.observables[1] / w - 1.0);
        eprintln!(
            "t = {:.1}: L {:+.3}, CMOD {:+.3}, p/p_K3 {:.3}, advances {}",
            t.time,
            el,
            ew,
            t.observables[2] / pk,
            t.observables[3]
        );
        assert!(el.abs() < 0.08, "t = {}: L error {el}", t.time);
        assert!(ew.abs() < 0.03, "t = {}: CMOD error {ew}", t.time);
        assert!(
            (t.observables[2] / pk - 1.0).abs() < 0.25,
            "t = {}: p_cm",
            t.time
        );
    }
    // The stepwise regime of the step rule (Δt ≤ Δs/(2V) over the window):
    // more steps without advance than with (measured 101 of 160); several
    // advances in one step are checked on the smoke at Δt = 0.4 s.
    let quiet = ticks.iter().filter(|t| t.observables[3] == 0.0).count();
    eprintln!("{multi} steps with several advances, {quiet} without");
    assert!(
        2 * quiet > ticks.len(),
        "{quiet} of {} steps quiet",
        ticks.len()
    );
}
