//! The fill methods by name: the one list that the CLI, the editor's menu,
//! `eval` and the docs read. It sits above [`crate::fill`] (the classical
//! fills) and [`crate::model`] (the learned ones), which know nothing of
//! each other's names.
//!
//! A method name is parsed once into a [`MethodSpec`]:
//! `BASE[:OPTION+OPTION…]` or `BASE+OPTION…`, e.g. `pca-seeded`,
//! `pca-seeded+bones`, `pca:short=8+continuity`, `rgn-tpr:short=3+mirror`,
//! `rgn-tpr@DIR:pca=0.5` (a model folder from `gapless train`),
//! `adapt-to-take:30` (seconds). Every method takes `bones` (the filled
//! samples moved to the take's bone lengths afterwards; with `noweighted`
//! a bone filled at both ends is corrected half each rather than by their
//! distances to what was seen: docs/bones_weighted_notes.md); a method's own
//! options are listed in its [`MethodInfo`]. An option a method does not
//! take, or a bad value, is an error that names it.

pub mod auto;

use crate::fill::{self, FillMethod};
use crate::model;
use std::fmt;
use std::path::PathBuf;

/// A method name that does not parse, an option it does not take, or a
/// method that cannot be built (a learned fill's weights): the name as
/// given, and a message that names it and the option.
#[derive(Debug, Clone, PartialEq)]
pub struct MethodError {
    pub method: String,
    pub msg: String,
}

impl MethodError {
    fn new(method: &str, msg: impl Into<String>) -> MethodError {
        MethodError { method: method.to_string(), msg: msg.into() }
    }
}

impl fmt::Display for MethodError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.msg)
    }
}

impl std::error::Error for MethodError {}

/// One option a method takes.
#[derive(Debug, Clone, Copy)]
pub struct OptionDoc {
    /// As written in a method name: `short=N`, `mirror`, …
    pub syntax: &'static str,
    pub what: &'static str,
}

/// What a method builder gets besides the options.
#[derive(Debug, Clone, Copy, Default)]
pub struct BuildContext {
    /// Boundary-smoothing window of the learned fills (native frames); None
    /// for each method's default.
    pub smooth: Option<usize>,
    /// A learned fill only where its layout fits, never through a marker
    /// take's solved skeleton (`auto`'s candidate).
    pub layout_only: bool,
}

type Builder = fn(&mut Options, &BuildContext, Option<&std::path::Path>) -> Result<Box<dyn FillMethod>, String>;

/// A registered method: its name, what it does, its options and how it is built.
#[derive(Debug, Clone)]
pub struct MethodInfo {
    pub name: &'static str,
    /// One sentence, for `--help`, the editor's tooltip and the docs.
    pub summary: &'static str,
    pub options: &'static [OptionDoc],
    /// A learned fill: it takes the boundary-smoothing window (the editor
    /// shows its slider) and needs the CMU/HDM05 layout (or part of it), a
    /// marker-set template or a fine-tune.
    pub learned: bool,
    build: Builder,
}

impl MethodInfo {
    /// Whether the method handles `bones` / `nobones` itself: the learned
    /// fills (whose settings hold the projection) and `auto`, which lists
    /// them among its options and projects by default. Every other method
    /// takes `bones` as a post-process.
    pub fn own_bones(&self) -> bool {
        self.learned || self.options.iter().any(|o| o.syntax.contains("bones"))
    }
}

const PCA_OPTIONS: &[OptionDoc] = &[
    OptionDoc { syntax: "short=N", what: "gaps of up to N frames (at 120 Hz) go to linear interpolation" },
    OptionDoc { syntax: "continuity / nocontinuity", what: "shift each fill to meet the samples at its ends, or not" },
    OptionDoc {
        syntax: "guard / noguard",
        what: "replace a fill that strays from the marker's most rigid partner by linear interpolation, or not",
    },
];

const LEARNED_OPTIONS: &[OptionDoc] = &[
    OptionDoc { syntax: "short=N", what: "gaps of up to N native frames go to linear interpolation" },
    OptionDoc { syntax: "pca=W", what: "weight (0 to 1) of the seeded-PCA fill averaged into each long gap" },
    OptionDoc {
        syntax: "mirror / nomirror",
        what: "average with the estimate of the left/right-mirrored take, or not",
    },
    OptionDoc { syntax: "nobones", what: "no bone-length projection after the fill" },
    OptionDoc {
        syntax: "weighted / noweighted",
        what: "in that projection, share a bone's correction between two filled ends by their distances to what \
               was seen, or half each (default weighted, chosen on people the network never saw: \
               docs/bones_weighted_notes.md)",
    },
    OptionDoc {
        syntax: "turns=K",
        what: "average the estimates of the take turned about the vertical by 360°/K at a time (default 1; \
               docs/lopo_turns_notes.md says how it is chosen)",
    },
    OptionDoc {
        syntax: "with=DIR",
        what: "average the estimates with those of the network in model folder DIR, of the same configuration \
               (docs/lopo_ensemble_notes.md)",
    },
    OptionDoc {
        syntax: "netseeds / nonetseeds",
        what: "seed the seeded-PCA fill averaged in (pca=W, with W above 0 and below 1, and no prior input) with \
               the network's own estimate of every long gap instead of straight lines, every marker a neighbour; or \
               not (default nonetseeds; docs/plus_net_seeds_notes.md)",
    },
];

