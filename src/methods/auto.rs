//! `auto`: the best fill per gap, with an expected error. For every gap,
//! stretches of the same length where the same track is observed are hidden
//! in a copy of the take (probes), along with the tracks that are missing
//! through the whole gap; every candidate fills them. The probes of
//! the gaps of one track and one length class (1, 2–5, 6–10, 11–30, 31–100,
//! more than 100 frames; interior and edge apart) are pooled; the candidate with
//! the lowest RMSE on them fills those gaps (a candidate other than the
//! default must beat it by a margin: probes are few; on gaps of up to 16
//! frames at 120 Hz linear interpolation is protected so instead:
//! docs/auto_short_notes.md). The mean of that
//! candidate's per-probe RMSEs is reported as each gap's expected error.
//! The default is the first candidate that fits the take: the learned fill
//! where the layout fits; on a marker take with a marker-set template the
//! learned fill through its solved skeleton (docs/auto_markers_notes.md,
//! docs/auto_markers_first_notes.md); else seeded PCA. An edge gap (no sample on one side)
//! is probed by extending it into the observed samples next to it, so its
//! probes are edge gaps too. A gap with no stretch to probe (longer than
//! every observed stretch of its track), or with `places=N` fewer than N
//! probes clear of one another (an edge gap's probe is always in one
//! place), counts as unprobed: unless other gaps of its class were probed,
//! it gets the default and no expected error: none is made up. Where the take's bones are known, the whole result is
//! then moved to its bone lengths (docs/lopo_auto_bones_notes.md); the
//! expected errors are the probes' before that projection (measured after
//! it, they were no better calibrated: docs/auto_expected_kept_notes.md),
//! mapped by a [`Calibration`] for the kind of take, as the probes overstate:
//! fitted on the training people's skeleton takes (docs/expected_calibration_notes.md,
//! docs/expected_calibration2_notes.md)
//! or on marker captures (docs/expected_calibration_markers_notes.md).
//! A candidate may be the [`Mean`] of two others (`auto:mean`): on the
//! probes it averages their fills rather than running them again. Where the
//! bones are known, seeded PCA whose seeds are the learned candidate's fill
//! ([`LearnedSeeds`], docs/auto_learned_seeds_notes.md) is one too; on the
//! probes its seeds are the learned candidate's probe fill of every gap of
//! the probe take.

use crate::domain::{Gap, Take, find_gaps};
use crate::fill::{FillError, FillMethod, FillResult, GapChoice, Progress, apply, fill_quiet};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::sync::atomic::{AtomicBool, Ordering};

pub struct Auto {
    /// (name, method); the first that fits is the default for gaps without
    /// probes. A name may repeat for fills of different kinds of take (the
    /// learned fill on its layout and through a solved skeleton); on a take
    /// the first of them that fits is used.
    pub candidates: Vec<(String, Box<dyn FillMethod>)>,
    /// Where given, what fills the candidate of the same index on the
    /// probes (a cheaper fill), instead of the candidate itself.
    pub probe_fills: Vec<Option<Box<dyn FillMethod>>>,
    /// Rounds of probes (each hides one stretch per gap where it fits).
    pub rounds: usize,
    /// Another candidate must beat the default's probe error by this share
    /// to be chosen over it (probes are few; the default is a safe choice).
    pub margin: f64,
    /// Probe a copy of the take whose real gaps the default has filled. With
    /// them still missing, a probe hides as much again as the take lacks, which
    /// handicaps the fills that learn from the rest of the take (PCA) against
    /// the local ones (linear, spline) on long gaps in short takes.
    pub prefill: bool,
    /// Move the whole result to the take's bone lengths where they are known
    /// (each candidate fills only its own gaps, so one with projection sees
    /// the others' gaps as missing, and the others are not projected at all).
    pub project_bones: bool,
    /// How that projection shares a bone's correction between two filled ends.
    pub share: crate::fill::bones::Share,
    /// Place each interior probe where this round's other probes have hidden
    /// the least (a dense take's probes otherwise pile up on the same frames).
    pub spread: bool,
    /// Copies of the take per round: the gaps, longest first, are dealt over
    /// them in turn, so each copy holds 1/copies of the round's probes (on a
    /// dense take they otherwise pile up on the same frames). Each copy is one
    /// more run of every candidate.
    pub copies: usize,
    /// Gaps of up to this many frames at 120 Hz (0: none) are protected for
    /// linear interpolation rather than the default: the margin favours it
    /// (the learned fills' and `kinematic`'s own rule for such gaps).
    pub short: usize,
    /// A gap fewer than this many of whose probes, over every round, are
    /// clear of one another counts as unprobed (1: one place is enough).
    /// Probes that overlap are much the same stretch: one sample of the error.
    pub places: usize,
    /// A gap counts as unprobed where a probe of its length would leave its
    /// track less than this share of the frames it is observed in: a gap of
    /// L frames on a track observed in O, with (O − L) / O below it (0:
    /// never). Such a probe starves a fill that learns from the track's own
    /// frames (seeded PCA) of what the real gap leaves it, and so favours
    /// interpolation.
    pub leave: f64,
    /// On gaps longer than `short`, the margin protects the candidate with
    /// the lowest error over the probes of every gap of the take in the same
    /// length class, instead of the default: which fill suits gaps that long
    /// differs between takes (the learned fill on long whole-joint gaps,
    /// projected PCA under occlusion), and a track's own probes are few.
    pub length_default: bool,
    /// On gaps longer than `short`, the margin protects the candidate of
    /// this name instead of the default wherever it was scored on the probes
    /// of the gap's class
    /// (`protectseeds`: the learned-seeds candidate, which already holds the
    /// learned fill's estimate; docs/auto_protect_seeds_notes.md).
    pub protect: Option<String>,
    /// A gap class most of whose probe samples the protected candidate
    /// (the default, on long gaps) handed to its fallback counts as
    /// unprobed: those probes measured the fallback, not the candidate, so
    /// they cannot show another beating it. It gets the default and no
    /// expected error.
    pub measured_default: bool,
    /// With `measured_default`, only the gaps of such a class that the
    /// default places itself on the real take (does not hand to its
    /// fallback there) count as unprobed: where it hands the real gap to its
    /// fallback too, its probes measured what it fills. Costs one more run of
    /// the default, on those classes' gaps (docs/auto_placed_notes.md).
    pub measured_where_placed: bool,
    /// A gap given to a candidate other than the default whose fill leaves
    /// its marker's most rigid partner (seeded PCA's guard, its thresholds)
    /// gets the default's fill where that one keeps closer to the partner's
    /// distance on average (docs/auto_guard_notes.md).
    pub guard: bool,
    /// Maps each probe error to the expected error reported (the choice is
    /// made on the probe errors themselves); `None` reports them as they are.
    pub calibration: Option<Calibrations>,
    /// With a [`LearnedSeeds`] candidate, what it does with its seeds: on the
    /// probes it is derived from its seed candidate's fills of them.
    pub learned_seeds: Option<SeedsPca>,
    /// Where given, the learned candidate it names is fine-tuned on the take
    /// before probing (`tune`): on a copy with every round's probes hidden
    /// as well as the take's gaps, so the probes still measure samples its
    /// fine-tune never saw; the fine-tuned network then fills the probes and
    /// the gaps chosen for it (docs/auto_tune_notes.md).
    pub tune: Option<Tune>,
    pub seed: u64,
    /// Candidates that could not be used, and why (reported in the notes).
    pub skipped: Vec<String>,
}

/// The share of `auto`'s progress its fine-tune reports, with `tune`.
const TUNE_SHARE: f32 = 0.8;

/// [`Auto::tune`]: which candidate is fine-tuned, and how.
pub struct Tune {
    /// The candidate's name (the learned fill of the take's layout).
    pub candidate: String,
    /// The fine-tune (`noprobe`, from the candidate's model folder).
    pub fill: crate::model::adapt::AdaptFill,
}

/// The expected error a probe error `e` (cm) stands for: `scale` × `e`^`power`.
/// Probes are harder than the gaps they stand for (a probe take lacks both,
/// and the kept fill is projected on the bones after they are scored).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Calibration {
    pub scale: f64,
    pub power: f64,
}

impl Calibration {
    /// Fitted on the training people's validation takes with `auto` as it is
    /// (docs/expected_calibration2_notes.md; `python3 tools/lopo_rule.py calibration_fit
    /// docs/expected_calibration2_fit.md`; first docs/expected_calibration_notes.md).
    pub const FITTED: Calibration = Calibration { scale: 0.6059, power: 0.9588 };

    /// Fitted on the sample-26 marker captures
    /// (docs/expected_calibration_markers_notes.md; `python3 tools/lopo_rule.py calibration_fit
    /// docs/expected_calibration_markers_fit.md`).
    pub const MARKERS: Calibration = Calibration { scale: 0.3286, power: 0.6064 };

    pub fn expected(&self, probe_cm: f64) -> f64 {
        self.scale * probe_cm.powf(self.power)
    }
}

/// A [`Calibration`] for each kind of take: their probes overstate by
/// different amounts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Calibrations {
    /// Takes whose bones are known (a skeleton, or the CMU/HDM05 joints by name).
    pub skeleton: Calibration,
    /// Any other take: marker captures.
    pub markers: Calibration,
}

impl Calibrations {
    pub const FITTED: Calibrations = Calibrations { skeleton: Calibration::FITTED, markers: Calibration::MARKERS };

    pub fn for_take(&self, take: &Take) -> Calibration {
        match crate::fill::bones::bone_parents(take) {
            Some(_) => self.skeleton,
            None => self.markers,
        }
    }
}

