"""Closure of the moment equations: z_i(t, xi0) along characteristics (TVS 2004, sec. 3.1).

The characteristic that reaches xi0 at time t entered the patch at xi = 0 when the
travelled distance S(t) = int |omega r| dt was S(t) - xi0 (eqs. 17-18). With inputs held
over each step, dzeta/dt = v_r - C0 zeta (eq. 19) is solved exactly on every step.

For O(1) cost per query the history stores, at each record's end, the travelled distance
S, the integrated relaxation rate Lambda = int C0 dt and the running solution Y of
dY/dt = v_r - C0 Y. A characteristic that entered in record k, with value zeta_k at the
record's end, has at a later time t

    zeta(t) = Y(t) + exp(-(Lambda(t) - Lambda_k)) (zeta_k - Y_k).

The first record is virtual: the initial inputs held since t = -inf, so that
characteristics that begin inside the initial (steady-state) profile start from it
exactly (sec. 4.4). Records whose material has left the patch are dropped. If the
transit time exceeds `capacity` steps (a slow or stopped wheel), the oldest records are
folded into an anchor: the profile at the history horizon carried by material points
(particles) that move with the patch and are relaxed exactly; only reading it between
particles interpolates (linearly, spacing <= L / ANCHOR_POINTS).
"""
from __future__ import annotations

import numpy as np

from . import particles
from .friction import FOREVER, relax

ANCHOR_POINTS = 256


