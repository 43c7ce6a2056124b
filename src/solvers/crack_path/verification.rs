//! Checks of the crack-path thin path against closed forms
//! (docs/validation-crack-path.md): Sneddon's opening of a Griffith crack
//! and Erdogan & Sih's kink angle.

use super::elastic::{Elastic, Loading, Material};
use super::tip::{self, TipRule};
use crate::numerics::tri::mesh::{CrackedDomain, MeshSizing, TriMesh, generate};

const MATERIAL: Material = Material {
    shear: 0.4,
    nu: 0.25,
};

/// A centre crack of half-length a = 1 along x in a W × W plate, a vertex at its centre.
fn griffith_mesh(width: f64, h_tip: f64) -> TriMesh {
    let c = 0.5 * width;
    let domain = CrackedDomain {
        width,
        height: width,
        crack: vec![[c - 1.0, c], [c, c], [c + 1.0, c]],
    };
    let sizing = MeshSizing {
        h_tip,
        h_crack: 2.5 * h_tip,
        h_far: 0.1 * width,
        grading: 0.2,
        min_angle_deg: 25.0,
    };
    generate(&domain, &sizing).unwrap()
}

/// Sneddon's opening errors of one solve, relative to w(0) = 4σa/E′.
#[derive(Debug, Clone, Copy)]
struct SneddonErrors {
    /// Largest error at the crack's nodes farther than `tip_zone` from both tips.
    profile: f64,
    /// Largest error at the nodes within `tip_zone` of a tip.
    near_tip: f64,
    /// Signed error of the CMOD (the opening at the centre).
    cmod: f64,
}

/// Sneddon (plane strain): w(x) = (4σ/E′) √(a² − x²) for a = 1, σ = 1.
fn sneddon_errors(sol: &Elastic, centre: f64, tip_zone: f64) -> SneddonErrors {
    let w0 = 4.0 / MATERIAL.plane_strain_modulus();
    let mut e = SneddonErrors {
        profile: 0.0,
        near_tip: 0.0,
        cmod: f64::NAN,
    };
    for (p, w) in sol.opening_profile() {
        let x = p[0] - centre;
        let exact = w0 * (1.0 - x * x).max(0.0).sqrt();
        let err = (w - exact).abs() / w0;
        if 1.0 - x.abs() > tip_zone {
            e.profile = e.profile.max(err);
        } else {
            e.near_tip = e.near_tip.max(err);
        }
        if x.abs() < 1e-12 {
            e.cmod = (w - w0) / w0;
        }
    }
    e
}

/// Solve the Griffith crack under σ_yy = 1 in a W × W plate at tip size h.
fn griffith(width: f64, h_tip: f64) -> (usize, SneddonErrors) {
    let mesh = griffith_mesh(width, h_tip);
    let sol = Elastic::solve(
        &mesh,
        MATERIAL,
        &Loading {
            far_field: [0.0, 1.0, 0.0],
            crack_pressure: 0.0,
        },
    )
    .unwrap();
    (mesh.elements.len(), sneddon_errors(&sol, 0.5 * width, 0.05))
}

/// Remote tension σ_yy = 1 and a crack pressure p = 1 give the same opening
/// (superposition, exact in the discrete problem too, since the uniform
/// field is in the P2 space), within round-off.
#[test]
fn remote_tension_and_crack_pressure_open_alike() {
    let mesh = griffith_mesh(20.0, 0.05);
    let tension = Elastic::solve(
        &mesh,
        MATERIAL,
        &Loading {
            far_field: [0.0, 1.0, 0.0],
            crack_pressure: 0.0,
        },
    )
    .unwrap();
    let pressure = Elastic::solve(
        &mesh,
        MATERIAL,
        &Loading {
            far_field: [0.0; 3],
            crack_pressure: 1.0,
        },
    )
    .unwrap();
    let w0 = 4.0 / MATERIAL.plane_strain_modulus();
    for ((_, a), (_, b)) in tension
        .opening_profile()
        .iter()
        .zip(pressure.opening_profile())
    {
        assert!((a - b).abs() < 1e-9 * w0, "{a} vs {b}");
    }
}

/// Sneddon's opening in an 80a × 80a plate.
///
/// Tolerances: away from the tips (beyond 0.05a) the P2 opening converges at
/// first order in h_tip (measured ratio 0.44–0.57 per halving), 0.22 % at
/// h_tip = 0.01a: bound 0.5 %. The CMOD converges to the finite plate's
/// value, which exceeds Sneddon's by about (πa/W)²/2 (measured: +2.7·10⁻³
/// at W = 40a, +4·10⁻⁴ at W = 80a): bound (πa/W)² = 1.5·10⁻³. Within 0.05a
/// of a tip the error falls as √h (the √r opening is not in the P2 space of
/// the tip element): it must only decrease.
#[test]
fn griffith_opening_matches_sneddon_and_converges() {
    let width = 80.0;
    let runs: Vec<SneddonErrors> = [0.04, 0.02, 0.01]
        .iter()
        .map(|&h| griffith(width, h).1)
        .collect();
    for w in runs.windows(2) {
        assert!(w[1].profile < 0.6 * w[0].profile, "first order: {runs:?}");
        assert!(w[1].near_tip < w[0].near_tip, "{runs:?}");
    }
    let fine = runs[2];
    assert!(fine.profile < 5e-3, "{fine:?}");
    assert!(
        fine.cmod.abs() < (std::f64::consts::PI / width).powi(2),
        "{fine:?}"
    );
}

