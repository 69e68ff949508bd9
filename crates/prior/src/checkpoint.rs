//! Checkpoints: one safetensors file whose header metadata describes the model (architecture,
//! preprocessing, Δ, data hash, training settings, git revision), plus a JSON copy of that
//! metadata beside it for people. The safetensors file is written atomically and is the only
//! thing the loader trusts, so a crash can never pair new weights with stale settings.

use crate::dataset::PREPROCESSING;
use crate::model::{ARCHITECTURE, PriorNet};
use burn::prelude::*;
use burn::store::{ModuleSnapshot, SafetensorsStore};
use files::atomic_write;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The checkpoint format's name.
pub const FORMAT: &str = "pbbot-prior";
/// The checkpoint format's version.
pub const VERSION: u32 = 1;

/// Reads a loss that JSON stores as `null` when it is NaN (no held-out set), so every
/// checkpoint this program writes loads.
fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// What a checkpoint says about itself.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Meta {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always [`VERSION`].
    pub version: u32,
    /// [`ARCHITECTURE`] of the network that wrote it.
    pub architecture: String,
    /// The input preprocessing ([`PREPROCESSING`]).
    pub preprocessing: String,
    /// Number of actions (outputs).
    pub actions: usize,
    /// Δ used for the targets.
    pub delta: usize,
    /// Hash of the training dataset.
    pub data_hash: String,
    /// The training settings, as JSON.
    pub training: serde_json::Value,
    /// Epochs completed.
    pub epochs_done: usize,
    /// Mean training loss of the last epoch.
    pub train_loss: f64,
    /// Held-out loss after the last epoch.
    /// (NaN, written as `null`, when training held nothing out.)
    #[serde(deserialize_with = "nan_if_null")]
    pub heldout_loss: f64,
    /// `git rev-parse HEAD` when it was written (or "unknown").
    pub git_revision: String,
}

/// Why a checkpoint could not be loaded or saved.
#[derive(Debug, Error)]
pub enum CheckpointError {
    /// I/O failure.
    #[error("cannot access model file {path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        message: String,
    },
    /// Not a safetensors file, truncated, or without our metadata.
    #[error("model file {path} is corrupt or not a pbbot prior: {message}")]
    Corrupt {
        /// The file.
        path: String,
        /// Details.
        message: String,
    },
    /// A pbbot prior, but not one this build can use.
    #[error("model file {path} does not match this build: {message}")]
    Mismatch {
        /// The file.
        path: String,
        /// Details.
        message: String,
    },
}

/// The JSON sidecar's path for a weights file (`x.safetensors` → `x.json`).
pub fn sidecar_path(weights: &Path) -> PathBuf {
    weights.with_extension("json")
}

/// Saves `net` and `meta` to `path` (atomically) and the sidecar beside it.
pub fn save(net: &PriorNet, meta: &Meta, path: &Path) -> Result<(), CheckpointError> {
    let name = path.display().to_string();
    let io = |e: String| CheckpointError::Io {
        path: name.clone(),
        message: e,
    };
    let meta_json = serde_json::to_string(meta).map_err(|e| io(e.to_string()))?;
    let mut store = SafetensorsStore::from_bytes(None).metadata("pbbot", meta_json);
    net.save_into(&mut store).map_err(|e| io(e.to_string()))?;
    let bytes = store.get_bytes().map_err(|e| io(e.to_string()))?;
    atomic_write(path, &bytes).map_err(|e| io(e.to_string()))?;
    let pretty = serde_json::to_vec_pretty(meta).map_err(|e| io(e.to_string()))?;
    atomic_write(&sidecar_path(path), &pretty).map_err(|e| io(e.to_string()))
}

/// Reads the metadata from a safetensors header without loading the weights.
pub fn read_meta(bytes: &[u8], name: &str) -> Result<Meta, CheckpointError> {
    let corrupt = |message: String| CheckpointError::Corrupt {
        path: name.to_string(),
        message,
    };
    if bytes.len() < 8 {
        return Err(corrupt("shorter than a safetensors header".into()));
    }
    let len = u64::from_le_bytes(bytes[..8].try_into().expect("8 bytes")) as usize;
    let header = bytes
        .get(8..8usize.saturating_add(len))
        .ok_or_else(|| corrupt("header length exceeds the file".into()))?;
    let header: serde_json::Value =
        serde_json::from_slice(header).map_err(|e| corrupt(format!("header: {e}")))?;
    let raw = header
        .get("__metadata__")
        .and_then(|m| m.get("pbbot"))
        .and_then(|v| v.as_str())
        .ok_or_else(|| corrupt("no pbbot metadata in the header".into()))?;
    serde_json::from_str(raw).map_err(|e| corrupt(format!("metadata: {e}")))
}

/// Loads a checkpoint onto `device`, refusing files of another format, version,
/// architecture, preprocessing or shape.
pub fn load(path: &Path, device: &Device) -> Result<(PriorNet, Meta), CheckpointError> {
    let name = path.display().to_string();
    let bytes = files::read_bounded(path, files::MODEL_LIMIT).map_err(|e| CheckpointError::Io {
        path: name.clone(),
        message: e.to_string(),
    })?;
    let meta = read_meta(&bytes, &name)?;
    let mismatch = |message: String| CheckpointError::Mismatch {
        path: name.clone(),
        message,
    };
    if meta.format != FORMAT || meta.version != VERSION {
        return Err(mismatch(format!(
            "format {} v{} (expected {FORMAT} v{VERSION})",
            meta.format, meta.version
        )));
    }
    if meta.architecture != ARCHITECTURE {
        return Err(mismatch(format!("architecture `{}`", meta.architecture)));
    }
    if meta.preprocessing != PREPROCESSING {
        return Err(mismatch(format!(
            "preprocessing `{}`, this build uses `{PREPROCESSING}`",
            meta.preprocessing
        )));
    }
    if meta.actions != flappy::Action::COUNT {
        return Err(mismatch(format!(
            "{} actions, the game has {}",
            meta.actions,
            flappy::Action::COUNT
        )));
    }
    let mut net = PriorNet::new(meta.actions, device);
    let mut store = SafetensorsStore::from_bytes(Some(bytes))
        .validate(true)
        .allow_partial(false);
    let result = net
        .load_from(&mut store)
        .map_err(|e| CheckpointError::Corrupt {
            path: name.clone(),
            message: e.to_string().lines().next().unwrap_or("").to_string(),
        })?;
    if !result.errors.is_empty() || !result.missing.is_empty() {
        return Err(mismatch(format!(
            "{} tensors with the wrong shape, {} missing",
            result.errors.len(),
            result.missing.len()
        )));
    }
    Ok((net, meta))
}
