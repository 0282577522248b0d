"""Bad input (issue 26): values the schema refuses, input columns the node's checks refuse in
every verb, files and output paths; each a ValueError (API) or one line and exit status 2
(CLI), no output."""

import os
import re
import stat

import numpy as np
import pytest

import lugre_tire_ros
from lugre_tire_ros import core, params
from lugre_tire_ros.cli import main

T = np.linspace(0.0, 0.1, 101)
ONE = np.ones_like(T)


def run(capsys, *argv) -> tuple[int, str]:
    """(exit status, stderr) of `lugre-tire ARGV` in this process."""
    status = main(list(argv))
    return status, capsys.readouterr().err


def one_line_exit_2(capsys, *argv) -> str:
    status, err = run(capsys, *argv)
    assert status == 2, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    return err


# --- values the schema accepts but the model cannot use ------------------------------------------


@pytest.mark.parametrize(
    "overrides, needle",
    [
        ({"sigma0": [1e-310, 1e-310]}, "sigma0"),
        ({"friction_level": 1e-310}, "friction_level"),
        ({"mu_s": 5e-324, "mu_k": 5e-324}, "mu_"),
        ({"stribeck_velocity": 5e-324}, "stribeck_velocity"),
        ({"stribeck_velocity": 1e-3}, "stribeck_velocity.: must be >= 0.01"),
        ({"sigma1": [1e-310, 0.0]}, "subnormal"),
    ],
)
def test_subnormal_and_tiny_parameters_are_refused(overrides, needle):
    with pytest.raises(ValueError, match=needle):
        lugre_tire_ros.simulate(T, 0 * ONE, 20 * ONE, 0 * ONE, **overrides)


def test_no_float_range_admits_a_subnormal_number():
    for spec in params.SCHEMA:
        if spec.kind.startswith("float") and not spec.fallback:
            with pytest.raises(params.ParameterError, match=spec.name):
                spec.check([5e-324] * (spec.length or 1) if spec.kind.endswith("[]") else 5e-324)


@pytest.mark.parametrize(
    "column, value, needle",
    [
        ("omega", 1e308, "|omega| = 1e+308 rad/s exceeds 10000 rad/s"),
        ("vx", 1.7e308, "|vx| = 1.7e+308 m/s exceeds 1000 m/s"),
        ("vy", np.inf, "vy is inf"),
    ],
)
def test_simulate_applies_the_nodes_input_checks(column, value, needle):
    columns = {"omega": 60 * ONE, "vx": 20 * ONE, "vy": 0 * ONE}
    columns[column] = np.where(T > 0.05, value, columns[column])
    with pytest.raises(ValueError) as error:
        lugre_tire_ros.simulate(T, **columns)
    assert needle in str(error.value) and "index 51" in str(error.value)


def test_late_times_overflowing_integer_nanoseconds_are_refused():
    with pytest.raises(ValueError, match=r"\|t\| = 1e\+10 s exceeds 1e\+09 s"):
        lugre_tire_ros.simulate([1e10, 1e10 + 0.01], [60.0] * 2, [20.0] * 2, [0.0] * 2)


def test_a_span_of_more_than_max_steps_is_refused_before_allocating():
    with pytest.raises(ValueError, match=r"t spans 1e\+09 s: 1e\+12 steps at rate_hz 1000 Hz"):
        lugre_tire_ros.simulate([0.0, 1e9], [60.0] * 2, [20.0] * 2, [0.0] * 2)
    assert core.steps_problem(0.0, core.MAX_STEPS / 1000.0, 1000.0) is None


