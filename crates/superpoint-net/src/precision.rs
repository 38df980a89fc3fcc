//! Numeric precision of the network: fp32, or bfloat16 where the hardware runs it natively.
//!
//! - [`PrecisionChoice`] is what a user asks for (`--precision auto|fp32|bf16`, the `precision`
//!   field of training configs); [`PrecisionChoice::resolve`] turns it into the [`Precision`] a run
//!   uses on a device.
//! - `auto` = bf16 on a CPU that reports AMX-BF16 or AVX512-BF16 (oneDNN then runs its bf16
//!   convolution kernels, 3–4× the fp32 speed on AMX), and on a CUDA device that runs a bf16
//!   convolution; fp32 everywhere else, with one line on stderr saying why.
//! - An explicit `bf16` where the CPU lacks both instruction sets is an error, never a silent
//!   fallback (emulated bf16 is slower than fp32 and no more accurate).
//! - The environment variable [`NO_BF16_ENV`] makes the CPU look as if it had no bf16 support (to
//!   test the fallback on any machine).
//!
//! What runs in bf16 (see [`crate::model`] and [`crate::infer`]): the convolutions, ReLUs, max-pools
//! and the activations between them, with channels-last memory — except the first convolution
//! (it reads the image) and the detector's logits convolution, which stay fp32
//! ([`Precision::for_layer`]). Batch-norm statistics and affine
//! parameters, the softmax of the detector head, depth-to-space, NMS inputs, descriptor
//! normalisation, every loss, the master weights and Adam's state stay fp32; the heads' outputs are
//! cast back to fp32, so callers always receive fp32 tensors.

use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};
use std::sync::OnceLock;
use tch::{Device, Kind, Tensor};

/// Set to `1` to make the CPU look as if it lacked AMX-BF16 and AVX512-BF16.
pub const NO_BF16_ENV: &str = "FSP_CPU_NO_BF16";

/// The precision a network computes in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    #[default]
    Fp32,
    /// Convolutions and activations in bfloat16 (8-bit mantissa), everything else fp32.
    Bf16,
}

impl Precision {
    /// `"fp32"` or `"bf16"`, as in reports and run directories.
    pub fn as_str(self) -> &'static str {
        match self {
            Precision::Fp32 => "fp32",
            Precision::Bf16 => "bf16",
        }
    }

    /// The tensor kind of the convolutions and activations.
    pub fn kind(self) -> Kind {
        match self {
            Precision::Fp32 => Kind::Float,
            Precision::Bf16 => Kind::BFloat16,
        }
    }

    /// The precision layer `spec` computes in when the network computes in `self`. Two small
    /// layers always run in fp32 (their input is cast up), together about 1 % of the network's
    /// multiply-adds:
    /// - the first convolution (1 → 64 channels), which reads the image: its 3×3 filters are edge
    ///   detectors whose taps cancel most of the intensity, so the 0.2 % rounding of bf16 grey
    ///   levels becomes a large relative error of weak edges (measured: in bf16 it alone moves a
    ///   few per cent of the top-300 keypoints of a textured photograph);
    /// - the detector's 1×1 logits convolution: logits of 10–20 would be rounded to steps of
    ///   0.06–0.125 before the softmax, enough to reorder close keypoint scores.
    pub fn for_layer(self, spec: &crate::arch::LayerSpec) -> Precision {
        let reads_image = spec.part == crate::arch::Part::Encoder && spec.cin == 1;
        let logits = spec.part == crate::arch::Part::Detector && !spec.relu;
        if reads_image || logits {
            Precision::Fp32
        } else {
            self
        }
    }

    /// `t` in this precision's compute kind (a no-op when it already is); strides are kept, so
    /// channels-last stays channels-last.
    pub fn cast(self, t: &Tensor) -> Tensor {
        let k = self.kind();
        if t.kind() == k {
            t.shallow_clone()
        } else {
            t.to_kind(k)
        }
    }
}

impl std::fmt::Display for Precision {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// `--precision auto|fp32|bf16`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PrecisionChoice {
    /// bf16 where the hardware runs it natively, else fp32.
    #[default]
    Auto,
    Fp32,
    Bf16,
}

impl std::str::FromStr for PrecisionChoice {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "auto" => Ok(PrecisionChoice::Auto),
            "fp32" => Ok(PrecisionChoice::Fp32),
            "bf16" => Ok(PrecisionChoice::Bf16),
            _ => bail!("unknown precision {s:?} (expected auto, fp32 or bf16)"),
        }
    }
}

impl std::fmt::Display for PrecisionChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            PrecisionChoice::Auto => "auto",
            PrecisionChoice::Fp32 => "fp32",
            PrecisionChoice::Bf16 => "bf16",
        })
    }
}

/// A resolved precision as the explicit choice that gives it again (what run directories record).
impl From<Precision> for PrecisionChoice {
    fn from(p: Precision) -> Self {
        match p {
            Precision::Fp32 => PrecisionChoice::Fp32,
            Precision::Bf16 => PrecisionChoice::Bf16,
        }
    }
}

/// What the CPU offers for bfloat16 arithmetic.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct CpuBf16 {
    /// Intel AMX tiles with bf16 (`amx_bf16`).
    pub amx: bool,
    /// AVX-512 bf16 dot products (`avx512_bf16`).
    pub avx512: bool,
    /// [`NO_BF16_ENV`] hid both.
    pub hidden: bool,
}

