"""affect_node (node name ``affect``): frustration, elation and sense of control.

Consumes ``/decision/outcome`` ([trial, outcome, run, state]: the state tells the elation
detector which object the outcome was about) and, once per outcome, publishes
``/affect/frustration``, ``/affect/elation``, ``/affect/sense_of_control`` and the bundled
``/affect/state`` ([trial, frustration, elation, sense_of_control, run]) that echoes the
(run, trial) of the outcome it integrated, so the decision node can wait for the update caused
by its previous trial. An outcome with the (run, trial) just integrated is a copy the decision
node sent again because it had not seen the echo: it is not integrated twice, the state is
published again. Parameter ``elation_mode`` may be changed at run time; the change is
published at once (same trial index).

A restarted affect node starts afresh: frustration 0, no elation spell, index (0, 0); it
integrates the decision node's last outcome (sent again until echoed) and goes on from there.
"""

from std_msgs.msg import Bool, Float64

from neony_ros import names
from neony_ros.model.affect import Affect, AffectConfig
from neony_ros.names import Outcome
from neony_ros.ros import topics as ifc
from neony_ros.ros.counting import CountedNode
from neony_ros.ros.messages import labelled_array
from neony_ros.ros.parameters import declare_config
from neony_ros.ros.process import end_process, run_node


class AffectNode(CountedNode):
    """Holds the :class:`Affect` model and translates outcomes into affect topics."""

    def __init__(self, **node_kwargs):
        super().__init__('affect', **node_kwargs)
        self.affect = Affect(declare_config(self, AffectConfig, self._reconfigure))
        self.run = 0
        self.trial = 0
        self._pub = {t.name: ifc.advertise(self, t)
                     for t in (ifc.FRUSTRATION, ifc.ELATION, ifc.SENSE_OF_CONTROL,
                               ifc.AFFECT_STATE)}
        ifc.subscribe(self, ifc.OUTCOME, self._on_outcome)
        self._publish()
        self.get_logger().info(f'ready: elation_mode={self.affect.config.elation_mode}')

    def _reconfigure(self, config: AffectConfig) -> None:
        self.affect.reconfigure(config)
        self._publish()

    def _on_outcome(self, msg) -> None:
        if len(msg.data) != len(names.OUTCOME_FIELDS):
            self.get_logger().error(
                f'ignored a {ifc.OUTCOME.name} message with {len(msg.data)} values; expected '
                f'[{", ".join(names.OUTCOME_FIELDS)}].')
            return
        trial, code, run, state = (int(v) for v in msg.data)
        try:
            outcome = Outcome(code)
        except ValueError:
            self.get_logger().error(
                f'ignored outcome {code} for trial {trial}; allowed: -1 failure, 0 none, '
                f'1 success.')
            return
        if (run, trial) != (self.run, self.trial):
            self.affect.update(outcome, state)
            self.run, self.trial = run, trial
        self._publish()

    def _publish(self) -> None:
        f, elated = self.affect.frustration, self.affect.elated
        soc = self.affect.sense_of_control
        self._pub[ifc.FRUSTRATION.name].publish(Float64(data=f))
        self._pub[ifc.ELATION.name].publish(Bool(data=elated))
        self._pub[ifc.SENSE_OF_CONTROL.name].publish(Float64(data=soc))
        self._pub[ifc.AFFECT_STATE.name].publish(labelled_array(
            [self.trial, f, float(elated), soc, self.run], [','.join(names.AFFECT_STATE_FIELDS)]))


def main(args=None):
    """Console script ``affect_node``."""
    end_process(run_node(AffectNode, args))


if __name__ == '__main__':
    main()
