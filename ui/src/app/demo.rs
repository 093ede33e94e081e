//! `tapmo bench ui --shots DIR`: the app drives itself through the main job in its real window and saves
//! the window at each stage — (a) the rig heatmap, (b) mid-generation with the streamed x̂₀ preview,
//! (c) a regeneration with the lower body kept, (d) the two takes compared side by side, (e) the character
//! library — then closes. Screenshots come from the window's own
//! framebuffer (eframe's screenshot command), so they show exactly what the user sees.

use eframe::egui;
use std::path::PathBuf;

use super::state::{Script, TapmoApp};
use tapmo::diffusion::animate::BodyPreset;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Stage {
    WaitRig,
    Heatmap,
    Generate,
    Mid,
    WaitFirst,
    Locked,
    WaitSecond,
    CompareStart,
    Compare,
    CompareDone,
    Library,
    LibraryShot,
    Done,
}

pub struct Demo {
    dir: PathBuf,
    stage: Stage,
    /// Frames to let pass before the next action (the viewport needs a frame or two to show a change).
    settle: u32,
}

impl Demo {
    pub fn new(dir: PathBuf) -> Self {
        Self {
            dir,
            stage: Stage::WaitRig,
            settle: 0,
        }
    }
}

fn shoot(ctx: &egui::Context, path: PathBuf) {
    ctx.send_viewport_cmd(egui::ViewportCommand::Screenshot(
        egui::ScreenshotCallback::new(move |image| {
            let [w, h] = image.size;
            let mut out = tapmo::render::Image::new(w, h, [0, 0, 0]);
            for (p, c) in out.pixels.iter_mut().zip(&image.pixels) {
                *p = [c.r(), c.g(), c.b()];
            }
            match out.save_png(&path) {
                Ok(()) => outln!("ui: saved {}", path.display()),
                Err(e) => eprintln!("ui: could not save {}: {e}", path.display()),
            }
        }),
    ));
}

impl Script for Demo {
    fn step(&mut self, app: &mut TapmoApp, ctx: &egui::Context) {
        app.demo_step(self, ctx);
    }
}

impl TapmoApp {
    /// One step of the scripted session; called every frame while a demo runs.
    fn demo_step(&mut self, demo: &mut Demo, ctx: &egui::Context) {
        ctx.request_repaint();
        if demo.settle > 0 {
            demo.settle -= 1;
            return;
        }
        let next = match demo.stage {
            Stage::WaitRig if self.rt.rig.is_some() => {
                // The library's open state persists between runs: start from a closed one, so the
                // prompt panel and its progress bar are in view.
                self.rt.open_library = Some(false);
                self.heatmap = true;
                self.lock = None;
                demo.settle = 5;
                Stage::Heatmap
            }
            Stage::Heatmap => {
                shoot(ctx, demo.dir.join("a_heatmap.png"));
                demo.settle = 3;
                Stage::Generate
            }
            Stage::Generate => {
                // Enough steps that the middle of the run can be caught.
                self.heatmap = false;
                self.settings.prompt = "a person walks forward".into();
                self.settings.steps = 200;
                self.settings.seconds = 6.0;
                self.settings.fix_distortion = false;
                self.generate();
                Stage::Mid
            }
            Stage::Mid => match &self.rt.preview {
                Some((step, steps, _)) if *step * 2 >= *steps => {
                    shoot(ctx, demo.dir.join("b_generating.png"));
                    Stage::WaitFirst
                }
                _ if !self.rt.generating && !self.rt.takes.is_empty() => Stage::WaitFirst,
                _ => Stage::Mid,
            },
            Stage::WaitFirst if !self.rt.generating && !self.rt.takes.is_empty() => {
                self.lock = Some(BodyPreset::LowerBody.into());
                self.settings.prompt = "a person raises both hands".into();
                self.settings.steps = 50;
                self.generate();
                Stage::Locked
            }
            Stage::Locked if !self.rt.generating && self.rt.takes.len() >= 2 => {
                self.rt.playing = false;
                self.rt.time = 2.0;
                demo.settle = 5;
                Stage::WaitSecond
            }
            Stage::WaitSecond => {
                shoot(ctx, demo.dir.join("c_locked_regeneration.png"));
                demo.settle = 3;
                Stage::CompareStart
            }
            Stage::CompareStart => {
                self.rt.compare = Some(0);
                self.camera.distance *= 1.8;
                demo.settle = 5;
                Stage::Compare
            }
            Stage::Compare => {
                shoot(ctx, demo.dir.join("d_compare.png"));
                demo.settle = 3;
                Stage::CompareDone
            }
            Stage::CompareDone => {
                self.rt.compare = None;
                self.camera.distance /= 1.8;
                self.rt.open_library = Some(true);
                Stage::Library
            }
            Stage::Library
                if !self.session.library.thumbs.is_empty()
                    && self.session.library.thumbs.values().all(Option::is_some) =>
            {
                demo.settle = 5;
                Stage::LibraryShot
            }
            Stage::LibraryShot => {
                shoot(ctx, demo.dir.join("e_library.png"));
                demo.settle = 10;
                Stage::Done
            }
            Stage::Done => {
                ctx.send_viewport_cmd(egui::ViewportCommand::Close);
                Stage::Done
            }
            s => s,
        };
        demo.stage = next;
    }
}
