//! PCA fill after Gløersen & Federolf 2016 (PLoS ONE 11(3):e0152616),
//! strategy R2, which builds on the PCA reconstruction of Federolf 2013
//! (PLoS ONE 8(10):e78689). What we follow, step by step, is the authors'
//! own MATLAB code (`PredictMissingMarkers.m`, the 2016 paper's supporting
//! information), with its defaults:
//!
//! 1. **Body-centred coordinates.** Every frame has the centroid of the
//!    markers that are observed in every frame subtracted (added back at
//!    the end). Without this the model has to explain the performer walking
//!    across the room with the same components as the posture; that is why
//!    our earlier version, in capture coordinates, fell apart on takes with
//!    much travel (CMU 01). Where no marker is complete (the reference code
//!    then produces no output at all) we take the centroid of the linearly
//!    pre-filled markers (edges held): our choice.
//! 2. **One model per target marker**, over all its missing frames. Its
//!    neighbours are chosen by two rules:
//!    - *distal*: a neighbour that has gaps of its own and is farther from
//!      the target than 0.5 × the target's mean distance to the other
//!      markers is dropped (complete markers are never dropped);
//!    - *overlap*: a neighbour missing in any frame the target is missing is
//!      dropped (R2 reconstructs from what is there, and never from guesses).
//!
//!    Distances are means over the frames where both markers are observed.
//! 3. **Weights and normalisation.** Each column is centred on its mean and
//!    divided by its standard deviation over the training frames (the
//!    frames where the target and every kept neighbour are observed), then
//!    multiplied by its marker's weight exp(-d²/2σ²) (σ = 200 mm); the
//!    target's own columns get weight 0.02, so that the model is fitted to
//!    the target but a frame's scores come from the neighbours.
//! 4. **Two PCAs**, of the training frames (N) and of the same frames with
//!    the target's columns zeroed (N₀), each keeping the components up to
//!    99 % of the summed singular values; k is the larger of the two counts.
//! 5. **Reconstruction**: a gap frame's scores on N₀'s k components (the
//!    target unknown, so zero) are mapped to the target. The reference code
//!    does this as x̂ = x₀ V₀ T V_Nᵀ with T = V_Nᵀ V₀ (after Federolf 2013's
//!    eq. 1). That product depends on the signs the eigen-solver happens to
//!    give its vectors: flipping them at random moved one benchmark case's
//!    error between 4.0 and 5.0 cm. We map the scores with the
//!    least-squares coefficients of the target on them over the training
//!    frames (principal-component regression), which is what the transfer
//!    from N₀'s scores to N's is for, and is sign-free. On the shared
//!    benchmark it is 0.90–1.04 × the reference's error under continuous
//!    gaps (docs/classical.md). The plain projection x₀ V_N V_Nᵀ (our earlier
//!    version) is 1.5–3.5 × worse: with k this large it passes the noise of
//!    the target-dominated trailing components on, amplified by 1 / 0.02.
//!
//! The seeded variant (`pca-seeded`): R2's overlap rule leaves nothing to
//! work from under random or occlusion masks, where most markers have gaps
//! somewhere in the target's. Seeding fills every other marker linearly
//! (edges held) first, and keeps a neighbour only if it is observed in at
//! least half of the target's missing frames: a neighbour missing through
//! most of the gap would pass its straight-line guess on to the target (the
//! forearm pairs of the continuous protocol, which vanish together, are the
//! extreme case). The distal rule does not apply; distance weights do.
//! This rule is the shared benchmark's reference; the papers do not seed.
//!
//! Only markers are centred on and used as neighbours: a C3D file's model
//! outputs (angles, forces, …; [`crate::domain::TrackKind`]) are not positions.
//!
//! Where R2's model has fewer than 3 neighbours, or fewer than 20 training
//! frames, the target's gaps fall back to linear interpolation (held at a
//! track's ends); the result counts those samples.
//!
//! Two additions of ours, not in the papers, were tried and chosen on the
//! training people by a rule written before the run
//! (docs/classical_settings.md):
//! - [`Pca::continuity`], on: the PCA estimate of an interior gap is shifted
//!   so that it meets the observed samples either side (its error at the
//!   two ends, interpolated linearly across the gap, is subtracted). A PCA
//!   model's error changes slowly, so this removes most of it at short gaps
//!   (seeded R2 under random masks: 0.99 → 0.14 cm, linear 0.14) and some
//!   at long ones (3–14 %);
//! - [`Pca::short_gap`], off (0): gaps of up to N frames at 120 Hz sent to
//!   linear interpolation; with continuity on, no N helped by 1 %;
//! - [`Pca::partner_guard`], on (docs/classical_settings_guard.md): a fill
//!   whose distance to the target's most rigid partner strays by more than
//!   6 standard deviations and 15 cm is replaced by linear interpolation
//!   when that keeps closer to it ([`plausible_or_fallback`]); 1.5–1.7 %
//!   lower error over the levels on the training people.

// index loops mirror the matrix algebra they implement
#![allow(clippy::needless_range_loop)]

use super::interp::{Linear, linear_or_hold};
use super::{FillError, FillMethod, FillResult, GapFill, Progress};
use crate::domain::linalg::{symmetric_eigen, symmetric_eigenvalues};
use crate::domain::{Gap, Take, mask_gaps};
use glam::DVec3;

