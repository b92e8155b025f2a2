#!/usr/bin/env python3
"""A second CyberGlove client, written from ../shared/design/cyberglove.md alone (as the
public drivers are written: the set-up, then fixed-length reads, the light bit checked),
reading glove-sim in every mode: Shadow's default ASCII set-up, the binary set-up with
the start-up queries and a restart, timestamps, the two extra bytes after the status
byte, the zero sample period, an 18-sensor glove. Every record it reads is checked
byte for byte against the record glove-sim says it sent (glove-sim --sent), and the
timestamps against the clock the facts give (8.68048 us ticks, 100 Hz = 1152 ticks).

Usage: facts_client.py --bin DIR --truth CALIB.json --truth18 CALIB.json --work DIR
"""
import os
import select
import termios
import time
import tty

from glove_programs import GloveSim, arguments
from e2e import Checks

TICK = 8.68048e-6
SPEED = 10.0  # glove-sim --speed: the unit's clock 10x real time (room for a slow build)


class Port:
    """The serial port as a client opens it: raw, 115200 8N1, fixed-length reads."""

    def __init__(self, path):
        self.fd = os.open(path, os.O_RDWR | os.O_NOCTTY)
        tty.setraw(self.fd)
        attrs = termios.tcgetattr(self.fd)
        attrs[4] = attrs[5] = termios.B115200
        termios.tcsetattr(self.fd, termios.TCSANOW, attrs)

    def close(self):
        os.close(self.fd)

    def write(self, data):
        os.write(self.fd, bytes(data))

    def read(self, n, timeout=5.0):
        """Exactly n bytes (what came, if fewer arrive in time)."""
        out = b""
        end = time.monotonic() + timeout
        while len(out) < n:
            left = end - time.monotonic()
            if left <= 0 or not select.select([self.fd], [], [], left)[0]:
                break
            out += os.read(self.fd, n - len(out))
        return out

    def drain(self, quiet=0.1):
        """Drops what is waiting until the line is quiet (a client's flush)."""
        while select.select([self.fd], [], [], quiet)[0]:
            os.read(self.fd, 4096)

    def until_zero(self, timeout=5.0):
        out = b""
        while not out.endswith(b"\0"):
            b = self.read(1, timeout)
            if not b:
                break
            out += b
        return out


def decode_timestamp(five):
    """A flags byte (bit i: byte i of the count was 0, sent as 1), then a 32-bit count,
    least significant byte first."""
    flags, count = five[0], five[1:]
    return sum((0 if flags & (1 << i) else count[i]) << (8 * i) for i in range(4))


def read_sent(path):
    """glove-sim --sent: <t> <lead> <error|-> <ticks> <status> <raw...> per record."""
    out = []
    with open(path) as f:
        for line in f:
            w = line.split()
            out.append({"t": float(w[0]), "lead": w[1], "error": w[2], "ticks": int(w[3]),
                        "status": int(w[4]), "raw": [int(v) for v in w[5:]]})
    return out


def session(check, args, name, sensors, set_up, timestamp, status, extra=0,
            restart=False, period_zero=False, records=100):
    """One glove-sim, one client session; every record read checked."""
    link = os.path.join(args.work, name)
    sent_path = os.path.join(args.work, name + ".sent")
    truth = args.truth if sensors == 22 else args.truth18
    speed = 1.0 if period_zero else SPEED
    sim_args = ["--sensors", str(sensors), "--speed", str(speed), "--sent", sent_path]
    if extra:
        sim_args += ["--extra-bytes", str(extra)]
    polled, streamed = [], []
    with GloveSim(args.bin, link, truth, 7, sim_args):
        port = Port(link)
        port.write(b"^c")  # a unit left streaming
        port.drain()
        port.write(b"?S")
        check(port.read(4) == bytes([ord("?"), ord("S"), sensors, 0]),
              f"{name}: ?S answers ?S {sensors} 0x00")
        port.write(b"?G")
        check(port.read(4) == b"?G\x03\x00", f"{name}: ?G answers ?G 3 0x00 (ready)")
        if restart:
            port.write(b"\x12")
            echo = port.read(1)
            ready = port.read(3, timeout=2 * 1.75 / speed + 5)
            check(echo == b"\x12" and ready == b"\r\n\x00",
                  f"{name}: restart answers 0x12, then \\r\\n 0x00 ({(echo + ready)!r})")
        set_up(port, check, name)
        size = 1 + sensors + (5 if timestamp else 0) + (1 if status else 0) + extra + 1
        for _ in range(3):
            port.write(b"G")
            polled.append(port.read(size))
        port.write(b"S")
        for _ in range(records):
            streamed.append(port.read(size))
        port.write(b"^c")
        time.sleep(0.05)
        port.drain()
        port.write(b"?S")
        check(port.read(4) == bytes([ord("?"), ord("S"), sensors, 0]),
              f"{name}: after ^c the unit answers again, aligned")
        port.close()
    sent = read_sent(sent_path)
    sent_polls = [r for r in sent if r["lead"] == "G"]
    sent_stream = [r for r in sent if r["lead"] == "S"]

    def bad(records, lead):
        """The records that are not what the facts say a record is."""
        wrong = []
        for i, r in enumerate(records):
            st = r[-2 - extra] if status else None
            if (len(r) != size or r[0] != ord(lead) or r[-1] != 0
                    or (status and (st & 0x80 == 0 or st & 0x04 == 0 or st & 0x01 == 0))):
                wrong.append(i)
        return wrong

    check(not bad(polled, "G") and not bad(streamed, "S"),
          f"{name}: every record {size} bytes, lead, 0x00"
          + (", status bit 7, light and plugged in" if status else "")
          + f" (bad: {bad(polled, 'G')[:3]} {bad(streamed, 'S')[:3]})")

    def same(got, want):
        if len(got) != size:
            return False
        raw = list(got[1:1 + sensors])
        ok = raw == want["raw"] and want["error"] == "-"
        at = 1 + sensors
        if timestamp:
            ok = ok and decode_timestamp(got[at:at + 5]) == want["ticks"]
            at += 5
        if status:
            ok = ok and got[at] == want["status"]
        return ok

    check(len(sent_polls) == len(polled)
          and all(same(g, w) for g, w in zip(polled, sent_polls)),
          f"{name}: {len(polled)} polls exactly as glove-sim sent them")
    exact = sum(same(g, w) for g, w in zip(streamed, sent_stream))
    check(exact == records, f"{name}: {exact} of {records} streamed records exactly as "
          f"glove-sim sent them ({len(sent_stream)} sent before the stop)")
    if timestamp:
        at = 1 + sensors
        ticks = [decode_timestamp(r[at:at + 5]) for r in streamed if len(r) == size]
        steps = [b - a for a, b in zip(ticks, ticks[1:])]
        # 100 Hz: 0.01 s / 8.68048 us = 1152.0 ticks; the zero period: a record of
        # `size` bytes, 10 bits each at 115200 baud.
        want = size * 10 / 115200 / TICK if period_zero else 0.01 / TICK
        # A unit the host stalls samples late, never early: no step is shorter, and
        # the ticks follow the unit's clock (the seconds glove-sim gives each record).
        near = sum(abs(s - want) <= 1.5 for s in steps)
        clock = [(w["t"] - sent_stream[0]["t"]) / TICK for w in sent_stream[:len(ticks)]]
        drift = max((abs(t - ticks[0] - c) for t, c in zip(ticks, clock)), default=None)
        check(steps and min(steps) >= want - 1.5 and near > 0
              and drift is not None and drift <= 1.5,
              f"{name}: timestamps {want:.1f} ticks apart ({near} of {len(steps)} steps; "
              f"shortest {min(steps) if steps else None}), on the unit's clock in "
              f"8.68048 us ticks (off by {drift} at most)")


