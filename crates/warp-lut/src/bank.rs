//! Random warp sampling and the warp-bank JSON file (`docs/formats.md` §4):
//! `{"seed": u64, "warps": [{"rotation_deg": [rx, ry, rz], "translation": [tx, ty, tz]}, …]}`.
//!
//! The file, not the random stream, is the interchange: LUTs are rebuilt from the stored warps.

use crate::fingerprint::warps_fingerprint;
use crate::WarpParams;
use anyhow::{bail, ensure, Context, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::HashSet;
use std::path::Path;

/// Ranges of the independent uniform draws of a warp (`docs/conventions.md` §4 defaults).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WarpSampling {
    /// `[lo, hi]` in degrees for each of `rx, ry, rz`; default `[−30, 30]`.
    pub rotation_deg: [f64; 2],
    /// `[lo, hi]` in unit-sphere units for each of `tx, ty, tz`; default `[−0.3, 0.3]`.
    pub translation: [f64; 2],
}

impl Default for WarpSampling {
    fn default() -> Self {
        WarpSampling { rotation_deg: [-30.0, 30.0], translation: [-0.3, 0.3] }
    }
}

impl WarpSampling {
    /// Errors on a non-finite or reversed range, or a translation range that allows `|t| ≥ 1`.
    pub fn validate(&self) -> Result<()> {
        for (name, [lo, hi]) in [("rotation_deg", self.rotation_deg), ("translation", self.translation)] {
            ensure!(
                lo.is_finite() && hi.is_finite() && lo <= hi,
                "warp sampling: {name} range [{lo}, {hi}] is invalid"
            );
        }
        let r = self.rotation_deg[0].abs().max(self.rotation_deg[1].abs());
        ensure!(
            r <= crate::fisheye_warp::MAX_ANGLE_DEG,
            "warp sampling: rotation range {:?} reaches beyond ±{}° (an angle about one axis needs no more)",
            self.rotation_deg,
            crate::fisheye_warp::MAX_ANGLE_DEG
        );
        let m = self.translation[0].abs().max(self.translation[1].abs());
        ensure!(
            3f64.sqrt() * m < 1.0,
            "warp sampling: translation range {:?} allows |t| ≥ 1 (needs max |component| < 1/√3)",
            self.translation
        );
        Ok(())
    }

    /// One warp: each angle and each translation component independently uniform in its range.
    pub fn sample<R: Rng>(&self, rng: &mut R) -> WarpParams {
        let u = |rng: &mut R, [lo, hi]: [f64; 2]| lo + (hi - lo) * rng.random::<f64>();
        let rotation_deg = [u(rng, self.rotation_deg), u(rng, self.rotation_deg), u(rng, self.rotation_deg)];
        let translation = [u(rng, self.translation), u(rng, self.translation), u(rng, self.translation)];
        WarpParams { rotation_deg, translation }
    }
}

/// A warp bank: the seed it was drawn with (provenance) and the warps themselves.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WarpBank {
    pub seed: u64,
    pub warps: Vec<WarpParams>,
}

