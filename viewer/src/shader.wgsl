// One shader for every shape: Java3D's lighting model (emissive + ambient + Σ diffuse and specular) evaluated per
// vertex (GOURAUD), per face (FLAT) or per pixel (PHONG, our extension).

struct Light {
    // xyz: direction the light travels (directional, w = 0) or position (point and spot, w = 1).
    position: vec4<f32>,
    color: vec4<f32>,
    // constant, linear, quadratic attenuation.
    attenuation: vec4<f32>,
    // Spot lights: xyz axis, w cos(spread angle) (−2 for no cone).
    spot: vec4<f32>,
    // x: concentration.
    spot_extra: vec4<f32>,
};

struct Globals {
    view_proj: mat4x4<f32>,
    eye: vec4<f32>,
    // The eye's right and up axes in world coordinates (billboards span them).
    cam_right: vec4<f32>,
    cam_up: vec4<f32>,
    ambient: vec4<f32>,
    // x: number of lights; y: fog kind (0 none, 1 linear, 2 exponential).
    counts: vec4<u32>,
    // rgb fog colour.
    fog_color: vec4<f32>,
    // x: front or density, y: back.
    fog_params: vec4<f32>,
    // Eye-relative world to the shadow map's clip space; counts.z is the shadowing light's index + 1 (0: none).
    shadow_matrix: mat4x4<f32>,
    // x: depth bias, y: one texel of the map.
    shadow_params: vec4<f32>,
    // SCENE_LIGHTS is replaced by the renderer's constant when the shader is built (one definition).
    lights: array<Light, SCENE_LIGHTS>,
};

struct Object {
    // rgb: ambient reflectance (times the ambient light reaching the shape).
    ambient: vec4<f32>,
    // rgb: diffuse reflectance (or the unlit colour), a: 1 − transparency.
    diffuse: vec4<f32>,
    // rgb: specular, w: shininess.
    specular: vec4<f32>,
    emissive: vec4<f32>,
    // x: shade model (0 flat, 1 gouraud, 2 phong), y: lighting on, z: use vertex colours, w: lights that
    // influence this shape (bit mask).
    flags: vec4<u32>,
    // x: 1 for screen-door transparency, y: 1 when fogged, z: texture mode (0 none, 1 MODULATE, 2 REPLACE,
    // 3 DECAL, 4 BLEND).
    extra: vec4<u32>,
    // The BLEND mode's colour.
    blend_color: vec4<f32>,
    // Java3D's texture transform, applied to (s, t, 0, 1).
    tex_transform: mat4x4<f32>,
    // A point sprite's local-to-world and normal matrices (other shapes take theirs per instance).
    model: mat4x4<f32>,
    normal0: vec4<f32>,
    normal1: vec4<f32>,
    normal2: vec4<f32>,
    // x: sprite size, y: shape (0 box, 1 sphere, 2 billboard), z: the world scale of a billboard's side.
    sprite: vec4<f32>,
    // x: alpha-test value: fragments whose alpha is at or below it are discarded (0 = off).
    alpha_test: vec4<f32>,
};

// What a pipeline's shaders do, fixed when the renderer makes it (`PipelineKey::constants`), so that a rasteriser
// running this shader on the CPU never pays for a branch the draw does not take. The uniforms' flags say the same.
// The shade model: 0 flat, 1 Gouraud, 2 Phong (`object.flags.x`).
override SHADE_MODEL: u32 = 2u;
// Lighting on (`object.flags.y`).
override LIT: bool = true;
// A texture is applied (`object.extra.z` ≠ 0).
override TEXTURED: bool = false;
// Fragments may be discarded (an alpha test, screen-door transparency).
override DISCARDS: bool = false;
// The frame has a shadow map.
override SHADOWED: bool = false;
// A billboard sprite (its quad spans the eye's axes) rather than a box or a sphere (`object.sprite.y` = 2).
override BILLBOARD: bool = false;
// The frame's lights include a point or spot light (else every light is directional).
override POSITIONAL_LIGHTS: bool = true;
// Phong normals come from the object-space normal map (`normal_map`), turned by `object.normal0..2`.
override NORMAL_MAPPED: bool = false;

@group(0) @binding(0) var<uniform> globals: Globals;
@group(0) @binding(1) var shadow_map: texture_depth_2d;
@group(0) @binding(2) var shadow_sampler: sampler_comparison;
@group(1) @binding(0) var<uniform> object: Object;
@group(2) @binding(0) var tex: texture_2d<f32>;
@group(2) @binding(1) var tex_sampler: sampler;
@group(2) @binding(2) var normal_map: texture_2d<f32>;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
    @location(10) uv: vec2<f32>,
};

