"""Tests of python/report/make_report.py on a small synthetic `copterhealth run` output.

Run from the repository root with a python3 that has NumPy and matplotlib (Debian's):
    /usr/bin/python3 -m pytest tests/python
No network; everything happens in pytest's tmp directories.
"""

import copy
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

np = pytest.importorskip("numpy", reason="the report needs NumPy (Debian: python3-numpy)")
pytest.importorskip("matplotlib", reason="the report needs matplotlib (Debian: python3-matplotlib)")

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "python" / "report" / "make_report.py"
sys.path.insert(0, str(SCRIPT.parent))
import make_report  # noqa: E402

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
T = 0.01
STEPS = 300
# Three intervals of one second: healthy, GPS noise, barometer lost (docs/formats.md: step k
# covers ((k-1)T, kT], so interval [a, b) holds the steps a/T+1 .. b/T).
INTERVALS = [
    {"start": 0.0, "end": 1.0, "status": 1, "label": "none"},
    {"start": 1.0, "end": 2.0, "status": 2, "label": "gps_noise"},
    {"start": 2.0, "end": 3.0, "status": 3, "label": "baro_lost"},
]
FLIGHT_HEADER = ("k,t,mode_true,anomaly,px,py,pz,y_px,y_py,y_pz,est_px,est_py,est_pz,est_vx,"
                 "est_vy,est_vz,est_phi,est_theta,est_psi,est_wphi,est_wtheta,est_wpsi,P_px_px,"
                 "P_px_py,P_px_pz,P_py_py,P_py_pz,P_pz_pz,mu_1,mu_2,mu_3,mu_4,mode_id,H,"
                 "H_threshold,pM_x,pM_y,pM_z").split(",")
# A column appended by a later version: the report must select by name and ignore it.
EXTRA_COLUMN = "future_column"
PREDICTION_COLUMNS = ["H_pred_1s", "H_pred_5s"]
ESTIMATORS = ("ekf", "classic_imm", "modified_imm")
SCENARIO_YAML = ("name: synthetic\n# a comment with <angle brackets> & an ampersand\n"
                 "duration: 3\nT: 0.01\n")


def _write_flight(directory, estimator, rng):
    k = np.arange(1, STEPS + 1)
    t = k * T
    mode_true = np.where(t <= 1.0, 1, np.where(t <= 2.0, 2, 3))
    anomaly = np.where(t <= 1.0, "none", np.where(t <= 2.0, "gps_noise", "baro_lost"))
    truth = np.stack([0.05 * np.sin(t), 0.05 * np.cos(t), -5.0 + 0.3 * np.clip(t - 2.0, 0, None)], 1)
    measured = truth + rng.normal(0.0, 0.1, truth.shape)
    estimate = truth + rng.normal(0.0, 0.02, truth.shape)
    variance = np.full(STEPS, 0.0004)
    mission = np.tile([0.0, 0.0, -5.0], (STEPS, 1))
    H = np.clip(1.0 - 0.8 * (t > 2.0) + rng.normal(0.0, 0.02, STEPS), 0.0, 1.0)
    rule = (np.linalg.norm(estimate - mission, axis=1) <= 0.3).astype(int)
    is_imm = estimator != "ekf"
    lines = [",".join(FLIGHT_HEADER + [EXTRA_COLUMN] + PREDICTION_COLUMNS)]
    for i in range(STEPS):
        if is_imm:
            mu = np.full(4, 0.02)
            mu[mode_true[i] - 1] = 0.94
            recognised = str(mode_true[i] if i % 7 else 0)
            mu_cells = ["%.17g" % v for v in mu]
        else:
            mu_cells, recognised = ["", "", "", ""], ""
        cells = ([str(k[i]), "%g" % t[i], str(mode_true[i]), anomaly[i]]
                 + ["%.17g" % v for v in truth[i]] + ["%.17g" % v for v in measured[i]]
                 + ["%.17g" % v for v in estimate[i]] + ["0"] * 9
                 + ["%.17g" % variance[i], "0", "0", "%.17g" % variance[i], "0",
                    "%.17g" % variance[i]]
                 + mu_cells + [recognised, "%.17g" % H[i], str(rule[i])]
                 + ["%.17g" % v for v in mission[i]] + ["x"]
                 + ["%.17g" % min(H[i], 0.9), "%.17g" % min(H[i], 0.8)])
        lines.append(",".join(cells))
    (directory / estimator).mkdir(parents=True)
    (directory / estimator / "flight.csv").write_text("\n".join(lines) + "\n")
    windows = ["t_start,t_end,H_interval"] + [
        "%g,%g,%.6g" % (a, a + 1.0, H[(t > a) & (t <= a + 1.0)].min()) for a in (0.0, 1.0, 2.0)]
    (directory / estimator / "interval_health.csv").write_text("\n".join(windows) + "\n")
    event = (np.linalg.norm(truth - mission, axis=1) <= 0.3).astype(float)
    return float(np.mean((H - event) ** 2)), float(np.mean((rule - event) ** 2))


