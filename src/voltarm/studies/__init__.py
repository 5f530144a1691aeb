"""Studies: many runs of one experiment, compared, swept or tuned (``voltarm compare``,
``voltarm sweep``, ``voltarm tune``). :mod:`voltarm.study` and :mod:`voltarm.tune` are their
faces for Python users.

What every study shares:

- :mod:`~voltarm.studies.runner`: one run anywhere, also in a Dask worker (``run_point``), and
  a window of runs in flight on a cluster whose kernels are compiled first;
- :mod:`~voltarm.studies.cluster`: the Dask cluster, local on loopback, quiet;
- :mod:`~voltarm.studies.folder`: a study's folder, fresh or of its kind, never through a link;
- :mod:`~voltarm.studies.identity`: the files an experiment reads, by content;
- :mod:`~voltarm.studies.table`: the rows, their counts by status, markdown and CSV.

Compare and sweep: :mod:`~voltarm.studies.spec` (the YAML specs), :mod:`~voltarm.studies.compare`,
:mod:`~voltarm.studies.sweep`, :mod:`~voltarm.studies.sweep_folder` (a sweep's points on disk)
and :mod:`~voltarm.studies.points` (a grid or a sample, counted without being built).

The tuner: :mod:`~voltarm.studies.tuner` (``tune``) over :mod:`~voltarm.studies.tune_space`
(what is searched), :mod:`~voltarm.studies.tune_scenarios`, :mod:`~voltarm.studies.tune_objective`,
:mod:`~voltarm.studies.tune_journal` (Optuna's journal: opened, checked, repaired),
:mod:`~voltarm.studies.tune_trials` (ask and tell on Dask) and
:mod:`~voltarm.studies.tune_outputs` (``trials.csv``, ``tuned.yaml``, the printed result).

This file imports nothing, so that a module of the package loads only what it needs.
"""
