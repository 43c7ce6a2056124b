//! `[lattice]` section of a scenario: geometry, material, damage, fluid,
//! boundary conditions, loads and solver choices of the CDFSM lattice.
//!
//! Units are mm, N, MPa (= N/mm²), s; densities in t/mm³ (the mass unit
//! consistent with mm–N–s: 1 t/mm³ = 10¹² kg/m³). Every value the paper
//! leaves open (PHYSICS.md §2) is a key here with the documented default.

use crate::kernel::ConfigError;
use serde::{Deserialize, Serialize};

use crate::disorder::ThresholdDistribution;
use crate::units;

/// Quasi-static (backward Euler) or dynamic (GN22) Biot equations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Analysis {
    /// K u − Q p = f_u ; Qᵀ u̇ + H p = f_p, backward Euler in time.
    #[default]
    Quasistatic,
    /// With inertia M ü, integrated by GN22 (paper eq. 9).
    Dynamic,
}

/// Which truss stress is compared with the threshold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Criterion {
    /// |σ| > threshold (default: the paper's maps plot |σ|).
    #[default]
    Absolute,
    /// σ > threshold, tension only.
    Tension,
}

impl Criterion {
    /// The measure of the axial stress σ compared with the threshold.
    pub fn measure(self, stress: f64) -> f64 {
        match self {
            Criterion::Absolute => stress.abs(),
            Criterion::Tension => stress,
        }
    }
}

/// Lumped (default) or consistent mass matrix. Both carry the exact mixture
/// mass ρ·t·(area of the domain).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MassMatrix {
    /// Nodal mass ρ·t·(tributary area of the node on the h/2 grid).
    #[default]
    Lumped,
    /// Consistent two-node bar masses (λℓ/6)[2 1; 1 2] per direction on
    /// every truss, with one line density λ = ρ·V / Σℓ for all trusses.
    Consistent,
}

/// How the linear systems inside a cascade are solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LinearSolver {
    /// Low-rank (Woodbury) updates of the current LDLᵀ factor, refactoring
    /// only when that is cheaper (exact).
    #[default]
    Incremental,
    /// A fresh numeric LDLᵀ factorization after every rupture iteration (baseline).
    Refactor,
}

/// Mechanical condition on an edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DisplacementBc {
    /// u = 0.
    Fixed,
    /// Moves along x only (u_y = 0).
    RollerX,
    /// Moves along y only (u_x = 0).
    RollerY,
    /// Traction free.
    Free,
    /// Both components prescribed: u = velocity · t (the edge's `velocity` key, mm/s).
    Velocity,
}

/// Hydraulic condition on an edge.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum PressureBc {
    /// `"drained"` (p = 0) or `"impervious"` (no flux).
    Kind(PressureKind),
    /// A prescribed pressure in MPa.
    Value(f64),
}

