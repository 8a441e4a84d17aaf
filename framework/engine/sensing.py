"""What the controller measures of the plant: encoders, noise, a velocity estimate, a delay.

A real arm's controller does not read the plant's state. It reads encoder counts (a position
rounded to the nearest count), with some noise, a velocity that a sensor gives or that is
estimated from those positions, and all of it some ticks late. :class:`Sensing` describes that
chain per joint; each link is off by default, and with every link off the engine reads the
exact state as it always does (:attr:`Sensing.ideal`), bit for bit.

The chain of one tick ``k``, in joint coordinates (``Robot.angles``: one per velocity DOF, a
continuous joint's angle in (-pi, pi]):

1. ``x_k = res * round(q_k / res)``: the encoder, ``res = 2 pi / counts`` rad on a rotary
   joint, ``encoder_resolution_m`` on a prismatic one (no encoder: ``x_k = q_k``);
2. ``y_k = x_k + position_noise * n_k``, ``n_k`` standard normal, white, seeded;
3. the velocity: the plant's (``"true"``); a sensor's, ``v_k + velocity_noise * m_k``
   (``"sensor"``); or the backward difference ``(y_k - y_{k-1}) / dt`` (``"diff"``), through
   a first-order low-pass ``w_k = w_{k-1} + alpha (d_k - w_{k-1})`` with ``alpha = 1 -
   exp(-2 pi f_c dt)`` when a cutoff ``f_c`` is given (``"diff:200"``): the exact sampling of
   ``1 / (1 + s / (2 pi f_c))`` for an input held over each tick. The estimate starts from the
   plant's initial velocity, as if it had run before the start;
4. the controller of tick ``k`` sees the measurement of tick ``max(k - delay, 0)``;
5. it compares that measurement with the reference as the same chain reports it
   (``align_reference``, on by default): the reference's positions pass the velocity estimate
   and the delay of steps 3 and 4, without the encoder and the noise, so an arm exactly on its
   reference shows no error however long the chain's lag. The feedforward (``Z_d`` of the
   RBFNN, the model's torque of MBFF) takes the reference of tick ``k``.

The same bank measures one run's (nv,) state or a batch's (B, nv) states, each run with its own
settings and its own noise streams (one per run and per signal, from its seed), so a batch
equals its runs one by one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ParameterError
from ..validation import as_gain
from .settings import check_delay, jsonable, off, seed_value, settings_repr, ticks

if TYPE_CHECKING:
    from rbfnn.robots import Robot

__all__ = ["Sensing", "SensorBank", "VELOCITY_SOURCES", "parse_velocity"]

#: Where the controller's velocity comes from.
VELOCITY_SOURCES = ("true", "sensor", "diff")


def parse_velocity(spec: Any, owner: str = "Sensing") -> tuple[str, float | None]:
    """``"true"``, ``"sensor"``, ``"diff"`` or ``"diff:HZ"`` -> (source, cutoff in Hz or None).

    Raises
    ------
    rbfnn.errors.ParameterError
        Anything else, or a cutoff that is not a positive number.
    """
    text = str(spec).strip().lower()
    source, _, cutoff = text.partition(":")
    if source not in VELOCITY_SOURCES or (cutoff and source != "diff"):
        raise ParameterError(
            f"The 'velocity' parameter of {owner} must be one of 'true', 'sensor', 'diff' or "
            f"'diff:HZ' (a backward difference through a first-order low-pass of cutoff HZ). "
            f"Got {spec!r} instead."
        )
    if not cutoff:
        return source, None
    try:
        hz = float(cutoff)
    except ValueError:
        hz = math.nan
    if not (math.isfinite(hz) and hz > 0):
        raise ParameterError(
            f"The cutoff of the 'velocity' parameter of {owner} must be a positive number of "
            f"Hz, as in 'diff:200'. Got {spec!r} instead."
        )
    return source, hz


class Sensing:
    """What the controller measures, per joint (see the module's notes for the chain).

    Every value is a scalar for all joints or one per velocity DOF (nv,).

    Parameters
    ----------
    encoder_counts : float or array_like, optional
        Counts per turn of each rotary joint's encoder (e.g. ``2**17``); a prismatic joint
        takes ``encoder_resolution_m``. None or 0 on a joint: no quantization there.
    encoder_resolution_m : float or array_like, optional
        Metres per count of each prismatic joint's encoder (rotary joints ignore it).
    position_noise : float or array_like
        Standard deviation of white noise on the measured position, rad (m on a prismatic
        joint).
    velocity : {"true", "sensor", "diff", "diff:HZ"}
        The velocity the controller sees: the plant's, a sensor's (with ``velocity_noise``),
        or the backward difference of the measured positions, optionally through a first-order
        low-pass of cutoff HZ (below the Nyquist rate ``1 / (2 dt)``).
    velocity_noise : float or array_like
        Standard deviation of a velocity sensor's white noise, rad/s (``velocity="sensor"``).
    delay : int
        Ticks between a measurement and the controller's use of it.
    seed : int
        Seed of the noise; each signal draws from its own stream of it.
    align_reference : bool
        Whether the controller compares its measurement with the reference as the same chain
        would report it (the default): delayed by ``delay`` and with its velocity estimated as
        the measured one is, without the encoder and the noise. A controller knows its own
        filter and its bus's delay, and a measurement ``delay`` ticks old compared with today's
        reference reads ``q'_d delay dt`` of motion as error (a 20 Hz filter's 8 ms, ``q''_d
        / (2 pi 20)`` of velocity). False compares it with the reference of the tick itself.
        The feedforward always takes the reference of the tick.
    """

    def __init__(
        self,
        *,
        encoder_counts: Any = None,
        encoder_resolution_m: Any = None,
        position_noise: Any = 0.0,
        velocity: str = "true",
        velocity_noise: Any = 0.0,
        delay: int = 0,
        seed: int = 0,
        align_reference: bool = True,
    ) -> None:
        for name, val in (
            ("encoder_counts", encoder_counts),
            ("encoder_resolution_m", encoder_resolution_m),
        ):
            if val is not None:
                as_gain(val, name, "Sensing", allow_zero=True)
        as_gain(position_noise, "position_noise", "Sensing", allow_zero=True)
        as_gain(velocity_noise, "velocity_noise", "Sensing", allow_zero=True)
        self.source, self.cutoff = parse_velocity(velocity)
        if np.any(np.asarray(velocity_noise, dtype=float) > 0) and self.source != "sensor":
            raise ParameterError(
                "The 'velocity_noise' parameter of Sensing is the noise of a velocity sensor: "
                f"it needs velocity='sensor'. Got velocity={velocity!r} instead."
            )
        self.encoder_counts = encoder_counts
        self.encoder_resolution_m = encoder_resolution_m
        self.position_noise = position_noise
        self.velocity = velocity
        self.velocity_noise = velocity_noise
        self.delay = ticks(delay, "delay", "Sensing")
        self.seed = seed_value(seed, "Sensing")
        if not isinstance(align_reference, (bool, np.bool_)):
            raise ParameterError(
                "The 'align_reference' parameter of Sensing must be True or False. "
                f"Got {align_reference!r} instead."
            )
        self.align_reference = bool(align_reference)

    @property
    def ideal(self) -> bool:
        """Whether the controller reads the exact state at once (every link off)."""
        return (
            off(self.encoder_counts)
            and off(self.encoder_resolution_m)
            and off(self.position_noise)
            and self.source == "true"
            and self.delay == 0
        )

    def params(self) -> dict[str, Any]:
        """JSON-able settings, enough to build the same sensing again."""
        return {
            "encoder_counts": jsonable(self.encoder_counts),
            "encoder_resolution_m": jsonable(self.encoder_resolution_m),
            "position_noise": jsonable(self.position_noise),
            "velocity": self.velocity,
            "velocity_noise": jsonable(self.velocity_noise),
            "delay": self.delay,
            "seed": self.seed,
            "align_reference": self.align_reference,
        }

    def resolution(self, robot: Robot) -> np.ndarray:
        """Each velocity DOF's count, (nv,) rad or m; 0 where there is no encoder."""
        nv = robot.nv
        res = np.zeros(nv)
        if not off(self.encoder_counts):
            counts = as_gain(self.encoder_counts, "encoder_counts", "Sensing", nv, allow_zero=True)
            with np.errstate(divide="ignore"):
                res = np.where(counts > 0, 2 * np.pi / counts, 0.0)
            res[robot.prismatic] = 0.0
        if not off(self.encoder_resolution_m):
            metres = as_gain(
                self.encoder_resolution_m, "encoder_resolution_m", "Sensing", nv, allow_zero=True
            )
            res[robot.prismatic] = metres[robot.prismatic]
        return res

    def check(self, robot: Robot, dt: float, n_ticks: int, owner: str = "simulate") -> None:
        """Check the settings against an arm, a control period and a run's length.

        Raises
        ------
        rbfnn.errors.ParameterError
            A value of the wrong length, a cutoff at or above the Nyquist rate, or a delay as
            long as the run.
        """
        self.resolution(robot)
        nv = robot.nv
        as_gain(self.position_noise, "position_noise", "Sensing", nv, allow_zero=True)
        as_gain(self.velocity_noise, "velocity_noise", "Sensing", nv, allow_zero=True)
        if self.cutoff is not None and self.cutoff >= 0.5 / dt:
            raise ParameterError(
                f"The cutoff of the 'velocity' parameter of Sensing must be below the Nyquist "
                f"rate of the control loop, {0.5 / dt:g} Hz at a period of {dt:g} s. Got "
                f"{self.cutoff:g} Hz instead."
            )
        check_delay(self.delay, n_ticks, "Sensing", owner)

    def __repr__(self) -> str:
        params = self.params()
        if params["align_reference"]:  # the default: not shown
            del params["align_reference"]
        else:
            params["align_reference"] = "off"
        return settings_repr("Sensing", params, (None, 0, 0.0, "true"))


