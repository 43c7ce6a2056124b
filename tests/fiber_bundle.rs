//! The fiber bundle against exact theory (PHYSICS.md §6), through the public API.

use rupture::disorder::ThresholdDistribution;
use rupture::kernel::{EndReason, RunEnd, TickRecord};
use rupture::scenario::{Scenario, builtin};
use rupture::simulation::Simulation;
use rupture::solvers::fiber_bundle::theory;

fn run(name: &str, sets: &[&str]) -> (Vec<TickRecord>, RunEnd) {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let s = Scenario::from_toml_with(builtin(name).unwrap(), name, &sets).unwrap();
    let mut sim = Simulation::new(s).unwrap();
    let mut ticks = Vec::new();
    let end = sim.run(&mut ticks).unwrap();
    (ticks, end)
}

/// Burst counts (bursts of size Δ = 1..=max) before the final collapse.
fn burst_counts(ticks: &[TickRecord], max: usize) -> Vec<u64> {
    let mut counts = vec![0u64; max + 1];
    // The last tick is the catastrophic burst at the critical load: not part of D(Δ).
    for t in &ticks[..ticks.len() - 1] {
        if let Some(c) = counts.get_mut(t.events.len()) {
            *c += 1;
        }
    }
    counts
}

/// Compare observed burst counts with N·D(Δ) from the Hemmer–Hansen integral.
///
/// Tolerance: the count of bursts of a given size is a sum of many weakly
/// dependent rare events, so its fluctuation is close to Poisson, σ ≈ √E.
/// Each of the small sizes must lie within 4σ, and the χ² over Δ = 1..=20 (20
/// degrees of freedom, mean 20, sd 6.3) must stay below 45 (p ≈ 0.001).
/// Finite-size corrections to the N → ∞ integral are O(1/N) relative, far
/// below σ/E ≈ 0.2 % even for Δ = 1 at N = 10⁶.
fn check_against_theory(ticks: &[TickRecord], n: u64, d: &ThresholdDistribution) {
    let counts = burst_counts(ticks, 20);
    let mut chi2 = 0.0;
    for delta in 1..=20u64 {
        let expected = n as f64 * theory::burst_density(d, delta);
        let observed = counts[delta as usize] as f64;
        let z = (observed - expected) / expected.sqrt();
        chi2 += z * z;
        if delta <= 8 {
            assert!(
                z.abs() < 4.0,
                "Δ = {delta}: observed {observed}, Hemmer–Hansen {expected:.1} (z = {z:.2})"
            );
        }
    }
    assert!(chi2 < 45.0, "χ² = {chi2:.1} over Δ = 1..20");
}

#[test]
fn global_uniform_bundle_of_a_million_fibers_follows_hemmer_hansen() {
    let n = 1_000_000u64;
    let (ticks, end) = run("fbm_global", &[]);
    assert_eq!(end.reason, EndReason::Collapse);
    assert_eq!(end.events, n, "every fiber breaks exactly once");
    let d = ThresholdDistribution::Uniform { min: 0.0, max: 1.0 };
    check_against_theory(&ticks, n, &d);
    // The collapse happens at the critical load x_c (1 − x_c) = 1/4; the
    // maximum of the empirical load curve fluctuates by O(N^(−1/2)).
    let peak = ticks.last().unwrap().load;
    assert!(
        (peak - theory::critical_load(&d)).abs() < 2e-3,
        "collapse at {peak}"
    );
    // The total number of bursts (pre-collapse) is N Σ D(Δ).
    let predicted: f64 = (1..=2000u64)
        .map(|k| theory::burst_density(&d, k))
        .sum::<f64>()
        * n as f64;
    let bursts = (ticks.len() - 1) as f64;
    assert!(
        (bursts - predicted).abs() < 5.0 * predicted.sqrt() + 0.002 * predicted,
        "{bursts} bursts, Hemmer–Hansen {predicted:.0}"
    );
}

#[test]
fn global_weibull_bundle_follows_hemmer_hansen() {
    let n = 100_000u64;
    let (ticks, _) = run("fbm_weibull", &[]);
    let d = ThresholdDistribution::Weibull {
        shape: 2.0,
        scale: 1.0,
    };
    check_against_theory(&ticks, n, &d);
}

