#!/usr/bin/env python3
"""Figures and an offline HTML report from the outputs of `copterhealth run --out OUTDIR`
(or of `copterhealth evaluate` on a simulated flight with its truth).

Reads OUTDIR/metrics.json, OUTDIR/scenario.yaml and, per estimator (ekf, classic_imm,
modified_imm), OUTDIR/<estimator>/flight.csv and OUTDIR/<estimator>/interval_health.csv, or
the files metrics.json "files" names (formats: docs/formats.md and docs/report.md). A figure
about estimators the run does not have is left out; one about several shows those it has.
Writes

  OUTDIR/figures/*.png   the analogues of Figs. 6-13 of Zhao, Quan & Cai (2017), a
                         reliability diagram and the confusion matrices;
  OUTDIR/report.html     one self-contained page (inline CSS, no scripts, images by
                         relative path) with the metrics as tables and a reading of the
                         results generated from the numbers.

Usage:
  python3 python/report/make_report.py OUTDIR [--dpi N] [--no-figures] [--quiet]

Importable: `make_report(outdir)` does the same and returns a `ReportResult`.
Needs only the standard library, NumPy and (for the figures) matplotlib; it never uses the
network. Exit codes: 0 done, 1 done but some figure could not be drawn (see the report's
"Notes" section), 2 bad input, 3 NumPy missing (nothing written) or matplotlib missing (the
report is written without figures).
"""

import argparse
import collections
import csv
import html
import json
import math
import os
import sys
import tempfile
import time

try:
    import numpy as np
except ImportError:  # main() says what to install; make_report() raises
    np = None

# Estimators in the order of every table and legend; each has one colour everywhere.
ESTIMATORS = ("ekf", "classic_imm", "modified_imm")
ESTIMATOR_NAMES = {
    "ekf": "EKF (single model, SCS)",
    "classic_imm": "classic IMM (SHS)",
    "modified_imm": "modified IMM (SHS)",
}
ESTIMATOR_SHORT_NAMES = {"ekf": "EKF", "classic_imm": "classic IMM", "modified_imm": "modified IMM"}
ESTIMATOR_COLOURS = {"ekf": "#d62728", "classic_imm": "#ff7f0e", "modified_imm": "#1f77b4"}
EXTRA_COLOURS = ("#17becf", "#bcbd22", "#7f7f7f")

# Health statuses q1..q4 (paper section 4.1) when metrics.json has no "statuses" table: one
# colour per status, used for the mode probabilities and, pale, for the anomaly bands behind
# every time plot.
STATUS_COLOURS = {0: "#7f7f7f", 1: "#2ca02c", 2: "#9467bd", 3: "#8c564b", 4: "#e377c2"}
DEFAULT_STATUS_NAMES = ("healthy", "gps", "baro", "compass")

TRUTH_COLOUR = "black"
MEASUREMENT_COLOUR = "#a0a0a0"
EXPECTED_COLOUR = "#2ca02c"

AXES = ("x", "y", "z")

# The flight.csv columns the report uses (docs/formats.md); the others are not converted.
FLIGHT_COLUMNS = (
    ["k", "t", "mode_true", "anomaly", "mode_id", "H", "H_threshold"]
    + ["p" + a for a in AXES] + ["y_p" + a for a in AXES] + ["est_p" + a for a in AXES]
    + ["P_p%s_p%s" % (a, a) for a in AXES] + ["pM_" + a for a in AXES])  # and mu_1..mu_S

# Ties in the generated reading: differences smaller than these are called "about equal".
TIE_ACCURACY = 0.001      # 0.1 percentage point
TIE_BRIER = 0.0005
TIE_RMSE_RELATIVE = 0.01  # 1 %


class InputError(Exception):
    """The OUTDIR does not hold what `copterhealth run` writes."""


class MissingData(Exception):
    """A figure cannot be drawn from the files present; the message says what is missing."""


ReportResult = collections.namedtuple("ReportResult", "html_path figure_paths notes seconds")

Interval = collections.namedtuple("Interval", "start end status label")


# --------------------------------------------------------------------------------------------
# Reading the run's files
# --------------------------------------------------------------------------------------------

def _float_column(values):
    """Strings to a float array; an empty cell (docs/formats.md: missing value) is NaN."""
    try:
        return np.array(values, dtype=float)
    except ValueError:
        return np.array([float(v) if v != "" else math.nan for v in values], dtype=float)


def read_csv_columns(path, columns=None, string_columns=("anomaly",), prefixes=()):
    """A header-row CSV as {column name: array}, selecting by name (appended columns are harmless).

    Only `columns` and the columns whose names start with one of `prefixes` are converted (all
    when `columns` is None; absent ones are simply not in the result): converting the unused ones
    would cost more than reading the file.
    """
    with open(path, newline="") as f:
        reader = csv.reader(f)
        try:
            header = next(reader)
        except StopIteration:
            raise InputError("%s is empty" % path)
        rows = [row for row in reader if row]
    for line, row in enumerate(rows, start=2):
        if len(row) != len(header):
            raise InputError("%s line %d has %d cells, the header has %d"
                             % (path, line, len(row), len(header)))
    wanted = set(header if columns is None else columns)
    result = {}
    transposed = zip(*rows) if rows else ((),) * len(header)
    for name, values in zip(header, transposed):
        if name not in wanted and not name.startswith(tuple(prefixes)):
            continue
        if name in string_columns:
            result[name] = np.array(values, dtype=object)
            continue
        try:
            result[name] = _float_column(values)
        except ValueError:
            result[name] = np.array(values, dtype=object)  # not numeric: keep the text
    return result


class RunData:
    """Everything the report needs from one OUTDIR."""

    def __init__(self, outdir):
        self.outdir = outdir
        self.notes = []  # shown in the report's "Notes" section
        metrics_path = os.path.join(outdir, "metrics.json")
        if not os.path.isfile(metrics_path):
            raise InputError("%s not found: run `copterhealth run --out %s` first"
                             % (metrics_path, outdir))
        try:
            with open(metrics_path) as f:
                self.metrics = json.load(f)
        except ValueError as error:
            raise InputError("%s is not valid JSON: %s" % (metrics_path, error))
        if not isinstance(self.metrics, dict) or not isinstance(self.metrics.get("estimators"), dict):
            raise InputError("%s has no \"estimators\" object" % metrics_path)
        estimator_metrics = self.metrics["estimators"]
        self.estimators = [e for e in ESTIMATORS if e in estimator_metrics] + \
                          [e for e in estimator_metrics if e not in ESTIMATORS]
        self.colours = dict(ESTIMATOR_COLOURS)
        for i, e in enumerate(e for e in self.estimators if e not in ESTIMATOR_COLOURS):
            self.colours[e] = EXTRA_COLOURS[i % len(EXTRA_COLOURS)]

        names = self.metrics.get("status_names") or list(DEFAULT_STATUS_NAMES)
        self.status_names = {i + 1: str(n) for i, n in enumerate(names)}
        self.status_names[0] = "none"
        # The status table of the run (metrics.json "statuses"): one colour per status.
        self.status_colours = dict(STATUS_COLOURS)
        for status in self.metrics.get("statuses") or []:
            if isinstance(status, dict) and isinstance(status.get("id"), int) and status.get("colour"):
                self.status_colours[status["id"]] = str(status["colour"])
        self.status_count = len(self.status_names) - 1

        scenario_path = os.path.join(outdir, "scenario.yaml")
        if os.path.isfile(scenario_path):
            with open(scenario_path, encoding="utf-8", errors="replace") as f:
                self.scenario_text = f.read()
        else:
            self.scenario_text = None
            self.notes.append("scenario.yaml not found in the output directory.")

        self.flights = {}
        self.interval_health = {}
        # Where each estimator's files are: metrics.json "files" (`evaluate` on a simulated
        # flight keeps its one estimator's at the top), else <estimator>/ as `run` writes them.
        files = self.metrics.get("files") if isinstance(self.metrics.get("files"), dict) else {}
        for e in self.estimators:
            own = files.get(e) if isinstance(files.get(e), dict) else {}
            flight_path = os.path.join(outdir, own.get("flight", os.path.join(e, "flight.csv")))
            if os.path.isfile(flight_path):
                self.flights[e] = read_csv_columns(
                    flight_path, FLIGHT_COLUMNS + ["mu_%d" % j for j in range(1, self.status_count + 1)],
                    prefixes=("H_pred_",))
            else:
                self.notes.append("%s/flight.csv not found." % e)
            ih_path = os.path.join(outdir, own.get("interval_health", os.path.join(e, "interval_health.csv")))
            if os.path.isfile(ih_path):
                self.interval_health[e] = read_csv_columns(ih_path)
            else:
                self.notes.append("%s/interval_health.csv not found." % e)

        self.intervals = self._intervals()
        self._check_consistency()

    # -- helpers ----------------------------------------------------------------------------
    def estimator_metrics(self, estimator):
        return self.metrics["estimators"].get(estimator) or {}

    def display_name(self, estimator):
        return ESTIMATOR_NAMES.get(estimator, estimator)

    def short_name(self, estimator):
        return ESTIMATOR_SHORT_NAMES.get(estimator, estimator)

    def status_label(self, status):
        name = self.status_names.get(status, "?")
        return "none" if status == 0 else "q%d %s" % (status, pretty_word(name))

    def flight(self, estimator, *columns):
        """The named columns of an estimator's flight.csv, or MissingData saying what is absent."""
        data = self.flights.get(estimator)
        if data is None:
            raise MissingData("%s/flight.csv is missing" % estimator)
        absent = [c for c in columns if c not in data]
        if absent:
            raise MissingData("%s/flight.csv has no column %s" % (estimator, ", ".join(absent)))
        return [data[c] for c in columns]

    def time_span(self):
        ends = [iv.end for iv in self.intervals]
        for data in self.flights.values():
            if "t" in data and len(data["t"]):
                ends.append(float(np.nanmax(data["t"])))
        return 0.0, (max(ends) if ends else 1.0)

    def _intervals(self):
        listed = self.metrics.get("intervals")
        if isinstance(listed, list) and listed:
            result = []
            for item in listed:
                try:
                    result.append(Interval(float(item["start"]), float(item["end"]),
                                           int(item.get("status", 0)), str(item.get("label", ""))))
                except (KeyError, TypeError, ValueError):
                    continue
            if result:
                return result
        # Fall back to the flights' own schedule columns.
        for data in self.flights.values():
            if {"t", "mode_true", "anomaly"} <= set(data):
                self.notes.append("metrics.json lists no intervals: taken from flight.csv.")
                return intervals_from_flight(data["t"], data["mode_true"], data["anomaly"])
        return []

    def true_event(self, estimator):
        """1 where the truth is in the health set, ||p - pM|| <= eps (Definition 2), else 0."""
        px, py, pz, mx, my, mz = self.flight(estimator, "px", "py", "pz", "pM_x", "pM_y", "pM_z")
        eps = self.metrics.get("eps")
        region = self.metrics.get("region", "ball")
        if eps is None:
            raise MissingData("metrics.json gives no eps")
        d = np.stack([px - mx, py - my, pz - mz], axis=1)
        if region == "ball":
            return (np.linalg.norm(d, axis=1) <= eps).astype(float)
        if region == "box":
            return (np.max(np.abs(d), axis=1) <= eps).astype(float)
        raise MissingData("health region %r is not known to the report" % region)

    def _check_consistency(self):
        """Recompute both Brier scores from flight.csv; a mismatch is reported, not fatal."""
        for e in self.estimators:
            m = self.estimator_metrics(e)
            try:
                event = self.true_event(e)
                H, rule = self.flight(e, "H", "H_threshold")
            except MissingData:
                continue
            for key, values in (("brier", H), ("brier_threshold", rule)):
                stated = m.get(key)
                ok = np.isfinite(values)
                if stated is None or not ok.any():
                    continue
                recomputed = float(np.mean((values[ok] - event[ok]) ** 2))
                if abs(recomputed - stated) > 1e-6 + 1e-3 * abs(stated):
                    self.notes.append(
                        "%s: %s recomputed from flight.csv (truth event with eps = %s, region %s) "
                        "is %.6f, metrics.json says %.6f." % (e, key, self.metrics.get("eps"),
                                                              self.metrics.get("region"),
                                                              recomputed, stated))


