//! Bone-length projection of fills: a post-process that moves filled
//! samples (never observed ones) until the skeleton's bones have the take's
//! own lengths. Used by `rgn-tpr-plus` (change 4), by `auto` on its whole
//! result and, for comparison, after any classical fill (`linear+bones`,
//! `pca-seeded+bones`, …).

use super::{FillError, FillMethod, FillResult, GapFill, Progress};
use crate::domain::{Gap, Take};
use glam::DVec3;

/// Constraint sweeps per frame: enough for the lengths to settle within a
/// fraction of a millimetre on the CMU skeleton (the projection test).
pub const SWEEPS: usize = 10;

/// Whether a bone projection (`+bones`, the learned fills', `auto`'s) shares
/// a bone's correction by distance unless told (`weighted` / `noweighted`;
/// adopted on people held out of training: docs/auto_weighted_notes.md,
/// docs/bones_weighted_notes.md).
pub const WEIGHTED_BY_DEFAULT: bool = true;

/// A fill followed by [`project_bones`].
pub struct BoneProjected {
    pub inner: Box<dyn FillMethod>,
    pub sweeps: usize,
    pub share: Share,
}

impl FillMethod for BoneProjected {
    fn name(&self) -> &'static str {
        "bone-projected"
    }

    fn fill(&self, take: &Take, gaps: &[Gap], progress: &Progress) -> Result<FillResult, FillError> {
        let mut r = self.inner.fill(take, gaps, progress)?;
        project_bones_shared(take, &mut r.fills, self.sweeps, self.share);
        Ok(r)
    }
}

/// Each track's parent track: from the take's skeleton, or, for a take
/// without one whose tracks carry the CMU/HDM05 joint names (a TRC or C3D of
/// such a skeleton), from the bundled CMU skeleton by name. None otherwise.
pub fn bone_parents(take: &Take) -> Option<Vec<Option<usize>>> {
    if let Some(s) = take.skeleton.as_ref() {
        return Some(s.track_parents());
    }
    /// The CMU skeleton's track names and parents, read once.
    type Cmu = Option<(Vec<String>, Vec<Option<usize>>)>;
    static CMU: std::sync::OnceLock<Cmu> = std::sync::OnceLock::new();
    let cmu = CMU.get_or_init(|| {
        let t = crate::io::read_take(&crate::samples::cmu_amc(), &Default::default()).ok()?;
        let parents = t.skeleton.as_ref()?.track_parents();
        Some((t.tracks.iter().map(|x| x.name.clone()).collect(), parents))
    });
    let (names, parents) = cmu.as_ref()?;
    // every CMU joint present, by name
    let index: Vec<usize> = names.iter().map(|n| take.track_index(n)).collect::<Option<_>>()?;
    let mut out = vec![None; take.tracks.len()];
    for (k, &ti) in index.iter().enumerate() {
        out[ti] = parents[k].map(|p| index[p]);
    }
    Some(out)
}

/// Move filled samples so that every bone touching one has the take's own
/// length (the median over frames where both ends are observed); observed
/// samples never move. Bones come from [`bone_parents`]: the take's
/// skeleton, or the CMU skeleton for a take with its joint names; any other
/// take is left as it is. A few Gauss–Seidel sweeps of the distance
/// constraints, each filled end moved along its bone; where both ends are
/// filled, they share the correction as [`WEIGHTED_BY_DEFAULT`] says.
pub fn project_bones(take: &Take, fills: &mut [GapFill], sweeps: usize) {
    project_bones_shared(take, fills, sweeps, Share::of(WEIGHTED_BY_DEFAULT))
}

/// How a bone whose both ends are filled shares its correction between them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Share {
    /// Half each.
    Even,
    /// In proportion to the square of each sample's distance, in frames, to
    /// the nearest observed sample of its track (a gap's middle is less
    /// certain than its ends, a long gap than a short one): a short gap's
    /// good fill is not dragged towards a long gap's beside it.
    ByDistance,
}

impl Share {
    /// `ByDistance` where `weighted`, else `Even`.
    pub fn of(weighted: bool) -> Share {
        if weighted { Share::ByDistance } else { Share::Even }
    }

