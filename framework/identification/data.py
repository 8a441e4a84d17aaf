"""The samples an identification is fitted on, from what a real arm records.

A real arm gives its joint positions (encoder counts, some ticks late) and the torques that
were commanded (or measured), at sample times that need not be even. :func:`from_positions`
turns that into states with velocities and accelerations, the way identification on hardware
does it:

1. the samples are split where the log has a gap (a step over 10 times the median one: a
   jittered clock is resampled, a lost stretch is not bridged), and each stretch is resampled
   onto an even grid by linear interpolation (uneven sample times);
2. continuous joints are unwrapped, so that a turn through +-pi is not a jump;
3. the positions are stamped back by the measurement's delay and the torques forward by theirs:
   a torque commanded at ``t_k`` acts ``d`` ticks later, and a zero-order hold makes it the
   torque of ``[t_k + d dt, t_k + (d + 1) dt)``, centred half a tick later still; so a
   commanded torque's delay is ``(d + 1/2) dt`` (:func:`from_result`), a measured one's 0;
4. positions and torques pass the same zero-phase low-pass (a Butterworth of order 4 run
   forward and back, ``scipy.signal.filtfilt``), so that what it does to the torque's content
   near its cutoff it does to the motion's too; velocities and accelerations are central
   differences of the filtered positions. The cutoff by default (``"auto"``) is the highest,
   from 20 Hz down to 1 Hz, at which every moving joint's acceleration noise is at most 3 % of
   its RMS (:func:`_auto_cutoff`);
5. the first and last ``3 / cutoff`` s of each stretch, where the filter has no data on one
   side, are dropped, and the rest is kept at a rate of about ``5 cutoff`` (the filtered
   signals have no content above the cutoff, so nothing is lost, and neighbouring samples are
   not near copies of each other).

The same samples are also kept through a cutoff :data:`SENSITIVITY` times lower
(:attr:`IdentificationData.alternate`), so that the fit can say what the filter does to its
estimates. :class:`IdentificationData` is the result; it can also be built directly from
exact states (a simulation's), with no filter.
"""

from __future__ import annotations

import itertools
import math
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ParameterError

if TYPE_CHECKING:
    from rbfnn.robots import Robot

    from ..result import Result

__all__ = [
    "DEFAULT_CUTOFF",
    "IdentificationData",
    "from_positions",
    "from_result",
    "from_csv",
    "load_log",
]

#: The cutoff of the zero-phase low-pass by default: ``"auto"``, the highest at which the
#: accelerations' noise is small enough (:func:`_auto_cutoff`).
DEFAULT_CUTOFF = "auto"
#: The cutoff the noise is judged above, Hz: twenty times the highest harmonic of the
#: excitation (:func:`rbfnn.identification.excitation_reference`: 5 harmonics of a 10 s
#: period, 0.5 Hz). With a 2^17-count encoder differenced at 1 kHz the accelerations are then
#: within 4e-3 rad/s^2 of the truth, with a 12-bit one within 0.1 rad/s^2.
DEFAULT_CUTOFF_HZ = 10.0
#: The ``"auto"`` cutoff's range, Hz: at most 20 Hz (the motion of an excitation has nothing
#: there, and a higher one only lets more noise in), at least 1 Hz (twice its top harmonic).
MAX_CUTOFF = 20.0
MIN_CUTOFF = 1.0
#: The ``"auto"`` cutoff keeps each joint's acceleration noise under this fraction of its RMS.
NOISE_RATIO = 0.03
#: The alternate filter's cutoff is this many times lower (:attr:`IdentificationData.alternate`).
SENSITIVITY = math.sqrt(2.0)
#: The filter's order.
ORDER = 4
#: Seconds of each stretch's ends dropped, in units of ``1 / cutoff``.
EDGE = 3.0
#: The rate the filtered samples are kept at, in units of the cutoff.
KEEP_RATE = 5.0