/// `"drained"`, `"impervious"`, a pressure in MPa, or a pressure with its
/// unit (`"0.5 MPa"`); anything else is an error saying so.
impl<'de> Deserialize<'de> for PressureBc {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = PressureBc;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(VALID_P)
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<PressureBc, E> {
                Ok(PressureBc::Value(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<PressureBc, E> {
                Ok(PressureBc::Value(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<PressureBc, E> {
                Ok(PressureBc::Value(v as f64))
            }
            fn visit_str<E: serde::de::Error>(self, s: &str) -> Result<PressureBc, E> {
                match s {
                    "drained" => Ok(PressureBc::Kind(PressureKind::Drained)),
                    "impervious" => Ok(PressureBc::Kind(PressureKind::Impervious)),
                    _ if s
                        .trim_start()
                        .starts_with(|c: char| c.is_ascii_digit() || "+-.".contains(c)) =>
                    {
                        units::quantity(s, &units::STRESS, &units::MM_N_MPA)
                            .map(PressureBc::Value)
                            .map_err(E::custom)
                    }
                    _ => Err(E::custom(format!(
                        "unknown pressure condition \"{s}\"; expected {VALID_P}"
                    ))),
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// What a pressure condition may be.
const VALID_P: &str =
    "\"drained\", \"impervious\", a pressure in MPa or a string such as \"1 MPa\"";

/// Named hydraulic conditions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PressureKind {
    /// p = 0.
    Drained,
    /// Zero normal flux (the natural condition).
    Impervious,
}

/// Conditions on one edge of the rectangle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EdgeBc {
    /// Displacement condition.
    #[serde(default = "fixed")]
    pub u: DisplacementBc,
    /// Pressure condition.
    #[serde(default = "drained")]
    pub p: PressureBc,
    /// Uniform traction [t_x, t_y] (MPa) on the edge's free DOFs, multiplied by the drive level.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "units::option_pair::<_, units::mm::Stress>"
    )]
    pub traction: Option<[f64; 2]>,
    /// Prescribed velocity [v_x, v_y] (mm/s) when `u = "velocity"`.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "units::option_pair::<_, units::mm::Velocity>"
    )]
    pub velocity: Option<[f64; 2]>,
}

fn fixed() -> DisplacementBc {
    DisplacementBc::Fixed
}
fn drained() -> PressureBc {
    PressureBc::Kind(PressureKind::Drained)
}

impl Default for EdgeBc {
    fn default() -> Self {
        Self {
            u: fixed(),
            p: drained(),
            traction: None,
            velocity: None,
        }
    }
}

/// Boundary conditions of the four edges (default: clamped and drained all round).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Boundary {
    /// x = 0.
    #[serde(default)]
    pub left: EdgeBc,
    /// x = nx·h.
    #[serde(default)]
    pub right: EdgeBc,
    /// y = 0.
    #[serde(default)]
    pub bottom: EdgeBc,
    /// y = ny·h.
    #[serde(default)]
    pub top: EdgeBc,
}

/// A point source at the node nearest to (x, y) (the centre when omitted);
/// its value is multiplied by the drive level (load) of each tick.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Source {
    /// Imposed pressure p = load·value (MPa): paper case 3.2.1; it loads
    /// the momentum equation through −Q p.
    Pressure {
        /// Pressure at load 1 (MPa).
        #[serde(deserialize_with = "units::scalar::<_, units::mm::Stress>")]
        value: f64,
        /// Position (mm); the domain centre when omitted.
        #[serde(
            default,
            skip_serializing_if = "Option::is_none",
            deserialize_with = "units::option_pair::<_, units::mm::Length>"
        )]
        at: Option<[f64; 2]>,
    },
    /// A pressure p₀ = load·value (MPa) applied on the first Biot equation
    /// only: the momentum rows get the force f_u = Q e_node p₀ a pressure
    /// p₀ at the node would exert on the skeleton, while the pore pressure
    /// stays free everywhere (paper §3.2.1, "this loading case is of
    /// mechanical type and is applied on the first Biot equation"). A
    /// sudden load is first carried by the fluid (undrained), then
    /// transferred to the skeleton as the pore pressure consolidates.
    SkeletonPressure {
        /// Pressure at load 1 (MPa).
        #[serde(deserialize_with = "units::scalar::<_, units::mm::Stress>")]
        value: f64,
        /// Position (mm); the domain centre when omitted.
        #[serde(
            default,
            skip_serializing_if = "Option::is_none",
            deserialize_with = "units::option_pair::<_, units::mm::Length>"
        )]
        at: Option<[f64; 2]>,
    },
    /// Injected flux f_p = load·value (mm³/s): paper case 3.2.2, and with a
    /// schedule drive the per-tick flux increment of the paper's Fig. 1.
    Flux {
        /// Flux at load 1 (mm³/s).
        #[serde(deserialize_with = "units::scalar::<_, units::mm::Flux>")]
        value: f64,
        /// Position (mm); the domain centre when omitted.
        #[serde(
            default,
            skip_serializing_if = "Option::is_none",
            deserialize_with = "units::option_pair::<_, units::mm::Length>"
        )]
        at: Option<[f64; 2]>,
    },
}

