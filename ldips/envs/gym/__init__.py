"""The simulated tasks as gymnasium environments, and their registration.

Takes: nothing (a table of ids).
Returns: :func:`register_envs`, which registers ``ldips/SoccerAttacker-v0``,
``ldips/SoccerDeflector-v0``, ``ldips/Passer-v0`` and ``ldips/PasserTwoWay-v0``
(:class:`ldips.envs.gym.env.TaskEnv` over the task of that name) with gymnasium.

An installed ldips runs :mod:`ldips.gym_hook` at interpreter start-up
(``ldips_gym.pth``), which calls :func:`register_envs` as soon as gymnasium is
imported, so ``gymnasium.make("ldips/Passer-v0")`` works without importing
ldips first (gymnasium 1.x reads no plugin entry points). Registering imports
nothing but gymnasium: the simulators load when an environment is made.
"""

from __future__ import annotations

#: gymnasium id -> the ``--env`` name of the task it runs.
ENV_IDS: dict[str, str] = {
    "ldips/SoccerAttacker-v0": "soccer-attacker",
    "ldips/SoccerDeflector-v0": "soccer-deflector",
    "ldips/Passer-v0": "highway",
    "ldips/PasserTwoWay-v0": "highway-twoway",
}


def register_envs() -> None:
    """Register every id with gymnasium (idempotent; the environments' time limits are their own)."""
    import gymnasium

    for env_id, task in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point="ldips.envs.gym.env:TaskEnv", kwargs={"task": task},
                               max_episode_steps=None, disable_env_checker=False)
