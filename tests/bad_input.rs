//! Malformed files of our own making: each gives a clear error naming the
//! file, exit code 1, no panic, and nothing written.

mod common;

use std::path::{Path, PathBuf};

const GOOD_BVH: &str = "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n  JOINT Leg\n  {\n    OFFSET 0 -40 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n    End Site\n    {\n      OFFSET 0 -40 0\n    }\n  }\n}\nMOTION\nFrames: 2\nFrame Time: 0.0333333\n0 90 0 0 0 0 10 0 0\n0 90 0 0 0 0 20 0 0\n";

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

/// Run `gapless convert BAD -o OUT` and check the failure is clean.
fn fails_cleanly(bad: &Path, expect: &str) {
    fails_naming(bad, bad, expect)
}

/// The same, where the error is in `named` (an ASF beside the AMC).
fn fails_naming(bad: &Path, named: &Path, expect: &str) {
    let out = bad.with_file_name(format!("{}.out.trc", bad.file_name().unwrap().to_string_lossy()));
    let o = common::gapless().arg("convert").arg(bad).arg("-o").arg(&out).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{}: {err}", bad.display());
    assert!(!err.contains("panicked"), "{}: {err}", bad.display());
    assert!(err.starts_with(&format!("error: {}", named.display())), "{}: {err}", bad.display());
    assert!(err.to_lowercase().contains(&expect.to_lowercase()), "{}: expected '{expect}' in: {err}", bad.display());
    assert!(!out.exists(), "nothing is written");
    let info = common::gapless().arg("info").arg(bad).output().unwrap();
    assert_eq!(info.status.code(), Some(1));
}

#[test]
fn broken_bvh_files_give_clear_errors() {
    let d = tempfile::tempdir().unwrap();
    let dp = d.path();
    let short_row = GOOD_BVH.replace("0 90 0 0 0 0 20 0 0\n", "0 90 0 0 0 0 20\n");
    fails_cleanly(&write(dp, "short_row.bvh", short_row.as_bytes()), "motion row has 7 values");
    let nan = GOOD_BVH.replace("0 90 0 0 0 0 20 0 0", "0 90 0 NaN 0 0 20 0 0");
    fails_cleanly(&write(dp, "nan.bvh", nan.as_bytes()), "not a finite number");
    let inf = GOOD_BVH.replace("OFFSET 0 -40 0\n    CHANNELS", "OFFSET 0 inf 0\n    CHANNELS");
    fails_cleanly(&write(dp, "inf.bvh", inf.as_bytes()), "not a finite number");
    let truncated = &GOOD_BVH[..GOOD_BVH.len() - 22];
    fails_cleanly(&write(dp, "truncated.bvh", truncated.as_bytes()), "truncated");
    let zero = GOOD_BVH.replace("Frames: 2", "Frames: 0");
    let zero = zero.split("Frame Time: 0.0333333\n").next().unwrap().to_string() + "Frame Time: 0.0333333\n";
    fails_cleanly(&write(dp, "zero.bvh", zero.as_bytes()), "zero frames");
    fails_cleanly(&write(dp, "garbage.bvh", &[0xde, 0xad, 0xbe, 0xef, 0, 1, 2, 3]), "not a BVH");
    // the input that makes bvh_anim panic ("Unexpected root: NotStarted")
    fails_cleanly(&write(dp, "root_first.bvh", b"HIERARCHY\n{\nROOT x\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n\n"), "");
    let bad_count = GOOD_BVH.replace("CHANNELS 3 Zrotation", "CHANNELS 9 Zrotation");
    fails_cleanly(&write(dp, "channels.bvh", bad_count.as_bytes()), "CHANNELS count");
}

