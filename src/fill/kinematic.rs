//! Kinematic fill (QTM's, after a skeleton solve): a missing marker is
//! where the solved skeleton puts it, from its calibrated place on its
//! segment ([`crate::domain::solve`]). The skeleton is solved from the
//! markers that are seen, so a gap is filled from its segment's other
//! markers and the joints either side. Each interior fill is then shifted to
//! meet the samples at its ends, as the PCA fill is. Where the segment
//! cannot be solved in a frame, the gap falls back to its fallback fill
//! ([`Kinematic::fallback`], seeded PCA by default; linear interpolation,
//! held at a track's ends, where it leaves the gap), and the result counts those samples.
//! Short gaps go to linear interpolation ([`Kinematic::short_gap`]): over a
//! few frames it is closer than a skeleton off by its calibration.
//!
//! With a joint fill (`kinematic:joints=rgn-tpr-plus`, the learned fill on
//! marker takes), the joint centres the solve could not place are filled
//! first, by that method on the solved joint tracks (which have the CMU
//! layout's names). A marker whose segment is not solved in a frame is then
//! placed from three points near it, among its four nearest joints and
//! (with [`Placement::neighbours`], the default) its four nearest markers:
//! its place in each triple's frame is calibrated over the frames where it
//! and they are seen, the triples are ranked by how still they keep it, and
//! each frame uses the stillest whose points are there (a marker observed
//! then, a joint as filled), none looser than the best triple of joints
//! alone ([`Placement::stiller`], the default), and none that kept it less
//! still than 10 mm ([`Placement::still`], the default; where no triple
//! does, the gap goes to the fallback, seeded PCA). Without `neighbours`, one
//! triple of joints.
//! Per frame, the solve's estimate is used where it has one, the triples'
//! elsewhere. `rgn-tpr` and
//! `rgn-tpr-plus` on a marker take are this fill with their network for part
//! of the layout ([`crate::methods`]; for `rgn-tpr-plus`, assets/rgn_tpr_plus_markers).

use super::interp::linear_or_hold;
use super::{Edges, FillError, FillMethod, FillOptions, FillResult, GapFill, Progress};
use crate::domain::solve::{SolveOptions, from_y_up, joints_only, solve};
use crate::domain::{Gap, Take, markers};
use glam::DVec3;
use std::sync::Arc;

#[derive(Clone)]
pub struct Kinematic {
    /// How the take is solved: the template by name (None: detected from the
    /// labels), `refit`, `power` and `reject` (docs/solve_refit_notes.md,
    /// docs/solve_power_notes.md, docs/solve_reject_notes.md); no static trial.
    pub solve: SolveOptions,
    /// The fill of the joint centres the solve could not place, and its name
    /// (None: such frames fall back to linear interpolation).
    pub joints: Option<(String, Arc<dyn FillMethod>)>,
    /// Gaps of up to this many frames at 120 Hz go to linear interpolation
    /// (held at a track's ends): a skeleton's estimate of a marker is off by
    /// its calibration, and over a few frames interpolation is closer.
    pub short_gap: usize,
    /// The fill of the gaps the skeleton cannot place, and its name (linear
    /// interpolation, held at a track's ends, where it leaves one).
    pub fallback: (String, Arc<dyn FillMethod>),
    /// With joints: how a marker whose segment is not solved is placed.
    pub placement: Placement,
    /// The solved skeleton places a marker only in frames where it or another
    /// marker of its segment is seen ([`crate::domain::solve::Solved::unmeasured`]):
    /// a gap with another frame in it falls back whole, or with joints those
    /// frames go to the triples.
    pub pinned: bool,
    /// A gap placed in some frames only: the others take the fallback's fill,
    /// shifted to meet the placed ones ([`patch_holes`]), instead of the whole
    /// gap falling back.
    pub patch: bool,
}

/// The short-gap threshold: the learned fills' own (16 frames at 120 Hz,
/// 0.13 s), chosen on the training takes (docs/fill_settings.md), and for
/// `kinematic` without joints on the markerset files (docs/kinematic_short_notes.md).
pub const SHORT_GAP: usize = 16;

