//! Machines run [`Program`]s. [`SoftMachine`] is a byte-exact CPU model of the 8-bit
//! framebuffer; [`GpuMachine`](crate::gpu::GpuMachine) draws with wgpu. Both follow the
//! rules in [`rules`](crate::rules) and must give the same bytes. [`FusedMachine`] and
//! [`FusedGpu`](crate::gpu::FusedGpu) run a whole program per texel (see
//! [`fuse`](crate::pass::fuse)), with the same bytes, and keep only its outputs.
//!
//! A program is data that any machine runs: the SGI program on the GPU where there is
//! one, else on the soft machine, the same bytes either way.
//!
//! ```
//! use mpnoise::machine::{Machine, SoftMachine, Target};
//! use mpnoise::programs::sgi::{self, SgiOptions};
//! let sgi = sgi::program(64, 64, &SgiOptions::default())?; // section 4 as written: 131 passes
//! let inputs = sgi::slice_inputs(64, 64, 8)?; // tex_s, tex_t, tex_r (b_f = 4, r = 0.5)
//! let mut machine: Box<dyn Machine> = match mpnoise::gpu::Context::new_headless() {
//!     Ok(ctx) => Box::new(mpnoise::gpu::GpuMachine::new(&ctx)?),
//!     Err(_) => Box::new(SoftMachine::new()), // the CPU machine, `exact` rules
//! };
//! machine.run(&sgi.program, &[&inputs[0], &inputs[1], &inputs[2]])?;
//! let noise = machine.read(Target::Texture(sgi.textures.noise))?.channel(0)?;
//! assert_eq!(noise.len(), 64 * 64);
//! # Ok::<(), mpnoise::Error>(())
//! ```
//!
//! `ctx.twin()` (`Context::twin`) is the CPU twin of an adapter (its rules probed once
//! per context); `GpuMachine::texture` and `FusedGpu::texture` give the result as a
//! wgpu texture to bind in the application's own passes, with no readback.

pub(crate) mod fused;
mod lanes;
pub(crate) mod points;
pub(crate) mod soft;

pub use fused::FusedMachine;
pub use lanes::Lanes;
pub use soft::{integer_parts, run_bytes, SoftMachine};

use crate::pass::{Image, Program, TexId};
use crate::ProgramError;
use crate::{Error, Result};

/// What to read back after a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Target {
    /// The framebuffer as the last op left it.
    Framebuffer,
    /// A texture of the program (an input or a saved one).
    Texture(TexId),
}

/// Something that runs pass programs.
pub trait Machine {
    /// A short description: `soft`, or `gpu` with the adapter.
    fn describe(&self) -> String;

    /// Runs `program` on `inputs`, one image per [`Program::inputs`] entry, in order.
    /// Everything is checked before any work starts.
    fn run(&mut self, program: &Program, inputs: &[&Image]) -> Result<()>;

    /// Waits until the last run has finished (a no-op on the soft machine).
    fn finish(&mut self) -> Result<()>;

    /// Reads a texture or the framebuffer as the last run left it.
    fn read(&mut self, target: Target) -> Result<Image>;

    /// The bytes of images, tables and registers the machine holds for the last
    /// program it ran (device memory on a GPU, host memory on the CPU): what running
    /// the program costs in memory, 0 before a run.
    fn memory_bytes(&self) -> u64;

    /// The host memory a run of `program` would take on this machine, known before it
    /// runs (`None` beyond `u64`), so a caller can refuse a run too large for
    /// [`MAX_BYTES`](crate::limits::MAX_BYTES) before it allocates the inputs. GPU
    /// machines hold their textures on the device: 0 here.
    fn host_bytes(&self, program: &Program) -> Option<u64> {
        let _ = program;
        Some(0)
    }
}

/// [`ProgramError::NotAnOutput`] for a target a fused machine did not compute.
pub(crate) fn not_an_output(target: Target) -> Error {
    ProgramError::NotAnOutput {
        target: match target {
            Target::Framebuffer => "the framebuffer".to_owned(),
            Target::Texture(t) => format!("texture {}", t.0),
        },
    }
    .into()
}

/// The checks every machine makes before a run: a valid program within the size
/// limit ([`crate::limits`]), and one input image of the program's size per declared
/// input.
pub fn check_run(program: &Program, inputs: &[&Image]) -> Result<()> {
    program.validate()?;
    crate::limits::check_side(program.width(), program.height())?;
    let declared = program.inputs();
    if declared.len() != inputs.len() {
        return Err(ProgramError::InputCount {
            expected: declared.len(),
            got: inputs.len(),
            names: declared
                .iter()
                .map(|&t| program.name(t))
                .collect::<Vec<_>>()
                .join(", "),
        }
        .into());
    }
    for image in inputs {
        if (image.width(), image.height()) != (program.width(), program.height()) {
            return Err(ProgramError::SizeMismatch {
                a_width: image.width(),
                a_height: image.height(),
                b_width: program.width(),
                b_height: program.height(),
            }
            .into());
        }
    }
    Ok(())
}

/// The most threads a CPU machine uses, whatever it is asked for.
pub const MAX_THREADS: usize = 256;

/// The fewest evaluations of a register-combiner channel that a table of it replaces
/// before the machines make one: a table over two bytes costs 65 536 evaluations, where
/// a texel of a draw (or of a fused run) costs one. The fused machines table a run's
/// channels from this many texels ([`FusedMachine`]'s `CombineTable`); the soft machine
/// a setup whose draws cover this many texels in all ([`SoftMachine`]).
pub(crate) const COMBINE_TABLE_TEXELS: usize = 1 << 16;

/// Runs `work` on every item on at most `threads` threads: the calling thread and up
/// to `threads - 1` spawned ones, each taking the next item until none is left. A
/// thread the OS refuses to start is simply not there, so any `threads` is safe: more
/// than there are items, or than the OS gives, runs on fewer.
pub(crate) fn parallel<T: Send>(items: Vec<T>, threads: usize, work: impl Fn(T) + Sync) {
    let n = threads.clamp(1, items.len().max(1));
    if n == 1 {
        items.into_iter().for_each(work);
        return;
    }
    let queue = std::sync::Mutex::new(items.into_iter());
    let next = || {
        queue
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .next()
    };
    let drain = || {
        while let Some(item) = next() {
            work(item);
        }
    };
    std::thread::scope(|scope| {
        for i in 1..n {
            let spawned = std::thread::Builder::new()
                .name(format!("mpnoise worker {i}"))
                .spawn_scoped(scope, drain);
            if spawned.is_err() {
                break;
            }
        }
        drain();
    });
}
