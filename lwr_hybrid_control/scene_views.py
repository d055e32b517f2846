"""The simulator's live views of the scene (issue 15, docs/view.md): the Foxglove server
(:mod:`lwr_hybrid_control.live_view`, parameter ``foxglove``, read at start-up) and the ROS topics
for RViz (:mod:`lwr_hybrid_control.ros_scene`, parameter ``ros_scene``, live), fed by one wall-time
timer of the node at ``view_rate``: a view update never runs inside a control period's callbacks,
and with both views off there is no timer at all.

An update runs in slices (:meth:`SceneViews._tick`): the view's timer samples the scene (copies:
q, the forces, the poses) and the rest, encoding and sending, follows one part per callback of a
second timer every ``SLICE_PERIOD`` (at most a tenth of the view's period; cancelled in between
updates), so that no callback holds the
simulator's thread for more than ~0.1 ms (benchmarks/bench_view.py: the 1 kHz loop, in one process
with the controller, has ~0.05 ms idle per period; a whole update in one block dropped the next
period). The bytes are those of one whole :meth:`SceneViews.publish`, stamped with the sample.
"""
from lwr_hybrid_control import scene

_WARN_PERIOD = 1.0          # s, throttle of a failing update's report
SLICE_PERIOD = 5e-3         # s between the slices of an update (6-8 of them), at most a tenth of the
                            # view's period: the loop, ~0.05 ms idle per period in one process, makes
                            # up a slice's delay before the next (1 ms apart they added up: drops)


class SceneViews:
    """The views of ``node`` (the simulator node: its ``physics``, ``context``, ``_log``)."""

    def __init__(self, node, view_rate):
        rate = float(view_rate)
        if not 1.0 <= rate <= 100.0:
            raise ValueError(f'view_rate must be in [1, 100] updates/s, got {rate:g}')
        self._node, self._period = node, 1.0 / rate
        self.live_view = self.ros_scene = self._timer = self._controller = None
        self._slicer = self._pending = None

    @property
    def controller(self):
        """The controller core in the node's process (bringup), whose goal force and pose the views
        draw; None: the Foxglove view takes the goal pose from the controller's topic, RViz's has none."""
        return self._controller

    @controller.setter
    def controller(self, core):
        self._controller = core
        if self.live_view is not None:
            self.live_view.controller = core

    def start_foxglove(self, host, port):
        """The Foxglove server; ValueError (a start-up refusal) if it cannot serve."""
        from lwr_hybrid_control.live_view import LiveView
        self.live_view = LiveView(self._node.physics, self._node.context, host=str(host), port=int(port),
                                  controller=self._controller)
        self._timing()
        self._node.get_logger().info(f'live view: open the Foxglove app, "Open connection", {self.live_view.url} '
                                     '(layout: docs/foxglove-layout.json)')

    @staticmethod
    def refuse_ros_scene():
        """Why ros_scene cannot be turned on here (None: it can)."""
        from lwr_hybrid_control.ros_scene import missing_requirement
        return missing_requirement()

    def set_ros_scene(self, enabled):
        """The ROS topics on (their publishers made, the description sent with the next update) or
        off (the publishers destroyed)."""
        from lwr_hybrid_control.ros_scene import RosScene
        if self._pending is not None:           # the update under way finished with the views it sampled
            self._run(None)
        if enabled and self.ros_scene is None:
            if self.refuse_ros_scene():
                raise ValueError(self.refuse_ros_scene())
            self.ros_scene = RosScene(self._node)
            if self.ros_scene.skipped:                  # once per node: the package stays missing
                self._node._log.warning(self.ros_scene.skipped, key='ros_scene tf', period=float('inf'))
            self._node.get_logger().info(f'ros_scene: publishing {", ".join(self.ros_scene.topics)} '
                                         '(RViz: docs/view.md)')
        elif not enabled and self.ros_scene is not None:
            self.ros_scene.close()
            self.ros_scene = None
        self._timing()

    def _timing(self):
        on = self.live_view is not None or self.ros_scene is not None
        if on and self._timer is None:
            self._timer = self._node.create_timer(self._period, self._tick, clock=self._node._wall)
            self._slicer = self._node.create_timer(min(SLICE_PERIOD, self._period / 10), self._slice,
                                                   clock=self._node._wall)
            self._slicer.cancel()
        elif not on and self._timer is not None:
            self._node.destroy_timer(self._timer)
            self._node.destroy_timer(self._slicer)
            self._timer = self._slicer = self._pending = None

    def _update(self):
        """One update of every view on, as a generator of slices: the sample and each view's own
        (the first ``next`` of its stages) before the first yield, then one part per ``next``."""
        state = scene.state_of(self._node.physics, self._controller)
        stages = [view.stages(state) for view in (self.live_view, self.ros_scene) if view is not None]
        for stage in stages:
            next(stage)
        yield
        for stage in stages:
            for _ in stage:
                yield

    def _run(self, slices):
        """Runs ``slices`` (a number, or None: all) of the pending update; True while some remain."""
        try:
            while slices is None or slices > 0:
                next(self._pending)
                slices = None if slices is None else slices - 1
            return True
        except StopIteration:
            pass
        except Exception as error:  # noqa: BLE001 - a view never stops the simulator
            self._node._log.error(f'view update failed: {error!r}', key='view update', period=_WARN_PERIOD)
        self._pending = None
        return False

    def _tick(self):
        """The view's timer: the last update finished if it has not (its 6-8 slices take at most
        0.8 of the period), the scene sampled, the slices started."""
        if self._pending is not None:
            self._run(None)
        self._pending = self._update()
        if self._run(1):
            self._slicer.reset()

    def _slice(self):
        if self._pending is None or not self._run(1):
            self._slicer.cancel()

    def publish(self):
        """One whole update of every view on, from one sample of the scene, now. An update under
        way in slices is dropped (its sample is older; sent now it would follow this one's call
        but precede its bytes), its latched messages due again."""
        if self._pending is not None:
            self._pending.close()
            for view in (self.live_view, self.ros_scene):
                if view is not None:
                    view.resend_latched()
        self._pending = self._update()
        self._run(None)

    def close(self):
        if self._pending is not None:
            self._run(None)
        if self.live_view is not None:
            self.live_view.close()
            self.live_view = None
        self.set_ros_scene(False)