def intervals_from_flight(t, mode_true, anomaly):
    """Runs of equal (mode_true, anomaly) as intervals ((k-1)T, kT] joined end to end."""
    result = []
    if len(t) == 0:
        return result
    T = float(t[1] - t[0]) if len(t) > 1 else float(t[0])
    start_index = 0
    for k in range(1, len(t) + 1):
        if k == len(t) or mode_true[k] != mode_true[start_index] or anomaly[k] != anomaly[start_index]:
            result.append(Interval(float(t[start_index]) - T, float(t[k - 1]),
                                   int(mode_true[start_index]), str(anomaly[start_index])))
            start_index = k
    return result


def pretty_word(word):
    return {"gps": "GPS", "baro": "baro", "imu": "IMU"}.get(word, word)


def pretty_anomaly(label, separator=" "):
    """'gps_noise' -> 'GPS noise'; 'none' -> 'healthy'."""
    if not label or label == "none":
        return "healthy"
    parts = label.split("_")
    return separator.join([pretty_word(parts[0])] + parts[1:])


# --------------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------------

def _matplotlib():
    """Figure classes without pyplot's global state; Agg draws the PNGs."""
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle
    return Figure, Rectangle


def _stride(n, limit=50000):
    """Plot every s-th point of a dense series: keeps markers cheap on very long flights."""
    return max(1, int(math.ceil(n / float(limit))))


