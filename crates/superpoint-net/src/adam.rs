//! Adam (PyTorch's update rule, no weight decay) whose state — step count and both moment
//! estimates of every trainable variable — can be saved and restored exactly, so a resumed run
//! continues bit for bit. (`tch::nn::Optimizer` keeps its state inside libtorch, out of reach.)
//! The optimiser of every training stage, inside [`crate::Trainer`].

use crate::SuperPointNet;
use anyhow::{bail, Context, Result};
use std::path::Path;
use tch::{Kind, Tensor};

/// `β₁ = 0.9, β₂ = 0.999, ε = 1e-8`, as `torch.optim.Adam`.
pub struct Adam {
    pub lr: f64,
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
    /// Steps taken.
    pub t: u64,
    /// Trainable variables, sorted by name, with their first and second moments.
    vars: Vec<(String, Tensor, Tensor, Tensor)>,
}

impl Adam {
    pub fn new(net: &SuperPointNet, lr: f64) -> Adam {
        let mut named: Vec<(String, Tensor)> =
            net.vs.variables().into_iter().filter(|(_, t)| t.requires_grad()).collect();
        named.sort_by(|a, b| a.0.cmp(&b.0));
        let vars = named
            .into_iter()
            .map(|(n, t)| {
                let (m, v) = (t.zeros_like().detach(), t.zeros_like().detach());
                (n, t, m, v)
            })
            .collect();
        Adam { lr, beta1: 0.9, beta2: 0.999, eps: 1e-8, t: 0, vars }
    }

    /// Clear every variable's gradient.
    pub fn zero_grad(&mut self) {
        for (_, p, _, _) in &mut self.vars {
            p.zero_grad();
        }
    }

    /// One update from the current gradients:
    /// `m ← β₁m + (1−β₁)g`, `v ← β₂v + (1−β₂)g²`, `p ← p − lr/(1−β₁ᵗ) · m / (√v/√(1−β₂ᵗ) + ε)`.
    pub fn step(&mut self) {
        self.t += 1;
        let bc1 = 1.0 - self.beta1.powi(self.t as i32);
        let bc2 = 1.0 - self.beta2.powi(self.t as i32);
        tch::no_grad(|| {
            for (_, p, m, v) in &mut self.vars {
                let g = p.grad();
                if !g.defined() {
                    continue;
                }
                let _ = m.g_mul_scalar_(self.beta1).g_add_(&(&g * (1.0 - self.beta1)));
                let _ = v.g_mul_scalar_(self.beta2).g_add_(&(&g * &g * (1.0 - self.beta2)));
                let denom = v.sqrt() / bc2.sqrt() + self.eps;
                let _ = p.g_sub_(&(&*m / denom * (self.lr / bc1)));
            }
        });
    }

    /// Moments as named tensors (`m.<var>`, `v.<var>`).
    pub fn state_tensors(&self) -> Vec<(String, Tensor)> {
        let mut out = Vec::with_capacity(2 * self.vars.len());
        for (n, _, m, v) in &self.vars {
            out.push((format!("m.{n}"), m.shallow_clone()));
            out.push((format!("v.{n}"), v.shallow_clone()));
        }
        out
    }

    /// Write the moments ([`Adam::state_tensors`]) to the safetensors file `path`, atomically.
    pub fn save_state(&self, path: &Path) -> Result<()> {
        crate::weights::write_safetensors(path, &self.state_tensors())
    }

    /// Restore the moments from a file written by [`Adam::save_state`] and the step count `t`.
    pub fn load_state(&mut self, path: &Path, t: u64) -> Result<()> {
        let tensors = crate::weights::read_safetensors(path)?;
        if tensors.len() != 2 * self.vars.len() {
            bail!("{}: {} tensors, expected {}", path.display(), tensors.len(), 2 * self.vars.len());
        }
        tch::no_grad(|| -> Result<()> {
            for (n, _, m, v) in &mut self.vars {
                for (prefix, dst) in [("m", &mut *m), ("v", &mut *v)] {
                    let key = format!("{prefix}.{n}");
                    let src =
                        tensors.get(&key).with_context(|| format!("{}: missing {key}", path.display()))?;
                    if src.size() != dst.size() {
                        bail!(
                            "{}: {key} has shape {:?}, expected {:?}",
                            path.display(),
                            src.size(),
                            dst.size()
                        );
                    }
                    dst.copy_(&src.to_kind(Kind::Float));
                }
            }
            Ok(())
        })?;
        self.t = t;
        Ok(())
    }
}
