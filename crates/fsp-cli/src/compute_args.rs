//! `--device` and `--precision`: where and in which precision a network runs, for every command
//! that runs one (`docs/precision.md`).

use clap::Args;
use pipeline::{ComputeChoice, DeviceChoice, PrecisionChoice};

#[derive(Args, Clone, Copy, Debug)]
pub struct ComputeArgs {
    /// Device for the network: auto (CUDA when available, else CPU), cpu or cuda.
    #[arg(long, default_value = "auto")]
    pub device: DeviceChoice,
    /// Numeric precision of the network: auto (bf16 on a CPU with AMX-BF16 or AVX512-BF16 and on a
    /// bf16-capable GPU, else fp32), fp32, or bf16 (an error where the hardware lacks it).
    /// Default: auto (for `train`: the configuration's `precision` fields, themselves auto by default).
    #[arg(long)]
    pub precision: Option<PrecisionChoice>,
}

impl ComputeArgs {
    /// The choice, with `auto` for an unset `--precision`.
    pub fn choice(&self) -> ComputeChoice {
        ComputeChoice { device: self.device, precision: self.precision.unwrap_or_default() }
    }
}
