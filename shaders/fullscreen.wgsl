// One triangle that covers the whole target; every op's fragment stage runs once per
// texel. Prepended to each op's shader file by the crate (see src/gpu/shaders.rs).

@vertex
fn vs_main(@builtin(vertex_index) index: u32) -> @builtin(position) vec4<f32> {
    let uv = vec2<f32>(f32((index << 1u) & 2u), f32(index & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
}
