//! The RGN-TPR fill. The network runs at the canonical rate: a take at 120 Hz
//! is read as 4 interleaved 30 Hz sequences (phases), so every native frame
//! gets its own estimate. Overlapping windows (hop T/2) are blended with
//! Hann weights, which fills gaps at any length and any position; gaps longer
//! than a window are filled from the observed joints around them, window by
//! window. Gaps of up to `short_gap` native frames (the model folder's
//! [`super::FillSettings`]) go to linear interpolation, or hold the nearest
//! sample at a track's ends, which is more accurate there (chosen on the
//! training takes, see docs/fill_settings.md). Each fill
//! is then blended into the observed samples at its ends (§3.5): the
//! difference between the network's estimate and the observed sample at each
//! end is spread linearly across the gap, and a moving average of `smooth`
//! frames removes the rest of any step.

use super::data::{stride, window_input};
use super::rgn_tpr::RgnTpr;
use super::{ModelError, ModelFiles, ModelMeta};
use crate::domain::{Gap, Take};
use crate::fill::interp::{hold, linear_gap};
use crate::fill::{FillError, FillMethod, FillResult, GapFill, Progress};
use candle_core::{DType, Device, Tensor};
use candle_nn::VarBuilder;
use glam::DVec3;
use std::path::Path;

/// The fewest of the layout's tracks a take with part of it needs (a
/// lower-body marker set solves to 9: the root and four joints a leg).
pub const MIN_PARTIAL_TRACKS: usize = 9;

pub struct RgnTprFill {
    model: RgnTpr,
    /// The network of `meta.fill.with`, averaged with `model`, and its folder.
    partner: Option<(std::path::PathBuf, RgnTpr)>,
    /// The model folder's metadata; `meta.fill` says how the network is used
    /// (short gaps to linear, mirror averaging, bone projection).
    pub meta: ModelMeta,
    /// Moving-average window (native frames) at the fill boundaries; 0 = off.
    pub smooth: usize,
    /// Windows per forward pass.
    pub batch: usize,
}

impl RgnTprFill {
    /// Load weights and metadata from a model folder (the shipped one is
    /// [`super::shipped_dir`]).
    pub fn load(dir: &Path) -> Result<RgnTprFill, ModelError> {
        let (model, mut meta) = Self::network(dir)?;
        if let Some(other) = meta.fill.with.as_mut().filter(|p| p.is_relative()) {
            *other = dir.join(&*other);
        }
        let mut fill = RgnTprFill { model, partner: None, meta, smooth: 5, batch: 32 };
        fill.load_partner()?;
        Ok(fill)
    }

    /// A model folder's network and metadata.
    fn network(dir: &Path) -> Result<(RgnTpr, ModelMeta), ModelError> {
        let files = ModelFiles::in_dir(dir);
        let meta = ModelMeta::load(dir)?;
        let dev = Device::Cpu;
        let tensors = candle_core::safetensors::load(&files.weights, &dev)
            .map_err(|e| ModelError::new(&files.weights, format!("cannot load weights: {e}")))?;
        let vb = VarBuilder::from_tensors(tensors, DType::F32, &dev);
        let model = RgnTpr::load(vb, &meta.config, &meta.layout)
            .map_err(|e| ModelError::new(&files.weights, format!("weights do not fit the model: {e}")))?;
        Ok((model, meta))
    }

    /// Load the network of `meta.fill.with` (none: drop any), which must have
    /// this one's configuration and layout; its own `with` is not followed.
    pub fn load_partner(&mut self) -> Result<(), ModelError> {
        let Some(dir) = self.meta.fill.with.clone() else {
            self.partner = None;
            return Ok(());
        };
        if self.partner.as_ref().is_some_and(|(d, _)| *d == dir) {
            return Ok(());
        }
        let (model, meta) = Self::network(&dir)?;
        if meta.config != self.meta.config
            || meta.layout != self.meta.layout
            || meta.track_names != self.meta.track_names
        {
            return Err(ModelError::new(
                &ModelFiles::in_dir(&dir).meta,
                "this network's configuration or layout differs from the one it is to be averaged with",
            ));
        }
        self.partner = Some((dir, model));
        Ok(())
    }

