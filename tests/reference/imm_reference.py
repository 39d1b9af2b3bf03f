#!/usr/bin/env python3
"""An independent classic IMM, written from Table 2 of Zhao, Quan, Cai (2017), in plain NumPy.

It is the reference the C++ `copterhealth imm` verb is checked against (tests/hybrid/
imm_reference_test.cpp). It follows FilterPy's IMMEstimator conventions: mixing with the spread
term, each mode's Kalman predict, each mode's update with the full Gaussian likelihood,
mode probabilities, fusion of mean and covariance with the spread term, all in that order for
every row of z.csv. It is deliberately written differently from the C++ code: probabilities in
the linear domain, explicit inverse and determinant of S, Table 2's own covariance update
P - K S K^T (no Joseph form), and missing readings removed by slicing instead of masking.

Usage (Python 3 with NumPy):
  imm_reference.py run MODEL.json Z.csv EST.csv   estimate, write est.csv
  imm_reference.py generate DIR                    write the committed cases DIR/<case>/
                                                   {model.json, z.csv, est.csv}
Regenerate the committed cases from the repository root with
  python3 tests/reference/imm_reference.py generate tests/data/imm
"""

import csv
import json
import math
import os
import sys

import numpy as np


def read_model(path):
    with open(path) as f:
        doc = json.load(f)
    modes = [{key: np.array(mode[key], dtype=float) for key in ("F", "H", "Q", "R")} for mode in doc["modes"]]
    mu0 = np.array(doc["mu0"], dtype=float)
    return {
        "modes": modes,
        "Pi": np.array(doc["transition"], dtype=float),
        "x0": np.array(doc["x0"], dtype=float),
        "P0": np.array(doc["P0"], dtype=float),
        "mu0": mu0 / mu0.sum(),
    }


def read_measurements(path):
    steps, rows = [], []
    with open(path) as f:
        reader = csv.reader(f)
        next(reader)  # header k,z0,...
        for cells in reader:
            if not cells:
                continue
            steps.append(int(cells[0]))
            rows.append([float(c) if c.strip() not in ("", "nan") else math.nan for c in cells[1:]])
    return steps, np.array(rows, dtype=float)


def kalman_cycle(mode, x0, P0, z):
    """Table 2 step 2 for one mode, from the mixed estimate; returns (x, P, likelihood)."""
    F, H, Q, R = mode["F"], mode["H"], mode["Q"], mode["R"]
    x = F @ x0                                   # 2.1 predicted state
    P = F @ P0 @ F.T + Q                         # 2.2 predicted covariance
    seen = ~np.isnan(z)                          # a NaN reading is not used
    if not seen.any():
        return x, P, 1.0                         # no reading: the likelihood of nothing is 1
    H, R, z = H[seen], R[np.ix_(seen, seen)], z[seen]
    r = z - H @ x                                # 2.3 residual
    S = H @ P @ H.T + R                          # 2.4 residual covariance
    S_inv = np.linalg.inv(S)
    K = P @ H.T @ S_inv                          # 2.5 gain
    x = x + K @ r                                # 2.6 updated state
    P = P - K @ S @ K.T                          # 2.7 updated covariance
    d = len(z)
    likelihood = math.exp(-0.5 * float(r @ S_inv @ r)) / math.sqrt((2.0 * math.pi) ** d * np.linalg.det(S))
    return x, P, likelihood                      # 3.1 likelihood