#[derive(Debug, Clone)]
pub struct Pca {
    /// σ of the distance weights exp(-d²/2σ²), mm.
    pub sigma_mm: f64,
    /// Weight of the target's own columns (the reference's MMweight).
    pub target_weight: f64,
    /// Components kept: up to this share of the summed singular values.
    pub energy: f64,
    /// Distal rule: a gapped neighbour farther than this × the target's
    /// mean distance to the others is dropped (unseeded only).
    pub distal: f64,
    /// Fill the other markers linearly first (the seeded variant).
    pub seeded: bool,
    /// Seeded: a neighbour must be observed in at least this share of the
    /// target's missing frames.
    pub seed_observed: f64,
    /// Gaps of up to this many frames at 120 Hz go to linear interpolation.
    pub short_gap: usize,
    /// Shift each interior fill to meet the observed samples at its ends.
    pub continuity: bool,
    /// Replace a fill that strays from the target's most rigid partner by
    /// linear interpolation ([`plausible_or_fallback`]).
    pub partner_guard: bool,
}

impl Pca {
    /// R2 as the reference code runs it, with our additions as
    /// docs/classical_settings.md and docs/classical_settings_guard.md chose
    /// them on the training people: continuity on, no short-gap threshold,
    /// the partner guard on.
    pub fn r2() -> Pca {
        Pca {
            sigma_mm: 200.0,
            target_weight: 0.02,
            energy: 0.99,
            distal: 0.5,
            seeded: false,
            seed_observed: 0.5,
            short_gap: 0,
            continuity: true,
            partner_guard: true,
        }
    }

    pub fn seeded() -> Pca {
        Pca { seeded: true, ..Pca::r2() }
    }
}

/// Positions in body-centred coordinates, track by track, the centroid that
/// was taken off, and the raw sums over every frame that each target's
/// statistics start from.
struct Centred {
    tracks: Vec<Vec<DVec3>>,
    centroid: Vec<DVec3>,
    /// Made when the first model needs them (plain R2 under random gaps never does).
    sums: std::cell::OnceCell<Sums>,
}

impl Centred {
    fn sums(&self) -> &Sums {
        self.sums.get_or_init(|| Sums::of(&self.tracks))
    }
}

/// Σ x and Σ x xᵀ over all frames, per coordinate (3 per track).
struct Sums {
    sum: Vec<f64>,
    /// Upper triangle, row-major, d × d.
    sq: Vec<f64>,
    d: usize,
}

impl Sums {
    fn of(tracks: &[Vec<DVec3>]) -> Sums {
        let d = tracks.len() * 3;
        let n = tracks.first().map_or(0, |t| t.len());
        let (mut sum, mut sq) = (vec![0.0; d], vec![0.0; d * d]);
        let mut row = vec![0.0; d];
        for f in 0..n {
            for (i, t) in tracks.iter().enumerate() {
                let p = t[f];
                row[i * 3..i * 3 + 3].copy_from_slice(&[p.x, p.y, p.z]);
            }
            accumulate(&mut sum, &mut sq, &row, 1.0);
        }
        Sums { sum, sq, d }
    }

    fn get(&self, a: usize, b: usize) -> f64 {
        self.sq[a.min(b) * self.d + a.max(b)]
    }
}

/// Adds `sign` × one frame's `row` to Σ x and its outer product to the upper
/// triangle of Σ x xᵀ (row-major, d × d). Each element sums its frames in the
/// same order as a scalar loop would; the slices only let it vectorise (this
/// was most of seeded PCA's time).
fn accumulate(sum: &mut [f64], sq: &mut [f64], row: &[f64], sign: f64) {
    let d = row.len();
    for a in 0..d {
        let ra = sign * row[a];
        sum[a] += ra;
        for (s, rb) in sq[a * d + a..(a + 1) * d].iter_mut().zip(&row[a..]) {
            *s += ra * rb;
        }
    }
}

/// Every track's interior gaps filled linearly and its edge gaps held; a
/// track with no sample stays as it is.
fn linearly_prefilled(take: &Take) -> Result<Take, FillError> {
    let n = take.frames();
    let mut t = take.clone();
    let all: Vec<Gap> = t.tracks.iter().enumerate().flat_map(|(i, tr)| mask_gaps(i, &tr.valid)).collect();
    let interior: Vec<Gap> = all.iter().copied().filter(|g| g.is_interior(n)).collect();
    let res = super::fill_quiet(&Linear, &t, &interior)?;
    super::apply(&mut t, &res);
    let edges: Vec<Gap> = all.into_iter().filter(|g| !g.is_interior(n) && g.len < n).collect();
    let held = super::interp::hold_all(&t, &edges);
    super::apply(&mut t, &held);
    Ok(t)
}

