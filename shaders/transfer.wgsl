// PixelTransfer draw: one texture, per-channel `src * scale + bias`.
// Used by draws and CopyPixels without a PixelMap.
// Keep `DrawParams` in sync with `DrawParams` in src/gpu/machine.rs and with
// `fb::transfer` (a multiply, then an add, each rounded to f32).

struct DrawParams {
    scale: vec4<f32>,
    bias: vec4<f32>,
    map_row: u32,
}

@group(0) @binding(0) var src: texture_2d<f32>;
@group(0) @binding(1) var<uniform> params: DrawParams;

@fragment
fn fs_main(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let c = textureLoad(src, vec2<i32>(pos.xy), 0);
    return c * params.scale + params.bias;
}
