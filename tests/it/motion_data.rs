//! Motion data on a small synthetic Bandai-style archive (made here: 22 joints, 30 fps, centimetres, JSON
//! labels, cfg files, packed as .tar.xz): the archive reader, template bodies, retargeting and facing, the
//! whole `data build` pipeline and the cache round trip. One test reads the real dataset-1 archive when
//! the data is present.
#![allow(clippy::unwrap_used)] // fixture helpers outside #[test] functions

use glam::Vec3;
use std::io::Write;
use std::path::Path;
use std::sync::atomic::AtomicBool;

use tapmo::data::bandai::read_archive;
use tapmo::data::body::{BANDAI_JOINTS, BodyShape, retargeted_clip, template_body};
use tapmo::data::build::{BuildOptions, CAPTIONS_PER_TAKE, MIN_FRAMES, build};
use tapmo::data::cache::{Cache, Split};
use tapmo::handles::HandlePredictor;
use tapmo::handles::model::HandleNetConfig;
use tapmo::mesh::Topology;

/// Parent and offset (cm, standing, Y up; the character's left is +Z, so it faces −X) of each joint.
fn hierarchy() -> Vec<(&'static str, Option<usize>, [f32; 3])> {
    let mut j: Vec<(&'static str, Option<usize>, [f32; 3])> = vec![
        ("joint_Root", None, [0.0, 0.0, 0.0]),
        ("Hips", Some(0), [0.0, 92.0, 0.0]),
        ("Spine", Some(1), [0.0, 12.0, 0.0]),
        ("Chest", Some(2), [0.0, 14.0, 0.0]),
        ("Neck", Some(3), [0.0, 22.0, 0.0]),
        ("Head", Some(4), [0.0, 8.0, 0.0]),
    ];
    for (side, z) in [("L", 1.0f32), ("R", -1.0)] {
        let s = j.len();
        let names: [&'static str; 4] = if side == "L" {
            ["Shoulder_L", "UpperArm_L", "LowerArm_L", "Hand_L"]
        } else {
            ["Shoulder_R", "UpperArm_R", "LowerArm_R", "Hand_R"]
        };
        j.push((names[0], Some(3), [0.0, 18.0, 5.0 * z]));
        j.push((names[1], Some(s), [0.0, 0.0, 12.0 * z]));
        j.push((names[2], Some(s + 1), [0.0, -27.0, 0.0]));
        j.push((names[3], Some(s + 2), [0.0, -24.0, 0.0]));
    }
    for (side, z) in [("L", 1.0f32), ("R", -1.0)] {
        let s = j.len();
        let names: [&'static str; 4] = if side == "L" {
            ["UpperLeg_L", "LowerLeg_L", "Foot_L", "Toes_L"]
        } else {
            ["UpperLeg_R", "LowerLeg_R", "Foot_R", "Toes_R"]
        };
        j.push((names[0], Some(1), [0.0, -6.0, 9.0 * z]));
        j.push((names[1], Some(s), [0.0, -40.0, 0.0]));
        j.push((names[2], Some(s + 1), [0.0, -40.0, 0.0]));
        j.push((names[3], Some(s + 2), [-12.0, -6.0, 0.0]));
    }
    j
}

