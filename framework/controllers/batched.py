"""Vectorised controller steps for batched simulation.

In a batch, the runs' controllers are stepped together with (B, nv) arrays instead of B calls.
The PD family (PD, PID, MBFF, RBFNN, in any mix) shares one kernel, because each member is
``tau = K2 e2 + feedforward`` with a feedforward made of up to three parts: a precomputed model
term (MBFF), an integral of ``e2`` (PID) and a network ``W^T S(Z_d)`` (RBFNN-O, RBFNN-L). This is
the paper's own reading of PID as a special case of the adaptive RBFNN. Other controllers
(computed torque, user classes) are stepped one call per run.

The arithmetic is the per-run :meth:`Controller.step`'s, element by element (sums may round
differently), so a batched run reproduces its sequential one. :meth:`BatchStep.finish` writes the
learned state back into each controller at the end.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..rbf import StackedRBF

if TYPE_CHECKING:
    from .base import Controller

__all__ = ["BatchStep", "LoopedStep", "PDFamilyStep", "CompositeStep", "batch_step"]


class BatchStep:
    """The vectorised step of a group of runs.

    Parameters
    ----------
    ctrls : sequence of Controller
        Set-up controllers, one per run of the group.
    """

    def __init__(self, ctrls: Sequence[Controller]) -> None:
        self.ctrls = list(ctrls)
        self.B = len(self.ctrls)
        self.nv = self.ctrls[0].robot_.nv

    def features(self, t: np.ndarray, refs: Sequence[tuple[np.ndarray, ...]]) -> None:
        """Precompute a chunk; ``refs[i] = (q_d, v_d, a_d)`` of run ``i``, each (K, nv)."""

    def __call__(
        self, j: int, E: np.ndarray, DE: np.ndarray, Q: np.ndarray, V: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Tick ``j`` of the chunk: errors and states (B, n) -> ``(FB, FF)``, each (B, nv)."""
        raise NotImplementedError

    def finish(self) -> None:
        """Write the learned state back into the controllers."""

    def states(self) -> list[dict[str, np.ndarray]]:
        """Snapshots of every run's learned state, in run order (as :meth:`Controller.state`)."""
        return [c.state() for c in self.ctrls]


class LoopedStep(BatchStep):
    """One :meth:`Controller.step` call per run (any controller)."""

    def __init__(self, ctrls):
        from .base import check_step_output  # base imports this module

        super().__init__(ctrls)
        self.steps = [(b, c.step) for b, c in enumerate(self.ctrls)]
        self.check = check_step_output
        self.checked = False

    def features(self, t, refs):
        F = [c.features(t, *r) for c, r in zip(self.ctrls, refs)]
        self.rows = [[None] * len(t) if f is None else f for f in F]

    def __call__(self, j, E, DE, Q, V):
        FB = np.empty((self.B, self.nv))
        FF = np.empty((self.B, self.nv))
        rows = self.rows
        for b, step in self.steps:
            out = step(E[b], DE[b], Q[b], V[b], rows[b][j])
            if not self.checked:
                # As in simulate: the first tick checks what each controller returns (a scalar
                # tau_ff would otherwise broadcast silently into FF[b]).
                out = self.check(self.ctrls[b], out, self.nv)
            FB[b], FF[b] = out
        self.checked = True
        return FB, FF