/// Step 1: subtract the centroid of the complete tracks (or of the
/// pre-filled ones where none is complete) from every frame of the
/// pre-filled take. (Unseeded R2 only reads pre-filled values at a gap's
/// two ends, for the continuity shift: its neighbours are observed in its
/// training and gap frames.)
fn centre(take: &Take, prefilled: &Take) -> Centred {
    let n = take.frames();
    let markers = || (0..take.tracks.len()).filter(|&i| take.tracks[i].kind.is_marker());
    let complete: Vec<usize> = markers().filter(|&i| take.tracks[i].valid.iter().all(|v| *v)).collect();
    let (basis, from): (Vec<usize>, &Take) = if complete.is_empty() {
        (markers().filter(|&i| take.tracks[i].valid.iter().any(|v| *v)).collect(), prefilled)
    } else {
        (complete, take)
    };
    let centroid: Vec<DVec3> = (0..n)
        .map(|f| {
            if basis.is_empty() {
                return DVec3::ZERO;
            }
            basis.iter().map(|&i| from.tracks[i].positions[f]).sum::<DVec3>() / basis.len() as f64
        })
        .collect();
    let tracks: Vec<Vec<DVec3>> =
        prefilled.tracks.iter().map(|t| t.positions.iter().zip(&centroid).map(|(p, c)| *p - *c).collect()).collect();
    Centred { tracks, centroid, sums: std::cell::OnceCell::new() }
}

/// Eigenvectors (as columns of `vecs`) up to `energy` of the summed
/// singular values (square roots of the covariance's eigenvalues).
fn components(vals: &[f64], energy: f64) -> usize {
    let sv: Vec<f64> = vals.iter().map(|v| v.max(0.0).sqrt()).collect();
    let total: f64 = sv.iter().sum();
    let mut keep = 0;
    let mut acc = 0.0;
    while keep < sv.len() && acc < energy * total {
        acc += sv[keep];
        keep += 1;
    }
    keep.max(1)
}

/// R2's model of one target: its columns, normalisation, N₀'s components
/// and the target's regression on their scores.
struct Model {
    /// Kept neighbours, then the target (3 columns each).
    cols: Vec<usize>,
    mean: Vec<f64>,
    /// Each column's standard deviation over its weight: a normalised value
    /// is (x − mean) / scale.
    scale: Vec<f64>,
    /// N₀'s first k components over the neighbour columns, one row of
    /// d − 3 each (k × (d − 3): a score is then a dot product along a row).
    components: Vec<Vec<f64>>,
    /// The target's coefficients on each component's score, k × 3 (mm).
    beta: Vec<[f64; 3]>,
}

impl Model {
    fn scores(&self, data: &Centred, f: usize) -> Vec<f64> {
        let dn = self.mean.len() - 3;
        let z0: Vec<f64> =
            (0..dn).map(|c| (data.tracks[self.cols[c / 3]][f][c % 3] - self.mean[c]) / self.scale[c]).collect();
        self.components.iter().map(|v| z0.iter().zip(v).map(|(z, v)| z * v).sum()).collect()
    }

    /// The target's reconstruction (body-centred) in frame `f` of `data`.
    fn reconstruct(&self, data: &Centred, f: usize) -> DVec3 {
        let s = self.scores(data, f);
        let dn = self.mean.len() - 3;
        let mut out = DVec3::new(self.mean[dn], self.mean[dn + 1], self.mean[dn + 2]);
        for (sb, beta) in s.iter().zip(&self.beta) {
            out += *sb * DVec3::from_array(*beta);
        }
        out
    }
}

