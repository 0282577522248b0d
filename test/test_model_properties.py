"""Approximate models as the paper reports them; property tests over the input and parameter ranges."""
import numpy as np
from hypothesis import given, settings, strategies as st

from lugre_tire_ros import model, params, scenarios
from lugre_tire_ros.model import TireInputs

from model_runs import acceptance_pair, peak_relative_error, run


def test_constant_kappa_is_visibly_off_in_transients_at_low_stiffness():
    p = params.validate({"distribution": "uniform", "sigma0": [150.0, 150.0]})
    excitation = scenarios.braking_ramp(4.0, p["wheel_radius"])
    reference, _ = run(dict(p, model="distributed"), excitation)
    kappa, _ = run(dict(p, model="kappa"), excitation)
    kappa_ss, _ = run(dict(p, model="kappa_ss"), excitation)
    exact, _ = run(p, excitation)
    assert peak_relative_error(kappa, reference)[1] > 0.01          # > 1 % of peak Fy
    assert peak_relative_error(kappa_ss, reference)[1] < peak_relative_error(kappa, reference)[1]
    assert peak_relative_error(exact, reference).max() < 1e-4


def test_approximations_closer_at_high_stiffness():
    def kappa_error(s0):
        p = params.validate({"distribution": "uniform", "sigma0": [s0, s0]})
        excitation = scenarios.braking_ramp(4.0, p["wheel_radius"])
        reference, _ = run(dict(p, model="distributed"), excitation)
        approx, _ = run(dict(p, model="kappa_ss"), excitation)
        return peak_relative_error(approx, reference)[:2].max()
    assert kappa_error(500.0) < kappa_error(150.0)


law_values = st.floats(150.0, 1000.0)


@settings(max_examples=25, deadline=None)
@given(sigma0=st.tuples(law_values, law_values), mu_k=st.floats(0.2, 1.0), extra=st.floats(0.0, 0.8),
       distribution=st.sampled_from(["uniform", "trapezoidal", "quartic"]),
       inputs=st.lists(st.tuples(st.floats(-300.0, 300.0), st.floats(-70.0, 70.0), st.floats(-70.0, 70.0)),
                       min_size=2, max_size=4))
def test_outputs_finite_and_bristles_bounded(sigma0, mu_k, extra, distribution, inputs):
    p = params.validate({"sigma0": list(sigma0), "mu_k": mu_k, "mu_s": mu_k + extra, "distribution": distribution})
    m = model.build(p)
    for k, (omega, vx, vy) in enumerate(inputs):
        u = TireInputs.of(omega, vx, vy, 4000.0)
        if k == 0:
            m.initialize(u)
        for _ in range(5):
            assert np.all(np.isfinite(m.output(u)))
            m.step(u)
        z = m.z_ends[0]                                            # (2, E)
        assert np.all(np.abs(np.asarray(sigma0)[:, None] * z) <= p["mu_s"] * (1 + 1e-9))
        assert np.all(np.isfinite(m.state))


def test_four_tire_batch_equals_four_single_runs():
    p = params.validate({})
    excitations = [scenarios.lock_and_release(wheel_radius=0.3), scenarios.braking_ramp(4.0, 0.3, duration=1.05),
                   scenarios.traction_spin_up(wheel_radius=0.3), scenarios.slip_angle_steps(wheel_radius=0.3)]
    steps = min(len(e.t) for e in excitations)
    batch = model.build(p, n=4)
    singles = [run(p, scenarios.Excitation(e.t[:steps], e.omega[:steps], e.vx[:steps], e.vy[:steps]))[0]
               for e in excitations]
    out = np.empty((steps, 4, 3))
    for k in range(steps):
        u = TireInputs.of([e.omega[k] for e in excitations], [e.vx[k] for e in excitations],
                          [e.vy[k] for e in excitations], 4000.0)
        if k == 0:
            batch.initialize(u)
        out[k] = batch.output(u)
        batch.step(u)
    for i in range(4):
        scale = np.abs(singles[i]).max()
        assert np.abs(out[:, i] - singles[i]).max() <= 1e-12 * max(scale, 1.0)


