"""The environments of the reproduction: how a run's env config becomes a gymnasium env.

``make`` builds an environment (with the registered ``erci/intersection-v2`` and
highway-env's exact speed-ups, ``highway/``), ``intersection`` holds the destination-arrival
Intersection, and ``SubprocessEnv`` steps an environment in a worker process beside learning.
"""

from erci.envs.make import EnvSpec, SubprocessEnv, env_spec, episode_seed, make_env

__all__ = ["EnvSpec", "SubprocessEnv", "env_spec", "episode_seed", "make_env"]