impl Pca {
    /// Steps 2–4 for one target: None where R2 has no model (fewer than 3
    /// neighbours or 20 training frames).
    fn model(&self, take: &Take, data: &Centred, target: usize) -> Option<Model> {
        let n = take.frames();
        let tv = &take.tracks[target].valid;
        let missing: Vec<usize> = (0..n).filter(|&f| !tv[f]).collect();
        let mean_distance = |j: usize| -> Option<f64> {
            let jv = &take.tracks[j].valid;
            let (mut s, mut c) = (0.0, 0usize);
            for f in (0..n).filter(|&f| tv[f] && jv[f]) {
                s += data.tracks[j][f].distance(data.tracks[target][f]);
                c += 1;
            }
            (c > 0).then(|| s / c as f64)
        };
        // neighbours are markers: a model's outputs (angles in degrees, forces) are not positions.
        // The frame rules come first: they are cheap, and leave few to measure distances to
        let markers = (0..take.tracks.len()).filter(|&j| j != target && take.tracks[j].kind.is_marker());
        let complete = |j: usize| take.tracks[j].valid.iter().all(|v| *v);
        let candidates: Vec<usize> = markers
            .clone()
            .filter(|&j| {
                let jv = &take.tracks[j].valid;
                if self.seeded {
                    let seen = missing.iter().filter(|&&f| jv[f]).count();
                    seen as f64 >= self.seed_observed * missing.len() as f64
                } else {
                    complete(j) || missing.iter().all(|&f| jv[f])
                }
            })
            .collect();
        if candidates.len() < 3 {
            return None;
        }
        // the distal rule drops gapped neighbours far from the target, against its mean
        // distance to every marker (unseeded only)
        let needs_threshold = !self.seeded && candidates.iter().any(|&j| !complete(j));
        let threshold = if needs_threshold {
            let all: Vec<f64> = markers.filter_map(mean_distance).collect();
            if all.is_empty() { f64::INFINITY } else { self.distal * all.iter().sum::<f64>() / all.len() as f64 }
        } else {
            f64::INFINITY
        };
        let kept: Vec<(usize, f64)> = candidates
            .into_iter()
            .filter_map(|j| Some((j, mean_distance(j)?)))
            .filter(|&(j, d)| self.seeded || complete(j) || d <= threshold)
            .collect();
        if kept.len() < 3 {
            return None;
        }
        // training frames: the target and (unseeded) every kept neighbour observed
        let train: Vec<usize> =
            (0..n).filter(|&f| tv[f] && (self.seeded || kept.iter().all(|&(j, _)| take.tracks[j].valid[f]))).collect();
        if train.len() < 20 {
            return None;
        }
        let mut weights: Vec<f64> =
            kept.iter().map(|&(_, d)| (-(d * d) / (2.0 * self.sigma_mm * self.sigma_mm)).exp()).collect();
        weights.push(self.target_weight);
        let cols: Vec<usize> = kept.iter().map(|k| k.0).chain(std::iter::once(target)).collect();
        let d = cols.len() * 3;
        // raw sums over the training frames: the take's sums less the frames left out
        // (fewer than the training frames, mostly), or the training frames' own
        let col = |c: usize| cols[c / 3] * 3 + c % 3;
        let in_train = {
            let mut m = vec![false; n];
            train.iter().for_each(|&f| m[f] = true);
            m
        };
        let excluded: Vec<usize> = (0..n).filter(|&f| !in_train[f]).collect();
        let (mut sum, mut sq) = (vec![0.0; d], vec![0.0; d * d]);
        let (frames, sign) = if excluded.len() < train.len() {
            let sums = data.sums();
            for a in 0..d {
                sum[a] = sums.sum[col(a)];
                for b in a..d {
                    sq[a * d + b] = sums.get(col(a), col(b));
                }
            }
            (&excluded, -1.0)
        } else {
            (&train, 1.0)
        };
        let mut row = vec![0.0; d];
        for &f in frames {
            for c in 0..d {
                row[c] = data.tracks[cols[c / 3]][f][c % 3];
            }
            accumulate(&mut sum, &mut sq, &row, sign);
        }
        let m = train.len() as f64;
        let mean: Vec<f64> = sum.iter().map(|s| s / m).collect();
        // centred: Σ (x − μ)(x − μ)ᵀ = Σ x xᵀ − m μ μᵀ
        let centred = |a: usize, b: usize| sq[a.min(b) * d + a.max(b)] - m * mean[a] * mean[b];
        let scale: Vec<f64> = (0..d)
            .map(|c| {
                let sd = (centred(c, c).max(0.0) / m).sqrt();
                // a constant column: the reference sets its deviation to 1
                (if sd > 1e-9 { sd } else { 1.0 }) / weights[c / 3]
            })
            .collect();
        let cov: Vec<Vec<f64>> =
            (0..d).map(|a| (0..d).map(|b| centred(a, b) / (scale[a] * scale[b])).collect()).collect();
        let dn = d - 3;
        let cov0: Vec<Vec<f64>> = cov[..dn].iter().map(|r| r[..dn].to_vec()).collect();
        let (vals_0, v_0) = symmetric_eigen(cov0);
        // N's eigenvalues only count its components
        let k = components(&symmetric_eigenvalues(&cov), self.energy).max(components(&vals_0, self.energy)).min(dn);
        let components: Vec<Vec<f64>> = (0..k).map(|b| v_0.iter().map(|r| r[b]).collect()).collect();
        // step 5: the target regressed on N₀'s scores over the training frames. The scores are
        // uncorrelated with sums of squares λ_b, so each coefficient is the score's covariance
        // with the target over λ_b: (v_bᵀ C₀ₜ) / λ_b, in mm through the target's scale
        let beta: Vec<[f64; 3]> = (0..k)
            .map(|b| {
                let lambda = vals_0[b];
                let mut out = [0.0; 3];
                if lambda > 1e-12 {
                    for (x, o) in out.iter_mut().enumerate() {
                        let c: f64 = (0..dn).map(|r| components[b][r] * cov[r][dn + x]).sum();
                        *o = c * scale[dn + x] / lambda;
                    }
                }
                out
            })
            .collect();
        Some(Model { cols, mean, scale, components, beta })
    }

    /// The fill of one gap from the model, made continuous with the observed
    /// samples either side where asked.
    fn gap_fill(&self, take: &Take, data: &Centred, model: &Model, g: &Gap) -> Vec<DVec3> {
        let world = |f: usize| model.reconstruct(data, f) + data.centroid[f];
        let mut out: Vec<DVec3> = (g.start..g.end()).map(world).collect();
        let t = &take.tracks[g.track];
        if self.continuity && g.is_interior(take.frames()) {
            let e0 = world(g.start - 1) - t.positions[g.start - 1];
            let e1 = world(g.end()) - t.positions[g.end()];
            for (k, p) in out.iter_mut().enumerate() {
                *p -= e0.lerp(e1, (k + 1) as f64 / (g.len + 1) as f64);
            }
        }
        out
    }
}

/// Spreads within a micrometre of each other are a tie, which goes to the
/// first marker: on a skeleton, joints on the same bone keep their distance
/// to float noise, and noise should not choose.
const TIE_MM: f64 = 1e-3;

