// The SGI program of section 4 written by hand, for the benches' calibration of the
// fused GPU machine (benches/common/bare_sgi.rs): nothing generated, no input textures, the
// arithmetic in integers. One fragment per texel of a slice, as `sgi::slice_inputs`
// lays it out: s = x mod 256, t = y mod 256, r a constant code, split at b_f = 4.
// Per axis the integer part is c >> 4 and the weight the fraction times fracshift
// (255 / 15 = 17); each of the eight corners sums its three components (saturating),
// randomizes the sum through nran, multiplies by the three weights or their
// complements in llvmpipe's blend arithmetic and adds into the noise, saturating.
// The output is n / 255, which every store rule stores as the byte n.

// sran, tran, rran and nran, 256 entries each, one byte per u32, four to a vector
// (a uniform buffer, which every adapter offers to a fragment shader).
@group(0) @binding(0) var<uniform> tables: array<vec4<u32>, 256>;

fn table(i: u32) -> u32 {
    return tables[i >> 2u][i & 3u];
}
// x: the r code.
@group(0) @binding(1) var<uniform> params: vec4<u32>;

@vertex
fn vs_main(@builtin(vertex_index) index: u32) -> @builtin(position) vec4<f32> {
    let uv = vec2<f32>(f32((index << 1u) & 2u), f32(index & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
}

// a * b / 255 as llvmpipe's blend unit rounds it.
fn mul255(a: u32, b: u32) -> u32 {
    let ab = a * b;
    return (ab + (ab >> 8u) + 128u) >> 8u;
}

@fragment
fn fs_main(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let p = vec2<u32>(pos.xy);
    let c = vec3<u32>(p.x & 255u, p.y & 255u, params.x);
    let i = c >> vec3<u32>(4u);
    let w = (c & vec3<u32>(15u)) * 17u;
    var noise = 0u;
    for (var k = 0u; k < 8u; k++) {
        let hi = vec3<u32>(k & 1u, (k >> 1u) & 1u, (k >> 2u) & 1u);
        let j = i + hi;
        let sum = min(table(j.x) + table(256u + j.y) + table(512u + j.z), 255u);
        let ws = select(255u - w.x, w.x, hi.x == 1u);
        let wt = select(255u - w.y, w.y, hi.y == 1u);
        let wr = select(255u - w.z, w.z, hi.z == 1u);
        let v = mul255(wr, mul255(wt, mul255(ws, table(768u + sum))));
        noise = min(noise + v, 255u);
    }
    let n = f32(noise) / 255.0;
    return vec4<f32>(n, n, n, n);
}
