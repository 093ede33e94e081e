//! A small CPU rasteriser for pictures without a GPU: a mesh coloured per vertex, lit, from the front and
//! the side, with markers (handle dots) on top. Used by `tapmo rig --png` and the contact sheets.

use glam::{Vec2, Vec3};
use std::path::Path;

use crate::error::{Error, Result, write_atomic};

#[derive(Clone, Copy, Debug)]
pub struct Marker {
    pub position: Vec3,
    pub color: [u8; 3],
    pub radius: f32,
}

/// An RGB image.
pub struct Image {
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<[u8; 3]>,
}

impl Image {
    pub fn new(width: usize, height: usize, background: [u8; 3]) -> Self {
        Self {
            width,
            height,
            pixels: vec![background; width * height],
        }
    }

    /// Copies `other` with its top-left corner at `(x, y)`.
    pub fn blit(&mut self, other: &Image, x: usize, y: usize) {
        for j in 0..other.height.min(self.height.saturating_sub(y)) {
            for i in 0..other.width.min(self.width.saturating_sub(x)) {
                self.pixels[(y + j) * self.width + x + i] = other.pixels[j * other.width + i];
            }
        }
    }

    pub fn save_png(&self, path: &Path) -> Result<()> {
        let mut bytes = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut bytes, self.width as u32, self.height as u32);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut w = enc
                .write_header()
                .map_err(|e| Error::invalid("PNG", e.to_string()))?;
            let flat: Vec<u8> = self.pixels.iter().flatten().copied().collect();
            w.write_image_data(&flat)
                .map_err(|e| Error::invalid("PNG", e.to_string()))?;
        }
        write_atomic(path, &bytes)
    }
}

/// Which way the camera looks.
#[derive(Clone, Copy, Debug)]
pub enum View {
    /// From +Z towards −Z (the character faces the camera).
    Front,
    /// From +X towards −X.
    Side,
}

/// Frames `bounds_points` and renders the mesh (orthographic).
pub fn render(
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    colors: &[[f32; 3]],
    markers: &[Marker],
    view: View,
    size: usize,
    frame_points: &[Vec3],
) -> Image {
    let project = |p: Vec3| -> Vec3 {
        match view {
            View::Front => Vec3::new(p.x, p.y, p.z),
            View::Side => Vec3::new(-p.z, p.y, p.x),
        }
    };
    let frame: Vec<Vec3> = if frame_points.is_empty() {
        positions.to_vec()
    } else {
        frame_points.to_vec()
    };
    let (lo, hi) = frame
        .iter()
        .map(|p| project(*p))
        .fold((Vec3::MAX, Vec3::MIN), |(a, b), p| (a.min(p), b.max(p)));
    let extent = (hi - lo).truncate().max_element().max(1e-9) * 1.1;
    let centre = (lo + hi) * 0.5;
    let s = size as f32;
    let to_px = |p: Vec3| -> Vec3 {
        let q = project(p);
        Vec3::new(
            (q.x - centre.x) / extent * s + s * 0.5,
            s * 0.5 - (q.y - centre.y) / extent * s,
            q.z,
        )
    };
    let mut img = Image::new(size, size, [40, 42, 48]);
    let mut depth = vec![f32::NEG_INFINITY; size * size];
    let light = Vec3::new(0.4, 0.7, 1.0).normalize();
    let light = project(light);
    let px: Vec<Vec3> = positions.iter().map(|p| to_px(*p)).collect();
    for t in triangles {
        let [a, b, c] = t.map(|i| i as usize);
        let (pa, pb, pc) = (px[a], px[b], px[c]);
        let n = (project(positions[b]) - project(positions[a]))
            .cross(project(positions[c]) - project(positions[a]));
        let shade = 0.35 + 0.65 * (n.normalize_or_zero().dot(light)).abs();
        let min = pa.min(pb).min(pc);
        let max = pa.max(pb).max(pc);
        let area = edge(pa.truncate(), pb.truncate(), pc.truncate());
        if area.abs() < 1e-12 {
            continue;
        }
        let (x0, x1) = (
            min.x.floor().max(0.0) as usize,
            (max.x.ceil() as usize).min(size - 1),
        );
        let (y0, y1) = (
            min.y.floor().max(0.0) as usize,
            (max.y.ceil() as usize).min(size - 1),
        );
        for y in y0..=y1 {
            for x in x0..=x1 {
                let p = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let (w0, w1, w2) = (
                    edge(pb.truncate(), pc.truncate(), p) / area,
                    edge(pc.truncate(), pa.truncate(), p) / area,
                    edge(pa.truncate(), pb.truncate(), p) / area,
                );
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                let z = w0 * pa.z + w1 * pb.z + w2 * pc.z;
                let i = y * size + x;
                if z > depth[i] {
                    depth[i] = z;
                    let col: [f32; 3] = std::array::from_fn(|ch| {
                        (w0 * colors[a][ch] + w1 * colors[b][ch] + w2 * colors[c][ch]) * shade
                    });
                    img.pixels[i] = col.map(|v| (v.clamp(0.0, 1.0) * 255.0) as u8);
                }
            }
        }
    }
    for m in markers {
        let c = to_px(m.position);
        let r = m.radius;
        let (x0, x1) = (
            (c.x - r - 1.0).max(0.0) as usize,
            ((c.x + r + 1.0) as usize).min(size - 1),
        );
        let (y0, y1) = (
            (c.y - r - 1.0).max(0.0) as usize,
            ((c.y + r + 1.0) as usize).min(size - 1),
        );
        for y in y0..=y1 {
            for x in x0..=x1 {
                let d = Vec2::new(x as f32 + 0.5 - c.x, y as f32 + 0.5 - c.y).length();
                if d <= r + 1.0 {
                    img.pixels[y * size + x] = if d > r - 1.0 { [0, 0, 0] } else { m.color };
                }
            }
        }
    }
    img
}

