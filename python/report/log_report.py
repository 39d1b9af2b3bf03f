#!/usr/bin/env python3
"""Figures and an offline HTML page from `copterhealth evaluate --input FLIGHT.ulg --out DIR`.

Reads DIR/flight.csv and DIR/summary.json (docs/formats.md, "flight.csv of a real flight log"),
and DIR/labels.json when `evaluate --labels` put the injected faults' labels there, and writes

  DIR/figures/overview.png     the autopilot's flight mode and arming as bands, position (ours,
                               GPS, autopilot, reference), status probabilities, test ratios
                               against the autopilot's, H;
  DIR/figures/verdicts.png     per sensor, our verdict beside the autopilot's own flags, and
                               the injected faults' windows;
  DIR/figures/test_ratios.png  each sensor's test ratio, ours against the autopilot's;
  DIR/report.html              the case-study report's style: the summary, what H means on this
                               log, the tables, the topic mapping and the figures (no scripts,
                               images by relative path).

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

# PX4's vehicle_status nav_state numbers (the flight modes of the bands).
PX4_NAV_STATES = {0: "Manual", 1: "Altitude", 2: "Position", 3: "Mission", 4: "Hold", 5: "Return",
                  10: "Acro", 12: "Descend", 13: "Termination", 14: "Offboard", 15: "Stabilized",
                  17: "Takeoff", 18: "Land", 19: "Follow", 20: "Precision land", 21: "Orbit"}
MODE_COLOURS = ("#c6dbef", "#fdd0a2", "#c7e9c0", "#dadaeb", "#fcbba1", "#d9d9d9", "#fee391")
FAULT_COLOUR = "#d62728"


def runs(t, values):
    """(start, end, value) of each run of equal finite values, ends at the next run's start."""
    out = []
    start = None
    for i, v in enumerate(values):
        if start is not None and v == values[start]:
            continue
        if start is not None and values[start] == values[start]:  # not NaN
            out.append((t[start], t[i], values[start]))
        start = i
    if start is not None and len(values) and values[start] == values[start]:
        out.append((t[start], t[-1], values[start]))
    return out


def read_labels(directory):
    """The injected faults of DIR/labels.json (`evaluate --labels`), [] without one."""
    path = os.path.join(directory, "labels.json")
    if not os.path.isfile(path):
        return []
    with open(path) as handle:
        labels = json.load(handle)
    return [f for f in labels.get("faults", []) if "start_boot_s" in f and "end_boot_s" in f]


def shade_faults(ax, faults, t0, label=True):
    for i, fault in enumerate(faults):
        ax.axvspan(fault["start_boot_s"] - t0, fault["end_boot_s"] - t0, color=FAULT_COLOUR, alpha=0.08, lw=0,
                   label="injected fault" if label and i == 0 else None)


# The status table when summary.json has none ("statuses": id, name, title, colour).
DEFAULT_STATUSES = [{"id": 1, "name": "healthy", "title": "healthy", "colour": "#2ca02c"},
                    {"id": 2, "name": "gps", "title": "GPS anomaly", "colour": "#9467bd"},
                    {"id": 3, "name": "baro", "title": "barometer anomaly", "colour": "#8c564b"},
                    {"id": 4, "name": "compass", "title": "compass anomaly", "colour": "#e377c2"}]


def statuses_of(summary):
    """summary.json's status table (its "statuses"), else the default four."""
    statuses = summary.get("statuses")
    if not isinstance(statuses, list) or not statuses:
        return DEFAULT_STATUSES
    return [s for s in statuses if isinstance(s, dict)]


def status_table(summary):
    statuses = statuses_of(summary)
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

    faults = read_labels(directory)
    fig, all_axes = plt.subplots(5, 1, figsize=(9, 10.2), sharex=True,
                                 gridspec_kw={"height_ratios": [0.35, 3, 3, 3, 3]})
    bands, axes = all_axes[0], all_axes[1:]
    draw_mode_bands(np, bands, t, flight)
    for ax in axes:
        shade_faults(ax, faults, t0, label=ax is axes[0])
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
    bands.set_title(f"{title}: dots are GPS fixes")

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
    draw_verdicts(np, plt, os.path.join(figures, "verdicts.png"), dpi, t, t0, flight, summary, faults)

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


