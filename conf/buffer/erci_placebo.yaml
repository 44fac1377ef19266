# The placebo control of ERCI (issue 13): the same pipeline, but the strengths are
# deranged across TSCFs before they become weights, so the weight distribution keeps its
# shape while the causal information is destroyed. Runs go to <algo>-erci_placebo/.
defaults:
  - erci
  - _self_

strengths: shuffled
