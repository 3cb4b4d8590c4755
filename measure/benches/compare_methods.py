#!/usr/bin/env python3
"""Compares measurement results files (e.g. `tireeye measure` and
`opencv_method.py`) on one dataset against its truth.

    python3 measure/benches/compare_methods.py DIR ours.json theirs.json [more.json ...] [--markdown]

Per method: sequences (those in DIR/sequences), estimated (depth_mm not null),
coverage = estimated / sequences; over the estimated sequences the depth
error e = depth_mm − truth.json `depth_mm` (the true depth of the measured,
centred groove): MAE, RMSE, bias (mean e), P95 of |e| in mm; frame coverage =
valid frames / frames in frames.jsonl; frame MAE = mean |dp_px − frames.jsonl
dp_px| over the valid frames (px); per-frame time = mean of the frames'
`time_ms` (wall) and `cpu_ms` (process CPU) where the results file records
them (blank otherwise).
A method's label is its file's `tool` field (or the file name).
"""

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np


def load_truth(root):
    truth = {}
    for sd in sorted((Path(root) / "sequences").iterdir()):
        tf = sd / "truth.json"
        if not tf.is_file():
            continue
        t = json.loads(tf.read_text())
        dp = {}
        fj = sd / "frames.jsonl"
        if fj.is_file():
            for line in fj.read_text().splitlines():
                if line.strip():
                    f = json.loads(line)
                    dp[int(f["index"])] = float(f["dp_px"])
        truth[sd.name] = {"depth_mm": float(t["depth_mm"]), "dp_px": dp}
    return truth


def fmt(x, digits=3):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return ""
    if isinstance(x, int):
        return str(x)
    return f"{x:.{digits}f}"


def score(results, truth):
    by_id = {s["id"]: s for s in results["sequences"]}
    errs, fr_err, times, cpu = [], [], [], []
    n_frames = n_valid = estimated = 0
    per_seq = []
    for sid, t in truth.items():
        s = by_id.get(sid)
        est = s.get("depth_mm") if s else None
        n_frames += len(t["dp_px"])
        if s:
            for f in s["frames"]:
                if f.get("time_ms") is not None:
                    times.append(f["time_ms"])
                if f.get("cpu_ms") is not None:
                    cpu.append(f["cpu_ms"])
                if f.get("valid") and f.get("dp_px") is not None:
                    n_valid += 1
                    true_dp = t["dp_px"].get(int(f["index"]))
                    if true_dp is not None:
                        fr_err.append(f["dp_px"] - true_dp)
        if est is not None:
            estimated += 1
            errs.append(est - t["depth_mm"])
        per_seq.append((sid, t["depth_mm"], est, None if s is None else s.get("reason")))
    e = np.array(errs)
    a = np.abs(e)
    return {
        "sequences": len(truth),
        "estimated": estimated,
        "coverage": estimated / len(truth) if truth else float("nan"),
        "mae_mm": float(a.mean()) if len(e) else None,
        "rmse_mm": float(np.sqrt((e**2).mean())) if len(e) else None,
        "bias_mm": float(e.mean()) if len(e) else None,
        "p95_abs_mm": float(np.percentile(a, 95)) if len(e) else None,
        "frame_coverage": n_valid / n_frames if n_frames else float("nan"),
        "frame_mae_px": float(np.abs(fr_err).mean()) if fr_err else None,
        "ms_per_frame": float(np.mean(times)) if times else None,
        "cpu_ms_per_frame": float(np.mean(cpu)) if cpu else None,
        "per_sequence": per_seq,
    }


COLUMNS = [("sequences", 0), ("estimated", 0), ("coverage", 2), ("mae_mm", 3), ("rmse_mm", 3),
           ("bias_mm", 3), ("p95_abs_mm", 3), ("frame_coverage", 2), ("frame_mae_px", 2),
           ("ms_per_frame", 1), ("cpu_ms_per_frame", 1)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dir")
    ap.add_argument("results", nargs="+", help="results.json files (ours first, then theirs)")
    ap.add_argument("--markdown", action="store_true")
    args = ap.parse_args()
    truth = load_truth(args.dir)
    if not truth:
        sys.exit(f"{args.dir}: no sequences with truth.json")
    rows = []
    for path in args.results:
        r = json.loads(Path(path).read_text())
        rows.append((r.get("tool", Path(path).name), score(r, truth)))
    head = ["method"] + [c for c, _ in COLUMNS]
    table = [[label] + [fmt(sc[c], d) if d else fmt(sc[c]) for c, d in COLUMNS] for label, sc in rows]
    if args.markdown:
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
        for row in table:
            print("| " + " | ".join(row) + " |")
    else:
        widths = [max(len(h), *(len(r[i]) for r in table)) for i, h in enumerate(head)]
        print("  ".join(h.ljust(w) for h, w in zip(head, widths)))
        for row in table:
            print("  ".join(v.ljust(w) for v, w in zip(row, widths)))
    print()
    for label, sc in rows:
        items = ", ".join(f"{sid}: {fmt(est, 2) or '—'} ({why})" if est is None else f"{sid}: {fmt(est, 2)}"
                          for sid, _t, est, why in sc["per_sequence"])
        true = ", ".join(f"{sid}: {t:.2f}" for sid, t, _e, _w in sc["per_sequence"])
        print(f"{label}: {items}   [truth {true}]")
        if sc["ms_per_frame"] is None:
            print(f"{label}: no per-frame time in its results file")


if __name__ == "__main__":
    main()
