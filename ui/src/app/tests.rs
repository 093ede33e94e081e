//! The app under egui_kittest with a wgpu renderer (lavapipe without a GPU): open the bundled character,
//! type a prompt, generate with a tiny untrained diffusion model (progress streams in), keep the lower
//! body and regenerate, export, undo / redo, save the project and re-open it in a fresh app, and a
//! snapshot of the viewport in heatmap mode.

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use std::time::{Duration, Instant};

use super::state::{TapmoApp, default_character};
use super::worker::{Event, ModelPaths};
use tapmo::diffusion::animate::BodyPreset;
use tapmo::diffusion::{DenoiserConfig, DiffusionMeta, MotionDiffusion};

fn tiny_model(dir: &std::path::Path) -> std::path::PathBuf {
    let config = DenoiserConfig::new()
        .with_d_model(16)
        .with_layers(1)
        .with_heads(2)
        .with_d_ff(32);
    let f = config.features();
    let meta = DiffusionMeta {
        config,
        mean: vec![0.0; f],
        std: vec![0.05; f],
        text_encoder: "all-MiniLM-L6-v2".into(),
        max_text_tokens: 32,
        adaptation: None,
    };
    let m = MotionDiffusion::new(meta, &burn::prelude::Device::flex()).expect("tiny model");
    let path = dir.join("tiny-diffusion.bpk");
    m.save(&path).expect("save tiny model");
    path
}

/// Steps the harness until `done` or the timeout (the worker runs on its own thread).
fn step_until(
    h: &mut Harness<'_, TapmoApp>,
    what: &str,
    secs: u64,
    done: impl Fn(&TapmoApp) -> bool,
) {
    let t = Instant::now();
    while !done(h.state()) {
        assert!(
            t.elapsed() < Duration::from_secs(secs),
            "timed out waiting for {what}; status: {}, error: {:?}",
            h.state().rt.status,
            h.state().rt.error
        );
        std::thread::sleep(Duration::from_millis(20));
        h.step();
    }
    h.step();
}

#[test]
fn a_file_named_on_the_command_line_that_is_not_there_is_refused_before_a_window_opens() {
    let e = super::run(Some("no/such/character.glb".into()))
        .expect_err("a missing file")
        .to_string();
    assert!(
        e.contains("no/such/character.glb") && e.contains("no such file"),
        "{e}"
    );
}

