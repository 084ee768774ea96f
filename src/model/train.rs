//! `gapless train`: RGN-TPR on CMU + HDM05, split by take (one in five held
//! out), with checkpoints and resume, a fixed seed, a CSV log and a manifest.

use super::data::{self, CANONICAL_RATE, Clip};
use super::parts;
use super::rgn_tpr::{self, Config, RgnTpr};
use super::{ModelError, ModelFiles};
use crate::io::{ReadOptions, read_take};
use candle_core::{Device, Tensor};
use candle_nn::{AdamW, Optimizer, ParamsAdamW, VarMap};
use indicatif::{ProgressBar, ProgressStyle};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Debug, Clone)]
pub struct TrainOptions {
    pub data: PathBuf,
    pub out: PathBuf,
    pub minutes: f64,
    pub max_steps: usize,
    pub batch: usize,
    pub seed: u64,
    pub tiny: bool,
    pub variant: rgn_tpr::Variant,
    pub resume: bool,
    pub lr: f64,
    /// Ablations: override the variant's change (1) / change (2).
    pub l2_normalise: Option<bool>,
    pub interpolated_input: Option<bool>,
    /// Ablation: centre windows on their mean instead of removing the root trajectory.
    pub window_mean: bool,
    /// Multiplier of the head's output (see [`Config::output_scale`]).
    pub output_scale: f64,
    /// Stop after reading this many takes per folder (tests).
    pub limit_takes: Option<usize>,
    /// Hold out one take in five, or whole people.
    pub split: SplitKind,
    /// Change (7): train on takes corrupted whole, with their seeded-PCA fill as input.
    pub prior_input: bool,
    /// Other bodies and speeds ([`other_person`]): with change (7) each
    /// corrupted take gets one; otherwise each training take is joined by
    /// [`PEOPLE_PER_TAKE`] such copies.
    pub augment_people: bool,
    /// A share ([`TEMPLATE_LAYOUT_SHARE`]) of the training windows with only
    /// the joints a shipped marker-set template solves onto, as on a marker
    /// take (`--template-layouts`).
    pub template_layouts: bool,
    /// People (subject folders, `cmu/01`) left out of training besides the
    /// split's own held-out people, to choose settings on a person the
    /// network never saw (docs/lopo_settings_notes.md).
    pub also_hold_out: Vec<String>,
    /// Every width of the network times this ([`Config::widened`]; 1 = shipped).
    pub width: f64,
    /// The kinds of mask the training windows get (`--masks`).
    pub masks: data::Masks,
}

/// What was trained on, and how it went.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Manifest {
    pub data: Vec<String>,
    /// How the takes were split (absent in older manifests: by take).
    #[serde(default)]
    pub split: SplitKind,
    pub train_takes: Vec<String>,
    pub held_out_takes: Vec<String>,
    /// Takes of the training people not trained on (subjects split).
    #[serde(default)]
    pub validation_takes: Vec<String>,
    /// People left out of training besides the split's held-out ones.
    #[serde(default)]
    pub also_held_out: Vec<String>,
    pub steps: usize,
    pub batch: usize,
    pub seed: u64,
    pub wall_time_s: f64,
    pub step_time_s: f64,
    pub train_loss: f64,
    /// Held-out loss of the shipped weights (those of the last step: the
    /// held-out takes are never used to pick a checkpoint).
    pub held_out_loss: f64,
    /// The step the shipped weights come from (the last).
    #[serde(default)]
    pub best_step: usize,
    /// Held-out loss at the last step.
    #[serde(default)]
    pub final_held_out_loss: f64,
    /// A network that corrects its input: the held-out loss of that input
    /// alone (linear interpolation, or with change (7) the seeded-PCA prior).
    #[serde(default)]
    pub interpolation_held_out_loss: Option<f64>,
    /// The training takes were given other bodies and speeds (`--augment-people`).
    #[serde(default)]
    pub augment_people: bool,
    /// Some training windows had only a marker-set template's joints (`--template-layouts`).
    #[serde(default)]
    pub template_layouts: bool,
    /// The kinds of mask the training windows had (`--masks`; absent: the mixture).
    #[serde(default, skip_serializing_if = "is_mixture")]
    pub masks: data::Masks,
    pub parameters: usize,
    pub config: Config,
    pub canonical_rate: f64,
}

