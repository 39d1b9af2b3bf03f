"""The Python module `copterhealth` for pip: setuptools runs CMake on this source tree (the
library and the pybind11 module only, no tests or benchmarks) and packages the built module.
The metadata are in pyproject.toml; docs/python.md says how to install."""

import os
import pathlib
import shutil
import subprocess
import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = pathlib.Path(__file__).resolve().parent


class CMakeExtension(Extension):
    """A module CMake builds: no sources for setuptools to compile."""

    def __init__(self, name):
        super().__init__(name, sources=[])


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        target = pathlib.Path(self.get_ext_fullpath(ext.name)).resolve()
        build = pathlib.Path(self.build_temp).resolve() / "cmake"
        configure = ["cmake", "-S", str(ROOT), "-B", str(build), "-DCMAKE_BUILD_TYPE=Release",
                     "-DPython_EXECUTABLE=" + sys.executable, "-DCOPTERHEALTH_BUILD_TESTS=OFF",
                     "-DCOPTERHEALTH_BUILD_BENCHMARKS=OFF", "-DCOPTERHEALTH_BUILD_PYTHON=ON"]
        if shutil.which("ccache"):  # the library's objects are then those of an earlier build
            configure.append("-DCMAKE_CXX_COMPILER_LAUNCHER=ccache")
        jobs = os.environ.get("CMAKE_BUILD_PARALLEL_LEVEL") or str(os.cpu_count() or 1)
        subprocess.run(configure, check=True)
        subprocess.run(["cmake", "--build", str(build), "--target", "copterhealth_python", "-j", jobs], check=True)
        built = sorted((build / "python").glob("copterhealth*.so"))
        if not built:
            raise RuntimeError("CMake built no Python module in %s (are python3-dev and pybind11-dev "
                               "installed?)" % (build / "python"))
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(built[0], target)


# setuptools' own files under build/pip (build/ is also the README's CMake build directory).
(ROOT / "build" / "pip").mkdir(parents=True, exist_ok=True)
setup(ext_modules=[CMakeExtension("copterhealth")], cmdclass={"build_ext": CMakeBuild},
      options={"build": {"build_base": "build/pip"}, "egg_info": {"egg_base": "build/pip"}})
