//! C3D files that disagree with themselves, as real ones from other labs do,
//! built byte by byte here: each reads as the reference readers read it,
//! and says what disagreed. Long and wide takes round-trip through our
//! writer and read back in ezc3d and py-c3d.

mod common;

use gapless::io::{ReadOptions, read_take};
use std::path::Path;

/// A parameter value for the builder.
enum V {
    I(Vec<i16>),
    F(Vec<f32>),
    S(Vec<&'static str>),
}

/// An Intel C3D file: header, the given POINT/ANALOG/TRIAL parameters, and
/// `frames` frames of `points` float points (plus `analog` analog words per
/// frame), point j at frame f = (f, j, 1) mm, valid.
struct Build {
    header_points: u16,
    header_analog: u16,
    first: u16,
    last: u16,
    rate: f32,
    params: Vec<(&'static str, &'static str, V)>,
    points: usize,
    analog: usize,
    frames: usize,
}

impl Build {
    fn bytes(&self) -> Vec<u8> {
        let groups = ["POINT", "ANALOG", "TRIAL"];
        let mut p: Vec<u8> = vec![1, 0x50, 0, 84];
        for (gi, g) in groups.iter().enumerate() {
            let id = gi as i8 + 1;
            p.push(g.len() as u8);
            p.push((-id) as u8);
            p.extend_from_slice(g.as_bytes());
            p.extend_from_slice(&3u16.to_le_bytes());
            p.push(0);
            for (pg, name, v) in self.params.iter().filter(|x| x.0 == *g) {
                let _ = pg;
                let mut body = Vec::new();
                match v {
                    V::I(x) => {
                        body.extend([2u8, if x.len() == 1 { 0 } else { 1 }]);
                        if x.len() != 1 {
                            body.push(x.len() as u8);
                        }
                        x.iter().for_each(|v| body.extend(v.to_le_bytes()));
                    }
                    V::F(x) => {
                        body.extend([4u8, 0]);
                        x.iter().for_each(|v| body.extend(v.to_le_bytes()));
                    }
                    V::S(x) => {
                        let len = x.iter().map(|s| s.len()).max().unwrap_or(1).max(1);
                        body.extend([0xffu8, 2, len as u8, x.len() as u8]);
                        for s in x {
                            let mut b = s.as_bytes().to_vec();
                            b.resize(len, b' ');
                            body.extend(b);
                        }
                    }
                }
                body.push(0);
                p.push(name.len() as u8);
                p.push(id as u8);
                p.extend_from_slice(name.as_bytes());
                p.extend_from_slice(&((2 + body.len()) as u16).to_le_bytes());
                p.extend(body);
            }
        }
        p.extend([0, 0, 0, 0]);
        let blocks = p.len().div_ceil(512);
        p[2] = blocks as u8;
        p.resize(blocks * 512, 0);
        let data_start = 2 + blocks as u16;
        let mut h = vec![0u8; 512];
        h[0] = 2;
        h[1] = 0x50;
        h[2..4].copy_from_slice(&self.header_points.to_le_bytes());
        h[4..6].copy_from_slice(&self.header_analog.to_le_bytes());
        h[6..8].copy_from_slice(&self.first.to_le_bytes());
        h[8..10].copy_from_slice(&self.last.to_le_bytes());
        h[12..16].copy_from_slice(&(-1.0f32).to_le_bytes());
        h[16..18].copy_from_slice(&data_start.to_le_bytes());
        h[20..24].copy_from_slice(&self.rate.to_le_bytes());
        let mut out = h;
        out.extend(p);
        for f in 0..self.frames {
            for j in 0..self.points {
                for v in [f as f32, j as f32, 1.0, 0.0] {
                    out.extend(v.to_le_bytes());
                }
            }
            for _ in 0..self.analog {
                out.extend(0.5f32.to_le_bytes());
            }
        }
        out
    }

