#!/usr/bin/env python3
"""glove-view against glove-sim on a pseudo-terminal: --snapshot draws the samples as they
come, writes the picture and reports the time per sample; with --adjust (the trackbars
set from the command line) it draws and --save writes the adjusted calibration, and
writes nothing to the loaded one; usage errors are one line and exit status 2, also for
a window without a display.

Usage: view_e2e.py --bin DIR --calibration CALIB.json --work DIR
"""
import json
import os
import subprocess

from glove_programs import GloveSim, arguments, expect_error, verdict


def main():
    args = arguments(__doc__, "--bin", "--calibration")
    link = os.path.join(args.work, "glove")
    out = os.path.join(args.work, "fist.png")
    if os.path.exists(out):
        os.remove(out)
    view = os.path.join(args.bin, "glove-view")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    checks = [
        expect_error([view, "--calibration", args.calibration], 2, "glove-view",
                     "no --port", "--port", env=env),
        expect_error([view, "--port", link, "--calibration", args.calibration,
                      "--samples", "0"], 2, "glove-view", "--samples 0", "--samples",
                     env=env),
        expect_error([view, "--port", link, "--calibration", args.calibration,
                      "--snapshot", out, "--adjust", "indx_pip:120:0"], 2, "glove-view",
                     "--adjust of a misspelt sensor", "did you mean 'index_pip'?", env=env),
        expect_error([view, "--port", link, "--calibration", args.calibration,
                      "--snapshot", out, "--adjust", "index_pip:120:0x5"], 2,
                     "glove-view", "--adjust with a hexadecimal offset", "the offset",
                     env=env),
    ]
    adjusted = os.path.join(args.work, "adjusted.json")
    adjusted_png = os.path.join(args.work, "fist_adjusted.png")
    for f in (adjusted, adjusted_png):
        if os.path.exists(f):
            os.remove(f)
    with open(args.calibration, "rb") as f:
        loaded_bytes = f.read()
    with GloveSim(args.bin, link, args.calibration, seed=3) as sim:
        sim.pose("fist")
        checks.append(expect_error([view, "--port", link, "--calibration",
                                    args.calibration], 2, "glove-view",
                                   "a window without a display", "DISPLAY", env=env))
        r = subprocess.run([view, "--port", link, "--calibration", args.calibration,
                            "--snapshot", out, "--samples", "50"],
                           capture_output=True, text=True, timeout=120, env=env)
        print(r.stdout + r.stderr)
        # The bars set from the command line: index_pip at 120 % of its gain and 5
        # counts down, then sensor 7 (middle_mcp) at 80 % and 10 up.
        a = subprocess.run([view, "--port", link, "--calibration", args.calibration,
                            "--snapshot", adjusted_png, "--samples", "20",
                            "--adjust", "index_pip:120:-5", "--adjust", "7:80:+10",
                            "--save", adjusted], capture_output=True, text=True,
                           timeout=120, env=env)
        print(a.stdout + a.stderr)
    # The glove unplugged from the unit for 0.5 s of every 2 (the unit's clock at 20x):
    # glove-view says so, waits, and draws on when it is back.
    unplug_png = os.path.join(args.work, "unplugged.png")
    with GloveSim(args.bin, link, args.calibration, seed=4,
                  extra=["--unplug", "2:0.5", "--speed", "20"]):
        u = subprocess.run([view, "--port", link, "--calibration", args.calibration,
                            "--snapshot", unplug_png, "--samples", "400"],
                           capture_output=True, text=True, timeout=120, env=env)
        print(u.stdout + u.stderr)
    png = b""
    if os.path.exists(out):
        with open(out, "rb") as f:
            png = f.read()
    with open(args.calibration) as f:
        loaded = json.load(f)
    got = {}
    if os.path.exists(adjusted):
        with open(adjusted) as f:
            got = json.load(f)
    want_gain = list(loaded["gain"])
    want_offset = list(loaded["offset"])
    want_gain[5] *= 1.2
    want_offset[5] -= 5
    want_gain[7] *= 0.8
    want_offset[7] += 10
    def close(a, b):
        return len(a) == len(b) and all(abs(x - y) <= 1e-9 * max(1, abs(y))
                                        for x, y in zip(a, b))
    with open(args.calibration, "rb") as f:
        untouched = f.read() == loaded_bytes
    for ok, what in [
        (r.returncode == 0, f"glove-view --snapshot exits 0 (got {r.returncode})"),
        (png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10000,
         f"{out} is a picture ({len(png)} bytes)"),
        ("50 samples in" in r.stdout, "every sample drawn (50)"),
        ("per sample" in r.stdout and "evaluate" in r.stdout and "draw" in r.stdout,
         "the time per sample is reported (evaluate, draw, both)"),
        (a.returncode == 0 and os.path.exists(adjusted_png),
         f"glove-view --adjust ... --snapshot exits 0 (got {a.returncode}), draws"),
        (close(got.get("gain", []), want_gain) and close(got.get("offset", []), want_offset),
         "--save writes the loaded calibration with index_pip's gain x1.2 and offset -5, "
         "middle_mcp's x0.8 and +10, and no other change"),
        (got.get("cross") == loaded.get("cross"), "the cross terms as loaded"),
        (untouched, "the --calibration file is untouched"),
        (u.returncode == 0 and "400 samples in" in u.stdout,
         f"glove-view with the glove unplugged now and then draws 400 samples "
         f"(exit {u.returncode})"),
        ("glove-view: glove not plugged in" in u.stderr
         and "glove-view: glove plugged in again" in u.stderr
         and "restarting" not in u.stderr and "reconnect" not in u.stderr,
         "glove-view says 'glove not plugged in' and goes on when it is back, "
         "without restarting or reconnecting"),
        ("adjusted middle_mcp  gain 80 %" in a.stdout,
         "the caption of the sensor the bars show last (middle_mcp) is printed"),
    ]:
        print(f"{'ok' if ok else 'FAIL'}: {what}")
        checks.append(ok)
    verdict(checks)


if __name__ == "__main__":
    main()