    /// A fill from a model in memory (adapt-to-take).
    pub fn from_model(model: RgnTpr, meta: ModelMeta) -> RgnTprFill {
        RgnTprFill { model, partner: None, meta, smooth: 5, batch: 32 }
    }

    /// Track index of each model joint (None: the take lacks it), or why the
    /// take does not fit. A name that occurs more than once (C3D files can
    /// repeat a marker set's labels) maps its k-th occurrence to the take's
    /// k-th track of that name. A take with part of the layout (a skeleton
    /// solved from a marker set: its joints have the layout's names) fits if
    /// it has the root and at least [`MIN_PARTIAL_TRACKS`] of the tracks; the
    /// network sees the others as missing throughout.
    pub fn joint_map(&self, take: &Take) -> Result<Vec<Option<usize>>, ModelError> {
        let mut used = vec![false; take.tracks.len()];
        let mut map = Vec::with_capacity(self.meta.track_names.len());
        let mut missing: Vec<&String> = Vec::new();
        for n in &self.meta.track_names {
            let found = (0..take.tracks.len()).find(|&i| !used[i] && take.tracks[i].name == *n);
            if let Some(i) = found {
                used[i] = true;
            } else {
                missing.push(n);
            }
            map.push(found);
        }
        let present = map.iter().flatten().count();
        if !missing.is_empty() && (map[0].is_none() || present < MIN_PARTIAL_TRACKS) {
            return Err(ModelError::plain(format!(
                "the pretrained RGN-TPR weights fit the CMU/HDM05 {}-joint layout; this take lacks {} of its tracks ({}…){}: \
                 use --adapt to fine-tune on the take, or a classical method",
                self.meta.track_names.len(),
                missing.len(),
                missing.iter().take(3).map(|s| s.as_str()).collect::<Vec<_>>().join(", "),
                if present > 0 {
                    format!(", and part of it fits only with the root and at least {MIN_PARTIAL_TRACKS} of them")
                } else {
                    String::new()
                }
            )));
        }
        Ok(map)
    }

