#!/usr/bin/env python3
"""Writes xbox_ellipse.evemu: a synthetic evemu-record file of an Xbox-style gamepad.

The operator presses the right bumper (deadman), moves the left stick out to the right, draws
two laps of a harmonic ellipse (x = 0.8 cos(wt), y = 0.5 sin(wt), 2 s per lap, which follows the
two-thirds power law exactly), returns the stick to the centre and releases the bumper.

Device description as the xpad driver reports an Xbox One S pad over USB: sticks -32768..32767
with fuzz 16 and flat 128, triggers 0..1023, hat -1..1. Events come in 8 ms frames with
+-0.2 ms jitter, Gaussian stick noise (sigma 40 counts), the kernel's fuzz filter applied, and
only changed values emitted (as evdev does). Seeded: the output is the same on every run.

Usage: python3 make_xbox_ellipse.py > xbox_ellipse.evemu
"""
import math
import random

EV_SYN, EV_KEY, EV_ABS, EV_FF = 0x00, 0x01, 0x03, 0x15
SYN_REPORT = 0x00
ABS_X, ABS_Y, ABS_Z, ABS_RX, ABS_RY, ABS_RZ, ABS_HAT0X, ABS_HAT0Y = 0, 1, 2, 3, 4, 5, 0x10, 0x11
BTN = {"BTN_SOUTH": 0x130, "BTN_EAST": 0x131, "BTN_NORTH": 0x133, "BTN_WEST": 0x134,
       "BTN_TL": 0x136, "BTN_TR": 0x137, "BTN_SELECT": 0x13a, "BTN_START": 0x13b,
       "BTN_MODE": 0x13c, "BTN_THUMBL": 0x13d, "BTN_THUMBR": 0x13e}
ABS_NAMES = {ABS_X: "ABS_X", ABS_Y: "ABS_Y", ABS_Z: "ABS_Z", ABS_RX: "ABS_RX", ABS_RY: "ABS_RY",
             ABS_RZ: "ABS_RZ", ABS_HAT0X: "ABS_HAT0X", ABS_HAT0Y: "ABS_HAT0Y"}
# code: (min, max, fuzz, flat, resolution)
ABSINFO = {ABS_X: (-32768, 32767, 16, 128, 0), ABS_Y: (-32768, 32767, 16, 128, 0),
           ABS_Z: (0, 1023, 0, 0, 0), ABS_RX: (-32768, 32767, 16, 128, 0),
           ABS_RY: (-32768, 32767, 16, 128, 0), ABS_RZ: (0, 1023, 0, 0, 0),
           ABS_HAT0X: (-1, 1, 0, 0, 0), ABS_HAT0Y: (-1, 1, 0, 0, 0)}
FF_CODES = [0x50, 0x51, 0x58, 0x59, 0x5a, 0x60]  # rumble, periodic, square, triangle, sine, gain


