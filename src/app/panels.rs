//! The editor's panels and menus: plain structs with a `ui` that reads the
//! document and returns the [`Command`] the user asked for (as egui's demo
//! app and Rerun's viewer do). None of them changes the document itself.

use super::command::Command;
use super::document::Document;
use super::fill_job::FillJob;
use super::viewport::{GhostMode, Viewport};
use crate::domain::Format;
use crate::domain::detect::Suspect;
use crate::fill::Edges;
use eframe::egui;
use std::path::PathBuf;

/// Which gaps a fill works on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scope {
    SelectedGaps,
    SelectedTrack,
    AllGaps,
    UpTo(usize),
}

/// The file dialogs, with their formats from [`Format`]: one place.
pub mod dialogs {
    use super::*;

    fn with_takes(d: rfd::FileDialog) -> rfd::FileDialog {
        let mut d = d.add_filter("motion capture", &Format::all_extensions());
        for f in Format::ALL {
            d = d.add_filter(f.description(), f.extensions());
        }
        d
    }

    /// A take or a session to open.
    pub fn open() -> Option<PathBuf> {
        let mut all = Format::all_extensions();
        all.push(super::super::session::EXTENSION);
        with_takes(rfd::FileDialog::new().add_filter("takes and sessions", &all))
            .add_filter("Gapless session", &[super::super::session::EXTENSION])
            .pick_file()
    }

    pub fn save_session() -> Option<PathBuf> {
        rfd::FileDialog::new().add_filter("Gapless session", &[super::super::session::EXTENSION]).save_file()
    }

    /// Where to write a take's force plates.
    pub fn export_forces() -> Option<PathBuf> {
        rfd::FileDialog::new().add_filter("OpenSim motion (forces)", &["mot"]).save_file()
    }

    /// Where to export, in `format`.
    pub fn export(format: Format) -> Option<PathBuf> {
        rfd::FileDialog::new().add_filter(format.description(), format.extensions()).save_file()
    }
}

/// Method, scope and options of the next fill.
pub struct FillPanel {
    pub method: String,
    pub scope: Scope,
    pub edges: Edges,
    /// Boundary-smoothing window of the learned fills (frames).
    pub smooth: usize,
}

impl Default for FillPanel {
    fn default() -> Self {
        FillPanel { method: "linear".into(), scope: Scope::AllGaps, edges: Edges::Leave, smooth: 5 }
    }
}

impl FillPanel {
    pub fn ui(&mut self, ui: &mut egui::Ui, doc: &Document, job: Option<&FillJob>) -> Option<Command> {
        let mut cmd = None;
        ui.heading("Fill");
        egui::ComboBox::from_label("method").selected_text(self.method.clone()).show_ui(ui, |ui| {
            for m in crate::methods::METHODS.iter().filter(|m| !m.name.contains('@')) {
                ui.selectable_value(&mut self.method, m.name.to_string(), m.name).on_hover_text(m.summary);
            }
        });
        ui.horizontal_wrapped(|ui| {
            ui.radio_value(&mut self.scope, Scope::SelectedGaps, "selected gaps");
            ui.radio_value(&mut self.scope, Scope::SelectedTrack, "selected track");
            ui.radio_value(&mut self.scope, Scope::AllGaps, "all gaps");
            let mut n = if let Scope::UpTo(n) = self.scope { n } else { 10 };
            let up = ui.radio(matches!(self.scope, Scope::UpTo(_)), "gaps up to").clicked();
            let changed = ui.add(egui::DragValue::new(&mut n).range(1..=100_000).suffix(" frames")).changed();
            if up || changed {
                self.scope = Scope::UpTo(n);
            }
        });
        ui.horizontal(|ui| {
            ui.radio_value(&mut self.edges, Edges::Leave, "leave edge gaps");
            ui.radio_value(&mut self.edges, Edges::Hold, "hold at edges");
        });
        if crate::methods::MethodSpec::parse(&self.method).is_ok_and(|m| m.info.learned) {
            ui.add(egui::Slider::new(&mut self.smooth, 0..=30).text("boundary smoothing (frames)"));
        }
        if let Some(job) = job {
            let p = job.progress();
            ui.add(egui::ProgressBar::new(p).text(format!("{} {:.0} %", job.method, p * 100.0)));
            if ui.button("Cancel").clicked() {
                cmd = Some(Command::CancelFill);
            }
        } else if ui.button("Run fill").clicked() {
            cmd = Some(Command::RunFill);
        }
        if !doc.preview.is_empty() {
            ui.label(format!("{} fills to review", doc.preview.len()));
            ui.horizontal(|ui| {
                if ui.button("Accept selected").clicked() {
                    cmd = Some(Command::Accept { all: false });
                }
                if ui.button("Accept all").clicked() {
                    cmd = Some(Command::Accept { all: true });
                }
            });
            ui.horizontal(|ui| {
                if ui.button("Reject selected").clicked() {
                    cmd = Some(Command::Reject { all: false });
                }
                if ui.button("Reject all").clicked() {
                    cmd = Some(Command::Reject { all: true });
                }
            });
        }
        cmd
    }
}

