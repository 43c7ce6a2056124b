//! `[cohesive]` of a cohesive-FEM scenario (SI units: m, Pa, s, kg).

use crate::kernel::ConfigError;
use serde::{Deserialize, Serialize};

use crate::units;

use super::interface::CohesiveLaw;
use super::mesh::Grading;

/// How time is treated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Analysis {
    /// No inertia, backward Euler for the mass balance.
    Quasistatic,
    /// With inertia, GN22 (β₁, β₂).
    Dynamic,
}

/// Mechanical condition of an outer edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EdgeKind {
    /// Traction free.
    Free,
    /// u = 0.
    Clamped,
}

/// Condition of the mouth edge x = 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LeftEdge {
    /// u_x = 0: symmetry plane between the two wings (KGD).
    Symmetry,
    /// Traction free: the end of a specimen.
    Free,
}

/// An outer edge of the model (x = 0 is the symmetry / mouth edge, y = 0 the crack line).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Side {
    /// x = Lx.
    Right,
    /// y = Ly.
    Top,
}

/// How a segment of the crack path is inserted into the cohesive zone
/// (the advance rule, PHYSICS.md §4; `cohesive.insertion`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Insertion {
    /// The cohesive law decides: the tip segment is released when the last
    /// released node has passed the peak of the law; the released segment
    /// then lies on the law's elastic branch (t < f_t) until the cohesive
    /// zone crosses it (the default, the model of docs/validation-kgd.md).
    #[default]
    Intrinsic,
    /// Secchi & Schrefler's insertion (paper §2, ref. \[31\]): the intact tip
    /// segment is tied until the Rankine criterion at the tip node is
    /// violated (σ′₁ > f_t, the same measure as the initiation at the
    /// notch); it is then inserted at the peak traction f_t, so that its
    /// faces only soften, and the step is re-solved at the same time.
    Extrinsic,
}

impl Insertion {
    /// True for the default (the key is then left out of the resolved scenario).
    pub fn is_intrinsic(&self) -> bool {
        *self == Insertion::Intrinsic
    }
}

/// `[cohesive.mesh]`: the gradings along x (crack line) and y.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshConfig {
    /// Along the crack: fine zone from the mouth.
    pub x: Grading,
    /// Normal to the crack: fine zone at y = 0.
    pub y: Grading,
}

/// Crack-mouth pressure ramp p(t) = min(rate·t, max) (prescribed pressure at the mouth node).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PressureRamp {
    /// Rate (Pa/s).
    #[serde(deserialize_with = "units::scalar::<_, units::si::StressRate>")]
    pub rate: f64,
    /// Final pressure (Pa).
    #[serde(deserialize_with = "units::scalar::<_, units::si::Stress>")]
    pub max: f64,
}

/// Prescribed vertical velocity on the top edge, x ≤ `length` (the half model of
/// opposite velocities on the top and bottom edges of the specimen).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EdgeVelocity {
    /// Velocity (m/s), positive upward (opening).
    #[serde(deserialize_with = "units::scalar::<_, units::si::Velocity>")]
    pub velocity: f64,
    /// Loaded part of the top edge from x = 0 (m).
    #[serde(deserialize_with = "units::scalar::<_, units::si::Length>")]
    pub length: f64,
}

