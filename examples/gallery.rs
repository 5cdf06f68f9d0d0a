//! Renders the README's picture: one 256x256 slice of every reference method and of
//! the SGI program, side by side, into `docs/slices.png` (or the path given as the
//! first argument).

use mpnoise::slice::{self, Method, SliceSpec};
use mpnoise::FixedPoint;
use std::path::PathBuf;

/// The picture's methods: the references and the SGI program.
const SHOWN: [Method; 5] = [
    Method::Rayshade,
    Method::ValueCubic,
    Method::ValueLinear,
    Method::Model,
    Method::Sgi,
];

const SIDE: u32 = 256;
const GAP: u32 = 8;

fn main() -> Result<(), mpnoise::Error> {
    let out = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("docs/slices.png"));
    let n = SHOWN.len() as u32;
    let width = n * SIDE + (n - 1) * GAP;
    let mut canvas = vec![255u8; (width * SIDE) as usize];
    for (i, m) in SHOWN.into_iter().enumerate() {
        let s = slice::render(&SliceSpec {
            method: m,
            width: SIDE,
            height: SIDE,
            r: 0.5,
            format: FixedPoint::new(4)?,
        })?;
        let x0 = i as u32 * (SIDE + GAP);
        for y in 0..SIDE {
            let row = (y * SIDE) as usize;
            let dst = (y * width + x0) as usize;
            canvas[dst..dst + SIDE as usize].copy_from_slice(&s.grey[row..row + SIDE as usize]);
        }
    }
    mpnoise::io::write_png(&out, width, SIDE, &canvas)?;
    println!("{}", out.display());
    Ok(())
}
