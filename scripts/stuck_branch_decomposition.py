#!/usr/bin/env python3
"""Where the stuck branch's gain comes from: the stuck modes themselves, or the transition rates
the 7-mode model gives the anomaly modes (docs/stuck-sensors.md, "Where the gain comes from").

    python3 scripts/stuck_branch_decomposition.py --cli build/copterhealth --scenario paper --seeds 10

Flies `copterhealth run --no-figures` for seeds 1..N in four variants of the scenario's
estimator and prints, per interval of the anomaly schedule, the mean identification accuracy
of the modified and the classic IMM (a markdown table; the runs are kept in --out):

  7 modes    the stuck branch, as the scenario has it (a move into an anomaly status goes to
             its noise/drift mode or its stuck mode with half the status's probability each)
  4 modes    the paper's four modes with the scenario's transition matrix
  4, halved  four modes, each move into another anomaly status at half its probability (rows
             normalised): the rate the 7-mode model gives each of its anomaly modes
  7, doubled the stuck branch with every move into another anomaly status at twice its
             probability (rows normalised): each of its modes then has the 4-mode model's rate
"""
import argparse
import concurrent.futures
import json
import os
import re
import statistics
import subprocess
import sys


def scaled_transition(transition, factor):
    """Pi with every move into another anomaly status (column j != i, j != 0: status 0 is
    healthy) times `factor`, each row then normalised. The 7-mode model splits such a move
    between two modes, and the stuck one dies at the first fresh reading: its share goes back to
    the other modes in proportion, as normalising does."""
    out = []
    for i, row in enumerate(transition):
        scaled = [p * factor if j not in (0, i) else p for j, p in enumerate(row)]
        total = sum(scaled)
        out.append([p / total for p in scaled])
    return out


def transition_of(scenario_yaml):
    """estimator.transition of a scenario file: a flow-style list, or block-style rows of flow lists."""
    lines = scenario_yaml.splitlines()
    for i, line in enumerate(lines):
        match = re.match(r"^\s+transition:\s*(\[.*\])?\s*(#.*)?$", line)
        if not match:
            continue
        if match.group(1):
            return json.loads(match.group(1))
        rows = []
        for row in lines[i + 1:]:
            item = re.match(r"^\s+-\s*(\[[^\]]*\])", row)
            if not item:
                break
            rows.append(json.loads(item.group(1)))
        return rows
    sys.exit("stuck_branch_decomposition: no estimator.transition in the scenario")


def matrix_text(matrix):
    return "[" + ",".join("[" + ",".join(repr(round(p, 12)) for p in row) + "]" for row in matrix) + "]"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cli", default="build/copterhealth")
    parser.add_argument("--scenario", default="paper")
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--out", default="stuck-branch-decomposition")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)

    # The scenario's transition matrix, from the scenario.yaml a short run writes.
    probe = os.path.join(args.out, "probe")
    subprocess.run([args.cli, "run", "--no-figures", "--scenario", args.scenario, "--set", "duration=0.1",
                    "--out", probe], check=True, capture_output=True)
    with open(os.path.join(probe, "scenario.yaml")) as f:
        transition = transition_of(f.read())

    variants = {
        "7 modes": [],
        "4 modes": ["estimator.stuck_branch=false"],
        "4, halved": ["estimator.stuck_branch=false", "estimator.transition=" + matrix_text(scaled_transition(transition, 0.5))],
        "7, doubled": ["estimator.transition=" + matrix_text(scaled_transition(transition, 2.0))],
    }
    jobs = [(name, seed) for name in variants for seed in range(1, args.seeds + 1)]

    def fly(job):
        name, seed = job
        out = os.path.join(args.out, f"{name.replace(' ', '').replace(',', '-')}-{seed}")
        command = [args.cli, "run", "--no-figures", "--scenario", args.scenario, "--seed", str(seed), "--out", out]
        for setting in variants[name]:
            command += ["--set", setting]
        subprocess.run(command, check=True, capture_output=True)
        with open(os.path.join(out, "metrics.json")) as f:
            return name, json.load(f)

    results = {}
    with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
        for i, (name, metrics) in enumerate(pool.map(fly, jobs), 1):
            results.setdefault(name, []).append(metrics)
            print(f"stuck_branch_decomposition: [{i}/{len(jobs)}]", file=sys.stderr)

    for estimator in ("modified_imm", "classic_imm"):
        intervals = results["7 modes"][0]["intervals"]
        print(f"\n{estimator}, {args.scenario}, seeds 1-{args.seeds}: identification accuracy per interval\n")
        print("| interval | " + " | ".join(variants) + " |")
        print("|---|" + "---|" * len(variants))
        for i, interval in enumerate(intervals):
            cells = [statistics.mean(m["estimators"][estimator]["identification_accuracy_per_interval"][i]
                                     for m in results[name]) for name in variants]
            label = f"{interval['label']} {interval['start']:g}-{interval['end']:g} s"
            print(f"| {label} | " + " | ".join(f"{c:.3f}" for c in cells) + " |")
        for key, title in (("identification_accuracy", "all steps"), ("false_alarm_rate", "false alarms")):
            cells = [statistics.mean(m["estimators"][estimator][key] for m in results[name]) for name in variants]
            print(f"| {title} | " + " | ".join(f"{c:.3f}" for c in cells) + " |")


if __name__ == "__main__":
    main()
