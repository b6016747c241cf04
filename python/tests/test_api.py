"""The rest of the API against the command line: tick with out= arrays and the
covariance, the gain profile, generic models from arrays (quaternion blocks),
pose models and leave-one-out evaluation."""
import json

import numpy as np
import pytest

import bipose
from conftest import run
from test_bipose import demo_arrays


def tick_args(poses, vel, i):
    return (poses[i, 0], np.r_[poses[i, 1:8], vel[i, :6]], np.r_[poses[i, 8:15], vel[i, 6:]], poses[i, 15:22])


@pytest.fixture(scope="module")
def trace(work):
    poses = demo_arrays(work)[0]
    vel = np.cos(np.arange(poses.shape[0] * 12, dtype=float)).reshape(-1, 12) * 0.1
    return poses, vel


@pytest.mark.parametrize("precision", ["double", "float", "fixed"])
def test_tick_out_arrays_are_written_in_place(work, trace, precision):
    m = bipose.Model.load(str(work / "model.bpm"))
    poses, vel = trace
    a, b = bipose.Reproducer(m, precision), bipose.Reproducer(m, precision)
    out = (np.empty(14), np.empty(12))
    for i in range(0, len(poses), 7):
        s1, att, acc = a.tick(*tick_args(poses, vel, i))
        s2, att2, acc2 = b.tick(*tick_args(poses, vel, i), out=out)
        assert s1 == s2 and att2 is out[0] and acc2 is out[1]
        assert np.array_equal(att, att2) and np.array_equal(acc, acc2)
    # Strided views, float32 and lists are converted (the same values); a wrong output array is refused.
    t, l, r, o = tick_args(poses, vel, 3)
    o32 = o.astype(np.float32)
    ref = bipose.Reproducer(m, precision).tick(t, l, r, o32.astype(np.float64))
    alt = bipose.Reproducer(m, precision).tick(t, np.repeat(l, 2)[::2], list(r), o32)
    assert ref[0] == alt[0] and np.array_equal(ref[1], alt[1]) and np.array_equal(ref[2], alt[2])
    s, att, _ = bipose.Reproducer(m, precision).tick(*[list(x) if i else x for i, x in enumerate(tick_args(poses, vel, 0))])
    assert s == "ok"
    with pytest.raises(ValueError, match="out\\[0\\]"):
        a.tick(*tick_args(poses, vel, 0), out=(np.empty(14, dtype=np.float32), np.empty(12)))
    with pytest.raises(ValueError, match="out\\[1\\]"):
        a.tick(*tick_args(poses, vel, 0), out=(np.empty(14), np.empty(13)))


@pytest.mark.parametrize("precision,order", [("double", "product_then_gmr"), ("double", "gmr_then_product"),
                                             ("float", "product_then_gmr"), ("float", "gmr_then_product")])
def test_covariance_from_tick_and_batch(work, trace, precision, order):
    m = bipose.Model.load(str(work / "model.bpm"))
    poses, vel = trace
    att, acc, st = bipose.Reproducer(m, precision, order).reproduce(poses, vel)
    att_c, acc_c, st_c, cov = bipose.Reproducer(m, precision, order).reproduce(poses, vel, covariance=True)
    # Asking for the covariance changes no output bit.
    assert np.array_equal(att, att_c) and np.array_equal(acc, acc_c) and np.array_equal(st, st_c)
    n = len(poses)
    assert cov["pos"].shape == (n, 2, 3, 3) and cov["quat"].shape == (n, 2, 4, 4) and cov["rot"].shape == (n, 2, 3, 3)
    for k in ("pos", "quat", "rot"):
        c = cov[k]
        assert np.all(np.isfinite(c)) and np.array_equal(c, np.swapaxes(c, -1, -2))
        assert np.all(np.linalg.eigvalsh(c) > -1e-12 * np.abs(c).max())
    # The single tick gives the same bits, in new arrays or in out= arrays.
    r, r2 = bipose.Reproducer(m, precision, order), bipose.Reproducer(m, precision, order)
    out = (np.empty(14), np.empty(12), np.empty((2, 34)))
    for i in range(n):
        s, a, c, v = r.tick(*tick_args(poses, vel, i), covariance=True)
        r2.tick(*tick_args(poses, vel, i), out=out, covariance=True)
        assert s == bipose.status_name(int(st[i])) and np.array_equal(a, att[i]) and np.array_equal(c, acc[i])
        assert np.array_equal(v, out[2])
        assert np.array_equal(v[:, :9].reshape(2, 3, 3), cov["pos"][i])
        assert np.array_equal(v[:, 9:25].reshape(2, 4, 4), cov["quat"][i])
        assert np.array_equal(v[:, 25:].reshape(2, 3, 3), cov["rot"][i])
    with pytest.raises(ValueError, match="fixed-point"):
        bipose.Reproducer(m, "fixed").reproduce(poses, vel, covariance=True)


