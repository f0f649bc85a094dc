"""The README's quick look is what ``neony_launch --trials 20`` prints (default seed)."""

from pathlib import Path
import re

from test_launch import run_launcher

from harness import REPO


def _readme_sample() -> list:
    text = (Path(REPO) / 'README.md').read_text()
    block = re.search(r'`neony_launch --trials 20` drives 20.*?```\n(.*?)```', text, re.DOTALL)
    assert block, 'the README has no quick-look sample'
    return [line for line in block.group(1).splitlines() if line.strip() != '...']


def test_the_readmes_quick_look_sample_is_what_the_command_prints():
    code, out = run_launcher('--trials', '20', '--timeout', '60')
    assert code == 0, out
    printed = out.splitlines()
    for line in _readme_sample():
        assert line in printed, f'README line not printed: {line!r}\n{out}'


def test_the_quick_look_shows_successes_and_failures():
    assert any('-> success' in line for line in _readme_sample())
    assert any('-> failure' in line for line in _readme_sample())
