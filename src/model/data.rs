//! Training windows: takes resampled to the canonical rate, per-window
//! normalisation, augmentation and the mixture of missing-data masks.

use super::rgn_tpr::Normalisation;
use rand::Rng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, LogNormal};
use serde::{Deserialize, Serialize};

/// The rate the network sees: 30 Hz, so a 64-frame window spans 2.1 s.
pub const CANONICAL_RATE: f64 = 30.0;

/// A complete take at the canonical rate, positions in metres, `[frame][joint]`.
/// For change (7) a clip also carries a mask drawn over the whole take and
/// the take's seeded-PCA fill of what it removed ([`corrupted_clip`]):
/// windows then take their mask and prior from it, as a fill would see them.
#[derive(Debug, Clone)]
pub struct Clip {
    pub name: String,
    pub frames: Vec<Vec<[f32; 3]>>,
    /// `[frame][joint]`, 1 = observed.
    pub mask: Option<Vec<Vec<f32>>>,
    /// The seeded-PCA fill at every entry (observed ones as they are), metres.
    pub prior: Option<Vec<Vec<[f32; 3]>>>,
}

/// Every `step`-th frame of a take, from `phase`, in metres.
pub fn clip_from_take(take: &crate::domain::Take, phase: usize) -> Clip {
    let step = stride(take.frame_rate);
    let frames = (phase..take.frames())
        .step_by(step)
        .map(|f| {
            take.tracks
                .iter()
                .map(|t| {
                    let p = t.positions[f] / 1000.0;
                    [p.x as f32, p.y as f32, p.z as f32]
                })
                .collect()
        })
        .collect();
    Clip { name: take.provenance.path.clone(), frames, mask: None, prior: None }
}

/// A clip of the complete take `truth` with the mask of `corrupted` (the
/// same take with samples removed) and the prior `filled` (`corrupted` after
/// its seeded-PCA fill), every `step`-th frame from `phase`.
pub fn corrupted_clip(
    truth: &crate::domain::Take,
    corrupted: &crate::domain::Take,
    filled: &crate::domain::Take,
    phase: usize,
) -> Clip {
    let mut c = clip_from_take(truth, phase);
    let step = stride(truth.frame_rate);
    let frames: Vec<usize> = (phase..truth.frames()).step_by(step).collect();
    c.mask = Some(
        frames.iter().map(|&f| corrupted.tracks.iter().map(|t| if t.valid[f] { 1.0 } else { 0.0 }).collect()).collect(),
    );
    c.prior = Some(
        frames
            .iter()
            .map(|&f| {
                filled
                    .tracks
                    .iter()
                    .map(|t| {
                        let p = t.positions[f] / 1000.0;
                        [p.x as f32, p.y as f32, p.z as f32]
                    })
                    .collect()
            })
            .collect(),
    );
    c
}

/// Native frames per canonical frame.
pub fn stride(rate: f64) -> usize {
    ((rate / CANONICAL_RATE).round() as usize).max(1)
}

/// Centre of a window: the mean of its observed samples.
pub fn centre(x: &[[f32; 3]], m: &[f32]) -> [f32; 3] {
    let mut c = [0f64; 3];
    let mut n = 0.0;
    for (p, v) in x.iter().zip(m) {
        if *v > 0.5 {
            for a in 0..3 {
                c[a] += p[a] as f64;
            }
            n += 1.0;
        }
    }
    if n == 0.0 {
        return [0.0; 3];
    }
    [(c[0] / n) as f32, (c[1] / n) as f32, (c[2] / n) as f32]
}

/// What is subtracted from each frame of a window before the network sees it
/// (and added back to its output), one point per frame.
/// [`Normalisation::RootTrajectory`]: the root joint's (model joint 0)
/// trajectory, linearly interpolated over the frames where it is missing and
/// held at the window's ends; where the root is missing in the whole window,
/// the mean of the observed samples. [`Normalisation::WindowMean`]: that mean
/// at every frame (how the first shipped weights were trained).
pub fn reference(x: &[[f32; 3]], m: &[f32], t: usize, j: usize, norm: Normalisation) -> Vec<[f32; 3]> {
    let obs: Vec<usize> = match norm {
        Normalisation::WindowMean => vec![],
        Normalisation::RootTrajectory => (0..t).filter(|&f| m[f * j] > 0.5).collect(),
    };
    if obs.is_empty() {
        return vec![centre(x, m); t];
    }
    (0..t)
        .map(|f| {
            let next = obs.partition_point(|&o| o < f);
            let a = obs[next.saturating_sub(1).min(obs.len() - 1)];
            let b = obs[next.min(obs.len() - 1)];
            let (pa, pb) = (x[a * j], x[b * j]);
            let w = if b > a && f > a { (f - a) as f32 / (b - a) as f32 } else { 0.0 };
            [pa[0] + (pb[0] - pa[0]) * w, pa[1] + (pb[1] - pa[1]) * w, pa[2] + (pb[2] - pa[2]) * w]
        })
        .collect()
}

