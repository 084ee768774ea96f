//! BVH through `bvh_anim`, guarded against its known defects: a panic on some
//! malformed input, a leaf joint without End Site silently dropped (the motion
//! columns then no longer line up) and `Frame Time:0.0333` without a space.
//! Our own scan checks the hierarchy and every motion row before and after it.

use super::{IoError, IoResult, fmt_f32, no_panic, parse_finite};
use crate::domain::skeleton::{Channel, EulerConvention, Joint, Skeleton, TrackSource};
use crate::domain::{Format, LengthUnit, Provenance, Take, Track};
use glam::{DQuat, DVec3};
use std::path::Path;

struct Scan {
    /// Hierarchy text rebuilt with an End Site in every leaf joint.
    hierarchy: String,
    joints: usize,
    channels: usize,
    frames: usize,
    frame_time: f64,
    /// Line number (1-based) of the first motion row.
    first_row_line: usize,
}

/// Our own pass over the text: validates and repairs what `bvh_anim` trips on.
fn scan(path: &Path, text: &str) -> IoResult<Scan> {
    let lines: Vec<&str> = text.lines().collect();
    let motion_at = lines
        .iter()
        .position(|l| l.trim().eq_ignore_ascii_case("MOTION"))
        .ok_or_else(|| IoError::new(path, "no MOTION section: not a BVH file or truncated"))?;
    if !lines.iter().take(motion_at).any(|l| l.trim_start().starts_with("HIERARCHY")) {
        return Err(IoError::new(path, "no HIERARCHY section: not a BVH file"));
    }
    // tokens with their line numbers
    let mut toks: Vec<(usize, &str)> = Vec::new();
    for (i, l) in lines.iter().enumerate().take(motion_at) {
        for t in l.split_whitespace() {
            toks.push((i + 1, t));
        }
    }
    #[derive(Clone, Copy, PartialEq)]
    enum Kind {
        Joint,
        End,
    }
    let mut out = String::from("HIERARCHY\n");
    let mut stack: Vec<(Kind, bool)> = Vec::new();
    let mut joints = 0;
    let mut channels = 0;
    let mut roots = 0;
    let mut i = 0;
    let expect_num = |i: usize| -> IoResult<f64> {
        let (ln, t) = toks.get(i).ok_or_else(|| IoError::new(path, "hierarchy ends early"))?;
        parse_finite(path, *ln, t)
    };
    while i < toks.len() {
        let (ln, t) = toks[i];
        match t {
            "HIERARCHY" => {}
            "ROOT" | "JOINT" => {
                if t == "ROOT" {
                    roots += 1;
                    if roots > 1 || !stack.is_empty() {
                        return Err(IoError::at_line(path, ln, "more than one ROOT"));
                    }
                } else if stack.is_empty() {
                    return Err(IoError::at_line(path, ln, "JOINT outside ROOT"));
                }
                if let Some(top) = stack.last_mut() {
                    top.1 = true;
                }
                let name = toks.get(i + 1).ok_or_else(|| IoError::at_line(path, ln, "joint without a name"))?.1;
                out.push_str(&format!("{t} {name}\n"));
                stack.push((Kind::Joint, false));
                joints += 1;
                i += 2;
                if toks.get(i).map(|x| x.1) != Some("{") {
                    return Err(IoError::at_line(path, ln, format!("expected '{{' after {t} {name}")));
                }
                out.push_str("{\n");
            }
            "End" => {
                if toks.get(i + 1).map(|x| x.1) != Some("Site") {
                    return Err(IoError::at_line(path, ln, "expected 'End Site'"));
                }
                if let Some(top) = stack.last_mut() {
                    top.1 = true;
                }
                stack.push((Kind::End, false));
                out.push_str("End Site\n");
                i += 2;
                if toks.get(i).map(|x| x.1) != Some("{") {
                    return Err(IoError::at_line(path, ln, "expected '{' after End Site"));
                }
                out.push_str("{\n");
            }
            "OFFSET" => {
                let v = [expect_num(i + 1)?, expect_num(i + 2)?, expect_num(i + 3)?];
                out.push_str(&format!("OFFSET {} {} {}\n", toks[i + 1].1, toks[i + 2].1, toks[i + 3].1));
                let _ = v;
                i += 3;
            }
            "CHANNELS" => {
                let n = expect_num(i + 1)?;
                if !(0.0..=6.0).contains(&n) || n.fract() != 0.0 {
                    return Err(IoError::at_line(path, ln, format!("CHANNELS count {n} is not 0..6")));
                }
                let n = n as usize;
                out.push_str(&format!("CHANNELS {n}"));
                for k in 0..n {
                    let (cl, c) = *toks.get(i + 2 + k).ok_or_else(|| IoError::at_line(path, ln, "too few channels"))?;
                    if channel_of(c).is_none() {
                        return Err(IoError::at_line(path, cl, format!("unknown channel '{c}'")));
                    }
                    out.push(' ');
                    out.push_str(c);
                }
                out.push('\n');
                channels += n;
                i += 1 + n;
            }
            "}" => {
                let (kind, has_child) = stack.pop().ok_or_else(|| IoError::at_line(path, ln, "unbalanced '}'"))?;
                if kind == Kind::Joint && !has_child {
                    // bvh_anim drops a leaf joint without End Site: give it one of length zero
                    out.push_str("End Site\n{\nOFFSET 0 0 0\n}\n");
                }
                out.push_str("}\n");
            }
            other => return Err(IoError::at_line(path, ln, format!("unexpected '{other}' in HIERARCHY"))),
        }
        i += 1;
    }
    if !stack.is_empty() {
        return Err(IoError::new(path, "hierarchy has unclosed '{'"));
    }
    if joints == 0 {
        return Err(IoError::new(path, "no ROOT joint"));
    }
    // MOTION header: "Frames: N", "Frame Time: t" (the space is optional)
    let mut k = motion_at + 1;
    let next_nonempty = |k: &mut usize| -> Option<(usize, &str)> {
        while *k < lines.len() {
            let l = lines[*k].trim();
            *k += 1;
            if !l.is_empty() {
                return Some((*k, l));
            }
        }
        None
    };
    let (fl, frames_line) = next_nonempty(&mut k).ok_or_else(|| IoError::new(path, "MOTION has no 'Frames:' line"))?;
    let frames = frames_line
        .strip_prefix("Frames:")
        .ok_or_else(|| IoError::at_line(path, fl, "expected 'Frames: N'"))?
        .trim()
        .parse::<usize>()
        .map_err(|_| IoError::at_line(path, fl, "frame count is not a whole number"))?;
    let (tl, time_line) =
        next_nonempty(&mut k).ok_or_else(|| IoError::new(path, "MOTION has no 'Frame Time:' line"))?;
    let ft = time_line
        .strip_prefix("Frame Time:")
        .ok_or_else(|| IoError::at_line(path, tl, "expected 'Frame Time: T'"))?
        .trim();
    let frame_time = parse_finite(path, tl, ft)?;
    if frame_time <= 0.0 {
        return Err(IoError::at_line(path, tl, "frame time must be positive"));
    }
    if frames == 0 {
        return Err(IoError::at_line(path, fl, "zero frames"));
    }
    let first_row_line = k + 1;
    let mut rows = 0;
    for (i, l) in lines.iter().enumerate().skip(k) {
        let l = l.trim();
        if l.is_empty() {
            continue;
        }
        let mut n = 0;
        for t in l.split_whitespace() {
            parse_finite(path, i + 1, t)?;
            n += 1;
        }
        if n != channels {
            return Err(IoError::at_line(
                path,
                i + 1,
                format!("motion row has {n} values; the hierarchy declares {channels} channels"),
            ));
        }
        rows += 1;
    }
    if rows < frames {
        return Err(IoError::new(path, format!("truncated: 'Frames: {frames}' but {rows} motion rows")));
    }
    if rows > frames {
        return Err(IoError::new(path, format!("'Frames: {frames}' but {rows} motion rows")));
    }
    out.push_str(&format!("MOTION\nFrames: {frames}\nFrame Time: {ft}\n"));
    for l in &lines[k..] {
        out.push_str(l);
        out.push('\n');
    }
    Ok(Scan { hierarchy: out, joints, channels, frames, frame_time, first_row_line })
}

