#!/usr/bin/env python3
"""End to end: glove-sim with a true calibration on a pseudo-terminal, glove-calibrate
against it, driven by a scripted wearer; then the recovered calibration against the truth.

The wearer reads glove-calibrate's "POSE <name>: ..." lines, tells glove-sim to take that
pose ("pose <name>"), waits for the simulator to acknowledge it, and presses Enter.

Checks, for every sensor the protocol constrains (glove-calibrate prints the parameters it
held; they must be exactly the ones below):
  * gain within 2 % of the truth,
  * offset within 1.5 counts of the truth,
  * for every flex sensor the joint angle within 3 degrees of the truth over its working
    range (the raw values of the angles in WORKING_RANGE_DEG, through the truth).
Not constrained by the protocol: the gains of the two wrist sensors (no pose bends the
wrist by a known angle, and a fingertip contact does not move with the wrist: both pads
turn with it), dip_coupling (the glove's, held), and for an 18-sensor glove the DIPs (no
sensors; their angles follow the PIPs).

Usage: calibrate_e2e.py --bin DIR --truth TRUTH.json [--sensors 18|22] [--work DIR]
                        [glove-sim fault options ...]
"""
import argparse
import json
import math
import os
import queue
import subprocess
import sys
import tempfile
import threading

SENSORS = ["thumb_roll", "thumb_mcp", "thumb_ip", "thumb_abduction",
           "index_mcp", "index_pip", "index_dip",
           "middle_mcp", "middle_pip", "middle_dip", "middle_index_abduction",
           "ring_mcp", "ring_pip", "ring_dip", "ring_middle_abduction",
           "pinky_mcp", "pinky_pip", "pinky_dip", "pinky_ring_abduction",
           "palm_arch", "wrist_pitch", "wrist_yaw"]
DIPS = {6, 9, 13, 17}
ABDUCTION = [3, 10, 14, 18]
BESIDE = [(1, 4), (4, 7), (7, 11), (11, 15)]
FLEX = [1, 2, 4, 5, 6, 7, 8, 9, 11, 12, 13, 15, 16, 17]
# Working range of the flex joints, degrees (the protocol's poses span it).
WORKING_RANGE_DEG = {1: (0, 60), 2: (0, 80)}
for f in (4, 7, 11, 15):
    WORKING_RANGE_DEG[f] = (0, 90)
for p in (5, 8, 12, 16):
    WORKING_RANGE_DEG[p] = (0, 100)
for d in (6, 9, 13, 17):
    WORKING_RANGE_DEG[d] = (0, 70)
GAIN_TOLERANCE = 0.02
OFFSET_TOLERANCE = 1.5
ANGLE_TOLERANCE_DEG = 3.0


def read_calibration(path):
    with open(path) as f:
        c = json.load(f)
    order = [k for k in range(22) if c["sensors"] == 22 or k not in DIPS]
    gain = [0.0] * 22
    offset = [0.0] * 22
    for i, k in enumerate(order):
        gain[k] = c["gain"][i]
        offset[k] = c["offset"][i]
    return {"sensors": c["sensors"], "gain": gain, "offset": offset,
            "cross": c.get("cross", [0.0] * 8), "dip_coupling": c.get("dip_coupling", 0.0)}


def expected_held(sensors):
    held = {"gain[20]", "gain[21]", "dip_coupling"}
    if sensors == 18:
        for k in DIPS:
            held |= {f"gain[{k}]", f"offset[{k}]"}
    return held


def lines_of(stream, q, tag):
    for line in iter(stream.readline, ""):
        q.put((tag, line.rstrip("\n")))
    q.put((tag, None))


