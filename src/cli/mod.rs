//! The `gapless` command line: every failure prints `error: <file>: <what>`
//! and exits 1; nothing is written unless the command succeeds.

use crate::domain::corrupt::{Protocol, corrupt};
use crate::domain::{GapStats, LengthUnit, Take, find_gaps};
use crate::fill::{self, Edges, FillOptions, Progress};
use crate::io::{self, ReadOptions};
use crate::methods;
use crate::model::train::SplitKind;
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;

#[derive(Parser)]
#[command(name = "gapless", version, about = "Fill gaps in motion-capture takes")]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(clap::Args, Clone)]
struct ReadArgs {
    /// ASF skeleton for an AMC file (default: the .asf beside it)
    #[arg(long)]
    skeleton: Option<PathBuf>,
    /// Length unit of BVH files: mm, cm, m or in (BVH does not say)
    #[arg(long, default_value = "cm")]
    bvh_unit: String,
}

/// How a marker take becomes a skeleton when it is written as BVH.
#[derive(clap::Args, Clone)]
struct SolveArgs {
    /// Marker-set template for a marker take written as BVH (default: detected from the labels)
    #[arg(long)]
    template: Option<String>,
    /// A static trial to calibrate the marker set on (default: the take's own frames)
    #[arg(long = "static")]
    static_trial: Option<PathBuf>,
    /// Measure each marker's offset again in the solved skeleton and solve once more: a lower residual (as
    /// kinematic:refit, it filled worse on a take none of the choices saw: docs/solve_refit_notes.md)
    #[arg(long)]
    refit: bool,
    /// The solve's IK fits the markers by the sum of their distances to this power: 2 is least squares, more
    /// weighs the worst-fitted markers more, for a lower largest residual (4, the default, was adopted by its
    /// rule: docs/solve_power_notes.md)
    #[arg(long, value_parser = crate::domain::solve::parse_power, default_value_t = crate::domain::solve::SOLVE_POWER)]
    power: f64,
    /// Where a segment's four or more markers do not fit rigidly within this many mm in a frame, set aside the
    /// marker whose leaving-out lets the others fit closest, if it is that far from where they put it (a ghost
    /// or a swapped label); `none` uses every sample (30, the default, was adopted by its rule:
    /// docs/solve_reject_notes.md)
    #[arg(
        long,
        value_parser = |t: &str| crate::domain::solve::parse_reject(t).map(Reject),
        default_value_t = Reject(crate::domain::solve::SOLVE_REJECT_MM)
    )]
    reject: Reject,
}

/// `--reject`'s value: a distance in mm, or none (clap reads an `Option` field as an optional flag).
#[derive(Clone, Copy, Debug)]
struct Reject(Option<f64>);

impl std::fmt::Display for Reject {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0 {
            Some(mm) => write!(f, "{mm}"),
            None => f.write_str("none"),
        }
    }
}

impl SolveArgs {
    fn options(&self, read: &ReadArgs) -> Result<crate::domain::solve::SolveOptions, CliError> {
        let static_trial = match &self.static_trial {
            Some(p) => Some(read_take(p, read)?),
            None => None,
        };
        Ok(crate::domain::solve::SolveOptions {
            template: self.template.clone(),
            static_trial,
            refit: self.refit,
            power: self.power,
            reject: self.reject.0,
        })
    }
}

impl ReadArgs {
    fn options(&self) -> Result<ReadOptions, String> {
        let unit = LengthUnit::parse(&self.bvh_unit).ok_or_else(|| format!("unknown unit '{}'", self.bvh_unit))?;
        Ok(ReadOptions { skeleton: self.skeleton.clone(), bvh_unit: Some(unit) })
    }
}

