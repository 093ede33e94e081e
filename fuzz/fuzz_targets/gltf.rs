#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(c) = tapmo::mesh::load_gltf_bytes(std::path::Path::new("fuzz.glb"), data) {
        // A file that loads must also survive what bake does with it.
        if let Some(rig) = &c.rig {
            if let Some(clip) = rig.clips.first() {
                let _ = tapmo::bake::bake(&c, &clip.name.clone(), &Default::default());
            }
        }
    }
});
