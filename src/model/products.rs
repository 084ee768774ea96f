//! Matrix products as custom candle ops that call `gemm` directly.
//!
//! candle's `matmul` zeroes a fresh output before `gemm` writes it, copies
//! transposed operands to contiguous ones, and a linear layer's bias is then
//! one more allocation and pass over the output. Here `gemm` writes into an
//! output that is never zeroed, the bias is added to it in place, and
//! operands are read through their strides. perf had the
//! zeroing and the bias pass at about a third of the forward pass.
//! `tests/model.rs` checks values and gradients against candle's `matmul`.

use super::ops::{column_sums, rows};

/// The whole contiguous f32 data of a tensor's storage (`ops::rows` without the row length).
fn data<'a>(storage: &'a CpuStorage, layout: &Layout, name: &str) -> Result<&'a [f32]> {
    Ok(rows(storage, layout, name)?.0)
}
use candle_core::{CpuStorage, CustomOp1, CustomOp2, CustomOp3, Layout, Result, Shape, Tensor};

/// A strided view of an f32 matrix: element (i, j) is `data[i·rs + j·cs]`.
#[derive(Clone, Copy)]
struct Mat<'a> {
    data: &'a [f32],
    rows: usize,
    cols: usize,
    rs: usize,
    cs: usize,
}

impl<'a> Mat<'a> {
    /// A row-major (rows × cols) matrix, or the transpose of a row-major
    /// (cols × rows) one.
    fn new(data: &'a [f32], rows: usize, cols: usize, transposed: bool) -> Mat<'a> {
        let (rs, cs) = if transposed { (1, rows) } else { (cols, 1) };
        Mat { data, rows, cols, rs, cs }
    }

    /// The view fits inside its slice (what `gemm` will read).
    fn fits(&self) -> bool {
        self.rows == 0 || self.cols == 0 || (self.rows - 1) * self.rs + (self.cols - 1) * self.cs < self.data.len()
    }
}

/// The threads candle's own matrix products use, read once: candle works it
/// out again for every product, reading /proc/cpuinfo each time unless
/// RAYON_NUM_THREADS is set (perf: a third of the attention op's time).
pub(crate) fn threads() -> usize {
    static THREADS: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *THREADS.get_or_init(candle_core::utils::get_num_threads)
}

thread_local! {
    /// Set on the threads of [`each_on_its_own_thread`]: their products stay on them.
    static SERIAL: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

fn parallelism() -> gemm::Parallelism {
    match threads() {
        n if n > 1 && !SERIAL.get() => gemm::Parallelism::Rayon(n),
        _ => gemm::Parallelism::None,
    }
}

/// `job(i)` for every i < n, in order of i, shared out over [`threads`]
/// threads, each doing the products of this module alone (candle's own
/// `matmul`, in the graph encoder, still shares its out). For inference,
/// whose products are too small to share out: perf had the fill's network
/// no faster with two threads per product than with one, and about twice
/// as fast with a batch per thread. One job (or one thread) runs on the
/// caller's thread, with its products shared out as before. After an error
/// no further job starts, and the error returned is that of the lowest i
/// (every job before it has run).
pub(crate) fn each_on_its_own_thread<T: Send, E: Send>(
    n: usize,
    job: impl Fn(usize) -> std::result::Result<T, E> + Sync,
) -> std::result::Result<Vec<T>, E> {
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    let workers = threads().min(n).max(1);
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    /// Stops the other workers if a job panics (the panic reaches the caller on join).
    struct StopOnPanic<'a>(&'a AtomicBool);
    impl Drop for StopOnPanic<'_> {
        fn drop(&mut self) {
            if std::thread::panicking() {
                self.0.store(true, Ordering::Relaxed);
            }
        }
    }
    let run = || {
        let _stop = StopOnPanic(&failed);
        let mut done = Vec::new();
        while !failed.load(Ordering::Relaxed) {
            let i = next.fetch_add(1, Ordering::Relaxed);
            if i >= n {
                break;
            }
            let r = job(i);
            if r.is_err() {
                failed.store(true, Ordering::Relaxed);
            }
            done.push((i, r));
        }
        done
    };
    let mut all: Vec<(usize, std::result::Result<T, E>)> = if workers == 1 {
        run()
    } else {
        std::thread::scope(|s| {
            let handles: Vec<_> = (0..workers)
                .map(|_| {
                    s.spawn(|| {
                        // a fresh thread: its products stay on it
                        SERIAL.set(true);
                        run()
                    })
                })
                .collect();
            handles.into_iter().flat_map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p))).collect()
        })
    };
    all.sort_by_key(|(i, _)| *i);
    all.into_iter().map(|(_, r)| r).collect()
}

