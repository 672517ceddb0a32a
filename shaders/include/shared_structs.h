// Structs shared by C++ and GLSL, defined once. Only vec4/ivec4/mat4 members, so std140 and
// std430 agree with the C++ layout; tests/test_shared_layout.cpp checks the offsets against
// glslang's reflection of the compiled shaders.
#ifdef __cplusplus
#pragma once
#include <cstdint>
#include <glm/glm.hpp>
namespace showroom::gpu {
using vec4 = glm::vec4;
using ivec4 = glm::ivec4;
using mat4 = glm::mat4;
#endif

#define SR_MAX_UV_SLOTS 10
// Texture slots, in the order of MaterialUniforms::uv_xform and the material descriptor set.
#define SR_TEX_BASE_COLOR 0
#define SR_TEX_METALLIC_ROUGHNESS 1
#define SR_TEX_NORMAL 2
#define SR_TEX_OCCLUSION 3
#define SR_TEX_EMISSIVE 4
#define SR_TEX_CLEARCOAT 5
#define SR_TEX_CLEARCOAT_ROUGHNESS 6
#define SR_TEX_CLEARCOAT_NORMAL 7
#define SR_TEX_SHEEN_COLOR 8
#define SR_TEX_SHEEN_ROUGHNESS 9

#define SR_ALPHA_OPAQUE 0
#define SR_ALPHA_MASK 1
#define SR_ALPHA_BLEND 2

#define SR_LIGHT_DIRECTIONAL 0
#define SR_LIGHT_POINT 1
#define SR_LIGHT_SPOT 2

#define SR_TONEMAP_ACES 0
#define SR_TONEMAP_PBR_NEUTRAL 1
#define SR_TONEMAP_LINEAR 2

// FrameUniforms::counts.w; the G-buffer's material.w is 1 for the scene, SR_GBUFFER_STAGE for the stage.
#define SR_STAGE_NONE 0
#define SR_STAGE_FLOOR 1
#define SR_STAGE_CATCHER 2
#define SR_STAGE_ALPHA 4
#define SR_GBUFFER_STAGE 0.5
// The G-buffer's material.w for a SHOWROOM_planar_reflector's pixels: above 0.75, so everything
// else takes them for the scene's; the floor_reflection effect's apply finds them by it. Its
// draws say so in the top bit of their node id push constant (passes::draw_scene).
#define SR_GBUFFER_REFLECTOR 0.875
#define SR_DRAW_REFLECTOR_BIT 0x80000000u

// Which pixels a fullscreen pass runs for (passes::FullscreenPass::Pixels), as the fragment
// shader's specialization constant SR_PIXELS_CONSTANT_ID (sr_pixels in frame.glsl).
#define SR_PIXELS_CONSTANT_ID 7
#define SR_PIXELS_ALL 0
#define SR_PIXELS_GEOMETRY 1    // where the G-buffer has a surface (depth > 0)
#define SR_PIXELS_BACKGROUND 2  // where it has none

// The lighting and combine pipelines' variants (passes::LightingPass, CombinePass): which
// features of brdf.glsl, lighting.frag and combine.frag the frame uses, as specialization constant SR_FEATURES_CONSTANT_ID, so that
// the others are compiled out (lavapipe runs both sides of every branch). -1: every feature
// decided per pixel from the frame's constants (the other shaders that share the code).
#define SR_FEATURES_CONSTANT_ID 8
#define SR_FEATURE_COAT 1           // the G-buffer has a clear coat (SR_INPUT_COAT)
#define SR_FEATURE_SHEEN 2          // it has a sheen (SR_INPUT_SHEEN)
#define SR_FEATURE_CATCHER 4        // the stage is a shadow catcher (counts.w)
#define SR_FEATURE_AMBIENT_MAPS 8   // the ibl effect's ambient (SR_INPUT_AMBIENT_MAPS), not the hemisphere
#define SR_FEATURE_BLINN_PHONG 16   // the specular lobe (shading.x)
#define SR_FEATURE_LOCAL_LIGHTS 32  // a point or spot light among the lights
#define SR_FEATURE_AO_HALF 64       // ambient visibility at half size, upsampled
#define SR_FEATURE_STAGE 128        // a stage is drawn (counts.w)
#define SR_FEATURE_ENV_BACKDROP 256 // the backdrop is the environment's image (env.w)
#define SR_FEATURE_ALPHA 512        // the image keeps alpha (counts.w's SR_STAGE_ALPHA)
#define SR_FEATURE_DISPLAY 1024     // the pass writes the display image, tone-mapped (tonemap.glsl), not HDR
#define SR_FEATURE_AMBIENT_ADDED 2048  // an effect adds ambient light (SR_INPUT_AMBIENT_ADDED)
#define SR_FEATURE_BOUNCE 4096      // ambient occlusion counts bounces (shading.y)
#define SR_FEATURE_ADDED_HALF 8192  // the added ambient light at half size (its view z in alpha), upsampled
#define SR_FEATURE_AMBIENT_CUBE 16384  // the lighting looks the environment up itself (SR_INPUT_AMBIENT_CUBE)
#define SR_FEATURE_PROBES_SHIFT 15     // 3 bits from here: how many probe cubes it reflects then (FrameUniforms::probes)

// FrameUniforms::inputs.x: which of the lighting's optional inputs the frame's effects left on the
// blackboard (renderer/passes/lighting.cpp's table sets them as the keys are written), so that a
// shader reads an input only where one was bound.
#define SR_INPUT_COAT 1           // gbuffer.coat: the G-buffer has a clear coat target
#define SR_INPUT_SHEEN 2          // gbuffer.sheen: it has a sheen target
#define SR_INPUT_AMBIENT_MAPS 4   // ambient.diffuse and ambient.specular: the environment's light (ibl)
#define SR_INPUT_THICKNESS 8      // shadow.thickness: the shadowed light's path through each pixel's object
#define SR_INPUT_AMBIENT_ADDED 16 // ambient.added: ambient light an effect adds to the environment's
#define SR_INPUT_AMBIENT_CUBE 32  // ambient.cube: the ibl effect's prefiltered cube, looked up in the lighting (env_sh)

// forward.frag's variant for the floor_reflection effect's mirrored render (1): opaque, lit as
// seen from the mirrored eye, alpha the blur's sigma for the height above the stage's plane
// (include/floor_reflection.glsl); below the plane, nothing. 2: a reflection probe's capture
// (renderer/effects/probes.cpp): opaque, lit, nothing clipped, alpha 1. 3: the mirrored render's
// blended draws (glass, glow, BLEND), drawn over it as the frame draws them, clipped like 1.
#define SR_MIRROR_CONSTANT_ID 9
#define SR_MIRROR_OPAQUE 1
#define SR_MIRROR_PROBE 2
#define SR_MIRROR_BLENDED 3
// How many texels the floor reflection's blur reaches each way: its taps each side, three of its
// largest sigma (include/floor_reflection.glsl); the effect renders the blur that far around what
// the mirrored render can hold.
#define SR_REFLECTION_REACH 24

// FrameUniforms::env.w: what is behind the scene.
#define SR_BACKGROUND_GRADIENT 0  // background_bottom to background_top (one colour when equal): the sweep below
// The gradient's shape (combine.glsl's backdrop, PathScene::backdrop_radiance): background_bottom up to
// the horizon, rising to background_top by the view direction's y of this (a smoothstep): the studio
// sweep's floor meets it at the horizon in one colour.
#define SR_SWEEP_RISE 0.35
#define SR_BACKGROUND_ENV 1       // the environment
#define SR_BACKGROUND_TRANSPARENT 2
// The studio sweep (background=studio; combine.glsl's sweep): below the horizon the stage's plane,
// shaded as the lighting shades it but unshadowed, under background_bottom (the environment's E / pi
// on an upward face) and the lights; above it that plane's horizon, rising to background_top's
// albedo (backdrop_color). backdrop.yzw: the lights' E / pi on the stage's rim, for the path tracer.
#define SR_BACKGROUND_STUDIO 3

// The ibl effect's rungs (shaders/ibl.comp's MODE).
#define SR_IBL_HEMISPHERE 0
#define SR_IBL_THREE_MAPS 1
#define SR_IBL_PREFILTERED 2
#define SR_IBL_REFERENCE 3

// The specular effect's rungs (FrameUniforms::shading.x): the lobe of direct specular.
#define SR_SPECULAR_GGX 0
// FrameUniforms::shading.y: bits of the bounce effect's rung (renderer/effects/bounce.cpp).
#define SR_BOUNCE_NONE 0
#define SR_BOUNCE_MULTI_FIT 1       // Jimenez et al. 2016's multi-bounce fit of the occlusion (brdf.glsl)
#define SR_BOUNCE_OCCLUDED_ADDED 2  // the added ambient light is occluded too (the probe grid's: lighting.glsl)
#define SR_SPECULAR_BLINN_PHONG 1

// Half float's largest value: HDR targets are clamped to it rather than overflow to Inf.
#define SR_HDR_MAX 65504.0

#define SR_MAX_SSS_PROFILES 16  // subsurface profiles (below), id 0: none
#define SR_MAX_SSS_GAUSSIANS 4

// The reflection probes of a frame (renderer/effects/probes.cpp), read by the ibl effect
// (or the lighting, where it looks the environment up itself: FrameUniforms::probes): each an
// axis-aligned box whose cube was captured from its centre; a point inside a box reflects the
// cube along its reflection ray intersected with the box (parallax correction).
#define SR_MAX_PROBES 4
struct ReflectionProbes {
  ivec4 count;                  // x probes in use
  vec4 box_min[SR_MAX_PROBES];  // xyz world
  vec4 box_max[SR_MAX_PROBES];  // xyz world
  vec4 centre[SR_MAX_PROBES];   // xyz the capture point (the box's centre), w the cube's mips
};

struct FrameUniforms {
  mat4 view;
  mat4 proj;
  mat4 view_proj;
  // World-space ray origins O and z-normalized directions D' at the four viewport corners
  // (0: x-1 y-1, 1: x+1 y-1, 2: x+1 y+1, 3: x-1 y+1 in NDC), so that
  // P_world = O + z_view * D'  ("Reconstructing positions from the depth buffer pt. 2").
  vec4 ray_origin[4];
  vec4 ray_dir[4];  // D' has view-space z = +1, so it points back towards the eye
  // z_view = (B - z_ndc D) / (z_ndc C - A) with A=P[2][2], B=P[3][2], C=P[2][3], D=P[3][3].
  vec4 depth_params;
  vec4 camera_pos;      // xyz world eye, w: 1 for orthographic
  vec4 viewport;        // width, height, 1/width, 1/height
  vec4 ambient_sky;     // rgb radiance of the upper hemisphere
  vec4 ambient_ground;  // rgb radiance of the lower hemisphere
  vec4 background_top;  // backdrop gradient, linear rgb; w unused
  vec4 background_bottom;  // w unused
  vec4 tonemap;         // x exposure (multiplier); y, z, w unused
  ivec4 counts;         // x light count, y tonemap operator, z shadowed light, w stage (SR_STAGE_*)
  vec4 stage;           // xyz the stage's centre on its plane, w its radius (0: no stage)
  vec4 env;             // x intensity (0: no environment), y cos, z sin of its rotation about +Y, w SR_BACKGROUND_*
  ivec4 shading;        // x SR_SPECULAR_* (direct specular's lobe), y SR_BOUNCE_* (how ambient occlusion counts bounces),
                        // z the sample's index among the frame's jittered renders (aa): the noise seed, w unused
  ivec4 inputs;         // x SR_INPUT_*: the lighting inputs the frame's effects left; yzw unused
  vec4 stage_surface;   // x the stage's roughness, yzw its albedo (studio.cpp, stage.frag)
  vec4 bloom;           // x the bloom effect's strength (bloom_up.frag); yzw unused
  vec4 backdrop;        // x the environment image's intensity behind the scene (0: none; combine.glsl); yzw unused
  // The floor reflection's plane (renderer/effects/floor_reflection.cpp): xyz its unit normal,
  // towards the eye, w its offset (n.p = w on the plane). Zero in a frame that mirrors nothing.
  vec4 mirror_plane;
  // The mirror's roughness in its mirrored views (x; include/floor_reflection.glsl's blur); yzw unused.
  vec4 mirror_surface;
  // Per subsurface profile id (renderer/effects/sss.cpp), the back light it lets through
  // (lighting.glsl): tint x exp(-sigma thickness), Beer-Lambert. transmittance: rgb the tint, w
  // the material's thickness (world units; 0: thin); attenuation: rgb sigma per world unit (0:
  // none). The shadowed light's thickness is the shadow map's where it sees one.
  vec4 transmittance[SR_MAX_SSS_PROFILES];
  vec4 attenuation[SR_MAX_SSS_PROFILES];
  // rgb: the environment's irradiance / pi as spherical harmonics (EnvironmentLight::sh), where
  // the ibl effect's lookup runs inside the lighting (SR_INPUT_AMBIENT_CUBE); else unused.
  vec4 env_sh[9];
  ReflectionProbes probes;  // the probes effect's, where it runs (count.x 0: none)
};

// What the CPU computes from an environment (renderer/environment/environment.h's Lighting),
// times nothing: intensity and rotation are the frame's (FrameUniforms::env).
struct EnvironmentLight {
  vec4 sh[9];   // rgb: irradiance / pi as spherical harmonics (environment.glsl's sh9)
  vec4 sky;     // rgb: mean radiance above the horizon
  vec4 ground;  // rgb: below it
  vec4 maps;    // x the specular cube's mips, yzw the three maps' roughness
};

struct LightData {
  vec4 position_range;   // xyz world position, w range (0: infinite)
  vec4 direction_type;   // xyz direction the light travels, w SR_LIGHT_*
  vec4 color_intensity;  // rgb linear colour, w intensity (lux for directional, candela otherwise)
  vec4 spot;             // x cos(outer), y 1/(cos(inner)-cos(outer))
  // x which of the lighting's shadow inputs shadows the light (-1: none; 0: `shadow`, 1..3:
  // `shadow_1`..`shadow_3`; studio.h's shadow_slots); y, z the sin and cos of a directional light's
  // angular radius (its disk, for the specular lobe: brdf.glsl); w unused.
  vec4 shadow_disk;
};
#define SR_MAX_SHADOWED_LIGHTS 4

// One shadowed light's lookup (renderer/effects/shadows.cpp, shaders/shadows_lookup.comp). Every
// map reverses its linear depth: z = 1 - d, d the distance from the light's near plane along its
// axis over the depth range. One pass looks up every slot's light (issue 40).
struct ShadowLight {
  mat4 light;     // world to the light's clip space: xy in [-1, 1] (w: the distance along a spot light's axis)
  vec4 params;    // x normal offset (texels), y depth bias (texels), z filter radius (texels),
                  // w texel size (world units; a spot light's: per unit of distance)
  vec4 to_light;  // xyz unit vector towards a directional light, a spot light's position; w the depth range (world)
  vec4 soft;      // x penumbra diameter (texels) per unit of d between occluder and receiver (a spot light's:
                  // 2 radius / texel size), y the search area and largest penumbra (diameter, texels),
                  // z MIN_VARIANCE (d^2 units), w a spot light's near plane distance
};
struct ShadowLights {
  ShadowLight light[SR_MAX_SHADOWED_LIGHTS];  // by slot (studio.h's shadow_slots)
};

// The bounce effect's irradiance probes (renderer/effects/irradiance_grid.h): a grid of probes
// over the scene and the stage, each the L1 spherical harmonics of the light it receives from
// surfaces (rays that meet nothing are the environment's, which the ibl effect and the occlusion
// count), and the mean and mean square of the distance its rays travel, in an octahedral map of
// SR_GRID_OCT^2 texels for DDGI's Chebyshev visibility (Majercik et al. 2019). The buffer holds
// this header, then per probe 3 vec4 (r, g, b: L00, L1-1, L10, L11), then per probe
// SR_GRID_OCT^2 vec4 (x mean distance, y mean square, zw unused).
#define SR_GRID_OCT 8
struct IrradianceGrid {
  vec4 origin;   // xyz the first probe, w the bias along the normal and the view (world units)
  vec4 spacing;  // xyz between neighbouring probes; w unused
  ivec4 counts;  // xyz probes along each axis, w 1: weigh by visibility (0: the test's leak)
};

// One glow sprite (renderer/effects/glow.cpp, shaders/glow.vert): its push constants.
struct GlowSprite {
  vec4 position_size;     // xyz world centre, w the sprite's radius (world units)
  vec4 radiance_radius;   // rgb linear radiance at the centre, w the occluded core's radius (world)
  ivec4 taps;             // x depth taps over the core (0: every texel of it, the reference)
};

// The scene's subsurface profiles (renderer/effects/sss.cpp; scene.h's SubsurfaceProfile), after
// Helix's ExtendedMaterialProfile. The G-buffer's normal.w holds a pixel's id; 0: none.
struct SubsurfaceProfile {
  vec4 blends[SR_MAX_SSS_GAUSSIANS];  // rgb: each Gaussian's share per channel
  vec4 exponents;      // -1 / (2 variance) per Gaussian, the variance in world units^2; 0: unused
  vec4 original;       // rgb: the unblurred share, 1 less the blends; w: the widest sigma, world units
};
struct SubsurfaceProfiles {
  ivec4 count;  // x: Gaussians of the widest profile (0: nothing scatters)
  SubsurfaceProfile profile[SR_MAX_SSS_PROFILES];
};

struct MaterialUniforms {
  vec4 base_color_factor;
  vec4 emissive;         // rgb emissiveFactor * emissive_strength, w KHR_materials_specular's factor (the dielectric F90)
  vec4 params;           // x metallic, y roughness, z alpha cutoff, w normal scale
  vec4 params2;          // x occlusion strength, y alpha mode, z double sided, w reflectivity
  ivec4 uv_set_a;        // texCoord set of base colour, metallic-roughness, normal, occlusion
  ivec4 uv_set_b;        // x texCoord set of emissive, y bit mask of bound textures, z material index
  ivec4 uv_set_c;        // texCoord set of clearcoat, clearcoat roughness, clearcoat normal
  vec4 coat;             // x clearcoat factor, y clearcoat roughness, z clearcoat normal scale, w 1: car paint
  vec4 flakes;           // car paint: x density, y 1 / size (world), z flake roughness, w flip strength
  vec4 flake_color;      // rgb: the flakes' F0
  vec4 flip_color;       // rgb: the base colour at grazing angles
  vec4 transmission;     // x transmission factor, y volume thickness, z attenuation distance (0: none), w glow power (0: none)
  vec4 attenuation;      // rgb: the volume's attenuation colour
  ivec4 uv_set_d;        // texCoord set of sheen colour, sheen roughness
  vec4 sheen;            // rgb KHR_materials_sheen's sheenColorFactor, a its sheenRoughnessFactor
  vec4 subsurface;       // x the subsurface profile's id (0: none), y translucency (back light let through)
  vec4 uv_xform[SR_MAX_UV_SLOTS * 2];  // KHR_texture_transform per slot: two rows of a 2x3 affine
};

#ifdef __cplusplus
static_assert(sizeof(FrameUniforms) % 16 == 0);
static_assert(sizeof(LightData) == 80);
static_assert(sizeof(MaterialUniforms) % 16 == 0);
static_assert(sizeof(EnvironmentLight) == 192);
static_assert(sizeof(GlowSprite) == 48);
static_assert(sizeof(ReflectionProbes) == 16 + 48 * SR_MAX_PROBES);
static_assert(sizeof(IrradianceGrid) == 48);
static_assert(sizeof(SubsurfaceProfile) == 16 * (SR_MAX_SSS_GAUSSIANS + 2));
}  // namespace showroom::gpu
#endif
