//! Which burn device the networks run on: the pure-Rust CPU backend (flex) always; a GPU through
//! burn-wgpu when the binary is built with `--features wgpu` and a real adapter exists.

use burn::prelude::Device;
use burn::store::{BurnpackStore, ModuleAdapter, ModuleSnapshot};
use serde::{Deserialize, Serialize};
use std::path::Path;

use crate::error::{Error, Result};

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Backend {
    #[default]
    Cpu,
    Wgpu,
}

/// The device for a backend, or an error saying how to get it.
pub fn device(backend: Backend) -> Result<Device> {
    match backend {
        Backend::Cpu => Ok(Device::flex()),
        #[cfg(feature = "wgpu")]
        Backend::Wgpu => Ok(Device::wgpu(burn::tensor::DeviceKind::DefaultDevice)),
        #[cfg(not(feature = "wgpu"))]
        Backend::Wgpu => Err(Error::invalid(
            "device wgpu",
            "this build has no GPU support: build with `cargo build --release --features wgpu` (rebuilds burn, 15–22 min)",
        )),
    }
}

/// Whether this binary was built with GPU inference (`--features wgpu`).
pub const GPU_BUILD: bool = cfg!(feature = "wgpu");

/// The backend for inference in the app: the GPU when this build has it and the display runs on a real
/// GPU adapter (on a software rasteriser burn-wgpu is ≈ 10× slower than flex), else the CPU.
pub fn inference_backend(real_gpu_adapter: bool) -> Backend {
    if GPU_BUILD && real_gpu_adapter {
        Backend::Wgpu
    } else {
        Backend::Cpu
    }
}

impl Backend {
    pub fn label(self) -> &'static str {
        match self {
            Backend::Cpu => "CPU (burn-flex)",
            Backend::Wgpu => "GPU (burn-wgpu)",
        }
    }
}

/// Reads the burnpack at `path` into `module` (through `adapter`, e.g. f16 → f32). A missing, corrupt or
/// incomplete file is `Error::Asset` naming the file and `rebuild`; burn's reader runs under
/// `catch_unwind` so a corrupt file cannot crash the app.
pub fn load_burnpack<M: ModuleSnapshot>(
    module: &mut M,
    path: &Path,
    adapter: Option<Box<dyn Fn(BurnpackStore) -> BurnpackStore>>,
    rebuild: &str,
) -> Result<()> {
    let err = |problem: String| Error::Asset {
        path: path.to_path_buf(),
        problem,
        rebuild: rebuild.to_string(),
    };
    let bytes = std::fs::read(path).map_err(|e| err(format!("cannot read: {e}")))?;
    let mut store = BurnpackStore::from_bytes(Some(burn::tensor::Bytes::from_bytes_vec(bytes)));
    if let Some(with) = adapter {
        store = with(store);
    }
    let applied = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        module.load_from(&mut store)
    }))
    .map_err(|_| err("the weights file is corrupt".into()))?
    .map_err(|e| err(format!("not a valid weights file: {e}")))?;
    if !applied.missing.is_empty() || !applied.errors.is_empty() {
        let missing: Vec<&str> = applied
            .missing
            .iter()
            .map(|m| m.0.as_str())
            .take(3)
            .collect();
        return Err(err(format!(
            "{} tensors missing (e.g. {missing:?}), {} errors",
            applied.missing.len(),
            applied.errors.len()
        )));
    }
    Ok(())
}

/// An adapter applied to a store before loading (boxed so callers without one pass `None`).
pub fn with_adapter(
    adapter: impl ModuleAdapter + Clone + 'static,
) -> Option<Box<dyn Fn(BurnpackStore) -> BurnpackStore>> {
    Some(Box::new(move |s: BurnpackStore| {
        s.with_from_adapter(adapter.clone())
    }))
}

/// Writes `module` as a burnpack at `path` and `meta` as pretty JSON at `<path>.json`, each atomically.
pub fn save_with_meta<M: ModuleSnapshot, T: Serialize>(
    module: &M,
    meta: &T,
    path: &Path,
    what: &str,
) -> Result<()> {
    let err = |e: String| Error::invalid(format!("saving the {what}"), e);
    let mut store = BurnpackStore::from_bytes(None);
    module
        .save_into(&mut store)
        .map_err(|e| err(e.to_string()))?;
    let bytes = store.get_bytes().map_err(|e| err(e.to_string()))?;
    crate::error::write_atomic(path, &bytes)?;
    let meta = serde_json::to_vec_pretty(meta).map_err(|e| err(e.to_string()))?;
    crate::error::write_atomic(&path.with_extension("json"), &meta)
}

/// Reads the `<path>.json` written by [`save_with_meta`]; a missing or foreign file is `Error::Asset`.
pub fn load_meta<T: serde::de::DeserializeOwned>(
    path: &Path,
    what: &str,
    rebuild: &str,
) -> Result<T> {
    let meta_path = path.with_extension("json");
    let err = |problem: String| meta_error(path, problem, rebuild);
    let text = std::fs::read_to_string(&meta_path).map_err(|e| err(format!("cannot read: {e}")))?;
    serde_json::from_str(&text).map_err(|e| err(format!("not {what} metadata: {e}")))
}

/// Loads a network written by [`save_with_meta`]: the `<path>.json` beside the burnpack as `T` (what
/// names it in errors), the wrapper built from it by `build`, then the burnpack read into the module
/// `net` picks out. Every loader of a `.bpk + .json` pair goes through here, so a missing, corrupt or
/// foreign file of either kind is the same `Error::Asset` naming that file and `rebuild`.
pub fn load_with_meta<T, W, M>(
    path: &Path,
    what: &str,
    rebuild: &str,
    build: impl FnOnce(T) -> Result<W>,
    net: impl FnOnce(&mut W) -> &mut M,
) -> Result<W>
where
    T: serde::de::DeserializeOwned,
    M: ModuleSnapshot,
{
    let meta: T = load_meta(path, what, rebuild)?;
    let mut wrapper = build(meta)?;
    load_burnpack(net(&mut wrapper), path, None, rebuild)?;
    Ok(wrapper)
}

