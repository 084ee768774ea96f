//! The take: tracks of 3-D positions with a validity mask, a frame rate, an
//! optional skeleton and where it came from. Positions are held in
//! millimetres; readers and writers convert at the boundary.

use super::skeleton::Skeleton;
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Length units a file may use. Internally every position is in millimetres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum LengthUnit {
    Millimetre,
    Centimetre,
    Metre,
    Inch,
    /// ASF's `:units length L`: one unit is 1/L inch.
    AsfLength(f64),
}

impl LengthUnit {
    /// How many millimetres one unit is.
    pub fn to_mm(self) -> f64 {
        match self {
            LengthUnit::Millimetre => 1.0,
            LengthUnit::Centimetre => 10.0,
            LengthUnit::Metre => 1000.0,
            LengthUnit::Inch => 25.4,
            LengthUnit::AsfLength(l) => 25.4 / l,
        }
    }

    /// Parse a C3D/TRC unit string ("mm", "cm", "m", "in").
    pub fn parse(s: &str) -> Option<LengthUnit> {
        match s.trim().to_ascii_lowercase().as_str() {
            "mm" | "millimeter" | "millimetre" | "millimeters" => Some(LengthUnit::Millimetre),
            "cm" | "centimeter" | "centimetre" => Some(LengthUnit::Centimetre),
            "m" | "meter" | "metre" | "meters" => Some(LengthUnit::Metre),
            "in" | "inch" | "inches" => Some(LengthUnit::Inch),
            _ => None,
        }
    }

    pub fn label(self) -> String {
        match self {
            LengthUnit::Millimetre => "mm".into(),
            LengthUnit::Centimetre => "cm".into(),
            LengthUnit::Metre => "m".into(),
            LengthUnit::Inch => "in".into(),
            LengthUnit::AsfLength(l) => format!("asf-length {l} (1/{l} in)"),
        }
    }
}

/// The file format a take was read from (or is written to).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Format {
    Bvh,
    AsfAmc,
    C3d,
    Trc,
}

impl Format {
    /// Every format, in the order dialogs list them.
    pub const ALL: [Format; 4] = [Format::C3d, Format::Trc, Format::Bvh, Format::AsfAmc];

    /// What a file dialog calls it.
    pub fn description(self) -> &'static str {
        match self {
            Format::C3d => "C3D",
            Format::Trc => "TRC",
            Format::Bvh => "BVH",
            Format::AsfAmc => "ASF/AMC (the .amc; its .asf is found beside it)",
        }
    }

    /// The extensions of files of this format that are opened.
    pub fn extensions(self) -> &'static [&'static str] {
        match self {
            Format::C3d => &["c3d"],
            Format::Trc => &["trc"],
            Format::Bvh => &["bvh"],
            Format::AsfAmc => &["amc"],
        }
    }

    /// Every extension a take is opened from.
    pub fn all_extensions() -> Vec<&'static str> {
        Format::ALL.iter().flat_map(|f| f.extensions().iter().copied()).collect()
    }

    pub fn name(self) -> &'static str {
        match self {
            Format::Bvh => "bvh",
            Format::AsfAmc => "amc",
            Format::C3d => "c3d",
            Format::Trc => "trc",
        }
    }

    /// The format that a path's extension names.
    pub fn from_path(path: &std::path::Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "bvh" => Some(Format::Bvh),
            "amc" => Some(Format::AsfAmc),
            "c3d" => Some(Format::C3d),
            "trc" => Some(Format::Trc),
            _ => None,
        }
    }
}

