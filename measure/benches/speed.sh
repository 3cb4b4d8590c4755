#!/bin/bash
# The speed figures of measure/README.md ("Speed"), in one run on one
# machine state: our stages on the drawn bench frame (min of ROUNDS runs
# of `stage_cpu STAGE 5`), OpenCV's kernels on the same frame, and on the
# frames of a rendered dataset's first sequence ours (`time_dir`: default,
# path_canny, curves) and then ours (default) and the OpenCV method
# (`opencv_method.py`) alternating three times, each frame's minimum over
# the runs compared, pair by pair and over all runs.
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
target/release/examples/time_dir "$ONE" "$N" | tail -4
# Ours (default configuration) and the OpenCV method alternate, three
# times, so that both see the same drifts of this machine's speed.
echo "== ours (default) and the OpenCV method, alternating (3 times)"
for i in 1 2 3; do
  TIME_DIR_FRAMES="$ONE/ours-$i.json" target/release/examples/time_dir "$ONE" "$N" default >/dev/null
  python3 measure/benches/opencv_method.py "$ONE" --out "$ONE/ocv-$i.json" \
    --config measure/paper.toml --quiet >/dev/null 2>&1
done
python3 - "$ONE" <<'PY'
import json, statistics, sys
d = sys.argv[1]
ocv = [[f["cpu_ms"] for s in json.load(open(f"{d}/ocv-{i}.json"))["sequences"]
        for f in s["frames"]] for i in (1, 2, 3)]
ours = [json.load(open(f"{d}/ours-{i}.json")) for i in (1, 2, 3)]
mean = statistics.mean
def per_frame_min(runs):
    return mean(min(x) for x in zip(*runs))
# One pass over the frames from each side per pair: OpenCV's run and the
# first of time_dir's rounds (the same number of tries for a minimum).
print("OpenCV method run means", ", ".join(f"{mean(r):.1f}" for r in ocv), "ms")
for i, (o, c) in enumerate(zip(ours, ocv), 1):
    s, f = mean(o["stored"][0]), mean(o["fresh"][0])
    print(f"pair {i}: ours {s:.2f} ms (just decoded {f:.2f}), OpenCV {mean(c):.1f} ms: "
          f"{mean(c) / s:.1f}x ({mean(c) / f:.1f}x)")
c = per_frame_min(ocv)
s = per_frame_min([o["stored"][0] for o in ours])
f = per_frame_min([o["fresh"][0] for o in ours])
print(f"each frame's minimum over the 3 pairs: ours {s:.2f} ms (just decoded {f:.2f}), "
      f"OpenCV {c:.1f} ms: {c / s:.1f}x ({c / f:.1f}x)")
PY
