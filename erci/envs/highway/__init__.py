"""Exact speed-ups of highway-env (issue 29): the library's numbers, bit for bit, faster.

``road`` memoises the road's vehicle queries, ``network`` the lane network's geometry,
``obs`` the observations; ``erci.envs.make.make_env`` installs them (``exact_speedups``).
"""
