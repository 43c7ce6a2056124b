//! The crack-path solver as a user runs it (issue 23): the `[crack_path]`
//! section and its errors, the built-in `crack_path_kink` through the
//! kernel (Erdogan & Sih's kink, `crack_path.csv`), deterministic logs,
//! replay and `--verify`, and an edge notch (one tip).

#[path = "common/binary.rs"]
mod binary;
mod common;
use binary::{Scratch, rupture, text};

/// Erdogan & Sih's kink for a crack at β to the load: K_II/K_I = cot β,
/// θ = 2 arctan[(1 − √(1 + 8 (K_II/K_I)²)) / (4 K_II/K_I)] (degrees).
fn erdogan_sih_deg(beta_deg: f64) -> f64 {
    let r = 1.0 / beta_deg.to_radians().tan();
    (2.0 * ((1.0 - (1.0 + 8.0 * r * r).sqrt()) / (4.0 * r)).atan()).to_degrees()
}

/// The rows of `crack_path.csv` as numbers, after checking its header.
fn path_rows(csv: &str) -> Vec<Vec<f64>> {
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("advance,step,time,load,tip,x,y,kink_deg"),
        "{csv}"
    );
    lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect()
}

/// The built-in `name` run twice into run directories (`<temp>/rupture-<tag>-{a,b}-<pid>`):
/// it completes, the two logs are byte-identical, the log replays to its final
/// digest and `verify` re-runs it identically, also through the CLI's
/// `replay --verify`. Returns the first run's log and directory (the second
/// is removed).
fn deterministic_run(
    name: &str,
    tag: &str,
) -> (rupture::kernel::log::LogContents, std::path::PathBuf) {
    deterministic_run_with(name, &[], tag)
}

/// [`deterministic_run`] of the built-in `name` with `key=value` overrides.
fn deterministic_run_with(
    name: &str,
    sets: &[&str],
    tag: &str,
) -> (rupture::kernel::log::LogContents, std::path::PathBuf) {
    let scenario = || common::builtin_with(name, sets);
    let (summary, log, dir) = common::run_logged(scenario(), &format!("{tag}-a"));
    assert_eq!(summary.status, "completed");
    let (_, _, dir_b) = common::run_logged(scenario(), &format!("{tag}-b"));
    let a = std::fs::read(dir.join("events.rlog")).unwrap();
    let b = std::fs::read(dir_b.join("events.rlog")).unwrap();
    assert!(a == b, "byte-identical logs");
    let _ = std::fs::remove_dir_all(&dir_b);
    common::assert_replays(&log);
    let o = rupture(&["replay", dir.to_str().unwrap(), "--verify"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("identical:"), "{}", text(&o));
    (log, dir)
}

/// The built-in, twice into run directories: byte-identical logs; the log
/// replays to its final digest and `verify` re-runs it identically (also
/// through the CLI); the event sequence is pinned by a reviewed snapshot;
/// `crack_path.csv` has one row per rupture event, at the load of its tick,
/// the advances alternate between the two tips, each first kink lies within
/// 3° of Erdogan & Sih's −53.13° (r_c = 0.05a, docs/validation-crack-path.md:
/// −51.4° and −52.1°), and each new tip lies Δs = 0.2 m from the one before.
#[test]
fn kink_run_is_deterministic_verifies_and_kinks_like_erdogan_sih() {
    let (log, dir) = deterministic_run("crack_path_kink", "crack-path");

    let sidecar: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("crack_path.columns.json")).unwrap(),
    )
    .unwrap();
    let units: Vec<&str> = sidecar["columns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["unit"].as_str().expect("every column has a unit"))
        .collect();
    assert_eq!(units, ["1", "1", "s", "1", "1", "m", "m", "deg"]);
    let events: Vec<_> = log.ticks.iter().flat_map(|t| &t.events).collect();
    let rows = path_rows(&std::fs::read_to_string(dir.join("crack_path.csv")).unwrap());
    assert_eq!(rows.len(), events.len());
    assert!(rows.len() >= 4);
    let es = erdogan_sih_deg(45.0);
    for tip in [0.0, 1.0] {
        let mine: Vec<&Vec<f64>> = rows.iter().filter(|r| r[4] == tip).collect();
        assert!(mine.len() >= 2, "tip {tip}");
        assert!(
            (mine[0][7] - es).abs() < 3.0,
            "tip {tip}: first kink {} vs {es}",
            mine[0][7]
        );
        for w in mine.windows(2) {
            let d = (w[1][5] - w[0][5]).hypot(w[1][6] - w[0][6]);
            assert!((d - 0.2).abs() < 1e-12, "advance length {d}");
            assert!(w[1][7].abs() < 5.0, "straight after the kink: {}", w[1][7]);
        }
    }
    for (r, e) in rows.iter().zip(&events) {
        let tick = &log.ticks[r[1] as usize - 1];
        assert_eq!(r[3], tick.load);
        assert_eq!(r[4], e.element as f64);
    }
    let lines: Vec<String> = log
        .ticks
        .iter()
        .flat_map(|t| {
            t.events.iter().map(move |e| {
                format!(
                    "tick {} load {:.6} it {} tip {} sigma1/f_t {:.4} advances {}",
                    t.tick,
                    t.load,
                    e.iteration,
                    e.element,
                    e.stress / e.threshold,
                    e.damage_after
                )
            })
        })
        .collect();
    common::assert_snapshot("crack_path_kink_events", &lines);
    let _ = std::fs::remove_dir_all(&dir);
}

