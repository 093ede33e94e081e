#![no_main]
use libfuzzer_sys::fuzz_target;

// A project file the app opens (`tapmo::project::Project::from_bytes`): any bytes give a project or an
// error, never a panic.
fuzz_target!(|data: &[u8]| {
    let _ = tapmo::project::Project::from_bytes(std::path::Path::new("fuzz.tapmo"), data);
});
