//! ASF skeletons and AMC motions (CMU, HDM05), our own parser.
//!
//! `:units length L` means one unit is 1/L inch. Each bone has a direction and
//! length in the rest pose, an `axis` (its local frame) and `dof` order; the
//! root has its own `order`. One track per bone at its distal end, plus `root`.

use super::{IoError, IoResult, parse_finite};
use crate::domain::skeleton::{Channel, EulerConvention, Joint, Skeleton, TrackSource, asf_axis};
use crate::domain::{Format, LengthUnit, Provenance, Take, Track};
use glam::DVec3;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone)]
struct AsfBone {
    name: String,
    direction: DVec3,
    length: f64,
    axis: DVec3,
    axis_order: String,
    dof: Vec<Channel>,
    limits: Vec<(f64, f64)>,
}

#[derive(Debug, Clone)]
struct Asf {
    length_unit: f64,
    degrees: bool,
    root_order: Vec<Channel>,
    root_axis: String,
    root_position: DVec3,
    root_orientation: DVec3,
    bones: Vec<AsfBone>,
    /// (parent, children) lines of `:hierarchy`.
    hierarchy: Vec<(String, Vec<String>)>,
}

fn channel_from(path: &Path, line: usize, s: &str) -> IoResult<Channel> {
    Ok(match s.to_ascii_lowercase().as_str() {
        "tx" => Channel::Xpos,
        "ty" => Channel::Ypos,
        "tz" => Channel::Zpos,
        "rx" => Channel::Xrot,
        "ry" => Channel::Yrot,
        "rz" => Channel::Zrot,
        "l" => return Err(IoError::at_line(path, line, "bone-length dof 'l' is not supported")),
        other => return Err(IoError::at_line(path, line, format!("unknown dof '{other}'"))),
    })
}

/// An ASF axis order: three of X, Y and Z, as `XYZ` or `zyx`.
fn axis_order(path: &Path, line: usize, tok: &str) -> IoResult<String> {
    let ok = tok.len() == 3 && tok.chars().all(|c| matches!(c.to_ascii_uppercase(), 'X' | 'Y' | 'Z'));
    if !ok {
        return Err(IoError::at_line(path, line, format!("axis order '{tok}' is not three of X, Y and Z")));
    }
    Ok(tok.to_ascii_uppercase())
}

fn vec3(path: &Path, line: usize, toks: &[&str]) -> IoResult<DVec3> {
    if toks.len() < 3 {
        return Err(IoError::at_line(path, line, "expected three numbers"));
    }
    Ok(DVec3::new(
        parse_finite(path, line, toks[0])?,
        parse_finite(path, line, toks[1])?,
        parse_finite(path, line, toks[2])?,
    ))
}

fn parse_limit(path: &Path, line: usize, s: &str) -> IoResult<Vec<(f64, f64)>> {
    // "(-160.0 20.0)" possibly several per line
    let cleaned = s.replace(['(', ')'], " ");
    let nums: Vec<&str> = cleaned.split_whitespace().collect();
    if !nums.len().is_multiple_of(2) {
        return Err(IoError::at_line(path, line, "limits need pairs of numbers"));
    }
    let mut out = Vec::new();
    for p in nums.chunks(2) {
        let parse = |t: &str| -> IoResult<f64> {
            match t.to_ascii_lowercase().as_str() {
                "-inf" => Ok(f64::NEG_INFINITY),
                "inf" => Ok(f64::INFINITY),
                _ => parse_finite(path, line, t),
            }
        };
        out.push((parse(p[0])?, parse(p[1])?));
    }
    Ok(out)
}

