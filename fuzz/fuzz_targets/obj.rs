#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = tapmo::mesh::load_obj_bytes(std::path::Path::new("fuzz.obj"), data);
});
