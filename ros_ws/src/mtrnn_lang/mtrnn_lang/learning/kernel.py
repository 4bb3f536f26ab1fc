"""The training pass's fused per-step kernel (``bptt_kernel.cpp``), compiled for this machine at first use.

``get()`` returns the compiled module, or None where it cannot be built (no C++ compiler or Python
headers; or ``MTRNN_KERNEL=0``), in which case the training pass runs its per-step work as PyTorch
ops from Python: the same equations, slower. The build (about 30 s, once) goes to
``$MTRNN_LANG_CACHE`` or ``~/.cache/mtrnn_lang``, keyed by the source, PyTorch's version and
this CPU; later processes import it in a fraction of a second.
"""
from __future__ import annotations

import contextlib
import hashlib
import os
import platform
import shutil
import sys
import time
import warnings
from pathlib import Path

from .. import cache_dir  # the package's one cache folder (MTRNN_LANG_CACHE)

SOURCE = Path(__file__).with_name('bptt_kernel.cpp')
# 512-bit vectors for the element-wise loops where the compiler would pick 256 (an x86 option; without AVX-512
# it does nothing)
FLAGS = ['-O3', '-march=native', *(['-mprefer-vector-width=512'] if platform.machine() in ('x86_64', 'AMD64') else []),
         '-fopenmp', '-fopenmp-simd']
NAME = 'mtrnn_bptt_kernel'
STALE_LOCK_S = 600   # a build takes well under a minute: an older lock file is a killed build's
_state: dict = {}



def cpu_info(field: str) -> str | None:
    """The first /proc/cpuinfo line that starts with ``field`` (e.g. 'flags', 'model name'); None if none."""
    try:
        return next((line for line in Path('/proc/cpuinfo').read_text().splitlines() if line.startswith(field)),
                    None)
    except OSError:
        return None


def _cpu_flags() -> str:
    return cpu_info('flags') or platform.processor()


def build_key() -> str:
    import torch
    parts = [SOURCE.read_bytes(), torch.__version__.encode(), ' '.join(FLAGS).encode(), _cpu_flags().encode(),
             sys.version.encode()]
    return hashlib.sha256(b'\0'.join(parts)).hexdigest()[:16]


def get():
    """The compiled kernel module, or None (then the Python pass runs). Built once per process at most."""
    if 'module' not in _state:
        _state['module'] = _load() if os.environ.get('MTRNN_KERNEL', '1') != '0' else None
    return _state['module']


def _ninja_on_path() -> None:
    """torch builds with the ``ninja`` on PATH; the venv's (requirements.txt) is there only when activated."""
    if shutil.which('ninja') is None:
        try:
            import ninja
            os.environ['PATH'] = os.pathsep.join([ninja.BIN_DIR, os.environ.get('PATH', '')])
        except ImportError:
            pass


def _import(path: Path):
    import importlib.util
    spec = importlib.util.spec_from_file_location(NAME, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _load():
    try:
        import torch  # noqa: F401  (the module links against it)
        build = cache_dir() / f'bptt_kernel_{build_key()}'
        built, lock = build / f'{NAME}.so', build / 'lock'
        if built.exists() and not lock.exists():      # built before: imported, no build and no lock taken
            return _import(built)
        from torch.utils import cpp_extension
        _ninja_on_path()
        build.mkdir(parents=True, exist_ok=True)
        if lock.exists() and time.time() - lock.stat().st_mtime > STALE_LOCK_S:
            lock.unlink(missing_ok=True)              # left by a build that was killed (torch would wait forever)
        if not built.exists():
            print(f'mtrnn_lang: building the fused training kernel for this machine (once, about 30 s) in {build}',
                  file=sys.stderr, flush=True)
        return cpp_extension.load(name=NAME, sources=[str(SOURCE)], extra_cflags=FLAGS, extra_ldflags=['-fopenmp'],
                                  build_directory=str(build), verbose=False)
    except Exception as exc:   # no compiler, no headers, no ninja: the Python pass still trains
        detail = ' | '.join(line.strip() for line in str(exc).strip().splitlines()[-6:] if line.strip())
        warnings.warn(f'mtrnn_lang: the fused training kernel could not be built ({type(exc).__name__}: {detail}); '
                      'training runs the same pass as PyTorch ops, slower. Install a C++ compiler and the Python '
                      'headers to get it, or set MTRNN_KERNEL=0 to silence this.', RuntimeWarning, stacklevel=3)
        return None


@contextlib.contextmanager
def disabled():
    """Within this block the training pass runs its Python per-step ops (tests and bench compare the two)."""
    had, saved = 'module' in _state, _state.get('module')
    _state['module'] = None
    try:
        yield
    finally:
        if had:
            _state['module'] = saved
        else:
            del _state['module']      # not loaded before: get() loads it as it would have


if __name__ == '__main__':   # `python -m mtrnn_lang.learning.kernel`: build it now (make setup does)
    start = time.perf_counter()
    module = get()
    if module is None:
        sys.exit('the fused training kernel is not available; training runs the slower Python pass')
    print(f'fused training kernel ready ({module.__file__}, {time.perf_counter() - start:.1f} s)')
