"""Stage 2 of the causal module: a table of variables -> GFCI PAG -> one DAG.

``graph`` holds the edge types, ``ges`` / ``gfci`` / ``fci_rules`` / ``endpoints`` build the
PAG as Tetrad's GFci does (docs/gfci.md), ``pag`` resolves it into a DAG, recording the
rule that oriented each edge.
"""
