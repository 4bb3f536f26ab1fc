"""The workspace builds with colcon against the venv's ROS, as a ROS user would build it."""
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_colcon_build_installs_the_three_packages(tmp_path):
    colcon = Path(sys.executable).with_name('colcon')
    assert colcon.exists(), 'colcon is installed by `make setup` (colcon-common-extensions)'
    src = tmp_path / 'src'
    shutil.copytree(ROOT / 'ros_ws' / 'src', src, ignore=shutil.ignore_patterns('*.egg-info', '__pycache__'))
    r = subprocess.run([str(colcon), '--log-base', str(tmp_path / 'log'), 'build', '--base-paths', str(src),
                        '--build-base', str(tmp_path / 'build'), '--install-base', str(tmp_path / 'install')],
                       cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert '3 packages finished' in r.stdout
    for pkg in ('mtrnn_lang', 'icub_sim_bridge', 'som_codec'):
        share = tmp_path / 'install' / pkg / 'share'
        assert (share / 'ament_index' / 'resource_index' / 'packages' / pkg).exists()
        assert (share / pkg / 'package.xml').exists()
    assert (tmp_path / 'install' / 'mtrnn_lang' / 'lib' / 'mtrnn_lang' / 'command_parser').exists()
    # What a full ROS install needs: the CLI where the Dockerfile puts it on PATH, the launch file and the graph.
    assert (tmp_path / 'install' / 'mtrnn_lang' / 'lib' / 'mtrnn_lang' / 'mtrnn-lang').exists()
    share = tmp_path / 'install' / 'mtrnn_lang' / 'share' / 'mtrnn_lang'
    assert (share / 'launch' / 'graph.launch.py').exists() and (share / 'config' / 'graph.yaml').exists()