def imm(model, measurements):
    """Table 2, steps 1-4, once per measurement row; yields (mu, x, P) after each row."""
    modes, Pi = model["modes"], model["Pi"]
    r = len(modes)
    xs = [model["x0"].copy() for _ in range(r)]
    Ps = [model["P0"].copy() for _ in range(r)]
    mu = model["mu0"].copy()
    for z in measurements:
        # 1. Interacting.
        c = np.array([sum(Pi[i, j] * mu[i] for i in range(r)) for j in range(r)])        # 1.1
        w = np.array([[Pi[i, j] * mu[i] / c[j] for j in range(r)] for i in range(r)])    # 1.2 w[i, j] = mu_ij
        mixed = []
        for j in range(r):
            x0 = sum(w[i, j] * xs[i] for i in range(r))                                  # 1.3
            P0 = sum(w[i, j] * (Ps[i] + np.outer(xs[i] - x0, xs[i] - x0)) for i in range(r))  # 1.4
            mixed.append((x0, P0))
        # 2. Model-conditional filtering; 3.1 likelihoods.
        likelihoods = np.empty(r)
        for j in range(r):
            xs[j], Ps[j], likelihoods[j] = kalman_cycle(modes[j], *mixed[j], z)
        # 3.2 Mode probabilities.
        mu = c * likelihoods / np.sum(c * likelihoods)
        # 4. Fusion.
        x = sum(mu[j] * xs[j] for j in range(r))
        P = sum(mu[j] * (Ps[j] + np.outer(x - xs[j], x - xs[j])) for j in range(r))
        yield mu, x, P


def write_estimates(path, steps, estimates, r, n):
    with open(path, "w") as f:
        f.write(",".join(["k"] + [f"mu_{j}" for j in range(r)] + [f"x_{i}" for i in range(n)]
                         + [f"Pdiag_{i}" for i in range(n)]) + "\n")
        for k, (mu, x, P) in zip(steps, estimates):
            f.write(",".join([str(k)] + [repr(float(v)) for v in np.concatenate([mu, x, np.diag(P)])]) + "\n")


def run(model_path, z_path, out_path):
    model = read_model(model_path)
    steps, z = read_measurements(z_path)
    write_estimates(out_path, steps, imm(model, z), len(model["modes"]), len(model["x0"]))


# --- The committed cases -------------------------------------------------------------------

def constant_velocity(dt, n_axes):
    F1 = np.array([[1.0, dt], [0.0, 1.0]])
    return np.kron(np.eye(n_axes), F1)


def white_acceleration(dt, q, n_axes):
    Q1 = q * np.array([[dt ** 3 / 3, dt ** 2 / 2], [dt ** 2 / 2, dt]])
    return np.kron(np.eye(n_axes), Q1)


def coordinated_turn(dt, omega):
    """State (px, vx, py, vy), constant turn rate omega [rad/s]."""
    s, c = math.sin(omega * dt), math.cos(omega * dt)
    return np.array([[1, s / omega, 0, -(1 - c) / omega],
                     [0, c, 0, -s],
                     [0, (1 - c) / omega, 1, s / omega],
                     [0, s, 0, c]])


def simulate(rng, modes, Pi, x0, mode0, steps, missing_fraction=0.0):
    """Truth and measurements of a jump-Markov linear system; rows 1..steps."""
    x, q = x0.copy(), mode0
    rows = []
    for _ in range(steps):
        q = rng.choice(len(modes), p=Pi[q])
        F, H, Q, R = (modes[q][key] for key in ("F", "H", "Q", "R"))
        x = F @ x + rng.multivariate_normal(np.zeros(len(x)), Q)
        z = H @ x + rng.multivariate_normal(np.zeros(H.shape[0]), R)
        z[rng.random(len(z)) < missing_fraction] = math.nan
        rows.append(z)
    return rows


def symmetric(A):
    return 0.5 * (A + A.T)