def _estimator_metrics(estimator, accuracy):
    is_imm = estimator != "ekf"
    reliability = [{"bin_low": b / 10, "bin_high": (b + 1) / 10, "count": 0, "mean_H": None,
                    "observed": None} for b in range(10)]
    reliability[1].update(count=90, mean_H=0.17, observed=0.05)
    reliability[9].update(count=210, mean_H=0.99, observed=0.97)
    return {
        "position_rmse": {"ekf": 0.4321, "classic_imm": 0.0456, "modified_imm": 0.1234}[estimator],
        "position_rmse_per_interval": [0.02, 0.05, 0.3],
        "identification_accuracy": accuracy if is_imm else None,
        "identification_accuracy_per_interval": [0.99, 0.6, 0.0] if is_imm else [None] * 3,
        "confusion_matrix": {"rows": ["q1", "q2", "q3", "q4"],
                             "columns": ["none", "q1", "q2", "q3", "q4"],
                             "counts": [[10, 90, 0, 0, 0], [5, 35, 60, 0, 0],
                                        [0, 100, 0, 0, 0], [0, 0, 0, 0, 0]]} if is_imm else None,
        "detection_delay": [{"onset": 1.0, "status": 2, "label": "gps_noise", "delay": 0.07},
                            {"onset": 2.0, "status": 3, "label": "baro_lost", "delay": None}]
        if is_imm else [],
        "false_alarm_rate": 0.0125 if is_imm else None,
        "no_mode_share": 0.14 if is_imm else None,
        "brier": {"ekf": 0.2, "classic_imm": 0.11, "modified_imm": 0.09}[estimator],
        "brier_threshold": 0.25,
        "reliability": reliability,
        "mean_H_per_interval": [0.99, 0.98, 0.2],
        "prediction": [{"horizon": h, "column": "H_pred_%gs" % h, "forecasts": 3, "event_rate": 0.67,
                        "brier": 0.1, "brier_current_H": 0.12, "brier_threshold": 0.3,
                        "reliability": reliability} for h in (1.0, 5.0)],
        "time_per_cycle_us": {"ekf": 3.5, "classic_imm": 20.25, "modified_imm": 22.75}[estimator],
    }


