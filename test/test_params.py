"""The parameter schema: validation errors name the parameter;
the YAML file and the parameter page agree with it."""

from pathlib import Path

import pytest

from lugre_tire_ros import params

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize(
    "values, name",
    [
        ({"no_such_thing": 1.0}, "no_such_thing"),
        ({"rate_hz": 40}, "rate_hz"),  # an int where a float is declared
        ({"sigma0": [-5.0, 500.0]}, "sigma0"),
        ({"sigma0": [500.0]}, "sigma0"),
        ({"distribution": "trapezoidal", "trapezoid_a": 0.2, "trapezoid_b": 0.1}, "trapezoid_a"),
        ({"mu_s": 0.4, "mu_k": 0.5}, "mu_s"),
        (
            {"distribution": "quartic", "quartic_coefficients": [0.0, -1.0, 0.0, 0.0, 0.0]},
            "quartic_coefficients",
        ),
        ({"model": "magic"}, "model"),
    ],
)
def test_invalid_values_name_the_parameter(values, name):
    with pytest.raises(params.ParameterError) as info:
        params.validate(values)
    assert info.value.name == name and name in str(info.value)


def test_int_for_float_says_how_to_write_it():
    with pytest.raises(params.ParameterError, match=r"write 40\.0"):
        params.validate({"rate_hz": 40})


def test_default_quartic_matches_trapezoid_fn_and_trail():
    from lugre_tire_ros.model import loads

    d = params.defaults()
    trapezoid = loads.trapezoidal(d["patch_length"], d["trapezoid_a"], d["trapezoid_b"])
    quartic = loads.quartic(d["patch_length"], d["quartic_coefficients"])
    assert quartic.integral_of_power(0) == pytest.approx(1.0, rel=1e-12)
    assert quartic.pneumatic_trail() == pytest.approx(trapezoid.pneumatic_trail(), rel=1e-6)


def test_parameter_page_is_generated_from_the_schema():
    """doc/parameters.md is the schema's page;
    on a change, params.write_parameter_page() rewrites it."""
    page = (ROOT / "doc" / "parameters.md").read_text()
    assert page == params.parameter_page_text(), "stale: run params.write_parameter_page()"
    names = {line.split("`")[1] for line in page.splitlines() if line.startswith("| `")}
    assert names == {spec.name for spec in params.SCHEMA}


def test_a_pipe_in_a_description_stays_inside_its_table_cell():
    rows = [line for line in params.parameter_page_text().splitlines() if line.startswith("| `")]
    cells = {len(line.replace("\\|", "").split("|")) for line in rows}
    assert cells == {9}  # 7 cells between 8 unescaped pipes, in every row
    assert "\\|v_r\\|" in params.parameter_page_text()


def test_package_xml_parses():
    from catkin_pkg.package import parse_package

    package = parse_package(str(ROOT / "package.xml"))
    assert package.name == "lugre_tire_ros" and package.package_format == 3
    assert package.get_build_type() == "ament_python"


def test_parameter_file_is_generated_from_the_schema():
    path = ROOT / "config" / "lugre_tire.yaml"
    assert path.read_text() == params.parameter_file_text()
    assert params.load_file(path) == params.defaults()
