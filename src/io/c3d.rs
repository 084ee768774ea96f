//! C3D, read and written by our own small spec-true code (the C3D User
//! Guide, c3d.org), and checked in the tests against ezc3d and py-c3d.
//!
//! Reading follows the reference readers where a file disagrees with
//! itself, and says what disagreed in the take's warnings (`gapless info`):
//!
//! - **Points**: `POINT:USED` (as ezc3d) drives the layout, else the
//!   header's count; labels come from `POINT:LABELS`, `LABELS2`, … (more
//!   than 255 points), and a point without a label is named `pointN`.
//! - **Frames**: the header's first and last frame; a long capture says
//!   more in `TRIAL:ACTUAL_START_FIELD`/`ACTUAL_END_FIELD` (two 16-bit words
//!   each, as py-c3d reads them) or a float `POINT:FRAMES`/`LONG_FRAMES`;
//!   a header at 65,535 frames with `POINT:FRAMES` of -1 or 65,535 and
//!   nothing else means "read to the end" (as ezc3d does). A file that holds
//!   fewer frames than it declares is read as far as it goes, and says so.
//! - **Analog data** (force plates, EMG) is not edited, only kept: its size
//!   per frame comes from `ANALOG:USED` × the rate ratio, or the header's
//!   count where those are absent or do not fit the data section. Where the
//!   parameters account for it exactly, the samples are kept as stored, with
//!   every parameter and group (events, force plates, subjects, …), in the
//!   take's [`C3dKept`], and the writer writes them back; otherwise they are
//!   skipped, and a written C3D says it dropped them.
//! - **Units**: `POINT:UNITS`, millimetres when absent (and said so).
//! - **Scale**: `POINT:SCALE`, else the header's; negative means float data.
//! - **Validity** from the fourth word, per the spec: negative as a signed
//!   16-bit value is invalid. Float files store it as a float; -1.0, and
//!   65535.0 (the unsigned form of -1, which some writers store), are
//!   invalid. ezc3d and py-c3d do not flag 65535.0; the tests account for it.
//! - **Model outputs**: points listed in `POINT:ANGLES`, `FORCES`,
//!   `MOMENTS`, `POWERS`, `SCALARS` or `MODELED_MARKERS` get that
//!   [`TrackKind`] and are written back to the same lists.
//! - Intel, DEC (VAX floats: 16-bit halves swapped, exponent bias 2
//!   higher) and SGI/MIPS (big-endian) files, integer and float.

use super::{IoError, IoResult};
use crate::domain::{C3dKept, C3dParam, Format, LengthUnit, Provenance, Take, Track, TrackKind};
use glam::DVec3;
use std::collections::HashMap;
use std::path::Path;

const INTEL: u8 = 84;
const DEC: u8 = 85;
const MIPS: u8 = 86;

/// Bounds-checked little reads in a file's processor format.
struct Bytes<'a> {
    b: &'a [u8],
    processor: u8,
}

impl Bytes<'_> {
    fn u8(&self, at: usize) -> Option<u8> {
        self.b.get(at).copied()
    }

    fn u16(&self, at: usize) -> Option<u16> {
        let w = self.b.get(at..at + 2)?;
        Some(if self.processor == MIPS { u16::from_be_bytes([w[0], w[1]]) } else { u16::from_le_bytes([w[0], w[1]]) })
    }

    fn i16(&self, at: usize) -> Option<i16> {
        self.u16(at).map(|v| v as i16)
    }

    fn f32(&self, at: usize) -> Option<f32> {
        let w = self.b.get(at..at + 4)?;
        Some(match self.processor {
            MIPS => f32::from_be_bytes([w[0], w[1], w[2], w[3]]),
            // DEC floats: swapped 16-bit halves and an exponent bias 2 higher
            DEC => {
                if w == [0, 0, 0, 0] {
                    0.0
                } else {
                    f32::from_le_bytes([w[2], w[3], w[0], w[1]]) / 4.0
                }
            }
            _ => f32::from_le_bytes([w[0], w[1], w[2], w[3]]),
        })
    }
}

/// Is a float file's fourth word the mark of an invalid sample?
pub fn float_word_invalid(word: f32) -> bool {
    if !word.is_finite() || word < 0.0 {
        return true;
    }
    // 32768..=65535 are negative as a signed 16-bit word
    let w = word.round() as i64;
    (w & 0x8000) != 0
}

/// A kept parameter's numbers (none for a character parameter), in file
/// order: what [`crate::io::force_plates`] reads the plates from.
pub fn numbers_of(p: &C3dParam) -> Vec<f64> {
    match Param::of(p) {
        Param::Floats(v) => v.into_iter().map(f64::from).collect(),
        Param::Ints(v) => v.into_iter().map(f64::from).collect(),
        Param::Bytes(v) => v.into_iter().map(f64::from).collect(),
        Param::Chars { .. } => vec![],
    }
}

/// A kept character parameter's strings (one per column), trimmed.
pub fn strings_of(p: &C3dParam) -> Vec<String> {
    Param::of(p).strings()
}

/// A parameter's value, as stored.
#[derive(Debug, Clone)]
enum Param {
    Chars { dims: Vec<usize>, bytes: Vec<u8> },
    Ints(Vec<i16>),
    Bytes(Vec<u8>),
    Floats(Vec<f32>),
}

impl Param {
    /// A stored parameter's value (its numbers already little-endian).
    fn of(p: &C3dParam) -> Param {
        match p.kind {
            -1 => Param::Chars { dims: p.dims.iter().map(|d| *d as usize).collect(), bytes: p.data.clone() },
            1 => Param::Bytes(p.data.clone()),
            2 => Param::Ints(p.data.chunks_exact(2).map(|c| i16::from_le_bytes([c[0], c[1]])).collect()),
            _ => Param::Floats(p.data.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()),
        }
    }

