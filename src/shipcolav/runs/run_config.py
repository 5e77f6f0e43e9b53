"""The configuration of one training run, and its hash, without the learner (no torch).

``DQNConfig`` holds every setting of a run, each hyperparameter with the source of its value:
"anchor: docs/guide/decisions.md#dqn" for the usual DQN starting points stated there (the paper
gives none), "our choice" with the reason otherwise; the help texts are also the CLI's ``--help``
(after CleanRL's ``Args``).
``config_hash`` is the run's identity (``shipcolav.runs.identity``): a grid, a figure script or a
test can name and look up a run from its configuration without importing torch or the learner
(``shipcolav.agent.dqn``), which trains it.

This is the run's configuration, not the paper's: the paper's constants live in
``shipcolav.sim.config``, the simulator's hashed modules, which this module leaves untouched.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from shipcolav import readings
from shipcolav.architecture import BASELINE_LEVEL, METHODS, NETWORKS, TRANSFER_LEVELS
from shipcolav.runs import identity
from shipcolav.sim import encounters

PRECISIONS = ("fp32", "bf16")
"""``DQNConfig.precision``: fp32, the reference's numerics, or bf16 on the CPU's matrix units."""

LOSSES = ("huber", "mse")
"""``DQNConfig.loss``: the Huber loss of the reference, or the squared error of the template."""

EPSILON_SCHEDULES = ("episodes", "decisions")
"""``DQNConfig.epsilon_schedule``: epsilon per episode (the reference) or per decision (the
template's, after the Double-Dueling-DQN notebook)."""


def _f(default: Any, help: str, choices: tuple[str, ...] | None = None) -> Any:
    """A dataclass field whose help text (its source and reason) also serves as ``--help``;
    ``choices``, for a text field, the values it takes (the CLI offers exactly those)."""
    metadata: dict[str, Any] = {"help": help}
    if choices is not None:
        metadata["choices"] = choices
    return field(default=default, metadata=metadata)


def check_method_level(method: str, level: str | None, checkpoint_path: object = None) -> str:
    """Validate a (method, level) pair and return the level's canonical name.

    Args:
        method: one of ``METHODS``.
        level: a key of ``TRANSFER_LEVELS``, or None / "0" for the baseline.
        checkpoint_path: the base checkpoint; required by the transfer methods, refused by the
            baseline.

    Returns:
        "0" for the baseline, else ``level``.

    Raises:
        ValueError: naming the offending value.
    """
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; expected one of {METHODS}")
    if method == "baseline":
        if level not in (None, BASELINE_LEVEL):
            raise ValueError(
                f"the baseline transfers no layers: level must be {BASELINE_LEVEL!r} or None, "
                f"got {level!r}"
            )
        if checkpoint_path is not None:
            raise ValueError(
                f"the baseline starts from random weights; got checkpoint {checkpoint_path}"
            )
        return BASELINE_LEVEL
    if level not in TRANSFER_LEVELS:
        raise ValueError(
            f"unknown transfer level {level!r} for {method}; expected one of "
            f"{tuple(TRANSFER_LEVELS)}"
        )
    if method == "feature_extraction" and level == "4+2fc":
        raise ValueError(
            "feature_extraction with level '4+2fc' would freeze every layer, leaving nothing to "
            "train (paper §5 uses '4 conv + 2 fc' with finetuning only)"
        )
    if checkpoint_path is None:
        raise ValueError(f"{method} needs a base checkpoint to transfer from")
    return level



@dataclass(frozen=True)
class DQNConfig:
    """Every setting of one training run. Field help texts say where each value comes from."""

    # --- What is trained -------------------------------------------------------------------------
    case: str = _f(
        "base", "encounter to train in: base, case1 ... case4 (§4.1, Fig. 4), imazu-01 ... "
        "imazu-22, or a case file's name (case_spec; python -m shipcolav cases)",
    )
    method: str = _f(
        "baseline", "baseline (random init), finetune or feature_extraction (§3.3, Fig. 3)"
    )
    level: str = _f(
        "0", "transfer level: 1, 2, 3, 4 (conv layers) or 4+2fc (whole network); 0 = baseline"
    )
    seed: int = _f(0, "seeds the initialisation, exploration and replay sampling (§5: 10 seeds)")
    episodes: int = _f(
        400,
        "our choice: episodes per run (the paper profile's value): the base case learns within "
        "them (data/base_learning.md); decisions per run and run times are in the runs' "
        "result.json and REPORT.md's Compute line",
    )
    checkpoint: str | None = _f(
        None, "base network model.pt to transfer from (transfer methods only); a path, so it is "
        "left out of the configuration hash: base_config_hash identifies it",
    )
    base_config_hash: str | None = _f(
        None, "configuration hash the base checkpoint must carry; None: the hash its own stored "
        "configuration gives under the current code (refuses a stale base)",
    )
    reading: str = _f(
        readings.REFERENCE, "the reading of the paper this run belongs to "
        "(shipcolav.readings): reference (the frozen configuration) or a named set of "
        "changes to it; its DQN changes must be set in the other fields, its simulator changes "
        "reach the environment",
    )

    # --- DQN (anchors: docs/guide/decisions.md#dqn; the paper gives no hyperparameters) -----------
    network: str = _f(
        "paper", "our choice: the Q-network, paper (network.QNetwork: §4's layers with biases, "
        "both dueling streams reading all 200 features) or template (network.TemplateQNetwork: the "
        "Double-Dueling-DQN notebook's, no biases, conv4's halves feeding the two streams; the "
        "template reading)",
        choices=NETWORKS,
    )
    double_dqn: bool = _f(
        False, "our choice: False, the target bootstraps from max_a' Q_target(s', a'); "
        "True: Double DQN (van Hasselt et al. 2016), Q_target(s', argmax_a' Q(s', a')), the "
        "Double-Dueling-DQN notebook's (template reading)",
    )
    loss: str = _f(
        "huber", "anchor: docs/guide/decisions.md#dqn (Huber, huber_delta); mse: the mean "
        "squared TD error, the "
        "Double-Dueling-DQN notebook's (template reading)",
        choices=LOSSES,
    )
    learning_rate: float = _f(1e-4, "anchor: docs/guide/decisions.md#dqn (Adam learning rate)")
    batch_size: int = _f(
        32, "anchor: docs/guide/decisions.md#dqn (minibatch of transitions per gradient step)"
    )
    gamma: float = _f(
        0.99, "anchor: docs/guide/decisions.md#dqn (discount per decision; its horizon "
        "1 / (1 - gamma) decisions is longer than any episode, so the terminal reward reaches the "
        "first decision)",
    )
    huber_delta: float = _f(
        1.0, "anchor: docs/guide/decisions.md#dqn (Huber loss); delta 1 = smooth L1, applied to "
        "reward-scaled targets"
    )
    reward_scale: float = _f(
        0.01, "our choice: TD targets use reward * reward_scale, since returns reach the terminal "
        "+-R_GOAL and Huber/Adam at this learning rate expect O(1) targets; logged rewards stay "
        "unscaled",
    )
    buffer_size: int = _f(
        10_000, "our choice: replay capacity in transitions, meant to hold a whole run; no "
        "reference run fills it (readings.SCHEDULE_LONGEST_RUN, checked by test_readings; "
        "bytes per transition: shipcolav.agent.replay)",
    )
    learning_starts: int = _f(
        300, "our choice: decisions of (mostly random) experience before the first gradient "
        "step, meant to span a few episodes; the reference runs' episodes turned out shorter than "
        "assumed, so it spans many more (their measured length: "
        "readings.SCHEDULE_DECISIONS_PER_EPISODE; the schedule reading re-derives it from that)",
    )
    train_frequency: int = _f(
        1, "our choice: one gradient step per decision; a decision is a whole manoeuvre (§3.2.2), "
        "not an Atari frame",
    )
    target_sync: int = _f(
        250, "our choice: hard copy of the Q-network to the target network every target_sync "
        "decisions, meant as a span of episodes like learning_starts and longer in the same way "
        "(the schedule reading re-derives both); unused with target_update_tau",
    )
    target_update_tau: float | None = _f(
        None, "our choice: None, the hard copy every target_sync decisions; a "
        "float tau: after every gradient step theta_target <- tau * theta + (1 - tau) * "
        "theta_target (the Double-Dueling-DQN notebook's soft update, tau 0.001; template "
        "reading). The target network starts equal to the online network either way",
    )
    epsilon_start: float = _f(
        1.0, "anchor: docs/guide/decisions.md#dqn (exploration rate of the first episode)"
    )
    epsilon_end: float = _f(
        0.05, "anchor: docs/guide/decisions.md#dqn (exploration rate after the decay)"
    )
    exploration_fraction: float = _f(
        0.5, "our choice: epsilon falls linearly over this fraction of the episodes, then stays; "
        "constant within an episode, a schedule in episodes as Figs. 7-8's x axis (the episodes "
        "epsilon_schedule)",
    )
    epsilon_schedule: str = _f(
        "episodes", "our choice: episodes, epsilon per episode over "
        "exploration_fraction of them; decisions, the Double-Dueling-DQN notebook's: epsilon_start "
        "for every decision up to learning_starts, then linear to epsilon_end over "
        "exploration_decisions decisions, evaluated per decision (template reading)",
        choices=EPSILON_SCHEDULES,
    )
    exploration_decisions: int | None = _f(
        None, "our choice: None; with the decisions epsilon_schedule only, the decisions over "
        "which epsilon falls after learning_starts (the notebook's annealing_steps, 10,000)",
    )
    max_grad_norm: float | None = _f(
        10.0, "our choice: gradient-norm clip (Stable-Baselines3's DQN value); None: no clipping "
        "(the Double-Dueling-DQN notebook's, template reading)"
    )
    fused_adam: bool = _f(
        True, "our choice: fused Adam where torch offers it on CPU (same maths, less time per "
        "step), plain Adam otherwise",
    )
    torch_threads: int = _f(
        1, "anchor: docs/guide/decisions.md#dqn (one run per core, one thread each: 1.5x the "
        "throughput of 2 threads)"
    )
    precision: str = _f(
        "fp32", "our choice: arithmetic of the training step and the greedy action. fp32: the "
        "reference's numerics. bf16: the conv trunk's weights and activations in bf16 on the "
        "CPU's AMX / AVX512-BF16 units, with fp32 master weights, gradient norm, Adam state and "
        "dueling head (agent.bf16.Bf16Weights); cheaper per step (benchmarks/bf16.py), shown "
        "equivalent on the base case (data/bf16_base.md); needs a CPU with bf16 instructions",
        choices=PRECISIONS,
    )
    case_spec: str | None = _f(
        None, "the case's description (encounters.CaseSpec) as canonical JSON, for a case "
        "outside the paper's five: an Imazu situation (filled in from its name) or a case file "
        "(docs/guide/cases.md). None for the paper's cases, whose geometry the simulator's hash "
        "covers",
    )

    def __post_init__(self) -> None:
        # a CaseError (ValueError) naming the case; the paper's cases keep case_spec None
        object.__setattr__(self, "case_spec",
                           encounters.check_config_case(self.case, self.case_spec))
        # a ValueError naming the known readings; a run of a reading is what the reading makes of it
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        for name, value in readings.apply(self.reading, fields).items():
            if fields.get(name) != value:
                raise ValueError(f"reading {self.reading!r} sets {name} = {value!r}, the "
                                 f"configuration has {fields.get(name)!r}")
        level = check_method_level(self.method, self.level, self.checkpoint)
        object.__setattr__(self, "level", level)
        for name in ("episodes", "batch_size", "buffer_size", "train_frequency", "target_sync",
                     "torch_threads"):
            if not isinstance(getattr(self, name), int) or getattr(self, name) < 1:
                raise ValueError(f"{name} must be a positive integer, got {getattr(self, name)!r}")
        if not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {self.seed!r}")
        if self.learning_starts < 0:
            raise ValueError(f"learning_starts must be >= 0, got {self.learning_starts!r}")
        for name in ("gamma", "epsilon_start", "epsilon_end", "exploration_fraction"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must lie in [0, 1], got {getattr(self, name)!r}")
        for name in ("learning_rate", "huber_delta", "reward_scale"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)!r}")
        if self.max_grad_norm is not None and not self.max_grad_norm > 0.0:
            raise ValueError(f"max_grad_norm must be positive or None, got {self.max_grad_norm!r}")
        if self.precision not in PRECISIONS:
            raise ValueError(f"unknown precision {self.precision!r}; expected one of {PRECISIONS}")
        self._check_learner()

    def _check_learner(self) -> None:
        """The fields the template reading added (network, target, loss, schedule), each refused
        in one line naming its value."""
        if self.network not in NETWORKS:
            raise ValueError(f"unknown network {self.network!r}; expected one of {NETWORKS}")
        if not isinstance(self.double_dqn, bool):
            raise ValueError(f"double_dqn must be True or False, got {self.double_dqn!r}")
        if self.loss not in LOSSES:
            raise ValueError(f"unknown loss {self.loss!r}; expected one of {LOSSES}")
        tau = self.target_update_tau
        if tau is not None and (isinstance(tau, bool) or not 0.0 < tau <= 1.0):
            raise ValueError(f"target_update_tau must lie in (0, 1] or be None, got {tau!r}")
        if self.epsilon_schedule not in EPSILON_SCHEDULES:
            raise ValueError(f"unknown epsilon_schedule {self.epsilon_schedule!r}; expected one "
                             f"of {EPSILON_SCHEDULES}")
        span = self.exploration_decisions
        if self.epsilon_schedule == "decisions":
            if isinstance(span, bool) or not isinstance(span, int) or span < 1:
                raise ValueError("the decisions epsilon_schedule needs exploration_decisions, a "
                                 f"positive integer, got {span!r}")
        elif span is not None:
            raise ValueError(f"exploration_decisions {span!r} needs epsilon_schedule "
                             "'decisions' (the episodes schedule uses exploration_fraction)")

    def scenario(self) -> str | encounters.CaseSpec:
        """What ``env.ShipEnv(case=...)`` is given for this run: the paper's case by name, any
        other case by its recorded description."""
        if self.case_spec is None:
            return self.case
        return encounters.CaseSpec.from_json(self.case_spec)

    def to_dict(self) -> dict[str, Any]:
        """All fields as a JSON-ready dict, less the fields added after the reference runs
        (``identity.HASH_OMITTED_AT``) while they hold the reference's value: a reference run's
        config.json and model.pt stay byte for byte what they were (``from_dict`` restores the
        default)."""
        return {k: v for k, v in dataclasses.asdict(self).items()
                if not (k in identity.HASH_OMITTED_AT and v == identity.HASH_OMITTED_AT[k])}

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> DQNConfig:
        """The inverse of ``to_dict``; refuses unknown fields by name."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - names)
        if unknown:
            raise ValueError(f"unknown DQNConfig fields {unknown}")
        return cls(**values)


def config_hash(cfg: DQNConfig) -> str:
    """The run identity of ``cfg``: ``identity.config_hash`` of its fields and of every simulator
    constant (seed and checkpoint path left out), so changing either changes the hash."""
    return identity.config_hash(cfg.to_dict())