@pytest.mark.parametrize("step", ["0.05", "0.01", "0.3"])
def test_gain_profile_is_inspect(cli, work, step):
    m = bipose.Model.load(str(work / "model.bpm"))
    text = run(cli, "inspect", "model.bpm", "--gain-profile", "csv", "--step", step, cwd=work).stdout
    assert m.gain_profile_csv(float(step)) == text
    g = m.gain_profile(float(step))
    lines = text.splitlines()
    assert lines[0].split(",") == ["t"] + g["columns"] + ["gain_source"]
    rows = [ln.split(",") for ln in lines[1:]]
    assert g["stiffness"].shape == (len(rows), 12) and g["source"] == [r[-1] for r in rows]
    assert np.allclose(g["stiffness"], np.array([[float(x) for x in r[1:13]] for r in rows], dtype=float),
                       rtol=5e-6, atol=0)
    r = run(cli, "inspect", "model.bpm", "--gain-profile", "csv", "--step", "2", cwd=work)
    with pytest.raises(bipose.Error) as e:
        m.gain_profile(2.0)
    assert r.stderr.strip() == "bipose inspect: " + str(e.value).replace(str(work) + "/", "")


def quat_mul_matrix(q):
    """L(q): L(q) p = q * p, quaternions [w, x, y, z]."""
    w, x, y, z = q
    return np.array([[w, -x, -y, -z], [x, w, -z, y], [y, z, w, -x], [z, -y, x, w]])


def generic_pose_data(n=40, demos=3):
    """A position and a quaternion block (D = 8: t, x, y, z, qw, qx, qy, qz) in two static
    frames per demonstration (A = blkdiag(1, R, L(q_R)), b on the position only)."""
    t = np.linspace(0.0, 1.0, n)
    samples, frames = [], []
    for d in range(demos):
        fr = []
        for j in range(2):
            a = 0.3 * d + 0.9 * j
            qR = np.array([np.cos(a / 2), 0.0, 0.0, np.sin(a / 2)])
            R = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
            A = np.eye(8)
            A[1:4, 1:4], A[4:8, 4:8] = R, quat_mul_matrix(qR)
            b = np.zeros(8)
            b[1:4] = [0.2 * d, -0.1 * j, 0.05 * d * j]
            fr.append((A, b))
        local = np.column_stack([t, 0.3 * t, 0.1 * np.sin(3 * t), 0.05 + 0.01 * d * t])
        ql = np.column_stack([np.cos(0.25 * t), np.sin(0.25 * t), 0 * t, 0 * t])
        A0, b0 = fr[0]
        x = np.column_stack([t, local[:, 1:] @ A0[1:4, 1:4].T + b0[1:4], ql @ A0[4:8, 4:8].T])
        samples.append(x)
        frames.append(fr)
    return samples, frames, ["t", "x", "y", "z", "qw", "qx", "qy", "qz"]


