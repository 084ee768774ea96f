//! Custom candle ops with their own backward passes: GELU (erf form), the
//! normalisation step of layer norm, and softmax over the last dimension.
//! candle's fused layer norm and `softmax_last_dim` return no gradient, and
//! the composite forms make one pass and one allocation per element-wise op
//! (7 forward and about twice that backward for a layer norm); these make one.
//!
//! GELU:
//! candle's `gelu_erf` calls libm's scalar `erff` per element in the forward
//! and again in the backward pass, about a tenth of a training step here;
//! this evaluates erf with Abramowitz & Stegun 7.1.26 (absolute error below
//! 1.5e-7, under f32 rounding at these magnitudes) and exp with the Cephes
//! polynomial, in plain arithmetic the compiler vectorises.

use candle_core::{CpuStorage, CustomOp1, CustomOp2, D, Layout, Result, Shape, Tensor};

/// e^x for x <= 0 (clamped at -87, below which the callers need 0 anyway).
#[inline(always)]
fn exp_nonpositive(x: f32) -> f32 {
    let x = x.max(-87.0);
    // round to nearest with the 1.5·2^23 trick (no libm call, vectorises)
    let n = (x * std::f32::consts::LOG2_E + 12_582_912.0) - 12_582_912.0;
    let r = x - n * 0.693_359_4 + n * 2.121_944_4e-4;
    let mut p = 1.987_569_1e-4f32;
    p = p * r + 1.398_199_9e-3;
    p = p * r + 8.333_452e-3;
    p = p * r + 4.166_579_6e-2;
    p = p * r + 0.166_666_65;
    p = p * r + 0.5;
    let er = p * r * r + r + 1.0;
    er * f32::from_bits(((n as i32 + 127) as u32) << 23)
}

/// (1 + erf(x/√2)) and e^{-x²/2}, for GELU and its derivative.
#[inline(always)]
fn cdf2_and_gauss(x: f32) -> (f32, f32) {
    let z = x.abs() * std::f32::consts::FRAC_1_SQRT_2;
    let t = 1.0 / (1.0 + 0.327_591_1 * z);
    let poly = ((((1.061_405_4 * t - 1.453_152) * t + 1.421_413_8) * t - 0.284_496_74) * t + 0.254_829_6) * t;
    let g = exp_nonpositive(-z * z);
    let tail = poly * g; // 1 - erf(|x|/√2)
    (if x >= 0.0 { 2.0 - tail } else { tail }, g)
}

fn map(storage: &CpuStorage, layout: &Layout, f: fn(f32) -> f32, name: &str) -> Result<(CpuStorage, Shape)> {
    let (xs, _) = rows(storage, layout, name)?;
    let out: Vec<f32> = xs.iter().map(|&x| f(x)).collect();
    Ok((CpuStorage::F32(out), layout.shape().clone()))
}

struct Gelu;
struct GeluGrad;

impl CustomOp1 for Gelu {
    fn name(&self) -> &'static str {
        "gelu-fast-erf"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> Result<(CpuStorage, Shape)> {
        map(storage, layout, |x| 0.5 * x * cdf2_and_gauss(x).0, self.name())
    }

    fn bwd(&self, arg: &Tensor, _res: &Tensor, grad_res: &Tensor) -> Result<Option<Tensor>> {
        Ok(Some(arg.apply_op1_no_bwd(&GeluGrad)?.mul(grad_res)?))
    }
}

impl CustomOp1 for GeluGrad {
    fn name(&self) -> &'static str {
        "gelu-fast-erf-grad"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> Result<(CpuStorage, Shape)> {
        // d/dx x·Φ(x) = Φ(x) + x·φ(x)
        map(
            storage,
            layout,
            |x| {
                let (c2, g) = cdf2_and_gauss(x);
                0.5 * c2 + x * g * 0.398_942_3
            },
            self.name(),
        )
    }
}

/// GELU, erf form, with a gradient (same values as `Tensor::gelu_erf` to f32 rounding).
pub fn gelu(x: &Tensor) -> Result<Tensor> {
    x.contiguous()?.apply_op1(Gelu)
}

/// The rows (last dimension) of a contiguous f32 tensor.
fn rows<'a>(storage: &'a CpuStorage, layout: &Layout, name: &str) -> Result<(&'a [f32], usize)> {
    let CpuStorage::F32(vs) = storage else {
        candle_core::bail!("{name}: f32 only");
    };
    let Some((a, b)) = layout.contiguous_offsets() else {
        candle_core::bail!("{name}: input must be contiguous");
    };
    let d = layout.dims().last().copied().unwrap_or(1).max(1);
    Ok((&vs[a..b], d))
}

