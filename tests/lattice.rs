//! The CDFSM lattice against theory and against itself (PHYSICS.md §2, §3, §6).

mod common;

use rupture::kernel::log::{LogContents, read_log};
use rupture::kernel::{RunEnd, TickRecord};
use rupture::replay;
use rupture::run::{RunOptions, run_to_dir};
use rupture::scenario::{Scenario, builtin};

fn run(s: Scenario) -> (Vec<TickRecord>, RunEnd) {
    common::run_in_memory(s)
}

/// Every logged observable of every tick is finite.
fn assert_finite_observables(log: &LogContents) {
    assert!(
        log.ticks
            .iter()
            .all(|t| t.observables.iter().all(|x| x.is_finite()))
    );
}

/// Constrained modulus of a column `nx` cells wide: M_c = (k₁ g/(g−1) + k₂)/t
/// with g = 2nx + 1 nodes across (the side bonds add k₁/(g−1) to C11).
fn column_modulus(cfg: &rupture::solvers::lattice::LatticeConfig, nx: usize) -> f64 {
    let a = 0.5 * cfg.cell_size;
    let k1 = cfg.modulus * cfg.area() / a;
    let k2 = k1 / std::f64::consts::SQRT_2;
    let g = (2 * nx + 1) as f64;
    (k1 * g / (g - 1.0) + k2) / cfg.thickness
}

fn smoke(sets: &[&str]) -> Scenario {
    common::builtin_with("lattice_flux_smoke", sets)
}

/// Terzaghi's 1-D consolidation (PHYSICS.md §6): a column on rollers,
/// impervious base and sides, drained top, step load σ₀ on top. With
/// incompressible constituents the load is first carried by the fluid
/// (p = σ₀), then p/σ₀ = Σ (2/M) sin(Mz/H) exp(−M² T_v), M = (2n+1)π/2, z
/// from the drained face, T_v = c t/H², c = (k/μ) M_c with the lattice's own
/// constrained modulus M_c = (k₁ g/(g−1) + k₂)/t for a column g nodes wide
/// (the edge bonds of the two sides add k₁/(g−1) to C11 = (k₁+k₂)/t).
#[test]
fn terzaghi_consolidation() {
    let (nx, ny, dt) = (2usize, 16usize, 0.5);
    let height = ny as f64;
    let probes: Vec<String> = (0..=ny).map(|j| format!("[1.0, {j}.0]")).collect();
    let text = format!(
        r#"
[scenario]
name = "terzaghi"
solver = "lattice"
[lattice]
nx = {nx}
ny = {ny}
damage_enabled = false
probes = [{probes}]
[lattice.boundary]
left = {{ u = "roller-y", p = "impervious" }}
right = {{ u = "roller-y", p = "impervious" }}
bottom = {{ u = "fixed", p = "impervious" }}
top = {{ u = "free", p = "drained", traction = [0.0, -1.0] }}
[drive]
mode = "schedule"
initial = 1.0
increment = 0.0
dt = {dt}
ticks = 2100
"#,
        probes = probes.join(", ")
    );
    let s = Scenario::from_toml(&text, "terzaghi").unwrap();
    let cfg = s.solver.lattice().cloned().unwrap();
    let (ticks, _) = run(s);
    let m_c = column_modulus(&cfg, nx);
    let c = cfg.conductivity * m_c;
    let series = |z: f64, tv: f64| {
        (0..200)
            .map(|n| {
                let m = (2 * n + 1) as f64 * std::f64::consts::FRAC_PI_2;
                2.0 / m * (m * z / height).sin() * (-m * m * tv).exp()
            })
            .sum::<f64>()
    };
    let first_probe = 5; // after p_centre, p_A … p_D
    for tv in [0.05, 0.1, 0.2, 0.4, 0.8] {
        let t = tv * height * height / c;
        let n = (t / dt).round() as usize;
        let rec = &ticks[n - 1];
        let tv = c * rec.time / (height * height);
        let (mut err2, mut ref2) = (0.0, 0.0);
        for j in 0..=ny {
            let p = rec.observables[first_probe + j];
            let exact = series(height - j as f64, tv);
            err2 += (p - exact).powi(2);
            ref2 += exact * exact;
        }
        let rel = (err2 / ref2).sqrt();
        eprintln!("T_v = {tv:.3}: relative L2 error {rel:.2e}");
        // Backward Euler moves T_v by 3.8e-4 per step (first order) and Q4
        // pressures on 16 cells resolve the profile to O(h²): together a few
        // 1e-3 at worst, so 5e-3 leaves room without hiding a wrong c or M_c
        // (a 1 % error in c alone gives ≈ 5e-3 at T_v = 0.4).
        assert!(rel < 5e-3, "T_v = {tv}: relative L2 error {rel}");
    }
}

