"""The controller's reference buffer: what a sample needs, the last sample, dropping what is
behind, and the request schedule."""
from xytable_control.reference_buffer import REQUEST_EVERY, ReferenceBuffer


def _ref(k):
    return ((k, k), (0.0, 0.0), (0.0, 0.0), 1, 1)


def test_the_reference_of_the_next_sample_and_the_last_sample():
    b = ReferenceBuffer(horizon_samples=100)
    assert not b.ready(0) and b.next_for(0) is None
    assert b.add(10, [(k, _ref(k)) for k in range(0, 6)], last=-1)    # the run's length is new
    assert not b.add(10, [(k, _ref(k)) for k in range(6, 10)], last=-1)
    assert b.ready(3) and b.next_for(3) == _ref(4)
    assert b.final(9) and b.ready(9) and b.next_for(9) == _ref(9)     # the last: its own
    assert b.take(5) == _ref(5) and len(b) == 4                       # 0..5 dropped
    assert b.add(10, [(4, _ref(4)), (7, None)], last=5) is False
    assert b.refs.get(4) is None and b.bad == 1 and b.next_for(6) is None   # NaN: no reference


def test_requests_every_few_samples_a_horizon_ahead():
    b = ReferenceBuffer(horizon_samples=200)
    asks = [b.request(k) for k in range(0, 2 * REQUEST_EVERY + 1)]
    assert [a for a in asks if a is not None] == [200, REQUEST_EVERY + 200, 2 * REQUEST_EVERY + 200]
