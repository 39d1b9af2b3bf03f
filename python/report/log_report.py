#!/usr/bin/env python3
"""Figures and an offline HTML page from `copterhealth evaluate --input FLIGHT.ulg --out DIR`.

Reads DIR/flight.csv and DIR/summary.json (docs/formats.md, "flight.csv of a real flight log")
and writes

  DIR/figures/overview.png     position (ours, GPS, autopilot, reference), status
                               probabilities, test ratios against the autopilot's, H;
  DIR/figures/test_ratios.png  each sensor's test ratio, ours against the autopilot's;
  DIR/report.html              the summary as a table, the notes of the topic mapping and the
                               figures (no scripts, images by relative path).

Usage:
  python3 python/report/log_report.py DIR [--dpi N]

Needs NumPy and matplotlib. Exit codes: 0 done, 2 bad input, 3 NumPy or matplotlib missing.
"""

import argparse
import csv
import html
import json
import math
import os
import sys

# The status table when summary.json has none ("statuses": id, name, title, colour).
DEFAULT_STATUSES = [{"id": 1, "title": "healthy", "colour": "#2ca02c"},
                    {"id": 2, "title": "GPS anomaly", "colour": "#9467bd"},
                    {"id": 3, "title": "barometer anomaly", "colour": "#8c564b"},
                    {"id": 4, "title": "compass anomaly", "colour": "#e377c2"}]


def status_table(summary):
    statuses = summary.get("statuses")
    if not isinstance(statuses, list) or not statuses:
        statuses = DEFAULT_STATUSES
    return [str(s.get("title", s.get("name", "?"))) for s in statuses], \
        [str(s.get("colour", "#cccccc")) for s in statuses]


def read_flight(path):
    with open(path, newline="") as handle:
        reader = csv.DictReader(handle)
        columns = {name: [] for name in reader.fieldnames}
        for row in reader:
            for name in reader.fieldnames:
                columns[name].append(row[name])
    return columns


def numbers(np, cells):
    return np.array([float(c) if c != "" else math.nan for c in cells])


