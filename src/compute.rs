//! Which burn device the networks run on: the pure-Rust CPU backend (flex) always; a GPU through
//! burn-wgpu when the binary is built with `--features wgpu` and a real adapter exists.

use burn::prelude::Device;
use serde::{Deserialize, Serialize};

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
            "this build has no GPU support: build with `cargo build --release --features wgpu`",
        )),
    }
}
