//! The kernel's contract, determinism, the binary log and replay, through the
//! public API.

mod common;

use std::cell::RefCell;
use std::rc::Rc;

use proptest::prelude::*;
use rand::RngExt;
use rand_pcg::Pcg64;

use rupture::kernel::log::{read_log, read_log_bytes};
use rupture::kernel::queue::DriveTick;
use rupture::kernel::rng::{self, Stream};
use rupture::kernel::{
    CascadeConfig, CascadePolicy, DriveMode, ElementId, Exceedance, Handler, HandlerError, Kernel,
    KernelError, RuptureOutcome, ThresholdSource, TickRecord, Trigger,
};
use rupture::replay;
use rupture::run::{RunOptions, run_to_dir};
use rupture::scenario::{Scenario, builtin};
use rupture::simulation::Simulation;

// ---------------------------------------------------------------------------
// A continuous-damage bundle (Kun–Herrmann style): parallel elements share the
// strain, so σ_i = E_i F / ΣE; a rupture multiplies E_i by 0.9 and redraws
// the threshold, the third breaks it. It exercises annealing through the
// kernel, which the quenched fiber bundle does not.
// ---------------------------------------------------------------------------

#[derive(Clone)]
struct DamageBundle {
    stiffness: Vec<f64>,
    damage: Vec<u32>,
    threshold: Vec<f64>,
    load: f64,
    total: f64,
}

impl DamageBundle {
    fn new(n: usize, seed: u64) -> Self {
        let mut r = rng::stream(seed, Stream::Disorder);
        Self {
            stiffness: vec![1.0; n],
            damage: vec![0; n],
            threshold: (0..n).map(|_| r.random::<f64>()).collect(),
            load: 0.0,
            total: n as f64,
        }
    }
    fn stress(&self, i: usize) -> f64 {
        self.stiffness[i] * self.load * self.stiffness.len() as f64 / self.total
    }
}

impl Handler for DamageBundle {
    fn model(&self) -> &'static str {
        "damage_bundle"
    }
    fn element_count(&self) -> usize {
        self.stiffness.len()
    }
    fn apply_drive(&mut self, _t: f64, load: f64) -> Result<(), HandlerError> {
        self.load = load;
        Ok(())
    }
    fn load_to_next_threshold(&mut self) -> Result<Option<Trigger>, HandlerError> {
        Ok((0..self.stiffness.len())
            .filter(|&i| self.stiffness[i] > 0.0)
            .map(|i| Trigger {
                load: self.threshold[i] * self.total
                    / (self.stiffness[i] * self.stiffness.len() as f64),
                element: i as ElementId,
            })
            .min_by(|a, b| a.load.total_cmp(&b.load).then(a.element.cmp(&b.element))))
    }
    fn equilibrate(&mut self) -> Result<(), HandlerError> {
        self.total = self.stiffness.iter().sum();
        Ok(())
    }
    fn exceedances(&self, out: &mut Vec<Exceedance>) {
        if self.total <= 0.0 {
            return;
        }
        for i in 0..self.stiffness.len() {
            if self.stiffness[i] > 0.0 && self.stress(i) > self.threshold[i] {
                out.push(Exceedance {
                    element: i as ElementId,
                    stress: self.stress(i),
                    threshold: self.threshold[i],
                });
            }
        }
    }
    fn exceedance_of(&self, e: ElementId) -> Option<Exceedance> {
        let i = e as usize;
        (self.stiffness[i] > 0.0).then(|| Exceedance {
            element: e,
            stress: self.stress(i),
            threshold: self.threshold[i],
        })
    }
    fn redraw_threshold(&self, e: ElementId, rng: &mut Pcg64) -> Option<f64> {
        (self.damage[e as usize] + 1 < 3).then(|| rng.random::<f64>())
    }
    fn rupture(&mut self, e: ElementId, t: Option<f64>) -> Result<RuptureOutcome, HandlerError> {
        let i = e as usize;
        self.damage[i] += 1;
        self.stiffness[i] = if self.damage[i] >= 3 {
            0.0
        } else {
            self.stiffness[i] * 0.9
        };
        if let Some(t) = t {
            self.threshold[i] = t;
        }
        Ok(RuptureOutcome {
            damage_after: self.damage[i],
            stiffness_after: self.stiffness[i],
        })
    }
    fn is_collapsed(&self) -> bool {
        self.stiffness.iter().all(|&k| k == 0.0)
    }
    fn observable_names(&self) -> Vec<String> {
        vec!["total_stiffness".into()]
    }
    fn observables(&self) -> Vec<f64> {
        vec![self.total]
    }
    fn state_digest(&self) -> u64 {
        let mut d = rupture::kernel::digest::Fnv64::new();
        for (k, t) in self.stiffness.iter().zip(&self.threshold) {
            d.f64(*k).f64(*t);
        }
        d.finish()
    }
}

