#!/usr/bin/env python3
"""glove-sim, glove-calibrate and glove-view on bad command lines and bad files: a
one-line error naming the program (then the usage), exit status 2 for a usage error, 1
for a file that cannot be read, and nothing written; a number is read as `--set` reads
it (dag/number.h: a finite decimal -- no hex, nan, inf or spaces); glove-calibrate whose
input ends before the last pose writes nothing either; with the glove unplugged from
the unit now and then, glove-calibrate says "glove not plugged in", waits, and collects
its pose's samples when the glove is back.

Usage: usage_e2e.py --bin DIR --truth CALIB.json --work DIR
"""
import json
import os
import re
import subprocess

from glove_programs import GloveSim, arguments, expect_error, nothing_written, verdict


def not_decimal(good):
    """Texts that strtod reads as numbers and dag::ReadNumber refuses: the whole number
    `good`, which the option takes, in hexadecimal and with spaces, and the non-finite."""
    return [hex(good), f" {good}", f"{good} ", "nan", "inf", "-inf", "1e999"]


def main():
    args = arguments(__doc__, "--bin", "--truth")
    sim = os.path.join(args.bin, "glove-sim")
    cal = os.path.join(args.bin, "glove-calibrate")
    view = os.path.join(args.bin, "glove-view")
    link = os.path.join(args.work, "glove")
    out = os.path.join(args.work, "calib.json")
    bad_poses = os.path.join(args.work, "poses.json")
    with open(bad_poses, "w") as f:
        json.dump({"poses": [{"name": "flat", "instruction": "x", "tolerance_deg": 2,
                              "angles_deg": {"index_mpc": 0}}]}, f)
    if os.path.exists(out):
        os.remove(out)
    checks = [
        expect_error([sim], 2, "glove-sim", "no --link", "--link"),
        expect_error([sim, "--link", link, "--sensors", "20"], 2, "glove-sim",
                     "--sensors 20", "--sensors"),
        expect_error([sim, "--link", link, "--rate", "0"], 2, "glove-sim", "--rate 0",
                     "--rate"),
        expect_error([sim, "--link", link, "--drop-bytes", "2"], 2, "glove-sim",
                     "--drop-bytes 2", "--drop-bytes"),
        expect_error([sim, "--link", link, "--extra-bytes", "5"], 2, "glove-sim",
                     "--extra-bytes 5", "--extra-bytes"),
        expect_error([sim, "--link", link, "--truth", os.path.join(args.work, "none.json")],
                     1, "glove-sim", "a --truth that does not exist", "none.json"),
        expect_error([cal, "--output", out], 2, "glove-calibrate", "no --port", "--port"),
        expect_error([cal, "--port", link], 2, "glove-calibrate", "no --output",
                     "--output"),
        expect_error([cal, "--port", link, "--output", out, "--samples", "3"], 2,
                     "glove-calibrate", "--samples 3", "--samples"),
        expect_error([cal, "--port", link, "--output", out, "--poses", bad_poses], 1,
                     "glove-calibrate", "a poses file with an unknown joint", "index_mpc"),
    ]
    # Numbers: each option that takes one refuses what is not a finite decimal, on an
    # otherwise good command line (the program would run if it took the value).
    numbers = [
        (sim, "glove-sim", ["--link", link, "--truth", args.truth],
         {"--rate": 20, "--seed": 20, "--drop-bytes": 0, "--garbage": 1}),
        (cal, "glove-calibrate", ["--port", link, "--output", out],
         {"--samples": 20, "--settle": 1}),
        (view, "glove-view", ["--port", link, "--calibration", args.truth,
                              "--snapshot", os.path.join(args.work, "view.png")],
         {"--samples": 20}),
    ]
    for program, name, good, options in numbers:
        for option, value in options.items():
            for text in not_decimal(value):
                checks.append(expect_error([program] + good + [option, text], 2, name,
                                           f"{option} {text!r}", option))
    for option in ("--unplug", "--disconnect"):
        for text in ("0x4:1", "4: 1", "inf:1", "4:nan"):
            checks.append(expect_error([sim, "--link", link, option, text], 2, "glove-sim",
                                       f"{option} {text!r}", f"not '{text}'"))
    for program, name in ((cal, "glove-calibrate"), (view, "glove-view")):
        checks.append(expect_error([program, "--port", link, "--baud", " 9600"], 2, name,
                                   "--baud ' 9600'", "--baud"))
    # A --port that is no serial port, or none: one line at once (an ordinary file or
    # /dev/null aborted with an uncaught exception, exit 134; a missing one meant 30 s of
    # silence, then "Bad file descriptor").
    plain = os.path.join(args.work, "plain_file")
    with open(plain, "w") as f:
        f.write("not a port\n")
    for program, name, rest in ((cal, "glove-calibrate", ["-o", out]),
                                (view, "glove-view", ["--calibration", args.truth,
                                                      "--snapshot",
                                                      os.path.join(args.work, "v.png")])):
        for port, says in ((plain, "a regular file, not a serial port"),
                           ("/dev/null", "not a serial port"),
                           (os.path.join(args.work, "no_port"), "no such file")):
            checks.append(expect_error([program, "--port", port] + rest, 1, name,
                                       f"--port {port}", f"--port {port}: {says}",
                                       timeout=10))
    # Outputs are checked before the protocol starts.
    checks.append(expect_error([cal, "--port", plain, "--output", "/nonexistent/c.json"], 1,
                               "glove-calibrate", "--output in a missing directory",
                               "cannot write /nonexistent/c.json: no directory", timeout=10))
    checks.append(expect_error([view, "--port", plain, "--calibration", args.truth,
                                "--snapshot", os.path.join(args.work, "v.xyz")], 2,
                               "glove-view", "--snapshot v.xyz", "no image format",
                               timeout=10))
    checks.append(expect_error([cal, "--port"], 2, "glove-calibrate", "--port without a value",
                               "--port needs a value (glove-calibrate --help"))
    # --help describes every option, on standard output; --version is one line.
    for program, name in ((sim, "glove-sim"), (cal, "glove-calibrate"), (view, "glove-view")):
        r = subprocess.run([program, "--help"], capture_output=True, text=True)
        options = [l for l in r.stdout.splitlines() if l.startswith("  -")]
        described = all(len(l.split(None, 2 if " " in l.strip().split(", ")[-1] else 1)) > 2
                        or l.strip() for l in options)
        undescribed = [l for l in options if len(l) <= 28 or not l[28:].strip()]
        ok = r.returncode == 0 and r.stdout.startswith(f"usage: {name} ") and options and \
            described and not undescribed and r.stderr == ""
        print(f"{'ok' if ok else 'FAIL'}: {name} --help: {len(options)} options, "
              f"undescribed: {undescribed}", flush=True)
        checks.append(ok)
        r = subprocess.run([program, "--version"], capture_output=True, text=True)
        ok = r.returncode == 0 and re.fullmatch(rf"{name} \d+\.\d+\.\d+\n", r.stdout)
        print(f"{'ok' if ok else 'FAIL'}: {name} --version: {r.stdout!r}", flush=True)
        checks.append(bool(ok))
    # The input ends before the last pose: nothing written.
    with GloveSim(args.bin, link, args.truth, seed=1):
        checks.append(expect_error([cal, "--port", link, "--output", out, "--samples", "10"],
                                   1, "glove-calibrate", "the input ends after two poses",
                                   "nothing written", stdin="\n\n"))
        # A solve that fails (an initial gain of 1e308: Ceres FAILURE, RMS -nan) writes
        # nothing and exits 1; it used to write the calibration and exit 0.
        huge = os.path.join(args.work, "huge_gain.json")
        with open(args.truth) as f:
            calib = json.load(f)
        calib["gain"] = [1e308] * len(calib["gain"])
        with open(huge, "w") as f:
            json.dump(calib, f)
        checks.append(expect_error([cal, "--port", link, "-o", out, "--samples", "10",
                                    "--settle", "0", "--initial", huge], 1,
                                   "glove-calibrate", "a solve that fails",
                                   "the solve failed (not finite)", stdin="\n" * 100))
    checks.append(nothing_written(out))
    # Unplugged for 0.25 s of every 0.5 (the unit's clock at 20x): the first pose's 100
    # samples span several unplugs; then the input ends.
    with GloveSim(args.bin, link, args.truth, seed=2,
                  extra=["--unplug", "0.5:0.25", "--speed", "20"]):
        r = subprocess.run([cal, "--port", link, "--output", out, "--samples", "100",
                            "--settle", "0"], capture_output=True, text=True,
                           timeout=120, input="\n")
    said = r.stderr.count("glove-calibrate: glove not plugged in")
    back = r.stderr.count("glove-calibrate: glove plugged in again")
    ok = (r.returncode == 1 and re.search(r"^  \S+: 100 samples$", r.stdout, re.M)
          and said >= 2 and back >= 2 and "restarting" not in r.stderr
          and "reconnect" not in r.stderr)
    print(f"{'ok' if ok else 'FAIL'}: glove-calibrate through an unplugged glove: "
          f"'glove not plugged in' {said}x, 'plugged in again' {back}x, a pose of 100 "
          f"samples, exit {r.returncode}")
    if not ok:
        print(r.stdout + r.stderr)
    checks.append(bool(ok))
    checks.append(nothing_written(out))
    verdict(checks)


if __name__ == "__main__":
    main()
