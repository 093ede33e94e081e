#![no_main]
use libfuzzer_sys::fuzz_target;

// A `--base` take (`tapmo::export::take_from_export`): a GLB that loads is read back as a handle motion
// of a six-handle rig over its own mesh, so the refit path runs on whatever skin and clip the file has.
// The refit is a fit per frame: only one loaded input in 8 (by content) goes that far.
fuzz_target!(|data: &[u8]| {
    let path = std::path::Path::new("fuzz.glb");
    let Ok(c) = tapmo::mesh::load_gltf_bytes(path, data) else {
        return;
    };
    let sample = data.iter().fold(0u8, |h, b| h.wrapping_mul(31).wrapping_add(*b)) % 8 == 0;
    if !sample || c.mesh.positions.is_empty() {
        return;
    }
    let rig = tapmo::motion::HandleRig::banded(&c.mesh.positions, 6, 6.0);
    let _ = tapmo::export::take_from_export(path, &c, &c.mesh.positions, &rig);
});
