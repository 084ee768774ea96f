//! C3D: read through `c3dio`, write with our own small spec-true writer.
//!
//! `c3dio` 0.8 decides validity wrongly for float files (it truncates the
//! fourth word to i16 and takes the low byte as signed, so valid samples with
//! a residual byte >= 128 look missing). Per the C3D spec the fourth word,
//! read as a signed 16-bit value, is negative for an invalid sample; in float
//! files it is stored as a float (-1.0, or 65535.0 as the unsigned form of -1).
//! We take everything else from `c3dio` and re-read that word from the bytes.
//!
//! Its writer's files open in neither ezc3d nor py-c3d, so [`write`] is ours:
//! Intel float format, POINT and ANALOG groups, invalid samples as -1.0.

use super::{IoError, IoResult, no_panic};
use crate::domain::{Format, LengthUnit, Provenance, Take, Track};
use glam::DVec3;
use std::path::Path;

const INTEL: u8 = 84;
const DEC: u8 = 85;
const MIPS: u8 = 86;

fn u16_at(proc_: u8, b: &[u8], at: usize) -> u16 {
    if proc_ == MIPS { u16::from_be_bytes([b[at], b[at + 1]]) } else { u16::from_le_bytes([b[at], b[at + 1]]) }
}

fn f32_at(proc_: u8, b: &[u8], at: usize) -> f32 {
    let w = [b[at], b[at + 1], b[at + 2], b[at + 3]];
    match proc_ {
        MIPS => f32::from_be_bytes(w),
        // DEC floats: swapped 16-bit halves and an exponent bias 2 higher
        DEC => {
            if w == [0, 0, 0, 0] {
                0.0
            } else {
                f32::from_le_bytes([w[2], w[3], w[0], w[1]]) / 4.0
            }
        }
        _ => f32::from_le_bytes(w),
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

struct Layout {
    processor: u8,
    data_start: usize,
    float: bool,
    /// Frames the header declares (last - first + 1).
    header_frames: usize,
}

/// Check the header and parameter pointers before handing the bytes on.
fn layout(path: &Path, bytes: &[u8]) -> IoResult<Layout> {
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
    let processor = bytes[(pblock - 1) * 512 + 3];
    if ![INTEL, DEC, MIPS].contains(&processor) {
        return Err(IoError::at_byte(
            path,
            ((pblock - 1) * 512 + 3) as u64,
            format!("unknown processor type {processor}"),
        ));
    }
    let data_start = u16_at(processor, bytes, 16) as usize;
    if data_start <= pblock || (data_start - 1) * 512 > bytes.len() {
        return Err(IoError::at_byte(
            path,
            16,
            format!("data start block {data_start} points past the end of the file"),
        ));
    }
    let scale = f32_at(processor, bytes, 12);
    let (first, last) = (u16_at(processor, bytes, 6) as usize, u16_at(processor, bytes, 8) as usize);
    let header_frames = if last >= first { last - first + 1 } else { 0 };
    Ok(Layout { processor, data_start, float: scale < 0.0, header_frames })
}

pub fn read(path: &Path, bytes: &[u8]) -> IoResult<Take> {
    let lay = layout(path, bytes)?;
    let c3d = no_panic(path, "C3D parser", || c3dio::C3d::from_bytes(bytes).map_err(|e| format!("{e:?}")))?
        .map_err(|e| IoError::new(path, format!("C3D parse error: {e}")))?;
    let pts = &c3d.points;
    // c3dio quietly keeps the frames that fit; the header says how many there should be
    let frames = pts.rows().max(lay.header_frames);
    let markers = pts.cols();
    if markers == 0 {
        return Err(IoError::new(path, "no 3-D points (POINT:USED is 0)"));
    }
    if frames == 0 {
        return Err(IoError::new(path, "zero frames"));
    }
    let rate = pts.frame_rate as f64;
    if !(rate.is_finite() && rate > 0.0) {
        return Err(IoError::new(path, format!("POINT:RATE {rate} is not a positive number")));
    }
    let units: String = pts.units.iter().collect::<String>().trim_matches(['\0', ' ']).to_string();
    let unit = LengthUnit::parse(&units).unwrap_or(LengthUnit::Millimetre);
    let bpp = if lay.float { 16 } else { 8 };
    let analog_words = c3d.analog.samples_per_frame as usize;
    let bytes_per_frame = markers * bpp + analog_words * if lay.float { 4 } else { 2 };
    let base = (lay.data_start - 1) * 512;
    let needed = base + frames * bytes_per_frame;
    if needed > bytes.len() {
        return Err(IoError::at_byte(
            path,
            bytes.len() as u64,
            format!("truncated: {frames} frames need {needed} bytes"),
        ));
    }
    let mut tracks: Vec<Track> = (0..markers)
        .map(|j| {
            let name = pts.labels.get(j).map(|s| s.trim().to_string()).filter(|s| !s.is_empty());
            Track::new(name.unwrap_or_else(|| format!("point{}", j + 1)), frames)
        })
        .collect();
    let scale = unit.to_mm();
    for f in 0..frames {
        for (j, t) in tracks.iter_mut().enumerate() {
            let at = base + f * bytes_per_frame + j * bpp;
            let invalid = if lay.float {
                float_word_invalid(f32_at(lay.processor, bytes, at + 12))
            } else {
                (u16_at(lay.processor, bytes, at + 6) as i16) < 0
            };
            let p = pts.points[(f, j)].point;
            let v = DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
            t.valid[f] = !invalid && v.is_finite();
            t.positions[f] = if t.valid[f] { v * scale } else { DVec3::ZERO };
        }
    }
    let mut notes = Vec::new();
    let analog_channels = c3d.analog.cols();
    if analog_channels > 0 {
        notes.push(format!("analog: {analog_channels} channels (not kept)"));
    }
    Ok(Take {
        frame_rate: rate,
        tracks,
        skeleton: None,
        provenance: Provenance { path: path.display().to_string(), format: Format::C3d, unit, notes },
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
        body.push(0); // description length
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
pub fn write(take: &Take, warnings: &mut Vec<String>) -> Vec<u8> {
    let n = take.tracks.len().min(255);
    if take.tracks.len() > 255 {
        warnings.push(format!("C3D writer keeps the first 255 of {} tracks", take.tracks.len()));
    }
    for note in &take.provenance.notes {
        if note.starts_with("analog:") {
            warnings.push(format!("{note}: analog data is dropped from the written C3D"));
        }
    }
    let frames = take.frames().min(65535);
    if take.frames() > 65535 {
        warnings.push(format!("C3D writer keeps the first 65535 of {} frames", take.frames()));
    }
    let unit = match take.provenance.unit {
        u @ (LengthUnit::Millimetre | LengthUnit::Centimetre | LengthUnit::Metre) => u,
        _ => LengthUnit::Millimetre,
    };
    let rate = take.frame_rate as f32;
    let labels: Vec<String> = take.tracks[..n].iter().map(|t| fit_label(&t.name)).collect();
    let descs: Vec<String> = vec![String::new(); n];
    // parameter section, then pad to blocks; data start follows it
    let build = |data_start: u16| -> Vec<u8> {
        let mut p = ParamWriter { bytes: vec![0x01, 0x50, 0, INTEL], last_next: 0 };
        p.group(1, "POINT", "3-D point parameters");
        p.param(1, "USED", Value::I16(&[n as i16], vec![]));
        p.param(1, "FRAMES", Value::I16(&[frames as u16 as i16], vec![]));
        p.param(1, "DATA_START", Value::I16(&[data_start as i16], vec![]));
        p.param(1, "SCALE", Value::F32(&[-1.0], vec![]));
        p.param(1, "RATE", Value::F32(&[rate], vec![]));
        p.param(1, "UNITS", Value::Strings(&[unit.label()]));
        p.param(1, "LABELS", Value::Strings(&labels));
        p.param(1, "DESCRIPTIONS", Value::Strings(&descs));
        p.group(2, "ANALOG", "Analog data parameters");
        p.param(2, "USED", Value::I16(&[0], vec![]));
        // no analog samples: a rate of 0 keeps ANALOG:RATE / POINT:RATE equal to the header's 0
        p.param(2, "RATE", Value::F32(&[0.0], vec![]));
        p.param(2, "GEN_SCALE", Value::F32(&[1.0], vec![]));
        p.param(2, "BITS", Value::I16(&[16], vec![]));
        p.param(2, "FORMAT", Value::Strings(&["SIGNED".to_string()]));
        p.group(3, "TRIAL", "Trial information");
        p.param(3, "ACTUAL_START_FIELD", Value::I16(&[1, 0], vec![2]));
        let end = frames as u32;
        p.param(3, "ACTUAL_END_FIELD", Value::I16(&[(end & 0xffff) as u16 as i16, (end >> 16) as i16], vec![2]));
        // the last record's "next" offset of 0 ends the section; a zero
        // record after it stops readers that look for one instead
        let mut b = p.bytes;
        b[p.last_next..p.last_next + 2].copy_from_slice(&[0, 0]);
        b.extend_from_slice(&[0, 0, 0, 0]);
        let blocks = b.len().div_ceil(512);
        b[2] = blocks as u8;
        b.resize(blocks * 512, 0);
        b
    };
    let probe = build(0);
    let data_start = 2 + probe.len() / 512;
    let params = build(data_start as u16);
    let mut h = vec![0u8; 512];
    h[0] = 2;
    h[1] = 0x50;
    h[2..4].copy_from_slice(&(n as u16).to_le_bytes());
    h[4..6].copy_from_slice(&0u16.to_le_bytes());
    h[6..8].copy_from_slice(&1u16.to_le_bytes());
    h[8..10].copy_from_slice(&(frames.max(1) as u16).to_le_bytes());
    h[10..12].copy_from_slice(&0u16.to_le_bytes());
    h[12..16].copy_from_slice(&(-1.0f32).to_le_bytes());
    h[16..18].copy_from_slice(&(data_start as u16).to_le_bytes());
    h[18..20].copy_from_slice(&0u16.to_le_bytes());
    h[20..24].copy_from_slice(&rate.to_le_bytes());
    let mut out = h;
    out.extend_from_slice(&params);
    let s = 1.0 / unit.to_mm();
    for f in 0..frames {
        for t in &take.tracks[..n] {
            let (p, w) = if t.valid[f] { (t.positions[f] * s, 0.0f32) } else { (DVec3::ZERO, -1.0f32) };
            for v in [p.x as f32, p.y as f32, p.z as f32, w] {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    let padded = out.len().div_ceil(512) * 512;
    out.resize(padded, 0);
    out
}