fn is_mixture(m: &data::Masks) -> bool {
    *m == data::Masks::Mixture
}

impl Manifest {
    /// A model folder's `manifest.json`; an error names the file.
    pub fn load(dir: &Path) -> Result<Manifest, ModelError> {
        let path = ModelFiles::in_dir(dir).manifest;
        let text = std::fs::read_to_string(&path).map_err(|e| ModelError::new(&path, e.to_string()))?;
        serde_json::from_str(&text).map_err(|e| ModelError::new(&path, format!("corrupt manifest: {e}")))
    }
}

/// The takes used, in a fixed order: CMU 01, 02 and HDM05 bd, bk, dg.
pub fn collect_takes(data: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for dir in ["cmu/01", "cmu/02", "hdm05/bd", "hdm05/bk", "hdm05/dg"] {
        let mut files: Vec<PathBuf> = std::fs::read_dir(data.join(dir))
            .map(|rd| {
                rd.flatten()
                    .map(|e| e.path())
                    .filter(|p| p.extension().is_some_and(|x| x.eq_ignore_ascii_case("amc")))
                    .collect()
            })
            .unwrap_or_default();
        files.sort();
        out.extend(files);
    }
    out
}

/// The people the leave-subjects-out split holds out whole (docs/splits.md,
/// written down before any result on it was seen).
pub const HELD_OUT_SUBJECTS: [&str; 2] = ["cmu/02", "hdm05/dg"];

/// How takes are split into training and held-out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum SplitKind {
    /// One take in five (the 5th, 10th, …) held out: unseen takes of seen people.
    #[default]
    Takes,
    /// Every take of [`HELD_OUT_SUBJECTS`] held out: people the network never
    /// saw; of the other people's takes, one in five is kept out of training
    /// too, as the validation takes that settings are chosen on.
    Subjects,
}

/// The subject folder of a take under `data` (`cmu/02` for `cmu/02/02_01.amc`).
pub fn subject_of(data: &Path, take: &Path) -> String {
    let rel = take.strip_prefix(data).unwrap_or(take);
    rel.parent().map(|p| p.to_string_lossy().replace('\\', "/")).unwrap_or_default()
}

/// The takes of a split.
#[derive(Debug, Clone, Default)]
pub struct Split {
    pub train: Vec<PathBuf>,
    /// Takes of the training people kept out of training, to choose settings on
    /// (the subjects split only).
    pub validation: Vec<PathBuf>,
    pub held_out: Vec<PathBuf>,
}

/// Split `takes` (from [`collect_takes`]) under `kind`.
pub fn split(data: &Path, takes: &[PathBuf], kind: SplitKind) -> Split {
    let mut s = Split::default();
    let mut kept = 0;
    for (i, t) in takes.iter().enumerate() {
        match kind {
            SplitKind::Takes if i % 5 == 4 => s.held_out.push(t.clone()),
            SplitKind::Takes => s.train.push(t.clone()),
            SplitKind::Subjects if HELD_OUT_SUBJECTS.contains(&subject_of(data, t).as_str()) => {
                s.held_out.push(t.clone())
            }
            SplitKind::Subjects => {
                kept += 1;
                if kept % 5 == 0 { s.validation.push(t.clone()) } else { s.train.push(t.clone()) }
            }
        }
    }
    s
}

/// Steps between redraws of change (7)'s corrupted takes.
const PRIOR_REFRESH: usize = 2000;
/// Copies of each training take with another body and speed, with `--augment-people`.
pub const PEOPLE_PER_TAKE: usize = 2;

