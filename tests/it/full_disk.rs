//! A full disk while a project is being written (the app's autosave and Save both go through
//! `Project::save`; `kill -9` during a save is tested beside the app's document): the save is an error
//! naming the file, and the old project stays as it was.

use std::path::Path;

use tapmo::motion::{HandleMotion, HandleRig};
use tapmo::project::{FORMAT, Project, SavedRig, SavedTake, Settings};

/// A project of a few megabytes (a 12k-vertex rig, three 6 s takes): far more than the writer may write;
/// `generation` goes into the settings' seed.
fn project(generation: u64) -> Project {
    let mesh = tapmo::mesh::shapes::capsule(120, 100);
    let k = 30;
    let rig = HandleRig::banded(&mesh.positions, k, 4.0);
    let take = |i: usize| SavedTake {
        name: format!("take {i}"),
        settings: Settings::default(),
        locked: None,
        motion: HandleMotion::rest(k, 120, 20.0),
    };
    Project {
        format: FORMAT,
        mesh: "hero.glb".into(),
        rig: Some(SavedRig {
            rig,
            shape_feature: vec![0.25; 64],
        }),
        takes: (0..3).map(take).collect(),
        current: Some(0),
        settings: Settings {
            seed: generation,
            ..Settings::default()
        },
        lock: None,
    }
}

fn temporaries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .expect("read dir")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-"))
        .collect()
}

/// The environment variable that makes [`full_disk_child`] try one save of a large project there.
const FULL_CHILD: &str = "TAPMO_FULL_DISK_TEST_WRITER";

#[test]
#[ignore = "the writer that a_save_onto_a_full_disk_fails_and_keeps_the_old_project runs as a child process"]
fn full_disk_child() {
    let Some(path) = std::env::var_os(FULL_CHILD) else {
        return;
    };
    match project(7).save(Path::new(&path)) {
        Ok(()) => std::process::exit(0),
        Err(e) => {
            eprintln!("SAVE FAILED: {e}");
            std::process::exit(3);
        }
    }
}

#[test]
fn a_save_onto_a_full_disk_fails_and_keeps_the_old_project() {
    // The disk fills up in the middle of the write: the child may write at most 64 KiB per file
    // (RLIMIT_FSIZE, with SIGXFSZ ignored so the write fails with an error instead of killing it).
    if std::process::Command::new("prlimit")
        .arg("--version")
        .output()
        .is_err()
    {
        eprintln!(
            "SKIP a_save_onto_a_full_disk_fails_and_keeps_the_old_project: prlimit (util-linux) is not installed"
        );
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("shot.tapmo");
    let mut small = project(0);
    small.takes.truncate(0);
    small.current = None;
    small.rig = None;
    small.save(&path).expect("a small first save");
    let before = std::fs::read(&path).expect("read");
    let exe = std::env::current_exe().expect("the test binary");
    let out = std::process::Command::new("sh")
        .arg("-c")
        .arg("trap '' XFSZ; exec prlimit --fsize=65536 \"$0\" full_disk::full_disk_child --exact --ignored --test-threads=1 --nocapture")
        .arg(&exe)
        .env(FULL_CHILD, &path)
        .output()
        .expect("run the writer");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        out.status.code(),
        Some(3),
        "the save did not fail as expected: {err}"
    );
    assert!(
        err.contains("shot.tapmo") && err.contains("unchanged"),
        "the error names neither the file nor that it was kept: {err}"
    );
    assert_eq!(
        std::fs::read(&path).expect("read"),
        before,
        "the old project changed"
    );
    assert_eq!(
        temporaries(dir.path()),
        Vec::<String>::new(),
        "a partial temporary was left"
    );
}