class FigureMaker:
    def __init__(self, run, dpi=150):
        self.run = run
        self.dpi = dpi
        self.Figure, self.Rectangle = _matplotlib()

    # -- common layout ----------------------------------------------------------------------
    def time_figure(self, panels, height_per_panel=2.0, width=11.0):
        """A strip with the anomaly schedule on top, then `panels` stacked time axes."""
        fig = self.Figure(figsize=(width, 0.55 + height_per_panel * panels), dpi=self.dpi,
                          layout="constrained")
        ratios = [0.55 / height_per_panel] + [1.0] * panels
        axes = fig.subplots(panels + 1, 1, sharex=True, gridspec_kw={"height_ratios": ratios})
        strip, panel_axes = axes[0], list(axes[1:])
        self.strip = strip
        self.draw_schedule(strip)
        for ax in panel_axes:
            self.shade(ax)
            ax.grid(True, linewidth=0.4, alpha=0.5)
        t0, t1 = self.run.time_span()
        panel_axes[-1].set_xlim(t0, t1)
        panel_axes[-1].set_xlabel("time t (s)")
        return fig, panel_axes

    def top_legend(self, axes, markerscale=1.0):
        """One legend for the whole figure, between the title and the schedule strip."""
        handles, labels = [], []
        for ax in axes:
            for handle, label in zip(*ax.get_legend_handles_labels()):
                if label not in labels:
                    handles.append(handle)
                    labels.append(label)
        if handles:
            self.strip.legend(handles, labels, loc="lower center", bbox_to_anchor=(0.5, 1.0),
                              ncol=min(len(labels), 4), fontsize=8, frameon=False,
                              markerscale=markerscale, borderaxespad=0.2)

    def draw_schedule(self, ax):
        ax.set_ylim(0, 1)
        ax.set_yticks([])
        for side in ("top", "right", "left"):
            ax.spines[side].set_visible(False)
        ax.tick_params(axis="x", labelbottom=False, bottom=False)
        ax.spines["bottom"].set_visible(False)
        ax.set_ylabel("true\nstatus", rotation=0, ha="right", va="center", fontsize=8)
        for iv in self.run.intervals:
            healthy = iv.status == 1 or iv.label == "none"
            colour = "white" if healthy else self.run.status_colours.get(iv.status, "#cccccc")
            ax.axvspan(iv.start, iv.end, ymin=0.05, ymax=0.95, facecolor=colour,
                       alpha=0.15 if healthy else 0.45, edgecolor="#888888", linewidth=0.5)
            ax.text(0.5 * (iv.start + iv.end), 0.5, pretty_anomaly(iv.label, "\n"),
                    ha="center", va="center", fontsize=6.5, clip_on=True,
                    color="#555555" if healthy else "black")

    def shade(self, ax):
        for iv in self.run.intervals:
            if iv.status == 1 or iv.label == "none":
                continue
            ax.axvspan(iv.start, iv.end, facecolor=self.run.status_colours.get(iv.status, "#cccccc"),
                       alpha=0.12, linewidth=0, zorder=0)

    def save(self, fig, path):
        directory = os.path.dirname(path)
        handle, temporary = tempfile.mkstemp(prefix=".tmp-", suffix=".png", dir=directory)
        os.close(handle)
        try:
            fig.savefig(temporary, format="png", dpi=self.dpi)
            os.replace(temporary, path)
        finally:
            if os.path.exists(temporary):
                os.unlink(temporary)

    def present(self, *estimators):
        """Those of `estimators` the run has, in the order given."""
        return [e for e in estimators if e in self.run.estimators]

    def placeholder(self, title, reason):
        fig = self.Figure(figsize=(8, 2.5), dpi=self.dpi)
        fig.text(0.5, 0.6, title, ha="center", va="center", fontsize=12)
        fig.text(0.5, 0.35, "not drawn: " + reason, ha="center", va="center", fontsize=10,
                 color="#b00000", wrap=True)
        return fig

    # -- Fig. 6 -----------------------------------------------------------------------------
    def fig06(self):
        e = "modified_imm"
        fig, axes = self.time_figure(3)
        (t,) = self.run.flight(e, "t")
        s = _stride(len(t))
        for ax, axis in zip(axes, AXES):
            y, est = self.run.flight(e, "y_p" + axis, "est_p" + axis)
            ax.plot(t[::s], y[::s], linestyle="none", marker=".", markersize=1.2,
                    color=MEASUREMENT_COLOUR, label="measurement y")
            ax.plot(t, est, color=self.run.colours[e], linewidth=0.9,
                    label="estimate, %s" % self.run.display_name(e))
            ax.set_ylabel("$p_%s$ (m)" % axis)
        axes[2].set_ylabel("$p_z$ (m, NED: down)")
        self.top_legend(axes, markerscale=6.0)
        fig.suptitle("Measurements and estimates of $p_x, p_y, p_z$ (cf. paper Fig. 6)", fontsize=11)
        return fig

    # -- Fig. 7 -----------------------------------------------------------------------------
    def fig07(self):
        e = "modified_imm"
        fig, axes = self.time_figure(3)
        (t,) = self.run.flight(e, "t")
        for ax, axis in zip(axes, AXES):
            truth, expected, est, var = self.run.flight(
                e, "p" + axis, "pM_" + axis, "est_p" + axis, "P_p%s_p%s" % (axis, axis))
            half = 1.96 * np.sqrt(np.clip(var, 0.0, None))
            ax.fill_between(t, est - half, est + half, color=self.run.colours[e], alpha=0.25,
                            linewidth=0, label="95 % interval (±1.96 σ from P)")
            ax.plot(t, truth, color=TRUTH_COLOUR, linewidth=0.8, label="truth")
            ax.plot(t, expected, color=EXPECTED_COLOUR, linewidth=1.2, linestyle="--",
                    label="expected (mission point $p_M$)")
            ax.plot(t, est, color=self.run.colours[e], linewidth=0.8,
                    label="estimate, %s" % self.run.display_name(e))
            ax.set_ylabel("$p_%s$ (m)" % axis)
        axes[2].set_ylabel("$p_z$ (m, NED: down)")
        self.top_legend(axes)
        fig.suptitle("Truth, expected values and estimates with 95 % interval (cf. paper Fig. 7)",
                     fontsize=11)
        return fig

    # -- Fig. 8 -----------------------------------------------------------------------------
    def fig08(self):
        pair = self.present("ekf", "modified_imm")  # the modified IMM drawn on top
        fig, axes = self.time_figure(4, height_per_panel=1.8)
        norms = {}
        for e in pair:
            t, = self.run.flight(e, "t")
            squares = np.zeros(len(t))
            for ax, axis in zip(axes[:3], AXES):
                truth, est = self.run.flight(e, "p" + axis, "est_p" + axis)
                error = est - truth
                squares += error ** 2
                ax.plot(t, error, color=self.run.colours[e], linewidth=0.7,
                        label=self.run.display_name(e))
            norms[e] = (t, np.sqrt(squares))
        for e in pair:
            t, norm = norms[e]
            axes[3].plot(t, np.maximum(norm, 1e-4), color=self.run.colours[e], linewidth=0.7,
                         label=self.run.display_name(e))
        for ax, axis in zip(axes[:3], AXES):
            ax.set_ylabel("$\\hat p_%s - p_%s$ (m)" % (axis, axis))
            ax.axhline(0.0, color="black", linewidth=0.5)
        axes[3].set_yscale("log")
        axes[3].set_ylabel("$\\|\\hat p - p\\|$ (m, log)")
        self.top_legend(axes)
        fig.suptitle("Position estimation error: SHS model (modified IMM) vs SCS model (EKF) "
                     "(cf. paper Fig. 8)", fontsize=11)
        return fig

    # -- Fig. 9 -----------------------------------------------------------------------------
    def fig09(self):
        pair = self.present("modified_imm", "classic_imm")
        fig, axes = self.time_figure(len(pair), height_per_panel=2.3)
        for ax, e in zip(axes, pair):
            columns = self.run.flight(e, "t", *["mu_%d" % j for j in range(1, self.run.status_count + 1)])
            t = columns[0]
            if not np.isfinite(columns[1]).any():
                raise MissingData("%s/flight.csv has empty mode probabilities" % e)
            for j, mu in enumerate(columns[1:], start=1):
                ax.plot(t, mu, color=self.run.status_colours.get(j, "#cccccc"), linewidth=0.8,
                        label="$\\mu_%d$: %s" % (j, self.run.status_label(j)))
            ax.set_ylim(-0.04, 1.04)
            ax.set_ylabel("mode probability")
            ax.set_title(self.run.display_name(e), loc="left", fontsize=9)
        self.top_legend(axes[:1])
        fig.suptitle("Health-status probabilities $\\mu_j(k)$, modified vs classic IMM "
                     "(cf. paper Fig. 9)", fontsize=11)
        return fig

    # -- Fig. 10 ----------------------------------------------------------------------------
    def fig10(self):
        pair = self.present("modified_imm", "classic_imm")
        fig, axes = self.time_figure(len(pair), height_per_panel=2.1)
        for ax, e in zip(axes, pair):
            t, true_mode, mode_id = self.run.flight(e, "t", "mode_true", "mode_id")
            if not np.isfinite(mode_id).any():
                raise MissingData("%s/flight.csv has an empty mode_id column" % e)
            ax.plot(t, true_mode, color=TRUTH_COLOUR, linewidth=3.0, alpha=0.3,
                    drawstyle="steps-pre", label="true status")
            ax.plot(t, mode_id, color=self.run.colours[e], linewidth=0.8,
                    drawstyle="steps-pre", label="recognised, " + self.run.display_name(e))
            ax.set_yticks(range(0, 5))
            ax.set_yticklabels([self.run.status_label(j) for j in range(0, 5)], fontsize=8)
            ax.set_ylim(-0.4, 4.4)
            ax.set_title(self.run.display_name(e), loc="left", fontsize=9)
        self.top_legend(axes)
        fig.suptitle("Recognised health status vs true status (0 = none recognised) "
                     "(cf. paper Fig. 10)", fontsize=11)
        return fig

    # -- Figs. 11 and 12 --------------------------------------------------------------------
    def health_figure(self, e, paper_figure):
        fig, axes = self.time_figure(2, height_per_panel=2.1)
        t, H = self.run.flight(e, "t", "H")
        try:
            event = self.run.true_event(e)
        except MissingData:
            event = None
        axes[0].plot(t, H, color=self.run.colours[e], linewidth=0.9, label="$H(k)$, instantaneous")
        if event is not None:
            axes[0].plot(t, event, color=TRUTH_COLOUR, linewidth=0.7, alpha=0.7,
                         drawstyle="steps-pre", linestyle="--",
                         label="truth: $\\|p - p_M\\| \\leq \\varepsilon$ (1) or not (0)")
        axes[0].set_ylabel("health degree $H(k)$")
        ih = self.run.interval_health.get(e)
        if ih is None or not {"t_start", "t_end", "H_interval"} <= set(ih):
            axes[1].text(0.5, 0.5, "%s/interval_health.csv missing" % e, ha="center",
                         transform=axes[1].transAxes, color="#b00000")
        else:
            starts, ends, values = ih["t_start"], ih["t_end"], ih["H_interval"]
            label = "interval $H$ (%s s windows)" % _short(self.run.metrics.get("window"))
            if len(starts) and np.allclose(starts[1:], ends[:-1]):
                axes[1].stairs(values, np.append(starts, ends[-1:]), color=self.run.colours[e],
                               linewidth=1.6, baseline=None, label=label)
            elif len(starts):  # windows with gaps or overlaps: one segment each
                axes[1].hlines(values, starts, ends, color=self.run.colours[e], linewidth=1.6,
                               label=label)
            strict = ih.get("H_strict")
            if strict is not None and len(starts) and np.isfinite(strict).any():
                axes[1].hlines(strict, starts, ends, color="#333333", linewidth=1.2, linestyle="--",
                               label="strict interval $H$ (Definition 3, forecast at the window's start)")
        axes[1].set_ylabel("interval health\ndegree")
        for ax in axes:
            ax.set_ylim(-0.04, 1.06)
        self.top_legend(axes)
        fig.suptitle("Health degree from the %s, eps = %s m (cf. paper Fig. %d)"
                     % (self.run.display_name(e), _short(self.run.metrics.get("eps")),
                        paper_figure), fontsize=11)
        return fig

    def fig11(self):
        return self.health_figure("modified_imm", 11)

    def fig12(self):
        return self.health_figure("ekf", 12)

    # -- Fig. 13 ----------------------------------------------------------------------------
    def fig13(self):
        pair = self.present("modified_imm", "ekf")
        fig, axes = self.time_figure(len(pair), height_per_panel=1.7)
        for ax, e in zip(axes, pair):
            t, rule = self.run.flight(e, "t", "H_threshold")
            ax.plot(t, rule, color=self.run.colours[e], linewidth=1.3, drawstyle="steps-pre",
                    label="0/1 rule, %s: estimate inside the health set"
                    % self.run.short_name(e))
            try:
                event = self.run.true_event(e)
                ax.plot(t, 0.5 + 0.9 * (event - 0.5), color=TRUTH_COLOUR, linewidth=0.6,
                        drawstyle="steps-pre", alpha=0.8, linestyle="--",
                        label="truth inside the health set (drawn at 0.05 / 0.95)")
            except MissingData:
                pass
            ax.set_ylim(-0.1, 1.1)
            ax.set_yticks([0, 1])
            ax.set_yticklabels(["0 unhealthy", "1 healthy"], fontsize=8)
            ax.set_title(self.run.display_name(e), loc="left", fontsize=9)
        self.top_legend(axes)
        fig.suptitle("Health by comparing the estimate with the health set, eps = %s m "
                     "(cf. paper Fig. 13)" % _short(self.run.metrics.get("eps")),
                     fontsize=11)
        return fig

    # -- predicted health -------------------------------------------------------------------
    def prediction_columns(self, e):
        """The H_pred_<N>s columns of an estimator's flight.csv as (horizon [s], name), by horizon."""
        data = self.run.flights.get(e) or {}
        found = []
        for name in data:
            if name.startswith("H_pred_") and name.endswith("s"):
                try:
                    found.append((float(name[len("H_pred_"):-1]), name))
                except ValueError:
                    pass
        return sorted(found)

    def predicted_health(self):
        e = "modified_imm"
        columns = self.prediction_columns(e)
        if not columns:
            raise MissingData("%s/flight.csv has no H_pred column (health.horizons is empty)" % e)
        fig, axes = self.time_figure(1, height_per_panel=2.8)
        ax = axes[0]
        t, H = self.run.flight(e, "t", "H")
        ax.plot(t, H, color=self.run.colours[e], linewidth=0.9, label="$H(k)$, now")
        styles = ["-", "--", ":", "-."]
        for i, (horizon, name) in enumerate(columns):
            values, = self.run.flight(e, name)
            ax.plot(t, values, color="#333333", linewidth=0.9, linestyle=styles[i % len(styles)],
                    drawstyle="steps-post", label="$H_N$, next %s s" % _short(horizon))
        horizon, _name = columns[-1]
        try:
            inside = self.run.true_event(e)
        except MissingData:
            inside = None
        if inside is not None and len(t) > 1:
            steps = max(1, int(round(horizon / (t[1] - t[0]))))
            outside = np.concatenate([np.cumsum(1.0 - inside), [np.nan] * steps])
            stays = np.array([outside[k + steps] - outside[k] == 0 for k in range(len(t))], dtype=float)
            stays[len(t) - steps:] = np.nan
            ax.plot(t, stays, color=TRUTH_COLOUR, linewidth=0.7, alpha=0.7, drawstyle="steps-pre",
                    label="truth: stayed inside over the next %s s (1) or not (0)" % _short(horizon))
        ax.set_ylim(-0.04, 1.06)
        ax.set_ylabel("health degree")
        self.top_legend(axes)
        fig.suptitle("Predicted health from the %s, eps = %s m" % (
            self.run.display_name(e), _short(self.run.metrics.get("eps"))), fontsize=11)
        return fig

    def prediction_reliability(self):
        fig = self.Figure(figsize=(7.5, 6.5), dpi=self.dpi, layout="constrained")
        ax = fig.subplots(1, 1)
        ax.plot([0, 1], [0, 1], color="black", linewidth=0.8, linestyle=":", label="perfect calibration")
        drawn = 0
        for e in self.run.estimators:
            entries = self.run.estimator_metrics(e).get("prediction") or []
            if not entries:
                continue
            longest = entries[-1]
            points = [(b.get("mean_H"), b.get("observed"), b.get("count") or 0)
                      for b in longest.get("reliability") or []
                      if b.get("mean_H") is not None and b.get("observed") is not None]
            if not points:
                continue
            px, py, pc = map(np.array, zip(*points))
            colour = self.run.colours[e]
            ax.plot(px, py, color=colour, linewidth=1.0, alpha=0.8)
            ax.scatter(px, py, s=12 + 60 * np.sqrt(pc / max(1.0, pc.max())), color=colour, zorder=3,
                       label="%s: Brier %s (H now %s, 0/1 rule %s; %d forecasts)" % (
                           self.run.short_name(e), _fixed(longest.get("brier"), 4),
                           _fixed(longest.get("brier_current_H"), 4),
                           _fixed(longest.get("brier_threshold"), 4), longest.get("forecasts") or 0))
            drawn += 1
        if not drawn:
            raise MissingData("metrics.json has no prediction entry")
        ax.set_xlim(-0.04, 1.04)
        ax.set_ylim(-0.04, 1.04)
        ax.set_xlabel("forecast: mean predicted health $H_N$ in the bin")
        ax.set_ylabel("observed frequency of staying inside over the horizon")
        ax.grid(True, linewidth=0.4, alpha=0.5)
        ax.legend(loc="upper left", fontsize=7.5)
        fig.suptitle("Reliability of the predicted health at %s s" % _short(
            (self.run.estimator_metrics(self.run.estimators[0]).get("prediction") or [{}])[-1].get("horizon")),
            fontsize=11)
        return fig

    # -- reliability ------------------------------------------------------------------------
    def reliability(self):
        fig = self.Figure(figsize=(7.5, 9.0), dpi=self.dpi, layout="constrained")
        top, bottom = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 1.1]})
        top.plot([0, 1], [0, 1], color="black", linewidth=0.8, linestyle=":",
                 label="perfect calibration")
        drawn = 0
        n_bins = 10
        bar_width = 0.8 / max(1, len(self.run.estimators))
        for i, e in enumerate(self.run.estimators):
            table = self.run.estimator_metrics(e).get("reliability") or []
            x = [b.get("mean_H") for b in table]
            y = [b.get("observed") for b in table]
            counts = [b.get("count") or 0 for b in table]
            points = [(a, b, c) for a, b, c in zip(x, y, counts) if a is not None and b is not None]
            colour = self.run.colours[e]
            if points:
                px, py, pc = map(np.array, zip(*points))
                top.plot(px, py, color=colour, linewidth=1.0, alpha=0.8)
                top.scatter(px, py, s=12 + 60 * np.sqrt(pc / max(1.0, pc.max())), color=colour,
                            zorder=3, label="H, %s (Brier %s)" % (
                                self.run.short_name(e),
                                _fixed(self.run.estimator_metrics(e).get("brier"), 4)))
                drawn += 1
            if table:
                lows = np.array([b.get("bin_low", j / n_bins) for j, b in enumerate(table)])
                highs = np.array([b.get("bin_high", (j + 1) / n_bins) for j, b in enumerate(table)])
                centres = 0.5 * (lows + highs)
                widths = (highs - lows) * bar_width
                offsets = (i - 0.5 * (len(self.run.estimators) - 1)) * widths
                bottom.bar(centres + offsets, np.maximum(np.array(counts, dtype=float), 0.0),
                           width=widths, color=colour, label=self.run.short_name(e))
            # The 0/1 rule as a forecast: its two points (0 and 1) from flight.csv.
            try:
                rule, = self.run.flight(e, "H_threshold")
                event = self.run.true_event(e)
            except MissingData:
                continue
            label = "0/1 rule, %s (Brier %s; steps at 0 / 1: %d / %d)" % (
                self.run.short_name(e),
                _fixed(self.run.estimator_metrics(e).get("brier_threshold"), 4),
                int(np.sum(rule == 0.0)), int(np.sum(rule == 1.0)))
            for value, marker in ((0.0, "v"), (1.0, "^")):
                chosen = rule == value
                if chosen.any():
                    top.scatter([value], [event[chosen].mean()], marker=marker, s=90,
                                facecolors="none", edgecolors=colour, linewidths=1.6, zorder=4,
                                label=label)
                    label = None
        if not drawn:
            raise MissingData("metrics.json has no reliability table")
        top.set_xlim(-0.04, 1.04)
        top.set_ylim(-0.04, 1.04)
        top.set_xlabel("forecast: mean health degree H in the bin")
        top.tick_params(axis="x", labelbottom=True)
        top.set_ylabel("observed frequency of $\\|p - p_M\\| \\leq \\varepsilon$")
        top.grid(True, linewidth=0.4, alpha=0.5)
        top.legend(loc="upper left", fontsize=7, framealpha=0.9)
        top.set_title("Reliability of the health degree (10 bins of H)", fontsize=11)
        bottom.set_yscale("log")
        bottom.set_xlim(-0.04, 1.04)
        bottom.set_xlabel("bin of H")
        bottom.set_ylabel("steps in bin (log)")
        bottom.legend(fontsize=7, loc="upper center")
        bottom.grid(True, axis="y", linewidth=0.4, alpha=0.5)
        return fig

    # -- confusion matrices -----------------------------------------------------------------
    def confusion(self):
        pair = [e for e in ("classic_imm", "modified_imm")
                if self.run.estimator_metrics(e).get("confusion_matrix")]
        if not pair:
            raise MissingData("metrics.json has no confusion matrix for the IMMs")
        fig = self.Figure(figsize=(5.6 * len(pair) + 1.2, 4.8), dpi=self.dpi, layout="constrained")
        axes = fig.subplots(1, len(pair), squeeze=False)[0]
        image = None
        for ax, e in zip(axes, pair):
            matrix = self.run.estimator_metrics(e)["confusion_matrix"]
            counts = np.array(matrix.get("counts") or [[0]], dtype=float)
            rows = matrix.get("rows") or ["q%d" % (i + 1) for i in range(counts.shape[0])]
            cols = matrix.get("columns") or [str(j) for j in range(counts.shape[1])]
            totals = counts.sum(axis=1, keepdims=True)
            shares = np.divide(counts, totals, out=np.zeros_like(counts), where=totals > 0)
            image = ax.imshow(shares, cmap="Blues", vmin=0.0, vmax=1.0, aspect="auto")
            for r in range(counts.shape[0]):
                for c in range(counts.shape[1]):
                    ax.text(c, r, "%d\n%.1f %%" % (counts[r, c], 100 * shares[r, c]),
                            ha="center", va="center", fontsize=7.5,
                            color="white" if shares[r, c] > 0.55 else "black")
            for r, row_name in enumerate(rows):
                if row_name in cols:  # the cell where recognised = true
                    ax.add_patch(self.Rectangle((cols.index(row_name) - 0.5, r - 0.5), 1, 1,
                                                fill=False, edgecolor="#2ca02c", linewidth=2.0))
            ax.set_xticks(range(len(cols)))
            ax.set_xticklabels([self._status_tick(c) for c in cols], fontsize=8)
            ax.set_yticks(range(len(rows)))
            ax.set_yticklabels([self._status_tick(r) for r in rows], fontsize=8)
            ax.set_xlabel("recognised status")
            ax.set_ylabel("true status")
            accuracy = self.run.estimator_metrics(e).get("identification_accuracy")
            ax.set_title("%s — accuracy %s" % (self.run.display_name(e), _format_percent(accuracy)),
                         fontsize=10)
        fig.colorbar(image, ax=list(axes), shrink=0.9, label="share of the true status's steps")
        fig.suptitle("Confusion matrices (steps; colour normalised per true status)", fontsize=11)
        return fig

    def _status_tick(self, name):
        name = str(name)
        if name.startswith("q") and name[1:].isdigit():
            return self.run.status_label(int(name[1:])).replace(" ", "\n", 1)
        return name