class PDFamilyStep(BatchStep):
    """One kernel for any mix of PD, PID, MBFF and RBFNN controllers.

    ``e2 = DE + K1 E``, ``FB = K2 e2`` and ``FF = pre + KI I + W^T S``, where each run has only
    its own parts. RBFNN runs are grouped by node count; a group of R > 1 runs keeps its
    weights as one (R, nv, m) array, so each tick is a handful of batched operations whatever R
    is; a network alone in its group runs its own :meth:`RBFNN.step`.
    """

    def __init__(self, ctrls):
        from .mbff import MBFF
        from .pid import PID
        from .rbfnn import RBFNN

        super().__init__(ctrls)
        cs = self.ctrls
        self.K1 = np.array([c.K1_ for c in cs])
        self.K2 = np.array([c.K2_ for c in cs])
        self.pre = [b for b, c in enumerate(cs) if isinstance(c, MBFF)]
        self.pid = [b for b, c in enumerate(cs) if isinstance(c, PID)]
        if self.pid:
            self.KI = np.zeros((self.B, self.nv))
            self.I = np.zeros((self.B, self.nv))
            self.dtI = np.zeros((self.B, 1))
            for b in self.pid:
                self.KI[b], self.I[b], self.dtI[b] = cs[b].KI_, cs[b].integral_, cs[b].dt_
        by_m: dict[int, list[int]] = {}
        for b, c in enumerate(cs):
            if isinstance(c, RBFNN):
                by_m.setdefault(c.rbf_.m, []).append(b)
        # A network alone in its group runs its own scalar step (BLAS gemv/dger on (m, nv)),
        # which beats (1, nv, m) batched arithmetic; larger groups are vectorised.
        self.single = [ix[0] for ix in by_m.values() if len(ix) == 1]
        self.nets = [
            _NetGroup([cs[b] for b in ix], ix, self.B) for ix in by_m.values() if len(ix) > 1
        ]
        # Without networks nothing adds into ff in place: one read-only zero serves every tick,
        # as PDController._no_ff does for one run.
        self._no_ff = None if (self.nets or self.single) else np.zeros((self.B, self.nv))
        if self._no_ff is not None:
            self._no_ff.flags.writeable = False

    def features(self, t, refs):
        if self.pre:
            self.PRE = np.zeros((len(t), self.B, self.nv))
            for b in self.pre:
                self.PRE[:, b] = self.ctrls[b].features(t, *refs[b])
        self.F1 = [
            (b, self.ctrls[b].learn, self.ctrls[b].features(t, *refs[b])) for b in self.single
        ]
        for g in self.nets:
            g.features(t, refs)

    def __call__(self, j, E, DE, Q, V):
        e2 = DE + self.K1 * E
        fb = self.K2 * e2
        if self.pre:
            ff = self.PRE[j]
        else:
            ff = np.zeros_like(e2) if self._no_ff is None else self._no_ff
        if self.pid:
            ff = ff + self.KI * self.I
            self.I += self.dtI * e2
        if self.nets or self.single:
            if self.pre and not self.pid:
                ff = ff.copy()  # PRE[j] is a view into the precomputed chunk
            for b, learn, F in self.F1:
                ff[b] += learn(e2[b], F[j])
            for g in self.nets:
                g.step(j, e2, ff)
        return fb, ff

    def finish(self):
        for b in self.pid:
            self.ctrls[b].integral_ = self.I[b].copy()
        for g in self.nets:
            g.finish()

    def states(self):
        # One copy per group of networks instead of one per run: half the time of a B = 64
        # batch's snapshot.
        out: list[dict[str, np.ndarray]] = [{} for _ in range(self.B)]
        if self.pid:
            integral = self.I.copy()
            for b in self.pid:
                out[b] = {"integral": integral[b]}
        for b in self.single:
            out[b] = self.ctrls[b].state()
        for g in self.nets:
            weights = g.W.transpose(0, 2, 1).copy()  # (R, m, nv): each run's (m, nv) weights
            for r, b in enumerate(g.runs):
                out[b] = {"weights": weights[r]}
        return out