/// Change (7)'s training clips: each take corrupted as a whole by a protocol
/// drawn from the mix users hit (the `gapless corrupt` protocols, at random
/// levels), filled by seeded PCA exactly as the fill fills a take, and cut
/// into canonical-rate clips, one per phase. With `people`, each take first
/// gets another body and speed ([`other_person`]).
pub fn prior_clips(takes: &[crate::domain::Take], rng: &mut StdRng, people: bool) -> Result<Vec<Clip>, String> {
    use crate::domain::corrupt::{Protocol, corrupt};
    use crate::fill::{self, Edges, FillOptions};
    let mut clips = Vec::new();
    for take in takes {
        let truth = if people { other_person(take, rng) } else { take.clone() };
        let n = truth.frames();
        let protocol = match rng.random_range(0..3) {
            0 => Protocol::Random { percent: rng.random_range(10.0..40.0) },
            1 => Protocol::Continuous {
                frames: ((rng.random_range(500.0..2000.0) * n as f64 / 2000.0) as usize).max(100.min(n)),
            },
            _ => Protocol::Occlusion { percent: rng.random_range(5.0..25.0) },
        };
        let mut corrupted = truth.clone();
        corrupt(&mut corrupted, protocol, rng.random());
        let gaps = fill::select_gaps(&corrupted, &FillOptions { edges: Edges::Hold, max_gap: None });
        let res = fill::fill_quiet(&fill::pca::Pca::seeded(), &corrupted, &gaps).map_err(|e| e.to_string())?;
        let mut filled = corrupted.clone();
        fill::apply(&mut filled, &res);
        for phase in 0..data::stride(truth.frame_rate).min(n) {
            clips.push(data::corrupted_clip(&truth, &corrupted, &filled, phase));
        }
    }
    Ok(clips)
}

/// The same motion by another body at another speed: every position scaled
/// by one factor (0.85–1.15), every bone by its own (0.92–1.08) along its
/// direction, and time resampled by 0.8–1.25 (linear interpolation). The
/// skeleton's channels no longer match, so the copy has none (the prior and
/// the masks need only positions).
pub fn other_person(take: &crate::domain::Take, rng: &mut StdRng) -> crate::domain::Take {
    let mut out = take.clone();
    out.skeleton = None;
    let parents = take.skeleton.as_ref().map(|s| s.track_parents()).unwrap_or_else(|| vec![None; take.tracks.len()]);
    let global = rng.random_range(0.85..1.15);
    let bone: Vec<f64> = (0..take.tracks.len()).map(|_| rng.random_range(0.92..1.08)).collect();
    // parents before children
    let mut order = Vec::new();
    let mut done = vec![false; parents.len()];
    while order.len() < parents.len() {
        let before = order.len();
        for i in 0..parents.len() {
            if !done[i] && parents[i].is_none_or(|p| done[p]) {
                done[i] = true;
                order.push(i);
            }
        }
        if order.len() == before {
            // a cycle cannot come from a skeleton; scale the rest as roots
            order.extend((0..parents.len()).filter(|&i| !done[i]));
            break;
        }
    }
    for f in 0..take.frames() {
        for &i in &order {
            let p = &take.tracks[i].positions[f];
            out.tracks[i].positions[f] = match parents[i] {
                Some(pa) => out.tracks[pa].positions[f] + (*p - take.tracks[pa].positions[f]) * global * bone[i],
                None => *p * global,
            };
        }
    }
    let r = rng.random_range(0.8..1.25);
    let n = take.frames();
    let m = (((n - 1) as f64 / r).floor() as usize + 1).max(1);
    for t in out.tracks.iter_mut() {
        let (pos, val) = (t.positions.clone(), t.valid.clone());
        t.positions = (0..m)
            .map(|k| {
                let x = k as f64 * r;
                let a = (x.floor() as usize).min(n - 1);
                let b = (a + 1).min(n - 1);
                pos[a].lerp(pos[b], x - a as f64)
            })
            .collect();
        t.valid = (0..m).map(|k| val[((k as f64 * r).round() as usize).min(n - 1)]).collect();
    }
    out
}

fn rel(data: &Path, p: &Path) -> String {
    p.strip_prefix(data).unwrap_or(p).display().to_string()
}

/// The share of training windows given a template's layout with `--template-layouts`
/// (a quarter, set before any run: most windows keep the whole body).
pub const TEMPLATE_LAYOUT_SHARE: f64 = 0.25;

