//! The desktop app (placeholder until the app issue lands): drop or pass a file to see what it holds.

use eframe::egui;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

pub fn run() -> anyhow::Result<()> {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_inner_size([1100.0, 700.0])
            .with_title("TapMo"),
        ..Default::default()
    };
    eframe::run_native(
        "TapMo",
        options,
        Box::new(|cc| Ok(Box::new(TapmoApp::new(cc)))),
    )
    .map_err(|e| anyhow::anyhow!("cannot open the window: {e}"))
}

#[derive(Default, Serialize, Deserialize)]
#[serde(default)]
pub struct TapmoApp {
    recent: Vec<PathBuf>,
    #[serde(skip)]
    summary: Option<Result<String, String>>,
}

impl TapmoApp {
    fn new(cc: &eframe::CreationContext<'_>) -> Self {
        cc.storage
            .and_then(|s| eframe::get_value(s, eframe::APP_KEY))
            .unwrap_or_default()
    }

    fn open(&mut self, path: PathBuf) {
        self.summary = Some(
            tapmo::mesh::load(&path)
                .map(|c| crate::cli::describe(&path, &c))
                .map_err(|e| e.to_string()),
        );
        self.recent.retain(|p| p != &path);
        self.recent.insert(0, path);
        self.recent.truncate(10);
    }
}

impl eframe::App for TapmoApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let dropped: Vec<PathBuf> = ui.ctx().input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_path_buf())
                .collect()
        });
        if let Some(p) = dropped.into_iter().next() {
            self.open(p);
        }
        egui::Panel::left("recent").show(ui, |ui| {
            ui.heading("TapMo");
            ui.label("Recent files");
            let mut open = None;
            for p in &self.recent {
                if ui.link(p.display().to_string()).clicked() {
                    open = Some(p.clone());
                }
            }
            if let Some(p) = open {
                self.open(p);
            }
        });
        egui::CentralPanel::default().show(ui, |ui| match &self.summary {
            None => {
                ui.label("Drop a .glb, .gltf or .obj file here to inspect it.");
            }
            Some(Ok(s)) => {
                egui::ScrollArea::vertical().show(ui, |ui| ui.monospace(s));
            }
            Some(Err(e)) => {
                ui.colored_label(ui.visuals().error_fg_color, e);
            }
        });
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, eframe::APP_KEY, self);
    }
}
