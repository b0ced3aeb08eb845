//! The README's demo command renders the terrain scene headless and writes a frame.

use std::process::Command;

#[test]
fn the_demo_writes_a_terrain_frame() {
    let out = std::env::temp_dir().join(format!("viewer-demo-{}.png", std::process::id()));
    let run = Command::new(env!("CARGO_BIN_EXE_viewer"))
        .args(["--headless", "--frames", "2", "--iterations", "6", "--size", "160x90", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let img = image::open(&out).unwrap().to_rgba8();
    assert_eq!(img.dimensions(), (160, 90));
    let sky = img.get_pixel(0, 0).0;
    let terrain = img.pixels().filter(|p| p.0 != sky).count();
    assert!(terrain > 160 * 90 / 5, "the terrain fills a good part of the frame ({terrain} pixels)");
    let bad = Command::new(env!("CARGO_BIN_EXE_viewer")).args(["--headless", "--size", "0x0"]).output().unwrap();
    assert!(!bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains("invalid frame size"));
}
