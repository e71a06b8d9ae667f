#!/usr/bin/python3
"""Mode path: lag bound against beta (docs/evaluation.md, "Mode path: lag against beta").

Runs `cr10-study --operator scripted` (the ten patterns, 3 repetitions) once per lag bound and
path smoothing, each on a copy of the configuration with path.lag_max_m, path.lag_max_s
(= lag_max_m / 0.16 m/s, the study's speed) and path.smoothing_s set, then writes
  OUT/sweep.csv   one row per lag, smoothing and pattern (path and humanized beta, fidelity,
                  completion time against direct)
  OUT/sweep.md    the table of docs/evaluation.md
  OUT/sweep.png   beta against the lag bound: the mean of the ten patterns and Ellipse 1, per
                  smoothing, with humanized's as reference lines
The goals it counts are those of docs/evaluation.md: a pattern is "within" when its path beta is
at most 0.02 farther from -1/3 than humanized's; a fidelity miss is a mean above
max(2 mm, direct + 1 mm) or a max above max(6 mm, direct + 3 mm).

Usage: path_lag_sweep.py [--study build/bin/cr10-study] [--config config/cr10_teleop.yaml]
                         [--out build/lag-sweep] [--lags 0.05,0.075,...] [--smoothing 0,0.08]
Needs python3-matplotlib (Debian). Exit codes: 0 done, 1 a study run failed, 2 bad arguments.
"""
import argparse
import csv
import os
import re
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

STUDY_SPEED_MPS = 0.16


def set_key(text, key, value):
    """Replaces `  key: ...` in the path table (two-space indent) of a configuration text."""
    out, n = re.subn(r"(?m)^(  %s:\s*)[^\s#]+" % re.escape(key), r"\g<1>%s" % value, text)
    if n != 1:
        raise ValueError("path.%s: expected once in the configuration, found %d" % (key, n))
    return out


