#!/usr/bin/env python3
"""Markdown tables of campaign summaries.

Usage: campaign_table.py SUMMARY_JSON_OR_DIR...

For every `summary.json` written by `copterhealth campaign`, prints one table with a row per
sweep point and estimator: the swept values, then the mean and the half-width of the 95 %
confidence interval (Student t, as in summary.json) of the metrics. Standard library only.
"""
import json
import math
import os
import sys

COLUMNS = [
    ("position_rmse", "RMSE [m]", 3),
    ("identification_accuracy", "accuracy", 3),
    ("false_alarm_rate", "false alarms", 4),
    ("no_mode_share", "no mode", 3),
    ("detected_share", "detected onsets", 2),
    ("detection_delay", "mean delay [s]", 2),
    ("brier", "Brier H", 4),
    ("brier_threshold", "Brier 0/1", 4),
    # The predicted health at the longest horizon (docs/health-prediction.md): its Brier score
    # and by how much it beats H(k) as the forecast of the same event.
    ("brier_pred", "Brier H_N", 4),
    ("brier_pred_gain_current_H", "H - H_N", 4),
]


def cell(metric, digits):
    """'mean ± half-width' of one aggregate, '—' when the metric has no finite value."""
    mean = metric.get("mean")
    if mean is None or metric.get("n", 0) == 0:
        return "—"
    low, high = metric.get("ci95", [None, None])
    if low is None or high is None or not math.isfinite(high - low):
        return "%.*f" % (digits, mean)
    return "%.*f ± %.*f" % (digits, mean, digits, (high - low) / 2)


def table(summary):
    points = summary["points"]
    keys = list(points[0]["sweep"].keys()) if points else []
    header = [k.replace("estimator.", "") for k in keys] + ["estimator"] + [title for _, title, _ in COLUMNS]
    lines = [
        "%s scenario, %d runs per cell, campaign seed %d%s" % (
            summary["scenario"], summary["runs"], summary["seed"],
            "".join(", %s=%s" % kv for kv in summary.get("set", {}).items())),
        "",
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
    ]
    for point in points:
        for estimator, metrics in point["estimators"].items():
            row = [str(point["sweep"][k]) for k in keys] + [estimator]
            # A summary from before a metric existed has none: its cell is empty.
            row += [cell(metrics.get(name, {}), digits) for name, _, digits in COLUMNS]
            lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def main(argv):
    if not argv:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    for path in argv:
        if os.path.isdir(path):
            path = os.path.join(path, "summary.json")
        try:
            with open(path, encoding="utf-8") as stream:
                summary = json.load(stream)
        except (OSError, ValueError) as error:
            print("campaign_table: %s: %s" % (path, error), file=sys.stderr)
            return 2
        print(table(summary))
        print()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