impl FillMethod for Kinematic {
    fn name(&self) -> &'static str {
        "kinematic"
    }

    fn unsuited(&self, take: &Take) -> Option<String> {
        crate::domain::solve::template_for(take, self.solve.template.as_deref()).err().map(|e| e.to_string())
    }

    fn fill(&self, take: &Take, gaps: &[Gap], progress: &Progress) -> Result<FillResult, FillError> {
        progress.check(0.0)?;
        // a take whose skeleton cannot be solved at all goes to the fallback, and says why
        let solved = solve(take, &self.solve);
        progress.check(0.8)?;
        let (solved, why) = match solved {
            Ok(s) => (Some(s), None),
            Err(e) => (None, Some(e)),
        };
        let n = take.frames();
        let mut out = FillResult::default();
        // the take as the solve saw it: the samples it set aside are neither calibrated on, placed
        // from, nor met at a gap's ends (a ghost)
        let cleaned = solved.as_ref().and_then(|s| s.without_set_aside(take));
        let seen = cleaned.as_ref().unwrap_or(take);
        // the markers' places from the filled joints, where their segment is not solved
        let from_joints = match (&solved, &self.joints) {
            (Some(s), Some((name, joint_fill))) => {
                let report = |x: f32| (progress.report)(0.8 + 0.1 * x);
                let inner = Progress { report: &report, cancel: progress.cancel };
                Some(JointFrames::fill(&s.take, seen, name, joint_fill.as_ref(), &inner, &mut out.notes)?)
            }
            _ => None,
        };
        progress.check(0.9)?;
        // with pinned, the solve's places where nothing measured the segment's turn are left out
        let pinned_places = solved.as_ref().filter(|_| self.pinned).map(|s| s.measured_markers());
        let places = pinned_places.as_ref().or(solved.as_ref().map(|s| &s.markers));
        let mut fell_back = Vec::new();
        // with patch: the gaps placed in some frames only, with what the path placed
        let mut patched = Vec::new();
        let mut placed = std::collections::HashMap::new();
        let short = super::frames_at(self.short_gap, take.frame_rate);
        for g in gaps {
            if g.len <= short {
                if let Some(p) = linear_or_hold(take, g) {
                    out.fills.push(GapFill { gap: *g, positions: p });
                }
                continue;
            }
            let solved_at = places.and_then(|m| m.get(&markers::bare(&take.tracks[g.track].name)));
            // the joints place the marker where the solve does not (calibrated once per track)
            let unsolved = solved_at.is_none_or(|e| e[g.start.saturating_sub(1)..(g.end() + 1).min(n)].contains(&None));
            let joint_at = match &from_joints {
                Some(j) if unsolved => placed
                    .entry(g.track)
                    .or_insert_with(|| j.triples(seen, g.track, self.placement))
                    .as_ref()
                    .map(|t| (j, t)),
                _ => None,
            };
            // per frame, the solve's estimate where it has one (source 0), else the first triple
            // there (source i + 1 for triple i)
            let sourced = |f: usize| {
                let solve = solved_at.and_then(|e| e[f]).map(|p| (0, p));
                solve.or_else(|| joint_at.and_then(|(j, t)| j.first_triple(seen, t, f)).map(|(i, p)| (i + 1, p)))
            };
            let by_source = |f: usize, source: usize| match source {
                0 => solved_at.and_then(|e| e[f]),
                i => joint_at.and_then(|(j, t)| j.by_triple(seen, &t[i - 1], f)),
            };
            let at = |f: usize| sourced(f).map(|(_, p)| p);
            let frames: Vec<Option<(usize, DVec3)>> = (g.start..g.end()).map(sourced).collect();
            let placed_frames = frames.iter().filter(|f| f.is_some()).count();
            // a gap placed nowhere, or (without patch) not everywhere, goes whole to the fallback
            if placed_frames == 0 || (placed_frames < frames.len() && !self.patch) {
                fell_back.push(*g);
                continue;
            }
            let have: Vec<bool> = frames.iter().map(Option::is_some).collect();
            let (sources, mut p): (Vec<usize>, Vec<DVec3>) =
                frames.into_iter().map(|f| f.unwrap_or((0, DVec3::ZERO))).unzip();
            // the switch between sources, within each run of frames the path places
            let mut a = 0;
            while a < p.len() {
                let b = (a..p.len()).find(|&k| have[k] != have[a]).unwrap_or(p.len());
                if have[a] {
                    let value = |k: usize, source: usize| by_source(g.start + a + k, source);
                    match self.placement.switch {
                        Switch::AtOnce => {}
                        Switch::Join => join_sources(&mut p[a..b], &sources[a..b], value),
                        Switch::Bridge => bridge_sources(&mut p[a..b], &sources[a..b], value),
                    }
                }
                a = b;
            }
            // meet the observed samples at the ends, where the skeleton is solved there too; an
            // end the solve set aside (a ghost) is not met: the other end's offset holds
            let t = &take.tracks[g.track];
            let kept = |f: usize| seen.tracks[g.track].valid[f];
            if g.is_interior(n)
                && let (Some(a), Some(b)) = (at(g.start - 1), at(g.end()))
            {
                let (e0, e1) = (a - t.positions[g.start - 1], b - t.positions[g.end()]);
                let (e0, e1) = match (kept(g.start - 1), kept(g.end())) {
                    (true, true) => (e0, e1),
                    (true, false) => (e0, e0),
                    (false, true) => (e1, e1),
                    (false, false) => (DVec3::ZERO, DVec3::ZERO),
                };
                shift_linearly(&mut p, -e0, -e1);
            }
            if placed_frames < have.len() {
                // with patch: the frames nothing placed take the fallback's fill, once it has run
                patched.push((*g, p, have));
                continue;
            }
            out.fills.push(GapFill { gap: *g, positions: p });
        }
        // the gaps the skeleton could not place: the fallback fill, else (or where it leaves one) linear
        let mut by_fallback = std::collections::HashMap::new();
        if !fell_back.is_empty() || !patched.is_empty() {
            let (name, f) = &self.fallback;
            let every: Vec<Gap> = fell_back.iter().copied().chain(patched.iter().map(|(g, _, _)| *g)).collect();
            let filled = match f.unsuited(take) {
                Some(why) => Err(FillError::Failed(format!("it does not fit this take: {why}"))),
                None => f.fill(take, &every, &Progress { report: &|_| {}, cancel: progress.cancel }),
            };
            match filled {
                Ok(r) => {
                    by_fallback.extend(r.fills.into_iter().map(|x| (x.gap, x.positions)));
                    out.notes.extend(r.notes.into_iter().map(|n| format!("kinematic, the fallback: {n}")));
                }
                Err(FillError::Cancelled) => return Err(FillError::Cancelled),
                Err(e) => out.notes.push(format!("kinematic: the fallback {name} failed ({e}): linear instead")),
            }
        }
        // (gaps, samples) filled by the fallback, and by linear interpolation
        let (mut to_fallback, mut to_linear) = ((0usize, 0usize), (0usize, 0usize));
        for g in &fell_back {
            let (p, count) = match by_fallback.remove(g) {
                Some(p) => (p, &mut to_fallback),
                None => match linear_or_hold(take, g) {
                    Some(p) => (p, &mut to_linear),
                    None => continue,
                },
            };
            *count = (count.0 + 1, count.1 + g.len);
            out.fills.push(GapFill { gap: *g, positions: p });
        }
        for (g, mut p, have) in patched {
            let holes = have.iter().filter(|h| !**h).count();
            let (fill, count) = match by_fallback.remove(&g) {
                Some(fill) => (fill, &mut to_fallback),
                None => match linear_or_hold(take, &g) {
                    Some(fill) => (fill, &mut to_linear),
                    None => continue,
                },
            };
            patch_holes(&mut p, &have, &fill);
            *count = (count.0 + 1, count.1 + holes);
            out.fills.push(GapFill { gap: g, positions: p });
        }
        out.fills.sort_by_key(|f| (f.gap.track, f.gap.start));
        out.fallback_samples = to_fallback.1 + to_linear.1;
        out.fallback_gaps = fell_back;
        let mut went = Vec::new();
        if to_fallback.0 > 0 {
            went.push(format!("{} samples in {} gaps to {}", to_fallback.1, to_fallback.0, self.fallback.0));
        }
        if to_linear.0 > 0 {
            went.push(format!("{} samples in {} gaps to linear interpolation", to_linear.1, to_linear.0));
        }
        if !went.is_empty() {
            let reason = match why {
                Some(why) => format!("the skeleton could not be solved ({why})"),
                None if self.joints.is_some() => {
                    "their segment could not be solved there, nor their marker placed from the joints".into()
                }
                None => "their segment could not be solved there".into(),
            };
            out.notes.push(format!("kinematic: {} fell back: {reason}", went.join(" and ")));
        }
        progress.check(1.0)?;
        Ok(out)
    }
}

