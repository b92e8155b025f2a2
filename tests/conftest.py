import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARED = os.path.normpath(os.path.join(ROOT, "..", "shared"))
ACCEPTANCE = os.path.join(SHARED, "acceptance")
DAGC = os.path.join(ROOT, ".venv", "bin", "dagc")

if ROOT not in sys.path:
    sys.path.insert(0, ROOT)
