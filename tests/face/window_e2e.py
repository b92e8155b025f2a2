#!/usr/bin/env python3
"""face-tracker's window on a virtual X display (Xvfb), driven with xdotool as a user
would: the window shows the frames with the overlay (the status in its corner, the
mesh while tracking), space holds the frame (two dumps a second apart are the same
picture) and resumes, and Esc stops the run early with exit status 0, the JSON lines
of every frame shown (0, 1, ... in order, fewer than the clip's) and the plot written.

Needs Xvfb, xdotool and xwd (Debian's xvfb, xdotool, x11-apps; tools/setup installs them).

Usage: window_e2e.py --bin DIR --work DIR
"""
import argparse
import json
import os
import subprocess
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from e2e import Checks, Display, missing_tools  # noqa: E402

FRAMES = 600  # many seconds of tracking: the keys come long before its end


def corner(rows):
    """(x, y) of the frame's top left corner in a window dump: where the overlay's
    black status box (230x26 at the frame's corner) starts. OpenCV's window may put a
    toolbar above the frame and margins beside it. None when there is no such box."""
    for y, row in enumerate(rows):
        run = 0
        for x, (r, g, b) in enumerate(row):
            run = run + 1 if max(r, g, b) < 12 else 0
            if run == 200:
                return x - 199, y
    return None


def status_colour(rows, x0, y0):
    """'tracking' or 'lost' by the colour of the status text in the overlay's corner
    box (green or red on black), None when neither is there."""
    green = red = 0
    for row in rows[y0 + 2:y0 + 24]:
        for r, g, b in row[x0 + 2:x0 + 228]:
            green += g > 180 and r < 150 and b < 150
            red += r > 180 and g < 150 and b < 150
    if green > 20 and green > 4 * red:
        return "tracking"
    if red > 20 and red > 4 * green:
        return "lost"
    return None


def mesh(rows, x0, y0, width, height):
    """Pixels of the overlay's mesh outline (a bright green) in the frame, below its
    corner box."""
    return sum(1 for row in rows[y0 + 30:y0 + height]
               for r, g, b in row[x0:x0 + width] if g > 200 and r < 140 and b < 140)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bin", required=True)
    ap.add_argument("--work", required=True)
    args = ap.parse_args()
    missing_tools(*Display.NEEDS)
    os.makedirs(args.work, exist_ok=True)
    clip = os.path.join(args.work, "clip.avi")
    track = os.path.join(args.work, "track.jsonl")
    plot = os.path.join(args.work, "params.png")
    for path in (track, plot):
        if os.path.exists(path):
            os.remove(path)
    subprocess.run([os.path.join(args.bin, "face-synth"), "--output", clip, "--truth",
                    os.path.join(args.work, "truth.jsonl"), "--frames", str(FRAMES),
                    "--size", "640x480", "--seed", "4"], check=True, timeout=600)
    check = Checks()
    with Display(args.work) as x:
        with x.app(os.path.join(args.bin, "face-tracker"), "--input", clip, "--output", track,
                   "--plot", plot) as tracker:
            window = x.window("face-tracker")
            # Keys reach the window once it shows a frame (it is mapped and can
            # take the focus); one that came before is pressed again.
            end = time.time() + 60
            while time.time() < end and corner(x.dump(window)[2]) is None:
                time.sleep(0.2)
            for attempt in range(5):
                x.run("xdotool", "windowfocus", "--sync", window)
                x.run("xdotool", "key", "space")
                time.sleep(1.0)
                width, height, held = x.dump(window)
                time.sleep(1.0)
                _, _, later = x.dump(window)
                if held == later:
                    break
            check(held == later, "space holds the frame (two dumps a second apart are the same; "
                                 f"space pressed {attempt + 1} time(s))")
            at = corner(held)
            check(at is not None and at[0] + 640 <= width and at[1] + 480 <= height,
                  f"the window ({width}x{height}) shows the 640x480 frame, its corner at {at}")
            if at is not None:
                status = status_colour(held, *at)
                check(status is not None, f"the corner shows the status ({status})")
                if status == "tracking":
                    n = mesh(held, *at, 640, 480)
                    check(n > 300, f"the mesh is drawn over the face ({n} pixels of its outline)")
            x.run("xdotool", "key", "space")
            time.sleep(0.5)
            x.run("xdotool", "key", "Escape")
            out, err = tracker.communicate(timeout=60)
    print(out + err)
    check(tracker.returncode == 0, f"Esc stops face-tracker with exit status 0 (got {tracker.returncode})")
    lines = []
    if os.path.exists(track):
        with open(track) as f:
            lines = [json.loads(line) for line in f if line.strip()]
    frames = [d["frame"] for d in lines]
    check(0 < len(frames) < FRAMES and frames == list(range(len(frames))),
          f"the track has a line for each frame shown, 0 to {len(frames) - 1} of {FRAMES}")
    check(os.path.exists(plot) and os.path.getsize(plot) > 0, "the plot is written")
    check.verdict()


if __name__ == "__main__":
    main()