/// The solved joint centres with their gaps filled, in the take's lab
/// coordinates, and what places a marker from them.
struct JointFrames {
    /// `[joint track][frame]`, None where the joint fill left it missing.
    joints: Vec<Vec<Option<DVec3>>>,
    /// The solve's own joints (before the fill), for calibration.
    solved: Vec<Vec<Option<DVec3>>>,
}

/// A triple that places a marker: its points, and the marker's calibrated
/// place in their frame.
struct Triple {
    points: [Point; 3],
    local: DVec3,
    /// With `shape`: each side's (o–a, o–b, a–b) calibrated length and how far
    /// from it (mm) a side that ends at a filled joint may be in a frame.
    sides: Option<[(f64, f64); 3]>,
}

/// The triples that place a marker, stillest first.
type Triples = Vec<Triple>;

/// How far a side of a triple ending at a filled joint may leave its
/// calibrated length (with [`Shape::Sides`]; with [`Shape::Lever`], how far
/// that may move the marker), and the standard deviations of that length it
/// may leave it by where those are more (docs/learned_markers_shape_notes.md).
const SHAPE_MM: f64 = STILL_MM;
const SHAPE_SDS: f64 = 3.0;

/// The three sides of a triple (o–a, o–b, a–b): the indices of their ends.
const SIDES: [(usize, usize); 3] = [(0, 1), (0, 2), (1, 2)];

/// Joints tried as a marker's three (its nearest, over the frames it is seen).
const NEAREST_JOINTS: usize = 4;
/// Markers tried with them, with `neighbours` (its nearest, over the frames it is seen).
const NEAREST_MARKERS: usize = 4;
/// Frames a marker's place among its joints is calibrated over, at most.
const CALIBRATION_FRAMES: usize = 400;

impl JointFrames {
    /// Fill the gaps of the solved joint tracks with `method`.
    fn fill(
        solved: &Take,
        take: &Take,
        name: &str,
        method: &dyn FillMethod,
        progress: &Progress,
        notes: &mut Vec<String>,
    ) -> Result<JointFrames, FillError> {
        let joints = joints_only(solved);
        let up = take.up_axis();
        let lab = |t: &Take| -> Vec<Vec<Option<DVec3>>> {
            t.tracks
                .iter()
                .map(|tr| tr.positions.iter().zip(&tr.valid).map(|(p, v)| v.then(|| from_y_up(*p, up))).collect())
                .collect()
        };
        let before = lab(&joints);
        let gaps = super::select_gaps(&joints, &FillOptions { edges: Edges::Hold, max_gap: None });
        let mut filled = joints.clone();
        if !gaps.is_empty() {
            if let Some(why) = method.unsuited(&joints) {
                notes.push(format!("kinematic: {name} cannot fill the solved joints ({why})"));
            } else {
                let res = method.fill(&joints, &gaps, progress).map_err(|e| match e {
                    FillError::Cancelled => FillError::Cancelled,
                    e => FillError::Failed(format!("kinematic: filling the solved joints with {name}: {e}")),
                })?;
                super::apply(&mut filled, &res);
                notes.extend(res.notes.into_iter().map(|n| format!("kinematic, the solved joints: {n}")));
            }
        }
        Ok(JointFrames { joints: lab(&filled), solved: before })
    }

    #[cfg(test)]
    /// Where the marker of track `ti` is at each frame: from the first of its
    /// [`JointFrames::triples`] whose points are there.
    fn marker(&self, take: &Take, ti: usize, how: Placement) -> Option<Vec<Option<DVec3>>> {
        let triples = self.triples(take, ti, how)?;
        Some((0..take.frames()).map(|f| self.first_triple(take, &triples, f).map(|(_, p)| p)).collect())
    }

