//! RGN-TPR (Zheng, Zhuang, Peng, MBE 20(6):11313, 2023, §3): relational graph
//! networks over body parts and a transformer for temporal pattern reasoning.
//!
//! Shapes: B windows, T frames, J joints, K = 5 parts padded to P joints.
//! Choices the paper leaves open, made here: sinusoidal temporal position
//! encoding; the ReLU edge products are scaled by 1/√dim, as attention
//! scores are, to keep them from growing with the embedding width (a choice,
//! not the paper's, and not ablated); layer norm, softmax and the other
//! fused steps as custom ops with their own gradients (`ops`, `products`),
//! because candle's fused layer norm and softmax return none.

use super::products::WeightLayout;
use candle_core::{D, DType, Device, Module, Result, Tensor};
use candle_nn::{Linear, VarBuilder, linear};
use serde::{Deserialize, Serialize};

/// The paper's network, or the variant with the changes in `docs/accuracy.md`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Variant {
    /// As §3 writes it.
    #[default]
    Paper,
    /// `rgn-tpr-plus`: (1) no l2-normalisation of the joint features in the
    /// local encoder (eq 3.5), which throws away their magnitude and with it
    /// the coordinates' scale. Its fill adds (5) the estimate of each long
    /// gap averaged with the take's own seeded-PCA fill and (4) bone-length
    /// projection of the filled samples ([`crate::fill::bones`]; see
    /// [`crate::model::FillSettings::chosen`]). Two earlier changes were tried
    /// and dropped (docs/ablation.md): (2) interpolated input with a
    /// predicted correction ([`Config::interpolated_input`]) and (3) a scaled
    /// head ([`Config::output_scale`]); their switches remain for the ablation.
    Plus,
}

/// How a window is centred before the network sees it (see
/// [`super::data::reference`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Normalisation {
    /// One point per window: the mean of its observed samples. Leaves the
    /// root's travel in the input (a walker moves ~2 m per window); the
    /// first shipped weights were trained so, and their metadata says so by
    /// lacking the field.
    #[default]
    WindowMean,
    /// The root trajectory removed frame by frame (the issue's
    /// normalisation): the network sees the pose, not the travel.
    RootTrajectory,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Config {
    #[serde(default)]
    pub variant: Variant,
    #[serde(default)]
    pub normalisation: Normalisation,
    /// Ablation switch for change (1): l2-normalise the local joint features
    /// (eq 3.5). None = as the variant says (the paper: yes, plus: no).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub l2_normalise: Option<bool>,
    /// Ablation switch for change (2): missing entries enter interpolated and
    /// the network predicts a correction. None = off.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interpolated_input: Option<bool>,
    /// Change (7): missing entries enter as the take's own seeded-PCA fill
    /// (a prior from the classical fill, [`crate::fill::pca`]) and the
    /// network predicts a correction to it. None = off.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prior_input: Option<bool>,
    /// The head's output is multiplied by this (metres per unit). Adam moves
    /// every weight by about the learning rate per step whatever its
    /// gradient, so a head that outputs metres moves a prediction by ~0.1 m a
    /// step: too coarse for centimetre corrections. 1 = the head in metres.
    #[serde(default = "one")]
    pub output_scale: f64,
    pub joints: usize,
    pub parts: usize,
    /// Joints per part after padding.
    pub part_size: usize,
    /// Local joint embedding width c.
    pub joint_dim: usize,
    /// Global part embedding width.
    pub part_dim: usize,
    /// Model width d.
    pub d_model: usize,
    pub heads: usize,
    pub encoder_layers: usize,
    pub decoder_layers: usize,
    pub window: usize,
}

fn one() -> f64 {
    1.0
}

impl Config {
    /// The shipped configuration.
    pub fn base(joints: usize, part_size: usize) -> Config {
        Config {
            variant: Variant::Paper,
            normalisation: Normalisation::RootTrajectory,
            l2_normalise: None,
            interpolated_input: None,
            prior_input: None,
            output_scale: 1.0,
            joints,
            parts: 5,
            part_size,
            joint_dim: 16,
            part_dim: 32,
            d_model: 96,
            heads: 4,
            encoder_layers: 2,
            decoder_layers: 2,
            window: 64,
        }
    }

