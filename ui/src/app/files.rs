//! Files the user picks: opening a character (or a project, through its character), the character panel
//! (path, dialog, library, recent files), native dialogs for characters, exports and projects, and the
//! question asked before opening another character would close takes that were never saved.

use eframe::egui;
use std::path::PathBuf;

use super::dialogs::{Purpose, export_name};
use super::document::EXTENSION;
use super::library::{Library, THUMB_PX};
use super::state::TapmoApp;
use super::worker::Job;

impl TapmoApp {
    /// Opens a character, or a project (or its autosave) through its character.
    pub fn open(&mut self, path: PathBuf) {
        if path
            .extension()
            .is_some_and(|e| e == EXTENSION || e == "autosave")
        {
            self.open_project(&path);
            return;
        }
        self.rt.status = format!("loading {}", path.display());
        if let Some(w) = self.worker() {
            w.submit(Job::Load(path));
        }
    }

    /// Opens the native dialog for `purpose`, starting where the user last was.
    pub fn dialog(&mut self, ctx: &egui::Context, purpose: Purpose) {
        let folder = |p: &Option<PathBuf>| p.as_ref().and_then(|p| p.parent().map(PathBuf::from));
        let start = match purpose {
            Purpose::OpenCharacter => folder(&self.rt.mesh_path),
            Purpose::ExportTake => {
                let name = self
                    .rt
                    .current
                    .map(|i| export_name(&self.rt.takes[i].name, &self.rt.takes[i].settings.prompt))
                    .unwrap_or_else(|| "take.glb".into());
                let dir = PathBuf::from(self.export_path.trim())
                    .parent()
                    .map(PathBuf::from)
                    .filter(|d| d.is_dir())
                    .or_else(|| folder(&self.rt.mesh_path));
                Some(dir.map(|d| d.join(&name)).unwrap_or(PathBuf::from(name)))
            }
            Purpose::OpenProject => folder(&self.rt.project_path),
            // A new project is offered beside its character, named after it.
            Purpose::SaveProject => self.rt.project_path.clone().or_else(|| {
                self.rt
                    .mesh_path
                    .as_ref()
                    .map(|m| m.with_extension("tapmo"))
            }),
        };
        let ctx = ctx.clone();
        if let Err(why) = self
            .session
            .dialogs
            .show(purpose, start, move || ctx.request_repaint())
        {
            self.rt.status = why.into();
        }
    }

    /// Acts on the answer of a dialog that closed.
    pub fn dialog_answer(&mut self) {
        let Some((purpose, Some(path))) = self.session.dialogs.poll() else {
            return;
        };
        match purpose {
            Purpose::OpenCharacter => self.request_open(path),
            Purpose::ExportTake => {
                self.export_path = path.display().to_string();
                self.export();
            }
            Purpose::OpenProject => self.request_open(path),
            Purpose::SaveProject => {
                let path = if path.extension().is_none() {
                    path.with_extension(EXTENSION)
                } else {
                    path
                };
                self.project_field = path.display().to_string();
                self.save_project(&path);
            }
        }
    }

    /// Takes made or changed since the project was last saved (or opened).
    pub fn unsaved(&self) -> bool {
        !self.rt.takes.is_empty() && self.rt.saved_edits != Some(self.rt.edits)
    }

    /// Opens a character or project the user asked for, asking first when that would close unsaved takes.
    pub fn request_open(&mut self, path: PathBuf) {
        if self.unsaved() {
            self.rt.confirm_open = Some(path);
        } else {
            self.open(path);
        }
    }