# Figure file, paper figure it mirrors, caption, drawing method.
FIGURES = (
    ("fig06_measurements_estimates.png", "Fig. 6",
     "Measurements (grey dots) and modified-IMM estimates of p<sub>x</sub>, p<sub>y</sub>, "
     "p<sub>z</sub> (NED, z down).", "fig06", ("modified_imm",)),
    ("fig07_truth_expected_estimates.png", "Fig. 7",
     "Truth, expected value (mission point p<sub>M</sub>) and modified-IMM estimate with the "
     "per-axis 95&nbsp;% interval from the diagonal of P.", "fig07", ("modified_imm",)),
    ("fig08_estimation_error_shs_vs_scs.png", "Fig. 8",
     "Position estimation error per axis and its norm: modified IMM on the SHS model vs the "
     "single EKF on the SCS model, each in its own closed loop.",
     "fig08", ("ekf", "modified_imm")),
    ("fig09_mode_probabilities.png", "Fig. 9",
     "Health-status (mode) probabilities &mu;<sub>1</sub>..&mu;<sub>4</sub>, modified IMM (top) "
     "vs classic IMM (bottom).", "fig09", ("modified_imm", "classic_imm")),
    ("fig10_recognised_modes.png", "Fig. 10",
     "Recognised health status (0 = no mode above the recognition threshold) against the true "
     "status, modified vs classic IMM.", "fig10", ("modified_imm", "classic_imm")),
    ("fig11_health_degree_modified_imm.png", "Fig. 11",
     "Instantaneous health degree H(k) of the modified IMM with the true event "
     "&lsquo;truth inside the health set&rsquo;, and the interval health degree per window "
     "(interval_health.csv).", "fig11", ("modified_imm",)),
    ("fig12_health_degree_ekf.png", "Fig. 12",
     "The same from the single EKF (SCS model).", "fig12", ("ekf",)),
    ("fig13_threshold_rule.png", "Fig. 13",
     "The 0/1 rule &lsquo;estimate inside the health set&rsquo; for the modified IMM and the "
     "EKF, with the truth.", "fig13", ("modified_imm", "ekf")),
    ("reliability_diagram.png", None,
     "Reliability diagram: per bin of H, the observed frequency of the true event against the "
     "mean H (marker area grows with the bin's count); hollow triangles are the 0/1 rule's two "
     "forecasts. Closer to the diagonal is better calibrated; the simulator gives the ground "
     "truth the paper did not have.", "reliability", ESTIMATORS),
    ("predicted_health.png", None,
     "Predicted health H<sub>N</sub> (docs/health-prediction.md) of the modified IMM: the "
     "probability that the truth stays in the health set over the next N s, beside H(k) and "
     "what the truth did.", "predicted_health", ("modified_imm",)),
    ("prediction_reliability.png", None,
     "Reliability of the predicted health at the longest horizon: per bin of H<sub>N</sub>, the "
     "observed frequency of &lsquo;the truth stayed inside over the horizon&rsquo;; the legend "
     "gives its Brier score beside those of H(k) and the 0/1 rule used as forecasts of the same "
     "event.", "prediction_reliability", ESTIMATORS),
    ("confusion_matrices.png", None,
     "Confusion matrices of true vs recognised status, classic and modified IMM (counts of "
     "steps, colour = share of the row; green frame: recognised = true).", "confusion",
     ("classic_imm", "modified_imm")),
)