def test_offline_run_equals_stepping():
    """The vectorised offline path (simulate, replay) and the live path agree to rounding."""
    excitation = scenarios.lock_and_release(wheel_radius=0.3)
    for distribution in ("uniform", "trapezoidal", "quartic"):
        p = params.validate({"distribution": distribution})
        live, m = run(p, excitation)
        T = len(excitation.t)
        inputs = TireInputs(excitation.omega[:, None].copy(), excitation.vx[:, None].copy(),
                            excitation.vy[:, None].copy(), np.full((T, 1), 4000.0))
        offline, counts = model.build(p).run(inputs)
        assert np.abs(offline[:, 0] - live).max() <= 1e-9 * np.abs(live).max()
        assert counts.max() >= 10                                  # the stiff case was exercised
        assert m.resyncs > 0                                       # and the re-derivations


def test_offline_threads_do_not_change_the_result(monkeypatch):
    """A long run takes the threaded path; its outputs are bit-identical to one thread's."""
    from lugre_tire_ros.model import offline

    cycle = [scenarios.lock_and_release(wheel_radius=0.3), scenarios.braking_ramp(15.0, 0.3)]
    columns = [np.concatenate([getattr(e, key) for e in cycle] * 6)[:, None] for key in ("omega", "vx", "vy")]
    T = len(columns[0])
    assert T > 2 * offline.MAPS_SPAN
    inputs = TireInputs(*columns, np.full((T, 1), 4000.0))
    p = params.validate({"distribution": "quartic"})
    results = []
    for threads in (1, 2, 3):
        monkeypatch.setattr(offline, "THREADS", threads)
        m = model.build(p)
        results.append((m.run(inputs), m.resyncs))
    (out, counts), resyncs = results[0]
    assert resyncs > 0 and counts.max() >= 10
    for (other, other_counts), other_resyncs in results[1:]:
        assert np.array_equal(other, out) and np.array_equal(other_counts, counts) and other_resyncs == resyncs


def test_offline_resumes_from_a_live_state():
    """Live steps, then a resumed offline block, then live steps again: equal to stepping throughout."""
    excitation = scenarios.lock_and_release(wheel_radius=0.3)
    p = params.validate({"distribution": "trapezoidal"})
    live, _ = run(p, excitation)
    m = model.build(p)
    inputs = [TireInputs.of(excitation.omega[k], excitation.vx[k], excitation.vy[k], 4000.0)
              for k in range(len(excitation.t))]
    out = []
    blocks = [(0, 300, "live"), (300, 700, "offline"), (700, 900, "live"), (900, len(inputs), "offline")]
    for start, stop, path in blocks:
        if path == "live":
            for k in range(start, stop):
                if k == 0:
                    m.initialize(inputs[k])
                out.append(m.output(inputs[k])[0])
                m.step(inputs[k])
        else:
            stacked = TireInputs(*(np.stack([getattr(u, name) for u in inputs[start:stop]])
                                   for name in ("omega", "vx", "vy", "normal_force")))
            out.extend(m.run(stacked, resume=True)[0][:, 0])
    assert np.abs(np.array(out) - live).max() <= 1e-9 * np.abs(live).max()


def test_offline_four_tire_batch_equals_stepping():
    """Four tires with different sub-step counts and re-derivation times in one offline run."""
    p = params.validate({})
    excitations = [scenarios.lock_and_release(wheel_radius=0.3), scenarios.braking_ramp(4.0, 0.3, duration=1.05),
                   scenarios.traction_spin_up(wheel_radius=0.3), scenarios.slip_angle_steps(wheel_radius=0.3)]
    steps = min(len(e.t) for e in excitations)
    inputs = TireInputs(*(np.stack([getattr(e, name)[:steps] for e in excitations], axis=1)
                          for name in ("omega", "vx", "vy")), np.full((steps, 4), 4000.0))
    batch = model.build(p, n=4)
    offline, counts = batch.run(inputs)
    live = model.build(p, n=4)
    expected, live_counts = np.empty_like(offline), np.empty(steps, dtype=np.int64)
    for k in range(steps):
        u = TireInputs(inputs.omega[k], inputs.vx[k], inputs.vy[k], inputs.normal_force[k])
        if k == 0:
            live.initialize(u)
        expected[k] = live.output(u)
        live_counts[k] = live.step(u)
    assert np.array_equal(counts, live_counts) and counts.max() >= 10
    assert batch.resyncs == live.resyncs > 0
    for i in range(4):
        assert np.abs(offline[:, i] - expected[:, i]).max() <= 1e-9 * np.abs(expected[:, i]).max()
