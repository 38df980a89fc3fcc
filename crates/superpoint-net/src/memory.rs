//! The memory detection may use, and how much a forward pass needs: what lets `detect` group
//! frames into batches within a budget and split a frame too large for it into tiles
//! ([`crate::detector`], `docs/precision.md` "Memory").
//!
//! Every figure is in bytes (10⁹ bytes = 1 GB). The estimate counts the tensors a pass holds at
//! once, layer by layer ([`InferenceNet`]'s forward frees each layer's input once it is read): the
//! peak is where the widest layer's input and output are both alive — the second convolution at
//! full resolution (64 → 64 channels: 512 bytes per pixel in fp32), or in bf16 the first one, whose
//! fp32 output and its bf16 copy are alive together (384 bytes per pixel). Measured against the
//! process's peak resident set size (AMD EPYC, AVX512-BF16; 1280×966 to 3840×2160 frames) the
//! slope is 530 (fp32) and 400 (bf16) bytes per pixel, and the estimate plus [`PROCESS_BASELINE`]
//! lies within 15 % of every measured peak (tested); [`ESTIMATE_MARGIN`] covers libtorch's scratch
//! buffers.
//!
//! What is not counted: the process itself (libtorch's code, the weights, the decoded input
//! image), about [`PROCESS_BASELINE`] bytes. A budget is for the network's working memory.

use crate::arch::{Arch, LayerSpec, CELL, DESC_DIM};
use crate::precision::Precision;
use anyhow::{bail, ensure, Result};
use serde::{Deserialize, Serialize};

/// The share of the memory available when the budget is first asked for that [`MemoryBudget::Auto`]
/// gives detection.
pub const AUTO_FRACTION: f64 = 0.5;
/// The budget [`MemoryBudget::Auto`] uses where the available memory cannot be read (no
/// `/proc/meminfo`): 4 GiB.
pub const FALLBACK_BUDGET: u64 = 4 << 30;
/// Resident memory of a process that has loaded libtorch and the network, before the first
/// forward pass: not part of a budget. Measured: 0.56 GB for `fsp detect` on a 64×64 image; 0.44 GB
/// is where the peaks of the frames measured in docs/bench/README.md extrapolate to at 0 pixels.
pub const PROCESS_BASELINE: u64 = 500_000_000;
/// Factor on the tensors counted, for libtorch's convolution scratch space and allocator slack.
pub const ESTIMATE_MARGIN: f64 = 1.05;

/// How much memory detection may use for one batch of frames (or one tile of a frame).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MemoryBudget {
    /// [`AUTO_FRACTION`] of the memory available (`MemAvailable` of `/proc/meminfo`) when it is
    /// first asked for, [`FALLBACK_BUDGET`] where that cannot be read.
    #[default]
    Auto,
    /// This many bytes.
    Bytes(u64),
}

impl MemoryBudget {
    /// The budget in bytes.
    pub fn bytes(self) -> u64 {
        match self {
            MemoryBudget::Bytes(b) => b,
            MemoryBudget::Auto => {
                static AUTO: std::sync::OnceLock<u64> = std::sync::OnceLock::new();
                *AUTO.get_or_init(|| match available_bytes() {
                    Some(a) => (a as f64 * AUTO_FRACTION) as u64,
                    None => FALLBACK_BUDGET,
                })
            }
        }
    }

