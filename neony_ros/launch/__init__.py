"""neony_launch: the paper's experiments as whole node graphs (one job per module, see below).

``cli`` (the command line, :func:`main`) -> ``pool``, ``ray_engine``, ``quicklook`` (the
engines and the ``--trials`` mode) -> ``run`` (:func:`run_one`) -> ``domains`` -> ``probe``
(the launcher's own node), ``processes`` (the node processes), ``spec`` (what a run is).
The names below stay importable from ``neony_ros.launch`` as before the split.
"""

from neony_ros.launch.cli import (  # noqa: F401
    _given,
    build_specs,
    main,
    make_parser,
    PROTOCOL_ONLY,
    ROBOT_ONLY,
    TRIALS_ONLY,
)
from neony_ros.launch.domains import (  # noqa: F401
    claim_domain,
    domain_check,
    pick_domains,
    probe_domains,
)
from neony_ros.launch.pool import Progress, run_all  # noqa: F401
from neony_ros.launch.probe import Probe, probe  # noqa: F401
from neony_ros.launch.processes import (  # noqa: F401
    executable_path,
    EXIT_INTERRUPTED,
    GRACE_S,
    installed_executables,
    INTERRUPT_GRACE_S,
    Launcher,
    node_env,
    STOP_SIGNALS,
)
from neony_ros.launch.quicklook import run_graph, run_trials, wait_for_nodes  # noqa: F401
from neony_ros.launch.ray_engine import (  # noqa: F401
    CANCEL_GRACE_S,
    import_ray,
    RAY_INSTALL,
    RAY_LOCAL_ENV,
    ray_run,
    run_ray,
)
from neony_ros.launch.run import (  # noqa: F401
    recorder_listens,
    RECORDER_SETTLE_S,
    run_one,
    to_record,
)
from neony_ros.launch.spec import (  # noqa: F401
    DISCOVERY_S,
    DomainBusy,
    effective_params,
    ENGINES,
    params_header,
    RunFailed,
    RunSpec,
    TRIAL_NEEDS,
)
from neony_ros.names import (  # noqa: F401
    CONDITIONS,
    EXPERIMENT_TOPICS,
    GRAPH,
    GRAPH_NAMES,
    NODE_OF,
    PROTOCOLS,
    RECORDED_EVENTS,
    SEED_MAX,
)
from neony_ros.rosenv import DOMAIN_RANGE, lock_domain  # noqa: F401
