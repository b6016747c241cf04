"""`pip install --no-build-isolation ./python` works offline (README): builds the wheel from
the source tree with the build tree's module as built (BIPOSE_BUILD_DIR, BIPOSE_PREBUILT), unpacks it and imports it in
a fresh isolated interpreter. Exit 77 (skipped) without pip, setuptools or wheel."""
import importlib.util
import os
import subprocess
import sys
import tempfile
import zipfile

SKIP = 77


def main():
    src, build = sys.argv[1], sys.argv[2]
    for m in ("pip", "setuptools", "wheel"):
        if importlib.util.find_spec(m) is None:
            print(f"pip_check: no {m} (Debian: python3-pip python3-setuptools python3-wheel); skipped")
            return SKIP
    with tempfile.TemporaryDirectory(prefix="bipose-pip-") as tmp:
        env = dict(os.environ, BIPOSE_BUILD_DIR=build, BIPOSE_PREBUILT="1", PIP_NO_INDEX="1", PIP_DISABLE_PIP_VERSION_CHECK="1")
        env.pop("PYTHONPATH", None)
        subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-build-isolation", "--no-deps", "-q", "-w", tmp,
                        os.path.join(src, "python")], check=True, env=env)
        wheels = [f for f in os.listdir(tmp) if f.endswith(".whl")]
        assert len(wheels) == 1, wheels
        site = os.path.join(tmp, "site")
        with zipfile.ZipFile(os.path.join(tmp, wheels[0])) as z:
            z.extractall(site)
        code = ("import sys; sys.path.insert(0, sys.argv[1]); import bipose, json; "
                "assert bipose.__file__.startswith(sys.argv[1]), bipose.__file__; "
                "print(bipose.__file__, bipose.schema()['orders'])")
        subprocess.run([sys.executable, "-I", "-c", code, site], check=True, cwd=tmp)
    return 0


if __name__ == "__main__":
    sys.exit(main())
