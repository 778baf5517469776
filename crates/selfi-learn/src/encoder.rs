//! The image encoder `g_phi` (SPEC S5, paper appendix "Details of network
//! structure").
//!
//! Input: the current frame, the 6 past frames (2 s at 3 Hz) and the goal
//! image, channel-concatenated to `48 x H x H` (8 images x 6 channels, each
//! image the front + back halves as in [`selfi_core::CameraFrame`]). Pixel
//! values are `f32` in `[0, 1]`: the `u8 → f32` scaling (`/ 255`) happens
//! **outside** the encoder, in [`images_to_input`] (and in the data loaders),
//! so the encoder itself is a pure function of float images.
//!
//! Eight conv layers, each followed by batch norm and leaky ReLU, down to a
//! `C x 1 x 1` map that is flattened into the feature (`C = 512` in the paper
//! preset). The layer layout is data ([`ConvLayerConfig`]), chosen per
//! preset (see [`crate::presets`]).

use burn::module::Module;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{BatchNorm, PaddingConfig2d};
use burn::tensor::activation::leaky_relu;
use burn::tensor::{Device, Tensor, TensorData};
use serde::{Deserialize, Serialize};

use crate::batch_norm_settings::{batch_norm, batch_norm_setters, validate_batch_norm};
use crate::learn_error::LearnError;

/// Number of conv layers of the encoder (fixed by the paper).
pub const ENCODER_LAYERS: usize = 8;

/// Number of images stacked in the input: current + 6 past + goal.
pub const STACKED_IMAGES: usize = 8;

/// Input channels: 8 images x 6 channels.
pub const INPUT_CHANNELS: usize = STACKED_IMAGES * selfi_core::CameraFrame::CHANNELS;

/// One conv layer of the encoder (square kernel, symmetric zero padding).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConvLayerConfig {
    /// Output channels.
    pub out_channels: usize,
    /// Kernel size `k` (a `k x k` kernel).
    pub kernel: usize,
    /// Stride (both axes).
    pub stride: usize,
    /// Zero padding on every side (pixels).
    pub padding: usize,
}

impl ConvLayerConfig {
    /// A layer with `out_channels` outputs, `kernel x kernel`, stride and padding.
    pub const fn new(out_channels: usize, kernel: usize, stride: usize, padding: usize) -> Self {
        Self {
            out_channels,
            kernel,
            stride,
            padding,
        }
    }

    /// 3x3, stride 1, padding 1 (keeps the size).
    pub const fn same3x3(out_channels: usize) -> Self {
        Self::new(out_channels, 3, 1, 1)
    }

    /// 4x4, stride 2, padding 1 (halves an even size).
    pub const fn down4x4(out_channels: usize) -> Self {
        Self::new(out_channels, 4, 2, 1)
    }

    /// 1x1, stride 1, no padding (a per-pixel linear map).
    pub const fn pointwise(out_channels: usize) -> Self {
        Self::new(out_channels, 1, 1, 0)
    }

    /// Output size for an input of `size x size` (`None` if the kernel does not fit).
    pub fn output_size(&self, size: usize) -> Option<usize> {
        let padded = size + 2 * self.padding;
        if self.stride == 0 || padded < self.kernel {
            return None;
        }
        Some((padded - self.kernel) / self.stride + 1)
    }
}

/// Configuration of the [`Encoder`].
///
/// Defaults ([`EncoderConfig::default`]) are the paper's released SACSoN
/// layout at `H = 128`: `3x3 48→64`, then seven `4x4` stride-2 convs
/// `64-128-256-512-512-512-512-512`, leaky-ReLU slope 0.2, batch-norm
/// momentum 0.1 and epsilon 1e-5.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EncoderConfig {
    /// Image size `H` (input is `48 x H x H`). Default 128.
    pub input_size: usize,
    /// Input channels. Default 48 ([`INPUT_CHANNELS`]).
    pub in_channels: usize,
    /// The eight conv layers, input to output. The last one must produce a
    /// `C x 1 x 1` map; `C` is the feature dimension.
    pub layers: Vec<ConvLayerConfig>,
    /// Negative slope of the leaky ReLU after every layer. Default 0.2.
    pub leaky_relu_slope: f64,
    /// Batch-norm running-statistics momentum. Default 0.1.
    pub batch_norm_momentum: f64,
    /// Batch-norm epsilon. Default 1e-5.
    pub batch_norm_epsilon: f64,
}

