"""launch/lugre_tire.launch.py: it compiles, starts tire_force_node as lugre_tire with the params
file and use_sim_time arguments, and setup.py installs it with the parameter file it defaults to.
(launch_ros is not on PyPI, so the file is not run here.)"""

import ast
import re
import subprocess
import sys
from pathlib import Path

from lugre_tire_ros.params import NODE_NAME

ROOT = Path(__file__).resolve().parents[1]
LAUNCH = ROOT / "launch" / "lugre_tire.launch.py"


def calls(tree: ast.AST, name: str) -> list[ast.Call]:
    return [
        node
        for node in ast.walk(tree)
        if isinstance(node, ast.Call)
        and getattr(node.func, "id", getattr(node.func, "attr", None)) == name
    ]


def test_launch_file_compiles_and_starts_the_node_with_its_arguments():
    source = LAUNCH.read_text()
    compile(source, str(LAUNCH), "exec")
    tree = ast.parse(source)
    assert any(
        isinstance(node, ast.FunctionDef) and node.name == "generate_launch_description"
        for node in tree.body
    )
    arguments = {
        call.args[0].value: {k.arg: k.value for k in call.keywords}
        for call in calls(tree, "DeclareLaunchArgument")
        if isinstance(call.args[0], ast.Constant)
    }
    assert set(arguments) == {"params_file", "use_sim_time", "name", "namespace", "log_level"}
    assert ast.literal_eval(arguments["use_sim_time"]["default_value"]) == "false"
    assert ast.literal_eval(arguments["name"]["default_value"]) == NODE_NAME
    assert ast.literal_eval(arguments["namespace"]["default_value"]) == ""
    [node] = calls(tree, "Node")
    keywords = {k.arg: k.value for k in node.keywords}
    assert {k: ast.literal_eval(keywords[k]) for k in ("package", "executable")} == {
        "package": "lugre_tire_ros",
        "executable": "tire_force_node",
    }
    configured = {
        k: {
            call.args[0].value
            for call in calls(keywords[k], "LaunchConfiguration")
            if isinstance(call.args[0], ast.Constant)
        }
        for k in ("parameters", "name", "namespace", "arguments")
    }
    assert configured == {
        "parameters": {"params_file", "use_sim_time"},
        "name": {"name"},
        "namespace": {"namespace"},
        "arguments": {"log_level"},
    }
    assert re.search(r'TOPICS = \("joint_states", "wheel_velocity", "tire_force"\)', source)
    assert re.search(
        r'"tire_force_node = lugre_tire_ros\.cli:tire_force_node"', (ROOT / "setup.py").read_text()
    )


def test_setup_py_installs_the_launch_file_and_its_default_params(tmp_path):
    result = subprocess.run(
        [sys.executable, "setup.py", "-q", "install_data", "--install-dir", str(tmp_path)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    share = tmp_path / "share" / "lugre_tire_ros"
    assert (share / "launch" / LAUNCH.name).read_bytes() == LAUNCH.read_bytes()
    assert (share / "config" / "lugre_tire.yaml").read_bytes() == (
        ROOT / "config" / "lugre_tire.yaml"
    ).read_bytes()
    assert (share / "package.xml").is_file()