#[test]
fn open_prompt_generate_lock_regenerate_export_and_snapshot() {
    let dir = tempfile::tempdir().expect("tempdir");
    let paths = ModelPaths {
        diffusion: Some(tiny_model(dir.path())),
        handles: None,
    };
    let paths2 = paths.clone();
    let mut h = Harness::builder()
        .with_size(eframe::egui::vec2(1280.0, 800.0))
        .wgpu()
        .build_eframe(|cc| TapmoApp::new(cc, paths, false, None));
    step_until(&mut h, "the bundled character and its rig", 120, |a| {
        a.rt.rig.is_some()
    });
    assert!(
        h.state()
            .rt
            .mesh_path
            .as_ref()
            .is_some_and(|p| p.ends_with("Casual.glb"))
    );
    // Autosaves go beside this (never written) project, not into the user's data folder, whose own
    // autosave would add a "Recover autosave" button to the snapshot.
    h.state_mut().rt.project_path = Some(dir.path().join("test.tapmo"));

    // Heatmap of all handles: the viewport shows the handle colours (root in red). Without the ground
    // grid: lavapipe puts its one-pixel lines a pixel aside on some hosts (584 pixels in session 28).
    h.state_mut().heatmap = true;
    h.state_mut().grid = false;
    h.state_mut().camera.yaw = 0.0;
    h.step();
    h.step();
    let image = h.render().expect("render");
    let reddish = image
        .pixels()
        .filter(|p| p[0] > 150 && p[1] < 90 && p[2] < 90)
        .count();
    assert!(
        reddish > 50,
        "the root handle's red shows ({reddish} pixels)"
    );
    // lavapipe rasterizes the 3D viewport a pixel differently on different CPUs (1 pixel of 1,024,000
    // on an AMD EPYC against the machine that made the snapshot): a few pixels may differ.
    h.snapshot_options(
        "viewport_heatmap",
        &egui_kittest::SnapshotOptions::new().max_failed_pixels(8),
    );
    h.state_mut().heatmap = false;
    h.state_mut().grid = true;

    // Steps are on with planted feet, and only with them: off with the planting, back on with it.
    assert!(h.state().settings.step_feet);
    h.get_by_label("stepping").click();
    h.step();
    assert!(!h.state().settings.step_feet);
    h.get_by_label("stepping").click();
    h.get_by_label("plant feet").click();
    h.step();
    assert!(h.state().settings.step_feet && !h.state().settings.plant_feet);
    h.get_by_label("plant feet").click();
    h.step();

    // The skin's choices rig the character again: Casual's hair, hands and shoes are separate pieces,
    // bound to one handle each by default and blended once binding is off.
    assert!(
        h.state().rt.status.contains("bound to one handle"),
        "{}",
        h.state().rt.status
    );
    // And says that its two legs step, and that its sides are rigged alike.
    assert!(
        h.state().rt.status.contains("2 legs step where it travels")
            && h.state().rt.status.contains("left and right rigged alike"),
        "{}",
        h.state().rt.status
    );
    h.get_by_label("Skin…").click();
    h.run();
    h.get_by_label("Bind separate pieces").click();
    step_until(&mut h, "the rig without bound pieces", 120, |a| {
        a.skin.rigid_pieces == 0.0
            && a.rt.status.contains("handles predicted")
            && !a.rt.status.contains("bound to one handle")
    });
    h.get_by_label("Skin…").click();
    h.run();
    h.get_by_label("Bind separate pieces").click();
    step_until(&mut h, "the rig with bound pieces again", 120, |a| {
        a.rt.status.contains("bound to one handle")
    });
    // Casual is built like a humanoid: by default its limbs are found on its surface and laid, its
    // T-posed arms turned to the motion data's rest; asked, the network's own limbs come back.
    assert!(h.state().skin.limbs && h.state().rt.status.contains("arms and legs laid"));
    assert!(
        h.state()
            .rt
            .rig
            .as_ref()
            .is_some_and(|r| !r.rest_turns.is_empty()),
        "its T-posed arms turn to the motion data's rest"
    );
    h.get_by_label("Skin…").click();
    h.run();
    h.get_by_label("Limbs found on the surface").click();
    step_until(&mut h, "the rig with the network's limbs", 120, |a| {
        !a.skin.limbs && !a.rt.status.contains("arms and legs laid")
    });
    h.get_by_label("Skin…").click();
    h.run();
    h.get_by_label("Limbs found on the surface").click();
    step_until(&mut h, "the rig with its limbs laid again", 120, |a| {
        a.skin.limbs && a.rt.status.contains("arms and legs laid")
    });
    // Casual's own skin blends its parts, so by default the predicted one is kept; asked, its own
    // skin goes onto the handles, with its joints.
    assert!(!h.state().rt.status.contains("its own skin"));
    h.get_by_label("Skin…").click();
    h.run();
    h.get_by_label("Always").click();
    step_until(&mut h, "the rig on Casual's own skin", 120, |a| {
        a.rt.status.contains("its own skin")
            && a.rt
                .rig
                .as_ref()
                .is_some_and(|r| !r.skeleton_joints.is_empty())
    });
    h.get_by_label("Skin…").click();
    h.run();
    h.get_by_label("Where it is made of rigid parts").click();
    step_until(&mut h, "the rig on the predicted skin again", 120, |a| {
        a.rt.status.contains("bound to one handle") && !a.rt.status.contains("its own skin")
    });

    // Type a prompt and generate: previews stream in, a take appears.
    let prompt = h.get_by_label("What should it do? (\"… then …\" chains clips)");
    prompt.focus();
    h.step();
    h.get_by_label("What should it do? (\"… then …\" chains clips)")
        .type_text(" and waves");
    h.step();
    assert!(
        h.state().settings.prompt.ends_with("and waves"),
        "{}",
        h.state().settings.prompt
    );
    h.state_mut().settings.steps = 8;
    h.state_mut().settings.seconds = 2.0;
    h.get_by_label("Generate").click();
    step_until(&mut h, "the first take", 120, |a| a.rt.takes.len() == 1);
    assert!(h.state().rt.previews_seen >= 8, "x̂₀ streamed at every step");
    // Previews are skinned on the GPU from the cached mesh: streaming them rebuilds nothing.
    let builds = h.state().rt.gpu_mesh_builds;
    for step in 0..5 {
        let m = h.state().rt.takes[0].motion.clone();
        h.state_mut().apply(Event::Preview(step, 5, m));
        h.step();
    }
    assert_eq!(
        h.state().rt.gpu_mesh_builds,
        builds,
        "previews rebuilt the GPU mesh"
    );
    let first = h.state().rt.takes[0].motion.clone();
    assert_eq!(first.frame_count(), 40);

    // Keep the lower body, regenerate the rest with a new prompt.
    h.get_by_label("lower body").click();
    h.step();
    h.state_mut().settings.prompt = "someone raises both hands".into();
    h.get_by_label("Generate").click();
    step_until(&mut h, "the locked take", 120, |a| a.rt.takes.len() == 2);
    let second = &h.state().rt.takes[1];
    assert!(second.locked.is_some());
    let rig = h.state().rt.rig.clone().expect("rig");
    let kept = tapmo::diffusion::animate::preset_handles(&rig, BodyPreset::LowerBody);
    let (a, b) = (first.frame(20), second.motion.frame(20));
    for &k in &kept {
        assert!((a.local_translation[k] - b.local_translation[k]).length() < 1e-4);
        assert!((a.local_rotation[k] - b.local_rotation[k]).abs_diff_eq(glam::Mat3::ZERO, 1e-4));
    }
    assert_ne!(first.data, second.motion.data, "the free handles changed");

    // Compare: the first take appears beside the current one, so more of the viewport is covered.
    // Mesh pixels of the viewport (right of the side panel, above the timeline): not the background
    // or grid greys.
    let covered = |h: &mut Harness<'_, TapmoApp>| {
        let img = h.render().expect("render");
        img.enumerate_pixels()
            .filter(|(x, y, _)| *x > 400 && *y + 60 < img.height())
            .filter(|(_, _, p)| {
                let [r, g, b, _] = p.0;
                r.max(g).max(b) > 90
            })
            .count()
    };
    h.state_mut().follow = false;
    h.state_mut().grid = false;
    h.state_mut().rt.playing = false;
    h.state_mut().rt.time = 0.0;
    h.state_mut().camera.distance *= 2.0;
    h.step();
    let alone = covered(&mut h);
    h.get_all_by_label("vs")
        .next()
        .expect("a compare toggle")
        .click();
    h.step();
    h.step();
    assert!(h.state().compared().is_some(), "take 1 is compared");
    let both = covered(&mut h);
    assert!(
        both as f32 > alone as f32 * 1.1,
        "a second character shows: {alone} → {both}"
    );
    h.get_all_by_label("vs")
        .next()
        .expect("a compare toggle")
        .click();
    h.step();
    assert!(h.state().compared().is_none());
    h.state_mut().follow = true;
    h.state_mut().grid = true;

    // Keep handles picked one by one (what Ctrl+click in the viewport builds): those stay, the rest change.
    let base = h.state().rt.takes[1].motion.clone();
    let picked = vec![0usize, 7, 12];
    let keep = tapmo::diffusion::animate::Keep::Handles(picked.clone());
    h.state_mut().lock = Some(keep.toggled(&rig, 3).toggled(&rig, 3));
    h.state_mut().settings.prompt = "a person waves".into();
    h.get_by_label("Generate").click();
    step_until(&mut h, "the picked-handles take", 120, |a| {
        a.rt.takes.len() == 3
    });
    let third = h.state().rt.takes[2].motion.clone();
    let (a, b) = (base.frame(10), third.frame(10));
    for &k in &picked {
        assert!((a.local_translation[k] - b.local_translation[k]).length() < 1e-4);
    }
    assert_ne!(base.data, third.data);

    // Export the current take: Casual is rigged, so onto its own skeleton (its joint names kept), with a
    // BVH beside it; then every take on the handle bones.
    let out = dir.path().join("take.glb");
    h.state_mut().export_path = out.display().to_string();
    h.get_by_label("Also a BVH beside it").click();
    h.step();
    h.get_by_label("Export glTF").click();
    step_until(&mut h, "the export", 60, |_| out.exists());
    let c = tapmo::mesh::load(&out).expect("exported GLB loads");
    let own = h
        .state()
        .rt
        .skeleton
        .clone()
        .expect("Casual arrives rigged");
    let srig = c.rig.expect("skinned");
    assert_eq!(srig.skeleton.names, own.skeleton.names, "its own joints");
    assert_eq!(srig.clips.len(), 1);
    assert_eq!(srig.clips[0].frame_count(), 40);
    let bvh = out.with_extension("bvh");
    step_until(&mut h, "the export's report", 60, |a| {
        a.rt.status.starts_with("exported")
    });
    let (sk, clip) = tapmo::rig::bvh::load_bvh(&bvh, tapmo::rig::bvh::BvhUnits::Scale(1.0))
        .expect("the BVH reads");
    assert_eq!(sk.names, own.skeleton.names);
    assert!(clip.frame_count() >= 40);
    let all = dir.path().join("all.glb");
    h.state_mut().export_path = all.display().to_string();
    h.get_by_label("On the character's own skeleton").click();
    h.get_by_label("Every take in the file").click();
    h.step();
    h.get_by_label("Export glTF").click();
    step_until(&mut h, "the export of every take", 60, |_| all.exists());
    let c = tapmo::mesh::load(&all).expect("exported GLB loads");
    let srig = c.rig.expect("skinned");
    assert_eq!(srig.clips.len(), 3, "one animation per take");
    assert!(srig.skeleton.find("hips").is_some(), "named handle bones");

    // Undo takes the locked take away, redo brings it back.
    h.state_mut().undo();
    h.step();
    assert_eq!(h.state().rt.takes.len(), 2, "undo removes the last take");
    h.state_mut().redo();
    h.step();
    assert_eq!(h.state().rt.takes.len(), 3, "redo restores it");

    // Opening another file with unsaved takes asks first; Cancel keeps them.
    let casual = default_character();
    h.state_mut().request_open(casual.clone());
    h.step();
    h.step();
    assert!(h.state().rt.confirm_open.is_some(), "opening asks first");
    h.get_by_label("Cancel").click();
    h.step();
    assert!(h.state().rt.confirm_open.is_none());
    assert_eq!(h.state().rt.takes.len(), 3, "cancel keeps the takes");

    // Save the project; a fresh app opens it with the same rig and takes and predicts nothing.
    let project = dir.path().join("shot.tapmo");
    h.state_mut().project_field = project.display().to_string();
    // Three takes push the button below the side panel's fold, where a click does not land: call it.
    h.state_mut().save_project(&project);
    h.step();
    assert!(project.is_file(), "{:?}", h.state().rt.error);
    // This one starts on a file named as on the command line (`tapmo FILE`), not the last one open.
    let knight = tapmo::assets::assets_dir().join("characters/KnightCharacter.glb");
    let mut h2 = Harness::builder()
        .with_size(eframe::egui::vec2(1280.0, 800.0))
        .wgpu()
        .build_eframe(|cc| TapmoApp::new(cc, paths2, false, Some(knight)));
    step_until(&mut h2, "the second app's character", 120, |a| {
        a.rt.rig.is_some()
    });
    assert!(
        h2.state()
            .rt
            .mesh_path
            .as_ref()
            .is_some_and(|p| p.ends_with("KnightCharacter.glb"))
    );
    h2.state_mut().project_field = project.display().to_string();
    h2.get_by_label("Open project").click();
    step_until(&mut h2, "the project's takes", 120, |a| {
        a.rt.takes.len() == 3
    });
    let (a, b) = (h.state(), h2.state());
    assert_eq!(a.rt.takes[1].motion, b.rt.takes[1].motion);
    assert_eq!(b.rt.takes[1].locked, a.rt.takes[1].locked);
    assert_eq!(
        a.rt.rig.as_deref(),
        b.rt.rig.as_deref(),
        "the saved rig, not a new one"
    );
    assert_eq!(b.settings, a.settings);
    assert_eq!(b.rt.current, a.rt.current);
    // Saved takes are not asked about.
    h.state_mut().request_open(casual);
    h.step();
    assert!(
        h.state().rt.confirm_open.is_none(),
        "nothing unsaved to ask about"
    );
    // Opening another character keeps what the app runs its networks on (the Generate tooltip says it).
    h2.state_mut().session.inference = tapmo::compute::Backend::Wgpu;
    h2.state_mut()
        .open(tapmo::assets::assets_dir().join("characters/Horse.glb"));
    step_until(&mut h2, "the horse", 120, |a| {
        a.rt.rig.is_some()
            && a.rt
                .mesh_path
                .as_ref()
                .is_some_and(|p| p.ends_with("Horse.glb"))
    });
    assert_eq!(h2.state().session.inference, tapmo::compute::Backend::Wgpu);
    // The Horse stands on four legs: each laid on slots of its own, and all four step.
    let status = &h2.state().rt.status;
    assert!(
        status.contains("its four legs laid along its surface")
            && status.contains("4 legs step where it travels"),
        "{status}"
    );
}
