"""dagc's output files (spec/cli.md, "Output files"): devices and FIFOs written in place,
symlinks followed, `-` is standard output, a failed write an error with nothing left
behind, outputs checked before the work; and the command line's one convention (a
missing value, a command's own usage, numbers as written, compact JSON)."""
import json
import os
import stat
import subprocess
import threading

import pytest

from helpers import ACCEPTANCE, DAGC, run_dagc
from dagc.outputs import OutputError, output_file, write_output

CUBE = os.path.join(ACCEPTANCE, "models", "cube_ghost.dag")

# Each command with an output and what it writes there.
COMMANDS = [
    ("eval", ".json", ["--set", "width=2"]),
    ("ir", ".json", []),
    ("graph", ".dot", []),
]


def device(tmp_path, dev, ext):
    """The device, through a symlink named with the extension that says the format."""
    link = tmp_path / ("device" + ext)
    link.symlink_to(dev)
    return str(link)


def hidden_files(d):
    return [f for f in os.listdir(d) if f.startswith(".")]


@pytest.mark.parametrize("command,ext,extra", COMMANDS)
def test_a_full_device_is_an_error_exit_1(tmp_path, command, ext, extra):
    out = device(tmp_path, "/dev/full", ext) if command == "graph" else "/dev/full"
    r = run_dagc(command, CUBE, "-o", out, *extra)
    assert r.returncode == 1, r.stderr
    assert r.stderr == f"dagc: error: cannot write {out}: No space left on device\n"
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)
    assert hidden_files(tmp_path) == []


@pytest.mark.parametrize("command,ext,extra", COMMANDS)
def test_dev_null_stays_a_device(tmp_path, command, ext, extra):
    out = device(tmp_path, "/dev/null", ext) if command == "graph" else "/dev/null"
    r = run_dagc(command, CUBE, "-o", out, *extra)
    assert r.returncode == 0, r.stderr
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


@pytest.mark.parametrize("command,ext,extra", COMMANDS)
def test_a_symlink_is_followed_and_stays(tmp_path, command, ext, extra):
    target = tmp_path / ("target" + ext)
    target.write_text("old\n")
    target.chmod(0o640)
    link = tmp_path / ("link" + ext)
    link.symlink_to(target.name)  # relative, as ln -s writes it
    r = run_dagc(command, CUBE, "-o", str(link), *extra)
    assert r.returncode == 0, r.stderr
    assert link.is_symlink() and os.readlink(link) == target.name
    assert target.read_text() != "old\n" and "cube_ghost" in target.read_text()
    assert stat.S_IMODE(target.stat().st_mode) == 0o640  # the file's mode is kept
    assert hidden_files(tmp_path) == []


@pytest.mark.parametrize("command,ext,extra", COMMANDS)
def test_a_fifo_is_written_in_place_for_its_reader(tmp_path, command, ext, extra):
    fifo = tmp_path / ("fifo" + ext)
    os.mkfifo(fifo)
    # Held open for reading and writing while dagc runs, so that the reader never waits
    # for a writer that does not come (a FIFO replaced by a file): it sees the end of
    # the data once dagc and this end are closed.
    keep = os.open(fifo, os.O_RDWR)
    read_end = open(fifo)  # opened here, read by the thread
    got = []
    reader = threading.Thread(target=lambda: got.append(read_end.read()))
    reader.start()
    r = run_dagc(command, CUBE, "-o", str(fifo), *extra)
    os.close(keep)
    reader.join()
    read_end.close()
    assert r.returncode == 0, r.stderr
    assert "cube_ghost" in got[0]
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)


@pytest.mark.parametrize("command", ["eval", "ir"])
def test_dash_is_standard_output(tmp_path, command):
    r = run_dagc(command, CUBE, "-o", "-", cwd=tmp_path)
    assert r.returncode == 0 and json.loads(r.stdout)
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("command,ext,extra", COMMANDS)
def test_a_missing_directory_is_refused_before_the_work(tmp_path, command, ext, extra):
    out = tmp_path / "no" / ("x" + ext)
    # A model that does not exist: the output is checked first.
    r = run_dagc(command, str(tmp_path / "missing.dag"), "-o", str(out), *extra)
    assert r.returncode == 1
    assert r.stderr == f"dagc: error: cannot write {out}: no directory {out.parent}\n"
    assert not (tmp_path / "no").exists()


def test_a_directory_is_no_output(tmp_path):
    r = run_dagc("ir", CUBE, "-o", str(tmp_path))
    assert r.returncode == 1 and "Is a directory" in r.stderr