fn d_cell() -> f64 {
    1.0
}
fn d_modulus() -> f64 {
    100.0
}
fn d_damage() -> f64 {
    0.1
}
fn d_max_damages() -> u32 {
    30
}
fn d_conductivity() -> f64 {
    1e-3
}
fn d_beta1() -> f64 {
    0.6
}
fn d_beta2() -> f64 {
    0.605
}
fn d_solid_density() -> f64 {
    2.65e-9
}
fn d_fluid_density() -> f64 {
    1.0e-9
}
fn d_porosity() -> f64 {
    0.2
}
fn d_floating() -> f64 {
    1e-3
}
fn d_max_rank() -> usize {
    1024
}
fn d_true() -> bool {
    true
}
fn d_drop_maps() -> usize {
    2
}
/// The `threshold` table of the lattice: [`ThresholdDistribution`] with its
/// stress parameters (uniform bounds, Weibull scale) taking values with
/// units, e.g. `{ distribution = "uniform", min = "0 MPa", max = "1e6 Pa" }`
/// (the fiber bundle's thresholds are loads, without units).
fn stress_thresholds<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<ThresholdDistribution, D::Error> {
    #[derive(Deserialize)]
    #[serde(tag = "distribution", rename_all = "lowercase", deny_unknown_fields)]
    enum InStress {
        Uniform {
            #[serde(deserialize_with = "units::scalar::<_, units::mm::Stress>")]
            min: f64,
            #[serde(deserialize_with = "units::scalar::<_, units::mm::Stress>")]
            max: f64,
        },
        Weibull {
            shape: f64,
            #[serde(deserialize_with = "units::scalar::<_, units::mm::Stress>")]
            scale: f64,
        },
    }
    Ok(match InStress::deserialize(d)? {
        InStress::Uniform { min, max } => ThresholdDistribution::Uniform { min, max },
        InStress::Weibull { shape, scale } => ThresholdDistribution::Weibull { shape, scale },
    })
}

fn d_threshold() -> ThresholdDistribution {
    ThresholdDistribution::Uniform { min: 0.0, max: 1.0 }
}

/// `[lattice]`: the continuous-damage fully saturated lattice (paper §3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LatticeConfig {
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
    /// Cell size h (mm); the truss sub-lattice has spacing h/2. Default 1.
    #[serde(
        default = "d_cell",
        deserialize_with = "units::scalar::<_, units::mm::Length>"
    )]
    pub cell_size: f64,
    /// Out-of-plane thickness t (mm). Default 1.
    #[serde(
        default = "d_cell",
        deserialize_with = "units::scalar::<_, units::mm::Length>"
    )]
    pub thickness: f64,
    /// Truss cross-section A (mm²); default h/2 · t (the tributary width of a bond).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "units::option::<_, units::mm::Area>"
    )]
    pub truss_area: Option<f64>,
    /// Initial truss modulus E₀ (MPa). Default 100 (paper).
    #[serde(
        default = "d_modulus",
        deserialize_with = "units::scalar::<_, units::mm::Stress>"
    )]
    pub modulus: f64,
    /// Damage per event D: E ← (1 − D) E. Default 0.1 (paper).
    #[serde(default = "d_damage")]
    pub damage: f64,
    /// Damage events after which a truss is broken (E = 0). Default 30 (paper).
    #[serde(default = "d_max_damages")]
    pub max_damages: u32,
    /// Threshold distribution (MPa). Default U(0, 1) (paper).
    #[serde(default = "d_threshold", deserialize_with = "stress_thresholds")]
    pub threshold: ThresholdDistribution,
    /// Stress measure compared with the threshold. Default `absolute`.
    #[serde(default)]
    pub criterion: Criterion,
    /// `false` gives the no-damage reference ("fast consolidation").
    #[serde(default = "d_true")]
    pub damage_enabled: bool,
    /// Hydraulic conductivity k/μ^w (mm⁴/(N·s)); the paper's "K = 0.001 mm³/s" read as 0.001 mm⁴/(N·s).
    #[serde(
        default = "d_conductivity",
        deserialize_with = "units::scalar::<_, units::mm::Mobility>"
    )]
    pub conductivity: f64,
    /// Quasi-static or dynamic.
    #[serde(default)]
    pub analysis: Analysis,
    /// GN22 β₁ (dynamic). Default 0.6.
    #[serde(default = "d_beta1")]
    pub beta1: f64,
    /// GN22 β₂ (dynamic). Default 0.605 (optimal dissipation for β₁ = 0.6).
    #[serde(default = "d_beta2")]
    pub beta2: f64,
    /// Solid grain density ρ^s (t/mm³). Default 2.65e-9 (2650 kg/m³).
    #[serde(
        default = "d_solid_density",
        deserialize_with = "units::scalar::<_, units::mm::Density>"
    )]
    pub solid_density: f64,
    /// Fluid density ρ^w (t/mm³). Default 1.0e-9 (water).
    #[serde(
        default = "d_fluid_density",
        deserialize_with = "units::scalar::<_, units::mm::Density>"
    )]
    pub fluid_density: f64,
    /// Porosity n. Default 0.2.
    #[serde(default = "d_porosity")]
    pub porosity: f64,
    /// Mass matrix (dynamic).
    #[serde(default)]
    pub mass: MassMatrix,
    /// Linear solver inside cascades.
    #[serde(default)]
    pub solver: LinearSolver,
    /// Incremental solver: largest number of low-rank update terms (damages of
    /// trusses since the last factorization: the size of the capacitance matrix) kept
    /// before the updates are folded into a fresh factorization (the flop
    /// cost model usually refactors earlier). Default 1024.
    #[serde(default = "d_max_rank")]
    pub max_rank: usize,
    /// Grounding stiffness of floating fragments, as a fraction of E₀A/(h/2).
    #[serde(default = "d_floating")]
    pub floating_stiffness: f64,
    /// Edge conditions.
    #[serde(default)]
    pub boundary: Boundary,
    /// Point sources (scaled by the drive level).
    #[serde(default)]
    pub sources: Vec<Source>,
    /// Extra pressure probes (mm), beside the built-in ones: the centre, A and
    /// B two cells from it along +x and +y (near the source), C and D at 3/8
    /// of the width and height from it along +x and +y (far; the paper's
    /// Fig. 13 positions are not given).
    #[serde(default, deserialize_with = "units::pair_list::<_, units::mm::Length>")]
    pub probes: Vec<[f64; 2]>,
    /// Times (s) at which fields are written (VTU + maps); the final state is always written.
    #[serde(default, deserialize_with = "units::list::<_, units::mm::Time>")]
    pub stations: Vec<f64>,
    /// Also run the no-damage twin and put its probe columns (`ref_…`)
    /// beside the damaged ones in probes.csv. Default true.
    #[serde(default = "d_true")]
    pub reference_twin: bool,
    /// Number of centre-pressure drops (the largest of the run, from the
    /// per-tick `p_centre`) whose pressure maps before and after are written
    /// as `maps/dropK_before_TICK.png` and `maps/dropK_after_TICK.png`, each
    /// pair on one colour scale (paper Fig. 13). Default 2; 0 writes none.
    #[serde(default = "d_drop_maps")]
    pub drop_maps: usize,
    /// Stop the run after the tick at which the breakdown of the analysis
    /// windows' rule is known (`rupture::stats::window`: the centre pressure
    /// below half its confirmed peak, or one avalanche breaking ≥ 5 % of the
    /// trusses; end reason `breakdown`). The rule is causal, so the pre-peak
    /// and plateau windows are those of the run continued. Default false
    /// (left out of the resolved scenario when false).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub stop_at_breakdown: bool,
}

