"""neony_launch starts every installed node, names what is missing, and stops cleanly."""

from harness import executable, start_process
from neony_ros.launch import GRAPH, installed_executables


def run_launcher(*args, timeout_s=120.0):
    proc = start_process([executable('neony_launch'), *args])
    out, _ = proc.communicate(timeout=timeout_s)
    return proc.returncode, out


def test_launcher_starts_what_exists_and_says_what_is_not_there_yet():
    code, out = run_launcher('--trials', '3', '--timeout', '30')
    assert code == 0, out
    installed = installed_executables()
    started = out.split('started ', 1)[1].split(' (')[0].split(', ')
    for exe, *_ in GRAPH:
        if exe in installed:
            assert exe in started, out
        else:
            assert exe in out.split('not there yet')[1].splitlines()[0], out
    assert 'Traceback' not in out


def test_launcher_refuses_an_unknown_node_with_one_sentence():
    code, out = run_launcher('--nodes', 'affect_node,brain_node')
    assert code == 2
    assert 'unknown node executable(s) brain_node' in out


def test_a_node_that_fails_to_start_fails_the_launch(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('affect:\n  ros__parameters:\n    leak_rate: -5.0\n')
    code, out = run_launcher('--nodes', 'affect_node', '--params-file', str(bad))
    assert code != 0
    assert "parameter 'leak_rate' is -5.0" in out
    assert 'affect_node exited with code 2' in out
