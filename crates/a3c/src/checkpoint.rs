//! A3C checkpoints: one safetensors file holding the weights (and, for the MLP, the shared
//! optimiser's state), with our [`Meta`] as JSON in the header under `pbbot`; a JSON copy of
//! the metadata sits beside it for people. Written atomically: a crash leaves the previous
//! checkpoint intact.

use crate::conv::{self, ConvNet, PixelNet};
use crate::features::obs_len;
use crate::mlp::Mlp;
use crate::train::{Learner, TrainState};
use crate::{Config, Error, Network, ObsKind};
use burn::store::{ModuleSnapshot, SafetensorsStore};
use files::atomic_write;
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The format's name.
pub const FORMAT: &str = "pbbot-a3c";
/// The format's version.
pub const VERSION: u32 = 1;
/// Names the feature MLP's architecture.
pub const MLP_ARCHITECTURE: &str = "a3c-mlp-tanh2-policy2-value1-v1";

/// What a checkpoint says about itself.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Meta {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always [`VERSION`].
    pub version: u32,
    /// The observation the network reads.
    pub obs: ObsKind,
    /// The network's architecture name.
    pub architecture: String,
    /// Length of the encoded observation.
    pub input_len: usize,
    /// The hyper-parameters it was trained with.
    pub config: Config,
    /// Counters at the time of saving.
    pub state: TrainState,
    /// `git rev-parse HEAD` when written.
    pub git_revision: String,
}

/// A loaded checkpoint.
pub enum Loaded {
    /// A feature MLP.
    Features(Learner<Mlp>, Meta),
    /// A pixel CNN.
    Pixels(Box<Learner<PixelNet>>, Meta),
}

impl Loaded {
    /// Its metadata.
    pub fn meta(&self) -> &Meta {
        match self {
            Loaded::Features(_, m) | Loaded::Pixels(_, m) => m,
        }
    }
}

/// The JSON sidecar's path (`x.safetensors` → `x.json`).
pub fn sidecar_path(weights: &Path) -> PathBuf {
    weights.with_extension("json")
}

fn meta_for(obs: ObsKind, architecture: &str, config: &Config, state: &TrainState) -> Meta {
    Meta {
        format: FORMAT.into(),
        version: VERSION,
        obs,
        architecture: architecture.into(),
        input_len: obs_len(obs),
        config: config.clone(),
        state: state.clone(),
        git_revision: files::git_revision(),
    }
}

fn write(path: &Path, bytes: &[u8], meta: &Meta) -> Result<(), Error> {
    let failed = |error| Error::Write {
        path: path.display().to_string(),
        error,
    };
    atomic_write(path, bytes).map_err(failed)?;
    let pretty = serde_json::to_vec_pretty(meta).map_err(encode)?;
    atomic_write(&sidecar_path(path), &pretty).map_err(failed)
}

/// A checkpoint that cannot be encoded.
fn encode(e: impl std::fmt::Display) -> Error {
    Error::Model(format!("cannot encode the checkpoint: {e}"))
}

