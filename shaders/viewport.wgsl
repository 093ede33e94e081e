// The viewport: lit mesh, flat-coloured grid lines and wireframe, and the blit into egui's pass.

struct Uniforms {
    clip_from_world: mat4x4<f32>,
    eye: vec4<f32>,
    light: vec4<f32>,
};

@group(0) @binding(0) var<uniform> u: Uniforms;
// world_from_rest of every handle this frame (linear blend skinning, the paper's Eq. 4).
@group(0) @binding(1) var<uniform> handles: array<mat4x4<f32>, 64>;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec3<f32>,
};

@vertex
fn vs_main(
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec3<f32>,
    @location(3) ids: vec4<u32>,
    @location(4) w: vec4<f32>,
) -> VsOut {
    let m = handles[ids.x] * w.x + handles[ids.y] * w.y + handles[ids.z] * w.z + handles[ids.w] * w.w;
    let p = m * vec4<f32>(position, 1.0);
    var o: VsOut;
    o.clip = u.clip_from_world * p;
    o.world = p.xyz;
    o.normal = (m * vec4<f32>(normal, 0.0)).xyz;
    o.color = color;
    return o;
}

@fragment
fn fs_lit(in: VsOut) -> @location(0) vec4<f32> {
    var n = normalize(in.normal);
    let v = normalize(u.eye.xyz - in.world);
    // Two-sided: many user meshes have inconsistent winding.
    if (dot(n, v) < 0.0) {
        n = -n;
    }
    let l = normalize(u.light.xyz);
    let diffuse = max(dot(n, l), 0.0);
    let hemi = 0.5 + 0.5 * n.y;
    let h = normalize(l + v);
    let spec = pow(max(dot(n, h), 0.0), 32.0) * 0.15;
    let c = in.color * (0.25 + 0.2 * hemi + 0.65 * diffuse) + vec3<f32>(spec);
    return vec4<f32>(pow(c, vec3<f32>(1.0 / 2.2)), 1.0);
}

@fragment
fn fs_flat(in: VsOut) -> @location(0) vec4<f32> {
    return vec4<f32>(in.color, 1.0);
}

@fragment
fn fs_wire(in: VsOut) -> @location(0) vec4<f32> {
    return vec4<f32>(0.08, 0.08, 0.1, 1.0);
}

