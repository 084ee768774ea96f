//! Fills: every method proposes positions for a set of gaps; applying the
//! proposal is a separate step, so a failed or cancelled fill changes nothing.
//! Observed samples are never changed.

pub mod bones;
pub mod interp;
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

/// The fills by name, as the CLI and the editor list them. `rgn-tpr` loads
/// the shipped weights, which can fail (missing or corrupt file). A learned
/// fill's name can carry overrides of its folder's fill settings after a
/// colon, e.g. `rgn-tpr:short=8+mirror` (see [`crate::model::FillSettings`]);
/// a classical name with `+bones` runs [`bones::project_bones`] after the fill.
pub fn method_by_name(name: &str) -> Result<Box<dyn FillMethod>, String> {
    if let Some(m) = learned_by_name(name)? {
        return Ok(Box::new(m));
    }
    if let Some(base) = name.strip_suffix("+bones").filter(|b| !b.starts_with("rgn-tpr")) {
        return Ok(Box::new(bones::BoneProjected { inner: method_by_name(base)?, sweeps: bones::SWEEPS }));
    }
    match name {
        "linear" => Ok(Box::new(interp::Linear)),
        "spline" => Ok(Box::new(interp::Spline::default())),
        "root-relative" => Ok(Box::new(interp::RootRelative)),
        "pca" => Ok(Box::new(pca::Pca::r2())),
        "pca-seeded" => Ok(Box::new(pca::Pca::seeded())),
        "rigid" => Ok(Box::new(rigid::RigidBody::rigid())),
        "pattern" => Ok(Box::new(rigid::RigidBody::pattern())),
        "adapt-to-take" => Ok(Box::new(crate::model::adapt::AdaptFill::default())),
        _ => Err(format!(
            "unknown method '{name}': choose one of {}, or rgn-tpr@DIR (a model folder from `gapless train`)",
            METHOD_NAMES.join(", ")
        )),
    }
}

/// A method with the boundary-smoothing window (native frames) that the
/// learned fills take; the classical ones ignore it.
pub fn method_with_smoothing(name: &str, smooth: usize) -> Result<Box<dyn FillMethod>, String> {
    if name == "adapt-to-take" {
        return Ok(Box::new(crate::model::adapt::AdaptFill { smooth, ..Default::default() }));
    }
    match learned_by_name(name)? {
        Some(mut m) => {
            m.smooth = smooth;
            Ok(Box::new(m))
        }
        None => method_by_name(name),
    }
}

/// `rgn-tpr`, `rgn-tpr-plus` or `rgn-tpr@DIR` (a network trained into DIR:
/// ablations, your own training), each optionally `:OPTIONS`; None for
/// every other name.
fn learned_by_name(name: &str) -> Result<Option<crate::model::fill::RgnTprFill>, String> {
    let Some((dir, opts)) = learned_model(name) else { return Ok(None) };
    let mut m = crate::model::fill::RgnTprFill::load(&dir)?;
    if !opts.is_empty() {
        m.meta.fill = m.meta.fill.clone().with_overrides(opts)?;
    }
    Ok(Some(m))
}

/// The model folder and the fill-setting overrides (`""` for none) a learned
/// fill's name stands for; None for every other name.
pub fn learned_model(name: &str) -> Option<(std::path::PathBuf, &str)> {
    let (base, opts) = match name.split_once(':') {
        Some((b, o)) if b.starts_with("rgn-tpr") => (b, o),
        _ => (name, ""),
    };
    let dir = match base {
        "rgn-tpr" => crate::model::shipped_dir(),
        "rgn-tpr-plus" => crate::model::shipped_plus_dir(),
        _ => std::path::PathBuf::from(base.strip_prefix("rgn-tpr@").filter(|d| !d.is_empty())?),
    };
    Some((dir, opts))
}

pub const METHOD_NAMES: [&str; 11] = [
    "linear",
    "spline",
    "root-relative",
    "pca",
    "pca-seeded",
    "pca-seeded+bones",
    "rigid",
    "pattern",
    "rgn-tpr",
    "rgn-tpr-plus",
    "adapt-to-take",
];

/// Run a method with no progress display and no cancel.
pub fn fill_quiet(method: &dyn FillMethod, take: &Take, gaps: &[Gap]) -> Result<FillResult, FillError> {
    let cancel = AtomicBool::new(false);
    method.fill(take, gaps, &Progress { report: &|_| {}, cancel: &cancel })
}