    /// The question before unsaved takes are closed.
    pub fn confirm_open_ui(&mut self, ctx: &egui::Context) {
        let Some(path) = self.rt.confirm_open.clone() else {
            return;
        };
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let mut choice = None;
        egui::Modal::new(egui::Id::unique("confirm open")).show(ctx, |ui| {
            ui.heading(format!("Open {name}?"));
            ui.label(format!(
                "{} take(s) of this character are not saved in a project; opening another file closes them.",
                self.rt.takes.len()
            ));
            ui.horizontal(|ui| {
                if ui.button("Save project, then open").clicked() {
                    choice = Some(0);
                }
                if ui.button("Open without saving").clicked() {
                    choice = Some(1);
                }
                if ui.button("Cancel").clicked() || ui.input(|i| i.key_pressed(egui::Key::Escape)) {
                    choice = Some(2);
                }
            });
        });
        match choice {
            Some(0) => {
                let target = self
                    .rt
                    .project_path
                    .clone()
                    .unwrap_or_else(|| PathBuf::from(self.project_field.trim()));
                self.save_project(&target);
                self.rt.confirm_open = None;
                // Only a save that worked lets the takes go.
                if !self.unsaved() {
                    self.open(path);
                }
            }
            Some(1) => {
                self.rt.confirm_open = None;
                self.open(path);
            }
            Some(_) => self.rt.confirm_open = None,
            None => {}
        }
    }

    pub(crate) fn character_ui(&mut self, ui: &mut egui::Ui) {
        ui.strong("Character");
        if let Some(p) = &self.rt.mesh_path {
            ui.label(
                p.file_name()
                    .map(|f| f.to_string_lossy().into_owned())
                    .unwrap_or_default(),
            );
        }
        ui.horizontal(|ui| {
            let label = ui.label("File:");
            ui.text_edit_singleline(&mut self.open_path)
                .labelled_by(label.id);
            if ui.button("Open").clicked() && !self.open_path.trim().is_empty() {
                self.request_open(PathBuf::from(self.open_path.trim()));
            }
        });
        if ui
            .add_enabled(!self.session.dialogs.is_open(), egui::Button::new("Open…"))
            .on_hover_text("Choose a .glb, .gltf or .obj file (or drop one on the window)")
            .clicked()
        {
            self.dialog(ui.ctx(), Purpose::OpenCharacter);
        }
        let mut pick = egui::CollapsingHeader::new("Library")
            .open(self.rt.open_library.take())
            .show(ui, |ui| {
                self.session.library.update(ui.ctx());
                library_ui(ui, &self.session.library)
            })
            .body_returned
            .flatten();
        egui::CollapsingHeader::new("Recent").show(ui, |ui| {
            if self.recent.is_empty() {
                ui.weak("nothing opened yet");
            }
            for p in &self.recent {
                let name = p
                    .file_name()
                    .map(|f| f.to_string_lossy().into_owned())
                    .unwrap_or_default();
                // A file moved or deleted since stays listed (it may be on a drive not mounted now),
                // greyed out and not clickable.
                let there = p.exists();
                let hover = if there {
                    p.display().to_string()
                } else {
                    format!("{} (not found)", p.display())
                };
                if ui
                    .add_enabled(there, egui::Link::new(name))
                    .on_hover_text(&hover)
                    .on_disabled_hover_text(&hover)
                    .clicked()
                {
                    pick = Some(p.clone());
                }
            }
            if !self.recent.is_empty() && ui.small_button("Clear list").clicked() {
                self.recent.clear();
            }
        });
        if let Some(p) = pick {
            self.request_open(p);
        }
    }
}

/// The bundled characters as picture buttons, three to a row; returns the one clicked.
fn library_ui(ui: &mut egui::Ui, library: &Library) -> Option<PathBuf> {
    let mut pick = None;
    let side = THUMB_PX as f32;
    egui::Grid::new("library")
        .spacing([6.0, 6.0])
        .show(ui, |ui| {
            for (i, (path, tex)) in library.thumbs.iter().enumerate() {
                let name = path
                    .file_stem()
                    .map(|f| f.to_string_lossy().into_owned())
                    .unwrap_or_default();
                ui.vertical(|ui| {
                    let clicked = match tex {
                        Some(t) => ui
                            .add(egui::Button::image(
                                egui::Image::new(t).fit_to_exact_size(egui::vec2(side, side)),
                            ))
                            .on_hover_text(&name)
                            .clicked(),
                        None => ui
                            .add_sized([side, side], egui::Button::new("…"))
                            .on_hover_text(&name)
                            .clicked(),
                    };
                    ui.small(&name);
                    if clicked {
                        pick = Some(path.clone());
                    }
                });
                if i % 3 == 2 {
                    ui.end_row();
                }
            }
        });
    pick
}
