//! Probes the 8-bit rules of every adapter there is and prints one JSON line each.
//!
//! ```text
//! GALLIUM_DRIVER=softpipe cargo run --release --example rules
//! ```
//!
//! `MPNOISE_ADAPTER=<part of a name>` limits it to the adapters that match.

use mpnoise::gpu::Context;

fn main() -> Result<(), mpnoise::Error> {
    let contexts = Context::all_headless()?;
    if contexts.is_empty() {
        return Err(mpnoise::Error::NoAdapter("no adapter to probe".into()));
    }
    for ctx in &contexts {
        let probe = ctx.probe()?;
        eprintln!("{}", probe.summary());
        for part in &probe.parts {
            eprintln!(
                "  {:<17} {:>7} values, matched {:?}",
                part.name, part.cases, part.matched
            );
        }
    }
    Ok(())
}