/// SplitMix64 step: derives independent seeds (e.g. the test bank's) from one user seed.
pub fn derive_seed(seed: u64, stream: u64) -> u64 {
    let mut z = seed.wrapping_add(stream.wrapping_add(1).wrapping_mul(0x9e37_79b9_7f4a_7c15));
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl WarpBank {
    /// `count` warps drawn with `ChaCha8Rng::seed_from_u64(seed)`.
    pub fn sample(seed: u64, count: usize, sampling: &WarpSampling) -> Result<WarpBank> {
        sampling.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        Ok(WarpBank { seed, warps: (0..count).map(|_| sampling.sample(&mut rng)).collect() })
    }

    /// The training bank (seed `seed`) and the test bank (seed `derive_seed(seed, 1)`), checked
    /// disjoint.
    pub fn sample_train_test(
        seed: u64,
        n_train: usize,
        n_test: usize,
        sampling: &WarpSampling,
    ) -> Result<(WarpBank, WarpBank)> {
        let train = WarpBank::sample(seed, n_train, sampling)?;
        let test = WarpBank::sample(derive_seed(seed, 1), n_test, sampling)?;
        test.ensure_disjoint(&train).context("sampled test bank overlaps the training bank")?;
        Ok((train, test))
    }

    pub fn len(&self) -> usize {
        self.warps.len()
    }
    pub fn is_empty(&self) -> bool {
        self.warps.is_empty()
    }

    /// Warp `index`, or an error naming the bank size.
    pub fn get(&self, index: usize) -> Result<WarpParams> {
        self.warps.get(index).copied().with_context(|| {
            format!("warp index {index} out of range: the bank has {} warps", self.warps.len())
        })
    }

    /// Bit-exact fingerprint of the warps (stored in LUT headers).
    pub fn fingerprint(&self) -> u64 {
        warps_fingerprint(&self.warps)
    }

    /// Every warp valid ([`WarpParams::validate`]), errors naming the index.
    pub fn validate(&self) -> Result<()> {
        for (i, w) in self.warps.iter().enumerate() {
            w.validate().with_context(|| format!("warps[{i}]"))?;
        }
        Ok(())
    }

    /// Errors when a warp of `self` also occurs (bit-exact) in `other`, naming both indices.
    pub fn ensure_disjoint(&self, other: &WarpBank) -> Result<()> {
        let key = |w: &WarpParams| -> [u64; 6] {
            let v: Vec<u64> = w.rotation_deg.iter().chain(&w.translation).map(|x| x.to_bits()).collect();
            v.try_into().expect("six values")
        };
        let theirs: std::collections::HashMap<[u64; 6], usize> =
            other.warps.iter().enumerate().map(|(i, w)| (key(w), i)).collect();
        for (i, w) in self.warps.iter().enumerate() {
            if let Some(j) = theirs.get(&key(w)) {
                bail!("warp {i} of this bank is warp {j} of the other bank: the banks are not disjoint");
            }
        }
        Ok(())
    }

    /// Errors when the bank holds the same warp twice.
    pub fn ensure_unique(&self) -> Result<()> {
        let mut seen = HashSet::new();
        for (i, w) in self.warps.iter().enumerate() {
            let k: Vec<u64> = w.rotation_deg.iter().chain(&w.translation).map(|x| x.to_bits()).collect();
            if !seen.insert(k) {
                bail!("warps[{i}] repeats an earlier warp");
            }
        }
        Ok(())
    }

    /// Parse and validate a bank from JSON text; `name` labels errors, which also name the field
    /// (e.g. `warps[3].rotation_deg`).
    pub fn from_json(text: &str, name: &str) -> Result<WarpBank> {
        let value: serde_json::Value =
            serde_json::from_str(text).with_context(|| format!("{name}: not valid JSON"))?;
        let bank = parse_bank(&value).with_context(|| format!("{name}: not a warp bank"))?;
        bank.validate().with_context(|| format!("{name}: invalid warp"))?;
        Ok(bank)
    }

    /// Read a bank file; errors name the file and the offending field.
    pub fn load(path: &Path) -> Result<WarpBank> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading warp bank {}", path.display()))?;
        WarpBank::from_json(&text, &format!("warp bank {}", path.display()))
    }

    /// The JSON text (pretty, one warp per line, deterministic).
    pub fn to_json(&self) -> String {
        let mut s = format!("{{\n  \"seed\": {},\n  \"warps\": [", self.seed);
        for (i, w) in self.warps.iter().enumerate() {
            s.push_str(if i == 0 { "\n    " } else { ",\n    " });
            s.push_str(&serde_json::to_string(w).expect("warp serialises"));
        }
        s.push_str(if self.warps.is_empty() { "]\n}\n" } else { "\n  ]\n}\n" });
        s
    }

    /// Write the bank atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        atomic_file::write_bytes(path, self.to_json().as_bytes())
            .with_context(|| format!("writing warp bank {}", path.display()))
    }
}

/// The object's fields, erroring on any key outside `known`.
fn fields<'a>(
    v: &'a serde_json::Value,
    what: &str,
    known: &[&str],
) -> Result<&'a serde_json::Map<String, serde_json::Value>> {
    let obj = v.as_object().with_context(|| format!("{what} is not an object"))?;
    if let Some(k) = obj.keys().find(|k| !known.contains(&k.as_str())) {
        bail!("{what} has an unknown field \"{k}\" (expected {known:?})");
    }
    Ok(obj)
}

fn three_numbers(
    obj: &serde_json::Map<String, serde_json::Value>,
    key: &str,
    what: &str,
) -> Result<[f64; 3]> {
    let v = obj.get(key).with_context(|| format!("{what}.{key} is missing"))?;
    let arr = v.as_array().with_context(|| format!("{what}.{key} is not an array"))?;
    ensure!(arr.len() == 3, "{what}.{key} has {} values, expected 3", arr.len());
    let mut out = [0.0; 3];
    for (o, x) in out.iter_mut().zip(arr) {
        *o = x.as_f64().with_context(|| format!("{what}.{key} holds {x}, not a number"))?;
    }
    Ok(out)
}

