"""A node given a params file that is missing or not YAML: one sentence and exit 2, not rcl's."""

import subprocess

import pytest

from neony_ros.launch.processes import executable_path


@pytest.mark.parametrize('content, says', [
    (None, 'cannot be read (No such file or directory).'),
    ('affect: [1, 2\n', 'is not YAML at line 2.'),
])
def test_a_bad_params_file_is_one_sentence_and_exit_2(tmp_path, content, says):
    path = tmp_path / 'params.yaml'
    if content is not None:
        path.write_text(content)
    out = subprocess.run([executable_path('affect_node'), '--ros-args', '--params-file',
                          str(path)], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert out.returncode == 2, out.stdout + out.stderr
    assert out.stderr.strip().splitlines() == [f'error: params file {path} {says}']
    assert 'parser.c' not in out.stdout + out.stderr
