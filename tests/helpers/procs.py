"""The node processes of a running ``./xytable run`` (for the kill tests)."""
import subprocess


def children(run) -> dict:
    """{pid: command line (bytes)} of the run's child processes (its nodes)."""
    out = {}
    for pid in subprocess.run(['pgrep', '-P', str(run.pid)], capture_output=True,
                              text=True).stdout.split():
        try:
            with open(f'/proc/{pid}/cmdline', 'rb') as fh:
                out[int(pid)] = fh.read()
        except OSError:
            pass
    return out


def stop(proc, timeout=20) -> None:
    """SIGTERM a test's node process, then SIGKILL it if it has not ended within ``timeout``."""
    proc.terminate()
    try:
        proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
