"""The DDPG(+HER)(+demos) agent: config, networks, normaliser, losses (torch; no MuJoCo)."""

from dynacloth.agents.agent import DDPGAgent, EnvDims, UpdateStats
from dynacloth.agents.config import METHODS, DDPGConfig

__all__ = ["METHODS", "DDPGAgent", "DDPGConfig", "EnvDims", "UpdateStats"]
