"""An emulated amplifier/encoder board speaking the driver's wire protocol (no ROS).

``emulated_board --transport pty`` opens a pseudo-terminal and prints its path on the first
line of stdout; ``--transport udp --port 9870`` listens on 127.0.0.1. Behind the wire it is the
same emulator core as the emulator node (``emulator.py``: the plant, the amplifier stage, the
sample clock), so a run through driver + board matches a run against ``sim_node`` (bit for bit
in lockstep).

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
from typing import Callable

from xytable_contract import wire as P
from xytable_contract.codes import (DEFAULT_SAMPLE_RATE_HZ, SAMPLE_RATE_MAX_HZ,
                                    SAMPLE_RATE_MIN_HZ)
from xytable_contract.params import sample_period_s
from xytable_contract.run_gate import RunGate

from xytable_common.scheduling import apply_realtime_scheduling
from xytable_hw_sim.amplifier import AmplifierStage
from xytable_hw_sim.board_link import Link
from xytable_hw_sim.emulator import Emulator
from xytable_hw_sim.params import REST_POSITION_M
from xytable_hw_sim.plant import WORKING_AREA_M, XYTablePlant
from xytable_hw_sim.rig_params import RigParams
from xytable_hw_sim.table2 import table2_axes


# A lost frame on the wire is repaired by sending the sample again after this long [s]
# (the emulator node's resend waits for DDS's own repair first; a wire has none)
WIRE_RESEND_S = 0.05
COUNTERS_EVERY = 50          # a COUNTERS frame every this many samples


class Board:
    """Board firmware: the wire (HELLO, ARM, STOP, SETPOINT in; SAMPLE, COUNTERS, FAULT out),
    boots and fault injection around the emulator's core (:class:`emulator.Emulator`), which
    samples, latches, guards and steps the plant exactly as it does behind ``sim_node``.

    One emulator core per boot: the first ARM creates it at sample 0, STOP deactivates it
    (zero current, no instant passes), a later ARM activates it again (fault cleared, the
    sample count resumes). A reboot discards it; the plant stays (the table is physical).
    """

    def __init__(self, link: Link, args, now: Callable[[], float] = time.monotonic) -> None:
        self.link = link
        self._now = now                  # the firmware's clock [s]
        self.args = args
        self.rng = random.Random(args.fault_seed)
        self.tx = P.Sequencer()
        self.parser = P.FrameParser()
        self.plant = self._build_plant()
        self.boot()

    @property
    def k(self) -> int:
        """The last sample instant sent (0 before the first ARM of a boot)."""
        return self.emu.k if self.emu is not None else 0

    @property
    def amp(self):
        return self.emu.amp if self.emu is not None else None

    def boot(self) -> None:
        """(Re)boot: idle, zero current, a new boot id, plant state kept."""
        self.boot_id = self.rng.getrandbits(32)
        self.state = P.STATE_IDLE
        self.emu: Emulator | None = None
        self.fault_reported = False
        self.last_hello = 0.0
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
            rig = RigParams(x, y, sample_period_s(a.sample_rate_hz),
                            ripple_enabled=not a.no_ripple)
        return XYTablePlant(rig, a.seed, tuple(a.initial_position))

    def _new_core(self, mode: str, watchdog_samples: int) -> Emulator:
        """The emulator's core for this boot: no run end, no recorder (the host's side)."""
        now = self._now()
        gate = RunGate(max_samples=0, lag_limit=0, recorder_timeout_s=1.0,
                       start_timeout_s=float('inf'), created_s=now)
        return Emulator(plant=self.plant, travel=tuple(self.args.travel_limits),
                        amp=AmplifierStage(timeout_samples=max(1, watchdog_samples)),
                        mode=mode, dt=self.plant.params.sample_period_s, gate=gate,
                        lockstep_timeout_s=self.args.lockstep_timeout_s, linger_s=0.0,
                        now=self._now, wall_ns=time.time_ns, publish=self._on_sample,
                        diagnostics=self._on_fault, log=self._log, resend=self.sample_frame,
                        resend_s=WIRE_RESEND_S, handshake_s=WIRE_RESEND_S,
                        pause_at=self.args.hold_at_sample)

    # ------------------------------------------------------------------------- the wire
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
        self.last_hello = self._now()

    def sample_frame(self) -> None:
        cx, cy = self.plant.encoder_counts()
        self.send(P.SAMPLE, self.k, cx, cy, 1 if self.amp.fault else 0)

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
        elif reason.startswith('controller silent'):
            cause = P.FAULT_LOCKSTEP_TIMEOUT
        else:
            cause = P.FAULT_OTHER
        self.send(P.FAULT, self.k, cause, self.emu.fault_axes, *self.plant.encoder_counts())
        self.fault_reported = True

    # ---------------------------------------------------------- the core's callbacks
    def _on_sample(self) -> None:
        """The core has sample k to send: a reboot injected here, else SAMPLE (and FAULT
        once after a trip, COUNTERS every COUNTERS_EVERY samples)."""
        k = self.k
        if self.args.reset_at_sample is not None and k == self.args.reset_at_sample:
            self.args.reset_at_sample = None
            self.emu.deactivate()              # sampling stops here; the plant stays
            self.boot()
            return
        self.sample_frame()
        self._on_fault()
        if k and k % COUNTERS_EVERY == 0:
            self.counters()

    def _on_fault(self) -> None:
        """A latched fault: the FAULT state, and the FAULT frame once."""
        if self.amp.fault:
            self.state = P.STATE_FAULT
            if not self.fault_reported:
                self.fault_frame()

    def _log(self, level: str, text: str) -> None:
        if level != 'info':
            print(f'[board] {level}: {text}', file=sys.stderr, flush=True)

    # --------------------------------------------------------------------- frames in
    def on_frame(self, f: P.Frame, arrival_s: float = -float('inf')) -> None:
        if f.type == P.ARM:
            self._arm(*f.fields)
        elif f.type == P.STOP:
            self.state = P.STATE_IDLE
            if self.emu is not None:
                self.emu.deactivate()
        elif f.type == P.SETPOINT and self.emu is not None and self.state != P.STATE_IDLE:
            sample, x, y = f.fields
            self.emu.setpoint(sample, x, y, arrival_s)

    def _arm(self, period_us: int, mode: int, watchdog: int) -> None:
        """ARM: the first of a boot starts sampling at sample 0; an ARM after a STOP (or to
        clear a latched fault) resumes the count with the fault cleared."""
        if abs(period_us * 1e-6 - self.plant.params.sample_period_s) > 1e-9:
            self.hello()      # refuse: wrong period; the driver reports the mismatch
            return
        mode_name = 'lockstep' if mode == P.MODE_LOCKSTEP else 'realtime'
        if self.emu is None:
            self.emu = self._new_core(mode_name, watchdog)
            self.emu.active = True
            self.state = P.STATE_RUNNING
            self.emu.start(0)
            return
        if self.emu.active:
            self.emu.deactivate()
        self.emu.mode = mode_name
        self.fault_reported = False
        self.state = P.STATE_RUNNING
        self.emu.activate()

    # --------------------------------------------------------------------- the loop
    def run(self) -> None:
        """The firmware loop: serve the wire, sample on time, guard the amplifiers."""
        while True:
            now = self._now()
            if self.state == P.STATE_IDLE:
                if now - self.last_hello > 0.2:
                    self.hello()
                timeout = 0.05
            else:
                nxt = self.emu.next_instant()
                timeout = WIRE_RESEND_S if nxt is None else max(0.0, nxt - now)
            ready, _, _ = select.select([self.link.fd], [], [], timeout)
            if ready:
                arrival = self._now()
                for f in self.parser.feed(self.link.recv()):
                    self.on_frame(f, arrival)
            if self.emu is not None and self.state != P.STATE_IDLE:
                self.emu.tick()                # realtime (and free running): due instants
                if self.emu is not None:
                    self.emu.poll(True)        # lockstep: resend, the watchdog


def arg_parser() -> argparse.ArgumentParser:
    """The command line of ``emulated_board``."""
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
    ap.add_argument('--hold-at-sample', type=int, help='lockstep: hold the sample clock once '
                    'sample N is sent, for good (the wire has no resume): a run held at a '
                    'sample number, e.g. for a test that kills a process there')
    ap.add_argument('--fault-seed', type=int, default=0)
    ap.add_argument('--params-file', help='the emulator\'s ROS 2 parameter file: the plant '
                    '(Table 2 overrides, rig.* effects) comes from it')
    return ap


def main(argv=None) -> int:
    """Entry point of ``emulated_board``."""
    args = arg_parser().parse_args(argv)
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
