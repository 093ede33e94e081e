//! Export → import round trips: what we write, we read back and it moves the same.

use crate::common;

use glam::{Mat3, Vec3};
use tapmo::bake::{BakeOptions, bake};
use tapmo::export::{ExportOptions, Influences, NamedMotion, glb_bytes, glb_takes_bytes};
use tapmo::mesh::{load_gltf_bytes, load_obj_bytes, shapes};
use tapmo::motion::{HandleFrame, HandleMotion, HandleRig, drive};
use tapmo::rig::SkeletalRig;

fn synthetic() -> (tapmo::mesh::Mesh, HandleRig, HandleMotion) {
    let mesh = shapes::capsule(40, 24);
    let k = 6;
    let rig = HandleRig::banded(&mesh.positions, k, 6.0);
    let mut motion = HandleMotion::new(k, 20.0);
    for f in 0..15 {
        let mut fr = HandleFrame::rest(k);
        for h in 1..k {
            fr.local_rotation[h] = Mat3::from_rotation_z(0.1 * f as f32 * h as f32 / k as f32);
            fr.local_translation[h] = Vec3::new(0.0, 0.01 * f as f32, 0.0);
        }
        fr.root_rotation = Mat3::from_rotation_y(0.2 * f as f32);
        fr.root_translation = Vec3::new(0.0, 0.0, 0.1 * f as f32);
        motion.push_frame(&fr);
    }
    (mesh, rig, motion)
}

/// The synthetic character with predicted-style handle names (`hNN.<slot>`, one free handle).
fn synthetic_with_slots() -> (tapmo::mesh::Mesh, HandleRig, HandleMotion) {
    let (mesh, mut rig, motion) = synthetic();
    rig.names = [
        "h00.root",
        "h01.spine",
        "h02.chest",
        "h03.neck",
        "h04.head",
        "h18",
    ]
    .map(String::from)
    .to_vec();
    (mesh, rig, motion)
}

/// Drives the reloaded file with its own skeleton and compares with `drive` on the original.
fn assert_reload_moves_the_same(
    mesh: &tapmo::mesh::Mesh,
    rig: &HandleRig,
    motion: &HandleMotion,
    bytes: &[u8],
    tolerance: f32,
) {
    let back = load_gltf_bytes(std::path::Path::new("roundtrip.glb"), bytes).expect("reload");
    assert_eq!(back.mesh.vertex_count(), mesh.vertex_count());
    assert_eq!(back.mesh.triangles.len(), mesh.triangles.len());
    for (a, b) in mesh.positions.iter().zip(&back.mesh.positions) {
        assert!((*a - *b).length() < 1e-5);
    }
    let srig: &SkeletalRig = back.rig.as_ref().expect("skinned");
    assert_eq!(srig.skeleton.len(), rig.handle_count() + 1);
    assert_eq!(srig.clips.len(), 1);
    let clip = &srig.clips[0];
    assert_eq!(clip.frame_count(), motion.frame_count());
    let ib = srig.skeleton.inverse_bind();
    let height = mesh.height();
    for f in 0..motion.frame_count() {
        let ours = drive(&mesh.positions, rig, &motion.frame(f));
        let theirs = srig.pose(&back.mesh.positions, clip, f, &ib);
        let worst = ours
            .iter()
            .zip(&theirs)
            .map(|(a, b)| (*a - *b).length())
            .fold(0.0f32, f32::max);
        assert!(worst <= tolerance * height, "frame {f}: {worst}");
    }
}

#[test]
fn synthetic_export_reloads_and_moves_the_same() {
    let (mesh, rig, motion) = synthetic();
    // 6 handles with smooth weights: 8 influences keep all of them, so the round trip is exact.
    let (bytes, report) = glb_bytes(
        &mesh,
        &rig,
        &motion,
        &ExportOptions {
            influences: Influences::Eight,
            ..Default::default()
        },
    );
    assert_eq!(report.influences, 8);
    assert_reload_moves_the_same(&mesh, &rig, &motion, &bytes, 1e-5);
    // With 4 the error is what the report says.
    let (bytes, report) = glb_bytes(
        &mesh,
        &rig,
        &motion,
        &ExportOptions {
            influences: Influences::Four,
            ..Default::default()
        },
    );
    assert!(report.top4_max > 0.0);
    assert_reload_moves_the_same(
        &mesh,
        &tapmo::export::truncate_rig(&rig, 4),
        &motion,
        &bytes,
        1e-5,
    );
}

