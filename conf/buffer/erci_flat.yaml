# The flat control of ERCI: the same pipeline and analyses, but every strength is 0, so the
# causal weights stay equal (each batch element is any stored transition with probability
# 1/N) while ERCI's curriculum mu and its stratified draws from the sum tree remain. It
# separates what the weights do from what ERCI's sampler does without them. Runs go to
# <algo>-erci_flat/.
defaults:
  - erci
  - _self_

strengths: zero
