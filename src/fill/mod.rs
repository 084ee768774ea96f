//! Fills: every method proposes positions for a set of gaps; applying the
//! proposal is a separate step, so a failed or cancelled fill changes nothing.
//! Observed samples are never changed.

pub mod bones;
pub mod interp;
pub mod kinematic;
pub mod pca;
pub mod rigid;

use crate::domain::{Gap, Take, find_gaps};
use glam::DVec3;
use std::sync::atomic::{AtomicBool, Ordering};

/// What to do with gaps at the start or end of a track (no sample on one side).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Edges {
    /// Leave them missing: there is nothing to interpolate towards.
    #[default]
    Leave,
    /// Hold the nearest observed sample.
    Hold,
}

#[derive(Debug, Clone, Default)]
pub struct FillOptions {
    pub edges: Edges,
    /// Only gaps up to this many frames.
    pub max_gap: Option<usize>,
}

/// Proposed positions for one gap, frame by frame.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GapFill {
    pub gap: Gap,
    pub positions: Vec<DVec3>,
}

#[derive(Debug, Clone, Default)]
pub struct FillResult {
    pub fills: Vec<GapFill>,
    /// Samples a method filled with its fallback (e.g. PCA without enough
    /// neighbours, filled linearly) rather than with its own model.
    pub fallback_samples: usize,
    /// The gaps a method handed whole to its fallback (where it says so:
    /// `kinematic` and the learned fill on marker takes), for `auto`'s probes.
    pub fallback_gaps: Vec<Gap>,
    /// What the user should know about this fill (fallbacks, warnings).
    pub notes: Vec<String>,
    /// Per gap, for methods that choose among others (`auto`): what was
    /// chosen and the error it is expected to have.
    pub choices: Vec<GapChoice>,
}

/// What a choosing method (`auto`) decided for one gap.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GapChoice {
    pub gap: Gap,
    pub method: String,
    /// RMSE (cm) of the chosen method on probes like this gap; None where
    /// there was no probe (the default method filled it).
    pub expected_error_cm: Option<f64>,
    /// Every candidate's probe RMSE (cm).
    pub candidates: Vec<(String, f64)>,
}

impl FillResult {
    pub fn samples(&self) -> usize {
        self.fills.iter().map(|f| f.gap.len).sum()
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum FillError {
    Cancelled,
    Failed(String),
}

impl std::fmt::Display for FillError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FillError::Cancelled => write!(f, "cancelled"),
            FillError::Failed(m) => write!(f, "{m}"),
        }
    }
}

impl std::error::Error for FillError {}

/// Progress in 0..=1 and a cancel flag, shared with whoever runs the fill.
pub struct Progress<'a> {
    pub report: &'a (dyn Fn(f32) + Sync),
    pub cancel: &'a AtomicBool,
}

impl Progress<'_> {
    pub fn check(&self, fraction: f32) -> Result<(), FillError> {
        (self.report)(fraction);
        if self.cancel.load(Ordering::Relaxed) { Err(FillError::Cancelled) } else { Ok(()) }
    }
}

/// A gap-filling method. Implementations read the take and return proposals.
pub trait FillMethod: Send + Sync {
    fn name(&self) -> &'static str;
    fn fill(&self, take: &Take, gaps: &[Gap], progress: &Progress) -> Result<FillResult, FillError>;

    /// Why this method cannot fill `take` at all (a learned fill on a layout
    /// its weights do not fit), before any work is done.
    fn unsuited(&self, _take: &Take) -> Option<String> {
        None
    }
}

/// A length given in frames at 120 Hz (the short-gap thresholds are), in
/// frames of a take at `rate` Hz.
pub fn frames_at(frames_120hz: usize, rate: f64) -> usize {
    if rate > 0.0 { (frames_120hz as f64 * rate / 120.0).round() as usize } else { frames_120hz }
}

/// The gaps a fill will work on under `opts`.
pub fn select_gaps(take: &Take, opts: &FillOptions) -> Vec<Gap> {
    let n = take.frames();
    find_gaps(take)
        .into_iter()
        .filter(|g| opts.edges == Edges::Hold || g.is_interior(n))
        .filter(|g| opts.max_gap.is_none_or(|m| g.len <= m))
        // a track with no observed sample at all has nothing to fill from
        .filter(|g| g.len < n)
        // a model's outputs (angles, forces, …) are kept as they are, never filled
        .filter(|g| take.tracks[g.track].kind.is_marker())
        .collect()
}

/// Record in the take's provenance which gaps `result` filled, by which
/// method (a choosing method's own choice per gap) and with what expected
/// error: writers keep it with the file.
pub fn record(take: &mut Take, result: &FillResult, method: &str) {
    let records = records_of(take, result.fills.iter().map(|f| f.gap), method, &result.choices);
    take.provenance.filled.extend(records);
}

/// The records of `gaps` filled by `method`: where a choosing method chose
/// per gap (`choices`), its choice and expected error.
pub fn records_of(
    take: &Take,
    gaps: impl IntoIterator<Item = Gap>,
    method: &str,
    choices: &[GapChoice],
) -> Vec<crate::domain::FillRecord> {
    let chosen: std::collections::HashMap<(usize, usize), &GapChoice> =
        choices.iter().map(|c| ((c.gap.track, c.gap.start), c)).collect();
    gaps.into_iter()
        .map(|g| {
            let choice = chosen.get(&(g.track, g.start));
            crate::domain::FillRecord {
                track: take.tracks[g.track].name.clone(),
                start: g.start,
                len: g.len,
                method: choice.map_or(method, |c| c.method.as_str()).to_string(),
                expected_error_cm: choice.and_then(|c| c.expected_error_cm),
            }
        })
        .collect()
}

/// Write accepted fills into the take, marking the samples valid.
pub fn apply(take: &mut Take, result: &FillResult) {
    for f in &result.fills {
        let t = &mut take.tracks[f.gap.track];
        for (k, p) in f.positions.iter().enumerate() {
            t.positions[f.gap.start + k] = *p;
            t.valid[f.gap.start + k] = true;
        }
    }
}

/// Run a method with no progress display and no cancel.
pub fn fill_quiet(method: &dyn FillMethod, take: &Take, gaps: &[Gap]) -> Result<FillResult, FillError> {
    let cancel = AtomicBool::new(false);
    method.fill(take, gaps, &Progress { report: &|_| {}, cancel: &cancel })
}
