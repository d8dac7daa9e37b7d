"""Running the project command from tests."""
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def xytable(args, env, timeout=300, check=False):
    """Run ``python -m xytable_bringup.cli ARGS`` (what ./xytable runs after bootstrapping)."""
    proc = subprocess.run([sys.executable, '-m', 'xytable_bringup.cli', *args], cwd=ROOT,
                          env=env, capture_output=True, text=True, timeout=timeout)
    if check and proc.returncode != 0:
        raise AssertionError(f'xytable {args} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}')
    return proc