fn parse_asf(path: &Path, text: &str) -> IoResult<Asf> {
    let mut asf = Asf {
        length_unit: 1.0,
        degrees: true,
        root_order: vec![],
        root_axis: "XYZ".into(),
        root_position: DVec3::ZERO,
        root_orientation: DVec3::ZERO,
        bones: vec![],
        hierarchy: vec![],
    };
    #[derive(PartialEq)]
    enum Sec {
        None,
        Units,
        Root,
        Bones,
        Hierarchy,
        Other,
    }
    let mut sec = Sec::None;
    let mut bone: Option<AsfBone> = None;
    let mut in_limits = false;
    let mut saw_root = false;
    for (i, raw) in text.lines().enumerate() {
        let ln = i + 1;
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        if let Some(kw) = line.strip_prefix(':') {
            let mut toks = kw.split_whitespace();
            sec = match toks.next().unwrap_or("") {
                "units" => Sec::Units,
                "root" => {
                    saw_root = true;
                    Sec::Root
                }
                "bonedata" => Sec::Bones,
                "hierarchy" => Sec::Hierarchy,
                _ => Sec::Other,
            };
            continue;
        }
        let toks: Vec<&str> = line.split_whitespace().collect();
        match sec {
            Sec::Units => match toks[0] {
                "length" if toks.len() > 1 => {
                    let l = parse_finite(path, ln, toks[1])?;
                    if l <= 0.0 {
                        return Err(IoError::at_line(path, ln, "length unit must be positive"));
                    }
                    asf.length_unit = l;
                }
                "angle" if toks.len() > 1 => asf.degrees = toks[1].starts_with("deg"),
                _ => {}
            },
            Sec::Root => match toks[0] {
                "order" => {
                    asf.root_order = toks[1..].iter().map(|t| channel_from(path, ln, t)).collect::<IoResult<_>>()?
                }
                "axis" if toks.len() > 1 => asf.root_axis = axis_order(path, ln, toks[1])?,
                "position" => asf.root_position = vec3(path, ln, &toks[1..])?,
                "orientation" => asf.root_orientation = vec3(path, ln, &toks[1..])?,
                _ => {}
            },
            Sec::Bones => {
                if toks[0] == "begin" {
                    bone = Some(AsfBone {
                        name: String::new(),
                        direction: DVec3::ZERO,
                        length: 0.0,
                        axis: DVec3::ZERO,
                        axis_order: "XYZ".into(),
                        dof: vec![],
                        limits: vec![],
                    });
                    in_limits = false;
                    continue;
                }
                if toks[0] == "end" {
                    let b = bone.take().ok_or_else(|| IoError::at_line(path, ln, "'end' without 'begin'"))?;
                    if b.name.is_empty() {
                        return Err(IoError::at_line(path, ln, "bone without a name"));
                    }
                    asf.bones.push(b);
                    continue;
                }
                let b = bone.as_mut().ok_or_else(|| IoError::at_line(path, ln, "bone data outside begin/end"))?;
                match toks[0] {
                    "name" if toks.len() > 1 => b.name = toks[1].to_string(),
                    "direction" => b.direction = vec3(path, ln, &toks[1..])?,
                    "length" if toks.len() > 1 => b.length = parse_finite(path, ln, toks[1])?,
                    "axis" => {
                        b.axis = vec3(path, ln, &toks[1..])?;
                        if let Some(o) = toks.get(4) {
                            b.axis_order = axis_order(path, ln, o)?;
                        }
                    }
                    "dof" => b.dof = toks[1..].iter().map(|t| channel_from(path, ln, t)).collect::<IoResult<_>>()?,
                    "limits" => {
                        in_limits = true;
                        b.limits.extend(parse_limit(path, ln, &line["limits".len()..])?);
                    }
                    _ if in_limits && line.starts_with('(') => b.limits.extend(parse_limit(path, ln, line)?),
                    _ => {}
                }
            }
            Sec::Hierarchy => {
                if toks[0] == "begin" || toks[0] == "end" {
                    continue;
                }
                asf.hierarchy.push((toks[0].to_string(), toks[1..].iter().map(|s| s.to_string()).collect()));
            }
            Sec::None | Sec::Other => {}
        }
    }
    if !saw_root {
        return Err(IoError::new(path, "no :root section: not an ASF skeleton"));
    }
    if asf.bones.is_empty() {
        return Err(IoError::new(path, "no bones in :bonedata"));
    }
    if asf.hierarchy.is_empty() {
        return Err(IoError::new(path, "no :hierarchy section"));
    }
    Ok(asf)
}

