"""A joint trajectory a user recorded on the arm or exported from a planner, made periodic.

The file holds samples of one cycle or of several:

- **CSV**: a header row ``t`` then the arm's joint names (one column per velocity DOF, each
  named by its joint, in any order), then one row per sample; ``t`` in seconds, positions in
  rad (m on a prismatic joint);
- **NumPy** (``.npy``): an array of shape (K, 1 + nv), ``t`` then the joints in the URDF's
  order (:attr:`rbfnn.robots.Robot.joint_names`).

Samples must be evenly spaced in time. The period is the one given, else detected: where the
positions come back near their start several times, the first lag at which the samples best
repeat (the smallest mean squared difference between the signal and itself shifted, among the
lags where that difference has a local minimum below a tenth of the signal's variance); else
the samples hold one cycle, and the period is the one that joins their end to their start most
smoothly (:func:`closure_period`). One
period of samples (the last one of the file) is then closed smoothly by a periodic smoothing
spline of degree 5 per joint (:func:`scipy.interpolate.splrep` with ``per=1``): four continuous
derivatives everywhere, across the period's end too. Its smoothing is set by the samples'
noise, ``s = K sigma^2`` (the spline may leave each sample by about ``sigma``): the ``sigma``
given (``--smoothing``, rad), or one estimated from the samples, the median absolute third
difference over ``0.6745 sqrt(20)`` (the noise level of white noise on a smooth signal, whose
third differences are mostly noise at these rates). ``sigma = 0`` interpolates.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from rbfnn.errors import ParameterError, TrajectoryError

from .base import PeriodicTrajectory, check_periodic
from .csvfile import read_header, read_numbers

if TYPE_CHECKING:
    from rbfnn.robots import Robot

__all__ = ["RecordedTrajectory", "load_samples", "detect_period", "closure_period", "noise_level"]

#: File suffixes :meth:`RecordedTrajectory.from_file` reads.
RECORDED_SUFFIXES = (".csv", ".npy")


def load_samples(path: str | Path, robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """The times (K,) and joint positions (K, nv) of a CSV or ``.npy`` file, in the arm's
    joint order.

    Raises
    ------
    rbfnn.errors.ParameterError
        A missing or unreadable file, columns that do not match the arm's joints, a value that
        is not a finite number, or times that are not evenly spaced and increasing.
    """
    p = Path(path)
    if p.suffix.lower() not in RECORDED_SUFFIXES:
        raise ParameterError(
            f"{p}: a recorded trajectory must be a .csv or .npy file. Got {p.suffix!r} instead."
        )
    if p.suffix.lower() == ".npy" and not p.is_file():
        raise ParameterError(f"{p}: no such file (a recorded joint trajectory).")
    names = robot.velocity_joint_names
    if p.suffix.lower() == ".npy":
        try:
            data = np.load(p, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise ParameterError(f"{p}: not a NumPy array file ({exc}).") from None
        if data.ndim != 2 or data.shape[1] != 1 + robot.nv:
            raise ParameterError(
                f"{p}: expected an array of shape (K, {1 + robot.nv}), t then the joints "
                f"{', '.join(names)}. Got shape {data.shape} instead."
            )
        t, q = data[:, 0].astype(float), data[:, 1:].astype(float)
    else:
        t, q = _read_csv(p, names)
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))):
        raise ParameterError(f"{p}: every value must be a finite number.")
    if len(t) < 8:
        raise ParameterError(f"{p}: needs at least 8 samples of a cycle. Got {len(t)} instead.")
    dt = np.diff(t)
    step = float(np.median(dt))
    if step <= 0 or np.max(np.abs(dt - step)) > 1e-6 * max(step, 1e-12) + 1e-9:
        raise ParameterError(
            f"{p}: the times must increase in even steps (a fixed sampling rate). Got steps "
            f"from {dt.min():.6g} to {dt.max():.6g} s."
        )
    return t, q


def _read_csv(p: Path, names: list[str]) -> tuple[np.ndarray, np.ndarray]:
    header, rows = read_header(p, "a recorded joint trajectory")
    expected = ["t", *names]
    if header[:1] != ["t"] or sorted(header[1:]) != sorted(names) or len(header) != len(expected):
        missing = [n for n in names if n not in header]
        extra = [h for h in header[1:] if h not in names]
        detail = "; ".join(
            part
            for part in (
                "the first column must be 't'" if header[:1] != ["t"] else "",
                f"missing {', '.join(missing)}" if missing else "",
                f"not joints of the arm: {', '.join(extra)}" if extra else "",
            )
            if part
        )
        raise ParameterError(
            f"{p}: the header must be 't' then the arm's joints ({', '.join(names)}), in any "
            f"order. Got {','.join(header)} ({detail or 'a column repeated'})."
        )
    data = read_numbers(p, rows, len(header))
    order = [header.index(n) for n in names]
    return data[:, 0], data[:, order]


def detect_period(t: np.ndarray, q: np.ndarray) -> float:
    """The period of the samples (see the module's notes), s."""
    dt = float(t[1] - t[0])
    K = len(t)
    x = q - q.mean(axis=0)
    var = float(np.mean(x**2))
    if var == 0.0:
        raise TrajectoryError("A recorded trajectory whose joints do not move has no period.")
    lags = np.arange(2, K // 2 + 1)
    d = np.array([np.mean((x[lag:] - x[:-lag]) ** 2) for lag in lags]) / var
    minima = [i for i in range(1, len(d) - 1) if d[i] <= d[i - 1] and d[i] <= d[i + 1]]
    good = [i for i in minima if d[i] < 0.1]
    if good:
        # The first good repeat, refined by a parabola through its neighbours.
        i = min(good, key=lambda j: (d[j] > 2 * min(d[k] for k in good), j))
        a, b, c = d[i - 1], d[i], d[i + 1]
        shift = 0.5 * (a - c) / (a - 2 * b + c) if (a - 2 * b + c) > 0 else 0.0
        return float((lags[i] + shift) * dt)
    return closure_period(t, q)


def closure_period(t: np.ndarray, q: np.ndarray, m: int = 8) -> float:
    """The period of samples that hold one cycle: the ``T`` that joins their end to their start
    most smoothly, s.

    The last ``m`` samples and the first ``m`` shifted by ``T`` should lie on one smooth curve:
    ``T`` minimizes the residual of a cubic fitted to them (each joint scaled by its spread),
    between the span of the samples less half a step (a file that repeats its first sample at
    the end) and that span plus two steps.
    """
    from scipy.optimize import minimize_scalar

    dt = float(t[1] - t[0])
    span = float(t[-1] - t[0])
    m = min(m, len(t) // 2)
    scale = np.std(q, axis=0)
    x = (q - q.mean(axis=0)) / np.where(scale > 0, scale, 1.0)

    def misfit(T: float) -> float:
        tt = np.concatenate([t[-m:], t[:m] + T]) - t[-1]
        V = np.vander(tt / dt, 4)
        y = np.vstack([x[-m:], x[:m]])
        coef, *_ = np.linalg.lstsq(V, y, rcond=None)
        return float(np.sum((V @ coef - y) ** 2))

    best = minimize_scalar(misfit, bounds=(span - 0.5 * dt, span + 2 * dt), method="bounded",
                           options={"xatol": 1e-6 * dt})  # fmt: skip
    return float(best.x)


def noise_level(q: np.ndarray) -> np.ndarray:
    """White-noise level of each joint's samples, from their third differences (nv,), rad."""
    d3 = np.diff(q, n=3, axis=0)
    return np.median(np.abs(d3 - np.median(d3, axis=0)), axis=0) / (0.6745 * math.sqrt(20.0))


class RecordedTrajectory(PeriodicTrajectory):
    """One period of recorded samples, closed by a periodic smoothing spline.

    Parameters
    ----------
    t : array_like, shape (K,)
        Evenly spaced sample times, s.
    q : array_like, shape (K, n)
        Joint positions, rad (or m).
    period : float, optional
        s; default :func:`detect_period`.
    smoothing : float or array_like, optional
        The samples' noise ``sigma`` per joint, rad; default :func:`noise_level`.
    source : str, optional
        Where the samples came from (the file), for errors and ``repr``.

    Attributes
    ----------
    period : float
    n : int
    sigma : numpy.ndarray, shape (n,)
        The noise level the smoothing used, rad.
    residual : numpy.ndarray, shape (n,)
        Largest distance of the spline from the samples of the period it fits, rad.
    """

    def __init__(
        self,
        t: ArrayLike,
        q: ArrayLike,
        *,
        period: float | None = None,
        smoothing: float | ArrayLike | None = None,
        source: str = "samples",
    ) -> None:
        from scipy.interpolate import splrep

        t = np.asarray(t, dtype=float)
        q = np.asarray(q, dtype=float)
        if q.ndim == 1:
            q = q[:, None]
        self.source = source
        dt = float(t[1] - t[0])
        T = detect_period(t, q) if period is None else float(period)
        if not (math.isfinite(T) and T > 0):
            raise ParameterError(f"{source}: the period must be a positive number of seconds.")
        if T > t[-1] - t[0] + dt * (1 + 1e-9):
            raise TrajectoryError(
                f"{source}: a period of {T:g} s is longer than the {t[-1] - t[0] + dt:g} s the "
                "samples cover."
            )
        keep = t >= t[-1] + dt - T - 1e-9 * dt  # the last period of the file
        # Time keeps the file's origin: the reference at t is the recording at t[0] + t.
        tk, qk = t[keep] - t[0], q[keep]
        self._offset = float(tk[0])
        if len(tk) < 8:
            raise TrajectoryError(f"{source}: fewer than 8 samples in a period of {T:g} s.")
        self.period, self.n = T, q.shape[1]
        sigma = (
            noise_level(qk)
            if smoothing is None
            else np.broadcast_to(np.asarray(smoothing, dtype=float), (self.n,))
        )
        if not np.all(np.isfinite(sigma) & (sigma >= 0)):
            raise ParameterError(
                f"{source}: the smoothing (the samples' noise, rad) must be >= 0. Got "
                f"{np.asarray(smoothing).tolist()} instead."
            )
        self.sigma = np.array(sigma, dtype=float)
        # splrep's periodic spline needs the period's end: the first sample again at t = T.
        x = np.append(tk, tk[0] + T)
        self._tck = []
        for j in range(self.n):
            y = np.append(qk[:, j], qk[0, j])
            s = len(tk) * self.sigma[j] ** 2
            self._tck.append(splrep(x, y, k=5, s=s, per=1))
        fit = self.evaluate(tk)[0]  # at the file's own times
        self.residual = np.max(np.abs(fit - qk), axis=0)
        check_periodic(self)

    @classmethod
    def from_file(
        cls,
        path: str | Path,
        robot: Robot,
        *,
        period: float | None = None,
        smoothing: float | ArrayLike | None = None,
    ) -> RecordedTrajectory:
        """The reference of a CSV or ``.npy`` file of ``robot``'s joints (see the module)."""
        t, q = load_samples(path, robot)
        return cls(t, q, period=period, smoothing=smoothing, source=str(path))

    def evaluate(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        from scipy.interpolate import splev

        t = self._offset + np.mod(np.atleast_1d(np.asarray(t, dtype=float)) - self._offset,
                                  self.period)  # fmt: skip
        out = [np.column_stack([splev(t, tck, der=k) for tck in self._tck]) for k in range(3)]
        return out[0], out[1], out[2]

    def __repr__(self) -> str:
        return f"RecordedTrajectory({self.source!r}, n={self.n}, period={self.period:.6g})"
