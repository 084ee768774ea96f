//! Custom candle ops with their own backward passes: GELU (erf form), layer
//! norm (and its normalisation step alone), l2-normalisation over the last
//! dimension, the softmax rows the attention op uses, a bias's row sums, and the local graph encoder's message
//! passing over skeleton edges (eqs 3.3–3.4).
//! candle's fused layer norm and `softmax_last_dim` return no gradient, and
//! the composite forms make one pass and one allocation per element-wise op
//! (7 forward and about twice that backward for a layer norm); these make one.
//! The loops are compiled for AVX-512, AVX2 and baseline x86-64 and chosen
//! at run time (`simd_fn!`). `tests/model.rs` checks each op's values and
//! gradients against candle's composite form.
//!
//! GELU:
//! candle's `gelu_erf` calls libm's scalar `erff` per element in the forward
//! and again in the backward pass, about a tenth of a training step here;
//! this evaluates erf with Abramowitz & Stegun 7.1.26 (absolute error below
//! 1.5e-7, under f32 rounding at these magnitudes) and exp with the Cephes
//! polynomial, in plain arithmetic the compiler vectorises.

use candle_core::{CpuStorage, CustomOp1, CustomOp2, CustomOp3, Layout, Result, Shape, Tensor};

/// e^x for x <= 0 (clamped at -87, below which the callers need 0 anyway).
#[inline(always)]
fn exp_nonpositive(x: f32) -> f32 {
    let x = x.max(-87.0);
    // round to nearest with the 1.5·2^23 trick (no libm call, vectorises):
    // t's low mantissa bits hold the integer n in two's complement
    let t = x * std::f32::consts::LOG2_E + 12_582_912.0;
    let n = t - 12_582_912.0;
    let r = x - n * 0.693_359_4 + n * 2.121_944_4e-4;
    let mut p = 1.987_569_1e-4f32;
    p = p * r + 1.398_199_9e-3;
    p = p * r + 8.333_452e-3;
    p = p * r + 4.166_579_6e-2;
    p = p * r + 0.166_666_65;
    p = p * r + 0.5;
    let er = p * r * r + r + 1.0;
    // 2^n from those bits (n >= -126 after the clamp), without a float-to-int
    // conversion, which would not vectorise
    er * f32::from_bits(t.to_bits().wrapping_add(127) << 23)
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

/// Define `fn $name(args)` that runs its body compiled for the widest vector
/// unit this CPU has. The build targets baseline x86-64, which every user's
/// machine runs, so without this the loops below vectorise for 4-wide SSE2
/// only; the body is repeated in AVX-512 and AVX2 functions chosen at run
/// time (a shared closure would not be inlined into them, and so would not
/// get their instructions).
macro_rules! simd_fn {
    ($(#[$m:meta])* fn $name:ident($($a:ident: $t:ty),* $(,)?) $body:block) => {
        $(#[$m])*
        fn $name($($a: $t),*) {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f,avx2,fma")]
                unsafe fn avx512($($a: $t),*) $body
                #[target_feature(enable = "avx2,fma")]
                unsafe fn avx2($($a: $t),*) $body
                if std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
                {
                    // SAFETY: the CPU supports AVX-512F, AVX2 and FMA (checked just above).
                    return unsafe { avx512($($a),*) };
                }
                if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                    // SAFETY: the CPU supports AVX2 and FMA (checked on the line above).
                    return unsafe { avx2($($a),*) };
                }
            }
            $body
        }
    };
}

/// Sum in 8 independent lanes: a strict left-to-right f32 sum cannot be
/// vectorised (that would change the order of the additions).
#[inline(always)]
fn lanes_sum(xs: &[f32]) -> f32 {
    let mut acc = [0f32; 8];
    let chunks = xs.chunks_exact(8);
    let tail: f32 = chunks.remainder().iter().sum();
    for c in chunks {
        for i in 0..8 {
            acc[i] += c[i];
        }
    }
    acc.iter().sum::<f32>() + tail
}

/// Σ a_i b_i in 8 lanes.
#[inline(always)]
fn lanes_dot(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0f32; 8];
    let n = a.len().min(b.len());
    let whole = n - n % 8;
    for (ca, cb) in a[..whole].chunks_exact(8).zip(b[..whole].chunks_exact(8)) {
        for i in 0..8 {
            acc[i] += ca[i] * cb[i];
        }
    }
    let tail: f32 = a[whole..n].iter().zip(&b[whole..n]).map(|(x, y)| x * y).sum();
    acc.iter().sum::<f32>() + tail
}