/// Build the shared skeleton: joints depth-first from the root.
fn build_skeleton(path: &Path, asf: &Asf) -> IoResult<(Skeleton, Vec<String>)> {
    let bone_index = |n: &str| asf.bones.iter().position(|b| b.name == n);
    let mut joints = vec![Joint {
        name: "root".into(),
        parent: None,
        offset: asf.root_position,
        channels: asf.root_order.clone(),
        axis: asf_axis(asf.root_orientation, &asf.root_axis),
        end_site: None,
        limits: vec![],
    }];
    let mut track_sources = vec![TrackSource::Origin(0)];
    let mut names = vec!["root".to_string()];
    let mut bone_of_joint: Vec<Option<usize>> = vec![None];
    // pre-order depth-first, children in file order: every parent precedes its children
    let mut visited = std::collections::HashSet::new();
    let mut stack: Vec<(String, usize)> = vec![("root".into(), usize::MAX)];
    while let Some((name, parent)) = stack.pop() {
        let j = if parent == usize::MAX {
            0
        } else {
            let bi =
                bone_index(&name).ok_or_else(|| IoError::new(path, format!(":hierarchy names unknown bone {name}")))?;
            let b = &asf.bones[bi];
            let offset = match bone_of_joint[parent] {
                Some(pb) => asf.bones[pb].direction * asf.bones[pb].length,
                None => DVec3::ZERO,
            };
            let tip = b.direction * b.length;
            if tip.length() <= 0.0 && !b.dof.is_empty() {
                // a bone that moves but has no length cannot be placed by positions
                return Err(IoError::new(path, format!("bone {name} has zero length")));
            }
            joints.push(Joint {
                name: b.name.clone(),
                parent: Some(parent),
                offset,
                channels: b.dof.clone(),
                axis: asf_axis(b.axis, &b.axis_order),
                end_site: Some(tip),
                limits: b.limits.clone(),
            });
            bone_of_joint.push(Some(bi));
            track_sources.push(TrackSource::EndSite(joints.len() - 1));
            names.push(b.name.clone());
            joints.len() - 1
        };
        let kids: Vec<&String> = asf.hierarchy.iter().filter(|(p, _)| *p == name).flat_map(|(_, c)| c).collect();
        for child in kids.into_iter().rev() {
            if !visited.insert(child.clone()) {
                return Err(IoError::new(path, format!("bone {child} appears twice in :hierarchy (not a tree)")));
            }
            stack.push((child.clone(), j));
        }
    }
    let skel = Skeleton {
        joints,
        convention: EulerConvention::FirstInnermost,
        unit_mm: LengthUnit::AsfLength(asf.length_unit).to_mm(),
        motion: vec![],
        track_sources,
    };
    Ok((skel, names))
}

