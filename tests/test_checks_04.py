"""Lesson 04's checks: the references pass, plausible wrong answers are caught with a diagnosing hint."""

import pytest
import torch
import torch.nn.functional as F
from grading_helpers import assert_diagnosed


def target_without_mask(rewards, next_q_values, terminated, gamma):
    return rewards + gamma * next_q_values.max(dim=1).values


def target_mean(rewards, next_q_values, terminated, gamma):
    return rewards + gamma * (1 - terminated) * next_q_values.mean(dim=1)


def target_wrong_dim(rewards, next_q_values, terminated, gamma):
    return rewards + gamma * (1 - terminated) * next_q_values.max(dim=0).values[: len(rewards)]


def target_inverted_mask(rewards, next_q_values, terminated, gamma):
    return rewards + gamma * terminated * next_q_values.max(dim=1).values


def loss_mse(q_values, actions, targets):
    q = q_values.gather(1, actions.unsqueeze(1)).squeeze(1)
    return F.mse_loss(q, targets), targets - q


def loss_max_q(q_values, actions, targets):
    q = q_values.max(dim=1).values
    return F.smooth_l1_loss(q, targets), targets - q


def loss_detached(q_values, actions, targets):
    q = q_values.gather(1, actions.unsqueeze(1)).squeeze(1).detach()
    return F.smooth_l1_loss(q, targets), targets - q


def loss_sign(q_values, actions, targets):
    q = q_values.gather(1, actions.unsqueeze(1)).squeeze(1)
    return F.smooth_l1_loss(q, targets), q - targets


def loss_sum(q_values, actions, targets):
    q = q_values.gather(1, actions.unsqueeze(1)).squeeze(1)
    return F.smooth_l1_loss(q, targets, reduction="sum"), targets - q


def schedule_no_clamp(step, start, end, duration):
    return start + (end - start) * step / duration


def schedule_backwards(step, start, end, duration):
    return end + (start - end) * min(step / duration, 1.0)


def update_swapped(online, target, tau):
    with torch.no_grad():
        for t, o in zip(target.parameters(), online.parameters()):
            t.copy_((1 - tau) * o + tau * t)


def update_always_hard(online, target, tau):
    target.load_state_dict(online.state_dict())


def update_not_in_place(online, target, tau):
    target = torch.nn.Sequential(*online)  # rebinds the local name only; the caller's network is untouched
    return target


def update_moves_online(online, target, tau):
    with torch.no_grad():
        for t, o in zip(target.parameters(), online.parameters()):
            o.copy_(tau * o + (1 - tau) * t)


def target_as_list(rewards, next_q_values, terminated, gamma):  # right numbers, breaks td_loss
    return (rewards + gamma * (1 - terminated) * next_q_values.max(dim=1).values).tolist()


def target_float64(rewards, next_q_values, terminated, gamma):  # right numbers, breaks the float32 loss
    return rewards.double() + gamma * (1 - terminated.double()) * next_q_values.double().max(dim=1).values


def loss_numpy_errors(q_values, actions, targets):  # right numbers, breaks delta.abs().mean()
    q_taken = q_values.gather(1, actions.unsqueeze(1)).squeeze(1)
    return F.smooth_l1_loss(q_taken, targets), (targets - q_taken).detach().numpy()


MUTANTS = {
    "04.td_target": [target_without_mask, target_mean, target_wrong_dim, target_inverted_mask, target_as_list,
                     target_float64],
    "04.td_loss": [loss_mse, loss_max_q, loss_detached, loss_sign, loss_sum, loss_numpy_errors],
    "04.linear_schedule": [schedule_no_clamp, schedule_backwards],
    "04.update_target": [update_swapped, update_always_hard, update_not_in_place, update_moves_online],
}


@pytest.mark.parametrize(
    "exercise_id,mutant,phrase",
    [
        ("04.td_target", target_without_mask, "(1 - terminated)"),
        ("04.td_target", target_mean, "max_a'"),
        ("04.td_target", target_wrong_dim, "dim=1"),
        ("04.td_target", target_as_list, "should be a torch tensor"),
        ("04.td_target", target_float64, "torch.float32"),
        ("04.td_loss", loss_numpy_errors, "td_errors should be a torch tensor"),
        ("04.linear_schedule", schedule_backwards, "check the direction and the clamp"),
        ("04.td_loss", loss_mse, "Huber"),
        ("04.td_loss", loss_max_q, "action actually taken"),
        ("04.td_loss", loss_detached, "depends on q_values"),
        ("04.td_loss", loss_sign, "wrong sign"),
        ("04.td_loss", loss_sum, "average"),
        ("04.linear_schedule", schedule_no_clamp, "stay at `end`"),
        ("04.update_target", update_swapped, "wrong network"),
        ("04.update_target", update_always_hard, "whatever tau"),
        ("04.update_target", update_not_in_place, "did not change"),
        ("04.update_target", update_moves_online, "online network changed"),
    ],
)
def test_hints_diagnose(exercise_id, mutant, phrase):
    assert_diagnosed(exercise_id, mutant, phrase, absent=["min(step / duration"])