def test_an_interrupted_write_leaves_nothing(tmp_path):
    out = tmp_path / "out.json"
    out.write_text("old\n")
    with pytest.raises(KeyboardInterrupt):
        with output_file(str(out)) as f:
            f.write("half")
            assert len(hidden_files(tmp_path)) == 1  # the temporary, while written
            raise KeyboardInterrupt
    assert out.read_text() == "old\n" and hidden_files(tmp_path) == []


def test_write_output_to_a_full_device_raises():
    with pytest.raises(OutputError, match="No space left on device"):
        write_output("/dev/full", "x" * 100)


def test_a_huge_depth_is_the_whole_model(tmp_path):
    out = tmp_path / "g.dot"
    # It hung (a loop over the depth); now bounded by the model's nodes.
    r = subprocess.run([DAGC, "graph", CUBE, "--focus", "c[0]", "--depth",
                        "99999999999999999999", "-o", str(out)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    whole = tmp_path / "whole.dot"
    assert run_dagc("graph", CUBE, "--focus", "c[0]", "--depth", "10",
                    "-o", str(whole)).returncode == 0
    assert out.read_text() == whole.read_text()


def test_a_commands_unknown_option_is_its_usage_error():
    r = run_dagc("eval", CUBE, "--bogus")
    assert r.returncode == 2
    assert r.stderr == ("dagc: error: unrecognized arguments: --bogus "
                        "('dagc eval --help' shows the usage)\n")


def test_a_missing_value_is_said_as_the_cxx_programs_say_it():
    r = run_dagc("eval", CUBE, "--set")
    assert r.returncode == 2
    assert r.stderr.startswith("dagc: error: --set needs a value ('dagc eval --help'")


def test_a_value_past_a_bound_is_shown_as_written():
    r = run_dagc("eval", CUBE, "--set", "width=100.0000000001")
    assert r.returncode == 2
    assert r.stderr == ("dagc: error: --set width=100.0000000001: 100.0000000001 is "
                        "outside the bounds [0.01, 100] of 'width'\n")


def test_eval_json_is_one_line():
    r = run_dagc("eval", CUBE)
    assert r.returncode == 0 and r.stdout.count("\n") == 1
    assert json.loads(r.stdout)["model"] == "cube_ghost"


def test_every_option_is_described():
    for command in ("check", "eval", "ir", "compile", "stats", "names", "graph"):
        r = run_dagc(command, "--help")
        assert r.returncode == 0
        lines = r.stdout.split("options:")[1].splitlines()
        options = [l for l in lines if l.startswith("  -")]
        for line in options:
            # "  -o FILE, --output FILE  what it does" or the text on the next line
            i = lines.index(line)
            words = line.split("  ")
            assert len([w for w in words if w.strip()]) >= 2 or \
                lines[i + 1].startswith(" " * 10), (command, line)


def test_eval_batch_is_one_line_out_per_line_in_and_reports_each(tmp_path):
    lines = ['{"width": 2}', '{"width": 1e9}', "", '{"height": 0.5, "depth": 3}',
             '{"wdth": 1}', "[1]"]
    batch = tmp_path / "batch.jsonl"
    batch.write_text("\n".join(lines) + "\n")
    out = tmp_path / "out.jsonl"
    r = run_dagc("eval", CUBE, "--set", "depth=2", "--batch", str(batch), "-o", str(out))
    assert r.returncode == 1  # some lines failed
    got = [json.loads(l) for l in out.read_text().splitlines()]
    assert len(got) == 5  # the blank line has none
    # Each evaluation as `dagc eval` alone gives it, the --set applied first.
    for result, sets in ((got[0], ["depth=2", "width=2"]),
                         (got[2], ["depth=2", "height=0.5", "depth=3"])):
        alone = run_dagc("eval", CUBE, *[a for s in sets for a in ("--set", s)])
        assert result == json.loads(alone.stdout)
    assert got[1] == {"line": 2, "error": "width=1e9: 1e9 is outside the bounds "
                                          "[0.01, 100] of 'width'"}
    assert got[3]["line"] == 5 and "did you mean 'width'?" in got[3]["error"]
    assert got[4]["line"] == 6 and "not a JSON object" in got[4]["error"]
    assert r.stderr.splitlines() == [f"dagc: error: {batch}:{e['line']}: {e['error']}"
                                     for e in (got[1], got[3], got[4])]


def test_eval_batch_reads_standard_input():
    r = subprocess.run([DAGC, "eval", CUBE, "--batch", "-"], input='{"width": 3}\n' * 3,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert [json.loads(l)["q"][0] for l in r.stdout.splitlines()] == [3.0] * 3
