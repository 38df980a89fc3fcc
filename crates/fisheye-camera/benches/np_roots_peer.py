"""Peer anchor for the `unproject` benchmark: WoodScape-style unprojection, one `np.roots` per pixel.

Times the per-pixel inversion of rho = k1*t + k2*t^2 + k3*t^3 + k4*t^4 (smallest real root in
[0, theta_max]) and the ray computation, over N pixels of a 1024x1024 image of the same made-up
WoodScape-like camera as benches/camera.rs. Prints microseconds per pixel.

Usage: $FSP_PYTHON crates/fisheye-camera/benches/np_roots_peer.py [N]
"""

import sys
import time

import numpy as np

# benches/camera.rs: k for 1280x966, centre-cropped to 966x966 and resized to 1024x1024 (scale 1024/966).
SCALE = 1024.0 / 966.0
K = np.array([335.0, -28.0, 45.0, -7.5]) * SCALE
CX = (641.2 - 157 + 0.5) * SCALE - 0.5
CY = (480.1 + 0.5) * SCALE - 0.5


def unproject(u, v):
    x, y = u - CX, v - CY
    rho = np.hypot(x, y)
    if rho == 0.0:
        return np.array([0.0, 0.0, 1.0])
    roots = np.roots([K[3], K[2], K[1], K[0], -rho])
    real = roots[np.abs(roots.imag) < 1e-9].real
    real = real[(real >= 0.0) & (real <= np.pi)]
    if real.size == 0:
        return None
    theta = real.min()
    s = np.sin(theta) / rho
    return np.array([s * x, s * y, np.cos(theta)])


def main():
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 2000
    rng = np.random.default_rng(0)
    pix = rng.uniform(-0.5, 1023.5, size=(n, 2))
    unproject(*pix[0])  # warm-up
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        for u, v in pix:
            unproject(u, v)
        best = min(best, time.perf_counter() - t0)
    print(f"np.roots per-pixel unprojection: {best / n * 1e6:.2f} us/pixel over {n} pixels (best of 3)")


if __name__ == "__main__":
    main()
