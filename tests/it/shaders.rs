//! Every WGSL file in shaders/ parses and validates with naga, without a GPU.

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
    let dir = crate::common::source_dir().join("shaders");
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
        } else if name == "point.wgsl" {
            // The point module's regions (tables, point functions), filled in.
            assert!(text.contains("// TABLES\n") && text.contains("// POINT\n"));
            validate(name, &mpnoise::Noise::sgi().wgsl().unwrap());
        } else {
            // An op file is compiled after the shared vertex stage, as the crate does.
            validate(name, &mpnoise::gpu::shaders::module_source(&text));
        }
    }
    // Every op file on disk is one the crate compiles, and the other way round.
    let mut known: Vec<String> = mpnoise::gpu::shaders::OPS
        .iter()
        .map(|(n, _)| n.to_string())
        .chain(["common.wgsl".to_string(), "point.wgsl".to_string()])
        .collect();
    known.sort();
    assert_eq!(files, known);
}

/// A naga type as WGSL spells it (the few kinds the uniforms use).
fn wgsl_type(module: &naga::Module, ty: naga::Handle<naga::Type>) -> String {
    use naga::{ArraySize, ScalarKind, TypeInner, VectorSize};
    let scalar = |s: naga::Scalar| match (s.kind, s.width) {
        (ScalarKind::Float, 4) => "f32".to_string(),
        (ScalarKind::Uint, 4) => "u32".to_string(),
        (ScalarKind::Sint, 4) => "i32".to_string(),
        other => format!("{other:?}"),
    };
    let t = &module.types[ty];
    match &t.inner {
        TypeInner::Scalar(s) => scalar(*s),
        TypeInner::Vector { size, scalar: s } => {
            let n = match size {
                VectorSize::Bi => 2,
                VectorSize::Tri => 3,
                VectorSize::Quad => 4,
            };
            format!("vec{n}<{}>", scalar(*s))
        }
        TypeInner::Array {
            base,
            size: ArraySize::Constant(n),
            ..
        } => format!("array<{}, {n}>", wgsl_type(module, *base)),
        TypeInner::Struct { .. } => t.name.clone().unwrap_or_default(),
        other => format!("{other:?}"),
    }
}

/// Checks a Rust uniform struct against the WGSL struct of that name: every field's
/// name, type and offset, and the size.
fn check_struct(source: &str, name: &str, fields: &[(&str, &str, usize)], size: usize) {
    let module = naga::front::wgsl::parse_str(source).unwrap();
    let (members, span) = module
        .types
        .iter()
        .find_map(|(_, t)| match &t.inner {
            naga::TypeInner::Struct { members, span } if t.name.as_deref() == Some(name) => {
                Some((members.clone(), *span))
            }
            _ => None,
        })
        .unwrap_or_else(|| panic!("no struct {name} in the WGSL"));
    let wgsl: Vec<(String, String, usize)> = members
        .iter()
        .map(|m| {
            (
                m.name.clone().unwrap_or_default(),
                wgsl_type(&module, m.ty),
                m.offset as usize,
            )
        })
        .collect();
    let rust: Vec<(String, String, usize)> = fields
        .iter()
        .map(|&(n, t, o)| (n.to_string(), t.to_string(), o))
        .collect();
    assert_eq!(wgsl, rust, "{name}: fields (name, type, offset)");
    assert_eq!(span as usize, size, "{name}: size");
}

#[test]
fn draw_params_match_the_wgsl() {
    use mpnoise::gpu::shaders::DrawParams;
    use mpnoise::gpu::shaders::{self, LookupParams};
    let transfer = shaders::module_source(shaders::TRANSFER);
    check_struct(
        &transfer,
        "DrawParams",
        &DrawParams::fields(),
        std::mem::size_of::<DrawParams>(),
    );
    let lookup = shaders::module_source(shaders::LOOKUP);
    check_struct(
        &lookup,
        "LookupParams",
        &LookupParams::fields(),
        std::mem::size_of::<LookupParams>(),
    );
    // Entry i holds channel c's byte as c / 255, R to A.
    let map = mpnoise::pass::PixelMap::new(&[1; 256], &[2; 256], &[3; 256], &[255; 256]).unwrap();
    let p = LookupParams::new(DrawParams::new(mpnoise::pass::Transfer::IDENTITY), &map);
    let want = [1.0f64, 2.0, 3.0, 255.0].map(|b| (b / 255.0) as f32);
    assert!(p.entries.iter().all(|&e| e == want));
}

#[test]
fn combiner_params_match_the_wgsl() {
    use mpnoise::gpu::shaders::{self, CombinerParams};
    let source = shaders::module_source(shaders::COMBINER);
    check_struct(
        &source,
        "CombinerParams",
        &CombinerParams::fields(),
        std::mem::size_of::<CombinerParams>(),
    );
}

#[test]
fn float32_params_match_the_wgsl() {
    use mpnoise::float::Fused32Params;
    use mpnoise::gpu::shaders;
    check_struct(
        &shaders::module_source(shaders::FUSED32),
        "Fused32Params",
        &Fused32Params::fields(),
        std::mem::size_of::<Fused32Params>(),
    );
}

#[test]
fn generated_combiner_shaders_validate() {
    use mpnoise::programs::combiner::{self, CombinerOptions};
    let p = combiner::program(8, 8, &CombinerOptions::default()).unwrap();
    assert!(p.program.combiners().len() > 4);
    for c in p.program.combiners() {
        for tex1 in [false, true] {
            validate(
                "generated combiner",
                &mpnoise::gpu::shaders::combiner_source(c, tex1),
            );
        }
    }
}