# The figures of the predicted health, drawn only for a run that predicted it (health.horizons).
PREDICTION_FIGURES = ("predicted_health", "prediction_reliability")


def figures_for(run):
    """The FIGURES entries about at least one estimator of the run (file, paper, caption, method),
    the predicted health's only when a flight.csv has its columns."""
    predicted = any(name.startswith("H_pred_") for data in run.flights.values() for name in data)
    return [(name, paper, caption, method) for name, paper, caption, method, about in FIGURES
            if any(e in run.estimators for e in about) and (predicted or method not in PREDICTION_FIGURES)]


def make_figures(run, dpi=150, progress=None):
    """Draw every figure into OUTDIR/figures; returns (paths, notes)."""
    maker = FigureMaker(run, dpi=dpi)
    directory = os.path.join(run.outdir, "figures")
    os.makedirs(directory, exist_ok=True)
    paths, notes = [], []
    for name, _paper, _caption, method in figures_for(run):
        started = time.time()
        path = os.path.join(directory, name)
        try:
            fig = getattr(maker, method)()
        except MissingData as reason:
            notes.append("%s not drawn: %s." % (name, reason))
            fig = maker.placeholder(name, str(reason))
        maker.save(fig, path)
        paths.append(path)
        if progress:
            progress("figure %-40s %.1f s" % (name, time.time() - started))
    return paths, notes


# --------------------------------------------------------------------------------------------
# Numbers as text
# --------------------------------------------------------------------------------------------

def _is_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _format_number(value, digits=3):
    """`digits` significant digits in fixed notation (scientific only for extreme values)."""
    if not _is_number(value):
        return "—"
    if value == 0:
        return "0"
    magnitude = int(math.floor(math.log10(abs(value))))
    if magnitude >= 6 or magnitude < -4:
        return "%.*g" % (digits, value)
    return "%.*f" % (max(0, digits - 1 - magnitude), value)


def _short(value):
    """Times and parameters as written in a scenario: 6, 0.3, 0.01."""
    return "%g" % value if _is_number(value) else "—"


def _fixed(value, decimals):
    return "%.*f" % (decimals, value) if _is_number(value) else "—"


def _format_percent(value, decimals=1):
    return "%.*f %%" % (decimals, 100.0 * value) if _is_number(value) else "—"


def _format_seconds(value):
    return "%.2f s" % value if _is_number(value) else "never"


def mean_detection_delay(delays):
    """(mean over the detected onsets or None, detected count, onset count)."""
    values = [d.get("delay") for d in delays or []]
    detected = [v for v in values if _is_number(v)]
    return (sum(detected) / len(detected) if detected else None), len(detected), len(values)


def _duration_weighted(values, intervals, predicate):
    total = weight = 0.0
    for v, iv in zip(values or [], intervals):
        if predicate(iv) and _is_number(v):
            total += v * (iv.end - iv.start)
            weight += iv.end - iv.start
    return total / weight if weight > 0 else None


def _compare(a, b, tie, lower_is_better):
    """'better', 'worse' or 'about equal' for a against b."""
    if abs(a - b) <= tie:
        return "about equal"
    return "better" if (a < b) == lower_is_better else "worse"


def _interval_name(iv):
    return "%s–%s s (%s)" % (_short(iv.start), _short(iv.end),
                             pretty_anomaly(iv.label))


def h_facts(run, estimator):
    """What H can show on this flight, from flight.csv, or None without the columns: the
    vehicle's largest deviation from pM [m], the share of steps it is outside the set, the median
    estimated spread sqrt(trace P_pos) [m], the share of steps with 0.01 < H < 0.99, and per step
    the vehicle's and the estimate's distances from pM, the spread, H, t and the true event."""
    try:
        px, py, pz, mx, my, mz, ex, ey, ez, vx, vy, vz, H, t = run.flight(
            estimator, "px", "py", "pz", "pM_x", "pM_y", "pM_z", "est_px", "est_py", "est_pz",
            "P_px_px", "P_py_py", "P_pz_pz", "H", "t")
        inside = run.true_event(estimator)
    except MissingData:
        return None
    eps = run.metrics.get("eps")
    offset = np.stack([px - mx, py - my, pz - mz], axis=1)
    estimate = np.stack([ex - mx, ey - my, ez - mz], axis=1)
    box = run.metrics.get("region") == "box"
    deviation = np.max(np.abs(offset), axis=1) if box else np.linalg.norm(offset, axis=1)
    estimated = np.max(np.abs(estimate), axis=1) if box else np.linalg.norm(estimate, axis=1)
    spread = np.sqrt(vx + vy + vz)
    ok = np.isfinite(H) & np.isfinite(spread)
    if not ok.any() or not _is_number(eps):
        return None
    return dict(eps=eps, ok=ok, deviation=deviation, estimated=estimated, spread=spread, H=H, t=t,
                inside=inside, largest_deviation=float(np.max(deviation[ok])),
                outside=1.0 - float(np.mean(inside[ok])), median_spread=float(np.median(spread[ok])),
                between=float(np.mean((H[ok] > 0.01) & (H[ok] < 0.99))))


def why_h_is_what_it_is(run, estimator):
    """What H can show on this flight, from flight.csv: (sentence, every step inside the set),
    or None without the columns. H is the probability that the *estimate's* distribution puts the
    vehicle within eps of pM, so it can only drop where the estimate leaves the set or its spread
    reaches eps; and it overstates where the estimate follows faulty readings."""
    f = h_facts(run, estimator)
    if f is None:
        return None
    eps, ok, H, t, inside = f["eps"], f["ok"], f["H"], f["t"], f["inside"]
    outside = f["outside"]
    text = ("%s: the vehicle's largest deviation from pM is %s m against eps = %s m (outside the set "
            "on %s of the steps); the estimated spread is %s m (median, %s of eps); H lies strictly "
            "between 0.01 and 0.99 on %s of the steps"
            % (run.display_name(estimator), _format_number(f["largest_deviation"]), _short(eps),
               _format_percent(outside), _format_number(f["median_spread"], 2),
               _format_percent(f["median_spread"] / eps, 0), _format_percent(f["between"])))
    if outside == 0.0:
        text += (". So H has no drop to show: the vehicle never leaves the set, and with a spread this small "
                 "against eps H is 1 wherever the estimate is a few spreads inside it")
    estimated, deviation = f["estimated"], f["deviation"]
    overstated = []
    for iv in run.intervals:
        steps = ok & (t > iv.start) & (t <= iv.end)
        if iv.status == 1 or not steps.any():
            continue
        mean_H, share_inside = float(np.mean(H[steps])), float(np.mean(inside[steps]))
        if mean_H - share_inside >= 0.5:
            overstated.append("%s: mean H %s while the vehicle is inside on %s, its estimate %s m from pM "
                              "and the vehicle %s m (medians)"
                              % (_interval_name(iv), _fixed(mean_H, 2), _format_percent(share_inside, 0),
                                 _format_number(float(np.median(estimated[steps])), 2),
                                 _format_number(float(np.median(deviation[steps])), 2)))
    if overstated:
        text += (". H overstates where the estimate follows the faulty readings and the controller flies "
                 "the vehicle away to keep that estimate at pM: " + "; ".join(overstated))
    return text + ".", outside == 0.0


def _verdict(a, b, tie, lower_is_better, words=("better than", "worse than", "about the same as")):
    result = _compare(a, b, tie, lower_is_better)
    return {"better": words[0], "worse": words[1], "about equal": words[2]}[result]


