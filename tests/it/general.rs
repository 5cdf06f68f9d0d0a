//! Figure 3's general program on one RGB texture: its counts, its bytes against the
//! SGI program's, and the GPU against the soft machine.

use crate::common;

use mpnoise::lattice::Interp;
use mpnoise::machine::{Machine, SoftMachine, Target};
use mpnoise::programs::general::{self, GeneralOptions};
use mpnoise::programs::sgi::{self, SgiOptions};
use mpnoise::FixedPoint;

fn options(bf: u32, interp: Interp) -> (GeneralOptions, SgiOptions) {
    let format = FixedPoint::new(bf).unwrap();
    (
        GeneralOptions {
            format,
            interp,
            ..GeneralOptions::default()
        },
        SgiOptions {
            format,
            interp,
            ..SgiOptions::default()
        },
    )
}

#[test]
fn counts_beside_the_sgi_programs() {
    let g = general::program(256, 256, &GeneralOptions::default()).unwrap();
    let s = sgi::program(256, 256, &SgiOptions::default()).unwrap();
    eprintln!(
        "general {} passes {} copies; SGI {} passes {} copies",
        g.program.passes(),
        g.program.copies(),
        s.program.passes(),
        s.program.copies()
    );
    assert_eq!((g.program.passes(), g.program.copies()), (84, 23));
    assert_eq!((s.program.passes(), s.program.copies()), (131, 39));
    let (gc, _) = options(4, Interp::Cubic);
    let cubic = general::program(256, 256, &gc).unwrap();
    assert_eq!(cubic.program.passes(), 84 + 12);
}

#[test]
fn the_noise_is_the_sgi_programs_at_every_split() {
    let (w, h) = (256u32, 32u32);
    let mut soft = SoftMachine::new();
    for (bf, interp) in (0..=8)
        .map(|b| (b, Interp::Linear))
        .chain([(4, Interp::Cubic), (2, Interp::Cubic)])
    {
        for r in [0u8, 77, 255] {
            let (go, so) = options(bf, interp);
            let g = general::program(w, h, &go).unwrap();
            let s = sgi::program(w, h, &so).unwrap();
            let solid = general::slice_input(w, h, r).unwrap();
            soft.run(&g.program, &[&solid]).unwrap();
            let gn = soft.read(Target::Texture(g.textures.noise)).unwrap();
            let inputs = sgi::slice_inputs(w, h, r).unwrap();
            soft.run(&s.program, &[&inputs[0], &inputs[1], &inputs[2]])
                .unwrap();
            let sn = soft.read(Target::Texture(s.textures.noise)).unwrap();
            assert_eq!(
                gn.channel(0).unwrap(),
                sn.channel(0).unwrap(),
                "b_f {bf} {interp:?} r {r}"
            );
        }
    }
}

#[test]
fn gpu_equals_soft_in_every_texture_at_every_split() {
    for ctx in common::gpus() {
        let mut gpu = mpnoise::gpu::GpuMachine::new(&ctx).unwrap();
        let mut soft = common::twin(&ctx);
        for bf in 0..=8u32 {
            let (go, _) = options(
                bf,
                if bf == 3 {
                    Interp::Cubic
                } else {
                    Interp::Linear
                },
            );
            let (w, h) = (64u32, 16u32);
            let g = general::program(w, h, &go).unwrap();
            let solid = general::slice_input(w, h, 200).unwrap();
            gpu.run(&g.program, &[&solid]).unwrap();
            soft.run(&g.program, &[&solid]).unwrap();
            common::assert_same_textures(
                &g.program,
                &mut gpu,
                &mut soft,
                &format!("{}: b_f {bf}", common::name(&ctx)),
            );
        }
    }
}
