#!/usr/bin/env python3
"""The predicted health on real logs against a proxy of the truth (docs/health-prediction.md,
"Real logs"): evaluates every .ulg and .bin of LOGS with `copterhealth evaluate` and scores, once
a second while armed, H_pred_5s, H and the 0/1 rule as forecasts of "the autopilot's own position
estimate (px4_x, px4_y, px4_z) stays within eps of the setpoint pM over the next 5 s". The
autopilot's estimate is not the truth, so this is a consistency check, not a ground-truth score.

    python3 scripts/log_prediction_check.py --cli build/copterhealth --logs LOGS --out OUT
"""
import argparse
import csv
import glob
import math
import os
import subprocess
import sys

HORIZON = 5.0   # [s], the H_pred_5s column
SPACING = 1.0   # [s] between scored forecasts (health.prediction_interval's default)


def number(text):
    return float(text) if text != "" else math.nan


def score(rows, eps):
    """Forecasts, events and the three Brier sums of one flight.csv."""
    t = [number(r["t"]) for r in rows]
    inside = []
    for r in rows:
        d = [number(r["px4_" + a]) - number(r["pM_" + a]) for a in "xyz"]
        inside.append(None if any(math.isnan(x) for x in d) else math.sqrt(sum(x * x for x in d)) <= eps)
    n, events, sums = 0, 0, {"H_pred_5s": 0.0, "H": 0.0, "H_threshold": 0.0}
    last, end = -math.inf, 0
    for k, r in enumerate(rows):
        if t[k] < last + SPACING or r["H_pred_5s"] == "" or number(r["px4_armed"]) != 1:
            continue
        last = t[k]
        end = max(end, k + 1)
        while end < len(t) and t[end] <= t[k] + HORIZON:
            end += 1
        if end >= len(t):
            break
        window = inside[k + 1:end]
        if not window or any(v is None for v in window):
            continue
        event = 1.0 if all(window) else 0.0
        n += 1
        events += event
        for column in sums:
            sums[column] += (number(r[column]) - event) ** 2
    return n, events, sums


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cli", required=True, help="the copterhealth executable")
    parser.add_argument("--logs", required=True, help="a folder of .ulg and .bin logs")
    parser.add_argument("--out", required=True, help="a folder for the evaluations (created)")
    parser.add_argument("--eps", type=float, default=2.0, help="health.eps of the log evaluation [m] (default 2)")
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)
    logs = sorted(glob.glob(os.path.join(args.logs, "*.ulg")) + glob.glob(os.path.join(args.logs, "*.bin")))
    total_n, total_events, totals = 0, 0.0, {"H_pred_5s": 0.0, "H": 0.0, "H_threshold": 0.0}
    print("%-48s %6s %7s %9s %9s %9s" % ("log", "scored", "stayed", "H_pred_5s", "H", "0/1 rule"))
    for path in logs:
        out = os.path.join(args.out, os.path.basename(path))
        run = subprocess.run([args.cli, "evaluate", "--input", path, "--out", out, "--no-figures",
                              "--set", "health.eps=%g" % args.eps], capture_output=True, text=True)
        if run.returncode != 0:
            print("%-48s not evaluated (exit %d)" % (os.path.basename(path), run.returncode))
            continue
        with open(os.path.join(out, "flight.csv"), newline="") as f:
            rows = list(csv.DictReader(f))
        n, events, sums = score(rows, args.eps)
        if n == 0:
            print("%-48s no forecast with the autopilot's position over its horizon" % os.path.basename(path))
            continue
        print("%-48s %6d %7.2f %9.3f %9.3f %9.3f" % (os.path.basename(path), n, events / n, sums["H_pred_5s"] / n,
                                                    sums["H"] / n, sums["H_threshold"] / n))
        total_n += n
        total_events += events
        for column in totals:
            totals[column] += sums[column]
    if total_n == 0:
        sys.exit("no forecast scored")
    print("%-48s %6d %7.2f %9.3f %9.3f %9.3f" % ("pooled", total_n, total_events / total_n,
                                                totals["H_pred_5s"] / total_n, totals["H"] / total_n,
                                                totals["H_threshold"] / total_n))


if __name__ == "__main__":
    main()
