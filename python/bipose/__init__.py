"""bipose: TP-GMM bimanual end-effector poses (docs/python.md).

Thin layer over the extension ``bipose._bipose``: the numbers come from the
same C++ code as the ``bipose`` command line and the firmware runtime.
"""
import json as _json
import os as _os
import re as _re
import tempfile as _tempfile

import numpy as _np

from ._bipose import Error, Model, Reproducer, UsageError, status_name
from . import _bipose

__all__ = ["Error", "UsageError", "Model", "Reproducer", "schema", "status_name", "train"]


def schema():
    """The dictionary ``bipose schema --json`` prints (same builder)."""
    return _json.loads(_bipose.schema_json())


def _flag(name):
    return "--" + name.replace("_", "-")


def _value(v):
    if isinstance(v, (list, tuple, _np.ndarray)):
        return ",".join(_value(x) for x in v)
    if isinstance(v, float):
        return repr(v)  # the shortest text that reads back as exactly v
    return str(v)


def train(data, **options):
    """Trains a bimanual model: ``bipose train`` in process, same defaults and refusals.

    data: a folder of demonstration CSV files, or a list of arrays (one per
    demonstration, shape (N, 22): the columns of ``schema()["columns"]["demo"]``).
    options: the command line's, with ``_`` for ``-`` (states=6, frames=1,
    reg=1e-4, kp_left=(30, 30, 30), compat="pbdlib", quiet=False, ...).
    Progress lines are off unless quiet=False; warnings go to stderr as with the CLI.
    Returns a Model. Errors raise UsageError / Error with the CLI's message.
    """
    options = dict(options)
    quiet = options.pop("quiet", True)
    args = []
    for k, v in options.items():
        if v is True:
            args.append(_flag(k))
        elif v is False or v is None:
            continue
        else:
            args.append(_flag(k) + "=" + _value(v))
    if quiet:
        args.append("--quiet")
    with _tempfile.TemporaryDirectory(prefix="bipose-train-") as tmp:
        if isinstance(data, (str, _os.PathLike)):
            folder = _os.fspath(data)
        else:
            folder = _os.path.join(tmp, "demos")
            _os.mkdir(folder)
            header = ",".join(schema()["columns"]["demo"])
            width = len(schema()["columns"]["demo"])
            for i, d in enumerate(data):
                a = _np.asarray(d, dtype=_np.float64)
                if a.ndim != 2 or a.shape[1] != width:
                    raise ValueError("demonstration %d: expected an array of shape (N, %d)" % (i, width))
                # %.17g reads back as exactly the same doubles: the model is the CLI's on these numbers.
                _np.savetxt(_os.path.join(folder, "demo_%06d.csv" % i), a, fmt="%.17g", delimiter=",",
                            header=header, comments="")
        out = _os.path.join(tmp, "model.bpm")
        try:
            _bipose._run("train", ["-o", out] + args + ["--", folder])
        except Error as e:
            if folder == data:
                raise
            # Name the arrays (demos[i]), not the temporary files.
            msg = _re.sub(_re.escape(folder + _os.sep) + r"demo_(\d+)\.csv",
                          lambda m: "demos[%d]" % int(m.group(1)), str(e)).replace(folder, "(the arrays)")
            raise type(e)(msg) from None
        with open(out, "rb") as f:
            return Model.from_bytes(f.read(), "model")
