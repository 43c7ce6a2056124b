//! A configuration value that is not valid: the error every `validate` of a
//! scenario section returns (the kernel's `[drive]`, each solver's section,
//! the shared value checks of `crate::checks`).
//!
//! Contract: every variant names the key by its full path (`lattice.beta1`,
//! `drive.dt`, `cohesive.mesh.x.growth`), so a caller can point at it; the
//! message says what the value was and what would be valid. The scenario
//! layer adds where the scenario came from (file, built-in, `--set`).

/// A configuration value that is not valid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// A key that must be a finite number > 0.
    #[error("{key} must be a finite number > 0 (got {value})")]
    NotPositive {
        /// The key.
        key: String,
        /// Its value.
        value: f64,
    },
    /// A key that must be finite.
    #[error("{key} must be finite (got {value})")]
    NotFinite {
        /// The key.
        key: String,
        /// Its value.
        value: f64,
    },
    /// A magnitude outside what the model's f64 arithmetic can carry.
    #[error(
        "{key} = {value:e} is outside [{low:e}, {high:e}], the range the model's arithmetic can carry"
    )]
    Magnitude {
        /// The key.
        key: String,
        /// Its value.
        value: f64,
        /// Smallest value accepted.
        low: f64,
        /// Largest value accepted.
        high: f64,
    },
    /// A section the scenario needs but does not have.
    #[error("{needed_by} needs a [{section}] section{what}")]
    MissingSection {
        /// The section.
        section: &'static str,
        /// Who needs it (`scenario.solver = "beam"`, `the scenario`).
        needed_by: String,
        /// What it holds, for the message (may be empty).
        what: &'static str,
    },
    /// Any other rule on a key: a range, a choice, or its consistency with
    /// other keys (the message states the rule and the value).
    #[error("{message}")]
    Rule {
        /// The key the rule is about.
        key: String,
        /// The rule and the value, naming the key.
        message: String,
    },
}

impl ConfigError {
    /// A rule on `key`; `message` names the key, the value and what would be valid.
    pub fn rule(key: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Rule {
            key: key.into(),
            message: message.into(),
        }
    }

    /// The key (or section) the error is about.
    pub fn key(&self) -> &str {
        match self {
            Self::NotPositive { key, .. }
            | Self::NotFinite { key, .. }
            | Self::Magnitude { key, .. }
            | Self::Rule { key, .. } => key,
            Self::MissingSection { section, .. } => section,
        }
    }
}