    /// The share a method name asks for (`weighted` / `noweighted`, else
    /// [`WEIGHTED_BY_DEFAULT`]), where the method `projects` at all; asking
    /// for one without a projection to share is an error.
    pub fn asked(weighted: Option<bool>, projects: bool) -> Result<Share, String> {
        match weighted {
            Some(_) if !projects => {
                Err("options 'weighted' and 'noweighted' share the bone projection: they need 'bones'".into())
            }
            w => Ok(Share::of(w.unwrap_or(WEIGHTED_BY_DEFAULT))),
        }
    }
}

/// [`project_bones`], with the correction of a bone filled at both ends shared as `share` says.
pub fn project_bones_shared(take: &Take, fills: &mut [GapFill], sweeps: usize, share: Share) {
    let Some(parents) = bone_parents(take) else { return };
    let n = take.frames();
    let tracks = take.tracks.len();
    let bones: Vec<(usize, usize, f64)> = parents
        .iter()
        .enumerate()
        .filter_map(|(c, p)| {
            let p = (*p)?;
            let (tc, tp) = (&take.tracks[c], &take.tracks[p]);
            let mut lens: Vec<f64> = (0..n)
                .filter(|&f| tc.valid[f] && tp.valid[f])
                .map(|f| tc.positions[f].distance(tp.positions[f]))
                .collect();
            if lens.is_empty() {
                return None;
            }
            let mid = lens.len() / 2;
            let (_, median, _) = lens.select_nth_unstable_by(mid, f64::total_cmp);
            Some((c, p, *median))
        })
        .collect();
    // (fill, offset, squared distance in frames to its track's nearest observed sample) of each
    // filled sample, by frame and track
    let mut at = vec![None; n * tracks];
    let mut frames = Vec::new();
    for (fi, g) in fills.iter().enumerate() {
        let g = g.gap;
        for k in 0..g.len {
            let (after_start, before_end) = (k + 1, g.len - k);
            let d = match (g.start > 0, g.end() < n) {
                (true, true) => after_start.min(before_end),
                (true, false) => after_start,
                (false, true) => before_end,
                (false, false) => n,
            } as f64;
            let f = g.start + k;
            at[f * tracks + g.track] = Some((fi, k, d * d));
            frames.push(f);
        }
    }
    frames.sort_unstable();
    frames.dedup();
    let mut pos: Vec<Option<DVec3>> = vec![None; tracks];
    for f in frames {
        for (ti, p) in pos.iter_mut().enumerate() {
            let tr = &take.tracks[ti];
            *p = match at[f * tracks + ti] {
                Some((fi, k, _)) => Some(fills[fi].positions[k]),
                None => tr.valid[f].then(|| tr.positions[f]),
            };
        }
        for _ in 0..sweeps {
            for &(c, p, len) in &bones {
                let (ac, ap) = (at[f * tracks + c], at[f * tracks + p]);
                let (fc, fp) = (ac.is_some(), ap.is_some());
                let (Some(pc), Some(pp)) = (pos[c], pos[p]) else { continue };
                if !(fc || fp) {
                    continue;
                }
                let d = pc - pp;
                let l = d.length();
                if l < 1e-9 {
                    continue;
                }
                let step = d / l * (l - len);
                match (fc, fp) {
                    (true, true) => {
                        let to_child = match (share, ac, ap) {
                            (Share::ByDistance, Some((_, _, wc)), Some((_, _, wp))) => wc / (wc + wp),
                            _ => 0.5,
                        };
                        pos[c] = Some(pc - step * to_child);
                        pos[p] = Some(pp + step * (1.0 - to_child));
                    }
                    (true, false) => pos[c] = Some(pc - step),
                    _ => pos[p] = Some(pp + step),
                }
            }
        }
        for (ti, p) in pos.iter().enumerate() {
            if let (Some((fi, k, _)), Some(p)) = (at[f * tracks + ti], p) {
                fills[fi].positions[k] = *p;
            }
        }
    }
}
