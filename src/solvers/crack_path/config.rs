//! `[crack_path]` of a crack-path scenario (SI units: m, Pa): the cracked
//! rectangle, its initial notch, the far-field stress per unit drive load,
//! the skeleton, the tip rule, Δs and the mesh sizes; with
//! `[crack_path.saturated]` the skeleton is a saturated Biot medium (its
//! mobility, Biot's α and M, the initial pore pressure and the drained
//! sides) stepped in time by the `[drive]` schedule; with
//! `[crack_path.hydraulic]` as well, the crack is a hydraulic fracture:
//! cohesive interface segments with cubic-law crack flow, fed at the mouth
//! by Q₀ (its keys those of the cohesive FEM's `[cohesive]` where the
//! concept is the same: `law`, `viscosity`, `injection`), or driven by a
//! mouth-pressure ramp (`mouth_pressure`) and edge velocities
//! (`edge_velocity`), the cohesive FEM's two dynamic loadings; its
//! `symmetry` sides are mirror planes (normal displacement 0, tangential
//! free and traction-free, impervious): a half model of a symmetric
//! problem, injected with the half of Q₀ that enters it. With
//! `analysis = "dynamic"` (hydraulic mode only) each tick is one GN22 step
//! with the mixture density `density` and `beta1`, `beta2` (the cohesive
//! FEM's keys).
//!
//! Sign convention: stresses are positive in tension (compression
//! negative). `sigma_H` acts along the direction at `sigma_H_angle_deg`
//! from the x axis (counter-clockwise), `sigma_h` normal to it; both are
//! applied as tractions σ·n on the four sides, per unit drive load (no order
//! between them is required). The notch angle `notch.angle_deg` is measured
//! counter-clockwise from the x axis.

use serde::{Deserialize, Serialize};

use crate::kernel::ConfigError;
use crate::numerics::tri::local::RemeshMode;
use crate::numerics::tri::mesh::{CrackedDomain, MeshSizing};
use crate::units;

use super::elastic::Material;
use super::model::{
    AdvanceDirection, CrackPathSetup, DynamicSetup, HydraulicSetup, SaturatedSetup, tip_margins,
};
use super::poro::PoroMaterial;
use super::tip::TipRule;
use crate::solvers::cohesive::config::{Analysis, EdgeVelocity, PressureRamp};
use crate::solvers::cohesive::interface::CohesiveLaw;

/// Which point of the notch `notch.x`, `notch.y` give.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NotchAnchor {
    /// The notch's centre: a crack with two tips.
    Centre,
    /// The notch's mouth on an edge of the rectangle: an edge notch, one tip.
    Mouth,
}

/// Which states a run writes as field stations (`crack_path.fields`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FieldOutput {
    /// The state after every remesh (the default): `fields/station_NNN.vtu`,
    /// `crack_NNN.vtu` and `maps/sigma1_NNN.png` per remesh.
    #[default]
    EveryRemesh,
    /// The end state only (long runs: the model then keeps no snapshots).
    End,
}

/// A side of the rectangle, by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SideName {
    /// y = 0.
    Bottom,
    /// x = W.
    Right,
    /// y = H.
    Top,
    /// x = 0.
    Left,
}

impl std::fmt::Display for SideName {
    /// The side's name in a scenario file (`"left"`).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            SideName::Bottom => "\"bottom\"",
            SideName::Right => "\"right\"",
            SideName::Top => "\"top\"",
            SideName::Left => "\"left\"",
        })
    }
}

/// `[crack_path.saturated]`: the skeleton is a saturated Biot medium
/// (PHYSICS.md §2, `crack_path::poro`); each drive tick is one
/// backward-Euler step. The crack faces stay traction-free and impervious.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SaturatedConfig {
    /// Mobility k/μ (m²/(Pa·s)), > 0.
    #[serde(deserialize_with = "units::scalar::<_, units::si::Mobility>")]
    pub mobility: f64,
    /// Biot's coefficient α, in (0, 1].
    #[serde(default = "d_biot_coefficient")]
    pub biot_coefficient: f64,
    /// Biot modulus M (Pa), > 0; absent: incompressible constituents (1/M = 0).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "units::option::<_, units::si::Stress>"
    )]
    pub biot_modulus: Option<f64>,
    /// Pore pressure at t = 0 (Pa), uniform; the state at t = 0 is at rest with it.
    #[serde(default, deserialize_with = "units::scalar::<_, units::si::Stress>")]
    pub initial_pressure: f64,
    /// The sides held at `drained_pressure`; the others are impervious.
    #[serde(default)]
    pub drained: Vec<SideName>,
    /// Pore pressure on the drained sides (Pa); absent: `initial_pressure`.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "units::option::<_, units::si::Stress>"
    )]
    pub drained_pressure: Option<f64>,
}

