//! The guarantees under any input: generated programs and inputs on every machine
//! (`fuzz`), the defects a read of the code found, each with its regression test
//! (`defects`), memory against what the machines count (`memory`), generated texture descriptors (`targets`), long runs (`soak`), a lost device (`device`) and threads (`threads`).

mod defects;
mod device;
mod fuzz;
pub mod gen;
mod hard;
mod memory;
mod round_two;
mod soak;
mod targets;
mod threads;