const AUTO_OPTIONS: &[OptionDoc] = &[
    OptionDoc {
        syntax: "rounds=N",
        what: "probes per gap (default 4, chosen on people the learned candidate never saw: \
               docs/lopo_auto_rounds_notes.md)",
    },
    OptionDoc {
        syntax: "margin=M",
        what: "share by which a candidate must beat the default (the first that fits) on the probes (default 0.25, \
               chosen on people the learned candidate never saw: docs/lopo_auto_margin3_notes.md; again with the \
               learned-seeds candidate: docs/lopo_auto_margin5_notes.md)",
    },
    OptionDoc {
        syntax: "prefill / noprefill",
        what: "probe a copy of the take whose gaps the default has filled, so a probe sees as much of the take as \
               its gap does; or probe the take with its gaps still missing (default noprefill, chosen on people the \
               learned candidate never saw: docs/lopo_auto_probes_notes.md)",
    },
    OptionDoc {
        syntax: "nobones",
        what: "leave the whole result unprojected (default: every fill moved to the take's bone lengths where they \
               are known, chosen on people the learned candidate never saw: docs/lopo_auto_bones_notes.md)",
    },
    OptionDoc {
        syntax: "weighted / noweighted",
        what: "in that projection, share a bone's correction between two filled ends by the square of each one's \
               distance to its track's nearest observed sample, so a short gap's fill is not dragged towards a long \
               gap's beside it; or half each (default weighted, chosen on people the learned candidate never saw: \
               docs/auto_weighted_notes.md)",
    },
    OptionDoc {
        syntax: "mean / nomean",
        what: "add a candidate that averages the learned fill and seeded PCA with bone projection, where both count \
               (default nomean; docs/lopo_auto_mean_notes.md says how it is chosen)",
    },
    OptionDoc {
        syntax: "markers / nomarkers",
        what: "on a marker take that fits a marker-set template, add the learned fill through its solved skeleton \
               as a candidate (the default there, with markersfirst; else after seeded PCA); or leave the learned \
               fill out on marker takes (default markers, chosen on marker files other than the sample-26 \
               captures: docs/auto_markers_notes.md)",
    },
    OptionDoc {
        syntax: "spread / nospread",
        what: "place each probe where the other probes of its round have hidden the least, or anywhere its track \
               is observed (default nospread; docs/lopo_auto_spread_notes.md says how it is chosen)",
    },
    OptionDoc {
        syntax: "kinematic / nokinematic",
        what: "on a marker take that fits a marker-set template, add `kinematic` as a candidate after the others, or \
               not (default nokinematic; docs/auto_kinematic_notes.md says how it is chosen)",
    },
    OptionDoc {
        syntax: "copies=N",
        what: "probe copies of the take per round, the gaps dealt over them longest first, so each holds 1/N of \
               the round's probes; each copy is one more run of every candidate (default 1; \
               docs/lopo_auto_copies_notes.md says how it is chosen)",
    },
    OptionDoc {
        syntax: "short=N",
        what: "gaps of up to N frames at 120 Hz are protected for linear interpolation rather than the default: \
               another candidate must beat linear by the margin there (default 16, the learned fills' threshold, \
               chosen on people the learned candidate never saw and the markerset files: docs/auto_short_notes.md; \
               short=0 protects the default, or what protectseeds protects, on every gap)",
    },
    OptionDoc {
        syntax: "places=N",
        what: "a gap fewer than N of whose probes (over all rounds) are clear of one another counts as unprobed: the default \
               fills it, with no expected error, unless other gaps of its track and length class were probed; an edge \
               gap's probe is always in one place, so with N of 2 or more every edge gap counts as unprobed (default 1, \
               and 0 means 1; docs/auto_places_notes.md says how it is chosen)",
    },
    OptionDoc {
        syntax: "leave=S",
        what: "a gap counts as unprobed where a probe of its length would leave its track less than the share S of \
               the frames it is observed in (a gap of L frames on a track observed in O, with (O − L) / O below S): \
               the default fills it, with no expected error, unless other gaps of its track and length class were \
               probed; such a probe starves seeded PCA of the track's own frames and favours interpolation (default \
               0.5, adopted by its rule, do no harm on the markerset files and the people the learned candidate \
               never saw: docs/auto_leave_notes.md; leave=0 never)",
    },
    OptionDoc {
        syntax: "lengthdefault / nolengthdefault",
        what: "on gaps longer than short=, the margin protects, instead of the default, the candidate with the lowest \
               error over the probes of every gap of the take in the same length class (the take's own probes say \
               which fill suits gaps that long; default nolengthdefault; docs/auto_length_default_notes.md)",
    },
    OptionDoc {
        syntax: "protectseeds / noprotectseeds",
        what: "on gaps longer than short=, the margin protects the learnedseeds candidate instead of the default \
               wherever it was scored on the probes of the gap's class; the default still fills unprobed gaps; not \
               with lengthdefault, measured or placed (default noprotectseeds, by its rule: \
               docs/auto_protect_seeds_notes.md)",
    },
    OptionDoc {
        syntax: "markersfirst / nomarkersfirst",
        what: "on marker takes with a marker-set template, the learned path (through the solved skeleton) is the \
               default that the margin protects and unprobed gaps get, instead of seeded PCA (default markersfirst, \
               chosen on the sample-26 captures with the markerset files as a guard: docs/auto_markers_first_notes.md)",
    },
    OptionDoc {
        syntax: "measured / nomeasured",
        what: "a gap whose probes the candidate the margin protects (the default, on long gaps) mostly handed to its \
               fallback (the learned path on marker takes, `kinematic`) counts as unprobed: the default fills it, \
               with no expected error, as those probes measured the fallback (default nomeasured; \
               docs/auto_measured_notes.md)",
    },
    OptionDoc {
        syntax: "placed / noplaced",
        what: "as measured, but only for the gaps the default places itself on the real take (does not hand to its \
               fallback there; one more run of the default finds them): where it hands the real gap to its fallback \
               too, its probes measured what it fills, and the gap is chosen from them (default noplaced; \
               docs/auto_placed_notes.md says how it is chosen)",
    },
    OptionDoc {
        syntax: "guard / noguard",
        what: "a gap given to a candidate other than the default whose fill leaves the marker's most rigid partner \
               (seeded PCA's guard: its distance off by more than 6 standard deviations and 15 cm) gets the \
               default's fill where that one keeps closer to it; or keep the fill chosen (default guard, adopted \
               by its rule, do no harm on the markerset files and the people the learned candidate never saw: \
               docs/auto_guard_notes.md)",
    },
    OptionDoc {
        syntax: "mirrorprobes / nomirrorprobes",
        what: "fill the probes with the learned candidate as it fills the gaps, averaged with its estimate of the \
               mirrored take; or without that average, half its network's work on the probes (default \
               nomirrorprobes, adopted by its rule, do no harm on people the learned candidate never saw: \
               docs/auto_mirror_probes_notes.md)",
    },
    OptionDoc {
        syntax: "calibrated / uncalibrated",
        what: "report each probe error e (cm) as the expected error a × e^b, fitted on the training people's \
               validation takes for a take whose bones are known (docs/expected_calibration_notes.md, fitted again for \
               auto as it is: docs/expected_calibration2_notes.md) and on the \
               sample-26 captures for any other, a marker take (docs/expected_calibration_markers_notes.md); or as \
               it is; the choice is made on the probe errors either way (default calibrated)",
    },
    OptionDoc {
        syntax: "tune / notune",
        what: "fine-tune the learned candidate on the take before probing, as adapt-to-take:noprobe does (from \
               its own model folder, 500 steps at 0.0001 unless told), on a copy with every probe hidden too, so the probes score samples the \
               fine-tune never saw; it then probes and fills in the untuned one's place. Tens of seconds a take, \
               past auto's 3 s (default notune; docs/auto_tune_notes.md)",
    },
    OptionDoc { syntax: "tunesteps=N", what: "the fine-tune's steps (default 500; implies tune)" },
    OptionDoc { syntax: "tunelr=X", what: "the fine-tune's learning rate (default 0.0001; implies tune)" },
    OptionDoc {
        syntax: "learnedseeds / nolearnedseeds",
        what: "one more candidate, pca-seeded(L)+bones: seeded PCA whose seeds (the samples the take lacks) come \
               from the learned candidate L's fill of every gap instead of straight lines, then bone-projected; on \
               the probes its seeds are L's probe fill (without its mirror average, as L probes) of every gap of the \
               probe take, one more run a round (default learnedseeds, adopted by its rule on people the learned \
               candidate never saw; not with tune: docs/auto_learned_seeds_notes.md)",
    },
    OptionDoc {
        syntax: "markerseeds / nomarkerseeds",
        what: "on a marker take with a marker-set template, one more candidate, pca-seeded(L): seeded PCA whose \
               seeds come from the learned fill on marker takes L (through the solved skeleton), every marker a \
               neighbour unless seedshare= says otherwise, not projected (default nomarkerseeds; \
               docs/auto_marker_seeds_notes.md)",
    },
    OptionDoc {
        syntax: "seedshare=S",
        what: "with learnedseeds, a marker is the PCA's neighbour if observed in at least the share S of the \
               target's missing frames (default 0: every marker, chosen by the same rule; 0.5 is seeded PCA's \
               rule; implies learnedseeds)",
    },
    OptionDoc { syntax: "nolearned", what: "leave the learned fill out of the candidates" },
    OptionDoc { syntax: "learned=DIR", what: "the learned candidate from model folder DIR instead of rgn-tpr-plus" },
];

/// `auto`'s candidates, the default first: the learned fill where the take's
/// layout fits it (on the validation takes it beat seeded PCA on the long
/// gaps of short takes, where there is nothing to probe), else seeded PCA.
/// Seeded PCA with bone projection is a candidate where the take's bones are
/// known (docs/ablation_lso_notes.md says how it was added).
const AUTO_CANDIDATES: [&str; 5] = ["rgn-tpr-plus", "pca-seeded", "pca-seeded+bones", "linear", "spline"];

const ADAPT_OPTIONS: &[OptionDoc] = &[
    OptionDoc {
        syntax: "steps=N",
        what: "fine-tune for N steps (default 2000, the count the reports of these defaults ran: \
               docs/adapt_steps_default_notes.md): the same work on any machine, and the same fill in every run \
               (a fresh network, for a layout the shipped weights do not fit, starts from weights drawn from \
               seed=N: docs/adapt_guard_notes.md)",
    },
    OptionDoc {
        syntax: "SECONDS or seconds=S",
        what: "a time budget for the fine-tune instead of steps=N: the steps it buys depend on the machine, so \
               the fill notes how many it ran, and steps= that number repeats it",
    },
    OptionDoc {
        syntax: "seed=N",
        what: "the seed of the fine-tune: a fresh network's initial weights, its windows and masks (default \
               1): another seed, another network",
    },
    OptionDoc {
        syntax: "strict / nostrict",
        what: "the network takes a share of the long gaps only if, alone, it came closer than seeded PCA \
                   on the samples the fine-tune hid from itself (default strict; docs/adapt_strict_notes.md)",
    },
    OptionDoc {
        syntax: "prefill / noprefill",
        what: "that share is chosen on the take with its own gaps filled by seeded PCA and the same samples \
               hidden, so they do not starve PCA more than the real gaps do (default prefill; docs/adapt_prefill_notes.md)",
    },
    OptionDoc {
        syntax: "shaped / noshaped",
        what: "the samples hidden are the gaps being filled, moved half the take along, rather than a tenth \
               of the take in occlusion-like gaps (default shaped, adopted with margin=0.25 by its rule, do no harm on the markerset files: docs/adapt_shaped_notes.md, docs/adapt_shaped_margin_notes.md)",
    },
    OptionDoc {
        syntax: "margin=M",
        what: "with strict, the network takes its share only if its error on those samples times 1 + M is \
               below seeded PCA's (default 0.25, auto's, adopted with shaped: docs/adapt_margin_notes.md, docs/adapt_shaped_margin_notes.md)",
    },
    OptionDoc {
        syntax: "guard / noguard",
        what: "a long gap whose fill leaves its marker's most rigid partner (seeded PCA's and auto's test) is \
               filled by seeded PCA instead, where that keeps closer to the partner's distance on average \
               (default guard, adopted by its rule, do no harm on the markerset files, where it never acted: \
               docs/adapt_guard_notes.md)",
    },
    OptionDoc {
        syntax: "from=DIR",
        what: "start the fine-tune from the network in model folder DIR (of the take's layout) instead of the \
               shipped plus weights",
    },
    OptionDoc {
        syntax: "probe / noprobe",
        what: "fine-tune on a probe and choose the network's share of the long gaps there (default probe); \
               noprobe: fine-tune on the take itself and fill with its folder's settings (its PCA weight; the \
               probe's options do not apply)",
    },
    OptionDoc { syntax: "lr=X", what: "the fine-tune's learning rate (default 0.001)" },
];