#[test]
fn bvh_defects_of_the_parser_are_repaired() {
    let d = tempfile::tempdir().unwrap();
    // no space after "Frame Time:"
    let p = write(d.path(), "nospace.bvh", GOOD_BVH.replace("Frame Time: ", "Frame Time:").as_bytes());
    let t = gapless::io::read_take(&p, &Default::default()).unwrap();
    assert_eq!(t.frame_rate, 30.0);
    // a leaf joint without End Site keeps its motion columns
    let leaf = GOOD_BVH.replace("    End Site\n    {\n      OFFSET 0 -40 0\n    }\n", "");
    let p = write(d.path(), "leaf.bvh", leaf.as_bytes());
    let t = gapless::io::read_take(&p, &Default::default()).unwrap();
    let s = t.skeleton.as_ref().unwrap();
    assert_eq!(s.joints.len(), 2);
    assert_eq!(s.motion[1][6], 20.0, "Leg's Zrotation column");
}

fn asf_amc(dir: &Path, amc: &str) -> PathBuf {
    std::fs::copy(gapless::samples::dir().join("02.asf"), dir.join("02.asf")).unwrap();
    write(dir, "02_bad.amc", amc.as_bytes())
}

#[test]
fn broken_amc_files_give_clear_errors() {
    let d = tempfile::tempdir().unwrap();
    // the sample has CRLF line ends (read as they are elsewhere); LF is simpler to edit here
    let good = std::fs::read_to_string(gapless::samples::cmu_amc()).unwrap().replace("\r\n", "\n");
    let frame1_end = good.find("\n2\n").unwrap();
    let one_frame = &good[..frame1_end + 1];
    let missing_bone: String =
        one_frame.lines().filter(|l| !l.starts_with("lfemur")).map(|l| format!("{l}\n")).collect();
    fails_cleanly(&asf_amc(d.path(), &missing_bone), "no values for lfemur");
    let wrong_count = one_frame.replacen("\nltibia ", "\nltibia 1 2 ", 1);
    fails_cleanly(&asf_amc(d.path(), &wrong_count), "ltibia has 3 values");
    let nan = one_frame.replacen("\nltibia ", "\nltibia nan", 1);
    let nan = nan.replacen("ltibia nan", "ltibia NaN ", 1);
    let nan: String = nan
        .lines()
        .map(|l| if l.starts_with("ltibia NaN") { "ltibia NaN\n".to_string() } else { format!("{l}\n") })
        .collect();
    fails_cleanly(&asf_amc(d.path(), &nan), "not a finite number");
    let header_only: String = good.lines().take(3).map(|l| format!("{l}\n")).collect();
    fails_cleanly(&asf_amc(d.path(), &header_only), "no frames");
    let unknown = one_frame.replacen("\nltibia ", "\nltibiaX ", 1);
    fails_cleanly(&asf_amc(d.path(), &unknown), "unknown bone");
    // no skeleton beside it
    let lonely = tempfile::tempdir().unwrap();
    fails_cleanly(&write(lonely.path(), "99_01.amc", one_frame.as_bytes()), "no skeleton found");
}

#[test]
fn broken_c3d_files_give_clear_errors() {
    let d = tempfile::tempdir().unwrap();
    let good = std::fs::read(gapless::samples::c3d()).unwrap();
    fails_cleanly(&write(d.path(), "short.c3d", &good[..300]), "shorter than a C3D header");
    let mut past = good.clone();
    past[16] = 0xff;
    past[17] = 0x7f;
    fails_cleanly(&write(d.path(), "past_end.c3d", &past), "points past the end");
    let mut pblock = good[..4096].to_vec();
    pblock[0] = 20;
    fails_cleanly(&write(d.path(), "pblock.c3d", &pblock), "points past the end");
    // a file cut short reads the frames it holds, as ezc3d does, and says so on every command
    let cut = write(d.path(), "truncated.c3d", &good[..good.len() / 2]);
    let o = common::gapless().arg("convert").arg(&cut).arg("-o").arg(d.path().join("cut.trc")).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("truncated.c3d") && err.contains("of the 599 frames it declares"), "{err}");
    let garbage: Vec<u8> = (0..4096u32).map(|i| (i.wrapping_mul(2654435761) >> 24) as u8).collect();
    fails_cleanly(&write(d.path(), "garbage.c3d", &garbage), "");
}

