"""Compile (or load from numba's cache) the kernels the nodes run, right after a build
(``tools/bootstrap.sh``), so that no node start pays it: the controller's compiled engine
(compiled_kernels), its nominal sample (sample_kernel) and the trajectory's chunks
(trajectory_kernel). Compiled from nothing, they take ~10 s here; loaded, well under 1 s. A
node still measures and reports its own first call (its log: ``engine compiled: first call``).
"""
from __future__ import annotations

import sys
import time


def warm() -> float:
    """Every node kernel called once, as the nodes call them; seconds taken (0: no numba)."""
    from xytable_control.compiled import CompiledController, numba_available
    if not numba_available():
        return 0.0
    import numpy as np
    from xytable_control.fast_sample import NominalPath
    from xytable_control.settings import controller_config_from_params, default_controller_params
    from xytable_control.trajectory import TrajectoryParams
    from xytable_control.trajectory_kernel import pack_params, reference_rows
    t0 = time.perf_counter()
    core = CompiledController(controller_config_from_params(default_controller_params()))
    NominalPath(core, 'xytable', 1000)
    rows = [np.empty((2, 2)) for _ in range(3)] + [np.empty(2, np.int64) for _ in range(2)]
    reference_rows(pack_params(TrajectoryParams()), 0, 0.001, *rows)
    return time.perf_counter() - t0


def main() -> int:
    """``python -m xytable_control.warm_kernels``."""
    took = warm()
    print(f'[xytable] numba kernels of the nodes compiled or loaded in {took:.1f} s',
          file=sys.stderr)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
