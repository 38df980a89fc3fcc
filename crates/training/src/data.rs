//! The data pipeline: a background thread generates the batches of steps `start..end` in order and
//! hands them over through a bounded channel. Batch `s` holds images `s·B … s·B + B − 1` of the
//! generator's seed, so any step's batch is known without replaying earlier ones (exact resume).

use anyhow::Result;
use std::sync::mpsc::{sync_channel, Receiver};
use std::thread::JoinHandle;
use std::time::Instant;
use superpoint_net::loss::{cell_labels, cell_valid, keypoint_map, LabelTies};
use superpoint_net::tch::{Kind, Tensor};
use synthetic_shapes::{generate, GeneratorConfig, Sample};

/// The images of one step.
pub struct Batch {
    pub step: u64,
    pub samples: Vec<Sample>,
    /// Seconds the generator spent on this batch.
    pub gen_seconds: f64,
}

/// The detector targets of a batch: images `[B, 1, H, W]` in `[0, 1]`, cell labels `[B, Hc, Wc]`
/// (int64; ties → smallest in-cell index) and cell validity `[B, Hc, Wc]`.
pub fn tensors(batch: &Batch) -> (Tensor, Tensor, Tensor) {
    let (w, h) = batch.samples[0].image.dimensions();
    let (w, h) = (w as usize, h as usize);
    let n = batch.samples.len() as i64;
    let pixels: Vec<f32> = batch.samples.iter().flat_map(|s| s.image.as_raw().iter().copied()).collect();
    let images = Tensor::from_slice(&pixels).view([n, 1, h as i64, w as i64]);
    let maps: Vec<Tensor> = batch.samples.iter().map(|s| keypoint_map(&s.keypoints, w, h)).collect();
    let labels = cell_labels(&Tensor::stack(&maps, 0), LabelTies::First);
    let valid: Vec<f32> = batch
        .samples
        .iter()
        .flat_map(|s| match &s.valid_mask {
            Some(m) => m.iter().map(|&b| if b { 1.0 } else { 0.0 }).collect::<Vec<f32>>(),
            None => vec![1.0; w * h],
        })
        .collect();
    let valid = cell_valid(&Tensor::from_slice(&valid).view([n, h as i64, w as i64]).to_kind(Kind::Float));
    (images, labels, valid)
}

/// Generate batch `step` (images in index order).
pub fn make_batch(cfg: &GeneratorConfig, seed: u64, batch: usize, step: u64) -> Result<Batch> {
    let t = Instant::now();
    let first = step * batch as u64;
    let samples =
        (first..first + batch as u64).map(|i| generate(cfg, seed, i)).collect::<Result<Vec<_>>>()?;
    Ok(Batch { step, samples, gen_seconds: t.elapsed().as_secs_f64() })
}

/// A background producer of `make(step)` for `step` in `start..end`, in order, at most `capacity`
/// results waiting (a bounded channel). The first error stops it and is returned by
/// [`Prefetch::next`]. Dropping it stops the thread.
pub struct Prefetch<T> {
    rx: Option<Receiver<Result<T>>>,
    handle: Option<JoinHandle<()>>,
}

impl<T: Send + 'static> Prefetch<T> {
    pub fn start<F>(start: u64, end: u64, capacity: usize, make: F) -> Prefetch<T>
    where
        F: Fn(u64) -> Result<T> + Send + 'static,
    {
        let (tx, rx) = sync_channel(capacity.max(1));
        let handle = std::thread::Builder::new()
            .name("data-producer".into())
            .spawn(move || {
                for step in start..end {
                    let r = make(step);
                    let failed = r.is_err();
                    if tx.send(r).is_err() || failed {
                        return;
                    }
                }
            })
            .expect("spawning the data thread");
        Prefetch { rx: Some(rx), handle: Some(handle) }
    }

    /// The next result (blocks until it is ready).
    pub fn next(&self) -> Result<T> {
        let rx = self.rx.as_ref().expect("receiver present until drop");
        rx.recv().map_err(|_| anyhow::anyhow!("the data thread stopped early"))?
    }
}

impl<T> Drop for Prefetch<T> {
    fn drop(&mut self) {
        // Dropping the receiver makes a blocked `send` fail, so the thread ends.
        self.rx.take();
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// The shapes batches of steps `start..end` of a MagicPoint run, generated ahead.
pub fn shapes_producer(
    cfg: GeneratorConfig,
    seed: u64,
    batch: usize,
    start: u64,
    end: u64,
    capacity: usize,
) -> Prefetch<Batch> {
    Prefetch::start(start, end, capacity, move |step| make_batch(&cfg, seed, batch, step))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prefetch_yields_in_order_and_stops_at_the_first_error() {
        let p = Prefetch::start(3, 7, 2, |s| if s == 5 { anyhow::bail!("bad {s}") } else { Ok(s * 10) });
        assert_eq!(p.next().unwrap(), 30);
        assert_eq!(p.next().unwrap(), 40);
        assert!(p.next().unwrap_err().to_string().contains("bad 5"));
        assert!(p.next().is_err());
    }
}
