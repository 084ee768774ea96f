//! The K = 5 body parts (spine with root/neck/head, left arm, right arm, left
//! leg, right leg), derived from the skeleton hierarchy: at each branching
//! point, children that come in a left/right pair (by name) start limbs;
//! the rest continue the spine. The upper pair are the arms.

use super::ModelError;
use super::rgn_tpr::PartLayout;

/// Name with its left/right marker swapped, if it has one.
fn mirrored(name: &str) -> Vec<String> {
    let mut out = Vec::new();
    let pairs = [("l", "r"), ("L", "R"), ("Left", "Right"), ("left", "right")];
    for (a, b) in pairs {
        for (x, y) in [(a, b), (b, a)] {
            if let Some(rest) = name.strip_prefix(x) {
                out.push(format!("{y}{rest}"));
            }
            for sep in ["_", ".", ""] {
                if let Some(rest) = name.strip_suffix(&format!("{sep}{x}")) {
                    out.push(format!("{rest}{sep}{y}"));
                }
            }
        }
    }
    out
}

fn is_left(name: &str) -> bool {
    let n = name.to_ascii_lowercase();
    n.starts_with('l') || n.starts_with("left") || n.ends_with("_l") || n.ends_with(".l") || n.ends_with("left")
}

/// Parts from track names and each track's parent track.
pub fn derive(names: &[String], parents: &[Option<usize>]) -> Result<PartLayout, ModelError> {
    let n = names.len();
    let children = |t: usize| (0..n).filter(move |&c| parents[c] == Some(t));
    let subtree = |t: usize| {
        let mut out = vec![t];
        let mut i = 0;
        while i < out.len() {
            out.extend(children(out[i]));
            i += 1;
        }
        out
    };
    let root = (0..n).find(|&t| parents[t].is_none()).ok_or_else(|| ModelError::plain("no root track"))?;
    // walk the spine, collecting limb pairs in order of distance from the root
    let mut limb_pairs: Vec<(usize, usize)> = Vec::new();
    let mut spine = vec![root];
    let mut frontier = vec![root];
    while let Some(t) = frontier.pop() {
        let kids: Vec<usize> = children(t).collect();
        let mut paired = vec![false; kids.len()];
        for (i, &a) in kids.iter().enumerate() {
            for (k, &b) in kids.iter().enumerate().skip(i + 1) {
                if !paired[i] && !paired[k] && mirrored(&names[a]).contains(&names[b]) {
                    paired[i] = true;
                    paired[k] = true;
                    limb_pairs.push(if is_left(&names[a]) { (a, b) } else { (b, a) });
                }
            }
        }
        for (i, &c) in kids.iter().enumerate() {
            if !paired[i] {
                spine.push(c);
                frontier.push(c);
            }
        }
    }
    if limb_pairs.len() != 2 {
        return Err(ModelError::plain(format!(
            "found {} left/right limb pairs in the hierarchy; the model needs exactly 2 (arms, legs)",
            limb_pairs.len()
        )));
    }
    // the pair found nearer the root in the walk is not necessarily the legs: arms hang higher in the tree
    let depth = |mut t: usize| {
        let mut d = 0;
        while let Some(p) = parents[t] {
            d += 1;
            t = p;
        }
        d
    };
    limb_pairs.sort_by_key(|(a, _)| std::cmp::Reverse(depth(*a)));
    let (arms, legs) = (limb_pairs[0], limb_pairs[1]);
    let groups = [spine, subtree(arms.0), subtree(arms.1), subtree(legs.0), subtree(legs.1)];
    let p = groups.iter().map(|g| g.len()).max().unwrap_or(0);
    let parts: Vec<Vec<Option<usize>>> = groups.iter().map(|g| (0..p).map(|i| g.get(i).copied()).collect()).collect();
    let edges = groups
        .iter()
        .map(|g| {
            let mut e = Vec::new();
            for (i, &t) in g.iter().enumerate() {
                if let Some(pt) = parents[t]
                    && let Some(k) = g.iter().position(|&x| x == pt)
                {
                    e.push((k, i));
                }
            }
            e
        })
        .collect();
    Ok(PartLayout { parts, edges })
}

/// The joint permutation that mirrors left and right (part slots swapped).
pub fn mirror_map(layout: &PartLayout, joints: usize) -> Vec<usize> {
    let mut map: Vec<usize> = (0..joints).collect();
    for (a, b) in [(1, 2), (3, 4)] {
        for (x, y) in layout.parts[a].iter().zip(&layout.parts[b]) {
            if let (Some(x), Some(y)) = (x, y) {
                map[*x] = *y;
                map[*y] = *x;
            }
        }
    }
    map
}

/// Parts for a marker set without a hierarchy: the side from L/R label
/// prefixes (or the lateral coordinate where a label has none), upper or lower
/// body from the marker's mean height against the set's median, markers with
/// no side to the spine. Edges and bones: each marker to its nearest marker in
/// its part (a minimum spanning tree over mean distances).
pub fn derive_markers(names: &[String], mean: &[[f64; 3]], up: usize) -> (PartLayout, Vec<(usize, usize)>) {
    let n = names.len();
    let side = |i: usize| -> i8 {
        let s = names[i].as_str();
        let b = s.as_bytes();
        let marker = |c: u8| b.first() == Some(&c) && (b.len() == 1 || !b[1].is_ascii_lowercase());
        if marker(b'L') || s.starts_with("Left") || s.to_ascii_lowercase().starts_with("left") {
            1
        } else if marker(b'R') || s.starts_with("Right") || s.to_ascii_lowercase().starts_with("right") {
            -1
        } else {
            0
        }
    };
    let mut heights: Vec<f64> = mean.iter().map(|p| p[up]).collect();
    heights.sort_by(|a, b| a.total_cmp(b));
    let median = heights.get(n / 2).copied().unwrap_or(0.0);
    let mut groups: Vec<Vec<usize>> = vec![vec![]; 5];
    for (i, m) in mean.iter().enumerate() {
        let upper = m[up] >= median;
        let k = match (side(i), upper) {
            (0, _) => 0,
            (1, true) => 1,
            (-1, true) => 2,
            (1, false) => 3,
            _ => 4,
        };
        groups[k].push(i);
    }
    let dist = |a: usize, b: usize| -> f64 { (0..3).map(|k| (mean[a][k] - mean[b][k]).powi(2)).sum::<f64>().sqrt() };
    let mut bones = Vec::new();
    let mut edges = Vec::new();
    for g in &groups {
        // Prim's algorithm over the part
        let mut e = Vec::new();
        if !g.is_empty() {
            let mut inside = vec![false; g.len()];
            inside[0] = true;
            for _ in 1..g.len() {
                let mut best: Option<(f64, usize, usize)> = None;
                for a in (0..g.len()).filter(|&a| inside[a]) {
                    for b in (0..g.len()).filter(|&b| !inside[b]) {
                        let d = dist(g[a], g[b]);
                        if best.is_none_or(|x| d < x.0) {
                            best = Some((d, a, b));
                        }
                    }
                }
                if let Some((_, a, b)) = best {
                    inside[b] = true;
                    e.push((a, b));
                    bones.push((g[b], g[a]));
                }
            }
        }
        edges.push(e);
    }
    let p = groups.iter().map(|g| g.len()).max().unwrap_or(1).max(1);
    let parts = groups.iter().map(|g| (0..p).map(|i| g.get(i).copied()).collect()).collect();
    (PartLayout { parts, edges }, bones)
}