#[inline(always)]
fn lanes_max(xs: &[f32]) -> f32 {
    let mut acc = [f32::NEG_INFINITY; 8];
    let chunks = xs.chunks_exact(8);
    let tail = chunks.remainder().iter().copied().fold(f32::NEG_INFINITY, f32::max);
    for c in chunks {
        for i in 0..8 {
            acc[i] = if c[i] > acc[i] { c[i] } else { acc[i] };
        }
    }
    acc.iter().copied().fold(tail, f32::max)
}

simd_fn! {
    /// out = GELU(x)
    fn gelu_kernel(xs: &[f32], out: &mut [f32]) {
        for (y, &x) in out.iter_mut().zip(xs) {
            *y = 0.5 * x * cdf2_and_gauss(x).0;
        }
    }
}

simd_fn! {
    /// out = g · GELU'(x), where d/dx x·Φ(x) = Φ(x) + x·φ(x)
    fn gelu_grad_kernel(xs: &[f32], gs: &[f32], out: &mut [f32]) {
        for ((y, &x), &g) in out.iter_mut().zip(xs).zip(gs) {
            let (c2, gauss) = cdf2_and_gauss(x);
            *y = g * (0.5 * c2 + x * gauss * 0.398_942_3);
        }
    }
}

simd_fn! {
    /// Each row of d: (x − mean) / √(var + ε)
    fn normalise_kernel(xs: &[f32], d: usize, eps: f32, out: &mut [f32]) {
        for (row, o) in xs.chunks_exact(d).zip(out.chunks_exact_mut(d)) {
            let (mean, inv) = mean_inv_std(row, eps);
            for (v, y) in row.iter().zip(o.iter_mut()) {
                *y = (v - mean) * inv;
            }
        }
    }
}

simd_fn! {
    /// Each row of d: (x − mean) / √(var + ε) · w + b
    fn layer_norm_kernel(xs: &[f32], w: &[f32], b: &[f32], eps: f32, out: &mut [f32]) {
        let d = w.len();
        for (row, o) in xs.chunks_exact(d).zip(out.chunks_exact_mut(d)) {
            let (mean, inv) = mean_inv_std(row, eps);
            for (((v, y), wv), bv) in row.iter().zip(o.iter_mut()).zip(w).zip(b) {
                *y = (v - mean) * inv * wv + bv;
            }
        }
    }
}

simd_fn! {
    /// dx = (g − mean(g) − x̂·mean(g·x̂)) / σ per row
    fn normalise_grad_kernel(xs: &[f32], gs: &[f32], d: usize, eps: f32, out: &mut [f32]) {
        let n = d as f32;
        for ((row, g), o) in xs.chunks_exact(d).zip(gs.chunks_exact(d)).zip(out.chunks_exact_mut(d)) {
            let (mean, inv) = mean_inv_std(row, eps);
            let gm = lanes_sum(g) / n;
            let gx = (lanes_dot(g, row) - mean * gm * n) * inv / n;
            for ((v, gv), y) in row.iter().zip(g).zip(o.iter_mut()) {
                *y = (gv - gm - (v - mean) * inv * gx) * inv;
            }
        }
    }
}

simd_fn! {
    /// Softmax of each row of d
    fn softmax_kernel(xs: &[f32], d: usize, out: &mut [f32]) {
        for (row, o) in xs.chunks_exact(d).zip(out.chunks_exact_mut(d)) {
            let max = lanes_max(row);
            for (v, y) in row.iter().zip(o.iter_mut()) {
                *y = exp_nonpositive(v - max);
            }
            let inv = 1.0 / lanes_sum(o);
            for y in o.iter_mut() {
                *y *= inv;
            }
        }
    }
}

