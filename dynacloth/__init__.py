"""dynacloth: dynamic cloth manipulation tasks on MuJoCo flex cloth, as Gymnasium goal environments."""

import os as _os

# MuJoCo reads MUJOCO_GL when it is first imported, so the headless default must be set before that.
if "MUJOCO_GL" not in _os.environ and not _os.environ.get("DISPLAY"):
    _os.environ["MUJOCO_GL"] = "egl"

__version__ = "0.1.0"

from dynacloth.envs.registration import register_all as _register_all

_register_all()
