"""The live view (issue 15): a WebSocket client of Foxglove's protocol subscribes to the simulator's
server and receives the scene's channels, decodable with the schemas the server advertises."""
import json
import struct
import time

import numpy as np
import pytest

pytest.importorskip('foxglove', reason='the live view needs foxglove-sdk (requirements.txt)')
websockets_sync = pytest.importorskip('websockets.sync.client')

from lwr_hybrid_control import scene  # noqa: E402
from lwr_hybrid_control.harness import System  # noqa: E402
from lwr_hybrid_control.live_view import FORWARDED, TCP_POSE_TOPIC  # noqa: E402

SUBPROTOCOLS = ['foxglove.sdk.v1', 'foxglove.websocket.v1']
MESSAGE_DATA = 0x01                     # server -> client binary opcode


def _advertised(ws, topics, timeout=10.0):
    channels, deadline = {}, time.monotonic() + timeout
    while not set(topics) <= {c['topic'] for c in channels.values()} and time.monotonic() < deadline:
        message = ws.recv(timeout=deadline - time.monotonic())
        if isinstance(message, str):
            data = json.loads(message)
            if data['op'] == 'advertise':
                channels.update({c['id']: c for c in data['channels']})
    return channels


def test_a_client_receives_the_scene_live(ros_context):
    from mcap_ros2._dynamic import generate_dynamic
    from lwr_hybrid_control import experiment, spatial
    rpy = spatial.matrix_to_rpy(spatial.quaternion_to_matrix(experiment.ORIENTATION_PRESS))
    system = System(ros_context, sim={'foxglove': True, 'foxglove_port': 0, 'initial_tcp_pose':
                                      list(experiment.START) + [float(v) for v in rpy]},
                    controller={'selection_vector': [0, 0, 1, 0, 0, 0]})
    view = system.sim.live_view
    try:
        assert view is not None and view.url.startswith('ws://127.0.0.1:')
        system.sim.views.controller = system.controller._core
        topics = list(scene.TOPICS) + list(FORWARDED) + [TCP_POSE_TOPIC]
        with websockets_sync.connect(view.url, subprotocols=SUBPROTOCOLS, open_timeout=10) as ws:
            channels = _advertised(ws, topics)
            by_topic = {c['topic']: c for c in channels.values()}
            assert set(topics) <= set(by_topic)
            assert all(by_topic[t]['encoding'] == 'cdr' and by_topic[t]['schemaEncoding'] == 'ros2msg'
                       for t in topics)
            assert by_topic['/tf']['schemaName'] == 'tf2_msgs/msg/TFMessage'
            subscriptions = {k: c['topic'] for k, c in enumerate(channels.values())}
            ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                {'id': k, 'channelId': c['id']} for k, c in enumerate(channels.values())]}))
            system.publish_goal_wrench([0.0, 0.0, 10.0, 0.0, 0.0, 0.0])
            received = {}
            deadline = time.monotonic() + 30.0
            while not set(topics) <= set(received) and time.monotonic() < deadline:
                system.run_until(system.sim_time + 0.05)      # the view's timer runs in between
                while True:
                    try:
                        message = ws.recv(timeout=0.05)
                    except TimeoutError:
                        break
                    if isinstance(message, bytes) and message[0] == MESSAGE_DATA:
                        subscription, _ = struct.unpack_from('<IQ', message, 1)
                        received.setdefault(subscriptions[subscription], []).append(message[13:])
        assert set(topics) <= set(received), f'missing {set(topics) - set(received)}'
        assert view.published >= 1
        decode = {t: generate_dynamic(by_topic[t]['schemaName'], by_topic[t]['schema'])[by_topic[t]['schemaName']]
                  for t in ('/tf', '/tf_static', scene.MARKER_TOPIC, '/robot_description', TCP_POSE_TOPIC)}
        tf = decode['/tf'](received['/tf'][-1])
        assert [t.child_frame_id for t in tf.transforms] == [f'lwr_link_{i}' for i in range(1, 8)]
        static = decode['/tf_static'](received['/tf_static'][0])
        assert [t.child_frame_id for t in static.transforms] == ['lwr_flange', 'lwr_ft_sensor', 'lwr_tcp']
        assert decode['/robot_description'](received['/robot_description'][0]).data.startswith('<?xml')
        markers = {m.id: m for m in decode[scene.MARKER_TOPIC](received[scene.MARKER_TOPIC][-1]).markers}
        goal = markers[scene.GOAL_FORCE]                 # the controller in this process: its goal force
        assert goal.action == scene.ADD
        start, end = (np.array([p.x, p.y, p.z]) for p in goal.points)
        assert np.allclose((end - start) / scene.FORCE_SCALE, [0.0, 0.0, 10.0], atol=1e-9)
        pose = decode[TCP_POSE_TOPIC](received[TCP_POSE_TOPIC][-1]).pose.position
        assert abs(pose.z - 0.7) < 0.05                  # the arm holds S (no plate: the tool sinks slowly)
    finally:
        system.close()
    assert system.sim.live_view is None                  # closed with the node


def test_the_live_view_refuses_a_port_in_use(ros_context):
    import socket
    from lwr_sim.sim_node import SimNode
    from rclpy.parameter import Parameter
    with socket.socket() as taken:
        taken.bind(('127.0.0.1', 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(ValueError, match=f'cannot serve on 127.0.0.1:{port}'):
            SimNode(context=ros_context, parameter_overrides=[
                Parameter('foxglove', value=True), Parameter('foxglove_port', value=port)])
