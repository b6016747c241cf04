"""`pip install --no-build-isolation ./python`: the bipose package (docs/python.md).

The extension bipose._bipose is the project's CMake target bipose_python, built in
BIPOSE_BUILD_DIR (an existing configured build, e.g. build/release: only the module is
brought up to date) or, by default, in build/pip, configured here once (release, no
tests, benchmarks or simulation; the interpreter pip runs). BIPOSE_JOBS: parallel jobs
(default 2). BIPOSE_PREBUILT=1: take BIPOSE_BUILD_DIR's module as it is, build nothing
(the CTest check, which must not run a build in a tree others may be building).
The pure-Python files are python/bipose/*.py.
"""
import glob
import os
import re
import shutil
import subprocess
import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


BUILD_DIR = os.path.abspath(os.environ.get("BIPOSE_BUILD_DIR") or os.path.join(ROOT, "build", "pip"))
# setuptools' own files (build/, *.egg-info) go beside the CMake build, not into the source tree.
SETUPTOOLS_DIR = os.path.join(BUILD_DIR, "setuptools")
os.makedirs(SETUPTOOLS_DIR, exist_ok=True)


def version():
    with open(os.path.join(ROOT, "CMakeLists.txt")) as f:
        return re.search(r"project\(bipose VERSION ([0-9.]+)", f.read()).group(1)


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        bd = BUILD_DIR
        prebuilt = os.environ.get("BIPOSE_PREBUILT") == "1"
        if not prebuilt and not os.path.exists(os.path.join(bd, "CMakeCache.txt")):
            gen = ["-G", "Ninja"] if shutil.which("ninja") else []
            subprocess.run(["cmake", "-S", ROOT, "-B", bd] + gen +
                           ["-DCMAKE_BUILD_TYPE=Release", "-DPython_EXECUTABLE=" + sys.executable,
                            "-DBIPOSE_BUILD_PYTHON=ON", "-DBIPOSE_BUILD_TESTS=OFF", "-DBIPOSE_BUILD_BENCH=OFF",
                            "-DBIPOSE_BUILD_SIM=OFF"], check=True)
        if not prebuilt:
            subprocess.run(["cmake", "--build", bd, "--target", "bipose_python", "-j",
                            os.environ.get("BIPOSE_JOBS", "2")], check=True)
        built = glob.glob(os.path.join(bd, "python", "bipose", "_bipose*.so"))
        if len(built) != 1:
            raise RuntimeError(f"bipose: expected one extension in {bd}/python/bipose, found {built}")
        dest = self.get_ext_fullpath(ext.name)
        os.makedirs(os.path.dirname(dest), exist_ok=True)
        shutil.copyfile(built[0], dest)


setup(
    name="bipose",
    version=version(),
    description="TP-GMM bimanual end-effector poses: training, inspection and the C++ runtime from numpy",
    packages=["bipose"],
    package_dir={"": HERE},
    ext_modules=[Extension("bipose._bipose", sources=[])],
    cmdclass={"build_ext": CMakeBuild},
    install_requires=["numpy"],
    python_requires=">=3.9",
    zip_safe=False,
    options={"build": {"build_base": SETUPTOOLS_DIR}, "egg_info": {"egg_base": SETUPTOOLS_DIR}},
)
