"""The DDPG(+HER)(+demos) agent (torch; no MuJoCo).

Only the config is re-exported here, so that the CLI can build its parsers without importing torch
(an optional dependency); the agent is ``dynacloth.agents.agent.DDPGAgent``.
"""

from dynacloth.agents.config import METHODS, DDPGConfig

__all__ = ["METHODS", "DDPGConfig"]