/// Every method, in the order menus list them.
pub static METHODS: &[MethodInfo] = &[
    MethodInfo {
        name: "linear",
        summary: "straight line between the samples either side of each gap",
        options: &[],
        learned: false,
        build: |_, _, _| Ok(Box::new(fill::interp::Linear)),
    },
    MethodInfo {
        name: "spline",
        summary: "natural cubic spline through up to 4 observed samples each side",
        options: &[],
        learned: false,
        build: |_, _, _| Ok(Box::new(fill::interp::Spline::default())),
    },
    MethodInfo {
        name: "root-relative",
        summary: "linear interpolation of the offset from the skeleton's root track, added to the root's samples \
                  (plain linear where the root is missing too, or without a skeleton)",
        options: &[],
        learned: false,
        build: |_, _, _| Ok(Box::new(fill::interp::RootRelative)),
    },
    MethodInfo {
        name: "pca",
        summary: "Gløersen & Federolf 2016 strategy R2: each marker from a PCA of its neighbours that are observed \
                  wherever it is missing, in body-centred coordinates; linear where it has fewer than 3",
        options: PCA_OPTIONS,
        learned: false,
        build: |o, _, _| Ok(Box::new(pca_with(o, fill::pca::Pca::r2())?)),
    },
    MethodInfo {
        name: "pca-seeded",
        summary: "R2 after every other marker is filled linearly, with the neighbours observed in at least half \
                  of the marker's missing frames",
        options: PCA_OPTIONS,
        learned: false,
        build: |o, _, _| Ok(Box::new(pca_with(o, fill::pca::Pca::seeded())?)),
    },
    MethodInfo {
        name: "rigid",
        summary: "rigid-body fill from the 3 nearest donors observed through the gap (Horn/Kabsch)",
        options: &[],
        learned: false,
        build: |_, _, _| Ok(Box::new(fill::rigid::RigidBody::rigid())),
    },
    MethodInfo {
        name: "pattern",
        summary: "pattern fill: the nearest donor's motion, blended between the gap's two ends",
        options: &[],
        learned: false,
        build: |_, _, _| Ok(Box::new(fill::rigid::RigidBody::pattern())),
    },
    MethodInfo {
        name: "kinematic",
        summary: "a marker where the skeleton solved from the other markers puts it (a marker take with a marker-set \
                  template: QTM's kinematic fill); seeded PCA where the skeleton cannot place it",
        options: &[
            OptionDoc { syntax: "template=NAME", what: "the marker-set template (default: detected)" },
            OptionDoc {
                syntax: "joints=METHOD",
                what: "fill the joint centres the solve cannot place with METHOD (`rgn-tpr-plus`: the learned fill \
                       on marker takes), and place their markers from them (default: linear interpolation there)",
            },
            OptionDoc {
                syntax: "short=N",
                what: "gaps of up to N frames (at 120 Hz) go to linear interpolation (default 16, the learned fills' \
                       own, chosen for kinematic on marker files other than the sample-26 captures: \
                       docs/kinematic_short_notes.md)",
            },
            OptionDoc {
                syntax: "neighbours / noneighbours",
                what: "with joints=, place a marker whose segment is not solved from its four nearest markers as well \
                       as its four nearest joints, per frame from the triple that keeps it stillest of those that are \
                       there; or from one triple of joints (default neighbours, chosen on marker files other than \
                       the sample-26 captures: docs/learned_markers_neighbours_notes.md)",
            },
            OptionDoc {
                syntax: "stiller / nostiller",
                what: "with neighbours, use a triple with a marker in it only where it keeps the marker stiller than \
                       the best triple of joints alone, and that one otherwise (all triples where no triple of joints \
                       alone could be calibrated; default stiller, chosen on marker \
                       files other than the sample-26 captures: docs/learned_markers_stiller_notes.md)",
            },
            OptionDoc {
                syntax: "still=MM / still=any",
                what: "with joints=, a triple places a marker only if it kept the marker within MM (the RMS, in mm, of \
                       its place in the triple's frame over the frames it was calibrated on); the marker falls back \
                       where none does (default 10, the issue's RMS target for a marker on its solved segment, with \
                       seeded PCA as the fallback: docs/learned_markers_still_notes.md; still=any for any triple)",
            },
            OptionDoc {
                syntax: "shape=sides / shape=lever / shape=none",
                what: "with joints=, a triple places a marker in a frame only where each of its sides that ends at a \
                       joint the fill placed (not the solve) is within 3 standard deviations of its length over the \
                       frames it was calibrated on, or, where that is less, within 10 mm (sides) or within what \
                       turns the triple enough to move the marker 10 mm (lever: 10 mm × the side's length / the \
                       marker's distance from the triple's first point, 10 mm at most); else the next triple (default none; \
                       docs/learned_markers_shape_notes.md says how it is chosen)",
            },
            OptionDoc {
                syntax: "join / nojoin",
                what: "with joints=, where the source of a gap's positions changes inside it (the solve to a \
                       triple, one triple to another), shift the later source to meet the earlier one and ease the \
                       shift out over its run; or switch at once (default nojoin)",
            },
            OptionDoc {
                syntax: "bridge / nobridge",
                what: "with joints=, leave the solve's runs of a gap as they are and shift each stretch the solve does \
                       not place (its triples joined as join joins them) to meet the solve at its ends, the shift \
                       varying linearly across it; instead of join (default nobridge; \
                       docs/learned_markers_bridge_notes.md says how it is chosen)",
            },
            OptionDoc {
                syntax: "pinned / nopinned",
                what: "the solved skeleton places a marker only in frames where it or another marker of its segment \
                       is seen (elsewhere nothing measures the segment's turn): a gap with such a frame falls back \
                       whole, or with joints= those frames go to the triples; or wherever its joint is solved \
                       (default nopinned: the rule, do no harm for both kinematic and the learned path, missed for \
                       kinematic: docs/solve_pinned_notes.md)",
            },
            OptionDoc {
                syntax: "patch / nopatch",
                what: "a gap the skeleton (or with joints= a triple) places in some frames and not in others: only \
                       those others take the fallback's fill, each stretch shifted to meet the placed frames either \
                       side of it; or the whole gap falls back (default patch with joints=, adopted by its rule, \
                       do no harm on the markerset files and the sample-26 captures: docs/learned_markers_shape_notes.md; \
                       nopatch without joints=, where it was not tried)",
            },
            OptionDoc {
                syntax: "refit / norefit",
                what: "the solve measures each marker's offset again in the skeleton's solved frames and solves once \
                       more, or keeps the offsets of the segments' rigid fits (default norefit: its rule passed, but on \
                       a take none of the choices saw it made both fills 4 % worse: docs/solve_refit_notes.md)",
            },
            OptionDoc {
                syntax: "power=P",
                what: "the solve's IK fits the markers by the sum of their distances to the power P, 2 or more: 2 is \
                       least squares, more weighs the worst-fitted markers more, for a lower largest residual (default \
                       4, adopted by its rule, do no harm to the fills and a lower largest residual on every file: \
                       docs/solve_power_notes.md; power=2 for least squares; from 6 up the reweighting went unstable on the \
                       sample-26 walks)",
            },
            OptionDoc {
                syntax: "reject=MM / reject=none",
                what: "in a frame where a segment's four or more markers do not fit rigidly within MM, the solve sets \
                       aside the marker whose leaving-out lets the others fit closest, if it is more than MM from where \
                       they put it (a ghost or a swapped label), and treats it as not seen \
                       (default 30, adopted by its rule, do no harm to the fills and no residual higher on any file: \
                       docs/solve_reject_notes.md; reject=none uses every sample)",
            },
            OptionDoc {
                syntax: "fallback=METHOD",
                what: "fill the gaps the skeleton cannot place with METHOD, linear interpolation where it leaves one \
                       (default pca-seeded, chosen on marker files other than the sample-26 captures: \
                       docs/kinematic_fallback_notes.md, and with joints= docs/learned_markers_still_notes.md; \
                       fallback=linear for linear interpolation)",
            },
        ],
        learned: false,
        build: |o, c, _| {
            let inner = |option: &str, name: String| -> Result<(String, std::sync::Arc<dyn FillMethod>), String> {
                let m = build_named(&name, c).map_err(|e| format!("option '{option}={name}': {e}"))?;
                Ok((name, std::sync::Arc::from(m)))
            };
            let joints = o.text("joints").map(|name| inner("joints", name)).transpose()?;
            // the learned path's default (docs/learned_markers_shape_notes.md); not tried without joints=
            let patch = o.switch("patch", "nopatch").unwrap_or(joints.is_some());
            // the learned fills' threshold, with or without joints= (docs/kinematic_short_notes.md)
            let short_gap = o.count("short")?.unwrap_or(fill::kinematic::SHORT_GAP);
            let fallback = inner("fallback", o.text("fallback").unwrap_or_else(|| KINEMATIC_FALLBACK.to_string()))?;
            let chosen = fill::kinematic::Placement::default();
            let placement = fill::kinematic::Placement {
                neighbours: o.switch("neighbours", "noneighbours").unwrap_or(chosen.neighbours),
                stiller: o.switch("stiller", "nostiller").unwrap_or(chosen.stiller),
                still: match o.text("still").as_deref() {
                    None => chosen.still,
                    Some("any") => None,
                    Some(v) => match v.parse::<f64>() {
                        Ok(mm) if mm.is_finite() && mm >= 0.0 => Some(mm),
                        _ => return Err(format!("option 'still={v}': a distance in mm, 0 or more, or any")),
                    },
                },
                shape: match o.text("shape").as_deref() {
                    None => chosen.shape,
                    Some("none") => fill::kinematic::Shape::Off,
                    Some("sides") => fill::kinematic::Shape::Sides,
                    Some("lever") => fill::kinematic::Shape::Lever,
                    Some(v) => return Err(format!("option 'shape={v}': sides, lever or none")),
                },
                switch: match (o.switch("bridge", "nobridge"), o.switch("join", "nojoin")) {
                    (Some(true), _) => fill::kinematic::Switch::Bridge,
                    (_, Some(true)) => fill::kinematic::Switch::Join,
                    (Some(false), _) | (_, Some(false)) => fill::kinematic::Switch::AtOnce,
                    (None, None) => chosen.switch,
                },
            };
            let solve = crate::domain::solve::SolveOptions {
                template: o.text("template"),
                refit: o.switch("refit", "norefit").unwrap_or(false),
                power: match o.text("power") {
                    None => crate::domain::solve::SOLVE_POWER,
                    Some(v) => crate::domain::solve::parse_power(&v).map_err(|e| format!("option 'power={v}': {e}"))?,
                },
                reject: match o.text("reject") {
                    None => crate::domain::solve::SOLVE_REJECT_MM,
                    Some(v) => {
                        crate::domain::solve::parse_reject(&v).map_err(|e| format!("option 'reject={v}': {e}"))?
                    }
                },
                static_trial: None,
            };
            Ok(Box::new(fill::kinematic::Kinematic {
                solve,
                joints,
                short_gap,
                fallback,
                placement,
                pinned: o.switch("pinned", "nopinned").unwrap_or(false),
                patch,
            }))
        },
    },
    MethodInfo {
        name: "rgn-tpr",
        summary: "the RGN-TPR network (Zheng, Zhuang, Peng 2023) as the paper writes it, weights in assets/rgn_tpr; a \
                  marker take with a marker-set template through its solved skeleton (as `kinematic:joints=`)",
        options: LEARNED_OPTIONS,
        learned: true,
        build: |o, c, _| learned(o, c, &model::shipped_dir(), None),
    },
    MethodInfo {
        name: "rgn-tpr-plus",
        summary: "our variant of the network (docs/ablation.md), weights in assets/rgn_tpr_plus; a take with part \
                  of its layout (a skeleton solved from markers) with assets/rgn_tpr_plus_markers, trained with \
                  marker-set layouts too; a marker take with a marker-set template through its solved skeleton \
                  (as `kinematic:joints=`)",
        options: LEARNED_OPTIONS,
        learned: true,
        build: |o, c, _| learned(o, c, &model::shipped_plus_dir(), Some(&model::shipped_plus_markers_dir())),
    },
    MethodInfo {
        name: "rgn-tpr@DIR",
        summary: "a network trained into DIR with `gapless train --out DIR`",
        options: LEARNED_OPTIONS,
        learned: true,
        build: |o, c, dir| learned(o, c, dir.ok_or("rgn-tpr@ needs a model folder after the @")?, None),
    },
    MethodInfo {
        name: "auto",
        summary: "per gap, the candidate (rgn-tpr-plus where the layout fits, seeded PCA, \
                  seeded PCA with bone projection where the bones are known, and where they are the same seeded from \
                  rgn-tpr-plus's fill, linear, spline; on a marker take with a \
                  marker-set template, rgn-tpr-plus through its solved skeleton, the default there) with the lowest error on \
                  stretches of the same length hidden where the track is observed; that error, calibrated on the training \
                  people (on marker captures for a marker take), is the gap's expected error (measured before the whole result is moved to the take's bone \
                  lengths, where they are known)",
        options: AUTO_OPTIONS,
        learned: false,
        build: |o, c, _| {
            let rounds = o.count("rounds")?.unwrap_or(4).max(1);
            let margin = o.number("margin")?.unwrap_or(0.25);
            let dir = o.text("learned");
            let learned = !o.switch("nolearned", "withlearned").unwrap_or(false);
            let prefill = o.switch("prefill", "noprefill").unwrap_or(false);
            let project_bones = o.switch("bones", "nobones").unwrap_or(true);
            let share = fill::bones::Share::asked(o.switch("weighted", "noweighted"), project_bones)?;
            let mean = o.switch("mean", "nomean").unwrap_or(false);
            let on_markers = o.switch("markers", "nomarkers").unwrap_or(true);
            let spread = o.switch("spread", "nospread").unwrap_or(false);
            let with_kinematic = o.switch("kinematic", "nokinematic").unwrap_or(false);
            let copies = o.count("copies")?.unwrap_or(1).max(1);
            let short = o.count("short")?.unwrap_or(fill::kinematic::SHORT_GAP);
            let places = o.count("places")?.unwrap_or(1).max(1);
            // docs/auto_leave_notes.md
            let leave = o.number("leave")?.unwrap_or(0.5);
            if !(0.0..=1.0).contains(&leave) {
                return Err(format!("leave={leave}: a share of a track's observed frames, from 0 to 1"));
            }
            let length_default = o.switch("lengthdefault", "nolengthdefault").unwrap_or(false);
            // docs/auto_markers_first_notes.md
            let markers_first = o.switch("markersfirst", "nomarkersfirst").unwrap_or(true);
            // docs/auto_placed_notes.md: `placed` is `measured` kept to the gaps the default places itself
            let measured_where_placed = o.switch("placed", "noplaced").unwrap_or(false);
            let measured_default = o.switch("measured", "nomeasured").unwrap_or(measured_where_placed);
            // docs/auto_guard_notes.md
            let guard = o.switch("guard", "noguard").unwrap_or(true);
            // docs/auto_mirror_probes_notes.md
            let mirror_probes = o.switch("mirrorprobes", "nomirrorprobes").unwrap_or(false);
            // docs/expected_calibration_notes.md
            let calibration =
                o.switch("calibrated", "uncalibrated").unwrap_or(true).then_some(auto::Calibrations::FITTED);
            // docs/auto_tune_notes.md
            let tune_steps = o.count("tunesteps")?;
            let tune_lr = o.number("tunelr")?;
            let tune_set = tune_steps.is_some() || tune_lr.is_some();
            let tune = match o.switch("tune", "notune") {
                Some(false) if tune_set => return Err("notune with tunesteps= or tunelr=: give one".into()),
                asked => asked.unwrap_or(tune_set),
            };
            if tune_steps == Some(0) {
                return Err("tunesteps=0: the fine-tune needs a step or more (notune for none)".into());
            }
            if tune_lr.is_some_and(|lr| !(lr > 0.0 && lr.is_finite())) {
                return Err(format!("tunelr={}: a learning rate above 0", tune_lr.unwrap_or_default()));
            }
            if tune && !learned {
                return Err("tune with nolearned: there is no learned candidate to fine-tune".into());
            }
            if tune && mean {
                return Err("tune with mean: the mean's own network would fill its gaps untuned; give one".into());
            }
            // docs/auto_learned_seeds_notes.md
            let seed_share = o.number("seedshare")?;
            let learned_seeds = match o.switch("learnedseeds", "nolearnedseeds") {
                Some(false) if seed_share.is_some() => {
                    return Err("nolearnedseeds with seedshare=: give one".into());
                }
                // docs/auto_learned_seeds_notes.md: adopted by its rule (where a learned candidate is)
                asked => asked.unwrap_or(seed_share.is_some() || (learned && !tune)),
            };
            if seed_share.is_some_and(|s| !(0.0..=1.0).contains(&s)) {
                return Err(format!(
                    "seedshare={}: a share of the target's missing frames, from 0 to 1",
                    seed_share.unwrap_or_default()
                ));
            }
            if learned_seeds && tune {
                return Err("tune with learnedseeds: the seeds would come from the fine-tuned network on the \
                            probes and from the untuned one on the take; give one"
                    .into());
            }
            // docs/auto_protect_seeds_notes.md
            let protect_seeds = o.switch("protectseeds", "noprotectseeds").unwrap_or(false);
            if protect_seeds && !learned_seeds {
                return Err("protectseeds without learnedseeds: there is no learned-seeds candidate to protect".into());
            }
            if protect_seeds && (length_default || measured_default) {
                return Err("protectseeds with lengthdefault, measured or placed: each says which candidate the \
                            margin protects; give one"
                    .into());
            }
            let marker_seeds = o.switch("markerseeds", "nomarkerseeds").unwrap_or(false);
            if marker_seeds && (!learned || !on_markers) {
                return Err(
                    "markerseeds needs the learned fill on marker takes (not with nolearned or nomarkers)".into()
                );
            }
            if learned_seeds && !learned {
                return Err("learnedseeds with nolearned: there is no learned candidate to seed PCA".into());
            }
            let mut candidates = Vec::new();
            let mut skipped = Vec::new();
            let names = AUTO_CANDIDATES.map(|name| match (&dir, name) {
                (Some(d), "rgn-tpr-plus") => format!("rgn-tpr@{d}"),
                _ => name.to_string(),
            });
            // the learned candidate for takes its layout fits (auto's margin and candidates were
            // chosen on skeleton takes); on marker takes the learned path through the solved
            // skeleton is a candidate of its own (`markers`, below)
            let ctx = BuildContext { layout_only: true, ..*c };
            let build = |name: &str| -> Result<Box<dyn FillMethod>, String> {
                let m = build_named(name, &ctx).map_err(|e| e.to_string())?;
                Ok(if name.ends_with("+bones") { Box::new(OnlyWhere { fill: m, unless: bones_unknown }) } else { m })
            };
            for name in &names {
                let spec = MethodSpec::parse(name).map_err(|e| e.to_string())?;
                if spec.info.learned && !learned {
                    continue;
                }
                match build(name) {
                    Ok(m) => candidates.push((name.clone(), m)),
                    // weights asked for by name must load; the shipped ones, if corrupt or
                    // missing, leave auto to go on without them, saying so
                    Err(e) if spec.info.learned && dir.is_some() => {
                        return Err(format!("learned={}: {e}", dir.as_deref().unwrap_or_default()));
                    }
                    Err(e) => skipped.push(format!("auto: {name} is not a candidate: {e}")),
                }
            }
            // on marker takes, the learned fill through the solved skeleton: the default there with
            // markersfirst, else after seeded PCA (the candidates are listed default first, and the
            // layout's learned fill is unsuited there)
            if on_markers && candidates.iter().any(|(c, _)| c == &names[0]) {
                match build_named(&names[0], c).map_err(|e| e.to_string()) {
                    Ok(m) => {
                        let path = (names[0].clone(), Box::new(OnlyWhere { fill: m, unless: no_marker_template }) as _);
                        // right after the layout's learned fill (which is the default where the layout
                        // fits and unsuited on marker takes), so the default on marker takes; the
                        // layout's reason still comes first where neither fits
                        if markers_first { candidates.insert(1, path) } else { candidates.push(path) }
                    }
                    Err(e) if dir.is_some() => {
                        return Err(format!("learned={}: {e}", dir.as_deref().unwrap_or_default()));
                    }
                    Err(e) => skipped.push(format!("auto: {} on marker takes is not a candidate: {e}", names[0])),
                }
            }
            // kinematic on marker takes with a template, after the others (docs/auto_kinematic_notes.md)
            if with_kinematic {
                candidates.push(("kinematic".to_string(), build("kinematic")?));
            }
            // the mean of the learned candidate and projected PCA, where both were built (its
            // own copies, for the final fill; on the probes it averages theirs)
            let (a, b) = (&names[0], "pca-seeded+bones");
            if mean && [a.as_str(), b].iter().all(|n| candidates.iter().any(|(c, _)| c == n)) {
                let parts = [(a.clone(), build(a)?), (b.to_string(), build(b)?)];
                candidates.push((auto::Mean::name_of(a, b), Box::new(auto::Mean { parts })));
            }
            // seeded PCA seeded by the layout's learned candidate, where that was built (its own copy,
            // for the final fill; on the probes it is made from the learned candidate's fills)
            let seeds_pca = (learned_seeds || marker_seeds).then(|| auto::SeedsPca {
                pca: fill::pca::Pca { seed_observed: seed_share.unwrap_or(0.0), ..fill::pca::Pca::seeded() },
                share,
            });
            let seeds_name = auto::LearnedSeeds::name_of(&names[0], false);
            if let Some(with) = seeds_pca.as_ref().filter(|_| learned_seeds) {
                let a = &names[0];
                if candidates.iter().any(|(c, _)| c == a) {
                    let seed = (a.clone(), build(a)?);
                    let m = auto::LearnedSeeds { seed, with: with.clone(), on_markers: false };
                    candidates.push((seeds_name.clone(), Box::new(m)));
                } else {
                    skipped.push(format!("auto: learnedseeds: {a} is not a candidate, so nothing seeds PCA"));
                }
            }
            // on marker takes, seeded by the learned path through the solved skeleton, where it was built
            if let Some(with) = seeds_pca.as_ref().filter(|_| marker_seeds) {
                let a = &names[0];
                match build_named(a, c) {
                    Ok(m) => {
                        let seed = (a.clone(), Box::new(OnlyWhere { fill: m, unless: no_marker_template }) as _);
                        let m = auto::LearnedSeeds { seed, with: with.clone(), on_markers: true };
                        candidates.push((auto::LearnedSeeds::name_of(a, true), Box::new(m)));
                    }
                    Err(e) => skipped.push(format!("auto: markerseeds: {a} on marker takes is not built ({e})")),
                }
            }
            let protect = protect_seeds.then_some(seeds_name);
            // the layout's learned candidate (the first, where it was built) on the probes without
            // its mirror average, where asked: half its network's work there
            let probe_fills = match candidates.first() {
                Some((name, _)) if !mirror_probes && *name == names[0] => {
                    vec![Some(build(&format!("{name}:nomirror"))?)]
                }
                _ => vec![],
            };
            // the layout's learned candidate fine-tuned on the take, from its own folder (never a fresh
            // network: a take of another layout is probed and filled as it is)
            let has_learned = candidates.first().is_some_and(|(name, _)| *name == names[0]);
            if tune && !has_learned {
                skipped.push(format!("auto: tune: {} is not a candidate, so nothing is fine-tuned", names[0]));
            }
            let tune = (tune && has_learned).then(|| {
                let mut fill = model::adapt::AdaptFill {
                    budget: model::adapt::Budget::Steps(tune_steps.unwrap_or(500)),
                    from: Some(dir.as_ref().map_or_else(model::shipped_plus_dir, std::path::PathBuf::from)),
                    probe: false,
                    lr: tune_lr.unwrap_or(1e-4),
                    ..Default::default()
                };
                // (the caller's smoothing, as adapt-to-take's own builder keeps it)
                if let Some(s) = c.smooth {
                    fill.smooth = s;
                }
                auto::Tune { candidate: names[0].clone(), fill }
            });
            Ok(Box::new(auto::Auto {
                candidates,
                probe_fills,
                rounds,
                margin,
                prefill,
                project_bones,
                share,
                spread,
                copies,
                short,
                places,
                leave,
                length_default,
                protect,
                measured_default,
                measured_where_placed,
                guard,
                calibration,
                tune,
                learned_seeds: seeds_pca,
                seed: 1,
                skipped,
            }))
        },
    },
    MethodInfo {
        name: "adapt-to-take",
        summary: "the plus network fine-tuned on the take's own observed samples for a bounded number of steps, \
                  then filled (any skeleton or marker set)",
        options: ADAPT_OPTIONS,
        learned: true,
        build: |o, c, _| {
            use model::adapt::Budget;
            let mut m = model::adapt::AdaptFill::default();
            let (named, bare) = (o.number("seconds")?, o.bare_number()?);
            if let (Some(s), Some(b)) = (named, bare) {
                return Err(format!("options 'seconds={s}' and '{b}': give one time budget"));
            }
            let seconds = named.or(bare);
            let steps = o.number("steps")?;
            if let (Some(s), Some(n)) = (seconds, steps) {
                return Err(format!(
                    "options '{s}' and 'steps={n}': give a time budget or a number of steps, not both"
                ));
            }
            if let Some(s) = seconds {
                if !(s.is_finite() && s > 0.0) {
                    return Err(format!("option 'seconds={s}': the time budget is a positive number of seconds"));
                }
                m.budget = Budget::Seconds(s);
            }
            if let Some(n) = steps {
                if !(n >= 1.0 && n.fract() == 0.0) {
                    return Err(format!("option 'steps={n}': the number of steps is a whole number of 1 or more"));
                }
                m.budget = Budget::Steps(n as usize);
            }
            if let Some(s) = o.switch("strict", "nostrict") {
                m.strict = s;
            }
            if let Some(p) = o.switch("prefill", "noprefill") {
                m.prefill = p;
            }
            if let Some(p) = o.switch("shaped", "noshaped") {
                m.shaped = p;
            }
            if let Some(g) = o.switch("guard", "noguard") {
                m.guard = g;
            }
            if let Some(p) = o.switch("probe", "noprobe") {
                m.probe = p;
            }
            m.from = o.text("from").map(std::path::PathBuf::from);
            if m.from.as_ref().is_some_and(|d| d.as_os_str().is_empty()) {
                return Err("option 'from=': name a model folder".into());
            }
            if let Some(lr) = o.number("lr")? {
                if !(lr.is_finite() && lr > 0.0) {
                    return Err(format!("option 'lr={lr}': the learning rate is a positive number"));
                }
                m.lr = lr;
            }
            if let Some(n) = o.number("seed")? {
                if !(n >= 0.0 && n.fract() == 0.0 && n <= u32::MAX as f64) {
                    return Err(format!("option 'seed={n}': the seed is a whole number from 0 to {}", u32::MAX));
                }
                m.seed = n as u64;
            }
            if let Some(g) = o.number("margin")? {
                if !(g.is_finite() && g >= 0.0) {
                    return Err(format!("option 'margin={g}': the margin is a share of 0 or more"));
                }
                m.margin = g;
            }
            if let Some(s) = c.smooth {
                m.smooth = s;
            }
            Ok(Box::new(m))
        },
    },
];

