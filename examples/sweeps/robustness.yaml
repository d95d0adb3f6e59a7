# Robustness of PID and ASMC to friction and mass variation on the paper's sine.
# Run:     servogantry sweep examples/sweeps/robustness.yaml --out robustness.parquet
# Report:  servogantry sweep-report robustness.parquet
# 2 controllers x 3 grid points x 8 random draws = 48 runs of 2 s.
name: robustness
scenario: sine            # built-in name, or a scenario YAML path relative to this file
controllers: [pid, asmc]
duration: 2.0             # [s], overrides the scenario's 10 s
steady_after: 1.0         # [s], start of the rms_error_steady window
seed: 7
samples: 8                # random draws, each combined with every grid point
grid:
  friction.Fs: [1.2, 1.5, 1.8]            # true stiction force [N]
random:
  axis.M: {uniform: [0.8, 1.2]}                  # true moving mass [kg]
  friction.sigma0: {log-uniform: [3.0e4, 3.0e5]} # true bristle stiffness [N/m]
  sensor.noise_rms: {normal: [5.0e-9, 5.0e-9], clip: [0.0, null]}  # encoder noise [m]
  sensor.seed: {integers: [0, 1000]}
chunk_size: 8
