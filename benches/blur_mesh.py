#!/usr/bin/env python3
"""A photogrammetry-like mesh from a one-vertex-per-pixel depth mesh (as the DiLiGenT captures'
mesh.obj): each vertex's depth along its camera ray is blurred by a Gaussian of SIGMA pixels
over the image grid (mask-normalised: only the object's own pixels count), the triangles kept,
the normals left to the reader (face normals). Used to develop `estimate --normals` against a
smooth mesh whose fine shape is missing (docs/real-photographs.md).

usage: blur_mesh.py CAPTURE_DIR OUT_DIR [SIGMA]   (copies the capture, replaces mesh.obj)
"""
import json, math, os, shutil, sys

src, dst = sys.argv[1], sys.argv[2]
sigma = float(sys.argv[3]) if len(sys.argv) > 3 else 4.0
if os.path.exists(dst):
    sys.exit(f"{dst} exists")
shutil.copytree(src, dst, ignore=shutil.ignore_patterns("mesh.obj"))
cap = json.load(open(os.path.join(src, "capture.json")))
cam = next(iter(cap["cameras"].values()))
R = [row[:3] for row in cam["world_to_camera"]]
T = [row[3] for row in cam["world_to_camera"]]
k = cam["intrinsics"]
W, H = cam["width"], cam["height"]

lines = open(os.path.join(src, cap["mesh"])).read().splitlines()
verts = []
for l in lines:
    if l.startswith("v "):
        verts.append([float(x) for x in l.split()[1:4]])
# Camera coordinates and pixel of every vertex.
cams, pix = [], {}
for i, v in enumerate(verts):
    c = [sum(R[r][j] * v[j] for j in range(3)) + T[r] for r in range(3)]
    cams.append(c)
    px = k["fx"] * c[0] / c[2] + k["cx"] - 0.5
    py = k["fy"] * c[1] / c[2] + k["cy"] - 0.5
    # One vertex per pixel, at the same offset in each (the DiLiGenT meshes' is 1/3).
    key = (math.floor(px), math.floor(py))
    if key in pix:
        sys.exit(f"vertex {i + 1} shares pixel {key} with vertex {pix[key] + 1}: not one vertex per pixel")
    pix[key] = i
depth = {key: cams[i][2] for key, i in pix.items()}
r = int(math.ceil(3 * sigma))
g = [math.exp(-0.5 * (d / sigma) ** 2) for d in range(-r, r + 1)]
# Separable, mask-normalised: rows then columns, carrying weight sums.
def blur(values, axis):
    out = {}
    for (x, y) in values:
        num = den = 0.0
        for d in range(-r, r + 1):
            q = (x + d, y) if axis == 0 else (x, y + d)
            if q in values:
                w = g[d + r] * values[q][1]
                num += g[d + r] * values[q][0]
                den += w
        out[(x, y)] = (num, den)
    return out
# values: (weighted sum, weight) pairs; start with (z, 1).
vals = {key: (z, 1.0) for key, z in depth.items()}
vals = blur(vals, 0)
vals = blur(vals, 1)
out = []
for l in lines:
    if l.startswith("v "):
        continue
    if l.startswith("vn "):
        continue
    if l.startswith("f "):
        out.append("f " + " ".join("/".join(p.split("/")[:2]) for p in l.split()[1:]))
    elif not l.startswith("v "):
        out.append(l)
vlines = []
for i, c in enumerate(cams):
    px = k["fx"] * c[0] / c[2] + k["cx"] - 0.5
    py = k["fy"] * c[1] / c[2] + k["cy"] - 0.5
    n, d = vals[(math.floor(px), math.floor(py))]
    zb = n / d
    s = zb / c[2]
    cb = [c[0] * s, c[1] * s, zb]
    # Back to world: X = R^T (x_c - t).
    w = [sum(R[j][m] * (cb[j] - T[j]) for j in range(3)) for m in range(3)]
    vlines.append("v %.8f %.8f %.8f" % tuple(w))
# Keep the header comments first, then vertices, then the rest.
head = [l for l in out if l.startswith("#")]
rest = [l for l in out if not l.startswith("#")]
open(os.path.join(dst, cap["mesh"]), "w").write("\n".join(head + [f"# depth blurred by a Gaussian of {sigma} px (benches/blur_mesh.py)"] + vlines + rest) + "\n")
print(f"{len(verts)} vertices, depth blurred by sigma {sigma} px into {dst}")
