//! The takes panel: every generation with its prompt, compare two side by side, delete, export.

use eframe::egui;
use std::path::PathBuf;

use super::dialogs::Purpose;
use super::document::Take;
use super::state::TapmoApp;
use super::worker::Job;

impl TapmoApp {
    pub(crate) fn takes_ui(&mut self, ui: &mut egui::Ui) {
        ui.strong("Takes");
        let mut pick = None;
        let mut compare = None;
        for (i, t) in self.rt.takes.iter().enumerate() {
            let text = format!(
                "{}{}: {}",
                t.name,
                if t.locked.is_some() { " (edit)" } else { "" },
                t.settings.prompt
            );
            ui.horizontal(|ui| {
                let on = self.rt.compare == Some(i);
                if ui
                    .selectable_label(on, "vs")
                    .on_hover_text("Compare: show this take beside the current one")
                    .clicked()
                {
                    compare = Some((!on).then_some(i));
                }
                if ui
                    .selectable_label(self.rt.current == Some(i), text)
                    .clicked()
                {
                    pick = Some(i);
                }
            });
        }
        if let Some(c) = compare {
            self.rt.compare = c;
        }
        if let Some(i) = pick {
            self.rt.current = Some(i);
            self.rt.time = 0.0;
            self.rt.version += 1;
        }
        if let Some(i) = self.rt.current
            && ui.button("Delete take").clicked()
        {
            self.rt.takes.remove(i);
            self.rt.compare = match self.rt.compare {
                Some(j) if j == i => None,
                Some(j) if j > i => Some(j - 1),
                c => c,
            };
            self.rt.current = i
                .checked_sub(1)
                .or((!self.rt.takes.is_empty()).then_some(0));
            self.rt.takes_revision += 1;
            self.rt.version += 1;
        }
        ui.horizontal(|ui| {
            let label = ui.label("Export to:");
            ui.text_edit_singleline(&mut self.export_path)
                .labelled_by(label.id);
        });
        let can = self.rt.current.is_some() && self.rt.rig.is_some();
        ui.horizontal(|ui| {
            if ui
                .add_enabled(can, egui::Button::new("Export glTF"))
                .on_hover_text("To the path above")
                .clicked()
            {
                self.export();
            }
            if ui
                .add_enabled(
                    can && !self.session.dialogs.is_open(),
                    egui::Button::new("Export as…"),
                )
                .clicked()
            {
                self.dialog(ui.ctx(), Purpose::ExportTake);
            }
        });
        ui.checkbox(&mut self.export_all_takes, "Every take in the file")
            .on_hover_text("One animation (a Blender action) per take, named after it; off: the current take only");
        ui.checkbox(&mut self.export_bvh, "Also a BVH beside it")
            .on_hover_text(
                "The current take as <name>.bvh (metres), on the same bones as the glTF",
            );
        if let Some(sk) = &self.rt.skeleton {
            ui.checkbox(&mut self.export_own_skeleton, "On the character's own skeleton")
                .on_hover_text(format!(
                    "Keep its {} joints, skin and bone names, the motion fitted onto them (the fit error is shown after export); off: TapMo's handle bones, exactly the motion shown",
                    sk.skeleton.len()
                ));
        }
    }

    pub fn export(&mut self) {
        let (Some(i), Some(mesh), Some(rig)) = (self.rt.current, &self.rt.mesh, &self.rt.rig)
        else {
            return;
        };
        let chosen: Vec<&Take> = if self.export_all_takes {
            // The current take first: Blender makes the first animation the active action.
            std::iter::once(&*self.rt.takes[i])
                .chain(
                    self.rt
                        .takes
                        .iter()
                        .enumerate()
                        .filter(|(j, _)| *j != i)
                        .map(|(_, t)| &**t),
                )
                .collect()
        } else {
            vec![&*self.rt.takes[i]]
        };
        let job = Job::Export {
            path: PathBuf::from(self.export_path.trim()),
            mesh: mesh.clone(),
            rig: rig.clone(),
            takes: chosen
                .into_iter()
                .map(|t| (t.name.clone(), t.motion.clone()))
                .collect(),
            onto: self
                .rt
                .skeleton
                .clone()
                .filter(|_| self.export_own_skeleton),
            bvh: self.export_bvh,
        };
        if let Some(w) = self.worker() {
            w.submit(job);
        }
    }

    /// The compared take, if one is chosen and differs from the current one.
    pub fn compared(&self) -> Option<&Take> {
        let j = self.rt.compare.filter(|&j| Some(j) != self.rt.current)?;
        self.rt.takes.get(j).map(|t| &**t)
    }

    /// Handle transforms of the compared take at the current time (looping over its own length),
    /// moved beside the character by 1.3 of its width.
    pub(crate) fn compare_matrices(&self) -> Option<Vec<glam::Mat4>> {
        let (t, rig, mesh) = (
            self.compared()?,
            self.rt.rig.as_ref()?,
            self.rt.mesh.as_ref()?,
        );
        let m = &t.motion;
        if m.frame_count() == 0 || m.handle_count != rig.handle_count() {
            return None;
        }
        let b = mesh.bounds()?;
        let shift = glam::Mat4::from_translation(glam::Vec3::X * 1.3 * b.size().x.max(b.size().z));
        let f = ((self.rt.time * m.fps) as usize) % m.frame_count();
        Some(
            m.frame(f)
                .world_rigids(&rig.handles)
                .iter()
                .map(|r| shift * r.to_mat4())
                .collect(),
        )
    }
}
