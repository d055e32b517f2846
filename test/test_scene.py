"""The 3D scene (issue 15): the URDF's TF tree, the markers, the TFMessage bytes, and a recording read
back with independent readers (mcap + mcap_ros2's schema-driven decoder, and rclpy's typesupport)."""
import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pytest

from lwr_hybrid_control import resources, scene, scene_messages
from lwr_sim.physics import LwrPhysics

# Length scale of the arm's chain (base to TCP, m): FK of two implementations agree to a few machine
# epsilons times this per joint (7 rotations composed).
EPS_CHAIN = 50 * np.finfo(float).eps * 1.2


def _tree():
    return scene.KinematicTree.from_urdf_file()


def test_tf_message_bytes_are_the_reference_example():
    """The example TFMessage of Foxglove's CDR library tests (one transform base_link -> radar,
    stamp 1490149580.117017840, translation x 3.835): byte for byte."""
    reference = bytes.fromhex(
        '0001000001000000cce0d158f08cf9060a000000626173655f6c696e6b00000006000000726164617200'
        '0000ae47e17a14ae0e40' + '00' * 40 + '000000000000f03f')
    data = scene_messages.tf_message_cdr(1490149580 * 10**9 + 117017840,
                                [('base_link', 'radar', (3.835, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))])
    assert data == reference


def test_tf_message_decodes_with_the_standard_schema():
    """Several transforms with strings of every length mod 4 (the CDR padding) read back through
    mcap_ros2's decoder of the standard definition."""
    from mcap_ros2._dynamic import generate_dynamic
    from lwr_hybrid_control.recording import ros2msg_schema
    decode = generate_dynamic('tf2_msgs/msg/TFMessage', ros2msg_schema('tf2_msgs/msg/TFMessage'))
    transforms = [(f'p{"a" * k}', f'c{"b" * (3 - k)}', (k, -k, 0.5 * k), (0.0, 0.6, 0.0, 0.8)) for k in range(4)]
    message = decode['tf2_msgs/msg/TFMessage'](scene_messages.tf_message_cdr(5_000_000_123, transforms))
    assert len(message.transforms) == 4
    for decoded, (parent, child, p, quat) in zip(message.transforms, transforms):
        assert (decoded.header.frame_id, decoded.child_frame_id) == (parent, child)
        assert (decoded.header.stamp.sec, decoded.header.stamp.nanosec) == (5, 123)
        t, r = decoded.transform.translation, decoded.transform.rotation
        assert [t.x, t.y, t.z, r.x, r.y, r.z, r.w] == [*map(float, p), *quat]


def test_tree_matches_the_simulators_link_poses():
    """The URDF chain at q gives every body's pose as MuJoCo computes it from the same file."""
    import mujoco
    tree = _tree()
    physics = LwrPhysics()
    model, data = physics.model, physics._scratch
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(physics.joint_lower_limits, physics.joint_upper_limits)
        data.qpos[physics._q_adr] = q
        mujoco.mj_kinematics(model, data)
        poses = tree.frame_poses(q)
        assert set(poses) == set(tree.frames)
        for frame, (p, R) in poses.items():
            body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, frame)
            assert body >= 0, frame
            assert np.abs(p - data.xpos[body]).max() < EPS_CHAIN * 7, frame
            assert np.abs(R - data.xmat[body].reshape(3, 3)).max() < 50 * np.finfo(float).eps * 7, frame


def test_tree_is_the_urdfs_chain():
    tree = _tree()
    assert tree.root == 'lwr_base_link'
    assert [j.name for j in tree.movable] == [f'lwr_joint_{i}' for i in range(1, 8)]
    assert [t[:2] for t in tree.static_transforms()] == [
        ('lwr_link_7', 'lwr_flange'), ('lwr_flange', 'lwr_ft_sensor'), ('lwr_ft_sensor', 'lwr_tcp')]
    with pytest.raises(ValueError, match='q'):
        tree.transforms([0.0] * 6)