/// A BVH whose hips move along −X by `speed` cm per frame, with a gentle arm swing.
fn walk_bvh(frames: usize, speed: f32) -> String {
    let h = hierarchy();
    let mut s = String::from("HIERARCHY\n");
    fn open(s: &mut String, h: &[(&str, Option<usize>, [f32; 3])], j: usize, depth: usize) {
        let pad = "  ".repeat(depth);
        let kw = if j == 0 { "ROOT" } else { "JOINT" };
        let o = h[j].2;
        s.push_str(&format!(
            "{pad}{kw} {}\n{pad}{{\n{pad}  OFFSET {} {} {}\n{pad}  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n",
            h[j].0, o[0], o[1], o[2]
        ));
        let children: Vec<usize> = (0..h.len()).filter(|&c| h[c].1 == Some(j)).collect();
        if children.is_empty() {
            s.push_str(&format!(
                "{pad}  End Site\n{pad}  {{\n{pad}    OFFSET 0 0 0\n{pad}  }}\n"
            ));
        }
        for c in children {
            open(s, h, c, depth + 1);
        }
        s.push_str(&format!("{pad}}}\n"));
    }
    open(&mut s, &h, 0, 0);
    s.push_str(&format!(
        "MOTION\nFrames: {frames}\nFrame Time: 0.0333333\n"
    ));
    for f in 0..frames {
        let mut row = Vec::new();
        for (j, (name, _, o)) in h.iter().enumerate() {
            let mut t = *o;
            if j == 1 {
                t[0] -= speed * f as f32;
            }
            let swing = if name.starts_with("UpperArm") {
                20.0 * (f as f32 * 0.2).sin()
            } else {
                0.0
            };
            row.extend([t[0], t[1], t[2], swing, 0.0, 0.0]);
        }
        s.push_str(
            &row.iter()
                .map(|x| format!("{x}"))
                .collect::<Vec<_>>()
                .join(" "),
        );
        s.push('\n');
    }
    s
}

/// Writes `bandai/Bandai-Namco-Research-Motiondataset-2.tar.xz` under `data` with the given takes
/// `(stem, content index, style index, frames)`; one BVH has no label file.
fn write_archive(data: &Path, takes: &[(&str, usize, usize, usize)]) {
    let dir = data.join("bandai");
    std::fs::create_dir_all(&dir).unwrap();
    let file =
        std::fs::File::create(dir.join("Bandai-Namco-Research-Motiondataset-2.tar.xz")).unwrap();
    let xz = liblzma::write::XzEncoder::new(file, 6);
    let mut tar = tar::Builder::new(xz);
    let mut add = |name: &str, bytes: &[u8]| {
        let mut h = tar::Header::new_gnu();
        h.set_size(bytes.len() as u64);
        h.set_mode(0o644);
        h.set_cksum();
        tar.append_data(
            &mut h,
            format!("Bandai-Namco-Research-Motiondataset-2/{name}"),
            bytes,
        )
        .unwrap();
    };
    add(
        "cfg/content_label.txt",
        b"dataset-2_walk\ndataset-2_wave-left-hand\ndataset-2_run\n",
    );
    add(
        "cfg/style_label.txt",
        b"dataset-2_normal\ndataset-2_elderly\n",
    );
    for (stem, c, st, frames) in takes {
        add(
            &format!("data/{stem}.bvh"),
            walk_bvh(*frames, 1.5).as_bytes(),
        );
        add(
            &format!("data/{stem}.json"),
            format!("{{\"content\": {c}, \"style\": {st}}}").as_bytes(),
        );
    }
    add(
        "data/dataset-2_walk_normal_999.bvh",
        walk_bvh(50, 1.0).as_bytes(),
    );
    tar.into_inner().unwrap().finish().unwrap().flush().unwrap();
}

const TAKES: &[(&str, usize, usize, usize)] = &[
    ("dataset-2_walk_normal_001", 0, 0, 90),
    ("dataset-2_walk_elderly_002", 0, 1, 75),
    ("dataset-2_wave-left-hand_normal_003", 1, 0, 45),
    ("dataset-2_run_elderly_004", 2, 1, 400),
];

#[test]
fn the_archive_reader_joins_takes_and_labels() {
    let dir = tempfile::tempdir().unwrap();
    write_archive(dir.path(), TAKES);
    let path = dir
        .path()
        .join("bandai/Bandai-Namco-Research-Motiondataset-2.tar.xz");
    let (takes, report) = read_archive(&path).unwrap();
    assert_eq!(takes.len(), 4);
    assert_eq!(
        report.unlabelled,
        vec!["dataset-2_walk_normal_999".to_string()]
    );
    let t = takes
        .iter()
        .find(|t| t.id == "dataset-2_wave-left-hand_normal_003")
        .unwrap();
    assert_eq!(
        (t.content.as_str(), t.style.as_str()),
        ("wave-left-hand", "normal")
    );
    assert_eq!(t.dataset, "dataset-2");
    // 45 frames at 30 fps are 1.47 s: 30 frames at 20 fps.
    assert_eq!(t.clip.fps, 20.0);
    assert_eq!(t.clip.frame_count(), 30);
    assert_eq!(t.skeleton.names, BANDAI_JOINTS.map(String::from).to_vec());
    // Centimetres became metres: the hips stand 0.92 m up.
    let w = t.skeleton.rest_world_from_joint();
    assert!((w[1].w_axis.y - 0.92).abs() < 1e-4);
}

