"""`lugre-tire replay-many` on Dask: outputs byte-identical to `replay`, a damaged and a
foreign bag failing alone, a killed worker's bags replayed elsewhere, the re-run skip,
one-line user errors."""

from __future__ import annotations

import csv
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from dask import distributed

from lugre_tire_ros import cli, scenarios
from lugre_tire_ros.api.bundled_bags import write_bag
from lugre_tire_ros.bag import BagWriter, open_bag
from lugre_tire_ros.params import defaults
from test_replay import first_chunk, mcap_with

#: s; generous: Dask's worker processes start slowly on a loaded 2-core machine.
DEADLINE = 300.0
RADIUS = defaults()["wheel_radius"]
#: Good bags (a few seconds each, sensors at 250 and 100 Hz, the model at
#: 1 kHz): name -> excitation.
GOOD = {
    "ramp_4deg": scenarios.braking_ramp(4.0, RADIUS),
    "ramp_15deg": scenarios.braking_ramp(15.0, RADIUS),
    "lock": scenarios.lock_and_release(wheel_radius=RADIUS),
}
BAG_DIRECTORY = "lane_change"  # a bag given as a directory of .mcap files


def make_bags(directory: Path) -> dict[str, Path]:
    """{name: input} of the good bags, a bag directory, a damaged bag (a flipped byte under the
    chunk CRC), a foreign one (no input topics) and one cut short (replayed with a warning)."""
    directory.mkdir(parents=True, exist_ok=True)
    bags = {}
    for seed, (name, excitation) in enumerate(GOOD.items()):
        bags[name] = directory / f"{name}.mcap"
        write_bag(bags[name], excitation, seed=seed)
    bags[BAG_DIRECTORY] = directory / BAG_DIRECTORY
    bags[BAG_DIRECTORY].mkdir()
    write_bag(bags[BAG_DIRECTORY] / "part_0.mcap", scenarios.lane_change(wheel_radius=RADIUS))
    good = bags["ramp_4deg"].read_bytes()
    damaged = bytearray(good)
    damaged[first_chunk(good) + 1000] ^= 0xFF
    bags["damaged"] = directory / "damaged.mcap"
    bags["damaged"].write_bytes(bytes(damaged))
    bags["foreign"] = mcap_with(directory / "foreign.mcap", "/chatter", "std_msgs/msg/String")
    bags["cut"] = directory / "cut.mcap"  # small chunks, the last third cut off
    reader = open_bag(bags["ramp_15deg"])
    with BagWriter(bags["cut"], chunk_size=16384) as writer:
        for message in reader.messages():
            writer.write(message.topic, message.type_name, message.data, message.log_time_ns)
    bags["cut"].write_bytes(bags["cut"].read_bytes()[: bags["cut"].stat().st_size * 2 // 3])
    return bags


def run_cli(*argv) -> tuple[int, str, str]:
    """cli.main in a subprocess (Dask's workers and logging stay out of the test process)."""
    result = subprocess.run(
        [sys.executable, "-m", "lugre_tire_ros.cli", *map(str, argv)],
        capture_output=True,
        text=True,
        timeout=DEADLINE,
    )
    return result.returncode, result.stdout, result.stderr


def index_rows(out_dir: Path) -> dict[str, dict[str, str]]:
    with (out_dir / "index.csv").open(newline="") as handle:
        return {row["bag"]: row for row in csv.DictReader(handle)}


def assert_as_replay_writes(
    bag: Path, out_dir: Path, name: str, reference_dir: Path, params: Path
) -> None:
    """DIR/name.mcap and .csv are byte-identical to `replay`'s outputs of the same names."""
    reference_dir.mkdir(exist_ok=True)
    mcap, table = reference_dir / f"{name}.mcap", reference_dir / f"{name}.csv"
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr("builtins.print", lambda *a, **k: None)
        assert (
            cli.main(
                ["replay", str(bag), "-o", str(mcap), "--csv", str(table), "--params", str(params)]
            )
            == 0
        )
    assert (out_dir / f"{name}.mcap").read_bytes() == mcap.read_bytes(), name
    assert (out_dir / f"{name}.csv").read_bytes() == table.read_bytes(), name


def temporaries(directory: Path) -> list[Path]:
    return [path for path in directory.iterdir() if path.name.startswith(".")]


@pytest.fixture(scope="module")
def fleet(tmp_path_factory):
    """One run on the embedded local cluster of 2 workers: (bags, params, out dir, the command,
    exit status, stdout, stderr)."""
    tmp = tmp_path_factory.mktemp("fleet")
    bags = make_bags(tmp / "bags")
    params = tmp / "p.yaml"
    params.write_text("lugre_tire:\n  ros__parameters:\n    friction_level: 0.8\n")
    command = [
        "replay-many",
        str(tmp / "bags" / "*.mcap"),
        bags[BAG_DIRECTORY],
        "--out-dir",
        tmp / "out",
        "--csv",
        "--params",
        params,
    ]
    status, out, err = run_cli(*command, "--workers", "2")
    return bags, params, tmp / "out", command, status, out, err


def test_outputs_are_replays_and_bad_bags_fail_alone(fleet, tmp_path):
    bags, params, out_dir, _, status, out, err = fleet
    assert status == 1, err
    assert "2 workers" in err
    rows = index_rows(out_dir)
    assert sorted(rows) == sorted(bags)
    for name in [*GOOD, BAG_DIRECTORY]:
        assert rows[name]["status"] == "ok" and rows[name]["error"] == "", rows[name]
        assert_as_replay_writes(bags[name], out_dir, name, tmp_path, params)
    steps = {name: int(rows[name]["steps"]) for name in [*GOOD, BAG_DIRECTORY]}
    # The model steps at 1 kHz from the first time both inputs are known to the last input.
    for name, excitation in [
        *GOOD.items(),
        (BAG_DIRECTORY, scenarios.lane_change(wheel_radius=RADIUS)),
    ]:
        assert abs(steps[name] - 1000 * excitation.t[-1]) <= 10, (name, steps[name])
        assert abs(float(rows[name]["bag_s"]) - excitation.t[-1]) <= 0.01
    cut = rows["cut"]  # what the reader recovered, and why
    assert (
        cut["status"] == "ok"
        and cut["error"].startswith("warning: ")
        and "truncated" in cut["error"]
    ), cut
    assert (
        0 < int(cut["steps"]) < int(rows["ramp_15deg"]["steps"])
        and f"cut: ok ({cut['error']})" in err
    )
    for name, reason in (("damaged", "crc"), ("foreign", "/chatter")):
        row = rows[name]
        assert (
            row["status"] == "failed"
            and reason in row["error"]
            and row["input"] == str(bags[name])
        ), row
        assert (
            row["steps"] == ""
            and not (out_dir / f"{name}.mcap").exists()
            and not (out_dir / f"{name}.csv").exists()
        )
        assert f"{name}: failed ({row['error']})" in err
    assert not temporaries(out_dir)
    # The summary on stdout is index.csv's table; progress counts the bags and the failures.
    for name, row in rows.items():
        assert any(
            line.split()[:1] == [name] and row["status"] in line for line in out.splitlines()
        )
    assert (
        "7 bags: 5 replayed" in out and "0 up to date, 2 failed" in out and "Traceback" not in err
    )
    progress = [line for line in err.splitlines() if line.startswith("[")]
    assert [line.split("]")[0] for line in progress] == [f"[{k}/7" for k in range(1, 8)]
    assert progress[-1].endswith("simulated h per wall h") and "| 2 failed |" in progress[-1]
    assert float(progress[-1].split("| ")[-1].split()[0]) > 0.0


def test_rerun_skips_complete_outputs(fleet, tmp_path):
    bags, params, first_out, command, *_ = fleet
    out_dir = tmp_path / "out"
    shutil.copytree(first_out, out_dir)  # modification times kept
    written = {path.name: path.stat().st_mtime_ns for path in out_dir.iterdir()}
    os.utime(bags["lock"])  # a bag changed since its outputs
    (out_dir / "ramp_15deg.csv").unlink()  # an output missing
    command = [str(out_dir) if part == first_out else part for part in command]
    status, out, err = run_cli(*command, "--workers", "1")
    assert status == 1, err
    assert "7 bags: 3 up to date, 4 to replay" in err
    rows = index_rows(out_dir)
    assert {name: row["status"] for name, row in rows.items()} == {
        "ramp_4deg": "up to date",
        BAG_DIRECTORY: "up to date",
        "cut": "up to date",
        "lock": "ok",
        "ramp_15deg": "ok",
        "damaged": "failed",
        "foreign": "failed",
    }
    # Up-to-date bags keep their files and their figures (and warnings) from the earlier index.
    for name in ("ramp_4deg", BAG_DIRECTORY, "cut"):
        assert (out_dir / f"{name}.mcap").stat().st_mtime_ns == written[f"{name}.mcap"]
        earlier = index_rows(first_out)[name]
        assert [rows[name][k] for k in ("steps", "bag_s", "error")] == [
            earlier[k] for k in ("steps", "bag_s", "error")
        ]
        assert rows[name]["steps"] != ""
    assert (
        (out_dir / "lock.mcap").stat().st_mtime_ns
        > bags["lock"].stat().st_mtime_ns
        > written["lock.mcap"]
    )
    assert_as_replay_writes(
        bags["ramp_15deg"], out_dir, "ramp_15deg", tmp_path / "reference", params
    )

    # Only good, up-to-date bags: nothing to replay, no cluster, exit 0; --force redoes one.
    good = [bags[name] for name in GOOD]
    status, out, err = run_cli(
        "replay-many", *good, "--out-dir", out_dir, "--csv", "--params", params
    )
    assert status == 0 and "3 bags: 3 up to date, 0 to replay" in err and "Dask" not in err, err
    before = (out_dir / "ramp_4deg.mcap").stat().st_mtime_ns
    status, out, err = run_cli(
        "replay-many",
        bags["ramp_4deg"],
        "--out-dir",
        out_dir,
        "--csv",
        "--params",
        params,
        "--force",
        "--workers",
        "1",
    )
    assert status == 0 and "1 bag: 1 replayed" in out, out + err
    assert (out_dir / "ramp_4deg.mcap").stat().st_mtime_ns > before
    # An edited parameter file makes every output stale.
    os.utime(params)
    status, out, err = run_cli(
        "replay-many", *good, "--out-dir", out_dir, "--csv", "--params", params, "--workers", "1"
    )
    assert status == 0 and "3 bags: 0 up to date, 3 to replay" in err, err


def bag_names(keys) -> list[str]:
    return [key.removeprefix("replay-").rsplit("-", 1)[0] for key in keys]


def run_killing_a_worker(client, command: list[str]) -> tuple[list[str], int, str]:
    """Run command (replay-many on client's cluster) with one worker frozen (SIGSTOP) until bags
    wait on it, then killed (SIGKILL): (bags that waited on it, exit status, stderr). The scheduler
    may hand the frozen worker more bags between that look and the kill: those are lost as well."""
    victim, pid = next(iter(client.run(os.getpid).items()))
    os.kill(pid, signal.SIGSTOP)
    try:
        run = subprocess.Popen(
            [sys.executable, "-m", "lugre_tire_ros.cli", *command],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        deadline = time.monotonic() + DEADLINE
        while not client.processing([victim]).get(victim):
            assert run.poll() is None, run.communicate()
            assert time.monotonic() < deadline, "no bag was handed to the frozen worker"
            time.sleep(0.05)
        waiting = bag_names(client.processing([victim])[victim])
    finally:
        os.kill(pid, signal.SIGKILL)
    _, err = run.communicate(timeout=DEADLINE)
    return waiting, run.returncode, err


def test_a_killed_workers_bags_are_replayed_by_another(tmp_path):
    """The scheduler hands a killed worker's bags to the other worker (or the one its
    nanny restarts): every bag is written once, whole, as `replay` writes it. With no
    failures allowed (distributed.scheduler.allowed-failures 0) those bags fail as
    `worker lost` and the rest go on."""
    bags = make_bags(tmp_path / "bags")
    good = [name for name in bags if name not in ("damaged", "foreign", "cut")]
    params = tmp_path / "p.yaml"
    params.write_text("lugre_tire:\n  ros__parameters:\n    rate_hz: 500.0\n")
    with (
        distributed.LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=40,
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        command = [
            "replay-many",
            *(str(bags[name]) for name in good),
            "--csv",
            "--params",
            str(params),
            "--scheduler",
            cluster.scheduler_address,
            "--out-dir",
        ]
        waiting, status, err = run_killing_a_worker(client, command + [str(tmp_path / "retried")])
        client.wait_for_workers(2, timeout=DEADLINE)  # the nanny's restart
        client.run_on_scheduler(
            lambda dask_scheduler: setattr(dask_scheduler, "allowed_failures", 0)
        )
        lost, lost_status, lost_err = run_killing_a_worker(
            client, command + [str(tmp_path / "lost")]
        )

    assert status == 0, err
    assert waiting and set(waiting) <= set(good)
    finished = sorted(
        line.split("] ")[1].split(":")[0] for line in err.splitlines() if line.startswith("[")
    )
    assert finished == sorted(good)  # each bag replayed once
    out_dir = tmp_path / "retried"
    assert {name: row["status"] for name, row in index_rows(out_dir).items()} == dict.fromkeys(
        good, "ok"
    )
    for name in good:
        assert_as_replay_writes(bags[name], out_dir, name, tmp_path / "reference", params)
    assert not temporaries(out_dir)

    rows = index_rows(tmp_path / "lost")
    failed = {name for name in good if rows[name]["status"] != "ok"}
    assert lost_status == 1 and lost and set(lost) <= failed, (lost, failed, lost_err)
    for name in good:
        if name in failed:
            assert rows[name]["status"] == "failed" and rows[name]["error"].startswith(
                "worker lost: "
            ), rows[name]
            assert not (tmp_path / "lost" / f"{name}.mcap").exists()
        else:
            assert rows[name]["status"] == "ok"
            assert_as_replay_writes(
                bags[name], tmp_path / "lost", name, tmp_path / "reference", params
            )
    assert not temporaries(tmp_path / "lost")


@pytest.mark.parametrize(
    "case",
    ["no match", "missing", "same name", "into the inputs", "workers and scheduler", "bad params"],
)
def test_user_errors_are_one_line_exit_2(case, tmp_path, capsys):
    bags = tmp_path / "bags"
    (bags / "a").mkdir(parents=True)
    write_bag(bags / "x.mcap", GOOD["lock"])
    shutil.copy(bags / "x.mcap", bags / "a" / "x.mcap")
    (tmp_path / "bad.yaml").write_text("lugre_tire:\n  ros__parameters:\n    rate_hz: -1.0\n")
    argv, expected = {
        "no match": ([str(bags / "*.bag")], "matches no file"),
        "missing": ([str(bags / "y.mcap")], "no such file"),
        "same name": ([str(bags / "x.mcap"), str(bags / "a" / "x.mcap")], "distinct names"),
        "into the inputs": ([str(bags / "x.mcap"), "--out-dir", str(bags)], "is the input bag"),
        "workers and scheduler": (
            [str(bags / "x.mcap"), "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"],
            "--workers",
        ),
        "bad params": ([str(bags / "x.mcap"), "--params", str(tmp_path / "bad.yaml")], "rate_hz"),
    }[case]
    out_dir = ["--out-dir", str(tmp_path / "out")] if "--out-dir" not in argv else []
    status = cli.main(["replay-many", *argv, *out_dir])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and expected in err and "Traceback" not in err, err
    assert not (tmp_path / "out" / "index.csv").exists()


def test_inputs_from_files_directories_and_patterns(tmp_path):
    from lugre_tire_ros.api import fleet

    for path in (
        "logs/a.mcap",
        "logs/day2/b.mcap",
        "logs/split/part_0.mcap",
        "logs/out/a.mcap",
        "notes.txt",
    ):
        (tmp_path / path).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / path).write_bytes(b"")
    logs, out_dir = tmp_path / "logs", tmp_path / "logs" / "out"
    sources = fleet.input_bags(
        [str(logs / "**" / "*.mcap"), str(logs / "split"), str(logs / "a.mcap")], out_dir
    )
    # ** spans directories; DIR's earlier outputs are left out; a bag given twice is one bag.
    assert sources == [
        logs / "a.mcap",
        logs / "day2" / "b.mcap",
        logs / "split" / "part_0.mcap",
        logs / "split",
    ]
    jobs = fleet.plan([logs / "a.mcap", logs / "split"], out_dir, csv_too=True)
    assert [(job.name, job.bag, job.table) for job in jobs] == [
        ("a", out_dir / "a.mcap", out_dir / "a.csv"),
        ("split", out_dir / "split.mcap", out_dir / "split.csv"),
    ]
    with pytest.raises(fleet.UserError, match="outside --out-dir"):
        fleet.input_bags([str(out_dir / "*.mcap")], out_dir)


def test_dask_is_imported_only_to_replay(tmp_path):
    """Every verb's set-up, and a replay-many with every bag up to date, leave Dask unimported."""
    bag, out_dir = tmp_path / "x.mcap", tmp_path / "out"
    write_bag(bag, GOOD["lock"])
    out_dir.mkdir()
    code = f"""
import contextlib, io, sys
from lugre_tire_ros import cli
for verb in cli.VERBS:
    with contextlib.suppress(SystemExit), contextlib.redirect_stdout(io.StringIO()):
        cli.main([verb, "--help"])
with contextlib.redirect_stdout(io.StringIO()):
    assert cli.main(["replay", {str(bag)!r}, "-o", {str(out_dir / "x.mcap")!r}]) == 0
    assert cli.main(["replay-many", {str(bag)!r}, "--out-dir", {str(out_dir)!r}]) == 0
print("dask" in sys.modules, "distributed" in sys.modules)
"""
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=DEADLINE
    )
    assert result.returncode == 0 and "1 bag: 1 up to date, 0 to replay" in result.stderr, (
        result.stderr
    )
    assert result.stdout.split() == ["False", "False"]
