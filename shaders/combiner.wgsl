// Register-combiner draw (`Combiner::eval` in src/pass/combiner.rs): texture 0 is
// `src`, texture 1 `tex1`; the general stages and the final combiner are generated
// into the fragment stage below, their constants read from the draw's uniforms
// (`CombinerParams` in src/gpu/shaders.rs), all in i32 arithmetic on the 9-bit grid,
// so every adapter computes the same integers:
// - a texel byte u is n = round(255 x) = u, exactly, whatever the read rule;
// - products round to nearest (2ab + 255) floor/ 510, never a tie;
// - bias and scale work in half-LSB units, the extra bit dropped toward -inf;
// - outputs clamp to [-255, 255], the final combiner's to [0, 255], written as n / 255.

// The constants of the final combiner and of each general stage (stage s at 2 s and
// 2 s + 1); everything else about the setup is in the generated fragment stage.
struct CombinerParams {
    constants: array<vec4<i32>, 2>,
    stage_constants: array<vec4<i32>, 16>,
}

@group(0) @binding(1) var<uniform> params: CombinerParams;
@group(0) @binding(2) var tex1: texture_2d<f32>;

// MATH
// The arithmetic below is also what fused shaders of combiner setups use.
// floor(a / b) for b in {2, 4, 510} and a >= -1024 b, which every caller keeps to:
// shifted to a non-negative dividend, where `/` truncates and floors alike. (No `%` of
// a negative, undefined in GLSL 3.30, and no `select` on integer vectors, whose GLSL
// 3.30 output does not compile.)
fn floor_div(a: vec4<i32>, b: i32) -> vec4<i32> {
    return (a + vec4<i32>(1024 * b)) / b - vec4<i32>(1024);
}

// The input mappings, products, portion outputs and the packed mappings and scales
// are written into the generated code from their Rust twins (`map_input_wgsl`,
// `product_wgsl`, `output_wgsl`, `packed_map_wgsl`, `packed_scale_wgsl` in
// src/pass/combiner.rs, each beside the function the soft machine runs); no shader
// depends on the order of a Rust enum.

// Packed 16.8 luminance (section 6.1; `packed_product` in src/pass/combiner.rs): one
// u32 scalar a register, 1 = 65280, saturating at 2^24 - 1.
fn pack(v: vec4<i32>) -> u32 {
    return u32(v.x) << 16u | u32(v.y) << 8u | u32(v.z);
}

// floor((a b + 32640) / 65280) for a, b < 2^24, saturated, in 32-bit words: the
// 48-bit product from 12-bit limbs as hi 2^32 + lo, then with 2^32 = 65280 * 65793 +
// 256, the quotient hi 65793 + floor(lo / 65280) + floor((256 hi + lo % 65280) / 65280).
fn packed_product(a: u32, b: u32) -> u32 {
    let a0 = a & 4095u;
    let a1 = a >> 12u;
    let b0 = b & 4095u;
    let b1 = b >> 12u;
    let mid = a0 * b1 + a1 * b0;
    let top = a1 * b1;
    var lo = a0 * b0 + 32640u;
    var hi = (mid >> 20u) + (top >> 8u);
    let m = (mid & 1048575u) << 12u;
    lo = lo + m;
    hi = hi + select(0u, 1u, lo < m);
    let t = (top & 255u) << 24u;
    lo = lo + t;
    hi = hi + select(0u, 1u, lo < t);
    if hi >= 256u {
        return 16777215u;
    }
    let q = hi * 65793u + lo / 65280u + (hi * 256u + lo % 65280u) / 65280u;
    return min(q, 16777215u);
}

// END MATH


fn byte(c: vec4<f32>) -> vec4<i32> {
    return vec4<i32>(round(c * 255.0));
}

// The fragment stage is generated per setup (`combiner_source` in src/gpu/shaders.rs):
// straight-line code from the one walk over a setup (src/pass/combiner/walk.rs), r3
// texture 0 and r4 texture 1, every later value a `let` (v0, v1, ... in the walk's
// order), every input, mapping and output fixed; only the constants come from the
// uniforms.
// The template's body below (the identity) is what `// BODY` marks for replacement.
@fragment
fn fs_main(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let p = vec2<i32>(pos.xy);
    // BODY
    return textureLoad(src, p, 0);
    // END BODY
}
