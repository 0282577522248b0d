"""`lugre-tire simulate`: CSV in, CSV out, one-line errors with exit status 2."""

import subprocess
import sys

import numpy as np
import pytest

from lugre_tire_ros import params, scenarios
from lugre_tire_ros.api.simulate import simulate
from lugre_tire_ros.api.tables import InputTable, read_inputs


def cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "lugre_tire_ros.cli", *args],
        capture_output=True,
        text=True,
        timeout=120,
    )


def write_csv(path, rows, header="t,omega,vx,vy"):
    path.write_text(
        header + "\n" + "\n".join(",".join(str(v) for v in row) for row in rows) + "\n"
    )


def test_simulate_holds_inputs_and_steps_at_rate_hz(tmp_path):
    excitation = scenarios.braking_ramp(4.0, rate_hz=200.0, duration=0.5)
    write_csv(tmp_path / "in.csv", excitation.rows())
    (tmp_path / "p.yaml").write_text(
        "lugre_tire:\n  ros__parameters:\n    distribution: uniform\n"
    )
    result = cli(
        "simulate",
        "--params",
        str(tmp_path / "p.yaml"),
        "--input",
        str(tmp_path / "in.csv"),
        "--output",
        str(tmp_path / "out.csv"),
    )
    assert result.returncode == 0, result.stderr
    out = np.loadtxt(tmp_path / "out.csv", delimiter=",", skiprows=1)
    assert (tmp_path / "out.csv").read_text().splitlines()[0] == "t,fx,fy,mz"
    assert len(out) == 501 and out[0, 0] == 0.0 and out[-1, 0] == pytest.approx(0.5)
    table = InputTable(excitation.t, excitation.omega, excitation.vx, excitation.vy)
    t, forces, _ = simulate(params.validate({"distribution": "uniform"}), table)
    np.testing.assert_allclose(out[:, 1:], forces, rtol=1e-15, atol=1e-12)
    # zero-order hold: between input rows (every 5 ms) the inputs do not change
    assert out[-1, 1] < 0.0


def test_normal_force_column_scales_the_load(tmp_path):
    rows = [(k * 0.01, 30.0, 9.5, 0.3, 2000.0 if k < 5 else 4000.0) for k in range(10)]
    write_csv(tmp_path / "in.csv", rows, header="t,omega,vx,vy,normal_force")
    assert (
        cli(
            "simulate", "--input", str(tmp_path / "in.csv"), "--output", str(tmp_path / "out.csv")
        ).returncode
        == 0
    )
    out = np.loadtxt(tmp_path / "out.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(out[60, 1:] / out[40, 1:], 2.0, rtol=1e-9)


@pytest.mark.parametrize(
    "content, needle",
    [
        (None, "no such file"),
        ("", "empty"),
        ("t,omega,vx\n0,1,2\n", "missing column"),
        ("t,omega,vx,vy\n0,1,2,nan\n", "not finite"),
        ("t,omega,vx,vy\n0,1,two,3\n", "not a number"),
        ("t,omega,vx,vy\n0,1,2,3\n0,1,2,3\n", "must increase"),
    ],
)
def test_bad_input_is_one_line_exit_2_no_output(tmp_path, content, needle):
    source = tmp_path / "in.csv"
    if content is not None:
        source.write_text(content)
    result = cli("simulate", "--input", str(source), "--output", str(tmp_path / "out.csv"))
    assert result.returncode == 2
    assert needle in result.stderr and "in.csv" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and "Traceback" not in result.stderr
    assert not (tmp_path / "out.csv").exists()


def test_bad_parameters_exit_2(tmp_path):
    write_csv(tmp_path / "in.csv", [(0.0, 30.0, 9.0, 0.0), (0.01, 30.0, 9.0, 0.0)])
    (tmp_path / "p.yaml").write_text(
        "lugre_tire:\n  ros__parameters:\n    sigma0: [-5.0, 500.0]\n"
    )
    result = cli(
        "simulate",
        "--params",
        str(tmp_path / "p.yaml"),
        "--input",
        str(tmp_path / "in.csv"),
        "--output",
        str(tmp_path / "out.csv"),
    )
    assert (
        result.returncode == 2 and "sigma0" in result.stderr and "Traceback" not in result.stderr
    )
    assert not (tmp_path / "out.csv").exists()


def test_plain_and_irregular_csv_read_the_same(tmp_path):
    """The one-pass reader (plain numbers) and the cell-by-cell one (quotes, extra cells, CRLF)
    give the same table."""
    rows = [(0.0, 30.0, 9.0, 0.0), (0.001, 30.5, 9.0, -0.25), (0.002, 31.0, 8.75, 0.5)]
    plain, irregular = tmp_path / "plain.csv", tmp_path / "irregular.csv"
    write_csv(plain, rows)
    irregular.write_bytes(
        b"\r\n".join(
            [b'"t",omega,vx,vy,note']
            + [(",".join(repr(v) for v in row) + ',"x, y"').encode() for row in rows]
        )
        + b"\r\n\r\n"
    )
    a, b = read_inputs(plain), read_inputs(irregular)
    for name in ("t", "omega", "vx", "vy"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
        assert np.array_equal(
            getattr(a, name), np.array(rows)[:, ("t", "omega", "vx", "vy").index(name)]
        )
    assert a.normal_force is None and b.normal_force is None
