//! Plug-in Gait full body on real motion: no full-body Plug-in Gait capture
//! is at hand, so its markers are placed on the bones of the bundled CMU walk
//! (real motion, its skeleton's joint centres known exactly) where the
//! Plug-in Gait guide puts them, each riding the bone under it, and the
//! marker take is solved as a user's would be. The arms' markers sit where
//! Plug-in Gait's constructions (as pyCGM and pyCGM2 write them) expect them
//! around each joint; the joint centres are then found by those
//! constructions, with the thorax, wand and arm plane of each frame, and
//! compared with the skeleton's own.

mod common;

use gapless::domain::solve::{SolveOptions, from_y_up, solve};
use gapless::domain::{Take, Track};
use gapless::io::{ReadOptions, read_take};
use glam::DVec3;

/// Where each marker sits (mm, Y up) in the skeleton's rest pose (the body's
/// left +X, forward +Z) or in a frame of the walk, and the bone it rides.
struct Placement {
    label: String,
    bone: String,
    at: DVec3,
    frame: Option<usize>,
}

/// The subject measurements of Plug-in Gait's arms the markers are placed
/// with (the template's defaults, as the take carries none).
const SHOULDER_OFFSET: f64 = 40.0;
const ELBOW_WIDTH: f64 = 74.0;
const WRIST_WIDTH: f64 = 55.0;
const HAND_THICKNESS: f64 = 34.0;
const RADIUS: f64 = 7.0;

