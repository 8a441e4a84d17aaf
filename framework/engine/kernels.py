"""The controller's side of a simulation tick: one run's controller, or a batch's controllers.

A kernel computes, chunk by chunk, what the controllers need ahead (:meth:`Kernel.features`,
whose rows go to the tick), and then per tick maps the errors and states to ``(tau_fb,
tau_ff)``. The engine calls every kernel the same way, ``step(e, de, q, v, row)``:

- :class:`OneRun` is one controller: its ``step`` is the controller's own, with (nv,) arrays;
- :class:`Looped` steps B controllers one call each, with (B, nv) arrays (any controller);
- :class:`PDFamily` steps any mix of controllers that declare :class:`~rbfnn.controllers.PDTerms`
  in one set of (B, nv) array operations;
- :class:`Composite` joins a PD-family kernel and a looped one over disjoint runs.

A batched kernel's rows are the tick's index in the chunk. Its arithmetic is the per-run
:meth:`~rbfnn.controllers.Controller.step`'s, element by element (sums may round differently),
so a batched run reproduces its sequential one; :meth:`Kernel.finish` writes the learned state
back into the controllers with :meth:`~rbfnn.controllers.Controller.set_state`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ..controllers import Controller, PDTerms, check_step_output
from ..controllers.law import SwitchingDelta, integral_step, pd_feedback
from ..nodes import network_input
from ..rbf import StackedRBF

if TYPE_CHECKING:
    from collections.abc import Callable

__all__ = [
    "Kernel",
    "OneRun",
    "Looped",
    "PDFamily",
    "Composite",
    "batch_kernel",
    "joins_family",
    "FEATURE_BUDGET",
    "chunk_for",
]

#: Bytes the precomputed features of one chunk of ticks may take.
FEATURE_BUDGET = 256 * 2**20

Refs = Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]]


def chunk_for(ctrls: Sequence[Controller], chunk: int) -> int:
    """Ticks per chunk: ``chunk``, or fewer if the controllers' features need it."""
    per_tick = sum(c.feature_bytes for c in ctrls)
    return max(1, min(int(chunk), FEATURE_BUDGET // per_tick)) if per_tick else int(chunk)


class Kernel:
    """The controllers of a run or a batch, stepped as the engine does.

    Parameters
    ----------
    ctrls : sequence of Controller
        Set-up controllers, one per run.

    Attributes
    ----------
    step : callable
        ``step(e, de, q, v, row) -> (tau_fb, tau_ff)`` for one tick.
    """

    step: Callable[..., tuple[np.ndarray, np.ndarray]]

    def __init__(self, ctrls: Sequence[Controller]) -> None:
        self.ctrls = list(ctrls)
        self.B = len(self.ctrls)
        self.nv = self.ctrls[0].robot_.nv

    def features(self, t: np.ndarray, refs: Refs) -> Sequence[Any]:
        """Precompute a chunk; ``refs[i] = (q_d, v_d, a_d)`` of run ``i``, each (K, nv).

        Returns the rows that the ticks of the chunk pass to :attr:`step`.
        """
        return range(len(t))

    def check(self, out: Any) -> tuple[np.ndarray, np.ndarray]:
        """What the first tick's :attr:`step` returned, checked (a kernel of the framework's
        own is trusted)."""
        return out

    def finish(self) -> None:
        """Write the learned state back into the controllers."""

    def states(self) -> list[dict[str, np.ndarray]]:
        """Snapshots of every run's learned state, in run order (:meth:`Controller.snapshot`)."""
        return [c.snapshot() for c in self.ctrls]


class OneRun(Kernel):
    """One controller, stepped by its own :meth:`~rbfnn.controllers.Controller.step`."""

    def __init__(self, ctrl: Controller) -> None:
        super().__init__([ctrl])
        self.ctrl = ctrl
        self.step = ctrl.step

    def features(self, t, refs):
        F = self.ctrl.features(t, *refs[0])
        return [None] * len(t) if F is None else F

    def check(self, out):
        return check_step_output(self.ctrl, out, self.nv)


class Looped(Kernel):
    """One :meth:`~rbfnn.controllers.Controller.step` call per run (any controller)."""

    def __init__(self, ctrls: Sequence[Controller]) -> None:
        super().__init__(ctrls)
        self.steps = [(b, c.step) for b, c in enumerate(self.ctrls)]
        self.checked = False
        self.step = self._step

    def features(self, t, refs):
        F = [c.features(t, *r) for c, r in zip(self.ctrls, refs, strict=True)]
        self.rows = [[None] * len(t) if f is None else f for f in F]
        return range(len(t))

    def _step(self, E, DE, Q, V, j):
        FB = np.empty((self.B, self.nv))
        FF = np.empty((self.B, self.nv))
        rows = self.rows
        for b, step in self.steps:
            out = step(E[b], DE[b], Q[b], V[b], rows[b][j])
            if not self.checked:
                # As for one run: the first tick checks what each controller returns (a scalar
                # tau_ff would otherwise broadcast silently into FF[b]).
                out = check_step_output(self.ctrls[b], out, self.nv)
            FB[b], FF[b] = out
        self.checked = True
        return FB, FF


def joins_family(ctrl: Controller) -> PDTerms | None:
    """The controller's :class:`~rbfnn.controllers.PDTerms`, or None if it must be looped.

    Terms describe the ``step`` (and a network's ``learn``) of the class that declares them; a
    subclass that brings its own ``step`` or ``learn`` (and not its own ``pd_terms``) is looped.
    """
    if getattr(ctrl, "guarded_", False):  # the guard changed its learning error: its own step
        return None
    mro = type(ctrl).__mro__
    owner_terms = next(k for k in mro if "pd_terms" in k.__dict__)
    for method in ("step", "learn"):
        owner = next((k for k in mro if method in k.__dict__), None)
        if owner is not None and owner is not owner_terms:
            return None
    return ctrl.pd_terms()


class PDFamily(Kernel):
    """One kernel for any mix of controllers that declare :class:`~rbfnn.controllers.PDTerms`.

    ``e2 = DE + K1 E``, ``FB = K2 e2`` and ``FF = pre + KI I + W^T S``, where each run has only
    its own parts. Networks are grouped by node count; a group of R > 1 runs keeps its
    weights as one (R, nv, m) array, so each tick is a handful of batched operations whatever R
    is; a network alone in its group runs its controller's own one-run law.
    """

    def __init__(self, ctrls: Sequence[Controller], terms: Sequence[PDTerms]) -> None:
        super().__init__(ctrls)
        cs = self.ctrls
        self.K1 = np.array([tm.K1 for tm in terms])
        self.K2 = np.array([tm.K2 for tm in terms])
        self.pre = [b for b, tm in enumerate(terms) if tm.feedforward]
        self.pid = [b for b, tm in enumerate(terms) if tm.KI is not None]
        if self.pid:
            self.KI = np.zeros((self.B, self.nv))
            self.I = np.zeros((self.B, self.nv))
            self.dtI = np.zeros((self.B, 1))
            for b in self.pid:
                self.KI[b], self.I[b] = terms[b].KI, cs[b].state()["integral"]
                self.dtI[b] = cs[b].dt_
        by_m: dict[int, list[int]] = {}
        for b, tm in enumerate(terms):
            if tm.network is not None:
                by_m.setdefault(tm.network.m, []).append(b)
        # A network alone in its group runs its own one-run law (BLAS gemv/dger on (m, nv)),
        # which beats (1, nv, m) batched arithmetic; larger groups are vectorised.
        self.single = [ix[0] for ix in by_m.values() if len(ix) == 1]
        self.learn = [(b, terms[b].network.learn) for b in self.single]
        self.nets = [
            _NetGroup([cs[b] for b in ix], [terms[b] for b in ix], ix, self.B)
            for ix in by_m.values()
            if len(ix) > 1
        ]
        # Without networks nothing adds into ff in place: one read-only zero serves every tick.
        self._no_ff = None if (self.nets or self.single) else np.zeros((self.B, self.nv))
        if self._no_ff is not None:
            self._no_ff.flags.writeable = False
        self.step = self._step

    def features(self, t, refs):
        if self.pre:
            self.PRE = np.zeros((len(t), self.B, self.nv))
            for b in self.pre:
                self.PRE[:, b] = self.ctrls[b].features(t, *refs[b])
        self.F1 = [(b, learn, self.ctrls[b].features(t, *refs[b])) for b, learn in self.learn]
        for g in self.nets:
            g.features(t, refs)
        return range(len(t))

    def _step(self, E, DE, Q, V, j):
        e2, fb = pd_feedback(E, DE, self.K1, self.K2)
        if self.pre:
            ff = self.PRE[j]
        else:
            ff = np.zeros_like(e2) if self._no_ff is None else self._no_ff
        if self.pid:
            ff = ff + integral_step(self.I, e2, self.KI, self.dtI)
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
            self.ctrls[b].set_state({"integral": self.I[b].copy()})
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
            out[b] = self.ctrls[b].snapshot()
        for g in self.nets:
            weights = g.W.transpose(0, 2, 1).copy()  # (R, m, nv): each run's (m, nv) weights
            switched = g.switched.copy()
            for r, b in enumerate(g.runs):
                out[b] = {"weights": weights[r], "switched": switched[r]}
        return out


class _NetGroup:
    """R networks with the same node count m, stepped together (see :class:`PDFamily`)."""

    def __init__(self, ctrls, terms, runs, B):
        self.ctrls, self.runs = ctrls, list(runs)
        self.R = len(ctrls)
        self.all = self.R == B
        self.idx = np.array(self.runs)
        states = [c.state() for c in ctrls]
        self.W = np.ascontiguousarray(np.stack([st["weights"].T for st in states]))
        self.switched = np.array([st["switched"] for st in states])
        self.law = SwitchingDelta.stack([tm.network.law for tm in terms])
        self.law.reset(self.W)
        # Runs that track one reference get their features in one BLAS product (seeds,
        # widths), when their features are their Gaussian layers'; made at the first such chunk.
        self.layers = [tm.network.rbf for tm in terms]
        self.plain = all(rbf is not None for rbf in self.layers)
        self.stacked: StackedRBF | None = None
        self.buf = np.empty((0, self.R, terms[0].network.m))  # reused chunk after chunk

    def features(self, t, refs):
        K = len(t)
        if len(self.buf) < K:
            self.buf = np.empty((K, *self.buf.shape[1:]))
        S = self.buf[:K]  # (K, R, m)
        first = refs[self.runs[0]]
        if self.plain and all(refs[b] is first for b in self.runs):
            if self.stacked is None:
                self.stacked = StackedRBF(self.layers)
            self.stacked(network_input(*first), out=S)
        else:
            for r, (c, b) in enumerate(zip(self.ctrls, self.runs, strict=True)):
                S[:, r] = c.features(t, *refs[b])
        self.S = S
        self.Snorm = np.sqrt(np.einsum("krm,krm->kr", S, S))  # (K, R)

    def step(self, j, e2_all, ff_all):
        e2 = e2_all if self.all else e2_all[self.idx]
        ffn = self.law.step(self.W, self.S[j], e2, self.switched, self.Snorm[j])
        if self.all:
            ff_all += ffn
        else:
            ff_all[self.idx] += ffn

    def finish(self):
        for r, c in enumerate(self.ctrls):
            c.set_state({"weights": self.W[r].T, "switched": self.switched[r].copy()})


class Composite(Kernel):
    """Several kernels over disjoint index sets of one batch."""

    def __init__(self, ctrls: Sequence[Controller], parts: Sequence[tuple[np.ndarray, Kernel]]):
        super().__init__(ctrls)
        self.parts = list(parts)
        self.step = self._step

    def features(self, t, refs):
        for idx, kernel in self.parts:
            kernel.features(t, [refs[b] for b in idx])
        return range(len(t))

    def _step(self, E, DE, Q, V, j):
        FB = np.empty((self.B, self.nv))
        FF = np.empty((self.B, self.nv))
        for idx, kernel in self.parts:
            FB[idx], FF[idx] = kernel.step(E[idx], DE[idx], Q[idx], V[idx], j)
        return FB, FF

    def finish(self):
        for _, kernel in self.parts:
            kernel.finish()

    def states(self):
        out: list[dict[str, np.ndarray]] = [{} for _ in range(self.B)]
        for idx, kernel in self.parts:
            for b, st in zip(idx, kernel.states(), strict=True):
                out[int(b)] = st
        return out


def batch_kernel(ctrls: Sequence[Controller]) -> Kernel:
    """The fastest kernel for a batch: the PD-family kernel where it applies, a loop elsewhere."""
    terms = [joins_family(c) for c in ctrls]
    family = [b for b, tm in enumerate(terms) if tm is not None]
    others = [b for b, tm in enumerate(terms) if tm is None]
    if not others:
        return PDFamily(ctrls, terms)
    if len(family) < 4:
        # Gathering rows for a few family runs costs more than stepping them one by one.
        return Looped(ctrls)
    return Composite(
        ctrls,
        [
            (np.array(family), PDFamily([ctrls[b] for b in family], [terms[b] for b in family])),
            (np.array(others), Looped([ctrls[b] for b in others])),
        ],
    )
