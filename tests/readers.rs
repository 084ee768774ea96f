//! Readers on real files: the bundled samples always, `../shared/data` when present.

mod common;

use gapless::domain::{GapStats, find_gaps, skeleton::bone_lengths};
use gapless::io::{ReadOptions, read_take};
use std::path::Path;

fn read(p: &Path) -> gapless::domain::Take {
    read_take(p, &ReadOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// The c3d.org Sample26 missing counts (samples, gaps), decided per the spec.
const SAMPLE26: [(&str, usize, usize); 12] = [
    ("Capture0002", 818, 18),
    ("Capture0003", 242, 6),
    ("Capture0004", 60, 4),
    ("Capture0008_Standing", 0, 0),
    ("Standing_Hybrid_1", 0, 0),
    ("Standing_Hybrid_2", 34, 2),
    ("Walking_Hybrid_1_1", 3902, 49),
    ("Walking_Hybrid_1_2", 2048, 38),
    ("Walking_Hybrid_1_3", 3111, 52),
    ("Walking_Hybrid_1_4", 3600, 53),
    ("Walking_Hybrid_1_5", 4075, 55),
    ("Walking_Hybrid_2", 3567, 67),
];

#[test]
fn bundled_c3d_sample_has_its_real_gaps() {
    let t = read(&gapless::samples::c3d());
    let s = GapStats::of_take(&t);
    assert_eq!((s.missing_samples, s.gaps), (2048, 38));
    assert_eq!(t.frame_rate, 240.0);
    assert_eq!(t.tracks.len(), 25);
    // invalid samples are stored as all-zero coordinates in this file; valid ones never are
    let raw = read(&gapless::samples::c3d());
    for tr in &raw.tracks {
        for (p, v) in tr.positions.iter().zip(&tr.valid) {
            assert_eq!(*v, *p != glam::DVec3::ZERO, "{}", tr.name);
        }
    }
}

#[test]
fn sample26_missing_counts_match_the_spec() {
    let Some(data) = common::shared_data("sample26_missing_counts_match_the_spec") else { return };
    let (mut total, mut total_gaps) = (0, 0);
    for (name, samples, gaps) in SAMPLE26 {
        let t = read(&data.join(format!("c3d/sample26/{name}.c3d")));
        let s = GapStats::of_take(&t);
        assert_eq!((s.missing_samples, s.gaps), (samples, gaps), "{name}");
        assert_eq!(t.frame_rate, 240.0, "{name}");
        assert_eq!(t.provenance.unit, gapless::domain::LengthUnit::Millimetre);
        total += samples;
        total_gaps += gaps;
    }
    assert_eq!((total, total_gaps), (21_457, 344));
}

#[test]
fn c3d_values_match_ezc3d_and_py_c3d() {
    let Some(py) = common::python_with("c3d_values_match_ezc3d_and_py_c3d", &["ezc3d", "c3d", "numpy"]) else {
        return;
    };
    let mut files = vec![gapless::samples::c3d()];
    if let Some(d) = common::shared_data("c3d_values_match_ezc3d_and_py_c3d (shared part)") {
        files.extend(common::files(&d.join("c3d"), &["c3d"]));
    }
    for f in files {
        let ours = read(&f);
        for reader in ["ezc3d", "py-c3d"] {
            let j = common::crosscheck(&py, reader, &f);
            let labels: Vec<String> = serde_json::from_value(j["labels"].clone()).unwrap();
            let names: Vec<String> = ours.tracks.iter().map(|t| t.name.clone()).collect();
            assert_eq!(labels, names, "{reader} {}", f.display());
            assert_eq!(j["rate"].as_f64().unwrap(), ours.frame_rate);
            assert_eq!(j["frames"].as_u64().unwrap() as usize, ours.frames());
            let xyz: Vec<Vec<Vec<f64>>> = serde_json::from_value(j["xyz"].clone()).unwrap();
            for (fi, row) in xyz.iter().enumerate() {
                for (ti, p) in row.iter().enumerate() {
                    let t = &ours.tracks[ti];
                    if t.valid[fi] {
                        for (a, pa) in p.iter().enumerate() {
                            // float32-exact: both read the same bytes
                            assert_eq!(
                                *pa as f32,
                                t.positions[fi][a] as f32,
                                "{reader} {} {} {fi}",
                                f.display(),
                                t.name
                            );
                        }
                    } else {
                        // these files mark occluded samples with 65535.0 in the residual word, which
                        // neither reader flags; they do read the zero coordinates written there
                        assert!(p.iter().all(|v| *v == 0.0), "{reader} {} {} {fi}: {p:?}", f.display(), t.name);
                    }
                }
            }
        }
    }
}

#[test]
fn bundled_cmu_sample_has_31_tracks_and_rigid_bones() {
    let t = read(&gapless::samples::cmu_amc());
    assert_eq!(t.tracks.len(), 31);
    assert_eq!(t.tracks[0].name, "root");
    assert_eq!(t.frame_rate, 120.0);
    assert_eq!(t.missing_samples(), 0);
    let skel = t.skeleton.as_ref().unwrap();
    assert_eq!(skel.joints.len(), 31);
    let parents = skel.track_parents();
    let first = bone_lengths(&t.tracks.iter().map(|tr| tr.positions[0]).collect::<Vec<_>>(), &parents);
    for f in 0..t.frames() {
        let p: Vec<_> = t.tracks.iter().map(|tr| tr.positions[f]).collect();
        for (a, b) in bone_lengths(&p, &parents).iter().zip(&first) {
            assert!((a - b).abs() < 1e-6, "bone length changes at frame {f}: {a} vs {b}");
        }
    }
    // femur 7.1578 units of 1/0.45 inch ≈ 404 mm in 02.asf's skeleton family
    let lfemur = t.track_index("lfemur").unwrap();
    let ltibia = t.track_index("ltibia").unwrap();
    let shin = t.tracks[ltibia].positions[0].distance(t.tracks[lfemur].positions[0]);
    assert!((300.0..500.0).contains(&shin), "shin {shin} mm");
    // the head is above the feet in the Y-up CMU frame
    let head = t.tracks[t.track_index("head").unwrap()].positions[0];
    let toe = t.tracks[t.track_index("ltoes").unwrap()].positions[0];
    assert!(head.y - toe.y > 1200.0, "head {head} toe {toe}");
}

#[test]
fn every_cmu_and_hdm05_take_reads_with_rigid_bones() {
    let Some(data) = common::shared_data("every_cmu_and_hdm05_take_reads_with_rigid_bones") else { return };
    let mut n = 0;
    for dir in ["cmu", "hdm05"] {
        for f in common::files(&data.join(dir), &["amc"]) {
            let t = read(&f);
            assert_eq!(t.tracks.len(), 31, "{}", f.display());
            let skel = t.skeleton.as_ref().unwrap();
            let parents = skel.track_parents();
            let p0: Vec<_> = t.tracks.iter().map(|tr| tr.positions[0]).collect();
            let pl: Vec<_> = t.tracks.iter().map(|tr| tr.positions[t.frames() - 1]).collect();
            for (a, b) in bone_lengths(&p0, &parents).iter().zip(bone_lengths(&pl, &parents)) {
                assert!((a - b).abs() < 1e-6, "{}", f.display());
            }
            n += 1;
        }
    }
    assert_eq!(n, 24 + 189, "CMU 01+02 (24 takes) and HDM05 bd/bk/dg (189 clips, one named .AMC)");
}

#[test]
fn bandai_bvh_reads_with_six_channels_per_joint() {
    let Some(data) = common::shared_data("bandai_bvh_reads_with_six_channels_per_joint") else { return };
    for f in common::files(&data.join("bvh"), &["bvh"]) {
        let t = read(&f);
        let skel = t.skeleton.as_ref().unwrap();
        assert!(skel.joints.iter().all(|j| j.channels.len() == 6), "{}", f.display());
        assert_eq!(t.frame_rate, 30.0);
        // hips to head distance stays constant: the pose is rigid per bone
        let hips = t.track_index("Hips").unwrap();
        let spine = t.track_index("Spine").unwrap();
        let d0 = t.tracks[hips].positions[0].distance(t.tracks[spine].positions[0]);
        let d1 = t.tracks[hips].positions[t.frames() / 2].distance(t.tracks[spine].positions[t.frames() / 2]);
        assert!((d0 - d1).abs() < 1e-3, "{}", f.display());
        assert!(find_gaps(&t).is_empty());
    }
}
