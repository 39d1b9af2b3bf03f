"""log_report.py on a small synthetic flight.csv and summary.json in the format of
`copterhealth evaluate --input FLIGHT.ulg` (docs/formats.md): figures and report.html are
written, the page carries the summary's numbers, and bad input exits 2."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("numpy", reason="the figures need NumPy (Debian: python3-numpy)")
pytest.importorskip("matplotlib", reason="the figures need matplotlib (Debian: python3-matplotlib)")

SCRIPT = Path(__file__).resolve().parents[2] / "python" / "report" / "log_report.py"

COLUMNS = ("k,t,est_px,est_py,est_pz,est_vx,est_vy,est_vz,est_phi,est_theta,est_psi,est_bax,est_bay,est_baz,"
           "std_px,std_py,std_pz,mu_1,mu_2,mu_3,mu_4,mode_id,H,H_threshold,pM_x,pM_y,pM_z,pM_source,"
           "y_gps_n,y_gps_e,y_gps_d,y_gps_vn,y_gps_ve,y_gps_vd,y_baro_d,y_heading,"
           "test_ratio_gps_pos,test_ratio_gps_vel,test_ratio_gps_hgt,test_ratio_baro,test_ratio_mag,"
           "px4_x,px4_y,px4_z,px4_pos_test_ratio,px4_vel_test_ratio,px4_hgt_test_ratio,px4_mag_test_ratio,"
           "px4_gps_check_fail_flags").split(",")


def write_flight(directory, steps=200):
    with open(directory / "flight.csv", "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(COLUMNS)
        for k in range(steps):
            gps = k % 10 == 0
            gps_bad = k > steps // 2
            row = {c: "0" for c in COLUMNS}
            row.update(k=k, t=100 + 0.01 * k, mode_id=2 if gps_bad else 1, pM_source="SSS",
                       mu_1=0.05 if gps_bad else 0.95, mu_2=0.93 if gps_bad else 0.03, mu_3=0.01, mu_4=0.01,
                       H=0.2 if gps_bad else 1.0, H_threshold=0 if gps_bad else 1)
            for c in ("y_gps_n", "y_gps_e", "y_gps_d", "y_gps_vn", "y_gps_ve", "y_gps_vd",
                      "test_ratio_gps_pos", "test_ratio_gps_vel", "test_ratio_gps_hgt"):
                row[c] = ("3.5" if gps_bad else "0.01") if gps else ""
            for c in ("y_baro_d", "y_heading", "test_ratio_baro", "test_ratio_mag", "px4_gps_check_fail_flags"):
                row[c] = "0.02" if k % 20 == 0 else ""
            writer.writerow([row[c] for c in COLUMNS])
    summary = {"input": "synthetic.ulg", "steps": steps, "t_start": 100.0, "t_end": 100 + 0.01 * (steps - 1),
               "nominal_dt": 0.01, "mean_H": 0.6,
               "time_fraction_recognised": {"none": 0.0, "healthy": 0.505, "gps": 0.495, "baro": 0.0, "compass": 0.0},
               "test_ratio_names": ["gps_pos", "gps_vel", "gps_hgt", "baro", "mag"],
               "max_test_ratio": [3.5, 3.5, 3.5, 0.02, 0.02],
               "fraction_test_ratio_above_1": [0.5, 0.5, 0.5, 0.0, 0.0],
               "reference_sources": "SSS 100%", "notes": ["GPS: vehicle_gps_position"], "settings": {"eps": 2.0}}
    (directory / "summary.json").write_text(json.dumps(summary))


def test_figures_and_page_are_written(tmp_path):
    write_flight(tmp_path)
    result = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path), "--dpi", "40"], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    for name in ("figures/overview.png", "figures/test_ratios.png", "report.html"):
        assert (tmp_path / name).stat().st_size > 1000, name
    page = (tmp_path / "report.html").read_text()
    assert "49.5%" in page  # the GPS share of time_fraction_recognised
    assert "vehicle_gps_position" in page


def test_an_old_flight_csv_without_mode_columns_still_gets_every_figure(tmp_path):
    write_flight(tmp_path)  # COLUMNS: the first release's, no px4_nav_state
    result = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path), "--dpi", "40"], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "figures" / "verdicts.png").stat().st_size > 1000
    page = (tmp_path / "report.html").read_text()
    assert "What H means on this log" in page and "eps = 2.0 m" in page
    assert "Injected faults" not in page


def test_labels_are_listed_and_the_page_has_the_case_study_style(tmp_path):
    write_flight(tmp_path)
    labels = {"faults": [{"sensor": "gps", "spec": "gps.noise:std=5,start=1,duration=0.5", "expected_mode": 2,
                          "start_boot_s": 101.0, "end_boot_s": 101.5}]}
    (tmp_path / "labels.json").write_text(json.dumps(labels))
    result = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path), "--dpi", "40"], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    page = (tmp_path / "report.html").read_text()
    assert "Injected faults" in page and "gps.noise:std=5" in page and "101.00" in page
    sys.path.insert(0, str(SCRIPT.parent))
    import make_report
    assert make_report.CSS.strip()[:40] in page


def test_recognised_shares_follow_the_status_table(tmp_path):
    write_flight(tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    summary["statuses"] = [{"id": 1, "name": "healthy", "title": "healthy", "colour": "#2ca02c"},
                           {"id": 2, "name": "gps", "title": "GPS anomaly", "colour": "#9467bd"},
                           {"id": 3, "name": "baro", "title": "barometer anomaly", "colour": "#8c564b"},
                           {"id": 4, "name": "compass", "title": "compass anomaly", "colour": "#e377c2"}]
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    result = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path), "--dpi", "40"], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    page = (tmp_path / "report.html").read_text()
    titles = ["healthy <code>healthy</code>", "GPS anomaly <code>gps</code>", "barometer anomaly <code>baro</code>",
              "compass anomaly <code>compass</code>", "no status above the threshold <code>none</code>"]
    positions = [page.index(t) for t in titles]
    assert positions == sorted(positions)
    assert 'style="background:#9467bd"' in page


def test_runs_of_equal_values():
    sys.path.insert(0, str(SCRIPT.parent))
    import log_report
    nan = float("nan")
    assert log_report.runs([0, 1, 2, 3, 4], [3, 3, 5, nan, 5]) == [(0, 2, 3), (2, 3, 5), (4, 4, 5)]


def test_missing_input_exits_2(tmp_path):
    result = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path)], capture_output=True, text=True)
    assert result.returncode == 2
    assert "flight.csv" in result.stderr