def draw(directory, dpi):
    import numpy as np
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    flight = read_flight(os.path.join(directory, "flight.csv"))
    with open(os.path.join(directory, "summary.json")) as handle:
        summary = json.load(handle)
    t = numbers(np, flight["t"])
    t0 = t[0]
    t = t - t0
    figures = os.path.join(directory, "figures")
    os.makedirs(figures, exist_ok=True)
    title = summary.get("input", "flight")

    fig, axes = plt.subplots(4, 1, figsize=(9, 9.5), sharex=True)
    ax = axes[0]
    for axis, colour in zip("xyz", ["#1f77b4", "#ff7f0e", "#2ca02c"]):
        label = {"x": "N", "y": "E", "z": "D"}[axis]
        ax.plot(t, numbers(np, flight["est_p" + axis]), color=colour, lw=1.2, label=f"estimate {label}")
        ax.plot(t, numbers(np, flight["px4_" + axis]), color=colour, lw=0.8, ls=":", label=f"autopilot {label}")
        ax.plot(t, numbers(np, flight["pM_" + axis]), color=colour, lw=0.8, ls="--", alpha=0.7,
                label=f"reference {label}")
        gps = numbers(np, flight["y_gps_" + {"x": "n", "y": "e", "z": "d"}[axis]])
        ax.plot(t, gps, ".", color=colour, ms=2)
    ax.set_ylabel("position [m]")
    ax.legend(ncol=3, fontsize=7, loc="best")
    ax.set_title(f"{title}: dots are GPS fixes")

    ax = axes[1]
    status_names, status_colours = status_table(summary)
    mu = np.vstack([numbers(np, flight[f"mu_{j}"]) for j in range(1, len(status_names) + 1)])
    ax.stackplot(t, mu, colors=status_colours, labels=status_names, alpha=0.85)
    mode = numbers(np, flight["mode_id"])
    ax.set_ylim(0, 1)
    ax.set_ylabel("status probability")
    ax.legend(ncol=4, fontsize=7, loc="lower left")
    strip = ax.inset_axes([0, 1.0, 1, 0.06], sharex=ax)
    for j in range(1, len(status_names) + 1):
        mask = mode == j
        strip.fill_between(t, 0, 1, where=mask, color=status_colours[j - 1], step="mid", lw=0)
    envelope = summary.get("out_of_envelope")
    if isinstance(envelope, dict) and np.any(mode == envelope.get("id")):
        strip.fill_between(t, 0, 1, where=mode == envelope.get("id"), color=envelope.get("colour", "#000000"),
                           step="mid", lw=0)
        ax.plot([], [], color=envelope.get("colour", "#000000"), lw=6, label=envelope.get("title", "out of envelope"))
        ax.legend(ncol=5, fontsize=7, loc="lower left")
    strip.set_yticks([])
    strip.tick_params(labelbottom=False)

    ax = axes[2]
    pairs = [("test_ratio_gps_pos", "px4_pos_test_ratio", "GPS pos", "#d62728"),
             ("test_ratio_gps_hgt", None, "GPS height", "#ff7f0e"),
             ("test_ratio_baro", "px4_hgt_test_ratio", "baro / height", "#1f77b4"),
             ("test_ratio_mag", "px4_mag_test_ratio", "compass", "#9467bd"),
             ("test_ratio_mag_strength", None, "field strength", "#8c564b"),
             ("test_ratio_gps_accuracy", None, "GPS accuracy", "#e377c2"),
             ("test_ratio_range", None, "range finder", "#2ca02c")]
    for ours, theirs, label, colour in pairs:
        if ours not in flight:
            continue
        y = numbers(np, flight[ours])
        if ours == "test_ratio_range" and np.all(np.isnan(y)):
            continue  # no range finder in this log
        ax.semilogy(t[~np.isnan(y)], np.maximum(y[~np.isnan(y)], 1e-4), ".", ms=2.5, color=colour,
                    label=f"ours {label}")
        if theirs is not None:
            ax.semilogy(t, np.maximum(numbers(np, flight[theirs]), 1e-4), lw=0.8, color=colour,
                        label=f"autopilot {label}")
    ax.axhline(1.0, color="k", lw=0.8, ls="--")
    ax.set_ylabel("test ratio")
    ax.set_ylim(1e-4, max(10.0, ax.get_ylim()[1]))
    ax.legend(ncol=3, fontsize=7, loc="lower left")

    ax = axes[3]
    ax.plot(t, numbers(np, flight["H"]), color="k", lw=1.0, label="H (mixture)")
    ax.plot(t, numbers(np, flight["H_threshold"]), color="#ff7f0e", lw=0.6, alpha=0.7, label="0/1 rule")
    ax.set_ylim(-0.05, 1.05)
    eps = summary.get("settings", {}).get("eps")
    ax.set_ylabel(f"H (eps = {eps} m)")
    ax.set_xlabel(f"t - {t0:.1f} s (log time)")
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(os.path.join(figures, "overview.png"), dpi=dpi)
    plt.close(fig)

    rows = [("test_ratio_gps_pos", "px4_pos_test_ratio", "GPS horizontal position (ours: dots; also GPS height, x)"),
            ("test_ratio_gps_vel", "px4_vel_test_ratio", "GPS velocity"),
            ("test_ratio_gps_accuracy", None, "GPS receiver accuracy eph (ours only; 1 at 3 m, PX4's EKF2_REQ_EPH)"),
            ("test_ratio_baro", "px4_hgt_test_ratio", "barometer (autopilot: its height source)"),
            ("test_ratio_mag", "px4_mag_test_ratio", "compass heading (autopilot: magnetometer)"),
            ("test_ratio_mag_strength", None, "magnetic field strength |B| (ours only)"),
            ("test_ratio_range", None, "range finder (ours only; a reading above 1 is left out)")]
    rows = [row for row in rows
            if row[0] in flight and (row[0] != "test_ratio_range" or not np.all(np.isnan(numbers(np, flight[row[0]]))))]
    fig, axes = plt.subplots(len(rows), 1, figsize=(9, 1.75 * len(rows)), sharex=True)
    for ax, (ours, theirs, label) in zip(axes, rows):
        y = numbers(np, flight[ours])
        ax.semilogy(t[~np.isnan(y)], np.maximum(y[~np.isnan(y)], 1e-4), ".", ms=3, label="ours")
        if ours == "test_ratio_gps_pos":
            h = numbers(np, flight["test_ratio_gps_hgt"])
            ax.semilogy(t[~np.isnan(h)], np.maximum(h[~np.isnan(h)], 1e-4), "x", ms=3, label="ours, GPS height")
        if theirs is not None:
            ax.semilogy(t, np.maximum(numbers(np, flight[theirs]), 1e-4), lw=0.9, label="autopilot")
        ax.axhline(1.0, color="k", lw=0.8, ls="--")
        ax.set_title(label, fontsize=9)
        ax.set_ylim(1e-4, max(10.0, ax.get_ylim()[1]))
        ax.legend(fontsize=7, loc="lower left")
    axes[-1].set_xlabel(f"t - {t0:.1f} s (log time)")
    fig.tight_layout()
    fig.savefig(os.path.join(figures, "test_ratios.png"), dpi=dpi)
    plt.close(fig)
    return summary


