#!/usr/bin/python3
"""Figures of a cr10-study run, one PNG per pattern.
Scripted operator (like the reference paper's): left, the executed TCP path of the humanized run
coloured by the controller's curvature estimate (the traditional run in grey); right, the
operator's input speed (K_v * |stick|), the commanded speed of both modes and the curvature
estimate (right axis) against time.
Tracking operator (runs.csv has personas): left, the displayed target (STUDY/targets/ID.csv) and
the executed TCP path of every mode; right, the measured TCP speed of every mode and the
operator's stick speed (K_v * |stick|) in direct mode against time; one persona (--persona,
default power:-0.33), repetition 0.

Usage: plot_study.py --runs STUDY/runs.csv --out-dir STUDY/figures [--targets STUDY/targets]
                     [--persona P] [--k-v 0.2]
Needs python3-matplotlib (Debian). Reads the run logs named in runs.csv (docs/log-format.md).
"""
import argparse
import csv
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.colors import LogNorm  # noqa: E402

# The run-log reader and drawing helpers shared with cr10-plot live next to this script.
sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
import cr10_plotlib as lib  # noqa: E402


COLUMNS = ["t_s", "joy_vx", "joy_vy", "curvature", "cmd_vx_mps", "cmd_vy_mps", "tcp_x_m",
           "tcp_y_m"]


def read_log(path):
    return lib.read_log(path, COLUMNS, COLUMNS)


