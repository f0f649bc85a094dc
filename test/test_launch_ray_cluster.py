"""neony_launch --ray-address on a Ray cluster of two raylets on this machine, on loopback.

What a user with several machines does, on one: a head raylet and a second one joined to it
(ray.cluster_utils.Cluster starts both, as ``ray start --head`` and ``ray start --address``
would), then a small sweep with ``--engine ray --ray-address``. Each raylet offers one CPU
and each run asks for one, so the two runs go to the two raylets.
"""

import json
import os

import psutil
import pytest
from test_launch import run_launcher, SHORT

ray = pytest.importorskip('ray')

LOOPBACK = ('127.0.0.1', '::1', '::ffff:127.0.0.1')


def _listening_off_loopback(pids) -> list:
    found = []
    for conn in psutil.net_connections(kind='inet'):
        if conn.status == psutil.CONN_LISTEN and conn.pid in pids and \
                conn.laddr.ip not in LOOPBACK:
            found.append((conn.pid, conn.laddr))
    return found


def _descendants() -> set:
    return {p.pid for p in psutil.Process().children(recursive=True)}


@pytest.fixture
def cluster():
    from ray.cluster_utils import Cluster
    os.environ.update({'RAY_USAGE_STATS_ENABLED': '0'})
    node = {'num_cpus': 1, 'node_ip_address': '127.0.0.1', 'include_dashboard': False}
    made = Cluster(initialize_head=True, head_node_args=dict(node), enable_token_auth=False)
    try:
        made.add_node(**node)
        made.wait_for_nodes()
        yield made
    finally:
        made.shutdown()


def test_a_sweep_on_a_two_raylet_cluster_runs_on_both_and_stays_on_loopback(cluster, tmp_path):
    # Composed, as `make sensitivity ENGINE=ray` runs (test_launch_ray runs a process per node).
    code, out = run_launcher(*SHORT, '--condition', 'no_elation', '--seeds', '2', '--compose',
                             '--engine', 'ray', '--ray-address', cluster.address,
                             '--out', str(tmp_path), timeout_s=240)
    assert code == 0, out
    nodes = set()
    for k in (0, 1):
        folder = tmp_path / f'robot-no_elation-seed{k}'
        summary = json.loads((folder / 'summary.json').read_text())
        assert summary['finished'] and summary['bag_complete'] and summary['trials'] == 4
        assert (folder / 'run.json').is_file()
        nodes.add(summary['ray_node_id'])
    assert len(nodes) == 2 and None not in nodes, 'both raylets ran a run'
    assert (tmp_path / 'report' / 'index.html').is_file()  # the report read every folder
    assert _listening_off_loopback(_descendants()) == []
