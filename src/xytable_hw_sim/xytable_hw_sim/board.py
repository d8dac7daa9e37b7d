"""An emulated amplifier/encoder board speaking the driver's wire protocol (no ROS).

``emulated_board --transport pty`` opens a pseudo-terminal and prints its path on the first
line of stdout; ``--transport udp --port 9870`` listens on 127.0.0.1. Behind the wire it is the
same plant core and amplifier stage as the emulator node (``plant.py``, ``amplifier.py``), so a
run through driver + board matches a run against ``sim_node`` (bit for bit in lockstep).

Wire faults for tests: ``--crc-error-rate`` corrupts outgoing frames, ``--drop-rate`` drops
them, ``--reset-at-sample N`` reboots the board (new boot id, idle, zero current) at sample N,
``--mute-at-sample N`` stops sending (a pulled cable).
"""
from __future__ import annotations

import argparse
import random
import select
import sys
import time

from xytable_contract import wire as P
from xytable_contract.codes import SAMPLE_RATE_MAX_HZ, SAMPLE_RATE_MIN_HZ

from xytable_common.scheduling import apply_realtime_scheduling
from xytable_hw_sim.amplifier import AmplifierStage
from xytable_hw_sim.board_link import Link
from xytable_hw_sim.params import REST_POSITION_M
from xytable_hw_sim.plant import WORKING_AREA_M, XYTablePlant
from xytable_hw_sim.rig_params import RigParams
from xytable_hw_sim.sample_clock import SampleClock
from xytable_hw_sim.table2 import table2_axes
from xytable_contract.codes import DEFAULT_SAMPLE_RATE_HZ