def build_outdir(directory, modified_accuracy=0.8, classic_accuracy=0.7, true_briers=False):
    """A synthetic OUTDIR. Brier scores are set by hand (to steer the reading) unless
    true_briers, which computes them from the flights as `copterhealth run` does."""
    rng = np.random.default_rng(5)
    directory.mkdir(parents=True, exist_ok=True)
    metrics = {"scenario": "synthetic", "seed": 4242, "eps": 0.3, "region": "ball", "window": 1.0,
               "steps": STEPS, "T": T, "status_names": ["healthy", "gps", "baro", "compass"],
               "intervals": INTERVALS, "estimators": {}}
    for estimator in ESTIMATORS:
        brier, brier_threshold = _write_flight(directory, estimator, rng)
        accuracy = modified_accuracy if estimator == "modified_imm" else classic_accuracy
        metrics["estimators"][estimator] = _estimator_metrics(estimator, accuracy)
        if true_briers:
            metrics["estimators"][estimator].update(brier=brier, brier_threshold=brier_threshold)
    (directory / "metrics.json").write_text(json.dumps(metrics, indent=1))
    (directory / "scenario.yaml").write_text(SCENARIO_YAML)
    return metrics


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """One run of the script as a user runs it; every test below reads its output."""
    outdir = tmp_path_factory.mktemp("run") / "out"
    metrics = build_outdir(outdir)
    completed = subprocess.run([sys.executable, str(SCRIPT), str(outdir)], capture_output=True,
                               text=True, timeout=120)
    html = (outdir / "report.html").read_text(encoding="utf-8") \
        if (outdir / "report.html").exists() else ""
    return outdir, metrics, completed, html


def test_script_succeeds(report):
    _outdir, _metrics, completed, _html = report
    assert completed.returncode == 0, completed.stderr


def test_every_figure_is_a_png(report):
    outdir = report[0]
    names = [entry[0] for entry in make_report.FIGURES]
    expected = {"fig06_measurements_estimates.png", "fig07_truth_expected_estimates.png",
                "fig08_estimation_error_shs_vs_scs.png", "fig09_mode_probabilities.png",
                "fig10_recognised_modes.png", "fig11_health_degree_modified_imm.png",
                "fig12_health_degree_ekf.png", "fig13_threshold_rule.png",
                "reliability_diagram.png", "confusion_matrices.png", "predicted_health.png",
                "prediction_reliability.png"}
    assert set(names) == expected
    for name in names:
        data = (outdir / "figures" / name).read_bytes()
        assert data.startswith(PNG_SIGNATURE), name
        assert len(data) > 5000, name
    leftovers = [p.name for p in (outdir / "figures").iterdir() if p.name.startswith(".tmp-")]
    assert not leftovers


def test_no_figure_is_a_placeholder(report):
    _outdir, _metrics, completed, html = report
    assert "not drawn" not in completed.stderr
    assert "not drawn" not in html


def test_html_references_every_figure_relatively(report):
    html = report[3]
    for name, *_rest in make_report.FIGURES:
        assert 'src="figures/%s"' % name in html, name


def test_html_loads_nothing_from_the_network(report):
    html = report[3]
    references = re.findall(r"""(?:src|href)\s*=\s*["']?([^"'\s>]*)""", html, flags=re.I)
    references += re.findall(r"""url\(\s*["']?([^"')]*)""", html, flags=re.I)
    assert references, "expected at least the figure references"
    for reference in references:
        assert not re.match(r"(?:https?:)?//", reference, flags=re.I), reference
    assert "http://" not in html and "https://" not in html
    assert "<script" not in html.lower()
    assert "<link" not in html.lower()


def test_html_shows_estimators_and_numbers(report):
    _outdir, metrics, _completed, html = report
    for estimator in ESTIMATORS:
        assert estimator in html
        assert make_report.ESTIMATOR_NAMES[estimator] in html
    assert "synthetic" in html and "4242" in html
    # Numbers from metrics.json, as the tables print them.
    assert "0.123" in html          # modified IMM position RMSE 0.1234 m
    assert "80.0 %" in html         # modified IMM identification accuracy
    assert "1.25 %" in html         # false-alarm rate 0.0125
    assert "0.0900" in html         # modified IMM Brier score
    assert "22.8" in html           # modified IMM time per cycle
    assert "0.07 s" in html         # detection delay
    assert "never" in html          # the null delay
    assert metrics["estimators"]["ekf"]["identification_accuracy"] is None
    assert "—" in html              # nulls are shown as a dash


