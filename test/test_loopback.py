"""DDS stays on this machine: every socket of the project's processes is bound to 127.0.0.1."""

import ipaddress
import time

import psutil
import rclpy

from harness import executable, start_process
from neony_ros.ros.env import apply_ros_defaults, dds_scope, LOOPBACK_PROFILE


def inet_addresses(pid: int) -> set:
    """Return the local (address, port) of every IPv4/IPv6 socket of process ``pid``."""
    try:
        return {(c.laddr.ip, c.laddr.port)
                for c in psutil.Process(pid).net_connections(kind='inet') if c.laddr}
    except psutil.NoSuchProcess:
        return set()


def off_loopback(addresses) -> set:
    return {a for a in addresses if not ipaddress.ip_address(a[0]).is_loopback}


def test_the_default_environment_selects_the_loopback_profile():
    env = {}
    apply_ros_defaults(env)
    assert env['FASTRTPS_DEFAULT_PROFILES_FILE'] == str(LOOPBACK_PROFILE)
    # LOCALHOST would make rmw add sockets on every interface beside the profile's
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SYSTEM_DEFAULT'
    again = dict(env)
    apply_ros_defaults(again)
    assert again == env, 'applying the defaults twice (launcher, then node) changes nothing'
    assert dds_scope(env) == 'DDS on loopback only'
    localhost = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    apply_ros_defaults(localhost)
    assert localhost == env, 'the Makefile and CI set LOCALHOST: it means loopback for real'


def test_a_users_own_profile_or_network_choice_is_left_alone():
    own = {'FASTRTPS_DEFAULT_PROFILES_FILE': '/etc/my_profile.xml'}
    apply_ros_defaults(own)
    assert own == {'FASTRTPS_DEFAULT_PROFILES_FILE': '/etc/my_profile.xml',
                   'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    assert dds_scope(own) == 'DDS profile /etc/my_profile.xml'
    subnet = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}
    apply_ros_defaults(subnet)
    assert subnet == {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}


def test_an_in_process_node_binds_only_loopback_sockets():
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node('loopback_probe', context=context)
        mine = inet_addresses(psutil.Process().pid)
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
    assert mine, 'the participant opened no socket at all: the check would prove nothing'
    assert not off_loopback(mine)


def test_no_socket_of_a_launched_graph_is_bound_beyond_loopback(tmp_path):
    proc = start_process([executable('neony_launch'), '--trials', '3', '--timeout', '60',
                          '--out', str(tmp_path)])
    seen = {}  # pid -> every address it bound while the run lasted
    deadline = time.monotonic() + 120
    try:
        while proc.poll() is None and time.monotonic() < deadline:
            for child in psutil.Process(proc.pid).children(recursive=True):
                seen.setdefault(child.pid, set()).update(inet_addresses(child.pid))
            time.sleep(0.2)  # sampling while the run lasts, not waiting for an event
        out, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, out
    assert 'DDS on loopback only' in out
    with_sockets = {pid for pid, addresses in seen.items() if addresses}
    assert len(with_sockets) >= 5, f'only {len(with_sockets)} node processes seen with sockets'
    beyond = {pid: off_loopback(addresses) for pid, addresses in seen.items()
              if off_loopback(addresses)}
    assert not beyond, f'sockets bound beyond loopback: {beyond}'
