"""`lugre-tire figures`: the paper's Figures 4-6 as PNG files."""

import subprocess
import sys


def test_figures_are_written(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "lugre_tire_ros.cli", "figures", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr
    for name in ("figure4.png", "figure5.png", "figure6.png"):
        data = (tmp_path / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
        assert str(tmp_path / name) in result.stdout