@pytest.mark.parametrize(
    "row, needle",
    [
        ("0.02,1e308,20,0", "row 4: |omega| = 1e+308 rad/s exceeds 10000 rad/s"),
        ("0.02,60,20,0,1e300", "row 4: |normal_force| = 1e+300 N exceeds 100000 N"),
        ("0.02,60,20,0,0.5", "row 4: normal_force = 0.5 N is below 1 N"),
        ("1e10,60,20,0", "row 4: |t| = 1e+10 s exceeds 1e+09 s"),
        ("1e9,60,20,0", "t spans 1e+09 s"),
    ],
)
def test_the_csv_reader_applies_the_nodes_input_checks(tmp_path, capsys, row, needle):
    fields = row.count(",") + 1
    header = "t,omega,vx,vy" + (",normal_force" if fields == 5 else "")
    first = "0,60,20,0" + (",4000" if fields == 5 else "")
    source = tmp_path / "in.csv"
    source.write_text(f"{header}\n{first}\n0.01,60,20,0{',4000' if fields == 5 else ''}\n{row}\n")
    err = one_line_exit_2(
        capsys, "simulate", "--input", str(source), "--output", str(tmp_path / "out.csv")
    )
    assert needle in err
    assert not (tmp_path / "out.csv").exists() and list(tmp_path.iterdir()) == [source]


def test_fit_reads_its_csv_through_the_same_checks(tmp_path, capsys):
    source = tmp_path / "log.csv"
    source.write_text("t,omega,vx,vy,fx\n0,60,20,0,1\n0.01,1e308,20,0,1\n")
    err = one_line_exit_2(
        capsys, "fit", str(source), "--free", "mu_k", "--output", str(tmp_path / "p.yaml")
    )
    assert "row 3: |omega| = 1e+308 rad/s exceeds 10000 rad/s" in err


def test_descriptor_ranges_are_closed_and_quartic_coefficients_has_one():
    quartic = params.SPECS["quartic_coefficients"]
    assert (quartic.minimum, quartic.maximum) == (-1.0e6, 1.0e6)
    assert params.SPECS["normal_force"].range_text == "[1, 100000]"
    with pytest.raises(params.ParameterError, match="normal_force.: must be >= 1"):
        params.validate({"normal_force": 0.5})


# --- files ---------------------------------------------------------------------------------------

GOOD_ROWS = "0,60,20,0\n0.01,60,20,0\n"


@pytest.mark.parametrize(
    "content, needle",
    [
        (
            b"t,omega,vx,vy\n0,60,20,0\n0.01,6\xe90,20,0\n",
            "not UTF-8 text (byte 0xe9 at offset 30)",
        ),
        (b"t,omega,vx,vy\n", "no data rows"),
        (b"t,omega,vx,vy\n0,60,20,0\n0.01,60,20,0,7\n", "row 3: 5 fields, the header has 4"),
        (b"t,omega,vx,vy,t\n0,60,20,0,0\n", "column(s) t more than once"),
        (b't,omega,vx,vy\n0,60,20,0\n"0.01",60,20,0\n', "row 3, column t: a quoted cell"),
    ],
)
def test_bad_csv_files_are_one_line_exit_2(tmp_path, capsys, content, needle):
    source = tmp_path / "in.csv"
    source.write_bytes(content)
    err = one_line_exit_2(
        capsys, "simulate", "--input", str(source), "--output", str(tmp_path / "out.csv")
    )
    assert needle in err and str(source) in err
    assert list(tmp_path.iterdir()) == [source]


def test_a_byte_order_mark_is_not_part_of_the_header(tmp_path, capsys):
    (tmp_path / "bom.csv").write_bytes(b"\xef\xbb\xbft,omega,vx,vy\n" + GOOD_ROWS.encode())
    (tmp_path / "plain.csv").write_text("t,omega,vx,vy\n" + GOOD_ROWS)
    for name in ("bom", "plain"):
        assert (
            run(
                capsys,
                "simulate",
                "--input",
                str(tmp_path / f"{name}.csv"),
                "--output",
                str(tmp_path / f"{name}.out"),
            )[0]
            == 0
        )
    assert (tmp_path / "bom.out").read_text() == (tmp_path / "plain.out").read_text()


