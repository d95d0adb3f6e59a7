"""Gymnasium environments on the compiled loop (extra ``servogantry[rl]``).

Importing this package registers, with Gymnasium:

- ``servogantry/Axis-v0`` (:class:`~servogantry.envs.axis.AxisEnv`): single-axis
  tracking; ``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``
  gives :class:`~servogantry.envs.vector.AxisVectorEnv`, N stages in one
  compiled call;
- ``servogantry/Gantry-v0`` (:class:`~servogantry.envs.gantry.GantryEnv`): the
  X-Y gantry's contouring.

Both are built from any scenario (``gymnasium.make("servogantry/Axis-v0",
scenario="mismatch")``) with the options of :class:`~servogantry.envs.config.EnvConfig`.
"""

try:
    import gymnasium
except ImportError as err:  # pragma: no cover - the extra is not installed
    raise ImportError('servogantry.envs needs Gymnasium: pip install "servogantry[rl]"') from err

from servogantry.envs.axis import AxisEnv
from servogantry.envs.config import ACTIONS, RESIDUAL_BASES, EnvConfig
from servogantry.envs.gantry import GantryEnv
from servogantry.envs.vector import AxisVectorEnv

__all__ = ["ACTIONS", "ENV_IDS", "RESIDUAL_BASES", "AxisEnv", "AxisVectorEnv", "EnvConfig",
           "GantryEnv"]  # fmt: skip

#: The registered environment ids.
ENV_IDS = ("servogantry/Axis-v0", "servogantry/Gantry-v0")

if "servogantry/Axis-v0" not in gymnasium.registry:
    gymnasium.register(
        id="servogantry/Axis-v0",
        entry_point="servogantry.envs.axis:AxisEnv",
        vector_entry_point="servogantry.envs.vector:AxisVectorEnv",
    )
if "servogantry/Gantry-v0" not in gymnasium.registry:
    gymnasium.register(id="servogantry/Gantry-v0", entry_point="servogantry.envs.gantry:GantryEnv")