impl Default for EncoderConfig {
    fn default() -> Self {
        let mut layers = vec![ConvLayerConfig::same3x3(64)];
        for c in [128, 256, 512, 512, 512, 512, 512] {
            layers.push(ConvLayerConfig::down4x4(c));
        }
        Self {
            input_size: 128,
            in_channels: INPUT_CHANNELS,
            layers,
            leaky_relu_slope: 0.2,
            batch_norm_momentum: 0.1,
            batch_norm_epsilon: 1e-5,
        }
    }
}

impl EncoderConfig {
    /// An encoder for `input_size x input_size` images with these eight layers;
    /// other fields take their defaults.
    pub fn new(input_size: usize, layers: Vec<ConvLayerConfig>) -> Self {
        Self {
            input_size,
            layers,
            ..Self::default()
        }
    }

    /// Sets the input channel count.
    pub fn with_in_channels(mut self, in_channels: usize) -> Self {
        self.in_channels = in_channels;
        self
    }

    /// Sets the leaky-ReLU negative slope.
    pub fn with_leaky_relu_slope(mut self, slope: f64) -> Self {
        self.leaky_relu_slope = slope;
        self
    }

    batch_norm_setters!();

    /// The feature dimension (output channels of the last layer; 0 if none).
    pub fn feature_dim(&self) -> usize {
        self.layers.last().map_or(0, |l| l.out_channels)
    }

    /// Spatial size after each layer.
    ///
    /// # Errors
    ///
    /// [`LearnError::InvalidConfig`] if a kernel does not fit its input.
    pub fn spatial_sizes(&self) -> Result<Vec<usize>, LearnError> {
        let mut size = self.input_size;
        let mut sizes = Vec::with_capacity(self.layers.len());
        for (i, layer) in self.layers.iter().enumerate() {
            size = layer.output_size(size).ok_or_else(|| {
                LearnError::InvalidConfig(format!(
                    "encoder layer {i}: a {k}x{k} kernel (padding {p}, stride {s}) does not fit a {size}x{size} input",
                    k = layer.kernel,
                    p = layer.padding,
                    s = layer.stride,
                ))
            })?;
            sizes.push(size);
        }
        Ok(sizes)
    }

    /// Checks the layer count, sizes and hyperparameters.
    ///
    /// # Errors
    ///
    /// [`LearnError::InvalidConfig`] naming the offending field.
    pub fn validate(&self) -> Result<(), LearnError> {
        let bad = |m: String| Err(LearnError::InvalidConfig(m));
        if self.layers.len() != ENCODER_LAYERS {
            return bad(format!(
                "encoder.layers: {} layers, the encoder has exactly {ENCODER_LAYERS}",
                self.layers.len()
            ));
        }
        if self.input_size == 0 || self.in_channels == 0 {
            return bad("encoder.input_size and encoder.in_channels must be positive".into());
        }
        if let Some(i) = self
            .layers
            .iter()
            .position(|l| l.out_channels == 0 || l.kernel == 0 || l.stride == 0)
        {
            return bad(format!(
                "encoder.layers[{i}]: channels, kernel and stride must be positive"
            ));
        }
        let sizes = self.spatial_sizes()?;
        if sizes.last() != Some(&1) {
            return bad(format!(
                "encoder.layers: the last layer outputs {s}x{s}, it must be 1x1 for H = {h} (sizes {sizes:?})",
                s = sizes.last().copied().unwrap_or(0),
                h = self.input_size,
            ));
        }
        if !(self.leaky_relu_slope.is_finite() && self.leaky_relu_slope >= 0.0) {
            return bad("encoder.leaky_relu_slope must be finite and >= 0".into());
        }
        validate_batch_norm("encoder", self.batch_norm_momentum, self.batch_norm_epsilon)
    }

