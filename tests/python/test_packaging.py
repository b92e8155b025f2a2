"""The package's build: pyproject.toml's build requirements are the versions that
tools/requirements.txt pins for .venv (tools/setup builds without isolation from
those), and the built package holds the native part and the shim."""

import os
import re
import tomllib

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
