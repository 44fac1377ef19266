"""Why a run weighted what it weighted: the report of a run's causal analyses
(``python -m erci.explain RUN_DIR``, :mod:`erci.explain.report`), the paper's RQ1
overtaking study (:mod:`erci.explain.overtaking`, :mod:`erci.explain.overtaking_report`)
and the figures both draw (:mod:`erci.explain.figures`: PAG marks, DAG, trajectory)."""