    /// Multiply-accumulate operations of one forward pass for one sample
    /// (convolutions only; batch norm and activations are `O(activations)`).
    /// FLOPs are `2 x` this.
    pub fn macs_per_sample(&self) -> u64 {
        let mut size = self.input_size;
        let mut c_in = self.in_channels;
        let mut macs = 0u64;
        for layer in &self.layers {
            let Some(out) = layer.output_size(size) else {
                return macs;
            };
            macs += (out * out * layer.out_channels * c_in * layer.kernel * layer.kernel) as u64;
            size = out;
            c_in = layer.out_channels;
        }
        macs
    }

    /// Number of parameters (conv weights + biases + batch-norm gamma/beta).
    pub fn num_params(&self) -> usize {
        let mut c_in = self.in_channels;
        let mut n = 0;
        for layer in &self.layers {
            n += layer.out_channels * c_in * layer.kernel * layer.kernel + layer.out_channels;
            n += 2 * layer.out_channels;
            c_in = layer.out_channels;
        }
        n
    }

    /// Builds the encoder on `device` (panics on an invalid config; call
    /// [`EncoderConfig::validate`] first for an error).
    pub fn init(&self, device: &Device) -> Encoder {
        if let Err(e) = self.validate() {
            panic!("{e}");
        }
        let mut c_in = self.in_channels;
        let mut blocks = Vec::with_capacity(ENCODER_LAYERS);
        for layer in &self.layers {
            let conv = Conv2dConfig::new([c_in, layer.out_channels], [layer.kernel; 2])
                .with_stride([layer.stride; 2])
                .with_padding(PaddingConfig2d::Explicit(
                    layer.padding,
                    layer.padding,
                    layer.padding,
                    layer.padding,
                ))
                .init(device);
            let bn = batch_norm(
                layer.out_channels,
                self.batch_norm_momentum,
                self.batch_norm_epsilon,
                device,
            );
            blocks.push((conv, bn));
            c_in = layer.out_channels;
        }
        let mut it = blocks.into_iter();
        let mut next = || it.next().expect("eight blocks");
        let (conv0, bn0) = next();
        let (conv1, bn1) = next();
        let (conv2, bn2) = next();
        let (conv3, bn3) = next();
        let (conv4, bn4) = next();
        let (conv5, bn5) = next();
        let (conv6, bn6) = next();
        let (conv7, bn7) = next();
        Encoder {
            conv0,
            bn0,
            conv1,
            bn1,
            conv2,
            bn2,
            conv3,
            bn3,
            conv4,
            bn4,
            conv5,
            bn5,
            conv6,
            bn6,
            conv7,
            bn7,
            input_size: self.input_size,
            in_channels: self.in_channels,
            feature_dim: self.feature_dim(),
            leaky_relu_slope: self.leaky_relu_slope,
        }
    }
}

