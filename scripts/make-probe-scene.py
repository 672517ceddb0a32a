#!/usr/bin/env python3
"""Writes the reflection probe scene (docs/probes.md): make-probe-scene.py DIR
  DIR/room.gltf: a metal floor of roughness 0.15, a grey back wall with three emissive panels
  (red, green, white), two grey boxes on the floor, and one SHOWROOM_reflection_probe box around
  it all; 34 triangles. Measured from eye 0,1.6,5 towards 0,0.8,0 with stage=none.
No file of anyone else's: the geometry is generated here."""
import base64, json, os, struct, sys


def quad(corners, normal):
    """Two triangles over four corners in order, facing `normal`."""
    return [(c, normal) for c in corners], [0, 1, 2, 0, 2, 3]


def box(lo, hi):
    """A closed box's faces, facing out."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    faces = [([(x1, y0, z0), (x1, y1, z0), (x1, y1, z1), (x1, y0, z1)], (1, 0, 0)),
             ([(x0, y0, z1), (x0, y1, z1), (x0, y1, z0), (x0, y0, z0)], (-1, 0, 0)),
             ([(x0, y1, z0), (x0, y1, z1), (x1, y1, z1), (x1, y1, z0)], (0, 1, 0)),
             ([(x0, y0, z1), (x0, y0, z0), (x1, y0, z0), (x1, y0, z1)], (0, -1, 0)),
             ([(x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)], (0, 0, 1)),
             ([(x1, y0, z0), (x0, y0, z0), (x0, y1, z0), (x1, y1, z0)], (0, 0, -1))]
    verts, idx = [], []
    for corners, n in faces:
        v, i = quad(corners, n)
        idx += [len(verts) + k for k in i]
        verts += v
    return verts, idx


def write(path):
    parts = []  # (vertices, indices, material)
    parts.append(quad([(-3, 0, 2), (3, 0, 2), (3, 0, -3), (-3, 0, -3)], (0, 1, 0)) + (0,))           # the floor
    parts.append(quad([(-3, 0, -3), (3, 0, -3), (3, 3, -3), (-3, 3, -3)], (0, 0, 1)) + (1,))          # the back wall
    for k, x in enumerate((-2.0, -0.5, 1.0)):                                                          # its panels
        parts.append(quad([(x, 1.0, -2.98), (x + 1.0, 1.0, -2.98), (x + 1.0, 2.2, -2.98), (x, 2.2, -2.98)], (0, 0, 1)) + (2 + k,))
    parts.append(box((-1.6, 0, -1.2), (-0.8, 0.8, -0.4)) + (1,))
    parts.append(box((0.6, 0, -0.6), (1.2, 1.2, 0.0)) + (1,))
    buf, views, accessors, meshes = b'', [], [], []
    for verts, idx, material in parts:
        pos = b''.join(struct.pack('<3f', *p) for p, _ in verts)
        nrm = b''.join(struct.pack('<3f', *n) for _, n in verts)
        ind = b''.join(struct.pack('<I', i) for i in idx)
        for data in (pos, nrm, ind):
            views.append({'buffer': 0, 'byteOffset': len(buf), 'byteLength': len(data)})
            buf += data
        a = len(accessors)
        accessors += [{'bufferView': len(views) - 3, 'componentType': 5126, 'count': len(verts), 'type': 'VEC3',
                       'min': [min(p[i] for p, _ in verts) for i in range(3)], 'max': [max(p[i] for p, _ in verts) for i in range(3)]},
                      {'bufferView': len(views) - 2, 'componentType': 5126, 'count': len(verts), 'type': 'VEC3'},
                      {'bufferView': len(views) - 1, 'componentType': 5125, 'count': len(idx), 'type': 'SCALAR'}]
        meshes.append({'primitives': [{'attributes': {'POSITION': a, 'NORMAL': a + 1}, 'indices': a + 2, 'material': material}]})
    def emitter(rgb):
        return {'pbrMetallicRoughness': {'baseColorFactor': [0, 0, 0, 1], 'metallicFactor': 0}, 'emissiveFactor': rgb,
                'extensions': {'KHR_materials_emissive_strength': {'emissiveStrength': 3.0}}}
    materials = [{'pbrMetallicRoughness': {'baseColorFactor': [0.9, 0.9, 0.9, 1], 'metallicFactor': 1, 'roughnessFactor': 0.15}},
                 {'pbrMetallicRoughness': {'baseColorFactor': [0.5, 0.5, 0.5, 1], 'metallicFactor': 0, 'roughnessFactor': 0.7}},
                 emitter([1, 0.1, 0.05]), emitter([0.1, 1, 0.2]), emitter([1, 1, 1])]
    nodes = [{'mesh': m} for m in range(len(meshes))]
    nodes.append({'extensions': {'SHOWROOM_reflection_probe': {'center': [0, 1.5, -0.5], 'extents': [3, 1.5, 2.5]}}})
    g = {'asset': {'version': '2.0', 'generator': 'showroom scripts/make-probe-scene.py'},
         'extensionsUsed': ['KHR_materials_emissive_strength', 'SHOWROOM_reflection_probe'], 'scene': 0,
         'scenes': [{'nodes': list(range(len(nodes)))}], 'nodes': nodes, 'meshes': meshes, 'materials': materials,
         'accessors': accessors, 'bufferViews': views,
         'buffers': [{'byteLength': len(buf), 'uri': 'data:application/octet-stream;base64,' + base64.b64encode(buf).decode()}]}
    json.dump(g, open(path, 'w'))


os.makedirs(sys.argv[1], exist_ok=True)
write(os.path.join(sys.argv[1], 'room.gltf'))