def test_html_escapes_the_scenario_text(report):
    html = report[3]
    assert "&lt;angle brackets&gt; &amp; an ampersand" in html
    assert "<angle brackets>" not in html


def test_reading_follows_the_numbers(tmp_path):
    better = tmp_path / "better"
    build_outdir(better, modified_accuracy=0.8, classic_accuracy=0.7)
    html = Path(make_report.make_report(str(better), figures=False).html_path).read_text("utf-8")
    assert "the modified IMM is better than the classic one" in html
    assert "never recognises the true status in 2–3 s (baro lost)" in html

    worse = tmp_path / "worse"
    build_outdir(worse, modified_accuracy=0.6, classic_accuracy=0.7)
    html = Path(make_report.make_report(str(worse), figures=False).html_path).read_text("utf-8")
    assert "the modified IMM is worse than the classic one" in html


def test_reading_compares_brier_scores(report):
    html = report[3]
    # H of the modified IMM 0.09 against the EKF's 0.2 and its own 0/1 rule's 0.25.
    assert "H of the modified IMM (SHS) is better than H of the EKF" in html
    assert "H of the modified IMM (SHS) is better than the 0/1 rule" in html


def _rewrite_flight(path, change):
    """Rewrites flight.csv row by row: change(row) edits the dict of one row in place."""
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    rows = []
    for line in lines[1:]:
        row = dict(zip(header, line.split(",")))
        change(row)
        rows.append(",".join(row[c] for c in header))
    path.write_text("\n".join([lines[0]] + rows) + "\n")


def test_reading_says_why_h_is_flat_and_where_it_overstates(tmp_path):
    build_outdir(tmp_path)

    def always_inside(row):  # the vehicle at pM throughout, H = 1
        row.update(px="0", py="0", pz="-5", H="1")

    def fooled(row):  # in the barometer-lost interval the vehicle is 1 m below pM, H stays 1
        row.update(H="1", px="0", py="0", est_px="0.01", est_py="0", est_pz="-5.02")
        row["pz"] = "-6" if float(row["t"]) > 2.0 else "-5"

    _rewrite_flight(tmp_path / "modified_imm" / "flight.csv", always_inside)
    _rewrite_flight(tmp_path / "ekf" / "flight.csv", fooled)
    # the classic IMM's vehicle at pM throughout while its synthetic H falls to about 0.2 after 2 s
    _rewrite_flight(tmp_path / "classic_imm" / "flight.csv", lambda row: row.update(px="0", py="0", pz="-5"))
    html = Path(make_report.make_report(str(tmp_path), figures=False).html_path).read_text("utf-8")
    glance = html[html.index("Does H drop, and why?"):html.index("<h2>Summary</h2>")]
    assert ("H of the modified IMM (SHS) stays at 1: its vehicle never leaves the set (largest deviation 0 m "
            "against eps = 0.3 m)") in glance
    assert "The vehicle of the EKF (single model, SCS) is outside the set on 33.3 % of the steps" in glance
    assert "The vehicle of the classic IMM (SHS) never leaves the set, yet its mean H is 0.7" in glance
    assert "No step of the flights of the classic IMM (SHS) and the modified IMM (SHS) is outside the set" in html
    assert "says nothing about H" in html
    assert ("Modified IMM (SHS): the vehicle&#x27;s largest deviation from pM is 0 m against eps = 0.3 m "
            "(outside the set on 0.0 % of the steps)") in html
    assert "So H has no drop to show" in html
    assert ("2–3 s (baro lost): mean H 1.00 while the vehicle is inside on 0 %, its estimate 0.022 m "
            "from pM and the vehicle 1.0 m (medians)") in html
    # the GPS-noise interval, inside the set, is not called overstated
    assert "1–2 s (GPS noise): mean H" not in html


def test_missing_metrics_is_a_clear_error(tmp_path):
    completed = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path)], capture_output=True,
                               text=True, timeout=60)
    assert completed.returncode == 2
    assert "metrics.json" in completed.stderr
    assert not (tmp_path / "report.html").exists()


