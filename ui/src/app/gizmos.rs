//! The handles over the viewport: a dot each (root in red, kept ones ringed, those that move no
//! vertex small and dim), a click to select one, Ctrl+click to keep or free it in a locked
//! regeneration.

use std::sync::Arc;

use eframe::egui;

use super::state::TapmoApp;
use tapmo::diffusion::animate::Keep;
use tapmo::motion::HandleRig;

impl TapmoApp {
    /// A dot per handle over the viewport (root in red, the selected one ringed and labelled); a click
    /// near a dot selects that handle (its heatmap shows when the heatmap is on).
    pub(super) fn gizmos_ui(&mut self, ui: &egui::Ui, response: &egui::Response, aspect: f32) {
        let Some(rig) = self.rt.rig.clone() else {
            return;
        };
        let clip = self.camera.clip_from_world(aspect);
        let rect = response.rect;
        let on_screen: Vec<Option<egui::Pos2>> = self
            .handle_positions()
            .iter()
            .map(|p| {
                let c = clip.project_point3(*p);
                ((0.0..=1.0).contains(&c.z)).then(|| {
                    egui::pos2(
                        rect.min.x + (c.x + 1.0) * 0.5 * rect.width(),
                        rect.min.y + (1.0 - c.y) * 0.5 * rect.height(),
                    )
                })
            })
            .collect();
        let painter = ui.painter_at(rect);
        let kept = self
            .lock
            .as_ref()
            .map(|k| k.handles(&rig))
            .unwrap_or_default();
        // Handles that carry no more than a trace of any vertex float where the motion model puts
        // them, often off the body: drawn small and dim, so that the rig reads as what moves.
        let cached =
            (self.rt.largest_weights.as_ref()).is_some_and(|(of, _)| Arc::ptr_eq(of, &rig));
        if !cached {
            self.rt.largest_weights = Some((rig.clone(), rig.largest_weights()));
        }
        let largest = (self.rt.largest_weights.as_ref()).map_or(&[][..], |(_, w)| w.as_slice());
        for (h, p) in on_screen.iter().enumerate() {
            let Some(p) = p else { continue };
            let selected = self.rt.selected_handle == Some(h);
            if kept.binary_search(&h).is_ok() {
                // Kept handles: a ring in the lock colour.
                painter.circle_stroke(*p, 6.5, egui::Stroke::new(2.0, KEPT_COLOR));
            }
            let empty = h != 0 && largest.get(h).is_some_and(|w| *w < HandleRig::TRACE);
            let (fill, radius) = if h == 0 {
                (egui::Color32::from_rgb(230, 30, 30), 6.0)
            } else if empty {
                (egui::Color32::from_gray(120), 2.5)
            } else {
                (egui::Color32::from_gray(235), 4.0)
            };
            painter.circle_filled(*p, radius, fill);
            if selected {
                painter.circle_stroke(*p, 9.0, egui::Stroke::new(2.0, egui::Color32::YELLOW));
            }
            if selected || h == 0 {
                painter.text(
                    *p + egui::vec2(10.0, -10.0),
                    egui::Align2::LEFT_BOTTOM,
                    &rig.names[h],
                    egui::FontId::proportional(13.0),
                    egui::Color32::WHITE,
                );
            }
        }
        if response.clicked()
            && let Some(click) = response.interact_pointer_pos()
        {
            let nearest = on_screen
                .iter()
                .enumerate()
                .filter_map(|(h, p)| p.map(|p| (h, p.distance(click))))
                .filter(|(_, d)| *d < 12.0)
                .min_by(|a, b| a.1.total_cmp(&b.1));
            let toggle = ui.input(|i| i.modifiers.command || i.modifiers.ctrl);
            match (nearest, toggle) {
                (Some((h, _)), true) => {
                    let keep = self.lock.clone().unwrap_or(Keep::Handles(Vec::new()));
                    self.lock = Some(keep.toggled(&rig, h));
                    self.rt.selected_handle = Some(h);
                }
                (nearest, _) => self.rt.selected_handle = nearest.map(|(h, _)| h),
            }
        }
    }
}

/// The ring around handles a locked regeneration keeps.
const KEPT_COLOR: egui::Color32 = egui::Color32::from_rgb(255, 150, 40);
