//! The window on a real X server (Xvfb, which `test.sh` installs with xdotool): it runs the demo, orbits on a
//! mouse drag through the core's behavior, takes panel clicks, writes screenshots and recordings on S and R, quits
//! on Escape; without a display the binary says so and renders headless. A test binary of its own (the demo's
//! headless runs are another, `demo.rs`), its tests one at a time.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Mutex, MutexGuard, PoisonError};
use std::time::{Duration, Instant};

/// An Xvfb server on a display of its own, stopped on drop. One at a time: each test's viewer renders with every
/// core (llvmpipe), and two at once slowed each other's frames until timed clicks and frame counts failed.
struct Xvfb {
    child: Child,
    display: String,
    _one_at_a_time: MutexGuard<'static, ()>,
}

static WINDOWS: Mutex<()> = Mutex::new(());

impl Xvfb {
    /// Starts Xvfb on a display no server holds: one derived from the process id and `salt`, skipping numbers
    /// whose lock or socket file exists (a server killed earlier may have left them).
    fn start(salt: u32) -> Xvfb {
        let one_at_a_time = WINDOWS.lock().unwrap_or_else(PoisonError::into_inner);
        let base = 200 + (std::process::id() % 500) * 4 + salt;
        let n = (0..64)
            .map(|k| base + k * 997)
            .find(|n| !Path::new(&format!("/tmp/.X{n}-lock")).exists() && !Xvfb::socket(*n).exists())
            .expect("a free X display number");
        let display = format!(":{n}");
        let child = Command::new("Xvfb")
            .args([display.as_str(), "-screen", "0", "1024x768x24", "-nolisten", "tcp"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("Xvfb is needed for the window tests (test.sh installs it: apt-get install xvfb xdotool)");
        let socket = Xvfb::socket(n);
        wait_for(|| socket.exists(), "the X server to start");
        Xvfb { child, display, _one_at_a_time: one_at_a_time }
    }

    fn socket(n: u32) -> PathBuf {
        PathBuf::from(format!("/tmp/.X11-unix/X{n}"))
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        // SIGTERM, so the server removes its lock and socket files; SIGKILL only if it does not stop.
        let _ = Command::new("kill").arg(self.child.id().to_string()).status();
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(5) {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn wait_for(mut ok: impl FnMut() -> bool, what: &str) {
    let start = Instant::now();
    while !ok() {
        assert!(start.elapsed() < Duration::from_secs(120), "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(100));
    }
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("viewer-window-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn viewer() -> Command {
    Command::new(env!("CARGO_BIN_EXE_viewer"))
}

fn xdotool(x: &Xvfb, args: &[&str]) -> String {
    let out = Command::new("xdotool").env("DISPLAY", &x.display).args(args).output().expect("xdotool is needed");
    assert!(out.status.success(), "xdotool {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).trim().to_string()
}

/// Runs the viewer with `args` in `dir` on `x`'s display, waits for its window and gives it the focus (there is no
/// window manager on Xvfb), so real (XTEST) key and mouse events reach it. Returns the process and the window id.
fn open_window(x: &Xvfb, dir: &Path, args: &[&str]) -> (Child, String) {
    let child = viewer()
        .current_dir(dir)
        .env("DISPLAY", &x.display)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let window = xdotool(x, &["search", "--sync", "--name", "viewer"]);
    let window = window.lines().next().unwrap().to_string();
    xdotool(x, &["windowfocus", "--sync", &window]);
    (child, window)
}

/// Presses `key` (a screenshot key) and reads the `k`-th screenshot the window writes into `dir`.
fn screenshot(x: &Xvfb, dir: &Path, key: &str, k: usize) -> image::RgbaImage {
    let shot = dir.join(format!("screenshot-{k:03}.png"));
    xdotool(x, &["key", key]);
    wait_for(|| shot.exists(), "a screenshot");
    std::thread::sleep(Duration::from_millis(300));
    image::open(&shot).unwrap().to_rgba8()
}

/// Pixels of the sky colour in a frame (the background of the demo).
fn sky_pixels(path: &Path) -> usize {
    let img = image::open(path).unwrap().to_rgba8();
    let sky = img.get_pixel(0, 0).0;
    img.pixels().filter(|p| p.0 == sky).count()
}

const DEMO: [&str; 4] = ["--iterations", "5", "--size", "800x500"];

/// Runs the viewer in a window with `args` for three frames, the last written to `out`.
fn three_frames(x: &Xvfb, args: &[&OsStr], out: &Path) {
    let run =
        viewer().env("DISPLAY", &x.display).args(args).args(["--frames", "3", "--out"]).arg(out).output().unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&run.stderr));
    assert!(stdout.starts_with("window: 3 frames"), "{stdout}");
}

#[test]
fn a_window_runs_the_demo_records_and_writes_its_last_frame() {
    let x = Xvfb::start(0);
    let dir = scratch("frames");
    let out = dir.join("last.png");
    let frames = dir.join("frames");
    let mut args: Vec<&OsStr> = DEMO.iter().map(|a| a.as_ref()).collect();
    args.extend([OsStr::new("--record"), frames.as_os_str()]);
    three_frames(&x, &args, &out);
    let img = image::open(&out).unwrap().to_rgba8();
    assert_eq!(img.dimensions(), (800, 500));
    assert!(sky_pixels(&out) < 800 * 500 * 9 / 10, "the terrain is in the frame");
    assert_eq!(std::fs::read_dir(&frames).unwrap().count(), 3, "--record keeps every windowed frame");
}

#[test]
fn drags_clicks_and_keys_reach_the_window() {
    let x = Xvfb::start(1);
    let dir = scratch("keys");
    let (mut child, window) = open_window(&x, &dir, &DEMO);
    let w = window.as_str();
    let shot = |k: usize| dir.join(format!("screenshot-{k:03}.png"));
    // Let it draw, then S: the first screenshot.
    std::thread::sleep(Duration::from_millis(1500));
    xdotool(&x, &["key", "s"]);
    wait_for(|| shot(1).exists(), "the first screenshot");
    // Drag in the 3-D view (right of the panel): the orbit behavior turns the view.
    xdotool(&x, &["mousemove", "--window", w, "600", "250", "mousedown", "1"]);
    for step in 1..=8 {
        let px = (600 + 20 * step).to_string();
        xdotool(&x, &["mousemove", "--window", w, &px, "260"]);
        std::thread::sleep(Duration::from_millis(50));
    }
    xdotool(&x, &["mouseup", "1"]);
    std::thread::sleep(Duration::from_millis(800));
    xdotool(&x, &["key", "s"]);
    wait_for(|| shot(2).exists(), "the second screenshot");
    std::thread::sleep(Duration::from_millis(300));
    let (a, b) = (image::open(shot(1)).unwrap().to_rgba8(), image::open(shot(2)).unwrap().to_rgba8());
    let moved = a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count();
    assert!(moved > 800 * 500 / 20, "the drag orbited the view ({moved} pixels changed)");
    // Click "wireframe" on the panel: the sky shows through the terrain.
    xdotool(&x, &["mousemove", "--window", w, "85", "280", "click", "1"]);
    std::thread::sleep(Duration::from_millis(1000));
    xdotool(&x, &["key", "s"]);
    wait_for(|| shot(3).exists(), "the third screenshot");
    std::thread::sleep(Duration::from_millis(300));
    assert!(sky_pixels(&shot(3)) > sky_pixels(&shot(2)) + 800 * 500 / 20, "wireframe lets the sky through");
    // R records until R again (frames come slowly on a loaded machine: wait for two).
    let recorded = || std::fs::read_dir(dir.join("recording")).map_or(0, |d| d.count());
    xdotool(&x, &["key", "r"]);
    wait_for(|| recorded() >= 2, "two recorded frames");
    xdotool(&x, &["key", "r"]);
    xdotool(&x, &["key", "Escape"]);
    let status = child.wait().unwrap();
    let mut stdout = String::new();
    std::io::Read::read_to_string(child.stdout.as_mut().unwrap(), &mut stdout).unwrap();
    assert!(status.success() && stdout.contains("window closed"), "{stdout}");
}

/// Arrow keys walk the camera rig (the core's KeyNavigatorBehavior), Home comes back to the view that frames the
/// whole terrain (no terrain pixel on the frame's edge).
#[test]
fn keys_walk_and_home_frames_the_terrain() {
    let x = Xvfb::start(3);
    let dir = scratch("walk");
    let (mut child, window) = open_window(&x, &dir, &["--iterations", "5", "--size", "800x450", "--no-rain"]);
    let w = window.as_str();
    let take = |k: usize| screenshot(&x, &dir, "F12", k);
    std::thread::sleep(Duration::from_millis(1500));
    let home = take(1);
    // The panel covers the left; the terrain must not touch the other three edges.
    let sky = *home.get_pixel(799, 0);
    let edge = (300..800).flat_map(|x| [(x, 0), (x, 449)]).chain((0..450).map(|y| (799, y)));
    let touching = edge.filter(|&(x, y)| *home.get_pixel(x, y) != sky).count();
    assert!(touching == 0, "the home view frames the terrain ({touching} edge pixels are not sky)");
    // Hold Up: the rig walks forward, the view changes.
    xdotool(&x, &["mousemove", "--window", w, "600", "250"]);
    xdotool(&x, &["keydown", "Up"]);
    std::thread::sleep(Duration::from_millis(1200));
    xdotool(&x, &["keyup", "Up"]);
    std::thread::sleep(Duration::from_millis(500));
    let walked = take(2);
    let moved = home.pixels().zip(walked.pixels()).filter(|(p, q)| p != q).count();
    assert!(moved > 800 * 450 / 10, "Up walked the camera ({moved} pixels changed)");
    // Home: the first view again (the panel's figures may differ).
    xdotool(&x, &["key", "Home"]);
    std::thread::sleep(Duration::from_millis(800));
    let back = take(3);
    let differ = (300..800)
        .flat_map(|x| (0..450).map(move |y| (x, y)))
        .filter(|&(x, y)| home.get_pixel(x, y) != back.get_pixel(x, y))
        .count();
    assert!(differ < 800 * 450 / 200, "Home is the first view again ({differ} pixels differ)");
    // F1 toggles the keys' overlay (drawn on the window only, so not in screenshots; `panel::tests` checks it).
    xdotool(&x, &["key", "F1"]);
    std::thread::sleep(Duration::from_millis(300));
    xdotool(&x, &["key", "Escape"]);
    assert!(child.wait().unwrap().success());
}

/// A number after `key` in `text` ("height 12.5 at ..." → 12.5).
fn number_after(text: &str, key: &str) -> f32 {
    let at = text.find(key).unwrap_or_else(|| panic!("no {key:?} in {text}")) + key.len();
    let end = text[at..].find(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-')).map_or(text.len(), |e| at + e);
    text[at..end].parse().unwrap_or_else(|e| panic!("{key:?} in {text}: {e}"))
}

/// Hovering reads the terrain under the cursor through the core's PickCanvas (the window's summary prints the
/// panel's state): the height there is the terrain's own (`terrain::grid::surface_at` on the same map); over the
/// sky there is none; a click makes the point the orbit's centre.
#[test]
fn hovering_reads_the_terrain_and_a_click_sets_the_orbit_centre() {
    let x = Xvfb::start(4);
    let dir = scratch("hover");
    let (mut child, window) = open_window(&x, &dir, &["--iterations", "5", "--size", "800x450", "--no-rain"]);
    let w = window.as_str();
    std::thread::sleep(Duration::from_millis(1500));
    xdotool(&x, &["mousemove", "--window", w, "600", "240"]);
    std::thread::sleep(Duration::from_millis(600));
    xdotool(&x, &["click", "1"]);
    std::thread::sleep(Duration::from_millis(800));
    xdotool(&x, &["key", "Escape"]);
    assert!(child.wait().unwrap().success());
    let mut stdout = String::new();
    std::io::Read::read_to_string(child.stdout.as_mut().unwrap(), &mut stdout).unwrap();
    let (h, px, pz) =
        (number_after(&stdout, "height "), number_after(&stdout, " at x "), number_after(&stdout, ", z "));
    let params = viewer::demo::DemoParams { iterations: 5, ..Default::default() };
    let scene = viewer::demo::DemoScene::build(&params).unwrap();
    let surface = terrain::grid::surface_at(&scene.map, px, pz).expect("the point is on the map");
    assert!((surface.height - h).abs() < 2e-3, "picked {h} at ({px}, {pz}), the terrain is {} there", surface.height);
    assert!(stdout.contains("orbit centre ("), "the click set the orbit centre: {stdout}");
    // Over the sky (the top-right corner of the home view), nothing is under the cursor.
    let (mut child, window) = open_window(&x, &dir, &["--iterations", "5", "--size", "800x450", "--no-rain"]);
    std::thread::sleep(Duration::from_millis(1500));
    xdotool(&x, &["mousemove", "--window", &window, "795", "5"]);
    std::thread::sleep(Duration::from_millis(600));
    xdotool(&x, &["key", "Escape"]);
    assert!(child.wait().unwrap().success());
    let mut stdout = String::new();
    std::io::Read::read_to_string(child.stdout.as_mut().unwrap(), &mut stdout).unwrap();
    assert!(stdout.contains("window closed") && !stdout.contains("under the cursor"), "{stdout}");
}

/// A click on the size slider's rail makes a 2049² (or 1025²) terrain on the worker thread: the old scene keeps drawing
/// meanwhile (the window logs how many frames it drew while the worker ran), then the new terrain is shown.
#[test]
fn a_new_terrain_is_made_off_the_frame_loop() {
    let x = Xvfb::start(5);
    let dir = scratch("worker");
    let (mut child, window) =
        open_window(&x, &dir, &["--iterations", "5", "--size", "800x450", "--no-rain", "--msaa", "off"]);
    let w = window.as_str();
    std::thread::sleep(Duration::from_millis(1500));
    let before = screenshot(&x, &dir, "F12", 1);
    // The size slider's rail (the panel's second row), near its right end: 2^11 (or 2^10, a step left).
    xdotool(&x, &["mousemove", "--window", w, "113", "80", "click", "1"]);
    xdotool(&x, &["mousemove", "--window", w, "600", "300"]);
    // Read the log as it comes (to its end, so the window can still write to it).
    let reader = child.stdout.take().unwrap();
    let (send, lines) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in std::io::BufRead::lines(std::io::BufReader::new(reader)).map_while(Result::ok) {
            let _ = send.send(line);
        }
    });
    let start = Instant::now();
    let stdout = loop {
        let left = Duration::from_secs(120).saturating_sub(start.elapsed());
        let line = lines.recv_timeout(left).expect("a terrain made within two minutes");
        if line.contains("off the frame loop") {
            break line;
        }
    };
    assert!(stdout.contains("made the 2049×2049 terrain") || stdout.contains("made the 1025×1025 terrain"), "{stdout}");
    let meanwhile = number_after(&stdout, "off the frame loop (") as u32;
    assert!(meanwhile >= 2, "frames kept coming while the worker ran: {stdout}");
    std::thread::sleep(Duration::from_millis(500));
    let after = screenshot(&x, &dir, "F12", 2);
    let differ = before.pixels().zip(after.pixels()).filter(|(p, q)| p != q).count();
    assert!(differ > 800 * 450 / 10, "the new terrain is shown ({differ} pixels changed)");
    xdotool(&x, &["key", "Escape"]);
    assert!(child.wait().unwrap().success());
}

/// The stuck orbit (issue 17): a press on the panel as the window appears (before its first frame, or just after),
/// its release, and then moves over the 3-D view with no button held must leave the view still.
#[test]
fn a_press_on_the_panel_never_leaves_the_orbit_turning() {
    let x = Xvfb::start(6);
    let dir = scratch("stuck");
    let (mut child, window) = open_window(&x, &dir, &["--iterations", "5", "--size", "800x450", "--no-rain"]);
    let w = window.as_str();
    // At once: press on the panel (its figures line, not a control), release.
    xdotool(&x, &["mousemove", "--window", w, "88", "48", "mousedown", "1"]);
    xdotool(&x, &["mouseup", "1"]);
    std::thread::sleep(Duration::from_millis(1500));
    let before = screenshot(&x, &dir, "F12", 1);
    // Moves over the view with no button held.
    for step in 0..10 {
        let (px, py) = ((400 + 30 * step).to_string(), (150 + 20 * step).to_string());
        xdotool(&x, &["mousemove", "--window", w, &px, &py]);
        std::thread::sleep(Duration::from_millis(60));
    }
    std::thread::sleep(Duration::from_millis(800));
    let after = screenshot(&x, &dir, "F12", 2);
    let turned = (300..800)
        .flat_map(|x| (0..450).map(move |y| (x, y)))
        .filter(|&(x, y)| before.get_pixel(x, y) != after.get_pixel(x, y))
        .count();
    assert_eq!(turned, 0, "the view stays still after the release ({turned} pixels changed)");
    xdotool(&x, &["key", "Escape"]);
    assert!(child.wait().unwrap().success());
}

#[test]
fn the_panels_water_controls_change_the_simulation() {
    let x = Xvfb::start(2);
    let dir = scratch("water");
    let (mut child, window) =
        open_window(&x, &dir, &["--iterations", "7", "--size", "800x700", "--drop-size", "4", "--warmup", "3"]);
    let w = window.as_str();
    let take = |k: usize| screenshot(&x, &dir, "s", k);
    let differ =
        |a: &image::RgbaImage, b: &image::RgbaImage| a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count();
    // A first screenshot: the window is up and drawing.
    take(1);
    // Open the panel's Water section.
    xdotool(&x, &["mousemove", "--window", w, "50", "405", "click", "1"]);
    std::thread::sleep(Duration::from_millis(800));
    // Raining: the drops move between two frames.
    let a1 = take(2);
    std::thread::sleep(Duration::from_millis(700));
    let a2 = take(3);
    assert!(differ(&a1, &a2) > 200, "the rain runs ({} pixels changed)", differ(&a1, &a2));
    // Untick "rain" (the section's first row, indented under its header): the water is gone and nothing moves.
    // The change rebuilds the water on a worker: on a loaded machine that (and the frames still raining meanwhile)
    // can take a while, so pairs of screenshots are taken until two agree, within a minute.
    xdotool(&x, &["mousemove", "--window", w, "62", "429", "click", "1"]);
    std::thread::sleep(Duration::from_millis(1500));
    let start = Instant::now();
    let mut k = 4;
    let (b1, changed) = loop {
        let b1 = take(k);
        std::thread::sleep(Duration::from_millis(700));
        let b2 = take(k + 1);
        k += 2;
        let changed = differ(&b1, &b2);
        if changed == 0 || start.elapsed() > Duration::from_secs(60) {
            break (b1, changed);
        }
    };
    assert_eq!(changed, 0, "without rain the frame stands still");
    assert!(differ(&a2, &b1) > 200, "the drops are gone");
    xdotool(&x, &["key", "Escape"]);
    let status = child.wait().unwrap();
    assert!(status.success());
}

#[test]
fn a_model_opens_in_a_window() {
    let x = Xvfb::start(7);
    let dir = scratch("model");
    let out = dir.join("model.png");
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenegraph/tests/assets/gltf/animated.gltf");
    three_frames(&x, &[model.as_os_str(), OsStr::new("--size"), OsStr::new("400x300")], &out);
    let sky = sky_pixels(&out);
    assert!(sky < 400 * 300 && sky > 400 * 300 / 2, "the model is in the frame, with room around it: {sky} sky pixels");
}

#[test]
fn without_a_display_it_says_so_and_renders_headless() {
    let dir = scratch("nodisplay");
    let out = dir.join("frame.png");
    let run = viewer()
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .args(["--iterations", "5", "--size", "160x90", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    assert!(stderr.contains("no display available") && stderr.contains("rendering headless"), "{stderr}");
    assert_eq!(image::open(&out).unwrap().to_rgba8().dimensions(), (160, 90));
}