#[derive(Subcommand)]
enum Command {
    /// Open the editor (on the bundled sample when no file is given)
    Edit { file: Option<PathBuf> },
    /// Describe a take: format, frames, rate, tracks, missing data, gaps
    Info {
        file: PathBuf,
        /// One JSON object instead of text
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        read: ReadArgs,
    },
    /// Fill gaps and write the result (format from OUT's extension)
    Fill {
        input: PathBuf,
        #[arg(short, long)]
        output: PathBuf,
        /// A fill method (`gapless methods` lists them and their options)
        #[arg(long, default_value = "linear")]
        method: String,
        /// Only fill gaps up to this many frames
        #[arg(long)]
        max_gap: Option<usize>,
        /// Gaps at the start or end of a track: leave them, or hold the nearest sample
        #[arg(long, value_enum, default_value_t = Edges::Leave)]
        edges: Edges,
        /// Allow OUT to be the input file
        #[arg(long)]
        in_place: bool,
        /// Fine-tune the learned fill on this take first (any skeleton or marker set)
        #[arg(long)]
        adapt: bool,
        /// A time budget in seconds for --adapt, instead of its default step count
        #[arg(long, requires = "adapt")]
        adapt_seconds: Option<f64>,
        /// Write a per-gap table here (CSV): track, frames, method, expected error (cm; `auto` measures it)
        #[arg(long)]
        report: Option<PathBuf>,
        /// Also write a C3D's force plates here as ground reaction forces, OpenSim's .mot (the external loads
        /// of the TRC of the same take: same axes and times)
        #[arg(long)]
        forces: Option<PathBuf>,
        #[command(flatten)]
        read: ReadArgs,
        #[command(flatten)]
        solve: SolveArgs,
    },
    /// Convert between BVH, ASF/AMC, C3D and TRC
    Convert {
        input: PathBuf,
        #[arg(short, long)]
        output: PathBuf,
        #[arg(long)]
        in_place: bool,
        /// Also write a C3D's force plates here as ground reaction forces, OpenSim's .mot (the external loads
        /// of the TRC of the same take: same axes and times)
        #[arg(long)]
        forces: Option<PathBuf>,
        #[command(flatten)]
        read: ReadArgs,
        #[command(flatten)]
        solve: SolveArgs,
    },
    /// Train RGN-TPR on CMU 01/02 + HDM05 bd/bk/dg (one take in five held out)
    Train {
        /// The data folder (with cmu/ and hdm05/)
        #[arg(long, default_value = "../shared/data")]
        data: PathBuf,
        /// Where the weights, metadata, manifest and log go
        #[arg(long, default_value = "assets/rgn_tpr")]
        out: PathBuf,
        /// Wall-clock budget
        #[arg(long, default_value_t = 100.0)]
        minutes: f64,
        #[arg(long, default_value_t = 20_000)]
        steps: usize,
        #[arg(long, default_value_t = 16)]
        batch: usize,
        /// Seeds the initial weights, the windows and the masks: a run stopped by --steps (not
        /// --minutes, and not resumed) gives one network per seed
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long, default_value_t = 1e-3)]
        lr: f64,
        /// The tiny configuration (trains in seconds; for tests)
        #[arg(long)]
        tiny: bool,
        /// Train the rgn-tpr-plus variant instead of the paper's network
        #[arg(long)]
        plus: bool,
        /// Continue from the checkpoint in OUT
        #[arg(long)]
        resume: bool,
        /// Ablation: the paper's network with change (1) alone (no l2-normalisation in eq 3.5)
        #[arg(long)]
        no_l2_norm: bool,
        /// Ablation: the paper's network with change (2) alone (interpolated input, predicted correction)
        #[arg(long)]
        interpolated_input: bool,
        /// Ablation: centre each window on its mean instead of removing the root trajectory
        #[arg(long)]
        window_mean: bool,
        /// Ablation (3): multiply the network's output by this (metres per unit); default 1 (metres)
        #[arg(long)]
        output_scale: Option<f64>,
        /// Read at most this many training takes (quick runs)
        #[arg(long)]
        limit_takes: Option<usize>,
        /// Hold out one take in five (`takes`) or whole people, CMU 02 and HDM05 dg (`subjects`)
        #[arg(long, value_enum, default_value_t = SplitKind::Takes)]
        split: SplitKind,
        /// Change (7): missing entries enter as the take's seeded-PCA fill; trains on takes corrupted whole
        #[arg(long)]
        prior_input: bool,
        /// Other bodies (bone lengths, size) and speeds: with --prior-input each corrupted take gets one;
        /// otherwise each training take is joined by two such copies
        #[arg(long)]
        augment_people: bool,
        /// A quarter of the training windows with only the joints of a shipped marker-set template's
        /// skeleton (drawn at random), the others missing throughout and not scored: as on a marker take
        #[arg(long)]
        template_layouts: bool,
        /// Leave these people (subject folders, comma-separated: cmu/01) out of training too
        #[arg(long, value_delimiter = ',')]
        also_hold_out: Vec<String>,
        /// Ablation: every width of the network (joint and part embeddings, model width) times this
        #[arg(long, default_value_t = 1.0)]
        width: f64,
        /// The kinds of mask the training windows get: sparse random entries, whole-joint gaps and
        /// occlusion-like gaps a third each (mixture); no sparse ones (long); the sparse kind for half the
        /// windows (sparse) (docs/lopo_masks_notes.md)
        #[arg(long, value_enum, default_value_t = crate::model::data::Masks::Mixture)]
        masks: crate::model::data::Masks,
    },
    /// Score fills on simulated gaps: RMSE, MPJPE, max error, bone-length deviation, time
    Eval {
        /// Data folder: the training layout (cmu/, hdm05/), or any folder of takes (AMC, BVH, C3D, TRC)
        dir: PathBuf,
        /// random, continuous, occlusion, long (continuous and occlusion), all, or one level such as occlusion:10
        #[arg(long, default_value = "all")]
        protocol: String,
        #[arg(long, default_value = "linear,spline,pca,pca-seeded,rgn-tpr")]
        methods: String,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Only the held-out takes of --split
        #[arg(long)]
        held_out: bool,
        /// Only the training takes of --split
        #[arg(long, conflicts_with = "held_out")]
        training: bool,
        /// Only the validation takes of the subjects split (the training people's takes kept out of
        /// training): where settings are chosen
        #[arg(long, conflicts_with_all = ["held_out", "training"])]
        validation: bool,
        /// Which split --held-out and --training mean: whole people out (CMU 02, HDM05 dg), or one take in five
        #[arg(long, value_enum, default_value_t = SplitKind::Subjects)]
        split: SplitKind,
        /// Frames per take (the paper's sequences are 2000)
        #[arg(long, default_value_t = 2000)]
        max_frames: usize,
        /// Write the markdown report here (and a per-take CSV beside it)
        #[arg(long)]
        out: Option<PathBuf>,
        /// Evaluate on N takes spread evenly over the list (quicker runs)
        #[arg(long)]
        limit: Option<usize>,
        /// A markdown file to put after the header (notes that go with the numbers)
        #[arg(long)]
        notes: Option<PathBuf>,
        /// DIR is a benchmark folder of corrupted cases with their truth and reference fills
        /// (`../shared/bench/cmu-shared`): score our methods on its cases beside the reference
        #[arg(long, conflicts_with_all = ["held_out", "training", "protocol"])]
        bench: bool,
    },
    /// Benchmark the fills on a 2000-frame 31-joint take at 20 % missing, and the readers
    Bench {
        /// Methods to time (linear is always timed: it is the baseline)
        #[arg(long, default_value = "spline,pca,pca-seeded,rgn-tpr")]
        methods: String,
        #[arg(long, default_value_t = 3)]
        repeats: usize,
        /// Only the network timings (forward over a take's windows, one training step)
        #[arg(long)]
        network_only: bool,
    },
    /// List the fill methods and their options (the names `--method` takes)
    Methods,
    /// Plot a training log (CSV) as a PNG of training and held-out loss
    PlotLog {
        csv: PathBuf,
        #[arg(short, long)]
        output: PathBuf,
        #[arg(long, default_value = "RGN-TPR training")]
        title: String,
    },
    /// Simulate missing data on a complete take (writes OUT and OUT.mask.json)
    Corrupt {
        input: PathBuf,
        #[arg(short, long)]
        output: PathBuf,
        /// random:PERCENT, continuous:FRAMES or occlusion:PERCENT
        #[arg(long)]
        protocol: String,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        #[command(flatten)]
        read: ReadArgs,
    },
}

