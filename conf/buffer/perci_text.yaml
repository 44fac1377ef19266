# PERCI read as closely to the paper's words as its open steps allow (docs/causal.md,
# "Readings"): erci_text's choices plus the paper's RQ3 mixing. The run directory is
# <algo>-perci/, as PERCI's: give it its own results_dir.
defaults:
  - perci
  - _self_

weight_scope: refresh
analyse_warmup: true
signed_strength: true
stratified: false
# "whenever the causal weights are updated, they are normalized and then linearly combined
# with the corresponding TD errors at the same position. The combined values serve as the
# leaf nodes of the causal replay weight tree"
perci_mix: dilute