def run(args, extra):
    work = args.work or tempfile.mkdtemp(prefix="glove-e2e-")
    os.makedirs(work, exist_ok=True)
    link = os.path.join(work, "glove")
    calib = os.path.join(work, "calib.json")
    record = os.path.join(work, "raw.log")
    if os.path.exists(calib):
        os.remove(calib)
    sim = subprocess.Popen(
        [os.path.join(args.bin, "glove-sim"), "--link", link, "--sensors", str(args.sensors),
         "--truth", args.truth, "--seed", str(args.seed)] + extra,
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        bufsize=1)
    events = queue.Queue()
    threading.Thread(target=lines_of, args=(sim.stdout, events, "sim"), daemon=True).start()
    threading.Thread(target=lines_of, args=(sim.stderr, events, "sim-err"), daemon=True).start()
    cal = None
    try:
        tag, line = events.get(timeout=60)
        print(f"[{tag}] {line}", flush=True)
        if tag != "sim" or line is None or not line.startswith("glove-sim:"):
            raise SystemExit("glove-sim did not start")
        cal = subprocess.Popen(
            [os.path.join(args.bin, "glove-calibrate"), "--port", link, "--output", calib,
             "--record", record],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            bufsize=1)
        threading.Thread(target=lines_of, args=(cal.stdout, events, "cal"), daemon=True).start()
        threading.Thread(target=lines_of, args=(cal.stderr, events, "cal-err"),
                         daemon=True).start()
        held = None
        open_streams = 2
        while open_streams > 0:
            tag, line = events.get(timeout=600)
            if line is None:
                if tag.startswith("cal"):
                    open_streams -= 1
                continue
            print(f"[{tag}] {line}", flush=True)
            if tag == "cal" and line.startswith("POSE "):
                name = line[5:].split(":", 1)[0]
                sim.stdin.write(f"pose {name}\n")
                sim.stdin.flush()
                while True:  # the simulator has the pose before Enter is pressed
                    t, l = events.get(timeout=60)
                    if l is not None:
                        print(f"[{t}] {l}", flush=True)
                    if t == "sim" and l == f"pose {name}":
                        break
                    if t == "sim-err" and l is not None:
                        raise SystemExit(f"glove-sim refused pose {name}")
                cal.stdin.write("\n")
                cal.stdin.flush()
            if tag == "cal" and line.startswith("held (not constrained by the protocol):"):
                held = set(line.split(":", 1)[1].split())
        rc = cal.wait(timeout=60)
        if rc != 0:
            raise SystemExit(f"glove-calibrate exited with {rc}")
    finally:
        if cal is not None and cal.poll() is None:
            cal.kill()
        if sim.poll() is None:
            try:
                sim.stdin.write("quit\n")
                sim.stdin.flush()
                sim.wait(timeout=10)
            except (BrokenPipeError, subprocess.TimeoutExpired):
                sim.kill()
    return check(read_calibration(args.truth), read_calibration(calib), held, args.sensors,
                 record)


def check(truth, got, held, sensors, record):
    failures = []
    if held != expected_held(sensors):
        failures.append(f"held parameters {sorted(held or [])}, expected "
                        f"{sorted(expected_held(sensors))}")
    with open(record) as f:
        logged = sum(1 for line in f if line and not line.startswith("#"))
    if logged < 1000:
        failures.append(f"the record log holds only {logged} samples")
    print(f"{'sensor':24s} {'gain err %':>10s} {'offset err':>10s} {'max angle err':>14s}")
    for k, name in enumerate(SENSORS):
        if sensors == 18 and k in DIPS:
            print(f"{name:24s} {'(no sensor: follows the PIP)':>36s}")
            continue
        gain_error = (got["gain"][k] - truth["gain"][k]) / truth["gain"][k]
        offset_error = got["offset"][k] - truth["offset"][k]
        gain_checked = f"gain[{k}]" not in (held or set())
        angle = ""
        if k in FLEX:
            lo, hi = WORKING_RANGE_DEG[k]
            worst = 0.0
            for i in range(51):
                a = math.radians(lo + (hi - lo) * i / 50)
                raw = truth["offset"][k] + a / truth["gain"][k]
                est = got["gain"][k] * (raw - got["offset"][k])
                worst = max(worst, abs(math.degrees(est - a)))
            angle = f"{worst:.2f} deg"
            if worst > ANGLE_TOLERANCE_DEG:
                failures.append(f"{name}: joint angle off by {worst:.2f} deg")
        print(f"{name:24s} {100 * gain_error:>9.2f}{'' if gain_checked else '*'} "
              f"{offset_error:>10.2f} {angle:>14s}")
        if gain_checked and abs(gain_error) > GAIN_TOLERANCE:
            failures.append(f"{name}: gain off by {100 * gain_error:.2f} %")
        if abs(offset_error) > OFFSET_TOLERANCE:
            failures.append(f"{name}: offset off by {offset_error:.2f} counts")
    print("(* gain not constrained by the protocol: held, not checked)")
    print("cross terms (truth, recovered):",
          ", ".join(f"{t:+.3f}/{g:+.3f}" for t, g in zip(truth["cross"], got["cross"])))
    for f in failures:
        print("FAIL:", f)
    print("PASS" if not failures else f"{len(failures)} failure(s)")
    return 0 if not failures else 1


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--bin", required=True)
    parser.add_argument("--truth", required=True)
    parser.add_argument("--sensors", type=int, default=22, choices=(18, 22))
    parser.add_argument("--seed", type=int, default=5)
    parser.add_argument("--work")
    args, extra = parser.parse_known_args()
    sys.exit(run(args, extra))


if __name__ == "__main__":
    main()
