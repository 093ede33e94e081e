//! `bake` on real characters: fit error table, Khronos validator, and Blender's evaluation of our files.

use crate::common;

use glam::Vec3;
use std::process::Command;
use tapmo::bake::{BakeOptions, bake};
use tapmo::export::{ExportOptions, export_glb};
use tapmo::motion::drive;

/// A spread of packs: animals, dinosaurs, fish, enemies, mechs, platformer, knight, cyberpunk.
const CHARACTERS: &[&str] = &[
    "animals_pack/Horse.glb",
    "animals_pack/Fox.glb",
    "animals_pack/Stag.glb",
    "dinosaurs_pack/Trex.glb",
    "dinosaurs_pack/Apatosaurus.glb",
    "fish_pack/Shark.glb",
    "cute_fish_pack/Clownfish.glb",
    "easy_enemies_pack/Spider.glb",
    "easy_enemies_pack/Snake.glb",
    "mech_pack/George.glb",
    "platformer_game_pack/Character.glb",
    "single_knight_pack/KnightCharacter.glb",
    "cyberpunk_pack/Enemy_2Legs.glb",
    "ultimate_space_pack/Astronaut_FinnTheFrog-transformed.glb",
];

/// The first clip and the first locomotion clip, if different.
fn clips_of(rig: &tapmo::rig::SkeletalRig) -> Vec<String> {
    let mut out: Vec<String> = rig
        .clips
        .first()
        .map(|c| c.name.clone())
        .into_iter()
        .collect();
    for key in ["Walk", "Gallop", "Swim", "Run", "Fly"] {
        if let Some(c) = rig.clips.iter().find(|c| c.name.contains(key)) {
            if !out.contains(&c.name) {
                out.push(c.name.clone());
            }
            break;
        }
    }
    out
}

#[test]
fn bake_matches_the_skeleton_within_one_percent() {
    let Some(data) = common::data_or_skip("bake_matches_the_skeleton_within_one_percent") else {
        return;
    };
    let q = data.join("quaternius");
    println!(
        "| character | clip | frames | joints → handles | mean error (% height) | worst frame (%) |"
    );
    println!("|---|---|---|---|---|---|");
    let mut rows = 0;
    let mut characters = 0;
    for rel in CHARACTERS {
        let path = q.join(rel);
        let c = match tapmo::mesh::load(&path) {
            Ok(c) => c,
            // Draco-compressed packs cannot be read; that error must say so.
            Err(e) => {
                assert!(e.to_string().contains("Draco"), "{rel}: {e}");
                println!("| {rel} | — | — | — | not loadable: Draco | — |");
                continue;
            }
        };
        let rig = c.rig.as_ref().expect("rigged");
        characters += 1;
        for clip in clips_of(rig) {
            let b = bake(&c, &clip, &BakeOptions::default()).expect("bake");
            println!(
                "| {rel} | {clip} | {} | {} → {} | {:.3} | {:.3} |",
                b.motion.frame_count(),
                rig.skeleton.len(),
                b.rig.handle_count(),
                b.mean_error * 100.0,
                b.worst_frame_error * 100.0
            );
            assert!(
                b.mean_error <= 0.01,
                "{rel} '{clip}': mean error {:.3} % of height",
                b.mean_error * 100.0
            );
            assert!(b.rig.handle_count() <= 30);
            rows += 1;
        }
    }
    assert!(
        characters >= 10 && rows >= 10,
        "{characters} characters, {rows} clips"
    );
}

#[test]
fn khronos_validator_accepts_bake_output() {
    let Some(data) = common::data_or_skip("khronos_validator_accepts_bake_output") else {
        return;
    };
    let Some(node_modules) = common::validator_or_skip("khronos_validator_accepts_bake_output")
    else {
        return;
    };
    let dir = tempfile::tempdir().expect("tempdir");
    let mut checked = 0;
    for rel in [
        "animals_pack/Horse.glb",
        "dinosaurs_pack/Trex.glb",
        "fish_pack/Shark.glb",
        "mech_pack/George.glb",
        "platformer_game_pack/Character.glb",
        "easy_enemies_pack/Spider.glb",
    ] {
        let c = tapmo::mesh::load(&data.join("quaternius").join(rel)).expect("load");
        let clip = clips_of(c.rig.as_ref().expect("rigged"))
            .pop()
            .expect("a clip");
        let b = bake(&c, &clip, &BakeOptions::default()).expect("bake");
        let out = dir.path().join(format!("{checked}.glb"));
        export_glb(&out, &c.mesh, &b.rig, &b.motion, &ExportOptions::default()).expect("export");
        let (errors, warnings, messages) = common::validate(&node_modules, &out);
        println!("{rel} '{clip}': {errors} errors, {warnings} warnings");
        assert_eq!((errors, warnings), (0, 0), "{rel}: {messages}");
        checked += 1;
    }
    assert!(checked >= 5);
}