/// The error [`load_meta`] gives for the `<path>.json` of a burnpack, for a loader that reads the JSON
/// in two steps (an old layout upgraded first).
pub fn meta_error(path: &Path, problem: String, rebuild: &str) -> Error {
    Error::Asset {
        path: path.with_extension("json"),
        problem,
        rebuild: rebuild.to_string(),
    }
}

/// Checks that a network's feature statistics (`mean`, `std`) have one value per frame feature.
pub fn check_statistics(what: &str, mean: &[f32], std: &[f32], features: usize) -> Result<()> {
    if mean.len() != features || std.len() != features {
        return Err(Error::invalid(
            what,
            format!(
                "statistics have {} / {} values, the config's frames have {features}",
                mean.len(),
                std.len()
            ),
        ));
    }
    Ok(())
}

/// Whether two sets of feature statistics come from the same data. A rebuilt cache differs in the last
/// float digits (parallel sums), so the means may differ by 1e-4 of a std and the stds by 1e-4 of theirs.
pub fn same_statistics(mean: &[f32], std: &[f32], other_mean: &[f32], other_std: &[f32]) -> bool {
    mean.len() == other_mean.len()
        && std.len() == other_std.len()
        && mean.len() == std.len()
        && mean
            .iter()
            .zip(other_mean)
            .zip(std.iter().zip(other_std))
            .all(|((m, om), (s, os))| {
                let tol = 1e-4 * s.abs().max(os.abs()).max(f32::MIN_POSITIVE);
                (m - om).abs() <= tol && (s - os).abs() <= tol
            })
}

/// Peak memory of rigging, animating and exporting a mesh, per vertex (measured by `tapmo bench scale`:
/// 0.68 GB at 1M vertices, the loaded mesh included), with a margin.
pub const BYTES_PER_VERTEX: u64 = 900;

/// Refuses a mesh too large for the free memory, up front, naming what it would need; a machine that
/// does not say how much is free (not Linux) is not refused.
pub fn check_memory(context: &str, vertices: usize) -> crate::error::Result<()> {
    let need = vertices as u64 * BYTES_PER_VERTEX;
    let Some(free) = available_memory() else {
        return Ok(());
    };
    if need <= free {
        return Ok(());
    }
    Err(crate::error::Error::invalid(
        context,
        format!(
            "{vertices} vertices need about {:.1} GB of memory to rig, animate and export, and {:.1} GB is free: \
             decimate the mesh (or close other programs)",
            need as f64 / 1e9,
            free as f64 / 1e9
        ),
    ))
}

/// `MemAvailable` of `/proc/meminfo`, in bytes.
fn available_memory() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/meminfo").ok()?;
    let kb: u64 = s
        .lines()
        .find(|l| l.starts_with("MemAvailable:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()?;
    Some(kb * 1024)
}

/// `(x − mean) / std` per feature of frames laid end to end (the networks' input units).
pub fn normalize(raw: &[f32], mean: &[f32], std: &[f32]) -> Vec<f32> {
    let f = mean.len().max(1);
    raw.iter()
        .enumerate()
        .map(|(i, x)| (x - mean[i % f]) / std[i % f])
        .collect()
}

/// The value of a one-element loss tensor (NaN if it cannot be read).
pub fn scalar(t: &burn::prelude::Tensor<1>) -> f32 {
    t.clone()
        .into_data()
        .try_to_vec::<f32>()
        .ok()
        .and_then(|v| v.first().copied())
        .unwrap_or(f32::NAN)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inference_runs_on_the_gpu_only_with_a_gpu_build_and_a_real_adapter() {
        assert_eq!(inference_backend(false), Backend::Cpu);
        let expected = if GPU_BUILD {
            Backend::Wgpu
        } else {
            Backend::Cpu
        };
        assert_eq!(inference_backend(true), expected);
        assert!(device(inference_backend(false)).is_ok());
    }

    #[test]
    fn a_mesh_larger_than_the_free_memory_is_refused_with_what_it_needs() {
        assert!(check_memory("rig", 10_000).is_ok());
        if available_memory().is_some() {
            // 10¹¹ vertices need 90 TB.
            let err = check_memory("rig", 100_000_000_000)
                .expect_err("refused")
                .to_string();
            assert!(
                err.contains("100000000000 vertices") && err.contains("GB is free"),
                "{err}"
            );
        }
    }

    #[test]
    fn statistics_of_a_rebuilt_cache_match_and_of_other_data_do_not() {
        let (mean, std) = (vec![0.5, -2.0, 10.0], vec![1.0, 0.1, 4.0]);
        // What a rebuild of the motion cache changes (measured: ≤ 4e-6 of a std).
        let rebuilt: Vec<f32> = mean.iter().zip(&std).map(|(m, s)| m + 4e-6 * s).collect();
        assert!(same_statistics(&mean, &std, &rebuilt, &std));
        let other: Vec<f32> = mean.iter().zip(&std).map(|(m, s)| m + 1e-2 * s).collect();
        assert!(!same_statistics(&mean, &std, &other, &std));
        assert!(!same_statistics(&mean, &std, &mean[..2], &std[..2]));
        let wider: Vec<f32> = std.iter().map(|s| s * 1.01).collect();
        assert!(!same_statistics(&mean, &std, &mean, &wider));
    }
}
