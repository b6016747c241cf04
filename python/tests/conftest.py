"""Shared fixtures: demonstrations from `bipose demos` and a model from `bipose train`, made once."""
import os
import shutil
import subprocess

import pytest

# The demonstrations of docs/python.md's example (its first command).
DEMOS_ARGS = ["demos", "-o", "demos", "--count", "3", "--rate", "50", "--quiet"]
TRAIN_ARGS = ["train", "demos", "-o", "model.bpm", "--states", "4", "--quiet"]


@pytest.fixture(scope="session")
def cli():
    path = os.environ.get("BIPOSE_CLI") or shutil.which("bipose")
    if not path or not os.path.exists(path):
        pytest.skip("no bipose command line (set BIPOSE_CLI)")
    return os.path.abspath(path)


@pytest.fixture(scope="session")
def work(cli, tmp_path_factory):
    """A folder with demos/ and model.bpm, made by the command line."""
    d = tmp_path_factory.mktemp("bipose")
    subprocess.run([cli] + DEMOS_ARGS, cwd=d, check=True)
    subprocess.run([cli] + TRAIN_ARGS, cwd=d, check=True)
    return d


def run(cli, *args, cwd=None):
    return subprocess.run([cli] + list(args), cwd=cwd, capture_output=True, text=True)
