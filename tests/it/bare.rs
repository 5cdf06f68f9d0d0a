//! The benches' hand-written SGI shader (`shaders/bench/bare_sgi.wgsl`) computes the
//! SGI program: its bytes are the soft machine's run of the program under llvmpipe's
//! rules (whose blend arithmetic it writes out), on every adapter, since it does the
//! arithmetic in integers. The fused GPU machine is timed against it, so the two
//! must do the same work.

use crate::common;

#[path = "../../benches/common/bare_sgi.rs"]
mod bare_sgi;

use mpnoise::programs::sgi::{self, SgiOptions};
use mpnoise::rules::Rules;

#[test]
fn the_hand_written_shader_gives_the_programs_bytes() {
    let (w, h) = (40, 260);
    let options = SgiOptions::default();
    let p = sgi::program(w, h, &options).unwrap();
    for ctx in common::gpus() {
        for r in [0u8, 8, 77, 255] {
            let inputs = sgi::slice_inputs(w, h, r).unwrap();
            let want = common::soft_sgi_noise(&p, &inputs, Rules::LAVAPIPE);
            let bare = bare_sgi::BareSgi::new(&ctx, &options.tables, w, h, r);
            let got: Vec<u8> = bare.frame().chunks(4).map(|px| px[0]).collect();
            let first = want.iter().zip(&got).position(|(a, b)| a != b);
            assert!(
                first.is_none(),
                "{} r={r}: texel {first:?} differs: program {:?}, bare {:?}",
                common::name(&ctx),
                first.map(|i| want[i]),
                first.map(|i| got[i]),
            );
            assert!(
                want.iter().any(|&b| b != want[0]),
                "a flat slice tests nothing"
            );
        }
    }
}

/// The bare shader validates with naga like every shader of the crate.
#[test]
fn the_hand_written_shader_validates() {
    let module = naga::front::wgsl::parse_str(bare_sgi::SOURCE)
        .unwrap_or_else(|e| panic!("{}", e.emit_to_string(bare_sgi::SOURCE)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::empty(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("{}", e.emit_to_string(bare_sgi::SOURCE)));
}
