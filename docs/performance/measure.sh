#!/usr/bin/env bash
# Regenerates every figure of docs/performance.md into docs/performance/:
#   benches.csv      criterion's mean time per element of each bench, at 1 and 2 threads
#   default_scene_*  the default scene under /usr/bin/time -v with --timings, at 1 and 2 threads
#   scaling.*        examples/scale (1k, 10k, 100k cells at 1 and 2 threads)
# Run it on a quiet machine: about 25 minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=docs/performance
cargo build --release --quiet
cargo bench --no-run --quiet >/dev/null 2>&1

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for threads in 1 2; do
  /usr/bin/time -v ./target/release/polymorph run models/morphogen_growth.pm -o "$tmp/run$threads" \
    --threads "$threads" --timings --quiet >"$out/default_scene_${threads}t.txt" 2>&1
  cp "$tmp/run$threads/run.json" "$out/default_scene_${threads}t.json"
done

echo "bench,threads,elements,mean_ns,ns_per_element" >"$tmp/benches.csv"
for threads in 1 2; do
  for bench in mechanics solver coupling scene; do
    RAYON_NUM_THREADS=$threads cargo bench --quiet --bench "$bench" -- --warm-up-time 2 \
      --measurement-time 8 >"$tmp/$bench.$threads.txt" 2>&1
  done
  python3 - "$threads" >>"$tmp/benches.csv" <<'PY'
import json, pathlib, sys
threads = sys.argv[1]
for est in sorted(pathlib.Path("target/criterion").glob("*/*/new/estimates.json")):
    group, name = est.parts[-4], est.parts[-3]
    if group not in ("mechanics", "solver", "coupling", "scene"):
        continue
    meta = json.loads((est.parent / "benchmark.json").read_text())
    mean = json.loads(est.read_text())["mean"]["point_estimate"]
    elements = (meta.get("throughput") or {}).get("Elements") or 0
    per = mean / elements if elements else float("nan")
    print(f"{group}/{name},{threads},{elements},{mean:.0f},{per:.3f}")
PY
done
cp "$tmp/benches.csv" "$out/benches.csv"

cargo run --release --quiet --example scale -- -o "$out"
echo "written: $out/benches.csv, $out/default_scene_{1,2}t.{txt,json}, $out/scaling.{csv,md,png}"