simd_fn! {
    /// dx = y ⊙ (g − Σ g ⊙ y) per row of d
    fn softmax_grad_kernel(ys: &[f32], gs: &[f32], d: usize, out: &mut [f32]) {
        for ((y, g), o) in ys.chunks_exact(d).zip(gs.chunks_exact(d)).zip(out.chunks_exact_mut(d)) {
            let s = lanes_dot(g, y);
            for ((yv, gv), ov) in y.iter().zip(g).zip(o.iter_mut()) {
                *ov = yv * (gv - s);
            }
        }
    }
}

simd_fn! {
    /// Each row of d divided by √(|row|² + ε)
    fn l2_kernel(xs: &[f32], d: usize, eps: f32, out: &mut [f32]) {
        for (row, o) in xs.chunks_exact(d).zip(out.chunks_exact_mut(d)) {
            let inv = 1.0 / (lanes_dot(row, row) + eps).sqrt();
            for (v, y) in row.iter().zip(o.iter_mut()) {
                *y = v * inv;
            }
        }
    }
}

simd_fn! {
    /// dx = (g − y·(g·y)) / √(|x|² + ε) per row, y = x / √(|x|² + ε)
    fn l2_grad_kernel(xs: &[f32], gs: &[f32], d: usize, eps: f32, out: &mut [f32]) {
        for ((row, g), o) in xs.chunks_exact(d).zip(gs.chunks_exact(d)).zip(out.chunks_exact_mut(d)) {
            let inv = 1.0 / (lanes_dot(row, row) + eps).sqrt();
            let gy = lanes_dot(g, row) * inv;
            for ((v, gv), y) in row.iter().zip(g).zip(o.iter_mut()) {
                *y = (gv - v * inv * gy) * inv;
            }
        }
    }
}

simd_fn! {
    /// The bias's gradient: the sum of each block's rows of g
    fn column_sums_kernel(gs: &[f32], d: usize, groups: usize, out: &mut [f32]) {
        let block = gs.len() / groups.max(1);
        for (gb, o) in gs.chunks_exact(block).zip(out.chunks_exact_mut(d)) {
            for row in gb.chunks_exact(d) {
                for (y, v) in o.iter_mut().zip(row) {
                    *y += v;
                }
            }
        }
    }
}

simd_fn! {
    /// out += b row by row (b: groups of d, one per block of out's rows),
    /// then GELU if `gelu` (a loop-invariant branch the compiler hoists).
    fn add_rows_kernel(bs: &[f32], d: usize, gelu: bool, out: &mut [f32]) {
        let block = out.len() / (bs.len() / d).max(1);
        for (ob, b) in out.chunks_exact_mut(block).zip(bs.chunks_exact(d)) {
            for o in ob.chunks_exact_mut(d) {
                for (y, bv) in o.iter_mut().zip(b) {
                    let x = *y + bv;
                    *y = if gelu { 0.5 * x * cdf2_and_gauss(x).0 } else { x };
                }
            }
        }
    }
}

/// out += b for each row of out (…, d), then GELU if `gelu`: b holds one or
/// more groups of d, one per equal block of out's rows.
pub(super) fn add_rows(bs: &[f32], d: usize, gelu: bool, out: &mut [f32]) {
    add_rows_kernel(bs, d, gelu, out)
}

/// Softmax of each row of d, from xs into out.
pub(super) fn softmax_rows(xs: &[f32], d: usize, out: &mut [f32]) {
    softmax_kernel(xs, d, out)
}

/// The softmax's input gradient from its output ys and output gradient gs.
pub(super) fn softmax_grad_rows(ys: &[f32], gs: &[f32], d: usize, out: &mut [f32]) {
    softmax_grad_kernel(ys, gs, d, out)
}

/// The rows (last dimension) of a contiguous f32 tensor.
pub(super) fn rows<'a>(storage: &'a CpuStorage, layout: &Layout, name: &str) -> Result<(&'a [f32], usize)> {
    let CpuStorage::F32(vs) = storage else {
        candle_core::bail!("{name}: f32 only");
    };
    let Some((a, b)) = layout.contiguous_offsets() else {
        candle_core::bail!("{name}: input must be contiguous");
    };
    let d = layout.dims().last().copied().unwrap_or(1).max(1);
    Ok((&vs[a..b], d))
}

