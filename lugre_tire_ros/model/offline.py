"""The exact model over a whole input history at once (offline path of simulate and replay).

Equal to initialize(u_0) and then output(u_k), step(u_k) for every k, but vectorised over
time, as the model allows: the closure depends only on the inputs, so every z(t, b) at every
RK4 node of every step is computed in one pass (each step at its own 2 count + 1 nodes).
With the inputs held, A = -C0_d I + |omega r| N per direction d (N the nilpotent shift), so
every RK4 matrix of a step is a polynomial in N per direction (rk4.polynomial_coefficients), and
so is the step's map M_(k+1) = Phi_k M_k + gamma_k, its sub-steps composed: Phi_k = R^count,
and gamma_k is a polynomial in N applied to the boundary and source columns, accumulated by
Horner over the sub-steps. A re-derivation of the moments from the closure is the map
Phi = 0; the maps are chained by a blocked scan on the polynomial coefficients. The same
decisions as the live path (sub-step counts, re-derivation times) are taken, so the two
agree to rounding; histories whose transit exceeds the closure's capacity (where the live
path switches to its particle anchor) are run by the live path instead.
"""
from __future__ import annotations

import concurrent.futures
import functools
import os

import numpy as np

from .base import Kinematics, TireInputs, run_stepwise
from .closure import FOREVER, derive_records
from . import distributed
from .exact import MAX_INFLOW_SUBSTEPS, ExactLumpedModel, resync_interval, weakly_damped
from .friction import relax
from .rk4 import STEP_RATE_LIMIT, polynomial_coefficients, substep_counts

CHUNK = 2048       # steps per block of node evaluation (bounds memory)
MAPS_BLOCK = 4096   # rows per block of the step maps
MAPS_SPAN = CHUNK        # steps x tires whose RK4 nodes are held at once (a thread's task; fixed, so
                         # that the result does not depend on the thread count)
RESYNC_BATCH = 256  # re-derivations integrated together
SCAN_BLOCK = 64    # steps per block of the affine scans
# Record fields of the offline queries: S, Lambda (2), alpha (2), P (2), Q (2), Y (2).
TABLE_FIELDS = np.r_[0, 2:4, 10:16, 4:6]
EXP_FLOOR = -700.0
#: Threads of a long run: NumPy releases the GIL in its loops, and the steps' maps are
#: independent given the closure's records (results do not depend on the count).
THREADS = min(4, len(os.sched_getaffinity(0)))


