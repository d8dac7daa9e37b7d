"""The experiments built on the graph and the engine: identify, frf, reproduce (the paper's
simulation cases; rig: its experiments on the rig plant), study, sweep and its Dask cluster."""