def draw_mode_bands(np, ax, t, flight):
    """The autopilot's flight mode as coloured bands (named), grey hatching where disarmed."""
    ax.set_yticks([])
    ax.set_ylim(0, 1)
    modes = numbers(np, flight["px4_nav_state"]) if "px4_nav_state" in flight else np.full(len(t), math.nan)
    armed = numbers(np, flight["px4_armed"]) if "px4_armed" in flight else np.full(len(t), math.nan)
    if np.all(np.isnan(modes)):
        ax.text(0.5, 0.5, "flight mode not logged", transform=ax.transAxes, ha="center", va="center", fontsize=7)
        return
    seen = {}
    for start, end, mode in runs(t, modes):
        colour = seen.setdefault(mode, MODE_COLOURS[len(seen) % len(MODE_COLOURS)])
        ax.axvspan(start, end, color=colour, lw=0)
        if end - start > 0.04 * (t[-1] - t[0]):
            ax.text(0.5 * (start + end), 0.5, PX4_NAV_STATES.get(int(mode), "mode %d" % mode), ha="center",
                    va="center", fontsize=7)
    for start, end, value in runs(t, armed):
        if value == 0.0:
            ax.axvspan(start, end, facecolor="none", edgecolor="#555555", hatch="///", lw=0)
    ax.set_ylabel("mode", fontsize=7, rotation=0, ha="right", va="center")