def plot_pattern(pattern, logs, k_v, out_path):
    hum = read_log(logs["humanized"])
    direct = read_log(logs["direct"]) if "direct" in logs else None
    fig, (ax_path, ax_t) = plt.subplots(1, 2, figsize=(12, 4.6),
                                        gridspec_kw={"width_ratios": [1, 1.5]})
    fig.suptitle(f"{pattern}: humanized vs traditional (direct) teleoperation")

    if direct is not None:
        ax_path.plot([x * 1e3 for x in direct["tcp_x_m"]], [y * 1e3 for y in direct["tcp_y_m"]],
                     color="0.7", lw=1.0, label="traditional")
    xs = [x * 1e3 for x in hum["tcp_x_m"]]
    ys = [y * 1e3 for y in hum["tcp_y_m"]]
    curv = [max(c, 1e-3) for c in hum["curvature"]]
    moving = sorted(c for c, vx, vy in zip(hum["curvature"], hum["cmd_vx_mps"],
                                           hum["cmd_vy_mps"])
                    if math.hypot(vx, vy) > 0.01 and c > 0.0)
    lo = moving[len(moving) // 50] if moving else 1e-3
    hi = moving[-1 - len(moving) // 50] if moving else 1.0
    lc = lib.coloured_path(ax_path, xs, ys, curv, LogNorm(vmin=lo, vmax=max(hi, lo * 1.01)))
    ax_path.set_aspect("equal", adjustable="datalim")
    ax_path.set_xlabel("x [mm]")
    ax_path.set_ylabel("y [mm]")
    ax_path.set_title("executed TCP path, humanized")
    fig.colorbar(lc, ax=ax_path, label="curvature estimate [1/unit]")
    if direct is not None:
        ax_path.legend(loc="best", fontsize=8)

    t = hum["t_s"]
    v_in = [k_v * math.hypot(a, b) for a, b in zip(hum["joy_vx"], hum["joy_vy"])]
    v_cmd = [math.hypot(a, b) for a, b in zip(hum["cmd_vx_mps"], hum["cmd_vy_mps"])]
    ax_t.plot(t, v_in, color="tab:blue", lw=1.0, label="user input speed (K_v·|V_i|)")
    ax_t.plot(t, v_cmd, color="tab:red", lw=1.0, label="commanded speed, humanized")
    if direct is not None:
        v_dir = [math.hypot(a, b) for a, b in zip(direct["cmd_vx_mps"], direct["cmd_vy_mps"])]
        ax_t.plot(direct["t_s"], v_dir, color="0.6", lw=0.8, ls="--",
                  label="commanded speed, traditional")
    ax_t.set_xlabel("time [s]")
    ax_t.set_ylabel("speed [m/s]")
    ax_c = ax_t.twinx()
    ax_c.plot(t, hum["curvature"], color="tab:green", lw=0.8, alpha=0.7,
              label="curvature estimate")
    ax_c.set_yscale("log")
    ax_c.set_ylabel("curvature estimate [1/unit]", color="tab:green")
    lines = ax_t.get_legend_handles_labels()
    lines_c = ax_c.get_legend_handles_labels()
    ax_t.legend(lines[0] + lines_c[0], lines[1] + lines_c[1], loc="upper right", fontsize=8)
    ax_t.set_title("speeds and curvature against time")
    fig.tight_layout()
    fig.savefig(out_path, dpi=110)
    plt.close(fig)


MODE_COLOURS = {"direct": "0.45", "paper": "tab:orange", "humanized": "tab:red",
                "path": "tab:blue"}


def read_target(path):
    xs, ys = [], []
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            xs.append(float(r["x_m"]))
            ys.append(float(r["y_m"]))
    return xs, ys


def plot_tracking(pattern, persona, logs, target_path, k_v, out_path):
    fig, (ax_path, ax_t) = plt.subplots(1, 2, figsize=(12, 4.6),
                                        gridspec_kw={"width_ratios": [1, 1.5]})
    fig.suptitle(f"{pattern}: closed-loop operator, persona {persona}, repetition 0")
    if target_path and os.path.isfile(target_path):
        tx, ty = read_target(target_path)
        ax_path.plot([x * 1e3 for x in tx], [y * 1e3 for y in ty], color="k", lw=2.2,
                     alpha=0.25, label="target")
    direct = None
    for mode, colour in MODE_COLOURS.items():
        if mode not in logs:
            continue
        log = read_log(logs[mode])
        if mode == "direct":
            direct = log
        ax_path.plot([x * 1e3 for x in log["tcp_x_m"]], [y * 1e3 for y in log["tcp_y_m"]],
                     color=colour, lw=0.9, label=mode)
        ax_t.plot(log["t_s"], lib.tcp_speed(log), color=colour, lw=0.9, label=f"TCP speed, {mode}")
    if direct is not None:
        v_in = [k_v * math.hypot(a, b) for a, b in zip(direct["joy_vx"], direct["joy_vy"])]
        ax_t.plot(direct["t_s"], v_in, color="k", lw=0.6, ls=":",
                  label="stick speed K_v·|V|, direct")
    ax_path.set_aspect("equal", adjustable="datalim")
    ax_path.set_xlabel("x [mm]")
    ax_path.set_ylabel("y [mm]")
    ax_path.set_title("target and executed TCP path per mode")
    ax_path.legend(loc="best", fontsize=7)
    ax_t.set_xlabel("time [s]")
    ax_t.set_ylabel("speed [m/s]")
    ax_t.set_title("measured TCP speed per mode")
    ax_t.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    fig.savefig(out_path, dpi=80)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", required=True, help="runs.csv written by cr10-study")
    ap.add_argument("--out-dir", required=True, help="directory of the PNG figures")
    ap.add_argument("--k-v", type=float, default=0.2, help="TCP speed per stick unit [m/s]")
    ap.add_argument("--targets", default="", help="directory of the displayed targets (tracking)")
    ap.add_argument("--persona", default="power:-0.33",
                    help="tracking: the persona whose runs are drawn (else the first one)")
    args = ap.parse_args()
    if not os.path.isfile(args.runs):
        print(f"plot_study.py: {args.runs}: no such file", file=sys.stderr)
        return 2
    os.makedirs(args.out_dir, exist_ok=True)
    patterns = {}
    order = []
    with open(args.runs, newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["rep"] == "0"]
    personas = []
    for r in rows:
        p = r.get("persona", "")
        if p and p != "noise" and p not in personas:
            personas.append(p)
    if personas:
        persona = args.persona if args.persona in personas else personas[0]
        made = 0
        for r in rows:
            if r["persona"] == persona:
                if r["pattern"] not in patterns:
                    patterns[r["pattern"]] = {}
                    order.append(r["pattern"])
                patterns[r["pattern"]][r["mode"]] = r["name"]
        for p in order:
            pid = p.lower().replace(" ", "-")
            target = os.path.join(args.targets, pid + ".csv") if args.targets else ""
            plot_tracking(p, persona, patterns[p], target, args.k_v,
                          os.path.join(args.out_dir, pid + ".png"))
            made += 1
        print(f"plot_study.py: {made} figure(s) in {args.out_dir}", file=sys.stderr)
        return 0
    for r in rows:
        if r["pattern"] not in patterns:
            patterns[r["pattern"]] = {}
            order.append(r["pattern"])
        patterns[r["pattern"]][r["mode"]] = r["name"]
    made = 0
    for p in order:
        logs = patterns[p]
        if "humanized" not in logs:
            continue
        pid = p.lower().replace(" ", "-")
        plot_pattern(p, logs, args.k_v, os.path.join(args.out_dir, pid + ".png"))
        made += 1
    print(f"plot_study.py: {made} figure(s) in {args.out_dir}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
