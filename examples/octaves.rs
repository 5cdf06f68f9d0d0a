//! How the 8-bit octave sums converge: for fBm and turbulence at beta 1 and 2, and 1
//! to 8 octaves, the SGI program's sum (run fused on the CPU: the multipass bytes) at
//! a 256x256 slice, b_f = 4, r = 0.3:
//!
//! - `rms_own`: its error against the f64 model of the same octaves;
//! - `rms_limit`: its error against the f64 model of all 8 octaves, the sum it
//!   approaches; the octave count where this stops falling is where the 8-bit sum
//!   stops improving;
//! - the passes before and after pruning (octaves under half an LSB go).
//!
//! ```text
//! cargo run --release --example octaves
//! ```
//!
//! Prints a Markdown table, then one JSON line per row.

use mpnoise::lattice::{Octaves, Sum};
use mpnoise::machine::FusedMachine;
use mpnoise::reference::PaperModel;
use mpnoise::rules::Rules;
use mpnoise::Noise;
use serde_json::json;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (size, r) = (256u32, 0.3);
    let rules = Rules::default();
    let mut machine = FusedMachine::with_rules(rules);
    let base = Noise::sgi();
    let format = mpnoise::FixedPoint::default();
    let model = PaperModel::new(
        format,
        mpnoise::lattice::LatticeTables::default(),
        mpnoise::lattice::WeightScale::Fracshift,
    );
    let r_code = format.encode_wrapping(r)?;
    let mut lines = Vec::new();
    println!("| sum | beta | octaves | passes | pruned | RMS vs own model (LSB) | RMS vs 8-octave model (LSB) |");
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    for sum in [Sum::Fbm, Sum::Turbulence] {
        for beta in [1.0, 2.0] {
            let limit = Octaves {
                count: Octaves::MAX,
                beta,
                sum,
            };
            for k in 1..=Octaves::MAX {
                let noise = base.clone().octaves(k).beta(beta).sum(sum);
                let out = noise.render_on(&mut machine, Some(&rules), size, size, r)?;
                let expected: Vec<f64> = (0..size * size)
                    .map(|i| {
                        let codes = [(i % size) as u8, (i / size) as u8, r_code];
                        model.eval_octaves(codes, &limit)
                    })
                    .collect();
                let to_limit = mpnoise::accuracy::LsbError::measure(&out.slice.grey, &expected)?;
                println!(
                    "| {} | {beta} | {k} | {} | {} | {:.3} | {:.3} |",
                    sum.name(),
                    out.before.passes,
                    out.after.passes,
                    out.error.rms,
                    to_limit.rms
                );
                lines.push(json!({
                    "sum": sum.name(),
                    "beta": beta,
                    "octaves": k,
                    "passes_before": out.before.passes,
                    "passes": out.after.passes,
                    "rms_own": out.error.rms,
                    "max_own": out.error.max,
                    "rms_limit": to_limit.rms,
                }));
            }
        }
    }
    for l in lines {
        println!("{l}");
    }
    Ok(())
}
