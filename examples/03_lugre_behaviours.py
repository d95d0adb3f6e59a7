"""The canonical LuGre behaviours: Stribeck curve and frictional hysteresis.

python examples/03_lugre_behaviours.py [OUT_DIR]
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from servogantry.friction import LuGre, force_response

out = Path(sys.argv[1] if len(sys.argv) > 1 else ".")
model = LuGre(sigma2=0.4)  # Canudas de Wit et al. (1995)
v = np.linspace(-5e-3, 5e-3, 1001)
t = np.linspace(0.0, 3.0, 30001)
v_t = 2e-3 * np.sin(2 * np.pi * t)
F_t = force_response(model, t, v_t)

fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
a.plot(v * 1e3, model.steady_state_force(v))
a.set(xlabel="velocity [mm/s]", ylabel="steady-state friction [N]", title="Stribeck curve")
last = t >= 2.0
b.plot(v_t[last] * 1e3, F_t[last])
b.set(xlabel="velocity [mm/s]", ylabel="friction [N]", title="frictional lag (1 Hz)")
fig.tight_layout()
fig.savefig(out / "03_lugre.png", dpi=100)
print(f"hysteresis: F at v = 0 spans {np.ptp(F_t[last][np.abs(v_t[last]) < 2e-5]):.2f} N")
