// PixelTransfer draw: `src * scale + bias` per channel, a multiply and an add each
// rounded to f32 (`fb::transfer`). Used by draws and CopyPixels without a PixelMap.

@fragment
fn fs_main(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let c = textureLoad(src, vec2<i32>(pos.xy), 0);
    return c * params.scale + params.bias;
}