    /// A size as written on a command line: a number of bytes with an optional unit `K`, `M`, `G`,
    /// `T` (powers of 1000; `KB`, `MB`, `GB` and `TB` too) or `KiB`, `MiB`, `GiB`, `TiB` (powers of
    /// 1024), case-insensitive, a fraction allowed (`1.5G`); or `auto`.
    pub fn parse(text: &str) -> Result<MemoryBudget> {
        let t = text.trim();
        if t.eq_ignore_ascii_case("auto") {
            return Ok(MemoryBudget::Auto);
        }
        let split = t.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(t.len());
        let (number, unit) = t.split_at(split);
        let scale: f64 = match unit.trim().to_ascii_lowercase().as_str() {
            "" | "b" => 1.0,
            "k" | "kb" => 1e3,
            "m" | "mb" => 1e6,
            "g" | "gb" => 1e9,
            "t" | "tb" => 1e12,
            "kib" => 1024.0,
            "mib" => 1024f64.powi(2),
            "gib" => 1024f64.powi(3),
            "tib" => 1024f64.powi(4),
            other => bail!(
                "memory size '{text}': unknown unit '{other}' (expected a number of bytes with K, M, G, T, \
                 KiB, MiB, GiB or TiB, e.g. 4G, or auto)"
            ),
        };
        let value: f64 = number.parse().map_err(|_| {
            anyhow::anyhow!(
                "memory size '{text}': expected a number of bytes with an optional unit, e.g. 4G, or auto"
            )
        })?;
        let bytes = value * scale;
        ensure!(bytes.is_finite() && bytes >= 1.0, "memory size '{text}': expected at least 1 byte");
        Ok(MemoryBudget::Bytes(bytes.min(u64::MAX as f64) as u64))
    }
}

/// `MemAvailable` of `/proc/meminfo` in bytes, where there is one.
pub fn available_bytes() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// `bytes` as `1.42 GB`.
pub fn format_bytes(bytes: u64) -> String {
    match bytes {
        b if b >= 1_000_000_000 => format!("{:.2} GB", b as f64 / 1e9),
        b if b >= 1_000_000 => format!("{:.0} MB", b as f64 / 1e6),
        b => format!("{b} bytes"),
    }
}

fn element_bytes(p: Precision) -> f64 {
    match p {
        Precision::Fp32 => 4.0,
        Precision::Bf16 => 2.0,
    }
}

/// Bytes per input pixel that a forward pass of `arch` in `precision` holds at its peak, outputs
/// included (before [`ESTIMATE_MARGIN`]).
fn pass_bytes_per_pixel(arch: &Arch, precision: Precision) -> f64 {
    let layers = arch.layers();
    let mut area = 1.0; // pixels of this layer's maps per input pixel
    let mut peak: f64 = 0.0;
    let mut encoder_out = 0.0;
    for l in layers.iter().filter(|l| l.part == crate::arch::Part::Encoder) {
        let p = precision.for_layer(l);
        let input = l.cin as f64 * element_bytes(p) * area;
        let output = l.cout as f64 * element_bytes(p) * area;
        // an fp32 layer in a bf16 network has its output cast while the fp32 one is alive
        // the input is freed once the convolution has read it; the ReLU works in place; then
        // the pooled copy, or (an fp32 layer in a bf16 network) the cast copy, beside the output
        let cast = if p != precision { l.cout as f64 * element_bytes(precision) * area } else { 0.0 };
        let pooled = if l.pool_after { output / 4.0 } else { 0.0 };
        peak = peak.max(input + output).max(output + pooled).max(output + cast);
        if l.pool_after {
            area /= 4.0;
        }
        encoder_out = l.cout as f64 * element_bytes(precision) * area;
    }
    // the heads at 1/64 of the pixels: both 3×3 convolutions' outputs, then logits, the fp32
    // descriptors and their normalised copy, the probability map
    let heads: f64 =
        layers.iter().filter(|l| l.part != crate::arch::Part::Encoder).map(|l| head_bytes(l, area)).sum();
    let outputs = output_bytes_per_pixel(arch);
    peak.max(encoder_out + heads + outputs)
}

fn head_bytes(l: &LayerSpec, area: f64) -> f64 {
    // every head output in fp32 at most (the logits are fp32; other outputs are cast back to fp32)
    l.cout as f64 * 4.0 * area
}

/// Bytes per input pixel of what a pass hands back and the caller keeps: the fp32 probability
/// map (1 per pixel) and the fp32 descriptors (256 per 8×8 cell).
fn output_bytes_per_pixel(arch: &Arch) -> f64 {
    let desc = if arch.descriptor { DESC_DIM as f64 / (CELL * CELL) as f64 } else { 0.0 };
    4.0 * (1.0 + desc)
}

