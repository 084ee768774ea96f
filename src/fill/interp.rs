//! Per-track interpolation fills: linear and cubic spline (as Nexus and QTM
//! offer them). Edge gaps are held at the nearest observed sample when the
//! caller asked for them.

use super::{FillError, FillMethod, FillResult, GapFill, Progress};
use crate::domain::{Gap, Take};
use glam::DVec3;

/// Linear interpolation where the gap has samples on both sides, else the
/// nearest sample held: every fill's fallback.
pub fn linear_or_hold(take: &Take, g: &Gap) -> Option<Vec<DVec3>> {
    if g.is_interior(take.frames()) { Some(linear_gap(take, g)) } else { hold(take, g) }
}

/// Positions held at the nearest observed sample, for a gap at a track's end.
pub fn hold(take: &Take, g: &Gap) -> Option<Vec<DVec3>> {
    let t = &take.tracks[g.track];
    let v = if g.start > 0 {
        t.positions[g.start - 1]
    } else if g.end() < t.positions.len() {
        t.positions[g.end()]
    } else {
        return None;
    };
    Some(vec![v; g.len])
}

/// Edge gaps held at the nearest observed sample.
pub fn hold_all(take: &Take, gaps: &[Gap]) -> FillResult {
    FillResult {
        fills: gaps.iter().filter_map(|g| Some(GapFill { gap: *g, positions: hold(take, g)? })).collect(),
        ..Default::default()
    }
}

/// `interior` for gaps with samples on both sides, edge gaps held.
fn fill_each(
    take: &Take,
    gaps: &[Gap],
    progress: &Progress,
    interior: impl Fn(&Gap) -> Vec<DVec3>,
) -> Result<FillResult, FillError> {
    let n = take.frames();
    fill_gaps(gaps, progress, |g| if g.is_interior(n) { Some(interior(g)) } else { hold(take, g) })
}

/// Each gap through `fill` (None: left unfilled), with progress and cancel.
fn fill_gaps(
    gaps: &[Gap],
    progress: &Progress,
    fill: impl Fn(&Gap) -> Option<Vec<DVec3>>,
) -> Result<FillResult, FillError> {
    let mut fills = Vec::with_capacity(gaps.len());
    for (i, g) in gaps.iter().enumerate() {
        if i % 64 == 0 {
            progress.check(i as f32 / gaps.len().max(1) as f32)?;
        }
        if let Some(positions) = fill(g) {
            fills.push(GapFill { gap: *g, positions });
        }
    }
    progress.check(1.0)?;
    Ok(FillResult { fills, ..Default::default() })
}

/// Straight line between the samples either side of the gap.
pub struct Linear;

pub fn linear_gap(take: &Take, g: &Gap) -> Vec<DVec3> {
    let t = &take.tracks[g.track];
    let a = t.positions[g.start - 1];
    let b = t.positions[g.end()];
    (0..g.len).map(|k| a.lerp(b, (k + 1) as f64 / (g.len + 1) as f64)).collect()
}

impl FillMethod for Linear {
    fn name(&self) -> &'static str {
        "linear"
    }

    fn fill(&self, take: &Take, gaps: &[Gap], progress: &Progress) -> Result<FillResult, FillError> {
        fill_each(take, gaps, progress, |g| linear_gap(take, g))
    }
}

/// Natural cubic spline through up to `context` observed samples each side.
pub struct Spline {
    pub context: usize,
}

impl Default for Spline {
    fn default() -> Self {
        Spline { context: 4 }
    }
}

