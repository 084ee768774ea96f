//! The editor (eframe/egui). Layers: [`document::Document`] is the store,
//! `crate::render` draws, [`panels`] and the other widgets read the store
//! and return [`Command`]s, and [`GaplessApp::apply`] is the one place a
//! command changes anything. `GaplessApp::show` is the whole UI, driven by
//! eframe or egui_kittest.

pub mod command;
pub mod document;
pub mod fill_job;
pub mod gap_list;
pub mod panels;
pub mod session;
pub mod timeline;
pub mod viewport;

pub use command::Command;
pub use panels::Scope;

use crate::domain::corrupt::{Protocol, corrupt};
use crate::domain::detect::{Suspect, suspects};
use crate::domain::{Gap, Take};
use crate::fill::{self, FillOptions};
use crate::io::{self, ReadOptions};
use document::{Document, Simulated, Source, content_hash};
use eframe::{egui, egui_wgpu};
use fill_job::{FillJob, JobState};
use gap_list::GapList;
use panels::{ComparePanel, FillPanel, SuspectsPanel};
use std::path::{Path, PathBuf};
use timeline::Timeline;
use viewport::{GhostMode, Viewport};

/// Seconds between autosaves of unsaved work.
const AUTOSAVE_SECONDS: f64 = 30.0;

pub struct GaplessApp {
    pub doc: Document,
    /// The file the take was opened from (exports never go over it).
    pub path: Option<PathBuf>,
    pub viewport: Viewport,
    pub timeline: Timeline,
    pub gap_list: GapList,
    pub fill_panel: FillPanel,
    pub compare: ComparePanel,
    suspects_panel: SuspectsPanel,
    pub selected_track: Option<usize>,
    pub job: Option<FillJob>,
    /// Messages for the user (errors in a dialog, info in the status bar).
    pub error: Option<String>,
    pub status: String,
    /// Ranges the bad-data detector proposes, awaiting confirmation.
    pub suspects: Vec<Suspect>,
    /// Where unsaved work is autosaved (None: no autosave, as in the tests).
    pub autosave: Option<PathBuf>,
    last_autosave: f64,
    /// The autosave being written on its own thread.
    saving: Option<std::thread::JoinHandle<Result<(), io::IoError>>>,
    /// A recovery file found at start, offered for restore.
    pub recovery_offer: Option<PathBuf>,
    confirm_close: bool,
    allow_close: bool,
    /// Commands queued by the UI this frame, applied in order at its end.
    queue: Vec<Command>,
}

impl GaplessApp {
    pub fn new(take: Option<Take>, path: Option<PathBuf>) -> GaplessApp {
        let mut app = GaplessApp {
            doc: Document::default(),
            path: None,
            viewport: Viewport::default(),
            timeline: Timeline::default(),
            gap_list: GapList::default(),
            fill_panel: FillPanel::default(),
            compare: ComparePanel::default(),
            suspects_panel: SuspectsPanel,
            selected_track: None,
            job: None,
            error: None,
            status: String::new(),
            suspects: Vec::new(),
            autosave: None,
            last_autosave: 0.0,
            saving: None,
            recovery_offer: None,
            confirm_close: false,
            allow_close: false,
            queue: Vec::new(),
        };
        if let Some(t) = take {
            let source = path.as_deref().and_then(source_of);
            app.set_document(Document::open(t), path);
            app.doc.source = source;
        }
        app
    }

    /// Show a document: reset the views around it.
    fn set_document(&mut self, doc: Document, path: Option<PathBuf>) {
        self.doc = doc;
        let Some(take) = self.doc.take.as_ref() else { return };
        let frames = take.frames();
        self.timeline.reset(frames);
        // start on the frame where most tracks are seen (once per open, not per frame)
        let best = (0..frames).max_by_key(|&f| (take.tracks.iter().filter(|t| t.valid[f]).count(), usize::MAX - f));
        self.timeline.set_frame(best.unwrap_or(0), frames);
        self.path = path;
        self.viewport = Viewport::default();
        self.gap_list = GapList::default();
        self.suspects.clear();
        // show a track's trajectories from the start: the first with a gap
        self.selected_track = self.doc.gaps.first().map(|g| g.track).or(Some(0));
        self.status = format!("opened {}", self.path.as_ref().map(|p| p.display().to_string()).unwrap_or_default());
    }

    /// Is the "unsaved changes" question showing?
    pub fn is_confirming_close(&self) -> bool {
        self.confirm_close
    }

