"""The peer benchmark's figures: both curves (ρd RMSE against wall time), the time gpu-reflect
takes to reach the peer's final accuracy and to stop by itself, each as a share of the peer's
time, and the picture WORK/peer.png.

    python summarise.py WORK
"""

import csv
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import mitsuba as mi
import numpy as np

mi.set_variant("scalar_rgb")


def rgb(path):
    return np.array(mi.Bitmap(path).convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.Float32, False))


def main():
    work = sys.argv[1]
    mask = np.load(f"{work}/mask.npy")
    truth = rgb(f"{work}/capture/truth/diffuse.exr")
    ours = []
    for line in open(f"{work}/ours.txt"):
        k, ms = line.split()
        rd = rgb(f"{work}/ours-{k}/diffuse.exr")
        its = len(json.load(open(f"{work}/ours-{k}/report.json"))["residuals"])
        ours.append({"run": k, "iterations": its, "seconds": int(ms) / 1000, "rho_d_rmse": float(np.sqrt(((rd - truth)[mask] ** 2).mean()))})
    peer = [{k: float(v) for k, v in row.items()} for row in csv.DictReader(open(f"{work}/peer.csv"))]
    final = peer[-1]
    best = min(peer, key=lambda p: p["rho_d_rmse"])
    default = next(o for o in ours if o["run"] == "default")
    reach = min((o["seconds"] for o in ours if o["rho_d_rmse"] <= final["rho_d_rmse"]), default=None)
    reach_best = min((o["seconds"] for o in ours if o["rho_d_rmse"] <= best["rho_d_rmse"]), default=None)
    summary = {
        "peer": {"steps": int(final["step"]), "seconds": final["seconds"], "rho_d_rmse": final["rho_d_rmse"]},
        "peer_best": {"step": int(best["step"]), "seconds": best["seconds"], "rho_d_rmse": best["rho_d_rmse"]},
        "reach_peer_best_seconds": reach_best,
        "reach_best_ratio": reach_best / best["seconds"] if reach_best else None,
        "gpu_reflect_default": default,
        "gpu_reflect_runs": ours,
        "reach_peer_final_seconds": reach,
        "reach_ratio": reach / final["seconds"] if reach else None,
        "default_stop_ratio": default["seconds"] / final["seconds"],
    }
    json.dump(summary, open(f"{work}/summary.json", "w"), indent=2)
    print(json.dumps(summary, indent=2))
    fig, ax = plt.subplots(figsize=(7.2, 4.2), dpi=100)
    ax.plot([p["seconds"] for p in peer], [p["rho_d_rmse"] for p in peer], "o-", color="#1f77b4", ms=3, label="Mitsuba 3 prb + Adam")
    runs = sorted((o for o in ours if o["run"] != "default"), key=lambda o: o["seconds"])
    ax.plot([o["seconds"] for o in runs], [o["rho_d_rmse"] for o in runs], "s-", color="#2ca02c", ms=4, label="gpu-reflect, stopped after 1, 2, 3, 5, 8 iterations")
    ax.plot([default["seconds"]], [default["rho_d_rmse"]], "*", color="#d62728", ms=14, label=f"gpu-reflect at its defaults (stopped by itself, {default['iterations']} iterations)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("wall time (s), same machine, same run")
    ax.set_ylabel("ρd RMSE over measured texels")
    ax.set_title("Speed to accuracy: gpu-reflect against Mitsuba 3")
    ax.grid(True, which="both", color="#eeeeee")
    ax.legend(fontsize=9)
    fig.tight_layout()
    fig.savefig(f"{work}/peer.png")


if __name__ == "__main__":
    main()
