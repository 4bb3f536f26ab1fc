"""The project's launcher: each graph node in its own process, from one params YAML.

ROS 2's `launch` has no PyPI wheel, so this is the one place that starts nodes.
Node names map to Python modules through the ``mtrnn_lang.nodes`` entry points,
so each package registers its own nodes.
"""
from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
from dataclasses import dataclass, field
from importlib.metadata import entry_points
from pathlib import Path

import yaml

from icub_sim_bridge.node_main import localhost_only

DEFAULT_PARAMS = Path(__file__).resolve().parent.parent / 'config' / 'graph.yaml'


def node_modules() -> dict[str, str]:
    """Registered node name -> module with a ``main()``."""
    return {ep.name: ep.value for ep in entry_points(group='mtrnn_lang.nodes')}


def graph_nodes(params_file: str | Path) -> list[str]:
    """Node names in a ROS 2 params YAML, checked against the registered nodes."""
    path = Path(params_file)
    try:
        doc = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f'{path}: cannot read params YAML: {exc}') from exc
    if not isinstance(doc, dict) or not doc:
        raise ValueError(f'{path}: expected "node_name: ros__parameters: ..." entries')
    known = node_modules()
    names = [str(n).lstrip('/') for n in doc]
    unknown = [n for n in names if n not in known]
    if unknown:
        raise ValueError(f'{path}: unknown node(s) {unknown}; registered nodes: {sorted(known)}')
    for name in names:
        entry = doc['/' + name] if '/' + name in doc else doc[name]
        if not isinstance(entry, dict) or 'ros__parameters' not in entry:
            raise ValueError(f'{path}: {name} needs a "ros__parameters:" mapping')
    return names


def _die_with_parent() -> None:
    # A node must not outlive a launcher that was killed without cleaning up.
    try:
        ctypes.CDLL('libc.so.6', use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


@dataclass
class NodeProcess:
    """One node running in its own process."""

    name: str
    proc: subprocess.Popen
    log: Path | None = None

    @property
    def returncode(self):
        return self.proc.poll()


def start_node(name: str, params_file: str | Path, env: dict | None = None,
               log_dir: Path | None = None, extra_args: list[str] | None = None) -> NodeProcess:
    """Start registered node ``name`` with its parameters from ``params_file``."""
    module = node_modules()[name]
    env = localhost_only(dict(os.environ if env is None else env))
    env.setdefault('PYTHONUNBUFFERED', '1')
    cmd = [sys.executable, '-m', module, '--ros-args', '-r', f'__node:={name}',
           '--params-file', str(params_file), *(extra_args or [])]
    log = None
    out = None
    if log_dir is not None:
        log_dir.mkdir(parents=True, exist_ok=True)
        log = log_dir / f'{name}.log'
        out = open(log, 'wb')
    try:
        proc = subprocess.Popen(cmd, env=env, stdout=out, stderr=subprocess.STDOUT if out else None,
                                start_new_session=True, preexec_fn=_die_with_parent)
    finally:
        if out is not None:
            out.close()
    return NodeProcess(name, proc, log)


@dataclass
class Graph:
    """A set of node processes started together and stopped together."""

    params_file: Path
    env: dict | None = None
    log_dir: Path | None = None
    nodes: list[NodeProcess] = field(default_factory=list)

    def start(self, names: list[str] | None = None) -> 'Graph':
        for name in names or graph_nodes(self.params_file):
            self.nodes.append(start_node(name, self.params_file, self.env, self.log_dir))
        return self

    def dead(self) -> list[NodeProcess]:
        return [n for n in self.nodes if n.returncode is not None]

    def stop(self, timeout: float = 10.0) -> dict[str, int]:
        """SIGINT every node, then SIGTERM and SIGKILL what is left; name -> exit code."""
        for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
            alive = [n for n in self.nodes if n.returncode is None]
            if not alive:
                break
            for n in alive:
                try:
                    n.proc.send_signal(sig)
                except ProcessLookupError:
                    pass
            for n in alive:
                try:
                    n.proc.wait(wait)
                except subprocess.TimeoutExpired:
                    pass
        return {n.name: n.returncode for n in self.nodes}

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()
