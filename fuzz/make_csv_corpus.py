#!/usr/bin/env python3
"""Writes the committed CSV seed corpora of fuzz_bimanual_csv and fuzz_generic_csv
(small valid files and a few near-misses) and the file layouts of fuzz_cli_files
(demonstrations from here, a model file from corpus/model_file/). Deterministic. Usage:
    python3 fuzz/make_csv_corpus.py fuzz/corpus
"""
import math
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tools", "scripts"))
from experiments import DEMO_COLUMNS as COLS  # noqa: E402  (the one column list)


def quat(angle, axis):
    n = math.sqrt(sum(a * a for a in axis))
    s = math.sin(angle / 2) / n
    return [math.cos(angle / 2)] + [a * s for a in axis]


def demo_rows(n, dt=0.01, flip=False, t0=0.0):
    rows = []
    for i in range(n):
        t = t0 + i * dt
        ql = quat(0.3 + 0.2 * math.sin(t), (0.2, 1.0, 0.1))
        qr = quat(-0.4 + 0.1 * t, (1.0, 0.0, 0.3))
        qo = quat(0.25, (0.0, 0.0, 1.0))
        if flip and i % 2:
            ql = [-c for c in ql]
        rows.append([t, 0.5 + 0.1 * math.sin(t), 0.3, 0.2] + ql + [0.5, -0.3, 0.2 + 0.05 * t] + qr +
                    [0.8, 0.0, -0.5] + qo)
    return rows


def fmt(v):
    return repr(float(v)) if isinstance(v, float) else str(v)


def csv(header, rows, nl="\n"):
    return nl.join([",".join(header)] + [",".join(fmt(v) for v in r) for r in rows]) + nl


def write(path, text):
    with open(path, "w", newline="") as f:
        f.write(text)


def main(out):
    b = os.path.join(out, "bimanual_csv")
    g = os.path.join(out, "generic_csv")
    os.makedirs(b, exist_ok=True)
    os.makedirs(g, exist_ok=True)
    write(os.path.join(b, "demo_5rows.csv"), csv(COLS, demo_rows(5)))
    write(os.path.join(b, "demo_1row.csv"), csv(COLS, demo_rows(1)))
    write(os.path.join(b, "demo_crlf_flipped.csv"), csv(COLS, demo_rows(4, flip=True), nl="\r\n"))
    extra = COLS[::-1] + ["note"]
    rows = [list(reversed(r)) + [7] for r in demo_rows(3, dt=0.001, t0=12.5)]
    write(os.path.join(b, "demo_reordered_extra.csv"), csv(extra, rows))
    rows = demo_rows(3)
    rows[1][4] *= 1.0005  # within the renormalisation tolerance
    write(os.path.join(b, "demo_renorm.csv"), csv(COLS, rows))
    rows = demo_rows(4)
    rows[2][0] = rows[1][0]  # t not strictly increasing
    write(os.path.join(b, "bad_time.csv"), csv(COLS, rows))

    # Generic: D = 3 (t, x1, x2), two demos, static and per-step frames.
    s_rows = []
    for d in range(2):
        for i in range(4):
            t = 0.1 * (i + 1)
            s_rows.append([d, t, round(math.sin(t + d), 6), round(math.cos(t), 6)])
    samples = csv(["demo", "t", "x1", "x2"], s_rows)
    fh = ["demo", "step", "frame"] + ["A%d%d" % (r, c) for r in range(3) for c in range(3)] + ["b0", "b1", "b2"]
    f_rows = [[0, -1, 0, 1, 0, 0, 0, 0.5, 0, 0, 0, 0.5, 0, -0.8, -0.8],
              [1, -1, 0, 1, 0, 0, 0, 0, 1, 0, -1, 0, 0, 0.1, 0.2]]
    for i in range(4):
        f_rows.append([0, i, 1, 1, 0, 0, 0, 1, 0.1 * i, 0, 0, 1, 0, 0, 0])
        f_rows.append([1, i, 1, 1, 0, 0, 0, 2, 0, 0, 0, 2, 0, 0.3, 0])
    frames = csv(fh, f_rows)
    r_in = csv(["t"], [[0.1], [0.2], [0.3]])
    rh = ["step", "frame"] + fh[3:]
    r_fr = csv(rh, [[-1, 0, 1, 0, 0, 0, 0.5, 0, 0, 0, 0.5, 0, -0.8, -0.8],
                    [-1, 1, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0]])
    sep = "%%\n"
    write(os.path.join(g, "d3_p2_full.txt"), samples + sep + frames + sep + r_in + sep + r_fr)
    # D = 2, one demo, one static frame, repro with per-step frames.
    s2 = csv(["demo", "t", "y"], [[5, 0.0, 1.0], [5, 0.5, 2.0], [5, 1.0, 1.5]])
    f2 = csv(["demo", "step", "frame", "A00", "A01", "A10", "A11", "b0", "b1"], [[5, -1, 0, 1, 0, 0, 2, 0, 1]])
    r2 = csv(["t"], [[0.0], [0.7]])
    rf2 = csv(["step", "frame", "A00", "A01", "A10", "A11", "b0", "b1"],
              [[0, 0, 1, 0, 0, 1, 0, 0], [1, 0, 1, 0, 0, 3, 0, -1]])
    write(os.path.join(g, "d2_p1_perstep_repro.txt"), s2 + sep + f2 + sep + r2 + sep + rf2)
    # Near misses: singular frame, non-contiguous demo rows.
    f3 = csv(["demo", "step", "frame", "A00", "A01", "A10", "A11", "b0", "b1"], [[5, -1, 0, 1, 2, 2, 4, 0, 0]])
    write(os.path.join(g, "singular_frame.txt"), s2 + sep + f3)
    s4 = csv(["demo", "t", "y"], [[1, 0.0, 1.0], [2, 0.5, 2.0], [1, 1.0, 1.5]])
    write(os.path.join(g, "noncontiguous.txt"), s4 + sep + f2)

    # fuzz_cli_files: layout byte, file-size limit / 16, name, then
    # demo %% demo %% model %% output's previous bytes %% output's new bytes
    # (the layout bits are documented in fuzz/fuzz_cli_files.cpp).
    c = os.path.join(out, "cli_files")
    os.makedirs(c, exist_ok=True)
    with open(os.path.join(out, "model_file", "bimanual_k1_p1_f64.bpm"), "rb") as f:
        model = f.read()
    demo = csv(COLS, demo_rows(5)).encode()
    demo2 = csv(COLS, demo_rows(4, flip=True)).encode()
    seeds = {"new": (0x00, 0, b"x"), "existing": (0x01, 0, b"x"), "link_existing": (0x02, 0, b"x"),
             "full_disk": (0x21, 1, b"x"), "demo_via_link_alias": (0x18, 0, b"x"),
             "model_hard_link": (0x09, 0, b"x"), "odd_name_dir_extras": (0x4A, 0, b"\x01 odd\xff.bpm"),
             "rename_over_dir": (0x83, 0, b"x"), "dot_dot": (0x0B, 0, b"x")}
    for name, (flags, limit, fname) in seeds.items():
        parts = [demo, demo2, model, b"previous bytes\n", b"new bytes, longer than sixteen\n"]
        with open(os.path.join(c, name + ".bin"), "wb") as f:
            f.write(bytes([flags, limit]) + fname + b"\n" + b"\n%%\n".join(parts))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "corpus"))