/// One of `auto`'s candidates that counts only on some takes: `unless` says
/// why it does not on the others.
struct OnlyWhere {
    fill: Box<dyn FillMethod>,
    unless: fn(&crate::domain::Take) -> Option<String>,
}

/// A bone-projected fill counts where the take's bones are known (elsewhere
/// it is the same fill as without them).
fn bones_unknown(take: &crate::domain::Take) -> Option<String> {
    fill::bones::bone_parents(take).is_none().then(|| "the take's bones are not known".to_string())
}

/// A fill for marker takes counts where a marker-set template fits (a
/// skeleton take has its own layout's candidates).
fn no_marker_template(take: &crate::domain::Take) -> Option<String> {
    crate::domain::solve::template_for(take, None).err().map(|e| e.to_string())
}

impl FillMethod for OnlyWhere {
    fn name(&self) -> &'static str {
        self.fill.name()
    }
    fn fill(
        &self,
        take: &crate::domain::Take,
        gaps: &[crate::domain::Gap],
        progress: &fill::Progress,
    ) -> Result<fill::FillResult, fill::FillError> {
        self.fill.fill(take, gaps, progress)
    }
    fn unsuited(&self, take: &crate::domain::Take) -> Option<String> {
        (self.unless)(take).or_else(|| self.fill.unsuited(take))
    }
}