/// The bad-data detector's proposals, each to confirm or dismiss.
#[derive(Default)]
pub struct SuspectsPanel;

impl SuspectsPanel {
    pub fn ui(&mut self, ui: &mut egui::Ui, doc: &Document, suspects: &[Suspect]) -> Option<Command> {
        if suspects.is_empty() {
            return None;
        }
        let mut cmd = None;
        ui.separator();
        ui.heading("Suspect data");
        let name = |t: usize| doc.take.as_ref().and_then(|tk| tk.tracks.get(t)).map_or("?", |x| x.name.as_str());
        egui::ScrollArea::vertical().id_salt("suspects").max_height(120.0).show(ui, |ui| {
            for (i, s) in suspects.iter().enumerate() {
                ui.horizontal(|ui| {
                    if ui.button("Mark missing").clicked() {
                        cmd = Some(Command::ConfirmSuspect(i));
                    }
                    let number = |i: usize| doc.take.as_ref().map_or(i + 1, |t| t.frame_number(i));
                    let (from, to) = (number(s.start), number(s.start + s.len.max(1) - 1));
                    ui.label(format!("{} {from}..{to} {}", name(s.track), s.reason));
                });
            }
        });
        if ui.button("Dismiss all").clicked() {
            cmd = Some(Command::DismissSuspects);
        }
        cmd
    }
}

/// Compare mode: simulate gaps on a complete take, then the error against the truth.
pub struct ComparePanel {
    pub protocol: String,
    pub seed: u64,
    /// The comparison, for the document version it was computed on.
    cache: Option<(u64, TruthErrors)>,
}

impl Default for ComparePanel {
    fn default() -> Self {
        ComparePanel { protocol: "occlusion:10".into(), seed: 1, cache: None }
    }
}

impl ComparePanel {
    pub fn ui(&mut self, ui: &mut egui::Ui, doc: &Document) -> Option<Command> {
        let mut cmd = None;
        ui.separator();
        ui.heading("Compare");
        ui.horizontal(|ui| {
            let l = ui.label("protocol");
            ui.add(egui::TextEdit::singleline(&mut self.protocol).desired_width(110.0)).labelled_by(l.id);
            ui.add(egui::DragValue::new(&mut self.seed).prefix("seed "));
        });
        if ui.button("Simulate gaps").clicked() {
            cmd = Some(Command::SimulateGaps { protocol: self.protocol.clone(), seed: self.seed });
        }
        // the comparison walks every simulated-gap sample: once per change, not per frame
        if self.cache.as_ref().is_none_or(|c| c.0 != doc.version) {
            self.cache = Some((doc.version, truth_errors(doc).unwrap_or_default()));
        }
        if let Some((_, (Some(score), tracks, frames))) = &self.cache {
            ui.label(format!(
                "RMSE vs truth: {:.2} cm over {} filled samples",
                score.all_rmse_cm(),
                score.interior.count + score.edge.count
            ));
            let name = |t: usize| doc.take.as_ref().map_or("?", |tk| tk.tracks[t].name.as_str());
            egui::CollapsingHeader::new("error per track").show(ui, |ui| {
                egui::ScrollArea::vertical().id_salt("track errors").max_height(120.0).show(ui, |ui| {
                    for (t, e, c) in tracks {
                        ui.monospace(format!("{:<12} {e:6.2} cm  ({c} samples)", name(*t)));
                    }
                });
            });
            egui::CollapsingHeader::new("error over time").show(ui, |ui| {
                egui_plot::Plot::new("error over time").height(100.0).allow_scroll(false).show(ui, |p| {
                    p.line(egui_plot::Line::new("mean error (cm)", egui_plot::PlotPoints::from(frames.clone())));
                });
            });
        }
        cmd
    }
}

