//! Inverse kinematics: rotations of the source skeleton from filled joint
//! positions, so a filled take exports as BVH/AMC that drops into a rig.
//!
//! Per frame that a fill touched, joints are solved parents first. A joint
//! whose directly driven points (child origins, end site, through children
//! that cannot rotate) already land on their targets keeps its channels
//! exactly. Otherwise its rotation starts from a base — the slerp of its
//! local rotations at the untouched frames either side, which supplies the
//! twist that positions cannot — and is turned onto the targets: shortest arc
//! for one point, least-squares (Horn's quaternion form of Kabsch) for more.
//! The local rotation then goes back into the joint's own channels and Euler
//! order by Gauss–Newton. Only the joint's own dofs are used: a 1-dof knee
//! stays 1-dof, and what the projection costs shows in the report. ASF angle
//! `limits` are not enforced: the captured data itself exceeds them.

// index loops mirror the matrix algebra they implement
#![allow(clippy::needless_range_loop)]

use super::Take;
use super::skeleton::{Skeleton, TrackSource};
use glam::{DQuat, DVec3};
use std::collections::HashMap;

/// How closely the exported rotations reproduce the filled positions.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct IkReport {
    pub frames_solved: usize,
    pub joints_solved: usize,
    /// Over valid samples of solved frames, |FK(exported) - filled| in mm.
    pub max_mm: f64,
    pub mean_mm: f64,
}

impl std::fmt::Display for IkReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "solved {} frames ({} joint rotations); FK of the exported rotations vs filled positions: max {:.3} cm, mean {:.4} cm",
            self.frames_solved,
            self.joints_solved,
            self.max_mm / 10.0,
            self.mean_mm / 10.0
        )
    }
}

/// The least-squares objective of the IK: every target's squared distance.
pub const LEAST_SQUARES: f64 = 2.0;

/// Rounds of reweighting for an objective other than least squares.
const POWER_ROUNDS: usize = 8;

/// Levenberg–Marquardt over the rotation channels of the solved joints
/// together, and the translation channels of the `unplaced` roots, on every
/// valid target of their subtrees.
///
/// With `power` p > 2, the targets on fixed points (markers hung from a
/// segment) are fitted by the sum of their distances to the p-th power, which
/// weighs a marker's error more the farther off it is: a lower worst marker
/// for a little more RMS. It is reached by iteratively reweighted least
/// squares, weights |d|^(p-2), with p raised from 2 over the rounds: started
/// at p itself the reweighting oscillates. Joint-centre targets keep weight 1.
#[allow(clippy::too_many_arguments)]
fn refine(
    skel: &Skeleton,
    offs: &[usize],
    take: &Take,
    f: usize,
    row: &mut [f64],
    joints: &[usize],
    unplaced: &[usize],
    subtree: &[Vec<usize>],
    power: f64,
) {
    let mut vars: Vec<usize> = Vec::new();
    for &j in joints {
        let joint = &skel.joints[j];
        let free = |k: usize| joint.channels[k].is_rotation() || unplaced.contains(&j);
        vars.extend((0..joint.channels.len()).filter(|&k| free(k)).map(|k| offs[j] + k));
    }
    let mut tracks: Vec<usize> = joints.iter().flat_map(|&j| subtree[j].iter().copied()).collect();
    tracks.sort_unstable();
    tracks.dedup();
    tracks.retain(|&t| take.tracks[t].valid[f]);
    if vars.is_empty() || tracks.is_empty() {
        return;
    }
    let mut weights = vec![1.0; tracks.len()];
    if power == LEAST_SQUARES {
        return least_squares(skel, take, f, row, &vars, &tracks, &weights, 0.0);
    }
    // the targets on fixed points: a solved skeleton's markers, hung from their segments
    let markers: Vec<usize> = (0..tracks.len())
        .filter(
            |&i| matches!(skel.track_sources[tracks[i]], TrackSource::Origin(j) if skel.joints[j].channels.is_empty()),
        )
        .collect();
    for round in 0..POWER_ROUNDS {
        if round > 0 && !markers.is_empty() {
            let p = LEAST_SQUARES + (power - LEAST_SQUARES) * round as f64 / (POWER_ROUNDS - 1) as f64;
            let pose = skel.pose(row);
            for &i in &markers {
                // 0.5 mm floor: a marker already on its target keeps a weight
                let t = tracks[i];
                let d = skel.track_point(&pose, skel.track_sources[t]).distance(take.tracks[t].positions[f]);
                weights[i] = d.max(0.5).powf(p - LEAST_SQUARES);
            }
            // the markers' weights average 1, the joint centres' weight
            let mean = markers.iter().map(|&i| weights[i]).sum::<f64>() / markers.len() as f64;
            markers.iter().for_each(|&i| weights[i] /= mean);
        }
        // each round starts where the last ended: stop at a 1e-4 gain (the same
        // residuals, to 0.1 mm, as running every round to the end, in a quarter of the time)
        least_squares(skel, take, f, row, &vars, &tracks, &weights, 1e-4);
    }
}

