// PixelTransfer: a per-channel scale and bias of one texture, `src * scale + bias`.
// Keep in sync with `TransferParams` in src/gpu/transfer.rs and `fb::transfer`.

struct TransferParams {
    scale: vec4<f32>,
    bias: vec4<f32>,
}

@group(0) @binding(0) var src: texture_2d<f32>;
@group(0) @binding(1) var<uniform> params: TransferParams;

@fragment
fn fs_main(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let c = textureLoad(src, vec2<i32>(pos.xy), 0);
    return c * params.scale + params.bias;
}
