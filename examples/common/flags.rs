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

/// A tool's `main`: parses `A` (one line on stderr and status 2 where the flags are
/// bad), checks what clap cannot (`check`, status 2), runs (`run`; one line and status
/// 1 where it fails), and prints the line it returns on stdout.
pub fn main<A: clap::Parser, C>(
    check: impl FnOnce(&A) -> Result<C, String>,
    run: impl FnOnce(A, C) -> Result<String, String>,
) -> std::process::ExitCode {
    use std::process::ExitCode;
    let args = match A::try_parse() {
        Ok(a) => a,
        Err(e) if !e.use_stderr() => {
            print!("{e}");
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            // clap's first paragraph (the error and the values it takes), not the usage.
            let text = e.to_string();
            let first: Vec<&str> = text
                .lines()
                .take_while(|l| !l.trim().is_empty())
                .map(str::trim)
                .collect();
            let first = first.join(" ");
            let first = first.strip_prefix("error: ").unwrap_or(&first);
            eprintln!("error: {first}; see --help");
            return ExitCode::from(2);
        }
    };
    let checked = match check(&args) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    match run(args, checked) {
        Ok(line) => {
            println!("{line}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
