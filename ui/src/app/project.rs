//! The document's operations on the app: project save / open, undo / redo and their shortcuts, autosave,
//! and the Project panel (`document.rs` has the file format and the history).

use eframe::egui;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use super::dialogs::Purpose;
use super::document::{
    FORMAT, Project, SavedRig, SavedTake, Snapshot, Take, autosave_path, previous_autosave_path,
    project_of_autosave, set_aside_earlier_autosave,
};
use super::state::TapmoApp;
use super::worker::Job;

/// How long after an edit the autosave waits at most.
pub const AUTOSAVE_EVERY: Duration = Duration::from_secs(30);

impl TapmoApp {
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            settings: self.settings.clone(),
            lock: self.lock.clone(),
            takes: self.rt.takes.clone(),
            current: self.rt.current,
            takes_revision: self.rt.takes_revision,
        }
    }

    fn restore(&mut self, s: Snapshot) {
        self.settings = s.settings;
        self.lock = s.lock.clone();
        self.rt.takes = s.takes;
        self.rt.current = s.current.filter(|&c| c < self.rt.takes.len());
        self.rt.takes_revision = s.takes_revision;
        self.rt.time = 0.0;
        self.rt.version += 1;
    }

    /// Records the document in the history when it changed since the last record.
    pub fn record_edit(&mut self) {
        if self
            .rt
            .history
            .records(&self.settings, &self.lock, self.rt.takes_revision)
        {
            return;
        }
        let now = self.snapshot();
        if self.rt.history.commit(now) {
            self.rt.edits += 1;
        }
    }

    pub fn undo(&mut self) {
        self.record_edit();
        if let Some(s) = self.rt.history.undo(self.snapshot()) {
            self.restore(s);
            self.rt.status = "undone".into();
            self.rt.edits += 1;
        }
    }

    pub fn redo(&mut self) {
        if let Some(s) = self.rt.history.redo(self.snapshot()) {
            self.restore(s);
            self.rt.status = "redone".into();
            self.rt.edits += 1;
        }
    }

    pub fn shortcuts(&mut self, ctx: &egui::Context) {
        let (undo, redo, save) = ctx.input_mut(|i| {
            let redo = i.consume_key(
                egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
                egui::Key::Z,
            ) || i.consume_key(egui::Modifiers::COMMAND, egui::Key::Y);
            let undo = i.consume_key(egui::Modifiers::COMMAND, egui::Key::Z);
            let save = i.consume_key(egui::Modifiers::COMMAND, egui::Key::S);
            (undo, redo, save)
        });
        if redo {
            self.redo();
        } else if undo {
            self.undo();
        }
        if save {
            match self.project_target() {
                Some(path) => self.save_project(&path),
                None if !self.session.dialogs.is_open() => self.dialog(ctx, Purpose::SaveProject),
                None => {}
            }
        }
    }

    /// The document as a project file.
    pub fn to_project(&self) -> Option<Project> {
        let mesh = self.rt.mesh_path.clone()?;
        Some(Project {
            format: FORMAT,
            mesh: std::path::absolute(&mesh).unwrap_or(mesh),
            rig: match (&self.rt.rig, &self.rt.shape_feature) {
                (Some(r), Some(f)) => Some(SavedRig {
                    rig: (**r).clone(),
                    shape_feature: (**f).clone(),
                }),
                _ => None,
            },
            takes: self
                .rt
                .takes
                .iter()
                .map(|t| SavedTake {
                    name: t.name.clone(),
                    settings: t.settings.clone(),
                    locked: t.locked.clone(),
                    motion: t.motion.clone(),
                })
                .collect(),
            current: self.rt.current,
            settings: self.settings.clone(),
            lock: self.lock.clone(),
        })
    }

    /// The project file named in the field, else the one this document came from; `None` for a new,
    /// never saved document (its buttons then ask where, rather than writing into the working folder).
    fn project_target(&self) -> Option<PathBuf> {
        let field = self.project_field.trim();
        if field.is_empty() {
            self.rt.project_path.clone()
        } else {
            Some(PathBuf::from(field))
        }
    }

    pub fn save_project(&mut self, path: &Path) {
        let Some(p) = self.to_project() else {
            self.rt.error = Some("Open a character before saving a project.".into());
            return;
        };
        match p.save(path) {
            Ok(()) => {
                self.rt.project_path = Some(path.to_path_buf());
                self.rt.saved_edits = Some(self.rt.edits);
                self.rt.status = format!("saved {}", path.display());
                let _ = std::fs::remove_file(autosave_path(Some(path)));
            }
            Err(e) => self.rt.error = Some(format!("Could not save the project: {e:#}")),
        }
    }

    /// Reads a project and opens its character; the rig and takes are applied once the mesh has loaded.
    pub fn open_project(&mut self, path: &Path) {
        match Project::load(path) {
            Ok(p) => {
                self.rt.status = format!("opening {}", path.display());
                let mesh = p.mesh.clone();
                self.rt.pending_project = Some(p);
                // An autosave is a recovered copy: saving goes to the project it came from, or, for a
                // project never saved, asks where.
                let target = project_of_autosave(path);
                self.project_field = target
                    .as_ref()
                    .map(|t| t.display().to_string())
                    .unwrap_or_default();
                self.rt.project_path = target;
                if let Some(w) = self.session.worker.as_ref() {
                    w.submit(Job::Load(mesh));
                }
            }
            Err(e) => self.rt.error = Some(format!("Could not open the project: {e:#}")),
        }
    }

    /// Applies an opened project to the freshly loaded character. Returns whether it carried a rig that
    /// fits the mesh (else the caller predicts one, and takes that need the old rig are dropped).
    pub fn apply_project(&mut self, p: Project) -> bool {
        let vertices = self.rt.mesh.as_ref().map(|m| m.vertex_count()).unwrap_or(0);
        self.settings = p.settings;
        self.lock = p.lock;
        let rig = p.rig.filter(|r| {
            let fits = r.rig.vertex_count() == vertices;
            if !fits {
                self.rt.error = Some(format!(
                    "The project's rig has {} vertices, the character now has {vertices}: the character \
                     file changed, so the rig is predicted again and the takes are not loaded.",
                    r.rig.vertex_count()
                ));
            }
            fits
        });
        let Some(r) = rig else {
            return false;
        };
        self.rt.rig = Some(Arc::new(r.rig));
        self.rt.shape_feature = Some(Arc::new(r.shape_feature));
        self.rt.takes = p
            .takes
            .into_iter()
            .map(|t| {
                Arc::new(Take {
                    name: t.name,
                    settings: t.settings,
                    motion: t.motion,
                    locked: t.locked,
                })
            })
            .collect();
        self.rt.current = p.current;
        self.rt.takes_revision += 1;
        self.rt.version += 1;
        self.rt.status = format!("opened project: {} takes", self.rt.takes.len());
        self.rt.saved_edits = Some(self.rt.edits);
        true
    }

    /// Writes the autosave copy when there were edits since the last one and a while has passed.
    pub fn autosave(&mut self) {
        let Some(every) = self.session.autosave_every else {
            return;
        };
        let due = match self.rt.autosaved {
            Some((edits, at)) => edits != self.rt.edits && at.elapsed() >= every,
            None => {
                self.rt.autosaved = Some((self.rt.edits, Instant::now()));
                false
            }
        };
        // One autosave at a time; the next is due again on the next frame.
        let busy = self
            .rt
            .autosaving
            .as_ref()
            .is_some_and(|h| !h.is_finished());
        if !due || busy || self.rt.takes.is_empty() {
            return;
        }
        self.rt.autosaved = Some((self.rt.edits, Instant::now()));
        let path = autosave_path(self.rt.project_path.as_deref());
        match set_aside_earlier_autosave(&path, &mut self.session.autosaves_written) {
            Ok(Some(previous)) => {
                self.rt.status = format!(
                    "an earlier session's autosave is kept as {}",
                    previous.display()
                );
            }
            Ok(None) => {}
            Err(e) => {
                // Writing over it would lose that session's work: this session does not autosave there.
                self.rt.error = Some(format!(
                    "{} was left by an earlier session and cannot be moved aside ({e}); autosave is off \
                     for this session so as not to write over it.",
                    path.display()
                ));
                self.session.autosave_every = None;
                return;
            }
        }
        if let Some(p) = self.to_project() {
            // Encoding and writing every take is tens of milliseconds with a few takes: not on the
            // UI thread.
            let job = move || {
                if let Some(dir) = path.parent() {
                    let _ = std::fs::create_dir_all(dir);
                }
                if let Err(e) = p.save(&path) {
                    tracing::warn!("autosave to {} failed: {e:#}", path.display());
                }
            };
            self.rt.autosaving = std::thread::Builder::new()
                .name("tapmo-autosave".into())
                .spawn(job)
                .map_err(|e| tracing::warn!("cannot start the autosave: {e}"))
                .ok();
        }
    }

    pub fn project_ui(&mut self, ui: &mut egui::Ui) {
        ui.strong("Project");
        ui.horizontal(|ui| {
            let label = ui.label("Project file:");
            ui.add(egui::TextEdit::singleline(&mut self.project_field).hint_text("not saved yet"))
                .labelled_by(label.id);
        });
        ui.horizontal(|ui| {
            let free = !self.session.dialogs.is_open();
            if ui.button("Save project").clicked() {
                match self.project_target() {
                    Some(path) => self.save_project(&path),
                    None if free => self.dialog(ui.ctx(), Purpose::SaveProject),
                    None => {}
                }
            }
            if ui.button("Open project").clicked() {
                match self.project_target() {
                    Some(path) => self.request_open(path),
                    None if free => self.dialog(ui.ctx(), Purpose::OpenProject),
                    None => {}
                }
            }
        });
        ui.horizontal(|ui| {
            let free = !self.session.dialogs.is_open();
            if ui
                .add_enabled(free, egui::Button::new("Save as…"))
                .clicked()
            {
                self.dialog(ui.ctx(), Purpose::SaveProject);
            }
            if ui.add_enabled(free, egui::Button::new("Open…")).clicked() {
                self.dialog(ui.ctx(), Purpose::OpenProject);
            }
        });
        ui.horizontal(|ui| {
            if ui
                .add_enabled(self.rt.history.can_undo(), egui::Button::new("Undo"))
                .on_hover_text("Ctrl+Z")
                .clicked()
            {
                self.undo();
            }
            if ui
                .add_enabled(self.rt.history.can_redo(), egui::Button::new("Redo"))
                .on_hover_text("Ctrl+Shift+Z")
                .clicked()
            {
                self.redo();
            }
            let auto = autosave_path(self.rt.project_path.as_deref());
            if auto.is_file()
                && ui
                    .button("Recover autosave")
                    .on_hover_text(auto.display().to_string())
                    .clicked()
            {
                self.open_project(&auto);
            }
            let previous = previous_autosave_path(&auto);
            if previous.is_file()
                && ui
                    .button("Recover earlier session")
                    .on_hover_text(format!(
                        "The autosave an earlier session left (it crashed or was closed before \
                         saving): {}",
                        previous.display()
                    ))
                    .clicked()
            {
                self.open_project(&previous);
            }
        });
    }
}