    /// The network's estimate at every native frame and model joint (mm),
    /// for the frames in `need` (others stay zero).
    /// With change (7), `prior` is the take after its seeded-PCA fill.
    fn estimates(
        &self,
        take: &Take,
        prior: Option<&Take>,
        map: &[Option<usize>],
        need: &[bool],
        progress: &Progress,
    ) -> Result<Vec<DVec3>, FillError> {
        let fail = |e: candle_core::Error| FillError::Failed(format!("RGN-TPR: {e}"));
        let (t, j) = (self.meta.config.window, map.len());
        let n = take.frames();
        let s = stride(take.frame_rate);
        let mut acc = vec![DVec3::ZERO; n * j];
        let mut wsum = vec![0f64; n];
        // windows: (phase, start in canonical frames, length, mirrored, turn about the vertical)
        let mut windows = Vec::new();
        let turns = self.meta.fill.turns.max(1);
        let turn = |i: usize| (std::f64::consts::TAU * i as f64 / turns as f64).sin_cos();
        let mirror = super::parts::mirror_map(&self.meta.layout, j);
        for phase in 0..s.min(n) {
            let len = (n - phase).div_ceil(s);
            let mut starts: Vec<usize> = (0..len.saturating_sub(t) + 1).step_by(t / 2).collect();
            if len > t && *starts.last().unwrap_or(&0) != len - t {
                starts.push(len - t);
            }
            for st in starts {
                let touches = (st..(st + t).min(len)).any(|c| need[phase + c * s]);
                if touches {
                    for i in 0..turns {
                        windows.push((phase, st, len, false, turn(i)));
                        if self.meta.fill.mirror_average {
                            windows.push((phase, st, len, true, turn(i)));
                        }
                    }
                }
            }
        }
        let hann: Vec<f64> =
            (0..t).map(|i| (std::f64::consts::PI * (i as f64 + 0.5) / t as f64).sin().powi(2) + 1e-3).collect();
        // the batches' reconstructions, a batch per thread, and the references they are relative to
        let chunks: Vec<_> = windows.chunks(self.batch).collect();
        let started = std::sync::atomic::AtomicUsize::new(0);
        type Batch = (Vec<f32>, Vec<Vec<[f32; 3]>>);
        let reconstruct = |bi: usize| -> Result<Batch, FillError> {
            let done = started.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            progress.check(done as f32 / chunks.len() as f32)?;
            let chunk = chunks[bi];
            let (mut xs, mut ms, mut centres) = (Vec::new(), Vec::new(), Vec::new());
            for &(phase, st, len, flip, (sin, cos)) in chunk {
                let mut pts = Vec::with_capacity(t * j);
                let mut m = Vec::with_capacity(t * j);
                let mut pr = Vec::with_capacity(if prior.is_some() { t * j } else { 0 });
                // mirrored: left and right swapped, reflected in the vertical Y–Z plane, then
                // turned about Y (as in training, `data::sample`)
                let metres = |p: DVec3| {
                    let p = p / 1000.0;
                    let x = if flip { -p.x } else { p.x };
                    [(cos * x + sin * p.z) as f32, p.y as f32, (-sin * x + cos * p.z) as f32]
                };
                for c in st..st + t {
                    for jj in 0..j {
                        match map[if flip { mirror[jj] } else { jj }].filter(|_| c < len) {
                            Some(ti) => {
                                let tr = &take.tracks[ti];
                                let f = phase + c * s;
                                pts.push(metres(tr.positions[f]));
                                m.push(if tr.valid[f] { 1f32 } else { 0.0 });
                                if let Some(p) = prior {
                                    pr.push(metres(p.tracks[ti].positions[f]));
                                }
                            }
                            // past the end of a short take, or a joint the take lacks: padding, seen as missing
                            None => {
                                pts.push([0.0; 3]);
                                m.push(0.0);
                                if prior.is_some() {
                                    pr.push([0.0; 3]);
                                }
                            }
                        }
                    }
                }
                let (xw, refs) = window_input(&pts, &m, j, &self.meta.config, prior.map(|_| pr.as_slice()));
                xs.extend(xw);
                ms.extend(m);
                centres.push(refs);
            }
            let b = chunk.len();
            let x = Tensor::from_vec(xs, (b, t, j, 3), &Device::Cpu).map_err(fail)?;
            let m = Tensor::from_vec(ms, (b, t, j), &Device::Cpu).map_err(fail)?;
            let mut rec = self.model.reconstruct(&x, &m).map_err(fail)?;
            if let Some((_, other)) = &self.partner {
                rec =
                    (rec + other.reconstruct(&x, &m).map_err(fail)?).and_then(|r| r.affine(0.5, 0.0)).map_err(fail)?;
            }
            let rec: Vec<f32> = rec.flatten_all().and_then(|r| r.to_vec1()).map_err(fail)?;
            Ok((rec, centres))
        };
        // a few batches per thread at a time, summed in window order (so the fill does not
        // depend on the threads) before the next: a long take's reconstructions are not all held
        let group = 4 * super::products::threads();
        for first in (0..chunks.len()).step_by(group) {
            let last = (first + group).min(chunks.len());
            let batches = super::products::each_on_its_own_thread(last - first, |i| reconstruct(first + i))?;
            for (chunk, (rec, centres)) in chunks[first..last].iter().zip(batches) {
                for (wi, &(phase, st, len, flip, (sin, cos))) in chunk.iter().enumerate() {
                    for (k, &w) in hann.iter().enumerate() {
                        let c = st + k;
                        if c >= len {
                            break;
                        }
                        let ctr = centres[wi][k];
                        let f = phase + c * s;
                        wsum[f] += w;
                        for (jj, &mirrored) in mirror.iter().enumerate() {
                            let o = ((wi * t + k) * j + jj) * 3;
                            let q = DVec3::new(
                                (rec[o] + ctr[0]) as f64,
                                (rec[o + 1] + ctr[1]) as f64,
                                (rec[o + 2] + ctr[2]) as f64,
                            );
                            // turned back, then (below) reflected back
                            let mut p = DVec3::new(cos * q.x - sin * q.z, q.y, sin * q.x + cos * q.z) * 1000.0;
                            let target = if flip {
                                p.x = -p.x;
                                mirrored
                            } else {
                                jj
                            };
                            acc[f * j + target] += p * w;
                        }
                    }
                }
            }
        }
        for f in 0..n {
            if wsum[f] > 0.0 {
                for jj in 0..j {
                    acc[f * j + jj] /= wsum[f];
                }
            }
        }
        Ok(acc)
    }
}

