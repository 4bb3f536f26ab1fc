"""Lint and architecture: ruff over the workspace and the tests, and the import rules of docs/architecture.md.

The rules: rclpy and ROS messages only in node modules, the launcher, the graph client, the
bench's graph figures and the CLI; imports between mtrnn_lang's subpackages run one way
(cli -> bench -> experiments and nodes -> control -> learning -> demos -> language), and the
packages below never import the ones above (mtrnn_lang -> som_codec -> icub_sim_bridge).
"""
import ast
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / 'ros_ws' / 'src'
PACKAGES = ('icub_sim_bridge', 'som_codec', 'mtrnn_lang')
ROS = ('rclpy', 'builtin_interfaces', 'rcl_interfaces', 'rosgraph_msgs', 'rosidl_runtime_py')
# Modules that may import rclpy or ROS messages (package-relative paths; a folder means all in it).
ROS_ALLOWED = ('icub_sim_bridge/bridge_node.py', 'icub_sim_bridge/node_main.py', 'icub_sim_bridge/status.py',
               'som_codec/encoder_node.py', 'som_codec/decoder_node.py', 'mtrnn_lang/nodes/', 'mtrnn_lang/cli/',
               'mtrnn_lang/bench/graph.py')
# mtrnn_lang's subpackages, lowest first: each imports only from those below it (and itself).
LAYERS = {'language': 0, 'demos': 1, 'learning': 2, 'control': 3, 'experiments': 4, 'nodes': 4, 'bench': 5,
          'cli': 6}
RANK = {'icub_sim_bridge': 0, 'som_codec': 1, 'mtrnn_lang': 2}


def modules():
    """(package-relative path, dotted module name) of every module of the three packages."""
    for pkg in PACKAGES:
        for path in sorted((SRC / pkg / pkg).rglob('*.py')):
            rel = path.relative_to(SRC / pkg)
            yield path, '.'.join(rel.with_suffix('').parts).removesuffix('.__init__')


def imported(path: Path, name: str) -> set[str]:
    """Absolute names of every module ``path`` imports, at the top or inside functions."""
    tree = ast.parse(path.read_text(), str(path))
    package = name if path.name == '__init__.py' else name.rpartition('.')[0]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ''
            if node.level:
                parts = package.split('.')[:len(package.split('.')) - node.level + 1]
                base = '.'.join(parts + ([base] if base else []))
            out.add(base)
            out.update(f'{base}.{alias.name}' for alias in node.names)
    return out


def is_ros(module: str) -> bool:
    top = module.split('.')[0]
    return top in ROS or top.endswith('_msgs') or top.endswith('_srvs')


def ros_allowed(path: Path) -> bool:
    rel = path.relative_to(SRC).as_posix().split('/', 1)[1]
    return any(rel.startswith(a) if a.endswith('/') else rel == a for a in ROS_ALLOWED)


def test_ruff_finds_nothing():
    r = subprocess.run([sys.executable, '-m', 'ruff', 'check', '--output-format', 'concise', 'ros_ws/src', 'tests'],
                       cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr


def test_rclpy_only_in_node_modules_the_launcher_the_client_the_bench_graph_and_the_cli():
    offenders = {name: sorted(m for m in imported(path, name) if is_ros(m))
                 for path, name in modules() if not ros_allowed(path)}
    assert not {k: v for k, v in offenders.items() if v}


def test_imports_run_one_way():
    wrong = []
    for path, name in modules():
        pkg = name.split('.')[0]
        sub = name.split('.')[1] if pkg == 'mtrnn_lang' and name.count('.') >= 1 else None
        for target in imported(path, name):
            top = target.split('.')[0]
            if top in RANK and RANK[top] > RANK[pkg]:
                wrong.append(f'{name} imports {target}: {pkg} is below {top}')
            if pkg == top == 'mtrnn_lang' and sub in LAYERS and target.count('.') >= 1:
                other = target.split('.')[1]
                if other in LAYERS and other != sub and LAYERS[other] >= LAYERS[sub]:
                    wrong.append(f'{name} imports {target}: {sub} may import only from below it')
    assert not wrong, '\n'.join(wrong)


def test_every_module_outside_the_ros_side_imports_without_ros():
    names = [name for path, name in modules() if not ros_allowed(path) and not name.endswith('__main__')]
    script = textwrap.dedent(f"""
        import importlib, sys
        ROS = {ROS!r}

        class NoRos:
            def find_spec(self, name, path=None, target=None):
                top = name.split('.')[0]
                if top in ROS or top.endswith('_msgs') or top.endswith('_srvs'):
                    raise ImportError(f'{{name}}: ROS is blocked in this test')

        sys.meta_path.insert(0, NoRos())
        for name in {names!r}:
            importlib.import_module(name)
        print(len({names!r}))
    """)
    r = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert int(r.stdout.split()[-1]) >= 30


def test_the_package_root_holds_its_subpackages():
    root = SRC / 'mtrnn_lang' / 'mtrnn_lang'
    assert len(list(root.glob('*.py'))) <= 8
    assert {p.name for p in root.iterdir() if (p / '__init__.py').exists()} >= set(LAYERS)


def test_each_package_xml_declares_the_ros_packages_its_modules_import():
    import re
    for pkg in PACKAGES:
        xml = (SRC / pkg / 'package.xml').read_text()
        declared = set(re.findall(r'<(?:exec_|build_|)depend>([^<]+)</', xml))
        used = {m.split('.')[0] for path, name in modules() if name.startswith(pkg)
                for m in imported(path, name) if is_ros(m)}
        used |= {m.split('.')[0] for path, name in modules() if name.startswith(pkg)
                 for m in imported(path, name) if m.split('.')[0] in PACKAGES and m.split('.')[0] != pkg}
        assert used <= declared, f'{pkg}/package.xml lacks {sorted(used - declared)}'
