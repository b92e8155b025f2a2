"""Rules of the build files (issue 10), checked on the files themselves: the project's
warning flags are written once, in the dag_warnings target, and no include() of the
project's own files is OPTIONAL (a missing file is an error, not a smaller build)."""
import os
import re

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SKIP = {".git", ".venv", "build", "build-asan", "generated", "__pycache__"}


def cmake_files():
    for dirpath, dirnames, filenames in os.walk(ROOT):
        dirnames[:] = sorted(d for d in dirnames if d not in SKIP and not d.startswith("."))
        for f in sorted(filenames):
            if f == "CMakeLists.txt" or f.endswith((".cmake", ".cmake.in")):
                path = os.path.join(dirpath, f)
                # Without comments: they may name what they forbid.
                text = re.sub(r"#[^\n]*", "", open(path, encoding="utf-8").read())
                yield os.path.relpath(path, ROOT), text


def test_the_build_files_are_found():
    names = [p for p, _ in cmake_files()]
    assert "CMakeLists.txt" in names and "cmake/DagcModel.cmake" in names, names


def test_no_optional_includes():
    found = [(p, m.group(0)) for p, text in cmake_files()
             for m in re.finditer(r"\binclude\s*\([^)]*\bOPTIONAL\b[^)]*\)", text, re.I)]
    assert not found, found


def test_warning_flags_only_in_dag_warnings():
    found = [(p, m.group(0)) for p, text in cmake_files()
             for m in re.finditer(r"-W(all|extra|error|pedantic)\b", text)]
    assert found == [("CMakeLists.txt", "-Wall"), ("CMakeLists.txt", "-Wextra")], found
    top = dict(cmake_files())["CMakeLists.txt"]
    assert re.search(r"target_compile_options\(dag_warnings INTERFACE -Wall -Wextra\)", top)
    assert "CMAKE_CXX_FLAGS" not in top.replace("CMAKE_CXX_FLAGS_DEBUG", "")
