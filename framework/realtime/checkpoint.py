"""Learning that survives a crash: a checkpoint at every period, written off the tick.

A checkpoint holds the controller's :meth:`~rbfnn.controllers.Controller.state` (whatever it
learned: an RBFNN's weights, ILC's memory, Slotine-Li's parameters), the reference's phase
(the tick it was taken at) and the supervisor's verdict on the period it closes. The tick only
copies the state into a queue (microseconds); a writer thread writes ``ckpt-PERIOD.npz``
atomically (temporary file, fsync, rename: 8 to 12 ms, which on the tick would spend the whole
miss budget) and then ``checkpoint.json``, which names the newest checkpoint and the newest
*good* one (no supervisor trip in its period). A process killed at any moment leaves both
readable: each file is either the old one or the new one.
"""

from __future__ import annotations

import json
import queue
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..io import atomic_writer, write_json

__all__ = ["CheckpointWriter", "Checkpoint", "load_checkpoint", "KEEP"]

#: Checkpoint files kept on disk (the newest ones); the newest good one is always kept.
KEEP = 3


@dataclass(frozen=True)
class Checkpoint:
    """One checkpoint read back.

    Attributes
    ----------
    period : int
        The periods completed when it was taken.
    tick : int
        The tick of the reference it was taken at (its phase: ``tick * dt`` s).
    t : float
        Arm time, s.
    good : bool
        No supervisor trip in the period it closes.
    state : dict of str to numpy.ndarray
        The controller's learned state.
    meta : dict
        The controller, robot and settings it was written with.
    """

    period: int
    tick: int
    t: float
    good: bool
    state: dict[str, np.ndarray]
    meta: dict[str, Any]


class CheckpointWriter:
    """Writes the checkpoints handed to :meth:`submit` on its own thread.

    Parameters
    ----------
    folder : pathlib.Path
    meta : dict
        JSON-able; written into every checkpoint (the controller's name, the robot...).
    """

    def __init__(self, folder: Path, meta: dict[str, Any]) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.meta = meta
        self._queue: queue.Queue = queue.Queue()
        self.written = 0
        self.errors: list[str] = []
        self._files: list[tuple[int, Path, bool]] = []
        self._newest_good: tuple[int, Path] | None = None
        self._thread = threading.Thread(target=self._run, name="rbfnn-checkpoint", daemon=True)
        self._thread.start()

    def submit(self, period: int, tick: int, t: float, good: bool,
               state: dict[str, np.ndarray]) -> None:  # fmt: skip
        """Queue a checkpoint (``state`` is copied here, on the caller's thread)."""
        copied = {k: np.array(v, copy=True) for k, v in state.items()}
        self._queue.put((int(period), int(tick), float(t), bool(good), copied))

    def _run(self) -> None:
        while True:
            item = self._queue.get()
            if item is None:
                return
            try:
                self._write(*item)
            except OSError as exc:  # a full disk loses a checkpoint, not the run
                self.errors.append(str(exc))

    def _write(self, period, tick, t, good, state) -> None:
        path = self.folder / f"ckpt-{period:06d}.npz"
        header = json.dumps({"period": period, "tick": tick, "t": t, "good": good,
                             "meta": self.meta}).encode()  # fmt: skip
        with atomic_writer(path) as f:
            np.savez(f, __header__=np.frombuffer(header, dtype=np.uint8),
                     **{f"state.{k}": v for k, v in state.items()})  # fmt: skip
        self._files.append((period, path, good))
        if good:
            self._newest_good = (period, path)
        write_json(self.folder / "checkpoint.json", {
            "newest": path.name, "newest_period": period,
            "good": None if self._newest_good is None else self._newest_good[1].name,
            "good_period": None if self._newest_good is None else self._newest_good[0],
        })  # fmt: skip
        self.written += 1
        keep_good = None if self._newest_good is None else self._newest_good[1]
        while len(self._files) > KEEP:
            _, old, _ = self._files.pop(0)
            if old != keep_good:
                old.unlink(missing_ok=True)

    def close(self, timeout: float = 5.0) -> None:
        """Write what is queued, then stop the thread."""
        self._queue.put(None)
        self._thread.join(timeout=timeout)


def load_checkpoint(folder: str | Path, *, good: bool = True) -> Checkpoint:
    """The newest checkpoint in ``folder`` (with ``good``: the newest the supervisor marked
    good).

    Raises
    ------
    rbfnn.errors.ParameterError
        No checkpoint there, or a file that does not read as one.
    """
    folder = Path(folder)
    index = folder / "checkpoint.json"
    if not index.is_file():
        raise ParameterError(f"--resume {folder}: no checkpoint.json there (no checkpoint).")
    try:
        doc = json.loads(index.read_text())
    except ValueError as exc:
        raise ParameterError(f"--resume {folder}: checkpoint.json does not read: {exc}") from None
    name = doc.get("good") if good else doc.get("newest")
    if not name:
        raise ParameterError(f"--resume {folder}: no checkpoint marked good.")
    path = folder / name
    try:
        with np.load(path) as z:
            header = json.loads(bytes(z["__header__"]).decode())
            state = {k[6:]: z[k] for k in z.files if k.startswith("state.")}
    except (OSError, ValueError, KeyError) as exc:
        raise ParameterError(f"--resume {folder}: {name} does not read: {exc}") from None
    return Checkpoint(header["period"], header["tick"], header["t"], header["good"], state,
                      header.get("meta", {}))  # fmt: skip
