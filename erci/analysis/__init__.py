"""Analysis of run directories: metrics per run, Tables 1-3, statistics and figures.

Reads only files on disk (``episodes.csv``, ``config.yaml``, ``summary.json``); imports
no torch and no environment, so tables can be rebuilt anywhere.
"""
