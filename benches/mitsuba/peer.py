"""The peer: Mitsuba 3's `prb` integrator with Adam recovering the Ward maps of a capture that
`gpu-reflect export --mitsuba` wrote (the scene's maps are the starting guess).

    python peer.py SCENE_DIR CAPTURE_DIR --mask MASK.npy [--steps 400] [--batch 4] [--spp 8]
                   [--lr 0.005] [--every 20] [--out curve.csv]

Each step renders `batch` random shots of the capture at `spp` samples per pixel, takes the L2
loss against their images and steps Adam on the three textures (ρd RGB, ρs, α), clamped to their
ranges. Every `every` steps it writes the wall time since the start (scene loading included) and
the ρd RMSE against the capture's truth over the texels of MASK (a boolean texel array) to OUT.
"""

import argparse
import csv
import json
import os
import sys
import time

import drjit as dr
import mitsuba as mi
import numpy as np


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scene")
    ap.add_argument("capture")
    ap.add_argument("--mask", required=True)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--batch", type=int, default=4)
    ap.add_argument("--spp", type=int, default=8)
    # Of 0.02, 0.01 and 0.005 tried on the demo's fold, 0.005 reached the lowest ρd error: the
    # larger steps reach 0.04 sooner and then drift as the noisy gradients move ρs and α.
    ap.add_argument("--lr", type=float, default=0.005)
    ap.add_argument("--every", type=int, default=20)
    ap.add_argument("--out", default="peer_curve.csv")
    args = ap.parse_args()
    start = time.time()
    mi.set_variant("llvm_ad_rgb")
    sys.path.insert(0, args.scene)
    import ward

    ward.register()
    shots = json.load(open(os.path.join(args.scene, "shots.json")))
    cap = json.load(open(os.path.join(args.capture, "capture.json")))
    scene = mi.load_file(os.path.join(args.scene, "scene.xml"), light=str(shots[0]["light"]), max_depth="8")
    integrator = mi.load_dict({"type": "prb", "max_depth": 8})
    params = mi.traverse(scene)
    keys = {name: next(k for k in params.keys() if k.endswith(f"{name}.data")) for name in ("diffuse", "specular", "roughness")}
    emitter = next(k for k in params.keys() if k.endswith("position"))
    intensity = next(k for k in params.keys() if k.endswith("intensity.value"))
    sensors = {s.id(): s for s in scene.sensors()}
    refs = {}

    def reference(i):
        if i not in refs:
            bmp = mi.Bitmap(os.path.join(args.capture, shots[i]["image"]))
            refs[i] = mi.TensorXf(np.array(bmp.convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.Float32, False)))
        return refs[i]

    truth = np.array(mi.Bitmap(os.path.join(args.capture, "truth", "diffuse.exr")).convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.Float32, False))
    mask = np.load(args.mask)
    opt = mi.ad.Adam(lr=args.lr)
    for name, key in keys.items():
        opt[key] = params[key]
    params.update(opt)
    rng = np.random.default_rng(1)
    rows = []

    def record(step):
        rd = np.array(params[keys["diffuse"]]).reshape(truth.shape)
        rmse = float(np.sqrt(((rd - truth)[mask] ** 2).mean()))
        rows.append({"step": step, "seconds": time.time() - start, "rho_d_rmse": rmse, "loss": loss_now[0]})
        print(f"step {step}: {time.time() - start:.1f} s, ρd RMSE {rmse:.4f}, loss {loss_now[0]:.3g}", flush=True)

    loss_now = [float("nan")]
    record(0)
    for step in range(1, args.steps + 1):
        loss_total = 0.0
        for b in range(args.batch):
            i = int(rng.integers(len(shots)))
            light = cap["lights"][shots[i]["light"]]
            params[emitter] = mi.Point3f(*light["position"])
            params[intensity] = mi.Color3f(*light["intensity"])
            params.update()
            img = mi.render(scene, params, sensor=sensors[shots[i]["camera"]], integrator=integrator, spp=args.spp, seed=step * args.batch + b)
            loss = dr.mean(dr.square(img - reference(i)), axis=None)
            dr.backward(loss)
            loss_total += float(np.array(loss).reshape(-1)[0])
        loss_now[0] = loss_total / args.batch
        opt.step()
        opt[keys["diffuse"]] = dr.clip(opt[keys["diffuse"]], 0.0, 0.98)
        opt[keys["specular"]] = dr.clip(opt[keys["specular"]], 0.0, 1.0)
        opt[keys["roughness"]] = dr.clip(opt[keys["roughness"]], 0.01, 1.0)
        params.update(opt)
        if step % args.every == 0 or step == args.steps:
            record(step)
    with open(args.out, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["step", "seconds", "rho_d_rmse", "loss"])
        w.writeheader()
        w.writerows(rows)


if __name__ == "__main__":
    main()