/// Estimated bytes `n` images of `width × height` network-input pixels (padded to multiples of 8)
/// take in one call of [`crate::SuperPointDetector::dense_batch`]: their input tensors and results
/// (kept until every image is done) and one forward pass over `per_pass` of them at a time.
pub fn batch_bytes(
    arch: &Arch,
    precision: Precision,
    n: usize,
    per_pass: usize,
    width: usize,
    height: usize,
) -> u64 {
    let pixels = (width.div_ceil(8) * 8 * height.div_ceil(8) * 8) as f64;
    let kept = n as f64 * pixels * (4.0 + output_bytes_per_pixel(arch));
    let pass = per_pass.min(n) as f64 * pixels * pass_bytes_per_pixel(arch, precision);
    ((kept + pass) * ESTIMATE_MARGIN) as u64
}

/// Pixels around a tile's core that the tile must add on every side (where the image goes on)
/// so that the core's outputs equal those of the whole image: the network's receptive field
/// beyond a cell, rounded up to whole cells. An output cell depends on the input pixels up to this
/// far outside it (38 px for SuperPoint: 3×3 convolutions and 2×2 max-pools), so a tile that
/// holds them computes the cell from the same inputs as the whole image does — the zero padding at
/// the tile's edge never reaches the core.
pub fn tile_margin(arch: &Arch) -> usize {
    // walk back from one output cell: [lo, hi] in the units of each layer's input
    let layers = arch.layers();
    let enc: Vec<&LayerSpec> = layers.iter().filter(|l| l.part == crate::arch::Part::Encoder).collect();
    // the heads: a 3×3 (then 1×1) convolution at the cell grid
    let head_radius: i64 =
        layers.iter().filter(|l| l.part == crate::arch::Part::Detector).map(|l| l.k / 2).sum();
    let (mut lo, mut hi) = (-head_radius, head_radius);
    for l in enc.iter().rev() {
        if l.pool_after {
            (lo, hi) = (2 * lo, 2 * hi + 1);
        }
        (lo, hi) = (lo - l.k / 2, hi + l.k / 2);
    }
    // the cell itself covers input pixels [0, CELL): the reach beyond it on either side
    let reach = (-lo).max(hi - (CELL - 1)) as usize;
    reach.div_ceil(CELL as usize) * CELL as usize
}

/// One tile of a frame, in pixels of the padded network input (all multiples of 8): the tile's
/// own rectangle `[x, x + width) × [y, y + height)`, and the core `[core_x, core_x + core_width)
/// × …` whose outputs it contributes. Cores partition the frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tile {
    pub x: usize,
    pub y: usize,
    pub width: usize,
    pub height: usize,
    pub core_x: usize,
    pub core_y: usize,
    pub core_width: usize,
    pub core_height: usize,
}