#[test]
fn export_writes_a_named_bone_tree_and_every_take() {
    let (mesh, rig, motion) = synthetic_with_slots();
    let k = rig.handle_count();
    let mut back_and_forth = HandleMotion::new(k, 20.0);
    for f in (0..motion.frame_count()).rev().step_by(2) {
        back_and_forth.push_frame(&motion.frame(f));
    }
    let takes = [
        NamedMotion {
            name: "wave",
            motion: &motion,
        },
        NamedMotion {
            name: "wave",
            motion: &back_and_forth,
        },
    ];
    let options = ExportOptions {
        influences: Influences::Eight,
        ..Default::default()
    };
    let (bytes, _) = glb_takes_bytes(&mesh, &rig, &takes, &options);
    let back = load_gltf_bytes(std::path::Path::new("takes.glb"), &bytes).expect("reload");
    let srig = back.rig.as_ref().expect("skinned");
    let sk = &srig.skeleton;
    // Bones named after their slots, in a chain up the banded body (each band meets the next), heads
    // at the joints between bands rather than at the band centres.
    let bones = ["hips", "spine", "chest", "neck", "head", "h18"];
    let rest = sk.rest_world_from_joint();
    for (b, name) in bones.iter().enumerate() {
        let j = sk
            .find(name)
            .unwrap_or_else(|| panic!("bone {name} in {:?}", sk.names));
        let parent = sk.parents[j].map(|p| sk.names[p].as_str());
        let want = if b == 0 { "root" } else { bones[b - 1] };
        assert_eq!(parent, Some(want), "{name}");
        if b > 0 {
            let y = rest[j].w_axis.y;
            let (lo, hi) = (rig.handles[b - 1].y, rig.handles[b].y);
            assert!(
                y > lo.min(hi) && y < lo.max(hi),
                "{name} head at y {y}, between {lo} and {hi}"
            );
        }
    }
    // Every take, named uniquely, moves the mesh as `drive` does.
    assert_eq!(srig.clips.len(), 2);
    assert_eq!(srig.clips[0].name, "wave");
    assert_eq!(srig.clips[1].name, "wave.001");
    let ib = sk.inverse_bind();
    for (clip, m) in srig.clips.iter().zip([&motion, &back_and_forth]) {
        assert_eq!(clip.frame_count(), m.frame_count());
        for f in 0..m.frame_count() {
            let ours = drive(&mesh.positions, &rig, &m.frame(f));
            let theirs = srig.pose(&back.mesh.positions, clip, f, &ib);
            for (a, b) in ours.iter().zip(&theirs) {
                assert!(
                    (*a - *b).length() <= 1e-5 * mesh.height(),
                    "{}: frame {f}",
                    clip.name
                );
            }
        }
    }
}

#[test]
fn a_motion_the_skeleton_can_make_is_written_onto_it_exactly() {
    // A skinned character (the synthetic take reloaded: a bone tree whose skin is the handle weights),
    // posed by turning its own joints; the same poses as a handle motion must come back through the fit.
    let (mesh, _, motion) = synthetic();
    // Bands as sharp as an artist's skin (two influences across each joint).
    let mut rig = HandleRig::banded(&mesh.positions, 6, 20.0);
    let options = ExportOptions {
        influences: Influences::Eight,
        ..Default::default()
    };
    let (bytes, _) = glb_bytes(&mesh, &rig, &motion, &options);
    let back = load_gltf_bytes(std::path::Path::new("own.glb"), &bytes).expect("reload");
    let srig = back.rig.as_ref().expect("skinned");
    let sk = &srig.skeleton;
    let ib = sk.inverse_bind();
    let bone_of: Vec<usize> = tapmo::export::bone_names(&rig)
        .iter()
        .map(|n| sk.find(n).expect("bone"))
        .collect();
    let k = rig.handle_count();
    let mut handles = HandleMotion::new(k, 20.0);
    for f in 0..12 {
        let mut pose = sk.rest_local.clone();
        for (j, t) in pose.iter_mut().enumerate().skip(1) {
            // A bend that grows by 0.02 rad a joint each frame (about a limb's speed at 20 fps).
            t.rotation = glam::Quat::from_rotation_z(0.02 * f as f32 * j as f32)
                * glam::Quat::from_rotation_x(0.01 * f as f32);
        }
        pose[bone_of[0]].translation += Vec3::new(0.02 * f as f32, 0.0, 0.01 * f as f32);
        let s = sk.skinning_matrices(&pose, &ib);
        let mut fr = HandleFrame::rest(k);
        for h in 0..k {
            let (_, r, t) = s[bone_of[h]].to_scale_rotation_translation();
            let r = Mat3::from_quat(r);
            fr.local_rotation[h] = r;
            fr.local_translation[h] = t - rig.handles[h] + r * rig.handles[h];
        }
        handles.push_frame(&fr);
    }
    // The reloaded mesh is the rest mesh; the rig's weights are the skin's.
    rig.weights = tapmo::export::truncate_rig(&rig, 8).weights;
    let (clip, fit) =
        tapmo::export::clip_on_skeleton(&back.mesh.positions, srig, &rig, &handles, "bend")
            .expect("fit");
    assert_eq!(clip.frame_count(), 12);
    assert_eq!(clip.name, "bend");
    assert!(fit.mean < 1e-3 && fit.max < 1e-2, "{fit:?}");
    // A mesh whose vertex count differs from the skin is refused, not fitted.
    let err = tapmo::export::clip_on_skeleton(&mesh.positions[..10], srig, &rig, &handles, "x")
        .unwrap_err()
        .to_string();
    assert!(err.contains("vertices"), "{err}");
}

