//! `auto`'s probes on the bundled marker walk: with `prefill`, the probes are
//! cut from a copy whose gaps seeded PCA (the default there) has filled, so
//! PCA is probed with as much of the take as it has for the real gap.

use gapless::io::{ReadOptions, read_take};
use gapless::methods::MethodSpec;

#[test]
fn prefilled_probes_do_not_send_long_marker_gaps_to_interpolation() {
    let truth = read_take(&gapless::samples::c3d(), &ReadOptions::default()).unwrap();
    let mut take = truth.clone();
    // 200-frame whole-segment gaps in a 599-frame take (the sample-26 eval's case for this take)
    let removed = gapless::domain::corrupt::corrupt(&mut take, "continuous:1500".parse().unwrap(), 8);
    let build = |name: &str| MethodSpec::parse(name).unwrap().build(&Default::default()).unwrap();
    let pca = gapless::eval::score(build("pca-seeded").as_ref(), &take, &truth, &removed).unwrap();
    // leave=0: probe them however little of their track the probes leave (what prefill is for)
    let auto = build("auto:prefill+leave=0");
    let scored = gapless::eval::score(auto.as_ref(), &take, &truth, &removed).unwrap();
    assert!(
        scored.rmse_cm() <= 1.1 * pca.rmse_cm(),
        "auto:prefill {} cm against seeded PCA's {} cm",
        scored.rmse_cm(),
        pca.rmse_cm()
    );
    let gaps = gapless::fill::select_gaps(&take, &Default::default());
    let res = gapless::fill::fill_quiet(auto.as_ref(), &take, &gaps).unwrap();
    let long: Vec<_> = res.choices.iter().filter(|c| c.gap.len >= 100 && c.expected_error_cm.is_some()).collect();
    assert!(long.len() >= 3, "the long gaps were probed: {:?}", res.choices);
    // seeded PCA or the learned path (a candidate on marker takes): not interpolation
    for c in long {
        assert!(["pca-seeded", "rgn-tpr-plus"].contains(&c.method.as_str()), "{c:?}");
    }
    // with auto's own leave=0.5 a 200-frame gap on a track seen in fewer than 400 frames is not
    // probed: its probe would leave the track less than half of what the gap leaves it. It gets
    // the default (the learned path here) and no expected error
    let default = gapless::fill::fill_quiet(build("auto").as_ref(), &take, &gaps).unwrap();
    let starved: Vec<_> = default
        .choices
        .iter()
        .filter(|c| {
            let seen = take.tracks[c.gap.track].valid.iter().filter(|v| **v).count();
            2 * (seen - c.gap.len.min(seen)) < seen
        })
        .collect();
    assert!(!starved.is_empty(), "the take has such gaps: {:?}", default.choices);
    for c in starved {
        assert_eq!((c.method.as_str(), c.expected_error_cm), ("rgn-tpr-plus", None), "{c:?}");
    }
}

/// `auto:tune` fine-tunes the learned candidate on the take (the bundled
/// CMU walk, the shipped weights' layout) and fills with it; on a marker
/// take, whose layout the weights do not fit, it says so and fills as
/// `auto` does.
#[test]
fn tune_fine_tunes_the_learned_candidate_where_its_layout_fits_and_says_why_not_elsewhere() {
    let build = |name: &str| MethodSpec::parse(name).unwrap().build(&Default::default()).unwrap();
    let truth = read_take(&gapless::samples::cmu_amc(), &ReadOptions::default()).unwrap();
    let mut take = truth.clone();
    gapless::domain::corrupt::corrupt(&mut take, "continuous:500".parse().unwrap(), 3);
    let gaps = gapless::fill::select_gaps(&take, &Default::default());
    // (the untuned candidate probing as the tuned one does, with its mirror average, and without
    // the learned seeds, which tune leaves out: only the fine-tune differs)
    let plain =
        gapless::fill::fill_quiet(build("auto:rounds=1+mirrorprobes+nolearnedseeds").as_ref(), &take, &gaps).unwrap();
    // (the progress it reports: the fine-tune's first, then the probes' and the fill's, never back)
    let reported = std::sync::Mutex::new(Vec::new());
    let report = |p: f32| reported.lock().unwrap().push(p);
    let cancel = std::sync::atomic::AtomicBool::new(false);
    let progress = gapless::fill::Progress { report: &report, cancel: &cancel };
    let tuned = build("auto:rounds=1+tunesteps=10").fill(&take, &gaps, &progress).unwrap();
    let reported = reported.into_inner().unwrap();
    assert!(reported.windows(2).all(|w| w[0] <= w[1]) && reported.last() == Some(&1.0), "{reported:?}");
    assert!(reported.iter().any(|&p| p > 0.0 && p < 0.8), "the fine-tune reports its part: {reported:?}");
    assert!(tuned.notes.iter().any(|n| n.contains("rgn-tpr-plus fine-tuned for 10 steps")), "{:?}", tuned.notes);
    // the fine-tuned network, not the shipped one, filled the probes
    let probed = |r: &gapless::fill::FillResult| {
        r.choices
            .iter()
            .flat_map(|c| c.candidates.iter().filter(|x| x.0 == "rgn-tpr-plus").map(|x| x.1))
            .collect::<Vec<_>>()
    };
    assert!(!probed(&tuned).is_empty(), "{:?}", tuned.choices);
    assert_eq!(probed(&plain).len(), probed(&tuned).len());
    assert!(probed(&plain).iter().zip(probed(&tuned)).all(|(a, b)| *a != b), "{:?} {:?}", plain.choices, tuned.choices);

    let marker = read_take(&gapless::samples::c3d(), &ReadOptions::default()).unwrap();
    let mut take = marker.clone();
    gapless::domain::corrupt::corrupt(&mut take, "occlusion:10".parse().unwrap(), 3);
    fills_untuned_saying(&take, "auto:rounds=1+nolearnedseeds", "auto:rounds=1+tune", "not of the take's layout");
}

