"""The collector process plays exactly the episodes the trainer would play itself, and reports its errors."""

import dataclasses
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from dynacloth.training.collector import CollectorProcess, policy_arrays
from dynacloth.training.train import build_trainer
from tests.toy_goal_env import HORIZON, register_toy_env, tiny_config


@pytest.fixture
def trainer():
    config = tiny_config(method="ddpg-her", n_rollout_envs=2, overlap_collection=True)
    envs = [gym.make(register_toy_env()) for _ in range(2)]
    built = build_trainer(config, envs, demos=None)
    built.collect(0)
    built.learn()  # a policy that is not the initial one
    yield built
    built.close()
    for env in envs:
        env.close()


def test_the_collector_plays_the_episodes_the_trainer_would(trainer):
    collector = trainer.start_collectors()[0]
    state = trainer.rngs["explore"].bit_generator.state
    collector.submit(policy_arrays(trainer.agent), trainer.episode_seeds(7), state, HORIZON)
    remote, remote_diverged, remote_state, seconds, cpu_seconds = collector.result()

    local, local_diverged = trainer.play(7)  # from the same generator state, in this process

    for name, array in local._asdict().items():
        assert np.array_equal(array, getattr(remote, name)), name
    assert remote_diverged == local_diverged == []
    assert remote_state == trainer.rngs["explore"].bit_generator.state
    assert seconds > 0 and cpu_seconds > 0


def test_a_tester_plays_the_test_episodes_the_trainer_would(trainer):
    # Two envs without threads, more seeds than envs: played in groups, as overlap_test does.
    tester = CollectorProcess(trainer._child_spec(), trainer.config, trainer.agent.dims, 2, threads=False)
    try:
        tester.submit(policy_arrays(trainer.agent), trainer.test_seeds(3), None, HORIZON)
        remote, remote_diverged, remote_state, _, _ = tester.result()
    finally:
        tester.close()
    local = trainer.test(3)  # noise-free, two at a time, in this process
    assert remote.n_episodes == trainer.config.n_test_rollouts
    for name, array in local._asdict().items():
        assert np.array_equal(array, getattr(remote, name)), name
    assert remote_diverged == [] and remote_state is None


def test_an_error_in_an_episode_is_raised_with_its_traceback(trainer):
    collector = trainer.start_collectors()[0]
    state = trainer.rngs["explore"].bit_generator.state
    # Asking for longer episodes than the env's time limit makes run_episodes raise in the child.
    collector.submit(policy_arrays(trainer.agent), [1, 2], state, HORIZON + 5)
    with pytest.raises(RuntimeError, match="collector process failed(.|\n)*episode ended at step 20"):
        collector.result()
    # The child survives a failed request and serves the next one.
    collector.submit(policy_arrays(trainer.agent), [1, 2], state, HORIZON)
    assert collector.result()[0].n_episodes == 2


def test_an_env_that_cannot_be_made_is_reported_and_close_stops_the_process(trainer):
    spec = dataclasses.replace(gym.spec(register_toy_env()), entry_point="no_such_module:NoSuchEnv")
    collector = CollectorProcess(spec, trainer.config, trainer.agent.dims)
    with pytest.raises(RuntimeError, match="collector process failed(.|\n)*no_such_module"):
        collector.wait_ready()
    collector.close()
    assert not collector._process.is_alive()


class FakeConnection:
    """The parent's end of the pipe, with the child's messages queued."""

    def __init__(self, messages):
        self.messages = list(messages)

    def poll(self):
        return bool(self.messages)

    def recv(self):
        return self.messages.pop(0)


def test_ready_means_answered_not_merely_set_up():
    collector = CollectorProcess.__new__(CollectorProcess)  # no process: only the pipe's protocol
    collector._connection, collector._pending, collector._ready = (
        FakeConnection([("ready", None)]),
        True,
        False,
    )
    assert not collector.ready()  # the set-up message was read, and there is no answer yet
    assert collector._ready and collector._connection.messages == []
    collector._connection.messages.append(("ok", ((), [], None, 1.0, 1.0)))
    assert collector.ready()


@pytest.mark.parametrize("k", [1, 2, 3])
def test_with_k_collectors_cycle_c_is_played_by_the_policy_before_cycle_c_minus_k_learnt(k):
    config = tiny_config(
        method="ddpg-her", n_cycles=5, n_rollout_envs=1, overlap_collection=True, n_collectors=k
    )
    env = gym.make(register_toy_env())
    trainer = build_trainer(config, [env], demos=None)
    learnt, played_after = [0], {}
    learn = trainer.learn

    def counting_learn():
        learnt[0] += 1
        return learn()

    trainer.learn = counting_learn
    try:
        trainer.collect(0)  # the buffer needs an episode before the first batch
        collectors = trainer.start_collectors()
        assert len(collectors) == k
        for collector in collectors:
            submit = collector.submit

            def recording_submit(policy, seeds, state, horizon, submit=submit):
                played_after[seeds[0]] = learnt[0]
                submit(policy, seeds, state, horizon)

            collector.submit = recording_submit
        trainer.run_cycles(1, None)
    finally:
        trainer.close()
        env.close()
    seeds = [trainer.episode_seeds(5 + cycle)[0] for cycle in range(5)]  # epoch 1's cycles 0-4
    # Cycle 0 is played here; cycles 1..k-1 with it, by the policy the epoch started with.
    assert played_after == {seeds[c]: max(0, c - k) for c in range(1, 5)}


PARENT_THAT_WAITS = """
import time
import gymnasium as gym
from dynacloth.training.collector import policy_arrays
from dynacloth.training.train import build_trainer
from tests.toy_goal_env import HORIZON, register_toy_env, tiny_config

config = tiny_config(method="ddpg-her", n_rollout_envs=2, overlap_collection=True)
trainer = build_trainer(config, [gym.make(register_toy_env()) for _ in range(2)], demos=None)
collector = trainer.start_collectors()[0]
collector.wait_ready()
state = trainer.rngs["explore"].bit_generator.state
collector.submit(policy_arrays(trainer.agent), list(range(20000)), state, HORIZON)  # minutes of episodes
print(collector._process.pid, flush=True)
time.sleep(600)
"""


def running(pid: int) -> bool:
    """Whether the process exists and is no zombie (an orphan's zombie waits for whoever adopted it)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except (FileNotFoundError, ProcessLookupError):
        return False
    return "\nState:\tZ" not in status


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="reads /proc")
def test_a_collector_whose_parent_is_killed_mid_request_stops(tmp_path):
    # SIGKILL runs none of the parent's clean-up (nor does SIGTERM's default action), so only the child
    # can notice; before it did, it played the whole request, minutes of CPU, for nobody.
    repo = Path(__file__).resolve().parents[2]
    with subprocess.Popen(
        [sys.executable, "-c", PARENT_THAT_WAITS],
        cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": str(repo)},
        stdout=subprocess.PIPE,
        text=True,
    ) as parent:  # its exit closes the pipe and reaps the parent
        try:
            child = int(parent.stdout.readline())
        finally:
            parent.kill()
    deadline = time.monotonic() + 30
    while running(child) and time.monotonic() < deadline:
        time.sleep(0.2)
    if running(child):
        os.kill(child, signal.SIGKILL)
        pytest.fail("the collector went on playing its request after its parent was killed")
