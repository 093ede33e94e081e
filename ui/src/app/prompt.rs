//! The Prompt panel: the prompt and its settings, what a regeneration keeps, Generate / Cancel and the
//! generation's progress.

use eframe::egui;

use super::state::TapmoApp;
use tapmo::diffusion::animate::{BodyPreset, Keep};

impl TapmoApp {
    pub(super) fn prompt_ui(&mut self, ui: &mut egui::Ui) {
        ui.strong("Prompt");
        let label = ui.label("What should it do? (\"… then …\" chains clips)");
        ui.add(egui::TextEdit::multiline(&mut self.settings.prompt).desired_rows(2))
            .labelled_by(label.id);
        ui.add(egui::Slider::new(&mut self.settings.seconds, 1.0..=9.8).text("seconds"));
        ui.add(egui::Slider::new(&mut self.settings.steps, 5..=200).text("steps"));
        ui.add(egui::Slider::new(&mut self.settings.guidance, 0.0..=6.0).text("guidance"));
        ui.add(
            egui::Slider::new(&mut self.settings.smoothing, 0.0..=3.0).text("smoothing (frames)"),
        )
        .on_hover_text("Temporal filter on the generated motion; 0 keeps the raw sample");
        ui.add(
            egui::Slider::new(&mut self.settings.joint_limit_deg, 30.0..=180.0)
                .text("joint limit (°)")
                .custom_formatter(|d, _| {
                    if d >= 180.0 {
                        "off".into()
                    } else {
                        format!("{d:.0}")
                    }
                })
                .custom_parser(|s| {
                    if s.trim().eq_ignore_ascii_case("off") {
                        Some(180.0)
                    } else {
                        s.trim().parse().ok()
                    }
                }),
        )
        .on_hover_text(
            "How far a handle may turn against its neighbour: lower keeps unusual characters \
             from folding and tearing, higher lets limbs bend further; off: as the network makes it \
             (a humanoid's shoulders are never held, so a hand can rise above the head)",
        );
        // One row for both: the panel must keep the export options in view on an 800-pixel window.
        ui.horizontal(|ui| {
            let label = ui.label("seed");
            ui.add(egui::DragValue::new(&mut self.settings.seed))
                .labelled_by(label.id);
            ui.checkbox(&mut self.settings.fix_distortion, "fix distortion")
                .on_hover_text(
                    "After sampling, move the handles so the mesh keeps its edge lengths \
                     (as-rigid-as-possible): removes tearing on unusual characters, but also \
                     flattens the motion a little; locked handles are not touched",
                );
            ui.checkbox(&mut self.settings.plant_feet, "plant feet")
                .on_hover_text(
                    "Feet on the ground stay where they land: the body's path is corrected so \
                     they do not slide, and so they neither float nor sink (the whole body moves, \
                     so nothing tears); off: the path as the network makes it. Not applied when the \
                     root is kept",
                );
            ui.add_enabled(
                self.settings.plant_feet,
                egui::Checkbox::new(&mut self.settings.step_feet, "stepping"),
            )
            .on_hover_text(
                "Where the body travels, each foot stands on the ground while the body passes \
                 over it and swings to where it lands next: the thigh and shin turn so the ankle \
                 gets there (foot locking with two-bone IK). Off: the legs as the network moves \
                 them. Only with planted feet, on characters with two legs or more",
            );
        });
        ui.horizontal(|ui| {
            ui.label("Keep:");
            ui.selectable_value(&mut self.lock, None, "nothing");
            ui.selectable_value(
                &mut self.lock,
                Some(BodyPreset::LowerBody.into()),
                "lower body",
            );
            ui.selectable_value(
                &mut self.lock,
                Some(BodyPreset::UpperBody.into()),
                "upper body",
            );
            let picked = matches!(self.lock, Some(Keep::Handles(_)));
            if ui
                .selectable_label(picked, "picked")
                .on_hover_text("Ctrl+click handles in the viewport to keep or free them")
                .clicked()
                && !picked
            {
                self.lock = Some(Keep::Handles(Vec::new()));
            }
        });
        if let (Some(k), Some(rig)) = (&self.lock, &self.rt.rig) {
            ui.small(format!(
                "{} handles kept from the current take (Ctrl+click a handle to keep or free it)",
                k.handles(rig).len()
            ));
        }
        ui.horizontal(|ui| {
            if self.rt.generating {
                if ui.button("Cancel").clicked()
                    && let Some(w) = self.worker()
                {
                    w.cancel.store(true, std::sync::atomic::Ordering::SeqCst);
                }
            } else if ui
                .add_enabled(self.rt.rig.is_some(), egui::Button::new("Generate"))
                .on_hover_text(format!(
                    "the networks run on the {}",
                    self.session.inference.label()
                ))
                .clicked()
            {
                self.generate();
            }
        });
        if let Some((s, n, _)) = &self.rt.preview {
            // After the last step the distortion fix runs for a few seconds: say so.
            let fixing = s >= n && self.rt.generating_fix;
            ui.add(
                egui::ProgressBar::new(*s as f32 / (*n).max(1) as f32)
                    .text(if fixing {
                        format!("step {s}/{n} · fixing distortion…")
                    } else {
                        format!("step {s}/{n}")
                    })
                    .animate(fixing),
            );
        }
    }
}