// Per instance: the local-to-world matrix and the normal matrix (shapes that share geometry and appearance are drawn
// in one instanced call).
struct InstanceIn {
    @location(3) m0: vec4<f32>,
    @location(4) m1: vec4<f32>,
    @location(5) m2: vec4<f32>,
    @location(6) m3: vec4<f32>,
    @location(7) n0: vec4<f32>,
    @location(8) n1: vec4<f32>,
    @location(9) n2: vec4<f32>,
};

// Thirteen interpolated floats, packed by the shade model (a rasteriser on the CPU sets up every one of them for
// every triangle, used or not).
struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    // Flat and Phong: the normal (xyz). Gouraud: the lit colour without the shadowing light's term.
    @location(1) shading: vec4<f32>,
    // Flat and Phong: the base colour. Gouraud: the shadowing light's term (rgb), shadowed per pixel.
    @location(2) color: vec4<f32>,
    @location(3) uv: vec2<f32>,
};

fn base_color(vertex_color: vec4<f32>) -> vec4<f32> {
    if (object.flags.z != 0u) {
        return vec4<f32>(vertex_color.rgb, vertex_color.a * object.diffuse.a);
    }
    return object.diffuse;
}

// How much of the sun reaches `world`: 3 × 3 percentage-closer filtering of the shadow map (1 outside it) — the
// mean of nine bilinear comparisons a texel apart, which weighs the 4 × 4 texels around the point by
// (1 − f, 1, 1, f) / 3 along each axis (f: the point's fraction between texel centres). Taken as four bilinear
// comparisons placed and weighted to give those weights: per axis one between the first two texels, weighing
// them 1 − f and 1, and one between the last two, weighing them 1 and f.
fn sunlit(world: vec3<f32>) -> f32 {
    let p = globals.shadow_matrix * vec4<f32>(world, 1.0);
    let uv = vec2<f32>(p.x * 0.5 + 0.5, 0.5 - p.y * 0.5);
    if (any(uv < vec2<f32>(0.0)) || any(uv > vec2<f32>(1.0)) || p.z < 0.0 || p.z > 1.0) {
        return 1.0;
    }
    let texel = globals.shadow_params.y;
    let depth = p.z - globals.shadow_params.x;
    // In texels, integers at texel centres.
    let st = uv / texel - 0.5;
    let i = floor(st);
    let f = st - i;
    let first = (i - 1.0 + 1.0 / (2.0 - f) + 0.5) * texel;
    let last = (i + 1.0 + f / (1.0 + f) + 0.5) * texel;
    let w_first = (2.0 - f) / 3.0;
    let w_last = (1.0 + f) / 3.0;
    return w_first.x * w_first.y * textureSampleCompareLevel(shadow_map, shadow_sampler, first, depth)
        + w_last.x * w_first.y * textureSampleCompareLevel(shadow_map, shadow_sampler, vec2<f32>(last.x, first.y), depth)
        + w_first.x * w_last.y * textureSampleCompareLevel(shadow_map, shadow_sampler, vec2<f32>(first.x, last.y), depth)
        + w_last.x * w_last.y * textureSampleCompareLevel(shadow_map, shadow_sampler, last, depth);
}

// The lit colour without the shadowing light's term, and that term unshadowed (GOURAUD adds it per pixel).
struct Lit {
    color: vec4<f32>,
    sun: vec3<f32>,
};

fn shade(world: vec3<f32>, n_in: vec3<f32>, base: vec4<f32>) -> vec4<f32> {
    let l = lighting(world, n_in, base);
    if (!SHADOWED || globals.counts.z == 0u) {
        return l.color;
    }
    return vec4<f32>(l.color.rgb + l.sun * sunlit(world), l.color.a);
}

