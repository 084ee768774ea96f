//! RGN-TPR: the part partition, gradients reaching every parameter, the
//! training command on real (bundled) data, and the fill's error paths.

mod common;

use candle_core::{DType, Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use gapless::io::{ReadOptions, read_take};
use gapless::model::rgn_tpr::{self, Config, RgnTpr};
use gapless::model::{fill::RgnTprFill, parts};

fn cmu_layout() -> (Vec<String>, Vec<Option<usize>>, rgn_tpr::PartLayout) {
    let t = read_take(&gapless::samples::cmu_amc(), &ReadOptions::default()).unwrap();
    let names: Vec<String> = t.tracks.iter().map(|t| t.name.clone()).collect();
    let parents = t.skeleton.as_ref().unwrap().track_parents();
    let layout = parts::derive(&names, &parents).unwrap();
    (names, parents, layout)
}

#[test]
fn cmu_parts_are_spine_arms_and_legs() {
    let (names, _, layout) = cmu_layout();
    let part = |k: usize| -> Vec<&str> { layout.parts[k].iter().flatten().map(|&j| names[j].as_str()).collect() };
    assert_eq!(part(0), ["root", "lowerback", "upperback", "thorax", "lowerneck", "upperneck", "head"]);
    assert_eq!(part(1), ["lclavicle", "lhumerus", "lradius", "lwrist", "lhand", "lthumb", "lfingers"]);
    assert_eq!(part(2), ["rclavicle", "rhumerus", "rradius", "rwrist", "rhand", "rthumb", "rfingers"]);
    assert_eq!(part(3), ["lhipjoint", "lfemur", "ltibia", "lfoot", "ltoes"]);
    assert_eq!(part(4), ["rhipjoint", "rfemur", "rtibia", "rfoot", "rtoes"]);
    assert_eq!(layout.parts[0].len(), 7, "padded to 7 slots");
    let mirror = parts::mirror_map(&layout, names.len());
    assert_eq!(names[mirror[names.iter().position(|n| n == "lwrist").unwrap()]], "rwrist");
}

#[test]
fn every_parameter_receives_a_gradient() {
    let (names, parents, layout) = cmu_layout();
    let cfg = Config::tiny(names.len(), layout.parts[0].len());
    let dev = Device::Cpu;
    let varmap = VarMap::new();
    let model = RgnTpr::load(VarBuilder::from_varmap(&varmap, DType::F32, &dev), &cfg, &layout).unwrap();
    let (b, t, j) = (2, cfg.window, cfg.joints);
    let truth = Tensor::randn(0f32, 0.3, (b, t, j, 3), &dev).unwrap();
    let m = Tensor::rand(0f32, 1.0, (b, t, j), &dev).unwrap().ge(0.3).unwrap().to_dtype(DType::F32).unwrap();
    let x = truth.broadcast_mul(&m.unsqueeze(3).unwrap()).unwrap();
    let rec = model.reconstruct(&x, &m).unwrap();
    let bones: Vec<(usize, usize)> = parents.iter().enumerate().filter_map(|(c, p)| p.map(|p| (c, p))).collect();
    let (loss, _, _) = rgn_tpr::loss(&rec, &truth, &m, &bones, 1.0).unwrap();
    let grads = loss.backward().unwrap();
    let data = varmap.data().lock().unwrap();
    assert!(data.len() > 20);
    for (name, var) in data.iter() {
        let g = grads.get(var.as_tensor()).unwrap_or_else(|| panic!("{name} has no gradient"));
        let norm = g.sqr().unwrap().sum_all().unwrap().to_scalar::<f32>().unwrap();
        assert!(norm > 0.0, "{name} has a zero gradient");
    }
}

/// A data folder shaped like ../shared/data from the bundled CMU take.
fn bundled_data() -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    let cmu = d.path().join("cmu/02");
    std::fs::create_dir_all(&cmu).unwrap();
    std::fs::copy(gapless::samples::dir().join("02.asf"), cmu.join("02.asf")).unwrap();
    for i in 1..=5 {
        std::fs::copy(gapless::samples::cmu_amc(), cmu.join(format!("02_0{i}.amc"))).unwrap();
    }
    d
}

/// `gapless train --data DATA --out OUT ARGS…`
fn train_cli(data: &std::path::Path, out: &std::path::Path, args: &[&str]) -> std::process::Output {
    common::gapless().arg("train").arg("--data").arg(data).arg("--out").arg(out).args(args).output().unwrap()
}

/// `gapless train` into DATA/NAME with ARGS, which must succeed; the folder.
fn trained(data: &std::path::Path, name: &str, args: &[&str]) -> std::path::PathBuf {
    let out = data.join(name);
    let o = train_cli(data, &out, args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out
}

#[test]
fn tiny_training_learns_and_its_weights_fill_gaps() {
    let data = bundled_data();
    let out = trained(data.path(), "model", &["--tiny", "--steps", "250", "--batch", "8", "--seed", "3"]);
    let log = std::fs::read_to_string(out.join("train_log.csv")).unwrap();
    let losses: Vec<f64> = log.lines().skip(1).map(|l| l.split(',').nth(2).unwrap().parse().unwrap()).collect();
    assert!(losses.len() >= 4);
    assert!(losses.last().unwrap() < &(losses[0] * 0.7), "training loss falls: {losses:?}");
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["held_out_takes"].as_array().unwrap().len(), 1);
    assert_eq!(manifest["steps"], 250);
    // resume continues from the checkpoint
    let o = train_cli(data.path(), &out, &["--tiny", "--steps", "300", "--batch", "8", "--resume"]);
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("resuming from step 250"));
    // the trained model fills a corrupted take
    fills_a_corrupted_take(&out);
    // one seed, one network: the initial weights come from the seed too, so a run can be repeated
    let weights = |name: &str, seed: &str| {
        let dir = trained(data.path(), name, &["--tiny", "--steps", "20", "--batch", "4", "--seed", seed]);
        std::fs::read(dir.join("rgn_tpr.safetensors")).unwrap()
    };
    let first = weights("again_a", "5");
    assert!(first == weights("again_b", "5"), "two trainings with one seed give the same weights");
    assert!(first != weights("again_c", "6"), "another seed, other weights");
}

/// `--masks long|sparse` changes which masks the windows are trained on
/// (docs/lopo_masks_notes.md): the manifest says which (a mixture run's says
/// nothing, as before), the same seed gives other weights, and a kind that
/// is not one is refused.
#[test]
fn the_training_masks_are_chosen_and_recorded() {
    let data = bundled_data();
    let run = |name: &str, masks: Option<&str>| {
        let mut args = vec!["--tiny", "--steps", "20", "--batch", "4", "--seed", "5"];
        if let Some(m) = masks {
            args.extend(["--masks", m]);
        }
        let dir = trained(data.path(), name, &args);
        let manifest: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
        (manifest["masks"].clone(), std::fs::read(dir.join("rgn_tpr.safetensors")).unwrap())
    };
    let (mixture, w_mixture) = run("mixture", None);
    let (long, w_long) = run("long", Some("long"));
    let (sparse, w_sparse) = run("sparse", Some("sparse"));
    assert!(mixture.is_null(), "{mixture}");
    assert_eq!((long.as_str(), sparse.as_str()), (Some("long"), Some("sparse")));
    assert!(w_long != w_mixture && w_sparse != w_mixture && w_long != w_sparse);
    let o = train_cli(data.path(), &data.path().join("bad"), &["--tiny", "--steps", "5", "--masks", "none"]);
    assert!(!o.status.success() && !data.path().join("bad").exists());
}