    /// Change (1) off: the joint features are l2-normalised (eq 3.5).
    pub fn l2_normalise(&self) -> bool {
        self.l2_normalise.unwrap_or(self.variant == Variant::Paper)
    }

    /// Change (2) on: interpolated input, the network predicts a correction
    /// (an ablation only: neither shipped network has it).
    pub fn interpolated_input(&self) -> bool {
        self.interpolated_input.unwrap_or(false)
    }

    /// Change (7) on: the seeded-PCA fill as input, the network predicts a correction.
    pub fn prior_input(&self) -> bool {
        self.prior_input.unwrap_or(false)
    }

    /// The network's output is a correction to its input (changes 2 and 7).
    pub fn predicts_correction(&self) -> bool {
        self.interpolated_input() || self.prior_input()
    }

    /// Every width (joint embedding c, part embedding, model width d) times
    /// `factor`, the layers and window unchanged: the capacity ablation
    /// (docs/lopo_width_notes.md). d stays a multiple of the heads.
    pub fn widened(&self, factor: f64) -> Config {
        let scale = |w: usize, unit: usize| (((w as f64 * factor) / unit as f64).round() as usize).max(1) * unit;
        Config {
            joint_dim: scale(self.joint_dim, 1),
            part_dim: scale(self.part_dim, 1),
            d_model: scale(self.d_model, self.heads),
            ..self.clone()
        }
    }

    /// A configuration that trains in seconds, for the tests.
    pub fn tiny(joints: usize, part_size: usize) -> Config {
        Config {
            joint_dim: 4,
            part_dim: 8,
            d_model: 16,
            heads: 2,
            encoder_layers: 1,
            decoder_layers: 1,
            window: 16,
            ..Config::base(joints, part_size)
        }
    }
}

/// Which joints form each part, and skeleton edges inside each part.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartLayout {
    /// `parts[k][p]` = joint index, or None for padding.
    pub parts: Vec<Vec<Option<usize>>>,
    /// Skeleton-adjacent pairs (p, q) within each part.
    pub edges: Vec<Vec<(usize, usize)>>,
}

/// Layer norm over the last dimension (the normalisation is a custom op with
/// a gradient, `super::ops`; candle's fused one has none).
pub struct LayerNorm {
    weight: Tensor,
    bias: Tensor,
}

impl LayerNorm {
    pub fn load(vb: VarBuilder, dim: usize) -> Result<Self> {
        let weight = vb.get_with_hints(dim, "weight", candle_nn::Init::Const(1.0))?;
        let bias = vb.get_with_hints(dim, "bias", candle_nn::Init::Const(0.0))?;
        Ok(LayerNorm { weight, bias })
    }

    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        super::ops::layer_norm(x, &self.weight, &self.bias, 1e-5)
    }
}

/// A linear layer over the last dimension, one matrix product over all the
/// leading dimensions (`products::affine`). candle's `Linear` broadcasts its
/// weight over the leading dimensions of a 3-D input, so its backward pass
/// builds one weight gradient per batch element and sums them (a fifth of a
/// training step here).
pub struct Dense(Linear);

impl Dense {
    pub fn new(linear: Linear) -> Dense {
        Dense(linear)
    }

    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        match self.0.bias() {
            Some(b) => super::products::affine(x, self.0.weight(), b, WeightLayout::OutIn),
            None => self.0.forward(x),
        }
    }

    /// GELU(forward(x)); at inference the GELU runs inside the product's
    /// pass (`products::affine_gelu`), in training as its own op with a gradient.
    pub fn forward_gelu(&self, x: &Tensor) -> Result<Tensor> {
        let w = self.0.weight();
        match self.0.bias() {
            Some(b) if !super::products::needs_gradient(&[x, w, b]) => {
                super::products::affine_gelu(x, w, b, WeightLayout::OutIn)
            }
            _ => super::ops::gelu(&self.forward(x)?),
        }
    }
}