def ascii_set_up(port, check, name):
    # Shadow's default configuration: the ASCII forms, then a flush.
    port.write(b"t 1152 1\r")
    port.write(b"u 1\r")
    time.sleep(0.05)
    port.drain()
    port.write(b"?U")
    check(port.read(4) == b"?U\x01\x00", f"{name}: after 'u 1\\r', ?U says 1")


def ascii_timestamp_set_up(port, check, name):
    port.write(b"t 1152 1\ru 1\rd 1\rf 0\r")
    time.sleep(0.05)
    port.drain()
    port.write(b"?D")
    check(port.read(4) == b"?D\x01\x00", f"{name}: after 'd 1\\r', ?D says 1")


def binary_set_up(port, check, name):
    # A binary setting X v is answered X, 0x00; the start-up queries follow.
    replies = []
    for command in (b"T\x04\x80\x00\x01", b"F\x00", b"U\x01", b"D\x00"):
        port.write(command)
        replies.append(port.read(2))
    check(replies == [b"T\0", b"F\0", b"U\0", b"D\0"],
          f"{name}: T, F, U, D answered X 0x00 ({replies})")
    # ?P ?N N ?U ?D: the echo, one value byte, 0x00 (read as fixed lengths); ?K the
    # echo and the mask up to 0x00 (all sensors on: no byte of it is 0), M the mask
    # back: M 0x00. The line is aligned after them.
    want = {b"?P": None, b"?N": 22, b"N": 22, b"?U": 1, b"?D": 0}
    answered = []
    for query, value in want.items():
        port.write(query)
        reply = port.read(len(query) + 2)
        answered.append(reply[:len(query)] == query and reply[-1:] == b"\0"
                        and (value is None or reply[len(query)] == value))
    port.write(b"?K")
    reply = port.until_zero()
    mask = reply[2:-1]
    answered.append(reply.startswith(b"?K") and len(mask) >= 3)
    port.write(b"M" + mask)
    answered.append(port.read(2) == b"M\0")
    check(all(answered), f"{name}: ?P ?N N ?U ?D ?K M answered ({answered})")
    port.write(b"?U")
    check(port.read(4) == b"?U\x01\x00", f"{name}: ?U says 1 after U 1")


def binary_timestamp_set_up(port, check, name):
    for command in (b"U\x01", b"D\x01"):
        port.write(command)
        check(port.read(2) == command[:1] + b"\0", f"{name}: {command[:1]!r} answered")


def fastest_set_up(port, check, name):
    # ViSTA's default: T 0 0 0 0, as fast as the unit can.
    port.write(b"T\x00\x00\x00\x00")
    check(port.read(2) == b"T\0", f"{name}: T 0 0 0 0 answered T 0x00")
    binary_timestamp_set_up(port, check, name)


def main():
    args = arguments(__doc__, "--bin", "--truth", "--truth18")
    check = Checks()
    session(check, args, "ascii", 22, ascii_set_up, timestamp=False, status=True)
    session(check, args, "ascii_timestamps", 22, ascii_timestamp_set_up,
            timestamp=True, status=True)
    session(check, args, "binary", 22, binary_set_up, timestamp=False, status=True,
            restart=True)
    session(check, args, "binary_timestamps", 22, binary_timestamp_set_up,
            timestamp=True, status=True)
    session(check, args, "extra_bytes", 22, ascii_set_up, timestamp=False, status=True,
            extra=2)
    session(check, args, "sensors18", 18, ascii_timestamp_set_up, timestamp=True,
            status=True)
    session(check, args, "fastest", 22, fastest_set_up, timestamp=True, status=True,
            period_zero=True)
    check.verdict()


if __name__ == "__main__":
    main()