/// The take as it would be accepted now: previews applied.
fn with_previews(doc: &Document) -> Option<crate::domain::Take> {
    let mut t = doc.take.clone()?;
    crate::fill::apply(&mut t, &crate::fill::FillResult { fills: doc.preview.clone(), ..Default::default() });
    Some(t)
}

/// The score against the truth (None until something is filled), RMSE per
/// track (track, cm, samples) and the mean error per frame ([the file's frame number, cm]).
pub type TruthErrors = (Option<crate::eval::Score>, Vec<(usize, f64, usize)>, Vec<[f64; 2]>);

/// Against the truth, over the simulated gaps (filled by a preview or an
/// accepted fill): the score as `gapless eval` computes it, RMSE per track
/// and the mean error per frame.
pub fn truth_errors(doc: &Document) -> Option<TruthErrors> {
    let (truth, sim) = (doc.truth.as_ref()?, doc.simulated.as_ref()?);
    let take = with_previews(doc)?;
    // only what a fill has proposed or put in is scored
    let filled: Vec<crate::domain::Gap> = sim
        .removed
        .iter()
        .flat_map(|g| (g.start..g.end()).map(move |f| (g.track, f)))
        .filter(|&(t, f)| take.tracks[t].valid[f])
        .map(|(track, start)| crate::domain::Gap { track, start, len: 1 })
        .collect();
    if filled.is_empty() {
        return Some((None, vec![], vec![]));
    }
    let corrupted = doc.original.as_ref()?;
    let score = crate::eval::score_filled(corrupted, &take, truth, &filled);
    let mut per_track = vec![(0.0, 0usize); take.tracks.len()];
    let mut per_frame = vec![(0.0, 0usize); take.frames()];
    for g in &filled {
        let d = take.tracks[g.track].positions[g.start].distance(truth.tracks[g.track].positions[g.start]);
        per_track[g.track].0 += d * d;
        per_track[g.track].1 += 1;
        per_frame[g.start].0 += d;
        per_frame[g.start].1 += 1;
    }
    let tracks = per_track
        .iter()
        .enumerate()
        .filter(|(_, (_, c))| *c > 0)
        .map(|(i, (s, c))| (i, (s / *c as f64).sqrt() / 10.0, *c))
        .collect();
    let frames = per_frame
        .iter()
        .enumerate()
        .filter(|(_, (_, c))| *c > 0)
        .map(|(f, (s, c))| [take.frame_number(f) as f64, s / *c as f64 / 10.0])
        .collect();
    Some((Some(score), tracks, frames))
}

