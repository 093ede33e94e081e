//! Every reader on a corpus of broken files: a typed error naming the file and the problem, never a panic.

use crate::common;

use std::path::Path;
use tapmo::Error;
use tapmo::rig::bvh::{BvhUnits, load_bvh};

fn load_any(path: &Path) -> Result<(), Error> {
    match path.extension().and_then(|e| e.to_str()) {
        Some("bvh") => load_bvh(path, BvhUnits::Auto).map(|_| ()),
        _ => tapmo::mesh::load(path).map(|_| ()),
    }
}

/// (file, words the message must contain).
const EXPECTED: &[(&str, &str)] = &[
    ("accessor_past_view.gltf", "accessor 0"),
    (
        "animation_target_node_missing.gltf",
        "animation 0 channel 0: targets node 2 of 2",
    ),
    ("animation_times_decreasing.gltf", "increasing"),
    (
        "animation_times_negative.gltf",
        "animation 'a' channel 0: key times from -146432 s to 0 s: expected times from 0 to 24 hours",
    ),
    (
        "animation_times_too_long.gltf",
        "key times from 0 s to 1000000000 s: expected times from 0 to 24 hours",
    ),
    ("bad_channel.bvh", "Wrotation"),
    ("bad_json.gltf", "invalid"),
    ("bad_number.obj", "line 2"),
    ("buffer_too_short.gltf", "buffer 0"),
    ("comments_only.obj", "no triangles"),
    ("draco_required.gltf", "Draco"),
    ("empty.bvh", "HIERARCHY"),
    ("empty.glb", "empty"),
    ("empty.obj", "no triangles"),
    ("external_missing.gltf", "does_not_exist.bin"),
    ("four_channels.bvh", "4 channels"),
    ("frame_time_huge.bvh", "at most 10"),
    ("garbage.obj", "not text"),
    ("header_only.glb", "truncated"),
    ("index_out_of_range.gltf", "out of range"),
    ("index_out_of_range.obj", "line 4"),
    ("joint_out_of_range.gltf", "joint 5 out of range"),
    ("missing_bin_chunk.glb", "binary chunk"),
    ("missing_channels.bvh", "frame 2"),
    ("missing_frames.bvh", "after 1 complete frames"),
    ("nan_positions.gltf", "vertex 1"),
    ("nan_positions.obj", "vertex 1"),
    ("no_mesh.gltf", "no triangles"),
    ("no_motion.bvh", "MOTION"),
    ("no_position.gltf", "POSITION"),
    ("node_cycle.gltf", "node"),
    ("not_a_number.bvh", "'x'"),
    ("random_bytes.glb", "not a glTF file"),
    ("truncated.glb", "truncated"),
    ("unclosed.bvh", "'}'"),
    ("wrong_magic.glb", "not a glTF file"),
    ("zero_frame_time.bvh", "Frame Time"),
    // Found by cargo-fuzz: an indices accessor of type f32 made the gltf crate hit `unreachable!`.
    ("fuzz_indices_type.glb", "does not allow"),
    // Found by cargo-fuzz: an animation target path the gltf crate unwraps unchecked.
    ("fuzz_animation_path.glb", "target path"),
    // Found by cargo-fuzz: gltf-json's validation indexes POSITION before checking it.
    ("fuzz_position_accessor.glb", "refers to accessor"),
];

#[test]
fn every_broken_file_gives_a_typed_error_naming_file_and_problem() {
    let dir = common::repo().join("tests/broken");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("corpus")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e != "py"))
        .collect();
    files.sort();
    assert!(files.len() >= 20, "corpus has {} files", files.len());
    for path in &files {
        let name = path.file_name().and_then(|n| n.to_str()).expect("name");
        let result = std::panic::catch_unwind(|| load_any(path));
        let err = match result {
            Err(_) => panic!("{name}: the reader panicked"),
            Ok(Ok(())) => panic!("{name}: loaded without an error"),
            Ok(Err(e)) => e,
        };
        let msg = err.to_string();
        println!("{msg}");
        assert!(
            msg.contains(name),
            "{name}: the message does not name the file: {msg}"
        );
        assert!(
            matches!(err, Error::Format { .. } | Error::Read { .. }),
            "{name}: {err:?}"
        );
        let (_, words) = EXPECTED
            .iter()
            .find(|(f, _)| *f == name)
            .unwrap_or_else(|| panic!("{name}: no expectation listed"));
        assert!(
            msg.contains(words),
            "{name}: expected the message to mention '{words}': {msg}"
        );
    }
}

#[test]
fn unreadable_paths_and_unknown_formats_are_errors() {
    let missing = Path::new("/nonexistent/dir/char.glb");
    let e = tapmo::mesh::load(missing).expect_err("missing file");
    assert!(
        matches!(e, Error::Read { .. }) && e.to_string().contains("/nonexistent/dir/char.glb"),
        "{e}"
    );
    let dir = tempfile::tempdir().expect("tempdir");
    let as_dir = dir.path().join("folder.obj");
    std::fs::create_dir(&as_dir).expect("mkdir");
    assert!(matches!(
        tapmo::mesh::load(&as_dir),
        Err(Error::Read { .. })
    ));
    let fbx = dir.path().join("model.fbx");
    std::fs::write(&fbx, b"Kaydara FBX Binary").expect("write");
    let e = tapmo::mesh::load(&fbx).expect_err("fbx");
    assert!(
        e.to_string().contains("model.fbx") && e.to_string().contains(".fbx"),
        "{e}"
    );
    assert!(load_bvh(&dir.path().join("none.bvh"), BvhUnits::Auto).is_err());
}