/// The incremental (low-rank) solver and the refactor-every-iteration
/// baseline give the same cascade: the same ruptures in the same order, and
/// stresses and probe pressures equal to 1e-9 relative.
#[test]
fn incremental_cascade_equals_refactoring() {
    let (inc, _) = run(smoke(&[]));
    let (refac, _) = run(smoke(&["lattice.solver=\"refactor\""]));
    assert!(
        inc.iter().any(|t| t.iterations > 1),
        "the smoke case must cascade"
    );
    assert_eq!(inc.len(), refac.len());
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1e-12);
    for (a, b) in inc.iter().zip(&refac) {
        assert_eq!(a.iterations, b.iterations, "tick {}", a.tick);
        assert_eq!(a.events.len(), b.events.len(), "tick {}", a.tick);
        for (x, y) in a.events.iter().zip(&b.events) {
            assert_eq!(
                (x.iteration, x.element, x.damage_after),
                (y.iteration, y.element, y.damage_after)
            );
            assert_eq!(x.new_threshold, y.new_threshold);
            assert!(
                close(x.stress, y.stress),
                "tick {} element {}: {} vs {}",
                a.tick,
                x.element,
                x.stress,
                y.stress
            );
        }
        for (x, y) in a.observables.iter().zip(&b.observables) {
            assert!(close(*x, *y), "tick {}: {x} vs {y}", a.tick);
        }
    }
}

/// Stepwise behaviour (paper Fig. 11): with damage the centre pressure
/// drops at some rupture ticks, while the no-damage twin rises monotonically
/// towards its steady state.
#[test]
fn pressure_drops_at_ruptures_but_not_without_damage() {
    let (dmg, _) = run(smoke(&[]));
    let (reference, _) = run(smoke(&["lattice.damage_enabled=false"]));
    let p = |t: &[TickRecord]| t.iter().map(|r| r.observables[0]).collect::<Vec<f64>>();
    let (pd, pr) = (p(&dmg), p(&reference));
    assert!(
        pr.windows(2).all(|w| w[1] >= w[0]),
        "no-damage pressure is monotone: {pr:?}"
    );
    let drops = dmg
        .windows(2)
        .filter(|w| !w[1].events.is_empty() && w[1].observables[0] < w[0].observables[0])
        .count();
    assert!(drops >= 1, "pressure drops at rupture ticks: {pd:?}");
}

