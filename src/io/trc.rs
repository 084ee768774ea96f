//! TRC (Motion Analysis / OpenSim marker files), our own reader and writer.
//! Missing samples are empty cells; columns are tab-separated (files that use
//! only spaces cannot have empty cells, so every cell must be there).

use super::{IoError, IoResult, fmt_f32, parse_finite};
use crate::domain::{Format, LengthUnit, Provenance, Take, Track};
use glam::DVec3;
use std::path::Path;

fn cells(line: &str) -> Vec<&str> {
    if line.contains('\t') { line.split('\t').map(str::trim).collect() } else { line.split_whitespace().collect() }
}

pub fn read(path: &Path, bytes: &[u8]) -> IoResult<Take> {
    let text = String::from_utf8_lossy(bytes);
    let lines: Vec<&str> = text.lines().collect();
    if lines.len() < 5 || !lines[0].starts_with("PathFileType") {
        return Err(IoError::at_line(path, 1, "not a TRC file (expected 'PathFileType' on line 1)"));
    }
    let keys = cells(lines[1]);
    let vals = cells(lines[2]);
    let get = |k: &str| keys.iter().position(|x| x.eq_ignore_ascii_case(k)).and_then(|i| vals.get(i).copied());
    let rate = parse_finite(path, 3, get("DataRate").ok_or_else(|| IoError::at_line(path, 3, "no DataRate"))?)?;
    if rate <= 0.0 {
        return Err(IoError::at_line(path, 3, "DataRate must be positive"));
    }
    let declared_markers: usize = get("NumMarkers")
        .and_then(|v| v.parse().ok())
        .ok_or_else(|| IoError::at_line(path, 3, "NumMarkers missing or not a number"))?;
    let declared_frames: Option<usize> = get("NumFrames").and_then(|v| v.parse().ok());
    let unit_s = get("Units").unwrap_or("mm");
    let unit =
        LengthUnit::parse(unit_s).ok_or_else(|| IoError::at_line(path, 3, format!("unknown Units '{unit_s}'")))?;
    let names: Vec<String> = cells(lines[3]).iter().skip(2).filter(|s| !s.is_empty()).map(|s| s.to_string()).collect();
    if names.len() != declared_markers {
        return Err(IoError::at_line(
            path,
            4,
            format!("{} marker names but NumMarkers is {declared_markers}", names.len()),
        ));
    }
    if names.is_empty() {
        return Err(IoError::at_line(path, 4, "no markers"));
    }
    let m = names.len();
    let mut tracks: Vec<Track> = names.into_iter().map(|n| Track::new(n, 0)).collect();
    let scale = unit.to_mm();
    // the first row's frame number and time, which a writer numbers from again
    let mut first: Option<(usize, f64)> = None;
    // data starts after the X1/Y1/Z1 line (and an optional blank line)
    for (i, raw) in lines.iter().enumerate().skip(5) {
        let ln = i + 1;
        if raw.trim().is_empty() {
            continue;
        }
        let c = cells(raw.trim_end_matches(['\r', '\n']));
        if c.len() < 2 {
            return Err(IoError::at_line(path, ln, "row has no Frame# and Time"));
        }
        if c.len() > 2 + 3 * m {
            return Err(IoError::at_line(
                path,
                ln,
                format!("row has {} cells; {m} markers need {}", c.len(), 2 + 3 * m),
            ));
        }
        if !raw.contains('\t') && c.len() != 2 + 3 * m {
            return Err(IoError::at_line(
                path,
                ln,
                "space-separated row with missing cells (use tabs for empty cells)",
            ));
        }
        let number = parse_finite(path, ln, c[0])?;
        if first.is_none() {
            let time = c[1].parse::<f64>().ok().filter(|t| t.is_finite());
            // a frame number past what any file numbers is not one: count from 1
            let number =
                if (0.0..=u32::MAX as f64).contains(&number) && number.fract() == 0.0 { number as usize } else { 1 };
            first = Some((number, time.unwrap_or((number.max(1) - 1) as f64 / rate)));
        }
        for (k, t) in tracks.iter_mut().enumerate() {
            let xyz: Vec<&str> = (0..3).map(|a| c.get(2 + 3 * k + a).copied().unwrap_or("")).collect();
            let empty = xyz.iter().filter(|s| s.is_empty()).count();
            if empty == 3 {
                t.positions.push(DVec3::ZERO);
                t.valid.push(false);
            } else if empty > 0 {
                return Err(IoError::at_line(path, ln, format!("marker {} has some coordinates empty", t.name)));
            } else {
                let p = DVec3::new(
                    parse_finite(path, ln, xyz[0])?,
                    parse_finite(path, ln, xyz[1])?,
                    parse_finite(path, ln, xyz[2])?,
                );
                t.positions.push(p * scale);
                t.valid.push(true);
            }
        }
    }
    let frames = tracks[0].positions.len();
    if frames == 0 {
        return Err(IoError::new(path, "zero frames"));
    }
    if let Some(d) = declared_frames
        && d != frames
    {
        return Err(IoError::new(path, format!("NumFrames says {d} but the file has {frames} rows (truncated?)")));
    }
    // a TRC says nothing of its vertical: OpenSim's, and ours of a skeleton take, are Y-up. A
    // model's outputs (angles, forces, moments, powers) that an older writer put in as if they
    // were markers are no positions, and are left out of the reading by their names
    let output = |t: &Track| {
        let n = t.name.to_ascii_lowercase();
        ["angle", "force", "moment", "power", "grf"].iter().any(|w| n.contains(w))
    };
    let positions: Vec<&Track> = tracks.iter().filter(|t| !output(t)).collect();
    let up = crate::domain::take::vertical_of(&positions);
    let warnings = match up {
        Some(1) => vec!["read as Y-up: its markers spread more along Y than along Z".to_string()],
        _ => vec![],
    };
    Ok(Take {
        frame_rate: rate,
        tracks,
        skeleton: None,
        provenance: Provenance {
            path: path.display().to_string(),
            format: Format::Trc,
            unit,
            notes: vec![],
            warnings,
            subject: Default::default(),
            filled: vec![],
            c3d: None,
            first_frame: first.map_or(1, |f| f.0),
            start_time: first.map_or(0.0, |f| f.1),
            up,
        },
    })
}

