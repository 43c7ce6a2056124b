//! KGD across regimes (issue 22, PHYSICS.md §4 K4–K5): the cohesive FEM
//! against the M-vertex (viscosity dominated) and the K-vertex (toughness
//! dominated) on parameter sets that differ from the built-ins.
//!
//! The long comparisons are `#[ignore]`d; run them with
//! `cargo test --release --test kgd -- --ignored --nocapture`
//! (minutes each on an idle machine).
//!
//! Conventions: E′ = 4G (an impermeable medium with incompressible
//! constituents responds undrained, ν_u = ½), μ′ = 12μ, Q₀ = 2·injection
//! (both wings; the quarter model receives injection/2), K_IC = (E′G_F)^{1/2},
//! K′ = 4(2/π)^{1/2} K_IC, K_m = K′/(E′³μ′Q₀)^{1/4}.

use rupture::kernel::TickRecord;
use rupture::scenario::Scenario;

/// Run a scenario in memory: its tick records.
fn run_in_memory(s: Scenario) -> Vec<TickRecord> {
    let mut sim = rupture::simulation::Simulation::new(s).unwrap();
    let mut ticks = Vec::new();
    sim.run(&mut ticks).unwrap();
    ticks
}

/// One KGD parameter set (SI).
#[derive(Clone, Copy, Debug)]
struct Set {
    shear: f64,
    viscosity: f64,
    injection: f64,
    strength: f64,
    energy: f64,
    end: f64,
}

impl Set {
    fn e_prime(&self) -> f64 {
        4.0 * self.shear
    }
    fn q0(&self) -> f64 {
        2.0 * self.injection
    }
    fn k_ic(&self) -> f64 {
        (self.e_prime() * self.energy).sqrt()
    }
    fn k_m(&self) -> f64 {
        let kp = 4.0 * (2.0 / std::f64::consts::PI).sqrt() * self.k_ic();
        kp / (self.e_prime().powi(3) * 12.0 * self.viscosity * self.q0()).powf(0.25)
    }
    /// Hillerborg's characteristic length l_ch = E′G_F/f_t².
    fn l_ch(&self) -> f64 {
        self.e_prime() * self.energy / self.strength.powi(2)
    }
    /// M-vertex (ℓ, CMOD, net mouth pressure) at t.
    fn m_vertex(&self, t: f64) -> [f64; 3] {
        let (e, mu, q) = (self.e_prime(), 12.0 * self.viscosity, self.q0());
        let eps = (mu / (e * t)).powf(1.0 / 3.0);
        let l = (e * q.powi(3) * t.powi(4) / mu).powf(1.0 / 6.0);
        [0.6152 * l, 1.1366 * eps * l, 0.5455 * eps * e]
    }
    /// K-vertex (ℓ, CMOD, net pressure) at t.
    fn k_vertex(&self, t: f64) -> [f64; 3] {
        let kp = 4.0 * (2.0 / std::f64::consts::PI).sqrt() * self.k_ic();
        let l = 0.9324 * (self.e_prime() * self.q0() * t / kp).powf(2.0 / 3.0);
        let p = self.k_ic() / (std::f64::consts::PI * l).sqrt();
        [l, 4.0 * p * l / self.e_prime(), p]
    }

    /// The scenario at segment length `h` (y: h/2 over the first 0.3 m),
    /// time step `dt` and path end `path_end`; domain 240 m (≥ 40 final
    /// lengths: finite-domain stiffening < 0.7 %), notch 0.2 m.
    fn scenario(&self, h: f64, dt: f64, path_end: f64) -> Scenario {
        let text = format!(
            r#"
[scenario]
name = "kgd_regime"
description = "KGD regime test"
solver = "cohesive"
seed = 1
[drive]
mode = "schedule"
initial = 1.0
increment = 0.0
dt = {dt}
end_time = {end}
[cohesive]
analysis = "quasistatic"
shear_modulus = {g}
poisson = 0.2
mobility = 1.0e-18
density = 2400.0
viscosity = {mu}
notch = 0.2
path_end = {path_end}
injection = {q}
law = {{ law = "linear", tensile_strength = {ft}, fracture_energy = {gf} }}
right_edge = "clamped"
top_edge = "clamped"
drained_edges = ["right", "top"]
[cohesive.mesh.x]
length = 240.0
fine_length = {path_end}
fine_size = {h}
growth = 1.25
[cohesive.mesh.y]
length = 240.0
fine_length = 0.3
fine_size = {hy}
growth = 1.25
"#,
            end = self.end,
            g = self.shear,
            mu = self.viscosity,
            q = self.injection,
            ft = self.strength,
            gf = self.energy,
            hy = 0.5 * h,
        );
        Scenario::from_toml(&text, "kgd_regime").unwrap()
    }
}