def reading_of_results(run):
    """[(topic, [sentence, ...]), ...] in plain text, drawn from the numbers only."""
    m = run.estimator_metrics
    have = set(run.estimators)
    name = run.display_name
    topics = []
    why = {e: why_h_is_what_it_is(run, e) for e in run.estimators}  # read once, told twice

    # Identification (paper, Figs. 9-10: the modified IMM performs better than the classic one).
    lines = []
    if {"classic_imm", "modified_imm"} <= have:
        a_mod = m("modified_imm").get("identification_accuracy")
        a_cls = m("classic_imm").get("identification_accuracy")
        if _is_number(a_mod) and _is_number(a_cls):
            lines.append(
                "The modified IMM recognises the true status in %s of the steps, the classic IMM "
                "in %s: the modified IMM is %s the classic one (%+.1f percentage points). The "
                "paper expects it to be better."
                % (_format_percent(a_mod), _format_percent(a_cls),
                   _verdict(a_mod, a_cls, TIE_ACCURACY, False), 100 * (a_mod - a_cls)))
    for e in ("classic_imm", "modified_imm"):
        if e not in have:
            continue
        per = m(e).get("identification_accuracy_per_interval") or []
        scored = [(iv, a) for iv, a in zip(run.intervals, per) if _is_number(a)]
        never = [iv for iv, a in scored if a == 0.0]
        poor = [(iv, a) for iv, a in scored if 0.0 < a < 0.5]
        if never:
            lines.append("%s never recognises the true status in %s."
                         % (name(e), "; ".join(_interval_name(iv) for iv in never)))
        elif scored:
            lines.append("%s recognises the true status in part of every interval." % name(e))
        if poor:
            lines.append("%s recognises it in less than half of the steps of %s."
                         % (name(e), "; ".join("%s: %s" % (_interval_name(iv), _format_percent(a))
                                               for iv, a in poor)))
        delays = m(e).get("detection_delay") or []
        mean, detected, total = mean_detection_delay(delays)
        if total:
            text = "%s detects %d of %d anomaly onsets" % (name(e), detected, total)
            if detected:
                text += " (mean delay %s over those)" % _format_seconds(mean)
            missed = [d for d in delays if not _is_number(d.get("delay"))]
            if missed:
                text += "; never: %s" % ", ".join(
                    "%s at %s s" % (pretty_anomaly(str(d.get("label", ""))), _short(d.get("onset")))
                    for d in missed)
            lines.append(text + ".")
        far, share = m(e).get("false_alarm_rate"), m(e).get("no_mode_share")
        if _is_number(far) or _is_number(share):
            lines.append("%s: an anomaly is recognised in %s of the healthy steps (false alarms); "
                         "no mode at all in %s of all steps."
                         % (name(e), _format_percent(far, 2), _format_percent(share, 2)))
    if lines:
        topics.append(("Identification", lines))

    # Estimation (paper, Fig. 8: the SHS model estimates better than the SCS model).
    lines = []
    if {"ekf", "modified_imm"} <= have:
        r_mod, r_ekf = m("modified_imm").get("position_rmse"), m("ekf").get("position_rmse")
        if _is_number(r_mod) and _is_number(r_ekf) and r_ekf > 0:
            lines.append("Position RMSE over the flight: %s m with the modified IMM (SHS model), "
                         "%s m with the EKF (SCS model), ratio %.2f: the SHS model is %s the SCS "
                         "model overall. The paper expects it to be better."
                         % (_format_number(r_mod), _format_number(r_ekf), r_mod / r_ekf,
                            _verdict(r_mod / r_ekf, 1.0, TIE_RMSE_RELATIVE, True)))
        pairs = [(a, b, iv) for a, b, iv in zip(m("modified_imm").get("position_rmse_per_interval")
                                                or [], m("ekf").get("position_rmse_per_interval")
                                                or [], run.intervals)
                 if _is_number(a) and _is_number(b)]
        if pairs:
            lower = sum(1 for a, b, _ in pairs if a < b * (1 - TIE_RMSE_RELATIVE))
            higher = [(a, b, iv) for a, b, iv in pairs if a > b * (1 + TIE_RMSE_RELATIVE)]
            text = "Per interval the modified IMM has the lower RMSE in %d of %d intervals" % (
                lower, len(pairs))
            if higher:
                text += ", the higher in %s" % "; ".join(
                    "%s: %s vs %s m" % (_interval_name(iv), _format_number(a), _format_number(b))
                    for a, b, iv in higher)
            lines.append(text + ".")
    if lines:
        topics.append(("Estimation", lines))

    # Calibration (paper, Figs. 11-13: the IMM's H is more accurate than the EKF's and more
    # telling than the 0/1 rule). Brier score, lower is better.
    lines = []
    briers = {e: m(e).get("brier") for e in run.estimators if _is_number(m(e).get("brier"))}
    rules = {e: m(e).get("brier_threshold") for e in run.estimators
             if _is_number(m(e).get("brier_threshold"))}
    if briers or rules:
        lines.append("Brier scores against the true event ||p - pM|| <= eps (lower is better): "
                     + "; ".join("%s: H %s, 0/1 rule %s" % (name(e), _fixed(briers.get(e), 4),
                                                            _fixed(rules.get(e), 4))
                                 for e in run.estimators if e in briers or e in rules) + ".")
    for e in ("modified_imm", "classic_imm"):
        if e in briers and "ekf" in briers:
            lines.append("H of the %s is %s H of the EKF (%s vs %s). The paper expects it to be "
                         "better." % (name(e), _verdict(briers[e], briers["ekf"], TIE_BRIER, True),
                                      _fixed(briers[e], 4), _fixed(briers["ekf"], 4)))
    for e in run.estimators:
        if e in briers and e in rules:
            lines.append("H of the %s is %s the 0/1 rule on its own estimate (%s vs %s)."
                         % (name(e), _verdict(briers[e], rules[e], TIE_BRIER, True),
                            _fixed(briers[e], 4), _fixed(rules[e], 4)))
    scores = [("H of the " + name(e), v) for e, v in briers.items()] + \
             [("the 0/1 rule of the " + name(e), v) for e, v in rules.items()]
    if len(scores) > 1:
        best = min(v for _, v in scores)
        winners = [label for label, v in scores if v - best <= TIE_BRIER]
        lines.append("Lowest Brier score: %s (%s)%s." % (
            winners[0], _fixed(best, 4),
            "; within %s of it: %s" % (_fixed(TIE_BRIER, 4), ", ".join(winners[1:]))
            if len(winners) > 1 else ""))
    never_outside = [e for e in run.estimators if e in briers and why.get(e) and why[e][1]]
    if never_outside:
        lines.append("No step of the flight%s of the %s is outside the set: the forecast \"always healthy\" "
                     "(H = 1 throughout) would score a Brier score of 0 too, so there the Brier score says "
                     "nothing about H." % ("s" if len(never_outside) > 1 else "",
                                           " and the ".join(name(e) for e in never_outside)))
    if lines:
        topics.append(("Calibration of the health degree", lines))

    # Sensitivity (paper, Fig. 11: H decreases when sensor anomalies occur).
    lines = []
    for e in run.estimators:
        per = m(e).get("mean_H_per_interval")
        healthy = _duration_weighted(per, run.intervals, lambda iv: iv.status == 1)
        anomalous = _duration_weighted(per, run.intervals, lambda iv: iv.status != 1)
        if healthy is None or anomalous is None:
            continue
        flat = [iv for iv, v in zip(run.intervals, per or [])
                if iv.status != 1 and _is_number(v) and v >= healthy - 0.01]
        text = ("%s: mean H %s over the healthy intervals, %s over the anomalous ones"
                % (name(e), _fixed(healthy, 3), _fixed(anomalous, 3)))
        if flat:
            text += "; it does not drop (by more than 0.01 below the healthy mean) in %s" % \
                "; ".join(_interval_name(iv) for iv in flat)
        lines.append(text + ".")
        if why.get(e):
            lines.append(why[e][0])
    if lines:
        topics.append(("Does H drop during anomalies?", lines))

    # Timing (paper: less than 1 ms per cycle in MATLAB R2010b).
    T = run.metrics.get("T")
    timings = [(e, m(e).get("time_per_cycle_us")) for e in run.estimators
               if _is_number(m(e).get("time_per_cycle_us"))]
    if timings:
        slowest = max(v for _, v in timings)
        text = "Time per cycle: %s. The slowest is %s the paper's 1 ms" % (
            ", ".join("%s %s µs" % (name(e), _format_number(v)) for e, v in timings),
            "below" if slowest < 1000 else "above")
        if _is_number(T) and T > 0:
            text += " and takes %s of the sample time T = %s s" % (
                _format_percent(slowest * 1e-6 / T, 2), _short(T))
        topics.append(("Timing", [text + "."]))
    return topics


# --------------------------------------------------------------------------------------------
# HTML
# --------------------------------------------------------------------------------------------

CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif;
       margin: 0 auto; max-width: 1200px; padding: 1em 2em 3em; color: #222; line-height: 1.45; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; }
