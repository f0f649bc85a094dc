"""neony_render: a picture it cannot write is one sentence and exit 2, never an errno dump."""

import pytest

from neony_ros.physics import render


@pytest.mark.parametrize('out, says', [
    ('{tmp}/robot.txt', 'not a .png file'),
    ('{tmp}/missing/robot.png', 'does not exist'),
])
def test_a_path_it_cannot_write_is_refused_before_rendering(capsys, tmp_path, out, says):
    with pytest.raises(SystemExit) as info:
        render.main(['--out', out.format(tmp=tmp_path)])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert says in err[-1] and err[-1].startswith('neony_render: error: --out ')
    assert list(tmp_path.iterdir()) == []


def test_a_write_that_fails_is_one_sentence_and_exit_2(capsys):
    assert render.main(['--out', '/proc/neony-no-such.png']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ['neony_render: error: could not write /proc/neony-no-such.png (No such file '
                   'or directory); give a .png file in a folder you can write in.']
