//! The editor's store: the take, the fill preview and the edit history.
//! Views read it; every change to the take goes through [`Document::apply`]
//! as an [`Edit`], so undo and redo cover accept, reject, mark-missing and
//! delete. An edit holds only what it touched (the samples it changed, the
//! preview fills it took away or put back), so history grows with the
//! edits, not with the take.

use crate::domain::{Gap, Take, find_gaps};
use crate::fill::{FillResult, GapChoice, GapFill};
use glam::DVec3;
use std::sync::Arc;

/// An edit's changes as (track, start, after-states).
pub(super) type AfterStates = Vec<(usize, usize, Vec<(DVec3, bool)>)>;

/// One track range before and after an edit.
#[derive(Debug, Clone, PartialEq)]
pub struct Change {
    pub track: usize,
    pub start: usize,
    pub before: Vec<(DVec3, bool)>,
    pub after: Vec<(DVec3, bool)>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Edit {
    pub label: String,
    pub changes: Vec<Change>,
    /// Preview fills this edit took away (accepted or rejected), put back on undo.
    pub preview_removed: Vec<GapFill>,
    /// An accept: the method whose fills went in, and what `auto` chose per gap.
    pub method: Option<String>,
    pub choices: Vec<GapChoice>,
}

/// Where the take came from, so a session can re-read it instead of storing it.
#[derive(Debug, Clone, PartialEq)]
pub struct Source {
    pub path: std::path::PathBuf,
    /// FNV-1a 64 of the file's bytes when it was opened.
    pub hash: u64,
}

/// Gaps simulated on a complete take (compare mode): the take is the source
/// with `removed` missing, and the source is the truth.
#[derive(Debug, Clone, PartialEq)]
pub struct Simulated {
    pub protocol: String,
    pub seed: u64,
    pub removed: Vec<Gap>,
}

#[derive(Default)]
pub struct Document {
    pub take: Option<Take>,
    /// The take as opened, for "compare with original".
    pub original: Option<Take>,
    /// Ground truth, when gaps were simulated on a complete take.
    pub truth: Option<Take>,
    pub simulated: Option<Simulated>,
    /// The file the take was read from (None: a take with no file behind it).
    pub source: Option<Source>,
    /// Proposed fills not yet accepted or rejected, by (track, start).
    pub preview: Vec<GapFill>,
    pub preview_method: String,
    /// What a choosing method (`auto`) decided for each previewed gap.
    pub preview_choices: Vec<GapChoice>,
    // shared, so that a save can take the history to its own thread without copying it
    undo: Vec<Arc<Edit>>,
    redo: Vec<Arc<Edit>>,
    /// Recomputed after each change, never per frame.
    pub gaps: Vec<Gap>,
    /// The gaps the take had when opened (or when gaps were simulated).
    pub original_gaps: Vec<Gap>,
    /// The sticks the 3-D view draws, found once: a skeleton's bones (track,
    /// parent track), or between a marker take's markers its marker-set
    /// template's segments, or pairs that keep their distance ([`marker_links`]).
    pub sticks: Vec<(usize, usize)>,
    /// A marker take's skeleton as solved from its markers ([`SolvedGhost`]),
    /// once asked for; dropped when the take changes.
    pub solved: Option<SolvedGhost>,
    pub dirty: bool,
    /// Bumped on every change, so views can cache what they derive.
    pub version: u64,
}

/// The skeleton solved from a marker take's markers, in the take's own (lab)
/// coordinates, for the 3-D view: one track per joint of the marker set's
/// hierarchy, valid where the solve found it, and the bones between them.
#[derive(Debug, Clone)]
pub struct SolvedGhost {
    pub joints: Vec<crate::domain::Track>,
    pub bones: Vec<(usize, usize)>,
    /// The marker set and the solve's residual, for the status line.
    pub summary: String,
}

impl SolvedGhost {
    pub fn solve(take: &Take) -> Result<SolvedGhost, crate::domain::solve::SolveError> {
        use crate::domain::solve;
        let (template, _) = solve::template_for(take, None)?;
        let solved = solve::solve(take, &solve::SolveOptions::default())?;
        let out = &solved.take;
        let parents = out
            .skeleton
            .as_ref()
            .ok_or_else(|| solve::SolveError("the solve made no skeleton".into()))?
            .track_parents();
        let up = take.up_axis();
        // the hierarchy's joints, not the markers the solved take carries as fixed points
        let keep: Vec<usize> = (0..out.tracks.len())
            .filter(|&i| template.hierarchy.iter().any(|n| n.track == out.tracks[i].name))
            .collect();
        let joints = keep
            .iter()
            .map(|&i| {
                let mut t = out.tracks[i].clone();
                t.residual = None;
                t.positions.iter_mut().for_each(|p| *p = solve::from_y_up(*p, up));
                t
            })
            .collect();
        let at = |i: usize| keep.iter().position(|&k| k == i);
        let bones = keep.iter().enumerate().filter_map(|(a, &i)| Some((a, at(parents[i]?)?))).collect();
        let r = &solved.report.overall;
        let summary =
            format!("solved onto {}: marker residual {:.1} mm RMS, {:.1} mm max", template.name, r.rms(), r.max);
        Ok(SolvedGhost { joints, bones, summary })
    }
}

/// Sticks to draw between a marker take's markers: the segments of its
/// marker-set template where one fits (each marker to the next in its
/// segment, the last back to the first, and each segment to the one above
/// it in the template's hierarchy by their closest pair of markers), else
/// every pair whose distance varies by less than 1 cm over the take, at
/// most three per marker (nearest first): the markers that move as one body.
pub fn marker_links(take: &Take) -> Vec<(usize, usize)> {
    let markers: Vec<usize> = (0..take.tracks.len()).filter(|&i| take.tracks[i].kind.is_marker()).collect();
    let n = take.frames();
    let step = (n / 300).max(1);
    // the distances of two tracks over (a sample of) the frames both are seen in
    let distances = |a: usize, b: usize| -> Vec<f64> {
        (0..n)
            .step_by(step)
            .filter(|&f| take.tracks[a].valid[f] && take.tracks[b].valid[f])
            .map(|f| take.tracks[a].positions[f].distance(take.tracks[b].positions[f]))
            .collect()
    };
    let mean = |d: &[f64]| d.iter().sum::<f64>() / d.len() as f64;
    if let Ok((t, _)) = crate::domain::solve::template_for(take, None) {
        let index = |name: &str| markers.iter().copied().find(|&i| t.marker_of(&take.tracks[i].name) == name);
        let present = |seg: &str| -> Vec<usize> {
            t.segments
                .iter()
                .filter(|s| s.name == seg)
                .flat_map(|s| s.markers.iter().filter_map(|m| index(m)))
                .collect()
        };
        let mut out = Vec::new();
        for seg in &t.segments {
            let ids = present(&seg.name);
            for k in 0..ids.len() {
                let next = ids[(k + 1) % ids.len()];
                if ids.len() > 1 && next != ids[k] && !(ids.len() == 2 && k == 1) {
                    out.push((ids[k], next));
                }
            }
        }
        // a segment hangs from the segment its joint's parent moves: one stick between them
        for node in &t.hierarchy {
            let parent = node.parent.as_ref().and_then(|p| t.hierarchy.iter().find(|x| &x.track == p));
            let (Some(seg), Some(up)) = (&node.segment, parent.and_then(|p| p.segment.as_ref())) else { continue };
            let (a, b) = (present(seg), present(up));
            let closest = a
                .iter()
                .flat_map(|&x| b.iter().map(move |&y| (x, y)))
                .filter(|&(x, y)| x != y)
                .filter_map(|(x, y)| {
                    let d = distances(x, y);
                    (!d.is_empty()).then(|| (x, y, mean(&d)))
                })
                .min_by(|p, q| p.2.total_cmp(&q.2));
            if let Some((x, y, _)) = closest {
                out.push((x, y));
            }
        }
        return out;
    }
    let mut candidates: Vec<(usize, usize, f64)> = Vec::new();
    for (ai, &a) in markers.iter().enumerate() {
        for &b in &markers[ai + 1..] {
            let d = distances(a, b);
            if d.len() < 10 {
                continue;
            }
            let m = mean(&d);
            let sd = (d.iter().map(|x| (x - m).powi(2)).sum::<f64>() / d.len() as f64).sqrt();
            if sd < 10.0 && m < 500.0 {
                candidates.push((a, b, m));
            }
        }
    }
    candidates.sort_by(|x, y| x.2.total_cmp(&y.2));
    let mut degree = std::collections::HashMap::<usize, usize>::new();
    let mut out = Vec::new();
    for (a, b, _) in candidates {
        if degree.get(&a).copied().unwrap_or(0) < 3 && degree.get(&b).copied().unwrap_or(0) < 3 {
            *degree.entry(a).or_default() += 1;
            *degree.entry(b).or_default() += 1;
            out.push((a, b));
        }
    }
    out
}

fn snapshot(take: &Take, track: usize, start: usize, len: usize) -> Vec<(DVec3, bool)> {
    let t = &take.tracks[track];
    (start..start + len).map(|f| (t.positions[f], t.valid[f])).collect()
}

/// FNV-1a 64: a content hash of a source file, to notice when it changed.
pub fn content_hash(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

impl Document {
    pub fn open(take: Take) -> Document {
        let sticks = match &take.skeleton {
            Some(sk) => sk.track_parents().iter().enumerate().filter_map(|(i, p)| p.map(|p| (i, p))).collect(),
            None => marker_links(&take),
        };
        // samples the file says a fill made are shown as fills, not as measurements
        let mut original = take.clone();
        for (t, m) in original.tracks.iter_mut().zip(take.filled_mask()) {
            for (v, filled) in t.valid.iter_mut().zip(m) {
                *v &= !filled;
            }
        }
        let mut d = Document { original: Some(original), take: Some(take), sticks, ..Default::default() };
        d.refresh();
        d.original_gaps = d.gaps.clone();
        d
    }

    /// Open a complete take with gaps simulated on it, keeping it as the truth.
    pub fn open_with_truth(corrupted: Take, truth: Take, simulated: Simulated) -> Document {
        let mut d = Document::open(corrupted);
        d.truth = Some(truth);
        d.simulated = Some(simulated);
        d
    }

    pub fn original_gaps_of(&self, track: usize) -> impl Iterator<Item = &Gap> {
        self.original_gaps.iter().filter(move |g| g.track == track)
    }

    fn refresh(&mut self) {
        self.version += 1;
        self.solved = None;
        self.gaps = self.take.as_ref().map(find_gaps).unwrap_or_default();
    }

    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    /// The edits that can be undone (oldest first) and redone (next first last).
    pub fn history(&self) -> (&[Arc<Edit>], &[Arc<Edit>]) {
        (&self.undo, &self.redo)
    }

    fn write(&mut self, changes: &[Change], after: bool) {
        let Some(take) = self.take.as_mut() else { return };
        for c in changes {
            let vals = if after { &c.after } else { &c.before };
            let t = &mut take.tracks[c.track];
            for (k, (p, v)) in vals.iter().enumerate() {
                t.positions[c.start + k] = *p;
                t.valid[c.start + k] = *v;
            }
        }
    }

    fn remove_preview(&mut self, gone: &[GapFill]) {
        self.preview.retain(|f| !gone.iter().any(|g| g.gap == f.gap));
    }

    fn restore_preview(&mut self, back: &[GapFill]) {
        self.preview.extend(back.iter().cloned());
        self.preview.sort_by_key(|f| (f.gap.track, f.gap.start));
    }

    /// Apply an edit and record it for undo.
    pub fn apply(&mut self, edit: Edit) {
        self.write(&edit.changes, true);
        self.remove_preview(&edit.preview_removed);
        self.undo.push(Arc::new(edit));
        self.redo.clear();
        self.dirty = true;
        self.refresh();
    }

    pub fn undo(&mut self) -> bool {
        let Some(e) = self.undo.pop() else { return false };
        self.write(&e.changes, false);
        self.restore_preview(&e.preview_removed);
        self.redo.push(e);
        self.dirty = true;
        self.refresh();
        true
    }

    pub fn redo(&mut self) -> bool {
        let Some(e) = self.redo.pop() else { return false };
        self.write(&e.changes, true);
        self.remove_preview(&e.preview_removed);
        self.undo.push(e);
        self.dirty = true;
        self.refresh();
        true
    }

    /// A finished fill becomes the preview (not an edit: nothing changes yet).
    pub fn set_preview(&mut self, result: FillResult, method: &str) {
        self.version += 1;
        let mut fills = result.fills;
        fills.sort_by_key(|f| (f.gap.track, f.gap.start));
        self.preview = fills;
        self.preview_method = method.to_string();
        self.preview_choices = result.choices;
        self.dirty = true;
    }

    /// What `auto` decided for a gap, if it chose.
    pub fn choice_for(&self, gap: &Gap) -> Option<&GapChoice> {
        self.preview_choices.iter().find(|c| c.gap == *gap)
    }

    /// Accept the previewed fills for the gaps `which` selects.
    pub fn accept(&mut self, which: impl Fn(&Gap) -> bool) -> usize {
        let Some(take) = self.take.as_ref() else { return 0 };
        let taken: Vec<GapFill> = self.preview.iter().filter(|f| which(&f.gap)).cloned().collect();
        if taken.is_empty() {
            return 0;
        }
        let changes = taken
            .iter()
            .map(|f| Change {
                track: f.gap.track,
                start: f.gap.start,
                before: snapshot(take, f.gap.track, f.gap.start, f.gap.len),
                after: f.positions.iter().map(|p| (*p, true)).collect(),
            })
            .collect();
        let n = taken.len();
        let choices = self.preview_choices.iter().filter(|c| which(&c.gap)).cloned().collect();
        self.apply(Edit {
            label: format!("accept {n} {} fills", self.preview_method),
            changes,
            preview_removed: taken,
            method: Some(self.preview_method.clone()),
            choices,
        });
        n
    }

    /// Drop the previewed fills for the gaps `which` selects.
    pub fn reject(&mut self, which: impl Fn(&Gap) -> bool) -> usize {
        let gone: Vec<GapFill> = self.preview.iter().filter(|f| which(&f.gap)).cloned().collect();
        let n = gone.len();
        if n > 0 {
            self.apply(Edit {
                label: format!("reject {n} fills"),
                changes: vec![],
                preview_removed: gone,
                method: None,
                choices: vec![],
            });
        }
        n
    }

    /// Mark frames `start..start+len` of a track missing (to refill a glitch).
    pub fn mark_missing(&mut self, track: usize, start: usize, len: usize) -> bool {
        self.mark_missing_on(&[track], start, len)
    }

    /// The same on several tracks, as one undoable edit (delete a range).
    pub fn mark_missing_on(&mut self, tracks: &[usize], start: usize, len: usize) -> bool {
        let Some(take) = self.take.as_ref() else { return false };
        if len == 0
            || start + len > take.frames()
            || tracks.iter().any(|&t| t >= take.tracks.len())
            || tracks.is_empty()
        {
            return false;
        }
        let changes = tracks
            .iter()
            .map(|&track| {
                let before = snapshot(take, track, start, len);
                let after = before.iter().map(|(p, _)| (*p, false)).collect();
                Change { track, start, before, after }
            })
            .collect();
        let what =
            if tracks.len() == 1 { take.tracks[tracks[0]].name.clone() } else { format!("{} tracks", tracks.len()) };
        self.apply(Edit {
            // the file's frame numbers, as the gap list gives them
            label: format!(
                "mark {what} frames {}..{} missing",
                take.frame_number(start),
                take.frame_number(start + len - 1)
            ),
            changes,
            preview_removed: vec![],
            method: None,
            choices: vec![],
        });
        true
    }

    /// Re-apply an edit recorded as after-states only (a restored session):
    /// its before-states come from the take as it is now.
    pub(super) fn replay(
        &mut self,
        label: String,
        after: AfterStates,
        removed: Vec<GapFill>,
        method: Option<String>,
        choices: Vec<GapChoice>,
    ) {
        let Some(take) = self.take.as_ref() else { return };
        let changes = after
            .into_iter()
            .map(|(track, start, after)| Change {
                track,
                start,
                before: snapshot(take, track, start, after.len()),
                after,
            })
            .collect();
        self.apply(Edit { label, changes, preview_removed: removed, method, choices });
    }

    /// What was filled, for the exported file: the source's own records and
    /// every accepted fill still in place, with its method and expected error.
    pub fn fill_records(&self) -> Vec<crate::domain::FillRecord> {
        let Some(take) = self.take.as_ref() else { return vec![] };
        let mut out = take.provenance.filled.clone();
        for e in &self.undo {
            let Some(method) = &e.method else { continue };
            let in_place = e
                .changes
                .iter()
                // a fill later marked missing again is not in the file
                .filter(|c| take.tracks[c.track].valid[c.start..c.start + c.after.len()].iter().all(|v| *v))
                .map(|c| Gap { track: c.track, start: c.start, len: c.after.len() });
            out.extend(crate::fill::records_of(take, in_place, method, &e.choices));
        }
        out
    }

    /// The previewed position of a track at a frame, if a fill proposes one.
    pub fn preview_at(&self, track: usize, frame: usize) -> Option<DVec3> {
        self.preview
            .iter()
            .find(|f| f.gap.track == track && frame >= f.gap.start && frame < f.gap.end())
            .map(|f| f.positions[frame - f.gap.start])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::{Provenance, Track};

    fn take() -> Take {
        let mut t = Track::new("a", 100);
        for f in 0..100 {
            t.positions[f] = DVec3::splat(f as f64);
            t.valid[f] = !(40..50).contains(&f);
        }
        Take { frame_rate: 100.0, tracks: vec![t], skeleton: None, provenance: Provenance::built("t") }
    }

    /// A marker take with a template is drawn as one body: the sticks join
    /// every segment to the one above it, not only each segment's markers.
    #[test]
    fn a_templated_marker_take_is_drawn_as_one_connected_body() {
        let walk = crate::io::read_take(&crate::samples::c3d(), &Default::default()).unwrap();
        let links = marker_links(&walk);
        let mut component: Vec<usize> = (0..walk.tracks.len()).collect();
        fn root(c: &mut [usize], mut i: usize) -> usize {
            while c[i] != i {
                i = c[i];
            }
            i
        }
        for &(a, b) in &links {
            let (ra, rb) = (root(&mut component, a), root(&mut component, b));
            component[ra] = rb;
        }
        let linked: std::collections::BTreeSet<usize> = links.iter().flat_map(|&(a, b)| [a, b]).collect();
        let roots: std::collections::BTreeSet<usize> = linked.iter().map(|&i| root(&mut component, i)).collect();
        assert!(linked.len() >= 20, "{} markers linked", linked.len());
        assert_eq!(roots.len(), 1, "{} separate pieces: {links:?}", roots.len());
    }

    #[test]
    fn undo_history_holds_the_edit_not_the_take() {
        let mut d = Document::open(take());
        let gap = d.gaps[0];
        d.set_preview(
            FillResult { fills: vec![GapFill { gap, positions: vec![DVec3::ONE; gap.len] }], ..Default::default() },
            "linear",
        );
        assert_eq!(d.accept(|_| true), 1);
        for _ in 0..20 {
            assert!(d.mark_missing(0, 10, 2));
        }
        let (undo, _) = d.history();
        let samples: usize = undo.iter().map(|e| e.changes.iter().map(|c| c.before.len()).sum::<usize>()).sum();
        assert_eq!(samples, gap.len + 20 * 2, "each edit keeps only what it touched");
        assert!(undo[1..].iter().all(|e| e.preview_removed.is_empty()), "mark-missing copies no preview");
        while d.undo() {}
        assert_eq!(d.preview.len(), 1, "the accepted fill is a preview again");
        assert!(!d.take.as_ref().unwrap().tracks[0].valid[45]);
    }
}
