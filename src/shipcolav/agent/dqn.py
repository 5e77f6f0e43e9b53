"""Deep Q-learning with experience replay and a target network: the learner, read top to bottom
(§3.2; Mnih et al. 2013, 2015), with the ``template`` reading's moves beside the reference's.

§3.2 trains the own ship with "a deep Q network with experience replay" and gives the method in
prose and Fig. 2-3, without an equation of its own; the equations are Mnih et al.'s. ``train`` is
Fig. 3's loop, and each of its lines is one of Algorithm 1 of Mnih et al. (2015) (the 2013
algorithm with a target network):

    Algorithm 1                                          here
    initialise replay memory D to capacity N             ReplayBuffer(cfg.buffer_size, ...)
    initialise Q with random weights theta               transfer.build_network (§3.3: or with
                                                         the base network's first layers)
    initialise the target Q^ with theta^- = theta        copy.deepcopy(q_network)
    for episode = 1, M                                   for episode in range(cfg.episodes)
      with probability eps a random a, else argmax Q     choose_action (eps: epsilon_at)
      execute a, observe r and s'                        rollout.Episode runs the action to its
                                                         completion (§3.2.2, Fig. 2): r is r_a
      store (s, a, r, s') in D                           replay.add: {s, a, r_a, s'} (§3.2.2)
      sample a random minibatch from D                   replay.sample(cfg.batch_size)
      y = r at a terminal s', else r + gamma max Q^      td_targets
      a gradient step on (y - Q(s, a))^2                 td_update on td_loss (the error
                                                         clipped to [-1, 1]: Huber, Mnih 2015)
      every C steps reset Q^ = Q                         update_target (C: cfg.target_sync)

The ``template`` reading (the Double-Dueling-DQN notebook, A. Juliani,
``awjuliani/DeepRL-Agents``, ``Double-Dueling-DQN.ipynb``) makes four changes to three of these
moves, each by its own ``DQNConfig`` field and each an ``if`` in the move it changes:

* ``td_loss``: with ``double_dqn`` the Double DQN target (van Hasselt et al. 2016; the notebook's
  ``doubleQ``), a' chosen by Q and valued by Q^; with ``loss`` "mse" the squared TD error
  (``tf.reduce_mean(tf.square(targetQ - Q))``) in place of Huber;
* ``update_target``: with ``target_update_tau`` a ``soft_update``,
  theta^- <- tau * theta + (1 - tau) * theta^-, after every gradient step (the notebook's
  ``updateTargetGraph``), and no hard copy;
* ``train``'s epsilon: with ``epsilon_schedule`` "decisions" ``epsilon_at_decision``, by the
  run's decision count, in place of ``epsilon_at``, by its episode.

Its network (``network.TemplateQNetwork``) is ``DQNConfig.network``'s, built by the transfer like
any other. ``shipcolav.agent.bf16`` runs the same moves on bf16 copies of the weights (precision
"bf16"): ``td_update`` hands it ``td_loss``, ``train`` takes its greedy action and its layout.

The values the papers leave open (a gradient step every ``train_frequency`` decisions once
``learning_starts`` decisions are stored, the reward scale, Adam, the gradient clip) are fields of
``DQNConfig``, each with its source and reason, in ``shipcolav.runs.run_config``, which also
computes the run's hash; ``shipcolav.agent.checkpoint`` reads the base network and writes the
trained one.

One decision is one transition, one replay entry and (after ``learning_starts``) one gradient
step every ``train_frequency`` decisions. An episode is a few decisions (their measured median is
``readings.SCHEDULE_DECISIONS_PER_EPISODE``), so every schedule here counts decisions or episodes,
never simulation steps.
"""

from __future__ import annotations

import copy
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from shipcolav import readings
from shipcolav.agent import bf16, checkpoint, transfer
from shipcolav.agent.bf16 import bf16_unavailable
from shipcolav.agent.replay import Batch, ReplayBuffer
from shipcolav.architecture import N_ACTIONS
from shipcolav.runs import atomic, results
from shipcolav.runs.run_config import PRECISIONS, DQNConfig, config_hash

# --- The moves of Algorithm 1 --------------------------------------------------------------------


def epsilon_at(episode: int, cfg: DQNConfig) -> float:
    """Exploration rate of episode ``episode`` (0-based) under the episodes schedule (the
    reference's): linear from ``epsilon_start`` to ``epsilon_end`` over the first
    ``exploration_fraction`` of the episodes, then constant."""
    decay_episodes = cfg.exploration_fraction * cfg.episodes
    progress = 1.0 if decay_episodes <= 0 else min(1.0, episode / decay_episodes)
    return (1.0 - progress) * cfg.epsilon_start + progress * cfg.epsilon_end


