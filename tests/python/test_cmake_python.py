"""dagc_add_model(... PYTHON) (cmake/DagcModel.cmake): a library that dagc.load opens
as it is, equal to the model dagc.load compiles itself."""

import os
import shutil
import subprocess

import numpy as np
import pytest

import dagc

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


@pytest.mark.skipif(shutil.which("cmake") is None or shutil.which("ninja") is None,
                    reason="needs cmake and ninja")
def test_a_python_module_of_dagc_add_model_loads(tmp_path, pose_patch, pose_patch_dir):
    project = tmp_path / "project"
    project.mkdir()
    (project / "CMakeLists.txt").write_text(f"""
cmake_minimum_required(VERSION 3.18)
project(python_model LANGUAGES CXX)
set(DAGC "{ROOT}/.venv/bin/dagc")
include("{ROOT}/cmake/DagcModel.cmake")
dagc_add_model(patch MODEL "{pose_patch_dir}/pose_patch.dag" PYTHON)
""")
    build = tmp_path / "build"
    subprocess.run(["cmake", "-S", str(project), "-B", str(build), "-G", "Ninja",
                    "-DCMAKE_BUILD_TYPE=Release"], check=True, capture_output=True)
    subprocess.run(["cmake", "--build", str(build), "--target", "patch_python"], check=True,
                   capture_output=True)
    lib = build / "dagc" / "patch" / "libpose_patch.so"
    m = dagc.load(lib)
    assert m.name == "pose_patch" and m.param_names == pose_patch.param_names
    q = pose_patch.defaults + 0.1
    for a, b in zip(m.evaluate(q), pose_patch.evaluate(q)):
        # Other flags (CMake's -O3, dagc.load's -march=native: FMA): the last bit.
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
    with pytest.raises(dagc.CompileError, match="no such library"):
        dagc.load(tmp_path / "libnone.so")
