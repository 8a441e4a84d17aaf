"""The packets between an arm and its controller: fixed numpy dtypes, one module for both ends.

The way the field's real-time links work (Franka's FCI, KUKA's FRI, UR's RTDE): one state
packet from the arm per tick, one command packet back, over UDP. Every packet starts with the
same header:

============  ======  =====================================================================
field         type    meaning
============  ======  =====================================================================
``magic``     4 B     ``b"RBFN"``
``version``   u2      :data:`VERSION`; a packet of another version is refused
``kind``      u2      :data:`HELLO`, :data:`WELCOME`, :data:`STATE`, :data:`COMMAND`,
                      :data:`RECOVER` or :data:`BYE`
``arm``       u8      the arm's identity, :func:`arm_identity` (its joints and limits)
``session``   u4      a number the arm draws at each start (0 in a HELLO)
``seq``       u8      the sender's sequence number: a state's tick; a command answers one
``t``         f8      the arm's time, s (a command echoes its state's)
============  ======  =====================================================================

Then, by kind (``nq``, ``nv``: the arm's configuration and velocity sizes), little-endian:

- ``HELLO`` (controller to arm): ``q0`` (nv,), the reference's start, in joint coordinates;
- ``WELCOME`` (arm to controller): ``dt`` (f8, s), ``command_delay`` and ``sensor_delay`` (u2,
  ticks, the one tick of transport included), ``velocity`` (u1: 0 true, 1 sensor, 2 diff),
  ``cutoff`` (f8, Hz, 0 for none), ``max_misses`` (u2) and ``exit_after`` (f8, s);
- ``STATE`` (arm to controller): ``mode`` (u1, :data:`MODES`), ``misses`` (u4, in a row),
  ``missed``, ``late``, ``refused`` (u4, totals), ``q`` (nq,) and ``v`` (nv,) as measured;
- ``COMMAND`` (controller to arm): ``tau`` (nv,), N m;
- ``RECOVER`` and ``BYE`` (controller to arm): the header alone.

A :class:`Endpoint` checks what it receives, in this order: its size (each kind has one), the
magic and version, the kind, the arm, the session, the sequence number (newer than the last it
took, where that is asked) and that every number is finite. A packet that fails is refused,
counted by its reason in :attr:`Endpoint.refused`, and never handed on.
"""

from __future__ import annotations

import hashlib
import math
import struct
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ParameterError

if TYPE_CHECKING:
    from rbfnn.robots import Robot

__all__ = [
    "VERSION",
    "MAGIC",
    "HELLO",
    "WELCOME",
    "STATE",
    "COMMAND",
    "RECOVER",
    "BYE",
    "MODES",
    "RUNNING",
    "HOLDING",
    "BRAKING",
    "FAULTED",
    "VELOCITIES",
    "arm_identity",
    "Packets",
    "Endpoint",
    "Refused",
]

VERSION = 1
MAGIC = b"RBFN"
HELLO, WELCOME, STATE, COMMAND, RECOVER, BYE = 1, 2, 3, 4, 5, 6
KINDS = {HELLO: "hello", WELCOME: "welcome", STATE: "state", COMMAND: "command",
         RECOVER: "recover", BYE: "bye"}  # fmt: skip
#: The arm's modes, as a state packet carries them.
HOLDING, RUNNING, BRAKING, FAULTED = 0, 1, 2, 3
MODES = {HOLDING: "holding", RUNNING: "running", BRAKING: "braking", FAULTED: "faulted"}
#: The velocity a WELCOME announces, by code.
VELOCITIES = ("true", "sensor", "diff")

_HEADER = [
    ("magic", "S4"),
    ("version", "<u2"),
    ("kind", "<u2"),
    ("arm", "<u8"),
    ("session", "<u4"),
    ("seq", "<u8"),
    ("t", "<f8"),
]
#: The header alone, for the checks on the tick path (a struct reads it in well under a
#: microsecond; a numpy record's fields cost that each).
_HEAD = struct.Struct("<4sHHQIQd")


