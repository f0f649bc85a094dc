"""ROS domains for runs: look at several at once, pick free ones, claim one per run."""

from contextlib import ExitStack
import os
import socket
import time
from typing import Dict, Optional, Sequence

from neony_ros.launch.probe import probe
from neony_ros.launch.spec import busy_sentence, DISCOVERY_S, graph_nodes, RunFailed
from neony_ros.ros.env import apply_ros_defaults, DOMAIN_RANGE, lock_domain


def probe_domains(candidates: Sequence[int], wait_s: float = DISCOVERY_S) -> Dict[int, list]:
    """Look at several domains at once; return the node names visible on each."""
    apply_ros_defaults()
    with ExitStack() as stack:
        # One name per domain: equal names in one process make rcl warn about /rosout.
        probes = {domain: stack.enter_context(probe(f'neony_launch_probe_{domain}', domain))
                  for domain in candidates}
        time.sleep(wait_s)  # discovery has no "done" event: absence can only be waited out
        return {domain: sorted({n for n, _ in p.node.get_node_names_and_namespaces()}
                               - {p.node.get_name()})
                for domain, p in probes.items()}


def _search_order(avoid=()) -> list:
    """Return the host's domains in the order this process tries them, ``avoid`` left out.

    The order starts at a place that depends on the pid, so that launchers started together
    try different ones first.
    """
    start = os.getpid() % len(DOMAIN_RANGE)
    order = (DOMAIN_RANGE[(start + i) % len(DOMAIN_RANGE)] for i in range(len(DOMAIN_RANGE)))
    return [d for d in order if d not in avoid]


def pick_domains(n: int, avoid: int) -> list:
    """``n`` domains with no node visible, starting at a place that depends on the pid.

    Each is also claimed on this host (:func:`lock_domain`) for as long as this process
    lives, so that Ray tasks or another launcher on the host do not take it meanwhile.
    """
    order = _search_order((avoid,))
    chosen = []
    for i in range(0, len(order), n + 2):
        locks = {d: lock for d in order[i:i + n + 2] if (lock := lock_domain(d))}
        seen = probe_domains(list(locks)) if locks else {}
        for d, lock in locks.items():
            if seen[d] or len(chosen) >= n:
                lock.close()
            else:
                chosen.append(d)
                _HELD_DOMAINS.append(lock)
        if len(chosen) >= n:
            return chosen[:n]
    raise RunFailed(f'no {n} free ROS domains found in {DOMAIN_RANGE.start}-'
                    f'{DOMAIN_RANGE.stop - 1}.')
_HELD_DOMAINS: list = []  # the local pool's claims, held until the launcher exits


def lock_domains(n: int, avoid: int) -> list:
    """Claim ``n`` domains on this host (:func:`lock_domain`) without looking at them.

    The local pool's workers look at their domain themselves, each from its start, while the
    other workers import (a look here would be one more second before any run): a domain that
    shows another program's nodes is then left for another (``pool.Watch``).
    """
    chosen = []
    for domain in _search_order((avoid,)):
        if lock := lock_domain(domain):
            chosen.append(domain)
            _HELD_DOMAINS.append(lock)
            if len(chosen) == n:
                return chosen
    raise RunFailed(f'no {n} unclaimed ROS domains in {DOMAIN_RANGE.start}-'
                    f'{DOMAIN_RANGE.stop - 1} on {socket.gethostname()}.')


def claim_domain(avoid=()) -> tuple:
    """Claim a ROS domain for one run on this host: ``(domain, the lock that holds it)``.

    Two runs on one host never share a domain: each holds its domain's lock while it runs,
    and a locked domain must still show no node (another program may use it without locks).
    """
    for domain in _search_order(avoid):
        lock = lock_domain(domain)
        if lock is None:
            continue
        if not probe_domains([domain])[domain]:
            return domain, lock
        lock.close()
    raise RunFailed(f'no free ROS domain on {socket.gethostname()} in {DOMAIN_RANGE.start}-'
                    f'{DOMAIN_RANGE.stop - 1}: every one is claimed or shows nodes.')


def domain_check(domain: int) -> Optional[str]:
    """Return a sentence when the domain already shows nodes of the graph, else None."""
    with probe('neony_launch', domain) as p:
        seen = p.spin_until(lambda: graph_nodes(p.node), DISCOVERY_S, period_s=0.1)
        return busy_sentence(domain, seen) if seen else None