    fn read(&self, dir: &Path, name: &str) -> Result<gapless::domain::Take, gapless::io::IoError> {
        let path = dir.join(name);
        std::fs::write(&path, self.bytes()).unwrap();
        read_take(&path, &ReadOptions::default())
    }
}

fn base(points: usize, frames: usize) -> Build {
    Build {
        header_points: points as u16,
        header_analog: 0,
        first: 1,
        last: frames as u16,
        rate: 100.0,
        params: vec![
            ("POINT", "USED", V::I(vec![points as i16])),
            ("POINT", "SCALE", V::F(vec![-1.0])),
            ("POINT", "RATE", V::F(vec![100.0])),
            ("POINT", "UNITS", V::S(vec!["mm"])),
            (
                "POINT",
                "LABELS",
                V::S(vec!["A", "B", "C", "D", "E", "F", "G", "H", "I", "J", "K", "L"][..points].to_vec()),
            ),
            ("ANALOG", "USED", V::I(vec![0])),
            ("ANALOG", "RATE", V::F(vec![100.0])),
        ],
        points,
        analog: 0,
        frames,
    }
}

fn set(b: &mut Build, group: &'static str, name: &'static str, v: Option<V>) {
    b.params.retain(|p| !(p.0 == group && p.1 == name));
    if let Some(v) = v {
        b.params.push((group, name, v));
    }
}

#[test]
fn analog_size_that_does_not_match_its_parameters_still_loads_the_points() {
    let d = tempfile::tempdir().unwrap();
    // 2 channels at 10x the point rate would be 20 words a frame; the data has the header's 6
    let mut b = base(3, 50);
    set(&mut b, "ANALOG", "USED", Some(V::I(vec![2])));
    set(&mut b, "ANALOG", "RATE", Some(V::F(vec![1000.0])));
    b.header_analog = 6;
    b.analog = 6;
    let t = b.read(d.path(), "analog.c3d").unwrap();
    assert_eq!((t.frames(), t.tracks.len()), (50, 3));
    assert_eq!(t.tracks[2].positions[49], glam::DVec3::new(49.0, 2.0, 1.0), "points read at the right stride");
    assert!(t.provenance.warnings.iter().any(|n| n.contains("ANALOG:USED")), "{:?}", t.provenance.warnings);
}

#[test]
fn absent_units_read_as_millimetres_and_say_so() {
    let d = tempfile::tempdir().unwrap();
    let mut b = base(2, 10);
    set(&mut b, "POINT", "UNITS", None);
    let t = b.read(d.path(), "nounits.c3d").unwrap();
    assert_eq!(t.provenance.unit, gapless::domain::LengthUnit::Millimetre);
    assert!(t.provenance.warnings.iter().any(|n| n.contains("POINT:UNITS is absent")), "{:?}", t.provenance.warnings);
    let o = common::gapless().arg("info").arg(d.path().join("nounits.c3d")).output().unwrap();
    assert!(String::from_utf8_lossy(&o.stdout).contains("POINT:UNITS is absent"));
}

#[test]
fn absent_analog_rate_without_analog_channels_reads() {
    let d = tempfile::tempdir().unwrap();
    let mut b = base(2, 10);
    set(&mut b, "ANALOG", "RATE", None);
    let t = b.read(d.path(), "norate.c3d").unwrap();
    assert_eq!((t.frames(), t.tracks.len()), (10, 2));
}

#[test]
fn header_and_parameters_that_disagree_follow_the_reference_readers() {
    let d = tempfile::tempdir().unwrap();
    // header: 11 points, frames 1..145; POINT:USED 12 with 11 labels; the data holds 152 frames of 12
    let mut b = base(12, 152);
    b.header_points = 11;
    b.last = 145;
    set(&mut b, "POINT", "LABELS", Some(V::S(vec!["A", "B", "C", "D", "E", "F", "G", "H", "I", "J", "K"])));
    let t = b.read(d.path(), "disagree.c3d").unwrap();
    assert_eq!(t.tracks.len(), 12, "POINT:USED drives the layout");
    assert_eq!(t.frames(), 145, "frames from the header's first and last frame");
    assert_eq!(t.tracks[11].name, "point12", "the unlabelled point is named");
    assert_eq!(t.tracks[11].positions[144], glam::DVec3::new(144.0, 11.0, 1.0));
    let notes = t.provenance.warnings.join(" | ");
    assert!(notes.contains("11 points") && notes.contains("no label"), "{notes}");
}

#[test]
fn analog_data_without_points_is_a_clear_error() {
    let d = tempfile::tempdir().unwrap();
    let mut b = base(0, 10);
    set(&mut b, "ANALOG", "USED", Some(V::I(vec![2])));
    b.header_analog = 2;
    b.analog = 2;
    let e = b.read(d.path(), "analog_only.c3d").err().unwrap().to_string();
    assert!(e.contains("analog_only.c3d") && e.contains("no 3-D points"), "{e}");
}

#[test]
fn a_truncated_file_reads_the_frames_it_holds_and_says_so() {
    let d = tempfile::tempdir().unwrap();
    let b = base(2, 40);
    let mut bytes = b.bytes();
    bytes.truncate(bytes.len() - 10 * 2 * 16 - 5);
    let path = d.path().join("short.c3d");
    std::fs::write(&path, bytes).unwrap();
    let t = read_take(&path, &ReadOptions::default()).unwrap();
    assert_eq!(t.frames(), 29);
    assert!(t.provenance.warnings.iter().any(|n| n.contains("holds 29 of the 40")), "{:?}", t.provenance.warnings);
}

/// A take of `frames` × `points` with values that identify the sample.
fn synthetic(frames: usize, points: usize) -> gapless::domain::Take {
    use gapless::domain::{Format, LengthUnit, Provenance, Take, Track};
    let tracks = (0..points)
        .map(|j| {
            let mut t = Track::new(format!("M{j:03}"), frames);
            for f in 0..frames {
                t.positions[f] = glam::DVec3::new(f as f64 * 0.25, j as f64, -(f as f64) * 0.5);
                t.valid[f] = (f + j) % 17 != 0;
            }
            t
        })
        .collect();
    Take {
        frame_rate: 240.0,
        tracks,
        skeleton: None,
        provenance: Provenance {
            path: "synthetic".into(),
            format: Format::C3d,
            unit: LengthUnit::Millimetre,
            notes: vec![],
            warnings: vec![],
            subject: Default::default(),
            filled: vec![],
            c3d: None,
            first_frame: 1,
            start_time: 0.0,
            up: None,
        },
    }
}

/// Our writer's file, read back by us and by ezc3d and py-c3d: frames, labels, values, mask.
fn round_trip(frames: usize, points: usize, test: &str) {
    let d = tempfile::tempdir().unwrap();
    let path = d.path().join("long.c3d");
    let take = synthetic(frames, points);
    let w = gapless::io::write_take(&path, &take).unwrap();
    assert!(w.is_empty(), "{w:?}");
    let back = read_take(&path, &ReadOptions::default()).unwrap();
    assert_eq!((back.frames(), back.tracks.len()), (frames, points));
    for (a, b) in take.tracks.iter().zip(&back.tracks) {
        assert_eq!(a.name, b.name);
        assert_eq!(a.valid, b.valid);
    }
    let Some(py) = common::python_with(test, &["ezc3d", "c3d", "numpy"]) else { return };
    let script = r#"
import sys, json, numpy as np, ezc3d, c3d
path, frames, points = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
e = ezc3d.c3d(path)
pts = e["data"]["points"]
p = e["parameters"]["POINT"]
labels = list(p["LABELS"]["value"]) + [l for k in range(2, 10) if "LABELS%d" % k in p for l in p["LABELS%d" % k]["value"]]
f = np.arange(frames)[None, :]; j = np.arange(points)[:, None]
valid = (f + j) % 17 != 0
ok = pts.shape[2] == frames and pts.shape[1] == points
ok = ok and np.allclose(pts[0][valid], np.broadcast_to(f * 0.25, valid.shape)[valid]) and np.allclose(pts[1][valid], np.broadcast_to(j, valid.shape)[valid])
ok = ok and bool(np.isnan(pts[0][~valid]).all()) and [l.strip() for l in labels] == ["M%03d" % i for i in range(points)]
with open(path, "rb") as fh:
    r = c3d.Reader(fh)
    n = sum(1 for _ in r.read_frames())
print(json.dumps({"ezc3d": bool(ok), "ezc3d_frames": int(pts.shape[2]), "py_c3d_frames": n}))
"#;
    let o = std::process::Command::new(py)
        .args(["-c", script])
        .arg(&path)
        .arg(frames.to_string())
        .arg(points.to_string())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["ezc3d"], true, "ezc3d reads the same values: {j}");
    assert_eq!(j["py_c3d_frames"].as_u64().unwrap() as usize, frames, "{j}");
}

