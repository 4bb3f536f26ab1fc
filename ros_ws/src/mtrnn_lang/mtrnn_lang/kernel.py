"""The training pass's fused per-step kernel (``bptt_kernel.cpp``), compiled for this machine at first use.

``get()`` returns the compiled module, or None where it cannot be built (no C++ compiler or Python
headers; or ``MTRNN_KERNEL=0``), in which case the training pass runs its per-step work as PyTorch
ops from Python: the same equations, about a third slower per epoch. The build (about a minute,
once) goes to ``$MTRNN_LANG_CACHE`` or ``~/.cache/mtrnn_lang``, keyed by the source, PyTorch's
version and this CPU; later processes load it in a fraction of a second.
"""
from __future__ import annotations

import contextlib
import hashlib
import os
import platform
import shutil
import sys
import warnings
from pathlib import Path

SOURCE = Path(__file__).with_name('bptt_kernel.cpp')
FLAGS = ['-O3', '-march=native', '-fopenmp', '-fopenmp-simd']
_state: dict = {}


def cache_dir() -> Path:
    return Path(os.environ.get('MTRNN_LANG_CACHE') or Path.home() / '.cache' / 'mtrnn_lang')


def _cpu_flags() -> str:
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('flags'):
                return line
    except OSError:
        pass
    return platform.processor()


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


def _load():
    try:
        from torch.utils import cpp_extension
        _ninja_on_path()
        build = cache_dir() / f'bptt_kernel_{build_key()}'
        build.mkdir(parents=True, exist_ok=True)
        if not any(build.glob('*.so')):
            print(f'mtrnn_lang: building the fused training kernel for this machine (once, about a minute) '
                  f'in {build}', file=sys.stderr, flush=True)
        return cpp_extension.load(name='mtrnn_bptt_kernel', sources=[str(SOURCE)], extra_cflags=FLAGS,
                                  extra_ldflags=['-fopenmp'], build_directory=str(build), verbose=False)
    except Exception as exc:   # no compiler, no headers, no ninja: the Python pass still trains
        warnings.warn(f'mtrnn_lang: the fused training kernel could not be built ({type(exc).__name__}: '
                      f'{str(exc).strip().splitlines()[-1] if str(exc).strip() else exc}); training runs the '
                      'slower Python pass. Install a C++ compiler and the Python headers to get it, or set '
                      'MTRNN_KERNEL=0 to silence this.', RuntimeWarning, stacklevel=3)
        return None


@contextlib.contextmanager
def disabled():
    """Within this block the training pass runs its Python per-step ops (tests and bench compare the two)."""
    saved = _state.get('module', _state)
    _state['module'] = None
    try:
        yield
    finally:
        if saved is _state:
            del _state['module']
        else:
            _state['module'] = saved


if __name__ == '__main__':   # `python -m mtrnn_lang.kernel`: build it now (make setup does)
    import time
    start = time.perf_counter()
    module = get()
    if module is None:
        sys.exit('the fused training kernel is not available; training runs the slower Python pass')
    print(f'fused training kernel ready ({module.__file__}, {time.perf_counter() - start:.1f} s)')
