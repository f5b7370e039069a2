// powder render: particles as camera-facing quads (one instance each, a 4-vertex strip),
// shaded in the fragment shader. Three fragment entry points share one vertex stage:
//
// - fs_sphere: an impostor sphere (opaque; writes the depth of the sphere's surface, so
//   intersecting spheres occlude each other correctly). Lambert shading from a fixed light in
//   view space, or flat colour when `u.shading.x` is 0. The shade only scales the colour, so
//   every pixel of a particle has the hue of its colormap colour.
// - fs_disc: a flat, hard-edged disc with the instance's alpha (boundary particles).
// - fs_splat: a soft disc whose alpha falls smoothly to 0 at the rim (the translucent powder
//   cloud). Translucent passes test depth but do not write it; the CPU sorts them back to
//   front.
//
// Colours arrive as 8-bit sRGB (Unorm8x4) and are written to an Rgba8Unorm target unchanged,
// so a flat-shaded particle has exactly its colormap colour in the image.

struct Uniforms {
    view: mat4x4<f32>,
    proj: mat4x4<f32>,
    // xyz: direction towards the light in view space (unit); w: ambient fraction.
    light: vec4<f32>,
    // x: 1 for Lambert shading, 0 for flat colour.
    shading: vec4<f32>,
};

@group(0) @binding(0) var<uniform> u: Uniforms;

struct Instance {
    @location(0) center: vec3<f32>,
    @location(1) radius: f32,
    @location(2) color: vec4<f32>,
};

struct Varyings {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
    @location(1) @interpolate(flat) center_view: vec3<f32>,
    @location(2) @interpolate(flat) radius: f32,
    @location(3) @interpolate(flat) color: vec4<f32>,
};

@vertex
fn vs_main(@builtin(vertex_index) vi: u32, inst: Instance) -> Varyings {
    // Triangle strip corners: (-1,-1), (1,-1), (-1,1), (1,1).
    let corner = vec2<f32>(f32(vi & 1u) * 2.0 - 1.0, f32((vi >> 1u) & 1u) * 2.0 - 1.0);
    let c = (u.view * vec4<f32>(inst.center, 1.0)).xyz;
    let p = c + vec3<f32>(corner * inst.radius, 0.0);
    var out: Varyings;
    out.clip = u.proj * vec4<f32>(p, 1.0);
    out.uv = corner;
    out.center_view = c;
    out.radius = inst.radius;
    out.color = inst.color;
    return out;
}

struct SphereOut {
    @location(0) color: vec4<f32>,
    @builtin(frag_depth) depth: f32,
};

@fragment
fn fs_sphere(v: Varyings) -> SphereOut {
    let r2 = dot(v.uv, v.uv);
    if (r2 > 1.0) {
        discard;
    }
    // View space looks down -z, so the visible half of the sphere has normal z > 0.
    let n = vec3<f32>(v.uv, sqrt(1.0 - r2));
    let surface = v.center_view + n * v.radius;
    let clip = u.proj * vec4<f32>(surface, 1.0);
    let lambert = u.light.w + (1.0 - u.light.w) * max(dot(n, u.light.xyz), 0.0);
    let shade = mix(1.0, lambert, u.shading.x);
    var out: SphereOut;
    out.color = vec4<f32>(v.color.rgb * shade, 1.0);
    out.depth = clip.z / clip.w;
    return out;
}

@fragment
fn fs_disc(v: Varyings) -> @location(0) vec4<f32> {
    if (dot(v.uv, v.uv) > 1.0) {
        discard;
    }
    return v.color;
}

@fragment
fn fs_splat(v: Varyings) -> @location(0) vec4<f32> {
    let r2 = dot(v.uv, v.uv);
    if (r2 > 1.0) {
        discard;
    }
    let falloff = (1.0 - r2) * (1.0 - r2);
    return vec4<f32>(v.color.rgb, v.color.a * falloff);
}