/// Print a line to stdout. A reader that closed the pipe (`gapless info F |
/// head -1`) ends the command quietly with status 0: what it wanted is
/// printed, and every file the command writes was written before it prints.
macro_rules! say {
    ($($t:tt)*) => { emit(format_args!("{}\n", format_args!($($t)*))) };
}

/// [`say!`] without the newline.
macro_rules! say_raw {
    ($($t:tt)*) => { emit(format_args!($($t)*)) };
}

fn emit(args: std::fmt::Arguments) {
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_fmt(args).and_then(|_| out.flush()) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("error: stdout: {e}");
        std::process::exit(1);
    }
}

/// An error for the user: the file it concerns and what went wrong.
pub struct CliError(String);

impl<E: std::fmt::Display> From<E> for CliError {
    fn from(e: E) -> CliError {
        CliError(e.to_string())
    }
}

fn file_err(path: &Path, what: impl std::fmt::Display) -> CliError {
    CliError(format!("{}: {what}", path.display()))
}

pub fn main() -> ExitCode {
    let cli = Cli::parse();
    // the benchmark measures with and without it
    if !matches!(cli.command, Some(Command::Bench { .. })) {
        crate::alloc::keep_freed_memory();
    }
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(CliError(msg)) => {
            eprintln!("error: {msg}");
            ExitCode::from(1)
        }
    }
}

fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        None => Ok(crate::app::run(None)?),
        Some(Command::Edit { file }) => Ok(crate::app::run(file)?),
        Some(Command::Info { file, json, read }) => info(&file, json, &read),
        Some(Command::Fill {
            input,
            output,
            method,
            max_gap,
            edges,
            in_place,
            adapt,
            adapt_seconds,
            report,
            forces,
            read,
            solve,
        }) => {
            let opts = FillOptions { edges, max_gap };
            let method = match (adapt, adapt_seconds) {
                (true, Some(s)) => format!("adapt-to-take:{s}"),
                (true, None) => "adapt-to-take".to_string(),
                (false, _) => method,
            };
            let solve = solve.options(&read)?;
            let extra = Extra { report: report.as_deref(), forces: forces.as_deref() };
            fill_cmd(&input, &output, &method, &opts, in_place, extra, &read, &solve)
        }
        Some(Command::Convert { input, output, in_place, forces, read, solve }) => {
            check_output(&input, &output, in_place)?;
            let take = read_take(&input, &read)?;
            let mot = forces_for(&input, forces.as_deref(), &take)?;
            write(&output, &take, &solve.options(&read)?)?;
            say!("wrote {}", output.display());
            write_forces(mot)
        }
        Some(Command::Train {
            data,
            out,
            minutes,
            steps,
            batch,
            seed,
            lr,
            tiny,
            plus,
            resume,
            no_l2_norm,
            interpolated_input,
            window_mean,
            output_scale,
            limit_takes,
            split,
            prior_input,
            augment_people,
            template_layouts,
            also_hold_out,
            width,
            masks,
        }) => {
            let opts = crate::model::train::TrainOptions {
                data: data.clone(),
                out: out.clone(),
                minutes,
                max_steps: steps,
                batch,
                seed,
                tiny,
                variant: if plus {
                    crate::model::rgn_tpr::Variant::Plus
                } else {
                    crate::model::rgn_tpr::Variant::Paper
                },
                resume,
                lr,
                l2_normalise: no_l2_norm.then_some(false),
                interpolated_input: interpolated_input.then_some(true),
                window_mean,
                output_scale: output_scale.unwrap_or(1.0),
                limit_takes,
                split,
                prior_input,
                augment_people,
                template_layouts,
                also_hold_out,
                width,
                masks,
            };
            let m = crate::model::train::train(&opts).map_err(|e| file_err(&data, e))?;
            say!(
                "trained {} steps in {:.0} s ({:.3} s/step): train loss {:.5}, held-out loss {:.5}; wrote {}",
                m.steps,
                m.wall_time_s,
                m.step_time_s,
                m.train_loss,
                m.held_out_loss,
                out.display()
            );
            Ok(())
        }
        Some(Command::Eval {
            dir,
            protocol,
            methods,
            seed,
            held_out,
            training,
            validation,
            split: kind,
            max_frames,
            out,
            limit,
            notes,
            bench,
        }) => {
            // the notes file and the report go into the report's own "regenerate" line
            let files = format!(
                "{}{}",
                notes.as_ref().map_or(String::new(), |p| format!(" --notes {}", p.display())),
                out.as_ref().map_or(String::new(), |p| format!(" --out {}", p.display()))
            );
            let notes = match notes {
                Some(p) => Some(std::fs::read_to_string(&p).map_err(|e| file_err(&p, e))?),
                None => None,
            };
            if bench {
                return bench_eval_cmd(&dir, &methods, out.as_deref(), notes, &files);
            }
            let split = match (held_out, training, validation) {
                (true, _, _) => Split::HeldOut(kind),
                (_, true, _) => Split::Training(kind),
                (_, _, true) => Split::Validation,
                _ => Split::All,
            };
            eval_cmd(&dir, &protocol, &methods, seed, split, max_frames, out.as_deref(), limit, notes, &files)
        }
        Some(Command::Bench { methods, repeats, network_only }) => {
            if network_only {
                network_bench(repeats)
            } else {
                bench_cmd(&methods, repeats)
            }
        }
        Some(Command::Methods) => {
            say_raw!("{}", methods::markdown_table());
            Ok(())
        }
        Some(Command::PlotLog { csv, output, title }) => {
            crate::model::plot::loss_png(&csv, &output, &title)?;
            say!("wrote {}", output.display());
            Ok(())
        }
        Some(Command::Corrupt { input, output, protocol, seed, read }) => {
            let protocol: Protocol = protocol.parse().map_err(|e| file_err(&input, e))?;
            corrupt_cmd(&input, &output, protocol, seed, &read)
        }
    }
}

