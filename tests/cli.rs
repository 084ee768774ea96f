//! The command line on the bundled samples: info, fill, convert, corrupt.

mod common;

use gapless::io::{ReadOptions, read_take};

#[test]
fn info_json_has_the_documented_keys() {
    let o = common::gapless().args(["info", "--json"]).arg(gapless::samples::c3d()).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for k in ["format", "frames", "frame_rate", "tracks", "missing_samples", "gaps"] {
        assert!(j.get(k).is_some(), "missing key {k}");
    }
    assert_eq!(j["format"], "c3d");
    assert_eq!(j["missing_samples"], 2048);
    assert_eq!(j["gaps"], 38);
    assert_eq!(j["frame_rate"], 240.0);
    let hist: u64 = j["gap_histogram"].as_array().unwrap().iter().map(|b| b["gaps"].as_u64().unwrap()).sum();
    assert_eq!(hist, 38);
    let text = common::gapless().arg("info").arg(gapless::samples::cmu_amc()).output().unwrap();
    let s = String::from_utf8_lossy(&text.stdout);
    assert!(s.contains("tracks:     31") && s.contains("skeleton:   31 joints"), "{s}");
}

#[test]
fn fill_refuses_to_overwrite_its_input() {
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("in.c3d");
    std::fs::copy(gapless::samples::c3d(), &input).unwrap();
    let before = std::fs::read(&input).unwrap();
    let o = common::gapless().arg("fill").arg(&input).arg("-o").arg(&input).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--in-place"));
    assert_eq!(std::fs::read(&input).unwrap(), before);
    let o = common::gapless().arg("fill").arg(&input).arg("-o").arg(&input).arg("--in-place").output().unwrap();
    assert!(o.status.success());
    assert_ne!(std::fs::read(&input).unwrap(), before);
}

/// Linear interpolation written independently of the library: per sample,
/// find the nearest observed frames before and after.
fn independent_linear(valid: &[bool], x: &[f64], f: usize) -> Option<f64> {
    let a = (0..f).rev().find(|&k| valid[k])?;
    let b = (f + 1..valid.len()).find(|&k| valid[k])?;
    Some(x[a] + (x[b] - x[a]) * (f - a) as f64 / (b - a) as f64)
}