/// The resolution of every regime run, one rule for all sets from the
/// convergence study (docs/validation-kgd.md, "Convergence in Δt and h"):
/// the method is first order in both, ℓ error ≈ e₀ + 0.6 h/ℓ + 0.8 Δt/t
/// (e₀ ≈ +2 % the joint limit on the viscous set). With ℓ_w the vertex
/// length at the window start t_w = end/2, h = ℓ_w/90 makes the h term
/// 0.7 % and Δt = t_w/120 (240 steps per run; the built-ins' step rule
/// Δt ≤ h/(2V), V = (2/3) ℓ_w/t_w the tip speed there, holds with a factor
/// 1.5 to spare) makes the Δt term 0.7 %; both shrink later in the window.
/// Both terms fall through the window and so lower the fitted exponent:
/// at h = ℓ_w/60, Δt = t_w/80 (1 % each) the M sets missed it (0.645–0.649,
/// docs/validation-kgd.md). The path ends at 1.3 ℓ(end), so that the tip
/// never reaches it inside the window. Returns (h, Δt, path end).
fn resolution(set: &Set, vertex: fn(&Set, f64) -> [f64; 3]) -> (f64, f64, f64) {
    let t_w = 0.5 * set.end;
    // At most ℓ(t_w)/90, with the 0.2 m notch and the path's end on element
    // corners (the cohesive FEM refuses a notch between two).
    let h = NOTCH / (NOTCH / (vertex(set, t_w)[0] / 90.0)).ceil();
    let dt = t_w / 120.0;
    (h, dt, h * (1.3 * vertex(set, set.end)[0] / h).ceil())
}

/// The notch of [`Set::scenario`] (m).
const NOTCH: f64 = 0.2;

/// Run `set` at [`resolution`] and compare ℓ, CMOD and the mouth pressure
/// with `vertex` over the window [end/2, end], the same rule for every set:
/// by t = end/2 the crack is ≥ 10 notch lengths long and the start-up from
/// the notch (initiation, the first segments) is over, and the window
/// still spans a factor 2 in time, enough to fit the growth exponent of ℓ
/// (least squares of ln ℓ on ln t over the window's steps).
fn compare(set: Set, vertex: fn(&Set, f64) -> [f64; 3], name: &str) {
    let (h, dt, path_end) = resolution(&set, vertex);
    eprintln!("{name}: h = {h:.4} m, Δt = {dt:.4} s, path to {path_end:.2} m");
    let ticks = run_in_memory(set.scenario(h, dt, path_end));
    let last = ticks.last().expect("ticks");
    assert!(
        (last.time - set.end).abs() < 1e-6,
        "{name}: the run ends at t = {}",
        last.time
    );
    let (mut lx, mut ly) = (Vec::new(), Vec::new());
    let mut worst = [0.0f64; 3];
    for t in ticks.iter().filter(|t| t.time >= 0.5 * set.end - 1e-9) {
        let r = vertex(&set, t.time);
        let e = [0, 1, 2].map(|k| t.observables[k] / r[k] - 1.0);
        eprintln!(
            "{name} t = {:.2}: ℓ {:+.3}, CMOD {:+.3}, p {:+.3}",
            t.time, e[0], e[1], e[2]
        );
        for k in 0..3 {
            worst[k] = worst[k].max(e[k].abs());
        }
        lx.push(t.time.ln());
        ly.push(t.observables[0].ln());
    }
    let n = lx.len() as f64;
    let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
    let slope = lx
        .iter()
        .zip(&ly)
        .map(|(x, y)| (x - mx) * (y - my))
        .sum::<f64>()
        / lx.iter().map(|x| (x - mx).powi(2)).sum::<f64>();
    eprintln!(
        "{name}: K_m = {:.2}, worst {worst:?}, exponent {slope:.3}",
        set.k_m()
    );
    for (k, what) in ["ℓ", "CMOD", "mouth pressure"].iter().enumerate() {
        assert!(worst[k] < 0.05, "{name}: {what} off by {:.3}", worst[k]);
    }
    assert!((slope - 2.0 / 3.0).abs() < 0.02, "{name}: exponent {slope}");
}

