//! A lattice scenario built in Rust instead of read from a TOML file.
//!
//! The scenario is the paper's §3.2.2 flux case at smoke-test size (the
//! built-in `lattice_flux_smoke`): 8 × 8 cells of the CDFSM lattice,
//! quasi-static, a constant flux injected at the centre of a clamped and
//! drained square, 60 drive ticks. Every parameter is spelled out with its
//! paper value. The run keeps its ticks in memory (a `Vec<TickRecord>` is a
//! tick sink) and prints the avalanches and the pressure at the centre.
//!
//! `cargo run --release --example lattice_in_code`

use std::error::Error;

use rupture::disorder::ThresholdDistribution;
use rupture::kernel::{CascadeConfig, DriveMode, TickRecord};
use rupture::scenario::{Scenario, ScenarioMeta};
use rupture::simulation::Simulation;
use rupture::solvers::SolverConfig;
use rupture::solvers::lattice::config::{
    Analysis, Boundary, Criterion, LatticeConfig, LinearSolver, MassMatrix, Source,
};

/// The 8 × 8 flux case, with the built-in's name and description.
pub fn flux_smoke() -> Scenario {
    let lattice = LatticeConfig {
        nx: 8,
        ny: 8,
        cell_size: 1.0,                                                   // h (mm)
        thickness: 1.0,                                                   // t (mm)
        truss_area: None,                                                 // h/2 · t
        modulus: 100.0,                                                   // E₀ (MPa)
        damage: 0.1,     // E ← (1 − D) E per rupture
        max_damages: 30, // ruptures until a truss is broken
        threshold: ThresholdDistribution::Uniform { min: 0.0, max: 1.0 }, // MPa
        criterion: Criterion::Absolute,
        damage_enabled: true,
        conductivity: 1e-3, // k/μ (mm⁴/(N·s))
        analysis: Analysis::Quasistatic,
        beta1: 0.6,
        beta2: 0.605,
        solid_density: 2.65e-9, // t/mm³
        fluid_density: 1.0e-9,
        porosity: 0.2,
        mass: MassMatrix::Lumped,
        solver: LinearSolver::Incremental,
        max_rank: 1024,
        floating_stiffness: 1e-3,
        boundary: Boundary::default(), // clamped and drained all round
        sources: vec![Source::Flux {
            value: 3e-2, // mm³/s at load 1
            at: None,    // the centre
        }],
        probes: vec![],
        stations: vec![],
        reference_twin: true,
        drop_maps: 2,
        stop_at_breakdown: false,
    };
    Scenario {
        scenario: ScenarioMeta {
            name: "lattice_flux_smoke".into(),
            description: "8x8-cell CDFSM lattice, quasi-static, constant flux 3e-2 mm^3/s at the centre (smoke test of paper 3.2.2)".into(),
            seed: 1,
        },
        cascade: CascadeConfig::default(), // every exceeding truss ruptures in the same iteration
        drive: Some(DriveMode::Schedule {
            initial: 1.0, // the load multiplies the source: a constant flux
            increment: 0.0,
            dt: 1.0, // s per tick
            ticks: Some(60),
            end_time: None,
        }),
        solver: SolverConfig::Lattice(Box::new(lattice)),
        checkpoint_every: None, // the solver's default interval of checkpoint frames
    }
}

fn main() -> Result<(), Box<dyn Error>> {
    let scenario = flux_smoke();
    let mut sim = Simulation::new(scenario)?;
    let names = sim.header().observable_names;
    let mut ticks: Vec<TickRecord> = Vec::new();
    let end = sim.run(&mut ticks)?;
    println!(
        "{:>5} {:>8} {:>11} {:>14}",
        "tick", "time", "avalanche", names[0]
    );
    for t in ticks.iter().filter(|t| t.size() > 0) {
        println!(
            "{:>5} {:>8} {:>11} {:>14.6e}",
            t.tick,
            t.time,
            t.size(),
            t.observables[0]
        );
    }
    println!(
        "{} ticks, {} avalanches, {} ruptures; end: {}",
        end.ticks,
        end.avalanches,
        end.events,
        end.reason.name()
    );
    Ok(())
}
