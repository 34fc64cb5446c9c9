"""Start-up hook (``ldips_gym.pth``): register ldips's gymnasium ids right after gymnasium is imported.

Takes: nothing; installs a one-shot finder on ``sys.meta_path``.
Returns: nothing. Python runs this at every start-up of an environment where
ldips is installed, so it imports nothing but ``sys`` (and the tiny ``ldips``
package module; not ``importlib.abc``, which alone costs tens of
milliseconds): under 1 ms. When, and only if, a program imports gymnasium,
its module loads as usual and :func:`ldips.envs.gym.register_envs` runs right
after. A failure to register never breaks gymnasium's import.
"""

from __future__ import annotations

import sys

TYPE_CHECKING = False  # typing.TYPE_CHECKING without importing typing (mypy reads it alike)
if TYPE_CHECKING:
    from collections.abc import Sequence
    from importlib.machinery import ModuleSpec
    from types import ModuleType


class _AfterGymnasium:
    """A meta-path finder (the protocol: ``find_spec``) that answers only for gymnasium."""

    def find_spec(self, fullname: str, path: Sequence[str] | None = None,
                  target: ModuleType | None = None) -> ModuleSpec | None:
        if fullname != "gymnasium":
            return None
        import importlib.util

        if self in sys.meta_path:
            sys.meta_path.remove(self)  # one shot; the real finders locate gymnasium
        spec = importlib.util.find_spec(fullname)
        loader = spec.loader if spec is not None else None
        if spec is None or loader is None or not hasattr(loader, "exec_module"):
            return spec
        run = loader.exec_module

        def exec_module(module: ModuleType) -> None:
            run(module)
            try:
                from ldips.envs.gym import register_envs

                register_envs()
            except Exception:  # noqa: BLE001 - never break the import of gymnasium itself
                pass

        setattr(loader, "exec_module", exec_module)  # noqa: B010 - an instance attribute over the method
        return spec


def install() -> None:
    """Register after gymnasium's import (at once if it is imported already)."""
    if "gymnasium" in sys.modules:
        from ldips.envs.gym import register_envs

        register_envs()
    elif not any(isinstance(f, _AfterGymnasium) for f in sys.meta_path):
        sys.meta_path.insert(0, _AfterGymnasium())


install()


#: The line of ``ldips_gym.pth`` (the wheel's, from setup.py, and ``make install``'s): it
#: imports this module, and says nothing when ldips has been uninstalled since.
PTH_NAME = "ldips_gym.pth"
PTH_LINE = 'import sys; exec("try:\\n import ldips.gym_hook\\nexcept ImportError:\\n pass")\n'