def test_without_matplotlib_the_report_is_still_written(tmp_path):
    outdir = tmp_path / "out"
    build_outdir(outdir)
    hide_matplotlib = ("import runpy, sys; sys.modules['matplotlib'] = None; "
                       "sys.argv = [sys.argv[1], sys.argv[2]]; "
                       "runpy.run_path(sys.argv[0], run_name='__main__')")
    completed = subprocess.run([sys.executable, "-c", hide_matplotlib, str(SCRIPT), str(outdir)],
                               capture_output=True, text=True, timeout=60)
    assert completed.returncode == 3, completed.stderr
    assert "matplotlib" in completed.stderr
    html = (outdir / "report.html").read_text(encoding="utf-8")
    assert "modified_imm" in html and "python3-matplotlib" in html
    assert not (outdir / "figures").exists()


def test_missing_flight_gives_placeholders_not_a_crash(tmp_path):
    outdir = tmp_path / "out"
    build_outdir(outdir)
    (outdir / "classic_imm" / "flight.csv").unlink()
    result = make_report.make_report(str(outdir), dpi=60)
    for path in result.figure_paths:
        assert Path(path).read_bytes().startswith(PNG_SIGNATURE)
    assert any("fig09" in note and "classic_imm/flight.csv" in note for note in result.notes)


def test_csv_reader_selects_by_name_and_reads_empty_cells_as_nan(tmp_path):
    path = tmp_path / "f.csv"
    path.write_text("k,anomaly,mu_1,later\n1,none,,a\n2,gps_noise,0.5,b\n")
    columns = make_report.read_csv_columns(str(path), ["k", "anomaly", "mu_1"])
    assert set(columns) == {"k", "anomaly", "mu_1"}
    assert list(columns["anomaly"]) == ["none", "gps_noise"]
    assert math.isnan(columns["mu_1"][0]) and columns["mu_1"][1] == 0.5


def test_brier_mismatch_is_noted(tmp_path):
    outdir = tmp_path / "out"
    metrics = build_outdir(outdir, true_briers=True)
    assert make_report.RunData(str(outdir)).notes == []
    changed = copy.deepcopy(metrics)
    changed["estimators"]["ekf"]["brier_threshold"] = 0.987
    (outdir / "metrics.json").write_text(json.dumps(changed))
    run = make_report.RunData(str(outdir))
    assert any(note.startswith("ekf: brier_threshold recomputed") for note in run.notes)


def test_a_run_without_predictions_draws_no_prediction_figure(tmp_path):
    # health.horizons: [] gives flight.csv without H_pred columns: the two figures are left out,
    # not drawn as placeholders, and the report succeeds.
    outdir = tmp_path / "unpredicted"
    build_outdir(outdir)
    for estimator in ESTIMATORS:
        path = outdir / estimator / "flight.csv"
        rows = [line.split(",") for line in path.read_text().splitlines()]
        path.write_text("\n".join(",".join(row[:-len(PREDICTION_COLUMNS)]) for row in rows) + "\n")
    completed = subprocess.run([sys.executable, str(SCRIPT), str(outdir)], capture_output=True,
                               text=True, timeout=120)
    assert completed.returncode == 0, completed.stderr
    drawn = {p.name for p in (outdir / "figures").iterdir()}
    assert "predicted_health.png" not in drawn and "prediction_reliability.png" not in drawn
    assert "fig11_health_degree_modified_imm.png" in drawn


