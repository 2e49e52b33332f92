// flatbed-render shaders: lit meshes, screen-space lines, screen-space markers.

struct Globals {
    view_proj: mat4x4<f32>,
    // xyz: unit direction towards the light (world), w: ambient fraction
    light: vec4<f32>,
    // x, y: viewport size in pixels
    viewport: vec4<f32>,
};

@group(0) @binding(0) var<uniform> g: Globals;

// The target is plain Rgba8Unorm holding sRGB-encoded values: shading happens in linear
// light and every fragment shader encodes its result here (blending and MSAA resolve then
// work on the encoded values). Much cheaper on CPU rasterisers than an sRGB target,
// which converts every blended pixel both ways.
fn encode_srgb(c: vec3<f32>) -> vec3<f32> {
    let x = clamp(c, vec3<f32>(0.0), vec3<f32>(1.0));
    let lo = x * 12.92;
    let hi = 1.055 * pow(x, vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(hi, lo, x <= vec3<f32>(0.0031308));
}

// ---------------------------------------------------------------- meshes

struct MeshIn {
    @location(0) pos: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec3<f32>,
    @location(3) tint: f32,
    @location(4) m0: vec4<f32>,
    @location(5) m1: vec4<f32>,
    @location(6) m2: vec4<f32>,
    @location(7) m3: vec4<f32>,
    @location(8) n0: vec4<f32>,
    @location(9) n1: vec4<f32>,
    @location(10) n2: vec4<f32>,
    @location(11) icolor: vec4<f32>,
    @location(12) iparams: vec4<f32>,
};

struct MeshOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) color: vec4<f32>,
    @location(2) emissive: f32,
};

fn mesh_vertex(v: MeshIn) -> MeshOut {
    let model = mat4x4<f32>(v.m0, v.m1, v.m2, v.m3);
    let nmat = mat3x3<f32>(v.n0.xyz, v.n1.xyz, v.n2.xyz);
    var out: MeshOut;
    out.clip = g.view_proj * model * vec4<f32>(v.pos, 1.0);
    out.normal = nmat * v.normal;
    out.color = vec4<f32>(mix(v.color, v.icolor.rgb, v.tint), v.icolor.a);
    out.emissive = v.iparams.x;
    return out;
}

@vertex
fn vs_mesh(v: MeshIn) -> MeshOut {
    return mesh_vertex(v);
}

@fragment
fn fs_mesh(in: MeshOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    var n = normalize(in.normal);
    if (!front) {
        n = -n;
    }
    let l = g.light.xyz;
    let ambient = g.light.w * (0.8 + 0.2 * n.z);
    let diffuse = max(dot(n, l), 0.0);
    let lit = in.color.rgb * (ambient + (1.0 - g.light.w) * diffuse);
    let rgb = mix(lit, in.color.rgb, in.emissive);
    return vec4<f32>(encode_srgb(rgb), in.color.a);
}

// Unlit and opaque (the ground): the colour is constant over an instance, so it is
// encoded once per vertex; the fragment shader (run for most of the picture) only copies.
@vertex
fn vs_flat(v: MeshIn) -> MeshOut {
    var out = mesh_vertex(v);
    out.color = vec4<f32>(encode_srgb(out.color.rgb), 1.0);
    return out;
}

@fragment
fn fs_flat(in: MeshOut) -> @location(0) vec4<f32> {
    return in.color;
}

// ---------------------------------------------------------------- lines

struct Line {
    // xyz: start point, w: arc length at the start [m]
    p0: vec4<f32>,
    // xyz: end point, w: arc length at the end [m]
    p1: vec4<f32>,
    color: vec4<f32>,
    // x: width [px], y: dash length [m] (0 = solid), z: gap length [m]
    style: vec4<f32>,
};

// Segments are pulled from storage (6 vertices per segment, one non-instanced draw):
// much cheaper than instancing on CPU rasterisers such as lavapipe.
@group(1) @binding(0) var<storage, read> lines: array<Line>;