fn f32_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// Saves a feature learner (weights and optimiser state).
pub fn save_features(learner: &Learner<Mlp>, config: &Config, path: &Path) -> Result<(), Error> {
    let meta = meta_for(ObsKind::Features, MLP_ARCHITECTURE, config, &learner.state);
    let mut owned: Vec<(String, Vec<usize>, Vec<u8>)> = learner
        .net
        .layers()
        .into_iter()
        .map(|(n, shape, v)| (n.to_string(), shape, f32_bytes(v)))
        .collect();
    let (state, steps) = learner.optimizer.state();
    for (n, v) in state {
        owned.push((n.to_string(), vec![v.len()], f32_bytes(v)));
    }
    let views = owned
        .iter()
        .map(|(n, shape, bytes)| {
            TensorView::new(Dtype::F32, shape.clone(), bytes).map(|v| (n.clone(), v))
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(encode)?;
    let mut info = HashMap::new();
    info.insert(
        "pbbot".to_string(),
        serde_json::to_string(&meta).map_err(encode)?,
    );
    info.insert("optimizer.steps".to_string(), steps.to_string());
    let bytes = safetensors::serialize(views, Some(info)).map_err(encode)?;
    write(path, &bytes, &meta)
}

/// Saves a pixel learner's weights (burn's optimiser moments are not saved: a resumed run
/// restarts them).
pub fn save_pixels(learner: &Learner<PixelNet>, config: &Config, path: &Path) -> Result<(), Error> {
    let meta = meta_for(ObsKind::Pixels, conv::ARCHITECTURE, config, &learner.state);
    let json = serde_json::to_string(&meta).map_err(encode)?;
    let mut store = SafetensorsStore::from_bytes(None).metadata("pbbot", json);
    learner.net.module().save_into(&mut store).map_err(encode)?;
    let bytes = store.get_bytes().map_err(encode)?;
    write(path, &bytes, &meta)
}

/// The tensor `name` as f32s; its dtype and whole shape must be as expected (a transposed
/// matrix has the right size and the wrong meaning).
fn tensor_f32(st: &SafeTensors, name: &str, shape: &[usize]) -> Result<Vec<f32>, String> {
    let t = st
        .tensor(name)
        .map_err(|_| format!("tensor `{name}` is missing"))?;
    if t.dtype() != Dtype::F32 || t.shape() != shape {
        return Err(format!(
            "tensor `{name}` has dtype {:?} and shape {:?}, expected F32 {shape:?}",
            t.dtype(),
            t.shape()
        ));
    }
    Ok(t.data()
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect())
}

/// Loads a checkpoint written by [`save_features`] or [`save_pixels`], refusing other
/// formats, versions, architectures and shapes with a one-line reason.
pub fn load(path: &Path) -> Result<Loaded, Error> {
    let name = path.display().to_string();
    let bytes = files::read_bounded(path, files::MODEL_LIMIT).map_err(|error| Error::Read {
        path: name.clone(),
        error,
    })?;
    let corrupt = |reason: String| Error::Corrupt {
        path: name.clone(),
        reason,
    };
    let (_, header) = SafeTensors::read_metadata(&bytes).map_err(|e| corrupt(e.to_string()))?;
    let info = header.metadata().clone().unwrap_or_default();
    let raw = info
        .get("pbbot")
        .ok_or_else(|| corrupt("no pbbot metadata".into()))?;
    let meta: Meta = serde_json::from_str(raw).map_err(|e| corrupt(format!("metadata: {e}")))?;
    let mismatch = |reason: String| Error::Mismatch {
        path: name.clone(),
        reason,
    };
    if meta.format != FORMAT || meta.version != VERSION {
        return Err(mismatch(format!(
            "format {} v{} (expected {FORMAT} v{VERSION})",
            meta.format, meta.version
        )));
    }
    if meta.input_len != obs_len(meta.obs) {
        return Err(mismatch(format!(
            "input of {} values, {} observations have {}",
            meta.input_len,
            meta.obs.name(),
            obs_len(meta.obs)
        )));
    }
    meta.config
        .validate()
        .map_err(|e| corrupt(format!("settings: {e}")))?;
    match meta.obs {
        ObsKind::Features => {
            if meta.architecture != MLP_ARCHITECTURE {
                return Err(mismatch(format!("architecture `{}`", meta.architecture)));
            }
            let st = SafeTensors::deserialize(&bytes).map_err(|e| corrupt(e.to_string()))?;
            let template = Mlp::new(meta.input_len, meta.config.hidden, 0.5, 0);
            let mut params = Vec::with_capacity(template.params().len());
            for (layer, shape, _) in template.layers() {
                params.extend(tensor_f32(&st, layer, &shape).map_err(corrupt)?);
            }
            let net = Mlp::from_params(meta.input_len, meta.config.hidden, params)
                .map_err(|e| corrupt(e.to_string()))?;
            let mut optimizer = net.optimizer(&meta.config);
            let n = net.params().len();
            let square = tensor_f32(&st, "optimizer.square", &[n]).map_err(corrupt)?;
            let mean = match st.tensor("optimizer.mean") {
                Ok(_) => Some(tensor_f32(&st, "optimizer.mean", &[n]).map_err(corrupt)?),
                Err(_) => None,
            };
            let steps = info
                .get("optimizer.steps")
                .and_then(|s| s.parse().ok())
                .unwrap_or(0);
            if !optimizer.restore(square, mean, steps) {
                return Err(corrupt("optimizer state has the wrong size".into()));
            }
            let learner = Learner {
                net,
                optimizer,
                state: meta.state.clone(),
            };
            Ok(Loaded::Features(learner, meta))
        }
        ObsKind::Pixels => {
            if meta.architecture != conv::ARCHITECTURE {
                return Err(mismatch(format!("architecture `{}`", meta.architecture)));
            }
            let mut module = ConvNet::new(&PixelNet::device());
            let mut store = SafetensorsStore::from_bytes(Some(bytes))
                .validate(true)
                .allow_partial(false);
            let result = module
                .load_from(&mut store)
                .map_err(|e| corrupt(e.to_string().lines().next().unwrap_or("").to_string()))?;
            if !result.errors.is_empty() || !result.missing.is_empty() {
                return Err(mismatch(format!(
                    "{} tensors with the wrong shape, {} missing",
                    result.errors.len(),
                    result.missing.len()
                )));
            }
            let net = PixelNet::from_module(module);
            let learner = Learner {
                optimizer: net.optimizer(&meta.config),
                net,
                state: meta.state.clone(),
            };
            Ok(Loaded::Pixels(Box::new(learner), meta))
        }
    }
}