#[test]
fn corrupt_then_fill_linear_matches_an_independent_linear_fill() {
    let d = tempfile::tempdir().unwrap();
    let corrupted = d.path().join("c.trc");
    let o = common::gapless()
        .arg("corrupt")
        .arg(gapless::samples::cmu_amc())
        .arg("-o")
        .arg(&corrupted)
        .args(["--protocol", "occlusion:10", "--seed", "7"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mask: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(gapless::cli::mask_path(&corrupted)).unwrap()).unwrap();
    assert_eq!(mask["protocol"], "occlusion:10");
    let c = read_take(&corrupted, &ReadOptions::default()).unwrap();
    let missing = c.missing_samples();
    let total = c.frames() * c.tracks.len();
    assert!((0.08..0.2).contains(&(missing as f64 / total as f64)), "{missing} of {total}");
    let filled = d.path().join("f.trc");
    let o = common::gapless()
        .arg("fill")
        .arg(&corrupted)
        .arg("-o")
        .arg(&filled)
        .args(["--method", "linear"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("filled "));
    let f = read_take(&filled, &ReadOptions::default()).unwrap();
    let mut checked = 0;
    for (tc, tf) in c.tracks.iter().zip(&f.tracks) {
        for axis in 0..3 {
            let x: Vec<f64> = tc.positions.iter().map(|p| p[axis]).collect();
            for fr in 0..c.frames() {
                if tc.valid[fr] {
                    assert_eq!(tf.positions[fr][axis] as f32, x[fr] as f32, "observed samples never change");
                } else if let Some(want) = independent_linear(&tc.valid, &x, fr) {
                    assert!(tf.valid[fr]);
                    assert!((tf.positions[fr][axis] - want).abs() < 1e-3, "{} {fr}", tc.name);
                    checked += 1;
                } else {
                    assert!(!tf.valid[fr], "edge gaps are left by default");
                }
            }
        }
    }
    assert!(checked > 1000);
}

#[test]
fn continuous_protocol_removes_forearm_points_in_pairs() {
    let mut t = read_take(&gapless::samples::cmu_amc(), &ReadOptions::default()).unwrap();
    // 343 frames: round(40 x 343 / 2000) = 7 intervals of 100 frames, dealt to the four groups in turn
    let gaps = gapless::domain::corrupt::corrupt(&mut t, "continuous:4000".parse().unwrap(), 3);
    assert!(gaps.iter().all(|g| g.len == 100));
    assert_eq!(t.missing_samples(), 100 + 100 + 200 + 200 + 100 + 100 + 200);
    for (a, b) in [("lradius", "lwrist"), ("rhumerus", "rradius")] {
        let (a, b) = (t.track_index(a).unwrap(), t.track_index(b).unwrap());
        assert_eq!(t.tracks[a].valid, t.tracks[b].valid);
    }
    assert!(!t.tracks[0].valid.iter().take(1).any(|v| !v), "the first frame is never removed");
}

#[test]
fn convert_amc_to_c3d_and_trc() {
    let d = tempfile::tempdir().unwrap();
    for ext in ["c3d", "trc"] {
        let out = d.path().join(format!("walk.{ext}"));
        let o = common::gapless().arg("convert").arg(gapless::samples::cmu_amc()).arg("-o").arg(&out).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let a = read_take(&gapless::samples::cmu_amc(), &ReadOptions::default()).unwrap();
        let b = read_take(&out, &ReadOptions::default()).unwrap();
        assert_eq!(b.tracks.len(), 31);
        for (ta, tb) in a.tracks.iter().zip(&b.tracks) {
            assert!(ta.positions[10].distance(tb.positions[10]) < 1e-3, "{}", ta.name);
        }
    }
}

#[test]
fn a_marker_take_fills_to_bvh_through_its_marker_set_and_amc_converts_to_bvh() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("markers.bvh");
    let o = common::gapless()
        .arg("fill")
        .arg(gapless::samples::c3d())
        .arg("-o")
        .arg(&out)
        .args(["--method", "pca-seeded"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(said.contains("marker set: sample26-clusters") && said.contains("overall: RMS"), "{said}");
    let skel = read_take(&out, &ReadOptions::default()).unwrap();
    assert!(skel.track_index("lfemur").is_some() && skel.skeleton.is_some());
    // a named template the markers do not fit: an error naming the input, nothing written
    let bad = d.path().join("bad.bvh");
    let o = common::gapless()
        .arg("convert")
        .arg(gapless::samples::c3d())
        .arg("-o")
        .arg(&bad)
        .args(["--template", "plug-in-gait-lower"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("Walking_Hybrid_1_2.c3d") && err.contains("LASI"), "{err}");
    assert!(!bad.exists());
    let bvh = d.path().join("walk.bvh");
    let o = common::gapless().arg("convert").arg(gapless::samples::cmu_amc()).arg("-o").arg(&bvh).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let t = read_take(&bvh, &ReadOptions::default()).unwrap();
    assert_eq!(t.skeleton.as_ref().unwrap().joints.len(), 31);
    assert_eq!(t.frame_rate, 120.0);
}

#[test]
fn root_relative_fill_carries_a_track_with_the_root() {
    use gapless::domain::Gap;
    use gapless::fill::{fill_quiet, interp};
    let mut take = read_take(&gapless::samples::cmu_amc(), &ReadOptions::default()).unwrap();
    let root = interp::root_track(&take).unwrap();
    assert_eq!(take.tracks[root].name, "root");
    // a track rigidly attached to the walking root, 10 cm in front of it
    let k = take.track_index("lwrist").unwrap();
    let root_path = take.tracks[root].positions.clone();
    for (p, r) in take.tracks[k].positions.iter_mut().zip(&root_path) {
        *p = *r + glam::DVec3::new(0.0, 0.0, 100.0);
    }
    let gaps = [Gap { track: k, start: 100, len: 120 }, Gap { track: k, start: 0, len: 30 }];
    let truth = take.clone();
    for g in &gaps {
        for f in g.start..g.end() {
            take.tracks[k].valid[f] = false;
        }
    }
    let err = |m: &dyn gapless::fill::FillMethod| -> f64 {
        let r = fill_quiet(m, &take, &gaps).unwrap();
        let mut worst = 0f64;
        for f in &r.fills {
            for (i, p) in f.positions.iter().enumerate() {
                worst = worst.max((*p - truth.tracks[k].positions[f.gap.start + i]).length());
            }
        }
        worst
    };
    assert!(err(&interp::RootRelative) < 1e-9, "the offset is constant: exact");
    assert!(err(&interp::Linear) > 1.0, "a straight line cuts the root's path (mm)");
}

#[test]
fn bone_projection_restores_the_skeletons_lengths_and_moves_only_filled_samples() {
    use gapless::domain::Gap;
    use gapless::fill::{bones, fill_quiet, interp};
    let truth = read_take(&gapless::samples::cmu_amc(), &ReadOptions::default()).unwrap();
    let mut take = truth.clone();
    // the left knee missing for 60 frames while the body walks: its hip and ankle stay observed
    let k = take.track_index("ltibia").unwrap();
    let gap = Gap { track: k, start: 120, len: 60 };
    for f in gap.start..gap.end() {
        take.tracks[k].valid[f] = false;
    }
    let lin = fill_quiet(&interp::Linear, &take, &[gap]).unwrap();
    let mut proj = lin.clone();
    bones::project_bones(&take, &mut proj.fills, bones::SWEEPS);
    let parents = take.skeleton.as_ref().unwrap().track_parents();
    let len = |t: &gapless::domain::Take, a: usize, b: usize, f: usize| {
        t.tracks[a].positions[f].distance(t.tracks[b].positions[f])
    };
    let (mut filled, mut worst_bone, mut e_lin, mut e_proj) = (take.clone(), 0f64, 0.0, 0.0);
    gapless::fill::apply(&mut filled, &proj);
    for f in gap.start..gap.end() {
        for (c, p) in parents.iter().enumerate() {
            let Some(p) = *p else { continue };
            if c == k || p == k {
                worst_bone = worst_bone.max((len(&filled, c, p, f) - len(&truth, c, p, f)).abs());
            }
        }
        let t = truth.tracks[k].positions[f];
        e_lin += lin.fills[0].positions[f - gap.start].distance_squared(t);
        e_proj += proj.fills[0].positions[f - gap.start].distance_squared(t);
    }
    // the CMU skeleton is rigid: its lengths are the take's own medians
    assert!(worst_bone < 1.0, "bone lengths after projection within 1 mm, worst {worst_bone:.3} mm");
    assert!(e_proj < 0.5 * e_lin, "projection halves the linear fill's error: {e_proj:.0} vs {e_lin:.0} mm²");
    assert_eq!(proj.fills.len(), 1, "only the filled gap is returned");
    // without a skeleton, the CMU joint names still give the bones (a TRC of this take)
    let mut named = take.clone();
    named.skeleton = None;
    let mut again = lin.clone();
    bones::project_bones(&named, &mut again.fills, bones::SWEEPS);
    assert_eq!(again.fills, proj.fills);
    // with neither, there are no bones: nothing moves
    let mut bare = named.clone();
    bare.tracks.iter_mut().for_each(|t| t.name.push('_'));
    let mut same = lin.clone();
    bones::project_bones(&bare, &mut same.fills, bones::SWEEPS);
    assert_eq!(same.fills, lin.fills);
}

#[test]
fn a_bone_shared_by_distance_leaves_a_short_gaps_fill_beside_a_long_one() {
    use gapless::domain::Gap;
    use gapless::fill::{bones, fill_quiet, interp};
    let truth = read_take(&gapless::samples::cmu_amc(), &ReadOptions::default()).unwrap();
    let mut take = truth.clone();
    // the left knee missing for 80 frames, the ankle below it for 5 in the middle of them
    let (knee, ankle) = (take.track_index("ltibia").unwrap(), take.track_index("lfoot").unwrap());
    let gaps = [Gap { track: knee, start: 100, len: 80 }, Gap { track: ankle, start: 140, len: 5 }];
    for g in &gaps {
        take.tracks[g.track].valid[g.start..g.end()].fill(false);
    }
    let lin = fill_quiet(&interp::Linear, &take, &gaps).unwrap();
    let ankle_error = |r: &gapless::fill::FillResult| {
        let f = r.fills.iter().find(|f| f.gap.track == ankle).unwrap();
        let t = &truth.tracks[ankle].positions[140..145];
        f.positions.iter().zip(t).map(|(p, t)| p.distance(*t)).fold(0f64, f64::max)
    };
    let mut even = lin.clone();
    bones::project_bones_shared(&take, &mut even.fills, bones::SWEEPS, bones::Share::Even);
    let mut shared = lin.clone();
    bones::project_bones_shared(&take, &mut shared.fills, bones::SWEEPS, bones::Share::ByDistance);
    // half each drags the ankle's short fill towards the knee's straight line; by distance it stays
    let (before, e_even, e_shared) = (ankle_error(&lin), ankle_error(&even), ankle_error(&shared));
    assert!(e_even > before + 5.0, "half each moves the short fill: {before:.1} -> {e_even:.1} mm");
    assert!(e_shared < before + 1.0, "by distance it stays: {before:.1} -> {e_shared:.1} mm");
    // and `project_bones` shares by distance (the default: docs/bones_weighted_notes.md)
    let mut plain = lin.clone();
    bones::project_bones(&take, &mut plain.fills, bones::SWEEPS);
    assert_eq!(plain.fills, shared.fills);
    // with one end filled there is nothing to share: the two agree
    let one = &gaps[..1];
    let lin1 = fill_quiet(&interp::Linear, &take, one).unwrap();
    let (mut a, mut b) = (lin1.clone(), lin1);
    bones::project_bones_shared(&take, &mut a.fills, bones::SWEEPS, bones::Share::Even);
    bones::project_bones_shared(&take, &mut b.fills, bones::SWEEPS, bones::Share::ByDistance);
    assert_eq!(a.fills, b.fills);
}

#[test]
fn eval_scores_a_folder_of_marker_takes() {
    // a folder that is not the training layout: every take file in it, subfolders too
    let d = tempfile::tempdir().unwrap();
    std::fs::create_dir(d.path().join("session")).unwrap();
    std::fs::copy(gapless::samples::c3d(), d.path().join("session/walk.c3d")).unwrap();
    let out = d.path().join("report.md");
    let o = common::gapless()
        .arg("eval")
        .arg(d.path())
        .args(["--protocol", "occlusion:10", "--methods", "linear,pca-seeded", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(&out).unwrap();
    assert!(md.contains("Evaluated on 1 takes"), "{md}");
    let csv = std::fs::read_to_string(out.with_extension("csv")).unwrap();
    let rows: Vec<&str> = csv.lines().filter(|l| l.contains("session/walk.c3d")).collect();
    assert_eq!(rows.len(), 2, "{csv}");
    for row in rows {
        let rmse: f64 = row.split(',').nth(3).unwrap().parse().unwrap();
        assert!(rmse.is_finite() && rmse > 0.0, "{row}");
    }
    // an empty folder is an error, not an empty report
    let empty = tempfile::tempdir().unwrap();
    let o = common::gapless().arg("eval").arg(empty.path()).args(["--methods", "linear"]).output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no takes to evaluate"));
}

#[test]
fn a_reader_that_closes_the_pipe_ends_the_output_quietly() {
    use std::process::Stdio;
    let sample = gapless::samples::cmu_amc();
    let sample = sample.to_str().unwrap();
    for args in [vec!["info", sample], vec!["info", "--json", sample], vec!["methods"]] {
        let mut child = common::gapless().args(&args).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
        // the reader goes away before the command prints (as `| head -0` would)
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("panicked") && !err.contains("Broken pipe"), "{args:?}: {err}");
        assert!(out.status.code() == Some(0) || out.status.code().is_none(), "{args:?}: {:?}", out.status);
    }
}

#[test]
fn methods_lists_every_registered_method_and_a_bad_option_is_named() {
    let o = common::gapless().arg("methods").output().unwrap();
    let s = String::from_utf8_lossy(&o.stdout);
    for m in gapless::methods::names() {
        assert!(s.contains(&format!("`{m}`")), "{m} missing from:\n{s}");
    }
    let d = tempfile::tempdir().unwrap();
    let o = common::gapless()
        .arg("fill")
        .arg(gapless::samples::c3d())
        .arg("-o")
        .arg(d.path().join("out.trc"))
        .args(["--method", "adapt-to-take:soon"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("'soon'") && err.contains("Walking_Hybrid_1_2.c3d"), "{err}");
    assert!(!d.path().join("out.trc").exists(), "nothing written on failure");
    // a time budget and a step count together, in the name or through --adapt, are refused
    for args in [&["--method", "adapt-to-take:30+steps=9"][..], &["--adapt-seconds", "30"][..]] {
        let o = common::gapless()
            .arg("fill")
            .arg(gapless::samples::c3d())
            .arg("-o")
            .arg(d.path().join("out.trc"))
            .args(args)
            .output()
            .unwrap();
        assert_ne!(o.status.code(), Some(0), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("not both") || err.contains("required arguments were not provided"), "{args:?}: {err}");
        assert!(!d.path().join("out.trc").exists(), "nothing written on failure");
    }
}

#[test]
fn the_readme_method_table_is_the_registry() {
    let readme = std::fs::read_to_string(common::repo().join("README.md")).unwrap();
    let start = readme.find("<!-- methods table: the output of `gapless methods` -->\n").expect("marker") + 56;
    let end = readme.find("<!-- end of methods table -->").expect("end marker");
    assert_eq!(&readme[start..end], gapless::methods::markdown_table(), "run `gapless methods` and paste it in");
}

/// What `auto` filled, by which method and with what expected error, goes
/// with the file: C3D's GAPLESS group, a TRC's sidecar; the reader gets it
/// back, and filled samples get C3D residual 0 (computed, not measured).
#[test]
fn auto_fill_records_survive_the_file() {
    let d = tempfile::tempdir().unwrap();
    let input = gapless::samples::c3d();
    let before = read_take(&input, &ReadOptions::default()).unwrap();
    let gaps = gapless::fill::select_gaps(&before, &Default::default());
    for ext in ["c3d", "trc"] {
        let out = d.path().join(format!("filled.{ext}"));
        let o =
            common::gapless().arg("fill").arg(&input).arg("-o").arg(&out).args(["--method", "auto"]).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let t = read_take(&out, &ReadOptions::default()).unwrap();
        let recs = &t.provenance.filled;
        assert_eq!(recs.len(), gaps.len(), "{ext}: one record per filled gap");
        for (r, g) in recs.iter().zip(&gaps) {
            assert_eq!((r.track.as_str(), r.start, r.len), (before.tracks[g.track].name.as_str(), g.start, g.len));
            assert_ne!(r.method, "auto", "{ext}: the method auto chose, not auto");
        }
        assert!(recs.iter().any(|r| r.expected_error_cm.is_some()), "{ext}: probed gaps carry their expected error");
        if ext == "c3d" {
            let g = &gaps[0];
            let res = t.tracks[g.track].residual.as_ref().expect("C3D residuals");
            assert!(res[g.start..g.end()].iter().all(|r| *r == 0.0), "filled samples have residual 0");
        }
    }
}

/// `fill --report` numbers frames as the file does: the bundled walk starts
/// at frame 602, so a gap at the take's first frame is reported at 602.
#[test]
fn the_gap_report_gives_the_files_frame_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let src = gapless::samples::c3d();
    let take = gapless::io::read_take(&src, &gapless::io::ReadOptions::default()).unwrap();
    let first = take.provenance.first_frame;
    assert_eq!(first, 602);
    let (out, report) = (dir.path().join("out.c3d"), dir.path().join("gaps.csv"));
    let o = common::gapless()
        .args(["fill", src.to_str().unwrap(), "-o", out.to_str().unwrap(), "--method", "linear", "--edges", "hold"])
        .args(["--report", report.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&report).unwrap();
    let mut rows = 0;
    for (g, line) in gapless::domain::find_gaps(&take).iter().zip(text.lines().skip(1)) {
        let cells: Vec<&str> = line.split(',').collect();
        assert_eq!(cells[0], take.tracks[g.track].name);
        assert_eq!(cells[1].parse::<usize>().unwrap(), g.start + first, "{line}");
        assert_eq!(cells[2].parse::<usize>().unwrap(), g.start + g.len - 1 + first, "{line}");
        rows += 1;
    }
    assert!(rows >= 30, "{rows} rows:\n{text}");
}

/// `corrupt` of a C3D with model outputs to TRC: the mask's tracks are the
/// TRC's, one for one, and every sample it says was removed is missing there.
#[test]
fn corrupt_to_trc_writes_a_mask_of_the_trcs_own_tracks() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("t.trc");
    let o = common::gapless()
        .args(["corrupt", gapless::samples::treadmill().to_str().unwrap(), "-o", out.to_str().unwrap()])
        .args(["--protocol", "occlusion:10", "--seed", "1"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let take = gapless::io::read_take(&out, &Default::default()).unwrap();
    let mask: serde_json::Value =
        serde_json::from_slice(&std::fs::read(gapless::cli::mask_path(&out)).unwrap()).unwrap();
    let names: Vec<String> = take.tracks.iter().map(|t| t.name.clone()).collect();
    assert_eq!(mask["tracks"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect::<Vec<_>>(), names);
    let removed = mask["removed"].as_array().unwrap();
    assert!(!removed.is_empty());
    for r in removed {
        let [t, s, n] = [0, 1, 2].map(|i| r[i].as_u64().unwrap() as usize);
        assert!(take.tracks[t].valid[s..s + n].iter().all(|v| !v), "{}: {s}+{n}", names[t]);
    }
}
