//! Where the shipped assets (`assets/`: model weights, default characters) are at run time.

use std::path::PathBuf;

/// `$TAPMO_ASSETS`; else `assets/` beside the executable or up to three folders above it (a cargo build
/// puts the binary in `target/<profile>/`); else the source tree's `assets/`.
pub fn assets_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("TAPMO_ASSETS") {
        return PathBuf::from(d);
    }
    if let Ok(exe) = std::env::current_exe() {
        for dir in exe.ancestors().skip(1).take(4) {
            let a = dir.join("assets");
            if a.join("models").is_dir() {
                return a;
            }
        }
    }
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets")
}

pub fn models_dir() -> PathBuf {
    assets_dir().join("models")
}