/// dst (a.rows × b.cols, row-major) = a · b; dst is only written.
///
/// # Safety
/// dst must be valid for writes of a.rows · b.cols values (it may be
/// uninitialised).
unsafe fn gemm_into(dst: *mut f32, a: Mat, b: Mat) -> Result<()> {
    // SAFETY: the caller's promise, with rows b.cols apart.
    unsafe { gemm_strided(dst, b.cols, 1.0, a, b) }
}

/// dst = scale · a · b where dst's rows lie `dst_rs` values apart; dst is
/// only written.
///
/// # Safety
/// dst must be valid for writes of (a.rows − 1) · dst_rs + b.cols values
/// (it may be uninitialised).
unsafe fn gemm_strided(dst: *mut f32, dst_rs: usize, scale: f32, a: Mat, b: Mat) -> Result<()> {
    if a.cols != b.rows || !a.fits() || !b.fits() || dst_rs < b.cols {
        candle_core::bail!("matrix product: operands ({}×{}, {}×{}) do not fit", a.rows, a.cols, b.rows, b.cols);
    }
    let (m, n, k) = (a.rows, b.cols, a.cols);
    // SAFETY: both operand views lie inside their slices (checked above), the
    // caller gives dst room for the m rows; with read_dst false gemm only
    // writes dst.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst,
            1,
            dst_rs as isize,
            false,
            a.data.as_ptr(),
            a.cs as isize,
            a.rs as isize,
            b.data.as_ptr(),
            b.cs as isize,
            b.rs as isize,
            1.0,
            scale,
            false,
            false,
            false,
            parallelism(),
        );
    }
    Ok(())
}

/// Per group g of `groups`: op(A_g) · op(B_g), where A_g is stored row-major
/// as (m × k), or (k × m) when `a_t`, and B_g as (k × n), or (n × k) when
/// `b_t`. No gradient: the affine op's backward pass uses it.
struct GroupProduct {
    groups: usize,
    m: usize,
    n: usize,
    k: usize,
    a_t: bool,
    b_t: bool,
    shape: Shape,
}

impl CustomOp2 for GroupProduct {
    fn name(&self) -> &'static str {
        "group-product"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout) -> Result<(CpuStorage, Shape)> {
        let (a, b) = (data(s1, l1, self.name())?, data(s2, l2, self.name())?);
        let (g, m, n, k) = (self.groups, self.m, self.n, self.k);
        if a.len() != g * m * k || b.len() != g * k * n || self.shape.elem_count() != g * m * n {
            candle_core::bail!("{}: operands {:?} and {:?} do not fit", self.name(), l1.dims(), l2.dims());
        }
        let mut out: Vec<f32> = Vec::with_capacity(g * m * n);
        let dst = out.spare_capacity_mut().as_mut_ptr() as *mut f32;
        for gi in 0..g {
            let ag = Mat::new(&a[gi * m * k..(gi + 1) * m * k], m, k, self.a_t);
            let bg = Mat::new(&b[gi * k * n..(gi + 1) * k * n], k, n, self.b_t);
            // SAFETY: group gi's m · n values, inside the capacity reserved above
            unsafe { gemm_into(dst.wrapping_add(gi * m * n), ag, bg)? };
        }
        // SAFETY: gemm wrote every one of the g · m · n values above.
        unsafe { out.set_len(g * m * n) };
        Ok((CpuStorage::F32(out), self.shape.clone()))
    }
}

/// How an affine op's weight is stored.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum WeightLayout {
    /// (G, din, dout): y = x · W (the per-part weights).
    InOut,
    /// (G, dout, din): y = x · Wᵀ (candle's `Linear`).
    OutIn,
}

/// y_g = x_g · W_g + b_g for G groups: x (G, N, din) or, with G = 1, any
/// (…, din); b holds G · dout values.
struct Affine {
    layout: WeightLayout,
    /// GELU applied to the result (inference only: no backward pass).
    gelu: bool,
}

impl Affine {
    /// (G, N, din, dout) from the weight's shape and x's size.
    fn dims(&self, x: &Layout, w: &Layout) -> Result<(usize, usize, usize, usize)> {
        let (g, r, c) = w.shape().dims3()?;
        let (din, dout) = match self.layout {
            WeightLayout::InOut => (r, c),
            WeightLayout::OutIn => (c, r),
        };
        let xn = x.shape().elem_count();
        if x.dims().last() != Some(&din) || g == 0 || din == 0 || !xn.is_multiple_of(g * din) {
            candle_core::bail!("affine: input {:?} does not fit weight {:?}", x.dims(), w.dims());
        }
        Ok((g, xn / (g * din), din, dout))
    }
}

