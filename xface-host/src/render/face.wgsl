// Blinn-Phong with a key and a fill light, in view space; double-sided (a normal facing away
// from the camera is flipped), so open meshes and the mouth's inside shade correctly. Skin wraps
// the diffuse light past the terminator, reddened there (light scattered under the skin).
//
// Specialised per pipeline, so a software renderer (lavapipe) runs no code a draw does not need:
// TEXTURED samples the diffuse texture; ENCODE_SRGB writes sRGB values into a linear (UNORM)
// target, once per fragment, instead of leaving the conversion to an sRGB target, which
// lavapipe does per sample (a fifth of its time on a 4x multisampled frame).
// SHININESS is the material's Blinn-Phong exponent, a whole number below 256: the highlight is
// raised to it by squaring (a few multiplications, exact), not by a pow (a logarithm and an
// exponential, per light, per fragment: a tenth of a frame's time on lavapipe).
override TEXTURED: bool = true;
override ENCODE_SRGB: bool = false;
override SHININESS: u32 = 16u;

// The fit of linear_to_srgb's curve: a ratio of cubics in sqrt(c), numerator's coefficients
// then the denominator's (whose constant is 1).
const SRGB_NUMERATOR = vec4<f32>(-0.04893506, 1.17493727, 17.83925911, 17.92932516);
const SRGB_DENOMINATOR = vec3<f32>(14.46291601, 20.54775972, 0.88403621);

struct Frame {
    view_projection: mat4x4<f32>,
    model: mat4x4<f32>,
    eye: vec4<f32>,
    // Unit vectors towards the lights.
    key_direction: vec4<f32>,
    fill_direction: vec4<f32>,
    // x: key strength, y: fill strength, z: ambient.
    lights: vec4<f32>,
};

struct Material {
    // x: specular strength, y: unused, z: 1 / (1 + scatter), w: scatter (how far light wraps).
    params: vec4<f32>,
};

@group(0) @binding(0) var<uniform> frame: Frame;
@group(1) @binding(0) var<uniform> material: Material;
@group(1) @binding(1) var diffuse: texture_2d<f32>;
@group(1) @binding(2) var diffuse_sampler: sampler;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) color: vec3<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    // From the surface to the eye: affine in the position, so interpolating it is exact.
    @location(0) to_eye: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) color: vec3<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    let world = frame.model * vec4<f32>(v.position, 1.0);
    out.clip = frame.view_projection * world;
    out.to_eye = frame.eye.xyz - world.xyz;
    out.normal = (frame.model * vec4<f32>(v.normal, 0.0)).xyz;
    out.uv = v.uv;
    out.color = v.color;
    return out;
}

// One light's Blinn-Phong terms times its strength: x the diffuse wrapped past the terminator,
// y how much of that is more than the plain diffuse (light scattered under the skin, reddened
// when coloured), z the specular. `lambert` is dot(n, l), `nv` dot(n, v), `lv` dot(l, v), all
// unit vectors: the half vector's dot(n, h) follows from them, since |l + v|^2 = 2 + 2 dot(l, v),
// without normalising l + v. The lights' terms are summed before the colour is applied: one
// colour product for both.
fn light_terms(lambert: f32, nv: f32, lv: f32, strength: f32) -> vec3<f32> {
    let diffuse_term = max(lambert, 0.0);
    let wrapped = max((lambert + material.params.w) * material.params.z, 0.0);
    let nh = (lambert + nv) * inverseSqrt(2.0 + 2.0 * lv);
    let specular_term = select(0.0, specular_power(max(nh, 0.0)), diffuse_term > 0.0);
    return strength * vec3<f32>(wrapped, wrapped - diffuse_term, specular_term);
}

// x to the material's shininess. SHININESS being a constant, the loop unrolls and its tests
// fold away, leaving only the multiplications its bits ask for.
fn specular_power(x: f32) -> f32 {
    var result = 1.0;
    var square = x;
    for (var bit = 0u; bit < 8u; bit++) {
        if (((SHININESS >> bit) & 1u) != 0u) {
            result *= square;
        }
        square *= square;
    }
    return result;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    var base = in.color;
    if (TEXTURED) {
        base = base * textureSample(diffuse, diffuse_sampler, in.uv).rgb;
    }
    let v = normalize(in.to_eye);
    var n = normalize(in.normal);
    let facing = dot(n, v);
    if (facing < 0.0) {
        n = -n;
    }
    let nv = abs(facing);
    let key = frame.key_direction.xyz;
    let fill = frame.fill_direction.xyz;
    let terms = light_terms(dot(n, key), nv, dot(key, v), frame.lights.x)
        + light_terms(dot(n, fill), nv, dot(fill, v), frame.lights.y);
    let scattered = vec3<f32>(frame.lights.z + terms.x) + terms.y * vec3<f32>(0.5, -0.1, -0.2);
    var color = base * scattered + vec3<f32>(material.params.x * terms.z);
    if (ENCODE_SRGB) {
        color = linear_to_srgb(color);
    }
    return vec4<f32>(color, 1.0);
}

// The sRGB transfer function (IEC 61966-2-1), as an sRGB target applies it. Its curved part,
// 1.055 c^(1/2.4) - 0.055, is a ratio of cubics in sqrt(c) to within 0.001 of an 8-bit step
// (render::gpu::tests checks the fit): a square root and a division cost lavapipe less than
// the logarithm and exponential of a pow, per colour channel of every fragment.
fn linear_to_srgb(c: vec3<f32>) -> vec3<f32> {
    let linear = c * 12.92;
    let s = sqrt(max(c, vec3<f32>(0.0031308)));
    let n = SRGB_NUMERATOR;
    let d = SRGB_DENOMINATOR;
    let curved = (n.x + s * (n.y + s * (n.z + s * n.w))) / (1.0 + s * (d.x + s * (d.y + s * d.z)));
    return select(curved, linear, c <= vec3<f32>(0.0031308));
}
