# Classic experience replay: uniform sampling from a ring buffer.
name: uniform
capacity: 1000000