    fn int(&self) -> Option<i64> {
        self.float().map(|x| x as i64)
    }

    /// The first value of a numeric parameter.
    fn float(&self) -> Option<f64> {
        match self {
            Param::Floats(v) => v.first().map(|x| *x as f64),
            Param::Ints(v) => v.first().map(|x| *x as f64),
            Param::Bytes(v) => v.first().map(|x| *x as f64),
            Param::Chars { .. } => None,
        }
    }

    /// Strings of a character parameter: one per column of its first dimension.
    fn strings(&self) -> Vec<String> {
        let Param::Chars { dims, bytes } = self else { return vec![] };
        let text = |b: &[u8]| String::from_utf8_lossy(b).trim_matches(['\0', ' ']).to_string();
        match dims.as_slice() {
            [] => vec![text(bytes)],
            [_] => vec![text(bytes)],
            // a zero first dimension holds no text, however many columns it claims
            [0, ..] => vec![],
            [len, ..] => bytes.chunks_exact(*len).map(text).collect(),
        }
    }
}

/// The parameter section: GROUP:NAME → value (names upper-cased, as py-c3d
/// does), and every group and parameter as stored, in file order, to write back.
type Parameters = (HashMap<String, Param>, Vec<(String, String)>, Vec<C3dParam>);

fn parameters(path: &Path, r: &Bytes, start: usize, end: usize) -> IoResult<Parameters> {
    let mut groups: HashMap<i8, String> = HashMap::new();
    let mut raw: Vec<(i8, String, Param)> = Vec::new();
    let mut stored_groups: Vec<(i8, String, String)> = Vec::new();
    let mut stored: Vec<(i8, C3dParam)> = Vec::new();
    let mut at = start + 4;
    let end = end.min(r.b.len());
    let bad = |at: usize, what: &str| IoError::at_byte(path, at as u64, format!("parameter section: {what}"));
    while at + 2 <= end {
        let len = (r.u8(at).ok_or_else(|| bad(at, "ends early"))? as i8).unsigned_abs() as usize;
        let id = r.u8(at + 1).ok_or_else(|| bad(at, "ends early"))? as i8;
        if len == 0 {
            break;
        }
        let name_at = at + 2;
        let name = r.b.get(name_at..name_at + len).ok_or_else(|| bad(name_at, "a name runs past the end"))?;
        let as_stored = String::from_utf8_lossy(name).trim().to_string();
        let name = as_stored.to_ascii_uppercase();
        let off_at = name_at + len;
        let next = r.i16(off_at).ok_or_else(|| bad(off_at, "ends early"))?;
        let body = off_at + 2;
        if id < 0 {
            // (a crafted id of -128 has no positive twin: its group is never used)
            groups.insert(id.wrapping_neg(), name);
            let description = description(r, body).unwrap_or_default();
            stored_groups.push((id.wrapping_neg(), as_stored, description));
        } else if id > 0 {
            // type, dimensions, data; a malformed parameter is skipped, not fatal
            if let Some(p) = stored_parameter(r, body, as_stored) {
                raw.push((id, name, Param::of(&p)));
                stored.push((id, p));
            }
        }
        if next <= 0 {
            break;
        }
        at = off_at + next as usize;
    }
    let mut out = HashMap::new();
    for (id, name, p) in raw {
        if let Some(g) = groups.get(&id) {
            out.insert(format!("{g}:{name}"), p);
        }
    }
    // a parameter whose group is never declared has no name to be written under
    let group_name = |id: i8| stored_groups.iter().find(|g| g.0 == id).map(|g| g.1.clone());
    let kept = stored
        .into_iter()
        .filter_map(|(id, mut p)| {
            p.group = group_name(id)?;
            Some(p)
        })
        .collect();
    Ok((out, stored_groups.into_iter().map(|(_, n, d)| (n, d)).collect(), kept))
}

/// A parameter as stored, its numbers made little-endian: type, dimensions,
/// data, description. `group` is filled in by the caller.
fn stored_parameter(r: &Bytes, at: usize, name: String) -> Option<C3dParam> {
    let kind = r.u8(at)? as i8;
    let nd = r.u8(at + 1)? as usize;
    let dims: Vec<u8> = r.b.get(at + 2..at + 2 + nd)?.to_vec();
    // up to 255 dimensions of up to 255: the product can overflow
    let count = dims.iter().try_fold(1usize, |a, d| a.checked_mul(*d as usize))?;
    let from = at + 2 + nd;
    if count.checked_mul(kind.unsigned_abs() as usize)? > r.b.len().saturating_sub(from) {
        return None;
    }
    let data: Vec<u8> = match kind {
        -1 | 1 => r.b.get(from..from + count)?.to_vec(),
        2 => (0..count).map(|i| r.i16(from + 2 * i).map(i16::to_le_bytes)).collect::<Option<Vec<_>>>()?.concat(),
        4 => (0..count).map(|i| r.f32(from + 4 * i).map(f32::to_le_bytes)).collect::<Option<Vec<_>>>()?.concat(),
        _ => return None,
    };
    let size = kind.unsigned_abs() as usize * count;
    let description = description(r, from + size).unwrap_or_default();
    Some(C3dParam { group: String::new(), name, description, kind, dims, data })
}

/// The description that ends a group or parameter record: a length byte, then text.
fn description(r: &Bytes, at: usize) -> Option<String> {
    let len = r.u8(at)? as usize;
    Some(String::from_utf8_lossy(r.b.get(at + 1..at + 1 + len)?).trim().to_string())
}