fn pca_with(o: &mut Options, mut p: fill::pca::Pca) -> Result<fill::pca::Pca, String> {
    if let Some(n) = o.count("short")? {
        p.short_gap = n;
    }
    if let Some(c) = o.switch("continuity", "nocontinuity") {
        p.continuity = c;
    }
    if let Some(g) = o.switch("guard", "noguard") {
        p.partner_guard = g;
    }
    Ok(p)
}

/// The fill of the marker gaps a solved skeleton cannot place, for `kinematic`
/// and the learned fill on marker takes: seeded PCA (docs/kinematic_fallback_notes.md;
/// with joints=, docs/learned_markers_still_notes.md).
const KINEMATIC_FALLBACK: &str = "pca-seeded";

fn learned(
    o: &mut Options,
    c: &BuildContext,
    dir: &std::path::Path,
    partial_dir: Option<&std::path::Path>,
) -> Result<Box<dyn FillMethod>, String> {
    let load = |dir: &std::path::Path, o: &mut Options| -> Result<model::fill::RgnTprFill, String> {
        let mut m = model::fill::RgnTprFill::load(dir).map_err(|e| e.to_string())?;
        m.meta.fill = learned_settings(o, m.meta.fill.clone())?;
        m.load_partner().map_err(|e| e.to_string())?;
        if let Some(s) = c.smooth {
            m.smooth = s;
        }
        Ok(m)
    };
    // both networks take the same options (each load consumes them from its copy)
    let same = o.clone();
    let net = std::sync::Arc::new(load(dir, o)?);
    let partial = match partial_dir {
        Some(d) => std::sync::Arc::new(load(d, &mut same.clone())?),
        None => net.clone(),
    };
    // the marker gaps a network would interpolate go to interpolation too: its `short=`, which the
    // kinematic fill reads as frames at 120 Hz (the default, 16, is 0.13 s either way at 120 Hz)
    // and the gaps neither the skeleton nor a triple places to seeded PCA (docs/learned_markers_still_notes.md)
    let markers = match c.layout_only {
        true => None,
        false => Some(fill::kinematic::Kinematic {
            solve: Default::default(),
            joints: Some((partial.name().to_string(), partial.clone() as std::sync::Arc<dyn FillMethod>)),
            short_gap: partial.meta.fill.short_gap,
            fallback: (
                KINEMATIC_FALLBACK.to_string(),
                std::sync::Arc::from(build_named(KINEMATIC_FALLBACK, c).map_err(|e| e.to_string())?),
            ),
            placement: Default::default(),
            pinned: false,
            patch: true,
        }),
    };
    Ok(Box::new(Learned { net, partial, markers }))
}

