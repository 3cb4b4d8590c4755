#!/bin/bash
# The speed figures of measure/README.md ("Speed"), in one run on one
# machine state: our stages on the drawn bench frame (min of ROUNDS runs
# of `stage_cpu STAGE 5`), OpenCV's kernels on the same frame, and on the
# frames of a rendered dataset's first sequence ours (`time_dir`) and the
# OpenCV method (`opencv_method.py`, three runs, the per-frame minimum).
#
# usage: measure/benches/speed.sh DATASET [ROUNDS]
# (from the workspace root, after
#  `cargo build --release -p tireeye-measure --example stage_cpu --example time_dir`
#  and `cargo bench -p tireeye-measure --bench pipeline`, which writes
#  target/bench-frame-1080p.png)
set -eu
DATASET=${1:?usage: speed.sh DATASET [ROUNDS]}
ROUNDS=${2:-3}
FIRST=$(ls -d "$DATASET"/sequences/* | sort | head -1)
ONE=$(mktemp -d)
trap 'rm -rf "$ONE"' EXIT
mkdir -p "$ONE/sequences"
ln -s "$(realpath "$FIRST")" "$ONE/sequences/$(basename "$FIRST")"
N=$(ls "$FIRST/frames" | wc -l)
echo "== load: $(uptime)"
echo "== our stages on the bench frame, ms (min of $ROUNDS runs)"
for s in median3 median5 gauss canny outline_map trace outline whole whole_curves whole_path_canny; do
  best=1e9
  for _ in $(seq "$ROUNDS"); do
    v=$(target/release/examples/stage_cpu "$s" 5 | tail -1 | sed -E 's/.*min ([0-9.]+)\).*/\1/')
    best=$(python3 -c "print(min($v, $best))")
  done
  echo "$s $best"
done
echo "== OpenCV on the bench frame"
python3 measure/benches/opencv_ref.py target/bench-frame-1080p.png 2>&1 | grep -v WARN
echo "== ours on the $N frames of $FIRST"
target/release/examples/time_dir "$ONE" "$N" | tail -3
echo "== the OpenCV method on the same frames (3 runs)"
for i in 1 2 3; do
  python3 measure/benches/opencv_method.py "$ONE" --out "$ONE/ocv-$i.json" \
    --config measure/measure.toml --quiet >/dev/null 2>&1
done
python3 - "$ONE" <<'PY'
import json, statistics, sys
runs = [[f["cpu_ms"] for s in json.load(open(f"{sys.argv[1]}/ocv-{i}.json"))["sequences"]
         for f in s["frames"]] for i in (1, 2, 3)]
print("run means", ", ".join(f"{statistics.mean(r):.1f}" for r in runs), "ms")
print(f"per-frame minimum over the runs, mean {statistics.mean(min(x) for x in zip(*runs)):.1f} ms")
PY
