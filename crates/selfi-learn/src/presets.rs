//! Architecture presets: the paper's layout at `H = 128`, a narrower CPU
//! layout at `H = 64`, and a tiny layout at `H = 16` for tests.
//!
//! Every preset keeps the paper's structure (eight conv layers with batch norm
//! and leaky ReLU; actor `feature ‖ a_prev ‖ r_r → h0 → h1 → 2T`; critics with
//! five FC layers); only image size and widths change. See
//! `docs/benchmarks.md` ("Learning") for the measurements behind the CPU preset.
//!
//! | preset | H | encoder layers (out channels; `s` = 3x3 stride 1, `d` = 4x4 stride 2, `p` = 1x1) | feature | actor hidden | critic hidden | params (enc + actor) | encoder GFLOP/sample |
//! |---|---|---|---|---|---|---|---|
//! | `paper` | 128 | s64 d128 d256 d512 d512 d512 d512 d512 | 512 | 128, 64 | 256, 256, 128, 64 | 19.6 M | 4.84 |
//! | `cpu` | 64 | s16 d16 d32 d64 d128 d256 d256 p256 | 256 | 128, 64 | 256, 256, 128, 64 | 1.87 M | 0.084 |
//! | `tiny` | 16 | s8 d16 d32 d32 d64 p64 p64 p32 | 32 | 32, 16 | 32, 32, 16, 16 | 0.08 M | 0.0025 |
//!
//! Measured on the 2-core development machine, one thread: `cpu` inference
//! at batch 1 takes 5 ms and a batch-32 forward + backward 0.37 s; `paper`
//! inference takes 0.1 s (docs/benchmarks.md).

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::actor::{ActorConfig, ActorOutput};
use crate::critic::CriticConfig;
use crate::encoder::{ConvLayerConfig, EncoderConfig};
use crate::learn_error::LearnError;

/// A named architecture (image size + widths).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NetworkPreset {
    /// `H = 16`, a few thousand parameters: unit tests.
    Tiny,
    /// `H = 64`, sized so pre-training fits in two hours on two CPU cores.
    #[default]
    Cpu,
    /// `H = 128`, the released SACSoN layout (about 5 GFLOP per sample).
    Paper,
}

impl NetworkPreset {
    /// All presets, smallest first.
    pub const ALL: [NetworkPreset; 3] = [
        NetworkPreset::Tiny,
        NetworkPreset::Cpu,
        NetworkPreset::Paper,
    ];

    /// Name used on the command line and in checkpoints.
    pub fn name(self) -> &'static str {
        match self {
            NetworkPreset::Tiny => "tiny",
            NetworkPreset::Cpu => "cpu",
            NetworkPreset::Paper => "paper",
        }
    }

    /// Image size `H` (the camera frames must be rendered at this size).
    pub fn input_size(self) -> usize {
        match self {
            NetworkPreset::Tiny => 16,
            NetworkPreset::Cpu => 64,
            NetworkPreset::Paper => 128,
        }
    }

    /// The encoder layout.
    pub fn encoder(self) -> EncoderConfig {
        use ConvLayerConfig as L;
        match self {
            NetworkPreset::Tiny => EncoderConfig::new(
                16,
                vec![
                    L::same3x3(8),
                    L::down4x4(16),
                    L::down4x4(32),
                    L::down4x4(32),
                    L::down4x4(64),
                    L::pointwise(64),
                    L::pointwise(64),
                    L::pointwise(32),
                ],
            ),
            NetworkPreset::Cpu => EncoderConfig::new(
                64,
                vec![
                    L::same3x3(16),
                    L::down4x4(16),
                    L::down4x4(32),
                    L::down4x4(64),
                    L::down4x4(128),
                    L::down4x4(256),
                    L::down4x4(256),
                    L::pointwise(256),
                ],
            ),
            NetworkPreset::Paper => EncoderConfig::default(),
        }
    }

    /// The actor for this preset and output kind.
    pub fn actor(self, output: ActorOutput) -> ActorConfig {
        let config = ActorConfig::new(self.encoder().feature_dim(), output);
        match self {
            NetworkPreset::Tiny => config.with_hidden([32, 16]),
            NetworkPreset::Cpu | NetworkPreset::Paper => config,
        }
    }

    /// One critic for this preset and action kind.
    pub fn critic(self, action: ActorOutput) -> CriticConfig {
        let config = CriticConfig::new(self.encoder().feature_dim(), action);
        match self {
            NetworkPreset::Tiny => config.with_hidden([32, 32, 16, 16]),
            NetworkPreset::Cpu | NetworkPreset::Paper => config,
        }
    }
}

impl fmt::Display for NetworkPreset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for NetworkPreset {
    type Err = LearnError;

    /// Parses `tiny`, `cpu` or `paper`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        NetworkPreset::ALL
            .into_iter()
            .find(|p| p.name() == s.trim())
            .ok_or_else(|| {
                LearnError::InvalidConfig(format!(
                    "unknown network preset `{s}` (expected tiny, cpu or paper)"
                ))
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_is_valid_and_ends_at_one_pixel() {
        for preset in NetworkPreset::ALL {
            let enc = preset.encoder();
            enc.validate().unwrap();
            assert_eq!(enc.input_size, preset.input_size());
            assert_eq!(enc.spatial_sizes().unwrap().last(), Some(&1));
            preset.actor(ActorOutput::Sequence).validate().unwrap();
            preset.critic(ActorOutput::Single).validate().unwrap();
            assert_eq!(preset.name().parse::<NetworkPreset>().unwrap(), preset);
        }
    }

    #[test]
    fn cpu_and_tiny_presets_cost_as_documented() {
        let cpu = NetworkPreset::Cpu.encoder();
        assert_eq!(cpu.spatial_sizes().unwrap(), [64, 32, 16, 8, 4, 2, 1, 1]);
        assert_eq!(cpu.num_params(), 1_824_512);
        let gflop = 2.0 * cpu.macs_per_sample() as f64 / 1e9;
        assert!((0.083..0.085).contains(&gflop), "{gflop}");
        assert_eq!(
            NetworkPreset::Cpu.actor(ActorOutput::Sequence).num_params(),
            42_960
        );
        let tiny = NetworkPreset::Tiny.encoder();
        assert_eq!(tiny.spatial_sizes().unwrap(), [16, 8, 4, 2, 1, 1, 1, 1]);
        assert_eq!(tiny.feature_dim(), 32);
    }

    #[test]
    fn paper_preset_is_the_released_layout() {
        let enc = NetworkPreset::Paper.encoder();
        let widths: Vec<usize> = enc.layers.iter().map(|l| l.out_channels).collect();
        assert_eq!(widths, [64, 128, 256, 512, 512, 512, 512, 512]);
        assert_eq!(enc.spatial_sizes().unwrap(), [128, 64, 32, 16, 8, 4, 2, 1]);
        assert_eq!(enc.feature_dim(), 512);
        // ~5 GFLOP per sample (2 x MACs).
        let gflop = 2.0 * enc.macs_per_sample() as f64 / 1e9;
        assert!((4.5..5.5).contains(&gflop), "{gflop}");
    }
}