/// A learned fill: the network on a take with its layout; on a take with
/// part of it (a skeleton solved from markers) the network for such takes
/// (`partial`, the same one where there is no other); on a marker take that
/// fits a marker-set template (unless built for a layout only, as `auto`'s
/// candidate), the learned fill on marker takes: the take solved onto its
/// skeleton, the joint centres the solve cannot place filled by `partial`,
/// and the markers placed from the joints (`kinematic:joints=…`).
struct Learned {
    net: std::sync::Arc<model::fill::RgnTprFill>,
    partial: std::sync::Arc<model::fill::RgnTprFill>,
    markers: Option<fill::kinematic::Kinematic>,
}

impl Learned {
    /// The learned fill on marker takes, for a take the network's layout does
    /// not fit; or why there is none (the network's refusal, and the path's).
    fn through_markers(&self, take: &crate::domain::Take) -> Result<&fill::kinematic::Kinematic, String> {
        let why = self.net.unsuited(take).unwrap_or_default();
        let Some(markers) = self.markers.as_ref().filter(|_| take.skeleton.is_none()) else { return Err(why) };
        match markers.unsuited(take) {
            None => Ok(markers),
            Some(not_markers) => Err(format!("{why}; as a marker take, through its solved skeleton: {not_markers}")),
        }
    }
}

impl FillMethod for Learned {
    fn name(&self) -> &'static str {
        self.net.name()
    }
    fn fill(
        &self,
        take: &crate::domain::Take,
        gaps: &[crate::domain::Gap],
        progress: &fill::Progress,
    ) -> Result<fill::FillResult, fill::FillError> {
        if let Ok(map) = self.net.joint_map(take) {
            // part of the layout (a joint it lacks): the network for such takes
            let net = if map.contains(&None) { &self.partial } else { &self.net };
            return net.fill(take, gaps, progress);
        }
        // neither the layout nor a marker-set template: the network's refusal, not a linear fill
        self.through_markers(take).map_err(fill::FillError::Failed)?.fill(take, gaps, progress)
    }
    fn unsuited(&self, take: &crate::domain::Take) -> Option<String> {
        self.net.unsuited(take)?;
        self.through_markers(take).err()
    }
}