fn lighting(world: vec3<f32>, n_in: vec3<f32>, base: vec4<f32>) -> Lit {
    var out: Lit;
    out.sun = vec3<f32>(0.0);
    if (!LIT) {
        out.color = base;
        return out;
    }
    let n = normalize(n_in);
    let v = normalize(globals.eye.xyz - world);
    var color = object.emissive.rgb + globals.ambient.rgb * object.ambient.rgb * select(vec3<f32>(1.0), base.rgb, object.flags.z != 0u);
    for (var i = 0u; i < globals.counts.x; i = i + 1u) {
        if ((object.flags.w & (1u << i)) == 0u) {
            continue;
        }
        let light = globals.lights[i];
        var l: vec3<f32>;
        var attenuation = 1.0;
        if (!POSITIONAL_LIGHTS || light.position.w == 0.0) {
            l = normalize(-light.position.xyz);
        } else {
            let d = light.position.xyz - world;
            let dist = length(d);
            l = d / max(dist, 1e-6);
            attenuation = 1.0 / max(light.attenuation.x + light.attenuation.y * dist + light.attenuation.z * dist * dist, 1e-6);
            if (light.spot.w > -1.5) {
                // Java3D's spot: nothing outside the cone, cos^concentration of the angle inside it.
                let c = dot(-l, normalize(light.spot.xyz));
                if (c < light.spot.w) {
                    attenuation = 0.0;
                } else {
                    attenuation = attenuation * pow(max(c, 0.0), light.spot_extra.x);
                }
            }
        }
        let ndl = max(dot(n, l), 0.0);
        var spec = 0.0;
        if (ndl > 0.0) {
            let h = normalize(l + v);
            spec = pow(max(dot(n, h), 0.0), object.specular.w);
        }
        let term = attenuation * light.color.rgb * (base.rgb * ndl + object.specular.rgb * spec);
        if (i + 1u == globals.counts.z) {
            out.sun = term;
        } else {
            color = color + term;
        }
    }
    out.color = vec4<f32>(color, base.a);
    return out;
}

@vertex
fn vs_main(in: VertexIn, inst: InstanceIn) -> VertexOut {
    let model = mat4x4<f32>(inst.m0, inst.m1, inst.m2, inst.m3);
    let normal_matrix = mat3x3<f32>(inst.n0.xyz, inst.n1.xyz, inst.n2.xyz);
    return vertex_out((model * vec4<f32>(in.position, 1.0)).xyz, normal_matrix * in.normal, in);
}

// A point sprite: the template vertex `in` (unit size, centred) placed at the instance's point. Boxes and spheres
// are scaled in the shape's local coordinates; a billboard spans the eye's right and up axes.
@vertex
fn vs_sprite(in: VertexIn, @location(11) point: vec3<f32>) -> VertexOut {
    return sprite_out(in, point, 1.0);
}

// A point sprite with a scale per point (its own instance stream): drawn at the sprite's size times the scale.
@vertex
fn vs_sprite_scaled(in: VertexIn, @location(11) point: vec3<f32>, @location(13) scale: f32) -> VertexOut {
    return sprite_out(in, point, scale);
}

// A point sprite with a colour per point (RGBA8 in its own instance stream): the point's colour replaces the
// template's white vertex colour.
@vertex
fn vs_sprite_colored(in: VertexIn, @location(11) point: vec3<f32>, @location(12) color: vec4<f32>) -> VertexOut {
    var v = in;
    v.color = color;
    return sprite_out(v, point, 1.0);
}

// A point sprite with a colour and a scale per point.
@vertex
fn vs_sprite_colored_scaled(
    in: VertexIn,
    @location(11) point: vec3<f32>,
    @location(12) color: vec4<f32>,
    @location(13) scale: f32,
) -> VertexOut {
    var v = in;
    v.color = color;
    return sprite_out(v, point, scale);
}

fn sprite_out(in: VertexIn, point: vec3<f32>, scale: f32) -> VertexOut {
    let size = object.sprite.x * scale;
    if (BILLBOARD) {
        let centre = (object.model * vec4<f32>(point, 1.0)).xyz;
        let side = size * object.sprite.z;
        let world = centre + side * (in.position.x * globals.cam_right.xyz + in.position.y * globals.cam_up.xyz);
        return vertex_out(world, cross(globals.cam_right.xyz, globals.cam_up.xyz), in);
    }
    let normal_matrix = mat3x3<f32>(object.normal0.xyz, object.normal1.xyz, object.normal2.xyz);
    let world = (object.model * vec4<f32>(point + size * in.position, 1.0)).xyz;
    return vertex_out(world, normal_matrix * in.normal, in);
}

// The rest of a vertex's work once its world position and normal are known: clip position, colour, texture
// coordinate and per-vertex lighting.
fn vertex_out(world: vec3<f32>, normal: vec3<f32>, in: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = globals.view_proj * vec4<f32>(world, 1.0);
    out.world = world;
    let base = base_color(in.color);
    if (TEXTURED || NORMAL_MAPPED) {
        out.uv = (object.tex_transform * vec4<f32>(in.uv, 0.0, 1.0)).xy;
    }
    if (SHADE_MODEL == 1u) {
        let l = lighting(world, normal, base);
        out.shading = l.color;
        out.color = vec4<f32>(l.sun, 0.0);
    } else {
        out.shading = vec4<f32>(normal, 0.0);
        out.color = base;
    }
    return out;
}

