// Fused32: the SGI, general and combiner programs' algorithm per texel in f32, with no 8-bit
// quantization (`Fused32` in src/float.rs, whose CPU twin `Fused32::eval_codes` does
// the same arithmetic): the lattice indices from the codes by integer shifts, the
// random value nran[sran[i] + tran[j] + rran[k]] / 255 (or the exclusive-or of the
// full-range components), the weights from a table of
// the high corner's weight per code, eight corners summed.
// `Fused32Params` is defined once, in src/float.rs; a test compares this struct with
// it field by field (name, type, offset).

struct Fused32Params {
    // The high corner's weight (linear or SCURVE) per coordinate code, four a vector.
    weights: array<vec4<f32>, 64>,
    // sran, tran, rran (256 entries each, in that order), four a vector.
    ran: array<vec4<u32>, 192>,
    // nran, four a vector.
    nran: array<vec4<u32>, 64>,
    // x: b_f; y: 1 where the codes are R, G, B of the first input (the general
    // program's), 0 where they are the R of three inputs (the SGI program's); z: 1 for
    // the exclusive-or hash (the components `ran` holds are then its).
    info: vec4<u32>,
}

@group(0) @binding(1) var<uniform> params: Fused32Params;
@group(0) @binding(2) var in1: texture_2d<f32>;
@group(0) @binding(3) var in2: texture_2d<f32>;
// The combiner program's corner value per lattice point (info.w == 1): entry
// (i << 2 b_i) | (j << b_i) | k at (n % 2048, n / 2048), R32Float.
@group(0) @binding(4) var corners: texture_2d<f32>;

fn code(v: f32) -> u32 {
    return u32(round(v * 255.0));
}

fn weight(c: u32) -> f32 {
    return params.weights[c >> 2u][c & 3u];
}

fn ran(axis: u32, i: u32) -> u32 {
    let e = axis * 256u + i;
    return params.ran[e >> 2u][e & 3u];
}

@fragment
fn fs_main(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let p = vec2<i32>(pos.xy);
    let t0 = textureLoad(src, p, 0);
    var c = vec3<u32>(code(t0.x), code(t0.y), code(t0.z));
    if params.info.y == 0u {
        c = vec3<u32>(code(t0.x), code(textureLoad(in1, p, 0).x), code(textureLoad(in2, p, 0).x));
    }
    let bf = params.info.x;
    var sum = 0.0;
    if params.info.w == 1u {
        // The combiner program: successors wrap at 2^b_i.
        let bi = 8u - bf;
        let wrap = (1u << bi) - 1u;
        for (var k = 0u; k < 8u; k++) {
            var n = 0u;
            var w = 1.0;
            for (var a = 0u; a < 3u; a++) {
                let hi = (k >> a) & 1u;
                n = (n << bi) | (((c[a] >> bf) + hi) & wrap);
                let u = weight(c[a]);
                w *= select(1.0 - u, u, hi == 1u);
            }
            sum += textureLoad(corners, vec2<u32>(n % 2048u, n / 2048u), 0).x * w;
        }
        return vec4<f32>(sum, 0.0, 0.0, 1.0);
    }
    for (var k = 0u; k < 8u; k++) {
        var index = 0u;
        var w = 1.0;
        for (var a = 0u; a < 3u; a++) {
            let hi = (k >> a) & 1u;
            let i = min((c[a] >> bf) + hi, 255u);
            let r = ran(a, i);
            // The sum saturates as the additive blend does (tables above 85).
            index = select(min(index + r, 255u), index ^ r, params.info.z == 1u);
            let u = weight(c[a]);
            w *= select(1.0 - u, u, hi == 1u);
        }
        let n = params.nran[index >> 2u][index & 3u];
        sum += f32(n) / 255.0 * w;
    }
    return vec4<f32>(sum, 0.0, 0.0, 1.0);
}
