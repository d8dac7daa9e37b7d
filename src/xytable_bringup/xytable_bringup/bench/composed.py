"""The bench's two ratios of the composed rig at 1 kHz, in interleaved rounds: lockstep samples
per second against the ping-pong of two nodes in one process, and the controller's handling
of a sample with the compiled engine against the python engine.

Each round measures the in-process ping-pong, the composed run (the default engines) and the
same run with the controller's python engine, back to back, so that each ratio is of figures
taken within a minute of one another: this host's speed drifts by up to a factor of two over
minutes (a pure-Python loop here took 0.07-0.15 s within one minute), and figures measured
minutes apart carried that drift into their ratio. A ratio is the median of its rounds'; the
figures beside it are those of the round it comes from, so that ratio = figure / figure.
"""
from __future__ import annotations

from xytable_bringup.bench.machine import pingpong_inprocess
from xytable_bringup.bench.runs import graph_run, RunLog

ROUNDS = 3


def lockstep_keys(res: dict, k: str, g: dict, rate: float, pp_steps: float,
                  inprocess_steps: float | None) -> None:
    """A lockstep run's figures under ``lockstep_*_{k}``; its ratio to the two-process
    ping-pong, and to the in-process one where given (a composed run)."""
    res[f'lockstep_samples_per_s_{k}'] = g['samples_per_s']
    res[f'lockstep_rtf_{k}'] = g['rtf']
    res[f'lockstep_ratio_{k}'] = g['samples_per_s'] / pp_steps
    if inprocess_steps:        # read against the ceiling of one process
        res[f'lockstep_inprocess_ratio_{k}'] = g['samples_per_s'] / inprocess_steps
    res[f'lockstep_handling_p50_us_{k}'] = g['handling_p50_us']
    res[f'lockstep_update_p50_us_{k}'] = g['update_p50_us']
    res[f'lockstep_messages_per_s_{k}'] = g['messages_per_s']
    res[f'lockstep_lost_samples_{k}'] = g['lost_encoder_samples']
    res[f'lockstep_cpu_percent_{k}'] = g['cpu_percent']
    # the whole command, start-up, end and the printed analysis included
    res[f'lockstep_command_rtf_{k}'] = g['samples'] / rate / g['command_s']


def _round(r: int, env: dict, out_dir: str, quick: bool, log, runs: RunLog) -> dict | None:
    """One round: the in-process ping-pong, then the composed run with each controller
    engine; None when a run failed (its row in ``runs`` says why)."""
    cycles = 1 if quick else 3
    log(f'[xytable] bench: round {r + 1}: ping-pong in one process, lockstep 1khz composed '
        '(compiled, then python) ...')
    pp_in = pingpong_inprocess(env, 2000 if quick else 5000)
    name = f'lockstep_1khz_composed_round{r + 1}'
    g = runs.attempt(name, lambda: graph_run(env, out_dir, name, 1000.0, cycles, 'lockstep',
                                             compose=True))
    name_py = f'lockstep_1khz_composed_python_round{r + 1}'
    gp = runs.attempt(name_py, lambda: graph_run(env, out_dir, name_py, 1000.0, cycles,
                                                 'lockstep', compose=True,
                                                 sets=('controller.engine=python',)))
    if g is None or gp is None:
        return None
    return {'pingpong': pp_in, 'compiled': g, 'python': gp,
            'ratio': g['samples_per_s'] / pp_in['pingpong_inprocess_steps_per_s'],
            'handling_ratio': g['handling_p50_us'] / gp['handling_p50_us']}


def composed_rounds(res: dict, env: dict, out_dir: str, pp_steps: float, quick: bool, log,
                    runs: RunLog) -> None:
    """The rounds, and their medians into the results (the in-process ping-pong's keys, the
    1 kHz composed lockstep's, the controller's handling with each engine)."""
    rounds = [r for r in (_round(i, env, out_dir, quick, log, runs)
                          for i in range(1 if quick else ROUNDS)) if r is not None]
    if not rounds:
        return
    res['composed_rounds'] = [
        {'pingpong_inprocess_steps_per_s': r['pingpong']['pingpong_inprocess_steps_per_s'],
         'lockstep_samples_per_s': r['compiled']['samples_per_s'], 'ratio': r['ratio'],
         'handling_p50_us_compiled': r['compiled']['handling_p50_us'],
         'handling_p50_us_python': r['python']['handling_p50_us'],
         'handling_ratio': r['handling_ratio']} for r in rounds]
    mid = _median_round(rounds, 'ratio')
    res.update(mid['pingpong'])
    lockstep_keys(res, '1khz_composed', mid['compiled'], 1000.0, pp_steps,
                  mid['pingpong']['pingpong_inprocess_steps_per_s'])
    res['lockstep_inprocess_ratio_1khz_composed'] = mid['ratio']
    hand = _median_round(rounds, 'handling_ratio')
    g, gp = hand['compiled'], hand['python']
    res['controller_handling_p50_us_compiled'] = g['handling_p50_us']
    res['controller_handling_p50_us_python'] = gp['handling_p50_us']
    res['controller_handling_ratio'] = hand['handling_ratio']
    res['controller_update_in_node_p50_us_compiled'] = g['update_p50_us']
    res['controller_update_in_node_p50_us_python'] = gp['update_p50_us']
    res['lockstep_samples_per_s_1khz_composed_python'] = gp['samples_per_s']


def _median_round(rounds: list[dict], key: str) -> dict:
    """The round whose ``key`` is the median (the lower middle one of an even number)."""
    return sorted(rounds, key=lambda r: r[key])[(len(rounds) - 1) // 2]