// Corner k of a two-triangle quad: x in {0, 1} (start/end), y in {-1, 1} (side).
fn quad_corner(k: u32) -> vec2<f32> {
    let x = select(0.0, 1.0, k == 2u || k == 3u || k == 5u);
    let y = select(-1.0, 1.0, k == 1u || k == 4u || k == 5u);
    return vec2<f32>(x, y);
}

struct LineOut {
    @builtin(position) clip: vec4<f32>,
    // sRGB-encoded colour, alpha
    @location(0) color: vec4<f32>,
    @location(1) s: f32,
    @location(2) dash: vec2<f32>,
    // x: position along the segment [px] from its start, y: across it [px] from the
    // centre line, z: segment length [px], w: half width [px]. Screen-space, so linear.
    @location(3) @interpolate(linear) local: vec4<f32>,
};

// Extra pixels around each line quad for the anti-aliased fringe.
const LINE_AA_PX: f32 = 1.0;

@vertex
fn vs_line(@builtin(vertex_index) vi: u32) -> LineOut {
    let v = lines[vi / 6u];
    let corner = quad_corner(vi % 6u);
    var out: LineOut;
    // Constant along the segment: encoded here once, not per fragment.
    out.color = vec4<f32>(encode_srgb(v.color.rgb), v.color.a);
    out.dash = v.style.yz;
    var c0 = g.view_proj * vec4<f32>(v.p0.xyz, 1.0);
    var c1 = g.view_proj * vec4<f32>(v.p1.xyz, 1.0);
    var s0 = v.p0.w;
    var s1 = v.p1.w;
    // Clip the segment to the view volume: just inside the near plane (clip z = 0 in
    // wgpu's depth range) and a little outside the picture's sides. Both ends then
    // project to pixels near the picture; an end far outside it (or at w ≈ 0) gives
    // a huge, thin quad whose interpolated coverage the rasteriser gets wrong.
    let k = 1.1;
    let planes = array<vec4<f32>, 5>(
        vec4<f32>(0.0, 0.0, 1.0, -1e-4),
        vec4<f32>(-1.0, 0.0, 0.0, k),
        vec4<f32>(1.0, 0.0, 0.0, k),
        vec4<f32>(0.0, -1.0, 0.0, k),
        vec4<f32>(0.0, 1.0, 0.0, k),
    );
    for (var i = 0; i < 5; i++) {
        let f0 = dot(planes[i], c0);
        let f1 = dot(planes[i], c1);
        if (f0 < 0.0 && f1 < 0.0) {
            out.clip = vec4<f32>(0.0, 0.0, -2.0, 1.0);
            out.s = 0.0;
            out.local = vec4<f32>(0.0);
            return out;
        }
        if (f0 < 0.0) {
            let t = f0 / (f0 - f1);
            c0 = mix(c0, c1, t);
            s0 = mix(s0, s1, t);
        } else if (f1 < 0.0) {
            let t = f1 / (f1 - f0);
            c1 = mix(c1, c0, t);
            s1 = mix(s1, s0, t);
        }
    }
    let half_vp = 0.5 * g.viewport.xy;
    let n0 = c0.xy / c0.w;
    let n1 = c1.xy / c1.w;
    let d = (n1 - n0) * half_vp;
    let len = length(d);
    var dir = vec2<f32>(1.0, 0.0);
    if (len > 1e-6) {
        dir = d / len;
    }
    let normal = vec2<f32>(-dir.y, dir.x);
    let hw = 0.5 * v.style.x;
    let ext = hw + LINE_AA_PX;
    var c = c0;
    out.s = s0;
    if (corner.x > 0.5) {
        c = c1;
        out.s = s1;
    }
    // Widen sideways and extend by half a width (plus the AA fringe) at both ends; the
    // fragment shader cuts a capsule out of the quad, so joints are round and gap-free.
    let along = (corner.x * 2.0 - 1.0) * ext;
    let off_px = normal * corner.y * ext + dir * along;
    out.local = vec4<f32>(corner.x * len + along, corner.y * ext, len, hw);
    let off_ndc = off_px / half_vp;
    out.clip = vec4<f32>(c.xy + off_ndc * c.w, c.z, c.w);
    return out;
}

