"""Stage 1 of the causal module: action time series -> time-series causal factors (TSCFs).

``ticc_admm`` and ``segment`` cut episodes into TICC segments, ``dtw`` clusters the
segments with DTW k-means into TSCFs.
"""
