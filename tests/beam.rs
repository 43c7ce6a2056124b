//! The debonding beam through the kernel: cascades, monotone debonding, replay.

mod common;

use rupture::kernel::TickRecord;
use rupture::replay;
use rupture::scenario::{Scenario, builtin};
use rupture::simulation::Simulation;

fn scenario(sets: &[&str]) -> Scenario {
    common::builtin_with("beam_debond_dynamic", sets)
}

fn run(s: Scenario) -> Vec<TickRecord> {
    common::run_in_memory(s).0
}

/// The bonded length never increases (released bonds stay released) and
/// the debonding front reaches past the initial crack.
#[test]
fn bonded_length_never_increases() {
    let ticks = run(scenario(&["time.end=0.012"]));
    let tip: Vec<f64> = ticks.iter().map(|t| t.observables[0]).collect();
    assert!(
        tip.windows(2).all(|w| w[1] >= w[0]),
        "the interface only moves forward"
    );
    assert!(
        *tip.last().unwrap() > 0.21,
        "the crack grew: {}",
        tip.last().unwrap()
    );
    // Every release is logged as a rupture with the opening that exceeded the threshold.
    for t in &ticks {
        for e in &t.events {
            assert!(e.stress > e.threshold && e.stiffness_after == 0.0);
        }
    }
}

/// The static mode solves once at q_max and runs the whole cascade inside
/// that single tick (no velocity restriction): at q_max = 20 N/m the
/// debonding runs away (a longer overhang opens more) and the beam comes
/// free; at 1 N/m nothing releases.
#[test]
fn static_mode_cascades_in_one_tick() {
    let s = scenario(&["time.mode=\"static\"", "beam.load.q_max=20.0"]);
    let mut sim = Simulation::new(s).unwrap();
    let mut ticks = Vec::new();
    let end = sim.run(&mut ticks).unwrap();
    assert_eq!(ticks.len(), 1);
    assert_eq!(end.reason, rupture::kernel::EndReason::Collapse);
    assert!(
        ticks[0].iterations > 10,
        "{} iterations",
        ticks[0].iterations
    );
    let quiet = run(scenario(&["time.mode=\"static\"", "beam.load.q_max=1.0"]));
    assert_eq!((quiet.len(), quiet[0].events.len()), (1, 0));
}