/// Levenberg–Marquardt on `vars`, minimising Σ weight·|FK − target|² over
/// `tracks`; it stops where a step gains less than `tol` of the sum.
#[allow(clippy::too_many_arguments)]
fn least_squares(
    skel: &Skeleton,
    take: &Take,
    f: usize,
    row: &mut [f64],
    vars: &[usize],
    tracks: &[usize],
    weights: &[f64],
    tol: f64,
) {
    // target i's weighted distance vector in a pose
    let residual = |pose: &super::skeleton::Pose, i: usize| {
        let t = tracks[i];
        (skel.track_point(pose, skel.track_sources[t]) - take.tracks[t].positions[f]) * weights[i].sqrt()
    };
    let residuals = |pose: &super::skeleton::Pose| -> Vec<f64> {
        (0..tracks.len()).flat_map(|i| residual(pose, i).to_array()).collect()
    };
    let err = |row: &[f64]| residuals(&skel.pose(row));
    // each variable's joint: a column of the Jacobian poses only that joint and those below it
    let offsets = skel.channel_offsets();
    let joint_of = |c: usize| offsets.partition_point(|&o| o <= c) - 1;
    let sq = |r: &[f64]| r.iter().map(|v| v * v).sum::<f64>();
    let n = vars.len();
    let mut r0 = err(row);
    let mut e0 = sq(&r0);
    let mut lambda = 1e-3;
    for _ in 0..40 {
        if r0.iter().all(|v| v.abs() < 1e-4) {
            break;
        }
        let h = 1e-4;
        let base = skel.posed(row);
        let (mut nudged, mut moved) = (base.pose.clone(), Vec::new());
        let cols: Vec<Vec<f64>> = vars
            .iter()
            .map(|&c| {
                let old = row[c];
                row[c] = old + h;
                skel.pose_from(row, &offsets, &base, joint_of(c), &mut nudged, &mut moved);
                row[c] = old;
                // a point its joint's pose does not move: (x - x) / h, exactly 0
                let mut col = vec![0.0; tracks.len() * 3];
                for (i, &t) in tracks.iter().enumerate() {
                    if moved[skel.track_sources[t].joint()] {
                        for (k, v) in residual(&nudged, i).to_array().into_iter().enumerate() {
                            col[3 * i + k] = (v - r0[3 * i + k]) / h;
                        }
                    }
                }
                col
            })
            .collect();
        // a column is zero outside its joint's subtree: the products sum over the entries where
        // both columns are nonzero, in the same order (a zero term leaves a nonzero sum as it is)
        let nonzero: Vec<Vec<usize>> = cols.iter().map(|c| (0..c.len()).filter(|&i| c[i] != 0.0).collect()).collect();
        let mut jtj = vec![vec![0.0; n]; n];
        let mut jtr = vec![0.0; n];
        for a in 0..n {
            let ca = &cols[a];
            for b in a..n {
                let cb = &cols[b];
                // over the shorter list: the entries where both are nonzero, in order
                let (nz, other) =
                    if nonzero[a].len() <= nonzero[b].len() { (&nonzero[a], cb) } else { (&nonzero[b], ca) };
                let mut both = nz.iter().filter(|&&i| other[i] != 0.0).peekable();
                // (with no entry nonzero in both, the sum over all of them: its zero's sign as before)
                let v: f64 = match both.peek() {
                    Some(_) => both.map(|&i| ca[i] * cb[i]).sum(),
                    None => ca.iter().zip(cb).map(|(x, y)| x * y).sum(),
                };
                jtj[a][b] = v;
                jtj[b][a] = v;
            }
            jtr[a] = -ca.iter().zip(&r0).map(|(x, y)| x * y).sum::<f64>();
        }
        let mut improved = false;
        for _ in 0..8 {
            let mut m = jtj.clone();
            for (a, row_m) in m.iter_mut().enumerate() {
                row_m[a] += lambda * (jtj[a][a] + 1e-9);
            }
            let step = super::linalg::solve_dense(m, jtr.clone());
            let old: Vec<f64> = vars.iter().map(|&c| row[c]).collect();
            for (a, &c) in vars.iter().enumerate() {
                row[c] += step[a].clamp(-30.0, 30.0);
            }
            let r1 = err(row);
            let e1 = sq(&r1);
            if e1 < e0 {
                improved = e1 < e0 * (1.0 - tol);
                r0 = r1;
                e0 = e1;
                lambda = (lambda * 0.3).max(1e-9);
                break;
            }
            for (a, &c) in vars.iter().enumerate() {
                row[c] = old[a];
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
}

/// Points a joint's rotation moves directly: (track, offset in the joint's
/// frame, mm), following children that cannot rotate.
fn direct_points(
    skel: &Skeleton,
    offs: &[usize],
    row: &[f64],
    j: usize,
    tracks: &HashMap<TrackSource, usize>,
) -> Vec<(usize, DVec3)> {
    let mut out = Vec::new();
    let unit = skel.unit_mm;
    if let (Some(e), Some(&t)) = (skel.joints[j].end_site, tracks.get(&TrackSource::EndSite(j))) {
        out.push((t, e * unit));
    }
    // (joint, accumulated offset of its origin in j's frame)
    let mut stack: Vec<(usize, DVec3)> = skel
        .children(j)
        .map(|c| {
            let vals = &row[offs[c]..offs[c] + skel.joints[c].channels.len()];
            (c, skel.local_translation(c, vals) * unit)
        })
        .collect();
    while let Some((c, o)) = stack.pop() {
        if let Some(&t) = tracks.get(&TrackSource::Origin(c)) {
            out.push((t, o));
        }
        if skel.joints[c].channels.iter().any(|ch| ch.is_rotation()) {
            continue;
        }
        // a child that cannot rotate carries its own points rigidly with j
        if let (Some(e), Some(&t)) = (skel.joints[c].end_site, tracks.get(&TrackSource::EndSite(c))) {
            out.push((t, o + skel.joints[c].axis * e * unit));
        }
        for g in skel.children(c) {
            let vals = &row[offs[g]..offs[g] + skel.joints[g].channels.len()];
            stack.push((g, o + skel.local_translation(g, vals) * unit));
        }
    }
    out.retain(|(_, o)| o.length() > 1e-9);
    out
}

/// The rotation R minimising Σ w |R a_i - b_i|² (Horn 1987, quaternion form).
pub fn align(pairs: &[(DVec3, DVec3)]) -> DQuat {
    if pairs.len() == 1 {
        return DQuat::from_rotation_arc(pairs[0].0.normalize(), pairs[0].1.normalize());
    }
    let mut s = [[0.0f64; 3]; 3];
    for (a, b) in pairs {
        let (a, b) = (a.normalize_or_zero(), b.normalize_or_zero());
        for i in 0..3 {
            for k in 0..3 {
                s[i][k] += a[i] * b[k];
            }
        }
    }
    super::linalg::horn_rotation(&s)
}

/// Does a joint's translation vary over the take (a moving root or hips)?
fn translation_varies(skel: &Skeleton, offs: &[usize], j: usize) -> bool {
    let off = offs[j];
    let joint = &skel.joints[j];
    (0..joint.channels.len()).filter(|&k| !joint.channels[k].is_rotation()).any(|k| {
        let first = skel.motion.first().map(|r| r[off + k]);
        skel.motion.iter().any(|r| Some(r[off + k]) != first)
    })
}

/// Frames where a valid track sample is not where FK of the skeleton's
/// channels puts it: the frames a fill (or an edit) touched.
pub fn touched_frames(take: &Take) -> Vec<bool> {
    let Some(skel) = take.skeleton.as_ref() else { return vec![false; take.frames()] };
    skel.motion
        .iter()
        .enumerate()
        .map(|(f, row)| {
            let pose = skel.pose(row);
            skel.track_sources.iter().enumerate().any(|(t, s)| {
                take.tracks[t].valid[f] && skel.track_point(&pose, *s).distance(take.tracks[t].positions[f]) > 1e-6
            })
        })
        .collect()
}

/// Re-solve the skeleton's channels on the frames the take's positions no
/// longer match. Untouched frames keep their channels exactly.
pub fn sync_skeleton(take: &mut Take) -> Result<Option<IkReport>, String> {
    sync_skeleton_with(take, false, LEAST_SQUARES)
}

/// [`sync_skeleton`]; with `free_roots`, every root's translation is solved
/// with the rotations on all the targets below it, rather than held at the
/// root's own track. A skeleton solved from markers wants that: its root's
/// track is a point the markers were reduced to (the pelvis centre), and
/// holding the chain to it leaves its error to the markers further down.
/// `power` is the markers' objective (see [`refine`]; [`LEAST_SQUARES`] for
/// every target alike).
pub fn sync_skeleton_with(take: &mut Take, free_roots: bool, power: f64) -> Result<Option<IkReport>, String> {
    let touched = touched_frames(take);
    if !touched.iter().any(|t| *t) {
        return Ok(None);
    }
    let skel = take.skeleton.as_ref().ok_or("no skeleton")?;
    let tracks: HashMap<TrackSource, usize> = skel.track_sources.iter().enumerate().map(|(i, s)| (*s, i)).collect();
    let offs = skel.channel_offsets();
    let varies: Vec<bool> = (0..skel.joints.len()).map(|j| translation_varies(skel, &offs, j)).collect();
    let n = skel.motion.len();
    // nearest untouched frames before and after each frame
    let (mut prev_ok, mut next_ok) = (vec![None; n], vec![None; n]);
    let mut last = None;
    for f in 0..n {
        if !touched[f] {
            last = Some(f);
        }
        prev_ok[f] = last;
    }
    last = None;
    for f in (0..n).rev() {
        if !touched[f] {
            last = Some(f);
        }
        next_ok[f] = last;
    }
    // tracks each joint's rotation moves: those of its subtree
    let subtree_tracks: Vec<Vec<usize>> = (0..skel.joints.len())
        .map(|j| {
            (0..skel.track_sources.len())
                .filter(|&t| {
                    let mut k = skel.track_sources[t].joint();
                    if matches!(skel.track_sources[t], TrackSource::Origin(_)) {
                        match skel.joints[k].parent {
                            Some(p) => k = p,
                            None => return false,
                        }
                    }
                    loop {
                        if k == j {
                            return true;
                        }
                        match skel.joints[k].parent {
                            Some(p) => k = p,
                            None => return false,
                        }
                    }
                })
                .collect()
        })
        .collect();
    let mut motion = skel.motion.clone();
    let mut report = IkReport::default();
    let mut solved_prev: Option<usize> = None;
    for f in 0..n {
        if !touched[f] {
            continue;
        }
        report.frames_solved += 1;
        let orig = &skel.motion[f];
        let mut row = orig.clone();
        let mut solved_joints: Vec<usize> = Vec::new();
        let mut g: Vec<DQuat> = Vec::with_capacity(skel.joints.len());
        let mut p: Vec<DVec3> = Vec::with_capacity(skel.joints.len());
        for (j, joint) in skel.joints.iter().enumerate() {
            let (gp, pp) = joint.parent.map_or((DQuat::IDENTITY, DVec3::ZERO), |q| (g[q], p[q]));
            let range = offs[j]..offs[j] + joint.channels.len();
            // a moving joint (root, hips) follows its own filled position
            if varies[j]
                && let Some(&t) = tracks.get(&TrackSource::Origin(j))
                && take.tracks[t].valid[f]
            {
                let local = gp.inverse() * (take.tracks[t].positions[f] - pp) / skel.unit_mm;
                for (k, c) in joint.channels.iter().enumerate() {
                    if !c.is_rotation() {
                        row[offs[j] + k] = local[c.axis_index()];
                    }
                }
            }
            let pj = pp + gp * skel.local_translation(j, &row[range.clone()]) * skel.unit_mm;
            let l_orig = skel.local_rotation(j, &orig[range.clone()]);
            let pts: Vec<(DVec3, DVec3)> = direct_points(skel, &offs, orig, j, &tracks)
                .into_iter()
                .filter(|(t, _)| take.tracks[*t].valid[f])
                .map(|(t, o)| (o, take.tracks[t].positions[f] - pj))
                .collect();
            let keep = pts.iter().all(|(o, d)| (gp * l_orig * *o - *d).length() < 1e-6);
            if keep || !joint.channels.iter().any(|c| c.is_rotation()) {
                g.push(gp * l_orig);
                p.push(pj);
                continue;
            }
            // base rotation: slerp between the untouched frames either side (twist)
            let local_at = |fr: usize| skel.local_rotation(j, &skel.motion[fr][range.clone()]);
            let base = match (prev_ok[f], next_ok[f]) {
                (Some(a), Some(b)) if b > a => local_at(a).slerp(local_at(b), (f - a) as f64 / (b - a) as f64),
                (Some(a), _) => local_at(a),
                (_, Some(b)) => local_at(b),
                _ => l_orig,
            };
            let gbase = gp * base;
            let r = align(&pts.iter().map(|(o, d)| (gbase * *o, *d)).collect::<Vec<_>>());
            let l_new = gp.inverse() * (r * gbase);
            let init: Vec<f64> = match solved_prev {
                Some(sp) if sp + 1 == f => motion[sp][range.clone()].to_vec(),
                _ => row[range.clone()].to_vec(),
            };
            let mut vals = super::skeleton::channels_for_rotation(skel, j, l_new, &init);
            // keep the translations decided above
            for (k, c) in joint.channels.iter().enumerate() {
                if !c.is_rotation() {
                    vals[k] = row[offs[j] + k];
                }
            }
            row[range.clone()].copy_from_slice(&vals);
            report.joints_solved += 1;
            solved_joints.push(j);
            g.push((gp * skel.local_rotation(j, &vals)).normalize());
            p.push(pj);
        }
        // a root with no position of its own in this frame (its segment unsolved, or an
        // unfilled edge gap) is placed by its subtree, not left where it started
        let unplaced: Vec<usize> = (0..skel.joints.len())
            .filter(|&j| skel.joints[j].parent.is_none() && skel.joints[j].channels.iter().any(|c| !c.is_rotation()))
            .filter(|&j| free_roots || !tracks.get(&TrackSource::Origin(j)).is_some_and(|&t| take.tracks[t].valid[f]))
            .collect();
        for &j in &unplaced {
            if !solved_joints.contains(&j) {
                solved_joints.insert(0, j);
            }
        }
        // the first pass fixes each joint by its own points; twist that only a
        // joint further down reveals (a hinge knee below a femur) needs the
        // joints solved together: a few Gauss–Newton sweeps over the solved
        // joints, each on the error of all targets in its subtree
        refine(skel, &offs, take, f, &mut row, &solved_joints, &unplaced, &subtree_tracks, power);
        motion[f] = row;
        solved_prev = Some(f);
    }
    let skel = take.skeleton.as_mut().ok_or("no skeleton")?;
    skel.motion = motion;
    // the report: FK of what will be written against the filled positions
    let (mut sum, mut cnt) = (0.0, 0usize);
    for f in (0..n).filter(|&f| touched[f]) {
        let pose = skel.pose(&skel.motion[f]);
        for (t, s) in skel.track_sources.iter().enumerate() {
            if take.tracks[t].valid[f] {
                let d = skel.track_point(&pose, *s).distance(take.tracks[t].positions[f]);
                report.max_mm = report.max_mm.max(d);
                sum += d;
                cnt += 1;
            }
        }
    }
    report.mean_mm = if cnt > 0 { sum / cnt as f64 } else { 0.0 };
    Ok(Some(report))
}
