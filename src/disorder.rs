//! Threshold distributions: the quenched or annealed disorder of rupturable elements.
//!
//! Shared by every solver (fiber bundle, lattice). Samples are drawn by
//! inverse transform from one uniform variate each, so the stream of
//! thresholds is a documented function of the random stream.

use crate::kernel::ConfigError;
use rand::RngExt;
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

/// Check a model's initial thresholds: `expected` of them, each finite and ≥ 0.
pub fn check_thresholds(
    thresholds: &[f64],
    expected: usize,
    elements: &'static str,
) -> Result<(), crate::kernel::HandlerError> {
    if thresholds.len() != expected {
        return Err(crate::kernel::HandlerError::Disorder {
            expected,
            got: thresholds.len(),
            elements,
        });
    }
    match thresholds
        .iter()
        .position(|x| !(x.is_finite() && *x >= 0.0))
    {
        Some(i) => Err(crate::kernel::HandlerError::Element {
            element: i as crate::kernel::ElementId,
            what: crate::kernel::ElementFault::BadThreshold(thresholds[i]),
        }),
        None => Ok(()),
    }
}

/// Distribution of element thresholds (`threshold = { distribution = … }`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "distribution", rename_all = "lowercase", deny_unknown_fields)]
pub enum ThresholdDistribution {
    /// Uniform on [min, max).
    Uniform {
        /// Lower bound (≥ 0).
        min: f64,
        /// Upper bound (> min).
        max: f64,
    },
    /// Weibull with CDF P(x) = 1 − exp(−(x/scale)^shape).
    Weibull {
        /// Shape (Weibull modulus) > 0.
        shape: f64,
        /// Scale > 0.
        scale: f64,
    },
}

impl Default for ThresholdDistribution {
    fn default() -> Self {
        ThresholdDistribution::Uniform { min: 0.0, max: 1.0 }
    }
}

impl ThresholdDistribution {
    /// Check the parameters; `key` names the scenario key in the message.
    pub fn validate(&self, key: &str) -> Result<(), ConfigError> {
        let finite = |name: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(ConfigError::NotFinite {
                    key: format!("{key}.{name}"),
                    value: v,
                })
            }
        };
        match *self {
            ThresholdDistribution::Uniform { min, max } => {
                finite("min", min)?;
                finite("max", max)?;
                if min < 0.0 {
                    return Err(ConfigError::rule(
                        format!("{key}.min"),
                        format!("{key}.min must be ≥ 0 (got {min})"),
                    ));
                }
                if max <= min {
                    return Err(ConfigError::rule(
                        format!("{key}.max"),
                        format!(
                            "{key}.max must be greater than {key}.min (got min = {min}, max = {max})"
                        ),
                    ));
                }
                Ok(())
            }
            ThresholdDistribution::Weibull { shape, scale } => {
                finite("shape", shape)?;
                finite("scale", scale)?;
                if shape <= 0.0 {
                    return Err(ConfigError::rule(
                        format!("{key}.shape"),
                        format!("{key}.shape must be > 0 (got {shape})"),
                    ));
                }
                if scale <= 0.0 {
                    return Err(ConfigError::rule(
                        format!("{key}.scale"),
                        format!("{key}.scale must be > 0 (got {scale})"),
                    ));
                }
                Ok(())
            }
        }
    }

    /// Inverse CDF at u ∈ [0, 1).
    pub fn quantile(&self, u: f64) -> f64 {
        match *self {
            ThresholdDistribution::Uniform { min, max } => min + (max - min) * u,
            ThresholdDistribution::Weibull { shape, scale } => {
                scale * (-(-u).ln_1p()).powf(1.0 / shape)
            }
        }
    }

    /// Draw one threshold (one uniform variate from `rng`).
    pub fn sample(&self, rng: &mut Pcg64) -> f64 {
        self.quantile(rng.random::<f64>())
    }

    /// Cumulative distribution P(x).
    pub fn cdf(&self, x: f64) -> f64 {
        match *self {
            ThresholdDistribution::Uniform { min, max } => {
                ((x - min) / (max - min)).clamp(0.0, 1.0)
            }
            ThresholdDistribution::Weibull { shape, scale } => {
                if x <= 0.0 {
                    0.0
                } else {
                    -(-(x / scale).powf(shape)).exp_m1()
                }
            }
        }
    }

    /// Probability density p(x).
    pub fn pdf(&self, x: f64) -> f64 {
        match *self {
            ThresholdDistribution::Uniform { min, max } => {
                if (min..max).contains(&x) {
                    1.0 / (max - min)
                } else {
                    0.0
                }
            }
            ThresholdDistribution::Weibull { shape, scale } => {
                if x <= 0.0 {
                    0.0
                } else {
                    let z = x / scale;
                    shape / scale * z.powf(shape - 1.0) * (-z.powf(shape)).exp()
                }
            }
        }
    }

    /// Largest value the distribution can produce (∞ for Weibull).
    pub fn upper(&self) -> f64 {
        match *self {
            ThresholdDistribution::Uniform { max, .. } => max,
            ThresholdDistribution::Weibull { .. } => f64::INFINITY,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantile_inverts_cdf() {
        let ds = [
            ThresholdDistribution::Uniform { min: 0.2, max: 1.7 },
            ThresholdDistribution::Weibull {
                shape: 2.0,
                scale: 1.5,
            },
        ];
        for d in ds {
            for k in 1..100 {
                let u = f64::from(k) / 100.0;
                assert!((d.cdf(d.quantile(u)) - u).abs() < 1e-12, "{d:?} at {u}");
            }
        }
    }

    #[test]
    fn validation_names_the_key() {
        let e = ThresholdDistribution::Uniform { min: 1.0, max: 0.5 }
            .validate("fiber_bundle.threshold")
            .unwrap_err()
            .to_string();
        assert!(e.contains("fiber_bundle.threshold.max"), "{e}");
        let e = ThresholdDistribution::Weibull {
            shape: f64::NAN,
            scale: 1.0,
        }
        .validate("t")
        .unwrap_err();
        assert_eq!(e.key(), "t.shape");
        let e = e.to_string();
        assert!(e.contains("t.shape must be finite"), "{e}");
    }
}
