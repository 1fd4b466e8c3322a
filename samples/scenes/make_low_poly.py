#!/usr/bin/env python3
"""Writes low_poly.obj beside this script: two low-poly UV spheres (10 segments, 6 rings),
the left one with smooth vertex normals, the right one with one normal per face. The
shadow-terminator and --smooth-normals pictures in docs/look.md are rendered from it.
Deterministic: the same bytes every run."""
import math
import os
def sphere(cx, segments=10, rings=6, r=1.0):
    pts=[]; 
    for i in range(rings+1):
        th=math.pi*i/rings
        for j in range(segments+1):
            ph=2*math.pi*j/segments
            n=(math.sin(th)*math.cos(ph), math.cos(th), math.sin(th)*math.sin(ph))
            pts.append(((cx+n[0]*r, n[1]*r, n[2]*r), n))
    tris=[]
    for i in range(rings):
        for j in range(segments):
            a=i*(segments+1)+j; b=a+segments+1
            tris += [(a, a+1, b), (a+1, b+1, b)]
    return pts, tris
out=["# two low-poly spheres: smooth normals (left), one normal per face (right)"]
vi=1; ni=1
def cross(a,b): return (a[1]*b[2]-a[2]*b[1], a[2]*b[0]-a[0]*b[2], a[0]*b[1]-a[1]*b[0])
def sub(a,b): return tuple(x-y for x,y in zip(a,b))
for cx, faceted in ((-1.2, False), (1.2, True)):
    pts, tris = sphere(cx)
    out.append("o %s" % ("faceted" if faceted else "smooth"))
    for p, n in pts: out.append("v %.6f %.6f %.6f" % p)
    if not faceted:
        for p, n in pts: out.append("vn %.6f %.6f %.6f" % n)
        for t in tris:
            if len({pts[k][0] for k in t}) < 3: continue
            out.append("f " + " ".join("%d//%d" % (vi+k, ni+k) for k in t))
        ni += len(pts)
    else:
        for t in tris:
            a,b,c=(pts[k][0] for k in t)
            n=cross(sub(b,a), sub(c,a)); l=math.sqrt(sum(x*x for x in n))
            if l == 0: continue
            out.append("vn %.6f %.6f %.6f" % tuple(x/l for x in n))
            out.append("f " + " ".join("%d//%d" % (vi+k, ni) for k in t)); ni += 1
    vi += len(pts)
path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "low_poly.obj")
with open(path, "w") as f:
    f.write("\n".join(out) + "\n")
print("wrote", path)