/// A hidden stretch: the frames scored, on behalf of one real gap.
#[derive(Debug, Clone, Copy)]
struct Probe {
    /// Index of the real gap it stands for.
    owner: usize,
    track: usize,
    start: usize,
    len: usize,
}

/// Squared error (mm²) of `filled` over probe `p` against `take`; an unfilled
/// probe sample is scored as the worst: it would stay missing.
fn squared(take: &Take, filled: &Take, p: &Probe) -> f64 {
    let (ft, tt) = (&filled.tracks[p.track], &take.tracks[p.track]);
    (p.start..p.start + p.len)
        .map(|f| if ft.valid[f] { ft.positions[f].distance(tt.positions[f]) } else { f64::INFINITY })
        .fold(0.0, |sq, d| sq + d * d)
}

/// Hide one stretch per gap `gaps[i]`, `i` in `which` (longest first: they
/// have the fewest places to go), in `probe` (a copy of `take`, updated
/// as stretches are hidden): interior gaps get an observed stretch of the
/// same length with an observed sample either side; edge gaps the stretch
/// right next to them, which extends them. Tracks missing through the
/// whole gap are hidden with its probe.
fn place(take: &Take, probe: &mut Take, gaps: &[Gap], which: &[usize], rng: &mut StdRng, spread: bool) -> Vec<Probe> {
    let n = take.frames();
    let mut out = Vec::new();
    // with `spread`, samples hidden so far in this round, summed over the tracks up to each frame
    let buffer = |len: usize| if spread { vec![0u64; len] } else { Vec::new() };
    let (mut hidden, mut upto) = (buffer(n), buffer(n + 1));
    for &i in which {
        let g = gaps[i];
        let valid = &probe.tracks[g.track].valid;
        let observed = |a: usize, b: usize| a < b && b <= n && valid[a..b].iter().all(|v| *v);
        let start = if g.start == 0 && g.end() < n {
            // extend a gap at the start into the samples after it (an observed one must remain after)
            observed(g.end(), g.end() + g.len + 1).then_some(g.end())
        } else if g.end() == n && g.start > 0 {
            (g.start > g.len && observed(g.start - g.len - 1, g.start)).then(|| g.start - g.len)
        } else {
            // an interior stretch elsewhere, with an observed sample either side
            let mut fits: Vec<usize> =
                (1..n.saturating_sub(g.len)).filter(|&s| observed(s - 1, s + g.len + 1)).collect();
            if spread && fits.len() > 1 {
                // where this round has hidden the least on the other tracks, so the probes of a
                // dense take do not pile up on the same frames
                let cost = |s: usize| upto[s + g.len] - upto[s];
                let least = fits.iter().map(|&s| cost(s)).min().unwrap_or(0);
                fits.retain(|&s| cost(s) == least);
            }
            (!fits.is_empty()).then(|| fits[rng.random_range(0..fits.len())])
        };
        if let Some(s) = start {
            // tracks missing through the whole gap are hidden with the probe: markers that
            // vanish together (a forearm's pair) are probed together
            for (o, t) in take.tracks.iter().enumerate() {
                if o == g.track || t.valid[g.start..g.end()].iter().all(|v| !v) {
                    let stretch = &mut probe.tracks[o].valid[s..s + g.len];
                    if spread {
                        for (f, v) in (s..).zip(stretch.iter()) {
                            hidden[f] += u64::from(*v);
                        }
                    }
                    stretch.fill(false);
                }
            }
            if spread {
                for f in 0..n {
                    upto[f + 1] = upto[f] + hidden[f];
                }
            }
            out.push(Probe { owner: i, track: g.track, start: s, len: g.len });
        }
    }
    out
}

/// How many of the probes starting at `starts`, `len` frames each, are
/// clear of one another (the most that do not overlap): probes that overlap
/// hide much the same stretch.
fn places(starts: &[usize], len: usize) -> usize {
    let mut sorted = starts.to_vec();
    sorted.sort_unstable();
    let mut count = 0;
    let mut free_from = 0;
    for s in sorted {
        if count == 0 || s >= free_from {
            count += 1;
            free_from = s + len;
        }
    }
    count
}

/// The indices of `gaps`, longest first, dealt in turn over `copies` decks
/// (fewer where there are fewer gaps; one, empty, where there are none).
fn deal(gaps: &[Gap], copies: usize) -> Vec<Vec<usize>> {
    let mut order: Vec<usize> = (0..gaps.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(gaps[i].len));
    let copies = copies.clamp(1, order.len().max(1));
    (0..copies).map(|c| order.iter().copied().skip(c).step_by(copies).collect()).collect()
}

/// Every candidate's probe errors, over the probes of one gap or a class of gaps.
#[derive(Clone)]
struct Tally {
    /// Squared error (mm²) per candidate, over every probe sample.
    sq: Vec<f64>,
    samples: usize,
    /// Each probe's own RMSE (mm), summed per candidate.
    probe_rmse: Vec<f64>,
    probes: usize,
    /// Probe samples in gaps the default handed to its fallback (counted with `measured_default`).
    by_fallback: usize,
}

impl Tally {
    fn new(k: usize) -> Tally {
        Tally { sq: vec![0.0; k], samples: 0, probe_rmse: vec![0.0; k], probes: 0, by_fallback: 0 }
    }

    fn add(&mut self, other: &Tally) {
        self.sq.iter_mut().zip(&other.sq).for_each(|(a, b)| *a += b);
        self.probe_rmse.iter_mut().zip(&other.probe_rmse).for_each(|(a, b)| *a += b);
        self.by_fallback += other.by_fallback;
        self.samples += other.samples;
        self.probes += other.probes;
    }

    /// RMSE (cm) over every probe sample: what the choice minimises, as the
    /// evaluation's RMSE pools every removed sample.
    fn rmse(&self) -> Vec<f64> {
        let n = self.samples;
        self.sq.iter().map(|s| if n > 0 { (s / n as f64).sqrt() / 10.0 } else { f64::NAN }).collect()
    }

    /// The mean of the probes' own RMSEs (cm): what one gap like them can
    /// expect. Pooling the samples instead weights the worst probes, and
    /// overstated a typical gap's error several times over.
    fn typical(&self) -> Vec<f64> {
        let n = self.probes;
        self.probe_rmse.iter().map(|s| if n > 0 { s / n as f64 / 10.0 } else { f64::NAN }).collect()
    }
}

/// A candidate filled on the probes from other candidates' fills.
#[derive(Debug, Clone, Copy)]
enum Derived {
    /// The fill of candidate `.0`, moved to the take's bone lengths.
    Projected(usize),
    /// The mean of candidates `.0` and `.1`.
    Mean(usize, usize),
    /// [`LearnedSeeds`] from the fill of candidate `.0`, moved to the take's bone lengths.
    Seeded(usize),
}

/// Seeded PCA whose seeds, the samples the take lacks, come from another
/// fill (the learned candidate) instead of straight lines, then moved to the
/// take's bone lengths (`auto:learnedseeds`, docs/auto_learned_seeds_notes.md).
pub struct LearnedSeeds {
    /// The fill the seeds come from, and its name among the candidates.
    pub seed: (String, Box<dyn FillMethod>),
    pub with: SeedsPca,
    /// The candidate for marker takes (bones not known, so not projected:
    /// `auto:markerseeds`, docs/auto_marker_seeds_notes.md) rather than for
    /// takes whose bones are known.
    pub on_markers: bool,
}

/// What [`LearnedSeeds`] does with its seeds; `auto` does the same on the
/// probes with the seed candidate's fills of them ([`Auto::learned_seeds`]).
#[derive(Clone)]
pub struct SeedsPca {
    pub pca: crate::fill::pca::Pca,
    pub share: crate::fill::bones::Share,
}

impl SeedsPca {
    /// The fill of `gaps` from `seeds`, a fill of the take's gaps, projected.
    fn fill(&self, take: &Take, seeds: &FillResult, gaps: &[Gap], p: &Progress) -> Result<FillResult, FillError> {
        let mut r = self.pca.fill_seeded_by(take, seeds, gaps, p)?;
        crate::fill::bones::project_bones_shared(take, &mut r.fills, crate::fill::bones::SWEEPS, self.share);
        Ok(r)
    }
}

impl LearnedSeeds {
    /// The name `auto` gives it: `pca-seeded(A)+bones`, or on marker takes `pca-seeded(A)`.
    pub fn name_of(a: &str, on_markers: bool) -> String {
        format!("pca-seeded({a}){}", if on_markers { "" } else { "+bones" })
    }

    /// The seed's name in a name made by [`LearnedSeeds::name_of`].
    fn seed_of(name: &str) -> Option<&str> {
        let inner = name.strip_prefix("pca-seeded(")?;
        inner.strip_suffix(")+bones").or_else(|| inner.strip_suffix(')'))
    }
}

impl FillMethod for LearnedSeeds {
    fn name(&self) -> &'static str {
        "pca-seeded-by"
    }

    fn fill(&self, take: &Take, gaps: &[Gap], progress: &Progress) -> Result<FillResult, FillError> {
        // every gap of the take seeded, not only those to fill: they are the target's neighbours
        let quiet = Progress { report: &|_| {}, cancel: progress.cancel };
        let seeds = self.seed.1.fill(take, &find_gaps(take), &quiet)?;
        let mut r = self.with.fill(take, &seeds, gaps, progress)?;
        r.notes.extend(seeds.notes.into_iter().map(|n| format!("{} (its seeds): {n}", self.seed.0)));
        Ok(r)
    }

    fn unsuited(&self, take: &Take) -> Option<String> {
        match (crate::fill::bones::bone_parents(take).is_some(), self.on_markers) {
            (false, false) => return Some("the take's bones are not known".into()),
            (true, true) => return Some("the take's bones are known (its bone-projected twin applies)".into()),
            _ => {}
        }
        self.seed.1.unsuited(take).map(|why| format!("{}: {why}", self.seed.0))
    }
}

