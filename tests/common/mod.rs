//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// `tests/data/<name>`.
pub fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// Rayshade's tables parsed from `tests/data/tables.txt`: (hashTable, RTable).
pub fn rayshade_tables() -> (Vec<u16>, Vec<f64>) {
    let text = std::fs::read_to_string(data("tables.txt")).expect("tests/data/tables.txt");
    let mut hash = Vec::new();
    let mut r = Vec::new();
    let mut section = "";
    for line in text.lines() {
        if line.starts_with("# hashTable") {
            section = "hash";
        } else if line.starts_with("# RTable") {
            section = "r";
        } else if line.starts_with('#') || line.trim().is_empty() {
            continue;
        } else if section == "hash" {
            hash.extend(line.split_whitespace().map(|v| v.parse::<u16>().unwrap()));
        } else if section == "r" {
            r.push(line.trim().parse::<f64>().unwrap());
        }
    }
    (hash, r)
}

/// A headless GPU context, or `None` (with a notice) when no adapter exists. With
/// `MPNOISE_REQUIRE_GPU=1` a missing adapter is a test failure instead.
pub fn gpu() -> Option<mpnoise::gpu::Context> {
    match mpnoise::gpu::Context::new_headless() {
        Ok(ctx) => Some(ctx),
        Err(e) => {
            if std::env::var("MPNOISE_REQUIRE_GPU").as_deref() == Ok("1") {
                panic!("MPNOISE_REQUIRE_GPU=1 but no GPU context: {e}");
            }
            eprintln!("skipping GPU test: {e}");
            None
        }
    }
}

/// RGBA bytes of a `width` x `height` image in which every channel runs through all
/// 256 values, the channels offset from each other so a channel mix-up shows.
pub fn all_bytes(width: u32, height: u32) -> Vec<u8> {
    (0..width * height)
        .flat_map(|i| [0u32, 85, 170, 37].map(|o| ((i + o) % 256) as u8))
        .collect()
}
