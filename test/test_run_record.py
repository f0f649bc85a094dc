"""Each run leaves its record beside its bag (run.json); the report reads it, not the bag.

The record is written once, at the end of the run, from the bag itself; it holds the trials
the report reads and the bag's fingerprint. The same runs give the same figures' data, tables
and claims read either way.
"""

import csv
import json
import os

import pytest
from test_launch import run_launcher, SHORT

from neony_ros.analysis import runs as run_files
from neony_ros.analysis.report import write_figures
from neony_ros.analysis.runs import read_bag_data, read_run, RUN_RECORD


@pytest.fixture(scope='module')
def run_folders(tmp_path_factory):
    out = tmp_path_factory.mktemp('records')
    code, text = run_launcher(*SHORT, '--condition', 'elation', '--condition', 'no_elation',
                              '--compose', '--no-report', '--out', str(out))
    assert code == 0, text
    return sorted(p for p in out.iterdir() if p.is_dir())


def _as_read_from_bag(folder):
    """Return the run as the report read it before records: its bag, opened."""
    run = read_run(folder)
    data, facts = read_bag_data(folder / 'bag', run.data.name, run.data.seed)
    run.data, run.complete, run.notice = data, facts['bag_complete'], facts.get('bag_notice', '')
    return run


def test_every_run_leaves_a_record_that_the_report_reads_instead_of_its_bag(run_folders):
    for folder in run_folders:
        record = json.loads((folder / RUN_RECORD).read_text())
        assert record['format'] == run_files.RUN_RECORD_FORMAT
        run = read_run(folder)
        assert run.from_bag is False
        assert run.data.to_record() == _as_read_from_bag(folder).data.to_record()
        assert run.complete and len(record['data']['choices']) == run.data.n_trials == 4


def test_the_report_from_records_is_the_report_from_bags(run_folders, tmp_path):
    from_records = [read_run(f) for f in run_folders]
    from_bags = [_as_read_from_bag(f) for f in run_folders]
    write_figures(from_records, tmp_path / 'records')
    write_figures(from_bags, tmp_path / 'bags')
    for name in ('summary.csv', 'parameters.csv'):
        with open(tmp_path / 'records' / name) as a, open(tmp_path / 'bags' / name) as b:
            assert list(csv.reader(a)) == list(csv.reader(b)), name
    claims = [json.loads((tmp_path / side / 'summary.json').read_text())
              for side in ('records', 'bags')]
    assert claims[0] == claims[1]


def test_a_bag_changed_after_its_record_is_read_from_the_bag(run_folders):
    folder = run_folders[0]
    mcap = next((folder / 'bag').glob('*.mcap'))
    stat = mcap.stat()
    try:
        os.utime(mcap, ns=(stat.st_atime_ns, stat.st_mtime_ns + 10**9))
        run = read_run(folder)
        assert run.from_bag is True
        assert run.data.to_record() == _as_read_from_bag(folder).data.to_record()
    finally:
        os.utime(mcap, ns=(stat.st_atime_ns, stat.st_mtime_ns))
    assert read_run(folder).from_bag is False