class Board:
    """Board firmware: sampling, latching, watchdog, lockstep handshake, fault injection."""

    def __init__(self, link: Link, args) -> None:
        self.link = link
        self.args = args
        self.rng = random.Random(args.fault_seed)
        self.tx = P.Sequencer()
        self.parser = P.FrameParser()
        self.boot()

    def boot(self) -> None:
        """(Re)boot: idle, zero current, a new boot id, plant state kept (the table is physical)."""
        self.boot_id = self.rng.getrandbits(32)
        self.state = P.STATE_IDLE
        self.k = 0
        self.last_hello = 0.0
        self.amp = None
        self.answered = False
        self.fault_axes = 0             # the axes of a travel-limit fault (protocol FAULT)
        self.fault_reported = False
        if not hasattr(self, 'plant'):
            self.plant = self._build_plant()
        self.hello()

    def _build_plant(self) -> XYTablePlant:
        """The table behind the wire: Table 2, or the emulator's whole plant configuration
        (Table 2 overrides, the rig's effects) from ``--params-file``."""
        a = self.args
        if a.params_file:
            from xytable_hw_sim.params import load_parameter_file, validate
            p = load_parameter_file(a.params_file)
            p.update(sample_rate_hz=a.sample_rate_hz, ripple_enabled=not a.no_ripple)
            rig, _init, _travel = validate(p)
        else:
            x, y = table2_axes()
            rig = RigParams(x, y, 1.0 / a.sample_rate_hz, ripple_enabled=not a.no_ripple)
        return XYTablePlant(rig, a.seed, tuple(a.initial_position))

    def send(self, ftype: int, *fields) -> None:
        frame = P.encode(ftype, self.tx.next(), *fields)
        if self.args.mute_at_sample is not None and self.k >= self.args.mute_at_sample:
            return
        if self.rng.random() < self.args.drop_rate:
            return
        if self.rng.random() < self.args.crc_error_rate:
            i = self.rng.randrange(2, len(frame))
            frame = frame[:i] + bytes([frame[i] ^ 0x40]) + frame[i + 1:]
        self.link.send(frame)

    def hello(self) -> None:
        self.send(P.HELLO, self.boot_id, 1, self.state)
        self.last_hello = time.monotonic()

    def sample_frame(self) -> None:
        status = 1 if (self.amp and self.amp.fault) else 0
        cx, cy = self.plant.encoder_counts()
        self.send(P.SAMPLE, self.k, cx, cy, status)
        self.last_sample_tx = time.monotonic()

    def counters(self) -> None:
        c = self.amp.counters
        self.send(P.COUNTERS, self.parser.crc_errors, self.parser.seq_gaps, c.late, c.missing,
                  c.rejected, self.plant.saturation_count, c.faults)
        if self.amp.fault:
            self.fault_frame()

    def fault_frame(self) -> None:
        """Why the amplifiers tripped and where the table was (protocol FAULT)."""
        reason = self.amp.fault_reason
        if reason.startswith('travel limit'):
            cause = P.FAULT_TRAVEL_LIMIT
        elif reason.startswith('no valid setpoint'):
            cause = P.FAULT_WATCHDOG
        elif reason.startswith('no setpoint'):
            cause = P.FAULT_LOCKSTEP_TIMEOUT
        else:
            cause = P.FAULT_OTHER
        self.send(P.FAULT, self.k, cause, self.fault_axes, *self.plant.encoder_counts())
        self.fault_reported = True

    def on_frame(self, f: P.Frame, arrival_s: float = -float('inf')) -> None:
        if f.type == P.ARM:
            period_us, mode, watchdog = f.fields
            if self.state == P.STATE_IDLE:
                if abs(period_us * 1e-6 - self.plant.params.sample_period_s) > 1e-9:
                    self.hello()   # refuse: wrong period; the driver reports the mismatch
                    return
                # the first ARM of a boot starts at sample 0; an ARM after a STOP (the
                # driver deactivated and activated again) resumes the count, fault cleared
                if self.amp is None:
                    self.amp = AmplifierStage(timeout_samples=max(1, watchdog))
                    self.k = 0
                else:
                    self.amp.rearm(self.k)
                    self.fault_axes, self.fault_reported = 0, False
                self.mode = mode
                self.state = P.STATE_RUNNING
                self.clock = SampleClock(self.plant.params.sample_period_s)
                self.clock.start(time.monotonic(), self.k)
                self.wait_since = time.monotonic()
                self.answered = False
                self.sample_frame()
                if mode == P.MODE_REALTIME:
                    self.amp.latch(self.k, self.clock.time_of(self.k))
            elif self.amp is not None:
                self.amp.rearm(self.k)
                self.fault_axes, self.fault_reported = 0, False
                self.state = P.STATE_RUNNING
                self.wait_since = time.monotonic()
        elif f.type == P.STOP:
            self.state = P.STATE_IDLE
            if self.amp is not None:
                self.amp.applied = (0, 0)
        elif f.type == P.SETPOINT and self.amp is not None and self.state != P.STATE_IDLE:
            sample, x, y = f.fields
            verdict = self.amp.offer(sample, x, y, self.k, arrival_s)
            if self.mode == P.MODE_LOCKSTEP and verdict == 'accepted' and sample == self.k + 1:
                self.answered = True

    def step(self) -> None:
        """Lockstep: latch k, integrate [t_k, t_(k+1)), send sample k+1."""
        self.amp.latch(self.k)
        self.plant.step(*self.amp.applied)
        self.end_stops()
        self.k += 1
        self.after_sample()

    def end_stops(self) -> None:
        """The table's travel limit: an axis on an end stop trips the amplifiers."""
        hits = self.plant.hit_end_stops(tuple(self.args.travel_limits))
        if hits and not self.amp.fault:
            self.fault_axes = sum(1 << 'xy'.index(h[0]) for h in hits)
            self.amp.trip('travel limit: ' + '; '.join(hits))

    def after_sample(self) -> None:
        if self.args.reset_at_sample is not None and self.k == self.args.reset_at_sample:
            self.args.reset_at_sample = None
            self.boot()
            return
        self.sample_frame()
        if self.amp.fault:
            self.state = P.STATE_FAULT
            if not self.fault_reported:
                self.fault_frame()
        if self.k % 50 == 0:
            self.counters()

    def run(self) -> None:
        """The firmware loop: serve the wire, sample on time, guard the amplifiers."""
        while True:
            now = time.monotonic()
            lockstep = self.state == P.STATE_RUNNING and self.mode == P.MODE_LOCKSTEP
            if self.state == P.STATE_IDLE:
                if now - self.last_hello > 0.2:
                    self.hello()
                timeout = 0.05
            elif lockstep:
                timeout = 0.05
            else:                                   # realtime, or free-running after a fault
                timeout = max(0.0, self.clock.next_deadline() - now)
            ready, _, _ = select.select([self.link.fd], [], [], timeout)
            if ready:
                arrival = time.monotonic()
                for f in self.parser.feed(self.link.recv()):
                    self.on_frame(f, arrival)
            if self.state == P.STATE_IDLE:
                continue
            now = time.monotonic()
            if self.state == P.STATE_RUNNING and self.mode == P.MODE_LOCKSTEP:
                if self.answered:
                    self.answered = False
                    self.step()
                    self.wait_since = now
                elif now - self.wait_since > self.args.lockstep_timeout_s:
                    self.amp.trip(f'no setpoint for {now - self.wait_since:.2f} s (lockstep)')
                    self.state = P.STATE_FAULT
                    self.fault_frame()
                    self.clock.start(now, self.k)       # coast on in real time, zero current
                elif now - self.last_sample_tx > 0.05:
                    self.sample_frame()             # repeat: a frame may have been lost
                continue
            # Every instant produces its sample, in order, late ones late (sample_clock).
            for n in self.clock.due(now):
                self.plant.step(*self.amp.applied)
                self.end_stops()
                self.k = n
                t_n = self.clock.time_of(n)     # was sample n-1 sent in time to be answered?
                self.amp.latch(n, t_n, self.last_sample_tx < t_n)
                self.after_sample()
                if self.state == P.STATE_IDLE:      # rebooted by a fault injection
                    break