impl CpuBf16 {
    /// Native bf16 convolutions are available.
    pub fn native(self) -> bool {
        (self.amx || self.avx512) && !self.hidden
    }
}

/// The CPU's bf16 support: the kernel's flags (`/proc/cpuinfo`) where readable, else the CPUID
/// test of the standard library (AVX512-BF16 only).
pub fn cpu_bf16() -> CpuBf16 {
    static DETECTED: OnceLock<(bool, bool)> = OnceLock::new();
    let &(amx, avx512) = DETECTED.get_or_init(|| {
        if let Ok(info) = std::fs::read_to_string("/proc/cpuinfo") {
            if let Some(flags) = info.lines().find(|l| l.starts_with("flags")) {
                let has = |f: &str| flags.split_whitespace().any(|x| x == f);
                return (has("amx_bf16"), has("avx512_bf16"));
            }
        }
        #[cfg(target_arch = "x86_64")]
        {
            (false, std::arch::is_x86_feature_detected!("avx512bf16"))
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            (false, false)
        }
    });
    let hidden = std::env::var(NO_BF16_ENV).is_ok_and(|v| !v.is_empty() && v != "0");
    CpuBf16 { amx, avx512, hidden }
}

/// Whether a bf16 convolution runs on this CUDA device (it does on every device libtorch supports
/// from compute capability 8.0; older ones may refuse).
fn cuda_bf16(device: Device) -> bool {
    let x = Tensor::f_ones([1, 8, 8, 8], (Kind::BFloat16, device));
    let w = Tensor::f_ones([8, 8, 3, 3], (Kind::BFloat16, device));
    match (x, w) {
        (Ok(x), Ok(w)) => x.f_conv2d(&w, None::<Tensor>, [1, 1], [1, 1], [1, 1], 1).is_ok(),
        _ => false,
    }
}

/// A resolved precision, and for `auto` falling back to fp32 the reason.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Resolved {
    pub precision: Precision,
    /// One line for the user when `auto` chose fp32 on a device without native bf16.
    pub note: Option<String>,
}

impl PrecisionChoice {
    /// The precision to use on `device`; an explicit `bf16` without native support is an error.
    pub fn resolve_with_note(self, device: Device) -> Result<Resolved> {
        let (native, why) = match device {
            Device::Cpu => {
                let c = cpu_bf16();
                let why = if c.hidden {
                    format!("bf16 disabled by {NO_BF16_ENV}")
                } else {
                    "this CPU reports neither AMX-BF16 nor AVX512-BF16".to_string()
                };
                (c.native(), why)
            }
            d if d.is_cuda() => (cuda_bf16(d), "this CUDA device does not run bf16 convolutions".into()),
            d => (false, format!("no bf16 path for device {d:?}")),
        };
        let precision = match (self, native) {
            (PrecisionChoice::Fp32, _) => Precision::Fp32,
            (PrecisionChoice::Bf16, true) | (PrecisionChoice::Auto, true) => Precision::Bf16,
            (PrecisionChoice::Bf16, false) => {
                bail!("--precision bf16: {why}; use --precision fp32 (or auto)")
            }
            (PrecisionChoice::Auto, false) => {
                return Ok(Resolved {
                    precision: Precision::Fp32,
                    note: Some(format!("precision auto: {why}, using fp32")),
                })
            }
        };
        Ok(Resolved { precision, note: None })
    }

    /// [`Self::resolve_with_note`], printing the fallback note (once per process) to stderr.
    pub fn resolve(self, device: Device) -> Result<Precision> {
        static NOTED: OnceLock<()> = OnceLock::new();
        let r = self.resolve_with_note(device)?;
        if let Some(note) = r.note {
            NOTED.get_or_init(|| eprintln!("{note}"));
        }
        Ok(r.precision)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_display_round_trip() {
        for c in [PrecisionChoice::Auto, PrecisionChoice::Fp32, PrecisionChoice::Bf16] {
            assert_eq!(c.to_string().parse::<PrecisionChoice>().unwrap(), c);
            let json = serde_json::to_string(&c).unwrap();
            assert_eq!(json, format!("\"{c}\""));
        }
        assert!("half".parse::<PrecisionChoice>().is_err());
        assert_eq!(serde_json::to_string(&Precision::Bf16).unwrap(), "\"bf16\"");
    }

    #[test]
    fn fp32_always_resolves_and_auto_follows_the_cpu() {
        let r = PrecisionChoice::Fp32.resolve_with_note(Device::Cpu).unwrap();
        assert_eq!(r, Resolved { precision: Precision::Fp32, note: None });
        let auto = PrecisionChoice::Auto.resolve_with_note(Device::Cpu).unwrap();
        let native = cpu_bf16().native();
        assert_eq!(auto.precision == Precision::Bf16, native);
        assert_eq!(auto.note.is_some(), !native);
        assert_eq!(PrecisionChoice::Bf16.resolve_with_note(Device::Cpu).is_ok(), native);
    }

    #[test]
    fn cast_keeps_channels_last_strides() {
        let t = crate::dense::to_channels_last(&Tensor::rand([2, 3, 4, 5], (Kind::Float, Device::Cpu)));
        let b = Precision::Bf16.cast(&t);
        assert_eq!(b.kind(), Kind::BFloat16);
        assert_eq!(b.stride(), t.stride());
        assert_eq!(Precision::Fp32.cast(&t).stride(), t.stride());
    }
}
