"""mtrnn_lang: grounded verb-noun commands for a simulated iCub (Zhong et al.).

The subpackages, by concern (docs/architecture.md): language, demos, learning, control,
experiments, nodes, bench and cli.
"""
import os
from pathlib import Path

from icub_sim_bridge.files import user_cache

#: The package's data: the dictionary and the shipped network.
DATA = Path(__file__).resolve().parent / 'data'
#: The network shipped for the demo and the default graph (set 1 held out; `make train` reproduces it).
SHIPPED_CHECKPOINT = DATA / 'demo_checkpoint.pt'


def cache_dir() -> Path:
    """Where mtrnn_lang keeps what it builds once (the training kernel, the adapted acoustic model, the
    benchmarks' demonstrations): ``$MTRNN_LANG_CACHE``, else ``$XDG_CACHE_HOME/mtrnn_lang`` or
    ``~/.cache/mtrnn_lang``."""
    return Path(os.environ.get('MTRNN_LANG_CACHE') or user_cache('mtrnn_lang'))