/// With local sharing a rupture only raises the loads of others, so the set
/// broken at a fixed load is unique (the cascade is abelian): the `all` and
/// `extremal` policies must give the same avalanches tick by tick, the
/// extremal one in as many iterations as ruptures.
#[test]
fn cascade_policies_agree_on_abelian_bundles() {
    for sharing in ["global", "local"] {
        let base = [
            "fiber_bundle.fibers=5000".to_string(),
            format!("fiber_bundle.load_sharing=\"{sharing}\""),
        ];
        let sets: Vec<&str> = base.iter().map(String::as_str).collect();
        let (all, _) = run("fbm_local", &sets);
        let mut ext_sets = sets.clone();
        ext_sets.push("cascade.policy=\"extremal\"");
        let (ext, _) = run("fbm_local", &ext_sets);
        assert_eq!(all.len(), ext.len(), "{sharing}");
        for (a, e) in all.iter().zip(&ext) {
            let mut sa: Vec<u64> = a.events.iter().map(|x| x.element).collect();
            let mut se: Vec<u64> = e.events.iter().map(|x| x.element).collect();
            sa.sort_unstable();
            se.sort_unstable();
            assert_eq!(sa, se, "{sharing}, tick {}", a.tick);
            assert_eq!(e.iterations as usize, e.events.len());
            assert!(a.iterations as usize <= a.events.len());
        }
    }
}

/// Local sharing concentrates load: the ring fails well below the
/// mean-field critical load 1/4, and its largest pre-collapse burst is far
/// smaller than the global bundle's.
#[test]
fn local_sharing_is_weaker_than_global() {
    let (local, _) = run("fbm_local", &["fiber_bundle.fibers=20000"]);
    let (global, _) = run(
        "fbm_local",
        &[
            "fiber_bundle.fibers=20000",
            "fiber_bundle.load_sharing=\"global\"",
        ],
    );
    let peak = |t: &[TickRecord]| t.iter().map(|r| r.load).fold(0.0, f64::max);
    assert!(
        peak(&local) < 0.8 * peak(&global),
        "{} vs {}",
        peak(&local),
        peak(&global)
    );
}

/// A fixed schedule of finite increments merges bursts: the same bundle
/// (same seed, same thresholds) breaks completely in far fewer, larger
/// avalanches than under the infinitely slow drive.
#[test]
fn finite_increments_merge_avalanches() {
    let (stepped, stepped_end) = run("fbm_schedule", &[]);
    let (slow, slow_end) = run("fbm_global", &["fiber_bundle.fibers=100000"]);
    assert_eq!(stepped_end.reason, EndReason::Collapse);
    assert_eq!(stepped_end.events, slow_end.events);
    let avalanches = |t: &[TickRecord]| t.iter().filter(|r| !r.events.is_empty()).count();
    assert!(
        10 * avalanches(&stepped) < 7 * avalanches(&slow),
        "{} stepped vs {} slow avalanches",
        avalanches(&stepped),
        avalanches(&slow)
    );
    // Quiet ticks are logged too: the schedule ticks every 1e-5 up to collapse.
    assert!(stepped.iter().any(|r| r.events.is_empty()));
    let last = stepped.last().unwrap();
    assert!((last.load - last.tick as f64 * 1e-5).abs() < 1e-12);
}

