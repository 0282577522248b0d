"""ament_python package setup for lugre_tire_ros, with its compiled model kernel (Cython)."""

import os
import shutil
import sys
import sysconfig
from glob import glob

from setuptools import Extension, find_packages, setup
from setuptools.command.build_ext import build_ext

PACKAGE = "lugre_tire_ros"
#: Cython compiles the pure-Python-mode kernel; these are its directives (the source
#: also runs uncompiled).
KERNEL_DIRECTIVES = {
    "language_level": 3,
    "boundscheck": False,
    "wraparound": False,
    "cdivision": True,
    "initializedcheck": False,
    "infer_types": True,
}


class BuildKernel(build_ext):
    """build_ext that fails with one line when there is no C compiler or no Python headers."""

    def build_extensions(self):
        compiler = getattr(self.compiler, "compiler_so", None) or ["cc"]
        headers = os.path.join(sysconfig.get_paths()["include"], "Python.h")
        if shutil.which(compiler[0]) is None or not os.path.exists(headers):
            sys.exit(
                f"{PACKAGE}: error: building the model kernel needs a C compiler and the Python "
                "headers (e.g. apt install gcc python3-dev)"
            )
        super().build_extensions()


def kernel_extensions():
    try:
        from Cython.Build import cythonize
    except ImportError:
        sys.exit(
            f"{PACKAGE}: error: building the model kernel needs Cython >= 3 (pip install "
            "'Cython>=3', or apt install cython3)"
        )
    return cythonize(
        [Extension(f"{PACKAGE}.model._kernel", [f"{PACKAGE}/model/_kernel.py"])],
        compiler_directives=KERNEL_DIRECTIVES,
        quiet=True,
    )


setup(
    name=PACKAGE,
    version="0.1.0",
    # The product only: benchmarks/ (the harness and its reference solvers) and test/
    # stay in the repository.
    packages=find_packages(include=[PACKAGE, f"{PACKAGE}.*"]),
    ext_modules=kernel_extensions(),
    cmdclass={"build_ext": BuildKernel},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
        (f"share/{PACKAGE}/bags", glob("bags/*.mcap") + ["bags/README.md"]),
    ],
    python_requires=">=3.10",
    # rclpy and the message packages are deliberately not listed: they come either
    # from apt (/opt/ros/jazzy, colcon route) or from requirements-ros.txt (venv route).
    install_requires=["numpy>=1.24", "mcap>=1.1", "PyYAML>=6"],
    extras_require={
        "plot": ["matplotlib>=3.6"],
        # `replay-many` only (imported lazily by that verb).
        "fleet": ["dask>=2023.1", "distributed>=2023.1"],
        # `fit` only (imported lazily by that verb).
        "fit": ["scipy>=1.10"],
        "test": [
            "pytest>=7",
            "hypothesis>=6",
            "catkin_pkg>=1.0",
            "mcap-ros2-support>=0.5",
            "matplotlib>=3.6",
            "Cython>=3",
            # Pinned: make test runs `ruff format --check`, whose output changes between releases.
            "ruff==0.17.8",
        ],
    },
    zip_safe=False,
    maintainer="lugre_tire_ros maintainers",
    maintainer_email="maintainers@lugre-tire.invalid",
    description="Real-time tire force estimation with the exact aggregate LuGre tire model.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "lugre-tire = lugre_tire_ros.cli:main",
            "tire_force_node = lugre_tire_ros.cli:tire_force_node",
        ],
    },
)
