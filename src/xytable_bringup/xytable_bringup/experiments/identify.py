"""``./xytable identify``: the friction identification experiment through the node graph.

The identification node takes the controller's place (no trajectory); the hardware (emulator,
or driver and board), the recorder and the supervisor are those of ``./xytable run``. The
experiment's length in samples is known in advance and is the hardware's run length. From the
bag it writes the controller's ``nominal:`` block with 95 % intervals (``--out FILE``) and a
report beside it (``FILE`` stem + ``.md``, force-velocity plot, periodogram).
"""
from __future__ import annotations


from xytable_contract import topics as T
from xytable_control.identification import total_samples
from xytable_bag.params import RECORDER_PARAMS
from xytable_control.identify_settings import (default_identify_params, experiment_from_params,
                                               identify_schema)
from xytable_contract.codes import IDENTIFY_NODE

from xytable_bringup.graph import run as R

# What the hardware waits for before sampling: the recorder's subscriptions (no reference).
IDENTIFY_READY = {T.absolute(T.TRUTH_TOPIC): 1, T.absolute(T.CONTROLLER_STATE_TOPIC): 1,
                  T.absolute(T.SETPOINT_TOPIC): 2, T.CLOCK_TOPIC: 1, T.DIAGNOSTICS_TOPIC: 2}


def prepare_identify(spec: R.RunSpec, axes: str) -> R.PreparedRun:
    """Parameters of every node of the identification experiment, validated in-process."""
    return prepare_experiment(spec, axes, IDENTIFY_NODE, default_identify_params(),
                              identify_schema(), lambda p: total_samples(experiment_from_params(p)),
                              'identify', 'identify')


def prepare_experiment(spec: R.RunSpec, axes: str, node: str, defaults: dict, schema: list,
                       length, label: str, set_prefix: str) -> R.PreparedRun:
    """An experiment node in the controller's place (identification, frequency response):
    every node's parameters, validated in-process; ``length(params)`` is its length in
    samples (the hardware's run end)."""
    R.check_spec(spec)
    idn = dict(defaults)
    idn.update(sample_rate_hz=spec.sample_rate_hz, clock_mode=spec.clock_mode, axes=axes)
    sim = R.hardware_params(spec, IDENTIFY_READY)
    rec = R.recorder_params(spec, [t for t in R.RUN_TOPICS if t != T.REFERENCE_TOPIC], 0.5)
    rec['topics'] = [t for t in T.RIG_TOPIC_TYPES if t != T.absolute(T.REFERENCE_TOPIC)]
    try:
        sets = R.parse_sets(spec.sets)
        schemas = {R.HARDWARE_NODE: R.hardware_schema(spec), node: schema,
                   R.RECORDER_NODE: RECORDER_PARAMS}
        sets = R.check_sets(sets, schemas, f'the {label} graph (hw_sim, {set_prefix}, recorder)',
                            './xytable run')
        idn.update(sets.get(node, {}))
        sim.update(sets.get(R.HARDWARE_NODE, {}))
        rec.update(sets.get(R.RECORDER_NODE, {}))
        if float(idn['sample_rate_hz']) != float(sim['sample_rate_hz']):
            raise ValueError('sample_rate_hz differs between the nodes; use --sample-rate')
        n = length(idn)
        R.validate_hardware(spec, sim)
    except (ValueError, OSError, KeyError) as exc:
        raise R.RunError(f'configuration refused: {exc}', R.EXIT_CONFIG) from None
    bag = R.new_bag(spec, f'{label}_{axes}_s{spec.seed}')
    params = {R.HARDWARE_NODE: sim, node: idn, R.RECORDER_NODE: rec}
    info = {'scenario': label, 'axes': axes, 'seed': spec.seed,
            'clock_mode': spec.clock_mode, 'sample_rate_hz': spec.sample_rate_hz,
            'project_version': R.VERSION, 'sets': list(spec.sets), 'ripple': spec.ripple,
            'total_samples': n, 'hardware': spec.hardware, 'plant': spec.plant,
            'parameters': params}
    return R.PreparedRun(spec, params, bag, n, info)


def identify(spec: R.RunSpec, axes: str, out_file: str | None, say=print) -> int:
    """Run the experiment, analyse its bag, write FILE and the report; the exit code."""
    from xytable_analysis.identify_report import identify_bag, write_outputs
    prep = prepare_identify(spec, axes)
    from xytable_bringup.graph.supervisor import execute
    code = execute(prep)
    if code != 0:
        return code
    result = identify_bag(prep.bag)
    out = out_file or prep.bag + '_nominal.yaml'
    written = write_outputs(result, out)
    say(result.table())
    say(f'bag: {prep.bag}')
    for path in written:
        say(f'wrote {path}')
    return 0
