"""dagc: a compiler of .dag deformable models, and the models as Python functions.

    import dagc
    face = dagc.load("models/face/face.dag")
    p, J = face.evaluate(face.defaults)

The library (dagc.pymodel, spec/python.md) is imported on first use, so that the
`dagc` command does not load numpy and the native part.
"""

_LIBRARY = ("load", "load_ir", "Model", "Param", "Prepared", "CompileError", "cache_dir")

__all__ = list(_LIBRARY)


def __getattr__(name):
    if name in _LIBRARY:
        from . import pymodel
        return getattr(pymodel, name)
    raise AttributeError(f"module 'dagc' has no attribute '{name}'")


def __dir__():
    return sorted(list(globals()) + list(_LIBRARY))