/// What a spy saw, in order.
#[derive(Debug, Clone, PartialEq)]
enum Call {
    Drive,
    Equilibrate,
    Report(usize),
    Rupture,
}

/// Wraps a handler, records the calls, and reports exceedances in a permuted order.
struct Spy<H> {
    inner: H,
    calls: Rc<RefCell<Vec<Call>>>,
    permutation_seed: Option<u64>,
}

impl<H: Handler> Handler for Spy<H> {
    fn model(&self) -> &'static str {
        self.inner.model()
    }
    fn element_count(&self) -> usize {
        self.inner.element_count()
    }
    fn apply_drive(&mut self, t: f64, l: f64) -> Result<(), HandlerError> {
        self.calls.borrow_mut().push(Call::Drive);
        self.inner.apply_drive(t, l)
    }
    fn load_to_next_threshold(&mut self) -> Result<Option<Trigger>, HandlerError> {
        self.inner.load_to_next_threshold()
    }
    fn equilibrate(&mut self) -> Result<(), HandlerError> {
        self.calls.borrow_mut().push(Call::Equilibrate);
        self.inner.equilibrate()
    }
    fn exceedances(&self, out: &mut Vec<Exceedance>) {
        let start = out.len();
        self.inner.exceedances(out);
        let part = &mut out[start..];
        if let Some(seed) = self.permutation_seed {
            let mut r = Pcg64::new(u128::from(seed), 7);
            for i in (1..part.len()).rev() {
                part.swap(i, r.random_range(0..=i));
            }
        }
        self.calls.borrow_mut().push(Call::Report(part.len()));
    }
    fn exceedance_of(&self, e: ElementId) -> Option<Exceedance> {
        self.inner.exceedance_of(e)
    }
    fn redraw_threshold(&self, e: ElementId, rng: &mut Pcg64) -> Option<f64> {
        self.inner.redraw_threshold(e, rng)
    }
    fn rupture(&mut self, e: ElementId, t: Option<f64>) -> Result<RuptureOutcome, HandlerError> {
        self.calls.borrow_mut().push(Call::Rupture);
        self.inner.rupture(e, t)
    }
    fn is_collapsed(&self) -> bool {
        self.inner.is_collapsed()
    }
    fn observable_names(&self) -> Vec<String> {
        self.inner.observable_names()
    }
    fn observables(&self) -> Vec<f64> {
        self.inner.observables()
    }
    fn state_digest(&self) -> u64 {
        self.inner.state_digest()
    }
}

fn drive(mode: u8) -> DriveMode {
    match mode {
        0 => DriveMode::QuasistaticExtremal {
            dt: 1.0,
            max_ticks: None,
        },
        _ => DriveMode::Schedule {
            initial: 0.0,
            increment: 0.013,
            dt: 0.5,
            ticks: Some(200),
            end_time: None,
        },
    }
}

