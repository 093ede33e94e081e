#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(b) = tapmo::rig::bvh::parse_bvh(std::path::Path::new("fuzz.bvh"), text, tapmo::rig::bvh::BvhUnits::Auto) {
            let _ = b.clip.resample(20.0);
        }
    }
});