/// The full-body set on the CMU skeleton's rest pose (`joint(name)`: where a
/// bone ends, `start(name)`: where it starts, `across(bone, dir)`: a unit
/// direction square to the bone, the nearest to `dir`; `flexed(side)`: the
/// frame where that elbow bends most, its elbow there and the normal of the
/// arm's plane, shoulder × wrist about the elbow).
fn plug_in_gait(
    joint: &dyn Fn(&str) -> DVec3,
    start: &dyn Fn(&str) -> DVec3,
    across: &dyn Fn(&str, DVec3) -> DVec3,
    flexed: &dyn Fn(&str) -> (usize, DVec3, DVec3),
) -> Vec<Placement> {
    let (x, y, z) = (DVec3::X, DVec3::Y, DVec3::Z);
    let mut out = Vec::new();
    let mut put = |label: &str, bone: &str, at| {
        out.push(Placement { label: label.to_string(), bone: bone.to_string(), at, frame: None })
    };
    let mut elbows = Vec::new();
    // the pelvis: ASIS and PSIS placed so that Harrington et al. 2007's regression
    // (lateral 0.33 PW + 7.3, down 0.30 PW + 10.9, back 0.24 PD + 9.9 from mid-ASIS)
    // gives back the skeleton's hip centres
    let (lh, rh) = (joint("lhipjoint"), joint("rhipjoint"));
    let mid = (lh + rh) * 0.5;
    let pw = ((lh.x - rh.x) * 0.5 - 7.3) / 0.33;
    let pd = 160.0;
    let asis = mid + y * (0.30 * pw + 10.9) + z * (0.24 * pd + 9.9);
    put("LASI", "root", asis + x * pw * 0.5);
    put("RASI", "root", asis - x * pw * 0.5);
    put("LPSI", "root", asis - z * pd + x * 45.0);
    put("RPSI", "root", asis - z * pd - x * 45.0);
    for (s, side) in [("L", 1.0), ("R", -1.0)] {
        let b = |n: &str| format!("{}{n}", s.to_lowercase());
        let name = |n: &str| format!("{s}{n}");
        let (hip, knee, ankle) = (joint(&b("hipjoint")), joint(&b("femur")), joint(&b("tibia")));
        // knee and ankle markers square to the bone, half the default knee width (100 mm)
        // and ankle width (70 mm) plus the marker radius (7 mm) out; the wands in the plane
        // they make with the bone, as the guide asks
        let thigh_out = across(&b("femur"), x * side);
        let shank_out = across(&b("tibia"), x * side);
        put(&name("KNE"), &b("femur"), knee + thigh_out * 57.0);
        put(&name("THI"), &b("femur"), hip.lerp(knee, 0.6) + thigh_out * 75.0);
        put(&name("ANK"), &b("tibia"), ankle + shank_out * 42.0);
        put(&name("TIB"), &b("tibia"), knee.lerp(ankle, 0.6) + shank_out * 60.0);
        put(&name("HEE"), &b("foot"), ankle - y * 45.0 - z * 65.0);
        put(&name("TOE"), &b("foot"), joint(&b("foot")) + y * 15.0);
        // the head band; the arms as Plug-in Gait's constructions expect them, with the
        // arms out and palms down: the acromion marker the shoulder offset plus the
        // radius above the joint, the elbow marker on the flexion axis (the normal of the
        // arm's plane, outwards) half the elbow width plus the radius out, the wrist bar
        // across the wrist (thumb forward) on its back, half the wrist's thickness plus
        // the radius up, the hand marker on the back of the hand
        put(&name("FHD"), "head", start("head") + DVec3::new(60.0 * side, 60.0, 85.0));
        put(&name("BHD"), "head", start("head") + DVec3::new(60.0 * side, 60.0, -95.0));
        let (shoulder, elbow, wrist) = (joint(&b("clavicle")), joint(&b("humerus")), joint(&b("radius")));
        put(&name("SHO"), &b("clavicle"), shoulder + y * (SHOULDER_OFFSET + RADIUS));
        put(&name("UPA"), &b("humerus"), shoulder.lerp(elbow, 0.5) - z * 50.0);
        let (frame, bent, normal) = flexed(s);
        elbows.push((name("ELB"), b("humerus"), bent + normal * side * (ELBOW_WIDTH / 2.0 + RADIUS), frame));
        put(&name("FRM"), &b("radius"), elbow.lerp(wrist, 0.5) - y * 40.0);
        let back = wrist + y * (WRIST_WIDTH / 2.0 + RADIUS);
        put(&name("WRA"), &b("wrist"), back + z * 30.0);
        put(&name("WRB"), &b("wrist"), back - z * 30.0);
        put(&name("FIN"), &b("hand"), joint(&b("hand")) + y * (HAND_THICKNESS / 2.0 + RADIUS));
    }
    // the trunk: C7 and the jugular notch about the neck's base, the xiphoid and
    // the right scapula on the chest, T10 on the back below it
    let neck = joint("thorax");
    put("C7", "thorax", neck + y * 40.0 - z * 70.0);
    put("CLAV", "thorax", neck + y * 20.0 + z * 70.0);
    put("STRN", "thorax", neck - y * 150.0 + z * 100.0);
    put("RBAK", "thorax", neck - y * 70.0 - z * 95.0 - x * 80.0);
    put("T10", "upperback", joint("upperback") - y * 30.0 - z * 95.0);
    out.extend(elbows.into_iter().map(|(label, bone, at, f)| Placement { label, bone, at, frame: Some(f) }));
    out
}

