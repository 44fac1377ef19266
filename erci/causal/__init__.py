"""The ERCI causal module: episodes -> TSCFs -> GFCI PAG -> DAG -> causal strengths.

It knows nothing of RL: it takes action time series with returns (or any table of
variables) and returns factors, graphs and strengths. ``erci.causal.provider`` adapts it
to the replay's strength-provider interface.
"""
