// The probes of `Rules::probe` (src/gpu/probe.rs). Neither entry point does any
// float arithmetic, so each measures one rule of the adapter alone:
// - `fs_read` reads an `Rgba8Unorm` texel (`src`) and writes the bits of the f32 the
//   shader saw into an `Rgba32Uint` target: the texel read rule;
// - `fs_store` reads chosen f32 bit patterns from an `Rgba32Uint` texture (`values`)
//   and outputs them to an `Rgba8Unorm` target: the store rule.

@group(0) @binding(1) var values: texture_2d<u32>;

@fragment
fn fs_read(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<u32> {
    return bitcast<vec4<u32>>(textureLoad(src, vec2<i32>(pos.xy), 0));
}

@fragment
fn fs_store(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    return bitcast<vec4<f32>>(textureLoad(values, vec2<i32>(pos.xy), 0));
}