/// Read an ASF skeleton and an AMC motion into a take.
pub fn read(asf_path: &Path, asf_bytes: &[u8], amc_path: &Path, amc_bytes: &[u8]) -> IoResult<Take> {
    let asf = parse_asf(asf_path, &String::from_utf8_lossy(asf_bytes))?;
    let (mut skel, names) = build_skeleton(asf_path, &asf)?;
    let offsets = skel.channel_offsets();
    let nchan = skel.channel_count();
    let text = String::from_utf8_lossy(amc_bytes);
    let mut motion: Vec<Vec<f64>> = Vec::new();
    let mut seen: Vec<bool> = vec![];
    let mut frame_line = 0;
    let check_frame = |seen: &[bool], line: usize| -> IoResult<()> {
        for (j, joint) in skel.joints.iter().enumerate() {
            if !joint.channels.is_empty() && !seen[j] {
                return Err(IoError::at_line(
                    amc_path,
                    line,
                    format!("frame starting here has no values for {}", joint.name),
                ));
            }
        }
        Ok(())
    };
    for (i, raw) in text.lines().enumerate() {
        let ln = i + 1;
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') || line.starts_with(':') {
            continue;
        }
        let toks: Vec<&str> = line.split_whitespace().collect();
        if toks.len() == 1 && toks[0].chars().all(|c| c.is_ascii_digit()) {
            if !motion.is_empty() {
                check_frame(&seen, frame_line)?;
            }
            motion.push(vec![0.0; nchan]);
            seen = vec![false; skel.joints.len()];
            frame_line = ln;
            continue;
        }
        if motion.is_empty() {
            return Err(IoError::at_line(amc_path, ln, "bone values before the first frame number"));
        }
        let j = skel
            .joints
            .iter()
            .position(|j| j.name == toks[0])
            .ok_or_else(|| IoError::at_line(amc_path, ln, format!("unknown bone '{}'", toks[0])))?;
        let ch = &skel.joints[j].channels;
        if toks.len() - 1 != ch.len() {
            return Err(IoError::at_line(
                amc_path,
                ln,
                format!("{} has {} values, its dof needs {}", toks[0], toks.len() - 1, ch.len()),
            ));
        }
        if seen[j] {
            return Err(IoError::at_line(amc_path, ln, format!("{} given twice in one frame", toks[0])));
        }
        seen[j] = true;
        let row = motion.last_mut().expect("frame pushed above");
        for (k, (t, c)) in toks[1..].iter().zip(ch).enumerate() {
            let mut v = parse_finite(amc_path, ln, t)?;
            if c.is_rotation() && !asf.degrees {
                v = v.to_degrees();
            }
            row[offsets[j] + k] = v;
        }
    }
    if motion.is_empty() {
        return Err(IoError::new(amc_path, "no frames"));
    }
    check_frame(&seen, frame_line)?;
    skel.motion = motion;
    skel.validate().map_err(|m| IoError::new(asf_path, m.0))?;
    let positions = skel.track_positions();
    let tracks = names.into_iter().zip(positions).map(|(name, positions)| Track::complete(name, positions)).collect();
    Ok(Take {
        frame_rate: 120.0,
        tracks,
        skeleton: Some(skel),
        provenance: Provenance {
            path: amc_path.display().to_string(),
            format: Format::AsfAmc,
            unit: LengthUnit::AsfLength(asf.length_unit),
            notes: vec![format!("skeleton {}", asf_path.display())],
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

/// The `.asf` beside an `.amc` whose stem prefixes the AMC's stem (longest wins).
pub fn find_skeleton(amc: &Path) -> IoResult<PathBuf> {
    let dir = amc.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let stem = amc.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
    let mut best: Option<(usize, PathBuf)> = None;
    let entries = std::fs::read_dir(dir).map_err(|e| IoError::new(amc, format!("cannot list folder: {e}")))?;
    for e in entries.flatten() {
        let p = e.path();
        if p.extension().is_some_and(|x| x.eq_ignore_ascii_case("asf")) {
            let s = p.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
            if stem.starts_with(&s) && best.as_ref().is_none_or(|(l, _)| s.len() > *l) {
                best = Some((s.len(), p));
            }
        }
    }
    best.map(|(_, p)| p).ok_or_else(|| {
        IoError::new(amc, "no skeleton found: put the .asf beside it (e.g. 01.asf for 01_05.amc) or pass --skeleton")
    })
}

/// Write the take's motion as AMC (the skeleton's own channels).
pub fn write_amc(take: &Take) -> Result<Vec<u8>, String> {
    let skel = take
        .skeleton
        .as_ref()
        .filter(|_| take.provenance.format == Format::AsfAmc)
        .ok_or("AMC export needs an ASF/AMC take; use .c3d or .trc for marker data")?;
    let mut out = String::from("#!OML:ASF\n:FULLY-SPECIFIED\n:DEGREES\n");
    let offsets = skel.channel_offsets();
    for (f, row) in skel.motion.iter().enumerate() {
        out.push_str(&format!("{}\n", f + 1));
        for (j, joint) in skel.joints.iter().enumerate() {
            if joint.channels.is_empty() {
                continue;
            }
            out.push_str(&joint.name);
            for k in 0..joint.channels.len() {
                out.push(' ');
                out.push_str(&format!("{}", row[offsets[j] + k]));
            }
            out.push('\n');
        }
    }
    Ok(out.into_bytes())
}
