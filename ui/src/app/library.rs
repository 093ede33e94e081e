//! The bundled character library (`assets/characters/`): thumbnails rendered on their own thread the first
//! time the library is shown (the CPU rasteriser of the contact sheets, material colours, a front view for
//! upright bodies and a side view for long ones), then kept as textures.

use eframe::egui;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, channel};

pub const THUMB_PX: usize = 96;

/// The bundled characters, by file name.
pub fn bundled() -> Vec<PathBuf> {
    let dir = tapmo::assets::assets_dir().join("characters");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|d| {
            d.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|e| e == "glb"))
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// A character's picture in its rest pose.
pub fn thumbnail(path: &Path) -> Result<egui::ColorImage, String> {
    let c = tapmo::mesh::load(path).map_err(|e| e.to_string())?;
    let mesh = c.mesh;
    let mut colors = vec![[0.75f32, 0.78, 0.85]; mesh.vertex_count()];
    for g in &mesh.groups {
        let base = mesh
            .materials
            .get(g.material)
            .map_or([0.75, 0.78, 0.85, 1.0], |m| m.base_color);
        for t in &mesh.triangles[g.triangles.clone()] {
            for &v in t {
                if let Some(c) = colors.get_mut(v as usize) {
                    *c = [base[0], base[1], base[2]];
                }
            }
        }
    }
    let b = mesh.bounds().ok_or("an empty mesh")?;
    let size = b.size();
    // Long bodies (quadrupeds, fish) read better from the side.
    let view = if size.z > 1.2 * size.x {
        tapmo::render::View::Side
    } else {
        tapmo::render::View::Front
    };
    let img = tapmo::render::render(
        &mesh.positions,
        &mesh.triangles,
        &colors,
        &[],
        view,
        THUMB_PX,
        &[b.min, b.max],
    );
    let rgb: Vec<u8> = img.pixels.iter().flatten().copied().collect();
    Ok(egui::ColorImage::from_rgb([img.width, img.height], &rgb))
}

/// Thumbnails, rendered once.
#[derive(Default)]
pub struct Library {
    pub thumbs: BTreeMap<PathBuf, Option<egui::TextureHandle>>,
    rx: Option<Receiver<(PathBuf, Result<egui::ColorImage, String>)>>,
}

impl Library {
    /// Starts rendering the thumbnails if that has not happened yet; takes in those that are done.
    pub fn update(&mut self, ctx: &egui::Context) {
        if self.rx.is_none() && self.thumbs.is_empty() {
            let (tx, rx) = channel();
            let paths = bundled();
            for p in &paths {
                self.thumbs.insert(p.clone(), None);
            }
            let repaint = ctx.clone();
            std::thread::spawn(move || {
                for p in paths {
                    let t = thumbnail(&p);
                    if tx.send((p, t)).is_err() {
                        return;
                    }
                    repaint.request_repaint();
                }
            });
            self.rx = Some(rx);
        }
        if let Some(rx) = &self.rx {
            while let Ok((p, t)) = rx.try_recv() {
                match t {
                    Ok(img) => {
                        let name = p.display().to_string();
                        let tex = ctx.load_texture(name, img, egui::TextureOptions::LINEAR);
                        self.thumbs.insert(p, Some(tex));
                    }
                    Err(e) => {
                        tracing::warn!("thumbnail of {}: {e}", p.display());
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_bundled_character_has_a_thumbnail_with_something_on_it() {
        let all = bundled();
        assert!(all.len() >= 6, "{all:?}");
        for p in all {
            let img = thumbnail(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            assert_eq!(img.size, [THUMB_PX, THUMB_PX]);
            let bg = img.pixels[0];
            let drawn = img.pixels.iter().filter(|c| **c != bg).count();
            assert!(
                drawn > THUMB_PX * THUMB_PX / 20,
                "{}: {drawn} pixels drawn",
                p.display()
            );
        }
    }
}
