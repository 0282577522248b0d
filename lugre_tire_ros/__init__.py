"""lugre_tire_ros: real-time tire force estimation with the exact aggregate LuGre tire model.

Tsiotras, Velenis & Sorine, "A LuGre tire friction model with exact aggregate dynamics",
Vehicle System Dynamics 42(3), 2004. `simulate` here runs one tire over arrays of inputs; the
estimator, the models and the parameters are in the subpackages.
Guide: doc/api.md.
"""

__version__ = "0.1.0"


def simulate(t, omega, vx, vy, params=None, **overrides):
    """Forces of one tire over time-ordered inputs, as the `simulate` verb computes them.

    t (s, increasing), omega (rad/s), vx, vy (m/s, wheel-centre velocity in the wheel frame): 1-D
    arrays of one length, each row held until the next (zero-order hold). params: the path of a
    parameters YAML (`lugre_tire: ros__parameters`) or a dict of parameter names; overrides: more
    names, e.g. model="kappa_ss", distribution="quartic",
    quartic_coefficients=[...], integrator="rk4" (the exact model by classical RK4 instead of its
    closed-form step, doc/integrators.md). The run starts at the steady state of the first row and
    steps at rate_hz from t[0] through t[-1]. Returns {"t", "fx", "fy", "mz"}: NumPy arrays, one
    entry per step, the force (N) and aligning moment (N m) of the road on the tire, REP 103 signs.
    Raises ValueError with the reason for bad arguments.
    """
    from .api.simulate import simulate_arrays

    return simulate_arrays(t, omega, vx, vy, params, **overrides)
