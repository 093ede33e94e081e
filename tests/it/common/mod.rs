//! Helpers shared by the integration tests: where the data and the external tools are, and skipping.
#![allow(dead_code)] // each area uses a subset

use std::path::{Path, PathBuf};
use std::process::Command;

pub mod tiny;

/// The largest difference between two equally long runs of numbers (weights, motion data).
pub fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0f32, f32::max)
}

/// A character shipped in `assets/characters`, by its file's stem ("Casual").
pub fn bundled(name: &str) -> tapmo::mesh::Character {
    let path = tapmo::assets::assets_dir().join(format!("characters/{name}.glb"));
    tapmo::mesh::load(&path).unwrap_or_else(|e| panic!("the bundled {name} loads: {e}"))
}

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `$TAPMO_DATA`, or `shared/data` beside an ancestor of the repository.
pub fn data_dir() -> Option<PathBuf> {
    if let Some(d) = std::env::var_os("TAPMO_DATA") {
        let d = PathBuf::from(d);
        return d.is_dir().then_some(d);
    }
    repo()
        .ancestors()
        .map(|a| a.join("shared/data"))
        .find(|d| d.join("quaternius/manifest.tsv").is_file())
}

/// The data folder, or `None` after printing why the test skips.
pub fn data_or_skip(test: &str) -> Option<PathBuf> {
    let d = data_dir();
    if d.is_none() {
        eprintln!(
            "SKIP {test}: the training data (../shared/data or $TAPMO_DATA) is not on this machine"
        );
    }
    d
}

/// Skips (returns false) when a tool is missing, unless `TAPMO_REQUIRE_TOOLS=1` (CI), where it fails.
pub fn tool_or_skip(test: &str, tool: &str, why: &str) -> bool {
    let ok = Command::new(tool)
        .arg("--version")
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !ok {
        assert!(
            std::env::var("TAPMO_REQUIRE_TOOLS").as_deref() != Ok("1"),
            "{test}: {tool} is required here (TAPMO_REQUIRE_TOOLS=1) but not installed"
        );
        eprintln!("SKIP {test}: `{tool}` is not installed ({why}); .ci/run installs it");
    }
    ok
}

/// The folder holding the npm package `gltf-validator`, or `None` after printing why.
pub fn validator_or_skip(test: &str) -> Option<PathBuf> {
    if !tool_or_skip(test, "node", "the Khronos validator runs on Node.js") {
        return None;
    }
    let dir = std::env::var_os("TAPMO_NODE_MODULES")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo().join(".ci/node/node_modules"));
    if dir.join("gltf-validator").is_dir() {
        return Some(dir);
    }
    assert!(
        std::env::var("TAPMO_REQUIRE_TOOLS").as_deref() != Ok("1"),
        "{test}: gltf-validator is required but not in {}",
        dir.display()
    );
    eprintln!(
        "SKIP {test}: gltf-validator is not installed in {} (npm install --prefix .ci/node gltf-validator)",
        dir.display()
    );
    None
}

/// (errors, warnings, messages) of the Khronos validator on a file.
pub fn validate(node_modules: &Path, file: &Path) -> (u64, u64, String) {
    let out = Command::new("node")
        .arg(repo().join("tools/validate_gltf.cjs"))
        .arg(file)
        .env("NODE_PATH", node_modules)
        .output()
        .expect("node runs");
    assert!(
        out.status.success(),
        "validator failed on {}: {}",
        file.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("validator prints JSON");
    (
        v["errors"].as_u64().unwrap_or(u64::MAX),
        v["warnings"].as_u64().unwrap_or(u64::MAX),
        v["messages"].to_string(),
    )
}

/// Characters of the Quaternius manifest that have clips, with their category: `(relative path, category)`.
pub fn quaternius(data: &Path) -> Vec<(String, String)> {
    let text = std::fs::read_to_string(data.join("quaternius/manifest.tsv")).expect("manifest");
    text.lines()
        .skip(1)
        .filter_map(|l| {
            let f: Vec<&str> = l.split('\t').collect();
            (f.len() >= 6 && f[5].trim() != "0").then(|| (f[0].to_string(), f[1].to_string()))
        })
        .collect()
}
