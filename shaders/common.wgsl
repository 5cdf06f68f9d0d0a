// What every op shares, prepended to each op's file by the crate (src/gpu/shaders.rs):
// one triangle that covers the whole target, so the fragment stage runs once per
// texel, the source texture and the draw's parameters.
// `DrawParams` is defined once, in src/gpu/shaders.rs; a test compares this struct
// with it field by field (name, type, offset).

struct DrawParams {
    // PixelTransfer: per-channel `x * scale + bias`.
    scale: vec4<f32>,
    bias: vec4<f32>,
}

@group(0) @binding(0) var src: texture_2d<f32>;

@vertex
fn vs_main(@builtin(vertex_index) index: u32) -> @builtin(position) vec4<f32> {
    let uv = vec2<f32>(f32((index << 1u) & 2u), f32(index & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
}
