#!/usr/bin/env python3
"""The drift branch's figures on the `ramp` scenario (docs/drift.md): flies seeds 1..RUNS with
`copterhealth run` and prints, per estimator, the position RMSE, the identification in the two
drift intervals (GPS 50-60 s, barometer 70-90 s) and in both pooled by steps, the false alarms
on the healthy steps after the GPS drift (from 60 s), the first recognition after each drift's
onset, the mean H over the steps where the true position is outside the health set, and the
position's normalised estimation error squared (NEES, 3 for a consistent filter) in the GPS-lost
interval (130-160 s), where the estimate dead-reckons.

    python3 scripts/drift_check.py --cli build/copterhealth --out drift-check --set estimator.drift_branch=true
"""
import argparse
import csv
import math
import os
import statistics
import subprocess
import sys

DRIFTS = {"gps": (50.0, 60.0, 2), "baro": (70.0, 90.0, 3)}  # interval [s] and status (ramp.yaml)
ESTIMATORS = ["classic_imm", "modified_imm"]
GPS_LOST = (130.0, 160.0)  # [s] (ramp.yaml)


def nees(row):
    """e^T P^-1 e of the position estimate's error e, P its 3 x 3 covariance (Cramer's rule)."""
    e = [float(row["est_p" + c]) - float(row["p" + c]) for c in "xyz"]
    P = [[float(row[f"P_p{'xyz'[min(i, j)]}_p{'xyz'[max(i, j)]}"]) for j in range(3)] for i in range(3)]

    def det(M):
        return (M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1]) - M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0])
                + M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0]))

    d = det(P)
    solution = [det([[e[r] if c == k else P[r][c] for c in range(3)] for r in range(3)]) / d for k in range(3)]
    return sum(a * b for a, b in zip(e, solution))


def flight_figures(path, eps):
    rows = list(csv.DictReader(open(path)))
    squared = 0.0
    drift = {name: [0, 0, None] for name in DRIFTS}  # right, steps, first recognition [s after onset]
    false_alarms = healthy = 0
    outside = []
    dead_reckoning = []
    for row in rows:
        t = float(row["t"])
        truth = int(row["mode_true"])
        verdict = int(row["mode_id"]) if row["mode_id"] else 0
        squared += sum((float(row["est_p" + c]) - float(row["p" + c])) ** 2 for c in "xyz")
        for name, (start, end, status) in DRIFTS.items():
            if start <= t < end:
                drift[name][1] += 1
                if verdict == status:
                    drift[name][0] += 1
                    if drift[name][2] is None:
                        drift[name][2] = t - start
        if t >= DRIFTS["gps"][1] and truth == 1:
            healthy += 1
            false_alarms += verdict not in (0, 1)
        if GPS_LOST[0] <= t < GPS_LOST[1]:
            dead_reckoning.append(nees(row))
        if math.dist([float(row["p" + c]) for c in "xyz"], [float(row["pM_" + c]) for c in "xyz"]) > eps:
            outside.append(float(row["H"]))
    return {"rmse": math.sqrt(squared / len(rows)),
            "drift": {name: (right / steps, first) for name, (right, steps, first) in drift.items()},
            "both_drifts": sum(right for right, _, _ in drift.values()) / sum(steps for _, steps, _ in drift.values()),
            "false_alarms": false_alarms / max(healthy, 1), "outside": outside,
            "nees": statistics.mean(dead_reckoning) if dead_reckoning else None}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cli", default="build/copterhealth")
    parser.add_argument("--out", default="drift-check")
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--eps", type=float, default=0.3, help="the health set's radius (ramp.yaml) [m]")
    parser.add_argument("--set", action="append", default=[], help="scenario override KEY=VALUE (repeatable)")
    args = parser.parse_args()
    figures = {name: [] for name in ["ekf"] + ESTIMATORS}
    for seed in range(1, args.runs + 1):
        folder = os.path.join(args.out, str(seed))
        command = [args.cli, "run", "--scenario", "ramp", "--seed", str(seed), "--no-figures", "--out", folder]
        for override in args.set:
            command += ["--set", override]
        done = subprocess.run(command, capture_output=True, text=True)
        if done.returncode != 0:
            sys.exit(f"{' '.join(command)} failed ({done.returncode}):\n{done.stderr}")
        for name in figures:
            figures[name].append(flight_figures(os.path.join(folder, name, "flight.csv"), args.eps))
        print(f"\rseed {seed}/{args.runs}", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    print("| estimator | RMSE [m] | GPS drift id. | first [s] | baro drift id. | first [s] | both drifts id. | "
          "false alarms after 60 s | steps outside | mean H outside | NEES 130-160 s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name, flights in figures.items():
        outside = [h for f in flights for h in f["outside"]]
        cells = [f"{statistics.mean(f['rmse'] for f in flights):.3f}"]
        if name == "ekf":
            cells += ["-"] * 6
        else:
            for drift in DRIFTS:
                cells.append(f"{statistics.mean(f['drift'][drift][0] for f in flights):.3f}")
                firsts = [f["drift"][drift][1] for f in flights if f["drift"][drift][1] is not None]
                cells.append(f"{statistics.mean(firsts):.2f} (max {max(firsts):.2f})" if firsts else "never")
            cells.append(f"{statistics.mean(f['both_drifts'] for f in flights):.3f}")
            cells.append(f"{statistics.mean(f['false_alarms'] for f in flights):.4f} "
                         f"(max {max(f['false_alarms'] for f in flights):.3f})")
        cells += [str(len(outside)), f"{statistics.mean(outside):.3f}" if outside else "-"]
        values = [f["nees"] for f in flights if f["nees"] is not None]
        cells.append(f"{statistics.mean(values):.2f}" if values else "-")
        print(f"| {name} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