def run(model: ExactLumpedModel, inputs: TireInputs, resume: bool = False):
    """Outputs (T, n, 3) and sub-step counts (T,) for held inputs of shape (T, n) each.

    From the steady state of the first inputs, or (resume) from the model's current state,
    which the run then advances as T live steps would (history included)."""
    T, n = inputs.omega.shape
    history = model.history
    if resume and history._anchor is not None:
        return run_stepwise(model, inputs, resume)
    flat = TireInputs(*(np.ascontiguousarray(a).reshape(-1) for a in
                        (inputs.omega, inputs.vx, inputs.vy, inputs.normal_force)))
    kin_flat = Kinematics.of(model.law, flat, model.wheel_radius)
    w = kin_flat.w.reshape(T, n)
    vr, c0 = kin_flat.vr.reshape(T, n, 2), kin_flat.c0.reshape(T, n, 2)
    if not resume:
        model.initialize(TireInputs(*(a[0] for a in (inputs.omega, inputs.vx, inputs.vy, inputs.normal_force))))
    base = history._records[:, history._lo:history._hi]
    records = _records(model, base, w, vr, c0)                             # (n, R0 + T, 18)
    offset = base.shape[1] - 1                                              # record of t_0
    lo = _first_records(records, model.load.patch_length, offset)            # (T,) live expiry rule
    if np.any(np.arange(T) + offset + 2 - lo > history.capacity):
        return run_stepwise(model, inputs, resume)
    lay = model.layout
    moments0, z0 = model.moments.copy(), model.z_ends.copy()
    counts_all = np.empty((T, n), dtype=np.int64)
    phi, gamma = np.empty((T, n, 2, lay.shift_powers.shape[1])), np.empty((T, n, len(lay.direction)))
    z_after = np.empty((T, n, 2, len(lay.ends)))                            # z at the step ends
    closure = _Closure(records, lo, offset)

    def maps_of(span: slice) -> None:                                       # steps of span: counts, maps, z at ends
        first = span.start
        starts, pieces, total = np.empty((span.stop - first, n), dtype=np.int64), [], 0
        for start in range(first, span.stop, CHUNK):
            sl = slice(start, min(span.stop, start + CHUNK))
            counts_all[sl], starts[sl.start - first:sl.stop - first], z = _chunk(model, closure, sl, w[sl], vr[sl], c0[sl])
            starts[sl.start - first:sl.stop - first] += total
            pieces.append(z)
            total += z.shape[-1]
        z = np.concatenate(pieces, axis=-1)                                  # (2, E, nodes)
        rows = slice(first * n, span.stop * n)
        kin = Kinematics(kin_flat.vr[rows], kin_flat.c0[rows], kin_flat.w[rows])
        maps = _step_maps(lay, model.period, counts_all[span].reshape(-1), starts.reshape(-1), z, kin)
        phi[span], gamma[span] = maps[0].reshape(phi[span].shape), maps[1].reshape(gamma[span].shape)
        z_after[span] = np.moveaxis(z[:, :, starts + 2 * counts_all[span]], (0, 1), (2, 3))

    def resynced():                                                         # ((steps, tires), moments batches) of re-derivations
        events = np.array(_resyncs(model, w, c0), dtype=np.int64).reshape(-1, 2).T
        moments = [_moments_from_records(model, records, events[1][b], lo[events[0][b]], offset + events[0][b] + 1)
                   for b in (slice(i, i + RESYNC_BATCH) for i in range(0, events.shape[1], RESYNC_BATCH))]
        return events, moments                                              # batches bound the quadrature nodes held

    span_steps = max(1, MAPS_SPAN // n)
    spans = [slice(first, min(T, first + span_steps)) for first in range(0, T, span_steps)]
    if THREADS > 1 and len(spans) > 1:                                     # (a node's batches stay on its thread)
        pool = _pool(THREADS)
        pending = pool.submit(resynced)
        list(pool.map(maps_of, spans))
        (steps, tires), moments = pending.result()
    else:
        for span in spans:
            maps_of(span)
        (steps, tires), moments = resynced()
    if len(steps):
        phi[steps, tires] = 0.0
        gamma[steps, tires] = np.concatenate(moments)
        model.resyncs += len(steps)
    polynomials = _Polynomials(lay)
    moments = _affine_scan(np.moveaxis(phi, -1, 1), gamma, moments0, polynomials.compose, polynomials.apply)   # (T + 1, n, K)
    z_ends = np.concatenate([z0[None], z_after[:-1]])                       # (T, n, 2, E)
    out = model.forces(kin_flat, moments[:-1].reshape(T * n, -1), z_ends.reshape(T * n, 2, -1), flat)
    model.moments, model.z_ends = moments[-1], z_after[-1]
    history.load(records[:, lo[-1]:])
    model.last_substeps = int(counts_all[-1].max())
    return out.reshape(T, n, 3), counts_all.max(axis=1)


@functools.lru_cache(maxsize=1)
def _pool(threads: int) -> concurrent.futures.ThreadPoolExecutor:
    """One pool for the process: its threads (and their malloc arenas) live on between runs
    instead of new threads per run."""
    return concurrent.futures.ThreadPoolExecutor(threads, thread_name_prefix="lugre-offline")


def _records(model, base, w, vr, c0) -> np.ndarray:
    """The closure's records: the history's (base, (n, R0, 18)), then one per step."""
    T, n = w.shape
    h = model.period
    R0 = base.shape[1]
    records = np.zeros((n, R0 + T, 18))
    records[:, :R0] = base
    last = base[:, -1]
    # running sums from the last record, added in the live history's order (bit-equal on resume)
    records[:, R0:, 0] = np.cumsum(np.concatenate([last[None, :, 0], w * h]), axis=0)[1:].T
    records[:, R0:, 2:4] = np.cumsum(np.concatenate([last[None, :, 2:4], c0 * h]), axis=0)[1:].transpose(1, 0, 2)
    records[:, R0:, 1] = w.T
    records[:, R0:, 6:8], records[:, R0:, 8:10] = vr.transpose(1, 0, 2), c0.transpose(1, 0, 2)
    y = _affine_scan(np.exp(-c0 * h), relax(vr, c0, h), last[:, 4:6])
    records[:, R0:, 4:6] = y[1:].transpose(1, 0, 2)
    derive_records(records[:, R0:])
    return records


def _first_records(records, length, offset) -> np.ndarray:
    """For each step k, the first record the live history still holds after appending step k
    (record offset + k + 1): the first whose end is within L of now for some tire, keeping two."""
    s = records[:, :, 0]
    T = s.shape[1] - 1 - offset
    now = s[:, offset + 1:]
    first = np.min([np.searchsorted(s[i], now[i] - length, side="right") for i in range(len(s))], axis=0)
    return np.minimum(first, offset + np.arange(T))


class _Closure:
    """The records packed for the queries of the offline path: fields first, flat over tires
    (tire * R + record)."""

    def __init__(self, records, lo, offset):
        self.records, self.lo, self.offset = records, lo, offset
        self.size = records.shape[1]
        self.table = np.ascontiguousarray(np.moveaxis(records[:, :, TABLE_FIELDS], -1, 0)).reshape(len(TABLE_FIELDS), -1)
        self.inflow = records[:, :, 16:18].max(axis=2).reshape(-1)

    def entries(self, tire_bounds, steps: slice, s_query, last):
        """Flat index of the record each characteristic entered in: nodes of tire i are
        s_query[:, tire_bounds[i]:tire_bounds[i + 1]] (E, N); last (N,) bounds it."""
        first = int(self.lo[steps.start - 1]) if steps.start > 0 else 0
        stop = self.offset + steps.stop
        index = np.empty(s_query.shape, dtype=np.int64)
        for tire in range(len(tire_bounds) - 1):
            a, b = tire_bounds[tire], tire_bounds[tire + 1]
            index[:, a:b] = np.searchsorted(self.records[tire, first:stop, 0], s_query[:, a:b], side="right")
            index[:, a:b] += first + tire * self.size
        np.minimum(index, last, out=index)
        return index


class _Nodes:
    """Ragged RK4 nodes of a set of rows: row r has nodes q = 0 .. 2 counts[r], at offsets
    q h / (2 counts[r]) into its step."""

    def __init__(self, counts, period):
        self.sizes = 2 * counts + 1
        self.starts = np.cumsum(self.sizes) - self.sizes
        self.row = np.repeat(np.arange(len(counts)), self.sizes)
        q = np.arange(len(self.row)) - np.repeat(self.starts, self.sizes)
        self.offsets = np.repeat(0.5 * (period / counts), self.sizes) * q             # as the live path: 0.5 h * q


def _chunk(model, closure: _Closure, sl, w, vr, c0):
    """Sub-step counts (m, n) of the steps in sl (step k starts at record offset + k) and z at
    their RK4 nodes: (2, E, nodes), the nodes of step k, tire i from starts[k, i] on."""
    lay, h = model.layout, model.period
    m, n = w.shape
    wf = w.T.reshape(-1)                                                    # rows tire-major
    vrf, c0f = (np.ascontiguousarray(a.transpose(2, 1, 0)).reshape(2, -1) for a in (vr, c0))   # (2, rows)
    last = np.repeat(np.arange(n), m) * closure.size + np.tile(closure.offset + np.arange(sl.start, sl.stop), n)
    base = closure.table[:, last]                                           # record of t_k (fields, rows)
    stiffness = lay.stiffness(c0f[0], c0f[1], wf)
    counts = substep_counts(h, stiffness)
    cap = MAX_INFLOW_SUBSTEPS * STEP_RATE_LIMIT / h
    transit = np.divide(lay.ends[:, None], wf[None, :], out=np.full((len(lay.ends), len(wf)), FOREVER),
                        where=wf[None, :] > 0.0)
    entered = relax(vrf[:, None, :], c0f[:, None, :], transit[None])        # (2, E, rows): z of fresh entries
    pieces, starts = [], np.empty(len(wf), dtype=np.int64)
    pending, total = np.arange(len(wf)), 0
    while len(pending):
        nodes = _Nodes(counts[pending], h)
        row = pending[nodes.row]
        s_query = (np.take(base[0], row) + np.take(wf, row) * nodes.offsets)[None, :] - lay.ends[:, None]   # (E, N)
        bounds = np.searchsorted(row, np.arange(n + 1) * m)
        index = closure.entries(bounds, sl, s_query, last[row])
        inflow = np.maximum.reduceat(np.take(closure.inflow, index).max(axis=0), nodes.starts) * wf[pending]
        needed = np.maximum(counts[pending], substep_counts(h, np.maximum(stiffness[pending], np.minimum(inflow, cap))))
        done = needed == counts[pending]
        kept = np.repeat(done, nodes.sizes)
        if not kept.all():
            row, s_query, index = row[kept], s_query[:, kept], index[:, kept]
        z = _node_values(closure, row, nodes.offsets[kept], s_query, index, wf, vrf, c0f, base, lay.ends, entered)
        pieces.append(z)
        starts[pending[done]] = total + (np.cumsum(nodes.sizes[done]) - nodes.sizes[done])
        total += z.shape[-1]
        counts[pending] = needed
        pending = pending[~done]
    return counts.reshape(n, m).T, starts.reshape(n, m).T, np.concatenate(pieces, axis=-1)


def _node_values(closure: _Closure, row, offsets, s_query, index, w, vr, c0, base, ends, entered):
    """z(t_k + s, xi0) (2, E, N) at nodes of `row` with offsets s, for xi0 in ends (E,): the
    characteristic entered in record `index` (E, N), or during the step (then `entered`)."""
    per_row = np.take(base[np.r_[1:3, 9:11]], row, axis=1)                  # Lambda, Y of t_k (4, N)
    c0_rows = np.take(c0, row, axis=1)
    lam_eval = per_row[0:2] + c0_rows * offsets
    y_eval = np.exp(-c0_rows * offsets) * per_row[2:4] + relax(np.take(vr, row, axis=1), c0_rows, offsets)   # Y(t)
    reach = np.take(w, row) * offsets
    z = np.empty((2, len(ends), len(row)))
    for e, end in enumerate(ends):
        rec = np.take(closure.table[:9], index[e], axis=1)                  # (9, N)
        decay = _exp(rec[1:3] - lam_eval)
        before_end = np.maximum(rec[0] - s_query[e], 0.0)                   # entry to record end, m
        zeta = y_eval + decay * (rec[5:7] - _exp(-rec[3:5] * before_end) * rec[7:9])
        fresh = reach >= end
        if fresh.any():
            zeta[:, fresh] = entered[:, e, row[fresh]]
        z[:, e] = zeta
    return z


def _exp(exponent):
    """exp, with exponents below EXP_FLOOR raised to it (in place): exp(-700) ~ 1e-304 is zero
    at the model's precision, and far-underflowing or subnormal results are ~100 times slower."""
    return np.exp(np.maximum(exponent, EXP_FLOOR, out=exponent))


def _step_maps(lay, h, counts, starts, z, kin: Kinematics):
    """Per row (step and tire): coefficients (rows, 2, J) of Phi = R^count and gamma (rows, K),
    by Horner over the sub-steps on the coefficients of powers of the shift:
    gamma = sum_i R^(count-1-i) h/6 (P0 b_2i + Ph b_2i+1 + b_2i+2 + T source), b_q = |omega r| B z_q.
    Rows go by descending count, in blocks, so that a block's sub-steps are few and mostly shared."""
    J = lay.shift_powers.shape[1]
    order = np.argsort(-counts, kind="stable")
    phi, gamma = np.empty((len(counts), 2, J)), np.empty((len(counts), len(lay.direction)))
    basis = _basis(lay)
    first = 0
    while first < len(order):                                               # MAPS_BLOCK rows, or fewer of many nodes
        size = max(1, min(MAPS_BLOCK, MAPS_BLOCK * 32 // (2 * int(counts[order[first]]) + 1)))
        rows = order[first:first + size]
        phi[rows], gamma[rows] = _block_maps(lay, h, counts[rows], starts[rows], z, kin.w[rows], kin.vr[rows],
                                             kin.c0[rows], basis)
        first += size
    return phi, gamma


def _block_maps(lay, h, counts, starts, z, w, vr, c0, basis):
    """_step_maps of rows by descending count (the rows still stepping at sub-step i are a prefix)."""
    J, E = lay.shift_powers.shape[1], len(lay.ends)
    hs = h / counts
    coefficients = np.zeros((4, J, 2, len(counts)))                         # polynomial, power, direction, row
    coefficients[:, :5] = polynomial_coefficients(-hs[:, None] * c0, hs * w).transpose(1, 3, 2, 0)
    r, p0, ph, total = coefficients[:, :, :, None]                          # (J, 2, 1, rows)
    degree = min(J, 5)                                                      # R is of degree 4 in Z
    work = np.zeros((J, 2, E + 1, len(counts)))                             # E boundary columns, then sum_m R^m
    nodes = np.minimum(np.arange(2 * int(counts[0]) + 1)[:, None], 2 * counts[None, :])
    z_block = np.take(z, starts[None, :] + nodes, axis=2).transpose(2, 0, 1, 3)   # (Q, 2, E, rows): node q of each row
    active_counts = len(counts) - np.searchsorted(counts[::-1], np.arange(int(counts[0])), side="right")
    current = work
    for i, active in enumerate(active_counts.tolist()):
        if active < current.shape[-1]:                                      # rows done: keep their sums
            work[..., active:current.shape[-1]] = current[..., active:]
        stepped = _poly_product(r[:degree, ..., :active], current[..., :active])
        stepped[:4, :, :E] += p0[:4, ..., :active] * z_block[2 * i, ..., :active]
        stepped[:3, :, :E] += ph[:3, ..., :active] * z_block[2 * i + 1, ..., :active]
        stepped[0, :, :E] += z_block[2 * i + 2, ..., :active]
        stepped[0, :, E] += 1.0
        current = stepped
    work[..., :current.shape[-1]] = current
    powers_sum = work[:, :, E]                                              # sum_(m < count) R^m
    r_minus_one = r[:, :, 0].copy()
    r_minus_one[0] -= 1.0
    phi = _poly_product(r_minus_one[:degree], powers_sum)                   # R^count = I + (R - I) sum R^m
    phi[0] += 1.0
    source = _poly_product(total[:4, :, 0], powers_sum) * vr.T              # (J, 2, rows)
    columns = np.concatenate([(work[:, :, :E] * w).transpose(3, 1, 2, 0).reshape(len(counts), -1),
                              source.transpose(2, 1, 0).reshape(len(counts), -1)], axis=1)
    return np.moveaxis(phi, (0, 1), (2, 1)), (hs / 6.0)[:, None] * (columns @ basis)


def _basis(lay) -> np.ndarray:
    """(2 E J + 2 J, K): rows_d(N^j) applied to boundary column (d, e), then to the source."""
    powers = lay.shift_powers                                               # (2, J, K, K)
    E = len(lay.ends)
    columns = lay.boundary.reshape(-1, 2, E)                                # (K, 2, E)
    boundary = np.einsum("djkl,lde->dejk", powers, columns)                 # (2, E, J, K)
    source = powers @ lay.source                                            # (2, J, K)
    return np.concatenate([boundary.reshape(-1, powers.shape[-1]), source.reshape(-1, powers.shape[-1])])


def _poly_product(a, b):
    """Truncated product of polynomials in the shift, coefficients along axis 0 (len(a) <= len(b))."""
    out = a[0] * b
    for j in range(1, len(a)):
        out[j:] += a[j] * b[:len(b) - j]
    return out


class _Polynomials:
    """Maps given as coefficients (..., J, n, 2, B) of powers of the shift per direction (J the
    power, B a batch of steps), acting on moments (..., n, K, B): compose(a, b) = a after b
    (no leading axes), apply(a, x) = a(x)."""

    def __init__(self, lay):
        self.direction = lay.direction
        self.subdiagonal = np.diag(lay.shift, -1)[:, None]                 # N: M_(r-1) -> M_r

    @staticmethod
    def compose(a, b):
        return _poly_product(a, b)

    def apply(self, a, x):
        J = a.shape[-4]
        out = a[..., J - 1, :, :, :][..., self.direction, :] * x
        for j in range(J - 2, -1, -1):                                      # Horner in the shift
            shifted = a[..., j, :, :, :][..., self.direction, :] * x
            shifted[..., 1:, :] += out[..., :-1, :] * self.subdiagonal
            out = shifted
        return out


def _affine_scan(phi, gamma, start, compose=np.multiply, apply=np.multiply):
    """States x_0 = start, x_(k+1) = phi_k(x_k) + gamma_k: (T + 1,) + start.shape, for maps
    phi (T, ...) of compose(a, b) = a after b and apply(a, x); by blocks of SCAN_BLOCK steps,
    each step's arrays laid out with the blocks as their last (contiguous) axis; the blocks'
    starts by the same scan of the blocks' maps."""
    T = len(gamma)
    block = max(1, min(SCAN_BLOCK, T))
    blocks = -(-T // block)

    def by_position(a):                                                     # (block, ..., blocks)
        padded = np.concatenate([a, np.zeros((blocks * block - T,) + a.shape[1:])])
        return np.ascontiguousarray(np.moveaxis(padded.reshape((blocks, block) + a.shape[1:]), 0, -1))

    phi, gamma = by_position(phi), by_position(gamma)
    cum_phi, cum_gamma = np.empty_like(phi), np.empty_like(gamma)       # maps from each block's start
    cum_phi[0], cum_gamma[0] = phi[0], gamma[0]
    for p in range(1, block):
        cum_phi[p] = compose(phi[p], cum_phi[p - 1])
        cum_gamma[p] = apply(phi[p], cum_gamma[p - 1]) + gamma[p]
    if blocks == 1:
        heads = start[..., None]
    else:                                                                   # the blocks' starts: a scan of their maps
        heads = _affine_scan(np.moveaxis(cum_phi[-1], -1, 0), np.moveaxis(cum_gamma[-1], -1, 0), start, compose, apply)
        heads = np.moveaxis(heads[:-1], 0, -1)
    states = apply(cum_phi, heads) + cum_gamma                              # (block, ..., blocks)
    states = np.moveaxis(states, -1, 0).reshape((blocks * block,) + start.shape)[:T]
    return np.concatenate([start[None], states])


def _resyncs(model, w, c0) -> list[tuple[int, int]]:
    """(step, tire) of every re-derivation the live path makes (from its counters)."""
    length, h = model.load.patch_length, model.period
    T, n = w.shape
    weak = weakly_damped(c0, w, length)
    interval = resync_interval(np.where(weak, w, 1.0), length, h)
    events = []
    for i in range(n):                                                      # the live counter, over weak steps only
        since, previous = float(model._since_resync[i]), -1
        steps = np.flatnonzero(weak[:, i])
        for k, every in zip(steps.tolist(), interval[steps, i].tolist()):
            since = since + 1 if k == previous + 1 else np.inf              # a step not weak in between: inf
            if since >= every:
                events.append((k, i))
                since = 0
            previous = k
        if previous != T - 1:
            since = np.inf
        model._since_resync[i] = since
    return events


def _moments_from_records(model, records, tires, first, last) -> np.ndarray:
    """(events, K) moments of the closed-form profiles of tire tires[e] at the end of record
    last[e], from records first[e] .. last[e]: model.moments_from_profile of each event's bands
    (graded Gauss-Legendre, distributed.integrate), for all events at once."""
    lay, length = model.layout, model.load.patch_length
    sizes = last - first + 1
    event = np.repeat(np.arange(len(tires)), sizes)
    index = np.arange(len(event)) - np.repeat(np.cumsum(sizes) - sizes, sizes) + first[event]
    rec = records[tires[event], index]                                      # bands (B, 18)
    now = records[tires, last]                                              # (events, 18)
    end = rec[:, 0]
    start = np.where(index == first[event], -np.inf, records[tires[event], index - 1, 0])
    a = _exp(rec[:, 2:4] - now[event, 2:4])
    b = now[event, 4:6] - a * rec[:, 4:6]
    s = now[event, 0]
    young = np.clip(s - end, 0.0, length)
    old = np.clip(s - start, 0.0, length)
    w = rec[:, 1]
    scale, ratio = distributed.layer_scales(young, old, w, rec[:, 8:10])
    panel_counts = distributed.panel_counts(np.maximum.reduceat(ratio, np.cumsum(sizes) - sizes))
    totals = np.zeros((len(tires), len(lay.direction)))
    nodes, node_weights = model._nodes, model._node_weights
    # per band: S now - S at its end, |omega r|, C0 (2), a vr (2), b (2)
    band_fields = np.concatenate([(s - end)[None], w[None], rec[:, 8:10].T, (a * rec[:, 6:8]).T, b.T])
    for count in np.unique(panel_counts).tolist():
        bands = np.nonzero(panel_counts[event] == count)[0]
        edges = distributed.graded_edges(young[bands], (old - young)[bands], scale[bands], count)
        panel_band = np.repeat(bands, count - 1)
        lo, hi = edges[:, :-1].ravel(), edges[:, 1:].ravel()
        for seg_a, seg_b, weights in model._moment_weights:
            x0, x1 = np.clip(lo, seg_a, seg_b), np.clip(hi, seg_a, seg_b)
            used = x1 > x0
            x0, x1, k = x0[used], x1[used], panel_band[used]
            half = 0.5 * (x1 - x0)
            xi = 0.5 * (x0 + x1)[:, None] + half[:, None] * nodes[None, :]          # (P, G)
            panel = np.take(band_fields, k, axis=1)                                 # (9, P)
            with np.errstate(divide="ignore", invalid="ignore"):
                tau = (xi - panel[0][:, None]) / panel[1][:, None]                  # entry to now, s
            tau = np.where(np.isnan(tau), np.inf, tau)
            z = relax(panel[4:6, :, None], panel[2:4, :, None], tau) + panel[6:8, :, None]   # (2, P, G)
            z *= half[:, None] * node_weights[None, :]
            xi_powers = np.empty((len(weights),) + xi.shape)                        # (D, P, G)
            xi_powers[0] = 1.0
            for power in range(1, len(weights)):
                np.multiply(xi_powers[power - 1], xi, out=xi_powers[power])
            panel_moments = (z[:, None] * xi_powers[None]).sum(axis=-1)             # (2, D, P): int z xi^D
            owner = event[k]                                                        # sorted
            heads = np.flatnonzero(np.r_[True, owner[1:] != owner[:-1]])
            moments = np.einsum("dDe,Dr->edr", np.add.reduceat(panel_moments, heads, axis=2), weights)
            totals[owner[heads]] += moments[:, lay.direction, np.arange(len(lay.direction))]
    return totals
