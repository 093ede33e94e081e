//! The Rig panel: handle count, heatmap, the handle shown, predicting again, how the skin is made;
//! wireframe, grid, follow.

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
                let mut again = false;
                ui.horizontal(|ui| {
                    again |= ui.button("Predict handles again").clicked();
                    // Either choice rigs again when changed: the skin is made while predicting.
                    ui.menu_button("Skin…", |ui| {
                        let mut bind = self.skin.rigid_pieces > 0.0;
                        again |= ui
                            .checkbox(&mut bind, "Bind separate pieces")
                            .on_hover_text(
                                "A prop, plate or fin that one handle dominates follows that handle alone",
                            )
                            .changed();
                        self.skin.rigid_pieces = if bind {
                            tapmo::handles::SkinOptions::default().rigid_pieces
                        } else {
                            0.0
                        };
                        again |= ui
                            .checkbox(&mut self.skin.limbs, "Limbs found on the surface")
                            .on_hover_text(
                                "On a body built like a humanoid, the arms' and legs' handles follow its limbs, found along the surface, whatever its proportions, and its arms are turned to the motion model's rest (its arms move more, and tear more)",
                            )
                            .changed();
                        again |= ui
                            .checkbox(&mut self.skin.chains, "Chains for long parts")
                            .on_hover_text(
                                "A neck, tail or tentacle that one handle holds gets a chain of handles that shares its bend",
                            )
                            .changed();
                        ui.add_enabled_ui(self.rt.skeleton.is_some(), |ui| {
                            use tapmo::handles::own_skin::OwnSkin;
                            let limbs = self.skin.limbs;
                            again |= ui
                                .add_enabled(
                                    limbs,
                                    egui::Checkbox::new(&mut self.skin.joint_parts, "Limbs from its skeleton"),
                                )
                                .on_hover_text(
                                    "Where no limbs are found on its surface (a body of separate pieces), lay them along those its joints' names say (UpperArm.L, LowerLeg.R…)",
                                )
                                .on_disabled_hover_text(if limbs {
                                    "This character has no skeleton"
                                } else {
                                    "The limbs are not laid"
                                })
                                .changed();
                            ui.label("The character's own skin")
                                .on_disabled_hover_text("This character has no skin of its own");
                            for (choice, label, hover) in [
                                (
                                    OwnSkin::Segmented,
                                    "Where it is made of rigid parts",
                                    "A mech or robot keeps its artist's weights; a smoothly skinned character the predicted ones",
                                ),
                                (
                                    OwnSkin::Always,
                                    "Always",
                                    "Each joint follows the handle that holds most of it, and the motion closes at its joints",
                                ),
                                (OwnSkin::Never, "Never", "The predicted weights, as for an unrigged mesh"),
                            ] {
                                again |= ui
                                    .radio_value(&mut self.skin.own_skin, choice, label)
                                    .on_hover_text(hover)
                                    .changed();
                            }
                        });
                        let slider = ui
                            .add(
                                egui::Slider::new(&mut self.skin.smoothing, 0.0..=0.6)
                                    .text("skin smoothing")
                                    .fixed_decimals(2),
                            )
                            .on_hover_text(
                                "How far the skin spreads the predicted weights (share of the height; 0: as predicted)",
                            );
                        again |= slider.drag_stopped() || (slider.changed() && !slider.dragged());
                        let slider = ui
                            .add_enabled(
                                self.skin.limbs,
                                egui::Slider::new(&mut self.skin.limb_smoothing, 0.0..=0.6)
                                    .text("limb smoothing")
                                    .fixed_decimals(2),
                            )
                            .on_hover_text(
                                "How far the skin spreads them inside the laid arms and legs, so elbows and knees bend where they were laid (share of the height)",
                            )
                            .on_disabled_hover_text("The limbs are not laid");
                        again |= slider.drag_stopped() || (slider.changed() && !slider.dragged());
                        if ui.button("Defaults").clicked() {
                            again |= self.skin != tapmo::handles::SkinOptions::authoring();
                            self.skin = tapmo::handles::SkinOptions::authoring();
                        }
                    });
                });
                if again && let (Some(w), Some(m)) = (self.worker(), &self.rt.mesh) {
                    w.submit(Job::Predict(m.clone(), self.rt.skeleton.clone(), self.skin));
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