/// `tuned` on `take` notes it was not fine-tuned, with `why`, and fills as `plain` does, to the bit.
fn fills_untuned_saying(take: &gapless::domain::Take, plain: &str, tuned: &str, why: &str) {
    let build = |name: &str| MethodSpec::parse(name).unwrap().build(&Default::default()).unwrap();
    let gaps = gapless::fill::select_gaps(take, &Default::default());
    assert!(!gaps.is_empty());
    let plain = gapless::fill::fill_quiet(build(plain).as_ref(), take, &gaps).unwrap();
    let tuned = gapless::fill::fill_quiet(build(tuned).as_ref(), take, &gaps).unwrap();
    assert!(tuned.notes.iter().any(|n| n.contains("not fine-tuned") && n.contains(why)), "{:?}", tuned.notes);
    assert_eq!(plain.fills.len(), tuned.fills.len());
    for (a, b) in plain.fills.iter().zip(&tuned.fills) {
        assert_eq!((a.gap, &a.positions), (b.gap, &b.positions));
    }
}

/// Each method name fails to build, with an error that says the text given.
fn refused(cases: &[(&str, &str)]) {
    for (name, says) in cases {
        let e = MethodSpec::parse(name).unwrap().build(&Default::default()).err().map(|e| e.to_string());
        assert!(e.as_deref().is_some_and(|e| e.contains(says)), "{name}: {e:?}");
    }
}

/// `tune` asked for where it cannot act is an error, not a silent untuned fill.
#[test]
fn tune_where_it_cannot_act_is_refused() {
    refused(&[
        ("auto:tune+nolearned", "no learned candidate"),
        ("auto:tune+mean", "mean"),
        ("auto:notune+tunesteps=5", "give one"),
        ("auto:tunesteps=0", "tunesteps=0"),
        ("auto:tunelr=0", "tunelr=0"),
    ]);
}

/// A take shorter than one window (here 200 frames at 120 Hz: 50 at the
/// network's 30 Hz) cannot be fine-tuned: `auto:tune` says why and fills as
/// untuned `auto` (with the same mirror-averaged probes) does.
#[test]
fn tune_on_a_take_too_short_for_a_window_says_so_and_fills_untuned() {
    let mut take = read_take(&gapless::samples::cmu_amc(), &ReadOptions::default()).unwrap();
    gapless::eval::truncate(&mut take, 200);
    gapless::domain::corrupt::corrupt(&mut take, "occlusion:10".parse().unwrap(), 4);
    fills_untuned_saying(
        &take,
        "auto:rounds=1+mirrorprobes+nolearnedseeds",
        "auto:rounds=1+tunesteps=5",
        "fewer than one",
    );
}

/// `method`'s fill of `sample` (a bundled take) with an occlusion:10 mask (seed 3).
fn occluded_and_filled(sample: std::path::PathBuf, method: &str) -> gapless::fill::FillResult {
    let mut take = read_take(&sample, &ReadOptions::default()).unwrap();
    gapless::domain::corrupt::corrupt(&mut take, "occlusion:10".parse().unwrap(), 3);
    let gaps = gapless::fill::select_gaps(&take, &Default::default());
    let fill = MethodSpec::parse(method).unwrap().build(&Default::default()).unwrap();
    gapless::fill::fill_quiet(fill.as_ref(), &take, &gaps).unwrap()
}