/// The bundled CMU walk as a Plug-in Gait full-body marker take (lab
/// coordinates, Z up, as a C3D is read), and the walk itself.
fn marker_take() -> (Take, Take) {
    let cmu = read_take(&gapless::samples::cmu_amc(), &ReadOptions::default()).unwrap();
    let sk = cmu.skeleton.as_ref().unwrap();
    let joint_of = |name: &str| sk.joints.iter().position(|j| j.name == name).unwrap_or_else(|| panic!("{name}"));
    let rest = sk.pose(&vec![0.0; sk.motion[0].len()]);
    let track = |name: &str| cmu.track_index(name).unwrap();
    let joint = |name: &str| sk.track_point(&rest, sk.track_sources[track(name)]);
    let start = |name: &str| rest.position[joint_of(name)];
    let across = |bone: &str, dir: DVec3| {
        let axis = (joint(bone) - start(bone)).normalize();
        (dir - axis * dir.dot(axis)).normalize()
    };
    let at = |name: &str, f: usize| cmu.tracks[track(name)].positions[f];
    let flexed = |side: &str| {
        let s = side.to_lowercase();
        let (sh, el, wr) = (format!("{s}clavicle"), format!("{s}humerus"), format!("{s}radius"));
        let bend = |f: usize| (at(&sh, f) - at(&el, f)).angle_between(at(&wr, f) - at(&el, f));
        let f = (0..cmu.frames()).min_by(|a, b| bend(*a).total_cmp(&bend(*b))).unwrap();
        let normal = (at(&sh, f) - at(&el, f)).cross(at(&wr, f) - at(&el, f)).normalize();
        (f, at(&el, f), normal)
    };
    let placements = plug_in_gait(&joint, &start, &across, &flexed);
    let n = cmu.frames();
    let mut take = Take {
        frame_rate: cmu.frame_rate,
        tracks: Vec::new(),
        skeleton: None,
        provenance: gapless::domain::Provenance {
            path: "plug-in-gait-full-on-02_01.c3d".into(),
            format: gapless::domain::Format::C3d,
            ..cmu.provenance.clone()
        },
    };
    let poses: Vec<_> = sk.motion.iter().map(|row| sk.pose(row)).collect();
    for p in &placements {
        let j = joint_of(&p.bone);
        // the marker's place in its bone's frame, from the pose it was placed in
        let pose = p.frame.map_or(&rest, |f| &poses[f]);
        let local = pose.rotation[j].inverse() * (p.at - pose.position[j]);
        let mut t = Track::new(p.label.as_str(), n);
        for (f, pose) in poses.iter().enumerate() {
            t.positions[f] = from_y_up(pose.position[j] + pose.rotation[j] * local, 2);
            t.valid[f] = true;
        }
        take.tracks.push(t);
    }
    (take, cmu)
}

#[test]
fn a_plug_in_gait_full_body_take_on_real_motion_solves_within_target_near_the_skeletons_joints() {
    let (take, cmu) = marker_take();
    let s = solve(&take, &SolveOptions::default()).unwrap();
    let r = &s.report;
    eprintln!("{r}");
    assert_eq!(r.template, "plug-in-gait-full");
    assert!(r.unsolvable.is_empty(), "{r}");
    // every marker rides one bone, but segments span several (the forearm's wrist bar
    // turns with the wrist, T10 bends with the back): the residual targets still hold
    assert!(r.overall_full.rms() <= 10.0 && r.overall_full.max <= 20.0, "{r}");
    // the skeleton's joints against the CMU skeleton's own (Y up both)
    let fk = s.take.skeleton.as_ref().unwrap().track_positions();
    let rms = |name: &str| {
        let ours = &fk[s.take.track_index(name).unwrap()];
        let theirs = &cmu.tracks[cmu.track_index(name).unwrap()].positions;
        (ours.iter().zip(theirs).map(|(a, b)| a.distance_squared(*b)).sum::<f64>() / ours.len() as f64).sqrt()
    };
    let mut line = String::new();
    let arms = ["lclavicle", "rclavicle", "lhumerus", "rhumerus", "lradius", "rradius", "lhand", "rhand"];
    for name in ["lhipjoint", "rhipjoint", "lfemur", "rfemur", "ltibia", "rtibia"].iter().chain(&arms) {
        line += &format!("{name} {:.1} mm, ", rms(name));
    }
    eprintln!("joint centres against the CMU skeleton's (RMS): {line}");
    // the hips, knees and ankles within the targets for CGM 2.4's; the arms'
    // centres (at their markers they would be 40-90 mm off) within 20 mm
    let legs = [("lhipjoint", 20.0), ("rhipjoint", 20.0), ("lfemur", 15.0), ("rfemur", 15.0), ("ltibia", 15.0)];
    for (name, limit) in legs.into_iter().chain([("rtibia", 15.0)]).chain(arms.map(|a| (a, 20.0))) {
        assert!(rms(name) <= limit, "{name}: {:.1} mm from the CMU skeleton's joint ({line})", rms(name));
    }
}