h2 { font-size: 1.25em; margin-top: 1.8em; border-bottom: 1px solid #ccc; padding-bottom: 0.2em; }
.meta { color: #555; margin-top: 0; }
table { border-collapse: collapse; margin: 0.6em 0 1em; font-size: 0.92em; }
th, td { border: 1px solid #ccc; padding: 0.3em 0.6em; text-align: right; }
th { background: #f2f2f2; }
td.name, th.name { text-align: left; white-space: nowrap; }
th[colspan] { text-align: center; }
h3 { font-size: 1.05em; margin: 1em 0 0.3em; }
td.best { font-weight: bold; background: #eaf4ea; }
td.none0 { background: #fbeaea; }
.swatch { display: inline-block; width: 0.8em; height: 0.8em; border-radius: 2px;
          margin-right: 0.4em; vertical-align: baseline; }
code { background: #f5f5f5; padding: 0 0.2em; }
figure { margin: 1.5em 0; }
figure img { max-width: 100%; height: auto; border: 1px solid #ddd; }
figcaption { color: #333; font-size: 0.92em; margin-top: 0.3em; }
pre { background: #f7f7f7; border: 1px solid #ddd; padding: 0.8em; overflow-x: auto;
      font-size: 0.85em; }
.notes li { color: #8a4b00; }
.reading li { margin-bottom: 0.35em; }
.small { font-size: 0.85em; color: #555; }
.glance { background: #f3f7fb; border-left: 4px solid #1f77b4; padding: 0.5em 1em; margin: 1em 0; }
.glance ul { margin: 0.3em 0 0; padding-left: 1.2em; }
"""


def _e(text):
    return html.escape(str(text), quote=True)


def _cell(text, classes=()):
    cls = ' class="%s"' % " ".join(classes) if classes else ""
    return "<td%s>%s</td>" % (cls, _e(text))


def _estimator_cell(run, e):
    return ('<td class="name"><span class="swatch" style="background:%s"></span>%s '
            '<code>%s</code></td>' % (_e(run.colours[e]), _e(run.display_name(e)), _e(e)))


def _best_indices(values, lower_is_better, fmt):
    """Indices of the best value; ties as shown (same text) are all best."""
    candidates = [(v, i) for i, v in enumerate(values) if _is_number(v)]
    if len(candidates) < 2 or lower_is_better is None:
        return set()
    best = (min if lower_is_better else max)(candidates)[0]
    return {i for v, i in candidates if fmt(v) == fmt(best)}


def summary_table(run):
    m = run.estimator_metrics
    columns = (
        ("Position RMSE (m)", lambda e: m(e).get("position_rmse"), _format_number, True),
        ("Identification accuracy", lambda e: m(e).get("identification_accuracy"),
         _format_percent, False),
        ("False-alarm rate", lambda e: m(e).get("false_alarm_rate"),
         lambda v: _format_percent(v, 2), True),
        ("No-mode share", lambda e: m(e).get("no_mode_share"), lambda v: _format_percent(v, 2), True),
        ("Brier H", lambda e: m(e).get("brier"), lambda v: _fixed(v, 4), True),
        ("Brier 0/1 rule", lambda e: m(e).get("brier_threshold"), lambda v: _fixed(v, 4), True),
        ("Mean detection delay", None, None, None),
        ("Time per cycle (µs)", lambda e: m(e).get("time_per_cycle_us"), _format_number, True),
    )
    out = ["<table>", "<tr><th class=\"name\">Estimator</th>%s</tr>"
           % "".join("<th>%s</th>" % _e(c[0]) for c in columns)]
    values = {}
    for title, get, _fmt, lower in columns:
        if get is not None:
            values[title] = [get(e) for e in run.estimators]
    for row, e in enumerate(run.estimators):
        cells = [_estimator_cell(run, e)]
        for title, get, fmt, lower in columns:
            if get is None:
                mean, detected, total = mean_detection_delay(m(e).get("detection_delay"))
                text = "—" if not total else "%s (%d/%d detected)" % (
                    _format_seconds(mean) if detected else "—", detected, total)
                cells.append(_cell(text))
                continue
            best = _best_indices(values[title], lower, fmt)
            cells.append(_cell(fmt(values[title][row]), ("best",) if row in best else ()))
        out.append("<tr>%s</tr>" % "".join(cells))
    out.append("</table>")
    out.append('<p class="small">Bold: best of the estimators in that column (ties as shown are all '
               'bold). Detection delay: '
               'mean over the detected onsets (time from onset until the recognised mode equals '
               'the true one and holds). Brier scores against the true event '
               '||p − p<sub>M</sub>|| ≤ ε; lower is better.</p>')
    return "\n".join(out)


def interval_table(run):
    m = run.estimator_metrics
    if not run.intervals:
        return "<p>No intervals listed in metrics.json.</p>"
    groups = (
        ("Identification accuracy", "identification_accuracy_per_interval", _format_percent, False,
         [e for e in run.estimators
          if any(_is_number(v) for v in m(e).get("identification_accuracy_per_interval") or [])]),
        ("Position RMSE (m)", "position_rmse_per_interval", _format_number, True,
         list(run.estimators)),
        ("Mean H", "mean_H_per_interval", lambda v: _fixed(v, 3), None, list(run.estimators)),
    )
    groups = [g for g in groups if g[4]]
    out = ["<table>",
           "<tr><th class=\"name\" rowspan=\"2\">Interval</th><th class=\"name\" rowspan=\"2\">"
           "Anomaly</th><th class=\"name\" rowspan=\"2\">True status</th>%s</tr>"
           % "".join('<th colspan="%d">%s</th>' % (len(g[4]), _e(g[0])) for g in groups),
           "<tr>%s</tr>" % "".join(
               '<th><span class="swatch" style="background:%s"></span>%s</th>'
               % (_e(run.colours[e]), _e(run.display_name(e).split(" (")[0]))
               for g in groups for e in g[4])]
    for i, iv in enumerate(run.intervals):
        cells = ['<td class="name">%s–%s s</td>' % (_e(_short(iv.start)),
                                                    _e(_short(iv.end))),
                 '<td class="name">%s</td>' % _e(iv.label),
                 '<td class="name">%s</td>' % _e(run.status_label(iv.status))]
        for title, key, fmt, lower, estimators in groups:
            values = []
            for e in estimators:
                per = m(e).get(key) or []
                values.append(per[i] if i < len(per) else None)
            best = _best_indices(values, lower, fmt)
            for j, v in enumerate(values):
                classes = []
                if j in best:
                    classes.append("best")
                if key == "identification_accuracy_per_interval" and _is_number(v) and v == 0.0:
                    classes.append("none0")
                cells.append(_cell(fmt(v), classes))
        out.append("<tr>%s</tr>" % "".join(cells))
    out.append("</table>")
    out.append('<p class="small">Red: the true status is never recognised in that interval. '
               'Bold: best of the estimators for accuracy and RMSE. Each estimator flies its own '
               'closed loop with the same random numbers.</p>')
    return "\n".join(out)


def delay_table(run):
    m = run.estimator_metrics
    with_delays = [e for e in run.estimators if m(e).get("detection_delay")]
    if not with_delays:
        return "<p>No detection delays in metrics.json.</p>"
    onsets = collections.OrderedDict()
    for e in with_delays:
        for d in m(e)["detection_delay"]:
            key = (d.get("onset"), d.get("status"), d.get("label"))
            onsets.setdefault(key, {})[e] = d.get("delay")
    out = ["<table>", "<tr><th>Onset (s)</th><th class=\"name\">Anomaly</th>"
           "<th class=\"name\">True status</th>%s</tr>" % "".join(
               '<th><span class="swatch" style="background:%s"></span>%s</th>'
               % (_e(run.colours[e]), _e(run.display_name(e))) for e in with_delays)]
    for (onset, status, label), per in sorted(onsets.items(), key=lambda item: (
            item[0][0] if _is_number(item[0][0]) else math.inf)):
        status_text = run.status_label(int(status)) if _is_number(status) else "—"
        cells = [_cell(_short(onset)), '<td class="name">%s</td>' % _e(label or "—"),
                 '<td class="name">%s</td>' % _e(status_text)]
        for e in with_delays:
            if e not in per:
                cells.append(_cell("—"))
            else:
                v = per[e]
                cells.append(_cell(_format_seconds(v), () if _is_number(v) else ("none0",)))
        out.append("<tr>%s</tr>" % "".join(cells))
    out.append("</table>")
    skipped = [run.display_name(e) for e in run.estimators if e not in with_delays]
    if skipped:
        out.append('<p class="small">Not listed (no mode identification): %s.</p>'
                   % _e(", ".join(skipped)))
    return "\n".join(out)


def at_a_glance(run, besides):
    """The first screen's answer to "does H drop, and why": sentences from flight.csv and the
    flights beside this one ([(entry, RunData)], beside_runs)."""
    facts = {e: h_facts(run, e) for e in run.estimators}
    facts = {e: f for e, f in facts.items() if f is not None}
    if not facts:
        return []
    name = run.display_name
    eps = next(iter(facts.values()))["eps"]
    sentences = []
    mean_H = {e: float(np.mean(f["H"][f["ok"]])) for e, f in facts.items()}
    inside = [e for e, f in facts.items() if f["outside"] == 0.0 and mean_H[e] >= 0.99]
    if inside:
        sentences.append(
            "H of the %s stays at 1: %s the set (largest deviation %s m against eps = %s m) "
            "and the estimated spread is %s of eps, so H has no drop to show and a Brier score of 0 says "
            "nothing about it."
            % (" and the ".join(name(e) for e in inside), "their vehicles never leave" if len(inside) > 1 else "its vehicle never leaves",
               " / ".join(_format_number(facts[e]["largest_deviation"], 2) for e in inside), _short(eps),
               " / ".join(_format_percent(facts[e]["median_spread"] / eps, 0) for e in inside)))
    for e, f in facts.items():
        if f["outside"] == 0.0 and e not in inside:
            sentences.append(
                "The vehicle of the %s never leaves the set, yet its mean H is %s (lowest %s): H falls where "
                "the estimate leaves the set or its spread reaches eps, so these drops are H's false alarms."
                % (name(e), _fixed(mean_H[e], 3), _fixed(float(np.min(f["H"][f["ok"]])), 3)))
        if f["outside"] > 0.0 and mean_H[e] - (1.0 - f["outside"]) >= 0.2:
            sentences.append(
                "The vehicle of the %s is outside the set on %s of the steps (largest deviation %s m), yet its "
                "mean H is %s: H is what the estimate believes, and where the estimate follows a faulty "
                "reading the vehicle is flown away while H stays high (Reading, Sensitivity)."
                % (name(e), _format_percent(f["outside"]), _format_number(f["largest_deviation"], 2),
                   _fixed(mean_H[e], 3)))
        elif f["outside"] > 0.0:
            sentences.append(
                "The vehicle of the %s is outside the set on %s of the steps (largest deviation %s m); its mean H "
                "is %s against %s of the steps inside, and H lies strictly between 0.01 and 0.99 on %s of them."
                % (name(e), _format_percent(f["outside"]), _format_number(f["largest_deviation"], 2),
                   _fixed(mean_H[e], 3), _format_percent(1.0 - f["outside"]), _format_percent(f["between"])))
    best = None
    for entry, other in besides:
        for e in other.estimators:
            em = other.estimator_metrics(e)
            brier, rule = em.get("brier"), em.get("brier_threshold")
            if _is_number(brier) and _is_number(rule) and (best is None or rule - brier > best[0]):
                best = (rule - brier, entry, other, e, brier, rule)
    if best is not None and h_beats_rule(best[4], best[5]):
        _, entry, other, e, brier, rule = best
        sentences.append("Where the estimated spread is a sizeable share of eps, H is graded and says more than "
                         "the 0/1 rule: flown beside, on %s, H of the %s scores %s against the rule's %s "
                         "(section \u201cWhere H and the 0/1 rule differ\u201d)."
                         % (entry.get("spec"), other.display_name(e), _fixed(brier, 4), _fixed(rule, 4)))
    return sentences


def h_beats_rule(brier, rule):
    """H "differs" from the 0/1 rule: it scores at least 5 % better (and by more than the tie)."""
    return rule - brier > max(TIE_BRIER, 0.05 * rule)


def beside_runs(run):
    """[(entry, RunData)] of the scenarios flown beside this one (`run --beside`, metrics.json
    "beside"); a folder that cannot be read is a note, not an error."""
    out = []
    for entry in run.metrics.get("beside") or []:
        if not isinstance(entry, dict) or not isinstance(entry.get("folder"), str):
            continue
        try:
            out.append((entry, RunData(os.path.join(run.outdir, entry["folder"]))))
        except InputError as error:
            run.notes.append("beside run %s not read: %s" % (entry.get("spec"), error))
    return out


def beside_section(run, besides, figures_drawn=True):
    """HTML comparing H with the 0/1 rule on the scenarios flown beside this one ([(entry,
    RunData)], beside_runs): where the vehicle leaves the set and the estimate's spread is a
    sizeable share of eps, H and the rule differ; where the spread is a small share, H is itself 0
    or 1 and they agree."""
    if not besides:
        return ""
    rows = []  # (entry, run beside, estimator, h_facts, Brier H, Brier 0/1)
    for entry, other in besides:
        for e in other.estimators:
            f = h_facts(other, e)
            em = other.estimator_metrics(e)
            brier, rule = em.get("brier"), em.get("brier_threshold")
            if f is not None and _is_number(brier) and _is_number(rule):
                rows.append((entry, other, e, f, brier, rule))
    out = ["<p>The case study cannot show what H adds: its vehicles stay inside the set. Beside it, "
           "the same estimators on other scenarios (<code>copterhealth run --beside</code>), each with "
           "its own report:</p>",
           "<table>", "<tr><th class=\"name\">Flown beside</th><th>eps (m)</th><th class=\"name\">"
           "Estimator</th><th>Steps outside the set</th><th>Median spread / eps</th>"
           "<th>Steps with 0.01 &lt; H &lt; 0.99</th><th>Brier H</th><th>Brier 0/1 rule</th></tr>"]
    for entry, other, e, f, brier, rule in rows:
        link = '<a href="%s/report.html">%s</a>' % (_e(entry["folder"]), _e(entry.get("spec", "")))
        better = h_beats_rule(brier, rule)
        out.append("<tr><td class=\"name\">%s</td>%s%s%s%s%s%s%s</tr>" % (
            link, _cell(_short(f["eps"])), _estimator_cell(other, e), _cell(_format_percent(f["outside"], 2)),
            _cell(_format_percent(f["median_spread"] / f["eps"], 0)), _cell(_format_percent(f["between"])),
            _cell(_fixed(brier, 4), ("best",) if better else ()), _cell(_fixed(rule, 4))))
    out.append("</table>")
    out.append('<p class="small">Spread: sqrt of the trace of the estimate&rsquo;s position covariance. '
               'Bold: H scores at least 5 %% better than the 0/1 rule (and by more than %s).</p>'
               % _fixed(TIE_BRIER, 4))
    sentences = []
    agree = [r for r in rows if not h_beats_rule(r[4], r[5]) and r[3]["outside"] > 0.0]
    if agree:
        sentences.append("Where the spread is a small share of eps, H is itself 0 or 1 almost everywhere "
                         "and scores as the 0/1 rule does, although the vehicle leaves the set: %s."
                         % "; ".join("%s, %s: outside on %s, spread %s of eps, Brier %s vs %s"
                                     % (entry.get("spec"), other.display_name(e), _format_percent(f["outside"], 2),
                                        _format_percent(f["median_spread"] / f["eps"], 0),
                                        _fixed(brier, 4), _fixed(rule, 4))
                                     for entry, other, e, f, brier, rule in agree))
    differ = [r for r in rows if h_beats_rule(r[4], r[5])]
    if differ:
        sentences.append("Where the spread is a sizeable share of eps, H is graded and scores better than "
                         "the 0/1 rule: %s."
                         % "; ".join("%s, %s: spread %s of eps, H between 0.01 and 0.99 on %s of the "
                                     "steps, Brier %s vs %s"
                                     % (entry.get("spec"), other.display_name(e),
                                        _format_percent(f["median_spread"] / f["eps"], 0),
                                        _format_percent(f["between"]), _fixed(brier, 4), _fixed(rule, 4))
                                     for entry, other, e, f, brier, rule in differ))
    if sentences:
        out.append('<ul class="reading">%s</ul>' % "".join("<li>%s</li>" % _e(x) for x in sentences))
    if differ and figures_drawn:
        entry = max(differ, key=lambda r: r[5] - r[4])[0]
        for name, caption in (("fig11_health_degree_modified_imm.png", "H of the modified IMM"),
                              ("reliability_diagram.png", "Reliability of H and of the 0/1 rule")):
            path = "%s/figures/%s" % (entry["folder"], name)
            if os.path.isfile(os.path.join(run.outdir, path)):
                out.append('<figure><img src="%s" alt="%s"><figcaption>%s, flown beside: %s. '
                           "<code>%s</code></figcaption></figure>"
                           % (_e(path), _e(caption), _e(caption), _e(entry.get("spec", "")), _e(path)))
    return "\n".join(out)


def build_html(run, figure_notes=(), figures_drawn=True):
    meta = run.metrics
    title = "copterhealth report — scenario %s" % meta.get("scenario", "?")
    parts = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
             '<meta name="viewport" content="width=device-width, initial-scale=1">',
             "<title>%s</title>" % _e(title), "<style>%s</style>" % CSS, "</head>", "<body>",
             "<h1>%s</h1>" % _e(title)]
    # `evaluate` on a recorded flight names its input instead of a seed.
    source = ("input", meta.get("input")) if meta.get("input") else ("seed", meta.get("seed"))
    facts = [("scenario", meta.get("scenario")), source,
             ("eps", "%s m" % _short(meta.get("eps")) if _is_number(meta.get("eps"))
              else None),
             ("health region", meta.get("region")),
             ("interval window", "%s s" % _short(meta.get("window"))
              if _is_number(meta.get("window")) else None),
             ("steps", meta.get("steps")), ("T", "%s s" % _short(meta.get("T"))
                                            if _is_number(meta.get("T")) else None)]
    parts.append('<p class="meta">%s</p>' % " · ".join(
        "%s: <strong>%s</strong>" % (_e(k), _e(v if v is not None else "—")) for k, v in facts))
    parts.append('<p class="small">Health evaluation of a multicopter with IMM filters after '
                 'Zhao, Quan &amp; Cai (2017), case study of section 4, measured against the '
                 'simulator&rsquo;s ground truth. Generated by '
                 '<code>python/report/make_report.py</code> from <code>metrics.json</code>, '
                 '<code>scenario.yaml</code> and the estimators&rsquo; CSV files.</p>')

    besides = beside_runs(run)
    glance = at_a_glance(run, besides)
    if glance:
        parts.append('<div class="glance"><strong>Does H drop, and why?</strong><ul>%s</ul></div>'
                     % "".join("<li>%s</li>" % _e(x) for x in glance))

    parts.append("<h2>Summary</h2>")
    parts.append(summary_table(run))

    parts.append("<h2>Reading of the results</h2>")
    reading = reading_of_results(run)
    if reading:
        for topic, sentences in reading:
            parts.append("<h3>%s</h3>" % _e(topic))
            parts.append('<ul class="reading">%s</ul>'
                         % "".join("<li>%s</li>" % _e(s[:1].upper() + s[1:]) for s in sentences))
    else:
        parts.append("<p>Not enough numbers in metrics.json for a reading.</p>")
    parts.append('<p class="small">Generated from the numbers above, not written in advance. '
                 'Differences below %.1f percentage points of accuracy, %s of Brier score or '
                 '%d %% of RMSE are called &ldquo;about the same&rdquo;.</p>'
                 % (100 * TIE_ACCURACY, _fixed(TIE_BRIER, 4), int(100 * TIE_RMSE_RELATIVE)))

    beside = beside_section(run, besides, figures_drawn)
    if beside:
        parts.append("<h2>Where H and the 0/1 rule differ</h2>")
        parts.append(beside)

    parts.append("<h2>Per interval</h2>")
    parts.append(interval_table(run))

    parts.append("<h2>Detection delay per anomaly onset</h2>")
    parts.append(delay_table(run))

    parts.append("<h2>Figures</h2>")
    if not figures_drawn:
        parts.append('<p class="notes">The figures were not drawn (matplotlib missing?): install '
                     'Debian&rsquo;s <code>python3-matplotlib</code> and rerun '
                     '<code>python3 python/report/make_report.py OUTDIR</code>.</p>')
    for name, paper, caption, _method in figures_for(run):
        mirror = ("<strong>Mirrors paper %s.</strong> " % _e(paper)) if paper else \
            "<strong>Not in the paper.</strong> "
        # Captions are this file's own constant HTML (entities, <sub>); nothing from input.
        parts.append('<figure id="%s"><img src="figures/%s" alt="%s">'
                     "<figcaption>%s%s <code>figures/%s</code></figcaption></figure>"
                     % (_e(name[:-4]), _e(name), _e(name[:-4].replace("_", " ")), mirror, caption,
                        _e(name)))

    parts.append("<h2>Scenario</h2>")
    if run.scenario_text is not None:
        parts.append("<pre>%s</pre>" % _e(run.scenario_text))
    else:
        parts.append("<p>scenario.yaml not found.</p>")

    notes = list(run.notes) + list(figure_notes)
    if notes:
        parts.append("<h2>Notes</h2>")
        parts.append('<ul class="notes">%s</ul>' % "".join("<li>%s</li>" % _e(n) for n in notes))
    parts += ["</body>", "</html>", ""]
    return "\n".join(parts)


def _write_text_atomically(path, text):
    directory = os.path.dirname(path) or "."
    handle, temporary = tempfile.mkstemp(prefix=".tmp-", dir=directory)
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(temporary, path)
    finally:
        if os.path.exists(temporary):
            os.unlink(temporary)


# --------------------------------------------------------------------------------------------
# Entry points
# --------------------------------------------------------------------------------------------

def make_report(outdir, dpi=150, figures=True, progress=None):
    """Figures and report.html for one `copterhealth run` output directory.

    Raises InputError when OUTDIR lacks metrics.json or a file is malformed, ImportError when
    figures are asked for and matplotlib is missing (use figures=False to write the tables only).
    """
    if np is None:
        raise ImportError("NumPy is not available to %s" % sys.executable)
    started = time.time()
    run = RunData(outdir)
    if progress:
        progress("read %s in %.1f s" % (", ".join(sorted(run.flights)), time.time() - started))
    figure_paths, figure_notes = ([], [])
    if figures:
        figure_paths, figure_notes = make_figures(run, dpi=dpi, progress=progress)
    html_path = os.path.join(outdir, "report.html")
    _write_text_atomically(html_path, build_html(run, figure_notes, figures_drawn=figures))
    return ReportResult(html_path, figure_paths, list(run.notes) + figure_notes,
                        time.time() - started)


def main(argv=None):
    parser = argparse.ArgumentParser(
        description="Figures (OUTDIR/figures/*.png) and an offline report (OUTDIR/report.html) "
                    "from the outputs of `copterhealth run --out OUTDIR`.")
    parser.add_argument("outdir", metavar="OUTDIR", help="directory written by copterhealth run")
    parser.add_argument("--dpi", type=int, default=150, help="resolution of the PNGs (default 150)")
    parser.add_argument("--no-figures", action="store_true", help="write report.html only")
    parser.add_argument("--quiet", action="store_true", help="no progress on stderr")
    args = parser.parse_args(argv)

    def progress(message):
        if not args.quiet:
            print("make_report: " + message, file=sys.stderr, flush=True)

    if np is None:
        print("make_report: NumPy is not available to %s. Install python3-numpy and "
              "python3-matplotlib (Debian) or run this script with a python3 that has them, "
              "for example /usr/bin/python3." % sys.executable, file=sys.stderr)
        return 3
    figures = not args.no_figures
    status = 0
    if figures:
        try:
            _matplotlib()
        except ImportError as error:
            print("make_report: matplotlib is not available to %s (%s); writing the report "
                  "without figures. Install it (Debian: apt-get install python3-matplotlib) or "
                  "run this script with a python3 that has it." % (sys.executable, error),
                  file=sys.stderr)
            figures = False
            status = 3
    try:
        result = make_report(args.outdir, dpi=args.dpi, figures=figures, progress=progress)
    except InputError as error:
        print("make_report: %s" % error, file=sys.stderr)
        return 2
    for note in result.notes:
        print("make_report: note: %s" % note, file=sys.stderr)
    progress("wrote %s and %d figures in %.1f s" % (result.html_path, len(result.figure_paths),
                                                   result.seconds))
    if status == 0 and any("not drawn" in n for n in result.notes):
        status = 1
    return status


if __name__ == "__main__":
    sys.exit(main())