/// The menu bar: every item is a command.
pub fn menu_bar(
    ui: &mut egui::Ui,
    doc: &Document,
    viewport: &mut Viewport,
    frame: usize,
    selected: Option<usize>,
) -> Option<Command> {
    let mut cmd = None;
    let frames = doc.take.as_ref().map_or(0, |t| t.frames());
    // ±5 frames around the current one
    let around = || {
        let start = frame.saturating_sub(5);
        (start, (start + 11).min(frames).saturating_sub(start))
    };
    egui::MenuBar::new().ui(ui, |ui| {
        ui.menu_button("File", |ui| {
            if ui.button("Open…").clicked() {
                cmd = dialogs::open().map(Command::Open);
            }
            if ui.button("Save session…").clicked() {
                cmd = dialogs::save_session().map(Command::SaveSession);
            }
            ui.menu_button("Recent", |ui| {
                for p in super::session::recent() {
                    if ui.button(p.display().to_string()).clicked() {
                        cmd = Some(Command::Open(p));
                    }
                }
            });
            ui.separator();
            for f in [Format::C3d, Format::Trc, Format::Bvh] {
                if ui.button(format!("Export {}…", f.description())).clicked() {
                    cmd = dialogs::export(f).map(Command::Export);
                }
            }
            // a C3D's force plates, for OpenSim beside the TRC
            let plates = doc.take.as_ref().is_some_and(crate::io::force_plates::has_plates);
            if ui.add_enabled(plates, egui::Button::new("Export forces (OpenSim .mot)…")).clicked() {
                cmd = dialogs::export_forces().map(Command::ExportForces);
            }
        });
        ui.menu_button("Edit", |ui| {
            if ui.add_enabled(doc.can_undo(), egui::Button::new("Undo (Ctrl+Z)")).clicked() {
                cmd = Some(Command::Undo);
            }
            if ui.add_enabled(doc.can_redo(), egui::Button::new("Redo (Ctrl+Shift+Z)")).clicked() {
                cmd = Some(Command::Redo);
            }
            ui.separator();
            if ui.button("Find bad data").clicked() {
                cmd = Some(Command::FindBadData);
            }
            if ui.button("Delete range here (all tracks, ±5 frames)").clicked() {
                let (start, len) = around();
                cmd = Some(Command::DeleteRange { start, len });
            }
            if ui
                .add_enabled(selected.is_some(), egui::Button::new("Mark selected track missing here (±5 frames)"))
                .clicked()
                && let Some(track) = selected
            {
                let (start, len) = around();
                cmd = Some(Command::MarkMissing { track, start, len });
            }
        });
        ui.menu_button("View", |ui| {
            if ui.button("Frame the take (Home)").clicked() {
                cmd = Some(Command::FrameTake);
            }
            if ui.add_enabled(selected.is_some(), egui::Button::new("Frame the selected track (G)")).clicked() {
                cmd = Some(Command::FrameTrack);
            }
            // view settings are the view's own state, not document edits
            ui.checkbox(&mut viewport.follow_root, "Follow the root");
            ui.radio_value(&mut viewport.ghost, GhostMode::Off, "No ghost");
            ui.radio_value(&mut viewport.ghost, GhostMode::Original, "Ghost: original");
            ui.add_enabled_ui(doc.truth.is_some(), |ui| {
                ui.radio_value(&mut viewport.ghost, GhostMode::Truth, "Ghost: ground truth");
            });
            // a marker take: its skeleton, solved from the markers by its marker set
            let marker_take = doc.take.as_ref().is_some_and(|t| t.skeleton.is_none());
            if marker_take {
                if doc.solved.is_some() {
                    ui.radio_value(&mut viewport.ghost, GhostMode::Solved, "Ghost: solved skeleton");
                } else if ui.button("Solve the skeleton from the markers").clicked() {
                    cmd = Some(Command::SolveSkeleton);
                }
            }
        });
    });
    cmd
}

/// The status bar: what is open, where we are, and the last message.
pub fn status_bar(ui: &mut egui::Ui, doc: &Document, path: Option<&std::path::Path>, frame: usize, status: &str) {
    ui.horizontal(|ui| {
        if let Some(t) = doc.take.as_ref() {
            let markers = t.tracks.iter().filter(|x| x.kind.is_marker()).count();
            let missing: usize = doc.gaps.iter().map(|g| g.len).sum();
            let outputs = t.tracks.len() - markers;
            ui.label(format!(
                "{}  |  frame {} ({}/{})  |  {} Hz  |  {} markers{}  |  missing {:.2} %  |  {} gaps{}",
                path.and_then(|p| p.file_name()).map(|s| s.to_string_lossy().to_string()).unwrap_or_default(),
                // the file's frame number, then the place in the take
                t.frame_number(frame),
                frame + 1,
                t.frames(),
                t.frame_rate,
                markers,
                if outputs > 0 { format!(" (+{outputs} model outputs, hidden)") } else { String::new() },
                100.0 * missing as f64 / (t.frames() * markers).max(1) as f64,
                doc.gaps.len(),
                if doc.dirty { "  |  unsaved changes" } else { "" }
            ));
        } else {
            ui.label("no take open");
        }
        ui.separator();
        ui.label(status);
    });
}
