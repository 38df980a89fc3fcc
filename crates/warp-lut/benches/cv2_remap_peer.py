"""Peer timing for the `remap/*` benchmarks: cv2.remap (INTER_LINEAR, BORDER_CONSTANT 0) on the same
maps and images the Rust benchmark wrote to DIR (map_<N>.f32: N*N [x, y] float32 pairs, image_<N>.u8).

usage: python cv2_remap_peer.py DIR
Prints the median of repeated timings, in ms, for OpenCV's default thread count and for one thread,
with the map as one CV_32FC2 array and as two CV_32FC1 arrays (the faster is the peer figure).
"""
import sys
import time
from pathlib import Path

import cv2
import numpy as np


def median_ms(fn, min_time=1.0):
    fn()
    times = []
    start = time.perf_counter()
    while time.perf_counter() - start < min_time or len(times) < 20:
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1000.0 * float(np.median(times))


def main():
    d = Path(sys.argv[1])
    default_threads = cv2.getNumThreads()
    print(f"cv2 {cv2.__version__}, default threads {default_threads}")
    for n in (256, 1024):
        xy = np.fromfile(d / f"map_{n}.f32", dtype="<f4").reshape(n, n, 2)
        mx, my = np.ascontiguousarray(xy[..., 0]), np.ascontiguousarray(xy[..., 1])
        img = np.fromfile(d / f"image_{n}.u8", dtype=np.uint8).reshape(n, n)
        imgf = img.astype(np.float32) / 255.0
        for name, src in (("u8", img), ("f32", imgf)):
            for threads in (default_threads, 1):
                cv2.setNumThreads(threads)
                two = median_ms(lambda: cv2.remap(src, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0))
                one = median_ms(lambda: cv2.remap(src, xy, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0))
                print(f"cv2.remap {name}_{n} threads={threads}: two maps {two:.3f} ms, one CV_32FC2 map {one:.3f} ms")
        cv2.setNumThreads(default_threads)


if __name__ == "__main__":
    main()