/// A new tensor of x's shape, filled by `kernel(rows of x, row length, out)`.
fn map_rows(
    storage: &CpuStorage,
    layout: &Layout,
    name: &str,
    kernel: impl FnOnce(&[f32], usize, &mut [f32]),
) -> Result<(CpuStorage, Shape)> {
    let (xs, d) = rows(storage, layout, name)?;
    let mut out = vec![0f32; xs.len()];
    kernel(xs, d, &mut out);
    Ok((CpuStorage::F32(out), layout.shape().clone()))
}

/// The same for two same-shaped inputs (a value and a gradient).
fn map_rows2(
    s1: &CpuStorage,
    l1: &Layout,
    s2: &CpuStorage,
    l2: &Layout,
    name: &str,
    kernel: impl FnOnce(&[f32], &[f32], usize, &mut [f32]),
) -> Result<(CpuStorage, Shape)> {
    let (xs, gs, d) = two_rows(s1, l1, s2, l2, name)?;
    let mut out = vec![0f32; xs.len()];
    kernel(xs, gs, d, &mut out);
    Ok((CpuStorage::F32(out), l1.shape().clone()))
}

/// Two same-shaped contiguous f32 tensors, as rows.
fn two_rows<'a>(
    s1: &'a CpuStorage,
    l1: &Layout,
    s2: &'a CpuStorage,
    l2: &Layout,
    name: &str,
) -> Result<(&'a [f32], &'a [f32], usize)> {
    let (a, d) = rows(s1, l1, name)?;
    let (b, _) = rows(s2, l2, name)?;
    if a.len() != b.len() {
        candle_core::bail!("{name}: operands differ in size ({} and {})", a.len(), b.len());
    }
    Ok((a, b, d))
}

struct Gelu;
/// g · GELU'(x), from (x, g).
struct GeluGrad;

impl CustomOp1 for Gelu {
    fn name(&self) -> &'static str {
        "gelu-fast-erf"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> Result<(CpuStorage, Shape)> {
        map_rows(storage, layout, self.name(), |xs, _, out| gelu_kernel(xs, out))
    }

    fn bwd(&self, arg: &Tensor, _res: &Tensor, grad_res: &Tensor) -> Result<Option<Tensor>> {
        Ok(Some(arg.apply_op2_no_bwd(&grad_res.contiguous()?, &GeluGrad)?))
    }
}

impl CustomOp2 for GeluGrad {
    fn name(&self) -> &'static str {
        "gelu-fast-erf-grad"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout) -> Result<(CpuStorage, Shape)> {
        map_rows2(s1, l1, s2, l2, self.name(), |xs, gs, _, out| gelu_grad_kernel(xs, gs, out))
    }
}

/// GELU, erf form, with a gradient (same values as `Tensor::gelu_erf` to f32 rounding).
pub fn gelu(x: &Tensor) -> Result<Tensor> {
    x.contiguous()?.apply_op1(Gelu)
}

/// Which normalisation of each row (last dimension).
#[derive(Clone, Copy)]
enum RowNorm {
    /// (x − mean) / √(var + ε): layer norm's normalisation.
    Standardise,
    /// x / √(|x|² + ε): eq 3.5's l2-normalisation.
    L2,
}

struct RowNormalise {
    kind: RowNorm,
    eps: f32,
}
/// Its gradient, from (x, g).
struct RowNormaliseGrad {
    kind: RowNorm,
    eps: f32,
}

#[inline(always)]
fn mean_inv_std(row: &[f32], eps: f32) -> (f32, f32) {
    let n = row.len() as f32;
    let mean = lanes_sum(row) / n;
    // E[x²] − mean² loses digits when |mean| ≫ σ; the two-pass form does not
    let mut acc = [0f32; 8];
    let chunks = row.chunks_exact(8);
    let tail: f32 = chunks.remainder().iter().map(|v| (v - mean) * (v - mean)).sum();
    for c in chunks {
        for i in 0..8 {
            acc[i] += (c[i] - mean) * (c[i] - mean);
        }
    }
    let var = (acc.iter().sum::<f32>() + tail) / n;
    (mean, 1.0 / (var + eps).sqrt())
}

