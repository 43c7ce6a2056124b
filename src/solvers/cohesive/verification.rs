//! Continuum checks against closed-form solutions: Terzaghi consolidation
//! (PHYSICS.md §6) and Sneddon's pressurised crack.

#![allow(clippy::needless_range_loop)] // index loops mirror the element-matrix formulas

use super::mesh::{Grading, Mesh};
use super::system::{Biot, Dofs, Entries, Material, StepInput, StepSolver};

/// Terzaghi's series p/p₀ = Σ (2/M) sin(M z/H) e^{−M² T_v}, M = (2n+1)π/2, z from the drained face.
fn terzaghi(z_over_h: f64, tv: f64) -> f64 {
    (0..200)
        .map(|n| {
            let m = (2 * n + 1) as f64 * std::f64::consts::FRAC_PI_2;
            2.0 / m * (m * z_over_h).sin() * (-m * m * tv).exp()
        })
        .sum()
}

/// Oedometer column (1 × 20 Q9/Q4 elements, height H = 1 m, width 0.1 m):
/// u_x = 0 everywhere, u_y = 0 at the bottom, a step load σ₀ on the top,
/// drained top (p = 0), impervious elsewhere, incompressible constituents.
/// A first step of Δt = 10⁻⁸ H²/c gives the undrained state p = σ₀ (B = 1);
/// then backward Euler with ΔT_v = 10⁻³. c = (k/μ)(λ + 2G).
/// Measured max |p − p_Terzaghi|/σ₀ over the corner nodes: T_v = 0.02:
/// 6.4·10⁻³, 0.1: 1.3·10⁻³, 0.3: 6.1·10⁻⁴, 0.6: 4.6·10⁻⁴. The early error is the
/// boundary layer at the drained face (√(c t) = 0.14 H spans ~3 elements) plus
/// the O(Δt) backward-Euler error; tolerances 3·10⁻² at T_v = 0.02 and 5·10⁻³ after.
#[test]
fn terzaghi_consolidation() {
    let (g, nu, mob, sigma0) = (1e7, 0.25, 1e-9, 1e5);
    let mesh = Mesh::new(&Grading::uniform(0.1, 1), &Grading::uniform(1.0, 20));
    let sys = Biot::new(
        mesh.clone(),
        Material {
            shear: g,
            nu,
            mobility: mob,
            density: 2000.0,
        },
        false,
    );
    let (lambda, _) = super::continuum::lame(g, nu);
    let c = mob * (lambda + 2.0 * g);
    let mut u_fixed = vec![false; mesh.u_dofs()];
    for node in 0..mesh.nodes() {
        u_fixed[2 * node] = true;
        if node / mesh.gx == 0 {
            u_fixed[2 * node + 1] = true;
        }
    }
    let mut p_fixed = vec![false; mesh.p_nodes()];
    for i in 0..=mesh.nex {
        p_fixed[mesh.ney * (mesh.nex + 1) + i] = true;
    }
    let dofs = Dofs::new(&u_fixed, &p_fixed);
    let mut f_u = vec![0.0; mesh.u_dofs()];
    let top = mesh.gy - 1;
    for (a, w) in super::interface::lumped_weights(0.1).iter().enumerate() {
        f_u[2 * mesh.node(a, top) + 1] -= sigma0 * w;
    }
    let zeros_u = vec![0.0; mesh.u_dofs()];
    let zeros_p = vec![0.0; mesh.p_nodes()];
    let empty = Entries::new();
    let t_ref = 1.0 / c;
    let mut u = zeros_u.clone();
    let step = |u: &mut Vec<f64>, dt: f64| -> Vec<f64> {
        let mut s = StepSolver::new(&sys, dofs.clone(), 0.0, dt);
        let w: Vec<f64> = u.iter().map(|x| -x / dt).collect();
        let inp = StepInput {
            f_u: &f_u,
            f_p: &zeros_p,
            z: &zeros_u,
            w: &w,
            u_presc: &zeros_u,
            p_presc: &zeros_p,
            springs: &[],
            crack_flow: &empty,
        };
        let (un, p) = s.solve(&sys, &inp).unwrap();
        *u = un;
        p
    };
    let p = step(&mut u, 1e-8 * t_ref);
    // The drained face's layer √(c·10⁻⁸ t_ref) is far thinner than an
    // element, which the Q4 pressure cannot resolve: the undrained state
    // shows the classical spurious oscillation near the face (measured
    // up to 7 % at the node next to it); below mid-depth p = σ₀ to 10⁻³.
    for k in 0..mesh.p_nodes() {
        let y = mesh.node_xy(mesh.p_node_to_node(k))[1];
        if y < 0.5 {
            assert!(
                (p[k] / sigma0 - 1.0).abs() < 1e-3,
                "undrained p({y}) = {}",
                p[k]
            );
        }
    }
    let dtv = 1e-3;
    let mut tv = 0.0;
    let checks = [(0.02, 3e-2), (0.1, 5e-3), (0.3, 5e-3), (0.6, 5e-3)];
    let mut next = 0;
    while next < checks.len() {
        let p = step(&mut u, dtv * t_ref);
        tv += dtv;
        if (tv - checks[next].0).abs() < 1e-9 {
            let mut worst: f64 = 0.0;
            for k in 0..mesh.p_nodes() {
                let y = mesh.node_xy(mesh.p_node_to_node(k))[1];
                let exact = terzaghi(1.0 - y, tv);
                worst = worst.max((p[k] / sigma0 - exact).abs());
            }
            eprintln!("Terzaghi T_v = {tv}: max error {worst:e}");
            assert!(worst < checks[next].1, "T_v = {tv}: error {worst}");
            next += 1;
        }
    }
}

