#!/usr/bin/env python3
"""Figure of the leave-one-out reproductions against the held-out demonstrations
(docs/real-data.md).

usage: plot_real_data.py DIR -o OUT.png [--bipose PATH]

Runs `bipose evaluate DIR --reproductions` with every default (the bipose Python
package's evaluate, in process, where the package is: installed, or the release
build's, build/release/python; else the executable) and draws, one row per held-out
recording, each position and quaternion component over the training set's time axis:
the held-out demonstration (black) and the model's reproduction of it in both orders
(red, blue), the poses whose RMSEs the evaluate table gives (in each row's label).
Every number comes from the tool (the CSV files it writes, columns in
docs/real-data.md, and its JSON); this script only draws them. Needs numpy and
matplotlib (Debian: python3-numpy python3-matplotlib).
"""
import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile

import numpy as np
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from bipose_package import ROOT, import_bipose, names  # noqa: E402

# The column prefixes of a reproduction file: the held-out demonstration, then
# the reproduction in each order of the JSON's "orders" (product-then-gmr, gmr-then-product).
DEMO, ORDERS = "demo_", ("pg_", "gp_")
COLOURS = ("tab:red", "tab:blue")


def parse(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0].keys()}


def evaluate(folder, out_dir, bipose_exe):
    """(the evaluate JSON, a reader of its reproduction files): the package where it is, else the tool."""
    pkg = import_bipose()
    if pkg:
        return pkg.evaluate(folder, reproductions=out_dir), pkg.read_csv
    r = subprocess.run([bipose_exe, "evaluate", folder, "--json", "--reproductions", out_dir],
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        sys.exit(f"plot_real_data.py: `bipose evaluate {folder}` failed: {r.stderr.strip()}")
    return json.loads(r.stdout), parse


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dir", help="folder of pose recordings (as bipose train-poses reads them)")
    ap.add_argument("-o", "--out", required=True, help="output PNG")
    built = os.path.join(ROOT, "build", "release", "tools", "bipose")
    ap.add_argument("--bipose", default=built if os.path.exists(built) else "bipose",
                    help="the bipose executable, used without the Python package (default: the release build's, else PATH)")
    a = ap.parse_args()

    with tempfile.TemporaryDirectory(prefix="bipose-loo-") as tmp:
        res, load = evaluate(a.dir, tmp, a.bipose)
        rows = [(h, load(h["reproductions"])) for h in res["held_out"]]
    cols = list(rows[0][1].keys())
    comps = [c[len(DEMO):] for c in names(cols, DEMO + "p") + names(cols, DEMO + "q")]

    fig, axes = plt.subplots(len(rows), len(comps), figsize=(2.3 * len(comps), 1.9 * len(rows) + 0.8),
                             sharex="row", squeeze=False)
    for i, (h, d) in enumerate(rows):
        for j, c in enumerate(comps):
            ax = axes[i][j]
            ax.plot(d["t"], d[DEMO + c], color="black", lw=1.2, label="held-out demonstration")
            for o, (prefix, colour) in enumerate(zip(ORDERS, COLOURS)):
                ax.plot(d["t"], d[prefix + c], color=colour, lw=1.0, label=res["orders"][o] + " reproduction")
            if i == 0:
                ax.set_title(c + (" [m]" if c.startswith("p") else ""))
            if i == len(rows) - 1:
                ax.set_xlabel("t [s]")
            ax.tick_params(labelsize=7)
        name = os.path.basename(h["file"])
        err = "\n".join("%.3f m, %.1f deg" % (p, q) for p, q in zip(h["pos_rmse_m"], h["ori_rmse_deg"]))
        axes[i][0].set_ylabel(f"{name}\n{err}", fontsize=8)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=9, frameon=False)
    fig.suptitle(f"Leave-one-out, K = {res['K']}, alignment {res['align']}: each held-out recording and the "
                 f"reproduction of a model trained on the others (row label: RMSE, position and orientation, "
                 f"in each order)", fontsize=10)
    fig.tight_layout(rect=(0, 0.04, 1, 0.97))
    if os.path.dirname(a.out):
        os.makedirs(os.path.dirname(a.out), exist_ok=True)
    fig.savefig(a.out, dpi=90)


if __name__ == "__main__":
    main()
