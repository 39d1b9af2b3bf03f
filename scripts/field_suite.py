#!/usr/bin/env python3
"""The field test bench's development suite: labelled faults injected into the shared PX4
flight logs, evaluated by `copterhealth evaluate`, scored by `copterhealth score`.

    python3 scripts/field_suite.py --cli build/copterhealth --logs ../shared/data/flightlogs --out suite
    python3 scripts/field_suite.py ... --subset          # the few cases CI scores
    python3 scripts/field_suite.py ... --set use_reports=0  # any setting of evaluate, every case
    python3 scripts/field_suite.py ... --compare OTHER      # also OUT/comparison.md: OTHER's scores -> these

Writes OUT/cases/NAME.ulg and NAME.labels.json, OUT/eval/NAME/ (evaluate's outputs),
OUT/batch.json and OUT/scores.json (the logs without a fault of their own), OUT/batch-own-fault.json
and OUT/scores-own-fault.json (the fmuv5 hops log, faulty in its GPS as flown) and OUT/table.md
(the tables of docs/real-flights.md).
Every case is injected with seed 1. The magnitudes and where they come from:
docs/field-test-bench.md.
"""
import argparse
import concurrent.futures
import json
import os
import statistics
import subprocess
import sys
from collections import OrderedDict

# The three PX4 vehicles, each with a fault window inside its airborne time (seconds since the
# log's first timestamp; the airborne intervals are in each case's labels), and the sensor the
# log is faulty in as flown, or None. The fmuv5 hops log's autopilot never fuses its GPS (its
# receiver fails the pre-flight accuracy and drift checks): its copies are no clean negatives
# and its injected faults come on top of a GPS fault, so it is scored apart.
LOGS = OrderedDict([
    ("quad", ("px4_fmuv3_quad_mission_rtl.ulg", 15, 12, None)),
    ("octo", ("px4_cubeorange_octo_lowbatt_failsafe_kill.ulg", 30, 20, None)),
    ("hops", ("px4_fmuv5_quad_hops_gps_rejected.ulg", 2, 5, "GPS")),
])

# (name, SPEC without the window): from barely visible to gross.
FAULTS = [
    ("gps-noise-2m", "gps.noise:std=2"),
    ("gps-noise-5m", "gps.noise:std=5"),
    ("gps-noise-15m", "gps.noise:std=15"),
    ("gps-drift-0.05", "gps.drift:rate=0.05"),
    ("gps-drift-0.1", "gps.drift:rate=0.1"),
    ("gps-drift-0.2", "gps.drift:rate=0.2"),
    ("gps-drift-1", "gps.drift:rate=1"),
    ("gps-step-10m", "gps.drift:offset=10"),
    ("gps-stuck", "gps.stuck"),
    ("gps-dropout", "gps.dropout"),
    ("gps-sats-5", "gps.satellites:count=5"),
    ("gps-sats-3-2d", "gps.satellites:count=3,fix=2,accuracy=degrade"),
    ("gps-jamming", "gps.jamming:std=3"),
    ("baro-noise-0.5m", "baro.noise:std=0.5"),
    ("baro-noise-3m", "baro.noise:std=3"),
    ("baro-drift-0.02", "baro.drift:rate=0.02"),
    ("baro-drift-0.05", "baro.drift:rate=0.05"),
    ("baro-drift-0.1", "baro.drift:rate=0.1"),
    ("baro-drift-0.5", "baro.drift:rate=0.5"),
    ("baro-step-5m", "baro.drift:offset=5"),
    ("baro-stuck", "baro.stuck"),
    ("baro-dropout", "baro.dropout"),
    ("mag-noise-0.02", "mag.noise:std=0.02"),
    ("mag-noise-0.1", "mag.noise:std=0.1"),
    ("mag-bias-0.1", "mag.bias:x=0.1"),
    ("mag-bias-0.3", "mag.bias:x=0.3"),
    ("mag-rotation-15", "mag.rotation:deg=15"),
    ("mag-rotation-60", "mag.rotation:deg=60"),
    ("mag-disturbance-0.1", "mag.disturbance:gain=0.1"),
    ("mag-disturbance-0.4", "mag.disturbance:gain=0.4"),
    ("mag-stuck", "mag.stuck"),
    ("mag-dropout", "mag.dropout"),
]
# The faults of visible size: those that change how the sensor reports (stops, repeats, the
# receiver's own checks), or whose effect on the reading reaches twice the model's nominal std
# of that reading (GPS 0.7 m, barometer 1.2 m, heading 0.2 rad with a horizontal field of about
# 0.2 gauss): docs/field-test-bench.md. The others are kept to show where detection ends.
NOT_VISIBLE = {
    "gps-drift-0.05",        # slow drifts (GPS multipath): 0.6-1 m by the window's end
    "gps-drift-0.1",         # 1.2-2 m by the window's end
    "gps-drift-0.2",         # 0.2 m/s: 1.4 m only after 7 s, and below the drift check's 0.2 m/s
    "baro-noise-0.5m",       # below the barometer's 1.2 m
    "baro-drift-0.02",       # slow drifts (thermal): 0.24-0.4 m by the window's end
    "baro-drift-0.05",       # 0.6-1 m by the window's end
    "baro-drift-0.1",        # 1.2-2 m by the window's end, about the barometer's noise
    "mag-noise-0.02",        # about 0.1 rad of heading
    "mag-bias-0.1",          # up to 0.46 rad of heading, less on most headings; |B| within 10-20%
    "mag-rotation-15",       # 0.26 rad
    "mag-disturbance-0.1",   # 0.05 gauss at hover thrust
}
# The GPS faults through which the position estimate is held to the autopilot's (noise of 5-10 m
# and more, a drift of 1 m/s).
THROUGH_GPS_FAULT = ("gps-noise-5m", "gps-noise-15m", "gps-drift-1")
SUBSET = [("quad", "gps-drift-1"), ("quad", "baro-step-5m"), ("quad", "mag-rotation-60"), ("quad", None)]


