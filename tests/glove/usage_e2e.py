#!/usr/bin/env python3
"""glove-sim and glove-calibrate on bad command lines and bad files: a one-line error
naming the program (then the usage), exit status 2 for a usage error, 1 for a file that
cannot be read, and nothing written; glove-calibrate whose input ends before the last
pose writes nothing either.

Usage: usage_e2e.py --bin DIR --truth CALIB.json --work DIR
"""
import argparse
import json
import os
import subprocess
import sys
import time


def run(cmd, expect, program, what, stdin=None, timeout=120):
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, input=stdin)
    first = (r.stderr.strip().splitlines() or [""])[0]
    ok = r.returncode == expect and first.startswith(program + ": ")
    print(f"{'ok' if ok else 'FAIL'}: {what}: exit {r.returncode} (want {expect}): {first}")
    return ok


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--truth", required=True)
    ap.add_argument("--work", required=True)
    args = ap.parse_args()
    os.makedirs(args.work, exist_ok=True)
    sim = os.path.join(args.bin, "glove-sim")
    cal = os.path.join(args.bin, "glove-calibrate")
    link = os.path.join(args.work, "glove")
    out = os.path.join(args.work, "calib.json")
    bad_poses = os.path.join(args.work, "poses.json")
    with open(bad_poses, "w") as f:
        json.dump({"poses": [{"name": "flat", "instruction": "x", "tolerance_deg": 2,
                              "angles_deg": {"index_mpc": 0}}]}, f)
    if os.path.exists(out):
        os.remove(out)
    checks = [
        run([sim], 2, "glove-sim", "no --link"),
        run([sim, "--link", link, "--sensors", "20"], 2, "glove-sim", "--sensors 20"),
        run([sim, "--link", link, "--rate", "0"], 2, "glove-sim", "--rate 0"),
        run([sim, "--link", link, "--drop-bytes", "2"], 2, "glove-sim", "--drop-bytes 2"),
        run([sim, "--link", link, "--truth", os.path.join(args.work, "none.json")], 1,
            "glove-sim", "a --truth that does not exist"),
        run([cal, "--output", out], 2, "glove-calibrate", "no --port"),
        run([cal, "--port", link], 2, "glove-calibrate", "no --output"),
        run([cal, "--port", link, "--output", out, "--samples", "3"], 2, "glove-calibrate",
            "--samples 3"),
        run([cal, "--port", link, "--output", out, "--poses", bad_poses], 1,
            "glove-calibrate", "a poses file with an unknown joint"),
    ]
    # The input ends before the last pose: nothing written.
    p = subprocess.Popen([sim, "--link", link, "--truth", args.truth, "--seed", "1"],
                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        ready = p.stdout.readline()
        if not ready.startswith("glove-sim:"):
            raise SystemExit(f"glove-sim did not start: {ready!r}")
        checks.append(run([cal, "--port", link, "--output", out, "--samples", "10"], 1,
                          "glove-calibrate", "the input ends after two poses",
                          stdin="\n\n"))
    finally:
        p.stdin.write("quit\n")
        p.stdin.close()
        p.wait(timeout=30)
    written = os.path.exists(out)
    print(f"{'FAIL' if written else 'ok'}: nothing written to {out}")
    checks.append(not written)
    failures = checks.count(False)
    print("PASS" if not failures else f"{failures} failure(s)")
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