/// The displacement of the quarter model of a crack of half-length `a`
/// on `mesh` (x ≥ 0, y ≥ 0): u_x = 0 on x = 0, u_y = 0 on the ligament
/// y = 0, x ≥ a, the right and top edges clamped, the pressures fixed where
/// `p_fixed`; p₀ on the crack faces as the consistent face load; one
/// backward-Euler step of Δt = 1 from rest.
fn quarter_crack_displacement(
    mesh: &Mesh,
    sys: &Biot,
    p_fixed: &[bool],
    a: f64,
    p0: f64,
) -> Vec<f64> {
    let mut u_fixed = vec![false; mesh.u_dofs()];
    for node in 0..mesh.nodes() {
        let (i, j) = (node % mesh.gx, node / mesh.gx);
        let [x, _] = mesh.node_xy(node);
        if i == 0 {
            u_fixed[2 * node] = true;
        }
        if j == 0 && x >= a - 1e-9 {
            u_fixed[2 * node + 1] = true;
        }
        if i + 1 == mesh.gx || j + 1 == mesh.gy {
            u_fixed[2 * node] = true;
            u_fixed[2 * node + 1] = true;
        }
    }
    let dofs = Dofs::new(&u_fixed, p_fixed);
    let mut f_u = vec![0.0; mesh.u_dofs()];
    for ex in 0..mesh.nex {
        if mesh.xs[ex + 1] <= a + 1e-9 {
            let wts = super::interface::lumped_weights(mesh.xs[ex + 1] - mesh.xs[ex]);
            for (k, w) in wts.iter().enumerate() {
                f_u[2 * mesh.node(2 * ex + k, 0) + 1] += p0 * w;
            }
        }
    }
    let zu = vec![0.0; mesh.u_dofs()];
    let zp = vec![0.0; mesh.p_nodes()];
    let empty = Entries::new();
    let mut s = StepSolver::new(sys, dofs, 0.0, 1.0);
    let inp = StepInput {
        f_u: &f_u,
        f_p: &zp,
        z: &zu,
        w: &zu,
        u_presc: &zu,
        p_presc: &zp,
        springs: &[],
        crack_flow: &empty,
    };
    let (u, _) = s.solve(sys, &inp).unwrap();
    u
}

/// Sneddon: a crack of half-length a = 1 m under uniform pressure p₀ in an
/// infinite elastic medium opens as w(x) = 4p₀(1 − ν²)/E √(a² − x²).
/// Quarter model (x ≥ 0, y ≥ 0: u_x = 0 on x = 0, u_y = 0 on the ligament
/// y = 0, x ≥ a), outer edges clamped at 30 a, 40 elements of 0.025 a along
/// the crack (see below), graded by 1.2 beyond 2 a and 0.5 a; pressures prescribed 0
/// (drained elastic, drained ν), p₀ applied as the consistent face load.
/// Measured (40 elements of 0.025 a along the crack): CMOD error 0.37 %, max |w − w_S| / w_S(0) over the crack nodes
/// 1.2 % (at the node next to the tip, where the √ singularity of the slope is
/// not captured by quadratic elements). The clamped boundary at 30 a
/// stiffens by O((a/L)²) ≈ 10⁻³. Tolerances: CMOD 1 %, profile 2 %.
#[test]
fn sneddon_pressurised_crack() {
    let (g, nu, p0, a) = (1e9, 0.25, 1e6, 1.0);
    let gx = Grading {
        length: 30.0,
        fine_length: 2.0,
        fine_size: 0.025,
        growth: 1.2,
    };
    let gy = Grading {
        length: 30.0,
        fine_length: 0.5,
        fine_size: 0.025,
        growth: 1.2,
    };
    let mesh = Mesh::new(&gx, &gy);
    let sys = Biot::new(
        mesh.clone(),
        Material {
            shear: g,
            nu,
            mobility: 1e-12,
            density: 2000.0,
        },
        false,
    );
    let p_fixed = vec![true; mesh.p_nodes()];
    let u = quarter_crack_displacement(&mesh, &sys, &p_fixed, a, p0);
    let e = 2.0 * g * (1.0 + nu);
    let ws = |x: f64| 4.0 * p0 * (1.0 - nu * nu) / e * (a * a - x * x).max(0.0).sqrt();
    let w0 = ws(0.0);
    let mut worst: f64 = 0.0;
    for i in 0..mesh.gx {
        let x = mesh.grid_x(i);
        if x > a {
            break;
        }
        let w = 2.0 * u[2 * mesh.node(i, 0) + 1];
        worst = worst.max((w - ws(x)).abs() / w0);
    }
    let cmod = 2.0 * u[1];
    let cmod_err = (cmod - w0).abs() / w0;
    eprintln!("Sneddon: CMOD {cmod:e} vs {w0:e} ({cmod_err:e}), profile max error {worst:e}");
    assert!(cmod_err < 1e-2, "CMOD error {cmod_err}");
    assert!(worst < 2e-2, "profile error {worst}");
}