/// A model folder's fill settings with a method name's overrides.
pub fn learned_settings(o: &mut Options, mut s: model::FillSettings) -> Result<model::FillSettings, String> {
    if let Some(n) = o.count("short")? {
        s.short_gap = n;
    }
    if let Some(w) = o.number("pca")? {
        if !(0.0..=1.0).contains(&w) {
            return Err(format!("option 'pca={w}': the PCA weight is a number from 0 to 1"));
        }
        s.pca_weight = w;
    }
    if let Some(m) = o.switch("mirror", "nomirror") {
        s.mirror_average = m;
    }
    if let Some(b) = o.switch("bones", "nobones") {
        s.project_bones = b;
    }
    if let Some(w) = o.switch("weighted", "noweighted") {
        fill::bones::Share::asked(Some(w), s.project_bones)?;
        s.weighted_bones = w;
    }
    if let Some(k) = o.count("turns")? {
        if k == 0 {
            return Err("option 'turns=0': the number of turns is 1 or more".into());
        }
        s.turns = k;
    }
    if let Some(dir) = o.text("with") {
        s.with = Some(PathBuf::from(dir));
    }
    if let Some(n) = o.switch("netseeds", "nonetseeds") {
        s.net_seeds = n;
    }
    Ok(s)
}

/// The options of one method name, consumed by its builder; what is left
/// over afterwards is an error.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Options {
    items: Vec<(String, Option<String>)>,
}

impl Options {
    fn parse(text: &str) -> Result<Options, String> {
        let mut items = Vec::new();
        for opt in text.split('+') {
            if opt.is_empty() {
                return Err(format!("empty option in '{text}'"));
            }
            items.push(match opt.split_once('=') {
                Some((k, v)) => (k.to_string(), Some(v.to_string())),
                None => (opt.to_string(), None),
            });
        }
        Ok(Options { items })
    }

    fn take(&mut self, key: &str) -> Option<(String, Option<String>)> {
        let i = self.items.iter().position(|(k, _)| k == key)?;
        Some(self.items.remove(i))
    }

    /// `key=N`, a whole number.
    pub fn count(&mut self, key: &str) -> Result<Option<usize>, String> {
        match self.take(key) {
            None => Ok(None),
            Some((_, Some(v))) => {
                v.parse().map(Some).map_err(|_| format!("option '{key}={v}': {key} is a whole number of frames"))
            }
            Some((_, None)) => Err(format!("option '{key}' needs a value: {key}=N")),
        }
    }

    /// `key=X`, a number.
    pub fn number(&mut self, key: &str) -> Result<Option<f64>, String> {
        match self.take(key) {
            None => Ok(None),
            Some((_, Some(v))) => match v.parse::<f64>() {
                Ok(x) if x.is_finite() => Ok(Some(x)),
                _ => Err(format!("option '{key}={v}': {key} is a number")),
            },
            Some((_, None)) => Err(format!("option '{key}' needs a value: {key}=X")),
        }
    }

    /// `key=TEXT`.
    pub fn text(&mut self, key: &str) -> Option<String> {
        let i = self.items.iter().position(|(k, v)| k == key && v.is_some())?;
        self.items.remove(i).1
    }

    /// A bare number (`adapt-to-take:30`).
    fn bare_number(&mut self) -> Result<Option<f64>, String> {
        let Some(i) = self.items.iter().position(|(k, v)| v.is_none() && k.parse::<f64>().is_ok()) else {
            return Ok(None);
        };
        let (k, _) = self.items.remove(i);
        Ok(k.parse().ok())
    }

    /// `on` → Some(true), `off` → Some(false), neither → None.
    pub fn switch(&mut self, on: &str, off: &str) -> Option<bool> {
        let mut out = None;
        while let Some((k, None)) =
            self.items.iter().position(|(k, v)| (k == on || k == off) && v.is_none()).map(|i| self.items.remove(i))
        {
            out = Some(k == on);
        }
        out
    }

    fn leftover(&self) -> Option<String> {
        self.items.first().map(|(k, v)| match v {
            Some(v) => format!("{k}={v}"),
            None => k.clone(),
        })
    }
}

/// A method name, parsed: which method, and its options.
#[derive(Debug, Clone)]
pub struct MethodSpec {
    /// The name as given.
    pub name: String,
    pub info: &'static MethodInfo,
    /// The model folder of `rgn-tpr@DIR`.
    pub dir: Option<PathBuf>,
    pub options: Options,
}

impl MethodSpec {
    pub fn parse(name: &str) -> Result<MethodSpec, MethodError> {
        Self::parse_in(name, METHODS)
    }

    /// Parse against a given list of methods ([`METHODS`] everywhere but
    /// the test that shows how a method is added).
    pub fn parse_in(name: &str, registry: &'static [MethodInfo]) -> Result<MethodSpec, MethodError> {
        let name = name.trim();
        let (base, dir, rest) = if let Some(after) = name.strip_prefix("rgn-tpr@") {
            let (d, rest) = match after.split_once(':') {
                Some((d, r)) => (d, Some(r)),
                None => (after, None),
            };
            if d.is_empty() {
                return Err(MethodError::new(name, "rgn-tpr@ needs a model folder after the @"));
            }
            ("rgn-tpr@DIR", Some(PathBuf::from(d)), rest)
        } else {
            match name.find([':', '+']) {
                Some(i) => (&name[..i], None, Some(&name[i + 1..])),
                None => (name, None, None),
            }
        };
        let info = registry.iter().find(|m| m.name == base).ok_or_else(|| {
            MethodError::new(
                name,
                format!(
                    "unknown method '{name}': choose one of {}, or rgn-tpr@DIR (a model folder from `gapless train`)",
                    registry.iter().map(|m| m.name).filter(|n| !n.contains('@')).collect::<Vec<_>>().join(", ")
                ),
            )
        })?;
        let options = match rest {
            Some(r) => Options::parse(r).map_err(|e| MethodError::new(name, format!("method '{name}': {e}")))?,
            None => Options::default(),
        };
        Ok(MethodSpec { name: name.to_string(), info, dir, options })
    }

    /// The fill this name stands for. Loading a learned fill's weights can fail.
    pub fn build(&self, ctx: &BuildContext) -> Result<Box<dyn FillMethod>, MethodError> {
        let mut o = self.options.clone();
        // learned fills and auto take `bones` as one of their settings; every other method as a post-process
        let bones = if self.info.own_bones() { None } else { o.switch("bones", "nobones") };
        let weighted = if self.info.own_bones() { None } else { o.switch("weighted", "noweighted") };
        let share = fill::bones::Share::asked(weighted, bones == Some(true))
            .map_err(|e| MethodError::new(&self.name, format!("method '{}': {e}", self.name)))?;
        let m = (self.info.build)(&mut o, ctx, self.dir.as_deref())
            .map_err(|e| MethodError::new(&self.name, format!("{}: {e}", self.name)))?;
        if let Some(bad) = o.leftover() {
            let takes = if self.info.options.is_empty() {
                "it takes none but bones (and with it weighted / noweighted)".to_string()
            } else {
                let own: Vec<&str> = self.info.options.iter().map(|d| d.syntax).collect();
                format!("it takes {}{}", own.join(", "), if self.info.own_bones() { "" } else { ", bones, weighted" })
            };
            return Err(MethodError::new(
                &self.name,
                format!("method '{}': unknown option '{bad}' ({takes})", self.name),
            ));
        }
        Ok(match bones {
            Some(true) => Box::new(fill::bones::BoneProjected { inner: m, sweeps: fill::bones::SWEEPS, share }),
            _ => m,
        })
    }
}

/// The registered method names (rgn-tpr@DIR as written).
pub fn names() -> impl Iterator<Item = &'static str> {
    METHODS.iter().map(|m| m.name)
}

/// Parse and build a method name with the default context.
pub fn by_name(name: &str) -> Result<Box<dyn FillMethod>, MethodError> {
    build_named(name, &BuildContext::default())
}

/// The method a name stands for, built in `ctx`.
fn build_named(name: &str, ctx: &BuildContext) -> Result<Box<dyn FillMethod>, MethodError> {
    MethodSpec::parse(name)?.build(ctx)
}

