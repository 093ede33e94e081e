//! `tapmo bench viewport`: the viewport's frame on whatever wgpu adapter this machine has (lavapipe on a
//! machine without a GPU): a ~100k-vertex skinned mesh, 30 handles moving every frame, grid on, drawn
//! at 1280 × 720 through the same `ViewportCallback::prepare` the app uses, submitted and waited for.

use eframe::egui_wgpu::{CallbackResources, CallbackTrait, ScreenDescriptor, wgpu};
use std::sync::Arc;
use std::time::Instant;

use crate::app::viewport::render::{Renderer, Scene, ViewportCallback, gpu_vertices};
use tapmo::mesh::shapes;
use tapmo::motion::HandleRig;

pub fn run(repeats: usize) -> anyhow::Result<()> {
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter =
        pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions::default()))
            .map_err(|e| {
                anyhow::anyhow!("no wgpu adapter: {e} (install mesa-vulkan-drivers for lavapipe)")
            })?;
    let info = adapter.get_info();
    let (device, queue) =
        pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor::default()))?;
    let mut resources = CallbackResources::default();
    resources.insert(Renderer::new(
        &device,
        &queue,
        wgpu::TextureFormat::Rgba8Unorm,
    ));

    let mesh = shapes::capsule(316, 316);
    let k = 30;
    let rig = HandleRig::banded(&mesh.positions, k, 20.0);
    let colors = vec![[0.7, 0.72, 0.75]; mesh.vertex_count()];
    let vertices = Arc::new(gpu_vertices(&mesh, Some(&rig), &colors));
    let indices: Arc<Vec<u32>> = Arc::new(mesh.triangles.iter().flatten().copied().collect());
    let motion = super::swaying_motion(k, 60, 0.1, 0.0);
    let mut camera = crate::app::viewport::OrbitCamera::default();
    if let Some(b) = mesh.bounds() {
        camera.frame(b.min, b.max);
    }
    let size = [1280u32, 720];
    let screen = ScreenDescriptor {
        size_in_pixels: size,
        pixels_per_point: 1.0,
    };
    let frame = |i: usize, resources: &mut CallbackResources| {
        let scene = Scene {
            compare_matrices: None,
            version: 1,
            vertices: vertices.clone(),
            indices: indices.clone(),
            handle_matrices: motion
                .frame(i % motion.frame_count())
                .world_rigids(&rig.handles)
                .iter()
                .map(|r| r.to_mat4())
                .collect(),
            clip_from_world: camera.clip_from_world(size[0] as f32 / size[1] as f32),
            eye: camera.eye(),
            grid: true,
            wireframe: false,
        };
        let cb = ViewportCallback {
            scene,
            size_px: size,
        };
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor::default());
        let extra = cb.prepare(&device, &queue, &screen, &mut encoder, resources);
        queue.submit(extra.into_iter().chain(std::iter::once(encoder.finish())));
        device.poll(wgpu::PollType::wait_indefinitely()).map(|_| ())
    };
    // The first frame uploads the mesh; then time steady frames.
    frame(0, &mut resources).map_err(|e| anyhow::anyhow!("{e}"))?;
    let n = repeats.max(30);
    let mut times = Vec::with_capacity(n);
    for i in 1..=n {
        let t = Instant::now();
        frame(i, &mut resources).map_err(|e| anyhow::anyhow!("{e}"))?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    let median = times[times.len() / 2];
    outln!(
        "viewport: {} vertices, {} triangles, 30 handles skinned on the GPU, 1280×720, on {} ({:?}): median {:.1} ms per frame ({:.0} fps), slowest {:.1} ms, {n} frames",
        mesh.vertex_count(),
        mesh.triangles.len(),
        info.name,
        info.backend,
        median,
        1e3 / median,
        times[times.len() - 1]
    );
    Ok(())
}
