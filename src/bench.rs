//! `rupture bench`: measured performance, printed, never asserted in tests.
//!
//! `bench fbm` times the global fiber bundle's full `run` path (model,
//! kernel, log, CSV) against its floor, the same bursts computed without the
//! kernel ([`crate::solvers::fiber_bundle::records`]), in CPU time, with the
//! peak resident memory per fiber of each, and, when a python with numpy is
//! found, the CPU time of the numpy program's computation
//! (`benches/fbm_numpy.py`, run as a child) and the run's ratio to it.
//!
//! `bench crack-path` times the three parts of one step of the crack-path
//! solver on the initial notch of a crack-path scenario (`crack_path_kink`
//! with `--set` overrides): the remesh ([`generate`]: constrained Delaunay
//! triangulation, refinement, P2 numbering), the elastic solve (assembly,
//! LDLᵀ factorization, solve: [`Elastic::solve`]) and the tip rule (stress
//! recovery and the ring fit at every tip), each the best CPU time of
//! `--repeat` calls.
//!
//! `bench crack-path-kgd` runs the hydraulic crack-path KGD
//! (`crack_path_kgd_smoke` with `--set` overrides), by default also its
//! half model (`crack_path_kgd_half_smoke`, the same overrides), and the
//! straight-path cohesive FEM's `kgd_cohesive_smoke` to the same end time, each once in
//! this process, and reports their CPU times (the ticks, the builds
//! excluded), the ratio (issue 23's goal: 2) and the crack path's
//! machine-independent counts: solves, iterations, assemblies, symbolic and
//! numeric factorizations, condensations onto the crack terms and the
//! iterations solved on them.
//!
//! [`generate`]: crate::numerics::tri::mesh::generate
//! [`Elastic::solve`]: crate::solvers::crack_path::elastic::Elastic::solve
//!
//! `bench lattice` runs the same flux-driven lattice cascade twice, with the
//! incremental (low-rank) solver and with a refactorization after every
//! rupture iteration, and times one triangular solve on the same factor
//! (faer's full solve, and the same solve by this crate's own forward and
//! backward kernels, which the low-rank path uses); ratios are against
//! baselines measured in the same run. Besides wall time it reports the
//! process CPU time of the same spans (Linux `/proc/self/task/*/schedstat`),
//! which other processes on a shared machine disturb much less. With
//! `--repeat N` the two runs alternate N times and the solve is timed N
//! times, each time right after the incremental run; every timing reported is
//! the best of its N (noise on a shared machine only ever adds time), so the
//! ratios compare like with like. The machine's speed also drifts from minute
//! to minute, so each repetition's incremental time over the solve timed
//! right after it is reported too (paired ratios).

use std::cell::RefCell;
use std::rc::Rc;
use std::time::Instant;

use serde::Serialize;

use crate::kernel::TickRecord;
use crate::numerics::sparse::{LdltFactor, MemoryParts, SolveProfile, observe_phases};
use crate::scenario::{Scenario, builtin};
use crate::simulation::Simulation;
use crate::solvers::crack_path::hydraulic::SolveCounts;
use crate::solvers::lattice::Lattice;

