//! How SELFI-rs names compute devices and backends.
//!
//! burn 0.22 dispatches at run time: every tensor and module lives on a
//! [`Device`], and the backend (CPU "Flex", CUDA, wgpu) is a property of that
//! device, not a type parameter. Modules in this crate therefore take
//! `&Device` in `init` and carry no backend generic.
//!
//! - **CPU (default)**: [`DeviceKind::Cpu`] → `Device::flex()`, burn's
//!   pure-Rust CPU backend with SIMD kernels. Always compiled.
//! - **CUDA**: [`DeviceKind::Cuda`] → `Device::cuda(index)`, only with the
//!   crate feature `cuda` (forwards to `burn/cuda`).
//! - **wgpu**: [`DeviceKind::Wgpu`] → `Device::wgpu(DeviceKind::DefaultDevice)`,
//!   only with the crate feature `wgpu` (forwards to `burn/wgpu`).
//!
//! Training vs inference is a second property of the device:
//! [`DeviceKind::training_device`] returns the device with autodiff enabled
//! (`device.autodiff()`); modules initialised there record gradients and their
//! batch-norm layers use batch statistics (train mode). [`DeviceKind::inference_device`]
//! returns the plain device; batch norm there uses its running statistics
//! (eval mode). A trained module is turned into an inference module with
//! `module.valid()` (see [`burn::module::Module::valid`]).
//!
//! Names accepted by [`DeviceKind::from_str`]: `cpu`, `cuda`, `cuda:N`, `wgpu`.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::learn_error::LearnError;

/// A burn device (runtime-dispatched backend + autodiff association).
pub use burn::tensor::Device;
/// A burn tensor of rank `D` (float by default).
pub use burn::tensor::Tensor;
/// Host-side tensor data (shape + bytes + dtype).
pub use burn::tensor::TensorData;

/// Which compute backend to run on.
///
/// Default: [`DeviceKind::Cpu`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DeviceKind {
    /// burn's pure-Rust CPU backend (Flex). Always available.
    #[default]
    Cpu,
    /// CUDA GPU at this index (crate feature `cuda`).
    Cuda(usize),
    /// The default wgpu adapter (crate feature `wgpu`).
    Wgpu,
}

impl DeviceKind {
    /// Whether this build of the crate can create this device.
    pub fn is_available(self) -> bool {
        match self {
            DeviceKind::Cpu => true,
            DeviceKind::Cuda(_) => cfg!(feature = "cuda"),
            DeviceKind::Wgpu => cfg!(feature = "wgpu"),
        }
    }

    /// The plain (inference) device: no autodiff, batch norm in eval mode.
    ///
    /// # Errors
    ///
    /// [`LearnError::BackendUnavailable`] when the backend's crate feature is
    /// not compiled in.
    pub fn inference_device(self) -> Result<Device, LearnError> {
        match self {
            DeviceKind::Cpu => Ok(Device::flex()),
            #[cfg(feature = "cuda")]
            DeviceKind::Cuda(index) => Ok(Device::cuda(index)),
            #[cfg(feature = "wgpu")]
            DeviceKind::Wgpu => Ok(Device::wgpu(burn::tensor::DeviceKind::DefaultDevice)),
            #[allow(unreachable_patterns)]
            other => Err(LearnError::BackendUnavailable {
                requested: other.to_string(),
                feature: other.feature_name(),
            }),
        }
    }

    /// The training device: autodiff enabled, batch norm in train mode for
    /// modules whose training flag is on.
    ///
    /// # Errors
    ///
    /// As [`DeviceKind::inference_device`].
    pub fn training_device(self) -> Result<Device, LearnError> {
        Ok(self.inference_device()?.autodiff())
    }

    /// The cargo feature of `selfi-learn` that enables this backend
    /// (`""` for the always-available CPU backend).
    pub fn feature_name(self) -> &'static str {
        match self {
            DeviceKind::Cpu => "",
            DeviceKind::Cuda(_) => "cuda",
            DeviceKind::Wgpu => "wgpu",
        }
    }
}

impl fmt::Display for DeviceKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DeviceKind::Cpu => write!(f, "cpu"),
            DeviceKind::Cuda(index) => write!(f, "cuda:{index}"),
            DeviceKind::Wgpu => write!(f, "wgpu"),
        }
    }
}

impl FromStr for DeviceKind {
    type Err = LearnError;

    /// Parses `cpu`, `cuda` (= `cuda:0`), `cuda:N` or `wgpu` (case-insensitive).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let lower = s.trim().to_ascii_lowercase();
        match lower.as_str() {
            "cpu" | "flex" => Ok(DeviceKind::Cpu),
            "cuda" | "gpu" => Ok(DeviceKind::Cuda(0)),
            "wgpu" => Ok(DeviceKind::Wgpu),
            other => match other.strip_prefix("cuda:").map(str::parse::<usize>) {
                Some(Ok(index)) => Ok(DeviceKind::Cuda(index)),
                _ => Err(LearnError::UnknownDevice(s.to_string())),
            },
        }
    }
}

/// The default CPU inference device (`Device::flex()`).
pub fn cpu_device() -> Device {
    Device::flex()
}

/// The default CPU training device (`Device::flex().autodiff()`).
pub fn cpu_training_device() -> Device {
    Device::flex().autodiff()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_device_names() {
        assert_eq!("cpu".parse::<DeviceKind>().unwrap(), DeviceKind::Cpu);
        assert_eq!("CUDA".parse::<DeviceKind>().unwrap(), DeviceKind::Cuda(0));
        assert_eq!("cuda:2".parse::<DeviceKind>().unwrap(), DeviceKind::Cuda(2));
        assert_eq!("wgpu".parse::<DeviceKind>().unwrap(), DeviceKind::Wgpu);
        assert!("tpu".parse::<DeviceKind>().is_err());
        assert_eq!(DeviceKind::Cuda(1).to_string(), "cuda:1");
    }

    #[test]
    fn cpu_devices_differ_only_in_autodiff() {
        assert!(!DeviceKind::Cpu.inference_device().unwrap().is_autodiff());
        assert!(DeviceKind::Cpu.training_device().unwrap().is_autodiff());
        assert!(cpu_training_device().is_autodiff());
        assert!(!cpu_device().is_autodiff());
    }

    #[cfg(not(feature = "cuda"))]
    #[test]
    fn missing_backend_is_an_error_naming_the_feature() {
        let err = DeviceKind::Cuda(0).inference_device().unwrap_err();
        assert!(err.to_string().contains("cuda"), "{err}");
    }
}
