#!/usr/bin/env python3
"""Writes the material showcase scene (docs/materials.md): make-material-scenes.py DIR
  DIR/materials.gltf: two rows of unit spheres on the stage, lit by the environment alone.
    Front row, as Khronos' ClearCoatTest arranges its first row: a rough red base (roughness
    0.7) with no coat, then KHR_materials_clearcoat of roughness 0, 0.3 and 0.6.
    Back row: SHOWROOM_materials_carpaint (red with silver flakes, flipping to violet), a
    polished gold metal, and a glass sphere (KHR_materials_transmission and _volume, green).
No file of anyone else's: the geometry is generated here."""
import json, os, sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from scene_geometry import sphere, sphere_buffers

def pbr(color, metallic, roughness, ext=None):
    m = {'pbrMetallicRoughness': {'baseColorFactor': color, 'metallicFactor': metallic, 'roughnessFactor': roughness}}
    if ext: m['extensions'] = ext
    return m

materials = [
    pbr([0.6, 0.02, 0.02, 1], 0, 0.7),
    pbr([0.6, 0.02, 0.02, 1], 0, 0.7, {'KHR_materials_clearcoat': {'clearcoatFactor': 1, 'clearcoatRoughnessFactor': 0.0}}),
    pbr([0.6, 0.02, 0.02, 1], 0, 0.7, {'KHR_materials_clearcoat': {'clearcoatFactor': 1, 'clearcoatRoughnessFactor': 0.3}}),
    pbr([0.6, 0.02, 0.02, 1], 0, 0.7, {'KHR_materials_clearcoat': {'clearcoatFactor': 1, 'clearcoatRoughnessFactor': 0.6}}),
    pbr([0.5, 0.01, 0.02, 1], 0, 0.45, {'SHOWROOM_materials_carpaint': {
        'flakeDensity': 0.2, 'flakeSize': 0.006, 'flakeRoughness': 0.3, 'flakeColor': [0.7, 0.7, 0.72],
        'flipColor': [0.25, 0.02, 0.3], 'flipStrength': 0.8}}),
    pbr([1.0, 0.78, 0.34, 1], 1, 0.15),
    pbr([1, 1, 1, 1], 0, 0.0, {'KHR_materials_transmission': {'transmissionFactor': 1},
                                'KHR_materials_volume': {'thicknessFactor': 0.5, 'attenuationDistance': 1.0, 'attenuationColor': [0.4, 0.9, 0.5]}}),
]
pos, idx = sphere()
views, accessors, buffers = sphere_buffers(pos, idx)
meshes = [{'primitives': [{'attributes': {'POSITION': 0, 'NORMAL': 1}, 'indices': 2, 'material': m}]} for m in range(len(materials))]
nodes = []
for i in range(4):
    nodes.append({'mesh': i, 'translation': [-3.3 + 2.2 * i, 1, 1.3]})
for i in range(3):
    nodes.append({'mesh': 4 + i, 'translation': [-2.2 + 2.2 * i, 1, -1.3]})
ext_used = sorted({k for m in materials for k in m.get('extensions', {})})
g = {'asset': {'version': '2.0', 'generator': 'showroom scripts/make-material-scenes.py'},
     'extensionsUsed': ext_used, 'scene': 0, 'scenes': [{'nodes': list(range(len(nodes)))}], 'nodes': nodes,
     'meshes': meshes, 'materials': materials, 'accessors': accessors, 'bufferViews': views,
     'buffers': buffers}
os.makedirs(sys.argv[1], exist_ok=True)
json.dump(g, open(os.path.join(sys.argv[1], 'materials.gltf'), 'w'))