def write_generic(folder, samples, frames, names):
    D = len(names)
    with open(folder / "samples.csv", "w") as f:
        f.write(",".join(["demo"] + names) + "\n")
        for d, x in enumerate(samples):
            for row in x:
                f.write("%d,%s\n" % (d, ",".join(repr(float(v)) for v in row)))
    with open(folder / "frames.csv", "w") as f:
        f.write(",".join(["demo", "step", "frame"] + ["A%d%d" % (r, c) for r in range(D) for c in range(D)] +
                         ["b%d" % r for r in range(D)]) + "\n")
        for d, fr in enumerate(frames):
            for j, (A, b) in enumerate(fr):
                f.write("%d,-1,%d,%s\n" % (d, j, ",".join(repr(float(v)) for v in np.r_[A.ravel(), b])))


def test_train_generic_is_bipose_train_generic(cli, tmp_path):
    samples, frames, names = generic_pose_data()
    write_generic(tmp_path, samples, frames, names)
    r = run(cli, "train", "--generic", "samples.csv", "frames.csv", "--quat", "qw", "--states", "3", "--quiet",
            "-o", "g.bpm", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    m = bipose.train_generic(samples, frames, names, quat=["qw"], states=3)
    assert m.bytes() == (tmp_path / "g.bpm").read_bytes()
    info = m.info()
    assert info["schema"] == "generic" and info["vars"] == names and info["quat_start"] == [4]
    # Per-step frames give the same model as the static ones they repeat.
    steps = [[(np.repeat(A[None], len(x), 0), np.repeat(b[None], len(x), 0)) for A, b in fr]
             for x, fr in zip(samples, frames)]
    assert bipose.train_generic(samples, steps, names, quat=["qw"], states=3).bytes() == m.bytes()
    # Refusals are the CLI's, with the same file names.
    samples[1] = samples[1].copy()
    samples[1][5, 4] = 1.5
    write_generic(tmp_path, samples, frames, names)
    r = run(cli, "train", "--generic", "samples.csv", "frames.csv", "--quat", "qw", "--states", "3", "--quiet",
            "-o", "g.bpm", cwd=tmp_path)
    with pytest.raises(bipose.Error) as e:
        bipose.train_generic(samples, frames, names, quat=["qw"], states=3)
    assert r.returncode != 0 and str(e.value) == r.stderr.strip()
    with pytest.raises(bipose.UsageError) as e:
        bipose.train_generic(samples, frames, names, quat=["qw"], states=0)


def pose_recordings(folder, count=4, n=80):
    """Single-arm pose recordings (t, p, q) of one reach from different starts."""
    folder.mkdir()
    t = np.linspace(0.0, 2.0, n)
    for d in range(count):
        s = t / t[-1]
        p = np.column_stack([0.4 + 0.05 * d + 0.2 * s, -0.1 + 0.03 * d * (1 - s), 0.3 + 0.1 * np.sin(np.pi * s)])
        a = 0.2 * d * (1 - s) + 0.4 * s
        q = np.column_stack([np.cos(a / 2), 0 * s, np.sin(a / 2), 0 * s])
        np.savetxt(folder / ("rec_%d.csv" % d), np.column_stack([t, p, q]), fmt="%.17g", delimiter=",",
                   header="t,px,py,pz,qw,qx,qy,qz", comments="")


def test_train_poses_and_evaluate_are_the_clis(cli, tmp_path):
    recs = tmp_path / "recs"
    pose_recordings(recs)
    r = run(cli, "train-poses", str(recs), "--states", "3", "-o", str(tmp_path / "p.bpm"))
    assert r.returncode == 0, r.stderr
    assert bipose.train_poses(str(recs), states=3).bytes() == (tmp_path / "p.bpm").read_bytes()
    r = run(cli, "evaluate", str(recs), "--states", "3", "--json")
    assert r.returncode == 0, r.stderr
    assert bipose.evaluate(str(recs), states=3) == json.loads(r.stdout)
    r = run(cli, "evaluate", str(recs), "--states", "3", "--align", "bogus")
    with pytest.raises(bipose.UsageError) as e:
        bipose.evaluate(str(recs), states=3, align="bogus")
    assert str(e.value) == r.stderr.strip().splitlines()[0]


def test_read_csv_is_the_tools_reader(work, tmp_path):
    demo = sorted((work / "demos").glob("*.csv"))[0]
    d = bipose.read_csv(str(demo))
    assert list(d) == bipose.schema()["columns"]["demo"]
    assert np.array_equal(np.column_stack(list(d.values())), np.loadtxt(demo, delimiter=",", skiprows=1))
    (tmp_path / "w.csv").write_text("t,x,status\n0,1.5,ok\n0.1,2,time_clamped\n")
    w = bipose.read_csv(str(tmp_path / "w.csv"))
    assert w["x"].dtype == np.float64 and list(w["status"]) == ["ok", "time_clamped"]
    (tmp_path / "r.csv").write_text("t,x\n0,1\n0.1\n")
    with pytest.raises(bipose.Error, match="r.csv:3"):
        bipose.read_csv(str(tmp_path / "r.csv"))


@pytest.mark.parametrize("order", ["product-then-gmr", "gmr-then-product"])
def test_regress_is_bipose_regress(cli, work, tmp_path, order):
    # Bimanual: --poses.
    demo = sorted((work / "demos").glob("*.csv"))[0]
    assert run(cli, "regress", "model.bpm", "--poses", str(demo), "--order", order, "-o", str(tmp_path / "b.csv"),
               cwd=work).returncode == 0
    got = bipose.regress(bipose.Model.load(str(work / "model.bpm")), poses=np.loadtxt(demo, delimiter=",", skiprows=1),
                         order=order)
    want = bipose.read_csv(str(tmp_path / "b.csv"))
    assert list(got) == list(want) and all(np.array_equal(got[k], want[k]) for k in want)
    # Generic: --input and --frames (the training frames of demonstration 1, static).
    samples, frames, names = generic_pose_data()
    write_generic(tmp_path, samples, frames, names)
    assert run(cli, "train", "--generic", "samples.csv", "frames.csv", "--quat", "qw", "--states", "3", "--quiet",
               "-o", "g.bpm", cwd=tmp_path).returncode == 0
    x = samples[1][:, 0]
    np.savetxt(tmp_path / "in.csv", x[:, None], fmt="%.17g", header="t", comments="")
    with open(tmp_path / "rf.csv", "w") as f:
        f.write(",".join(["step", "frame"] + ["A%d%d" % (r, c) for r in range(8) for c in range(8)] +
                         ["b%d" % r for r in range(8)]) + "\n")
        for j, (A, b) in enumerate(frames[1]):
            f.write("-1,%d,%s\n" % (j, ",".join(repr(float(v)) for v in np.r_[A.ravel(), b])))
    r = run(cli, "regress", "g.bpm", "--input", "in.csv", "--frames", "rf.csv", "--order", order, "-o", "g.csv",
            cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    got = bipose.regress(bipose.Model.load(str(tmp_path / "g.bpm")), input=x, frames=frames[1], order=order)
    want = bipose.read_csv(str(tmp_path / "g.csv"))
    assert list(got) == names and all(np.array_equal(got[k], want[k]) for k in want)
    r = run(cli, "regress", "g.bpm", "--input", "in.csv", "--frames", "rf.csv", "--order", "sideways", cwd=tmp_path)
    with pytest.raises(bipose.Error) as e:
        bipose.regress(bipose.Model.load(str(tmp_path / "g.bpm")), input=x, frames=frames[1], order="sideways")
    assert r.returncode != 0 and str(e.value) == r.stderr.strip()