    /// Queue a command (from a panel, a shortcut or a test); applied at the end of the frame.
    pub fn send(&mut self, cmd: Command) {
        self.queue.push(cmd);
    }

    /// The gaps the fill panel's scope selects.
    pub fn scoped_gaps(&self) -> Vec<Gap> {
        let Some(take) = self.doc.take.as_ref() else { return vec![] };
        let opts = FillOptions { edges: self.fill_panel.edges, max_gap: None };
        fill::select_gaps(take, &opts)
            .into_iter()
            .filter(|g| match self.fill_panel.scope {
                Scope::SelectedGaps => self.gap_list.is_selected(g),
                Scope::SelectedTrack => Some(g.track) == self.selected_track,
                Scope::AllGaps => true,
                Scope::UpTo(n) => g.len <= n,
            })
            .collect()
    }

    /// Error against the truth over the simulated gaps that are filled (cm, samples).
    pub fn truth_rmse_cm(&self) -> Option<(f64, usize)> {
        let (score, _, _) = panels::truth_errors(&self.doc)?;
        let s = score?;
        Some((s.all_rmse_cm(), s.interior.count + s.edge.count))
    }

    /// Carry out one command: the only place the document or the views change
    /// on the user's behalf. Returns whether it did what it was asked.
    pub fn apply(&mut self, cmd: Command, ctx: &egui::Context) -> bool {
        let frames = self.doc.take.as_ref().map_or(0, |t| t.frames());
        match cmd {
            Command::Open(p) => self.open(&p),
            Command::SaveSession(p) => self.save_session(&p),
            Command::Export(p) => self.export(&p),
            Command::ExportForces(p) => self.export_forces(&p),
            Command::RunFill => self.start_fill(ctx),
            Command::CancelFill => {
                if let Some(j) = &self.job {
                    j.cancel();
                }
                true
            }
            Command::Accept { all } => {
                let sel = self.gap_list.selected.clone();
                let n = self.doc.accept(|g| all || sel.is_empty() || sel.contains(&(g.track, g.start)));
                self.status = format!("accepted {n} fills");
                n > 0
            }
            Command::Reject { all } => {
                let sel = self.gap_list.selected.clone();
                let n = self.doc.reject(|g| all || sel.is_empty() || sel.contains(&(g.track, g.start)));
                self.status = format!("rejected {n} fills");
                n > 0
            }
            Command::Undo => self.doc.undo(),
            Command::Redo => self.doc.redo(),
            Command::MarkMissing { track, start, len } => self.doc.mark_missing(track, start, len),
            Command::DeleteRange { start, len } => {
                let tracks: Vec<usize> = (0..self.doc.take.as_ref().map_or(0, |t| t.tracks.len())).collect();
                self.doc.mark_missing_on(&tracks, start, len)
            }
            Command::FindBadData => {
                self.suspects = self.doc.take.as_ref().map(|t| suspects(t, 12.0, 2)).unwrap_or_default();
                self.status = format!("{} suspect ranges found", self.suspects.len());
                true
            }
            Command::ConfirmSuspect(i) => {
                if i >= self.suspects.len() {
                    return false;
                }
                let s = self.suspects.remove(i);
                self.doc.mark_missing(s.track, s.start, s.len)
            }
            Command::DismissSuspects => {
                self.suspects.clear();
                true
            }
            Command::SimulateGaps { protocol, seed } => self.simulate_gaps(&protocol, seed),
            Command::JumpTo(g) => {
                self.selected_track = Some(g.track);
                self.timeline.set_frame(g.start, frames);
                true
            }
            Command::SelectTrack(t) => {
                self.selected_track = t;
                true
            }
            Command::StepGap { forward } => match self.gap_list.step(&self.doc, forward) {
                Some(g) => self.apply(Command::JumpTo(g), ctx),
                None => false,
            },
            Command::SetFrame(f) => {
                self.timeline.set_frame(f, frames);
                true
            }
            Command::TogglePlay => {
                self.timeline.playing = !self.timeline.playing;
                true
            }
            Command::FrameTake => {
                self.viewport.frame_take(&self.doc, self.timeline.frame);
                true
            }
            Command::SolveSkeleton => {
                let Some(take) = self.doc.take.as_ref() else { return false };
                match document::SolvedGhost::solve(take) {
                    Ok(g) => {
                        self.status = g.summary.clone();
                        self.doc.solved = Some(g);
                        self.viewport.ghost = GhostMode::Solved;
                        true
                    }
                    Err(e) => {
                        self.status = format!("cannot solve a skeleton: {e}");
                        false
                    }
                }
            }
            Command::FrameTrack => match self.selected_track {
                Some(t) => self.viewport.frame_track(&self.doc, t, self.timeline.frame),
                None => false,
            },
            Command::RestoreRecovery(p) => {
                self.recovery_offer = None;
                let ok = self.open_session(&p);
                self.doc.dirty = ok;
                ok
            }
            Command::DiscardRecovery(p) => {
                self.recovery_offer = None;
                std::fs::remove_file(&p).is_ok()
            }
            Command::SaveAndClose(p) => {
                let ok = self.save_session(&p);
                if ok {
                    self.allow_close = true;
                    ctx.send_viewport_cmd(egui::ViewportCommand::Close);
                }
                ok
            }
            Command::DiscardAndClose => {
                if let Some(r) = &self.autosave {
                    let _ = std::fs::remove_file(r);
                }
                self.allow_close = true;
                ctx.send_viewport_cmd(egui::ViewportCommand::Close);
                true
            }
            Command::CancelClose => {
                self.confirm_close = false;
                true
            }
            Command::DismissError => {
                self.error = None;
                true
            }
        }
    }