/// Per shipped marker-set template, which of the layout's joints its solved
/// skeleton has (its hierarchy's tracks, which have the layout's names).
fn template_layouts(names: &[String]) -> Result<Vec<Vec<bool>>, String> {
    let templates = crate::domain::markers::shipped().map_err(|e| e.to_string())?;
    Ok(templates.iter().map(|t| names.iter().map(|n| t.hierarchy.iter().any(|h| h.track == *n)).collect()).collect())
}

/// A batch as tensors: x, m, truth, and the entries scored (0 where a
/// window's template layout lacks the joint). With `layouts`, a share of the
/// windows ([`TEMPLATE_LAYOUT_SHARE`]) gets one of them, drawn at random.
#[allow(clippy::too_many_arguments)] // the sampler's inputs, each used once
fn batch(
    rng: &mut StdRng,
    clips: &[Clip],
    weights: &[f64],
    cfg: &Config,
    n: usize,
    mirror: &[usize],
    pairs: &[(usize, usize)],
    augment: bool,
    layouts: &[Vec<bool>],
    masks: data::Masks,
    dev: &Device,
) -> candle_core::Result<(Tensor, Tensor, Tensor, Tensor)> {
    let (t, j) = (cfg.window, cfg.joints);
    let total: f64 = weights.iter().sum();
    let (mut xs, mut ms, mut ts, mut ks) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for _ in 0..n {
        let mut r = rng.random::<f64>() * total;
        let mut ci = 0;
        while ci + 1 < clips.len() && r > weights[ci] {
            r -= weights[ci];
            ci += 1;
        }
        let clip = &clips[ci];
        let start = rng.random_range(0..=clip.frames.len() - t);
        let present = (!layouts.is_empty() && rng.random::<f64>() < TEMPLATE_LAYOUT_SHARE)
            .then(|| layouts[rng.random_range(0..layouts.len())].as_slice());
        let s = data::sample(rng, clip, start, Some(mirror), pairs, augment, present, masks, cfg);
        xs.extend(s.x);
        ms.extend(s.m);
        ts.extend(s.truth);
        ks.extend(s.known);
    }
    Ok((
        Tensor::from_vec(xs, (n, t, j, 3), dev)?,
        Tensor::from_vec(ms, (n, t, j), dev)?,
        Tensor::from_vec(ts, (n, t, j, 3), dev)?,
        Tensor::from_vec(ks, (n, t, j), dev)?,
    ))
}

/// Train a model into `opts.out`; an error names the file or folder it concerns.
pub fn train(opts: &TrainOptions) -> Result<Manifest, ModelError> {
    train_into(opts).map_err(ModelError::plain)
}

