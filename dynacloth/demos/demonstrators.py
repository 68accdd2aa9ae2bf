"""The scripted demonstrator of each task: its reference motion, optionally randomised as in Table 1."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from dynacloth.demos.motions import ScriptedMotion, reference_motion
from dynacloth.demos.randomisation import MotionRandomisation, randomise

MotionFactory = Callable[[np.random.Generator], ScriptedMotion]
"""Builds one episode's motion; randomised demonstrators draw their perturbation from the generator."""


def scripted_demonstrator(
    task: str,
    randomisation: MotionRandomisation | str = "none",
    max_speed: float = 2.0,
    motion: str = "swing",
) -> MotionFactory:
    """A factory of the task's demonstrator motions.

    ``task`` is a command-line name such as ``sideways-fold`` (the latest environment version) or a
    Gymnasium id such as ``dynacloth/SidewaysFold-v0`` (that version's demonstrator).

    The demonstrator is the task's reference motion named ``motion`` (by default its swing, the slow carry
    for the static Diagonal Folding), with ``randomisation`` (a MotionRandomisation or just its mode
    name) applied afresh in every episode.
    """
    try:
        reference = reference_motion(task, motion)
    except ValueError as error:
        raise ValueError(f"no scripted demonstrator for task {task!r}: {error}") from None
    if isinstance(randomisation, str):
        randomisation = MotionRandomisation(mode=randomisation)

    def make(rng: np.random.Generator) -> ScriptedMotion:
        motion = reference()
        if randomisation.mode == "none":
            return motion
        return randomise(motion, randomisation, rng, max_speed=max_speed)

    return make