fn read_take(path: &Path, read: &ReadArgs) -> Result<Take, CliError> {
    let opts = read.options().map_err(|e| file_err(path, e))?;
    let take = io::read_take(path, &opts)?;
    // what a reader had to decide about a file that disagrees with itself, on every command
    for w in &take.provenance.warnings {
        eprintln!("warning: {}: {w}", path.display());
    }
    Ok(take)
}

fn write(path: &Path, take: &Take, solve: &crate::domain::solve::SolveOptions) -> Result<(), CliError> {
    let r = io::export_take_solving(path, take, solve)?;
    for w in r.warnings {
        eprintln!("warning: {}: {w}", path.display());
    }
    if let Some(s) = r.solve {
        say!("{s}");
    }
    if let Some(ik) = r.ik {
        say!("{}: {ik}", path.display());
    }
    Ok(())
}

/// Refuse to overwrite the input unless asked.
fn check_output(input: &Path, output: &Path, in_place: bool) -> Result<(), CliError> {
    if io::same_file(input, output) && !in_place {
        return Err(file_err(output, "is the input file; pass --in-place to overwrite it"));
    }
    Ok(())
}

/// Everything `info` says, as JSON (the text form prints the same fields).
pub fn info_json(take: &Take) -> serde_json::Value {
    let stats = GapStats::of_take(take);
    let per_track: Vec<_> = take.tracks.iter().map(|t| json!({"name": t.name, "missing": t.missing_count()})).collect();
    json!({
        "file": take.provenance.path,
        "format": take.provenance.format.name(),
        "frames": take.frames(),
        "frame_rate": take.frame_rate,
        "duration_s": take.duration_s(),
        "units": take.provenance.unit.label(),
        "tracks": take.tracks.len(),
        "markers": take.tracks.iter().filter(|t| t.kind.is_marker()).count(),
        "model_outputs": take.tracks.iter().filter(|t| !t.kind.is_marker()).count(),
        "track_names": take.tracks.iter().map(|t| t.name.clone()).collect::<Vec<_>>(),
        "skeleton_joints": take.skeleton.as_ref().map(|s| s.joints.len()),
        "missing_samples": stats.missing_samples,
        "missing_percent": 100.0 * stats.missing_samples as f64 / (take.frames() * take.tracks.iter().filter(|t| t.kind.is_marker()).count()).max(1) as f64,
        "gaps": stats.gaps,
        "longest_gap": stats.longest,
        "gap_histogram": stats.histogram.iter().map(|(k, v)| json!({"frames": k, "gaps": v})).collect::<Vec<_>>(),
        "missing_per_track": per_track,
        "notes": take.provenance.notes,
        "warnings": take.provenance.warnings,
        "filled": take.provenance.filled,
    })
}

fn info(path: &Path, as_json: bool, read: &ReadArgs) -> Result<(), CliError> {
    let take = read_take(path, read)?;
    let j = info_json(&take);
    if as_json {
        say!("{j}");
        return Ok(());
    }
    say!("file:       {}", path.display());
    say!("format:     {}", j["format"].as_str().unwrap_or(""));
    say!("frames:     {} at {} Hz ({:.2} s)", take.frames(), take.frame_rate, take.duration_s());
    say!("units:      {}", take.provenance.unit.label());
    let outputs = take.tracks.iter().filter(|t| !t.kind.is_marker()).count();
    if outputs > 0 {
        say!(
            "tracks:     {} ({} markers, {outputs} model outputs: angles, forces, virtual markers…)",
            take.tracks.len(),
            take.tracks.len() - outputs
        );
    } else {
        say!("tracks:     {}", take.tracks.len());
    }
    if let Some(s) = &take.skeleton {
        say!("skeleton:   {} joints, {} channels", s.joints.len(), s.channel_count());
    }
    let stats = GapStats::of_take(&take);
    say!(
        "missing:    {} samples ({:.2} %) in {} gaps on {} tracks, longest {}",
        stats.missing_samples,
        j["missing_percent"].as_f64().unwrap_or(0.0),
        stats.gaps,
        stats.tracks_with_gaps,
        stats.longest
    );
    say!("gap lengths (frames):");
    for (k, v) in &stats.histogram {
        say!("  {k:>7}: {v}");
    }
    if !take.provenance.filled.is_empty() {
        let mut by: std::collections::BTreeMap<&str, (usize, usize)> = Default::default();
        for r in &take.provenance.filled {
            let e = by.entry(r.method.as_str()).or_default();
            e.0 += 1;
            e.1 += r.len;
        }
        let what: Vec<String> = by.iter().map(|(m, (g, n))| format!("{n} samples in {g} gaps by {m}")).collect();
        say!("filled:     {} (recorded in the file; not measured)", what.join(", "));
    }
    for n in &take.provenance.notes {
        say!("note:       {n}");
    }
    for w in &take.provenance.warnings {
        say!("warning:    {w}");
    }
    Ok(())
}

fn progress_bar(len: u64, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    pb.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {percent}% eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    pb.set_message(what.to_string());
    pb
}

/// The per-gap table of a fill (`fill --report`): one row per filled gap.
pub fn gap_report(take: &Take, method: &str, result: &fill::FillResult) -> String {
    let mut s = String::from("track,first_frame,last_frame,frames,method,expected_error_cm,candidates\n");
    let mut fills: Vec<&fill::GapFill> = result.fills.iter().collect();
    fills.sort_by_key(|f| (f.gap.track, f.gap.start));
    for f in fills {
        let g = f.gap;
        let choice = result.choices.iter().find(|c| c.gap == g);
        let cands = choice
            .map(|c| c.candidates.iter().map(|(m, e)| format!("{m}={e:.3}")).collect::<Vec<_>>().join(" "))
            .unwrap_or_default();
        s.push_str(&format!(
            "{},{},{},{},{},{},{}\n",
            take.tracks[g.track].name,
            take.frame_number(g.start),
            take.frame_number(g.end() - 1),
            g.len,
            choice.map_or(method, |c| c.method.as_str()),
            choice.and_then(|c| c.expected_error_cm).map_or(String::new(), |e| format!("{e:.3}")),
            cands
        ));
    }
    s
}

