"""cranetwin: MuJoCo digital twin of an automated transfer crane (Suh et al.)."""

import os

# Headless offscreen rendering by default; a user's own MUJOCO_GL wins. Must precede any
# dm_control import, which picks its GL backend at import time.
os.environ.setdefault("MUJOCO_GL", "egl")
