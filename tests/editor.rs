//! Editor flows driven headless with egui_kittest: open → select a gap →
//! fill → preview → accept → undo → redo → export, and compare mode.

mod common;

use eframe::egui;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use gapless::app::{Command, GaplessApp};
use gapless::io::{ReadOptions, read_take};

/// Carry out a command as a menu or a panel would send it.
fn run(h: &mut Harness<'_, GaplessApp>, cmd: Command) -> bool {
    let ctx = h.ctx.clone();
    h.state_mut().apply(cmd, &ctx)
}

fn harness(app: GaplessApp) -> Harness<'static, GaplessApp> {
    Harness::builder().with_size([1400.0, 900.0]).build_ui_state(|ui, app: &mut GaplessApp| app.show(ui), app)
}

/// The editor on a bundled sample, as `gapless edit FILE` opens it.
fn open(path: &std::path::Path) -> Harness<'static, GaplessApp> {
    let take = read_take(path, &ReadOptions::default()).unwrap();
    harness(GaplessApp::new(Some(take), Some(path.to_path_buf())))
}

fn wait_for_fill(h: &mut Harness<'_, GaplessApp>) {
    for _ in 0..500 {
        h.step();
        if h.state().job.is_none() {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    panic!("fill did not finish");
}

#[test]
fn open_select_fill_preview_accept_undo_redo_export() {
    let path = gapless::samples::c3d();
    let take = read_take(&path, &ReadOptions::default()).unwrap();
    let mut h = harness(GaplessApp::new(Some(take.clone()), Some(path.clone())));
    h.run_steps(2);
    assert_eq!(h.state().doc.gaps.len(), 38);

    // pick the first interior gap in the list (edge gaps are left by default)
    let rows = h.state().gap_list.rows(&h.state().doc);
    let first = rows.iter().map(|r| r.gap).find(|g| g.is_interior(take.frames())).unwrap();
    let name = take.tracks[first.track].name.clone();
    // numbered as the file numbers its frames (the walk starts at frame 602)
    let row_label = format!("{name:<12} {:>6} {:>5}", first.start + take.provenance.first_frame, first.len);
    h.get_by_label_contains(&row_label).click();
    h.run_steps(2);
    assert!(h.state().gap_list.is_selected(&first));
    assert_eq!(h.state().selected_track, Some(first.track));
    assert_eq!(h.state().timeline.frame, first.start, "selecting a gap jumps to it");

    // fill the selected gap in the background
    h.state_mut().fill_panel.scope = gapless::app::Scope::SelectedGaps;
    h.get_by_label("Run fill").click();
    h.step();
    wait_for_fill(&mut h);
    assert_eq!(h.state().doc.preview.len(), 1, "{}", h.state().status);
    // a preview is not an edit
    assert!(!h.state().doc.take.as_ref().unwrap().tracks[first.track].valid[first.start]);
    assert!(h.state().doc.preview_at(first.track, first.start).is_some());

    h.get_by_label("Accept selected").click();
    h.run_steps(2);
    let t = h.state().doc.take.as_ref().unwrap();
    assert!(t.tracks[first.track].valid[first.start..first.end()].iter().all(|v| *v));
    assert_eq!(h.state().doc.gaps.len(), 37);
    assert!(h.state().doc.preview.is_empty());

    // undo brings the gap and the preview back; redo accepts again
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run_steps(2);
    assert_eq!(h.state().doc.gaps.len(), 38);
    assert_eq!(h.state().doc.preview.len(), 1);
    h.key_press_modifiers(egui::Modifiers::COMMAND | egui::Modifiers::SHIFT, egui::Key::Z);
    h.run_steps(2);
    assert_eq!(h.state().doc.gaps.len(), 37);

    // export (the dialog is bypassed: export takes the path it would return)
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("clean.c3d");
    assert!(run(&mut h, Command::Export(out.clone())), "{:?}", h.state().error);
    let back = read_take(&out, &ReadOptions::default()).unwrap();
    assert_eq!(back.missing_samples(), 2048 - first.len);
    // the input is never overwritten from the editor
    assert!(!run(&mut h, Command::Export(path.clone())));
    assert!(h.state().error.as_deref().unwrap_or("").contains("opened input"));
}

#[test]
fn next_gap_key_walks_the_list() {
    let path = gapless::samples::c3d();
    let mut h = open(&path);
    h.run_steps(2);
    let rows = h.state().gap_list.rows(&h.state().doc);
    h.key_press(egui::Key::N);
    h.run_steps(1);
    assert_eq!(h.state().timeline.frame, rows[0].gap.start);
    h.key_press(egui::Key::N);
    h.run_steps(1);
    assert_eq!(h.state().timeline.frame, rows[1].gap.start);
    h.key_press_modifiers(egui::Modifiers::SHIFT, egui::Key::N);
    h.run_steps(1);
    assert_eq!(h.state().timeline.frame, rows[0].gap.start);
}

#[test]
fn compare_mode_simulates_gaps_and_scores_the_fill() {
    let path = gapless::samples::cmu_amc();
    let take = read_take(&path, &ReadOptions::default()).unwrap();
    let mut h = harness(GaplessApp::new(Some(take.clone()), Some(path)));
    h.run_steps(2);
    assert!(h.state().doc.gaps.is_empty());
    h.get_by_label("Simulate gaps").click();
    h.run_steps(2);
    assert!(!h.state().doc.gaps.is_empty(), "{}", h.state().status);
    assert!(h.state().doc.truth.is_some());
    h.state_mut().fill_panel.scope = gapless::app::Scope::AllGaps;
    h.get_by_label("Run fill").click();
    h.step();
    wait_for_fill(&mut h);
    let (rmse, n) = h.state().truth_rmse_cm().expect("a score against the truth");
    assert!(n > 0 && rmse > 0.0 && rmse < 20.0, "rmse {rmse} cm over {n}");
    h.get_by_label("Accept all").click();
    h.run_steps(2);
    let (rmse2, _) = h.state().truth_rmse_cm().unwrap();
    assert!((rmse - rmse2).abs() < 1e-9, "accepting keeps the same positions");
}

#[test]
fn a_broken_file_keeps_the_current_take() {
    let path = gapless::samples::c3d();
    let mut h = open(&path);
    h.run_steps(1);
    let d = tempfile::tempdir().unwrap();
    let bad = d.path().join("bad.c3d");
    std::fs::write(&bad, b"not a c3d").unwrap();
    assert!(!run(&mut h, Command::Open(bad.clone())));
    h.run_steps(2);
    assert_eq!(h.state().path.as_deref(), Some(path.as_path()));
    assert_eq!(h.state().doc.gaps.len(), 38);
    h.get_by_label("OK").click();
    h.run_steps(1);
    assert!(h.state().error.is_none());
}

#[test]
fn a_session_file_keeps_previews_and_history() {
    let path = gapless::samples::c3d();
    let mut h = open(&path);
    h.run_steps(1);
    h.get_by_label("Run fill").click();
    h.step();
    wait_for_fill(&mut h);
    let n_preview = h.state().doc.preview.len();
    assert!(n_preview > 1);
    // accept one gap, keep the rest as preview
    let first = h.state().doc.preview[0].gap;
    h.state_mut().gap_list.select_only(&first);
    h.get_by_label("Accept selected").click();
    h.run_steps(1);
    assert_eq!(h.state().doc.preview.len(), n_preview - 1);
    let d = tempfile::tempdir().unwrap();
    let file = d.path().join("work.gapless");
    assert!(run(&mut h, Command::SaveSession(file.clone())));
    assert!(!h.state().doc.dirty);

    let mut h2 = harness(GaplessApp::new(None, None));
    assert!(run(&mut h2, Command::Open(file.clone())), "{:?}", h2.state().error);
    h2.run_steps(1);
    assert_eq!(h2.state().path.as_deref(), Some(path.as_path()));
    assert_eq!(h2.state().doc.preview.len(), n_preview - 1);
    assert_eq!(h2.state().doc.gaps.len(), 37);
    // the history came along: undo the accept
    h2.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h2.run_steps(1);
    assert_eq!(h2.state().doc.gaps.len(), 38);
    assert_eq!(h2.state().doc.preview.len(), n_preview);
    // a version-2 session (its edits without choices) still opens: the same bytes less the one
    // edit's choice count (the last 4 bytes but the redo count), version 2
    let v3 = std::fs::read(&file).unwrap();
    assert_eq!(&v3[16..20], &3u32.to_le_bytes());
    let n = v3.len();
    assert_eq!(&v3[n - 8..], &[0u8; 8], "no choices in the accept, no redo");
    let mut v2 = v3[..n - 8].to_vec();
    v2.extend_from_slice(&[0u8; 4]);
    v2[16..20].copy_from_slice(&2u32.to_le_bytes());
    let old = d.path().join("v2.gapless");
    std::fs::write(&old, &v2).unwrap();
    let mut h3 = harness(GaplessApp::new(None, None));
    assert!(run(&mut h3, Command::Open(old)), "{:?}", h3.state().error);
    assert_eq!(h3.state().doc.gaps.len(), 37);
    assert_eq!(h3.state().doc.preview.len(), n_preview - 1);
    // a version this Gapless does not know is refused, naming the versions it reads
    v2[16..20].copy_from_slice(&9u32.to_le_bytes());
    let newer = d.path().join("v9.gapless");
    std::fs::write(&newer, &v2).unwrap();
    assert!(!run(&mut h3, Command::Open(newer)));
    assert!(h3.state().error.as_deref().is_some_and(|e| e.contains("versions 2 to 3")), "{:?}", h3.state().error);
    // a broken session file is an error, and the take stays
    std::fs::write(&file, b"{not json").unwrap();
    assert!(!run(&mut h2, Command::Open(file.clone())));
    assert_eq!(h2.state().doc.gaps.len(), 38);
}

#[test]
fn bad_data_is_found_marked_and_refilled() {
    let path = gapless::samples::cmu_amc();
    let mut take = read_take(&path, &ReadOptions::default()).unwrap();
    let wrist = take.track_index("lwrist").unwrap();
    // a glitch: the wrist jumps 15 cm for 3 frames
    for f in 150..153 {
        take.tracks[wrist].positions[f].x += 150.0;
    }
    let clean = read_take(&path, &ReadOptions::default()).unwrap();
    let mut h = harness(GaplessApp::new(Some(take), Some(path)));
    h.run_steps(1);
    run(&mut h, Command::FindBadData);
    let s = h.state().suspects.clone();
    let i = s
        .iter()
        .position(|s| s.track == wrist && s.start <= 150 && s.start + s.len >= 153)
        .expect("the glitch is found");
    assert!(s.len() < 10, "few false alarms on clean capture: {s:?}");
    h.run_steps(1);
    assert!(run(&mut h, Command::ConfirmSuspect(i)));
    h.run_steps(1);
    assert!(h.state().doc.gaps.iter().any(|g| g.track == wrist && g.start <= 150));
    h.state_mut().fill_panel.scope = gapless::app::Scope::SelectedTrack;
    h.state_mut().selected_track = Some(wrist);
    h.get_by_label("Run fill").click();
    h.step();
    wait_for_fill(&mut h);
    h.get_by_label("Accept all").click();
    h.run_steps(1);
    let t = h.state().doc.take.as_ref().unwrap();
    let err = t.tracks[wrist].positions[151].distance(clean.tracks[wrist].positions[151]);
    assert!(err < 30.0, "refilled within 3 cm of the clean capture: {err} mm");
    // and undo brings the glitch back exactly
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run_steps(1);
    let t = h.state().doc.take.as_ref().unwrap();
    assert!(t.tracks[wrist].valid[151]);
}

#[test]
fn closing_with_unsaved_work_asks() {
    let path = gapless::samples::c3d();
    let mut h = open(&path);
    h.run_steps(1);
    let t = h.state().doc.gaps[0].track;
    assert!(run(&mut h, Command::MarkMissing { track: t, start: 300, len: 5 }));
    h.input_mut().viewports.entry(egui::ViewportId::ROOT).or_default().events.push(egui::ViewportEvent::Close);
    h.run_steps(2);
    assert!(h.state().is_confirming_close());
    h.get_by_label("Unsaved changes");
    h.get_by_label("Cancel").click();
    h.run_steps(1);
    assert!(!h.state().is_confirming_close());
}

#[test]
fn exporting_bvh_from_the_editor_solves_the_skeleton_and_reports() {
    let path = gapless::samples::cmu_amc();
    let mut h = open(&path);
    h.run_steps(1);
    h.state_mut().compare.protocol = "random:10".into();
    h.get_by_label("Simulate gaps").click();
    h.run_steps(1);
    h.get_by_label("Run fill").click();
    h.step();
    wait_for_fill(&mut h);
    h.get_by_label("Accept all").click();
    h.run_steps(1);
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("clean.bvh");
    assert!(run(&mut h, Command::Export(out.clone())), "{:?}", h.state().error);
    let status = h.state().status.clone();
    assert!(status.contains("FK of the exported rotations"), "{status}");
    let back = read_take(&out, &ReadOptions::default()).unwrap();
    assert_eq!(back.skeleton.as_ref().unwrap().joints.len(), 31);
    // a marker take is solved onto its marker set, and the status gives the solve's residuals
    let mut h = open(&gapless::samples::c3d());
    h.run_steps(1);
    let out = d.path().join("walk.bvh");
    assert!(run(&mut h, Command::Export(out.clone())), "{:?}", h.state().error);
    let status = h.state().status.clone();
    assert!(status.contains("overall: RMS") && status.contains("every segment solvable"), "{status}");
}

#[test]
fn delete_range_is_one_undoable_edit_and_compare_shows_errors() {
    let path = gapless::samples::cmu_amc();
    let mut h = open(&path);
    h.run_steps(1);
    assert!(run(&mut h, Command::DeleteRange { start: 100, len: 10 }));
    h.run_steps(1);
    assert_eq!(h.state().doc.gaps.len(), 31);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run_steps(1);
    assert!(h.state().doc.gaps.is_empty(), "one undo restores all tracks");
    simulate_and_fill(&mut h);
    let (_, tracks, frames) = gapless::app::panels::truth_errors(&h.state().doc).unwrap();
    assert!(!tracks.is_empty() && !frames.is_empty());
    assert!(tracks.iter().all(|(_, e, _)| e.is_finite()));
    h.get_by_label("error per track").click();
    h.get_by_label("error over time").click();
    h.run_steps(2);
}

/// Compare: simulate gaps on the open take, run the fill, and wait for it.
fn simulate_and_fill(h: &mut Harness<'_, GaplessApp>) {
    h.get_by_label("Simulate gaps").click();
    h.run_steps(1);
    h.get_by_label("Run fill").click();
    h.step();
    wait_for_fill(h);
    h.run_steps(1);
}

/// The compare plots count frames as the file does (a C3D that starts at
/// frame 602), as the frame counter and the gap list do.
#[test]
fn the_error_over_time_is_plotted_by_the_file_frame_numbers() {
    let mut h = open(&gapless::samples::c3d());
    h.run_steps(1);
    simulate_and_fill(&mut h);
    let take = h.state().doc.take.clone().unwrap();
    let (first, last) = (take.frame_number(0) as f64, take.frame_number(take.frames() - 1) as f64);
    assert!(first > 1.0, "the sample starts past frame 1");
    let (_, _, frames) = gapless::app::panels::truth_errors(&h.state().doc).unwrap();
    assert!(!frames.is_empty() && frames.iter().all(|p| (first..=last).contains(&p[0])), "{first}..{last}");
}

#[test]
fn keys_run_the_fill_and_accept_it() {
    let path = gapless::samples::c3d();
    let mut h = open(&path);
    h.run_steps(1);
    h.key_press(egui::Key::F);
    h.step();
    wait_for_fill(&mut h);
    assert!(!h.state().doc.preview.is_empty());
    h.key_press(egui::Key::A);
    h.run_steps(1);
    assert!(h.state().doc.preview.is_empty());
    assert_eq!(h.state().doc.gaps.len(), 34, "the 4 interior gaps were accepted");
}

/// The bundled CMU take copied (with its .asf) into a folder of its own,
/// open in the editor with occlusion:10 gaps simulated on it.
fn simulated_cmu_copy() -> (tempfile::TempDir, std::path::PathBuf, Harness<'static, GaplessApp>) {
    let d = tempfile::tempdir().unwrap();
    let src = d.path().join("02_01.amc");
    std::fs::copy(gapless::samples::cmu_amc(), &src).unwrap();
    std::fs::copy(gapless::samples::dir().join("02.asf"), d.path().join("02.asf")).unwrap();
    let mut h = open(&src);
    h.run_steps(1);
    assert!(run(&mut h, Command::SimulateGaps { protocol: "occlusion:10".into(), seed: 3 }));
    (d, src, h)
}

#[test]
fn a_session_stores_edits_not_the_take_and_says_when_the_source_changed() {
    // compare mode survives a session: the simulated gaps and the truth come back
    let (d, src, mut h) = simulated_cmu_copy();
    let gaps = h.state().doc.gaps.clone();
    assert!(run(&mut h, Command::RunFill));
    wait_for_fill(&mut h);
    assert!(run(&mut h, Command::Accept { all: true }));
    let rmse = h.state().truth_rmse_cm().unwrap();
    let file = d.path().join("s.gapless");
    assert!(run(&mut h, Command::SaveSession(file.clone())), "{:?}", h.state().error);
    let size = std::fs::metadata(&file).unwrap().len();
    let filled: usize = gaps.iter().map(|g| g.len).sum();
    // about 12 bytes a filled sample (f32 x, y, z), not the take
    assert!((size as usize) < 2048 + 20 * filled, "{size} bytes for {filled} filled samples");
    let mut h2 = harness(GaplessApp::new(None, None));
    assert!(run(&mut h2, Command::Open(file.clone())), "{:?}", h2.state().error);
    assert!(h2.state().doc.truth.is_some());
    assert_eq!(h2.state().doc.original_gaps, gaps);
    let rmse2 = h2.state().truth_rmse_cm().unwrap();
    assert!((rmse.0 - rmse2.0).abs() < 1e-4 && rmse.1 == rmse2.1, "{rmse:?} {rmse2:?}");
    assert!(run(&mut h2, Command::Undo));
    assert_eq!(h2.state().doc.gaps, gaps, "the accept undoes");
    // the source changed on disk: the session still opens and says so
    let mut text = std::fs::read_to_string(&src).unwrap();
    text.push('\n');
    std::fs::write(&src, text).unwrap();
    let mut h3 = harness(GaplessApp::new(None, None));
    assert!(run(&mut h3, Command::Open(file.clone())), "{:?}", h3.state().error);
    assert!(h3.state().status.contains("changed since"), "{}", h3.state().status);
    // a session whose indices point outside the take is an error, never a panic
    let mut bytes = std::fs::read(&file).unwrap();
    let n = bytes.len();
    bytes[n - 40..n - 20].iter_mut().for_each(|b| *b = 0xff);
    std::fs::write(&file, &bytes).unwrap();
    let mut h4 = harness(GaplessApp::new(None, None));
    assert!(!run(&mut h4, Command::Open(file)));
    assert!(h4.state().error.is_some());
}

/// What an export records per gap (the method `auto` chose, its expected
/// error) survives a saved session: the accepted fills' choices are in it.
#[test]
fn a_session_keeps_what_auto_chose_for_each_accepted_gap() {
    let (d, _, mut h) = simulated_cmu_copy();
    h.state_mut().fill_panel.method = "auto:nolearned".into();
    assert!(run(&mut h, Command::RunFill), "{:?}", h.state().error);
    wait_for_fill(&mut h);
    assert!(run(&mut h, Command::Accept { all: true }));
    let records = h.state().doc.fill_records();
    assert!(!records.is_empty());
    assert!(
        records.iter().all(|r| r.method != "auto" && r.method != "auto:nolearned"),
        "each record names the method auto chose: {:?}",
        records.iter().map(|r| &r.method).collect::<Vec<_>>()
    );
    assert!(records.iter().any(|r| r.expected_error_cm.is_some()));
    let file = d.path().join("s.gapless");
    assert!(run(&mut h, Command::SaveSession(file.clone())), "{:?}", h.state().error);
    let mut h2 = harness(GaplessApp::new(None, None));
    assert!(run(&mut h2, Command::Open(file)), "{:?}", h2.state().error);
    let back = h2.state().doc.fill_records();
    assert_eq!(back.len(), records.len());
    for (a, b) in records.iter().zip(&back) {
        assert_eq!(
            (a.track.as_str(), a.start, a.len, a.method.as_str()),
            (b.track.as_str(), b.start, b.len, b.method.as_str())
        );
        let close = match (a.expected_error_cm, b.expected_error_cm) {
            (Some(x), Some(y)) => (x - y).abs() < 1e-4,
            (x, y) => x == y,
        };
        assert!(close, "{:?} {:?}", a.expected_error_cm, b.expected_error_cm);
    }
}

#[test]
fn the_frame_track_key_goes_through_its_command() {
    let path = gapless::samples::c3d();
    let mut h = open(&path);
    h.run_steps(1);
    let before = h.state().viewport.camera.distance;
    h.key_press(egui::Key::G);
    h.run_steps(1);
    assert!(h.state().viewport.camera.distance < before, "zoomed to the selected track");
}

#[test]
fn a_marker_take_shows_its_solved_skeleton_from_the_view_menu() {
    let path = gapless::samples::c3d();
    let mut h = open(&path);
    h.run_steps(1);
    h.get_by_label("View").click();
    h.run_steps(2);
    h.get_by_label("Solve the skeleton from the markers").click();
    h.run_steps(2);
    let app = h.state();
    let g = app.doc.solved.as_ref().expect("solved");
    assert!(app.status.contains("solved onto"), "{}", app.status);
    assert!(g.joints.len() >= 7 && g.bones.len() >= 6, "{} joints, {} bones", g.joints.len(), g.bones.len());
    assert_eq!(app.viewport.ghost, gapless::app::viewport::GhostMode::Solved);
    // the ghost is in the take's own coordinates: each solved joint within a metre of the markers' centre
    let take = app.doc.take.as_ref().unwrap();
    let f = take.frames() / 2;
    let seen: Vec<_> = take.tracks.iter().filter(|t| t.valid[f]).map(|t| t.positions[f]).collect();
    let centre = seen.iter().copied().sum::<glam::DVec3>() / seen.len() as f64;
    let solved_here: Vec<_> = g.joints.iter().filter(|j| j.valid[f]).collect();
    assert!(!solved_here.is_empty());
    for j in solved_here {
        assert!(
            j.positions[f].distance(centre) < 1000.0,
            "{} at {:?}, markers around {centre:?}",
            j.name,
            j.positions[f]
        );
    }
    // and the view draws it
    let with = app.viewport.scene(&app.doc, f, None).primitives.len();
    h.state_mut().viewport.ghost = gapless::app::viewport::GhostMode::Off;
    let app = h.state();
    let without = app.viewport.scene(&app.doc, f, None).primitives.len();
    assert!(with > without, "{with} primitives with the ghost, {without} without");
}

/// Find bad data on a marker take: a label swapped for 20 frames between a
/// thigh and a shank marker of the bundled walk is proposed on both tracks,
/// as what the solve sets aside, and marking it missing makes it a gap.
#[test]
fn a_swapped_label_on_a_marker_take_is_found_as_bad_data() {
    let path = gapless::samples::c3d();
    let mut take = read_take(&path, &ReadOptions::default()).unwrap();
    // the clean walk: few false alarms beside its 25 markers' heel strikes and turns (a centroid over
    // whichever markers are seen jumped where one appeared or vanished: 317 ranges, most on every marker)
    let clean = gapless::domain::detect::suspects(&take, 12.0, 2);
    assert!(clean.len() <= 40, "{} on the clean walk: {clean:?}", clean.len());
    let first = |t: &gapless::domain::Take, m: &str| {
        t.tracks.iter().position(|x| gapless::domain::markers::bare(&x.name) == m).unwrap()
    };
    let (a, b) = (first(&take, "L_THIGH_2"), first(&take, "L_SHANK_2"));
    let frames: Vec<usize> =
        (300..take.frames()).filter(|&f| take.tracks[a].valid[f] && take.tracks[b].valid[f]).take(20).collect();
    for &f in &frames {
        let (p, q) = (take.tracks[a].positions[f], take.tracks[b].positions[f]);
        take.tracks[a].positions[f] = q;
        take.tracks[b].positions[f] = p;
    }
    let mut h = harness(GaplessApp::new(Some(take), Some(path)));
    h.run_steps(1);
    run(&mut h, Command::FindBadData);
    let s = h.state().suspects.clone();
    for t in [a, b] {
        let covered = |f: usize| s.iter().any(|x| x.track == t && x.start <= f && f < x.start + x.len);
        assert!(frames.iter().all(|&f| covered(f)), "track {t}: {s:?}");
        assert!(s.iter().any(|x| x.track == t && x.reason.contains("swapped label")), "{s:?}");
    }
    let i = s.iter().position(|x| x.track == a && x.reason.contains("swapped label")).unwrap();
    assert!(run(&mut h, Command::ConfirmSuspect(i)));
    h.run_steps(1);
    let t = h.state().doc.take.as_ref().unwrap();
    assert!(!t.tracks[a].valid[frames[0]] && !t.tracks[a].valid[frames[19]]);
}

/// File → Export forces writes a C3D take's force plates as OpenSim's `.mot`
/// (the bundled walk's two plates), and on a take without plates says why
/// and writes nothing.
#[test]
fn the_force_plates_export_from_the_editor() {
    let dir = tempfile::tempdir().unwrap();
    let mot = dir.path().join("walk.mot");
    let mut h = open(&gapless::samples::c3d());
    h.run_steps(1);
    assert!(run(&mut h, Command::ExportForces(mot.clone())));
    assert!(h.state().status.contains("2 force plates"), "{}", h.state().status);
    let text = std::fs::read_to_string(&mot).unwrap();
    assert!(text.contains("ground_force_vz\t") && text.contains("1_ground_torque_z"), "{}", &text[..300]);
    let mut h = open(&gapless::samples::cmu_amc());
    h.run_steps(1);
    let none = dir.path().join("none.mot");
    assert!(!run(&mut h, Command::ExportForces(none.clone())));
    assert!(h.state().error.as_deref().is_some_and(|e| e.contains("none.mot")), "{:?}", h.state().error);
    assert!(!none.exists());
}