/// `auto` (`learnedseeds`, its default) probes its seeded-PCA candidate on a skeleton take of
/// the shipped weights' layout (the bundled CMU walk) and may choose it; on a
/// marker take, whose bones are not known, it says why it is not a
/// candidate there and fills as `auto` does, to the bit.
#[test]
fn learned_seeds_is_a_candidate_where_the_bones_are_known_and_says_why_not_elsewhere() {
    // (the default since docs/auto_learned_seeds_notes.md)
    let seeded = occluded_and_filled(gapless::samples::cmu_amc(), "auto:rounds=1");
    let without = occluded_and_filled(gapless::samples::cmu_amc(), "auto:rounds=1+nolearnedseeds");
    assert!(without.choices.iter().all(|c| c.candidates.iter().all(|x| !x.0.starts_with("pca-seeded("))));
    let name = "pca-seeded(rgn-tpr-plus)+bones";
    let long = seeded.choices.iter().filter(|c| c.gap.len > 16 && c.expected_error_cm.is_some());
    assert!(long.clone().count() > 0, "{:?}", seeded.choices);
    for c in long {
        assert!(c.candidates.iter().any(|x| x.0 == name && x.1.is_finite()), "{c:?}");
    }

    let plain = occluded_and_filled(gapless::samples::c3d(), "auto:rounds=1+nolearnedseeds");
    let seeded = occluded_and_filled(gapless::samples::c3d(), "auto:rounds=1");
    let why = format!("{name} is not a candidate here: the take's bones are not known");
    assert!(seeded.notes.iter().any(|n| n.contains(&why)), "{:?}", seeded.notes);
    assert_eq!(plain.fills, seeded.fills);
}

/// With `protectseeds` and a margin no candidate can beat, every probed gap longer than
/// `short` on a skeleton take goes to the learned-seeds candidate; on a marker take (no such
/// candidate) the default is protected as without it, to the bit.
#[test]
fn protectseeds_keeps_the_learned_seeds_candidate_on_long_gaps() {
    let protected = occluded_and_filled(gapless::samples::cmu_amc(), "auto:rounds=1+margin=1000+protectseeds");
    let long: Vec<_> = protected.choices.iter().filter(|c| c.gap.len > 16 && c.expected_error_cm.is_some()).collect();
    assert!(!long.is_empty(), "{:?}", protected.choices);
    assert!(long.iter().all(|c| c.method == "pca-seeded(rgn-tpr-plus)+bones"), "{long:?}");
    let plain = occluded_and_filled(gapless::samples::c3d(), "auto:rounds=1+margin=1000");
    let marker = occluded_and_filled(gapless::samples::c3d(), "auto:rounds=1+margin=1000+protectseeds");
    assert_eq!(plain.fills, marker.fills);
    let unprotected = occluded_and_filled(gapless::samples::cmu_amc(), "auto:rounds=1+margin=1000");
    assert!(unprotected.choices.iter().any(|c| c.gap.len > 16 && c.method != "pca-seeded(rgn-tpr-plus)+bones"));
    refused(&[
        ("auto:protectseeds+nolearnedseeds", "no learned-seeds candidate"),
        ("auto:protectseeds+lengthdefault", "give one"),
        ("auto:protectseeds+placed", "give one"),
    ]);
}

/// `learnedseeds` asked for where it cannot act, or with a share out of range, is an error.
#[test]
fn learned_seeds_where_it_cannot_act_is_refused() {
    refused(&[
        ("auto:learnedseeds+nolearned", "no learned candidate"),
        ("auto:nolearnedseeds+seedshare=0", "give one"),
        ("auto:seedshare=1.5", "from 0 to 1"),
        ("auto:seedshare=0+tune", "give one"),
    ]);
}

/// `auto:markerseeds` probes its candidate, seeded PCA seeded by the learned
/// path, on a marker take with a template (the bundled walk); on a skeleton
/// take its bone-projected twin applies instead, and it says so.
#[test]
fn marker_seeds_is_a_candidate_on_marker_takes_and_says_why_not_on_skeletons() {
    let seeded = occluded_and_filled(gapless::samples::c3d(), "auto:rounds=1+markerseeds");
    let probed: Vec<_> = seeded
        .choices
        .iter()
        .filter_map(|c| c.candidates.iter().find(|x| x.0 == "pca-seeded(rgn-tpr-plus)").map(|x| x.1))
        .collect();
    assert!(!probed.is_empty() && probed.iter().all(|e| e.is_finite()), "{:?}", seeded.choices);

    let seeded = occluded_and_filled(gapless::samples::cmu_amc(), "auto:rounds=1+markerseeds");
    let why = "pca-seeded(rgn-tpr-plus) is not a candidate here: the take's bones are known";
    assert!(seeded.notes.iter().any(|n| n.contains(why)), "{:?}", seeded.notes);
    refused(&[
        ("auto:markerseeds+nolearned", "markerseeds needs"),
        ("auto:markerseeds+nomarkers", "markerseeds needs"),
    ]);
}