def write_html(directory, summary):
    fractions = summary["time_fraction_recognised"]
    rows = "".join(f"<tr><td>{html.escape(k)}</td><td>{100 * v:.1f}%</td></tr>" for k, v in fractions.items())
    ratios = "".join(
        f"<tr><td>{html.escape(n)}</td><td>{m:.3g}</td><td>{100 * f:.1f}%</td></tr>"
        for n, m, f in zip(summary["test_ratio_names"], summary["max_test_ratio"],
                           summary["fraction_test_ratio_above_1"]))
    notes = "".join(f"<li>{html.escape(n)}</li>" for n in summary.get("notes", []))
    page = f"""<!DOCTYPE html><html><head><meta charset="utf-8"><title>copterhealth: {html.escape(summary.get('input', ''))}</title>
<style>body{{font-family:sans-serif;max-width:60em;margin:auto}}td,th{{padding:0 1em}}img{{max-width:100%}}</style></head><body>
<h1>{html.escape(summary.get('input', 'flight'))}</h1>
<p>{summary['steps']} steps from t = {summary['t_start']:.2f} s to {summary['t_end']:.2f} s (median IMU step {1000 * summary['nominal_dt']:.1f} ms); mean H = {summary['mean_H']:.3f}; reference: {html.escape(summary['reference_sources'])} (S setpoint, A autopilot estimate, H start point).</p>
<h2>Recognised status (fraction of steps)</h2><table>{rows}</table>
<h2>Test ratios</h2><table><tr><th>sensor</th><th>max</th><th>above 1</th></tr>{ratios}</table>
<h2>Topic mapping</h2><ul>{notes}</ul>
<h2>Figures</h2><img src="figures/overview.png" alt="overview"><img src="figures/test_ratios.png" alt="test ratios">
</body></html>
"""
    with open(os.path.join(directory, "report.html"), "w") as handle:
        handle.write(page)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("directory")
    parser.add_argument("--dpi", type=int, default=90)
    args = parser.parse_args(argv)
    for name in ("flight.csv", "summary.json"):
        if not os.path.isfile(os.path.join(args.directory, name)):
            print(f"log_report.py: {os.path.join(args.directory, name)}: no such file", file=sys.stderr)
            return 2
    try:
        import numpy  # noqa: F401
        import matplotlib  # noqa: F401
    except ImportError:
        print("log_report.py: needs NumPy and matplotlib (apt-get install python3-numpy python3-matplotlib)",
              file=sys.stderr)
        return 3
    try:
        summary = draw(args.directory, args.dpi)
    except (KeyError, ValueError) as error:
        print(f"log_report.py: {args.directory}: bad flight.csv or summary.json: {error}", file=sys.stderr)
        return 2
    write_html(args.directory, summary)
    return 0


if __name__ == "__main__":
    sys.exit(main())
