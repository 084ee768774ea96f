//! The timeline: transport (play/pause, speed, frame counter, scrubber), one
//! lane per track with the missing mask, and the selected track's x/y/z
//! trajectories (egui_plot) with gaps, the fill preview and the truth.

use super::document::Document;
use eframe::egui;
use egui_plot::{Legend, Line, LineStyle, Plot, PlotPoints, VLine};

const MISSING: egui::Color32 = egui::Color32::from_rgb(220, 60, 60);
const PREVIEW: egui::Color32 = egui::Color32::from_rgb(255, 160, 40);
const ACCEPTED: egui::Color32 = egui::Color32::from_rgb(90, 220, 120);

pub struct Timeline {
    pub frame: usize,
    pub playing: bool,
    pub speed: f32,
    /// Fractional frame while playing.
    play_pos: f64,
    /// Visible frame range of the lanes.
    pub view: (f64, f64),
    /// The plotted series, rebuilt only when the track, range or document changes.
    plot_cache: Option<((usize, usize, usize, u64), PlotSeries)>,
}

/// x, y, z segments of one track.
type PlotSeries = [Vec<Vec<[f64; 2]>>; 3];

impl Default for Timeline {
    fn default() -> Self {
        Timeline { frame: 0, playing: false, speed: 1.0, play_pos: 0.0, view: (0.0, 0.0), plot_cache: None }
    }
}

/// At most this many points per plotted series, so drawing cost is bounded.
const MAX_PLOT_POINTS: usize = 2000;