/// `pts` (`[frame][joint]`) minus each frame's reference, flattened, each
/// entry multiplied by `weight` (1 = keep, 0 = zero it).
pub fn relative_to(pts: &[[f32; 3]], refs: &[[f32; 3]], weight: &[f32], j: usize) -> Vec<f32> {
    let mut out = Vec::with_capacity(pts.len() * 3);
    for (i, (p, w)) in pts.iter().zip(weight).enumerate() {
        let r = refs[i / j];
        out.extend([(p[0] - r[0]) * w, (p[1] - r[1]) * w, (p[2] - r[2]) * w]);
    }
    out
}

/// What the network is given for a window of `pts` with mask `m`: the
/// positions relative to the window's reference, missing entries as `cfg`
/// says ([`model_input`], or with change (7) the `prior` at each entry);
/// and the reference, to add back to its output.
pub fn window_input(
    pts: &[[f32; 3]],
    m: &[f32],
    j: usize,
    cfg: &super::rgn_tpr::Config,
    prior: Option<&[[f32; 3]]>,
) -> (Vec<f32>, Vec<[f32; 3]>) {
    let t = pts.len() / j.max(1);
    let refs = reference(pts, m, t, j, cfg.normalisation);
    let mut x = relative_to(pts, &refs, m, j);
    match prior.filter(|_| cfg.prior_input()) {
        Some(prior) => {
            for (i, p) in prior.iter().enumerate() {
                if m[i] <= 0.5 {
                    let r = refs[i / j];
                    x[i * 3..i * 3 + 3].copy_from_slice(&[p[0] - r[0], p[1] - r[1], p[2] - r[2]]);
                }
            }
        }
        // a prior network without its prior (a window past a take's end) gets the interpolation
        None => model_input(&mut x, m, t, j, cfg.predicts_correction()),
    }
    (x, refs)
}

/// One training sample: positions (T·J·3), their mask (T·J), the truth,
/// and which entries the truth is scored on (T·J; 0 for a joint the
/// window's layout lacks, [`sample`]'s `present`).
pub struct Sample {
    pub x: Vec<f32>,
    pub m: Vec<f32>,
    pub truth: Vec<f32>,
    pub known: Vec<f32>,
}

/// Which kinds of mask training draws from (`gapless train --masks`;
/// docs/lopo_masks_notes.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Masks {
    /// Sparse random entries, whole-joint gaps and occlusion-like gaps, a third each.
    #[default]
    Mixture,
    /// Whole-joint and occlusion-like gaps, half each: the gaps the fill gives the
    /// network (the sparse kind's are mostly short enough for linear interpolation).
    Long,
    /// The sparse kind for half the windows, the other two a quarter each.
    Sparse,
}

/// Draw a mask of the kinds `masks` names (the `gapless corrupt` protocols'
/// kinds) plus short whole-body gaps, at the canonical rate. `pairs` are
/// joints removed together under the continuous protocol (the forearm points).
pub fn draw_mask(rng: &mut StdRng, t: usize, j: usize, pairs: &[(usize, usize)], masks: Masks) -> Vec<f32> {
    let mut m = vec![1f32; t * j];
    let kind = match masks {
        Masks::Mixture => rng.random_range(0..3),
        Masks::Long => rng.random_range(1..3),
        Masks::Sparse => [0, 0, 1, 2][rng.random_range(0..4)],
    };
    match kind {
        0 => {
            let mr = rng.random_range(0.1..0.4);
            for v in m.iter_mut() {
                if rng.random::<f64>() < mr {
                    *v = 0.0;
                }
            }
        }
        1 => {
            // 100 frames at 120 Hz = 25 canonical frames, whole joint
            let intervals = rng.random_range(1..=4);
            for _ in 0..intervals {
                let joint = rng.random_range(0..j);
                let len = 25.min(t);
                let s = rng.random_range(0..=t - len);
                let partner = pairs.iter().find_map(|&(a, b)| {
                    if a == joint {
                        Some(b)
                    } else if b == joint {
                        Some(a)
                    } else {
                        None
                    }
                });
                for f in s..s + len {
                    m[f * j + joint] = 0.0;
                    if let Some(p) = partner {
                        m[f * j + p] = 0.0;
                    }
                }
            }
        }
        _ => {
            // heavy-tailed gaps correlated across joints
            let target = rng.random_range(0.1..0.3) * (t * j) as f64;
            let lengths = LogNormal::new(3f64.ln(), 1.0).expect("valid");
            let mut removed = 0.0;
            while removed < target {
                let joint = rng.random_range(0..j);
                let len = (lengths.sample(rng).round() as usize).clamp(1, t);
                let s = rng.random_range(0..=t - len);
                let spread = rng.random_range(0..4);
                for dj in 0..=spread {
                    let jj = (joint + dj) % j;
                    for f in s..s + len {
                        if m[f * j + jj] > 0.0 {
                            m[f * j + jj] = 0.0;
                            removed += 1.0;
                        }
                    }
                }
            }
        }
    }
    if rng.random::<f64>() < 0.2 {
        let len = rng.random_range(1..=5).min(t);
        let s = rng.random_range(0..=t - len);
        for f in s..s + len {
            for jj in 0..j {
                m[f * j + jj] = 0.0;
            }
        }
    }
    // keep something to reason from
    if m.iter().all(|v| *v == 0.0) {
        m[0] = 1.0;
    }
    m
}