/// Per-part weights: K matrices applied batch-wise.
struct PartLinear {
    w: Tensor,
    b: Tensor,
}

impl PartLinear {
    fn load(vb: VarBuilder, parts: usize, din: usize, dout: usize) -> Result<Self> {
        let bound = 1.0 / (din as f64).sqrt();
        let w = vb.get_with_hints((parts, din, dout), "weight", candle_nn::Init::Uniform { lo: -bound, up: bound })?;
        let b = vb.get_with_hints((parts, 1, dout), "bias", candle_nn::Init::Const(0.0))?;
        Ok(PartLinear { w, b })
    }

    /// x: (K, N, din) -> (K, N, dout)
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        super::products::affine(x, &self.w, &self.b, WeightLayout::InOut)
    }
}

/// Local graph encoder (eqs 3.2–3.5), one set of weights per part.
pub struct LocalGraphEncoder {
    embed: PartLinear,
    w1: PartLinear,
    w2: PartLinear,
    w3: PartLinear,
    /// Skeleton edges (slot pairs) inside each part: A_ij = 1 on them.
    edges: Vec<Vec<(usize, usize)>>,
    /// (K · P) 1 for real joints, 0 for padding.
    present: Vec<f32>,
    part_size: usize,
    dim: usize,
    normalise: bool,
}

impl LocalGraphEncoder {
    pub fn load(vb: VarBuilder, cfg: &Config, layout: &PartLayout) -> Result<Self> {
        let (k, p, c) = (cfg.parts, cfg.part_size, cfg.joint_dim);
        let mut pres = vec![0f32; k * p];
        for ki in 0..k.min(layout.parts.len()) {
            for (pi, j) in layout.parts[ki].iter().enumerate() {
                if j.is_some() {
                    pres[ki * p + pi] = 1.0;
                }
            }
        }
        Ok(LocalGraphEncoder {
            embed: PartLinear::load(vb.pp("embed"), k, 4, c)?,
            w1: PartLinear::load(vb.pp("w1"), k, c, c)?,
            w2: PartLinear::load(vb.pp("w2"), k, c, c)?,
            w3: PartLinear::load(vb.pp("w3"), k, c, c)?,
            edges: (0..k).map(|ki| layout.edges.get(ki).cloned().unwrap_or_default()).collect(),
            present: pres,
            part_size: p,
            dim: c,
            normalise: cfg.l2_normalise(),
        })
    }

    /// x: (K, N, P, 4) joint coordinates and mask bit -> (K, N, P·c)
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let (k, n, p, _) = x.dims4()?;
        let c = self.dim;
        let flat = x.reshape((k, n * p, 4))?;
        // eq 3.2: joint embedding
        let v = self.embed.forward(&flat)?.reshape((k, n, p, c))?;
        let vf = v.reshape((k, n * p, c))?;
        // eq 3.3: e_ij = ReLU((v_i W1 + b1)(v_j W2 + b2)^T) on skeleton edges only;
        // eq 3.4: v_i = ReLU(Σ_j A_ij (v_j W3 + b3) + v_i). The three products
        // as one, their weights side by side: [a | b | m] per slot; then one op
        // that visits only the edges (`ops::part_messages`; the same numbers as
        // the masked P × P products, tests/model.rs)
        let w = Tensor::cat(&[&self.w1.w, &self.w2.w, &self.w3.w], 2)?;
        let bias = Tensor::cat(&[&self.w1.b, &self.w2.b, &self.w3.b], 2)?;
        let abm = super::products::affine(&vf, &w, &bias, WeightLayout::InOut)?.reshape((k * n, p, 3 * c))?;
        let messages = super::ops::part_messages(&abm, &self.edges, 1.0 / (c as f64).sqrt())?;
        // (the residual, the ReLU and zeroing the padding slots in one op)
        let v2 = super::ops::masked_residual_relu(&messages, &v.reshape((k * n, p, c))?, &self.present)?;
        // eq 3.5: l2-normalise each joint (the paper; a zeroed padding slot
        // stays zero), flatten the part
        let v2 = if self.normalise { super::ops::l2_normalise_last_dim(&v2, 1e-6)? } else { v2 };
        v2.reshape((k, n, p * c))
    }

    pub fn out_dim(&self) -> usize {
        self.part_size * self.dim
    }
}