    /// Open a file (a take, or a `.gapless` session); on failure the current
    /// take stays and the error is shown.
    fn open(&mut self, path: &Path) -> bool {
        if path.extension().is_some_and(|e| e == session::EXTENSION) {
            return self.open_session(path);
        }
        match io::read_take(path, &ReadOptions::default()) {
            Ok(t) => {
                let source = source_of(path);
                self.set_document(Document::open(t), Some(path.to_path_buf()));
                self.doc.source = source;
                if self.autosave.is_some() {
                    session::remember(path);
                }
                true
            }
            Err(e) => {
                self.error = Some(e.to_string());
                false
            }
        }
    }

    fn open_session(&mut self, path: &Path) -> bool {
        match session::load(path) {
            Ok(loaded) => {
                let source = loaded.doc.source.as_ref().map(|s| s.path.clone());
                self.set_document(loaded.doc, source);
                self.status = format!("restored session {}", path.display());
                if !loaded.notes.is_empty() {
                    self.status.push_str(&format!(" ({})", loaded.notes.join("; ")));
                }
                true
            }
            Err(e) => {
                self.error = Some(e.to_string());
                false
            }
        }
    }

    fn save_session(&mut self, path: &Path) -> bool {
        match session::save(path, &self.doc) {
            Ok(()) => {
                self.doc.dirty = false;
                self.status = format!("saved session {}", path.display());
                if let Some(r) = &self.autosave {
                    let _ = std::fs::remove_file(r);
                }
                true
            }
            Err(e) => {
                self.error = Some(e.to_string());
                false
            }
        }
    }

    /// Start the chosen fill in the background.
    fn start_fill(&mut self, ctx: &egui::Context) -> bool {
        if self.job.is_some() {
            return false;
        }
        let Some(take) = self.doc.take.clone() else { return false };
        let gaps = self.scoped_gaps();
        if gaps.is_empty() {
            self.status = "no gaps in the chosen scope".into();
            return false;
        }
        let ctx = ctx.clone();
        let p = &self.fill_panel;
        match FillJob::start(take, gaps, &p.method, p.smooth, move || ctx.request_repaint()) {
            Ok(j) => {
                self.job = Some(j);
                true
            }
            Err(e) => {
                self.error = Some(e.to_string());
                false
            }
        }
    }

    fn poll_job(&mut self) {
        let Some(job) = &self.job else { return };
        match job.poll() {
            JobState::Running(_) => {}
            JobState::Done(r) => {
                let method = job.method.clone();
                self.job = None;
                match r {
                    Ok(res) => {
                        self.status =
                            format!("{method}: {} gaps ({} samples) ready to review", res.fills.len(), res.samples());
                        if !res.notes.is_empty() {
                            self.status.push_str(&format!(" ({})", res.notes.join("; ")));
                        }
                        self.doc.set_preview(res, &method);
                    }
                    Err(fill::FillError::Cancelled) => self.status = "fill cancelled; nothing changed".into(),
                    Err(e) => self.error = Some(format!("fill failed, nothing changed: {e}")),
                }
            }
        }
    }

