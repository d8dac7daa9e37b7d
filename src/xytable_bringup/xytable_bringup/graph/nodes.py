"""Starting, watching and stopping the rig's nodes as separate processes (what ``ros2 launch``
would do on a full ROS install; launch is not available from the PyPI wheels).

Each node runs its installed executable (``<prefix>/lib/<pkg>/<exe>``, the one ``ros2 run``
finds) in its own process group, so a Ctrl-C reaches only the supervisor, which then stops the
nodes in order (SIGINT, then SIGKILL after a grace period) and leaves no orphans.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import os
import signal
import subprocess
import time


def executable(package: str, name: str) -> str:
    """Path of a node executable, as ``ros2 run package name`` resolves it."""
    from ament_index_python.packages import get_package_prefix, PackageNotFoundError
    try:
        prefix = get_package_prefix(package)
    except PackageNotFoundError:
        raise FileNotFoundError(f'package {package} is not installed; run ./xytable --help to '
                                'bootstrap and build the workspace') from None
    path = os.path.join(prefix, 'lib', package, name)
    if not os.access(path, os.X_OK):
        raise FileNotFoundError(f'{path} is missing; rebuild the workspace')
    return path


@dataclass
class NodeProcess:
    """One node in its own process group, its output in a log file."""

    label: str
    package: str
    exe: str
    ros_args: list[str]
    log_path: str
    env: dict[str, str]
    plain: bool = False         # not a ROS node: no --ros-args
    proc: subprocess.Popen | None = None
    cpu_s: float = 0.0          # user + system CPU time, last sampled while it ran [s]
    cpu_marks: list = field(default_factory=list)   # (time.monotonic(), cpu_s) at mark_cpu()
    killed: bool = False        # it ignored SIGINT and SIGTERM and was killed by stop()
    _log: object = None

    def sample_cpu(self) -> None:
        """Read the process' CPU time from /proc while it runs."""
        if self.proc is None or self.proc.poll() is not None:
            return
        try:
            with open(f'/proc/{self.proc.pid}/stat', encoding='ascii') as fh:
                fields = fh.read().rsplit(')', 1)[1].split()
            ticks = os.sysconf('SC_CLK_TCK')
            self.cpu_s = (int(fields[11]) + int(fields[12])) / ticks
        except (OSError, IndexError, ValueError):
            pass

    def mark_cpu(self) -> None:
        """Note the process' CPU time now (the sampling window's ends: sampling_cpu)."""
        if self.proc is not None and self.proc.poll() is None:
            self.sample_cpu()
            self.cpu_marks.append((time.monotonic(), self.cpu_s))

    def start(self) -> None:
        """Spawn the node."""
        self._log = open(self.log_path, 'wb')
        cmd = [executable(self.package, self.exe)]
        cmd += self.ros_args if self.plain else ['--ros-args', *self.ros_args]
        self.proc = subprocess.Popen(cmd, stdout=self._log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, env=self.env,
                                     start_new_session=True)

    @property
    def returncode(self) -> int | None:
        """Exit code, None while running (negative: killed by that signal)."""
        return None if self.proc is None else self.proc.poll()

    def signal(self, sig: int) -> None:
        """Send a signal to the node's process group."""
        if self.proc is not None and self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                pass

    def wait(self, timeout: float) -> bool:
        """Wait for the exit; True if it exited."""
        if self.proc is None:
            return True
        try:
            self.proc.wait(timeout=max(0.0, timeout))
            return True
        except subprocess.TimeoutExpired:
            return False

    def close_log(self) -> None:
        """Close the log file."""
        if self._log is not None:
            self._log.close()
            self._log = None

    def log_tail(self, lines: int = 15) -> str:
        """The last lines the node printed."""
        try:
            with open(self.log_path, 'rb') as fh:
                text = fh.read().decode('utf-8', 'replace')
        except OSError:
            return ''
        return '\n'.join(text.strip().splitlines()[-lines:])

    def describe_exit(self) -> str:
        """'exit code N' or 'killed by SIGX'."""
        rc = self.returncode
        if rc is None:
            return 'running'
        if rc < 0:
            try:
                return f'killed by {signal.Signals(-rc).name}'
            except ValueError:
                return f'killed by signal {-rc}'
        return f'exit code {rc}'


def sampling_cpu(nodes: list[NodeProcess]) -> dict | None:
    """The CPU each node took between its first and last mark_cpu() (the supervisor marks
    them once the hardware samples and when it finishes), and that window's wall time [s]:
    what the sample loop costs, without the start-up (imports, compilation, discovery) and
    the teardown that a process' lifetime CPU also holds. None without two marks."""
    marked = [n for n in nodes if len(n.cpu_marks) >= 2]
    if not marked:
        return None
    wall = max(n.cpu_marks[-1][0] - n.cpu_marks[0][0] for n in marked)
    return {'wall_s': round(wall, 3),
            'cpu_s': {n.label: round(n.cpu_marks[-1][1] - n.cpu_marks[0][1], 3) for n in marked}}


@dataclass
class Graph:
    """A set of node processes stopped together."""

    nodes: list[NodeProcess] = field(default_factory=list)

    def add(self, node: NodeProcess) -> NodeProcess:
        """Start a node and keep it."""
        node.start()
        self.nodes.append(node)
        return node

    def get(self, label: str) -> NodeProcess | None:
        """The node with this label."""
        return next((n for n in self.nodes if n.label == label), None)

    def stop(self, order: list[str] | None = None, grace_s: float = 5.0,
             kill_rest: bool = True) -> None:
        """SIGINT to each in order, then wait for them together; SIGTERM, then SIGKILL, what is
        left after the grace period. Together, because a node's teardown waits (up to
        xytable_common.runner.DELIVERY_WAIT_S) for its reliable readers' acknowledgements, and
        the readers of a node that died acknowledge nothing until its lease ends: one node
        after another, each would wait out the whole delivery budget in turn."""
        labels = order or [n.label for n in self.nodes]
        running = [n for n in (self.get(label) for label in labels)
                   if n is not None and n.returncode is None]
        for node in running:
            node.signal(signal.SIGINT)
        deadline = time.monotonic() + grace_s
        for node in running:
            if not node.wait(max(0.0, deadline - time.monotonic())):
                node.signal(signal.SIGTERM)
                if not node.wait(1.0):
                    # where it hangs, into its log (xytable_common.runner: faulthandler)
                    node.signal(signal.SIGUSR1)
                    node.wait(1.0)
                    node.killed = node.returncode is None
                    node.signal(signal.SIGKILL)
                    node.wait(2.0)
        if not kill_rest:
            return                  # a partial stop: a later call stops the rest
        for node in self.nodes:
            if node.returncode is None:
                node.signal(signal.SIGKILL)
                node.wait(2.0)
            node.close_log()

    def wait_all(self, labels: list[str], timeout_s: float) -> bool:
        """Wait until all the labelled nodes exited; True if they did."""
        deadline = time.monotonic() + timeout_s
        for label in labels:
            node = self.get(label)
            if node is not None and not node.wait(deadline - time.monotonic()):
                return False
        return True


def clean_shared_memory(env: dict[str, str] | None = None) -> None:
    """Remove Fast DDS shared-memory segments left by killed processes (``fastdds shm clean``)."""
    try:
        subprocess.run(['fastdds', 'shm', 'clean'], stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL, timeout=20, env=env, check=False)
    except (OSError, subprocess.TimeoutExpired):
        pass