/// Where a take came from, so exports can say so and keep the original's layout.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Provenance {
    pub path: String,
    pub format: Format,
    /// The unit of the source file; writers of the same format use it again.
    pub unit: LengthUnit,
    /// Notes a reader wants to pass on (e.g. "analog channels dropped").
    pub notes: Vec<String>,
    /// What a reader decided about a file that disagrees with itself or is
    /// damaged (e.g. "POINT:UNITS is absent: read as mm"): the CLI prints
    /// them as warnings on every command, `info` lists them with the notes.
    #[serde(default)]
    pub warnings: Vec<String>,
    /// Subject measurements the file carries (C3D `PROCESSING`: leg length,
    /// knee and ankle widths, … in mm), for the marker-set solve.
    #[serde(default)]
    pub subject: std::collections::BTreeMap<String, f64>,
    /// Samples a fill made rather than a camera measured: kept with the file
    /// (a C3D `GAPLESS` group, a `.gapless.json` beside a TRC or BVH) so a
    /// reopened file still says what was filled, and by what.
    #[serde(default)]
    pub filled: Vec<FillRecord>,
    /// What a C3D source holds beside its points (analog samples, force
    /// plates, events, …), written back with the take. Not in a session
    /// file: a session re-reads its source.
    #[serde(skip)]
    pub c3d: Option<std::sync::Arc<C3dKept>>,
    /// The number the source gave the take's first frame (a C3D header's
    /// first frame, a TRC's first `Frame#`; 1 where it gives none): writers
    /// and the gap report number frames from it, as Nexus and QTM show them.
    #[serde(default = "first_frame_one")]
    pub first_frame: usize,
    /// The time of the first frame (s): a TRC's first `Time`, or a C3D's
    /// (first frame − 1) / rate, as its events' times count. TRC writes it
    /// back, so the take stays in step with force data beside it (OpenSim).
    #[serde(default)]
    pub start_time: f64,
    /// The vertical axis (1 y, 2 z) where the reader found it in the file's
    /// data rather than its format's convention (a TRC, which has none:
    /// OpenSim's and a skeleton's are Y-up, a lab's Z-up); `None`: the
    /// format's (see [`Take::up_axis`]).
    #[serde(default)]
    pub up: Option<usize>,
}

fn first_frame_one() -> usize {
    1
}

/// What a C3D file holds beside its points, kept so that a take filled and
/// written back as C3D loses nothing a lab relies on: every parameter Gapless
/// does not write itself (force plates, events, subjects, the `PROCESSING`
/// measurements, the manufacturer, …) and the analog samples (force plates,
/// EMG), as they were stored. `src/io/c3d.rs` reads and writes it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct C3dKept {
    /// Groups in file order: name (as stored) and description.
    pub groups: Vec<(String, String)>,
    /// Parameters in file order.
    pub params: Vec<C3dParam>,
    /// Frames the analog samples were read for (the take's frames then).
    pub frames: usize,
    /// The point rate the file was read at (Hz).
    pub rate: f64,
    /// Analog samples per point frame (channels × samples per channel).
    pub analog_per_frame: usize,
    /// Analog samples per channel per point frame.
    pub analog_per_channel: usize,
    /// The analog samples, frame-major, as stored (before `ANALOG:OFFSET`,
    /// `SCALE` and `GEN_SCALE` are applied, which the kept parameters still say).
    pub analog: Vec<f32>,
}

/// One stored C3D parameter: its group's name, its name and description as
/// stored, its type (−1 characters, 1 byte, 2 integer, 4 float), dimensions
/// and data (little-endian, whatever processor the file was written on).
#[derive(Debug, Clone, PartialEq)]
pub struct C3dParam {
    pub group: String,
    pub name: String,
    pub description: String,
    pub kind: i8,
    pub dims: Vec<u8>,
    pub data: Vec<u8>,
}

impl Provenance {
    /// A take built in code (a test, a synthetic take) as if read from a TRC
    /// file named `path`, in mm, with nothing else to pass on.
    pub fn built(path: &str) -> Provenance {
        Provenance {
            path: path.into(),
            format: Format::Trc,
            unit: LengthUnit::Millimetre,
            notes: vec![],
            warnings: vec![],
            subject: Default::default(),
            filled: vec![],
            c3d: None,
            first_frame: 1,
            start_time: 0.0,
            up: None,
        }
    }
}

/// One filled gap, as the file remembers it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FillRecord {
    pub track: String,
    /// First frame (0-based) and length.
    pub start: usize,
    pub len: usize,
    pub method: String,
    /// `auto`'s expected error (cm), where it measured one.
    pub expected_error_cm: Option<f64>,
}

