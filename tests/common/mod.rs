//! Shared helpers for the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `../shared/data`, or None with a printed reason (the test then skips).
pub fn shared_data(test: &str) -> Option<PathBuf> {
    let p = repo().join("../shared/data");
    if p.join("README.md").exists() {
        Some(p)
    } else {
        println!("SKIPPED {test}: ../shared/data is absent (the full data sets are not on this machine)");
        None
    }
}

/// Files with one of `exts` under `dir`, sorted.
pub fn files(dir: &std::path::Path, exts: &[&str]) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| exts.iter().any(|e| x.eq_ignore_ascii_case(e))) {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// What `reader` (ezc3d or py-c3d, through `tests/tools/c3d_crosscheck.py`)
/// says of the C3D at `path`: labels, rate, units, frames, invalid mask,
/// positions (and py-c3d's residuals).
#[allow(dead_code)]
pub fn crosscheck(python: &str, reader: &str, path: &Path) -> serde_json::Value {
    crosscheck_files(python, reader, &[path])
}

/// `tests/tools/c3d_crosscheck.py MODE FILE…` (e.g. `compare-extras SOURCE WRITTEN`), its JSON.
pub fn crosscheck_files(python: &str, mode: &str, paths: &[&Path]) -> serde_json::Value {
    let out = std::process::Command::new(python)
        .arg(repo().join("tests/tools/c3d_crosscheck.py"))
        .arg(mode)
        .args(paths)
        .output()
        .unwrap();
    let shown = paths.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(" ");
    assert!(out.status.success(), "{mode} cannot read {shown}: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

/// python3 with the given modules, or None with a printed reason.
pub fn python_with(test: &str, modules: &[&str]) -> Option<String> {
    let code = modules.iter().map(|m| format!("import {m}")).collect::<Vec<_>>().join(";");
    let ok = std::process::Command::new("python3").args(["-c", &code]).output().map(|o| o.status.success());
    if ok.unwrap_or(false) {
        Some("python3".into())
    } else {
        println!(
            "SKIPPED {test}: python3 with {modules:?} is not installed (.ci/run installs it: pip install ezc3d c3d)"
        );
        None
    }
}

pub fn gapless() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_gapless"))
}

/// Is Blender installed? Says so when it is not (the test then skips).
pub fn has_blender(test: &str) -> bool {
    let ok =
        std::process::Command::new("blender").arg("--version").output().map(|o| o.status.success()).unwrap_or(false);
    if !ok {
        println!("SKIPPED {test}: Blender is not installed (.ci/run installs it: apt-get install blender)");
    }
    ok
}

/// Blender's BVH importer, run headless: the armature's bone heads at some frames, as JSON.
const BLENDER_SCRIPT: &str = r#"
import builtins, bpy, json, sys
# Debian's Blender 3.4 runs on Python 3.11, where the importer's open(path, "rU") is an error
_open = builtins.open
builtins.open = lambda f, mode="r", *a, **k: _open(f, mode.replace("U", ""), *a, **k)
argv = sys.argv[sys.argv.index("--") + 1:]
path, out, frames = argv[0], argv[1], [int(x) for x in argv[2].split(",")]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_anim.bvh(filepath=path, axis_forward="Y", axis_up="Z", rotate_mode="NATIVE",
                        use_fps_scale=False, update_scene_fps=False, frame_start=1, global_scale=1.0)
obj = [o for o in bpy.context.scene.objects if o.type == "ARMATURE"][0]
res = {}
for f in frames:
    bpy.context.scene.frame_set(f + 1)
    bpy.context.view_layer.update()
    res[str(f)] = {pb.name: list(obj.matrix_world @ pb.head) for pb in obj.pose.bones}
json.dump(res, open(out, "w"))
"#;

/// Import `bvh` into Blender and compare every bone head with our FK of the
/// file at `frames` (within 0.1 cm); returns how many were compared.
pub fn blender_matches_our_fk(bvh: &std::path::Path, frames: &[usize]) -> usize {
    let d = tempfile::tempdir().unwrap();
    let script = d.path().join("dump.py");
    std::fs::write(&script, BLENDER_SCRIPT).unwrap();
    let json = d.path().join("heads.json");
    let frames_arg = frames.iter().map(|f| f.to_string()).collect::<Vec<_>>().join(",");
    let o = std::process::Command::new("blender")
        .args(["-b", "--factory-startup", "--python"])
        .arg(&script)
        .arg("--")
        .arg(bvh)
        .arg(&json)
        .arg(&frames_arg)
        .output()
        .unwrap();
    assert!(json.exists(), "blender failed on {}: {}", bvh.display(), String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let ours = gapless::io::read_take(bvh, &Default::default()).unwrap();
    let sk = ours.skeleton.as_ref().unwrap();
    let mut compared = 0;
    for &f in frames {
        let pose = sk.pose(&sk.motion[f]);
        for (k, joint) in sk.joints.iter().enumerate() {
            let Some(b) = j[f.to_string()].get(&joint.name) else { continue };
            let b: Vec<f64> = serde_json::from_value(b.clone()).unwrap();
            // Blender units = BVH units (cm here); ours are mm
            let p = pose.position[k] / 10.0;
            let dist = ((p.x - b[0]).powi(2) + (p.y - b[1]).powi(2) + (p.z - b[2]).powi(2)).sqrt();
            assert!(dist < 0.1, "{} {} frame {f}: ours {p} blender {b:?} ({dist} cm)", bvh.display(), joint.name);
            compared += 1;
        }
    }
    compared
}
