"""Actor-critic agents (DDPG and TD3) written from scratch in PyTorch."""

from erci.agents.td3 import TD3Agent, UpdateInfo

__all__ = ["TD3Agent", "UpdateInfo"]