fn channel_of(s: &str) -> Option<Channel> {
    Some(match s {
        "Xposition" => Channel::Xpos,
        "Yposition" => Channel::Ypos,
        "Zposition" => Channel::Zpos,
        "Xrotation" => Channel::Xrot,
        "Yrotation" => Channel::Yrot,
        "Zrotation" => Channel::Zrot,
        _ => return None,
    })
}

fn channel_from_bvh_anim(c: bvh_anim::ChannelType) -> Channel {
    use bvh_anim::ChannelType as C;
    match c {
        C::PositionX => Channel::Xpos,
        C::PositionY => Channel::Ypos,
        C::PositionZ => Channel::Zpos,
        C::RotationX => Channel::Xrot,
        C::RotationY => Channel::Yrot,
        C::RotationZ => Channel::Zrot,
    }
}

/// A frame rate from a frame time, snapped to a whole number when that is
/// what the (rounded) frame time meant: 0.0333333 s is 30 Hz.
pub fn rate_from_frame_time(ft: f64) -> f64 {
    let r = 1.0 / ft;
    if (r - r.round()).abs() < 1e-3 * r { r.round() } else { r }
}

pub fn read(path: &Path, bytes: &[u8], unit: LengthUnit) -> IoResult<Take> {
    let text = String::from_utf8_lossy(bytes);
    let s = scan(path, &text)?;
    let bvh = no_panic(path, "BVH parser", || bvh_anim::from_bytes(s.hierarchy.as_bytes()))?
        .map_err(|e| IoError { line: e.line(), ..IoError::new(path, format!("BVH parse error: {e}")) })?;
    let mut joints = Vec::new();
    for j in bvh.joints() {
        let d = j.data();
        let o = d.offset();
        joints.push(Joint {
            name: String::from_utf8_lossy(d.name().as_ref()).to_string(),
            parent: d.parent_index(),
            offset: DVec3::new(o.x as f64, o.y as f64, o.z as f64),
            channels: d.channels().iter().map(|c| channel_from_bvh_anim(c.channel_type())).collect(),
            axis: DQuat::IDENTITY,
            end_site: d.end_site().map(|e| DVec3::new(e.x as f64, e.y as f64, e.z as f64)),
            limits: vec![],
        });
    }
    // cross-check the parser against our own scan
    let nchan: usize = joints.iter().map(|j| j.channels.len()).sum();
    if joints.len() != s.joints || nchan != s.channels || bvh.num_frames() != s.frames {
        return Err(IoError::new(
            path,
            format!(
                "BVH parser disagrees with the file: {} joints/{} channels/{} frames read, {}/{}/{} declared",
                joints.len(),
                nchan,
                bvh.num_frames(),
                s.joints,
                s.channels,
                s.frames
            ),
        ));
    }
    let motion: Vec<Vec<f64>> = bvh.frames().map(|f| f.as_slice().iter().map(|v| *v as f64).collect()).collect();
    let mut track_sources = Vec::new();
    let mut names = Vec::new();
    for (i, j) in joints.iter().enumerate() {
        track_sources.push(TrackSource::Origin(i));
        names.push(j.name.clone());
        if let Some(e) = j.end_site
            && e.length() > 0.0
        {
            track_sources.push(TrackSource::EndSite(i));
            names.push(format!("{}_end", j.name));
        }
    }
    let skel =
        Skeleton { joints, convention: EulerConvention::FirstOutermost, unit_mm: unit.to_mm(), motion, track_sources };
    skel.validate().map_err(|m| IoError::at_line(path, s.first_row_line, m.0))?;
    let positions = skel.track_positions();
    let tracks = names.into_iter().zip(positions).map(|(name, positions)| Track::complete(name, positions)).collect();
    Ok(Take {
        frame_rate: rate_from_frame_time(s.frame_time),
        tracks,
        skeleton: Some(skel),
        provenance: Provenance {
            path: path.display().to_string(),
            format: Format::Bvh,
            unit,
            notes: vec![],
            warnings: vec![],
            subject: Default::default(),
            filled: vec![],
            c3d: None,
            first_frame: 1,
            start_time: 0.0,
            up: None,
        },
    })
}