/// What `fill` writes beside its output: the per-gap table and the forces.
struct Extra<'a> {
    report: Option<&'a Path>,
    forces: Option<&'a Path>,
}

/// The `.mot` of the take's force plates for `--forces PATH` (checked before anything is written), if asked for.
fn forces_for(
    input: &Path,
    path: Option<&Path>,
    take: &Take,
) -> Result<Option<(PathBuf, io::force_plates::MotFile)>, CliError> {
    let Some(p) = path else { return Ok(None) };
    check_output(input, p, false)?;
    // a folder that is not there would fail only after the take's own output is written
    if p.parent().is_some_and(|d| !d.as_os_str().is_empty() && !d.is_dir()) {
        return Err(file_err(p, "its folder does not exist"));
    }
    Ok(Some((p.to_path_buf(), io::force_plates::mot_file(p, take)?)))
}

fn write_forces(mot: Option<(PathBuf, io::force_plates::MotFile)>) -> Result<(), CliError> {
    if let Some((p, m)) = mot {
        io::write_atomic(&p, &m.bytes)?;
        for n in &m.notes {
            eprintln!("note: {n}");
        }
        say!("wrote {}", m.written_to(&p));
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)] // one per command-line option
fn fill_cmd(
    input: &Path,
    output: &Path,
    method: &str,
    opts: &FillOptions,
    in_place: bool,
    extra: Extra,
    read: &ReadArgs,
    solve: &crate::domain::solve::SolveOptions,
) -> Result<(), CliError> {
    check_output(input, output, in_place)?;
    let report_path = extra.report;
    if let Some(r) = report_path {
        check_output(input, r, false)?;
        if extra.forces.is_some_and(|f| io::same_file(f, r)) {
            return Err(file_err(r, "is named for both --report and --forces"));
        }
    }
    let m = methods::by_name(method).map_err(|e| file_err(input, e))?;
    let mut take = read_take(input, read)?;
    let mot = forces_for(input, extra.forces, &take)?;
    let gaps = fill::select_gaps(&take, opts);
    let pb = progress_bar(1000, m.name());
    let cancel = AtomicBool::new(false);
    let report = |f: f32| pb.set_position((f * 1000.0) as u64);
    let result =
        m.fill(&take, &gaps, &Progress { report: &report, cancel: &cancel }).map_err(|e| file_err(input, e))?;
    pb.finish_and_clear();
    let table = report_path.map(|_| gap_report(&take, method, &result));
    fill::apply(&mut take, &result);
    fill::record(&mut take, &result, method);
    write(output, &take, solve)?;
    if let (Some(p), Some(t)) = (report_path, table) {
        io::write_atomic(p, t.as_bytes())?;
    }
    write_forces(mot)?;
    for n in &result.notes {
        eprintln!("note: {n}");
    }
    let left = find_gaps(&take);
    say!(
        "filled {} gaps ({} samples) with {}; {} gaps ({} samples) left; wrote {}",
        result.fills.len(),
        result.samples(),
        m.name(),
        left.len(),
        left.iter().map(|g| g.len).sum::<usize>(),
        output.display()
    );
    Ok(())
}

fn corrupt_cmd(input: &Path, output: &Path, protocol: Protocol, seed: u64, read: &ReadArgs) -> Result<(), CliError> {
    check_output(input, output, false)?;
    match crate::domain::Format::from_path(output) {
        Some(crate::domain::Format::C3d | crate::domain::Format::Trc) => {}
        _ => return Err(file_err(output, "missing data can only be written to .c3d or .trc")),
    }
    let mut take = read_take(input, read)?;
    // a TRC holds no model outputs (the writer leaves them out): neither does the mask's track list
    if crate::domain::Format::from_path(output) == Some(crate::domain::Format::Trc) {
        take.drop_outputs();
    }
    let before = take.missing_samples();
    let gaps = corrupt(&mut take, protocol, seed);
    let mask_path = mask_path(output);
    let mask = json!({
        "source": input.display().to_string(),
        "protocol": protocol.to_string(),
        "seed": seed,
        "frames": take.frames(),
        "tracks": take.tracks.iter().map(|t| t.name.clone()).collect::<Vec<_>>(),
        "removed": gaps.iter().map(|g| [g.track, g.start, g.len]).collect::<Vec<_>>(),
    });
    write(output, &take, &Default::default())?;
    io::write_atomic(&mask_path, serde_json::to_string_pretty(&mask)?.as_bytes())?;
    say!(
        "removed {} samples in {} gaps ({} were already missing); wrote {} and {}",
        take.missing_samples() - before,
        gaps.len(),
        before,
        output.display(),
        mask_path.display()
    );
    Ok(())
}

/// `OUT.mask.json` beside a corrupted output.
pub fn mask_path(output: &Path) -> PathBuf {
    let mut s = output.as_os_str().to_owned();
    s.push(".mask.json");
    PathBuf::from(s)
}

/// Which takes `eval` scores.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Split {
    All,
    HeldOut(SplitKind),
    Training(SplitKind),
    Validation,
}

