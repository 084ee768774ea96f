//! Find bad data: ranges where a track jumps (speed or acceleration far above
//! its own typical values) or a bone changes length, proposed for the user to
//! confirm as missing and refill.

use super::Take;

#[derive(Debug, Clone, PartialEq)]
pub struct Suspect {
    pub track: usize,
    pub start: usize,
    pub len: usize,
    pub reason: String,
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// Suspect ranges, padded by `pad` frames each side and merged per track.
/// `k` is how many robust deviations (MAD) above the median counts as a spike.
pub fn suspects(take: &Take, k: f64, pad: usize) -> Vec<Suspect> {
    let n = take.frames();
    let mut flags: Vec<Vec<Option<&'static str>>> = vec![vec![None; n]; take.tracks.len()];
    // a glitch moves one track against its neighbours; real fast motion moves
    // them together: measure each track relative to its parent track (or to
    // the centroid of the observed markers)
    let parents = take.skeleton.as_ref().map(|s| s.track_parents());
    let centroid: Vec<Option<glam::DVec3>> = (0..n)
        .map(|f| {
            let v: Vec<_> = take.tracks.iter().filter(|t| t.valid[f]).map(|t| t.positions[f]).collect();
            (!v.is_empty()).then(|| v.iter().sum::<glam::DVec3>() / v.len() as f64)
        })
        .collect();
    for (ti, t) in take.tracks.iter().enumerate() {
        let parent = parents.as_ref().and_then(|p| p[ti]);
        let rel = |f: usize| -> Option<glam::DVec3> {
            if !t.valid[f] {
                return None;
            }
            let r = match parent {
                Some(p) => take.tracks[p].valid[f].then(|| take.tracks[p].positions[f])?,
                None => centroid[f]?,
            };
            Some(t.positions[f] - r)
        };
        // acceleration magnitude where three consecutive samples are observed
        let acc: Vec<(usize, f64)> = (1..n.saturating_sub(1))
            .filter_map(|f| Some((f, (rel(f + 1)? - 2.0 * rel(f)? + rel(f - 1)?).length())))
            .collect();
        let mut a: Vec<f64> = acc.iter().map(|x| x.1).collect();
        let med = median(&mut a);
        let mut dev: Vec<f64> = acc.iter().map(|x| (x.1 - med).abs()).collect();
        let mad = median(&mut dev).max(0.05);
        for (f, v) in acc {
            if v > med + k * mad && v > 10.0 {
                flags[ti][f] = Some("acceleration spike");
            }
        }
    }
    if let Some(skel) = take.skeleton.as_ref() {
        let parents = skel.track_parents();
        for (c, p) in parents.iter().enumerate() {
            let Some(p) = *p else { continue };
            let (tc, tp) = (&take.tracks[c], &take.tracks[p]);
            let mut lens: Vec<f64> = (0..n)
                .filter(|&f| tc.valid[f] && tp.valid[f])
                .map(|f| tc.positions[f].distance(tp.positions[f]))
                .collect();
            let med = median(&mut lens);
            for f in (0..n).filter(|&f| tc.valid[f] && tp.valid[f]) {
                let l = tc.positions[f].distance(tp.positions[f]);
                if med > 0.0 && (l - med).abs() > 0.05 * med + 2.0 {
                    flags[c][f] = Some("bone-length jump");
                }
            }
        }
    }
    let mut out = Vec::new();
    for (ti, fl) in flags.iter().enumerate() {
        let mut f = 0;
        while f < n {
            let Some(reason) = fl[f] else {
                f += 1;
                continue;
            };
            let start = f.saturating_sub(pad);
            let mut end = f + 1;
            // merge flags closer than the padding
            while end < n && (end..(end + 2 * pad + 1).min(n)).any(|g| fl[g].is_some()) {
                end += 1;
            }
            let end = (end + pad).min(n);
            out.push(Suspect { track: ti, start, len: end - start, reason: reason.to_string() });
            f = end;
        }
    }
    out
}