impl CustomOp1 for RowNormalise {
    fn name(&self) -> &'static str {
        match self.kind {
            RowNorm::Standardise => "normalise-last-dim",
            RowNorm::L2 => "l2-normalise-last-dim",
        }
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> Result<(CpuStorage, Shape)> {
        let kernel = match self.kind {
            RowNorm::Standardise => normalise_kernel,
            RowNorm::L2 => l2_kernel,
        };
        map_rows(storage, layout, self.name(), |xs, d, out| kernel(xs, d, self.eps, out))
    }

    fn bwd(&self, arg: &Tensor, _res: &Tensor, grad_res: &Tensor) -> Result<Option<Tensor>> {
        let grad = RowNormaliseGrad { kind: self.kind, eps: self.eps };
        Ok(Some(arg.apply_op2_no_bwd(&grad_res.contiguous()?, &grad)?))
    }
}

impl CustomOp2 for RowNormaliseGrad {
    fn name(&self) -> &'static str {
        match self.kind {
            RowNorm::Standardise => "normalise-last-dim-grad",
            RowNorm::L2 => "l2-normalise-last-dim-grad",
        }
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout) -> Result<(CpuStorage, Shape)> {
        let kernel = match self.kind {
            RowNorm::Standardise => normalise_grad_kernel,
            RowNorm::L2 => l2_grad_kernel,
        };
        map_rows2(s1, l1, s2, l2, self.name(), |xs, gs, d, out| kernel(xs, gs, d, self.eps, out))
    }
}

/// Layer norm with its affine step, one pass forward; the backward pass is
/// the normalisation's gradient of g·w, and the sums of g·x̂ and g for w and b.
struct LayerNorm {
    eps: f32,
}

impl CustomOp3 for LayerNorm {
    fn name(&self) -> &'static str {
        "layer-norm"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let (xs, d) = rows(s1, l1, self.name())?;
        let (w, _) = rows(s2, l2, self.name())?;
        let (b, _) = rows(s3, l3, self.name())?;
        if w.len() != d || b.len() != d {
            candle_core::bail!("{}: weight and bias must have the last dimension's {d} entries", self.name());
        }
        let mut out = vec![0f32; xs.len()];
        layer_norm_kernel(xs, w, b, self.eps, &mut out);
        Ok((CpuStorage::F32(out), l1.shape().clone()))
    }

    fn bwd(
        &self,
        x: &Tensor,
        w: &Tensor,
        _b: &Tensor,
        _res: &Tensor,
        g: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let d = w.elem_count();
        let gx = x.apply_op2_no_bwd(
            &g.broadcast_mul(w)?.contiguous()?,
            &RowNormaliseGrad { kind: RowNorm::Standardise, eps: self.eps },
        )?;
        let xn = x.apply_op1_no_bwd(&RowNormalise { kind: RowNorm::Standardise, eps: self.eps })?;
        let sums = ColumnSums { groups: 1 };
        let gw = (xn * g)?.apply_op1_no_bwd(&sums)?.reshape(d)?;
        let gb = g.contiguous()?.apply_op1_no_bwd(&sums)?.reshape(d)?;
        Ok((Some(gx), Some(gw), Some(gb)))
    }
}

/// Layer norm over the last dimension with weight and bias (each of that
/// dimension's size), with gradients for all three.
pub fn layer_norm(x: &Tensor, weight: &Tensor, bias: &Tensor, eps: f64) -> Result<Tensor> {
    x.contiguous()?.apply_op3(&weight.contiguous()?, &bias.contiguous()?, LayerNorm { eps: eps as f32 })
}

/// Layer norm's normalisation (no affine), with a gradient.
pub fn normalise_last_dim(x: &Tensor, eps: f64) -> Result<Tensor> {
    x.contiguous()?.apply_op1(RowNormalise { kind: RowNorm::Standardise, eps: eps as f32 })
}

/// x / √(|x|² + ε) over the last dimension, with a gradient.
pub fn l2_normalise_last_dim(x: &Tensor, eps: f64) -> Result<Tensor> {
    x.contiguous()?.apply_op1(RowNormalise { kind: RowNorm::L2, eps: eps as f32 })
}