pub fn read(path: &Path, bytes: &[u8]) -> IoResult<Take> {
    if bytes.len() < 512 {
        return Err(IoError::at_byte(path, bytes.len() as u64, "shorter than a C3D header (512 bytes)"));
    }
    if bytes[1] != 0x50 {
        return Err(IoError::at_byte(path, 1, "not a C3D file (header key is not 0x50)"));
    }
    let pblock = bytes[0] as usize;
    if pblock == 0 || pblock * 512 > bytes.len() {
        return Err(IoError::at_byte(path, 0, format!("parameter block {pblock} points past the end of the file")));
    }
    let pstart = (pblock - 1) * 512;
    let processor = bytes[pstart + 3];
    if ![INTEL, DEC, MIPS].contains(&processor) {
        return Err(IoError::at_byte(path, (pstart + 3) as u64, format!("unknown processor type {processor}")));
    }
    let r = Bytes { b: bytes, processor };
    let hdr = |at: usize| r.u16(at).unwrap_or(0);
    let header_points = hdr(2) as usize;
    let header_analog = hdr(4) as usize;
    let (first, last) = (hdr(6) as usize, hdr(8) as usize);
    let header_scale = r.f32(12).unwrap_or(-1.0);
    let data_start = hdr(16) as usize;
    let header_rate = r.f32(20).unwrap_or(0.0) as f64;
    if data_start <= pblock || (data_start - 1) * 512 > bytes.len() {
        return Err(IoError::at_byte(
            path,
            16,
            format!("data start block {data_start} points past the end of the file"),
        ));
    }
    let base = (data_start - 1) * 512;
    let (params, stored_groups, stored_params) = parameters(path, &r, pstart, base)?;
    let get = |k: &str| params.get(k);
    let mut notes: Vec<String> = Vec::new();
    let mut warnings: Vec<String> = Vec::new();

    // points: POINT:USED drives the layout, as ezc3d reads it
    let used = get("POINT:USED").and_then(Param::int).map(|u| u as u16 as usize);
    let points = used.unwrap_or(header_points);
    if used.is_some_and(|u| u != header_points) {
        warnings.push(format!("the header says {header_points} points and POINT:USED {points}: read {points}"));
    }
    if points == 0 {
        return Err(IoError::new(path, "no 3-D points (POINT:USED is 0): Gapless reads 3-D points only"));
    }
    let mut labels: Vec<String> = get("POINT:LABELS").map(Param::strings).unwrap_or_default();
    for k in 2.. {
        match get(&format!("POINT:LABELS{k}")) {
            Some(p) => labels.extend(p.strings()),
            None => break,
        }
    }
    if labels.len() < points {
        warnings.push(format!("{} of {points} points have no label (named pointN)", points - labels.len().min(points)));
    }
    // scale, rate, units
    let scale = get("POINT:SCALE").and_then(Param::float).unwrap_or(header_scale as f64);
    let float = scale < 0.0;
    let rate = get("POINT:RATE").and_then(Param::float).filter(|r| *r > 0.0).unwrap_or(header_rate);
    if !(rate.is_finite() && rate > 0.0) {
        return Err(IoError::new(path, format!("POINT:RATE {rate} is not a positive number")));
    }
    let unit = match get("POINT:UNITS").map(Param::strings).and_then(|v| v.into_iter().next()) {
        Some(u) => LengthUnit::parse(&u).unwrap_or_else(|| {
            warnings.push(format!("POINT:UNITS '{u}' is not a length unit: read as mm"));
            LengthUnit::Millimetre
        }),
        None => {
            warnings.push("POINT:UNITS is absent: read as mm".into());
            LengthUnit::Millimetre
        }
    };
    // the vertical: the axis POINT:Y_SCREEN puts up on the screen where it is Y (a C3D is Z-up
    // by convention, which a Z there or no Y_SCREEN leaves as it is)
    let up = get("POINT:Y_SCREEN")
        .map(Param::strings)
        .and_then(|v| v.into_iter().next())
        .filter(|s| s.trim().trim_start_matches(['+', '-']).eq_ignore_ascii_case("Y"))
        .map(|_| 1);
    // analog samples per frame: ANALOG:USED × rate ratio, or the header's count
    let word = if float { 4 } else { 2 };
    let point_bytes = points * 4 * word;
    let analog_used = get("ANALOG:USED").and_then(Param::int).unwrap_or(0).max(0) as usize;
    let analog_rate = get("ANALOG:RATE").and_then(Param::float).filter(|r| *r > 0.0);
    // (a rate ratio no file can hold is no count: checked, not wrapped)
    let from_params = analog_rate.and_then(|ar| {
        let ratio = (ar / rate).round();
        (ratio.is_finite() && (0.0..=u32::MAX as f64).contains(&ratio))
            .then(|| analog_used.checked_mul(ratio as usize))
            .flatten()
    });
    let avail = bytes.len() - base;
    // frames the header and the parameters declare
    let header_frames = if last >= first { last - first + 1 } else { 0 };
    let trial = |k: &str| -> Option<usize> {
        let Some(Param::Ints(w)) = get(k) else { return None };
        (w.len() >= 2).then(|| w[0] as u16 as usize + ((w[1] as u16 as usize) << 16))
    };
    let long = match (trial("TRIAL:ACTUAL_START_FIELD"), trial("TRIAL:ACTUAL_END_FIELD")) {
        (Some(s), Some(e)) if e >= s => Some(e - s + 1),
        _ => None,
    }
    .or_else(|| match get("POINT:LONG_FRAMES").or(get("POINT:FRAMES")) {
        Some(Param::Floats(v)) => v.first().map(|f| *f as usize),
        _ => None,
    });
    let frames_param = get("POINT:FRAMES").and_then(Param::int).map(|f| f as u16 as usize);
    let declared = match long {
        Some(l) if l > header_frames => l,
        _ => header_frames,
    };
    let analog_words = {
        let fits = |a: usize| {
            a.checked_mul(word)
                .and_then(|b| b.checked_add(point_bytes))
                .is_some_and(|b| b > 0 && avail / b >= declared.max(1))
        };
        let header_count = header_analog;
        match from_params {
            Some(a) if fits(a) => a,
            Some(a) if fits(header_count) => {
                warnings.push(format!(
                    "ANALOG:USED × rate ratio gives {a} analog samples per frame, which the data section does not hold: \
                     read with the header's {header_count}"
                ));
                header_count
            }
            Some(a) => a,
            None => header_count,
        }
    };
    let frame_bytes =
        analog_words.checked_mul(word).and_then(|b| b.checked_add(point_bytes)).filter(|b| *b > 0).ok_or_else(
            || IoError::new(path, format!("{analog_words} analog samples per frame: more than a file holds")),
        )?;
    let to_end = avail / frame_bytes;
    let frames = if header_frames == 65535 && long.is_none() && frames_param.is_none_or(|f| f == 65535) {
        // a capture past 65,535 frames that says so nowhere else: read to the end, as ezc3d does
        to_end
    } else if to_end < declared {
        warnings.push(format!("the file holds {to_end} of the {declared} frames it declares: read {to_end}"));
        to_end
    } else {
        declared
    };
    if let Some(f) = frames_param.filter(|f| *f != frames && *f != 65535 && frames < 65535) {
        warnings.push(format!("POINT:FRAMES says {f}; the header's first and last frame give {frames}: read {frames}"));
    }
    if frames == 0 {
        return Err(IoError::new(path, "zero frames"));
    }
    // analog samples are kept, to be written back, where the parameters account for them exactly
    let keep_analog =
        analog_words > 0 && analog_used > 0 && from_params == Some(analog_words) && analog_words % analog_used == 0;
    let unsigned = get("ANALOG:FORMAT")
        .map(Param::strings)
        .and_then(|v| v.into_iter().next())
        .is_some_and(|f| f.eq_ignore_ascii_case("UNSIGNED"));
    if keep_analog {
        let per_channel = analog_words / analog_used;
        notes.push(format!(
            "analog: {analog_used} channels at {} Hz (kept, written back to C3D)",
            analog_rate.unwrap_or(rate * per_channel as f64)
        ));
    } else if analog_words > 0 {
        notes.push(format!("analog: {analog_used} channels (not kept)"));
    }
    // what else is kept, for `info` to say
    let used = |k: &str| get(k).and_then(Param::int).filter(|n| *n > 0);
    if let Some(n) = used("FORCE_PLATFORM:USED") {
        let kept =
            if keep_analog { "kept with the analog channels" } else { "not kept: their analog channels are not" };
        notes.push(format!("force plates: {n} ({kept})"));
    }
    if let Some(n) = used("EVENT:USED") {
        notes.push(format!("events: {n} (kept)"));
    }
    let mut analog: Vec<f32> = Vec::with_capacity(if keep_analog { frames * analog_words } else { 0 });
    // model outputs, by the lists that name them
    let mut kinds = vec![TrackKind::Marker; points];
    let names: Vec<String> = (0..points)
        .map(|j| labels.get(j).filter(|s| !s.is_empty()).cloned().unwrap_or(format!("point{}", j + 1)))
        .collect();
    for kind in TrackKind::LISTED {
        let Some(list) = kind.c3d_list().and_then(|k| get(&format!("POINT:{k}"))) else { continue };
        for label in list.strings() {
            if let Some(j) = names.iter().position(|n| *n == label) {
                kinds[j] = kind;
            }
        }
    }
    let mut tracks: Vec<Track> = names
        .into_iter()
        .zip(&kinds)
        .map(|(n, k)| {
            let mut t = Track::new(n, frames);
            t.kind = *k;
            t
        })
        .collect();
    let to_mm = unit.to_mm();
    // model outputs are not lengths: kept as stored
    let factor = |k: TrackKind| if k.is_output() { 1.0 } else { to_mm };
    let int_scale = scale.abs();
    for t in tracks.iter_mut() {
        t.residual = Some(vec![0.0; frames]);
    }
    for f in 0..frames {
        let row = base + f * frame_bytes;
        for (j, t) in tracks.iter_mut().enumerate() {
            let at = row + j * 4 * word;
            // the fourth word: its low byte is the residual in units of |scale| (the C3D User Guide)
            let (v, invalid, word4) = if float {
                let c = |k: usize| r.f32(at + 4 * k).unwrap_or(f32::NAN) as f64;
                let w = r.f32(at + 12).unwrap_or(-1.0);
                (DVec3::new(c(0), c(1), c(2)), float_word_invalid(w), if w.is_finite() { w.max(0.0) as i64 } else { 0 })
            } else {
                let c = |k: usize| r.i16(at + 2 * k).unwrap_or(0) as f64 * int_scale;
                let w = r.i16(at + 6).unwrap_or(-1);
                (DVec3::new(c(0), c(1), c(2)), w < 0, w.max(0) as i64)
            };
            t.valid[f] = !invalid && v.is_finite();
            t.positions[f] = if t.valid[f] { v * factor(t.kind) } else { DVec3::ZERO };
            if t.valid[f]
                && let Some(res) = t.residual.as_mut()
            {
                // in units of |scale| of the file's unit: kept in mm, as the positions are
                res[f] = ((word4 & 0xff) as f64 * int_scale * factor(t.kind)) as f32;
            }
        }
        if keep_analog {
            let at = row + point_bytes;
            analog.extend((0..analog_words).map(|i| {
                let at = at + i * word;
                let v = if float {
                    r.f32(at)
                } else if unsigned {
                    r.u16(at).map(f32::from)
                } else {
                    r.i16(at).map(f32::from)
                };
                v.unwrap_or(0.0)
            }));
        }
    }
    let kept = C3dKept {
        groups: stored_groups,
        params: stored_params,
        frames,
        rate,
        analog_per_frame: if keep_analog { analog_words } else { 0 },
        analog_per_channel: if keep_analog { analog_words / analog_used } else { 0 },
        analog,
    };
    // a subject's measurements (Vicon keeps leg length, knee and ankle widths in PROCESSING)
    let subject = params
        .iter()
        .filter_map(|(k, v)| Some((k.strip_prefix("PROCESSING:")?.to_string(), v.float()?)))
        .filter(|(_, v)| v.is_finite())
        .collect();
    // what Gapless filled, when it wrote the file: GAPLESS:FILLED, FILLED2, … hold JSON in 255-byte rows
    // (only the last row is padded: the rows are joined as bytes, then the padding trimmed once,
    // so a space or a multi-byte character at a row's end survives)
    let mut filled_bytes: Vec<u8> = Vec::new();
    for k in 1.. {
        let key = if k == 1 { "GAPLESS:FILLED".to_string() } else { format!("GAPLESS:FILLED{k}") };
        let Some(Param::Chars { bytes, .. }) = get(&key) else { break };
        filled_bytes.extend_from_slice(bytes);
    }
    let filled_json = String::from_utf8_lossy(&filled_bytes);
    let filled_json = filled_json.trim_end_matches(['\0', ' ']);
    let filled: Vec<crate::domain::FillRecord> = if filled_json.is_empty() {
        vec![]
    } else {
        serde_json::from_str(filled_json.trim()).unwrap_or_else(|_| {
            warnings.push("the GAPLESS group is damaged: which samples were filled is not known".into());
            vec![]
        })
    };
    let outputs = kinds.iter().filter(|k| !k.is_marker()).count();
    if outputs > 0 {
        notes.push(format!("{outputs} of {points} points are model outputs (kept, never filled)"));
    }
    Ok(Take {
        frame_rate: rate,
        tracks,
        skeleton: None,
        provenance: Provenance {
            path: path.display().to_string(),
            format: Format::C3d,
            unit,
            notes,
            warnings,
            subject,
            filled,
            c3d: Some(std::sync::Arc::new(kept)),
            first_frame: first,
            // frame 1 is time 0, as the events' times count
            start_time: first.saturating_sub(1) as f64 / rate,
            up,
        },
    })
}

