// One layer of a 3D texture drawn 1:1 into a 2D target of its width and height: how
// a volume is read back (on OpenGL, wgpu's copies out of a 3D texture take slice 0
// whatever their z). Compiled after common.wgsl (its full-screen triangle); each
// fragment loads its texel of layer `layer.x`, whose byte c reads as c / 255 and is
// stored back as c by the Rgba8Unorm target.

@group(0) @binding(2) var volume: texture_3d<f32>;
@group(0) @binding(3) var<uniform> layer: vec4<u32>;

@fragment
fn fs_layer(@builtin(position) p: vec4<f32>) -> @location(0) vec4<f32> {
    return textureLoad(volume, vec3<i32>(i32(p.x), i32(p.y), i32(layer.x)), 0);
}
