import os
import shutil

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ACCEPTANCE = os.path.normpath(os.path.join(ROOT, "..", "shared", "acceptance"))


@pytest.fixture(scope="session")
def cache():
    """The tests' dagc.load cache, build/dagc-load-cache: shared by the test command's
    workers (a model is built by one of them, the others wait for it) and kept between
    runs (its keys change with dagc's sources, so a changed dagc is built again)."""
    d = os.path.join(ROOT, "build", "dagc-load-cache")
    os.makedirs(d, exist_ok=True)
    return d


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
