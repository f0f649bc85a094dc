"""The experiment scripts run end to end through the real nodes with a tiny budget."""

import subprocess
import sys


def run(module, *args):
    result = subprocess.run([sys.executable, '-m', module, *args], capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    return result.stdout


def test_reaching_distances_prints_a_row_per_infant_distance():
    out = run('neony_ros.experiments.reaching_distances', '--presentations', '2')
    rows = [line for line in out.splitlines() if '/2' in line]
    assert [row.split('|')[0].strip() for row in rows] == ['30', '37', '47', '60', '70']


def test_walking_curve_runs_and_saves_its_plot(tmp_path):
    png = tmp_path / 'curve.png'
    out = run('neony_ros.experiments.walking_curve', '--seeds', '1', '--episodes', '20',
              '--young-episodes', '2', '--out', str(png))
    assert 'mature false (2 episodes x 1 seeds): success 0.00' in out
    assert png.stat().st_size > 10_000


def test_walking_curve_refuses_too_few_episodes_with_one_sentence():
    result = subprocess.run([sys.executable, '-m', 'neony_ros.experiments.walking_curve',
                             '--episodes', '4'], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert '--episodes must be at least 20' in result.stderr


def test_walk_then_reach_prints_the_reach_rate_after_successful_walks():
    out = run('neony_ros.experiments.walk_then_reach', '--seeds', '1', '--episodes', '2',
              '--young-episodes', '1')
    assert 'mature, 1 seeds x 2 episodes at 0.4 m:' in out
    assert 'young (mature false), 1 episodes at 0.17 m: 0 successes, 0 falls, episode lengths ' \
        '[12] transitions' in out


def test_practice_curves_show_early_successes_with_the_stepping_cycle_and_none_without():
    out = run('neony_ros.experiments.practice_curves', '--seeds', '1', '--episodes', '20',
              '--setting', '', '--setting', 'stepping_prior=0,learning_rate=0.2')
    defaults, blank = [line for line in out.splitlines() if 'first 20:' in line]
    assert defaults.startswith('defaults: ') and blank.startswith('stepping_prior=0,')
    first = [int(line.split('first 20: [')[1].split(']')[0]) for line in (defaults, blank)]
    assert first[0] >= 2 and first[1] == 0, out


def test_practice_curves_refuse_an_unknown_parameter_with_one_sentence():
    result = subprocess.run([sys.executable, '-m', 'neony_ros.experiments.practice_curves',
                             '--setting', 'stepping=3'], capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 2
    assert "got 'stepping=3'" in result.stderr and 'stepping_prior' in result.stderr