def cases(subset):
    """(case name, log key, fault name or None for the clean negative)."""
    out = []
    for key in LOGS:
        out.append((f"{key}-clean", key, None))
        out.extend((f"{key}-{name}", key, name) for name, _ in FAULTS)
    if subset:
        keep = {(k, f) for k, f in SUBSET}
        out = [c for c in out if (c[1], c[2]) in keep]
    return out


def run(command):
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        sys.exit(f"field_suite: {' '.join(command)} failed ({result.returncode}):\n{result.stderr}")
    return result


def build_case(cli, logs, out, case, settings=()):
    name, key, fault = case
    log, start, duration, _ = LOGS[key]
    specs = dict(FAULTS)
    command = [cli, "inject", "--input", os.path.join(logs, log), "--seed", "1",
               "--out", os.path.join(out, "cases", name + ".ulg")]
    if fault is not None:
        spec = specs[fault]
        command += ["--fault", f"{spec}{',' if ':' in spec else ':'}start={start},duration={duration}"]
    run(command)
    command = [cli, "evaluate", "--input", os.path.join(out, "cases", name + ".ulg"), "--no-figures",
               "--out", os.path.join(out, "eval", name)]
    for setting in settings:
        command += ["--set", setting]
    run(command)
    return name


def visible(cases):
    return [c for c in cases if c["positive"] and c["name"].split("-", 1)[1] not in NOT_VISIBLE]


def detected_share(cases):
    return f"{sum(bool(c['detected']) for c in cases)}/{len(cases)}"


def detected_cell(group):
    """A table's "detected" cell: faults detected, or clean negatives that read clean."""
    if group[0]["positive"]:
        return detected_share(group)
    return f"clean {sum(bool(c['clean']) for c in group)}/{len(group)}"


def by_kind(cases):
    """The cases grouped by fault kind (the name after the log key), in order."""
    rows = OrderedDict()
    for case in cases:
        rows.setdefault(case["name"].split("-", 1)[1], []).append(case)
    return rows


