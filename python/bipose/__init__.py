"""bipose: TP-GMM bimanual end-effector poses (docs/python.md).

Thin layer over the extension ``bipose._bipose``: the numbers come from the
same C++ code as the ``bipose`` command line and the firmware runtime.
"""
import json as _json
import os as _os
import re as _re
import tempfile as _tempfile

import numpy as _np

from ._bipose import Error, Model, Reproducer, UsageError, read_csv, status_name
from . import _bipose

__all__ = ["Error", "UsageError", "Model", "Reproducer", "evaluate", "read_csv", "schema", "status_name", "train", "train_generic",
           "train_poses"]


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


def _args(options):
    """Keyword options as the command line's arguments: name_x=v -> --name-x=v, True -> --name-x."""
    args = []
    for k, v in options.items():
        if v is True:
            args.append(_flag(k))
        elif v is False or v is None:
            continue
        else:
            args.append(_flag(k) + "=" + _value(v))
    return args


def _renamed(e, folder, rename=None):
    """The error e with the temporary folder's files named as the caller's arrays."""
    msg = str(e)
    if rename:
        msg = _re.sub(_re.escape(folder + _os.sep) + rename[0], rename[1], msg)
    msg = msg.replace(folder + _os.sep, "").replace(folder, "(the arrays)")
    return type(e)(msg)


def _model_out(subcommand, args, tmp, folder=None, rename=None):
    out = _os.path.join(tmp, "model.bpm")
    try:
        _bipose._run(subcommand, ["-o", out] + args)
    except Error as e:
        if folder is None:
            raise
        raise _renamed(e, folder, rename) from None
    with open(out, "rb") as f:
        return Model.from_bytes(f.read(), "model")


def _savetxt(path, a, header):
    # %.17g reads back as exactly the same doubles: the model is the CLI's on these numbers.
    _np.savetxt(path, a, fmt="%.17g", delimiter=",", header=header, comments="")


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
    args = _args(options) + (["--quiet"] if quiet else [])
    with _tempfile.TemporaryDirectory(prefix="bipose-train-") as tmp:
        if isinstance(data, (str, _os.PathLike)):
            return _model_out("train", args + ["--", _os.fspath(data)], tmp)
        folder = _os.path.join(tmp, "demos")
        _os.mkdir(folder)
        columns = schema()["columns"]["demo"]
        for i, d in enumerate(data):
            a = _np.asarray(d, dtype=_np.float64)
            if a.ndim != 2 or a.shape[1] != len(columns):
                raise ValueError("demonstration %d: expected an array of shape (N, %d)" % (i, len(columns)))
            _savetxt(_os.path.join(folder, "demo_%06d.csv" % i), a, ",".join(columns))
        # Name the arrays (demos[i]), not the temporary files.
        return _model_out("train", args + ["--", folder], tmp, folder,
                          (r"demo_(\d+)\.csv", lambda m: "demos[%d]" % int(m.group(1))))


def train_generic(samples, frames, names, quat=None, **options):
    """Trains a generic TP-GMM: ``bipose train --generic samples.csv frames.csv`` in process.

    samples: a list of arrays, one per demonstration, shape (N_d, D); column 0 the input (t).
    frames: per demonstration a list of P frames (A, b): A (D, D) and b (D,) for a static
      frame, or A (N_d, D, D) and b (N_d, D) for one per step (docs/data-formats.md).
    names: the D variable names (the model keeps them; 1..15 printable ASCII bytes).
    quat: the names of the w variable of each quaternion block [w, x, y, z] (``--quat``).
    options: the command line's (states, reg, ...), as for train().
    Errors name the files the arrays were written to (samples.csv:LINE:COLUMN, frames.csv:LINE).
    """
    options = dict(options)
    quiet = options.pop("quiet", True)
    names = list(names)
    D = len(names)
    if len(frames) != len(samples):
        raise ValueError("frames: one list of frames per demonstration (%d), got %d" % (len(samples), len(frames)))
    rows, frows = [], []
    for d, (x, fr) in enumerate(zip(samples, frames)):
        x = _np.asarray(x, dtype=_np.float64)
        if x.ndim != 2 or x.shape[1] != D:
            raise ValueError("samples[%d]: expected an array of shape (N, %d)" % (d, D))
        rows.append(_np.column_stack([_np.full(len(x), d, dtype=_np.float64), x]))
        for j, (A, b) in enumerate(fr):
            A, b = _np.asarray(A, dtype=_np.float64), _np.asarray(b, dtype=_np.float64)
            if A.shape == (D, D) and b.shape == (D,):
                frows.append(_np.r_[d, -1, j, A.ravel(), b])
            elif A.shape == (len(x), D, D) and b.shape == (len(x), D):
                for i in range(len(x)):
                    frows.append(_np.r_[d, i, j, A[i].ravel(), b[i]])
            else:
                raise ValueError("frames[%d][%d]: A (D, D) and b (D,), or A (N, D, D) and b (N, D), D = %d" % (d, j, D))
    fnames = ["demo", "step", "frame"] + ["A%d%d" % (r, c) if D <= 10 else "A%d_%d" % (r, c)
                                          for r in range(D) for c in range(D)] + ["b%d" % r for r in range(D)]
    args = _args(options) + (["--quiet"] if quiet else [])
    if quat:
        args.append("--quat=" + ",".join(quat))
    with _tempfile.TemporaryDirectory(prefix="bipose-train-") as tmp:
        sp, fp = _os.path.join(tmp, "samples.csv"), _os.path.join(tmp, "frames.csv")
        with open(sp, "w") as f:
            f.write(",".join(["demo"] + names) + "\n")
            for r in rows:
                for v in r:
                    f.write("%d,%s\n" % (int(v[0]), ",".join("%.17g" % x for x in v[1:])))
        with open(fp, "w") as f:
            f.write(",".join(fnames) + "\n")
            for v in frows:
                f.write("%d,%d,%d,%s\n" % (int(v[0]), int(v[1]), int(v[2]), ",".join("%.17g" % x for x in v[3:])))
        return _model_out("train", ["--generic"] + args + ["--", sp, fp], tmp, tmp)


def train_poses(folder, **options):
    """Trains a single-arm pose model from a folder of pose recordings: ``bipose train-poses``
    in process (options as the command line's: frames_from, align, resample, states, ...).
    What it prints (the training summary) is shown only with quiet=False."""
    options = dict(options)
    quiet = options.pop("quiet", True)
    with _tempfile.TemporaryDirectory(prefix="bipose-train-") as tmp:
        out = _os.path.join(tmp, "model.bpm")
        _, text = _bipose._run("train-poses", ["-o", out] + _args(options) + ["--", _os.fspath(folder)], True)
        if not quiet:
            print(text, end="")
        with open(out, "rb") as f:
            return Model.from_bytes(f.read(), "model")


def evaluate(folder, **options):
    """Leave-one-out over a folder of pose recordings: ``bipose evaluate --json`` in process,
    the same options as train_poses; returns the dictionary it prints."""
    _, text = _bipose._run("evaluate", _args(options) + ["--json", "--", _os.fspath(folder)], True)
    return _json.loads(text)
