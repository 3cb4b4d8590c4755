#!/usr/bin/env python3
"""Times OpenCV (one thread) on the frame that `cargo bench -p tireeye-measure`
(or `stage_cpu`) writes to target/bench-frame-1080p.png: medianBlur 3/5,
GaussianBlur sigma 1.4, Sobel, Canny(50, 100) (L1 and L2), and
medianBlur(5) + GaussianBlur + Canny once.

Each figure is the median of 7 batches of CPU time per call (the thread's
own CPU time, time.thread_time: what `examples/stage_cpu` reports for ours,
and what a shared machine's load does not inflate), with the wall time of
the same batches beside it.

pip install opencv-python-headless  (for this measurement only; not a test dependency)
python3 measure/benches/opencv_ref.py [path.png] [min_batch_s]
"""
import sys
import time

import cv2

path = sys.argv[1] if len(sys.argv) > 1 else "target/bench-frame-1080p.png"
min_batch_s = float(sys.argv[2]) if len(sys.argv) > 2 else 0.2
cv2.setNumThreads(1)
img = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
if img is None:
    sys.exit(f"cannot read {path}; run `cargo bench -p tireeye-measure` first")


def bench(name, fn, batches=7):
    fn()
    c0 = time.thread_time()
    n = 0
    while time.thread_time() - c0 < min_batch_s / 4 or n < 2:
        fn()
        n += 1
    reps = max(3, int(min_batch_s / ((time.thread_time() - c0) / n)) + 1)
    cpu, wall = [], []
    for _ in range(batches):
        c0, t0 = time.thread_time(), time.perf_counter()
        for _ in range(reps):
            fn()
        cpu.append((time.thread_time() - c0) / reps)
        wall.append((time.perf_counter() - t0) / reps)
    cpu.sort()
    wall.sort()
    print(
        f"{name:40s} {cpu[batches // 2] * 1e3:7.3f} ms/call CPU (min {cpu[0] * 1e3:.3f}), "
        f"wall {wall[batches // 2] * 1e3:7.3f} ms ({batches}x{reps})"
    )


print(f"OpenCV {cv2.__version__}, threads {cv2.getNumThreads()}, image {img.shape[1]}x{img.shape[0]}")
bench("medianBlur(3)", lambda: cv2.medianBlur(img, 3))
bench("medianBlur(5)", lambda: cv2.medianBlur(img, 5))
bench("GaussianBlur(sigma 1.4, ksize 9)", lambda: cv2.GaussianBlur(img, (9, 9), 1.4))
blurred = cv2.GaussianBlur(cv2.medianBlur(img, 5), (9, 9), 1.4)
bench("Sobel dx+dy (int16)", lambda: (cv2.Sobel(blurred, cv2.CV_16S, 1, 0), cv2.Sobel(blurred, cv2.CV_16S, 0, 1)))
bench("Canny(50,100) L1", lambda: cv2.Canny(blurred, 50, 100))
bench("Canny(50,100) L2gradient", lambda: cv2.Canny(blurred, 50, 100, L2gradient=True))
bench(
    "medianBlur5 + GaussianBlur + Canny L2",
    lambda: cv2.Canny(cv2.GaussianBlur(cv2.medianBlur(img, 5), (9, 9), 1.4), 50, 100, L2gradient=True),
)