@pytest.mark.parametrize(
    "content, needle",
    [
        (b"\x00\xff\xfe binary", "not UTF-8 text"),
        (b"", "empty;"),
        (b"# only a comment\n", "empty;"),
    ],
)
def test_binary_or_empty_parameter_files_name_the_file(tmp_path, capsys, content, needle):
    (tmp_path / "in.csv").write_text("t,omega,vx,vy\n" + GOOD_ROWS)
    (tmp_path / "p.yaml").write_bytes(content)
    err = one_line_exit_2(
        capsys,
        "simulate",
        "--params",
        str(tmp_path / "p.yaml"),
        "--input",
        str(tmp_path / "in.csv"),
        "--output",
        str(tmp_path / "out.csv"),
    )
    assert needle in err and "p.yaml" in err


@pytest.mark.parametrize(
    "argv, needle",
    [
        (
            ["simulate", "--input", "in.csv", "--output", "o.csv", "--model", "foo"],
            "invalid choice: 'foo'",
        ),
        (["simulate", "--input", "in.csv"], "required: --output"),
        (["no-such-verb"], "invalid choice: 'no-such-verb'"),
    ],
)
def test_argparse_errors_are_one_line_exit_2(capsys, argv, needle):
    assert needle in one_line_exit_2(capsys, *argv)


@pytest.mark.parametrize(
    "output, needle",
    [
        ("", "the output path is empty"),
        (".", "is a directory"),
        ("/dev/full", "exists and is not a regular file"),
        ("missing/out.csv", "directory missing does not exist"),
    ],
)
def test_output_paths_no_file_can_be_written_at_are_refused(
    tmp_path, capsys, monkeypatch, output, needle
):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "in.csv").write_text("t,omega,vx,vy\n" + GOOD_ROWS)
    before = sorted(tmp_path.iterdir())
    err = one_line_exit_2(capsys, "simulate", "--input", "in.csv", "--output", output)
    assert needle in err
    assert sorted(tmp_path.iterdir()) == before  # no .part left behind
    if output == "/dev/full":
        assert stat.S_ISCHR(os.stat("/dev/full").st_mode)


def test_the_bag_writer_refuses_the_same_paths(tmp_path):
    from lugre_tire_ros.bag import BagError, BagWriter

    for output, needle in (
        (tmp_path, "is a directory"),
        ("/dev/full", "not a regular file"),
        ("", "empty"),
    ):
        with pytest.raises(BagError, match=needle):
            BagWriter(output)
    assert list(tmp_path.iterdir()) == []


# --- a bag as an attack --------------------------------------------------------------------------


def chunk_bag(path, records: bytes, stated_size: int | None = None) -> None:
    """An MCAP bag of one Float64 channel (id 1) whose one zstd chunk holds `records`
    (bytes of MCAP records), its chunk record and index stating stated_size (default the
    true size) uncompressed."""
    import zstandard
    from mcap.records import Chunk, ChunkIndex
    from mcap.writer import Writer

    data = zstandard.ZstdCompressor(level=19).compress(records)
    size = len(records) if stated_size is None else stated_size
    with open(path, "wb") as stream:
        writer = Writer(stream, use_chunking=False)
        writer.start("ros2", "test")
        channel = writer.register_channel(
            "/x", "cdr", writer.register_schema("std_msgs/msg/Float64", "ros2msg", b"float64 data")
        )
        writer._Writer__flush()
        offset = stream.tell()
        Chunk(
            compression="zstd",
            data=data,
            message_start_time=0,
            message_end_time=1,
            uncompressed_crc=0,
            uncompressed_size=size,
        ).write(writer._Writer__record_builder)
        writer._Writer__flush()
        writer._Writer__chunk_indices.append(
            ChunkIndex(
                message_start_time=0,
                message_end_time=1,
                chunk_start_offset=offset,
                chunk_length=stream.tell() - offset,
                message_index_offsets={},
                message_index_length=0,
                compression="zstd",
                compressed_size=len(data),
                uncompressed_size=size,
            )
        )
        statistics = writer._Writer__statistics
        statistics.message_count, statistics.channel_message_counts[channel] = 1, 1
        writer.finish()