/// `[crack_path.hydraulic]`: the crack is a hydraulic fracture (needs
/// `[crack_path.saturated]`, the matrix it leaks off into): cohesive
/// interface segments on the crack (the law of the cohesive FEM), the
/// notch released, each new segment intact; cubic-law crack flow with the
/// fluid's viscosity; the injection Q₀ at the mouth (a centre notch: its
/// centre). The far field σ_H, σ_h (the in-situ confining stress, × the
/// drive load) acts as tractions on the sides not listed in `clamped`; the
/// pore pressure at rest is `saturated.initial_pressure`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HydraulicConfig {
    /// Injection rate Q₀ (m²/s per unit thickness), the TOTAL into the crack
    /// (both wings of a centre notch; the cohesive FEM's `injection` is per wing).
    #[serde(default, deserialize_with = "units::scalar::<_, units::si::PlaneFlux>")]
    pub injection: f64,
    /// Fluid viscosity μ (Pa·s).
    #[serde(deserialize_with = "units::scalar::<_, units::si::Viscosity>")]
    pub viscosity: f64,
    /// The cohesive law of the crack segments (the cohesive FEM's `law` table).
    pub law: CohesiveLaw,
    /// The sides held at u = 0; at least one (the hydraulic crack has no point supports).
    pub clamped: Vec<SideName>,
    /// Symmetry sides (a mirror plane of the problem): the normal
    /// displacement 0 (left, right: u_x; top, bottom: u_y), the tangential
    /// one free and traction-free, impervious; none of `clamped` nor of
    /// `saturated.drained`. A half model's `injection` is half the full
    /// model's total Q₀ (what enters this domain).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub symmetry: Vec<SideName>,
    /// The crack pressure at the mouth prescribed as p₀ + min(rate·t, max)
    /// (the cohesive FEM's `mouth_pressure`; the fluid enters there, no `injection`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mouth_pressure: Option<PressureRamp>,
    /// Opposite vertical displacements ±velocity·t on the top (+) and bottom
    /// (−) edge nodes with x ≤ length (the cohesive FEM's `edge_velocity`
    /// mirrored into the full specimen).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub edge_velocity: Option<EdgeVelocity>,
    /// The advance direction: "sigma1" (the default: normal to σ₁ of the
    /// total stress at the tip) or "straight" (along the tip segment: the
    /// symmetric specimen's path, for the dynamic cases).
    #[serde(default, skip_serializing_if = "AdvanceDirection::is_sigma1")]
    pub direction: AdvanceDirection,
}

impl HydraulicConfig {
    /// Check every value; the message names the key and what would be valid.
    pub fn validate(&self, tensile_strength: f64) -> Result<(), ConfigError> {
        let key = |k: &str| format!("crack_path.hydraulic.{k}");
        if !(self.injection.is_finite()
            && self.injection >= 0.0
            && self.injection <= crate::checks::MAX_MAGNITUDE)
        {
            return Err(ConfigError::rule(
                key("injection"),
                format!(
                    "crack_path.hydraulic.injection must be ≥ 0 (got {})",
                    self.injection
                ),
            ));
        }
        crate::checks::positive(&key("viscosity"), self.viscosity)?;
        self.law.validate(&key("law"))?;
        if self.law.strength() != tensile_strength {
            return Err(ConfigError::rule(
                key("law"),
                format!(
                    "crack_path.hydraulic.law.tensile_strength = {} must equal crack_path.tensile_strength = {tensile_strength} (the tip rule's Rankine and the cohesive law share f_t)",
                    self.law.strength()
                ),
            ));
        }
        if self.clamped.is_empty() {
            return Err(ConfigError::rule(
                key("clamped"),
                "crack_path.hydraulic.clamped must list at least one side (\"bottom\", \"right\", \"top\", \"left\"): the hydraulic crack has no point supports",
            ));
        }
        for (i, s) in self.clamped.iter().enumerate() {
            if self.clamped[..i].contains(s) {
                return Err(ConfigError::rule(
                    key("clamped"),
                    format!("crack_path.hydraulic.clamped lists {s} twice"),
                ));
            }
        }
        for (i, s) in self.symmetry.iter().enumerate() {
            if self.symmetry[..i].contains(s) {
                return Err(ConfigError::rule(
                    key("symmetry"),
                    format!("crack_path.hydraulic.symmetry lists {s} twice"),
                ));
            }
            if self.clamped.contains(s) {
                return Err(ConfigError::rule(
                    key("symmetry"),
                    format!(
                        "crack_path.hydraulic.symmetry lists {s}, which crack_path.hydraulic.clamped lists too: a side is either clamped (u = 0) or a symmetry side (normal u = 0, tangential free)"
                    ),
                ));
            }
        }
        if let Some(r) = &self.mouth_pressure {
            crate::checks::positive(&key("mouth_pressure.rate"), r.rate)?;
            crate::checks::positive(&key("mouth_pressure.max"), r.max)?;
            if self.injection != 0.0 {
                return Err(ConfigError::rule(
                    key("mouth_pressure"),
                    format!(
                        "crack_path.hydraulic.mouth_pressure prescribes the mouth's pressure, so the fluid enters there: crack_path.hydraulic.injection must be 0 (got {})",
                        self.injection
                    ),
                ));
            }
        }
        if let Some(v) = &self.edge_velocity {
            crate::checks::finite(&key("edge_velocity.velocity"), v.velocity)?;
            crate::checks::positive(&key("edge_velocity.length"), v.length)?;
            for side in [SideName::Top, SideName::Bottom] {
                for (list, listed) in [("clamped", &self.clamped), ("symmetry", &self.symmetry)] {
                    if listed.contains(&side) {
                        return Err(ConfigError::rule(
                            key("edge_velocity"),
                            format!(
                                "crack_path.hydraulic.edge_velocity drives the top and bottom edges: crack_path.hydraulic.{list} must not list {side:?}"
                            ),
                        ));
                    }
                }
            }
        }
        Ok(())
    }
}