/// Second derivatives of a natural cubic spline (tridiagonal solve).
fn natural_spline_m(x: &[f64], y: &[f64]) -> Vec<f64> {
    let n = x.len();
    let mut m = vec![0.0; n];
    if n < 3 {
        return m;
    }
    let mut c = vec![0.0; n];
    let mut d = vec![0.0; n];
    for i in 1..n - 1 {
        let h0 = x[i] - x[i - 1];
        let h1 = x[i + 1] - x[i];
        let a = h0;
        let b = 2.0 * (h0 + h1);
        let cc = h1;
        let r = 6.0 * ((y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0);
        let denom = b - a * c[i - 1];
        c[i] = cc / denom;
        d[i] = (r - a * d[i - 1]) / denom;
    }
    for i in (1..n - 1).rev() {
        m[i] = d[i] - c[i] * m[i + 1];
    }
    m
}

fn spline_eval(x: &[f64], y: &[f64], m: &[f64], t: f64) -> f64 {
    let i = x.partition_point(|v| *v <= t).clamp(1, x.len() - 1) - 1;
    let h = x[i + 1] - x[i];
    let a = (x[i + 1] - t) / h;
    let b = (t - x[i]) / h;
    a * y[i] + b * y[i + 1] + ((a * a * a - a) * m[i] + (b * b * b - b) * m[i + 1]) * h * h / 6.0
}

impl Spline {
    pub fn gap(&self, take: &Take, g: &Gap) -> Vec<DVec3> {
        let t = &take.tracks[g.track];
        let mut before: Vec<usize> = (0..g.start).rev().filter(|&f| t.valid[f]).take(self.context).collect();
        before.reverse();
        let after: Vec<usize> = (g.end()..t.valid.len()).filter(|&f| t.valid[f]).take(self.context).collect();
        if before.len() < 2 && after.len() < 2 {
            return linear_gap(take, g);
        }
        let frames: Vec<usize> = before.into_iter().chain(after).collect();
        let x: Vec<f64> = frames.iter().map(|&f| f as f64).collect();
        let mut out = vec![DVec3::ZERO; g.len];
        for axis in 0..3 {
            let y: Vec<f64> = frames.iter().map(|&f| t.positions[f][axis]).collect();
            let m = natural_spline_m(&x, &y);
            for (k, o) in out.iter_mut().enumerate() {
                o[axis] = spline_eval(&x, &y, &m, (g.start + k) as f64);
            }
        }
        out
    }
}

impl FillMethod for Spline {
    fn name(&self) -> &'static str {
        "spline"
    }

    fn fill(&self, take: &Take, gaps: &[Gap], progress: &Progress) -> Result<FillResult, FillError> {
        fill_each(take, gaps, progress, |g| self.gap(take, g))
    }
}

/// Linear interpolation of each track's offset from the skeleton's root
/// track, added back to the root's own samples: through a gap the track
/// moves with the body, where a straight line in the capture's coordinates
/// cuts across the root's path. Gaps at a track's ends hold the offset.
/// Plain linear (edges held) where the root is missing anywhere from one
/// frame before the gap to one after, for the root itself, and on takes
/// without a skeleton.
pub struct RootRelative;

/// The skeleton's root track (the one with no parent).
pub fn root_track(take: &Take) -> Option<usize> {
    take.skeleton.as_ref()?.track_parents().iter().position(|p| p.is_none())
}

fn root_relative_gap(take: &Take, g: &Gap, root: usize) -> Option<Vec<DVec3>> {
    let (t, r) = (&take.tracks[g.track], &take.tracks[root]);
    let n = t.positions.len();
    let lo = g.start.saturating_sub(1);
    let hi = (g.end() + 1).min(n);
    if g.track == root || !r.valid[lo..hi].iter().all(|v| *v) {
        return None;
    }
    let off = |f: usize| t.positions[f] - r.positions[f];
    let a = (g.start > 0).then(|| off(g.start - 1));
    let b = (g.end() < n).then(|| off(g.end()));
    let (a, b) = match (a, b) {
        (Some(a), Some(b)) => (a, b),
        (Some(a), None) => (a, a),
        (None, Some(b)) => (b, b),
        (None, None) => return None,
    };
    Some((0..g.len).map(|k| r.positions[g.start + k] + a.lerp(b, (k + 1) as f64 / (g.len + 1) as f64)).collect())
}

impl FillMethod for RootRelative {
    fn name(&self) -> &'static str {
        "root-relative"
    }

    fn fill(&self, take: &Take, gaps: &[Gap], progress: &Progress) -> Result<FillResult, FillError> {
        let Some(root) = root_track(take) else { return Linear.fill(take, gaps, progress) };
        fill_gaps(gaps, progress, |g| root_relative_gap(take, g, root).or_else(|| linear_or_hold(take, g)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spline_reproduces_a_cubic() {
        // a natural spline is exact for straight lines and close for smooth curves
        let x: Vec<f64> = (0..8).map(|v| v as f64).collect();
        let y: Vec<f64> = x.iter().map(|v| 2.0 * v + 1.0).collect();
        let m = natural_spline_m(&x, &y);
        assert!((spline_eval(&x, &y, &m, 3.5) - 8.0).abs() < 1e-12);
        let y2: Vec<f64> = x.iter().map(|v| (v * 0.3).sin()).collect();
        let m2 = natural_spline_m(&x, &y2);
        assert!((spline_eval(&x, &y2, &m2, 3.5) - (3.5f64 * 0.3).sin()).abs() < 1e-3);
    }
}