impl CustomOp3 for Affine {
    fn name(&self) -> &'static str {
        "affine"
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
        let (g, n, din, dout) = self.dims(l1, l2)?;
        let (x, w, b) = (data(s1, l1, self.name())?, data(s2, l2, self.name())?, data(s3, l3, self.name())?);
        if b.len() != g * dout {
            candle_core::bail!("{}: bias {:?} does not fit weight {:?}", self.name(), l3.dims(), l2.dims());
        }
        // the product into a fresh buffer gemm only writes, then the bias
        // added in place (measured faster than writing the bias first and
        // having gemm add into it)
        let mut out: Vec<f32> = Vec::with_capacity(g * n * dout);
        let dst = out.spare_capacity_mut().as_mut_ptr() as *mut f32;
        for gi in 0..g {
            let xg = Mat::new(&x[gi * n * din..(gi + 1) * n * din], n, din, false);
            let wg = &w[gi * din * dout..(gi + 1) * din * dout];
            let wg = Mat::new(wg, din, dout, self.layout == WeightLayout::OutIn);
            // SAFETY: group gi's n · dout values, inside the capacity reserved above
            unsafe { gemm_into(dst.wrapping_add(gi * n * dout), xg, wg)? };
        }
        // SAFETY: gemm wrote every one of the g · n · dout values above.
        unsafe { out.set_len(g * n * dout) };
        super::ops::add_rows(b, dout, self.gelu, &mut out);
        let mut shape = l1.dims().to_vec();
        if let Some(last) = shape.last_mut() {
            *last = dout;
        }
        Ok((CpuStorage::F32(out), Shape::from(shape)))
    }

    fn bwd(
        &self,
        x: &Tensor,
        w: &Tensor,
        b: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        if self.gelu {
            candle_core::bail!("affine + GELU has no backward pass: use it only where no gradient is needed");
        }
        let (g, n, din, dout) = self.dims(x.layout(), w.layout())?;
        let (x, grad) = (x.contiguous()?, grad.contiguous()?);
        let out_in = self.layout == WeightLayout::OutIn;
        // dL/dx = dL/dy · Wᵀ
        let gx = GroupProduct { groups: g, m: n, n: din, k: dout, a_t: false, b_t: !out_in, shape: x.shape().clone() };
        let gx = grad.apply_op2_no_bwd(w, &gx)?;
        // dL/dW = xᵀ · dL/dy, or its transpose (dL/dy)ᵀ · x for (dout, din)
        let gw = match self.layout {
            WeightLayout::InOut => {
                let op =
                    GroupProduct { groups: g, m: din, n: dout, k: n, a_t: true, b_t: false, shape: w.shape().clone() };
                x.apply_op2_no_bwd(&grad, &op)?
            }
            WeightLayout::OutIn => {
                let op =
                    GroupProduct { groups: g, m: dout, n: din, k: n, a_t: true, b_t: false, shape: w.shape().clone() };
                grad.apply_op2_no_bwd(&x, &op)?
            }
        };
        // dL/db = the rows of dL/dy summed per group
        let gb = column_sums(&grad, g)?.reshape(b.shape())?;
        Ok((Some(gx), Some(gw), Some(gb)))
    }
}

/// x · W + b (or x · Wᵀ + b), with gradients: the product, then the bias
/// added in place. For `InOut` W is (G, din, dout) and x (G, N, din); for `OutIn`
/// W is (dout, din) or (G, dout, din). With one group x may have any leading
/// dimensions (…, din); the result is (…, dout). b has G · dout values.
pub fn affine(x: &Tensor, w: &Tensor, b: &Tensor, layout: WeightLayout) -> Result<Tensor> {
    let w = if w.rank() == 2 { w.unsqueeze(0)? } else { w.clone() };
    x.contiguous()?.apply_op3(&w.contiguous()?, &b.contiguous()?, Affine { layout, gelu: false })
}

/// GELU(x · W + b) in one pass for inference: the GELU is applied while the
/// product's rows are still in cache, with no output of its own. It has no
/// gradient (the GELU's needs the pre-activation, which is not kept), so
/// callers use it only where no operand tracks one; see [`needs_gradient`].
pub fn affine_gelu(x: &Tensor, w: &Tensor, b: &Tensor, layout: WeightLayout) -> Result<Tensor> {
    let w = if w.rank() == 2 { w.unsqueeze(0)? } else { w.clone() };
    x.contiguous()?.apply_op3_no_bwd(&w.contiguous()?, &b.contiguous()?, &Affine { layout, gelu: true })
}

