//! Threads: eight share one context, each with its own machine, one of them making
//! invalid calls between valid ones; each gets its own errors and the bytes of a
//! single-threaded run. The first probe asked from several threads at once runs once.
//! Eight threads share one `Noise` on the CPU machines.

use crate::common;
use mpnoise::gpu::{Context, FusedGpu, GpuMachine};
use mpnoise::machine::{Machine, Target};
use mpnoise::pass::{Image, Op, Program, TexId};
use mpnoise::Noise;

/// The SGI program at `r` code `r`, its inputs, and its noise texture as an output.
fn case(r: u8) -> (Program, Vec<Image>, Target) {
    let p = mpnoise::programs::sgi::program(24, 20, &Default::default()).unwrap();
    let mut program = p.program;
    program.output(p.textures.noise);
    let inputs = mpnoise::programs::sgi::slice_inputs(24, 20, r)
        .unwrap()
        .to_vec();
    (program, inputs, Target::Texture(p.textures.noise))
}

#[test]
fn eight_threads_share_a_context() {
    for shared in common::gpus() {
        // A fresh context, so its first probe is asked by the threads.
        let ctx = Context::named(&common::name(&shared)).unwrap();
        let twin = common::twin(&shared);
        let want: Vec<Image> = (0..8u8)
            .map(|k| {
                let (p, inputs, noise) = case(16 * k + 3);
                let mut soft = mpnoise::machine::SoftMachine::with_rules(*twin.rules());
                let refs: Vec<&Image> = inputs.iter().collect();
                soft.run(&p, &refs).unwrap();
                soft.read(noise).unwrap()
            })
            .collect();
        let barrier = std::sync::Barrier::new(8);
        std::thread::scope(|s| {
            for k in 0..8u8 {
                let (ctx, want, barrier) = (ctx.clone(), &want[usize::from(k)], &barrier);
                s.spawn(move || {
                    barrier.wait();
                    // Every thread asks for the probe at once (the machines do).
                    let mut machine: Box<dyn Machine> = if k % 2 == 0 {
                        Box::new(GpuMachine::new(&ctx).unwrap())
                    } else {
                        Box::new(FusedGpu::new(&ctx).unwrap())
                    };
                    let (p, inputs, noise) = case(16 * k + 3);
                    let refs: Vec<&Image> = inputs.iter().collect();
                    for round in 0..6 {
                        if k == 7 {
                            // Invalid calls: each is this thread's error, of its kind.
                            let mut bad = p.clone();
                            bad.push(Op::plain(TexId(999)));
                            assert!(matches!(
                                machine.run(&bad, &refs),
                                Err(mpnoise::Error::Program(
                                    mpnoise::ProgramError::UnknownId { .. }
                                ))
                            ));
                            assert!(machine.run(&p, &refs[..1]).is_err());
                            let tex = ctx.create_texture("thread texture", 4, 4).unwrap();
                            assert!(ctx.upload(&tex, &[0; 3]).is_err());
                        }
                        machine
                            .run(&p, &refs)
                            .unwrap_or_else(|e| panic!("thread {k}, round {round}: {e}"));
                        let got = machine.read(noise).unwrap();
                        assert_eq!(&got, want, "thread {k}, round {round}");
                    }
                });
            }
        });
        assert_eq!(ctx.probes_run(), 1, "{}", common::name(&shared));
    }
}

#[test]
fn eight_threads_share_a_noise_on_the_cpu() {
    for noise in [
        Noise::sgi(),
        Noise::sgi().fused(true),
        Noise::combiner().octaves(1),
    ] {
        let want: Vec<Vec<u8>> = (0..8)
            .map(|k| {
                noise
                    .render(40, 24, f64::from(k) * 0.375)
                    .unwrap()
                    .slice
                    .grey
            })
            .collect();
        std::thread::scope(|s| {
            for (k, want) in want.iter().enumerate() {
                let noise = &noise;
                s.spawn(move || {
                    for _ in 0..2 {
                        let got = noise.render(40, 24, k as f64 * 0.375).unwrap();
                        assert_eq!(&got.slice.grey, want, "thread {k}");
                        assert!(noise.render(0, 24, 0.5).is_err());
                    }
                });
            }
        });
    }
}