def main(argv=None) -> int:
    """Entry point of ``emulated_board``."""
    ap = argparse.ArgumentParser(prog='emulated_board', description=__doc__.splitlines()[0])
    ap.add_argument('--transport', choices=('pty', 'udp'), default='pty')
    ap.add_argument('--port', type=int, default=0, help='UDP port (0: any free port)')
    ap.add_argument('--sample-rate-hz', type=float, default=DEFAULT_SAMPLE_RATE_HZ)
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument('--no-ripple', action='store_true')
    ap.add_argument('--travel-limits', type=float, nargs=4, default=WORKING_AREA_M,
                    metavar=('X_MIN', 'X_MAX', 'Y_MIN', 'Y_MAX'), help='end stops [m]')
    ap.add_argument('--initial-position', type=float, nargs=2, default=REST_POSITION_M)
    ap.add_argument('--lockstep-timeout-s', type=float, default=2.0)
    ap.add_argument('--crc-error-rate', type=float, default=0.0)
    ap.add_argument('--drop-rate', type=float, default=0.0)
    ap.add_argument('--reset-at-sample', type=int)
    ap.add_argument('--mute-at-sample', type=int)
    ap.add_argument('--fault-seed', type=int, default=0)
    ap.add_argument('--params-file', help='the emulator\'s ROS 2 parameter file: the plant '
                    '(Table 2 overrides, rig.* effects) comes from it')
    args = ap.parse_args(argv)
    if not SAMPLE_RATE_MIN_HZ <= args.sample_rate_hz <= SAMPLE_RATE_MAX_HZ:
        print(f'--sample-rate-hz {args.sample_rate_hz:g}: allowed {SAMPLE_RATE_MIN_HZ:g} .. '
              f'{SAMPLE_RATE_MAX_HZ:g}', file=sys.stderr)
        return 2
    scheduling = apply_realtime_scheduling()
    link = Link(args.transport, args.port)
    print(link.path, flush=True)          # the first line: the supervisor reads it
    if scheduling:
        print(f'[board] scheduling: {scheduling}', flush=True)
    try:
        board = Board(link, args)
    except ValueError as exc:
        print(f'[board] {exc}', file=sys.stderr, flush=True)
        return 2
    try:
        board.run()
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
