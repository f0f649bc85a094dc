"""Environment defaults every process of the project applies before rclpy starts DDS.

ROS domains on one host are claimed with a lock file per domain (``flock``: released when the
holder exits, however it ends), by the launcher's runs and by every process that asks for a
domain of its own here (the suite, benchmarks, experiments), so none of them ever shares a
domain with another (two graphs on one domain hear each other: one's ``/experiment/done``
would end the other's run).
"""

import fcntl
import os
from pathlib import Path
import tempfile

#: The ROS domains the project's processes use on one host.
DOMAIN_RANGE = range(1, 102)
#: Where the per-domain lock files live (per host, because /tmp is).
DOMAIN_LOCK_DIR = Path(tempfile.gettempdir()) / 'neony_ros-domains'
_OWN_DOMAIN_LOCKS: list = []  # this process's claim, held until it exits


def caller_domain(environ=os.environ) -> int:
    """Return the ROS domain this process was started in (``ROS_DOMAIN_ID``; unset or empty: 0)."""
    return int(environ.get('ROS_DOMAIN_ID', '0') or 0)


def lock_domain(domain: int):
    """Return an open lock file that claims ``domain`` on this host, or None if it is taken."""
    DOMAIN_LOCK_DIR.mkdir(parents=True, exist_ok=True)
    lock = open(DOMAIN_LOCK_DIR / f'domain-{domain}.lock', 'a')
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        lock.close()
        return None
    return lock


def claim_own_domain() -> int:
    """Claim a domain no other process of the project holds on this host, for this process.

    The search starts at a place that depends on the pid (20-99), as before locks existed.
    """
    start = (20 + os.getpid() % 80) - DOMAIN_RANGE.start
    for i in range(len(DOMAIN_RANGE)):
        domain = DOMAIN_RANGE[(start + i) % len(DOMAIN_RANGE)]
        lock = lock_domain(domain)
        if lock is not None:
            _OWN_DOMAIN_LOCKS.append(lock)
            return domain
    raise RuntimeError(f'every ROS domain {DOMAIN_RANGE.start}-{DOMAIN_RANGE.stop - 1} is '
                       f'claimed on this host (lock files in {DOMAIN_LOCK_DIR}); set '
                       'ROS_DOMAIN_ID yourself.')


#: The Fast DDS profile that binds every DDS socket to 127.0.0.1 (neony_ros/dds/loopback.xml).
LOOPBACK_PROFILE = Path(__file__).resolve().parents[1] / 'dds' / 'loopback.xml'
#: The environment variables through which Fast DDS 2 and 3 take a user's XML profile.
PROFILE_VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')


def apply_ros_defaults(environ=os.environ, own_domain: bool = False) -> None:
    """Keep DDS on loopback unless the user chose otherwise; idempotent, before rclpy starts.

    ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` alone limits whom discovery talks to, but Fast
    DDS still binds sockets on every interface (``0.0.0.0`` and the machine's external address).
    So unless the user set a profile of their own (:data:`PROFILE_VARIABLES`) or asked for the
    network (``ROS_AUTOMATIC_DISCOVERY_RANGE`` ``SUBNET``, ``OFF`` or ``SYSTEM_DEFAULT``), the
    project's :data:`LOOPBACK_PROFILE` is used and the range is set to ``SYSTEM_DEFAULT``, which
    leaves the transports to the profile (with ``LOCALHOST`` rmw adds sockets of its own on every
    interface). Otherwise the range defaults to ``LOCALHOST`` as before.

    ``own_domain``: also claim a ROS domain of this process's own (:func:`claim_own_domain`)
    unless ``ROS_DOMAIN_ID`` is set, so a benchmark, experiment or test run never meets
    another's nodes; child processes inherit it through the environment.
    """
    own_profile = any(environ.get(name) for name in PROFILE_VARIABLES)
    scope = environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if not own_profile and scope == 'LOCALHOST':
        environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(LOOPBACK_PROFILE)
        environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SYSTEM_DEFAULT'
    environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if own_domain and 'ROS_DOMAIN_ID' not in environ:
        environ['ROS_DOMAIN_ID'] = str(claim_own_domain())


def dds_scope(environ=os.environ) -> str:
    """Return in a few words where this process's DDS traffic may go, for start-up lines."""
    if environ.get('FASTRTPS_DEFAULT_PROFILES_FILE') == str(LOOPBACK_PROFILE):
        return 'DDS on loopback only'
    profile = next((environ[n] for n in PROFILE_VARIABLES if environ.get(n)), None)
    if profile:
        return f'DDS profile {profile}'
    return f'discovery {environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "SYSTEM_DEFAULT")}'