/// Split a padded `width × height` frame (multiples of 8) into the fewest tiles, in a regular grid
/// of cores with `margin` pixels added on every inner side, whose single-tile estimate ([`batch_bytes`]
/// with `n = 1`) plus the whole frame's results stays within `budget`. Errors, naming both figures,
/// when not even the smallest tile (one cell of core) fits.
pub fn plan_tiles(
    arch: &Arch,
    precision: Precision,
    width: usize,
    height: usize,
    margin: usize,
    budget: u64,
) -> Result<Vec<Tile>> {
    let (wc, hc) = (width / 8, height / 8);
    ensure!(
        wc * 8 == width && hc * 8 == height && wc > 0 && hc > 0,
        "tiles of a {width}×{height} frame: the sides must be positive multiples of 8"
    );
    let frame_results = (width * height) as f64 * (4.0 + output_bytes_per_pixel(arch)) * ESTIMATE_MARGIN;
    let fits = |tw: usize, th: usize| {
        (batch_bytes(arch, precision, 1, 1, tw, th) as f64 + frame_results) <= budget as f64
    };
    let tile_side = |cells: usize, core: usize| (core * 8 + 2 * margin).min(cells * 8);
    // grow the number of tiles along the longer core side until one tile fits
    let (mut nx, mut ny) = (1usize, 1usize);
    loop {
        let (cx, cy) = (wc.div_ceil(nx), hc.div_ceil(ny));
        if fits(tile_side(wc, cx), tile_side(hc, cy)) {
            break;
        }
        if cx == 1 && cy == 1 {
            let need =
                batch_bytes(arch, precision, 1, 1, tile_side(wc, 1), tile_side(hc, 1)) as f64 + frame_results;
            bail!(
                "a memory budget of {} cannot hold the smallest tile of a {width}×{height} frame (it needs {}): \
                 raise --max-memory",
                format_bytes(budget),
                format_bytes(need as u64)
            );
        }
        if (cx >= cy && cx > 1) || cy == 1 {
            nx += 1;
        } else {
            ny += 1;
        }
    }
    let (cx, cy) = (wc.div_ceil(nx), hc.div_ceil(ny));
    // every tile has the same size (a core and its margins; at the frame's edge the window slides
    // inwards instead of shrinking): each pass then reuses the previous pass's memory exactly,
    // where tiles of several sizes fragment the heap and the process grows past the budget
    let (tw, th) = (tile_side(wc, cx), tile_side(hc, cy));
    let mut tiles = Vec::new();
    for j in (0..hc).step_by(cy) {
        for i in (0..wc).step_by(cx) {
            let (core_x, core_y) = (i * 8, j * 8);
            let (core_width, core_height) = ((cx.min(wc - i)) * 8, (cy.min(hc - j)) * 8);
            let x = core_x.saturating_sub(margin).min(width - tw);
            let y = core_y.saturating_sub(margin).min(height - th);
            tiles.push(Tile { x, y, width: tw, height: th, core_x, core_y, core_width, core_height });
        }
    }
    Ok(tiles)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arch::Layout;

    #[test]
    fn sizes_parse_in_either_unit_and_bad_ones_name_themselves() {
        assert_eq!(MemoryBudget::parse("auto").unwrap(), MemoryBudget::Auto);
        assert_eq!(MemoryBudget::parse("4G").unwrap(), MemoryBudget::Bytes(4_000_000_000));
        assert_eq!(MemoryBudget::parse("1.5gb").unwrap(), MemoryBudget::Bytes(1_500_000_000));
        assert_eq!(MemoryBudget::parse("2GiB").unwrap(), MemoryBudget::Bytes(2 << 30));
        assert_eq!(MemoryBudget::parse("512M").unwrap(), MemoryBudget::Bytes(512_000_000));
        assert_eq!(MemoryBudget::parse("1000").unwrap(), MemoryBudget::Bytes(1000));
        for bad in ["", "G", "4X", "-1G", "0", "1.2.3G"] {
            let e = MemoryBudget::parse(bad).unwrap_err().to_string();
            assert!(e.contains(&format!("'{bad}'")), "{bad}: {e}");
        }
    }

    /// The margin is the receptive field walked by hand: from a cell, 3×3 head + two 3×3 at 1/8
    /// (3 cells), the pool to 1/4 (2c−6 … 2c+7), two 3×3 (−8 … +9), pool (4c−16 … 4c+19), two 3×3
    /// (−18 … +21), pool (8c−36 … 8c+43), two 3×3: pixels 8c−38 … 8c+45, 38 px beyond the cell
    /// on either side → 40 px.
    #[test]
    fn the_tile_margin_is_superpoints_receptive_field_in_whole_cells() {
        for arch in [
            Arch::superpoint(Layout::Rpautrat),
            Arch::superpoint(Layout::MagicLeap),
            Arch::magicpoint(Layout::Rpautrat),
        ] {
            assert_eq!(tile_margin(&arch), 40);
        }
    }

    /// `fsp detect`'s measured peaks (resident set size, docs/bench/README.md "Memory") of one
    /// frame: the estimate plus the process baseline lies within 15 % of each.
    #[test]
    fn the_estimate_follows_the_measured_peaks() {
        let arch = Arch::superpoint(Layout::Rpautrat);
        let measured =
            [([1280, 966], 1.10e9, 1.07e9), ([1600, 1532], 1.75e9, 1.42e9), ([3840, 2160], 4.82e9, 3.75e9)];
        for ([w, h], fp32, bf16) in measured {
            for (p, peak) in [(Precision::Fp32, fp32), (Precision::Bf16, bf16)] {
                let est = (batch_bytes(&arch, p, 1, 1, w, h) + PROCESS_BASELINE) as f64;
                eprintln!("{w}×{h} {p:?}: estimate {:.2} GB, measured {:.2} GB", est / 1e9, peak / 1e9);
                assert!((est - peak).abs() <= 0.15 * peak, "{w}×{h} {p:?}: {est} vs {peak}");
            }
        }
        // linear in the images of a pass; results kept per image
        let two = batch_bytes(&arch, Precision::Fp32, 2, 2, 640, 480);
        let one = batch_bytes(&arch, Precision::Fp32, 1, 1, 640, 480);
        assert!(two.abs_diff(2 * one) <= 2);
        assert!(batch_bytes(&arch, Precision::Fp32, 2, 1, 640, 480) < two);
    }

    #[test]
    fn tile_cores_partition_the_frame_and_each_tile_fits_the_budget() {
        let arch = Arch::superpoint(Layout::Rpautrat);
        let (w, h) = (1600, 1536);
        let margin = tile_margin(&arch);
        for budget in [300_000_000u64, 600_000_000, 1_200_000_000, 10_000_000_000] {
            let tiles = plan_tiles(&arch, Precision::Fp32, w, h, margin, budget).unwrap();
            let mut covered = vec![0u8; (w / 8) * (h / 8)];
            for t in &tiles {
                assert!(t.x + t.width <= w && t.y + t.height <= h, "{t:?}");
                assert!(t.core_x >= t.x && t.core_x + t.core_width <= t.x + t.width, "{t:?}");
                assert!(t.core_y >= t.y && t.core_y + t.core_height <= t.y + t.height, "{t:?}");
                // the margin is there wherever the frame goes on, and every tile has one size
                assert!(t.x <= t.core_x.saturating_sub(margin), "{t:?}");
                assert!(t.x + t.width >= (t.core_x + t.core_width + margin).min(w), "{t:?}");
                assert!(t.y <= t.core_y.saturating_sub(margin), "{t:?}");
                assert!(t.y + t.height >= (t.core_y + t.core_height + margin).min(h), "{t:?}");
                assert_eq!((t.width, t.height), (tiles[0].width, tiles[0].height));
                assert!([t.x, t.y, t.width, t.height, t.core_width, t.core_height]
                    .iter()
                    .all(|v| v % 8 == 0));
                let est = batch_bytes(&arch, Precision::Fp32, 1, 1, t.width, t.height);
                assert!(est <= budget, "tile {t:?} needs {est} of {budget}");
                for cy in t.core_y / 8..(t.core_y + t.core_height) / 8 {
                    for cx in t.core_x / 8..(t.core_x + t.core_width) / 8 {
                        covered[cy * (w / 8) + cx] += 1;
                    }
                }
            }
            assert!(covered.iter().all(|&c| c == 1), "cores overlap or leave cells out at {budget}");
            if budget == 10_000_000_000 {
                assert_eq!(tiles.len(), 1, "a frame that fits is one tile");
            } else {
                assert!(tiles.len() > 1);
            }
        }
        let e = plan_tiles(&arch, Precision::Fp32, w, h, margin, 1_000_000).unwrap_err().to_string();
        assert!(e.contains("1 MB") && e.contains("--max-memory"), "{e}");
    }
}