/// One axis of a track as plot segments (breaks at missing samples), decimated.
pub fn series(positions: &[glam::DVec3], valid: &[bool], axis: usize, range: (usize, usize)) -> Vec<Vec<[f64; 2]>> {
    let (a, b) = (range.0.min(positions.len()), range.1.min(positions.len()));
    let step = ((b - a) / MAX_PLOT_POINTS).max(1);
    let mut out: Vec<Vec<[f64; 2]>> = Vec::new();
    let mut cur = Vec::new();
    let mut f = a;
    while f < b {
        if valid[f] {
            cur.push([f as f64, positions[f][axis]]);
        } else if !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
        // never step over a missing sample: gaps must show
        f += if (f..(f + step).min(b)).all(|k| valid[k]) { step } else { 1 };
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

impl Timeline {
    pub fn reset(&mut self, frames: usize) {
        self.frame = 0;
        self.play_pos = 0.0;
        self.playing = false;
        self.view = (0.0, frames.max(1) as f64);
        // a new take: its series are not the last one's, even at the same version and length
        self.plot_cache = None;
    }

    /// Advance playback by `dt` seconds at the take's rate.
    pub fn tick(&mut self, dt: f64, rate: f64, frames: usize) {
        if !self.playing || frames == 0 {
            return;
        }
        self.play_pos = (self.play_pos + dt * rate * self.speed as f64) % frames as f64;
        self.frame = self.play_pos as usize;
    }

    pub fn set_frame(&mut self, frame: usize, frames: usize) {
        self.frame = frame.min(frames.saturating_sub(1));
        self.play_pos = self.frame as f64;
    }

    /// Play, speed, the frame (numbered as the file numbers it, from `first`) and the scrub bar.
    pub fn transport_ui(&mut self, ui: &mut egui::Ui, frames: usize, rate: f64, first: usize) {
        ui.horizontal(|ui| {
            if ui.button(if self.playing { "Pause" } else { "Play" }).clicked() {
                self.playing = !self.playing;
                self.play_pos = self.frame as f64;
            }
            egui::ComboBox::from_label("speed").selected_text(format!("{}x", self.speed)).show_ui(ui, |ui| {
                for s in [0.1, 0.25, 0.5, 1.0, 2.0] {
                    ui.selectable_value(&mut self.speed, s, format!("{s}x"));
                }
            });
            let mut f = self.frame + first;
            let last = first + frames.max(1) - 1;
            ui.add(egui::DragValue::new(&mut f).range(first..=last).prefix("frame "));
            ui.label(format!("of {first}–{last}  ({:.2} s into the take)", self.frame as f64 / rate.max(1e-9)));
            ui.spacing_mut().slider_width = (ui.available_width() - 60.0).max(50.0);
            ui.add(egui::Slider::new(&mut f, first..=last).show_value(false).text("scrub"));
            if f != self.frame + first {
                self.set_frame(f.saturating_sub(first), frames);
            }
        });
    }

    /// One lane per track: missing (red), preview (orange), accepted (green).
    pub fn lanes_ui(&mut self, ui: &mut egui::Ui, doc: &Document, selected: &mut Option<usize>) {
        let Some(take) = doc.take.as_ref() else { return };
        let frames = take.frames();
        if self.view.1 <= self.view.0 {
            self.view = (0.0, frames as f64);
        }
        let lane_h = 10.0;
        let name_w = 110.0;
        egui::ScrollArea::vertical().id_salt("lanes").max_height(ui.available_height()).show(ui, |ui| {
            let width = ui.available_width();
            let h = lane_h * take.tracks.len() as f32;
            let (rect, resp) = ui.allocate_exact_size(egui::vec2(width, h), egui::Sense::click_and_drag());
            let p = ui.painter_at(rect);
            let lanes = egui::Rect::from_min_max(rect.min + egui::vec2(name_w, 0.0), rect.max);
            let (v0, v1) = self.view;
            let x_of = |f: f64| lanes.min.x + ((f - v0) / (v1 - v0)) as f32 * lanes.width();
            let clip = ui.clip_rect();
            for (i, t) in take.tracks.iter().enumerate() {
                let y = rect.min.y + i as f32 * lane_h;
                if y + lane_h < clip.min.y || y > clip.max.y {
                    continue;
                }
                let row = egui::Rect::from_min_size(
                    egui::pos2(lanes.min.x, y + 1.0),
                    egui::vec2(lanes.width(), lane_h - 2.0),
                );
                let bg = if Some(i) == *selected { egui::Color32::from_gray(70) } else { egui::Color32::from_gray(45) };
                p.rect_filled(row, 0.0, bg);
                p.text(
                    egui::pos2(rect.min.x + 2.0, y + lane_h * 0.5),
                    egui::Align2::LEFT_CENTER,
                    &t.name,
                    egui::FontId::monospace(8.5),
                    egui::Color32::LIGHT_GRAY,
                );
                let bar = |s: usize, e: usize, c: egui::Color32| {
                    let (x0, x1) = (x_of(s as f64), x_of(e as f64).max(x_of(s as f64) + 1.0));
                    if x1 >= lanes.min.x && x0 <= lanes.max.x {
                        p.rect_filled(
                            egui::Rect::from_x_y_ranges(x0.max(lanes.min.x)..=x1.min(lanes.max.x), row.y_range()),
                            0.0,
                            c,
                        );
                    }
                };
                for g in doc.original_gaps_of(i) {
                    // filled and accepted since the take was opened
                    if t.valid[g.start] {
                        bar(g.start, g.end(), ACCEPTED);
                    }
                }
                for g in doc.gaps.iter().filter(|g| g.track == i) {
                    bar(g.start, g.end(), MISSING);
                }
                for f in doc.preview.iter().filter(|f| f.gap.track == i) {
                    bar(f.gap.start, f.gap.end(), PREVIEW);
                }
            }
            let cx = x_of(self.frame as f64);
            p.line_segment(
                [egui::pos2(cx, rect.min.y), egui::pos2(cx, rect.max.y)],
                egui::Stroke::new(1.5, egui::Color32::WHITE),
            );
            if let Some(pos) = resp.interact_pointer_pos()
                && lanes.contains(pos)
            {
                let f = v0 + ((pos.x - lanes.min.x) / lanes.width()) as f64 * (v1 - v0);
                self.set_frame(f.max(0.0) as usize, frames);
                if resp.clicked() {
                    *selected = Some(((pos.y - rect.min.y) / lane_h) as usize).filter(|i| *i < take.tracks.len());
                }
            }
            if resp.hovered() {
                let (scroll, zoom) = ui.input(|i| (i.smooth_scroll_delta.x, i.zoom_delta()));
                if zoom != 1.0 {
                    let c = self.frame as f64;
                    let half = ((v1 - v0) / zoom as f64 / 2.0).clamp(10.0, frames as f64);
                    self.view = ((c - half).max(0.0), (c + half).min(frames as f64));
                }
                if scroll != 0.0 {
                    let d = -(scroll as f64) / lanes.width() as f64 * (v1 - v0);
                    let d = d.clamp(-v0, frames as f64 - v1);
                    self.view = (v0 + d, v1 + d);
                }
            }
        });
    }

    /// x/y/z of the selected track over the visible range.
    pub fn plot_ui(&mut self, ui: &mut egui::Ui, doc: &Document, track: Option<usize>) {
        let Some(take) = doc.take.as_ref() else { return };
        let Some(ti) = track.filter(|t| *t < take.tracks.len()) else {
            ui.label("Select a track (click a marker, a lane or a gap) to see its trajectories.");
            return;
        };
        let t = &take.tracks[ti];
        let range = (self.view.0.max(0.0) as usize, (self.view.1.ceil() as usize).min(take.frames()));
        let colors = [
            egui::Color32::from_rgb(230, 90, 90),
            egui::Color32::from_rgb(90, 200, 90),
            egui::Color32::from_rgb(90, 140, 240),
        ];
        // x is the file's frame number, as the frame counter and the gap list show it
        let x0 = take.frame_number(0) as f64;
        let x = |f: usize| x0 + f as f64;
        let frame = x(self.frame);
        let key = (ti, range.0, range.1, doc.version);
        if self.plot_cache.as_ref().is_none_or(|(k, _)| *k != key) {
            let s = [0, 1, 2].map(|axis| {
                let mut s = series(&t.positions, &t.valid, axis, range);
                s.iter_mut().flatten().for_each(|p| p[0] += x0);
                s
            });
            self.plot_cache = Some((key, s));
        }
        let cached = self.plot_cache.as_ref().map(|(_, s)| s.clone()).unwrap_or_default();
        Plot::new("trajectory")
            .legend(Legend::default())
            .height(ui.available_height().max(80.0))
            .allow_scroll(false)
            .show(ui, |plot| {
                for (axis, name) in ["x", "y", "z"].iter().enumerate() {
                    for (k, seg) in cached[axis].iter().cloned().enumerate() {
                        let line = Line::new(format!("{} {name}", t.name), PlotPoints::from(seg)).color(colors[axis]);
                        plot.line(line.id((ti, axis, k)));
                    }
                    for f in doc.preview.iter().filter(|f| f.gap.track == ti) {
                        let pts: Vec<[f64; 2]> =
                            f.positions.iter().enumerate().map(|(k, p)| [x(f.gap.start + k), p[axis]]).collect();
                        plot.line(
                            Line::new(format!("fill {name}"), PlotPoints::from(pts))
                                .color(PREVIEW)
                                .style(LineStyle::dashed_loose())
                                .width(2.0),
                        );
                    }
                    if let Some(truth) = doc.truth.as_ref() {
                        let tt = &truth.tracks[ti];
                        for g in doc.original_gaps_of(ti) {
                            let pts: Vec<[f64; 2]> = (g.start.saturating_sub(1)..(g.end() + 1).min(tt.valid.len()))
                                .filter(|f| tt.valid[*f])
                                .map(|f| [x(f), tt.positions[f][axis]])
                                .collect();
                            plot.line(
                                Line::new(format!("truth {name}"), PlotPoints::from(pts))
                                    .color(egui::Color32::GRAY)
                                    .width(1.0),
                            );
                        }
                    }
                }
                for g in doc.gaps.iter().filter(|g| g.track == ti) {
                    plot.span(
                        egui_plot::Span::new("missing", x(g.start)..=x(g.end())).fill(MISSING.gamma_multiply(0.25)),
                    );
                }
                plot.vline(VLine::new("frame", frame).color(egui::Color32::WHITE));
            });
    }
}
