//! Build the tiny HPatches-layout sample set in a temporary folder and run the HPatches benchmark
//! on it with two classical methods: `cargo run -p benchmarks --example hpatches_sample`.

use benchmarks::{bench_hpatches, Execution, HpatchesData, HpatchesProtocol, Methods, Quiet};
use datasets::samples::{self, SampleConfig};

fn main() -> anyhow::Result<()> {
    let dir = tempfile::tempdir()?;
    let paths = samples::build(dir.path(), &SampleConfig::tiny(0))?;
    let protocol =
        HpatchesProtocol { rep_size: [80, 64], hc_size: [96, 72], figures: 0, ..Default::default() };
    let methods = Methods::parse(&["harris".into(), "orb".into()], Default::default())?;
    let data = HpatchesData::open(Some(&paths.hpatches), None, 0, &Quiet)?;
    let report = bench_hpatches(&protocol, &methods, &data, &Execution::default())?;
    print!("{}", report.markdown);
    Ok(())
}