    /// The triples that place the marker of track `ti`, stillest first, each with the
    /// marker's place in its frame: the three joints that keep it most still; None where
    /// no three were seen with it in at least 10 frames. With `neighbours`, its nearest
    /// markers are points too, and every triple is ranked by how still it keeps the
    /// marker (a frame uses the stillest whose points are there); with `stiller` too,
    /// none ranked after the best triple of joints alone (all are kept where no triple of
    /// joints alone was calibrated); with `still`, none that kept it less still than that.
    fn triples(&self, take: &Take, ti: usize, how: Placement) -> Option<Triples> {
        let neighbours = how.neighbours;
        let tr = &take.tracks[ti];
        let n = tr.positions.len();
        let seen: Vec<usize> = (0..n).filter(|&f| tr.valid[f]).collect();
        // the points near the marker, where both are seen: for calibration (the solve's own
        // joints, observed markers) and for placing (the filled joints, observed markers)
        let nearest = |count: usize, sources: &mut dyn Iterator<Item = Point>| -> Vec<Point> {
            let mut near: Vec<(f64, Point)> = sources
                .filter_map(|p| {
                    let d: Vec<f64> = seen
                        .iter()
                        .filter_map(|&f| self.calib(take, p, f).map(|q| q.distance(tr.positions[f])))
                        .collect();
                    (d.len() >= 10).then(|| (d.iter().sum::<f64>() / d.len() as f64, p))
                })
                .collect();
            near.sort_by(|a, b| a.0.total_cmp(&b.0));
            near.into_iter().take(count).map(|(_, p)| p).collect()
        };
        let mut points = nearest(NEAREST_JOINTS, &mut (0..self.solved.len()).map(Point::Joint));
        if neighbours {
            let others =
                (0..take.tracks.len()).filter(|&m| m != ti && take.tracks[m].kind.is_marker()).map(Point::Marker);
            points.extend(nearest(NEAREST_MARKERS, &mut others.into_iter()));
        }
        // every triple (o, a, b) with a and b unordered, its spread and the marker's place in its frame
        let mut triples: Vec<(f64, Triple)> = Vec::new();
        for &o in &points {
            for &a in &points {
                for &b in &points {
                    if o == a || o == b || a.order() <= b.order() {
                        continue;
                    }
                    let frames: Vec<usize> = seen
                        .iter()
                        .copied()
                        .filter(|&f| [o, a, b].iter().all(|&p| self.calib(take, p, f).is_some()))
                        .collect();
                    if frames.len() < 10 {
                        continue;
                    }
                    let step = frames.len().div_ceil(CALIBRATION_FRAMES);
                    // per calibration frame, the marker's place in the triple's frame and the triple's sides
                    let (local, sides): (Vec<DVec3>, Vec<[f64; 3]>) = frames
                        .iter()
                        .step_by(step)
                        .filter_map(|&f| {
                            let q = [self.calib(take, o, f)?, self.calib(take, a, f)?, self.calib(take, b, f)?];
                            let local = frame_of(q[0], q[1], q[2])?.transpose() * (tr.positions[f] - q[0]);
                            Some((local, SIDES.map(|(i, k)| q[i].distance(q[k]))))
                        })
                        .unzip();
                    if local.len() < 10 {
                        continue;
                    }
                    let mean = local.iter().sum::<DVec3>() / local.len() as f64;
                    let spread =
                        (local.iter().map(|l| l.distance_squared(mean)).sum::<f64>() / local.len() as f64).sqrt();
                    let sides = (how.shape != Shape::Off).then(|| {
                        [0, 1, 2].map(|i| {
                            let count = sides.len() as f64;
                            let length = sides.iter().map(|s| s[i]).sum::<f64>() / count;
                            let sd = (sides.iter().map(|s| (s[i] - length).powi(2)).sum::<f64>() / count).sqrt();
                            // with lever: a side off by d turns the frame by about d / length, which
                            // moves the marker, |mean| from the frame's origin, by |mean| d / length
                            let slack = match how.shape {
                                Shape::Lever => SHAPE_MM * length / mean.length().max(length),
                                _ => SHAPE_MM,
                            };
                            (length, slack.max(SHAPE_SDS * sd))
                        })
                    });
                    triples.push((spread, Triple { points: [o, a, b], local: mean, sides }));
                }
            }
        }
        // stillest first (a stable sort: the first of equals, as the search above met them)
        triples.sort_by(|x, y| x.0.total_cmp(&y.0));
        if !neighbours {
            triples.truncate(1);
        } else if how.stiller
            && let Some(joints_best) =
                triples.iter().position(|(_, t)| t.points.iter().all(|p| matches!(p, Point::Joint(_))))
        {
            // none looser than the joints' own best triple
            triples.truncate(joints_best + 1);
        }
        // none looser than the bound: such a marker is not placed there (it falls back)
        if let Some(bound) = how.still {
            triples.retain(|(spread, _)| *spread <= bound);
        }
        if triples.is_empty() {
            return None;
        }
        Some(triples.into_iter().map(|(_, t)| t).collect())
    }

    /// The marker at frame `f` from the first of `triples` whose points are there, and its index.
    fn first_triple(&self, take: &Take, triples: &Triples, f: usize) -> Option<(usize, DVec3)> {
        triples.iter().enumerate().find_map(|(i, t)| Some((i, self.by_triple(take, t, f)?)))
    }

    /// The marker at frame `f` from one triple: None where a point of it is missing, or they are in a line,
    /// or (with `shape`) a side ending at a joint the fill placed is off its calibrated length.
    fn by_triple(&self, take: &Take, t: &Triple, f: usize) -> Option<DVec3> {
        let [o, a, b] = t.points;
        let q = [self.place(take, o, f)?, self.place(take, a, f)?, self.place(take, b, f)?];
        if let Some(sides) = &t.sides {
            let filled = |p: Point| matches!(p, Point::Joint(j) if self.solved[j][f].is_none());
            let kept = SIDES.iter().zip(sides).all(|(&(i, k), &(length, slack))| {
                !(filled(t.points[i]) || filled(t.points[k])) || (q[i].distance(q[k]) - length).abs() <= slack
            });
            if !kept {
                return None;
            }
        }
        Some(q[0] + frame_of(q[0], q[1], q[2])? * t.local)
    }

    /// A point where it is calibrated from: a joint as the solve found it, a marker where observed.
    fn calib(&self, take: &Take, p: Point, f: usize) -> Option<DVec3> {
        match p {
            Point::Joint(j) => self.solved[j][f],
            Point::Marker(m) => take.tracks[m].valid[f].then(|| take.tracks[m].positions[f]),
        }
    }

    /// A point where a marker is placed from: a joint as filled, a marker where observed.
    fn place(&self, take: &Take, p: Point, f: usize) -> Option<DVec3> {
        match p {
            Point::Joint(j) => self.joints[j][f],
            Point::Marker(_) => self.calib(take, p, f),
        }
    }
}

