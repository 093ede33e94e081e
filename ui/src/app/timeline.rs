//! The timeline: play / pause, time, loop and speed, the status line and the last error.

use eframe::egui;

use super::state::TapmoApp;

impl TapmoApp {
    pub(super) fn timeline_ui(&mut self, ui: &mut egui::Ui) {
        let duration = self.shown_motion().map(|m| m.duration()).unwrap_or(0.0);
        ui.horizontal(|ui| {
            if ui
                .button(if self.rt.playing { "Pause" } else { "Play" })
                .clicked()
            {
                self.rt.playing = !self.rt.playing;
            }
            ui.add(egui::Slider::new(&mut self.rt.time, 0.0..=duration.max(0.01)).text("s"));
            ui.checkbox(&mut self.looping, "loop");
            ui.add(egui::Slider::new(&mut self.speed, 0.1..=2.0).text("speed"));
            ui.label(&self.rt.status);
        });
        if let Some(e) = self.rt.error.clone() {
            ui.horizontal(|ui| {
                ui.colored_label(egui::Color32::from_rgb(230, 90, 80), e);
                if ui.small_button("dismiss").clicked() {
                    self.rt.error = None;
                }
            });
        }
    }
}