/// Global graph encoder over the K part vectors (eqs 3.6–3.9): all pairs
/// i ≠ j, then the parts concatenated and projected by f_s to d.
pub struct GlobalGraphEncoder {
    project: PartLinear,
    w4: Dense,
    w5: Dense,
    w6: Dense,
    f_s: Dense,
    off_diagonal: Tensor,
    dim: usize,
}

impl GlobalGraphEncoder {
    pub fn load(vb: VarBuilder, cfg: &Config, part_in: usize, dev: &Device) -> Result<Self> {
        let (k, h) = (cfg.parts, cfg.part_dim);
        let mut off = vec![1f32; k * k];
        for i in 0..k {
            off[i * k + i] = 0.0;
        }
        Ok(GlobalGraphEncoder {
            project: PartLinear::load(vb.pp("project"), k, part_in, h)?,
            w4: Dense(linear(h, h, vb.pp("w4"))?),
            w5: Dense(linear(h, h, vb.pp("w5"))?),
            w6: Dense(linear(h, h, vb.pp("w6"))?),
            f_s: Dense(linear(k * h, cfg.d_model, vb.pp("f_s"))?),
            off_diagonal: Tensor::from_vec(off, (1, k, k), dev)?,
            dim: h,
        })
    }

    /// u: (K, N, P·c) -> (N, d)
    pub fn forward(&self, u: &Tensor) -> Result<Tensor> {
        let (k, n, _) = u.dims3()?;
        // eq 3.6: part embedding, then frames first: (N, K, h)
        let g = self.project.forward(u)?.transpose(0, 1)?.contiguous()?;
        // eq 3.7: e_kl = ReLU((g_k W4 + b4)(g_l W5 + b5)^T), k ≠ l
        let a = self.w4.forward(&g)?;
        let b = self.w5.forward(&g)?;
        let e = (a.matmul(&b.t()?)? / (self.dim as f64).sqrt())?.relu()?.broadcast_mul(&self.off_diagonal)?;
        // eq 3.8: g_k = ReLU(Σ_l e_kl (g_l W6 + b6) + g_k)
        let g2 = (e.matmul(&self.w6.forward(&g)?)? + &g)?.relu()?;
        // eq 3.9: concatenate the parts, f_s to the model width
        self.f_s.forward(&g2.reshape((n, k * self.dim))?)
    }
}

/// Pre-LayerNorm transformer layer: multi-head self-attention + MLP (3.11–3.14).
pub struct TransformerLayer {
    ln1: LayerNorm,
    qkv: Dense,
    out: Dense,
    ln2: LayerNorm,
    fc1: Dense,
    fc2: Dense,
    heads: usize,
}

impl TransformerLayer {
    pub fn load(vb: VarBuilder, d: usize, heads: usize) -> Result<Self> {
        Ok(TransformerLayer {
            ln1: LayerNorm::load(vb.pp("ln1"), d)?,
            qkv: Dense(linear(d, 3 * d, vb.pp("qkv"))?),
            out: Dense(linear(d, d, vb.pp("out"))?),
            ln2: LayerNorm::load(vb.pp("ln2"), d)?,
            fc1: Dense(linear(d, 4 * d, vb.pp("fc1"))?),
            fc2: Dense(linear(4 * d, d, vb.pp("fc2"))?),
            heads,
        })
    }

    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        // eq 3.12: MSA(LN(x)) + x, the heads' softmax(q kᵀ / √dh) v in one op
        // over the packed [q | k | v] projections (`products::attention`)
        let qkv = self.qkv.forward(&self.ln1.forward(x)?)?;
        let y = super::products::attention(&qkv, self.heads)?;
        let x = super::ops::residual_add(x, &self.out.forward(&y)?)?;
        // eq 3.13: MLP(LN(x)) + x
        let m = self.fc2.forward(&self.fc1.forward_gelu(&self.ln2.forward(&x)?)?)?;
        super::ops::residual_add(&x, &m)
    }
}

