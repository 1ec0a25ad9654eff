"""Render shots of a scene that `gpu-reflect export --mitsuba DIR` wrote, with Mitsuba 3.

    pip install mitsuba
    python DIR/render.py --shot 0            # the first shot of shots.json
    python DIR/render.py --all --spp 256 --out renders

Each shot is written as OUT/<image stem>.exr: linear RGB radiance, as the capture's images and
`gpu-reflect render` hold them (pixels that see no surface are 0).
"""

import argparse
import json
import os
import sys


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    which = ap.add_mutually_exclusive_group(required=True)
    which.add_argument("--shot", type=int, help="index into shots.json")
    which.add_argument("--all", action="store_true", help="every shot")
    ap.add_argument("--spp", type=int, default=64, help="samples per pixel (default 64)")
    ap.add_argument("--max-depth", type=int, default=8, help="longest path (default 8)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--variant", default="llvm_ad_rgb", help="Mitsuba variant (default llvm_ad_rgb; scalar_rgb needs no LLVM)")
    ap.add_argument("--out", default=os.path.join(here, "renders"), help="output folder")
    args = ap.parse_args()

    import mitsuba as mi

    mi.set_variant(args.variant)
    sys.path.insert(0, here)
    import ward

    ward.register()
    with open(os.path.join(here, "shots.json")) as f:
        shots = json.load(f)
    if args.shot is not None and not 0 <= args.shot < len(shots):
        sys.exit(f"error: --shot {args.shot}: shots.json has shots 0 to {len(shots) - 1}")
    chosen = shots if args.all else [shots[args.shot]]
    os.makedirs(args.out, exist_ok=True)
    scenes = {}
    for shot in chosen:
        light = shot["light"]
        if light not in scenes:
            scenes[light] = mi.load_file(
                os.path.join(here, "scene.xml"), light=str(light), spp=str(args.spp), max_depth=str(args.max_depth)
            )
        scene = scenes[light]
        sensor = next(s for s in scene.sensors() if s.id() == shot["camera"])
        image = mi.render(scene, sensor=sensor, spp=args.spp, seed=args.seed)
        stem = os.path.splitext(os.path.basename(shot["image"]))[0]
        path = os.path.join(args.out, stem + ".exr")
        mi.Bitmap(image).write(path)
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
