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

/// Whether the shipped handle predictor and diffusion model are there; prints why `test` skips if not.
fn shipped_models_or_skip(test: &str) -> bool {
    let models = [
        tapmo::handles::default_weights(),
        tapmo::diffusion::default_weights(),
    ];
    match models.iter().find(|m| !m.is_file()) {
        Some(m) => {
            eprintln!("SKIP {test}: {} not built yet", m.display());
            false
        }
        None => true,
    }
}

#[test]
fn a_generation_killed_midway_leaves_the_take_it_would_replace() {
    if !shipped_models_or_skip("a_generation_killed_midway_leaves_the_take_it_would_replace") {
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

/// The app's window under Xvfb, generating without end and autosaving after every generation.
struct AppUnderXvfb {
    child: std::process::Child,
    pid: u32,
    killed: bool,
}

impl AppUnderXvfb {
    fn start(data_home: &std::path::Path, pid_file: &std::path::Path) -> Self {
        let _ = std::fs::remove_file(pid_file);
        // `exec` keeps the shell's pid, so the pid written is the app's own (killing xvfb-run would
        // leave the app running).
        let mut child = Command::new("xvfb-run")
            .args(["-a", "-s", "-screen 0 1280x800x24", "sh", "-c"])
            .arg(r#"echo $$ > "$0"; exec "$1" bench ui --generations 1000 --autosave-every 0"#)
            .arg(pid_file)
            .arg(env!("CARGO_BIN_EXE_tapmo"))
            .env("XDG_DATA_HOME", data_home)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("xvfb-run");
        let t = std::time::Instant::now();
        let pid = loop {
            if let Some(pid) = std::fs::read_to_string(pid_file)
                .ok()
                .and_then(|s| s.trim().parse().ok())
            {
                break pid;
            }
            if let Ok(Some(status)) = child.try_wait() {
                panic!("xvfb-run ended before the app started: {status}");
            }
            assert!(t.elapsed().as_secs() < 60, "the app did not start in 60 s");
            std::thread::sleep(std::time::Duration::from_millis(5));
        };
        Self {
            child,
            pid,
            killed: false,
        }
    }

    fn kill(&mut self) {
        if std::mem::replace(&mut self.killed, true) {
            return;
        }
        let _ = Command::new("kill")
            .args(["-9", &self.pid.to_string()])
            .stderr(std::process::Stdio::null())
            .status();
        // xvfb-run ends once its command has, and takes its X server down.
        let t = std::time::Instant::now();
        while self.child.try_wait().ok().flatten().is_none() && t.elapsed().as_secs() < 30 {
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for AppUnderXvfb {
    fn drop(&mut self) {
        self.kill();
    }
}

fn wait_until(what: &str, secs: u64, mut done: impl FnMut() -> bool) {
    let t = std::time::Instant::now();
    while !done() {
        assert!(
            t.elapsed().as_secs() < secs,
            "timed out after {secs} s waiting for {what}"
        );
        std::thread::sleep(std::time::Duration::from_micros(100));
    }
}

/// `kill -9` of the real app in a window while it generates and while it writes its autosave (the
/// moment the temporary file appears), four sessions in a row: afterwards every autosave on disk loads
/// — the old version or the new one, never a broken file — and each new session keeps the killed
/// one's autosave aside (`autosave.previous.tapmo`) instead of writing over it.
#[test]
fn the_app_killed_while_generating_or_autosaving_leaves_whole_autosaves() {
    let test = "the_app_killed_while_generating_or_autosaving_leaves_whole_autosaves";
    if !shipped_models_or_skip(test) {
        return;
    }
    let xvfb = Command::new("xvfb-run")
        .arg("--help")
        .output()
        .is_ok_and(|o| o.status.success());
    if !xvfb {
        assert!(
            std::env::var("TAPMO_REQUIRE_TOOLS").as_deref() != Ok("1"),
            "{test}: xvfb-run is required here (TAPMO_REQUIRE_TOOLS=1) but not installed"
        );
        eprintln!(
            "SKIP {test}: xvfb-run is not installed (the app needs a display); .ci/run installs it"
        );
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let data = dir.path().join("data");
    let folder = data.join("tapmo");
    let autosave = folder.join("autosave.tapmo");
    let previous = folder.join("autosave.previous.tapmo");
    let pid_file = dir.path().join("pid");
    let loads = |path: &std::path::Path, round: usize| {
        let p = tapmo::project::Project::load(path)
            .unwrap_or_else(|e| panic!("round {round}: {} does not load: {e:#}", path.display()));
        assert!(
            !p.takes.is_empty(),
            "round {round}: {} has no take",
            path.display()
        );
    };
    let mut rng = tapmo::math::Rng(11);
    let mut caught_writing = 0;
    let mut killed_pids = Vec::new();
    for round in 0..4 {
        let earlier = std::fs::read(&autosave).ok();
        let mut app = AppUnderXvfb::start(&data, &pid_file);
        let tmp = folder.join(format!(".autosave.tapmo.tmp-{}", app.pid));
        if round % 2 == 0 {
            // During an autosave write: killed the moment its temporary file appears.
            wait_until("an autosave write", 180, || tmp.exists());
            app.kill();
            let caught = tmp.exists();
            caught_writing += usize::from(caught);
            eprintln!(
                "round {round}: killed {} an autosave write",
                if caught { "during" } else { "just after" }
            );
        } else {
            // During a generation, after this session's first autosave.
            wait_until("this session's first autosave", 180, || {
                std::fs::read(&autosave).is_ok_and(|b| Some(&b) != earlier.as_ref())
            });
            std::thread::sleep(std::time::Duration::from_millis(
                200 + rng.below(1500) as u64,
            ));
            app.kill();
            eprintln!("round {round}: killed during a generation");
        }
        killed_pids.push(app.pid);
        if autosave.exists() {
            loads(&autosave, round);
        }
        if earlier.is_some() {
            // This session autosaved (or began to), so the killed one's autosave was set aside whole.
            assert_eq!(
                std::fs::read(&previous).ok(),
                earlier,
                "round {round}: the earlier session's autosave was not kept as it was"
            );
            loads(&previous, round);
        }
    }
    assert!(
        caught_writing >= 1,
        "no kill landed during an autosave write: the test did not test it"
    );
    // The killed writers' temporaries go with the next autosave that completes.
    let mut app = AppUnderXvfb::start(&data, &pid_file);
    let before = std::fs::read(&autosave).ok();
    wait_until("an autosave after the kills", 180, || {
        std::fs::read(&autosave).is_ok_and(|b| Some(&b) != before.as_ref())
    });
    app.kill();
    for pid in killed_pids {
        let left = folder.join(format!(".autosave.tapmo.tmp-{pid}"));
        assert!(!left.exists(), "{} is left behind", left.display());
    }
}
