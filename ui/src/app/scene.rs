//! What the viewport draws this frame: the rest mesh on the GPU (rebuilt only when the mesh, rig or
//! colouring changes), its colours or rig heatmap, and the handle transforms of the frame on screen.

use std::sync::Arc;

use super::state::TapmoApp;
use super::viewport::Scene;
use super::viewport::render::{GpuVertex, MAX_HANDLES, gpu_vertices};
use tapmo::mesh::Mesh;

impl TapmoApp {
    /// The rest mesh with its colours and top-4 handles, rebuilt only when the mesh, rig or colouring
    /// changes; the GPU skins it every frame.
    fn gpu_mesh(&mut self) -> (Arc<Vec<GpuVertex>>, Arc<Vec<u32>>, u64) {
        let key = (self.rt.version, self.heatmap, self.rt.selected_handle);
        if let Some((k, v, i)) = &self.rt.gpu_cache
            && *k == key
        {
            return (v.clone(), i.clone(), hash_key(key));
        }
        let (mut vertices, mut indices) = (Vec::new(), Vec::new());
        if let Some(mesh) = &self.rt.mesh {
            let colors = self.vertex_colors(mesh);
            vertices = gpu_vertices(mesh, self.rt.rig.as_deref(), &colors);
            indices = mesh.triangles.iter().flatten().copied().collect();
        }
        let (v, i) = (Arc::new(vertices), Arc::new(indices));
        self.rt.gpu_cache = Some((key, v.clone(), i.clone()));
        self.rt.gpu_mesh_builds += 1;
        (v, i, hash_key(key))
    }

    pub(super) fn scene(&mut self, aspect: f32) -> Scene {
        let (vertices, indices, version) = self.gpu_mesh();
        let handle_matrices = match (self.shown_motion(), &self.rt.rig) {
            (Some(m), Some(rig)) if m.frame_count() > 0 && rig.handle_count() <= MAX_HANDLES => {
                let f = ((self.rt.time * m.fps) as usize).min(m.frame_count() - 1);
                m.frame(f)
                    .world_rigids(&rig.handles)
                    .iter()
                    .map(|r| r.to_mat4())
                    .collect()
            }
            _ => Vec::new(),
        };
        let compare_matrices = self.compare_matrices();
        Scene {
            compare_matrices,
            version,
            vertices,
            indices,
            handle_matrices,
            clip_from_world: self.camera.clip_from_world(aspect),
            eye: self.camera.eye(),
            grid: self.grid,
            wireframe: self.wireframe,
        }
    }

    /// How finely the 3D view is drawn (1 = screen resolution). Half resolution on a software
    /// rasteriser gained only ≈ 10 % of the UI frame time (`tapmo bench ui`) for a visibly softer picture,
    /// so full resolution is the default everywhere; the benchmark still compares both.
    pub fn viewport_scale(&self) -> f32 {
        self.session.viewport_scale.unwrap_or(1.0)
    }

    fn vertex_colors(&self, mesh: &Mesh) -> Vec<[f32; 3]> {
        let n = mesh.vertex_count();
        match (&self.rt.rig, self.heatmap) {
            (Some(rig), true) => {
                let k = rig.handle_count();
                (0..n)
                    .map(|v| {
                        let row = rig.row(v);
                        match self.rt.selected_handle {
                            Some(h) => heat(row[h]).map(|x| x.powf(2.2)),
                            None => {
                                let mut c = [0.0f32; 3];
                                for h in 0..k {
                                    // The palette is sRGB; the shader works in linear light.
                                    let hc = tapmo::render::handle_color(h).map(|x| x.powf(2.2));
                                    for i in 0..3 {
                                        c[i] += row[h] * hc[i];
                                    }
                                }
                                c
                            }
                        }
                    })
                    .collect()
            }
            _ => {
                let mut c = vec![[0.72, 0.74, 0.78]; n];
                for g in &mesh.groups {
                    let base = mesh
                        .materials
                        .get(g.material)
                        .map(|m| m.base_color)
                        .unwrap_or([0.72; 4]);
                    for t in &mesh.triangles[g.triangles.clone()] {
                        for &v in t {
                            c[v as usize] = [base[0], base[1], base[2]];
                        }
                    }
                }
                c
            }
        }
    }
}

fn hash_key(k: (u64, bool, Option<usize>)) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    k.hash(&mut h);
    h.finish()
}

fn heat(w: f32) -> [f32; 3] {
    let w = w.clamp(0.0, 1.0);
    [w, 0.15 + 0.5 * (1.0 - (2.0 * w - 1.0).abs()), 1.0 - w]
}