    /// Simulate gaps on the current (complete) take, keeping it as the truth.
    fn simulate_gaps(&mut self, protocol: &str, seed: u64) -> bool {
        let Some(truth) = self.doc.take.clone() else { return false };
        let p: Protocol = match protocol.parse() {
            Ok(p) => p,
            Err(e) => {
                self.error = Some(e);
                return false;
            }
        };
        let mut t = truth.clone();
        let removed = corrupt(&mut t, p, seed);
        let n = removed.len();
        let (path, source) = (self.path.clone(), self.doc.source.clone());
        let sim = Simulated { protocol: p.to_string(), seed, removed };
        self.set_document(Document::open_with_truth(t, truth, sim), path);
        self.doc.source = source;
        self.doc.dirty = true;
        self.viewport.ghost = GhostMode::Truth;
        self.status = format!("simulated {n} gaps ({p}, seed {seed})");
        true
    }

    /// Export the take (accepted fills only) to `path`, never over the input.
    fn export(&mut self, path: &Path) -> bool {
        let Some(take) = self.doc.take.as_ref() else { return false };
        if self.path.as_deref().is_some_and(|p| io::same_file(p, path)) {
            self.error = Some(format!("{}: is the opened input; choose another name", path.display()));
            return false;
        }
        // what was filled goes with the file; BVH/AMC: the skeleton's rotations are solved from
        // the filled positions, and a marker take is solved onto its marker set first
        let mut take = take.clone();
        take.provenance.filled = self.doc.fill_records();
        match io::export_take_solving(path, &take, &Default::default()) {
            Ok(r) => {
                let mut w = r.warnings;
                // the solve's residuals, and what it set aside if anything
                if let Some(s) = r.solve {
                    w.push(s.overall_line());
                    w.extend(s.set_aside_line().filter(|_| s.set_aside.as_ref().is_some_and(|(_, m)| !m.is_empty())));
                }
                w.extend(r.ik.map(|r| r.to_string()));
                self.status = format!(
                    "exported {}{}",
                    path.display(),
                    if w.is_empty() { String::new() } else { format!(" ({})", w.join("; ")) }
                );
                true
            }
            Err(e) => {
                self.error = Some(e.to_string());
                false
            }
        }
    }

    /// Write the take's force plates to `path` as OpenSim's `.mot`, never over the input.
    fn export_forces(&mut self, path: &Path) -> bool {
        let Some(take) = self.doc.take.as_ref() else { return false };
        if self.path.as_deref().is_some_and(|p| io::same_file(p, path)) {
            self.error = Some(format!("{}: is the opened input; choose another name", path.display()));
            return false;
        }
        match io::force_plates::mot_file(path, take).and_then(|m| io::write_atomic(path, &m.bytes).map(|_| m)) {
            Ok(m) => {
                let notes = if m.notes.is_empty() { String::new() } else { format!(" ({})", m.notes.join("; ")) };
                self.status = format!("exported {}{notes}", m.written_to(path));
                true
            }
            Err(e) => {
                self.error = Some(e.to_string());
                false
            }
        }
    }

