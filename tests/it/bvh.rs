//! A real Bandai Namco BVH clip: loads, resamples to 20 fps, drives a skeleton; BVH write/read round trip.

use crate::common;

use glam::Vec3;
use std::process::Command;
use tapmo::rig::bvh::{BvhUnits, load_bvh, parse_bvh, write_bvh};
use tapmo::rig::{SkinWeights, linear_blend_skinning};

const MEMBER: &str = "Bandai-Namco-Research-Motiondataset-1/data/dataset-1_walk_normal_001.bvh";

#[test]
fn bandai_clip_loads_resamples_and_drives() {
    let Some(data) = common::data_or_skip("bandai_clip_loads_resamples_and_drives") else {
        return;
    };
    let dir = tempfile::tempdir().expect("tempdir");
    let status = Command::new("tar")
        .arg("xJf")
        .arg(data.join("bandai/Bandai-Namco-Research-Motiondataset-1.tar.xz"))
        .arg("-C")
        .arg(dir.path())
        .arg(MEMBER)
        .status()
        .expect("tar runs");
    assert!(status.success());
    let path = dir.path().join(MEMBER);
    let text = std::fs::read_to_string(&path).expect("read");
    let native = parse_bvh(&path, &text, BvhUnits::Auto).expect("parse");
    assert!(
        (native.clip.fps - 30.0).abs() < 0.01,
        "fps {}",
        native.clip.fps
    );
    assert_eq!(native.scale, 0.01, "centimetres detected");
    let (skeleton, clip) = load_bvh(&path, BvhUnits::Auto).expect("load");
    println!(
        "{} joints, {} frames at 30 fps → {} at 20 fps",
        skeleton.len(),
        native.clip.frame_count(),
        clip.frame_count()
    );
    assert!(skeleton.len() >= 22);
    let expected = ((native.clip.frame_count() - 1) as f32 / 30.0 * 20.0).floor() as usize + 1;
    assert_eq!(clip.frame_count(), expected);

    // Frame 10 at 20 fps is t = 0.5 s = frame 15 at 30 fps.
    let a = skeleton.world_from_joint(&clip.frames[10]);
    let b = native.skeleton.world_from_joint(&native.clip.frames[15]);
    for (x, y) in a.iter().zip(&b) {
        assert!((x.w_axis - y.w_axis).length() < 1e-4);
    }
    // A standing person: the head joint (base of the skull) is 1.1–2.0 m above the toes.
    let head = skeleton.find("Head").expect("Head joint");
    let foot = skeleton
        .find("Toes_L")
        .or_else(|| skeleton.find("Foot_L"))
        .expect("a foot joint");
    let w0 = skeleton.world_from_joint(&clip.frames[0]);
    let stature = w0[head].w_axis.y - w0[foot].w_axis.y;
    assert!((1.1..2.0).contains(&stature), "stature {stature} m");
    // Walking: the hips travel more than half a metre over the clip.
    let hips = skeleton.find("Hips").expect("Hips");
    let last = skeleton.world_from_joint(&clip.frames[clip.frame_count() - 1]);
    let travel = (last[hips].w_axis - w0[hips].w_axis).truncate() * Vec3::new(1.0, 0.0, 1.0);
    println!(
        "stature {stature:.2} m, hips travel {:.2} m",
        travel.length()
    );
    assert!(travel.length() > 0.5);

    // Skinning points bound rigidly at the rest joints reproduces forward kinematics.
    let rest: Vec<Vec3> = skeleton
        .rest_world_from_joint()
        .iter()
        .map(|m| m.w_axis.truncate())
        .collect();
    let mut skin = SkinWeights::new();
    for j in 0..skeleton.len() {
        skin.push([(j as u32, 1.0)], 0);
    }
    let ib = skeleton.inverse_bind();
    for f in [0, clip.frame_count() / 2, clip.frame_count() - 1] {
        let posed = linear_blend_skinning(
            &rest,
            &skin,
            &skeleton.skinning_matrices(&clip.frames[f], &ib),
        );
        let fk = skeleton.world_from_joint(&clip.frames[f]);
        for (p, m) in posed.iter().zip(&fk) {
            assert!((*p - m.w_axis.truncate()).length() < 1e-4);
        }
    }

    // Round trip through our writer.
    let written = write_bvh(&native.skeleton, &native.clip, 100.0);
    let again = parse_bvh(&path, &written, BvhUnits::Scale(0.01)).expect("re-read");
    assert_eq!(again.skeleton.names, native.skeleton.names);
    assert_eq!(again.clip.frame_count(), native.clip.frame_count());
    let mut worst = 0.0f32;
    for (fa, fb) in native.clip.frames.iter().zip(&again.clip.frames) {
        let (wa, wb) = (
            native.skeleton.world_from_joint(fa),
            again.skeleton.world_from_joint(fb),
        );
        for (x, y) in wa.iter().zip(&wb) {
            worst = worst.max((x.w_axis - y.w_axis).length());
        }
    }
    println!("BVH round trip: worst joint position difference {worst:.2e} m");
    assert!(worst < 1e-4);
}