/// BVH text at full precision from a take's skeleton (BVH-convention skeletons).
pub fn write(take: &Take) -> Result<Vec<u8>, String> {
    let skel = take
        .skeleton
        .as_ref()
        .ok_or("BVH needs a skeleton, and this take has only markers: export .c3d or .trc instead")?;
    // ASF/AMC skeletons are re-expressed in BVH channels (centimetres)
    let converted = skel.to_bvh_layout();
    let skel = &converted;
    let mut out = String::from("HIERARCHY\n");
    let mut order = Vec::new();
    fn emit(skel: &Skeleton, j: usize, depth: usize, out: &mut String, order: &mut Vec<usize>) {
        let pad = "  ".repeat(depth);
        let joint = &skel.joints[j];
        let kw = if joint.parent.is_none() { "ROOT" } else { "JOINT" };
        order.push(j);
        out.push_str(&format!("{pad}{kw} {}\n{pad}{{\n", joint.name));
        let o = joint.offset;
        out.push_str(&format!("{pad}  OFFSET {} {} {}\n", fmt_f32(o.x), fmt_f32(o.y), fmt_f32(o.z)));
        out.push_str(&format!("{pad}  CHANNELS {}", joint.channels.len()));
        for c in &joint.channels {
            out.push(' ');
            out.push_str(c.bvh_name());
        }
        out.push('\n');
        let kids: Vec<usize> = skel.children(j).collect();
        for k in &kids {
            emit(skel, *k, depth + 1, out, order);
        }
        if let Some(e) = joint.end_site.filter(|_| kids.is_empty()) {
            out.push_str(&format!(
                "{pad}  End Site\n{pad}  {{\n{pad}    OFFSET {} {} {}\n{pad}  }}\n",
                fmt_f32(e.x),
                fmt_f32(e.y),
                fmt_f32(e.z)
            ));
        } else if kids.is_empty() {
            out.push_str(&format!("{pad}  End Site\n{pad}  {{\n{pad}    OFFSET 0 0 0\n{pad}  }}\n"));
        }
        out.push_str(&format!("{pad}}}\n"));
    }
    let root = skel.joints.iter().position(|j| j.parent.is_none()).ok_or("skeleton has no root")?;
    emit(skel, root, 0, &mut out, &mut order);
    out.push_str(&format!("MOTION\nFrames: {}\nFrame Time: {}\n", skel.motion.len(), 1.0 / take.frame_rate));
    let offsets = skel.channel_offsets();
    for row in &skel.motion {
        let mut first = true;
        for &j in &order {
            for k in 0..skel.joints[j].channels.len() {
                if !first {
                    out.push(' ');
                }
                first = false;
                out.push_str(&fmt_f32(row[offsets[j] + k]));
            }
        }
        out.push('\n');
    }
    Ok(out.into_bytes())
}
