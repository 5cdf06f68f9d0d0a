// A whole program per texel (`FusedGpu` in src/gpu/fused.rs, from the `Plan` of
// src/pass/fuse.rs): every value is a byte held in a u32, every op is integer
// arithmetic on bytes or a lookup in a table the crate filled from the program and
// its rules, so no float rounding of the adapter touches the result.
// - `src` (binding 0, from common.wgsl) is the program's first input, the others
//   follow from binding 2; a texel byte c reads as c / 255 under every read rule, so
//   round(255 x) is c again;
// - `tables` (binding 1, a texture or a storage buffer) holds one 256-entry table per row: the lookups, then the
//   values computed once per run, then 256 rows per two-byte table (row s, column d);
// - the outputs are written as exactly n / 255, which every store rule stores as n.
// The generated parts replace what `// DECLARATIONS` and `// BODY` mark; the
// template's own (one output, the first input) is the identity.

// Where the adapter has storage buffers the crate reads the same bytes from one
// instead, `array<u32>` with four entries a word (a texture fetch costs more).
// TABLES
@group(0) @binding(1) var tables: texture_2d<u32>;

fn lut(row: u32, x: u32) -> u32 {
    return textureLoad(tables, vec2<u32>(x, row), 0).x;
}
// END TABLES

fn byte(c: f32) -> u32 {
    return u32(round(c * 255.0));
}

fn to_unit(n: u32) -> f32 {
    return f32(n) / 255.0;
}

// The blend unit's byte arithmetic (add_sat, sub_sat and the rules' mul255) is
// written beside its Rust in src/rules/mod.rs and generated into the declarations.

// DECLARATIONS
struct Out {
    @location(0) o0: vec4<f32>,
}
// END DECLARATIONS

@fragment
fn fs_main(@builtin(position) pos: vec4<f32>) -> Out {
    let p = vec2<i32>(pos.xy);
    // BODY
    let t = textureLoad(src, p, 0);
    return Out(vec4<f32>(to_unit(byte(t.x)), to_unit(byte(t.y)), to_unit(byte(t.z)), to_unit(byte(t.w))));
    // END BODY
}
