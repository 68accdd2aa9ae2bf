import pytest
import torch

from dynacloth.agents import losses


def test_q_filter_keeps_rows_where_the_demo_action_is_better():
    q_demo = torch.tensor([-1.0, -5.0, -2.0, -2.0])
    q_pi = torch.tensor([-3.0, -1.0, -2.0, -4.0])
    mask = losses.q_filter_mask(q_demo, q_pi)
    torch.testing.assert_close(mask, torch.tensor([1.0, 0.0, 0.0, 1.0]))  # ties are filtered out
    assert not mask.requires_grad


def test_bc_loss_is_a_masked_sum_not_a_mean():
    pi = torch.tensor([[1.0, 0.0], [0.5, 0.5], [0.0, -1.0]], requires_grad=True)
    demo = torch.tensor([[0.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
    mask = torch.tensor([1.0, 0.0, 1.0])
    loss = losses.bc_loss(pi, demo, mask)
    assert loss.item() == pytest.approx(1.0 + 4.0)
    loss.backward()
    # Filtered rows receive no gradient at all.
    torch.testing.assert_close(pi.grad[1], torch.zeros(2))
    torch.testing.assert_close(pi.grad[0], torch.tensor([2.0, 0.0]))


def test_td_target_is_clipped_to_the_return_range_and_detached():
    reward = torch.tensor([0.0, -1.0, -1.0])
    next_q = torch.tensor([5.0, -10.0, -200.0], requires_grad=True)
    target = losses.td_target(reward, next_q, discount=0.98, clip_return=50.0)
    torch.testing.assert_close(target, torch.tensor([0.0, -1.0 - 9.8, -50.0]))
    assert not target.requires_grad


def test_actor_loss_combines_the_terms_with_lambda1_and_lambda2():
    q_pi = torch.tensor([-2.0, -4.0])
    pi = torch.tensor([[0.5], [-1.0]])
    bc = torch.tensor(3.0)
    loss = losses.actor_loss(q_pi, pi, bc, max_u=1.0, action_l2=1.0, q_weight=0.001, bc_weight=0.0078)
    expected = 0.001 * (3.0 + (0.25 + 1.0) / 2) + 0.0078 * 3.0
    assert loss.item() == pytest.approx(expected)
    assert losses.action_penalty(pi, max_u=2.0).item() == pytest.approx((0.0625 + 0.25) / 2)


def test_a_dimension_left_out_of_the_action_penalty_counts_as_zero():
    pi = torch.tensor([[0.5, 1.0], [-1.0, -0.5]])
    penalty = losses.action_penalty(pi, max_u=1.0, penalised=torch.tensor([1.0, 0.0]))
    assert penalty.item() == pytest.approx((0.25 + 1.0) / 4)


def test_critic_loss_is_the_mean_squared_error():
    assert losses.critic_loss(torch.tensor([0.0, -2.0]), torch.tensor([-1.0, -1.0])).item() == 1.0


def test_smoothed_target_actions_stay_near_the_action_and_in_range():
    torch.manual_seed(0)
    action = torch.tensor([[0.0, 0.95, -1.0]]).repeat(20_000, 1)
    smoothed = losses.smoothed_target_action(action, noise_std=0.2, noise_clip=0.5, max_u=1.0)
    assert smoothed.abs().max() <= 1.0
    noise = smoothed[:, 0]  # the unclipped column
    assert noise.abs().max() <= 0.5 and noise.abs().max() > 0.45
    assert abs(noise.std().item() - 0.2) < 0.01 and abs(noise.mean().item()) < 0.01
    twice = losses.smoothed_target_action(action * 2, noise_std=0.2, noise_clip=0.5, max_u=2.0)
    assert twice[:, 0].abs().max() <= 1.0 and twice[:, 0].std().item() > 0.39  # scaled by max_u
