"""`mtrnn-lang paper --quick`: every experiment end to end on recorded bags, through Ray, and resuming."""
import contextlib
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

EXPECTED_JOBS = 13


@pytest.fixture(scope='module')
def demos(tmp_path_factory):
    """All 81 verb-noun combinations at one location (the 3x3 set is among them)."""
    out = tmp_path_factory.mktemp('paper') / 'demos'
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    r = subprocess.run([sys.executable, '-m', 'mtrnn_lang.cli', 'record', '--out', str(out), '--locations', '1'],
                       env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    return out


def paper(*args, timeout=900):
    return subprocess.run([sys.executable, '-m', 'mtrnn_lang.cli', 'paper', *args], capture_output=True, text=True,
                          timeout=timeout, env=dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST'))


def test_quick_paper_writes_every_table_and_resumes(demos, tmp_path):
    out = tmp_path / 'report'
    r = paper('--quick', '--data', str(demos), '--out', str(out), '--workers', '2')
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert 'Ray on this machine: 2 workers at 127.0.0.1:' in r.stdout   # the engine stays on loopback
    results = sorted((out / 'runs').glob('*/result.json'))
    assert len(results) == EXPECTED_JOBS
    readme = (out / 'README.md').read_text()
    for heading in ('Experiment 1: parameter settings', 'Experiment 2: generalisation', 'Behaviour in physics',
                    'Experiment 3: input removal', 'Weight distances', 'PCA', "qualitative claims"):
        assert heading in readme, heading
    # Every network appears with its own numbers beside the paper's.
    for row in ('| set1 | mtrnn |', '| set1 | lstm |', '| set1 | gru |', '| set1 | ctrnn |'):
        line = next(x for x in readme.splitlines() if x.startswith(row))
        assert re.search(r'\| 0\.\d{4} \|', line), line
    assert '| set1 | paper MTRNN | – | 0.0052 |' in readme
    assert 'not run yet' not in readme
    physics = json.loads((out / 'runs' / 'mtrnn_9x9_set1' / 'result.json').read_text())['physics']
    assert len(physics) == 9 and {p['location'] for p in physics} == {1}   # set 1 at the recorded location
    # The trainings run at the command's priority, not at Ray's niceness 15 for its workers.
    machine = json.loads((out / 'runs' / 'mtrnn_9x9_set1' / 'result.json').read_text())['machine']
    assert machine['niceness'] == os.nice(0), machine
    assert readme.count('| held |') + readme.count('| not held |') == 3
    for png in ('pca_contexts.png', 'sequence_61_set1.png'):
        assert (out / 'figures' / png).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert 'wall time' in readme
    assert re.search(r'\| without verb \| \d+\.\d{4} \|', readme), readme   # weight_distances.json

    # What git keeps of a run under docs/paper (the repository's .gitignore decides) writes the same report,
    # with no demonstrations at hand (a fresh checkout has none).
    kept = out.parent / 'kept'
    files = [p.relative_to(out) for p in out.rglob('*') if p.is_file()]
    repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ignored = subprocess.run(['git', 'check-ignore', '--no-index', '--stdin'], cwd=repo, capture_output=True,
                             text=True, input='\n'.join(f'docs/paper/{f}' for f in files)).stdout.split()
    for f in files:
        if f'docs/paper/{f}' not in ignored:
            (kept / f).parent.mkdir(parents=True, exist_ok=True)
            (kept / f).write_bytes((out / f).read_bytes())
    assert (kept / 'runs' / 'mtrnn_9x9_set1' / 'result.json').exists() and (kept / 'weight_distances.json').exists()
    project = tmp_path / 'PROJECT.md'        # a project README's summary block, rewritten from the results
    project.write_text('intro\n<!-- mtrnn-lang paper: begin -->\nSTALE\n<!-- mtrnn-lang paper: end -->\noutro\n')
    r = paper('--quick', '--data', str(tmp_path / 'none'), '--out', str(kept), '--report-only', '--readme',
              str(project))
    assert r.returncode == 0 and f'{EXPECTED_JOBS} already finished' in r.stdout, r.stdout[-3000:] + r.stderr[-3000:]
    summary = project.read_text()
    assert summary.startswith('intro\n') and summary.endswith('outro\n') and 'STALE' not in summary
    assert 'From [the report](kept/README.md)' in summary and '13 of 13 trainings finished)' in summary, summary
    for line in ('Generalisation, set1 held out', 'Input removal, 3x3 test 1', 'Input removal, 9x9 test 1',
                 'Weight distances', 'The qualitative claims', 'The MTRNN beside baselines of its size'):
        assert line in summary, summary
    assert not list(kept.rglob('*.pt')) and not list(kept.rglob('*.npz'))
    tables = [x for x in (kept / 'README.md').read_text().splitlines() if x.startswith('|') or x.startswith('![')]
    assert tables == [x for x in readme.splitlines() if x.startswith('|') or x.startswith('![')]

    # Without the weight distances (and the weights, which git does not keep) the four 3x3 test-1 networks
    # count as unfinished: a rerun trains them again.
    (kept / 'weight_distances.json').unlink()
    r = paper('--quick', '--data', str(tmp_path / 'none'), '--out', str(kept), '--report-only')
    assert r.returncode == 0 and f'{EXPECTED_JOBS - 4} already finished' in r.stdout, r.stdout[-3000:]
    assert re.search(r'\| removal \| \d+/\d+ \| .* \| 4 \(\d+ min\) \|', (kept / 'README.md').read_text())
    assert 'Left: 4 trainings, about' in (kept / 'README.md').read_text()    # and how long they will take

    # A rerun keeps what finished; a training whose result was lost is evaluated again from its checkpoint.
    (out / 'runs' / 'lstm_9x9_set1' / 'result.json').unlink()
    r = paper('--quick', '--data', str(demos), '--out', str(out), '--workers', '1')
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert f'{EXPECTED_JOBS - 1} already finished' in r.stdout
    assert (out / 'runs' / 'lstm_9x9_set1' / 'result.json').exists()
    timing = json.loads((out / 'timing.json').read_text())
    assert len(timing['runs']) == 2 and timing['runs'][1]['trained'] == 1


@pytest.mark.parametrize('signum', [signal.SIGTERM, signal.SIGINT, None])
def test_a_stopped_sitting_saves_its_wall_time_and_report(demos, tmp_path, signum):
    """SIGTERM, SIGINT even where the shell that started the run in the background left it ignored, or the
    sitting's --time-limit (signum None) ends the sitting with its wall time and report saved and no Ray process
    left behind; a rerun resumes the training."""
    out = tmp_path / 'report'
    run = out / 'runs' / 'mtrnn_9x9_set1'
    limit = ['--time-limit', '2.5'] if signum is None else []
    p = subprocess.Popen([sys.executable, '-m', 'mtrnn_lang.cli', 'paper', '--quick', '--epochs', '100000', *limit,
                          '--data', str(demos), '--out', str(out), '--workers', '1', '--only', 'mtrnn_9x9_set1'],
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True,
                         env=dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST'),
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    try:
        deadline = time.monotonic() + 300
        while not (run / 'checkpoint.pt').exists():      # the training is under way
            if p.poll() is not None or time.monotonic() > deadline:
                if p.poll() is None:
                    os.killpg(p.pid, signal.SIGKILL)
                pytest.fail('no checkpoint: ' + p.communicate(timeout=60)[0][-3000:])
            time.sleep(0.5)
        assert len(_in_session(p.pid)) > 2        # the run, Ray's GCS, raylet and the training's worker
        if signum is not None:
            p.send_signal(signum)
        stdout, _ = p.communicate(timeout=240)
        deadline = time.monotonic() + 15          # Ray's processes go with the run
        while (left := _in_session(p.pid)) and time.monotonic() < deadline:
            time.sleep(0.5)
        assert not left, left
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(p.pid, signal.SIGKILL)
    timing = json.loads((out / 'timing.json').read_text())
    if signum is None:
        assert p.returncode == 75, stdout[-3000:]
        assert 'stopped at the time limit (2.5 min)' in stdout, stdout[-3000:]
        assert 120 <= timing['runs'][0]['seconds'] < 150 + 60, timing   # the limit, less loading, plus a save
    else:
        assert p.returncode == 128 + signum, stdout[-3000:]
        assert f'stopped by {signal.Signals(signum).name}' in stdout, stdout[-3000:]
    assert len(timing['runs']) == 1 and timing['runs'][0]['seconds'] > 0 and timing['runs'][0]['trained'] == 0
    assert 'wall time' in (out / 'README.md').read_text()
    assert not (run / 'result.json').exists()
    r = paper('--quick', '--epochs', '100000', '--out', str(out), '--list', '--only', 'mtrnn_9x9_set1')
    assert 'resumes from its last checkpoint' in r.stdout, r.stdout


def _in_session(sid: int) -> list[str]:
    """The command lines of this machine's processes in session ``sid`` (field 6 of /proc/PID/stat)."""
    found = []
    for stat in Path('/proc').glob('[0-9]*/stat'):
        try:
            fields = stat.read_text().rsplit(')', 1)[1].split()     # after "pid (comm)"
            if int(fields[3]) == sid:
                found.append((stat.parent / 'cmdline').read_bytes().replace(b'\0', b' ').decode(errors='replace'))
        except (OSError, IndexError, ValueError):     # the process has ended
            continue
    return found


def test_paper_names_missing_data(tmp_path):
    r = paper('--quick', '--data', str(tmp_path / 'nothing'), '--out', str(tmp_path / 'r'))
    assert r.returncode == 2 and 'mtrnn-lang record' in r.stdout
    r = paper('--quick', '--data', str(tmp_path / 'nothing'), '--out', str(tmp_path / 'r'), '--time-limit', '0')
    assert r.returncode == 2 and 'more than 0' in r.stdout
    r = paper('--quick', '--out', str(tmp_path / 'r'), '--nice', '-5')
    assert r.returncode == 2 and 'from 0 to 19' in r.stdout
    r = paper('--quick', '--out', str(tmp_path / 'r'), '--only', 'sweep_70-5-50-120_t9')
    assert r.returncode == 2 and 'no experiment or training named sweep_70-5-50-120_t9' in r.stdout, r.stdout


def test_paper_lists_each_training_with_its_state(tmp_path):
    run = tmp_path / 'r' / 'runs'
    (run / 'mtrnn_3x3_set2').mkdir(parents=True)
    (run / 'mtrnn_3x3_set2' / 'result.json').write_text(json.dumps({'seconds': 600.0}))
    (run / 'mtrnn_9x9_set2').mkdir()
    (run / 'mtrnn_9x9_set2' / 'train_log.csv').write_text('epoch,loss,loss_per_step,seconds,validation_rms\r\n'
                                                          '1,9.0,0.1,2.0,\r\n2,8.0,0.1,4.0,\r\n')
    (run / 'mtrnn_9x9_set2' / 'checkpoint.pt').write_bytes(b'')
    r = paper('--out', str(tmp_path / 'r'), '--list', '--only', 'generalisation', 'mtrnn_3x3_set2')
    assert r.returncode == 0, r.stdout + r.stderr
    lines = [' '.join(x.split()) for x in r.stdout.splitlines() if x.startswith(('mtrnn_', 'sweep_', 'no-'))]
    assert lines == ['mtrnn_3x3_set2 removal finished (10 min)',     # the finished, then in the order they start:
                     'mtrnn_9x9_set2 generalisation at epoch 2 of 2000, resumes from its last checkpoint',
                     'mtrnn_9x9_set1 generalisation not started',
                     'mtrnn_9x9_set3 generalisation not started'], r.stdout
    assert '1 of 4 finished' in r.stdout
    (run / 'mtrnn_9x9_set2' / 'checkpoint.pt').unlink()       # a fresh checkout: the log without the checkpoint
    r = paper('--out', str(tmp_path / 'r'), '--list', '--only', 'mtrnn_9x9_set2')
    assert 'reached epoch 2 of 2000; its checkpoint is not here, so it starts again' in r.stdout, r.stdout