impl LatticeConfig {
    /// Truss cross-section A (mm²).
    pub fn area(&self) -> f64 {
        self.truss_area
            .unwrap_or(0.5 * self.cell_size * self.thickness)
    }

    /// Mixture density ρ = (1 − n) ρ^s + n ρ^w (eq. L1).
    pub fn mixture_density(&self) -> f64 {
        (1.0 - self.porosity) * self.solid_density + self.porosity * self.fluid_density
    }

    /// Check every value; the message names the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let pos = |k: &str, v: f64| crate::checks::positive(&format!("lattice.{k}"), v);
        if self.nx == 0 || self.ny == 0 || self.nx > 2048 || self.ny > 2048 {
            return Err(ConfigError::rule(
                "lattice.nx",
                format!(
                    "lattice.nx and lattice.ny must be between 1 and 2048 (got {} × {})",
                    self.nx, self.ny
                ),
            ));
        }
        pos("cell_size", self.cell_size)?;
        pos("thickness", self.thickness)?;
        for (k, v) in [("cell_size", self.cell_size), ("thickness", self.thickness)] {
            if !(1e-6..=1e9).contains(&v) {
                return Err(ConfigError::rule(
                    format!("lattice.{k}"),
                    format!("lattice.{k} must lie in [1e-6, 1e9] mm (1 nm to 1000 km; got {v:e})"),
                ));
            }
        }
        if let Some(a) = self.truss_area {
            pos("truss_area", a)?;
        }
        pos("modulus", self.modulus)?;
        pos("conductivity", self.conductivity)?;
        pos("solid_density", self.solid_density)?;
        pos("fluid_density", self.fluid_density)?;
        pos("floating_stiffness", self.floating_stiffness)?;
        if !(self.damage > 0.0 && self.damage < 1.0) {
            return Err(ConfigError::rule(
                "lattice.damage",
                format!("lattice.damage must lie in (0, 1) (got {})", self.damage),
            ));
        }
        if self.max_rank == 0 {
            return Err(ConfigError::rule(
                "lattice.max_rank",
                "lattice.max_rank must be ≥ 1 (got 0)",
            ));
        }
        if self.max_damages == 0 {
            return Err(ConfigError::rule(
                "lattice.max_damages",
                "lattice.max_damages must be ≥ 1 (got 0)",
            ));
        }
        if !(self.porosity >= 0.0 && self.porosity < 1.0) {
            return Err(ConfigError::rule(
                "lattice.porosity",
                format!(
                    "lattice.porosity must lie in [0, 1) (got {})",
                    self.porosity
                ),
            ));
        }
        self.threshold.validate("lattice.threshold")?;
        // Checked whatever the analysis: a quasi-static scenario may be switched to dynamic by --set.
        crate::checks::gn22("lattice", self.beta1, self.beta2)?;
        for (k, s) in self.sources.iter().enumerate() {
            let (v, at) = match *s {
                Source::Pressure { value, at }
                | Source::SkeletonPressure { value, at }
                | Source::Flux { value, at } => (value, at),
            };
            crate::checks::finite(&format!("lattice.sources[{k}].value"), v)?;
            if let Some(p) = at {
                self.check_point(&format!("lattice.sources[{k}].at"), p)?;
            }
        }
        for (k, t) in self.stations.iter().enumerate() {
            if !(t.is_finite() && *t >= 0.0) {
                return Err(ConfigError::rule(
                    format!("lattice.stations[{k}]"),
                    format!("lattice.stations[{k}] must be a time ≥ 0 (got {t})"),
                ));
            }
        }
        for (k, p) in self.probes.iter().enumerate() {
            self.check_point(&format!("lattice.probes[{k}]"), *p)?;
        }
        for (name, e) in [
            ("left", self.boundary.left),
            ("right", self.boundary.right),
            ("bottom", self.boundary.bottom),
            ("top", self.boundary.top),
        ] {
            if let PressureBc::Value(v) = e.p {
                crate::checks::finite(&format!("lattice.boundary.{name}.p"), v)?;
            }
            match (e.u, e.velocity) {
                (DisplacementBc::Velocity, None) => {
                    return Err(ConfigError::rule(
                        format!("lattice.boundary.{name}"),
                        format!(
                            "lattice.boundary.{name}: u = \"velocity\" needs velocity = [vx, vy] (mm/s)"
                        ),
                    ));
                }
                (DisplacementBc::Velocity, Some(v)) if !v.iter().all(|x| x.is_finite()) => {
                    return Err(ConfigError::rule(
                        format!("lattice.boundary.{name}.velocity"),
                        format!("lattice.boundary.{name}.velocity must be finite (got {v:?})"),
                    ));
                }
                (u, Some(_)) if u != DisplacementBc::Velocity => {
                    return Err(ConfigError::rule(
                        format!("lattice.boundary.{name}.velocity"),
                        format!(
                            "lattice.boundary.{name}.velocity is given but u = {u:?}; use u = \"velocity\""
                        ),
                    ));
                }
                _ => {}
            }
            if let Some(t) = e.traction
                && !t.iter().all(|x| x.is_finite())
            {
                return Err(ConfigError::rule(
                    format!("lattice.boundary.{name}.traction"),
                    format!("lattice.boundary.{name}.traction must be finite (got {t:?})"),
                ));
            }
        }
        Ok(())
    }

    fn check_point(&self, key: &str, p: [f64; 2]) -> Result<(), ConfigError> {
        let (w, h) = (
            self.nx as f64 * self.cell_size,
            self.ny as f64 * self.cell_size,
        );
        if p.iter().all(|c| c.is_finite()) && (0.0..=w).contains(&p[0]) && (0.0..=h).contains(&p[1])
        {
            Ok(())
        } else {
            Err(ConfigError::rule(
                key,
                format!("{key} = {p:?} must lie inside the domain [0, {w}] × [0, {h}] mm"),
            ))
        }
    }
}
