//! The gap list: a sortable, filterable table of the take's gaps; click to
//! select and jump, Ctrl-click to add to the selection, N / Shift+N for the
//! next and previous gap (as Shogun's findGap or Cortex's "N").

use super::document::Document;
use crate::domain::Gap;
use eframe::egui;
use std::collections::BTreeSet;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SortBy {
    Track,
    Start,
    Length,
}

pub struct GapList {
    pub sort: SortBy,
    pub descending: bool,
    pub min_len: usize,
    pub max_len: usize,
    /// Selected gaps, as (track, start) keys: stable while gaps are edited.
    pub selected: BTreeSet<(usize, usize)>,
    /// The one most recently clicked (next/previous step from it).
    pub cursor: Option<(usize, usize)>,
}

impl Default for GapList {
    fn default() -> Self {
        GapList {
            sort: SortBy::Start,
            descending: false,
            min_len: 1,
            max_len: usize::MAX,
            selected: BTreeSet::new(),
            cursor: None,
        }
    }
}

/// Expected errors above 2 cm show in orange, above 5 cm in red: the gaps to look at.
pub fn expected_error_colour(cm: f64) -> egui::Color32 {
    if cm > 5.0 {
        egui::Color32::from_rgb(240, 90, 80)
    } else if cm > 2.0 {
        egui::Color32::from_rgb(240, 170, 60)
    } else {
        egui::Color32::from_rgb(150, 210, 150)
    }
}

/// A row of the list: a current gap, or a previewed fill awaiting a decision.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    pub gap: Gap,
    pub previewed: bool,
}

impl GapList {
    /// Visible rows in display order.
    pub fn rows(&self, doc: &Document) -> Vec<Row> {
        let mut rows: Vec<Row> = doc
            .gaps
            .iter()
            .filter(|g| g.len >= self.min_len && g.len <= self.max_len)
            .map(|g| Row { gap: *g, previewed: doc.preview.iter().any(|f| f.gap == *g) })
            .collect();
        rows.sort_by_key(|r| match self.sort {
            SortBy::Track => (r.gap.track, r.gap.start, 0),
            SortBy::Start => (r.gap.start, r.gap.track, 0),
            SortBy::Length => (r.gap.len, r.gap.track, r.gap.start),
        });
        if self.descending {
            rows.reverse();
        }
        rows
    }

    pub fn is_selected(&self, g: &Gap) -> bool {
        self.selected.contains(&(g.track, g.start))
    }

    pub fn select_only(&mut self, g: &Gap) {
        self.selected.clear();
        self.selected.insert((g.track, g.start));
        self.cursor = Some((g.track, g.start));
    }

    /// The gap after (or before) the cursor in display order.
    pub fn step(&mut self, doc: &Document, forward: bool) -> Option<Gap> {
        let rows = self.rows(doc);
        if rows.is_empty() {
            return None;
        }
        let at = self.cursor.and_then(|c| rows.iter().position(|r| (r.gap.track, r.gap.start) == c));
        let i = match (at, forward) {
            (None, true) => 0,
            (None, false) => rows.len() - 1,
            (Some(i), true) => (i + 1) % rows.len(),
            (Some(i), false) => (i + rows.len() - 1) % rows.len(),
        };
        let g = rows[i].gap;
        self.select_only(&g);
        Some(g)
    }

    /// Draw the list; returns the gap clicked, to jump to.
    pub fn ui(&mut self, ui: &mut egui::Ui, doc: &Document) -> Option<Gap> {
        let take = doc.take.as_ref()?;
        ui.horizontal(|ui| {
            ui.label("length");
            ui.add(egui::DragValue::new(&mut self.min_len).range(1..=100_000).prefix(">= "));
            let mut max = if self.max_len == usize::MAX { 0 } else { self.max_len };
            ui.add(
                egui::DragValue::new(&mut max)
                    .range(0..=100_000)
                    .prefix("<= ")
                    .custom_formatter(|v, _| if v == 0.0 { "any".into() } else { format!("{v}") }),
            );
            self.max_len = if max == 0 { usize::MAX } else { max };
        });
        let rows = self.rows(doc);
        ui.label(format!("{} gaps shown, {} selected", rows.len(), self.selected.len()));
        let mut clicked = None;
        ui.horizontal(|ui| {
            for (label, s) in [("Track", SortBy::Track), ("Start", SortBy::Start), ("Length", SortBy::Length)] {
                let arrow = if self.sort == s { if self.descending { " (desc)" } else { " (asc)" } } else { "" };
                if ui.selectable_label(self.sort == s, format!("{label}{arrow}")).clicked() {
                    if self.sort == s {
                        self.descending = !self.descending;
                    } else {
                        self.sort = s;
                        self.descending = false;
                    }
                }
            }
        });
        let row_h = 18.0;
        egui::ScrollArea::vertical().id_salt("gap list").show_rows(ui, row_h, rows.len(), |ui, range| {
            for r in &rows[range] {
                let g = r.gap;
                // `auto` says which method it chose and the error its probes had
                let choice = r.previewed.then(|| doc.choice_for(&g)).flatten();
                let status = match (r.previewed, choice) {
                    (true, Some(c)) => match c.expected_error_cm {
                        Some(e) => format!("{} ~{e:.1} cm", c.method),
                        None => format!("{} (no probe)", c.method),
                    },
                    (true, None) => format!("preview ({})", doc.preview_method),
                    (false, _) => "missing".into(),
                };
                // the file's own frame numbers, as the CLI's gap report and Nexus give them
                let start = take.frame_number(g.start);
                let text = format!("{:<12} {:>6} {:>5}  {status}", take.tracks[g.track].name, start, g.len);
                let mut rich = egui::RichText::new(text).monospace();
                if let Some(e) = choice.and_then(|c| c.expected_error_cm) {
                    rich = rich.color(expected_error_colour(e));
                }
                let resp = ui.selectable_label(self.is_selected(&g), rich);
                if resp.clicked() {
                    if ui.input(|i| i.modifiers.command || i.modifiers.shift) {
                        if !self.selected.remove(&(g.track, g.start)) {
                            self.selected.insert((g.track, g.start));
                        }
                        self.cursor = Some((g.track, g.start));
                    } else {
                        self.select_only(&g);
                    }
                    clicked = Some(g);
                }
            }
        });
        clicked
    }
}
