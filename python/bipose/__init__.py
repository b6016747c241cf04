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

__all__ = ["Error", "UsageError", "Model", "Reproducer", "evaluate", "read_csv", "regress", "schema", "status_name",
           "train", "train_generic", "train_poses"]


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


def _frame_columns(D):
    """frames.csv's A and b columns (by name for D <= 10, read by position above)."""
    return (["A%d%d" % (r, c) if D <= 10 else "A%d_%d" % (r, c) for r in range(D) for c in range(D)] +
            ["b%d" % r for r in range(D)])


def _frame_rows(fr, D, n, what):
    """(step, frame, A.., b..) rows of P frames (A, b): static (step -1) or one per step."""
    rows = []
    for j, (A, b) in enumerate(fr):
        A, b = _np.asarray(A, dtype=_np.float64), _np.asarray(b, dtype=_np.float64)
        if A.shape == (D, D) and b.shape == (D,):
            rows.append(_np.r_[-1, j, A.ravel(), b])
        elif A.shape == (n, D, D) and b.shape == (n, D):
            rows.extend(_np.r_[i, j, A[i].ravel(), b[i]] for i in range(n))
        else:
            raise ValueError("%s[%d]: A (D, D) and b (D,), or A (N, D, D) and b (N, D), D = %d" % (what, j, D))
    return rows


def _write_rows(f, rows, ints):
    for v in rows:
        f.write(",".join(["%d" % int(x) for x in v[:ints]] + ["%.17g" % x for x in v[ints:]]) + "\n")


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
        rows.extend(_np.r_[d, v] for v in x)
        frows.extend(_np.r_[d, r] for r in _frame_rows(fr, D, len(x), "frames[%d]" % d))
    args = _args(options) + (["--quiet"] if quiet else [])
    if quat:
        args.append("--quat=" + ",".join(quat))
    with _tempfile.TemporaryDirectory(prefix="bipose-train-") as tmp:
        sp, fp = _os.path.join(tmp, "samples.csv"), _os.path.join(tmp, "frames.csv")
        with open(sp, "w") as f:
            f.write(",".join(["demo"] + names) + "\n")
            _write_rows(f, rows, 1)
        with open(fp, "w") as f:
            f.write(",".join(["demo", "step", "frame"] + _frame_columns(D)) + "\n")
            _write_rows(f, frows, 3)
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


def regress(model, poses=None, input=None, frames=None, **options):
    """Open-loop GMR of a model: ``bipose regress`` in process; returns read_csv of what it writes.

    Bimanual model: poses (N, 22), the demonstration columns (``--poses``). Generic model:
    input (N,) the GMR input and frames P pairs (A, b), static (D, D), (D,) or per row
    (N, D, D), (N, D) (``--input``, ``--frames``). options: the command line's (order,
    compat, raw_quat_norms, ...). Errors name the files the arrays were written to.
    """
    info = model.info()
    with _tempfile.TemporaryDirectory(prefix="bipose-regress-") as tmp:
        mp, out = _os.path.join(tmp, "model.bpm"), _os.path.join(tmp, "regress.csv")
        model.save(mp)
        args = ["-o", out] + _args(options)
        if poses is not None:
            columns = schema()["columns"]["demo"]
            a = _np.asarray(poses, dtype=_np.float64)
            if a.ndim != 2 or a.shape[1] != len(columns):
                raise ValueError("poses: expected an array of shape (N, %d)" % len(columns))
            pp = _os.path.join(tmp, "poses.csv")
            _savetxt(pp, a, ",".join(columns))
            args += ["--poses", pp]
        if input is not None or frames is not None:
            D = info["D"]
            x = _np.asarray(input, dtype=_np.float64).ravel()
            ip, fp = _os.path.join(tmp, "input.csv"), _os.path.join(tmp, "frames.csv")
            _savetxt(ip, x[:, None], info["vars"][0])
            with open(fp, "w") as f:
                f.write(",".join(["step", "frame"] + _frame_columns(D)) + "\n")
                _write_rows(f, _frame_rows(frames, D, len(x), "frames"), 2)
            args += ["--input", ip, "--frames", fp]
        try:
            _bipose._run("regress", args + ["--", mp])
        except Error as e:
            raise _renamed(e, tmp) from None
        return read_csv(out)