def run_study(study, config_text, config_dir, out_dir):
    os.makedirs(out_dir, exist_ok=True)
    cfg = os.path.join(out_dir, "config.yaml")
    # model_file is relative to the configuration: point it at the original's folder.
    text = re.sub(r"(?m)^model_file:\s*(\S+)",
                  lambda m: "model_file: " + os.path.join(config_dir, m.group(1)), config_text)
    with open(cfg, "w") as f:
        f.write(text)
    r = subprocess.run([study, "--operator", "scripted", "--config", cfg, "--out-dir", out_dir,
                        "--no-plots"], capture_output=True, text=True)
    if r.returncode != 0:
        sys.stderr.write(r.stderr)
        raise RuntimeError("%s failed in %s (exit %d)" % (study, out_dir, r.returncode))
    with open(os.path.join(out_dir, "study.csv")) as f:
        return {(row["pattern"], row["mode"]): row for row in csv.DictReader(f)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--study", default="build/bin/cr10-study")
    ap.add_argument("--config", default="config/cr10_teleop.yaml")
    ap.add_argument("--out", default="build/lag-sweep")
    ap.add_argument("--lags", default="0.05,0.06,0.075,0.1,0.125,0.15,0.2")
    ap.add_argument("--smoothing", default="0,0.08")
    a = ap.parse_args()
    try:
        lags = [float(x) for x in a.lags.split(",")]
        smoothings = [float(x) for x in a.smoothing.split(",")]
        with open(a.config) as f:
            base = f.read()
    except (ValueError, OSError) as e:
        sys.stderr.write("path_lag_sweep: %s\n" % e)
        return 2
    config_dir = os.path.dirname(os.path.abspath(a.config))
    rows = []
    table = ["| smoothing_s | lag_max_m / lag_max_s | Ellipse 1 | Infinity 1 | Sinusoidal 1 | "
             "Ellipse 3 | mean of 10 | ≤ 0.02 farther from −1/3 than humanized | "
             "fidelity bound missed | max ΔT [s] |", "|---|---|---|---|---|---|---|---|---|---|"]
    for sm in smoothings:
        for lag in lags:
            lag_s = round(lag / STUDY_SPEED_MPS, 3)
            try:
                text = set_key(base, "lag_max_m", lag)
                text = set_key(text, "lag_max_s", lag_s)
                text = set_key(text, "smoothing_s", sm)
                st = run_study(a.study, text, config_dir,
                               os.path.join(a.out, "s%g-lag%g" % (sm, lag)))
            except (ValueError, RuntimeError, OSError) as e:
                sys.stderr.write("path_lag_sweep: %s\n" % e)
                return 1
            patterns = []
            for (p, _m) in st:
                if p not in patterns:
                    patterns.append(p)
            within, misses, dt_max, betas = 0, [], 0.0, {}
            for p in patterns:
                b = float(st[(p, "path")]["beta_mean"])
                h = float(st[(p, "humanized")]["beta_mean"])
                fm = float(st[(p, "path")]["fidelity_mean_m"])
                fx = float(st[(p, "path")]["fidelity_max_m"])
                dm = float(st[(p, "direct")]["fidelity_mean_m"])
                dx = float(st[(p, "direct")]["fidelity_max_m"])
                dt = (float(st[(p, "path")]["completion_s_mean"]) -
                      float(st[(p, "direct")]["completion_s_mean"]))
                ok = abs(b + 1.0 / 3.0) <= abs(h + 1.0 / 3.0) + 0.02
                within += ok
                if fm > max(0.002, dm + 0.001) or fx > max(0.006, dx + 0.003):
                    misses.append(p)
                dt_max = max(dt_max, abs(dt))
                betas[p] = b
                rows.append({"smoothing_s": sm, "lag_max_m": lag, "lag_max_s": lag_s,
                             "pattern": p, "beta_path": b, "beta_humanized": h,
                             "within": int(ok), "fidelity_mean_m": fm, "fidelity_max_m": fx,
                             "direct_fidelity_mean_m": dm, "direct_fidelity_max_m": dx,
                             "completion_minus_direct_s": dt})
            mean = sum(betas.values()) / len(betas)
            table.append("| %g | %.0f mm / %g s | %.3f | %.3f | %.3f | %.3f | %.3f | %d/%d | %s | "
                         "%.2f |" % (sm, lag * 1e3, lag_s, betas["Ellipse 1"], betas["Infinity 1"],
                                     betas["Sinusoidal 1"], betas["Ellipse 3"], mean, within,
                                     len(patterns), ", ".join(misses) or "none", dt_max))
            print(table[-1], flush=True)
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, "sweep.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    with open(os.path.join(a.out, "sweep.md"), "w") as f:
        f.write("\n".join(table) + "\n")

    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    hum = {}
    for r in rows:
        hum.setdefault(r["pattern"], r["beta_humanized"])
    hum_mean = sum(hum.values()) / len(hum)
    for sm, style in zip(smoothings, ["--", "-", ":", "-."]):
        sel = [r for r in rows if r["smoothing_s"] == sm]
        xs = sorted({r["lag_max_m"] for r in sel})
        mean = [sum(r["beta_path"] for r in sel if r["lag_max_m"] == x) /
                sum(1 for r in sel if r["lag_max_m"] == x) for x in xs]
        e1 = [next(r["beta_path"] for r in sel if r["lag_max_m"] == x and
                   r["pattern"] == "Ellipse 1") for x in xs]
        label = "smoothing %g s" % sm if sm > 0 else "no smoothing"
        ax.plot([x * 1e3 for x in xs], mean, style, color="C0", marker="o",
                label="path, mean of 10, " + label)
        ax.plot([x * 1e3 for x in xs], e1, style, color="C1", marker="s",
                label="path, Ellipse 1, " + label)
    ax.axhline(hum_mean, color="C0", lw=0.8, alpha=0.6, label="humanized, mean of 10")
    ax.axhline(hum["Ellipse 1"], color="C1", lw=0.8, alpha=0.6, label="humanized, Ellipse 1")
    ax.axhspan(-1.0 / 3.0 - 0.02, -1.0 / 3.0 + 0.02, color="0.85", label="-1/3 ± 0.02")
    ax.set_xlabel("lag bound lag_max_m [mm] (lag_max_s = lag_max_m / 0.16 m/s)")
    ax.set_ylabel("beta of the executed path")
    ax.set_title("Mode path: lag bound against beta (scripted study, 3 repetitions)")
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(a.out, "sweep.png"), dpi=110)
    return 0


if __name__ == "__main__":
    sys.exit(main())
