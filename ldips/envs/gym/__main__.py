"""``python -m ldips.envs.gym``: put the gymnasium start-up hook (``ldips_gym.pth``) in this
environment's site-packages. A wheel install carries it; an editable one (``make install``) does not."""

import sysconfig
from pathlib import Path

from ldips.gym_hook import PTH_LINE, PTH_NAME

target = Path(sysconfig.get_paths()["purelib"]) / PTH_NAME
target.write_text(PTH_LINE, encoding="utf-8")
print(f"wrote {target}")
