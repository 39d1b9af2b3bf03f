#!/usr/bin/env python3
"""Independent reference values of the health degree for the adversarial mixture families of
bench/health_families_bench.cpp (docs/health-degree.md, "The worst case"), written to
tests/data/health/families.json for tests/health/region_probability_test.cpp.

    /usr/bin/python3 tests/reference/health_degree_families.py   # from the repository root

Each family member is written out in full (weights, means, covariances, eps), so the test reads
the mixtures from the file and the definitions below are the only ones. The ball probability of
a component is computed here with nothing of the library: NumPy's eigendecomposition (LAPACK)
gives the principal axes, the innermost coordinate is integrated exactly with SciPy's ndtr, and
the two outer ones by SciPy's adaptive QUADPACK (QAGS) over +-12 standard deviations of each
(outside, the mass is below 1e-32), to an absolute 1e-14. A component whose ball holds the whole
+-12-sigma box, or misses it, is 1 or 0 within 1e-32. Needs NumPy and SciPy (Debian:
python3-numpy, python3-scipy).
"""
import json
import math
import os

import numpy as np
from scipy import integrate
from scipy.special import ndtr

EPS = 2.0  # the real-flight health set [m], as in the benchmark
REACH = 12.0
QUAD = dict(epsabs=1e-14, epsrel=1e-13, limit=400)


def rotation():
    """The benchmark's fixed tilted axes: Rz(0.7) Ry(0.4) Rx(0.3)."""
    def rz(a):
        return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])

    def ry(a):
        return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])

    def rx(a):
        return np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    return rz(0.7) @ ry(0.4) @ rx(0.3)


R = rotation()


def covariance(s1, s2, s3):
    return R @ np.diag([s1 * s1, s2 * s2, s3 * s3]) @ R.T


def single(mean, cov):
    return [(1.0, np.asarray(mean, float), cov)]


def families():
    out = []
    ratio = 1.0
    while ratio <= 1e6:
        for offset in (0.0, 0.5, 1.0):
            out.append(("anisotropy", single([offset * EPS, 0, 0],
                                             covariance(EPS / 2, EPS / 2 / math.sqrt(ratio), EPS / 2 / ratio))))
        ratio *= 10.0
    s = EPS / 4
    for d in (0.0, 1.0, 3.0, 10.0, 30.0, 100.0, 1e3, 1e4, 1e5, 1e6):
        out.append(("non_centrality", single(np.array([0.6, 0.64, 0.48]) * d * s, covariance(s, 0.7 * s, 0.4 * s))))
    r = 1e-4
    while r <= 1e4 * 1.0001:
        for offset in (0.5, 1.5):
            out.append(("spread", single([0, offset * EPS, 0], covariance(r * EPS, 0.6 * r * EPS, 0.3 * r * EPS))))
        r *= 10.0
    for side in (-1e-3, 0.0, 1e-3):
        for sd in (1e-4, 1e-3, 1e-2):
            for flat in (1.0, 1e-3):
                out.append(("boundary", single(np.array([1.0, 2.0, 2.0]) / 3.0 * EPS * (1.0 + side),
                                               covariance(sd * EPS, sd * EPS, flat * sd * EPS))))
    means = [[0.3, -0.2, 0.1], [2.5, 1.0, -0.3], [-1.8, 0.4, 0.2], [0.9, -2.6, 0.0], [4.0, 3.0, 0.5],
             [-0.5, 1.7, -0.4], [1.2, 0.8, 1.9]]
    covs = [covariance(1.5, 1.2, 0.2), covariance(3.0, 2.0, 0.3), covariance(0.8, 0.8, 0.1),
            covariance(5.0, 1.0, 0.4), covariance(2.0, 2.0, 0.05), covariance(0.3, 0.2, 0.02),
            covariance(1.0, 0.5, 0.5)]
    for n in range(1, 8):
        out.append(("components", [(1.0 / n, np.asarray(means[j], float), covs[j]) for j in range(n)]))
    return out


def interval(lo, hi):
    """P(lo <= Z <= hi) without cancellation in the tails."""
    if not lo < hi:
        return 0.0
    if lo > 0:
        return ndtr(-lo) - ndtr(-hi)
    if hi < 0:
        return ndtr(hi) - ndtr(lo)
    return ndtr(hi) - ndtr(lo)


def range_of(b, s, room):
    """The z with (b + s z)^2 <= room."""
    if room <= 0:
        return None
    r = math.sqrt(room)
    return (-r - b) / s, (r - b) / s


def ball_probability(mean, cov, eps):
    variance, axes = np.linalg.eigh(cov / eps / eps)
    offset = axes.T @ (mean / eps)
    variance = np.maximum(variance, 0.0)
    sigma = np.sqrt(variance)
    b = offset
    # Settled at once: the +-REACH-sigma box inside the ball or outside it.
    reach = np.abs(b) + REACH * sigma
    if np.linalg.norm(reach) <= 1.0:
        return 1.0, 1e-32
    nearest = np.maximum(np.abs(b) - REACH * sigma, 0.0)
    if np.linalg.norm(nearest) >= 1.0:
        return 0.0, 1e-32

    def inner(room):  # the largest-variance coordinate (index 2) exactly
        z = range_of(b[2], sigma[2], room)
        return 0.0 if z is None else interval(*z)

    def middle(z0):
        room = 1.0 - (b[0] + sigma[0] * z0) ** 2
        z = range_of(b[1], sigma[1], room)
        if z is None:
            return 0.0
        lo, hi = max(z[0], -REACH), min(z[1], REACH)
        if not lo < hi:
            return 0.0
        f = lambda z1: math.exp(-0.5 * z1 * z1) / math.sqrt(2 * math.pi) * inner(room - (b[1] + sigma[1] * z1) ** 2)
        return integrate.quad(f, lo, hi, **QUAD)[0]

    z = range_of(b[0], sigma[0], 1.0)
    lo, hi = max(z[0], -REACH), min(z[1], REACH)
    value, error = integrate.quad(lambda z0: math.exp(-0.5 * z0 * z0) / math.sqrt(2 * math.pi) * middle(z0),
                                  lo, hi, **QUAD)
    return value, error


def main():
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    mixtures = []
    for family, components in families():
        probability = error = 0.0
        for weight, mean, cov in components:
            p, e = ball_probability(mean, cov, EPS)
            probability += weight * p
            error += weight * e
        mixtures.append({"family": family, "region": "ball", "eps": EPS, "reference": probability,
                         "reference_error": error,
                         "components": [{"weight": w, "mean": m.tolist(), "cov": c.tolist()} for w, m, c in components]})
    path = os.path.join(root, "tests", "data", "health", "families.json")
    with open(path, "w") as f:
        json.dump({"source": "tests/reference/health_degree_families.py", "mixtures": mixtures}, f, indent=1)
        f.write("\n")
    print(f"{len(mixtures)} mixtures -> {path}")


if __name__ == "__main__":
    main()