/// The loosest triple that places a marker by default (mm): the RMS
/// target for a marker's residual on its solved segment, fixed before it was
/// tried (docs/learned_markers_still_notes.md).
pub const STILL_MM: f64 = 10.0;

/// How a marker whose segment is not solved is placed from the filled joints.
#[derive(Debug, Clone, Copy)]
pub struct Placement {
    /// From its nearest markers as well as its nearest joints, per frame from
    /// the stillest triple that is there; else from one triple of joints.
    pub neighbours: bool,
    /// With neighbours: a triple with a marker in it only where it is
    /// stiller than the best triple of joints alone, and that one otherwise.
    pub stiller: bool,
    /// A triple places a marker only if it kept the marker this still (the
    /// RMS of the marker's calibrated place in its frame, mm) or stiller;
    /// None: any triple.
    pub still: Option<f64>,
    /// Whether a triple places a marker in a frame where a side of it that
    /// ends at a joint the fill placed is off its calibrated length.
    pub shape: Shape,
    /// What the fill does where the source of a gap's positions changes inside it.
    pub switch: Switch,
}

/// Which frames a triple with a joint the fill placed may place a marker in:
/// each side that ends at such a joint within [`SHAPE_SDS`] standard
/// deviations of its calibrated length, or, where that is less, within
/// [`SHAPE_MM`] (`Sides`) or within what moves the marker [`SHAPE_MM`]
/// (`Lever`: [`SHAPE_MM`] × the side's length / the marker's distance from
/// the triple's first point, [`SHAPE_MM`] at most).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    /// Any frame whose points are there.
    Off,
    Sides,
    Lever,
}

/// Where the source of a gap's positions changes inside it (the solve to a
/// triple, one triple to another).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Switch {
    /// The fill steps to the new source at once.
    AtOnce,
    /// The later source meets the earlier one and eases back to itself over
    /// its run ([`join_sources`]).
    Join,
    /// The solve's runs are left as they are; each stretch the solve does not
    /// place (its triples joined as `Join` joins them) is shifted to meet the
    /// solve at its ends, the shift varying linearly across it ([`bridge_sources`]).
    Bridge,
}

impl Default for Placement {
    /// Neighbours and stiller, each chosen on the markerset files
    /// (docs/learned_markers_neighbours_notes.md, docs/learned_markers_stiller_notes.md);
    /// a triple within 10 mm, the RMS target for a marker on its solved segment,
    /// with seeded PCA as the fallback (docs/learned_markers_still_notes.md).
    fn default() -> Placement {
        Placement { neighbours: true, stiller: true, still: Some(STILL_MM), shape: Shape::Off, switch: Switch::AtOnce }
    }
}

/// A point a marker is placed from: a joint track of the solved skeleton or
/// another marker of the take.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Point {
    Joint(usize),
    Marker(usize),
}

impl Point {
    /// An order for choosing each unordered pair once.
    fn order(self) -> (u8, usize) {
        match self {
            Point::Joint(j) => (0, j),
            Point::Marker(m) => (1, m),
        }
    }
}

/// Where the source of a gap's positions changes (the solve to a triple, one
/// triple to another), the later source is shifted to meet the fill before
/// it, and the shift eases out linearly over its run (to a frame's share at
/// its last frame): a switch is not a jump.
/// `value(k, source)` is that source's estimate at index `k` of the gap.
fn join_sources(p: &mut [DVec3], sources: &[usize], value: impl Fn(usize, usize) -> Option<DVec3>) {
    let orig = p.to_vec();
    let mut a = 1;
    while a < p.len() {
        if sources[a] == sources[a - 1] {
            a += 1;
            continue;
        }
        let b = (a + 1..p.len()).find(|&k| sources[k] != sources[a]).unwrap_or(p.len());
        // the jump: the new source against the fill as joined so far at the old one's last
        // frame, else against that fill carried one frame on (the joined fill, not the raw
        // source: a run of one frame is itself still shifted there)
        let jump = match value(a - 1, sources[a]) {
            Some(new) => p[a - 1] - new,
            None if a >= 2 => 2.0 * p[a - 1] - p[a - 2] - orig[a],
            None => p[a - 1] - orig[a],
        };
        let len = (b - a) as f64;
        for (i, q) in p[a..b].iter_mut().enumerate() {
            *q += jump * ((len - i as f64) / len);
        }
        a = b;
    }
}

/// `bridge`: the runs of `p` from source 0 (the solve) are kept; each
/// stretch between them (triples) is joined within itself as
/// [`join_sources`] joins, then shifted to meet the solve at each end where
/// the solve is next to it (`value(k, source)`: that source's estimate at
/// frame k), the shift varying linearly across the stretch and nothing at
/// the gap's own ends (matched to the samples seen afterwards).
fn bridge_sources(p: &mut [DVec3], sources: &[usize], value: impl Fn(usize, usize) -> Option<DVec3>) {
    let n = p.len();
    let mut a = 0;
    while a < n {
        if sources[a] == 0 {
            a += 1;
            continue;
        }
        let b = (a..n).find(|&k| sources[k] == 0).unwrap_or(n);
        let raw = p[a..b].to_vec();
        join_sources(&mut p[a..b], &sources[a..b], |k, source| value(a + k, source));
        // the solve at `edge` against the stretch as joined there: its source's estimate at the
        // edge with the join's shift at `inside` (the frame next to it); else against the solve
        // carried one frame on (`beyond` the frame past the edge, away from the stretch) to `inside`
        let offset = |p: &[DVec3], edge: usize, inside: usize, beyond: Option<usize>| match value(edge, sources[inside])
        {
            Some(v) => p[edge] - (v + (p[inside] - raw[inside - a])),
            None => match beyond.filter(|&f| sources[f] == 0) {
                Some(f) => 2.0 * p[edge] - p[f] - p[inside],
                None => p[edge] - p[inside],
            },
        };
        let e0 = if a > 0 { offset(p, a - 1, a, a.checked_sub(2)) } else { DVec3::ZERO };
        let e1 = if b < n { offset(p, b, b - 1, (b + 1 < n).then_some(b + 1)) } else { DVec3::ZERO };
        shift_linearly(&mut p[a..b], e0, e1);
        a = b;
    }
}

