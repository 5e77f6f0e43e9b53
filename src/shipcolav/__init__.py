"""shipcolav: a tested replication of Wang & Jin (2024), transfer RL for ship collision avoidance.

Importing the package registers one Gymnasium environment per case of ``shipcolav.cases``:
``shipcolav/Base-v0`` and ``shipcolav/Case1-v0`` ... ``shipcolav/Case4-v0``. Torch is not imported
here.
"""

from __future__ import annotations

__version__ = "0.1.0"

from shipcolav import cases  # noqa: E402 -- after __version__, which the submodules may read

ENV_IDS = {name: f"shipcolav/{name.capitalize()}-v0" for name in cases.CASE_NAMES}


def _register() -> None:
    import gymnasium

    for name, env_id in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id, entry_point="shipcolav.env:ShipEnv", kwargs={"case": name}
            )


_register()
