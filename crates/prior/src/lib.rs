//! PB-CNN: the learned sampling prior.
//!
//! * [`dataset`]: recordings of play and the paper's (φ(s), α) pairs, α being the action
//!   counts over the next Δ frames, crashes left out.
//! * [`model`]: the paper's CNN, whose softplus outputs are Dirichlet parameters.
//! * [`train`]: MSE training (SGD as in the paper, or Adam) with a held-out split.
//! * [`checkpoint`]: safetensors weights plus a JSON sidecar, written atomically and checked
//!   on load.
//! * [`CnnPrior`]: the trained network as the planner's [`planner::agent::Prior`].

// Library code reports errors; the few `expect`s left state an invariant in their message.
#![cfg_attr(not(test), deny(clippy::unwrap_used))]

pub mod checkpoint;
pub mod dataset;
pub mod figure2;
pub mod model;
pub mod train;

use burn::prelude::*;
use flappy::Observation;
use flappy::render::{FRAME_LEN, FrameStack, STACK};
use planner::agent::Prior;
use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, synced, then
/// renamed over the target, so a crash never leaves a half-written file.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    let name = path
        .file_name()
        .ok_or_else(|| std::io::Error::other("not a file path"))?;
    let prefix = format!(".{}.", name.to_string_lossy());
    remove_stale_temporaries(dir, &prefix);
    let tmp = dir.join(format!("{prefix}{}.tmp", std::process::id()));
    let written = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if written.is_err() {
        // A full disk must not stay full of our half-written copy.
        let _ = std::fs::remove_file(&tmp);
    }
    written
}

/// Removes `.NAME.PID.tmp` files that `atomic_write` left for this target when a process was
/// killed mid-write, unless that process is still running (it may be writing now).
fn remove_stale_temporaries(dir: &Path, prefix: &str) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let file = entry.file_name();
        let Some(pid) = file
            .to_str()
            .and_then(|f| f.strip_prefix(prefix))
            .and_then(|rest| rest.strip_suffix(".tmp"))
            .and_then(|pid| pid.parse::<u32>().ok())
        else {
            continue;
        };
        let alive = Path::new(&format!("/proc/{pid}")).exists();
        if pid == std::process::id() || !alive {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// The CNN as a planner prior: α ← CNN(φ(s)) each decision, batch of one.
#[derive(Clone, Debug)]
pub struct CnnPrior {
    net: model::PriorNet,
    device: Device,
    input: Vec<u8>,
}

impl CnnPrior {
    /// Loads a checkpoint (see [`checkpoint::load`]).
    pub fn load(path: &Path) -> Result<CnnPrior, checkpoint::CheckpointError> {
        let device = Device::flex();
        let (net, _meta) = checkpoint::load(path, &device)?;
        Ok(CnnPrior::from_net(net, device))
    }

    /// A freshly initialised (untrained) network on the CPU, e.g. for benchmarks.
    pub fn untrained() -> CnnPrior {
        let device = Device::flex();
        CnnPrior::from_net(model::PriorNet::new(flappy::Action::COUNT, &device), device)
    }

    /// Wraps a network already on `device`.
    pub fn from_net(net: model::PriorNet, device: Device) -> CnnPrior {
        CnnPrior {
            net,
            device,
            input: vec![0; STACK * FRAME_LEN],
        }
    }

    /// α for one stack of frames.
    pub fn alpha_of(&mut self, frames: &FrameStack) -> Vec<f32> {
        frames.write_to(&mut self.input);
        let x = model::input_tensor(&self.input, 1, &self.device);
        self.net
            .forward(x)
            .into_data()
            .try_to_vec::<f32>()
            .unwrap_or_default()
    }
}

impl Prior for CnnPrior {
    fn name(&self) -> String {
        "cnn".into()
    }
    fn needs_frames(&self) -> bool {
        true
    }
    fn alpha(&mut self, _obs: &Observation, frames: Option<&FrameStack>, alpha: &mut [f64]) {
        match frames {
            Some(f) => {
                let out = self.alpha_of(f);
                for (a, v) in alpha.iter_mut().zip(out) {
                    // The floor keeps α valid even if the weights produce a non-finite value.
                    *a = if v.is_finite() {
                        f64::from(v).max(model::ALPHA_FLOOR)
                    } else {
                        1.0
                    };
                }
            }
            None => alpha.fill(1.0),
        }
    }
}
