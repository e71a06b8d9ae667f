#!/usr/bin/python3
"""cr10-plot: a figure of one or more cr10-teleop run logs (docs/log-format.md).

Per log: the executed TCP path coloured by the measured TCP speed (the intended path in grey
where the log has intended_x_m/intended_y_m, mode path); TCP speed, curvature and gain against
time; commanded joint speeds against their limits (the model's qd_max_radps) and measured joint
torques; the supervisor state as bands behind every time plot.

Usage: cr10-plot LOG... [--out FILE.png] [--model MODEL.yaml] [--tau-max-nm A,B,C,D,E,F]
Exit codes: 0 written, 1 matplotlib missing or the figure could not be written, 2 bad arguments
or a missing or unreadable log. Needs python3-matplotlib (Debian).
"""
import argparse
import math
import os
import sys

# The shared helpers live next to this script (also when it is called through a symlink).
sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
import cr10_plotlib as lib  # noqa: E402

COLUMNS = ["t_s", "state", "mode", "joy_vx", "joy_vy", "curvature", "gain", "cmd_vx_mps",
           "cmd_vy_mps", "tcp_x_m", "tcp_y_m", "lag_m", "intended_x_m", "intended_y_m",
           "path_curvature_per_m"] + \
          [f"qd_cmd{j}_radps" for j in range(1, 7)] + [f"tau{j}_nm" for j in range(1, 7)]
REQUIRED = ["t_s", "state", "tcp_x_m", "tcp_y_m", "cmd_vx_mps", "cmd_vy_mps", "gain",
            "curvature"] + [f"qd_cmd{j}_radps" for j in range(1, 7)] + \
           [f"tau{j}_nm" for j in range(1, 7)]
JOINT_COLOURS = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown"]


def default_model():
    here = os.path.dirname(os.path.realpath(__file__))
    return os.path.normpath(os.path.join(here, "..", "..", "config", "cr10_model.yaml"))


def finite(values):
    return [v for v in values if math.isfinite(v)]


def draw_log(fig, grid, row, path, log, qd_max, tau_max):
    from matplotlib.colors import Normalize
    t = log["t_s"]
    mode = log["mode"][-1] if log.get("mode") else "?"
    ax_path = fig.add_subplot(grid[2 * row:2 * row + 2, 0])
    ax_v = fig.add_subplot(grid[2 * row, 1])
    ax_c = fig.add_subplot(grid[2 * row + 1, 1], sharex=ax_v)
    ax_qd = fig.add_subplot(grid[2 * row, 2], sharex=ax_v)
    ax_tau = fig.add_subplot(grid[2 * row + 1, 2], sharex=ax_v)

    # Path: executed, coloured by measured speed; intended (mode path) in grey underneath.
    v = lib.tcp_speed(log)
    xs = [x * 1e3 for x in log["tcp_x_m"]]
    ys = [y * 1e3 for y in log["tcp_y_m"]]
    ok = [i for i in range(len(xs)) if math.isfinite(xs[i]) and math.isfinite(ys[i])]
    xs, ys, vs = [xs[i] for i in ok], [ys[i] for i in ok], [v[i] for i in ok]
    ix, iy = log.get("intended_x_m"), log.get("intended_y_m")
    if ix and any(a != 0.0 or b != 0.0 for a, b in zip(ix, iy)):
        pts = [(a * 1e3, b * 1e3) for a, b in zip(ix, iy)
               if (a != 0.0 or b != 0.0) and math.isfinite(a) and math.isfinite(b)]
        # On top, thin and dashed: in mode path the executed path lies on it.
        ax_path.plot([p[0] for p in pts], [p[1] for p in pts], color="0.35", lw=0.8, ls="--",
                     label="intended (operator)", zorder=3)
        ax_path.legend(loc="upper right", fontsize=7)
    v_hi = max(finite(vs) + [1e-3])
    lc = lib.coloured_path(ax_path, xs, ys, vs, Normalize(vmin=0.0, vmax=v_hi), cmap="plasma")
    lc.set_zorder(2)
    ax_path.set_aspect("equal", adjustable="datalim")
    ax_path.set_xlabel("x [mm]")
    ax_path.set_ylabel("y [mm]")
    ax_path.set_title(f"{os.path.basename(path)} (mode {mode}): executed TCP path", fontsize=9)
    fig.colorbar(lc, ax=ax_path, label="measured TCP speed [m/s]", shrink=0.8)

    # Speeds.
    lib.state_bands(ax_v, t, log["state"])
    v_cmd = [math.hypot(a, b) for a, b in zip(log["cmd_vx_mps"], log["cmd_vy_mps"])]
    ax_v.plot(t, v, color="tab:red", lw=1.0, label="measured TCP")
    ax_v.plot(t, v_cmd, color="k", lw=0.7, ls="--", label="commanded")
    ax_v.set_ylabel("speed [m/s]")
    ax_v.set_title("TCP speed", fontsize=9)
    ax_v.set_ylim(0.0, max(finite(v + v_cmd) + [1e-3]) * 1.3)
    handles, labels = ax_v.get_legend_handles_labels()
    bands = lib.state_legend_handles()
    ax_v.legend(handles + bands, labels + [b.get_label() for b in bands], loc="upper center",
                fontsize=6, ncol=5)

    # Curvature (log scale) and gain.
    lib.state_bands(ax_c, t, log["state"])
    curv = log["path_curvature_per_m"] if mode == "path" and "path_curvature_per_m" in log \
        else log["curvature"]
    label = "path curvature [1/m]" if mode == "path" else "curvature estimate [1/unit]"
    pos = [(a, c) for a, c in zip(t, curv) if c > 0 and math.isfinite(c)]
    if pos:
        ax_c.plot([p[0] for p in pos], [p[1] for p in pos], color="tab:green", lw=0.8)
        ax_c.set_yscale("log")
    ax_c.set_ylabel(label, color="tab:green", fontsize=8)
    ax_g = ax_c.twinx()
    ax_g.plot(t, log["gain"], color="tab:blue", lw=0.9)
    # The gain |V_h|/|V_i| spikes where the stick crosses the deadband; scale to the motion.
    moving = sorted(g for g, c in zip(log["gain"], v_cmd) if c > 0.01 and math.isfinite(g))
    if moving:
        ax_g.set_ylim(0.0, max(moving[int(0.99 * (len(moving) - 1))] * 1.3, 0.1))
    ax_g.set_ylabel("gain [-]", color="tab:blue", fontsize=8)
    ax_c.set_xlabel("time [s]")
    ax_c.set_title("curvature and shaping gain", fontsize=9)

    # Joint speeds against their limits.
    lib.state_bands(ax_qd, t, log["state"])
    for j in range(6):
        ax_qd.plot(t, log[f"qd_cmd{j + 1}_radps"], color=JOINT_COLOURS[j], lw=0.8,
                   label=f"J{j + 1}")
        if qd_max:
            for sign in (1, -1):
                ax_qd.axhline(sign * qd_max[j], color=JOINT_COLOURS[j], lw=0.6, ls=":")
    ax_qd.set_ylabel("joint speed [rad/s]")
    ax_qd.set_title("commanded joint speeds" + (" (dotted: limits)" if qd_max else ""),
                    fontsize=9)
    if qd_max:
        ax_qd.set_ylim(-1.3 * max(qd_max), 1.3 * max(qd_max))  # room for the legend
    ax_qd.legend(loc="upper center", fontsize=6, ncol=6)

    # Torques.
    lib.state_bands(ax_tau, t, log["state"])
    for j in range(6):
        ax_tau.plot(t, log[f"tau{j + 1}_nm"], color=JOINT_COLOURS[j], lw=0.8)
        if tau_max:
            for sign in (1, -1):
                ax_tau.axhline(sign * tau_max[j], color=JOINT_COLOURS[j], lw=0.6, ls=":")
    ax_tau.set_ylabel("torque [N·m]")
    ax_tau.set_xlabel("time [s]")
    ax_tau.set_title("measured joint torques" +
                     (" (dotted: limits)" if tau_max else " (no torque limits given)"),
                     fontsize=9)


