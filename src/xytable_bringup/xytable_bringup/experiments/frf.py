"""``./xytable frf``: the frequency-response measurement of a rig's onboarding, through the
node graph.

The FRF node (xytable_control/frf_experiment.py, run by the identification node's
``FrfNode``) takes the controller's place: constant-velocity strokes under a stabilising PD
loop, with a multisine force added at the DA input. The hardware (emulator, or driver and
board), the recorder and the supervisor are those of ``./xytable run``. From the bag it writes
Bode plots, the fitted model, and the loop margins of the controller as configured (the
packaged controller.yaml, with ``--set controller.*`` over it) to ``--out DIR``
(xytable_analysis/frf.py, frf_report.py).
"""
from __future__ import annotations

import os

from xytable_contract.codes import FRF_NODE
from xytable_control.frf_experiment import total_samples
from xytable_control.identify_settings import default_frf_params, frf_from_params, frf_schema

from xytable_bringup.graph import run as R
from xytable_bringup.experiments.identify import prepare_experiment


def split_controller_sets(sets: list[str]) -> tuple[list[str], dict]:
    """The ``controller.*`` items (the controller the margins are for) and the rest."""
    from xytable_bringup.graph.run_params import parse_sets
    rest, ctl = [], []
    for item in sets:
        (ctl if item.split('.', 1)[0] in ('controller', R.CONTROLLER_NODE) else rest).append(item)
    return rest, parse_sets(ctl).get(R.CONTROLLER_NODE, {})


def controller_for_margins(overrides: dict, sample_rate_hz: float):
    """The controller configuration the margins are computed for (ControllerConfig)."""
    from xytable_contract.params import check_overrides
    from xytable_control.schemas import controller_schema
    from xytable_control.settings import controller_config_from_params, default_controller_params
    p = default_controller_params()
    p.update(check_overrides(R.CONTROLLER_NODE, controller_schema(), overrides))
    p['sample_rate_hz'] = sample_rate_hz
    return controller_config_from_params(p)


def frf(spec: R.RunSpec, axes: str, out_dir: str | None, command: str, say=print) -> int:
    """Run the experiment, analyse its bag, write the report; the exit code."""
    from xytable_analysis.frf import measure_bag
    from xytable_analysis.frf_report import analyse_axis, configured_plant, write_report
    from xytable_bringup.graph.supervisor import execute
    sets, ctl_overrides = split_controller_sets(spec.sets)
    spec.sets = sets
    try:
        controller = controller_for_margins(ctl_overrides, spec.sample_rate_hz)
    except ValueError as exc:
        raise R.RunError(f'configuration refused: {exc}', R.EXIT_CONFIG) from None
    prep = prepare_experiment(spec, axes, FRF_NODE, default_frf_params(), frf_schema(),
                              lambda p: total_samples(frf_from_params(p)), 'frf', 'frf')
    code = execute(prep)
    if code != 0:
        return code
    results, _params = measure_bag(prep.bag)
    hw = {} if spec.port else prep.params[R.HARDWARE_NODE]    # a real board: no known plant
    analyses = [analyse_axis(r, configured_plant(hw, r.axis), controller) for r in results]
    meta = {'command': command, 'bag': prep.bag, 'hardware': spec.hardware, 'plant': spec.plant,
            'clock_mode': spec.clock_mode, 'sample_rate_hz': spec.sample_rate_hz,
            'controller_sets': ctl_overrides}
    out = out_dir or prep.bag + '_frf'
    written = write_report(analyses, meta, results, out)
    for a in analyses:
        say(summary_line(a))
    say(f'bag: {prep.bag}')
    for path in written:
        say(f'wrote {path}')
    failed = [a for a in analyses if a.get('check', {}).get('verdict') == 'not met']
    return 3 if failed else 0


def summary_line(a: dict) -> str:
    """One axis' result as printed."""
    parts = [f'axis {a["axis"]}: {a["coherent_lines"]}/{a["lines"]} coherent lines']
    tm = a.get('two_mass_fit')
    if tm:
        parts.append(f'resonance {tm["resonance_hz"]:.2f} Hz, damping ratio '
                     f'{tm["damping_ratio"]:.3f}, mass {tm["mass_kg"]:.2f} kg')
    else:
        rg = a['rigid_fit']
        parts.append(f'rigid: mass {rg["mass_kg"]:.2f} kg, viscous {rg["viscous_nspm"]:.2f} N s/m')
    m = a['margins']['as configured']
    pm = m['phase_margin_deg']
    parts.append(f'crossover {m["crossover_hz"] or float("nan"):.2f} Hz, phase margin '
                 f'{pm if pm is not None else float("nan"):.1f}°, modulus margin '
                 f'{m["modulus_margin"]:.2f}')
    check = a.get('check')
    if check:
        parts.append(f'against the configured plant: {check["verdict"]}')
    return '; '.join(parts)
