"""The README works as written: its Python example runs and prints figures in the physical
bands of what it says; its two commands and its links to docs/ exist."""
import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / 'README.md').read_text(encoding='utf-8')


def _section(heading):
    start = README.index(f'\n## {heading}\n')
    end = README.find('\n## ', start + 1)
    return README[start:end if end > 0 else None]


def test_the_two_commands_are_there_and_exist():
    commands = _section('The two commands')
    for script in ('main.sh', 'test.sh'):
        assert f'bash scripts/{script}' in commands
        assert (ROOT / 'scripts' / script).is_file()


def test_links_point_to_files_that_exist():
    targets = re.findall(r'\]\(([^)#\s]+)\)', README)
    assert any(t.startswith('docs/') for t in targets)
    missing = [t for t in targets if not t.startswith('http') and not (ROOT / t).exists()]
    assert missing == []


def test_python_example_runs_as_written(tmp_path):
    """The harness example: a 10 N press (the experiments' steady-state band is 0.2 N), then an
    8 N push on the wrist, which the force loop counteracts only after the contact force rose."""
    code = re.search(r'```python\n(.*?)```', _section('Scripting experiments in Python'), re.S).group(1)
    script = tmp_path / 'press.py'
    script.write_text(code)
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join([str(ROOT)] + ([env['PYTHONPATH']] if env.get('PYTHONPATH') else []))
    result = subprocess.run([sys.executable, str(script)], cwd=tmp_path, env=env,
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    match = re.search(r'pressing with ([0-9.]+) N, ([0-9.]+) N at most while pushed', result.stdout)
    assert match, result.stdout
    pressing, pushed = float(match.group(1)), float(match.group(2))
    assert abs(pressing - 10.0) < 0.2, result.stdout
    assert 12.0 < pushed < 10.0 + 8.0 + 1.0, result.stdout     # at most the push on top, plus ripple
