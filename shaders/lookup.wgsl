// PixelMap draw: `src * scale + bias`, quantized to a byte index per channel
// (clamp, * 255, WGSL's round, which is half to even: `Rules::map_index`), then
// replaced by that channel's entry of the draw's table.
// The table follows the draw's parameters in its uniforms (`LookupParams` in
// src/gpu/shaders.rs): entry i is the four channels' bytes as `byte / 255`, correctly
// rounded f32 values that every store rule stores as the bytes, so the result does not
// depend on how the adapter reads a texture.

struct LookupParams {
    draw: DrawParams,
    entries: array<vec4<f32>, 256>,
}

@group(0) @binding(1) var<uniform> params: LookupParams;

fn index(v: f32) -> u32 {
    return u32(round(clamp(v, 0.0, 1.0) * 255.0));
}

@fragment
fn fs_main(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let v = textureLoad(src, vec2<i32>(pos.xy), 0) * params.draw.scale + params.draw.bias;
    return vec4<f32>(
        params.entries[index(v.x)].x,
        params.entries[index(v.y)].y,
        params.entries[index(v.z)].z,
        params.entries[index(v.w)].w,
    );
}

// The probe of the map index (`Rules::probe`, src/gpu/probe.rs): chosen f32 bit
// patterns read from an `Rgba32Uint` texture, and the `index` of each written into an
// `Rgba32Uint` target, so that the probe measures the very rounding the lookups use.
@group(0) @binding(2) var index_values: texture_2d<u32>;

@fragment
fn fs_index(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<u32> {
    let v = bitcast<vec4<f32>>(textureLoad(index_values, vec2<i32>(pos.xy), 0));
    return vec4<u32>(index(v.x), index(v.y), index(v.z), index(v.w));
}