/// Whether a result computed from these tensors will need a gradient
/// (any of them is a variable or was computed from one).
pub fn needs_gradient(ts: &[&Tensor]) -> bool {
    ts.iter().any(|t| t.track_op())
}

/// Multi-head self-attention (eq 3.11) from the packed projections: qkv
/// (B, T, 3d) holds [q | k | v] per frame, each d = heads · dh wide; the
/// result (B, T, d) is softmax(q_h k_hᵀ / √dh) v_h per head, heads side by
/// side. The heads are read and written through strides (no transposed
/// copies), the T × T scores live in a scratch buffer per (window, head),
/// and the backward pass recomputes them instead of keeping B · heads of
/// them for every layer.
struct Attention {
    heads: usize,
}

impl Attention {
    /// (B, T, d, dh)
    fn dims(&self, l: &Layout) -> Result<(usize, usize, usize, usize)> {
        let (b, t, d3) = l.shape().dims3()?;
        let d = d3 / 3;
        if d3 % 3 != 0 || self.heads == 0 || d % self.heads != 0 {
            candle_core::bail!("attention: {d3} values per frame are not 3 × {} heads", self.heads);
        }
        Ok((b, t, d, d / self.heads))
    }
}

/// One head's q, k or v inside one window of the packed (T, 3d) rows.
fn head<'a>(window: &'a [f32], t: usize, d: usize, which: usize, offset: usize, dh: usize) -> Mat<'a> {
    Mat { data: &window[which * d + offset..], rows: t, cols: dh, rs: 3 * d, cs: 1 }
}

/// Its transpose (dh × T).
fn head_t<'a>(window: &'a [f32], t: usize, d: usize, which: usize, offset: usize, dh: usize) -> Mat<'a> {
    Mat { data: &window[which * d + offset..], rows: dh, cols: t, rs: 1, cs: 3 * d }
}

/// softmax(q kᵀ · scale) for one window and head, into `scores` (T × T).
fn attention_weights(
    w: &[f32],
    t: usize,
    d: usize,
    off: usize,
    dh: usize,
    scratch: &mut [f32],
    scores: &mut [f32],
) -> Result<()> {
    let scale = 1.0 / (dh as f32).sqrt();
    if scratch.len() < t * t {
        candle_core::bail!("attention: scratch of {} for {t} × {t} scores", scratch.len());
    }
    // SAFETY: scratch holds the t × t scores (checked above).
    unsafe { gemm_strided(scratch.as_mut_ptr(), t, scale, head(w, t, d, 0, off, dh), head_t(w, t, d, 1, off, dh))? };
    super::ops::softmax_rows(scratch, t, scores);
    Ok(())
}

impl CustomOp1 for Attention {
    fn name(&self) -> &'static str {
        "attention"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> Result<(CpuStorage, Shape)> {
        let (b, t, d, dh) = self.dims(layout)?;
        let qkv = data(storage, layout, self.name())?;
        let mut out: Vec<f32> = Vec::with_capacity(b * t * d);
        let dst = out.spare_capacity_mut().as_mut_ptr() as *mut f32;
        let (mut scratch, mut p) = (vec![0f32; t * t], vec![0f32; t * t]);
        for (bi, w) in qkv.chunks_exact(t * 3 * d).enumerate() {
            for hi in 0..self.heads {
                let off = hi * dh;
                attention_weights(w, t, d, off, dh, &mut scratch, &mut p)?;
                // y_h = P v_h, written into the head's columns of the output
                let pm = Mat::new(&p, t, t, false);
                let v = head(w, t, d, 2, off, dh);
                // SAFETY: window bi's t rows of d, the head's dh columns
                // (off + dh <= d): inside the b · t · d reserved above.
                unsafe { gemm_strided(dst.wrapping_add(bi * t * d + off), d, 1.0, pm, v)? };
            }
        }
        // SAFETY: the heads' columns of every window cover all b · t · d values.
        unsafe { out.set_len(b * t * d) };
        Ok((CpuStorage::F32(out), Shape::from((b, t, d))))
    }

    fn bwd(&self, arg: &Tensor, _res: &Tensor, grad_res: &Tensor) -> Result<Option<Tensor>> {
        let g = grad_res.contiguous()?;
        Ok(Some(arg.contiguous()?.apply_op2_no_bwd(&g, &AttentionGrad { heads: self.heads })?))
    }
}