#[test]
fn bvh_of_the_bone_tree_reads_back_with_the_same_joint_positions() {
    let (mesh, rig, motion) = synthetic_with_slots();
    let tree = tapmo::export::BoneTree::new(&mesh.positions, &rig);
    let (skeleton, clip) = tree.skeleton_and_clip(&rig, &motion, "bend");
    // The tree's joints are where the bones are: each bone's world origin is its head carried by W_k.
    for f in 0..motion.frame_count() {
        let fk = skeleton.world_from_joint(&clip.frames[f]);
        let w = motion.frame(f).world_rigids(&rig.handles);
        for b in 0..rig.handle_count() {
            let want = w[b].apply(tree.head[b]);
            assert!(
                (fk[b + 1].w_axis.truncate() - want).length() < 1e-4,
                "frame {f} bone {b}"
            );
        }
    }
    // Scaled joints are baked out (BVH has no scale), world positions kept.
    let mut scaled = skeleton.clone();
    scaled.rest_local[0].scale = Vec3::splat(100.0);
    for t in scaled.rest_local.iter_mut().skip(1) {
        t.translation /= 100.0;
    }
    let mut scaled_clip = clip.clone();
    for fr in &mut scaled_clip.frames {
        fr[0].scale = Vec3::splat(100.0);
        for t in fr.iter_mut().skip(1) {
            t.translation /= 100.0;
        }
    }
    let (flat, flat_clip) = tapmo::rig::bvh::without_scale(&scaled, &scaled_clip);
    let text = tapmo::rig::bvh::write_bvh(&flat, &flat_clip, 1.0);
    let back = tapmo::rig::bvh::parse_bvh(
        std::path::Path::new("take.bvh"),
        &text,
        tapmo::rig::bvh::BvhUnits::Scale(1.0),
    )
    .expect("our BVH reads back");
    assert_eq!(back.skeleton.names, skeleton.names);
    assert_eq!(back.clip.frame_count(), clip.frame_count());
    for f in 0..clip.frame_count() {
        let a = skeleton.world_from_joint(&clip.frames[f]);
        let b = back.skeleton.world_from_joint(&back.clip.frames[f]);
        for (j, (x, y)) in a.iter().zip(&b).enumerate() {
            let d = (x.w_axis.truncate() - y.w_axis.truncate()).length();
            assert!(d < 1e-3, "frame {f} joint {}: {d}", skeleton.names[j]);
        }
    }
}

#[test]
fn obj_round_trip() {
    let mesh = shapes::capsule(10, 8);
    let text = shapes::to_obj(&mesh);
    let back = load_obj_bytes(std::path::Path::new("capsule.obj"), text.as_bytes()).expect("load");
    // tobj renumbers vertices in order of first use: compare the faces' corners.
    assert_eq!(back.triangles.len(), mesh.triangles.len());
    for (ta, tb) in mesh.triangles.iter().zip(&back.triangles) {
        for (a, b) in ta.iter().zip(tb) {
            assert_eq!(mesh.positions[*a as usize], back.positions[*b as usize]);
            assert!((mesh.uvs[*a as usize] - back.uvs[*b as usize]).length() < 1e-6);
            assert!((mesh.normals[*a as usize] - back.normals[*b as usize]).length() < 1e-5);
        }
    }
}