@dataclass
class IdentificationData:
    """States and torques to fit on, one row per sample.

    Attributes
    ----------
    t : numpy.ndarray, shape (K,)
        Sample times, s.
    q : numpy.ndarray, shape (K, nq)
        Configurations.
    v, a : numpy.ndarray, shape (K, nv)
        Velocities (rad/s, m/s) and accelerations (rad/s^2, m/s^2).
    tau : numpy.ndarray, shape (K, nv)
        The torque acting at each sample, N m (N).
    segment : numpy.ndarray of int, shape (K,)
        The even stretch each sample belongs to (samples of one are consecutive, ``dt``
        apart).
    dt : float
        Spacing of the samples within a stretch, s.
    span : float
        How far the data's filter spreads a step of torque (a Coulomb friction's at each
        reversal), s: samples that close to a slow one are not used for the friction (0:
        unfiltered data).
    noise_v, noise_a : numpy.ndarray, shape (nv,)
        The standard deviation of the velocity and acceleration estimates' noise, from the
        positions' noise above the cutoff through the filter (0: exact data).
    source : dict
        Where the data came from (JSON-able): ``kind`` ("excitation", "result", "csv",
        "states"), ``file``, ``duration_s`` (the log's), ``fitted_s`` (the seconds of it
        kept), ``cutoff_hz``, ``torque_delay_s``, ...
    alternate : IdentificationData, optional
        The same samples through a filter of a cutoff :data:`SENSITIVITY` times lower: the fit
        adds how much the estimates move between the two to their uncertainty.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    tau: np.ndarray
    segment: np.ndarray | None = None
    dt: float | None = None
    span: float = 0.0
    noise_v: np.ndarray | None = None
    noise_a: np.ndarray | None = None
    source: dict[str, Any] = field(default_factory=dict)
    alternate: IdentificationData | None = None

    def __post_init__(self) -> None:
        arrays = {k: np.asarray(getattr(self, k), dtype=float) for k in ("t", "q", "v", "a", "tau")}
        K = len(arrays["t"])
        for k, x in arrays.items():
            if (x.ndim != (1 if k == "t" else 2)) or len(x) != K or not np.all(np.isfinite(x)):
                raise ParameterError(
                    f"The '{k}' of IdentificationData must be finite, one row per sample "
                    f"({K} rows of 't'). Got shape {x.shape} instead."
                )
            setattr(self, k, x)
        nv = self.v.shape[1]
        if self.a.shape[1] != nv or self.tau.shape[1] != nv:
            raise ParameterError(
                "The 'v', 'a' and 'tau' of IdentificationData must have one column per joint "
                f"velocity. Got {self.v.shape}, {self.a.shape} and {self.tau.shape} instead."
            )
        self.segment = np.zeros(K, int) if self.segment is None else np.asarray(self.segment)
        if self.dt is None:
            steps = np.diff(self.t)
            self.dt = float(np.median(steps)) if len(steps) else 1.0
        self.noise_v = np.zeros(nv) if self.noise_v is None else np.asarray(self.noise_v, float)
        self.noise_a = np.zeros(nv) if self.noise_a is None else np.asarray(self.noise_a, float)

    def __len__(self) -> int:
        return len(self.t)

    @property
    def duration(self) -> float:
        """Seconds the samples cover, stretch by stretch, s."""
        return float(len(self.t) * self.dt)

    def split(self, fraction: float) -> tuple[IdentificationData, IdentificationData]:
        """The samples before and after ``fraction`` of the time span (to fit on the first
        and judge on the rest)."""
        t_cut = self.t[0] + fraction * (self.t[-1] - self.t[0])
        first = self.t <= t_cut
        return self._rows(first), self._rows(~first)

    def _rows(self, rows: np.ndarray) -> IdentificationData:
        alt = None
        if self.alternate is not None:  # its samples at the same times
            t0, t1 = self.t[rows].min(initial=np.inf), self.t[rows].max(initial=-np.inf)
            keep = (self.alternate.t >= t0) & (self.alternate.t <= t1)
            alt = self.alternate._rows(keep)
        source = dict(self.source)
        if "fitted_s" in source and len(self.t):  # the samples are evenly strided
            source["fitted_s"] = source["fitted_s"] * int(np.count_nonzero(rows)) / len(self.t)
        return IdentificationData(
            self.t[rows], self.q[rows], self.v[rows], self.a[rows], self.tau[rows],
            self.segment[rows], self.dt, self.span, self.noise_v, self.noise_a,
            source, alt,
        )  # fmt: skip


def _segments(t: np.ndarray, gap: float = 10.0) -> list[slice]:
    """Stretches of ``t`` without a step larger than ``gap`` times the median step."""
    steps = np.diff(t)
    med = float(np.median(steps))
    cuts = np.flatnonzero(steps > gap * med) + 1
    bounds = [0, *cuts.tolist(), len(t)]
    return [slice(a, b) for a, b in itertools.pairwise(bounds)]


def _filter(cutoff: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    from scipy.signal import butter

    return butter(ORDER, cutoff, fs=1.0 / dt)


def _noise_gains(b: np.ndarray, a: np.ndarray, dt: float) -> tuple[float, float, float]:
    """How white noise of unit standard deviation on the positions comes out of the filter
    (run forward and back) and of one and two central differences: the standard deviations
    of the position, velocity and acceleration estimates."""
    from scipy.signal import freqz

    w, h = freqz(b, a, worN=4096)
    power = np.abs(h) ** 4  # filtfilt: the magnitude squared
    d = np.sin(w) / dt  # np.gradient's central difference
    return tuple(float(np.sqrt(np.mean(power * d ** (2 * p)))) for p in (0, 1, 2))


def from_positions(
    robot: Robot,
    t: np.ndarray,
    positions: np.ndarray,
    tau: np.ndarray,
    *,
    cutoff: float | str = DEFAULT_CUTOFF,
    torque_delay: float = 0.0,
    position_delay: float = 0.0,
    source: dict[str, Any] | None = None,
    owner: str = "from_positions",
) -> IdentificationData:
    """States and torques from measured positions, the way a real arm's log is used.

    See the module's notes for the steps.

    Parameters
    ----------
    robot : Robot
    t : numpy.ndarray, shape (K,)
        Sample times, s, increasing (not necessarily evenly).
    positions : numpy.ndarray, shape (K, nv)
        Joint coordinates (rad, m; a continuous joint's angle, wrapped or not).
    tau : numpy.ndarray, shape (K, nv)
        Torques, N m (N).
    cutoff : float or "auto"
        The low-pass's cutoff, Hz; ``"auto"`` (:data:`DEFAULT_CUTOFF`): the highest at which
        the accelerations' noise is at most 3 % of their RMS, between 1 and 20 Hz
        (:func:`_auto_cutoff`).
    torque_delay : float
        Seconds from a torque's time stamp to the middle of when it acts: ``(d + 1/2) dt`` for
        a command sent under a zero-order hold with ``d`` ticks of transport delay, 0 for a
        measured torque.
    position_delay : float
        Seconds by which a position's time stamp is late (the measurement's delay).
    source : dict, optional
        What :attr:`IdentificationData.source` records.
    owner : str
        Who is asking, for messages (a file's name).

    Returns
    -------
    IdentificationData

    Raises
    ------
    rbfnn.errors.ParameterError
        Shapes that do not match the arm, times that do not increase, non-finite values, a
        cutoff at or above the Nyquist rate, or too few samples for the filter.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(positions, dtype=float)
    tau = np.asarray(tau, dtype=float)
    nv = robot.nv
    if t.ndim != 1 or x.shape != (len(t), nv) or tau.shape != (len(t), nv):
        raise ParameterError(
            f"{owner}: expected times (K,), positions (K, {nv}) and torques (K, {nv}) for "
            f"{robot.name}. Got {t.shape}, {x.shape} and {tau.shape} instead."
        )
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(x)) and np.all(np.isfinite(tau))):
        raise ParameterError(f"{owner}: every time, position and torque must be finite.")
    if len(t) < 2 or np.any(np.diff(t) <= 0):
        raise ParameterError(f"{owner}: the sample times must increase, and there must be two.")
    auto = isinstance(cutoff, str) and cutoff == "auto"
    if not auto and not (isinstance(cutoff, (int, float)) and math.isfinite(cutoff) and cutoff > 0):
        raise ParameterError(
            f"The 'cutoff' parameter of {owner} must be a positive number of Hz or 'auto'. Got "
            f"{cutoff!r} instead."
        )
    wrap = robot.continuous
    if wrap.any():
        x = x.copy()
        x[:, wrap] = np.unwrap(x[:, wrap], axis=0)
    dt = float(np.median(np.diff(t)))
    if not auto and cutoff >= 0.5 / dt:
        raise ParameterError(
            f"The 'cutoff' parameter of {owner} must be below the Nyquist rate of the samples, "
            f"{0.5 / dt:g} Hz (a median step of {dt:g} s). Got {cutoff:g} Hz instead."
        )
    # A position stamped t was the state at t - position_delay; a torque stamped t acts (is
    # centred) at t + torque_delay. Each stretch is resampled on an even grid of step dt.
    grids = []
    for seg in _segments(t):
        ts, xs, us = t[seg], x[seg], tau[seg]
        grid = np.arange(ts[0], ts[-1] + 0.5 * dt, dt)
        xg = np.column_stack([np.interp(grid, ts - position_delay, xs[:, i]) for i in range(nv)])
        ug = np.column_stack([np.interp(grid, ts + torque_delay, us[:, i]) for i in range(nv)])
        grids.append((grid, xg, ug))
    if auto:
        cutoff = _auto_cutoff(grids, dt, owner)
    info = {
        **(source or {}),
        "cutoff_hz": cutoff,
        "torque_delay_s": torque_delay,
        "position_delay_s": position_delay,
    }
    data = _assemble(robot, grids, cutoff, dt, info, owner)
    # The same samples through a filter of a lower cutoff: what the method's one free choice
    # does to the estimates (fit adds it to their uncertainty).
    low = cutoff / SENSITIVITY
    if 2 * EDGE / low < 0.5 * data.duration:
        data.alternate = _assemble(robot, grids, low, dt, {**info, "cutoff_hz": low}, owner)
    return data


