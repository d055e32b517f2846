"""The simulator's live views of the scene (issue 15, docs/view.md): the Foxglove server
(:mod:`lwr_hybrid_control.live_view`, parameter ``foxglove``, read at start-up) and the ROS topics
for RViz (:mod:`lwr_hybrid_control.ros_scene`, parameter ``ros_scene``, live), fed by one wall-time
timer of the node at ``view_rate``: a view update never runs inside a control period's callbacks,
and with both views off there is no timer at all.
"""
from lwr_hybrid_control import scene

_WARN_PERIOD = 1.0          # s, throttle of a failing update's report


class SceneViews:
    """The views of ``node`` (the simulator node: its ``physics``, ``context``, ``_log``)."""

    def __init__(self, node, view_rate):
        rate = float(view_rate)
        if not 1.0 <= rate <= 100.0:
            raise ValueError(f'view_rate must be in [1, 100] updates/s, got {rate:g}')
        self._node, self._period = node, 1.0 / rate
        self.live_view = self.ros_scene = self._timer = self._controller = None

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
            self._timer = self._node.create_timer(self._period, self.publish, clock=self._node._wall)
        elif not on and self._timer is not None:
            self._node.destroy_timer(self._timer)
            self._timer = None

    def publish(self):
        """One update of every view on, from one sample of the scene."""
        try:
            state = scene.state_of(self._node.physics, self._controller)
            if self.live_view is not None:
                self.live_view.publish(state)
            if self.ros_scene is not None:
                self.ros_scene.publish(state)
        except Exception as error:  # noqa: BLE001 - a view never stops the simulator
            self._node._log.error(f'view update failed: {error!r}', key='view update', period=_WARN_PERIOD)

    def close(self):
        if self.live_view is not None:
            self.live_view.close()
            self.live_view = None
        self.set_ros_scene(False)
