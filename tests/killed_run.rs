//! A run killed by SIGKILL in the middle of writing leaves only complete files: every frame the
//! PVD lists, and every frame on disk, opens; every probe line is whole; `summary.json`, if
//! there, parses. (Frames and the summary are written to a hidden name and renamed; probe lines
//! are written whole and flushed with each frame.)

mod common;

use std::time::Duration;

#[test]
fn a_killed_run_leaves_only_complete_files() {
    let dir = common::temp_dir("killed_run");
    let out = dir.join("out");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_geosph"))
        .args(["run", "cases/dam_break_1x2.toml", "--quiet", "--out"])
        .arg(&out)
        .args(["--set", "time.output_interval=0.005", "--set", "time.end=5"])
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(2500));
    child.kill().unwrap(); // SIGKILL
    assert!(!child.wait().unwrap().success());
    let frames: Vec<std::path::PathBuf> = (std::fs::read_dir(out.join("frames")).unwrap())
        .map(|e| e.unwrap().path())
        .filter(|p| !p.file_name().unwrap().to_string_lossy().starts_with('.'))
        .collect();
    assert!(frames.len() >= 3, "only {} frames in 2.5 s", frames.len());
    for f in &frames {
        vtkio::Vtk::import(f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
    }
    let last = geosph::output::read_back::frame_near(&out, "water", "pressure", None).unwrap();
    assert!(last.time > 0.0 && !last.position.is_empty());
    for entry in std::fs::read_dir(out.join("probes")).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        for line in text.lines().skip(1) {
            let fields: Vec<&str> = line.split(',').collect();
            let whole = fields.len() == 2 && fields.iter().all(|v| v.parse::<f64>().is_ok());
            assert!(whole, "{}: {line:?}", path.display());
        }
    }
    if let Ok(text) = std::fs::read_to_string(out.join("summary.json")) {
        serde_json::from_str::<serde_json::Value>(&text).unwrap();
    }
}

/// The test hook aborts the run between writing the fourth water frame and renaming it: the
/// frame is not there under its name (only its hidden temporary), and the series lists the
/// three before it, which open.
#[test]
fn a_run_aborted_between_write_and_rename_leaves_the_frames_before() {
    let dir = common::temp_dir("aborted_run");
    let out = dir.join("out");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_geosph"))
        .args(["run", "cases/dam_break_1x2.toml", "--quiet", "--out"])
        .arg(&out)
        .args(["--set", "time.output_interval=0.01", "--set", "time.end=1"])
        .env(geosph::output::ABORT_BEFORE_RENAME, "water_00003.vtu")
        .status()
        .unwrap();
    assert!(!status.success());
    let frames = out.join("frames");
    assert!(!frames.join("water_00003.vtu").exists());
    assert!(frames.join(".water_00003.vtu").exists());
    let last = geosph::output::read_back::frame_near(&out, "water", "pressure", None).unwrap();
    assert!(
        (last.time - 0.02).abs() < 1e-9,
        "last frame at {} s",
        last.time
    );
    for k in 0..3 {
        let f = frames.join(format!("water_{k:05}.vtu"));
        vtkio::Vtk::import(&f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
    }
}
