//! The 3-D view: builds a [`Scene`] for the current frame from the document
//! and hands it to the renderer through an `egui_wgpu` paint callback.

use super::document::Document;
use crate::render::{Camera, Primitive, Scene, SceneRenderer};
use eframe::{egui, egui_wgpu, wgpu};
use glam::{DVec3, Vec3};

const OBSERVED: [u8; 4] = [120, 190, 255, 255];
const PREVIEW: [u8; 4] = [255, 160, 40, 255];
const ACCEPTED: [u8; 4] = [90, 220, 120, 255];
const GHOST: [u8; 4] = [200, 200, 200, 110];
const MISSING: [u8; 4] = [230, 70, 70, 200];
const BONE: [u8; 4] = [230, 230, 230, 255];
const SELECTED: [u8; 4] = [255, 255, 80, 255];
/// The ground truth in compare mode: a skeleton of its own, in magenta.
const TRUTH: [u8; 4] = [235, 80, 220, 210];
/// The skeleton solved from a marker take's markers.
const SOLVED: [u8; 4] = [80, 210, 230, 200];
/// Sticks between the markers of a marker take's segments.
const LINK: [u8; 4] = [150, 160, 175, 200];

/// A ghost figure at `frame`: a stick between each pair of `tracks` seen
/// there, and a point at each position track seen there.
fn figure(
    s: &mut Scene,
    tracks: &[crate::domain::Track],
    sticks: &[(usize, usize)],
    frame: usize,
    (line_width, point_size): (f32, f32),
    colour: [u8; 4],
) {
    let at = |t: &crate::domain::Track| (frame < t.valid.len() && t.valid[frame]).then(|| t.positions[frame]);
    for &(a, b) in sticks {
        if let (Some(p), Some(q)) = (at(&tracks[a]), at(&tracks[b])) {
            s.primitives.push(Primitive::line(v(p), v(q), line_width, colour));
        }
    }
    for t in tracks.iter().filter(|t| !t.kind.is_output()) {
        if let Some(p) = at(t) {
            s.primitives.push(Primitive::point(v(p), point_size, colour));
        }
    }
}

/// An error line's colour by its length: under 1 cm green, under 3 cm orange, else red.
fn error_colour(mm: f64) -> [u8; 4] {
    if mm < 10.0 {
        [90, 220, 120, 255]
    } else if mm < 30.0 {
        [255, 170, 40, 255]
    } else {
        [255, 60, 60, 255]
    }
}

/// Which other version of the take to show as a faint overlay.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GhostMode {
    Off,
    Original,
    Truth,
    /// A marker take's skeleton solved from its markers ([`Document::solved`]).
    Solved,
}

pub struct Viewport {
    pub camera: Camera,
    pub follow_root: bool,
    pub ghost: GhostMode,
    framed: bool,
}

impl Default for Viewport {
    fn default() -> Self {
        Viewport { camera: Camera::default(), follow_root: false, ghost: GhostMode::Off, framed: false }
    }
}

fn v(p: DVec3) -> Vec3 {
    p.as_vec3()
}

impl Viewport {
    /// Look at the performer at `frame` (its observed points, at least a
    /// metre and a half across), not at the floor or the whole room.
    pub fn frame_take(&mut self, doc: &Document, frame: usize) {
        let Some(take) = doc.take.as_ref() else { return };
        self.camera.up = if take.up_axis() == 1 { Vec3::Y } else { Vec3::Z };
        let f = frame.min(take.frames().saturating_sub(1));
        let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        for t in take.tracks.iter().filter(|t| !t.kind.is_output()) {
            if t.valid[f] {
                lo = lo.min(v(t.positions[f]));
                hi = hi.max(v(t.positions[f]));
            }
        }
        if lo.x <= hi.x {
            let c = (lo + hi) * 0.5;
            let r = ((hi - lo) * 0.5).max(Vec3::splat(750.0));
            self.camera.frame_box(c - r, c + r);
        }
        self.framed = true;
    }

