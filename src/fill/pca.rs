//! PCA fill after Gløersen & Federolf 2016 (PLoS ONE 11(3):e0152616),
//! strategy R2 with distance weights: each target marker is reconstructed
//! from a PCA model of the markers that are observed whenever it is missing,
//! weighted by exp(-d²/2σ²) of their distance to it (σ = 200 mm), the target
//! itself weighted 0.02, keeping the components that make up 99 % of the
//! summed singular values. A gap frame is projected onto those components with
//! the target's coordinates set to the mean, and the target read back.
//!
//! R2 drops every neighbour whose gaps overlap the target's. Under random or
//! occlusion masks that is most of them, and R2 then has nothing to work
//! from; `pca-seeded` first fills every other marker linearly, so all of
//! them are neighbours, and then runs R2.

// index loops mirror the matrix algebra they implement
#![allow(clippy::needless_range_loop)]

use super::interp::{Linear, linear_gap};
use super::{FillError, FillMethod, FillResult, GapFill, Progress};
use crate::domain::linalg::symmetric_eigen;
use crate::domain::{Gap, Take, mask_gaps};
use glam::DVec3;

pub struct Pca {
    pub sigma_mm: f64,
    pub target_weight: f64,
    pub energy: f64,
    /// Fill the other markers linearly first (the seeded variant).
    pub seeded: bool,
}

impl Pca {
    pub fn r2() -> Pca {
        Pca { sigma_mm: 200.0, target_weight: 0.02, energy: 0.99, seeded: false }
    }

    pub fn seeded() -> Pca {
        Pca { seeded: true, ..Pca::r2() }
    }
}

impl Pca {
    /// Fill every gap of one target track from `take` (whose other tracks may
    /// already be seeded).
    fn fill_track(&self, take: &Take, target: usize, gaps: &[Gap]) -> Vec<GapFill> {
        let n = take.frames();
        let tt = &take.tracks[target];
        let missing: Vec<usize> = gaps.iter().flat_map(|g| g.start..g.end()).collect();
        // R2: neighbours observed on every frame the target is missing
        let neighbours: Vec<usize> = (0..take.tracks.len())
            .filter(|&i| i != target && missing.iter().all(|&f| take.tracks[i].valid[f]))
            .collect();
        let train: Vec<usize> =
            (0..n).filter(|&f| tt.valid[f] && neighbours.iter().all(|&i| take.tracks[i].valid[f])).collect();
        if train.len() < 20 {
            return vec![];
        }
        // distance weights from the mean distance to the target over the training frames
        let mut weights: Vec<f64> = neighbours
            .iter()
            .map(|&i| {
                let d = train.iter().map(|&f| take.tracks[i].positions[f].distance(tt.positions[f])).sum::<f64>()
                    / train.len() as f64;
                (-(d * d) / (2.0 * self.sigma_mm * self.sigma_mm)).exp()
            })
            .collect();
        // fewer than 3 neighbours near enough to weigh in (within ~0.5 m):
        // the model would be extrapolating; leave it to the fallback
        if weights.iter().filter(|w| **w >= 0.05).count() < 3 {
            return vec![];
        }
        weights.push(self.target_weight);
        let cols: Vec<usize> = neighbours.iter().copied().chain(std::iter::once(target)).collect();
        let dim = cols.len() * 3;
        let value = |f: usize, c: usize| -> f64 { take.tracks[cols[c / 3]].positions[f][c % 3] };
        let mut mean = vec![0.0; dim];
        for &f in &train {
            for c in 0..dim {
                mean[c] += value(f, c);
            }
        }
        for m in mean.iter_mut() {
            *m /= train.len() as f64;
        }
        let w = |c: usize| weights[c / 3];
        // covariance of the weighted, centred data
        let mut cov = vec![vec![0.0; dim]; dim];
        let mut row = vec![0.0; dim];
        for &f in &train {
            for c in 0..dim {
                row[c] = (value(f, c) - mean[c]) * w(c);
            }
            for a in 0..dim {
                let ra = row[a];
                for b in a..dim {
                    cov[a][b] += ra * row[b];
                }
            }
        }
        for a in 0..dim {
            for b in 0..a {
                cov[a][b] = cov[b][a];
            }
        }
        let (vals, vecs) = symmetric_eigen(cov);
        // components up to 99 % of the summed singular values
        let sv: Vec<f64> = vals.iter().map(|v| v.sqrt()).collect();
        let total: f64 = sv.iter().sum();
        let mut keep = 0;
        let mut acc = 0.0;
        while keep < sv.len() && acc < self.energy * total {
            acc += sv[keep];
            keep += 1;
        }
        let keep = keep.max(1);
        let tcol = dim - 3;
        let mut out = Vec::new();
        for g in gaps {
            let mut positions = Vec::with_capacity(g.len);
            for f in g.start..g.end() {
                for c in 0..dim {
                    // the target's own coordinates are unknown: at the mean (0 once centred)
                    row[c] = if c >= tcol { 0.0 } else { (value(f, c) - mean[c]) * w(c) };
                }
                let mut rec = [0.0; 3];
                for k in 0..keep {
                    let score: f64 = (0..dim).map(|c| row[c] * vecs[c][k]).sum();
                    for (a, r) in rec.iter_mut().enumerate() {
                        *r += score * vecs[tcol + a][k];
                    }
                }
                positions.push(DVec3::new(
                    rec[0] / w(tcol) + mean[tcol],
                    rec[1] / w(tcol + 1) + mean[tcol + 1],
                    rec[2] / w(tcol + 2) + mean[tcol + 2],
                ));
            }
            out.push(GapFill { gap: *g, positions });
        }
        out
    }
}

