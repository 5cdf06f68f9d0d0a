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
