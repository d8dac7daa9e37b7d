"""The controller's input gate: what to do with each encoder sample (pure policy, no ROS).

A real rig samples every instant, but a sample can still fail to reach the controller in time:
a lost or late message, or a controller host that falls behind. The gate decides, per sample
received, one of

``step``
    compute and command. ``bridged`` > 0 says that many samples between the last one acted on
    and this one never arrived: the controller bridges them with its Kalman prediction (time
    updates with the force actually commanded, no measurement) and pauses adaptation for this
    sample, whose prediction rests on the bridge;
``hold``
    command zero current for this sample (``reason`` says why). Kept for real faults only: a
    hardware fault, a sample period that differs from the configured one, no valid reference,
    or a gap longer than ``max_bridged_samples`` (the filter is still bridged);
``resend``
    a repeat of the sample acted on last (a hardware resend): answer with the setpoint sent;
``ignore``
    an older sample than the one acted on last (out of order): never acted on.

In realtime the newest sample wins. After a host stall the samples of the stall arrive
together (the node's encoder subscription keeps a short history and hands a burst over whole):
:meth:`push` queues them, :meth:`take` gives the newest to act on and the older ones it
supersedes (counted ``stale``). A superseded sample is not acted on, but it did arrive:
:meth:`observe` lets its measurement correct the Kalman filter, so only samples that never
arrived count as a gap (``bridged``), and a burst after a stall is not mistaken for a long gap.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

from xytable_contract.codes import ENCODER_FAULT, ENCODER_FINISHED, ENCODER_OK

COUNTER_NAMES = ('samples', 'resends', 'backwards', 'stale', 'gaps', 'bridged', 'long_gaps',
                 'hardware_fault', 'period_mismatch', 'missing_reference', 'held', 'malformed')


class EncoderInput(NamedTuple):
    """The fields of an encoder sample the policy needs (counts travel alongside); a
    NamedTuple: one or two are made per sample, and a frozen dataclass costs twice as much."""

    sample: int
    status: int = ENCODER_OK
    period_ns: int = 0
    payload: object = None      # the node's message, handed back untouched


class Decision(NamedTuple):
    """What to do with one sample."""

    action: str                 # step | hold | resend | ignore | observe
    sample: int
    bridged: int = 0            # samples to bridge by prediction before this one
    adapt: bool = True          # adaptation may run on this sample
    reason: str = ''            # why a sample is held
    payload: object = None      # observe: the sample's message


@dataclass
class InputGate:
    """Sample-index and input-validity policy of the controller."""

    period_ns: int
    max_bridged_samples: int = 3
    last: int = -1                          # last sample acted on (stepped or held)
    counts: dict = field(default_factory=lambda: dict.fromkeys(COUNTER_NAMES, 0))
    _waiting: list = field(default_factory=list)     # arrived, not yet acted on (ascending)

    def __post_init__(self) -> None:
        if self.period_ns <= 0:
            raise ValueError(f'sample period = {self.period_ns} ns; must be > 0')
        if not 0 <= self.max_bridged_samples <= 1000:
            raise ValueError(f'max_bridged_samples = {self.max_bridged_samples}; allowed 0 .. 1000')

    # ----------------------------------------------------------------- newest wins
    def push(self, sample: EncoderInput) -> None:
        """A sample arrived; one not newer than the newest waiting is dropped (counted stale)."""
        if self._waiting and sample.sample <= self._waiting[-1].sample:
            self.counts['stale'] += 1
            return
        self._waiting.append(sample)

    def take(self) -> tuple[list[EncoderInput], EncoderInput | None]:
        """(the superseded samples, oldest first; the newest) of those waiting, which are
        cleared; the superseded are counted stale."""
        waiting, self._waiting = self._waiting, []
        if not waiting:
            return [], None
        self.counts['stale'] += len(waiting) - 1
        return waiting[:-1], waiting[-1]

    def burst(self, samples: list[EncoderInput]) -> tuple[EncoderInput, list[Decision]]:
        """The samples of one wake-up: (the newest, to act on; the observations of the older
        ones it supersedes, each with its payload's measurement to take)."""
        for sample in samples:
            self.push(sample)
        superseded, newest = self.take()
        seen = [(self.observe(s), s) for s in superseded]
        return newest, [Decision(d.action, d.sample, d.bridged, d.adapt, d.reason, s.payload)
                        for d, s in seen if d is not None]

    def observe(self, sample: EncoderInput) -> Decision | None:
        """A superseded sample (it arrived, a newer one is acted on): 'observe' with the samples
        to bridge before it, for the filter to take its measurement; None when it is not
        usable (not newer than the last, a fault, another period, a gap longer than
        max_bridged_samples: the sample acted on next then decides)."""
        k = sample.sample
        if self.last < 0 or k <= self.last or sample.status != ENCODER_OK \
                or sample.period_ns != self.period_ns:
            return None
        gap = k - self.last - 1
        if gap > self.max_bridged_samples:
            return None
        self.last = k
        if gap:
            self.counts['gaps'] += 1
            self.counts['bridged'] += gap
        return Decision('observe', k, bridged=gap, adapt=False)

    # -------------------------------------------------------------------- policy
    def decide(self, sample: EncoderInput, have_reference: bool) -> Decision:
        """The decision for a sample; ``have_reference``: a valid reference for k + 1 exists."""
        k = sample.sample
        if self.last >= 0 and k == self.last:
            self.counts['resends'] += 1
            return Decision('resend', k)
        if k < self.last:
            self.counts['backwards'] += 1
            return Decision('ignore', k, reason=f'sample {k} after {self.last}')
        gap = k - self.last - 1 if self.last >= 0 else 0
        self.last = k
        self.counts['samples'] += 1
        if gap:
            self.counts['gaps'] += 1
            self.counts['bridged'] += gap
        reason = ''
        if sample.status == ENCODER_FAULT:
            self.counts['hardware_fault'] += 1
            reason = 'hardware fault latched'
        elif sample.period_ns != self.period_ns:
            self.counts['period_mismatch'] += 1
            reason = (f'hardware samples every {sample.period_ns} ns, controller configured '
                      f'for {self.period_ns} ns')
        elif not have_reference:
            self.counts['missing_reference'] += 1
            reason = f'no reference for sample {k + 1}'
        elif gap > self.max_bridged_samples:
            self.counts['long_gaps'] += 1
            reason = (f'{gap} samples missing before sample {k} (max_bridged_samples = '
                      f'{self.max_bridged_samples})')
        if reason:
            return self.hold(k, reason, gap)
        return Decision('step', k, bridged=gap, adapt=gap == 0)

    def stepped(self, k: int) -> Decision:
        """The bookkeeping of :meth:`decide` for a sample decided elsewhere to be the next
        in order with valid inputs (the compiled engine's nominal sample checks decide()'s
        conditions in its kernel: sample_kernel.py): a step without a gap."""
        self.last = k
        self.counts['samples'] += 1
        return Decision('step', k)

    def hold(self, k: int, reason: str, bridged: int = 0) -> Decision:
        """Count a held sample (also for a non-finite result found after the step)."""
        self.counts['held'] += 1
        return Decision('hold', k, bridged=bridged, adapt=False, reason=reason)


@dataclass
class ArrivalTiming:
    """When the encoder samples reached the controller (pure: times are passed in) [s]:
    the longest gap between two samples taken, and the longest delay from a sample's DDS
    reception to its being taken, each with the sample it ended at. In a run whose hardware
    went without setpoints they say where the time went: samples that came late or not at all
    (a long gap, a short delay: the hardware or the way to the controller), or samples that
    waited in this process (a long delay: its thread did not run)."""

    gap_max_s: float = 0.0
    gap_max_at: int = -1
    delay_max_s: float = 0.0
    delay_max_at: int = -1
    _last_s: float | None = None

    def note(self, k: int, taken_s: float, delay_s: float | None) -> None:
        """Sample k taken at ``taken_s`` (a monotonic clock), ``delay_s`` after DDS received
        it (None: not known)."""
        if self._last_s is not None and taken_s - self._last_s > self.gap_max_s:
            self.gap_max_s, self.gap_max_at = taken_s - self._last_s, k
        self._last_s = taken_s
        if delay_s is not None and delay_s > self.delay_max_s:
            self.delay_max_s, self.delay_max_at = delay_s, k

    def values(self) -> dict:
        """The /diagnostics values [us]."""
        return {'sample_gap_max_us': f'{self.gap_max_s * 1e6:.0f}',
                'sample_gap_max_at': self.gap_max_at,
                'take_delay_max_us': f'{self.delay_max_s * 1e6:.0f}',
                'take_delay_max_at': self.delay_max_at}


def controller_status(counts: dict, safety_trip: str, hardware_lost: bool,
                      last_sample: int) -> tuple[int, str, dict]:
    """(level, message, values) of the controller's /diagnostics status: the gate's and the
    node's counters, the safety trip, the sample; levels as diagnostic_msgs (0 OK, 1 WARN,
    2 ERROR)."""
    if safety_trip:
        level, message = 2, f'SAFETY TRIP, {safety_trip}'
    elif hardware_lost:
        level, message = 2, 'hardware silent: not commanding'
    elif counts['held'] or counts['backwards'] or counts['bad_reference']:
        level, message = 1, 'running; some samples held'
    elif counts['bridged']:
        level, message = 1, 'running; some samples bridged'
    else:
        level, message = 0, 'running' if last_sample >= 0 else 'waiting'
    return level, message, dict(counts, safety_trip=safety_trip, sample=last_sample)