/// TRC text: missing samples as empty cells, frames numbered from the
/// source's first frame and timed from its start time at the take's rate, the
/// output's own file name only (no absolute paths), no trailing tabs.
pub fn write(take: &Take, out_path: &Path) -> Vec<u8> {
    let unit = match take.provenance.unit {
        u @ (LengthUnit::Millimetre | LengthUnit::Centimetre | LengthUnit::Metre) => u,
        _ => LengthUnit::Millimetre,
    };
    let scale = 1.0 / unit.to_mm();
    let n = take.frames();
    let name = out_path.file_name().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
    let mut s = format!("PathFileType\t4\t(X/Y/Z)\t{name}\n");
    s.push_str("DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n");
    let r = take.frame_rate;
    let (first, start) = (take.provenance.first_frame, take.provenance.start_time);
    s.push_str(&format!("{r}\t{r}\t{n}\t{}\t{}\t{r}\t{first}\t{n}\n", take.tracks.len(), unit.label()));
    s.push_str("Frame#\tTime");
    for t in &take.tracks {
        s.push_str(&format!("\t{}\t\t", t.name));
    }
    while s.ends_with('\t') {
        s.pop();
    }
    s.push_str("\n\t");
    for k in 0..take.tracks.len() {
        s.push_str(&format!("\tX{0}\tY{0}\tZ{0}", k + 1));
    }
    s.push_str("\n\n");
    for f in 0..n {
        let mut row = format!("{}\t{}", first + f, start + f as f64 / r);
        for t in &take.tracks {
            if t.valid[f] {
                let p = t.positions[f] * scale;
                row.push_str(&format!("\t{}\t{}\t{}", fmt_f32(p.x), fmt_f32(p.y), fmt_f32(p.z)));
            } else {
                row.push_str("\t\t\t");
            }
        }
        while row.ends_with('\t') {
            row.pop();
        }
        row.push('\n');
        s.push_str(&row);
    }
    s.into_bytes()
}
