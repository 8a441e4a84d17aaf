"""Atomic file writing: a result, metrics file, figure or report is never left half-written.

Everything is written to a temporary file in the destination's folder, flushed to disk, then
renamed over the destination (``os.replace`` is atomic on POSIX and Windows), so a reader sees
either the old file or the new one.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

from .errors import ParameterError

__all__ = [
    "atomic_write",
    "atomic_writer",
    "write_json",
    "write_text",
    "prepare_output_dir",
    "prepare_output_file",
    "prepare_output_options",
    "format_bytes",
    "check_free_space",
    "jsonable",
    "write_archive",
    "read_archive",
]


def format_bytes(n: float) -> str:
    """A byte count for a message, in binary units: ``"112 MiB"``, ``"42.6 PiB"``."""
    n = float(n)
    for unit, size in (
        ("EiB", 2**60),
        ("PiB", 2**50),
        ("TiB", 2**40),
        ("GiB", 2**30),
        ("MiB", 2**20),
    ):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    if n >= 1024:
        return f"{n / 1024:.3g} KiB"
    return f"{n:.0f} B"


@contextmanager
def atomic_writer(path: str | os.PathLike) -> Iterator[IO[bytes]]:
    """Open a binary temporary file beside ``path``; on success it replaces ``path`` atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Destination. Its folder is created if missing.
    """
    dest = Path(path)
    dest.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=".tmp", dir=dest.parent)
    # mkstemp creates the file 0600; give it the mode an ordinary open() would (umask).
    mask = os.umask(0)
    os.umask(mask)
    os.chmod(tmp, 0o666 & ~mask)
    try:
        with os.fdopen(fd, "wb") as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, dest)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def atomic_write(path: str | os.PathLike, write: Callable[[IO[bytes]], Any]) -> Path:
    """Call ``write(fh)`` on a binary temporary file, then move it to ``path`` atomically."""
    with atomic_writer(path) as fh:
        write(fh)
    return Path(path)


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Write a text file atomically (UTF-8)."""
    return atomic_write(path, lambda fh: fh.write(text.encode("utf-8")))


def jsonable(obj: Any) -> Any:
    """``obj`` with every non-finite float (a diverged run's figures) as None, which JSON has,
    and tuple keys as strings."""
    import math

    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def write_json(path: str | os.PathLike, obj: Any) -> Path:
    """Write JSON atomically, indented, with NaN/Inf refused (they are not JSON)."""
    return write_text(path, json.dumps(obj, indent=2, allow_nan=False) + "\n")


def _writable_dir(folder: Path, option: str, shown: Path, what: str) -> None:
    """Create ``folder`` if missing and prove it writable by making (and removing) a file."""
    for p in (folder, *folder.parents):  # the nearest existing ancestor must be a folder
        if p.exists():
            if not p.is_dir():
                reason = "it is an existing file" if p == shown else f"{str(p)!r} is a file"
                raise ParameterError(
                    f"The '{option}' option must be {what}. Got {str(shown)!r} instead ({reason})."
                )
            break
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".rbfnn-probe.", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ParameterError(
            f"The '{option}' option must be {what}. Got {str(shown)!r} instead "
            f"({exc.strerror or exc})."
        ) from None


def prepare_output_dir(path: str | os.PathLike, option: str = "--out") -> Path:
    """Check, before any work, that results can be written into the folder ``path``.

    The folder (and its parents) is created if missing, so that a long run cannot end in an
    error about its output.

    Parameters
    ----------
    path : str or os.PathLike
        The output folder.
    option : str
        The option or parameter that named it, for the message (e.g. ``"--out"``).

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    rbfnn.errors.ParameterError
        ``path`` is an existing file, or cannot be created or written to.
    """
    dest = Path(path)
    _writable_dir(dest, option, dest, "a folder that can be created and written to")
    return dest


