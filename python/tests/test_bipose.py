"""The Python package against the command line: same schema, same model dict,
same model bytes from training, the runtime's batch equal to its ticks bit for
bit and to `bipose regress` within the runtime's tolerance."""
import glob
import json
import os

import numpy as np
import pytest

import bipose
from conftest import TRAIN_ARGS, run


def demo_arrays(work):
    return [np.loadtxt(f, delimiter=",", skiprows=1) for f in sorted(glob.glob(str(work / "demos" / "*.csv")))]


def test_schema_is_the_clis(cli):
    assert bipose.schema() == json.loads(run(cli, "schema", "--json").stdout)
    assert bipose._bipose.schema_json() == run(cli, "schema", "--json").stdout


def test_info_is_inspect_json(cli, work):
    m = bipose.Model.load(str(work / "model.bpm"))
    assert m.info() == json.loads(run(cli, "inspect", "model.bpm", "--json", cwd=work).stdout)
    assert m.frame_relevance() == json.loads(run(cli, "inspect", "model.bpm", "--frame-relevance", "json", cwd=work).stdout)
    assert (m.D, m.K, m.P) == (15, 4, 2)


def test_bytes_save_roundtrip(work, tmp_path):
    raw = (work / "model.bpm").read_bytes()
    m = bipose.Model.from_bytes(raw)
    assert m.bytes() == raw
    m.save(str(tmp_path / "copy.bpm"))
    assert (tmp_path / "copy.bpm").read_bytes() == raw
    with pytest.raises(bipose.Error, match="not a valid bipose model"):
        bipose.Model.from_bytes(raw[:100], "cut.bpm")


def test_train_from_folder_and_arrays_is_bipose_train(work):
    raw = (work / "model.bpm").read_bytes()
    opts = dict(states=4)  # TRAIN_ARGS's options
    assert "--states" in TRAIN_ARGS
    assert bipose.train(str(work / "demos"), **opts).bytes() == raw
    assert bipose.train(demo_arrays(work), **opts).bytes() == raw


def test_train_errors_are_the_clis(cli, work):
    r = run(cli, "train", "demos", "-o", "x.bpm", "--states", "0", cwd=work)
    with pytest.raises(bipose.UsageError) as e:
        bipose.train(str(work / "demos"), states=0)
    assert str(e.value) == r.stderr.strip()
    bad = demo_arrays(work)
    bad[1][5, 4] = 2.0  # l_qw: a quaternion far from unit norm
    with pytest.raises(bipose.Error, match=r"^bipose train: demos\[1\]:7:5: quaternion l_q has norm"):
        bipose.train(bad, states=4)


@pytest.mark.parametrize("precision,order", [("double", "product_then_gmr"), ("double", "gmr_then_product"),
                                             ("float", "product_then_gmr"), ("fixed", "gmr_then_product")])
def test_batch_equals_ticks_bit_for_bit(work, precision, order):
    m = bipose.Model.load(str(work / "model.bpm"))
    poses = demo_arrays(work)[0]
    vel = np.sin(np.arange(poses.shape[0] * 12, dtype=float)).reshape(-1, 12) * 0.1
    r = bipose.Reproducer(m, precision, order)
    att, acc, st = r.reproduce(poses, vel)
    assert att.shape == (len(poses), 14) and acc.shape == (len(poses), 12) and st.dtype == np.uint8
    assert set(bipose.status_name(int(s)) for s in st) <= {"ok", "time_clamped"}
    r.reset()
    for i in range(len(poses)):
        s, a, c = r.tick(poses[i, 0], np.r_[poses[i, 1:8], vel[i, :6]], np.r_[poses[i, 8:15], vel[i, 6:]],
                         poses[i, 15:22])
        assert s == bipose.status_name(int(st[i]))
        assert np.array_equal(a, att[i]) and np.array_equal(c, acc[i])


@pytest.mark.parametrize("order", ["product-then-gmr", "gmr-then-product"])
def test_batch_is_bipose_regress(cli, work, order):
    # The runtime's promise (tests/runtime/test_roundtrip.cpp): 1e-12 of the host reproduction in double.
    demo = sorted(glob.glob(str(work / "demos" / "*.csv")))[0]
    out = work / ("regress_%s.csv" % order)
    assert run(cli, "regress", "model.bpm", "--poses", demo, "--order", order, "-o", str(out), cwd=work).returncode == 0
    reg = np.loadtxt(out, delimiter=",", skiprows=1)
    att, _, st = bipose.Reproducer(bipose.Model.load(str(work / "model.bpm")), "double", order).reproduce(
        np.loadtxt(demo, delimiter=",", skiprows=1))
    assert np.all(st == 0)
    assert np.abs(att - reg[:, 1:]).max() <= 1e-12


def test_reproducer_refusals(work):
    m = bipose.Model.load(str(work / "model.bpm"))
    with pytest.raises(bipose.Error, match="unsupported_order"):
        bipose.Reproducer(m, "fixed", "product_then_gmr")
    with pytest.raises(ValueError):
        bipose.Reproducer(m, "half")
    with pytest.raises(ValueError):
        bipose.Reproducer(m).reproduce(np.zeros((3, 5)))


def test_batch_is_the_runtime_in_the_plant(cli, work):
    # bipose sim runs the double runtime in the closed loop and logs what each tick was given
    # (poses to 12 digits, quaternions to 17) and gave (attractors to 9 significant digits,
    # port/sim/src/reproduction.cpp): the batch on the logged poses gives those attractors
    # to the digits logged.
    if run(cli, "sim", "--help").returncode != 0:
        pytest.skip("bipose built without the simulation")
    assert run(cli, "sim", "model.bpm", "-o", "sim.csv", "--duration", "1", "--quiet", cwd=work).returncode == 0
    log = bipose.read_csv(str(work / "sim.csv"))
    cols = bipose.schema()["columns"]
    att, _, st = bipose.Reproducer(bipose.Model.load(str(work / "model.bpm"))).reproduce(
        np.column_stack([log[c] for c in cols["demo"]]))
    logged = np.column_stack([log[c] for c in cols["attractor"][1:]])
    assert [bipose.status_name(int(s)) for s in st] == list(log["status"])
    # Half a unit in the 9th significant digit, plus what the poses' 12 digits move the input by.
    half = 0.5 * 10.0 ** (np.floor(np.log10(np.maximum(np.abs(logged), 1e-300))) - 8)
    assert np.all(np.abs(att - logged) <= half + 1e-11)
