"""The typed parameter schemas of the control nodes (pure: no rclpy): each node's specs
(:mod:`xytable_control.settings`, :mod:`xytable_control.identify_settings`) with the packaged
defaults, which fix the types, as :class:`xytable_contract.params.Param` lists."""
from __future__ import annotations

from dataclasses import replace
from typing import Any, Mapping

from xytable_contract.params import FROM_YAML, Param

from xytable_control.compiled import default_engine, ENGINES
from xytable_control.settings import (CONTROLLER_CORE_PARAMS, default_controller_params,
                                      default_trajectory_params, TRAJECTORY_CORE_PARAMS)


# The controller node's own parameters (beside the core's CONTROLLER_CORE_PARAMS).
CONTROLLER_NODE_PARAMS: list[Param] = [
    Param('frame_id', 'xytable', 'frame_id of published headers'),
    Param('engine', default_engine(), 'the per-sample arithmetic: compiled (numba kernels, '
          'bit-identical to python; the default where numba is present) | python (the '
          'reference cores)', choices=ENGINES),
    Param('reference_horizon_s', 1.0, 'ask the trajectory for the reference this far ahead [s]',
          0.05, 600.0),
    Param('hardware_timeout_s', 1.0, 'no encoder sample for this long (wall) -> report [s]',
          0.01, 600.0),
    Param('rejoin_time_s', 0.5, 'after the hardware held zero current (a fault reset, a '
          'deactivate -> activate): the offset from the table\'s state to the reference fades '
          'out over at least this long (rejoin.py) [s]', 0.05, 60.0),
    Param('rejoin_acceleration_mps2', 0.5, 'the re-entry adds at most this acceleration to '
          'the reference\'s (it takes longer for a larger offset) [m/s^2]', 0.01, 20.0),
    Param('standard_rate_hz', 50.0, 'rate of the standard topics joint_states, table/position '
          'and trajectory/reference_point: every round(sample_rate_hz / this)-th sample (0: '
          'off) [Hz]', 0.0, 2000.0),
]


def schema_of(params: list[Param], defaults: Mapping[str, Any]) -> list[Param]:
    """A node's typed schema: its parameters with the packaged defaults where they take
    theirs from the YAML (FROM_YAML; the YAML's value fixes the type), and the packaged value
    of a parameter that has a default of its own (SAMPLE_RATE) over it."""
    return [replace(p, default=defaults[p.name]) if p.default is FROM_YAML or p.name in defaults
            else p for p in params]


def controller_schema() -> list[Param]:
    """Every parameter of the controller node."""
    return schema_of(CONTROLLER_CORE_PARAMS, default_controller_params()) + CONTROLLER_NODE_PARAMS


# The trajectory node's own parameters (beside the task's TRAJECTORY_CORE_PARAMS).
TRAJECTORY_NODE_PARAMS: list[Param] = [
    Param('frame_id', 'xytable', 'frame_id of the reference path (trajectory/path)'),
    Param('path_poses_max', 1000, 'trajectory/path: at most this many poses of the reference '
          '(every n-th sample) [-]', 2, 1_000_000),
]


def trajectory_schema() -> list[Param]:
    """Every parameter of the trajectory node."""
    return schema_of(TRAJECTORY_CORE_PARAMS, default_trajectory_params()) + TRAJECTORY_NODE_PARAMS
