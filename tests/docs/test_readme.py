"""Every command of the README's `sh` blocks and every `python` block runs as written and
succeeds, in a scratch folder that sees the checkout's folders (so that what the commands
write lands there), except the two commands themselves: `tools/test` is this very run, and `tools/demo` is
the README's main job (its parts are these commands and the suites of tests/). Links
to files of the checkout resolve, and the README stays a front door (at most 150 lines)."""
import os
import re
import shlex
import subprocess

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
README = os.path.join(ROOT, "README.md")
THE_TWO_COMMANDS = {"tools/demo", "tools/test"}
# what the commands may reach from the scratch folder
SEEN = ["build", ".venv", "examples", "models", "tools", "tests", "spec"]


def readme():
    with open(README) as f:
        return f.read()


def commands():
    """The commands of the ```sh blocks: continuation lines joined, comments dropped."""
    out = []
    for block in re.findall(r"```sh\n(.*?)```", readme(), re.S):
        text = block.replace("\\\n", " ")
        for line in text.splitlines():
            words = shlex.split(line, comments=True)
            if words:
                out.append(" ".join(shlex.quote(w) for w in words))
    return out


def test_the_readme_is_a_front_door():
    assert len(readme().splitlines()) <= 150


def test_the_two_commands_are_there_and_run_the_tests_ci_runs():
    assert {c.split()[0] for c in commands()} >= THE_TWO_COMMANDS
    with open(os.path.join(ROOT, ".ci", "run")) as f:
        assert "tools/test" in f.read()


def test_links_to_files_of_the_checkout_resolve():
    for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", readme()):
        if "://" in target:
            continue
        assert os.path.exists(os.path.join(ROOT, target)), target


def test_every_readme_command_runs_as_written(tmp_path):
    # in order, in one folder: a command may read what an earlier one wrote (hinge.json)
    for name in SEEN:
        os.symlink(os.path.join(ROOT, name), tmp_path / name)
    ran, failed = [], []
    for c in commands():
        if c.split()[0] in THE_TWO_COMMANDS:
            continue
        proc = subprocess.run(c, shell=True, cwd=tmp_path, capture_output=True, text=True,
                              timeout=300, env=dict(os.environ, DISPLAY=""))
        ran.append(c)
        if proc.returncode != 0:
            failed.append(f"{c}\n  exit {proc.returncode}: {proc.stderr[-1500:]}")
    for code in re.findall(r"```python\n(.*?)```", readme(), re.S):
        proc = subprocess.run([os.path.join(ROOT, ".venv", "bin", "python"), "-c", code],
                              cwd=tmp_path, capture_output=True, text=True, timeout=300)
        ran.append(code)
        if proc.returncode != 0:
            failed.append(f"{code}\n  exit {proc.returncode}: {proc.stderr[-1500:]}")
    assert len(ran) >= 9, ran
    assert not failed, "\n".join(failed)