/// `patch`: each stretch of `p` where `have` is false takes `fill` (the
/// fallback's, over the whole gap), shifted to meet `p` where `p` is had
/// either side of the stretch, the shift varying linearly across it; none at
/// a side that is the gap's own end, which the fallback meets itself.
fn patch_holes(p: &mut [DVec3], have: &[bool], fill: &[DVec3]) {
    let n = p.len();
    let mut a = 0;
    while a < n {
        if have[a] {
            a += 1;
            continue;
        }
        let b = (a..n).find(|&k| have[k]).unwrap_or(n);
        let e0 = if a > 0 { p[a - 1] - fill[a - 1] } else { DVec3::ZERO };
        let e1 = if b < n { p[b] - fill[b] } else { DVec3::ZERO };
        p[a..b].copy_from_slice(&fill[a..b]);
        shift_linearly(&mut p[a..b], e0, e1);
        a = b;
    }
}

/// Add to a stretch a shift that runs linearly from `e0` before its first
/// sample to `e1` after its last (k + 1 of len + 1 at its k-th): how a fill
/// is moved to meet what lies either side of it.
fn shift_linearly(p: &mut [DVec3], e0: DVec3, e1: DVec3) {
    let len = p.len() as f64;
    for (k, q) in p.iter_mut().enumerate() {
        *q += e0.lerp(e1, (k + 1) as f64 / (len + 1.0));
    }
}

