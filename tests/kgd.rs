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
    dt: f64,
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

    /// The scenario: 0.1 m segments along a 6 m path, domain 240 m
    /// (≥ 40 final lengths: finite-domain stiffening < 0.7 %), notch 0.2 m.
    fn scenario(&self) -> Scenario {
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
path_end = 6.0
injection = {q}
law = {{ law = "linear", tensile_strength = {ft}, fracture_energy = {gf} }}
right_edge = "clamped"
top_edge = "clamped"
drained_edges = ["right", "top"]
[cohesive.mesh.x]
length = 240.0
fine_length = 6.0
fine_size = 0.1
growth = 1.25
[cohesive.mesh.y]
length = 240.0
fine_length = 0.3
fine_size = 0.05
growth = 1.25
"#,
            dt = self.dt,
            end = self.end,
            g = self.shear,
            mu = self.viscosity,
            q = self.injection,
            ft = self.strength,
            gf = self.energy,
        );
        Scenario::from_toml(&text, "kgd_regime").unwrap()
    }
}

/// Run `set` and compare ℓ, CMOD and the mouth pressure with `vertex` over
/// the second half of the run (after the start-up from the notch); the
/// growth exponent of ℓ is fitted over the same window.
fn compare(set: Set, vertex: fn(&Set, f64) -> [f64; 3], name: &str) {
    let ticks = run_in_memory(set.scenario());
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
/// CMOD and mouth pressure (issue 22's criterion: the 0.1 m segments
/// quantize ℓ by 2–3 % of the final length, the reference prefactors agree
/// to 0.7 %, the finite domain adds < 0.7 %), exponent within 0.02 of 2/3.
///
/// Status: expected to FAIL at these resolutions. Measured for the first
/// set as written here (h = 0.1 m, Δt = 0.25 s, 124 s wall in release on a
/// busy machine) over 20–40 s: ℓ worst +6.5 % (mean +5 %), CMOD −2.9 %,
/// p −2.7 %, exponent 0.643. On the 120 m, t ≤ 10 s study
/// (docs/validation-kgd.md, "Convergence in Δt and h") the errors shrink at
/// first order in both Δt and h, towards ℓ ≈ +2 %, CMOD ≈ −2 %,
/// p ≈ −1.4 %: the ℓ excess is a length offset ≈ 0.6 h plus ≈ 0.8 Δt/t of ℓ,
/// so 5 % and an exponent within 0.02 need h ≲ 0.05 m at these lengths:
/// set 1 at h = 0.05 m (y: 0.025 m), Δt = 0.125 s passes (ℓ +4.2 %, CMOD
/// −2.3 %, p −1.9 %, exponent 0.651; 266 s CPU), sets 2 and 3 (ℓ = 1.7–2.9 m
/// in their windows) need finer h or longer runs.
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
            dt: 0.25,
            end: 40.0,
        },
        Set {
            shear: 6e9,
            viscosity: 0.05,
            injection: 2e-5,
            strength: 0.5e6,
            energy: 2.0,
            dt: 0.25,
            end: 40.0,
        },
        Set {
            shear: 2e9,
            viscosity: 0.01,
            injection: 1e-4,
            strength: 0.3e6,
            energy: 3.0,
            dt: 0.1,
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
/// Status: the first set runs to its end since the kink-limited correction
/// (it stopped at t = 22.5 s in an exact 7-cycle of Newton on the law;
/// docs/validation-kgd.md): within 1.6 %, 1.9 %, 4.2 % (ℓ, CMOD, mouth
/// pressure) of the K-vertex over 15–30 s, but its exponent 0.645 misses
/// 2/3 − 0.02 (0.654 with 0.05 m segments); expected to FAIL on that.
/// Set 2 reaches the 6 m path end at t = 23 s (its ℓ(30 s) = 7.0 m), within
/// 2.3 / 1.1 / 2.8 % over 15–23 s, exponent 0.651; set 3 runs to 30 s within
/// 2.5 / 2.0 / 4.3 %, exponent 0.645 (release, 32–45 s wall each).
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
            dt: 0.5,
            end: 30.0,
        },
        Set {
            shear: 6e9,
            viscosity: 1e-5,
            injection: 1e-4,
            strength: 3e6,
            energy: 200.0,
            dt: 0.5,
            end: 30.0,
        },
        Set {
            shear: 2e9,
            viscosity: 2e-5,
            injection: 3e-5,
            strength: 1.5e6,
            energy: 80.0,
            dt: 0.5,
            end: 30.0,
        },
    ];
    for (k, s) in sets.iter().enumerate() {
        assert!(s.k_m() > 4.0, "set {k}: K_m = {}", s.k_m());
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
        dt: 1.0,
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
        dt: 0.5,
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
        dt = set.dt,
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