/// The gradient of the packed qkv from the output's gradient g (B, T, d).
struct AttentionGrad {
    heads: usize,
}

impl CustomOp2 for AttentionGrad {
    fn name(&self) -> &'static str {
        "attention-grad"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout) -> Result<(CpuStorage, Shape)> {
        let (b, t, d, dh) = Attention { heads: self.heads }.dims(l1)?;
        let (qkv, grad) = (data(s1, l1, self.name())?, data(s2, l2, self.name())?);
        if grad.len() != b * t * d {
            candle_core::bail!("{}: gradient {:?} does not fit {:?}", self.name(), l2.dims(), l1.dims());
        }
        let scale = 1.0 / (dh as f32).sqrt();
        let mut out: Vec<f32> = Vec::with_capacity(b * t * 3 * d);
        let dst = out.spare_capacity_mut().as_mut_ptr() as *mut f32;
        let (mut scratch, mut p) = (vec![0f32; t * t], vec![0f32; t * t]);
        let (mut dp, mut ds) = (vec![0f32; t * t], vec![0f32; t * t]);
        for (bi, (w, gw)) in qkv.chunks_exact(t * 3 * d).zip(grad.chunks_exact(t * d)).enumerate() {
            let base = dst.wrapping_add(bi * t * 3 * d);
            for hi in 0..self.heads {
                let off = hi * dh;
                attention_weights(w, t, d, off, dh, &mut scratch, &mut p)?;
                let gy = Mat { data: &gw[off..], rows: t, cols: dh, rs: d, cs: 1 };
                let pt = Mat::new(&p, t, t, true);
                // SAFETY for the four products: dq, dk and dv of this head
                // are dh columns of window bi's t rows of 3d (off + dh <= d),
                // inside the b · t · 3d reserved above; dp holds t × t values.
                unsafe {
                    // dv = Pᵀ dy
                    gemm_strided(base.wrapping_add(2 * d + off), 3 * d, 1.0, pt, gy)?;
                    // dP = dy vᵀ, then through the softmax
                    gemm_strided(dp.as_mut_ptr(), t, 1.0, gy, head_t(w, t, d, 2, off, dh))?;
                }
                super::ops::softmax_grad_rows(&p, &dp, t, &mut ds);
                let (dsm, dst_t) = (Mat::new(&ds, t, t, false), Mat::new(&ds, t, t, true));
                // SAFETY: as above.
                unsafe {
                    // dq = dS k · scale, dk = dSᵀ q · scale
                    gemm_strided(base.wrapping_add(off), 3 * d, scale, dsm, head(w, t, d, 1, off, dh))?;
                    gemm_strided(base.wrapping_add(d + off), 3 * d, scale, dst_t, head(w, t, d, 0, off, dh))?;
                }
            }
        }
        // SAFETY: dq, dk and dv of every head and window cover all b · t · 3d values.
        unsafe { out.set_len(b * t * 3 * d) };
        Ok((CpuStorage::F32(out), l1.shape().clone()))
    }
}

/// softmax(q kᵀ / √dh) v per head, from qkv (B, T, 3d) packed as [q | k | v],
/// with gradients; (B, T, d).
pub fn attention(qkv: &Tensor, heads: usize) -> Result<Tensor> {
    qkv.contiguous()?.apply_op1(Attention { heads })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jobs_shared_out_come_back_in_order_and_the_first_error_stops_them() {
        let squares = each_on_its_own_thread(100, |i| Ok::<_, String>(i * i)).unwrap();
        assert_eq!(squares, (0..100).map(|i| i * i).collect::<Vec<_>>());
        let started = std::sync::atomic::AtomicUsize::new(0);
        let r = each_on_its_own_thread(1000, |i| {
            started.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            if i >= 10 { Err(format!("job {i}")) } else { Ok(i) }
        });
        // the first error by index, and no job started after the errors but those running then
        assert_eq!(r, Err("job 10".to_string()));
        assert!(started.into_inner() <= 11 + 2 * threads(), "stopped at the errors");
        // the lowest index's error, not the first to happen: job 10 fails last
        let r = each_on_its_own_thread(12, |i| match i {
            10 => {
                std::thread::sleep(std::time::Duration::from_millis(50));
                Err(format!("job {i}"))
            }
            11 => Err(format!("job {i}")),
            _ => Ok(i),
        });
        assert_eq!(r, Err("job 10".to_string()));
        assert_eq!(each_on_its_own_thread(0, Ok::<_, ()>), Ok(vec![]));
    }
}