def check_free_space(folder: str | os.PathLike, need: int, option: str, hint: str) -> None:
    """Refuse, before any work, an output that the disk under ``folder`` cannot hold.

    Parameters
    ----------
    folder : path
        An existing output folder.
    need : int
        Bytes the output will take.
    option : str
        The option that named the folder, for the message.
    hint : str
        What makes the output fit (e.g. "a shorter --duration").

    Raises
    ------
    rbfnn.errors.ParameterError
        ``need`` exceeds the free space.
    """
    import shutil

    free = shutil.disk_usage(folder).free
    if need > free:
        raise ParameterError(
            f"The '{option}' folder {str(folder)!r} has {format_bytes(free)} free but the output "
            f"needs {format_bytes(need)}; {hint}."
        )


def prepare_output_file(path: str | os.PathLike, option: str = "--json") -> Path:
    """:func:`prepare_output_dir` for an output file: its folder is checked and created; an
    existing file is fine (it will be replaced), an existing folder raises ``ParameterError``.
    """
    dest = Path(path)
    what = "a file path in a folder that can be created and written to"
    if dest.is_dir():
        raise ParameterError(
            f"The '{option}' option must be {what}. Got {str(dest)!r} instead "
            "(it is an existing folder)."
        )
    _writable_dir(dest.parent, option, dest, what)
    return dest


def prepare_output_options(args: Any, *names: str) -> None:
    """:func:`prepare_output_file` for each option ``--NAME`` that ``args`` (parsed options)
    sets to a path; unset and empty ones (``--report`` alone) are left out."""
    for name in names:
        path = getattr(args, name, None)
        if path:
            prepare_output_file(path, f"--{name}")


def write_archive(
    path: str | os.PathLike, arrays: dict[str, Any], header: dict, *, compress: bool = False
) -> Path:
    """Write ``arrays`` and a JSON ``header`` atomically as one ``.npz`` (nothing pickled).

    The header goes in as the bytes of ``header_json``; :func:`read_archive` reads both back.
    """
    import numpy as np

    p = Path(path)
    payload = dict(arrays)
    payload["header_json"] = np.frombuffer(
        json.dumps(header, allow_nan=True).encode("utf-8"), dtype=np.uint8
    )
    savez = np.savez_compressed if compress else np.savez
    atomic_write(p, lambda fh: savez(fh, **payload))
    return p


def read_archive(
    path: str | os.PathLike, required: tuple[str, ...], *, kind: str, bad: str, expected: str
) -> tuple[dict, dict[str, Any]]:
    """The header and every array of a file written by :func:`write_archive`.

    Parameters
    ----------
    path : path
    required : tuple of str
        Arrays the file must hold.
    kind : str
        What the file is, for the message on a missing file (``"no such <kind> file"``).
    bad : str
        What a file that is not one is called, e.g. ``"not a knowledge file"``.
    expected : str
        The end of every message: what was expected.

    Raises
    ------
    rbfnn.errors.ParameterError
        No such file, not a ``.npz`` archive, an archive without the header or the required
        arrays, or one that cannot be read.
    """
    import zipfile

    import numpy as np

    p = Path(path)
    if not p.is_file():
        raise ParameterError(f"{p}: no such {kind} file; {expected}.")
    # np.load would take any other file for a pickle (and advise loading it unsafely).
    if not zipfile.is_zipfile(p):
        raise ParameterError(f"{p}: {bad} (not a .npz archive); {expected}.")
    try:
        with np.load(p, allow_pickle=False) as z:
            missing = [k for k in ("header_json", *required) if k not in z.files]
            if missing:
                raise ParameterError(
                    f"{p}: {bad} (no {', '.join(missing)} in the archive); {expected}."
                )
            header = json.loads(bytes(z["header_json"]).decode("utf-8"))
            arrays = {k: np.array(z[k]) for k in z.files if k != "header_json"}
    except ParameterError:
        raise
    except (OSError, ValueError, KeyError, zipfile.BadZipFile) as exc:
        raise ParameterError(f"{p}: {bad} ({type(exc).__name__}: {exc}); {expected}.") from None
    return header, arrays
