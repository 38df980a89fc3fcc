//! A CPU without native bf16 (simulated with `FSP_CPU_NO_BF16=1`, which this test binary sets for
//! its own process): `auto` falls back to fp32 with a note naming the reason, an explicit `bf16` is
//! an error, `fp32` is unaffected.

use superpoint_net::precision::{cpu_bf16, PrecisionChoice, NO_BF16_ENV};
use superpoint_net::Precision;
use tch::Device;

#[test]
fn without_native_bf16_auto_falls_back_and_bf16_is_refused() {
    std::env::set_var(NO_BF16_ENV, "1");
    assert!(!cpu_bf16().native());
    let auto = PrecisionChoice::Auto.resolve_with_note(Device::Cpu).unwrap();
    assert_eq!(auto.precision, Precision::Fp32);
    let note = auto.note.expect("a fallback note");
    assert!(note.contains("fp32") && note.contains(NO_BF16_ENV), "{note}");
    let err = PrecisionChoice::Bf16.resolve_with_note(Device::Cpu).unwrap_err().to_string();
    assert!(err.contains("--precision bf16") && err.contains(NO_BF16_ENV), "{err}");
    assert_eq!(PrecisionChoice::Fp32.resolve(Device::Cpu).unwrap(), Precision::Fp32);
    // "0" or empty means not hidden
    std::env::set_var(NO_BF16_ENV, "0");
    assert!(!cpu_bf16().hidden);
}