/// Why a benchmark could not run.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// The benchmark's scenario is not valid.
    #[error(transparent)]
    Scenario(#[from] crate::scenario::ScenarioError),
    /// The model could not be built or the run failed.
    #[error(transparent)]
    Run(#[from] crate::simulation::RunError),
    /// The kernel stopped.
    #[error(transparent)]
    Kernel(#[from] crate::kernel::KernelError),
    /// The lattice could not be built.
    #[error(transparent)]
    Handler(#[from] crate::kernel::HandlerError),
    /// The ensemble failed.
    #[error(transparent)]
    Ensemble(#[from] crate::ensemble::EnsembleError),
    /// A file the benchmark wrote cannot be read back.
    #[error("{path}: {what}")]
    Output {
        /// The file.
        path: String,
        /// What is wrong.
        what: String,
    },
    /// Arguments or a scenario this benchmark does not measure.
    #[error("{0}")]
    Usage(&'static str),
    /// The crack-path mesh could not be made.
    #[error(transparent)]
    Mesh(#[from] crate::numerics::tri::mesh::MeshError),
    /// The crack-path elastic problem could not be solved.
    #[error(transparent)]
    Elastic(#[from] crate::solvers::crack_path::elastic::ElasticError),
    /// The tip rule could not be evaluated.
    #[error(transparent)]
    Tip(#[from] crate::solvers::crack_path::tip::TipError),
}

impl BenchError {
    /// The exit status: 2 for bad input (the scenario, the arguments), 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            BenchError::Scenario(_) | BenchError::Usage(_) => 2,
            _ => 1,
        }
    }
}

/// Result of `rupture bench lattice`.
#[derive(Debug, Clone, Serialize)]
pub struct LatticeBench {
    /// Cells per side L.
    pub size: usize,
    /// Unknowns of the u–p system.
    pub dofs: usize,
    /// Ticks run.
    pub ticks: u64,
    /// Repetitions: every timing below is the best of this many.
    pub repeat: u32,
    /// Equilibrium solves per run (one per drive tick plus one per rupture iteration).
    pub iterations: u64,
    /// Rupture events per run.
    pub events: u64,
    /// Wall time per solve, incremental solver (ms).
    pub iteration_ms_incremental: f64,
    /// Wall time per solve, refactor every iteration (ms; `None` with `--no-baseline`).
    pub iteration_ms_refactor: Option<f64>,
    /// One triangular solve on the factor of the initial matrix, faer's full solve (ms, median of 21 solves; best of the repetitions).
    pub solve_ms: f64,
    /// iteration_ms_refactor / iteration_ms_incremental.
    pub speedup: Option<f64>,
    /// iteration_ms_incremental / solve_ms.
    pub iteration_over_solve: f64,
    /// The same solve by the crate's own forward and backward kernels, whose halves the low-rank path uses (ms, median of 21; best of the repetitions).
    pub own_solve_ms: f64,
    /// iteration_ms_incremental / own_solve_ms.
    pub iteration_over_own_solve: f64,
    /// Per repetition: its incremental wall time per solve over the solve timed right after it (same minute of the machine).
    pub iteration_over_solve_paired: Vec<f64>,
    /// True when every run (both solvers, every repetition) ruptured the same elements in the same order; `None` when only one run was made.
    pub same_events: Option<bool>,
    /// CPU time per solve, incremental solver (ms; `None` without /proc, or for a run shorter than 0.1 s).
    pub cpu_iteration_ms_incremental: Option<f64>,
    /// CPU time per solve, refactor every iteration (ms).
    pub cpu_iteration_ms_refactor: Option<f64>,
    /// CPU time of one triangular solve (ms, mean over a loop of ≥ 0.5 s).
    pub cpu_solve_ms: Option<f64>,
    /// cpu_iteration_ms_refactor / cpu_iteration_ms_incremental.
    pub cpu_speedup: Option<f64>,
    /// cpu_iteration_ms_incremental / cpu_solve_ms.
    pub cpu_iteration_over_solve: Option<f64>,
    /// The incremental solver's own phase timings and counts, from its fastest repetition.
    pub profile_incremental: SolveProfile,
    /// Wall time per solve of that repetition outside the linear solver (the lattice's exceedance scan, ruptures, right-hand sides; the kernel), ms.
    pub outside_solver_ms: f64,
    /// Wall time per rupture event, incremental solver, refactorizations included (ms).
    pub ms_per_event: f64,
    /// CPU time per rupture event, incremental solver, refactorizations included (ms).
    pub cpu_ms_per_event: Option<f64>,
    /// Nonzeros of L (diagonal included) of the initial factor.
    pub factor_nnz: usize,
    /// Bytes of the initial factor's values (L and D as faer stores them).
    pub factor_bytes: usize,
    /// Heap bytes the incremental run's solver held at its end, by part (buffers keep their largest size, so this is their peak).
    pub solver_memory: MemoryParts,
    /// Peak resident set size during the first incremental run minus the resident set size before it (bytes).
    pub run_rss_increment: Option<u64>,
    /// The same peak up to the end of the model's build (assembly, first factorization), bytes.
    pub build_rss_increment: Option<u64>,
    /// The same peak within each phase of that build, in order: (phase, bytes).
    pub build_phases: Vec<(&'static str, u64)>,
    /// The same peak during the ticks after the build, bytes.
    pub ticks_rss_increment: Option<u64>,
}

impl std::fmt::Display for LatticeBench {
    /// What `rupture bench lattice` prints before its JSON line: the timings,
    /// the ratios, and the incremental solver's phases per solve.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let baseline = match (self.iteration_ms_refactor, self.speedup) {
            (Some(ms), Some(sp)) => format!("refactor {ms:.3} ms (speedup {sp:.2})"),
            _ => "no refactor baseline".to_string(),
        };
        let same = self
            .same_events
            .map_or("one run, nothing to compare".to_string(), |s| s.to_string());
        writeln!(
            f,
            "lattice {0}×{0}: {1} unknowns, {2} solves, {3} events; per solve: incremental {4:.3} ms, {5}; one triangular solve {6:.3} ms (incremental/solve {7:.2}); same events: {8}",
            self.size,
            self.dofs,
            self.iterations,
            self.events,
            self.iteration_ms_incremental,
            baseline,
            self.solve_ms,
            self.iteration_over_solve,
            same
        )?;
        let paired: Vec<String> = self
            .iteration_over_solve_paired
            .iter()
            .map(|r| format!("{r:.2}"))
            .collect();
        writeln!(
            f,
            "incremental/solve per repetition (the solve timed right after the run): {}",
            paired.join(", ")
        )?;
        writeln!(
            f,
            "the same solve by this crate's own forward and backward kernels: {:.3} ms (incremental/own solve {:.2})",
            self.own_solve_ms, self.iteration_over_own_solve
        )?;
        match (self.cpu_speedup, self.cpu_iteration_over_solve) {
            (Some(sp), Some(ios)) => {
                writeln!(f, "CPU time: speedup {sp:.2}, incremental/solve {ios:.2}")?
            }
            (None, Some(ios)) => writeln!(f, "CPU time: incremental/solve {ios:.2}")?,
            _ => {}
        }
        let p = &self.profile_incremental;
        writeln!(
            f,
            "incremental, fastest repetition, ms per solve ({} solves: {} low-rank ({} certified), {} refactorizations, {} fallbacks, {} refinement steps, {} new columns):",
            p.solves,
            p.low_rank_solves,
            p.certified,
            p.refactorizations,
            p.fallbacks,
            p.refinement_steps,
            p.new_columns
        )?;
        let per_solve = |s: f64| s * 1e3 / self.iterations as f64;
        for (name, s) in p.phases() {
            writeln!(f, "  {:>7.3}  {name}", per_solve(s))?;
        }
        write!(
            f,
            "  {:>7.3}  outside the linear solver",
            self.outside_solver_ms
        )?;
        if p.certified > 0 {
            write!(
                f,
                "\nlargest backward-error bound a certificate accepted: {:.1e} (accepted up to {:e})",
                p.certified_bound_max,
                crate::numerics::sparse::ACCEPT_ETA
            )?;
        }
        let cpu_event = self
            .cpu_ms_per_event
            .map_or(String::new(), |c| format!(", CPU {c:.3} ms"));
        write!(
            f,
            "\nper rupture event, refactorizations included: {:.3} ms{cpu_event} ({} events; {} refactorizations in the window, {:.1} ms each)",
            self.ms_per_event,
            self.events,
            p.refactorizations,
            if p.refactorizations > 0 {
                p.refactor_s * 1e3 / p.refactorizations as f64
            } else {
                0.0
            }
        )?;
        if p.refactorizations == 0 {
            write!(
                f,
                "\nwarning: no refactorization in the window, so the cost per event is biased low; raise --ticks"
            )?;
        }
        let mb = |b: usize| b as f64 / 1e6;
        let rss = |b: Option<u64>| {
            b.map_or("not measured".to_string(), |b| {
                format!(
                    "{:.1} MB, {:.2}× the factor",
                    mb(b as usize),
                    b as f64 / self.factor_bytes as f64
                )
            })
        };
        write!(
            f,
            "\nmemory: factor {:.1} MB ({} nonzeros of L); the run's peak resident set {} (up to the end of the model's build: {}); its solver holds, by part:\n{}",
            mb(self.factor_bytes),
            self.factor_nnz,
            rss(self.run_rss_increment),
            rss(self.build_rss_increment),
            self.solver_memory
        )?;
        if !self.build_phases.is_empty() {
            write!(f, "\nthe run's peak resident set by phase:")?;
            for (name, b) in &self.build_phases {
                write!(f, "\n  {}  the build: {name}", rss(Some(*b)))?;
            }
            write!(f, "\n  {}  the ticks", rss(self.ticks_rss_increment))?;
        }
        Ok(())
    }
}

/// CPU time of this process so far (ns), summed over its threads; `None` where /proc is unavailable.
fn process_cpu_ns() -> Option<u64> {
    let mut total = 0u64;
    for entry in std::fs::read_dir("/proc/self/task").ok()? {
        let path = entry.ok()?.path().join("schedstat");
        let text = std::fs::read_to_string(path).ok()?;
        total += text.split_whitespace().next()?.parse::<u64>().ok()?;
    }
    Some(total)
}

/// CPU seconds of this process so far, including its threads that have
/// ended (a rayon pool's), from `utime + stime` of /proc/self/stat in
/// USER_HZ = 100 ticks per second (10 ms resolution); `None` without /proc.
fn process_cpu_seconds() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name (which may hold spaces).
    let rest = &text[text.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    // utime and stime are fields 14 and 15 of the line, 12 and 13 of `rest`.
    let ticks = f.get(11)?.parse::<u64>().ok()? + f.get(12)?.parse::<u64>().ok()?;
    Some(ticks as f64 / 100.0)
}

/// CPU milliseconds between two [`process_cpu_ns`] readings.
fn cpu_ms(start: Option<u64>, end: Option<u64>) -> Option<f64> {
    Some(end?.checked_sub(start?)? as f64 / 1e6)
}

fn scenario(
    size: usize,
    ticks: u64,
    solver: &str,
    extra: &[String],
) -> Result<Scenario, BenchError> {
    let mut sets = vec![
        format!("lattice.nx={size}"),
        format!("lattice.ny={size}"),
        format!("drive.ticks={ticks}"),
        format!("lattice.solver=\"{solver}\""),
    ];
    sets.extend(extra.iter().cloned());
    let text = builtin("lattice_flux_smoke").ok_or(BenchError::Usage(
        "the built-in lattice_flux_smoke is missing",
    ))?;
    Ok(Scenario::from_toml_with(text, "bench", &sets)?)
}

/// Shortest span whose CPU time is reported: the per-thread counters advance
/// at scheduler events (a tick is 1–4 ms), so a much shorter span can read as zero.
const MIN_CPU_SPAN_MS: f64 = 100.0;

/// One timed run: wall and CPU milliseconds (CPU `None` below
/// [`MIN_CPU_SPAN_MS`]), its ticks, and its lattice solver's phase profile.
struct TimedRun {
    wall: f64,
    cpu: Option<f64>,
    ticks: Vec<TickRecord>,
    profile: SolveProfile,
    memory: MemoryParts,
    /// Peak resident set size during the run minus the resident set size
    /// before it (bytes; `None` where /proc or the peak reset is unavailable).
    rss_increment: Option<u64>,
    /// The same peak while the model was built (before its first tick).
    build_rss_increment: Option<u64>,
    /// The same peak in each phase of the build, in order (empty where unmeasured).
    build_phases: Vec<(&'static str, u64)>,
    /// The same peak during the ticks, after the build.
    ticks_rss_increment: Option<u64>,
}

fn timed_run(s: Scenario) -> Result<TimedRun, BenchError> {
    let rss0 = rss_bytes().filter(|_| reset_peak_rss());
    // Each phase's peak: read and reset the high-water mark at its end.
    let phases: Rc<RefCell<Vec<(&'static str, u64)>>> = Rc::default();
    let record = {
        let phases = Rc::clone(&phases);
        move |name: &'static str| {
            if let Some((before, peak)) = rss0.zip(peak_rss_bytes()) {
                phases
                    .borrow_mut()
                    .push((name, peak.saturating_sub(before)));
                reset_peak_rss();
            }
        }
    };
    let previous = observe_phases(Some(Box::new(record.clone())));
    let sim = Simulation::new(s);
    record("the rest");
    observe_phases(previous);
    let mut sim = sim?;
    let build_phases = phases.borrow().clone();
    let build_rss_increment = build_phases.iter().map(|p| p.1).max();
    let mut ticks = Vec::new();
    let cpu0 = process_cpu_ns();
    let start = Instant::now();
    sim.run(&mut ticks)?;
    let wall = start.elapsed().as_secs_f64() * 1e3;
    let cpu = cpu_ms(cpu0, process_cpu_ns()).filter(|_| wall >= MIN_CPU_SPAN_MS);
    let profile = sim.handler.solve_profile().ok_or(BenchError::Usage(
        "the benchmark scenario did not build a model with a sparse solver",
    ))?;
    // The ticks' own peak (the high-water mark was last reset at the build's end).
    let ticks_rss_increment = rss0
        .zip(peak_rss_bytes())
        .map(|(before, peak)| peak.saturating_sub(before));
    let rss_increment = ticks_rss_increment.max(build_rss_increment);
    let memory = sim.handler.solver_memory().unwrap_or_default();
    Ok(TimedRun {
        wall,
        cpu,
        ticks,
        profile,
        memory,
        rss_increment,
        build_rss_increment,
        build_phases,
        ticks_rss_increment,
    })
}

/// Run the lattice benchmark on an L × L flux case for `ticks` ticks, with
/// optional `key=value` scenario overrides (e.g. the cascade policy); every
/// timing is the best of `repeat` repetitions.  Without `baseline` the
/// refactor-every-iteration runs are skipped (their fields are `None`).
pub fn bench_lattice(
    size: usize,
    ticks: u64,
    repeat: u32,
    extra: &[String],
    baseline: bool,
) -> Result<LatticeBench, BenchError> {
    if size == 0 || ticks == 0 || repeat == 0 {
        return Err(BenchError::Usage(
            "--size, --ticks and --repeat must be ≥ 1",
        ));
    }
    let inc = scenario(size, ticks, "incremental", extra)?;
    let refactor = scenario(size, ticks, "refactor", extra)?;
    let cfg = inc
        .solver
        .lattice()
        .cloned()
        .ok_or(BenchError::Usage("no [lattice] section"))?;
    // Best of the repetitions; a CPU time missing in any of them stays missing.
    let best_opt = |a: Option<f64>, b: Option<f64>| Some(a?.min(b?));
    let (mut ms_inc, mut ms_ref) = (f64::INFINITY, f64::INFINITY);
    let (mut cpu_inc, mut cpu_ref) = (Some(f64::INFINITY), Some(f64::INFINITY));
    let mut same_events = true;
    let mut run_inc: Vec<TickRecord> = Vec::new();
    let mut profile = SolveProfile::default();
    let (mut solver_memory, mut run_rss_increment, mut build_rss_increment) =
        (MemoryParts::default(), None, None);
    let (mut build_phases, mut ticks_rss_increment) = (Vec::new(), None);

    // The yardstick: one triangular solve on the factor of the initial matrix.
    let n_trusses = Lattice::truss_count(size, size);
    let lattice = Lattice::new(&cfg, vec![0.5; n_trusses], 1.0)?;
    let factor = lattice.solver().factor();
    let dofs = factor.n();
    let rhs: Vec<f64> = (0..dofs)
        .map(|i| ((i * 7919) % 101) as f64 / 101.0)
        .collect();
    let (mut solve_ms, mut cpu_solve_ms) = (f64::INFINITY, Some(f64::INFINITY));
    let mut own_solve_ms = f64::INFINITY;
    // Each repetition's incremental wall time, and its solve timed right after it.
    let mut pairs: Vec<(f64, f64)> = Vec::new();
    for r in 0..repeat {
        let TimedRun {
            wall: w_inc,
            cpu: c_inc,
            ticks: this_inc,
            profile: p_inc,
            memory,
            rss_increment,
            build_rss_increment: build_rss,
            build_phases: phases,
            ticks_rss_increment: ticks_rss,
        } = timed_run(inc.clone())?;
        if r == 0 {
            (solver_memory, run_rss_increment, build_rss_increment) =
                (memory, rss_increment, build_rss);
            (build_phases, ticks_rss_increment) = (phases, ticks_rss);
        }
        if w_inc < ms_inc {
            profile = p_inc;
        }
        let (median, c_solve) = time_solve(factor, &rhs);
        own_solve_ms = own_solve_ms.min(median_ms(|| {
            std::hint::black_box(factor.solve_by_halves(&rhs));
        }));
        let (w_ref, c_ref) = if baseline {
            let run = timed_run(refactor.clone())?;
            same_events &= same_ruptures(&this_inc, &run.ticks);
            (run.wall, run.cpu)
        } else {
            (f64::INFINITY, None)
        };
        if r == 0 {
            run_inc = this_inc;
        } else {
            same_events &= same_ruptures(&run_inc, &this_inc);
        }
        pairs.push((w_inc, median));
        (ms_inc, ms_ref) = (ms_inc.min(w_inc), ms_ref.min(w_ref));
        (cpu_inc, cpu_ref) = (best_opt(cpu_inc, c_inc), best_opt(cpu_ref, c_ref));
        solve_ms = solve_ms.min(median);
        cpu_solve_ms = best_opt(cpu_solve_ms, c_solve);
    }
    let solves: u64 = run_inc.iter().map(|t| u64::from(t.iterations) + 1).sum();
    let paired: Vec<f64> = pairs.iter().map(|&(w, s)| w / solves as f64 / s).collect();
    let per = |ms: Option<f64>| ms.map(|v| v / solves as f64);
    let (cpu_it_inc, cpu_it_ref) = (per(cpu_inc), per(cpu_ref));

    let it_inc = ms_inc / solves as f64;
    let it_ref = baseline.then_some(ms_ref / solves as f64);
    let events: u64 = run_inc.iter().map(|t| t.events.len() as u64).sum();
    let per_event = |ms: f64| ms / events.max(1) as f64;
    Ok(LatticeBench {
        ms_per_event: per_event(ms_inc),
        cpu_ms_per_event: cpu_inc.map(per_event),
        factor_nnz: factor.factor_nnz(),
        factor_bytes: factor.factor_bytes(),
        solver_memory,
        run_rss_increment,
        build_rss_increment,
        build_phases,
        ticks_rss_increment,
        size,
        dofs,
        ticks,
        repeat,
        iterations: solves,
        events,
        iteration_ms_incremental: it_inc,
        iteration_ms_refactor: it_ref,
        solve_ms,
        speedup: it_ref.map(|r| r / it_inc),
        iteration_over_solve: it_inc / solve_ms,
        iteration_over_solve_paired: paired,
        own_solve_ms,
        iteration_over_own_solve: it_inc / own_solve_ms,
        same_events: (baseline || repeat > 1).then_some(same_events),
        cpu_iteration_ms_incremental: cpu_it_inc,
        cpu_iteration_ms_refactor: cpu_it_ref,
        cpu_solve_ms,
        cpu_speedup: cpu_it_ref.zip(cpu_it_inc).map(|(r, i)| r / i),
        cpu_iteration_over_solve: cpu_it_inc.zip(cpu_solve_ms).map(|(i, s)| i / s),
        outside_solver_ms: it_inc - profile.total_s() * 1e3 / solves as f64,
        profile_incremental: profile,
    })
}

/// Wall time of one solve with `factor` (ms, median of 21) and its CPU time
/// (ms, mean over a loop of ≥ 0.5 s: CPU time is accounted at scheduler ticks).
fn time_solve(factor: &LdltFactor, rhs: &[f64]) -> (f64, Option<f64>) {
    let median = median_ms(|| {
        let mut x = rhs.to_vec();
        factor.solve_in_place(&mut x);
    });
    let reps = ((500.0 / median.max(1e-3)).ceil() as usize).clamp(21, 100_000);
    let cpu0 = process_cpu_ns();
    for _ in 0..reps {
        let mut x = rhs.to_vec();
        factor.solve_in_place(&mut x);
    }
    let cpu = cpu_ms(cpu0, process_cpu_ns()).map(|ms| ms / reps as f64);
    (median, cpu)
}

/// Median wall time of 21 calls (ms).
fn median_ms(mut call: impl FnMut()) -> f64 {
    let mut samples: Vec<f64> = (0..21)
        .map(|_| {
            let start = Instant::now();
            call();
            start.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    samples.sort_by(f64::total_cmp);
    samples[samples.len() / 2]
}

/// True when two runs ruptured the same elements in the same order, iteration by iteration.
fn same_ruptures(a: &[TickRecord], b: &[TickRecord]) -> bool {
    a.len() == b.len()
        && a.iter().zip(b).all(|(x, y)| {
            x.events.len() == y.events.len()
                && x.events
                    .iter()
                    .zip(&y.events)
                    .all(|(p, q)| (p.iteration, p.element) == (q.iteration, q.element))
        })
}

/// Result of `rupture bench ensemble`.
#[derive(Debug, Clone, Serialize)]
pub struct EnsembleBench {
    /// Scenario of the ensemble.
    pub scenario: String,
    /// Realizations per run.
    pub realizations: u64,
    /// Worker threads of the parallel run.
    pub jobs: usize,
    /// Wall seconds with one worker (the baseline).
    pub wall_seconds_1: f64,
    /// Wall seconds with `jobs` workers.
    pub wall_seconds_jobs: f64,
    /// Realizations per minute with one worker.
    pub realizations_per_minute_1: f64,
    /// Realizations per minute with `jobs` workers.
    pub realizations_per_minute_jobs: f64,
    /// wall_seconds_1 / wall_seconds_jobs.
    pub speedup: f64,
    /// speedup / jobs.
    pub parallel_efficiency: f64,
    /// True when both runs wrote byte-identical ensemble.json and avalanches.csv.
    pub identical: bool,
    /// CPU seconds of this process during the one-worker run (10 ms resolution; `None` without /proc).
    pub cpu_seconds_1: Option<f64>,
    /// CPU seconds during the `jobs`-worker run.
    pub cpu_seconds_jobs: Option<f64>,
    /// cpu_seconds_1 / cpu_seconds_jobs: the same work should cost the same
    /// CPU time on more workers (1.0), whatever else the machine is doing,
    /// while the wall-clock efficiency drops when other processes take cores.
    pub cpu_efficiency: Option<f64>,
}

impl std::fmt::Display for EnsembleBench {
    /// What `rupture bench ensemble` prints before its JSON line: both runs, the speedup and the efficiencies.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "ensemble of {} × {}: 1 worker {:.2} s ({:.1}/min), {} workers {:.2} s ({:.1}/min); speedup {:.2}, parallel efficiency {:.2}; identical outputs: {}",
            self.realizations,
            self.scenario,
            self.wall_seconds_1,
            self.realizations_per_minute_1,
            self.jobs,
            self.wall_seconds_jobs,
            self.realizations_per_minute_jobs,
            self.speedup,
            self.parallel_efficiency,
            self.identical
        )?;
        if let (Some(c1), Some(cj), Some(e)) = (
            self.cpu_seconds_1,
            self.cpu_seconds_jobs,
            self.cpu_efficiency,
        ) {
            write!(
                f,
                "\nCPU time: 1 worker {c1:.2} s, {} workers {cj:.2} s; CPU-time efficiency {e:.2} (1.00: no CPU spent on parallelism; unlike the wall-clock efficiency, other load on the machine does not lower it)",
                self.jobs
            )?;
        }
        Ok(())
    }
}

/// Run the same ensemble with one worker and with `jobs` workers (into
/// temporary directories, removed afterwards) and compare.
pub fn bench_ensemble(
    scenario: &str,
    sets: &[String],
    realizations: u64,
    jobs: usize,
) -> Result<EnsembleBench, BenchError> {
    use crate::ensemble::{EnsembleOptions, run_ensemble};
    let s = Scenario::load(scenario, sets)?;
    let root = std::env::temp_dir().join(format!("rupture-bench-ensemble-{}", std::process::id()));
    let mut walls = Vec::new();
    let mut cpus = Vec::new();
    for (k, j) in [1, jobs].into_iter().enumerate() {
        let opts = EnsembleOptions {
            out: root.join(format!("run{k}")),
            realizations,
            jobs: j,
            shard: None,
            progress: false,
        };
        let started = Instant::now();
        let cpu_start = process_cpu_seconds();
        run_ensemble(&s, &opts)?;
        walls.push(started.elapsed().as_secs_f64());
        cpus.push(process_cpu_seconds().zip(cpu_start).map(|(b, a)| b - a));
    }
    let same = |f: &str| {
        std::fs::read(root.join("run0").join(f)).ok()
            == std::fs::read(root.join("run1").join(f)).ok()
    };
    let identical = same("ensemble.json") && same("avalanches.csv");
    // Best effort: a leftover temporary directory is not worth failing the benchmark.
    let _ = std::fs::remove_dir_all(&root);
    let per_minute = |w: f64| realizations as f64 * 60.0 / w;
    Ok(EnsembleBench {
        scenario: s.scenario.name.clone(),
        realizations,
        jobs,
        wall_seconds_1: walls[0],
        wall_seconds_jobs: walls[1],
        realizations_per_minute_1: per_minute(walls[0]),
        realizations_per_minute_jobs: per_minute(walls[1]),
        speedup: walls[0] / walls[1],
        parallel_efficiency: walls[0] / walls[1] / jobs as f64,
        identical,
        cpu_seconds_1: cpus[0],
        cpu_seconds_jobs: cpus[1],
        cpu_efficiency: match (cpus[0], cpus[1]) {
            (Some(a), Some(b)) if b > 0.0 => Some(a / b),
            _ => None,
        },
    })
}

/// Result of `rupture bench fbm`.
#[derive(Debug, Clone, Serialize)]
pub struct FbmBench {
    /// Fibers N.
    pub fibers: u64,
    /// Seed of both.
    pub seed: u64,
    /// Bursts (avalanches) of the floor.
    pub avalanches_floor: u64,
    /// Avalanches of the run (from its `avalanches.csv`).
    pub avalanches_run: u64,
    /// Rupture events of the run.
    pub events: u64,
    /// True when the run's avalanche sizes, in order, are the floor's.
    pub same_bursts: bool,
    /// CPU ms of the floor: draw the thresholds, sort, records of F_k = (N − k) x_k.
    pub floor_cpu_ms: Option<f64>,
    /// CPU ms of the full `run` path (model, kernel, log, CSV, summary), outputs in a temporary directory.
    pub run_cpu_ms: Option<f64>,
    /// run_cpu_ms / floor_cpu_ms.
    pub ratio: Option<f64>,
    /// Wall ms of the floor.
    pub floor_wall_ms: f64,
    /// Wall ms of the run.
    pub run_wall_ms: f64,
    /// Peak resident memory of the process during the floor, bytes per fiber (VmHWM, reset before it).
    pub floor_peak_bytes_per_fiber: Option<f64>,
    /// Peak resident memory during the run, bytes per fiber (VmHWM, reset before it; without the reset, the process's peak so far).
    pub run_peak_bytes_per_fiber: Option<f64>,
    /// Whether the peak was reset before each part (`/proc/self/clear_refs`); when false both peaks include what ran before.
    pub peak_reset: bool,
    /// Size of the run's event log, bytes.
    pub log_bytes: u64,
    /// CPU ms of writing the run's log alone (its frames encoded, checksummed
    /// and written again, from its records read back; no model, no kernel,
    /// no CSV): a floor of the run that the floor above does not pay.
    pub log_only_cpu_ms: Option<f64>,
    /// CPU ms of the numpy program's computation (draw, sort,
    /// records; `benches/fbm_numpy.py`, its own measure), when a python with
    /// numpy is found ([`numpy_python`]); None otherwise.
    pub numpy_cpu_ms: Option<f64>,
    /// run_cpu_ms / numpy_cpu_ms: the run against the numpy reference.
    pub numpy_ratio: Option<f64>,
}

impl std::fmt::Display for FbmBench {
    /// What `rupture bench fbm` prints before its JSON line.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let ms = |x: Option<f64>| x.map_or("—".to_string(), |v| format!("{v:.0} ms"));
        let b = |x: Option<f64>| x.map_or("—".to_string(), |v| format!("{v:.1} B"));
        writeln!(
            f,
            "fiber bundle, {} fibers (global, uniform, quasi-static), seed {}: {} avalanches, {} events, log {:.1} MB; same bursts as the floor: {}",
            self.fibers,
            self.seed,
            self.avalanches_run,
            self.events,
            self.log_bytes as f64 / 1e6,
            self.same_bursts
        )?;
        writeln!(
            f,
            "CPU time: floor (draw, sort, records of F_k) {}, run (model, kernel, log, CSV) {}; run/floor {}",
            ms(self.floor_cpu_ms),
            ms(self.run_cpu_ms),
            self.ratio.map_or("—".to_string(), |r| format!("{r:.2}"))
        )?;
        writeln!(
            f,
            "CPU time of the run's log alone (encode, CRC, write its {:.1} MB again): {}; run/(floor + log alone) {}",
            self.log_bytes as f64 / 1e6,
            ms(self.log_only_cpu_ms),
            match (self.run_cpu_ms, self.floor_cpu_ms, self.log_only_cpu_ms) {
                (Some(r), Some(f), Some(l)) => format!("{:.2}", r / (f + l)),
                _ => "—".to_string(),
            }
        )?;
        match (self.numpy_cpu_ms, self.numpy_ratio) {
            (Some(n), Some(r)) => writeln!(
                f,
                "CPU time of the numpy program's computation (benches/fbm_numpy.py): {n:.0} ms; run/numpy {r:.2}"
            )?,
            _ => writeln!(
                f,
                "numpy reference: no python with numpy (set RUPTURE_POWERLAW_PYTHON)"
            )?,
        }
        writeln!(
            f,
            "wall time: floor {:.0} ms, run {:.0} ms",
            self.floor_wall_ms, self.run_wall_ms
        )?;
        write!(
            f,
            "peak resident memory per fiber: floor {}, run {}{}",
            b(self.floor_peak_bytes_per_fiber),
            b(self.run_peak_bytes_per_fiber),
            if self.peak_reset {
                ""
            } else {
                " (peak not resettable here: both include what ran before)"
            }
        )
    }
}

/// Reset the process's peak resident set size (Linux `clear_refs` 5); false where impossible.
fn reset_peak_rss() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// Peak resident set size of the process (VmHWM of /proc/self/status), bytes.
fn peak_rss_bytes() -> Option<u64> {
    status_kb("VmHWM:").map(|kb| kb * 1024)
}

/// Resident set size of the process now (VmRSS of /proc/self/status), bytes.
fn rss_bytes() -> Option<u64> {
    status_kb("VmRSS:").map(|kb| kb * 1024)
}

/// A `kB` field of /proc/self/status.
fn status_kb(field: &str) -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with(field))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// The avalanche sizes, in order, of a run directory's `avalanches.csv`.
fn csv_sizes(path: &std::path::Path) -> Result<Vec<u64>, BenchError> {
    let text = std::fs::read_to_string(path).map_err(|e| BenchError::Output {
        path: path.display().to_string(),
        what: e.to_string(),
    })?;
    text.lines()
        .skip(1)
        .map(|line| {
            line.split(',')
                .nth(4)
                .and_then(|s| s.parse().ok())
                .ok_or_else(|| BenchError::Output {
                    path: path.display().to_string(),
                    what: format!("bad row {line:?}"),
                })
        })
        .collect()
}

/// Time the global fiber bundle of `fibers` fibers two ways in this process:
/// the floor ([`crate::solvers::fiber_bundle::records`]: the thresholds drawn
/// from the same stream, sorted, bursts between records of F_k), and the full
/// `rupture run fbm_global` path into a temporary directory (removed
/// afterwards); `sets` are further scenario overrides.
pub fn bench_fbm(fibers: u64, sets: &[String]) -> Result<FbmBench, BenchError> {
    use crate::kernel::rng::{self, Stream};
    use crate::run::{RunOptions, run_to_dir};
    use crate::solvers::fiber_bundle::records::record_bursts;

    let mut all_sets = vec![format!("fiber_bundle.fibers={fibers}")];
    all_sets.extend(sets.iter().cloned());
    let text =
        builtin("fbm_global").ok_or(BenchError::Usage("the built-in fbm_global is missing"))?;
    let s = Scenario::from_toml_with(text, "fbm_global", &all_sets)?;
    let config = s
        .solver
        .fiber_bundle()
        .ok_or(BenchError::Usage(
            "bench fbm: the scenario is not a fiber bundle",
        ))?
        .clone();
    if config.load_sharing != crate::solvers::fiber_bundle::LoadSharing::Global
        || !matches!(
            s.drive(),
            crate::kernel::DriveMode::QuasistaticExtremal { .. }
        )
    {
        return Err(BenchError::Usage(
            "bench fbm compares the global bundle under the quasi-static extremal drive; keep fiber_bundle.load_sharing and drive.mode",
        ));
    }
    let seed = s.scenario.seed;
    let per_fiber = |b: Option<u64>| b.map(|b| b as f64 / fibers as f64);

    // The floor.
    let peak_reset = reset_peak_rss();
    let cpu0 = process_cpu_ns();
    let start = Instant::now();
    let floor = {
        let mut thresholds = config.draw_thresholds(&mut rng::stream(seed, Stream::Disorder));
        record_bursts(&mut thresholds)
    };
    let floor_wall_ms = start.elapsed().as_secs_f64() * 1e3;
    let floor_cpu_ms = cpu_ms(cpu0, process_cpu_ns());
    let floor_peak = per_fiber(peak_rss_bytes());

    // The full run.
    let dir = std::env::temp_dir().join(format!("rupture-bench-fbm-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let opts = RunOptions {
        out: Some(dir.clone()),
        ..Default::default()
    };
    let peak_reset = peak_reset && reset_peak_rss();
    let cpu0 = process_cpu_ns();
    let start = Instant::now();
    let summary = run_to_dir(s, &opts);
    let run_wall_ms = start.elapsed().as_secs_f64() * 1e3;
    let run_cpu_ms = cpu_ms(cpu0, process_cpu_ns());
    let run_peak = per_fiber(peak_rss_bytes());
    let sizes = summary
        .map_err(BenchError::from)
        .and_then(|_| csv_sizes(&dir.join("avalanches.csv")));
    let summary_events = sizes.as_ref().map(|v| v.iter().sum()).unwrap_or(0);
    let log_bytes = std::fs::metadata(dir.join("events.rlog")).map_or(0, |m| m.len());
    let log_only_cpu_ms = log_alone_cpu_ms(&dir);
    // Best effort: a leftover temporary directory is not worth failing the benchmark.
    let _ = std::fs::remove_dir_all(&dir);
    let sizes = sizes?;
    let numpy_cpu_ms = numpy_python().and_then(|py| numpy_reference_cpu_ms(&py, fibers, seed));
    Ok(FbmBench {
        fibers,
        seed,
        avalanches_floor: floor.len() as u64,
        avalanches_run: sizes.len() as u64,
        events: summary_events,
        same_bursts: sizes == floor,
        floor_cpu_ms,
        run_cpu_ms,
        ratio: run_cpu_ms.zip(floor_cpu_ms).map(|(r, f)| r / f),
        floor_wall_ms,
        run_wall_ms,
        floor_peak_bytes_per_fiber: floor_peak,
        run_peak_bytes_per_fiber: run_peak,
        peak_reset,
        log_bytes,
        log_only_cpu_ms,
        numpy_cpu_ms,
        numpy_ratio: run_cpu_ms.zip(numpy_cpu_ms).map(|(r, n)| r / n),
    })
}

/// The numpy program (`benches/fbm_numpy.py`), run by [`numpy_python`].
const FBM_NUMPY: &str = include_str!("../benches/fbm_numpy.py");

/// A python that can `import numpy`: `RUPTURE_POWERLAW_PYTHON` if set (as
/// in CI), else `python3`; None when neither can.
pub fn numpy_python() -> Option<std::ffi::OsString> {
    let candidates = std::env::var_os("RUPTURE_POWERLAW_PYTHON")
        .into_iter()
        .chain([std::ffi::OsString::from("python3")]);
    candidates.into_iter().find(|py| {
        std::process::Command::new(py)
            .args(["-c", "import numpy"])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .status()
            .is_ok_and(|s| s.success())
    })
}

/// CPU ms of the numpy program's computation for `fibers` fibers and `seed`
/// (the `cpu_ms` of its JSON line); None if it fails.
fn numpy_reference_cpu_ms(python: &std::ffi::OsStr, fibers: u64, seed: u64) -> Option<f64> {
    let out = std::process::Command::new(python)
        .arg("-c")
        .arg(FBM_NUMPY)
        .args([fibers.to_string(), seed.to_string()])
        .stderr(std::process::Stdio::null())
        .output()
        .ok()
        .filter(|o| o.status.success())?;
    let text = String::from_utf8(out.stdout).ok()?;
    let line: serde_json::Value = serde_json::from_str(text.lines().last()?).ok()?;
    line.get("cpu_ms")?.as_f64()
}

/// Result of `rupture bench crack-path`.
#[derive(Debug, Clone, Serialize)]
pub struct CrackPathBench {
    /// The scenario.
    pub scenario: String,
    /// Elements of the mesh.
    pub elements: usize,
    /// Nodes (P2, crack-face copies included).
    pub nodes: usize,
    /// Unknowns of the elastic system (2 per node).
    pub unknowns: usize,
    /// Calls of each part; every time is the best of them.
    pub repeat: u32,
    /// CPU ms of one remesh: triangulation, refinement, P2 numbering.
    pub remesh_cpu_ms: Option<f64>,
    /// CPU ms of one elastic solve: assembly, factorization, solve.
    pub solve_cpu_ms: Option<f64>,
    /// CPU ms of the tip rule at every tip (stress recovery, ring fit).
    pub tip_rule_cpu_ms: Option<f64>,
    /// remesh_cpu_ms / solve_cpu_ms.
    pub remesh_per_solve: Option<f64>,
    /// Wall ms of the same three parts (best of `repeat`).
    pub wall_ms: [f64; 3],
}

impl std::fmt::Display for CrackPathBench {
    /// What `rupture bench crack-path` prints before its JSON line.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let ms = |x: Option<f64>| x.map_or("—".to_string(), |v| format!("{v:.1} ms"));
        writeln!(
            f,
            "crack path ({}): {} elements, {} nodes, {} unknowns; best of {}",
            self.scenario, self.elements, self.nodes, self.unknowns, self.repeat
        )?;
        writeln!(
            f,
            "CPU time: remesh {}, elastic solve (assembly, factorization, solve) {}, tip rule {}; remesh/solve {}",
            ms(self.remesh_cpu_ms),
            ms(self.solve_cpu_ms),
            ms(self.tip_rule_cpu_ms),
            self.remesh_per_solve
                .map_or("—".to_string(), |r| format!("{r:.2}"))
        )?;
        write!(
            f,
            "wall time: remesh {:.1} ms, solve {:.1} ms, tip rule {:.1} ms",
            self.wall_ms[0], self.wall_ms[1], self.wall_ms[2]
        )
    }
}

/// Time the remesh, the elastic solve and the tip rule of the crack-path
/// scenario `name` (with `sets`) on its initial notch, `repeat` times each.
pub fn bench_crack_path(
    name: &str,
    sets: &[String],
    repeat: u32,
) -> Result<CrackPathBench, BenchError> {
    use crate::numerics::tri::mesh::generate;
    use crate::solvers::crack_path::elastic::{Elastic, Loading};
    use crate::solvers::crack_path::tip;

    let s = Scenario::load(name, sets)?;
    let config = s
        .solver
        .crack_path()
        .ok_or(BenchError::Usage(
            "bench crack-path needs a crack-path scenario",
        ))?
        .clone();
    let setup = config.setup();
    let loading = Loading {
        far_field: setup.far_field_per_load,
        crack_pressure: 0.0,
    };
    let repeat = repeat.max(1);
    let mut best = [(f64::INFINITY, f64::INFINITY); 3];
    let mut keep = |k: usize, cpu: Option<f64>, wall: f64| {
        best[k].0 = best[k].0.min(cpu.unwrap_or(f64::NAN));
        best[k].1 = best[k].1.min(wall);
    };
    let (mut elements, mut nodes) = (0, 0);
    for _ in 0..repeat {
        let (cpu0, start) = (process_cpu_ns(), Instant::now());
        let mesh = generate(&setup.domain, &setup.sizing)?;
        keep(
            0,
            cpu_ms(cpu0, process_cpu_ns()),
            start.elapsed().as_secs_f64() * 1e3,
        );
        (elements, nodes) = (mesh.elements.len(), mesh.nodes.len());
        let (cpu0, start) = (process_cpu_ns(), Instant::now());
        let sol = Elastic::solve(&mesh, setup.material, &loading)?;
        keep(
            1,
            cpu_ms(cpu0, process_cpu_ns()),
            start.elapsed().as_secs_f64() * 1e3,
        );
        let (cpu0, start) = (process_cpu_ns(), Instant::now());
        for t in &mesh.tips {
            tip::evaluate(&sol, t, &setup.rule)?;
        }
        keep(
            2,
            cpu_ms(cpu0, process_cpu_ns()),
            start.elapsed().as_secs_f64() * 1e3,
        );
    }
    let cpu = |k: usize| Some(best[k].0).filter(|v| v.is_finite());
    Ok(CrackPathBench {
        scenario: s.scenario.name.clone(),
        elements,
        nodes,
        unknowns: 2 * nodes,
        repeat,
        remesh_cpu_ms: cpu(0),
        solve_cpu_ms: cpu(1),
        tip_rule_cpu_ms: cpu(2),
        remesh_per_solve: cpu(0).zip(cpu(1)).map(|(r, s)| r / s),
        wall_ms: [best[0].1, best[1].1, best[2].1],
    })
}

/// Result of `rupture bench crack-path-kgd`: the hydraulic crack-path KGD
/// run against the straight-path cohesive FEM's run of the same time span.
#[derive(Debug, Clone, Serialize)]
pub struct CrackPathKgdBench {
    /// The crack-path scenario.
    pub crack_path: String,
    /// The cohesive FEM's scenario (run to the crack path's end time).
    pub cohesive: String,
    /// The simulated time of both runs (s).
    pub end_time: f64,
    /// Drive ticks of the crack-path run.
    pub ticks: usize,
    /// Advances (rupture events) of the crack-path run.
    pub advances: usize,
    /// CPU ms of the crack-path run (the ticks; the build excluded).
    pub crack_path_cpu_ms: Option<f64>,
    /// CPU ms of the cohesive FEM's run (the ticks).
    pub cohesive_cpu_ms: Option<f64>,
    /// crack_path_cpu_ms / cohesive_cpu_ms (the goal: ≤ 2).
    pub ratio: Option<f64>,
    /// The crack path's solve counts (machine-independent).
    pub counts: SolveCounts,
    /// Iterations (linear solves) per solve.
    pub iterations_per_solve: f64,
    /// The same problem on its half domain (a symmetry side), run with the same overrides.
    pub half: Option<CrackPathKgdRow>,
}

/// One more crack-path run of a [`CrackPathKgdBench`] (the half model).
#[derive(Debug, Clone, Serialize)]
pub struct CrackPathKgdRow {
    /// The crack-path scenario.
    pub crack_path: String,
    /// Drive ticks.
    pub ticks: usize,
    /// Advances (rupture events).
    pub advances: usize,
    /// CPU ms of the run (the ticks; the build excluded).
    pub cpu_ms: Option<f64>,
    /// cpu_ms / the cohesive FEM's CPU ms.
    pub ratio: Option<f64>,
    /// Its solve counts (machine-independent).
    pub counts: SolveCounts,
    /// Iterations (linear solves) per solve.
    pub iterations_per_solve: f64,
}

impl std::fmt::Display for CrackPathKgdBench {
    /// What `rupture bench crack-path-kgd` prints before its JSON line.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let ms = |x: Option<f64>| x.map_or("—".to_string(), |v| format!("{:.2} s", v / 1e3));
        let c = &self.counts;
        writeln!(
            f,
            "{} against {} over {} s: CPU {} against {}, ratio {}",
            self.crack_path,
            self.cohesive,
            self.end_time,
            ms(self.crack_path_cpu_ms),
            ms(self.cohesive_cpu_ms),
            self.ratio.map_or("—".to_string(), |r| format!("{r:.1}"))
        )?;
        write!(
            f,
            "{} ticks, {} advances: {} solves, {} iterations ({:.1} per solve), {} assemblies, {} symbolic and {} numeric factorizations, {} condensations ({} condensed iterations)",
            self.ticks,
            self.advances,
            c.solves,
            c.iterations,
            self.iterations_per_solve,
            c.assemblies,
            c.symbolic,
            c.numeric,
            c.condensations,
            c.condensed
        )?;
        if let Some(h) = &self.half {
            let c = &h.counts;
            write!(
                f,
                "\n{}: CPU {}, ratio {}; {} ticks, {} advances: {} solves, {} iterations ({:.1} per solve), {} assemblies, {} symbolic and {} numeric factorizations, {} condensations ({} condensed iterations)",
                h.crack_path,
                ms(h.cpu_ms),
                h.ratio.map_or("—".to_string(), |r| format!("{r:.1}")),
                h.ticks,
                h.advances,
                c.solves,
                c.iterations,
                h.iterations_per_solve,
                c.assemblies,
                c.symbolic,
                c.numeric,
                c.condensations,
                c.condensed
            )?;
        }
        Ok(())
    }
}

/// What [`cpu_run`] gives: CPU ms, the ticks, the model's solve counts.
type CpuRun = (Option<f64>, Vec<TickRecord>, Option<SolveCounts>);

/// The ticks of `s` run in-process (the build not timed).
fn cpu_run(s: Scenario) -> Result<CpuRun, BenchError> {
    let mut sim = Simulation::new(s)?;
    let mut ticks = Vec::new();
    let (cpu0, start) = (process_cpu_ns(), Instant::now());
    sim.run(&mut ticks)?;
    let wall = start.elapsed().as_secs_f64() * 1e3;
    let cpu = cpu_ms(cpu0, process_cpu_ns()).filter(|_| wall >= MIN_CPU_SPAN_MS);
    Ok((cpu, ticks, sim.handler.solve_counts()))
}

/// Run the hydraulic crack-path scenario `name` (with `sets`), its half
/// model `half` when given (with the same `sets`) and the cohesive FEM's
/// `cohesive` to the same end time, each once in this process, and compare
/// their CPU times; the crack paths' solve counts.
pub fn bench_crack_path_kgd(
    name: &str,
    half: Option<&str>,
    cohesive: &str,
    sets: &[String],
) -> Result<CrackPathKgdBench, BenchError> {
    let s = Scenario::load(name, sets)?;
    let end_time = match &s.drive {
        Some(crate::kernel::DriveMode::Schedule { end_time, .. }) => *end_time,
        _ => None,
    }
    .ok_or(BenchError::Usage(
        "bench crack-path-kgd needs a scheduled crack-path scenario with drive.end_time",
    ))?;
    if s.solver.crack_path().is_none_or(|c| c.hydraulic.is_none()) {
        return Err(BenchError::Usage(
            "bench crack-path-kgd needs a hydraulic crack-path scenario",
        ));
    }
    let crack_path = s.scenario.name.clone();
    let (cp_cpu, ticks, counts) = cpu_run(s)?;
    let counts = counts.ok_or(BenchError::Usage(
        "the crack-path scenario did not build the hydraulic model",
    ))?;
    let half = match half {
        Some(h) => {
            let s = Scenario::load(h, sets)?;
            let crack_path = s.scenario.name.clone();
            let (cpu, ticks, counts) = cpu_run(s)?;
            let counts = counts.ok_or(BenchError::Usage(
                "the half crack-path scenario did not build the hydraulic model",
            ))?;
            Some((crack_path, cpu, ticks, counts))
        }
        None => None,
    };
    let c = Scenario::load(cohesive, &[format!("drive.end_time={end_time}")])?;
    let cohesive = c.scenario.name.clone();
    let (co_cpu, _, _) = cpu_run(c)?;
    let half = half.map(|(crack_path, cpu, ticks, counts)| CrackPathKgdRow {
        crack_path,
        advances: ticks.iter().map(|t| t.events.len()).sum(),
        ticks: ticks.len(),
        cpu_ms: cpu,
        ratio: cpu.zip(co_cpu).map(|(a, b)| a / b),
        iterations_per_solve: counts.iterations as f64 / counts.solves.max(1) as f64,
        counts,
    });
    Ok(CrackPathKgdBench {
        half,
        crack_path,
        cohesive,
        end_time,
        advances: ticks.iter().map(|t| t.events.len()).sum(),
        ticks: ticks.len(),
        crack_path_cpu_ms: cp_cpu,
        cohesive_cpu_ms: co_cpu,
        ratio: cp_cpu.zip(co_cpu).map(|(a, b)| a / b),
        iterations_per_solve: counts.iterations as f64 / counts.solves.max(1) as f64,
        counts,
    })
}

/// CPU ms of writing the log of run directory `dir` again, frame by frame as
/// the run did (header, disorder, tick frames with their parts, end) into a
/// file beside it; the reading is not timed. None if the log is unreadable.
fn log_alone_cpu_ms(dir: &std::path::Path) -> Option<f64> {
    use crate::kernel::log::{Frame, FrameRef, LogWriter, read_log};
    let c = read_log(&dir.join("events.rlog")).ok()?;
    let end = c.end.clone()?;
    let path = dir.join("again.rlog");
    let cpu0 = process_cpu_ns();
    let written = (|| -> std::io::Result<()> {
        let mut w = LogWriter::create(&path)?;
        w.write_frame(&Frame::Header(c.header.clone()))?;
        w.write_frame(FrameRef::Disorder(&c.disorder))?;
        for t in &c.ticks {
            w.append_tick(t).map_err(|e| e.source)?;
        }
        w.write_frame(FrameRef::End(&end))?;
        w.finish().map(|_| ())
    })();
    let ms = cpu_ms(cpu0, process_cpu_ns());
    let _ = std::fs::remove_file(&path);
    written.ok().and(ms)
}