/// The Sneddon table of docs/validation-crack-path.md (`--ignored --nocapture`).
#[test]
#[ignore = "prints the table of docs/validation-crack-path.md"]
fn griffith_table() {
    println!(
        "| W/a | h_tip/a | elements | profile error (beyond 0.05a) | error within 0.05a of a tip | CMOD error |"
    );
    println!("|---|---|---|---|---|---|");
    for (width, h_tip) in [
        (80.0, 0.04),
        (80.0, 0.02),
        (80.0, 0.01),
        (80.0, 0.005),
        (40.0, 0.01),
        (160.0, 0.01),
    ] {
        let (elements, e) = griffith(width, h_tip);
        println!(
            "| {width} | {h_tip} | {elements} | {:.2} % | {:.2} % | {:+.3} % |",
            100.0 * e.profile,
            100.0 * e.near_tip,
            100.0 * e.cmod
        );
    }
}

/// The kink of a straight crack of half-length a = 1 at angle β to a
/// uniaxial tension σ_yy = 1 in a W × W plate, by the tip rule at ring
/// radius r_c, h_tip = r_c/`rc_over_h`, grading 0.1 (elements of about
/// r_c/4 on the ring for r_c/h_tip = 8): (kink at the end tip, kink at the
/// start tip, hoop-maximum angle at the end tip, elements), degrees.
fn inclined_kink(
    beta_deg: f64,
    width: f64,
    ring_radius: f64,
    rc_over_h: f64,
) -> (f64, f64, f64, usize) {
    let c = 0.5 * width;
    let beta = beta_deg.to_radians();
    let d = [beta.sin(), beta.cos()];
    let domain = CrackedDomain {
        width,
        height: width,
        crack: vec![[c - d[0], c - d[1]], [c, c], [c + d[0], c + d[1]]],
    };
    let h_tip = ring_radius / rc_over_h;
    let sizing = MeshSizing {
        h_tip,
        h_crack: (4.0 * h_tip).min(0.1),
        h_far: 0.1 * width,
        grading: 0.1,
        min_angle_deg: 25.0,
    };
    let mesh = generate(&domain, &sizing).unwrap();
    let sol = Elastic::solve(
        &mesh,
        MATERIAL,
        &Loading {
            far_field: [0.0, 1.0, 0.0],
            crack_pressure: 0.0,
        },
    )
    .unwrap();
    let rule = TipRule {
        ring_radius,
        samples: 360,
        tensile_strength: 1.0,
    };
    let end = tip::evaluate(&sol, &mesh.tips[1], &rule).unwrap();
    let start = tip::evaluate(&sol, &mesh.tips[0], &rule).unwrap();
    (
        end.kink.to_degrees(),
        start.kink.to_degrees(),
        end.hoop_angle.to_degrees(),
        mesh.elements.len(),
    )
}

/// Erdogan & Sih's angle for a crack at β to the load: K_II/K_I = cot β, in degrees.
fn erdogan_sih_deg(beta_deg: f64) -> f64 {
    tip::erdogan_sih(1.0 / beta_deg.to_radians().tan()).to_degrees()
}

/// The fast kink check at r_c = 0.02a, h_tip = r_c/8 (35 000 elements):
/// β = 45° within 3° of Erdogan & Sih at both tips (measured +0.31°), and
/// a crack normal to the load (β = 90°, pure mode I) goes straight (within
/// 0.5°; measured −0.10° and −0.21°).
#[test]
fn kink_at_45_degrees_matches_erdogan_sih() {
    let es = erdogan_sih_deg(45.0);
    let (end, start, _, _) = inclined_kink(45.0, 40.0, 0.02, 8.0);
    assert!(
        (end - es).abs() < 3.0 && (start - es).abs() < 3.0,
        "{end}, {start} vs {es}"
    );
    let (end, start, _, _) = inclined_kink(90.0, 40.0, 0.02, 8.0);
    assert!(end.abs() < 0.5 && start.abs() < 0.5, "{end}, {start}");
}

/// Verification 2 of issue 23: β = 30°, 45°, 60° at r_c = 0.01a,
/// h_tip = r_c/8 (54 000 elements each) within 3° of Erdogan & Sih at both
/// tips (measured −2.54°, +0.12°, +1.92°; the bias is the T-stress read at
/// r_c, falling as √r_c: docs/validation-crack-path.md).
#[test]
#[ignore = "three solves of 54 000 elements"]
fn kink_angles_match_erdogan_sih() {
    for beta in [30.0, 45.0, 60.0] {
        let es = erdogan_sih_deg(beta);
        let (end, start, _, _) = inclined_kink(beta, 40.0, 0.01, 8.0);
        assert!(
            (end - es).abs() < 3.0 && (start - es).abs() < 3.0,
            "β = {beta}: {end}, {start} vs {es}"
        );
    }
}

/// The kink-angle table of docs/validation-crack-path.md (`--ignored --nocapture`).
#[test]
#[ignore = "prints the table of docs/validation-crack-path.md"]
fn kink_table() {
    println!(
        "| β | Erdogan & Sih | r_c/a | elements | kink (normal to σ₁), end tip | start tip | hoop maximum θ* | error |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for beta in [30.0, 45.0, 60.0, 90.0] {
        let es = erdogan_sih_deg(beta);
        for rc in [0.04, 0.02, 0.01, 0.005] {
            let (end, start, hoop, elements) = inclined_kink(beta, 40.0, rc, 8.0);
            println!(
                "| {beta}° | {es:.2}° | {rc} | {elements} | {end:.2}° | {start:.2}° | {hoop:.2}° | {:+.2}° |",
                end - es
            );
        }
    }
}
