"""Files written atomically: a reader, or a run killed mid-write, sees the old file or the whole new one."""
from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path


def write_atomically(path: str | Path, write: Callable[[Path], object], mode: int | None = None) -> Path:
    """``write(tmp)`` to a temporary file beside ``path``, then rename it over ``path``; the folder is made if
    missing. On any error the temporary file is removed and ``path`` is left as it was. ``mode`` defaults to
    what a plain ``open`` would give (0666 less the umask), not mkstemp's 0600. ``tmp`` ends in ``path``'s
    suffix; for .npz archives use ``write_npz_atomically`` (numpy adds .npz to a name without it)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=path.parent, prefix='.tmp-', suffix=path.suffix)
    os.close(fd)
    tmp = Path(name)
    try:
        write(tmp)
        os.chmod(tmp, _default_mode() if mode is None else mode)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def write_text_atomically(path: str | Path, text: str) -> Path:
    return write_atomically(path, lambda tmp: tmp.write_text(text))


def write_bytes_atomically(path: str | Path, data: bytes) -> Path:
    return write_atomically(path, lambda tmp: tmp.write_bytes(data))


def write_npz_atomically(path: str | Path, arrays: dict, compressed: bool = False) -> Path:
    """``arrays`` as an .npz archive at ``path``, whatever its name ends in (numpy is given a file, so it adds
    no .npz suffix of its own)."""
    import numpy as np
    save = np.savez_compressed if compressed else np.savez

    def write(tmp: Path) -> None:
        with open(tmp, 'wb') as f:
            save(f, **arrays)
    return write_atomically(path, write)


def user_cache(name: str) -> Path:
    """``$XDG_CACHE_HOME/name``, or ``~/.cache/name``: where a package keeps what it builds once."""
    return Path(os.environ.get('XDG_CACHE_HOME') or Path.home() / '.cache') / name


def _default_mode() -> int:
    """0666 less this process's umask, read without setting it (os.umask would, for every thread at once)."""
    try:
        for line in Path('/proc/self/status').read_text().splitlines():
            if line.startswith('Umask:'):
                return 0o666 & ~int(line.split()[1], 8)
    except OSError:
        pass
    return 0o644
