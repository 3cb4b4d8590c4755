// Distortion map and post pass: every output pixel looks its undistorted
// position up in the map (built once per intrinsics by `build_map`,
// iterating like `Intrinsics::undistort`), integrates the resolved
// undistorted image over its footprint and writes sRGB colour, and
// optionally the material id and camera distance of the nearest sample.

struct MapParams {
    // Output width, height.
    size: vec2<u32>,
    iterations: u32,
    _pad: u32,
    // Output fx, fy, cx, cy.
    k: vec4<f32>,
    // k1, k2, p1, p2.
    dist: vec4<f32>,
    // x: k3.
    dist_k3: vec4<f32>,
    // Internal (undistorted, supersampled, padded) fx, fy, cx, cy.
    internal_k: vec4<f32>,
}

@group(0) @binding(0) var<uniform> mp: MapParams;
@group(0) @binding(1) var<storage, read_write> map_out: array<vec2<f32>>;

@compute @workgroup_size(8, 8)
fn build_map(@builtin(global_invocation_id) id: vec3<u32>) {
    if (id.x >= mp.size.x || id.y >= mp.size.y) {
        return;
    }
    let d = vec2<f32>((f32(id.x) - mp.k.z) / mp.k.x, (f32(id.y) - mp.k.w) / mp.k.y);
    let k1 = mp.dist.x;
    let k2 = mp.dist.y;
    let p1 = mp.dist.z;
    let p2 = mp.dist.w;
    let k3 = mp.dist_k3.x;
    var n = d;
    for (var i = 0u; i < mp.iterations; i += 1u) {
        let r2 = n.x * n.x + n.y * n.y;
        let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
        let dx = 2.0 * p1 * n.x * n.y + p2 * (r2 + 2.0 * n.x * n.x);
        let dy = p1 * (r2 + 2.0 * n.y * n.y) + 2.0 * p2 * n.x * n.y;
        n = vec2<f32>((d.x - dx) / radial, (d.y - dy) / radial);
    }
    map_out[id.y * mp.size.x + id.x] = vec2<f32>(
        mp.internal_k.x * n.x + mp.internal_k.z,
        mp.internal_k.y * n.y + mp.internal_k.w,
    );
}

struct Post {
    // Output width, height.
    size: vec2<u32>,
    supersample: u32,
    _pad0: u32,
    // Internal image width, height in texels.
    internal_size: vec2<f32>,
    near_mm: f32,
    _pad1: f32,
    internal_k: vec4<f32>,
}

@group(0) @binding(0) var<uniform> post: Post;
@group(0) @binding(1) var colour: texture_2d<f32>;
@group(0) @binding(2) var linear_sampler: sampler;
@group(0) @binding(3) var<storage, read> map_in: array<vec2<f32>>;
@group(0) @binding(4) var mask_ms: texture_multisampled_2d<u32>;
@group(0) @binding(5) var depth_ms: texture_depth_multisampled_2d;

@vertex
fn vs_fullscreen(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let x = f32((i << 1u) & 2u) * 2.0 - 1.0;
    let y = f32(i & 2u) * 2.0 - 1.0;
    return vec4<f32>(x, y, 0.0, 1.0);
}

fn map_at(u: u32, v: u32) -> vec2<f32> {
    return map_in[v * post.size.x + u];
}

// Bilinear lookup at internal OpenCV pixel coordinates (texel centres at
// integers), in linear light: the sRGB texture decodes before filtering.
fn sample_at(q: vec2<f32>) -> vec3<f32> {
    return textureSampleLevel(colour, linear_sampler, (q + vec2<f32>(0.5)) / post.internal_size, 0.0).rgb;
}

fn resolve_colour(u: u32, v: u32) -> vec4<f32> {
    let p = map_at(u, v);
    let s = post.supersample;
    if (s <= 1u) {
        return vec4<f32>(sample_at(p), 1.0);
    }
    // Footprint of the output pixel in internal pixels: the map's local
    // Jacobian by one-sided differences.
    var du = vec2<f32>(f32(s), 0.0);
    var dv = vec2<f32>(0.0, f32(s));
    if (post.size.x > 1u) {
        du = select(p - map_at(u - 1u, v), map_at(u + 1u, v) - p, u + 1u < post.size.x);
    }
    if (post.size.y > 1u) {
        dv = select(p - map_at(u, v - 1u), map_at(u, v + 1u) - p, v + 1u < post.size.y);
    }
    var sum = vec3<f32>(0.0);
    let inv = 1.0 / f32(s);
    for (var j = 0u; j < s; j += 1u) {
        for (var i = 0u; i < s; i += 1u) {
            let o = (vec2<f32>(f32(i), f32(j)) + vec2<f32>(0.5)) * inv - vec2<f32>(0.5);
            sum += sample_at(p + du * o.x + dv * o.y);
        }
    }
    return vec4<f32>(sum * (inv * inv), 1.0);
}

