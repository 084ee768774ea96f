//! The real editor window under Xvfb (Mesa's lavapipe for wgpu): a screenshot
//! must show the skeleton drawn in the 3-D view.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn have(cmd: &str) -> bool {
    Command::new("which").arg(cmd).stdout(Stdio::null()).status().map(|s| s.success()).unwrap_or(false)
}

/// Kill the child when the test ends, however it ends.
struct Guard(std::process::Child);

impl Drop for Guard {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn the_editor_window_draws_the_skeleton() {
    if !have("Xvfb") || !have("import") {
        println!(
            "SKIPPED the_editor_window_draws_the_skeleton: Xvfb or ImageMagick's import is not installed (.ci/run installs them)"
        );
        return;
    }
    // a free display: Xvfb exits at once when the number is taken
    let mut server = None;
    for k in 0..8 {
        let display = format!(":{}", 50 + (std::process::id() + 37 * k) % 400);
        let mut child = Command::new("Xvfb")
            .args([display.as_str(), "-screen", "0", "1400x900x24", "-nolisten", "tcp"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_secs(2));
        if child.try_wait().unwrap().is_none() {
            server = Some((display, Guard(child)));
            break;
        }
    }
    let Some((display, _xvfb)) = server else {
        println!("SKIPPED the_editor_window_draws_the_skeleton: Xvfb would not start on any display");
        return;
    };
    let runtime = tempfile::tempdir().unwrap();
    let _app = Guard(
        Command::new(env!("CARGO_BIN_EXE_gapless"))
            .arg("edit")
            .arg(gapless::samples::cmu_amc())
            .env("DISPLAY", &display)
            .env("XDG_RUNTIME_DIR", runtime.path())
            // its own data folder: a recovery file left by the user's last session would open the
            // recovery prompt over the view
            .env("XDG_DATA_HOME", runtime.path())
            .env_remove("WAYLAND_DISPLAY")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let shot = runtime.path().join("shot.png");
    let start = Instant::now();
    // wait for the window to draw: retry until bone pixels show, up to a minute
    let mut last = String::new();
    while start.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_secs(3));
        let ok = Command::new("import")
            .args(["-display", display.as_str(), "-window", "root"])
            .arg(&shot)
            .status()
            .map(|s| s.success())
            .unwrap_or(false);
        if !ok {
            continue;
        }
        let img = image::open(&shot).unwrap().to_rgb8();
        let (w, h) = img.dimensions();
        // the 3-D view is right of the 300-px side panel and above the timeline
        let mut bone = 0;
        let mut joint = 0;
        let mut distinct = std::collections::HashSet::new();
        for y in 30..h * 6 / 10 {
            for x in 320..w {
                let p = img.get_pixel(x, y).0;
                distinct.insert(p);
                if p[0] > 215 && p[1] > 215 && p[2] > 215 {
                    bone += 1;
                }
                if p[2] > 200 && p[0] < 160 && p[1] > 150 {
                    joint += 1;
                }
            }
        }
        last = format!("{bone} bone pixels, {joint} joint pixels, {} colours", distinct.len());
        if bone > 150 && joint > 100 && distinct.len() >= 4 {
            std::fs::create_dir_all(env!("CARGO_TARGET_TMPDIR")).ok();
            let keep = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("editor-screenshot.png");
            std::fs::copy(&shot, &keep).unwrap();
            println!("screenshot: {} ({last})", keep.display());
            return;
        }
    }
    panic!("the window never showed the skeleton: {last}");
}
