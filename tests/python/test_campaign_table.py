"""Tests of python/report/campaign_table.py on a hand-written campaign summary."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "python" / "report" / "campaign_table.py"


def metric(mean, low, high, n=10):
    return {"n": n, "mean": mean, "std": 0.0, "ci95": [low, high]}


NAMES = ["position_rmse", "identification_accuracy", "false_alarm_rate", "no_mode_share",
         "detection_delay", "detected_share", "brier", "brier_threshold", "mean_H",
         "time_per_cycle_us"]


def summary():
    modified = {name: metric(0.5, 0.4, 0.6) for name in NAMES}
    modified["identification_accuracy"] = metric(0.981, 0.977, 0.985)
    ekf = {name: metric(1.0, 0.9, 1.1) for name in NAMES}
    ekf["identification_accuracy"] = {"n": 0, "mean": None, "std": None, "ci95": [None, None]}
    return {"scenario": "paper", "runs": 10, "seed": 1, "estimators": ["ekf", "modified_imm"],
            "set": {}, "points": [{"label": "estimator.policy=drop", "sweep": {"estimator.policy": "drop"},
                                   "estimators": {"ekf": ekf, "modified_imm": modified}}]}


def run(tmp_path, document):
    path = tmp_path / "summary.json"
    path.write_text(json.dumps(document), encoding="utf-8")
    return subprocess.run([sys.executable, str(SCRIPT), str(tmp_path)], capture_output=True, text=True)


def test_one_row_per_point_and_estimator_with_mean_and_ci_half_width(tmp_path):
    result = run(tmp_path, summary())
    assert result.returncode == 0, result.stderr
    rows = [line for line in result.stdout.splitlines() if line.startswith("| ")]
    assert rows[0].startswith("| policy | estimator | RMSE [m] | accuracy |")
    assert len(rows) == 3  # header + ekf + modified_imm
    ekf_cells = [c.strip() for c in rows[1].strip("|").split("|")]
    modified_cells = [c.strip() for c in rows[2].strip("|").split("|")]
    assert ekf_cells[:4] == ["drop", "ekf", "1.000 ± 0.100", "—"]
    assert modified_cells[3] == "0.981 ± 0.004"
    assert modified_cells[-2:] == ["—", "—"]  # no predicted health in this summary
    assert "paper scenario, 10 runs per cell, campaign seed 1" in result.stdout


def test_unreadable_summary_is_refused_with_its_path(tmp_path):
    (tmp_path / "summary.json").write_text("{not json", encoding="utf-8")
    result = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path)], capture_output=True, text=True)
    assert result.returncode == 2
    assert "summary.json" in result.stderr
