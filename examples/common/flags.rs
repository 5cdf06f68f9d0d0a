//! Flag values the examples share: clap's names for the library's enums, each
//! converted once here.

// Each example uses some of these.
#![allow(dead_code)]

use clap::ValueEnum;
use mpnoise::lattice::{Hash, Interp, Sum};

/// `on` or `off`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OnOff {
    On,
    Off,
}

impl OnOff {
    pub fn on(self) -> bool {
        self == Self::On
    }
}

/// How octaves combine: `fbm` or `turbulence`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SumArg {
    Fbm,
    Turbulence,
}

impl From<SumArg> for Sum {
    fn from(s: SumArg) -> Sum {
        match s {
            SumArg::Fbm => Sum::Fbm,
            SumArg::Turbulence => Sum::Turbulence,
        }
    }
}

/// How the programs weight the corners: `linear` or the conclusion's `cubic`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum InterpArg {
    Linear,
    Cubic,
}

impl From<InterpArg> for Interp {
    fn from(i: InterpArg) -> Interp {
        match i {
            InterpArg::Linear => Interp::Linear,
            InterpArg::Cubic => Interp::Cubic,
        }
    }
}

/// How the SGI program combines a lattice point's components: `sum` or `xor`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum HashArg {
    Sum,
    Xor,
}

impl From<HashArg> for Hash {
    fn from(h: HashArg) -> Hash {
        match h {
            HashArg::Sum => Hash::Sum,
            HashArg::Xor => Hash::Xor,
        }
    }
}
