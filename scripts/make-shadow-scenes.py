#!/usr/bin/env python3
"""Writes the shadow ladder's test scenes (docs/effects.md): make-shadow-scenes.py DIR
  DIR/plate.gltf:   a plate of side 1 at height 1 over a floor of side 8, a directional light
                    straight down, 10 degrees across (penumbrae 0.175 wide);
  DIR/stacked.gltf: the same floor and light, a plate of side 1 at 0.25 and one of side 0.6 at
                    1.5 over it (VSM's light bleeding).
As tests/test_shadows.cpp builds them, with a perspective camera from above and in front."""
import base64, json, math, os, struct, sys
def quad(half,y):
    return [(-half,y,half),(half,y,half),(half,y,-half),(-half,y,-half)]
def write(path, quads):
    buf=b''; accessors=[]; views=[]; meshes=[]; nodes=[]
    for q in quads:
        p=b''.join(struct.pack('<3f',*v) for v in q); n=b''.join(struct.pack('<3f',0,1,0) for v in q); i=struct.pack('<6H',0,1,2,0,2,3)+b'\0\0'
        for data,typ,ct,cnt,mn,mx in ((p,'VEC3',5126,4,[min(v[k] for v in q) for k in range(3)],[max(v[k] for v in q) for k in range(3)]),(n,'VEC3',5126,4,None,None),(i,'SCALAR',5123,6,None,None)):
            views.append({'buffer':0,'byteOffset':len(buf),'byteLength':len(data) if ct!=5123 else 12}); buf+=data
            a={'bufferView':len(views)-1,'componentType':ct,'count':cnt,'type':typ}
            if mn: a['min']=mn;a['max']=mx
            accessors.append(a)
        k=len(accessors)
        meshes.append({'primitives':[{'attributes':{'POSITION':k-3,'NORMAL':k-2},'indices':k-1}]})
        nodes.append({'mesh':len(meshes)-1})
    def facing(d):
        # quaternion rotating -Z to d
        d=[x/math.sqrt(sum(y*y for y in d)) for x in d]; f=[0,0,-1]
        c=[f[1]*d[2]-f[2]*d[1],f[2]*d[0]-f[0]*d[2],f[0]*d[1]-f[1]*d[0]]; w=1+sum(a*b for a,b in zip(f,d))
        if w<1e-6: return [1,0,0,0]
        q=c+[w]; l=math.sqrt(sum(x*x for x in q)); return [x/l for x in q]
    nodes.append({'rotation':facing([0,-1,0]),'translation':[0,3,0],'extensions':{'KHR_lights_punctual':{'light':0}}})
    eye=[0,3.2,4.0]; tgt=[0,0.3,0]; d=[t-e for t,e in zip(tgt,eye)]
    nodes.append({'camera':0,'rotation':facing(d),'translation':eye})
    g={'asset':{'version':'2.0'},'extensionsUsed':['KHR_lights_punctual'],
     'extensions':{'KHR_lights_punctual':{'lights':[{'type':'directional','intensity':3.0,'extras':{'showroom':{'angularDiameterDeg':10}}}]}},
     'scene':0,'scenes':[{'nodes':list(range(len(nodes)))}],'nodes':nodes,'meshes':meshes,'accessors':accessors,'bufferViews':views,
     'buffers':[{'byteLength':len(buf),'uri':'data:application/octet-stream;base64,'+base64.b64encode(buf).decode()}],
     'cameras':[{'type':'perspective','perspective':{'yfov':0.7,'znear':0.1,'zfar':50}}]}
    json.dump(g,open(path,'w'))

os.makedirs(sys.argv[1], exist_ok=True)
write(os.path.join(sys.argv[1], 'plate.gltf'), [quad(4, 0), quad(0.5, 1.0)])
write(os.path.join(sys.argv[1], 'stacked.gltf'), [quad(4, 0), quad(0.5, 0.25), quad(0.3, 1.5)])
