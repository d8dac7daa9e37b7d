"""The driver's host-side view of the board (pure: no rclpy, no I/O; time passed in): what the
board's frames mean, the host's safety checks, the run protocol (xytable_contract.run_gate)
and the /diagnostics report. The node (:mod:`driver_node`) reads the port, calls this and
publishes what it returns.
"""
from __future__ import annotations

from xytable_contract import wire as P
from xytable_contract.codes import ENCODER_FAULT, ENCODER_OK, HARDWARE_COUNTERS
from xytable_contract.run_gate import RunGate

OK, ERROR = 0, 2                  # diagnostic_msgs/DiagnosticStatus levels
FINISH_LINGER_S = 0.5             # after the last sample, before the node may exit [s]
BOARD_COUNTERS = ('crc_errors', 'seq_gaps', 'late', 'missing', 'rejected', 'saturated', 'faults')


class BoardSession:
    """One run on a board, as the host sees it."""

    def __init__(self, *, gate: RunGate, board_timeout_s: float, now: float) -> None:
        self.gate = gate
        self.board_timeout_s = board_timeout_s
        self.counts = {'samples': 0, 'setpoints_sent': 0, 'rejected_range': 0, 'board_resets': 0,
                       'board_timeouts': 0, 'link_write_errors': 0}
        self.board: dict[str, int] = {}    # the board's own counters (COUNTERS frame)
        self.boot_id: int | None = None
        self.armed = False
        self.fault = ''                    # the host's latched fault (reset, silence, link)
        self.board_fault = ''              # the board's latched amplifier fault (FAULT frame)
        self.last_rx = now
        self.last_counts = (0, 0)
        self.last_k = -1
        self.finished = False
        self.held = None                   # lockstep: a setpoint held for the recorder
        self.intruded = False              # a setpoint came from beside the commander
        self.active = False                # managed: activated (the board may sample)
        self.started = False               # the board was armed once (the run has begun)
        self.segment_starts: list[int] = []   # the sample each segment started at
        # host sample = board sample + offset: a board that reboots counts from 0 again, and
        # the host's numbering goes on from the sample after the last one it published (the
        # controller would take every sample of the new boot for one going backwards)
        self.offset = 0

    # ------------------------------------------------------------------- board -> host
    def on_frame(self, f: P.Frame, now: float) -> tuple[str, ...] | None:
        """A frame from the board: None, or what the node does: ('sample', status),
        ('finish',), ('reset', message) (the board rebooted: a fault; the node resets the
        frame sequence and publishes the fault sample) or ('log-error', message)."""
        self.last_rx = now
        if f.type == P.HELLO:
            boot_id = f.fields[0]
            reset = self.boot_id is not None and boot_id != self.boot_id and self.armed
            old, self.boot_id = self.boot_id, boot_id
            if reset:
                self.counts['board_resets'] += 1
                if self.last_k >= 0:
                    self.offset = self.last_k + 1
                self.fault = (f'board reset (boot id {old:#x} -> {boot_id:#x}); reset the '
                              'hardware: deactivate, then activate')
                self.armed = False
                return ('reset', self.fault)
        elif f.type == P.SAMPLE:
            k, cx, cy, status = f.fields
            k += self.offset
            if self.finished:
                return None
            self.last_counts, self.last_k = (cx, cy), k
            self.counts['samples'] += 1
            if self.gate.ends_at(k):
                return ('finish',)
            return ('sample', ENCODER_FAULT if (status or self.fault) else ENCODER_OK)
        elif f.type == P.COUNTERS:
            self.board = dict(zip(BOARD_COUNTERS, f.fields))
        elif f.type == P.FAULT and not self.board_fault:
            k, cause, axes, cx, cy = f.fields
            k += self.offset
            where = ', '.join(f'{a} = {c} counts' for i, (a, c) in enumerate((('x', cx), ('y', cy)))
                              if axes & (1 << i)) or f'x = {cx}, y = {cy} counts'
            self.board_fault = f'{P.FAULT_CAUSES.get(cause, f"cause {cause}")} at sample {k}: {where}'
            return ('log-error', f'board tripped: {self.board_fault}')
        return None

    # ------------------------------------------------------------------- host -> board
    def board_sample(self, k: int) -> int:
        """The board's number of the host's sample ``k`` (after a reset they differ)."""
        return k - self.offset

    def accepts_setpoint(self, x_da: int, y_da: int) -> bool:
        """A setpoint may go to the board (armed, no fault, in the wire's int16 range)."""
        if not self.armed or self.fault or self.finished:
            return False
        if not (-32768 <= x_da <= 32767 and -32768 <= y_da <= 32767):
            self.counts['rejected_range'] += 1
            return False
        return True

    def intrusion(self, reason: str) -> str | None:
        """Someone beside the commander sends setpoints (xytable_contract.commander): a host
        fault; until re-armed the node answers each sample with zero current itself. The
        fault's message the first time."""
        self.intruded = True
        if self.fault:
            return None
        self.fault = reason
        return reason

    @property
    def zeroing(self) -> bool:
        """The node answers the board's samples with zero setpoints (an intrusion fault)."""
        return self.intruded and self.fault.startswith('intruder')

    def link_failed(self, exc: Exception) -> str | None:
        """A frame could not be written: counted; the fault's message the first time."""
        self.counts['link_write_errors'] += 1
        if self.fault:
            return None
        self.fault = (f'board link: a frame could not be written ({exc}) after sample '
                      f'{self.last_k}: the board is not reading (hung, or the cable pulled); '
                      'not commanding, the board\'s watchdog zeroes the current')
        return self.fault

    def armed_now(self, now: float) -> None:
        """ARM was sent: sampling starts (or a latched fault is cleared)."""
        self.segment_starts.append(0 if not self.started else self.last_k + 1)
        self.started = self.armed = True
        self.fault = self.board_fault = ''
        self.last_rx = now

    def stopped(self) -> None:
        """STOP was sent (deactivate): the board samples no more, zero current."""
        self.armed = False
        self.held = None

    def board_silent(self, now: float) -> str | None:
        """The board stopped talking while armed: the fault's message, once."""
        if not self.armed or self.fault or now - self.last_rx <= self.board_timeout_s:
            return None
        self.counts['board_timeouts'] += 1
        self.fault = (f'board silent for {now - self.last_rx:.2f} s after sample {self.last_k} '
                      '(cable pulled?)')
        return self.fault

    def finish(self, now: float) -> None:
        # the gate first: the node's poll (another thread) reads it once finished is set
        self.gate.finish(now, FINISH_LINGER_S)
        self.finished = True

    # ------------------------------------------------------------------------ report
    def status(self, parser: P.FrameParser, mode: str, port: str) -> tuple[int, str, dict]:
        """(level, message, values) of the hardware status (docs/hardware_contract.md)."""
        if self.finished:
            level, message = OK, 'finished'
        elif self.fault or self.board_fault:
            level, message = ERROR, f'FAULT latched: {self.fault or self.board_fault}'
        elif not self.active:
            level, message = OK, 'inactive (zero current, not sampling)'
        elif not self.armed:
            level, message = OK, 'waiting for the graph'
        else:
            level, message = OK, 'running'
        values = dict(self.counts, sample=max(self.last_k, 0), clock_mode=mode, port=port,
                      crc_errors_host=parser.crc_errors, lost_frames_host=parser.seq_gaps,
                      bad_frames_host=parser.bad_frames,
                      fault=bool(self.fault) or bool(self.board.get('faults')),
                      fault_reason=self.fault or self.board_fault, max_samples=self.gate.end,
                      lifecycle='active' if self.active else 'inactive',
                      segments=len(self.segment_starts),
                      segment_starts=' '.join(map(str, self.segment_starts)),
                      recorder_holds=self.gate.holds)
        values.update({f'board_{k}': v for k, v in self.board.items()})
        for key in HARDWARE_COUNTERS:     # the board's (it has no overruns: it keeps time)
            values[key] = self.board.get(key, 0)
        return level, message, values