    /// Zoom to one track around `frame` (a quarter of a second either side):
    /// "frame the selected gap", where a few centimetres of error are visible.
    pub fn frame_track(&mut self, doc: &Document, track: usize, frame: usize) -> bool {
        let Some(t) = doc.take.as_ref().and_then(|tk| tk.tracks.get(track)) else { return false };
        let n = t.positions.len();
        let half = (0.25 * doc.take.as_ref().map_or(120.0, |tk| tk.frame_rate)) as usize;
        let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        for f in frame.saturating_sub(half)..(frame + half).min(n) {
            let p = doc.preview_at(track, f).or(t.valid[f].then(|| t.positions[f]));
            if let Some(p) = p {
                lo = lo.min(v(p));
                hi = hi.max(v(p));
            }
        }
        if lo.x > hi.x {
            return false;
        }
        // at least 30 cm across, so a still marker is not a point
        let c = (lo + hi) * 0.5;
        let r = ((hi - lo) * 0.5).max(Vec3::splat(150.0));
        self.camera.frame_box(c - r, c + r);
        self.framed = true;
        true
    }

    /// Build this frame's primitives: O(tracks), never O(frames).
    pub fn scene(&self, doc: &Document, frame: usize, selected: Option<usize>) -> Scene {
        let mut s = Scene::default();
        let up = self.camera.up;
        s.add_grid(up, 3000.0, 250.0, [90, 90, 90, 255]);
        let Some(take) = doc.take.as_ref() else { return s };
        let frame = frame.min(take.frames().saturating_sub(1));
        let ghost = match self.ghost {
            GhostMode::Off => None,
            GhostMode::Original => doc.original.as_ref(),
            GhostMode::Truth => doc.truth.as_ref(),
            GhostMode::Solved => None,
        };
        // where each track is shown this frame, and in what colour
        let shown: Vec<Option<(DVec3, [u8; 4])>> = take
            .tracks
            .iter()
            .enumerate()
            .map(|(i, t)| {
                // a model's outputs (angles, forces) are not positions; virtual markers are
                if t.kind.is_output() {
                    None
                } else if let Some(p) = doc.preview_at(i, frame) {
                    Some((p, PREVIEW))
                } else if t.valid[frame] {
                    let was_missing = doc.original.as_ref().is_some_and(|o| !o.tracks[i].valid[frame]);
                    Some((t.positions[frame], if was_missing { ACCEPTED } else { OBSERVED }))
                } else {
                    None
                }
            })
            .collect();
        let ghost_colour = if self.ghost == GhostMode::Truth { TRUTH } else { GHOST };
        // the skeleton's bones, or a marker take's segment sticks
        let sticks = &doc.sticks;
        if let Some(g) = ghost {
            figure(&mut s, &g.tracks, sticks, frame, (2.0, 7.0), ghost_colour);
        }
        if let (GhostMode::Solved, Some(g)) = (self.ghost, doc.solved.as_ref()) {
            figure(&mut s, &g.joints, &g.bones, frame, (3.0, 8.0), SOLVED);
        }
        // compare mode: from each filled sample to where the truth is, coloured by the error
        if self.ghost == GhostMode::Truth
            && let (Some(truth), Some(orig)) = (doc.truth.as_ref(), doc.original.as_ref())
        {
            for (i, sh) in shown.iter().enumerate() {
                if let Some((p, _)) = sh
                    && !orig.tracks[i].valid[frame]
                    && truth.tracks[i].valid[frame]
                {
                    let q = truth.tracks[i].positions[frame];
                    s.primitives.push(Primitive::line(v(*p), v(q), 3.0, error_colour(p.distance(q))));
                }
            }
        }
        let (width, colour) = if take.skeleton.is_some() { (2.5, BONE) } else { (1.5, LINK) };
        for &(i, p) in sticks {
            if let (Some((a, _)), Some((b, _))) = (shown[i], shown[p]) {
                s.primitives.push(Primitive::line(v(a), v(b), width, colour));
            }
        }
        for (i, sh) in shown.iter().enumerate() {
            if let Some((p, c)) = sh {
                let (size, c) = if Some(i) == selected { (12.0, SELECTED) } else { (8.0, *c) };
                s.primitives.push(Primitive::point(v(*p), size, c));
            } else if let Some(p) = missing_marker(doc, i, frame) {
                // a missing sample: where the samples either side of its gap point, in red
                s.primitives.push(Primitive::point(v(p), 6.0, MISSING));
            }
        }
        s
    }

