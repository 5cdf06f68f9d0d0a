// The point module's own functions (`Noise::wgsl`, src/point.rs): the generated
// module is its tables, the byte arithmetic, `noise_code` (the fused instructions over
// the three codes), then the regions below, with FRAC_BITS filled in.

// TABLES
// Byte i & 3 of a table's word w (the first lowest).
fn word_byte(w: u32, i: u32) -> u32 {
    return (w >> ((i & 3u) * 8u)) & 255u;
}
// END TABLES

// POINT
// floor(x 2^FRAC_BITS) as an i32 (modulo 2^32), exactly, from the bits of x: no
// float arithmetic, so no flush of subnormals and no rounding touches it. A
// non-finite x gives 0. (`floor_code` in src/point.rs is its twin.)
fn floor_code(x: f32) -> i32 {
    let bits = bitcast<u32>(x);
    let e = (bits >> 23u) & 255u;
    if e == 255u {
        return 0;
    }
    var q = 0u;
    var inexact = (bits & 8388607u) != 0u;
    if e != 0u {
        let m = (bits & 8388607u) | 8388608u;
        let sh = i32(e) - 150 + FRAC_BITS;
        if sh >= 0 {
            q = select(m << u32(sh), 0u, sh >= 32);
            inexact = false;
        } else {
            let r = u32(-sh);
            q = select(m >> r, 0u, r >= 32u);
            inexact = r >= 32u || (m & ((1u << (r & 31u)) - 1u)) != 0u;
        }
    }
    if (bits >> 31u) == 1u {
        q = 0u - (q + select(0u, 1u, inexact));
    }
    return bitcast<i32>(q);
}

// The byte at the point p over 255: noise_code(floor(p 2^FRAC_BITS)) times the f32
// nearest 1/255 (a product, which WGSL rounds correctly: the same f32 everywhere).
fn noise(p: vec3<f32>) -> f32 {
    let c = vec3<i32>(floor_code(p.x), floor_code(p.y), floor_code(p.z));
    return f32(noise_code(c)) * 0.003921568859368563;
}
// END POINT