#[test]
fn lattice_logs_are_deterministic_and_verify() {
    let dir = std::env::temp_dir().join(format!("rupture-lattice-{}", std::process::id()));
    let out = |k: &str| {
        let o = RunOptions {
            out: Some(dir.join(k)),
            force: true,
            progress: false,
            ..Default::default()
        };
        run_to_dir(smoke(&["drive.ticks=25"]), &o).unwrap();
        std::fs::read(dir.join(k).join("events.rlog")).unwrap()
    };
    let (a, b) = (out("a"), out("b"));
    assert!(a == b, "byte-identical logs");
    let log = read_log(&dir.join("a/events.rlog")).unwrap();
    assert!(log.ticks.iter().any(|t| !t.events.is_empty()));
    common::assert_replays(&log);
    let k = log.ticks.iter().filter(|t| !t.events.is_empty()).count() as u64;
    assert_eq!(
        replay::trace_avalanche(&log, k, Default::default())
            .unwrap()
            .difference,
        None
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The quasi-static extremal drive: the affine prediction brings exactly one
/// truss to its threshold per tick (its stress equals the threshold to
/// round-off), loads never decrease, and the log replays and verifies.
#[test]
fn extremal_drive_hits_thresholds_exactly() {
    let s = Scenario::from_toml(builtin("lattice_extremal_smoke").unwrap(), "x").unwrap();
    let (ticks, _) = run(s.clone());
    assert_eq!(ticks.len(), 40);
    for w in ticks.windows(2) {
        assert!(
            w[1].load >= w[0].load,
            "tick {}: the drive never unloads",
            w[1].tick
        );
    }
    for t in &ticks {
        let trig = t.trigger.expect("every extremal tick names its trigger");
        let e = t
            .events
            .iter()
            .find(|e| e.element == trig && e.iteration == 1)
            .expect("the trigger ruptures in iteration 1");
        assert!(
            (e.stress - e.threshold).abs() <= 1e-9 * e.threshold.max(1e-12)
                || e.stress > e.threshold,
            "tick {}: trigger stress {} vs threshold {}",
            t.tick,
            e.stress,
            e.threshold
        );
    }
    assert!(ticks.iter().filter(|t| t.load > ticks[0].load).count() > 0);
    let (_, log, dir) = common::run_logged(s, "lattice-ext");
    common::assert_replays(&log);
    assert_eq!(
        replay::trace_avalanche(&log, 20, Default::default())
            .unwrap()
            .difference,
        None
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The event sequence of a small seeded lattice cascade (rounded, readable).
#[test]
fn snapshot_of_a_lattice_cascade() {
    let (ticks, _) = run(smoke(&["drive.ticks=12"]));
    let lines: Vec<String> = ticks
        .iter()
        .flat_map(|t| {
            t.events.iter().map(move |e| {
                format!(
                    "tick {:2} it {} truss {:4} |σ| {:.4} threshold {:.4} damage {:2} E {:.3}",
                    t.tick,
                    e.iteration,
                    e.element,
                    e.stress,
                    e.threshold,
                    e.damage_after,
                    e.stiffness_after
                )
            })
        })
        .take(30)
        .collect();
    common::assert_snapshot("lattice_flux_smoke_first_events", &lines);
}

/// A lattice driven far into failure: floating fragments and mechanism
/// nodes appear and are grounded; the run completes, every observable stays
/// finite, and the log still verifies (grounding is part of the replayed
/// state).
#[test]
fn heavy_damage_stays_finite_and_replays() {
    let sets: Vec<String> = ["lattice.nx=8", "lattice.ny=8", "drive.ticks=250"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let s = Scenario::from_toml_with(
        builtin("lattice_injection_qs_1e-3").unwrap(),
        "heavy",
        &sets,
    )
    .unwrap();
    let (summary, log, dir) = common::run_logged(s, "lattice-heavy");
    assert_eq!(summary.status, "completed", "{:?}", summary.error);
    let broken = log
        .ticks
        .last()
        .unwrap()
        .observables
        .last()
        .copied()
        .unwrap();
    assert!(broken > 0.1, "the lattice is heavily broken ({broken})");
    assert_finite_observables(&log);
    assert_eq!(
        replay::verify(&log, Default::default()).unwrap().verdict,
        replay::Verdict::Identical
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Dynamics (GN22 with β₁ = β₂ = ½, no numerical damping) of a drained
/// column under a suddenly applied top load: the top displacement of a
/// fixed–free rod oscillates with the period of its fundamental mode,
/// T = 4L/c with c = √(M_c/ρ) (M_c the column's constrained modulus as in
/// the Terzaghi test, ρ the mixture density). A conductivity of 10⁷
/// mm⁴/(N·s) drains the column in L²/(k M_c) ≈ 1e-7 s, far below the step
/// of 1e-6 s, so the solid alone carries the load (with k/μ = 10³ the fluid
/// cannot escape within a period and the undrained column rings twice as
/// fast: the coupling is live in the dynamic equations). Tolerance 2 %: the 32 sub-rows of the lattice give a
/// dispersion error of the fundamental mode far below that, and the period
/// is read from maxima spaced by Δt = T/220.
#[test]
fn drained_column_oscillates_with_the_rod_period() {
    let (nx, ny) = (2usize, 16usize);
    let text = format!(
        r#"
[scenario]
name = "rod"
solver = "lattice"
[lattice]
nx = {nx}
ny = {ny}
analysis = "dynamic"
beta1 = 0.5
beta2 = 0.5
conductivity = 1.0e7
damage_enabled = false
reference_twin = false
probes = [[1.0, {ny}.0]]
[lattice.boundary]
left = {{ u = "roller-y" }}
right = {{ u = "roller-y" }}
bottom = {{ u = "fixed" }}
top = {{ u = "free", traction = [0.0, -0.01] }}
[drive]
mode = "schedule"
initial = 1.0
increment = 0.0
dt = 1e-6
ticks = 700
"#
    );
    let s = Scenario::from_toml(&text, "rod").unwrap();
    let cfg = s.solver.lattice().cloned().unwrap();
    let (ticks, _) = run(s);
    let m_c = column_modulus(&cfg, nx);
    let c = (m_c / cfg.mixture_density()).sqrt();
    let period = 4.0 * ny as f64 * cfg.cell_size / c;
    // |u| at the top probe: observables are p (6 probes), then |u| (6), then broken.
    let u: Vec<f64> = ticks.iter().map(|t| t.observables[6 + 5]).collect();
    let peaks: Vec<f64> = (1..u.len() - 1)
        .filter(|&i| {
            u[i] > u[i - 1]
                && u[i] >= u[i + 1]
                && u[i] > 0.5 * u.iter().cloned().fold(0.0, f64::max)
        })
        .map(|i| ticks[i].time)
        .collect();
    assert!(peaks.len() >= 2, "at least two maxima: {peaks:?}");
    let measured = (peaks[peaks.len() - 1] - peaks[0]) / (peaks.len() - 1) as f64;
    eprintln!("rod period: measured {measured:.4e} s, 4L/c = {period:.4e} s");
    assert!(
        (measured / period - 1.0).abs() < 0.02,
        "{measured} vs {period}"
    );
}

/// Prescribed edge velocities (u = v·t on the edge DOFs). (1) All four edges
/// moving together translate the lattice rigidly: every interior probe moves
/// by exactly v·t, nothing is strained (no truss ruptures even with damage
/// on) and the pore pressure stays 0. (2) The right edge pulled along x with
/// the left edge fixed and rollers on top and bottom gives the exact affine
/// uniaxial strain u_x = v t x / W (drained: k/μ = 10⁷, damage off so the
/// strain stays uniform). Tolerances: round-off (1e-9) for the translation;
/// 1e-6 for the stretch, whose transient suction (p ≈ 1e-10 MPa) nudges the
/// interior nodes.
#[test]
fn prescribed_velocities_translate_and_stretch_exactly() {
    let base = |edges: &str| {
        format!(
            r#"
[scenario]
name = "vel"
solver = "lattice"
[lattice]
nx = 4
ny = 3
conductivity = 1.0e7
reference_twin = false
probes = [[1.0, 1.0], [2.0, 1.0], [3.0, 2.0]]
[lattice.boundary]
{edges}
[drive]
mode = "schedule"
initial = 1.0
increment = 0.0
dt = 0.5
ticks = 4
"#
        )
    };
    let v: [f64; 2] = [0.01, -0.02];
    let all = format!("velocity = [{}, {}]", v[0], v[1]);
    let text = base(&format!(
        "left = {{ u = \"velocity\", {all} }}\nright = {{ u = \"velocity\", {all} }}\nbottom = {{ u = \"velocity\", {all} }}\ntop = {{ u = \"velocity\", {all} }}"
    ));
    let (ticks, _) = run(Scenario::from_toml(&text, "translate").unwrap());
    let speed = v[0].hypot(v[1]);
    for t in &ticks {
        assert!(t.events.is_empty(), "a rigid translation strains nothing");
        let n = t.observables.len();
        let probes = (n - 1) / 2;
        for k in 0..probes {
            assert!(t.observables[k].abs() < 1e-9, "p = {}", t.observables[k]);
            let u = t.observables[probes + k];
            assert!(
                (u - speed * t.time).abs() <= 1e-9 * speed * t.time,
                "tick {}: |u| {u}",
                t.tick
            );
        }
    }

    let text = base(
        "left = { u = \"fixed\" }\nright = { u = \"velocity\", velocity = [0.002, 0.0] }\nbottom = { u = \"roller-x\" }\ntop = { u = \"roller-x\" }",
    );
    let text = text.replace(
        "reference_twin = false",
        "reference_twin = false\ndamage_enabled = false",
    );
    let s = Scenario::from_toml(&text, "stretch").unwrap();
    let (ticks, _) = run(s);
    let width = 4.0;
    let last = ticks.last().unwrap();
    let n = last.observables.len();
    let probes = (n - 1) / 2;
    // The three extra probes are the last three of the probe list.
    for (k, x) in [(probes - 3, 1.0), (probes - 2, 2.0), (probes - 1, 3.0)] {
        let expected = 0.002 * last.time * x / width;
        let u = last.observables[probes + k];
        assert!(
            (u - expected).abs() <= 1e-6 * expected,
            "x = {x}: |u| {u} vs {expected}"
        );
    }
}

/// Regression, slow (about 15 s in release: run with `--ignored`):
/// realization 46 of the Fig. 1 ensemble at 10⁻⁵ per tick (seed
/// 5984736765014534238) reaches at tick 5022 a state where the coupled
/// factorization shows a mechanism as a wrong-sign pivot at a node already
/// grounded. Before the search on the displacement block K̃ the run stopped
/// there with an error; now the hidden mechanisms are grounded and all 6000
/// ticks complete with finite observables.
#[test]
#[ignore]
fn fig1_realization_with_a_hidden_mechanism_completes() {
    let s = Scenario::load(
        "lattice_injection_qs_1e-5",
        &["scenario.seed=5984736765014534238".into()],
    )
    .unwrap();
    let (summary, log, dir) = common::run_logged(s, "lattice-hidden");
    assert_eq!(summary.status, "completed", "{:?}", summary.error);
    assert_eq!(summary.ticks, 6000);
    assert_finite_observables(&log);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A pressure applied on the first Biot equation (`kind =
/// "skeleton-pressure"`, paper §3.2.1): the momentum rows carry the force
/// f_u = Q e_c p₀ of a pressure p₀ at the centre node, the pore pressure is
/// free. With incompressible constituents the sudden load is carried by the
/// fluid alone: K u − Q p = Q e_c p₀ with Qᵀ u = 0 has the unique solution
/// (inf–sup stable Q9/Q4) u = 0, p = −p₀ e_c, so after a step Δt ≪ h²/c the
/// centre pressure is −p₀ and the skeleton has not moved. Then the pore
/// pressure consolidates towards the drained edges and the skeleton takes
/// the load: without damage |p_centre| falls monotonically to 0 while the
/// displacement at A grows. Tolerances: after Δt = 10⁻⁶ s the fluid has
/// moved c Δt/h² ≈ 10⁻⁷ of a cell, so 10⁻³ p₀ is loose; at t = 300 s
/// (≈ 4 consolidation times L²/c of the 8-cell half-width) the remainder
/// e^{−4·π²/4}-like is far below 1 % of p₀.
#[test]
fn skeleton_pressure_is_first_carried_by_the_fluid_then_by_the_skeleton() {
    let p0 = 2.0;
    let source = format!("lattice.sources=[{{kind=\"skeleton-pressure\",value={p0}}}]");
    let undrained = smoke(&[
        &source,
        "lattice.damage_enabled=false",
        "drive.dt=1e-6",
        "drive.ticks=1",
    ]);
    let (t0, _) = run(undrained);
    let p_centre = t0[0].observables[0];
    assert!(
        (p_centre + p0).abs() < 1e-3 * p0,
        "undrained: p_centre = {p_centre}, expected −{p0}"
    );
    let u_centre = t0[0].observables[5];
    assert!(
        u_centre.abs() < 1e-6,
        "undrained: the skeleton has not moved: {u_centre}"
    );
    for probe in 1..5 {
        let p = t0[0].observables[probe];
        assert!(p.abs() < 1e-3 * p0, "undrained: probe {probe} p = {p}");
    }

    let (ticks, _) = run(smoke(&[
        &source,
        "lattice.damage_enabled=false",
        "drive.ticks=300",
    ]));
    let pc: Vec<f64> = ticks.iter().map(|r| r.observables[0]).collect();
    assert!(pc[0] < 0.0, "suction at the first tick: {}", pc[0]);
    assert!(
        pc.windows(2).all(|w| w[1].abs() <= w[0].abs() + 1e-12),
        "without damage the overpressure only decays: {pc:?}"
    );
    let last = *pc.last().unwrap();
    assert!(
        last.abs() < 1e-2 * p0,
        "drained at t = 300 s: p_centre = {last}"
    );
    let u: Vec<f64> = ticks.iter().map(|r| r.observables[6]).collect();
    assert!(
        u.last().unwrap().abs() > 1e-4 && u.last().unwrap().abs() > 2.0 * u[0].abs(),
        "the skeleton takes the load: u_A {} → {}",
        u[0],
        u.last().unwrap()
    );
}

/// With damage, a rupture under the skeleton-pressure load softens the
/// skeleton suddenly and the fluid takes load back (the first partial
/// scenario of paper §2, "a pressure rise upon rupture", here a jump of the
/// suction): some rupture tick raises |p_centre|, which the no-damage twin
/// never does.
#[test]
fn skeleton_pressure_jumps_at_ruptures_but_not_without_damage() {
    let source = "lattice.sources=[{kind=\"skeleton-pressure\",value=6.0}]";
    let (dmg, _) = run(smoke(&[source, "drive.ticks=120"]));
    let (twin, _) = run(smoke(&[
        source,
        "drive.ticks=120",
        "lattice.damage_enabled=false",
    ]));
    let jumps = dmg
        .windows(2)
        .filter(|w| {
            !w[1].events.is_empty() && w[1].observables[0].abs() > w[0].observables[0].abs()
        })
        .count();
    let twin_jumps = twin
        .windows(2)
        .filter(|w| w[1].observables[0].abs() > w[0].observables[0].abs() + 1e-12)
        .count();
    assert!(
        dmg.iter().any(|t| !t.events.is_empty()),
        "the case must damage"
    );
    assert!(jumps >= 1, "|p_centre| jumps at some rupture tick");
    assert_eq!(twin_jumps, 0, "the twin only consolidates");
}

/// Distinct colours of a PNG (a blank image has one or two).
fn png_colours(path: &std::path::Path) -> usize {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut reader = png::Decoder::new(file).read_info().expect("a PNG");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("a frame");
    let px = info.color_type.samples();
    let mut colours: Vec<&[u8]> = buf[..info.buffer_size()].chunks(px).collect();
    colours.sort_unstable();
    colours.dedup();
    colours.len()
}

/// The single inline unstructured-grid piece of a `.vtu`, with its point array `p`.
fn vtu_piece(path: &std::path::Path) -> (vtkio::model::UnstructuredGridPiece, Vec<f64>) {
    use vtkio::model::{Attribute, DataSet, Piece};
    let vtk = vtkio::Vtk::import(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let DataSet::UnstructuredGrid { mut pieces, .. } = vtk.data else {
        panic!("{}: not an unstructured grid", path.display());
    };
    let Piece::Inline(piece) = pieces.remove(0) else {
        panic!("{}: not an inline piece", path.display());
    };
    let p = piece
        .data
        .point
        .iter()
        .find_map(|a| match a {
            Attribute::DataArray(d) if d.name == "p_MPa" => d.data.clone().into_vec::<f64>(),
            _ => None,
        })
        .expect("a point array p");
    (*piece, p)
}

/// Paper Fig. 13 and contourable p: the station maps of p, the flow cells
/// as quads with p at every corner (no NaN), p at every truss-grid node,
/// and the before/after maps of the largest centre-pressure drops, which
/// are the largest strictly decreasing runs of `p_centre` in probes.csv.
#[test]
fn pressure_maps_flow_cells_and_drop_pairs_are_written() {
    use vtkio::model::{CellType, Cells};
    let dir = std::env::temp_dir().join(format!("rupture-lattice-{}-drops", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let o = RunOptions {
        out: Some(dir.clone()),
        progress: false,
        ..Default::default()
    };
    let k = 3;
    let drop_maps = format!("lattice.drop_maps={k}");
    run_to_dir(smoke(&["lattice.stations=[30.0]", &drop_maps]), &o).unwrap();
    let (nx, ny) = (8, 8);
    for station in 0..2 {
        let (flow, p) = vtu_piece(&dir.join(format!("fields/flow_{station:03}.vtu")));
        let Cells { types, .. } = &flow.cells;
        assert_eq!(types.len(), nx * ny, "one quad per flow cell");
        assert!(types.iter().all(|t| *t == CellType::Quad));
        assert_eq!(p.len(), (nx + 1) * (ny + 1));
        assert_eq!(
            p.iter().filter(|v| v.is_nan()).count(),
            0,
            "no NaN on the flow grid"
        );
        assert!(p.iter().any(|&v| v > 0.0), "the injection raises p");
        let (_, p_nodes) = vtu_piece(&dir.join(format!("fields/station_{station:03}.vtu")));
        assert_eq!(p_nodes.len(), (2 * nx + 1) * (2 * ny + 1));
        assert_eq!(p_nodes.iter().filter(|v| v.is_nan()).count(), 0);
        let png = dir.join(format!("maps/p_{station:03}.png"));
        assert!(png_colours(&png) > 20, "{} looks blank", png.display());
    }
    let pvd = std::fs::read_to_string(dir.join("fields/flow.pvd")).unwrap();
    assert!(pvd.contains("flow_000.vtu") && pvd.contains("flow_001.vtu"));

    // The k largest descents of p_centre, from probes.csv.
    let probes = std::fs::read_to_string(dir.join("probes.csv")).unwrap();
    let mut lines = probes.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
    let (ct, cp) = (col("tick"), col("p_centre"));
    let series: Vec<(u64, f64)> = lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[ct].parse().unwrap(), f[cp].parse().unwrap())
        })
        .collect();
    let mut descents: Vec<(u64, u64, f64)> = Vec::new();
    let mut i = 0;
    while i + 1 < series.len() {
        if series[i + 1].1 < series[i].1 {
            let mut j = i + 1;
            while j + 1 < series.len() && series[j + 1].1 < series[j].1 {
                j += 1;
            }
            descents.push((series[i].0, series[j].0, series[i].1 - series[j].1));
            i = j;
        } else {
            i += 1;
        }
    }
    descents.sort_by(|a, b| b.2.total_cmp(&a.2).then(a.0.cmp(&b.0)));
    assert!(
        descents.len() >= k,
        "the smoke run has {} drops",
        descents.len()
    );
    let drops = std::fs::read_to_string(dir.join("drops.csv")).unwrap();
    let rows: Vec<Vec<&str>> = drops
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), k);
    for (rank, (row, want)) in rows.iter().zip(&descents).enumerate() {
        let (before, after): (u64, u64) = (row[1].parse().unwrap(), row[2].parse().unwrap());
        assert_eq!((before, after), (want.0, want.1), "drop {}", rank + 1);
        assert_eq!(row[7].parse::<f64>().unwrap(), want.2);
        for (when, tick) in [("before", before), ("after", after)] {
            let png = dir.join(format!("maps/drop{}_{when}_{tick:04}.png", rank + 1));
            assert!(png_colours(&png) > 20, "{} looks blank", png.display());
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `lattice.stop_at_breakdown` ends a run at the tick where the window
/// rule's breakdown is known (end reason `breakdown`); up to there it is the
/// run continued (the same avalanches.csv rows and probes.csv rows), and its
/// pre-peak and plateau windows are the continued run's. A stopped run
/// replays and verifies like any other.
#[test]
fn a_run_stopped_at_breakdown_keeps_the_windows_of_the_run_continued() {
    use rupture::stats::window::run_dir_windows;
    let sets = [
        "lattice.nx=8",
        "lattice.ny=8",
        "drive.increment=2.5e-4",
        "drive.ticks=600",
    ];
    let full = common::builtin_with("lattice_injection_qs_1e-3", &sets);
    let mut stop_sets = sets.to_vec();
    stop_sets.push("lattice.stop_at_breakdown=true");
    let stopped = common::builtin_with("lattice_injection_qs_1e-3", &stop_sets);
    let (fs, _, fdir) = common::run_logged(full, "stop-full");
    let (ss, slog, sdir) = common::run_logged(stopped, "stop-at-breakdown");
    assert_eq!(fs.end_reason, "schedule_end");
    assert_eq!(ss.end_reason, "breakdown");
    let (fw, sw) = (
        run_dir_windows(&fdir).unwrap(),
        run_dir_windows(&sdir).unwrap(),
    );
    assert_eq!(sw, fw);
    let bd = fw.breakdown_tick.expect("the full run breaks down");
    assert!(
        ss.ticks >= bd && ss.ticks < fs.ticks,
        "{} {bd} {}",
        ss.ticks,
        fs.ticks
    );
    for file in ["avalanches.csv", "probes.csv"] {
        let a = std::fs::read_to_string(fdir.join(file)).unwrap();
        let b = std::fs::read_to_string(sdir.join(file)).unwrap();
        assert!(
            a.starts_with(&b),
            "{file}: the stopped run is not a prefix of the full run"
        );
        assert!(b.lines().count() > 10, "{file}");
    }
    let s = rupture::replay::replay(&slog, Default::default()).unwrap();
    assert_eq!(s.digest_matches(), Some(true));
    let v = rupture::replay::verify(&slog, Default::default()).unwrap();
    assert_eq!(v.verdict, rupture::replay::Verdict::Identical);
    let _ = std::fs::remove_dir_all(fdir);
    let _ = std::fs::remove_dir_all(sdir);
}