/// (x − mean) / √(var + ε) over the last dimension.
struct Normalise {
    eps: f32,
}
/// Its gradient: dx = (g − mean(g) − x̂·mean(g·x̂)) / σ, from (x, g).
struct NormaliseGrad {
    eps: f32,
}

fn mean_inv_std(row: &[f32], eps: f32) -> (f32, f32) {
    let n = row.len() as f32;
    let mean = row.iter().sum::<f32>() / n;
    let var = row.iter().map(|v| (v - mean) * (v - mean)).sum::<f32>() / n;
    (mean, 1.0 / (var + eps).sqrt())
}

impl CustomOp1 for Normalise {
    fn name(&self) -> &'static str {
        "normalise-last-dim"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> Result<(CpuStorage, Shape)> {
        let (xs, d) = rows(storage, layout, self.name())?;
        let mut out = vec![0f32; xs.len()];
        for (row, o) in xs.chunks_exact(d).zip(out.chunks_exact_mut(d)) {
            let (mean, inv) = mean_inv_std(row, self.eps);
            for (v, y) in row.iter().zip(o.iter_mut()) {
                *y = (v - mean) * inv;
            }
        }
        Ok((CpuStorage::F32(out), layout.shape().clone()))
    }

    fn bwd(&self, arg: &Tensor, _res: &Tensor, grad_res: &Tensor) -> Result<Option<Tensor>> {
        Ok(Some(arg.apply_op2_no_bwd(&grad_res.contiguous()?, &NormaliseGrad { eps: self.eps })?))
    }
}

impl CustomOp2 for NormaliseGrad {
    fn name(&self) -> &'static str {
        "normalise-last-dim-grad"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout) -> Result<(CpuStorage, Shape)> {
        let (xs, d) = rows(s1, l1, self.name())?;
        let (gs, _) = rows(s2, l2, self.name())?;
        let mut out = vec![0f32; xs.len()];
        let n = d as f32;
        for ((row, g), o) in xs.chunks_exact(d).zip(gs.chunks_exact(d)).zip(out.chunks_exact_mut(d)) {
            let (mean, inv) = mean_inv_std(row, self.eps);
            let (mut gm, mut gx) = (0f32, 0f32);
            for (v, gv) in row.iter().zip(g) {
                gm += gv;
                gx += gv * (v - mean) * inv;
            }
            let (gm, gx) = (gm / n, gx / n);
            for ((v, gv), y) in row.iter().zip(g).zip(o.iter_mut()) {
                *y = (gv - gm - (v - mean) * inv * gx) * inv;
            }
        }
        Ok((CpuStorage::F32(out), l1.shape().clone()))
    }
}

/// Layer norm's normalisation (no affine), with a gradient.
pub fn normalise_last_dim(x: &Tensor, eps: f64) -> Result<Tensor> {
    x.contiguous()?.apply_op1(Normalise { eps: eps as f32 })
}

struct Softmax;

impl CustomOp1 for Softmax {
    fn name(&self) -> &'static str {
        "softmax-last-dim"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> Result<(CpuStorage, Shape)> {
        let (xs, d) = rows(storage, layout, self.name())?;
        let mut out = vec![0f32; xs.len()];
        for (row, o) in xs.chunks_exact(d).zip(out.chunks_exact_mut(d)) {
            let max = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            let mut sum = 0f32;
            for (v, y) in row.iter().zip(o.iter_mut()) {
                *y = exp_nonpositive(v - max);
                sum += *y;
            }
            let inv = 1.0 / sum;
            for y in o.iter_mut() {
                *y *= inv;
            }
        }
        Ok((CpuStorage::F32(out), layout.shape().clone()))
    }

    fn bwd(&self, _arg: &Tensor, res: &Tensor, grad_res: &Tensor) -> Result<Option<Tensor>> {
        // dx = y ⊙ (g − Σ g ⊙ y)
        let gy = grad_res.mul(res)?;
        Ok(Some(gy.broadcast_sub(&gy.sum_keepdim(D::Minus1)?.broadcast_mul(res)?)?))
    }
}

/// Softmax over the last dimension, with a gradient.
pub fn softmax_last_dim(x: &Tensor) -> Result<Tensor> {
    x.contiguous()?.apply_op1(Softmax)
}
