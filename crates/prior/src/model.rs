//! The paper's network (after Mnih et al. 2015): 4×80×80 → conv 32@8×8/4 → ReLU → conv
//! 64@4×4/2 → ReLU → conv 64@2×2/1 → ReLU → fc 512 → ReLU → fc #actions → softplus + floor,
//! so every output is a valid Dirichlet parameter.

use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{Linear, LinearConfig, Relu};
use burn::prelude::*;
use burn::tensor::activation::softplus;

/// The smallest α the network can output (keeps the Dirichlet proper).
pub const ALPHA_FLOOR: f64 = 0.01;
/// Names the architecture in checkpoints; bump when the layers change.
pub const ARCHITECTURE: &str = "mnih2015-conv32x8s4-conv64x4s2-conv64x2s1-fc512-softplus-v1";
/// Spatial size after the three convolutions (80 → 19 → 8 → 7).
const FEATURE_SIDE: usize = 7;

/// The CNN that maps φ(s) to α.
#[derive(Module, Debug)]
pub struct PriorNet {
    conv1: Conv2d,
    conv2: Conv2d,
    conv3: Conv2d,
    fc1: Linear,
    fc2: Linear,
    relu: Relu,
}

impl PriorNet {
    /// A freshly initialised network for `actions` outputs on `device`.
    pub fn new(actions: usize, device: &Device) -> PriorNet {
        PriorNet {
            conv1: Conv2dConfig::new([4, 32], [8, 8])
                .with_stride([4, 4])
                .init(device),
            conv2: Conv2dConfig::new([32, 64], [4, 4])
                .with_stride([2, 2])
                .init(device),
            conv3: Conv2dConfig::new([64, 64], [2, 2]).init(device),
            fc1: LinearConfig::new(64 * FEATURE_SIDE * FEATURE_SIDE, 512).init(device),
            fc2: LinearConfig::new(512, actions).init(device),
            relu: Relu::new(),
        }
    }

    /// α for a batch of stacks `[batch, 4, 80, 80]` with values in [0, 1].
    pub fn forward(&self, x: Tensor<4>) -> Tensor<2> {
        let x = self.relu.forward(self.conv1.forward(x));
        let x = self.relu.forward(self.conv2.forward(x));
        let x = self.relu.forward(self.conv3.forward(x));
        let x = x.flatten(1, 3);
        let x = self.relu.forward(self.fc1.forward(x));
        softplus(self.fc2.forward(x), 1.0).add_scalar(ALPHA_FLOOR)
    }
}

/// Bytes of stacked frames (4·80·80 each) → the network's input tensor.
pub fn input_tensor(stacks: &[u8], batch: usize, device: &Device) -> Tensor<4> {
    let values: Vec<f32> = stacks.iter().map(|&b| f32::from(b) / 255.0).collect();
    Tensor::from_data(TensorData::new(values, [batch, 4, 80, 80]), device)
}