impl FillMethod for Pca {
    fn name(&self) -> &'static str {
        if self.seeded { "pca-seeded" } else { "pca" }
    }

    fn fill(&self, take: &Take, gaps: &[Gap], progress: &Progress) -> Result<FillResult, FillError> {
        let n = take.frames();
        // seeded: every track's interior gaps filled linearly, edges held
        let seeded = if self.seeded {
            let mut t = take.clone();
            let all: Vec<Gap> = t.tracks.iter().enumerate().flat_map(|(i, tr)| mask_gaps(i, &tr.valid)).collect();
            let res = super::fill_quiet(&Linear, &t, &all.iter().copied().filter(|g| g.len < n).collect::<Vec<_>>())?;
            super::apply(&mut t, &res);
            let edges: Vec<Gap> = all.into_iter().filter(|g| !g.is_interior(n) && g.len < n).collect();
            let held = super::interp::hold_all(&t, &edges);
            super::apply(&mut t, &held);
            Some(t)
        } else {
            None
        };
        let mut tracks: Vec<usize> = gaps.iter().map(|g| g.track).collect();
        tracks.sort_unstable();
        tracks.dedup();
        let mut fills = Vec::new();
        for (i, &track) in tracks.iter().enumerate() {
            progress.check(i as f32 / tracks.len().max(1) as f32)?;
            let mine: Vec<Gap> = gaps.iter().copied().filter(|g| g.track == track).collect();
            let source = match &seeded {
                Some(s) => {
                    // the target's own gaps must read as missing in the seeded copy
                    let mut s = s.clone();
                    s.tracks[track].valid.clone_from(&take.tracks[track].valid);
                    s
                }
                None => take.clone(),
            };
            let got = self.fill_track(&source, track, &mine);
            // where R2 has no model (no neighbours), fall back to linear inside the interior
            for g in &mine {
                if let Some(f) = got.iter().find(|f| f.gap == *g) {
                    fills.push(f.clone());
                } else if g.is_interior(n) {
                    fills.push(GapFill { gap: *g, positions: linear_gap(take, g) });
                }
            }
        }
        progress.check(1.0)?;
        Ok(FillResult { fills })
    }
}