/// Two fills averaged sample by sample: where both fill a gap, each sample
/// is their mean; a gap only one of them fills keeps its fill.
pub struct Mean {
    pub parts: [(String, Box<dyn FillMethod>); 2],
}

impl Mean {
    /// The name `auto` gives it: `mean(A,B)`.
    pub fn name_of(a: &str, b: &str) -> String {
        format!("mean({a},{b})")
    }

    /// The two candidates' names in a name made by [`Mean::name_of`].
    fn parts_of(name: &str) -> Option<(&str, &str)> {
        name.strip_prefix("mean(")?.strip_suffix(')')?.split_once(',')
    }
}

/// Marks missing in `into` every sample observed in `take` that `probe` (a
/// copy of it) hides.
fn hide_probed(into: &mut Take, take: &Take, probe: &Take) {
    for ((hidden, observed), to) in probe.tracks.iter().zip(&take.tracks).zip(&mut into.tracks) {
        for f in (0..hidden.valid.len()).filter(|&f| observed.valid[f] && !hidden.valid[f]) {
            to.valid[f] = false;
        }
    }
}

/// `take` with every sample that any of the `probes` (copies of it) hides
/// missing as well: what [`Auto::tune`] fine-tunes on.
fn without_probes<'a>(take: &Take, probes: impl Iterator<Item = &'a Take>) -> Take {
    let mut out = take.clone();
    for probe in probes {
        hide_probed(&mut out, take, probe);
    }
    out
}

/// `a`'s and `b`'s fills averaged where both fill a gap (see [`Mean`]).
fn average(a: &FillResult, b: &FillResult) -> FillResult {
    let theirs: std::collections::HashMap<Gap, &Vec<glam::DVec3>> =
        b.fills.iter().map(|f| (f.gap, &f.positions)).collect();
    let mut fills = Vec::with_capacity(a.fills.len().max(b.fills.len()));
    for f in &a.fills {
        let positions = match theirs.get(&f.gap) {
            Some(q) => f.positions.iter().zip(q.iter()).map(|(p, q)| (*p + *q) * 0.5).collect(),
            None => f.positions.clone(),
        };
        fills.push(crate::fill::GapFill { gap: f.gap, positions });
    }
    let ours: std::collections::HashSet<Gap> = a.fills.iter().map(|f| f.gap).collect();
    fills.extend(b.fills.iter().filter(|f| !ours.contains(&f.gap)).cloned());
    FillResult {
        fills,
        fallback_samples: a.fallback_samples.max(b.fallback_samples),
        fallback_gaps: a.fallback_gaps.iter().chain(&b.fallback_gaps).copied().collect(),
        notes: a.notes.iter().chain(&b.notes).cloned().collect(),
        choices: vec![],
    }
}

impl FillMethod for Mean {
    fn name(&self) -> &'static str {
        "mean"
    }

    fn fill(&self, take: &Take, gaps: &[Gap], progress: &Progress) -> Result<FillResult, FillError> {
        let [a, b] = &self.parts;
        let (ra, rb) = std::thread::scope(|s| {
            let hb = s.spawn(|| b.1.fill(take, gaps, &Progress { report: &|_| {}, cancel: progress.cancel }));
            let ra = a.1.fill(take, gaps, progress);
            (ra, hb.join().unwrap_or_else(|_| Err(FillError::Failed(format!("{} panicked", b.0)))))
        });
        Ok(average(&ra?, &rb?))
    }

    fn unsuited(&self, take: &Take) -> Option<String> {
        self.parts.iter().find_map(|(name, m)| m.unsuited(take).map(|why| format!("{name}: {why}")))
    }
}

/// `Auto::guard`: the fills not of the default that leave their marker's
/// most rigid partner, filled by the default instead where its fill keeps
/// closer to the partner's distance on average; their choices then say the
/// default, with its expected error.
fn guard(
    candidates: &[&(String, Box<dyn FillMethod>)],
    take: &Take,
    out: &mut FillResult,
    cancel: &AtomicBool,
) -> Result<(), FillError> {
    let default = &candidates[0].0;
    let choice: std::collections::HashMap<Gap, usize> =
        out.choices.iter().enumerate().map(|(i, c)| (c.gap, i)).collect();
    let others: Vec<usize> = (0..out.fills.len())
        .filter(|&i| choice.get(&out.fills[i].gap).is_some_and(|&c| out.choices[c].method != *default))
        .collect();
    let refs: Vec<&crate::fill::GapFill> = others.iter().map(|&i| &out.fills[i]).collect();
    let refilled = crate::fill::pca::refill_straying(take, &refs, |gaps| {
        match run_all(&candidates[..1], None, take, &[gaps.to_vec()], cancel).pop() {
            Some(Ok(r)) => Ok(Some(r)),
            Some(Err(FillError::Cancelled)) => Err(FillError::Cancelled),
            // a default that cannot fill them leaves the fills as they were
            _ => Ok(None),
        }
    })?;
    let mut replaced = (0, 0);
    for (k, f) in refilled.replaced {
        let c = &mut out.choices[choice[&f.gap]];
        c.method = default.clone();
        c.expected_error_cm = c.candidates.iter().find(|x| x.0 == *default).map(|x| x.1);
        replaced = (replaced.0 + 1, replaced.1 + f.gap.len);
        out.fills[others[k]] = f;
    }
    if let Some(r) = refilled.result.filter(|_| replaced.0 > 0) {
        // (what the replaced fills counted as their fallback's stays counted: the default's
        // own fallback samples in them are added, so the share is an upper bound)
        if r.fallback_samples > 0 {
            out.fallback_samples += r.fallback_samples.min(replaced.1);
        }
        out.notes.extend(r.notes);
        out.notes.push(format!(
            "auto: {} of {} gaps whose chosen fill left the marker's most rigid partner (its distance off by \
             more than 6 standard deviations and 15 cm) were filled by the default, {default}, which keeps closer \
             to it",
            replaced.0, refilled.straying
        ));
    }
    Ok(())
}

/// Every candidate `c` on `take` and its own `gaps[c]`, side by side on threads;
/// with `probing`, each candidate's fill for the probes where it has one.
fn run_all(
    candidates: &[&(String, Box<dyn FillMethod>)],
    probing: Option<&Auto>,
    take: &Take,
    gaps: &[Vec<Gap>],
    cancel: &AtomicBool,
) -> Vec<Result<FillResult, FillError>> {
    let run = |c: usize| -> Result<FillResult, FillError> {
        if cancel.load(Ordering::Relaxed) {
            return Err(FillError::Cancelled);
        }
        if gaps[c].is_empty() {
            return Ok(FillResult::default());
        }
        let fill = probing.map_or(candidates[c].1.as_ref(), |a| a.probe_fill(candidates[c]));
        fill.fill(take, &gaps[c], &Progress { report: &|_| {}, cancel })
    };
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..candidates.len()).map(|c| s.spawn(move || run(c))).collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|_| Err(FillError::Failed("a candidate fill panicked".into()))))
            .collect()
    })
}

impl FillMethod for Auto {
    fn name(&self) -> &'static str {
        "auto"
    }

    fn fill(&self, take: &Take, gaps: &[Gap], progress: &Progress) -> Result<FillResult, FillError> {
        // candidates that cannot fill this take at all are left out, and said so
        // (a name may stand for two fills, each for its kind of take: the learned fill on its
        // layout and through a solved skeleton; it is not a candidate only if neither fits)
        let mut unsuited = Vec::new();
        let usable: Vec<&(String, Box<dyn FillMethod>)> = self
            .candidates
            .iter()
            .filter(|(name, m)| match m.unsuited(take) {
                Some(why) => {
                    unsuited.push((name, why));
                    false
                }
                None => true,
            })
            .collect();
        // one note per name: the first fill's reason (the one for the take's kind)
        let mut notes: Vec<String> = Vec::new();
        let mut named: Vec<&String> = usable.iter().map(|(u, _)| u).collect();
        for (name, why) in unsuited {
            if !named.contains(&name) {
                notes.push(format!("auto: {name} is not a candidate here: {why}"));
                named.push(name);
            }
        }
        // and where both fills of a name fit, the first: candidates are told apart by name
        let mut seen = std::collections::HashSet::new();
        let usable: Vec<_> = usable.into_iter().filter(|(name, _)| seen.insert(name.as_str())).collect();
        if usable.is_empty() {
            return Err(FillError::Failed("auto: no candidate method fits this take".into()));
        }
        let mut out = self.choose(&usable, take, gaps, progress)?;
        if self.project_bones {
            crate::fill::bones::project_bones_shared(take, &mut out.fills, crate::fill::bones::SWEEPS, self.share);
        }
        out.notes.extend(self.skipped.iter().cloned().chain(notes));
        Ok(out)
    }
}

impl Auto {
    /// What fills `candidate` (one of `self.candidates`) on the probes.
    fn probe_fill<'a>(&'a self, candidate: &'a (String, Box<dyn FillMethod>)) -> &'a dyn FillMethod {
        let i = self.candidates.iter().position(|c| std::ptr::eq(c, candidate));
        i.and_then(|i| self.probe_fills.get(i)?.as_deref()).unwrap_or(candidate.1.as_ref())
    }

