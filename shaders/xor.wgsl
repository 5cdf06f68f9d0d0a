// Exclusive-or draw (section 6.3's wished-for logic blend, `Blend::Xor`): WebGPU has
// no logic operations, so the shader reads the framebuffer's bytes as they were
// (`dst`, binding 2: the machine draws into another texture, ping-pong) and writes
// the blend of the bytes `s` and `d` exactly, as n / 255, which every store rule
// stores as n. Only plain draws (no transfer, no PixelMap) blend this way; `params`
// is declared for the layout the transfer draws share and is not read.
// The blend is generated from the rule's one statement (`xor_source` in
// src/gpu/shaders.rs, from `blend_bytes_wgsl` in src/rules/mod.rs); the template's
// blend below (a replace) is what `// BLEND` marks for replacement.

@group(0) @binding(1) var<uniform> params: DrawParams;
@group(0) @binding(2) var dst: texture_2d<f32>;

@fragment
fn fs_main(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let p = vec2<i32>(pos.xy);
    let s = vec4<u32>(round(textureLoad(src, p, 0) * 255.0));
    let d = vec4<u32>(round(textureLoad(dst, p, 0) * 255.0));
    // BLEND
    let v = s;
    // END BLEND
    return vec4<f32>(v) / 255.0;
}