#[test]
fn a_broken_archive_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.tar.xz");
    std::fs::write(&p, b"not an archive").unwrap();
    let e = read_archive(&p).unwrap_err().to_string();
    assert!(e.contains("bad.tar.xz"), "{e}");
}

#[test]
fn template_bodies_are_closed_skinned_and_differ() {
    let dir = tempfile::tempdir().unwrap();
    write_archive(dir.path(), &TAKES[..1]);
    let (takes, _) = read_archive(
        &dir.path()
            .join("bandai/Bandai-Namco-Research-Motiondataset-2.tar.xz"),
    )
    .unwrap();
    let t = &takes[0];
    let mut volumes = Vec::new();
    for shape in BodyShape::ALL {
        let c = template_body(&t.skeleton, &t.clip.frames[0], shape).unwrap();
        let n = c.mesh.vertex_count();
        assert!((4000..6500).contains(&n), "{shape:?}: {n} vertices");
        let topo = Topology::build(&c.mesh);
        assert_eq!(topo.component_count, 1, "{shape:?}: one piece");
        let rig = c.rig.as_ref().unwrap();
        for v in 0..n {
            let s: f32 = rig.skin.influences(v).map(|(_, w)| w).sum();
            assert!((s - 1.0).abs() < 1e-4);
            assert!(rig.skin.influences(v).count() <= 4);
        }
        // Standing on the ground, about as tall as the skeleton plus a head.
        let b = c.mesh.bounds().unwrap();
        assert!(b.min.y.abs() < 0.03, "{shape:?}: feet at y = {}", b.min.y);
        assert!((1.3..1.9).contains(&b.size().y), "height {}", b.size().y);
        let vol: f32 = c
            .mesh
            .triangles
            .iter()
            .map(|tr| {
                let [a, b, c] = tr.map(|i| c.mesh.positions[i as usize]);
                a.dot(b.cross(c)) / 6.0
            })
            .sum();
        assert!(vol > 0.0, "outward-facing triangles");
        volumes.push(vol);
    }
    assert!(
        volumes[1] > 1.4 * volumes[0],
        "the heavy body is clearly bigger: {volumes:?}"
    );
}

#[test]
fn a_walking_take_moves_along_plus_z_on_the_ground() {
    let dir = tempfile::tempdir().unwrap();
    write_archive(dir.path(), &TAKES[..1]);
    let (takes, _) = read_archive(
        &dir.path()
            .join("bandai/Bandai-Namco-Research-Motiondataset-2.tar.xz"),
    )
    .unwrap();
    let t = &takes[0];
    let c = template_body(&t.skeleton, &t.clip.frames[0], BodyShape::Slim).unwrap();
    let sk = &c.rig.as_ref().unwrap().skeleton;
    let clip = retargeted_clip(sk, &t.clip).unwrap();
    let w0 = sk.world_from_joint(&clip.frames[0]);
    let w1 = sk.world_from_joint(clip.frames.last().unwrap());
    let hips = sk.find("Hips").unwrap();
    let (a, b) = (w0[hips].w_axis.truncate(), w1[hips].w_axis.truncate());
    assert!(
        a.x.abs() < 1e-4 && a.z.abs() < 1e-4,
        "starts above the origin: {a}"
    );
    let travel = b - a;
    // 89 frames × 1.5 cm.
    assert!(
        (travel.z - 1.335).abs() < 0.01 && travel.x.abs() < 1e-3,
        "{travel}"
    );
    let lowest = w0.iter().map(|m| m.w_axis.y).fold(f32::INFINITY, f32::min);
    assert!(lowest.abs() < 1e-4, "on the ground: {lowest}");
}