/// The default mixture of training masks draws what it drew before
/// `--masks` existed, so the recipes in the README train as they did: the
/// entries each of 12 masks removes, from seed 1 (counted on 2026-12-25 with
/// the code of f886294, before `--masks`, and the same after it).
#[test]
fn the_default_mask_mixture_draws_as_it_did() {
    use rand::SeedableRng;
    let mut rng = rand::rngs::StdRng::seed_from_u64(1);
    let removed: Vec<usize> = (0..12)
        .map(|_| {
            use gapless::model::data::{Masks, draw_mask};
            draw_mask(&mut rng, 64, 31, &[], Masks::Mixture).iter().filter(|v| **v == 0.0).count()
        })
        .collect();
    assert_eq!(removed, MIXTURE_REMOVED, "the mixture's draw changed");
}
const MIXTURE_REMOVED: [usize; 12] = [515, 524, 500, 603, 75, 75, 502, 594, 50, 493, 539, 473];

/// The network in `dir` fills every gap of the bundled CMU take under
/// continuous:500, each sample finite and within a metre of the truth.
fn fills_a_corrupted_take(dir: &std::path::Path) {
    let fill = RgnTprFill::load(dir).unwrap();
    let mut take = read_take(&gapless::samples::cmu_amc(), &ReadOptions::default()).unwrap();
    let truth = take.clone();
    gapless::domain::corrupt::corrupt(&mut take, "continuous:500".parse().unwrap(), 2);
    let gaps = gapless::fill::select_gaps(&take, &Default::default());
    let res = gapless::fill::fill_quiet(&fill, &take, &gaps).unwrap();
    assert_eq!(res.fills.len(), gaps.len());
    for f in &res.fills {
        for (k, p) in f.positions.iter().enumerate() {
            let d = p.distance(truth.tracks[f.gap.track].positions[f.gap.start + k]);
            assert!(d.is_finite() && d < 1000.0, "fill within a metre of the truth: {d} mm");
        }
    }
}

/// `--width F` trains a network whose widths are F times the configuration's
/// (the capacity ablation, docs/lopo_width_notes.md); its metadata says so,
/// so it loads and fills; a width that is not a positive number is an error
/// and nothing is written.
#[test]
fn a_wider_network_trains_loads_and_fills() {
    let data = bundled_data();
    let out =
        trained(data.path(), "wide", &["--tiny", "--steps", "250", "--batch", "8", "--seed", "3", "--width", "2"]);
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("rgn_tpr.json")).unwrap()).unwrap();
    let tiny = Config::tiny(31, 7);
    assert_eq!(meta["config"]["joint_dim"], 2 * tiny.joint_dim);
    assert_eq!(meta["config"]["part_dim"], 2 * tiny.part_dim);
    assert_eq!(meta["config"]["d_model"], 2 * tiny.d_model);
    assert_eq!(meta["config"]["encoder_layers"], tiny.encoder_layers);
    fills_a_corrupted_take(&out);
    // width 1 is the configuration itself; d stays a multiple of the heads
    assert_eq!(Config::base(31, 7).widened(1.0), Config::base(31, 7));
    assert_eq!(Config::tiny(31, 7).widened(1.0), Config::tiny(31, 7));
    assert_eq!(Config::base(31, 7).widened(1.5).d_model, 144);
    assert_eq!(Config::base(31, 7).widened(0.3).d_model % 4, 0);
    for bad in ["0", "-1", "NaN"] {
        let arg = format!("--width={bad}");
        let o = train_cli(data.path(), &data.path().join("bad"), &["--tiny", "--steps", "5", &arg]);
        assert!(!o.status.success(), "--width {bad}");
        assert!(String::from_utf8_lossy(&o.stderr).contains("must be a positive number"), "--width {bad}");
        assert!(!data.path().join("bad").exists());
    }
}

