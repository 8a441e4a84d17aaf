"""The result of one simulation: time-major arrays plus settings, saved as ``.npz`` + JSON."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ParameterError
from .io import atomic_write
from .metrics import compute_metrics

__all__ = ["Result"]

_ARRAYS = ("t", "q", "v", "q_des", "v_des", "a_des", "e", "tau_fb", "tau_ff")


@dataclass
class Result:
    """One closed-loop run. Arrays are time-major, one row per control tick.

    Row ``k`` holds the state measured at ``t[k] = k dt`` and the torque computed from it, which
    is then held over ``[t[k], t[k] + dt)``.

    Attributes
    ----------
    t : numpy.ndarray, shape (N,)
        Tick times, s.
    q, q_des : numpy.ndarray, shape (N, nq)
        Measured and desired configurations (rad, m; ``(cos, sin)`` for continuous joints).
    v, v_des, a_des : numpy.ndarray, shape (N, nv)
        Measured and desired velocities (rad/s), desired accelerations (rad/s^2).
    e : numpy.ndarray, shape (N, nv)
        Position error ``e1 = pin.difference(q, q_des)``, rad.
    tau_fb, tau_ff : numpy.ndarray, shape (N, nv)
        Feedback (``K2 e2`` for the PD family) and feedforward torques, N m.
    status : {"success", "diverged", "interrupted"}
    message : str
    meta : dict
        JSON-able settings: robot, controller parameters, control_dt, substeps, integrator, ...
    extras : dict of str to numpy.ndarray
        E.g. ``"weights"`` (S, m, nv) snapshots at ``"t_state"`` (S,).
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    q_des: np.ndarray
    v_des: np.ndarray
    a_des: np.ndarray
    e: np.ndarray
    tau_fb: np.ndarray
    tau_ff: np.ndarray
    status: str = "success"
    message: str = ""
    meta: dict[str, Any] = field(default_factory=dict)
    extras: dict[str, np.ndarray] = field(default_factory=dict)

    # ------------------------------------------------------------------ derived
    @property
    def tau(self) -> np.ndarray:
        """Commanded torque ``tau_fb + tau_ff``, shape (N, nv), N m."""
        return self.tau_fb + self.tau_ff

    @property
    def nv(self) -> int:
        return int(self.v.shape[1])

    @property
    def ok(self) -> bool:
        return self.status == "success"

    def __len__(self) -> int:
        return len(self.t)

    def metrics(self, window: Any = None) -> dict[str, list[float]]:
        """MATE, MAAE and RMS per joint over ``window``.

        Parameters
        ----------
        window : None, float or (t0, t1)
            All samples, the last ``window`` seconds, or ``t0 <= t <= t1``.

        Returns
        -------
        dict
            ``{"MATE": [...], "MAAE": [...], "RMS": [...]}`` (rad, N m, rad), one entry a joint.
        """
        return compute_metrics(self.t, self.e, self.tau_fb, window)

    def truncated(self, n: int) -> Result:
        """The first ``n`` samples (a copy of the arrays' views)."""
        arrays = {k: getattr(self, k)[:n] for k in _ARRAYS}
        return Result(
            **arrays,
            status=self.status,
            message=self.message,
            meta=dict(self.meta),
            extras=dict(self.extras),
        )

    # ------------------------------------------------------------------ save / load
    def save(self, path: str | os.PathLike, *, compress: bool = False) -> Path:
        """Write the result atomically as one ``.npz`` (arrays) with its metadata as JSON.

        Nothing is pickled: the metadata is a JSON string stored as a byte array.

        Parameters
        ----------
        path : str or os.PathLike
            Destination; ``.npz`` is appended when missing.
        compress : bool
            Deflate the arrays (smaller, several times slower to write).

        Returns
        -------
        pathlib.Path
            The file written.
        """
        p = Path(path)
        if p.suffix != ".npz":
            p = p.with_suffix(p.suffix + ".npz") if p.suffix else p.with_suffix(".npz")
        header = {
            "status": self.status,
            "message": self.message,
            "meta": self.meta,
            "format": "rbfnn-result/1",
        }
        payload = {k: np.ascontiguousarray(getattr(self, k)) for k in _ARRAYS}
        for k, arr in self.extras.items():
            payload["extra__" + k] = np.ascontiguousarray(arr)
        payload["header_json"] = np.frombuffer(
            json.dumps(header, allow_nan=True).encode("utf-8"), dtype=np.uint8
        )
        savez = np.savez_compressed if compress else np.savez
        atomic_write(p, lambda fh: savez(fh, **payload))
        return p

    @classmethod
    def load(cls, path: str | os.PathLike) -> Result:
        """Read a result written by :meth:`save` (``allow_pickle=False``).

        Raises
        ------
        rbfnn.errors.ParameterError
            No such file, a directory, or a file that is not an rbfnn result (not a ``.npz``
            archive, or one without the result's header and arrays).
        """
        import zipfile

        p = Path(path)
        expected = "expected a .npz written by Result.save"
        if p.is_dir():
            raise ParameterError(f"{p}: is a directory; {expected}.")
        if not p.is_file():
            raise ParameterError(f"{p}: no such result file; {expected}.")
        # np.load would take any other file for a pickle (and advise loading it unsafely).
        if not zipfile.is_zipfile(p):
            raise ParameterError(
                f"{p}: not a readable rbfnn result file (not a .npz archive); {expected}."
            )
        try:
            with np.load(p, allow_pickle=False) as z:
                missing = [k for k in ("header_json", *_ARRAYS) if k not in z.files]
                if missing:
                    raise ParameterError(
                        f"{p}: not a readable rbfnn result file (no {', '.join(missing)} in the "
                        f"archive); {expected}."
                    )
                header = json.loads(bytes(z["header_json"]).decode("utf-8"))
                if not isinstance(header, dict) or not str(header.get("format", "")).startswith(
                    "rbfnn-result/"
                ):
                    raise ParameterError(
                        f"{p}: not a readable rbfnn result file (its header has no rbfnn-result "
                        f"format); {expected}."
                    )
                arrays = {k: z[k] for k in _ARRAYS}
                extras = {k[len("extra__") :]: z[k] for k in z.files if k.startswith("extra__")}
        except ParameterError:
            raise
        except (OSError, ValueError, KeyError, zipfile.BadZipFile) as exc:
            raise ParameterError(
                f"{p}: not a readable rbfnn result ({type(exc).__name__}: {exc}); {expected}."
            ) from None
        return cls(
            **arrays,
            status=header.get("status", "success"),
            message=header.get("message", ""),
            meta=header.get("meta", {}),
            extras=extras,
        )

    def __repr__(self) -> str:
        dur = self.t[-1] if len(self.t) else 0.0
        return (
            f"Result(status={self.status!r}, samples={len(self.t)}, t_end={dur:g} s, "
            f"nv={self.nv}, controller={self.meta.get('controller', {}).get('controller')!r})"
        )
