// PixelMap draw: `src * scale + bias`, quantized to a byte index per channel
// (clamp, * 255, WGSL's round, which is half to even: `Rules::map_index`), then
// replaced by that channel's entry of the draw's table.
// The table follows the draw's parameters in its uniforms (`LookupParams` in
// src/gpu/shaders.rs): entry i's four channel bytes packed in one u32 (R in the low
// byte), four entries to a vec4. The entry is an exact byte whatever the adapter's
// read rule, and is stored exactly as byte / 255.

struct LookupParams {
    draw: DrawParams,
    entries: array<vec4<u32>, 64>,
}

@group(0) @binding(1) var<uniform> params: LookupParams;

fn entry(v: f32, channel: u32) -> f32 {
    let i = u32(round(clamp(v, 0.0, 1.0) * 255.0));
    let four = params.entries[i >> 2u];
    let k = i & 3u;
    let word = select(select(four.x, four.y, k == 1u), select(four.z, four.w, k == 3u), k >= 2u);
    return f32((word >> (8u * channel)) & 255u) / 255.0;
}

@fragment
fn fs_main(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let v = textureLoad(src, vec2<i32>(pos.xy), 0) * params.draw.scale + params.draw.bias;
    return vec4<f32>(entry(v.x, 0u), entry(v.y, 1u), entry(v.z, 2u), entry(v.w, 3u));
}
