//! The Rig panel: handle count, heatmap, the handle shown, predicting again; wireframe, grid, follow.

use eframe::egui;

use super::state::TapmoApp;
use super::worker::{Job, Worker};

impl TapmoApp {
    pub(super) fn rig_ui(&mut self, ui: &mut egui::Ui) {
        ui.strong("Rig");
        match &self.rt.rig {
            None => {
                ui.label(if self.worker().is_some_and(Worker::busy) {
                    "predicting handles…"
                } else {
                    "no rig yet"
                });
            }
            Some(rig) => {
                let k = rig.handle_count();
                ui.label(format!("{k} handles (root in red)"));
                ui.checkbox(&mut self.heatmap, "Heatmap");
                let current = self
                    .rt
                    .selected_handle
                    .map(|h| rig.names[h].clone())
                    .unwrap_or("all handles".into());
                let names = rig.names.clone();
                egui::ComboBox::from_label("Handle")
                    .selected_text(current)
                    .show_ui(ui, |ui| {
                        ui.selectable_value(&mut self.rt.selected_handle, None, "all handles");
                        for (h, n) in names.iter().enumerate() {
                            ui.selectable_value(&mut self.rt.selected_handle, Some(h), n);
                        }
                    });
                if ui.button("Predict handles again").clicked()
                    && let (Some(w), Some(m)) = (self.worker(), &self.rt.mesh)
                {
                    w.submit(Job::Predict(m.clone()));
                }
            }
        }
        ui.horizontal(|ui| {
            ui.checkbox(&mut self.wireframe, "Wireframe");
            ui.checkbox(&mut self.grid, "Grid");
            ui.checkbox(&mut self.follow, "Follow")
                .on_hover_text("The camera moves with the character");
        });
    }
}
