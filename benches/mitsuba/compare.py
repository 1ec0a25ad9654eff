"""Relative RMSE and mean ratio of images against a reference, over every pixel the reference
sees surface in ("all") and over those whose 8 neighbours do too ("interior": there a pixel-area
integral, as Mitsuba's box filter takes it, and gpu-reflect's pixel-centre ray see the same).

    python compare.py REFERENCE.exr IMAGE.exr [IMAGE.exr ...]   (prints one JSON line per image)
"""

import json
import sys

import mitsuba as mi
import numpy as np

mi.set_variant("scalar_rgb")


def load(path):
    return np.array(mi.Bitmap(path).convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.Float32, False))


def main():
    ref = load(sys.argv[1])
    seen = ref.max(axis=2) > 0
    interior = seen.copy()
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            interior &= np.roll(np.roll(seen, dy, 0), dx, 1)
    for path in sys.argv[2:]:
        img = load(path)
        row = {"reference": sys.argv[1], "image": path}
        for name, mask in (("all", seen), ("interior", interior)):
            d = (img - ref)[mask]
            row[name] = {
                "pixels": int(mask.sum()),
                "rel_rmse": float(np.sqrt((d**2).sum() / (ref[mask] ** 2).sum())),
                "mean_ratio": float(img[mask].mean() / ref[mask].mean()),
            }
        print(json.dumps(row))


if __name__ == "__main__":
    main()