class CharacteristicHistory:
    """Bounded per-step input history for `n` tires sharing one clock."""

    def __init__(self, n: int, patch_length: float, period: float, capacity: int):
        self.n, self.length, self.period = n, float(patch_length), float(period)
        self.capacity = max(int(capacity), 2)
        size = 2 * self.capacity + 2
        # One packed array so that a query gathers every field of a record at once.
        self._records = np.zeros((n, size, 18))
        self._s = self._records[..., 0]         # travelled distance at record end, m
        self._w = self._records[..., 1]         # |omega r| held over the record, m/s
        self._lam = self._records[..., 2:4]     # integrated C0 at record end
        self._y = self._records[..., 4:6]       # running solution at record end, m
        self._vr = self._records[..., 6:8]
        self._c0 = self._records[..., 8:10]
        # Derived (derive_records), for the query zeta = Y(t) + e (P - Q exp(-alpha (S_k - S_q))),
        # e = exp(Lambda_k - Lambda(t)): 10:12 alpha = C0 / |omega r|, relaxation per metre of entry,
        # 1/m (inf if w = 0); 12:14 P = v_r / C0 - Y_k, m; 14:16 Q = v_r / C0 (0 where v_r = 0), m;
        # 16:18 the inflow rate alpha, 0 where w = 0.
        self._lo = self._hi = 0
        self._slot_base = (size * np.arange(n))[:, None, None]   # flat index of each tire's first record
        self._anchor: list | None = None       # per tire (positions, values) or None
        self._anchor_s = np.zeros(n)
        self._anchor_lam = np.zeros((n, 2))
        self._anchor_y = np.zeros((n, 2))

    # --- state
    def reset(self, w, vr, c0) -> None:
        """Start from the steady state of the held inputs: one virtual record ending now."""
        self._lo, self._hi = 0, 1
        self._s[:, 0] = 0.0
        self._lam[:, 0] = 0.0
        self._y[:, 0] = relax(vr, c0, np.inf)
        self._w[:, 0], self._vr[:, 0], self._c0[:, 0] = w, vr, c0
        self._derive(0)
        self._anchor = None

    def _derive(self, k: int) -> None:
        derive_records(self._records[:, k])

    @property
    def records(self) -> int:
        """Number of stored records, the virtual one included."""
        return self._hi - self._lo

    def append(self, record: np.ndarray, decay: np.ndarray) -> None:
        """Record one completed step: record = held_record(...) of its held inputs (n, 18), decay =
        exp(-C0 period) (n, 2)."""
        if self._hi == self._s.shape[1]:
            self._compact()
        last, new = self._records[:, self._hi - 1], self._records[:, self._hi]
        new[:] = record
        new[:, 0] += last[:, 0]
        new[:, 2:4] += last[:, 2:4]
        steady = record[:, 14:16]
        y = new[:, 4:6]
        np.subtract(last[:, 4:6], steady, out=y)
        y *= decay
        y += steady
        np.subtract(steady, y, out=new[:, 12:14])
        self._hi += 1
        self._drop_old()

    def load(self, records: np.ndarray) -> None:
        """Hold exactly these records (n, R, 18), oldest first, R <= capacity, no anchor: the
        history the live path has after the offline path ran the same steps."""
        count = records.shape[1]
        if count > self.capacity:
            raise ValueError("more records than the history holds")
        self._records[:, :count] = records
        self._lo, self._hi = 0, count
        self._anchor = None

    def _drop_old(self) -> None:
        now = self._s[:, self._hi - 1]
        # A record (other than the newest) whose end has travelled past L for every tire
        # can never be reached again: S only grows.
        while self._hi - self._lo > 2 and (now - self._s[:, self._lo] >= self.length).all():
            self._lo += 1
            self._anchor = None
        while self._hi - self._lo > self.capacity:
            self._fold_oldest()

    def _fold_oldest(self) -> None:
        """Move the oldest record into the particle anchor (bounded memory)."""
        k = self._lo
        if self._anchor is None:
            self._anchor = [self._profile_at_record(k, i) for i in range(self.n)]
        else:
            self._anchor = [self._advance_particles(i, k) for i in range(self.n)]
        self._anchor_s = self._s[:, k].copy()
        self._anchor_lam = self._lam[:, k].copy()
        self._anchor_y = self._y[:, k].copy()
        self._lo += 1

    def _profile_at_record(self, k: int, i: int):
        """Particles sampling z(t_k, .) of tire i at the end of record k, on [0, L]."""
        positions = self.length * np.linspace(0.0, 1.0, ANCHOR_POINTS + 1)[1:] ** 3
        s_query = self._s[:, k, None, None] - positions                             # (n, 1, P)
        zeros = np.zeros((self.n, 2))
        values, _ = self._closed_form(k, s_query, np.zeros((self.n, 1)), zeros, zeros)
        return positions, values[i, 0].copy()                                       # (P,), (P, 2)

    def _advance_particles(self, i: int, k: int):
        """Carry tire i's anchor particles through record k exactly."""
        positions, values = self._anchor[i]
        return particles.advance(positions, values, self._w[i, k], self._vr[i, k], self._c0[i, k],
                                 self.period, self.length / ANCHOR_POINTS, self.length)

    def _compact(self) -> None:
        lo, hi = self._lo, self._hi
        base_s, base_lam = self._s[:, lo].copy(), self._lam[:, lo].copy()
        self._records[:, :hi - lo] = self._records[:, lo:hi]
        self._s[:, :hi - lo] -= base_s[:, None]
        self._lam[:, :hi - lo] -= base_lam[:, None]
        self._anchor_s -= base_s
        self._anchor_lam -= base_lam
        self._lo, self._hi = 0, hi - lo

    # --- queries
    def bands(self, i: int):
        """The profile of tire i now, as closed-form bands (one per record), or None while an
        anchor holds part of it."""
        from .distributed import Bands

        if self._anchor is not None:
            return None
        lo, hi, last = self._lo, self._hi, self._hi - 1
        end = self._s[i, lo:hi]
        start = np.concatenate([[-np.inf], end[:-1]])
        a = np.exp(self._lam[i, lo:hi] - self._lam[i, last])
        b = self._y[i, last] - a * self._y[i, lo:hi]
        return Bands(self._s[i, last], start, end, self._w[i, lo:hi], self._vr[i, lo:hi], self._c0[i, lo:hi], a, b)

    def values_in_step(self, ends: np.ndarray, offsets: np.ndarray, record: np.ndarray):
        """z(t_n + s, xi0) for xi0 in `ends` (E,), s in `offsets` (n, Q) within the current step,
        whose held inputs are given by its held_record (n, 18). Returns (z (n, 2, E, Q),
        inflow_rate (n,)): the second is the fastest relaxation, seen in time at the ends, of the
        bands met, max C0_k |omega r| / |omega r|_k: the time scale on which z(t, b) varies (a
        boundary layer formed under other inputs passing b).

        With Y(t) = q + exp(-C0 s) (Y_n - q), q = v_r / C0, the query of the module doc reads
        zeta = q + exp(-C0 s) [(Y_n - q) + exp(Lambda_k - Lambda_n) (P_k - exp(-alpha_k d) Q_k)]
        with d = S_k - S_query >= 0."""
        w, c0, steady = record[:, 1], record[:, 8:10], record[:, 14:16]
        last = self._records[:, self._hi - 1]
        travel = w[:, None] * offsets                                             # (n, Q)
        s_query = (last[:, 0, None] + travel)[:, :, None] - ends                  # (n, Q, E)
        zeta, rec = self._closed_form(self._hi - 1, s_query, offsets, c0, steady)
        inflow = rec[..., 16:18].reshape(self.n, -1).max(axis=1) * w
        if self._anchor is not None:
            c0_s = c0[:, None, :] * offsets[..., None]
            y_eval = np.exp(-c0_s) * last[:, None, 4:6] + relax(record[:, None, 6:8], c0[:, None, :], offsets[..., None])
            zeta = self._from_anchor(zeta, s_query, last[:, None, 2:4] + c0_s, y_eval)
        if travel.max() >= ends[0]:
            zeta = self._entered_in_step(zeta, ends, travel, record)
        return zeta.transpose(0, 3, 2, 1), inflow

    def _closed_form(self, k: int, s_query: np.ndarray, offsets: np.ndarray, c0: np.ndarray, steady: np.ndarray):
        """zeta (n, Q, E, 2) at t_k + s (s = offsets (n, Q) under held C0 (n, 2) relaxing to steady
        (n, 2)) of the characteristics at S_query (n, Q, E), entered in records lo .. k, and those
        records (n, Q, E, 18); see values_in_step."""
        now = self._records[:, k]
        rec = self._records.reshape(-1, 18).take(self._entry_records(s_query, k + 1), axis=0)
        reach = np.minimum(s_query - rec[..., 0], 0.0)[..., None]               # -(entry to record end), m
        with np.errstate(invalid="ignore"):     # inf * 0 only past the last record: entered in this
            zeta = rec[..., 14:16] * np.exp(rec[..., 10:12] * reach)   # step, replaced by _entered_in_step
        np.subtract(rec[..., 12:14], zeta, out=zeta)
        zeta *= np.exp(rec[..., 2:4] - now[:, None, None, 2:4])
        zeta += (now[:, 4:6] - steady)[:, None, None, :]
        zeta *= np.exp(np.multiply(c0[:, None, :], -offsets[..., None]))[:, :, None, :]
        zeta += steady[:, None, None, :]
        return zeta, rec

    def _entry_records(self, s_query: np.ndarray, stop: int) -> np.ndarray:
        """Flat index (tire * slots + slot) of the record in which each characteristic entered: the
        first of records lo .. stop - 1 whose end is past s_query (n, Q, E), at most the last."""
        lo = self._lo
        index = np.empty(s_query.shape, dtype=np.int64)
        for i in range(self.n):
            index[i] = np.searchsorted(self._s[i, lo:stop], s_query[i], side="right")
        index += lo
        np.minimum(index, stop - 1, out=index)
        index += self._slot_base
        return index

    def _entered_in_step(self, zeta, ends, travel, record):
        """zeta (n, Q, E, 2) with the characteristics that entered during the current step, at
        the offsets where they reached their end, from z = 0 at entry."""
        fresh = travel[:, :, None] >= ends                                    # (n, Q, E)
        if not fresh.any():
            return zeta
        w = record[:, 1]
        transit = np.divide(ends[None, :], w[:, None], out=np.full((self.n, len(ends)), FOREVER),
                            where=w[:, None] > 0.0)
        entered = relax(record[:, None, 6:8], record[:, None, 8:10], transit[..., None])   # (n, E, 2)
        return np.where(fresh[..., None], entered[:, None], zeta)

    def _from_anchor(self, zeta, s_query, lam_eval, y_eval):
        """zeta (n, Q, E, 2) with the characteristics that entered before the records (S_query
        (n, Q, E) below the anchor's S) started from the anchor's particles; Lambda and Y at the
        evaluation times lam_eval, y_eval (n, Q, 2)."""
        for i in range(self.n):
            before = s_query[i] < self._anchor_s[i]
            if not np.any(before):
                continue
            positions, values = self._anchor[i]
            start = particles.interpolate(positions, values, self._anchor_s[i] - s_query[i][before])
            q_index = np.nonzero(before)[0]
            decay = np.exp(self._anchor_lam[i] - lam_eval[i, q_index])
            zeta[i][before] = y_eval[i, q_index] + decay * (start - self._anchor_y[i])
        return zeta