    /// Keyboard shortcuts, as commands.
    fn shortcuts(&mut self, ctx: &egui::Context) {
        use egui::{Key, KeyboardShortcut, Modifiers};
        let redo = KeyboardShortcut::new(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
        let undo = KeyboardShortcut::new(Modifiers::COMMAND, Key::Z);
        if ctx.input_mut(|i| i.consume_shortcut(&redo)) {
            self.send(Command::Redo);
        } else if ctx.input_mut(|i| i.consume_shortcut(&undo)) {
            self.send(Command::Undo);
        }
        let open = KeyboardShortcut::new(Modifiers::COMMAND, Key::O);
        let save = KeyboardShortcut::new(Modifiers::COMMAND, Key::S);
        if ctx.input_mut(|i| i.consume_shortcut(&open))
            && let Some(p) = panels::dialogs::open()
        {
            self.send(Command::Open(p));
        }
        if ctx.input_mut(|i| i.consume_shortcut(&save))
            && let Some(p) = panels::dialogs::save_session()
        {
            self.send(Command::SaveSession(p));
        }
        if ctx.memory(|m| m.focused().is_some()) {
            return;
        }
        let frame = self.timeline.frame;
        let keys = [
            (Key::ArrowRight, Command::SetFrame(frame + 1)),
            (Key::ArrowLeft, Command::SetFrame(frame.saturating_sub(1))),
            (Key::Space, Command::TogglePlay),
            (Key::F, Command::RunFill),
            (Key::A, Command::Accept { all: false }),
            (Key::R, Command::Reject { all: false }),
            (Key::Home, Command::FrameTake),
            (Key::G, Command::FrameTrack),
        ];
        for (k, c) in keys {
            if ctx.input(|i| i.key_pressed(k)) {
                self.send(c);
            }
        }
        if ctx.input(|i| i.key_pressed(Key::N)) {
            let forward = !ctx.input(|i| i.modifiers.shift);
            self.send(Command::StepGap { forward });
        }
    }

    /// The whole UI, one frame.
    pub fn show(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        self.poll_job();
        self.shortcuts(&ctx);
        let (frames, rate) = self.doc.take.as_ref().map_or((0, 1.0), |t| (t.frames(), t.frame_rate));
        if self.timeline.playing {
            let dt = ctx.input(|i| i.stable_dt) as f64;
            self.timeline.tick(dt.min(0.1), rate, frames);
            ctx.request_repaint();
        }
        if self.job.is_some() {
            ctx.request_repaint_after(std::time::Duration::from_millis(50));
        }
        let mut cmds: Vec<Command> = Vec::new();
        egui::Panel::top("menu").show(ui, |ui| {
            cmds.extend(panels::menu_bar(ui, &self.doc, &mut self.viewport, self.timeline.frame, self.selected_track));
        });
        egui::Panel::bottom("status")
            .show(ui, |ui| panels::status_bar(ui, &self.doc, self.path.as_deref(), self.timeline.frame, &self.status));
        egui::Panel::left("gaps").default_size(300.0).resizable(true).show(ui, |ui| {
            cmds.extend(self.fill_panel.ui(ui, &self.doc, self.job.as_ref()));
            cmds.extend(self.suspects_panel.ui(ui, &self.doc, &self.suspects));
            cmds.extend(self.compare.ui(ui, &self.doc));
            ui.separator();
            ui.heading("Gaps");
            cmds.extend(self.gap_list.ui(ui, &self.doc).map(Command::JumpTo));
        });
        egui::Panel::bottom("timeline").default_size(340.0).min_size(260.0).resizable(true).show(ui, |ui| {
            let first = self.doc.take.as_ref().map_or(1, |t| t.provenance.first_frame);
            self.timeline.transport_ui(ui, frames, rate, first);
            let h = ui.available_height();
            ui.allocate_ui(egui::vec2(ui.available_width(), h * 0.45), |ui| {
                self.timeline.lanes_ui(ui, &self.doc, &mut self.selected_track);
            });
            self.timeline.plot_ui(ui, &self.doc, self.selected_track);
        });
        egui::CentralPanel::no_frame().show(ui, |ui| {
            if let Some(t) = self.viewport.ui(ui, &self.doc, self.timeline.frame, self.selected_track) {
                cmds.push(Command::SelectTrack(Some(t)));
            }
        });
        if let Some(e) = self.error.clone() {
            egui::Modal::new(egui::Id::unique("error")).show(&ctx, |ui| {
                ui.heading("Error");
                ui.label(e);
                if ui.button("OK").clicked() {
                    cmds.push(Command::DismissError);
                }
            });
        }
        if let Some(p) = self.recovery_offer.clone() {
            egui::Modal::new(egui::Id::unique("recovery")).show(&ctx, |ui| {
                ui.heading("Restore unsaved work?");
                ui.label(format!("Gapless found work that was not saved when it last closed ({}).", p.display()));
                ui.horizontal(|ui| {
                    if ui.button("Restore").clicked() {
                        cmds.push(Command::RestoreRecovery(p.clone()));
                    }
                    if ui.button("Discard").clicked() {
                        cmds.push(Command::DiscardRecovery(p.clone()));
                    }
                });
            });
        }
        cmds.extend(self.close_guard(&ctx));
        // drag and drop a file onto the window to open it
        if let Some(p) = ctx.input(|i| {
            i.raw.dropped_files.first().map(|f| f.path().to_path_buf()).filter(|p| !p.as_os_str().is_empty())
        }) {
            cmds.push(Command::Open(p));
        }
        let queued = std::mem::take(&mut self.queue);
        for c in queued.into_iter().chain(cmds) {
            self.apply(c, &ctx);
        }
        self.autosave_tick(&ctx);
    }
}

/// The file behind a take, with the content hash a session checks it by.
fn source_of(path: &Path) -> Option<Source> {
    let bytes = std::fs::read(path).ok()?;
    Some(Source { path: path.to_path_buf(), hash: content_hash(&bytes) })
}

impl GaplessApp {
    /// Every [`AUTOSAVE_SECONDS`] with unsaved work, write the recovery file:
    /// encoded here, written on its own thread. A repaint is asked for at the
    /// next due time, so an idle window still autosaves.
    fn autosave_tick(&mut self, ctx: &egui::Context) {
        let Some(path) = self.autosave.clone() else { return };
        if let Some(h) = self.saving.take_if(|h| h.is_finished()) {
            match h.join() {
                Ok(Err(e)) => self.status = format!("autosave failed: {e}"),
                Err(_) => self.status = "autosave failed".into(),
                Ok(Ok(())) => {}
            }
        }
        if !self.doc.dirty {
            return;
        }
        let now = ctx.input(|i| i.time);
        let due = self.last_autosave + AUTOSAVE_SECONDS;
        if now >= due && self.saving.is_none() && self.job.is_none() {
            self.last_autosave = now;
            match session::save_in_background(&path, &self.doc) {
                Ok(h) => self.saving = Some(h),
                Err(e) => self.status = format!("autosave failed: {e}"),
            }
        }
        ctx.request_repaint_after(std::time::Duration::from_secs_f64(
            (self.last_autosave + AUTOSAVE_SECONDS - now).max(1.0),
        ));
    }