def main():
    ap = argparse.ArgumentParser(prog="cr10-plot", description=__doc__.splitlines()[0])
    ap.add_argument("logs", nargs="+", metavar="LOG", help="run log(s) of cr10-teleop --log")
    ap.add_argument("--out", default="", help="PNG to write (default: the first LOG with .png)")
    ap.add_argument("--model", default=default_model(),
                    help="CR10 model YAML for the joint speed limits (qd_max_radps)")
    ap.add_argument("--tau-max-nm", default="",
                    help="six joint torque limits to draw [N·m], comma-separated (the CR10 "
                         "model publishes none)")
    try:
        args = ap.parse_args()
    except SystemExit as e:
        return 0 if e.code == 0 else 2
    tau_max = None
    if args.tau_max_nm:
        try:
            tau_max = [float(v) for v in args.tau_max_nm.split(",")]
        except ValueError:
            tau_max = []
        if len(tau_max) != 6:
            print("cr10-plot: --tau-max-nm needs six numbers", file=sys.stderr)
            return 2
    logs = []
    for path in args.logs:
        try:
            logs.append((path, lib.read_log(path, COLUMNS, REQUIRED)))
        except lib.LogError as e:
            print(f"cr10-plot: {e}", file=sys.stderr)
            return 2
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.gridspec import GridSpec
    except ImportError:
        print("cr10-plot: needs python3-matplotlib (apt-get install python3-matplotlib)",
              file=sys.stderr)
        return 1
    qd_max = lib.read_joint_speed_limits(args.model)
    out = args.out or os.path.splitext(args.logs[0])[0] + ".png"
    fig = plt.figure(figsize=(15, 6.2 * len(logs)))
    grid = GridSpec(2 * len(logs), 3, figure=fig, width_ratios=[1.0, 1.25, 1.25])
    for row, (path, log) in enumerate(logs):
        draw_log(fig, grid, row, path, log, qd_max, tau_max)
    fig.tight_layout()
    try:
        fig.savefig(out, dpi=80)
    except OSError as e:
        print(f"cr10-plot: cannot write {out}: {e}", file=sys.stderr)
        return 1
    plt.close(fig)
    print(f"cr10-plot: {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
