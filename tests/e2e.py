"""Shared by the end-to-end scripts of tests/ (run as programs by ctest): ok/FAIL lines
and the verdict, and a virtual X display (Xvfb) with window dumps (xwd) for the apps'
windows. Not a pytest module."""
import contextlib
import os
import shutil
import struct
import subprocess
import sys
import time

# Leaks inside the windows' desktop libraries (D-Bus, fontconfig) under
# AddressSanitizer are theirs, not the apps': LSAN_OPTIONS for a windowed app.
LSAN_SUPPRESSIONS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "window_lsan.supp")


class Checks:
    """Prints `ok: what` or `FAIL: what` per check; verdict() exits 0 or 1."""

    def __init__(self):
        self.results = []

    def __call__(self, ok, what):
        print(f"{'ok' if ok else 'FAIL'}: {what}", flush=True)
        self.results.append(bool(ok))
        return bool(ok)

    def verdict(self):
        verdict(self.results)


def verdict(checks):
    """Prints PASS or the number of failures and exits 0 or 1; `checks` are booleans."""
    failures = list(checks).count(False)
    print("PASS" if not failures else f"{failures} failure(s)")
    sys.exit(1 if failures else 0)


def read_xwd(data):
    """(width, height, rows of (r, g, b)) of an X window dump of a TrueColor window
    (xwd's format, version 7, 32 bits a pixel)."""
    f = struct.unpack(">25I", data[:100])
    header_size, version, fmt, width, height = f[0], f[1], f[2], f[4], f[5]
    byte_order, bits_per_pixel, bytes_per_line, ncolors = f[7], f[11], f[12], f[19]
    masks = f[14:17]
    if version != 7 or fmt != 2 or bits_per_pixel != 32:
        raise SystemExit(f"xwd: an unexpected dump (version {version}, format {fmt}, "
                         f"{bits_per_pixel} bits a pixel)")
    shifts = [(m & -m).bit_length() - 1 for m in masks]
    start = header_size + 12 * ncolors
    order = "<" if byte_order == 0 else ">"
    rows = []
    for y in range(height):
        at = start + y * bytes_per_line
        pixels = struct.unpack(f"{order}{width}I", data[at:at + 4 * width])
        rows.append([tuple((p & m) >> s for m, s in zip(masks, shifts)) for p in pixels])
    return width, height, rows


class Display:
    """Xvfb on a display of its choosing (-displayfd) as a context: `env` is the
    environment for its clients (DISPLAY, a private XDG_RUNTIME_DIR under `work`, and
    the leak suppressions for windowed apps under AddressSanitizer)."""

    NEEDS = ("Xvfb", "xdotool", "xwd")  # Debian's xvfb, xdotool, x11-apps

    def __init__(self, work):
        self.work = work

    def __enter__(self):
        read, write = os.pipe()
        self.proc = subprocess.Popen(["Xvfb", "-displayfd", str(write), "-screen", "0",
                                      "1280x1000x24", "-nolisten", "tcp"],
                                     pass_fds=(write,), stderr=subprocess.DEVNULL)
        os.close(write)
        with os.fdopen(read) as f:
            number = f.readline().strip()
        if not number:
            self.proc.kill()
            raise SystemExit("Xvfb did not start")
        runtime_dir = os.path.join(self.work, "xdg")
        os.makedirs(runtime_dir, mode=0o700, exist_ok=True)
        lsan = ":".join(filter(None, [os.environ.get("LSAN_OPTIONS"),
                                      f"suppressions={LSAN_SUPPRESSIONS}"]))
        self.env = dict(os.environ, DISPLAY=":" + number, XDG_RUNTIME_DIR=runtime_dir,
                        LSAN_OPTIONS=lsan)
        return self

    def __exit__(self, *exc):
        self.proc.terminate()
        self.proc.wait(timeout=10)
        return False

    @contextlib.contextmanager
    def app(self, *cmd):
        """Runs `cmd` on this display, its output captured as text, as a context that
        yields the process: one still running when the context ends (a check that
        raised, a key that did not close it) is killed."""
        proc = subprocess.Popen(cmd, env=self.env, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        try:
            yield proc
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.communicate()

    def run(self, *cmd):
        return subprocess.run(cmd, env=self.env, capture_output=True, text=True,
                              timeout=30)

    def window(self, name, timeout=60):
        """The id of the window called `name`, once it is there."""
        end = time.time() + timeout
        while time.time() < end:
            r = self.run("xdotool", "search", "--name", f"^{name}$")
            if r.returncode == 0 and r.stdout.split():
                return r.stdout.split()[0]
            time.sleep(0.2)
        raise SystemExit(f"no window {name!r} after {timeout} s")

    def dump(self, window):
        r = subprocess.run(["xwd", "-id", window, "-silent"], env=self.env,
                           capture_output=True, timeout=30)
        if r.returncode != 0:
            raise SystemExit(f"xwd failed: {r.stderr.decode(errors='replace')}")
        return read_xwd(r.stdout)


def missing_tools(*tools):
    """Exits with a message naming the programs of `tools` that are not installed."""
    missing = [p for p in tools if shutil.which(p) is None]
    if missing:
        raise SystemExit(f"{os.path.basename(sys.argv[0])}: needs {', '.join(missing)} "
                         "(Debian's xvfb, xdotool, x11-apps: tools/setup installs them)")
