//! Every WGSL file in shaders/ parses and validates with naga, without a GPU.

use std::path::PathBuf;

fn validate(name: &str, source: &str) {
    let module = naga::front::wgsl::parse_str(source)
        .unwrap_or_else(|e| panic!("{name}: parse error:\n{}", e.emit_to_string(source)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::empty(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("{name}: validation error:\n{}", e.emit_to_string(source)));
}

#[test]
fn every_shader_file_validates() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.ends_with(".wgsl"))
        .collect();
    files.sort();
    assert!(files.len() >= 2, "{files:?}");
    for name in &files {
        let text = std::fs::read_to_string(dir.join(name)).unwrap();
        if name == "common.wgsl" {
            validate(name, &text);
        } else {
            // An op file is compiled after the shared vertex stage, as the crate does.
            validate(name, &mpnoise::gpu::shaders::module_source(&text));
        }
    }
    // Every op file on disk is one the crate compiles, and the other way round.
    let mut known: Vec<String> = mpnoise::gpu::shaders::OPS
        .iter()
        .map(|(n, _)| n.to_string())
        .chain(["common.wgsl".to_string()])
        .collect();
    known.sort();
    assert_eq!(files, known);
    for (name, src) in mpnoise::gpu::shaders::OPS {
        assert_eq!(
            *src,
            std::fs::read_to_string(dir.join(name)).unwrap(),
            "{name}"
        );
    }
}