fn parse_bank(v: &serde_json::Value) -> Result<WarpBank> {
    let obj = fields(v, "the top level", &["seed", "warps"])?;
    let seed = obj.get("seed").context("field \"seed\" is missing")?;
    let seed = seed
        .as_u64()
        .with_context(|| format!("field \"seed\" = {seed} is not an unsigned 64-bit integer"))?;
    let warps = obj.get("warps").context("field \"warps\" is missing")?;
    let warps = warps.as_array().context("field \"warps\" is not an array")?;
    let warps = warps
        .iter()
        .enumerate()
        .map(|(i, w)| {
            let what = format!("warps[{i}]");
            let o = fields(w, &what, &["rotation_deg", "translation"])?;
            Ok(WarpParams {
                rotation_deg: three_numbers(o, "rotation_deg", &what)?,
                translation: three_numbers(o, "translation", &what)?,
            })
        })
        .collect::<Result<_>>()?;
    Ok(WarpBank { seed, warps })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_lie_in_configured_ranges_and_cover_them() {
        let s = WarpSampling { rotation_deg: [-10.0, 20.0], translation: [-0.1, 0.2] };
        let bank = WarpBank::sample(1, 2000, &s).unwrap();
        for w in &bank.warps {
            assert!(w.rotation_deg.iter().all(|v| (-10.0..20.0).contains(v)));
            assert!(w.translation.iter().all(|v| (-0.1..0.2).contains(v)));
        }
        let rx: Vec<f64> = bank.warps.iter().map(|w| w.rotation_deg[0]).collect();
        let mean = rx.iter().sum::<f64>() / rx.len() as f64;
        assert!((mean - 5.0).abs() < 0.6, "mean {mean}");
        assert!(rx.iter().cloned().fold(f64::INFINITY, f64::min) < -9.0);
        assert!(rx.iter().cloned().fold(f64::NEG_INFINITY, f64::max) > 19.0);
    }

    #[test]
    fn json_round_trip_is_bit_exact_and_deterministic() {
        let bank = WarpBank::sample(42, 100, &WarpSampling::default()).unwrap();
        let text = bank.to_json();
        let back = WarpBank::from_json(&text, "t").unwrap();
        assert_eq!(back, bank);
        assert_eq!(back.fingerprint(), bank.fingerprint());
        assert_eq!(WarpBank::sample(42, 100, &WarpSampling::default()).unwrap().to_json(), text);
        let other = WarpBank::sample(43, 100, &WarpSampling::default()).unwrap();
        assert_ne!(other.to_json(), text);
        assert_ne!(other.fingerprint(), bank.fingerprint());
        assert!(text.starts_with("{\n  \"seed\": 42,\n  \"warps\": [\n    {\"rotation_deg\":["));
        let empty = WarpBank { seed: 1, warps: vec![] };
        assert_eq!(WarpBank::from_json(&empty.to_json(), "t").unwrap(), empty);
    }

    #[test]
    fn train_and_test_banks_are_disjoint_and_overlap_is_detected() {
        let (train, test) = WarpBank::sample_train_test(9, 200, 30, &WarpSampling::default()).unwrap();
        assert_eq!((train.len(), test.len()), (200, 30));
        train.ensure_unique().unwrap();
        let mut bad = test.clone();
        bad.warps[7] = train.warps[123];
        let e = bad.ensure_disjoint(&train).unwrap_err().to_string();
        assert!(e.contains("warp 7") && e.contains("warp 123"), "{e}");
    }

    #[test]
    fn malformed_bank_json_gives_clear_errors() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("bank.json");
        let cases = [
            (r#"{"seed": 1}"#, "warps"),
            (r#"{"seed": 1, "warps": [{"rotation_deg": [1, 2], "translation": [0, 0, 0]}]}"#, "rotation_deg"),
            (r#"{"seed": -1, "warps": []}"#, "seed"),
            (
                r#"{"seed": 1, "warps": [{"rotation_deg": [0,0,0], "translation": [0.9, 0.9, 0]}]}"#,
                "warps[0]",
            ),
            (r#"{"seed": 1, "warps": [{"rotation_deg": [0,0,0], "translation": [0,0,0], "x": 1}]}"#, "x"),
            (r#"{"seed": 1, "warps": ["#, "not valid JSON"),
            (
                r#"{"seed": 1, "warps": [{"rotation_deg": [0,"a",0], "translation": [0,0,0]}]}"#,
                "warps[0].rotation_deg",
            ),
            (r#"[]"#, "not an object"),
            (
                r#"{"seed": 1, "warps": [{"rotation_deg": [0,1e300,0], "translation": [0,0,0]}]}"#,
                "outside [-180°, 180°]",
            ),
        ];
        for (text, needle) in cases {
            std::fs::write(&p, text).unwrap();
            let e = format!("{:#}", WarpBank::load(&p).unwrap_err());
            assert!(e.contains("bank.json") && e.contains(needle), "{text}: {e}");
        }
        let e = format!("{:#}", WarpBank::load(&dir.path().join("missing.json")).unwrap_err());
        assert!(e.contains("missing.json"), "{e}");
    }

    #[test]
    fn sampling_rejects_ranges_that_break_invertibility() {
        assert!(WarpSampling { translation: [-0.6, 0.6], ..Default::default() }.validate().is_err());
        assert!(WarpSampling { rotation_deg: [10.0, -10.0], ..Default::default() }.validate().is_err());
        assert!(WarpSampling::default().validate().is_ok());
        let wide = WarpSampling { rotation_deg: [-1e300, 1e300], ..Default::default() };
        assert!(wide.validate().unwrap_err().to_string().contains("±180°"));
        assert!(WarpSampling { rotation_deg: [-180.0, 180.0], ..Default::default() }.validate().is_ok());
    }

    #[test]
    fn get_reports_out_of_range_index() {
        let bank = WarpBank::sample(1, 3, &WarpSampling::default()).unwrap();
        assert!(bank.get(3).unwrap_err().to_string().contains("3 warps"));
    }
}
