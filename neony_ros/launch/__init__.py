"""neony_launch: the paper's experiments as whole node graphs (one job per module, see below).

``cli`` (the command line, :func:`main`) -> ``pool``, ``ray_engine``, ``quicklook`` (the
engines and the ``--trials`` mode) -> ``run`` (:func:`run_one`) -> ``domains`` -> ``probe``
(the launcher's own node), ``processes`` (the node processes), ``spec`` (what a run is);
``container`` is ``neony_container``. The public surface is :data:`__all__`: what a Python
user needs to run one run or a run set (a worked example: docs/launch.md).
"""

from neony_ros.launch.cli import build_specs, main, make_parser
from neony_ros.launch.domains import claim_domain, pick_domains
from neony_ros.launch.processes import executable_path, installed_executables, Launcher
from neony_ros.launch.ray_engine import RAY_LOCAL_ENV
from neony_ros.launch.run import run_one
from neony_ros.launch.spec import DomainBusy, effective_params, params_header, RunFailed, RunSpec
from neony_ros.ros.env import DOMAIN_RANGE

__all__ = ['build_specs', 'claim_domain', 'DOMAIN_RANGE', 'DomainBusy', 'effective_params',
           'executable_path', 'installed_executables', 'Launcher', 'main', 'make_parser',
           'params_header', 'pick_domains', 'RAY_LOCAL_ENV', 'run_one', 'RunFailed', 'RunSpec']