/// A window from a clip with augmentation (rotation about the vertical Y axis,
/// left/right mirroring) and a drawn mask, `cfg.window` frames from `start`,
/// normalised and filled in as `cfg` says ([`reference`], [`model_input`]).
/// With `present`, the joints it marks false are missing throughout the
/// window, as on a take whose layout lacks them, and are not scored.
#[allow(clippy::too_many_arguments)] // the window's inputs, each used once
pub fn sample(
    rng: &mut StdRng,
    clip: &Clip,
    start: usize,
    mirror: Option<&[usize]>,
    pairs: &[(usize, usize)],
    augment: bool,
    present: Option<&[bool]>,
    masks: Masks,
    cfg: &super::rgn_tpr::Config,
) -> Sample {
    let t = cfg.window;
    let j = clip.frames[0].len();
    let ang: f32 = if augment { rng.random_range(0.0..std::f32::consts::TAU) } else { 0.0 };
    let (s, c) = ang.sin_cos();
    let flip = augment && mirror.is_some() && rng.random::<bool>();
    let transform = |mut p: [f32; 3]| {
        if flip {
            p[0] = -p[0];
        }
        [c * p[0] + s * p[2], p[1], -s * p[0] + c * p[2]]
    };
    let src = |jj: usize| if flip { mirror.map_or(jj, |mm| mm[jj]) } else { jj };
    let mut pts = Vec::with_capacity(t * j);
    for f in start..start + t {
        for jj in 0..j {
            pts.push(transform(clip.frames[f][src(jj)]));
        }
    }
    // a clip corrupted as a whole take brings its own mask and prior; otherwise a window's own mask
    let (m, prior) = match (&clip.mask, &clip.prior) {
        (Some(mask), Some(prior)) => {
            let m: Vec<f32> = (start..start + t)
                .flat_map(|f| (0..j).map(move |jj| (f, jj)))
                .map(|(f, jj)| mask[f][src(jj)])
                .collect();
            let p: Vec<[f32; 3]> = (start..start + t)
                .flat_map(|f| (0..j).map(move |jj| (f, jj)))
                .map(|(f, jj)| transform(prior[f][src(jj)]))
                .collect();
            (m, Some(p))
        }
        _ => (draw_mask(rng, t, j, pairs, masks), None),
    };
    let mut m = m;
    let mut known = vec![1f32; t * j];
    if let Some(present) = present {
        for (i, (v, k)) in m.iter_mut().zip(known.iter_mut()).enumerate() {
            if !present[i % j] {
                (*v, *k) = (0.0, 0.0);
            }
        }
    }
    if let Some(i) = (0..t * j).find(|&i| known[i] > 0.0).filter(|_| m.iter().all(|v| *v == 0.0)) {
        // keep something to reason from (the entry is the truth, so the prior is not needed)
        m[i] = 1.0;
    }
    let (x, refs) = window_input(&pts, &m, j, cfg, prior.as_deref());
    let truth = relative_to(&pts, &refs, &vec![1.0; pts.len()], j);
    Sample { x, m, truth, known }
}

/// What the network is given for missing entries: zeros (the paper), or
/// per-joint linear interpolation held at the window's ends (the plus
/// variant). `x` is `[frame][joint][xyz]` flattened, already centred.
pub fn model_input(x: &mut [f32], m: &[f32], t: usize, j: usize, interpolate: bool) {
    if !interpolate {
        return;
    }
    for jj in 0..j {
        let obs: Vec<usize> = (0..t).filter(|&f| m[f * j + jj] > 0.5).collect();
        if obs.is_empty() {
            continue;
        }
        for f in 0..t {
            if m[f * j + jj] > 0.5 {
                continue;
            }
            let next = obs.partition_point(|&o| o < f);
            let (a, b) = match (next.checked_sub(1).map(|i| obs[i]), obs.get(next).copied()) {
                (Some(a), Some(b)) => (a, b),
                (Some(a), None) => (a, a),
                (None, Some(b)) => (b, b),
                (None, None) => continue,
            };
            let w = if b > a { (f - a) as f32 / (b - a) as f32 } else { 0.0 };
            for k in 0..3 {
                let va = x[(a * j + jj) * 3 + k];
                let vb = x[(b * j + jj) * 3 + k];
                x[(f * j + jj) * 3 + k] = va + (vb - va) * w;
            }
        }
    }
}