class _NetGroup:
    """R RBFNN runs with the same node count m, stepped together (see :class:`PDFamilyStep`)."""

    def __init__(self, nets, runs, B):
        self.nets, self.runs = nets, list(runs)
        self.R = len(nets)
        self.all = self.R == B
        self.idx = np.array(self.runs)
        self.W = np.ascontiguousarray(np.stack([c.weights_.T for c in nets]))
        self.gdt = np.array([c._gdt for c in nets])
        self.leak = np.array([c._leak for c in nets])
        self.w0sq = np.array([[c._w0sq] for c in nets])
        self.w0check = np.array([c._w0_check for c in nets])
        self.bound = np.array([c._bound for c in nets])
        self.switched = np.array([c.switched_ for c in nets])
        from .rbfnn import RBFNN, network_input

        self.network_input = network_input

        # Runs that track one reference get their features in one BLAS product (seeds,
        # widths), when their features are RBFNN's own; made at the first such chunk.
        self.plain = all(type(c).features is RBFNN.features for c in nets)
        self.stacked: StackedRBF | None = None
        self.buf = np.empty((0, self.R, nets[0].rbf_.m))  # reused chunk after chunk

    def features(self, t, refs):
        K = len(t)
        if len(self.buf) < K:
            self.buf = np.empty((K, *self.buf.shape[1:]))
        S = self.buf[:K]  # (K, R, m)
        first = refs[self.runs[0]]
        if self.plain and all(refs[b] is first for b in self.runs):
            if self.stacked is None:
                self.stacked = StackedRBF([c.rbf_ for c in self.nets])
            self.stacked(self.network_input(*first), out=S)
        else:
            for r, (c, b) in enumerate(zip(self.nets, self.runs)):
                S[:, r] = c.features(t, *refs[b])
        self.S = S
        self.Snorm = np.sqrt(np.einsum("krm,krm->kr", S, S))  # (K, R)

    def step(self, j, e2_all, ff_all):
        W, S = self.W, self.S[j]
        e2 = e2_all if self.all else e2_all[self.idx]
        ge2 = self.gdt * e2
        ffn = np.matmul(W, S[:, :, None])[:, :, 0]
        check = self.bound >= self.w0check
        anycheck = check.any()
        if anycheck:
            # Same rule as RBFNN.step: exact column norms where the bound may reach W0.
            norms2 = np.einsum("rnm,rnm->rn", W, W)
            on = (norms2 >= self.w0sq) & check[:, None]
            if on.any():
                self.switched += on
                W -= (self.leak * on)[:, :, None] * W
        W += ge2[:, :, None] * S[:, None, :]
        self.bound += np.sqrt(np.einsum("rn,rn->r", ge2, ge2)) * self.Snorm[j]
        if anycheck:
            exact = np.sqrt(np.einsum("rnm,rnm->rn", W, W).max(axis=1))
            self.bound[check] = exact[check]
        if self.all:
            ff_all += ffn
        else:
            ff_all[self.idx] += ffn

    def finish(self):
        for r, c in enumerate(self.nets):
            c.set_weights(self.W[r].T)
            c.switched_ = self.switched[r].copy()


class CompositeStep(BatchStep):
    """Several steps over disjoint index sets of one batch."""

    def __init__(self, ctrls, parts: Sequence[tuple[np.ndarray, BatchStep]]):
        super().__init__(ctrls)
        self.parts = list(parts)

    def features(self, t, refs):
        for idx, step in self.parts:
            step.features(t, [refs[b] for b in idx])

    def __call__(self, j, E, DE, Q, V):
        FB = np.empty((self.B, self.nv))
        FF = np.empty((self.B, self.nv))
        for idx, step in self.parts:
            FB[idx], FF[idx] = step(j, E[idx], DE[idx], Q[idx], V[idx])
        return FB, FF

    def finish(self):
        for _, step in self.parts:
            step.finish()

    def states(self):
        out: list[dict[str, np.ndarray]] = [{} for _ in range(self.B)]
        for idx, step in self.parts:
            for b, st in zip(idx, step.states()):
                out[int(b)] = st
        return out


def batch_step(ctrls: Sequence[Controller]) -> BatchStep:
    """The fastest step for a batch: the PD-family kernel where it applies, a loop elsewhere.

    A class joins the PD-family kernel by naming it in its own body (``Batch =
    PDFamilyStep``); a subclass that does not (and may have changed :meth:`step`) is looped.
    """
    family = [b for b, c in enumerate(ctrls) if type(c).__dict__.get("Batch") is PDFamilyStep]
    others = [b for b in range(len(ctrls)) if b not in family]
    if not others:
        return PDFamilyStep(ctrls)
    if len(family) < 4:
        # Gathering rows for a few family runs costs more than stepping them one by one.
        return LoopedStep(ctrls)
    return CompositeStep(
        ctrls,
        [
            (np.array(family), PDFamilyStep([ctrls[b] for b in family])),
            (np.array(others), LoopedStep([ctrls[b] for b in others])),
        ],
    )
