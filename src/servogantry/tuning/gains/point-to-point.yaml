format: servogantry-gains
version: 1
servogantry_version: 0.1.0
created: '2026-12-25T05:58:57+00:00'
scenario:
  name: point-to-point
  sha256: bdb3cf51daa8c4273a2c51d78d6b0efb3226ea8bc64d0ab114d1e5b716474ff6
budget:
  rms_u: 0.11068533529844056
  tv_u: 448.8375382588082
  max_sensitivity_db: 6.0
procedure: servogantry.tuning.tuner
controllers:
  pid:
    gains:
      kp: 4799777.823174836
      ki: 1878942969.377016
      kd: 2628.055156840001
    metrics:
      rms_error: 2.5228915604099964e-08
      max_error: 1.44331212590873e-07
      mean_abs_error: 2.0473999918573672e-08
      rms_error_steady: 2.389225266568387e-08
      max_error_steady: 5.3182208778967636e-08
      rms_u: 0.1074307252493054
      u_total_variation_per_s: 257.0442485233571
      sensitivity_peak_db: 4.559666699637713
    feasible: true
    status: OK
    reasons: []
    evaluations: 60
  smc:
    gains:
      lam: 669.9223015479978
      k1: 480.661956796045
      phi: 0.014692234347421977
    metrics:
      rms_error: 1.5252795212122294e-06
      max_error: 2.37144637446271e-06
      mean_abs_error: 1.342497704800107e-06
      rms_error_steady: 1.1850734431319673e-06
      max_error_steady: 2.0515916266917315e-06
      rms_u: 0.10328475937302121
      u_total_variation_per_s: 442.54779564145196
      sensitivity_peak_db: 1.426545769142831
    feasible: true
    status: OK
    reasons: []
    evaluations: 60
  asmc:
    gains:
      lam: 2254.8789412648707
      k1: 1136.5637252774814
      phi: 0.009326190050499783
    metrics:
      rms_error: 3.1821794091793125e-08
      max_error: 1.3155921586502362e-07
      mean_abs_error: 2.608481006493904e-08
      rms_error_steady: 2.629291605410376e-08
      max_error_steady: 5.3084697698983626e-08
      rms_u: 0.11047305378198435
      u_total_variation_per_s: 303.66359133733596
      sensitivity_peak_db: 4.479471518241743
    feasible: true
    status: OK
    reasons: []
    evaluations: 60
  asmc-integral:
    gains:
      lam: 789.2011109857197
      k1: 1840.4235686631205
      phi: 0.00971930036207424
    metrics:
      rms_error: 2.6331891664406707e-08
      max_error: 7.25923857535643e-08
      mean_abs_error: 2.2335958460844698e-08
      rms_error_steady: 2.7475215747980642e-08
      max_error_steady: 5.580705037439794e-08
      rms_u: 0.1106682653713208
      u_total_variation_per_s: 368.01572947253123
      sensitivity_peak_db: 4.6787048462984115
    feasible: true
    status: OK
    reasons: []
    evaluations: 60
