"""A process that hangs in its teardown, after its nodes' work is done, writes every thread's
stack to its log (runner.TEARDOWN_REPORT_S): the only way to learn where a native call
blocked. Here the hang is a node whose destroy_node() sleeps."""
import subprocess
import sys
import textwrap

SCRIPT = textwrap.dedent('''
    import time
    from rclpy.node import Node
    from xytable_common import node_utils  # noqa: F401 (imports runner: their import circle)
    from xytable_common import runner

    class Stuck(Node):
        def __init__(self):
            super().__init__('stuck_at_exit')
            self.done = True                    # the work is done at once

        def destroy_node(self):
            time.sleep(runner.TEARDOWN_REPORT_S + 3.0)   # stands for a blocked native call
            return super().destroy_node()

    raise SystemExit(runner.run_node(Stuck))
''')


def test_a_hang_in_teardown_reports_every_thread_stack(ros_env):
    proc = subprocess.run([sys.executable, '-c', SCRIPT], env=ros_env, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert 'Timeout (0:00:10)!' in proc.stderr, proc.stderr[-3000:]
    assert 'in destroy_node' in proc.stderr and 'in _stop_node' in proc.stderr, proc.stderr


def test_a_prompt_teardown_reports_nothing(ros_env):
    script = SCRIPT.replace('time.sleep(runner.TEARDOWN_REPORT_S + 3.0)', 'pass')
    proc = subprocess.run([sys.executable, '-c', script], env=ros_env, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert 'Timeout' not in proc.stderr and 'most recent call first' not in proc.stderr
