//! Network timings for `gapless bench`: the forward pass over the windows of a
//! 2000-frame take and one training step, with fresh weights (speed does not
//! depend on their values). `tools/torch_rgn_tpr_bench.py` times the same
//! network, shapes and batch sizes in PyTorch for the comparison in
//! `docs/benchmarks.md`.

use super::ModelMeta;
use super::rgn_tpr::{self, RgnTpr, Variant};
use candle_core::{DType, Device, Tensor};
use candle_nn::{AdamW, Optimizer, ParamsAdamW, VarBuilder, VarMap};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::time::Instant;

/// Windows the fill runs for a 2000-frame 120 Hz take: 4 phases of 500
/// canonical frames, hop 32 → 15 + 1 windows each (see `fill.rs`), minus the
/// ones no gap touches; 62 as in the measurement.
pub const TAKE_WINDOWS: usize = 62;
/// Windows per forward pass in the fill.
pub const FILL_BATCH: usize = 32;
/// Windows per training step.
pub const TRAIN_BATCH: usize = 16;

pub struct NetworkTimings {
    pub parameters: usize,
    /// Best of `repeats` forward passes over [`TAKE_WINDOWS`] windows, seconds.
    pub take_forward_s: f64,
    /// Mean training step (forward, loss, backward, AdamW), seconds.
    pub train_step_s: f64,
}

fn random_batch(rng: &mut StdRng, b: usize, t: usize, j: usize) -> candle_core::Result<(Tensor, Tensor, Tensor)> {
    let dev = Device::Cpu;
    let truth: Vec<f32> = (0..b * t * j * 3).map(|_| rng.random_range(-1.0..1.0)).collect();
    let m: Vec<f32> = (0..b * t * j).map(|_| if rng.random::<f64>() < 0.8 { 1.0 } else { 0.0 }).collect();
    let x: Vec<f32> = truth.iter().enumerate().map(|(i, v)| v * m[i / 3]).collect();
    Ok((
        Tensor::from_vec(x, (b, t, j, 3), &dev)?,
        Tensor::from_vec(m, (b, t, j), &dev)?,
        Tensor::from_vec(truth, (b, t, j, 3), &dev)?,
    ))
}

/// Time the network of `meta` (its configuration and layout) as `variant`.
pub fn time_network(meta: &ModelMeta, variant: Variant, repeats: usize) -> candle_core::Result<NetworkTimings> {
    let dev = Device::Cpu;
    let mut cfg = meta.config.clone();
    cfg.variant = variant;
    let varmap = VarMap::new();
    let model = RgnTpr::load(VarBuilder::from_varmap(&varmap, DType::F32, &dev), &cfg, &meta.layout)?;
    let parameters = varmap.all_vars().iter().map(|v| v.elem_count()).sum();
    // the forward pass as a fill runs it: the same weights as plain tensors
    // (a fill loads them from safetensors), so nothing tracks a gradient
    let plain = {
        let vars = varmap.data().lock().map_err(|_| candle_core::Error::Msg("weights lock poisoned".into()))?;
        vars.iter().map(|(k, v)| (k.clone(), v.as_tensor().detach())).collect()
    };
    let inference = RgnTpr::load(VarBuilder::from_tensors(plain, DType::F32, &dev), &cfg, &meta.layout)?;
    let (t, j) = (cfg.window, cfg.joints);
    let mut rng = StdRng::seed_from_u64(7);
    let mut chunks = Vec::new();
    let mut left = TAKE_WINDOWS;
    while left > 0 {
        let b = left.min(FILL_BATCH);
        let (x, m, _) = random_batch(&mut rng, b, t, j)?;
        chunks.push((x, m));
        left -= b;
    }
    let mut take_forward_s = f64::INFINITY;
    for _ in 0..repeats.max(1) {
        let t0 = Instant::now();
        for (x, m) in &chunks {
            let rec = inference.reconstruct(x, m)?;
            // read the result out, as the fill does
            let _: Vec<f32> = rec.flatten_all()?.to_vec1()?;
        }
        take_forward_s = take_forward_s.min(t0.elapsed().as_secs_f64());
    }
    let bones: Vec<(usize, usize)> = (1..j).map(|c| (c, c - 1)).collect();
    let mut opt = AdamW::new(varmap.all_vars(), ParamsAdamW { lr: 1e-4, ..Default::default() })?;
    let (x, m, truth) = random_batch(&mut rng, TRAIN_BATCH, t, j)?;
    let mut step = || -> candle_core::Result<()> {
        let rec = model.reconstruct(&x, &m)?;
        let (l, _, _) = rgn_tpr::loss(&rec, &truth, &m, &bones, 1.0)?;
        opt.backward_step(&l)?;
        let _ = l.to_scalar::<f32>()?;
        Ok(())
    };
    step()?; // warm-up
    let steps = repeats.max(1) * 2;
    let t0 = Instant::now();
    for _ in 0..steps {
        step()?;
    }
    let train_step_s = t0.elapsed().as_secs_f64() / steps as f64;
    Ok(NetworkTimings { parameters, take_forward_s, train_step_s })
}

/// Seconds `adapt-to-take` takes to fine-tune for `steps` steps on `take`
/// (the fine-tune alone: no probe, no fill).
pub fn time_adapt(take: &crate::domain::Take, steps: usize) -> Result<f64, crate::fill::FillError> {
    use super::adapt::{AdaptFill, Budget};
    let cancel = std::sync::atomic::AtomicBool::new(false);
    let progress = crate::fill::Progress { report: &|_| {}, cancel: &cancel };
    let fine_tune = AdaptFill { budget: Budget::Steps(steps), ..Default::default() };
    let t0 = Instant::now();
    fine_tune.adapt(take, &progress)?;
    Ok(t0.elapsed().as_secs_f64())
}
