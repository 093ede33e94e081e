//! The `tapmo` binary: help on every subcommand, inspect, bake end to end, clear errors on bad input.

use std::process::Command;

fn tapmo() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tapmo"))
}

#[test]
fn every_subcommand_has_help() {
    for sub in [
        vec!["--help"],
        vec!["inspect", "--help"],
        vec!["bake", "--help"],
        vec!["rig", "--help"],
        vec!["train", "handles", "--help"],
        vec!["convert", "text-encoder", "--help"],
        vec!["bench", "--help"],
    ] {
        let out = tapmo().args(&sub).output().expect("runs");
        assert!(
            out.status.success(),
            "{sub:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            String::from_utf8_lossy(&out.stdout).contains("Usage"),
            "{sub:?}"
        );
    }
}

#[test]
fn inspect_bake_and_rig_a_generated_character() {
    let dir = tempfile::tempdir().expect("tempdir");
    // A rigged, animated character: our own export of a banded capsule.
    let mesh = tapmo::mesh::shapes::capsule(20, 10);
    let rig = tapmo::motion::HandleRig::banded(&mesh.positions, 4, 4.0);
    let mut motion = tapmo::motion::HandleMotion::new(4, 20.0);
    for f in 0..8 {
        let mut fr = tapmo::motion::HandleFrame::rest(4);
        fr.local_rotation[3] = glam::Mat3::from_rotation_z(0.1 * f as f32);
        motion.push_frame(&fr);
    }
    let input = dir.path().join("char.glb");
    let (bytes, _) = tapmo::export::glb_bytes(
        &mesh,
        &rig,
        &motion,
        &tapmo::export::ExportOptions {
            animation_name: "Wave".into(),
            ..Default::default()
        },
    );
    std::fs::write(&input, bytes).expect("write");

    let out = tapmo().arg("inspect").arg(&input).output().expect("runs");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && text.contains("vertices   200") && text.contains("Wave — 8 frames"),
        "{text}"
    );

    let baked = dir.path().join("baked.glb");
    let out = tapmo()
        .arg("bake")
        .arg(&input)
        .args(["--clip", "Wave", "--out"])
        .arg(&baked)
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("fit error"));
    assert!(tapmo::mesh::load(&baked).expect("reload").rig.is_some());

    // A clip that does not exist names the ones that do; nothing is written.
    let missing = dir.path().join("never.glb");
    let out = tapmo()
        .arg("bake")
        .arg(&input)
        .args(["--clip", "Run", "--out"])
        .arg(&missing)
        .output()
        .expect("runs");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("'Run'") && err.contains("Wave"), "{err}");
    assert!(!missing.exists());

    // A broken file is a message, not a panic.
    let bad = dir.path().join("bad.glb");
    std::fs::write(&bad, b"glTF\x02\0\0\0\xff\xff\0\0").expect("write");
    let out = tapmo().arg("inspect").arg(&bad).output().expect("runs");
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("bad.glb"));
    assert!(!String::from_utf8_lossy(&out.stderr).contains("panicked"));
}

/// A 480-vertex capsule written as OBJ into `dir`.
fn capsule_obj(dir: &std::path::Path) -> std::path::PathBuf {
    let obj = dir.join("capsule.obj");
    std::fs::write(
        &obj,
        tapmo::mesh::shapes::to_obj(&tapmo::mesh::shapes::capsule(30, 16)),
    )
    .expect("write");
    obj
}

#[test]
fn rig_writes_json_and_picture_with_the_shipped_weights() {
    let weights = tapmo::handles::default_weights();
    if !weights.is_file() {
        eprintln!(
            "SKIP rig_writes_json_and_picture_with_the_shipped_weights: {} not built yet",
            weights.display()
        );
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let obj = capsule_obj(dir.path());
    let (json, png) = (dir.path().join("rig.json"), dir.path().join("rig.png"));
    let out = tapmo()
        .arg("rig")
        .arg(&obj)
        .arg("--out")
        .arg(&json)
        .arg("--png")
        .arg(&png)
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&json).expect("json")).expect("parse");
    assert_eq!(v["handles"].as_array().map(|a| a.len()), Some(30));
    assert_eq!(v["weights"].as_array().map(|a| a.len()), Some(480));
    assert!(std::fs::read(&png).expect("png").starts_with(b"\x89PNG"));
}

#[test]
fn a_generation_killed_midway_leaves_the_take_it_would_replace() {
    let models = [
        tapmo::handles::default_weights(),
        tapmo::diffusion::default_weights(),
    ];
    if let Some(m) = models.iter().find(|m| !m.is_file()) {
        eprintln!(
            "SKIP a_generation_killed_midway_leaves_the_take_it_would_replace: {} not built yet",
            m.display()
        );
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let obj = capsule_obj(dir.path());
    let take = dir.path().join("take.glb");
    let animate = || {
        let mut c = tapmo();
        c.arg("animate")
            .arg("--mesh")
            .arg(&obj)
            .args(["--prompt", "a person walks forward", "--seconds", "2"])
            .args(["--steps", "10", "--out"])
            .arg(&take)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null());
        c
    };
    let t0 = std::time::Instant::now();
    assert!(animate().status().expect("runs").success());
    let whole = t0.elapsed();
    let before = std::fs::read(&take).expect("the first take");
    // Killed at points spread over a whole run (loading, rigging, sampling): the take on disk is the
    // one it would have replaced, byte for byte, or a whole new one.
    for i in 0..6 {
        let mut child = animate().spawn().expect("spawn");
        std::thread::sleep(whole.mul_f64(0.1 + 0.15 * i as f64));
        child.kill().expect("kill -9");
        let _ = child.wait();
        let now = std::fs::read(&take).expect("the take is still there");
        assert!(
            now == before || tapmo::mesh::load(&take).is_ok_and(|c| c.rig.is_some()),
            "after a kill at {:.0} % of a run the take is neither the old one nor a whole new one",
            (10 + 15 * i)
        );
    }
}