#[test]
fn broken_trc_files_give_clear_errors() {
    let d = tempfile::tempdir().unwrap();
    let head = "PathFileType\t4\t(X/Y/Z)\tx.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n100\t100\t2\t2\tmm\nFrame#\tTime\tA\t\t\tB\nt\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\n";
    let ok = format!("{head}1\t0\t1\t2\t3\t4\t5\t6\n2\t0.01\t1\t2\t3\t\t\t\n");
    let t = gapless::io::read_take(&write(d.path(), "ok.trc", ok.as_bytes()), &Default::default()).unwrap();
    assert_eq!(t.missing_samples(), 1);
    let nan = format!("{head}1\t0\t1\t2\t3\t4\t5\t6\n2\t0.01\t1\tNaN\t3\t4\t5\t6\n");
    fails_cleanly(&write(d.path(), "nan.trc", nan.as_bytes()), "not a finite number");
    let long = format!("{head}1\t0\t1\t2\t3\t4\t5\t6\t7\n2\t0.01\t1\t2\t3\t4\t5\t6\n");
    fails_cleanly(&write(d.path(), "long.trc", long.as_bytes()), "row has 9 cells");
    let short = format!("{head}1\t0\t1\t2\t3\t4\t5\t6\n");
    fails_cleanly(&write(d.path(), "short.trc", short.as_bytes()), "NumFrames says 2");
    fails_cleanly(&write(d.path(), "zero.trc", head.replace("\t2\t2\t", "\t0\t2\t").as_bytes()), "zero frames");
    fails_cleanly(&write(d.path(), "garbage.trc", b"\x00\x01hello"), "not a TRC file");
}

#[test]
fn unknown_extension_and_missing_file() {
    let d = tempfile::tempdir().unwrap();
    fails_cleanly(&write(d.path(), "x.xyz", b"hello"), "unknown file type");
    fails_cleanly(&d.path().join("absent.c3d"), "cannot read");
}

#[test]
fn broken_asf_skeletons_give_clear_errors() {
    let asf = std::fs::read_to_string(gapless::samples::dir().join("02.asf")).unwrap().replace("\r\n", "\n");
    let amc = std::fs::read_to_string(gapless::samples::cmu_amc()).unwrap();
    let check = |asf_text: String, expect: &str| {
        let d = tempfile::tempdir().unwrap();
        std::fs::write(d.path().join("02.asf"), asf_text).unwrap();
        fails_naming(&write(d.path(), "02_01.amc", amc.as_bytes()), &d.path().join("02.asf"), expect);
    };
    // a bone listed under two parents: not a tree
    check(asf.replace("lhumerus lradius", "lhumerus lradius\n    rhumerus lradius"), "not a tree");
    // a moving bone of length zero cannot be placed by positions
    let i = asf.find("name ltibia").unwrap();
    let j = i + asf[i..].find("length").unwrap();
    let k = j + asf[j..].find('\n').unwrap();
    check(format!("{}length 0{}", &asf[..j], &asf[k..]), "zero length");
    check(asf.replace(":root", ":rooot"), "no :root section");
}

/// Fill records beside a file that do not fit the take (a start past any
/// length, which once overflowed) are ignored with a warning; the take opens.
#[test]
fn fill_records_that_do_not_fit_the_take_are_ignored_with_a_warning() {
    let d = tempfile::tempdir().unwrap();
    let bvh = write(d.path(), "walk.bvh", GOOD_BVH.as_bytes());
    let side = gapless::io::sidecar_path(&bvh);
    let huge = usize::MAX;
    std::fs::write(
        &side,
        format!(r#"[{{"track":"Leg","start":{huge},"len":5,"method":"linear","expected_error_cm":null}}]"#),
    )
    .unwrap();
    let take = gapless::io::read_take(&bvh, &Default::default()).unwrap();
    assert!(take.provenance.filled.is_empty());
    assert!(
        take.provenance.warnings.iter().any(|n| n.contains("does not fit this take")),
        "{:?}",
        take.provenance.warnings
    );
    let o = common::gapless().arg("info").arg(&bvh).output().unwrap();
    assert!(o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("does not fit this take"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}
