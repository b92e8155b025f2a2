#!/usr/bin/env python3
"""The glove programs installed (`cmake --install` into a scratch prefix) and the prefix
then moved: glove-sim and glove-calibrate find the calibration poses installed beside
them (share/dagc/hand/calibration_poses.json), not the source tree's -- the test marks
the installed file with a pose of its own, first, and both programs must know it; a
program copied where it has no poses says so (exit 1, one line, "give --poses") and
writes nothing.

Usage: install_e2e.py --build DIR --cmake CMAKE --truth CALIB.json --work DIR
"""
import json
import os
import shutil
import subprocess

from glove_programs import GloveSim, arguments, expect_error, nothing_written, verdict

MARK = "installed_mark"


def main():
    args = arguments(__doc__, "--build", "--cmake", "--truth")
    prefix = os.path.join(args.work, "prefix")
    moved = os.path.join(args.work, "moved")
    lonely = os.path.join(args.work, "lonely")
    for d in (prefix, moved, lonely):
        shutil.rmtree(d, ignore_errors=True)
    subprocess.run([args.cmake, "--install", args.build, "--prefix", prefix], check=True,
                   stdout=subprocess.DEVNULL)
    os.rename(prefix, moved)
    bin_dir = os.path.join(moved, "bin")
    poses = os.path.join(moved, "share", "dagc", "hand", "calibration_poses.json")
    checks = []
    for name in ("glove-sim", "glove-calibrate", "glove-view"):
        ok = os.access(os.path.join(bin_dir, name), os.X_OK)
        print(f"{'ok' if ok else 'FAIL'}: bin/{name} installed")
        checks.append(ok)
    ok = os.path.exists(poses)
    print(f"{'ok' if ok else 'FAIL'}: {poses} installed")
    checks.append(ok)
    if not ok:
        verdict(checks)
    with open(poses) as f:
        protocol = json.load(f)
    first = dict(protocol["poses"][0], name=MARK)
    protocol["poses"].insert(0, first)
    with open(poses, "w") as f:
        json.dump(protocol, f)

    link = os.path.join(args.work, "glove")
    out = os.path.join(args.work, "calib.json")
    if os.path.exists(out):
        os.remove(out)
    with GloveSim(bin_dir, link, args.truth, seed=2) as sim:
        sim.pose(MARK)  # SystemExit unless the moved file's pose is known
        print(f"ok: the moved glove-sim takes pose {MARK}")
        r = subprocess.run([os.path.join(bin_dir, "glove-calibrate"), "--port", link,
                            "--output", out, "--samples", "10"], capture_output=True,
                           text=True, input="", timeout=120)
        said = [line for line in r.stdout.splitlines() if line.startswith("POSE ")]
        ok = r.returncode == 1 and said[:1] == [f"POSE {MARK}: {first['instruction']}"]
        print(f"{'ok' if ok else 'FAIL'}: the moved glove-calibrate asks for {MARK} first "
              f"(exit {r.returncode}, {said[:1]}, {r.stderr.strip()})")
        checks.append(ok)

    os.makedirs(lonely)
    alone = os.path.join(lonely, "glove-calibrate")
    shutil.copy2(os.path.join(bin_dir, "glove-calibrate"), alone)
    checks.append(expect_error([alone, "--port", link, "--output", out], 1,
                               "glove-calibrate", "a glove-calibrate without its poses",
                               "give --poses POSES.json"))
    checks.append(nothing_written(out))
    verdict(checks)


if __name__ == "__main__":
    main()
