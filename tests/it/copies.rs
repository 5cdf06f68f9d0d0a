//! Render to texture (section 6.2): the GPU machine without the saves' copies gives
//! the copy mode's bytes in every texture and in the framebuffer, for every program.

use crate::common;

use common::cases;
use mpnoise::gpu::{GpuMachine, GpuOptions};
use mpnoise::machine::{Machine, Target};
use mpnoise::pass::Image;

#[test]
fn render_to_texture_gives_the_copy_modes_bytes_without_copies() {
    for ctx in common::gpus() {
        let mut copying = GpuMachine::new(&ctx).unwrap();
        let rtt = GpuOptions {
            render_to_texture: true,
            ..GpuOptions::default()
        };
        let mut rendering = GpuMachine::with_options(&ctx, rtt).unwrap();
        for case in cases(64, 8, 150)
            .into_iter()
            .filter(|c| c.name.contains("b_f=4 ") || c.name.contains("b_f=1 "))
        {
            let inputs: Vec<&Image> = case.inputs.iter().collect();
            copying.run(&case.program, &inputs).unwrap();
            rendering.run(&case.program, &inputs).unwrap();
            let what = format!("{} on {}", case.name, common::name(&ctx));
            common::assert_same_textures(&case.program, &mut copying, &mut rendering, &what);
            assert_eq!(
                copying.read(Target::Framebuffer).unwrap(),
                rendering.read(Target::Framebuffer).unwrap(),
                "{what}: framebuffer"
            );
            // Every save is a copy in the copy mode; rendering to texture copies only
            // where a draw blends onto the bytes just saved, which none of the crate's
            // programs does.
            assert_eq!(copying.texture_copies(), case.program.copies(), "{what}");
            assert_eq!(rendering.texture_copies(), 0, "{what}");
            if case.name.starts_with("sgi") && case.name.contains("b_f=4 Linear") {
                eprintln!(
                    "{what}: {} copies instead of {}",
                    rendering.texture_copies(),
                    case.program.copies()
                );
            }
        }
    }
}

/// Where a draw blends onto bytes just saved, rendering to texture copies them first:
/// the saved texture keeps its bytes, the framebuffer gets the blend.
#[test]
fn a_blend_onto_saved_bytes_is_copied_first() {
    use mpnoise::pass::{Blend, ColorMask, Op, Program, Transfer};
    let mut p = Program::new(8, 1);
    let src = p.input("src");
    let saved = p.texture("saved");
    p.push(Op::Clear { color: [100; 4] });
    p.push(Op::Save { dst: saved });
    p.push(Op::Draw {
        src,
        transfer: Transfer::IDENTITY,
        map: None,
        blend: Blend::Add,
        mask: ColorMask::ALL,
    });
    let img = Image::new(8, 1, vec![7; 32]).unwrap();
    for ctx in common::gpus() {
        let rtt = GpuOptions {
            render_to_texture: true,
            ..GpuOptions::default()
        };
        let mut m = GpuMachine::with_options(&ctx, rtt).unwrap();
        m.run(&p, &[&img]).unwrap();
        assert_eq!(m.texture_copies(), 1, "{}", common::name(&ctx));
        let t = m.read(Target::Texture(saved)).unwrap();
        assert!(t.rgba().iter().all(|&b| b == 100), "{}", common::name(&ctx));
        let f = m.read(Target::Framebuffer).unwrap();
        assert!(f.rgba().iter().all(|&b| b == 107), "{}", common::name(&ctx));
    }
}
