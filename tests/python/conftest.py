import os
import shutil

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ACCEPTANCE = os.path.normpath(os.path.join(ROOT, "..", "shared", "acceptance"))


@pytest.fixture(scope="session")
def cache(tmp_path_factory):
    """One dagc.load cache for the session: each model is built once."""
    return str(tmp_path_factory.mktemp("dagc-cache"))


@pytest.fixture(scope="session")
def pose_patch_dir(tmp_path_factory):
    """A copy of the acceptance model pose_patch (mesh, region weights, a pose) that a
    test may edit."""
    d = tmp_path_factory.mktemp("pose_patch")
    for f in ("pose_patch.dag", "patch.obj", "patch_regions.csv"):
        shutil.copy(os.path.join(ACCEPTANCE, "models", f), d / f)
    return d


@pytest.fixture(scope="session")
def pose_patch(cache, pose_patch_dir):
    import dagc
    return dagc.load(pose_patch_dir / "pose_patch.dag", cache=cache)


@pytest.fixture(scope="session")
def pose_patch_ir(pose_patch_dir):
    from dagc.frontend import load_model
    return load_model(str(pose_patch_dir / "pose_patch.dag"))


@pytest.fixture(scope="session")
def face(cache):
    import dagc
    return dagc.load(os.path.join(ROOT, "models", "face", "face.dag"), cache=cache)