// ---- writer ----

struct ParamWriter {
    bytes: Vec<u8>,
    /// Where the last record's "offset to next" word is; 0 there ends the section.
    last_next: usize,
}

enum Value<'a> {
    I16(&'a [i16], Vec<u8>),
    F32(&'a [f32], Vec<u8>),
    /// Strings padded to one length: dims [len, count].
    Strings(&'a [String]),
}

impl ParamWriter {
    fn group(&mut self, id: u8, name: &str, desc: &str) {
        let desc = &desc[..desc.floor_char_boundary(255)];
        self.bytes.push(name.len() as u8);
        self.bytes.push((-(id as i8)) as u8);
        self.bytes.extend_from_slice(name.as_bytes());
        self.last_next = self.bytes.len();
        let next = 2 + 1 + desc.len();
        self.bytes.extend_from_slice(&(next as u16).to_le_bytes());
        self.bytes.push(desc.len() as u8);
        self.bytes.extend_from_slice(desc.as_bytes());
    }

    fn param(&mut self, group: u8, name: &str, value: Value) {
        let mut body = Vec::new();
        match value {
            Value::I16(v, dims) => {
                body.push(2u8);
                body.push(dims.len() as u8);
                body.extend_from_slice(&dims);
                for x in v {
                    body.extend_from_slice(&x.to_le_bytes());
                }
            }
            Value::F32(v, dims) => {
                body.push(4u8);
                body.push(dims.len() as u8);
                body.extend_from_slice(&dims);
                for x in v {
                    body.extend_from_slice(&x.to_le_bytes());
                }
            }
            Value::Strings(v) => {
                let len = v.iter().map(|s| s.len()).max().unwrap_or(0).max(1);
                body.push((-1i8) as u8);
                body.push(2);
                body.push(len as u8);
                body.push(v.len() as u8);
                for s in v {
                    let mut b = s.as_bytes().to_vec();
                    b.resize(len, b' ');
                    body.extend_from_slice(&b);
                }
            }
        }
        self.record(group, name, body, "");
    }

    /// A parameter as a source file stored it (its group's id given here).
    fn param_stored(&mut self, group: u8, p: &C3dParam) {
        let mut body = vec![p.kind as u8, p.dims.len() as u8];
        body.extend_from_slice(&p.dims);
        body.extend_from_slice(&p.data);
        self.record(group, &p.name, body, &p.description);
    }

    /// A character parameter of 255-byte rows, kept as they are (not trimmed or filtered).
    fn param_raw_strings(&mut self, group: u8, name: &str, rows: &[&[u8]]) {
        let mut body = vec![(-1i8) as u8, 2, 255, rows.len() as u8];
        for r in rows {
            let mut b = r.to_vec();
            b.resize(255, b' ');
            body.extend_from_slice(&b);
        }
        self.record(group, name, body, "");
    }

    /// A parameter's record: name, group, offset to the next, then `body`
    /// (type, dimensions, data) and the description.
    fn record(&mut self, group: u8, name: &str, mut body: Vec<u8>, description: &str) {
        let description = &description.as_bytes()[..description.len().min(255)];
        body.push(description.len() as u8);
        body.extend_from_slice(description);
        self.bytes.push(name.len() as u8);
        self.bytes.push(group);
        self.bytes.extend_from_slice(name.as_bytes());
        self.last_next = self.bytes.len();
        self.bytes.extend_from_slice(&((2 + body.len()) as u16).to_le_bytes());
        self.bytes.extend_from_slice(&body);
    }
}

fn fit_label(s: &str) -> String {
    // C3D strings are ASCII; keep printable characters, at most 255 bytes
    s.chars().filter(|c| c.is_ascii_graphic() || *c == ' ').take(255).collect()
}

/// The C3D bytes for a take (Intel, float). Warnings say what was dropped.
///
/// A take read from a C3D gets back what its source held beside the points
/// ([`C3dKept`]): every parameter the writer does not write from the take
/// (the source's groups after `POINT`, `ANALOG`, `TRIAL` and `GAPLESS`), the
/// points' descriptions by label, and, while the take still has the
/// source's frames and rate, its analog samples (as floats, with the
/// source's `ANALOG` parameters, so readers scale them as before). Force
/// plates go only with their analog channels. Frames are numbered from the
/// take's first frame (`Provenance::first_frame`) where a header can hold it.
/// Not kept: the header's event block, camera masks, lock flags.
///
/// Past 255 points the labels continue in `POINT:LABELS2`, `LABELS3`, …;
/// past 65,535 frames the header says 65,535, `POINT:FRAMES` is -1 (what
/// ezc3d writes and reads to the end of the file from), and
/// `TRIAL:ACTUAL_END_FIELD` and a float `POINT:LONG_FRAMES` give the count
/// (what py-c3d reads). The last block is not padded: a reader that reads to
/// the end would take padding for frames. Model outputs are written back in
/// their `POINT` lists (`ANGLES`, `MODELED_MARKERS`, …), unscaled.
pub fn write(take: &Take, warnings: &mut Vec<String>) -> Vec<u8> {
    const MAX_POINTS: usize = 32767;
    let n = take.tracks.len().min(MAX_POINTS);
    if take.tracks.len() > MAX_POINTS {
        warnings.push(format!("C3D writer keeps the first {MAX_POINTS} of {} tracks", take.tracks.len()));
    }
    // the reader's note on the source's analog samples, if it had any
    let analog_note = take.provenance.notes.iter().find(|n| n.starts_with("analog:"));
    let not_kept = analog_note.is_some_and(|n| n.ends_with("(not kept)"));
    if let Some(note) = analog_note.filter(|_| not_kept) {
        warnings.push(format!("{note}: analog data is dropped from the written C3D"));
    }
    let frames = take.frames();
    // what the source held beside its points: its analog samples only while the take still has
    // the source's frames and rate
    let kept = take.provenance.c3d.as_deref();
    let same_frames = kept.is_some_and(|k| k.frames == frames && (k.rate - take.frame_rate).abs() <= 1e-9 * k.rate);
    let analog = kept.filter(|k| {
        same_frames
            && k.analog_per_frame > 0
            && k.analog_per_frame <= 65535
            && k.analog.len() == frames * k.analog_per_frame
    });
    if analog_note.is_some() && !not_kept && kept.is_none() {
        // a take restored from a session without its source file
        warnings
            .push("analog: the source's analog channels are not with this take: dropped from the written C3D".into());
    }
    if let Some(k) = kept.filter(|k| k.analog_per_frame > 0 && !same_frames) {
        warnings.push(format!(
            "analog: {} channels are dropped from the written C3D: the take has {frames} frames at {} Hz, \
             its source {} at {} Hz",
            k.analog_per_frame / k.analog_per_channel.max(1),
            take.frame_rate,
            k.frames,
            k.rate
        ));
    }
    let stored = |group| stored_params(kept, group);
    for p in kept.into_iter().flat_map(|k| &k.params).filter(|p| !writable(p)) {
        warnings.push(format!("parameter {}:{} cannot be written back (its name or size): dropped", p.group, p.name));
    }
    let labels: Vec<String> = take.tracks[..n].iter().map(|t| fit_label(&t.name)).collect();
    // each point's description as the source gave it: by place while the points are the source's
    // (a file may give two points one label), else found by label
    let descriptions: Vec<String> = {
        let (ls, ds) = (stored_strings(kept, "POINT", "LABELS"), stored_strings(kept, "POINT", "DESCRIPTIONS"));
        let in_place = ls.len() == labels.len() && ls.iter().zip(&labels).all(|(a, b)| fit_label(a) == *b);
        let of = |j: usize, l: &String| {
            let i = if in_place { Some(j) } else { ls.iter().position(|x| x == l) };
            i.and_then(|i| ds.get(i)).map(|d| fit_label(d))
        };
        labels.iter().enumerate().map(|(j, l)| of(j, l).unwrap_or_default()).collect()
    };
    // the source's ANALOG parameters describe what is written: its samples, or none where it had none
    let source_analog =
        analog.is_some() || (same_frames && !not_kept && stored("ANALOG").any(|p| p.name.eq_ignore_ascii_case("USED")));
    // the source's other groups, after the four written here; force plates only with their analog channels
    let other_groups: Vec<(u8, &(String, String))> = kept
        .into_iter()
        .flat_map(|k| &k.groups)
        .filter(|(name, _)| {
            let name = name.to_ascii_uppercase();
            (1..=127).contains(&name.len())
                && !WRITTEN_GROUPS.contains(&name.as_str())
                && (analog.is_some() || name != "FORCE_PLATFORM")
        })
        .zip(5u8..=127)
        .map(|(g, id)| (id, g))
        .collect();
    let unit = match take.provenance.unit {
        u @ (LengthUnit::Millimetre | LengthUnit::Centimetre | LengthUnit::Metre) => u,
        _ => LengthUnit::Millimetre,
    };
    let rate = take.frame_rate as f32;
    let header_frames = frames.min(65535);
    let long = frames > 65535;
    // frame numbers (and the times of the source's events) count from the source's first frame
    let first = Some(take.provenance.first_frame)
        .filter(|f| !long && f.checked_add(frames - 1).is_some_and(|last| last <= 65535))
        .unwrap_or(1);
    if first != take.provenance.first_frame {
        warnings.push(format!(
            "the take's frames are numbered from {}, past what a C3D header holds: written from frame 1",
            take.provenance.first_frame
        ));
    }
    // parameter section, then pad to blocks; data start follows it
    // float data; the scale's size is what one step of a residual is worth: 1 mm in any unit
    let scale = -(1.0 / unit.to_mm()) as f32;
    let build = |data_start: u16| -> Vec<u8> {
        let mut p = ParamWriter { bytes: vec![0x01, 0x50, 0, INTEL], last_next: 0 };
        p.group(1, "POINT", "3-D point parameters");
        p.param(1, "USED", Value::I16(&[n as i16], vec![]));
        p.param(1, "FRAMES", Value::I16(&[if long { -1 } else { frames as u16 as i16 }], vec![]));
        // (and where the source gave it, as some writers do for any length)
        if long || stored("POINT").any(|sp| sp.name.eq_ignore_ascii_case("LONG_FRAMES")) {
            p.param(1, "LONG_FRAMES", Value::F32(&[frames as f32], vec![]));
        }
        p.param(1, "DATA_START", Value::I16(&[data_start as i16], vec![]));
        p.param(1, "SCALE", Value::F32(&[scale], vec![]));
        p.param(1, "RATE", Value::F32(&[rate], vec![]));
        p.param(1, "UNITS", Value::Strings(&[unit.label()]));
        // a Y-up take (a skeleton's, a Y-up TRC's) says so, as the screen axes C3D readers show;
        // a source's own screen axes are written back below
        let screen = |name: &str| stored("POINT").any(|sp| sp.name.eq_ignore_ascii_case(name));
        if take.up_axis() == 1 && !screen("X_SCREEN") && !screen("Y_SCREEN") {
            p.param(1, "X_SCREEN", Value::Strings(&["+X".to_string()]));
            p.param(1, "Y_SCREEN", Value::Strings(&["+Y".to_string()]));
        }
        for (k, chunk) in labels.chunks(255).enumerate() {
            let name = if k == 0 { "LABELS".to_string() } else { format!("LABELS{}", k + 1) };
            p.param(1, &name, Value::Strings(chunk));
            let dname = if k == 0 { "DESCRIPTIONS".to_string() } else { format!("DESCRIPTIONS{}", k + 1) };
            p.param(1, &dname, Value::Strings(&descriptions[k * 255..k * 255 + chunk.len()]));
        }
        for kind in TrackKind::LISTED {
            let listed: Vec<String> =
                take.tracks[..n].iter().filter(|t| t.kind == kind).map(|t| fit_label(&t.name)).collect();
            if let (Some(list), false) = (kind.c3d_list(), listed.is_empty()) {
                for chunk in listed.chunks(255) {
                    p.param(1, list, Value::Strings(chunk));
                }
            }
        }
        for sp in stored("POINT").filter(|sp| !point_param_written(&sp.name)) {
            p.param_stored(1, sp);
        }
        p.group(2, "ANALOG", "Analog data parameters");
        if source_analog {
            // the source's channels, as it described them: their samples follow each frame's points
            for sp in stored("ANALOG") {
                p.param_stored(2, sp);
            }
        } else {
            p.param(2, "USED", Value::I16(&[0], vec![]));
            // no analog samples: a rate of 0 keeps ANALOG:RATE / POINT:RATE equal to the header's 0
            p.param(2, "RATE", Value::F32(&[0.0], vec![]));
            p.param(2, "GEN_SCALE", Value::F32(&[1.0], vec![]));
            p.param(2, "BITS", Value::I16(&[16], vec![]));
            p.param(2, "FORMAT", Value::Strings(&["SIGNED".to_string()]));
        }
        if !take.provenance.filled.is_empty() {
            // which samples a fill made, by which method, with what expected error (JSON in 255-byte rows)
            let json = serde_json::to_string(&take.provenance.filled).unwrap_or_default();
            let rows: Vec<&[u8]> = json.as_bytes().chunks(255).collect();
            p.group(4, "GAPLESS", "Samples Gapless filled: track, frames, method, expected error");
            // a parameter record's "next" offset is a signed 16-bit number (ezc3d reads it so
            // too): 128 rows of 255 bytes keep one under 32,767
            for (k, chunk) in rows.chunks(128).enumerate() {
                let name = if k == 0 { "FILLED".to_string() } else { format!("FILLED{}", k + 1) };
                p.param_raw_strings(4, &name, chunk);
            }
        }
        p.group(3, "TRIAL", "Trial information");
        // a 32-bit frame number in two 16-bit words, low first
        let words = |v: usize| [(v & 0xffff) as u16 as i16, (v >> 16) as u16 as i16];
        p.param(3, "ACTUAL_START_FIELD", Value::I16(&words(first), vec![2]));
        p.param(3, "ACTUAL_END_FIELD", Value::I16(&words(first + frames - 1), vec![2]));
        let trial_written =
            |n: &str| n.eq_ignore_ascii_case("ACTUAL_START_FIELD") || n.eq_ignore_ascii_case("ACTUAL_END_FIELD");
        for sp in stored("TRIAL").filter(|sp| !trial_written(&sp.name)) {
            p.param_stored(3, sp);
        }
        for (id, (name, description)) in &other_groups {
            p.group(*id, name, description);
            for sp in stored(name) {
                p.param_stored(*id, sp);
            }
        }
        // the last record's "next" offset of 0 ends the section; a zero
        // record after it stops readers that look for one instead
        let mut b = p.bytes;
        b[p.last_next..p.last_next + 2].copy_from_slice(&[0, 0]);
        b.extend_from_slice(&[0, 0, 0, 0]);
        let blocks = b.len().div_ceil(512);
        b[2] = blocks.min(255) as u8;
        b.resize(blocks * 512, 0);
        b
    };
    let probe = build(0);
    let data_start = 2 + probe.len() / 512;
    let params = build(data_start as u16);
    let mut h = vec![0u8; 512];
    h[0] = 2;
    h[1] = 0x50;
    h[2..4].copy_from_slice(&(n.min(65535) as u16).to_le_bytes());
    let (analog_per_frame, analog_per_channel) = analog.map_or((0, 0), |k| (k.analog_per_frame, k.analog_per_channel));
    h[4..6].copy_from_slice(&(analog_per_frame as u16).to_le_bytes());
    h[6..8].copy_from_slice(&(first as u16).to_le_bytes());
    h[8..10].copy_from_slice(&((first + header_frames.max(1) - 1) as u16).to_le_bytes());
    h[10..12].copy_from_slice(&0u16.to_le_bytes());
    h[12..16].copy_from_slice(&scale.to_le_bytes());
    h[16..18].copy_from_slice(&(data_start as u16).to_le_bytes());
    h[18..20].copy_from_slice(&(analog_per_channel as u16).to_le_bytes());
    h[20..24].copy_from_slice(&rate.to_le_bytes());
    let mut out = h;
    out.reserve(params.len() + frames * (n * 16 + analog_per_frame * 4));
    out.extend_from_slice(&params);
    let s = 1.0 / unit.to_mm();
    let filled = take.filled_mask();
    // frame-major, across the tracks: the file's order
    #[allow(clippy::needless_range_loop)]
    for f in 0..frames {
        for (j, t) in take.tracks[..n].iter().enumerate() {
            let k = if t.kind.is_output() { 1.0 } else { s };
            // the fourth word: camera mask (high byte) and residual (low byte, in mm: see `scale`).
            // A filled sample is 0, "not a measured point" in the C3D User Guide; a measured one
            // keeps its residual, at least 1, and a camera bit (which cameras saw it is not
            // known here), so that readers that take either byte for the residual (py-c3d the
            // low one, as the spec says; ezc3d the high one) see it as measured
            let residual = if filled[j][f] {
                0.0
            } else {
                256.0 + t.residual.as_ref().and_then(|r| r.get(f)).map_or(1.0, |r| r.round().clamp(1.0, 255.0))
            };
            let (p, w) = if t.valid[f] { (t.positions[f] * k, residual) } else { (DVec3::ZERO, -1.0f32) };
            for v in [p.x as f32, p.y as f32, p.z as f32, w] {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
        if let Some(k) = analog {
            for v in &k.analog[f * analog_per_frame..(f + 1) * analog_per_frame] {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    out
}

/// A source's parameters of one group, in file order.
fn stored_params<'a>(kept: Option<&'a C3dKept>, group: &'a str) -> impl Iterator<Item = &'a C3dParam> + 'a {
    kept.into_iter().flat_map(|k| &k.params).filter(move |p| p.group.eq_ignore_ascii_case(group) && writable(p))
}

/// Can a kept parameter be written as a record readers can step over? Its
/// name must be 1–127 bytes (a length byte of 0 ends the section, a negative
/// one means "locked") and its record fit the signed 16-bit offset to the next.
fn writable(p: &C3dParam) -> bool {
    let record = 2 + 2 + p.dims.len() + p.data.len() + 1 + p.description.len().min(255);
    (1..=127).contains(&p.name.len()) && record <= 32767
}

/// A source's character parameter continued past 255 rows (`LABELS`, `LABELS2`, …), as strings.
fn stored_strings(kept: Option<&C3dKept>, group: &str, name: &str) -> Vec<String> {
    let mut out = Vec::new();
    for k in 1.. {
        let key = if k == 1 { name.to_string() } else { format!("{name}{k}") };
        let Some(p) = stored_params(kept, group).find(|p| p.name.eq_ignore_ascii_case(&key) && p.kind == -1) else {
            break;
        };
        out.extend(Param::of(p).strings());
    }
    out
}

/// Groups the writer writes itself; a source's others are written back as they were.
const WRITTEN_GROUPS: [&str; 4] = ["POINT", "ANALOG", "TRIAL", "GAPLESS"];

/// Is a `POINT` parameter one the writer writes from the take (its layout,
/// labels and lists), rather than one to keep from the source?
fn point_param_written(name: &str) -> bool {
    let name = name.to_ascii_uppercase();
    ["USED", "FRAMES", "LONG_FRAMES", "DATA_START", "SCALE", "RATE", "UNITS"].contains(&name.as_str())
        || name.starts_with("LABELS")
        || name.starts_with("DESCRIPTIONS")
        || TrackKind::LISTED.iter().filter_map(|k| k.c3d_list()).any(|list| name.starts_with(list))
}
