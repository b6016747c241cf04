"""docs/python.md's example runs: its shell command is the fixture's (conftest.DEMOS_ARGS), then its Python block."""
import os
import re

from conftest import DEMOS_ARGS


def test_docs_example_runs(work, monkeypatch):
    doc = open(os.path.join(os.environ.get("BIPOSE_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", "..")),
                            "docs", "python.md")).read()
    sh = re.search(r"```sh\n(.*?)```", doc, re.S).group(1).strip()
    assert sh == "bipose " + " ".join(DEMOS_ARGS)
    code = re.search(r"```python\n(.*?)```", doc, re.S).group(1)
    monkeypatch.chdir(work)
    exec(compile(code, "docs/python.md", "exec"), {})
    assert os.path.getsize(work / "reproduction.png") > 0
