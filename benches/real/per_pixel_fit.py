#!/usr/bin/env python3
"""The per-pixel baselines of docs/real-photographs.md on the DiLiGenT ball and on its
look-alike (`gpu-reflect synth plastic-ball --rig ../shared/real/diligent-ball`), independent of
gpu-reflect's code: per pixel, with the true normals of the sphere, ρd (RGB) by linear least
squares under one Ward lobe shared by every pixel (grid-searched, then refined), or ρd alone
(Lambert); scored on the held-out lights of an estimate's report.json (`--holdout`) as the tool
scores: √(Σ(render − photo)² / Σ photo²) over unclipped pixels inside the sphere. Fitted on the
estimate's lights, on every fitting light, and on every light held out ones included: the last is
Ward's floor on these photographs (the best one lobe with per-pixel ρd can do on them).

    pip install numpy OpenEXR
    python3 benches/real/per_pixel_fit.py CAPTURE ESTIMATE/report.json [RELIT_DIR]

The sphere (radius 5 cm at the origin, seen from +z) is placed in the image by the capture's
camera. RELIT_DIR (from `gpu-reflect render ... --shots`) is scored over the same pixels too.
"""
import json, os, sys
import numpy as np
import OpenEXR

root, report = sys.argv[1], json.load(open(sys.argv[2]))
relit_dir = sys.argv[3] if len(sys.argv) > 3 else None
cap = json.load(open(os.path.join(root, "capture.json")))
held = set(report["holdout"]["lights"])
used = set(report["lights"])
# The camera looks down −z from (ox, oy, dist) at the sphere's plane: the centre and radius of
# the sphere in pixels (pixel i covers [i, i + 1)).
(cam,) = cap["cameras"].values()
W = cam["width"]
ox, oy, dist = cam["origin"]
f = 0.5 * cam["height"] / np.tan(np.radians(cam["fov_y_deg"]) / 2)
cx, cy, r = 0.5 * W - ox * f / dist, 0.5 * cam["height"] + oy * f / dist, 0.05 * f / dist
ys, xs = np.mgrid[0:W, 0:W] + 0.5
nx, ny = (xs - cx) / r, -(ys - cy) / r
inside = nx**2 + ny**2 < 1
n = np.stack([nx, ny, np.sqrt(np.clip(1 - nx**2 - ny**2, 0, 1))], -1)
level = 0.999 * cap["saturation"]


def read(path):
    ch = OpenEXR.File(path).channels()
    if "RGB" in ch:
        return np.array(ch["RGB"].pixels, dtype=np.float64)
    return np.stack([np.array(ch[c].pixels, dtype=np.float64) for c in "RGB"], -1)


shots = []
for s in cap["shots"]:
    light = cap["lights"][s["light"]]
    p, intensity = np.array(light["position"]), np.array(light["intensity"])
    d = np.linalg.norm(p)
    wi, wo = p / d, np.array([0.0, 0.0, 1.0])
    img = read(os.path.join(root, s["image"]))
    ci, co = n @ wi, n[..., 2]
    h = (wi + wo) / np.linalg.norm(wi + wo)
    ch = np.clip(n @ h, 1e-6, 1)
    tan2 = (1 - ch**2) / ch**2
    k = np.where((ci > 0) & (co > 0), 1 / (4 * np.pi * np.sqrt(np.clip(ci * co, 1e-9, None))), 0)
    e = intensity[None, None, :] / d**2 * np.clip(ci, 0, None)[..., None]
    ok = inside & (ci > 0) & (img.max(-1) < level) & (img.min(-1) > 0)
    shots.append(dict(s=s, img=img, e=e, tan2=tan2, k=k, ok=ok))


def lobe(sh, rho_s, alpha):
    return rho_s * (sh["k"] * np.exp(-sh["tan2"] / alpha**2) / alpha**2)[..., None] * sh["e"]


def fit(fitting, rho_s, alpha):
    num, den = np.zeros((W, W, 3)), np.zeros((W, W, 3))
    for sh in fitting:
        x = sh["e"] / np.pi
        m = sh["ok"][..., None]
        num += np.where(m, x * (sh["img"] - lobe(sh, rho_s, alpha)), 0)
        den += np.where(m, x * x, 0)
    rho_d = num / np.maximum(den, 1e-12)
    sse = sum(np.where(sh["ok"][..., None], (rho_d * sh["e"] / np.pi + lobe(sh, rho_s, alpha) - sh["img"]) ** 2, 0).sum() for sh in fitting)
    return rho_d, sse


def score(pairs):
    num = den = 0.0
    for sh, render in pairs:
        m = sh["ok"][..., None]
        num += np.where(m, (render - sh["img"]) ** 2, 0).sum()
        den += np.where(m, sh["img"] ** 2, 0).sum()
    return np.sqrt(num / den)


def best_lobe(fitting):
    """The (ρs, α) of least fitting error: a log grid, then a finer one around its best."""
    grid = [(rs, a) for rs in np.geomspace(0.004, 0.1, 11) for a in np.geomspace(0.015, 0.15, 11)]
    _, rs, a = min((fit(fitting, rs, a)[1], rs, a) for rs, a in grid)
    for step in (1.15, 1.04):
        grid = [(rs * step**i, a * step**j) for i in (-2, -1, 0, 1, 2) for j in (-2, -1, 0, 1, 2)]
        _, rs, a = min((fit(fitting, rs, a)[1], rs, a) for rs, a in grid)
    return rs, a


test = [sh for sh in shots if sh["s"]["light"] in held]
for name, fitting in [("the estimate's lights", [sh for sh in shots if sh["s"]["light"] in used]),
                      ("every fitting light", [sh for sh in shots if sh["s"]["light"] not in held]),
                      ("every light, held-out ones too (Ward's floor)", shots)]:
    rs, a = best_lobe(fitting)
    rho_d, _ = fit(fitting, rs, a)
    ward = score([(sh, rho_d * sh["e"] / np.pi + lobe(sh, rs, a)) for sh in test])
    rho_l, _ = fit(fitting, 0.0, 0.04)
    lambert = score([(sh, rho_l * sh["e"] / np.pi) for sh in test])
    print(f"{name} ({len(fitting)}): per-pixel rho_d + one Ward lobe ({rs:.4f}, {a:.4f}) {100 * ward:.2f}%, per-pixel Lambert {100 * lambert:.2f}%")
if relit_dir:
    pairs = [(sh, read(os.path.join(relit_dir, os.path.basename(sh["s"]["image"])))) for sh in test]
    print(f"the estimate's relit images over the same pixels: {100 * score(pairs):.2f}%")
