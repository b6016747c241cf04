"""What the plotting scripts share: the bipose Python package, where it is, and
the schema's column names by prefix."""
import os
import sys

ROOT = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))


def import_bipose():
    """The bipose package, installed or in the release build (build/release/python); None without it."""
    for path in (None, os.path.join(ROOT, "build", "release", "python")):
        if path:
            if not os.path.isdir(os.path.join(path, "bipose")):
                continue
            sys.path.insert(0, path)
        try:
            import bipose
            return bipose
        except ImportError:
            if path:
                sys.path.remove(path)
    return None


def names(columns, prefix):
    """The columns named prefix + one character (l_p: l_px, l_py, l_pz), in the schema's order."""
    return [c for c in columns if c.startswith(prefix) and len(c) == len(prefix) + 1]