impl Take {
    /// Per track, the samples a recorded fill made.
    pub fn filled_mask(&self) -> Vec<Vec<bool>> {
        let mut m: Vec<Vec<bool>> = self.tracks.iter().map(|t| vec![false; t.valid.len()]).collect();
        for r in &self.provenance.filled {
            if let Some(i) = self.track_index(&r.track) {
                let end = r.start.saturating_add(r.len).min(m[i].len());
                m[i][r.start.min(end)..end].iter_mut().for_each(|x| *x = true);
            }
        }
        m
    }
}

/// What a track holds. C3D files from Vicon keep a model's outputs (joint
/// angles, forces, moments, powers) as points beside the markers; they are
/// kept and written back, but never filled, drawn as markers or used as a
/// fill's neighbours.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum TrackKind {
    /// A marker or joint position.
    #[default]
    Marker,
    /// A virtual marker a model computed (`POINT:MODELED_MARKERS`): a
    /// position, but not a measurement.
    Modelled,
    /// An angle, force, moment, power or scalar stored as a point: not a position.
    Output(OutputKind),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum OutputKind {
    Angle,
    Force,
    Moment,
    Power,
    Scalar,
}

impl TrackKind {
    /// A measured (or to-be-filled) position: what fills and views work on.
    pub fn is_marker(self) -> bool {
        self == TrackKind::Marker
    }

    /// A model's output stored as a point (an angle, force, …): not a position.
    pub fn is_output(self) -> bool {
        matches!(self, TrackKind::Output(_))
    }

    /// The C3D `POINT` parameter that lists tracks of this kind, if any.
    pub fn c3d_list(self) -> Option<&'static str> {
        match self {
            TrackKind::Marker => None,
            TrackKind::Modelled => Some("MODELED_MARKERS"),
            TrackKind::Output(OutputKind::Angle) => Some("ANGLES"),
            TrackKind::Output(OutputKind::Force) => Some("FORCES"),
            TrackKind::Output(OutputKind::Moment) => Some("MOMENTS"),
            TrackKind::Output(OutputKind::Power) => Some("POWERS"),
            TrackKind::Output(OutputKind::Scalar) => Some("SCALARS"),
        }
    }

    /// Every kind that a C3D list names, in the order the lists are read.
    pub const LISTED: [TrackKind; 6] = [
        TrackKind::Output(OutputKind::Angle),
        TrackKind::Output(OutputKind::Force),
        TrackKind::Output(OutputKind::Moment),
        TrackKind::Output(OutputKind::Power),
        TrackKind::Output(OutputKind::Scalar),
        TrackKind::Modelled,
    ];
}

/// One named joint or marker: positions in millimetres and a validity mask.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Track {
    pub name: String,
    pub positions: Vec<DVec3>,
    /// `true` where the sample was observed (or accepted as filled).
    pub valid: Vec<bool>,
    #[serde(default)]
    pub kind: TrackKind,
    /// The capture system's residual per sample (mm), where the file has one
    /// (C3D); 0 means computed, not measured, per the C3D User Guide.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub residual: Option<Vec<f32>>,
}

/// The vertical axis of a capture whose file does not say (1 y, 2 z): the
/// one along which the observed markers of a frame spread the most (their
/// median absolute deviation, which a point left at the origin, a root
/// joint or a static marker, hardly moves), by the median over up to 400
/// frames with 3 or more markers seen. A person standing, walking or
/// running is taller than deep or wide, lower-body sets too (pelvis to toes
/// against one stride). `None` where neither axis leads by a quarter (a
/// take lying down, or too few markers): the format's convention holds
/// there.
pub fn vertical_of(tracks: &[&Track]) -> Option<usize> {
    fn median(v: &mut [f64]) -> Option<f64> {
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied()
    }
    let frames = tracks.iter().map(|t| t.positions.len().min(t.valid.len())).max().unwrap_or(0);
    let step = frames.div_ceil(400).max(1);
    let mut spread: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
    for f in (0..frames).step_by(step) {
        let seen: Vec<DVec3> = tracks
            .iter()
            .filter(|t| t.kind.is_marker() && t.valid.get(f) == Some(&true))
            .filter_map(|t| t.positions.get(f).copied())
            .collect();
        if seen.len() < 3 {
            continue;
        }
        for (k, axis) in [1, 2].into_iter().enumerate() {
            let mut along: Vec<f64> = seen.iter().map(|p| p[axis]).collect();
            let centre = median(&mut along).unwrap_or_default();
            let mut off: Vec<f64> = along.iter().map(|x| (x - centre).abs()).collect();
            spread[k].extend(median(&mut off));
        }
    }
    let (y, z) = (median(&mut spread[0])?, median(&mut spread[1])?);
    if y > 1.25 * z {
        Some(1)
    } else if z > 1.25 * y {
        Some(2)
    } else {
        None
    }
}

