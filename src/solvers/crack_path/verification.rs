//! Checks of the crack-path thin path against closed forms
//! (docs/validation-crack-path.md): Sneddon's opening of a Griffith crack,
//! Erdogan & Sih's kink angle and the edge crack's K_I.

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

/// An edge crack of length a = 1 from the left edge at mid-height of a
/// W × W plate under remote σ_yy = 1 on the top and bottom edges: the
/// mesh (mouth on the edge, one tip) and the solution.
fn edge_crack(width: f64, h_tip: f64) -> (TriMesh, Vec<([f64; 2], f64)>) {
    let c = 0.5 * width;
    let domain = CrackedDomain {
        width,
        height: width,
        crack: vec![[0.0, c], [1.0, c]],
    };
    let sizing = MeshSizing {
        h_tip,
        h_crack: 2.5 * h_tip,
        h_far: 0.1 * width,
        grading: 0.2,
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
    let profile = sol.opening_profile();
    (mesh, profile)
}

/// K_I of an edge crack from its opening near the tip, by displacement
/// extrapolation: the near-tip opening is w(r) = (8 K/E′) √(r/2π) (1 + O(r/a)),
/// so K(r) = E′ w √(2π/r) / 8 is fitted by K₀ + K₁ r (least squares) over
/// the crack's nodes at r ∈ [r_lo, r_hi] from the tip, and K₀ returned.
fn k_from_opening(profile: &[([f64; 2], f64)], tip: [f64; 2], r_lo: f64, r_hi: f64) -> f64 {
    let e_prime = MATERIAL.plane_strain_modulus();
    let pts: Vec<(f64, f64)> = profile
        .iter()
        .map(|(p, w)| ((p[0] - tip[0]).hypot(p[1] - tip[1]), *w))
        .filter(|&(r, _)| r >= r_lo && r <= r_hi)
        .map(|(r, w)| {
            (
                r,
                e_prime * w * (2.0 * std::f64::consts::PI / r).sqrt() / 8.0,
            )
        })
        .collect();
    let n = pts.len() as f64;
    let (sr, sk) = pts.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
    let (mr, mk) = (sr / n, sk / n);
    let (sxy, sxx) = pts.iter().fold((0.0, 0.0), |a, p| {
        (a.0 + (p.0 - mr) * (p.1 - mk), a.1 + (p.0 - mr).powi(2))
    });
    mk - sxy / sxx * mr
}

/// The edge crack in a semi-infinite plate: K_I = 1.1215 σ √(πa).
const EDGE_CRACK_FACTOR: f64 = 1.1215;

/// Tada's factor F(α) of an edge crack in a plate of width W under remote
/// tension, K_I = F σ √(πa), α = a/W (accurate to 0.5 % for any α; Tada,
/// Paris & Irwin, The Stress Analysis of Cracks Handbook):
/// F = √(2/(πα) tan(πα/2)) [0.752 + 2.02 α + 0.37 (1 − sin(πα/2))³] / cos(πα/2).
fn tada_edge_factor(alpha: f64) -> f64 {
    let b = 0.5 * std::f64::consts::PI * alpha;
    (b.tan() / b).sqrt() * (0.752 + 2.02 * alpha + 0.37 * (1.0 - b.sin()).powi(3)) / b.cos()
}

/// An edge notch (mouth on the boundary, one tip) in an 80a × 80a plate:
/// the mesh covers the plate, the crack's faces are duplicated up to the
/// boundary (two mouth nodes, one tip node), and K_I from the opening near
/// the tip is the edge crack's: 1.1215 σ √(πa) in a semi-infinite plate,
/// times F(a/W)/F(0) = 1.0042 at a/W = 1/80 (Tada; 1.0092 at 1/40, and the
/// W = 40a row of `edge_crack_table` is 0.66 % above the W = 80a one,
/// which confirms the width correction).
///
/// Tolerance 2 % at h_tip = 0.01a: the discretization error of K from the
/// opening, fitted over r ∈ [0.05a, 0.25a] beyond the √h-polluted tip
/// elements, is −3.4, −1.5, −1.1, −0.7 % at h_tip = 0.04, 0.02, 0.01,
/// 0.005a (`edge_crack_table`: converging, ratio 0.45–0.7 per halving),
/// plus the 0.5 % of Tada's formula; the error must also shrink from
/// h_tip = 0.02a to 0.01a.
#[test]
fn edge_crack_opening_gives_the_edge_crack_k() {
    let (mesh, profile) = edge_crack(80.0, 0.01);
    let area: f64 = (0..mesh.elements.len())
        .map(|e| mesh.triangle(e).area)
        .sum();
    assert!((area - 6400.0).abs() < 1e-9 * 6400.0);
    assert_eq!(mesh.tips.len(), 1);
    let mouth = mesh.crack_edges[0];
    assert_ne!(mouth.plus[0], mouth.minus[0], "two mouth nodes");
    assert_eq!(mesh.nodes[mouth.plus[0]], [0.0, 40.0]);
    let last = mesh.crack_edges[mesh.crack_edges.len() - 1];
    assert_eq!(last.plus[2], last.minus[2], "one tip node");
    assert!(
        profile[0].1 > 0.0 && profile[0].0 == [0.0, 40.0],
        "the mouth opens"
    );
    let exact = tada_edge_factor(1.0 / 80.0) * std::f64::consts::PI.sqrt();
    assert!((tada_edge_factor(1e-9) / EDGE_CRACK_FACTOR - 1.0).abs() < 1e-3);
    let err = |k: f64| k / exact - 1.0;
    let fine = err(k_from_opening(&profile, [1.0, 40.0], 0.05, 0.25));
    assert!(fine.abs() < 0.02, "K error {:+.2} %", 100.0 * fine);
    let (_, coarse) = edge_crack(80.0, 0.02);
    let coarse = err(k_from_opening(&coarse, [1.0, 40.0], 0.05, 0.25));
    assert!(fine.abs() < coarse.abs(), "converges: {coarse} then {fine}");
}

/// K from the opening of the edge crack at four tip sizes and two fit
/// windows, against Tada's finite-width value (`--ignored --nocapture`;
/// docs/validation-crack-path.md).
#[test]
#[ignore = "prints the edge-crack table of docs/validation-crack-path.md"]
fn edge_crack_table() {
    println!(
        "| W/a | h_tip/a | elements | K error, fit over r ∈ [0.05a, 0.25a] | fit over r ∈ [0.02a, 0.1a] |"
    );
    println!("|---|---|---|---|---|");
    for (w, h) in [
        (80.0, 0.04),
        (80.0, 0.02),
        (80.0, 0.01),
        (80.0, 0.005),
        (40.0, 0.01),
    ] {
        let exact = tada_edge_factor(1.0 / w) * std::f64::consts::PI.sqrt();
        let (mesh, profile) = edge_crack(w, h);
        let k1 = k_from_opening(&profile, [1.0, 0.5 * w], 0.05, 0.25);
        let k2 = k_from_opening(&profile, [1.0, 0.5 * w], 0.02, 0.1);
        println!(
            "| {w} | {h} | {} | {:+.2} % | {:+.2} % |",
            mesh.elements.len(),
            100.0 * (k1 / exact - 1.0),
            100.0 * (k2 / exact - 1.0)
        );
    }
}