class SensorBank:
    """The measurement chain of one run, or of B runs in lockstep.

    Parameters
    ----------
    sensings : sequence of Sensing
        One per run; each checked (:meth:`Sensing.check`).
    robot : Robot
        The arm (joint kinds and the configuration map).
    dt : float
        Control period, s.
    q0, v0 : numpy.ndarray
        The plant's initial state, (nq,), (nv,) or (B, nq), (B, nv): the velocity estimate
        starts from ``v0``.
    batched : bool
        Whether the arrays are a batch's (B, n).

    Attributes
    ----------
    delay : int
        The largest delay of the runs (the depth of the history kept).
    """

    def __init__(
        self,
        sensings: Sequence[Sensing],
        robot: Robot,
        dt: float,
        q0: np.ndarray,
        v0: np.ndarray,
        batched: bool,
    ) -> None:
        nv, self.robot, self.dt = robot.nv, robot, dt
        self.batched = batched
        self.vector_space = robot.nq == nv
        self.wrap = robot.continuous.copy()
        shape = (len(sensings), nv) if batched else (nv,)

        def per_run(get) -> np.ndarray:
            rows = np.array([get(s) for s in sensings], dtype=float)
            return rows.reshape(shape)

        self.res = per_run(lambda s: s.resolution(robot))
        self.quantized = bool(np.any(self.res > 0))
        self.inv_res = np.where(self.res > 0, 1.0 / np.where(self.res > 0, self.res, 1.0), 0.0)
        self.p_sigma = per_run(
            lambda s: as_gain(s.position_noise, "position_noise", "Sensing", nv, allow_zero=True)
        )
        self.v_sigma = per_run(
            lambda s: as_gain(s.velocity_noise, "velocity_noise", "Sensing", nv, allow_zero=True)
        )
        self.p_noisy = bool(np.any(self.p_sigma > 0))
        self.v_noisy = bool(np.any(self.v_sigma > 0))
        sources = [s.source for s in sensings]
        self.sensor_v = per_run(lambda s: np.full(nv, s.source == "sensor"))
        self.diff_v = per_run(lambda s: np.full(nv, s.source == "diff"))
        self.any_diff = "diff" in sources
        self.mixed_v = len(set(sources)) > 1
        self.alpha = per_run(
            lambda s: np.full(
                nv, 1.0 if s.cutoff is None else -math.expm1(-2 * math.pi * s.cutoff * dt)
            )
        )
        self.filtered = bool(np.any(self.alpha < 1.0))
        self.delays = np.array([s.delay for s in sensings])
        self.delay = int(self.delays.max())
        # One stream per run and signal: enabling one signal leaves the other's draws as they are.
        seqs = [np.random.SeedSequence(s.seed).spawn(2) for s in sensings]
        self.p_rng = [np.random.default_rng(sq[0]) for sq in seqs]
        self.v_rng = [np.random.default_rng(sq[1]) for sq in seqs]
        self.P = self.Vn = None
        self.aligned = np.array([s.align_reference for s in sensings])  # per run
        self.plant_chain = _Chain(self, q0, v0)
        self.reference_chain = _Chain(self, q0, v0) if self.aligned.any() else None

    def chunk(self, K: int) -> None:
        """Draw the noise of the next ``K`` ticks (run by run, from each run's own streams)."""
        nv = self.robot.nv
        if self.p_noisy:
            draws = [rng.standard_normal((K, nv)) for rng in self.p_rng]
            self.P = (np.stack(draws, axis=1) if self.batched else draws[0]) * self.p_sigma
        if self.v_noisy:
            draws = [rng.standard_normal((K, nv)) for rng in self.v_rng]
            self.Vn = (np.stack(draws, axis=1) if self.batched else draws[0]) * self.v_sigma

    def _positions(self, x: np.ndarray, j: int | None) -> np.ndarray:
        """Encoder then noise on joint coordinates ``x`` (row ``j`` of the chunk's noise)."""
        if self.quantized:
            x = np.where(self.res > 0, np.round(x * self.inv_res) * self.res, x)
        if self.p_noisy and j is not None:
            x = x + self.P[j]
        return x

    def measure(
        self, q: np.ndarray, v: np.ndarray, k: int, j: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """What the controller sees at tick ``k`` (row ``j`` of the chunk): ``(q_m, v_m)``.

        ``q, v`` are the plant's state at the tick; the result has their shapes (``q_m`` on the
        configuration manifold).
        """
        y = self._positions(self.robot.angles(q), j)
        return self.plant_chain.step(y, v, k, self.Vn[j] if self.v_noisy else None)

    def references(
        self, QD: np.ndarray, VD: np.ndarray, base: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """The reference the controller compares its measurement with at the ticks of a chunk.

        ``QD, VD`` are the reference's configurations and velocities of ticks ``base``,
        ``base + 1``, ... (as :meth:`rbfnn.engine.recording.Recorder.reference` gives them).
        Where ``align_reference`` is on, they pass the chain's velocity estimate and delay,
        without the encoder and the noise: what the chain would report of an arm exactly on the
        reference. Elsewhere they are returned as they are. The reference does not depend on
        the plant, so the whole chunk is done at once; call it once per chunk, in order.
        """
        if self.reference_chain is None:
            return QD, VD
        qa, va = self.reference_chain.run(self.robot.angles(QD), VD, base)
        if self.aligned.all():
            return qa, va
        mask = self.aligned[None, :, None]  # a batch whose runs differ
        return np.where(mask, qa, QD), np.where(mask, va, VD)

    def reference(self, q_d: np.ndarray, v_d: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`references` of the one tick ``k``."""
        qa, va = self.references(np.asarray(q_d)[None], np.asarray(v_d)[None], k)
        return qa[0], va[0]


class _Chain:
    """The velocity estimate and the delay of a :class:`SensorBank`, on one signal.

    The bank steps one tick by tick for the plant's measured positions (:meth:`step`) and, with
    ``align_reference``, runs a second over each chunk of the reference (:meth:`run`), so that
    both pass the same estimator and the same delay; ``tests/test_sensing.py`` holds the two to
    each other.
    """

    def __init__(self, bank: SensorBank, q0: np.ndarray, v0: np.ndarray) -> None:
        self.bank = bank
        # The previous position and velocity estimate, set at the first tick.
        self.prev_y = self.prev_w = None
        depth = bank.delay + 1
        # step's ring of the last delay + 1 ticks; run's last delay ticks before its chunk.
        self.hist_q = np.empty((depth, *np.shape(q0)))
        self.hist_v = np.empty((depth, *np.shape(v0)))
        self.tail: tuple[np.ndarray, np.ndarray] | None = None

    def step(
        self, y: np.ndarray, v: np.ndarray, k: int, v_noise: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Positions ``y`` (joint coordinates) and velocity ``v`` of tick ``k`` -> what the
        controller sees at ``k``: ``(q, v)``, ``q`` on the configuration manifold."""
        b = self.bank
        w = v
        if b.any_diff and self.prev_y is None:  # the first tick: the estimate is v
            self.prev_w = np.array(v, dtype=float)
        elif b.any_diff:
            d = y - self.prev_y
            if b.wrap.any():  # a continuous joint's angle crosses +-pi
                d = np.where(b.wrap, np.remainder(d + np.pi, 2 * np.pi) - np.pi, d)
            d = d / b.dt
            est = self.prev_w + b.alpha * (d - self.prev_w) if b.filtered else d
            self.prev_w = est
            w = np.where(b.diff_v, est, v) if b.mixed_v else est
        if v_noise is not None:
            w = np.where(b.sensor_v, v + v_noise, w)
        self.prev_y = y
        qm = b.robot.configuration(y)
        if not b.delay:
            return qm, w
        slot = k % (b.delay + 1)
        self.hist_q[slot], self.hist_v[slot] = qm, w
        if b.batched and len(set(b.delays.tolist())) > 1:
            back = np.maximum(k - b.delays, 0) % (b.delay + 1)
            rows = np.arange(len(b.delays))
            return self.hist_q[back, rows], self.hist_v[back, rows]
        back = max(k - b.delay, 0) % (b.delay + 1)
        return self.hist_q[back], self.hist_v[back]

    def run(self, y: np.ndarray, v: np.ndarray, base: int) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`step` over the ticks ``base``, ``base + 1``, ... of a chunk at once: positions
        ``y`` (K, ..., nv) in joint coordinates and velocities ``v`` -> what the controller sees
        at those ticks, without noise. Only the low-pass's recursion goes tick by tick."""
        b = self.bank
        K = len(y)
        if b.batched:  # a shared reference (K, 1, nv) becomes each run's
            B = len(b.delays)
            y, v = np.broadcast_to(y, (K, B, y.shape[-1])), np.broadcast_to(v, (K, B, v.shape[-1]))
        w = v
        if b.any_diff:
            d = np.diff(y, axis=0, prepend=y[:1] if self.prev_y is None else self.prev_y[None])
            if b.wrap.any():  # a continuous joint's angle crosses +-pi
                d = np.where(b.wrap, np.remainder(d + np.pi, 2 * np.pi) - np.pi, d)
            d = d / b.dt
            est = np.empty(d.shape)
            last = self.prev_w
            for i in range(K):
                if last is None:  # the first tick: the estimate is v
                    last = np.array(v[i], dtype=float)
                else:
                    last = last + b.alpha * (d[i] - last) if b.filtered else d[i]
                est[i] = last
            self.prev_w = last
            w = np.where(b.diff_v, est, v) if b.mixed_v else est
        self.prev_y = y[-1]
        q = b.robot.configuration(y)
        if not b.delay:
            return q, w
        D = b.delay
        tail_q, tail_w = (
            self.tail if self.tail is not None else (q[:1].repeat(D, 0), w[:1].repeat(D, 0))
        )
        Q, W = np.concatenate([tail_q, q]), np.concatenate([tail_w, w])
        self.tail = (Q[-D:].copy(), W[-D:].copy())
        ks = base + np.arange(K)  # row i of Q is tick base - D + i
        if b.batched and len(set(b.delays.tolist())) > 1:
            rows = np.maximum(ks[:, None] - b.delays[None, :], 0) - base + D
            runs = np.arange(len(b.delays))
            return Q[rows, runs], W[rows, runs]
        rows = np.maximum(ks - D, 0) - base + D
        return Q[rows], W[rows]