/// The marker most rigidly tied to a gap's target near the gap: a marker
/// observed in every frame of the gap whose distance to the target varies
/// least over the frames around it (up to the gap's length, at least 100,
/// either side) where both are observed, in at least 20 of them. Returns it
/// with the mean and standard deviation of that distance.
fn rigid_partner(take: &Take, g: &Gap) -> Option<(usize, f64, f64)> {
    let n = take.frames();
    let reach = g.len.max(100);
    let around = g.start.saturating_sub(reach)..(g.end() + reach).min(n);
    let t = &take.tracks[g.track];
    let mut best: Option<(usize, f64, f64)> = None;
    for (p, tp) in take.tracks.iter().enumerate() {
        if p == g.track || !tp.kind.is_marker() || !tp.valid[g.start..g.end()].iter().all(|v| *v) {
            continue;
        }
        let (mut count, mut sum, mut sum2) = (0usize, 0.0, 0.0);
        for f in around.clone().filter(|&f| t.valid[f] && tp.valid[f]) {
            let d = t.positions[f].distance(tp.positions[f]);
            count += 1;
            sum += d;
            sum2 += d * d;
        }
        if count < 20 {
            continue;
        }
        let mean = sum / count as f64;
        let sd = (sum2 / count as f64 - mean * mean).max(0.0).sqrt();
        if best.is_none_or(|(_, _, b)| sd < b - TIE_MM) {
            best = Some((p, mean, sd));
        }
    }
    best
}

/// [`rigid_partner`] for every gap of one target track at once, the same
/// choice: running sums over the take, per candidate partner, make each
/// gap's window O(1), where a take has many gaps on the track (the direct
/// scan would cost the windows' length per gap and partner).
fn rigid_partners_of_track(take: &Take, target: usize, gaps: &[Gap]) -> Vec<Option<(usize, f64, f64)>> {
    let n = take.frames();
    let windows: usize = gaps.iter().map(|g| g.len + 2 * g.len.max(100)).sum();
    if windows < n {
        return gaps.iter().map(|g| rigid_partner(take, g)).collect();
    }
    let t = &take.tracks[target];
    let mut best: Vec<Option<(usize, f64, f64)>> = vec![None; gaps.len()];
    let (mut both, mut seen) = (vec![0usize; n + 1], vec![0usize; n + 1]);
    let (mut sum, mut sum2) = (vec![0.0f64; n + 1], vec![0.0f64; n + 1]);
    for (p, tp) in take.tracks.iter().enumerate() {
        if p == target || !tp.kind.is_marker() {
            continue;
        }
        for f in 0..n {
            let b = t.valid[f] && tp.valid[f];
            let d = if b { t.positions[f].distance(tp.positions[f]) } else { 0.0 };
            both[f + 1] = both[f] + b as usize;
            seen[f + 1] = seen[f] + tp.valid[f] as usize;
            sum[f + 1] = sum[f] + d;
            sum2[f + 1] = sum2[f] + d * d;
        }
        for (k, g) in gaps.iter().enumerate() {
            if seen[g.end()] - seen[g.start] != g.len {
                continue;
            }
            let reach = g.len.max(100);
            let (a, b) = (g.start.saturating_sub(reach), (g.end() + reach).min(n));
            let count = both[b] - both[a];
            if count < 20 {
                continue;
            }
            let mean = (sum[b] - sum[a]) / count as f64;
            let sd = ((sum2[b] - sum2[a]) / count as f64 - mean * mean).max(0.0).sqrt();
            if best[k].is_none_or(|(_, _, bsd)| sd < bsd - TIE_MM) {
                best[k] = Some((p, mean, sd));
            }
        }
    }
    best
}

/// How far a gap's fill strays from the distance to its target's most rigid
/// partner: the largest and the mean absolute deviation (mm), and the
/// largest allowed, 6 standard deviations of that distance or 15 cm,
/// whichever is larger.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Deviation {
    pub worst: f64,
    pub average: f64,
    pub allowed: f64,
}

impl Deviation {
    fn of(take: &Take, g: &Gap, (p, mean, sd): (usize, f64, f64), fill: &[DVec3]) -> Deviation {
        let partner = &take.tracks[p].positions[g.start..g.end()];
        let devs = fill.iter().zip(partner).map(|(a, b)| (a.distance(*b) - mean).abs());
        let (worst, average) = devs.fold((0.0f64, 0.0), |(mx, s), d| (mx.max(d), s + d / fill.len() as f64));
        Deviation { worst, average, allowed: (6.0 * sd).max(150.0) }
    }

    pub fn strays(&self) -> bool {
        self.worst > self.allowed
    }
}

/// [`Deviation`] of each fill from its target's most rigid partner; None
/// where the gap has no partner.
pub(crate) fn partner_deviations(take: &Take, fills: &[&GapFill]) -> Vec<Option<Deviation>> {
    let mut out = vec![None; fills.len()];
    let mut tracks: Vec<usize> = fills.iter().map(|f| f.gap.track).collect();
    tracks.sort_unstable();
    tracks.dedup();
    for track in tracks {
        let idx: Vec<usize> = (0..fills.len()).filter(|&i| fills[i].gap.track == track).collect();
        let gaps: Vec<Gap> = idx.iter().map(|&i| fills[i].gap).collect();
        for ((i, g), p) in idx.iter().zip(&gaps).zip(rigid_partners_of_track(take, track, &gaps)) {
            out[*i] = p.map(|p| Deviation::of(take, g, p, &fills[*i].positions));
        }
    }
    out
}

/// What [`refill_straying`] found and replaced.
pub(crate) struct Refilled {
    /// How many of the fills strayed from their marker's most rigid partner.
    pub straying: usize,
    /// (index in the fills given, the refill that replaces it).
    pub replaced: Vec<(usize, GapFill)>,
    /// The refill's whole result (None where nothing strayed or there was none).
    pub result: Option<FillResult>,
}