@fragment
fn fs_line(in: LineOut) -> @location(0) vec4<f32> {
    // Analytic coverage: distance [px] from the pixel centre to the segment (a capsule of
    // radius hw), a one-pixel ramp at the edge. Clean edges without MSAA.
    let u = in.local.x;
    let over = max(max(-u, u - in.local.z), 0.0);
    let d = length(vec2<f32>(over, in.local.y));
    var alpha = clamp(in.local.w + 0.5 - d, 0.0, 1.0);
    // Pixels per metre along the line (derivatives in uniform control flow).
    let px_per_m = 1.0 / max(fwidth(in.s), 1e-6);
    if (in.dash.x > 0.0) {
        let period = in.dash.x + in.dash.y;
        let phase = in.s - floor(in.s / period) * period;
        // Distance [px] into the dash from its nearer end (negative in the gap).
        let inside = min(phase, in.dash.x - phase) * px_per_m;
        let gap_end = (period - phase) * px_per_m;
        alpha *= clamp(max(inside, -gap_end) + 0.5, 0.0, 1.0);
    }
    if (alpha <= 0.0) {
        discard;
    }
    return vec4<f32>(in.color.rgb, in.color.a * alpha);
}

// ---------------------------------------------------------------- markers

struct MarkerData {
    // xyz: centre, w: diameter [px]
    pos: vec4<f32>,
    color: vec4<f32>,
    // x: shape (0 circle, 1 diamond, 2 square)
    params: vec4<f32>,
};

@group(1) @binding(1) var<storage, read> markers: array<MarkerData>;

struct MarkerOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec4<f32>,
    @location(1) uv: vec2<f32>,
    @location(2) shape: f32,
    @location(3) size_px: f32,
};

@vertex
fn vs_marker(@builtin(vertex_index) vi: u32) -> MarkerOut {
    let v = markers[vi / 6u];
    let corner = quad_corner(vi % 6u) * vec2<f32>(2.0, 1.0) - vec2<f32>(1.0, 0.0);
    var out: MarkerOut;
    let c = g.view_proj * vec4<f32>(v.pos.xyz, 1.0);
    let off_ndc = corner * v.pos.w / g.viewport.xy;
    out.clip = vec4<f32>(c.xy + off_ndc * c.w, c.z, c.w);
    if (c.w <= 0.0) {
        out.clip = vec4<f32>(0.0, 0.0, -2.0, 1.0);
    }
    out.color = v.color;
    out.uv = corner;
    out.shape = v.params.x;
    out.size_px = v.pos.w;
    return out;
}

@fragment
fn fs_marker(in: MarkerOut) -> @location(0) vec4<f32> {
    var d = length(in.uv);
    if (in.shape > 0.5 && in.shape < 1.5) {
        d = abs(in.uv.x) + abs(in.uv.y);
    } else if (in.shape > 1.5) {
        d = max(abs(in.uv.x), abs(in.uv.y));
    }
    // One pixel in uv units (uv spans the diameter over 2 units).
    let px = 2.0 / max(in.size_px, 1.0);
    let alpha = 1.0 - smoothstep(1.0 - px, 1.0, d);
    if (alpha <= 0.0) {
        discard;
    }
    // Dark outline about 2 px wide around a filled centre.
    let edge = smoothstep(1.0 - 5.0 * px, 1.0 - 3.5 * px, d);
    let rgb = mix(in.color.rgb, in.color.rgb * 0.18, edge);
    return vec4<f32>(encode_srgb(rgb), in.color.a * alpha);
}
