# ERCI read as closely to the paper's words as its open steps allow (docs/causal.md,
# "Readings", where each choice is argued from a quoted sentence). Every value differs
# from buffer=erci only where the text says more than the committed reading does.
# The run directory is <algo>-erci/, as ERCI's: give it its own results_dir.
defaults:
  - erci
  - _self_

# "the module processes the data, updates the main pool with causal weights": one softmax
# over the strengths of the data an analysis processed
weight_scope: refresh
# "This buffer synchronizes and updates with the main experience replay buffer"
analyse_warmup: true
# "identifying TSCFs that enhance rewards and focusing on sampling experiences based on them"
signed_strength: true
# "a sum-tree structure ... enabling efficient weighted random sampling": i.i.d. draws
stratified: false