def message_record(length: int | None = None) -> bytes:
    """One Message record on channel 1 holding a Float64 of 1.0; length: the record
    length it states."""
    from mcap.data_stream import RecordBuilder
    from mcap.records import Message

    builder = RecordBuilder()
    Message(
        channel_id=1,
        sequence=0,
        log_time=0,
        publish_time=0,
        data=b"\0\1\0\0" + np.float64(1.0).tobytes(),
    ).write(builder)
    record = builder.end()
    return record if length is None else record[:1] + length.to_bytes(8, "little") + record[9:]


def read_all(path):
    from lugre_tire_ros.bag import open_bag

    reader = open_bag(path)
    return sum(len(block) for block in reader.blocks()), reader.warnings


def test_a_chunk_of_zeros_is_refused_at_its_first_byte(tmp_path):
    from lugre_tire_ros.bag import BagError

    chunk_bag(tmp_path / "bomb.mcap", bytes(64 << 20))
    assert (tmp_path / "bomb.mcap").stat().st_size < 10_000
    with pytest.raises(
        BagError, match="begins with record opcode 0, which no MCAP record has; refused unread"
    ):
        read_all(tmp_path / "bomb.mcap")


def test_a_chunk_may_inflate_to_max_chunk_bytes_and_no_more(tmp_path, monkeypatch):
    from lugre_tire_ros.bag import BagError, reader

    monkeypatch.setattr(reader, "MAX_CHUNK_BYTES", 1 << 20)
    chunk_bag(tmp_path / "big.mcap", message_record() + bytes(1 << 20))
    with pytest.raises(BagError, match="inflates past 1 MiB, the most a chunk may"):
        read_all(tmp_path / "big.mcap")
    chunk_bag(tmp_path / "fits.mcap", message_record() * 1000)
    assert read_all(tmp_path / "fits.mcap") == (1000, [])


def test_a_record_of_opcode_0_inside_a_chunk_is_refused(tmp_path):
    from lugre_tire_ros.bag import BagError

    chunk_bag(tmp_path / "zero.mcap", message_record() + bytes(4096))
    with pytest.raises(BagError, match="has record opcode 0 at its byte 43"):
        read_all(tmp_path / "zero.mcap")


@pytest.mark.parametrize(
    "records, stated, needle, count",
    [
        (
            message_record() * 3,
            1 << 40,
            "states 1099511627776 bytes uncompressed, its data inflate to 129",
            3,
        ),
        (
            message_record() + message_record(1 << 62),
            None,
            "a record at byte 43 of the chunk at byte 125 states 4611686018427387904 bytes",
            1,
        ),
    ],
)
def test_stated_sizes_that_disagree_with_the_bytes_are_one_warning(
    tmp_path, records, stated, needle, count
):
    chunk_bag(tmp_path / "lying.mcap", records, stated)
    messages, warnings = read_all(tmp_path / "lying.mcap")
    assert messages == count
    assert (
        len(warnings) >= 1 and needle in warnings[0] and all("\n" not in line for line in warnings)
    )


# --- imu_axes: one meaning in every verb ---------------------------------------------------------

#: YAML 1.1's booleans (yaml.org/type/bool.html), as ROS's parameter parser reads them;
#: PyYAML omits y and n.
YAML_11_BOOLEANS = re.compile(
    r"y|Y|yes|Yes|YES|n|N|no|No|NO|true|True|TRUE|false|False|FALSE|on|On|ON|off|Off|OFF"
)


def test_imu_axes_choices_are_no_yaml_booleans_in_any_parser():
    import yaml

    for choice in params.SPECS["imu_axes"].choices:
        assert not YAML_11_BOOLEANS.fullmatch(choice) and yaml.safe_load(f"a: {choice}") == {
            "a": choice
        }
    assert YAML_11_BOOLEANS.fullmatch("y")
    assert [params.imu_axis_names({"imu_axes": c}) for c in ("xy", "x_only", "y_only")] == [
        "xy",
        "x",
        "y",
    ]


def test_a_boolean_for_a_string_parameter_says_to_quote_it():
    with pytest.raises(params.ParameterError, match="got the boolean True .*quote it"):
        params.validate({"imu_axes": True})
