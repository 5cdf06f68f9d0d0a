//! Host memory against what the fused CPU machine counts: generated programs from a
//! handful of ops up to the op limit, each run's heap measured by the test binary's
//! allocator ([`common::heap`]) and held to [`Machine::host_bytes`], the bound a
//! caller reads before it allocates anything.

use super::fuzz::{outputs, run, runner, same};
use super::gen::{self, Spec};
use crate::common::{self, heap};
use mpnoise::limits::{MAX_BYTES, MAX_OPS};
use mpnoise::machine::{FusedMachine, Machine, SoftMachine};
use mpnoise::pass::Image;
use mpnoise::{Error, ProgramError};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

/// `spec` with its ops repeated, in order, to `len` ops (a valid program stays valid:
/// every texture read is saved in the first round).
fn lengthened(mut spec: Spec, len: usize) -> Spec {
    let ops = spec.ops.clone();
    spec.ops = ops.iter().cycle().take(len).cloned().collect();
    spec
}

/// Program lengths and sizes: long programs on small images, and short ones on
/// images of a partial tile, of 65 536 texels and more (where combiner channels are
/// tabled), and of several tiles a row. Lengths from 32 768 to 300 000 are left out:
/// there the bound admits runs of gigabytes.
fn shapes() -> impl Strategy<Value = (usize, u32, u32)> {
    prop_oneof![
        (1usize..=64, 1u32..=40, 1u32..=40),
        (65usize..=4096, 1u32..=8, 1u32..=8),
        (4097usize..=32_768, 1u32..=2, 1u32..=2),
        (1usize..=160, Just(256u32), 256u32..=257),
        (1usize..=12, 2000u32..=2100, 1u32..=2),
        (300_000usize..=MAX_OPS, 1u32..=4, 1u32..=4),
        Just((MAX_OPS, 1, 1)),
        Just((MAX_OPS + 1, 1, 1)),
    ]
}

/// One case: refused before it allocates where the program is over a limit, else a
/// run whose heap stays within `host_bytes` and whose bytes are the soft machine's.
fn check(spec: &Spec, threads: usize) -> Result<(), TestCaseError> {
    let (p, inputs) = gen::build(spec);
    let refs: Vec<&Image> = inputs.iter().collect();
    let mut m = FusedMachine::new().threads(threads);
    let bound = m.host_bytes(&p);
    let (result, peak) = heap::measure(|| m.run(&p, &refs));
    let fail = |what: String| {
        TestCaseError::fail(format!(
            "{} ops at {}x{} on {threads} threads: {what}",
            p.ops().len(),
            p.width(),
            p.height()
        ))
    };
    if p.ops().len() > MAX_OPS || bound.is_none_or(|b| b > MAX_BYTES) {
        let refused = matches!(
            result,
            Err(Error::Program(
                ProgramError::TooMany { what: "ops", .. } | ProgramError::OutOfMemory { .. }
            ))
        );
        if !refused {
            return Err(fail(format!("not refused: {result:?}")));
        }
        // What a refusal may hold: the checks' own bookkeeping, nothing of the run.
        if peak > 1 << 20 {
            return Err(fail(format!("refused after {peak} bytes of heap")));
        }
        return Ok(());
    }
    result.map_err(|e| fail(format!("run: {e}")))?;
    let bound = bound.unwrap_or(u64::MAX);
    if peak > bound {
        return Err(fail(format!(
            "the run held {peak} bytes of heap; host_bytes said {bound}"
        )));
    }
    let outs = outputs(&p);
    let got = run(&mut m, &p, &inputs, &outs).map_err(fail)?;
    let mut soft = SoftMachine::new();
    let want = run(&mut soft, &p, &inputs, &outs).map_err(fail)?;
    same("fused8 cpu", &p, &outs, &want, &got)
}

/// Generated programs on the fused CPU machine from one op to one past the op limit,
/// on one to three threads: a run holds no more heap than `host_bytes` said before
/// it, and a program past `MAX_OPS` or `MAX_BYTES` is refused with next to no heap.
/// Alone in a process, so that no other test's allocations count.
#[test]
fn generated_programs_hold_no_more_heap_than_host_bytes_says() {
    if !common::alone("trust::memory::generated_programs_hold_no_more_heap_than_host_bytes_says") {
        return;
    }
    heap::count();
    let mut runner = runner(60);
    runner
        .run(
            &(gen::spec(4, 24), shapes(), 1usize..=3),
            |(spec, (len, w, h), threads)| {
                let mut spec = lengthened(spec, len);
                spec.width = w;
                spec.height = h;
                check(&spec, threads)
            },
        )
        .unwrap();
}
