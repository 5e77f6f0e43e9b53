"""A good base checkpoint and its broken variants, shared by the command line's tests
(cli/test_cli.py) and the library's (study/test_validation.py)."""

from __future__ import annotations

from pathlib import Path

import torch

from shipcolav.agent.checkpoint import write_checkpoint
from shipcolav.agent.transfer import build_network
from shipcolav.runs.run_config import DQNConfig, config_hash

STALE_HASH = "0123456789ab"
"""The hash a stale checkpoint records, which its own configuration does not give."""

GOOD_CONFIG = DQNConfig(episodes=3)
"""The configuration the good checkpoint records."""


def broken_checkpoints(root: Path) -> dict[str, Path]:
    """Under ``root``: ``good`` (a baseline network of ``GOOD_CONFIG``), ``missing`` (no file),
    ``truncated`` (its first 2,000 bytes), ``foreign`` (a bare torch state dict), ``text`` (not
    torch at all), ``stale`` (records ``STALE_HASH``) and ``file`` (an empty plain file, to put
    an output directory under)."""
    net = build_network("baseline", None, None, None, seed=0)
    good = root / "good.pt"
    write_checkpoint(good, net.state_dict(), GOOD_CONFIG.to_dict(), config_hash(GOOD_CONFIG))
    truncated = root / "truncated.pt"
    truncated.write_bytes(good.read_bytes()[:2000])
    foreign = root / "foreign.pt"  # a torch file, but not ours: a bare state dict
    torch.save(net.state_dict(), foreign)
    text = root / "notes.pt"
    text.write_text("not a checkpoint at all\n")
    stale = root / "stale.pt"
    write_checkpoint(stale, net.state_dict(), GOOD_CONFIG.to_dict(), STALE_HASH)
    a_file = root / "a_file"
    a_file.write_text("")
    return {"good": good, "missing": root / "absent.pt", "truncated": truncated,
            "foreign": foreign, "text": text, "stale": stale, "file": a_file}
