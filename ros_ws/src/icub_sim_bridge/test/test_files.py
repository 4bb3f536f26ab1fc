import stat

import numpy as np
import pytest

from icub_sim_bridge.files import write_atomically, write_text_atomically


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / 'result.json'
    write_text_atomically(path, '{"old": 1}')

    def half_then_fail(tmp):
        tmp.write_text('{"new": ')
        raise OSError('disk full')

    with pytest.raises(OSError, match='disk full'):
        write_atomically(path, half_then_fail)
    assert path.read_text() == '{"old": 1}'
    assert sorted(p.name for p in tmp_path.iterdir()) == ['result.json']


def test_the_new_file_has_a_plain_files_mode_in_a_new_folder_and_keeps_its_suffix(tmp_path):
    path = tmp_path / 'codec' / 'som.npz'
    write_atomically(path, lambda tmp: np.savez(tmp, w=np.arange(3)))
    assert sorted(p.name for p in path.parent.iterdir()) == ['som.npz']
    assert np.load(path)['w'].tolist() == [0, 1, 2]
    plain = tmp_path / 'plain'
    plain.write_text('')                                  # what open() gives under this umask
    assert stat.S_IMODE(path.stat().st_mode) == stat.S_IMODE(plain.stat().st_mode)