/// The orthonormal frame of three points: x from `o` to `a`, z square to
/// the plane of the three (None where they are nearly in a line).
fn frame_of(o: DVec3, a: DVec3, b: DVec3) -> Option<glam::DMat3> {
    let x = (a - o).normalize_or_zero();
    let z = x.cross(b - o);
    // sin of the angle at `o` below 0.05 (3°)
    if x == DVec3::ZERO || z.length() <= 0.05 * (b - o).length() {
        return None;
    }
    let z = z.normalize();
    Some(glam::DMat3::from_cols(x, z.cross(x), z))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::{Provenance, Track};

    /// A body turning about the vertical: three joints on its axis (so no two
    /// of them and a third give it a frame) and four markers on its surface.
    fn turning(frames: usize) -> (Take, JointFrames) {
        let turn = |f: usize| glam::DQuat::from_rotation_z(f as f64 / 40.0);
        let at = |f: usize, p: DVec3| turn(f) * p + DVec3::new(f as f64, 0.0, 0.0);
        let on_axis = [DVec3::new(0.0, 0.0, 900.0), DVec3::new(0.0, 0.0, 500.0), DVec3::new(0.0, 0.0, 100.0)];
        let surface = [
            DVec3::new(120.0, 0.0, 600.0),
            DVec3::new(0.0, 120.0, 620.0),
            DVec3::new(-120.0, 0.0, 640.0),
            DVec3::new(80.0, 80.0, 560.0),
        ];
        let joints: Vec<Vec<Option<DVec3>>> =
            on_axis.iter().map(|&p| (0..frames).map(|f| Some(at(f, p))).collect()).collect();
        let tracks = surface
            .iter()
            .enumerate()
            .map(|(i, &p)| Track::complete(format!("m{i}"), (0..frames).map(|f| at(f, p)).collect()))
            .collect();
        let take = Take { frame_rate: 120.0, tracks, skeleton: None, provenance: Provenance::built("turning") };
        (take, JointFrames { joints: joints.clone(), solved: joints })
    }

    #[test]
    fn a_marker_is_placed_from_its_neighbours_where_the_joints_give_no_frame() {
        let (mut take, joints) = turning(300);
        let truth = take.tracks[3].positions.clone();
        take.tracks[3].valid[100..160].fill(false);
        // joints in a line: no triple of them has a frame, so they place nothing
        assert!(
            joints
                .marker(
                    &take,
                    3,
                    Placement {
                        neighbours: false,
                        stiller: false,
                        still: None,
                        shape: Shape::Off,
                        switch: Switch::AtOnce
                    }
                )
                .is_none_or(|p| p.iter().all(|x| x.is_none()))
        );
        // with the other markers, exactly where it is
        let placed = joints
            .marker(
                &take,
                3,
                Placement { neighbours: true, stiller: false, still: None, shape: Shape::Off, switch: Switch::AtOnce },
            )
            .expect("the neighbours give it a frame");
        for f in 100..160 {
            let p = placed[f].expect("every neighbour is seen");
            assert!(p.distance(truth[f]) < 1e-6, "frame {f}: {p} against {}", truth[f]);
        }
        // where a neighbour is missing too, another triple places it
        take.tracks[0].valid[120..140].fill(false);
        let placed = joints
            .marker(
                &take,
                3,
                Placement { neighbours: true, stiller: false, still: None, shape: Shape::Off, switch: Switch::AtOnce },
            )
            .unwrap();
        assert!((100..160).all(|f| placed[f].is_some_and(|p| p.distance(truth[f]) < 1e-6)));
    }

    #[test]
    fn stiller_uses_no_triple_looser_than_the_joints_best() {
        let (mut take, mut joints) = turning(300);
        // the joints off the axis, so a triple of them gives a frame (as still as the markers': rigid)
        let turn = |f: usize| glam::DQuat::from_rotation_z(f as f64 / 40.0);
        let off = DVec3::new(150.0, -60.0, 300.0);
        joints.solved[2] = (0..300).map(|f| Some(turn(f) * off + DVec3::new(f as f64, 0.0, 0.0))).collect();
        joints.joints[2] = joints.solved[2].clone();
        // a fifth marker that slides over the skin: any triple with it is looser than the joints'
        let mut loose = take.tracks[0].clone();
        loose.name = "m4".into();
        for (f, p) in loose.positions.iter_mut().enumerate() {
            *p += DVec3::new(0.0, 0.0, 40.0 * (f as f64 / 7.0).sin());
        }
        take.tracks.push(loose);
        take.tracks[3].valid[100..160].fill(false);
        // in frames 120..140 the joints' fill left them out and one still neighbour is hidden:
        // the only triples there have the loose marker in them
        take.tracks[2].valid[120..140].fill(false);
        for j in &mut joints.joints {
            j[120..140].fill(None);
        }
        let how =
            |stiller| Placement { neighbours: true, stiller, still: None, shape: Shape::Off, switch: Switch::AtOnce };
        let loose_too = joints.marker(&take, 3, how(false)).unwrap();
        let kept = joints.marker(&take, 3, how(true)).unwrap();
        assert!((120..140).all(|f| loose_too[f].is_some()), "a loose triple places it without stiller");
        assert!((120..140).all(|f| kept[f].is_none()), "with stiller nothing looser than the joints' best does");
        assert!((100..120).chain(140..160).all(|f| kept[f].is_some()), "the joints' best places it elsewhere");
    }

    #[test]
    fn still_places_no_marker_from_a_triple_looser_than_its_bound() {
        let (mut take, joints) = turning(300);
        // a marker that slides 40 mm over the skin: no triple keeps it within 10 mm
        let mut loose = take.tracks[0].clone();
        loose.name = "m4".into();
        for (f, p) in loose.positions.iter_mut().enumerate() {
            *p += DVec3::new(0.0, 0.0, 40.0 * (f as f64 / 7.0).sin());
        }
        loose.valid[100..160].fill(false);
        take.tracks.push(loose);
        let how =
            |still| Placement { neighbours: true, stiller: true, still, shape: Shape::Off, switch: Switch::AtOnce };
        let any = joints.marker(&take, 4, how(None)).expect("a loose triple places it without a bound");
        assert!((100..160).all(|f| any[f].is_some()));
        assert!(joints.marker(&take, 4, how(Some(10.0))).is_none(), "no triple is within 10 mm");
        // a rigid marker is placed with the bound as without it
        take.tracks[3].valid[100..160].fill(false);
        let rigid = joints.marker(&take, 3, how(Some(10.0))).expect("its neighbours keep it still");
        assert!((100..160).all(|f| rigid[f].is_some()));
    }

    #[test]
    fn shape_refuses_a_triple_whose_filled_joint_has_left_its_place() {
        // three joints and a marker 269 mm from the first
        let frames = 100;
        let at = |f: usize, p: DVec3| p + DVec3::new(f as f64, 0.0, 0.0);
        let corners = [DVec3::ZERO, DVec3::new(40.0, 0.0, 0.0), DVec3::new(0.0, 100.0, 0.0)];
        let solved: Vec<Vec<Option<DVec3>>> =
            corners.iter().map(|&c| (0..frames).map(|f| Some(at(f, c))).collect()).collect();
        let marker = DVec3::new(200.0, 150.0, 100.0);
        let tracks = vec![Track::complete("m", (0..frames).map(|f| at(f, marker)).collect())];
        let take = Take { frame_rate: 120.0, tracks, skeleton: None, provenance: Provenance::built("shape") };
        // the fill placed j2 in frames 50..60 (the solve did not): 15 mm off, then 60 mm, square to
        // the side j0–j2, which turns the triple's frame
        let mut joints = JointFrames { joints: solved.clone(), solved };
        joints.solved[2][50..60].fill(None);
        for f in 50..60 {
            let off = if f < 55 { 15.0 } else { 60.0 };
            joints.joints[2][f] = Some(at(f, corners[2] + DVec3::new(off, 0.0, 0.0)));
        }
        let how = |shape| Placement { neighbours: false, stiller: false, still: None, shape, switch: Switch::AtOnce };
        let placed = |shape| joints.marker(&take, 0, how(shape)).expect("the joints give it a frame");
        // the bounds below are worked out for the stillest triple, (j0, j2, j1)
        let first = &joints.triples(&take, 0, how(Shape::Lever)).expect("calibrated")[0];
        assert_eq!(first.points, [Point::Joint(0), Point::Joint(2), Point::Joint(1)]);
        let (off, sides, lever) = (placed(Shape::Off), placed(Shape::Sides), placed(Shape::Lever));
        for f in (0..50).chain(60..frames) {
            for p in [off[f], sides[f], lever[f]] {
                assert!(p.is_some_and(|p| p.distance(at(f, marker)) < 1e-6), "frame {f}: {p:?}");
            }
        }
        // without the check the marker is thrown far; the j1–j2 side is 4.6 mm short at 15 mm,
        // within sides' 10 mm and past lever's 10 mm × 108 / 269; both refuse 60 mm
        assert!((50..60).all(|f| off[f].is_some_and(|p| p.distance(at(f, marker)) > 20.0)));
        assert!((50..55).all(|f| sides[f].is_some()) && (55..60).all(|f| sides[f].is_none()));
        assert!((50..60).all(|f| lever[f].is_none()));
    }

    #[test]
    fn patch_takes_the_fallback_only_where_nothing_placed_and_meets_the_placed_frames() {
        // the path places frames 0..3 and 6..10 of a gap at x = k; the fallback is 5 mm off along y
        let truth = |k: usize| DVec3::new(k as f64, 0.0, 0.0);
        let have: Vec<bool> = (0..12).map(|k| !(3..6).contains(&k) && k < 10).collect();
        let mut p: Vec<DVec3> = (0..12).map(|k| if have[k] { truth(k) } else { DVec3::ZERO }).collect();
        let fill: Vec<DVec3> = (0..12).map(|k| truth(k) + DVec3::new(0.0, 5.0, 0.0)).collect();
        patch_holes(&mut p, &have, &fill);
        for k in (0..12).filter(|&k| have[k]) {
            assert_eq!(p[k], truth(k), "placed frames are kept ({k})");
        }
        // between placed frames the fallback is shifted onto them: its 5 mm taken off at both sides
        for (k, q) in p.iter().enumerate().take(6).skip(3) {
            assert!(q.distance(truth(k)) < 1e-9, "frame {k}: {q}");
        }
        // at the gap's end the fallback meets the observed sample itself: the shift eases out to it
        for (k, q) in p.iter().enumerate().skip(10) {
            let left = 5.0 * (1.0 - (k - 10 + 1) as f64 / 3.0);
            assert!((q.y - (5.0 - left)).abs() < 1e-9 && (q.x - k as f64).abs() < 1e-9, "frame {k}: {q}");
        }
    }

    #[test]
    fn bridge_keeps_the_solve_and_shifts_the_triples_to_meet_it() {
        // the solve (source 0) true, a triple (1) 6 mm off along x, the marker moving 1 mm a frame:
        // solve, triple over frames 10..20, solve again
        let truth = |k: usize| DVec3::new(k as f64, 0.0, 0.0);
        let value = |k: usize, s: usize| Some(truth(k) + DVec3::new(if s == 1 { 6.0 } else { 0.0 }, 0.0, 0.0));
        let sources: Vec<usize> = (0..30).map(|k| usize::from((10..20).contains(&k))).collect();
        let mut p: Vec<DVec3> = (0..30).map(|k| value(k, sources[k]).unwrap()).collect();
        bridge_sources(&mut p, &sources, value);
        for k in (0..10).chain(20..30) {
            assert_eq!(p[k], truth(k), "the solve's runs are left as they are (frame {k})");
        }
        // the triple's constant 6 mm is taken off at both ends, so the whole stretch meets the solve
        for (k, q) in p.iter().enumerate().take(20).skip(10) {
            assert!((*q - truth(k)).length() < 1e-9, "frame {k}: {q}");
        }
        // two triples in one stretch (the second 3 mm further, for one frame at its end): joined to
        // each other, then the whole stretch meets the solve at both ends
        let value = |k: usize, s: usize| Some(truth(k) + DVec3::new([0.0, 6.0, 9.0][s], 0.0, 0.0));
        let sources: Vec<usize> =
            (0..30).map(|k| if k == 19 { 2 } else { usize::from((10..20).contains(&k)) }).collect();
        let mut p: Vec<DVec3> = (0..30).map(|k| value(k, sources[k]).unwrap()).collect();
        bridge_sources(&mut p, &sources, value);
        for k in 9..21 {
            assert!((p[k].x - p[k - 1].x - 1.0).abs() < 1e-9, "frame {k}: {} then {}", p[k - 1], p[k]);
        }
        // a triple run at the gap's start is shifted only towards the solve after it
        let sources: Vec<usize> = (0..20).map(|k| usize::from(k < 10)).collect();
        let mut p: Vec<DVec3> = (0..20).map(|k| value(k, sources[k]).unwrap()).collect();
        bridge_sources(&mut p, &sources, value);
        assert!((p[0].x - (6.0 - 6.0 / 11.0)).abs() < 1e-9, "next to nothing at the gap's end: {}", p[0]);
        assert!((p[9].x - 9.0 - 6.0 / 11.0).abs() < 1e-9, "within a share of the solve next to it: {}", p[9]);
        assert_eq!(p[10], truth(10));
    }

    #[test]
    fn join_sources_meets_the_earlier_source_and_eases_back_to_the_later() {
        // two sources 6 mm apart along x, the marker moving 1 mm a frame; the switch at frame 10
        let truth = |k: usize| DVec3::new(k as f64, 0.0, 0.0);
        let value = |k: usize, s: usize| Some(truth(k) + DVec3::new(if s == 2 { 6.0 } else { 0.0 }, 0.0, 0.0));
        let sources: Vec<usize> = (0..30).map(|k| if k < 10 { 1 } else { 2 }).collect();
        let mut p: Vec<DVec3> = (0..30).map(|k| value(k, sources[k]).unwrap()).collect();
        join_sources(&mut p, &sources, value);
        for (k, q) in p.iter().enumerate().take(10) {
            assert_eq!(*q, truth(k), "the earlier run is left as it is");
        }
        // at the switch it steps as the marker moves, not by the 6 mm between the sources
        assert!((p[10].x - p[9].x - 1.0).abs() < 1e-9, "{} then {}", p[9], p[10]);
        // and eases back: at the run's end it is within a frame's share of the later source
        assert!((p[29] - value(29, 2).unwrap()).length() <= 6.0 / 20.0 + 1e-9);
        // a switch where the new source was not there a frame before: the old one carried on
        let value =
            |k: usize, s: usize| (s == 1 || k >= 10).then(|| truth(k) + DVec3::new((s - 1) as f64 * 6.0, 0.0, 0.0));
        let mut p: Vec<DVec3> = (0..30).map(|k| value(k, sources[k]).unwrap()).collect();
        join_sources(&mut p, &sources, value);
        assert!((p[10].x - p[9].x - 1.0).abs() < 1e-9);
        // a one-frame run of the other source (the first missing at frame 2 only): no step at
        // either switch
        let sources = [1, 1, 2, 1, 1, 1];
        let value =
            |k: usize, s: usize| (s == 2 || k != 2).then(|| truth(k) + DVec3::new((s - 1) as f64 * 6.0, 0.0, 0.0));
        let mut p: Vec<DVec3> = (0..6).map(|k| value(k, sources[k]).unwrap()).collect();
        join_sources(&mut p, &sources, value);
        for k in 1..6 {
            assert!((p[k].x - p[k - 1].x - 1.0).abs() < 1e-9, "frame {k}: {} then {}", p[k - 1], p[k]);
        }
    }
}