def arm_identity(robot: Robot) -> int:
    """A 64-bit hash of the arm's joints (names, sizes) and limits (position, velocity,
    effort): a controller set up for another arm, or another export of it, does not match.

    Returns
    -------
    int
        In ``[0, 2**64)``.
    """
    h = hashlib.blake2b(digest_size=8)
    model = robot.model
    for j in range(1, model.njoints):
        h.update(model.names[j].encode())
        h.update(np.array([model.joints[j].nq, model.joints[j].nv], dtype="<i4").tobytes())
    for limit in (model.lowerPositionLimit, model.upperPositionLimit, model.velocityLimit,
                  model.effortLimit):  # fmt: skip
        h.update(np.ascontiguousarray(limit, dtype="<f8").tobytes())
    return int.from_bytes(h.digest(), "little")


class Refused(Exception):
    """A packet an :class:`Endpoint` will not hand on; ``reason`` says why (one word)."""

    def __init__(self, reason: str, detail: str = "") -> None:
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason = reason


class Packets:
    """The dtypes of one arm's packets (``nq``, ``nv`` fixed per arm).

    Parameters
    ----------
    nq, nv : int
        The arm's configuration and velocity sizes.
    """

    def __init__(self, nq: int, nv: int) -> None:
        if nq < 1 or nv < 1:
            raise ParameterError(f"Packets need nq, nv >= 1. Got {nq}, {nv} instead.")
        self.nq, self.nv = int(nq), int(nv)
        payload = {
            HELLO: [("q0", "<f8", (nv,))],
            WELCOME: [("dt", "<f8"), ("command_delay", "<u2"), ("sensor_delay", "<u2"),
                      ("velocity", "u1"), ("cutoff", "<f8"), ("max_misses", "<u2"),
                      ("exit_after", "<f8")],
            STATE: [("mode", "u1"), ("misses", "<u4"), ("missed", "<u4"), ("late", "<u4"),
                    ("refused", "<u4"), ("q", "<f8", (nq,)), ("v", "<f8", (nv,))],
            COMMAND: [("tau", "<f8", (nv,))],
            RECOVER: [],
            BYE: [],
        }  # fmt: skip
        self.dtypes = {k: np.dtype(_HEADER + p) for k, p in payload.items()}
        self.sizes = {k: d.itemsize for k, d in self.dtypes.items()}
        self._by_size: dict[int, list[int]] = {}
        for k, s in self.sizes.items():
            self._by_size.setdefault(s, []).append(k)
        # One preallocated record per kind, so that packing on the tick path allocates none.
        self._out = {k: np.zeros(1, dtype=d) for k, d in self.dtypes.items()}
        for rec in self._out.values():
            rec["magic"] = MAGIC
            rec["version"] = VERSION
        for k, rec in self._out.items():
            rec["kind"] = k
        #: Per kind, the ``(offset, count)`` byte spans of its payload's float fields, adjacent
        #: fields merged: the finiteness check reads each span in one call.
        self.float_spans: dict[int, list[tuple[int, int]]] = {}
        for k, d in self.dtypes.items():
            spans: list[tuple[int, int]] = []
            for name in d.names[len(_HEADER) :]:
                sub, off = d.fields[name][:2]
                if sub.base.kind != "f":
                    continue
                n = int(np.prod(sub.shape)) if sub.shape else 1
                if spans and spans[-1][0] + 8 * spans[-1][1] == off:
                    spans[-1] = (spans[-1][0], spans[-1][1] + n)
                else:
                    spans.append((off, n))
            self.float_spans[k] = spans

    def record(self, kind: int) -> np.ndarray:
        """The preallocated record of ``kind`` (shape (1,)): fill it, then :meth:`pack` it."""
        return self._out[kind]

    def pack(self, kind: int, arm: int, session: int, seq: int, t: float, **fields) -> bytes:
        """The bytes of one packet of ``kind`` with the header and payload ``fields``."""
        rec = self._out[kind]
        rec["arm"] = arm
        rec["session"] = session
        rec["seq"] = seq
        rec["t"] = t
        for name, value in fields.items():
            rec[name] = value
        return rec.tobytes()

    def unpack(self, data: bytes) -> np.void:
        """The record of ``data``, by its size and kind.

        Raises
        ------
        Refused
            ``size`` (no kind has that size), ``magic``, ``version`` or ``kind`` (a kind
            whose size is another).
        """
        return np.frombuffer(data, dtype=self.dtypes[self.head(data)[2]], count=1)[0]

    def head(self, data: bytes) -> tuple:
        """The header of ``data`` as ``(magic, version, kind, arm, session, seq, t)``, after
        the checks of its size, magic, version and kind (as :meth:`unpack` makes them)."""
        kinds = self._by_size.get(len(data))
        if not kinds:
            raise Refused("size", f"{len(data)} bytes")
        head = _HEAD.unpack_from(data)
        if head[0] != MAGIC:
            raise Refused("magic")
        if head[1] != VERSION:
            raise Refused("version", f"{head[1]}, not {VERSION}")
        if head[2] not in kinds:
            raise Refused("kind", f"{head[2]} in a packet of {len(data)} bytes")
        return head


