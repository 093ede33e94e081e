#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(c) = tapmo::mesh::load_gltf_bytes(std::path::Path::new("fuzz.glb"), data) {
        // A file that loads must also survive what bake does with it. Baking is slow (a fit per frame):
        // only one loaded input in 16 (by content) is baked, so the parser gets most of the executions.
        let sample = data.iter().fold(0u8, |h, b| h.wrapping_mul(31).wrapping_add(*b)) % 16 == 0;
        if sample
            && let Some(rig) = &c.rig
            && let Some(clip) = rig.clips.first()
        {
            let _ = tapmo::bake::bake(&c, &clip.name.clone(), &Default::default());
        }
    }
});