fn surface(in: VertexOut) -> vec4<f32> {
    if (SHADE_MODEL == 1u) {
        if (!SHADOWED || globals.counts.z == 0u) {
            return in.shading;
        }
        return vec4<f32>(in.shading.rgb + in.color.rgb * sunlit(in.world), in.shading.a);
    }
    if (SHADE_MODEL == 0u) {
        // One normal per face, from the screen-space derivatives of the position, turned towards the normal given.
        var n = normalize(cross(dpdx(in.world), dpdy(in.world)));
        if (dot(n, in.shading.xyz) < 0.0) {
            n = -n;
        }
        return shade(in.world, n, in.color);
    }
    if (NORMAL_MAPPED) {
        let t = textureSample(normal_map, tex_sampler, vec2<f32>(in.uv.x, 1.0 - in.uv.y)).xyz * 2.0 - 1.0;
        let normal_matrix = mat3x3<f32>(object.normal0.xyz, object.normal1.xyz, object.normal2.xyz);
        // A texel of no direction (grey 128, 128, 128) keeps the interpolated normal.
        let n = select(in.shading.xyz, normal_matrix * t, dot(t, t) > 1e-4);
        return shade(in.world, n, in.color);
    }
    return shade(in.world, in.shading.xyz, in.color);
}

// A 4×4 ordered-dither threshold for screen-door transparency.
fn dither(p: vec2<f32>) -> f32 {
    let m = array<f32, 16>(0.0, 8.0, 2.0, 10.0, 12.0, 4.0, 14.0, 6.0, 3.0, 11.0, 1.0, 9.0, 15.0, 7.0, 13.0, 5.0);
    let x = u32(p.x) % 4u;
    let y = u32(p.y) % 4u;
    return (m[y * 4u + x] + 0.5) / 16.0;
}

// Java3D's texture modes on the lit colour `c` (OpenGL's fixed-function table). Texture coordinate t grows upwards
// in the image, as in Java3D, while wgpu's v grows downwards.
fn textured(c: vec4<f32>, uv: vec2<f32>) -> vec4<f32> {
    if (!TEXTURED) {
        return c;
    }
    let t = textureSample(tex, tex_sampler, vec2<f32>(uv.x, 1.0 - uv.y));
    switch object.extra.z {
        case 1u: { return c * t; }
        case 2u: { return t; }
        case 3u: { return vec4<f32>(mix(c.rgb, t.rgb, t.a), c.a); }
        case 4u: { return vec4<f32>(mix(c.rgb, object.blend_color.rgb, t.rgb), c.a * t.a); }
        default: { return c; }
    }
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    var c = textured(surface(in), in.uv);
    if (DISCARDS) {
        if (object.alpha_test.x > 0.0 && c.a <= object.alpha_test.x) {
            discard;
        }
        if (object.extra.x == 1u) {
            if (c.a <= dither(in.clip.xy)) {
                discard;
            }
            c.a = 1.0;
        }
    }
    if (globals.counts.y != 0u && object.extra.y != 0u) {
        let z = length(in.world - globals.eye.xyz);
        var f = 1.0;
        if (globals.counts.y == 1u) {
            f = clamp((globals.fog_params.y - z) / max(globals.fog_params.y - globals.fog_params.x, 1e-6), 0.0, 1.0);
        } else {
            f = exp(-globals.fog_params.x * z);
        }
        c = vec4<f32>(mix(globals.fog_color.rgb, c.rgb, f), c.a);
    }
    return c;
}

// The background image: one triangle covering the viewport, the image stretched over it.
struct BackgroundOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
};

@vertex
fn vs_background(@builtin(vertex_index) i: u32) -> BackgroundOut {
    let p = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    var out: BackgroundOut;
    out.clip = vec4<f32>(p * 2.0 - 1.0, 1.0, 1.0);
    out.uv = vec2<f32>(p.x, 1.0 - p.y);
    return out;
}

@fragment
fn fs_background(in: BackgroundOut) -> @location(0) vec4<f32> {
    return vec4<f32>(textureSample(tex, tex_sampler, in.uv).rgb, 1.0);
}

// The shadow map's pass: the opaque triangles seen from the sun, depth only.
@vertex
fn vs_shadow(@location(0) position: vec3<f32>, inst: InstanceIn) -> @builtin(position) vec4<f32> {
    let model = mat4x4<f32>(inst.m0, inst.m1, inst.m2, inst.m3);
    return globals.shadow_matrix * model * vec4<f32>(position, 1.0);
}