/// Sinusoidal position encoding (T, d).
pub fn position_encoding(t: usize, d: usize, dev: &Device) -> Result<Tensor> {
    let mut pe = vec![0f32; t * d];
    for pos in 0..t {
        for i in 0..d / 2 {
            let f = (pos as f64) / 10000f64.powf(2.0 * i as f64 / d as f64);
            pe[pos * d + 2 * i] = f.sin() as f32;
            pe[pos * d + 2 * i + 1] = f.cos() as f32;
        }
    }
    Tensor::from_vec(pe, (t, d), dev)
}

pub struct RgnTpr {
    pub cfg: Config,
    /// Index of each (part, slot) into the joints, padding → the extra zero joint J.
    gather: Tensor,
    local: LocalGraphEncoder,
    global: GlobalGraphEncoder,
    encoder: Vec<TransformerLayer>,
    enc_ln: LayerNorm,
    decoder: Vec<TransformerLayer>,
    dec_ln: LayerNorm,
    head: Dense,
    pe: Tensor,
}

impl RgnTpr {
    pub fn load(vb: VarBuilder, cfg: &Config, layout: &PartLayout) -> Result<Self> {
        let dev = vb.device().clone();
        let idx: Vec<u32> =
            layout.parts.iter().flat_map(|p| p.iter().map(|j| j.map_or(cfg.joints as u32, |j| j as u32))).collect();
        let local = LocalGraphEncoder::load(vb.pp("local"), cfg, layout)?;
        let global = GlobalGraphEncoder::load(vb.pp("global"), cfg, local.out_dim(), &dev)?;
        let d = cfg.d_model;
        let encoder = (0..cfg.encoder_layers)
            .map(|i| TransformerLayer::load(vb.pp(format!("encoder.{i}")), d, cfg.heads))
            .collect::<Result<Vec<_>>>()?;
        let decoder = (0..cfg.decoder_layers)
            .map(|i| TransformerLayer::load(vb.pp(format!("decoder.{i}")), d, cfg.heads))
            .collect::<Result<Vec<_>>>()?;
        Ok(RgnTpr {
            cfg: cfg.clone(),
            gather: Tensor::from_vec(idx, cfg.parts * cfg.part_size, &dev)?,
            local,
            global,
            encoder,
            enc_ln: LayerNorm::load(vb.pp("enc_ln"), d)?,
            decoder,
            dec_ln: LayerNorm::load(vb.pp("dec_ln"), d)?,
            head: match cfg.predicts_correction() {
                false => Dense(linear(d, cfg.joints * 3, vb.pp("head"))?),
                // a correction that starts at zero: the untrained network returns its input
                true => {
                    let w = vb.pp("head").get_with_hints((cfg.joints * 3, d), "weight", candle_nn::Init::Const(0.0))?;
                    let b = vb.pp("head").get_with_hints(cfg.joints * 3, "bias", candle_nn::Init::Const(0.0))?;
                    Dense(Linear::new(w, Some(b)))
                }
            },
            pe: position_encoding(cfg.window, d, &dev)?,
        })
    }

