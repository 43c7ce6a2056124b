//! Value checks shared by the sections of a scenario.
//!
//! Contract: every check returns `Err` with a message that names the key
//! (its full path, e.g. `lattice.beta1`), the value and the valid range; none
//! panics. Positive keys reject zero, `-0.0`, NaN, ±∞ and magnitudes outside
//! [[`MIN_MAGNITUDE`], [`MAX_MAGNITUDE`]] (their products in the assembly
//! would underflow or overflow f64).

use crate::kernel::ConfigError;
/// Smallest magnitude a positive dimensional key may take.
pub const MIN_MAGNITUDE: f64 = 1e-100;
/// Largest magnitude any numeric key may take.
pub const MAX_MAGNITUDE: f64 = 1e100;
/// Largest GN22 β₁ accepted.
pub const MAX_BETA1: f64 = 1.0;
/// Largest GN22 β₂ accepted.
pub const MAX_BETA2: f64 = 2.0;

/// `v` is a finite number > 0 (not `-0.0`) within [`MIN_MAGNITUDE`, `MAX_MAGNITUDE`].
pub fn positive(key: &str, v: f64) -> Result<(), ConfigError> {
    if !(v.is_finite() && v > 0.0) {
        return Err(ConfigError::NotPositive {
            key: key.into(),
            value: v,
        });
    }
    if !(MIN_MAGNITUDE..=MAX_MAGNITUDE).contains(&v) {
        return Err(ConfigError::Magnitude {
            key: key.into(),
            value: v,
            low: MIN_MAGNITUDE,
            high: MAX_MAGNITUDE,
        });
    }
    Ok(())
}

/// `v` is finite with |v| ≤ [`MAX_MAGNITUDE`].
pub fn finite(key: &str, v: f64) -> Result<(), ConfigError> {
    if !v.is_finite() {
        return Err(ConfigError::NotFinite {
            key: key.into(),
            value: v,
        });
    }
    if v.abs() > MAX_MAGNITUDE {
        return Err(ConfigError::Magnitude {
            key: key.into(),
            value: v,
            low: -MAX_MAGNITUDE,
            high: MAX_MAGNITUDE,
        });
    }
    Ok(())
}

/// GN22 parameters of `section`: ½ ≤ β₁ ≤ [`MAX_BETA1`], β₁ ≤ β₂ ≤ [`MAX_BETA2`]
/// (unconditional stability needs β₂ ≥ β₁ ≥ ½; beyond the upper bounds the
/// scheme's numerical damping and period error swamp the dynamics).
pub fn gn22(section: &str, beta1: f64, beta2: f64) -> Result<(), ConfigError> {
    if !(beta1.is_finite() && (0.5..=MAX_BETA1).contains(&beta1)) {
        return Err(ConfigError::rule(
            format!("{section}.beta1"),
            format!(
                "{section}.beta1 must lie in [0.5, {MAX_BETA1}] (got {beta1}): GN22 is unconditionally stable for beta2 ≥ beta1 ≥ 0.5; default 0.6"
            ),
        ));
    }
    if !(beta2.is_finite() && beta2 >= beta1 && beta2 <= MAX_BETA2) {
        return Err(ConfigError::rule(
            format!("{section}.beta2"),
            format!(
                "{section}.beta2 must lie in [beta1 = {beta1}, {MAX_BETA2}] (got {beta2}): GN22 is unconditionally stable for beta2 ≥ beta1 ≥ 0.5; optimal dissipation at beta2 = (beta1 + 0.5)²/2 = {}",
                (beta1 + 0.5).powi(2) / 2.0
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_name_the_key_and_the_range() {
        assert!(positive("a.b", 1.0).is_ok());
        for v in [0.0, -0.0, -1.0, f64::NAN, f64::INFINITY] {
            let e = positive("a.b", v).unwrap_err().to_string();
            assert!(e.contains("a.b must be a finite number > 0"), "{e}");
        }
        assert!(
            positive("a.b", 1e-300)
                .unwrap_err()
                .to_string()
                .contains("outside [1e-100")
        );
        assert!(
            finite("a.b", -1e300)
                .unwrap_err()
                .to_string()
                .contains("a.b = -1e300")
        );
        assert!(gn22("beam", 0.6, 0.605).is_ok());
        assert!(gn22("beam", 0.5, 0.5).is_ok());
        for (b1, b2, key) in [
            (f64::INFINITY, 0.6, "beam.beta1"),
            (-1.0, 0.6, "beam.beta1"),
            (0.6, 1e300, "beam.beta2"),
            (0.6, 0.55, "beam.beta2"),
            (0.6, f64::NAN, "beam.beta2"),
        ] {
            let e = gn22("beam", b1, b2).unwrap_err();
            assert_eq!(e.key(), key);
            let e = e.to_string();
            assert!(e.starts_with(key) && e.contains("must lie in"), "{e}");
        }
    }
}