/// Blender's evaluated vertices of `glb` at `frames` (20 fps), in glTF axes and in the order of `ours`
/// (matched by rest position: Blender may reorder vertices).
fn blender_frames(glb: &std::path::Path, ours: &[Vec3], frames: &[usize]) -> Vec<Vec<Vec3>> {
    let json = glb.with_extension("json");
    let out = Command::new("blender")
        .args(["-b", "--factory-startup", "--python"])
        .arg(common::repo().join("tools/blender_eval.py"))
        .arg("--")
        .arg(glb)
        .arg(&json)
        .arg("20")
        .args(frames.iter().map(|f| f.to_string()))
        .output()
        .expect("blender runs");
    assert!(
        json.is_file(),
        "Blender wrote nothing:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&json).expect("read")).expect("json");
    // Blender is Z-up: (x, y, z)_blender = (x, −z, y)_glTF.
    let to_gltf = |p: &serde_json::Value| {
        let a: Vec<f32> = p
            .as_array()
            .expect("xyz")
            .iter()
            .map(|x| x.as_f64().unwrap_or(f64::NAN) as f32)
            .collect();
        Vec3::new(a[0], a[2], -a[1])
    };
    let rest_b: Vec<Vec3> = v["rest"]
        .as_array()
        .expect("rest")
        .iter()
        .map(to_gltf)
        .collect();
    // For each of our vertices, one of Blender's at the same rest position.
    let map: Vec<usize> = ours
        .iter()
        .map(|p| {
            (0..rest_b.len())
                .min_by(|&a, &b| {
                    (rest_b[a] - *p)
                        .length_squared()
                        .total_cmp(&(rest_b[b] - *p).length_squared())
                })
                .expect("vertices")
        })
        .collect();
    frames
        .iter()
        .map(|f| {
            let b: Vec<Vec3> = v["frames"][f.to_string()]
                .as_array()
                .expect("frame")
                .iter()
                .map(to_gltf)
                .collect();
            map.iter().map(|&i| b[i]).collect()
        })
        .collect()
}

#[test]
fn blender_evaluates_our_export_like_drive() {
    let test = "blender_evaluates_our_export_like_drive";
    let Some(data) = common::data_or_skip(test) else {
        return;
    };
    if !common::tool_or_skip(
        test,
        "blender",
        "it checks that Blender imports and plays our GLB exactly",
    ) {
        return;
    }
    let c = tapmo::mesh::load(&data.join("quaternius/mech_pack/George.glb")).expect("load");
    let b = bake(&c, "Walk", &BakeOptions::default()).expect("bake");
    let dir = tempfile::tempdir().expect("tempdir");
    let height = c.mesh.height();
    let n = b.motion.frame_count();
    let frames: Vec<usize> = (0..n).step_by(10).collect();
    let worst = |a: &[Vec3], b: &[Vec3]| {
        a.iter()
            .zip(b)
            .map(|(p, q)| (*p - *q).length())
            .fold(0.0f32, f32::max)
    };
    // On the handle bones: Blender plays what `drive` computes.
    let glb = dir.path().join("george.glb");
    export_glb(&glb, &c.mesh, &b.rig, &b.motion, &ExportOptions::default()).expect("export");
    for (f, blender) in frames
        .iter()
        .zip(blender_frames(&glb, &c.mesh.positions, &frames))
    {
        let max = worst(
            &blender,
            &drive(&c.mesh.positions, &b.rig, &b.motion.frame(*f)),
        );
        println!(
            "handle bones, frame {f}: max |Blender − drive| = {:.2e} × height",
            max / height
        );
        assert!(max <= 1e-3 * height, "frame {f}: {max} > 1e-3 × {height}");
    }
    // On George's own skeleton: Blender plays what his own skin makes of the fitted clip.
    let skeletal = c.rig.as_ref().expect("George is rigged");
    let (clip, fit) =
        tapmo::export::clip_on_skeleton(&c.mesh.positions, skeletal, &b.rig, &b.motion, "Walk")
            .expect("fit");
    println!("own skeleton: fit {:.3} % of height", fit.mean * 100.0);
    let glb = dir.path().join("george_own.glb");
    tapmo::export::export_skeletal_glb(&glb, &c.mesh, skeletal, std::slice::from_ref(&clip))
        .expect("export");
    let ib = skeletal.skeleton.inverse_bind();
    for (f, blender) in frames
        .iter()
        .zip(blender_frames(&glb, &c.mesh.positions, &frames))
    {
        let ours = skeletal.pose(&c.mesh.positions, &clip, *f, &ib);
        let max = worst(&blender, &ours);
        println!(
            "own skeleton, frame {f}: max |Blender − our skin| = {:.2e} × height",
            max / height
        );
        assert!(max <= 1e-3 * height, "frame {f}: {max} > 1e-3 × {height}");
    }
}