    /// Probe, choose and fill with the `candidates` that fit the take.
    fn choose(
        &self,
        candidates: &[&(String, Box<dyn FillMethod>)],
        take: &Take,
        gaps: &[Gap],
        progress: &Progress,
    ) -> Result<FillResult, FillError> {
        let k = candidates.len();
        let decks = deal(gaps, self.copies);
        let rounds = self.rounds * decks.len();
        let steps = rounds as f32 + 1.0;
        let mut rng = StdRng::seed_from_u64(self.seed);
        // every candidate's errors per gap, over its probes
        let mut tally = vec![Tally::new(k); gaps.len()];
        // where each gap's probes started, for `places`
        let mut starts: Vec<Vec<usize>> = vec![Vec::new(); gaps.len()];
        let cancel = progress.cancel;
        // a bone-projected candidate whose base is a candidate too fills the probes as the
        // base's fill projected, and a mean of two candidates as their fills averaged: the
        // same fills, without running the bases twice
        let find = |base: &str| candidates.iter().position(|(other, _)| other == base);
        let derived: Vec<Option<Derived>> = candidates
            .iter()
            .map(|(name, _)| {
                if let Some((a, b)) = Mean::parts_of(name) {
                    return Some(Derived::Mean(find(a)?, find(b)?));
                }
                if let Some(a) = LearnedSeeds::seed_of(name).filter(|_| self.learned_seeds.is_some()) {
                    return Some(Derived::Seeded(find(a)?));
                }
                Some(Derived::Projected(find(name.strip_suffix("+bones")?)?))
            })
            .collect();
        // where asked, the probes are cut from the take with its interior gaps filled by the
        // default (edge gaps stay missing: their probes extend them, so stay edge gaps)
        let mut prefill_notes = Vec::new();
        let prefilled = if self.prefill {
            let interior: Vec<Gap> = gaps.iter().copied().filter(|g| g.is_interior(take.frames())).collect();
            match run_all(&candidates[..1], None, take, &[interior], cancel).pop() {
                Some(Ok(r)) => {
                    let mut t = take.clone();
                    apply(&mut t, &r);
                    Some(t)
                }
                Some(Err(FillError::Cancelled)) => return Err(FillError::Cancelled),
                Some(Err(e)) => {
                    prefill_notes.push(format!(
                        "auto: {} could not fill the take before probing ({e}); probed with its gaps missing",
                        candidates[0].0
                    ));
                    None
                }
                None => None,
            }
        } else {
            None
        };
        // every round deals the gaps, longest first, over its copies in turn; a copy none of whose
        // gaps could be placed stays so (nothing was hidden, so each was tried on the take itself).
        // Every round's probes are placed first, drawing from the generator in round order, and
        // the rounds are then filled side by side: each round's fills depend on its probe take
        // alone, so they are the same as one round after another (the solve of a marker take,
        // most of the learned path's time there, runs on one thread)
        let mut exhausted = vec![false; decks.len()];
        let mut placed = Vec::new();
        for d in (0..self.rounds).flat_map(|_| 0..decks.len()) {
            if exhausted[d] {
                continue;
            }
            let mut probe = take.clone();
            let probes = place(take, &mut probe, gaps, &decks[d], &mut rng, self.spread);
            if probes.is_empty() {
                exhausted[d] = true;
                continue;
            }
            // the stretches hidden for this round, hidden in the prefilled take instead (a track
            // hidden with a probe keeps its prefilled samples where its own gaps reach into the
            // probe: the masks no longer tell those frames from its gaps elsewhere)
            if let Some(base) = &prefilled {
                let mut t = base.clone();
                hide_probed(&mut t, take, &probe);
                probe = t;
            }
            // the probe take's gaps that hold a probe: what the candidates fill
            let to_fill: Vec<Gap> = find_gaps(&probe)
                .into_iter()
                .filter(|g| probes.iter().any(|p| p.track == g.track && p.start >= g.start && p.start < g.end()))
                .collect();
            let own: Vec<Vec<Gap>> =
                derived.iter().map(|d| if d.is_some() { vec![] } else { to_fill.clone() }).collect();
            placed.push((probe, probes, own));
        }
        progress.check(0.0)?;
        // with `tune`, the learned candidate fine-tuned on the take less every probe: it fills the
        // probes and the real gaps in its place (the other candidates keep their indices)
        let tuned = match &self.tune {
            // (nothing to probe or fill: no fine-tune for nothing)
            Some(tune) if !gaps.is_empty() && candidates.iter().any(|(name, _)| *name == tune.candidate) => {
                let learn_on = without_probes(take, placed.iter().map(|(probe, _, _)| probe));
                // (the fine-tune is most of the time: it reports the first part of the progress)
                let report = |p: f32| (progress.report)(p * TUNE_SHARE);
                match tune.fill.adapt(&learn_on, &Progress { report: &report, cancel }) {
                    Ok(a) => {
                        prefill_notes.push(format!(
                            "auto: {} fine-tuned for {} steps (seed {}, from {}) on the take with its probes hidden, \
                             then probed and filled",
                            tune.candidate, a.steps, tune.fill.seed, a.start
                        ));
                        Some((tune.candidate.clone(), Box::new(a.fill) as Box<dyn FillMethod>))
                    }
                    Err(FillError::Cancelled) => return Err(FillError::Cancelled),
                    Err(e) => {
                        prefill_notes
                            .push(format!("auto: {} not fine-tuned ({e}): probed and filled as it is", tune.candidate));
                        None
                    }
                }
            }
            _ => None,
        };
        let swapped: Vec<&(String, Box<dyn FillMethod>)> = match &tuned {
            Some(t) => candidates.iter().map(|c| if c.0 == t.0 { t } else { *c }).collect(),
            None => candidates.to_vec(),
        };
        let candidates = &swapped[..];
        // and the probes and fill the rest of it
        let base = if tuned.is_some() { TUNE_SHARE } else { 0.0 };
        let rest = |p: f32| (progress.report)(base + p * (1.0 - base));
        let progress = &Progress { report: &rest, cancel };
        // as many rounds at a time as there are threads to run them (each holds its candidates'
        // working memory)
        // a [`LearnedSeeds`] candidate's seeds on each probe take: its seed candidate's probe fill
        // of every gap there, as its seeds on the take are that candidate's fill of every gap
        let seeder = derived.iter().find_map(|d| match d {
            Some(Derived::Seeded(b)) => Some(*b),
            _ => None,
        });
        type Round = (Vec<Result<FillResult, FillError>>, Option<Result<FillResult, FillError>>);
        let mut filled_rounds: Vec<Round> = Vec::with_capacity(placed.len());
        for group in placed.chunks(crate::model::products::threads().max(1)) {
            std::thread::scope(|s| {
                let handles: Vec<_> = group
                    .iter()
                    .map(|(probe, _, own)| {
                        s.spawn(move || {
                            let seeds = seeder.map(|b| {
                                let quiet = Progress { report: &|_| {}, cancel };
                                self.probe_fill(candidates[b]).fill(probe, &find_gaps(probe), &quiet)
                            });
                            (run_all(candidates, Some(self), probe, own, cancel), seeds)
                        })
                    })
                    .collect();
                for h in handles {
                    filled_rounds.push(h.join().unwrap_or_else(|_| {
                        let failed = || Err(FillError::Failed("a candidate fill panicked".into()));
                        ((0..k).map(|_| failed()).collect(), seeder.map(|_| failed()))
                    }));
                }
            });
            progress.check(filled_rounds.len() as f32 / steps)?;
        }
        // (tallied in round order; the progress stands where the filling left it)
        for ((probe, probes, own), (mut results, seeds)) in placed.into_iter().zip(filled_rounds) {
            for (c, d) in derived.iter().enumerate() {
                results[c] = match d {
                    Some(Derived::Seeded(b)) => match (&seeds, &self.learned_seeds) {
                        (Some(Ok(seeds)), Some(with)) => {
                            with.fill(&probe, seeds, &own[*b], &Progress { report: &|_| {}, cancel })
                        }
                        (Some(Err(e)), _) => Err(e.clone()),
                        _ => continue,
                    },
                    Some(Derived::Projected(b)) => results[*b].clone().map(|mut r| {
                        crate::fill::bones::project_bones(&probe, &mut r.fills, crate::fill::bones::SWEEPS);
                        r
                    }),
                    Some(Derived::Mean(a, b)) => match (&results[*a], &results[*b]) {
                        (Ok(x), Ok(y)) => Ok(average(x, y)),
                        (Err(e), _) | (_, Err(e)) => Err(e.clone()),
                    },
                    None => continue,
                };
            }
            for (c, r) in results.into_iter().enumerate() {
                let mut filled = probe.clone();
                // the probes in gaps the default handed whole to its fallback measure that fallback
                if let (true, 0, Ok(r)) = (self.measured_default, c, &r) {
                    for p in &probes {
                        let in_gap = |g: &Gap| g.track == p.track && g.start <= p.start && p.start < g.end();
                        if r.fallback_gaps.iter().any(in_gap) {
                            tally[p.owner].by_fallback += p.len;
                        }
                    }
                }
                match r {
                    Ok(r) => apply(&mut filled, &r),
                    Err(FillError::Cancelled) => return Err(FillError::Cancelled),
                    // a candidate that fails on the probes can still be scored: as unfilled (held) below
                    Err(_) => {}
                }
                for p in &probes {
                    let sq = squared(take, &filled, p);
                    tally[p.owner].sq[c] += sq;
                    tally[p.owner].probe_rmse[c] += (sq / p.len as f64).sqrt();
                }
            }
            for p in &probes {
                tally[p.owner].samples += p.len;
                tally[p.owner].probes += 1;
                if !starts[p.owner].contains(&p.start) {
                    starts[p.owner].push(p.start);
                }
            }
        }
        // choose per track and gap-length class (the gap-length histogram's bins), pooling the
        // probes of a class: one-frame probes alone are too few to tell candidates apart
        let class = |g: &Gap| {
            let bin = crate::domain::gaps::HISTOGRAM_BINS.iter().position(|(lo, hi, _)| g.len >= *lo && g.len <= *hi);
            (g.track, bin.unwrap_or(0), g.is_interior(take.frames()))
        };
        // a gap probed at too few places counts as unprobed: its probes are not pooled either;
        // and so does one whose probes left its track too little of what it is observed in
        let (mut few_places, mut starved) = (0, 0);
        let observed: Vec<usize> = take.tracks.iter().map(|t| t.valid.iter().filter(|v| **v).count()).collect();
        for ((t, st), g) in tally.iter_mut().zip(&starts).zip(gaps) {
            if st.is_empty() {
                continue;
            }
            let observed = observed[g.track];
            if places(st, g.len) < self.places {
                *t = Tally::new(k);
                few_places += 1;
            } else if (observed.saturating_sub(g.len) as f64) < self.leave * observed as f64 {
                *t = Tally::new(k);
                starved += 1;
            }
        }
        let mut pooled: std::collections::HashMap<_, Tally> = Default::default();
        for (i, g) in gaps.iter().enumerate() {
            pooled.entry(class(g)).or_insert_with(|| Tally::new(k)).add(&tally[i]);
        }
        // with length_default, the take's probes of each length class pooled over its tracks
        let length_class = |g: &Gap| {
            let (_, bin, interior) = class(g);
            (bin, interior)
        };
        let mut by_length: std::collections::HashMap<_, Tally> = Default::default();
        if self.length_default {
            for (i, g) in gaps.iter().enumerate() {
                by_length.entry(length_class(g)).or_insert_with(|| Tally::new(k)).add(&tally[i]);
            }
        }
        // the candidate the margin protects: the default (with length_default, the best on the
        // take's probes of gaps that long; with protect, that candidate), or for short gaps linear
        // interpolation
        let short = crate::fill::frames_at(self.short, take.frame_rate);
        let linear = candidates.iter().position(|(name, _)| name == "linear");
        let take_best = |g: &Gap| {
            let errors = by_length.get(&length_class(g))?.rmse();
            (0..k).filter(|&c| errors[c].is_finite()).min_by(|&a, &b| errors[a].total_cmp(&errors[b]))
        };
        // (the default where linear was not scored on the probes: it then protects nothing)
        let protect = self.protect.as_deref().and_then(find);
        let long_kept = |errors: &[f64]| protect.filter(|&c| errors[c].is_finite()).unwrap_or(0);
        let protected = |g: &Gap, errors: &[f64]| match linear {
            Some(l) if g.len <= short && errors[l].is_finite() => l,
            _ if g.len > short => take_best(g).filter(|&c| errors[c].is_finite()).unwrap_or_else(|| long_kept(errors)),
            _ => 0,
        };
        // with measured_default, a class whose default (where it is the protected candidate)
        // handed most of its probe samples to its fallback was not measured for it: it cannot
        // be beaten there
        let unmeasured = |t: &Tally, kept: usize| self.measured_default && kept == 0 && 2 * t.by_fallback > t.samples;
        let pick = |errors: &[f64], kept: usize| {
            let handicap = |c: usize| if c == kept { errors[c] } else { errors[c] * (1.0 + self.margin) };
            (0..k).filter(|&c| errors[c].is_finite()).min_by(|&a, &b| handicap(a).total_cmp(&handicap(b)))
        };
        // with measured_where_placed, the gaps of those classes that the default hands to its
        // fallback on the real take too: there its probes measured what it fills, so they count
        let mut placed_by_fallback = std::collections::HashSet::new();
        if self.measured_default && self.measured_where_placed {
            let suspect: Vec<Gap> = gaps
                .iter()
                .copied()
                .filter(|g| {
                    let t = &pooled[&class(g)];
                    unmeasured(t, protected(g, &t.rmse()))
                })
                .collect();
            if !suspect.is_empty() {
                match run_all(&candidates[..1], None, take, &[suspect], cancel).pop() {
                    Some(Ok(r)) => placed_by_fallback.extend(r.fallback_gaps),
                    Some(Err(FillError::Cancelled)) => return Err(FillError::Cancelled),
                    // a default that fails there fills none of them: they are chosen from their probes
                    Some(Err(_)) | None => placed_by_fallback.extend(gaps.iter().copied()),
                }
            }
        }
        // then fill each candidate's gaps on the real take
        let calibration = self.calibration.map(|c| c.for_take(take));
        let mut choices = Vec::with_capacity(gaps.len());
        let mut by_fallback = 0;
        let mut assigned = vec![Vec::new(); k];
        for g in gaps {
            let key = class(g);
            let errors = pooled[&key].rmse();
            let kept = protected(g, &errors);
            let best = if unmeasured(&pooled[&key], kept) && !placed_by_fallback.contains(g) {
                by_fallback += 1;
                None
            } else {
                pick(&errors, kept)
            };
            // a class of gaps none of which could be probed on its track gets the default, with
            // no expected error: none was measured for it (the rule; borrowing the other
            // tracks' choice handed such gaps to linear on dense marker takes, 5 x seeded PCA)
            let c = best.unwrap_or(0);
            assigned[c].push(*g);
            // chosen on the pooled RMSE; reported as what one such gap can expect
            let typical: Vec<f64> =
                pooled[&key].typical().into_iter().map(|e| calibration.map_or(e, |c| c.expected(e))).collect();
            choices.push(GapChoice {
                gap: *g,
                method: candidates[c].0.clone(),
                expected_error_cm: best.map(|b| typical[b]),
                candidates: (0..k)
                    .filter(|&c| errors[c].is_finite())
                    .map(|c| (candidates[c].0.clone(), typical[c]))
                    .collect(),
            });
        }
        progress.check(rounds as f32 / steps)?;
        let finals = run_all(candidates, None, take, &assigned, cancel);
        let mut out = FillResult { choices, notes: prefill_notes, ..Default::default() };
        for (c, r) in finals.into_iter().enumerate() {
            match r {
                Ok(r) => {
                    out.fallback_samples += r.fallback_samples;
                    out.notes.extend(r.notes);
                    out.fills.extend(r.fills);
                }
                Err(FillError::Cancelled) => return Err(FillError::Cancelled),
                Err(e) if !assigned[c].is_empty() => {
                    // the default fills what its choice could not; what the default could not,
                    // the next candidate (seeded PCA where the learned fill is the default)
                    let to = if c == 0 && candidates.len() > 1 { 1 } else { 0 };
                    out.notes
                        .push(format!("auto: {} failed ({e}); its gaps went to {}", candidates[c].0, candidates[to].0));
                    let r = fill_quiet(candidates[to].1.as_ref(), take, &assigned[c])?;
                    out.fills.extend(r.fills);
                    for ch in out.choices.iter_mut().filter(|ch| assigned[c].contains(&ch.gap)) {
                        ch.method = candidates[to].0.clone();
                        ch.expected_error_cm = ch.candidates.iter().find(|x| x.0 == ch.method).map(|x| x.1);
                    }
                }
                Err(_) => {}
            }
        }
        if self.guard {
            guard(candidates, take, &mut out, cancel)?;
        }
        // in the take's gap order, whichever candidate filled each (the records a file keeps follow it)
        out.fills.sort_by_key(|f| (f.gap.track, f.gap.start));
        let default = &candidates[0].0;
        let unprobed = out.choices.iter().filter(|c| c.expected_error_cm.is_none()).count().saturating_sub(by_fallback);
        if unprobed > 0 {
            let mut why =
                "no stretch of their length to probe (longer than every observed stretch of their track)".to_string();
            if few_places > 0 {
                why += &format!(", or their probes at fewer than {} places clear of one another", self.places);
            }
            if starved > 0 {
                why += &format!(
                    ", or probes that would leave their track less than {} of the frames it is observed in",
                    self.leave
                );
            }
            out.notes
                .push(format!("auto: {unprobed} gaps had {why}: filled by the default, {default}; no expected error"));
        }
        if by_fallback > 0 {
            out.notes.push(format!(
                "auto: {by_fallback} gaps had probes that the default, {default}, handed to its fallback, so they \
                 measured the fallback: filled by the default; no expected error"
            ));
        }
        progress.check(1.0)?;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::{Provenance, Track};
    use glam::DVec3;

    fn wave(frames: usize) -> Take {
        let mut tracks = Vec::new();
        for i in 0..4 {
            let mut t = Track::new(format!("m{i}"), frames);
            for f in 0..frames {
                let x = f as f64 / 30.0;
                t.positions[f] = DVec3::new(100.0 * (x + i as f64).sin(), 50.0 * x, i as f64 * 100.0);
                t.valid[f] = true;
            }
            tracks.push(t);
        }
        Take { frame_rate: 120.0, tracks, skeleton: None, provenance: Provenance::built("wave") }
    }

    /// `wave(frames)` with `frames` of `track` missing.
    fn wave_missing(frames: usize, track: usize, missing: std::ops::Range<usize>) -> Take {
        let mut take = wave(frames);
        take.tracks[track].valid[missing].fill(false);
        take
    }

    fn auto() -> Auto {
        Auto {
            candidates: vec![
                ("linear".into(), Box::new(crate::fill::interp::Linear)),
                ("spline".into(), Box::new(crate::fill::interp::Spline::default())),
            ],
            probe_fills: vec![],
            rounds: 2,
            margin: 0.0,
            prefill: false,
            project_bones: false,
            share: crate::fill::bones::Share::Even,
            spread: false,
            copies: 1,
            short: 0,
            places: 1,
            leave: 0.0,
            length_default: false,
            protect: None,
            measured_default: false,
            measured_where_placed: false,
            guard: false,
            calibration: None,
            tune: None,
            learned_seeds: None,
            seed: 1,
            skipped: vec![],
        }
    }

    /// What the learned candidate is fine-tuned on with `tune`: the take
    /// less its gaps and every round's probes, and nothing else.
    #[test]
    fn the_fine_tune_sees_neither_the_gaps_nor_any_probe() {
        let take = wave_missing(100, 1, 40..50);
        let mut a = take.clone();
        a.tracks[0].valid[10..20].fill(false);
        let mut b = take.clone();
        b.tracks[1].valid[70..80].fill(false);
        b.tracks[0].valid[15..25].fill(false);
        let t = without_probes(&take, [&a, &b].into_iter());
        let missing = |k: usize| (0..100).filter(|&f| !t.tracks[k].valid[f]).collect::<Vec<_>>();
        assert_eq!(missing(0), (10..25).collect::<Vec<_>>());
        assert_eq!(missing(1), (40..50).chain(70..80).collect::<Vec<_>>());
        assert!(missing(2).is_empty() && missing(3).is_empty());
        assert_eq!(t.tracks[0].positions, take.tracks[0].positions);
    }

    /// (gap length, method chosen) per gap.
    fn chosen(a: &Auto, take: &Take, gaps: &[Gap]) -> Vec<(usize, String)> {
        let r = fill_quiet(a, take, gaps).unwrap();
        r.choices.iter().map(|c| (c.gap.len, c.method.clone())).collect()
    }

    #[test]
    fn overlapping_probes_count_as_one_place() {
        assert_eq!(places(&[430, 429], 171), 1);
        assert_eq!(places(&[275, 231, 269, 230], 110), 1);
        assert_eq!(places(&[100, 300, 150], 100), 2);
        assert_eq!(places(&[300, 100], 100), 2);
        assert_eq!(places(&[0, 10, 20], 10), 3);
        assert_eq!(places(&[], 10), 0);
    }

    /// A take with a 40-frame and a 4-frame gap on one track, and `auto()` with spline first (the
    /// default), linear second, and a margin no fill can beat.
    fn long_and_short_gap() -> (Take, Vec<Gap>, Auto) {
        let mut take = wave_missing(600, 1, 200..240);
        take.tracks[1].valid[400..404].fill(false);
        let gaps = find_gaps(&take);
        let mut a = auto();
        a.candidates.reverse();
        a.margin = 1e9;
        (take, gaps, a)
    }

    #[test]
    fn short_gaps_protect_linear_interpolation_rather_than_the_default() {
        // the default fills a long gap, and linear a short one only when short gaps protect it
        let (mut take, gaps, mut a) = long_and_short_gap();
        let chosen = |a: &Auto, take: &Take| chosen(a, take, &gaps);
        assert_eq!(chosen(&a, &take), [(40, "spline".to_string()), (4, "spline".to_string())]);
        a.short = 16;
        assert_eq!(chosen(&a, &take), [(40, "spline".to_string()), (4, "linear".to_string())]);
        // the threshold is in frames at 120 Hz: at 60 Hz, short=6 is 3 frames, and the 4-frame gap
        // is not short
        take.frame_rate = 60.0;
        a.short = 6;
        assert_eq!(chosen(&a, &take), [(40, "spline".to_string()), (4, "spline".to_string())]);
        a.short = 8;
        assert_eq!(chosen(&a, &take), [(40, "spline".to_string()), (4, "linear".to_string())]);
    }

    /// A candidate that fits no take (as a learned fill on another layout).
    struct Unsuited;

    impl FillMethod for Unsuited {
        fn name(&self) -> &'static str {
            "unsuited"
        }
        fn fill(&self, _: &Take, _: &[Gap], _: &Progress) -> Result<FillResult, FillError> {
            unreachable!("auto leaves a candidate that fits no take out")
        }
        fn unsuited(&self, _: &Take) -> Option<String> {
            Some("fits no take".into())
        }
    }

