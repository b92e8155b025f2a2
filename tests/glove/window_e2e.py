#!/usr/bin/env python3
"""glove-view's window on a virtual X display (Xvfb), driven as a user would with
xdotool: the window shows the hand (its skin-coloured pixels, from an X window dump),
a click on the calibration window's `gain %` bar moves that bar for the sensor shown
(index_mcp), `s` in the hand's window saves the adjusted calibration (that sensor's gain
alone changed, every other number bit for bit the loaded one), and `q` closes it with
exit status 0, the loaded file untouched.

Needs Xvfb, xdotool and xwd (Debian's xvfb, xdotool, x11-apps; tools/setup installs them).

Usage: window_e2e.py --bin DIR --calibration CALIB.json --work DIR
"""
import json
import os
import sys
import time

from glove_programs import GloveSim, arguments

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from e2e import Checks, Display, missing_tools  # noqa: E402


def skin(rows):
    """Pixels of the hand's colour (a light warm tone; the background is a dark grey)."""
    return sum(1 for row in rows for r, g, b in row if r > 140 and r > g > b and r - b > 40)


def bars(rows):
    """The rows of the calibration window's bars, top to bottom: runs of rows whose
    filled part (a saturated blue, left of each handle) is 20 pixels wide or more."""
    marked = [sum(1 for r, g, b in row if b > 180 and b - r > 60) >= 20 for row in rows]
    out, y = [], 0
    while y < len(marked):
        if marked[y]:
            top = y
            while y < len(marked) and marked[y]:
                y += 1
            out.append((top + y - 1) // 2)
        y += 1
    return out


def main():
    args = arguments(__doc__, "--bin", "--calibration")
    missing_tools(*Display.NEEDS)
    link = os.path.join(args.work, "glove")
    saved = os.path.join(args.work, "saved.json")
    if os.path.exists(saved):
        os.remove(saved)
    with open(args.calibration, "rb") as f:
        loaded_bytes = f.read()
    loaded = json.loads(loaded_bytes)
    check = Checks()
    with Display(args.work) as x, GloveSim(args.bin, link, args.calibration, seed=5) as sim:
        sim.pose("fist")
        with x.app(os.path.join(args.bin, "glove-view"), "--port", link,
                   "--calibration", args.calibration, "--save", saved) as view:
            hand = x.window("glove-view")
            panel = x.window("glove-view calibration")
            # side by side: the bars' window below the hand's (both open at 0, 0)
            x.run("xdotool", "windowmove", panel, "0", "640")
            time.sleep(1.0)
            _, _, rows = x.dump(hand)
            n = skin(rows)
            check(n > 20000, f"the hand's window shows the hand ({n} skin pixels)")
            width, _, rows = x.dump(panel)
            found = bars(rows)
            check(len(found) == 3, f"the calibration window has three bars (rows {found})")
            if len(found) == 3:
                # the gain bar's groove, right of its handle (at 100 % mid-way): a
                # click there moves it one page up
                x.run("xdotool", "mousemove", "--window", panel, str(width - 20),
                      str(found[1]), "click", "1")
                time.sleep(0.5)
            x.run("xdotool", "windowfocus", "--sync", hand)
            x.run("xdotool", "key", "s")
            end = time.time() + 30
            while time.time() < end and not os.path.exists(saved):
                time.sleep(0.2)
            time.sleep(0.5)
            x.run("xdotool", "key", "q")
            out, err = view.communicate(timeout=30)
    print(out + err)
    check(view.returncode == 0, f"q closes glove-view with exit status 0 "
                                f"(got {view.returncode})")
    check(f"glove-view: wrote {saved}" in out, "s says where it saved")
    got = {}
    if os.path.exists(saved):
        with open(saved) as f:
            got = json.load(f)
    gain, offset = got.get("gain", []), got.get("offset", [])
    index_mcp = loaded["sensor_names"].index("index_mcp")
    ratio = gain[index_mcp] / loaded["gain"][index_mcp] if len(gain) == 22 else 0.0
    check(1.0 < ratio <= 1.5 and abs(ratio * 100 - round(ratio * 100)) < 1e-9,
          f"index_mcp's gain is a whole percentage above the loaded one ({ratio:.6f})")
    check(len(gain) == 22 and all(gain[k] == loaded["gain"][k]
                                  for k in range(22) if k != index_mcp),
          "every other gain is the loaded one, bit for bit")
    check(offset == loaded["offset"], "every offset is the loaded one")
    check(got.get("cross") == loaded["cross"] and
          got.get("dip_coupling") == loaded["dip_coupling"], "the cross terms as loaded")
    with open(args.calibration, "rb") as f:
        check(f.read() == loaded_bytes, "the --calibration file is untouched")
    check.verdict()


if __name__ == "__main__":
    main()
