"""Renders one glTF in Blender Cycles for bench/cycles_compare (run by it):
  blender -b --factory-startup --python cycles_render.py -- SCENE.gltf OUT.exr SIZE SAMPLES BOUNCES SEED SKY SUN_DEG
The glTF importer with light units RAW (glTF lux stays W/m^2, candela W/sr), the glTF camera, a
uniform world of radiance SKY, suns of SUN_DEG degrees, a 1-pixel box filter, no denoising, no
clamping, no adaptive sampling, linear EXR. Materials named lambert_* become Lambert Diffuse
BSDFs (Principled v1's diffuse is Burley's, not Lambert's); the others stay the importer's
Principled BSDF with single-scattering GGX, the glTF model's own. Materials named
sss_<mean free path>_* become the Subsurface Scattering node's fixed-radius random walk."""
import math, sys
import numpy
numpy.bool = bool  # Blender 3.4's glTF importer uses the alias numpy 1.24 removed
import bpy

argv = sys.argv[sys.argv.index('--') + 1:]
scene_path, out, size, samples, bounces, seed, sky, sun_deg = argv[0], argv[1], int(argv[2]), int(argv[3]), int(argv[4]), int(argv[5]), float(argv[6]), float(argv[7])

bpy.ops.wm.read_factory_settings(use_empty=True)
import addon_utils
addon_utils.enable('io_scene_gltf2')
bpy.ops.import_scene.gltf(filepath=scene_path, convert_lighting_mode='RAW')
sc = bpy.context.scene
cams = [o for o in sc.objects if o.type == 'CAMERA']
if not cams: sys.exit('the scene has no camera')
sc.camera = cams[0]
for o in sc.objects:
    if o.type == 'LIGHT':
        if o.data.type == 'SUN': o.data.angle = math.radians(sun_deg)
        else: o.data.shadow_soft_size = 0.0
for m in bpy.data.materials:
    if not m.use_nodes: continue
    nt = m.node_tree
    p = next((n for n in nt.nodes if n.type == 'BSDF_PRINCIPLED'), None)
    if p is None: continue
    p.distribution = 'GGX'
    if m.name.startswith('sss_'):  # sss_<mean free path>_<n>: Cycles' fixed-radius random walk, no specular
        mfp = float(m.name.split('_')[1])
        d = nt.nodes.new('ShaderNodeSubsurfaceScattering')
        d.falloff = 'RANDOM_WALK_FIXED_RADIUS'
        col = p.inputs['Base Color'].default_value
        d.inputs['Color'].default_value = col
        d.inputs['Scale'].default_value = 1.0
        # Cycles 3.4 scales a fixed radius by 1 / (4 pi) and divides it by Chiang et al.'s
        # s(A) = 1.9 - A + 3.5 (A - 0.8)^2 for the extinction: the radius that gives this mean free path.
        d.inputs['Radius'].default_value = tuple(mfp * 4 * math.pi / (1.9 - a + 3.5 * (a - 0.8) ** 2) for a in col[:3])
        outn = next(n for n in nt.nodes if n.type == 'OUTPUT_MATERIAL')
        nt.links.new(d.outputs['BSSRDF'], outn.inputs['Surface'])
    elif m.name.startswith('lambert_'):
        d = nt.nodes.new('ShaderNodeBsdfDiffuse')
        d.inputs['Color'].default_value = p.inputs['Base Color'].default_value
        for link in list(nt.links):  # a base-colour texture drives the diffuse colour
            if link.to_socket == p.inputs['Base Color']: nt.links.new(link.from_socket, d.inputs['Color'])
        d.inputs['Roughness'].default_value = 0.0
        outn = next(n for n in nt.nodes if n.type == 'OUTPUT_MATERIAL')
        nt.links.new(d.outputs['BSDF'], outn.inputs['Surface'])
world = bpy.data.worlds.new('sky')
world.use_nodes = True
bg = world.node_tree.nodes['Background']
bg.inputs['Color'].default_value = (1, 1, 1, 1)
bg.inputs['Strength'].default_value = sky
sc.world = world
sc.render.engine = 'CYCLES'
c = sc.cycles
c.device = 'CPU'
c.samples = samples
c.seed = seed
c.use_adaptive_sampling = False
c.use_denoising = False
c.sample_clamp_direct = 0.0
c.sample_clamp_indirect = 0.0
c.max_bounces = bounces
c.diffuse_bounces = c.glossy_bounces = c.transmission_bounces = c.volume_bounces = bounces
c.transparent_max_bounces = 8
c.caustics_reflective = c.caustics_refractive = True
c.blur_glossy = 0.0
c.pixel_filter_type = 'BOX'
c.filter_width = 1.0
sc.render.resolution_x = sc.render.resolution_y = size
sc.render.resolution_percentage = 100
sc.render.film_transparent = False
sc.view_settings.view_transform = 'Standard'
sc.view_settings.look = 'None'
sc.view_settings.exposure = 0.0
sc.view_settings.gamma = 1.0
sc.render.image_settings.file_format = 'OPEN_EXR'
sc.render.image_settings.color_depth = '32'
sc.render.filepath = out
bpy.ops.render.render(write_still=True)