def _assemble(robot, grids, cutoff: float, dt: float, info: dict, owner: str):
    """The :class:`IdentificationData` of even stretches ``grids`` through the filter."""
    pieces, noise, kept_s = _filtered(grids, cutoff, dt)
    if not pieces:
        need = (2 * EDGE / cutoff) + 0.1
        raise ParameterError(
            f"{owner}: no stretch of samples is long enough to filter: each needs more than "
            f"{need:.3g} s without a gap (at a cutoff of {cutoff:g} Hz)."
        )
    cat = {k: np.concatenate([p[k] for p in pieces]) for k in pieces[0]}
    _, g1, g2 = _noise_gains(*_filter(cutoff, dt), dt)
    return IdentificationData(
        t=cat["t"],
        q=robot.configuration(cat["x"]),
        v=cat["v"],
        a=cat["a"],
        tau=cat["tau"],
        segment=cat["seg"],
        dt=_stride(cutoff, dt) * dt,
        span=2.0 / cutoff,
        noise_v=noise * g1,
        noise_a=noise * g2,
        source={**info, "fitted_s": kept_s},
    )


def _stride(cutoff: float, dt: float) -> int:
    # The small allowance keeps a step of 0.000999... s from changing the stride.
    return max(1, int(1.0 / (KEEP_RATE * cutoff * dt) + 1e-6))