/// An edge notch from the left edge (mouth on x = 0, at 30° into the
/// domain) is one tip: one rupturable element, one tip column pair, a path
/// that starts at the notch's tip and keeps its mouth on the edge.
#[test]
fn an_edge_notch_has_one_tip_and_runs() {
    let s = common::builtin_with(
        "crack_path_kink",
        &[
            "crack_path.notch={ at = \"mouth\", x = 0.0, y = 4.0, length = 1.0, angle_deg = 30.0 }",
            "crack_path.max_advances=2",
            "crack_path.fields=\"end\"",
        ],
    );
    let mut sim = rupture::simulation::Simulation::new(s).unwrap();
    assert_eq!(rupture::kernel::Handler::element_count(&*sim.handler), 1);
    assert_eq!(
        rupture::kernel::Handler::observable_names(&*sim.handler),
        ["crack_length", "advances", "tip0_x", "tip0_y"]
    );
    let mut ticks = Vec::new();
    sim.run(&mut ticks).unwrap();
    let events: Vec<_> = ticks.iter().flat_map(|t| &t.events).collect();
    assert_eq!(events.len(), 2, "two advances of the one tip");
    assert!(events.iter().all(|e| e.element == 0));
    let obs = rupture::kernel::Handler::observables(&*sim.handler);
    assert!((obs[0] - 1.4).abs() < 1e-12, "length {}", obs[0]);
    // The tip went on from (cos 30°, 4 + sin 30°), away from the mouth.
    assert!(obs[2] > 30f64.to_radians().cos(), "{obs:?}");
}

/// A scenario file from the built-in with `from` replaced by `to`.
fn variant(from: &str, to: &str) -> String {
    let text = rupture::scenario::builtin("crack_path_kink").unwrap();
    assert_eq!(text.matches(from).count(), 1, "{from}");
    text.replace(from, to)
}