fn run_damage(
    n: usize,
    seed: u64,
    policy: CascadePolicy,
    mode: u8,
    permutation_seed: Option<u64>,
) -> (Vec<TickRecord>, Vec<Call>) {
    let calls = Rc::new(RefCell::new(Vec::new()));
    let mut h = Spy {
        inner: DamageBundle::new(n, seed),
        calls: calls.clone(),
        permutation_seed,
    };
    let mut k = Kernel::new(
        CascadeConfig {
            policy,
            max_iterations: 1_000_000,
        },
        drive(mode),
    );
    let mut r = rng::stream(seed, Stream::Rupture);
    let mut ticks = Vec::new();
    k.run(&mut h, &mut r, &mut ticks).unwrap();
    let calls = calls.borrow().clone();
    (ticks, calls)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Contract 1–4 on the call sequence: every drive is followed by an
    /// equilibration and a report; every rupture batch by an equilibration
    /// and a new report; a new drive comes only after an empty report (the
    /// cascade is over); no limit on ruptures per tick.
    #[test]
    fn no_drive_tick_while_cascading(
        n in 1usize..40, seed in 0u64..1000, extremal in any::<bool>(), mode in 0u8..2,
    ) {
        let policy = if extremal { CascadePolicy::Extremal } else { CascadePolicy::All };
        let (ticks, calls) = run_damage(n, seed, policy, mode, None);
        let mut last_report = None;
        let mut ruptures_since_report = 0;
        for w in calls.windows(2) {
            if w[1] == Call::Drive {
                prop_assert!(matches!(last_report, None | Some(0)),
                    "drive while {:?} exceedances were reported", last_report);
            }
            if w[0] == Call::Drive || w[0] == Call::Rupture && w[1] != Call::Rupture {
                prop_assert_eq!(&w[1], &Call::Equilibrate);
            }
            if w[0] == Call::Equilibrate {
                prop_assert!(matches!(w[1], Call::Report(_)));
            }
            match w[1] {
                Call::Report(k) => { last_report = Some(k); ruptures_since_report = 0; }
                Call::Rupture => {
                    ruptures_since_report += 1;
                    if extremal { prop_assert_eq!(ruptures_since_report, 1); }
                }
                _ => {}
            }
        }
        // Under the `all` policy an iteration ruptures every reported element.
        if !extremal {
            for t in &ticks {
                for it in 1..=t.iterations {
                    prop_assert!(t.events.iter().any(|e| e.iteration == it));
                }
            }
        }
    }

    /// Permuting the order in which a handler reports equal-key independent
    /// exceedances does not change the events.
    #[test]
    fn report_order_does_not_change_the_log(
        n in 1usize..40, seed in 0u64..1000, perm in any::<u64>(), extremal in any::<bool>(), mode in 0u8..2,
    ) {
        let policy = if extremal { CascadePolicy::Extremal } else { CascadePolicy::All };
        let (a, _) = run_damage(n, seed, policy, mode, None);
        let (b, _) = run_damage(n, seed, policy, mode, Some(perm));
        prop_assert_eq!(a, b);
    }
}

/// The global bundle's fast `most_exceeding` picks exactly what the kernel's
/// default (a scan of the full report, used through the spy) picks.
#[test]
fn fast_extremal_path_equals_the_full_report() {
    let s = small("fbm_global", &["cascade.policy=\"extremal\""]);
    let cfg = s.solver.fiber_bundle().cloned().unwrap();
    let run = |spy: bool| {
        let th = cfg.draw_thresholds(&mut rng::stream(5, Stream::Disorder));
        let fb = rupture::solvers::fiber_bundle::FiberBundle::new(&cfg, th).unwrap();
        let mut k = Kernel::new(s.cascade.clone(), s.drive());
        let mut r = rng::stream(5, Stream::Rupture);
        let mut ticks = Vec::new();
        if spy {
            let mut h = Spy {
                inner: fb,
                calls: Rc::default(),
                permutation_seed: Some(3),
            };
            k.run(&mut h, &mut r, &mut ticks).unwrap();
        } else {
            let mut h = fb;
            k.run(&mut h, &mut r, &mut ticks).unwrap();
        }
        ticks
    };
    let fast = run(false);
    assert!(fast.iter().any(|t| t.iterations > 1));
    assert_eq!(fast, run(true));
}

#[test]
fn a_tick_is_refused_while_the_cascade_queue_is_not_empty() {
    let mut k = Kernel::new(CascadeConfig::default(), drive(0));
    let tick = DriveTick {
        tick: 1,
        time: 1.0,
        load: 0.1,
        trigger: None,
    };
    k.queue_exceedance(Exceedance {
        element: 3,
        stress: 2.0,
        threshold: 1.0,
    });
    let err = k.queue_drive_tick(tick).unwrap_err();
    assert!(
        matches!(err, KernelError::TickWhileCascading { queued: 1, .. }),
        "{err}"
    );
}

#[test]
fn the_iteration_bound_stops_the_run_and_names_the_tick() {
    let mut h = DamageBundle::new(50, 3);
    let mut k = Kernel::new(
        CascadeConfig {
            policy: CascadePolicy::Extremal,
            max_iterations: 2,
        },
        drive(1),
    );
    let mut r = rng::stream(3, Stream::Rupture);
    let err = k.run(&mut h, &mut r, &mut Vec::new()).unwrap_err();
    let KernelError::CascadeBound {
        tick, iterations, ..
    } = err.clone()
    else {
        panic!("{err}")
    };
    assert_eq!(iterations, 2);
    assert!(err.to_string().contains(&format!("tick {tick}")), "{err}");
}