/// A bias's gradient: the rows of g summed in `groups` blocks (candle's
/// gradient of a broadcast add is a general reduction over the leading
/// dimension, a tenth of a training step here).
struct ColumnSums {
    groups: usize,
}

impl CustomOp1 for ColumnSums {
    fn name(&self) -> &'static str {
        "column-sums"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> Result<(CpuStorage, Shape)> {
        let (gs, d) = rows(storage, layout, self.name())?;
        let mut out = vec![0f32; self.groups * d];
        column_sums_kernel(gs, d, self.groups, &mut out);
        Ok((CpuStorage::F32(out), Shape::from((self.groups, d))))
    }
}

/// The rows of g (…, d) summed in `groups` consecutive groups: (groups, d).
/// A bias's gradient; no gradient of its own.
pub(super) fn column_sums(g: &Tensor, groups: usize) -> Result<Tensor> {
    g.contiguous()?.apply_op1_no_bwd(&ColumnSums { groups })
}

/// Eqs 3.3–3.4's message passing inside each body part, in one pass:
/// out_i = Σ_j A_ij · ReLU(a_i · b_j · scale) · m_j over the skeleton edges
/// (i, j) of the part (A is 0 elsewhere, so only edges are visited). a, b
/// and m arrive packed side by side, abm (K·N, P, 3c) = [a | b | m] per
/// slot (one product with the three weight matrices side by side makes
/// them), rows k·N + n belonging to part k. The composite form builds every
/// P × P product with 10,240 tiny matrix products per batch and masks most
/// of them away.
struct PartMessages {
    /// Directed edges (i, j) of each part, both directions of each bone.
    edges: Vec<Vec<(usize, usize)>>,
    scale: f32,
}

impl PartMessages {
    /// The directed edges of the part that row `row` of `rows` belongs to.
    #[inline(always)]
    fn edges_of(&self, row: usize, rows: usize) -> &[(usize, usize)] {
        let per_part = (rows / self.edges.len().max(1)).max(1);
        &self.edges[(row / per_part).min(self.edges.len() - 1)]
    }
}

/// Edge (i, j) of one part row of the packed [a | b | m] (P slots of 3c):
/// a_i · b_j · scale (the edge weight before its ReLU), a_i, b_j and m_j.
#[inline(always)]
fn edge(slots: &[f32], i: usize, j: usize, c: usize, scale: f32) -> (f32, &[f32], &[f32], &[f32]) {
    let ai = &slots[i * 3 * c..i * 3 * c + c];
    let bj = &slots[j * 3 * c + c..j * 3 * c + 2 * c];
    let mj = &slots[j * 3 * c + 2 * c..(j + 1) * 3 * c];
    (lanes_dot(ai, bj) * scale, ai, bj, mj)
}

simd_fn! {
    fn part_messages_kernel(abm: &[f32], op: &PartMessages, p: usize, c: usize, out: &mut [f32]) {
        let rows = out.len() / (p * c);
        for (row, o) in out.chunks_exact_mut(p * c).enumerate() {
            let slots = &abm[row * p * 3 * c..(row + 1) * p * 3 * c];
            for &(i, j) in op.edges_of(row, rows) {
                let (e, _, _, mj) = edge(slots, i, j, c, op.scale);
                if e > 0.0 {
                    for (y, v) in o[i * c..(i + 1) * c].iter_mut().zip(mj) {
                        *y += e * v;
                    }
                }
            }
        }
    }
}

simd_fn! {
    /// The gradient of the packed [a | b | m] (K·N, P, 3c) from the output's
    /// gradient g (K·N, P, c).
    fn part_messages_grad_kernel(abm: &[f32], g: &[f32], op: &PartMessages, p: usize, c: usize, out: &mut [f32]) {
        let (rows, scale) = (g.len() / (p * c), op.scale);
        for (row, o) in out.chunks_exact_mut(p * 3 * c).enumerate() {
            let slots = &abm[row * p * 3 * c..(row + 1) * p * 3 * c];
            let base = row * p * c;
            for &(i, j) in op.edges_of(row, rows) {
                let (e, ai, bj, mj) = edge(slots, i, j, c, scale);
                if e > 0.0 {
                    let gi = &g[base + i * c..base + (i + 1) * c];
                    let ge = lanes_dot(gi, mj) * scale;
                    let (oi, oj) = (i * 3 * c, j * 3 * c);
                    for k in 0..c {
                        o[oi + k] += ge * bj[k];
                        o[oj + c + k] += ge * ai[k];
                        o[oj + 2 * c + k] += e * gi[k];
                    }
                }
            }
        }
    }
}

