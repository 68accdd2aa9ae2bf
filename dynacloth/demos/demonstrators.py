"""The scripted demonstrator of each task: its reference motion, optionally randomised as in Table 1."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from dynacloth.demos.motions import REFERENCE_MOTIONS, ScriptedMotion
from dynacloth.demos.randomisation import MotionRandomisation, randomise

MotionFactory = Callable[[np.random.Generator], ScriptedMotion]
"""Builds one episode's motion; randomised demonstrators draw their perturbation from the generator."""


def scripted_demonstrator(
    task: str, randomisation: MotionRandomisation | str = "none", max_speed: float = 2.0
) -> MotionFactory:
    """A factory of the task's demonstrator motions (``task`` is a CLI name such as ``sideways-fold``).

    The demonstrator is the task's reference swing (the slow carry for the static Diagonal Folding), with
    ``randomisation`` (a MotionRandomisation or just its mode name) applied afresh in every episode.
    """
    if task not in REFERENCE_MOTIONS:
        raise ValueError(f"no scripted demonstrator for task {task!r}; known: {sorted(REFERENCE_MOTIONS)}")
    if isinstance(randomisation, str):
        randomisation = MotionRandomisation(mode=randomisation)
    reference = REFERENCE_MOTIONS[task]["swing"]

    def make(rng: np.random.Generator) -> ScriptedMotion:
        motion = reference()
        if randomisation.mode == "none":
            return motion
        return randomise(motion, randomisation, rng, max_speed=max_speed)

    return make