fn d_biot_coefficient() -> f64 {
    1.0
}

/// `[crack_path.notch]`: the initial straight crack.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NotchConfig {
    /// What (x, y) is: the centre (two tips) or the mouth on an edge (one tip).
    pub at: NotchAnchor,
    /// x of the centre or mouth (m).
    #[serde(deserialize_with = "units::scalar::<_, units::si::Length>")]
    pub x: f64,
    /// y of the centre or mouth (m).
    #[serde(deserialize_with = "units::scalar::<_, units::si::Length>")]
    pub y: f64,
    /// Length of the notch (m): tip to tip, or mouth to tip.
    #[serde(deserialize_with = "units::scalar::<_, units::si::Length>")]
    pub length: f64,
    /// Direction from the x axis, counter-clockwise (degrees); from the mouth into the domain.
    pub angle_deg: f64,
}

/// `[crack_path.mesh]`: the element sizes (m) of every remesh.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshConfig {
    /// Element size at a tip.
    #[serde(deserialize_with = "units::scalar::<_, units::si::Length>")]
    pub h_tip: f64,
    /// Element size along the crack.
    #[serde(deserialize_with = "units::scalar::<_, units::si::Length>")]
    pub h_crack: f64,
    /// Largest element size.
    #[serde(deserialize_with = "units::scalar::<_, units::si::Length>")]
    pub h_far: f64,
    /// Growth of the size per unit distance from the tip and the crack (dimensionless).
    pub grading: f64,
    /// Smallest interior angle the refinement enforces (degrees, in (0, 30]).
    #[serde(default = "d_min_angle")]
    pub min_angle_deg: f64,
    /// The remesh after an advance: "local" (the default: a patch around
    /// the new segment, global when that fails; `numerics::tri::local`) or
    /// "global" (the whole domain). Always written back (the log's
    /// scenario names the choice: the default changed from "global").
    #[serde(default)]
    pub remesh: RemeshChoice,
}

/// `crack_path.mesh.remesh`: "local" or "global".
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RemeshChoice {
    /// The whole domain after every advance.
    Global,
    /// A patch around the new segments, the rest of the mesh kept.
    #[default]
    Local,
}

impl RemeshChoice {
    /// The mesher's mode.
    pub fn mode(self) -> RemeshMode {
        match self {
            RemeshChoice::Global => RemeshMode::Global,
            RemeshChoice::Local => RemeshMode::Local,
        }
    }
}

/// `[crack_path]`: the dry quasi-static crack-path model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CrackPathConfig {
    /// Width W of the rectangle [0, W] × [0, H] (m).
    #[serde(deserialize_with = "units::scalar::<_, units::si::Length>")]
    pub width: f64,
    /// Height H (m).
    #[serde(deserialize_with = "units::scalar::<_, units::si::Length>")]
    pub height: f64,
    /// The initial notch.
    pub notch: NotchConfig,
    /// σ_H per unit drive load (Pa, tension positive), along `sigma_H_angle_deg`.
    #[serde(
        rename = "sigma_H",
        default,
        deserialize_with = "units::scalar::<_, units::si::Stress>"
    )]
    pub sigma_major: f64,
    /// σ_h per unit drive load (Pa, tension positive), normal to σ_H.
    #[serde(
        rename = "sigma_h",
        default,
        deserialize_with = "units::scalar::<_, units::si::Stress>"
    )]
    pub sigma_minor: f64,
    /// Direction of σ_H from the x axis, counter-clockwise (degrees).
    #[serde(rename = "sigma_H_angle_deg", default)]
    pub sigma_major_angle_deg: f64,
    /// Young's modulus E of the skeleton (Pa).
    #[serde(deserialize_with = "units::scalar::<_, units::si::Stress>")]
    pub youngs_modulus: f64,
    /// Poisson's ratio ν.
    pub poisson: f64,
    /// Tensile strength f_t (Pa): Rankine at the tip ring.
    #[serde(deserialize_with = "units::scalar::<_, units::si::Stress>")]
    pub tensile_strength: f64,
    /// Radius r_c of the ring the tip rule reads the stress on (m).
    #[serde(deserialize_with = "units::scalar::<_, units::si::Length>")]
    pub ring_radius: f64,
    /// Samples on the ring.
    #[serde(default = "d_samples")]
    pub ring_samples: usize,
    /// Advance length Δs (m).
    #[serde(deserialize_with = "units::scalar::<_, units::si::Length>")]
    pub delta_s: f64,
    /// The run ends after this many advances in all.
    pub max_advances: u32,
    /// Element sizes.
    pub mesh: MeshConfig,
    /// Field stations: "every-remesh" (default) or "end".
    #[serde(default)]
    pub fields: FieldOutput,
    /// The saturated medium; absent: the dry model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub saturated: Option<SaturatedConfig>,
    /// The hydraulic fracture (needs `saturated`); absent: traction-free, impervious crack faces.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hydraulic: Option<HydraulicConfig>,
    /// "quasistatic" (the default: backward Euler) or "dynamic" (GN22 with
    /// inertia; needs `[crack_path.hydraulic]`), the cohesive FEM's `analysis`.
    #[serde(default = "d_analysis", skip_serializing_if = "is_quasistatic")]
    pub analysis: Analysis,
    /// Mixture density ρ (kg/m³, ≥ 0; ρ = 0 is the quasi-static limit), dynamic only.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "units::option::<_, units::si::Density>"
    )]
    pub density: Option<f64>,
    /// GN22 β₁ (dynamic; default 0.6).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub beta1: Option<f64>,
    /// GN22 β₂ (dynamic; default 0.605).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub beta2: Option<f64>,
}

