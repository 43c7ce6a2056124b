//! `[beam]`, `[time]` and `[output]` of a beam scenario (SI units).

use crate::kernel::ConfigError;
use serde::{Deserialize, Serialize};

use crate::units;

/// Williams' cohesive laws, as piecewise-affine traction–opening curves
/// t(w) whose first branch is the elastic foundation t = k w. Entering the
/// next branch (or release) is a rupture event of the cascade.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "law", rename_all = "kebab-case", deny_unknown_fields)]
pub enum CohesiveLaw {
    /// Linear elastic up to the threshold opening, then released.
    Brittle {
        /// Opening at release (m).
        #[serde(deserialize_with = "crate::units::scalar::<_, crate::units::si::Length>")]
        threshold: f64,
    },
    /// Linear rise to the peak traction (at w_p = peak/k), then linear softening to zero at `final_opening`.
    Softening {
        /// Peak traction (N/m per unit length).
        #[serde(deserialize_with = "crate::units::scalar::<_, crate::units::si::ForcePerLength>")]
        peak_traction: f64,
        /// Opening at which the traction reaches zero (m).
        #[serde(deserialize_with = "crate::units::scalar::<_, crate::units::si::Length>")]
        final_opening: f64,
    },
    /// Dugdale: constant traction up to `final_opening`, then released. The
    /// rise to it follows the foundation stiffness (a rigid bond cannot be
    /// represented on elastic springs).
    Dugdale {
        /// The constant traction (N/m per unit length).
        #[serde(deserialize_with = "crate::units::scalar::<_, crate::units::si::ForcePerLength>")]
        traction: f64,
        /// Opening at release (m).
        #[serde(deserialize_with = "crate::units::scalar::<_, crate::units::si::Length>")]
        final_opening: f64,
    },
    /// Rise to the peak traction, constant up to `plateau_end`, then linear release to zero at `final_opening`.
    Bilinear {
        /// Peak traction (N/m per unit length).
        #[serde(deserialize_with = "crate::units::scalar::<_, crate::units::si::ForcePerLength>")]
        peak_traction: f64,
        /// Opening at the end of the plateau (m).
        #[serde(deserialize_with = "crate::units::scalar::<_, crate::units::si::Length>")]
        plateau_end: f64,
        /// Opening at which the traction reaches zero (m).
        #[serde(deserialize_with = "crate::units::scalar::<_, crate::units::si::Length>")]
        final_opening: f64,
    },
}

/// One affine branch t = intercept + slope·w of a cohesive law, valid up to `end`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Branch {
    /// Opening at which the branch ends (m).
    pub end: f64,
    /// dt/dw on the branch (N/m²); k on the elastic branch, ≤ 0 after it.
    pub slope: f64,
    /// Traction at w = 0 of the branch's line (N/m).
    pub intercept: f64,
}

impl CohesiveLaw {
    /// The branches of the law for foundation stiffness k, in order; after the
    /// last one the bond is released (t = 0). Consecutive branches meet
    /// continuously at their common end.
    pub fn branches(&self, k: f64) -> Vec<Branch> {
        let elastic = |end: f64| Branch {
            end,
            slope: k,
            intercept: 0.0,
        };
        // The line through (w0, t0) and (w1, t1).
        let line = |w0: f64, t0: f64, w1: f64, t1: f64| {
            let slope = (t1 - t0) / (w1 - w0);
            Branch {
                end: w1,
                slope,
                intercept: t0 - slope * w0,
            }
        };
        match *self {
            CohesiveLaw::Brittle { threshold } => vec![elastic(threshold)],
            CohesiveLaw::Softening {
                peak_traction,
                final_opening,
            } => {
                let wp = peak_traction / k;
                vec![elastic(wp), line(wp, peak_traction, final_opening, 0.0)]
            }
            CohesiveLaw::Dugdale {
                traction,
                final_opening,
            } => {
                let wy = traction / k;
                vec![
                    elastic(wy),
                    Branch {
                        end: final_opening,
                        slope: 0.0,
                        intercept: traction,
                    },
                ]
            }
            CohesiveLaw::Bilinear {
                peak_traction,
                plateau_end,
                final_opening,
            } => {
                let wp = peak_traction / k;
                vec![
                    elastic(wp),
                    Branch {
                        end: plateau_end,
                        slope: 0.0,
                        intercept: peak_traction,
                    },
                    line(plateau_end, peak_traction, final_opening, 0.0),
                ]
            }
        }
    }