impl Track {
    pub fn new(name: impl Into<String>, frames: usize) -> Track {
        Track {
            name: name.into(),
            positions: vec![DVec3::ZERO; frames],
            valid: vec![false; frames],
            kind: TrackKind::Marker,
            residual: None,
        }
    }

    /// A track observed in every frame (a skeleton's FK).
    pub fn complete(name: impl Into<String>, positions: Vec<DVec3>) -> Track {
        let valid = vec![true; positions.len()];
        Track { name: name.into(), positions, valid, kind: TrackKind::Marker, residual: None }
    }

    pub fn missing_count(&self) -> usize {
        self.valid.iter().filter(|v| !**v).count()
    }
}

/// A take: everything Gapless knows about one recording.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Take {
    pub frame_rate: f64,
    pub tracks: Vec<Track>,
    pub skeleton: Option<Skeleton>,
    pub provenance: Provenance,
}

impl Take {
    pub fn frames(&self) -> usize {
        self.tracks.first().map_or(0, |t| t.positions.len())
    }

    /// The number the file gives the frame at `index` (from the source's
    /// first frame), as the gap report and the editor show it.
    pub fn frame_number(&self, index: usize) -> usize {
        self.provenance.first_frame + index
    }

    pub fn duration_s(&self) -> f64 {
        if self.frame_rate > 0.0 { self.frames() as f64 / self.frame_rate } else { 0.0 }
    }

    pub fn missing_samples(&self) -> usize {
        self.tracks.iter().map(Track::missing_count).sum()
    }

    /// The vertical axis (0 x, 1 y, 2 z): what the reader found (a TRC's
    /// markers), else the format's: BVH and ASF/AMC are Y-up, C3D and TRC
    /// captures Z-up (the lab floor is the XY plane).
    pub fn up_axis(&self) -> usize {
        self.provenance.up.unwrap_or(match self.provenance.format {
            Format::Bvh | Format::AsfAmc => 1,
            Format::C3d | Format::Trc => 2,
        })
    }

    /// Leave out a model's outputs (a TRC holds positions only: see
    /// [`crate::io::write_take`]); how many there were.
    pub fn drop_outputs(&mut self) -> usize {
        let before = self.tracks.len();
        self.tracks.retain(|t| !t.kind.is_output());
        before - self.tracks.len()
    }

    pub fn track_index(&self, name: &str) -> Option<usize> {
        self.tracks.iter().position(|t| t.name == name)
    }

    /// Check invariants every reader must leave true; a failure names what broke.
    pub fn validate(&self) -> Result<(), InvalidTake> {
        if !(self.frame_rate.is_finite() && self.frame_rate > 0.0) {
            return Err(InvalidTake(format!("frame rate {} is not a positive number", self.frame_rate)));
        }
        if self.tracks.is_empty() {
            return Err(InvalidTake("no tracks".into()));
        }
        let n = self.frames();
        if n == 0 {
            return Err(InvalidTake("zero frames".into()));
        }
        for t in &self.tracks {
            if t.positions.len() != n || t.valid.len() != n {
                return Err(InvalidTake(format!("track {} has {} frames, expected {n}", t.name, t.positions.len())));
            }
            if let Some(r) = t.residual.as_ref().filter(|r| r.len() != n) {
                return Err(InvalidTake(format!("track {} has {} residuals for {n} frames", t.name, r.len())));
            }
            for (f, (p, v)) in t.positions.iter().zip(&t.valid).enumerate() {
                if *v && !p.is_finite() {
                    return Err(InvalidTake(format!("track {} frame {} is not finite", t.name, f + 1)));
                }
            }
        }
        Ok(())
    }
}

message_error!(
    /// A take or skeleton that breaks an invariant every reader must leave true
    /// (the message names the track, joint or frame).
    InvalidTake
);