/// The guard `auto` and `adapt-to-take` put on their chosen fills (seeded
/// PCA's own test, [`Deviation::strays`]): the `fills` that stray from their
/// marker's most rigid partner are filled again by `refill` (given their
/// gaps, in the fills' order), and each refill that keeps closer to the
/// partner's distance on average replaces its fill. `refill` may give no
/// result (Ok(None)): nothing is replaced.
pub(crate) fn refill_straying(
    take: &Take,
    fills: &[&GapFill],
    refill: impl FnOnce(&[Gap]) -> Result<Option<FillResult>, FillError>,
) -> Result<Refilled, FillError> {
    let straying: std::collections::HashMap<Gap, (usize, Deviation)> = partner_deviations(take, fills)
        .into_iter()
        .enumerate()
        .filter_map(|(i, d)| d.filter(|d| d.strays()).map(|d| (fills[i].gap, (i, d))))
        .collect();
    let mut out = Refilled { straying: straying.len(), replaced: vec![], result: None };
    if straying.is_empty() {
        return Ok(out);
    }
    // in the fills' order (not the map's, which differs from run to run): a refill of one gap
    // can depend on the others filled with it (a bone projection shares between them)
    let gaps: Vec<Gap> = fills.iter().map(|f| f.gap).filter(|g| straying.contains_key(g)).collect();
    let Some(r) = refill(&gaps)? else { return Ok(out) };
    let theirs = partner_deviations(take, &r.fills.iter().collect::<Vec<_>>());
    for (f, d) in r.fills.iter().zip(theirs) {
        let Some(&(i, mine)) = straying.get(&f.gap) else { continue };
        if d.is_some_and(|d| d.average < mine.average) {
            out.replaced.push((i, f.clone()));
        }
    }
    out.result = Some(r);
    Ok(out)
}

/// Why: a marker observed in a small share of its take gives a model that
/// extrapolates, and can put the marker a metre off the body (sample 26's
/// Walking_Hybrid_2, whose R_SHANK_1 is seen in 61 of 541 frames under an
/// occlusion mask). A fill whose distance to the target's most rigid
/// partner strays by more than 6 standard deviations of that distance and
/// 15 cm is replaced by linear interpolation (held at an edge) when that
/// stays closer to the partner's distance on average; `Err` carries the
/// replacement. Thresholds fixed before any evaluation was rerun with them.
fn plausible_or_fallback(
    take: &Take,
    g: &Gap,
    partner: Option<(usize, f64, f64)>,
    fill: Vec<DVec3>,
) -> Result<Vec<DVec3>, Vec<DVec3>> {
    let Some(partner) = partner else { return Ok(fill) };
    let d = Deviation::of(take, g, partner, &fill);
    if !d.strays() {
        return Ok(fill);
    }
    match linear_or_hold(take, g) {
        Some(alt) if Deviation::of(take, g, partner, &alt).average < d.average => Err(alt),
        _ => Ok(fill),
    }
}

impl FillMethod for Pca {
    fn name(&self) -> &'static str {
        if self.seeded { "pca-seeded" } else { "pca" }
    }

    fn fill(&self, take: &Take, gaps: &[Gap], progress: &Progress) -> Result<FillResult, FillError> {
        self.fill_from(take, &linearly_prefilled(take)?, gaps, progress)
    }
}

impl Pca {
    /// The fill with the samples the take lacks first taken from `seeds` (a
    /// fill of some of its gaps: `auto`'s `learnedseeds` candidate, seeded by
    /// the learned fill), and linearly (held at a track's ends) where `seeds`
    /// does not fill them. Which markers are neighbours still follows what
    /// the take itself observes.
    pub fn fill_seeded_by(
        &self,
        take: &Take,
        seeds: &FillResult,
        gaps: &[Gap],
        progress: &Progress,
    ) -> Result<FillResult, FillError> {
        let mut prefilled = linearly_prefilled(take)?;
        for s in &seeds.fills {
            let track = &take.tracks[s.gap.track];
            let to = &mut prefilled.tracks[s.gap.track].positions;
            for (k, p) in s.positions.iter().enumerate().take(track.valid.len().saturating_sub(s.gap.start)) {
                // (only what the take lacks: a seed never moves an observed sample)
                if !track.valid[s.gap.start + k] {
                    to[s.gap.start + k] = *p;
                }
            }
        }
        self.fill_from(take, &prefilled, gaps, progress)
    }