def _filtered(grids, cutoff: float, dt: float):
    """Steps 4 and 5 on each even stretch: ``(pieces, noise, seconds kept)`` with ``noise``
    (nv,) the positions' white-noise standard deviation that their content above the cutoff
    suggests (at most; real motion above it counts too)."""
    from scipy.signal import filtfilt

    b, a = _filter(cutoff, dt)
    g0 = _noise_gains(b, a, dt)[0]
    edge = int(math.ceil(EDGE / cutoff / dt))
    stride = _stride(cutoff, dt)
    pieces, kept_s, noise = [], 0.0, None
    for n, (grid, xg, ug) in enumerate(grids):
        if len(grid) <= 2 * edge + 3 * ORDER + 1:
            continue  # too short for the filter to leave anything
        xf = filtfilt(b, a, xg, axis=0)
        uf = filtfilt(b, a, ug, axis=0)
        vf = np.gradient(xf, dt, axis=0)
        af = np.gradient(vf, dt, axis=0)
        inner = slice(edge, len(grid) - edge)
        high = np.std((xg - xf)[inner], axis=0)
        noise = high if noise is None else np.maximum(noise, high)
        rows = np.arange(len(grid))[inner][::stride]
        kept_s += len(grid[inner]) * dt
        pieces.append({"t": grid[rows], "x": xf[rows], "v": vf[rows], "a": af[rows],
                       "tau": uf[rows], "seg": np.full(len(rows), n)})  # fmt: skip
    # White noise of standard deviation s leaves s sqrt(1 - g0^2) above the cutoff.
    if noise is not None:
        noise = noise / math.sqrt(max(1.0 - g0**2, 1e-12))
    return pieces, noise, kept_s


