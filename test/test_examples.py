"""The worked example runs as the README shows it: a run from Python, its bag, one figure."""

from pathlib import Path
import subprocess
import sys

from harness import REPO


def test_the_python_example_runs_an_experiment_reads_its_bag_and_draws_a_figure(tmp_path):
    script = Path(REPO) / 'examples' / 'run_and_plot.py'
    out = subprocess.run([sys.executable, str(script), '--out', str(tmp_path), '--epochs', '2'],
                         capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    assert (tmp_path / 'robot-elation-seed0' / 'bag' / 'metadata.yaml').is_file()
    assert '10 trials; choices per epoch (reach, walk, none):' in out.stdout
    figure = tmp_path / 'choices.png'
    assert figure.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert 'Traceback' not in out.stderr
