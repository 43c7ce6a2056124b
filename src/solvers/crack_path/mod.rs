//! The paper's crack-path algorithm (§4, its ref. \[31\], Secchi & Schrefler;
//! PHYSICS.md §4, issue 23): a crack polyline in an unstructured P2 mesh,
//! advanced by Δs normal to the maximum principal stress where the Rankine
//! criterion is violated, the mesh rebuilt after each advance.
//!
//! Built so far: the mesh ([`crate::numerics::tri`]), dry plane-strain
//! elasticity on it ([`elastic`]) and the tip rule ([`tip`]: the stress
//! read on a ring of radius r_c around the tip, the advance normal to σ₁
//! where the hoop stress peaks, Rankine against f_t), the same on any mesh,
//! and a quasi-static handler that advances the tips in the kernel's
//! cascade and remeshes after every advance ([`model`]), configured by the
//! scenario's `[crack_path]` ([`config`]), with its outputs (`output.rs`:
//! `crack_path.csv`, the VTU stations, the σ₁ maps): dry, or saturated
//! (`[crack_path.saturated]`: the Taylor–Hood P2/P1 Biot u–p continuum of
//! [`poro`] stepped by the drive's ticks, the start-of-step state carried
//! to each new mesh by [`transfer`], the tip rule on the effective stress).
//! In saturated mode the crack faces are traction-free and impervious; in
//! hydraulic mode (`[crack_path.hydraulic]`) the crack is the cohesive
//! interface with crack flow ([`interface`], [`hydraulic`]), stepped by
//! backward Euler or, with `analysis = "dynamic"`, by GN22 ([`dynamic`]),
//! the state (u, u̇, ü, p) carried to each new mesh.
//! Checks against Sneddon, Erdogan & Sih, the edge crack, Terzaghi, Mandel
//! and Skempton: docs/validation-crack-path.md.

pub mod config;
pub mod dynamic;
pub mod elastic;
pub mod hydraulic;
pub mod interface;
pub mod model;
mod output;
pub mod poro;
pub mod tip;
pub mod transfer;
#[cfg(test)]
mod verification;

use rand_pcg::Pcg64;

pub use config::{CrackPathConfig, FieldOutput, NotchAnchor};

use crate::kernel::{ConfigError, DriveMode, HandlerError};
use crate::solvers::{MemoryEstimate, Model, Solver, SolverSections};

/// Crack-path bytes per unknown and per log₂ of the unknown count, for the
/// factorization (see [`crate::resources`]; the cohesive FEM's measured figure).
pub const CRACK_PATH_BYTES: f64 = 300.0;

/// Bytes of one field station per element (points, P2 cells, five nodal
/// arrays, the crack block): about 2 nodes per element, 9 values per node
/// and 6 indices per cell.
pub const STATION_BYTES_PER_ELEMENT: f64 = 2.0 * 9.0 * 8.0 + 6.0 * 8.0;

impl crate::solvers::Model for model::CrackPath {
    fn solve_counts(&self) -> Option<hydraulic::SolveCounts> {
        self.is_hydraulic()
            .then(|| model::CrackPath::solve_counts(self))
    }
}

impl Solver for CrackPathConfig {
    fn name(&self) -> &'static str {
        "crack_path"
    }

    /// Both drives for the dry model: the extremal drive is exact for the
    /// linear model ([`model`]); a schedule raises the load tick by tick.
    /// The saturated model needs the schedule (its ticks are the time steps).
    fn check(&self, drive: &DriveMode) -> Result<(), ConfigError> {
        self.validate()?;
        if let DriveMode::Schedule { initial, .. } = drive {
            self.check_state_at_rest(*initial)?;
        }
        if self.saturated.is_some() && matches!(drive, DriveMode::QuasistaticExtremal { .. }) {
            return Err(ConfigError::rule(
                "drive.mode",
                "crack_path.saturated steps the Biot medium in time: drive.mode must be \"schedule\" (its ticks are the time steps, its load the factor on the far field), not \"quasistatic-extremal\"",
            ));
        }
        Ok(())
    }

    /// f_t for every tip.
    fn draw_disorder(&self, _rng: &mut Pcg64) -> Vec<f64> {
        vec![self.tensile_strength; self.tips()]
    }

    fn build(
        &self,
        disorder: Vec<f64>,
        _drive: &DriveMode,
    ) -> Result<Box<dyn Model>, HandlerError> {
        crate::disorder::check_thresholds(&disorder, self.tips(), "crack tips")?;
        if let Some(&t) = disorder.iter().find(|&&t| t != self.tensile_strength) {
            return Err(HandlerError::Config(ConfigError::rule(
                "crack_path.tensile_strength",
                format!(
                    "every crack tip has the threshold f_t = {} (got {t})",
                    self.tensile_strength
                ),
            )));
        }
        let model = model::CrackPath::new(self.setup())
            .with_tick_snapshots(self.fields == FieldOutput::EveryRemesh);
        Ok(Box::new(model))
    }

    fn memory_estimate(&self) -> MemoryEstimate {
        let elements = self.element_estimate();
        let n = 4.0 * elements;
        let stations = match self.fields {
            FieldOutput::EveryRemesh => f64::from(self.max_advances) + 1.0,
            FieldOutput::End => 0.0,
        };
        MemoryEstimate {
            bytes: n * CRACK_PATH_BYTES * n.max(2.0).log2()
                + stations * elements * STATION_BYTES_PER_ELEMENT,
            basis: format!(
                "about {elements:.0} elements per remesh, {n:.0} unknowns × {CRACK_PATH_BYTES} B × log₂ n, plus {stations} field stations held within a tick × {STATION_BYTES_PER_ELEMENT} B per element"
            ),
            elements: f64::from(self.max_advances),
        }
    }

    fn fill_sections(&self, sections: &mut SolverSections) {
        sections.crack_path = Some(self.clone());
    }
}
