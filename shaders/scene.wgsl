// The scene of Figure 13 (src/scene.rs), compiled after common.wgsl as every op is.
//
// vs_atlas / fs_atlas rasterize a mesh's solid texture coordinates, as vertex colours,
// into the atlas: each triangle is drawn at its chart (positions in atlas texels) and
// its colour, the 8-bit codes of s, t, r over 255 (extended affinely to the chart's
// margin), is interpolated and stored by the Rgba8Unorm target.
//
// vs_mesh / fs_mesh render the mesh in perspective, textured with the atlas (`src`)
// at the chart position of each fragment, nearest texel.

struct Scene {
    // The camera's projection times view.
    view_projection: mat4x4<f32>,
    // The atlas's width and height in texels (z, w unused).
    atlas: vec4<f32>,
}

@group(0) @binding(1) var<uniform> scene: Scene;

struct AtlasVertex {
    @builtin(position) position: vec4<f32>,
    @location(0) colour: vec3<f32>,
}

@vertex
fn vs_atlas(@location(0) texel: vec2<f32>, @location(1) colour: vec3<f32>) -> AtlasVertex {
    let ndc = vec2<f32>(texel.x / scene.atlas.x * 2.0 - 1.0, 1.0 - texel.y / scene.atlas.y * 2.0);
    return AtlasVertex(vec4<f32>(ndc, 0.0, 1.0), colour);
}

@fragment
fn fs_atlas(v: AtlasVertex) -> @location(0) vec4<f32> {
    return vec4<f32>(v.colour, 1.0);
}

struct MeshVertex {
    @builtin(position) position: vec4<f32>,
    @location(0) texel: vec2<f32>,
}

@vertex
fn vs_mesh(@location(0) position: vec3<f32>, @location(1) texel: vec2<f32>) -> MeshVertex {
    return MeshVertex(scene.view_projection * vec4<f32>(position, 1.0), texel);
}

@fragment
fn fs_mesh(v: MeshVertex) -> @location(0) vec4<f32> {
    let size = vec2<i32>(scene.atlas.xy);
    let p = clamp(vec2<i32>(floor(v.texel)), vec2<i32>(0), size - 1);
    return vec4<f32>(textureLoad(src, p, 0).rgb, 1.0);
}
