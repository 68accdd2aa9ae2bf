"""Every hyperparameter of a DDPG(+HER)(+demos) run, in one typed, validated dataclass.

Defaults follow the authors' agent code (``jangirrishabh/Overcoming-exploration-from-demos``, branch
``sofaEnv``), which has two states: an early one (Nov 2018) and the branch head (May 2019). Where they
differ, the field's docstring says which one is used and why.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from dataclasses import dataclass
from typing import Any

from dynacloth.agents.precision import PRECISIONS
from dynacloth.replay.her import future_probability

METHODS: tuple[str, ...] = ("ddpg", "ddpg-her", "ddpg-demo", "ddpg-demo-her")
DEVICES: tuple[str, ...] = ("cpu", "cuda", "auto")
BACKENDS: tuple[str, ...] = ("cpu", "warp")


@dataclass(frozen=True)
class DDPGConfig:
    """Hyperparameters of the agent, its replay and its training schedule."""

    method: str = "ddpg-demo-her"
    """One of ``ddpg``, ``ddpg-her``, ``ddpg-demo``, ``ddpg-demo-her``: which of HER and demos are on."""
    seed: int = 0
    """Run seed: network init, exploration, replay sampling and every episode's env reset seed."""

    hidden_layers: int = 4
    """Hidden layers of actor and critic. Branch head (early code: 3); the paper says "4 layered"."""
    hidden_units: int = 256
    """Units per hidden layer (both code states)."""
    actor_lr: float = 1e-3
    """Adam step size of the actor. Early code (head: 1e-5): 1e-5 moves a 4 x 256 net very little in a
    50-epoch (40 000-update) budget; 1e-3 is the HER/Overcoming-exploration default."""
    critic_lr: float = 1e-3
    """Adam step size of the critic, chosen as actor_lr."""
    gamma: float = 0.98
    """Discount. Branch head (early code: 0.99); also the usual HER value, matching the head's schedule."""
    polyak: float = 0.8
    """Weight on the *target* network in target <- polyak * target + (1 - polyak) * online (baselines'
    convention; SB3's tau is 1 - polyak). The authors use 0.8 in both code states (baselines: 0.95)."""
    max_u: float = 1.0
    """Action bound: actor outputs max_u * tanh(.), the critic sees action / max_u."""
    action_l2: float = 1.0
    """Weight of the mean squared (normalised) action penalty inside the actor loss."""
    penalise_grip: bool = True
    """Whether the action penalty covers the grip command too (the authors' code penalises every action
    dimension). A grip closes when its command is > 0, so the penalty pulls it toward the threshold
    where it flips; False leaves the grip out (its column counts as 0 in the penalty's mean)."""
    clip_return: bool = True
    """Clip TD targets to [-1 / (1 - gamma), 0], the range of returns of 0/-1 rewards."""

    clip_obs: float = 200.0
    """Raw observations and goals are clipped to [-clip_obs, clip_obs] before normalising."""
    norm_eps: float = 0.01
    """Lower bound on the normaliser's standard deviation."""
    norm_clip: float = 5.0
    """Normalised inputs are clipped to [-norm_clip, norm_clip]."""

    buffer_size: int = 1_000_000
    """Replay capacity in transitions (whole episodes of T steps are kept)."""
    replay_k: int = 4
    """HER "future" goals per real goal; a share 1 - 1 / (1 + k) of sampled goals is relabelled."""
    batch_size: int = 1024
    """Transitions per update, demonstration rows included."""
    demo_batch_size: int = 128
    """Of those, rows drawn from the demonstration buffer (1/8 of the batch) when demos are on."""
    lambda1: float | None = None
    """Weight of the Q term and action penalty in the actor loss; None: 0.001 with demos, 1 without."""
    lambda2: float | None = None
    """Weight of the behaviour-cloning sum in the actor loss; None: 0.0078 with demos, 0 without."""
    q_filter: bool = True
    """Clone a demo action only where the critic rates it above the policy's action."""

    # Beyond the paper: named options, all off by default (the paper's agent).
    critic_layer_norm: bool = False
    """A LayerNorm (with its gain and bias) after each hidden layer of the critic, before the ReLU; it
    bounds the features that a bootstrapped target is fitted to, a known cure for critics that drift."""
    target_policy_noise: float = 0.0
    """TD3's target-policy smoothing: std, as a fraction of max_u, of Gaussian noise added to the target
    actor's action in the TD target (then clipped to the action range), so the critic is fitted to an
    average over nearby actions rather than to a sharp peak the actor may exploit. 0: none (the paper)."""
    target_noise_clip: float = 0.5
    """That noise is clipped to +- this fraction of max_u (TD3's 0.5)."""
    n_step: int = 1
    """Steps of real (HER-relabelled) reward before the TD target bootstraps: r_t + ... +
    gamma^(m-1) r_{t+m-1} + gamma^m Q'(o_{t+m}), m = min(n_step, steps left). Sparse rewards spread n
    times as far per update; the steps were taken by older policies and nothing corrects for it, so the
    target is biased towards their returns. 1: one-step returns (the paper)."""

    random_eps: float = 0.1
    """Probability of replacing a training action by a uniform random one. Branch head (early code: 0.3).
    A random action also draws the grip at random, so at 0.3 a held corner is dropped every few steps
    and training episodes almost never finish a fold; on DiagonalFold (seed 0, paper config) test success
    first reached 0.8 at epoch 5 with 0.1 / 0.1, against epoch 19 with 0.3 / 0.2."""
    noise_eps: float = 0.1
    """Std of the Gaussian action noise, as a fraction of max_u. Branch head (early code: 0.2), as
    random_eps."""

    n_epochs: int = 50
    """Training epochs."""
    n_cycles: int = 20
    """Cycles per epoch; each collects n_rollout_envs episodes, then trains."""
    n_batches: int = 40
    """Updates per cycle; the target networks are moved once after them."""
    n_rollout_envs: int = 1
    """Training episodes collected side by side per cycle (the authors' rollout batch: 1)."""
    n_test_rollouts: int = 10
    """Noise-free test episodes at the end of each epoch; test success is read at their final step."""
    n_test_envs: int = 2
    """Test episodes played side by side, one thread each (MuJoCo steps without the GIL). Only the
    end-of-epoch test is affected: what is learnt does not depend on it."""
    overlap_collection: bool = True
    """Play cycle c + 1's training episodes while cycle c's updates run, in a child process (on the
    other core), with a copy of the policy (actor and normalisers) taken when cycle c's updates start.
    So those episodes are played by a policy one cycle older than in the serial schedule (False), the
    authors'. Deterministic either way: the copy is taken at a fixed point of the schedule, exploration
    noise has its own generator, and episodes enter the replay buffer and the normalisers in cycle
    order, after the updates they overlapped."""
    n_collectors: int = 1
    """With overlap_collection, how many child processes play training episodes. With k > 1, cycle c + k's
    episodes are started while cycle c's updates run, k cycles' episodes are in flight at once (each
    process on a core of its own where there are cores), and the copy of the policy that plays them is
    k cycles older than in the serial schedule. An epoch's first k cycles are played at once by the
    policy its previous epoch left. With k = 1 the exploration noise is one generator passed from
    cycle to cycle; with k > 1 each cycle's noise has a generator of its own, seeded from (seed, cycle),
    so the run is deterministic whatever the timing, but not the k = 1 run."""
    overlap_test: bool = True
    """Play epoch e's test episodes in a child process of their own, on one core (n_test_envs in
    lockstep, stepped one after another), while epoch e + 1 trains, with a copy of the policy and
    critic taken when epoch e ends. What is learnt is the same either way (test episodes feed nothing
    back), and so are the test results and the best policy; only when they are written changes: epoch
    e's progress.csv row and policy files are written during epoch e + 1, and a resume replays a test
    its checkpoint was still waiting for."""
    backend: str = "cpu"
    """Simulation backend of the training and test episodes. ``cpu``: MuJoCo envs (gym.make), one
    thread each. ``warp``: one MuJoCo Warp vector env of n_rollout_envs worlds for training and one of
    n_test_envs for tests, on the learner's ``device`` (cuda: the GPU; cpu: Warp's CPU device, slow, for
    tests); it plays in the learner's process, so overlap_collection must be off. Same episodes but for
    float32 physics."""
    precision: str = "auto"
    """``auto``, ``bf16`` or ``fp32``: the format of the networks' matrix products in the updates.
    ``bf16`` runs the forward and backward passes under bfloat16 autocast; weights, Adam state,
    normalisers, TD targets, losses and the Q-filter comparison stay float32, and acting is float32.
    ``auto`` is bf16 where the device computes it natively (AVX-512 BF16 or AMX on CPU), else fp32;
    params.json records the one that ran."""
    fused_adam: bool = True
    """Adam's single-kernel implementation (same update rule, other rounding): 8 % more bf16 updates
    per second on our CPU (61-65 against 57-58 /s, 4 x 256, batch 1024); no change in fp32."""
    device: str = "cpu"
    """``cpu``, ``cuda`` or ``auto`` (cuda when available). Small MLPs are usually fastest on cpu."""
    torch_threads: int | None = 1
    """torch.set_num_threads(value) before training (None: leave torch's default). With
    overlap_collection, one learner thread and the collector process keep two cores busy; more learner
    threads oversubscribe them. Threads that outnumber the free cores spin in OpenMP and fall off a
    cliff: beside two other single-threaded processes on a 2-core machine, a serial fp32 epoch with
    2 threads took 7.8x as long as with 1 (838 s against 107 s, benchmarks/train_speed.py), while the
    overlapped defaults took 54 s (47.5 s on the idle machine). 1 and 2 threads gave bit-identical
    weights on our machines; other CPUs or BLAS builds may not, so compare runs at one thread count."""

    def __post_init__(self) -> None:
        _check_types(self)
        _check_values(self)

    @property
    def use_her(self) -> bool:
        return self.method.endswith("her")

    @property
    def use_demos(self) -> bool:
        return "demo" in self.method

    @property
    def future_p(self) -> float:
        """Share of relabelled goals in every sampled batch (0 without HER)."""
        return future_probability(self.replay_k) if self.use_her else 0.0

    @property
    def q_weight(self) -> float:
        """lambda1 resolved for the method."""
        if self.lambda1 is not None:
            return self.lambda1
        return 0.001 if self.use_demos else 1.0

    @property
    def bc_weight(self) -> float:
        """lambda2 resolved for the method (always 0 without demos)."""
        if not self.use_demos:
            return 0.0
        return 0.0078 if self.lambda2 is None else self.lambda2

    @property
    def agent_batch_size(self) -> int:
        """Rows drawn from the agent's own buffer in each batch."""
        return self.batch_size - self.demo_batch_size if self.use_demos else self.batch_size

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> DDPGConfig:
        """Inverse of to_dict; unknown keys raise ValueError."""
        known = {field.name for field in dataclasses.fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(f"DDPGConfig has no fields {unknown}")
        return cls(**values)


def parse_overrides(assignments: list[str]) -> dict[str, Any]:
    """``["batch_size=256", "lambda2=none"]`` -> ``{"batch_size": 256, "lambda2": None}``.

    Values are converted to the field's declared type (``none`` for an optional field, ``true``/``false``
    for a boolean); an unknown field or a value of the wrong type raises ValueError naming it.
    """
    hints = typing.get_type_hints(DDPGConfig)
    overrides: dict[str, Any] = {}
    for assignment in assignments:
        name, sep, text = assignment.partition("=")
        name = name.strip().replace("-", "_")
        if not sep or not name:
            raise ValueError(f"config override {assignment!r} is not of the form field=value")
        if name not in hints:
            raise ValueError(f"DDPGConfig has no field {name!r} (override {assignment!r})")
        overrides[name] = _convert(name, text.strip(), _allowed_types(hints[name]))
    return overrides


def _convert(name: str, text: str, allowed: tuple[type, ...]) -> Any:
    if text.lower() == "none" and type(None) in allowed:
        return None
    for kind in allowed:
        if kind is bool:
            if text.lower() in ("true", "false"):
                return text.lower() == "true"
        elif kind in (int, float):
            try:
                return kind(text)
            except ValueError:
                continue
        elif kind is str:
            return text
    names = " or ".join(kind.__name__ for kind in allowed)
    raise ValueError(f"DDPGConfig.{name} must be {names}, got {text!r}")


def _check_types(config: DDPGConfig) -> None:
    hints = typing.get_type_hints(DDPGConfig)
    for field in dataclasses.fields(config):
        value = getattr(config, field.name)
        allowed = _allowed_types(hints[field.name])
        # bool is an int subclass and an int is an acceptable float; neither the other way round.
        ok = any(
            (isinstance(value, kind) and not (kind is int and isinstance(value, bool)))
            or (kind is float and isinstance(value, int) and not isinstance(value, bool))
            for kind in allowed
        )
        if not ok:
            names = " or ".join(kind.__name__ for kind in allowed)
            raise ValueError(f"DDPGConfig.{field.name} must be {names}, got {value!r}")


def _allowed_types(hint: Any) -> tuple[type, ...]:
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        return tuple(typing.get_args(hint))
    return (hint,)


def _require(condition: bool, field: str, rule: str, value: object) -> None:
    if not condition:
        raise ValueError(f"DDPGConfig.{field} must be {rule}, got {value!r}")


def _check_values(c: DDPGConfig) -> None:
    _require(c.method in METHODS, "method", f"one of {list(METHODS)}", c.method)
    _require(c.device in DEVICES, "device", f"one of {list(DEVICES)}", c.device)
    _require(c.backend in BACKENDS, "backend", f"one of {list(BACKENDS)}", c.backend)
    _require(
        c.backend == "cpu" or not c.overlap_collection,
        "overlap_collection",
        "False with backend='warp' (its worlds are stepped in the learner's process)",
        c.overlap_collection,
    )
    _require(
        c.backend == "cpu" or not c.overlap_test,
        "overlap_test",
        "False with backend='warp' (its worlds are stepped in the learner's process)",
        c.overlap_test,
    )
    _require(
        c.n_collectors == 1 or c.overlap_collection,
        "n_collectors",
        "1 without overlap_collection (collector processes play only overlapped cycles)",
        c.n_collectors,
    )
    _require(c.precision in PRECISIONS, "precision", f"one of {list(PRECISIONS)}", c.precision)
    _require(c.seed >= 0, "seed", "non-negative", c.seed)
    for name in (
        "hidden_layers",
        "hidden_units",
        "buffer_size",
        "batch_size",
        "demo_batch_size",
        "n_cycles",
        "n_batches",
        "n_rollout_envs",
        "n_test_rollouts",
        "n_test_envs",
        "n_collectors",
    ):
        _require(getattr(c, name) >= 1, name, "at least 1", getattr(c, name))
    _require(c.n_epochs >= 0, "n_epochs", "non-negative", c.n_epochs)
    _require(c.n_step >= 1, "n_step", "at least 1", c.n_step)
    _require(c.replay_k >= 0, "replay_k", "non-negative", c.replay_k)
    for name in ("actor_lr", "critic_lr", "max_u", "clip_obs", "norm_eps", "norm_clip"):
        value = getattr(c, name)
        _require(math.isfinite(value) and value > 0, name, "a positive finite number", value)
    _require(0.0 < c.gamma < 1.0, "gamma", "in (0, 1)", c.gamma)
    _require(0.0 <= c.polyak <= 1.0, "polyak", "in [0, 1]", c.polyak)
    _require(0.0 <= c.random_eps <= 1.0, "random_eps", "in [0, 1]", c.random_eps)
    for name in ("noise_eps", "action_l2", "target_policy_noise", "target_noise_clip"):
        value = getattr(c, name)
        _require(math.isfinite(value) and value >= 0, name, "a non-negative finite number", value)
    for name in ("lambda1", "lambda2"):
        value = getattr(c, name)
        _require(value is None or (math.isfinite(value) and value >= 0), name, "None or non-negative", value)
    if c.use_demos:
        _require(
            c.demo_batch_size < c.batch_size,
            "demo_batch_size",
            f"smaller than batch_size={c.batch_size} (agent rows are needed too)",
            c.demo_batch_size,
        )
    if c.torch_threads is not None:
        _require(c.torch_threads >= 1, "torch_threads", "None or at least 1", c.torch_threads)