#[test]
fn data_build_writes_a_cache_that_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    write_archive(dir.path(), TAKES);
    let out = dir.path().join("cache");
    let device = burn::prelude::Device::flex();
    let config = HandleNetConfig::new()
        .with_handles(6)
        .with_widths(vec![8, 8, 16])
        .with_head(vec![16])
        .with_max_neighbors(6);
    let predictor = HandlePredictor::new(config, &device);
    let options = BuildOptions {
        data: dir.path().to_path_buf(),
        out: out.clone(),
        take_every: 1,
        quaternius: false,
        varied_bodies: 0,
        procedural_humanoids: 0,
        threads: 2,
        fit: Default::default(),
        command: "test".into(),
        handle_weights: "random".into(),
    };
    let events = std::sync::Mutex::new(0usize);
    let report = build(
        &options,
        &predictor,
        &|_| *events.lock().unwrap() += 1,
        &AtomicBool::new(false),
    )
    .unwrap();
    assert!(*events.lock().unwrap() >= 8, "progress was reported");
    let ix = &report.index;
    assert_eq!(ix.bodies.len(), 2);
    assert_eq!(ix.stride, 9 * 6 + 9);
    // 4 takes × 2 bodies; the 400-frame run (267 frames at 20 fps) gives 2 windows; the 45-frame wave
    // (30 frames) is padded to the minimum.
    assert_eq!(report.padded, 1);
    assert_eq!(ix.items.len(), 2 * 5);
    for it in &ix.items {
        assert!(
            (MIN_FRAMES..=196).contains(&it.frames),
            "{}: {}",
            it.id,
            it.frames
        );
        assert_eq!(it.captions.len(), CAPTIONS_PER_TAKE);
        assert_eq!(it.split, Split::of_take(&it.take));
    }
    assert!(ix.items.iter().any(|i| i.captions[0].contains("left")));
    assert_eq!(ix.mean.len(), ix.stride);
    assert!(ix.std.iter().all(|s| *s >= 1e-3));

    let cache = Cache::open(&out).unwrap();
    assert_eq!(cache.index.items, ix.items);
    assert_eq!(cache.index.bodies, ix.bodies);
    assert_eq!((&cache.index.mean, &cache.index.std), (&ix.mean, &ix.std));
    let it = &ix.items[0];
    let m = cache.motion(it);
    assert_eq!(m.frame_count(), it.frames);
    // Even an untrained 6-handle rig follows a walk to within a few % of the height.
    assert!(ix.items.iter().all(|i| i.fit_error_pct < 8.0));
    let (entry, body) = cache.body(&it.body).unwrap();
    assert_eq!(body.rest.len(), entry.vertices);
    assert_eq!(body.rig.handle_count(), 6);
    assert_eq!(
        entry.shape_feature.len(),
        16,
        "the last graph width of this tiny network"
    );
    let b = tapmo::math::Aabb::from_points(&body.rest).unwrap();
    assert!((b.size().y - 1.0).abs() < 1e-4, "normalised to height 1");
    assert!((b.center() - Vec3::ZERO).length() < 1e-4);

    // A cache whose motions were cut short is refused with the file named.
    let mpath = out.join("motions.f32");
    let bytes = std::fs::read(&mpath).unwrap();
    std::fs::write(&mpath, &bytes[..bytes.len() - 4 * ix.stride]).unwrap();
    let e = Cache::open(&out).err().unwrap().to_string();
    assert!(e.contains("motions.f32"), "{e}");

    // With varied bodies: training takes play on slim or heavy and, mirrored with their sides swapped,
    // on a varied body; held-out takes stay on slim and heavy; as many windows as before.
    let varied = BuildOptions {
        varied_bodies: 2,
        procedural_humanoids: 2,
        out: dir.path().join("cache-varied"),
        ..options
    };
    let report = build(&varied, &predictor, &|_| {}, &AtomicBool::new(false)).unwrap();
    let vx = &report.index;
    assert_eq!(vx.bodies.len(), 6);
    assert_eq!(vx.items.len(), ix.items.len());
    assert!(
        vx.items.iter().any(|i| i.id.contains("~mirrored")),
        "some take trains mirrored"
    );
    let procedural: Vec<_> = vx
        .bodies
        .iter()
        .filter(|b| b.source == "procedural")
        .collect();
    assert_eq!(procedural.len(), 2, "the procedural humanoids are bodies");
    let vcache = Cache::open(&varied.out).unwrap();
    for b in &procedural {
        let (_, rig) = vcache.body(&b.id).unwrap();
        assert_eq!(rig.rest.len(), b.vertices);
    }
    for it in &vx.items {
        let mirrored = it.id.contains("~mirrored");
        let on_varied = it.body != "template-slim" && it.body != "template-heavy";
        let on_procedural = it.body.starts_with("humanoid-");
        // A procedural humanoid holding a prop in one hand is not its own mirror image: it plays plain.
        assert!(
            mirrored == on_varied || on_procedural && !mirrored,
            "{}",
            it.id
        );
        if on_procedural {
            assert!(
                it.fit_error_pct < 8.0,
                "{}: fit error {} %",
                it.id,
                it.fit_error_pct
            );
        }
        if it.split != Split::Train {
            assert!(!mirrored, "{}: held-out takes are not mirrored", it.id);
        }
        if mirrored {
            let plain = ix.items.iter().find(|p| p.take == it.take).unwrap();
            let swap = |c: &str| tapmo::data::captions::mirrored_caption(c);
            assert_eq!(
                it.captions,
                plain.captions.iter().map(|c| swap(c)).collect::<Vec<_>>()
            );
        }
    }
}