/// `rupture validate` and `rupture run` refuse a bad `[crack_path]` with
/// status 2 before writing anything; the message names the file and the key
/// and says what would be valid.
fn refused(tag: &str, body: &str, wants: &[&str]) {
    let dir = Scratch::new("crack-path", tag);
    let file = dir.join(format!("{tag}.toml"));
    std::fs::write(&file, body).unwrap();
    let o = rupture(&["validate", file.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let m = text(&o);
    assert!(m.contains(file.to_str().unwrap()), "names the file: {m}");
    for w in wants {
        assert!(m.contains(w), "{tag}: wants {w:?} in {m}");
    }
    let out = dir.join("out");
    let o = rupture(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(!out.exists(), "nothing written for a bad scenario");
}

#[test]
fn bad_crack_path_values_are_refused_naming_the_key() {
    refused(
        "unknown",
        &variant("delta_s = 0.2   ", "delta_s = 0.2\ndelta = 1.0   "),
        &["unknown field `delta`", "`delta_s`", "line"],
    );
    refused(
        "outside",
        &variant(
            "x = 4.0, y = 4.0, length = 2.0",
            "x = 7.5, y = 4.0, length = 2.0",
        ),
        &[
            "crack_path.notch",
            "inside the 8 × 8 rectangle",
            "2·ring_radius = 0.1",
        ],
    );
    refused(
        "mouth",
        &variant("at = \"centre\", x = 4.0", "at = \"mouth\", x = 4.0"),
        &["crack_path.notch.x", "on an edge", "notch.at = \"centre\""],
    );
    refused(
        "mouth-out",
        &variant(
            "at = \"centre\", x = 4.0, y = 4.0, length = 2.0, angle_deg = 45.0",
            "at = \"mouth\", x = 0.0, y = 4.0, length = 2.0, angle_deg = 180.0",
        ),
        &["crack_path.notch", "2·ring_radius"],
    );
    refused(
        "anchor",
        &variant("at = \"centre\"", "at = \"middle\""),
        &["unknown variant `middle`", "centre", "mouth"],
    );
    refused(
        "ring",
        &variant("h_tip = 0.00625", "h_tip = 0.02"),
        &["crack_path.mesh.h_tip", "ring_radius/2 = 0.025"],
    );
    refused(
        "order",
        &variant("h_crack = 0.05", "h_crack = 0.005"),
        &["crack_path.mesh", "h_tip ≤ h_crack ≤ h_far"],
    );
    refused(
        "angle",
        &variant("min_angle_deg = 25.0", "min_angle_deg = 35.0"),
        &["crack_path.mesh.min_angle_deg", "(0, 30]"],
    );
    refused(
        "poisson",
        &variant("poisson = 0.25", "poisson = 0.5"),
        &["crack_path.poisson", "(−1, 0.5)"],
    );
    refused(
        "modulus",
        &variant("youngs_modulus = 1.0e10", "youngs_modulus = -1.0"),
        &["crack_path.youngs_modulus", "> 0"],
    );
    refused(
        "unit",
        &variant("delta_s = 0.2   ", "delta_s = \"0.2 s\"   "),
        &["delta_s", "length"],
    );
    refused(
        "advances",
        &variant("max_advances = 4", "max_advances = 0"),
        &["crack_path.max_advances", "[1, 100000]"],
    );
    refused(
        "compressive",
        &variant("sigma_H = 1.0e6", "sigma_H = -1.0e6"),
        &["crack_path.sigma_H", "tension positive"],
    );
    refused(
        "fields",
        &variant("delta_s = 0.2   ", "delta_s = 0.2\nfields = \"all\"   "),
        &["unknown variant `all`", "every-remesh", "end"],
    );
    refused(
        "remesh",
        &variant(
            "min_angle_deg = 25.0",
            "min_angle_deg = 25.0\nremesh = \"patch\"",
        ),
        &["unknown variant `patch`", "global", "local"],
    );
}

/// `crack_path.mesh.remesh`: `rupture validate` prints the default
/// ("local") in the resolved scenario, so a run's log names its choice, and
/// "global" is accepted and printed back.
#[test]
fn the_remesh_choice_is_printed_by_validate() {
    let dir = Scratch::new("crack-path", "remesh-choice");
    for (body, want) in [
        (
            variant("min_angle_deg = 25.0", "min_angle_deg = 25.0"),
            "remesh = \"local\"",
        ),
        (
            variant(
                "min_angle_deg = 25.0",
                "min_angle_deg = 25.0\nremesh = \"global\"",
            ),
            "remesh = \"global\"",
        ),
    ] {
        let file = dir.join("remesh.toml");
        std::fs::write(&file, body).unwrap();
        let o = rupture(&["validate", file.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(0), "{}", text(&o));
        assert!(text(&o).contains(want), "wants {want:?} in {}", text(&o));
    }
}

/// A scenario file from the built-in `crack_path_saturated` with `from` replaced by `to`.
fn saturated_variant(from: &str, to: &str) -> String {
    let text = rupture::scenario::builtin("crack_path_saturated").unwrap();
    assert_eq!(text.matches(from).count(), 1, "{from}");
    text.replace(from, to)
}

/// `[crack_path.saturated]`: every bad value refused through the CLI, the
/// message naming the key and the valid range; the extremal drive refused.
#[test]
fn bad_saturated_values_are_refused_naming_the_key() {
    let mobility = "mobility = 1.0e-13  ";
    refused(
        "sat-mobility",
        &saturated_variant(mobility, "mobility = 0.0  "),
        &["crack_path.saturated.mobility", "> 0", "nearly impermeable"],
    );
    refused(
        "sat-unit",
        &saturated_variant(mobility, "mobility = \"1.0e-13 Pa\"  "),
        &["mobility"],
    );
    refused(
        "sat-alpha",
        &saturated_variant("biot_coefficient = 1.0", "biot_coefficient = 1.5"),
        &["crack_path.saturated.biot_coefficient", "(0, 1]"],
    );
    refused(
        "sat-modulus",
        &saturated_variant(mobility, "mobility = 1.0e-13\nbiot_modulus = -1.0  "),
        &["crack_path.saturated.biot_modulus", "> 0"],
    );
    refused(
        "sat-twice",
        &saturated_variant(
            "drained = [\"bottom\", \"top\"]",
            "drained = [\"top\", \"top\"]",
        ),
        &["crack_path.saturated.drained", "twice"],
    );
    refused(
        "sat-side",
        &saturated_variant("drained = [\"bottom\", \"top\"]", "drained = [\"front\"]"),
        &["unknown variant `front`", "bottom", "left"],
    );
    refused(
        "sat-unknown",
        &saturated_variant(mobility, "mobility = 1.0e-13\npermeability = 1.0  "),
        &["unknown field `permeability`", "`mobility`"],
    );
    refused(
        "sat-extremal",
        &saturated_variant(
            "mode = \"schedule\"\ninitial = 0.0\nincrement = 0.1\ndt = 10.0                    # s per tick (one backward-Euler step)\nticks = 12",
            "mode = \"quasistatic-extremal\"",
        ),
        &["drive.mode", "\"schedule\""],
    );
}

/// The built-in `crack_path_saturated` (the Biot medium stepped by the
/// schedule), twice into run directories: byte-identical logs; the log
/// replays to its final digest and `verify` re-runs it identically (also
/// through the CLI); the event sequence is pinned by a reviewed snapshot;
/// the advances happen at schedule ticks (time = step × 10 s, load = step ×
/// 0.1) and `crack_path.csv` and `tip.csv` agree on them.
#[test]
fn saturated_run_is_deterministic_and_verifies() {
    let (log, dir) = deterministic_run("crack_path_saturated", "crack-path-sat");
    let rows = path_rows(&std::fs::read_to_string(dir.join("crack_path.csv")).unwrap());
    let events: Vec<_> = log.ticks.iter().flat_map(|t| &t.events).collect();
    assert_eq!(rows.len(), events.len());
    assert!(rows.len() >= 2);
    let tip = std::fs::read_to_string(dir.join("tip.csv")).unwrap();
    for (r, line) in rows.iter().zip(tip.lines().skip(1)) {
        let t: Vec<f64> = line.split(',').map(|v| v.parse().unwrap()).collect();
        assert_eq!([t[0], t[2], t[4], t[5]], [r[1], r[2], r[5], r[6]]);
        assert!((r[2] - 10.0 * r[1]).abs() < 1e-9 && (r[3] - 0.1 * r[1]).abs() < 1e-9);
    }
    let lines: Vec<String> = log
        .ticks
        .iter()
        .flat_map(|t| {
            t.events.iter().map(move |e| {
                format!(
                    "tick {} time {} load {:.6} it {} tip {} sigma1/f_t {:.4} advances {}",
                    t.tick,
                    t.time,
                    t.load,
                    e.iteration,
                    e.element,
                    e.stress / e.threshold,
                    e.damage_after
                )
            })
        })
        .collect();
    common::assert_snapshot("crack_path_saturated_events", &lines);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A scenario file from the built-in `crack_path_kgd_smoke` with `from` replaced by `to`.
fn hydraulic_variant(from: &str, to: &str) -> String {
    let text = rupture::scenario::builtin("crack_path_kgd_smoke").unwrap();
    assert_eq!(text.matches(from).count(), 1, "{from}");
    text.replace(from, to)
}

/// `[crack_path.hydraulic]`: every bad value refused through the CLI, the
/// message naming the key and what would be valid.
#[test]
fn bad_hydraulic_values_are_refused_naming_the_key() {
    let injection = "injection = 2.0e-4  ";
    refused(
        "hyd-injection",
        &hydraulic_variant(injection, "injection = -1.0  "),
        &["crack_path.hydraulic.injection", "≥ 0"],
    );
    refused(
        "hyd-viscosity",
        &hydraulic_variant("viscosity = 1.0e-3  ", "viscosity = 0.0  "),
        &["crack_path.hydraulic.viscosity", "> 0"],
    );
    refused(
        "hyd-strength",
        &hydraulic_variant(
            "tensile_strength = 1.0e6, fracture",
            "tensile_strength = 2.0e6, fracture",
        ),
        &["crack_path.hydraulic.law", "crack_path.tensile_strength"],
    );
    refused(
        "hyd-clamped",
        &hydraulic_variant(
            "clamped = [\"bottom\", \"right\", \"top\", \"left\"]",
            "clamped = []",
        ),
        &["crack_path.hydraulic.clamped", "at least one side"],
    );
    refused(
        "hyd-twice",
        &hydraulic_variant(
            "clamped = [\"bottom\", \"right\", \"top\", \"left\"]",
            "clamped = [\"top\", \"top\"]",
        ),
        &["crack_path.hydraulic.clamped", "twice"],
    );
    refused(
        "hyd-unknown",
        &hydraulic_variant(injection, "injection = 2.0e-4\nrate = 1.0  "),
        &["unknown field `rate`", "`injection`"],
    );
    let text = rupture::scenario::builtin("crack_path_kgd_smoke").unwrap();
    let start = text.find("[crack_path.saturated]").unwrap();
    let end = text.find("[crack_path.hydraulic]").unwrap();
    let dry = format!("{}{}", &text[..start], &text[end..]);
    refused(
        "hyd-dry",
        &dry,
        &["[crack_path.hydraulic] needs [crack_path.saturated]"],
    );
}

/// A scenario file from the built-in `crack_path_kgd_half_smoke` with `from` replaced by `to`.
fn half_variant(from: &str, to: &str) -> String {
    let text = rupture::scenario::builtin("crack_path_kgd_half_smoke").unwrap();
    assert_eq!(text.matches(from).count(), 1, "{from}");
    text.replace(from, to)
}

/// `crack_path.hydraulic.symmetry`: a side listed twice, a side both
/// symmetry and clamped, both symmetry and drained, a symmetry top or
/// bottom under `edge_velocity`, and no clamped side are refused through
/// the CLI, the message naming the key.
#[test]
fn bad_symmetry_sides_are_refused_naming_the_key() {
    let symmetry = "symmetry = [\"left\"]";
    let clamped = "clamped = [\"bottom\", \"right\", \"top\"]";
    refused(
        "sym-twice",
        &half_variant(symmetry, "symmetry = [\"left\", \"left\"]"),
        &["crack_path.hydraulic.symmetry", "twice"],
    );
    refused(
        "sym-clamped",
        &half_variant(
            clamped,
            "clamped = [\"bottom\", \"right\", \"top\", \"left\"]",
        ),
        &[
            "crack_path.hydraulic.symmetry",
            "crack_path.hydraulic.clamped",
        ],
    );
    refused(
        "sym-drained",
        &half_variant(
            "drained = [\"bottom\", \"right\", \"top\"]",
            "drained = [\"bottom\", \"right\", \"top\", \"left\"]",
        ),
        &[
            "crack_path.hydraulic.symmetry",
            "crack_path.saturated.drained",
            "impervious",
        ],
    );
    refused(
        "sym-edge-velocity",
        &half_variant(
            &format!("{clamped}\n{symmetry}"),
            "clamped = [\"right\"]\nsymmetry = [\"left\", \"top\"]\nedge_velocity = { velocity = 1.0, length = 1.0 }",
        ),
        &[
            "crack_path.hydraulic.edge_velocity",
            "crack_path.hydraulic.symmetry",
        ],
    );
    refused(
        "sym-unclamped",
        &half_variant(clamped, "clamped = []"),
        &["crack_path.hydraulic.clamped", "at least one side"],
    );
    // A tip needs r_c (not 2 r_c) from a symmetry side: 0.4 m from the
    // mirror plane is valid (the built-in), 0.25 m < r_c = 0.3 m is not.
    refused(
        "sym-short",
        &half_variant("length = 0.4", "length = 0.25"),
        &["crack_path.notch", "ring_radius"],
    );
    // A mirror plane carries no shear: a far field rotated by 30° puts
    // σ_xy on it; the half of a centre notch runs normal to the plane.
    refused(
        "sym-shear",
        &half_variant(
            "sigma_H = 0.0                # no confining stress\nsigma_h = 0.0",
            "sigma_H = -5.0e6\nsigma_h = -2.0e6\nsigma_H_angle_deg = 30.0",
        ),
        &["crack_path.sigma_H_angle_deg", "\"left\"", "shear stress"],
    );
    refused(
        "sym-inclined",
        &half_variant("angle_deg = 0.0 }", "angle_deg = 30.0 }"),
        &[
            "crack_path.notch.angle_deg",
            "symmetry side \"left\"",
            "(give 0)",
        ],
    );
    // σ_H along the mirror's normal (90°: no shear) is a mirror problem.
    let rotated = half_variant(
        "sigma_H = 0.0                # no confining stress\nsigma_h = 0.0",
        "sigma_H = -5.0e6\nsigma_h = -2.0e6\nsigma_H_angle_deg = 90.0",
    );
    rupture::scenario::Scenario::from_toml(&rotated, "rotated").unwrap();
}

/// States the model cannot start from: a dry notch whose faces the far field
/// presses together (no face contact), and a saturated medium whose
/// effective stress at rest, σ_far·load + α p₀, already reaches f_t
/// everywhere.
#[test]
fn states_that_would_break_or_interpenetrate_at_rest_are_refused() {
    refused(
        "dry-closing",
        &variant(
            "sigma_h = 0.0                # uniaxial",
            "sigma_h = -3.0e6",
        ),
        &["crack_path.sigma_h", "presses the faces", "no contact"],
    );
    refused(
        "pore-pressure-at-rest",
        &half_variant(
            "initial_pressure = 0.0       # Pa",
            "initial_pressure = 2.0e6",
        ),
        &[
            "crack_path.saturated.initial_pressure",
            "already breaks",
            "σ′₁ = 2.000000e6 Pa",
        ],
    );
    // The same p₀ held by a compressive in-situ stress is a valid state.
    let held = half_variant(
        "initial_pressure = 0.0       # Pa",
        "initial_pressure = 2.0e6",
    )
    .replace(
        "sigma_H = 0.0                # no confining stress\nsigma_h = 0.0",
        "sigma_H = -3.0e6\nsigma_h = -3.0e6",
    );
    rupture::scenario::Scenario::from_toml(&held, "held").unwrap();
}

/// A dry edge crack from a corner at 45° under σ_yy: past the first kink
/// (≈ −52°, towards the horizontal) a positive T-stress makes the radial
/// stress at the hoop maximum θ* exceed the hoop stress on the third
/// advance; "normal to σ₁" read literally then turned the crack by +78°
/// and back by −68° (where θ* was −9°). The advance is normal to the
/// principal axis nearer the hoop direction (tip module docs): every later
/// kink stays within 20° of straight on, and the path gets no zigzag.
#[test]
fn a_corner_crack_does_not_zigzag_where_the_radial_stress_wins() {
    let dir = Scratch::new("crack-path", "corner");
    let out = dir.join("out");
    let o = rupture(&[
        "run",
        "crack_path_kink",
        "--set",
        "crack_path.notch={ at = \"mouth\", x = 0.0, y = 0.0, length = 2.0, angle_deg = 45.0 }",
        "--set",
        "crack_path.max_advances=6",
        "--set",
        "crack_path.fields=\"end\"",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let rows = path_rows(&std::fs::read_to_string(out.join("crack_path.csv")).unwrap());
    assert_eq!(rows.len(), 6, "{rows:?}");
    assert!(
        (-60.0..-45.0).contains(&rows[0][7]),
        "first kink {}",
        rows[0][7]
    );
    for r in &rows[1..] {
        assert!(r[7].abs() < 20.0, "advance {}: kink {}°", r[0], r[7]);
    }
}

/// The hydraulic crack-path model as a user runs it, small: the built-in
/// `crack_path_kgd_smoke` in a 16 m square for its first tick (0.2 s, both
/// tips advance): byte-identical logs, replay digest and `--verify` (also
/// through the CLI, which re-runs the scenario stored in the run directory
/// with its overrides); `tip.csv` has one row per advance at t = 0.2 s with
/// a positive mouth pressure and CMOD, and the cohesive front at least the
/// released notch's half-length (0.4 m, less the front's interpolation).
#[test]
fn hydraulic_run_is_deterministic_and_verifies() {
    let sets = [
        "crack_path.width=16.0",
        "crack_path.height=16.0",
        "crack_path.notch.x=8.0",
        "crack_path.notch.y=8.0",
        "crack_path.mesh.h_far=2.0",
        "drive.end_time=0.2",
    ];
    let (log, dir) = deterministic_run_with("crack_path_kgd_smoke", &sets, "crack-path-hyd");
    let events: Vec<_> = log.ticks.iter().flat_map(|t| &t.events).collect();
    assert!(events.len() >= 2, "both tips advance in the first tick");
    let tip = std::fs::read_to_string(dir.join("tip.csv")).unwrap();
    let mut lines = tip.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), events.len(), "{tip}");
    for r in &rows {
        assert!((r[col("time")] - 0.2).abs() < 1e-12, "{tip}");
        assert!(r[col("mouth_pressure")] > 0.0, "{tip}");
        assert!(r[col("cmod")] > 0.0, "{tip}");
        assert!(r[col("crack_length_cohesive")] > 0.39, "{tip}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `crack_path_dynamic_hydraulic_smoke` (issue 23, verification 6: GN22 with
/// advance and remeshing), twice into run directories: byte-identical logs,
/// the log replays and `--verify` re-runs it identically, and it advances.
#[test]
fn dynamic_hydraulic_run_is_deterministic() {
    let (log, dir) = deterministic_run("crack_path_dynamic_hydraulic_smoke", "crack-path-dyn");
    let events: usize = log.ticks.iter().map(|t| t.events.len()).sum();
    assert!(events >= 5, "{events} advances");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A scenario file from the built-in `crack_path_dynamic_hydraulic_smoke` with `from` replaced by `to`.
fn dynamic_variant(from: &str, to: &str) -> String {
    let text = rupture::scenario::builtin("crack_path_dynamic_hydraulic_smoke").unwrap();
    assert_eq!(text.matches(from).count(), 1, "{from}");
    text.replace(from, to)
}

/// The dynamic analysis's keys (`analysis`, `density`, `beta1`, `beta2`)
/// and the drives (`mouth_pressure`, `edge_velocity`): every bad value
/// refused through the CLI, the message naming the key and what is valid.
#[test]
fn bad_dynamic_values_are_refused_naming_the_key() {
    let density = "density = 2400.0 ";
    refused(
        "dyn-density",
        &dynamic_variant(density, "density = -1.0 "),
        &["crack_path.density", "≥ 0"],
    );
    refused(
        "dyn-no-density",
        &dynamic_variant(density, "# "),
        &["crack_path.density", "needs"],
    );
    refused(
        "dyn-beta",
        &dynamic_variant(density, "beta1 = 0.4\ndensity = 2400.0 "),
        &["crack_path.beta1", "[0.5"],
    );
    refused(
        "dyn-quasistatic",
        &dynamic_variant("analysis = \"dynamic\"", "analysis = \"quasistatic\""),
        &["crack_path.density", "dynamic analysis"],
    );
    refused(
        "dyn-analysis",
        &dynamic_variant("analysis = \"dynamic\"", "analysis = \"implicit\""),
        &["unknown variant `implicit`", "`dynamic`"],
    );
    refused(
        "dyn-injection",
        &dynamic_variant(
            "viscosity = 1.0e-3",
            "injection = 1.0e-4\nviscosity = 1.0e-3",
        ),
        &["crack_path.hydraulic.mouth_pressure", "injection must be 0"],
    );
    refused(
        "dyn-rate",
        &dynamic_variant("rate = 5.0e11", "rate = -5.0e11"),
        &["crack_path.hydraulic.mouth_pressure.rate", "> 0"],
    );
    refused(
        "dyn-edge",
        &dynamic_variant(
            "clamped = [\"right\"]",
            "clamped = [\"right\", \"top\"]\nedge_velocity = { velocity = 1.0, length = 0.02 }",
        ),
        &["crack_path.hydraulic.edge_velocity", "must not list Top"],
    );
    refused(
        "dyn-direction",
        &dynamic_variant(
            "direction = \"sigma1\"         #",
            "direction = \"curved\" #",
        ),
        &["unknown variant `curved`", "`sigma1`"],
    );
    let text = rupture::scenario::builtin("crack_path_saturated").unwrap();
    refused(
        "dyn-dry",
        &text.replace(
            "[crack_path]\n",
            "[crack_path]\nanalysis = \"dynamic\"\ndensity = 2400.0\n",
        ),
        &["crack_path.analysis", "needs [crack_path.hydraulic]"],
    );
}