/// Blend a fill into the observed samples at its ends (end of §3.5).
pub fn blend_boundaries(take: &Take, g: &Gap, est: &dyn Fn(usize) -> DVec3, smooth: usize) -> Vec<DVec3> {
    let t = &take.tracks[g.track];
    let n = t.positions.len();
    let d0 = (g.start > 0).then(|| t.positions[g.start - 1] - est(g.start - 1));
    let d1 = (g.end() < n).then(|| t.positions[g.end()] - est(g.end()));
    let (d0, d1) = match (d0, d1) {
        (Some(a), Some(b)) => (a, b),
        (Some(a), None) => (a, a),
        (None, Some(b)) => (b, b),
        (None, None) => (DVec3::ZERO, DVec3::ZERO),
    };
    let raw: Vec<DVec3> =
        (0..g.len).map(|k| est(g.start + k) + d0.lerp(d1, (k + 1) as f64 / (g.len + 1) as f64)).collect();
    if smooth < 2 {
        return raw;
    }
    // moving average over the fill with the observed neighbours as context
    let half = smooth / 2;
    let at = |f: isize| -> Option<DVec3> {
        if f < 0 || f as usize >= n {
            None
        } else if (f as usize) >= g.start && (f as usize) < g.end() {
            Some(raw[f as usize - g.start])
        } else {
            t.valid[f as usize].then(|| t.positions[f as usize])
        }
    };
    (0..g.len)
        .map(|k| {
            let f = (g.start + k) as isize;
            let (mut sum, mut cnt) = (DVec3::ZERO, 0.0);
            for o in -(half as isize)..=(half as isize) {
                if let Some(p) = at(f + o) {
                    sum += p;
                    cnt += 1.0;
                }
            }
            if cnt > 0.0 { sum / cnt } else { raw[k] }
        })
        .collect()
}