#[allow(clippy::too_many_arguments)] // one per command-line option
fn eval_cmd(
    dir: &Path,
    protocol: &str,
    methods: &str,
    seed: u64,
    split: Split,
    max_frames: usize,
    out: Option<&Path>,
    limit: Option<usize>,
    notes: Option<String>,
    files: &str,
) -> Result<(), CliError> {
    let protocols = crate::eval::protocols(protocol).map_err(|e| file_err(dir, e))?;
    // the training layout (cmu/, hdm05/), else every take file in the folder
    let layout = crate::model::train::collect_takes(dir);
    let paths: Vec<PathBuf> = match split {
        Split::All if layout.is_empty() => take_files(dir),
        Split::All => layout,
        Split::HeldOut(kind) => crate::model::train::split(dir, &layout, kind).held_out,
        Split::Training(kind) => crate::model::train::split(dir, &layout, kind).train,
        Split::Validation => crate::model::train::split(dir, &layout, SplitKind::Subjects).validation,
    };
    if paths.is_empty() {
        return Err(file_err(dir, "no takes to evaluate"));
    }
    let paths: Vec<PathBuf> = match limit {
        Some(n) if n > 0 && n < paths.len() => (0..n).map(|i| paths[i * paths.len() / n].clone()).collect(),
        _ => paths,
    };
    let mut takes = Vec::new();
    for p in &paths {
        let mut t = io::read_take(p, &ReadOptions::default())?;
        crate::eval::truncate(&mut t, max_frames);
        let name = p.strip_prefix(dir).unwrap_or(p).display().to_string();
        takes.push((name, t));
    }
    let (names, ms) = build_methods(methods, dir)?;
    let total = (protocols.len() * takes.len() * ms.len()) as u64;
    let pb = progress_bar(total, "eval");
    let (rows, skipped) = crate::eval::run(&takes, &ms, &protocols, seed, |msg| {
        pb.set_message(msg.to_string());
        pb.inc(1);
    })
    .map_err(|e| file_err(dir, e))?;
    pb.finish_and_clear();
    let kept: Vec<&(String, Take)> = takes.iter().filter(|(n, _)| rows.iter().any(|r| &r.take == n)).collect();
    let frames: usize = kept.iter().map(|(_, t)| t.frames()).sum();
    let header = format!(
        "Evaluated on {} takes ({} frames{}), seed {seed}, each take cut to its first {max_frames} frames; \
         every method fills the same removed entries (edge gaps included, held where a method leaves them).\n",
        kept.len(),
        frames,
        match split {
            Split::HeldOut(SplitKind::Subjects) => ", every take of the people held out of training (CMU 02, HDM05 dg)",
            Split::HeldOut(SplitKind::Takes) => ", one take in five of the training people, held out of training",
            Split::Training(SplitKind::Subjects) => ", takes of the training people (CMU 01, HDM05 bd, bk)",
            Split::Training(SplitKind::Takes) => ", the takes-split's training takes",
            Split::Validation =>
                ", the validation takes: one in five of the training people's (CMU 01, HDM05 bd, bk), not trained on",
            Split::All => "",
        }
    );
    // a notes file that starts with a `# ` heading gives the report its title
    let (title, notes) = match notes.as_deref().map(|n| n.split_once('\n').unwrap_or((n, ""))) {
        Some((first, rest)) if first.starts_with("# ") => (first.to_string(), Some(rest.trim_start().to_string())),
        _ => ("# Accuracy".to_string(), notes),
    };
    let mut header = format!("{title}\n\n{header}");
    if !skipped.is_empty() {
        header.push_str(&format!("\nLeft out, for every method: {}.\n", skipped.join("; ")));
    }
    if let Some(n) = notes {
        header.push('\n');
        header.push_str(&n);
    }
    header.push_str(&method_notes(&names));
    header.push_str(&format!(
        "\nRegenerate: `gapless eval {} --protocol {protocol} --methods {methods} --seed {seed}{}{}{}{files}`\n",
        dir.display(),
        match split {
            Split::HeldOut(SplitKind::Subjects) => " --held-out".to_string(),
            Split::Training(SplitKind::Subjects) => " --training".to_string(),
            Split::HeldOut(SplitKind::Takes) => " --held-out --split takes".to_string(),
            Split::Training(SplitKind::Takes) => " --training --split takes".to_string(),
            Split::Validation => " --validation".to_string(),
            Split::All => String::new(),
        },
        limit.map_or(String::new(), |n| format!(" --limit {n}")),
        if max_frames != 2000 { format!(" --max-frames {max_frames}") } else { String::new() },
    ));
    let mut md = crate::eval::report(&rows, &names, &header);
    md.push_str(&crate::eval::calibration_report(&rows, &names));
    say!("{md}");
    if let Some(out) = out {
        io::write_atomic(out, md.as_bytes())?;
        io::write_atomic(&out.with_extension("csv"), crate::eval::csv(&rows).as_bytes())?;
    }
    Ok(())
}

/// Named fills, as `eval` runs them.
type Methods = Vec<(String, Box<dyn fill::FillMethod>)>;

/// Build every method of a comma-separated list.
fn build_methods(list: &str, context: &Path) -> Result<(Vec<String>, Methods), CliError> {
    let names: Vec<String> = list.split(',').map(|s| s.trim().to_string()).filter(|s| !s.is_empty()).collect();
    let mut ms = Vec::new();
    for n in &names {
        ms.push((n.clone(), methods::by_name(n).map_err(|e| file_err(context, e))?));
    }
    Ok((names, ms))
}

/// `eval --bench DIR`: our methods on a benchmark folder's cases, beside its reference fills.
fn bench_eval_cmd(
    dir: &Path,
    methods: &str,
    out: Option<&Path>,
    notes: Option<String>,
    files: &str,
) -> Result<(), CliError> {
    let cases = crate::eval::read_bench(dir).map_err(CliError)?;
    let (names, ms) = build_methods(methods, dir)?;
    let pb = progress_bar((cases.len() * ms.len()) as u64, "bench");
    let rows = crate::eval::run_bench(&cases, &ms, |msg| {
        pb.set_message(msg.to_string());
        pb.inc(1);
    })
    .map_err(|e| file_err(dir, e))?;
    pb.finish_and_clear();
    let (title, notes) = match notes.as_deref().map(|n| n.split_once('\n').unwrap_or((n, ""))) {
        Some((first, rest)) if first.starts_with("# ") => (first.to_string(), Some(rest.trim_start().to_string())),
        _ => ("# Benchmark".to_string(), notes),
    };
    let mut header = format!(
        "{title}\n\n{} cases from {}; every removed sample scored (RMSE in cm over the samples each case removed, \
         3-D error), as `score.py` scores them; the reference columns are `reference.csv`'s.\n",
        cases.len(),
        dir.display()
    );
    if let Some(n) = notes {
        header.push('\n');
        header.push_str(&n);
    }
    header.push_str(&method_notes(&names));
    header.push_str(&format!("\nRegenerate: `gapless eval {} --bench --methods {methods}{files}`\n", dir.display()));
    let md = crate::eval::bench_report(&cases, &rows, &names, &header);
    say!("{md}");
    if let Some(out) = out {
        io::write_atomic(out, md.as_bytes())?;
        io::write_atomic(&out.with_extension("csv"), crate::eval::csv(&rows).as_bytes())?;
    }
    Ok(())
}