#[test]
fn more_than_65535_frames_round_trip_and_open_in_ezc3d_and_py_c3d() {
    round_trip(70_000, 3, "more_than_65535_frames_round_trip_and_open_in_ezc3d_and_py_c3d");
}

#[test]
fn more_than_255_points_round_trip_and_open_in_ezc3d_and_py_c3d() {
    round_trip(20, 300, "more_than_255_points_round_trip_and_open_in_ezc3d_and_py_c3d");
}

#[test]
fn model_outputs_are_kept_never_filled_and_written_back() {
    let Some(d) = common::shared_data("model_outputs_are_kept_never_filled_and_written_back") else { return };
    let path = d.join("c3d/markersets/pyCGM2_lower_limb_CGM24_Walking01.c3d");
    let t = read_take(&path, &ReadOptions::default()).unwrap();
    let kind = |n: &str| t.tracks.iter().find(|x| x.name == n).unwrap().kind;
    use gapless::domain::{OutputKind, TrackKind};
    assert_eq!(kind("LHipAngles"), TrackKind::Output(OutputKind::Angle));
    assert_eq!(kind("LASI"), TrackKind::Marker);
    // no gap of a model output is offered to a fill
    let gaps = gapless::fill::select_gaps(&t, &gapless::fill::FillOptions::default());
    assert!(gaps.iter().all(|g| t.tracks[g.track].kind.is_marker()));
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("back.c3d");
    gapless::io::write_take(&out, &t).unwrap();
    let back = read_take(&out, &ReadOptions::default()).unwrap();
    for (a, b) in t.tracks.iter().zip(&back.tracks) {
        assert_eq!((a.kind, &a.valid), (b.kind, &b.valid), "{}", a.name);
        for f in 0..t.frames() {
            if a.valid[f] {
                assert!((a.positions[f] - b.positions[f]).abs().max_element() < 1e-3, "{} {f}", a.name);
            }
        }
    }
}
