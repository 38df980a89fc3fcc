//! SuperPoint / MagicPoint (`docs/conventions.md` §7) on libtorch through `tch`.
//!
//! - [`arch`]: the layer list and state_dict names of both public layouts (MagicLeap
//!   `superpoint_v1`, rpautrat's PyTorch port), MagicPoint = detector head only.
//! - [`SuperPointNet`] ([`model`]): the trainable network; [`weights`]: safetensors loading with one
//!   error listing every missing / unexpected / mis-shaped tensor, pickles refused, atomic saving.
//! - [`InferenceNet`] ([`infer`]): batch-norm folded, channels-last, no autograd.
//! - [`dense`], [`decode`]: probability map (`c = dy·8 + dx`), NMS, top-k, descriptor sampling
//!   (`grid_sample(align_corners=False)` conventions on the 1/8 grid, see [`decode`]).
//! - [`SuperPointDetector`]: the [`keypoints::Detector`] implementation; any image size (padded or
//!   cropped to a multiple of 8), keypoints in input-image pixels (`docs/conventions.md` §1).
//! - [`memory`]: the memory budget of detection, the estimate of a pass's peak, and the tiles
//!   a frame too large for the budget is split into (stitched outputs equal the whole frame's).
//! - [`loss`], [`train`], [`adam`]: detector / descriptor losses (both weightings), the trainer of
//!   every stage ([`Trainer`]: losses, backward and a step of the restorable [`Adam`]).
//! - [`precision`]: fp32 or bf16 (`auto` = bf16 where the CPU has AMX-BF16 / AVX512-BF16), for
//!   inference and mixed-precision training alike.
//!
//! Weights are safetensors with PyTorch state_dict names. Convert a `.pth` state_dict once with
//!
//! ```text
//! python -c "import torch,safetensors.torch as s; s.save_file({k:v.contiguous() for k,v in torch.load('in.pth',map_location='cpu',weights_only=True).items()}, 'out.safetensors')"
//! ```

pub mod adam;
pub mod alloc;
pub mod arch;
pub mod decode;
pub mod dense;
pub mod detector;
pub mod device;
pub mod infer;
pub mod loss;
pub mod memory;
pub mod model;
pub mod precision;
pub mod train;
pub mod weights;

pub use adam::Adam;
pub use arch::{Arch, Layout};
pub use decode::DecodeConfig;
pub use detector::{SizeMode, SuperPointDetector};
pub use device::{Compute, ComputeChoice, DeviceChoice};
pub use infer::{Dense, InferenceNet};
pub use loss::LossConfig;
pub use memory::MemoryBudget;
pub use model::SuperPointNet;
pub use precision::{Precision, PrecisionChoice};
/// The `tch` version this crate is built on (devices, tensors for callers).
pub use tch;
pub use train::{StepLosses, TrainBatch, Trainer};
pub use weights::LayoutChoice;