def held_record(w: np.ndarray, vr: np.ndarray, c0: np.ndarray, period: float) -> np.ndarray:
    """(n, 18) the record of a step of `period` s with held inputs (w (n,), vr, c0 (n, 2)) as
    increments: S = w period, Lambda = C0 period, Y = 0 and P = q; CharacteristicHistory.append
    adds the running values."""
    record = np.zeros((len(w), 18))
    record[:, 1], record[:, 6:8], record[:, 8:10] = w, vr, c0
    derive_records(record)
    np.multiply(w, period, out=record[:, 0])
    np.multiply(c0, period, out=record[:, 2:4])
    return record


def derive_records(records: np.ndarray) -> None:
    """Fill the query's derived fields (columns 10-17) of records (..., 18) from their inputs
    and end values."""
    w, vr, c0 = records[..., 1:2], records[..., 6:8], records[..., 8:10]
    moving = w > 0.0
    inflow, alpha, q = records[..., 16:18], records[..., 10:12], records[..., 14:16]
    with np.errstate(over="ignore"):                        # a creeping wheel: C0 / |omega r| -> inf
        np.divide(c0, np.where(moving, w, np.inf), out=inflow)   # 0 where w = 0 (unmasked: masked divides are slow)
    np.copyto(alpha, inflow)
    relaxing = c0 > 0.0
    np.copyto(alpha, np.inf, where=relaxing & ~moving)
    np.divide(vr, np.where(relaxing, c0, np.inf), out=q)    # 0 where c0 = 0
    np.subtract(q, records[..., 4:6], out=records[..., 12:14])
