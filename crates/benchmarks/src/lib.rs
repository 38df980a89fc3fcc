//! The paper's two benchmarks as a library: `bench-hpatches` (Tables 1 and 2 on HPatches) and
//! `eval-robotcar` (Tables 1 and 2 on fisheye pairs), for any list of methods.
//!
//! - [`HpatchesProtocol`], [`RobotcarProtocol`]: the protocol of each benchmark as plain data
//!   (sizes, k, NMS, ε, seeds); `Default` is the paper's.
//! - [`Method`], [`Methods`]: classical baselines, network weights and imported features behind one
//!   interface.
//! - [`engine`]: the evaluation over pairs and the aggregation per subset.
//! - [`report`]: the report model — `report.json` records, `report.md` tables, `pairs.csv`,
//!   `timing.json`, figures ([`BenchReport::write`]).
//! - [`Progress`]: how a caller follows the run (the library draws no progress bar).
//! - [`data_used`]: the data of a report in words — its name, the images used, copies among them.
//! - [`run`]: a whole run from one configuration (one field per flag of the CLI): data, methods,
//!   evaluation, comparisons, the sealed split's log and the report folder.
//! - [`sealed`]: the log of the sealed test split — every evaluation on it recorded, weights
//!   evaluated once.
//! - [`shipped`]: the networks the project ships (`data/`), which `--methods` names
//!   `fisheye-superpoint`, `superpoint` and `magicpoint`.
//! - [`figure3`]: the paper's Figure 3 for one warp (in `eval-robotcar`'s report, and `warp-figure`).
//!
//! ```no_run
//! use benchmarks::{eval_robotcar, Execution, FisheyeSource, Methods, RobotcarData, RobotcarInputs, RobotcarProtocol};
//! # fn main() -> anyhow::Result<()> {
//! let protocol = RobotcarProtocol { count: 20, ..Default::default() };
//! let methods = Methods::parse(&["fast".into(), "sift".into()], Default::default())?;
//! let inputs = RobotcarInputs { source: FisheyeSource::FisheyeSet, test_bank: None, train_bank: None, export_pairs: None, mask: None, framing: Default::default() };
//! let data = RobotcarData::open(&inputs, &protocol)?;
//! let report = eval_robotcar(&protocol, &methods, &data, &Execution::default())?;
//! report.write(std::path::Path::new("report"))?;
//! println!("{}", report.markdown);
//! # Ok(()) }
//! ```
//!
//! The runnable version is `examples/hpatches_sample.rs`.

pub mod data_used;
pub mod engine;
mod hpatches;
mod method;
pub mod pose;
mod progress;
pub mod report;
mod robotcar;
pub mod run;
pub mod sealed;
pub mod shipped;
mod warp_figure;
pub mod zones;

pub use self::progress::{Execution, Hidden, Progress, Quiet};
/// The data and camera types a benchmark's inputs take: where a keypoint mask comes from (`--mask
/// FILE` or `--mask auto`), how HPatches images reach the protocol's size, how fisheye frames
/// become squares.
pub use datasets::{hpatches::ResizeMode, mask_source::MaskSource};
pub use engine::DEFAULT_BORDER;
pub use fisheye_camera::SquareFraming;
pub use hpatches::{bench_hpatches, HpatchesData, HpatchesProtocol};
pub use method::{Method, MethodOptions, Methods, Network, DEFAULT_METHODS, DEFAULT_SUBPIXEL, METHODS_HELP};
/// The protocols' correct distance ε in pixels (`docs/protocol.md`), the default of `--eps`.
pub use metrics::DEFAULT_EPS;
pub use pose::{eval_pose, PoseData, PoseInputs, PoseProtocol};
pub use report::{shown_path, BenchReport};
pub use robotcar::{eval_robotcar, FisheyeSource, RobotcarData, RobotcarInputs, RobotcarProtocol};
pub use warp_figure::figure3;
