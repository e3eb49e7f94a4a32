// Blinn-Phong with a key and a fill light, in view space; double-sided (a normal facing away
// from the camera is flipped), so open meshes and the mouth's inside shade correctly. Skin wraps
// the diffuse light past the terminator, reddened there (light scattered under the skin).

struct Frame {
    view_projection: mat4x4<f32>,
    model: mat4x4<f32>,
    eye: vec4<f32>,
    key_direction: vec4<f32>,
    fill_direction: vec4<f32>,
    // x: key strength, y: fill strength, z: ambient.
    lights: vec4<f32>,
};

struct Material {
    // x: specular strength, y: shininess, z: 1 when textured, w: scatter (how far light wraps).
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
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) color: vec3<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    let world = frame.model * vec4<f32>(v.position, 1.0);
    out.clip = frame.view_projection * world;
    out.world = world.xyz;
    out.normal = (frame.model * vec4<f32>(v.normal, 0.0)).xyz;
    out.uv = v.uv;
    out.color = v.color;
    return out;
}

fn blinn_phong(n: vec3<f32>, v: vec3<f32>, l: vec3<f32>, base: vec3<f32>, strength: f32) -> vec3<f32> {
    let lambert = dot(n, l);
    let wrap = material.params.w;
    let diffuse_term = max(lambert, 0.0);
    let wrapped = max((lambert + wrap) / (1.0 + wrap), 0.0);
    let scattered = base * (vec3<f32>(wrapped) + (wrapped - diffuse_term) * vec3<f32>(0.5, -0.1, -0.2));
    let h = normalize(l + v);
    let specular_term = select(0.0, pow(max(dot(n, h), 0.0), material.params.y), diffuse_term > 0.0);
    return strength * (scattered + vec3<f32>(material.params.x * specular_term));
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    var base = in.color;
    if (material.params.z > 0.5) {
        base = base * textureSample(diffuse, diffuse_sampler, in.uv).rgb;
    }
    let v = normalize(frame.eye.xyz - in.world);
    var n = normalize(in.normal);
    if (dot(n, v) < 0.0) {
        n = -n;
    }
    var color = frame.lights.z * base;
    color += blinn_phong(n, v, normalize(frame.key_direction.xyz), base, frame.lights.x);
    color += blinn_phong(n, v, normalize(frame.fill_direction.xyz), base, frame.lights.y);
    return vec4<f32>(color, 1.0);
}
