"""What the end-to-end tests of the glove programs share (usage_e2e.py, view_e2e.py):
their command line, a mistake's check (exit status, one line naming the program), a
glove-sim on a pseudo-terminal that takes poses, and the verdict (tests/e2e.py's)."""
import argparse
import os
import queue
import subprocess
import sys
import threading

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from e2e import verdict  # noqa: E402,F401  (the glove scripts import it from here)


def arguments(doc, *names):
    """--work DIR (made here) and the other options named (--bin, --truth, ...), all
    required."""
    ap = argparse.ArgumentParser(description=doc.split("\n")[0])
    ap.add_argument("--work", required=True)
    for name in names:
        ap.add_argument(name, required=True)
    args = ap.parse_args()
    os.makedirs(args.work, exist_ok=True)
    return args


def expect_error(cmd, status, program, what, says="", stdin="", env=None, timeout=120):
    """Runs cmd; true when it exits with `status` and its error is one line that starts
    "PROGRAM: error: " and contains `says` (spec/cli.md: nothing after it). Prints ok or
    FAIL with the first line."""
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, input=stdin,
                       env=env)
    lines = r.stderr.strip("\n").splitlines() or [""]
    first, rest = lines[0], lines[1:]
    one_line = not rest
    ok = (r.returncode == status and first.startswith(program + ": error: ") and says in first
          and one_line)
    print(f"{'ok' if ok else 'FAIL'}: {what}: exit {r.returncode} (want {status}): {first}"
          + ("" if one_line else f" (then {rest[0]!r})"), flush=True)
    return ok


def _lines_of(stream, q, tag):
    for line in iter(stream.readline, ""):
        q.put((tag, line.rstrip("\n")))
    q.put((tag, None))


class GloveSim:
    """glove-sim --link LINK --truth CALIB --seed N [EXTRA...] as a context: started
    and ready on entry (else SystemExit), `pose(name)` returns once the simulator has
    taken the pose, and on exit it is told to quit (killed if it does not)."""

    def __init__(self, bin_dir, link, truth, seed, extra=()):
        self.cmd = [os.path.join(bin_dir, "glove-sim"), "--link", link, "--truth", truth,
                    "--seed", str(seed)] + list(extra)
        self.proc = None
        self.events = queue.Queue()

    def __enter__(self):
        self.proc = subprocess.Popen(self.cmd, stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True, bufsize=1)
        for stream, tag in ((self.proc.stdout, "sim"), (self.proc.stderr, "sim-err")):
            threading.Thread(target=_lines_of, args=(stream, self.events, tag),
                             daemon=True).start()
        try:
            tag, line = self.events.get(timeout=60)
            if tag != "sim" or not line or not line.startswith("glove-sim:"):
                raise SystemExit(f"glove-sim did not start: {line}")
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def pose(self, name):
        self.proc.stdin.write(f"pose {name}\n")
        self.proc.stdin.flush()
        while True:
            tag, line = self.events.get(timeout=60)
            if tag == "sim" and line == f"pose {name}":
                return
            if line is None or tag == "sim-err":
                raise SystemExit(f"glove-sim refused pose {name}: {line}")

    def __exit__(self, *exc):
        if self.proc.poll() is None:
            try:
                self.proc.stdin.write("quit\n")
                self.proc.stdin.flush()
                self.proc.wait(timeout=10)
            except (BrokenPipeError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait()
        return False


def nothing_written(path):
    """True when `path` does not exist; prints ok or FAIL."""
    written = os.path.exists(path)
    print(f"{'FAIL' if written else 'ok'}: nothing written to {path}")
    return not written
