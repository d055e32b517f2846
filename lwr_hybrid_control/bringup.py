"""Executable ``bringup``: simulator, controller and trajectory in one process, in real time.

Parameters come from config/*.yaml (the nodes' defaults); ``--no-trajectory`` leaves the goal
pose to you (``lwr_cli goal-pose`` or ``ros2 topic pub goal_pose ...``); ``--lockstep`` runs the
simulator as fast as the controller answers instead of at the wall clock; ``--viewer`` opens
MuJoCo's passive viewer on the simulator's scene where a display exists (without one it says
so and runs without it); ``--foxglove`` serves the 3D scene and the plotted topics live over
Foxglove's WebSocket protocol (``ws://127.0.0.1:8765``, ``--foxglove-port``/``--foxglove-host``;
docs/view.md), with the goal force and pose from the controller in this process. Stop it with
Ctrl-C.
"""
import argparse
import os
import subprocess
import sys
import time

from rclpy.exceptions import ParameterException
from rclpy.parameter import Parameter

from lwr_hybrid_control import spinning
from lwr_hybrid_control.controller_node import ControllerNode
from lwr_hybrid_control.trajectory_node import TrajectoryNode
from lwr_sim.sim_node import SimNode

VIEWER_PERIOD = 1.0 / 60.0   # s wall time between viewer updates
# initial view: the arm and the plate region from the front left (as lwr_sim.render)
_VIEW = {'lookat': (-0.18, 0.0, 0.4), 'distance': 1.6, 'azimuth': 120.0, 'elevation': -20.0}


def display_available(environ=None):
    """Why a window cannot open here (a message), or None if a display exists.

    GLFW is tried in a subprocess first: MuJoCo's viewer ends the whole process when GLFW
    cannot initialise (e.g. DISPLAY names a display that is not there)."""
    environ = dict(os.environ if environ is None else environ)
    if sys.platform.startswith('linux') and not (environ.get('DISPLAY')
                                                 or environ.get('WAYLAND_DISPLAY')):
        return 'no display (DISPLAY and WAYLAND_DISPLAY are unset)'
    probe = ('import sys, warnings, glfw; warnings.simplefilter("ignore"); '
             'sys.exit(0 if glfw.init() else 3)')
    try:
        result = subprocess.run([sys.executable, '-c', probe], env=environ, capture_output=True,
                                timeout=30, check=False)
    except (OSError, subprocess.TimeoutExpired) as error:
        return f'cannot probe the display ({error})'
    if result.returncode != 0:
        name = environ.get('WAYLAND_DISPLAY') or environ.get('DISPLAY') or 'the display'
        return f'GLFW cannot open a window on {name!r}'
    return None


def open_viewer(physics, log=print, environ=None):
    """MuJoCo's passive viewer on ``physics`` (an LwrPhysics), or None with a message saying why
    not. Never raises: the bring-up runs on without a viewer."""
    reason = display_available(environ)
    if reason is None:
        try:
            import mujoco.viewer
            viewer = mujoco.viewer.launch_passive(physics.model, physics.data,
                                                  show_left_ui=False, show_right_ui=False)
            for key, value in _VIEW.items():
                if key == 'lookat':
                    viewer.cam.lookat[:] = value
                else:
                    setattr(viewer.cam, key, value)
            return viewer
        except Exception as error:  # noqa: BLE001 - GLFW, OpenGL, missing display server, ...
            reason = f'the viewer could not open: {type(error).__name__}: {error}'
    log(f'--viewer: {reason}; running without the viewer')
    return None


def _spin_with_viewer(executor, viewer, running):
    """Spin the nodes and copy the simulator's state into the viewer at ~60 Hz. The physics is
    stepped only inside the executor's callbacks (this thread), so syncing between spin_once
    calls never races a step. A closed viewer window leaves the nodes running."""
    next_sync = 0.0
    while running():
        executor.spin_once(timeout_sec=0.005)
        now = time.monotonic()
        if viewer is not None and now >= next_sync:
            next_sync = now + VIEWER_PERIOD
            if viewer.is_running():
                viewer.sync()
            else:
                print('viewer closed; the nodes keep running (Ctrl-C to stop)', flush=True)
                viewer.close()
                viewer = None
    return viewer


def main(argv=None):
    """Entry point ``ros2 run lwr_hybrid_control bringup``; returns the exit code (0 after Ctrl-C
    / SIGTERM, 1 when a parameter is refused at start-up)."""
    parser = argparse.ArgumentParser(prog='bringup', description=__doc__.split('\n')[0])
    parser.add_argument('--no-trajectory', action='store_true', help='do not play the Table I path')
    parser.add_argument('--lockstep', action='store_true', help='simulator in lock-step instead of real time')
    parser.add_argument('--viewer', action='store_true',
                        help="open MuJoCo's passive viewer on the scene (needs a display)")
    parser.add_argument('--foxglove', action='store_true',
                        help="serve the 3D scene live over Foxglove's WebSocket protocol (docs/view.md)")
    parser.add_argument('--foxglove-port', type=int, default=None,
                        help='its TCP port (default: config/sim.yaml, 8765; 0 = any free one)')
    parser.add_argument('--foxglove-host', default=None,
                        help='its address (default: config/sim.yaml, 127.0.0.1: this machine only)')
    args, ros_args = parser.parse_known_args(argv if argv is not None else sys.argv[1:])
    viewers = []

    def make_nodes():
        sim_time = [Parameter('use_sim_time', value=True)]
        sim_values = {'lockstep': args.lockstep}
        if args.foxglove:
            sim_values['foxglove'] = True
            if args.foxglove_port is not None:
                sim_values['foxglove_port'] = args.foxglove_port
            if args.foxglove_host is not None:
                sim_values['foxglove_host'] = args.foxglove_host
        nodes = [SimNode(parameter_overrides=[Parameter(k, value=v) for k, v in sim_values.items()]),
                 ControllerNode(parameter_overrides=sim_time)]
        nodes[0].views.controller = nodes[1]._core     # same process: the views draw the core's goal
        if not args.no_trajectory:
            nodes.append(TrajectoryNode(parameter_overrides=sim_time))
        logger = nodes[0].get_logger()
        if args.viewer:
            viewers.append(open_viewer(nodes[0].physics, log=logger.warning))
        logger.info('bring-up running: ' + ', '.join(node.get_name() for node in nodes)
                    + (' (with viewer)' if viewers and viewers[0] is not None else ''))
        return nodes

    def loop(executor, running):
        if not args.viewer:
            return spinning.spin_until(executor, running)
        viewers[0] = _spin_with_viewer(executor, viewers[0], running)

    try:
        return spinning.run(make_nodes, args=['bringup'] + ros_args, loop=loop, name='bringup',
                            startup_errors=(ValueError, KeyError, FileNotFoundError, ParameterException))
    finally:
        if viewers and viewers[0] is not None:
            viewers[0].close()


if __name__ == '__main__':
    sys.exit(main())
