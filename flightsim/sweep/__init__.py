"""Configuration sweeps: histories or scenarios x configurations x parameter grids, with the fidelity metrics.

:mod:`flightsim.sweep.spec` reads and checks a spec (or builds the thesis
sweep), :mod:`flightsim.sweep.runner` plans the cases in lockstep blocks and
runs them here, in local processes or on a Dask cluster, appending each
finished block's rows to ``results.csv`` (:mod:`flightsim.sweep.results`);
:mod:`flightsim.sweep.task` is what a worker runs. The page is
:mod:`flightsim.fidelity.report`'s. User guide: docs/sweeps.md.
"""
