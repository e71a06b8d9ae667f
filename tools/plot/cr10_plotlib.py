"""Run-log reading and drawing helpers shared by cr10-plot (cr10_plot.py) and plot_study.py.

Logs are the CSV files of docs/log-format.md, read by column name, so columns added later do not
break a reader. Needs python3-matplotlib (Debian) for the drawing helpers only.
"""
import csv
import math
import os
import re
import sys

# Text columns of the run log; every other column is a number.
TEXT_COLUMNS = ("state", "mode", "fault_causes")

# Supervisor states and the band colours the figures draw behind time plots (IDLE: none).
STATE_COLOURS = {"ACTIVE": "#d9f2d9", "STOPPING": "#ffe4b3", "FAULT": "#f7c6c6"}


class LogError(Exception):
    """A log that cannot be read: missing, not a run log, or without the needed columns."""


def read_log(path, names=None, required=()):
    """Columns of a run log as lists: {name: [values]}; numbers as float (nan kept), the text
    columns as str. names: the columns to keep (None: all). required: columns that must exist.
    A cut last line (too few fields) is left out with a warning, as cr10-analyze does."""
    if not os.path.isfile(path):
        raise LogError(f"{path}: no such file")
    try:
        with open(path, newline="") as f:
            lines = [line for line in f if line.strip() and not line.startswith("#")]
    except (OSError, UnicodeDecodeError) as e:
        raise LogError(f"{path}: cannot read: {e}") from e
    if not lines:
        raise LogError(f"{path}: empty, not a run log")
    reader = csv.reader(lines)
    header = next(reader)
    missing = [n for n in tuple(required) + ("t_s",) if n not in header]
    if missing:
        raise LogError(f"{path}: not a run log (no column {', '.join(missing)})")
    keep = [n for n in (names if names is not None else header) if n in header]
    index = {n: header.index(n) for n in keep}
    cols = {n: [] for n in keep}
    cut = 0
    rows = 0
    for lineno, row in enumerate(reader, start=2):
        if len(row) != len(header):
            cut += 1
            continue
        try:
            values = {n: (row[i] if n in TEXT_COLUMNS else float(row[i]))
                      for n, i in index.items()}
        except ValueError:
            raise LogError(f"{path}:{lineno}: not a number in a numeric column") from None
        for n, v in values.items():
            cols[n].append(v)
        rows += 1
    if cut:
        print(f"warning: {path}: {cut} row(s) with a wrong number of fields left out "
              "(a cut last line?)", file=sys.stderr)
    if rows == 0:
        raise LogError(f"{path}: no rows")
    return cols


def tcp_speed(log, half=4):
    """Measured TCP speed in the plane [m/s]: central difference over 2*half ticks (sensor noise
    out)."""
    t, x, y = log["t_s"], log["tcp_x_m"], log["tcp_y_m"]
    n = len(t)
    v = []
    for i in range(n):
        a, b = max(0, i - half), min(n - 1, i + half)
        dt = t[b] - t[a]
        s = math.hypot(x[b] - x[a], y[b] - y[a]) / dt if dt > 0 else 0.0
        v.append(s if math.isfinite(s) else 0.0)
    return v


def coloured_path(ax, x, y, values, norm, cmap="viridis", lw=2.0):
    """Draws the polyline (x, y) coloured by values (one per point; segment i takes values[i])
    and returns its LineCollection (for a colour bar)."""
    from matplotlib.collections import LineCollection
    segs = [[(x[i], y[i]), (x[i + 1], y[i + 1])] for i in range(len(x) - 1)]
    lc = LineCollection(segs, cmap=cmap, norm=norm)
    lc.set_array(list(values[:-1]))
    lc.set_linewidth(lw)
    ax.add_collection(lc)
    ax.autoscale()
    return lc


def state_bands(ax, t, states):
    """Shades the time axis behind the curves by supervisor state (IDLE left blank)."""
    if not t:
        return
    start = 0
    for i in range(1, len(t) + 1):
        if i == len(t) or states[i] != states[start]:
            colour = STATE_COLOURS.get(states[start])
            if colour is not None:
                end = t[i] if i < len(t) else t[-1]
                ax.axvspan(t[start], end, color=colour, lw=0, zorder=0)
            start = i


def state_legend_handles():
    """Legend patches of the state bands."""
    from matplotlib.patches import Patch
    return [Patch(color=c, label=s) for s, c in STATE_COLOURS.items()]


def read_joint_speed_limits(model_path):
    """qd_max_radps of a CR10 model YAML (config/cr10_model.yaml), or None if not found. A
    regular expression, not a YAML parser: the key holds one flow list of six numbers."""
    try:
        with open(model_path) as f:
            text = f.read()
    except OSError:
        return None
    m = re.search(r"^\s*qd_max_radps:\s*\[([^\]]*)\]", text, re.M)
    if not m:
        return None
    try:
        values = [float(v) for v in m.group(1).split(",")]
    except ValueError:
        return None
    return values if len(values) == 6 else None
