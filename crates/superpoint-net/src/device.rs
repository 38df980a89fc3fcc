//! Run-time device choice: CUDA when available, else CPU, unless overridden.

use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};
use tch::Device;

/// `--device auto|cpu|cuda`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DeviceChoice {
    #[default]
    Auto,
    Cpu,
    Cuda,
}

impl std::str::FromStr for DeviceChoice {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "auto" => Ok(DeviceChoice::Auto),
            "cpu" => Ok(DeviceChoice::Cpu),
            "cuda" => Ok(DeviceChoice::Cuda),
            _ => bail!("unknown device {s:?} (expected auto, cpu or cuda)"),
        }
    }
}

impl DeviceChoice {
    /// The libtorch device: `Cuda` fails clearly when no CUDA device is visible.
    pub fn resolve(self) -> Result<Device> {
        match self {
            DeviceChoice::Auto => Ok(Device::cuda_if_available()),
            DeviceChoice::Cpu => Ok(Device::Cpu),
            DeviceChoice::Cuda if tch::Cuda::is_available() => Ok(Device::Cuda(0)),
            DeviceChoice::Cuda => bail!(
                "--device cuda: libtorch sees no CUDA device (is libtorch_cuda linked and a GPU visible?)"
            ),
        }
    }
}

/// Where and in which precision a network runs: `--device` and `--precision` together, what every
/// command and configuration that runs a network takes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ComputeChoice {
    pub device: DeviceChoice,
    pub precision: crate::PrecisionChoice,
}

/// A resolved [`ComputeChoice`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Compute {
    pub device: Device,
    pub precision: crate::Precision,
}

impl ComputeChoice {
    /// The device, then the precision on it (`auto` may print its one-line fp32 fallback note; an
    /// explicit bf16 without native support is an error).
    pub fn resolve(self) -> Result<Compute> {
        let device = self.device.resolve()?;
        Ok(Compute { device, precision: self.precision.resolve(device)? })
    }
}

impl Compute {
    /// fp32 on the CPU: the reference every other choice is compared with.
    pub fn cpu_fp32() -> Compute {
        Compute { device: Device::Cpu, precision: crate::Precision::Fp32 }
    }
}

/// Keeps `libtorch_cuda` linked (see build.rs): returns the address of one of its C symbols, or 0
/// when libtorch was built without CUDA. Never calls it.
pub(crate) fn cuda_link_anchor() -> usize {
    #[cfg(torch_cuda)]
    {
        #[link(name = "torch_cuda")]
        extern "C" {
            fn aoti_torch_create_cuda_guard();
        }
        std::hint::black_box(aoti_torch_create_cuda_guard as *const () as usize)
    }
    #[cfg(not(torch_cuda))]
    0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_and_resolve() {
        assert_eq!("cpu".parse::<DeviceChoice>().unwrap().resolve().unwrap(), Device::Cpu);
        assert!("gpu".parse::<DeviceChoice>().is_err());
        let auto = DeviceChoice::Auto.resolve().unwrap();
        assert_eq!(auto.is_cuda(), tch::Cuda::is_available());
    }
}