    #[test]
    fn protect_keeps_its_candidate_on_long_gaps_and_the_default_on_short_ones() {
        // between spline and linear, a candidate that fits no take (so the candidates that fit
        // are not the list) and one that fails
        let (take, gaps, mut a) = long_and_short_gap();
        a.candidates.insert(1, ("unsuited".into(), Box::new(Unsuited)));
        a.candidates.insert(2, ("failing".into(), Box::new(Failing)));
        let chosen = |a: &Auto| chosen(a, &take, &gaps);
        let both = |m: &str| [(40, m.to_string()), (4, m.to_string())];
        assert_eq!(chosen(&a), both("spline"));
        // linear protected: it fills every gap longer than short= (0: both)
        a.protect = Some("linear".into());
        assert_eq!(chosen(&a), both("linear"));
        // a protected candidate that was not scored (failed on every probe), or is not one here,
        // protects nothing: the default is protected
        for name in ["failing", "unsuited", "pca"] {
            a.protect = Some(name.into());
            assert_eq!(chosen(&a), both("spline"), "{name}");
        }
        // with short=16 the 4-frame gap protects linear whatever is protected
        a.short = 16;
        a.protect = Some("spline".into());
        a.candidates.swap(0, 3);
        assert_eq!(chosen(&a), [(40, "spline".to_string()), (4, "linear".to_string())]);
    }