/// `[cohesive]`: the saturated medium, the crack path and the loading.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CohesiveConfig {
    /// Quasi-static or dynamic.
    pub analysis: Analysis,
    /// Drained shear modulus G (Pa).
    #[serde(deserialize_with = "units::scalar::<_, units::si::Stress>")]
    pub shear_modulus: f64,
    /// Drained Poisson ratio ν (< 0.5).
    pub poisson: f64,
    /// Mobility k/μ of the porous medium (m²/(Pa·s)); > 0 (tiny for a nearly impermeable medium).
    #[serde(deserialize_with = "units::scalar::<_, units::si::Mobility>")]
    pub mobility: f64,
    /// Mixture density ρ (kg/m³).
    #[serde(deserialize_with = "units::scalar::<_, units::si::Density>")]
    pub density: f64,
    /// Viscosity μ of the fluid in the crack (Pa·s).
    #[serde(deserialize_with = "units::scalar::<_, units::si::Viscosity>")]
    pub viscosity: f64,
    /// The mesh.
    pub mesh: MeshConfig,
    /// Initial crack (notch) length from the mouth (m), on an element corner of `mesh.x` (else an error).
    #[serde(deserialize_with = "units::scalar::<_, units::si::Length>")]
    pub notch: f64,
    /// End of the potential crack path (m); default: the end of the fine zone along x.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "units::option::<_, units::si::Length>"
    )]
    pub path_end: Option<f64>,
    /// The cohesive law.
    pub law: CohesiveLaw,
    /// How the tip segment enters the cohesive zone: "intrinsic" (default) or "extrinsic".
    #[serde(default, skip_serializing_if = "Insertion::is_intrinsic")]
    pub insertion: Insertion,
    /// Injection rate Q into the wing (m²/s per unit thickness; the half model receives Q/2), times the drive level.
    #[serde(default, deserialize_with = "units::scalar::<_, units::si::PlaneFlux>")]
    pub injection: f64,
    /// Prescribed crack-mouth pressure (hydraulic loading).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mouth_pressure: Option<PressureRamp>,
    /// Prescribed velocity on the top edge (mechanical loading).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub edge_velocity: Option<EdgeVelocity>,
    /// Mouth edge x = 0.
    #[serde(default = "d_left")]
    pub left_edge: LeftEdge,
    /// Right edge x = Lx.
    #[serde(default = "d_clamped")]
    pub right_edge: EdgeKind,
    /// Top edge y = Ly.
    #[serde(default = "d_clamped")]
    pub top_edge: EdgeKind,
    /// Edges with p = 0 (the others are impervious).
    #[serde(default)]
    pub drained_edges: Vec<Side>,
    /// GN22 β₁ (dynamic).
    #[serde(default = "d_beta1")]
    pub beta1: f64,
    /// GN22 β₂ (dynamic).
    #[serde(default = "d_beta2")]
    pub beta2: f64,
    /// Relative tolerance of the nonlinear (secant/Picard) iteration.
    #[serde(default = "d_tol")]
    pub tolerance: f64,
    /// Iteration bound of the nonlinear loop.
    #[serde(default = "d_iter")]
    pub max_iterations: usize,
    /// Times at which fields are written (VTU).
    #[serde(default, deserialize_with = "units::list::<_, units::si::Time>")]
    pub stations: Vec<f64>,
}

fn d_left() -> LeftEdge {
    LeftEdge::Symmetry
}
fn d_clamped() -> EdgeKind {
    EdgeKind::Clamped
}
fn d_beta1() -> f64 {
    crate::numerics::gn22::DEFAULT_BETA1
}
fn d_beta2() -> f64 {
    crate::numerics::gn22::DEFAULT_BETA2
}
fn d_tol() -> f64 {
    1e-6
}
fn d_iter() -> usize {
    200
}

