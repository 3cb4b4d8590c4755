// Scene passes: the sun's shadow map (depth only) and the multisampled main
// pass (linear Lambert shading, a specular film on wet road texels, exposure,
// tone curve; the sRGB encoding is done by the Rgba8UnormSrgb target).
// Conventions in render/mod.rs; the Rust side of `Frame` is
// `gpu::FrameUniform`.

struct Frame {
    view_proj: mat4x4<f32>,
    light_view_proj: mat4x4<f32>,
    tire_model: mat4x4<f32>,
    // Unit vector towards the sun.
    sun_dir: vec3<f32>,
    // Sun irradiance (0 = no sun).
    sun_irradiance: f32,
    ambient: f32,
    exposure: f32,
    // Receiver offset along the normal against shadow acne (mm).
    shadow_normal_offset_mm: f32,
    // One shadow-map texel in texture coordinates.
    shadow_texel_uv: f32,
    // Road texture offset (mm, world x / y).
    road_offset_mm: vec2<f32>,
    // 1 / (texel_mm · height): world x → texture v.
    road_inv_period_x: f32,
    // 1 / (texel_mm · width): world y → texture u.
    road_inv_period_y: f32,
    // Camera centre, world (mm), for the wet road's specular and the
    // illuminator.
    camera_centre: vec3<f32>,
    // Illuminator irradiance at ILLUMINATOR_REF_MM (0 = none).
    illuminator_irradiance: f32,
    albedo: array<vec4<f32>, 9>,
}

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var shadow_map: texture_depth_2d;
@group(0) @binding(2) var shadow_sampler: sampler_comparison;
@group(0) @binding(3) var road_tex: texture_2d<f32>;
@group(0) @binding(4) var road_sampler: sampler;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) material: u32,
}

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) shadow: vec3<f32>,
    @location(3) @interpolate(flat) material: u32,
}

fn vertex_common(world: vec3<f32>, normal: vec3<f32>, material: u32) -> VertexOut {
    var out: VertexOut;
    out.clip = frame.view_proj * vec4<f32>(world, 1.0);
    out.world = world;
    out.normal = normal;
    // Normal offset against shadow acne on surfaces grazed by the sun.
    let s = frame.light_view_proj * vec4<f32>(world + normal * frame.shadow_normal_offset_mm, 1.0);
    out.shadow = vec3<f32>(s.x * 0.5 + 0.5, 0.5 - s.y * 0.5, s.z);
    out.material = min(material, 8u);
    return out;
}

@vertex
fn vs_tire(v: VertexIn) -> VertexOut {
    let world = (frame.tire_model * vec4<f32>(v.position, 1.0)).xyz;
    let normal = (frame.tire_model * vec4<f32>(v.normal, 0.0)).xyz;
    return vertex_common(world, normal, v.material);
}

@vertex
fn vs_world(v: VertexIn) -> VertexOut {
    return vertex_common(v.position, v.normal, v.material);
}

@vertex
fn vs_shadow_tire(v: VertexIn) -> @builtin(position) vec4<f32> {
    return frame.light_view_proj * (frame.tire_model * vec4<f32>(v.position, 1.0));
}

@vertex
fn vs_shadow_world(v: VertexIn) -> @builtin(position) vec4<f32> {
    return frame.light_view_proj * vec4<f32>(v.position, 1.0);
}

// 2×2 taps, half a texel apart, of the hardware 2×2 comparison filter: a
// smooth PCF footprint of 3×3 shadow texels at four lookups.
fn sun_visibility(s: vec3<f32>) -> f32 {
    if (s.x <= 0.0 || s.x >= 1.0 || s.y <= 0.0 || s.y >= 1.0 || s.z <= 0.0) {
        return 1.0;
    }
    let texel = frame.shadow_texel_uv;
    var sum = 0.0;
    for (var j = 0; j < 2; j += 1) {
        for (var i = 0; i < 2; i += 1) {
            let uv = s.xy + (vec2<f32>(f32(i), f32(j)) - vec2<f32>(0.5)) * texel;
            sum += textureSampleCompareLevel(shadow_map, shadow_sampler, uv, s.z);
        }
    }
    return 0.25 * sum;
}

// Linear up to the knee, then an exponential shoulder that reaches 1 only
// asymptotically, so direct sun on light surfaces rolls off instead of
// clipping hard.
const TONE_KNEE: f32 = 0.8;

fn tone(x: vec3<f32>) -> vec3<f32> {
    let over = max(x - vec3<f32>(TONE_KNEE), vec3<f32>(0.0));
    let soft = vec3<f32>(TONE_KNEE) + (1.0 - TONE_KNEE) * (vec3<f32>(1.0) - exp(-over / (1.0 - TONE_KNEE)));
    return select(max(x, vec3<f32>(0.0)), soft, x > vec3<f32>(TONE_KNEE));
}

// Distance from the camera at which the illuminator's irradiance is
// frame.illuminator_irradiance (mm).
const ILLUMINATOR_REF_MM: f32 = 100.0;