def draw_verdicts(np, plt, path, dpi, t, t0, flight, summary, faults):
    """Per sensor: our verdict (mode_id) above the autopilot's own flags; the injected faults."""
    status_names, status_colours = status_table(summary)
    mode = numbers(np, flight["mode_id"])

    def flag(*columns):
        values = [numbers(np, flight[c]) for c in columns if c in flight]
        if not values:
            return None
        return np.any(np.vstack([np.nan_to_num(v, nan=0.0) > 1.0 for v in values]), axis=0)

    gps_flags = numbers(np, flight["px4_gps_check_fail_flags"]) if "px4_gps_check_fail_flags" in flight else None
    autopilot_gps = flag("px4_pos_test_ratio", "px4_vel_test_ratio")
    if gps_flags is not None and autopilot_gps is not None:
        autopilot_gps = autopilot_gps | (np.nan_to_num(gps_flags, nan=0.0) != 0.0)
    rows = [(f"ours: {status_names[1]}", mode == 2, status_colours[1]),
            ("autopilot: GPS test ratio > 1 or check flags", autopilot_gps, "#555555"),
            (f"ours: {status_names[2]}", mode == 3, status_colours[2]),
            ("autopilot: height test ratio > 1", flag("px4_hgt_test_ratio"), "#555555"),
            (f"ours: {status_names[3]}", mode == 4, status_colours[3]),
            ("autopilot: magnetometer test ratio > 1", flag("px4_mag_test_ratio"), "#555555")]
    envelope = summary.get("out_of_envelope")
    if isinstance(envelope, dict):
        rows.append((f"ours: {envelope.get('title', 'out of envelope')}", mode == envelope.get("id"),
                     envelope.get("colour", "#000000")))
    fig, ax = plt.subplots(figsize=(9, 0.45 * (len(rows) + bool(faults)) + 1.2))
    labels = []
    for i, (label, mask, colour) in enumerate(rows):
        y = len(rows) - i
        labels.append((y, label))
        if mask is None:
            ax.text(t[0], y, "  not logged", va="center", fontsize=7)
            continue
        spans = [(a, b - a) for a, b, v in runs(t, mask.astype(float)) if v == 1.0]
        ax.broken_barh(spans, (y - 0.35, 0.7), color=colour)
    if faults:
        spans = [(f["start_boot_s"] - t0, f["end_boot_s"] - f["start_boot_s"]) for f in faults]
        ax.broken_barh(spans, (-0.35, 0.7), color=FAULT_COLOUR, alpha=0.6)
        labels.append((0, "injected faults (labels.json)"))
    ax.set_yticks([y for y, _ in labels])
    ax.set_yticklabels([label for _, label in labels], fontsize=7)
    ax.set_xlim(t[0], t[-1])
    ax.set_xlabel(f"t - {t0:.1f} s (log time)")
    ax.grid(True, axis="x", lw=0.4, alpha=0.5)
    ax.set_title("Verdicts per sensor: ours against the autopilot's own checks", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def report_css():
    """The case-study report's style sheet (make_report.py beside this file), else a minimal one."""
    try:
        sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
        from make_report import CSS
        return CSS
    except ImportError:
        return "body{font-family:sans-serif;max-width:60em;margin:auto}td,th{padding:0 1em}img{max-width:100%}"


def write_html(directory, summary):
    fractions = summary["time_fraction_recognised"]
    # In the status table's order (healthy, the sensors, out of envelope), "none" last, with colours.
    table = list(statuses_of(summary))
    if isinstance(summary.get("out_of_envelope"), dict):
        table.append(summary["out_of_envelope"])
    table.append({"name": "none", "title": "no status above the threshold", "colour": "#ffffff"})
    known = {s.get("name") for s in table}
    table += [{"name": k, "title": k, "colour": "#ffffff"} for k in fractions if k not in known]
    rows = "".join(
        f'<tr><td class="name"><span class="swatch" style="background:{html.escape(str(s.get("colour", "#fff")))}">'
        f'</span>{html.escape(str(s.get("title", s["name"])))} <code>{html.escape(str(s["name"]))}</code></td>'
        f"<td>{100 * fractions[s['name']]:.1f}%</td></tr>"
        for s in table if s.get("name") in fractions)
    ratios = "".join(
        f"<tr><td>{html.escape(n)}</td><td>{m:.3g}</td><td>{100 * f:.1f}%</td></tr>"
        for n, m, f in zip(summary["test_ratio_names"], summary["max_test_ratio"],
                           summary["fraction_test_ratio_above_1"]))
    notes = "".join(f"<li>{html.escape(n)}</li>" for n in summary.get("notes", []))
    settings = summary.get("settings", {})
    eps = settings.get("eps")
    faults = read_labels(directory)
    fault_rows = "".join(
        f"<tr><td>{html.escape(str(f.get('sensor', '')))}</td><td>{html.escape(str(f.get('spec', f.get('kind', ''))))}</td>"
        f"<td>{f['start_boot_s']:.2f}</td><td>{f['end_boot_s']:.2f}</td><td>{html.escape(str(f.get('expected_mode', '')))}</td></tr>"
        for f in faults)
    faults_html = (f"<h2>Injected faults (labels.json)</h2><table><tr><th>sensor</th><th>fault</th><th>start [s]</th>"
                   f"<th>end [s]</th><th>expected mode_id</th></tr>{fault_rows}</table>"
                   f"<p class=\"small\">Scored with <code>copterhealth score</code> (docs/field-test-bench.md); "
                   f"the windows are shaded in the figures.</p>") if faults else ""
    margin = summary.get("realtime_margin")
    margin_text = f"; real-time margin {margin:.0f}x" if isinstance(margin, (int, float)) else ""
    page = f"""<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>copterhealth: {html.escape(summary.get('input', ''))}</title><style>{report_css()}</style></head><body>
<h1>{html.escape(summary.get('input', 'flight'))}</h1>
<p class="meta">estimator: <strong>{html.escape(str(summary.get('estimator', '')))}</strong> · steps: <strong>{summary['steps']}</strong>
 · t = {summary['t_start']:.2f}-{summary['t_end']:.2f} s · median IMU step {1000 * summary['nominal_dt']:.1f} ms · mean H {summary['mean_H']:.3f}{margin_text}</p>
<h2>What H means on this log</h2>
<p>H is the probability, under the filter's position mixture, that the vehicle is within eps = {html.escape(str(eps))} m
of a reference point pM chosen axis by axis: the logged position setpoint (S) when it is at most
{html.escape(str(settings.get('setpoint_max_age', 1)))} s old, else the autopilot's own estimate (A), else the start (H).
Here: {html.escape(summary['reference_sources'])}. On S axes H asks "is the vehicle where the mission wants it":
a vehicle that lags its setpoint by more than eps reads H near 0 while every sensor is healthy (the
mission's fast legs). On A axes it asks whether our health-aware estimate and the autopilot's agree
within eps, a check of the navigation, not of the mission. The verdicts (mode_id) say which sensor
is suspected; H does not (docs/real-flights.md, "What H means on a real flight").</p>
<h2>Recognised status (fraction of steps)</h2><table>{rows}</table>
<h2>Test ratios</h2><table><tr><th>sensor</th><th>max</th><th>above 1</th></tr>{ratios}</table>
{faults_html}
<h2>Figures</h2>
<figure><img src="figures/overview.png" alt="overview"><figcaption>Top: the autopilot's flight mode
(hatched: disarmed); position, status probabilities (the strip: the verdict), test ratios and H.</figcaption></figure>
<figure><img src="figures/verdicts.png" alt="verdicts"><figcaption>Our verdict per sensor beside the
autopilot's own checks (its test ratios above 1, its GPS check flags): those flags are shown for
comparison and are not evidence to our filter.</figcaption></figure>
<figure><img src="figures/test_ratios.png" alt="test ratios"><figcaption>Each sensor's test ratio,
ours (dots) and the autopilot's (line); above 1 the autopilot would reject.</figcaption></figure>
<h2>Topic mapping and calibration</h2><ul class="notes">{notes}</ul>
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