/// The encoder `g_phi`: eight `conv → batch norm → leaky ReLU` blocks.
///
/// Field names are the checkpoint tensor names (`encoder.conv0.weight`,
/// `encoder.bn0.gamma`, `encoder.bn0.running_mean`, ...).
#[derive(Module, Debug)]
pub struct Encoder {
    /// Layer 0 convolution.
    pub conv0: Conv2d,
    /// Layer 0 batch norm.
    pub bn0: BatchNorm,
    /// Layer 1 convolution.
    pub conv1: Conv2d,
    /// Layer 1 batch norm.
    pub bn1: BatchNorm,
    /// Layer 2 convolution.
    pub conv2: Conv2d,
    /// Layer 2 batch norm.
    pub bn2: BatchNorm,
    /// Layer 3 convolution.
    pub conv3: Conv2d,
    /// Layer 3 batch norm.
    pub bn3: BatchNorm,
    /// Layer 4 convolution.
    pub conv4: Conv2d,
    /// Layer 4 batch norm.
    pub bn4: BatchNorm,
    /// Layer 5 convolution.
    pub conv5: Conv2d,
    /// Layer 5 batch norm.
    pub bn5: BatchNorm,
    /// Layer 6 convolution.
    pub conv6: Conv2d,
    /// Layer 6 batch norm.
    pub bn6: BatchNorm,
    /// Layer 7 convolution.
    pub conv7: Conv2d,
    /// Layer 7 batch norm.
    pub bn7: BatchNorm,
    /// Image size `H`.
    pub input_size: usize,
    /// Input channels (48).
    pub in_channels: usize,
    /// Output feature dimension.
    pub feature_dim: usize,
    /// Leaky-ReLU negative slope.
    pub leaky_relu_slope: f64,
}

impl Encoder {
    /// Encodes a batch of stacked images.
    ///
    /// Batch norm uses batch statistics (and updates its running statistics)
    /// when the input lives on an autodiff device and the module is in
    /// training mode; otherwise (e.g. after `.valid()`) it uses the running
    /// statistics.
    ///
    /// # Shapes
    ///
    /// - `images`: `[batch, 48, H, H]`, `f32` in `[0, 1]`
    /// - output: `[batch, feature_dim]`
    pub fn forward(&self, images: Tensor<4>) -> Tensor<2> {
        let [batch, channels, height, width] = images.dims();
        debug_assert_eq!(
            (channels, height, width),
            (self.in_channels, self.input_size, self.input_size),
            "encoder input must be [batch, {}, {h}, {h}]",
            self.in_channels,
            h = self.input_size
        );
        let blocks = [
            (&self.conv0, &self.bn0),
            (&self.conv1, &self.bn1),
            (&self.conv2, &self.bn2),
            (&self.conv3, &self.bn3),
            (&self.conv4, &self.bn4),
            (&self.conv5, &self.bn5),
            (&self.conv6, &self.bn6),
            (&self.conv7, &self.bn7),
        ];
        let mut x = images;
        for (conv, bn) in blocks {
            x = leaky_relu(bn.forward(conv.forward(x)), self.leaky_relu_slope);
        }
        let [_, c, h, w] = x.dims();
        debug_assert_eq!((c, h, w), (self.feature_dim, 1, 1));
        x.reshape([batch, self.feature_dim])
    }
}

/// Converts stacked `u8` images to the encoder's float input (`/ 255`).
///
/// `pixels` holds `batch` samples, each `48 x H x H` bytes in `[c][row][col]`
/// order (the [`selfi_core::CameraFrame`] layout, 8 frames one after the other).
///
/// # Shapes
///
/// - output: `[batch, 48, H, H]`, `f32` in `[0, 1]`
///
/// # Errors
///
/// [`LearnError::InvalidObservation`] if `pixels.len() != batch * 48 * H * H`.
pub fn images_to_input(
    pixels: &[u8],
    batch: usize,
    size: usize,
    device: &Device,
) -> Result<Tensor<4>, LearnError> {
    let expected = batch * INPUT_CHANNELS * size * size;
    if pixels.len() != expected {
        return Err(LearnError::InvalidObservation(format!(
            "{} bytes for {batch} stacked images of 48x{size}x{size} (expected {expected})",
            pixels.len()
        )));
    }
    let values: Vec<f32> = pixels.iter().map(|&p| f32::from(p) / 255.0).collect();
    Ok(Tensor::from_data(
        TensorData::new(values, [batch, INPUT_CHANNELS, size, size]),
        device,
    ))
}