#[test]
fn annealed_replay_rebuilds_the_live_state_and_reruns_avalanches() {
    let mut live = DamageBundle::new(30, 11);
    let mut k = Kernel::new(CascadeConfig::default(), drive(0));
    let mut r = rng::stream(11, Stream::Rupture);
    let mut ticks = Vec::new();
    let end = k.run(&mut live, &mut r, &mut ticks).unwrap();
    assert!(
        ticks
            .iter()
            .any(|t| t.events.iter().any(|e| e.new_threshold.is_some()))
    );

    // Replay from logged events alone.
    let mut again = DamageBundle::new(30, 11);
    let mut k2 = Kernel::new(CascadeConfig::default(), drive(0));
    for t in &ticks {
        k2.replay_tick(&mut again, t).unwrap();
    }
    assert_eq!(again.state_digest(), end.final_digest);

    // Re-run the biggest avalanche live from the state just before it.
    let big = ticks.iter().max_by_key(|t| t.events.len()).unwrap();
    let mut before = DamageBundle::new(30, 11);
    let mut k3 = Kernel::new(CascadeConfig::default(), drive(0));
    for t in ticks.iter().take_while(|t| t.tick < big.tick) {
        k3.replay_tick(&mut before, t).unwrap();
    }
    let mut src = ThresholdSource::Logged {
        events: &big.events,
        cursor: 0,
    };
    let rerun = k3
        .run_tick(
            &mut before,
            rupture::kernel::scheduler::drive_tick(big),
            &mut src,
        )
        .unwrap();
    assert_eq!(&rerun, big);
}

// ---------------------------------------------------------------------------
// Runs through scenarios, the log file and replay.
// ---------------------------------------------------------------------------

fn small(name: &str, extra: &[&str]) -> Scenario {
    let mut sets = vec!["fiber_bundle.fibers=2000".to_string()];
    sets.extend(extra.iter().map(|s| s.to_string()));
    Scenario::from_toml_with(builtin(name).unwrap(), name, &sets).unwrap()
}

