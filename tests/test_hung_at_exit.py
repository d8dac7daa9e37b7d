"""Which nodes the supervisor counts as hung at exit after a complete run (killed by the final
stop after their part was done) rather than as a failed run: the recorder only once its
progress file says the bag was closed."""
from types import SimpleNamespace

import yaml

from xytable_bringup.graph.nodes import Graph, NodeProcess
from xytable_bringup.graph.supervisor import _hung_at_exit
from xytable_contract.codes import RECORDER_PROGRESS_FILE


def _node(label, code, killed=False):
    n = NodeProcess(label, 'pkg', 'exe', [], '/dev/null', {})
    n.proc = SimpleNamespace(poll=lambda: code, returncode=code)
    n.killed = killed
    return n


def _graph(*nodes):
    g = Graph()
    g.nodes.extend(nodes)
    return g


def _progress(bag, closed):
    bag.mkdir(exist_ok=True)
    (bag / RECORDER_PROGRESS_FILE).write_text(yaml.safe_dump({'closed': closed}))


def test_a_recorder_killed_after_closing_its_bag_is_hung_at_exit(tmp_path):
    rec, ctl = _node('recorder', -9, killed=True), _node('controller', 0)
    _progress(tmp_path / 'bag', True)
    assert _hung_at_exit(_graph(rec, ctl), [rec], str(tmp_path / 'bag')) == [rec]


def test_a_recorder_killed_before_closing_its_bag_is_a_failed_run(tmp_path):
    rec = _node('recorder', -9, killed=True)
    _progress(tmp_path / 'bag', False)
    assert _hung_at_exit(_graph(rec), [rec], str(tmp_path / 'bag')) == []
    assert _hung_at_exit(_graph(rec), [rec], str(tmp_path / 'no_bag')) == []


def test_the_controller_hung_at_exit_needs_a_closed_bag(tmp_path):
    ctl = _node('controller', -9, killed=True)
    rec_ok, rec_dead = _node('recorder', 0), _node('recorder', 1)
    assert _hung_at_exit(_graph(rec_ok, ctl), [ctl], str(tmp_path)) == [ctl]
    assert _hung_at_exit(_graph(rec_dead, ctl), [ctl, rec_dead], str(tmp_path)) == []
    emu = _node('hardware', -9, killed=True)          # the hardware never counts
    assert _hung_at_exit(_graph(rec_ok, emu), [emu], str(tmp_path)) == []