fn edge(a: Vec2, b: Vec2, p: Vec2) -> f32 {
    (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x)
}

/// A distinct colour per handle; handle 0 (the root) is red.
pub fn handle_color(k: usize) -> [f32; 3] {
    if k == 0 {
        return [0.9, 0.1, 0.1];
    }
    // Golden-angle hues, away from pure red.
    let h = (0.08 + k as f32 * 0.618_034) % 1.0;
    let h = 0.06 + h * 0.88;
    hsv(h, 0.6, 0.95)
}

fn hsv(h: f32, s: f32, v: f32) -> [f32; 3] {
    let i = (h * 6.0).floor();
    let f = h * 6.0 - i;
    let (p, q, t) = (v * (1.0 - s), v * (1.0 - f * s), v * (1.0 - (1.0 - f) * s));
    match i as i32 % 6 {
        0 => [v, t, p],
        1 => [q, v, p],
        2 => [p, v, t],
        3 => [p, q, v],
        4 => [t, p, v],
        _ => [v, p, q],
    }
}

/// Every vertex's colour: the handles' colours ([`handle_color`]) blended by its weights (`V × k`).
pub fn weight_colors(weights: &[f32], vertices: usize, k: usize) -> Vec<[f32; 3]> {
    let palette: Vec<[f32; 3]> = (0..k).map(handle_color).collect();
    (0..vertices)
        .map(|v| {
            let mut c = [0.0f32; 3];
            for (w, p) in weights[v * k..(v + 1) * k].iter().zip(&palette) {
                for ch in 0..3 {
                    c[ch] += w * p[ch];
                }
            }
            c
        })
        .collect()
}

/// One pose of a motion framed on its own centre, in a box of half-size `half` (the whole motion's
/// bounds): the pictures of a contact sheet share one scale.
pub fn render_centred(
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    colors: &[[f32; 3]],
    view: View,
    size: usize,
    half: Vec3,
) -> Image {
    let centre =
        positions.iter().copied().fold(Vec3::ZERO, |a, b| a + b) / positions.len().max(1) as f32;
    render(
        positions,
        triangles,
        colors,
        &[],
        view,
        size,
        &[centre - half, centre + half],
    )
}

/// Front and side views of a mesh coloured by its handle weights, with a dot per handle (root in red).
pub fn rig_picture(
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    weights: &[f32],
    handles: &[Vec3],
    size: usize,
) -> Image {
    let colors = weight_colors(weights, positions.len(), handles.len());
    let markers: Vec<Marker> = handles
        .iter()
        .enumerate()
        .map(|(h, p)| Marker {
            position: *p,
            color: if h == 0 {
                [230, 20, 20]
            } else {
                [245, 245, 245]
            },
            radius: if h == 0 { 7.0 } else { 4.0 },
        })
        .collect();
    let front = render(
        positions,
        triangles,
        &colors,
        &markers,
        View::Front,
        size,
        positions,
    );
    let side = render(
        positions,
        triangles,
        &colors,
        &markers,
        View::Side,
        size,
        positions,
    );
    let mut out = Image::new(size * 2, size, [40, 42, 48]);
    out.blit(&front, 0, 0);
    out.blit(&side, size, 0);
    out
}
