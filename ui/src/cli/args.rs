//! Values several commands share. Each enum exists only to derive clap's `ValueEnum` for an engine enum;
//! a `From` impl turns it into that enum where the command runs.

use clap::ValueEnum;

use tapmo::diffusion::sample::Articulate;
use tapmo::motion::articulate::Closing;

/// `--device` of the trainers.
#[derive(Clone, Copy, ValueEnum)]
pub enum DeviceArg {
    Cpu,
    Wgpu,
}

impl From<DeviceArg> for tapmo::compute::Backend {
    fn from(d: DeviceArg) -> Self {
        match d {
            DeviceArg::Cpu => Self::Cpu,
            DeviceArg::Wgpu => Self::Wgpu,
        }
    }
}

/// `--articulate` of `tapmo animate` and `tapmo tearing`: where the joints between handles are closed.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ArticulateArg {
    Off,
    Final,
    EveryStep,
}

impl From<ArticulateArg> for Articulate {
    fn from(a: ArticulateArg) -> Self {
        match a {
            ArticulateArg::Off => Self::Off,
            ArticulateArg::Final => Self::Final,
            ArticulateArg::EveryStep => Self::EveryStep,
        }
    }
}

impl ArticulateArg {
    /// The sampler's default (`Articulate::default()`), so every command closes joints as the app does.
    pub fn default_mode() -> Self {
        match Articulate::default() {
            Articulate::Off => Self::Off,
            Articulate::Final => Self::Final,
            Articulate::EveryStep => Self::EveryStep,
        }
    }

    /// The mode's name in a table.
    pub fn name(self) -> &'static str {
        match self {
            ArticulateArg::Off => "off",
            ArticulateArg::Final => "final",
            ArticulateArg::EveryStep => "every step",
        }
    }
}

/// `--closing` of `tapmo eval` and `tapmo tearing`: how the joints are closed.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ClosingArg {
    Translations,
    Swing,
    /// Translations re-solved over the joint tree's joints only.
    Tree,
}

impl From<ClosingArg> for Closing {
    fn from(c: ClosingArg) -> Self {
        match c {
            ClosingArg::Translations => Self::Translations,
            ClosingArg::Swing => Self::Swing,
            ClosingArg::Tree => Self::Tree,
        }
    }
}
