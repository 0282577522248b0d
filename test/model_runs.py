"""Shared helpers for the model tests: run a model over an excitation with held inputs."""

from __future__ import annotations

import functools
import warnings

import numpy as np

from lugre_tire_ros import model, params, scenarios
from lugre_tire_ros.model import TireInputs

NORMAL_FORCE = 4000.0


def run(p: dict, excitation, normal_force=NORMAL_FORCE):
    """Outputs (T, 3) at every sample; the model starts at the steady state of the first."""
    m = model.build(p)
    out = np.empty((len(excitation.t), 3))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for k in range(len(excitation.t)):
            u = TireInputs.of(
                excitation.omega[k], excitation.vx[k], excitation.vy[k], normal_force
            )
            if k == 0:
                m.initialize(u)
            out[k] = m.output(u)[0]
            m.step(u)
    return out, m


@functools.lru_cache(maxsize=None)
def acceptance_pair(name: str, distribution: str, sigma0: float):
    """(exact, distributed) outputs of an acceptance scenario."""
    p = params.validate({"distribution": distribution, "sigma0": [sigma0, sigma0]})
    excitation = scenarios.ACCEPTANCE[name](p["wheel_radius"])
    exact, _ = run(p, excitation)
    reference, _ = run(dict(p, model="distributed"), excitation)
    return exact, reference


def peak_relative_error(value, reference):
    peak = np.abs(reference).max(axis=0)
    return np.abs(value - reference).max(axis=0) / np.where(peak > 0.0, peak, 1.0)
