"""mtrnn_lang: grounded verb-noun commands for a simulated iCub (Zhong et al.).

The subpackages, by concern (docs/architecture.md): language, demos, learning, control,
experiments, nodes, bench and cli.
"""
from pathlib import Path

#: The package's data: the dictionary and the shipped network.
DATA = Path(__file__).resolve().parent / 'data'
#: The network shipped for the demo and the default graph (set 1 held out; `make train` reproduces it).
SHIPPED_CHECKPOINT = DATA / 'demo_checkpoint.pt'