def _auto_cutoff(grids, dt: float, owner: str) -> float:
    """The ``"auto"`` cutoff: the highest, from :data:`MAX_CUTOFF` down to :data:`MIN_CUTOFF`,
    at which every moving joint's acceleration noise is at most :data:`NOISE_RATIO` of its
    RMS.

    A noise ``n`` on an acceleration of RMS ``A`` biases the armature toward zero by
    ``n^2 / A^2`` (errors in the regressor's variables): 3 % of the RMS is 0.1 %. The noise is
    the positions' white noise (estimated above :data:`DEFAULT_CUTOFF`) through the filter and
    two differences, which grows as the cutoff to the power 2.5; a joint whose accelerations
    are within that noise even at the lowest cutoff does not move, and does not count.
    """
    pieces, noise, _ = _filtered(grids, DEFAULT_CUTOFF_HZ, dt)
    if not pieces:
        return DEFAULT_CUTOFF_HZ
    acc = np.concatenate([p["a"] for p in pieces])
    rms = np.sqrt(np.mean(acc**2, axis=0))
    top = min(MAX_CUTOFF, 0.2 / dt)
    floor = _noise_gains(*_filter(MIN_CUTOFF, dt), dt)[2] * noise
    moving = rms > 3.0 * floor
    if not moving.any():
        return min(DEFAULT_CUTOFF_HZ, top)
    for f in np.geomspace(top, MIN_CUTOFF, 48):
        n_a = _noise_gains(*_filter(f, dt), dt)[2] * noise
        if np.all(n_a[moving] <= NOISE_RATIO * rms[moving]):
            return float(f)
    return MIN_CUTOFF


def from_result(
    result: Result,
    robot: Robot,
    *,
    cutoff: float | str = DEFAULT_CUTOFF,
    owner: str = "from_result",
) -> IdentificationData:
    """The data of a run: what its controller measured and what it commanded.

    The positions are ``result.q_meas`` when the run had a sensing chain (else the true ``q``),
    stamped back by the chain's delay; the torques are ``tau_fb + tau_ff``, stamped forward by
    the command delay and the hold's half tick (``meta["actuation"]["delay"]``). A result's
    ``tau_applied`` is not used: a real arm's log has none. A compact result (``rbfnn run``
    without ``--full``) keeps every tick only at its two ends, and only those are used.

    Parameters
    ----------
    result : Result
    robot : Robot
        The arm it ran (the same joints).
    cutoff : float
        See :func:`from_positions`.
    owner : str
        For messages (the file's name).

    Returns
    -------
    IdentificationData
    """
    meta = result.meta
    if result.nv != robot.nv or meta.get("nv", robot.nv) != robot.nv:
        raise ParameterError(
            f"{owner}: the run has {result.nv} joint velocities but {robot.name} has "
            f"{robot.nv}; expected a run of the same arm."
        )
    names = meta.get("joint_names")
    if names is not None and list(names) != list(robot.joint_names):
        raise ParameterError(
            f"{owner}: the run's joints ({', '.join(names)}) are not {robot.name}'s "
            f"({', '.join(robot.joint_names)}); expected a run of the same arm."
        )
    if len(result) < 2:
        raise ParameterError(f"{owner}: the run has fewer than two ticks.")
    dt = float(meta.get("control_dt") or np.median(np.diff(result.t)))
    q = result.q_meas if result.q_meas is not None else result.q
    sensing, actuation = meta.get("sensing") or {}, meta.get("actuation") or {}
    d_s, d_c = int(sensing.get("delay", 0) or 0), int(actuation.get("delay", 0) or 0)
    if result.compact:
        warnings.warn(
            f"{owner} is a compact result: only the ticks it kept at every tick (its first and "
            "last stretch) are used; `rbfnn run --full` keeps them all.",
            stacklevel=2,
        )
    experiment = meta.get("experiment") or {}
    source = {
        "kind": "result",
        "arm": meta.get("robot", robot.name),
        "controller": (meta.get("controller") or {}).get("controller"),
        "profile": experiment.get("profile"),
        "duration_s": float(result.t[-1] - result.t[0] + dt),
        "positions": "q_meas" if result.q_meas is not None else "q",
        "torques": "tau_fb + tau_ff",
        "command_delay_ticks": d_c,
        "sensor_delay_ticks": d_s,
        "coulomb_eps": (meta.get("plant") or {}).get("coulomb_eps"),
    }
    return from_positions(
        robot,
        result.t,
        robot.angles(q),
        result.tau_fb + result.tau_ff,
        cutoff=cutoff,
        torque_delay=(d_c + 0.5) * dt,
        position_delay=d_s * dt,
        source=source,
        owner=owner,
    )