    /// Closing with unsaved work asks first.
    fn close_guard(&mut self, ctx: &egui::Context) -> Option<Command> {
        if ctx.input(|i| i.viewport().close_requested()) && self.doc.dirty && !self.allow_close {
            ctx.send_viewport_cmd(egui::ViewportCommand::CancelClose);
            self.confirm_close = true;
        }
        if !self.confirm_close {
            return None;
        }
        let mut cmd = None;
        egui::Modal::new(egui::Id::unique("confirm close")).show(ctx, |ui| {
            ui.heading("Unsaved changes");
            ui.label("Save the session before closing?");
            ui.horizontal(|ui| {
                if ui.button("Save session…").clicked()
                    && let Some(p) = panels::dialogs::save_session()
                {
                    cmd = Some(Command::SaveAndClose(p));
                }
                if ui.button("Discard and close").clicked() {
                    cmd = Some(Command::DiscardAndClose);
                }
                if ui.button("Cancel").clicked() {
                    cmd = Some(Command::CancelClose);
                }
            });
        });
        cmd
    }
}

impl eframe::App for GaplessApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.show(ui);
    }
}

/// The bundled real sample the editor opens with no file given.
pub fn sample_take() -> Result<(Take, PathBuf), io::IoError> {
    let p = crate::samples::c3d();
    io::read_take(&p, &ReadOptions::default()).map(|t| (t, p))
}

/// Why the editor did not open: the file it was given, or the window.
#[derive(Debug)]
pub enum EditorError {
    Open(io::IoError),
    Window(eframe::Error),
}

impl std::fmt::Display for EditorError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            EditorError::Open(e) => write!(f, "{e}"),
            EditorError::Window(e) => write!(f, "cannot open the editor window: {e}"),
        }
    }
}

impl std::error::Error for EditorError {}

/// Open the editor window.
pub fn run(file: Option<PathBuf>) -> Result<(), EditorError> {
    let (take, path) = match file {
        Some(p) => (io::read_take(&p, &ReadOptions::default()).map_err(EditorError::Open)?, p),
        None => sample_take().map_err(EditorError::Open)?,
    };
    let depth = 24;
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default().with_inner_size([1400.0, 900.0]).with_title("Gapless"),
        depth_buffer: depth,
        ..Default::default()
    };
    eframe::run_native(
        "Gapless",
        options,
        Box::new(move |cc| {
            if let Some(rs) = cc.wgpu_render_state.as_ref() {
                viewport::install(rs, egui_wgpu::depth_format_from_bits(depth, 0));
            }
            let mut app = GaplessApp::new(Some(take), Some(path));
            let recovery = session::recovery_path();
            app.recovery_offer = recovery.exists().then(|| recovery.clone());
            app.autosave = Some(recovery);
            Ok(Box::new(app))
        }),
    )
    .map_err(EditorError::Window)
}