    /// Draw the view; returns the track clicked, if any.
    pub fn ui(&mut self, ui: &mut egui::Ui, doc: &Document, frame: usize, selected: Option<usize>) -> Option<usize> {
        if !self.framed {
            self.frame_take(doc, frame);
        }
        let (rect, resp) = ui.allocate_exact_size(ui.available_size(), egui::Sense::click_and_drag());
        if resp.dragged_by(egui::PointerButton::Primary) {
            let d = resp.drag_delta();
            self.camera.orbit(d.x, d.y);
        }
        if resp.dragged_by(egui::PointerButton::Secondary) || resp.dragged_by(egui::PointerButton::Middle) {
            let d = resp.drag_delta();
            self.camera.pan(d.x, d.y, rect.height());
        }
        if resp.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                self.camera.zoom((-scroll * 0.002).exp());
            }
        }
        if self.follow_root
            && let Some(take) = doc.take.as_ref()
            && let Some(t) = take.tracks.first()
            && t.valid.get(frame).copied().unwrap_or(false)
        {
            self.camera.target = v(t.positions[frame]);
        }
        ui.painter().rect_filled(rect, 0.0, egui::Color32::from_gray(28));
        let scene = self.scene(doc, frame, selected);
        let ppp = ui.ctx().pixels_per_point();
        let cb = SceneCallback { camera: self.camera, scene, viewport_px: [rect.width() * ppp, rect.height() * ppp] };
        ui.painter().add(egui_wgpu::Callback::new_paint_callback(rect, cb));

        // labels on hover and click to select: project this frame's points
        let take = doc.take.as_ref()?;
        let frame = frame.min(take.frames().saturating_sub(1));
        let pointer = resp.hover_pos();
        let mut nearest: Option<(usize, f32, egui::Pos2)> = None;
        if let Some(ptr) = pointer {
            for (i, t) in take.tracks.iter().enumerate().filter(|(_, t)| !t.kind.is_output()) {
                let p = doc.preview_at(i, frame).or(t.valid[frame].then(|| t.positions[frame]));
                if let Some(p) = p
                    && let Some((x, y)) = self.camera.project(v(p), rect.width(), rect.height())
                {
                    let sp = rect.min + egui::vec2(x, y);
                    let d = sp.distance(ptr);
                    if d < 12.0 && nearest.is_none_or(|(_, nd, _)| d < nd) {
                        nearest = Some((i, d, sp));
                    }
                }
            }
        }
        if let Some((i, _, sp)) = nearest {
            ui.painter().text(
                sp + egui::vec2(8.0, -8.0),
                egui::Align2::LEFT_BOTTOM,
                &take.tracks[i].name,
                egui::FontId::proportional(13.0),
                egui::Color32::WHITE,
            );
        }
        if resp.clicked() { nearest.map(|(i, _, _)| i) } else { None }
    }
}

/// Where a missing sample is drawn: between the observed samples either side
/// of its gap (O(gaps of the track), not O(frames)).
fn missing_marker(doc: &Document, track: usize, frame: usize) -> Option<DVec3> {
    let take = doc.take.as_ref()?;
    let g = doc.gaps.iter().find(|g| g.track == track && frame >= g.start && frame < g.end())?;
    let t = &take.tracks[track];
    match (g.start.checked_sub(1), (g.end() < t.valid.len()).then_some(g.end())) {
        (Some(a), Some(b)) => Some(t.positions[a].lerp(t.positions[b], (frame - a) as f64 / (b - a) as f64)),
        (Some(a), None) => Some(t.positions[a]),
        (None, Some(b)) => Some(t.positions[b]),
        (None, None) => None,
    }
}

/// Plain data for one frame's draw; the GPU resources live in the renderer's
/// callback resources.
struct SceneCallback {
    camera: Camera,
    scene: Scene,
    viewport_px: [f32; 2],
}

impl egui_wgpu::CallbackTrait for SceneCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen: &egui_wgpu::ScreenDescriptor,
        _encoder: &mut wgpu::CommandEncoder,
        resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        if let Some(r) = resources.get_mut::<SceneRenderer>() {
            r.prepare(device, queue, &self.camera, self.viewport_px, &self.scene);
        }
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        resources: &egui_wgpu::CallbackResources,
    ) {
        if let Some(r) = resources.get::<SceneRenderer>() {
            r.paint(pass);
        }
    }
}

/// Create the renderer once, in the renderer's callback resources.
pub fn install(rs: &egui_wgpu::RenderState, depth: Option<wgpu::TextureFormat>) {
    let r = SceneRenderer::new(&rs.device, rs.target_format, depth);
    rs.renderer.write().callback_resources.insert(r);
}