    #[test]
    fn lengthdefault_protects_the_fill_the_takes_probes_favour_for_gaps_that_long() {
        // linear first (the default), spline second, and a margin no track's probes can beat:
        // the default fills both gaps, unless the take's probes of gaps that long protect the spline
        let mut take = wave_missing(600, 1, 200..220);
        take.tracks[2].valid[300..320].fill(false);
        let gaps = find_gaps(&take);
        let mut a = auto();
        a.margin = 1e9;
        let (linear, spline) = ("linear".to_string(), "spline".to_string());
        assert_eq!(chosen(&a, &take, &gaps), [(20, linear.clone()), (20, linear)]);
        a.length_default = true;
        let both = [(20, spline.clone()), (20, spline)];
        assert_eq!(chosen(&a, &take, &gaps), both, "the spline is better over 20 frames of this curve");
    }

    /// Linear interpolation that says it handed every gap to its fallback but one starting at `.0`, if any.
    struct FallsBack(Option<usize>);

    impl FillMethod for FallsBack {
        fn name(&self) -> &'static str {
            "falls-back"
        }
        fn fill(&self, take: &Take, gaps: &[Gap], progress: &Progress) -> Result<FillResult, FillError> {
            let mut r = crate::fill::interp::Linear.fill(take, gaps, progress)?;
            r.fallback_gaps = gaps.iter().copied().filter(|g| Some(g.start) != self.0).collect();
            Ok(r)
        }
    }

    /// The natural spline (or with `.1`, linear interpolation), `.2` mm off
    /// in x on a gap starting at `.0`, if any.
    struct OffAt(Option<usize>, bool, f64);

    impl FillMethod for OffAt {
        fn name(&self) -> &'static str {
            "off-at"
        }
        fn fill(&self, take: &Take, gaps: &[Gap], progress: &Progress) -> Result<FillResult, FillError> {
            let mut r = match self.1 {
                true => crate::fill::interp::Linear.fill(take, gaps, progress)?,
                false => crate::fill::interp::Spline::default().fill(take, gaps, progress)?,
            };
            for f in r.fills.iter_mut().filter(|f| Some(f.gap.start) == self.0) {
                f.positions.iter_mut().for_each(|p| p.x += self.2);
            }
            Ok(r)
        }
    }

    #[test]
    fn guard_gives_the_default_a_chosen_fill_that_leaves_the_markers_rigid_partner() {
        // two gaps, on tracks 1 and 2; the spline wins both on the probes (it is off only on real gaps)
        let mut take = wave_missing(600, 1, 200..220);
        take.tracks[2].valid[300..320].fill(false);
        let gaps = find_gaps(&take);
        let linear = fill_quiet(&crate::fill::interp::Linear, &take, &gaps).unwrap();
        let spline = fill_quiet(&crate::fill::interp::Spline::default(), &take, &gaps).unwrap();
        let run = |off: Option<usize>, mm: f64, default_off: f64, guard: bool| {
            let mut a = auto();
            a.candidates[0] = ("linear".into(), Box::new(OffAt(off, true, default_off)));
            a.candidates[1] = ("spline-off".into(), Box::new(OffAt(off, false, mm)));
            a.guard = guard;
            fill_quiet(&a, &take, &gaps).unwrap()
        };
        let methods = |r: &FillResult| r.choices.iter().map(|c| c.method.clone()).collect::<Vec<_>>();
        let both_spline = ["spline-off", "spline-off"];
        assert_eq!(methods(&run(Some(200), 1000.0, 0.0, false)), both_spline);
        // a metre off on the first gap: it goes to the default, with the default's fill and expected error
        let r = run(Some(200), 1000.0, 0.0, true);
        assert_eq!(methods(&r), ["linear", "spline-off"]);
        assert_eq!((&r.fills[0], &r.fills[1]), (&linear.fills[0], &spline.fills[1]));
        let lin = r.choices[0].candidates.iter().find(|c| c.0 == "linear").unwrap().1;
        assert_eq!(r.choices[0].expected_error_cm, Some(lin));
        assert!(r.notes.iter().any(|n| n.contains("most rigid partner")), "{:?}", r.notes);
        // within the 15 cm allowed, or nowhere off, or the default further off: the fill stays
        for (off, mm, default_off) in [(Some(200), 100.0, 0.0), (None, 0.0, 0.0), (Some(200), 1000.0, 2000.0)] {
            let r = run(off, mm, default_off, true);
            assert_eq!(methods(&r), both_spline, "{mm} mm off, the default {default_off} mm");
        }
    }

    #[test]
    fn measured_keeps_the_default_where_its_probes_measured_its_fallback() {
        // the default hands every probe to its fallback; the spline beats it there
        let take = wave_missing(600, 1, 200..220);
        let gaps = find_gaps(&take);
        let mut a = auto();
        a.candidates[0] = ("all-to-fallback".into(), Box::new(FallsBack(None)));
        assert_eq!(chosen(&a, &take, &gaps), [(20, "spline".to_string())]);
        a.measured_default = true;
        let r = fill_quiet(&a, &take, &gaps).unwrap();
        assert_eq!(r.choices[0].method, "all-to-fallback", "the default");
        assert_eq!(r.choices[0].expected_error_cm, None, "its probes measured the fallback: no expected error");
        assert!(r.notes.iter().any(|n| n.contains("handed to its fallback")), "{:?}", r.notes);
    }

    #[test]
    fn placed_keeps_the_default_only_where_it_places_the_real_gap_itself() {
        let take = wave_missing(600, 1, 200..220);
        let gaps = find_gaps(&take);
        let mut a = auto();
        a.measured_default = true;
        a.measured_where_placed = true;
        // it hands the real gap to its fallback too: the probes measured what it fills, so they count
        a.candidates[0] = ("all-to-fallback".into(), Box::new(FallsBack(None)));
        let r = fill_quiet(&a, &take, &gaps).unwrap();
        assert_eq!(r.choices[0].method, "spline", "chosen from its probes");
        assert!(r.choices[0].expected_error_cm.is_some());
        // it places the real gap itself (only the probes went to its fallback): the default, no expected error
        a.candidates[0] = ("places-only".into(), Box::new(FallsBack(Some(200))));
        let r = fill_quiet(&a, &take, &gaps).unwrap();
        assert_eq!(r.choices[0].method, "places-only", "the default");
        assert_eq!(r.choices[0].expected_error_cm, None);
        // and without placed, measured keeps the default in both cases
        a.measured_where_placed = false;
        a.candidates[0] = ("all-to-fallback".into(), Box::new(FallsBack(None)));
        assert_eq!(fill_quiet(&a, &take, &gaps).unwrap().choices[0].method, "all-to-fallback");
    }

    #[test]
    fn picks_the_better_fill_per_gap_and_reports_its_probe_error() {
        // a curve: the spline beats the straight line over 20 frames
        let take = wave_missing(600, 1, 200..220);
        let gaps = find_gaps(&take);
        let r = fill_quiet(&auto(), &take, &gaps).unwrap();
        assert_eq!(r.choices.len(), 1);
        let ch = &r.choices[0];
        assert_eq!(ch.method, "spline", "{ch:?}");
        let e = ch.expected_error_cm.unwrap();
        let lin = ch.candidates.iter().find(|c| c.0 == "linear").unwrap().1;
        assert!(e < lin, "{e} against linear's {lin}");
        assert_eq!(r.fills.len(), 1);
    }

    #[test]
    fn the_calibration_maps_every_reported_error_and_not_the_choice_or_the_fill() {
        let take = wave_missing(600, 1, 200..220);
        let gaps = find_gaps(&take);
        let raw = fill_quiet(&auto(), &take, &gaps).unwrap();
        let cal = Calibration { scale: 0.5, power: 0.9 };
        // a marker take (its bones unknown): the marker-take map
        assert!(crate::fill::bones::bone_parents(&take).is_none());
        let both = Calibrations { skeleton: Calibration { scale: 2.0, power: 1.0 }, markers: cal };
        let calibrated = fill_quiet(&Auto { calibration: Some(both), ..auto() }, &take, &gaps).unwrap();
        let (r, c) = (&raw.choices[0], &calibrated.choices[0]);
        assert_eq!(r.method, c.method);
        assert_eq!(c.expected_error_cm, r.expected_error_cm.map(|e| cal.expected(e)));
        assert_eq!(r.candidates.len(), c.candidates.len());
        for (a, b) in r.candidates.iter().zip(&c.candidates) {
            assert_eq!((&b.0, b.1), (&a.0, cal.expected(a.1)));
            assert!(b.1 < a.1, "{b:?} against {a:?}: 0.5 e^0.9 < e for e > 0.001 cm");
        }
        assert_eq!(raw.fills.len(), calibrated.fills.len());
        for (a, b) in raw.fills.iter().zip(&calibrated.fills) {
            assert_eq!((a.gap, &a.positions), (b.gap, &b.positions));
        }
        // a take whose bones are known (a skeleton): the skeleton-take map
        let mut cmu = crate::io::read_take(&crate::samples::cmu_amc(), &Default::default()).unwrap();
        cmu.tracks[3].valid[100..130].fill(false);
        let gaps = find_gaps(&cmu);
        let raw = fill_quiet(&auto(), &cmu, &gaps).unwrap();
        let calibrated = fill_quiet(&Auto { calibration: Some(both), ..auto() }, &cmu, &gaps).unwrap();
        let (r, c) = (&raw.choices[0], &calibrated.choices[0]);
        assert_eq!(c.expected_error_cm, r.expected_error_cm.map(|e| 2.0 * e));
        assert!(r.expected_error_cm.is_some());
    }

    #[test]
    fn a_gap_longer_than_every_observed_stretch_has_no_expected_error() {
        // 80 of 100 frames missing: no observed stretch of 80 frames remains
        let take = wave_missing(100, 2, 10..90);
        let gaps = find_gaps(&take);
        let r = fill_quiet(&auto(), &take, &gaps).unwrap();
        assert_eq!(r.choices[0].expected_error_cm, None);
        assert_eq!(r.choices[0].method, "linear", "the default");
        assert!(r.notes.iter().any(|n| n.contains("no stretch")), "{:?}", r.notes);
        assert_eq!(r.fills.len(), 1, "still filled");
    }

    #[test]
    fn an_unprobed_gap_gets_the_default_not_another_tracks_choice() {
        // track 1's 20-frame gap can be probed, and the spline wins there; track 2's 25-frame
        // gap (the same length class) cannot: its track is never seen for 27 frames running
        let mut take = wave_missing(100, 1, 40..60);
        take.tracks[2].valid[10..35].fill(false);
        take.tracks[2].valid[38..90].fill(false);
        let gaps = find_gaps(&take);
        let r = fill_quiet(&auto(), &take, &gaps).unwrap();
        let on = |track: usize, start: usize| r.choices.iter().find(|c| c.gap.track == track && c.gap.start == start);
        let probed = on(1, 40).unwrap();
        assert_eq!((probed.method.as_str(), probed.expected_error_cm.is_some()), ("spline", true), "{probed:?}");
        let unprobed = on(2, 10).unwrap();
        assert_eq!(unprobed.method, "linear", "the default: {unprobed:?}");
        assert_eq!(unprobed.expected_error_cm, None);
    }

    #[test]
    fn a_gap_whose_probes_would_starve_its_track_gets_the_default_with_leave() {
        // a 70-frame gap on a track observed in 130 frames: a probe leaves it 60 (0.46 of them)
        let take = wave_missing(200, 1, 120..190);
        let gaps = find_gaps(&take);
        let probed = fill_quiet(&auto(), &take, &gaps).unwrap();
        assert_eq!(probed.choices[0].method, "spline", "probed as before: {:?}", probed.choices[0]);
        assert!(probed.choices[0].expected_error_cm.is_some());
        let mut a = auto();
        a.leave = 0.5;
        let r = fill_quiet(&a, &take, &gaps).unwrap();
        assert_eq!((r.choices[0].method.as_str(), r.choices[0].expected_error_cm), ("linear", None), "the default");
        assert!(r.notes.iter().any(|n| n.contains("less than 0.5 of the frames")), "{:?}", r.notes);
        // a share it keeps (0.46 of them, above 0.4) leaves the choice to the probes
        a.leave = 0.4;
        assert_eq!(fill_quiet(&a, &take, &gaps).unwrap().choices[0].method, "spline");
    }

    /// A default that cannot fill (a fill that fails on every call).
    struct Failing;
    impl FillMethod for Failing {
        fn name(&self) -> &'static str {
            "failing"
        }
        fn fill(&self, _: &Take, _: &[Gap], _: &Progress) -> Result<FillResult, FillError> {
            Err(FillError::Failed("no".into()))
        }
    }

    #[test]
    fn a_default_that_cannot_prefill_leaves_the_probes_bare_and_says_so() {
        let take = wave_missing(600, 1, 200..220);
        let mut a = auto();
        a.candidates.insert(0, ("failing".into(), Box::new(Failing)));
        a.prefill = true;
        let r = fill_quiet(&a, &take, &find_gaps(&take)).unwrap();
        assert!(r.notes.iter().any(|n| n.contains("could not fill the take before probing")), "{:?}", r.notes);
        // the failing default scores as unfilled on the probes, so another candidate fills the gap
        assert_ne!(r.choices[0].method, "failing");
        assert_eq!(r.fills.len(), 1);
    }

    #[test]
    fn a_default_that_fails_hands_its_gaps_to_the_next_candidate() {
        // a gap with nothing to probe goes to the default, which fails: the next candidate fills it
        let take = wave_missing(100, 2, 10..90);
        let mut a = auto();
        a.candidates.insert(0, ("failing".into(), Box::new(Failing)));
        let r = fill_quiet(&a, &take, &find_gaps(&take)).unwrap();
        assert_eq!(r.choices[0].method, "linear", "{:?}", r.choices);
        assert!(r.notes.iter().any(|n| n.contains("failing failed") && n.contains("went to linear")), "{:?}", r.notes);
        assert_eq!(r.fills.len(), 1, "still filled");
    }

    #[test]
    fn a_mean_candidate_is_the_average_of_its_parts_on_the_probes_and_on_the_take() {
        let take = wave_missing(600, 1, 200..240);
        let gaps = find_gaps(&take);
        let mut a = auto();
        let parts = [
            ("linear".to_string(), Box::new(crate::fill::interp::Linear) as Box<dyn FillMethod>),
            ("spline".to_string(), Box::new(crate::fill::interp::Spline::default()) as Box<dyn FillMethod>),
        ];
        // the mean is the default, and no margin lets the others beat it: it fills
        a.candidates.insert(0, (Mean::name_of("linear", "spline"), Box::new(Mean { parts })));
        a.margin = f64::INFINITY;
        let r = fill_quiet(&a, &take, &gaps).unwrap();
        let ch = &r.choices[0];
        assert_eq!(ch.method, "mean(linear,spline)");
        let lin = fill_quiet(&crate::fill::interp::Linear, &take, &gaps).unwrap();
        let spl = fill_quiet(&crate::fill::interp::Spline::default(), &take, &gaps).unwrap();
        let expected: Vec<DVec3> =
            lin.fills[0].positions.iter().zip(&spl.fills[0].positions).map(|(p, q)| (*p + *q) * 0.5).collect();
        assert_eq!(r.fills[0].positions, expected);
        assert_ne!(expected, lin.fills[0].positions);
        // on the probes it scores as its parts' fills averaged: no worse than their mean error
        // (Minkowski), which a mean of other fills would not promise
        let score = |name: &str| ch.candidates.iter().find(|c| c.0 == name).unwrap().1;
        let m = score("mean(linear,spline)");
        assert!(m <= (score("linear") + score("spline")) / 2.0 + 1e-9, "{:?}", ch.candidates);
    }

    /// The bundled CMU walk with `ltibia` and `lfoot` missing over overlapping frames.
    fn walk_with_a_leg_missing() -> Take {
        let mut take = crate::io::read_take(&crate::samples::cmu_amc(), &Default::default()).unwrap();
        for (name, range) in [("ltibia", 100..170), ("lfoot", 140..200)] {
            let i = take.track_index(name).unwrap();
            take.tracks[i].valid[range].fill(false);
        }
        take
    }

    /// A fill that knows the truth (`take` before its samples were hidden).
    struct Truth(Take);
    impl FillMethod for Truth {
        fn name(&self) -> &'static str {
            "truth"
        }
        fn fill(&self, _: &Take, gaps: &[Gap], _: &Progress) -> Result<FillResult, FillError> {
            let fills = gaps
                .iter()
                .map(|g| crate::fill::GapFill {
                    gap: *g,
                    positions: self.0.tracks[g.track].positions[g.start..g.end()].to_vec(),
                })
                .collect();
            Ok(FillResult { fills, ..Default::default() })
        }
    }

    fn seeds_pca(share: f64) -> SeedsPca {
        let pca = crate::fill::pca::Pca { seed_observed: share, ..crate::fill::pca::Pca::seeded() };
        SeedsPca { pca, share: crate::fill::bones::Share::ByDistance }
    }

    #[test]
    fn learned_seeds_seeded_by_straight_lines_are_projected_seeded_pca_on_the_take_and_on_the_probes() {
        let take = walk_with_a_leg_missing();
        let gaps = find_gaps(&take);
        let projected = || crate::fill::bones::BoneProjected {
            inner: Box::new(crate::fill::pca::Pca::seeded()),
            sweeps: crate::fill::bones::SWEEPS,
            share: crate::fill::bones::Share::ByDistance,
        };
        let by_lines = LearnedSeeds {
            seed: ("linear".into(), Box::new(crate::fill::interp::Linear)),
            with: seeds_pca(0.5),
            on_markers: false,
        };
        let (r, p) = (fill_quiet(&by_lines, &take, &gaps).unwrap(), fill_quiet(&projected(), &take, &gaps).unwrap());
        assert_eq!(r.fills.len(), 2);
        assert_eq!(r.fills, p.fills);
        // on the probes it is made from the linear candidate's fills of them, not run itself (its
        // own seed fails here): the same scores as projected seeded PCA
        let mut a = auto();
        let failing =
            LearnedSeeds { seed: ("linear".into(), Box::new(Failing)), with: seeds_pca(0.5), on_markers: false };
        a.candidates = vec![
            ("linear".into(), Box::new(crate::fill::interp::Linear)),
            ("pca-seeded+bones".into(), Box::new(projected())),
            (LearnedSeeds::name_of("linear", false), Box::new(failing)),
        ];
        a.learned_seeds = Some(seeds_pca(0.5));
        let r = fill_quiet(&a, &take, &gaps).unwrap();
        assert!(!r.choices.is_empty());
        for ch in &r.choices {
            let score = |name: &str| ch.candidates.iter().find(|c| c.0 == name).unwrap().1;
            assert_eq!(score("pca-seeded(linear)+bones"), score("pca-seeded+bones"), "{:?}", ch.candidates);
        }
    }

    #[test]
    fn better_seeds_make_a_better_fill_and_never_move_what_was_seen() {
        let truth = crate::io::read_take(&crate::samples::cmu_amc(), &Default::default()).unwrap();
        let take = walk_with_a_leg_missing();
        let gaps = find_gaps(&take);
        let rmse = |r: &FillResult| {
            let (mut sq, mut n) = (0.0, 0.0);
            for f in &r.fills {
                for (k, p) in f.positions.iter().enumerate() {
                    sq += p.distance_squared(truth.tracks[f.gap.track].positions[f.gap.start + k]);
                    n += 1.0;
                }
            }
            (sq / n).sqrt()
        };
        for share in [0.5, 0.0] {
            let lines = LearnedSeeds {
                seed: ("linear".into(), Box::new(crate::fill::interp::Linear)),
                with: seeds_pca(share),
                on_markers: false,
            };
            let known = LearnedSeeds {
                seed: ("truth".into(), Box::new(Truth(truth.clone()))),
                with: seeds_pca(share),
                on_markers: false,
            };
            let (l, k) = (fill_quiet(&lines, &take, &gaps).unwrap(), fill_quiet(&known, &take, &gaps).unwrap());
            assert!(rmse(&k) < 0.8 * rmse(&l), "seedshare {share}: {} against {} mm", rmse(&k), rmse(&l));
            // only the gaps are filled
            assert_eq!(k.fills.iter().map(|f| f.gap).collect::<Vec<_>>(), gaps);
        }
        // seeds offered for samples the take has observed change nothing: those samples stay
        let seen = (0..take.tracks.len()).filter(|&t| take.tracks[t].valid.iter().all(|v| *v));
        let offered = FillResult {
            fills: seen
                .map(|track| crate::fill::GapFill {
                    gap: Gap { track, start: 0, len: take.frames() },
                    // (not a constant shift, which PCA's centring would take off again)
                    positions: (take.tracks[track].positions.iter().enumerate())
                        .map(|(f, p)| *p + DVec3::splat(500.0 * (f as f64 * 0.1).sin()))
                        .collect(),
                })
                .collect(),
            ..Default::default()
        };
        let pca = seeds_pca(0.5).pca;
        let cancel = AtomicBool::new(false);
        let quiet = Progress { report: &|_| {}, cancel: &cancel };
        let none = pca.fill_seeded_by(&take, &FillResult::default(), &gaps, &quiet).unwrap();
        assert_eq!(pca.fill_seeded_by(&take, &offered, &gaps, &quiet).unwrap().fills, none.fills);
    }

    #[test]
    fn copies_deal_the_gaps_longest_first_each_once() {
        let gap = |track, len| Gap { track, start: 10, len };
        let gaps = [gap(0, 5), gap(1, 50), gap(2, 20), gap(3, 50), gap(0, 1)];
        assert_eq!(deal(&gaps, 1), vec![vec![1, 3, 2, 0, 4]]);
        assert_eq!(deal(&gaps, 2), vec![vec![1, 2, 4], vec![3, 0]]);
        assert_eq!(deal(&gaps[..1], 3), vec![vec![0]], "no empty copies");
        assert_eq!(deal(&[], 2), vec![Vec::<usize>::new()]);
    }

    #[test]
    fn with_two_copies_every_gap_is_still_probed() {
        let mut take = wave_missing(600, 1, 200..220);
        take.tracks[2].valid[300..330].fill(false);
        take.tracks[3].valid[100..102].fill(false);
        let gaps = find_gaps(&take);
        let mut a = auto();
        a.copies = 2;
        let r = fill_quiet(&a, &take, &gaps).unwrap();
        assert_eq!(r.fills.len(), 3);
        assert!(r.choices.iter().all(|c| c.expected_error_cm.is_some()), "{:?}", r.choices);
        // in other places than with one copy: the probes differ, so do their errors
        a.copies = 1;
        let one = fill_quiet(&a, &take, &gaps).unwrap();
        let errors = |r: &FillResult| r.choices.iter().map(|c| c.candidates.clone()).collect::<Vec<_>>();
        assert_ne!(errors(&one), errors(&r));
    }

    #[test]
    fn edge_gaps_are_probed_as_edge_gaps() {
        let take = wave_missing(600, 0, 0..15);
        let gaps = find_gaps(&take);
        let r = fill_quiet(&auto(), &take, &gaps).unwrap();
        // linear holds at an edge; it is scored on its extension, so the error is a real one
        assert!(r.choices[0].expected_error_cm.is_some_and(|e| e > 0.0), "{:?}", r.choices);
    }
}