#[test]
fn beam_logs_replay_and_verify() {
    let (summary, log, dir) = common::run_logged(scenario(&["time.end=0.01"]), "beam");
    assert_eq!(summary.status, "completed");
    for f in ["crack.csv", "profiles.csv", "events.rlog"] {
        assert!(dir.join(f).is_file(), "missing {f}");
    }
    let crack = std::fs::read_to_string(dir.join("crack.csv")).unwrap();
    assert!(crack.starts_with("time,interface,velocity\n"));
    let profiles = std::fs::read_to_string(dir.join("profiles.csv")).unwrap();
    assert!(profiles.starts_with("time,x,v\n"));
    // Stations 0.005 and the end (0.01): 401 nodes each.
    assert_eq!(profiles.lines().count(), 1 + 2 * 401);
    common::assert_replays(&log);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Trace-level replay of one beam avalanche reproduces the logged one.
#[test]
fn beam_avalanche_replays_live() {
    let (_, log, dir) = common::run_logged(scenario(&["time.end=0.009"]), "beam-trace");
    let n = log.ticks.iter().filter(|t| !t.events.is_empty()).count() as u64;
    assert!(n >= 3);
    for k in [1, n / 2, n] {
        assert_eq!(
            replay::trace_avalanche(&log, k, Default::default())
                .unwrap()
                .difference,
            None,
            "avalanche {k}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// GN22 with β₁ = β₂ = ½ (no numerical damping) on a fully bonded beam
/// whose bonds never release: after the load is held constant the response
/// is a free vibration about the static deflection and its amplitude must
/// not grow. Measured on the mid-span deflection: the largest excursion from
/// the static value over the last third of the run is at most that over
/// the first third (+1e-9 for round-off).
#[test]
fn undamped_gn22_vibration_does_not_grow() {
    let s = scenario(&[
        "beam.crack_length=0.0",
        "beam.cohesive.threshold=1.0",
        "beam.beta1=0.5",
        "beam.beta2=0.5",
        "beam.load.ramp_time=0.0",
        "time.end=0.03",
    ]);
    let mut sim = Simulation::new(s.clone()).unwrap();
    let mut ticks = Vec::new();
    sim.run(&mut ticks).unwrap();
    assert!(ticks.iter().all(|t| t.events.is_empty()));
    let profile = |sim: &Simulation| sim.handler.profile().unwrap()[200].1;
    // Static deflection of the same beam.
    let mut stat = Simulation::new(
        Scenario::from_toml_with(
            &s.resolved_toml(),
            "static",
            &["time.mode=\"static\"".to_string()],
        )
        .unwrap(),
    )
    .unwrap();
    stat.run(&mut Vec::new()).unwrap();
    let v_static = profile(&stat);
    assert!(v_static > 0.0);
    // Re-run, sampling the mid-span deflection every tick through a sink.
    struct Mid(Vec<f64>);
    impl rupture::kernel::TickSink<dyn rupture::solvers::Model> for Mid {
        fn record_tick(&mut self, _: &TickRecord) -> Result<(), rupture::kernel::SinkError> {
            Ok(())
        }
        fn observe(
            &mut self,
            _: &TickRecord,
            h: &(dyn rupture::solvers::Model + 'static),
        ) -> Result<(), rupture::kernel::SinkError> {
            self.0.push(h.profile().unwrap()[200].1);
            Ok(())
        }
    }
    let mut sim = Simulation::new(s).unwrap();
    let mut mid = Mid(Vec::new());
    sim.run(&mut mid).unwrap();
    let n = mid.0.len();
    let amp = |r: &[f64]| r.iter().map(|v| (v - v_static).abs()).fold(0.0, f64::max);
    let (first, last) = (amp(&mid.0[..n / 3]), amp(&mid.0[2 * n / 3..]));
    assert!(
        first > 0.1 * v_static,
        "a step load excites a vibration ({first})"
    );
    assert!(last <= first + 1e-9, "amplitude grew: {first} → {last}");
}

/// The event sequence of a small seeded beam run (readable, rounded).
#[test]
fn snapshot_of_the_beam_debonding() {
    let ticks = run(scenario(&["time.end=0.0075"]));
    let lines: Vec<String> = ticks
        .iter()
        .flat_map(|t| {
            t.events.iter().map(move |e| {
                format!(
                    "t {:.5} s it {} element {:3} opening {:.4e} threshold {:.1e}",
                    t.time, e.iteration, e.element, e.stress, e.threshold
                )
            })
        })
        .take(20)
        .collect();
    common::assert_snapshot("beam_debond_first_events", &lines);
}

/// Softening, Dugdale and bilinear bonds pass through their branches in
/// order (damage count = branch index, stiffness = branch slope) before
/// release; the front only advances; the logs verify.
#[test]
fn multi_branch_laws_run_through_their_branches() {
    let laws = [
        (
            "softening",
            "{ law = \"softening\", peak_traction = 80.0, final_opening = 4.0e-4 }",
            vec![1u32, 2],
        ),
        (
            "dugdale",
            "{ law = \"dugdale\", traction = 80.0, final_opening = 3.0e-4 }",
            vec![1, 2],
        ),
        (
            "bilinear",
            "{ law = \"bilinear\", peak_traction = 80.0, plateau_end = 2.0e-4, final_opening = 4.0e-4 }",
            vec![1, 2, 3],
        ),
    ];
    for (name, law, damages) in laws {
        let text = builtin("beam_debond_dynamic")
            .unwrap()
            .replace("[beam.cohesive]\nlaw = \"brittle\"\nthreshold = 1.0e-4          # opening at release (m)\n", "")
            .replace("elements = 400\n", &format!("elements = 400\ncohesive = {law}\n"));
        let s = Scenario::from_toml_with(&text, name, &["time.end=0.02".to_string()]).unwrap();
        let (_, log, dir) = common::run_logged(s, &format!("beam-{name}"));
        let mut seen = std::collections::HashMap::new();
        for t in &log.ticks {
            for e in &t.events {
                let v: &mut Vec<(u32, f64)> = seen.entry(e.element).or_default();
                v.push((e.damage_after, e.stiffness_after));
            }
        }
        let released = seen.values().filter(|v| v.len() == damages.len()).count();
        assert!(
            released > 5,
            "{name}: bonds went through every branch ({released})"
        );
        for v in seen.values() {
            let d: Vec<u32> = v.iter().map(|x| x.0).collect();
            assert_eq!(d[..], damages[..d.len()], "{name}: branches in order");
            if d.len() == damages.len() {
                assert_eq!(
                    v.last().unwrap().1,
                    0.0,
                    "{name}: a released bond has no stiffness"
                );
            }
            if name == "softening" {
                assert!(v[0].1 < 0.0, "the softening branch has a negative slope");
            }
        }
        let tip: Vec<f64> = log.ticks.iter().map(|t| t.observables[0]).collect();
        assert!(
            tip.windows(2).all(|w| w[1] >= w[0]),
            "{name}: monotone front"
        );
        assert_eq!(
            replay::verify(&log, Default::default()).unwrap().verdict,
            replay::Verdict::Identical,
            "{name}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// Paper Fig. 19: the debonding front "alternates periods of fast growth
/// with periods of slow down". On `beam_fig19_low` the front speed (F1 of
/// `solvers::beam::front`, windows of T_f/12) has at least two maxima and
/// two minima, each minimum at least 15 % below the maxima beside it, and
/// the turns are the same when the mesh and the time step are both halved
/// (400 → 800 elements, Δt 10 → 5 µs): they are the physics, not the
/// element-release staircase (whose steps are h/Δt-quantized). Measured
/// (docs/results.md): minima 21–28 % below the maxima at every refinement
/// up to 1600 elements and Δt = 2.5 µs; turn times agree to one grid step
/// (w/2 = 0.26 ms), and the test allows one window w.
#[test]
fn fig19_front_speed_alternates_and_converges() {
    use rupture::solvers::beam::front::{
        TurnKind, front_speed, release_points, run_turns, window_for,
    };
    let window = window_for(1.0, 1.0e6);
    let turns_of = |sets: &[&str]| {
        let ticks = run(common::builtin_with("beam_fig19_low", sets));
        let releases = release_points(ticks.iter().map(|r| (r.time, r.observables[0])));
        run_turns(&front_speed(&releases, window))
    };
    let coarse = turns_of(&[]);
    let fine = turns_of(&["beam.elements=800", "time.dt=5e-6"]);
    for turns in [&coarse, &fine] {
        let count = |k| turns.iter().filter(|t| t.kind == k).count();
        assert!(
            count(TurnKind::Fast) >= 2 && count(TurnKind::Slow) >= 2,
            "{turns:?}"
        );
        for (i, t) in turns.iter().enumerate() {
            if t.kind != TurnKind::Slow {
                continue;
            }
            for n in [i.checked_sub(1), Some(i + 1)].into_iter().flatten() {
                if let Some(f) = turns.get(n).filter(|f| f.kind == TurnKind::Fast) {
                    assert!(t.speed < 0.85 * f.speed, "{t:?} next to {f:?}");
                }
            }
        }
    }
    assert_eq!(coarse.len(), fine.len(), "{coarse:?}\n{fine:?}");
    for (c, f) in coarse.iter().zip(&fine) {
        assert_eq!(c.kind, f.kind);
        assert!((c.time - f.time).abs() <= window, "{c:?} vs {f:?}");
        assert!(
            (c.speed - f.speed).abs() <= 0.05 * c.speed,
            "{c:?} vs {f:?}"
        );
    }
}