def from_csv(
    path: str | os.PathLike,
    robot: Robot,
    *,
    cutoff: float | str = DEFAULT_CUTOFF,
    torque_delay: float = 0.0,
) -> IdentificationData:
    """The data of a CSV log: a header ``t``, the joints by name and ``tau_<joint>``.

    Parameters
    ----------
    path : str or os.PathLike
        The file: one column ``t`` (s), one per joint named as the arm's joints (rad, m), one
        ``tau_<joint>`` per joint (N m, N), in any order; the sample times need not be even.
    robot : Robot
    cutoff : float
        See :func:`from_positions`.
    torque_delay : float
        Seconds from a torque's stamp to the middle of when it acts (0 for measured torques;
        for commanded ones ``(d + 1/2)`` ticks, see :func:`from_positions`).

    Raises
    ------
    rbfnn.errors.ParameterError
        No such file, a header that is not ``t`` and the arm's joints and torques (naming the
        columns missing and those that are not the arm's), or values that are not numbers.
    """
    from rbfnn.trajectories.csvfile import read_header, read_numbers

    p = Path(path)
    header, rows = read_header(p, "a log of joint positions and torques")
    joints = robot.velocity_joint_names
    expected = ["t", *joints, *(f"tau_{j}" for j in joints)]
    missing = [c for c in expected if c not in header]
    unknown = [c for c in header if c not in expected]
    repeated = sorted({c for c in header if header.count(c) > 1})
    if missing or unknown or repeated:
        detail = "; ".join(
            part
            for part in (
                f"missing {', '.join(missing)}" if missing else "",
                f"not the arm's: {', '.join(unknown)}" if unknown else "",
                f"repeated: {', '.join(repeated)}" if repeated else "",
            )
            if part
        )
        raise ParameterError(
            f"{p}: the header must be t, the joints of {robot.name} ({', '.join(joints)}) and "
            f"tau_<joint> for each, in any order ({detail})."
        )
    data = read_numbers(p, rows, len(header), least=2)
    col = {c: header.index(c) for c in expected}
    t = data[:, col["t"]]
    order = np.argsort(t, kind="stable")
    data = data[order]
    x = data[:, [col[j] for j in joints]]
    tau = data[:, [col[f"tau_{j}"] for j in joints]]
    source = {"kind": "csv", "file": str(p), "arm": robot.name,
              "duration_s": float(t.max() - t.min())}  # fmt: skip
    return from_positions(robot, data[:, col["t"]], x, tau, cutoff=cutoff,
                          torque_delay=torque_delay, source=source, owner=str(p))  # fmt: skip


def load_log(
    path: str | os.PathLike,
    robot: Robot,
    *,
    cutoff: float | str = DEFAULT_CUTOFF,
    torque_delay: float | None = None,
) -> IdentificationData:
    """A log by its kind: an rbfnn ``result.npz`` (:func:`from_result`) or a CSV
    (:func:`from_csv`; ``torque_delay`` defaults to 0, measured torques).

    Raises
    ------
    rbfnn.errors.ParameterError
        A file of neither kind, or a ``torque_delay`` given for a result (its own settings
        say it).
    """
    p = Path(path)
    if p.suffix.lower() == ".npz":
        from ..result import Result

        if torque_delay is not None:
            raise ParameterError(
                f"{p}: an rbfnn result's torque delay is its command delay and hold, from its "
                "own settings; expected no torque_delay (--torque-delay) with it."
            )
        data = from_result(Result.load(p), robot, cutoff=cutoff, owner=str(p))
        data.source["file"] = str(p)
        return data
    if p.suffix.lower() == ".csv":
        return from_csv(p, robot, cutoff=cutoff, torque_delay=torque_delay or 0.0)
    raise ParameterError(
        f"{p}: expected a log as a .csv (t, the joints, tau_<joint>) or an rbfnn result .npz."
    )