/// The take files (AMC, BVH, C3D, TRC) in a folder and its subfolders, sorted.
fn take_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else { return out };
    for p in entries.flatten().map(|e| e.path()) {
        if p.is_dir() {
            out.extend(take_files(&p));
        } else if p
            .extension()
            .and_then(|x| x.to_str())
            .is_some_and(|x| crate::domain::Format::all_extensions().iter().any(|k| x.eq_ignore_ascii_case(k)))
        {
            out.push(p);
        }
    }
    out.sort();
    out
}

/// The bundled CMU take tiled to `frames` frames (joins between copies are
/// not smooth, which does not matter for timing).
fn bench_take(frames: usize) -> Result<Take, CliError> {
    let src = io::read_take(&crate::samples::cmu_amc(), &ReadOptions::default())?;
    let mut t = src.clone();
    while t.frames() < frames {
        for (a, b) in t.tracks.iter_mut().zip(&src.tracks) {
            a.positions.extend_from_slice(&b.positions);
            a.valid.extend_from_slice(&b.valid);
        }
    }
    t.skeleton = None;
    crate::eval::truncate(&mut t, frames);
    Ok(t)
}

/// The network alone, as `tools/torch_rgn_tpr_bench.py` times it in PyTorch.
fn network_bench(repeats: usize) -> Result<(), CliError> {
    use crate::model::bench;
    use crate::model::rgn_tpr::Variant;
    let meta = crate::model::ModelMeta::load(&crate::model::shipped_dir())?;
    let threads = std::env::var("CANDLE_NUM_THREADS").unwrap_or_else(|_| "all cores' worth of".into());
    say!(
        "network benchmark (candle, {threads} threads, fresh weights, T={}): forward = {} windows in batches of {}, \
         step = batch {} forward + loss + backward + AdamW",
        meta.config.window,
        bench::TAKE_WINDOWS,
        bench::FILL_BATCH,
        bench::TRAIN_BATCH
    );
    // glibc's allocator settings as they come first, then with freed memory kept (src/alloc.rs),
    // in this one process; beside the networks, a fine-tune of adapt-to-take on the bundled marker
    // take (its case: a layout the shipped weights do not fit)
    let sample = io::read_take(&crate::samples::c3d(), &ReadOptions::default())?;
    let adapt_steps = 100 * repeats.max(1);
    bench::time_adapt(&sample, 20).map_err(|e| CliError(e.to_string()))?; // warm-up
    let mut rows = Vec::new();
    for kept in [false, true] {
        if kept && !crate::alloc::keep_freed_memory() {
            say!("(this C library's allocator has no setting to keep freed memory: one pass only)");
            break;
        }
        say!("{}", if kept { "freed memory kept (src/alloc.rs):" } else { "the allocator's settings as they come:" });
        let mut row = Vec::new();
        let s = bench::time_adapt(&sample, adapt_steps).map_err(|e| CliError(e.to_string()))?;
        say!(
            "  adapt-to-take fine-tune, {} ({} tracks), {adapt_steps} steps: {:.1} ms a step",
            crate::samples::c3d().file_name().unwrap_or_default().to_string_lossy(),
            sample.tracks.len(),
            s * 1e3 / adapt_steps as f64
        );
        row.push(s);
        for (name, v) in [("rgn-tpr", Variant::Paper), ("rgn-tpr-plus", Variant::Plus)] {
            let t = bench::time_network(&meta, v, repeats).map_err(|e| CliError(e.to_string()))?;
            say!(
                "  {name:<12} {:>8} params  forward {:>8.1} ms  step {:>8.1} ms",
                t.parameters,
                t.take_forward_s * 1e3,
                t.train_step_s * 1e3
            );
            row.extend([t.take_forward_s, t.train_step_s]);
        }
        rows.push(row);
    }
    if let [before, after] = &rows[..] {
        let r: Vec<f64> = before.iter().zip(after).map(|(b, a)| b / a).collect();
        say!(
            "speed-up with freed memory kept (as they come / kept): adapt-to-take fine-tune {:.2} x; \
             rgn-tpr forward {:.2} x, step {:.2} x; rgn-tpr-plus forward {:.2} x, step {:.2} x",
            r[0],
            r[1],
            r[2],
            r[3],
            r[4]
        );
    }
    Ok(())
}

fn bench_cmd(methods: &str, repeats: usize) -> Result<(), CliError> {
    use std::time::Instant;
    // first the networks, with the allocator as it comes and then with freed memory kept (it cannot be
    // undone); then the fills with it kept, as every other command runs them
    network_bench(repeats)?;
    let truth = bench_take(2000)?;
    let mut take = truth.clone();
    corrupt(&mut take, Protocol::Random { percent: 20.0 }, 1);
    let gaps = fill::select_gaps(&take, &FillOptions { edges: Edges::Hold, max_gap: None });
    say!(
        "fill benchmark: {} frames x {} tracks, {} missing samples in {} gaps (random:20), best of {repeats}",
        take.frames(),
        take.tracks.len(),
        take.missing_samples(),
        gaps.len()
    );
    let time = |m: &dyn fill::FillMethod| -> Result<f64, CliError> {
        let mut best = f64::INFINITY;
        for _ in 0..repeats.max(1) {
            let t0 = Instant::now();
            fill::fill_quiet(m, &take, &gaps).map_err(|e| CliError(e.to_string()))?;
            best = best.min(t0.elapsed().as_secs_f64());
        }
        Ok(best)
    };
    let base = time(&crate::fill::interp::Linear)?;
    say!("{:<12} {:>10.2} ms {:>12.0} frames/s   1.00x linear", "linear", base * 1e3, take.frames() as f64 / base);
    for name in methods.split(',').map(str::trim).filter(|s| !s.is_empty() && *s != "linear") {
        let m = methods::by_name(name)?;
        let s = time(m.as_ref())?;
        say!("{:<12} {:>10.2} ms {:>12.0} frames/s {:>8.1}x linear", name, s * 1e3, take.frames() as f64 / s, s / base);
    }
    say!("reader benchmark: best of {repeats}");
    for p in [crate::samples::c3d(), crate::samples::cmu_amc()] {
        let bytes = std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0) as f64;
        let mut best = f64::INFINITY;
        let mut frames = 0;
        for _ in 0..repeats.max(1) {
            let t0 = Instant::now();
            let t = io::read_take(&p, &ReadOptions::default())?;
            best = best.min(t0.elapsed().as_secs_f64());
            frames = t.frames();
        }
        say!(
            "{:<24} {:>8.2} ms {:>8.1} MB/s {:>10.0} frames/s",
            p.file_name().map(|s| s.to_string_lossy().to_string()).unwrap_or_default(),
            best * 1e3,
            bytes / best / 1e6,
            frames as f64 / best
        );
    }
    Ok(())
}