#[test]
fn quaternius_bake_reloads_and_moves_the_same() {
    let Some(data) = common::data_or_skip("quaternius_bake_reloads_and_moves_the_same") else {
        return;
    };
    let c = tapmo::mesh::load(&data.join("quaternius/dinosaurs_pack/Trex.glb")).expect("load");
    let b = bake(&c, "TRex_Run", &BakeOptions::default()).expect("bake");
    let (bytes, _) = glb_bytes(&c.mesh, &b.rig, &b.motion, &ExportOptions::default());
    assert_reload_moves_the_same(&c.mesh, &b.rig, &b.motion, &bytes, 1e-5);
}

#[test]
fn textures_and_materials_survive_export() {
    let Some(data) = common::data_or_skip("textures_and_materials_survive_export") else {
        return;
    };
    for rel in ["mech_pack/George.glb", "animals_pack/Horse.glb"] {
        let c = tapmo::mesh::load(&data.join("quaternius").join(rel)).expect("load");
        let clip = c.rig.as_ref().expect("rigged").clips[0].name.clone();
        let b = bake(&c, &clip, &BakeOptions::default()).expect("bake");
        let (bytes, _) = glb_bytes(&c.mesh, &b.rig, &b.motion, &ExportOptions::default());
        let back = load_gltf_bytes(std::path::Path::new(rel), &bytes).expect("reload");
        assert_eq!(back.mesh.materials.len(), c.mesh.materials.len(), "{rel}");
        for (a, m) in c.mesh.materials.iter().zip(&back.mesh.materials) {
            assert_eq!(a.base_color, m.base_color, "{rel}");
            assert_eq!(a.base_color_texture, m.base_color_texture, "{rel}");
        }
        assert_eq!(back.mesh.groups.len(), c.mesh.groups.len());
        if !c.mesh.uvs.is_empty()
            && c.mesh
                .materials
                .iter()
                .any(|m| m.base_color_texture.is_some())
        {
            assert_eq!(back.mesh.uvs, c.mesh.uvs, "{rel}: UVs");
        }
    }
}

#[test]
fn truncation_error_is_reported_for_dense_weights() {
    let (mesh, rig, motion) = synthetic();
    let (_, report) = glb_bytes(&mesh, &rig, &motion, &ExportOptions::default());
    println!(
        "6 smooth handles: top-4 vs all mean {:.4} % max {:.4} % of height; top-8 {:.4} % → {} influences",
        report.top4_mean * 100.0,
        report.top4_max * 100.0,
        report.top8_max * 100.0,
        report.influences
    );
    assert!(report.top4_max > report.top8_max);
    assert_eq!(report.top8_max, 0.0, "6 handles fit in 8 slots");
    assert_eq!(
        report.influences,
        if report.top4_max > 1e-3 { 8 } else { 4 }
    );
}

#[test]
fn an_exported_take_reads_back_as_its_handle_motion() {
    let (mesh, rig, motion) = synthetic();
    let (bytes, _) = glb_bytes(&mesh, &rig, &motion, &ExportOptions::default());
    let path = std::path::Path::new("take.glb");
    let back = load_gltf_bytes(path, &bytes).expect("reload");
    let read = tapmo::export::motion_from_export(path, &back, &mesh.positions, &rig)
        .expect("a TapMo take");
    assert_eq!(read.frame_count(), motion.frame_count());
    for (a, b) in read.data.iter().zip(&motion.data) {
        assert!((a - b).abs() < 1e-4, "{a} vs {b}");
    }
    // Another rig (one handle fewer) is refused, naming the file and the joint.
    let other = HandleRig::banded(&mesh.positions, 5, 6.0);
    let err = tapmo::export::motion_from_export(path, &back, &mesh.positions, &other)
        .unwrap_err()
        .to_string();
    assert!(err.contains("take.glb") && err.contains("joint"), "{err}");
    // A mesh without a skin is refused.
    let plain = tapmo::mesh::Character {
        mesh: mesh.clone(),
        rig: None,
    };
    let err = tapmo::export::motion_from_export(path, &plain, &mesh.positions, &rig)
        .unwrap_err()
        .to_string();
    assert!(err.contains("skin"), "{err}");
}