def mask_lines(type_code, codes, nbytes):
    mask = [0] * max(8, ((nbytes + 7) // 8) * 8)
    for c in codes:
        mask[c // 8] |= 1 << (c % 8)
    out = []
    for i in range(0, nbytes, 8):
        out.append("B: %02x " % type_code + " ".join("%02x" % b for b in mask[i:i + 8]))
    return out


def defuzz(value, old, fuzz):
    # The kernel's absolute-axis hysteresis (applied before events reach evdev clients).
    if fuzz:
        if old - fuzz // 2 < value < old + fuzz // 2:
            return old
        if old - fuzz < value < old + fuzz:
            return (old * 3 + value) // 4
        if old - fuzz * 2 < value < old + fuzz * 2:
            return (old + value) // 2
    return value


def main():
    rng = random.Random(20240611)
    lines = [
        "# EVEMU 1.3",
        "# Synthetic recording written by make_xbox_ellipse.py (see README.md in this folder)",
        '# Input device name: "Microsoft X-Box One S pad"',
        "# Input device ID: bus 0x03 vendor 0x45e product 0x2ea version 0x301",
        "# Supported events:",
        "#   Event type 0 (EV_SYN)",
        "#   Event type 1 (EV_KEY)",
    ]
    for name, code in BTN.items():
        lines.append("#     Event code %d (%s)" % (code, name))
    lines.append("#   Event type 3 (EV_ABS)")
    for code, (mn, mx, fz, fl, res) in ABSINFO.items():
        lines.append("#     Event code %d (%s)" % (code, ABS_NAMES[code]))
        lines.append("#       Min %6d  Max %6d  Fuzz %3d  Flat %4d  Resolution %d"
                     % (mn, mx, fz, fl, res))
    lines.append("#   Event type 21 (EV_FF)")
    lines += [
        "N: Microsoft X-Box One S pad",
        "I: 0003 045e 02ea 0301",
        "P: 00 00 00 00 00 00 00 00",
        "B: 00 0b 00 00 00 00 00 00 00",
    ]
    lines += mask_lines(0x01, BTN.values(), 96)
    lines += mask_lines(0x02, [], 8)
    lines += mask_lines(0x03, ABSINFO.keys(), 8)
    lines += mask_lines(0x04, [], 8)
    lines += mask_lines(0x05, [], 8)
    lines += mask_lines(0x11, [], 8)
    lines += mask_lines(0x12, [], 8)
    lines += mask_lines(0x14, [], 8)
    lines += mask_lines(0x15, FF_CODES, 16)
    lines += mask_lines(0x17, [], 8)
    for code, (mn, mx, fz, fl, res) in ABSINFO.items():
        lines.append("A: %02x %d %d %d %d %d" % (code, mn, mx, fz, fl, res))
    lines += ["################################",
              "#      Waiting for events      #",
              "################################"]

    state = {ABS_X: 0, ABS_Y: 0}
    last_ms = [0]

    def emit(t_us, etype, code, value, name):
        lines.append("E: %d.%06d %04x %04x %04d\t# %s / %-20s %d"
                     % (t_us // 1000000, t_us % 1000000, etype, code, value,
                        "EV_KEY" if etype == EV_KEY else "EV_ABS", name, value))

    def syn(t_us):
        ms = t_us // 1000
        lines.append("E: %d.%06d %04x %04x %04d\t# ------------ SYN_REPORT (0) ---------- %+dms"
                     % (t_us // 1000000, t_us % 1000000, EV_SYN, SYN_REPORT, 0, ms - last_ms[0]))
        last_ms[0] = ms

    def stick_target(t):
        a, b, lap = 0.8, 0.5, 2.0
        if t < 0.40:
            return 0.0, 0.0
        if t < 0.70:  # ease out to the start of the ellipse
            s = (t - 0.40) / 0.30
            s = s * s * (3 - 2 * s)
            return a * s, 0.0
        if t < 4.70:  # two laps, counter-clockwise
            w = 2 * math.pi / lap
            return a * math.cos(w * (t - 0.70)), b * math.sin(w * (t - 0.70))
        if t < 4.90:  # ease back to the centre
            s = (t - 4.70) / 0.20
            s = s * s * (3 - 2 * s)
            return a * (1 - s), 0.0
        return 0.0, 0.0

    t_us = 1  # evemu-record starts the clock at the first event (+1 us)
    emit(t_us, EV_KEY, BTN["BTN_TR"], 1, "BTN_TR")
    syn(t_us)
    frame = 0
    released = False
    while True:
        frame += 1
        t_us = 1 + 250000 + frame * 8000 + int(rng.uniform(-200, 200))
        t = t_us / 1e6
        if t > 5.30:
            break
        x, y = stick_target(t)
        moving = 0.40 <= t < 4.90
        changed = False
        for code, v in ((ABS_X, x), (ABS_Y, -y)):  # evdev: ABS_Y grows downward
            noise = rng.gauss(0.0, 40.0) if moving else rng.gauss(0.0, 6.0)
            raw = int(round(v * 32767 + noise))
            raw = max(-32768, min(32767, raw))
            raw = defuzz(raw, state[code], ABSINFO[code][2])
            if raw != state[code]:
                state[code] = raw
                emit(t_us, EV_ABS, code, raw, ABS_NAMES[code])
                changed = True
        if not released and t >= 5.10:
            emit(t_us, EV_KEY, BTN["BTN_TR"], 0, "BTN_TR")
            released = True
            changed = True
        if changed:
            syn(t_us)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