def test_one_estimator_at_the_top_gets_its_figures_only(tmp_path):
    # `evaluate` on a simulated flight: one estimator, its files where metrics.json "files"
    # says (the top of OUTDIR), and no figure about estimators it does not have.
    outdir = tmp_path / "evaluate"
    metrics = build_outdir(outdir)
    for estimator in ("ekf", "classic_imm"):
        del metrics["estimators"][estimator]
    for name in ("flight.csv", "interval_health.csv"):
        (outdir / "modified_imm" / name).rename(outdir / name)
    metrics["files"] = {"modified_imm": {"flight": "flight.csv", "interval_health": "interval_health.csv"}}
    metrics["input"] = "recorded.csv"
    (outdir / "metrics.json").write_text(json.dumps(metrics))
    completed = subprocess.run([sys.executable, str(SCRIPT), str(outdir)], capture_output=True,
                               text=True, timeout=120)
    assert completed.returncode == 0, completed.stderr
    drawn = sorted(p.name for p in (outdir / "figures").iterdir())
    assert "fig12_health_degree_ekf.png" not in drawn
    assert {"fig06_measurements_estimates.png", "fig09_mode_probabilities.png",
            "fig11_health_degree_modified_imm.png", "confusion_matrices.png"} <= set(drawn)
    html = (outdir / "report.html").read_text(encoding="utf-8")
    assert "not drawn" not in html
    assert "fig12" not in html
    assert "recorded.csv" in html


def test_flights_beside_are_compared_with_the_rule(tmp_path):
    """`run --beside`: the report tells where H scores like the 0/1 rule and where it differs."""
    main = build_outdir(tmp_path)
    entries = []
    for folder, spec, brier, rule in (("flat", "marginal", 0.1085, 0.1084),
                                      ("tight", "marginal health.eps=0.1", 0.1466, 0.2189)):
        directory = tmp_path / "beside" / folder
        metrics = build_outdir(directory)
        for entry in metrics["estimators"].values():
            entry.update(brier=brier, brier_threshold=rule)
        (directory / "metrics.json").write_text(json.dumps(metrics))
        for estimator in ESTIMATORS:  # the vehicle leaves the set for the last half second
            _rewrite_flight(directory / estimator / "flight.csv",
                            lambda row: row.update(px="0.5") if float(row["t"]) > 2.5 else None)
        entries.append({"spec": spec, "scenario": "marginal", "set": spec.split()[1:],
                        "folder": "beside/" + folder})
    main["beside"] = entries
    (tmp_path / "metrics.json").write_text(json.dumps(main))
    html = Path(make_report.make_report(str(tmp_path), figures=False).html_path).read_text("utf-8")
    assert "<h2>Where H and the 0/1 rule differ</h2>" in html
    assert '<a href="beside/tight/report.html">marginal health.eps=0.1</a>' in html
    # variance 4e-4 m^2 per axis: spread sqrt(3 * 4e-4) = 0.035 m, 12 % of eps; outside on 50 of 300 steps
    assert ("scores as the 0/1 rule does, although the vehicle leaves the set: marginal, EKF (single "
            "model, SCS): outside on 16.67 %, spread 12 % of eps, Brier 0.1085 vs 0.1084") in html
    assert ("H is graded and scores better than the 0/1 rule: marginal health.eps=0.1, EKF (single "
            "model, SCS): spread 12 % of eps") in html
    assert "Brier 0.1466 vs 0.2189" in html
    glance = html[html.index("Does H drop, and why?"):html.index("<h2>Summary</h2>")]  # the first screen
    # 0.7 % outside while H is 0.73 on average: no overstatement is claimed
    assert ("The vehicle of the EKF (single model, SCS) is outside the set on 0.7 % of the steps "
            "(largest deviation 0.30 m); its mean H is 0.728 against 99.3 % of the steps inside") in glance
    assert "H stays high" not in glance
    assert ("flown beside, on marginal health.eps=0.1, H of the EKF (single model, SCS) scores 0.1466 "
            "against the rule&#x27;s 0.2189") in glance
    # without beside runs there is no such section
    plain = tmp_path / "plain"
    build_outdir(plain)
    html = Path(make_report.make_report(str(plain), figures=False).html_path).read_text("utf-8")
    assert "Where H and the 0/1 rule differ" not in html