#[test]
fn procedural_characters_reload_with_their_skeleton_skin_and_pose() {
    use glam::Quat;
    use tapmo::characters::{Kind, Options, generate};
    let dir = tempfile::tempdir().expect("tempdir");
    let validator =
        common::validator_or_skip("procedural_characters_reload_with_their_skeleton_skin_and_pose");
    for (i, kind) in [Kind::Humanoid, Kind::Quadruped, Kind::Crawler]
        .into_iter()
        .enumerate()
    {
        let p = generate(
            40 + i as u64,
            &Options {
                kind: Some(kind),
                vertices: Some(2000),
            },
        )
        .expect("builds");
        let rig = p.character.rig.as_ref().expect("rigged");
        let path = dir.path().join(format!("{}.glb", p.name));
        tapmo::export::export_skeletal_glb(&path, &p.character.mesh, rig, &[]).expect("writes");
        let back = tapmo::mesh::load(&path).expect("reloads");
        let brig = back.rig.as_ref().expect("the skeleton comes back");
        // The reader may order joints its own way: compare them by name.
        let name_of = |sk: &tapmo::rig::Skeleton, j: Option<usize>| j.map(|j| sk.names[j].clone());
        let tree = |sk: &tapmo::rig::Skeleton| {
            let mut t: Vec<(String, Option<String>)> = (0..sk.len())
                .map(|j| (sk.names[j].clone(), name_of(sk, sk.parents[j])))
                .collect();
            t.sort();
            t
        };
        assert_eq!(tree(&brig.skeleton), tree(&rig.skeleton), "{kind:?}");
        assert_eq!(back.mesh.vertex_count(), p.character.mesh.vertex_count());
        // The same pose (by joint name) through both skins lands every vertex at the same place.
        let turn = |name: &str| Quat::from_rotation_z(0.1 * (name.len() % 5) as f32 - 0.2);
        let pose_of = |c: &tapmo::mesh::Character| {
            let r = c.rig.as_ref().expect("rigged");
            let pose: Vec<tapmo::math::Transform> = r
                .skeleton
                .rest_local
                .iter()
                .zip(&r.skeleton.names)
                .map(|(t, n)| tapmo::math::Transform {
                    rotation: turn(n) * t.rotation,
                    ..*t
                })
                .collect();
            let ib = r.skeleton.inverse_bind();
            tapmo::rig::linear_blend_skinning(
                &c.mesh.positions,
                &r.skin,
                &r.skeleton.skinning_matrices(&pose, &ib),
            )
        };
        let (a, b) = (pose_of(&p.character), pose_of(&back));
        let worst = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (*x - *y).length())
            .fold(0.0, f32::max);
        assert!(
            worst < 1e-4 * p.character.mesh.height(),
            "{kind:?}: {worst}"
        );
        if let Some(nm) = &validator {
            let (errors, warnings, msg) = common::validate(nm, &path);
            assert_eq!((errors, warnings), (0, 0), "{kind:?}: {msg}");
        }
    }
}

/// A full disk during an export (a tiny tmpfs; skipped where mounting is not allowed): the error says the
/// old file is unchanged, it is, and no temporary file is left behind.
#[test]
fn a_full_disk_leaves_the_previous_export_whole_and_says_so() {
    let dir = tempfile::tempdir().expect("temp dir");
    let mounted = std::process::Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=256k", "tmpfs"])
        .arg(dir.path())
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        eprintln!(
            "skipped: cannot mount a small tmpfs here (needs root), so no full disk to test on"
        );
        return;
    }
    struct Unmount<'a>(&'a std::path::Path);
    impl Drop for Unmount<'_> {
        fn drop(&mut self) {
            let _ = std::process::Command::new("umount").arg(self.0).status();
        }
    }
    let _guard = Unmount(dir.path());
    let (mesh, rig, motion) = synthetic();
    let path = dir.path().join("take.glb");
    tapmo::export::export_glb(&path, &mesh, &rig, &motion, &ExportOptions::default())
        .expect("the first export fits");
    let before = std::fs::read(&path).expect("read back");
    // Fill what is left of the disk.
    let filler = vec![7u8; 4096];
    let mut f = std::fs::File::create(dir.path().join("filler")).expect("filler");
    while std::io::Write::write_all(&mut f, &filler).is_ok() {}
    drop(f);
    let bigger = {
        let mut m = motion.clone();
        for _ in 0..40 {
            m.data.extend_from_within(..motion.data.len());
        }
        m
    };
    let err = tapmo::export::export_glb(&path, &mesh, &rig, &bigger, &ExportOptions::default())
        .expect_err("no room for the new file");
    let msg = err.to_string();
    assert!(
        msg.contains("take.glb") && msg.contains("unchanged"),
        "{msg}"
    );
    assert_eq!(std::fs::read(&path).expect("still there"), before);
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .expect("list")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-"))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
}