impl PartMessages {
    /// (rows, P, c) of the packed input.
    fn dims(&self, l: &Layout) -> Result<(usize, usize, usize)> {
        let (g, p, c3) = l.shape().dims3()?;
        if c3 % 3 != 0 {
            candle_core::bail!("part-messages: {c3} values per slot are not [a | b | m]");
        }
        if self.edges.is_empty() || g % self.edges.len() != 0 {
            candle_core::bail!("part-messages: {g} rows do not split into {} parts", self.edges.len());
        }
        if self.edges.iter().flatten().any(|&(i, j)| i >= p || j >= p) {
            candle_core::bail!("part-messages: an edge lies outside the part's {p} slots");
        }
        Ok((g, p, c3 / 3))
    }
}

impl CustomOp1 for PartMessages {
    fn name(&self) -> &'static str {
        "part-messages"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> Result<(CpuStorage, Shape)> {
        let (g, p, c) = self.dims(layout)?;
        let (abm, _) = rows(storage, layout, self.name())?;
        let mut out = vec![0f32; g * p * c];
        part_messages_kernel(abm, self, p, c, &mut out);
        Ok((CpuStorage::F32(out), Shape::from((g, p, c))))
    }

    fn bwd(&self, abm: &Tensor, _res: &Tensor, grad: &Tensor) -> Result<Option<Tensor>> {
        Ok(Some(abm.contiguous()?.apply_op2_no_bwd(&grad.contiguous()?, &PartMessagesGrad(self))?))
    }
}

struct PartMessagesGrad<'a>(&'a PartMessages);

impl CustomOp2 for PartMessagesGrad<'_> {
    fn name(&self) -> &'static str {
        "part-messages-grad"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout) -> Result<(CpuStorage, Shape)> {
        let (_, p, c) = self.0.dims(l1)?;
        let (abm, _) = rows(s1, l1, self.name())?;
        let (g, _) = rows(s2, l2, self.name())?;
        if abm.len() != 3 * g.len() {
            candle_core::bail!("{}: the packed [a | b | m] must be three times the gradient's size", self.name());
        }
        let mut out = vec![0f32; abm.len()];
        part_messages_grad_kernel(abm, g, self.0, p, c, &mut out);
        Ok((CpuStorage::F32(out), l1.shape().clone()))
    }
}

/// Σ_j A_ij · ReLU(a_i · b_j · scale) · m_j over each part's skeleton edges
/// (eqs 3.3–3.4), with gradients; abm (K·N, P, 3c) packs [a | b | m] per
/// slot, the result is (K·N, P, c). `edges[k]` are part k's undirected bones
/// as slot pairs.
pub fn part_messages(abm: &Tensor, edges: &[Vec<(usize, usize)>], scale: f64) -> Result<Tensor> {
    let directed = edges.iter().map(|es| es.iter().flat_map(|&(i, j)| [(i, j), (j, i)]).collect()).collect();
    abm.contiguous()?.apply_op1(PartMessages { edges: directed, scale: scale as f32 })
}

/// Eq 3.4's residual and ReLU, and the padding slots of each part zeroed:
/// out = ReLU(a + b) · present(slot), for a and b (K·N, P, c), where row
/// k·N + n belongs to part k. One pass instead of candle's add, ReLU and a
/// broadcast multiply (the last a slow strided broadcast).
struct MaskedResidualRelu {
    /// (K · P): 1 for a real joint, 0 for padding.
    present: Vec<f32>,
    parts: usize,
}