def epsilon_at_decision(decision: int, cfg: DQNConfig) -> float:
    """Exploration rate of the run's ``decision``-th decision (1-based) under the decisions
    schedule (the Double-Dueling-DQN notebook's): ``epsilon_start`` up to ``learning_starts``
    (the notebook's pre-training, all random at epsilon 1), then linear to ``epsilon_end`` over
    ``exploration_decisions`` decisions, then constant. The notebook lowers e by one step after
    each decision past its pre-training, so decision ``learning_starts + 1 + n`` sees n steps."""
    progress = min(1.0, max(0, decision - 1 - cfg.learning_starts) / cfg.exploration_decisions)
    return (1.0 - progress) * cfg.epsilon_start + progress * cfg.epsilon_end


def greedy_action(q_network: nn.Module, obs_tensor: torch.Tensor) -> int:
    """argmax_a Q(s, a) of one frame, a (1, 84, 84, 3) uint8 tensor (ties: the lowest index)."""
    # inference_mode, not no_grad: the same kernels (the same bits), less autograd bookkeeping.
    with torch.inference_mode():
        return int(q_network(obs_tensor).argmax(dim=1))


def choose_action(q_network: nn.Module, obs: np.ndarray, epsilon: float,
                  rng: np.random.Generator, obs_tensor: torch.Tensor | None = None,
                  greedy: Callable[[nn.Module, torch.Tensor], int] = greedy_action) -> int:
    """Epsilon-greedy (Mnih et al. 2015): with probability ``epsilon`` a uniform random action
    of Table 1, otherwise argmax_a Q(obs, a) (``greedy``: ``greedy_action``, or bf16's). Draws
    one uniform number from ``rng`` per call, and one more for a random action, so a run's
    exploration is reproducible from its seed. ``obs``: one (84, 84, 3) uint8 frame;
    ``obs_tensor``: an optional reusable (1, 84, 84, 3) uint8 buffer for the network's input."""
    if rng.random() < epsilon:
        return int(rng.integers(N_ACTIONS))
    if obs_tensor is None:
        obs_tensor = torch.empty((1, *obs.shape), dtype=torch.uint8)
    obs_tensor.numpy()[0] = obs
    return greedy(q_network, obs_tensor)


def td_targets(batch: Batch, next_q_values: torch.Tensor, cfg: DQNConfig) -> torch.Tensor:
    """y = r_a * reward_scale + gamma * next_q_values, and r_a * reward_scale alone where the
    transition is terminal (no bootstrap from s'). Only the target sees scaled rewards
    (``reward_scale``'s help says why)."""
    scaled_rewards = torch.from_numpy(batch.rewards) * cfg.reward_scale
    not_terminated = 1.0 - torch.from_numpy(batch.terminated).to(torch.float32)
    return scaled_rewards + cfg.gamma * next_q_values * not_terminated


def q_of_actions(q_forward: Callable[[torch.Tensor], torch.Tensor], batch: Batch) -> torch.Tensor:
    """Q(s, a) of each transition of ``batch``, with its gradient."""
    q_values = q_forward(torch.from_numpy(batch.obs))
    return q_values.gather(1, torch.from_numpy(batch.actions).unsqueeze(1)).squeeze(1)


def td_loss(q_forward: Callable[[torch.Tensor], torch.Tensor],
            target_forward: Callable[[torch.Tensor], torch.Tensor], batch: Batch,
            cfg: DQNConfig) -> torch.Tensor:
    """The TD loss on ``batch``, Q from ``q_forward`` and Q^ from ``target_forward`` (networks, or
    bf16's forward passes), between Q(s, a) and the target y of ``td_targets``:

    * y bootstraps from max_a' Q^(s', a') (Mnih et al. 2015), or with ``cfg.double_dqn`` from
      Q^(s', argmax_a' Q(s', a')), the online network choosing a' and the target network valuing
      it (van Hasselt et al. 2016);
    * the loss is Huber at ``huber_delta`` (Mnih et al.'s error clipped to [-1, 1] at delta 1),
      or with ``cfg.loss`` "mse" the mean squared TD error."""
    next_obs = torch.from_numpy(batch.next_obs)
    with torch.no_grad():
        if cfg.double_dqn:
            best_actions = q_forward(next_obs).argmax(dim=1, keepdim=True)
            next_q_values = target_forward(next_obs).gather(1, best_actions).squeeze(1)
        else:
            next_q_values = target_forward(next_obs).amax(dim=1)
        targets = td_targets(batch, next_q_values, cfg)
    current_q_values = q_of_actions(q_forward, batch)
    if cfg.loss == "mse":
        return F.mse_loss(current_q_values, targets)
    return F.huber_loss(current_q_values, targets, delta=cfg.huber_delta)