fn tmp(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("rupture-kernel-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn run_dir(s: Scenario, dir: &std::path::Path) -> Vec<u8> {
    let opts = RunOptions {
        out: Some(dir.to_path_buf()),
        force: true,
        progress: false,
        ..Default::default()
    };
    let summary = run_to_dir(s, &opts).unwrap();
    assert_eq!(summary.status, "completed");
    std::fs::read(dir.join("events.rlog")).unwrap()
}

#[test]
fn same_seed_same_bytes_other_seed_other_bytes() {
    let a = run_dir(small("fbm_local", &[]), &tmp("det-a"));
    let b = run_dir(small("fbm_local", &[]), &tmp("det-b"));
    let c = run_dir(small("fbm_local", &["scenario.seed=2"]), &tmp("det-c"));
    assert!(
        a == b,
        "same scenario and seed must give a byte-identical log"
    );
    assert!(a != c, "another seed must give another log");
    for t in ["det-a", "det-b", "det-c"] {
        let _ = std::fs::remove_dir_all(tmp(t));
    }
}

#[test]
fn replay_equals_live_and_verify_is_identical() {
    for name in ["fbm_global", "fbm_local", "fbm_schedule", "fbm_weibull"] {
        let dir = tmp(&format!("replay-{name}"));
        run_dir(small(name, &[]), &dir);
        let log = read_log(&dir.join("events.rlog")).unwrap();
        assert!(log.is_complete());
        let s = replay::replay(&log, Default::default()).unwrap();
        assert_eq!(s.digest_matches(), Some(true), "{name}");
        let v = replay::verify(&log, Default::default()).unwrap();
        assert_eq!(v.verdict, replay::Verdict::Identical, "{name}");
        assert_eq!(v.events, log.end.as_ref().unwrap().events);
        let t = replay::trace_avalanche(&log, 3, Default::default()).unwrap();
        assert_eq!(t.difference, None, "{name}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn an_altered_log_is_reported_at_the_altered_event() {
    let s = small("fbm_local", &[]);
    let mut sim = Simulation::new(s).unwrap();
    let dir = tmp("altered");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("events.rlog");
    let mut w = rupture::kernel::log::LogWriter::create(&path).unwrap();
    // Alter one event's stress (bit-level change) before it is written.
    struct Alter {
        tick: u64,
    }
    impl<H: ?Sized> rupture::kernel::TickSink<H> for Alter {
        fn record_tick(&mut self, _: &TickRecord) -> Result<(), rupture::kernel::SinkError> {
            self.tick += 1;
            Ok(())
        }
    }
    sim.run_logged(&mut w, &mut Alter { tick: 0 }).unwrap();
    w.finish().unwrap();
    let mut log = read_log(&path).unwrap();
    let (ti, ei) = log
        .ticks
        .iter()
        .enumerate()
        .find_map(|(i, t)| (t.events.len() >= 2).then_some((i, 1)))
        .unwrap();
    log.ticks[ti].events[ei].stress *= 1.0 + 1e-12;
    let tick = log.ticks[ti].tick;
    match replay::verify(&log, Default::default()).unwrap().verdict {
        replay::Verdict::Differs(d) => {
            assert_eq!(
                (d.tick, d.event, d.field.as_str()),
                (tick, Some(ei), "stress")
            );
        }
        v => panic!("{v:?}"),
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_killed_run_leaves_a_log_readable_up_to_the_last_frame() {
    let dir = tmp("killed");
    let bytes = run_dir(small("fbm_global", &[]), &dir);
    let full = read_log_bytes(&bytes, "full").unwrap();
    // Cut in the middle of the tick frames.
    for cut in [bytes.len() - 1, bytes.len() / 2, bytes.len() * 3 / 4] {
        let part = read_log_bytes(&bytes[..cut], "cut").unwrap();
        assert!(part.damage.is_some());
        assert!(part.end.is_none() && part.ticks.len() <= full.ticks.len());
        assert_eq!(part.ticks[..], full.ticks[..part.ticks.len()]);
        let msg = part.damage.clone().unwrap().to_string();
        assert!(
            msg.contains("byte offset") && msg.contains("truncated"),
            "{msg}"
        );
        // Verify compares the readable prefix and says it is only a prefix.
        let v = replay::verify(&part, Default::default()).unwrap();
        assert!(
            matches!(v.verdict, replay::Verdict::PrefixIdentical(_)),
            "{:?}",
            v.verdict
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The first events of a small seeded run, as readable YAML (rounded).
#[test]
fn snapshot_of_the_first_events() {
    let s = small("fbm_local", &["fiber_bundle.fibers=200"]);
    let mut sim = Simulation::new(s).unwrap();
    let mut ticks = Vec::new();
    sim.run(&mut ticks).unwrap();
    let lines: Vec<String> = ticks
        .iter()
        .flat_map(|t| {
            t.events.iter().map(move |e| {
                format!(
                    "tick {:3} load {:.6} it {} fiber {:3} stress {:.6} threshold {:.6}",
                    t.tick, t.load, e.iteration, e.element, e.stress, e.threshold
                )
            })
        })
        .take(25)
        .collect();
    common::assert_snapshot("fbm_local_200_first_events", &lines);
}

/// A model whose observables do not match its names is stopped at the first
/// tick with an error naming both counts (not a CSV with shifted columns).
#[test]
fn observables_must_match_their_names() {
    struct Miscounting(DamageBundle);
    impl Handler for Miscounting {
        fn model(&self) -> &'static str {
            "miscounting"
        }
        fn element_count(&self) -> usize {
            self.0.element_count()
        }
        fn apply_drive(&mut self, t: f64, load: f64) -> Result<(), HandlerError> {
            self.0.apply_drive(t, load)
        }
        fn load_to_next_threshold(&mut self) -> Result<Option<Trigger>, HandlerError> {
            self.0.load_to_next_threshold()
        }
        fn equilibrate(&mut self) -> Result<(), HandlerError> {
            self.0.equilibrate()
        }
        fn exceedances(&self, out: &mut Vec<Exceedance>) {
            self.0.exceedances(out)
        }
        fn exceedance_of(&self, e: ElementId) -> Option<Exceedance> {
            self.0.exceedance_of(e)
        }
        fn redraw_threshold(&self, e: ElementId, rng: &mut Pcg64) -> Option<f64> {
            self.0.redraw_threshold(e, rng)
        }
        fn rupture(
            &mut self,
            e: ElementId,
            t: Option<f64>,
        ) -> Result<RuptureOutcome, HandlerError> {
            self.0.rupture(e, t)
        }
        fn is_collapsed(&self) -> bool {
            self.0.is_collapsed()
        }
        fn observable_names(&self) -> Vec<String> {
            self.0.observable_names()
        }
        fn observables(&self) -> Vec<f64> {
            vec![self.0.total, 0.0]
        }
        fn state_digest(&self) -> u64 {
            self.0.state_digest()
        }
    }
    let mut h = Miscounting(DamageBundle::new(20, 3));
    let mut k = Kernel::new(
        CascadeConfig {
            policy: CascadePolicy::All,
            max_iterations: 1000,
        },
        drive(1),
    );
    let mut r = rng::stream(3, Stream::Rupture);
    let mut ticks: Vec<TickRecord> = Vec::new();
    let err = k.run(&mut h, &mut r, &mut ticks).unwrap_err().to_string();
    assert!(
        err.contains("tick 1: the model reported 2 observables but names 1"),
        "{err}"
    );
    assert!(ticks.is_empty());
}
