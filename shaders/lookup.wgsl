// PixelMap draw: `src * scale + bias`, quantized to a byte index per channel exactly
// as the framebuffer stores a value (clamp, * 255, round half to even:
// `fb::lookup_index`), then replaced by that channel's entry in row `map_row` of the
// 256-wide table texture.

@group(0) @binding(2) var maps: texture_2d<f32>;

fn entry(v: f32, channel: u32) -> f32 {
    let index = i32(round(clamp(v, 0.0, 1.0) * 255.0));
    return textureLoad(maps, vec2<i32>(index, i32(params.map_row)), 0)[channel];
}

@fragment
fn fs_main(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let v = textureLoad(src, vec2<i32>(pos.xy), 0) * params.scale + params.bias;
    return vec4<f32>(entry(v.x, 0u), entry(v.y, 1u), entry(v.z, 2u), entry(v.w, 3u));
}