fn d_analysis() -> Analysis {
    Analysis::Quasistatic
}
fn is_quasistatic(a: &Analysis) -> bool {
    *a == Analysis::Quasistatic
}

fn d_min_angle() -> f64 {
    25.0
}
fn d_samples() -> usize {
    360
}

/// Fewest ring samples accepted (the fit has 15 functions).
pub const MIN_RING_SAMPLES: usize = 60;
/// Most ring samples accepted.
pub const MAX_RING_SAMPLES: usize = 100_000;
/// Most advances a run may make.
pub const MAX_ADVANCES: u32 = 100_000;

impl CrackPathConfig {
    /// Check every value; the message names the key and what would be valid.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let pos = |k: &str, v: f64| crate::checks::positive(&format!("crack_path.{k}"), v);
        let fin = |k: &str, v: f64| crate::checks::finite(&format!("crack_path.{k}"), v);
        pos("width", self.width)?;
        pos("height", self.height)?;
        pos("youngs_modulus", self.youngs_modulus)?;
        pos("tensile_strength", self.tensile_strength)?;
        pos("ring_radius", self.ring_radius)?;
        pos("delta_s", self.delta_s)?;
        fin("sigma_H", self.sigma_major)?;
        fin("sigma_h", self.sigma_minor)?;
        fin("sigma_H_angle_deg", self.sigma_major_angle_deg)?;
        if let Some(h) = &self.hydraulic {
            if self.saturated.is_none() {
                return Err(ConfigError::rule(
                    "crack_path.hydraulic",
                    "[crack_path.hydraulic] needs [crack_path.saturated]: the Biot medium the crack leaks off into (its mobility, biot_coefficient, initial_pressure, drained sides)",
                ));
            }
            h.validate(self.tensile_strength)?;
            let drained = self.saturated.as_ref().map_or(&[][..], |s| &s.drained[..]);
            if let Some(s) = h.symmetry.iter().find(|s| drained.contains(s)) {
                return Err(ConfigError::rule(
                    "crack_path.hydraulic.symmetry",
                    format!(
                        "crack_path.hydraulic.symmetry lists {s}, which crack_path.saturated.drained lists too: a symmetry side is impervious (no flux across the mirror plane)"
                    ),
                ));
            }
        }
        self.validate_dynamic()?;
        if let Some(sat) = &self.saturated {
            sat.validate()?;
        } else if self.sigma_major <= 0.0 && self.sigma_minor <= 0.0 {
            return Err(ConfigError::rule(
                "crack_path.sigma_H",
                format!(
                    "crack_path.sigma_H = {} and crack_path.sigma_h = {}: the dry model needs a tensile far field (one of them > 0; tension positive) to open the crack",
                    self.sigma_major, self.sigma_minor
                ),
            ));
        }
        if !(self.poisson.is_finite() && self.poisson > -1.0 && self.poisson < 0.5) {
            return Err(ConfigError::rule(
                "crack_path.poisson",
                format!(
                    "crack_path.poisson must lie in (−1, 0.5) (got {})",
                    self.poisson
                ),
            ));
        }
        if !(MIN_RING_SAMPLES..=MAX_RING_SAMPLES).contains(&self.ring_samples) {
            return Err(ConfigError::rule(
                "crack_path.ring_samples",
                format!(
                    "crack_path.ring_samples must lie in [{MIN_RING_SAMPLES}, {MAX_RING_SAMPLES}] (got {})",
                    self.ring_samples
                ),
            ));
        }
        if self.max_advances == 0 || self.max_advances > MAX_ADVANCES {
            return Err(ConfigError::rule(
                "crack_path.max_advances",
                format!(
                    "crack_path.max_advances must lie in [1, {MAX_ADVANCES}] (got {})",
                    self.max_advances
                ),
            ));
        }
        self.validate_mesh()?;
        self.validate_notch()?;
        self.validate_far_field_on_the_notch()?;
        self.validate_symmetry()
    }

    /// Without a fluid in the crack (`[crack_path.hydraulic]`), nothing
    /// keeps the notch's faces apart (the model has no face contact): a far
    /// field that presses them together (σ_n = n·σ·n < 0 per unit load on
    /// the notch's line) would make them pass through each other.
    fn validate_far_field_on_the_notch(&self) -> Result<(), ConfigError> {
        if self.hydraulic.is_some() {
            return Ok(());
        }
        let [sxx, syy, sxy] = self.far_field();
        let (s, c) = self.notch.angle_deg.to_radians().sin_cos();
        // n = (−sin φ, cos φ), normal to the notch at angle φ.
        let normal = sxx * s * s + syy * c * c - 2.0 * sxy * s * c;
        let scale = self.sigma_major.abs().max(self.sigma_minor.abs());
        if normal < -1e-12 * scale {
            return Err(ConfigError::rule(
                "crack_path.sigma_h",
                format!(
                    "the far field (crack_path.sigma_H = {}, crack_path.sigma_h = {}, crack_path.sigma_H_angle_deg = {}) presses the faces of the notch at crack_path.notch.angle_deg = {} together (normal stress {normal:.6e} Pa per unit load, tension positive); without [crack_path.hydraulic] the crack's faces have no contact and would pass through each other: give a far field with a tensile normal stress on the notch, or another notch angle",
                    self.sigma_major,
                    self.sigma_minor,
                    self.sigma_major_angle_deg,
                    self.notch.angle_deg
                ),
            ));
        }
        Ok(())
    }

    /// A symmetry side is a mirror plane of the whole problem: no shear of
    /// the far field on it (σ_xy = 0), and an edge notch whose mouth lies
    /// on it runs normal to it (the half of a centre notch).
    fn validate_symmetry(&self) -> Result<(), ConfigError> {
        let Some(h) = &self.hydraulic else {
            return Ok(());
        };
        if h.symmetry.is_empty() {
            return Ok(());
        }
        let [_, _, sxy] = self.far_field();
        let scale = self.sigma_major.abs().max(self.sigma_minor.abs());
        if sxy.abs() > 1e-9 * scale {
            return Err(ConfigError::rule(
                "crack_path.sigma_H_angle_deg",
                format!(
                    "crack_path.hydraulic.symmetry lists {}, but the far field (crack_path.sigma_H = {}, crack_path.sigma_h = {}, crack_path.sigma_H_angle_deg = {}) has the shear stress σ_xy = {sxy:.6e} Pa per unit load on it, which a mirror plane cannot carry: give sigma_H_angle_deg = 0 or 90 (or sigma_H = sigma_h), or model the whole domain without symmetry",
                    h.symmetry
                        .iter()
                        .map(ToString::to_string)
                        .collect::<Vec<_>>()
                        .join(", "),
                    self.sigma_major,
                    self.sigma_minor,
                    self.sigma_major_angle_deg
                ),
            ));
        }
        let n = &self.notch;
        if n.at == NotchAnchor::Mouth {
            let (w, ht) = (self.width, self.height);
            let tol = 1e-9 * w.max(ht);
            let (s, c) = n.angle_deg.to_radians().sin_cos();
            for side in &h.symmetry {
                let (on, along) = match side {
                    SideName::Bottom => (n.y.abs() <= tol, c),
                    SideName::Top => ((n.y - ht).abs() <= tol, c),
                    SideName::Left => (n.x.abs() <= tol, s),
                    SideName::Right => ((n.x - w).abs() <= tol, s),
                };
                if on && along.abs() > 1e-9 {
                    return Err(ConfigError::rule(
                        "crack_path.notch.angle_deg",
                        format!(
                            "the notch's mouth ({}, {}) lies on the symmetry side {side}, so the notch is the half of a centre notch and must run normal to that side; its crack_path.notch.angle_deg = {} is not (give {})",
                            n.x,
                            n.y,
                            n.angle_deg,
                            match side {
                                SideName::Bottom => "90",
                                SideName::Top => "-90",
                                SideName::Left => "0",
                                SideName::Right => "180",
                            }
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The uncut medium at the first tick's load, σ′ = σ_far·load + α p₀ m
    /// (tension positive), must hold: a σ′₁ at or beyond f_t everywhere
    /// would break the medium at rest, not from the notch.
    pub fn check_state_at_rest(&self, load: f64) -> Result<(), ConfigError> {
        let Some(sat) = &self.saturated else {
            return Ok(());
        };
        let [sxx, syy, sxy] = self.far_field().map(|v| v * load);
        let ap = sat.biot_coefficient * sat.initial_pressure;
        let (s1, _, _) = crate::solvers::cohesive::continuum::principal([sxx + ap, syy + ap, sxy]);
        if s1 >= self.tensile_strength {
            return Err(ConfigError::rule(
                "crack_path.saturated.initial_pressure",
                format!(
                    "the medium at rest already breaks: its effective stress σ′ = σ_far × load + α p₀ (load {load}, crack_path.sigma_H = {}, crack_path.sigma_h = {}, crack_path.saturated.initial_pressure = {}, crack_path.saturated.biot_coefficient = {}) has σ′₁ = {s1:.6e} Pa ≥ crack_path.tensile_strength = {} Pa everywhere, not only at the notch; a pore pressure p₀ is held in situ by a compressive total stress (tension positive: sigma_H, sigma_h below {} Pa)",
                    self.sigma_major,
                    self.sigma_minor,
                    sat.initial_pressure,
                    sat.biot_coefficient,
                    self.tensile_strength,
                    self.tensile_strength - ap
                ),
            ));
        }
        Ok(())
    }

    /// `analysis`, `density`, `beta1`, `beta2`.
    fn validate_dynamic(&self) -> Result<(), ConfigError> {
        if self.analysis == Analysis::Quasistatic {
            for (k, given) in [
                ("density", self.density.is_some()),
                ("beta1", self.beta1.is_some()),
                ("beta2", self.beta2.is_some()),
            ] {
                if given {
                    return Err(ConfigError::rule(
                        format!("crack_path.{k}"),
                        format!(
                            "crack_path.{k} is a key of the dynamic analysis: set crack_path.analysis = \"dynamic\" or remove it"
                        ),
                    ));
                }
            }
            return Ok(());
        }
        if self.hydraulic.is_none() {
            return Err(ConfigError::rule(
                "crack_path.analysis",
                "crack_path.analysis = \"dynamic\" needs [crack_path.hydraulic] (and [crack_path.saturated]): the GN22 step is the hydraulic crack's",
            ));
        }
        let Some(rho) = self.density else {
            return Err(ConfigError::rule(
                "crack_path.density",
                "crack_path.analysis = \"dynamic\" needs crack_path.density, the mixture density ρ in kg/m³ (≥ 0)",
            ));
        };
        if !(0.0..=crate::checks::MAX_MAGNITUDE).contains(&rho) {
            return Err(ConfigError::rule(
                "crack_path.density",
                format!(
                    "crack_path.density must be ≥ 0 kg/m³ (got {rho}); 0 is the quasi-static limit"
                ),
            ));
        }
        let (b1, b2) = self.gn22_betas();
        crate::checks::gn22("crack_path", b1, b2)
    }

    /// The configuration with the defaults that depend on other keys filled
    /// in, so that the resolved scenario (`rupture validate`, the log's
    /// header) shows every value a run uses: GN22's β₁, β₂ of the dynamic
    /// analysis ([`Self::gn22_betas`]).
    pub fn with_defaults(mut self) -> Self {
        if self.analysis == Analysis::Dynamic {
            let (b1, b2) = self.gn22_betas();
            self.beta1 = Some(b1);
            self.beta2 = Some(b2);
        }
        self
    }

    /// GN22's (β₁, β₂), the cohesive FEM's defaults where not given.
    pub fn gn22_betas(&self) -> (f64, f64) {
        (
            self.beta1.unwrap_or(crate::numerics::gn22::DEFAULT_BETA1),
            self.beta2.unwrap_or(crate::numerics::gn22::DEFAULT_BETA2),
        )
    }

    /// The saturated setup, when `[crack_path.saturated]` is there.
    pub fn saturated_setup(&self) -> Option<SaturatedSetup> {
        let sat = self.saturated.as_ref()?;
        let m = self.material();
        let drained = [
            SideName::Bottom,
            SideName::Right,
            SideName::Top,
            SideName::Left,
        ]
        .map(|s| sat.drained.contains(&s));
        Some(SaturatedSetup {
            material: PoroMaterial {
                shear: m.shear,
                nu: m.nu,
                biot_coefficient: sat.biot_coefficient,
                biot_modulus: sat.biot_modulus.unwrap_or(f64::INFINITY),
                mobility: sat.mobility,
                density: self.density.unwrap_or(0.0),
            },
            initial_pressure: sat.initial_pressure,
            drained,
            drained_pressure: sat.drained_pressure.unwrap_or(sat.initial_pressure),
        })
    }

    fn validate_mesh(&self) -> Result<(), ConfigError> {
        let m = &self.mesh;
        let pos = |k: &str, v: f64| crate::checks::positive(&format!("crack_path.mesh.{k}"), v);
        pos("h_tip", m.h_tip)?;
        pos("h_crack", m.h_crack)?;
        pos("h_far", m.h_far)?;
        pos("grading", m.grading)?;
        if !(m.min_angle_deg.is_finite() && m.min_angle_deg > 0.0 && m.min_angle_deg <= 30.0) {
            return Err(ConfigError::rule(
                "crack_path.mesh.min_angle_deg",
                format!(
                    "crack_path.mesh.min_angle_deg must lie in (0, 30] (got {}): Ruppert refinement terminates up to about 30°",
                    m.min_angle_deg
                ),
            ));
        }
        if !(m.h_tip <= m.h_crack && m.h_crack <= m.h_far) {
            return Err(ConfigError::rule(
                "crack_path.mesh.h_tip",
                format!(
                    "crack_path.mesh needs h_tip ≤ h_crack ≤ h_far (got {}, {}, {})",
                    m.h_tip, m.h_crack, m.h_far
                ),
            ));
        }
        // The tip rule needs elements of at most r_c/2 on its ring
        // (tip::TipError::CoarseRing); the size field there is h_tip + g·r_c.
        let on_ring = m.h_tip + m.grading * self.ring_radius;
        if on_ring > 0.5 * self.ring_radius {
            return Err(ConfigError::rule(
                "crack_path.mesh.h_tip",
                format!(
                    "the mesh size on the tip ring, h_tip + grading·ring_radius = {on_ring}, must be ≤ ring_radius/2 = {} (the tip rule resolves the ring): lower crack_path.mesh.h_tip or grading, or raise ring_radius",
                    0.5 * self.ring_radius
                ),
            ));
        }
        let elements = self.element_estimate();
        if elements > MAX_ELEMENT_ESTIMATE {
            return Err(ConfigError::rule(
                "crack_path.mesh",
                format!(
                    "crack_path.mesh gives about {elements:.3e} elements per remesh (more than {MAX_ELEMENT_ESTIMATE:e}): raise h_tip, h_crack, h_far or grading"
                ),
            ));
        }
        Ok(())
    }

    fn validate_notch(&self) -> Result<(), ConfigError> {
        let n = &self.notch;
        crate::checks::finite("crack_path.notch.x", n.x)?;
        crate::checks::finite("crack_path.notch.y", n.y)?;
        crate::checks::positive("crack_path.notch.length", n.length)?;
        crate::checks::finite("crack_path.notch.angle_deg", n.angle_deg)?;
        let (w, h) = (self.width, self.height);
        let tol = 1e-9 * w.max(h);
        if n.at == NotchAnchor::Mouth {
            let on_edge = n.x.abs() <= tol
                || n.y.abs() <= tol
                || (n.x - w).abs() <= tol
                || (n.y - h).abs() <= tol;
            let within = (-tol..=w + tol).contains(&n.x) && (-tol..=h + tol).contains(&n.y);
            if !(on_edge && within) {
                return Err(ConfigError::rule(
                    "crack_path.notch.x",
                    format!(
                        "crack_path.notch.x, crack_path.notch.y = ({}, {}): with notch.at = \"mouth\" they must lie on an edge of the {w} × {h} rectangle (x = 0 or {w}, or y = 0 or {h}); use notch.at = \"centre\" for a crack inside",
                        n.x, n.y
                    ),
                ));
            }
        }
        // Every tip at least 2 r_c inside, r_c from a symmetry side (the
        // ring and the model's stop rule, model::tip_margins).
        let symmetry = [
            SideName::Bottom,
            SideName::Right,
            SideName::Top,
            SideName::Left,
        ]
        .map(|s| {
            self.hydraulic
                .as_ref()
                .is_some_and(|h| h.symmetry.contains(&s))
        });
        let [bottom, right, top, left] = tip_margins(self.ring_radius, symmetry);
        for (k, p) in self.notch_points().iter().enumerate() {
            let is_mouth = k == 0 && n.at == NotchAnchor::Mouth;
            let inside = if is_mouth {
                true
            } else {
                p[0] > left && p[1] > bottom && p[0] < w - right && p[1] < h - top
            };
            if !inside {
                let mirror = if symmetry.contains(&true) {
                    format!(
                        ", ring_radius = {} from a side listed in crack_path.hydraulic.symmetry",
                        self.ring_radius
                    )
                } else {
                    String::new()
                };
                return Err(ConfigError::rule(
                    "crack_path.notch",
                    format!(
                        "crack_path.notch: its tip at ({:.6}, {:.6}) must lie inside the {w} × {h} rectangle by more than 2·ring_radius = {}{mirror} (check notch.x, notch.y, notch.length, notch.angle_deg)",
                        p[0],
                        p[1],
                        2.0 * self.ring_radius
                    ),
                ));
            }
        }
        if n.at == NotchAnchor::Mouth {
            // The notch must run into the domain from its mouth.
            let [p, q] = [self.notch_points()[0], self.notch_points()[1]];
            let mid = [0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])];
            let inside = mid[0] > 0.0 && mid[1] > 0.0 && mid[0] < w && mid[1] < h;
            if !inside {
                return Err(ConfigError::rule(
                    "crack_path.notch.angle_deg",
                    format!(
                        "crack_path.notch.angle_deg = {} points out of the domain from the mouth at ({}, {})",
                        n.angle_deg, n.x, n.y
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The notch as a polyline: [tip, centre, tip] for a centre notch
    /// (a vertex at the centre), [mouth, tip] for an edge notch.
    pub fn notch_points(&self) -> Vec<[f64; 2]> {
        let n = &self.notch;
        let (s, c) = n.angle_deg.to_radians().sin_cos();
        match n.at {
            NotchAnchor::Centre => {
                let a = 0.5 * n.length;
                vec![
                    [n.x - a * c, n.y - a * s],
                    [n.x, n.y],
                    [n.x + a * c, n.y + a * s],
                ]
            }
            NotchAnchor::Mouth => {
                // The mouth snapped onto its edge, so that the mesher sees it on the boundary.
                let (w, h) = (self.width, self.height);
                let tol = 1e-9 * w.max(h);
                let snap = |v: f64, hi: f64| {
                    if v.abs() <= tol {
                        0.0
                    } else if (v - hi).abs() <= tol {
                        hi
                    } else {
                        v
                    }
                };
                let m = [snap(n.x, w), snap(n.y, h)];
                vec![m, [m[0] + n.length * c, m[1] + n.length * s]]
            }
        }
    }

    /// Number of crack tips (rupturable elements): 2 for a centre notch, 1 for an edge notch.
    pub fn tips(&self) -> usize {
        match self.notch.at {
            NotchAnchor::Centre => 2,
            NotchAnchor::Mouth => 1,
        }
    }

    /// The far-field stress (σ_xx, σ_yy, σ_xy) per unit load from σ_H, σ_h and the angle:
    /// σ = σ_H e eᵀ + σ_h n nᵀ, e = (cos α, sin α), n = (−sin α, cos α).
    pub fn far_field(&self) -> [f64; 3] {
        let (s, c) = self.sigma_major_angle_deg.to_radians().sin_cos();
        let (a, b) = (self.sigma_major, self.sigma_minor);
        [
            a * c * c + b * s * s,
            a * s * s + b * c * c,
            (a - b) * s * c,
        ]
    }

    /// The skeleton: G = E/(2(1 + ν)).
    pub fn material(&self) -> Material {
        Material {
            shear: self.youngs_modulus / (2.0 * (1.0 + self.poisson)),
            nu: self.poisson,
        }
    }

    /// The model's setup.
    pub fn setup(&self) -> CrackPathSetup {
        CrackPathSetup {
            domain: CrackedDomain {
                width: self.width,
                height: self.height,
                crack: self.notch_points(),
            },
            far_field_per_load: self.far_field(),
            material: self.material(),
            sizing: MeshSizing {
                h_tip: self.mesh.h_tip,
                h_crack: self.mesh.h_crack,
                h_far: self.mesh.h_far,
                grading: self.mesh.grading,
                min_angle_deg: self.mesh.min_angle_deg,
            },
            remesh: self.mesh.remesh.mode(),
            rule: TipRule {
                ring_radius: self.ring_radius,
                samples: self.ring_samples,
                tensile_strength: self.tensile_strength,
            },
            delta_s: self.delta_s,
            max_advances: self.max_advances,
            saturated: self.saturated_setup(),
            dynamic: (self.analysis == Analysis::Dynamic).then(|| {
                let (beta1, beta2) = self.gn22_betas();
                DynamicSetup { beta1, beta2 }
            }),
            hydraulic: self.hydraulic.as_ref().map(|h| HydraulicSetup {
                law: h.law,
                viscosity: h.viscosity,
                injection: h.injection,
                mouth_pressure: h.mouth_pressure,
                edge_velocity: h.edge_velocity,
                direction: h.direction,
                clamped: [
                    SideName::Bottom,
                    SideName::Right,
                    SideName::Top,
                    SideName::Left,
                ]
                .map(|s| h.clamped.contains(&s)),
                symmetry: [
                    SideName::Bottom,
                    SideName::Right,
                    SideName::Top,
                    SideName::Left,
                ]
                .map(|s| h.symmetry.contains(&s)),
            }),
        }
    }

    /// Elements of one mesh, estimated from the size field: the area
    /// integral of 1/A(h(x)) (A(h) = √3/4 h², the mesher's area bound) over
    /// the far field, a disc around each tip and a band along the crack
    /// (the crack's length after `max_advances` advances), each taken alone.
    /// The mesher's triangles are smaller than its area bound, so this
    /// undercounts a little: 6 826 against the 8 156 elements of
    /// `crack_path_kink`'s first mesh.
    pub fn element_estimate(&self) -> f64 {
        let m = &self.mesh;
        let area = |h: f64| 0.25 * 3f64.sqrt() * h * h;
        let g = m.grading;
        // ∫₀^R 2π r dr / A(h0 + g r) and ∫₀^R 2 dr / A(h0 + g r), R where h reaches h_far.
        let disc = |h0: f64| {
            let r = ((m.h_far - h0) / g).max(0.0);
            let k = 4.0 / 3f64.sqrt();
            // ∫ r/(h0 + g r)² dr = [ln(h0 + g r)/g² + h0/(g²(h0 + g r))]
            let f = |r: f64| (h0 + g * r).ln() / (g * g) + h0 / (g * g * (h0 + g * r));
            2.0 * std::f64::consts::PI * k * (f(r) - f(0.0))
        };
        let band = |h0: f64| {
            let r = ((m.h_far - h0) / g).max(0.0);
            let k = 4.0 / 3f64.sqrt();
            2.0 * k * (1.0 / h0 - 1.0 / (h0 + g * r)) / g
        };
        let crack = self.notch.length + f64::from(self.max_advances) * self.delta_s;
        let far = self.width * self.height / area(m.h_far);
        far + self.tips() as f64 * disc(m.h_tip) + crack * band(m.h_crack)
    }
}

impl SaturatedConfig {
    /// Check every value; the message names the key and what would be valid.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let key = |k: &str| format!("crack_path.saturated.{k}");
        crate::checks::positive(&key("mobility"), self.mobility).map_err(|e| {
            ConfigError::rule(
                key("mobility"),
                format!("{e}; k/μ = 0 leaves the pressure block of incompressible constituents without a diagonal: use a tiny value for a nearly impermeable medium"),
            )
        })?;
        let a = self.biot_coefficient;
        if !(a.is_finite() && a > 0.0 && a <= 1.0) {
            return Err(ConfigError::rule(
                key("biot_coefficient"),
                format!("crack_path.saturated.biot_coefficient must lie in (0, 1] (got {a})"),
            ));
        }
        if let Some(m) = self.biot_modulus {
            crate::checks::positive(&key("biot_modulus"), m)?;
        }
        crate::checks::finite(&key("initial_pressure"), self.initial_pressure)?;
        if let Some(p) = self.drained_pressure {
            crate::checks::finite(&key("drained_pressure"), p)?;
        }
        for (i, s) in self.drained.iter().enumerate() {
            if self.drained[..i].contains(s) {
                return Err(ConfigError::rule(
                    key("drained"),
                    format!("crack_path.saturated.drained lists {s} twice"),
                ));
            }
        }
        Ok(())
    }
}

/// Largest element estimate a scenario may give.
pub const MAX_ELEMENT_ESTIMATE: f64 = 2.0e6;
