#!/usr/bin/env bash
# Benchmark (not CI): gpu-reflect against a peer, Mitsuba 3's `prb` integrator with Adam, on the
# same capture, on one machine, in one run. Prints both curves (ρd RMSE against wall time) and
# the ratios, and draws them (WORK/peer.png).
#
#   bash benches/mitsuba/peer.sh [WORK_DIR]        (default target/mitsuba-peer)
#   PEER_STEPS=400 PEER_BATCH=4 PEER_SPP=8 PEER_LR=0.005   the peer's schedule (these defaults)
#   PEER_SYNTH="--size 64 --image 96 --spp 128 --noise 0.005"   the capture's recipe (this default)
#   PEER_CAMERAS=mid,a   keep only these stations and their rigs (default: all three)
#
# The capture is the glossy fold of the demo (gpu-reflect's CPU path tracer; by default 96²
# images, 180 shots; the speed-issue's capture is PEER_SYNTH="--size 90 --image 256 --spp 128
# --noise 0.005" PEER_CAMERAS=mid,a: 256² images, 120 shots). gpu-reflect runs with the planner's
# lights (`--lights plan`, as the figures in docs/benchmarks.md were measured; its default now
# uses every light) and otherwise its defaults (it stops by itself) and, for its curve, stopped after
# 1, 2, 3, 5 and 8 iterations, each timed from the start of its process. The peer starts from
# uniform maps (ρd 0.5, ρs 0.05, α 0.2) and sees every shot; both are scored over the texels
# gpu-reflect measured ρd on (status 128 or 255). Needs python3-venv, PyPI once, and libLLVM ≥ 16
# for Mitsuba's LLVM variant (Debian 12: apt-get install libllvm19).
set -euo pipefail
cd "$(dirname "$0")/../.."
work="${1:-target/mitsuba-peer}"
mkdir -p "$work"
venv="target/mitsuba-venv"
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/pip" install -q mitsuba numpy matplotlib
llvm="$(ls /usr/lib/x86_64-linux-gnu/libLLVM-*.so 2>/dev/null | sort -V | tail -1 || true)"
export DRJIT_LIBLLVM_PATH="${DRJIT_LIBLLVM_PATH:-$llvm}"
py="$venv/bin/python"
cargo build --release --locked -q
bin=./target/release/gpu-reflect
cap="$work/capture"
if [ ! -f "$cap/capture.json" ]; then
  # shellcheck disable=SC2086
  "$bin" -q synth fold-glossy --out "$cap" ${PEER_SYNTH:---size 64 --image 96 --spp 128 --noise 0.005}
  if [ -n "${PEER_CAMERAS:-}" ]; then
    # Drop the other stations, their shots and the lights only they were shot under.
    "$py" - "$cap/capture.json" "$PEER_CAMERAS" <<'PY'
import json, sys
path, keep = sys.argv[1], sys.argv[2].split(",")
cap = json.load(open(path))
missing = [c for c in keep if c not in cap["cameras"]]
if missing:
    sys.exit(f"{path}: no camera {', '.join(missing)} (it has {', '.join(cap['cameras'])})")
cap["cameras"] = {k: v for k, v in cap["cameras"].items() if k in keep}
shots = [s for s in cap["shots"] if s["camera"] in keep]
used = sorted({s["light"] for s in shots})
index = {old: new for new, old in enumerate(used)}
cap["lights"] = [cap["lights"][i] for i in used]
for s in shots:
    s["light"] = index[s["light"]]
cap["shots"] = shots
json.dump(cap, open(path, "w"), indent=2)
print(f"{path}: kept cameras {', '.join(keep)}: {len(shots)} shots, {len(used)} lights")
PY
  fi
fi
: > "$work/ours.txt"
for k in 1 2 3 5 8 default; do
  args=(--lights plan)
  [ "$k" = default ] || args+=(--iterations "$k" --stop-window 0)
  rm -rf "$work/ours-$k"
  t0=$(date +%s%N)
  "$bin" -q estimate "$cap" --out "$work/ours-$k" "${args[@]}" > /dev/null
  t1=$(date +%s%N)
  echo "$k $(( (t1 - t0) / 1000000 ))" >> "$work/ours.txt"
done
"$py" - "$work" <<'PY'
import os, sys
import mitsuba as mi, numpy as np
mi.set_variant("scalar_rgb")
work = sys.argv[1]
status = np.array(mi.Bitmap(f"{work}/ours-default/status.png")).reshape(-1)
h = w = int(round(len(status) ** 0.5))
np.save(f"{work}/mask.npy", (status >= 128).reshape(h, w))
os.makedirs(f"{work}/start", exist_ok=True)
for name, v in (("diffuse", 0.5), ("specular", 0.05), ("roughness", 0.2)):
    mi.Bitmap(np.full((h, w, 3), v, dtype=np.float32)).write(f"{work}/start/{name}.exr")
PY
rm -rf "$work/scene"
"$bin" -q export "$cap" --estimate "$work/start" --mitsuba "$work/scene"
"$py" benches/mitsuba/peer.py "$work/scene" "$cap" --mask "$work/mask.npy" \
  --steps "${PEER_STEPS:-400}" --batch "${PEER_BATCH:-4}" --spp "${PEER_SPP:-8}" --lr "${PEER_LR:-0.005}" \
  --out "$work/peer.csv"
"$py" benches/mitsuba/summarise.py "$work"