def cases():
    rng = np.random.default_rng(20170101)
    # 1. A target that alternates between quiet flight and manoeuvres: 1-D constant velocity,
    #    two modes with different process noise.
    dt = 0.5
    F = constant_velocity(dt, 1)
    H = np.array([[1.0, 0.0]])
    modes = [{"F": F, "H": H, "Q": white_acceleration(dt, 0.01, 1), "R": np.array([[0.25]])},
             {"F": F, "H": H, "Q": white_acceleration(dt, 2.0, 1), "R": np.array([[0.25]])}]
    Pi = np.array([[0.95, 0.05], [0.10, 0.90]])
    x0 = np.array([0.0, 1.0])
    yield ("cv1d-two-process-noises", dt, modes, Pi, x0, np.diag([1.0, 0.5]), np.array([0.8, 0.2]),
           simulate(rng, modes, Pi, x0, 0, 100))
    # 2. A 2-D target that flies straight or turns left or right (n = 4, m = 2): the modes
    #    differ in F.
    dt = 1.0
    H = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    R = np.array([[4.0, 0.5], [0.5, 3.0]])
    modes = [{"F": constant_velocity(dt, 2), "H": H, "Q": white_acceleration(dt, 0.05, 2), "R": R},
             {"F": coordinated_turn(dt, 0.15), "H": H, "Q": white_acceleration(dt, 0.1, 2), "R": R},
             {"F": coordinated_turn(dt, -0.15), "H": H, "Q": white_acceleration(dt, 0.1, 2), "R": R}]
    Pi = np.array([[0.90, 0.05, 0.05], [0.10, 0.88, 0.02], [0.10, 0.02, 0.88]])
    x0 = np.array([0.0, 8.0, 0.0, 2.0])
    yield ("turn2d-three-modes", dt, modes, Pi, x0, np.diag([10.0, 2.0, 10.0, 2.0]), np.array([1/3, 1/3, 1/3]),
           simulate(rng, modes, Pi, x0, 0, 200))
    # 3. A slow 3-state plant with two sensors that each can become noisy (4 modes, like the
    #    paper's health statuses), 10% of the readings missing.
    dt = 0.1
    F = np.array([[0.99, 0.10, 0.00], [-0.05, 0.95, 0.02], [0.00, 0.03, 0.97]])
    H = np.array([[1.0, 0.0, 0.0], [0.0, 0.5, 1.0]])
    Q = symmetric(np.array([[0.010, 0.002, 0.0], [0.002, 0.020, 0.001], [0.0, 0.001, 0.015]]))
    nominal = np.diag([0.04, 0.09])
    modes = [{"F": F, "H": H, "Q": Q, "R": nominal},
             {"F": F, "H": H, "Q": Q, "R": nominal + np.diag([1.5, 0.0])},
             {"F": F, "H": H, "Q": Q, "R": nominal + np.diag([0.0, 2.0])},
             {"F": F, "H": H, "Q": Q, "R": nominal + np.diag([1.5, 2.0])}]
    Pi = np.array([[0.97, 0.01, 0.01, 0.01], [0.10, 0.88, 0.01, 0.01], [0.10, 0.01, 0.88, 0.01],
                   [0.10, 0.01, 0.01, 0.88]])
    x0 = np.array([1.0, 0.0, -0.5])
    yield ("sensors3d-four-modes-missing", dt, modes, Pi, x0, np.diag([0.5, 0.5, 0.5]),
           np.array([0.97, 0.01, 0.01, 0.01]), simulate(rng, modes, Pi, x0, 0, 150, missing_fraction=0.1))


def write_case(directory, dt, modes, Pi, x0, P0, mu0, measurements):
    os.makedirs(directory, exist_ok=True)
    n, m = len(x0), modes[0]["H"].shape[0]
    doc = {"dt": dt, "n": n, "m": m,
           "modes": [{key: mode[key].tolist() for key in ("F", "H", "Q", "R")} for mode in modes],
           "transition": Pi.tolist(), "x0": x0.tolist(), "P0": P0.tolist(), "mu0": mu0.tolist()}
    with open(os.path.join(directory, "model.json"), "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")
    with open(os.path.join(directory, "z.csv"), "w") as f:
        f.write(",".join(["k"] + [f"z{i}" for i in range(m)]) + "\n")
        for k, z in enumerate(measurements, start=1):
            # Missing readings alternate between the two spellings z.csv allows.
            cells = ["" if math.isnan(v) and k % 2 else "nan" if math.isnan(v) else repr(float(v)) for v in z]
            f.write(",".join([str(k)] + cells) + "\n")
    run(os.path.join(directory, "model.json"), os.path.join(directory, "z.csv"), os.path.join(directory, "est.csv"))


def main(argv):
    if len(argv) == 5 and argv[1] == "run":
        run(argv[2], argv[3], argv[4])
    elif len(argv) == 3 and argv[1] == "generate":
        for name, *case in cases():
            write_case(os.path.join(argv[2], name), *case)
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    main(sys.argv)
