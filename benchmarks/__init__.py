"""lugre_tire_ros's benchmarks, outside the installed package: `make bench` or
`python -m benchmarks`.

The harness (step cost, accuracy per cost against the Eulerian and grid reference solvers kept
here, replay, the node in real time, memory, Dask, friction, fits) writes its tables as CSV and
Markdown and, with --results, as dated result files (doc/results/, shown on doc/performance.md).
Run from the repository's root (the directory holding this folder), with the package installed.
"""

from pathlib import Path

#: The repository's root: children started by the benchmarks get it on PYTHONPATH.
ROOT = Path(__file__).resolve().parents[1]
