"""generated/ holds exactly what dagc generates for every model in models/, and the
files written from the dependency kinds (dagc/deps.py) are what it writes.

Fails with the unified diff when it is stale; `tools/update-generated` rewrites it.
"""

import os

from dagc import tree

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))


def test_generated_tree_is_fresh():
    expected = tree.expected_tree(os.path.join(ROOT, "models"))
    actual = tree.actual_tree(os.path.join(ROOT, "generated"))
    d = tree.diff(expected, actual)
    assert not d, ("generated/ is stale; run tools/update-generated. Diff (first 200 lines):\n"
                   + "\n".join(d.splitlines()[:200]))


def test_files_written_from_the_dependency_kinds_are_fresh():
    """runtime/src/dep_kinds.h and spec/ir.md's table of kinds match dagc/deps.py."""
    d = tree.diff(tree.expected_derived(ROOT), tree.actual_derived(ROOT))
    assert not d, "stale; run tools/update-generated. Diff:\n" + d


def test_every_model_has_generated_code():
    models = tree.model_files(os.path.join(ROOT, "models"))
    assert models, "models/ has no model"
    for path in models:
        rel = os.path.relpath(os.path.dirname(path), os.path.join(ROOT, "models"))
        gen_dir = os.path.join(ROOT, "generated", rel)
        assert os.path.isdir(gen_dir), f"no generated/{rel} for {path}"
