//! Native file dialogs (rfd, through the desktop's file-chooser portal) on their own thread: the UI keeps
//! drawing while one is open, and the answer arrives as a message. Where no desktop session bus exists
//! (a headless machine, CI) no dialog can open; the panels' path fields still work.

use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, Sender, channel};

use super::document::EXTENSION;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Purpose {
    OpenCharacter,
    ExportTake,
    OpenProject,
    SaveProject,
}

impl Purpose {
    fn title(self) -> &'static str {
        match self {
            Purpose::OpenCharacter => "Open a character",
            Purpose::ExportTake => "Export the take as glTF",
            Purpose::OpenProject => "Open a TapMo project",
            Purpose::SaveProject => "Save the TapMo project",
        }
    }

    fn saves(self) -> bool {
        matches!(self, Purpose::ExportTake | Purpose::SaveProject)
    }
}

/// A dialog's answer: the path, or `None` when it was cancelled.
pub type Answer = (Purpose, Option<PathBuf>);

pub struct Dialogs {
    tx: Sender<Answer>,
    rx: Receiver<Answer>,
    open: Option<Purpose>,
}

impl Default for Dialogs {
    fn default() -> Self {
        let (tx, rx) = channel();
        Self { tx, rx, open: None }
    }
}

/// Why no dialog can open here, if none can.
pub fn unavailable() -> Option<&'static str> {
    let bus = std::env::var_os("DBUS_SESSION_BUS_ADDRESS").is_some()
        || std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| Path::new(&d).join("bus").exists());
    (!bus).then_some("no desktop file chooser here (no session bus): type the path in the field")
}

impl Dialogs {
    pub fn is_open(&self) -> bool {
        self.open.is_some()
    }

    /// Opens a dialog for `purpose`, starting at `start` (a folder, or a file name to suggest when
    /// saving). One at a time: a second request while one is open is ignored.
    pub fn show(
        &mut self,
        purpose: Purpose,
        start: Option<PathBuf>,
        repaint: impl Fn() + Send + 'static,
    ) -> Result<(), &'static str> {
        if self.open.is_some() {
            return Ok(());
        }
        if let Some(why) = unavailable() {
            return Err(why);
        }
        self.open = Some(purpose);
        let tx = self.tx.clone();
        std::thread::spawn(move || {
            let mut d = rfd::FileDialog::new().set_title(purpose.title());
            d = match purpose {
                Purpose::OpenCharacter => d
                    .add_filter("3D characters", &["glb", "gltf", "obj"])
                    .add_filter("All files", &["*"]),
                Purpose::ExportTake => d.add_filter("glTF binary", &["glb"]),
                Purpose::OpenProject | Purpose::SaveProject => {
                    d.add_filter("TapMo project", &[EXTENSION])
                }
            };
            if let Some(s) = &start {
                let (dir, name) = if s.is_dir() {
                    (Some(s.as_path()), None)
                } else {
                    (s.parent().filter(|p| p.is_dir()), s.file_name())
                };
                if let Some(dir) = dir {
                    d = d.set_directory(dir);
                }
                if let (true, Some(name)) = (purpose.saves(), name) {
                    d = d.set_file_name(name.to_string_lossy());
                }
            }
            let picked = if purpose.saves() {
                d.save_file()
            } else {
                d.pick_file()
            };
            let _ = tx.send((purpose, picked));
            repaint();
        });
        Ok(())
    }

    /// The answer of the dialog that closed since the last call, if one did.
    pub fn poll(&mut self) -> Option<Answer> {
        let a = self.rx.try_recv().ok()?;
        self.open = None;
        Some(a)
    }
}

/// A file name for exporting a take: its name and the first words of its prompt.
pub fn export_name(take: &str, prompt: &str) -> String {
    let words: Vec<String> = prompt
        .split(|c: char| !c.is_alphanumeric())
        .map(str::to_lowercase)
        .filter(|w| {
            !w.is_empty() && !matches!(w.as_str(), "a" | "an" | "the" | "person" | "someone")
        })
        .take(4)
        .collect();
    let take: String = take
        .chars()
        .map(|c| {
            if c.is_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '-'
            }
        })
        .collect();
    if words.is_empty() {
        format!("{take}.glb")
    } else {
        format!("{take}-{}.glb", words.join("-"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn export_names_come_from_the_take_and_its_prompt() {
        assert_eq!(
            export_name("take 2", "A person waves with the left hand"),
            "take-2-waves-with-left-hand.glb"
        );
        assert_eq!(export_name("take 1", "…"), "take-1.glb");
    }
}
