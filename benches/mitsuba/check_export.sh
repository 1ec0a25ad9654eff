#!/usr/bin/env bash
# Benchmark (not CI): `gpu-reflect export --mitsuba` checked against Mitsuba 3 from pip.
#
# Synthesises the glossy fold with gpu-reflect's independent CPU path tracer, exports it with its
# truth maps as a Mitsuba scene (the Ward BSDF as a Python plugin), renders a few shots with
# Mitsuba and with `gpu-reflect render`, and compares each with the path-traced image.
#
#   bash benches/mitsuba/check_export.sh [WORK_DIR]     (default target/mitsuba-check)
#
# Needs python3-venv and network access to PyPI once. Mitsuba's LLVM variant needs libLLVM ≥ 16
# (Debian 12: apt-get install libllvm19); the newest libLLVM found is used.
set -euo pipefail
cd "$(dirname "$0")/../.."
work="${1:-target/mitsuba-check}"
spp_mitsuba="${SPP_MITSUBA:-4096}"
mkdir -p "$work"
venv="target/mitsuba-venv"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q mitsuba numpy
fi
llvm="$(ls /usr/lib/x86_64-linux-gnu/libLLVM-*.so 2>/dev/null | sort -V | tail -1 || true)"
export DRJIT_LIBLLVM_PATH="${DRJIT_LIBLLVM_PATH:-$llvm}"
cargo build --release --locked -q
bin=./target/release/gpu-reflect
rm -rf "$work/capture" "$work/mitsuba" "$work/ours"
"$bin" -q synth fold-glossy --out "$work/capture" --size 64 --image 48 --spp 512 --noise 0
"$bin" export "$work/capture" --estimate "$work/capture/truth" --mitsuba "$work/mitsuba"
# Four shots: one per 45 of the 180, so all three stations and lights across the rigs.
shots="0 45 90 135"
"$venv/bin/python" - "$work" $shots <<'PY'
import json, sys
work, picks = sys.argv[1], [int(s) for s in sys.argv[2:]]
cap = json.load(open(f"{work}/capture/capture.json"))
json.dump({"cameras": cap["cameras"], "lights": cap["lights"], "shots": [cap["shots"][i] for i in picks]},
          open(f"{work}/shots.json", "w"))
PY
t0=$(date +%s%N)
"$bin" -q render "$work/capture" --params "$work/capture/truth" --shots "$work/shots.json" --out "$work/ours" --photons 4000000
t1=$(date +%s%N)
for s in $shots; do
  "$venv/bin/python" "$work/mitsuba/render.py" --shot "$s" --spp "$spp_mitsuba" --out "$work/mitsuba/renders" > /dev/null
done
t2=$(date +%s%N)
echo "gpu-reflect render: $(( (t1 - t0) / 1000000 )) ms for 4 shots (4 M photon paths per light); Mitsuba 3 (${spp_mitsuba} spp): $(( (t2 - t1) / 1000000 )) ms"
for s in $shots; do
  img=$("$venv/bin/python" -c "import json,sys,os; print(os.path.basename(json.load(open('$work/capture/capture.json'))['shots'][$s]['image']))")
  stem="${img%.*}"
  "$venv/bin/python" benches/mitsuba/compare.py "$work/capture/images/$img" \
    "$work/mitsuba/renders/$stem.exr" "$work/ours/$stem.exr"
  "$venv/bin/python" benches/mitsuba/compare.py "$work/ours/$stem.exr" "$work/mitsuba/renders/$stem.exr"
done | tee "$work/compare.jsonl"
