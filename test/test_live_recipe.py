"""The README's live recipe works as written: its ``ros2 topic pub`` and ``ros2 param set`` lines,
read from the README itself, are carried out in order through the nodes (the simulator in
lock-step here, the launch file's nodes without the trajectory), a few seconds of simulated time
after each step as a person typing would take. The plate then carries 10 N, the push raises it and
the force loop brings it back, and the refused example changes nothing."""
import re
import shlex
from pathlib import Path

import numpy as np
import pytest
import yaml
from geometry_msgs.msg import PoseStamped, WrenchStamped

from lwr_hybrid_control.harness import System

README = Path(__file__).resolve().parent.parent / 'README.md'
MESSAGES = {'geometry_msgs/msg/PoseStamped': PoseStamped, 'geometry_msgs/msg/WrenchStamped': WrenchStamped}
WALL_TIMEOUT = 300.0
PAUSE = {'goal_pose': 4.5, 'goal_wrench': 3.0}      # s after a step (the README's "~4 s" for the goal)
DEFAULT_PAUSE = 0.5


def _section(text, heading):
    match = re.search(rf'^## {heading}\n(.*?)(?=^## )', text, flags=re.S | re.M)
    assert match, f'README has no "## {heading}" section'
    return match.group(1)


def recipe_steps():
    """('pub', topic, message) and ('set', node, name, value) of the README's first bash block of
    the live section after the start command, in order."""
    section = _section(README.read_text(encoding='utf-8'), 'Try it live')
    blocks = re.findall(r'```bash\n(.*?)```', section, flags=re.S)
    steps = []
    for line in blocks[1].splitlines():
        line = line.strip()
        if not line or line.startswith('#'):
            continue
        words = shlex.split(line)
        assert words[0] == 'ros2', line
        if words[1:3] == ['topic', 'pub']:
            options = [w for w in words[3:] if w.startswith('--')]
            positional = [w for w in words[3:] if not w.startswith('--') and not w.isdigit()]
            assert '--once' in options and '--max-wait-time-secs' in options, line
            topic, type_name, values = positional
            steps.append(('pub', topic.lstrip('/'), _message(MESSAGES[type_name](), yaml.safe_load(values))))
        elif words[1:3] == ['param', 'set']:
            node, name, value = words[3:6]
            steps.append(('set', node.lstrip('/'), name, yaml.safe_load(value)))
        else:
            pytest.fail(f'README recipe line not understood: {line}')
    return steps


def _message(message, values):
    """``values`` (the YAML of ``ros2 topic pub``) set into ``message``, nested."""
    for key, value in values.items():
        if isinstance(value, dict):
            _message(getattr(message, key), value)
        else:
            field_type = type(getattr(message, key))
            setattr(message, key, field_type(value))
    return message


def test_the_readme_recipe_presses_ten_newton_and_counters_the_push(ros_context):
    steps = recipe_steps()
    kinds = [step[0] for step in steps]
    assert kinds.count('pub') == 4 and kinds.count('set') == 5
    system = System(ros_context, sim={'lockstep': True})
    publishers = {'goal_pose': system.goal_pose_pub, 'goal_wrench': system.goal_wrench_pub,
                  'disturbance': system.disturbance_pub}
    nodes = {'lwr_sim': system.sim, 'controller': system.controller}
    physics = system.sim.physics
    forces = {}
    try:
        system.run_until(0.2, wall_timeout=WALL_TIMEOUT)
        for step in steps:
            if step[0] == 'pub':
                _, topic, message = step
                publishers[topic].publish(message)
                pause = PAUSE.get(topic, DEFAULT_PAUSE)
            else:
                _, node, name, value = step
                result, = system.set_parameters(nodes[node], **{name: value})
                assert result.successful, (node, name, value, result.reason)
                pause = DEFAULT_PAUSE
            t, samples = system.sim_time, []
            while system.sim_time < t + pause - 1e-9:
                system.run_until(system.sim_time + 0.01, wall_timeout=WALL_TIMEOUT)
                samples.append(float(physics.contact_force_world()[2]))
            forces[len(forces)] = (step, np.array(samples))
            if step[0] == 'pub' and step[1] == 'goal_pose':
                assert np.linalg.norm(physics.tcp_pose()[0] - [-0.4, 0.0, 0.7]) < 0.005   # at S
        by_topic = [(step, f) for step, f in forces.values() if step[0] == 'pub']
        _, pressing = by_topic[1]                        # after the 10 N goal
        assert pressing[-1] == pytest.approx(10.0, abs=0.3)
        _, pushed = by_topic[2]                          # 0.5 s of the 5 N push on the wrist
        assert pushed.max() > 10.2 and pushed[-1] == pytest.approx(10.0, abs=1.0)
        _, released = by_topic[3]
        assert released.min() > 5.0 and released[-1] == pytest.approx(10.0, abs=1.0)   # in contact

        refused = re.search(r'`(ros2 param set /controller selection_vector "\[0, 0, 2[^`]*)`',
                            _section(README.read_text(encoding='utf-8'), 'Try it live'))
        assert refused, 'the refused example is gone from the README'
        words = shlex.split(refused.group(1))
        result, = system.set_parameters(system.controller, **{words[4]: yaml.safe_load(words[5])})
        assert not result.successful and 'selection_vector' in result.reason
        assert list(system.controller.get_parameter('selection_vector').value) == [0, 0, 1, 0, 0, 0]
    finally:
        system.close()
