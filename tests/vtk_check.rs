//! The VTK cross-check (`tests/vtk/check_run.py`: VTK itself reads every output file and
//! compares it with summary.csv) from `cargo test`, on a short run of every example. It needs
//! a Python virtual environment with the `vtk` and `numpy` packages, found at
//! `$POLYMORPH_VTK_VENV` (which `.ci/run` sets) or else at `target/vtk-venv` (make it with
//! `python3 -m venv target/vtk-venv && target/vtk-venv/bin/pip install vtk numpy`). Without
//! one the test says it is skipped, and fails under CI (`POLYMORPH_CI` set).

use std::path::{Path, PathBuf};
use std::process::Command;

fn venv_python() -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let venv = std::env::var_os("POLYMORPH_VTK_VENV")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("target/vtk-venv"));
    let python = venv.join("bin/python");
    let has_vtk = Command::new(&python)
        .args(["-c", "import vtk, numpy"])
        .output()
        .is_ok_and(|o| o.status.success());
    has_vtk.then_some(python)
}

#[test]
fn every_example_s_output_opens_in_vtk_and_matches_its_summary() {
    let Some(python) = venv_python() else {
        assert!(
            std::env::var_os("POLYMORPH_CI").is_none(),
            "CI needs the VTK venv at $POLYMORPH_VTK_VENV (with vtk and numpy)"
        );
        eprintln!(
            "SKIPPED: no Python venv with vtk and numpy at $POLYMORPH_VTK_VENV or \
             target/vtk-venv: the VTK cross-check did not run"
        );
        return;
    };
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = std::env::temp_dir().join(format!("pm-vtk-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let mut models: Vec<PathBuf> = std::fs::read_dir(root.join("models"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "pm"))
        .collect();
    models.sort();
    let mut dirs = Vec::new();
    for m in &models {
        let dir = out.join(m.file_stem().unwrap());
        let o = Command::new(env!("CARGO_BIN_EXE_polymorph"))
            .arg("run")
            .arg(m)
            .arg("-o")
            .arg(&dir)
            .args(["--end", "0.05", "--frames", "5", "--quiet"])
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{}: {}",
            m.display(),
            String::from_utf8_lossy(&o.stderr)
        );
        dirs.push(dir);
    }
    let o = Command::new(&python)
        .arg(root.join("tests/vtk/check_run.py"))
        .args(&dirs)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "check_run.py: {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let _ = std::fs::remove_dir_all(&out);
}
