// PixelTransfer draw: `src * scale + bias` per channel, a multiply and an add
// (`Rules::transfer_value`; whether the driver fuses them is probed). Used by draws
// and CopyPixels without a PixelMap.

@group(0) @binding(1) var<uniform> params: DrawParams;

@fragment
fn fs_main(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let c = textureLoad(src, vec2<i32>(pos.xy), 0);
    return c * params.scale + params.bias;
}