def td_update(q_network: nn.Module, target_network: nn.Module, optimizer: torch.optim.Optimizer,
              trainable: list[nn.Parameter], batch: Batch, cfg: DQNConfig) -> float:
    """One gradient step on ``batch`` (Mnih et al. 2015): ``td_loss``, then Adam on ``trainable``
    after clipping their gradient norm (no clip when ``max_grad_norm`` is None); with
    ``precision`` "bf16" the same step on bf16 copies of the weights (``bf16.td_update``).
    ``train`` calls it once per gradient step; the benchmarks time it bare. Returns the loss
    before the step."""
    if cfg.precision == "bf16":
        return bf16.td_update(q_network, target_network, optimizer, trainable, batch, cfg, td_loss)
    value = td_loss(q_network, target_network, batch, cfg)
    optimizer.zero_grad(set_to_none=True)
    value.backward()
    if cfg.max_grad_norm is not None:
        nn.utils.clip_grad_norm_(trainable, cfg.max_grad_norm)
    optimizer.step()
    return value.item()


def soft_update(target_network: nn.Module, q_network: nn.Module, tau: float) -> None:
    """theta_target <- tau * theta + (1 - tau) * theta_target for every parameter (the notebook's
    ``updateTargetGraph``), as ``lerp`` (theta_target + tau * (theta - theta_target)), which
    keeps a parameter the two networks share (a frozen layer) bit for bit. The in-place update
    bumps the targets' version counters, so their bf16 copies (``bf16.Bf16Weights``) are
    re-cast at their next use."""
    with torch.no_grad():
        torch._foreach_lerp_(list(target_network.parameters()), list(q_network.parameters()),
                             tau)


def update_target(target_network: nn.Module, q_network: nn.Module, decision: int, stepped: bool,
                  cfg: DQNConfig) -> None:
    """The target network's move after the run's ``decision``-th decision (``stepped``: whether
    it took a gradient step). The reference: every C = ``target_sync`` decisions reset Q^ = Q
    (Mnih et al. 2015), by the clock alone. With ``target_update_tau``: a ``soft_update`` by tau
    after each gradient step, nothing otherwise (the notebook's order: train, then
    ``updateTarget``), and no hard copy."""
    if cfg.target_update_tau is None:
        if decision % cfg.target_sync == 0:
            target_network.load_state_dict(q_network.state_dict())
    elif stepped:
        soft_update(target_network, q_network, cfg.target_update_tau)


def make_optimizer(params: list[nn.Parameter], cfg: DQNConfig) -> torch.optim.Optimizer:
    """Adam over ``params`` only (frozen layers get no state); fused when torch allows it."""
    if cfg.fused_adam:
        try:
            return torch.optim.Adam(params, lr=cfg.learning_rate, fused=True)
        except (RuntimeError, TypeError, ValueError):
            pass  # a torch build without fused CPU Adam: the plain one computes the same update
    return torch.optim.Adam(params, lr=cfg.learning_rate)


# --- The loop (Fig. 3) ---------------------------------------------------------------------------