/// `--also-hold-out` leaves a person out of training besides the subjects
/// split's own held-out people, and says so in the manifest; a person with
/// no takes is an error, not a silent no-op.
#[test]
fn another_person_can_be_held_out_of_training() {
    let d = tempfile::tempdir().unwrap();
    for person in ["cmu/01", "cmu/02", "hdm05/bd"] {
        let dir = d.path().join(person);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::copy(gapless::samples::dir().join("02.asf"), dir.join("02.asf")).unwrap();
        for i in 1..=5 {
            std::fs::copy(gapless::samples::cmu_amc(), dir.join(format!("02_0{i}.amc"))).unwrap();
        }
    }
    let out = d.path().join("model");
    let args = ["--tiny", "--steps", "5", "--batch", "4", "--split", "subjects", "--also-hold-out", "cmu/01"];
    let o = train_cli(d.path(), &out, &args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    let trained: Vec<&str> = manifest["train_takes"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
    assert_eq!(trained.len(), 4, "{trained:?}");
    assert!(trained.iter().all(|t| t.starts_with("hdm05/bd")), "{trained:?}");
    assert_eq!(manifest["also_held_out"], serde_json::json!(["cmu/01"]));
    let o = train_cli(
        d.path(),
        &d.path().join("m2"),
        &["--tiny", "--steps", "5", "--split", "subjects", "--also-hold-out", "cmu/99"],
    );
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("no takes of cmu/99"));
    assert!(!d.path().join("m2").join("rgn_tpr.safetensors").exists());
}

#[test]
fn a_take_the_weights_do_not_fit_says_so() {
    let data = bundled_data();
    let out = data.path().join("model");
    let o = train_cli(data.path(), &out, &["--tiny", "--steps", "5"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let fill = RgnTprFill::load(&out).unwrap();
    let c3d = read_take(&gapless::samples::c3d(), &ReadOptions::default()).unwrap();
    let e = fill.joint_map(&c3d).unwrap_err();
    assert!(e.file.is_none() && e.msg.contains("--adapt"), "{e}");
    // missing and corrupt weights are clear errors naming the file
    let e = RgnTprFill::load(&data.path().join("nowhere")).err().unwrap();
    assert_eq!(e.file.as_deref(), Some(data.path().join("nowhere").join("rgn_tpr.json").as_path()));
    assert!(e.to_string().contains("gapless train"), "{e}");
    std::fs::write(out.join("rgn_tpr.safetensors"), b"garbage").unwrap();
    let e = RgnTprFill::load(&out).err().unwrap();
    assert_eq!(e.file.as_deref(), Some(out.join("rgn_tpr.safetensors").as_path()));
    assert!(e.to_string().contains("cannot load weights"), "{e}");
}

#[test]
fn the_interpolated_input_network_can_fit_a_fixed_batch_better_than_interpolation() {
    use candle_nn::Optimizer;
    use gapless::model::data;
    use rand::SeedableRng;
    let (names, parents, layout) = cmu_layout();
    let mut cfg = Config::tiny(names.len(), layout.parts[0].len());
    cfg.variant = rgn_tpr::Variant::Plus;
    cfg.interpolated_input = Some(true); // ablation change (2), as adapt-to-take uses it
    cfg.d_model = 32;
    let take = read_take(&gapless::samples::cmu_amc(), &ReadOptions::default()).unwrap();
    let clip = data::clip_from_take(&take, 0);
    let mirror = parts::mirror_map(&layout, names.len());
    let mut rng = rand::rngs::StdRng::seed_from_u64(4);
    let (mut xs, mut ms, mut ts) = (vec![], vec![], vec![]);
    let b = 4;
    for i in 0..b {
        let s = data::sample(&mut rng, &clip, i * 15, Some(&mirror), &[], false, None, data::Masks::Mixture, &cfg);
        xs.extend(s.x);
        ms.extend(s.m);
        ts.extend(s.truth);
    }
    let dev = Device::Cpu;
    let (t, j) = (cfg.window, cfg.joints);
    let x = Tensor::from_vec(xs, (b, t, j, 3), &dev).unwrap();
    let m = Tensor::from_vec(ms, (b, t, j), &dev).unwrap();
    let truth = Tensor::from_vec(ts, (b, t, j, 3), &dev).unwrap();
    let varmap = VarMap::new();
    let model = RgnTpr::load(VarBuilder::from_varmap(&varmap, DType::F32, &dev), &cfg, &layout).unwrap();
    let bones: Vec<(usize, usize)> = parents.iter().enumerate().filter_map(|(c, p)| p.map(|p| (c, p))).collect();
    let mut opt =
        candle_nn::AdamW::new(varmap.all_vars(), candle_nn::ParamsAdamW { lr: 3e-3, ..Default::default() }).unwrap();
    let loss_now = |model: &RgnTpr| {
        let rec = model.reconstruct(&x, &m).unwrap();
        rgn_tpr::loss(&rec, &truth, &m, &bones, 1.0).unwrap().1.to_scalar::<f32>().unwrap()
    };
    let first = loss_now(&model);
    for _ in 0..300 {
        let rec = model.reconstruct(&x, &m).unwrap();
        let (l, _, _) = rgn_tpr::loss(&rec, &truth, &m, &bones, 1.0).unwrap();
        opt.backward_step(&l).unwrap();
    }
    let last = loss_now(&model);
    println!("reconstruction loss: interpolation {first:.6}, after fitting {last:.6}");
    assert!(last < 0.5 * first, "interpolation {first}, fitted {last}");
}

#[test]
fn adapt_to_take_fits_a_marker_set_the_weights_do_not_cover() {
    use gapless::model::adapt::{AdaptFill, Budget};
    let truth = read_take(&gapless::samples::c3d(), &ReadOptions::default()).unwrap();
    let mut take = truth.clone();
    let removed = gapless::domain::corrupt::corrupt(&mut take, "occlusion:5".parse().unwrap(), 3);
    let adapt = AdaptFill { budget: Budget::Seconds(4.0), ..Default::default() };
    // markers: parts from L/R prefixes and heights
    let s_adapt = gapless::eval::score(&adapt, &take, &truth, &removed).unwrap();
    let s_lin = gapless::eval::score(&gapless::fill::interp::Linear, &take, &truth, &removed).unwrap();
    let s_pca = gapless::eval::score(&gapless::fill::pca::Pca::seeded(), &take, &truth, &removed).unwrap();
    let (a, l, p) = (s_adapt.rmse_cm(), s_lin.rmse_cm(), s_pca.rmse_cm());
    println!("adapt {a:.3} cm, linear {l:.3} cm, seeded PCA {p:.3} cm");
    assert!(a.is_finite());
    // a few seconds of fine-tuning are not enough on their own; the seeded-PCA
    // weight chosen on the take's own hidden samples keeps the fill near the
    // better classical one (before it: 8.2 cm here, worse than linear)
    assert!(a < l, "adapted fill {a:.3} cm is better than linear {l:.3} cm");
    assert!(a < 1.5 * p, "adapted fill {a:.3} cm is near seeded PCA's {p:.3} cm");
    // `strict`: half a second of fine-tuning leaves the network far behind seeded
    // PCA on the samples it hid, so PCA carries every long gap whole
    let strict = AdaptFill { budget: Budget::Seconds(0.5), strict: true, ..Default::default() };
    let gaps = gapless::fill::select_gaps(&take, &Default::default());
    let by_strict = gapless::fill::fill_quiet(&strict, &take, &gaps).unwrap();
    let long: Vec<_> = gaps.iter().copied().filter(|g| g.len > 3).collect();
    assert!(long.len() > 5);
    let by_pca = gapless::fill::fill_quiet(&gapless::fill::pca::Pca::seeded(), &take, &long).unwrap();
    for g in &long {
        let [s, p] = [&by_strict, &by_pca].map(|r| &r.fills.iter().find(|f| f.gap == *g).unwrap().positions);
        let off = s.iter().zip(p).map(|(a, b)| a.distance(*b)).fold(0.0, f64::max);
        assert!(off < 1e-6, "a {}-frame gap is {off} mm from seeded PCA's fill", g.len);
    }
    // `steps=N`: bounded by steps, not time, it fills every gap
    let stepped = AdaptFill { budget: Budget::Steps(15), ..Default::default() };
    let filled = gapless::fill::fill_quiet(&stepped, &take, &gaps).unwrap();
    assert_eq!(filled.fills.len(), gaps.len());
    assert!(filled.notes.iter().any(|n| n.contains("15 steps (seed 1)")), "{:?}", filled.notes);
    // the same network in every run: the fresh network's weights come from the seed. The
    // network's own fill (no seeded-PCA share) shows it, the same to the bit.
    let network_fill = |fine_tune: AdaptFill| {
        let cancel = std::sync::atomic::AtomicBool::new(false);
        let progress = gapless::fill::Progress { report: &|_| {}, cancel: &cancel };
        let adapted = fine_tune.adapt(&take, &progress).unwrap();
        let mut net = adapted.fill;
        net.meta.fill.pca_weight = 0.0;
        let out = gapless::fill::fill_quiet(&net, &take, &long).unwrap();
        (adapted.steps, out.fills.iter().flat_map(|f| f.positions.clone()).collect::<Vec<_>>())
    };
    let seeded = |seed| network_fill(AdaptFill { budget: Budget::Steps(15), seed, ..Default::default() });
    let (steps, first) = seeded(1);
    assert_eq!(steps, 15);
    assert!(!first.is_empty());
    assert_eq!(first, seeded(1).1, "two runs with one seed fill alike");
    assert_ne!(first, seeded(2).1, "another seed, another network");
    // a time-bounded fine-tune says how many steps it ran, and `steps=N` with that number
    // repeats its network
    let note = by_strict.notes.iter().find(|n| n.contains("in place of the time budget repeats")).expect("a note");
    assert!(note.contains("steps in 0.5 s (seed 1)"), "{note}");
    let (ran, timed) = network_fill(AdaptFill { budget: Budget::Seconds(0.5), ..Default::default() });
    assert!(ran > 0);
    assert_eq!(
        network_fill(AdaptFill { budget: Budget::Steps(ran), ..Default::default() }).1,
        timed,
        "{ran} steps repeat it"
    );
    // a marker set whose labels repeat (C3D files can hold the same set more
    // than once): every track is the network's, none is left unfilled
    let mut twice = truth.clone();
    let copies: Vec<_> = twice.tracks.clone();
    twice.tracks.extend(copies);
    let mut holed = twice.clone();
    let removed = gapless::domain::corrupt::corrupt(&mut holed, "occlusion:5".parse().unwrap(), 4);
    let quick = AdaptFill { budget: Budget::Seconds(2.0), ..Default::default() };
    let s_twice = gapless::eval::score(&quick, &holed, &twice, &removed).unwrap();
    assert_eq!(s_twice.unfilled, 0, "repeated labels leave no gap unfilled");
    // too short a take for one window is a clear error
    let mut short = truth.clone();
    gapless::eval::truncate(&mut short, 100);
    let gaps = gapless::fill::select_gaps(&short, &Default::default());
    let e = gapless::fill::fill_quiet(&adapt, &short, &gaps).unwrap_err();
    assert!(e.to_string().contains("fewer than one"), "{e}");
}

#[test]
fn windows_are_centred_on_the_root_trajectory_interpolated_where_the_root_is_missing() {
    use gapless::model::data;
    use gapless::model::rgn_tpr::Normalisation;
    // 2 joints, 5 frames: the root walks along x, joint 1 sits 1 m above it
    let (t, j) = (5, 2);
    let x: Vec<[f32; 3]> = (0..t).flat_map(|f| [[f as f32, 0.0, 0.0], [f as f32, 1.0, 0.0]]).collect();
    let mut m = vec![1f32; t * j];
    // the root is missing on frames 1..=3 and its samples there are garbage
    let mut xg = x.clone();
    for f in 1..=3 {
        m[f * j] = 0.0;
        xg[f * j] = [99.0, 99.0, 99.0];
    }
    let r = data::reference(&xg, &m, t, j, Normalisation::RootTrajectory);
    for (f, p) in r.iter().enumerate() {
        assert!((p[0] - f as f32).abs() < 1e-6 && p[1].abs() < 1e-6, "frame {f}: {p:?}");
    }
    // missing root at the window's start: held at its first observed sample
    m[0] = 0.0;
    let r = data::reference(&xg, &m, t, j, Normalisation::RootTrajectory);
    assert_eq!(r[0], [4.0, 0.0, 0.0]);
    // no root at all in the window: the mean of the observed samples
    m[4 * j] = 0.0;
    let r = data::reference(&xg, &m, t, j, Normalisation::RootTrajectory);
    assert_eq!(r[2], [2.0, 1.0, 0.0]);
    // the first shipped weights' normalisation: one point per window
    let r = data::reference(&x, &vec![1.0; t * j], t, j, Normalisation::WindowMean);
    assert!(r.iter().all(|p| *p == [2.0, 0.5, 0.0]));
}

#[test]
fn the_fast_gelu_matches_candles_erf_gelu_and_its_gradient() {
    use candle_core::Var;
    let xs: Vec<f32> = (-4000..=4000).map(|i| i as f32 * 0.0025).chain([-30.0, -90.0, 30.0, 90.0]).collect();
    let x = Var::from_vec(xs.clone(), xs.len(), &Device::Cpu).unwrap();
    let ours = gapless::model::ops::gelu(x.as_tensor()).unwrap();
    let theirs = x.as_tensor().gelu_erf().unwrap();
    let (a, b): (Vec<f32>, Vec<f32>) = (ours.to_vec1().unwrap(), theirs.to_vec1().unwrap());
    for ((v, p), q) in xs.iter().zip(&a).zip(&b) {
        assert!((p - q).abs() <= 1e-6 * (1.0 + v.abs()), "gelu({v}) = {p}, candle {q}");
    }
    let ga = ours.sum_all().unwrap().backward().unwrap();
    let gb = theirs.sum_all().unwrap().backward().unwrap();
    let (da, db): (Vec<f32>, Vec<f32>) =
        (ga.get(&x).unwrap().to_vec1().unwrap(), gb.get(&x).unwrap().to_vec1().unwrap());
    for ((v, p), q) in xs.iter().zip(&da).zip(&db) {
        assert!((p - q).abs() <= 1e-6, "gelu'({v}) = {p}, candle {q}");
    }
}

#[test]
fn the_residual_add_is_candles_sum_to_the_bit_with_its_gradients() {
    use candle_core::Var;
    // rows of 96 (the model width) and 13 (not a multiple of the kernels' lanes)
    for shape in [(3, 7, 96), (2, 5, 13)] {
        let a = Var::from_tensor(&Tensor::randn(0f32, 3.0, shape, &Device::Cpu).unwrap()).unwrap();
        let b = Var::from_tensor(&Tensor::randn(0f32, 0.01, shape, &Device::Cpu).unwrap()).unwrap();
        let w = Tensor::randn(0f32, 1.0, shape, &Device::Cpu).unwrap();
        let ours = gapless::model::ops::residual_add(a.as_tensor(), b.as_tensor()).unwrap();
        let theirs = (a.as_tensor() + b.as_tensor()).unwrap();
        let bits = |t: &Tensor| {
            t.flatten_all().unwrap().to_vec1::<f32>().unwrap().iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        };
        assert_eq!(bits(&ours), bits(&theirs), "{shape:?}: the sums");
        let ga = ours.mul(&w).unwrap().sum_all().unwrap().backward().unwrap();
        let gb = theirs.mul(&w).unwrap().sum_all().unwrap().backward().unwrap();
        for v in [&a, &b] {
            assert_eq!(bits(ga.get(v).unwrap()), bits(gb.get(v).unwrap()), "{shape:?}: a gradient");
        }
    }
    let (x, y) = (
        Tensor::zeros((2, 3), DType::F32, &Device::Cpu).unwrap(),
        Tensor::zeros((3, 2), DType::F32, &Device::Cpu).unwrap(),
    );
    assert!(gapless::model::ops::residual_add(&x, &y).is_err(), "shapes that differ are an error, as with candle's +");
}

#[test]
fn the_shipped_networks_fill_the_bundled_cmu_take() {
    use gapless::fill::{FillMethod, fill_quiet};
    use gapless::methods::by_name as method_by_name;
    let truth = read_take(&gapless::samples::cmu_amc(), &ReadOptions::default()).unwrap();
    let mut take = truth.clone();
    let gaps = gapless::domain::corrupt::corrupt(&mut take, "continuous:500".parse().unwrap(), 2);
    let interior: Vec<_> = gaps.iter().copied().filter(|g| g.is_interior(take.frames())).collect();
    assert!(!interior.is_empty());
    let rmse = |m: &dyn FillMethod| -> f64 {
        let r = fill_quiet(m, &take, &interior).unwrap();
        assert_eq!(r.fills.len(), interior.len(), "{}: every gap filled", m.name());
        let (mut s, mut n) = (0.0, 0.0);
        for f in &r.fills {
            for (k, p) in f.positions.iter().enumerate() {
                assert!(p.is_finite(), "{}: finite", m.name());
                s += (*p - truth.tracks[f.gap.track].positions[f.gap.start + k]).length_squared();
                n += 1.0;
            }
        }
        (s / n).sqrt() / 10.0
    };
    let linear = rmse(method_by_name("linear").unwrap().as_ref());
    for name in ["rgn-tpr", "rgn-tpr-plus"] {
        let m = method_by_name(name).unwrap();
        let e = rmse(m.as_ref());
        // the shipped weights fit this code (layout, normalisation, output scale): a
        // mismatch lands metres off, while either network is within a few times linear
        assert!(e < 3.0 * linear + 2.0, "{name}: {e:.2} cm vs linear {linear:.2} cm");
    }
}

#[test]
fn dense_computes_what_candles_linear_computes_on_3d_input() {
    use candle_core::Module;
    let vm = VarMap::new();
    let vb = VarBuilder::from_varmap(&vm, DType::F32, &Device::Cpu);
    let lin = candle_nn::linear(8, 5, vb.pp("l")).unwrap();
    let dense = rgn_tpr::Dense::new(lin.clone());
    let x = Tensor::randn(0f32, 1.0, (3, 7, 8), &Device::Cpu).unwrap();
    let (a, b) = (lin.forward(&x).unwrap(), dense.forward(&x).unwrap());
    assert_eq!(b.dims(), &[3, 7, 5]);
    let d: f32 = (&a - b).unwrap().abs().unwrap().max_all().unwrap().to_scalar().unwrap();
    assert!(d < 1e-5, "{d}");
    // GELU inside the product's pass where nothing needs a gradient (plain
    // weights, as a fill loads them), and its own op where the weights are variables
    let plain = rgn_tpr::Dense::new(candle_nn::Linear::new(lin.weight().detach(), lin.bias().map(|b| b.detach())));
    let fused = plain.forward_gelu(&x).unwrap();
    let tracked = dense.forward_gelu(&x).unwrap();
    let reference = a.gelu_erf().unwrap();
    for (y, what) in [(&fused, "fused"), (&tracked, "tracked")] {
        let d: f32 = (y - &reference).unwrap().abs().unwrap().max_all().unwrap().to_scalar().unwrap();
        assert!(d < 1e-5, "{what} GELU differs by {d}");
    }
    assert!(tracked.sum_all().unwrap().backward().is_ok(), "the tracked path has a gradient");
}

#[test]
fn the_layer_norm_and_l2_ops_match_their_composite_forms_and_gradients() {
    use candle_core::{D, Var};
    // rows of 96 (the model width) and of 13 (not a multiple of the kernels' 8 lanes)
    for shape in [(6, 5, 96), (4, 3, 13)] {
        let x = Var::from_tensor(&(Tensor::randn(0f32, 2.0, shape, &Device::Cpu).unwrap() + 0.5).unwrap()).unwrap();
        let w = Tensor::randn(0f32, 1.0, shape, &Device::Cpu).unwrap();
        let close = |a: &Tensor, b: &Tensor, tol: f32, what: &str| {
            let d: f32 = (a - b).unwrap().abs().unwrap().max_all().unwrap().to_scalar().unwrap();
            assert!(d < tol, "{what}: {d}");
        };
        // normalisation: composite (x - mean) / sqrt(var + eps)
        let xt = x.as_tensor();
        let mean = xt.mean_keepdim(D::Minus1).unwrap();
        let xc = xt.broadcast_sub(&mean).unwrap();
        let var = xc.sqr().unwrap().mean_keepdim(D::Minus1).unwrap();
        let composite = xc.broadcast_div(&(var + 1e-5).unwrap().sqrt().unwrap()).unwrap();
        let ours = gapless::model::ops::normalise_last_dim(xt, 1e-5).unwrap();
        close(&ours, &composite, 1e-5, "normalise");
        let ga = ours.mul(&w).unwrap().sum_all().unwrap().backward().unwrap();
        let gb = composite.mul(&w).unwrap().sum_all().unwrap().backward().unwrap();
        close(ga.get(&x).unwrap(), gb.get(&x).unwrap(), 1e-4, "normalise gradient");
        // layer norm with its affine step, gradients for x, weight and bias
        let d = shape.2;
        let lw = Var::from_tensor(&Tensor::randn(1f32, 0.5, d, &Device::Cpu).unwrap()).unwrap();
        let lb = Var::from_tensor(&Tensor::randn(0f32, 0.5, d, &Device::Cpu).unwrap()).unwrap();
        let normalised = gapless::model::ops::normalise_last_dim(xt, 1e-5).unwrap();
        let composite = normalised.broadcast_mul(lw.as_tensor()).unwrap().broadcast_add(lb.as_tensor()).unwrap();
        let ours = gapless::model::ops::layer_norm(xt, lw.as_tensor(), lb.as_tensor(), 1e-5).unwrap();
        close(&ours, &composite, 1e-5, "layer norm");
        let ga = ours.mul(&w).unwrap().sum_all().unwrap().backward().unwrap();
        let gb = composite.mul(&w).unwrap().sum_all().unwrap().backward().unwrap();
        for (v, what) in [(&x, "layer norm gradient (x)"), (&lw, "(weight)"), (&lb, "(bias)")] {
            close(ga.get(v).unwrap(), gb.get(v).unwrap(), 1e-4, what);
        }
        // l2-normalisation (eq 3.5): composite x / sqrt(|x|^2 + eps)
        let composite = xt
            .broadcast_div(&(xt.sqr().unwrap().sum_keepdim(D::Minus1).unwrap() + 1e-6).unwrap().sqrt().unwrap())
            .unwrap();
        let ours = gapless::model::ops::l2_normalise_last_dim(xt, 1e-6).unwrap();
        close(&ours, &composite, 1e-6, "l2-normalise");
        let ga = ours.mul(&w).unwrap().sum_all().unwrap().backward().unwrap();
        let gb = composite.mul(&w).unwrap().sum_all().unwrap().backward().unwrap();
        close(ga.get(&x).unwrap(), gb.get(&x).unwrap(), 1e-5, "l2-normalise gradient");
    }
}

#[test]
fn part_messages_match_the_composite_graph_products_and_their_gradients() {
    use candle_core::Var;
    // 2 parts of 5 slots, 3 rows each, c = 13 (not a multiple of the kernels' 8 lanes)
    let (k, n, p, c) = (2, 3, 5, 13);
    let edges = vec![vec![(0, 1), (1, 2), (2, 3), (3, 4)], vec![(0, 1), (1, 2), (1, 3)]];
    let dev = Device::Cpu;
    let var = |s: f32| Var::from_tensor(&Tensor::randn(0f32, s, (k * n, p, c), &dev).unwrap()).unwrap();
    let (a, b, m) = (var(1.0), var(1.0), var(1.0));
    let w = Tensor::randn(0f32, 1.0, (k * n, p, c), &dev).unwrap();
    let mut adj = vec![0f32; k * p * p];
    for (ki, es) in edges.iter().enumerate() {
        for &(i, j) in es {
            adj[ki * p * p + i * p + j] = 1.0;
            adj[ki * p * p + j * p + i] = 1.0;
        }
    }
    let adj = Tensor::from_vec(adj, (k, 1, p, p), &dev).unwrap();
    let scale = 1.0 / (c as f64).sqrt();
    let e = (a.as_tensor().matmul(&b.as_tensor().t().unwrap()).unwrap() * scale).unwrap().relu().unwrap();
    let e = e.reshape((k, n, p, p)).unwrap().broadcast_mul(&adj).unwrap().reshape((k * n, p, p)).unwrap();
    let composite = e.matmul(m.as_tensor()).unwrap();
    let abm = Tensor::cat(&[a.as_tensor(), b.as_tensor(), m.as_tensor()], 2).unwrap();
    let ours = gapless::model::ops::part_messages(&abm, &edges, scale).unwrap();
    let diff =
        |x: &Tensor, y: &Tensor| -> f32 { (x - y).unwrap().abs().unwrap().max_all().unwrap().to_scalar().unwrap() };
    assert!(diff(&ours, &composite) < 1e-5, "values differ by {}", diff(&ours, &composite));
    let ga = ours.mul(&w).unwrap().sum_all().unwrap().backward().unwrap();
    let gb = composite.mul(&w).unwrap().sum_all().unwrap().backward().unwrap();
    for (v, what) in [(&a, "a"), (&b, "b"), (&m, "m")] {
        let d = diff(ga.get(v).unwrap(), gb.get(v).unwrap());
        assert!(d < 1e-4, "gradient of {what} differs by {d}");
    }
}

#[test]
fn short_gaps_go_to_interpolation_inside_the_learned_fill_and_settings_parse() {
    use gapless::fill::{fill_quiet, interp};
    use gapless::methods::by_name as method_by_name;
    let mut take = read_take(&gapless::samples::cmu_amc(), &ReadOptions::default()).unwrap();
    let gaps = gapless::domain::corrupt::corrupt(&mut take, "random:20".parse().unwrap(), 3);
    let longest = gaps.iter().map(|g| g.len).max().unwrap();
    assert!(longest > 3, "random:20 leaves some gaps longer than 3 frames ({longest})");
    let n = take.frames();
    let interpolated = |g: &gapless::domain::Gap| match g.is_interior(n) {
        true => interp::linear_gap(&take, g),
        false => interp::hold(&take, g).unwrap(),
    };
    // routed at the shipped threshold: every gap is interpolated, none goes to the network
    let m = method_by_name(&format!("rgn-tpr:short={longest}")).unwrap();
    let r = fill_quiet(m.as_ref(), &take, &gaps).unwrap();
    assert_eq!(r.fills.len(), gaps.len());
    assert!(r.fills.iter().all(|f| f.positions == interpolated(&f.gap)));
    // below the longest gap, the longer gaps get the network's estimate instead
    let m = method_by_name("rgn-tpr:short=1").unwrap();
    let r = fill_quiet(m.as_ref(), &take, &gaps).unwrap();
    assert!(r.fills.iter().any(|f| f.gap.len > 1 && f.positions != interpolated(&f.gap)));
    assert!(r.fills.iter().filter(|f| f.gap.len == 1).all(|f| f.positions == interpolated(&f.gap)));
    let e = method_by_name("rgn-tpr:short=x").err().unwrap();
    assert!(e.method == "rgn-tpr:short=x" && e.msg.contains("short=x"), "{e}");
}

#[test]
fn mirror_averaging_makes_the_fill_of_a_mirrored_take_the_mirror_of_the_fill() {
    use gapless::fill::fill_quiet;
    let truth = read_take(&gapless::samples::cmu_amc(), &ReadOptions::default()).unwrap();
    let mut take = truth.clone();
    let gaps = gapless::domain::corrupt::corrupt(&mut take, "continuous:500".parse().unwrap(), 2);
    let mut fill = RgnTprFill::load(&gapless::model::shipped_dir()).unwrap();
    let names = fill.meta.track_names.clone();
    let map = parts::mirror_map(&fill.meta.layout, names.len());
    // the take reflected in the Y–Z plane with left and right swapped
    let idx = |n: &str| take.track_index(n).unwrap();
    let other: Vec<usize> = (0..take.tracks.len())
        .map(|t| {
            let j = names.iter().position(|n| *n == take.tracks[t].name).unwrap();
            idx(&names[map[j]])
        })
        .collect();
    let mut mirrored = take.clone();
    for (t, &o) in other.iter().enumerate() {
        mirrored.tracks[t].valid = take.tracks[o].valid.clone();
        mirrored.tracks[t].positions =
            take.tracks[o].positions.iter().map(|p| glam::DVec3::new(-p.x, p.y, p.z)).collect();
    }
    let mgaps: Vec<_> = gaps.iter().map(|g| gapless::domain::Gap { track: other[g.track], ..*g }).collect();
    let worst = |fill: &RgnTprFill| {
        let a = fill_quiet(fill, &take, &gaps).unwrap();
        let b = fill_quiet(fill, &mirrored, &mgaps).unwrap();
        let mut worst = 0f64;
        for fa in &a.fills {
            let fb =
                b.fills.iter().find(|f| f.gap.track == other[fa.gap.track] && f.gap.start == fa.gap.start).unwrap();
            for (p, q) in fa.positions.iter().zip(&fb.positions) {
                worst = worst.max(p.distance(glam::DVec3::new(-q.x, q.y, q.z)));
            }
        }
        worst
    };
    fill.meta.fill.short_gap = 1;
    fill.meta.fill.mirror_average = false;
    let plain = worst(&fill);
    fill.meta.fill.mirror_average = true;
    let averaged = worst(&fill);
    assert!(averaged < 0.05, "mirror-averaged fills are mirror images to 0.05 mm: {averaged:.4} mm");
    assert!(plain > 10.0 * averaged.max(1e-3), "the network alone is not mirror-symmetric: {plain:.3} mm");
}

/// With `turns=4` the fill of a take turned a quarter round about the
/// vertical is the quarter-turned fill of the take: the four turns it
/// averages are the same four. The network alone is not so.
#[test]
fn averaging_over_turns_makes_the_fill_of_a_turned_take_the_turned_fill() {
    use gapless::fill::fill_quiet;
    let mut take = read_take(&gapless::samples::cmu_amc(), &ReadOptions::default()).unwrap();
    let gaps = gapless::domain::corrupt::corrupt(&mut take, "continuous:500".parse().unwrap(), 2);
    let quarter = |p: glam::DVec3| glam::DVec3::new(p.z, p.y, -p.x);
    let mut turned = take.clone();
    for t in &mut turned.tracks {
        t.positions.iter_mut().for_each(|p| *p = quarter(*p));
    }
    let mut fill = RgnTprFill::load(&gapless::model::shipped_dir()).unwrap();
    fill.meta.fill.short_gap = 1;
    let worst = |fill: &RgnTprFill| {
        let a = fill_quiet(fill, &take, &gaps).unwrap();
        let b = fill_quiet(fill, &turned, &gaps).unwrap();
        assert!(!a.fills.is_empty());
        let mut worst = 0f64;
        for (fa, fb) in a.fills.iter().zip(&b.fills) {
            assert_eq!(fa.gap, fb.gap);
            for (p, q) in fa.positions.iter().zip(&fb.positions) {
                worst = worst.max(quarter(*p).distance(*q));
            }
        }
        worst
    };
    let plain = worst(&fill);
    fill.meta.fill.turns = 4;
    let averaged = worst(&fill);
    assert!(averaged < 0.05, "fills averaged over four turns turn with the take, to 0.05 mm: {averaged:.4} mm");
    assert!(plain > 10.0 * averaged.max(1e-3), "the network alone does not turn with the take: {plain:.3} mm");
}

/// The bundled CMU take with a continuous:500 mask (`seed`), and its gaps
/// longer than the learned fills' interpolated ones, inside the take.
fn long_interior_gaps(seed: u64) -> (gapless::domain::Take, Vec<gapless::domain::Gap>) {
    let mut take = read_take(&gapless::samples::cmu_amc(), &ReadOptions::default()).unwrap();
    let gaps = gapless::domain::corrupt::corrupt(&mut take, "continuous:500".parse().unwrap(), seed);
    let long: Vec<_> = gaps.iter().copied().filter(|g| g.len > 16 && g.is_interior(take.frames())).collect();
    assert!(!long.is_empty());
    (take, long)
}

#[test]
fn the_pca_weight_averages_the_network_with_the_takes_seeded_pca_fill() {
    use gapless::fill::{FillMethod, fill_quiet, pca::Pca};
    use gapless::methods::by_name as method_by_name;
    let (take, long) = long_interior_gaps(5);
    let run = |m: &dyn FillMethod| fill_quiet(m, &take, &long).unwrap().fills;
    let net = run(method_by_name("rgn-tpr:pca=0").unwrap().as_ref());
    let pca = run(&Pca::seeded());
    let all_pca = run(method_by_name("rgn-tpr:pca=1").unwrap().as_ref());
    let half = run(method_by_name("rgn-tpr:pca=0.5").unwrap().as_ref());
    let mut differs = false;
    for (((n, p), a), h) in net.iter().zip(&pca).zip(&all_pca).zip(&half) {
        assert_eq!((n.gap, p.gap, a.gap), (h.gap, h.gap, h.gap));
        for k in 0..h.positions.len() {
            // to the bit: at weight 1 the network is not run for gaps PCA fills
            assert_eq!(a.positions[k], p.positions[k], "weight 1: the PCA fill");
            let mid = (n.positions[k] + p.positions[k]) * 0.5;
            assert!(h.positions[k].distance(mid) < 1e-6, "weight 0.5: the midpoint");
            differs |= n.positions[k].distance(p.positions[k]) > 1.0;
        }
    }
    assert!(differs, "the network and PCA disagree somewhere (mm), so the test can tell them apart");
    let e = method_by_name("rgn-tpr:pca=2").err().unwrap();
    assert!(e.msg.contains("from 0 to 1"), "{e}");
}

/// With `netseeds` the PCA share is seeded PCA whose seeds are the network's
/// own fill of every long gap of the take (short gaps still straight lines),
/// every marker a neighbour; at weight 0.5 without bone projection the fill
/// is the midpoint of the network's and that PCA's, and not of the PCA
/// seeded by straight lines.
#[test]
fn netseeds_seeds_the_pca_share_with_the_networks_own_fill() {
    use gapless::fill::{FillResult, Progress, fill_quiet, pca::Pca};
    use gapless::methods::by_name as method_by_name;
    // several joints missing at once: occlusion
    let mut take = read_take(&gapless::samples::cmu_amc(), &ReadOptions::default()).unwrap();
    gapless::domain::corrupt::corrupt(&mut take, "occlusion:20".parse().unwrap(), 3);
    let every_long: Vec<_> = gapless::domain::find_gaps(&take).into_iter().filter(|g| g.len > 16).collect();
    let long: Vec<_> = every_long.iter().copied().filter(|g| g.is_interior(take.frames())).collect();
    assert!(long.len() > 3, "{every_long:?}");
    let fills = |name: &str, gaps: &[gapless::domain::Gap]| {
        fill_quiet(method_by_name(name).unwrap().as_ref(), &take, gaps).unwrap()
    };
    let seeds = fills("rgn-tpr-plus:pca=0+nobones", &every_long);
    let cancel = std::sync::atomic::AtomicBool::new(false);
    let quiet = Progress { report: &|_| {}, cancel: &cancel };
    let every = Pca { seed_observed: 0.0, ..Pca::seeded() };
    let pca = every.fill_seeded_by(&take, &seeds, &long, &quiet).unwrap();
    let lines = every.fill_seeded_by(&take, &FillResult::default(), &long, &quiet).unwrap();
    let net = fills("rgn-tpr-plus:pca=0+nobones", &long);
    let half = fills("rgn-tpr-plus:pca=0.5+nobones+netseeds", &long);
    let mut moved = 0f64;
    for (((n, p), l), h) in net.fills.iter().zip(&pca.fills).zip(&lines.fills).zip(&half.fills) {
        assert_eq!((n.gap, p.gap, l.gap), (h.gap, h.gap, h.gap));
        for k in 0..h.positions.len() {
            let mid = (n.positions[k] + p.positions[k]) * 0.5;
            assert!(h.positions[k].distance(mid) < 1e-6, "weight 0.5: the midpoint with the network-seeded PCA");
            moved = moved.max(p.positions[k].distance(l.positions[k]));
        }
    }
    assert!(moved > 1.0, "the seeds change the PCA fill (by {moved:.3} mm at most), so the test can tell them apart");
    // without it, the PCA share is seeded PCA as it stands; with no PCA share, or a whole one, it does nothing
    assert_eq!(fills("rgn-tpr-plus:nonetseeds", &long).fills, fills("rgn-tpr-plus", &long).fills);
    assert_ne!(fills("rgn-tpr-plus:netseeds", &long).fills, fills("rgn-tpr-plus", &long).fills);
    for w in ["0", "1"] {
        let without = fills(&format!("rgn-tpr-plus:pca={w}"), &long).fills;
        assert_eq!(fills(&format!("rgn-tpr-plus:pca={w}+netseeds"), &long).fills, without, "pca={w}");
    }
}

/// The windows' batches are shared out over the threads, and their
/// estimates summed in window order: one window per batch (as many batches
/// as windows, on every thread) fills exactly as one batch of them all.
#[test]
fn the_fill_is_the_same_however_its_windows_are_batched_and_shared_out() {
    use gapless::fill::fill_quiet;
    let (take, long) = long_interior_gaps(7);
    let mut net = gapless::model::fill::RgnTprFill::load(&gapless::model::shipped_plus_dir()).unwrap();
    net.batch = 1;
    let one_each = fill_quiet(&net, &take, &long).unwrap().fills;
    net.batch = 100_000;
    let all_in_one = fill_quiet(&net, &take, &long).unwrap().fills;
    assert_eq!(one_each.len(), long.len());
    assert!(one_each == all_in_one, "the same fills, to the bit");
}

/// `with=DIR` averages two networks' estimates before the rest of the fill:
/// without the PCA weight, mirror averaging and bone projection what is left
/// (the blend at the gap's ends, the moving average) is affine in the
/// estimate, so the pair's fill is the mean of the two networks' fills.
#[test]
fn a_second_network_is_averaged_with_the_first() {
    use gapless::fill::fill_quiet;
    use gapless::methods::by_name as method_by_name;
    let (take, long) = long_interior_gaps(3);
    // two networks of one configuration: the plus weights shipped until 2026-12-23 and the marker-layout ones
    let (a, b) = (common::repo().join("assets/ablation/plus_people_30k"), gapless::model::shipped_plus_markers_dir());
    let run = |name: String| fill_quiet(method_by_name(&name).unwrap().as_ref(), &take, &long).unwrap().fills;
    let plain = "pca=0+nomirror+nobones";
    let fa = run(format!("rgn-tpr@{}:{plain}", a.display()));
    let fb = run(format!("rgn-tpr@{}:{plain}", b.display()));
    let pair = run(format!("rgn-tpr@{}:{plain}+with={}", a.display(), b.display()));
    let (mut worst, mut apart) = (0f64, 0f64);
    for ((x, y), p) in fa.iter().zip(&fb).zip(&pair) {
        assert_eq!((x.gap, y.gap), (p.gap, p.gap));
        for k in 0..p.positions.len() {
            worst = worst.max(p.positions[k].distance((x.positions[k] + y.positions[k]) * 0.5));
            apart = apart.max(x.positions[k].distance(y.positions[k]));
        }
    }
    assert!(worst < 0.01, "the pair's fill is the mean of the two fills, to 0.01 mm: {worst:.4} mm");
    assert!(apart > 1.0, "the two networks disagree (by {apart:.3} mm), so the test can tell them apart");
    // another configuration (the paper's network, or the shipped plus network's wider one), or no model
    // there: an error naming the folder's file
    for other in [gapless::model::shipped_dir(), gapless::model::shipped_plus_dir()] {
        let e = method_by_name(&format!("rgn-tpr@{}:with={}", a.display(), other.display())).err().unwrap();
        assert!(e.msg.contains("configuration or layout differs") && e.msg.contains("rgn_tpr.json"), "{e}");
    }
    let e = method_by_name(&format!("rgn-tpr@{}:with=/no/such/model", a.display())).err().unwrap();
    assert!(e.msg.contains("/no/such/model"), "{e}");
}

#[test]
fn the_affine_attention_and_masked_relu_ops_match_candles_forms_and_their_gradients() {
    use candle_core::{D, Var};
    use gapless::model::products::{WeightLayout, affine, attention};
    let dev = Device::Cpu;
    let var = |shape: &[usize]| Var::from_tensor(&Tensor::randn(0f32, 1.0, shape, &dev).unwrap()).unwrap();
    let diff =
        |x: &Tensor, y: &Tensor| -> f32 { (x - y).unwrap().abs().unwrap().max_all().unwrap().to_scalar().unwrap() };
    let check = |ours: &Tensor, composite: &Tensor, vars: &[(&Var, &str)], what: &str| {
        assert!(diff(ours, composite) < 1e-4, "{what}: values differ by {}", diff(ours, composite));
        let w = Tensor::randn(0f32, 1.0, ours.shape(), &dev).unwrap();
        let ga = ours.mul(&w).unwrap().sum_all().unwrap().backward().unwrap();
        let gb = composite.mul(&w).unwrap().sum_all().unwrap().backward().unwrap();
        for (v, name) in vars {
            let d = diff(ga.get(v).unwrap(), gb.get(v).unwrap());
            assert!(d < 1e-3, "{what}: gradient of {name} differs by {d}");
        }
    };
    // per-part weights (G, din, dout), one bias row per part; sizes off the kernels' lanes
    let (x, w, b) = (var(&[3, 11, 7]), var(&[3, 7, 13]), var(&[3, 1, 13]));
    let ours = affine(x.as_tensor(), w.as_tensor(), b.as_tensor(), WeightLayout::InOut).unwrap();
    let composite = x.as_tensor().matmul(w.as_tensor()).unwrap().broadcast_add(b.as_tensor()).unwrap();
    check(&ours, &composite, &[(&x, "x"), (&w, "weight"), (&b, "bias")], "affine (G, din, dout)");
    // candle's Linear layout (dout, din) on a 3-D input
    let (x, w, b) = (var(&[4, 6, 9]), var(&[17, 9]), var(&[17]));
    let ours = affine(&x.as_tensor().reshape((24, 9)).unwrap(), w.as_tensor(), b.as_tensor(), WeightLayout::OutIn)
        .unwrap()
        .reshape((4, 6, 17))
        .unwrap();
    let composite = x.as_tensor().broadcast_matmul(&w.as_tensor().t().unwrap()).unwrap().broadcast_add(b.as_tensor());
    check(&ours, &composite.unwrap(), &[(&x, "x"), (&w, "weight"), (&b, "bias")], "affine (dout, din)");
    // attention: 3 heads of 5 over 10 frames, against the per-head composite
    let (bsz, t, h, dh) = (2, 10, 3, 5);
    let d = h * dh;
    let qkv = Var::from_tensor(&(Tensor::randn(0f32, 1.0, (bsz, t, 3 * d), &dev).unwrap() * 2.0).unwrap()).unwrap();
    let ours = attention(qkv.as_tensor(), h).unwrap();
    let split = qkv.as_tensor().reshape((bsz, t, 3, h, dh)).unwrap();
    let part = |i: usize| split.narrow(2, i, 1).unwrap().squeeze(2).unwrap().transpose(1, 2).unwrap().contiguous();
    let (q, k, v) = (part(0).unwrap(), part(1).unwrap(), part(2).unwrap());
    let scores = (q.matmul(&k.t().unwrap()).unwrap() / (dh as f64).sqrt()).unwrap();
    let weights = candle_nn::ops::softmax(&scores, D::Minus1).unwrap();
    let composite = weights.matmul(&v).unwrap().transpose(1, 2).unwrap().reshape((bsz, t, d)).unwrap();
    check(&ours, &composite, &[(&qkv, "qkv")], "attention");
    // eq 3.4's residual + ReLU with the padding slots zeroed: 2 parts of 3 slots, 4 rows each
    let (a, b) = (var(&[8, 3, 13]), var(&[8, 3, 13]));
    let present = [1f32, 1.0, 0.0, 1.0, 0.0, 1.0];
    let ours = gapless::model::ops::masked_residual_relu(a.as_tensor(), b.as_tensor(), &present).unwrap();
    let mask = Tensor::from_vec(present.to_vec(), (2, 1, 3, 1), &dev).unwrap();
    let composite = (a.as_tensor() + b.as_tensor()).unwrap().relu().unwrap().reshape((2, 4, 3, 13)).unwrap();
    let composite = composite.broadcast_mul(&mask).unwrap().reshape((8, 3, 13)).unwrap();
    check(&ours, &composite, &[(&a, "a"), (&b, "b")], "masked residual ReLU");
}

/// `--template-layouts`: a window given a layout has its absent joints
/// missing throughout and unscored, the others as drawn; the training
/// command records it.
#[test]
fn a_template_layout_window_hides_and_unscores_the_joints_it_lacks() {
    use gapless::model::data;
    use rand::SeedableRng;
    let (names, _, layout) = cmu_layout();
    let cfg = Config::tiny(names.len(), layout.parts[0].len());
    let take = read_take(&gapless::samples::cmu_amc(), &ReadOptions::default()).unwrap();
    let clip = data::clip_from_take(&take, 0);
    let lower = ["root", "lhipjoint", "lfemur", "ltibia", "lfoot", "rhipjoint", "rfemur", "rtibia", "rfoot"];
    let present: Vec<bool> = names.iter().map(|n| lower.contains(&n.as_str())).collect();
    let (t, j) = (cfg.window, cfg.joints);
    let mut rng = rand::rngs::StdRng::seed_from_u64(5);
    let s = data::sample(&mut rng, &clip, 0, None, &[], false, Some(&present), data::Masks::Mixture, &cfg);
    for f in 0..t {
        for (jj, &p) in present.iter().enumerate() {
            let (m, k) = (s.m[f * j + jj], s.known[f * j + jj]);
            if p {
                assert_eq!(k, 1.0, "{} is scored", names[jj]);
            } else {
                assert_eq!((m, k), (0.0, 0.0), "{} is missing and unscored in frame {f}", names[jj]);
            }
        }
    }
    assert!((0..t).any(|f| lower.iter().any(|n| s.m[f * j + names.iter().position(|x| x == n).unwrap()] > 0.0)));
    let whole = data::sample(
        &mut rand::rngs::StdRng::seed_from_u64(5),
        &clip,
        0,
        None,
        &[],
        false,
        None,
        data::Masks::Mixture,
        &cfg,
    );
    assert!(whole.known.iter().all(|k| *k == 1.0), "without a layout every entry is scored");
    // the command: a tiny run with the option says so in its manifest
    let data = bundled_data();
    let out = data.path().join("model");
    let o = train_cli(data.path(), &out, &["--tiny", "--steps", "20", "--batch", "4", "--template-layouts"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["template_layouts"], true);
}

/// `rgn-tpr-plus` fills a take with part of its layout (a skeleton solved
/// from markers) with the network trained for such takes, and a take with
/// the whole layout with the shipped one.
#[test]
fn rgn_tpr_plus_fills_a_partial_layout_with_its_network_for_part_of_the_layout() {
    use gapless::fill::fill_quiet;
    use gapless::methods::by_name;
    let whole = read_take(&gapless::samples::cmu_amc(), &ReadOptions::default()).unwrap();
    let lower = ["root", "lhipjoint", "lfemur", "ltibia", "lfoot", "rhipjoint", "rfemur", "rtibia", "rfoot"];
    let mut part = whole.clone();
    part.skeleton = None;
    part.tracks.retain(|t| lower.contains(&t.name.as_str()));
    assert_eq!(part.tracks.len(), lower.len());
    let dir = |d: &str| format!("rgn-tpr@{}", std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(d).display());
    let fills = |take: &gapless::domain::Take, name: &str| {
        let mut t = take.clone();
        let gaps = gapless::domain::corrupt::corrupt(&mut t, "continuous:500".parse().unwrap(), 3);
        fill_quiet(by_name(name).unwrap().as_ref(), &t, &gaps).unwrap().fills
    };
    let same = |a: &[gapless::fill::GapFill], b: &[gapless::fill::GapFill]| {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.gap == y.gap && x.positions == y.positions)
    };
    let plus = fills(&part, "rgn-tpr-plus");
    assert!(!plus.is_empty());
    assert!(same(&plus, &fills(&part, &dir("assets/rgn_tpr_plus_markers"))), "part of the layout: its network");
    assert!(!same(&plus, &fills(&part, &dir("assets/rgn_tpr_plus"))), "not the whole-layout network");
    let plus = fills(&whole, "rgn-tpr-plus");
    assert!(same(&plus, &fills(&whole, &dir("assets/rgn_tpr_plus"))), "the whole layout: the shipped network");
}