/// CMOD of Sneddon's crack (half-length a = 1, pressure p₀ on the faces) in
/// the undrained medium (incompressible constituents, k/μ = 10⁻¹⁸, one
/// backward-Euler step): the quarter model of [`sneddon_pressurised_crack`]
/// on a square domain of side `domain`, fine size `h` along the crack,
/// right and top edges clamped and drained (the KGD built-ins' edges).
/// Returns CMOD / CMOD_Sneddon − 1 with E′ = 4G (ν_u = ½).
fn sneddon_undrained_cmod_error(domain: f64, h: f64) -> f64 {
    let (g, nu, p0, a) = (1e9, 0.2, 1e6, 1.0);
    let gx = Grading {
        length: domain,
        fine_length: 2.0,
        fine_size: h,
        growth: 1.25,
    };
    let gy = Grading {
        length: domain,
        fine_length: 0.5,
        fine_size: h,
        growth: 1.25,
    };
    let mesh = Mesh::new(&gx, &gy);
    let sys = Biot::new(
        mesh.clone(),
        Material {
            shear: g,
            nu,
            mobility: 1e-18,
            density: 2000.0,
        },
        false,
    );
    let mut p_fixed = vec![false; mesh.p_nodes()];
    for k in 0..mesh.p_nodes() {
        let (ci, cj) = (k % (mesh.nex + 1), k / (mesh.nex + 1));
        p_fixed[k] = ci == mesh.nex || cj == mesh.ney;
    }
    let u = quarter_crack_displacement(&mesh, &sys, &p_fixed, a, p0);
    let w0 = 4.0 * p0 * a / (4.0 * g);
    2.0 * u[1] / w0 - 1.0
}

/// Finite-domain effect on the undrained crack (issue 22 item 4): the
/// clamped, drained far edges of a square domain of side D stiffen it, and
/// the stiffening δ(D) = e(D) − e(480 a) (e: the CMOD error above, at
/// h = 0.1 a) falls as (a/D)². Measured: e = −5.14 %, −1.58 %, −0.67 %,
/// −0.44 %, −0.38 %, −0.37 % on 15a … 480a (the −0.37 % is the h = 0.1 a
/// tip discretisation: −0.19 % at 0.05 a, −0.10 % at 0.025 a), so
/// δ = −1.21 % on 30a, −0.30 % on 60a: δ ≈ −10.8 (a/D)², below 1 % from
/// D = 33 a. This sizes the KGD built-ins (D ≥ 38 final crack lengths).
/// Tolerances: δ(30a) within ±0.2 % of −1.21 %, δ(30a)/δ(60a) in [3, 5.5]
/// (4 for an exact (a/D)² law), |δ(40a)| < 1 %.
#[test]
fn sneddon_undrained_domain_effect() {
    let far = sneddon_undrained_cmod_error(480.0, 0.1);
    let d30 = sneddon_undrained_cmod_error(30.0, 0.1) - far;
    let d40 = sneddon_undrained_cmod_error(40.0, 0.1) - far;
    let d60 = sneddon_undrained_cmod_error(60.0, 0.1) - far;
    eprintln!(
        "undrained Sneddon: e(480a) {far:+.4}, δ(30a) {d30:+.4}, δ(40a) {d40:+.4}, δ(60a) {d60:+.4}"
    );
    assert!((d30 + 0.0121).abs() < 0.002, "δ(30a) = {d30}");
    let ratio = d30 / d60;
    assert!((3.0..5.5).contains(&ratio), "δ(30a)/δ(60a) = {ratio}");
    assert!(d40.abs() < 0.01, "δ(40a) = {d40}");
    assert!(far.abs() < 0.006, "e(480a) = {far}");
}

/// The table behind [`sneddon_undrained_domain_effect`] (domains 15a … 480a,
/// h = 0.1a, 0.05a, 0.025a): `cargo test --release --lib
/// sneddon_undrained_domain_study -- --ignored --nocapture`.
#[test]
#[ignore]
fn sneddon_undrained_domain_study() {
    for domain in [15.0, 30.0, 60.0, 120.0, 240.0, 480.0] {
        for h in [0.1, 0.05, 0.025] {
            let e = sneddon_undrained_cmod_error(domain, h);
            eprintln!("domain {domain} h {h}: CMOD error {e:+.4}");
        }
    }
}