#[test]
fn a_take_on_the_characters_own_skeleton_reads_back_through_the_rig() {
    use glam::Quat;
    use tapmo::characters::{Kind, Options, generate};
    use tapmo::export::{TakeSource, take_from_export};
    let p = generate(
        7,
        &Options {
            kind: Some(Kind::Humanoid),
            vertices: Some(2000),
        },
    )
    .expect("builds");
    let mesh = &p.character.mesh;
    let srig = p.character.rig.as_ref().expect("rigged");
    // A clip the skeleton makes: every joint turns a little more each frame.
    let sk = &srig.skeleton;
    let frames: Vec<Vec<tapmo::math::Transform>> = (0..12)
        .map(|f| {
            sk.rest_local
                .iter()
                .enumerate()
                .map(|(j, t)| tapmo::math::Transform {
                    rotation: Quat::from_rotation_z(0.02 * f as f32 * ((j % 3) as f32 - 1.0))
                        * t.rotation,
                    ..*t
                })
                .collect()
        })
        .collect();
    let clip = tapmo::rig::Clip {
        name: "wave".into(),
        fps: 30.0,
        frames,
    };
    let bytes =
        tapmo::export::skeletal_glb_bytes(mesh, srig, std::slice::from_ref(&clip)).expect("writes");
    let path = std::path::Path::new("own.glb");
    let back = load_gltf_bytes(path, &bytes).expect("reload");
    // The skin's own joint groups as the handle rig: they can hold the clip almost exactly.
    let (rig, _) = tapmo::bake::handles_from_skin(&mesh.positions, srig, 30);
    let take = take_from_export(path, &back, &mesh.positions, &rig).expect("refitted");
    let TakeSource::Refitted {
        clip: name,
        mean_error,
        ..
    } = take.source
    else {
        panic!("a take on the own skeleton is not a handle take")
    };
    assert_eq!(name, "wave");
    // The reader resamples clips to its own rate: compare with the clip as read.
    let brig = back.rig.as_ref().expect("skinned");
    let read_clip = &brig.clips[0];
    let n = read_clip.frame_count();
    assert_eq!(take.motion.frame_count(), n);
    assert!(mean_error < 0.005, "mean error {mean_error}");
    // The printed error is the truth: the handle motion lands where the skin puts the vertices.
    // (The reader may order joints its own way: pose through the skin as read.)
    let posed = tapmo::bake::pose_clip(&mesh.positions, brig, read_clip);
    let last = drive(&mesh.positions, &rig, &take.motion.frame(n - 1));
    let mean = last
        .iter()
        .zip(&posed[n - 1])
        .map(|(a, b)| (*a - *b).length())
        .sum::<f32>()
        / last.len() as f32;
    assert!(mean < 0.01 * mesh.height(), "{mean}");
    // Split as the motion data is (global = the whole body's best rigid motion), which the sampler's
    // lock reads: splitting it again changes nothing.
    let again = tapmo::motion::canonical::canonicalize(&take.motion, &rig);
    for (a, b) in again.data.iter().zip(&take.motion.data) {
        assert!((a - b).abs() < 1e-3, "{a} vs {b}: not the canonical split");
    }
    // Another mesh is refused, naming the file and what differs.
    let other = shapes::capsule(10, 8);
    let err = take_from_export(
        path,
        &back,
        &other.positions,
        &HandleRig::banded(&other.positions, 4, 6.0),
    )
    .err()
    .expect("another mesh")
    .to_string();
    assert!(err.contains("own.glb") && err.contains("vertices"), "{err}");
}
