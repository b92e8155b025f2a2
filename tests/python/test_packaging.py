"""The package's build: pyproject.toml's build requirements are the versions that
tools/requirements.txt pins for .venv (tools/setup builds without isolation from
those), and the built package holds the native part and the shim."""

import os
import re
import subprocess
import sys
import tomllib

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def pins(lines):
    out = {}
    for line in lines:
        line = line.split("#")[0].strip()
        m = re.fullmatch(r"([A-Za-z0-9_.-]+)==([^\s;]+)", line)
        if m:
            out[m.group(1).lower().replace("_", "-")] = m.group(2)
    return out


def test_build_requirements_are_pinned_as_in_tools_requirements():
    with open(os.path.join(ROOT, "pyproject.toml"), "rb") as f:
        project = tomllib.load(f)
    build = pins(project["build-system"]["requires"])
    assert set(build) == {"scikit-build-core", "nanobind"}
    with open(os.path.join(ROOT, "tools", "requirements.txt"), encoding="utf-8") as f:
        venv = pins(f)
    for name, version in build.items():
        assert venv.get(name) == version, f"{name}: pyproject.toml {version}, " \
                                          f"tools/requirements.txt {venv.get(name)}"


def test_the_installed_package_has_its_native_part_and_the_shim():
    import dagc
    from dagc import _native, pymodel
    assert _native.ABI_VERSION >= 1
    for f in ("model_shim.cc", "model_abi.h"):
        assert os.path.isfile(os.path.join(pymodel.NATIVE_DIR, f))
    text = open(os.path.join(pymodel.NATIVE_DIR, "model_abi.h"), encoding="utf-8").read()
    assert f"#define DAGC_MODEL_ABI_VERSION {_native.ABI_VERSION}\n" in text
    assert callable(dagc.load) and callable(dagc.load_ir)


@pytest.mark.skipif(os.environ.get("DAGC_TEST_PIP_INSTALL") != "1",
                    reason="pip install . into a fresh venv takes 35 s of CPU (4 min on "
                           "the shared machine): DAGC_TEST_PIP_INSTALL=1 runs it")
def test_pip_install_into_a_fresh_venv_then_the_example(tmp_path):
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    py = str(venv / "bin" / "python")
    r = subprocess.run([py, "-m", "pip", "install", "-q", "--disable-pip-version-check",
                        ROOT, "scipy==1.17.1"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    env = dict(os.environ, DAGC_CACHE_DIR=str(tmp_path / "cache"))
    r = subprocess.run([py, os.path.join(ROOT, "examples", "fit_face.py")], cwd=tmp_path,
                       capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    assert "reprojection RMS" in r.stdout
    # The package is the installed one, not the checkout's.
    r = subprocess.run([py, "-c", "import dagc.pymodel; print(dagc.pymodel.__file__)"],
                       cwd=tmp_path, capture_output=True, text=True, check=True)
    assert str(venv) in r.stdout