def train(cfg: DQNConfig, out_dir: str | os.PathLike, progress: bool = True, *,
          base: checkpoint.BaseNetwork | None = None) -> Path:
    """Train one run and store it under ``results.run_dir(out_dir, ...)``.

    Args:
        cfg: the run's configuration.
        out_dir: the results root; the run goes to ``results.run_dir(out_dir, ...)``.
        progress: show a tqdm bar over episodes (only when stderr is a terminal).
        base: the base network as ``checkpoint.prepare_run`` read it, with ``cfg`` the
            configuration it returned; None: a transfer run reads its checkpoint here, once.

    Returns:
        The run directory, holding config.json, curve.csv, model.pt and, last, result.json.
    """
    check_precision(cfg.precision)  # before anything is read or written
    if base is None:
        cfg, base = checkpoint.prepare_run(cfg)
    checkpoint.check_base(cfg, base)
    in_bf16 = cfg.precision == "bf16"
    run_hash = config_hash(cfg)
    run_path = results.run_dir(out_dir, cfg.case, cfg.method, cfg.level, cfg.seed)

    # --- Seeding: build_network seeds the initialisation itself; torch's global generator is seeded
    # for anything else; exploration and replay sampling each get their own numpy stream.
    torch.set_num_threads(cfg.torch_threads)
    torch.manual_seed(cfg.seed)
    action_rng, replay_rng = (
        np.random.default_rng(s) for s in np.random.SeedSequence(cfg.seed).spawn(2)
    )

    # --- Environment, Q and Q^, optimiser, replay memory D.
    # imported here: the learner's modules load without the environment's
    from shipcolav.sim import rollout
    from shipcolav.sim.env import ShipEnv

    # a case file's runs: its description; the reading's simulator settings (Reading.env_kwargs)
    env = ShipEnv(case=cfg.scenario(), **readings.env_kwargs(cfg.reading))
    q_network = transfer.build_network(cfg.method, cfg.level, cfg.checkpoint,
                                       cfg.base_config_hash, cfg.seed, cfg.network, base=base)
    if in_bf16:  # fp32 keeps the network's channels-last layout: its convolutions read it
        q_network = bf16.prepare_network(q_network)
    target_network = copy.deepcopy(q_network).requires_grad_(False)
    trainable = transfer.trainable_parameters(q_network)
    optimizer = make_optimizer(trainable, cfg)
    replay = ReplayBuffer(cfg.buffer_size, replay_rng)
    obs_tensor = torch.empty((1, *env.observation_space.shape), dtype=torch.uint8)

    run_path.mkdir(parents=True, exist_ok=True)
    (run_path / results.RESULT_FILE).unlink(missing_ok=True)  # a rerun is incomplete until done
    results.write_config(run_path / results.CONFIG_FILE, cfg.to_dict(), run_hash,
                         checkpoint_sha256=None if base is None else base.sha256)
    bar = _progress_bar(cfg) if progress and sys.stderr.isatty() else None

    rows: list[dict[str, Any]] = []
    episode = decision = 0  # `decision` counts the decisions taken so far
    greedy = bf16.greedy_action if in_bf16 else greedy_action

    def epsilon() -> float:  # the exploration rate of the decision about to be taken
        if cfg.epsilon_schedule == "decisions":
            return epsilon_at_decision(decision + 1, cfg)
        return epsilon_at(episode, cfg)

    def policy(obs: np.ndarray) -> int:  # epsilon-greedy on the decision about to be taken
        return choose_action(q_network, obs, epsilon(), action_rng, obs_tensor, greedy)

    start = time.perf_counter()
    for episode in range(cfg.episodes):  # epsilon reads `episode` and `decision`
        first_epsilon = epsilon()  # the episode's first decision's: curve.csv's
        played = rollout.Episode(env, policy, seed=cfg.seed if episode == 0 else None)
        colreg_penalties = 0
        for step in played:
            # A time-limit truncation is not terminal: s' still has a value to bootstrap from.
            replay.add(step.obs, step.action, step.reward, step.next_obs, step.terminated)
            decision += 1
            colreg_penalties += int(float(step.info["reward_terms"]["colregs"]) < 0.0)
            stepped = decision > cfg.learning_starts and decision % cfg.train_frequency == 0
            if stepped:
                td_update(q_network, target_network, optimizer, trainable,
                          replay.sample(cfg.batch_size), cfg)
            update_target(target_network, q_network, decision, stepped, cfg)

        rows.append({
            "episode": episode, "reward": played.episode_return, "decisions": played.decisions,
            "sim_steps": played.sim_steps, "outcome": played.outcome,
            "colreg_reward": played.reward_terms["colregs"],
            "colreg_penalties": colreg_penalties, "epsilon": first_epsilon,
        })
        if bar is not None:
            bar.update(1)
            bar.set_postfix(mean20=f"{np.mean([r['reward'] for r in rows[-20:]]):.0f}")
    wall_time = time.perf_counter() - start
    if bar is not None:
        bar.close()
    env.close()

    # --- Results: result.json last, as the completion marker.
    results.write_curve(run_path / results.CURVE_FILE, rows)
    model_sha256 = checkpoint.write_checkpoint(
        run_path / results.MODEL_FILE, q_network.state_dict(), cfg.to_dict(), run_hash
    )
    summary = results.summarize(rows, wall_time, run_hash)
    summary["model_sha256"] = model_sha256
    atomic.write_json(run_path / results.RESULT_FILE, summary)
    return run_path


def _progress_bar(cfg: DQNConfig) -> Any:
    from tqdm import tqdm

    return tqdm(total=cfg.episodes, desc=f"{cfg.case} {cfg.method} {cfg.level} s{cfg.seed}")


def check_precision(precision: str) -> None:
    """Refuse, in one line, a precision that is unknown or that this machine cannot run."""
    if precision not in PRECISIONS:
        raise ValueError(f"unknown precision {precision!r}; expected one of {PRECISIONS}")
    if precision == "bf16":
        why = bf16_unavailable()
        if why is not None:
            raise ValueError(f"precision bf16 needs the CPU's bf16 instructions, but {why}; "
                             "train with precision fp32")