    /// X_rec from positions x (B, T, J, 3) and mask m (B, T, J). Missing
    /// entries of x are zero for the paper's network, linearly interpolated
    /// with change (2) and the seeded-PCA prior with change (7) (see
    /// [`super::data::model_input`]).
    pub fn reconstruct(&self, x: &Tensor, m: &Tensor) -> Result<Tensor> {
        let (b, t, j, _) = x.dims4()?;
        let (k, p) = (self.cfg.parts, self.cfg.part_size);
        let n = b * t;
        let inp = Tensor::cat(&[x, &m.unsqueeze(3)?], 3)?.reshape((n, j, 4))?;
        // an extra all-zero joint that padding slots point at
        let inp = Tensor::cat(&[&inp, &Tensor::zeros((n, 1, 4), DType::F32, x.device())?], 1)?;
        let parts = inp.index_select(&self.gather, 1)?.reshape((n, k, p, 4))?.transpose(0, 1)?.contiguous()?;
        let u = self.local.forward(&parts)?; // (K, N, P·c)
        let f = self.global.forward(&u)?.reshape((b, t, self.cfg.d_model))?;
        // eq 3.10: temporal position encoding
        let mut h = f.broadcast_add(&self.pe.narrow(0, 0, t)?)?;
        for layer in &self.encoder {
            h = layer.forward(&h)?;
        }
        h = self.enc_ln.forward(&h)?;
        // eqs 3.15–3.17: feature decoding network and the linear head
        for layer in &self.decoder {
            h = layer.forward(&h)?;
        }
        let h = self.dec_ln.forward(&h)?;
        let out = self.head.forward(&h)?.reshape((b, t, j, 3))?;
        let out = if self.cfg.output_scale == 1.0 { out } else { (out * self.cfg.output_scale)? };
        if self.cfg.predicts_correction() {
            // a correction to the interpolated or prior input
            out + x
        } else {
            Ok(out)
        }
    }

    /// eq 3.18: X* = M ⊙ X + (1 − M) ⊙ X_rec
    pub fn forward(&self, x: &Tensor, m: &Tensor) -> Result<Tensor> {
        let rec = self.reconstruct(x, m)?;
        let mm = m.unsqueeze(3)?;
        mm.broadcast_mul(x)? + (1.0 - &mm)?.broadcast_mul(&rec)?
    }
}

/// eqs 3.19–3.21: masked reconstruction (mean squared error over the missing
/// entries) + λ · bone-length error of X* against the true bone lengths.
pub fn loss(
    rec: &Tensor,
    truth: &Tensor,
    m: &Tensor,
    bones: &[(usize, usize)],
    lambda: f64,
) -> Result<(Tensor, Tensor, Tensor)> {
    loss_known(rec, truth, m, None, bones, lambda)
}

/// The same where only some of the truth is known (`known`, (B, T, J), 1 =
/// observed in the source): entries never observed count for nothing, and a
/// bone counts only where both ends are known. Used to adapt to a take with
/// gaps of its own.
pub fn loss_known(
    rec: &Tensor,
    truth: &Tensor,
    m: &Tensor,
    known: Option<&Tensor>,
    bones: &[(usize, usize)],
    lambda: f64,
) -> Result<(Tensor, Tensor, Tensor)> {
    let mm = m.unsqueeze(3)?;
    let mut missing = (1.0 - &mm)?;
    if let Some(k) = known {
        missing = missing.broadcast_mul(&k.unsqueeze(3)?)?;
    }
    let count = (missing.sum_all()? * 3.0)?.clamp(1.0, f64::MAX)?;
    let rec_loss = ((rec - truth)?.sqr()?.broadcast_mul(&missing)?.sum_all()? / count)?;
    let xstar = (mm.broadcast_mul(truth)? + (1.0 - &mm)?.broadcast_mul(rec)?)?;
    let (a, b): (Vec<u32>, Vec<u32>) = bones.iter().map(|(c, p)| (*c as u32, *p as u32)).unzip();
    let dev = rec.device();
    let ia = Tensor::from_vec(a, bones.len(), dev)?;
    let ib = Tensor::from_vec(b, bones.len(), dev)?;
    let len = |x: &Tensor| -> Result<Tensor> {
        let d = (x.index_select(&ia, 2)? - x.index_select(&ib, 2)?)?;
        (d.sqr()?.sum(D::Minus1)? + 1e-9)?.sqrt()
    };
    let err = (len(&xstar)? - len(truth)?)?.sqr()?;
    let bone_loss = match known {
        None => err.mean_all()?,
        Some(k) => {
            let w = (k.index_select(&ia, 2)? * k.index_select(&ib, 2)?)?;
            (err.mul(&w)?.sum_all()? / w.sum_all()?.clamp(1.0, f64::MAX)?)?
        }
    };
    let total = (&rec_loss + (bone_loss.clone() * lambda)?)?;
    Ok((total, rec_loss, bone_loss))
}