/// What a trained model is, from its metadata: the paper's network and which
/// of the plus changes and training choices it has.
fn model_description(spec: &methods::MethodSpec, dir: &Path) -> String {
    use crate::model::rgn_tpr::{Normalisation, Variant};
    let meta = match crate::model::ModelMeta::load(dir) {
        Ok(m) => m,
        Err(e) => return format!("a model without readable metadata ({e})"),
    };
    let c = &meta.config;
    let mut opts = spec.options.clone();
    let fill = methods::learned_settings(&mut opts, meta.fill.clone()).unwrap_or(meta.fill.clone());
    let mut changes = Vec::new();
    if !c.l2_normalise() {
        changes.push("(1) no l2-normalisation of the local joint features (eq 3.5)".to_string());
    }
    if c.interpolated_input() {
        changes.push("(2) missing entries enter as linear interpolation and the network predicts a correction".into());
    }
    if c.output_scale != 1.0 {
        changes.push(format!("(3) the head's output scaled by {} m", c.output_scale));
    }
    if fill.project_bones {
        let shared = if fill.weighted_bones {
            " (a bone filled at both ends corrected by each end's distance to what was seen)"
        } else {
            ""
        };
        changes.push(format!("(4) the filled samples moved to the take's own bone lengths after the fill{shared}"));
    }
    if fill.pca_weight > 0.0 {
        changes.push(format!(
            "(5) the network's estimate of each long gap averaged with the take's own seeded-PCA fill (weight {}){}",
            fill.pca_weight,
            if fill.seeds_pca_from_network(c.prior_input()) {
                ", its seeds the network's own estimate, every marker a neighbour"
            } else {
                ""
            }
        ));
    }
    if fill.mirror_average {
        changes.push("the estimate averaged with that of the left/right-mirrored take".into());
    }
    if fill.turns > 1 {
        changes.push(format!("the estimate averaged over {} turns of the take about the vertical", fill.turns));
    }
    if let Some(other) = &fill.with {
        changes.push(format!("the estimate averaged with that of the network in {}", other.display()));
    }
    let base = match (c.variant, changes.is_empty()) {
        (Variant::Paper, true) => "the network as the paper writes it".to_string(),
        (Variant::Paper, false) => format!("the paper's network with {}", changes.join(", ")),
        (Variant::Plus, _) => format!("the variant: {}", changes.join(", ")),
    };
    let norm = match c.normalisation {
        Normalisation::RootTrajectory => "windows centred on the root trajectory",
        Normalisation::WindowMean => "windows centred on their mean (not the root trajectory)",
    };
    format!(
        "{base}; {norm}; gaps of up to {} frames go to linear interpolation (held at a track's ends) inside the method",
        fill.short_gap
    )
}

/// What each evaluated method is (the registry's summary), and for the
/// learned ones how they were trained.
fn method_notes(names: &[String]) -> String {
    let mut s = String::from("\n## Methods\n\n");
    for n in names {
        let Ok(spec) = methods::MethodSpec::parse(n) else { continue };
        let line = match methods::model_dir(&spec) {
            Some(dir) => {
                let what = model_description(&spec, &dir);
                let m = crate::model::train::Manifest::load(&dir).ok();
                match m {
                    Some(m) => format!(
                        "{what}; {} parameters, trained {} steps (batch {}, seed {}) in {:.0} min on one core, \
                         split by {}{}; shipped weights from step {}, held-out loss {:.5}{}",
                        m.parameters,
                        m.steps,
                        m.batch,
                        m.seed,
                        m.wall_time_s / 60.0,
                        match m.split {
                            SplitKind::Takes => "take (one in five held out)",
                            SplitKind::Subjects => "person (CMU 02 and HDM05 dg held out)",
                        },
                        if m.augment_people {
                            let copies = match crate::model::train::PEOPLE_PER_TAKE {
                                1 => "one copy".to_string(),
                                2 => "two copies".to_string(),
                                n => format!("{n} copies"),
                            };
                            format!(", each take joined by {copies} with another body and speed (`--augment-people`)")
                        } else {
                            String::new()
                        } + if m.template_layouts {
                            ", a quarter of its windows with only a marker-set template's joints (`--template-layouts`)"
                        } else {
                            ""
                        } + match m.masks {
                            crate::model::data::Masks::Mixture => "",
                            crate::model::data::Masks::Long => ", no sparse random masks (`--masks long`)",
                            crate::model::data::Masks::Sparse =>
                                ", half its windows with sparse random masks (`--masks sparse`)",
                        },
                        if m.best_step > 0 { m.best_step } else { m.steps },
                        m.held_out_loss,
                        m.interpolation_held_out_loss
                            .map_or(String::new(), |l| format!(" (its input, linear interpolation, alone: {l:.5})"))
                    ),
                    None => what,
                }
            }
            None => {
                let mut line = spec.info.summary.to_string();
                if n.ends_with("+bones") {
                    line.push_str(", then its filled samples moved to the take's own bone lengths (`+bones`)");
                } else if n.contains(['+', ':']) {
                    line.push_str(" (with the options in its name; `gapless methods` lists them)");
                }
                line
            }
        };
        s.push_str(&format!("- **{n}**: {line}.\n"));
    }
    s
}