/// The subject's measurements, where the file carries them (C3D
/// `PROCESSING`), take the place of the template's defaults: a shoulder
/// offset 20 mm larger puts the shoulder centre 20 mm further from the
/// acromion marker, a wider elbow moves only the elbow centre.
#[test]
fn the_files_own_arm_measurements_replace_the_defaults() {
    let (take, _) = marker_take();
    let found = |take: &Take, point: &str| {
        let s = solve(take, &SolveOptions::default()).unwrap();
        s.points[point].iter().map(|p| p.unwrap_or(DVec3::NAN)).collect::<Vec<_>>()
    };
    let mut measured = take.clone();
    measured.provenance.subject.insert("LShoulderOffset".into(), SHOULDER_OFFSET + 20.0);
    let mean_shift = |a: &[DVec3], b: &[DVec3]| {
        let d: Vec<f64> = a.iter().zip(b).map(|(p, q)| p.distance(*q)).filter(|d| d.is_finite()).collect();
        assert!(d.len() > 100);
        d.iter().sum::<f64>() / d.len() as f64
    };
    let label = |t: &Take, m: &str| t.tracks[t.track_index(m).unwrap()].positions.clone();
    let (before, after) = (found(&take, "LSJC"), found(&measured, "LSJC"));
    let sho = label(&take, "LSHO");
    let dist = |c: &[DVec3]| mean_shift(c, &sho);
    let moved = dist(&after) - dist(&before);
    assert!((moved - 20.0).abs() < 2.0, "the shoulder centre moved {moved:.1} mm further from the marker");
    assert!(mean_shift(&found(&take, "RSJC"), &found(&measured, "RSJC")) < 0.01, "the right shoulder stays");
    measured.provenance.subject.insert("lelbowwidth".into(), ELBOW_WIDTH + 20.0);
    let elbow = mean_shift(&found(&take, "LEJC"), &found(&measured, "LEJC"));
    assert!(elbow > 5.0, "a wider elbow (named in another case) moves its centre: {elbow:.1} mm");
}

/// As a user would: the full-body take written as a C3D, `gapless convert`
/// finds its template and writes the BVH, and Blender's importer reads it
/// with the bones where our forward kinematics puts them.
#[test]
fn a_full_body_c3d_converts_to_a_bvh_blender_reads() {
    if !common::has_blender("a_full_body_c3d_converts_to_a_bvh_blender_reads") {
        return;
    }
    let (take, _) = marker_take();
    let d = tempfile::tempdir().unwrap();
    let (c3d, bvh) = (d.path().join("full_body.c3d"), d.path().join("full_body.bvh"));
    gapless::io::write_take(&c3d, &take).unwrap();
    let o = common::gapless().arg("convert").arg(&c3d).arg("-o").arg(&bvh).output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.contains("marker set: plug-in-gait-full") && out.contains("overall: RMS"), "{out}");
    let solved = read_take(&bvh, &ReadOptions::default()).unwrap();
    let (n, joints) = (solved.frames(), solved.skeleton.as_ref().unwrap().joints.len());
    assert_eq!(n, take.frames());
    assert!(common::blender_matches_our_fk(&bvh, &[0, n / 2, n - 1]) >= 3 * joints, "{joints} joints");
}