/// The floor of `rupture bench fbm` (sort; F_k = (N − k) x_k; bursts between
/// records) gives the kernel's avalanches exactly: the same number and the
/// same sizes in the same order, for uniform and Weibull thresholds.
#[test]
fn the_records_floor_gives_the_kernels_bursts() {
    use rupture::kernel::rng::{self, Stream};
    use rupture::solvers::fiber_bundle::records::record_bursts;
    for (fibers, seed, threshold) in [
        (
            20_000,
            1,
            "{ distribution = \"uniform\", min = 0.0, max = 1.0 }",
        ),
        (
            50_000,
            7,
            "{ distribution = \"uniform\", min = 0.2, max = 0.9 }",
        ),
        (
            30_000,
            3,
            "{ distribution = \"weibull\", shape = 2.0, scale = 1.0 }",
        ),
    ] {
        let sets = [
            format!("fiber_bundle.fibers={fibers}"),
            format!("scenario.seed={seed}"),
            format!("fiber_bundle.threshold={threshold}"),
        ];
        let sets: Vec<&str> = sets.iter().map(String::as_str).collect();
        let (ticks, end) = run("fbm_global", &sets);
        assert_eq!(end.reason, EndReason::Collapse);
        let kernel: Vec<u64> = ticks
            .iter()
            .filter(|t| !t.events.is_empty())
            .map(|t| t.events.len() as u64)
            .collect();
        let s = Scenario::from_toml_with(
            builtin("fbm_global").unwrap(),
            "fbm_global",
            &sets.iter().map(|s| s.to_string()).collect::<Vec<_>>(),
        )
        .unwrap();
        let mut x = s
            .solver
            .fiber_bundle()
            .unwrap()
            .draw_thresholds(&mut rng::stream(seed, Stream::Disorder));
        let floor = record_bursts(&mut x);
        assert!(
            kernel.len() > 1000,
            "{fibers} fibers: {} bursts",
            kernel.len()
        );
        assert_eq!(
            floor.len(),
            kernel.len(),
            "{fibers} fibers, seed {seed}: burst count"
        );
        assert!(
            floor == kernel,
            "{fibers} fibers, seed {seed}: burst sizes differ"
        );
    }
}

/// Counts the events handed over in chunks and keeps the records (what the
/// run's CSV needs: each avalanche's size).
#[derive(Default)]
struct ChunkCounter {
    streamed: u64,
    sizes: Vec<u64>,
}

impl<H: ?Sized> rupture::kernel::TickSink<H> for ChunkCounter {
    fn record_tick(&mut self, r: &TickRecord) -> Result<(), rupture::kernel::SinkError> {
        self.sizes
            .push(std::mem::take(&mut self.streamed) + r.events.len() as u64);
        Ok(())
    }
    fn event_chunk(&self) -> Option<usize> {
        Some(usize::MAX)
    }
    fn record_events(
        &mut self,
        _tick: u64,
        events: &[rupture::kernel::RuptureEvent],
    ) -> Result<(), rupture::kernel::SinkError> {
        self.streamed += events.len() as u64;
        Ok(())
    }
}

/// A bundle whose final avalanche spans several part frames (parts of 97
/// events here, 2²⁰ in a run): the log is the same byte for byte whether the
/// kernel streams the events during the cascade or hands each tick over
/// whole, its format version is 2, it reads back as the unlogged run's tick
/// records, and the streaming sink sees every avalanche's full size.
#[test]
fn a_large_tick_streamed_in_parts_logs_as_handed_over_whole() {
    use rupture::kernel::log::{FORMAT_VERSION, LogWriter, read_log};
    let sets = ["fiber_bundle.fibers=3000"];
    let (ticks, end) = run("fbm_global", &sets);
    assert!(ticks.iter().map(|t| t.events.len()).max().unwrap() > 3 * 97);
    let dir = std::env::temp_dir().join(format!("rupture-fbm-parts-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut logs = Vec::new();
    for streamed in [false, true] {
        let path = dir.join(format!("{streamed}.rlog"));
        let s = Scenario::from_toml_with(
            builtin("fbm_global").unwrap(),
            "fbm_global",
            &sets.map(String::from),
        )
        .unwrap();
        let mut sim = Simulation::new(s).unwrap();
        let mut log = LogWriter::create(&path).unwrap().with_part_events(97);
        let mut counter = ChunkCounter::default();
        let logged_end = if streamed {
            sim.run_logged(&mut log, &mut counter).unwrap()
        } else {
            sim.run_logged(&mut log, &mut rupture::kernel::scheduler::NullSink)
                .unwrap()
        };
        log.finish().unwrap();
        assert_eq!(logged_end, end);
        if streamed {
            let sizes: Vec<u64> = ticks.iter().map(|t| t.events.len() as u64).collect();
            assert_eq!(counter.sizes, sizes, "the sizes seen by a streaming sink");
        }
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(bytes[8..12], FORMAT_VERSION.to_le_bytes());
        let c = read_log(&path).unwrap();
        assert!(c.is_complete());
        assert_eq!(c.ticks, ticks);
        logs.push(bytes);
    }
    assert!(logs[0] == logs[1], "streamed and whole logs differ");
    let _ = std::fs::remove_dir_all(&dir);
}
