"""The project's launcher: each graph node in its own process, from one graph file.

ROS 2's `launch` has no PyPI wheel, so this is the one place that starts nodes
(on a full ROS install, ``launch/graph.launch.py`` starts the same graph with
launch_ros). Node names map to Python modules through the ``mtrnn_lang.nodes``
entry points, so each package registers its own nodes.

The graph file is a ROS 2 params YAML: one ``node_name: ros__parameters:``
entry per node to start, ``/**:`` for parameters of every node (the default
graph sets ``use_sim_time`` there), namespaced keys (``/icub/mtrnn_controller``)
as ROS reads them. Beside ``ros__parameters`` a node's entry may say what the
launcher does with it, as launch_ros's Node action does:

    respawn: true       # restart the node when it dies ...
    respawn_delay: 1.0  # ... after this many seconds ...
    respawn_max: 3      # ... at most this many times

The nodes get the file without those keys, and with each plain ``node_name``
key written ``/**/node_name`` so that it also applies under a namespace.
"""
from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from importlib.metadata import entry_points
from pathlib import Path

import yaml

from icub_sim_bridge.node_main import localhost_only

DEFAULT_PARAMS = Path(__file__).resolve().parent.parent / 'config' / 'graph.yaml'
#: Launcher keys of a node's entry and their types (launch_ros's Node action has the same).
LAUNCH_KEYS = {'respawn': bool, 'respawn_delay': (int, float), 'respawn_max': int}


def node_modules() -> dict[str, str]:
    """Registered node name -> module with a ``main()``."""
    return {ep.name: ep.value for ep in entry_points(group='mtrnn_lang.nodes')}


@dataclass
class NodeSpec:
    """One node of a graph file: its name, and what the launcher does when it dies."""

    name: str
    respawn: bool = False
    respawn_delay: float = 1.0
    respawn_max: int = 3


def read_graph(params_file: str | Path) -> tuple[list[NodeSpec], dict]:
    """The nodes a graph file starts, checked against the registered nodes, and the params for the nodes."""
    path = Path(params_file)
    try:
        doc = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f'{path}: cannot read params YAML: {exc}') from exc
    if not isinstance(doc, dict) or not doc:
        raise ValueError(f'{path}: expected "node_name: ros__parameters: ..." entries')
    known = node_modules()
    unknown = [k.rstrip('/').rsplit('/', 1)[-1] for k in map(str, doc) if '*' not in k]
    unknown = [n for n in unknown if n not in known]
    if unknown:
        raise ValueError(f'{path}: unknown node(s) {unknown}; registered nodes: {sorted(known)}')
    specs, params = [], {}
    for key, entry in doc.items():
        key = str(key)
        if not isinstance(entry, dict) or 'ros__parameters' not in entry:
            raise ValueError(f'{path}: {key} needs a "ros__parameters:" mapping')
        extra = set(entry) - {'ros__parameters'} - set(LAUNCH_KEYS)
        if extra:
            raise ValueError(f'{path}: {key}: unknown key(s) {sorted(extra)} beside ros__parameters; '
                             f'the launcher reads {", ".join(LAUNCH_KEYS)}')
        for k, kind in LAUNCH_KEYS.items():
            if k in entry and (not isinstance(entry[k], kind) or isinstance(entry[k], bool) != (kind is bool)):
                raise ValueError(f'{path}: {key}.{k} = {entry[k]!r} must be a {getattr(kind, "__name__", "number")}')
        wildcard = '*' in key
        name = key.rstrip('/').rsplit('/', 1)[-1]
        if not wildcard:
            specs.append(NodeSpec(name, **{k: entry[k] for k in LAUNCH_KEYS if k in entry}))
        ros_key = key if wildcard or key.startswith('/') else f'/**/{key}'
        params[ros_key] = {'ros__parameters': entry['ros__parameters']}
    return specs, params


def graph_nodes(params_file: str | Path) -> list[str]:
    """Node names a graph file starts, checked against the registered nodes."""
    return [spec.name for spec in read_graph(params_file)[0]]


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
    spec: NodeSpec | None = None
    respawns: int = 0
    died_at: float | None = None     # monotonic time its death was seen

    @property
    def returncode(self):
        return self.proc.poll()


def start_node(name: str, params_file: str | Path, env: dict | None = None, log_dir: Path | None = None,
               extra_args: list[str] | None = None, append_log: bool = False) -> NodeProcess:
    """Start registered node ``name`` with the ROS params file ``params_file``."""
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
        out = open(log, 'ab' if append_log else 'wb')
    try:
        proc = subprocess.Popen(cmd, env=env, stdout=out, stderr=subprocess.STDOUT if out else None,
                                start_new_session=True, preexec_fn=_die_with_parent)
    finally:
        if out is not None:
            out.close()
    return NodeProcess(name, proc, log)


@dataclass
class Graph:
    """The nodes of a graph file, started together, respawned as the file says, stopped together."""

    params_file: Path
    env: dict | None = None
    log_dir: Path | None = None
    namespace: str = ''                  # e.g. '/icub': every node under it
    nodes: list[NodeProcess] = field(default_factory=list)

    def start(self, names: list[str] | None = None) -> 'Graph':
        specs, params = read_graph(self.params_file)
        self._tmp = None if self.log_dir else tempfile.TemporaryDirectory(prefix='mtrnn_lang_graph_')
        folder = self.log_dir or Path(self._tmp.name)
        folder.mkdir(parents=True, exist_ok=True)
        self.ros_params = folder / 'ros_params.yaml'     # what the nodes read: launcher keys removed
        self.ros_params.write_text(yaml.safe_dump(params, sort_keys=False))
        for spec in specs:
            if names is None or spec.name in names:
                self.nodes.append(self._start(spec))
        return self

    def _start(self, spec: NodeSpec, append_log: bool = False) -> NodeProcess:
        extra = ['-r', f'__ns:={self.namespace}'] if self.namespace else []
        node = start_node(spec.name, self.ros_params, self.env, self.log_dir, extra, append_log)
        node.spec = spec
        return node

    def dead(self) -> list[NodeProcess]:
        return [n for n in self.nodes if n.returncode is not None]

    def respawn(self, log=print) -> list[NodeProcess]:
        """Restart dead nodes that the graph file respawns (after their delay, up to their limit);
        returns the dead ones that stay dead."""
        gone = []
        now = time.monotonic()
        for i, node in enumerate(self.nodes):
            if node.returncode is None:
                continue
            spec = node.spec or NodeSpec(node.name)
            if not spec.respawn or node.respawns >= spec.respawn_max:
                gone.append(node)
                continue
            if node.died_at is None:
                node.died_at = now
                log(f'node {node.name} died (exit code {node.returncode}); respawning it in {spec.respawn_delay:g} s '
                    f'({node.respawns + 1} of at most {spec.respawn_max})')
            if now - node.died_at >= spec.respawn_delay:
                fresh = self._start(spec, append_log=True)
                fresh.respawns = node.respawns + 1
                self.nodes[i] = fresh
                log(f'respawned {node.name} (pid {fresh.proc.pid})')
        return gone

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
        if getattr(self, '_tmp', None) is not None:
            self._tmp.cleanup()
        return {n.name: n.returncode for n in self.nodes}

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()