/// CMU's own 41-marker set names the Plug-in Gait markers its way (front and
/// back waist for the ASIS and PSIS, shin for the tibia wand, RBAC for RBAK)
/// and adds the fifth metatarsals. A take labelled so, with CMU's subject
/// prefix, is read as Plug-in Gait full body: the same solve to the bit, the
/// labels read by another name said in the report, the kinematic fill of a
/// renamed marker the same as of the marker under its own name.
#[test]
fn cmus_41_marker_names_are_read_as_plug_in_gait() {
    use gapless::fill::fill_quiet;
    use gapless::methods::MethodSpec;
    let (pig, _) = marker_take();
    let cmu_name = |l: &str| -> String {
        match l {
            "LASI" => "LFWT",
            "RASI" => "RFWT",
            "LPSI" => "LBWT",
            "RPSI" => "RBWT",
            "LTIB" => "LSHN",
            "RTIB" => "RSHN",
            "RBAK" => "RBAC",
            other => other,
        }
        .to_string()
    };
    let mut cmu = pig.clone();
    cmu.tracks.retain(|t| t.name != "SACR");
    for t in &mut cmu.tracks {
        t.name = format!("02:{}", cmu_name(&t.name));
    }
    for side in ["L", "R"] {
        let mut mt5 = cmu.tracks[cmu.track_index(&format!("02:{side}TOE")).unwrap()].clone();
        mt5.name = format!("02:{side}MT5");
        mt5.positions.iter_mut().for_each(|p| p.x += 30.0);
        cmu.tracks.push(mt5);
    }
    let mut pig = pig;
    pig.tracks.retain(|t| t.name != "SACR");
    let (a, b) = (solve(&pig, &SolveOptions::default()).unwrap(), solve(&cmu, &SolveOptions::default()).unwrap());
    let r = &b.report;
    assert_eq!(r.template, "plug-in-gait-full", "{r}");
    assert_eq!(r.fit.unused, ["LMT5", "RMT5"], "{r}");
    assert_eq!(r.fit.read_as.len(), 7, "{r}");
    let text = r.to_string();
    assert!(text.contains("LFWT as LASI") && text.contains("RBAC as RBAK"), "{text}");
    assert_eq!((r.overall_full.rms(), r.overall_full.max), (a.report.overall_full.rms(), a.report.overall_full.max));
    let joints = a.report.bones.len() + 1;
    for (x, y) in a.take.tracks.iter().zip(&b.take.tracks).take(joints) {
        assert_eq!((&x.name, &x.positions), (&y.name, &y.positions), "the solved joints");
    }
    // a gap in the left front waist marker, filled by the skeleton under either name
    let gap = |take: &mut Take, name: &str| {
        let t = take.track_index(name).unwrap();
        (100..160).for_each(|f| take.tracks[t].valid[f] = false);
    };
    gap(&mut pig, "LASI");
    gap(&mut cmu, "02:LFWT");
    let kinematic = MethodSpec::parse("kinematic:fallback=linear").unwrap().build(&Default::default()).unwrap();
    let fill = |take: &Take| {
        let f = fill_quiet(kinematic.as_ref(), take, &gapless::domain::find_gaps(take)).unwrap();
        assert_eq!((f.fills.len(), f.fallback_samples), (1, 0), "the skeleton places the gap");
        f.fills[0].positions.clone()
    };
    assert_eq!(fill(&pig), fill(&cmu));
    // a take with both names (two subjects' labels, say): the solve reads the
    // better-seen track, and the gap in the other is still the skeleton's
    let mut both = cmu.clone();
    let mut asis = pig.tracks[pig.track_index("RASI").unwrap()].clone();
    asis.name = "RASI".into();
    both.tracks.push(asis);
    let t = both.track_index("02:RFWT").unwrap();
    (300..340).for_each(|f| both.tracks[t].valid[f] = false);
    let f = fill_quiet(kinematic.as_ref(), &both, &gapless::domain::find_gaps(&both)).unwrap();
    assert_eq!(f.fallback_samples, 0, "the skeleton places both gaps");
    assert!(f.fills.iter().any(|g| g.gap.track == t), "the gap in 02:RFWT is filled");
}
