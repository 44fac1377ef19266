# Classic experience replay: uniform sampling from a ring buffer.
defaults:
  - base_buffer
  - _self_

name: uniform
capacity: 1000000
