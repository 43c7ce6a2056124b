//! Checkpoints: the full state of a run after a tick, carried by the log as
//! a [`Checkpoint`] frame, so that `run --resume` and `replay --avalanche`
//! re-simulate only from the nearest checkpoint instead of from tick 0.
//!
//! # Contract
//!
//! * A checkpoint after tick n holds the scheduler's state
//!   ([`SchedulerState`]: totals, last load, the rupture stream) and the
//!   handler's ([`HandlerState`]: versioned bytes the handler alone encodes
//!   and decodes, [`Handler::save_state`](super::Handler::save_state)). The
//!   kernel only carries those bytes; it knows nothing of what they mean.
//! * Between ticks the cascade queue is empty and no drive tick is queued
//!   (contract 1), so the scheduler's state is complete without them.
//! * A simulation rebuilt from the log's header and disorder and given a
//!   checkpoint continues **bit for bit** as the run that wrote it: every
//!   later frame comes out byte-identical (tested per solver).
//! * A handler that cannot use a checkpoint (another model, another state
//!   version) says so with a [`StateError`]; it never guesses.

use rand_pcg::Pcg64;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// Largest handler state accepted (the log's frame limit bounds it anyway).
const STATE_LIMIT: usize = super::log::MAX_FRAME_LEN;

fn config() -> impl bincode::config::Config {
    bincode::config::standard().with_limit::<STATE_LIMIT>()
}

/// The scheduler's state between two ticks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SchedulerState {
    /// Ticks processed (the checkpoint follows this tick's frame).
    pub ticks: u64,
    /// Ticks with at least one rupture so far.
    pub avalanches: u64,
    /// Rupture events so far.
    pub events: u64,
    /// The load of the last tick (the extremal drive never unloads below it).
    pub last_load: f64,
    /// Number of observables the handler declared, once read.
    pub observable_count: Option<u64>,
    /// The `Rupture` stream, where the next redrawn threshold comes from.
    pub rupture_rng: Pcg64,
}

/// A handler's state as saved into a checkpoint: its model, the version of
/// its state layout and the bincode bytes of that layout.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HandlerState {
    /// The model that wrote it (`fiber_bundle`, `lattice`, …).
    pub model: String,
    /// Version of the model's state layout.
    pub version: u32,
    /// The encoded state.
    pub bytes: Vec<u8>,
}

impl HandlerState {
    /// Encode `state` as version `version` of `model`'s layout.
    pub fn encode<T: Serialize>(model: &str, version: u32, state: &T) -> Result<Self, StateError> {
        let bytes =
            bincode::serde::encode_to_vec(state, config()).map_err(|e| StateError::Encode {
                model: model.to_string(),
                what: e.to_string(),
            })?;
        Ok(Self {
            model: model.to_string(),
            version,
            bytes,
        })
    }

    /// Decode the state, which must be version `version` of `model`'s layout.
    pub fn decode<T: DeserializeOwned>(&self, model: &str, version: u32) -> Result<T, StateError> {
        if self.model != model {
            return Err(StateError::Model {
                model: model.to_string(),
                found: self.model.clone(),
            });
        }
        if self.version != version {
            return Err(StateError::Version {
                model: model.to_string(),
                found: self.version,
                supported: version,
            });
        }
        let (state, used): (T, usize) = bincode::serde::decode_from_slice(&self.bytes, config())
            .map_err(|e| StateError::Decode {
                model: model.to_string(),
                what: e.to_string(),
            })?;
        if used != self.bytes.len() {
            return Err(StateError::Decode {
                model: model.to_string(),
                what: format!("{} trailing bytes", self.bytes.len() - used),
            });
        }
        Ok(state)
    }
}

/// The full state of a run after a tick: the payload of a checkpoint frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// The scheduler.
    pub scheduler: SchedulerState,
    /// The handler.
    pub handler: HandlerState,
}

impl Checkpoint {
    /// The tick after which the checkpoint was taken.
    pub fn tick(&self) -> u64 {
        self.scheduler.ticks
    }
}

/// A handler state that cannot be saved or used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StateError {
    /// The model writes no checkpoints.
    #[error("the {model} model has no checkpoints (set output.checkpoint_every = 0)")]
    Unsupported {
        /// The model.
        model: String,
    },
    /// A checkpoint of another model.
    #[error("a checkpoint of the {found} model cannot restore the {model} model")]
    Model {
        /// The model asked to restore.
        model: String,
        /// The model that wrote the checkpoint.
        found: String,
    },
    /// A state layout this build does not read.
    #[error(
        "the {model} checkpoint has state version {found}; this build of rupture reads version {supported} (resume with the rupture that wrote it, or from tick 0 by removing its checkpoint frames)"
    )]
    Version {
        /// The model.
        model: String,
        /// The version found.
        found: u32,
        /// The version this build reads.
        supported: u32,
    },
    /// The state could not be encoded.
    #[error("cannot encode the {model} checkpoint: {what}")]
    Encode {
        /// The model.
        model: String,
        /// What failed.
        what: String,
    },
    /// The bytes are not a state of this layout.
    #[error("the {model} checkpoint is undecodable: {what}")]
    Decode {
        /// The model.
        model: String,
        /// What failed.
        what: String,
    },
    /// A state that does not fit the model built from the log's scenario.
    #[error("the {model} checkpoint does not fit the model: {what}")]
    Mismatch {
        /// The model.
        model: String,
        /// What does not fit.
        what: String,
    },
}

impl StateError {
    /// A [`StateError::Mismatch`] of `model`.
    pub fn mismatch(model: &str, what: impl Into<String>) -> Self {
        StateError::Mismatch {
            model: model.to_string(),
            what: what.into(),
        }
    }
}
