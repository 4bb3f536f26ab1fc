"""Benchmark figures: what `mtrnn-lang bench` measures and prints.

Each package registers callables under the ``mtrnn_lang.bench`` entry-point
group; a callable returns a list of Figure (or of dicts with Figure's fields,
for packages that do not depend on this one). A ratio figure measures both sides
in the same run, so it does not depend on how busy the machine is.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
from importlib.metadata import entry_points


@dataclass
class Figure:
    """One measured figure and the target it is held to."""

    name: str        # e.g. 'parser.commands_per_second'
    value: float
    unit: str
    target: str      # e.g. '>= 100'
    note: str = ''   # how it was measured

    @property
    def met(self) -> bool | None:
        op, _, bound = self.target.partition(' ')
        try:
            b = float(bound)
        except ValueError:
            return None
        return {'>=': self.value >= b, '<=': self.value <= b, '>': self.value > b, '<': self.value < b}.get(op)

    def as_json(self) -> dict:
        d = asdict(self)
        d.pop('name')
        return d


def registered() -> dict[str, object]:
    """Benchmark group name -> entry point."""
    return {ep.name: ep for ep in entry_points(group='mtrnn_lang.bench')}