/// Viscosity-dominated sets (K_m = 0.31, 0.16, 0.26). Tolerance 5 % in ℓ,
/// CMOD and mouth pressure (issue 22's criterion; the reference prefactors
/// agree to 0.7 %, the finite domain adds < 0.7 %), exponent within 0.02 of 2/3.
///
/// Status: passes at [`resolution`] (this test, release, 377 s wall for
/// the three sets): ℓ / CMOD / p worst 3.7 / 2.3 / 1.9 %, 3.7 / 2.4 /
/// 2.1 %, 3.7 / 2.3 / 2.0 %, exponents 0.652, 0.652, 0.650. At h = ℓ_w/60, Δt = t_w/80 the three sets had 4.8 % in ℓ
/// and exponents 0.649, 0.646, 0.645 (the ℓ excess falls through the
/// window like a length offset, which lowers the exponent;
/// docs/validation-kgd.md, "Regime tests at one resolution rule").
#[test]
#[ignore]
fn m_vertex_three_parameter_sets() {
    let sets = [
        Set {
            shear: 3e9,
            viscosity: 0.02,
            injection: 5e-5,
            strength: 0.5e6,
            energy: 5.0,
            end: 40.0,
        },
        Set {
            shear: 6e9,
            viscosity: 0.05,
            injection: 2e-5,
            strength: 0.5e6,
            energy: 2.0,
            end: 40.0,
        },
        Set {
            shear: 2e9,
            viscosity: 0.01,
            injection: 1e-4,
            strength: 0.3e6,
            energy: 3.0,
            end: 12.0,
        },
    ];
    for (k, s) in sets.iter().enumerate() {
        assert!(s.k_m() < 0.4, "set {k}: K_m = {}", s.k_m());
        compare(*s, Set::m_vertex, &format!("M{k}"));
    }
}

/// Toughness-dominated sets (K_m = 9.2, 9.2, 8.7), the first the toughness
/// case of issue 22 (μ = 10⁻⁵ Pa·s, f_t = 2 MPa, G_F = 100 J/m²) that used to
/// stop with "the crack iteration did not converge". Same tolerances as
/// the M-vertex (the cohesive zone, ≈ 0.4 l_ch = 0.1–0.2 m, is 3–6 % of ℓ).
///
/// Every set must have l_ch/ℓ_w ≤ 0.125 (asserted): the K-vertex is the
/// LEFM limit, and a cohesive zone offsets ℓ by ≈ 0.2 l_ch, which falls
/// through the window and lowers the exponent. At 30 s set 3 had
/// l_ch/ℓ_w = 0.15 and exponent 0.644 (sets 1, 2: 0.11, 0.12 and 0.653,
/// 0.649; refining h did not raise it, docs/validation-kgd.md); it now runs
/// to 50 s (0.109). Set 2's path reaches 1.3 ℓ(end) = 9.1 m.
///
/// Status: passes (this test, release, 381 s wall for the three sets):
/// ℓ / CMOD / p worst 2.5 / 0.7 / 1.8 %, 2.6 / 0.7 / 2.4 %, 2.6 / 0.7 /
/// 1.8 %, exponents 0.652, 0.649, 0.652.
#[test]
#[ignore]
fn k_vertex_three_parameter_sets() {
    let sets = [
        Set {
            shear: 3e9,
            viscosity: 1e-5,
            injection: 5e-5,
            strength: 2e6,
            energy: 100.0,
            end: 30.0,
        },
        Set {
            shear: 6e9,
            viscosity: 1e-5,
            injection: 1e-4,
            strength: 3e6,
            energy: 200.0,
            end: 30.0,
        },
        Set {
            shear: 2e9,
            viscosity: 2e-5,
            injection: 3e-5,
            strength: 1.5e6,
            energy: 80.0,
            end: 50.0,
        },
    ];
    for (k, s) in sets.iter().enumerate() {
        assert!(s.k_m() > 4.0, "set {k}: K_m = {}", s.k_m());
        // The K-vertex is LEFM: the cohesive zone must be small against the
        // crack over the whole window (PHYSICS.md §4, l_ch ≪ ℓ).
        let ratio = s.l_ch() / Set::k_vertex(s, 0.5 * s.end)[0];
        assert!(ratio <= 0.125, "set {k}: l_ch/ℓ_w = {ratio:.3}");
        compare(*s, Set::k_vertex, &format!("K{k}"));
    }
}