#[test]
fn the_real_dataset_1_archive_reads_with_every_take_captioned() {
    let Some(data) = std::env::var_os("TAPMO_DATA").map(std::path::PathBuf::from) else {
        println!("skipped: TAPMO_DATA is not set (the Bandai archives are not here)");
        return;
    };
    let path = data.join("bandai/Bandai-Namco-Research-Motiondataset-1.tar.xz");
    if !path.exists() {
        println!("skipped: {} is absent", path.display());
        return;
    }
    let (takes, report) = read_archive(&path).unwrap();
    println!(
        "dataset-1: {} takes, {} unlabelled",
        takes.len(),
        report.unlabelled.len()
    );
    assert!(takes.len() >= 160, "{}", takes.len());
    for t in &takes {
        // The labels agree with the file name `dataset-1_<content>_<style>_<n>`.
        assert!(
            t.id.starts_with(&format!("dataset-1_{}_{}_", t.content, t.style)),
            "{} labelled {}/{}",
            t.id,
            t.content,
            t.style
        );
        let caps = tapmo::data::captions::bandai_captions(
            &t.content,
            &t.style,
            &t.id,
            4,
            tapmo::data::captions::Reach::Unmeasured,
        );
        assert!(caps.is_some_and(|c| c.len() == 4), "{}: no captions", t.id);
        assert_eq!(t.skeleton.len(), 22);
    }
    // A real walk, on a template body, walks along +Z.
    let walk = takes
        .iter()
        .find(|t| t.content == "walk" && t.style == "normal")
        .unwrap();
    let c = template_body(&walk.skeleton, &walk.clip.frames[0], BodyShape::Slim).unwrap();
    let sk = &c.rig.as_ref().unwrap().skeleton;
    let clip = retargeted_clip(sk, &walk.clip).unwrap();
    let hips = sk.find("Hips").unwrap();
    let a = sk.world_from_joint(&clip.frames[0])[hips].w_axis;
    let b = sk.world_from_joint(clip.frames.last().unwrap())[hips].w_axis;
    let travel = (b - a).truncate();
    println!("{}: hips travel {travel} m", walk.id);
    assert!(
        travel.z > 1.0 && travel.z > 4.0 * travel.x.abs(),
        "{}: {travel}",
        walk.id
    );
}