    /// Check the parameters against the foundation stiffness k.
    pub fn validate(&self, k: f64) -> Result<(), ConfigError> {
        let pos = |key: &str, v: f64| crate::checks::positive(&format!("beam.cohesive.{key}"), v);
        match *self {
            CohesiveLaw::Brittle { threshold } => pos("threshold", threshold)?,
            CohesiveLaw::Softening {
                peak_traction,
                final_opening,
            }
            | CohesiveLaw::Dugdale {
                traction: peak_traction,
                final_opening,
            } => {
                pos("peak_traction/traction", peak_traction)?;
                pos("final_opening", final_opening)?;
            }
            CohesiveLaw::Bilinear {
                peak_traction,
                plateau_end,
                final_opening,
            } => {
                pos("peak_traction", peak_traction)?;
                pos("plateau_end", plateau_end)?;
                pos("final_opening", final_opening)?;
                if plateau_end >= final_opening {
                    return Err(ConfigError::rule(
                        "beam.cohesive.plateau_end",
                        format!(
                            "beam.cohesive.plateau_end ({plateau_end}) must be below final_opening ({final_opening})"
                        ),
                    ));
                }
            }
        }
        let b = self.branches(k);
        if b.windows(2).any(|w| w[1].end <= w[0].end) {
            return Err(ConfigError::rule(
                "beam.cohesive",
                format!(
                    "beam.cohesive: the openings must increase along the law (elastic end = traction/k = {:e} m, then {:?})",
                    b[0].end,
                    b.iter().skip(1).map(|x| x.end).collect::<Vec<_>>()
                ),
            ));
        }
        Ok(())
    }
}

/// `[beam.load]`: uniform load q(t), ramped linearly from 0 to q_max.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BeamLoad {
    /// Final load per unit length (N/m), positive in the opening direction.
    #[serde(deserialize_with = "units::scalar::<_, units::si::ForcePerLength>")]
    pub q_max: f64,
    /// Ramp duration (s); 0 is a step load.
    #[serde(deserialize_with = "units::scalar::<_, units::si::Time>")]
    pub ramp_time: f64,
}

/// `[beam]`: the Euler–Bernoulli beam on a cohesive Winkler foundation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BeamConfig {
    /// Length L (m).
    #[serde(deserialize_with = "units::scalar::<_, units::si::Length>")]
    pub length: f64,
    /// Initial open crack [0, L₀] at the left end (m).
    #[serde(deserialize_with = "units::scalar::<_, units::si::Length>")]
    pub crack_length: f64,
    /// Bending stiffness EJ (N·m²).
    #[serde(
        rename = "EJ",
        deserialize_with = "units::scalar::<_, units::si::BendingStiffness>"
    )]
    pub ej: f64,
    /// Mass per unit length ρA (kg/m).
    #[serde(
        rename = "rho_A",
        deserialize_with = "units::scalar::<_, units::si::LineMass>"
    )]
    pub rho_a: f64,
    /// Foundation stiffness k (N/m² : force per length per opening).
    #[serde(deserialize_with = "units::scalar::<_, units::si::FoundationStiffness>")]
    pub foundation_stiffness: f64,
    /// Number of Hermite elements.
    pub elements: usize,
    /// The cohesive law of the bonds.
    pub cohesive: CohesiveLaw,
    /// The load.
    pub load: BeamLoad,
    /// GN22 β₁ (dynamic). Default 0.6.
    #[serde(default = "d_beta1")]
    pub beta1: f64,
    /// GN22 β₂ (dynamic). Default 0.605.
    #[serde(default = "d_beta2")]
    pub beta2: f64,
}

fn d_beta1() -> f64 {
    0.6
}
fn d_beta2() -> f64 {
    0.605
}

/// How time is treated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TimeMode {
    /// With inertia, GN22.
    Dynamic,
    /// No inertia; the load follows its ramp, a cascade at each load level.
    Quasistatic,
    /// No inertia; one solve at q_max with its cascade.
    Static,
}

/// `[time]` of a beam scenario.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeConfig {
    /// Dynamic, quasi-static or static.
    pub mode: TimeMode,
    /// Time step (s).
    #[serde(deserialize_with = "units::scalar::<_, units::si::Time>")]
    pub dt: f64,
    /// End time (s).
    #[serde(deserialize_with = "units::scalar::<_, units::si::Time>")]
    pub end: f64,
}