simd_fn! {
    fn masked_residual_relu_kernel(a: &[f32], b: &[f32], present: &[f32], rows_per_part: usize, c: usize, out: &mut [f32]) {
        let p = present.len() / (a.len() / c / rows_per_part).max(1);
        for (r, ((ar, br), o)) in a.chunks_exact(c).zip(b.chunks_exact(c)).zip(out.chunks_exact_mut(c)).enumerate() {
            let slot = (r / rows_per_part) * p + r % p;
            if present[slot] == 0.0 {
                o.fill(0.0);
                continue;
            }
            for ((y, u), v) in o.iter_mut().zip(ar).zip(br) {
                *y = (u + v).max(0.0);
            }
        }
    }
}

simd_fn! {
    /// g where the ReLU's output y is positive, else 0.
    fn relu_grad_kernel(ys: &[f32], gs: &[f32], out: &mut [f32]) {
        for ((o, y), g) in out.iter_mut().zip(ys).zip(gs) {
            *o = if *y > 0.0 { *g } else { 0.0 };
        }
    }
}

impl CustomOp2 for MaskedResidualRelu {
    fn name(&self) -> &'static str {
        "masked-residual-relu"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout) -> Result<(CpuStorage, Shape)> {
        let (g, p, c) = l1.shape().dims3()?;
        if self.parts == 0 || g % self.parts != 0 || self.present.len() != self.parts * p {
            candle_core::bail!("{}: {g} rows of {p} slots do not fit {} parts", self.name(), self.parts);
        }
        let rows_per_part = g / self.parts * p;
        map_rows2(s1, l1, s2, l2, self.name(), |a, b, _, out| {
            masked_residual_relu_kernel(a, b, &self.present, rows_per_part, c, out)
        })
    }

    fn bwd(&self, _a: &Tensor, _b: &Tensor, res: &Tensor, g: &Tensor) -> Result<(Option<Tensor>, Option<Tensor>)> {
        // the output is positive exactly where the slot is real and a + b > 0
        let grad = res.apply_op2_no_bwd(&g.contiguous()?, &ReluGrad)?;
        Ok((Some(grad.clone()), Some(grad)))
    }
}

struct ReluGrad;

impl CustomOp2 for ReluGrad {
    fn name(&self) -> &'static str {
        "relu-grad"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout) -> Result<(CpuStorage, Shape)> {
        map_rows2(s1, l1, s2, l2, self.name(), |ys, gs, _, out| relu_grad_kernel(ys, gs, out))
    }
}

struct ResidualAdd;

simd_fn! {
    fn add_kernel(a: &[f32], b: &[f32], out: &mut [f32]) {
        for ((y, u), v) in out.iter_mut().zip(a).zip(b) {
            *y = u + v;
        }
    }
}

impl CustomOp2 for ResidualAdd {
    fn name(&self) -> &'static str {
        "residual-add"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout) -> Result<(CpuStorage, Shape)> {
        map_rows2(s1, l1, s2, l2, self.name(), |a, b, _, out| add_kernel(a, b, out))
    }

    fn bwd(&self, _a: &Tensor, _b: &Tensor, _res: &Tensor, g: &Tensor) -> Result<(Option<Tensor>, Option<Tensor>)> {
        Ok((Some(g.clone()), Some(g.clone())))
    }
}

/// a + b for same-shaped tensors (the transformer's residual connections),
/// with gradients: the same sums as candle's `+`, on the calling thread.
/// candle's `+` shares its work out to its own thread pool, whose workers
/// spin against the learned fill's batch threads; over one layer's
/// activations the sum is too small to gain from that pool.
pub fn residual_add(a: &Tensor, b: &Tensor) -> Result<Tensor> {
    if a.dims() != b.dims() {
        candle_core::bail!("residual-add: shapes {:?} and {:?} differ", a.dims(), b.dims());
    }
    a.contiguous()?.apply_op2(&b.contiguous()?, ResidualAdd)
}

/// ReLU(a + b) with the padding slots zeroed, a and b (K·N, P, c) and
/// `present` (K · P) 1 for real joints; with gradients.
pub fn masked_residual_relu(a: &Tensor, b: &Tensor, present: &[f32]) -> Result<Tensor> {
    let p = a.dim(1)?;
    let parts = present.len() / p.max(1);
    a.contiguous()?.apply_op2(&b.contiguous()?, MaskedResidualRelu { present: present.to_vec(), parts })
}