    /// The fill of `gaps` with `prefilled` (the take with every sample it
    /// lacks filled in) as what the seeded variant reads for them.
    fn fill_from(
        &self,
        take: &Take,
        prefilled: &Take,
        gaps: &[Gap],
        progress: &Progress,
    ) -> Result<FillResult, FillError> {
        let short = super::frames_at(self.short_gap, take.frame_rate);
        let data = centre(take, prefilled);
        let mut tracks: Vec<usize> = gaps.iter().filter(|g| g.len > short).map(|g| g.track).collect();
        tracks.sort_unstable();
        tracks.dedup();
        let mut models: Vec<(usize, Option<Model>)> = tracks.iter().map(|&t| (t, None)).collect();
        for (i, (track, model)) in models.iter_mut().enumerate() {
            progress.check(i as f32 / tracks.len().max(1) as f32)?;
            *model = self.model(take, &data, *track);
        }
        // each long gap's most rigid partner, for the guard, a track at a time
        let mut partners: Vec<Option<(usize, f64, f64)>> = vec![None; gaps.len()];
        if self.partner_guard {
            for track in models.iter().filter(|(_, m)| m.is_some()).map(|(t, _)| *t) {
                let idx: Vec<usize> =
                    (0..gaps.len()).filter(|&i| gaps[i].track == track && gaps[i].len > short).collect();
                let of: Vec<Gap> = idx.iter().map(|&i| gaps[i]).collect();
                for (i, p) in idx.into_iter().zip(rigid_partners_of_track(take, track, &of)) {
                    partners[i] = p;
                }
            }
        }
        let mut result = FillResult::default();
        let mut fell_back = (0usize, 0usize);
        let mut implausible = (0usize, 0usize);
        for (gi, g) in gaps.iter().enumerate() {
            let model = models.iter().find(|(t, _)| *t == g.track).and_then(|(_, m)| m.as_ref());
            let positions = match model {
                Some(m) if g.len > short => {
                    let fill = self.gap_fill(take, &data, m, g);
                    // without the guard no partner is looked for, and every fill stands
                    match plausible_or_fallback(take, g, partners[gi], fill) {
                        Ok(fill) => fill,
                        Err(fallback) => {
                            implausible.0 += 1;
                            implausible.1 += g.len;
                            fallback
                        }
                    }
                }
                _ => {
                    let p = linear_or_hold(take, g);
                    let Some(p) = p else { continue };
                    if g.len > short {
                        fell_back.0 += 1;
                        fell_back.1 += g.len;
                    }
                    p
                }
            };
            result.fills.push(GapFill { gap: *g, positions });
        }
        progress.check(1.0)?;
        result.fallback_samples = fell_back.1 + implausible.1;
        if implausible.0 > 0 {
            result.notes.push(format!(
                "{}: {} samples in {} gaps fell back to linear interpolation (held at a track's ends): the PCA fill \
                 left the marker's most rigid partner (its distance off by more than 6 standard deviations and 15 cm)",
                self.name(),
                implausible.1,
                implausible.0
            ));
        }
        if fell_back.0 > 0 {
            result.notes.push(format!(
                "{}: {} samples in {} gaps fell back to linear interpolation (held at a track's ends): fewer than 3 \
                 usable neighbours or 20 frames to learn from",
                self.name(),
                fell_back.1,
                fell_back.0
            ));
        }
        Ok(result)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::{Provenance, Track};

    /// Markers on a rigid body that walks and turns: a PCA of body-centred
    /// coordinates models it; a line through the gap does not.
    fn walking_body(frames: usize) -> Take {
        let offsets = [
            DVec3::new(0.0, 0.0, 1000.0),
            DVec3::new(150.0, 0.0, 900.0),
            DVec3::new(-150.0, 0.0, 900.0),
            DVec3::new(0.0, 120.0, 1200.0),
            DVec3::new(100.0, -80.0, 500.0),
            DVec3::new(-100.0, -80.0, 500.0),
        ];
        let mut tracks: Vec<Track> = (0..offsets.len()).map(|i| Track::new(format!("m{i}"), frames)).collect();
        for f in 0..frames {
            let t = f as f64 / 120.0;
            let yaw = 0.8 * (0.7 * t).sin();
            let (s, c) = yaw.sin_cos();
            let root = DVec3::new(600.0 * t, 200.0 * (0.5 * t).sin(), 30.0 * (6.0 * t).sin());
            for (tr, o) in tracks.iter_mut().zip(&offsets) {
                tr.positions[f] = root + DVec3::new(c * o.x - s * o.y, s * o.x + c * o.y, o.z);
                tr.valid[f] = true;
            }
        }
        Take { frame_rate: 120.0, tracks, skeleton: None, provenance: Provenance::built("synthetic") }
    }

    fn rmse(take: &Take, truth: &Take, res: &FillResult) -> f64 {
        let mut s = 0.0;
        let mut c = 0;
        for f in &res.fills {
            for (k, p) in f.positions.iter().enumerate() {
                s += p.distance_squared(truth.tracks[f.gap.track].positions[f.gap.start + k]);
                c += 1;
            }
        }
        assert_eq!(c, take.missing_samples(), "every missing sample filled");
        (s / c as f64).sqrt()
    }

    #[test]
    fn r2_recovers_a_long_gap_on_a_moving_body_far_better_than_linear() {
        let truth = walking_body(1200);
        let mut take = truth.clone();
        for f in 300..600 {
            take.tracks[3].valid[f] = false;
        }
        let gaps = crate::domain::find_gaps(&take);
        for m in [Pca::r2(), Pca::seeded()] {
            let res = super::super::fill_quiet(&m, &take, &gaps).unwrap();
            let lin = super::super::fill_quiet(&Linear, &take, &gaps).unwrap();
            let (e, el) = (rmse(&take, &truth, &res), rmse(&take, &truth, &lin));
            assert!(e < 0.05 * el, "{}: {e:.2} mm against linear's {el:.2} mm", m.name());
            assert_eq!(res.fallback_samples, 0);
        }
    }

    #[test]
    fn a_fill_that_leaves_its_rigid_partner_falls_back_and_one_that_stays_is_kept() {
        let truth = walking_body(1200);
        let mut take = truth.clone();
        for f in 300..600 {
            take.tracks[3].valid[f] = false;
        }
        let g = crate::domain::find_gaps(&take)[0];
        let right: Vec<DVec3> = truth.tracks[3].positions[300..600].to_vec();
        // a little off stays: the rule is for gross failures only
        let near: Vec<DVec3> = right.iter().map(|p| *p + DVec3::new(40.0, 0.0, 0.0)).collect();
        assert_eq!(plausible_or_fallback(&take, &g, rigid_partner(&take, &g), near.clone()), Ok(near));
        // drifting a metre off the body, as an extrapolating model can
        let off: Vec<DVec3> =
            right.iter().enumerate().map(|(k, p)| *p + DVec3::new(0.0, 0.0, 1000.0 * (k as f64 / 300.0))).collect();
        assert_eq!(
            plausible_or_fallback(&take, &g, rigid_partner(&take, &g), off),
            Err(crate::fill::interp::linear_gap(&take, &g))
        );
    }

    #[test]
    fn the_running_sums_choose_the_same_partner_as_the_direct_scan() {
        let mut take = walking_body(1500);
        // many gaps on one track, so that the running sums are used; other markers gapped too
        for k in 0..40 {
            for f in (30 + 35 * k)..(40 + 35 * k) {
                take.tracks[3].valid[f] = false;
            }
        }
        for f in 200..400 {
            take.tracks[1].valid[f] = false;
        }
        let gaps: Vec<Gap> = crate::domain::find_gaps(&take).into_iter().filter(|g| g.track == 3).collect();
        assert!(gaps.iter().map(|g| g.len + 2 * g.len.max(100)).sum::<usize>() >= take.frames());
        let fast = rigid_partners_of_track(&take, 3, &gaps);
        for (g, f) in gaps.iter().zip(fast) {
            let direct = rigid_partner(&take, g);
            assert_eq!(direct.map(|d| d.0), f.map(|f| f.0), "gap at {}", g.start);
            if let (Some(d), Some(f)) = (direct, f) {
                assert!((d.1 - f.1).abs() < 1e-6 && (d.2 - f.2).abs() < TIE_MM, "{d:?} {f:?}");
            }
        }
    }

    #[test]
    fn seeded_drops_a_neighbour_missing_through_the_gap_and_plain_r2_needs_complete_ones() {
        let truth = walking_body(1200);
        let mut take = truth.clone();
        // m3 and m0 vanish together, as the forearm pairs do
        for f in 300..600 {
            take.tracks[3].valid[f] = false;
            take.tracks[0].valid[f] = false;
        }
        let data = centre(&take, &linearly_prefilled(&take).unwrap());
        let model = Pca::seeded().model(&take, &data, 3).unwrap();
        assert!(!model.cols.contains(&0), "m0 is missing in the whole gap: not a neighbour");
        let res = super::super::fill_quiet(&Pca::seeded(), &take, &crate::domain::find_gaps(&take)).unwrap();
        let lin = super::super::fill_quiet(&Linear, &take, &crate::domain::find_gaps(&take)).unwrap();
        assert!(rmse(&take, &truth, &res) < 0.05 * rmse(&take, &truth, &lin));
    }

    #[test]
    fn no_complete_marker_and_too_few_neighbours_fall_back_and_say_so() {
        let truth = walking_body(400);
        let mut take = truth.clone();
        // every marker has a gap somewhere, all overlapping m3's: plain R2 has no neighbour
        for (i, t) in take.tracks.iter_mut().enumerate() {
            for f in 100 + i..160 + i {
                t.valid[f] = false;
            }
        }
        let gaps = crate::domain::find_gaps(&take);
        let res = super::super::fill_quiet(&Pca::r2(), &take, &gaps).unwrap();
        assert_eq!(res.fills.len(), gaps.len());
        assert_eq!(res.fallback_samples, take.missing_samples());
        assert!(res.notes[0].contains("fell back to linear"), "{:?}", res.notes);
        // seeded: the centroid comes from the pre-filled markers and the fill runs
        let res = super::super::fill_quiet(&Pca::seeded(), &take, &gaps).unwrap();
        assert!(res.fills.iter().flat_map(|f| &f.positions).all(|p| p.is_finite()));
        assert_eq!(res.fills.len(), gaps.len());
    }

    #[test]
    fn continuity_meets_the_observed_samples() {
        let truth = walking_body(1200);
        let mut take = truth.clone();
        for f in 300..600 {
            take.tracks[3].valid[f] = false;
        }
        // a model that cannot be exact: a rigid body offset by noise-free drift on one marker
        for f in 0..1200 {
            take.tracks[3].positions[f].z += 40.0 * (f as f64 / 200.0).sin();
        }
        let gaps = crate::domain::find_gaps(&take);
        let m = Pca::seeded();
        assert!(m.continuity, "the default");
        let res = super::super::fill_quiet(&m, &take, &gaps).unwrap();
        let p = &res.fills[0].positions;
        let t = &take.tracks[3].positions;
        // the first and last filled samples are a frame's step from the observed ones
        assert!(p[0].distance(t[299]) < 10.0, "{}", p[0].distance(t[299]));
        assert!(p[p.len() - 1].distance(t[600]) < 10.0);
    }
}
