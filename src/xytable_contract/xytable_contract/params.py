"""Typed parameter schemas (pure: no rclpy).

A node's schema is a list of :class:`Param`: name, default, description with its unit, and the
allowed range or choices. The node declares its parameters from it
(``xytable_common.node_utils.declare_schema``), the packaged YAML carries its defaults (a test
checks that they agree), and ``./xytable run --set`` checks an override against the same
schema before any process starts (:func:`check_overrides`), with the same message the node
would give.

:data:`HARDWARE_PARAMS` are the hardware contract's parameters, shared by the emulator and the
driver (docs/hardware_contract.md): one parameter file serves both.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Iterable, Mapping

from xytable_contract.codes import DEFAULT_SAMPLE_RATE_HZ, SAMPLE_RATE_MAX_HZ, SAMPLE_RATE_MIN_HZ


@dataclass(frozen=True)
class Param:
    """One declared parameter."""

    name: str
    default: Any
    description: str
    low: float | None = None
    high: float | None = None
    choices: tuple | None = None
    # settable while the node runs (node_utils.LiveParameters); else read-only after start-up
    tunable: bool = False

    def allowed(self) -> str:
        """The allowed values, as the error messages say them."""
        if self.choices:
            return ' | '.join(str(c) for c in self.choices)
        if self.low is not None and self.high is not None:
            return f'[{self.low}, {self.high}]'
        return 'any value of the declared type'

    def check(self, node: str, value: Any) -> Any:
        """The value, checked (type, finite, range, choices), with ints made floats where the
        default is a float (or a list of floats); ValueError naming the node, the parameter,
        the value and the fix."""
        value = _floats_where_floats(self.default, value)

        def fail(what: str):
            raise ValueError(f'{node}: parameter {self.name!r} = {value!r} {what}; allowed: '
                             f'{self.allowed()}; {self.description}')
        if not _same_type(self.default, value):
            fail(f'has the wrong type (expected {_type_name(self.default)})')
        for v in (value if isinstance(value, (list, tuple)) else [value]):
            if isinstance(v, float) and not math.isfinite(v):
                fail('is not finite')
            if isinstance(v, (int, float)) and not isinstance(v, bool) and (
                    (self.low is not None and v < self.low)
                    or (self.high is not None and v > self.high)):
                fail('is out of range')
        if self.choices and value not in self.choices:
            fail('is not one of the choices')
        return value


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _floats_where_floats(default: Any, value: Any) -> Any:
    """An int given for a float (alone or in a list of floats) as the float it means."""
    if isinstance(default, float) and _is_int(value):
        return float(value)
    if isinstance(default, (list, tuple)) and default and isinstance(default[0], float) \
            and isinstance(value, (list, tuple)):
        return [float(v) if _is_int(v) else v for v in value]
    return value


def _same_type(default: Any, value: Any) -> bool:
    if isinstance(default, bool) or isinstance(value, bool):
        return isinstance(default, bool) and isinstance(value, bool)
    if isinstance(default, (list, tuple)):
        if not isinstance(value, (list, tuple)):
            return False
        return not (default and value) or all(_same_type(default[0], v) for v in value)
    if isinstance(default, float):
        return isinstance(value, (int, float))
    return isinstance(value, type(default))


def _type_name(default: Any) -> str:
    if isinstance(default, (list, tuple)):
        return f'a list of {_type_name(default[0]) if default else "values"}'
    return {bool: 'a boolean', int: 'an integer', float: 'a number', str: 'a string'}.get(
        type(default), type(default).__name__)


def defaults(schema: Iterable[Param]) -> dict[str, Any]:
    """{name: default} of a schema."""
    return {p.name: p.default for p in schema}


def check_overrides(node: str, schema: Iterable[Param], given: Mapping[str, Any]) -> dict:
    """Overrides checked against a schema: unknown names (listing the known ones) and bad
    values raise ValueError; returns them with ints made floats where the default is one."""
    by_name = {p.name: p for p in schema}
    unknown = sorted(set(given) - set(by_name))
    if unknown:
        raise ValueError(f'{node}: unknown parameter(s) {", ".join(unknown)}; known: '
                         f'{", ".join(sorted(by_name))}')
    return {name: by_name[name].check(node, value) for name, value in given.items()}


# A parameter whose default is the node's packaged YAML (its schema takes it from there:
# xytable_control.schemas.schema_of).
FROM_YAML = None

# The sample rate, declared by every node of a run from this one parameter: its range is
# checked here (Param.check), and a run refuses nodes that disagree (xytable_bringup.graph.run).
SAMPLE_RATE = Param('sample_rate_hz', DEFAULT_SAMPLE_RATE_HZ,
                    'sample rate, the same in every node of a run [Hz]', SAMPLE_RATE_MIN_HZ,
                    SAMPLE_RATE_MAX_HZ)


def sample_period_s(rate_hz: float) -> float:
    """The sample period of a sample rate [s]: the one place the rate is turned into it."""
    return 1.0 / float(rate_hz)


def sample_rate_refusal(rate_hz: float) -> str | None:
    """Why a command's ``--sample-rate`` is refused (SAMPLE_RATE's range), or None."""
    try:
        SAMPLE_RATE.check('--sample-rate', float(rate_hz))
    except ValueError:
        return (f'--sample-rate {rate_hz:g}: allowed {SAMPLE_RATE.low:g} .. '
                f'{SAMPLE_RATE.high:g} Hz')
    return None


# The hardware contract's parameters, the same for the emulator and the driver.
HARDWARE_PARAMS: list[Param] = [
    Param('clock_mode', 'lockstep', 'lockstep | realtime', choices=('lockstep', 'realtime')),
    SAMPLE_RATE,
    Param('max_samples', 0, 'stop after this many samples (0: at the run end the controller '
          'says on table/run_end, else never)', 0, 2**40),
    Param('setpoint_timeout_s', 0.05, 'realtime watchdog: no valid setpoint for this long -> '
          'fault [s]', 0.001, 10.0),
    Param('lockstep_timeout_s', 2.0, 'lockstep: controller silence before a fault (wall) [s]',
          0.05, 600.0),
    Param('required_subscribers', 1, 'subscribers on table/encoder needed to start', 0, 64),
    Param('commander_listens', True, 'the start also waits for the commander (the one '
          'setpoint publisher) to subscribe to table/encoder itself, so that another '
          'subscriber cannot stand in for it; false when a relay publishes the commander\'s '
          'setpoints (the fault injector)'),
    Param('wait_for_subscribers', [''], 'extra start condition: "topic=count" entries, e.g. '
          '"controller/state=1"'),
    Param('start_timeout_s', 30.0, 'give up waiting for subscribers after [s]', 0.1, 3600.0),
    Param('frame_id', 'xytable', 'frame_id of the published headers'),
    Param('diagnostics_period_s', 1.0, '/diagnostics period [s]', 0.05, 60.0),
    Param('recorder_lag_limit', 0, 'wait for the recorder to be ready before sampling; in '
          'lockstep stay at most this many samples ahead of it (0: do not wait for it) '
          '[samples]', 0, 1_000_000),
    Param('recorder_timeout_s', 30.0, 'lockstep: give up waiting for a silent recorder after '
          'this long (wall) [s]', 0.1, 3600.0),
    Param('autostart', True, 'managed (lifecycle) node: configure and activate itself at '
          'start-up (false: it waits unconfigured for a lifecycle manager, ros2 lifecycle set '
          'or the launch file)'),
]