// Standard 4× sample positions inside a texel (Vulkan/D3D standard pattern),
// relative to the texel's top-left corner.
const SAMPLE_POS = array<vec2<f32>, 4>(
    vec2<f32>(0.375, 0.125),
    vec2<f32>(0.875, 0.375),
    vec2<f32>(0.125, 0.625),
    vec2<f32>(0.625, 0.875),
);

struct NearestSample {
    texel: vec2<i32>,
    index: i32,
    position: vec2<f32>,
}

// The multisample nearest to internal pixel coordinate p, searched over
// the 2×2 texels around p.
fn nearest_sample(p: vec2<f32>) -> NearestSample {
    let max_t = vec2<i32>(post.internal_size) - vec2<i32>(1);
    let base = vec2<i32>(floor(p));
    var best: NearestSample;
    var best_d = 1e9;
    for (var ty = 0; ty <= 1; ty += 1) {
        for (var tx = 0; tx <= 1; tx += 1) {
            let t = clamp(base + vec2<i32>(tx, ty), vec2<i32>(0), max_t);
            for (var k = 0; k < 4; k += 1) {
                let q = vec2<f32>(t) - vec2<f32>(0.5) + SAMPLE_POS[k];
                let d = dot(q - p, q - p);
                if (d < best_d) {
                    best_d = d;
                    best.texel = t;
                    best.index = k;
                    best.position = q;
                }
            }
        }
    }
    return best;
}

fn mask_at(u: u32, v: u32) -> u32 {
    let s = nearest_sample(map_at(u, v));
    return textureLoad(mask_ms, s.texel, s.index).r;
}

// Reversed infinite depth (near / z_cam) at internal position p. 1/z is
// affine in screen space over a plane, so the least-squares plane through
// the four samples of the texel containing p gives the exact value at p
// when they lie on one surface (residuals tiny); at a silhouette the
// nearest sample's value is used instead.
const PLANE_RESIDUAL_REL: f32 = 1e-3;

fn depth_at(p: vec2<f32>) -> f32 {
    let max_t = vec2<i32>(post.internal_size) - vec2<i32>(1);
    let t = clamp(vec2<i32>(round(p)), vec2<i32>(0), max_t);
    var d: array<f32, 4>;
    var mean = 0.0;
    var gx = 0.0;
    var gy = 0.0;
    for (var k = 0; k < 4; k += 1) {
        d[k] = textureLoad(depth_ms, t, k);
        let o = SAMPLE_POS[k] - vec2<f32>(0.5);
        mean += 0.25 * d[k];
        // The pattern's offsets are centred and uncorrelated: Σ o_x² = Σ o_y² = 0.3125.
        gx += d[k] * o.x / 0.3125;
        gy += d[k] * o.y / 0.3125;
    }
    var planar = d[0] > 0.0 && d[1] > 0.0 && d[2] > 0.0 && d[3] > 0.0;
    for (var k = 0; k < 4; k += 1) {
        let o = SAMPLE_POS[k] - vec2<f32>(0.5);
        let fit = mean + gx * o.x + gy * o.y;
        planar = planar && abs(d[k] - fit) <= PLANE_RESIDUAL_REL * mean;
    }
    if (planar) {
        let rel = p - vec2<f32>(t);
        return mean + gx * rel.x + gy * rel.y;
    }
    let s = nearest_sample(p);
    return textureLoad(depth_ms, s.texel, s.index);
}

// Distance from the camera centre (mm) along the output pixel centre's ray;
// +inf where nothing was drawn.
fn distance_at(u: u32, v: u32) -> f32 {
    let p = map_at(u, v);
    let d = depth_at(p);
    if (d <= 0.0) {
        return bitcast<f32>(0x7f800000u);
    }
    let z = post.near_mm / d;
    let n = (p - post.internal_k.zw) / post.internal_k.xy;
    return z * length(vec3<f32>(n, 1.0));
}

@fragment
fn fs_post(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    return resolve_colour(u32(pos.x), u32(pos.y));
}

struct MaskOut {
    @location(0) colour: vec4<f32>,
    @location(1) id: u32,
}

@fragment
fn fs_post_mask(@builtin(position) pos: vec4<f32>) -> MaskOut {
    let u = u32(pos.x);
    let v = u32(pos.y);
    var out: MaskOut;
    out.colour = resolve_colour(u, v);
    out.id = mask_at(u, v);
    return out;
}

struct DepthOut {
    @location(0) colour: vec4<f32>,
    @location(1) distance: f32,
}

@fragment
fn fs_post_depth(@builtin(position) pos: vec4<f32>) -> DepthOut {
    let u = u32(pos.x);
    let v = u32(pos.y);
    var out: DepthOut;
    out.colour = resolve_colour(u, v);
    out.distance = distance_at(u, v);
    return out;
}

struct AllOut {
    @location(0) colour: vec4<f32>,
    @location(1) id: u32,
    @location(2) distance: f32,
}

@fragment
fn fs_post_all(@builtin(position) pos: vec4<f32>) -> AllOut {
    let u = u32(pos.x);
    let v = u32(pos.y);
    var out: AllOut;
    out.colour = resolve_colour(u, v);
    out.id = mask_at(u, v);
    out.distance = distance_at(u, v);
    return out;
}
