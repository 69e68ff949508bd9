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
        let (conv1, conv2, conv3, fc1) = trunk_layers(device);
        PriorNet {
            conv1,
            conv2,
            conv3,
            fc1,
            fc2: LinearConfig::new(TRUNK_WIDTH, actions).init(device),
            relu: Relu::new(),
        }
    }

    /// α for a batch of stacks `[batch, 4, 80, 80]` with values in [0, 1].
    pub fn forward(&self, x: Tensor<4>) -> Tensor<2> {
        let x = trunk_forward([&self.conv1, &self.conv2, &self.conv3], &self.fc1, x);
        softplus(self.fc2.forward(x), 1.0).add_scalar(ALPHA_FLOOR)
    }
}

/// Width of the trunk's output (the fc 512 layer).
pub const TRUNK_WIDTH: usize = 512;

/// The paper's trunk, freshly initialised: conv 32@8×8/4, conv 64@4×4/2, conv 64@2×2/1,
/// fc 512. Shared with A3C's pixel network so both baselines see φ(s) through the same layers.
pub fn trunk_layers(device: &Device) -> (Conv2d, Conv2d, Conv2d, Linear) {
    (
        Conv2dConfig::new([4, 32], [8, 8])
            .with_stride([4, 4])
            .init(device),
        Conv2dConfig::new([32, 64], [4, 4])
            .with_stride([2, 2])
            .init(device),
        Conv2dConfig::new([64, 64], [2, 2]).init(device),
        LinearConfig::new(64 * FEATURE_SIDE * FEATURE_SIDE, TRUNK_WIDTH).init(device),
    )
}

/// The trunk's forward pass, ReLU after every layer: `[batch, 4, 80, 80]` → `[batch, 512]`.
pub fn trunk_forward(convs: [&Conv2d; 3], fc: &Linear, x: Tensor<4>) -> Tensor<2> {
    let relu = Relu::new();
    let x = convs
        .iter()
        .fold(x, |x, conv| relu.forward(conv.forward(x)));
    relu.forward(fc.forward(x.flatten(1, 3)))
}

/// Bytes of stacked frames (4·80·80 each) → the network's input tensor.
pub fn input_tensor(stacks: &[u8], batch: usize, device: &Device) -> Tensor<4> {
    let values: Vec<f32> = stacks.iter().map(|&b| f32::from(b) / 255.0).collect();
    Tensor::from_data(TensorData::new(values, [batch, 4, 80, 80]), device)
}