def table(scores, own):
    """Markdown: one row per fault kind with a value per log without a fault of their own (in
    the order of LOGS), their totals, then the logs with one (`own`: their scores, or None)."""
    lines = ["| case | logs | detected | first alarm correct | dominant status | delay [s] | let go [s] | "
             "pre-onset false alarms | Brier | position error p95 [m] | aligned [m] |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]

    def cell(values, fmt):
        return " ".join("-" if v is None else fmt % v for v in values)

    for kind, group in by_kind(scores["cases"]).items():
        positive = group[0]["positive"]
        first = f"{sum(bool(c['first_alarm_correct']) for c in group)}/{len(group)}" if positive else "-"
        dominant = " ".join(str(c["dominant_mode"]) for c in group) if positive else "-"
        lines.append(f"| {kind} | {len(group)} | {detected_cell(group)} | {first} | {dominant} | "
                     f"{cell([c['delay_s'] for c in group], '%.2f')} | "
                     f"{cell([c.get('release_s') for c in group], '%.1f')} | "
                     f"{cell([c['pre_onset_false_alarm_share'] for c in group], '%.3f')} | "
                     f"{cell([c['brier'] for c in group], '%.3f')} | "
                     f"{cell([c['position_error_p95_m'] for c in group], '%.1f')} | "
                     f"{cell([c['position_error_p95_aligned_m'] for c in group], '%.1f')} |")
    t = scores["totals"]

    def fmt(v, f):
        return "-" if v is None else f % v

    lines.append("")
    lines.append(f"Totals over {t['cases']} cases: detected {t['detected']}/{t['positives']}, first alarm correct "
                 f"{t['first_alarm_correct']}/{t['positives']}, clean negatives {t['negatives_clean']}/{t['negatives']}; "
                 f"median delay {fmt(t['delay_median_s'], '%.2f')} s; the expected status let go "
                 f"{fmt(t.get('release_median_s'), '%.1f')} s after the fault's end (median; largest "
                 f"{fmt(t.get('release_max_s'), '%.1f')} s); false alarms before onset "
                 f"{fmt(t['pre_onset_false_alarm_share'], '%.3f')} of the airborne time "
                 f"({fmt(t['false_alarm_episodes_per_min'], '%.1f')} episodes per minute); mean Brier "
                 f"{fmt(t['brier_mean'], '%.3f')}; mean position error p95 {fmt(t['position_error_p95_mean_m'], '%.1f')} m "
                 f"({fmt(t['position_error_p95_aligned_mean_m'], '%.1f')} m aligned).")
    lines.append("")
    lines.append(f"Faults of visible size detected: {detected_share(visible(scores['cases']))}.")
    through = [c for c in scores["cases"] if c["name"].split("-", 1)[1] in THROUGH_GPS_FAULT]
    lines.append("")
    lines.append("Position error p95 over the 10 s after onset, as is / aligned [m]: " + "; ".join(
        f"{c['name']} {fmt(c['position_error_p95_m'], '%.1f')} / {fmt(c['position_error_p95_aligned_m'], '%.1f')}"
        for c in through) + ".")
    negatives = [c for c in scores["cases"] if not c["positive"]]
    lines.append("")
    lines.append("False alarms in the clean negatives' airborne time: " + ", ".join(
        f"{c['name'].split('-', 1)[0]} {fmt(c['pre_onset_false_alarm_share'], '%.3f')}"
        f" of {c['pre_onset_airborne_s']:.0f} s" for c in negatives) + ".")
    if own is not None:
        lines.append("")
        lines.append(own_fault_summary(own))
    return "\n".join(lines) + "\n"


def own_fault_summary(own):
    """Markdown: per log with a fault of its own, the verdicts on its uninjected copy and the
    injected faults found on top of its fault."""
    parts = []
    for key, (_, _, _, sensor) in LOGS.items():
        group = [c for c in own["cases"] if c["name"].startswith(key + "-")]
        if sensor is None or not group:
            continue
        copy = next(c for c in group if not c["positive"])
        seconds = [sum(row[mode] for row in copy["confusion_s"]) for mode in range(len(copy["confusion_s"][0]))]
        shares = ", ".join(f"{mode}: {s / sum(seconds):.0%}" for mode, s in enumerate(seconds) if s > 0)
        injected = [c for c in group if c["positive"]]
        by_sensor = ", ".join(
            f"{name} {detected_share([c for c in injected if c['name'].startswith(f'{key}-{prefix}-')])}"
            for prefix, name in (("gps", "GPS"), ("baro", "barometer"), ("mag", "compass")))
        parts.append(f"{key} (its {sensor} is faulty as flown): the uninjected copy's verdicts by mode_id over its "
                     f"airborne {copy['pre_onset_airborne_s']:.1f} s: {shares}; injected faults detected on top of "
                     f"it {detected_share(injected)} ({by_sensor}), of visible size {detected_share(visible(injected))}.")
    return "Logs with a fault of their own, scored apart: " + " ".join(parts)


def comparison(scores, before):
    """Markdown: per fault kind, the suite before -> now (detected, median delay, position error)."""
    def median(values, fmt):
        values = [v for v in values if v is not None]
        return fmt % statistics.median(values) if values else "-"

    old = by_kind(before["cases"])
    lines = ["| case | detected | median delay [s] | position error p95 [m] |", "|---|---|---|---|"]
    for kind, group in by_kind(scores["cases"]).items():
        prior = old.get(kind, [])
        cells = [f"{detected_cell(prior) if prior else '-'} → {detected_cell(group)}"]
        for key, fmt in (("delay_s", "%.2f"), ("position_error_p95_m", "%.1f")):
            cells.append(f"{median([c[key] for c in prior], fmt)} → {median([c[key] for c in group], fmt)}")
        lines.append(f"| {kind} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def score(cli, out, suffix, todo):
    """Scores the cases of `todo` with `copterhealth score` into OUT/scores{suffix}.json."""
    batch = {"cases": [{"labels": f"cases/{name}.labels.json", "flight": f"eval/{name}/flight.csv",
                        "reference": f"eval/{key}-clean/flight.csv"} for name, key, _ in todo]}
    with open(os.path.join(out, f"batch{suffix}.json"), "w") as f:
        json.dump(batch, f, indent=2)
    run([cli, "score", "--batch", os.path.join(out, f"batch{suffix}.json"),
         "--json", os.path.join(out, f"scores{suffix}.json")])
    with open(os.path.join(out, f"scores{suffix}.json")) as f:
        return json.load(f)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cli", default="build/copterhealth")
    parser.add_argument("--logs", default=os.path.join("..", "shared", "data", "flightlogs"))
    parser.add_argument("--out", default="field-suite")
    parser.add_argument("--subset", action="store_true", help="only the few cases CI scores")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="a setting of `evaluate` for every case (repeatable)")
    parser.add_argument("--compare", metavar="DIR",
                        help="another suite's output: also write OUT/comparison.md, DIR's scores -> these")
    args = parser.parse_args()
    for sub in ("cases", "eval"):
        os.makedirs(os.path.join(args.out, sub), exist_ok=True)
    todo = cases(args.subset)
    with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
        for i, name in enumerate(pool.map(lambda c: build_case(args.cli, args.logs, args.out, c, args.set), todo), 1):
            print(f"field_suite: [{i}/{len(todo)}] {name}", file=sys.stderr)
    own_fault = {key for key, (_, _, _, sensor) in LOGS.items() if sensor is not None}
    scores = score(args.cli, args.out, "", [c for c in todo if c[1] not in own_fault])
    own_cases = [c for c in todo if c[1] in own_fault]
    own = score(args.cli, args.out, "-own-fault", own_cases) if own_cases else None
    with open(os.path.join(args.out, "table.md"), "w") as f:
        f.write(table(scores, own))
    print(open(os.path.join(args.out, "table.md")).read())
    if args.compare:
        with open(os.path.join(args.compare, "scores.json")) as f:
            before = json.load(f)
        with open(os.path.join(args.out, "comparison.md"), "w") as f:
            f.write(comparison(scores, before))
        print(open(os.path.join(args.out, "comparison.md")).read())


if __name__ == "__main__":
    main()