def _state(**changes):
    values = dict(time_ns=0, q=np.zeros(7), plate_enabled=True, plate_pose=np.array([-0.3, 0.1, 0.6, 0.0, 0.0, 0.0]),
                  plate_size=np.array([0.4, 0.5, 0.02]), measured_force=np.array([0.0, 0.0, 10.0]),
                  goal_force=np.array([0.0, 0.0, 10.0]),
                  goal_pose=(np.array([-0.4, 0.0, 0.7]), np.array([0.0, 0.0, 0.0, 1.0])))
    values.update(changes)
    return scene.SceneState(**values)


def _rclpy_marker_array(specs, time_ns):
    """The same MarkerArray through the message package (rclpy's typesupport serializes it)."""
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import Point
    from std_msgs.msg import ColorRGBA
    from visualization_msgs.msg import Marker, MarkerArray

    def colour(rgba):
        return ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])
    array = MarkerArray()
    for spec in specs:
        marker = Marker(ns=scene.MARKER_NAMESPACE, id=spec.id, type=spec.type, action=spec.action)
        marker.header.stamp = Time(sec=time_ns // 10**9, nanosec=time_ns % 10**9)
        marker.header.frame_id = scene.BASE_FRAME
        p, o = marker.pose.position, marker.pose.orientation
        p.x, p.y, p.z = spec.position
        o.x, o.y, o.z, o.w = spec.quaternion
        marker.scale.x, marker.scale.y, marker.scale.z = spec.scale
        marker.color = colour(spec.colour)
        marker.points = [Point(x=a, y=b, z=c) for a, b, c in spec.points]
        marker.colors = [colour(c) for c in spec.colours]
        array.markers.append(marker)
    return array


def test_marker_and_string_bytes_read_back_with_rclpy():
    """rclpy's typesupport reads the struct-written CDR as the message built with the package's
    classes (float32 colours: values exact in float32, so no rounding enters). Byte equality with
    rclpy's own serialization is not asked: Fast-CDR leaves its padding bytes uninitialised."""
    from rclpy.serialization import deserialize_message, serialize_message
    from std_msgs.msg import String
    from visualization_msgs.msg import MarkerArray
    tree = _tree()
    rng = np.random.default_rng(1)
    for state in (_state(), _state(plate_enabled=False, goal_pose=None, goal_force=None),
                  _state(q=rng.uniform(-1, 1, 7), measured_force=np.array([1.5, -2.25, 7.0]))):
        specs = scene.markers(state, tree)
        for spec in specs:                   # colours as float32 holds them
            spec.colour = tuple(float(np.float32(c)) for c in spec.colour)
            spec.colours = tuple(tuple(float(np.float32(c)) for c in rgba) for rgba in spec.colours)
        time_ns = 12 * 10**9 + 345
        data = scene_messages.marker_array_cdr(specs, time_ns)
        expected = _rclpy_marker_array(specs, time_ns)
        assert deserialize_message(data, MarkerArray) == expected
        assert len(data) == len(serialize_message(expected))
    for text in ('', 'a', 'abcd', Path(resources.urdf_path()).read_text()):
        assert scene_messages.string_cdr(text) == bytes(serialize_message(String(data=text)))


def test_markers_say_where_the_plate_and_the_forces_are():
    tree = _tree()
    specs = {m.id: m for m in scene.markers(_state(), tree)}
    assert set(specs) == {scene.PLATE, scene.MEASURED_FORCE, scene.GOAL_FORCE, scene.GOAL_AXES, scene.GOAL_POSITION}
    plate = specs[scene.PLATE]
    assert plate.type == scene.CUBE and plate.action == scene.ADD
    assert plate.position == pytest.approx((-0.3, 0.1, 0.59), abs=1e-15)    # face at z 0.6, 2 cm thick
    assert plate.scale == (0.4, 0.5, 0.02)
    tcp = tree.frame_poses(np.zeros(7))['lwr_tcp'][0]
    arrow = specs[scene.MEASURED_FORCE]
    assert np.allclose(arrow.points[0], tcp, atol=0) and np.allclose(
        np.subtract(arrow.points[1], arrow.points[0]), [0.0, 0.0, 10.0 * scene.FORCE_SCALE], atol=1e-15)
    # no plate, no force, no controller: the markers are deleted, not left standing
    gone = {m.id: m.action for m in scene.markers(_state(plate_enabled=False, measured_force=np.zeros(3),
                                                         goal_force=None, goal_pose=None), tree)}
    assert gone == dict.fromkeys(specs, scene.DELETE)


def test_markers_draw_the_hole_fixture_and_the_peg_where_the_simulator_has_them():
    """With the insertion scene (docs/insertion.md) the markers carry one box per fixture box and the
    peg, at MuJoCo's geom poses: the floor's top face lies hole_depth below the entry on the hole
    axis, the peg's tip face is the TCP (to rounding of 1 m poses); with the fixture disabled its
    boxes are deleted, the peg stays; with the ball tip and no hole there is nothing to draw."""
    from lwr_hybrid_control import spatial
    from lwr_sim.physics import SimConfig
    hole = (-0.55, 0.05, 0.3, 0.2, 0.0, 0.3)
    pose = (-0.55, 0.05, 0.33, np.pi, 0.0, np.pi / 2)
    physics = LwrPhysics(SimConfig(tool='peg', hole_enabled=True, hole_pose=hole, initial_tcp_pose=pose))
    tree = _tree()
    boxes = [m for m in scene.markers(scene.state_of(physics), tree) if m.id >= scene.BOX_ID]
    assert len(boxes) == 14 and all(m.type == scene.CUBE and m.action == scene.ADD for m in boxes)
    for marker, geom in zip(boxes, physics._scene_box_geoms):
        assert np.allclose(marker.position, physics.data.geom_xpos[geom], rtol=0, atol=1e-15)
        R = spatial.quaternion_to_matrix(marker.quaternion)
        assert np.allclose(R, physics.data.geom_xmat[geom].reshape(3, 3), rtol=0, atol=1e-12)
        assert np.allclose(marker.scale, 2.0 * physics.model.geom_size[geom], rtol=0, atol=0)
    entry, R_hole = spatial.pose_from_xyzrpy(hole, 'hole_pose')
    floor = boxes[[physics.model.geom(g).name for g in physics._scene_box_geoms].index('hole_floor')]
    top = np.asarray(floor.position) + spatial.quaternion_to_matrix(floor.quaternion)[:, 2] * floor.scale[2] / 2
    assert np.allclose(top, entry - R_hole[:, 2] * physics.config.hole_depth, rtol=0, atol=1e-12)
    peg = boxes[-1]                                   # the peg's box: its +z face is the tip face
    tip = np.asarray(peg.position) + spatial.quaternion_to_matrix(peg.quaternion)[:, 2] * peg.scale[2] / 2
    assert np.allclose(tip, physics.tcp_pose()[0], rtol=0, atol=1e-12)
    physics.set_hole(False)
    actions = [m.action for m in scene.markers(scene.state_of(physics), tree) if m.id >= scene.BOX_ID]
    assert actions == [scene.DELETE] * 13 + [scene.ADD]
    ball = LwrPhysics(SimConfig())
    assert [m.action for m in scene.markers(scene.state_of(ball), tree)
            if m.id >= scene.BOX_ID] == [scene.DELETE] * 13


@pytest.fixture(scope='module')
def force_recording(tmp_path_factory):
    """A short force-z run through the experiment runner: the approach, contact at ~2.1 s, a push,
    the plate taken away at 3.8 s."""
    import os
    import rclpy
    from lwr_hybrid_control import experiment as runner
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    experiment = dataclasses.replace(runner.EXPERIMENTS['force-z'], duration=4.0, start_delay=3.4,
                                     t_push=3.4, t_release=3.6, t_contact_loss=3.8)
    out = tmp_path_factory.mktemp('scene')
    with warnings.catch_warnings():      # the force metrics of windows this short are empty (NaN)
        warnings.simplefilter('ignore', RuntimeWarning)
        try:
            runner.run(experiment, context, output_dir=out, progress=False)
        finally:
            rclpy.shutdown(context=context)
    return experiment, out / experiment.name / 'recording.mcap'


def _read(path):
    """{topic: [(log_time, decoded, raw bytes)]} and the schemas, read with mcap + mcap_ros2."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    with open(path, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        schemas = {channel.topic: summary.schemas[channel.schema_id] for channel in summary.channels.values()}
        topics = {}
        for _, channel, message, decoded in reader.iter_decoded_messages():
            topics.setdefault(channel.topic, []).append((message.log_time, decoded, message.data))
    return topics, schemas


def _installed_text(type_name):
    package, _, name = type_name.split('/')
    for root in [Path(p) for p in __import__('sys').path] + [Path(__import__('sys').prefix)]:
        candidate = root / 'share' / package / 'msg' / f'{name}.msg'
        if candidate.is_file():
            return candidate.read_text()
    return None


def test_recording_schemas_are_the_standard_ros2_ones(force_recording):
    topics, schemas = _read(force_recording[1])
    assert {name: schemas[name].name for name in scene.TOPICS} == scene.TOPICS
    for topic, type_name in scene.TOPICS.items():
        schema = schemas[topic]
        assert schema.encoding == 'ros2msg'
        blocks = schema.data.decode().split('=' * 80 + '\n')
        first = blocks[0]
        if type_name == 'tf2_msgs/msg/TFMessage':        # ros2/geometry2's definition, one line
            assert first == 'geometry_msgs/TransformStamped[] transforms\n'
        else:
            assert first.rstrip('\n') == _installed_text(type_name).rstrip('\n')
        for block in blocks[1:]:                          # every nested definition as installed
            header, _, text = block.partition('\n')
            package, name = header.removeprefix('MSG: ').split('/')
            assert text.rstrip() == _installed_text(f'{package}/msg/{name}').rstrip(), header
    # the existing channels are still there, as before
    assert {'/joint_states', '/lwr_sim/tcp_pose', '/ft_sensor/wrench', '/controller/filtered_pose'} <= set(topics)


def test_recording_markers_decode_alike_with_rclpy(force_recording):
    from rclpy.serialization import deserialize_message
    from visualization_msgs.msg import MarkerArray
    from std_msgs.msg import String
    topics, _ = _read(force_recording[1])
    for _, decoded, raw in topics[scene.MARKER_TOPIC][::37]:
        typed = deserialize_message(raw, MarkerArray)
        assert [(m.id, m.type, m.action, m.pose.position.z, [p.z for p in m.points]) for m in typed.markers] == \
            [(m.id, m.type, m.action, m.pose.position.z, [p.z for p in m.points]) for m in decoded.markers]
    (_, description, raw), = topics['/robot_description']
    assert description.data == Path(resources.urdf_path()).read_text()
    assert deserialize_message(raw, String).data == description.data


def _at(series):
    """{log time: message}: the recorder stamps each message with the simulated time it arrived at
    (the simulator's state of that instant); its subscriptions miss the first ~0.1 s (discovery)."""
    return {t: message for t, message, _ in series}


def _before(series, time_ns):
    """The last message recorded strictly before ``time_ns`` (None if there is none)."""
    times = [t for t, _, _ in series]
    index = int(np.searchsorted(times, time_ns, side='left')) - 1
    return series[index][1] if index >= 0 else None


def test_recording_tf_tree_is_complete_and_the_tcp_is_the_simulators(force_recording):
    topics, _ = _read(force_recording[1])
    tree = _tree()
    (_, static, _), = topics['/tf_static']
    edges = {t.child_frame_id: t.header.frame_id for t in static.transforms}
    dynamic = topics['/tf']
    assert len(dynamic) == 401            # 4 s at 100 Hz, both ends
    assert np.all(np.diff([t for t, _, _ in dynamic]) == 10_000_000)
    for _, message, _ in dynamic:
        edges.update({t.child_frame_id: t.header.frame_id for t in message.transforms})
    assert set(edges) | {tree.root} == set(tree.frames)           # every link, each with one parent
    frame, depth = 'lwr_tcp', 0
    while frame != tree.root:
        frame, depth = edges[frame], depth + 1
    assert depth == 10
    # the TCP composed from the recorded transforms is the simulator's own (its ~/tcp_pose topic)
    static_by_child = {t.child_frame_id: t for t in static.transforms}
    truth = _at(topics['/lwr_sim/tcp_pose'])
    worst, compared = 0.0, 0
    for time_ns, message, _ in dynamic[::10]:
        if time_ns not in truth:
            continue
        by_child = dict(static_by_child, **{t.child_frame_id: t for t in message.transforms})
        p, R = np.zeros(3), np.eye(3)
        chain, frame = [], 'lwr_tcp'
        while frame != tree.root:
            chain.append(by_child[frame])
            frame = by_child[frame].header.frame_id
        from lwr_hybrid_control.spatial import quaternion_to_matrix
        for t in reversed(chain):
            tr, rot = t.transform.translation, t.transform.rotation
            p = p + R @ np.array([tr.x, tr.y, tr.z])
            R = R @ quaternion_to_matrix([rot.x, rot.y, rot.z, rot.w])
        pose = truth[time_ns].pose.position
        worst = max(worst, float(np.abs(p - [pose.x, pose.y, pose.z]).max()))
        compared += 1
    assert compared >= 39
    assert worst < 1e-12        # the same q through the same chain: rounding of 10 compositions


def test_recording_markers_are_where_the_truth_says(force_recording):
    experiment, path = force_recording
    topics, _ = _read(path)
    from lwr_hybrid_control.spatial import quaternion_to_matrix
    wrench, tcp = _at(topics['/ft_sensor/wrench']), _at(topics['/lwr_sim/tcp_pose'])
    goal = topics['/controller/filtered_pose']
    pressed = compared = 0
    for time_ns, array, _ in topics[scene.MARKER_TOPIC]:
        markers = {m.id: m for m in array.markers}
        assert all(m.header.frame_id == 'lwr_base_link' for m in markers.values())
        plate = markers[scene.PLATE]
        # the plate moves at the event of 3.8 s, after that instant's sample
        face = experiment.surface_pose if time_ns <= round(experiment.t_contact_loss * 1e9) else experiment.lost_surface_pose
        assert plate.action == scene.ADD
        assert (plate.pose.position.x, plate.pose.position.y, plate.pose.position.z) == pytest.approx(
            (face[0], face[1], face[2] - experiment.surface_size[2] / 2), abs=1e-15)
        # the measured arrow: from the TCP, the F/T reading (sensor axes = TCP axes) in base axes
        if time_ns not in tcp or time_ns not in wrench:
            continue
        compared += 1
        pose = tcp[time_ns].pose
        o = pose.orientation
        f = wrench[time_ns].wrench.force
        force = quaternion_to_matrix([o.x, o.y, o.z, o.w]) @ np.array([f.x, f.y, f.z])
        arrow = markers[scene.MEASURED_FORCE]
        if np.linalg.norm(force) < scene.FORCE_SHOWN:
            assert arrow.action == scene.DELETE
            continue
        start, end = (np.array([p.x, p.y, p.z]) for p in arrow.points)
        assert np.abs(start - [pose.position.x, pose.position.y, pose.position.z]).max() < 1e-12
        assert np.abs((end - start) / scene.FORCE_SCALE - force).max() < 1e-9   # 1e-12 m / FORCE_SCALE
        goal_force = markers[scene.GOAL_FORCE]     # none before the goal wrench (the sensor's noise may
        if goal_force.action == scene.ADD:         # show a measured force in free motion)
            g0, g1 = (np.array([p.x, p.y, p.z]) for p in goal_force.points)
            assert np.abs((g1 - g0) / scene.FORCE_SCALE - [0.0, 0.0, 10.0]).max() < 1e-9
        if 3.0e9 <= time_ns < experiment.t_push * 1e9:          # pressing at the goal: the arrows agree
            # (with the sensor model within ±0.5 N of the goal ~2.3 s after it, given at 0.5 s)
            assert goal_force.action == scene.ADD
            assert force[2] == pytest.approx(10.0, abs=0.5)
            assert np.hypot(force[0], force[1]) < 0.5
            pressed += 1
        # the consistent goal pose: the controller's last filtered goal before this instant
        axes = markers[scene.GOAL_AXES].pose.position
        published = _before(goal, time_ns).pose.position
        assert (axes.x, axes.y, axes.z) == (published.x, published.y, published.z)
    assert compared >= 390 and pressed >= 30


def _gif_frames(path):
    from PIL import Image, ImageSequence
    with Image.open(path) as image:
        return [np.asarray(frame.convert('RGB')) for frame in ImageSequence.Iterator(image)]


def test_runner_writes_an_animation_where_the_robot_moves(force_recording):
    from lwr_sim import animation
    reason = animation.unavailable_reason()
    path = force_recording[1].parent / 'animation.gif'
    if reason:
        assert not path.exists()
        pytest.skip(reason)
    frames = _gif_frames(path)
    assert frames[0].shape == (animation.SIZE[1], animation.SIZE[0], 3)
    # 4 s at 10 frames/s, both ends (the GIF writer merges identical neighbours: at most that many)
    assert 20 <= len(frames) <= 41
    changed = np.any(frames[0] != frames[-1], axis=2)
    assert changed.mean() > 0.01        # the arm went from the plate to 20 cm above the lost plate
    assert changed.mean() < 0.5         # ... in front of a background (and floor) that stays


def test_animation_frames_are_the_states():
    """Same state, same frame (deterministic); the arm turned about joint 1, a different frame, and
    the red measured-force arrow drawn only while there is a force."""
    from lwr_sim import animation
    reason = animation.unavailable_reason()
    if reason:
        pytest.skip(reason)
    physics = LwrPhysics()
    q = physics.q
    moved = q.copy()
    moved[0] += 0.4
    state = _state(q=q, plate_enabled=False, measured_force=np.zeros(3), goal_force=None, goal_pose=None)
    spaced = [dataclasses.replace(state, time_ns=k * 100_000_000) for k in range(4)]
    spaced[1] = dataclasses.replace(spaced[1], q=moved)
    spaced[2] = dataclasses.replace(spaced[2], measured_force=np.array([0.0, 0.0, 15.0]))
    first, turned, pushed, again = animation.frames(physics, spaced, fps=10)
    assert np.array_equal(first, again)
    assert np.any(first != turned)

    def red(image):
        r, g, b = (image[..., k].astype(int) for k in range(3))
        return (r > 150) & (g < 60) & (b < 60)
    arrow = np.any(first != pushed, axis=2)            # what the force added to the picture ...
    assert arrow.sum() > 20 and red(pushed)[arrow].mean() > 0.5      # ... is mostly red


def test_the_foxglove_layout_shows_topics_recordings_and_the_live_view_have():
    import json
    from lwr_hybrid_control import experiment, live_view
    layout = json.loads((Path(__file__).resolve().parents[1] / 'docs' / 'foxglove-layout.json').read_text())
    panels = layout['configById']
    assert {layout['layout']['first'], layout['layout']['second']['first'],
            layout['layout']['second']['second']} == set(panels)
    three_d = panels['3D!scene']
    assert three_d['followTf'] == scene.BASE_FRAME
    assert three_d['layers']['urdf']['topic'] == '/robot_description'
    used = set(three_d['topics']) | {three_d['layers']['urdf']['topic']}
    used |= {series['value'].split('.')[0] for name, panel in panels.items() if name.startswith('Plot!')
             for series in panel['paths']}
    recorded = set(experiment.recorded_topics()) | set(scene.TOPICS)
    live = set(scene.TOPICS) | set(live_view.FORWARDED) | {live_view.TCP_POSE_TOPIC}
    assert used <= recorded and used <= live
