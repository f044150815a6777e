"""Output folders and atomic writes.

* ``--out`` is optional everywhere: without it a new numbered folder ``runs/<command>-NNN``
  is created, so running a command twice never fails or overwrites.
* An existing folder that already holds any of the files a command writes is refused unless
  ``force=True`` (``--force``).
* Every file is written to a temporary name in the same folder and renamed into place.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable
from pathlib import Path

from diffprop.errors import DiffpropError


def prepare_output_dir(out: str | Path | None, command: str, files: Iterable[str],
                       force: bool = False, root: str | Path = "runs") -> Path:
    """Return the folder to write into, creating it; refuse to overwrite without ``force``."""
    if out is None:
        base = Path(root)
        base.mkdir(parents=True, exist_ok=True)
        for i in range(1, 100_000):
            candidate = base / f"{command}-{i:03d}"
            try:
                candidate.mkdir()
                return candidate
            except FileExistsError:
                continue
        raise DiffpropError(f"{base}: no free numbered output folder")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise DiffpropError(f"--out {out}: exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    existing = [f for f in files if (out / f).exists()]
    if existing and not force:
        raise DiffpropError(
            f"--out {out}: already holds {existing[0]} (use --force to overwrite)"
        )
    return out


def _umask_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def _publish(tmp: str, path: Path, fill) -> Path:
    """Run ``fill()`` (writes ``tmp``), give ``tmp`` the usual file mode (mkstemp creates
    0600) and rename it onto ``path``; on any failure remove ``tmp`` and re-raise."""
    try:
        fill()
        os.chmod(tmp, _umask_mode())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def _atomic(path: Path, write) -> Path:
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")

    def fill():
        with os.fdopen(fd, "wb") as fh:
            write(fh)

    return _publish(tmp, path, fill)


def atomic_write_text(path: str | Path, text: str) -> Path:
    return _atomic(Path(path), lambda fh: fh.write(text.encode()))


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    return _atomic(Path(path), lambda fh: fh.write(data))


def atomic_savefig(fig, path: str | Path, **kwargs) -> Path:
    """Save a matplotlib figure atomically (format from the suffix)."""
    path = Path(path)
    fmt = kwargs.pop("format", path.suffix.lstrip(".") or "png")
    return _atomic(path, lambda fh: fig.savefig(fh, format=fmt, **kwargs))


def atomic_write_with(path: str | Path, writer) -> Path:
    """Call ``writer(tmp_path)`` for libraries that write by file name (meshio), then rename."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix)
    os.close(fd)
    return _publish(tmp, path, lambda: writer(tmp))


def write_csv(path: str | Path, columns: list[str], rows: Iterable[Iterable]) -> Path:
    """Write a CSV atomically; floats with 6 significant digits, None as an empty cell."""
    def fmt(v):
        if v is None:
            return ""
        if isinstance(v, float):
            return f"{v:.6g}"
        return str(v)

    lines = [",".join(columns)] + [",".join(fmt(v) for v in row) for row in rows]
    return atomic_write_text(path, "\n".join(lines) + "\n")