/// The model folder a learned name stands for, and its overrides; None for
/// classical names and adapt-to-take (whose network is made per take).
pub fn model_dir(spec: &MethodSpec) -> Option<PathBuf> {
    match spec.info.name {
        "rgn-tpr" => Some(model::shipped_dir()),
        "rgn-tpr-plus" => Some(model::shipped_plus_dir()),
        "rgn-tpr@DIR" => spec.dir.clone(),
        _ => None,
    }
}

/// The markdown table of methods and their options (the README's, and
/// `gapless methods`).
pub fn markdown_table() -> String {
    markdown_table_of(METHODS)
}

fn markdown_table_of(registry: &[MethodInfo]) -> String {
    let mut s = String::from("| method | what it does | options |\n|---|---|---|\n");
    for m in registry {
        let opts: Vec<String> = m.options.iter().map(|o| format!("`{}`: {}", o.syntax, o.what)).collect();
        s.push_str(&format!("| `{}` | {} | {} |\n", m.name, m.summary, opts.join("; ")));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_once_and_bad_options_are_named() {
        assert!(by_name("linear").is_ok());
        assert!(by_name("pca-seeded+bones").is_ok());
        assert!(by_name("pca:short=8+continuity").is_ok());
        assert!(by_name("adapt-to-take:30+margin=0.25+shaped").is_ok());
        assert!(by_name("adapt-to-take:steps=200").is_ok());
        assert!(by_name("adapt-to-take:steps=200+seed=7").is_ok());
        // each bad name's error names what is wrong with it
        for (name, says) in [
            ("pca:short=x", "short=x"),
            ("spline:wobble", "unknown option 'wobble'"),
            ("adapt-to-take:abc", "'abc'"),
            ("adapt-to-take:-3", "positive"),
            ("adapt-to-take:seed=-2", "seed=-2"),
            ("adapt-to-take:30+steps=200", "not both"),
            ("adapt-to-take:seconds=30+steps=200", "not both"),
            ("adapt-to-take:seconds=30+20", "one time budget"),
            ("adapt-to-take:steps=2.5", "steps=2.5"),
            ("adapt-to-take:margin=-1", "margin=-1"),
            ("adapt-to-take:lr=0", "lr=0"),
            ("adapt-to-take:lr=-1", "lr=-1"),
            ("adapt-to-take:from=", "name a model folder"),
        ] {
            let e = by_name(name).err().unwrap_or_else(|| panic!("{name} is refused")).to_string();
            assert!(e.contains(says), "{name}: {e}");
        }
        let e = by_name("nope").err().unwrap().to_string();
        assert!(e.contains("unknown method 'nope'") && e.contains("pca-seeded"), "{e}");
        let e = by_name("rgn-tpr@").err().unwrap().to_string();
        assert!(e.contains("model folder"), "{e}");
        // a learned candidate asked for by folder must load (here the ':' is not an option separator)
        let e = by_name("auto:learned=assets/lso/rgn_tpr_plus:margin=0").err().unwrap().to_string();
        assert!(e.contains("learned=") && e.contains("rgn_tpr_plus:margin=0"), "{e}");
        assert!(by_name("auto:learned=assets/lso/rgn_tpr_plus+margin=0").is_ok());
        // bones: auto and the learned fills take it themselves, the fine-tune not at all
        assert!(by_name("auto:nobones").is_ok() && by_name("rgn-tpr-plus:nobones").is_ok());
        let e = by_name("adapt-to-take:nobones").err().unwrap().to_string();
        assert!(e.contains("unknown option 'nobones'"), "{e}");
        // how a projection shares a bone: with bones on a post-process, and on auto and the learned fills
        for name in
            ["pca-seeded+bones+noweighted", "pca-seeded+bones+weighted", "auto:noweighted", "rgn-tpr-plus:noweighted"]
        {
            assert!(by_name(name).is_ok(), "{name}");
        }
        for name in
            ["linear+noweighted", "auto:nobones+weighted", "rgn-tpr-plus:nobones+noweighted", "rgn-tpr:weighted"]
        {
            let e = by_name(name).err().unwrap().to_string();
            assert!(e.contains("'noweighted'") && e.contains("need 'bones'"), "{name}: {e}");
        }
    }

    /// `auto` projects its whole result on a skeleton take's bones, and
    /// `auto:nobones` leaves it as its candidates filled it.
    #[test]
    fn auto_projects_its_result_unless_told_not_to() {
        let truth = crate::io::read_take(&crate::samples::cmu_amc(), &Default::default()).unwrap();
        let mut take = truth.clone();
        let removed = crate::domain::corrupt::corrupt(&mut take, "occlusion:20".parse().unwrap(), 2);
        let gaps = crate::fill::select_gaps(&take, &Default::default());
        let bone_error = |options: &str| {
            let m = by_name(&format!("auto:nolearned+rounds=1{options}")).unwrap();
            let mut filled = take.clone();
            crate::fill::apply(&mut filled, &crate::fill::fill_quiet(m.as_ref(), &take, &gaps).unwrap());
            crate::eval::score_filled(&take, &filled, &truth, &removed).bone_cm()
        };
        let (projected, plain) = (bone_error(""), bone_error("+nobones"));
        assert!(projected < 0.5 * plain, "bone-length deviation {projected} cm projected, {plain} cm not");
    }

    /// `auto:mean` probes the mean of the learned fill and projected PCA
    /// beside them; without it that candidate is not there.
    #[test]
    fn auto_mean_adds_the_average_of_the_learned_fill_and_projected_pca() {
        let mut take = crate::io::read_take(&crate::samples::cmu_amc(), &Default::default()).unwrap();
        take.tracks[12].valid[150..190].fill(false);
        let gaps = crate::domain::find_gaps(&take);
        let probed = |options: &str| {
            let m = by_name(&format!("auto:rounds=1{options}")).unwrap();
            let r = crate::fill::fill_quiet(m.as_ref(), &take, &gaps).unwrap();
            r.choices[0].candidates.iter().map(|c| c.0.clone()).collect::<Vec<_>>()
        };
        let mean = "mean(rgn-tpr-plus,pca-seeded+bones)".to_string();
        let with = probed("+mean");
        assert!(with.contains(&mean) && with.contains(&"rgn-tpr-plus".to_string()), "{with:?}");
        assert!(!probed("").contains(&mean));
    }

    /// How a method is added: its own code (here, a fill that holds the
    /// sample before each gap) and one registry entry. Parsing, options,
    /// building and the docs' table then know it with nothing else changed.
    #[test]
    fn a_new_method_is_its_own_code_plus_one_registry_entry() {
        struct HoldBefore;
        impl FillMethod for HoldBefore {
            fn name(&self) -> &'static str {
                "hold-before"
            }
            fn fill(
                &self,
                take: &crate::domain::Take,
                gaps: &[crate::domain::Gap],
                _: &fill::Progress,
            ) -> Result<fill::FillResult, fill::FillError> {
                Ok(fill::interp::hold_all(take, gaps))
            }
        }
        // the one line a new method adds to METHODS
        let entry = MethodInfo {
            name: "hold-before",
            summary: "each gap holds the sample before it",
            options: &[],
            learned: false,
            build: |_, _, _| Ok(Box::new(HoldBefore)),
        };
        let registry: &'static [MethodInfo] = Vec::leak(METHODS.iter().cloned().chain([entry]).collect());

        let spec = MethodSpec::parse_in("hold-before+bones", registry).unwrap();
        let m = spec.build(&BuildContext::default()).unwrap();
        let path = crate::samples::cmu_amc();
        let mut take = crate::io::read_take(&path, &crate::io::ReadOptions::default()).unwrap();
        take.tracks[5].valid[100..120].fill(false);
        let gaps = crate::domain::find_gaps(&take);
        let res = fill::fill_quiet(m.as_ref(), &take, &gaps).unwrap();
        assert_eq!(res.fills.len(), gaps.len());
        let e = MethodSpec::parse_in("hold-before:wobble", registry).unwrap().build(&BuildContext::default());
        assert!(e.err().unwrap().to_string().contains("wobble"));
        assert!(markdown_table_of(registry).contains("| `hold-before` | each gap holds the sample before it |"));
        // and the shipped list does not have it
        assert!(MethodSpec::parse("hold-before").err().unwrap().to_string().contains("unknown method"));
    }

    #[test]
    fn every_registered_method_has_a_summary_and_a_unique_name() {
        let mut seen = std::collections::HashSet::new();
        for m in METHODS {
            assert!(!m.summary.is_empty(), "{}", m.name);
            assert!(seen.insert(m.name), "{} twice", m.name);
        }
        assert!(markdown_table().lines().count() == METHODS.len() + 2);
    }
}
