//! The editor's store: the take, the fill preview and the edit history.
//! Views read it; every change goes through [`Document::apply`] as an
//! [`Edit`], so undo and redo cover accept, reject, mark-missing and delete.

use crate::domain::{Gap, Take, find_gaps};
use crate::fill::{FillResult, GapFill};
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Everything a session file holds: the take, its original and truth, the
/// preview and the whole history, so work survives a restart.
#[derive(Serialize, Deserialize)]
pub struct Session {
    pub version: u32,
    pub path: Option<String>,
    pub take: Option<Take>,
    pub original: Option<Take>,
    pub truth: Option<Take>,
    pub preview: Vec<GapFill>,
    pub preview_method: String,
    pub undo: Vec<Edit>,
    pub redo: Vec<Edit>,
    pub original_gaps: Vec<Gap>,
}

/// One track range before and after an edit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Change {
    pub track: usize,
    pub start: usize,
    pub before: Vec<(DVec3, bool)>,
    pub after: Vec<(DVec3, bool)>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Edit {
    pub label: String,
    pub changes: Vec<Change>,
    /// Preview gaps this edit consumed (accepted or rejected), restored on undo.
    pub preview_before: Vec<GapFill>,
    pub preview_after: Vec<GapFill>,
}

#[derive(Default)]
pub struct Document {
    pub take: Option<Take>,
    /// The take as opened, for "compare with original".
    pub original: Option<Take>,
    /// Ground truth, when gaps were simulated on a complete take.
    pub truth: Option<Take>,
    /// Proposed fills not yet accepted or rejected.
    pub preview: Vec<GapFill>,
    pub preview_method: String,
    undo: Vec<Edit>,
    redo: Vec<Edit>,
    /// Recomputed after each change, never per frame.
    pub gaps: Vec<Gap>,
    /// The gaps the take had when opened (or when gaps were simulated).
    pub original_gaps: Vec<Gap>,
    pub dirty: bool,
    /// Bumped on every change, so views can cache what they derive.
    pub version: u64,
}

fn snapshot(take: &Take, track: usize, start: usize, len: usize) -> Vec<(DVec3, bool)> {
    let t = &take.tracks[track];
    (start..start + len).map(|f| (t.positions[f], t.valid[f])).collect()
}

impl Document {
    pub fn open(take: Take) -> Document {
        let mut d = Document { original: Some(take.clone()), take: Some(take), ..Default::default() };
        d.refresh();
        d.original_gaps = d.gaps.clone();
        d
    }

    /// Open a complete take with simulated gaps, keeping the truth to compare.
    pub fn open_with_truth(corrupted: Take, truth: Take) -> Document {
        let mut d = Document::open(corrupted);
        d.truth = Some(truth);
        d
    }

    pub fn original_gaps_of(&self, track: usize) -> impl Iterator<Item = &Gap> {
        self.original_gaps.iter().filter(move |g| g.track == track)
    }

    fn refresh(&mut self) {
        self.version += 1;
        self.gaps = self.take.as_ref().map(find_gaps).unwrap_or_default();
    }

    pub fn to_session(&self, path: Option<&std::path::Path>) -> Session {
        Session {
            version: 1,
            path: path.map(|p| p.display().to_string()),
            take: self.take.clone(),
            original: self.original.clone(),
            truth: self.truth.clone(),
            preview: self.preview.clone(),
            preview_method: self.preview_method.clone(),
            undo: self.undo.clone(),
            redo: self.redo.clone(),
            original_gaps: self.original_gaps.clone(),
        }
    }

    pub fn from_session(s: Session) -> Document {
        let mut d = Document {
            take: s.take,
            original: s.original,
            truth: s.truth,
            preview: s.preview,
            preview_method: s.preview_method,
            undo: s.undo,
            redo: s.redo,
            original_gaps: s.original_gaps,
            ..Default::default()
        };
        d.refresh();
        d
    }

    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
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

    /// Apply an edit and record it for undo.
    pub fn apply(&mut self, edit: Edit) {
        self.write(&edit.changes, true);
        self.preview = edit.preview_after.clone();
        self.undo.push(edit);
        self.redo.clear();
        self.dirty = true;
        self.refresh();
    }

    pub fn undo(&mut self) -> bool {
        let Some(e) = self.undo.pop() else { return false };
        self.write(&e.changes, false);
        self.preview = e.preview_before.clone();
        self.redo.push(e);
        self.dirty = true;
        self.refresh();
        true
    }

    pub fn redo(&mut self) -> bool {
        let Some(e) = self.redo.pop() else { return false };
        self.write(&e.changes, true);
        self.preview = e.preview_after.clone();
        self.undo.push(e);
        self.dirty = true;
        self.refresh();
        true
    }

    /// A finished fill becomes the preview (not an edit: nothing changes yet).
    pub fn set_preview(&mut self, result: FillResult, method: &str) {
        self.version += 1;
        self.preview = result.fills;
        self.preview_method = method.to_string();
    }

    /// Accept the previewed fills for the gaps `which` selects.
    pub fn accept(&mut self, which: impl Fn(&Gap) -> bool) -> usize {
        let Some(take) = self.take.as_ref() else { return 0 };
        let (take_now, keep): (Vec<GapFill>, Vec<GapFill>) = self.preview.iter().cloned().partition(|f| which(&f.gap));
        if take_now.is_empty() {
            return 0;
        }
        let changes = take_now
            .iter()
            .map(|f| Change {
                track: f.gap.track,
                start: f.gap.start,
                before: snapshot(take, f.gap.track, f.gap.start, f.gap.len),
                after: f.positions.iter().map(|p| (*p, true)).collect(),
            })
            .collect();
        let n = take_now.len();
        self.apply(Edit {
            label: format!("accept {n} {} fills", self.preview_method),
            changes,
            preview_before: self.preview.clone(),
            preview_after: keep,
        });
        n
    }

    /// Drop the previewed fills for the gaps `which` selects.
    pub fn reject(&mut self, which: impl Fn(&Gap) -> bool) -> usize {
        let keep: Vec<GapFill> = self.preview.iter().filter(|f| !which(&f.gap)).cloned().collect();
        let n = self.preview.len() - keep.len();
        if n > 0 {
            self.apply(Edit {
                label: format!("reject {n} fills"),
                changes: vec![],
                preview_before: self.preview.clone(),
                preview_after: keep,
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
            label: format!("mark {what} frames {}..{} missing", start + 1, start + len),
            changes,
            preview_before: self.preview.clone(),
            preview_after: self.preview.clone(),
        });
        true
    }

    /// The previewed position of a track at a frame, if a fill proposes one.
    pub fn preview_at(&self, track: usize, frame: usize) -> Option<DVec3> {
        self.preview
            .iter()
            .find(|f| f.gap.track == track && frame >= f.gap.start && frame < f.gap.end())
            .map(|f| f.positions[frame - f.gap.start])
    }
}