/// The regime parameters themselves: K_m of the issue's two cases
/// (0.31 and 9.2, the issue's "≈ 0.3" and "≈ 9"), and the two vertices
/// cross where they should: ℓ_K/ℓ_M = 1.5156 K_m^{−2/3}.
#[test]
fn regime_numbers() {
    let visc = Set {
        shear: 3e9,
        viscosity: 0.02,
        injection: 5e-5,
        strength: 0.5e6,
        energy: 5.0,
        end: 1.0,
    };
    let tough = Set {
        viscosity: 1e-5,
        strength: 2e6,
        energy: 100.0,
        ..visc
    };
    assert!((visc.k_m() - 0.308).abs() < 0.005, "{}", visc.k_m());
    assert!((tough.k_m() - 9.17).abs() < 0.05, "{}", tough.k_m());
    for s in [visc, tough] {
        let ratio = s.k_vertex(7.0)[0] / s.m_vertex(7.0)[0];
        let want = 0.9324 / 0.6152 * s.k_m().powf(-2.0 / 3.0);
        assert!((ratio / want - 1.0).abs() < 1e-12, "{ratio} vs {want}");
    }
}

/// The toughness case of issue 22 item 2 on a coarse mesh (0.2 m segments,
/// 60 m domain, Δt = 0.5 s, 6 s; seconds in a debug build), with the crack
/// iteration capped at 40 iterations per solve. Before the Newton step on
/// the softening branch (`CohesiveLaw::traction_and_tangent`) the plain
/// fixed-point loop contracted by ≈ 0.9 per iteration here and needed more
/// than 30 iterations at t = 1.5 s and 132 at t = 5.5 s, so this run
/// stopped; now every solve converges in ≤ 17 (540 → 85 iterations in all). The K-vertex is
/// followed within 10 % in ℓ and CMOD over 3–6 s (measured ℓ −5.3…+5.3 %,
/// CMOD −2.5…+7.4 %): the 0.2 m segments advance ℓ in steps of 15–20 % of
/// ℓ, so ℓ and CMOD ∝ ℓ^{1/2} oscillate around the vertex by that quantum.
#[test]
fn toughness_smoke_converges_and_follows_the_k_vertex() {
    let set = Set {
        shear: 3e9,
        viscosity: 1e-5,
        injection: 5e-5,
        strength: 2e6,
        energy: 100.0,
        end: 6.0,
    };
    let text = format!(
        r#"
[scenario]
name = "kgd_toughness_smoke"
description = "toughness-dominated KGD, coarse"
solver = "cohesive"
seed = 1
[drive]
mode = "schedule"
initial = 1.0
increment = 0.0
dt = {dt}
end_time = {end}
[cohesive]
analysis = "quasistatic"
shear_modulus = {g}
poisson = 0.2
mobility = 1.0e-18
density = 2400.0
viscosity = {mu}
notch = 0.4
path_end = 3.0
injection = {q}
max_iterations = 40
law = {{ law = "linear", tensile_strength = {ft}, fracture_energy = {gf} }}
right_edge = "clamped"
top_edge = "clamped"
drained_edges = ["right", "top"]
[cohesive.mesh.x]
length = 60.0
fine_length = 3.0
fine_size = 0.2
growth = 1.3
[cohesive.mesh.y]
length = 60.0
fine_length = 0.4
fine_size = 0.1
growth = 1.3
"#,
        dt = 0.5,
        end = set.end,
        g = set.shear,
        mu = set.viscosity,
        q = set.injection,
        ft = set.strength,
        gf = set.energy,
    );
    assert!(set.k_m() > 4.0, "K_m = {}", set.k_m());
    let ticks = run_in_memory(Scenario::from_toml(&text, "kgd_toughness_smoke").unwrap());
    let last = ticks.last().expect("ticks");
    assert!((last.time - set.end).abs() < 1e-9, "ends at {}", last.time);
    for t in ticks.iter().filter(|t| t.time >= 3.0 - 1e-9) {
        let r = set.k_vertex(t.time);
        let (el, ew) = (t.observables[0] / r[0] - 1.0, t.observables[1] / r[1] - 1.0);
        assert!(el.abs() < 0.10, "t = {}: ℓ error {el}", t.time);
        assert!(ew.abs() < 0.10, "t = {}: CMOD error {ew}", t.time);
    }
}