// Irradiance from a point illuminator at the camera centre: inverse square
// of the distance, cosine of incidence. Nothing lies between the lamp and
// what the camera sees, so it casts no visible shadow.
fn illuminator(world: vec3<f32>, n: vec3<f32>) -> f32 {
    if (frame.illuminator_irradiance <= 0.0) {
        return 0.0;
    }
    let to_lamp = frame.camera_centre - world;
    let d2 = max(dot(to_lamp, to_lamp), 1.0);
    let ndl = max(dot(n, to_lamp * inverseSqrt(d2)), 0.0);
    return frame.illuminator_irradiance * ILLUMINATOR_REF_MM * ILLUMINATOR_REF_MM / d2 * ndl;
}

fn shade(albedo: vec3<f32>, normal: vec3<f32>, shadow: vec3<f32>, world: vec3<f32>) -> vec4<f32> {
    let n = normalize(normal);
    let ndl = max(dot(n, frame.sun_dir), 0.0);
    var sun = 0.0;
    if (ndl > 0.0 && frame.sun_irradiance > 0.0) {
        sun = frame.sun_irradiance * ndl * sun_visibility(shadow);
    }
    let irradiance = frame.ambient + sun + illuminator(world, n);
    return vec4<f32>(tone(albedo * irradiance * frame.exposure), 1.0);
}

fn road_texel(world: vec3<f32>) -> vec4<f32> {
    let rel = world.xy - frame.road_offset_mm;
    let uv = vec2<f32>(rel.y * frame.road_inv_period_y, rel.x * frame.road_inv_period_x);
    return textureSample(road_tex, road_sampler, uv);
}

// Wet road patches: the road texture's alpha is 1 − the texel's
// specular strength (dry = 1). A water film reflects the sun with Schlick's
// Fresnel term from water's normal-incidence reflectance and a normalised
// Blinn–Phong lobe, in the same units as the Lambert term above (which
// omits 1/π): value = s · F(v·h) · (e + 8)/8 · (n·h)^e · sun · (n·l) · vis.
// Water, n = 1.33: ((n − 1)/(n + 1))² ≈ 0.02.
const WATER_F0: f32 = 0.02;
// A film over road aggregate is not a mirror: measured wet asphalt has a
// microfacet roughness of about α ≈ 0.15, i.e. a Blinn–Phong exponent
// 2/α² − 2 ≈ 87; cos^80 halves at ≈ 7.5° of the half vector.
const WET_GLOSS_EXPONENT: f32 = 80.0;
// Specular strengths below half an 8-bit alpha step are dry texels (the
// filtered alpha of a dry road is 1 up to rounding).
const MIN_SPECULAR: f32 = 1.0 / 510.0;

fn wet_specular(world: vec3<f32>, normal: vec3<f32>, shadow: vec3<f32>, strength: f32) -> f32 {
    let n = normalize(normal);
    let l = frame.sun_dir;
    let ndl = dot(n, l);
    if (ndl <= 0.0 || frame.sun_irradiance <= 0.0) {
        return 0.0;
    }
    let v = normalize(frame.camera_centre - world);
    let h = normalize(l + v);
    let ndh = max(dot(n, h), 0.0);
    let vdh = clamp(dot(v, h), 0.0, 1.0);
    let fresnel = WATER_F0 + (1.0 - WATER_F0) * pow(1.0 - vdh, 5.0);
    let lobe = (WET_GLOSS_EXPONENT + 8.0) / 8.0 * pow(ndh, WET_GLOSS_EXPONENT);
    return strength * fresnel * lobe * frame.sun_irradiance * ndl * sun_visibility(shadow);
}

fn shade_road(world: vec3<f32>, normal: vec3<f32>, shadow: vec3<f32>) -> vec4<f32> {
    let texel = road_texel(world);
    let albedo = texel.rgb * frame.albedo[5].rgb;
    let strength = 1.0 - texel.a;
    if (strength < MIN_SPECULAR || frame.sun_irradiance <= 0.0) {
        // Dry: exactly the meshes' Lambert shading.
        return shade(albedo, normal, shadow, world);
    }
    let n = normalize(normal);
    let ndl = max(dot(n, frame.sun_dir), 0.0);
    var sun = 0.0;
    if (ndl > 0.0) {
        sun = frame.sun_irradiance * ndl * sun_visibility(shadow);
    }
    let irradiance = frame.ambient + sun + illuminator(world, n);
    let spec = wet_specular(world, normal, shadow, strength);
    return vec4<f32>(tone((albedo * irradiance + vec3<f32>(spec)) * frame.exposure), 1.0);
}

struct MaskedOut {
    @location(0) colour: vec4<f32>,
    @location(1) id: u32,
}

@fragment
fn fs_mesh(in: VertexOut) -> @location(0) vec4<f32> {
    return shade(frame.albedo[in.material].rgb, in.normal, in.shadow, in.world);
}

@fragment
fn fs_mesh_mask(in: VertexOut) -> MaskedOut {
    var out: MaskedOut;
    out.colour = shade(frame.albedo[in.material].rgb, in.normal, in.shadow, in.world);
    out.id = in.material;
    return out;
}

@fragment
fn fs_road(in: VertexOut) -> @location(0) vec4<f32> {
    return shade_road(in.world, in.normal, in.shadow);
}

@fragment
fn fs_road_mask(in: VertexOut) -> MaskedOut {
    var out: MaskedOut;
    out.colour = shade_road(in.world, in.normal, in.shadow);
    out.id = 5u;
    return out;
}
