"""The package's imports against package.xml (the colcon / rosdep route) and against what the venv
route installs (setup.py's install_requires and the extras the Makefile asks for, plus
requirements-ros*.txt)."""

from __future__ import annotations

import ast
import importlib.metadata as metadata
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE, TESTS, LAUNCH = ROOT / "lugre_tire_ros", ROOT / "test", ROOT / "launch"
#: The benchmarks (not installed) run in the tests: their imports are test dependencies.
BENCHMARKS = ROOT / "benchmarks"

#: rosdep keys of the Python libraries imported (ROS packages are their own keys).
ROSDEP_KEYS = {
    "numpy": "python3-numpy",
    "yaml": "python3-yaml",
    "matplotlib": "python3-matplotlib",
    "scipy": "python3-scipy",
    "pytest": "python3-pytest",
    "hypothesis": "python3-hypothesis",
    "catkin_pkg": "python3-catkin-pkg",
    "packaging": "python3-packaging",
    "mcap_ros2": "mcap-ros2-support",
}
#: Imported, without a rosdep key (ros/rosdistro rosdep/*.yaml): package.xml's comment says how to
#: install them; the venv route installs them.
NO_ROSDEP_KEY = {"mcap", "zstandard", "lz4", "dask"}
#: Declared for data rather than imports: the types of the rosbag2 project's test bags.
DATA_ONLY = {"test_msgs"}
#: Imported by the kernel's source only to compile it (Cython's pure-Python mode; the built
#: extension does not import it): a build dependency, by its rosdep key.
BUILD_ONLY = {"cython": "cython3"}
#: ROS packages of the launch file, not on PyPI: the colcon / apt route only.
APT_ONLY = {"launch", "launch_ros"}


def imported_modules(root: Path) -> set[str]:
    """Top-level modules imported by the .py files under root and, in the package, the packages of
    the ROS message types it names ("pkg/msg/Type"; tests name made-up ones): not the standard
    library, not this package, not test helpers."""
    local = {p.stem for p in TESTS.glob("*.py")} | {PACKAGE.name, BENCHMARKS.name}
    found = set()
    for path in root.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                found.update(alias.name.split(".")[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                found.add(node.module.split(".")[0])
            elif (
                isinstance(node, ast.Constant) and isinstance(node.value, str) and root == PACKAGE
            ):
                found.update(re.findall(r"^([a-z][a-z0-9_]*)/msg/[A-Z]\w*$", node.value))
    return found - local - set(sys.stdlib_module_names)


def declared() -> dict[str, set[str]]:
    """package.xml's dependencies by kind: {"exec": {...}, "test": {...}, "build": {...}}."""
    from catkin_pkg.package import parse_package

    package = parse_package(str(ROOT / "package.xml"))
    return {
        "exec": {d.name for d in package.exec_depends + package.build_export_depends},
        "test": {d.name for d in package.test_depends},
        "build": {d.name for d in package.build_depends},
    }


def is_ros_package(module: str) -> bool:
    distributions = metadata.packages_distributions().get(module, [])
    return module in APT_ONLY or any(name.startswith("ros-") for name in distributions)


def rosdep_key(module: str) -> str | None:
    if is_ros_package(module):
        return module
    if module in NO_ROSDEP_KEY:
        return None
    assert module in ROSDEP_KEYS, (
        f"{module}: imported, but neither ROSDEP_KEYS nor NO_ROSDEP_KEY knows it"
    )
    return ROSDEP_KEYS[module]


def test_package_xml_declares_every_import_with_a_rosdep_key():
    deps, tests = declared(), imported_modules(TESTS) | imported_modules(BENCHMARKS)
    runtime = imported_modules(PACKAGE) | imported_modules(LAUNCH)
    assert {BUILD_ONLY[m] for m in runtime & BUILD_ONLY.keys()} <= deps["build"]
    runtime -= BUILD_ONLY.keys()
    assert (
        "mcap" in runtime and "ament_index_python" in runtime and "builtin_interfaces" in runtime
    )
    missing_exec = {key for key in map(rosdep_key, runtime) if key and key not in deps["exec"]}
    assert not missing_exec, (
        f"imported by lugre_tire_ros, add <exec_depend>: {sorted(missing_exec)}"
    )
    missing_test = {
        key
        for key in map(rosdep_key, tests - runtime)
        if key and key not in deps["exec"] | deps["test"]
    }
    assert not missing_test, f"imported by the tests, add <test_depend>: {sorted(missing_test)}"
    used = {rosdep_key(module) for module in runtime | tests} | DATA_ONLY
    unused = (deps["exec"] | deps["test"]) - used
    assert not unused, f"declared in package.xml, imported nowhere: {sorted(unused)}"
    assert not deps["test"] & deps["exec"], "declared twice"


def test_package_xml_has_url_author_and_says_how_to_install_the_rest():
    text = (ROOT / "package.xml").read_text()
    assert re.search(r"<url type=\"website\">[^<]+</url>", text) and re.search(
        r"<author[^>]*>[^<]+</author>", text
    )
    # those come with mcap
    for module in NO_ROSDEP_KEY & imported_modules(PACKAGE) - {"zstandard", "lz4"}:
        assert (
            f"pip install {module}" in text
            and f"pip install {module}" in (ROOT / "README.md").read_text()
        )


def venv_route_requirements() -> list[str]:
    """What `make .venv` installs:
    requirements-ros*.txt and this package with the Makefile's extras."""
    makefile = (ROOT / "Makefile").read_text()
    install = next(line for line in makefile.splitlines() if "pip install" in line)
    roots = []
    for requirements in re.findall(r"-r (\S+)", install):
        roots += [
            line.split("#")[0].strip() for line in (ROOT / requirements).read_text().splitlines()
        ]
    extras = re.search(r"-e '?\.\[([\w,]+)\]", install).group(1)
    return [r for r in roots if r] + [f"lugre_tire_ros[{extras}]"]


def installed_closure(requirements: list[str]) -> set[str]:
    """Canonical names of the distributions the requirements pull in (as installed here)."""
    from packaging.requirements import Requirement
    from packaging.utils import canonicalize_name

    seen: set[tuple[str, frozenset]] = set()
    todo = [Requirement(text) for text in requirements]
    while todo:
        requirement = todo.pop()
        key = (canonicalize_name(requirement.name), frozenset(requirement.extras))
        if key in seen:
            continue
        seen.add(key)
        try:
            requires = metadata.requires(requirement.name) or []
        except metadata.PackageNotFoundError:
            continue
        for text in requires:
            dependency = Requirement(text)
            if dependency.marker is None or any(
                dependency.marker.evaluate({"extra": extra}) for extra in requirement.extras | {""}
            ):
                todo.append(dependency)
    return {name for name, _ in seen}


def test_the_venv_route_installs_every_import():
    try:
        metadata.distribution("lugre_tire_ros")
    except metadata.PackageNotFoundError:
        pytest.skip("lugre_tire_ros is not pip-installed here (colcon route)")
    closure = installed_closure(venv_route_requirements())
    providers = metadata.packages_distributions()
    from packaging.utils import canonicalize_name

    missing = sorted(
        module
        for module in imported_modules(PACKAGE) | imported_modules(TESTS)
        if not {canonicalize_name(d) for d in providers.get(module, [module])} & closure
    )
    assert not missing, f"imported, but not installed by `make .venv`'s requirements: {missing}"
