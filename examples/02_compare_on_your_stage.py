"""Compare PID, SMC and ASMC on a stage of your own, from a scenario file.

    python examples/02_compare_on_your_stage.py [OUT_DIR]

The scenario is written as YAML first, exactly as `servogantry show-scenario`
prints one, then loaded back with the validating safe loader.
"""

import sys
from pathlib import Path

from servogantry.comparison import run_comparison, write_comparison
from servogantry.simulation import load_scenario

out = Path(sys.argv[1] if len(sys.argv) > 1 else "runs/my-stage")
out.mkdir(parents=True, exist_ok=True)
(out / "my-stage.yaml").write_text(
    """\
name: my-stage
duration: 3.0
trajectory: {kind: sine, amplitude: 5.0e-4, frequency: 1.0}
axis: {M: 0.8, C: 0.5, K: 50.0}
friction: {model: lugre, Fc: 0.8, Fs: 1.2, vs: 2e-3}
sensor: {resolution: 5e-8, noise_rms: 1e-8, seed: 3}
gains:
  asmc: {surface: integral}
"""
)
scenario = load_scenario(out / "my-stage.yaml")
comparison = run_comparison(scenario)
for name, m in comparison.metrics.items():
    print(f"{name:5s} RMS error {m['rms_error'] * 1e6:.3f} um, RMS u {m['rms_u']:.3f} V")
write_comparison(comparison, out)
