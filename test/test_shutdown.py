"""Every long-running executable stops cleanly: exit code 0 and no traceback, no ``[FATAL]`` and no
``KeyboardInterrupt`` in its output, on SIGINT to the process, on SIGINT to its process group twice
(what a terminal's Ctrl-C does under ``ros2 launch``: the terminal signals the whole group and
launch signals each process again) and on SIGTERM (``ros2 launch``'s escalation, ``kill``).

Each executable runs as its console script does (``sys.exit(main())``), in its own session and its
own ROS domain; the signal is sent once it has logged that it runs (the simulator and the
bring-up are then in their 1 kHz loop, so the signal lands inside callbacks too)."""
import os
import signal
import subprocess
import sys
import threading
import time

import pytest

EXECUTABLES = {  # name -> (module, a line it logs once running)
    'sim': ('lwr_sim.sim_node', 'brakes engaged until the first motor_torques'),
    'controller': ('lwr_hybrid_control.controller_node', 'controller ready'),
    'trajectory': ('lwr_hybrid_control.trajectory_node', 'waypoints'),
    'bringup': ('lwr_hybrid_control.bringup', 'bring-up running'),
}
WAYS = ('sigint', 'group-sigint-twice', 'sigterm')
FORBIDDEN = ('Traceback', 'FATAL', 'KeyboardInterrupt', 'Exception in')
START_TIMEOUT = 120.0      # s, generous: start-up of up to 12 processes on 2 cores
STOP_TIMEOUT = 60.0


class _Process:
    def __init__(self, name, domain):
        module, self.ready_line = EXECUTABLES[name]
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
                   PYTHONUNBUFFERED='1')
        code = f'import sys; from {module} import main; sys.exit(main())'
        self.popen = subprocess.Popen([sys.executable, '-c', code], env=env, stdout=subprocess.PIPE,
                                      stderr=subprocess.STDOUT, text=True, start_new_session=True)
        self.lines = []
        self.ready = threading.Event()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        for line in self.popen.stdout:
            self.lines.append(line)
            if self.ready_line in line:
                self.ready.set()

    def signal(self, way):
        if way == 'sigint':
            self.popen.send_signal(signal.SIGINT)
        elif way == 'sigterm':
            self.popen.send_signal(signal.SIGTERM)
        else:
            os.killpg(self.popen.pid, signal.SIGINT)
            time.sleep(0.05)
            os.killpg(self.popen.pid, signal.SIGINT)

    def finish(self):
        try:
            code = self.popen.wait(timeout=STOP_TIMEOUT)
        except subprocess.TimeoutExpired:
            os.killpg(self.popen.pid, signal.SIGKILL)
            code = self.popen.wait()
            self.lines.append(f'<killed: still running {STOP_TIMEOUT:g} s after the signal>\n')
        self._reader.join(timeout=10.0)
        return code, ''.join(self.lines)


@pytest.fixture(scope='module')
def stopped():
    """All executables x all ways, started together (start-up dominates): {(name, way): (code, output)}."""
    base = 120 + int(os.environ.get('ROS_DOMAIN_ID', '0')) % 50     # own domains, 120-181
    cases = [(name, way) for name in EXECUTABLES for way in WAYS]
    processes = {case: _Process(case[0], base + i) for i, case in enumerate(cases)}
    results = {}
    deadline = time.monotonic() + START_TIMEOUT
    for case, process in processes.items():
        if process.ready.wait(timeout=max(0.0, deadline - time.monotonic())):
            time.sleep(0.5)                          # in its loop for a while
            process.signal(case[1])
        else:
            process.popen.send_signal(signal.SIGINT)
            results[case] = (None, ''.join(process.lines) + '<never logged that it runs>\n')
    for case, process in processes.items():
        code, output = process.finish()
        results.setdefault(case, (code, output))
    return results


@pytest.mark.parametrize('way', WAYS)
@pytest.mark.parametrize('name', sorted(EXECUTABLES))
def test_executable_exits_zero_without_traceback(stopped, name, way):
    code, output = stopped[(name, way)]
    assert code == 0, f'{name} after {way}: exit code {code}\n{output}'
    found = [word for word in FORBIDDEN if word in output]
    assert not found, f'{name} after {way}: {found} in its output\n{output}'