impl CohesiveConfig {
    /// Check every value; the message names the key and what is valid.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let pos = |k: &str, v: f64| crate::checks::positive(&format!("cohesive.{k}"), v);
        pos("shear_modulus", self.shear_modulus)?;
        pos("mobility", self.mobility).map_err(|e| {
            ConfigError::rule("cohesive.mobility", format!("{e}; with incompressible constituents k/μ = 0 leaves the pressure block without a diagonal: use a tiny value for a nearly impermeable medium"))
        })?;
        pos("density", self.density)?;
        pos("viscosity", self.viscosity)?;
        pos("tolerance", self.tolerance)?;
        if !(self.poisson.is_finite() && self.poisson > -1.0 && self.poisson < 0.5) {
            return Err(ConfigError::rule(
                "cohesive.poisson",
                format!(
                    "cohesive.poisson must lie in (−1, 0.5) (got {}); the undrained incompressible limit comes from the pore fluid",
                    self.poisson
                ),
            ));
        }
        self.mesh.x.validate("cohesive.mesh.x")?;
        self.mesh.y.validate("cohesive.mesh.y")?;
        self.law.validate("cohesive.law")?;
        let end = self.path_end();
        if !(end.is_finite() && end > 0.0 && end <= self.mesh.x.length) {
            return Err(ConfigError::rule(
                "cohesive.path_end",
                format!(
                    "cohesive.path_end must lie in (0, cohesive.mesh.x.length = {}] (got {end})",
                    self.mesh.x.length
                ),
            ));
        }
        if !(self.notch.is_finite() && self.notch >= 0.0 && self.notch < end) {
            return Err(ConfigError::rule(
                "cohesive.notch",
                format!(
                    "cohesive.notch must lie in [0, path_end = {end}) (got {})",
                    self.notch
                ),
            ));
        }
        // The path runs between element corners: a notch or a path end
        // between two would be moved to the nearer one without a word.
        let mesh = super::mesh::Mesh::new(&self.mesh.x, &self.mesh.y);
        for (key, x) in [("cohesive.notch", self.notch), ("cohesive.path_end", end)] {
            on_a_corner(key, x, &mesh.xs)?;
        }
        if !self.injection.is_finite()
            || self.injection < 0.0
            || self.injection > crate::checks::MAX_MAGNITUDE
        {
            return Err(ConfigError::rule(
                "cohesive.injection",
                format!("cohesive.injection must be ≥ 0 (got {})", self.injection),
            ));
        }
        if let Some(r) = &self.mouth_pressure {
            pos("mouth_pressure.rate", r.rate)?;
            pos("mouth_pressure.max", r.max)?;
        }
        if let Some(v) = &self.edge_velocity {
            crate::checks::finite("cohesive.edge_velocity.velocity", v.velocity)?;
            pos("edge_velocity.length", v.length)?;
            if self.top_edge == EdgeKind::Clamped {
                return Err(ConfigError::rule(
                    "cohesive.edge_velocity",
                    "cohesive.edge_velocity needs cohesive.top_edge = \"free\"",
                ));
            }
        }
        if self.max_iterations == 0 {
            return Err(ConfigError::rule(
                "cohesive.max_iterations",
                "cohesive.max_iterations must be ≥ 1 (got 0)",
            ));
        }
        crate::checks::gn22("cohesive", self.beta1, self.beta2)?;
        for (k, s) in self.stations.iter().enumerate() {
            if !(s.is_finite() && *s >= 0.0) {
                return Err(ConfigError::rule(
                    format!("cohesive.stations[{k}]"),
                    format!("cohesive.stations[{k}] must be a time ≥ 0 (got {s})"),
                ));
            }
        }
        Ok(())
    }

    /// End of the crack path (m).
    pub fn path_end(&self) -> f64 {
        self.path_end.unwrap_or(self.mesh.x.fine_length)
    }

    /// Number of interface segments the crack can advance by (one per element edge
    /// between the notch corner and the path end corner).
    pub fn segments(&self) -> usize {
        let mesh = super::mesh::Mesh::new(&self.mesh.x, &self.mesh.y);
        let a = mesh.nearest_corner_column(self.notch);
        let b = mesh.nearest_corner_column(self.path_end());
        b.saturating_sub(a) / 2
    }
}

/// `x` rounded to 10⁻⁹ (m), for a message.
fn round9(x: f64) -> f64 {
    (x * 1e9).round() / 1e9
}

/// `x` (the value of `key`) on one of the element corners `xs` along the
/// crack line, to within 10⁻⁶ of the elements beside it; else an error
/// naming the corners on either side.
fn on_a_corner(key: &str, x: f64, xs: &[f64]) -> Result<(), ConfigError> {
    let above = xs
        .partition_point(|&c| c < x)
        .min(xs.len().saturating_sub(1));
    let below = above.saturating_sub(1);
    let size = |k: usize| {
        let k = k.min(xs.len().saturating_sub(2));
        xs.get(k + 1).zip(xs.get(k)).map_or(0.0, |(b, a)| b - a)
    };
    let near = [below, above]
        .into_iter()
        .any(|k| (xs[k] - x).abs() <= 1e-6 * size(k).min(size(k.saturating_sub(1))));
    if near {
        return Ok(());
    }
    Err(ConfigError::rule(
        key,
        format!(
            "{key} = {x} m lies between the element corners {} and {} m of the crack line \
             (cohesive.mesh.x); the crack path runs from corner to corner: give one of them, \
             or a mesh whose corners include {x}",
            round9(xs[below]),
            round9(xs[above])
        ),
    ))
}