impl FillMethod for RgnTprFill {
    fn name(&self) -> &'static str {
        match self.meta.config.variant {
            super::rgn_tpr::Variant::Paper => "rgn-tpr",
            super::rgn_tpr::Variant::Plus => "rgn-tpr-plus",
        }
    }

    fn unsuited(&self, take: &Take) -> Option<String> {
        self.joint_map(take).err().map(|e| e.to_string())
    }

    fn fill(&self, take: &Take, gaps: &[Gap], progress: &Progress) -> Result<FillResult, FillError> {
        let map = self.joint_map(take)?;
        let n = take.frames();
        let short_gap = self.meta.fill.short_gap;
        // a long gap's network fill: the estimate of its joint blended into the observed ends
        let j = map.len();
        let joint_of = |g: &Gap| map.iter().position(|&t| t == Some(g.track));
        let blended = |est: &[DVec3], g: &Gap, jj: usize| blend_boundaries(take, g, &|f| est[f * j + jj], self.smooth);
        let long: Vec<&Gap> = gaps.iter().filter(|g| g.len > short_gap).collect();
        let need_of = |gaps: &[&Gap]| {
            let mut need = vec![false; n];
            for g in gaps {
                // the frames either side too: the boundary blend needs the estimate there
                for v in &mut need[g.start.saturating_sub(1)..(g.end() + 1).min(n)] {
                    *v = true;
                }
            }
            need
        };
        let need = need_of(&long);
        // the take's own seeded-PCA fill: the prior of change (7), over every gap,
        // and the estimate averaged into the network's by change (5)
        let w_pca = self.meta.fill.pca_weight;
        let with_prior = self.meta.config.prior_input();
        let seeded_pca = |gaps: &[Gap], progress: &Progress| crate::fill::pca::Pca::seeded().fill(take, gaps, progress);
        let network = |prior: Option<&Take>| self.estimates(take, prior, &map, &need, progress);
        let owned: Vec<Gap> = long.iter().map(|g| **g).collect();
        let (res, est) = if long.is_empty() {
            (None, vec![])
        } else if w_pca >= 1.0 && !with_prior {
            // seeded PCA carries every long gap whole (adapt-to-take's strict choice): the
            // network runs only for a gap it leaves, its estimate unused elsewhere
            let res = seeded_pca(&owned, progress)?;
            let done: std::collections::HashSet<(usize, usize)> =
                res.fills.iter().map(|f| (f.gap.track, f.gap.start)).collect();
            let left: Vec<&Gap> = long.iter().copied().filter(|g| !done.contains(&(g.track, g.start))).collect();
            let left = need_of(&left);
            let est = match left.iter().any(|&v| v) {
                true => self.estimates(take, None, &map, &left, progress)?,
                false => vec![],
            };
            (Some(res), est)
        } else if with_prior {
            let every = crate::fill::select_gaps(
                take,
                &crate::fill::FillOptions { edges: crate::fill::Edges::Hold, max_gap: None },
            );
            let res = seeded_pca(&every, progress)?;
            let mut p = take.clone();
            crate::fill::apply(&mut p, &res);
            let est = network(Some(&p))?;
            (Some(res), est)
        } else if self.meta.fill.seeds_pca_from_network(with_prior) {
            // the network first, over every long gap of the take (each a neighbour's seed), blended
            // into its ends as below; then PCA from those seeds, every marker a neighbour
            let all: Vec<Gap> = crate::domain::find_gaps(take)
                .into_iter()
                .filter(|g| g.len > short_gap && map.contains(&Some(g.track)))
                .collect();
            let est = self.estimates(take, None, &map, &need_of(&all.iter().collect::<Vec<_>>()), progress)?;
            let fills = all.iter().filter_map(|g| Some(GapFill { gap: *g, positions: blended(&est, g, joint_of(g)?) }));
            let seeds = FillResult { fills: fills.collect(), ..Default::default() };
            let pca = crate::fill::pca::Pca { seed_observed: 0.0, ..crate::fill::pca::Pca::seeded() };
            let quiet = Progress { report: &|_| {}, cancel: progress.cancel };
            (Some(pca.fill_seeded_by(take, &seeds, &owned, &quiet)?), est)
        } else if w_pca > 0.0 {
            // not the network's input here, so made on a thread of its own beside it (perf: made
            // before it, it was an eighth of auto's time); the network reports the progress
            let quiet = Progress { report: &|_| {}, cancel: progress.cancel };
            let (res, est) = std::thread::scope(|s| {
                let res = s.spawn(|| seeded_pca(&owned, &quiet));
                let est = network(None);
                (res.join().unwrap_or_else(|p| std::panic::resume_unwind(p)), est)
            });
            (Some(res?), est?)
        } else {
            (None, network(None)?)
        };
        let mut pca = std::collections::HashMap::new();
        for f in res.into_iter().flat_map(|r| r.fills) {
            pca.insert((f.gap.track, f.gap.start), f.positions);
        }
        let mut fills = Vec::with_capacity(gaps.len());
        for g in gaps {
            let positions = if g.len <= short_gap {
                // short gaps: interpolation, or the nearest sample held at a track's ends
                match g.is_interior(n) {
                    true => linear_gap(take, g),
                    false => match hold(take, g) {
                        Some(p) => p,
                        None => continue,
                    },
                }
            } else if let Some(jj) = joint_of(g) {
                if let Some(q) = pca.get(&(g.track, g.start)).filter(|_| w_pca >= 1.0) {
                    // what the blend below gives at weight 1, to the bit (x·0 + y·1 = y)
                    fills.push(GapFill { gap: *g, positions: q.clone() });
                    continue;
                }
                let mut p = blended(&est, g, jj);
                if let Some(q) = pca.get(&(g.track, g.start)).filter(|_| w_pca > 0.0) {
                    for (a, b) in p.iter_mut().zip(q) {
                        *a = a.lerp(*b, w_pca);
                    }
                }
                p
            } else {
                // a track the model does not know: leave it to the classical fills
                continue;
            };
            fills.push(GapFill { gap: *g, positions });
        }
        if self.meta.fill.project_bones {
            let share = crate::fill::bones::Share::of(self.meta.fill.weighted_bones);
            crate::fill::bones::project_bones_shared(take, &mut fills, crate::fill::bones::SWEEPS, share);
        }
        progress.check(1.0)?;
        Ok(FillResult { fills, ..Default::default() })
    }
}