/// `[output]`: times at which v(x) profiles are written.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputConfig {
    /// Station times (s).
    #[serde(default, deserialize_with = "units::list::<_, units::si::Time>")]
    pub stations: Vec<f64>,
}

impl BeamConfig {
    /// Check every value; the message names the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let pos = |k: &str, v: f64| crate::checks::positive(&format!("beam.{k}"), v);
        pos("length", self.length)?;
        pos("EJ", self.ej)?;
        pos("rho_A", self.rho_a)?;
        pos("foundation_stiffness", self.foundation_stiffness)?;
        if !(self.crack_length.is_finite()
            && self.crack_length >= 0.0
            && self.crack_length < self.length)
        {
            return Err(ConfigError::rule(
                "beam.crack_length",
                format!(
                    "beam.crack_length must lie in [0, beam.length) (got {} with length {})",
                    self.crack_length, self.length
                ),
            ));
        }
        if !(2..=1_000_000).contains(&self.elements) {
            return Err(ConfigError::rule(
                "beam.elements",
                format!(
                    "beam.elements must be between 2 and 10⁶ (got {})",
                    self.elements
                ),
            ));
        }
        self.cohesive.validate(self.foundation_stiffness)?;
        // Positive in the opening direction; -0.0 or 0 would load nothing.
        pos("load.q_max", self.load.q_max)?;
        if !(self.load.ramp_time.is_finite()
            && self.load.ramp_time >= 0.0
            && self.load.ramp_time <= crate::checks::MAX_MAGNITUDE)
        {
            return Err(ConfigError::rule(
                "beam.load.ramp_time",
                format!(
                    "beam.load.ramp_time must be ≥ 0 (got {}); 0 is a step load",
                    self.load.ramp_time
                ),
            ));
        }
        crate::checks::gn22("beam", self.beta1, self.beta2)?;
        Ok(())
    }

    /// The load q at time t (ramp then hold).
    pub fn q(&self, t: f64) -> f64 {
        if self.load.ramp_time <= 0.0 {
            self.load.q_max
        } else {
            self.load.q_max * (t / self.load.ramp_time).clamp(0.0, 1.0)
        }
    }
}

impl TimeConfig {
    /// Check the values.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (k, v) in [("dt", self.dt), ("end", self.end)] {
            crate::checks::positive(&format!("time.{k}"), v)?;
        }
        if self.end < self.dt {
            return Err(ConfigError::rule(
                "time.end",
                format!("time.end ({}) must be ≥ time.dt ({})", self.end, self.dt),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every law is continuous: consecutive branches meet at their common
    /// end, the first is the elastic foundation through the origin, and the
    /// softening ones end at zero traction (to round-off).
    #[test]
    fn cohesive_laws_are_continuous_piecewise_affine() {
        let k = 1e6;
        let laws = [
            CohesiveLaw::Brittle { threshold: 1e-4 },
            CohesiveLaw::Softening {
                peak_traction: 50.0,
                final_opening: 4e-4,
            },
            CohesiveLaw::Dugdale {
                traction: 50.0,
                final_opening: 3e-4,
            },
            CohesiveLaw::Bilinear {
                peak_traction: 50.0,
                plateau_end: 2e-4,
                final_opening: 5e-4,
            },
        ];
        for law in laws {
            law.validate(k).unwrap();
            let b = law.branches(k);
            assert_eq!((b[0].slope, b[0].intercept), (k, 0.0));
            let t = |br: &Branch, w: f64| br.intercept + br.slope * w;
            for w in b.windows(2) {
                let (x, y) = (t(&w[0], w[0].end), t(&w[1], w[0].end));
                assert!((x - y).abs() <= 1e-9 * x.abs(), "{law:?}: {x} vs {y}");
            }
            if matches!(
                law,
                CohesiveLaw::Softening { .. } | CohesiveLaw::Bilinear { .. }
            ) {
                let last = b.last().unwrap();
                assert!(
                    t(last, last.end).abs() < 1e-9,
                    "{law:?} ends at {}",
                    t(last, last.end)
                );
            }
        }
        let bad = CohesiveLaw::Softening {
            peak_traction: 500.0,
            final_opening: 1e-4,
        };
        assert!(
            bad.validate(k)
                .unwrap_err()
                .to_string()
                .contains("must increase")
        );
    }
}