fn train_into(opts: &TrainOptions) -> Result<Manifest, String> {
    let e = |e: candle_core::Error| e.to_string();
    let dev = Device::Cpu;
    if !(opts.width > 0.0 && opts.width.is_finite()) {
        return Err(format!("--width {}: must be a positive number", opts.width));
    }
    let all = collect_takes(&opts.data);
    if all.is_empty() {
        return Err(format!("{}: no CMU/HDM05 .amc takes found", opts.data.display()));
    }
    let Split { train: mut train_p, held_out: mut held_p, validation } = split(&opts.data, &all, opts.split);
    for person in &opts.also_hold_out {
        if !all.iter().any(|t| subject_of(&opts.data, t) == *person) {
            return Err(format!("{}: no takes of {person} to hold out", opts.data.display()));
        }
    }
    train_p.retain(|t| !opts.also_hold_out.contains(&subject_of(&opts.data, t)));
    if let Some(n) = opts.limit_takes {
        train_p.truncate(n);
        held_p.truncate(n.div_ceil(4));
    }
    let pb = ProgressBar::new((train_p.len() + held_p.len()) as u64);
    pb.set_style(
        ProgressStyle::with_template("reading takes [{bar:40}] {pos}/{len}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let read_takes = |paths: &[PathBuf]| -> Result<Vec<crate::domain::Take>, String> {
        let mut takes = Vec::new();
        for p in paths {
            takes.push(read_take(p, &ReadOptions::default()).map_err(|e| e.to_string())?);
            pb.inc(1);
        }
        Ok(takes)
    };
    let train_takes = read_takes(&train_p)?;
    let held_takes = read_takes(&held_p)?;
    pb.finish_and_clear();
    let first = train_takes.first().cloned().ok_or("no training takes")?;
    let names: Vec<String> = first.tracks.iter().map(|t| t.name.clone()).collect();
    let parents = first.skeleton.as_ref().ok_or("training takes need a skeleton")?.track_parents();
    let layout = parts::derive(&names, &parents).map_err(|e| e.to_string())?;
    let part_size = layout.parts[0].len();
    let base = if opts.tiny { Config::tiny(names.len(), part_size) } else { Config::base(names.len(), part_size) };
    let mut cfg = base.widened(opts.width);
    cfg.variant = opts.variant;
    cfg.l2_normalise = opts.l2_normalise;
    cfg.interpolated_input = opts.interpolated_input;
    cfg.prior_input = opts.prior_input.then_some(true);
    cfg.output_scale = opts.output_scale;
    if opts.window_mean {
        cfg.normalisation = rgn_tpr::Normalisation::WindowMean;
    }
    let bones: Vec<(usize, usize)> = parents.iter().enumerate().filter_map(|(c, p)| p.map(|p| (c, p))).collect();
    let mirror = parts::mirror_map(&layout, names.len());
    let layouts = if opts.template_layouts { template_layouts(&names)? } else { Vec::new() };
    let idx = |n: &str| names.iter().position(|x| x == n);
    let pairs: Vec<(usize, usize)> =
        [("lradius", "lwrist"), ("rradius", "rwrist")].iter().filter_map(|(a, b)| Some((idx(a)?, idx(b)?))).collect();
    // change (7): clips of takes corrupted whole, with their prior; redrawn every PRIOR_REFRESH steps
    let make_clips = |takes: &[crate::domain::Take], rng: &mut StdRng, augment: bool| -> Result<Vec<Clip>, String> {
        let clips = if cfg.prior_input() {
            prior_clips(takes, rng, augment && opts.augment_people)?
        } else {
            let mut clips = Vec::new();
            for t in takes {
                clips.push(data::clip_from_take(t, 0));
                if augment && opts.augment_people {
                    clips.extend((0..PEOPLE_PER_TAKE).map(|_| data::clip_from_take(&other_person(t, rng), 0)));
                }
            }
            clips
        };
        Ok(clips.into_iter().filter(|c| c.frames.len() >= cfg.window).collect())
    };
    let mut bank_rng = StdRng::seed_from_u64(opts.seed.wrapping_mul(7919));
    let mut train_clips = make_clips(&train_takes, &mut bank_rng, true)?;
    let held_clips = make_clips(&held_takes, &mut StdRng::seed_from_u64(999), false)?;
    if train_clips.is_empty() || held_clips.is_empty() {
        return Err("no takes long enough for one window".into());
    }
    let clip_weights =
        |clips: &[Clip]| -> Vec<f64> { clips.iter().map(|c| (c.frames.len() - cfg.window + 1) as f64).collect() };
    let mut weights = clip_weights(&train_clips);
    let held_w = clip_weights(&held_clips);

    std::fs::create_dir_all(&opts.out).map_err(|e| format!("{}: {e}", opts.out.display()))?;
    let files = ModelFiles::in_dir(&opts.out);
    let mut varmap = VarMap::new();
    // the initial weights from the run's seed, so a run can be repeated
    let vb = super::seeded_init::SeededInit::builder(&varmap, opts.seed, &dev);
    let model = RgnTpr::load(vb, &cfg, &layout).map_err(e)?;
    let mut step = 0usize;
    let mut elapsed_before = 0.0;
    if opts.resume && files.checkpoint.exists() {
        varmap.load(&files.checkpoint).map_err(e)?;
        let st: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&files.checkpoint_state).map_err(|e| e.to_string())?)
                .map_err(|e| e.to_string())?;
        step = st["step"].as_u64().unwrap_or(0) as usize;
        elapsed_before = st["wall_time_s"].as_f64().unwrap_or(0.0);
        eprintln!("resuming from step {step}");
    }
    let params: usize = varmap.all_vars().iter().map(|v| v.elem_count()).sum();
    let mut opt = AdamW::new(varmap.all_vars(), ParamsAdamW { lr: opts.lr, weight_decay: 1e-4, ..Default::default() })
        .map_err(e)?;
    let mut rng = StdRng::seed_from_u64(opts.seed.wrapping_add(step as u64));
    // a fixed held-out set of windows and masks
    let mut hrng = StdRng::seed_from_u64(999);
    let held_batches: Vec<(Tensor, Tensor, Tensor, Tensor)> = (0..4)
        .map(|_| {
            batch(&mut hrng, &held_clips, &held_w, &cfg, 16, &mirror, &pairs, false, &[], data::Masks::Mixture, &dev)
        })
        .collect::<candle_core::Result<_>>()
        .map_err(e)?;
    let held_loss = |model: &RgnTpr| -> Result<f64, String> {
        let mut s = 0.0;
        for (x, m, t, _) in &held_batches {
            let rec = model.reconstruct(x, m).map_err(e)?;
            let (l, _, _) = rgn_tpr::loss(&rec, t, m, &bones, 1.0).map_err(e)?;
            s += l.to_scalar::<f32>().map_err(e)? as f64;
        }
        Ok(s / held_batches.len() as f64)
    };
    let interpolation_loss = if cfg.predicts_correction() {
        // an untrained correcting network returns its input: the interpolation's (or prior's) loss
        let fresh =
            RgnTpr::load(super::seeded_init::SeededInit::builder(&VarMap::new(), opts.seed, &dev), &cfg, &layout)
                .map_err(e)?;
        let l = held_loss(&fresh)?;
        eprintln!("held-out loss of the untrained network (= its interpolated or prior input): {l:.6}");
        Some(l)
    } else {
        None
    };
    // the metadata first, so checkpoints are usable while training runs
    let meta = super::ModelMeta {
        config: cfg.clone(),
        layout: layout.clone(),
        track_names: names.clone(),
        canonical_rate: CANONICAL_RATE,
        fill: super::FillSettings::chosen(cfg.variant),
    };
    std::fs::write(&files.meta, serde_json::to_string_pretty(&meta).map_err(|e| e.to_string())?)
        .map_err(|e| e.to_string())?;
    let log_exists = files.log.exists() && opts.resume;
    let mut log = std::fs::OpenOptions::new()
        .create(true)
        .append(log_exists)
        .write(true)
        .truncate(!log_exists)
        .open(&files.log)
        .map_err(|e| e.to_string())?;
    if !log_exists {
        writeln!(log, "step,elapsed_s,train_loss,train_rec,train_bone,held_out_loss,train_interpolation_loss")
            .map_err(|e| e.to_string())?;
    }
    let start = Instant::now();
    let budget = opts.minutes * 60.0;
    let bar = ProgressBar::new(opts.max_steps as u64);
    bar.set_style(
        ProgressStyle::with_template("train [{bar:40}] {pos}/{len} {msg} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_position(step as u64);
    let (mut avg, mut avg_rec, mut avg_bone, mut navg) = (0.0, 0.0, 0.0, 0.0);
    // interpolated-input models: their input's loss on the same batches, to see the gain
    let mut avg_interp = 0.0;
    let mut last_train = f64::NAN;
    let mut last_held = f64::NAN;
    let save = |varmap: &VarMap, step: usize, wall: f64| -> Result<(), String> {
        varmap.save(&files.checkpoint).map_err(e)?;
        std::fs::write(&files.checkpoint_state, serde_json::json!({"step": step, "wall_time_s": wall}).to_string())
            .map_err(|e| e.to_string())
    };
    while step < opts.max_steps && start.elapsed().as_secs_f64() < budget {
        // linear warm-up over 100 steps, then cosine decay to 10 % over the planned steps
        let frac = step as f64 / opts.max_steps as f64;
        let warm = ((step + 1) as f64 / 100.0).min(1.0);
        opt.set_learning_rate(opts.lr * warm * (0.1 + 0.9 * 0.5 * (1.0 + (std::f64::consts::PI * frac).cos())));
        if cfg.prior_input() && step > 0 && step.is_multiple_of(PRIOR_REFRESH) {
            train_clips = make_clips(&train_takes, &mut bank_rng, true)?;
            weights = clip_weights(&train_clips);
        }
        let (x, m, t, known) = batch(
            &mut rng,
            &train_clips,
            &weights,
            &cfg,
            opts.batch,
            &mirror,
            &pairs,
            true,
            &layouts,
            opts.masks,
            &dev,
        )
        .map_err(e)?;
        let rec = model.reconstruct(&x, &m).map_err(e)?;
        // a template layout's absent joints count for nothing (without layouts, the paper's loss as it was)
        let known = opts.template_layouts.then_some(&known);
        let (l, lr_, lb) = rgn_tpr::loss_known(&rec, &t, &m, known, &bones, 1.0).map_err(e)?;
        opt.backward_step(&l).map_err(e)?;
        if cfg.predicts_correction() {
            avg_interp +=
                rgn_tpr::loss(&x, &t, &m, &bones, 1.0).and_then(|r| r.0.to_scalar::<f32>()).map_err(e)? as f64;
        }
        step += 1;
        avg += l.to_scalar::<f32>().map_err(e)? as f64;
        avg_rec += lr_.to_scalar::<f32>().map_err(e)? as f64;
        avg_bone += lb.to_scalar::<f32>().map_err(e)? as f64;
        navg += 1.0;
        bar.set_position(step as u64);
        if step.is_multiple_of(50) || step == opts.max_steps {
            let held = if step.is_multiple_of(250) || step == opts.max_steps { Some(held_loss(&model)?) } else { None };
            last_train = avg / navg;
            if let Some(h) = held {
                last_held = h;
            }
            let wall = elapsed_before + start.elapsed().as_secs_f64();
            writeln!(
                log,
                "{step},{wall:.1},{:.6},{:.6},{:.6},{},{}",
                last_train,
                avg_rec / navg,
                avg_bone / navg,
                held.map_or(String::new(), |h| format!("{h:.6}")),
                if cfg.predicts_correction() { format!("{:.6}", avg_interp / navg) } else { String::new() }
            )
            .map_err(|e| e.to_string())?;
            bar.set_message(format!("loss {last_train:.5} held-out {last_held:.5}"));
            (avg, avg_rec, avg_bone, navg, avg_interp) = (0.0, 0.0, 0.0, 0.0, 0.0);
            if held.is_some() {
                save(&varmap, step, wall)?;
                // usable weights while training runs; the held-out loss only reports
                varmap.save(&files.weights).map_err(e)?;
            }
        }
    }
    bar.finish_and_clear();
    let wall = elapsed_before + start.elapsed().as_secs_f64();
    last_held = held_loss(&model)?;
    if last_train.is_nan() {
        // nothing trained in this run (a resume at its last step): the log has it
        last_train =
            super::plot::read_log(&files.log)?.iter().rev().find(|r| r.0 as usize <= step).map_or(f64::NAN, |r| r.1);
    }
    save(&varmap, step, wall)?;
    varmap.save(&files.weights).map_err(e)?;
    let manifest = Manifest {
        data: vec!["CMU 01, 02".into(), "HDM05 bd, bk, dg".into()],
        split: opts.split,
        train_takes: train_p.iter().map(|p| rel(&opts.data, p)).collect(),
        held_out_takes: held_p.iter().map(|p| rel(&opts.data, p)).collect(),
        validation_takes: validation.iter().map(|p| rel(&opts.data, p)).collect(),
        also_held_out: opts.also_hold_out.clone(),
        steps: step,
        batch: opts.batch,
        seed: opts.seed,
        wall_time_s: wall,
        step_time_s: if step > 0 { wall / step as f64 } else { 0.0 },
        train_loss: last_train,
        held_out_loss: last_held,
        best_step: step,
        final_held_out_loss: last_held,
        interpolation_held_out_loss: interpolation_loss,
        augment_people: opts.augment_people,
        template_layouts: opts.template_layouts,
        masks: opts.masks,
        parameters: params,
        config: cfg.clone(),
        canonical_rate: CANONICAL_RATE,
    };
    std::fs::write(&files.manifest, serde_json::to_string_pretty(&manifest).map_err(|e| e.to_string())?)
        .map_err(|e| e.to_string())?;
    Ok(manifest)
}