@dataclass
class Endpoint:
    """One end's checks and counters (see the module notes).

    Parameters
    ----------
    packets : Packets
    arm : int
        The identity this end expects (:func:`arm_identity`).
    session : int or None
        The session it expects; None until a WELCOME set it (the controller's end).

    Attributes
    ----------
    refused : dict of str to int
        Packets refused, by reason.
    last_seq : int
        The newest sequence number taken (-1: none yet).
    """

    packets: Packets
    arm: int
    session: int | None = None
    refused: dict[str, int] = field(default_factory=dict)
    last_seq: int = -1

    def check(self, data: bytes, kinds: tuple[int, ...], *, newer: bool = True) -> np.void:
        """The record of ``data`` if it passes every check, else :class:`Refused` (counted).

        Parameters
        ----------
        data : bytes
        kinds : tuple of int
            The kinds this end takes now.
        newer : bool
            Refuse a sequence number not newer than :attr:`last_seq`; a taken packet moves it.
        """
        try:
            _, _, kind, arm, session, seq, t = self.packets.head(data)
            if kind not in kinds:
                raise Refused("kind", f"{KINDS.get(kind, kind)} not expected now")
            if arm != self.arm:
                raise Refused("arm", f"{arm:#018x}, not {self.arm:#018x}")
            if kind != HELLO and self.session is not None and session != self.session:
                raise Refused("session", f"{session}, not {self.session}")
            if newer and seq <= self.last_seq:
                raise Refused("stale", f"sequence {seq} after {self.last_seq}")
            if not math.isfinite(t):
                raise Refused("nonfinite", "t")
            for off, n in self.packets.float_spans[kind]:
                if not np.isfinite(np.frombuffer(data, dtype="<f8", count=n, offset=off)).all():
                    raise Refused("nonfinite", self._field_at(kind, data, off, n))
        except Refused as exc:
            self.refused[exc.reason] = self.refused.get(exc.reason, 0) + 1
            raise
        if newer:
            self.last_seq = seq
        return np.frombuffer(data, dtype=self.packets.dtypes[kind], count=1)[0]

    def _field_at(self, kind: int, data: bytes, off: int, n: int) -> str:
        """The name of the first float field of the span at ``off`` that is not finite."""
        rec = np.frombuffer(data, dtype=self.packets.dtypes[kind], count=1)[0]
        d = self.packets.dtypes[kind]
        for name in d.names:
            sub, at = d.fields[name][:2]
            if (
                sub.base.kind == "f"
                and off <= at < off + 8 * n
                and not np.all(np.isfinite(rec[name]))
            ):
                return name
        return "?"

    @property
    def refused_total(self) -> int:
        """All packets refused."""
        return sum(self.refused.values())
