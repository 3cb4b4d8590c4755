#!/usr/bin/env python3
"""Times OpenCV (one thread) on the frame that `cargo bench -p tireeye-measure`
writes to target/bench-frame-1080p.png: medianBlur 3/5, GaussianBlur sigma 1.4,
Canny(50, 100) (L1 and L2), and medianBlur(5) + GaussianBlur + Canny once.

pip install opencv-python-headless  (for this measurement only; not a test dependency)
python3 measure/benches/opencv_ref.py [path.png]
"""
import sys
import time

import cv2

path = sys.argv[1] if len(sys.argv) > 1 else "target/bench-frame-1080p.png"
cv2.setNumThreads(1)
img = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
if img is None:
    sys.exit(f"cannot read {path}; run `cargo bench -p tireeye-measure` first")


def bench(name, fn, reps=100):
    fn()
    best = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(reps // 5):
            fn()
        best.append((time.perf_counter() - t0) / (reps // 5))
    best.sort()
    print(f"{name:40s} {best[len(best) // 2] * 1e3:7.2f} ms (median of 5 batches)")


print(f"OpenCV {cv2.__version__}, threads {cv2.getNumThreads()}, image {img.shape[1]}x{img.shape[0]}")
bench("medianBlur(3)", lambda: cv2.medianBlur(img, 3))
bench("medianBlur(5)", lambda: cv2.medianBlur(img, 5))
bench("GaussianBlur(sigma 1.4, ksize 9)", lambda: cv2.GaussianBlur(img, (9, 9), 1.4))
blurred = cv2.GaussianBlur(cv2.medianBlur(img, 5), (9, 9), 1.4)
bench("Canny(50,100) L1", lambda: cv2.Canny(blurred, 50, 100))
bench("Canny(50,100) L2gradient", lambda: cv2.Canny(blurred, 50, 100, L2gradient=True))
bench(
    "medianBlur5 + GaussianBlur + Canny L2",
    lambda: cv2.Canny(cv2.GaussianBlur(cv2.medianBlur(img, 5), (9, 9), 1.4), 50, 100, L2gradient=True),
)
