#!/usr/bin/env bash
# Benchmark (not CI): a long Method III run on the demo capture, host RSS sampled every 10 s.
#
#   bash benches/long_run.sh [ITERATIONS] [PHOTONS] [WORK_DIR]   (defaults 10000, 10000, target/long-run)
#
# Writes WORK/estimate.log (the residual per iteration), WORK/rss.txt (seconds since the start,
# VmRSS in kB) and WORK/estimate/report.json (per iteration: residual, device bytes).
set -euo pipefail
cd "$(dirname "$0")/.."
iterations="${1:-10000}"
photons="${2:-10000}"
work="${3:-target/long-run}"
mkdir -p "$work"
cargo build --release --locked -q
bin=./target/release/gpu-reflect
# The demo's capture (the glossy fold as `gpu-reflect demo` synthesises it).
[ -f "$work/capture/capture.json" ] || "$bin" -q synth fold-glossy --out "$work/capture" --size 64 --image 48 --spp 256 --noise 0.005
"$bin" estimate "$work/capture" --out "$work/estimate" --iterations "$iterations" --stop-window 0 \
  --photons "$photons" > "$work/estimate.log" 2>&1 &
pid=$!
start=$(date +%s)
: > "$work/rss.txt"
while kill -0 "$pid" 2>/dev/null; do
  echo "$(( $(date +%s) - start )) $(awk '/VmRSS/{print $2}' "/proc/$pid/status" 2>/dev/null)" >> "$work/rss.txt"
  sleep 10
done
wait "$pid"
python3 - "$work" <<'PY'
import json, statistics, sys
work = sys.argv[1]
r = json.load(open(f"{work}/estimate/report.json"))
res = [i["residual"] * 100 for i in r["iterations"]]
dev = {i["device_bytes"] for i in r["iterations"]}
samples = [tuple(map(int, l.split())) for l in open(f"{work}/rss.txt") if len(l.split()) == 2]
rss = [v for t, v in samples if t >= 10] or [v for _, v in samples]
print(f"host RSS from the 10th second: {min(rss)}–{max(rss)} kB; device bytes: {sorted(dev)}")
n = len(res)
for a, b in [(11, 100), (101, 1000), (1001, n // 2), (n // 2 + 1, n - 1000), (n - 999, n)]:
    seg = res[a - 1:b]
    if a >= 1 and a < b <= n:
        print(f"iterations {a}–{b}: residual mean {statistics.mean(seg):.3f}%, sd {statistics.pstdev(seg):.3f}%")
PY
