"""Suite-wide environment: DDS on loopback and a ROS domain of the suite's own."""

import contextlib
import os
import signal
import subprocess
import sys

import pytest

from neony_ros.ros.env import apply_ros_defaults

# Set before any test imports rclpy: rcl reads these when a context is initialised.
# Two suite runs on one machine must never cross-talk: a domain of the run's own unless the
# caller chose one; child processes inherit it.
apply_ros_defaults(own_domain=True)
os.environ.setdefault('MUJOCO_GL', 'egl')
sys.path.insert(0, os.path.dirname(__file__))


#: What a test may leave in the working tree: the caches of the tools that run it.
CACHES = {'.pytest_cache', '.hypothesis', '__pycache__', '.ruff_cache'}
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _tree_entries() -> set:
    """Return the working tree's top-level entries and those of runs/ (where outputs go)."""
    found = {name for name in os.listdir(REPO) if name not in CACHES}
    runs = os.path.join(REPO, 'runs')
    if os.path.isdir(runs):
        found |= {f'runs/{name}' for name in os.listdir(runs)}
    return found


def created_in_tree() -> set:
    """Return the untracked and ignored paths git sees in the working tree, caches aside."""
    try:
        out = subprocess.run(['git', 'status', '--porcelain', '--ignored', '--untracked-files=all',
                              '--', '.', ':(exclude).venv'], cwd=REPO, capture_output=True,
                             text=True, timeout=60)
    except (OSError, subprocess.SubprocessError):
        return set()
    paths = {line[3:] for line in out.stdout.splitlines() if line[:2] in ('??', '!!')}
    return {p for p in paths if not CACHES & set(p.split('/'))}


def pytest_sessionstart(session):
    session.config.neony_created_before = created_in_tree()


@pytest.hookimpl(tryfirst=True)
def pytest_sessionfinish(session, exitstatus):
    """Fail the run if the suite left a file anywhere in the working tree (git's view)."""
    before = getattr(session.config, 'neony_created_before', None)
    left = sorted(created_in_tree() - before) if before is not None else []
    if left:
        reporter = session.config.pluginmanager.get_plugin('terminalreporter')
        if reporter is not None:
            reporter.write_line(f'the suite left {len(left)} file(s) in the working tree: '
                                f'{", ".join(left[:10])}', red=True)
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


@contextlib.contextmanager
def nothing_left_in_the_tree():
    """Raise AssertionError if the block leaves a file or folder in the repository."""
    before = _tree_entries()
    yield
    left = sorted(_tree_entries() - before)
    assert not left, f'the test left {", ".join(left)} in the working tree {REPO}'


@pytest.fixture(autouse=True)
def no_test_writes_into_the_working_tree():
    """Fail the test that leaves a file or folder in the repository (outputs go to tmp_path)."""
    with nothing_left_in_the_tree():
        yield


@pytest.fixture(autouse=True)
def no_child_outlives_its_test():
    """Kill whatever child process a test left running, so it cannot talk into the next test."""
    yield
    from harness import kill_stragglers
    kill_stragglers()


# A call of neony_launch in the test's process (test_bad_input, test_launch_modes).
@pytest.fixture
def launcher(capsys):
    """Call ``neony_launch`` in this process; return (exit code, its last stderr line)."""
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}

    def call(*argv):
        with pytest.raises(SystemExit) as info:
            from neony_ros import launch
            launch.main([str(a) for a in argv])
        err = capsys.readouterr().err.strip().splitlines()
        return info.value.code, err[-1] if err else ''
    yield call
    for sig, handler in saved.items():  # main() installs its own Ctrl-C and SIGTERM handlers
        signal.signal(sig, handler)


# The sample report of the page suites (test_report_html, test_report_browser), written once
# for both: they only read it (the browser suite adds a probe page of its own beside it).
@pytest.fixture(scope='session')
def sample_report(tmp_path_factory):
    from test_report_html import write_sample_report
    out = tmp_path_factory.mktemp('report')
    return out, write_sample_report(out)


# The sample bag of the bag-format suites (test_bag_format, test_bag_recovery): one message of
# every kind the graph publishes, serialised by rclpy (bag_samples.py).
@pytest.fixture(scope='module')
def sample_list():
    from bag_samples import samples
    return samples()


@pytest.fixture(scope='module')
def wire(sample_list):
    from bag_samples import wire_bytes
    return wire_bytes(sample_list)


@pytest.fixture(scope='module')
def stream(sample_list, wire):
    from bag_samples import interleaved
    return interleaved(sample_list, wire)


@pytest.fixture
def bag(tmp_path, sample_list, stream):
    from bag_samples import write_bag
    folder = tmp_path / 'run_bag'
    write_bag(folder, sample_list, stream)
    return folder
